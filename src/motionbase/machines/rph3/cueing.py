"""The paper's machine's part ``cueing``: what the cue's report needs of the machine.

The part's interface (the same names and signatures in every room's ``cueing.py``):

``AXES``
    the pose coordinates spelled out, in the order of ``dof_names`` (figure labels, JSON keys);
``UNRENDERED``
    ``{channel: why}``: the cue channels (``fx, fy, fz, p, q, r``) the machine cannot give the pilot;
``check_neutral(params)``
    raises the room's error (here :class:`~motionbase.params.ParameterError` naming
    ``geometry.neutral``) when the neutral pose is outside the workspace: ``cue`` refuses before any work;
``margins(params, x, dx, ddx) -> dict``
    along a motion ``x, dx, ddx`` (N, n): ``M`` (N, k) the margin of every limit (positive inside, in the
    limit's unit), ``names`` (k,) their names, ``pose`` how many leading columns are pose limits, and the
    legs' lengths, rates and forces ``q``, ``dq``, ``f`` (N, m) (compiled kernel; NaN at singular samples);
``excursions(params) -> dict``
    per axis of :data:`AXES`, ``{"excursion": [lo, hi], "limited_by": [name, name]}``: that coordinate
    alone from neutral, and the limit met at each end;
``leg_limits(params) -> dict``
    ``length_range``, ``force_range`` (``(lo, hi)`` or ``None``) and ``speed_max`` (or ``None``) of the legs.
"""

from __future__ import annotations

import numpy as np

from ...params import Parameters
from .margins import AXES as _AXES

__all__ = ["AXES", "UNRENDERED", "check_neutral", "margins", "excursions", "leg_limits"]

AXES: tuple[str, ...] = _AXES
#: no yaw axis: the yaw rate ``r`` is not given (the roll and pitch rates make a little of it when tilted)
UNRENDERED: dict[str, str] = {"r": "no yaw axis"}


def check_neutral(params: Parameters) -> None:
    """:func:`.margins.build_workspace`, which refuses a neutral pose outside the workspace."""
    from .margins import build_workspace

    build_workspace(params)


def margins(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """:func:`.margins.motion_margins` (columns :data:`.margins.LIMIT_NAMES`, the pose limits first)."""
    from .margins import LIMIT_NAMES, POSE_LIMITS, build_workspace, motion_margins

    M, raw = motion_margins(build_workspace(params), x, dx, ddx)
    return {"M": M, "names": list(LIMIT_NAMES), "pose": len(POSE_LIMITS), "q": raw["q"], "dq": raw["dq"],
            "f": raw["f"]}


def excursions(params: Parameters) -> dict:
    """:func:`.envelope.excursions` of the workspace model, keyed by :data:`AXES`."""
    from .envelope import excursions as ex
    from .margins import build_workspace

    table = ex(build_workspace(params))
    return {a: {"excursion": list(table[a]["excursion"]),
                "limited_by": list(table[a]["excursion_limited_by"])} for a in AXES}


def leg_limits(params: Parameters) -> dict:
    """The file's ``legs.length_range``, ``legs.force_range`` and ``legs.speed_max``."""
    def pair(v):
        return None if v is None else (float(v[0]), float(v[1]))

    return {"length_range": pair(params.length_range), "force_range": pair(params.force_range),
            "speed_max": None if params.speed_max is None else float(params.speed_max)}
