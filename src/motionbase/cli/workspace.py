"""Commands about the workspace: ``workspace`` (envelope, maps, singularities) and ``check``."""

from __future__ import annotations

import argparse
import math

import numpy as np

from ..params import ParameterError
from ._common import (
    UsageError,
    check_folder,
    dof_motions,
    json_output,
    machine_params,
    manoeuvre_choice,
    motion_args,
    motion_name,
    params_of,
    positive,
    refuse_if_too_large,
    trajectory_of,
    write_json,
)


def workspace_params(args: argparse.Namespace, params=None):
    """The parameters with ``--neutral`` applied (checked like ``geometry.neutral``)."""
    params = params_of(args) if params is None else params
    if getattr(args, "neutral", None) is not None:
        try:
            params = params.replace(neutral=np.array(args.neutral, dtype=float))
        except ParameterError as exc:
            raise UsageError(f"--neutral: {str(exc).removeprefix('geometry.neutral: ')}") from None
    return params


def _compiled_model(params) -> bool:
    """Whether the machine has a compiled workspace model (its part ``margins``: the maps, the
    singularities and the full report), or only its part ``workspace`` (each axis alone)."""
    from ..machines import has_part

    return has_part(params, "margins")


_WORDS = {2: "two", 5: "five"}


def _axes_workspace(args: argparse.Namespace, params, output) -> None:
    """``workspace`` of a machine whose part ``workspace`` answers each axis alone: the excursion of each
    coordinate from neutral (the others held), the speed and acceleration at rest at neutral."""
    from ..machines import part, room_of

    room, wp = room_of(params), part(params, "workspace")
    if args.neutral:
        raise UsageError(f"--neutral: not for {part(params, 'motion').SHORT} (give its "
                         f"{len(room.DOF_NAMES)} values as geometry.neutral in the file)")
    plots = check_folder(args.plots, "--plots") if args.plots else None
    try:
        exc = wp.excursions(params)
        env = wp.envelope(params)
    except ValueError as exc_:
        raise UsageError(str(exc_)) from None
    names, units = room.DOF_NAMES, room.DOF_UNITS
    x0 = params.neutral_pose
    axes = {}
    for j, name in enumerate(names):
        lo, hi = exc[name]["excursion"]
        axes[name] = {"neutral": float(x0[j]), "excursion": [lo, hi], "unit": units[j],
                      "excursion_limited_by": exc[name]["limited_by"], **env[name]}
    others = _WORDS.get(len(names) - 1, str(len(names) - 1))
    print(f"{room.NAME} workspace of {args.params}: each axis alone from neutral (the other {others} held); "
          "speed and acceleration at rest at neutral")
    print(f"  {'axis':>5}  {'excursion from neutral':>26}  {'limited by (low / high)':<27}  "
          f"{'max speed':>11}  {'acceleration':>23}")
    for j, name in enumerate(names):
        s = 180.0 / math.pi if units[j] == "rad" else 1.0
        unit = "deg" if units[j] == "rad" else "m"
        row = axes[name]
        lo, hi = ((v - x0[j]) * s for v in row["excursion"])
        speed = "-" if row["velocity_max"] is None else f"{row['velocity_max'] * s:.3g} {unit}/s"
        acc = ("-" if row["acceleration"] is None else
               f"{row['acceleration'][0] * s:+.4g} .. {row['acceleration'][1] * s:+.4g} {unit}/s²")
        why = _pair_text(*row["excursion_limited_by"])
        print(f"  {name:>5}  {lo:+9.4g} .. {hi:+9.4g} {unit:<3}  {why:<27}  {speed:>11}  {acc:>23}")
    if output:
        write_json(output, {"machine": room.NAME, "neutral": x0.tolist(), "axes": axes})
    if plots is not None:
        from ..workspace.plots import write_kind_plots

        files = write_kind_plots(params, plots)
        print(f"wrote {len(files)} figures to {plots}")


def _pair_text(a: str, b: str) -> str:
    """``length_range leg 1 / leg 3`` for two legs' limits of one kind, else ``a / b``."""
    ka, _, la = a.rpartition(" leg ")
    kb, _, lb = b.rpartition(" leg ")
    if ka and ka == kb:
        return f"{ka} leg {la} / {lb}"
    return f"{a} / {b}"


def cmd_workspace(args: argparse.Namespace) -> None:
    from .. import workspace as ws

    output = json_output(args)
    params = machine_params(args)
    if not _compiled_model(params):
        return _axes_workspace(args, params, output)
    plots = check_folder(args.plots, "--plots") if args.plots else None
    if not 4 <= args.grid <= 201:
        raise UsageError(f"--grid must be between 4 and 201 points per axis, got {args.grid}")
    model = ws.build_workspace(workspace_params(args, params))
    report = ws.workspace_report(model, grid=args.grid)
    print(ws.format_report(report))
    if plots is not None:
        from ..workspace.plots import write_plots

        files = write_plots(model, plots)
        print(f"wrote {len(files)} figures to {plots}")
    if output:
        write_json(output, report)


def cmd_check(args: argparse.Namespace) -> int:
    from ..machines import part, room_of

    if args.between < 0:
        raise UsageError(f"--between must be >= 0, got {args.between}")
    output = json_output(args)
    params = machine_params(args)
    mp = part(params, "motion")
    if getattr(args, "trajectory", None) or manoeuvre_choice(args, params) in mp.MANOEUVRES:
        motions = [(motion_name(args), trajectory_of(args, params, check=False), None)]
    else:
        if args.samples < 2:
            raise UsageError(f"--samples must be >= 2, got {args.samples}")
        if args.period is not None:
            positive(args, period=args.period)
        count = len(room_of(params).DOF_NAMES) if args.manoeuvre == "all" else 1
        refuse_if_too_large(count * args.samples, 2000, f"check --manoeuvre {args.manoeuvre}")
        motions = [(m.name, m.trajectory, m) for m in dof_motions(args, params)]
    results = [_check_one(args, params, *motion) for motion in motions]
    return finish_check(args, output, results, {"machine": _name(params)})


def _name(params) -> str:
    from ..machines import room_of

    return room_of(params).NAME


def finish_check(args: argparse.Namespace, output: str | None, results: list[dict], head: dict) -> int:
    """``check``'s end for either machine: the JSON (one motion's dict; for ``--manoeuvre all`` every
    DOF manoeuvre's under ``manoeuvres``), the ``all`` summary line, and the exit status (0: every
    motion within limits)."""
    ok = all(r["within_limits"] for r in results)
    if args.manoeuvre == "all":
        bad = [r["motion"] for r in results if not r["within_limits"]]
        print(f"all: {len(results) - len(bad)} of {len(results)} DOF manoeuvres within limits"
              + (f"; violated along {', '.join(bad)}" if bad else ""))
        if output:
            write_json(output, {**head, "motion": "all", "within_limits": ok, "manoeuvres": results})
    elif output:
        write_json(output, results[0])
    return 0 if ok else 1


def _check_one(args: argparse.Namespace, params, name: str, traj, sizing) -> dict:
    """One motion checked (:func:`cmd_check`) by the machine's own limits (its ``motion`` part's
    ``check_rows``), the ``[motion]`` limits from the poses and the limits between the samples: prints
    the verdict, returns the JSON's dict."""
    from ..machines import part, room_of
    from ._check import MotionBoxes, between_rows, between_text, motion_rows

    mp = part(params, "motion")
    if sizing is not None:
        print(sizing.describe())
    # rows counted from 1, as in the CSV's data rows and the other commands' messages
    rows, smallest, info = mp.check_rows(params, traj.t, traj.x, traj.dx, traj.ddx, first=1)
    rows += motion_rows(MotionBoxes.of(params, room_of(params)), traj.t, traj.x)
    if args.between and len(traj) >= 4:
        from ..motion import between_samples

        td, xd, dxd, ddxd = between_samples(traj.t, traj.x, args.between)
        dense, _, _ = mp.check_rows(params, td, xd, dxd, ddxd, first=0, dense=True)
        rows += between_rows(dense, rows, traj.t, args.between)
    result = {"machine": _name(params), "motion": name, "samples": len(traj), "within_limits": not rows,
              "violations": rows, **info, "smallest_margin": smallest}
    if sizing is not None:
        result["sizing"] = sizing.as_dict()
    if not rows:
        print(f"within limits: {len(traj)} samples of {name} ({mp.checked_text(params, info)}; "
              f"acceleration_max and jerk_max from the poses; {between_text(args)})")
        return result
    print(f"{len(rows)} limit(s) violated along {name} ({len(traj)} samples):")
    for r in rows:
        if "worst_margin" in r:
            worst = f"worst margin {r['worst_margin']:.6g} at row {r['worst_row']}"
        else:
            worst = (f"worst {_quantity(r['worst_value'], r['unit'])} at row {r['worst_row']} "
                     f"(t = {r['worst_t']:g} s); allowed {_quantity(r['allowed'], r['unit'])}")
        print(f"  {r['limit']}: first at row {r['first_row']} (t = {r['first_t']:g} s), {worst}")
    return result


def _quantity(value: float | list[float], unit: str) -> str:
    """A value or an interval with its unit; angles also in degrees."""
    if isinstance(value, list):
        text = f"[{value[0]:.6g}, {value[1]:.6g}] {unit}"
        return text + (f" ([{math.degrees(value[0]):.4g}, {math.degrees(value[1]):.4g}] deg)"
                       if unit == "rad" else "")
    text = f"{value:.6g} {unit}" if unit != "condition number" else f"condition number {value:.4g}"
    return text + (f" ({math.degrees(value):.4g} deg)" if unit == "rad" else "")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("workspace", help="where the machine can go: excursions, speed and acceleration "
                                         "envelope, workspace maps and singularities")
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (default: the spec's)")
    p.add_argument("--neutral", nargs=3, type=float, metavar=("H", "PHI", "PSI"),
                   help="neutral pose (m, rad, rad); default geometry.neutral or mid heave, level")
    p.add_argument("--grid", type=int, default=41, help="grid points per axis of the maps (default 41)")
    p.add_argument("--output", metavar="FILE.json", help="write the report as JSON")
    p.add_argument("--plots", metavar="DIR", help="write the workspace figures (PNG) into DIR")
    p.set_defaults(func=cmd_workspace)

    p = sub.add_parser("check", help="every limit along a motion: exit 0 'within limits', or exit 1 and "
                                     "the violated limits")
    motion_args(p)
    p.add_argument("--between", type=int, default=8, metavar="N",
                   help="check every limit also at N points of every sample interval on the motion a "
                        "machine follows between the samples: the not-a-knot cubic spline through the poses, "
                        "its rates and accelerations (default 8; 0: at the samples only)")
    p.add_argument("--output", metavar="FILE.json", help="also write the result as JSON")
    p.set_defaults(func=cmd_check)
