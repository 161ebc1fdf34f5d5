"""Actuator and joint sizing: peak forces, speeds, power, stroke and reactions along a motion."""

from __future__ import annotations

import numpy as np

from .machines.rph3 import noc
from .machines.rph3.kinematics import inverse_kinematics
from .params import Parameters
from .trajectory import Trajectory

__all__ = ["sizing_table", "sizing_table_stewart", "format_sizing"]


#: The limits a leg has, as named in the spec (``N`` is the leg); interference pairs are added.
_LEG_LIMITS = ("length_range leg {n}", "base_cone leg {n}", "platform_cone leg {n}", "speed_max leg {n}",
               "force_range leg {n}")


def _worst_margins(params: Parameters, traj: Trajectory) -> dict[str, float]:
    from .workspace import LIMIT_NAMES, build_workspace, motion_margins

    model = build_workspace(params, check_neutral=False)
    M, _ = motion_margins(model, traj.x, traj.dx, traj.ddx)
    return dict(zip(LIMIT_NAMES, np.min(M, axis=0).tolist(), strict=True))


def limit_margins_per_leg(params: Parameters, traj: Trajectory,
                          worst: dict[str, float] | None = None) -> list[dict[str, float]]:
    """For each leg, the smallest margin over the motion to every limit that is given (the
    limit's unit: m, rad, m/s, N; negative = violated), by :func:`motionbase.workspace.motion_margins`."""
    from .workspace import LIMIT_NAMES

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
    from .machines.rph3.closed_chain import MotionBaseModel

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


def sizing_table_stewart(sp, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """:func:`sizing_table` for the Stewart platform (``machine = "stewart6"``) along poses ``x`` (N, 6)
    with rates ``dx`` and accelerations ``ddx``: per leg the same columns (forces by virtual power over
    the 13 bodies, :func:`motionbase.machines.stewart6.leg_forces_many`; rates from the closed-form IK), the
    smallest margin to every given limit of that leg (the pose limits of
    :func:`motionbase.machines.stewart6.workspace.margins_batch`, ``speed_max``, ``force_range``); the
    peak spherical-joint reactions by Pinocchio's closed chain (the closure forces)."""
    from .machines.stewart6 import inverse_kinematics, leg_forces_many
    from .machines.stewart6.urdf import closed_chain, tree_state
    from .machines.stewart6.workspace import motion_margins
    from .pinocchio_model import constrained_inverse_dynamics

    P = sp.shared
    n = x.shape[0]
    q, dq, ddq = (np.empty((n, 6)) for _ in range(3))
    f, sph = leg_forces_many(sp, x, dx, ddx, check=False), np.empty((n, 6))
    chain = closed_chain(sp)
    for k in range(n):
        ik = inverse_kinematics(sp, x[k], dx[k], ddx[k])
        q[k], dq[k], ddq[k] = ik["q"], ik["dq"], ik["ddq"]
        r = constrained_inverse_dynamics(chain, *tree_state(chain, sp, x[k], dx[k], ddx[k]))
        sph[k] = np.linalg.norm(r.lam.reshape(6, 3), axis=1)
    M, names, _ = motion_margins(sp, x, dx, f)
    worst = {name: float(M[:, k].min()) for k, name in enumerate(names)}
    power = f * dq
    legs = []
    for i in range(6):
        row = {"leg": i + 1, "push_N": float(max(f[:, i].max(), 0.0)),
               "pull_N": float(max(-f[:, i].min(), 0.0)), "speed_m_s": float(np.abs(dq[:, i]).max()),
               "acceleration_m_s2": float(np.abs(ddq[:, i]).max()),
               "power_W": float(np.abs(power[:, i]).max()), "length_min_m": float(q[:, i].min()),
               "length_max_m": float(q[:, i].max()), "stroke_m": float(np.ptp(q[:, i]))}
        if P.length_range is not None:
            lo, hi = P.length_range
            row["stroke_share"] = row["stroke_m"] / float(hi - lo)
            row["stroke_within_length_range"] = bool(row["length_min_m"] >= lo and row["length_max_m"] <= hi)
        mine = {k: v for k, v in worst.items()
                if k.endswith(f" leg {i + 1}") or (k.startswith("interference legs ")
                                                   and str(i + 1) in k.split()[-1].split("-"))}
        row["margins"] = mine
        row["within_limits"] = all(v >= 0 for v in mine.values())
        legs.append(row)
    violated = [name for name, v in worst.items() if not v >= 0]
    return {"machine": "stewart6", "within_limits": not violated, "violated": violated, "legs": legs,
            "joints": {"spherical_N": [float(v) for v in sph.max(axis=0)]}}


def _unit(name: str) -> str:
    return {"length_range": "m", "base_cone": "rad", "platform_cone": "rad", "speed_max": "m/s",
            "force_range": "N", "interference": "m", "heave_range": "m", "attitude_range": "rad",
            "singular": ""}[name.split()[0]]


def format_sizing(table: dict) -> str:
    cols = ("push_N", "pull_N", "speed_m_s", "acceleration_m_s2", "power_W", "length_min_m",
            "length_max_m", "stroke_m")
    lines = ["leg " + "".join(f"{c:>19}" for c in cols)]
    for row in table["legs"]:
        lines.append(f"{row['leg']:>3} " + "".join(f"{row[c]:>19.4g}" for c in cols))
    margins = [row["margins"] for row in table["legs"]]
    if any(margins):
        lines += ["", "smallest margin to each given limit over the motion (negative = violated):"]
        for i, m in enumerate(margins):
            parts = [f"{k}: {v:.4g} {_unit(k)}" for k, v in m.items()]
            lines.append(f"  leg {i + 1}: " + "; ".join(parts))
    else:
        lines += ["", "no optional limit given (legs.length_range, force_range, speed_max, diameter, "
                      "joints.*)"]
    lines += ["", "within every limit: yes" if table["within_limits"] else
              "within every limit: no (" + ", ".join(table["violated"]) + ")"]
    j = table["joints"]
    lines += ["", "peak spherical-joint force [N]: "
              + ", ".join(f"leg {i + 1}: {v:.1f}" for i, v in enumerate(j["spherical_N"]))]
    if "central_force_N" in j:
        lines += [f"peak central-leg force [N]: {j['central_force_N']:.1f}",
                  f"peak central-leg moment about O [N m]: {j['central_moment_at_O_Nm']:.1f}"]
    return "\n".join(lines)
