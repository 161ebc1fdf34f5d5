"""Where commands go: a UDP peer or a serial line, in one of three formats, or a virtual machine.

A sink has one job: :meth:`send` one tick's command. ``--output`` strings:

- ``udp:HOST:PORT`` — one datagram per tick;
- ``moog:HOST:PORT`` — the Moog 6DOF2000E's own Ethernet protocol, a sink with a state machine of its
  own (:mod:`motionbase.live.moog`);
- ``odrive:DEVICE[:BAUD]?turns_per_unit=K[&legs=I,J]`` — an ODrive motor controller on a serial line
  (USB or UART), ODrive's ASCII ``p`` commands for one or two legs on the board's axes 0 and 1
  (:class:`OdriveFormatter`; ``--format`` does not apply), written like ``serial:``; ``K`` the motor
  turns per unit of the actuator coordinate (per m of a leg, per rad of a crank; ``turns_per_m`` and
  ``turns_per_rad`` say the same where that is the machine's unit);
- ``serial:DEVICE[:BAUD]`` — the same bytes on a serial line (pyserial opens and sets up the port;
  default 115200 baud; JSON lines end with ``\\n``); writes never block and never leave a partial
  frame: a frame is written only when the line's output buffer holds less than two frames, the rest
  of a frame the line took only in part goes out first on the next ticks, and a frame that finds
  the line busy is dropped whole and counted. (pyserial's own ``write`` with ``write_timeout=0``
  returns a partial count, and spins for good on a full buffer: its loop retries the ignored
  ``EAGAIN``.)

Every output but ``moog:`` and ``sim`` takes the legs' wiring after it (:class:`LegMap`,
:func:`split_output`): ``SINK,invert=I[,J...]`` legs whose motor turns the other way,
``SINK,offset=I:V[,J:W...]`` legs whose zero sits ``V`` (the actuator coordinate's unit: m, rad) off
the model's. Both apply to the command the guard passed, before any scaling: the value sent is
``q + V``, and an inverted leg's is mirrored, about the stroke's middle in the formats that scale
over the stroke (templates, ``smc3``: the integer counts down from the top, over the same range),
about zero in the others (``json``, ``binary``: the value's sign, and its rate's and force's;
``odrive:``: the turns' sign about the homed zero). The guard and the log see the model's values: a
wiring fact is not a motion.

Formats (``--format``):

``json``
    one object per tick with exactly the keys ``seq, t, state`` then the machine's pose by
    its DOF names (``h, phi, psi`` for the paper's machine), ``q1..``, ``dq1..``, ``f1..``:
    SI units, radians, the actuator coordinate (leg lengths in m, crank angles in rad), its rate
    (m/s, rad/s) and the predicted actuator force (N, a crank's torque in N m); ``seq``
    counts ticks from 0, ``t = seq / rate`` is the tick's time in s since start.
``binary``
    little-endian: ``uint32 seq, float64 t, uint8 state`` (0 parked, 1 engaging, 2 running,
    3 fading, 4 parking), 3 pad bytes, then ``float64`` pose (n), ``q`` (m), ``dq`` (m), ``f``
    (m): 112 bytes for the paper's machine. ``seq`` is the tick count modulo ``2^32 - 1`` (it wraps
    to 0 after 99 days at 500 Hz, and is never ``0xFFFFFFFF``); ``t`` does not wrap.
TEMPLATE
    literal bytes and placeholders, e.g. ``<255><255><L1:u16><L2:u16><L3:u16>``: ``<N>`` is the
    byte N (0-255), ``<Li:TYPE>`` leg i's actuator coordinate (a length, a crank angle) scaled from
    the machine's stroke ``[q_min, q_max]`` (:attr:`~motionbase.machines.Machine.stroke`, whatever its
    unit) to the integer range of TYPE (``u8``, ``u16``, ``u32`` little-endian, ``u16be``, ``u32be``
    big-endian, ``u10be`` 0-1023 in two bytes big-endian; clamped), any other character is itself
    (ASCII). For hobby motor controllers. A machine whose stroke is only its room's estimate
    (:attr:`~motionbase.machines.Machine.stroke_missing`) is refused, naming the key to set.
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

__all__ = ["SinkError", "Formatter", "UdpSink", "SerialSink", "open_sink", "check_output", "parse_template",
           "SEQ_WRAP", "NAMED", "OdriveFormatter", "parse_odrive", "LegMap", "split_output", "parse_legs"]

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


# ---------------------------------------------------------------------------- the legs' wiring
#: the options an ``--output`` takes after it, ``SINK,NAME=VALUE``: each value runs to the next of them
#: (a template given as ``,format=`` may hold commas, not these three words)
OPTIONS = ("format", "invert", "offset")
_OPTION = re.compile(r",(" + "|".join(OPTIONS) + r")=")


def split_output(value: str) -> tuple[str, dict[str, str]]:
    """``SINK[,invert=I,J][,offset=I:V,J:W][,format=FMT]`` (any order) -> ``(SINK, {name: value})``.
    Each option once; its value runs to the next option (``odrive:...&legs=1,2,invert=2`` splits at
    ``,invert=``)."""
    found = list(_OPTION.finditer(value))
    if not found:
        return value, {}
    opts: dict[str, str] = {}
    for k, m in enumerate(found):
        name = m.group(1)
        text = value[m.end():found[k + 1].start() if k + 1 < len(found) else len(value)]
        if name in opts:
            raise SinkError(f"--output {value}: {name}= given twice")
        if not text:
            raise SinkError(f"--output {value}: {name}= needs a value")
        opts[name] = text
    return value[:found[0].start()], opts


def join_output(sink: str, opts: dict[str, str]) -> str:
    """The ``--output`` string of a sink and its options but ``format`` (:func:`split_output`'s inverse)."""
    return sink + "".join(f",{k}={opts[k]}" for k in OPTIONS if k in opts and k != "format")


def _leg_number(text: str, n_legs: int, spec: str, what: str) -> int:
    try:
        i = int(text)
    except ValueError:
        i = 0
    if not 1 <= i <= n_legs:
        raise SinkError(f"--output {spec}: {what}: {text!r} is not a leg of this machine (1 to {n_legs})")
    return i


class LegMap:
    """The legs' wiring on one output (module docstring): ``sign`` (m,) +1, or -1 for an inverted leg;
    ``offset`` (m,) each leg's zero offset, in the actuator coordinate's unit. The value an output sends
    of leg i is ``q_i + offset_i``, mirrored if the leg is inverted; the command itself is never
    changed (the guard judged it, the log records it, the other outputs send it)."""

    def __init__(self, machine: Machine, invert=(), offset: dict | None = None) -> None:
        m = machine.n_legs
        self.unit = machine.actuator_unit
        self.inverted = tuple(sorted(int(i) for i in invert))
        self.offsets = {int(i): float(v) for i, v in sorted((offset or {}).items())}
        self.sign = np.ones(m)
        self.sign[[i - 1 for i in self.inverted]] = -1.0
        self.offset = np.zeros(m)
        for i, v in self.offsets.items():
            self.offset[i - 1] = v
        self.identity = not self.inverted and not any(self.offsets.values())

    def describe(self) -> str:
        """``; legs 1, 4 inverted; offsets leg 2 +0.0100 rad`` (empty for no wiring)."""
        out = ""
        if self.inverted:
            s = "s" if len(self.inverted) > 1 else ""
            out += f"; leg{s} {', '.join(map(str, self.inverted))} inverted"
        if any(self.offsets.values()):
            out += "; offsets " + ", ".join(f"leg {i} {v:+.4g} {self.unit}" for i, v in self.offsets.items())
        return out

    def check_carried(self, legs: tuple[int, ...], what: str) -> None:
        """A leg inverted or offset that this output does not carry is a mistake (another board's leg):
        :class:`SinkError`, ``what`` its first words."""
        for option, named in (("invert", self.inverted), ("offset", tuple(self.offsets))):
            stray = [i for i in named if i not in legs]
            if stray:
                raise SinkError(f"{what}: {option}= names leg {', '.join(map(str, stray))}, which this "
                                f"output does not carry (it carries legs {', '.join(map(str, legs))})")


def parse_legs(opts: dict[str, str], machine: Machine, spec: str) -> LegMap:
    """The ``invert=`` and ``offset=`` options of an ``--output`` (:func:`split_output`) -> :class:`LegMap`:
    ``invert=I[,J...]`` leg numbers; ``offset=I:V[,J:W...]`` a leg and its zero offset (the actuator
    coordinate's unit: m, rad)."""
    m = machine.n_legs
    invert: list[int] = []
    for text in filter(None, opts.get("invert", "").split(",")):
        i = _leg_number(text.strip(), m, spec, "invert")
        if i in invert:
            raise SinkError(f"--output {spec}: invert: leg {i} given twice")
        invert.append(i)
    offset: dict[int, float] = {}
    unit = machine.actuator_unit
    for text in filter(None, opts.get("offset", "").split(",")):
        leg, colon, value = text.partition(":")
        if not colon:
            raise SinkError(f"--output {spec}: offset: expected LEG:VALUE (in {unit}), e.g. offset=2:0.01, "
                            f"got {text!r}")
        i = _leg_number(leg.strip(), m, spec, "offset")
        try:
            v = float(value)
        except ValueError:
            v = float("nan")
        if not np.isfinite(v):
            raise SinkError(f"--output {spec}: offset: leg {i}'s offset must be a number (in {unit}), "
                            f"got {value!r}")
        if i in offset:
            raise SinkError(f"--output {spec}: offset: leg {i} given twice")
        offset[i] = v
    if "invert" in opts and not invert:
        raise SinkError(f"--output {spec}: invert= needs leg numbers, e.g. invert=1,4")
    return LegMap(machine, invert, offset)


def _check_stroke(machine: Machine, what: str,
                  does: str = "scales the actuator coordinate over") -> tuple[float, float]:
    """The stroke an output scales over, or :class:`SinkError` naming the key that declares it."""
    key = getattr(machine, "stroke_missing", None)
    unit = machine.actuator_unit
    if key:
        raise SinkError(f"{what}: {does} the machine's stroke, and this {machine.name} machine declares "
                        f"none: set {key} (the actuator coordinate's range, in {unit}) in its parameter file")
    lo, hi = (float(v) for v in machine.stroke)
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise SinkError(f"{what}: the machine's stroke [{lo:g}, {hi:g}] {unit} is no range to scale over")
    return lo, hi


class Formatter:
    """One tick's command as bytes in ``fmt`` (``json``, ``binary`` or a template); ``legs`` the
    output's wiring (:class:`LegMap`, module docstring), none by default."""

    def __init__(self, machine: Machine, fmt: str = "json", legs: LegMap | None = None) -> None:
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
            _check_stroke(machine, f"--format {fmt}")
        lo, hi = machine.stroke
        self._q0, self._span = float(lo), float(hi - lo)
        self.wiring = legs if legs is not None and not legs.identity else None
        if self.wiring is not None:
            self.wiring.check_carried(self.legs, f"--format {fmt}")
            w = self.wiring
            # json, binary: about zero, q -> s (q + o), dq -> s dq, f -> s f (the force's power f dq kept)
            self._scale = np.tile(w.sign, 3)
            self._shift = np.concatenate([w.sign * w.offset, np.zeros(2 * m)])
            self._off = w.offset.tolist()
            self._inv = (w.sign < 0).tolist()

    @property
    def legs(self) -> tuple[int, ...]:
        """The legs (1-based) whose values the frames carry, in order of first use."""
        if self.template is None:
            return tuple(range(1, self.machine.n_legs + 1))
        return tuple(dict.fromkeys(p[0] + 1 for p in self.template if not isinstance(p, bytes)))

    def describe(self) -> str:
        """The format and the legs it carries, for a start line: ``template '...' (legs 4, 5, 6)``."""
        name = self.fmt if self.fmt in ("json", "binary") or self.fmt in NAMED else f"template {self.fmt!r}"
        wiring = self.wiring.describe() if self.wiring is not None else ""
        return f"{name}, legs {', '.join(map(str, self.legs))}{wiring}"

    def format(self, seq: int, t: float, state: int, cmd: np.ndarray) -> bytes:
        n, m = self.machine.n_dof, self.machine.n_legs
        if self.template is None:
            legs = cmd[3 * n:3 * n + 3 * m]
            if self.wiring is not None:   # a new array: the command is the other outputs' and the log's
                legs = legs * self._scale + self._shift
            if self.fmt == "json":
                return (self._json % (seq, t, STATES[state], *cmd[:n].tolist(), *legs.tolist())).encode()
            return self._bin.pack(seq % SEQ_WRAP, t, state, *cmd[:n], *legs)
        out = bytearray()
        wired = self.wiring is not None
        for p in self.template:
            if isinstance(p, bytes):
                out += p
            else:
                leg, st, top = p
                q = cmd[3 * n + leg]
                if wired:
                    q += self._off[leg]
                z = (q - self._q0) / self._span
                if wired and self._inv[leg]:   # about the stroke's middle: the same integer range, reversed
                    z = 1.0 - z
                z = 0.0 if not z > 0.0 else (1.0 if z > 1.0 else z)
                out += st.pack(int(round(z * top)))
        return bytes(out)


class OdriveFormatter:
    """One tick's command as ODrive ASCII position commands, one line per leg it drives:
    ``p AXIS POSITION VELOCITY_FF\n`` (ODrive's ASCII protocol, firmware 0.5 and later: position in
    motor turns, the velocity feed-forward in turns/s; every ``p`` also feeds that axis's watchdog, so
    a loop that stops sending lets the watchdog stop the motor). ``legs`` (1-based) are the board's
    axes 0, 1 in order; ``turns_per_unit`` the motor turns per unit of the actuator coordinate (per m of
    a leg: the screw's turns per metre times the gear ratio; per rad of a crank: the gear ratio over
    2 pi); the position is measured from the stroke's bottom, where the ODrive's position zero must be
    homed. ``wiring`` (:class:`LegMap`): an offset leg's position is ``(q + offset - q_min) K``, an
    inverted leg's turns change sign (the motor turns the other way from the same homed zero)."""

    fmt = "odrive"

    def __init__(self, machine: Machine, legs: tuple[int, ...], turns_per_unit: float,
                 wiring: LegMap | None = None, what: str = "--output odrive:") -> None:
        self.machine = machine
        self.legs = tuple(int(i) - 1 for i in legs)
        self.k = float(turns_per_unit)
        self._q0 = _check_stroke(machine, what, "measures the motor turns from the bottom of")[0]
        self.unit = machine.actuator_unit
        self.wiring = wiring if wiring is not None and not wiring.identity else None
        if self.wiring is not None:
            self.wiring.check_carried(tuple(i + 1 for i in self.legs), what)
        w = self.wiring
        self._sign = [1.0 if w is None else float(w.sign[i]) for i in self.legs]
        self._off = [0.0 if w is None else float(w.offset[i]) for i in self.legs]

    def describe(self) -> str:
        wiring = self.wiring.describe() if self.wiring is not None else ""
        return (f"odrive p commands, legs {', '.join(str(i + 1) for i in self.legs)} on axes 0, 1, "
                f"{self.k:g} turns per {self.unit}{wiring}")

    def format(self, seq: int, t: float, state: int, cmd: np.ndarray) -> bytes:
        n, m = self.machine.n_dof, self.machine.n_legs
        out = []
        for axis, leg in enumerate(self.legs):
            k = self._sign[axis] * self.k
            pos = (cmd[3 * n + leg] + self._off[axis] - self._q0) * k
            vel = cmd[3 * n + m + leg] * k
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


def parse_odrive(spec: str, machine: Machine,
                 wiring: LegMap | None = None) -> tuple[str, int, OdriveFormatter]:
    """``odrive:DEVICE[:BAUD]?turns_per_unit=K[&legs=I,J]`` -> device, baud, formatter. ``K`` is the
    motor turns per unit of the actuator coordinate (:attr:`~motionbase.machines.Machine.actuator_unit`);
    ``turns_per_m`` (the option's first name) or ``turns_per_rad`` says the same where that is the
    machine's unit, and is refused where it is not. The wiring options follow the sink
    (``...,invert=2``: :func:`split_output`) or come as ``wiring``."""
    sink, opts_after = split_output(spec)
    if wiring is None:
        wiring = parse_legs(opts_after, machine, spec)
    rest = sink.partition(":")[2]
    where, _, query = rest.partition("?")
    unit = machine.actuator_unit
    per_unit = f"turns_per_{unit}"
    names = ("turns_per_unit", "turns_per_m", "turns_per_rad", "legs")
    opts: dict[str, tuple[str, str]] = {}
    for part in filter(None, query.split("&")):
        key, eq, value = part.partition("=")
        if not eq or key not in names:
            hint = ("; invert= and offset= follow the sink: ...,invert=1" if key in ("invert", "offset")
                    else "")
            raise SinkError(f"--output {spec}: unknown option {part!r} (expected turns_per_unit=K, legs=I,J"
                            f"{hint})")
        if key.startswith("turns_per_") and key not in ("turns_per_unit", per_unit):
            raise SinkError(f"--output {spec}: {key}: this machine's actuator coordinate is in {unit}; give "
                            f"turns_per_unit=K, the motor turns per {unit}")
        slot = "turns" if key.startswith("turns_per_") else key
        if slot in opts:
            raise SinkError(f"--output {spec}: {opts[slot][0]} and {key}: give it once")
        opts[slot] = (key, value)
    if "turns" not in opts:
        alias = f" or {per_unit}=K" if per_unit in names[1:3] else ""
        raise SinkError(f"--output {spec}: needs ?turns_per_unit=K{alias} (the motor turns per {unit} of the "
                        f"actuator coordinate)")
    key, text = opts["turns"]
    try:
        k = float(text)
    except ValueError:
        k = float("nan")
    if not (k > 0 and k < float("inf")):
        raise SinkError(f"--output {spec}: {key} must be a number > 0, got {text!r}")
    legs_text = opts.get("legs", ("", ",".join(str(i + 1) for i in range(min(2, machine.n_legs)))))[1]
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
        raise SinkError(f"--output {spec}: expected odrive:DEVICE[:BAUD]?turns_per_unit=K[&legs=I,J]")
    return device, baud, OdriveFormatter(machine, legs, k, wiring, f"--output {spec}")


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


def _plan(spec: str, machine: Machine, fmt: str | None) -> tuple:
    """What ``spec`` opens, checked and built but not opened: ``("udp", host, port, formatter)``,
    ``("serial" | "odrive", device, baud, formatter)``, ``("moog", host, port)`` or ``("sim",)``."""
    from .sources import SourceError, parse_endpoint

    sink, opts = split_output(spec)
    given = opts.pop("format", None)
    if given is not None and fmt is not None and given != fmt:
        raise SinkError(f"--output {spec}: two formats, {given} and {fmt}")
    fmt = given or fmt or "json"
    kind, sep, rest = sink.partition(":")
    if (sink == "sim" or kind == "moog") and opts:
        why = ("the virtual machine has no motors to wire" if sink == "sim" else
               "it takes poses and moves its own legs")
        raise SinkError(f"--output {spec}: takes no {' or '.join(k + '=' for k in opts)} ({why}); invert= "
                        f"and offset= are for the outputs that carry leg values")
    if sink == "sim":
        return ("sim",)
    try:
        if kind == "udp" and sep:
            host, port = parse_endpoint(rest, "--output udp")
            if ":" not in rest:
                raise SinkError(f"--output {spec}: expected udp:HOST:PORT")
            return "udp", host, port, Formatter(machine, fmt, parse_legs(opts, machine, spec))
        if kind == "moog" and sep:
            from .moog import check_machine

            if ":" not in rest:
                raise SinkError(f"--output {spec}: expected moog:HOST:PORT (the machine's address and port)")
            host, port = parse_endpoint(rest, "--output moog")
            check_machine(machine)
            return "moog", host, port
    except SourceError as exc:
        raise SinkError(str(exc)) from None
    except SinkError:
        raise
    except ValueError as exc:   # the Moog's own refusal
        raise SinkError(str(exc)) from None
    if kind == "odrive" and sep and rest:
        return ("odrive", *parse_odrive(spec, machine))
    if kind == "serial" and sep and rest:
        return "serial", *_device_baud(rest, spec), Formatter(machine, fmt, parse_legs(opts, machine, spec))
    raise SinkError(f"--output {spec!r}: expected udp:HOST:PORT, serial:DEVICE[:BAUD], "
                    f"odrive:DEVICE[:BAUD]?turns_per_unit=K, moog:HOST:PORT or sim")


def check_output(spec: str, machine: Machine, fmt: str | None = None) -> None:
    """Refuse (:class:`SinkError`) an ``--output`` string that :func:`open_sink` would refuse, opening
    nothing: its address, format, wiring options, the stroke a scaling format needs."""
    _plan(spec, machine, fmt)


def open_sink(spec: str, machine: Machine, fmt: str | None = None):
    """A sink from its ``--output`` string (module docstring), ``fmt`` its format (``json`` when neither
    it nor a ``,format=`` in ``spec`` gives one); ``sim`` is built by the caller."""
    plan = _plan(spec, machine, fmt)
    kind = plan[0]
    if kind == "udp":
        return UdpSink(*plan[1:])
    if kind == "moog":
        from .moog import MoogSink

        try:
            return MoogSink(plan[1], plan[2], machine)
        except ValueError as exc:
            raise SinkError(str(exc)) from None
    if kind in ("serial", "odrive"):
        return SerialSink(*plan[1:])
    raise SinkError(f"--output {spec}: the virtual machine is built by motionbase live (children.SimSink)")
