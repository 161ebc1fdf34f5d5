"""The ``motionbase`` command: a thin layer over the library.

User mistakes (bad options, bad files, poses outside the workspace, solvers that
do not converge) end with exit status 2 and one line on stderr; output files are
written whole or not at all.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from . import kinematics as kin
from .params import ParameterError, Parameters, load_params
from .tables import format_table, write_table
from .trajectory import (
    MANOEUVRES,
    SPLINES,
    Trajectory,
    TrajectoryError,
    load_trajectory_csv,
    manoeuvre,
)

__all__ = ["main", "UsageError"]


class UsageError(Exception):
    """A user mistake reported as one line on stderr with exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        raise UsageError(f"{self.prog}: {message}")


KINEMATICS_COLUMNS = ("t", "h", "phi", "psi", "q1", "q2", "q3", "dq1", "dq2", "dq3",
                      "ddq1", "ddq2", "ddq3", "alpha1", "alpha2", "alpha3", "dalpha1", "dalpha2",
                      "dalpha3", "ddalpha1", "ddalpha2", "ddalpha3", "beta1", "beta2", "beta3",
                      "dbeta1", "dbeta2", "dbeta3", "ddbeta1", "ddbeta2", "ddbeta3")


def _motion_args(p: argparse.ArgumentParser, trajectory: bool = True) -> None:
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--manoeuvre", choices=MANOEUVRES, help="one of the paper's manoeuvres")
    if trajectory:
        src.add_argument("--trajectory", metavar="FILE.csv",
                         help="own motion: CSV with columns t,h,phi,psi "
                              "[,dh,dphi,dpsi,ddh,ddphi,ddpsi]")
        p.add_argument("--spline", choices=SPLINES, default="quintic",
                       help="how rates are obtained from --trajectory samples (default quintic)")
    p.add_argument("--period", type=float, default=3.0, help="manoeuvre period T in s (default 3)")
    p.add_argument("--samples", type=int, default=301, help="samples over [0, T] (default 301)")
    p.add_argument("--heave", type=float, default=1.2,
                   help="heave h in m held during roll and pitch (default 1.2)")
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (default: the spec's)")


def _output_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--output", metavar="FILE.csv|FILE.json",
                   help="write the table to a file instead of stdout")


def _params(args: argparse.Namespace) -> Parameters:
    return load_params(args.params)


def _trajectory(args: argparse.Namespace, params: Parameters) -> Trajectory:
    if getattr(args, "trajectory", None):
        traj = load_trajectory_csv(args.trajectory, spline=args.spline)
        kin.check_workspace(params, traj.x, label=f"{args.trajectory}: row", first=1)
        return traj
    if args.samples < 2:
        raise UsageError(f"--samples must be >= 2, got {args.samples}")
    if not args.period > 0:
        raise UsageError(f"--period must be > 0, got {args.period}")
    traj = manoeuvre(args.manoeuvre, period=args.period, samples=args.samples, heave=args.heave,
                     heave_range=tuple(params.heave_range))
    kin.check_workspace(params, traj.x)
    return traj


def _emit(columns: dict[str, np.ndarray], output: str | None) -> None:
    if output:
        try:
            write_table(output, columns)
        except (ValueError, OSError) as exc:
            raise UsageError(str(exc)) from None
    else:
        print(format_table(columns))


def _json_output(args: argparse.Namespace) -> str | None:
    """``--output`` of the commands that write JSON, checked before any work is done."""
    if args.output and not args.output.endswith(".json"):
        raise UsageError(f"{args.output}: {args.command} writes JSON; name the file *.json")
    return args.output


def _write_json(path: str, obj: object) -> None:
    from .tables import write_text_atomic

    write_text_atomic(path, json.dumps(obj, indent=2) + "\n")


# ---------------------------------------------------------------------------
def cmd_kinematics(args: argparse.Namespace) -> None:
    params = _params(args)
    traj = _trajectory(args, params)
    k = kin.inverse_kinematics(params, traj.x, traj.dx, traj.ddx)
    cols: dict[str, np.ndarray] = {"t": traj.t, "h": traj.h, "phi": traj.phi, "psi": traj.psi}
    for name in ("q", "dq", "ddq", "alpha", "dalpha", "ddalpha", "beta", "dbeta", "ddbeta"):
        values = getattr(k, name)
        for leg in range(3):
            cols[f"{name}{leg + 1}"] = values[:, leg]
    _emit(cols, args.output)


def cmd_fk(args: argparse.Namespace) -> None:
    params = _params(args)
    q = np.array(args.legs, float)
    dq = None if args.rates is None else np.array(args.rates, float)
    res = kin.forward_kinematics(params, q, dq)
    out = dict(zip(("h", "phi", "psi"), res.x[0].tolist(), strict=True))
    if res.dx is not None:
        out.update(zip(("dh", "dphi", "dpsi"), res.dx[0].tolist(), strict=True))
    print(json.dumps(out))


def leg_forces_by(method: str, params: Parameters, traj: Trajectory) -> np.ndarray:
    """Leg forces (N, 3) along a trajectory by ``noc``, ``pinocchio`` or ``fast``."""
    if method == "noc":
        from . import noc

        return noc.leg_forces(params, traj)
    if method == "pinocchio":
        from . import pinocchio_model

        return pinocchio_model.leg_forces(params, traj)
    if method == "fast":
        from . import fast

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
    params = _params(args)
    if args.massless_legs:
        params = params.with_massless_legs()
    traj = _trajectory(args, params)
    _emit(leg_forces_columns(args.method, params, traj), args.output)


def compare_rows(params: Parameters, samples: int = 301, period: float = 3.0,
                 heave: float = 1.2) -> list[dict[str, object]]:
    """Largest NOC-Pinocchio leg-force difference per manoeuvre, with and without leg masses."""
    from . import noc, pinocchio_model

    rows = []
    for legs, p in (("with", params), ("massless", params.with_massless_legs())):
        model = pinocchio_model.MotionBaseModel(p)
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
    output = _json_output(args)
    rows = compare_rows(_params(args), samples=args.samples, period=args.period, heave=args.heave)
    if output:
        _write_json(output, rows)
        return
    print(f"{'manoeuvre':>10} {'legs':>9} {'max |NOC - Pinocchio| N':>25} {'peak N':>10} {'relative':>10}")
    for r in rows:
        print(f"{r['manoeuvre']:>10} {r['legs']:>9} {r['max_diff_N']:>25.3e} {r['peak_N']:>10.1f} "
              f"{r['relative']:>10.2e}")


def cmd_paper(args: argparse.Namespace) -> None:
    import time

    from tqdm import tqdm

    from .study import run_study, write_study

    params = _params(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: not a folder")
    start = time.perf_counter()
    with tqdm(total=8, desc="motionbase paper", unit="step", file=sys.stderr,
              disable=args.quiet) as bar:
        def step(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update(1)

        res = run_study(params, period=args.period, samples=args.samples, progress=step)
        step("figures and report")
        files = write_study(res, out)
        bar.update(bar.total - bar.n)
    print(f"wrote {len(files)} files to {out} in {time.perf_counter() - start:.1f} s "
          f"(report: {out / 'report.md'})")


def cmd_size(args: argparse.Namespace) -> None:
    from .sizing import format_sizing, sizing_table

    output = _json_output(args)
    params = _params(args)
    table = sizing_table(params, _trajectory(args, params))
    if output:
        _write_json(output, table)
    else:
        print(format_sizing(table))


def cmd_urdf(args: argparse.Namespace) -> None:
    from .urdf import write_model_files

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: not a folder")
    urdf, closures = write_model_files(_params(args), out)
    print(f"wrote {urdf} and {closures}")


def cmd_view(args: argparse.Namespace) -> None:
    import signal

    params = _params(args)
    if args.massless_legs:
        params = params.with_massless_legs()
    if not args.speed > 0:
        raise UsageError(f"--speed must be > 0, got {args.speed}")
    if args.loops < 0:
        raise UsageError(f"--loops must be >= 0, got {args.loops}")
    if args.html and not args.html.endswith((".html", ".htm")):
        raise UsageError(f"{args.html}: --html writes a web page; name the file *.html")
    traj = _trajectory(args, params)
    f = leg_forces_by(args.method, params, traj)
    legend = f"forces by {args.method}: red push, blue pull, peak {np.abs(f).max():.0f} N = 0.6 m"
    from . import viz

    if args.html:
        viz.write_html(args.html, params, traj.t, traj.x, f)
        print(f"wrote {args.html}: {len(traj.t)} frames over {traj.t[-1] - traj.t[0]:g} s, {legend}")
        return

    def stop(signum, frame):  # SIGTERM ends like Ctrl-C: through the finally below
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    vis = None
    try:
        vis = viz.MotionBaseVisualizer(params)
        print(f"meshcat viewer: {vis.url}", flush=True)
        print(f"playing {args.manoeuvre or args.trajectory} "
              f"({'until Ctrl-C' if args.loops == 0 else f'{args.loops} time(s)'}); {legend}", flush=True)
        vis.play(traj.t, traj.x, f, speed=args.speed, loops=args.loops)
    except KeyboardInterrupt:
        print("stopped", flush=True)
    finally:
        if vis is not None:
            vis.close()
        signal.signal(signal.SIGTERM, previous)


def cmd_bench(args: argparse.Namespace) -> None:
    from .bench import BenchmarkError, format_benchmark, run_benchmark

    if args.samples < 2 or args.repeats < 1:
        raise UsageError(f"need --samples >= 2 and --repeats >= 1, got {args.samples} and {args.repeats}")
    output = _json_output(args)
    try:
        result = run_benchmark(_params(args), samples=args.samples, repeats=args.repeats,
                               paper=not args.no_paper,
                               progress=None if args.quiet else
                               (lambda name: print(f"  timing {name} ...", file=sys.stderr, flush=True)))
    except BenchmarkError as exc:
        print(f"motionbase bench: contenders disagree: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    print(format_benchmark(result))
    if output:
        _write_json(output, result)


# ---------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="motionbase", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("kinematics", help="inverse kinematics of a manoeuvre (legs, angles, rates)")
    _motion_args(p)
    _output_arg(p)
    p.set_defaults(func=cmd_kinematics)

    p = sub.add_parser("fk", help="forward kinematics: platform pose from leg lengths")
    p.add_argument("--legs", nargs=3, type=float, required=True, metavar=("Q1", "Q2", "Q3"))
    p.add_argument("--rates", nargs=3, type=float, metavar=("DQ1", "DQ2", "DQ3"))
    p.add_argument("--params", metavar="FILE.toml")
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("forces", help="actuator forces of the legs along a motion")
    _motion_args(p)
    p.add_argument("--massless-legs", action="store_true", help="legs of zero mass (figure 7)")
    p.add_argument("--method", choices=("noc", "pinocchio", "both", "fast"), default="noc",
                   help="noc: the paper's N matrices; pinocchio: URDF + loop closures; both: the two "
                        "and their difference; fast: compiled body-by-body NOC (default noc)")
    _output_arg(p)
    p.set_defaults(func=cmd_forces)

    p = sub.add_parser("compare", help="NOC against Pinocchio leg forces for every manoeuvre")
    p.add_argument("--params", metavar="FILE.toml")
    p.add_argument("--samples", type=int, default=301)
    p.add_argument("--period", type=float, default=3.0)
    p.add_argument("--heave", type=float, default=1.2)
    p.add_argument("--output", metavar="FILE.json")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("size", help="actuator and joint sizing table along a motion")
    _motion_args(p)
    p.add_argument("--output", metavar="FILE.json")
    p.set_defaults(func=cmd_size)

    p = sub.add_parser("paper", help="reproduce the paper's figures 3-8 with CSVs and a report")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--params", metavar="FILE.toml")
    p.add_argument("--period", type=float, default=3.0)
    p.add_argument("--samples", type=int, default=301)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("urdf", help="write the URDF and loop-closure file for a parameter set")
    p.add_argument("--params", metavar="FILE.toml")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_urdf)

    p = sub.add_parser("view", help="watch a motion in the browser (meshcat), or write it as HTML")
    _motion_args(p)
    p.add_argument("--method", choices=("noc", "pinocchio", "fast"), default="noc",
                   help="how the drawn leg forces are computed (default noc)")
    p.add_argument("--massless-legs", action="store_true", help="legs of zero mass")
    p.add_argument("--html", metavar="FILE.html",
                   help="write a self-contained animated page instead of serving live")
    p.add_argument("--loops", type=int, default=0, help="times to play live; 0 = until Ctrl-C (default)")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed factor (default 1)")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("bench", help="time our routes against bare Pinocchio and MuJoCo, check agreement")
    p.add_argument("--samples", type=int, default=2000, help="RPH samples per run (default 2000)")
    p.add_argument("--repeats", type=int, default=7, help="timed runs per contender (default 7)")
    p.add_argument("--no-paper", action="store_true", help="skip timing 'motionbase paper'")
    p.add_argument("--params", metavar="FILE.toml")
    p.add_argument("--output", metavar="FILE.json", help="also write the results as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=cmd_bench)

    for extra in _EXTRA_COMMANDS:
        extra(sub)
    return parser


#: Subcommand registrars added by other modules of the CLI (kept in this list).
_EXTRA_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = []


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        args.func(args)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except (ParameterError, TrajectoryError, kin.KinematicsError, ValueError, OSError) as exc:
        print(f"motionbase: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("motionbase: interrupted", file=sys.stderr)
        return 130
    return 0


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

