"""Commands of design at scale: ``sweep`` (every design of a space) and ``optimize`` (the best one)."""

from __future__ import annotations

import argparse
import collections
import math
from pathlib import Path

import numpy as np

from ..trajectory import MANOEUVRES, SPLINES
from ._common import UsageError, output_file, refuse_if_too_large

#: Bytes per motion sample a worker holds while evaluating a design (float64 inputs and per-sample
#: results: 9 + 25 for the paper's machine, 18 + 7 + 43 + 18 + 2 for the Stewart platform).
_BYTES_PER_SAMPLE = (18 + 7 + 43 + 18 + 2) * 8


def _engine_args(p: argparse.ArgumentParser, unit: str) -> None:
    """The arguments sweep and optimize share (``unit``: what the progress bar counts)."""
    p.add_argument(
        "--space", required=True, metavar="SPACE.toml", help="the design space ([sweep], [sampling])"
    )
    p.add_argument(
        "--params", metavar="BASE.toml", help="everything the space does not sweep (default: the spec's); "
        'its machine (rph3, or machine = "stewart6") is the machine swept'
    )
    p.add_argument(
        "--manoeuvres",
        metavar="LIST",
        help=f"comma-separated manoeuvres every design flies (default {','.join(MANOEUVRES)}; "
        "heave,roll,pitch for a stewart6 machine; none when --trajectory is given)",
    )
    p.add_argument("--samples", type=int, default=301, help="samples per manoeuvre (default 301)")
    p.add_argument(
        "--trajectory",
        action="append",
        default=[],
        metavar="FILE.csv",
        help="a motion every design flies too (t,h,phi,psi[,...], or t,surge,...,yaw for a stewart6 "
        "machine; e.g. a cued flight); repeatable",
    )
    p.add_argument("--spline", choices=SPLINES, default="quintic", help="rates of --trajectory samples")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask cluster")
    where.add_argument("--workers", type=int, help="workers of the local cluster (default: one per core)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to reach --scheduler (default 10)")
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=f"progress bar with {unit}/s on stderr (default: when stderr is a terminal)",
    )


def _job(args: argparse.Namespace, search: bool):
    from ..sweep.space import load_space
    from ..sweep.table import build_job

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if args.scheduler is not None and not args.scheduler.strip():
        raise UsageError("--scheduler needs an address, e.g. tcp://127.0.0.1:8786")
    if args.samples < 2:
        raise UsageError(f"--samples must be >= 2, got {args.samples}")
    base = _base(args)
    from ..sweep.schema import schema_for

    if args.manoeuvres is None:
        names = [] if args.trajectory else list(schema_for(base).manoeuvres)
    else:
        names = [n.strip() for n in args.manoeuvres.split(",") if n.strip()]
        bad = [n for n in names if n not in MANOEUVRES]
        if bad:
            raise UsageError(
                f"--manoeuvres: unknown manoeuvre {bad[0]!r} (choose from {', '.join(MANOEUVRES)})"
            )
        if not names and not args.trajectory:
            raise UsageError("--manoeuvres is empty and no --trajectory is given: a sweep needs a motion")
    space = load_space(args.space, base, search=search)
    trajectories = [(path, _trajectory(path, args.spline, base)) for path in args.trajectory]
    samples = len(names) * args.samples + sum(len(t[0] if isinstance(t, tuple) else t)
                                              for _, t in trajectories)
    workers = args.workers or 1
    refuse_if_too_large(samples, _BYTES_PER_SAMPLE * workers, f"{args.command}: the motions")
    return build_job(space, names, args.samples, trajectories)


def _base(args: argparse.Namespace):
    """The base parameters, of the machine the file names."""
    from ..machines import load_machine_params

    return load_machine_params(args.params)


def _trajectory(path: str, spline: str, base):
    """A trajectory CSV as a :class:`~motionbase.trajectory.Trajectory` or ``(x, dx, ddx)``, its pose
    columns the base machine's DOF names (the machine's own reader, :mod:`..sweep.schema`)."""
    from ..sweep.schema import schema_for

    schema = schema_for(base)
    if spline not in schema.trajectory_splines:
        splines = " or ".join(schema.trajectory_splines)
        raise UsageError(f"--spline: a {schema.machine} trajectory's missing rates come from the {splines} "
                         "spline")
    return schema.read_trajectory(path, spline)


def _client(args: argparse.Namespace):
    from ..sweep.engine import cluster

    return cluster(scheduler=args.scheduler, workers=args.workers, timeout=args.timeout)


def _output_folder(path: str) -> Path:
    out = Path(path)
    if not out.parent.is_dir():
        raise UsageError(f"{path}: folder {out.parent} does not exist")
    return out


def _rate(v: float) -> str:
    """A rate for people: thousands separated, two significant digits below 100 (never "0")."""
    if not math.isfinite(v):
        return "too fast to time"
    return f"{v:,.0f}" if v >= 100 else f"{v:.2g}"


def cmd_sweep(args: argparse.Namespace) -> None:
    from ..sweep.engine import SweepError, read_results, run_sweep

    out = _output_folder(args.output)
    if args.chunk is not None and args.chunk < 1:
        raise UsageError(f"--chunk must be >= 1, got {args.chunk}")
    if args.plots and Path(args.plots).exists() and not Path(args.plots).is_dir():
        raise UsageError(f"{args.plots}: --plots must be a folder, and this is a file")
    job = _job(args, search=False)
    try:
        with _client(args) as client:
            summary = run_sweep(
                job, out, client, chunk=args.chunk, resume=args.resume, progress=args.progress
            )
        table = read_results(out)
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    space = job.space
    rate = f"{_rate(summary.designs_per_s)} designs/s" if summary.computed else "nothing left to compute"
    warm = (f" (after {summary.warm_seconds:.1f} s loading the kernels into the workers, compiling them "
            "if the cache was cold)" if summary.warm_seconds >= 2.0 else "")
    print(
        f"swept {summary.designs} designs ({len(space.keys)} keys; {len(job.motion_names)} motions, "
        f"{job.motions.shape[1]} samples per design) on {summary.workers} workers in "
        f"{summary.seconds:.2f} s: {rate}{warm}"
    )
    if summary.skipped:
        print(f"resumed: {summary.skipped} designs were already done, {summary.computed} computed now")
    _print_findings(table, space.keys)
    print(f"wrote {out} ({summary.chunks} parts)")
    if args.plots:
        from ..sweep.plots import write_plots

        for path in write_plots(table, list(space.keys), args.plots):
            print(f"wrote {path}")


def _binding_most_often(table) -> str:
    binding = collections.Counter(v for v in table["binding"].to_pylist() if v)
    return ", ".join(f"{name} ({count})" for name, count in binding.most_common(3))


def _print_findings(table, keys) -> None:
    feasible = np.asarray(table["feasible"].to_numpy(zero_copy_only=False), dtype=bool)
    n = table.num_rows
    top = _binding_most_often(table)
    print(
        f"feasible: {int(feasible.sum())} of {n} ({100 * feasible.mean():.1f} %); binding most often: {top}"
    )
    force = np.asarray(table["peak_force_N"].to_numpy(zero_copy_only=False), dtype=float)
    ok = feasible & np.isfinite(force)
    if ok.any():
        i = int(np.flatnonzero(ok)[np.argmin(force[ok])])
        row = {k: table[k][i].as_py() for k in keys}
        at = ", ".join(f"{k} = {v:.6g}" for k, v in row.items())
        print(
            f"smallest peak force of a feasible design: {force[i] / 1e3:.3f} kN "
            f"(design {table['design'][i].as_py()}: {at})"
        )


def cmd_optimize(args: argparse.Namespace) -> int:
    from ..sweep.engine import SweepError
    from ..sweep.optimize import optimize, parse_objective, parse_requirement
    from ..tables import write_text_atomic

    several = len(args.objective) > 1
    if several and args.maximize:
        raise UsageError("--maximize applies to a single --objective; with several write max:NAME")
    if several:
        out = Path(args.output)
        if args.output.endswith(".toml"):
            raise UsageError(
                f"{args.output}: with several objectives --output is a folder for the Pareto designs"
            )
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise UsageError(f"{args.output}: exists; the Pareto designs go into a new or empty folder")
        _output_folder(args.output)
        history = args.history or str(out / "trials.parquet")
    else:
        output_file(args.output, (".toml",), "the best design as a parameter file")
        history = args.history or str(Path(args.output).with_suffix("")) + "_trials.parquet"
    if not history.endswith((".parquet", ".csv")):
        raise UsageError(f"{history}: the trial history is a table; name it *.parquet or *.csv")
    if not (several and Path(history).parent == Path(args.output)):
        _output_folder(history)
    if args.trials < 1:
        raise UsageError(f"--trials must be >= 1, got {args.trials}")
    if args.resume and not args.study:
        raise UsageError("--resume continues the journal of --study FILE; give --study")
    if args.study:
        _output_folder(args.study)
    job = _job(args, search=True)
    try:
        objectives = [parse_objective(o, job.space) for o in args.objective]
        if len({c for c, _ in objectives}) != len(objectives):
            raise ValueError(f"an objective is given twice ({', '.join(args.objective)})")
        reqs = [parse_requirement(r, job.space) for r in args.require]
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    maximize = [m or bool(args.maximize) for _, m in objectives]
    try:
        with _client(args) as client:
            res = optimize(
                job,
                [c for c, _ in objectives],
                reqs,
                client,
                trials=args.trials,
                seed=args.seed,
                maximize=maximize,
                study=args.study,
                resume=args.resume,
                progress=args.progress,
            )
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    if several:
        Path(args.output).mkdir(exist_ok=True)
    _write_history(res.history, history)
    if res.resumed:
        print(f"resumed: {res.resumed} trials were already done ({args.study})")
    met = int(np.asarray(res.history["meets_requirements"].to_numpy(zero_copy_only=False)).sum())
    needs = "; ".join(r.text for r in reqs) or "none"
    new = res.trials - res.resumed
    print(
        f"{new} {'new ' if res.resumed else ''}trials in {res.seconds:.2f} s "
        f"({new / max(res.seconds, 1e-9):.0f} trials/s); {met} of {res.trials} meet the requirements "
        f"({needs})"
    )
    print(f"wrote {history}")
    if not res.pareto:
        what = "no Pareto design is written" if several else f"{args.output} is not written"
        print(f"no trial met the requirements; {what}")
        _print_shortfall(res.history, reqs)
        return 1
    goals = ", ".join(f"{d[:3]} {c}" for c, d in zip(res.objectives, res.directions, strict=True))
    source = f"motionbase optimize over {args.space} ({res.trials} trials; {goals})"
    tail = f"Requirements: {needs}. Motions: {', '.join(job.motion_names)}."
    if not several:
        values = _values_text(res.values(res.best_trial))
        print(
            f"best: trial {res.best_trial}, {res.objective} = {res.best_value:.6g} ({res.direction}d) "
            f"at {values}"
        )
        header = (
            f"The best design found by {source}:\n"
            f"{res.direction} {res.objective} = {res.best_value:.9g} at {values}.\n{tail}"
        )
        write_text_atomic(args.output, res.parameters(res.best_trial).to_toml(header))
        print(f"wrote {args.output}")
        return 0
    _write_pareto(res, Path(args.output), source, tail)
    return 0


def _print_shortfall(history, reqs) -> None:
    """How many trials met each requirement, and for ``feasible`` the limits that bound."""
    from ..sweep.optimize import _number

    for r in reqs:
        met = sum(r.met(_number(v)) for v in history[r.column].to_pylist())
        line = f"  {r.text}: met by {met} of {history.num_rows} trials"
        if r.column == "feasible":
            line += f"; binding most often: {_binding_most_often(history)}"
        print(line)


def _values_text(values: dict[str, float]) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in values.items())


def _write_pareto(res, out: Path, source: str, tail: str) -> None:
    """One parameter file per Pareto design, ``pareto.csv`` listing them, and a table."""
    import csv
    import io

    from ..tables import write_text_atomic

    keys = [k for k in res.space.keys if k not in res.objectives]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["file", "trial", *res.objectives, *keys])
    n = len(res.pareto)
    print(f"Pareto set: {n} design{'s' if n != 1 else ''} ({', '.join(res.objectives)})")
    width = max(12, *(len(c) for c in res.objectives))
    print(f"  {'trial':>6}  " + "  ".join(f"{c:>{width}}" for c in res.objectives))
    for k, trial in enumerate(res.pareto):
        row = res.row(trial)
        name = f"pareto-{k:03d}.toml"
        objectives = [float(row[c]) for c in res.objectives]
        at = ", ".join(f"{c} = {v:.9g}" for c, v in zip(res.objectives, objectives, strict=True))
        header = (
            f"Pareto design {k} (trial {trial}) found by {source}:\n"
            f"{at} at {_values_text(res.values(trial))}.\n{tail}"
        )
        write_text_atomic(out / name, res.parameters(trial).to_toml(header))
        w.writerow([name, trial, *(repr(v) for v in objectives), *(repr(float(row[c])) for c in keys)])
        if k < 20:
            print(f"  {trial:>6}  " + "  ".join(f"{v:>{width}.6g}" for v in objectives))
    if len(res.pareto) > 20:
        print(f"  ... and {len(res.pareto) - 20} more (pareto.csv)")
    write_text_atomic(out / "pareto.csv", buf.getvalue())
    print(f"wrote {n} parameter file{'s' if n != 1 else ''} and pareto.csv into {out}")


def _write_history(table, path: str) -> None:
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    from ..tables import atomic_output

    with atomic_output(path) as tmp:
        if path.endswith(".csv"):
            pacsv.write_csv(table, tmp)
        else:
            pq.write_table(table, tmp)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="evaluate every design of a space (forces, speeds, excursions, limits) into Parquet"
    )
    _engine_args(p, "designs")
    p.add_argument(
        "--output", required=True, metavar="RESULTS.parquet", help="the dataset (a folder of parts)"
    )
    p.add_argument("--resume", action="store_true", help="finish an interrupted sweep into the same --output")
    p.add_argument("--chunk", type=int, help="designs per task (default: about 8 tasks per worker, <= 2000)")
    p.add_argument("--plots", metavar="DIR", help="Pareto front and heatmaps (PNG) into this folder")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        "optimize", help="the design of a space that minimises an objective under requirements"
    )
    _engine_args(p, "trials")
    p.add_argument(
        "--objective",
        required=True,
        action="append",
        metavar="[min:|max:]COLUMN",
        help="a result column to minimise (peak_force, peak_speed, peak_power, roll_excursion, ...), "
        "max:COLUMN to maximise; repeat it for a Pareto set",
    )
    p.add_argument("--maximize", action="store_true", help="maximise the (single) objective instead")
    p.add_argument(
        "--require",
        action="append",
        default=[],
        metavar="'COLUMN >= VALUE'",
        help="a requirement, e.g. 'roll_excursion >= 0.35' or feasible; repeatable",
    )
    p.add_argument("--trials", type=int, default=200, help="designs to evaluate (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampler (default 0)")
    p.add_argument(
        "--output",
        required=True,
        metavar="BEST.toml|DIR",
        help="the best design's parameter file; with several objectives a new folder for the Pareto designs",
    )
    p.add_argument(
        "--history",
        metavar="TRIALS.parquet",
        help="every trial's row (default BEST_trials.parquet, or DIR/trials.parquet)",
    )
    p.add_argument(
        "--study",
        metavar="STUDY.journal",
        help="keep every trial in this Optuna journal as it finishes, so a killed run can --resume",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue the optimisation the --study journal holds"
    )
    p.set_defaults(func=cmd_optimize)
