"""The Moog 6DOF2000E (and MB-E-6DOF) Ethernet interface: a sink with a state machine of its own.

The professional hexapod is not driven by a byte template: it is a UDP peer that answers every command
frame with its state (``docs/live.md``, *Drive a Moog*; the facts are those of the public code that
drives the machine and of Moog's datasheet, ``moog-6dof2000e`` notes; check them against Moog's own
interface manual before a person rides it):

- one **command** per frame at **60 Hz** (the sink's own rate, whatever the loop's), 32 bytes,
  big-endian: ``uint32 MCW`` (the Motion Command Word), six ``float32`` ``roll, pitch, heave, surge,
  yaw, lateral`` (rad, m) and a spare ``uint32``;
- one **response** per command, 40 bytes, big-endian: ``uint32 latched faults``, ``uint32 discrete
  I/O``, ``uint32 machine state`` (low nibble: 0 power-up, 1 idle, 2 standby, 3 engaged, 7 parking,
  8-A fault 1-3, B disabled, C inhibited; bits 0x60 the command mode: 0x20 DOF), six ``float32``
  feedbacks in the command's order, a spare ``uint32``;
- **axes**: x forward (surge), y right (lateral), z down (heave), the heave about -0.2286 m at the
  machine's neutral; roll right, pitch nose-up and yaw nose-right positive (the aircraft's
  convention; the attitude taken as yaw-pitch-roll, ``R = Rz Ry Rx`` in those axes). The platform
  pose of ``docs/model.md`` (x forward, y left, z up; ``R = Rz(yaw) Rx(roll) Ry(pitch)``) is turned
  into them exactly: the position and the rotation matrix in the new axes, then its Euler angles.

**The sink's state machine** (:class:`MoogSink`, its ``status`` for the live driver):

``idle``
    DOF mode frames (MCW 170) while the machine reports idle. The driver stays parked (the sink is
    not ready) until telemetry asks it to engage; then
``engage``
    ENGAGE (180) at the machine's neutral until it reports *engaged* (it rises by itself, about 11 s on
    the real machine); the driver is held parked at its park pose, which for a Moog is the neutral
    pose (the machine's own engage and park travel between its settled pose and neutral). Then
``engaged``
    NEW_POSITION (130) with the guard's commands converted; when the driver is parked again,
``park``
    PARK (210) until the machine reports idle (or parking ends), then ``idle``. At the end of the run
    the sink parks an engaged machine and sends DISABLE (220).

A latched fault, a fault state, a state the sink did not ask for (the machine dropped out of
*engaged*, an inhibit), or no response for ``timeout`` s stops commanding motion at once: the sink
sends nothing but PARK from then on (a machine that sees frames stop faults by its watchdog), sets
``fault`` to the fault's name, and the live loop parks the driver and ends with exit status 1 naming
it. The guard runs first, as for every sink: ``examples/stewart.toml`` is sized to this machine, so
the commands are inside its envelope too; a command outside the envelope below is refused by the
sink (and counted) rather than sent.
"""

from __future__ import annotations

import math
import socket
import struct
import time

import numpy as np

__all__ = ["MoogSink", "check_machine", "MCW", "STATES", "FAULTS", "COMMAND", "RESPONSE", "ENVELOPE",
           "to_moog", "from_moog", "decode_response", "fault_names", "HEAVE_NEUTRAL", "POSE_NAMES"]

#: the pose :func:`to_moog` converts, in this order (``R = Rz(yaw) Rx(roll) Ry(pitch)``, docs/model.md): a
#: machine whose ``dof_names`` are these is one a Moog's commands can drive
POSE_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")

COMMAND = struct.Struct(">I6fI")     # 32 bytes
RESPONSE = struct.Struct(">III6fI")  # 40 bytes

#: the Motion Command Words
MCW = {"disable": 220, "park": 210, "low_limit_enable": 200, "low_limit_disable": 190, "engage": 180,
       "start": 175, "length_mode": 172, "dof_mode": 170, "reset": 160, "inhibit": 150, "mda_mode": 140,
       "new_position": 130}
#: the machine states (low nibble of the state word)
STATES = {0: "power-up", 1: "idle", 2: "standby", 3: "engaged", 7: "parking", 8: "fault 1", 9: "fault 2",
          10: "fault 3", 11: "disabled", 12: "inhibited"}
#: the latched fault bits
FAULTS = {0x8000: "E-stop", 0x4000: "snubber", 0x2000: "actuator runaway", 0x1000: "battery",
          0x0800: "low idle rate", 0x0400: "motor thermal", 0x0200: "command range error",
          0x0100: "invalid frame", 0x0080: "watchdog", 0x0040: "limit switch", 0x0020: "drive bus",
          0x0010: "amplifier", 0x0008: "comm", 0x0004: "homing", 0x0002: "envelope",
          0x0001: "torque monitor"}
#: the machine's neutral heave in its own axes (z down), m
HEAVE_NEUTRAL = -0.2286
#: the command envelope in the machine's axes (the limits of the public code that drives it):
#: roll, pitch, heave, surge, yaw, lateral, as (low, high)
ENVELOPE = ((-0.506, 0.506), (-0.576, 0.576), (-0.4572, 0.0), (-0.381, 0.381), (-0.506, 0.506),
            (-0.381, 0.381))


def fault_names(word: int) -> list[str]:
    """The names of the latched fault bits set in ``word``."""
    return [name for bit, name in FAULTS.items() if word & bit]


def decode_response(data: bytes) -> dict:
    """A response datagram: faults (names), discrete I/O, state (name), command mode, feedback (6,)."""
    if len(data) != RESPONSE.size:
        raise ValueError(f"a Moog response has {RESPONSE.size} bytes, got {len(data)}")
    faults, dio, state, *fb, _ = RESPONSE.unpack(data)
    return {"faults": faults, "fault_names": fault_names(faults), "io": dio, "state_word": state,
            "state": STATES.get(state & 0x0F, f"state {state & 0x0F}"),
            "mode": {0x00: "length", 0x20: "dof", 0x40: "mda"}.get(state & 0x60, "?"),
            "feedback": np.array(fb, float)}


def _rot(axis: int, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


#: our axes (x forward, y left, z up) <-> the machine's (x forward, y right, z down)
_FLIP = np.diag([1.0, -1.0, -1.0])


def to_moog(x: np.ndarray, neutral: np.ndarray) -> np.ndarray:
    """Our Stewart pose ``surge, sway, heave, roll, pitch, yaw`` (docs/model.md) as the machine's DOF
    command ``roll, pitch, heave, surge, yaw, lateral`` (module docstring)."""
    p = np.asarray(x[:3], float) - np.asarray(neutral[:3], float)
    R = _rot(2, x[5]) @ _rot(0, x[3]) @ _rot(1, x[4])
    Rm = _FLIP @ R @ _FLIP
    pm = _FLIP @ p
    # yaw-pitch-roll: Rm = Rz(y) Ry(t) Rx(r)
    pitch = math.asin(max(-1.0, min(1.0, -Rm[2, 0])))
    roll = math.atan2(Rm[2, 1], Rm[2, 2])
    yaw = math.atan2(Rm[1, 0], Rm[0, 0])
    return np.array([roll, pitch, HEAVE_NEUTRAL + pm[2], pm[0], yaw, pm[1]])


def from_moog(d: np.ndarray, neutral: np.ndarray) -> np.ndarray:
    """The inverse of :func:`to_moog`: the machine's ``roll .. lateral`` as our pose."""
    roll, pitch, heave, surge, yaw, lateral = (float(v) for v in d)
    Rm = _rot(2, yaw) @ _rot(1, pitch) @ _rot(0, roll)
    R = _FLIP @ Rm @ _FLIP
    p = _FLIP @ np.array([surge, lateral, heave - HEAVE_NEUTRAL]) + np.asarray(neutral[:3], float)
    # R = Rz(yaw) Rx(roll) Ry(pitch): R[2,1] = sin roll
    r = math.asin(max(-1.0, min(1.0, R[2, 1])))
    pi = math.atan2(-R[2, 0], R[2, 2])
    y = math.atan2(-R[0, 1], R[1, 1])
    return np.array([p[0], p[1], p[2], r, pi, y])


def check_machine(machine) -> None:
    """A Moog is driven by a six-axis machine's commands, its pose coordinates those :func:`to_moog`
    converts (:data:`POSE_NAMES`, asked of the machine's ``dof_names``): ``ValueError`` in the user's
    terms otherwise."""
    if tuple(machine.dof_names) != POSE_NAMES:
        raise ValueError("--output moog drives a six-axis machine: give a machine = \"stewart6\" "
                         "parameter file (examples/stewart.toml is sized to the Moog 6DOF2000E)")


class MoogSink:
    """``--output moog:HOST:PORT`` (module docstring). ``rate`` the frames per second (60), ``timeout``
    the seconds without a response after which it faults, ``machine`` the live driver's machine (its
    neutral pose is the machine's neutral), ``park_timeout`` the seconds an engage or a park may take before
    the sink reports the machine stuck."""

    def __init__(self, host: str, port: int, machine, rate: float = 60.0, timeout: float = 0.5,
                 clock=time.perf_counter, park_timeout: float = 30.0) -> None:
        check_machine(machine)
        self.addr = (host, int(port))
        self.machine = machine
        self.neutral = np.asarray(machine.neutral, float)
        self.period = 1.0 / float(rate)
        self.timeout = float(timeout)
        self.park_timeout = float(park_timeout)
        self._park_started = self._engage_started = math.inf
        self.clock = clock
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        try:
            self.sock.connect(self.addr)
        except OSError as exc:
            raise ValueError(f"--output moog:{host}:{port}: {exc.strerror or exc}") from None
        self.phase = "idle"
        self.fault: str | None = None
        self.state = "power-up"
        self.faults = 0
        self.feedback = np.zeros(6)
        self.sent = 0
        self.dropped = 0
        self.refused = 0
        self.responses = 0
        self._next = -math.inf
        self._last_reply = None
        self._frame = bytearray(COMMAND.size)

    def describe(self) -> str:
        return f"moog {self.addr[0]}:{self.addr[1]} (6DOF2000E, DOF mode, 60 Hz)"

    # ------------------------------------------------------------------ the driver's side
    @property
    def ready(self) -> bool:
        """Whether the machine follows commands (engaged); until then the driver holds parked."""
        return self.phase == "engaged" and self.fault is None

    @property
    def at_rest(self) -> bool:
        """Whether the machine needs no more frames from the loop: parked (idle) or faulted (latched,
        PARK is all the sink sends then). The loop runs on, feeding the machine's watchdog, until it is."""
        return self.fault is not None or (self.phase == "idle" and self.state in ("idle", "power-up"))

    def update(self, driver) -> None:
        """Read every response, advance the sink's state machine from the driver's wishes and the
        machine's state, and gate the driver (it engages only once the machine is engaged)."""
        self._receive()
        now = self.clock()
        last = self._last_reply
        if self.fault is None and last is not None and now - last > self.timeout:
            self._fail(f"no response for {now - last:.2f} s")
        if self.fault is None and self._last_reply is None and self.sent > 0 and \
                now - self._first_sent > max(self.timeout, 2.0):
            self._fail("the machine never answered")
        if self.fault is not None:
            driver.gate = False
            return
        wants = driver.state != 0 or driver.wants_to_engage
        if self.phase == "idle" and wants and self.state in ("idle", "standby"):
            self.phase, self._engage_started = "engage", now
        elif self.phase == "engage" and self.state != "engaged" and \
                now - self._engage_started > self.park_timeout:
            self._fail(f"the machine did not engage within {self.park_timeout:g} s (it reports {self.state})")
        elif self.phase == "engaged" and driver.state == 0 and not driver.wants_to_engage:
            self.phase, self._park_started = "park", now
        elif self.phase == "park" and self.state == "idle":
            self.phase = "idle"
        elif self.phase == "park" and now - self._park_started > self.park_timeout:
            self._fail(f"the machine did not park within {self.park_timeout:g} s (it reports {self.state})")
        if self.phase == "engage" and self.state == "engaged":
            self.phase = "engaged"
        driver.gate = self.phase == "engaged"

    def _fail(self, why: str) -> None:
        if self.fault is None:
            self.fault = why

    def _receive(self) -> None:
        for _ in range(16):
            try:
                data = self.sock.recv(256)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:   # ICMP: nobody at the address
                self._fail(f"the machine is not reachable ({exc.strerror or exc})")
                return
            try:
                r = decode_response(data)
            except ValueError:
                self._fail(f"an invalid response ({len(data)} bytes)")
                return
            self.responses += 1
            self._last_reply = self.clock()
            self.state, self.faults, self.feedback = r["state"], r["faults"], r["feedback"]
            if r["faults"]:
                self._fail("latched fault: " + ", ".join(r["fault_names"]))
            elif r["state"].startswith("fault"):
                self._fail(f"the machine reports {r['state']}")
            elif r["state"] in ("inhibited", "disabled") and self.phase != "closing":
                self._fail(f"the machine is {r['state']}")
            elif self.phase == "engaged" and r["state"] != "engaged":
                self._fail(f"the machine left engaged for {r['state']} unasked")

    # ------------------------------------------------------------------ the loop's side
    def send(self, seq: int, t: float, state: int, cmd: np.ndarray) -> None:
        now = self.clock()
        if now < self._next:
            return
        self._next = now + self.period if now - self._next > self.period else self._next + self.period
        pose = self.neutral
        if self.fault is not None:
            word = MCW["park"]
        elif self.phase == "idle":
            word = MCW["dof_mode"]
        elif self.phase == "engage":
            word = MCW["engage"]
        elif self.phase == "park":
            word = MCW["park"]
        else:
            word, pose = MCW["new_position"], cmd[:6]
        d = to_moog(pose, self.neutral)
        if word == MCW["new_position"] and not all(lo <= v <= hi for v, (lo, hi) in zip(d, ENVELOPE,
                                                                                            strict=True)):
            self.refused += 1
            self._fail("a command outside the machine's envelope (the guard's limits are wider than it: "
                       "size the parameter file to the machine)")
            word, d = MCW["park"], to_moog(self.neutral, self.neutral)
        self._write(word, d)

    def _write(self, word: int, d: np.ndarray) -> None:
        COMMAND.pack_into(self._frame, 0, word, *(float(v) for v in d), 0)
        try:
            self.sock.send(self._frame)
            if self.sent == 0:
                self._first_sent = self.clock()
            self.sent += 1
        except OSError:
            self.dropped += 1

    def close(self, timeout: float = 20.0) -> None:
        """Park an engaged machine (frames keep going while it does), then DISABLE."""
        if self.phase in ("engaged", "engage", "park") and self.fault is None:
            self.phase = "park"
            t0 = self.clock()
            while self.clock() - t0 < timeout:
                self._write(MCW["park"], to_moog(self.neutral, self.neutral))
                time.sleep(self.period)
                self._receive()
                if self.state == "idle" or self.fault is not None:
                    break
        self.phase = "closing"
        for _ in range(3):
            self._write(MCW["disable"], to_moog(self.neutral, self.neutral))
            time.sleep(self.period)
        self._receive()
        self.sock.close()
