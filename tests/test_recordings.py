"""The driving sources against bytes the games sent (tests/fixtures/telemetry, provenance in its
README), judged by the game's own other fields in the same packets, never by an encoder written beside
the decoder: the fields at the offsets another project's parser asserts, the Euler angles against the
car's own direction vectors, gravity from those vectors, the lateral sense against the steering of the
cars of the same session, and (where the recordings of whole laps are at hand, ``MOTIONBASE_RECORDINGS``)
every measure of ``motionbase telemetry check`` on them."""

from __future__ import annotations

import json
import math
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from motionbase.live.sources import f1
from motionbase.live.sources.frames import G
from motionbase.live.telemetry import PacketError

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "telemetry"
_PLAYER = 27   # the header's playerCarIndex byte


def _mocks(year: int, pid: int) -> list[dict]:
    rows = [json.loads(line) for line in (FIXTURES / "f1" / f"f1_{year}.jsonl").read_text().splitlines()]
    return [r for r in rows if r["packet_id"] == pid]


def _as_car(data: bytes, k: int) -> bytes:
    """The same packet read as car ``k``'s (only the header's player index changes)."""
    b = bytearray(data)
    b[_PLAYER] = k
    return bytes(b)


def _cars(year: int):
    """``(car index, the decoder's sample and fields, the mock's asserted car)`` of every car in the
    year's captured Motion packets."""
    for m in _mocks(year, f1.MOTION):
        data = bytes.fromhex(m["bytes_hex"])
        for k, car in enumerate(m["asserted"]["m_carMotionData"]):
            dec = f1.Decoder()
            t, f, w = dec(_as_car(data, k))
            yield k, (t, f, w, dec.fields), car


@pytest.mark.parametrize("year", [2023, 2024, 2025])
def test_f1_reads_the_fields_another_parser_asserts(year):
    """Every car of the captured Motion packets: the angles as asserted by z0mt3c/f1-telemetry-client's
    own parse of the same bytes, and the specific force built from its asserted g-forces and vectors."""
    n = 0
    for _, (_, f, _, fields), car in _cars(year):
        assert fields["angles"] == pytest.approx((car["m_yaw"], car["m_pitch"], car["m_roll"]), abs=0)
        fwd = np.array([car[f"m_worldForwardDir{a}"] for a in "XYZ"]) / 32767
        right = np.array([car[f"m_worldRightDir{a}"] for a in "XYZ"]) / 32767
        up = np.cross(right, fwd)
        expect = G * np.array([car["m_gForceLongitudinal"] + fwd[1], right[1] - car["m_gForceLateral"],
                               -(car["m_gForceVertical"] + up[1])])
        np.testing.assert_allclose(f, expect, rtol=0, atol=1e-6)
        n += 1
    assert n == 22


@pytest.mark.parametrize("year", [2023, 2024, 2025])
def test_f1_angles_and_axes_agree_with_the_cars_own_vectors(year):
    """The senses the decoder takes, on every car on track (non-zero vectors) of the real packets:
    ``yaw = atan2(f_X, f_Z)``, ``pitch = -asin f_Y``, ``roll = asin(-r_Y / cos pitch)`` to the i16
    vectors' resolution; the car's up vector ``r x f`` points up (the world is right-handed with Y up);
    a car that moves moves along its forward vector; gravity's share of ``f_x`` and ``f_y`` is ``G``
    times the vertical components of the forward and right vectors within 1e-3 m/s^2."""
    seen = 0
    for _, (_, f, _, fields), car in _cars(year):
        fwd, right, up = (np.array(fields[k]) for k in ("forward", "right", "up"))
        if not np.linalg.norm(fwd) > 0.9:
            continue   # an empty slot
        seen += 1
        yaw, pitch, roll = fields["angles"]
        assert math.remainder(yaw - math.atan2(fwd[0], fwd[2]), 2 * math.pi) == pytest.approx(0, abs=2e-4)
        assert pitch == pytest.approx(-math.asin(fwd[1]), abs=2e-4)
        assert roll == pytest.approx(math.asin(-right[1] / math.cos(pitch)), abs=2e-4)
        assert up[1] > 0.9
        if fields["speed"] > 5:
            assert np.dot(fields["velocity"], fwd) > 0.9 * fields["speed"]
        kin = G * np.array([car["m_gForceLongitudinal"], -car["m_gForceLateral"]])
        np.testing.assert_allclose(np.array(f[:2]) - kin, G * np.array([fwd[1], right[1]]), atol=1e-3)
    assert seen >= {2023: 20, 2024: 20, 2025: 7}[year]   # the cars on track in each capture


def _pitsngiggles_motion_2024() -> bytes:
    """pits-n-giggles' F1 23/24/25 Motion body (a game packet without its header, README) behind an
    F1 24 header of our own: player car 0, session time 1 s, frame 1."""
    for line in (FIXTURES / "f1" / "pitsngiggles_actual_payloads.jsonl").read_text().splitlines():
        r = json.loads(line)
        if r["packet_id"] == f1.MOTION and 2024 in r["game_formats"]:
            return struct.pack("<HBBBBBQfIIBB", 2024, 24, 1, 0, 1, f1.MOTION, 1, 1.0, 1, 1, 0, 255) \
                + bytes.fromhex(r["payload_hex"])
    raise AssertionError("no F1 24 Motion body in pitsngiggles_actual_payloads.jsonl")


def test_f1_parked_cars_feel_one_g():
    """Every car standing still (world speed below 0.5 m/s) in the captured Motion packets of two
    projects (z0mt3c's F1 24 session, pits-n-giggles' F1 23/24/25 body): |f| within 0.5 m/s^2 of g
    (the old decoder gave 0.000-0.001: the game's g-forces exclude gravity), and the force that gravity
    alone gives, with its vertical part below: -g times the car's up vector's vertical component, the
    vector the game sends (not the decoded angles)."""
    packets = [bytes.fromhex(m["bytes_hex"]) for m in _mocks(2024, f1.MOTION)] + [_pitsngiggles_motion_2024()]
    parked = []
    for data in packets:
        for k in range(22):
            dec = f1.Decoder()
            _, f, _ = dec(_as_car(data, k))
            if np.linalg.norm(dec.fields["forward"]) > 0.9 and dec.fields["speed"] < 0.5:
                parked.append((np.linalg.norm(f), f[2], dec.fields["up"][1]))
    parked = np.array(parked)
    assert len(parked) >= 15   # 8 cars in z0mt3c's packet, 10 in pits-n-giggles'
    assert np.abs(parked[:, 0] - G).max() < 0.5
    assert (parked[:, 1] < -0.95 * G).all() and (parked[:, 2] > 0.99).all()


def test_f1_lateral_force_points_the_way_the_driver_steers():
    """F1 25's captured Motion and CarTelemetry packets of one session, two frames apart: every car
    cornering (above 15 m/s, |steer| > 0.1) has ``f_y`` with the sign of its steering (the game's
    ``gForceLateral`` is positive to the left: the old decoder had it the other way), and its
    telemetry speed is its Motion speed (the two packets are the same moment)."""
    motion = bytes.fromhex(_mocks(2025, f1.MOTION)[0]["bytes_hex"])
    tel = bytes.fromhex(_mocks(2025, f1.TELEMETRY)[0]["bytes_hex"])
    checked = 0
    for k in range(22):
        dec = f1.Decoder()
        with pytest.raises(PacketError, match="not a motion packet"):
            dec(_as_car(tel, k))
        _, f, _ = dec(_as_car(motion, k))
        v, steer = dec.fields["speed"], dec.fields["steer"]
        if v > 15 and abs(steer) > 0.1:
            assert np.sign(f[1]) == np.sign(steer), (k, f, steer)
            assert dec.fields["speed_kmh"] == pytest.approx(3.6 * v, abs=3)
            checked += 1
    assert checked >= 4


def test_f1_motion_ex_of_a_spectator_is_not_the_players():
    """The F1 25 capture is a spectator's (playerCarIndex 255): its Motion packet names no car to
    follow and is refused as malformed, not read as some car's."""
    data = bytes.fromhex(_mocks(2025, f1.MOTION)[0]["bytes_hex"])
    assert data[_PLAYER] == 255
    with pytest.raises(PacketError, match="playerCarIndex"):
        f1.Decoder()(data)


def test_f1_motion_ex_sizes_of_the_real_games():
    """The captured MotionEx packets have the sizes the decoder expects for their format, and their
    angular velocity is read at offset 173 (as the other parser asserts)."""
    for year in (2023, 2024, 2025):
        for m in _mocks(year, f1.MOTION_EX):
            data = bytes.fromhex(m["bytes_hex"])
            assert len(data) == f1.MOTION_EX_SIZES[year]
            w = struct.unpack_from("<3f", data, 173)
            a = m["asserted"]
            assert w == pytest.approx(tuple(a[f"m_angularVelocity{x}"] for x in "XYZ"), abs=0)


# ------------------------------------------------------------------ recorded sessions, where at hand
#: a folder of pcap captures of F1 23/24 sessions (not shipped: the recordings this was measured on carry
#: no licence; docs/drive.md names them). Where it is not set these tests skip.
RECORDINGS = os.environ.get("MOTIONBASE_RECORDINGS")
_needs_recordings = pytest.mark.skipif(not RECORDINGS, reason="MOTIONBASE_RECORDINGS names no folder of "
                                       "recorded F1 sessions (pcap)")


def _sessions():
    from motionbase.live.check import decode_capture
    from motionbase.live.pcap import read_datagrams

    paths = sorted(Path(RECORDINGS).glob("*.pcap"))
    assert paths, f"no *.pcap in {RECORDINGS}"
    return [(p, read_datagrams(p)) for p in paths], decode_capture


@_needs_recordings
def test_recorded_f1_sessions_meet_every_measure():
    """The issue's measures on every recorded session pooled: parked |f| within 0.5 of g; on straights
    the median fz within 1.5 of -g and 75 % within 2.5; in corners (> 15 m/s, |steer| > 0.1, the
    game's CarTelemetry at most two frames old) fy and r with the steering's sign on 95 %; the two rate
    paths with one sign on 95 % where both exceed 0.05 rad/s; |fy| / (v |r|) median within 15 % of 1;
    pitch with the sign of the climb."""
    sessions, decode_capture = _sessions()
    f, w, v, steer, lag, ex, ang = [], [], [], [], [], [], []
    caps = [decode_capture(datagrams, "f1") for _, datagrams in sessions]
    for cap in caps:
        f.append(cap.f)
        w.append(cap.omega)
        v.append(cap.column("speed"))
        steer.append(cap.column("steer"))
        lag.append(cap.column("frame") - cap.column("input_frame"))
        ex.append(cap.column("rates_motion_ex", 3))
        ang.append(cap.column("rates_angles", 3))
    f, w, v, steer, lag, ex, ang = (np.concatenate(a) for a in (f, w, v, steer, lag, ex, ang))
    parked = v < 0.5
    assert parked.sum() >= 10 and np.abs(np.linalg.norm(f[parked], axis=1) - G).max() < 0.5
    straight = (v > 15) & (np.abs(steer) < 0.05)
    assert abs(np.median(f[straight, 2]) + G) < 1.5 and np.mean(np.abs(f[straight, 2] + G) < 2.5) >= 0.75
    corner = (v > 15) & (np.abs(steer) > 0.1) & (lag <= 2)
    assert corner.sum() >= 20
    assert np.mean(np.sign(f[corner, 1]) == np.sign(steer[corner])) >= 0.95
    assert np.mean(np.sign(w[corner, 2]) == np.sign(steer[corner])) >= 0.95
    both = np.isfinite(ex).all(1) & np.isfinite(ang).all(1)
    big = both[:, None] & (np.abs(ex) > 0.05) & (np.abs(ang) > 0.05)
    assert big.sum() >= 30 and np.mean(np.sign(ex[big]) == np.sign(ang[big])) >= 0.95
    rated = corner & (np.abs(w[:, 2]) > 0.02)
    assert abs(np.median(np.abs(f[rated, 1]) / (v[rated] * np.abs(w[rated, 2]))) - 1) < 0.15
    # pitch against the climb of the game's own world velocity (Y up): the same sign where the road
    # climbs or falls by more than 0.01 rad (99 % of 124 samples measured)
    vel = np.concatenate([cap.column("velocity", 3) for cap in caps])
    theta = np.concatenate([cap.column("attitude", 3)[:, 1] for cap in caps])
    moving = v > 10
    climb = np.arcsin(vel[moving, 1] / v[moving])
    steep = np.abs(climb) > 0.01
    assert steep.sum() >= 50 and np.mean(np.sign(theta[moving][steep]) == np.sign(climb[steep])) >= 0.95


@_needs_recordings
def test_the_sign_check_passes_on_recorded_sessions_and_fails_on_each_flip():
    """telemetry check on every recorded session passes; with the lateral, longitudinal or vertical
    g-force, or gravity (1 g added to the vertical g-force), flipped in the bytes of the player's car,
    the check fails on the pooled sessions naming that channel's correction."""
    from motionbase.live.check import check_signs, correction_for
    from motionbase.live.pcap import Datagram

    sessions, decode_capture = _sessions()
    for path, datagrams in sessions:
        verdicts = check_signs(decode_capture(datagrams, "f1"))
        assert all(v.passed is not False for v in verdicts), (path, [v.line("f1") for v in verdicts])

    def flipped(datagrams, what):
        out = []
        for d in datagrams:
            b = bytearray(d.payload)
            if len(b) == f1.MOTION_SIZE and b[6] == f1.MOTION:
                off = 29 + 60 * b[_PLAYER] + {"fy": 36, "fx": 40, "fz": 44, "gravity": 44}[what]
                g = struct.unpack_from("<f", b, off)[0]
                struct.pack_into("<f", b, off, g + 1.0 if what == "gravity" else -g)
            out.append(Datagram(d.t_ns, d.src, d.dst, bytes(b)))
        return out

    for what, expect in (("fx", ("fx",)), ("fy", ("fy",)), ("fz", ("fz",)), ("gravity", ())):
        for path, datagrams in sessions:
            verdicts = check_signs(decode_capture(flipped(datagrams, what), "f1"))
            fix = correction_for(verdicts)
            assert fix is not None and set(fix.invert) == set(expect), \
                (path, what, [v.line("f1") for v in verdicts])
            assert fix.gravity == ("remove" if what == "gravity" else "as-decoded")


@_needs_recordings
def test_the_sign_check_names_each_rate_flipped_in_the_bytes_of_the_recorded_sessions():
    """MotionEx's angular velocity reflected about the car's forward, right or up vector (the latest
    Motion packet's) in the bytes of every recorded session: the check on the sessions pooled fails on
    that rate and names its correction (a session alone has too few MotionEx samples to judge: the
    recorder dropped most of them)."""
    from motionbase.live.check import DecodedCapture, check_signs, correction_for
    from motionbase.live.pcap import Datagram

    sessions, decode_capture = _sessions()

    def flipped(datagrams, axis):
        out, axes = [], None
        for d in datagrams:
            b = bytearray(d.payload)
            if len(b) == f1.MOTION_SIZE and b[6] == f1.MOTION:
                car = 29 + 60 * b[_PLAYER]
                fwd = np.array(struct.unpack_from("<3h", b, car + 24)) / 32767
                right = np.array(struct.unpack_from("<3h", b, car + 30)) / 32767
                axes = {"p": fwd, "q": right, "r": np.cross(right, fwd)}
            elif b[6] == f1.MOTION_EX and axes is not None and len(b) == f1.MOTION_EX_SIZES[2024]:
                a = axes[axis] / np.linalg.norm(axes[axis])
                w = np.array(struct.unpack_from("<3f", b, 173))
                struct.pack_into("<3f", b, 173, *(w - 2 * (w @ a) * a))
            out.append(Datagram(d.t_ns, d.src, d.dst, bytes(b)))
        return out

    def pooled(caps):
        return DecodedCapture("f1", np.concatenate([c.t_ns for c in caps]),
                              np.concatenate([c.game_t for c in caps]), np.concatenate([c.f for c in caps]),
                              np.concatenate([c.omega for c in caps]), sum((c.fields for c in caps), []),
                              sum((c.dropped for c in caps), []))

    base = {v.channel: v for v in check_signs(pooled([decode_capture(d, "f1") for _, d in sessions]))}
    for axis in ("p", "q", "r"):
        assert base[axis].passed is True, base[axis].line("f1")
        verdicts = check_signs(pooled([decode_capture(flipped(d, axis), "f1") for _, d in sessions]))
        by = {v.channel: v for v in verdicts}
        assert by[axis].passed is False, by[axis].line("f1")
        fix = correction_for(verdicts)
        assert fix is not None and axis in fix.invert, [v.line("f1") for v in verdicts]
