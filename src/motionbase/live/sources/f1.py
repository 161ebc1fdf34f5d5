"""EA Sports / Codemasters F1 (F1 23, F1 24, F1 25) UDP telemetry: ``--source f1:[HOST:]PORT``.

Read from the games' published *UDP specification* (the "Data Output from F1 23/24/25" documents on
the EA forums); the axes and senses below were measured on bytes the games sent (``CHECKED``).
Little-endian, packed. Every datagram opens with the 29-byte ``PacketHeader`` (``u16 packetFormat``
2023/2024/2025, ``u8`` year, versions, ``u8 packetId`` at offset 6, ``u64`` session, ``f32
sessionTime`` at 15, ``u32 frameIdentifier`` at 19, ``u32`` overall frame, ``u8 playerCarIndex`` at
27, ``u8`` secondary player). Used:

- **Motion** (``packetId`` 0, 1349 bytes): ``CarMotionData[22]`` of 60 bytes each: ``f32
  worldPosition[3]``, ``worldVelocity[3]`` (m/s), ``i16 worldForwardDir[3], worldRightDir[3]`` (unit
  vectors times 32767), ``f32 gForceLateral, gForceLongitudinal, gForceVertical`` (at +36) and ``f32
  yaw, pitch, roll`` (at +48); the player's car (``playerCarIndex``).
- **MotionEx** (``packetId`` 13, player car only; 217 bytes in F1 23, 237 in F1 24, 273 in F1 25):
  ``f32 angularVelocity[3]`` (rad/s) at offset 173.
- **CarTelemetry** (``packetId`` 6, 1352 bytes): the player's ``u16 speed`` (km/h), ``f32 throttle,
  steer, brake`` (steer -1 full left .. +1 full right), kept as the game's own fields (:attr:`Decoder.fields`)
  for ``motionbase telemetry check``; not a sample.

Every other packet type is counted as "not a motion packet".

Axes, as the recordings show them. The world frame is right-handed with ``Y`` up; the car's up vector
is ``u = r x f`` of its right and forward vectors. The g-forces are the car's kinematic acceleration
in g without gravity (parked they read 0): longitudinal positive forward, **lateral positive to the
left**, vertical positive up. Gravity is added from the car's own vectors, so the specific force in
the cockpit's body axes (x forward, y right, z down) is

``f = G (gLong + f_Y, -gLat + r_Y, -gVert - u_Y)``

(``f_Y, r_Y, u_Y`` the vertical components; level at rest ``(0, 0, -G)``). MotionEx's angular velocity
is in the **world** axes (not the car's), so the body rates are its projections
``p = w . f, q = w . r, r = -w . u``. The angles: ``yaw = atan2(f_X, f_Z)`` grows turning left,
``pitch = -asin f_Y`` grows nose down, ``roll`` grows right side down: aerospace ``psi = -yaw,
theta = -pitch, phi = roll``. A Motion packet takes the rates of the latest MotionEx of the same or the
previous frame; without one (MotionEx off) the rates come from the differences of the packet's angles
over ``sessionTime`` through the Euler kinematics (``p = phi' - psi' sin theta``,
``q = theta' cos phi + psi' sin phi cos theta``, ``r = psi' cos phi cos theta - theta' sin phi``).

``t = sessionTime``. The games keep sending while paused with the session clock stopped: a Motion
packet whose ``sessionTime`` is not after the last one is dropped as "paused", so a pause fades and
parks like lost telemetry.

Until this was measured (2026-12), the decoder took the g-forces as an accelerometer's (gravity in
them), the lateral force positive right and ``r = +wY`` in the car's axes: a rig driven from F1 got no
gravity and leaned into every corner (CHANGELOG.md).
"""

from __future__ import annotations

import math
import struct

from ..telemetry import PacketError
from .frames import G, body_from_ned, kinematic

__all__ = ["KIND", "FORMATS", "CHECKED", "MOTION_SIZE", "MOTION_EX_SIZES", "TELEMETRY_SIZE", "Decoder",
           "encode", "encode_motion_ex", "encode_telemetry"]

KIND = "f1"
FORMATS = (2023, 2024, 2025)
#: what the axes and senses were checked against (docs/drive.md's protocol table)
CHECKED = ("F1 23 and F1 24: single captured packets (github.com/z0mt3c/f1-telemetry-client, MIT, "
           "tests/fixtures/telemetry) and five recorded F1 24 sessions (checked locally, not "
           "redistributable); F1 25: one captured session's packets only (lateral sense, gravity)")
_HEADER = struct.Struct("<HBBBBBQfIIBB")   # 29 bytes
_CAR = struct.Struct("<3f3f3h3h3f3f")      # 60 bytes
_CARS = 22
MOTION, TELEMETRY, MOTION_EX = 0, 6, 13
MOTION_SIZE = _HEADER.size + _CARS * _CAR.size   # 1349
TELEMETRY_SIZE = _HEADER.size + _CARS * 60 + 3   # 1352
MOTION_EX_SIZES = {2023: 217, 2024: 237, 2025: 273}
_EX_W = 173                                # angularVelocity[3] in MotionEx
_W3 = struct.Struct("<3f")
_TEL = struct.Struct("<Hfff")              # speed (km/h), throttle, steer, brake: a car's first 14 bytes
_TEL_CAR = 60
_UNIT = 32767.0                            # the i16 direction vectors' scale
_FMT, _ID, _TIME, _FRAME, _PLAYER = 0, 5, 7, 8, 10   # indices into the header's fields
_VEL, _FWD, _RIGHT, _GLAT, _YAW = 3, 6, 9, 12, 15    # indices into a car's fields


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class Decoder:
    """``(t, f, omega)`` of the player's car from Motion packets, with MotionEx rates (module
    docstring); one per source: it remembers the last MotionEx, the last motion sample and the last
    CarTelemetry. :attr:`fields` holds the game's own other fields of the last sample (speed, world
    velocity and height, the car's axes, the latest steer, throttle and brake, the rate path)."""

    def __init__(self) -> None:
        self._ex_frame = -10
        self._ex_w = (0.0, 0.0, 0.0)
        self._last: tuple[float, float, float, float] | None = None   # t, yaw, pitch, roll
        self._input: dict = {}
        self.fields: dict = {}

    def __call__(self, data: bytes):
        if len(data) < _HEADER.size:
            raise PacketError("wrong size", f"{len(data)} bytes is shorter than the F1 packet header")
        h = _HEADER.unpack_from(data)
        if h[_FMT] not in FORMATS:
            raise PacketError("wrong version", f"packetFormat {h[_FMT]}, expected one of {FORMATS}")
        pid = h[_ID]
        if pid == MOTION_EX:
            if len(data) != MOTION_EX_SIZES[h[_FMT]]:
                raise PacketError("wrong size", f"MotionEx of {len(data)} bytes")
            self._ex_frame = h[_FRAME]
            self._ex_w = _W3.unpack_from(data, _EX_W)
            raise PacketError("not a motion packet", "MotionEx kept for the next Motion packet")
        if pid == TELEMETRY and len(data) == TELEMETRY_SIZE and h[_PLAYER] < _CARS:
            speed, throttle, steer, brake = _TEL.unpack_from(data, _HEADER.size + h[_PLAYER] * _TEL_CAR)
            self._input = {"speed_kmh": float(speed), "throttle": throttle, "steer": steer, "brake": brake,
                           "input_frame": h[_FRAME]}
            raise PacketError("not a motion packet", "CarTelemetry: the driver's inputs kept")
        if pid != MOTION:
            raise PacketError("not a motion packet", f"packetId {pid}")
        if len(data) != MOTION_SIZE:
            raise PacketError("wrong size", f"Motion packet of {len(data)} bytes, expected {MOTION_SIZE}")
        k = h[_PLAYER]
        if k >= _CARS:
            raise PacketError("malformed", f"playerCarIndex {k}")
        c = _CAR.unpack_from(data, _HEADER.size + k * _CAR.size)
        t = h[_TIME]
        last = self._last
        if last is not None and t <= last[0] and t > last[0] - 1.0:
            raise PacketError("paused", "sessionTime stands still")
        fwd = tuple(v / _UNIT for v in c[_FWD:_FWD + 3])
        right = tuple(v / _UNIT for v in c[_RIGHT:_RIGHT + 3])
        up = _cross(right, fwd)
        glat, glong, gvert = c[_GLAT:_GLAT + 3]
        yaw, pitch, roll = c[_YAW:_YAW + 3]
        self._last = (t, yaw, pitch, roll)
        f = (G * (glong + fwd[1]), G * (right[1] - glat), -G * (gvert + up[1]))
        by_angles = None
        if last is not None and 0 < t - last[0] < 0.5:
            dt = t - last[0]
            phi, theta = roll, -pitch
            dphi = (roll - last[3]) / dt
            dtheta = -(pitch - last[2]) / dt
            dpsi = -math.remainder(yaw - last[1], 2 * math.pi) / dt
            sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
            by_angles = (dphi - dpsi * st, dtheta * cf + dpsi * sf * ct, dpsi * cf * ct - dtheta * sf)
        by_ex = None
        if 0 <= h[_FRAME] - self._ex_frame <= 1:
            w = self._ex_w
            by_ex = (_dot(w, fwd), _dot(w, right), -_dot(w, up))
        omega = by_ex or by_angles or (0.0, 0.0, 0.0)
        vel = c[_VEL:_VEL + 3]
        self.fields = {"speed": math.sqrt(_dot(vel, vel)), "velocity": vel, "height": c[1], "forward": fwd,
                       "right": right, "up": up, "frame": h[_FRAME], "format": h[_FMT],
                       "rates_motion_ex": by_ex, "rates_angles": by_angles,
                       "rates_from": "MotionEx" if by_ex else ("angles" if by_angles else "none"),
                       "angles": (yaw, pitch, roll), "attitude": (roll, -pitch, -yaw), **self._input}
        return t, f, omega


def _header(fmt: int, pid: int, t: float, frame: int, player: int) -> bytes:
    return _HEADER.pack(fmt, fmt % 100, 1, 0, 1, pid, 0x5EED, t, frame, frame, player, 255)


def _world(v) -> tuple[float, float, float]:
    """A north-east-down vector in the game's world axes (``X`` west, ``Y`` up, ``Z`` north: the
    right-handed frame in which the recordings' ``yaw = atan2(f_X, f_Z)`` grows turning left)."""
    return (-v[1], -v[2], v[0])


def _axes(attitude):
    """The car's forward, right and up vectors in world axes at aerospace ``(phi, theta, psi)``."""
    C = body_from_ned(*attitude)
    fwd, right, down = (_world(C[i]) for i in range(3))
    return fwd, right, (-down[0], -down[1], -down[2])


def encode(t: float, f, attitude, frame: int, player: int = 0, fmt: int = 2024,
           velocity=(0.0, 0.0, 0.0)) -> bytes:
    """The Motion packet an F1 game would send for the player's car (index ``player``) with specific
    force ``f`` (body axes) at attitude ``(phi, theta, psi)``, in the senses of the module docstring;
    the other cars and the unused fields are zero. For ``motionbase drive --send`` and the tests'
    end-to-end runs; the decoder's senses are checked against bytes the games sent, not against this."""
    phi, theta, psi = attitude
    fwd, right, _ = _axes(attitude)
    a = kinematic(f, phi, theta)
    car = _CAR.pack(0, 0, 0, *velocity, *(round(v * _UNIT) for v in fwd), *(round(v * _UNIT) for v in right),
                    -a[1] / G, a[0] / G, -a[2] / G, -psi, -theta, phi)
    cars = bytearray(_CARS * _CAR.size)
    cars[player * _CAR.size:(player + 1) * _CAR.size] = car
    return _header(fmt, MOTION, t, frame, player) + bytes(cars)


def encode_motion_ex(t: float, omega, frame: int, player: int = 0, fmt: int = 2024,
                     attitude=(0.0, 0.0, 0.0)) -> bytes:
    """The MotionEx packet with body rates ``omega`` at ``attitude``: the angular velocity in world
    axes, ``w = p f + q r - r u``; the rest zero."""
    p, q, r = omega
    fwd, right, up = _axes(attitude)
    w = tuple(p * fwd[i] + q * right[i] - r * up[i] for i in range(3))
    body = bytearray(MOTION_EX_SIZES[fmt] - _HEADER.size)
    _W3.pack_into(body, _EX_W - _HEADER.size, *w)
    return _header(fmt, MOTION_EX, t, frame, player) + bytes(body)


def encode_telemetry(t: float, speed: float, steer: float, frame: int, player: int = 0, fmt: int = 2024,
                     throttle: float = 0.0, brake: float = 0.0) -> bytes:
    """The CarTelemetry packet with the player's ``speed`` (m/s), ``steer`` (-1 left .. +1 right),
    ``throttle`` and ``brake``; the rest zero."""
    body = bytearray(TELEMETRY_SIZE - _HEADER.size)
    _TEL.pack_into(body, player * _TEL_CAR, min(65535, round(speed * 3.6)), throttle, steer, brake)
    return _header(fmt, TELEMETRY, t, frame, player) + bytes(body)
