"""The rotary hexapod's workspace: every pose limit of ``docs/model.md`` per leg, and excursions.

A pose is inside when ``z`` of ``M`` is in ``geometry.heave_range``, ``|roll|, |pitch| < 90 deg``
(``attitude_range``, where the Euler-rate map stays regular), every leg assembles (``assembly leg N``:
margin ``sqrt(M^2 + N^2) - |L|``, m), every crank angle is in ``cranks.angle_range`` (``angle_range leg
N``, rad), every transmission angle is below ``cranks.transmission_max_deg`` (``transmission leg N``,
rad), and the homogeneous Jacobian ``J~ = J diag(1, 1, 1, 1/L, 1/L, 1/L)`` (``L = platform_radius``) has a
condition number below ``geometry.singular_cond`` on the neutral pose's branch (``singular``). Along a
motion also ``speed_max leg N`` (``|dtheta_i|``, rad/s) and ``torque_range leg N`` (N m). Margins are
positive inside, in each limit's unit; a limit a leg that does not assemble cannot have is ``-inf``.

**Excursions** (:func:`excursions`): from neutral along one DOF alone, each way, the first pose outside:
stepped out by 1 % of a generous range, then bisected to ``tol`` on the closed-form geometry.
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import (  # noqa: F401 (the pose test lives beside the kinematics that need it)
    FORCES_SINGULAR_COND,
    HEAVE_TOLERANCE,
    branch_sign,
    check_forces_workspace,
    homogeneous_condition,
    legs_batch,
    pose_text,
    wrench_matrix,
)
from .params import DOF_NAMES, RotaryParameters

__all__ = ["margins_batch", "motion_margins", "pose_margins", "is_inside", "inside_batch", "binding_limit",
           "excursions", "check_forces_workspace", "branch_sign", "pose_text", "FORCES_SINGULAR_COND",
           "HEAVE_TOLERANCE"]


def margins_batch(rp: RotaryParameters, X: np.ndarray) -> dict[str, np.ndarray]:
    """Every pose limit's margin (N,) for poses ``X`` (N, 6), by the spec's name (positive inside): the
    one definition of the limits that :func:`pose_margins`, :func:`is_inside` and :func:`inside_batch`
    read."""
    X = np.atleast_2d(np.asarray(X, float))
    k = legs_batch(rp, X, check=False)
    ok = k["ok"]
    out = {"heave_range": np.minimum(X[:, 2] - rp.heave_range[0], rp.heave_range[1] - X[:, 2]),
           "attitude_range": math.pi / 2 - np.maximum(np.abs(X[:, 3]), np.abs(X[:, 4]))}
    m = k["rho"] - np.abs(k["L"])
    out.update({f"assembly leg {i + 1}": m[:, i] for i in range(6)})
    if rp.angle_range is not None:
        lo, hi = rp.angle_range
        th = k["theta"]
        m = np.where(ok, np.minimum(th - lo, hi - th), -np.inf)
        out.update({f"angle_range leg {i + 1}": m[:, i] for i in range(6)})
    if rp.transmission_max_deg is not None:
        mu = np.arccos(np.clip(k["nd"], -1.0, 1.0))
        m = np.where(ok, math.radians(rp.transmission_max_deg) - mu, -np.inf)
        out.update({f"transmission leg {i + 1}": m[:, i] for i in range(6)})
    cond = homogeneous_condition(rp, k=k)
    with np.errstate(invalid="ignore"):
        det = np.linalg.det(np.nan_to_num(wrench_matrix(k)))
    sign = branch_sign(rp)
    beyond = ~(det * sign > 0) if sign != 0 else ~(np.abs(det) > 0)
    out["singular"] = np.where(beyond, -np.inf, rp.shared.singular_cond - cond)
    return out


def motion_margins(rp: RotaryParameters, X: np.ndarray, DX: np.ndarray, F: np.ndarray | None = None
                   ) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Every limit's margin along a motion, ``M`` (N, k) with the names of its columns: the pose limits
    (:func:`margins_batch`), then ``speed_max leg 1..6`` (``dtheta = J dx``) when the file gives it, then
    ``torque_range leg 1..6`` for the torques ``F`` (N, 6; the caller's route) when given and the file has a
    torque range; and the crank rates ``dtheta`` (N, 6)."""
    X = np.atleast_2d(np.asarray(X, float))
    DX = np.atleast_2d(np.asarray(DX, float))
    pose = margins_batch(rp, X)
    names, cols = list(pose), list(pose.values())
    dth = legs_batch(rp, X, DX, check=False)["dtheta"]
    if rp.speed_max is not None:
        names += [f"speed_max leg {i + 1}" for i in range(6)]
        cols += [np.where(np.isfinite(dth[:, i]), rp.speed_max - np.abs(dth[:, i]), -np.inf)
                 for i in range(6)]
    if F is not None and rp.torque_range is not None:
        lo, hi = rp.torque_range
        names += [f"torque_range leg {i + 1}" for i in range(6)]
        cols += [np.where(np.isfinite(F[:, i]), np.minimum(F[:, i] - lo, hi - F[:, i]), -np.inf)
                 for i in range(6)]
    return np.stack(cols, 1), names, dth


def pose_margins(rp: RotaryParameters, x) -> dict[str, float]:
    """Every pose limit's margin at ``x`` (6,), by the spec's name (positive inside)."""
    return {k: float(v[0]) for k, v in margins_batch(rp, np.asarray(x, float)[None]).items()}


def inside_batch(rp: RotaryParameters, X: np.ndarray) -> np.ndarray:
    """Whether each pose of ``X`` (N, 6) is inside every pose limit."""
    return np.logical_and.reduce([m >= 0.0 for m in margins_batch(rp, X).values()])


def is_inside(rp: RotaryParameters, x) -> bool:
    return bool(inside_batch(rp, np.asarray(x, float)[None])[0])


def binding_limit(rp: RotaryParameters, x) -> str:
    """The name of the limit with the smallest margin at ``x``."""
    m = pose_margins(rp, x)
    return min(m, key=m.get)


def excursions(rp: RotaryParameters, tol: float = 1e-12) -> dict[str, dict]:
    """Per DOF (``surge .. yaw``): ``excursion`` [low, high] of that coordinate alone from neutral (absolute
    values), ``limited_by`` the limit met at each end (module docstring)."""
    x0 = rp.neutral_pose
    if not is_inside(rp, x0):
        raise ValueError(f"the neutral pose is outside the workspace ({binding_limit(rp, x0)})")
    out = {}
    span = (1.0, 1.0, 1.0, math.pi / 2, math.pi / 2, math.pi)
    for j, name in enumerate(DOF_NAMES):
        ends, why = [], []
        for sign in (-1.0, 1.0):
            steps = 0.01 * span[j] * np.arange(1, 101)
            X = np.tile(x0, (steps.size, 1))
            X[:, j] += sign * steps
            bad = np.flatnonzero(~inside_batch(rp, X))
            if bad.size == 0:
                ends.append(float(x0[j] + sign * span[j]))
                why.append("none within the search range")
                continue
            hi = steps[bad[0]]
            lo = steps[bad[0] - 1] if bad[0] > 0 else 0.0
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                x = x0.copy()
                x[j] += sign * mid
                if is_inside(rp, x):
                    lo = mid
                else:
                    hi = mid
            x = x0.copy()
            x[j] += sign * hi
            ends.append(float(x0[j] + sign * lo))
            why.append(binding_limit(rp, x))
        out[name] = {"excursion": ends, "limited_by": why}
    return out
