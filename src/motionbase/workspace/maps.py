"""The workspace on a grid: reachable set, volume, binding limits, dexterity, static forces, capability."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._machine import compiled_part


@dataclass(frozen=True)
class WorkspaceGrid:
    """The workspace sampled at cell centres of ``heave_range x (-pi/2, pi/2)^2``.

    Arrays are shaped (nh, nphi, npsi): ``feasible`` (every limit holds), ``reachable``
    (feasible and connected to the neutral pose through feasible cells), ``binding``
    (index into :data:`POSE_LIMITS`), ``cond`` of ``J~``, ``boundary`` (reachable with a
    neighbour that is not), ``static_force`` (..., 3) leg forces that hold the pose and
    ``acc_min, acc_max`` (..., 3) the acceleration available per axis at rest (NaN outside
    the reachable set), ``trace_h`` (nphi, npsi) of eq. (23). ``limits`` and ``axes``: the names the
    indices of ``binding`` and the last axis of the force arrays stand for (the machine's).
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
    limits: tuple[str, ...] = ()
    axes: tuple[str, ...] = ()

    @property
    def cell_volume(self) -> float:
        """m rad^2 of one cell."""
        return float((self.h[1] - self.h[0]) * (self.phi[1] - self.phi[0]) * (self.psi[1] - self.psi[0]))

    def summary(self) -> dict:
        r = self.reachable
        cond = self.cond[r]
        names = [self.limits[k] for k in self.binding[self.boundary]]
        counts = {name: names.count(name) for name in dict.fromkeys(names)}
        cap = {}
        for j, axis in enumerate(self.axes):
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


def workspace_grid(model: Any, n: int | tuple[int, int, int] = 41,
                   capability: bool = True) -> WorkspaceGrid:
    """The workspace on an ``n x n x n`` grid (see :class:`WorkspaceGrid`); ``capability=False``
    skips the force maps (four leg-force evaluations per reachable cell)."""
    m = compiled_part(model.params, "margins")
    c = m.grid_cells(model, n)
    H, PHI, PSI, reachable = c.h, c.phi, c.psi, c.reachable
    shape = reachable.shape
    F0 = np.full(shape + (3,), np.nan)
    AMIN, AMAX = np.full(shape + (3,), np.nan), np.full(shape + (3,), np.nan)
    if capability and reachable.any():
        Hg, Pg, Sg = np.meshgrid(H, PHI, PSI, indexing="ij")
        X = np.stack([Hg[reachable], Pg[reachable], Sg[reachable]], -1)
        f0, amin, amax = compiled_part(model.params, "envelope").capability_arrays(model, X)
        F0[reachable], AMIN[reachable], AMAX[reachable] = f0, amin, amax
    P2, S2 = np.meshgrid(PHI, PSI, indexing="ij")
    trh = m.trace_h(model, np.stack([np.zeros(P2.size), P2.ravel(), S2.ravel()], -1)).reshape(P2.shape)
    return WorkspaceGrid(H, PHI, PSI, c.feasible, reachable, c.binding, c.cond, c.boundary, F0, AMIN, AMAX,
                         trh, tuple(m.POSE_LIMITS), tuple(m.AXES))
