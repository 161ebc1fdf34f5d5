"""The workspace section: the grid check and the excursions with the envelope."""

from __future__ import annotations

import numpy as np

from ..params import Parameters
from .common import SPEC_LIMITS, Entry, time_runs

__all__ = ["section_workspace"]

def section_workspace(params: Parameters, repeats: int, grid: int, add_entry, say) -> dict:
    """Workspace: the grid check (IK + every limit + cond per pose) and excursions + envelope.

    Limits the parameters do not give are taken from :data:`SPEC_LIMITS` (every check runs).
    Agreement: the cheap feasibility test of the excursions (cosines, early exit) against the
    full margins on the grid's poses."""
    from .. import workspace as ws
    from ..workspace.limits import _feasible

    given = {k: (np.array(v) if isinstance(v, tuple) else v) for k, v in SPEC_LIMITS.items()
             if getattr(params, k) is None}
    p = params.replace(**given)
    model = ws.build_workspace(p)
    lo, hi = p.heave_range
    H = np.linspace(lo, hi, grid)
    A = np.linspace(-np.pi / 2, np.pi / 2, grid + 2)[1:-1]
    X = np.ascontiguousarray(np.stack(np.meshgrid(H, A, A, indexing="ij"), -1).reshape(-1, 3))
    say("workspace_grid")
    t_grid, _ = time_runs(lambda: ws.check_poses(model, X), X.shape[0], repeats)
    add_entry(Entry("workspace_grid", "ours",
                     f"workspace check, {grid}^3 grid: IK + every limit + cond, per pose", t_grid))
    say("workspace_envelope")
    t_env, _ = time_runs(lambda: (ws.excursions(model), ws.envelope(model)), 1, repeats)
    add_entry(Entry("workspace_envelope", "ours",
                     "excursions (6 ends, to 1e-12) + envelope at neutral, per machine", t_env))
    P, E, Qs = np.empty(9), np.empty(9), np.empty(3)
    sample = X[:: max(1, X.shape[0] // 20000)]
    cheap = np.array([_feasible(model.theta, model.lim, *x, P, E, Qs) for x in sample])
    full = np.all(ws.limit_margins(model, sample) >= 0, axis=1)
    mismatch = int(np.sum(cheap != full))
    failures = ([f"workspace: the excursions' feasibility test disagrees with the margins at {mismatch} "
                 "poses"] if mismatch else [])
    return {"values": {"workspace_grid_poses_per_s": 1.0 / float(np.median(t_grid)),
                       "workspace_envelope_ms": 1e3 * float(np.median(t_env))},
            "agreement": {"workspace_feasible_mismatches": mismatch,
                          "workspace_poses_compared": int(sample.shape[0]),
                          "workspace_limits_taken_from_spec": sorted(given)},
            "failures": failures}


