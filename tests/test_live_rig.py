"""A rig builder's first hour with ``motionbase live`` (motionbase.live.axis_test, motionbase.live.status,
the warm start in motionbase.cli.live): the axis test moves one degree of freedom or one leg alone,
judged from the commands sent (the log is what was sent); the status line comes every second; the
no-packet and wrong-protocol warnings fire; a cold start compiles before the port opens and does not
stall at the first packet."""

from __future__ import annotations

import csv
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from livetools import free_port

ROOT = Path(__file__).resolve().parents[1]
STEWART = ROOT / "examples" / "stewart.toml"


def _live(*args, env=None, timeout=180):
    return subprocess.run([sys.executable, "-m", "motionbase", "live", *args], capture_output=True,
                          text=True, timeout=timeout, env=env)


def _log(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    return {name: np.array([r[k] for r in rows[1:]], dtype=object if name in ("state", "guard") else float)
            for k, name in enumerate(rows[0])}


def test_axis_test_rolls_the_stewart_platform_and_nothing_else(tmp_path):
    """--test roll:0.05:0.5: once engaged and past the first period's rise, the commanded roll is the
    0.05 rad sine at 0.5 Hz (a fit to it within 1 %), every other degree of freedom at neutral within
    1 mm / 1 mrad while running."""
    log = tmp_path / "log.csv"
    p = _live("--test", "roll:0.05:0.5", "--params", str(STEWART), "--duration", "8", "--engage", "1",
              "--log", str(log), "--quiet")
    assert p.returncode == 0, p.stderr
    assert "axis test: roll 0.05 rad at 0.5 Hz" in p.stderr
    L = _log(log)
    run = L["state"] == "running"
    t = L["t"][run]
    assert t.size > 500 * 5
    t0 = t[0]
    late = run & (L["t"] > t0 + 2.0 + 0.1)
    tt = L["t"][late] - t0
    roll = L["roll"][late]
    a, b = np.linalg.lstsq(np.column_stack([np.sin(np.pi * tt), np.cos(np.pi * tt)]), roll, rcond=None)[0]
    fit = a * np.sin(np.pi * tt) + b * np.cos(np.pi * tt)
    assert abs(np.hypot(a, b) - 0.05) < 0.0005 and np.abs(roll - fit).max() < 0.0005
    from motionbase.machines import load_machine_params, machine_for

    neutral = machine_for(load_machine_params(STEWART)).neutral
    for j, name in enumerate(("surge", "sway", "heave", "roll", "pitch", "yaw")):
        if name != "roll":
            assert np.abs(L[name][run] - neutral[j]).max() < 1e-3, name


def test_axis_test_moves_one_leg_alone(tmp_path):
    """--test leg3:0.01:0.5: leg 3 swings by 10 mm about its neutral length while running, the other five
    legs stay within 0.05 mm of theirs."""
    log = tmp_path / "log.csv"
    p = _live("--test", "leg3:0.01:0.5", "--params", str(STEWART), "--duration", "7", "--engage", "1",
              "--log", str(log), "--quiet")
    assert p.returncode == 0, p.stderr
    L = _log(log)
    run = L["state"] == "running"
    q = np.stack([L[f"q{i}"][run] for i in range(1, 7)], 1)
    q0 = q[0]
    swing = q[:, 2] - q0[2]
    assert 0.0095 < swing.max() < 0.0102 and -0.0102 < swing.min() < -0.0095
    others = np.delete(q - q0, 2, axis=1)
    assert np.abs(others).max() < 5e-5


def test_axis_test_mistakes_are_refused_in_one_line():
    for argv, why in ((["--test", "yawn"], "did you mean yaw"), (["--test", "roll:2"], "smaller amplitude"),
                      (["--test", "leg9"], "neither a degree of freedom"),
                      (["--test", "roll:0.01:20"], "frequency"),
                      (["--test", "roll", "--source", "forza:5300"], "not both"), ([], "give --source")):
        p = _live(*argv, "--params", str(STEWART), timeout=60)
        assert p.returncode == 2 and why in p.stderr and len(p.stderr.strip().splitlines()) == 1, \
            (argv, p.stderr)


def test_status_every_second_and_the_no_packet_warning():
    """No sender at all: a status line at least once a second while running, and after 5 s the warning
    that no packet came (with the port it listens on)."""
    port = free_port()
    p = _live("--source", f"udp-json:127.0.0.1:{port}", "--duration", "7.5", timeout=120)
    assert p.returncode == 0, p.stderr
    lines = [x for x in p.stderr.splitlines() if "status " in x]
    assert len(lines) >= 7, p.stderr
    assert f"no packet taken for 5 s from udp-json on udp 127.0.0.1:{port}" in p.stderr, p.stderr


def test_the_wrong_protocol_is_named():
    """F1 datagrams sent to a Forza listener: dropped for their size, and the warning names F1."""
    from motionbase.live.sources import f1

    port = free_port()
    stop = threading.Event()

    def send():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        k = 0
        while not stop.is_set():
            s.sendto(f1.encode(k / 60, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), k + 1), ("127.0.0.1", port))
            k += 1
            time.sleep(1 / 60)
        s.close()

    th = threading.Thread(target=send, daemon=True)
    th.start()
    try:
        p = _live("--source", f"forza:127.0.0.1:{port}", "--duration", "4", "--quiet", timeout=120)
    finally:
        stop.set()
        th.join(2)
    assert p.returncode == 0, p.stderr
    assert f"look like f1's: --source f1:{port}?" in p.stderr, p.stderr
    assert "status " not in p.stderr   # --quiet


@pytest.mark.slow
def test_a_cold_start_compiles_before_the_port_opens_and_never_stalls(tmp_path):
    """An empty compile cache (NUMBA_CACHE_DIR): the compiling line first, the port opened after it (a
    sender started at once loses nothing it sends after the ready line), and nothing compiled in the
    loop when the first packets arrive: the loop's own work per tick (the summary's figure, timed inside
    each tick) stays below the 0.1 s output watchdog docs/live.md recommends. A compile in the loop took
    575 ms there. The interval between two commands is not asserted: on a loaded 2-core host the
    scheduler alone has given 10 ms and once 101 ms (CI) with every tick's work under 0.4 ms, a fact of
    the host, not of the code under test."""
    import re

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "motionbase", "live", "--source",
                             f"udp-json:127.0.0.1:{port}", "--duration", "6", "--engage", "1"],
                            stderr=subprocess.PIPE, text=True, env=env)
    lines = []
    t0 = time.time()
    while time.time() - t0 < 300:
        line = proc.stderr.readline()
        lines.append(line)
        if "live at" in line or not line:
            break
    assert any("preparing the live path" in x for x in lines[:-1]), lines
    assert "live at" in lines[-1], lines
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for k in range(200):
        s.sendto(b'{"t": %f, "fx": 0, "fy": 0.5, "fz": -9.81, "p": 0, "q": 0, "r": 0}' % (k / 100),
                 ("127.0.0.1", port))
        time.sleep(0.01)
    s.close()
    rest = proc.stderr.read()
    assert proc.wait(60) == 0, rest
    assert re.search(r"largest interval ([\d.]+) ms", rest), rest   # the summary gives it
    work = float(re.search(r"work per tick p50 \d+ / p99 \d+ / max (\d+) us", rest).group(1))
    assert work < 100e3, rest
    assert "200 packets received, 200 taken" in rest, rest


def test_a_sigterm_before_the_loop_ends_the_run_and_its_children_without_a_traceback():
    """SIGTERM while the virtual machine's process starts (the parent waiting for its ready line, before
    the loop): exit 130 as Ctrl-C, one line at most, no traceback from either process, the child gone.
    (Before, the child's BrokenPipeError traceback came out.)"""
    proc = subprocess.Popen([sys.executable, "-m", "motionbase", "live", "--test", "roll", "--params",
                             str(STEWART), "--output", "sim", "--duration", "30"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    child = None
    t0 = time.time()
    try:
        while child is None and time.time() - t0 < 120 and proc.poll() is None:
            for pid in os.listdir("/proc"):
                if not pid.isdigit():
                    continue
                try:
                    cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                    ppid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
                except (OSError, ValueError, IndexError):
                    continue
                if ppid == proc.pid and b"motionbase.live.children" in cmd:
                    child = int(pid)
            time.sleep(0.005)
        assert child is not None, "the sim process never started"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert "live at" not in err, err                     # the loop had not started
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    time.sleep(1.0)
    assert not Path(f"/proc/{child}").exists() or "Z" in Path(f"/proc/{child}/stat").read_text().split()[2]


@pytest.mark.parametrize("params, speed, force", [
    (STEWART, 0.3, -9000.0),                           # speed_max 0.6 m/s; force_range -12 / 15 kN
    (ROOT / "examples" / "rotary.toml", 3.0, 150.0)])  # speed_max 6 rad/s; torque_range -200 / 200 N m
def test_the_status_line_gives_the_speed_and_force_limits_used(params, speed, force):
    """Besides the stroke, each status line gives the largest share of the leg-speed and force (a crank's
    torque) limits over its second, by hand: half the file's speed_max on one leg, three quarters of
    its pull or push on another, then nothing."""
    from collections import Counter
    from types import SimpleNamespace

    from motionbase.guard import CODE_NAMES
    from motionbase.live.status import Status
    from motionbase.machines import load_machine_params, machine_for

    m = machine_for(load_machine_params(params))
    lines = []
    driver = SimpleNamespace(machine=m, accepted=0, drops=Counter(), state=2,
                             guard=SimpleNamespace(counts=np.zeros(len(CODE_NAMES))))
    status = Status(lines.append, driver, [])
    n, legs = m.n_dof, m.n_legs
    cmd = np.zeros(3 * n + 3 * legs)
    cmd[3 * n:3 * n + legs] = 0.5 * (m.stroke[0] + m.stroke[1])
    cmd[3 * n + legs + 1] = -speed
    cmd[3 * n + 2 * legs + 3] = force
    for k in range(11):
        status.tick(k * 0.1, cmd)
    cmd[3 * n + legs:] = 0.0
    for k in range(11, 21):
        status.tick(k * 0.1, cmd)
    assert len(lines) == 2, lines
    assert lines[0].endswith("speed 50% of speed_max, force 75% of its range"), lines[0]
    assert lines[1].endswith("speed 0% of speed_max, force 0% of its range"), lines[1]


def test_the_live_viewer_listens_where_view_host_says():
    """``live --view --view-host 127.0.0.2`` (another loopback address): the viewer's server is there, as
    ``view --view-host``; without ``--view`` the option is refused in one line, exit 2."""
    p = _live("--test", "roll", "--params", str(STEWART), "--view", "--view-host", "127.0.0.2",
              "--duration", "3", "--engage", "1", "--quiet")
    assert p.returncode == 0, p.stderr
    assert "viewer at http://127.0.0.2:" in p.stderr
    p = _live("--test", "roll", "--view-host", "0.0.0.0", "--duration", "1")
    assert p.returncode == 2 and p.stderr.strip() == "motionbase: error: --view-host needs --view"
