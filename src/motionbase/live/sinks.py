"""Where commands go: a UDP peer or a serial line, in one of three formats, or a virtual machine.

A sink has one job: :meth:`send` one tick's command. ``--output`` strings:

- ``udp:HOST:PORT`` — one datagram per tick;
- ``moog:HOST:PORT`` — the Moog 6DOF2000E's own Ethernet protocol, a sink with a state machine of its
  own (:mod:`motionbase.live.moog`);
- ``odrive:DEVICE[:BAUD]?turns_per_m=K[&legs=I,J]`` — an ODrive motor controller on a serial line
  (USB or UART), ODrive's ASCII ``p`` commands for one or two legs on the board's axes 0 and 1
  (:class:`OdriveFormatter`; ``--format`` does not apply), written like ``serial:``;
- ``serial:DEVICE[:BAUD]`` — the same bytes on a serial line (pyserial opens and sets up the port;
  default 115200 baud; JSON lines end with ``\\n``); writes never block and never leave a partial
  frame: a frame is written only when the line's output buffer holds less than two frames, the rest
  of a frame the line took only in part goes out first on the next ticks, and a frame that finds
  the line busy is dropped whole and counted. (pyserial's own ``write`` with ``write_timeout=0``
  returns a partial count, and spins for good on a full buffer: its loop retries the ignored
  ``EAGAIN``.)

Formats (``--format``):

``json``
    one object per tick with exactly the keys ``seq, t, state`` then the machine's pose by
    its DOF names (``h, phi, psi`` for the paper's machine), ``q1..``, ``dq1..``, ``f1..``:
    SI units, radians, leg lengths in m, leg speeds in m/s, predicted leg forces in N; ``seq``
    counts ticks from 0, ``t = seq / rate`` is the tick's time in s since start.
``binary``
    little-endian: ``uint32 seq, float64 t, uint8 state`` (0 parked, 1 engaging, 2 running,
    3 fading, 4 parking), 3 pad bytes, then ``float64`` pose (n), ``q`` (m), ``dq`` (m), ``f``
    (m): 112 bytes for the paper's machine. ``seq`` is the tick count modulo ``2^32 - 1`` (it wraps
    to 0 after 99 days at 500 Hz, and is never ``0xFFFFFFFF``); ``t`` does not wrap.
TEMPLATE
    literal bytes and placeholders, e.g. ``<255><255><L1:u16><L2:u16><L3:u16>``: ``<N>`` is the
    byte N (0-255), ``<Li:TYPE>`` leg i's length scaled from the stroke ``[q_min, q_max]`` to
    the integer range of TYPE (``u8``, ``u16``, ``u32`` little-endian, ``u16be``, ``u32be``
    big-endian, ``u10be`` 0-1023 in two bytes big-endian; clamped), any other character is itself
    (ASCII). For hobby motor controllers.
``smc3``
    the SMC3 Arduino motor controller's frames for three motors, ``[A..][B..][C..]``: 5 bytes a motor,
    ``[``, its letter, the target 0-1023 (the stroke) high byte first, ``]`` (SimTools' setting for
    it: binary, 10 bits).
"""

from __future__ import annotations

import re
import socket
import struct

import numpy as np

from ..machines import Machine
from .driver import STATES

__all__ = ["SinkError", "Formatter", "UdpSink", "SerialSink", "open_sink", "parse_template", "SEQ_WRAP",
           "NAMED", "OdriveFormatter", "parse_odrive"]

#: 32-bit sequence numbers wrap to 0 here (never 0xFFFFFFFF, the child sinks' end marker)
SEQ_WRAP = 0xFFFFFFFF


class SinkError(ValueError):
    """A sink cannot be opened or a format is not understood."""


_TYPES = {"u8": ("<B", 0xFF), "u16": ("<H", 0xFFFF), "u32": ("<I", 0xFFFFFFFF),
          "u16be": (">H", 0xFFFF), "u32be": (">I", 0xFFFFFFFF), "u10be": (">H", 0x3FF)}
#: named templates of motor controllers rig builders own: ``smc3``, the SMC3 Arduino controller's
#: framed 10-bit targets (SimTools' "[A<Axis1a>][B<Axis2a>][C<Axis3a>]", binary, 10 bits), 5 bytes a
#: motor: ``[``, the motor's letter, the target 0-1023 high byte first, ``]``
NAMED = {"smc3": "[A<L1:u10be>][B<L2:u10be>][C<L3:u10be>]"}
_TOKEN = re.compile(r"<([^<>]*)>")


def parse_template(text: str, n_legs: int) -> list:
    """Template (or a name of :data:`NAMED`) -> list of ``bytes`` literals and ``(leg, struct, max)``
    fields."""
    if text in NAMED:
        if n_legs != 3:
            raise SinkError(f"--format {text}: drives three motors, and this machine has {n_legs} legs "
                            f"(write a template per controller instead)")
        text = NAMED[text]
    if not text:
        raise SinkError("--format: the template is empty")
    parts: list = []
    pos = 0
    for m in _TOKEN.finditer(text):
        if m.start() > pos:
            parts.append(_ascii(text[pos:m.start()]))
        tok = m.group(1)
        if tok.isdigit():
            v = int(tok)
            if v > 255:
                raise SinkError(f"--format: <{tok}> is not a byte (0-255)")
            parts.append(bytes([v]))
        else:
            leg = re.fullmatch(r"L(\d+):(\w+)", tok)
            if not leg:
                raise SinkError(f"--format: <{tok}> is neither a byte <N> nor a leg field <Li:TYPE>")
            i, typ = int(leg.group(1)), leg.group(2)
            if not 1 <= i <= n_legs:
                raise SinkError(f"--format: <{tok}>: this machine has legs 1 to {n_legs}")
            if typ not in _TYPES:
                raise SinkError(f"--format: <{tok}>: type must be one of {', '.join(_TYPES)}")
            fmt, top = _TYPES[typ]
            parts.append((i - 1, struct.Struct(fmt), top))
        pos = m.end()
    if pos < len(text):
        parts.append(_ascii(text[pos:]))
    if "<" in "".join(p.decode("latin-1") for p in parts if isinstance(p, bytes) and len(p) > 1):
        raise SinkError("--format: an unmatched '<' in the template")
    return parts


def _ascii(s: str) -> bytes:
    try:
        return s.encode("ascii")
    except UnicodeEncodeError:
        raise SinkError(f"--format: {s!r} is not ASCII; write other bytes as <N>") from None


class Formatter:
    """One tick's command as bytes in ``fmt`` (``json``, ``binary`` or a template)."""

    def __init__(self, machine: Machine, fmt: str = "json") -> None:
        self.machine = machine
        self.fmt = fmt
        n, m = machine.n_dof, machine.n_legs
        self.keys = (("seq", "t", "state") + machine.dof_names + tuple(f"q{i}" for i in machine.leg_names)
                     + tuple(f"dq{i}" for i in machine.leg_names) + tuple(f"f{i}" for i in machine.leg_names))
        self.template = None
        if fmt == "json":
            self._json = ('{"seq": %d, "t": %r, "state": "%s", '
                          + ", ".join(f'"{k}": %r' for k in self.keys[3:]) + "}")
        elif fmt == "binary":
            self._bin = struct.Struct(f"<IdB3x{n + 3 * m}d")
        else:
            self.template = parse_template(fmt, m)
        lo, hi = machine.stroke
        self._q0, self._span = float(lo), float(hi - lo)

    @property
    def legs(self) -> tuple[int, ...]:
        """The legs (1-based) whose values the frames carry, in order of first use."""
        if self.template is None:
            return tuple(range(1, self.machine.n_legs + 1))
        return tuple(dict.fromkeys(p[0] + 1 for p in self.template if not isinstance(p, bytes)))

    def describe(self) -> str:
        """The format and the legs it carries, for a start line: ``template '...' (legs 4, 5, 6)``."""
        name = self.fmt if self.fmt in ("json", "binary") or self.fmt in NAMED else f"template {self.fmt!r}"
        return f"{name}, legs {', '.join(map(str, self.legs))}"

    def format(self, seq: int, t: float, state: int, cmd: np.ndarray) -> bytes:
        n, m = self.machine.n_dof, self.machine.n_legs
        if self.fmt == "json":
            return (self._json % (seq, t, STATES[state], *cmd[:n].tolist(),
                                  *cmd[3 * n:3 * n + 3 * m].tolist())).encode()
        if self.fmt == "binary":
            return self._bin.pack(seq % SEQ_WRAP, t, state, *cmd[:n], *cmd[3 * n:3 * n + 3 * m])
        out = bytearray()
        for p in self.template:
            if isinstance(p, bytes):
                out += p
            else:
                leg, st, top = p
                z = (cmd[3 * n + leg] - self._q0) / self._span
                z = 0.0 if not z > 0.0 else (1.0 if z > 1.0 else z)
                out += st.pack(int(round(z * top)))
        return bytes(out)


class OdriveFormatter:
    """One tick's command as ODrive ASCII position commands, one line per leg it drives:
    ``p AXIS POSITION VELOCITY_FF\n`` (ODrive's ASCII protocol, firmware 0.5 and later: position in
    motor turns, the velocity feed-forward in turns/s; every ``p`` also feeds that axis's watchdog, so
    a loop that stops sending lets the watchdog stop the motor). ``legs`` (1-based) are the board's
    axes 0, 1 in order; ``turns_per_m`` the motor turns per metre of leg travel (the screw's turns per
    metre times the gear ratio); the position is measured from the stroke's bottom, where the
    ODrive's position zero must be homed."""

    fmt = "odrive"

    def __init__(self, machine: Machine, legs: tuple[int, ...], turns_per_m: float) -> None:
        self.machine = machine
        self.legs = tuple(int(i) - 1 for i in legs)
        self.k = float(turns_per_m)
        self._q0 = float(machine.stroke[0])

    def describe(self) -> str:
        return f"odrive p commands, legs {', '.join(str(i + 1) for i in self.legs)} on axes 0, 1"

    def format(self, seq: int, t: float, state: int, cmd: np.ndarray) -> bytes:
        n, m = self.machine.n_dof, self.machine.n_legs
        out = []
        for axis, leg in enumerate(self.legs):
            pos = (cmd[3 * n + leg] - self._q0) * self.k
            vel = cmd[3 * n + m + leg] * self.k
            out.append(f"p {axis} {pos:.6f} {vel:.6f}\n")
        return "".join(out).encode()


def _device_baud(where: str, spec: str) -> tuple[str, int]:
    """``DEVICE[:BAUD]`` of a serial ``--output`` (115200 baud when not given)."""
    device, sep, baud = where.rpartition(":")
    if not sep or not baud.isdigit():
        device, baud = where, "115200"
    if int(baud) <= 0:
        raise SinkError(f"--output {spec}: the baud rate must be > 0")
    return device, int(baud)


def parse_odrive(spec: str, machine: Machine) -> tuple[str, int, OdriveFormatter]:
    """``odrive:DEVICE[:BAUD]?turns_per_m=K[&legs=I,J]`` -> device, baud, formatter."""
    rest = spec.partition(":")[2]
    where, _, query = rest.partition("?")
    opts = {}
    for part in filter(None, query.split("&")):
        key, eq, value = part.partition("=")
        if not eq or key not in ("turns_per_m", "legs"):
            raise SinkError(f"--output {spec}: unknown option {part!r} (expected turns_per_m=K, legs=I,J)")
        opts[key] = value
    if "turns_per_m" not in opts:
        raise SinkError(f"--output {spec}: needs ?turns_per_m=K (motor turns per metre of leg travel)")
    try:
        k = float(opts["turns_per_m"])
    except ValueError:
        k = float("nan")
    if not (k > 0 and k < float("inf")):
        raise SinkError(f"--output {spec}: turns_per_m must be a number > 0, got {opts['turns_per_m']!r}")
    legs_text = opts.get("legs", ",".join(str(i + 1) for i in range(min(2, machine.n_legs))))
    try:
        legs = tuple(int(v) for v in legs_text.split(","))
    except ValueError:
        raise SinkError(f"--output {spec}: legs must be leg numbers, e.g. legs=1,2") from None
    if (not 1 <= len(legs) <= 2 or any(not 1 <= i <= machine.n_legs for i in legs)
            or len(set(legs)) < len(legs)):
        raise SinkError(f"--output {spec}: legs: one or two different legs of 1 to {machine.n_legs} "
                        f"(an ODrive board has axes 0 and 1; one --output per board)")
    device, baud = _device_baud(where, spec)
    if not device:
        raise SinkError(f"--output {spec}: expected odrive:DEVICE[:BAUD]?turns_per_m=K[&legs=I,J]")
    return device, baud, OdriveFormatter(machine, legs, k)


class UdpSink:
    def __init__(self, host: str, port: int, formatter: Formatter) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.addr = (host, port)
        self.fmt = formatter
        self.dropped = 0
        try:
            self.sock.connect(self.addr)
        except OSError as exc:
            raise SinkError(f"--output udp:{host}:{port}: {exc.strerror or exc}") from None

    def describe(self) -> str:
        return f"udp {self.addr[0]}:{self.addr[1]} ({self.fmt.describe()})"

    def send(self, seq: int, t: float, state: int, cmd: np.ndarray) -> None:
        try:
            self.sock.send(self.fmt.format(seq, t, state, cmd))
        except OSError:  # no listener (ICMP refused) or a full buffer: the next tick sends again
            self.dropped += 1

    def close(self) -> None:
        self.sock.close()


class SerialSink:
    """A serial line, non-blocking, whole frames only (module docstring)."""

    def __init__(self, device: str, baud: int, formatter) -> None:
        import fcntl
        import os

        import serial

        self.fmt = formatter
        self.device = device
        self.dropped = 0
        self.sent = 0
        self.newline = b"\n" if formatter.fmt == "json" else b""
        self._pending = b""
        try:
            self.port = serial.Serial(device, baud, timeout=0, write_timeout=0)
            self.fd = self.port.fileno()
            fcntl.fcntl(self.fd, fcntl.F_SETFL, fcntl.fcntl(self.fd, fcntl.F_GETFL) | os.O_NONBLOCK)
        except (serial.SerialException, ValueError, OSError) as exc:
            raise SinkError(f"--output serial:{device}: cannot open ({_first_line(exc)})") from None

    def describe(self) -> str:
        return f"serial {self.device} at {self.port.baudrate} baud ({self.fmt.describe()})"

    def _write(self, data: bytes) -> int:
        import os

        try:
            return os.write(self.fd, data)
        except (BlockingIOError, InterruptedError):
            return 0

    def send(self, seq: int, t: float, state: int, cmd: np.ndarray) -> None:
        try:
            if self._pending:   # the rest of a frame the line took in part: first, whole
                k = self._write(self._pending)
                self._pending = self._pending[k:]
                if self._pending:
                    self.dropped += 1
                    return
            frame = self.fmt.format(seq, t, state, cmd) + self.newline
            try:
                queued = self.port.out_waiting
            except Exception:  # noqa: BLE001 - a line that cannot say: write and see
                queued = 0
            if queued + len(frame) > 2 * len(frame):   # the line is behind: drop this one whole
                self.dropped += 1
                return
            k = self._write(frame)
            if k == 0:
                self.dropped += 1
                return
            self._pending = frame[k:]
            self.sent += 1
        except OSError:   # the line went away: count, the next tick tries again
            self.dropped += 1

    def close(self) -> None:
        self.port.close()


def _first_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200]


def open_sink(spec: str, machine: Machine, fmt: str = "json"):
    """A sink from its ``--output`` string (module docstring); ``sim`` is built by the caller."""
    kind, sep, rest = spec.partition(":")
    formatter = Formatter(machine, fmt)
    if kind == "udp" and sep:
        from .sources import SourceError, parse_endpoint

        try:
            host, port = parse_endpoint(rest, "--output udp")
        except SourceError as exc:
            raise SinkError(str(exc)) from None
        if ":" not in rest:
            raise SinkError(f"--output {spec}: expected udp:HOST:PORT")
        return UdpSink(host, port, formatter)
    if kind == "moog" and sep:
        from .moog import MoogSink
        from .sources import SourceError, parse_endpoint

        if ":" not in rest:
            raise SinkError(f"--output {spec}: expected moog:HOST:PORT (the machine's address and port)")
        try:
            host, port = parse_endpoint(rest, "--output moog")
            return MoogSink(host, port, machine)
        except (SourceError, ValueError) as exc:
            raise SinkError(str(exc)) from None
    if kind == "odrive" and sep and rest:
        device, baud, odrive = parse_odrive(spec, machine)
        return SerialSink(device, baud, odrive)
    if kind == "serial" and sep and rest:
        return SerialSink(*_device_baud(rest, spec), formatter)
    raise SinkError(f"--output {spec!r}: expected udp:HOST:PORT, serial:DEVICE[:BAUD], "
                    f"odrive:DEVICE[:BAUD]?turns_per_m=K, moog:HOST:PORT or sim")
