"""The driving games' sources (motionbase.live.sources.forza, f1, pcars2, beamng, outsim): packets
written from a maintained vehicle model's manoeuvres (CommonRoad's multi-body model) decode to the
model's own specific force and rates; F1's rates without MotionEx, from the differences of the
packet's angles, against the model's rates; each game's pause; hostile bytes; and each protocol over
UDP into ``motionbase live``, judged from the poses received (braking pitches the platform nose
down, a right-hand circle rolls it so the driver is pressed outward, the pause fades and parks,
every limit kept: finite differences of the poses against ``[motion]``, the workspace's motion check
along the logged commands)."""

from __future__ import annotations

import csv
import os
import random
import threading

import numpy as np
import pytest
from livetools import Receiver, free_port, no_leftover_processes, start_live, wait_ready  # noqa: F401 (fixture)

from motionbase.live.sources import DRIVING_KINDS, UdpSource, beamng, f1, forza, new_decoder, outsim, pcars2
from motionbase.live.sources.packets import packets, send
from motionbase.live.telemetry import PacketError
from motionbase.machines import machine_for
from motionbase.motion import pose_differences, sign_flip_share
from motionbase.params import Parameters
from motionbase.workspace import build_workspace, check_motion


def _decoded(kind, d, **kw):
    dec = new_decoder(kind)
    got, drops = [], {}
    for tk, data in packets(d.t, d.f, d.omega, d.attitude, kind, **kw):
        try:
            t, f, w = dec(data)
        except PacketError as exc:
            drops[exc.reason] = drops.get(exc.reason, 0) + 1
            continue
        got.append((tk, *f, *w))
    return np.array(got), drops


@pytest.mark.parametrize("kind", DRIVING_KINDS)
@pytest.mark.parametrize("manoeuvre", ["braking", "circle", "lane-change"])
def test_packets_decode_to_the_models_own_cues(drives, kind, manoeuvre):
    """Every packet of the manoeuvre (60 Hz) decodes to the model's specific force and rates at its
    time, to float32 precision; nothing dropped but F1's MotionEx (kept for the Motion packet)."""
    d = drives[manoeuvre]
    g, drops = _decoded(kind, d)
    assert len(g) == np.arange(d.t[0], d.t[-1], 1 / 60).size
    assert set(drops) <= ({"not a motion packet"} if kind == "f1" else set())
    ref = np.stack([np.interp(g[:, 0], d.t, a[:, j]) for a in (d.f, d.omega) for j in range(3)], 1)
    # |f| ~ 10: float32 1e-6; F1 adds gravity from its i16 direction vectors and their cross product
    # (2 G / 32767 = 6e-4)
    np.testing.assert_allclose(g[:, 1:4], ref[:, :3], rtol=0, atol=6e-4 if kind == "f1" else 2e-5)
    np.testing.assert_allclose(g[:, 4:], ref[:, 3:], rtol=0, atol=5e-5 if kind == "f1" else 2e-6)


def test_f1_rates_without_motion_ex_from_the_angles(drives):
    """MotionEx off: F1's rates from the differences of the Motion packet's angles follow the model's
    body rates (the difference is the Euler-rate coupling, |psi' sin phi| < 0.02 rad/s here)."""
    d = drives["circle"]
    g, _ = _decoded("f1", d, f1_motion_ex=False)
    ref = np.stack([np.interp(g[:, 0], d.t, d.omega[:, j]) for j in range(3)], 1)
    assert np.abs(g[1:, 4:] - ref[1:]).max() < 0.03
    assert np.abs(g[10:, 6]).max() > 0.25     # the circle's yaw rate is there


@pytest.mark.parametrize("kind", DRIVING_KINDS)
def test_a_pause_is_dropped_as_paused(drives, kind):
    """A pause from 2 to 3 s, sent as each game shows it: no sample with a time inside it is taken
    (BeamNG sends nothing), and the samples after it are taken again."""
    d = drives["braking"]
    g, drops = _decoded(kind, d, pause=(2.0, 3.0))
    inside = (g[:, 0] > 2.0 + 1 / 60) & (g[:, 0] < 3.0)
    assert not inside.any()
    assert (g[:, 0] > 3.0).sum() > 60 * (d.t[-1] - 3.0) - 2
    if kind != "beamng":
        assert drops.get("paused", 0) >= 58


def test_other_packets_and_hostile_bytes_never_raise_anything_else():
    """Random datagrams of every protocol's sizes (and the right sizes with random contents) give a
    PacketError or a finite-or-not sample, never another exception (the driver refuses non-finite)."""
    rng = random.Random(7)
    sizes = {"forza": forza.SIZES, "f1": (29, f1.MOTION_SIZE, 237), "pcars2": (12, 24, 559),
             "beamng": (beamng.SIZE, 4), "outsim": outsim.SIZES}
    for kind in DRIVING_KINDS:
        dec = new_decoder(kind)
        for _ in range(3000):
            n = rng.choice(sizes[kind] + (0, 1, 100, 1500))
            data = bytearray(rng.getrandbits(8) for _ in range(n))
            if kind == "f1" and n >= 29 and rng.random() < 0.5:
                data[0:2] = (2024).to_bytes(2, "little")
                data[6] = rng.choice((0, 13, 2))
            if kind == "pcars2" and n >= 12:
                data[10] = rng.choice((0, 4, 7))
            if kind == "beamng" and n >= 4 and rng.random() < 0.5:
                data[:4] = b"BNG1"
            try:
                dec(bytes(data))
            except PacketError:
                pass
    with pytest.raises(PacketError, match="wrong size"):
        forza.Decoder()(bytes(100))
    with pytest.raises(PacketError, match="wrong version"):
        beamng.Decoder()(b"XXXX" + bytes(84))
    with pytest.raises(PacketError, match="not a motion packet"):
        pcars2.Decoder()(pcars2.encode_game_state(2))


# ---------------------------------------------------------------------------- live, end to end
def _with_lead(d, lead: float, tail: float):
    """The drive with ``lead`` s of its first sample before it and ``tail`` s of its last after it
    (the engage ramp runs on steady driving; the pause goes after the manoeuvre)."""
    dt = d.t[1] - d.t[0]
    pre = np.arange(-lead, 0.0, dt)
    post = d.t[-1] + np.arange(dt, tail, dt)
    t = np.concatenate([pre, d.t, post])
    n0, n1 = pre.size, post.size

    def ext(a):
        return np.concatenate([np.repeat(a[:1], n0, 0), a, np.repeat(a[-1:], n1, 0)])

    return t - t[0], ext(d.f), ext(d.omega), ext(d.attitude), lead


_LIVE_DRIVES = (("forza", "braking"), ("f1", "circle"), ("pcars2", "braking"), ("beamng", "circle"),
                ("outsim", "braking"))


class _LiveDrive:
    """One protocol's drive over UDP into its own ``motionbase live``: the driver started, then the
    stream sent at wall-clock pace from a thread once the driver ticks."""

    def __init__(self, tmp_path, d, kind: str) -> None:
        self.kind = kind
        t, f, w, att, _ = _with_lead(d, 5.0, 4.0)
        self.duration = t[-1]
        self.stream = list(packets(t, f, w, att, kind, pause=(t[-1] - 3.5, t[-1] + 1.0)))
        src, out = free_port(), free_port()
        self.rx = Receiver(out)
        self.log = tmp_path / f"live-{kind}.csv"
        self.port = src
        self.record = tmp_path / f"live-{kind}.pcap" if kind == "f1" else None   # live --record, one protocol
        extra = ("--record", str(self.record)) if self.record else ()
        self.proc = start_live("--source", f"{kind}:127.0.0.1:{src}", "--output", f"udp:127.0.0.1:{out}",
                               "--rate", "100", "--park-after", "1", "--log", str(self.log), *extra,
                               wait=False)
        self.said = ""
        self.stop = threading.Event()
        self.sender = threading.Thread(target=send, args=(iter(self.stream), "127.0.0.1", src),
                                       kwargs={"stop": self.stop})

    def wait_ready(self) -> None:
        self.said = wait_ready(self.proc, f"{self.kind}: ")
        self.rx.wait_for("parked")
        self.sender.start()

    def wait_done(self) -> None:
        self.rx.wait_until(lambda s: "running" in s and s[-1] == "parked" and "parking" in s,
                           f"{self.kind}: running, then parked after the pause", timeout=self.duration + 30)

    def end(self) -> str:
        self.stop.set()
        if self.sender.ident is not None:   # started
            self.sender.join()
        self.proc.send_signal(2)
        _, err = self.proc.communicate(timeout=30)
        self.rx.close()
        return err


def _judge_drive(run: _LiveDrive, manoeuvre: str, err: str) -> None:
    kind, rx = run.kind, run.rx
    assert run.proc.returncode == 0, err
    order = rx.states()
    assert order[:3] == ["parked", "engaging", "running"], order
    assert "fading" in order and order.index("fading") > order.index("running"), order
    rows = rx.rows
    running = np.array([r["state"] == "running" for r in rows])
    x = np.array([[r["h"], r["phi"], r["psi"]] for r in rows])
    tr = np.array([r["t"] for r in rows])
    if manoeuvre == "braking":   # nose down: +psi (docs/model.md)
        assert x[running, 2].max() > 0.01, x[running, 2].max()
    else:   # right-hand circle: left side down (-phi), the driver pressed outward, through its last 5 s
        k = np.flatnonzero(running)
        last = k[tr[k] > tr[k[-1]] - 5.0]
        assert x[last, 1].max() < -0.02, x[last, 1].max()
    machine = machine_for(Parameters())
    acc, jerk = pose_differences(tr, x)
    assert (np.abs(acc).max(0) <= 1.05 * machine.acceleration_max).all()
    assert (np.abs(jerk).max(0) <= 1.05 * machine.jerk_max).all()
    assert (sign_flip_share(tr, x, machine.jerk_max) <= 0.01).all()
    with open(run.log) as fh:
        L = list(csv.DictReader(fh))
    X = np.array([[float(r[c]) for c in ("h", "phi", "psi")] for r in L])
    DX = np.array([[float(r[c]) for c in ("dh", "dphi", "dpsi")] for r in L])
    DDX = np.array([[float(r[c]) for c in ("ddh", "ddphi", "ddpsi")] for r in L])
    violations, _ = check_motion(build_workspace(Parameters()), X, DX, DDX)
    assert not violations, [v.name for v in violations]
    if kind != "beamng":   # BeamNG paused sends nothing: lost telemetry, no drop
        assert "paused" in err, err   # the drop counted by name in the summary
    # what live says at start: a protocol never checked against a recording, F1's senses changed
    never = f"the {kind} decoder has never been checked against a recording"
    if kind == "f1":
        assert never not in run.said and "undo any sway, roll or yaw you inverted" in run.said, run.said
    else:
        assert never in run.said and "undo any sway" not in run.said, run.said
    if run.record is not None:   # live --record: scapy (not dpkt, the recorder's) reads every datagram
        from scapy.layers.inet import IP
        from scapy.utils import RawPcapReader

        with RawPcapReader(str(run.record)) as reader:
            assert reader.nano and reader.linktype == 101   # nanosecond pcap, raw IPv4
            got = [(meta.sec * 10**9 + meta.usec, IP(raw)["UDP"]) for raw, meta in reader]
        sent = [data for _, data in run.stream]
        assert len(got) > 0.5 * len(sent) and [bytes(u.payload) for _, u in got] == sent[:len(got)]
        assert {u.dport for _, u in got} == {run.port}
        gaps = np.diff([t for t, _ in got]) * 1e-9
        assert (gaps >= 0).all() and np.median(gaps) < 0.05   # arrival-timed: the 60 Hz stream's pace


def test_every_driving_protocol_drives_live(tmp_path, drives):
    """Each protocol into its own ``motionbase live``, the five at once (each stream is paced at wall
    clock and the drivers mostly wait for their ticks, so together they take the time of the longest,
    not the sum): each judged apart from the others, every failing protocol named."""
    runs = [(_LiveDrive(tmp_path, drives[m], kind), m) for kind, m in _LIVE_DRIVES]
    failures = []
    try:
        for run, _ in runs:
            run.wait_ready()
        for run, _ in runs:
            try:
                run.wait_done()
            except AssertionError as exc:
                failures.append(f"{run.kind}: {exc}")
    finally:
        errs = [run.end() for run, _ in runs]
    for (run, manoeuvre), err in zip(runs, errs, strict=True):
        try:
            _judge_drive(run, manoeuvre, err)
        except AssertionError as exc:
            first = str(exc).splitlines()[0] if str(exc) else "assertion failed"
            failures.append(f"{run.kind} ({manoeuvre}): {first}")
    assert not failures, "\n".join(failures)


def test_live_refuses_a_driving_source_it_cannot_bind():
    """A busy port: exit 2, one line, before anything moves."""
    import socket
    import subprocess
    import sys

    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    try:
        p = subprocess.run([sys.executable, "-m", "motionbase", "live", "--source", f"forza:{port}",
                            "--output", "udp:127.0.0.1:9"], capture_output=True, text=True, timeout=60,
                           env=dict(os.environ))
    finally:
        s.close()
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "forza" in p.stderr, p.stderr


def test_udp_source_makes_a_decoder_of_its_own():
    a, b = UdpSource("pcars2", "127.0.0.1", 0), UdpSource("pcars2", "127.0.0.1", 0)
    try:
        assert a.decode is not b.decode
    finally:
        a.close()
        b.close()
