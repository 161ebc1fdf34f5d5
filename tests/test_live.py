"""The live driver: packets against JSBSim's own UDP output, the guard against every limit under
hostile targets (checked by the workspace's independent motion check), the supervisor's states,
hostile packets, signals, the formats by hand, a serial line on a pseudo-terminal, and JSBSim
driving ``motionbase live`` end to end over UDP."""

import json
import math
import os
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from livetools import Receiver, free_port, no_leftover_processes, start_live  # noqa: F401 (fixture)

from motionbase.cueing import MotionCueing
from motionbase.live.driver import Driver
from motionbase.live.sinks import Formatter, SinkError
from motionbase.live.telemetry import (
    FGNETFDM_SIZE,
    PacketError,
    decode_fgnetfdm,
    decode_json,
    decode_xplane,
    encode_fgnetfdm,
    encode_xplane,
)
from motionbase.machines import machine_for
from motionbase.params import load_params
from motionbase.workspace import build_workspace, check_motion

ROOT = Path(__file__).resolve().parents[1]
LIMITS = ROOT / "examples" / "limits.toml"


def _check_commands(params, x, dx, ddx):
    """Every limit of the parameters along the commands, by the workspace's own motion check
    (numpy IK for the leg rates, the batch force kernel): no violation."""
    violations, _ = check_motion(build_workspace(params), x, dx, ddx)
    assert not violations, [v.name for v in violations]


# ---------------------------------------------------------------------------- packets
def test_fgnetfdm_against_jsbsim_udp_output(tmp_path):
    """JSBSim's own FLIGHTGEAR output decoded: specific force and body rates equal JSBSim's
    a-pilot and p, q, r properties (float32 in the packet: 1e-5 relative)."""
    import jsbsim

    port = free_port()
    directive = tmp_path / "out.xml"
    directive.write_text(f'<?xml version="1.0"?>\n<output type="FLIGHTGEAR" protocol="UDP" name="127.0.0.1" '
                         f'port="{port}" rate="120"/>\n')
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", port))
    rx.settimeout(2.0)
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.load_script("scripts/c1723.xml")
    fdm.set_output_directive(str(directive))
    fdm.run_ic()
    compared = 0
    history = []
    for k in range(1200):
        fdm.run()
        history.append([fdm[f"accelerations/a-pilot-{a}-ft_sec2"] * 0.3048 for a in "xyz"]
                       + [fdm[f"velocities/{a}-rad_sec"] for a in "pqr"])
        data = None
        rx.setblocking(False)
        try:
            while True:  # the newest packet (drained every step: a full socket drops the newest)
                data = rx.recv(2048)
        except BlockingIOError:
            pass
        if data is None or k < 200:
            continue
        t, f, w = decode_fgnetfdm(data)
        assert math.isnan(t) and len(data) == FGNETFDM_SIZE
        # JSBSim writes its output during a step: the packet is one of the last two steps' states
        got = np.r_[f, w]
        err = min(np.abs(got - np.array(h)).max() for h in history[-3:])
        assert err < 2e-5, (k, got, history[-3:])
        compared += 1
    rx.close()
    assert compared > 50


def test_packet_errors_by_reason():
    good = encode_fgnetfdm(0.0, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0, -32.17))
    assert decode_fgnetfdm(good)[1][2] == pytest.approx(-9.805, abs=1e-3)
    with pytest.raises(PacketError) as e:
        decode_fgnetfdm(good[:200])
    assert e.value.reason == "wrong version" or e.value.reason == "wrong size"
    with pytest.raises(PacketError) as e:
        decode_fgnetfdm(encode_fgnetfdm(0, 0, 0, 0, 0, (0, 0, -32.17), version=25))
    assert e.value.reason == "wrong version"
    with pytest.raises(PacketError) as e:
        decode_fgnetfdm(struct.pack("!I", 24) + bytes(100))
    assert e.value.reason == "wrong size"
    # X-Plane: level flight 1 g normal, rates in row 16 as Q, P, R
    t, f, w = decode_xplane(encode_xplane(1.0, 0.0, 0.0, 0.1, 0.2, 0.3))
    assert f == pytest.approx((0.0, 0.0, -9.80665)) and w == pytest.approx((0.1, 0.2, 0.3))
    with pytest.raises(PacketError, match="missing rows"):
        decode_xplane(b"DATA\x00" + struct.pack("<i8f", 3, *range(8)))
    for bad in (b"{", b"[1, 2]", b'{"t": 1, "fx": "a"}', b"x" * 5000):
        with pytest.raises(PacketError):
            decode_json(bad)
    assert decode_json(b'{"t": 1.5, "fx": 1, "fy": 2, "fz": -9.81, "p": 0.1, "q": 0, "r": 0}')[0] == 1.5


def test_euler_rates_to_body_rates_by_finite_differences():
    """p, q, r from the packet's Euler rates: against R^T dR/dt of a rotation built by hand."""
    rng = np.random.default_rng(3)

    def R(phi, th, psi):
        cz, sz, cy, sy, cx, sx = np.cos(psi), np.sin(psi), np.cos(th), np.sin(th), np.cos(phi), np.sin(phi)
        Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        return Rz @ Ry @ Rx

    for _ in range(20):
        e = rng.uniform(-1.2, 1.2, 3)
        de = rng.uniform(-1, 1, 3)
        h = 1e-6
        W = R(*e).T @ (R(*(e + h * de)) - R(*(e - h * de))) / (2 * h)
        want = (W[2, 1], W[0, 2], W[1, 0])
        _, _, w = decode_fgnetfdm(encode_fgnetfdm(e[0], e[1], de[0], de[1], de[2], (0, 0, -32.17)))
        np.testing.assert_allclose(w, want, atol=2e-6)


# ---------------------------------------------------------------------------- the guard: tests/test_guard.py
# ---------------------------------------------------------------------------- the driver
def _run_driver(driver, seconds, feed_until, rate_in=60.0, packet=None):
    out, states = [], []
    n = int(seconds * driver.rate)
    k_in = 0
    for i in range(n):
        now = i * driver.dt
        while k_in / rate_in <= min(now, feed_until):
            f, w = packet(k_in / rate_in) if packet else ((0.0, 0.0, -9.81), (0.0, 0.0, 0.0))
            driver.feed(math.nan, f, w, k_in / rate_in)
            k_in += 1
        out.append(driver.tick(now)[:18].copy())
        states.append(driver.state)
    return np.array(out), np.array(states)


def test_states_engage_run_fade_park():
    params = load_params(LIMITS)
    m = machine_for(params)
    d = Driver(m, rate=200.0)

    def packet(t):  # a 0.3 g surge pulse and a roll rate doublet
        return (2.9 if 5 < t < 8 else 0.0, 0.0, -9.81), (0.3 if 6 < t < 7 else 0.0, 0.0, 0.0)

    out, states = _run_driver(d, 30.0, 12.0, packet=packet)
    names = [s for _, s in d.transitions]
    assert names == ["engaging", "running", "fading", "parking", "parked"]
    t_of = dict((s, t) for t, s in d.transitions)
    assert t_of["engaging"] == 0.0 and 3.0 <= t_of["running"] < 3.2
    assert 12.5 <= t_of["fading"] < 12.5 + 0.01 and 17.0 <= t_of["parking"] < 17.01
    np.testing.assert_allclose(out[-1, :3], m.park, atol=1e-9)
    np.testing.assert_allclose(out[-1, 3:6], 0.0, atol=1e-9)
    _check_commands(params, out[:, :3], out[:, 3:6], out[:, 6:9])
    assert np.min(out[(states == 2), 2]) < -0.02  # the surge pulse pitches nose-up (-psi)


def test_hostile_packets_never_reach_the_filter():
    params = load_params(None)
    d = Driver(machine_for(params), rate=200.0)
    rng = np.random.default_rng(7)
    clean = Driver(machine_for(params), rate=200.0)
    for i in range(2000):
        now = i * d.dt
        if i % 3 == 0:
            t = now
            for drv in (d, clean):
                drv.feed(t, (0.5 * math.sin(t), 0.0, -9.81), (0.0, 0.1 * math.sin(t), 0.0), now)
            bad = [(t, (math.nan, 0, -9.81), (0, 0, 0)), (t + 0.001, (0, 0, -9.81), (0, math.inf, 0)),
                   (t + 0.002, (200.0, 0, -9.81), (0, 0, 0)), (t + 0.003, (0, 0, -9.81), (12.0, 0, 0)),
                   (t - 1.0, (0, 0, -9.81), (0, 0, 0)), (math.inf, (0, 0, -9.81), (0, 0, 0))]
            for b in bad:
                d.feed(*b, now)
            d._t_sim = t  # the out-of-order and jump checks measure from the last good packet
        a, b = d.tick(now), clean.tick(now)
        np.testing.assert_array_equal(a, b)
    assert set(d.drops) == {"non-finite", "specific force > 10 g", "rate > 10 rad/s", "out of order"}
    assert rng is not None


def test_formats_by_hand():
    m = machine_for(load_params(None))
    cmd = np.arange(18, dtype=float) / 10
    cmd[9:12] = [m.stroke[0] - 1, m.stroke[0] + 0.25 * (m.stroke[1] - m.stroke[0]), m.stroke[1] + 1]
    obj = json.loads(Formatter(m, "json").format(7, 0.25, 2, cmd))
    assert list(obj) == ["seq", "t", "state", "h", "phi", "psi", "q1", "q2", "q3", "dq1", "dq2", "dq3",
                         "f1", "f2", "f3"]
    assert obj["seq"] == 7 and obj["state"] == "running" and obj["q2"] == cmd[10] and obj["f3"] == cmd[17]
    b = Formatter(m, "binary").format(7, 0.25, 2, cmd)
    assert len(b) == 112
    seq, t, st = struct.unpack_from("<IdB", b)
    assert (seq, t, st) == (7, 0.25, 2)
    np.testing.assert_array_equal(struct.unpack_from("<12d", b, 16), np.r_[cmd[:3], cmd[9:18]])
    tb = Formatter(m, "<255><255><L1:u16><L2:u16><L3:u16be>X").format(0, 0, 2, cmd)
    assert tb == (b"\xff\xff" + struct.pack("<H", 0) + struct.pack("<H", 16384) + struct.pack(">H", 65535)
                  + b"X")
    for bad in ("<256>", "<L4:u16>", "<L1:i9>", "<oops>", "é"):
        with pytest.raises(SinkError):
            Formatter(m, bad)


def test_smc3_frames_by_hand():
    """SMC3: per motor ``[``, its letter, the 10-bit target (0 at the stroke's bottom, 1023 at its
    top, clamped) high byte first, ``]``; 15 bytes for three legs; refused for six."""
    m = machine_for(load_params(None))
    lo, hi = m.stroke
    cmd = np.zeros(18)
    cmd[9:12] = [lo - 0.1, lo + 0.25 * (hi - lo), hi + 0.1]
    b = Formatter(m, "smc3").format(0, 0.0, 2, cmd)
    assert len(b) == 15
    frames = [b[k:k + 5] for k in range(0, 15, 5)]
    assert [f[:2] for f in frames] == [b"[A", b"[B", b"[C"] and all(f[4:] == b"]" for f in frames)
    assert [f[2] * 256 + f[3] for f in frames] == [0, 256, 1023]   # round(0.25 * 1023) = 256
    from motionbase.machines import load_machine_params

    with pytest.raises(SinkError, match="three motors"):
        Formatter(machine_for(load_machine_params(ROOT / "examples" / "stewart.toml")), "smc3")


def test_serial_sink_on_a_pseudo_terminal():
    import tty

    from motionbase.live.sinks import SerialSink

    master, slave = os.openpty()
    tty.setraw(master)
    m = machine_for(load_params(None))
    sink = SerialSink(os.ttyname(slave), 115200, Formatter(m, "json"))
    cmd = np.zeros(18)
    cmd[0] = 1.2
    for k in range(3):
        sink.send(k, k * 0.002, 0, cmd)
    time.sleep(0.1)
    data = os.read(master, 65536).decode()
    sink.close()
    os.close(master)
    os.close(slave)
    lines = [json.loads(x) for x in data.strip().split("\n")]
    assert [x["seq"] for x in lines] == [0, 1, 2] and lines[0]["h"] == 1.2


def test_two_outputs_each_send_their_own_format(tmp_path):
    """Two hobby boards of three motors each on a 6-DOF machine: each --format binds to the --output
    before it, so each pseudo-terminal receives its own frames (legs 1-3 as SMC3-style [A..][B..][C..],
    legs 4-6 as X..Y..Z..), read back byte by byte; the start line names each output's legs. (Before,
    the last --format went to both: board 1 drove its motors to legs 4-6.)"""
    import re
    import tty

    ports = []
    for _ in range(2):
        master, slave = os.openpty()
        tty.setraw(master)
        ports.append((master, slave))
    got = [bytearray(), bytearray()]
    stop = threading.Event()

    def drain(k):
        while not stop.is_set():
            try:
                got[k] += os.read(ports[k][0], 65536)
            except BlockingIOError:
                time.sleep(0.005)
            except OSError:
                return

    for master, _ in ports:
        os.set_blocking(master, False)
    readers = [threading.Thread(target=drain, args=(k,), daemon=True) for k in range(2)]
    for r in readers:
        r.start()
    flight = tmp_path / "f.csv"
    t = np.arange(0, 6, 0.01)
    rows = np.column_stack([t, 0 * t, 2.0 * np.sin(2 * np.pi * 0.5 * t), -9.81 + 0 * t, 0 * t, 0 * t, 0 * t])
    np.savetxt(flight, rows, delimiter=",", header="t,fx,fy,fz,p,q,r", comments="")
    one, two = (os.ttyname(s) for _, s in ports)
    p = subprocess.run([sys.executable, "-m", "motionbase", "live", "--source", f"replay:{flight}",
                        "--params", str(ROOT / "examples" / "stewart.toml"), "--rate", "100",
                        "--output", f"serial:{one}:115200",
                        "--format", "[A<L1:u10be>][B<L2:u10be>][C<L3:u10be>]",
                        "--output", f"serial:{two}:115200", "--format", "X<L4:u10be>Y<L5:u10be>Z<L6:u10be>",
                        "--duration", "3", "--engage", "0.5"], capture_output=True, text=True, timeout=180)
    time.sleep(0.2)
    stop.set()
    for r in readers:
        r.join(1)
    for master, slave in ports:
        os.close(master)
        os.close(slave)
    assert p.returncode == 0, p.stderr
    start = next(line for line in p.stderr.splitlines() if "live at" in line)
    assert "legs 1, 2, 3" in start and "legs 4, 5, 6" in start, start
    a, b = bytes(got[0]), bytes(got[1])
    assert len(a) >= 15 * 100 and len(a) % 15 == 0 and len(b) >= 9 * 100 and len(b) % 9 == 0
    frame_a = re.compile(rb"\[A..\]\[B..\]\[C..\]", re.S)
    frame_b = re.compile(rb"X..Y..Z..", re.S)
    assert all(frame_a.fullmatch(a[k:k + 15]) for k in range(0, len(a), 15))
    assert all(frame_b.fullmatch(b[k:k + 9]) for k in range(0, len(b), 9))


def test_an_ambiguous_format_is_refused_before_anything_moves(capsys):
    """A --format before two outputs could be either's, a second --format for one output, a format for
    a sink that speaks its own protocol: exit 2, one line, nothing opened."""
    from motionbase.cli import main
    from motionbase.cli.live import bind_formats

    for argv, expect in (
        (["--format", "binary", "--output", "udp:127.0.0.1:9", "--output", "udp:127.0.0.1:10"], "could be"),
        (["--output", "udp:127.0.0.1:9", "--format", "binary", "--format", "json"], "has a format already"),
        (["--output", "sim", "--format", "binary"], "takes no --format"),
        (["--output", "moog:127.0.0.1:9,format=json"], "takes no --format"),
        (["--format", "binary"], "no --output"),
    ):
        assert main(["live", "--source", "udp-json:5999", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert expect in err and len(err.strip().splitlines()) == 1, err
    from motionbase.cli import build_parser

    args = build_parser().parse_args(["live", "--source", "f1:20777", "--output", "udp:h:1,format=binary",
                                      "--output", "udp:h:2", "--format", "smc3"])
    assert bind_formats(args.output, None) == [("udp:h:1", "binary"), ("udp:h:2", "smc3")]
    # one output: a --format before it is its own (as before); outputs without one send JSON
    assert bind_formats([["udp:h:1", None]], "binary") == [("udp:h:1", "binary")]
    assert bind_formats([["udp:h:1", "smc3"], ["serial:/dev/x", None], ["sim", None]], None) == [
        ("udp:h:1", "smc3"), ("serial:/dev/x", "json"), ("sim", None)]


def test_odrive_sink_on_a_pseudo_terminal():
    """ODrive: per leg of the board one line ``p AXIS POS VEL`` in motor turns from the stroke's
    bottom (K turns per metre) and turns/s, read back off a pseudo-terminal and parsed by hand;
    bad options refused in one line."""
    import tty

    from motionbase.live.sinks import open_sink

    master, slave = os.openpty()
    tty.setraw(master)
    m = machine_for(load_params(None))
    lo = m.stroke[0]
    name = os.ttyname(slave)
    sink = open_sink(f"odrive:{name}:115200?turns_per_m=250&legs=3,1", m)
    cmd = np.zeros(18)
    cmd[9:12] = [lo + 0.10, lo + 0.20, lo + 0.30]
    cmd[12:15] = [0.01, 0.02, -0.03]
    sink.send(0, 0.0, 2, cmd)
    time.sleep(0.1)
    lines = os.read(master, 65536).decode().splitlines()
    sink.close()
    os.close(master)
    os.close(slave)
    parsed = [line.split() for line in lines]
    assert [p[:2] for p in parsed] == [["p", "0"], ["p", "1"]]
    np.testing.assert_allclose([[float(v) for v in p[2:]] for p in parsed], [[75.0, -7.5], [25.0, 2.5]],
                               atol=1e-5)
    for bad, why in ((f"odrive:{name}", "turns_per_m"), ("odrive:/dev/x?turns_per_m=-1", "> 0"),
                     ("odrive:/dev/x?turns_per_m=9&legs=1,2,3", "one or two"),
                     ("odrive:/dev/x?turns_per_m=9&legs=4", "one or two"),
                     ("odrive:/dev/x?speed=1", "unknown")):
        with pytest.raises(SinkError, match=why):
            open_sink(bad, m)


# ---------------------------------------------------------------------------- the command, end to end
def _jsbsim_sender(port, seconds, stop, script="scripts/c172_elevator_doublet.xml" ):
    """JSBSim flying a script paced at real time, its FLIGHTGEAR output to ``port``."""
    import tempfile

    import jsbsim

    with tempfile.NamedTemporaryFile("w", suffix=".xml", delete=False) as fh:
        fh.write(f'<?xml version="1.0"?>\n<output type="FLIGHTGEAR" protocol="UDP" name="127.0.0.1" '
                 f'port="{port}" rate="60"/>\n')
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.load_script(script)
    fdm.set_output_directive(fh.name)
    fdm.run_ic()
    t0 = time.perf_counter()
    while fdm.get_sim_time() < seconds and not stop.is_set():
        fdm.run()
        lag = fdm.get_sim_time() - (time.perf_counter() - t0)
        if lag > 0:
            time.sleep(lag)
    os.unlink(fh.name)


@pytest.mark.realtime
def test_jsbsim_drives_live_end_to_end(tmp_path):
    """JSBSim's FGNetFDM stream, paced at real time, into motionbase live; the JSON commands are
    received here: rate, states in order, every limit, nose-up under the take-off roll, and the
    same poses as the washout fed the logged inputs."""
    src, out = free_port(), free_port()
    rx = Receiver(out)
    log = tmp_path / "live.csv"
    proc = start_live("--source", f"fgnetfdm:127.0.0.1:{src}", "--output", f"udp:127.0.0.1:{out}",
                      "--params", str(LIMITS), "--duration", "14", "--park-after", "1", "--log", str(log))
    stop = threading.Event()
    rx.wait_for("parked")  # parked first
    sender = threading.Thread(target=_jsbsim_sender, args=(src, 9.0, stop))
    sender.start()
    _, err = proc.communicate(timeout=90)
    stop.set()
    sender.join()
    rx.close()
    assert proc.returncode == 0, err
    rows = rx.rows
    assert len(rows) > 0.95 * 500 * 14
    assert [r["seq"] for r in rows[:50]] == list(range(50))
    seen = [r["state"] for r in rows]
    order = [s for i, s in enumerate(seen) if i == 0 or s != seen[i - 1]]
    assert order[:3] == ["parked", "engaging", "running"] and order[-1] == "parked"
    arrived = np.array(rx.arrived)
    assert 490 < (len(arrived) - 1) / (arrived[-1] - arrived[0]) < 510  # the wall-clock rate
    np.testing.assert_allclose([r["t"] for r in rows], np.array([r["seq"] for r in rows]) / 500, atol=1e-12)
    x = np.array([[r["h"], r["phi"], r["psi"]] for r in rows])
    params = load_params(LIMITS)
    L = _read_log(log)
    X = np.stack([L["h"], L["phi"], L["psi"]], -1)
    np.testing.assert_array_equal(X[:len(x)], x[:len(X)])  # the log is what was sent
    dq = np.array([[r["dq1"], r["dq2"], r["dq3"]] for r in rows])
    assert np.abs(dq).max() <= 0.8
    f = np.array([[r["f1"], r["f2"], r["f3"]] for r in rows])
    assert f.min() >= -12000 and f.max() <= 15000
    running = np.array([s == "running" for s in seen])
    assert running.sum() > 500 * 4
    assert x[running, 2].min() < -0.005  # nose-up (-psi) as the aircraft accelerates
    assert "0 dropped" in err and "jitter" in err
    # every limit along the commands (the workspace's motion check: numpy IK, batch forces)
    DX = np.stack([L["dh"], L["dphi"], L["dpsi"]], -1)
    DDX = np.stack([L["ddh"], L["ddphi"], L["ddpsi"]], -1)
    _check_commands(params, X, DX, DDX)
    # once running and joined, the poses are the washout's for the inputs the log says it used,
    # to the last bit where the guard passed them through (the log writes exact reprs); where it
    # limited them (this doublet asks for 0.85 m/s of leg speed against 0.8), the guard's own
    st = L["state"]
    k0 = int(np.argmax(st == "running"))
    k1 = k0 + int(np.argmax(st[k0:] != "running"))
    from motionbase.cueing.shaper import MotionShaper
    from motionbase.machines import machine_for

    mc = MotionCueing(params)
    F, W = np.stack([L["fx"], L["fy"], L["fz"]], -1), np.stack([L["p"], L["q"], L["r"]], -1)
    mc.reset(F[k0], W[k0])
    # and the cueing's shaper after it, started where the guard was when the run began (as the driver)
    sh = MotionShaper(machine_for(params), 1 / 500, share=mc.final_share)
    sh.reset(X[k0 - 1], DX[k0 - 1], DDX[k0 - 1])
    ref = np.array([sh.step(*mc.step(F[k], W[k], 1 / 500))[0].copy() for k in range(k0, k1)])
    passed = L["guard"][k0:k1] == "passed"
    passed[:250] = False  # the 0.25 s join
    assert passed.sum() > 1000
    np.testing.assert_array_equal(X[k0:k1][passed], ref[passed])
    assert (L["guard"] != "override").all()


def _read_log(path):
    import csv

    with open(path) as fh:
        rows = list(csv.reader(fh))
    cols = {name: [r[k] for r in rows[1:]] for k, name in enumerate(rows[0])}
    return {k: (np.array(v) if k in ("state", "guard") else np.array(v, float)) for k, v in cols.items()}


def test_sim_sink_follows_the_stream(tmp_path):
    """--output sim: the hydraulic plant under computed torque, in its own process, tracks the
    commands of a replayed flight (its log: reference and pose) to a millimetre while running."""
    from motionbase.cueing import run_jsbsim
    from motionbase.cueing.flight import write_flight_csv

    flight = tmp_path / "f.csv"
    write_flight_csv(flight, run_jsbsim("c172_takeoff_climb_turn", rate=60, end=12))
    log = tmp_path / "sim.csv"
    p = subprocess.run([sys.executable, "-m", "motionbase", "live", "--source", f"replay:{flight}",
                        "--output", "sim", "--sim-log", str(log), "--duration", "8", "--engage", "1"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "sim: hydraulic legs under computed torque followed" in p.stderr
    L = np.genfromtxt(log, delimiter=",", names=True)
    assert L.size > 0.9 * 500 * 9
    err = np.abs(np.stack([L["h_ref"] - L["h"], L["phi_ref"] - L["phi"], L["psi_ref"] - L["psi"]], -1))
    running = L["state"] == 2
    assert err[running, 0].max() < 1e-3 and err[running, 1:].max() < 1e-3
    assert err.max() < 5e-3  # the 1 s ramps to neutral and back (about 1 m/s^2) lag more: 2.5 mm seen
    assert np.nanmax(L["pa1"]) < 210e5  # below the supply pressure


def test_a_park_pose_the_guard_cannot_reach_raises_one_alarm_and_keeps_every_limit():
    """Hostile goal: after engaging, the park pose is moved 5 cm below the heave range. The guard holds
    the platform at its limit; the driver never claims ``parked`` there and says why, once."""
    import dataclasses

    params = load_params(LIMITS)
    m = machine_for(params)
    heard = []
    d = Driver(m, rate=200.0, on_alarm=heard.append)
    bad = np.array(m.park, float)
    bad[0] = params.heave_range[0] - 0.05
    out, states = [], []
    for i in range(int(25.0 * d.rate)):
        now = i * d.dt
        if now < 6.0:
            d.feed(math.nan, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), now)
        if i == int(4.0 * d.rate):
            d.machine = dataclasses.replace(m, park=bad)
        out.append(d.tick(now)[:9].copy())
        states.append(d.state)
    out = np.array(out)
    names = [s for _, s in d.transitions]
    assert names[-1] == "parking" and "parked" not in names[1:]
    assert len(d.alarms) == 1 and heard == [d.alarms[0][1]]
    assert "parking held" in heard[0] and "h " in heard[0]
    t_alarm = d.alarms[0][0]
    t_park = dict((s, t) for t, s in d.transitions)["parking"]
    assert t_park + d.engage_s + d.held_after - 0.01 <= t_alarm <= t_park + d.engage_s + d.held_after + 0.02
    _check_commands(params, out[:, :3], out[:, 3:6], out[:, 6:9])   # every limit, all the way
    assert out[-1, 0] >= params.heave_range[0] - 1e-9
