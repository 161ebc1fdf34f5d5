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
"""

from __future__ import annotations

import math
import socket
import struct
import time
from collections import Counter

import numpy as np

from ..telemetry import DECODERS, PacketError
from . import beamng, f1, forza, outsim, pcars2

__all__ = ["SourceError", "UdpSource", "FlightSource", "parse_endpoint", "open_source", "resolve_hosts",
           "SOURCE_KINDS", "UDP_KINDS", "DRIVING_KINDS", "new_decoder"]

#: the driving games' protocols, one module each; their decoders keep state (a game's pause, the
#: rates of a separate packet), so each source makes its own
_DRIVING = {m.KIND: m.Decoder for m in (forza, f1, pcars2, beamng, outsim)}
DRIVING_KINDS = tuple(_DRIVING)
UDP_KINDS = tuple(DECODERS) + DRIVING_KINDS
SOURCE_KINDS = UDP_KINDS + ("replay", "jsbsim")


def new_decoder(kind: str):
    """The decoder of a UDP protocol (``kind`` of :data:`UDP_KINDS`): ``decode(data) -> (t, f, omega)``
    raising :class:`~motionbase.live.telemetry.PacketError`; a fresh one for a driving protocol."""
    return _DRIVING[kind]() if kind in _DRIVING else DECODERS[kind]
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

    def __init__(self, kind: str, host: str, port: int, allow: frozenset[str] | None = None) -> None:
        self.kind = kind
        self.decode = new_decoder(kind)
        self.sock = bind_udp(host, port, f"--source {kind}")
        self.stamped = _stamp(self.sock)
        self.address = self.sock.getsockname()
        self.allow = allow
        self.strangers: Counter[str] = Counter()
        self._clock = _Clock()
        self._anc = socket.CMSG_SPACE(16)

    def describe(self) -> str:
        return f"{self.kind} on udp {self.address[0]}:{self.address[1]}"

    def _recv(self):
        """``(data, addr, ancillary)``: the arrival stamp is read from ``ancillary`` only for a packet
        that decoded (:meth:`_arrival`), so refusing garbage costs a receive and a decode's first check."""
        if self.stamped:
            data, anc, _, addr = self.sock.recvmsg(_BUF, self._anc)
            return data, addr, anc
        data, addr = self.sock.recvfrom(_BUF)
        return data, addr, None

    def _arrival(self, anc) -> float:
        for level, typ, raw in anc or ():
            if level == socket.SOL_SOCKET and typ == _SO_TIMESTAMPNS and len(raw) >= 16:
                sec, nsec = struct.unpack("qq", raw[:16])
                return self._clock.to_local(sec, nsec)
        return time.perf_counter()

    def poll(self, now: float, driver, budget: int = 32) -> None:
        """At most ``budget`` datagrams (the rest wait for the next tick: a flood cannot stall the
        loop's commands; what the socket cannot hold the kernel drops)."""
        for _ in range(budget):
            try:
                data, addr, anc = self._recv()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                driver.drop("receive error")
                return
            if self.allow is not None and addr[0] not in self.allow:
                self.strangers[addr[0]] += 1
                driver.drop("sender not allowed")
                continue
            try:
                t, f, w = self.decode(data)
            except PacketError as exc:
                driver.drop(exc.reason)
                continue
            except Exception:  # noqa: BLE001 - a decoder must never stop the loop
                driver.drop("malformed")
                continue
            driver.feed(t, f, w, min(self._arrival(anc), now))

    def close(self) -> None:
        self.sock.close()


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


def open_source(spec: str, allow: frozenset[str] | None = None, speed: float = 1.0, rate: float = 100.0):
    """A source from its ``--source`` string (module docstring)."""
    kind, sep, rest = spec.partition(":")
    if kind not in SOURCE_KINDS or not sep or not rest:
        raise SourceError(f"--source {spec!r}: expected one of {', '.join(k + ':...' for k in SOURCE_KINDS)}")
    if kind in UDP_KINDS:
        host, port = parse_endpoint(rest, f"--source {kind}")
        return UdpSource(kind, host, port, allow)
    from ...cueing.flight import FlightError, load_flight_csv, run_jsbsim

    try:
        flight = load_flight_csv(rest) if kind == "replay" else run_jsbsim(rest, rate=rate)
    except (FlightError, OSError) as exc:
        raise SourceError(f"--source {spec}: {exc}") from None
    return FlightSource(flight, speed, f"{kind} {rest}")
