"""Commands on one motion: ``kinematics``, ``fk``, ``forces``, ``compare``, ``size``."""

from __future__ import annotations

import argparse
import json

import numpy as np

from ..machines.rph3 import kinematics as kin
from ..params import Parameters
from ..trajectory import MANOEUVRES, Trajectory, manoeuvre
from ._common import (
    PARAMS_HELP,
    UsageError,
    emit,
    json_output,
    machine_of,
    motion_args,
    output_arg,
    params_of,
    table_output,
    trajectory_of,
    write_json,
)

KINEMATICS_COLUMNS = ("t", "h", "phi", "psi", "q1", "q2", "q3", "dq1", "dq2", "dq3",
                      "ddq1", "ddq2", "ddq3", "alpha1", "alpha2", "alpha3", "dalpha1", "dalpha2",
                      "dalpha3", "ddalpha1", "ddalpha2", "ddalpha3", "beta1", "beta2", "beta3",
                      "dbeta1", "dbeta2", "dbeta3", "ddbeta1", "ddbeta2", "ddbeta3")


def cmd_kinematics(args: argparse.Namespace) -> None:
    if machine_of(args.params) == "stewart6":
        from . import stewart

        return stewart.cmd_kinematics(args)
    table_output(args)
    params = params_of(args)
    traj = trajectory_of(args, params, bytes_per_sample=2400)  # measured: 2.1 kB a sample
    k = kin.inverse_kinematics(params, traj.x, traj.dx, traj.ddx)
    cols: dict[str, np.ndarray] = {"t": traj.t, "h": traj.h, "phi": traj.phi, "psi": traj.psi}
    for name in ("q", "dq", "ddq", "alpha", "dalpha", "ddalpha", "beta", "dbeta", "ddbeta"):
        values = getattr(k, name)
        for leg in range(3):
            cols[f"{name}{leg + 1}"] = values[:, leg]
    emit(cols, args.output)


def cmd_fk(args: argparse.Namespace) -> None:
    if machine_of(args.params) == "stewart6":
        from . import stewart

        return stewart.cmd_fk(args)
    params = params_of(args)
    if len(args.legs) != 3 or (args.rates is not None and len(args.rates) != 3):
        raise UsageError("the paper's machine has three legs: give --legs Q1 Q2 Q3 (and --rates DQ1 DQ2 DQ3)")
    q = np.array(args.legs, float)
    dq = None if args.rates is None else np.array(args.rates, float)
    try:
        res = kin.forward_kinematics(params, q, dq)
    except kin.KinematicsError as exc:  # one pose: the library's "sample 0: " says nothing here
        raise type(exc)(str(exc).removeprefix("sample 0: ")) from None
    out = dict(zip(("h", "phi", "psi"), res.x[0].tolist(), strict=True))
    if res.dx is not None:
        out.update(zip(("dh", "dphi", "dpsi"), res.dx[0].tolist(), strict=True))
    print(json.dumps(out))


def leg_forces_by(method: str, params: Parameters, traj: Trajectory) -> np.ndarray:
    """Leg forces (N, 3) along a trajectory by ``noc``, ``pinocchio`` or ``fast``."""
    if method == "noc":
        from ..machines.rph3 import noc

        return noc.leg_forces(params, traj)
    if method == "pinocchio":
        from ..machines.rph3.closed_chain import leg_forces

        return leg_forces(params, traj)
    if method == "fast":
        from ..machines.rph3 import fast

        return fast.leg_forces_batch(fast.build_model(params), traj.x, traj.dx, traj.ddx)
    raise ValueError(f"unknown leg-force method {method!r}")


def leg_forces_columns(method: str, params: Parameters, traj: Trajectory) -> dict[str, np.ndarray]:
    """Columns ``t,f1,f2,f3`` (or both methods and their difference) for a trajectory."""
    cols: dict[str, np.ndarray] = {"t": traj.t}
    results = {m: leg_forces_by(m, params, traj)
               for m in (("noc", "pinocchio") if method == "both" else (method,))}
    if method == "both":
        for leg in range(3):
            cols[f"f{leg + 1}_noc"] = results["noc"][:, leg]
        for leg in range(3):
            cols[f"f{leg + 1}_pinocchio"] = results["pinocchio"][:, leg]
        for leg in range(3):
            cols[f"df{leg + 1}"] = results["noc"][:, leg] - results["pinocchio"][:, leg]
    else:
        for leg in range(3):
            cols[f"f{leg + 1}"] = results[method][:, leg]
    return cols


def cmd_forces(args: argparse.Namespace) -> None:
    if machine_of(args.params) == "stewart6":
        from . import stewart

        return stewart.cmd_forces(args)
    table_output(args)
    params = params_of(args)
    if args.massless_legs:
        params = params.with_massless_legs()
    traj = trajectory_of(args, params, bytes_per_sample=1400)  # measured: 1.2 kB a sample (--method both)
    emit(leg_forces_columns(args.method, params, traj), args.output)


def compare_rows(params: Parameters, samples: int = 301, period: float = 3.0,
                 heave: float = 1.2) -> list[dict[str, object]]:
    """Largest NOC-Pinocchio leg-force difference per manoeuvre, with and without leg masses."""
    from ..machines.rph3 import noc
    from ..machines.rph3.closed_chain import MotionBaseModel

    rows = []
    for legs, p in (("with", params), ("massless", params.with_massless_legs())):
        model = MotionBaseModel(p)
        for name in MANOEUVRES:
            traj = manoeuvre(name, period=period, samples=samples, heave=heave,
                             heave_range=tuple(p.heave_range))
            f_noc = noc.leg_forces(p, traj)
            f_pin = model.inverse_dynamics(traj.x, traj.dx, traj.ddx)
            diff = float(np.abs(f_noc - f_pin).max())
            peak = float(np.abs(f_noc).max())
            rows.append({"manoeuvre": name, "legs": legs, "max_diff_N": diff, "peak_N": peak,
                         "relative": diff / peak})
    return rows


def cmd_compare(args: argparse.Namespace) -> None:
    output = json_output(args)
    if machine_of(args.params) == "stewart6":
        from . import stewart

        if args.heave is not None:
            raise UsageError("--heave: the Stewart platform's manoeuvres run about its neutral pose")
        rows = stewart.compare_rows(stewart._params(args), samples=args.samples, period=args.period)
    else:
        rows = compare_rows(params_of(args), samples=args.samples, period=args.period,
                            heave=1.2 if args.heave is None else args.heave)
    if output:
        write_json(output, rows)
        return
    fast = "max_diff_fast_N" in rows[0]   # the Stewart platform's rows also compare its compiled kernel
    print(f"{'manoeuvre':>10} {'legs':>9} {'max_abs_NOC_minus_Pinocchio_N':>30} {'peak_N':>10} "
          f"{'relative':>10}" + (f" {'max_abs_fast_minus_NOC_N':>25}" if fast else ""))
    for r in rows:
        print(f"{r['manoeuvre']:>10} {r['legs']:>9} {r['max_diff_N']:>30.3e} {r['peak_N']:>10.1f} "
              f"{r['relative']:>10.2e}" + (f" {r['max_diff_fast_N']:>25.3e}" if fast else ""))


def cmd_size(args: argparse.Namespace) -> None:
    from ..sizing import format_sizing, sizing_table, sizing_table_stewart

    output = json_output(args)
    if machine_of(args.params) == "stewart6":
        from . import stewart

        sp = stewart._params(args)
        _, x, dx, ddx = stewart._motion(args, sp, check=False)  # beyond a limit: negative margins
        table = sizing_table_stewart(sp, x, dx, ddx)
        if output:
            write_json(output, table)
        else:
            print(format_sizing(table))
        return
    params = params_of(args)
    # a motion beyond a limit is sized all the same: its margins come out negative
    table = sizing_table(params, trajectory_of(args, params, check=False))
    if output:
        write_json(output, table)
    else:
        print(format_sizing(table))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("kinematics", help="inverse kinematics of a manoeuvre (legs, angles, rates)")
    motion_args(p)
    output_arg(p)
    p.set_defaults(func=cmd_kinematics)

    p = sub.add_parser("fk", help="forward kinematics: platform pose from leg lengths")
    p.add_argument("--legs", nargs="+", type=float, required=True, metavar="Q",
                   help="the actuator lengths in m: q1 q2 q3 (six for a stewart6 machine)")
    p.add_argument("--rates", nargs="+", type=float, metavar="DQ",
                   help="their rates in m/s: also solve for the pose rates (default: pose only)")
    p.add_argument("--params", metavar="FILE.toml", help=PARAMS_HELP)
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("forces", help="actuator forces of the legs along a motion")
    motion_args(p)
    p.add_argument("--massless-legs", action="store_true", help="legs of zero mass (figure 7)")
    p.add_argument("--method", choices=("noc", "pinocchio", "both", "fast"), default="noc",
                   help="noc: the paper's N matrices; pinocchio: URDF + loop closures; both: the two "
                        "and their difference; fast: compiled body-by-body NOC (default noc)")
    output_arg(p)
    p.set_defaults(func=cmd_forces)

    p = sub.add_parser("compare", help="NOC against Pinocchio leg forces for every manoeuvre")
    p.add_argument("--params", metavar="FILE.toml", help=PARAMS_HELP)
    p.add_argument("--samples", type=int, default=301, help="samples per manoeuvre (default 301)")
    p.add_argument("--period", type=float, default=3.0, help="manoeuvre period T in s (default 3)")
    p.add_argument("--heave", type=float, default=None,
                   help="heave h in m held during roll and pitch (default 1.2; the paper's machine only)")
    p.add_argument("--output", metavar="FILE.json", help="write the comparison as JSON instead of a table")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("size", help="actuator and joint sizing table along a motion, with the "
                                    "margin to every given limit")
    motion_args(p)
    p.add_argument("--output", metavar="FILE.json", help="write the sizing as JSON instead of a table")
    p.set_defaults(func=cmd_size)
