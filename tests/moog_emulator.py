"""A Moog 6DOF2000E emulator for the tests, written from the interface facts (the project's notes on the
machine), not from the sink: a UDP peer on loopback with the machine's state machine, its watchdog,
its envelope and fault injection.

- power-up -> idle after ``boot`` s; DOF_MODE sets the command mode bits (0x20);
- ENGAGE from idle or standby: standby while it rises for ``engage_s``, then engaged at its neutral;
- NEW_POSITION while engaged: the platform follows the command (feedback = command);
- PARK while engaged (or engaging): parking for ``park_s``, then idle;
- DISABLE: disabled;
- a command while engaged outside the envelope: the command range error (0x0200), fault 1;
- no frame for ``watchdog`` s while engaged or engaging: the watchdog fault (0x0080), fault 1;
- ``inject(bits)`` latches faults at once (fault 1); a frame of the wrong size latches 0x0100.

Every command frame is answered by one 40-byte response; ``frames`` keeps ``(arrival, MCW, the six
values, the state then)`` of every frame.
"""

from __future__ import annotations

import socket
import struct
import threading
import time

CMD = struct.Struct(">I6fI")
RSP = struct.Struct(">III6fI")
IDLE, STANDBY, ENGAGED, PARKING, FAULT1, DISABLED = 1, 2, 3, 7, 8, 11
ENVELOPE = ((-0.506, 0.506), (-0.576, 0.576), (-0.4572, 0.0), (-0.381, 0.381), (-0.506, 0.506),
            (-0.381, 0.381))
NEUTRAL = (0.0, 0.0, -0.2286, 0.0, 0.0, 0.0)
SETTLED = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class MoogEmulator(threading.Thread):
    def __init__(self, boot: float = 0.2, engage_s: float = 1.5, park_s: float = 1.0, watchdog: float = 0.25,
                 answer: bool = True) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.02)
        self.port = self.sock.getsockname()[1]
        self.boot, self.engage_s, self.park_s, self.watchdog = boot, engage_s, park_s, watchdog
        self.answer = answer
        self.t0 = time.perf_counter()
        self.state = 0
        self.mode = 0
        self.faults = 0
        self.pose = list(SETTLED)
        self.frames: list = []
        self._since = self.t0
        self._last = None
        self._inject = 0
        self.stop = False
        self.start()

    def inject(self, bits: int) -> None:
        self._inject |= bits

    def _advance(self, now: float) -> None:
        if self.state == 0 and now - self.t0 >= self.boot:
            self.state = IDLE
        if self._inject:
            self.faults |= self._inject
            self._inject = 0
            self.state = FAULT1
        if self.state in (STANDBY, ENGAGED) and self._last is not None and now - self._last > self.watchdog:
            self.faults |= 0x0080
            self.state = FAULT1
        if self.state == STANDBY and now - self._since >= self.engage_s:
            self.state, self.pose = ENGAGED, list(NEUTRAL)
        if self.state == PARKING and now - self._since >= self.park_s:
            self.state, self.pose = IDLE, list(SETTLED)

    def run(self) -> None:
        while not self.stop:
            try:
                data, addr = self.sock.recvfrom(256)
            except TimeoutError:
                self._advance(time.perf_counter())
                continue
            now = time.perf_counter()
            self._advance(now)
            if len(data) != CMD.size:
                self.faults |= 0x0100
                self.state = FAULT1
                mcw, vals = None, None
            else:
                mcw, *vals, _ = CMD.unpack(data)
                self._last = now
                self._command(mcw, vals, now)
            self.frames.append((now, mcw, vals, self.state))
            if self.answer:
                self.sock.sendto(RSP.pack(self.faults, 0x01 if self.state == IDLE else 0x40,
                                          self.state | self.mode, *self.pose, 0), addr)
        self.sock.close()

    def _command(self, mcw: int, vals, now: float) -> None:
        if self.state == FAULT1 or self.state == DISABLED:
            if mcw == 220:
                self.state = DISABLED
            return
        if mcw == 170:
            self.mode = 0x20
        elif mcw == 180 and self.state in (IDLE, STANDBY):
            if self.state == IDLE:
                self.state, self._since = STANDBY, now
        elif mcw == 130 and self.state == ENGAGED:
            if all(lo <= v <= hi for v, (lo, hi) in zip(vals, ENVELOPE, strict=True)):
                self.pose = list(vals)
            else:
                self.faults |= 0x0200
                self.state = FAULT1
        elif mcw == 210 and self.state in (ENGAGED, STANDBY):
            self.state, self._since = PARKING, now
        elif mcw == 220:
            self.state = DISABLED

    def close(self) -> None:
        self.stop = True
        self.join()
