"""Commands on one motion: ``kinematics``, ``fk``, ``forces``, ``compare``, ``size``."""

from __future__ import annotations

import argparse
import json

import numpy as np

from ..trajectory import Trajectory
from ._common import (
    PARAMS_HELP,
    UsageError,
    actuator_units,
    emit,
    json_output,
    machine_params,
    motion_args,
    output_arg,
    positive,
    table_output,
    trajectory_of,
    write_json,
)

KINEMATICS_COLUMNS = ("t", "h", "phi", "psi", "q1", "q2", "q3", "dq1", "dq2", "dq3",
                      "ddq1", "ddq2", "ddq3", "alpha1", "alpha2", "alpha3", "dalpha1", "dalpha2",
                      "dalpha3", "ddalpha1", "ddalpha2", "ddalpha3", "beta1", "beta2", "beta3",
                      "dbeta1", "dbeta2", "dbeta3", "ddbeta1", "ddbeta2", "ddbeta3")


#: what ``forces --method`` names each leg-force route of the machine model
METHOD_ROUTES = {"noc": "analytic", "pinocchio": "pinocchio", "fast": "compiled"}
_NUMBERS = {3: "three", 6: "six"}


def _model(params):
    from ..machines import machine_model

    return machine_model(params)


def _legs_hint(n: int) -> str:
    if n <= 3:
        return " ".join(f"Q{i + 1}" for i in range(n)), " ".join(f"DQ{i + 1}" for i in range(n))
    return f"Q1 .. Q{n}", f"DQ1 .. DQ{n}"


def cmd_kinematics(args: argparse.Namespace) -> None:
    from ..machines import part

    table_output(args)
    params = machine_params(args)
    model = _model(params)
    traj = trajectory_of(args, params, bytes_per_sample=2400)  # measured: 2.1 kB a sample
    cols: dict[str, np.ndarray] = {"t": traj.t}
    for j, name in enumerate(model.dof_names):
        cols[name] = traj.x[:, j]
    cols.update(part(params, "motion").kinematics_columns(params, traj.x, traj.dx, traj.ddx))
    emit(cols, args.output, actuator_units(params, cols))


def cmd_fk(args: argparse.Namespace) -> None:
    from ..machines import part

    params = machine_params(args)
    model = _model(params)
    n = model.n_legs
    if len(args.legs) != n or (args.rates is not None and len(args.rates) != n):
        legs, rates = _legs_hint(n)
        label = part(params, "motion").LABEL.removesuffix(" (rph3)")
        raise UsageError(f"{label} has {_NUMBERS.get(n, n)} legs: give --legs {legs} (and --rates {rates})")
    q = np.array(args.legs, float)
    dq = None if args.rates is None else np.array(args.rates, float)
    try:
        res = model.forward_kinematics(q, dq)
    except ValueError as exc:  # one pose: the library's "sample 0: " says nothing here
        raise UsageError(str(exc).removeprefix("sample 0: ")) from None
    out = dict(zip(model.dof_names, res.x.tolist(), strict=True))
    if dq is not None:
        out.update(zip((f"d{n}" for n in model.dof_names), res.dx.tolist(), strict=True))
    print(json.dumps(out))


def leg_forces_by(method: str, params, traj: Trajectory) -> np.ndarray:
    """Leg forces (N, m) along a trajectory by ``noc`` (the machine's analytic route), ``pinocchio``
    or ``fast`` (compiled) (:data:`METHOD_ROUTES`)."""
    if method not in METHOD_ROUTES:
        raise ValueError(f"unknown leg-force method {method!r}")
    return _model(params).leg_forces(traj.x, traj.dx, traj.ddx, route=METHOD_ROUTES[method])


def leg_forces_columns(method: str, params, traj: Trajectory) -> dict[str, np.ndarray]:
    """Columns ``t,f1..fm`` (or both methods and their difference) for a trajectory."""
    cols: dict[str, np.ndarray] = {"t": traj.t}
    results = {m: leg_forces_by(m, params, traj)
               for m in (("noc", "pinocchio") if method == "both" else (method,))}
    m = next(iter(results.values())).shape[1]
    if method == "both":
        for how in ("noc", "pinocchio"):
            for leg in range(m):
                cols[f"f{leg + 1}_{how}"] = results[how][:, leg]
        for leg in range(m):
            cols[f"df{leg + 1}"] = results["noc"][:, leg] - results["pinocchio"][:, leg]
    else:
        for leg in range(m):
            cols[f"f{leg + 1}"] = results[method][:, leg]
    return cols


def cmd_forces(args: argparse.Namespace) -> None:
    table_output(args)
    params = machine_params(args)
    traj = trajectory_of(args, params, bytes_per_sample=1400)  # measured: 1.2 kB a sample (--method both)
    cols = leg_forces_columns(args.method, params, traj)
    emit(cols, args.output, actuator_units(params, cols))


def compare_rows(params, samples: int = 301, period: float = 3.0,
                 heave: float | None = None) -> list[dict[str, object]]:
    """Largest leg-force difference per manoeuvre of the machine's comparison set (its ``motion`` part's
    ``compare_manoeuvres``) between the analytic route and Pinocchio's closed chain, and between the
    compiled kernel and the analytic route, with and without leg masses."""
    from ..machines import part

    mp = part(params, "motion")
    rows = []
    for legs, p in (("with", params), ("massless", mp.massless_legs(params))):
        model = _model(p)
        for name, traj in mp.compare_manoeuvres(p, samples, period, heave):
            f_noc = model.leg_forces(traj.x, traj.dx, traj.ddx, route="analytic")
            f_pin = model.leg_forces(traj.x, traj.dx, traj.ddx, route="pinocchio")
            f_fast = model.leg_forces(traj.x, traj.dx, traj.ddx, route="compiled")
            diff = float(np.abs(f_noc - f_pin).max())
            peak = float(np.abs(f_noc).max())
            rows.append({"manoeuvre": name, "legs": legs, "max_diff_N": diff, "peak_N": peak,
                         "relative": diff / peak, "max_diff_fast_N": float(np.abs(f_fast - f_noc).max())})
    return rows


def cmd_compare(args: argparse.Namespace) -> None:
    from ..machines import part

    output = json_output(args)
    params = machine_params(args)
    mp = part(params, "motion")
    if args.heave is not None and not mp.HEAVE_MANOEUVRES:
        raise UsageError(f"--heave: only for manoeuvres that hold a heave during roll and pitch; "
                         f"{mp.SHORT}'s run about its neutral pose (geometry.neutral)")
    if args.samples < 2:
        raise UsageError(f"--samples must be >= 2, got {args.samples}")
    positive(args, period=args.period)
    rows = compare_rows(params, samples=args.samples, period=args.period, heave=args.heave)
    if output:
        write_json(output, rows)
        return
    print(f"{'manoeuvre':>10} {'legs':>9} {'max_abs_NOC_minus_Pinocchio_N':>30} {'peak_N':>10} "
          f"{'relative':>10} {'max_abs_fast_minus_NOC_N':>25}")
    for r in rows:
        print(f"{r['manoeuvre']:>10} {r['legs']:>9} {r['max_diff_N']:>30.3e} {r['peak_N']:>10.1f} "
              f"{r['relative']:>10.2e} {r['max_diff_fast_N']:>25.3e}")


def cmd_size(args: argparse.Namespace) -> None:
    from ..sizing import format_sizing, sizing_table

    output = json_output(args)
    params = machine_params(args)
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
