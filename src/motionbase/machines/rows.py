"""The names of a sweep row's numbers, the same layout for every machine (its kernel fills them).

``feasible, binding, binding_margin``; the peak force, then per leg; the peak speed, per leg; the peak
power, per leg; per axis ten columns (excursion ends and the limits stopping them, the speed the leg
speed limit allows, the acceleration interval the force range allows and the limits at its ends);
then one margin per limit. ``*_by`` and ``binding`` hold limit indices, named by the caller.
"""

from __future__ import annotations

__all__ = ["row_columns", "id_columns", "AXIS_COLUMNS"]

#: The ten columns of each axis, in order.
AXIS_COLUMNS = (
    "excursion_min",
    "excursion_max",
    "excursion_min_limited_by",
    "excursion_max_limited_by",
    "velocity_max",
    "velocity_limited_by",
    "acceleration_min",
    "acceleration_max",
    "acceleration_min_limited_by",
    "acceleration_max_limited_by",
)


def row_columns(legs: int, axes: tuple[str, ...], limits: int) -> list[str]:
    """The numbers of a row of a machine with ``legs`` legs, pose ``axes`` and ``limits`` limits."""
    out = ["feasible", "binding", "binding_margin"]
    for what, unit in (("force", "N"), ("speed", "m_s"), ("power", "W")):
        out += [f"peak_{what}_{unit}"] + [f"peak_{what}_leg{i}_{unit}" for i in range(1, legs + 1)]
    out += [f"{a}_{k}" for a in axes for k in AXIS_COLUMNS]
    return out + [f"margin_{k}" for k in range(limits)]


def id_columns(columns: list[str]) -> tuple[str, ...]:
    """The columns that hold limit indices."""
    return tuple(c for c in columns if c.endswith("limited_by") or c == "binding")
