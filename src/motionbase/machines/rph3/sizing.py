"""The paper's machine's part ``sizing``: the sizing table ``motionbase size`` prints.

Every room's ``sizing`` module offers ``sizing_table(params, traj) -> dict``: per leg the peak push and
pull force, speed, acceleration, power, the stroke used and the margin to every given limit of that leg,
``within_limits`` and ``violated`` at the top, and the peak joint reactions; the capability above
(:mod:`motionbase.sizing`) formats it.
"""

from __future__ import annotations

import numpy as np

from ...params import Parameters
from ...trajectory import Trajectory
from . import noc
from .kinematics import inverse_kinematics

__all__ = ["sizing_table", "limit_margins_per_leg"]


#: The limits a leg has, as named in the spec (``N`` is the leg); interference pairs are added.
_LEG_LIMITS = ("length_range leg {n}", "base_cone leg {n}", "platform_cone leg {n}", "speed_max leg {n}",
               "force_range leg {n}")


def _worst_margins(params: Parameters, traj: Trajectory) -> dict[str, float]:
    from .margins import LIMIT_NAMES, build_workspace, motion_margins

    model = build_workspace(params, check_neutral=False)
    M, _ = motion_margins(model, traj.x, traj.dx, traj.ddx)
    return dict(zip(LIMIT_NAMES, np.min(M, axis=0).tolist(), strict=True))


def limit_margins_per_leg(params: Parameters, traj: Trajectory,
                          worst: dict[str, float] | None = None) -> list[dict[str, float]]:
    """For each leg, the smallest margin over the motion to every limit that is given (the
    limit's unit: m, rad, m/s, N; negative = violated), by
    :func:`motionbase.machines.rph3.margins.motion_margins`."""
    from .margins import LIMIT_NAMES

    worst = _worst_margins(params, traj) if worst is None else worst
    out = []
    for n in (1, 2, 3):
        names = [t.format(n=n) for t in _LEG_LIMITS]
        names += [k for k in LIMIT_NAMES if k.startswith("interference") and
                  (f" {n}-" in k or f"-{n}" in k)]
        out.append({k: worst[k] for k in names if np.isfinite(worst[k])})
    return out


def sizing_table(params: Parameters, traj: Trajectory) -> dict:
    """Per leg: peak push and pull force, peak speed, acceleration and mechanical power
    ``|f dq|``, stroke used (and its share of ``legs.length_range``), the margin to every
    given limit (``margins``, see :func:`limit_margins_per_leg`); and the peak reactions of
    the spherical joints and the central leg (Pinocchio route).

    ``within_limits`` means what ``motionbase check`` means, from the same margins: per leg,
    every limit of that leg (length, cones, speed, force, its interference pairs) holds over the
    whole motion; at the top, every limit of the parameters does (``violated`` names those that
    do not). ``stroke_within_length_range`` is the narrower question of the stroke alone."""
    from .closed_chain import MotionBaseModel

    k = inverse_kinematics(params, traj.x, traj.dx, traj.ddx)
    f = noc.leg_forces(params, traj, check=False)   # size reports every limit a motion breaks
    worst = _worst_margins(params, traj)
    leg_margins = limit_margins_per_leg(params, traj, worst)
    power = f * k.dq
    legs = []
    for i in range(3):
        row = {"leg": i + 1, "push_N": float(max(f[:, i].max(), 0.0)),
               "pull_N": float(max(-f[:, i].min(), 0.0)), "speed_m_s": float(np.abs(k.dq[:, i]).max()),
               "acceleration_m_s2": float(np.abs(k.ddq[:, i]).max()),
               "power_W": float(np.abs(power[:, i]).max()),
               "length_min_m": float(k.q[:, i].min()), "length_max_m": float(k.q[:, i].max()),
               "stroke_m": float(np.ptp(k.q[:, i]))}
        if params.length_range is not None:
            lo, hi = params.length_range
            row["stroke_share"] = row["stroke_m"] / float(hi - lo)
            row["stroke_within_length_range"] = bool(row["length_min_m"] >= lo and row["length_max_m"] <= hi)
        legs.append(row)
    for i, row in enumerate(legs):
        row["margins"] = leg_margins[i]
        row["within_limits"] = all(v >= 0 for v in leg_margins[i].values())
    r = MotionBaseModel(params).inverse_dynamics(traj.x, traj.dx, traj.ddx, reactions=True, check=False)
    sph = np.linalg.norm(r.spherical, axis=-1)
    joints = {"spherical_N": [float(v) for v in sph.max(axis=0)],
              "central_force_N": float(np.linalg.norm(r.central_force, axis=-1).max()),
              "central_moment_at_O_Nm": float(np.linalg.norm(r.central_moment, axis=-1).max())}
    violated = [name for name, v in worst.items() if not v >= 0]
    return {"within_limits": not violated, "violated": violated, "legs": legs, "joints": joints}
