"""Commands of motion cueing: ``flight`` (JSBSim to CSV) and ``cue`` (flight to platform motion)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ._common import MIN_MOTION_RATE_HZ, UsageError, check_folder, output_file, positive


def _output_csv(path: str | None) -> str:
    if not path:
        raise UsageError("--output FILE.csv is required")
    return output_file(path, (".csv",), "a CSV table")


def _flight(args: argparse.Namespace):
    from ..cueing.flight import load_flight_csv, run_jsbsim

    positive(args, rate=args.rate)
    if args.command == "cue" and args.rate < MIN_MOTION_RATE_HZ:
        raise UsageError(f"--rate {args.rate:g} Hz: a machine's motion needs at least "
                         f"{MIN_MOTION_RATE_HZ:g} Hz (the cueing's shaper and the guard take one "
                         "jerk-limited step a tick)")
    if getattr(args, "input", None):
        flight = load_flight_csv(args.input, sign_check=not args.no_sign_check)
        return flight.resampled(args.rate) if args.command == "cue" else flight
    if args.end is not None:
        positive(args, end=args.end)
    return run_jsbsim(args.jsbsim, rate=args.rate, end=args.end)


def _gains(args: argparse.Namespace):
    """The cueing file's [gain] table (motionbase.cueing.gains), said when it changes anything."""
    from ..cueing.gains import GainError, load_gains

    try:
        gains = load_gains(getattr(args, "cueing", None))
    except GainError as exc:
        raise UsageError(str(exc)) from None
    if not gains.identity:
        print(f"axis gains from {args.cueing}: {gains.describe()}")
    return None if gains.identity else gains


def cmd_flight(args: argparse.Namespace) -> None:
    from ..cueing.flight import SHIPPED_FLIGHTS, write_flight_csv

    if args.list:
        for name, what in SHIPPED_FLIGHTS.items():
            print(f"{name}: {what}")
        print("(any script JSBSim ships works too, e.g. c1723, or a path to your own)")
        return
    if not args.jsbsim:
        raise UsageError("flight needs --jsbsim SCRIPT (or --list)")
    output = _output_csv(args.output)
    flight = _flight(args)
    write_flight_csv(output, flight)
    print(f"wrote {output}: {len(flight)} samples over {flight.duration:g} s at {args.rate:g} Hz "
          f"({flight.source})")


def cmd_drive(args: argparse.Namespace) -> None:
    """A car through a standard manoeuvre (CommonRoad's multi-body model): the driver's specific
    force and rates as a flight CSV, and/or sent live as a driving game's packets."""
    from ..cueing.vehicle import drive, write_drive_csv
    from ..live.sources import DRIVING_KINDS, parse_endpoint

    output = output_file(args.output, (".csv",), "a CSV table") if args.output else None
    send = None
    if args.send:
        kind, sep, rest = args.send.partition(":")
        if kind not in DRIVING_KINDS or not sep:
            import difflib

            close = difflib.get_close_matches(kind.lower(), DRIVING_KINDS, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]}:{rest or 'PORT'}?)" if close and kind else ""
            raise UsageError(f"--send {args.send!r}: expected PROTOCOL:[HOST:]PORT with PROTOCOL one of "
                             + ", ".join(DRIVING_KINDS) + hint)
        send = (kind, *parse_endpoint(rest, f"--send {kind}"))
    if not output and not send:
        raise UsageError("drive needs --output FILE.csv, --send PROTOCOL:[HOST:]PORT or both")
    pause = None
    if args.pause:
        try:
            a, b = (float(v) for v in args.pause.split(","))
        except ValueError:
            raise UsageError(f"--pause {args.pause!r}: expected T0,T1 in s") from None
        if not (0 <= a < b):
            raise UsageError(f"--pause {args.pause!r}: expected 0 <= T0 < T1")
        pause = (a, b)
    positive(args, rate=args.rate, speed=args.speed)
    d = drive(args.manoeuvre, rate=args.rate, vehicle=args.vehicle, direction=args.direction)
    if output:
        write_drive_csv(output, d)
        print(f"wrote {output}: {d.t.size} samples over {d.t[-1]:.2f} s at {args.rate:g} Hz ({d.name})")
    if send:
        from ..live.sources.packets import packets
        from ..live.sources.packets import send as send_packets

        kind, host, port = send
        print(f"sending {d.name} as {kind} packets to {host}:{port} at 60 Hz ({d.t[-1] / args.speed:.1f} s)",
              flush=True)
        n = send_packets(packets(d.t, d.f, d.omega, d.attitude, kind, pause=pause), host, port, args.speed)
        print(f"sent {n} datagrams")


def cmd_omct(args: argparse.Namespace) -> None:
    """The cueing chain's frequency response at the pilot's head (OMCT-style): a table, a JSON and
    Bode plots in a folder."""
    import json

    from ..cueing.omct import AMPLITUDES, FREQUENCIES, TESTS, omct, write_bode
    from ..cueing.washout import load_settings

    folder = check_folder(args.output, "--output")
    tests = list(TESTS) if not args.tests else [t.strip() for t in args.tests.split(",")]
    for name in tests:
        if name not in TESTS:
            raise UsageError(f"--tests: {name!r} is not a test (one of {', '.join(TESTS)})")
    amps = {}
    for item in filter(None, (args.amplitude or "").split(",")):
        key, eq, value = item.partition("=")
        try:
            v = float(value)
        except ValueError:
            v = float("nan")
        if not eq or key not in AMPLITUDES or not v > 0:
            raise UsageError(f"--amplitude {item!r}: expected CHANNEL=VALUE > 0 with CHANNEL one of "
                             + ", ".join(AMPLITUDES))
        amps[key] = v
    from ..machines import load_machine_params

    params = load_machine_params(args.params)
    settings = load_settings(args.cueing)
    mpc = _mpc_settings(args) if args.algorithm == "mpc" else None
    points = omct(params, args.algorithm, settings, mpc, tests=tests, amplitudes=amps)
    from pathlib import Path

    from ..tables import atomic_output

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_output(out / "omct.csv") as tmp:
        tmp.write_text("test,omega_rad_s,gain,phase_deg,guarded_share\n" + "".join(
            f"{p.test},{p.omega!r},{p.gain!r},{p.phase_deg!r},{p.guarded!r}\n" for p in points))
    (out / "omct.json").write_text(json.dumps(
        {"algorithm": args.algorithm, "frequencies_rad_s": list(FREQUENCIES),
         "amplitudes": dict(AMPLITUDES, **amps), "tests": {t: list(TESTS[t]) for t in tests},
         "points": [p.__dict__ for p in points]}, indent=1))
    write_bode(points, out / "bode.png",
               f"{args.algorithm} cueing, OMCT-style frequency response at the head")
    bound = sum(p.guarded > 0 for p in points)
    print(f"wrote omct.csv, omct.json, bode.png to {folder}: {len(tests)} tests x {len(FREQUENCIES)} "
          f"frequencies" + (f"; the guard acted at {bound} points (a limit bound: not the algorithm's "
                            f"transfer function there)" if bound else ""))


def _mpc_settings(args: argparse.Namespace):
    """The [mpc] table of --cueing, with cue's --prediction over the file's (oracle is an algorithm of its
    own: mpc-oracle)."""
    from ..cueing.mpc import PREDICTIONS, MPCError, load_mpc_settings

    live = getattr(args, "prediction", None)
    override = {"prediction": live} if live in PREDICTIONS and live != "oracle" else {}
    try:
        return load_mpc_settings(args.cueing, **override)
    except MPCError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"{args.cueing}: {exc.strerror}") from None


def _compare(args: argparse.Namespace, params, settings, report) -> None:
    from ..cueing.compare import ALGORITHMS, actuator_columns, comparison_rows, write_comparison
    from ..tables import format_table

    names = [n.strip() for n in args.compare.split(",") if n.strip()]
    bad = [n for n in names if n not in ALGORITHMS]
    if bad or not names:
        raise UsageError(f"--compare: unknown algorithm {bad[0] if bad else '(none)'!r} "
                         f"(known: {', '.join(ALGORITHMS)})")
    if report is None:
        raise UsageError("--compare needs --report DIR (the table, the metrics and the plots go there)")
    if args.output:
        raise UsageError("--compare writes a report, not a motion: drop --output (or cue one algorithm)")
    mpc = _mpc_settings(args)
    flight = _flight(args)
    title = Path(flight.source).name if args.input else (flight.source or "flight")
    metrics, files = write_comparison(params, flight, report, names, settings, mpc, title=title)
    rows = comparison_rows(title, metrics, params)
    force_col, speed_col, _ = actuator_columns(params)   # in the machine's units
    cols = ["algorithm", "total", "fx", "fy", "fz", "p", "q", "r", "vs classical", force_col, speed_col,
            "within limits", "jerk p99 / limit", "flips %", "buzz m/s2", "smooth", "solve p99 ms"]
    print(f"{title}: RMS perceived error in thresholds per channel over the {flight.duration:g} s of "
          "flight (total: their sum; none: the platform held still); smoothness from the commanded poses: "
          "the jerk's p99 over jerk_max on the worst axis, the share of samples whose acceleration change "
          "flips sign, the head's specific force above 5 Hz (RMS, worst axis)")
    print(format_table({c: [r[c] for r in rows] for c in cols}, digits=3, units=False))
    for alg, m in metrics.items():
        for why in m["smoothness"]["rough"]:
            print(f"warning: {alg}: the commands are rough: {why}")
    print(f"wrote {len(files)} files to {report}")


def cmd_cue(args: argparse.Namespace) -> None:
    """``cue``, one path for every machine: the machine of ``--params`` says which classical washout
    cues it (:func:`motionbase.cueing.classical.washout_for`, by its pose coordinates) and what the
    report needs of it (its part ``cueing``); the motion by its DOF names with rates and accelerations,
    the cues at the head (``fx_sim .. r_sim``); ``--report DIR`` the same files, columns and keys on every
    machine (:func:`motionbase.cueing.report.write_report`)."""
    from ..cueing.classical import washout_for
    from ..cueing.compare import cue_with
    from ..cueing.report import platform_columns, write_report
    from ..cueing.washout import load_settings
    from ..machines import load_machine_params, machine_for, part
    from ..tables import write_table

    report = check_folder(args.report, "--report") if args.report else None
    if args.prediction is not None and args.algorithm != "mpc":
        raise UsageError("--prediction is for --algorithm mpc (the classical washout predicts nothing)")
    params = load_machine_params(args.params)
    settings = load_settings(args.cueing)
    part(params, "cueing").check_neutral(params)  # a neutral pose outside the workspace is refused first
    if args.compare is not None:
        return _compare(args, params, settings, report)
    output = _output_csv(args.output)
    machine = machine_for(params)
    algorithm = args.algorithm
    mpc = None
    if algorithm == "mpc":
        mpc = _mpc_settings(args)
        if args.prediction == "oracle":
            algorithm = "mpc-oracle"
    how = washout_for(machine).what if algorithm == "classical" else algorithm
    flight = _flight(args)
    what = "drive" if flight.vehicle == "car" else "flight"
    res, info = cue_with(algorithm, params, flight, settings, mpc, gains=_gains(args))
    write_table(output, platform_columns(params, res))
    print(f"wrote {output}: {len(res.t)} samples, {flight.duration:g} s of {what} + "
          f"{res.t[-1] - res.t[res.tail_from - 1]:.1f} s of wash-out to neutral, cued ({machine.name}, "
          f"{how}) in {info['seconds']:.2f} s; check it with motionbase check --trajectory")
    if "solve_ms" in info:
        from ..cueing.mpc import INPUT_FORCE_MAX, INPUT_RATE_MAX

        ms = info["solve_ms"]
        print(f"MPC: {info['solves']} solves, p50 {ms['p50']:.3f} ms, p99 {ms['p99']:.3f} ms, "
              f"max {ms['max']:.3f} ms; {info['failures']} failed (the shifted previous plan applied)"
              + (f"; {info['clipped']} samples beyond {INPUT_FORCE_MAX / 9.80665:g} g or "
                 f"{math.degrees(INPUT_RATE_MAX):.0f} deg/s clipped to them" if info.get("clipped") else ""))
    _print_guard(res)
    if report is not None:
        title = Path(flight.source).name if args.input else (flight.source or what)  # not the whole path
        metrics, files = write_report(params, res, report, settings, title=title, vehicle=flight.vehicle)
        ch = metrics["channels"]
        print("perceived error RMS: " + ", ".join(
            f"{k} {v['rms_perceived_error']:.3g} {v['unit']}" for k, v in ch.items()))
        print(f"perceived error (RMS over the threshold, summed over the six channels, over the {what}): "
              f"{algorithm} {metrics['total_error']:.3g}, the platform held still "
              f"{metrics['held_still_total_error']:.3g}")
        share = metrics["limit_share_used"]
        top = sorted(share.items(), key=lambda kv: -kv[1])[:3]
        act = part(params, "actuator")   # what the legs' force and speed are, in their units
        print("largest share of a limit used: " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in top)
              + f"; peak {act.FORCE} {metrics['peak_leg_force_N']:.0f} {act.FORCE_UNIT}, peak {act.RATE} "
              f"{metrics['peak_leg_speed_m_s']:.3f} {act.RATE_UNIT}, within limits: "
              f"{'yes' if metrics['within_limits'] else 'NO'}")
        _print_smoothness(metrics["smoothness"])
        print(f"wrote {len(files)} files to {report}")


def _print_guard(res) -> None:
    """What the guard did, the same line for every machine, and the warning when it did too much."""
    if res.guarded is None:
        return
    from ..guard import guard_line, guard_summary

    g = guard_summary(res.guarded, float(res.t[1] - res.t[0]) if len(res.t) > 1 else 0.0)
    print(guard_line(g))
    if g["warning"]:
        print(f"warning: {g['warning']}")


def _print_smoothness(sm: dict) -> None:
    """The smoothness line of a report (from the commanded poses), and a warning when rough."""
    head = next(v for k, v in sm.items() if k.startswith("head_"))
    print("smoothness from the poses: " + ", ".join(
        f"{name} jerk p99 {d['jerk_p99']:.3g} / max {d['jerk_max']:.3g} (jerk_max {d['limit_jerk']:g})"
        for name, d in sm["per_dof"].items())
          + "; head specific force above 5 Hz RMS " + "/".join(f"{v:.3g}" for v in head.values()) + " m/s^2")
    for why in sm["rough"]:
        print(f"warning: the commands are rough: {why}")


def _source_args(p: argparse.ArgumentParser, with_input: bool) -> None:
    rate_help = ("the output's fixed rate in Hz (default 100): a --jsbsim run is sampled at it, an --input "
                 "flight resampled to it (linear interpolation), the wash-out and park after it too"
                 if with_input else "samples per second of a JSBSim run (default 100)")
    src = p.add_mutually_exclusive_group(required=with_input)
    if with_input:
        src.add_argument("--input", metavar="FLIGHT.csv", help="flight data: columns t,fx,fy,fz,p,q,r (SI)")
        p.add_argument("--no-sign-check", action="store_true",
                       help="no warning when --input's fz is positive in the median (inverted flight)")
    src.add_argument("--jsbsim", metavar="SCRIPT",
                     help="fly a JSBSim script: a path, a flight shipped with motionbase (flight --list) "
                          "or a script JSBSim ships (e.g. c1723)")
    p.add_argument("--rate", type=float, default=100.0, help=rate_help)
    p.add_argument("--end", type=float, help="stop a JSBSim run after this many seconds")


#: the flights ``tune`` uses by default: docs/mpc.md's six
TUNE_FLIGHTS = ("c172_takeoff_climb_turn", "c172_cruise_turbulence", "c172_elevator_doublet", "rudder_kick",
                "737_cruise_steady_turn", "T37")


def _flights_of(items: str, rate: float, option: str) -> dict:
    """Flights by name from a comma list: ``*.csv`` flight files (resampled to ``rate``) or JSBSim
    scripts (a path, a shipped flight, or one of JSBSim's own), each named by its file's stem."""
    from ..cueing.flight import load_flight_csv, run_jsbsim

    names = [i.strip() for i in items.split(",") if i.strip()]
    if not names:
        raise UsageError(f"{option}: no flight named")
    out = {}
    for item in names:
        key = Path(item).stem
        if key in out:
            raise UsageError(f"{option}: flight {key} named twice")
        if item.lower().endswith(".csv"):
            out[key] = load_flight_csv(item).resampled(rate)
        else:
            out[key] = run_jsbsim(item, rate=rate)
    return out


def cmd_tune(args: argparse.Namespace) -> None:
    """Tune the washout or the MPC for one machine on a set of flights: a cueing TOML and a report."""
    from ..cueing.tune import TuneError, tune, tuned_toml, write_tune_report
    from ..cueing.washout import load_settings
    from ..machines import load_machine_params
    from ..tables import write_text_atomic

    output = output_file(args.output, (".toml",), "the tuned cueing settings (TOML)")
    if not output:
        raise UsageError("--output FILE.toml is required")
    folder = check_folder(args.report, "--report") if args.report else None
    study = output_file(args.study, (".journal", ".log"), "an Optuna study journal", "--study")
    if args.resume and not study:
        raise UsageError("--resume needs --study FILE.journal (the journal to continue)")
    if args.trials < 1:
        raise UsageError(f"--trials must be >= 1, got {args.trials}")
    if args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    positive(args, rate=args.rate)
    params = load_machine_params(args.params)
    settings = load_settings(args.cueing)
    mpc = _mpc_settings(args)
    flights = _flights_of(args.flights, args.rate, "--flights")
    held = _flights_of(args.hold_out, args.rate, "--hold-out") if args.hold_out else {}
    import sys
    import time

    t0 = time.perf_counter()

    def progress(k, n, value, best):
        if k % 10 == 0 or k == n:
            print(f"motionbase: trial {k}/{n}: {value:.4f}, best {best:.4f} "
                  f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)

    try:
        res = tune(params, flights, args.algorithm, args.trials, held, settings, mpc, seed=args.seed,
                   study=study, resume=args.resume, progress=progress, jobs=args.jobs)
    except TuneError as exc:
        raise UsageError(str(exc)) from None
    machine = args.params or "the spec parameters"
    header = (f"cueing tuned by motionbase tune: {args.algorithm} for {machine}, "
              f"{res.trials} trials on {', '.join(flights)}"
              + (f"; held out {', '.join(held)}" if held else "")
              + f"\nmean perceived error / default washout's: {res.summary()}")
    write_text_atomic(output, tuned_toml(res, header))
    if folder is not None:
        write_tune_report(res, folder)
    summ = res.summary()
    print(f"wrote {output}" + (f" and tune.json, tune.csv, tune.png to {folder}" if folder else "")
          + f": {res.trials} trials ({res.trials_run} this run) in {res.seconds / 60:.1f} min")
    print("summed perceived error / the default washout's, per flight (before tuning -> tuned):")
    for name in res.scores:
        tag = " (held out)" if name in res.held_out else ""
        print(f"  {name}{tag}: {res.ratio(name, 'start'):.3f} -> {res.ratio(name, 'tuned'):.3f}")
    for part, v in summ.items():
        print(f"mean over the {part.replace('_', '-')} flights: {v['start']:.3f} -> {v['tuned']:.3f}")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("flight",
                       help="fly a JSBSim script and write the pilot's specific force and rates (CSV)")
    _source_args(p, with_input=False)
    p.add_argument("--list", action="store_true", help="list the flights shipped with motionbase")
    p.add_argument("--output", metavar="FLIGHT.csv",
                   help="the flight: columns t, fx, fy, fz (m/s^2), p, q, r (rad/s) at the pilot's head")
    p.set_defaults(func=cmd_flight)

    p = sub.add_parser("drive", help="a car through a standard manoeuvre (a maintained vehicle model): "
                                     "the driver's specific force and rates (CSV) or a game's packets")
    p.add_argument("manoeuvre", choices=("braking", "circle", "lane-change"),
                   help="braking: straight-line braking from 100 km/h; circle: steady-state 40 m circle at "
                        "12 m/s; lane-change: ISO 3888-2 double lane change at 60 km/h")
    p.add_argument("--vehicle", type=int, choices=(1, 2, 3), default=2,
                   help="CommonRoad parameter set: 1 Ford Escort, 2 BMW 320i (default), 3 VW Vanagon")
    p.add_argument("--direction", choices=("left", "right"),
                   help="the turn of circle (default right) and lane-change (default left)")
    p.add_argument("--rate", type=float, default=100.0, help="samples per second of the CSV (default 100)")
    p.add_argument("--output", metavar="DRIVE.csv",
                   help="the flight-format CSV (t, fx, fy, fz, p, q, r) with the attitude (phi, theta, psi) "
                        "and speed beside it: cue --input and live --source replay: take it")
    p.add_argument("--send", metavar="PROTOCOL:[HOST:]PORT",
                   help="send the drive live as a driving game's packets (forza, f1, pcars2, beamng, outsim) "
                        "at 60 Hz in real time, e.g. to motionbase live --source forza:5300")
    p.add_argument("--speed", type=float, default=1.0,
                   help="--send at this multiple of real time (default 1)")
    p.add_argument("--pause", metavar="T0,T1",
                   help="--send a game pause from T0 to T1 s, as the game shows it")
    p.set_defaults(func=cmd_drive)

    p = sub.add_parser("omct", help="the cueing chain's frequency response at the pilot's head, in the "
                                    "spirit of the Objective Motion Cueing Test (table, JSON, Bode plots)")
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (default: the spec's)")
    p.add_argument("--cueing", metavar="FILE.toml", help="cueing settings (as cue)")
    p.add_argument("--algorithm", choices=("classical", "mpc"), default="classical",
                   help="the cueing measured: classical washout (default) or optimal (constant prediction)")
    p.add_argument("--tests", metavar="T,...",
                   help="p, q, r, fx, fy, fz (direct), fx-theta, fy-phi, q-fx, p-fy (cross-coupling); "
                        "default all")
    p.add_argument("--amplitude", metavar="CH=V,...",
                   help="input amplitudes, e.g. q=0.02,fx=0.05 (rad/s, m/s^2; defaults: docs/cueing.md)")
    p.add_argument("--output", metavar="DIR", required=True, help="folder for omct.csv, omct.json, bode.png")
    p.set_defaults(func=cmd_omct)

    p = sub.add_parser("tune", help="tune the washout or the optimal cueing for one machine on a set of "
                                    "flights (Optuna), every motion inside every limit: a cueing TOML")
    p.add_argument("--params", metavar="FILE.toml",
                   help="parameter file of the machine (default: the spec's)")
    p.add_argument("--cueing", metavar="FILE.toml", help="the settings to start from (default: the defaults)")
    p.add_argument("--algorithm", choices=("classical", "mpc"), default="classical",
                   help="what is tuned: the classical washout (default) or the optimal cueing's weights")
    p.add_argument("--flights", default=",".join(TUNE_FLIGHTS), metavar="F,...",
                   help="flights to tune on: JSBSim scripts or flight CSVs (default: the six of docs/mpc.md)")
    p.add_argument("--hold-out", metavar="F,...",
                   help="flights scored before and after but never tuned on (is the tuning general?)")
    p.add_argument("--trials", type=int, default=100, help="trials in all, a resumed study's count in "
                                                           "(default 100)")
    p.add_argument("--seed", type=int, default=0, help="the sampler's seed (default 0)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="trials scored at once, each in a process of its own (default 1); the same --seed "
                        "and --jobs give the same trials")
    p.add_argument("--rate", type=float, default=100.0, help="the flights' sample rate in Hz (default 100)")
    p.add_argument("--study", metavar="FILE.journal",
                   help="keep every trial in this Optuna journal as it finishes (resumable)")
    p.add_argument("--resume", action="store_true", help="continue the tuning --study holds")
    p.add_argument("--output", metavar="TUNED.toml", help="the tuned cueing settings: cue and live --cueing "
                                                          "take them (required)")
    p.add_argument("--report", metavar="DIR", help="write tune.json, tune.csv and tune.png into DIR")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("cue", help="motion cueing: a flight's specific force and rates to platform motion")
    _source_args(p, with_input=True)
    p.add_argument("--params", metavar="FILE.toml", help="parameter file (default: the spec's)")
    p.add_argument("--cueing", metavar="FILE.toml",
                   help="cueing settings: the washout's sections and the optimal cueing's [mpc] table "
                        "(default: the literature's and docs/mpc.md's)")
    p.add_argument("--algorithm", choices=("classical", "mpc"), default="classical",
                   help="classical washout (default) or optimal model-predictive cueing")
    p.add_argument("--prediction", choices=("constant", "decay", "adaptive", "oracle"),
                   help="for --algorithm mpc: the inputs held over the horizon (constant, the default: what "
                        "a live simulator gives), relaxing to level flight's (decay, mpc.prediction_tau), "
                        "each channel as persistent as it has been (adaptive, mpc.prediction_lag) or "
                        "the whole flight known (oracle)")
    p.add_argument("--compare", metavar="ALGS",
                   help="compare algorithms on the flight, e.g. classical,mpc,mpc-oracle (needs --report)")
    p.add_argument("--output", metavar="PLATFORM.csv",
                   help="the platform motion (the --trajectory format) and the cues at the head "
                        "(required unless --compare)")
    p.add_argument("--report", metavar="DIR", help="write metrics.json and figures into DIR")
    p.set_defaults(func=cmd_cue)
