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

This is the room's part ``workspace``; its interface (the same names in every room) is
:mod:`motionbase.machines.rph3.workspace`'s. Here ``AXES`` are the DOF names ``surge .. yaw``,
``LIMIT_KINDS`` the kinds of pose limit (the first word of each limit's name: 36 per-leg names are too
many colours to tell), the binding limit the one of the smallest margin, and
:func:`singular_determinant` ``det J_w`` (:func:`twist_jacobian_batch`).
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import (  # noqa: F401 (the pose test lives beside the kinematics that need it)
    _BOUND6,
    FORCES_SINGULAR_COND,
    HEAVE_TOLERANCE,
    branch_sign,
    check_forces_workspace,
    jacobian_batch,
    legs_batch,
    pose_text,
)
from .params import DOF_NAMES, DOF_UNITS, StewartParameters

__all__ = ["AXES", "AXIS_UNITS", "LIMIT_KINDS", "characteristic_length", "binding_kinds",
           "singular_determinant", "static_forces", "margins_batch", "motion_margins", "pose_margins",
           "is_inside", "inside_batch", "binding_limit", "excursions", "envelope", "twist_jacobian_batch",
           "nearest_singularity", "check_forces_workspace", "branch_sign", "pose_text",
           "FORCES_SINGULAR_COND", "HEAVE_TOLERANCE"]


AXES = DOF_NAMES
AXIS_UNITS = DOF_UNITS
#: the kinds of pose limit (docs/model.md), what the workspace drawings colour by
LIMIT_KINDS = ("heave_range", "attitude_range", "length_range", "base_cone", "platform_cone",
               "interference", "singular")


def characteristic_length(sp: StewartParameters) -> float:
    """``L = r_p`` (``geometry.platform_radius``)."""
    return float(sp.platform_radius)


def _segment_distances(p1, q1, p2, q2) -> np.ndarray:
    """Shortest distances between the segments ``p1 q1`` and ``p2 q2``, a batch (N, 3) of pairs
    (Lumelsky's clamped method)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = (d1 * d1).sum(1), (d2 * d2).sum(1), (d2 * r).sum(1)
    c, b = (d1 * r).sum(1), (d1 * d2).sum(1)
    den = a * e - b * b
    s = np.where(den > 1e-18, np.clip((b * f - c * e) / np.where(den > 1e-18, den, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e
    s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(p1 + d1 * s[:, None] - (p2 + d2 * t[:, None]), axis=1)


#: the legs' 15 pairs (i < j), as two index arrays
_PAIRS = tuple(np.array(a) for a in zip(*[(i, j) for i in range(6) for j in range(i + 1, 6)], strict=True))


def margins_batch(sp: StewartParameters, X: np.ndarray) -> dict[str, np.ndarray]:
    """Every pose limit's margin (N,) for poses ``X`` (N, 6), by the spec's name (positive inside):
    the one definition of the limits that :func:`pose_margins`, :func:`is_inside` and
    :func:`inside_batch` read."""
    P = sp.shared
    X = np.atleast_2d(np.asarray(X, float))
    n = X.shape[0]
    roll, pitch = X[:, 3], X[:, 4]
    R, r, u, q = legs_batch(sp, X)
    A = X[:, None, :3] + r
    out = {"heave_range": np.minimum(X[:, 2] - sp.heave_range[0], sp.heave_range[1] - X[:, 2]),
           "attitude_range": math.pi / 2 - np.maximum(np.abs(roll), np.abs(pitch))}
    if P.length_range is not None:
        m = np.minimum(q - P.length_range[0], P.length_range[1] - q)
        out.update({f"length_range leg {i + 1}": m[:, i] for i in range(6)})
    if P.base_cone_deg is not None:
        m = math.radians(P.base_cone_deg) - np.arccos(np.clip(u[..., 2], -1, 1))
        out.update({f"base_cone leg {i + 1}": m[:, i] for i in range(6)})
    if P.platform_cone_deg is not None:
        cosang = np.einsum("nki,ni->nk", u, R[:, :, 2])
        m = math.radians(P.platform_cone_deg) - np.arccos(np.clip(cosang, -1, 1))
        out.update({f"platform_cone leg {i + 1}": m[:, i] for i in range(6)})
    if P.diameter is not None:   # the 15 pairs of legs in one batch (pair-major: pair k is rows k n ...)
        b = sp.base_points
        I, J = _PAIRS
        bi, bj = np.repeat(b[I], n, 0), np.repeat(b[J], n, 0)
        Ai, Aj = A[:, I].transpose(1, 0, 2).reshape(-1, 3), A[:, J].transpose(1, 0, 2).reshape(-1, 3)
        gap = _segment_distances(bi, Ai, bj, Aj).reshape(len(I), n) - P.diameter
        for k, (i, j) in enumerate(zip(I, J, strict=True)):
            out[f"interference legs {i + 1}-{j + 1}"] = gap[k]
    # singular: the homogeneous Jacobian's condition number (omega = E dtheta, as omega_map)
    J = jacobian_batch(sp, X)
    J[:, :, 3:] /= sp.platform_radius
    sv = np.linalg.svd(J, compute_uv=False)
    with np.errstate(divide="ignore"):
        cond = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
    out["singular"] = P.singular_cond - cond
    return out


def motion_margins(sp: StewartParameters, X: np.ndarray, DX: np.ndarray, F: np.ndarray | None = None
                   ) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Every limit's margin along a motion, ``M`` (N, k) with the names of its columns: the pose limits
    (:func:`margins_batch`), then ``speed_max leg 1..6`` (``dq = J dx``) when the file gives it, then
    ``force_range leg 1..6`` for the leg forces ``F`` (N, 6; the caller's route) when given and the file
    has a force range; and the leg rates ``dq`` (N, 6)."""
    from .kinematics import leg_rates_batch

    P = sp.shared
    X = np.atleast_2d(np.asarray(X, float))
    DX = np.atleast_2d(np.asarray(DX, float))
    pose = margins_batch(sp, X)
    names, cols = list(pose), list(pose.values())
    dq = leg_rates_batch(sp, X, DX)
    if P.speed_max is not None:
        names += [f"speed_max leg {i + 1}" for i in range(6)]
        cols += [P.speed_max - np.abs(dq[:, i]) for i in range(6)]
    if F is not None and P.force_range is not None:
        lo, hi = P.force_range
        names += [f"force_range leg {i + 1}" for i in range(6)]
        cols += [np.minimum(F[:, i] - lo, hi - F[:, i]) for i in range(6)]
    return np.stack(cols, 1), names, dq


def pose_margins(sp: StewartParameters, x) -> dict[str, float]:
    """Every pose limit's margin at ``x`` (6,), by the spec's name (positive inside)."""
    return {k: float(v[0]) for k, v in margins_batch(sp, np.asarray(x, float)[None]).items()}


def inside_batch(sp: StewartParameters, X: np.ndarray) -> np.ndarray:
    """Whether each pose of ``X`` (N, 6) is inside every pose limit."""
    return np.logical_and.reduce([m >= 0.0 for m in margins_batch(sp, X).values()])


def is_inside(sp: StewartParameters, x) -> bool:
    return bool(inside_batch(sp, np.asarray(x, float)[None])[0])


def binding_limit(sp: StewartParameters, x) -> str:
    """The name of the limit with the smallest margin at ``x``."""
    m = pose_margins(sp, x)
    return min(m, key=m.get)


def binding_kinds(sp: StewartParameters, X: np.ndarray) -> np.ndarray:
    """Per pose of ``X`` (N, 6): the kind (index of :data:`LIMIT_KINDS`) of the limit with the smallest
    margin (:func:`margins_batch`), -1 where every limit holds."""
    m = margins_batch(sp, X)
    names = list(m)
    M = np.stack([m[k] for k in names], 1)
    kind = np.array([LIMIT_KINDS.index(k.split(" ")[0]) for k in names])[np.argmin(M, axis=1)]
    kind[M.min(axis=1) >= 0] = -1
    return kind


def singular_determinant(sp: StewartParameters, X: np.ndarray) -> np.ndarray:
    """``det J_w`` (N,) (:func:`twist_jacobian_batch`): zero at the mechanism's type-II singularities."""
    return np.linalg.det(twist_jacobian_batch(sp, X))


def static_forces(sp: StewartParameters, X: np.ndarray) -> np.ndarray:
    """The leg forces (N, 6) that hold poses ``X`` (N, 6) at rest (:func:`.kinematics.leg_forces`)."""
    from .kinematics import leg_forces

    return np.array([leg_forces(sp, x) for x in np.atleast_2d(np.asarray(X, float))])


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
            steps = 0.01 * span[j] * np.arange(1, 101)     # the scan, in one batch
            X = np.tile(x0, (steps.size, 1))
            X[:, j] += sign * steps
            bad = np.flatnonzero(~inside_batch(sp, X))
            if bad.size == 0:
                ends.append(x0[j] + sign * span[j])
                why.append("none within the search range")
                continue
            hi = steps[bad[0]]
            lo = steps[bad[0] - 1] if bad[0] > 0 else 0.0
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


def envelope(sp: StewartParameters) -> dict[str, dict]:
    """Per DOF at rest at the neutral pose: ``velocity_max`` (``legs.speed_max / max_i |J_ia|``, the rate
    of that coordinate alone that first brings a leg to its speed limit) with the leg that limits it, and
    ``acceleration`` [min, max] (that coordinate's acceleration alone that keeps every leg force of
    ``f = f0 + A_a s`` in ``legs.force_range``; ``f0`` the static forces, ``A_a`` the forces of a unit
    acceleration less ``f0``, both by the 13-body virtual power of :func:`.kinematics.leg_forces`) with
    the legs that limit each end. ``None`` where the file gives no such limit."""
    from .kinematics import jacobian, leg_forces

    P = sp.shared
    x0 = sp.neutral_pose
    J = jacobian(sp, x0)
    zero = np.zeros(6)
    f0 = leg_forces(sp, x0, zero, zero)
    A = np.stack([leg_forces(sp, x0, zero, np.eye(6)[j]) - f0 for j in range(6)], 1)
    out = {}
    for a, name in enumerate(DOF_NAMES):
        row: dict = {"velocity_max": None, "velocity_limited_by": None, "acceleration": None,
                     "acceleration_limited_by": None}
        if P.speed_max is not None:
            col = np.abs(J[:, a])
            leg = int(np.argmax(col))
            row["velocity_max"] = float(P.speed_max / col[leg]) if col[leg] > 0 else math.inf
            row["velocity_limited_by"] = f"speed_max leg {leg + 1}"
        if P.force_range is not None:
            lo_f, hi_f = P.force_range
            lo, hi, why = -math.inf, math.inf, [None, None]
            for i in range(6):
                if A[i, a] == 0.0:
                    continue
                b1, b2 = (lo_f - f0[i]) / A[i, a], (hi_f - f0[i]) / A[i, a]
                if min(b1, b2) > lo:
                    lo, why[0] = min(b1, b2), f"force_range leg {i + 1}"
                if max(b1, b2) < hi:
                    hi, why[1] = max(b1, b2), f"force_range leg {i + 1}"
            row["acceleration"], row["acceleration_limited_by"] = [float(lo), float(hi)], why
        out[name] = row
    return out


def twist_jacobian_batch(sp: StewartParameters, X: np.ndarray) -> np.ndarray:
    """``J_w`` (N, 6, 6) at poses ``X`` (N, 6): ``dq = J_w [v; omega]``, rows ``[e_i^T, (r_i x e_i)^T]``. Its
    determinant vanishes at the mechanism's type-II singularities; ``J = dq/dx = J_w diag(I, E)`` also where
    the Euler-rate map ``E`` does (``det E = cos(roll)``), which is the coordinates', not the machine's."""
    _, r, u, _ = legs_batch(sp, X)
    return np.concatenate([u, np.cross(r, u)], axis=2)


def nearest_singularity(sp: StewartParameters, directions: int = 1500, steps: int = 120, seed: int = 0
                        ) -> dict | None:
    """The type-II singularity (``det J_w = 0``, :func:`twist_jacobian_batch`: the platform moves with the
    legs locked) nearest to the neutral pose in the homogeneous metric ``sqrt(|dp|^2 + L^2 |dtheta|^2)``
    (``L = r_p``), searched inside the heave range with ``|roll|, |pitch| < 90 deg``, ``|yaw| <= 180 deg``
    and at most 3 m (homogeneous) away: along ``directions`` rays (the twelve axis directions and random
    ones, seeded) the first sign change of ``det J_w``, bisected, then the nearest such pose polished by
    SLSQP on ``det J_w = 0``. The rays sample a 5-sphere, so the distance is an upper bound of the true one
    that the polish brings down to a local minimum. ``None`` when no ray meets one. Returns the ``pose``,
    ``distance_m`` and ``sigma_min`` of ``J_w diag(1, 1, 1, 1/L, 1/L, 1/L)`` there."""
    from scipy.optimize import minimize

    x0 = sp.neutral_pose
    L = sp.platform_radius
    rng = np.random.default_rng(seed)
    D = rng.standard_normal((max(0, directions - 12), 6))
    D = np.vstack([np.eye(6), -np.eye(6), D])
    D /= np.linalg.norm(D, axis=1)[:, None]
    scale = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
    lo, hi = sp.heave_range
    reach = np.full(D.shape[0], 3.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        up, down = D[:, 2] > 0, D[:, 2] < 0
        reach[up] = np.minimum(reach[up], (hi - x0[2]) / D[up, 2])
        reach[down] = np.minimum(reach[down], (lo - x0[2]) / D[down, 2])
        for j, top in ((3, 0.5 * math.pi), (4, 0.5 * math.pi), (5, math.pi)):
            m = D[:, j] != 0
            reach[m] = np.minimum(reach[m], (top - np.sign(D[m, j]) * x0[j]) * L / np.abs(D[m, j]))
    smax = reach * (1 - 1e-9)

    def det(X):
        return np.linalg.det(twist_jacobian_batch(sp, X))

    s = np.linspace(0.0, 1.0, steps)[None, :] * smax[:, None]
    X = x0 + s[..., None] * D[:, None, :] * scale
    v = det(X.reshape(-1, 6)).reshape(s.shape)
    sign0 = np.sign(v[:, :1])
    change = np.sign(v) != sign0
    hit = change.any(axis=1)
    if not hit.any():
        return None
    rows = np.flatnonzero(hit)
    idx = np.argmax(change, axis=1)[rows]
    a, b = s[rows, idx - 1], s[rows, idx]
    for _ in range(60):
        mid = 0.5 * (a + b)
        same = np.sign(det(x0 + mid[:, None] * D[rows] * scale)) == sign0[rows, 0]
        a, b = np.where(same, mid, a), np.where(same, b, mid)
    dist = 0.5 * (a + b)
    k = int(np.argmin(dist))
    best = x0 + dist[k] * D[rows[k]] * scale
    w = np.array([1.0, 1.0, 1.0, L * L, L * L, L * L])
    d0 = abs(float(det(x0[None])[0]))
    bounds = [(None, None), (None, None), (lo, hi), (-0.5 * math.pi, 0.5 * math.pi),
              (-0.5 * math.pi, 0.5 * math.pi), (-math.pi, math.pi)]
    res = minimize(lambda x: float(np.sum(w * (x - x0) ** 2)), best, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": lambda x: float(det(x[None])[0]) / d0}],
                   options={"ftol": 1e-14, "maxiter": 300})
    cand = res.x
    d_best = float(np.sqrt(np.sum(w * (best - x0) ** 2)))
    d_cand = float(np.sqrt(np.sum(w * (cand - x0) ** 2)))
    ok = res.success and abs(float(det(cand[None])[0])) < 1e-9 * d0 and d_cand <= d_best
    x = cand if ok else best
    Jh = twist_jacobian_batch(sp, x[None])[0]
    Jh[:, 3:] /= L
    sv = np.linalg.svd(Jh, compute_uv=False)
    return {"pose": x.tolist(), "distance_m": float(np.sqrt(np.sum(w * (x - x0) ** 2))),
            "sigma_min": float(sv[-1]), "rays_that_met_one": int(rows.size), "rays": int(D.shape[0])}
