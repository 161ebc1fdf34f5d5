"""A workspace limiter for any machine: the washout's pose pulled in along the ray from neutral, with a
soft knee, so that the cueing keeps itself inside every pose limit and the guard is the net.

For a commanded pose ``x`` with ``d = x - x_n``, the **reach** ``u(x) = 1 / t*`` where ``t*`` is where
the ray ``x_n + t d`` first leaves the machine's pose limits (every one the machine's compiled kernel
checks: strokes, joint cones, interference, heave range, singularity), tightened by ``margin`` (a
share of each range). ``u < 1`` inside, ``u = 1`` on the tightened boundary. Below the ``knee`` the
pose passes unchanged; above it the reach is bent smoothly towards 1,

``u_c = k + (1 - k) tanh((u - k) / (1 - k))``  (``C^1`` at the knee, always below 1),

and the pose, rate and acceleration become ``x_n + lam d``, ``lam dx + lam' d`` and
``lam ddx + 2 lam' dx``, with ``lam = u_c / u`` and ``lam'`` its rate along the motion (a difference
over ``h`` s of the motion ahead). The boundary is found by bisection on ``t``, compiled with the
machine's
kernel (reached by its ``kernel_id``, as the guard reaches it): one evaluation where the pose is far
inside (``x_n + d / k`` passes), 27 near the limits, twice a sample there (``lam`` and ``lam'``).
It knows the poses only: the guard keeps the leg speeds, forces and the
``[motion]`` limits, which a pose pulled in makes smaller, not larger.

Written here rather than taken from a library: the constraint is the machine's own kernel, and the
limiter is one bisection on it (the paper's machine's washout has a fitted polynomial limiter of its
own, :mod:`motionbase.cueing.limiter`).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..jit import JIT as _JIT
from ..machines.base import POSE, SINGULAR
from ..machines.dynamics import evaluate

__all__ = ["ReachLimiter"]

_BISECT = 26      # bisection steps: the boundary to 2^-26 of the ray's length beyond the knee
_H = 0.005        # s: the difference along the motion that gives lam'


@nb.njit(**_JIT)
def _scale(mid, th, lim, xn, d, knee, p, z, J, work, ev):
    """``lam`` for the offset ``d`` (the bisection of the module docstring, compiled: one call)."""
    n = xn.shape[0]
    nonzero = False
    for j in range(n):
        if d[j] != 0.0:
            nonzero = True
    if not nonzero:
        return 1.0
    hi = 1.0 / knee
    for j in range(n):
        p[j] = xn[j] + hi * d[j]
    if not (evaluate(mid, th, lim, p, z, z, J, work, ev) & (POSE | SINGULAR)):
        return 1.0
    lo = 0.0
    for _ in range(_BISECT):
        mid_t = 0.5 * (lo + hi)
        for j in range(n):
            p[j] = xn[j] + mid_t * d[j]
        if evaluate(mid, th, lim, p, z, z, J, work, ev) & (POSE | SINGULAR):
            hi = mid_t
        else:
            lo = mid_t
    u = 1.0 / max(lo, 1e-300)
    if u <= knee:
        return 1.0
    return (knee + (1.0 - knee) * math.tanh((u - knee) / (1.0 - knee))) / u


class ReachLimiter:
    """The limiter of the module docstring for ``machine`` (a :class:`~motionbase.machines.Machine`)."""

    def __init__(self, machine, margin: float, knee: float) -> None:
        if not 0 < knee < 1:
            raise ValueError(f"knee must be between 0 and 1, got {knee:g}")
        self.machine = machine
        self.knee = float(knee)
        self.lim = machine.limits(float(margin))
        n, m = machine.n_dof, machine.n_legs
        self.xn = np.array(machine.neutral, float)
        self._z = np.zeros(n)
        self._J, self._work, self._ev = np.zeros((m, n)), np.zeros(machine.work_size), np.zeros(3 * m)
        self._p = np.zeros(n)
        self.active = 0   # samples pulled in

    def scale(self, d: np.ndarray) -> float:
        """``lam`` for the offset ``d`` from neutral (1 below the knee)."""
        m = self.machine
        return _scale(m.kernel_id, m.theta, self.lim, self.xn, np.ascontiguousarray(d, dtype=np.float64),
                      self.knee, self._p, self._z, self._J, self._work, self._ev)

    def apply(self, x, dx, ddx) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The limited ``x, dx, ddx`` of one sample (module docstring); new arrays."""
        x, dx, ddx = (np.asarray(a, float) for a in (x, dx, ddx))
        d = x - self.xn
        lam = self.scale(d)
        if lam == 1.0:
            ahead = self.scale(d + _H * dx)
            if ahead == 1.0:
                return x.copy(), dx.copy(), ddx.copy()
        self.active += 1
        dlam = (self.scale(d + _H * dx) - lam) / _H
        return self.xn + lam * d, lam * dx + dlam * d, lam * ddx + 2.0 * dlam * dx

    def apply_batch(self, X: np.ndarray, DX: np.ndarray, DDX: np.ndarray):
        """:meth:`apply` on every sample of (N, n) arrays."""
        out = [np.empty_like(np.asarray(A, float)) for A in (X, DX, DDX)]
        for k in range(len(X)):
            out[0][k], out[1][k], out[2][k] = self.apply(X[k], DX[k], DDX[k])
        return tuple(out)
