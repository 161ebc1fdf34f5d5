"""--output moog against an emulator of the Moog 6DOF2000E written from its interface facts
(tests/moog_emulator.py): the axes by hand, the engage handshake, 60 Hz, every command inside the
machine's envelope, a take-off pitching the machine nose-up, park and disable at the end, an injected
fault or a silent machine stopping motion at once and named, with exit status 1."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from livetools import no_leftover_processes  # noqa: F401 (fixture)
from moog_emulator import ENVELOPE, MoogEmulator

from motionbase.live.moog import HEAVE_NEUTRAL, from_moog, to_moog

ROOT = Path(__file__).resolve().parents[1]
STEWART = ROOT / "examples" / "stewart.toml"


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def test_the_machines_axes_by_hand():
    """Each coordinate alone (docs/model.md: x forward, y left, z up; a right roll +roll, nose-up
    -pitch, nose-right -yaw) into the machine's (x forward, y right, z down, aircraft signs)."""
    n = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    for ours, want in (((0.1, 0, 0, 0, 0, 0), (0, 0, HEAVE_NEUTRAL, 0.1, 0, 0)),      # surge
                       ((0, 0.1, 0, 0, 0, 0), (0, 0, HEAVE_NEUTRAL, 0, 0, -0.1)),     # sway left
                       ((0, 0, 0.05, 0, 0, 0), (0, 0, HEAVE_NEUTRAL - 0.05, 0, 0, 0)),  # up
                       ((0, 0, 0, 0.1, 0, 0), (0.1, 0, HEAVE_NEUTRAL, 0, 0, 0)),      # right roll
                       ((0, 0, 0, 0, -0.1, 0), (0, 0.1, HEAVE_NEUTRAL, 0, 0, 0)),     # nose up
                       ((0, 0, 0, 0, 0, -0.1), (0, 0, HEAVE_NEUTRAL, 0, 0.1, 0))):    # nose right
        np.testing.assert_allclose(to_moog(n + np.array(ours), n), want, atol=1e-12)


def test_a_combined_attitude_is_the_same_rotation_and_comes_back():
    """The machine's yaw-pitch-roll (Rz Ry Rx in its axes) built by hand is our R in the machine's axes;
    the conversion goes back to the same pose."""
    rng = np.random.default_rng(3)
    n = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    F = np.diag([1.0, -1.0, -1.0])
    for _ in range(200):
        x = n + np.r_[rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.4, 0.4, 3)]
        r, p, h, s, y, lat = to_moog(x, n)
        ours = _rz(x[5]) @ _rx(x[3]) @ _ry(x[4])
        np.testing.assert_allclose(_rz(y) @ _ry(p) @ _rx(r), F @ ours @ F, atol=1e-12)
        np.testing.assert_allclose([s, lat, h], F @ (x[:3] - n[:3]) + [0, 0, HEAVE_NEUTRAL], atol=1e-12)
        np.testing.assert_allclose(from_moog(to_moog(x, n), n), x, atol=1e-12)


def _flight(tmp_path, seconds=10.0):
    from motionbase.cueing import run_jsbsim
    from motionbase.cueing.flight import write_flight_csv

    path = tmp_path / "takeoff.csv"
    write_flight_csv(path, run_jsbsim("c172_takeoff_climb_turn", rate=60, end=seconds))
    return path


def _live(tmp_path, emu, *extra, timeout=90):
    return subprocess.run([sys.executable, "-m", "motionbase", "live", "--source",
                           f"replay:{_flight(tmp_path)}", "--params", str(STEWART), "--output",
                           f"moog:127.0.0.1:{emu.port}", "--rate", "500", "--engage", "1", *extra],
                          capture_output=True, text=True, timeout=timeout)


def test_a_take_off_on_the_moog(tmp_path):
    """Engage handshake (DOF mode, then ENGAGE until the machine reports engaged, then NEW_POSITION),
    frames at 60 Hz, every command inside the envelope, the take-off's sustained acceleration pitching the
    machine nose-up, and PARK then DISABLE at the end."""
    emu = MoogEmulator(engage_s=1.5, park_s=1.0)
    try:
        p = _live(tmp_path, emu, "--duration", "9")
    finally:
        emu.close()
    assert p.returncode == 0, p.stderr
    F = emu.frames
    words = [w for _, w, _, _ in F]
    first = {w: words.index(w) for w in (170, 180, 130, 210, 220)}
    assert first[170] < first[180] < first[130] < first[210] < first[220]
    engaged_at = next(i for i, (_, _, _, s) in enumerate(F) if s == 3)
    assert all(w != 130 for w in words[:engaged_at])            # no motion before it is engaged
    assert words[-1] == 220 and set(words[-3:]) == {220}         # disabled at the end
    dt = np.diff([f[0] for f in F])
    assert 1 / 60 * 0.8 < np.median(dt) < 1 / 60 * 1.2 and len(F) / (F[-1][0] - F[0][0]) < 66
    moves = np.array([v for _, w, v, _ in F if w == 130])
    assert len(moves) > 200
    lo, hi = np.array(ENVELOPE).T
    assert np.all(moves >= lo) and np.all(moves <= hi)
    assert moves[:, 1].max() > math.radians(1.0)                 # pitch nose-up under the take-off roll
    assert "moog 127.0.0.1" in p.stderr and "FAULT" not in p.stderr


def test_the_loop_feeds_the_machine_until_it_has_parked():
    """The loop does not end when the driver has parked but when the machine has: until then PARK frames
    keep its watchdog fed (the loop used to end with the machine still engaged, so the seconds spent
    closing the log starved it: a watchdog fault after a clean run). Then DISABLE, and no fault."""
    import time

    from motionbase.live.driver import Driver
    from motionbase.live.loop import LiveLoop
    from motionbase.live.moog import MoogSink
    from motionbase.machines import machine_for
    from motionbase.machines.stewart6 import load_stewart

    m = machine_for(load_stewart(STEWART))
    # the emulator runs in this process, beside the loop: its watchdog is 1 s here, not 0.25 s, so that a
    # loaded host's stall of the test process (once seen in CI: the machine faulted, state 8) is no fault
    emu = MoogEmulator(engage_s=0.5, park_s=1.0, watchdog=1.0)
    try:
        d = Driver(m, rate=200.0, engage=0.5)

        class Level:
            def poll(self, now, driver, budget=32):
                driver.feed(math.nan, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), now)

        sink = MoogSink("127.0.0.1", emu.port, m)
        LiveLoop(d, [Level()], [sink], duration=2.0).run()
        at_end = emu.state
        time.sleep(1.5)          # a slow close: longer than the emulator's watchdog (1 s)
        sink.close()
    finally:
        emu.close()
    assert at_end == 1, f"the loop ended with the machine in state {at_end}, not idle ({emu.faults:#06x})"
    assert sink.fault is None and emu.faults == 0, (sink.fault, emu.faults)
    words = [w for _, w, _, _ in emu.frames]
    assert 130 in words and words[-1] == 220


def test_a_machine_stuck_engaging_is_a_fault_and_the_loop_ends():
    """A machine that stays in standby past ``park_timeout``: named, no motion sent, the loop ends."""
    from motionbase.live.driver import Driver
    from motionbase.live.loop import LiveLoop
    from motionbase.live.moog import MoogSink
    from motionbase.machines import machine_for
    from motionbase.machines.stewart6 import load_stewart

    m = machine_for(load_stewart(STEWART))
    emu = MoogEmulator(engage_s=100.0)
    try:
        d = Driver(m, rate=200.0, engage=0.5)

        class Level:
            def poll(self, now, driver, budget=32):
                driver.feed(math.nan, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), now)

        sink = MoogSink("127.0.0.1", emu.port, m, park_timeout=1.0)
        loop = LiveLoop(d, [Level()], [sink], duration=3.0)
        loop.run()
        sink.close()
    finally:
        emu.close()
    assert sink.fault and "did not engage within 1 s" in sink.fault and "standby" in sink.fault
    assert not any(w == 130 for _, w, _, _ in emu.frames)
    assert any("did not engage" in str(what) for _, _, what in loop.faults)


def test_an_injected_fault_stops_motion_at_once_and_is_named(tmp_path):
    """An E-stop latched mid-run: the sink sends no motion after the response that carries it, the run
    parks the driver, names the fault and exits 1."""
    import threading
    import time

    emu = MoogEmulator(engage_s=1.0)
    hit = {}

    def inject():
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 60:
            if any(w == 130 for _, w, _, _ in list(emu.frames)[-5:]):
                time.sleep(1.0)
                hit["t"] = time.perf_counter()
                emu.inject(0x8000)
                return
            time.sleep(0.05)

    th = threading.Thread(target=inject)
    th.start()
    try:
        p = _live(tmp_path, emu, "--duration", "30")
    finally:
        th.join()
        emu.close()
    assert p.returncode == 1, p.stderr
    assert "E-stop" in p.stderr and "FAULT" in p.stderr
    faulted = next(i for i, (t, _, _, s) in enumerate(emu.frames) if s == 8)
    assert not any(w == 130 for _, w, _, _ in emu.frames[faulted + 1:])


def test_a_machine_that_never_answers_is_a_fault(tmp_path):
    emu = MoogEmulator(answer=False)
    try:
        p = _live(tmp_path, emu, "--duration", "30")
    finally:
        emu.close()
    assert p.returncode == 1 and "never answered" in p.stderr, p.stderr
    assert not any(w == 130 for _, w, _, _ in emu.frames)


def test_moog_needs_a_six_axis_file(capsys):
    from motionbase.cli import main

    assert main(["live", "--source", "udp-json:5999", "--output", "moog:127.0.0.1:991"]) == 2
    assert "six-axis" in capsys.readouterr().err


pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")
