"""Each machine's compiled rigid-body kernels behind one signature, for the plant and the controllers.

The closed loop (:mod:`motionbase.control`) integrates ``ddx = A(x)^-1 (f - f0(x, dx))`` and its
model-based controllers evaluate the inverse dynamics and the forward kinematics of the measured legs.
Those four questions are the machine's; this module answers them for any machine by a kernel id
(:data:`RPH3`, :data:`STEWART6`, :data:`ROTARY6`), so that the capability kernels above stay generic
over the machine *and* keep numba's on-disk cache (a compiled function passed as an argument makes numba
compile its caller anew in every process: measured, ``cache_hits`` stays empty). A machine adds its id and
one branch to each function here (the third: :data:`ROTARY6`, :mod:`motionbase.machines.rotary6.fast`).

``legs(mid, th, x, dx, q, dq, bias, J, work)``
    leg lengths ``q`` (m,), rates ``dq = J dx``, ``J = dq/dx`` (m, n) and ``bias = ddq`` at ``ddx = 0``.
``affine(mid, th, x, dx, f0, A, work)``
    ``f = A ddx + f0`` (the inverse dynamics is affine in the pose acceleration), ``A`` (m, n).
``forces(mid, th, x, dx, ddx, work, f)``
    the leg forces of the inverse dynamics; returns the determinant of the machine's wrench system.
``fk(mid, th, q, dq, x, dx, J, work, tol, max_iter)``
    Newton forward kinematics from the guess in ``x``; ``dx = J^-1 dq``; returns the iterations or
    -1 (not converged) / -2 (singular).

``evaluate(mid, th, lim, x, dx, ddx, J, work, out)``
    the machine's evaluation kernel (:mod:`motionbase.machines`): legs, leg rates and predicted
    forces into ``out`` and the bit mask of violated limits; what the guard asks every tick.

``work`` is a scratch vector of :data:`WORK_SIZE`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from .rotary6 import fast as fr
from .rph3 import evaluate as _evaluate3
from .rph3 import fast as f3
from .stewart6 import fast as f6
from .ups import _JIT

__all__ = ["RPH3", "STEWART6", "ROTARY6", "WORK_SIZE", "Kernel", "kernel_for", "legs", "affine", "forces",
           "fk",
           "evaluate"]

RPH3, STEWART6, ROTARY6 = 0, 1, 2
WORK_SIZE = f6.WORK_SIZE + 16


@nb.njit(**_JIT)
def evaluate(mid, th, lim, x, dx, ddx, J, work, out):
    if mid == RPH3:
        return _evaluate3(th, lim, x, dx, ddx, J, work, out)
    if mid == ROTARY6:
        return fr.evaluate(th, lim, x, dx, ddx, J, work, out)
    return f6.evaluate(th, lim, x, dx, ddx, J, work, out)


@nb.njit(**_JIT)
def legs(mid, th, x, dx, q, dq, bias, J, work):
    if mid == RPH3:
        f3._legs(th, x, dx, q, dq, bias, J)
    elif mid == ROTARY6:
        fr._legs(th, x, dx, q, dq, bias, J)
    else:
        f6._legs6(th, x, dx, q, dq, bias, J)


@nb.njit(**_JIT)
def affine(mid, th, x, dx, f0, A, work):
    if mid == RPH3:
        f3._affine(th, x, dx, f0, A, work[0:9].reshape((3, 3)), work[9:12], work[12:15])
    elif mid == ROTARY6:
        fr._affine(th, x, dx, f0, A, work)
    else:
        f6._affine6(th, x, dx, f0, A, work)


@nb.njit(**_JIT)
def forces(mid, th, x, dx, ddx, work, f):
    if mid == RPH3:
        return f3._forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], ddx[0], ddx[1], ddx[2],
                          work[0:9].reshape((3, 3)), work[9:12], f)
    if mid == ROTARY6:
        return fr._forces_r6(th, x, dx, ddx, np.sin(x[3]), np.cos(x[3]), np.sin(x[4]), np.cos(x[4]),
                             np.sin(x[5]), np.cos(x[5]), work, f)
    return f6._forces6(th, x, dx, ddx, np.sin(x[3]), np.cos(x[3]), np.sin(x[4]), np.cos(x[4]),
                       np.sin(x[5]), np.cos(x[5]), work, f)


@nb.njit(**_JIT)
def fk(mid, th, q, dq, x, dx, J, work, tol, max_iter):
    if mid == RPH3:
        z = work[32:35]
        z[:] = 0.0
        return f3._fk(th, q, dq, z, x, dx, work[35:38], J, work[0:16], tol, max_iter, 1)
    if mid == ROTARY6:
        return fr._fk(th, q, dq, x, dx, J, work, tol, max_iter)
    return f6._fk6(th, q, dq, x, dx, J, work, tol, max_iter)


@dataclass(frozen=True, eq=False)
class Kernel:
    """One machine's kernels as the closed loop sees them: its id, packed model ``theta``, ``n_dof``
    pose coordinates named ``dof_names`` (in ``dof_units``) and ``n_legs`` legs; ``params`` the
    parameters it was built from."""

    mid: int
    theta: np.ndarray
    n_dof: int
    n_legs: int
    dof_names: tuple[str, ...]
    dof_units: tuple[str, ...]
    params: Any

    def inverse_dynamics(self, x: np.ndarray, dx: np.ndarray | None = None, ddx: np.ndarray | None = None,
                         check: bool = True) -> np.ndarray:
        """The leg forces (m,) at one sample (new array). NaN or infinite values, or another shape than
        (n,), raise :class:`~motionbase.errors.InputError` naming the argument (``check=False`` skips
        the finiteness test); the workspace is not tested (the closed loop asks at any pose it is in)."""
        from ..errors import as_sample

        n = self.n_dof
        z = np.zeros(n)
        f = np.zeros(self.n_legs)
        x = as_sample("x", x, n, self.dof_names, check=check)
        dx = z if dx is None else as_sample("dx", dx, n, self.dof_names, check=check)
        ddx = z if ddx is None else as_sample("ddx", ddx, n, self.dof_names, check=check)
        det = forces(self.mid, self.theta, x, dx, ddx, np.zeros(WORK_SIZE), f)
        if not abs(det) > 1e-12 or not np.isfinite(f).all():
            raise ValueError(f"the legs cannot hold the platform at pose {np.round(x, 6).tolist()} "
                             "(singular)")
        return f


def kernel_for(params: Any) -> Kernel:
    """The :class:`Kernel` of a parameter set (:class:`~motionbase.params.Parameters` or
    :class:`~motionbase.machines.stewart6.params.StewartParameters`)."""
    from . import machine_name, rph3, stewart6
    from .rotary6.params import RotaryParameters

    if isinstance(params, RotaryParameters):
        from . import rotary6

        return Kernel(ROTARY6, fr.build_model(params).theta, 6, 6, rotary6.DOF_NAMES, rotary6.DOF_UNITS,
                      params)
    if machine_name(params) == "stewart6":
        return Kernel(STEWART6, f6.build_model(params).theta, 6, 6, stewart6.DOF_NAMES, stewart6.DOF_UNITS,
                      params)
    return Kernel(RPH3, f3.build_model(params).theta, 3, 3, rph3.DOF_NAMES, rph3.DOF_UNITS, params)
