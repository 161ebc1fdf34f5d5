"""What ``check`` adds to every machine's limits: the ``[motion]`` limits from the poses' own
differences, and the limits between the samples on the cubic spline through the poses."""

from __future__ import annotations

import numpy as np

__all__ = ["MotionBoxes", "motion_rows", "between_rows", "between_text"]


class MotionBoxes:
    """A machine's ``[motion]`` limits by its room's DOF names and defaults, without building it (a
    file checked need not have its neutral pose inside the limits)."""

    def __init__(self, dof_names, dof_units, acceleration_max, jerk_max) -> None:
        self.dof_names, self.dof_units = dof_names, dof_units
        self.acceleration_max, self.jerk_max = acceleration_max, jerk_max

    @classmethod
    def of(cls, params, room) -> MotionBoxes:
        from ..machines import motion_limits

        shared = getattr(params, "shared", params)
        return cls(room.DOF_NAMES, room.DOF_UNITS,
                   motion_limits(shared.acceleration_max, room.ACCELERATION_MAX),
                   motion_limits(shared.jerk_max, room.JERK_MAX))


def motion_rows(boxes: MotionBoxes, t: np.ndarray, x: np.ndarray) -> list[dict]:
    """``acceleration_max`` and ``jerk_max`` exceeded by the poses' own differences, as check rows."""
    from ..motion import motion_limit_violations

    return [v.as_dict(t, 1) for v in motion_limit_violations(boxes, t, x)]


def between_rows(dense: list[dict], rows: list[dict], t: np.ndarray, per: int) -> list[dict]:
    """The limits violated on the spline between the samples and not at them, with the sample rows
    around the first and worst point (rows counted from 1)."""
    seen = {r["limit"] for r in rows}
    out = []
    for d in dense:
        if d["limit"] in seen:
            continue
        first, worst = d["first_row"] // per, d["worst_row"] // per
        out.append({**d, "limit": f"{d['limit']} (between samples)", "first_row": first + 1,
                    "worst_row": worst + 1, "first_t": d["first_t"], "worst_t": d["worst_t"]})
    return out


def between_text(args) -> str:
    return (f"{args.between} points a sample interval on the cubic spline through the poses"
            if args.between else "at the samples only")


