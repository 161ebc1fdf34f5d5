"""Forza "Data Out" (Forza Motorsport 7 and 2023, Forza Horizon 4 to 6): ``--source forza:[HOST:]PORT``.

Read from Turn 10's *Forza Motorsport Data Out Documentation* (support.forzamotorsport.net, article
21742934024211) and the FM7 "Data Out feature details" post. One UDP datagram per frame (60 Hz in the
Motorsport games, the frame rate in Horizon), little-endian, of one of the documented sizes: "Sled"
232 bytes; "Dash" 311 (FM7), 324 (Horizon 4/5/6: 12 undocumented bytes after the Sled part), 331 (FM
2023: tyre wear and track at the end). All begin with the Sled fields used here:

====== ===================================== =======================================================
offset field                                  use
====== ===================================== =======================================================
0      ``s32 IsRaceOn``                      0 in menus, paused or race stopped: dropped as "paused"
4      ``u32 TimestampMS``                   ``t = TimestampMS / 1000`` (s)
20     ``f32 AccelerationX, Y, Z``           m/s^2, the car's local space, X right, Y up, Z forward
44     ``f32 AngularVelocityX, Y, Z``        rad/s, local space: X pitch, Y yaw, Z roll
56     ``f32 Yaw, Pitch, Roll``              rad
====== ===================================== =======================================================

Axes: the documentation names the axes (X right, Y up, Z forward: a left-handed frame) but neither
the sense of the rotations nor whether gravity is in the acceleration. Taken here, and said so: the
acceleration is the car's own, gravity not included (a car at rest reads zero), and rotations follow
the usual matrices in that frame, so a positive rotation about X turns up towards forward (nose
down), about Y forward towards right (nose right), about Z right towards up (right side up). Then

``a = (Az, Ax, -Ay)``, ``(p, q, r) = (-wZ, -wX, wY)``, roll ``phi = -Roll``, pitch ``theta = -Pitch``,
``f = a - g_b(phi, theta)`` (:mod:`motionbase.live.sources.frames`).

These signs have not been checked against a recording from a game (none can run here).
"""

from __future__ import annotations

import struct

from ..telemetry import PacketError
from .frames import kinematic, specific_force

__all__ = ["KIND", "SIZES", "Decoder", "encode"]

KIND = "forza"
#: Sled, Dash (FM7), Dash (Horizon 4-6), Dash (Motorsport 2023)
SIZES = (232, 311, 324, 331)
_HEAD = struct.Struct("<iI3f3f3f3f3f")   # IsRaceOn ... Roll: the first 68 bytes
_RACE_ON, _TIME, _ACC, _W, _YPR = 0, 1, 5, 11, 14


class Decoder:
    """``(t, f, omega)`` of one Data Out datagram (any of :data:`SIZES`)."""

    def __call__(self, data: bytes):
        if len(data) not in SIZES:
            raise PacketError("wrong size", f"{len(data)} bytes; Forza Data Out sends {SIZES}")
        v = _HEAD.unpack_from(data)
        if v[_RACE_ON] == 0:
            raise PacketError("paused", "IsRaceOn = 0 (menus, pause or race stopped)")
        ax, ay, az = v[_ACC:_ACC + 3]
        wx, wy, wz = v[_W:_W + 3]
        _, pitch, roll = v[_YPR:_YPR + 3]
        return v[_TIME] / 1000.0, specific_force((az, ax, -ay), -roll, -pitch), (-wz, -wx, wy)


def encode(t: float, f, omega, attitude, size: int = 232, race_on: bool = True) -> bytes:
    """The datagram a Forza game would send for specific force ``f`` and rates ``omega`` (body axes)
    at attitude ``(phi, theta, psi)`` (rad) and time ``t`` (s): the inverse of :class:`Decoder`,
    for tests and demonstrations; the fields not used here are zero."""
    if size not in SIZES:
        raise ValueError(f"size {size}: Forza Data Out sends {SIZES}")
    phi, theta, psi = attitude
    a = kinematic(f, phi, theta)             # body axes
    p, q, r = omega
    head = _HEAD.pack(1 if race_on else 0, int(round(t * 1000.0)) & 0xFFFFFFFF, 0.0, 0.0, 0.0,
                      a[1], -a[2], a[0], 0.0, 0.0, 0.0, -q, r, -p, psi, -theta, -phi)
    return head + bytes(size - len(head))
