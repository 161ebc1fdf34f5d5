"""The last stage before a machine: every command inside every limit, whatever came before.

The guard takes a desired motion ``(x_d, dx_d, ddx_d)`` each tick (from the cueing, a ramp, a
user's controller) and returns the command ``(x, dx, ddx)`` with its leg lengths, leg rates
and predicted leg forces. A command leaves only if the machine's evaluation kernel
(:mod:`motionbase.machines`) finds it inside every pose limit, every leg speed limit and
every leg force limit, each tightened by the guard's ``margin``, and if the machine can
still stop from it inside the pose limits (the *stopping pose*, below). It is a viability
filter in the sense of the safety filters of robotics (a fallback that is always feasible
and a search for the command nearest the desired one that keeps it so):

1. **Pass through**: when the guard is *in sync* and the target itself passes and is continuous
   with the last command (its pose and rate change by the trapezoid rule of the rates and
   accelerations to within one tick of the acceleration box), the command is the target, bit
   for bit. While *joining* (the 0.25 s after the tracker came within 2 mm
   (or 2 mrad) and 20 mm/s of the target) the command is the target plus the offset it had at
   the join, faded out by ``d(tau) = (d_0 + (v_0 + 3 d_0/T_j) tau)(1 - tau/T_j)^3``: pose, rate
   and acceleration stay continuous and the offset is gone with two derivatives at ``T_j``.
2. **Track**: otherwise a critically damped tracker in the task coordinates,
   ``a_p = ddx_d + k_p (x_d - x - dx dt) + k_d (dx_d - dx)`` (``k_p = w^2``, ``k_d = 2 w``,
   ``w = 2 pi bandwidth``), clipped to the acceleration box ``|a_j| <= a_max_j``, integrated over
   the tick (``x' = x + dx dt + a dt^2/2``, ``dx' = dx + a dt``). When the result passes it is
   the command; close to the target it joins it (above).
3. **Limit**: when ``a_p`` fails, bisection (12 steps) on ``a = lam a_p + (1 - lam) a_b`` for the
   largest passing ``lam``, with ``a_b`` the uniform braking at the share ``braking`` of the box
   (``dx' = (1 - c) dx``, ``c = min(1, min_j braking a_max_j dt / |dx_j|)``).
4. **Brake**: when no ``lam > 0`` passes, ``a_b`` (or ``2 a_b``), checked against the limits
   tightened by half the margin: every passing command was checked to brake so for one tick
   inside them, so this fallback is known to pass. When it does not (the braking force grows
   past the half margin over several ticks, seen with random targets at the corners of the
   workspace), the first of ``a_b, 2 a_b, a_b/2, 0`` inside the untightened limits is sent and
   counted as an override.

A command *passes* when it is inside every limit tightened by ``margin``, its stopping pose
``x + dx T/2`` (``T = max_j |dx_j| / (braking a_max_j)``, where that braking brings it to rest)
is inside them at rest (static forces included), and one tick of that braking from it stays
inside the half margin. So the guard never drives the machine at speed into a corner it
cannot stop short of.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .machines import Machine
from .machines.rph3.fast import _JIT

__all__ = ["Guard", "guard_motion", "PASS", "TRACK", "LIMIT", "BRAKE", "OVERRIDE", "CODE_NAMES"]

#: what the guard did with a tick's target
PASS, TRACK, LIMIT, BRAKE, OVERRIDE = 0, 1, 2, 3, 4
CODE_NAMES = ("passed", "tracked", "limited", "braked", "override")

# guard parameters: dt, k_p, k_d, sync tolerances, braking share, then a_max (n)
_DT, _KP, _KD, _TOLX, _TOLV, _BRK, _JOIN, _AMAX = 0, 1, 2, 3, 4, 5, 6, 7
_BISECT = 12
# kernels that take the machine's kernel as an argument are compiled per process: numba's cache
# cannot key a function-typed argument (it raised ReferenceError on reload)
_JIT_ARG = {k: v for k, v in _JIT.items() if k != "cache"}
# scratch layout, in units of n (the pose size): candidate x, dx, ddx (0-3), stopping pose (3),
# tracker acceleration (4), braking (5), blend (6), zeros (7), braked candidate x, dx, ddx (8-11),
# then the kernel's legs (3m)
_SC_XS, _SC_AP, _SC_AB, _SC_A, _SC_Z, _SC_B, _SC_EV = 3, 4, 5, 6, 7, 8, 11


@nb.njit(**_JIT)
def _braking(gp, n, v, out):
    """Uniform braking at the guard's braking share of the box: ``out = -c v / dt``."""
    c = 1.0
    for j in range(n):
        if abs(v[j]) > 0.0:
            c = min(c, gp[_BRK] * gp[_AMAX + j] * gp[_DT] / abs(v[j]))
    for j in range(n):
        out[j] = -c * v[j] / gp[_DT]


@nb.njit(**_JIT)
def _integrate(gp, n, x, v, a, out):
    dt = gp[_DT]
    for j in range(n):
        out[j] = x[j] + v[j] * dt + 0.5 * a[j] * dt * dt
        out[n + j] = v[j] + a[j] * dt
        out[2 * n + j] = a[j]


@nb.njit(**_JIT_ARG)
def _passes(evaluate, th, lim, lim_fb, gp, n, J, work, sc):
    """Does the candidate command in ``sc[0:3n]`` pass? Inside ``lim``, its stopping pose too, and
    one tick of braking from it inside ``lim_fb`` (so the fallback of the next tick passes)."""
    ev = sc[_SC_EV * n:]
    z = sc[_SC_Z * n:(_SC_Z + 1) * n]
    if evaluate(th, lim, sc[0:n], sc[n:2 * n], sc[2 * n:3 * n], J, work, ev) != 0:
        return False
    T = 0.0
    for j in range(n):
        T = max(T, abs(sc[n + j]) / (gp[_BRK] * gp[_AMAX + j]))
    xs = sc[_SC_XS * n:(_SC_XS + 1) * n]
    for j in range(n):
        xs[j] = sc[j] + 0.5 * sc[n + j] * T
    if evaluate(th, lim, xs, z, z, J, work, ev) != 0:
        return False
    ab = sc[_SC_AB * n:(_SC_AB + 1) * n]
    _braking(gp, n, sc[n:2 * n], ab)
    b = sc[_SC_B * n:(_SC_B + 3) * n]
    _integrate(gp, n, sc[0:n], sc[n:2 * n], ab, b)
    return evaluate(th, lim_fb, b[0:n], b[n:2 * n], b[2 * n:3 * n], J, work, ev) == 0


@nb.njit(**_JIT_ARG)
def _try(evaluate, th, lim, lim_fb, gp, n, S, a, J, work, sc):
    """Candidate command from the state ``S`` under acceleration ``a`` into ``sc[0:3n]``; passes?"""
    _integrate(gp, n, S[0:n], S[n:2 * n], a, sc)
    return _passes(evaluate, th, lim, lim_fb, gp, n, J, work, sc)


@nb.njit(**_JIT_ARG)
def _guard_step(evaluate, th, lim, lim_fb, lim_true, gp, S, T, J, work, sc, out):
    """One tick. ``S`` (4n + 2,): last command ``x, dx``, the mode (0 tracking, 1 joining, 2 in
    sync), the time since the join and the offsets ``x - x_d, dx - dx_d`` at the join; ``T`` (3n,): target;
    ``out`` (3n + 3m,): command ``x, dx, ddx`` then the kernel's legs ``q, dq, f``; ``sc``
    scratch (11n + 3m,). Returns the code (PASS ... OVERRIDE)."""
    n = (S.shape[0] - 2) // 4
    for j in range(n):
        sc[_SC_Z * n + j] = 0.0
    xd, dxd, ddxd = T[0:n], T[n:2 * n], T[2 * n:3 * n]
    ap, a = sc[_SC_AP * n:(_SC_AP + 1) * n], sc[_SC_A * n:(_SC_A + 1) * n]
    mode = S[2 * n]
    if mode != 0.0:
        # in sync (mode 2): the target itself; joining (mode 1): the target plus the offset at the
        # join, faded out as d(tau) = (d0 + (v0 + 3 d0/Tj) tau)(1 - tau/Tj)^3 (value and rate
        # continuous at the join, zero with two derivatives at Tj)
        cand = sc[0:3 * n]
        tau = S[2 * n + 1] + gp[_DT]
        Tj = gp[_JOIN]
        for j in range(3 * n):
            cand[j] = T[j]
        if mode == 1.0:
            if tau >= Tj:
                mode = 2.0
            else:
                z = 1.0 - tau / Tj
                for j in range(n):
                    d0, v0 = S[2 * n + 2 + j], S[3 * n + 2 + j]
                    c = v0 + 3.0 * d0 / Tj
                    lin, dlin = d0 + c * tau, c
                    cand[j] += lin * z ** 3
                    cand[n + j] += dlin * z ** 3 - 3.0 * lin * z * z / Tj
                    cand[2 * n + j] += -6.0 * dlin * z * z / Tj + 6.0 * lin * z / (Tj * Tj)
        # continuous with the last command (trapezoid rule on the rates and accelerations, to a
        # tick of the acceleration box): a target that jumps is tracked, not passed
        dt = gp[_DT]
        smooth = True
        for j in range(n):
            ex = cand[j] - S[j] - 0.5 * (S[n + j] + cand[n + j]) * dt
            ev_ = cand[n + j] - S[n + j] - 0.5 * (out[2 * n + j] + cand[2 * n + j]) * dt
            if abs(ex) > gp[_AMAX + j] * dt * dt or abs(ev_) > gp[_AMAX + j] * dt:
                smooth = False
        if smooth and _passes(evaluate, th, lim, lim_fb, gp, n, J, work, sc):
            for j in range(3 * n):
                out[j] = cand[j]
            evaluate(th, lim, out[0:n], out[n:2 * n], out[2 * n:3 * n], J, work, out[3 * n:])
            for j in range(n):
                S[j], S[n + j] = out[j], out[n + j]
            S[2 * n], S[2 * n + 1] = mode, tau
            return 0 if mode == 2.0 else 1
    S[2 * n] = 0.0
    dt = gp[_DT]
    for j in range(n):
        e = xd[j] - S[j] - S[n + j] * dt
        v = ddxd[j] + gp[_KP] * e + gp[_KD] * (dxd[j] - S[n + j])
        lim_a = gp[_AMAX + j]
        ap[j] = min(lim_a, max(-lim_a, v)) if v == v else 0.0
    ab = sc[9 * n:10 * n]  # the braking from the last command (scratch row reused below: keep a copy)
    _braking(gp, n, S[n:2 * n], ab)
    brake = work[work.shape[0] - n:]   # the guard's own tail of the scratch: the kernel uses the head
    for j in range(n):
        brake[j] = ab[j]
    code = -1
    if _try(evaluate, th, lim, lim_fb, gp, n, S, ap, J, work, sc):
        code = 1
    else:
        lo, hi = 0.0, 1.0
        for _ in range(_BISECT):
            mid = 0.5 * (lo + hi)
            for j in range(n):
                a[j] = mid * ap[j] + (1.0 - mid) * brake[j]
            if _try(evaluate, th, lim, lim_fb, gp, n, S, a, J, work, sc):
                lo = mid
            else:
                hi = mid
        if lo > 0.0:
            for j in range(n):
                ap[j] = lo * ap[j] + (1.0 - lo) * brake[j]
            code = 2
        else:
            for scale in (1.0, 2.0):  # these keep the stopping pose, or bring it nearer
                for j in range(n):
                    ap[j] = scale * brake[j]
                _integrate(gp, n, S[0:n], S[n:2 * n], ap, sc)
                if evaluate(th, lim_fb, sc[0:n], sc[n:2 * n], sc[2 * n:3 * n], J, work, sc[_SC_EV * n:]) == 0:
                    code = 3
                    break
            if code < 0:  # nothing keeps the half margin: the first braking inside the true limits
                code = 4
                for scale in (1.0, 2.0, 0.5, 0.0):
                    for j in range(n):
                        ap[j] = scale * brake[j]
                    _integrate(gp, n, S[0:n], S[n:2 * n], ap, sc)
                    if evaluate(th, lim_true, sc[0:n], sc[n:2 * n], sc[2 * n:3 * n], J, work,
                                sc[_SC_EV * n:]) == 0:
                        break
    _integrate(gp, n, S[0:n], S[n:2 * n], ap, out)
    evaluate(th, lim, out[0:n], out[n:2 * n], out[2 * n:3 * n], J, work, out[3 * n:])
    close = code == 1
    for j in range(n):
        S[j], S[n + j] = out[j], out[n + j]
        if abs(out[j] - xd[j]) > gp[_TOLX] or abs(out[n + j] - dxd[j]) > gp[_TOLV]:
            close = False
    if close:  # join: the offset from the target fades out over gp[_JOIN]
        S[2 * n], S[2 * n + 1] = 1.0, 0.0
        for j in range(n):
            S[2 * n + 2 + j] = out[j] - xd[j]
            S[3 * n + 2 + j] = out[n + j] - dxd[j]
    return code


_KERNELS: dict = {}


def _kernel_for(evaluate):
    """``_guard_step`` with the machine's kernel bound at compile time: a call then dispatches on
    arrays only (passing the kernel as an argument costs about 25 us of typing per call)."""
    k = _KERNELS.get(evaluate)
    if k is None:
        @nb.njit(**_JIT_ARG)
        def k(th, lim, lim_fb, lim_true, gp, S, T, J, work, sc, out):
            return _guard_step(evaluate, th, lim, lim_fb, lim_true, gp, S, T, J, work, sc, out)

        _KERNELS[evaluate] = k
    return k


class Guard:
    """The guard of one machine at a fixed tick ``dt`` (see the module docstring).

    ``margin`` tightens every limit (share of each range, default 2 %); ``accel_max`` (n,) the
    acceleration box per pose coordinate (default 5 m/s^2 and 5 rad/s^2); ``bandwidth_hz`` the
    tracker's. :meth:`step` takes the target as one array ``(x_d, dx_d, ddx_d)`` (3n,) and
    returns the command buffer ``(x, dx, ddx, q, dq, f)`` (3n + 3m,), overwritten by the next
    call; nothing is allocated per step. ``counts`` tallies the codes."""

    def __init__(self, machine: Machine, dt: float, margin: float = 0.02,
                 accel_max: np.ndarray | None = None, bandwidth_hz: float = 2.0,
                 braking: float = 0.5) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"the guard's tick must be > 0 s, got {dt:g}")
        n, m = machine.n_dof, machine.n_legs
        self.machine = machine
        self.dt = float(dt)
        self.margin = float(margin)
        self.lim = machine.limits(margin)
        self.lim_fallback = machine.limits(0.5 * margin)
        self.lim_true = machine.limits(0.0)
        amax = np.full(n, 5.0) if accel_max is None else np.asarray(accel_max, np.float64)
        if amax.shape != (n,) or not np.all(amax > 0):
            raise ValueError(f"accel_max needs {n} values > 0, got {amax}")
        w = 2.0 * math.pi * bandwidth_hz
        self.gp = np.concatenate([[dt, w * w, 2.0 * w, 2e-3, 2e-2, braking, 0.25], amax])
        self.accel_max = amax
        self._S = np.zeros(4 * n + 2)
        self.target = np.zeros(3 * n)
        self.out = np.zeros(3 * n + 3 * m)
        self._J = np.zeros((m, n))
        self._work = np.zeros(machine.work_size + n)   # the kernel's scratch, then the guard's braking
        self._sc = np.zeros(11 * n + 3 * m)
        self.counts = np.zeros(len(CODE_NAMES), np.int64)
        self._kernel = _kernel_for(machine.evaluate)
        self.x, self.dx, self.ddx = self.out[0:n], self.out[n:2 * n], self.out[2 * n:3 * n]
        o = 3 * n
        self.q, self.dq, self.f = self.out[o:o + m], self.out[o + m:o + 2 * m], self.out[o + 2 * m:]
        self.reset(machine.park)

    def reset(self, x: np.ndarray, synced: bool = False) -> None:
        """At rest at ``x``; out of sync (the next targets are tracked until joined) unless
        ``synced`` (the next target starts at ``x`` at rest: passed through from the start)."""
        n = self.machine.n_dof
        self._S[:] = 0.0
        self._S[:n] = x
        self.target[:] = 0.0
        self.target[:n] = x
        self.step(self.target)
        self._S[2 * n] = 2.0 if synced else 0.0
        self.counts[:] = 0

    def unsync(self) -> None:
        """The target jumps (a new source): track it instead of passing it through."""
        self._S[2 * self.machine.n_dof] = 0.0

    @property
    def in_sync(self) -> bool:
        """Passing the target through (joined, the join's offset faded out)."""
        return self._S[2 * self.machine.n_dof] == 2.0

    def step(self, target: np.ndarray) -> np.ndarray:
        code = self._kernel(self.machine.theta, self.lim, self.lim_fallback,
                            self.lim_true, self.gp, self._S, target,
                           self._J, self._work, self._sc, self.out)
        self.counts[code] += 1
        self.last_code = code
        return self.out


def guard_motion(machine: Machine, t: np.ndarray, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
                 margin: float = 0.02) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """An offline motion (N, n) at times ``t`` (N,) through the guard, sample by sample (each step
    over its own interval); starts in sync at rest at ``x[0]`` (where a cued flight starts).
    Returns the guarded ``x, dx, ddx`` and the guard's code per sample (N,)."""
    t = np.asarray(t, np.float64)
    n = machine.n_dof
    dt = np.diff(t)
    g = Guard(machine, float(np.median(dt)) if dt.size else 0.01, margin)
    g.reset(np.asarray(x[0], np.float64), synced=True)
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
