"""The driving sources against bytes the games sent (tests/fixtures/telemetry, provenance in its
README), judged by the game's own other fields in the same packets, never by an encoder written beside
the decoder: the fields at the offsets another project's parser asserts, the Euler angles against the
car's own direction vectors, gravity from those vectors, the lateral sense against the steering of the
cars of the same session, and (where the recordings of whole laps are at hand, ``MOTIONBASE_RECORDINGS``)
every measure of ``motionbase telemetry check`` on them."""

from __future__ import annotations

import json
import math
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
