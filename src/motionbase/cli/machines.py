"""``motionbase machines compare``: machines side by side, two or more
(:mod:`motionbase.compare_machines`)."""

from __future__ import annotations

import argparse
import time

from ._common import UsageError, check_folder


def cmd_compare(args: argparse.Namespace) -> None:
    from ..compare_machines import machine_spec, write_comparison
    from ..cueing.flight import FlightError, load_flight_csv, run_jsbsim
    from ..params import ParameterError

    if not args.params or len(args.params) < 2:
        raise UsageError("machines compare needs at least two --params FILE (e.g. examples/limits.toml and "
                         "examples/stewart.toml)")
    out = check_folder(args.output, "--output")
    try:
        specs = [machine_spec(p) for p in args.params]
    except ParameterError as exc:
        raise UsageError(str(exc)) from None
    flights = {}
    try:
        for path in args.input or []:
            fl = load_flight_csv(path)
            flights[fl.source.rsplit("/", 1)[-1].removesuffix(".csv")] = fl
        for script in args.jsbsim or []:
            flights[script.rsplit("/", 1)[-1].removesuffix(".xml")] = run_jsbsim(script, rate=100.0,
                                                                                 end=args.end)
    except FlightError as exc:
        raise UsageError(str(exc)) from None
    t0 = time.perf_counter()
    result, files = write_comparison(specs, flights, out)
    from ..compare_machines import markdown

    print(markdown(result))
    print(f"wrote {len(files)} files to {out} in {time.perf_counter() - t0:.0f} s")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("machines", help="machines side by side (compare)")
    s = p.add_subparsers(dest="machines_command", required=True, metavar="compare",
                         help="compare: machines on the same numbers")
    c = s.add_parser("compare", help="machines on the same numbers: datasheet, manoeuvres, flights")
    c.add_argument("--params", action="append", metavar="FILE.toml",
                   help="a machine's parameter file (give two or more; machine = \"stewart6\" for the "
                        "Stewart platform)")
    c.add_argument("--jsbsim", action="append", metavar="SCRIPT",
                   help="a flight every machine cues (repeatable)")
    c.add_argument("--input", action="append", metavar="FLIGHT.csv", help="a flight CSV (repeatable)")
    c.add_argument("--end", type=float, help="stop the JSBSim runs after this many seconds")
    c.add_argument("--output", metavar="DIR", required=True, help="comparison.json, summary.md and figures")
    c.set_defaults(func=cmd_compare)
