"""Singular poses nearest to neutral: type II (J_x), the 6x6 wrench matrix, and tr H = 0 of eq. (23)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._machine import compiled_part


def singularities(model: Any, directions: int = 600) -> dict:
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
    search within the heave range and ``|phi|, |psi| < pi/2``, by the machine's ray search
    (:func:`motionbase.machines.rph3.margins.closest_on_surface`: rays from neutral, bisection, then an
    SLSQP polish).
    """
    m = compiled_part(model.params, "margins")
    L = model.characteristic_length
    p = model.params

    def det_j(X):
        return m.type_ii_determinant(model, X)

    def log_cond(X):
        return np.log(m.check_poses(model, X).cond) - math.log(p.singular_cond)

    def tr_h(X):
        return m.trace_h(model, X)

    out: dict = {"characteristic_length_m": L, "singular_cond": p.singular_cond}
    hit = m.closest_on_surface(model, det_j, directions)
    if hit is not None:
        x = np.array(hit["pose"])
        sv = np.linalg.svd(m.homogeneous_jacobian(model, x)[0], compute_uv=False)
        sw = np.linalg.svd(m.wrench_matrix(model, x)[0], compute_uv=False)
        # the search may land on the singularity itself (sigma_min exactly 0, seen on an AMD EPYC
        # host): the condition number is then infinite, written as null
        hit.update(sigma_min=float(sv[-1]), sigma_max=float(sv[0]),
                   cond=float(sv[0] / sv[-1]) if sv[-1] > 0 else None,
                   wrench_sigma_min=float(sw[-1]), wrench_cond=float(sw[0] / sw[-1]) if sw[-1] > 0 else None)
    out["type_ii"] = hit
    out["threshold"] = m.closest_on_surface(model, log_cond, directions)
    x0 = model.neutral
    sc = np.linalg.svd(m.wrench_matrix(model, x0)[0][:, 3:], compute_uv=False)
    out["constraint"] = {"sigma_min_at_neutral": float(sc[-1]),
                         "note": "the central leg's constraint wrenches (forces along X0 and Y0 through M, "
                                 "a couple along X0 x y') are orthonormal at every pose: the 6x6 wrench "
                                 "matrix loses rank exactly where J_x does"}
    out["paper_fk_trace_h"] = m.closest_on_surface(model, tr_h, directions)
    return out


