"""The Stewart platform's part ``cueing`` (the interface: :mod:`motionbase.machines.rph3.cueing`): what the
cue's report needs of the machine, from :mod:`.workspace` (every limit per leg) and the compiled leg
forces of :mod:`.fast`."""

from __future__ import annotations

import numpy as np

from .params import DOF_NAMES, StewartParameters

__all__ = ["AXES", "UNRENDERED", "check_neutral", "margins", "excursions", "leg_limits"]

AXES: tuple[str, ...] = DOF_NAMES
#: six axes: every channel is given
UNRENDERED: dict[str, str] = {}

_MOTION = ("speed_max", "force_range")


def check_neutral(sp: StewartParameters) -> None:
    """A neutral pose outside the workspace raises ``ValueError`` naming the binding limit."""
    from .workspace import binding_limit, is_inside

    if not is_inside(sp, sp.neutral_pose):
        raise ValueError(f"the neutral pose is outside the workspace ({binding_limit(sp, sp.neutral_pose)})")


def margins(sp: StewartParameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """:func:`.workspace.motion_margins` with the leg forces of the compiled kernel
    (:func:`.fast.leg_forces_batch`) and the leg lengths of :func:`.kinematics.legs_batch`."""
    from . import fast
    from .kinematics import legs_batch
    from .workspace import motion_margins

    X, DX, DDX = (np.ascontiguousarray(np.atleast_2d(np.asarray(v, float))) for v in (x, dx, ddx))
    f = fast.leg_forces_batch(fast.build_model(sp), X, DX, DDX)
    M, names, dq = motion_margins(sp, X, DX, f)
    pose = sum(not n.startswith(_MOTION) for n in names)
    return {"M": M, "names": list(names), "pose": pose, "q": legs_batch(sp, X)[3], "dq": dq, "f": f}


def excursions(sp: StewartParameters) -> dict:
    """:func:`.workspace.excursions`, keyed by :data:`AXES`."""
    from .workspace import excursions as ex

    return {a: {"excursion": list(v["excursion"]), "limited_by": list(v["limited_by"])}
            for a, v in ex(sp).items()}


def leg_limits(sp: StewartParameters) -> dict:
    """The file's ``legs.length_range``, ``legs.force_range`` and ``legs.speed_max``."""
    P = sp.shared

    def pair(v):
        return None if v is None else (float(v[0]), float(v[1]))

    return {"length_range": pair(P.length_range), "force_range": pair(P.force_range),
            "speed_max": None if P.speed_max is None else float(P.speed_max)}
