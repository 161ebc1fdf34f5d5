"""The Stewart platform's part ``sizing`` (the interface: :mod:`motionbase.machines.rph3.sizing`)."""

from __future__ import annotations

import numpy as np

from ...trajectory import Trajectory

__all__ = ["sizing_table", "sizing_poses"]


def sizing_table(sp, traj: Trajectory) -> dict:
    """:func:`sizing_poses` along a trajectory."""
    return sizing_poses(sp, traj.x, traj.dx, traj.ddx)


def sizing_poses(sp, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """The sizing table (:mod:`motionbase.machines.rph3.sizing`) of the Stewart platform along poses ``x``
    (N, 6)
    with rates ``dx`` and accelerations ``ddx``: per leg the same columns (forces by virtual power over
    the 13 bodies, :func:`motionbase.machines.stewart6.leg_forces_many`; rates from the closed-form IK), the
    smallest margin to every given limit of that leg (the pose limits of
    :func:`motionbase.machines.stewart6.workspace.margins_batch`, ``speed_max``, ``force_range``); the
    peak spherical-joint reactions by Pinocchio's closed chain (the closure forces)."""
    from ...pinocchio_model import constrained_inverse_dynamics
    from .kinematics import inverse_kinematics
    from .regressor import leg_forces_many
    from .urdf import closed_chain, tree_state
    from .workspace import motion_margins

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
