"""Commands about the model itself: ``paper``, ``urdf``, ``bench``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ._common import (
    PARAMS_HELP,
    UsageError,
    check_folder,
    json_output,
    machine_of,
    params_of,
    positive,
    write_json,
)


def cmd_paper(args: argparse.Namespace) -> None:
    from tqdm import tqdm

    from ..study import run_study, write_study

    params = params_of(args)
    out = check_folder(args.out)
    if args.samples < 2:
        raise UsageError(f"--samples must be >= 2, got {args.samples}")
    positive(args, period=args.period)
    start = time.perf_counter()
    with tqdm(total=8, desc="motionbase paper", unit="step", file=sys.stderr,
              disable=args.quiet or None) as bar:  # None: no bar unless stderr is a terminal
        def step(name: str) -> None:
            bar.set_postfix_str(name)
            bar.update(1)

        res = run_study(params, period=args.period, samples=args.samples, progress=step)
        step("figures and report")
        files = _write_whole(lambda folder: write_study(res, folder), out)
        bar.update(bar.total - bar.n)
    print(f"wrote {len(files)} files to {out} in {time.perf_counter() - start:.1f} s "
          f"(report: {out / 'report.md'})")


def _write_whole(write, out: Path) -> list[Path]:
    """``write(folder)`` into a hidden folder beside ``out``, then its files moved into ``out``:
    an interrupted or failed run leaves nothing of its own in ``out``."""
    import shutil
    import tempfile

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        written = write(tmp)
        if not out.exists():
            tmp.rename(out)
            return [out / p.relative_to(tmp) for p in written]
        moved = []
        for p in written:
            dest = out / p.relative_to(tmp)
            dest.parent.mkdir(parents=True, exist_ok=True)
            p.replace(dest)
            moved.append(dest)
        return moved
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def cmd_urdf(args: argparse.Namespace) -> None:
    from ..machines.rph3.urdf import write_model_files
    from ..tables import write_text_atomic

    out = check_folder(args.out)
    if machine_of(args.params) == "stewart6":
        from ..machines.stewart6 import load_stewart
        from ..machines.stewart6.urdf import write_model_files as write_stewart
        from ..params import ParameterError

        try:
            sp = load_stewart(args.params)
        except ParameterError as exc:
            raise UsageError(str(exc)) from None
        from ..machines.stewart6.mjcf import mjcf_text as stewart_mjcf

        urdf, closures = write_stewart(sp, out)
        mjcf = out / "stewart6.xml"
        write_text_atomic(mjcf, stewart_mjcf(sp))
    else:
        from ..machines.rph3.mjcf import mjcf_text
        from ..pinocchio_model import single_root

        params = params_of(args)
        urdf, closures = write_model_files(params, out)
        mjcf = out / "motionbase.xml"
        write_text_atomic(mjcf, single_root(mjcf_text(params)))
    print(f"wrote {urdf} and {closures} (Pinocchio: the opened tree + loop closures) and {mjcf} (MJCF with "
          "connect equalities: MuJoCo and pin.buildModelAndConstraintsFromMJCF read it)")


def cmd_compile(args: argparse.Namespace) -> None:
    from ..compile import MACHINES, compile_machine, compile_machines

    names = MACHINES if args.machine == "all" else (args.machine,)
    if args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    if args.jobs == 1:
        for name in names:
            s = compile_machine(name, progress=lambda what, name=name: print(f"  {name}: {what}",
                                                                               file=sys.stderr, flush=True))
            print(f"{name}: every kernel ready in {s:.1f} s")
        return
    t0 = time.perf_counter()
    took = compile_machines(names, args.jobs, progress=lambda m, part, s: print(
        f"  {m}: {part} ({s:.1f} s)", file=sys.stderr, flush=True))
    for name in names:
        print(f"{name}: every kernel ready in {took[name]:.1f} s")
    print(f"{len(names)} machine(s) in {time.perf_counter() - t0:.1f} s on {args.jobs} processes")


def cmd_bench(args: argparse.Namespace) -> int:
    from ..bench import BenchmarkError, format_benchmark, run_benchmark

    positive(args, live_seconds=args.live_seconds)
    if args.samples < 2 or args.repeats < 1 or args.grid < 2 or not args.cue_hours > 0:
        raise UsageError(f"need --samples >= 2, --repeats >= 1, --grid >= 2 and --cue-hours > 0, got "
                         f"{args.samples}, {args.repeats}, {args.grid} and {args.cue_hours:g}")
    output = json_output(args)
    try:
        result = run_benchmark(params_of(args), samples=args.samples, repeats=args.repeats,
                               paper=not args.no_paper, grid=args.grid, cue_hours=args.cue_hours,
                               live_seconds=args.live_seconds,
                               progress=None if args.quiet else
                               (lambda name: print(f"  timing {name} ...", file=sys.stderr, flush=True)))
    except BenchmarkError as exc:
        print(f"motionbase: bench: contenders disagree: {exc}", file=sys.stderr)
        return 1
    print(format_benchmark(result))
    if output:
        write_json(output, result)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("paper", help="reproduce the paper's figures 3-8 with CSVs and a report")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for the figures, their CSVs and report.md (created when missing)")
    p.add_argument("--params", metavar="FILE.toml", help=PARAMS_HELP)
    p.add_argument("--period", type=float, default=3.0, help="manoeuvre period T in s (default 3)")
    p.add_argument("--samples", type=int, default=301, help="samples per manoeuvre (default 301)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("urdf", help="write the URDF and loop-closure file, and the MJCF, for a parameter set")
    p.add_argument("--params", metavar="FILE.toml", help=PARAMS_HELP)
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for motionbase.urdf, motionbase.closures.toml and motionbase.xml "
                        "(stewart6.* for a Stewart platform; created when missing)")
    p.set_defaults(func=cmd_urdf)

    p = sub.add_parser("bench", help="time our routes against bare Pinocchio and MuJoCo, check agreement")
    p.add_argument("--samples", type=int, default=2000, help="RPH samples per run (default 2000)")
    p.add_argument("--repeats", type=int, default=7, help="timed runs per contender (default 7)")
    p.add_argument("--no-paper", action="store_true", help="skip timing 'motionbase paper'")
    p.add_argument("--grid", type=int, default=101,
                   help="points per axis of the timed workspace grid (default 101)")
    p.add_argument("--cue-hours", type=float, default=1.0,
                   help="hours of 100 Hz flight the offline cueing is timed on (default 1)")
    p.add_argument("--live-seconds", type=float, default=10.0,
                   help="seconds the live loop runs at each of 500 Hz and 1 kHz (default 10)")
    p.add_argument("--params", metavar="FILE.toml", help=PARAMS_HELP)
    p.add_argument("--output", metavar="FILE.json", help="also write the results as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("compile",
                       help="compile every kernel now (numba caches them on disk), not at first use",
                       description="Run a few samples through every compiled capability, so that the first "
                                   "motionbase live, cue or track after an installation starts at once.")
    from ..machines import ROOMS

    p.add_argument("--machine", choices=(*ROOMS, "all"), default="all",
                   help="the machine whose kernels to compile (default all)")
    p.add_argument("--jobs", type=int, default=1,
                   help="processes compiling at once, the longest parts first (default 1: this process)")
    p.set_defaults(func=cmd_compile)
