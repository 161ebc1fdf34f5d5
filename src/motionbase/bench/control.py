"""The control section: a control step, the hydraulic loop's real-time factor, tracking."""

from __future__ import annotations

import numpy as np

from ..machines import machine_model
from ..params import Parameters
from ..trajectory import manoeuvre
from .common import Entry

__all__ = ["section_control"]

def section_control(params: Parameters, repeats: int, say, add_entry, short: bool = False) -> dict:
    """Control: one control step (controller update + plant step) with ideal legs, the hydraulic
    closed loop's real-time factor, and the tracking targets on the RPH manoeuvre. Agreement:
    the applied forces of the run equal the NOC inverse dynamics of the motion it produced."""
    from ..control import Plant
    from ..control.controllers import make_controller
    from ..control.simulate import track

    traj = manoeuvre("rph", samples=61 if short else 301, heave_range=tuple(params.heave_range))
    settle = 0.05 if short else 0.5
    rows = {}
    runs = {}
    for act in ("ideal", "hydraulic"):
        plant = Plant(params, act)
        controller = make_controller("ctc", params, plant)
        say(f"control_{act}")
        track(plant, controller, traj, settle=settle)  # warm-up
        # the loop's own time (track's wall_s): sensor, controller update, plant step, logging
        per_step = []
        for _ in range(repeats):
            res = track(plant, controller, traj, settle=settle)
            per_step.append(res.wall_s / res.t.size)
        rows[act] = np.array(per_step)
        runs[act] = res
        add_entry(Entry(f"control_ctc_{act}", "ours", f"ctc + {act} plant, one control step (1 kHz)",
                         rows[act]))
    errs = {}
    for payload in (0.0, 0.3):
        plant = Plant(params, "ideal", payload_error=payload)
        for name in ("pid", "ctc"):
            r = track(plant, make_controller(name, params, plant), traj, settle=settle)
            e = r.error
            errs[name, payload] = float(np.abs(e[:, 0]).max() / 0.4 + np.abs(e[:, 1:]).max() / 1.05)
    res = runs["hydraulic"]
    f_id = machine_model(params).leg_forces(res.x, res.dx, res.ddx, route="analytic")   # the NOC equations
    diff = float(np.abs(f_id - res.f).max())
    tol = 1e-6 * float(np.abs(res.f).max())
    return {"values": {"control_step_us": 1e6 * float(np.median(rows["ideal"])),
                       "control_hydraulic_x_realtime": 1e-3 / float(np.median(rows["hydraulic"])),
                       "control_ctc_vs_pid": errs["pid", 0.0] / errs["ctc", 0.0],
                       "control_ctc_vs_pid_payload": errs["pid", 0.3] / errs["ctc", 0.3]},
            "agreement": {"control_forces_vs_noc_max_diff_N": diff},
            "failures": [] if diff <= tol else [f"control: applied forces differ from the inverse dynamics "
                                                f"of the motion by {diff:.3g} N"]}


