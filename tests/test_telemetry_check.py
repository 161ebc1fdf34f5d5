"""``motionbase telemetry check|decode``, ``live --record`` and ``--source pcap:`` (motionbase.live.check,
motionbase.live.corrections, motionbase.live.sources.PcapSource, motionbase.cli.telemetry).

The sign check is a detector: on an F1 capture written from the vehicle model's manoeuvres it passes,
and with each channel flipped *in the bytes* (the g-forces, gravity in or out of the vertical g-force,
MotionEx's angular velocity reflected about each of the car's axes) it fails naming that channel and
the ``[source.f1]`` correction that mends it, which the check then passes with. Whether the decoder's
own senses are the game's is shown on the games' bytes (tests/test_recordings.py), not here."""

from __future__ import annotations

import socket
import struct
import subprocess
import sys
import time

import numpy as np
import pytest

from motionbase.live.check import check_signs, correction_for, decode_capture
from motionbase.live.corrections import CorrectionError, SourceCorrection, load_corrections
from motionbase.live.pcap import Datagram, PcapRecorder, read_datagrams
from motionbase.live.sources import UDP_KINDS, PcapSource, UdpSource, f1, guess_protocol
from motionbase.live.sources.frames import G

_CAR0 = 29            # the player's car (index 0) in a Motion packet
_GLAT, _GLONG, _GVERT = _CAR0 + 36, _CAR0 + 40, _CAR0 + 44
_FWD, _RIGHT = _CAR0 + 24, _CAR0 + 30
_EX_W = 173


def _session(drives):
    """Parked 2 s, the braking, the circle and the lane change, one after the other (60 Hz), 1 s of
    silence between them (a new session each: their speeds and headings do not join). The world
    velocity is the car's kinematic acceleration integrated in world axes from its first speed along its
    forward vector, as a game's physics would give both."""
    from motionbase.live.sources.frames import body_from_ned, kinematic, to_ned

    b = drives["braking"]
    rows = []
    t = 0.0
    for _ in range(120):
        rows.append((t, (0.0, 0.0, -G), (0.0, 0.0, 0.0), (0.0, 0.0, float(b.attitude[0, 2])),
                     (0.0, 0.0, 0.0)))
        t += 1 / 60
    for name in ("braking", "circle", "lane-change"):
        d = drives[name]
        t += 1.0
        tt = np.arange(d.t[0], d.t[-1], 1 / 60)
        cols = [np.interp(tt, d.t, a[:, j]) for a in (d.f, d.omega, d.attitude) for j in range(3)]
        f = np.stack(cols[:3], 1)
        w = np.stack(cols[3:6], 1)
        att = np.stack(cols[6:9], 1)
        acc = np.array([f1._world(to_ned(body_from_ned(*a), kinematic(fk, a[0], a[1])))
                        for fk, a in zip(f, att, strict=True)])
        v0 = float(np.interp(tt[0], d.t, d.speed)) * np.array(f1._axes(att[0])[0])
        vel = v0 + np.concatenate([[np.zeros(3)], np.cumsum(0.5 * (acc[1:] + acc[:-1]) / 60, 0)])
        for k in range(tt.size):
            rows.append((t, tuple(f[k]), tuple(w[k]), tuple(att[k]), tuple(vel[k])))
            t += 1 / 60
    return rows


def _capture(rows, flip: str | None = None) -> list[Datagram]:
    """The F1 24 datagrams of ``rows``: MotionEx, Motion (world velocity along the car's forward
    vector), CarTelemetry (its speed; steering with the yaw rate's sign), each with ``flip`` applied in
    the bytes."""
    out = []
    src, dst = ("127.0.0.1", 40000), ("127.0.0.1", 20777)
    for k, (t, f, w, att, vel) in enumerate(rows):
        v = float(np.linalg.norm(vel))
        motion = bytearray(f1.encode(t, f, att, k + 1, velocity=vel))
        ex = bytearray(f1.encode_motion_ex(t, w, k + 1, attitude=att))
        steer = max(-1.0, min(1.0, 3.0 * w[2])) if abs(w[2]) > 0.02 else 0.0
        tel = f1.encode_telemetry(t, v, steer, k + 1)
        if flip in ("fx", "fy", "fz"):
            off = {"fx": _GLONG, "fy": _GLAT, "fz": _GVERT}[flip]
            struct.pack_into("<f", motion, off, -struct.unpack_from("<f", motion, off)[0])
        elif flip in ("gravity+", "gravity-"):   # the vertical g-force with gravity in it, or 1 g short
            g = struct.unpack_from("<f", motion, _GVERT)[0]
            struct.pack_into("<f", motion, _GVERT, g + (1.0 if flip == "gravity+" else -1.0))
        elif flip in ("p", "q", "r"):            # MotionEx's world angular velocity reflected about an axis
            fw = np.array(struct.unpack_from("<3h", motion, _FWD)) / 32767
            rt = np.array(struct.unpack_from("<3h", motion, _RIGHT)) / 32767
            a = {"p": fw, "q": rt, "r": np.cross(rt, fw)}[flip]
            a = a / np.linalg.norm(a)
            wv = np.array(struct.unpack_from("<3f", ex, _EX_W))
            struct.pack_into("<3f", ex, _EX_W, *(wv - 2 * (wv @ a) * a))
        ns = 1_700_000_000_000_000_000 + round(t * 1e9)
        out += [Datagram(ns, src, dst, bytes(ex)), Datagram(ns + 1000, src, dst, bytes(motion)),
                Datagram(ns + 2000, src, dst, tel)]
    return out


@pytest.fixture(scope="module")
def rows(drives):
    return _session(drives)


def test_the_check_passes_on_a_consistent_capture(rows):
    verdicts = check_signs(decode_capture(_capture(rows), "f1"))
    by = {v.channel: v for v in verdicts}
    assert all(v.passed is not False for v in verdicts), [v.line("f1") for v in verdicts]
    for ch in ("gravity", "fx", "fy", "fz", "fx braking", "fy cornering", "r cornering", "r"):
        assert by[ch].passed is True, by[ch].line("f1")
    assert correction_for(verdicts) is None


@pytest.mark.parametrize("flip, channel, fix", [
    ("fx", "fx", SourceCorrection(("fx",))), ("fy", "fy", SourceCorrection(("fy",))),
    ("fz", "fz", SourceCorrection(("fz",))), ("gravity+", "gravity", SourceCorrection(gravity="remove")),
    ("gravity-", "gravity", SourceCorrection(gravity="add")), ("r", "r", SourceCorrection(("r",))),
])
def test_a_channel_flipped_in_the_bytes_fails_with_its_correction(rows, flip, channel, fix):
    """Each flip fails its channel; the correction the check names is the one expected, and with it
    (as a [source.f1] table would give it) every verdict passes again."""
    cap = _capture(rows, flip)
    verdicts = check_signs(decode_capture(cap, "f1"))
    by = {v.channel: v for v in verdicts}
    assert by[channel].passed is False, by[channel].line("f1")
    got = correction_for(verdicts)
    assert got is not None and set(got.invert) == set(fix.invert) and got.gravity == fix.gravity, \
        [v.line("f1") for v in verdicts]
    again = check_signs(decode_capture(cap, "f1", got))
    assert all(v.passed is not False for v in again), [v.line("f1") for v in again]


@pytest.mark.parametrize("flip", ["p", "q"])
def test_a_pitch_or_roll_rate_flipped_in_the_bytes_fails(rows, flip):
    """The roll and pitch rates against the attitude's own change, where the manoeuvres rotate the car
    fast enough (> 0.05 rad/s) to judge them: a flip fails there, named with its correction."""
    base = {v.channel: v for v in check_signs(decode_capture(_capture(rows), "f1"))}
    if base[flip].passed is None:
        pytest.skip(f"the manoeuvres do not rotate the car fast enough in {flip}: {base[flip].detail}")
    by = {v.channel: v for v in check_signs(decode_capture(_capture(rows, flip), "f1"))}
    assert by[flip].passed is False and by[flip].fix == SourceCorrection((flip,))


def test_corrections_act_on_the_motion_part_and_are_refused_by_name(tmp_path):
    """Inverting fy reverses the lateral acceleration and keeps gravity (a car rolled 0.1 rad);
    gravity "add" adds g_b to a force without it; bad tables are refused naming the key."""
    att = (0.1, 0.05, 0.0)
    from motionbase.live.sources.frames import gravity_body

    gb = gravity_body(*att[:2])
    a = (1.0, 2.0, -0.5)
    f = tuple(a[i] - gb[i] for i in range(3))
    got, w = SourceCorrection(("fy", "q")).apply(f, (0.1, 0.2, 0.3), att)
    np.testing.assert_allclose(got, (a[0] - gb[0], -a[1] - gb[1], a[2] - gb[2]), atol=1e-12)
    assert w == (0.1, -0.2, 0.3)
    got, _ = SourceCorrection(gravity="add").apply(a, (0, 0, 0), att)
    np.testing.assert_allclose(got, f, atol=1e-12)
    got, _ = SourceCorrection(gravity="remove").apply(tuple(f[i] - gb[i] for i in range(3)), (0, 0, 0), att)
    np.testing.assert_allclose(got, f, atol=1e-12)
    for text, why in (('[source.nope]\ninvert = ["fy"]', "not a protocol"),
                      ('[source.f1]\ninvert = ["sway"]', "not a channel"),
                      ('[source.f1]\nscale = { fx = -1 }', ">= 0"),
                      ('[source.f1]\ngravity = "maybe"', "gravity"),
                      ('[source.f1]\ngain = 1', "unknown key")):
        path = tmp_path / "c.toml"
        path.write_text(text)
        with pytest.raises(CorrectionError, match=why):
            load_corrections(path, UDP_KINDS)


def test_telemetry_cli_check_decode_and_cue_read_a_capture(rows, tmp_path):
    """The commands as a rig builder runs them: check fails on the flipped capture and prints the table
    to write; with that table in --cueing it passes; decode writes a flight CSV that cue --input reads."""
    flipped = tmp_path / "flipped.pcap"
    with PcapRecorder(flipped) as rec:
        for d in _capture(rows, "fy"):
            rec.write(d.payload, d.t_ns, d.src, d.dst)
    run = [sys.executable, "-m", "motionbase", "telemetry"]
    p = subprocess.run(run + ["check", "--input", str(flipped)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "FAIL fy" in p.stdout and '[source.f1]\ninvert = ["fy"]' in p.stdout, p.stdout
    fix = tmp_path / "fix.toml"
    fix.write_text('[source.f1]\ninvert = ["fy"]\n')
    p = subprocess.run(run + ["check", "--input", str(flipped), "--source", "f1", "--cueing", str(fix)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    flight = tmp_path / "flight.csv"
    p = subprocess.run(run + ["decode", "--input", str(flipped), "--source", "f1", "--cueing", str(fix),
                              "--output", str(flight)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    from motionbase.cueing.flight import load_flight_csv

    fl = load_flight_csv(flight)
    assert fl.t.size == len(rows) and np.all(np.diff(fl.t) > 0)
    p = subprocess.run([sys.executable, "-m", "motionbase", "cue", "--input", str(flight), "--output",
                        str(tmp_path / "p.csv")], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    for argv, why in ((["check", "--input", str(flipped), "--source", "forz"], "did you mean forza"),
                      (["decode", "--input", str(tmp_path / "none.pcap"), "--output", str(flight)],
                       "none.pcap"),
                      (["check"], "needs --input")):
        p = subprocess.run(run + argv, capture_output=True, text=True, timeout=60)
        assert p.returncode == 2 and why in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr


class _Feeds:
    """A driver that only keeps what a source feeds it."""

    def __init__(self):
        self.fed, self.drops = [], {}

    def feed(self, t, f, w, arrival):
        self.fed.append((t, f, w, arrival))

    def drop(self, reason):
        self.drops[reason] = self.drops.get(reason, 0) + 1


def test_a_recorded_source_replays_bit_for_bit(rows, tmp_path):
    """live --record's path: a UDP source records every datagram it receives (a stranger's too); scapy
    (another library) reads the capture back with the real ports; --source pcap: feeds the same cues
    bit for bit with the same arrival intervals within 1 us, and guesses the protocol by itself."""
    scapy_utils = pytest.importorskip("scapy.utils")
    path = tmp_path / "rec.pcap"
    rec = PcapRecorder(path)
    src = UdpSource("f1", "127.0.0.1", 0, record=rec)
    port = src.address[1]
    stamps = []   # the kernel's receive stamp (ns) of every datagram the live source took
    arrival = src._arrival

    def stamped(anc):
        stamps.append(src._stamp_ns(anc))
        return arrival(anc)

    src._arrival = stamped
    live = _Feeds()
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.bind(("127.0.0.1", 0))
    sport = sender.getsockname()[1]
    sent = _capture(rows[:300])
    for k, d in enumerate(sent):
        sender.sendto(d.payload, ("127.0.0.1", port))
        if k % 3 == 2:
            time.sleep(0.002)
            src.poll(time.perf_counter(), live, budget=64)
    sender.sendto(b"garbage", ("127.0.0.1", port))
    time.sleep(0.05)
    src.poll(time.perf_counter(), live, budget=64)
    src.close()
    sender.close()
    assert len(live.fed) == 300
    from scapy.layers.inet import IP  # LINKTYPE_RAW: each record an IPv4 packet

    packets = [IP(raw) for raw, _ in scapy_utils.RawPcapReader(str(path))]
    assert len(packets) == len(sent) + 1
    assert {(p["UDP"].sport, p["UDP"].dport) for p in packets} == {(sport, port)}
    assert bytes(packets[-1]["UDP"].payload) == b"garbage"
    assert [bytes(p["UDP"].payload) for p in packets[:-1]] == [d.payload for d in sent]
    replay = PcapSource(str(path))
    assert replay.kind == "f1" and replay.guessed
    fed = _Feeds()
    replay.poll(0.0, fed, budget=10**6)
    replay.poll(1e6, fed, budget=10**6)
    assert [x[:3] for x in fed.fed] == [x[:3] for x in live.fed]   # bit for bit
    # the replay's arrival times are the kernel's receive stamps the live run saw, within 1 us (the live
    # run's own clock mapping of those stamps reads two clocks and jitters by a microsecond under load)
    if all(ns is not None for ns in stamps):
        a = (np.array(stamps, dtype=np.int64) - stamps[0]) * 1e-9
        b = np.array([x[3] for x in fed.fed])
        assert np.abs((b - b[0]) - a).max() < 1e-6
    assert fed.drops == {"not a motion packet": 600, "wrong size": 1}
    assert guess_protocol(d.payload for d in read_datagrams(path))[0] == "f1"


def test_the_live_check_listens_through_its_four_phases(rows, tmp_path):
    """telemetry check --source f1:PORT: four prompts answered on stdin, the game's datagrams sent
    meanwhile (the consistent capture, at about 1,200 a second), its verdicts printed, the capture kept."""
    import threading

    from livetools import free_port

    port = free_port()
    stop = threading.Event()
    datagrams = _capture(rows)

    def send():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        k = 0
        while not stop.is_set():
            s.sendto(datagrams[k % len(datagrams)].payload, ("127.0.0.1", port))
            k += 1
            if k % 12 == 0:
                time.sleep(0.01)
        s.close()

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    keep = tmp_path / "check.pcap"
    try:
        p = subprocess.run([sys.executable, "-m", "motionbase", "telemetry", "check", "--source",
                            f"f1:127.0.0.1:{port}", "--seconds", "1.5", "--record", str(keep)],
                           input="\n\n\n\n", capture_output=True, text=True, timeout=120)
    finally:
        stop.set()
        sender.join(2)
    assert p.stdout.count("Press Enter") == 4, p.stdout + p.stderr
    assert "PASS gravity" in p.stdout and "PASS fy cornering" in p.stdout, p.stdout + p.stderr
    assert p.returncode == 0, p.stdout + p.stderr
    assert len(read_datagrams(keep)) > 1000


@pytest.mark.parametrize("speed", [0.5, 1.0, 4.0])
def test_a_capture_replays_at_its_own_timing_times_speed(rows, tmp_path, speed):
    """--source pcap:FILE with --speed: polled on a simulated clock every 1 ms, each datagram is fed at
    the first poll at or after its arrival time (as scapy reads it from the file) divided by ``speed``,
    never before, and handed that time; nothing is fed early or skipped."""
    scapy_utils = pytest.importorskip("scapy.utils")
    path = tmp_path / "rec.pcap"
    with PcapRecorder(path) as rec:
        for d in _capture(rows[:240]):
            rec.write(d.payload, d.t_ns, d.src, d.dst)
    stamps = [m.sec * 10**9 + m.usec for _, m in scapy_utils.RawPcapReader(str(path))]
    motion = [s for s, d in zip(stamps, _capture(rows[:240]), strict=True) if d.payload[6] == f1.MOTION]
    due = (np.array(motion) - stamps[0]) * 1e-9 / speed

    class Clocked(_Feeds):
        def feed(self, t, f, w, arrival):
            super().feed(t, f, w, (arrival, self.now))

    src, fed = PcapSource(str(path), "f1", speed), Clocked()
    now = 100.0
    while not src.finished:
        fed.now = now
        src.poll(now, fed, budget=10**6)
        now += 1e-3
    arrival = np.array([x[3][0] for x in fed.fed]) - 100.0
    polled = np.array([x[3][1] for x in fed.fed]) - 100.0
    assert len(fed.fed) == len(motion) == 240
    np.testing.assert_allclose(arrival, due, atol=1e-9)
    assert (polled >= due - 1e-9).all() and (polled - due).max() < 1e-3 + 1e-9
