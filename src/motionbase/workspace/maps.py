"""The workspace on a grid: reachable set, volume, binding limits, dexterity, static forces, capability."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..machines.rph3.margins import AXES, POSE_LIMITS, WorkspaceModel, _check_grid, trace_h
from .envelope import capability_arrays


@dataclass(frozen=True)
class WorkspaceGrid:
    """The workspace sampled at cell centres of ``heave_range x (-pi/2, pi/2)^2``.

    Arrays are shaped (nh, nphi, npsi): ``feasible`` (every limit holds), ``reachable``
    (feasible and connected to the neutral pose through feasible cells), ``binding``
    (index into :data:`POSE_LIMITS`), ``cond`` of ``J~``, ``boundary`` (reachable with a
    neighbour that is not), ``static_force`` (..., 3) leg forces that hold the pose and
    ``acc_min, acc_max`` (..., 3) the acceleration available per axis at rest (NaN outside
    the reachable set), ``trace_h`` (nphi, npsi) of eq. (23).
    """

    h: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    feasible: np.ndarray
    reachable: np.ndarray
    binding: np.ndarray
    cond: np.ndarray
    boundary: np.ndarray
    static_force: np.ndarray
    acc_min: np.ndarray
    acc_max: np.ndarray
    trace_h: np.ndarray

    @property
    def cell_volume(self) -> float:
        """m rad^2 of one cell."""
        return float((self.h[1] - self.h[0]) * (self.phi[1] - self.phi[0]) * (self.psi[1] - self.psi[0]))

    def summary(self) -> dict:
        r = self.reachable
        cond = self.cond[r]
        names = [POSE_LIMITS[k] for k in self.binding[self.boundary]]
        counts = {name: names.count(name) for name in dict.fromkeys(names)}
        cap = {}
        for j, axis in enumerate(AXES):
            lo, hi = self.acc_min[..., j][r], self.acc_max[..., j][r]
            cap[axis] = (None if not np.isfinite(lo).any() and not np.isfinite(hi).any() else
                         {"a_min_range": [_num(np.nanmin(lo)), _num(np.nanmax(lo))],
                          "a_max_range": [_num(np.nanmin(hi)), _num(np.nanmax(hi))]})
        return {
            "n": [int(self.h.size), int(self.phi.size), int(self.psi.size)],
            "box": {"heave_m": [float(self.h[0] - 0.5 * (self.h[1] - self.h[0])),
                                float(self.h[-1] + 0.5 * (self.h[1] - self.h[0]))],
                    "roll_rad": [-0.5 * math.pi, 0.5 * math.pi],
                    "pitch_rad": [-0.5 * math.pi, 0.5 * math.pi]},
            "volume_m_rad2": float(r.sum() * self.cell_volume),
            "share_of_box": float(r.mean()),
            "feasible_not_reachable_cells": int((self.feasible & ~r).sum()),
            "boundary_binding_counts": counts,
            "condition_number": None if not cond.size else {
                "min": float(cond.min()), "median": float(np.median(cond)), "max": float(cond.max()),
                "global_conditioning_index": float(np.mean(1.0 / cond))},
            "static_force_max_N": float(np.abs(self.static_force[r]).max()) if r.any() else None,
            "force_capability": cap,
        }


def _num(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def _centres(lo: float, hi: float, n: int) -> np.ndarray:
    edges = np.linspace(lo, hi, n + 1)
    return 0.5 * (edges[:-1] + edges[1:])


def workspace_grid(model: WorkspaceModel, n: int | tuple[int, int, int] = 41,
                   capability: bool = True) -> WorkspaceGrid:
    """The workspace on an ``n x n x n`` grid (see :class:`WorkspaceGrid`); ``capability=False``
    skips the force maps (four leg-force evaluations per reachable cell)."""
    from scipy import ndimage

    nh, nphi, npsi = (n, n, n) if isinstance(n, int) else n
    if min(nh, nphi, npsi) < 2:
        raise ValueError(f"the grid needs at least 2 points per axis, got {nh, nphi, npsi}")
    lo, hi = model.params.heave_range
    H = _centres(lo, hi, nh)
    PHI = _centres(-0.5 * math.pi, 0.5 * math.pi, nphi)
    PSI = _centres(-0.5 * math.pi, 0.5 * math.pi, npsi)
    shape = (nh, nphi, npsi)
    feasible, binding, cond = np.empty(shape, bool), np.empty(shape, np.int8), np.empty(shape)
    _check_grid(model.theta, model.lim, H, PHI, PSI, feasible, binding, cond)
    labels, _ = ndimage.label(feasible)
    x0 = model.neutral
    cell = (int(np.argmin(np.abs(H - x0[0]))), int(np.argmin(np.abs(PHI - x0[1]))),
            int(np.argmin(np.abs(PSI - x0[2]))))
    if labels[cell] == 0:  # the neutral cell's centre is outside: take the nearest feasible cell
        idx = np.argwhere(feasible)
        if idx.size:
            cell = tuple(idx[np.argmin(np.abs(idx - np.array(cell)).sum(axis=1))])
    reachable = (labels == labels[cell]) & (labels > 0)
    inner = ndimage.binary_erosion(reachable, structure=ndimage.generate_binary_structure(3, 1),
                                   border_value=0)
    boundary = reachable & ~inner
    F0 = np.full(shape + (3,), np.nan)
    AMIN, AMAX = np.full(shape + (3,), np.nan), np.full(shape + (3,), np.nan)
    if capability and reachable.any():
        Hg, Pg, Sg = np.meshgrid(H, PHI, PSI, indexing="ij")
        X = np.stack([Hg[reachable], Pg[reachable], Sg[reachable]], -1)
        f0, amin, amax = capability_arrays(model, X)
        F0[reachable], AMIN[reachable], AMAX[reachable] = f0, amin, amax
    P2, S2 = np.meshgrid(PHI, PSI, indexing="ij")
    trh = trace_h(model, np.stack([np.zeros(P2.size), P2.ravel(), S2.ravel()], -1)).reshape(P2.shape)
    return WorkspaceGrid(H, PHI, PSI, feasible, reachable, binding, cond, boundary, F0, AMIN, AMAX, trh)


