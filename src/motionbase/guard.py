"""The last stage before a machine: every command inside every limit, whatever came before.

The guard takes a desired motion ``(x_d, dx_d, ddx_d)`` each tick (from the cueing, a ramp, a
user's controller) and returns the command ``(x, dx, ddx)`` with its leg lengths, leg rates
and predicted leg forces. A command leaves only if the machine's evaluation kernel
(:mod:`motionbase.machines`) finds it inside every pose limit, every leg speed limit and
every leg force limit, each tightened by the guard's ``margin``, and if the machine can
still stop from it inside the pose limits (the *stopping pose*, below). It is a viability
filter in the sense of the safety filters of robotics (a fallback that is always feasible
and a search for the command nearest the desired one that keeps it so).

**The motion a machine follows.** Every command is the state, one tick on, of a motion whose jerk
stays inside ``jerk_max`` and whose acceleration stays inside ``acceleration_max``, per pose
coordinate (the machine's ``[motion]`` limits), from the last command's pose, rate and acceleration:
either one constant-jerk segment, ``x' = x + v dt + a dt^2/2 + j dt^3/6``, ``v' = v + a dt + j dt^2/2``,
``a' = a + j dt``, or a tick of the braking profile below, or a convex combination of the two (the
jerks and accelerations of a combination are the same combination of theirs: inside the same
boxes). So the poses alone are samples of a twice continuously differentiable motion with bounded
jerk: their second differences over ``dt^2`` are weighted means of its acceleration and their
third differences over ``dt^3`` weighted means of its jerk (B-spline weights, positive, summing
to one), inside the same limits. Between two commands that motion moves at most
``a_max dt^2 / 8`` off the chord (5 um at 100 Hz and 5 m/s^2) and its acceleration runs linearly:
the margin covers what happens between samples (``motionbase check`` measures it densely).

1. **Pass through**: when the guard is *in sync* (or *joining*, below) and the target is
   consistent with the last command (the constant-jerk segment with ``j = (a_d - a)/dt`` inside
   both boxes reaches its pose within ``1e-2 j_max dt^3`` and its rate within ``1e-2 j_max dt^2``,
   and the poses' own second and third differences with it are inside ``a_max`` and ``j_max``) and
   it passes, the command is the target, bit for bit. (The classical washout streamed at 500 Hz is
   consistent to 0.2 % of that bound at its worst, where a packet changes its input.) While
   *joining* (the 0.25 s after the tracker came within 2 mm (or 2 mrad), 20 mm/s and a tenth of the
   acceleration box of the target) the command is the target plus the offset it had at the join,
   faded out by the quintic ``d(tau) = (1 - z)^3 (c0 + c1 z + c2 z^2)``, ``z = tau / T_j``, with
   ``d, d', d''`` the offsets at the join and zero at ``T_j``: pose, rate and acceleration stay
   continuous and the jerk bounded (a join whose jerk would leave the box is tracked instead).
2. **Track**: otherwise a jerk-limited tracker: the acceleration after the tick is asked to be
   ``a_d + k_p e_x + k_d e_v`` (``k_p = w^2``, ``k_d = 2 w``, ``w = 2 pi bandwidth``, the errors
   after the tick), which gives one jerk per coordinate, clipped to ``jerk_max``, to the
   acceleration box and so that the poses' own differences stay inside them. (Ruckig, the field's
   time-optimal online generator, reaches a *given* state; chasing a moving one it lags by its
   own time to the target: 95 mm on a 100 mm, 0.7 Hz sine at 500 Hz, measured. It plans the
   ramps, :func:`motionbase.motion.ramp_profile`, and checks the braking profile in the tests.)
3. **Limit**: when the tracker's candidate fails, bisection (12 steps) on
   ``lam tracker + (1 - lam) braking`` for the largest passing ``lam``. Taken as it is on every
   tick, that share rides the boundary of the binding limit, and since a leg speed or a stopping
   pose lies one or two integrations from the jerk, the exact ride alternates from tick to tick (as
   a deadbeat on a constraint of relative degree two does): the acceleration zig-zags at half the
   tick rate, a buzz (3 % of the samples on a target twice as fast as the legs, 9-13 % with the
   optimal cueing on hostile input, both on a short-stroke machine at 100 Hz). So ``lam`` may fall
   at once but rises by at most ``dt / 0.05 s`` a tick (where that smaller share passes as well;
   else the largest is taken), also when the tracker's own candidate passes again. (0.02 s let the
   zig-zag back in, 8-12 %; 0.05 s and 0.1 s kept it at 0.05-0.25 %, and 0.05 s loses less of the
   cue.) Right after a fall the rise restarts at 1/64 of that and doubles each tick the share does
   not fall: rising by the whole step right after a fall overshot a boundary that stood still and
   fell back to it on the next tick, for as long as the limit bound (the share alternating 0.40 /
   0.60, the acceleration with it, 33 ticks running on the short-stroke machine under the MPC's
   hostile steps); after a limit the command is back on the tracker within about 0.1 s at 100 Hz
   (0.06 s at 500 Hz). From rest the share
   is not held (nothing is ridden there): a rise from 0 after a brake to rest blends the tracker's
   steps with standing still, and those chords left a leg's bound the tracker was sliding along
   (seen: the short-stroke machine held at rest 4 cm above its park pose, braked for good).
4. **Brake**: when no ``lam > 0`` passes, one tick of the braking profile with the share
   ``braking`` of the acceleration box, then with the whole box, each checked against the limits
   tightened by half the margin (every passing command was checked to brake so for one tick
   inside them). When neither keeps the half margin (the braking force grows past it over several
   ticks, seen with random targets at the corners of the workspace), the braking with the whole
   box is sent all the same and counted as an *override*: the guard never coasts, and the live
   driver raises an alarm and parks (:mod:`motionbase.live.driver`). Outside the margins, the
   override goes back towards the target on the tracker's candidate where it, its braking and its
   stopping pose keep the untightened limits (else it brakes).

**The braking profile** (per coordinate, :func:`stop_profile`): the time-optimal jerk-limited stop
from ``(v, a)`` to rest with ``|a| <= max(braking a_max, |a|)`` and ``|j| <= j_max``: jerk towards
the braking acceleration, hold it, jerk back to zero (three phases, closed form; checked against
Ruckig's velocity interface in the tests). Its end is the *stopping pose*. A tick of braking is the
profile's exact state one tick on, so braking keeps the stopping pose where it was checked.

A command *passes* when it is inside every limit tightened by ``margin``, its stopping pose is
inside them at rest (static forces included), and one tick of braking from it stays inside the
half margin. So the guard never drives the machine at speed into a corner it cannot stop short
of. A target with a non-finite value is not tracked: the command brakes.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .jit import JIT as _JIT
from .machines import Machine
from .machines.dynamics import evaluate

__all__ = ["motion_boxes", "guard_summary", "guard_line", "Guard", "guard_motion", "stop_profile",
           "stop_state", "PASS", "TRACK", "LIMIT", "BRAKE", "OVERRIDE", "CODE_NAMES"]

#: what the guard did with a tick's target
PASS, TRACK, LIMIT, BRAKE, OVERRIDE = 0, 1, 2, 3, 4
CODE_NAMES = ("passed", "tracked", "limited", "braked", "override")

# guard parameters: dt, k_p, k_d, braking share, pass-through tolerance (share of j_max dt^3), the
# join's duration and its tolerances (pose, rate, share of the acceleration box), then
# acceleration_max (n), jerk_max (n)
_DT, _KP, _KD, _BRK, _EPS, _JOIN, _TOLX, _TOLV, _TOLA, _AMAX = range(10)
_BISECT = 12
_BRAKE_RATIO = 1.3   # the braking profile checked at 2 dt r^k (and at its breakpoints)
_RELEASE = 0.05      # s: a limited blend's share of the tracker rises from 0 to 1 in no less time
_RISE_FIRST = 1.0 / 64.0   # after a fall the share's rise restarts at this part of dt / _RELEASE a tick
# state: the last command x, dx, ddx (3n), then a flag: 1 = track the next target (unsync), ...,
# then the tracker's share of the last command and the part of dt / _RELEASE it may rise by next
# (_guard_step's docstring)
# scratch, in units of n: candidate x, dx, ddx (0-3), the tracker's jerk (3), the tracker's candidate
# (4-7), the braking candidate (7-10), the candidate's braking profiles s, t1, t2, t3 (10-14), a state
# on them (14-17), then the kernel's legs (3m)
_SC_JK, _SC_TR, _SC_BR, _SC_P, _SC_B, _SC_EV = 3, 4, 7, 10, 14, 17


@nb.njit(**_JIT)
def stop_profile(v0, a0, ab, jm):
    """The time-optimal stop of one coordinate from rate ``v0`` and acceleration ``a0`` under
    ``|j| <= jm``, braking at up to ``max(ab, |a0|)``: ``(s, t1, t2, t3)``, the braking direction
    ``s`` (+-1) and the durations of the three phases (jerk ``s jm``, 0, ``-s jm``).

    In the braking direction (``u = s v``, ``w = s a``) the rate rises from ``u0 < 0`` to 0:
    ``(w_p^2 - w0^2)/(2 jm) + w_p t2 + w_p^2/(2 jm) = -u0``, the peak ``w_p = sqrt(w0^2/2 - jm u0)``
    when it stays inside ``max(ab, w0)``, else that bound held for ``t2``. The direction is the
    opposite of the rate left after the acceleration is brought to zero at full jerk,
    ``v0 + a0 |a0| / (2 jm)``."""
    vz = v0 + a0 * abs(a0) / (2.0 * jm)
    if vz > 0.0:
        s = -1.0
    elif vz < 0.0:
        s = 1.0
    else:
        s = 1.0 if a0 >= 0.0 else -1.0
    u0, w0 = s * v0, s * a0
    cap = max(ab, w0)
    wp = math.sqrt(max(0.5 * w0 * w0 - jm * u0, 0.0))
    t2 = 0.0
    if wp > cap:
        wp = cap
        t2 = max(0.0, (-u0 - (2.0 * wp * wp - w0 * w0) / (2.0 * jm)) / wp)
    return s, max(0.0, (wp - w0) / jm), t2, wp / jm


@nb.njit(**_JIT)
def stop_state(v0, a0, s, t1, t2, t3, jm, t):
    """The braking profile of :func:`stop_profile` at time ``t``: ``(dx, v, a)``, the distance from
    its start and the rate and acceleration there (at rest at the stopping pose after its end)."""
    x, v, a = 0.0, v0, a0
    for k in range(3):
        jk = s * jm if k == 0 else (0.0 if k == 1 else -s * jm)
        dur = t1 if k == 0 else (t2 if k == 1 else t3)
        h = min(t, dur)
        if h > 0.0:
            x += v * h + 0.5 * a * h * h + jk * h * h * h / 6.0
            v += a * h + 0.5 * jk * h * h
            a += jk * h
        t -= h
        if t <= 0.0:
            return x, v, a
    return x, 0.0, 0.0


@nb.njit(**_JIT)
def _brake_tick(gp, n, share, x, v, a, out):
    """One tick of every coordinate's braking profile (braking at ``share`` of the box) into
    ``out[0:3n]``."""
    dt = gp[_DT]
    for j in range(n):
        jm = gp[_AMAX + n + j]
        s, t1, t2, t3 = stop_profile(v[j], a[j], share * gp[_AMAX + j], jm)
        d, vv, aa = stop_state(v[j], a[j], s, t1, t2, t3, jm, dt)
        out[j], out[n + j], out[2 * n + j] = x[j] + d, vv, aa


@nb.njit(**_JIT)
def _blend(n, lam, tr, br, out):
    """``out[0:3n] = lam tr + (1 - lam) br``: the tracker's candidate held back towards braking."""
    for j in range(3 * n):
        out[j] = lam * tr[j] + (1.0 - lam) * br[j]


@nb.njit(**_JIT)
def _jerk_step(gp, n, x, v, a, jerk, out):
    """One constant-jerk segment of a tick: ``out[0:3n] = (x', v', a')``."""
    dt = gp[_DT]
    for j in range(n):
        jj = jerk[j]
        out[j] = x[j] + v[j] * dt + 0.5 * a[j] * dt * dt + jj * dt * dt * dt / 6.0
        out[n + j] = v[j] + a[j] * dt + 0.5 * jj * dt * dt
        out[2 * n + j] = a[j] + jj * dt


@nb.njit(**_JIT)
def _brake_at(gp, n, P, x, v, a, t, out):
    """Every coordinate's braking profile (``P`` rows: s, t1, t2, t3) at time ``t`` into ``out[0:3n]``."""
    for j in range(n):
        d, vv, aa = stop_state(v[j], a[j], P[j], P[n + j], P[2 * n + j], P[3 * n + j], gp[_AMAX + n + j], t)
        out[j], out[n + j], out[2 * n + j] = x[j] + d, vv, aa


@nb.njit(**_JIT)
def _passes(mid, th, lim, lim_fb, gp, n, J, work, sc):
    """Does the candidate command in ``sc[0:3n]`` pass? Inside ``lim``; its braking profiles inside
    ``lim`` at the stopping pose (at rest), at every coordinate's acceleration breakpoints (the
    accelerations run piecewise linearly and the leg forces are affine in them) and at times
    ``2 dt r^k`` (``r = _BRAKE_RATIO``) until the last coordinate stops: a leg can speed up while
    braking (a coordinate accelerating along its rate keeps speeding up until the jerk has brought
    its acceleration to zero, the coordinates stop at their own times and the legs' directions
    turn with the pose), most in the first ticks; one tick of braking inside ``lim_fb`` (so the
    fallback of the next tick passes)."""
    ev = sc[_SC_EV * n:]
    if evaluate(mid, th, lim, sc[0:n], sc[n:2 * n], sc[2 * n:3 * n], J, work, ev) != 0:
        return False
    x, v, a = sc[0:n], sc[n:2 * n], sc[2 * n:3 * n]
    P = sc[_SC_P * n:(_SC_P + 4) * n]
    T = 0.0
    for j in range(n):
        s, t1, t2, t3 = stop_profile(v[j], a[j], gp[_BRK] * gp[_AMAX + j], gp[_AMAX + n + j])
        P[j], P[n + j], P[2 * n + j], P[3 * n + j] = s, t1, t2, t3
        T = max(T, t1 + t2 + t3)
    b = sc[_SC_B * n:(_SC_B + 3) * n]
    _brake_at(gp, n, P, x, v, a, math.inf, b)
    if evaluate(mid, th, lim, b[0:n], b[n:2 * n], b[2 * n:3 * n], J, work, ev) != 0:
        return False
    dt = gp[_DT]
    for j in range(n):
        for t in (P[n + j], P[n + j] + P[2 * n + j]):
            if dt < t < T:
                _brake_at(gp, n, P, x, v, a, t, b)
                if evaluate(mid, th, lim, b[0:n], b[n:2 * n], b[2 * n:3 * n], J, work, ev) != 0:
                    return False
    t = 2.0 * dt
    while t < T:
        _brake_at(gp, n, P, x, v, a, t, b)
        if evaluate(mid, th, lim, b[0:n], b[n:2 * n], b[2 * n:3 * n], J, work, ev) != 0:
            return False
        t *= _BRAKE_RATIO
    _brake_at(gp, n, P, x, v, a, dt, b)
    return evaluate(mid, th, lim_fb, b[0:n], b[n:2 * n], b[2 * n:3 * n], J, work, ev) == 0


@nb.njit(**_JIT)
def _join_offset(d0, v0, a0, tau, Tj):
    """The join's offset at ``tau``: ``d = (1 - z)^3 (c0 + c1 z + c2 z^2)``, ``z = tau / Tj``, with
    ``d, d', d''`` equal to ``d0, v0, a0`` at the join and zero at ``Tj`` (a quintic: the command's
    pose, rate and acceleration stay continuous and its jerk bounded); returns ``d, d', d''``."""
    z = tau / Tj
    c0 = d0
    c1 = v0 * Tj + 3.0 * d0
    c2 = 0.5 * a0 * Tj * Tj + 3.0 * v0 * Tj + 6.0 * d0
    p, dp, ddp = c0 + c1 * z + c2 * z * z, c1 + 2.0 * c2 * z, 2.0 * c2
    w = 1.0 - z
    q, dq, ddq = w * w * w, -3.0 * w * w, 6.0 * w
    return q * p, (dq * p + q * dp) / Tj, (ddq * p + 2.0 * dq * dp + q * ddp) / (Tj * Tj)


@nb.njit(**_JIT)
def _guard_step(mid, th, lim, lim_fb, lim_true, gp, S, T, J, work, sc, out):
    """One tick. ``S`` (8n + 5,): the last command ``x, dx, ddx``, the unsync flag, the two poses
    before the last, the mode (0 tracking, 1 joining, 2 in sync), the time since the join, the
    offsets ``x - x_d, dx - dx_d, ddx - ddx_d`` at the join, the tracker's share of the last
    command (1 unless a limit held it back) and the part of ``dt / _RELEASE`` that share may rise by
    this tick (``_RISE_FIRST`` after a fall, doubling each tick it does not fall, at most 1);
    ``T`` (3n,): the target; ``out``
    (3n + 3m,): the command ``x, dx, ddx`` then the kernel's legs ``q, dq, f``; ``sc`` scratch
    (17n + 3m,). Returns the code (PASS ... OVERRIDE)."""
    n = (S.shape[0] - 3) // 8
    dt = gp[_DT]
    x, v, a = S[0:n], S[n:2 * n], S[2 * n:3 * n]
    x1, x2 = S[3 * n + 1:4 * n + 1], S[4 * n + 1:5 * n + 1]
    mode, tau = S[5 * n + 1], S[5 * n + 2] + dt
    off = S[5 * n + 3:8 * n + 3]
    held = S[8 * n + 3]
    rise = S[8 * n + 4] * dt / _RELEASE
    rest = True
    for j in range(n):
        if v[j] != 0.0 or a[j] != 0.0:
            rest = False
    if rest:   # nothing to ride at rest: the tracker's whole step, where it passes
        held = 1.0
    held0 = held
    cand = sc[0:3 * n]
    finite = True
    for j in range(3 * n):
        if not math.isfinite(T[j]):
            finite = False
    code = -1
    if finite:
        # pass through: the target (joining: plus the offset at the join, faded out) is one
        # constant-jerk segment on from the last command, and the poses' own second and third
        # differences with it are inside the boxes
        for j in range(3 * n):
            cand[j] = T[j]
        if mode == 1.0:
            if tau >= gp[_JOIN]:
                mode = 2.0
            else:
                for j in range(n):
                    d, dd, ddd = _join_offset(off[j], off[n + j], off[2 * n + j], tau, gp[_JOIN])
                    cand[j] += d
                    cand[n + j] += dd
                    cand[2 * n + j] += ddd
        smooth = S[3 * n] == 0.0 and mode != 0.0
        for j in range(n):
            if not smooth:
                break
            amax, jm = gp[_AMAX + j], gp[_AMAX + n + j]
            jj = (cand[2 * n + j] - a[j]) / dt
            ex = cand[j] - (x[j] + v[j] * dt + 0.5 * a[j] * dt * dt + jj * dt * dt * dt / 6.0)
            ev_ = cand[n + j] - (v[j] + a[j] * dt + 0.5 * jj * dt * dt)
            smooth = (abs(jj) <= jm and abs(cand[2 * n + j]) <= amax
                      and abs(ex) <= gp[_EPS] * jm * dt * dt * dt and abs(ev_) <= gp[_EPS] * jm * dt * dt
                      and abs(cand[j] - 2.0 * x[j] + x1[j]) <= amax * dt * dt
                      and abs(cand[j] - 3.0 * x[j] + 3.0 * x1[j] - x2[j]) <= jm * dt * dt * dt)
        if smooth and _passes(mid, th, lim, lim_fb, gp, n, J, work, sc):
            code = PASS if mode == 2.0 else TRACK   # joining counts as tracked: not the target itself
        else:
            mode = 0.0
        if code < 0:
            # track: the acceleration after the tick a_d + k_p e_x + k_d e_v, the errors after it
            jerk = sc[_SC_JK * n:(_SC_JK + 1) * n]
            den = dt + gp[_KP] * dt * dt * dt / 6.0 + gp[_KD] * dt * dt / 2.0
            for j in range(n):
                amax, jm = gp[_AMAX + j], gp[_AMAX + n + j]
                ex = T[j] - (x[j] + v[j] * dt + 0.5 * a[j] * dt * dt)
                ev_ = T[n + j] - (v[j] + a[j] * dt)
                jj = (T[2 * n + j] - a[j] + gp[_KP] * ex + gp[_KD] * ev_) / den
                lo, hi = max(-jm, (-amax - a[j]) / dt), min(jm, (amax - a[j]) / dt)
                # the poses' differences too (they can differ from the state's by a passed
                # target's inconsistency): x' = x0 + j dt^3 / 6
                x0 = x[j] + v[j] * dt + 0.5 * a[j] * dt * dt
                d3 = x0 - 3.0 * x[j] + 3.0 * x1[j] - x2[j]
                d2 = x0 - 2.0 * x[j] + x1[j]
                k6 = 6.0 / (dt * dt * dt)
                plo = max(lo, (-jm * dt * dt * dt - d3) * k6, (-amax * dt * dt - d2) * k6)
                phi = min(hi, (jm * dt * dt * dt - d3) * k6, (amax * dt * dt - d2) * k6)
                if plo <= phi:
                    lo, hi = plo, phi
                jerk[j] = min(hi, max(lo, jj)) if jj == jj else 0.0
            tr = sc[_SC_TR * n:(_SC_TR + 3) * n]
            _jerk_step(gp, n, x, v, a, jerk, tr)
            for j in range(3 * n):
                cand[j] = tr[j]
            br = sc[_SC_BR * n:(_SC_BR + 3) * n]
            if _passes(mid, th, lim, lim_fb, gp, n, J, work, sc):
                code = TRACK
                lam = 1.0
                if held < 1.0:
                    # back from a limit: the blend's share of the tracker rises by at most
                    # dt / _RELEASE a tick (where that blend passes), not to 1 at once
                    lam = min(1.0, held + rise)
                    if lam < 1.0:
                        _brake_tick(gp, n, gp[_BRK], x, v, a, br)
                        _blend(n, lam, tr, br, cand)
                        if _passes(mid, th, lim, lim_fb, gp, n, J, work, sc):
                            code = LIMIT
                        else:
                            lam = 1.0
                            for j in range(3 * n):
                                cand[j] = tr[j]
                held = lam
                close = code == TRACK
                for j in range(n):
                    if (abs(cand[j] - T[j]) > gp[_TOLX] or abs(cand[n + j] - T[n + j]) > gp[_TOLV]
                            or abs(cand[2 * n + j] - T[2 * n + j]) > gp[_TOLA] * gp[_AMAX + j]):
                        close = False
                if close:   # join: the offset from the target fades out over gp[_JOIN]
                    mode, tau = 1.0, 0.0
                    for j in range(3 * n):
                        off[j] = cand[j] - T[j]
            else:
                _brake_tick(gp, n, gp[_BRK], x, v, a, br)
                lo, hi = 0.0, 1.0
                for _ in range(_BISECT):
                    lam = 0.5 * (lo + hi)
                    _blend(n, lam, tr, br, cand)
                    if _passes(mid, th, lim, lim_fb, gp, n, J, work, sc):
                        lo = lam
                    else:
                        hi = lam
                if lo > 0.0:
                    # the largest passing share rides the limit's boundary: taken each tick it
                    # alternates (a sampled constraint two integrations from the jerk); its rise is
                    # held to dt / _RELEASE a tick where that smaller share passes too
                    lam = min(lo, held + rise)
                    _blend(n, lam, tr, br, cand)
                    if lam < lo and not _passes(mid, th, lim, lim_fb, gp, n, J, work, sc):
                        lam = lo
                        _blend(n, lam, tr, br, cand)
                    held = lam
                    code = LIMIT
    if code < 0:
        held = 0.0
        # brake: the braking share of the box, then the whole box, inside the half margin; when
        # neither keeps it, the whole box all the same (never coast): an override
        ev = sc[_SC_EV * n:]
        for share in (gp[_BRK], 1.0):
            _brake_tick(gp, n, share, x, v, a, cand)
            if evaluate(mid, th, lim_fb, cand[0:n], cand[n:2 * n], cand[2 * n:3 * n], J, work, ev) == 0:
                code = BRAKE
                break
        if code < 0:
            code = OVERRIDE
            # outside the margins (after an override, or put there): back on the tracker's candidate
            # when it, its braking and its stopping pose keep the untightened limits
            if finite:
                tr = sc[_SC_TR * n:(_SC_TR + 3) * n]
                for j in range(3 * n):
                    cand[j] = tr[j]
                if not _passes(mid, th, lim_true, lim_true, gp, n, J, work, sc):
                    _brake_tick(gp, n, 1.0, x, v, a, cand)
    for j in range(n):
        x2[j] = x1[j]
        x1[j] = x[j]
    for j in range(3 * n):
        out[j] = cand[j]
        S[j] = cand[j]
    S[3 * n] = 0.0
    S[5 * n + 1], S[5 * n + 2] = mode, tau
    S[8 * n + 3] = held if code != PASS else 1.0
    # the next tick's rise: small again after a fall (the largest passing share, rising by the whole
    # dt / _RELEASE right after it had to fall, overshot the boundary each time and fell back: the
    # share alternated 0.40 / 0.60 and the acceleration with it, on 33 ticks running on the short
    # machine), doubling back to the whole while it does not fall
    if code != PASS and held < held0 - 1e-12:
        S[8 * n + 4] = _RISE_FIRST
    else:
        S[8 * n + 4] = min(1.0, 2.0 * S[8 * n + 4])
    evaluate(mid, th, lim, out[0:n], out[n:2 * n], out[2 * n:3 * n], J, work, out[3 * n:])
    return code


_KERNELS: dict = {}


def _kernel_for(evaluate):
    """``_guard_step`` with the machine's kernel bound at compile time: a call then dispatches on
    arrays only (passing the kernel as an argument costs about 25 us of typing per call)."""
    k = _KERNELS.get(evaluate)
    if k is None:
        @nb.njit(**_JIT)
        def k(th, lim, lim_fb, lim_true, gp, S, T, J, work, sc, out):
            return _guard_step(evaluate, th, lim, lim_fb, lim_true, gp, S, T, J, work, sc, out)

        _KERNELS[evaluate] = k
    return k


#: the [motion] boxes of a machine whose file gives none (per pose coordinate: m/s^2 or rad/s^2, and
#: m/s^3 or rad/s^3)
DEFAULT_ACCELERATION_MAX, DEFAULT_JERK_MAX = 5.0, 50.0


def motion_boxes(machine, accel_max=None, jerk_max=None) -> tuple[np.ndarray, np.ndarray]:
    """The acceleration and jerk boxes (n,) each the guard keeps on ``machine``: ``accel_max`` and
    ``jerk_max`` when given, else the machine's ``[motion]`` limits, else
    :data:`DEFAULT_ACCELERATION_MAX` and :data:`DEFAULT_JERK_MAX` on every coordinate."""
    n = machine.n_dof
    boxes = []
    for name, given, own, default in (("acceleration_max", accel_max, machine.acceleration_max,
                                       DEFAULT_ACCELERATION_MAX),
                                      ("jerk_max", jerk_max, machine.jerk_max, DEFAULT_JERK_MAX)):
        v = np.asarray(given if given is not None else (own if own is not None else np.full(n, default)),
                       np.float64)
        if v.shape != (n,) or not np.all(v > 0) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} needs {n} finite values > 0, got {v}")
        boxes.append(v)
    return boxes[0], boxes[1]


class Guard:
    """The guard of one machine at a fixed tick ``dt`` (see the module docstring).

    ``margin`` tightens every limit (share of each range, default 2 %); ``accel_max`` and
    ``jerk_max`` (n,) the acceleration and jerk boxes per pose coordinate (default: the machine's
    ``[motion]`` limits); ``bandwidth_hz`` the tracker's; ``braking`` the share of the acceleration
    box the stopping pose is computed with. :meth:`step` takes the target as one array
    ``(x_d, dx_d, ddx_d)`` (3n,) and returns the command buffer ``(x, dx, ddx, q, dq, f)``
    (3n + 3m,), overwritten by the next call; nothing is allocated per step. ``counts`` tallies the
    codes, ``last_code`` is the last one."""

    def __init__(self, machine: Machine, dt: float, margin: float = 0.02,
                 accel_max: np.ndarray | None = None, bandwidth_hz: float = 2.0,
                 braking: float = 0.5, jerk_max: np.ndarray | None = None) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"the guard's tick must be > 0 s, got {dt:g}")
        if not 0.0 < braking <= 1.0:
            raise ValueError(f"braking must be a share of the acceleration box in (0, 1], got {braking:g}")
        n, m = machine.n_dof, machine.n_legs
        self.machine = machine
        self.dt = float(dt)
        self.margin = float(margin)
        self.lim = machine.limits(margin)
        self.lim_fallback = machine.limits(0.5 * margin)
        self.lim_true = machine.limits(0.0)
        amax, jmax = motion_boxes(machine, accel_max, jerk_max)
        w = 2.0 * math.pi * bandwidth_hz
        self.gp = np.concatenate([[dt, w * w, 2.0 * w, braking, 1e-2, 0.25, 2e-3, 2e-2, 0.1], amax, jmax])
        self.accel_max, self.jerk_max = amax, jmax
        self.braking = float(braking)
        self._S = np.zeros(8 * n + 5)
        self.target = np.zeros(3 * n)
        self.out = np.zeros(3 * n + 3 * m)
        self._J = np.zeros((m, n))
        self._work = np.zeros(machine.work_size)
        self._sc = np.zeros(17 * n + 3 * m)
        self.counts = np.zeros(len(CODE_NAMES), np.int64)
        if machine.kernel_id < 0:
            raise ValueError(f"the guard reaches a machine's kernel by its id in "
                             f"motionbase.machines.dynamics: {machine.name} has none")
        self.x, self.dx, self.ddx = self.out[0:n], self.out[n:2 * n], self.out[2 * n:3 * n]
        o = 3 * n
        self.q, self.dq, self.f = self.out[o:o + m], self.out[o + m:o + 2 * m], self.out[o + 2 * m:]
        self.last_code = PASS
        self.reset(machine.park)

    def reset(self, x: np.ndarray, synced: bool = False) -> None:
        """At rest at ``x`` (``synced`` is kept for callers of the earlier guard: a target that
        starts at ``x`` at rest is passed through from the start either way)."""
        n = self.machine.n_dof
        self._S[:] = 0.0
        self._S[:n] = x
        self._S[3 * n + 1:4 * n + 1] = x
        self._S[4 * n + 1:5 * n + 1] = x
        self._S[5 * n + 1] = 2.0   # in sync with a target that starts at rest at x
        self._S[8 * n + 3] = 1.0   # the tracker's share of the last blend: not held back
        self._S[8 * n + 4] = 1.0   # and its rise: the whole dt / _RELEASE
        self.target[:] = 0.0
        self.target[:n] = x
        self.step(self.target)
        self.counts[:] = 0

    def unsync(self) -> None:
        """The target jumps (a new source): track the next target instead of passing it through."""
        self._S[3 * self.machine.n_dof] = 1.0

    @property
    def in_sync(self) -> bool:
        """Passing the target through (joined, the join's offset faded out)."""
        return self.last_code == PASS and self._S[5 * self.machine.n_dof + 1] == 2.0

    def at(self, target: np.ndarray, tol_x: float = 1e-6, tol_v: float = 1e-5) -> bool:
        """The last command within ``tol_x`` (m or rad) and ``tol_v`` (per s) of ``target``'s pose
        and rate, and passed or tracked (not held back by a limit)."""
        n = self.machine.n_dof
        return (self.last_code <= TRACK and bool(np.all(np.abs(self.out[:n] - target[:n]) <= tol_x))
                and bool(np.all(np.abs(self.out[n:2 * n] - target[n:2 * n]) <= tol_v)))

    def step(self, target: np.ndarray) -> np.ndarray:
        code = _guard_step(self.machine.kernel_id, self.machine.theta, self.lim, self.lim_fallback,
                           self.lim_true, self.gp, self._S, target,
                           self._J, self._work, self._sc, self.out)
        self.counts[code] += 1
        self.last_code = code
        return self.out


def guard_motion(machine: Machine, t: np.ndarray, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
                 margin: float = 0.02) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """An offline motion (N, n) at times ``t`` (N,) through the guard, sample by sample (each step
    over its own interval); starts at rest at ``x[0]`` (where a cued flight starts).
    Returns the guarded ``x, dx, ddx`` and the guard's code per sample (N,)."""
    t = np.asarray(t, np.float64)
    n = machine.n_dof
    dt = np.diff(t)
    g = Guard(machine, float(np.median(dt)) if dt.size else 0.01, margin)
    g.reset(np.asarray(x[0], np.float64))
    N = t.size
    X, DX, DDX = np.empty((N, n)), np.empty((N, n)), np.empty((N, n))
    codes = np.zeros(N, np.int8)
    X[0], DX[0], DDX[0] = g.x, g.dx, g.ddx
    T = np.empty(3 * n)
    for k in range(1, N):
        g.gp[_DT] = dt[k - 1]
        T[:n], T[n:2 * n], T[2 * n:] = x[k], dx[k], ddx[k]
        g.step(T)
        X[k], DX[k], DDX[k] = g.x, g.dx, g.ddx
        codes[k] = g.last_code
    return X, DX, DDX, codes


def guard_summary(codes, dt: float) -> dict:
    """What the guard did over a motion, the same for every machine and every report: the samples it
    passed, tracked, limited, braked (and overrode) by ``codes`` (N,) of :data:`CODE_NAMES`, the
    longest braked stretch (s), the share limited or braked, and ``warning``: a sentence when that
    share is above 1 % (the cueing asks for more than the machine can do), else ``None``."""
    codes = np.asarray(codes, dtype=np.int64)
    counts = np.bincount(codes, minlength=len(CODE_NAMES))[:len(CODE_NAMES)] if codes.size else \
        np.zeros(len(CODE_NAMES), dtype=np.int64)
    braked = codes == BRAKE
    longest = run = 0
    for b in braked:
        run = run + 1 if b else 0
        longest = max(longest, run)
    n = max(1, int(codes.size))
    share = float((counts[LIMIT] + counts[BRAKE] + counts[len(CODE_NAMES) - 1]) / n)
    out = {name: int(k) for name, k in zip(CODE_NAMES, counts, strict=True)}
    out.update(samples=int(codes.size), limited_or_braked_share=share, longest_braked_s=float(longest * dt))
    out["warning"] = (f"the cueing asks for more than this machine can do: the guard limited or braked "
                      f"{100 * share:.1f} % of the samples (longest braked {longest * dt:.2f} s); the "
                      "guard is a net, the cueing should keep inside the limits itself"
                      if share > 0.01 else None)
    return out


def guard_line(summary: dict) -> str:
    """One line of :func:`guard_summary`: ``guard: passed N, tracked N, limited N, braked N of M
    samples; longest braked S s``."""
    acted = ", ".join(f"{name} {summary[name]}" for name in CODE_NAMES
                      if summary[name] or name != "override")
    return (f"guard: {acted} of {summary['samples']} samples; longest braked "
            f"{summary['longest_braked_s']:.2f} s")
