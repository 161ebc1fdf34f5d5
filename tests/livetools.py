"""What the tests of ``motionbase live`` share: free ports, a receiver of the JSON commands, and
the live driver started as a subprocess that a failed test never leaves spinning a core."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

_PROCS: list[subprocess.Popen] = []


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Receiver(threading.Thread):
    """Receives the JSON commands on ``port``: ``rows`` (the objects), ``arrived`` (their
    ``time.perf_counter`` arrival times)."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.2)
        self.rows: list[dict] = []
        self.arrived: list[float] = []
        self.stop = False
        self.start()

    def run(self) -> None:
        while not self.stop:
            try:
                data = self.sock.recv(4096)
            except TimeoutError:
                continue
            self.arrived.append(time.perf_counter())
            self.rows.append(json.loads(data))
        self.sock.close()

    def states(self) -> list[str]:
        """The states in the order they were seen, each once per stretch."""
        seen = [r["state"] for r in list(self.rows)]
        return [s for i, s in enumerate(seen) if i == 0 or s != seen[i - 1]]

    def wait_until(self, done, what: str, timeout: float = 30.0) -> None:
        """Until ``done(states)`` holds for the states seen so far (:meth:`states`). A test waits for
        what it asserts rather than a fixed time: a loaded machine may take longer from the driver's
        ready line to its first tick, or through a ramp, than the test takes to send telemetry."""
        t0 = time.perf_counter()
        while not done(self.states()):
            assert time.perf_counter() - t0 < timeout, f"{what}: not seen in {timeout:g} s ({self.states()})"
            time.sleep(0.01)

    def wait_for(self, state: str, timeout: float = 30.0) -> None:
        """Until a command in ``state`` has arrived (``parked``: the driver is ticking and sending)."""
        self.wait_until(lambda seen: state in seen, f"a {state!r} command", timeout)

    def close(self) -> None:
        self.stop = True
        self.join()


def start_live(*args: str, wait: bool = True) -> subprocess.Popen:
    """``motionbase live ARGS`` in a subprocess, after its ready line when ``wait``."""
    proc = subprocess.Popen([sys.executable, "-m", "motionbase", "live", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    _PROCS.append(proc)
    if wait:
        wait_ready(proc)
    return proc


def wait_ready(proc: subprocess.Popen, what: str = "") -> str:
    """Until the live driver ``proc`` (of :func:`start_live`) has said its ready line (60 s at most);
    what it said until then, the ready line included."""
    line, said = "", []
    t0 = time.time()
    while time.time() - t0 < 60:
        line = proc.stderr.readline()
        said.append(line)
        if "live at" in line or not line:
            break
    assert "live at" in line, what + line + proc.stderr.read()
    return "".join(said)


@pytest.fixture(autouse=True)
def no_leftover_processes():
    """A failed test never leaves a live driver spinning a core."""
    yield
    while _PROCS:
        p = _PROCS.pop()
        if p.poll() is None:
            p.kill()
            p.wait()
