"""From the neutral pose: excursions along each axis, speed and acceleration envelope, force capability."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..ups import _accel_bounds
from .fast import _JIT, _forces
from .margins import (
    _FHI,
    _FLO,
    _NPOSE,
    _VMAX,
    AXES,
    POSE_LIMITS,
    WorkspaceError,
    WorkspaceModel,
    _binding,
    _feasible,
    _poses,
    check_poses,
    limit_margins,
)


@nb.njit(**_JIT)
def _excursion(th, lim, x0, d, step, reach, tol, out):
    """Largest ``s`` in ``[0, reach]`` with ``x0 + s d`` in the workspace on the whole segment
    from ``x0``: a scan in ``step`` then bisection to ``tol``. ``out`` gets the pose just
    outside; returns ``s`` (``reach`` when nothing stops it)."""
    P, E, Q = np.empty(9), np.empty(9), np.empty(3)
    x = x0.copy()
    lo, hi = 0.0, -1.0
    s = 0.0
    while s < reach:
        s_next = min(reach, s + step)
        for j in range(3):
            x[j] = x0[j] + s_next * d[j]
        if not _feasible(th, lim, x[0], x[1], x[2], P, E, Q):
            lo, hi = s, s_next
            break
        s = s_next
    if hi < 0.0:
        out[:] = x
        return reach
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        for j in range(3):
            x[j] = x0[j] + mid * d[j]
        if _feasible(th, lim, x[0], x[1], x[2], P, E, Q):
            lo = mid
        else:
            hi = mid
    for j in range(3):
        x[j] = x0[j] + hi * d[j]
    out[:] = x
    return lo


@nb.njit(**_JIT)
def _reach_many(th, lim, x0, D, step, reach, tol, S):
    out = np.empty(3)
    for k in range(D.shape[0]):
        S[k] = _excursion(th, lim, x0, D[k], step, reach, tol, out)


@nb.njit(**_JIT)
def _static_and_capability(th, x, f0, A, J, tau, col):
    """Static leg forces ``f0`` at pose ``x`` and ``A`` (3x3) with ``f = A ddx + f0`` at rest."""
    _forces(th, x[0], x[1], x[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, J, tau, f0)
    for j in range(3):
        _forces(th, x[0], x[1], x[2], 0.0, 0.0, 0.0, 1.0 if j == 0 else 0.0, 1.0 if j == 1 else 0.0,
                1.0 if j == 2 else 0.0, J, tau, col)
        for i in range(3):
            A[i, j] = col[i] - f0[i]


@nb.njit(**_JIT)
def _capability_many(th, flo, fhi, X, F0, AMIN, AMAX):
    J, tau, col, f0 = np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3)
    A, res = np.empty((3, 3)), np.empty(4)
    for n in range(X.shape[0]):
        _static_and_capability(th, X[n], f0, A, J, tau, col)
        F0[n, :] = f0
        for j in range(3):
            _accel_bounds(f0, A, flo, fhi, j, res)
            AMIN[n, j], AMAX[n, j] = res[0], res[1]


#: Scan steps of the excursions (m, rad, rad) before bisection; fine enough that a
#: limit's infeasible band is never stepped over (the narrowest, singular_cond around a
#: type-II singularity, is caught by the sign of det J_x in any case).
EXCURSION_STEP = (0.005, math.radians(0.5), math.radians(0.5))


def _reach(model: WorkspaceModel, axis: int, sign: float, x0: np.ndarray) -> float:
    if axis == 0:
        lo, hi = model.params.heave_range
        return float((hi - x0[0]) if sign > 0 else (x0[0] - lo)) + 1.0
    return float(0.5 * math.pi - sign * x0[axis]) + 0.1


def excursions(model: WorkspaceModel, neutral: np.ndarray | None = None, tol: float = 1e-12) -> dict:
    """From the neutral pose, along each axis alone, the smallest and largest reachable value.

    Per axis ``{"excursion": [lo, hi], "excursion_limited_by": [name, name]}`` (m or rad):
    the segment from neutral to each end is inside the workspace; just beyond it the named
    limit is violated. Found by a scan (:data:`EXCURSION_STEP`) and bisection to ``tol``.
    """
    x0 = _start(model, neutral)
    out: dict = {}
    beyond = np.empty(3)
    for axis, name in enumerate(AXES):
        ends, names = [], []
        for sign in (-1.0, 1.0):
            d = np.zeros(3)
            d[axis] = sign
            s = _excursion(model.theta, model.lim, x0, d, EXCURSION_STEP[axis],
                           _reach(model, axis, sign, x0), tol, beyond)
            ends.append(float(x0[axis] + sign * s))
            names.append(_violated_name(model, beyond))
        out[name] = {"excursion": ends, "excursion_limited_by": names}
    return out


def reach_along(model: WorkspaceModel, directions: np.ndarray, step: float, x0: np.ndarray | None = None,
                reach: float = 1e3, tol: float = 1e-12) -> np.ndarray:
    """For each direction ``d`` (K, 3) in task coordinates, the largest ``s`` with the segment
    from ``x0`` (default neutral) to ``x0 + s d`` inside the workspace (scan in ``step``, then
    bisection to ``tol``); the heave range and +-90 deg always stop it."""
    x = _start(model, x0)
    D = np.ascontiguousarray(np.atleast_2d(np.asarray(directions, dtype=np.float64)))
    S = np.empty(D.shape[0])
    _reach_many(model.theta, model.lim, x, D, float(step), float(reach), float(tol), S)
    return S


def _violated_name(model: WorkspaceModel, x: np.ndarray) -> str:
    m = limit_margins(model, x)[0]
    inv_l = 1.0 / model.characteristic_length
    return POSE_LIMITS[int(_binding(m, inv_l))]


def _start(model: WorkspaceModel, neutral: np.ndarray | None) -> np.ndarray:
    x0 = model.neutral if neutral is None else np.asarray(neutral, dtype=np.float64)
    if x0.shape != (3,) or not np.isfinite(x0).all():
        raise ValueError(f"neutral pose must be 3 finite numbers, got {np.asarray(x0).tolist()}")
    if not check_poses(model, x0).feasible[0]:
        m = limit_margins(model, x0)[0]
        bad = ", ".join(POSE_LIMITS[k] for k in range(_NPOSE) if not m[k] >= 0)
        raise WorkspaceError(f"the pose ({x0[0]:g} m, {x0[1]:g} rad, {x0[2]:g} rad) is outside the "
                             f"workspace: {bad}")
    return np.array(x0, dtype=np.float64)


def static_forces(model: WorkspaceModel, x: np.ndarray) -> np.ndarray:
    """Leg forces (N, 3) that hold poses ``x`` at rest (gravity, full dynamics)."""
    return capability_arrays(model, x)[0]


def capability_arrays(model: WorkspaceModel, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static forces (N, 3) and the acceleration interval per axis at rest, ``a_min, a_max``
    (N, 3), with every leg force inside ``legs.force_range`` (``-inf, inf`` without it)."""
    X = _poses(x)
    n = X.shape[0]
    F0, AMIN, AMAX = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    _capability_many(model.theta, model.lim[_FLO], model.lim[_FHI], X, F0, AMIN, AMAX)
    return F0, AMIN, AMAX


def acceleration_capability(model: WorkspaceModel, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Most negative and most positive acceleration (N, 3) along each axis at rest at poses
    ``x``, all leg forces inside ``legs.force_range`` (m/s^2, rad/s^2; NaN where the pose
    cannot even be held)."""
    _, amin, amax = capability_arrays(model, x)
    return amin, amax


def envelope(model: WorkspaceModel, neutral: np.ndarray | None = None) -> dict:
    """Speed and acceleration per axis at the neutral pose, and the legs that limit them.

    - velocity: ``dq = J_x[:, j] v``, so ``v_max = speed_max / max_i |J_x[i, j]|``;
    - acceleration at rest: the leg forces are affine in ``ddx``, ``f = A ddx + f0``
      (``f0`` static, ``A e_j`` from the library's inverse dynamics,
      :func:`motionbase.fast.leg_forces`, gravity and leg masses included), so along axis
      ``j`` each leg bounds ``a`` by ``(f_lim - f0_i)/A_ij``; the interval is their
      intersection. ``null`` where the limit is not given.
    """
    x0 = _start(model, neutral)
    from .kinematics import task_jacobian

    J = task_jacobian(model.params, x0)[0]
    vmax = model.lim[_VMAX]
    f0, A = np.empty(3), np.empty((3, 3))
    _static_and_capability(model.theta, x0, f0, A, np.empty((3, 3)), np.empty(3), np.empty(3))
    res = np.empty(4)
    out = {}
    for j, name in enumerate(AXES):
        row: dict = {"velocity_max": None, "velocity_limited_by": None,
                     "acceleration": None, "acceleration_limited_by": None}
        if np.isfinite(vmax):
            leg = int(np.argmax(np.abs(J[:, j])))
            row["velocity_max"] = float(vmax / abs(J[leg, j]))
            row["velocity_limited_by"] = f"speed_max leg {leg + 1}"
        if np.isfinite(model.lim[_FLO]) or np.isfinite(model.lim[_FHI]):
            _accel_bounds(f0, A, model.lim[_FLO], model.lim[_FHI], j, res)
            if np.isnan(res[0]):
                raise WorkspaceError(f"the neutral pose cannot be held: force_range leg {int(res[2]) + 1} "
                                     f"(static force {f0[int(res[2])]:.1f} N)")
            row["acceleration"] = [float(res[0]), float(res[1])]
            row["acceleration_limited_by"] = [None if res[k] < 0 else f"force_range leg {int(res[k]) + 1}"
                                              for k in (2, 3)]
        out[name] = row
    out["static_forces_N"] = f0.tolist()
    return out


