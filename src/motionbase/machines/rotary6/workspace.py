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
stepped out by 1 % of a generous range, then bisected to ``tol`` on the closed-form geometry. **Envelope**
(:func:`envelope`): at rest at neutral, each DOF's rate that first brings a crank to ``speed_max`` and the
acceleration interval that keeps every motor torque in ``torque_range``.

This is the room's part ``workspace``; its interface (the same names in every room) is
:mod:`motionbase.machines.rph3.workspace`'s. Here ``AXES`` are the DOF names ``surge .. yaw``,
``LIMIT_KINDS`` the kinds of pose limit (the first word of each limit's name), the binding limit the one
of the smallest margin, :func:`singular_determinant` ``det J_w`` of the rods' unit wrenches,
:func:`static_forces` the motor torques at rest (N m) and :func:`nearest_singularity` the nearest ``det
J_w = 0`` (``None`` for the example's geometry: its legs stop assembling before one).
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
from .params import DOF_NAMES, DOF_UNITS, RotaryParameters

#: the axes of the excursion and envelope tables, and their units
AXES = DOF_NAMES
AXIS_UNITS = DOF_UNITS

__all__ = ["AXES", "AXIS_UNITS", "envelope", "margins_batch", "motion_margins", "pose_margins", "is_inside",
           "inside_batch", "binding_limit", "excursions", "check_forces_workspace", "branch_sign",
           "pose_text", "FORCES_SINGULAR_COND", "HEAVE_TOLERANCE",
           "LIMIT_KINDS", "characteristic_length", "binding_kinds", "singular_determinant", "static_forces",
           "nearest_singularity"]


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


def envelope(rp: RotaryParameters) -> dict[str, dict]:
    """Per DOF at rest at the neutral pose: ``velocity_max`` (``cranks.speed_max / max_i |J_ia|``, ``J =
    dtheta/dx``: the rate of that coordinate alone that first brings a crank to its speed limit) with the
    crank that limits it, and ``acceleration`` [min, max] (that coordinate's acceleration alone that keeps
    every motor torque of ``tau = tau0 + A_a s`` in ``cranks.torque_range``; ``tau0`` the static torques,
    ``A_a`` the torques of a unit acceleration less ``tau0``, both by the Newton-Euler route of
    :func:`.dynamics.motor_torques`) with the motors that limit each end. ``None`` where the file gives no
    such limit. The names and shapes of :func:`motionbase.machines.stewart6.workspace.envelope`."""
    from .dynamics import motor_torques
    from .kinematics import jacobian

    x0 = rp.neutral_pose
    J = jacobian(rp, x0)
    X = np.tile(x0, (7, 1))
    DDX = np.zeros((7, 6))
    DDX[1:] = np.eye(6)
    tau = motor_torques(rp, X, np.zeros((7, 6)), DDX)
    f0, A = tau[0], (tau[1:] - tau[0]).T
    out = {}
    for a, name in enumerate(DOF_NAMES):
        row: dict = {"velocity_max": None, "velocity_limited_by": None, "acceleration": None,
                     "acceleration_limited_by": None}
        if rp.speed_max is not None:
            col = np.abs(J[:, a])
            leg = int(np.argmax(col))
            row["velocity_max"] = float(rp.speed_max / col[leg]) if col[leg] > 0 else math.inf
            row["velocity_limited_by"] = f"speed_max leg {leg + 1}"
        if rp.torque_range is not None:
            lo_f, hi_f = rp.torque_range
            lo, hi, why = -math.inf, math.inf, [None, None]
            for i in range(6):
                if A[i, a] == 0.0:
                    continue
                b1, b2 = (lo_f - f0[i]) / A[i, a], (hi_f - f0[i]) / A[i, a]
                if min(b1, b2) > lo:
                    lo, why[0] = min(b1, b2), f"torque_range leg {i + 1}"
                if max(b1, b2) < hi:
                    hi, why[1] = max(b1, b2), f"torque_range leg {i + 1}"
            row["acceleration"], row["acceleration_limited_by"] = [float(lo), float(hi)], why
        out[name] = row
    return out


# ---------------------------------------------------------------------------
# what the workspace drawings, the viewer and the machine comparison ask (the interface of
# :mod:`motionbase.machines.rph3.workspace`)
# ---------------------------------------------------------------------------
#: the kinds of pose limit (the first word of each limit's name, docs/model.md), what the workspace
#: drawings colour by (36 per-leg names are too many colours to tell)
LIMIT_KINDS = ("heave_range", "attitude_range", "assembly", "angle_range", "transmission", "singular")


def characteristic_length(rp: RotaryParameters) -> float:
    """``L = platform_radius`` of the homogeneous Jacobian (:func:`.kinematics.homogeneous_condition`)."""
    return float(rp.characteristic_length)


def binding_kinds(rp: RotaryParameters, X: np.ndarray) -> np.ndarray:
    """Per pose of ``X`` (N, 6): the kind (index of :data:`LIMIT_KINDS`) of the limit with the smallest
    margin (:func:`margins_batch`), -1 where every limit holds. Where a leg does not assemble its crank
    angle and transmission have no margin (``-inf``): the smallest finite margin binds there (the
    assembly, or a limit broken further), and a ``-inf`` alone (beyond a type-II singularity, on another
    branch) binds where every finite margin holds."""
    m = margins_batch(rp, X)
    names = list(m)
    M = np.stack([m[k] for k in names], 1)
    finite = np.where(np.isfinite(M), M, np.inf)
    pick = np.where(finite.min(axis=1) < 0, np.argmin(finite, axis=1), np.argmin(M, axis=1))
    kind = np.array([LIMIT_KINDS.index(k.split(" ")[0]) for k in names])[pick]
    kind[M.min(axis=1) >= 0] = -1
    return kind


def singular_determinant(rp: RotaryParameters, X: np.ndarray) -> np.ndarray:
    """``det J_w`` (N,) of the rods' unit wrenches (:func:`.kinematics.wrench_matrix`, rows ``[n_i^T, (r_i
    x n_i)^T]``): zero at the mechanism's type-II singularities (the platform moves with the cranks
    locked); NaN where a leg does not assemble."""
    X = np.atleast_2d(np.asarray(X, float))
    k = legs_batch(rp, X, check=False)
    Jw = wrench_matrix(k)
    good = np.isfinite(Jw).all(axis=(1, 2))
    det = np.full(X.shape[0], np.nan)
    if good.any():
        det[good] = np.linalg.det(Jw[good])
    return det


def static_forces(rp: RotaryParameters, X: np.ndarray) -> np.ndarray:
    """The motor torques (N, 6) (N m) that hold poses ``X`` (N, 6) at rest
    (:func:`.dynamics.motor_torques`, the Newton-Euler route; NaN where a leg does not assemble or the
    rods' wrenches are singular)."""
    from .dynamics import motor_torques

    X = np.atleast_2d(np.asarray(X, float))
    with np.errstate(invalid="ignore"):
        return motor_torques(rp, X, check=False)


def nearest_singularity(rp: RotaryParameters, directions: int = 1500, steps: int = 120, seed: int = 0
                        ) -> dict | None:
    """The type-II singularity (``det J_w = 0``, :func:`singular_determinant`) nearest to the neutral pose
    in the homogeneous metric ``sqrt(|dp|^2 + L^2 |dtheta|^2)`` (``L = platform_radius``), searched as the
    Stewart platform's (:func:`motionbase.machines.stewart6.workspace.nearest_singularity`): inside the
    heave range with ``|roll|, |pitch| < 90 deg``, ``|yaw| <= 180 deg`` and at most 3 m (homogeneous)
    away, along ``directions`` rays (the twelve axis directions and random ones, seeded), each up to the
    first pose where a leg no longer assembles; the first sign change of ``det J_w`` bisected, then the
    nearest such pose polished by SLSQP on ``det J_w = 0`` (kept when every leg assembles there and it is
    nearer). ``None`` when no ray meets one. Returns the ``pose``, ``distance_m`` and ``sigma_min`` and
    ``sigma_max`` of ``J_w diag(1, 1, 1, 1/L, 1/L, 1/L)`` there, and how many rays met one."""
    from scipy.optimize import minimize

    x0 = rp.neutral_pose
    L = float(rp.platform_radius)
    rng = np.random.default_rng(seed)
    D = rng.standard_normal((max(0, directions - 12), 6))
    D = np.vstack([np.eye(6), -np.eye(6), D])
    D /= np.linalg.norm(D, axis=1)[:, None]
    scale = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
    lo, hi = rp.heave_range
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
        return singular_determinant(rp, X)

    s = np.linspace(0.0, 1.0, steps)[None, :] * smax[:, None]
    X = x0 + s[..., None] * D[:, None, :] * scale
    v = det(X.reshape(-1, 6)).reshape(s.shape)
    sign0 = np.sign(v[:, :1])
    # each ray up to the first pose where a leg does not assemble (no determinant there)
    assembled = np.cumprod(np.isfinite(v), axis=1).astype(bool)
    change = assembled & (np.sign(v) == -sign0)
    hit = change.any(axis=1)
    idx = np.argmax(change, axis=1)
    a, b = s[np.arange(s.shape[0]), np.maximum(idx - 1, 0)], s[np.arange(s.shape[0]), idx]
    # a ray that stops assembling between two samples of one sign: its last assembled pose, bisected, may
    # lie beyond a sign change (det J_w turns close to where a crank and its rod align)
    last = assembled.sum(axis=1) - 1
    edge = ~hit & (last < steps - 1)
    if edge.any():
        rr = np.flatnonzero(edge)
        inner, outer = s[rr, last[rr]], s[rr, last[rr] + 1]
        for _ in range(50):
            mid = 0.5 * (inner + outer)
            fine = np.isfinite(det(x0 + mid[:, None] * D[rr] * scale))
            inner, outer = np.where(fine, mid, inner), np.where(fine, outer, mid)
        turned = np.sign(det(x0 + inner[:, None] * D[rr] * scale)) == -sign0[rr, 0]
        rr = rr[turned]
        hit[rr] = True
        a[rr], b[rr] = s[rr, last[rr]], inner[turned]
    if not hit.any():
        return None
    rows = np.flatnonzero(hit)
    a, b = a[rows], b[rows]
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

    def on_surface(x):
        value = float(det(x[None])[0])
        return value / d0 if math.isfinite(value) else 1.0

    res = minimize(lambda x: float(np.sum(w * (x - x0) ** 2)), best, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": on_surface}], options={"ftol": 1e-14, "maxiter": 300})
    cand = res.x
    d_best = float(np.sqrt(np.sum(w * (best - x0) ** 2)))
    d_cand = float(np.sqrt(np.sum(w * (cand - x0) ** 2)))
    at = float(det(cand[None])[0])
    ok = res.success and math.isfinite(at) and abs(at) < 1e-9 * d0 and d_cand <= d_best
    x = cand if ok else best
    Jh = wrench_matrix(legs_batch(rp, x[None], check=False))[0]
    Jh[:, 3:] /= L
    sv = np.linalg.svd(Jh, compute_uv=False)
    return {"pose": x.tolist(), "distance_m": float(np.sqrt(np.sum(w * (x - x0) ** 2))),
            "sigma_min": float(sv[-1]), "sigma_max": float(sv[0]), "rays_that_met_one": int(rows.size),
            "rays": int(D.shape[0])}
