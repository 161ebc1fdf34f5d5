"""Where telemetry comes from: a UDP port speaking one protocol, or a flight played in real time.

A source has one job: each tick, :meth:`poll` hands the packets that arrived since the last
tick to the driver (:meth:`motionbase.live.driver.Driver.feed`), at most a budget of them a tick, or
counts why it dropped them. Sources never block. ``--source`` strings:

- ``fgnetfdm:[HOST:]PORT``, ``xplane:[HOST:]PORT``, ``udp-json:[HOST:]PORT``: a UDP port bound
  to ``HOST`` (default ``127.0.0.1``: only this machine can reach it; name an interface
  address or ``0.0.0.0`` to listen on the network) decoding the protocol of
  :mod:`motionbase.live.telemetry`. Packets from senders not in ``allow`` are dropped as
  "sender not allowed". The arrival time of each datagram is the kernel's receive stamp
  (``SO_TIMESTAMPNS``) where the system gives it, so the packet-to-command latency counts the
  time a packet waited in the socket.
- ``forza:``, ``f1:``, ``pcars2:`` (also Automobilista 2), ``beamng:``, ``outsim:[HOST:]PORT``: the
  driving games' telemetry, one module each (:mod:`.forza`, :mod:`.f1`, :mod:`.pcars2`,
  :mod:`.beamng`, :mod:`.outsim`: layout, axes, units, gravity and pause of each, with the document
  read), turned into the driver's specific force and body rates (:mod:`.frames`). A game's pause or
  menu drops its packets as "paused", so it fades and parks like lost telemetry.
- ``replay:FLIGHT.csv``: a flight CSV (``t, fx, fy, fz, p, q, r``) played at wall-clock speed
  times ``speed``; ``jsbsim:SCRIPT``: a JSBSim script flown first, then played the same way.
- ``pcap:FILE[:PROTOCOL]``: the UDP datagrams of a capture (pcap or pcapng: ``live --record``,
  Wireshark, tcpdump; :mod:`motionbase.live.pcap`) decoded as ``PROTOCOL`` (default: the protocol that
  decodes most of them) and fed at their own arrival times times ``speed``.

A UDP source may record every datagram it receives, taken or dropped, with its arrival time
(``record``: a :class:`~motionbase.live.pcap.PcapRecorder`), and corrects the decoded cues by the
cueing file's ``[source.PROTOCOL]`` table (:mod:`motionbase.live.corrections`).
"""

from __future__ import annotations

import math
import socket
import struct
import time
from collections import Counter, deque

import numpy as np

from ..telemetry import DECODERS, PacketError
from . import beamng, f1, forza, outsim, pcars2

__all__ = ["SourceError", "UdpSource", "FlightSource", "parse_endpoint", "open_source", "resolve_hosts",
           "SOURCE_KINDS", "UDP_KINDS", "DRIVING_KINDS", "new_decoder", "PcapSource", "guess_protocol",
           "CHECKED", "decoder_fields"]

#: the driving games' protocols, one module each; their decoders keep state (a game's pause, the
#: rates of a separate packet), so each source makes its own
_DRIVING = {m.KIND: m.Decoder for m in (forza, f1, pcars2, beamng, outsim)}
DRIVING_KINDS = tuple(_DRIVING)
UDP_KINDS = tuple(DECODERS) + DRIVING_KINDS
SOURCE_KINDS = UDP_KINDS + ("replay", "jsbsim", "pcap")
#: the protocols checked against bytes their producer sent: what checked them (docs/drive.md, docs/live.md)
CHECKED = {"fgnetfdm": "JSBSim's own FGNetFDM output (tests/test_live.py)",
           "udp-json": "the project's own format: the sender writes its axes (docs/live.md)",
           **{m.KIND: getattr(m, "CHECKED", None) for m in (forza, f1, pcars2, beamng, outsim)}}


def new_decoder(kind: str):
    """The decoder of a UDP protocol (``kind`` of :data:`UDP_KINDS`): ``decode(data) -> (t, f, omega)``
    raising :class:`~motionbase.live.telemetry.PacketError`; a fresh one for a driving protocol."""
    return _DRIVING[kind]() if kind in _DRIVING else DECODERS[kind]
def decoder_fields(decode) -> dict:
    """The game's own other fields of the decoder's last sample (speed, steering, attitude...; empty
    for a protocol whose decoder reads none)."""
    return getattr(decode, "fields", None) or {}


#: the drop reasons that say a datagram is not of the protocol listened for
FORMAT_REASONS = ("wrong size", "wrong version", "malformed")


def guess_protocol(payloads) -> tuple[str, float]:
    """The UDP protocol that decodes the largest share of ``payloads`` (bytes) without a format error
    (``wrong size``, ``wrong version``, ``malformed``), and that share."""
    best, share = UDP_KINDS[0], -1.0
    payloads = list(payloads)[:2000]
    for kind in UDP_KINDS:
        dec = new_decoder(kind)
        good = 0
        for data in payloads:
            try:
                dec(data)
                good += 1
            except PacketError as exc:
                good += exc.reason not in FORMAT_REASONS
            except Exception:  # noqa: BLE001 - a decoder that chokes on another protocol's bytes
                pass
        s = good / max(1, len(payloads))
        if s > share:
            best, share = kind, s
    return best, share


_BUF = 65536
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)


class SourceError(ValueError):
    """A source cannot be opened (bad address, busy port, unreadable file)."""


def parse_endpoint(text: str, what: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``[HOST:]PORT`` -> ``(host, port)``."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host = default_host
    try:
        p = int(port)
    except ValueError:
        raise SourceError(f"{what} {text!r}: expected [HOST:]PORT with a port number") from None
    if not 0 < p < 65536:
        raise SourceError(f"{what} {text!r}: the port must be from 1 to 65535")
    return host or default_host, p


def resolve_hosts(names: str | None, option: str = "--allow") -> frozenset[str] | None:
    """``--allow`` ``HOST[,HOST...]`` (addresses or names) as a set of IPv4 addresses."""
    if names is None:
        return None
    out = set()
    for name in (n.strip() for n in names.split(",")):
        if not name:
            continue
        try:
            out.update(info[4][0] for info in socket.getaddrinfo(name, None, socket.AF_INET))
        except socket.gaierror:
            raise SourceError(f"{option}: cannot resolve {name!r}") from None
    if not out:
        raise SourceError(f"{option}: no host given")
    return frozenset(out)


def bind_udp(host: str, port: int, what: str) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        why = "the port is busy" if exc.errno == 98 else (exc.strerror or str(exc))
        raise SourceError(f"{what} {host}:{port}: cannot listen ({why})") from None
    sock.setblocking(False)
    return sock


def _stamp(sock: socket.socket) -> bool:
    """Ask the kernel for receive time stamps; whether it gives them."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        return True
    except OSError:
        return False


class _Clock:
    """Maps the kernel's realtime receive stamps onto ``time.perf_counter``: a packet's age is the wall
    clock now minus its stamp, read at the same moment, so a step of the wall clock (NTP, an
    operator) between two packets moves nothing; an age below zero (a step back between the stamp
    and now) counts as zero, and one above ``_MAX_AGE`` s as an arrival now."""

    _MAX_AGE = 1.0

    def to_local(self, sec: int, nsec: int) -> float:
        now, wall = time.perf_counter(), time.time()
        age = wall - (sec + 1e-9 * nsec)
        if not 0.0 <= age <= self._MAX_AGE:
            age = 0.0
        return now - age


class UdpSource:
    """A UDP port decoding one protocol (``kind`` of :data:`SOURCE_KINDS`)."""

    def __init__(self, kind: str, host: str, port: int, allow: frozenset[str] | None = None,
                 record=None, correction=None) -> None:
        self.kind = kind
        self.decode = new_decoder(kind)
        self.record = record          # a PcapRecorder, or None
        self.correction = correction  # a SourceCorrection, or None
        self.sock = bind_udp(host, port, f"--source {kind}")
        self.stamped = _stamp(self.sock)
        self.address = self.sock.getsockname()
        self.allow = allow
        self.strangers: Counter[str] = Counter()
        self.rejected: deque[bytes] = deque(maxlen=8)   # the last datagrams refused for their format
        self._clock = _Clock()
        self._anc = socket.CMSG_SPACE(16)

    def describe(self) -> str:
        return (f"{self.kind} on udp {self.address[0]}:{self.address[1]}"
                + (f" (recorded to {self.record.path})" if self.record is not None else ""))

    def _recv(self):
        """``(data, addr, ancillary)``: the arrival stamp is read from ``ancillary`` only for a packet
        that decoded (:meth:`_arrival`), so refusing garbage costs a receive and a decode's first check."""
        if self.stamped:
            data, anc, _, addr = self.sock.recvmsg(_BUF, self._anc)
            return data, addr, anc
        data, addr = self.sock.recvfrom(_BUF)
        return data, addr, None

    @staticmethod
    def _stamp_ns(anc) -> int | None:
        for level, typ, raw in anc or ():
            if level == socket.SOL_SOCKET and typ == _SO_TIMESTAMPNS and len(raw) >= 16:
                sec, nsec = struct.unpack("qq", raw[:16])
                return sec * 1_000_000_000 + nsec
        return None

    def _arrival(self, anc) -> float:
        ns = self._stamp_ns(anc)
        if ns is not None:
            return self._clock.to_local(ns // 1_000_000_000, ns % 1_000_000_000)
        return time.perf_counter()

    def poll(self, now: float, driver, budget: int = 32) -> None:
        """At most ``budget`` datagrams (the rest wait for the next tick: a flood cannot stall the
        loop's commands; what the socket cannot hold the kernel drops)."""
        for _ in range(budget):
            try:
                data, addr, anc = self._recv()
            except (BlockingIOError, InterruptedError):
                if self.record is not None:
                    self.record.flush_due()
                return
            except OSError:
                driver.drop("receive error")
                return
            if self.record is not None:   # every datagram, taken or not, as it arrived
                ns = self._stamp_ns(anc)
                self.record.write(data, time.time_ns() if ns is None else ns, addr, self.address)
            if self.allow is not None and addr[0] not in self.allow:
                self.strangers[addr[0]] += 1
                driver.drop("sender not allowed")
                continue
            try:
                t, f, w = self.decode(data)
                if self.correction is not None:
                    f, w = self.correction.apply(f, w, decoder_fields(self.decode).get("attitude"))
            except PacketError as exc:
                driver.drop(exc.reason)
                if exc.reason in FORMAT_REASONS:
                    self.rejected.append(data)
                continue
            except Exception:  # noqa: BLE001 - a decoder must never stop the loop
                driver.drop("malformed")
                self.rejected.append(data)
                continue
            driver.feed(t, f, w, min(self._arrival(anc), now))

    def close(self) -> None:
        self.sock.close()
        if self.record is not None:
            self.record.close()


class FlightSource:
    """A :class:`~motionbase.cueing.flight.Flight` played at wall-clock speed times ``speed``:
    at each tick the samples whose flight time has come are fed (their flight time as ``t``)."""

    def __init__(self, flight, speed: float = 1.0, label: str = "") -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise SourceError(f"--speed must be > 0, got {speed:g}")
        self.flight = flight
        self.speed = float(speed)
        self.label = label or flight.source
        self.start: float | None = None
        self.next = 0
        self.f = np.ascontiguousarray(flight.f)
        self.w = np.ascontiguousarray(flight.omega)
        self.t = np.ascontiguousarray(flight.t - flight.t[0])

    def describe(self) -> str:
        return f"{self.label} played at {self.speed:g}x ({self.flight.duration:.1f} s)"

    @property
    def finished(self) -> bool:
        return self.next >= self.t.size

    def poll(self, now: float, driver, budget: int = 32) -> None:
        if self.start is None:
            self.start = now
        tf = (now - self.start) * self.speed
        n = self.t.size
        while self.next < n and self.t[self.next] <= tf:
            k = self.next
            self.next += 1
            f, w = self.f[k], self.w[k]
            driver.feed(float(self.t[k]), (float(f[0]), float(f[1]), float(f[2])),
                        (float(w[0]), float(w[1]), float(w[2])), self.start + self.t[k] / self.speed)

    def close(self) -> None:
        pass


class PcapSource:
    """The UDP datagrams of a capture decoded as ``kind`` and fed at their arrival times times
    ``speed`` (the first at the first tick). ``allow`` filters by sender as a UDP source does; the
    arrival handed to the driver is the capture's time mapped onto the loop's clock."""

    def __init__(self, path: str, kind: str | None = None, speed: float = 1.0,
                 allow: frozenset[str] | None = None, correction=None) -> None:
        from ..pcap import PcapError, read_datagrams

        if not (math.isfinite(speed) and speed > 0):
            raise SourceError(f"--speed must be > 0, got {speed:g}")
        try:
            self.datagrams = read_datagrams(path)
        except PcapError as exc:
            raise SourceError(f"--source pcap:{path}: {exc}") from None
        if not self.datagrams:
            raise SourceError(f"--source pcap:{path}: the capture holds no UDP datagram")
        self.guessed = kind is None
        if kind is None:
            kind, _ = guess_protocol(d.payload for d in self.datagrams)
        self.kind, self.path, self.speed = kind, path, float(speed)
        self.decode = new_decoder(kind)
        self.allow, self.correction = allow, correction
        self.strangers: Counter[str] = Counter()
        self.t0 = self.datagrams[0].t_ns
        self.start: float | None = None
        self.next = 0

    def describe(self) -> str:
        span = (self.datagrams[-1].t_ns - self.t0) * 1e-9
        return (f"{self.kind}{' (guessed)' if self.guessed else ''} from {self.path}: {len(self.datagrams)} "
                f"datagrams over {span:.1f} s played at {self.speed:g}x")

    @property
    def finished(self) -> bool:
        return self.next >= len(self.datagrams)

    def poll(self, now: float, driver, budget: int = 32) -> None:
        if self.start is None:
            self.start = now
        due = (now - self.start) * self.speed
        for _ in range(budget):
            if self.next >= len(self.datagrams):
                return
            d = self.datagrams[self.next]
            offset = (d.t_ns - self.t0) * 1e-9
            if offset > due:
                return
            self.next += 1
            if self.allow is not None and d.src[0] not in self.allow:
                self.strangers[d.src[0]] += 1
                driver.drop("sender not allowed")
                continue
            try:
                t, f, w = self.decode(d.payload)
                if self.correction is not None:
                    f, w = self.correction.apply(f, w, decoder_fields(self.decode).get("attitude"))
            except PacketError as exc:
                driver.drop(exc.reason)
                continue
            except Exception:  # noqa: BLE001 - a decoder must never stop the loop
                driver.drop("malformed")
                continue
            driver.feed(t, f, w, self.start + offset / self.speed)

    def close(self) -> None:
        pass


def open_source(spec: str, allow: frozenset[str] | None = None, speed: float = 1.0, rate: float = 100.0,
                record=None, corrections: dict | None = None):
    """A source from its ``--source`` string (module docstring); ``record`` a
    :class:`~motionbase.live.pcap.PcapRecorder` for a UDP source, ``corrections`` the cueing file's
    ``[source.PROTOCOL]`` tables by protocol."""
    kind, sep, rest = spec.partition(":")
    if kind not in SOURCE_KINDS or not sep or not rest:
        import difflib

        close = difflib.get_close_matches(kind.lower(), SOURCE_KINDS, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]}:{rest or '...'}?)" if close and kind else ""
        raise SourceError(f"--source {spec!r}: expected one of {', '.join(k + ':...' for k in SOURCE_KINDS)}"
                          + hint)
    corrections = corrections or {}
    if record is not None and kind not in UDP_KINDS:
        raise SourceError(f"--record: only a UDP source can be recorded, not {kind}:")
    if kind in UDP_KINDS:
        host, port = parse_endpoint(rest, f"--source {kind}")
        return UdpSource(kind, host, port, allow, record, corrections.get(kind))
    if kind == "pcap":
        import os

        path, sep2, proto = rest.rpartition(":")
        if not (sep2 and proto in UDP_KINDS):
            if sep2 and not os.path.exists(rest):
                raise SourceError(f"--source pcap:{rest}: {proto!r} is not a protocol "
                                  f"({', '.join(UDP_KINDS)})")
            path, proto = rest, None
        src = PcapSource(path, proto, speed, allow, None)
        src.correction = corrections.get(src.kind)
        return src
    from ...cueing.flight import FlightError, load_flight_csv, run_jsbsim

    try:
        flight = load_flight_csv(rest) if kind == "replay" else run_jsbsim(rest, rate=rate)
    except (FlightError, OSError) as exc:
        raise SourceError(f"--source {spec}: {exc}") from None
    return FlightSource(flight, speed, f"{kind} {rest}")
