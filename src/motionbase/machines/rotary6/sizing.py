"""The rotary hexapod's part ``sizing`` (the interface: :mod:`motionbase.machines.rph3.sizing`).

``sizing_table(params, traj) -> dict`` with the keys every machine's table has, so that a script reads
every machine alike; the actuator is a motor turning a crank, so the values are in its units: ``push_N`` and
``pull_N`` are the peak motor torques (N m) raising and lowering the tip (``tau_i > 0`` and ``< 0``),
``speed_m_s`` and ``acceleration_m_s2`` the peak crank rate (rad/s) and acceleration (rad/s^2), ``power_W``
the peak ``|tau_i dtheta_i|`` (W), ``length_min_m``, ``length_max_m`` and ``stroke_m`` the crank angles
used (rad) and ``stroke_share`` / ``stroke_within_length_range`` their share of ``cranks.angle_range``.
``joints.spherical_N`` is the peak force (N) on each rod's ball joint at the platform. ``units`` names the
unit of every column and of every limit's margin, ``labels`` the text table's headers
(:func:`motionbase.sizing.format_sizing`).
"""

from __future__ import annotations

import numpy as np

from ...trajectory import Trajectory

__all__ = ["sizing_table", "UNITS", "LABELS"]

#: the unit of each per-leg column and of each limit's margin (by the limit's first word)
UNITS = {"push_N": "N m", "pull_N": "N m", "speed_m_s": "rad/s", "acceleration_m_s2": "rad/s^2",
         "power_W": "W", "length_min_m": "rad", "length_max_m": "rad", "stroke_m": "rad", "spherical_N": "N",
         "heave_range": "m", "attitude_range": "rad", "assembly": "m", "angle_range": "rad",
         "transmission": "rad", "singular": "", "speed_max": "rad/s", "torque_range": "N m"}
#: the text table's column headers
LABELS = {"push_N": "raise_torque_Nm", "pull_N": "lower_torque_Nm", "speed_m_s": "speed_rad_s",
          "acceleration_m_s2": "accel_rad_s2", "power_W": "power_W", "length_min_m": "angle_min_rad",
          "length_max_m": "angle_max_rad", "stroke_m": "angle_range_rad"}
_OPTIONAL = ("no optional limit given (cranks.angle_range, torque_range, speed_max, "
             "transmission_max_deg)")


def _peak(a: np.ndarray) -> float:
    """The largest value of ``a`` where it is defined (NaN where a leg does not assemble); 0 if nowhere."""
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else 0.0


def sizing_table(rp, traj: Trajectory) -> dict:
    """Per leg (module docstring for the units): the peak raising and lowering torques (the Newton-Euler
    route, :mod:`.dynamics`), crank rate, acceleration and power, the crank angles used, the smallest margin
    to every given limit of that leg over the motion (:func:`.workspace.motion_margins`: ``assembly``,
    ``angle_range``, ``transmission``, ``speed_max``, ``torque_range``; where a leg does not assemble, the
    limits without a value there are not judged, as ``motionbase check`` does, :func:`.motion._defined`; a
    margin without any value is left out) and ``within_limits``; at the top ``within_limits`` and
    ``violated`` (every limit, the pose limits too: what ``motionbase check`` means) and the peak ball-joint
    forces at the platform, ``|f_i n_i - m_h (a_Ai - g)|`` (the rod's push on its end mass less that mass's
    inertia and weight)."""
    from .dynamics import _solve
    from .motion import _defined
    from .workspace import motion_margins

    X, DX, DDX = (np.ascontiguousarray(np.atleast_2d(np.asarray(a, float))) for a in (traj.x, traj.dx,
                                                                                       traj.ddx))
    s = _solve(rp, X, DX, DDX)
    k, tau = s["k"], s["tau"]
    q, dq, ddq = k["theta"], k["dtheta"], k["ddtheta"]
    joint = s["f"][..., None] * k["n"] - rp.rod_half_mass * (k["aA"] - rp.gravity_vector)
    joint = np.linalg.norm(joint, axis=-1)
    M, names, _ = motion_margins(rp, X, DX, tau)
    M = _defined(M, names)
    low = np.where(np.isnan(M), np.inf, M)
    worst = {name: float(low[:, j].min()) if not np.isnan(M[:, j]).all() else float("nan")
             for j, name in enumerate(names)}
    power = np.abs(tau * dq)
    legs = []
    for i in range(6):
        qi = q[:, i][np.isfinite(q[:, i])]
        lo, hi = (float(qi.min()), float(qi.max())) if qi.size else (float("nan"), float("nan"))
        row = {"leg": i + 1, "push_N": max(_peak(tau[:, i]), 0.0), "pull_N": max(_peak(-tau[:, i]), 0.0),
               "speed_m_s": _peak(np.abs(dq[:, i])), "acceleration_m_s2": _peak(np.abs(ddq[:, i])),
               "power_W": _peak(power[:, i]), "length_min_m": lo, "length_max_m": hi, "stroke_m": hi - lo}
        if rp.angle_range is not None:
            a, b = rp.angle_range
            row["stroke_share"] = row["stroke_m"] / float(b - a)
            row["stroke_within_length_range"] = bool(lo >= a and hi <= b)
        mine = {name: v for name, v in worst.items() if name.endswith(f" leg {i + 1}")}
        row["margins"] = {name: v for name, v in mine.items() if np.isfinite(v)}
        row["within_limits"] = all(v >= 0 for v in mine.values() if not np.isnan(v))
        legs.append(row)
    violated = [name for name, v in worst.items() if v < 0]
    return {"machine": "rotary6", "within_limits": not violated, "violated": violated, "legs": legs,
            "joints": {"spherical_N": [_peak(joint[:, i]) for i in range(6)]},
            "units": dict(UNITS), "labels": dict(LABELS), "optional_limits": _OPTIONAL}
