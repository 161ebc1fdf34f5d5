"""Singular poses nearest to neutral: type II (J_x), the 6x6 wrench matrix, and tr H = 0 of eq. (23)."""

from __future__ import annotations

import math

import numpy as np

from ..machines.rph3.margins import WorkspaceModel, check_poses, homogeneous_jacobian, trace_h, wrench_matrix


def _fibonacci_directions(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    a = math.pi * (3.0 - math.sqrt(5.0)) * k
    return np.stack([z, r * np.cos(a), r * np.sin(a)], -1)  # (heave, roll, pitch) in homogeneous units


def _surface_along_rays(model: WorkspaceModel, fun, directions: int, steps: int, inside_heave: bool):
    """First zero of ``fun(x)`` (vectorised over (N, 3) poses) along rays from neutral in the
    homogeneous metric ``(dh, L dphi, L dpsi)``; returns candidate poses (K, 3) and distances (K,)."""
    x0 = model.neutral
    L = model.characteristic_length
    D = _fibonacci_directions(directions)
    scale = np.array([1.0, 1.0 / L, 1.0 / L])
    lo, hi = model.params.heave_range
    # how far each ray may go: heave range (or +-2 heave ranges) and |angle| < pi/2
    with np.errstate(divide="ignore", invalid="ignore"):
        lim_h = np.where(D[:, 0] > 0, (hi - x0[0]) / D[:, 0], (lo - x0[0]) / D[:, 0])
        lim_h = np.where(D[:, 0] == 0, np.inf, lim_h)
        if not inside_heave:
            lim_h = 3.0 * lim_h
        lim_a = [np.where(D[:, j] == 0, np.inf,
                          (0.5 * math.pi - np.sign(D[:, j]) * x0[j]) * L / np.abs(D[:, j])) for j in (1, 2)]
    smax = np.minimum(lim_h, np.minimum(*lim_a)) * (1 - 1e-9)
    s = np.linspace(0.0, 1.0, steps)[None, :] * smax[:, None]
    X = x0 + (s[..., None] * D[:, None, :] * scale)
    v = fun(X.reshape(-1, 3)).reshape(s.shape)
    sign0 = np.sign(v[:, :1])
    change = np.sign(v) != sign0
    hit = change.any(axis=1)
    if not hit.any():
        return np.empty((0, 3)), np.empty(0)
    idx = np.argmax(change, axis=1)[hit]
    rows = np.flatnonzero(hit)
    a, b = s[rows, idx - 1], s[rows, idx]
    f0 = sign0[rows, 0]
    for _ in range(60):
        mid = 0.5 * (a + b)
        vm = fun(x0 + mid[:, None] * D[rows] * scale)
        same = np.sign(vm) == f0
        a, b = np.where(same, mid, a), np.where(same, b, mid)
    s_hit = 0.5 * (a + b)
    return x0 + s_hit[:, None] * D[rows] * scale, s_hit


def _closest_on_surface(model: WorkspaceModel, fun, directions: int = 600, steps: int = 240,
                        inside_heave: bool = True) -> dict | None:
    """Pose on ``fun = 0`` nearest to neutral (homogeneous metric): rays, then SLSQP polish."""
    from scipy.optimize import minimize

    X, s = _surface_along_rays(model, fun, directions, steps, inside_heave)
    if not s.size:
        return None
    best = X[int(np.argmin(s))]
    x0 = model.neutral
    L = model.characteristic_length
    w = np.array([1.0, L * L, L * L])
    lo, hi = model.params.heave_range
    bounds = [(lo, hi) if inside_heave else (None, None), (-0.5 * math.pi, 0.5 * math.pi),
              (-0.5 * math.pi, 0.5 * math.pi)]
    res = minimize(lambda x: float(np.sum(w * (x - x0) ** 2)), best, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": lambda x: float(fun(x[None])[0])}],
                   options={"ftol": 1e-16, "maxiter": 200})
    cand = res.x if res.success and abs(float(fun(res.x[None])[0])) < 1e-9 else best
    d_best = float(np.sqrt(np.sum(w * (best - x0) ** 2)))
    d_cand = float(np.sqrt(np.sum(w * (cand - x0) ** 2)))
    x = cand if d_cand <= d_best else best
    return {"pose": x.tolist(), "distance_m": float(min(d_cand, d_best))}


def singularities(model: WorkspaceModel, directions: int = 600) -> dict:
    """Singular poses nearest to neutral, for the physical and for the paper's algorithm.

    - ``type_ii``: ``det J_x = 0`` (the platform moves with locked legs); ``sigma_min`` and
      ``cond`` of ``J~`` there, and of the 6x6 wrench matrix :func:`wrench_matrix`;
    - ``threshold``: the nearest pose where ``cond(J~)`` reaches ``geometry.singular_cond``
      (the workspace's own limit);
    - ``constraint``: the smallest singular value of the central leg's constraint wrenches
      (they are orthonormal at every pose: no constraint singularity);
    - ``paper_fk_trace_h``: the nearest pose with ``tr H = 0``, where eq. (23) divides by zero
      (a singularity of the paper's algorithm only).

    Distances are in the homogeneous metric ``sqrt(dh^2 + L^2 (dphi^2 + dpsi^2))`` (m), the
    search within the heave range and ``|phi|, |psi| < pi/2``.
    """
    from ..machines.rph3.kinematics import task_jacobian

    L = model.characteristic_length
    p = model.params

    def det_j(X):
        return np.linalg.det(task_jacobian(p, X))

    def log_cond(X):
        return np.log(check_poses(model, X).cond) - math.log(p.singular_cond)

    def tr_h(X):
        return trace_h(model, X)

    out: dict = {"characteristic_length_m": L, "singular_cond": p.singular_cond}
    hit = _closest_on_surface(model, det_j, directions)
    if hit is not None:
        x = np.array(hit["pose"])
        sv = np.linalg.svd(homogeneous_jacobian(model, x)[0], compute_uv=False)
        sw = np.linalg.svd(wrench_matrix(model, x)[0], compute_uv=False)
        # the search may land on the singularity itself (sigma_min exactly 0, seen on an AMD EPYC
        # host): the condition number is then infinite, written as null
        hit.update(sigma_min=float(sv[-1]), sigma_max=float(sv[0]),
                   cond=float(sv[0] / sv[-1]) if sv[-1] > 0 else None,
                   wrench_sigma_min=float(sw[-1]), wrench_cond=float(sw[0] / sw[-1]) if sw[-1] > 0 else None)
    out["type_ii"] = hit
    out["threshold"] = _closest_on_surface(model, log_cond, directions)
    x0 = model.neutral
    sc = np.linalg.svd(wrench_matrix(model, x0)[0][:, 3:], compute_uv=False)
    out["constraint"] = {"sigma_min_at_neutral": float(sc[-1]),
                         "note": "the central leg's constraint wrenches (forces along X0 and Y0 through M, "
                                 "a couple along X0 x y') are orthonormal at every pose: the 6x6 wrench "
                                 "matrix loses rank exactly where J_x does"}
    out["paper_fk_trace_h"] = _closest_on_surface(model, tr_h, directions)
    return out


