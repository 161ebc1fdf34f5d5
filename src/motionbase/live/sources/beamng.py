"""BeamNG.drive / BeamNG.tech "Motion Sim" UDP protocol ``BNG1``: ``--source beamng:[HOST:]PORT``.

Read from BeamNG's documentation (documentation.beamng.com, Modding, Protocols) and the protocol's own
source in the game (``lua/vehicle/protocols/motionSim.lua``, which defines the struct, and
``lua/vehicle/protocols.lua``, which fills it): options, other, protocols, "Motion Sim". 88 bytes,
little-endian: ``char format[4] = "BNG1"``, then 21 ``f32``:

====== ================================== ============================================================
offset field                               use
====== ================================== ============================================================
4      ``posX, posY, posZ``                world position (m), not used
16     ``velX, velY, velZ``                velocity (m/s), not used
28     ``accX, accY, accZ``                "acceleration of the vehicle, gravity not included" (m/s^2)
40     ``upX, upY, upZ``                   the vehicle's up vector, not used
52     ``rollPos, pitchPos, yawPos``       rad
64     ``rollVel, pitchVel, yawVel``       rad/s
76     ``rollAcc, pitchAcc, yawAcc``       rad/s^2, not used
====== ================================== ============================================================

Axes: ``protocols.lua`` fills ``accX, Y, Z`` with the vehicle's own acceleration sensor, negated, in
the vehicle's frame (a BeamNG vehicle faces -y with z up, so the negated sensor reads x right, y
forward, z up), and gives the roll and yaw angles "negated, ... the standard for motion sims".
Taken here, and said so: acceleration x right, y forward, z up; roll, pitch and yaw positive right
side down, nose up and nose right, their rates likewise. Then ``a = (accY, accX, -accZ)``,
``(p, q, r) = (rollVel, pitchVel, yawVel)``, ``f = a - g_b(rollPos, pitchPos)``. Not checked against
a recording from the game.

The packets carry no time (``t`` is ``nan``). The protocol is sent from the physics step: the game
paused sends nothing, which fades and parks like lost telemetry.
"""

from __future__ import annotations

import struct

from ..telemetry import PacketError
from .frames import kinematic, specific_force

__all__ = ["KIND", "SIZE", "Decoder", "encode"]

KIND = "beamng"
_PACK = struct.Struct("<4s21f")
SIZE = _PACK.size   # 88
_MAGIC = b"BNG1"
_ACC, _POS, _VEL = 7, 13, 16


class Decoder:
    """``(t, f, omega)`` of one ``BNG1`` datagram."""

    def __call__(self, data: bytes):
        if len(data) != SIZE:
            if data[:4] == _MAGIC or len(data) < 4:
                raise PacketError("wrong size", f"{len(data)} bytes, a BNG1 packet has {SIZE}")
            raise PacketError("wrong version", f"format {bytes(data[:4])!r}, expected {_MAGIC!r}")
        v = _PACK.unpack(data)
        if v[0] != _MAGIC:
            raise PacketError("wrong version", f"format {v[0]!r}, expected {_MAGIC!r}")
        ax, ay, az = v[_ACC:_ACC + 3]
        roll, pitch, _ = v[_POS:_POS + 3]
        return float("nan"), specific_force((ay, ax, -az), roll, pitch), tuple(v[_VEL:_VEL + 3])


def encode(f, omega, attitude) -> bytes:
    """The ``BNG1`` datagram for specific force ``f``, rates ``omega`` (body axes) at attitude
    ``(phi, theta, psi)``: the inverse of :class:`Decoder`; unused fields zero."""
    phi, theta, psi = attitude
    a = kinematic(f, phi, theta)
    return _PACK.pack(_MAGIC, 0, 0, 0, 0, 0, 0, a[1], a[0], -a[2], 0, 0, 1,
                      phi, theta, psi, *omega, 0, 0, 0)
