"""The cueing's last stage: its motion handed to the guard as the machine follows it.

The guard passes a target through untouched only when the target is the state, one tick on, of one
constant-jerk segment from the last command inside the ``[motion]`` acceleration and jerk boxes
(:mod:`motionbase.guard`, *Pass through*). A washout's own output is a continuous motion sampled at
the ticks (its filters integrated by Runge-Kutta with the input held): its jerk changes within a tick,
so the sampled pose, rate and acceleration are not one such segment (at 100 Hz a washout's pose is off
the segment its accelerations give by more than the guard's tolerance, ``1e-2 j_max dt^3``, on 0.4 to
35 % of a drive's samples), and a brisk onset can ask for more jerk than the box holds. Either made the
guard *track* the cueing on 5 to 56 % of a drive's samples, so the guard shaped the motion, not the
cueing.

The shaper makes the cueing's output that motion by construction: per pose coordinate, each tick one
constant-jerk segment from its last output,

    x' = x + v dt + a dt^2/2 + j dt^3/6,   v' = v + a dt + j dt^2/2,   a' = a + j dt,

with the jerk that brings the acceleration after the tick to ``a_d + k_p e_x + k_d e_v`` (``e_x``,
``e_v`` the pose and rate errors to the target after the tick; ``k_p = w^2``, ``k_d = 2 w``,
``w = 2 pi bandwidth_hz``), clipped to ``share`` of the jerk box and so that the acceleration stays
inside ``share`` of its box. On a target that is itself one such segment inside the boxes the errors
give that segment's jerk exactly (the law is the guard's tracker's), so a consistent motion passes
unchanged; a washout's output is followed within micrometres (the errors are its jerk's change
within a tick), and an onset that asks for more jerk or acceleration than ``share`` of the box is
rounded off by the shaper, inside the box, before the guard sees it. ``share`` (default 0.95) leaves
the guard's own boxes 5 % of room.

A target with a non-finite value gives a non-finite output (the guard then brakes, as on any such
target) while the shaper's own state slows to rest; on a tick longer than ``1.25 / w`` the bandwidth is
lowered to ``1.25 / dt`` (above ``w dt`` of about 3.5 the law's error would grow every tick).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..jit import JIT as _JIT

__all__ = ["MotionShaper", "shape_motion", "SHARE", "PRE_SHARE", "BANDWIDTH_HZ"]

#: the share of the [motion] boxes the shaper keeps inside (the guard's are the whole boxes)
SHARE = 0.95
#: the share a six-axis washout's motion keeps before its workspace limiter (its last shaper, after the
#: limiter, keeps no box: it only makes the limited motion one constant-jerk segment a tick,
#: :data:`motionbase.cueing.washout6.FINAL_SHARE`)
PRE_SHARE = 0.9
#: the bandwidth of the shaper's return to the cueing's motion after it rounded an onset off (Hz)
BANDWIDTH_HZ = 2.0

#: the largest ``w dt`` the law runs at: above about 3.5 its error grows a tick (1.7 times at
#: ``w dt = 6.3``: a 2 Hz bandwidth at 2 Hz sampling); at 1.25 it shrinks fastest (0.37 a tick)
_WDT_MAX = 1.25

# parameters: dt, k_p, k_d, then the acceleration box (n) and the jerk box (n), already times SHARE
_P_DT, _P_KP, _P_KD, _P_BOX = 0, 1, 2, 3


@nb.njit(**_JIT)
def _shape_step(p, n, S, T, out):
    """One tick: ``S`` (3n,) the last output ``x, v, a`` (updated), ``T`` (3n,) the target; the output
    into ``out`` (3n,). Returns whether the jerk or acceleration box clipped a coordinate."""
    dt, kp, kd = p[_P_DT], p[_P_KP], p[_P_KD]
    if 0.5 * kd * dt > _WDT_MAX:   # a long tick: the bandwidth lowered to keep the law stable
        w = _WDT_MAX / dt
        kp, kd = w * w, 2.0 * w
    den = dt + kp * dt * dt * dt / 6.0 + kd * dt * dt / 2.0
    clipped = False
    bad = False
    for j in range(n):
        x, v, a = S[j], S[n + j], S[2 * n + j]
        amax, jm = p[_P_BOX + j], p[_P_BOX + n + j]
        xd, vd, ad = T[j], T[n + j], T[2 * n + j]
        if not (math.isfinite(xd) and math.isfinite(vd) and math.isfinite(ad)):
            # nothing to follow: the state slows to rest, and the output is not finite, so the guard
            # brakes as it does on a non-finite target (a finite coast would be followed)
            bad = True
            xd, vd, ad = x + v * dt + 0.5 * a * dt * dt, 0.0, 0.0
        ex = xd - (x + v * dt + 0.5 * a * dt * dt)
        ev = vd - (v + a * dt)
        jj = (ad - a + kp * ex + kd * ev) / den
        lo, hi = max(-jm, (-amax - a) / dt), min(jm, (amax - a) / dt)
        if lo > hi:   # outside the acceleration box (a reset there): back into it at full jerk
            lo = hi = -jm if a > 0.0 else jm
        if jj < lo or jj > hi:
            clipped = True
            jj = min(hi, max(lo, jj))
        out[j] = x + v * dt + 0.5 * a * dt * dt + jj * dt * dt * dt / 6.0
        out[n + j] = v + a * dt + 0.5 * jj * dt * dt
        out[2 * n + j] = a + jj * dt
    for i in range(3 * n):
        S[i] = out[i]
    if bad:
        for i in range(3 * n):
            out[i] = math.nan
    return clipped


@nb.njit(**_JIT)
def _shape_many(p, n, t, X, DX, DDX, OUT, CLIP):
    """Every sample of a motion (``X, DX, DDX`` (N, n) at ``t``), from ``OUT[0]`` (the start)."""
    S = np.empty(3 * n)
    T = np.empty(3 * n)
    o = np.empty(3 * n)
    for i in range(3 * n):
        S[i] = OUT[0, i]
    for k in range(1, t.shape[0]):
        p[_P_DT] = t[k] - t[k - 1]
        for j in range(n):
            T[j], T[n + j], T[2 * n + j] = X[k, j], DX[k, j], DDX[k, j]
        CLIP[k] = _shape_step(p, n, S, T, o)
        for i in range(3 * n):
            OUT[k, i] = o[i]


def _boxes(machine, share: float | None) -> np.ndarray:
    """``share`` of the machine's [motion] boxes; ``None``: no box (the shaper then only makes the motion
    one constant-jerk segment a tick)."""
    from ..guard import motion_boxes

    amax, jmax = motion_boxes(machine)
    if share is None:
        return np.full(2 * amax.size, np.inf)
    return np.concatenate([share * amax, share * jmax])


class MotionShaper:
    """The shaper of one machine at a tick ``dt`` (module docstring): ``step(x, dx, ddx)`` ->
    ``(x, dx, ddx)``, views of one buffer the next call overwrites; ``clipped`` counts the ticks the
    boxes rounded the motion off (``share=None``: no box, one constant-jerk segment a tick only).
    ``machine`` a :class:`~motionbase.machines.Machine` or machine model (its ``[motion]`` limits, or the
    guard's defaults)."""

    def __init__(self, machine, dt: float, share: float | None = SHARE,
                 bandwidth_hz: float = BANDWIDTH_HZ) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"the shaper's tick dt must be > 0 s, got {dt:g}")
        if share is not None and not 0.0 < share <= 1.0:
            raise ValueError(f"share must be a share of the [motion] boxes in (0, 1], got {share:g}")
        w = 2.0 * math.pi * float(bandwidth_hz)
        self.n = int(machine.n_dof)
        self.dt = float(dt)
        self._p = np.concatenate([[dt, w * w, 2.0 * w], _boxes(machine, share)])
        self._S = np.zeros(3 * self.n)
        self._T = np.zeros(3 * self.n)
        self._out = np.zeros(3 * self.n)
        n = self.n
        self.x, self.dx, self.ddx = self._out[:n], self._out[n:2 * n], self._out[2 * n:]
        self.clipped = 0
        self.reset(np.asarray(machine.neutral, float))

    def reset(self, x: np.ndarray, dx: np.ndarray | None = None, ddx: np.ndarray | None = None) -> None:
        """Its last output: ``x`` with rate ``dx`` and acceleration ``ddx`` (default at rest)."""
        n = self.n
        self._S[:n] = x
        self._S[n:2 * n] = 0.0 if dx is None else dx
        self._S[2 * n:] = 0.0 if ddx is None else ddx
        self._out[:] = self._S

    def step(self, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, dt: float | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The next tick's output for the target ``x, dx, ddx`` (``dt``: this tick's length, default
        the shaper's)."""
        n = self.n
        self._p[_P_DT] = self.dt if dt is None else dt
        self._T[:n], self._T[n:2 * n], self._T[2 * n:] = x, dx, ddx
        self.clipped += bool(_shape_step(self._p, n, self._S, self._T, self._out))
        return self.x, self.dx, self.ddx


def shape_motion(machine, t: np.ndarray, X: np.ndarray, DX: np.ndarray, DDX: np.ndarray,
                 share: float = SHARE, bandwidth_hz: float = BANDWIDTH_HZ
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A cued motion (N, n) at times ``t`` through the shaper, starting on its first sample as given:
    the shaped ``X, DX, DDX`` and per sample whether the boxes rounded it off (N,) bool."""
    t = np.ascontiguousarray(t, np.float64)
    n = int(machine.n_dof)
    w = 2.0 * math.pi * float(bandwidth_hz)
    p = np.concatenate([[float(t[1] - t[0]) if t.size > 1 else 0.01, w * w, 2.0 * w], _boxes(machine, share)])
    OUT = np.empty((t.size, 3 * n))
    OUT[0] = np.concatenate([X[0], DX[0], DDX[0]])
    CLIP = np.zeros(t.size, np.bool_)
    _shape_many(p, n, t, np.ascontiguousarray(X, np.float64), np.ascontiguousarray(DX, np.float64),
                np.ascontiguousarray(DDX, np.float64), OUT, CLIP)
    return OUT[:, :n].copy(), OUT[:, n:2 * n].copy(), OUT[:, 2 * n:].copy(), CLIP
