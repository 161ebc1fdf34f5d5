"""``motionbase telemetry decode|check``: a capture's decoded cues, and their signs checked before
anyone rides (:mod:`motionbase.live.check`)."""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time

from ._common import UsageError, output_file

#: the phases of the live check, each with what the driver is asked to do
PHASES = (("still", "stand still (parked, engine on, no input)"),
          ("brake", "drive straight at speed, then brake hard to a stop"),
          ("right", "drive at 60 km/h or more and steer right through a long corner"),
          ("left", "drive at 60 km/h or more and steer left through a long corner"))


def _kinds():
    from ..live.sources import UDP_KINDS

    return UDP_KINDS


def _correction(args, kind):
    from ..live.corrections import CorrectionError, load_corrections

    try:
        return load_corrections(args.cueing, _kinds()).get(kind)
    except (CorrectionError, ValueError) as exc:
        raise UsageError(str(exc)) from None


def _read(path: str, kind: str | None):
    from ..live.pcap import PcapError, read_datagrams
    from ..live.sources import guess_protocol

    try:
        datagrams = read_datagrams(path)
    except PcapError as exc:
        raise UsageError(str(exc)) from None
    if not datagrams:
        raise UsageError(f"{path}: the capture holds no UDP datagram")
    if kind is None:
        kind, share = guess_protocol(d.payload for d in datagrams)
        print(f"motionbase: {path}: decoded as {kind} ({100 * share:.0f} % of its datagrams are {kind}'s); "
              "give --source to choose", file=sys.stderr)
    return datagrams, kind


def _protocol(text: str | None) -> str | None:
    if text is None:
        return None
    if text not in _kinds():
        import difflib

        close = difflib.get_close_matches(text.lower(), _kinds(), n=1)
        raise UsageError(f"--source {text}: not a protocol ({', '.join(_kinds())})"
                         + (f" (did you mean {close[0]}?)" if close else ""))
    return text


def cmd_decode(args: argparse.Namespace) -> None:
    from ..live.check import decode_capture
    from ..tables import write_text_atomic

    kind = _protocol(args.source)
    output_file(args.output, (".csv",), "a flight CSV")
    datagrams, kind = _read(args.input, kind)
    cap = decode_capture(datagrams, kind, _correction(args, kind))
    if not len(cap.f):
        raise UsageError(f"{args.input}: no datagram decoded as {kind} ("
                         + ", ".join(f"{k} {v}" for k, v in cap.drops.most_common(3)) + ")")
    extra = [k for k in ("speed", "steer") if any(k in fl for fl in cap.fields)]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["t", "fx", "fy", "fz", "p", "q", "r", "game_t", *extra, "dropped"])
    t = cap.t
    for i in range(len(cap.f)):
        why = " ".join(f"{k.replace(' ', '_')}:{v}" for k, v in sorted(cap.dropped[i].items()))
        cues = [repr(float(v)) for v in (*cap.f[i], *cap.omega[i], cap.game_t[i])]
        game = [repr(float(cap.fields[i].get(k, float("nan")))) for k in extra]
        w.writerow([f"{t[i]:.9f}", *cues, *game, why])
    write_text_atomic(args.output, buf.getvalue())
    print(f"wrote {args.output}: {len(cap.f)} samples of {kind} over {t[-1]:.1f} s from {len(datagrams)} "
          "datagrams" + (", dropped " + ", ".join(f"{k} {v}" for k, v in cap.drops.most_common())
                         if cap.drops else ""))


def _listen(spec: str, seconds: float, record: str | None):
    """The live check: the driver is asked through each phase; the datagrams with their phase."""
    from ..live.pcap import Datagram, PcapRecorder
    from ..live.sources import SourceError, bind_udp, parse_endpoint

    kind, sep, rest = spec.partition(":")
    _protocol(kind)
    try:
        host, port = parse_endpoint(rest, f"--source {kind}")
        sock = bind_udp(host, port, f"--source {kind}")
    except SourceError as exc:
        raise UsageError(str(exc)) from None
    rec = PcapRecorder(record) if record else None
    datagrams, phases = [], []
    try:
        for name, ask in PHASES:
            print(f"telemetry check: {ask}. Press Enter when ready ({seconds:g} s are recorded).", flush=True)
            sys.stdin.readline()
            sock.setblocking(True)
            sock.settimeout(0.2)
            end = time.monotonic() + seconds
            n = 0
            while time.monotonic() < end:
                try:
                    data, addr = sock.recvfrom(65536)
                except TimeoutError:
                    continue
                ns = time.time_ns()
                datagrams.append(Datagram(ns, addr, sock.getsockname(), data))
                phases.append(name)
                n += 1
                if rec is not None:
                    rec.write(data, ns, addr, sock.getsockname())
            print(f"telemetry check: {n} datagrams", flush=True)
    finally:
        sock.close()
        if rec is not None:
            rec.close()
    if not datagrams:
        raise UsageError(f"--source {spec}: no datagram arrived (is the game sending to this port?)")
    return kind, datagrams, phases


def cmd_check(args: argparse.Namespace) -> int | None:
    from ..live.check import check_signs, correction_for, decode_capture

    phases = None
    if args.input:
        kind = _protocol(args.source)
        datagrams, kind = _read(args.input, kind)
    else:
        if not args.source or ":" not in args.source:
            raise UsageError("telemetry check needs --input FILE.pcap, or --source PROTOCOL:[HOST:]PORT to "
                             "listen to a running game")
        if args.record:
            output_file(args.record, (".pcap",), "a pcap capture", "--record")
        kind, datagrams, phases = _listen(args.source, args.seconds, args.record)
    correction = _correction(args, kind)
    cap = decode_capture(datagrams, kind, correction)
    if not len(cap.f):
        raise UsageError(f"no datagram decoded as {kind} ("
                         + ", ".join(f"{k} {v}" for k, v in cap.drops.most_common(3)) + ")")
    labels = None if phases is None else _sample_phases(datagrams, phases, cap)
    verdicts = check_signs(cap, labels)
    print(f"telemetry check of {kind}: {len(cap.f)} samples over {cap.t[-1]:.1f} s"
          + (f", correction applied: {correction.describe()}" if correction is not None else ""))
    for v in verdicts:
        print(v.line(kind))
    fix = correction_for(verdicts)
    failed = [v.channel for v in verdicts if v.passed is False]
    if failed:
        print(f"FAILED: {', '.join(failed)}"
              + (f". Write in the --cueing file:\n{fix.to_toml(kind)}" if fix else ""))
        return 1
    judged = sum(v.passed is True for v in verdicts)
    print(f"passed {judged} of {len(verdicts)} checks ({len(verdicts) - judged} not judged: the capture "
          "has no such phase)")
    return None


def _sample_phases(datagrams, phases, cap):
    """The phase of each decoded sample (the phase its datagram arrived in)."""
    by_time = {d.t_ns: p for d, p in zip(datagrams, phases, strict=True)}
    return [by_time.get(int(t), "") for t in cap.t_ns]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("telemetry",
                       help="a game's telemetry: decode a capture, check its signs before a ride")
    s = p.add_subparsers(dest="telemetry_command", required=True, metavar="decode|check",
                         help="decode: a capture as a flight CSV; check: the signs of every channel")
    d = s.add_parser("decode", help="a capture's decoded cues as a flight CSV (cue --input, live "
                                    "--source replay:)")
    d.add_argument("--source", metavar="PROTOCOL",
                   help="the capture's protocol (default: the one that decodes most of its datagrams)")
    d.add_argument("--input", required=True, metavar="FILE.pcap", help="a pcap or pcapng capture (live "
                                                                       "--record, Wireshark, tcpdump)")
    d.add_argument("--output", required=True, metavar="FLIGHT.csv",
                   help="t (arrival, s from the first datagram), fx, fy, fz, p, q, r, game_t, the game's "
                        "speed and steer where it sends them, and the datagrams dropped before each sample")
    d.add_argument("--cueing", metavar="FILE.toml",
                   help="a cueing file whose [source.PROTOCOL] table corrects the decoded cues")
    d.set_defaults(func=cmd_decode)
    c = s.add_parser("check", help="the signs of every channel against the game's own fields (exit 1: a "
                                   "channel failed, with its correction)")
    c.add_argument("--source", metavar="PROTOCOL[:[HOST:]PORT]",
                   help="with --input, the capture's protocol; without, listen on this port and ask the "
                        "driver through stand still, brake, steer right, steer left")
    c.add_argument("--input", metavar="FILE.pcap", help="a capture to check (the phases found from the "
                                                       "game's own speed and steering)")
    c.add_argument("--cueing", metavar="FILE.toml",
                   help="check with this file's [source.PROTOCOL] correction")
    c.add_argument("--seconds", type=float, default=10.0,
                   help="s recorded per phase when listening (default 10)")
    c.add_argument("--record", metavar="FILE.pcap", help="when listening, keep the datagrams in a capture")
    c.set_defaults(func=cmd_check)
