"""A workspace limiter for any machine: the washout's pose pulled in along the ray from neutral, with a
soft knee, so that the cueing keeps itself inside every pose limit and the guard is the net.

For a commanded pose ``x`` with ``d = x - x_n``, the **reach** ``u(x) = 1 / t*`` where ``t*`` is where
the ray ``x_n + t d`` first leaves the machine's pose limits (every one the machine's compiled kernel
checks: strokes, joint cones, interference, heave range, singularity), tightened by ``margin`` (a
share of each range). ``u < 1`` inside, ``u = 1`` on the tightened boundary. Below the ``knee`` the
pose passes unchanged; above it the reach is bent smoothly towards 1,

``u_c = k + (1 - k) tanh((u - k) / (1 - k))``  (``C^1`` at the knee, always below 1),

and the pose, rate and acceleration become ``x_n + lam d``, ``lam dx + lam' d`` and
``lam ddx + 2 lam' dx + lam'' d``, with ``lam = u_c / u`` and ``lam'``, ``lam''`` its rate and
acceleration along the motion (central differences over ``h`` s either side on the motion's
second-order expansion). The boundary is found by bisection on ``t``, compiled with the
machine's kernel (reached by its ``kernel_id``, as the guard reaches it): one evaluation where the pose
is far inside (``x_n + d / k`` passes), 27 near the limits, a few times a sample there (``lam`` and
``h`` s either side, for the pose and for its stopping point). It knows the poses, and of the
``[motion]`` limits the deceleration and the jerk its look-ahead assumes
(:func:`_lam_stop_at`): the guard keeps the leg speeds, forces and the ``[motion]`` limits.

**The stopping look-ahead.** ``lam`` is the smaller of the pose's own and that of its *stopping point*:
where each coordinate would come to rest braking as the guard brakes (its jerk-limited profile,
:func:`motionbase.guard.stop_profile`, at half the ``[motion]`` acceleration box and the whole jerk box),
the whole pose's motion counted (the part already placed as well as the part being pulled in). A pose
coming fast into the knee is so pulled in early enough to slow down inside the boxes, and the guard,
which checks that same stopping point, passes it (on the rotary hexapods of the cueing fit's family,
held at their roll reach in a circle while the yaw swung through, a look-ahead along the pose's own ray
missed the yaw's crossing, and the guard braked on 38 % of the drive).

**The held tilt first, then the rotation onsets, then the rest.** Pulling the whole pose in along one
ray couples every axis: a sway or surge onset that reaches the knee scales the tilt beside it too, and
the tilt then moves as fast as the onset comes and goes (after braking the pitch fell at 36 deg/s,
after a circle the roll flipped at 63 deg/s, against a tilt-rate limit of 8). Given the tilt's part
``T`` of the pose (the washout's tilt coordination: its offset, rate and acceleration), the limiter
pulls ``T`` in on its own first, along its own ray from neutral, passing it up to ``tilt_share`` of
that reach (three quarters of the way from the knee to the boundary) and bending it beyond towards
halfway from there to the boundary. On a machine with rotations and translations, the rotation
onsets (the roll, pitch and yaw of ``D = x - x_n - T``) come next, along their own ray from the tilted
pose, with the soft knee; the translations last, along their ray from there. The tilt so moves only as
its own channel moves it (at most at the tilt-rate limit: the bent reach is a contraction), a rotation
onset is not scaled down with a translation that meets a limit (pulled in along one ray with the sway,
a lane change on a small rotary hexapod was felt worse than the platform held still), and the
translations take the room that is left.

Written here rather than taken from a library: the constraint is the machine's own kernel, and the
limiter is one bisection on it (the paper's machine's washout has a fitted polynomial limiter of its
own, :mod:`motionbase.cueing.limiter`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..guard import stop_profile, stop_state
from ..jit import JIT as _JIT
from ..machines.base import POSE, SINGULAR
from ..machines.dynamics import evaluate

__all__ = ["ReachLimiter"]

_BISECT = 26      # bisection steps: the boundary to 2^-26 of the ray's length beyond the knee
_H = 0.005        # s: the difference along the motion that gives lam'
RELEASE_S = 0.25  # s: the time constant of a pulled-in pose's lam rising back (ReachLimiter.release)


@nb.njit(**_JIT)
def _exit(mid, th, lim, base, d, hi, p, z, J, work, ev):
    """Where the ray ``base + t d`` first leaves the pose limits, ``t*`` in ``(0, hi]`` (``hi`` when
    ``base + hi d`` is still inside), by bisection on the machine's kernel."""
    n = base.shape[0]
    for j in range(n):
        p[j] = base[j] + hi * d[j]
    if not (evaluate(mid, th, lim, p, z, z, J, work, ev) & (POSE | SINGULAR)):
        return hi
    lo = 0.0
    for _ in range(_BISECT):
        mid_t = 0.5 * (lo + hi)
        for j in range(n):
            p[j] = base[j] + mid_t * d[j]
        if evaluate(mid, th, lim, p, z, z, J, work, ev) & (POSE | SINGULAR):
            hi = mid_t
        else:
            lo = mid_t
    return lo


@nb.njit(**_JIT)
def _stop_distances(v, a, ab, jm, out):
    """Each coordinate's distance to rest from rate ``v`` and acceleration ``a`` by the guard's braking
    profile (:func:`motionbase.guard.stop_profile`, deceleration ``ab``, jerk ``jm``) into ``out``."""
    for k in range(v.shape[0]):
        if v[k] == 0.0 and a[k] == 0.0:
            out[k] = 0.0
        else:
            sgn, t1, t2, t3 = stop_profile(v[k], a[k], ab[k], jm[k])
            out[k] = stop_state(v[k], a[k], sgn, t1, t2, t3, jm[k], math.inf)[0]


@nb.njit(**_JIT)
def _scale(mid, th, lim, base, d, knee, ceil, p, z, J, work, ev):
    """``lam`` for the offset ``d`` from ``base`` (the bisection of the module docstring, compiled: one
    call): 1 below ``knee`` of the reach, above it the reach bent towards ``ceil``."""
    n = base.shape[0]
    nonzero = False
    for j in range(n):
        if d[j] != 0.0:
            nonzero = True
    if not nonzero:
        return 1.0
    hi = 1.0 / knee
    t = _exit(mid, th, lim, base, d, hi, p, z, J, work, ev)
    if t >= hi:
        return 1.0
    u = 1.0 / max(t, 1e-300)
    if u <= knee:
        return 1.0
    return (knee + (ceil - knee) * math.tanh((u - knee) / (ceil - knee))) / u


@nb.njit(**_JIT)
def _lam_stop_at(mid, th, lim, base, d, dd, ddd, dbase, ddbase, knee, ceil, brake, ab, jm, sc, p, z, J,
                 work, ev):
    """The smaller of ``lam`` of the offset ``d`` from ``base`` and ``lam`` of its stopping point (module
    docstring): each coordinate of the whole motion (``base`` moving at ``dbase``, accelerating at
    ``ddbase``, ``d`` at ``dd``, ``ddd``) braked to rest as the guard brakes it
    (:func:`motionbase.guard.stop_profile`, deceleration ``ab``, jerk ``jm``), ``base``'s own stopping
    point the origin of the ray; ``brake`` False: the pose's own ``lam`` alone. At rest this is the
    pose's own ``lam``; both are as continuous as the reach, so their smaller is too. ``sc`` scratch of
    (4, n)."""
    lam = _scale(mid, th, lim, base, d, knee, ceil, p, z, J, work, ev)
    if not brake:
        return lam
    n = d.shape[0]
    sb, sw, b2, d2 = sc[0], sc[1], sc[2], sc[3]
    _stop_distances(dbase, ddbase, ab, jm, sb)
    for k in range(n):
        b2[k] = dbase[k] + dd[k]
        d2[k] = ddbase[k] + ddd[k]
    _stop_distances(b2, d2, ab, jm, sw)
    for k in range(n):
        b2[k] = base[k] + sb[k]
        d2[k] = d[k] + sw[k] - sb[k]
    return min(lam, _scale(mid, th, lim, b2, d2, knee, ceil, p, z, J, work, ev))


@nb.njit(**_JIT)
def _ray_lams(mid, th, lim, base, dbase, ddbase, d, dd, ddd, h, knee, ceil, brake, ab, jm, sc, p, z, J,
              work, ev):
    """``lam`` now and on the motion's second-order expansion ``h`` s ahead and behind
    (:meth:`ReachLimiter._ray_lam`), compiled: ``(lam, ahead, behind)``; ``sc`` scratch of (8, n)."""
    n = d.shape[0]
    lam = _lam_stop_at(mid, th, lim, base, d, dd, ddd, dbase, ddbase, knee, ceil, brake, ab, jm, sc[0:4],
                       p, z, J, work, ev)
    out0, out1 = lam, lam
    for e in (1.0, -1.0):
        b, dv, ddv, db = sc[4], sc[5], sc[6], sc[7]
        for k in range(n):
            b[k] = base[k] + e * h * dbase[k] + 0.5 * h * h * ddbase[k]
            dv[k] = d[k] + e * h * dd[k] + 0.5 * h * h * ddd[k]
            ddv[k] = dd[k] + e * h * ddd[k]
            db[k] = dbase[k] + e * h * ddbase[k]
        got = _lam_stop_at(mid, th, lim, b, dv, ddv, ddd, db, ddbase, knee, ceil, brake, ab, jm, sc[0:4],
                           p, z, J, work, ev)
        if e > 0.0:
            out0 = got
        else:
            out1 = got
    return lam, out0, out1


class ReachLimiter:
    """The limiter of the module docstring for ``machine`` (a :class:`~motionbase.machines.Machine`)."""

    def __init__(self, machine, margin: float, knee: float, braking: float | None = 0.5,
                 release: float | None = RELEASE_S) -> None:
        if not 0 < knee < 1:
            raise ValueError(f"knee must be between 0 and 1, got {knee:g}")
        if braking is None:
            self.braking = None
        else:
            from ..guard import motion_boxes

            amax, jmax = motion_boxes(machine)
            #: the deceleration (n,) the stopping look-ahead assumes: ``braking`` of the [motion] box, and
            #: the jerk (n,) it brakes with: the whole box (the guard's braking profile)
            self.braking, self.braking_jerk = float(braking) * amax, jmax
        self.machine = machine
        self.knee = float(knee)
        self.lim = machine.limits(float(margin))
        n, m = machine.n_dof, machine.n_legs
        self.xn = np.array(machine.neutral, float)
        self._z = np.zeros(n)
        self._J, self._work, self._ev = np.zeros((m, n)), np.zeros(machine.work_size), np.zeros(3 * m)
        self._p = np.zeros(n)
        self._sc = np.zeros((8, n))   # the compiled look-ahead's scratch
        #: the share of the reach along its own direction a held tilt may take: three quarters of the way
        #: from the knee to the boundary (the washout's tilt budget, washout6.tilt_budget); a tilt beyond it
        #: (roll and pitch together) is bent towards halfway from there to the boundary, so that the rest
        #: of the motion always has room about it
        self.tilt_share = self.knee + 0.75 * (1.0 - self.knee)
        self.tilt_ceiling = 0.5 * (1.0 + self.tilt_share)
        self.active = 0   # samples pulled in
        #: the time constant (s) of the rest of the motion's ``lam`` rising back towards 1 (:meth:`apply`,
        #: a first-order rise; a pull-in follows at once): a pose let go at once when the motion beside it
        #: came back inside moved as fast as that came (after braking the rotary hexapod's pitch fell at
        #: 38 deg/s against an 8 deg/s tilt-rate limit). Starting where ``lam`` turns (its rate zero), the
        #: rise keeps the rate and the acceleration continuous
        self.release = None if release is None else float(release)
        self._held = [1.0, 1.0]
        names = tuple(getattr(machine, "dof_names", ()))
        rot = np.array([a in ("roll", "pitch", "yaw") for a in names], bool)
        self.rotations = rot if rot.any() and not rot.all() and rot.size == n else None

    def _lam(self, base: np.ndarray, d: np.ndarray, knee: float, ceil: float) -> float:
        m = self.machine
        return _scale(m.kernel_id, m.theta, self.lim, np.ascontiguousarray(base, dtype=np.float64),
                      np.ascontiguousarray(d, dtype=np.float64), knee, ceil, self._p, self._z, self._J,
                      self._work, self._ev)

    def scale(self, d: np.ndarray) -> float:
        """``lam`` for the offset ``d`` from neutral (1 below the knee)."""
        return self._lam(self.xn, d, self.knee, 1.0)

    def reach(self, d: np.ndarray, longest: float = 1e3) -> float:
        """``t*``: how far along ``d`` from neutral the tightened pose limits reach (at most ``longest``)."""
        m = self.machine
        return float(_exit(m.kernel_id, m.theta, self.lim, self.xn, np.ascontiguousarray(d, dtype=np.float64),
                           float(longest), self._p, self._z, self._J, self._work, self._ev))

    def _ray_lam(self, base, dbase, ddbase, d, dd, ddd, knee, ceil):
        """``lam, lam', lam''`` along the ray from ``base`` (moving at ``dbase``, accelerating at
        ``ddbase``); ``None`` when nothing is pulled in now nor ``_H`` s before or after. ``lam'`` and
        ``lam''`` are central differences of ``lam`` on the motion's second-order Taylor expansion
        ``_H`` s either side, so the acceleration ``lam d'' + 2 lam' d' + lam'' d`` is the rate's own
        derivative (without ``lam''``, a pose coming into the knee fast had an acceleration 3 to 4 m/s^2
        off its rate's change)."""
        h = _H
        m = self.machine
        brake = self.braking is not None
        ab = self.braking if brake else self._z
        jm = self.braking_jerk if brake else self._z
        a = [np.ascontiguousarray(v, dtype=np.float64) for v in (base, dbase, ddbase, d, dd, ddd)]
        lam, ahead, behind = _ray_lams(m.kernel_id, m.theta, self.lim, *a, h, knee, ceil, brake, ab, jm,
                                       self._sc, self._p, self._z, self._J, self._work, self._ev)
        if lam == 1.0 and ahead == 1.0 and behind == 1.0:
            return None
        return lam, (ahead - behind) / (2.0 * h), (ahead - 2.0 * lam + behind) / (h * h)

    def reset(self) -> None:
        """Nothing held in: the next sample's reach is its own (:attr:`release`)."""
        self._held = [1.0, 1.0]

    def apply(self, x, dx, ddx, tilt=None, dt: float | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The limited ``x, dx, ddx`` of one sample (module docstring); new arrays. ``tilt``: the held
        tilt's part of the pose (its offset from neutral, rate and acceleration, three (n,) arrays), limited
        first on its own, to at most :attr:`tilt_ceiling` of the reach along it, and never bent by the
        rest of the motion (module docstring). ``dt``: the time since the last sample; with it the rest of
        the motion's ``lam`` rises back towards 1 as a first-order lag of time constant :attr:`release` (a
        pull-in is never slowed: a smaller ``lam`` is further inside)."""
        x, dx, ddx = (np.asarray(a, float) for a in (x, dx, ddx))
        zero = np.zeros_like(x)
        pulled = False
        if tilt is None:
            T = dT = ddT = zero
            base, dbase, ddbase = self.xn, zero, zero
        else:
            T, dT, ddT = (np.asarray(a, float) for a in tilt)
            got = self._stage(None, self.xn, zero, zero, T, dT, ddT, self.tilt_share, self.tilt_ceiling,
                              None)
            pulled = got is not None
            got = (T, dT, ddT) if got is None else got
            base, dbase, ddbase = self.xn + got[0], got[1], got[2]
        D, dD, ddD = x - self.xn - T, dx - dT, ddx - ddT
        if self.rotations is not None:   # the rotation onsets next, along their own ray from the tilt
            O, dO, ddO = (np.where(self.rotations, a, 0.0) for a in (D, dD, ddD))
            got = self._stage(0, base, dbase, ddbase, O, dO, ddO, self.knee, 1.0, dt)
            pulled = pulled or got is not None
            got = (O, dO, ddO) if got is None else got
            base, dbase, ddbase = base + got[0], dbase + got[1], ddbase + got[2]
            D, dD, ddD = D - O, dD - dO, ddD - ddO
        got = self._stage(1, base, dbase, ddbase, D, dD, ddD, self.knee, 1.0, dt)
        if got is None and not pulled:
            return x.copy(), dx.copy(), ddx.copy()
        self.active += 1
        got = (D, dD, ddD) if got is None else got
        return base + got[0], dbase + got[1], ddbase + got[2]

    def _stage(self, key, base, dbase, ddbase, D, dD, ddD, knee, ceil, dt):
        """``lam D`` and its rate and acceleration for the part ``D`` of the motion along its ray from
        ``base`` (:meth:`_ray_lam`), its ``lam`` rising back as :meth:`apply` says (``key``: which
        part's held ``lam``; ``None``, or no ``dt``: no rise, the held tilt's case); ``None`` when nothing
        is pulled in."""
        got = self._ray_lam(base, dbase, ddbase, D, dD, ddD, knee, ceil)
        lam, dlam, ddlam = (1.0, 0.0, 0.0) if got is None else got
        if key is not None and dt is not None and self.release is not None:
            held = self._held[key]
            if lam > held:   # letting go: a first-order rise towards lam, time constant ``release``
                k = math.exp(-float(dt) / self.release)
                held = lam + (held - lam) * k
                rate = (lam - held) / self.release
                lam, dlam, ddlam = held, rate, (dlam - rate) / self.release
            self._held[key] = lam
        if lam == 1.0 and dlam == 0.0 and ddlam == 0.0:
            return None
        return lam * D, lam * dD + dlam * D, lam * ddD + 2.0 * dlam * dD + ddlam * D

    def apply_batch(self, X: np.ndarray, DX: np.ndarray, DDX: np.ndarray, TILT=None, t=None):
        """:meth:`apply` on every sample of (N, n) arrays (``TILT`` (N, 3 n): the tilt's offset, rate and
        acceleration per sample; ``t`` (N,): the samples' times, for the release rate), from nothing
        held in."""
        out = [np.empty_like(np.asarray(A, float)) for A in (X, DX, DDX)]
        n = np.asarray(X).shape[1]
        self.reset()
        for k in range(len(X)):
            tilt = None if TILT is None else (TILT[k, :n], TILT[k, n:2 * n], TILT[k, 2 * n:])
            dt = None if t is None or k == 0 else float(t[k] - t[k - 1])
            out[0][k], out[1][k], out[2][k] = self.apply(X[k], DX[k], DDX[k], tilt, dt)
        return tuple(out)
