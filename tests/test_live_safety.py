"""What a safety review of the live driver found (issue: nothing stops the loop but the operator), one
test per finding, each failing on the code before the fix: the guard's last fallback, exceptions and
signals, the serial line, floods, a final stop, control freshness, simulator time, NaN targets,
pass-through accelerations, memory and the streamed log, clock steps, the children's process group,
the sinks' drops, the MPC's reset."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from livetools import Receiver, free_port, no_leftover_processes, start_live  # noqa: F401 (fixture)

from motionbase.guard import OVERRIDE, Guard
from motionbase.live.control import WINDOW_S, ControlPort, sign
from motionbase.live.driver import PARKED, Driver
from motionbase.live.loop import LiveLoop
from motionbase.live.sinks import Formatter
from motionbase.live.sources import UdpSource
from motionbase.machines import machine_for
from motionbase.params import load_params

ROOT = Path(__file__).resolve().parents[1]
LIMITS = ROOT / "examples" / "limits.toml"


class FakeClock:
    """A loop clock that advances by ``step`` on every reading: the loop runs as fast as it can."""

    def __init__(self, step: float) -> None:
        self.t, self.step = 0.0, step

    def __call__(self) -> float:
        self.t += self.step
        return self.t


class Level:
    """A source feeding level flight every tick (``poll(now, driver, budget)``)."""

    def __init__(self, until: float = math.inf) -> None:
        self.until = until

    def poll(self, now, driver, budget=32):
        if now < self.until:
            driver.feed(math.nan, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), now)


class Capture:
    """A sink keeping the states and poses it was sent (``raise_at``: the tick at which it fails)."""

    def __init__(self, raise_at: int | None = None) -> None:
        self.states, self.x, self.raise_at = [], [], raise_at

    def send(self, seq, t, state, cmd):
        if self.raise_at is not None and seq == self.raise_at:
            raise RuntimeError("the sink's device went away")
        self.states.append(state)
        self.x.append(cmd[:3].copy())


def _loop(driver, sources, sinks, **kw):
    return LiveLoop(driver, sources, sinks, clock=FakeClock(driver.dt), sleep=lambda s: None, **kw)


# ---------------------------------------------------------------------------- 1. the last fallback
def test_1_a_guard_override_raises_an_alarm_and_parks():
    """An override (nothing keeps the half margin; the guard brakes at the whole box) is no longer
    silent: the driver raises one alarm and parks, every command inside the untightened limits (it used
    to keep running, the command coasting at its rate)."""
    from motionbase.workspace import build_workspace, check_motion

    params = load_params(None)
    m = machine_for(params)
    heard = []
    d = Driver(m, rate=500.0, engage=1.0, on_alarm=heard.append)
    for i in range(4000):   # engaged and running
        now = i * d.dt
        d.feed(math.nan, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), now)
        d.tick(now)
    assert d.state_name == "running"
    top = params.heave_range[1]
    d.guard._S[:3], d.guard._S[3:6] = (top - 0.006, 0.0, 0.0), (0.1, 0.0, 0.0)   # rising into the margin
    C = []
    for i in range(4000, 9000):
        now = i * d.dt
        d.feed(math.nan, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), now)
        C.append(d.tick(now)[:9].copy())
    C = np.array(C)
    assert d.guard.counts[OVERRIDE] > 0 and len(heard) == 1 and "override" in heard[0]
    assert d.state == PARKED and d.hold
    np.testing.assert_allclose(C[-1, :3], m.park, atol=1e-9)
    assert check_motion(build_workspace(params), C[:, :3], C[:, 3:6], C[:, 6:9])[0] == []


# ---------------------------------------------------------------------------- 2. exceptions, signals
def test_2_an_exception_in_a_sink_parks_the_machine_and_is_reported():
    """A sink that raises mid-run (a device gone): the loop takes it out, parks the machine on the other
    sinks, ends, and says where and what (the loop used to end at once, unparked)."""
    m = machine_for(load_params(None))
    d = Driver(m, rate=500.0, engage=1.0)
    good, bad = Capture(), Capture(raise_at=3000)
    loop = _loop(d, [Level()], [bad, good])
    loop.run()
    assert loop.faults and "sink" in loop.faults[0][1] and "went away" in loop.faults[0][2]
    names = [d_ for _, d_ in d.transitions]
    assert "running" in names and names[-1] == "parked" and good.states[-1] == PARKED
    np.testing.assert_allclose(good.x[-1], m.park, atol=1e-9)
    assert any("FAULT" in line and "went away" in line for line in loop.summary())


def test_2_an_exception_in_the_cueing_parks_the_machine():
    m = machine_for(load_params(None))
    d = Driver(m, rate=500.0, engage=1.0)
    real = d.cueing.step
    calls = []

    def broken(f, w, dt):
        calls.append(1)
        if len(calls) == 400:
            raise FloatingPointError("the cueing blew up")
        return real(f, w, dt)

    d.cueing.step = broken
    out = Capture()
    loop = _loop(d, [Level()], [out])
    loop.run()
    assert "the cueing blew up" in loop.faults[0][2] and not loop.stopped_sending
    assert out.states[-1] == PARKED and [s for _, s in d.transitions][-1] == "parked"


def test_2_sequence_numbers_past_32_bits_never_raise_nor_end_a_child():
    from motionbase.live.children import PACKET, _ChildSink

    m = machine_for(load_params(None))
    fmt = Formatter(m, "binary")
    cmd = np.zeros(18)
    for seq in (2 ** 32 - 2, 2 ** 32 - 1, 2 ** 32, 2 ** 40):
        data = fmt.format(seq, seq / 500.0, 2, cmd)
        assert int.from_bytes(data[:4], "little") != 0xFFFFFFFF
    assert json.loads(Formatter(m, "json").format(2 ** 40, 1.0, 2, cmd))["seq"] == 2 ** 40
    sink = _ChildSink.__new__(_ChildSink)   # the packing alone, without a child process
    sink.every, sink.n_dof, sink._vals, sink.dropped = 1, 3, np.zeros(18), 0
    sink._buf = bytearray(PACKET.size)

    class Sock:
        def send(self, b):
            self.last = bytes(b)

    sink.sock = Sock()
    sink.send(0xFFFFFFFF, 1.0, 2, cmd)
    assert PACKET.unpack(sink.sock.last)[0] != 0xFFFFFFFF


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGTSTP])
def test_2_sighup_and_sigtstp_park_and_stop(sig):
    """A terminal gone (SIGHUP) or Ctrl-Z (SIGTSTP) parks the machine and ends the run, as SIGTERM does
    (SIGHUP used to kill the process outright; SIGTSTP froze it wherever the machine was)."""
    src, out = free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:{src}", "--output", f"udp:127.0.0.1:{out}", "--engage", "0.5")
    rx.wait_for("parked")
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0 = time.perf_counter()
    k = 0
    while "running" not in rx.states() and time.perf_counter() - t0 < 30:
        s.sendto(json.dumps({"t": k / 60, "fx": 0.5, "fy": 0, "fz": -9.81, "p": 0, "q": 0, "r": 0}).encode(),
                 ("127.0.0.1", src))
        k += 1
        time.sleep(1 / 60)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    rx.close()
    assert proc.returncode == 0, err
    assert rx.states()[-2:] == ["parking", "parked"]


def test_2_a_dead_stderr_does_not_stop_the_loop(tmp_path):
    """stderr closed under the loop (a dead ssh session): the control port's refusals and the summary
    cannot raise; the machine parks and the run ends on a signed stop (the refusal's print used to
    raise BrokenPipeError out of the loop)."""
    key = tmp_path / "key"
    key.write_text("0123456789abcdef0123456789abcdef\n")
    key.chmod(0o600)
    src, out, ctl = free_port(), free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:{src}", "--output", f"udp:127.0.0.1:{out}", "--engage", "0.5",
                      "--control", f"127.0.0.1:{ctl}", "--control-key", str(key))
    rx.wait_for("parked")
    proc.stderr.close()   # the reader of stderr is gone: every later print hits a broken pipe
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for _ in range(5):
        c.sendto(b"not json", ("127.0.0.1", ctl))   # refused, and printed: the print fails
    time.sleep(0.5)
    seen = len(rx.rows)
    time.sleep(0.5)
    assert len(rx.rows) > seen + 100                    # still ticking
    c.sendto(sign(key.read_bytes().strip(), "stop", time.time_ns(), ctl), ("127.0.0.1", ctl))
    proc.wait(30)
    rx.close()
    assert rx.states()[-1] == "parked"


# ---------------------------------------------------------------------------- 3. the serial line
@pytest.mark.realtime
def test_3_a_slow_serial_line_gets_whole_frames_and_never_blocks():
    """A pseudo-terminal read at 11.5 kB/s (115,200 baud) while the loop writes 178-byte frames at
    500 Hz: every line the other end reads is a whole JSON frame, frames that find the line busy are
    dropped whole and counted, and no send blocks (frames used to be cut, and a full line spun send for
    good); with nobody reading, sends still return."""
    import pty
    import threading

    from motionbase.live.sinks import SerialSink

    master, slave = pty.openpty()
    import tty

    tty.setraw(master)
    tty.setraw(slave)
    m = machine_for(load_params(None))
    sink = SerialSink(os.ttyname(slave), 115200, Formatter(m, "json"))
    got = bytearray()
    stop = threading.Event()

    def reader():
        while not stop.is_set():
            try:
                got.extend(os.read(master, 64))
            except OSError:
                return
            time.sleep(64 / 11520)   # 115,200 baud

    th = threading.Thread(target=reader, daemon=True)
    th.start()
    cmd = np.zeros(18)
    cmd[:3] = m.neutral
    longest = 0.0
    for seq in range(1000):
        t0 = time.perf_counter()
        sink.send(seq, seq / 500, 2, cmd)
        longest = max(longest, time.perf_counter() - t0)
        time.sleep(0.002)
    stop.set()
    th.join()
    lines = bytes(got).split(b"\n")[:-1]
    assert len(lines) > 20 and all(json.loads(line)["state"] == "running" for line in lines)
    assert sink.dropped > 500 and sink.dropped + sink.sent == 1000
    nobody = SerialSink(os.ttyname(slave), 115200, Formatter(m, "json"))
    t0 = time.perf_counter()
    for seq in range(3000):   # nobody reads at all: the buffer fills, then every frame is dropped
        nobody.send(seq, seq / 500, 2, cmd)
    assert time.perf_counter() - t0 < 10 and nobody.dropped > 2000
    assert longest < 0.05


# ---------------------------------------------------------------------------- 4. floods
def test_4_polling_is_bounded_per_tick():
    """256 garbage datagrams queued: one poll takes the budget (32) and leaves the rest for the next
    ticks (a poll used to read until the socket was empty, three 2 ms ticks' worth)."""
    src = UdpSource("udp-json", "127.0.0.1", 0)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for _ in range(256):
        s.sendto(b"garbage", src.address)
    time.sleep(0.2)
    d = Driver(machine_for(load_params(None)), rate=500.0)
    src.poll(0.0, d, 32)
    assert sum(d.drops.values()) == 32
    for _ in range(7):
        src.poll(0.0, d, 32)
    assert sum(d.drops.values()) == 256
    src.close()


def test_4_a_control_flood_with_an_unread_stderr_does_not_hold_the_loop():
    """5,000 garbage datagrams on the control port of a live driver whose stderr nobody reads (a pipe,
    64 KiB): the commands keep coming at the loop's rate. Each refusal used to be a line the loop wrote
    itself; once the pipe was full the loop stopped on the write (9.8 s in scripts/flood.py)."""
    src, ctl, out = free_port(), free_port(), free_port()
    rx = Receiver(out)
    start_live("--source", f"udp-json:{src}", "--control", f"127.0.0.1:{ctl}", "--rate", "500",
               "--output", f"udp:127.0.0.1:{out}")
    rx.wait_for("parked")
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for i in range(5000):
        s.sendto(b"x" * 100, ("127.0.0.1", ctl))
        if i % 100 == 99:
            time.sleep(0.01)   # within what the loop reads (32 a tick), so that it refuses them all
    n0, t0 = len(rx.rows), time.time()
    while len(rx.rows) - n0 < 1000 and time.time() - t0 < 20:
        time.sleep(0.1)
    n1 = len(rx.rows)
    rx.close()
    assert n1 - n0 >= 1000, f"{n1 - n0} commands in the 20 s after the flood (500 Hz: two seconds' worth)"


# ---------------------------------------------------------------------------- 5. a stop is final
def test_5_an_engage_after_a_stop_does_not_re_engage():
    m = machine_for(load_params(None))
    d = Driver(m, rate=500.0, engage=1.0)
    for i in range(3000):
        d.feed(math.nan, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), i * d.dt)
        d.tick(i * d.dt)
        if i == 1500:
            d.request("stop")   # SIGINT
        if i == 1600:
            d.request("engage")   # an operator's engage: refused, the stop stands
    assert d.finished and d.state == PARKED


# ---------------------------------------------------------------------------- 6. control freshness
def test_6_control_nonces_are_the_senders_clock_within_a_window():
    """A datagram recorded in an earlier run is stale; one from the future is refused and locks nothing
    out; one signed for another port is refused (the nonce used to start at -1 each run, so any
    recorded datagram passed, and one far-future nonce locked out every later command)."""
    key = b"0123456789abcdef0123456789abcdef"
    now = [time.time_ns()]
    port = ControlPort("127.0.0.1", 0, key, clock_ns=lambda: now[0])
    p = port.address[1]
    d = Driver(machine_for(load_params(None)), rate=500.0)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def send(data):
        s.sendto(data, port.address)
        time.sleep(0.05)
        port.poll(0.0, d)

    send(sign(key, "park", now[0] - int(3600e9), p))              # recorded an hour ago
    send(sign(key, "park", now[0] + int(3600e9), p))              # an hour ahead
    send(sign(key, "park", now[0], p + 1))                        # for another port
    assert not d.hold
    send(sign(key, "park", now[0] + int(0.5 * WINDOW_S * 1e9), p))   # a fast clock within the window
    assert d.hold
    send(sign(key, "engage", now[0] + int(0.5 * WINDOW_S * 1e9), p))  # the same nonce again
    assert d.hold
    now[0] += int(2 * WINDOW_S * 1e9)
    send(sign(key, "engage", now[0], p))                          # later, fresh: accepted
    assert not d.hold
    assert port.refused == {"stale nonce": 1, "nonce from the future": 1, "bad mac": 1, "replayed nonce": 1}
    port.close()


# ---------------------------------------------------------------------------- 7. simulator time
def test_7_one_bogus_simulator_time_does_not_blind_the_driver():
    """t = 1e9 once, then good packets: only the bogus one is dropped (the good ones used to be 'out of
    order' until the timeout); JSON "t": NaN is dropped as non-finite."""
    from motionbase.live.telemetry import PacketError, decode_json

    d = Driver(machine_for(load_params(None)), rate=500.0)
    f, w = (0.0, 0.0, -9.81), (0.0, 0.0, 0.0)
    took = [d.feed(k / 60, f, w, k / 60) for k in range(30)]
    took.append(d.feed(1e9, f, w, 0.5))
    took += [d.feed(k / 60, f, w, k / 60) for k in range(31, 80)]
    assert took.count(False) == 1 and d.drops == {"time jump": 1}
    with pytest.raises(PacketError) as e:
        decode_json(b'{"t": NaN, "fx": 0, "fy": 0, "fz": -9.81, "p": 0, "q": 0, "r": 0}')
    assert e.value.reason == "non-finite"


# ---------------------------------------------------------------------------- 9. pass-through
def test_9_pass_through_keeps_the_acceleration_box():
    """A consistent target whose acceleration builds up in 4 m/s^2 steps to 20 m/s^2: the commands'
    accelerations (written and from the poses) stay inside acceleration_max (it used to pass bit for
    bit, the box being 5 m/s^2)."""
    m = machine_for(load_params(None))
    dt = 0.002
    g = Guard(m, dt)
    g.reset(m.neutral)
    x, v, a = m.neutral.copy(), np.zeros(3), np.zeros(3)
    X, A = [], []
    for k in range(200):
        a_new = np.array([min(20.0, 4.0 * (k // 10 + 1)) * (1 if (k // 50) % 2 == 0 else -1), 0.0, 0.0])
        x = x + v * dt + (2 * a + a_new) * dt * dt / 6
        v = v + (a + a_new) * dt / 2
        a = a_new
        out = g.step(np.r_[x, v, a])
        X.append(out[:3].copy())
        A.append(out[6:9].copy())
    A, X = np.array(A), np.array(X)
    assert np.abs(A).max(0)[0] <= m.acceleration_max[0]
    assert np.abs(np.diff(X[:, 0], 2)).max() / dt ** 2 <= m.acceleration_max[0] * (1 + 1e-9)


# ---------------------------------------------------------------------------- 10. memory and the log
def test_10_memory_stays_flat_and_the_log_is_streamed(tmp_path):
    """100,000 ticks (200 s at 500 Hz, run at about ten times real time) with a CSV log: the resident
    memory grows by less than 20 MB after the first 20,000 ticks (the log used to live in memory, 224 B
    a tick, copied again at exit), and the file holds every tick."""
    import resource

    m = machine_for(load_params(LIMITS))
    d = Driver(m, rate=500.0, engage=1.0)
    log = tmp_path / "l.csv"
    rss = []

    class Probe(Level):
        def poll(self, now, driver, budget=32):
            super().poll(now, driver, budget)
            time.sleep(1e-4)   # ten times real time at most: the writer gets a second's rows in 0.1 s
            while len(loop.logger._pending) > 2 * loop.logger._buf.nbytes:
                time.sleep(1e-3)   # and no faster than it writes them (on a loaded host, slower)
                loop.logger._flush()
            if driver.ticks in (20_000, 99_000):
                rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)

    loop = LiveLoop(d, [Probe()], [], duration=200.0, clock=FakeClock(d.dt), sleep=lambda s: None, log=log)
    loop.run()
    assert rss[1] - rss[0] < 20, rss
    with open(log) as fh:
        n = sum(1 for _ in fh) - 1
    assert n == loop.stats.ticks and loop.logger.stats.lost == 0
    from motionbase.cueing.mpc import SOLVE_TIMES_KEPT, MPCCueing

    assert MPCCueing(load_params(LIMITS)).solve_times.maxlen == SOLVE_TIMES_KEPT


def test_10_the_log_survives_sigkill(tmp_path, monkeypatch):
    """SIGKILL mid-run: the CSV on disk holds every tick sent up to the last second, each line whole and
    the same as the command sent (the log used to be written at exit only: nothing on disk)."""
    log = tmp_path / "l.csv"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    src, out = free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:{src}", "--log", str(log), "--rate", "500", "--output",
                      f"udp:127.0.0.1:{out}")
    rx.wait_for("parked")
    t0 = time.time()   # about 4 s of commands (longer on a loaded host: the count is what is asserted)
    while len(rx.rows) < 2000 and time.time() - t0 < 40:
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    sent = len(rx.rows)
    t0 = time.time()
    while time.time() - t0 < 20 and len(log.read_text().splitlines()) - 1 < sent - 500:
        time.sleep(0.2)   # the writer drains the pipe
    rx.close()
    lines = log.read_text().splitlines()
    assert sent > 1000 and sent - 500 <= len(lines) - 1 <= sent
    cols = lines[0].split(",")
    assert all(len(line.split(",")) == len(cols) for line in lines[1:])
    k = cols.index("h")
    assert [float(line.split(",")[k]) for line in lines[1:]] == [r["h"] for r in rx.rows[:len(lines) - 1]]
    assert not list(tmp.glob("motionbase-log-*")), "the writer's temporary parameter file outlived the run"


def test_10_a_run_killed_at_once_leaves_the_csv_and_its_header(tmp_path):
    """SIGKILL at the first command (before the writer process has started on a loaded host): the file
    is there with its header (seen on CI: no file at all, the writer took seconds to start)."""
    log = tmp_path / "l.csv"
    src, out = free_port(), free_port()
    rx = Receiver(out)
    proc = start_live("--source", f"udp-json:{src}", "--log", str(log), "--rate", "500", "--output",
                      f"udp:127.0.0.1:{out}")
    rx.wait_for("parked")
    proc.kill()
    proc.wait()
    rx.close()
    from motionbase.live.log import log_columns
    from motionbase.params import Parameters

    assert log.read_text().splitlines()[0].split(",") == list(log_columns(machine_for(Parameters())))


# ---------------------------------------------------------------------------- 11. the rest
def test_11_a_wall_clock_step_does_not_make_packets_stale(monkeypatch):
    """The kernel stamps packets with the wall clock: a step of it (NTP) between the loop's start and a
    packet no longer makes every packet look seconds old or from the future."""
    from motionbase.live import sources

    clock = sources._Clock()
    wall = time.time()
    monkeypatch.setattr(sources.time, "time", lambda: wall - 30.0)   # the wall clock stepped back 30 s
    stamp = wall - 30.0 - 0.001                                      # a packet 1 ms old, in the new time
    now = time.perf_counter()
    arrived = clock.to_local(int(stamp), int((stamp % 1) * 1e9))
    assert now - 0.01 < arrived <= time.perf_counter()


def test_11_ctrl_c_at_the_terminal_parks_the_virtual_machine_too(tmp_path):
    """SIGINT to the whole process group (a Ctrl-C at the terminal): the sim child is in a session of its
    own, so it follows the park and writes its log (it used to die with the loop, the park unsimulated
    and --sim-log lost)."""
    flight = tmp_path / "f.csv"
    flight.write_text("t,fx,fy,fz,p,q,r\n" + "".join(f"{k / 60},0.5,0,-9.81,0,0,0\n" for k in range(1200)))
    simlog = tmp_path / "sim.csv"
    proc = subprocess.Popen([sys.executable, "-m", "motionbase", "live", "--source", f"replay:{flight}",
                             "--output", "sim", "--sim-log", str(simlog), "--engage", "0.5"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        t0 = time.time()
        line = ""
        while "live at" not in line and time.time() - t0 < 120:
            line = proc.stderr.readline()
        time.sleep(3.0)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "sim: hydraulic legs under computed torque followed" in err
    L = np.genfromtxt(simlog, delimiter=",", names=True)
    assert (L["state"] == 4).any() and L["state"][-1] == 0   # it saw the park, to the end


def test_11_the_sinks_drops_are_reported():
    m = machine_for(load_params(None))
    d = Driver(m, rate=500.0, engage=1.0)

    class Dropping(Capture):
        dropped = 0

        def send(self, seq, t, state, cmd):
            self.dropped += seq % 2
            super().send(seq, t, state, cmd)

        def describe(self):
            return "a flaky line"

    loop = _loop(d, [Level(until=1.0)], [Dropping()], duration=2.0)
    loop.run()
    assert any(line.startswith("sinks: a flaky line") and "frames dropped" in line for line in loop.summary())


def test_11_the_mpc_reset_settles_for_its_input():
    """reset(f, omega) settles the input smoothing and the perception for the given input (it used to
    ignore its arguments): a sustained surge given at reset is no onset."""
    from motionbase.cueing.mpc import MPCCueing

    mpc = MPCCueing(load_params(LIMITS), dt=0.01)
    f = np.array([2.0, 0.0, -9.81])
    mpc.reset(f, np.zeros(3))
    assert np.allclose(mpc._zin[:3], f) and np.abs(mpc.xi).max() > 0
    mpc.reset()
    assert np.abs(mpc.xi).max() == 0 and np.allclose(mpc._zin[:3], [0.0, 0.0, -9.81])
