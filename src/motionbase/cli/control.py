"""``motionbase track``: close the loop on the plant along a motion."""

from __future__ import annotations

import argparse
import math

from ..errors import KinematicsError
from ._common import (
    UsageError,
    check_folder,
    machine_params,
    motion_args,
    motion_name,
    positive,
    table_output,
    trajectory_of,
)


def cmd_track(args: argparse.Namespace) -> None:
    from ..control import Plant
    from ..control.controllers import Sensor, make_controller
    from ..control.linear import bandwidth
    from ..control.report import track_columns, write_track_report
    from ..control.simulate import track
    from ..machines import part
    from ..tables import write_table

    table_output(args)
    report = check_folder(args.report, "--report") if args.report else None
    positive(args, rate=args.rate, bandwidth_hz=args.bandwidth_hz, zeta=args.zeta, force_gain=args.force_gain)
    if not (math.isfinite(args.settle) and args.settle >= 0):
        raise UsageError(f"--settle must be >= 0, got {args.settle:g}")
    if not (math.isfinite(args.payload_error) and args.payload_error > -1):
        raise UsageError(f"--payload-error must be a number > -1, got {args.payload_error:g}")
    params = machine_params(args)   # any machine's, by the file's machine key
    traj = trajectory_of(args, params)
    plant = Plant(params, args.actuator, payload_error=args.payload_error)
    act = part(params, "actuator")   # what the machine's actuators are called, for the messages

    def new_controller():  # the run and the linearised loop each get a fresh one (controllers keep state)
        return make_controller(
            args.controller,
            params,
            plant,
            omega=2 * math.pi * args.bandwidth_hz,
            zeta=args.zeta,
            rate=args.rate,
            force_gain=args.force_gain,
        )

    controller = new_controller()
    sensor = Sensor.realistic(seed=args.seed) if args.noise else Sensor()
    try:
        res = track(plant, controller, traj, sensor=sensor, settle=args.settle)
    except (KinematicsError, FloatingPointError) as exc:
        # the loop went unstable: say so in the options' terms (a discrete loop wants a rate of
        # about 20 times its bandwidth)
        need = 20.0 * args.bandwidth_hz
        if args.rate < need:
            hint = (f"--rate {args.rate:g} Hz is too slow for --bandwidth-hz {args.bandwidth_hz:g}: "
                    "use a rate "
                    f"of at least {need:g} Hz or a bandwidth of at most {args.rate / 20:g} Hz")
        else:
            hint = "lower --bandwidth-hz or use --controller pid"
        # in the user's terms, not the solver's: the actuators' coordinates or the state itself blew up
        why = (f"the simulated {act.COORDINATE}s stopped describing any pose of the machine"
               if isinstance(exc, KinematicsError) else "the simulated motion overflowed")
        raise UsageError(f"the closed loop went unstable ({args.controller}, {plant.kind} {act.ELEMENT}s, "
                         f"{args.rate:g} Hz, {args.bandwidth_hz:g} Hz bandwidth: {why}): {hint}") from None
    write_table(args.output, track_columns(plant, res))
    err = abs(res.error).max(axis=0)
    shown = ", ".join(f"{a} {1e3 * e:.4g} mm" if u == "m" else f"{a} {math.degrees(e):.4g} deg"
                      for a, u, e in zip(plant.axis_names, plant.dof_units, err, strict=True))
    print(
        f"{args.controller} on {plant.kind} {act.ELEMENT}s (payload error {args.payload_error:+g}) along "
        f"{motion_name(args)}: max error {shown}; {res.t.size} steps at {args.rate:g} Hz in "
        f"{res.wall_s:.2f} s ({(res.t[-1] - res.t[0]) / res.wall_s:.0f}x real time); wrote {args.output}"
    )
    if report is not None:
        bode = bandwidth(plant, new_controller())
        metrics, files = write_track_report(
            plant, res, report, bode,
            title=f"{args.controller}, {plant.kind} {act.ELEMENT}s, {motion_name(args)}"
        )
        bw = ", ".join(
            f"{k} {'> Nyquist' if v is None else f'{v:.3g} Hz'}" for k, v in bode["bandwidth_hz"].items()
        )
        worst = max(bode["peak_db"], key=bode["peak_db"].get)
        print(
            f"closed loop {'stable' if bode['stable'] else 'UNSTABLE'}, -3 dB bandwidth: {bw}; "
            f"largest gain {bode['peak_db'][worst]:+.1f} dB ({worst}, {bode['peak_hz'][worst]:.3g} Hz); "
            f"wrote {len(files)} files to {report}"
        )


def register(sub: argparse._SubParsersAction) -> None:
    from ..control.actuators import ACTUATORS
    from ..control.controllers import CONTROLLERS

    p = sub.add_parser(
        "track", help="closed-loop tracking of a motion: plant with real actuators + a controller"
    )
    motion_args(p)
    p.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="ctc",
        help="pid: per-leg PID with kinematic feed-forward; ctc: computed torque in leg space; "
        "ctc-task: computed torque in task space (default ctc)",
    )
    p.add_argument(
        "--actuator",
        choices=ACTUATORS,
        help="ideal force sources, hydraulic (servo-valve + cylinder, with the force loop; legs only) or "
        "electric (a ball screw on a leg, a motor with a gearbox on a crank: [actuator] gear_ratio); "
        "default: the parameter file's actuator.model, else ideal",
    )
    p.add_argument(
        "--payload-error",
        type=float,
        default=0.0,
        metavar="E",
        help="the plant's platform mass and inertia are (1 + E) times the controller's (default 0)",
    )
    p.add_argument("--rate", type=float, default=1000.0, help="control rate in Hz (default 1000)")
    p.add_argument(
        "--bandwidth-hz",
        type=float,
        default=4.0,
        help="natural frequency of the feedback (Kp = w^2, Kd = 2 zeta w), Hz (default 4)",
    )
    p.add_argument("--zeta", type=float, default=1.0, help="damping of the feedback (default 1)")
    p.add_argument("--force-gain", type=float, default=1.0, help="hydraulic force-loop gain (default 1)")
    p.add_argument("--settle", type=float, default=0.5, help="seconds at the first pose before the motion")
    p.add_argument(
        "--noise",
        action="store_true",
        help="10 um noise and 1 um quantisation on the leg lengths, 0.2 bar on the pressures",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default 0)")
    p.add_argument("--output", required=True, metavar="FILE.csv",
                   help="the closed-loop run: reference, pose, errors, forces and commands per control "
                        "period")
    p.add_argument("--report", metavar="DIR", help="write metrics.json and the figures into DIR")
    p.set_defaults(func=cmd_track)
