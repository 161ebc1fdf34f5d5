"""The Stewart platform's workspace: every pose limit of ``docs/model.md`` per leg, and excursions.

A pose is inside when ``z`` of ``M`` is in ``geometry.heave_range``, ``|roll|, |pitch| < 90 deg``
(``attitude_range``), every given limit holds (``length_range leg N``, ``base_cone leg N``: the angle
of the leg to ``Z0``; ``platform_cone leg N``: to the platform normal ``R e_z``; ``interference legs
N-M``: the leg axes ``b_i -> A_i`` at least ``legs.diameter`` apart) and the homogeneous Jacobian
``J diag(1, 1, 1, L, L, L)^-1`` (``L = r_p``) has a condition number below ``geometry.singular_cond``
(``singular``). Margins are positive inside, in each limit's unit.

**Excursions** (:func:`excursions`): from neutral along one DOF alone, each way, the first pose
outside: stepped out by 1 % of a generous range, then bisected to ``tol`` on the closed-form
geometry (IK and the margins above are closed form).
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import inverse_kinematics, jacobian
from .params import DOF_NAMES, StewartParameters

__all__ = ["pose_margins", "is_inside", "inside_batch", "binding_limit", "excursions"]


def _segment_distance(p1, q1, p2, q2) -> float:
    """Shortest distance between the segments ``p1 q1`` and ``p2 q2`` (Lumelsky's clamped method)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    c, b = d1 @ r, d1 @ d2
    den = a * e - b * b
    s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 1e-18 else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t, s = 0.0, min(max(-c / a, 0.0), 1.0)
    elif t > 1.0:
        t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    return float(np.linalg.norm(p1 + d1 * s - (p2 + d2 * t)))


def pose_margins(sp: StewartParameters, x) -> dict[str, float]:
    """Every pose limit's margin at ``x`` (6,), by the spec's name (positive inside)."""
    P = sp.shared
    x = np.asarray(x, float)
    k = inverse_kinematics(sp, x)
    out = {"heave_range": float(min(x[2] - sp.heave_range[0], sp.heave_range[1] - x[2])),
           "attitude_range": float(math.pi / 2 - max(abs(x[3]), abs(x[4])))}
    q, u, R = k["q"], k["u"], k["R"]
    if P.length_range is not None:
        for i in range(6):
            out[f"length_range leg {i + 1}"] = float(min(q[i] - P.length_range[0], P.length_range[1] - q[i]))
    if P.base_cone_deg is not None:
        lim = math.radians(P.base_cone_deg)
        for i in range(6):
            out[f"base_cone leg {i + 1}"] = lim - math.acos(min(1.0, max(-1.0, u[i, 2])))
    if P.platform_cone_deg is not None:
        lim = math.radians(P.platform_cone_deg)
        n = R[:, 2]
        for i in range(6):
            out[f"platform_cone leg {i + 1}"] = lim - math.acos(min(1.0, max(-1.0, float(u[i] @ n))))
    if P.diameter is not None:
        A = x[:3] + k["r"]
        b = sp.base_points
        for i in range(6):
            for j in range(i + 1, 6):
                gap = _segment_distance(b[i], A[i], b[j], A[j])
                out[f"interference legs {i + 1}-{j + 1}"] = gap - P.diameter
    J = jacobian(sp, x) @ np.diag([1, 1, 1, 1 / sp.platform_radius, 1 / sp.platform_radius,
                                   1 / sp.platform_radius])
    sv = np.linalg.svd(J, compute_uv=False)
    cond = sv[0] / sv[-1] if sv[-1] > 0 else math.inf
    out["singular"] = float(P.singular_cond - cond)
    return out


def is_inside(sp: StewartParameters, x) -> bool:
    return min(pose_margins(sp, x).values()) >= 0.0


def binding_limit(sp: StewartParameters, x) -> str:
    """The name of the limit with the smallest margin at ``x``."""
    m = pose_margins(sp, x)
    return min(m, key=m.get)


def excursions(sp: StewartParameters, tol: float = 1e-12) -> dict[str, dict]:
    """Per DOF (``surge .. yaw``): ``excursion`` [low, high] of that coordinate alone from neutral
    (absolute values), ``limited_by`` the limit met at each end (module docstring)."""
    x0 = sp.neutral_pose
    if not is_inside(sp, x0):
        raise ValueError(f"the neutral pose is outside the workspace ({binding_limit(sp, x0)})")
    out = {}
    span = (2.0, 2.0, 2.0, math.pi / 2, math.pi / 2, math.pi)
    for j, name in enumerate(DOF_NAMES):
        ends, why = [], []
        for sign in (-1.0, 1.0):
            step = 0.01 * span[j]
            lo, hi = 0.0, None
            s = step
            while s <= span[j] + 1e-12:
                x = x0.copy()
                x[j] += sign * s
                if not is_inside(sp, x):
                    hi = s
                    break
                lo = s
                s += step
            if hi is None:
                ends.append(x0[j] + sign * span[j])
                why.append("none within the search range")
                continue
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                x = x0.copy()
                x[j] += sign * mid
                if is_inside(sp, x):
                    lo = mid
                else:
                    hi = mid
            x = x0.copy()
            x[j] += sign * hi
            ends.append(float(x0[j] + sign * lo))
            why.append(binding_limit(sp, x))
        out[name] = {"excursion": ends, "limited_by": why}
    return out


def _segment_distances(p1, q1, p2, q2) -> np.ndarray:
    """:func:`_segment_distance` over a batch (N, 3) of segment pairs."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = (d1 * d1).sum(1), (d2 * d2).sum(1), (d2 * r).sum(1)
    c, b = (d1 * r).sum(1), (d1 * d2).sum(1)
    den = a * e - b * b
    s = np.where(den > 1e-18, np.clip((b * f - c * e) / np.where(den > 1e-18, den, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e
    s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(p1 + d1 * s[:, None] - (p2 + d2 * t[:, None]), axis=1)


def inside_batch(sp: StewartParameters, X: np.ndarray) -> np.ndarray:
    """:func:`is_inside` for poses ``X`` (N, 6), vectorised (the same limits, the same formulas)."""
    P = sp.shared
    X = np.atleast_2d(np.asarray(X, float))
    roll, pitch, yaw = X[:, 3], X[:, 4], X[:, 5]
    cr, sr, cp, spi = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    # R = Rz Rx Ry, row by row
    R = np.empty((X.shape[0], 3, 3))
    R[:, 0, 0] = cy * cp - sy * sr * spi
    R[:, 0, 1] = -sy * cr
    R[:, 0, 2] = cy * spi + sy * sr * cp
    R[:, 1, 0] = sy * cp + cy * sr * spi
    R[:, 1, 1] = cy * cr
    R[:, 1, 2] = sy * spi - cy * sr * cp
    R[:, 2, 0] = -cr * spi
    R[:, 2, 1] = sr
    R[:, 2, 2] = cr * cp
    r = np.einsum("nij,kj->nki", R, sp.platform_points)          # (N, 6, 3)
    A = X[:, None, :3] + r
    d = A - sp.base_points[None]
    q = np.linalg.norm(d, axis=2)
    u = d / q[..., None]
    ok = (X[:, 2] >= sp.heave_range[0]) & (X[:, 2] <= sp.heave_range[1])
    ok &= (np.abs(roll) < np.pi / 2) & (np.abs(pitch) < np.pi / 2)
    if P.length_range is not None:
        ok &= np.all((q >= P.length_range[0]) & (q <= P.length_range[1]), axis=1)
    if P.base_cone_deg is not None:
        ok &= np.all(np.arccos(np.clip(u[..., 2], -1, 1)) <= np.radians(P.base_cone_deg), axis=1)
    if P.platform_cone_deg is not None:
        cosang = np.einsum("nki,ni->nk", u, R[:, :, 2])
        ok &= np.all(np.arccos(np.clip(cosang, -1, 1)) <= np.radians(P.platform_cone_deg), axis=1)
    if P.diameter is not None:
        b = sp.base_points
        for i in range(6):
            for j in range(i + 1, 6):
                n = X.shape[0]
                bi, bj = np.broadcast_to(b[i], (n, 3)), np.broadcast_to(b[j], (n, 3))
                gap = _segment_distances(bi, A[:, i], bj, A[:, j])
                ok &= gap >= P.diameter
    # singular: the homogeneous Jacobian's condition number
    E = np.zeros((X.shape[0], 3, 3))
    E[:, 0, 0], E[:, 1, 0] = cy, sy
    E[:, 0, 1], E[:, 1, 1], E[:, 2, 1] = -sy * cr, cy * cr, sr
    E[:, 2, 2] = 1.0
    J = np.concatenate([u, np.einsum("nki,nil->nkl", np.cross(r, u), E)], axis=2)
    J[:, :, 3:] /= sp.platform_radius
    sv = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore"):
        cond = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
    ok &= cond <= P.singular_cond
    return ok
