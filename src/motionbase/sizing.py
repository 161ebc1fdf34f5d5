"""Actuator and joint sizing: peak forces, speeds, power, stroke and reactions along a motion.

The table is the machine's (its part ``sizing``, :mod:`motionbase.machines.rph3.sizing`); this module
asks for it and formats it."""

from __future__ import annotations

import numpy as np

from .trajectory import Trajectory

__all__ = ["sizing_table", "sizing_table_stewart", "format_sizing"]


def sizing_table(params, traj: Trajectory) -> dict:
    """Per leg: peak push and pull force, peak speed, acceleration and mechanical power ``|f dq|``,
    stroke used (and its share of ``legs.length_range``), the margin to every given limit of that leg;
    ``within_limits`` (what ``motionbase check`` means, from the same margins) and ``violated``; the peak
    joint reactions (Pinocchio route). Any machine's parameters: the machine's part ``sizing``."""
    from .machines import part

    return part(params, "sizing").sizing_table(params, traj)


def sizing_table_stewart(sp, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """:func:`sizing_table` along poses ``x`` with rates ``dx`` and accelerations ``ddx`` (the old name of
    the six-axis call)."""
    return sizing_table(sp, Trajectory(np.arange(len(x), dtype=float), x, dx, ddx))


def _unit(name: str, units: dict | None = None) -> str:
    """A margin's unit by its limit's first word: the machine's (the table's ``units``), else the UPS
    legs'."""
    if units and name.split()[0] in units:
        return units[name.split()[0]]
    return {"length_range": "m", "base_cone": "rad", "platform_cone": "rad", "speed_max": "m/s",
            "force_range": "N", "interference": "m", "heave_range": "m", "attitude_range": "rad",
            "singular": ""}[name.split()[0]]


def format_sizing(table: dict) -> str:
    """The sizing table as text. A machine whose actuator is not a linear leg says so in its table:
    ``labels`` (the columns' headers), ``units`` (each limit's margin unit, by its first word) and
    ``optional_limits`` (the line printed when no optional limit is given)."""
    cols = ("push_N", "pull_N", "speed_m_s", "acceleration_m_s2", "power_W", "length_min_m",
            "length_max_m", "stroke_m")
    labels, units = table.get("labels", {}), table.get("units")
    lines = ["leg " + "".join(f"{labels.get(c, c):>19}" for c in cols)]
    for row in table["legs"]:
        lines.append(f"{row['leg']:>3} " + "".join(f"{row[c]:>19.4g}" for c in cols))
    margins = [row["margins"] for row in table["legs"]]
    if any(margins):
        lines += ["", "smallest margin to each given limit over the motion (negative = violated):"]
        for i, m in enumerate(margins):
            parts = [f"{k}: {v:.4g} {_unit(k, units)}" for k, v in m.items()]
            lines.append(f"  leg {i + 1}: " + "; ".join(parts))
    else:
        lines += ["", table.get("optional_limits", "no optional limit given (legs.length_range, force_range, "
                                                   "speed_max, diameter, joints.*)")]
    lines += ["", "within every limit: yes" if table["within_limits"] else
              "within every limit: no (" + ", ".join(table["violated"]) + ")"]
    j = table["joints"]
    lines += ["", "peak spherical-joint force [N]: "
              + ", ".join(f"leg {i + 1}: {v:.1f}" for i, v in enumerate(j["spherical_N"]))]
    if "central_force_N" in j:
        lines += [f"peak central-leg force [N]: {j['central_force_N']:.1f}",
                  f"peak central-leg moment about O [N m]: {j['central_moment_at_O_Nm']:.1f}"]
    return "\n".join(lines)
