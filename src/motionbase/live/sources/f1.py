"""EA Sports / Codemasters F1 (F1 23, F1 24, F1 25) UDP telemetry: ``--source f1:[HOST:]PORT``.

Read from the games' published *UDP specification* (the "Data Output from F1 23/24/25" documents
on the EA forums). Little-endian, packed. Every datagram opens with the 29-byte ``PacketHeader``
(``u16 packetFormat`` 2023/2024/2025, ``u8`` year, versions, ``u8 packetId`` at offset 6, ``u64``
session, ``f32 sessionTime`` at 15, ``u32 frameIdentifier`` at 19, ``u32`` overall frame,
``u8 playerCarIndex`` at 27, ``u8`` secondary player). Used:

- **Motion** (``packetId`` 0, 1349 bytes): ``CarMotionData[22]`` of 60 bytes each (world position
  and velocity, forward and right directions as ``i16``, then ``f32 gForceLateral,
  gForceLongitudinal, gForceVertical`` at +36 and ``f32 yaw, pitch, roll`` at +48); the player's
  car (``playerCarIndex``).
- **MotionEx** (``packetId`` 13, player car only; 217 bytes in F1 23, 237 in F1 24, 273 in F1 25):
  ``f32 angularVelocityX, Y, Z`` (rad/s, the car's local axes) at offset 173, after eight wheel
  arrays, the height of the centre of gravity and the local velocity.

Every other packet type (laps, session, car telemetry, ...) is counted as "not a motion packet".

Axes: the specification names the g-force components but not their signs or whether gravity is in
them. Taken here, and said so: they are what an accelerometer in the car reads, in g (the specific
force, so ``gForceVertical`` is 1 at rest), longitudinal positive forward, lateral positive right,
vertical positive up: ``f = G (gLong, gLat, -gVert)``. The local axes are X right, Y up, Z forward
with the rotation senses of :mod:`motionbase.live.sources.forza`: ``(p, q, r) = (-wZ, -wX, wY)``.
A Motion packet is turned into a sample with the rates of the latest MotionEx of the same or the
previous frame; without one (MotionEx off, or an older game) the rates are the differences of the
motion packet's own angles over ``sessionTime`` (``p = -d roll/dt, q = -d pitch/dt, r = d yaw/dt``,
small angles).

``t = sessionTime``. The games keep sending while paused with the session clock stopped: a Motion
packet whose ``sessionTime`` is not after the last one is dropped as "paused", so a pause fades and
parks like lost telemetry. These signs have not been checked against a recording from a game.
"""

from __future__ import annotations

import math
import struct

from ..telemetry import PacketError
from .frames import G

__all__ = ["KIND", "FORMATS", "MOTION_SIZE", "MOTION_EX_SIZES", "Decoder", "encode", "encode_motion_ex"]

KIND = "f1"
FORMATS = (2023, 2024, 2025)
_HEADER = struct.Struct("<HBBBBBQfIIBB")   # 29 bytes
_CAR = struct.Struct("<3f3f3h3h3f3f")      # 60 bytes
_CARS = 22
MOTION, MOTION_EX = 0, 13
MOTION_SIZE = _HEADER.size + _CARS * _CAR.size   # 1349
MOTION_EX_SIZES = {2023: 217, 2024: 237, 2025: 273}
_EX_W = 173                                # angularVelocityX in MotionEx
_W3 = struct.Struct("<3f")
_FMT, _ID, _TIME, _FRAME, _PLAYER = 0, 5, 7, 8, 10   # indices into the header's fields
_GLAT, _YAW = 12, 15                                 # indices into a car's fields


class Decoder:
    """``(t, f, omega)`` of the player's car from Motion packets, with MotionEx rates (module
    docstring); one per source: it remembers the last MotionEx and the last motion sample."""

    def __init__(self) -> None:
        self._ex_frame = -10
        self._ex_w = (0.0, 0.0, 0.0)
        self._last: tuple[float, float, float, float] | None = None   # t, yaw, pitch, roll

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
        if pid != MOTION:
            raise PacketError("not a motion packet", f"packetId {pid}")
        if len(data) != MOTION_SIZE:
            raise PacketError("wrong size", f"Motion packet of {len(data)} bytes, expected {MOTION_SIZE}")
        k = h[_PLAYER]
        if k >= _CARS:
            raise PacketError("malformed", f"playerCarIndex {k}")
        c = _CAR.unpack_from(data, _HEADER.size + k * _CAR.size)
        t = h[_TIME]
        glat, glong, gvert = c[_GLAT:_GLAT + 3]
        yaw, pitch, roll = c[_YAW:_YAW + 3]
        last = self._last
        if last is not None and t <= last[0] and t > last[0] - 1.0:
            raise PacketError("paused", "sessionTime stands still")
        self._last = (t, yaw, pitch, roll)
        if 0 <= h[_FRAME] - self._ex_frame <= 1:
            wx, wy, wz = self._ex_w
            w = (-wz, -wx, wy)
        elif last is not None and 0 < t - last[0] < 0.5:
            dt = t - last[0]
            dyaw = math.remainder(yaw - last[1], 2 * math.pi)
            w = (-(roll - last[3]) / dt, -(pitch - last[2]) / dt, dyaw / dt)
        else:
            w = (0.0, 0.0, 0.0)
        return t, (G * glong, G * glat, -G * gvert), w


def _header(fmt: int, pid: int, t: float, frame: int, player: int) -> bytes:
    return _HEADER.pack(fmt, fmt % 100, 1, 0, 1, pid, 0x5EED, t, frame, frame, player, 255)


def encode(t: float, f, attitude, frame: int, player: int = 0, fmt: int = 2024) -> bytes:
    """The Motion packet an F1 game would send for the player's car (index ``player``) with
    specific force ``f`` (body axes) at attitude ``(phi, theta, psi)``: the inverse of
    :class:`Decoder`; the other cars and the unused fields are zero."""
    phi, theta, psi = attitude
    car = _CAR.pack(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                    f[1] / G, f[0] / G, -f[2] / G, psi, -theta, -phi)
    cars = bytearray(_CARS * _CAR.size)
    cars[player * _CAR.size:(player + 1) * _CAR.size] = car
    return _header(fmt, MOTION, t, frame, player) + bytes(cars)


def encode_motion_ex(t: float, omega, frame: int, player: int = 0, fmt: int = 2024) -> bytes:
    """The MotionEx packet with body rates ``omega`` (``wX = -q, wY = r, wZ = -p``), the rest zero."""
    p, q, r = omega
    body = bytearray(MOTION_EX_SIZES[fmt] - _HEADER.size)
    _W3.pack_into(body, _EX_W - _HEADER.size, -q, r, -p)
    return _header(fmt, MOTION_EX, t, frame, player) + bytes(body)
