"""The workspace report: one JSON-ready dict and a datasheet table."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._machine import compiled_part
from .maps import WorkspaceGrid, workspace_grid
from .singularity import singularities


def workspace_report(model: Any, grid: int = 41, neutral: np.ndarray | None = None,
                     with_grid: WorkspaceGrid | None = None) -> dict:
    """Everything above as one JSON-ready dict (SI units, limit names as in the spec)::

        {"neutral": [h, phi, psi], "limits": {...}, "axes": {axis: {"excursion": [lo, hi],
         "excursion_limited_by": [name, name], "velocity_max": v | None, "velocity_limited_by":
         name | None, "acceleration": [a_min, a_max] | None, "acceleration_limited_by":
         [name, name] | None}}, "grid": {...}, "singularity": {...}}
    """
    e = compiled_part(model.params, "envelope")
    x0 = e._start(model, neutral)
    exc = e.excursions(model, x0)
    env = e.envelope(model, x0)
    axes = {a: {**exc[a], **env[a]} for a in compiled_part(model.params, "margins").AXES}
    g = with_grid if with_grid is not None else workspace_grid(model, grid)
    return {"neutral": x0.tolist(), "limits": model.limits_used(), "axes": axes,
            "static_forces_at_neutral_N": env["static_forces_N"], "grid": g.summary(),
            "singularity": singularities(model)}


def _fmt_pair(values, unit: str, scale: float = 1.0, digits: int = 3, offset: float = 0.0) -> str:
    if values is None:
        return "-"
    lo, hi = ((v - offset) * scale for v in values)
    return f"{lo:+.{digits}g} / {hi:+.{digits}g} {unit}"


def _pose_text(x, deg: float) -> str:
    return (f"h = {x[0]:.4g} m, roll = {round(x[1] * deg, 1) + 0.0:.1f} deg, "
            f"pitch = {round(x[2] * deg, 1) + 0.0:.1f} deg")


def format_report(report: dict) -> str:
    """The envelope as a datasheet table: excursions from neutral, degrees for angles (the JSON
    keeps absolute values in SI units, radians)."""
    deg = 180.0 / math.pi
    x0 = report["neutral"]
    lines = [f"Motion envelope from the neutral pose {_pose_text(x0, deg)}", "",
             f"{'axis':<6} {'excursion from neutral':>24}  {'limited by':<44} {'velocity':>14}  "
             f"{'limited by':<16} {'acceleration at rest':>24}  limited by"]
    for j, (axis, a) in enumerate(report["axes"].items()):
        unit, s, rate = ("m", 1.0, "m/s") if axis == "heave" else ("deg", deg, "deg/s")
        v = "-" if a["velocity_max"] is None else f"+-{a['velocity_max'] * s:.3g} {rate}"
        acc_by = " / ".join(str(n) for n in a["acceleration_limited_by"] or ()) or "-"
        lines.append(f"{axis:<6} {_fmt_pair(a['excursion'], unit, s, 4, x0[j]):>24}  "
                     f"{' / '.join(a['excursion_limited_by']):<44} {v:>14}  "
                     f"{a['velocity_limited_by'] or '-':<16} "
                     f"{_fmt_pair(a['acceleration'], rate + '^2', s):>24}  {acc_by}")
    g = report["grid"]
    lines += ["", f"workspace (grid {'x'.join(map(str, g['n']))} over the heave range x (-90, 90) deg^2): "
                  f"volume {g['volume_m_rad2']:.4g} m rad^2 = {100 * g['share_of_box']:.1f} % of the box"]
    sing = report["singularity"]
    if g["condition_number"]:
        c = g["condition_number"]
        lines.append(f"dexterity cond(J~) (characteristic length {sing['characteristic_length_m']:.4g} m): "
                     f"min {c['min']:.3g}, median {c['median']:.3g}, max {c['max']:.3g}")
    if g["static_force_max_N"] is not None:
        lines.append(f"largest static leg force over the workspace: {g['static_force_max_N']:.0f} N")
    if sing["type_ii"]:
        t = sing["type_ii"]
        lines.append(f"nearest type-II singularity (det J_x = 0): {_pose_text(t['pose'], deg)}, "
                     f"{t['distance_m']:.3g} m from neutral (sigma_min of J~ {t['sigma_min']:.1e})")
    else:
        lines.append("no type-II singularity within the heave range and +-90 deg")
    if sing["threshold"]:
        t = sing["threshold"]
        lines.append(f"nearest pose with cond(J~) = {sing['singular_cond']:g}: {_pose_text(t['pose'], deg)}, "
                     f"{t['distance_m']:.3g} m from neutral")
    if sing["paper_fk_trace_h"]:
        t = sing["paper_fk_trace_h"]
        lines.append(f"nearest tr H = 0 (a singularity of the paper's FK route only, eq. 23): "
                     f"{_pose_text(t['pose'], deg)}, {t['distance_m']:.3g} m from neutral")
    given = report["limits"]["given"]
    lines.append("limits used: " + (", ".join(f"{k} = {v}" for k, v in given.items()) or "none given")
                 + f"; always heave_range, attitude_range, singular (cond > {sing['singular_cond']:g})")
    return "\n".join(lines)
