"""Actuator and joint sizing: peak forces, speeds, power, stroke and reactions along a motion."""

from __future__ import annotations

import numpy as np

from . import noc
from .kinematics import inverse_kinematics
from .params import Parameters
from .trajectory import Trajectory

__all__ = ["sizing_table", "format_sizing"]


def sizing_table(params: Parameters, traj: Trajectory) -> dict:
    """Per leg: peak push and pull force, peak speed, acceleration and mechanical power
    ``|f dq|``, stroke used (and its share of ``legs.length_range``); and the peak
    reactions of the spherical joints and the central leg (Pinocchio route)."""
    from .pinocchio_model import MotionBaseModel

    k = inverse_kinematics(params, traj.x, traj.dx, traj.ddx)
    f = noc.leg_forces(params, traj)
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
            row["within_limits"] = bool(row["length_min_m"] >= lo and row["length_max_m"] <= hi)
        legs.append(row)
    r = MotionBaseModel(params).inverse_dynamics(traj.x, traj.dx, traj.ddx, reactions=True)
    sph = np.linalg.norm(r.spherical, axis=-1)
    joints = {"spherical_N": [float(v) for v in sph.max(axis=0)],
              "central_force_N": float(np.linalg.norm(r.central_force, axis=-1).max()),
              "central_moment_at_O_Nm": float(np.linalg.norm(r.central_moment, axis=-1).max())}
    return {"legs": legs, "joints": joints}


def format_sizing(table: dict) -> str:
    cols = ("push_N", "pull_N", "speed_m_s", "acceleration_m_s2", "power_W", "length_min_m",
            "length_max_m", "stroke_m")
    lines = ["leg " + "".join(f"{c:>19}" for c in cols)]
    for row in table["legs"]:
        lines.append(f"{row['leg']:>3} " + "".join(f"{row[c]:>19.4g}" for c in cols))
    j = table["joints"]
    lines += ["", "peak spherical-joint force [N]: "
              + ", ".join(f"leg {i + 1}: {v:.1f}" for i, v in enumerate(j["spherical_N"])),
              f"peak central-leg force [N]: {j['central_force_N']:.1f}",
              f"peak central-leg moment about O [N m]: {j['central_moment_at_O_Nm']:.1f}"]
    return "\n".join(lines)
