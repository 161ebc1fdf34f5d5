"""Commands that drive a machine: ``live`` (telemetry in, commands out) and ``live-control``."""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys

from ._common import MIN_MOTION_RATE_HZ, UsageError, output_file, positive


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "live",
        help="drive a machine from a running flight or driving simulator (fixed-rate commands, "
             "safety supervisor)",
        description="Telemetry from a flight or driving simulator in, one command per tick out, every "
                    "command inside every pose, leg-speed and leg-force limit. Ports bind to 127.0.0.1 "
                    "unless you name another address.")
    p.add_argument("--test", metavar="AXIS[:AMPLITUDE[:FREQUENCY]]",
                   help="instead of --source: move one degree of freedom (by its name: roll, heave, ...) or "
                        "one leg (leg3) by a sine about neutral through the guard to the outputs, to check "
                        "the motors' mapping, directions and end stops before anyone rides (amplitude in m "
                        "or rad, default 0.02 m / 0.03 rad; frequency default 0.5 Hz)")
    p.add_argument("--quiet", action="store_true",
                   help="no status line each second while running (warnings and the summary stay)")
    p.add_argument("--source", metavar="SRC",
                   help="fgnetfdm:[HOST:]PORT (FlightGear/JSBSim native FDM), xplane:[HOST:]PORT, "
                        "udp-json:[HOST:]PORT; driving games: forza:, f1:, pcars2: (also Automobilista 2), "
                        "beamng:, outsim:[HOST:]PORT (Live for Speed); replay:FLIGHT.csv or jsbsim:SCRIPT "
                        "(HOST defaults to 127.0.0.1)")
    p.add_argument("--output", action=_OutputAction, default=[], metavar="SINK",
                   help="udp:HOST:PORT, serial:DEVICE[:BAUD], "
                        "odrive:DEVICE[:BAUD]?turns_per_unit=K[&legs=I,J] (an ODrive board's ASCII p "
                        "commands, K motor turns per unit of the actuator coordinate: per m of a leg, per "
                        "rad of a crank; turns_per_m still taken), moog:HOST:PORT (a Moog 6DOF2000E: its "
                        "own Ethernet protocol, 60 Hz, engage/park handshake, faults), or sim (a virtual "
                        "machine: the closed-loop plant with hydraulic legs in a process of its own) "
                        "(repeatable; udp: and serial: take a format: SINK,format=FMT or a --format "
                        "after it; every output but moog: and sim takes the legs' wiring, applied after "
                        "the guard: SINK,invert=I[,J...] legs whose motor turns the other way, "
                        "SINK,offset=I:V[,J:W...] leg I's zero V off the model's, in m or rad)")
    p.add_argument("--sim-actuator", choices=("hydraulic", "electric", "ideal"), default="hydraulic",
                   help="the legs of --output sim (default hydraulic)")
    p.add_argument("--sim-log", metavar="FILE.csv",
                   help="what --output sim did per command: reference, pose, applied forces, pressures")
    p.add_argument("--view", action="store_true",
                   help="follow the machine in the browser (meshcat, about 30 frames/s, in a process of "
                        "its own)")
    p.add_argument("--view-host", metavar="HOST", default="127.0.0.1",
                   help="the address --view's server listens on (default 127.0.0.1: this computer only; "
                        "0.0.0.0 for every network, as `view --view-host`)")
    p.add_argument("--format", action=_FormatAction, metavar="json|binary|smc3|TEMPLATE",
                   help="the format of the --output before it: json, binary (little-endian struct), smc3 "
                        "(the SMC3 controller's [A..][B..][C..] 10-bit frames) or a byte template such as "
                        "'<255><255><L1:u16><L2:u16><L3:u16>' (default json); before every --output "
                        "only when there is one output to take it")
    p.add_argument("--params", metavar="FILE.toml",
                   help="parameter file of the machine (default: the spec's)")
    p.add_argument("--cueing", metavar="FILE.toml",
                   help="cueing settings, the [mpc] table too (default: the classical washout's)")
    p.add_argument("--algorithm", choices=("classical", "mpc"), default="classical",
                   help="classical washout (default) or optimal model-predictive cueing (the --cueing "
                        "file's mpc.prediction: constant by default, decay or adaptive; about 0.3 ms per "
                        "tick, so --rate up to ~500)")
    p.add_argument("--rate", type=float, default=None,
                   help="command rate in Hz (default 500; 100 for a stewart6 machine under --algorithm mpc, "
                        "whose MPC step takes 3-4 ms)")
    p.add_argument("--timeout", type=float, default=0.5,
                   help="s without a valid packet before fading to level flight (default 0.5)")
    p.add_argument("--park-after", type=float, default=5.0,
                   help="s without a valid packet before parking (default 5)")
    p.add_argument("--engage", type=float, default=3.0,
                   help="s of the ramp from the park pose to neutral, and back (default 3)")
    p.add_argument("--margin", type=float, default=0.02,
                   help="share of each limit kept free by the guard (default 0.02 = 2 %%)")
    p.add_argument("--allow", metavar="HOST[,HOST...]",
                   help="take telemetry only from these senders, the simulator's address (default: any "
                        "sender that can reach the bound address); the control port has --control-allow")
    p.add_argument("--control-allow", metavar="HOST[,HOST...]",
                   help="take operator commands only from these senders (default: any sender that can reach "
                        "the control port: the key is what authorises a command)")
    p.add_argument("--control", metavar="[HOST:]PORT",
                   help="operator's control port for engage, park and stop (HOST defaults to 127.0.0.1; "
                        "another address needs --control-key)")
    p.add_argument("--control-key", metavar="FILE",
                   help="key file for HMAC-signed control datagrams (readable by its owner only)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="playback speed of replay: and jsbsim: sources (default 1 = real time)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="park and stop after S s (default: run until SIGINT/SIGTERM or a stop command)")
    p.add_argument("--spin", type=float, metavar="MS",
                   help="busy-wait the last MS ms before each tick and sleep before that (default: busy-wait "
                        "the whole period, one core at 100 %%, the steadiest timing; 0.3 ms under a "
                        "real-time priority, see --realtime)")
    p.add_argument("--realtime", choices=("auto", "on", "off"), default="auto",
                   help="run the loop at a real-time priority (SCHED_FIFO) so that a busy computer cannot "
                        "delay its commands: auto takes it when permitted (root, CAP_SYS_NICE or an rtprio "
                        "limit) and says so, on refuses to run without it, off (default auto)")
    p.add_argument("--record", metavar="FILE.pcap",
                   help="keep every datagram the source receives, taken or dropped, with its arrival time, "
                        "in a pcap capture (Wireshark reads it; --source pcap:FILE replays it; motionbase "
                        "telemetry decode|check reads it)")
    p.add_argument("--log", metavar="FILE.csv|FILE.parquet",
                   help="per-tick log: t, state, the inputs the cueing used, pose, rates, accelerations, "
                        "legs, leg rates, forces, packet age, what the guard did")
    p.set_defaults(func=run_live)

    c = sub.add_parser("live-control", help="send engage, park or stop to a running 'motionbase live'",
                       description="Send one control datagram to 'motionbase live --control'.")
    c.add_argument("cmd", choices=("engage", "park", "stop"), help="what the machine should do")
    c.add_argument("--to", required=True, metavar="HOST:PORT", help="the control port of motionbase live")
    c.add_argument("--control-key", metavar="FILE", help="key file (the same as the live driver's)")
    c.set_defaults(func=run_control)


class _OutputAction(argparse.Action):
    """``--output SINK``: one ``[sink, format]`` entry each; ``SINK,format=FMT`` gives its format, and
    ``,invert=`` and ``,offset=`` (the legs' wiring, :func:`motionbase.live.sinks.split_output`) stay
    with the sink, for :func:`motionbase.live.sinks.open_sink`."""

    def __call__(self, parser, namespace, value, option_string=None):  # noqa: ARG002
        from ..live.sinks import SinkError, join_output, split_output

        outputs = list(getattr(namespace, self.dest) or [])
        try:
            sink, opts = split_output(value)
        except SinkError as exc:
            raise UsageError(str(exc)) from None
        outputs.append([join_output(sink, opts), opts.get("format")])
        setattr(namespace, self.dest, outputs)


class _FormatAction(argparse.Action):
    """``--format FMT`` binds to the ``--output`` before it; one given before every ``--output`` is kept
    aside (``format_before``) for :func:`bind_formats` to bind or refuse."""

    def __call__(self, parser, namespace, value, option_string=None):  # noqa: ARG002
        outputs = getattr(namespace, "output", None) or []
        if not outputs:
            if getattr(namespace, "format_before", None) is not None:
                raise UsageError(f"--format {value}: a second --format before any --output; give each "
                                 "--output its own --format after it")
            namespace.format_before = value
            return
        if outputs[-1][1] is not None:
            raise UsageError(f"--format {value}: --output {outputs[-1][0]} has a format already "
                             f"({outputs[-1][1]}); each --format follows the --output it is for")
        outputs[-1][1] = value


#: the sinks that take a ``--format`` (the others speak a protocol of their own)
_FORMATTED = ("udp:", "serial:")


def bind_formats(outputs: list, before: str | None) -> list[tuple[str, str | None]]:
    """``(sink, format)`` for every ``--output``: the format given after it (or ``SINK,format=``), a
    ``--format`` before every ``--output`` only when exactly one output takes a format, else ``json``;
    ``None`` for the sinks that speak their own protocol. Ambiguity is refused (:class:`UsageError`):
    a format two outputs could take, or a format given to a sink that takes none. Two boards that
    drive different legs must never receive one board's frames."""
    outputs = [(spec, fmt) for spec, fmt in outputs]
    takes = [i for i, (spec, _) in enumerate(outputs) if spec.startswith(_FORMATTED)]
    for spec, fmt in outputs:
        if fmt is not None and not spec.startswith(_FORMATTED):
            raise UsageError(f"--output {spec}: takes no --format ({fmt}); only udp: and serial: outputs do")
    if before is not None:
        if not outputs:
            raise UsageError(f"--format {before}: there is no --output to send it to")
        free = [i for i in takes if outputs[i][1] is None]
        if len(takes) != 1 or not free:
            raise UsageError(f"--format {before}: given before the outputs, it could be the format of "
                             f"{' or '.join(outputs[i][0] for i in takes) or 'none of them'}; put each "
                             "--format after the --output it is for (or write --output SINK,format=FMT)")
        outputs[free[0]] = (outputs[free[0]][0], before)
    return [(spec, (fmt or "json") if spec.startswith(_FORMATTED) else None) for spec, fmt in outputs]


def _log_path(path: str | None) -> str | None:
    return output_file(path, (".csv", ".parquet"), "CSV or Parquet", "--log")


def _say(message: str) -> None:
    """A line on stderr that cannot raise: a dead terminal (an ssh session gone, a closed pipe) must not
    stop the loop that drives a machine. Outside the loop only: in it, :class:`live.messages.Messages`
    (which never blocks either)."""
    try:
        print(f"motionbase: {message}", file=sys.stderr, flush=True)
    except Exception:  # noqa: BLE001
        pass


def _say_source(kind: str, corrections: dict) -> None:
    """What a rider must know about the protocol before the run: its corrections, whether its decoder
    was ever checked against bytes the game sent, F1's changed senses."""
    from ..live.sources import CHECKED, UDP_KINDS

    if kind not in UDP_KINDS:
        return
    if kind in corrections:
        _say(f"{kind}: the cueing file's [source.{kind}] corrects the decoded cues: "
             f"{corrections[kind].describe()}")
    if CHECKED.get(kind) is None:
        _say(f"warning: the {kind} decoder has never been checked against a recording of the game; run "
             f"'motionbase telemetry check --source {kind}:PORT' before anyone rides")
    if kind == "f1":
        _say("f1: since this version the F1 decoder adds gravity and has the lateral force and yaw rate the "
             "games send (CHANGELOG.md): undo any sway, roll or yaw you inverted on your rig for it")


def _rehearse(machine, args, settings, mpc) -> None:
    """A throwaway driver through every state (engage, run, fade, park) on made-up telemetry, before
    the telemetry port opens: numba compiles (or loads from its cache) every kernel the loop will call,
    so nothing stalls at the first packet and no packet is lost meanwhile."""
    import threading
    import time

    from ..live.driver import Driver

    t0 = time.perf_counter()
    said = threading.Event()

    def slow():   # said only when it takes long (a cold compile cache): a warm start stays quiet
        said.set()
        _say("preparing the live path: compiling its kernels before the telemetry port opens (on the "
             "first run after an install up to a minute, once)")

    timer = threading.Timer(2.0, slow)
    timer.daemon = True
    timer.start()
    d = Driver(machine, args.rate, settings, 0.05, 0.1, 0.1, args.margin, mpc=mpc)
    dt = 1.0 / args.rate
    k = 0
    g = machine.params.gravity
    while k < 4 * args.rate and not (k > args.rate and d.state == 0):
        now = k * dt
        if k < 0.6 * args.rate:
            s = math.sin(6.0 * now)
            d.feed(now, (0.5 * s, 0.3 * s, -g + 0.2 * s), (0.05 * s, 0.05 * s, 0.05 * s), now)
        d.tick(now)
        k += 1
    from ..live.sinks import Formatter

    Formatter(machine, "binary").format(0, 0.0, 0, d.command)
    timer.cancel()
    if said.is_set():
        _say(f"prepared in {time.perf_counter() - t0:.1f} s")


def _heave_text(machine) -> str:
    names = machine.dof_names
    j = names.index("heave") if "heave" in names else 0
    return f"{names[j]} = {machine.park[j]:.3f} m"


def _plan(of):
    """The part ``plan`` of the machine of ``of`` (parameters, or the arguments naming ``--params``): the
    optimal cueing's, which says the rates its step holds live."""
    from ..machines import load_machine_params, part

    params = load_machine_params(of.params) if isinstance(of, argparse.Namespace) else of
    return part(params, "plan")


def _early_stop(signum, frame):  # noqa: ARG001
    raise KeyboardInterrupt   # before the loop: what is open is closed (children told to end), exit 130


def run_live(args: argparse.Namespace) -> int | None:
    # SIGTERM before the loop's own handlers: unwind as Ctrl-C does, so no child is left behind
    signal.signal(signal.SIGTERM, _early_stop)
    from ..cueing import load_settings
    from ..live.control import ControlPort, read_key
    from ..live.driver import Driver
    from ..live.loop import LiveLoop
    from ..live.schedule import REALTIME_SPIN, SchedulingError, realtime
    from ..live.sinks import check_output, open_sink
    from ..live.sources import open_source, parse_endpoint, resolve_hosts
    from ..machines import load_machine_params, machine_for

    if args.rate is None:
        # the optimal cueing's step sets the rate a machine's loop holds: its part plan says
        args.rate = _plan(args).LIVE_RATE_HZ if args.algorithm == "mpc" else 500.0
    positive(args, rate=args.rate, timeout=args.timeout, park_after=args.park_after, engage=args.engage,
             speed=args.speed)
    if args.duration is not None:
        positive(args, duration=args.duration)
    if args.spin is not None and not (args.spin >= 0):
        raise UsageError(f"--spin must be >= 0 ms, got {args.spin:g}")
    if args.rate > 5000:
        raise UsageError(f"--rate {args.rate:g} Hz is above what a Python loop can hold (5000 Hz at most)")
    if args.rate < MIN_MOTION_RATE_HZ:
        raise UsageError(f"--rate {args.rate:g} Hz: a machine's commands need at least "
                         f"{MIN_MOTION_RATE_HZ:g} Hz (the cueing's shaper and the guard take one "
                         "jerk-limited step a tick)")
    log = _log_path(args.log)
    if (args.source is None) == (args.test is None):
        raise UsageError("give --source (a simulator's telemetry) or --test AXIS (an axis test), not both"
                         if args.source else "give --source SRC (a simulator's telemetry) or --test AXIS "
                         "(an axis test of the rig)")
    if args.test and args.record:
        raise UsageError("--record: an axis test receives no telemetry to record")
    if args.record:
        output_file(args.record, (".pcap",), "a pcap capture", "--record")
    outputs = bind_formats(args.output, getattr(args, "format_before", None))   # before anything opens
    if args.sim_log:
        if "sim" not in [spec for spec, _ in args.output]:
            raise UsageError("--sim-log needs --output sim")
        output_file(args.sim_log, (".csv",), "a CSV table", "--sim-log")
    if args.view_host != "127.0.0.1":
        if not args.view:
            raise UsageError("--view-host needs --view")
        from ..viz import check_host

        try:
            check_host(args.view_host)
        except ValueError as exc:
            reason = str(exc).split(": ", 1)[-1]
            raise UsageError(f"--view-host {args.view_host or repr('')}: {reason}") from None
    if args.control_key and not args.control:
        raise UsageError("--control-key needs --control [HOST:]PORT")
    if args.control_allow and not args.control:
        raise UsageError("--control-allow needs --control [HOST:]PORT")
    params = load_machine_params(args.params)
    if args.algorithm == "mpc":
        plan = _plan(params)
        if args.rate > plan.LIVE_RATE_MAX_HZ:
            raise UsageError(f"--rate {args.rate:g} Hz: {plan.LIVE_RATE_WHY}, so "
                             f"{plan.LIVE_RATE_MAX_HZ:g} Hz at most")
    settings = load_settings(args.cueing)
    mpc = None
    if args.algorithm == "mpc":
        from ..cueing.mpc import MPCError, load_mpc_settings

        try:
            mpc = load_mpc_settings(args.cueing)
            if mpc.prediction == "oracle":   # nobody knows the flight ahead live
                from dataclasses import replace

                mpc = replace(mpc, prediction="constant")
        except MPCError as exc:
            raise UsageError(str(exc)) from None
    machine = machine_for(params, args.margin)
    if any(o.startswith("moog:") for o, _ in args.output):
        # a Moog engages and parks by itself between its settled pose and its neutral: the driver's park
        # pose is the neutral, and it holds there until the machine reports engaged
        import dataclasses

        from ..live.moog import check_machine

        try:
            check_machine(machine)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        machine = dataclasses.replace(machine, park=machine.neutral)
    for spec, fmt in outputs:   # a bad template, wiring or address, a stroke missing: before anything opens
        check_output(spec, machine, fmt)
    allow = resolve_hosts(args.allow)
    control_allow = resolve_hosts(args.control_allow, "--control-allow")
    key = read_key(args.control_key) if args.control_key else None
    from ..live.messages import Messages

    messages = Messages()   # what the loop says goes through it: never blocks the loop on stderr
    opened = []
    held = contextlib.ExitStack()
    try:
        from ..live.corrections import CorrectionError, load_corrections
        from ..live.pcap import PcapError, PcapRecorder
        from ..live.sources import UDP_KINDS

        try:
            corrections = load_corrections(args.cueing, UDP_KINDS)
        except CorrectionError as exc:
            raise UsageError(str(exc)) from None
        kind = (args.source or "test").partition(":")[0]
        if args.record and kind not in UDP_KINDS:
            raise UsageError(f"--record: only a UDP source can be recorded, not {kind}:")
        source = None
        if args.source is not None and kind in UDP_KINDS:   # a bad address or a busy port: said now
            from ..live.sources import SourceError, bind_udp

            host, port = parse_endpoint(args.source.partition(":")[2] or "?", f"--source {kind}")
            try:
                bind_udp(host, port, f"--source {kind}").close()
            except SourceError as exc:
                raise UsageError(str(exc)) from None
        elif args.source is not None:   # a file or a flight: read now (no port to open late)
            source = open_source(args.source, allow, args.speed, corrections=corrections)
            opened.append(source)
        test = None
        if args.test:
            from ..live.axis_test import AxisTest, TestError, TestSource

            try:
                test = AxisTest(machine, args.test)
            except TestError as exc:
                raise UsageError(str(exc)) from None
        control = None
        if args.control:
            host, port = parse_endpoint(args.control, "--control")
            control = ControlPort(host, port, key, control_allow, log=messages.say)
            opened.append(control)
            if key is None:
                print("motionbase: warning: the control port takes unkeyed commands from this machine; "
                      "give --control-key FILE to require signed ones", file=sys.stderr)
        from ..live.children import SimSink, ViewSink

        sinks = []
        for spec, fmt in outputs:
            if spec == "sim":
                sinks.append(SimSink(args.params, args.sim_actuator, args.sim_log, machine.n_dof))
            else:
                sinks.append(open_sink(spec, machine, fmt or "json"))
            opened.append(sinks[-1])
        if args.view:
            sinks.append(ViewSink(args.params, args.rate, machine.n_dof, args.view_host))
            opened.append(sinks[-1])
        from ..cueing.gains import GainError, load_gains

        try:
            gains = load_gains(args.cueing)
            if gains.platform:
                gains.platform_vector(machine.dof_names)
        except GainError as exc:
            raise UsageError(str(exc)) from None
        try:
            record = PcapRecorder(args.record) if args.record else None
        except PcapError as exc:
            raise UsageError(str(exc)) from None
        if args.realtime == "on":   # a priority that will be refused is refused before the rehearsal
            from ..live.schedule import SchedulingError, realtime

            try:
                with realtime("on"):
                    pass
            except SchedulingError as exc:
                raise UsageError(str(exc)) from None
        _rehearse(machine, args, settings, mpc)   # every kernel compiled before the port opens
        if source is None:
            try:
                source = (TestSource(test, machine.params.gravity) if test is not None else
                          open_source(args.source, allow, args.speed, record=record, corrections=corrections))
            except BaseException:
                if record is not None:   # nothing half-written: no capture of a run that never started
                    import os

                    record.close()
                    os.unlink(args.record)
                raise
            opened.append(source)
        _say_source(getattr(source, "kind", kind), corrections)
        driver = Driver(machine, args.rate, settings, args.timeout, args.park_after, args.engage,
                        args.margin, mpc=mpc, on_alarm=lambda m: messages.say(f"ALARM: {m}"), gains=gains)
        if not gains.identity:
            _say(f"axis gains from {args.cueing}: {gains.describe()}")
        if test is not None:
            driver.cueing = test   # the sine takes the cueing's place; the guard and the states stay
        try:   # the thread's own policy comes back when the run ends (the outer finally)
            granted, scheduling = held.enter_context(realtime(args.realtime))
        except SchedulingError as exc:
            raise UsageError(str(exc)) from None
        if args.spin is not None:
            spin = {"spin": args.spin / 1e3}
        else:   # the loop's own default (the whole period) when time-shared
            spin = {"spin": REALTIME_SPIN} if granted else {}
        if not args.output:
            _say("warning: no --output: nothing drives a machine (this run only shows what it would send)")
        from ..live.status import Status

        status = Status(messages.say, driver, [source], quiet=args.quiet)
        loop = LiveLoop(driver, [source], sinks, control, args.duration, log=log, status=status, **spin)
        print(f"motionbase: live at {args.rate:g} Hz: {source.describe()} -> "
              + (", ".join(s.describe() for s in sinks) or "no output")
              + (f"; {control.describe()}" if control else "")
              + f"; parked at {_heave_text(machine)}; Ctrl-C parks and stops",
              file=sys.stderr, flush=True)
        _say(scheduling)

        def on_signal(signum, frame):  # noqa: ARG001
            loop.interrupt()
            if loop.interrupts > 1:
                messages.say("second interrupt: stopping now")

        # SIGHUP (the terminal gone) and SIGTSTP (Ctrl-Z: a frozen loop would hold the machine wherever
        # it is) park and stop as SIGINT and SIGTERM do
        old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP,
                                                          signal.SIGTSTP)}
        try:
            loop.run()
        finally:
            for s, h in old.items():
                signal.signal(s, h)
    finally:
        held.close()
        messages.close()
        for o in opened:
            try:
                o.close()
            except Exception as exc:  # noqa: BLE001 - close the others all the same
                _say(f"closing {o.describe() if hasattr(o, 'describe') else o}: {exc}")
    for line in loop.summary():
        _say(line)
    if loop.faults or loop.stopped_sending:
        t, where, what = loop.faults[0]
        _say(f"ERROR: {where} failed ({what}); the machine was parked" if not loop.stopped_sending else
             f"ERROR: {where} failed ({what}); the loop stopped sending")
        return 1
    return 130 if loop.interrupts > 1 else None


def run_control(args: argparse.Namespace) -> None:
    from ..live.control import read_key, send_command
    from ..live.sources import parse_endpoint

    host, port = parse_endpoint(args.to, "--to")
    key = read_key(args.control_key) if args.control_key else None
    send_command(host, port, args.cmd, key)
