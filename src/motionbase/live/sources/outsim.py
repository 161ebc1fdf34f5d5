"""Live for Speed OutSim: ``--source outsim:[HOST:]PORT``.

Read from LFS's ``docs/OutSimPack.txt`` (and InSim.txt): with ``OutSim Opts 0`` in ``cfg.txt``,
each update sends the 64-byte ``OutSimPack`` (68 with ``OutSim ID`` set), little-endian:
``u32 Time`` (ms), ``f32 AngVel[3]`` (rad/s), ``f32 Heading, Pitch, Roll`` (rad), ``f32 Accel[3]``
(m/s^2), ``f32 Vel[3]`` (m/s), ``i32 Pos[3]`` (1 m = 65536) [, ``i32 ID``]. ``OutSim Mode 1``
sends while driving, ``2`` in replays too (choose 1: a replay would move the rig). Another game's
output that follows this layout (an "OutSim-compatible" mode) is read the same way; Codemasters'
own ``extradata`` packets are another layout and are not read here.

Axes, as the file states them: the vectors are in world axes, "X and Y axes are on the ground, Z is
up" (X right, Y forward of the unrotated car); heading anticlockwise from above (about Z), pitch
anticlockwise from the right (about X: nose up), roll anticlockwise from the front (about Y: right
side down). With the world as east (X), north (Y), up (Z), heading 0 facing north and the rotations
applied heading, then pitch, then roll (the yaw-pitch-roll sequence of :mod:`.frames` with
``psi = -Heading``, ``theta = Pitch``, ``phi = Roll``), a world vector ``(X, Y, Z)`` is
``(Y, X, -Z)`` north-east-down and ``C`` of :mod:`.frames` turns it into body axes:
``omega = C (wY, wX, -wZ)``, ``f = C (aY, aX, -aZ - g)`` (the acceleration taken as the car's own,
gravity not included; not stated by the file). Not checked against a recording from the game.

``t = Time / 1000``. OutSim keeps sending with the clock stopped while the game is paused: a packet
whose time is not after the last one is dropped as "paused", so a pause fades and parks like lost
telemetry.
"""

from __future__ import annotations

import struct

from ..telemetry import PacketError
from .frames import G, body_from_ned, to_body, to_ned

__all__ = ["KIND", "SIZES", "Decoder", "encode"]

KIND = "outsim"
_PACK = struct.Struct("<I3f3f3f3f3i")
SIZES = (_PACK.size, _PACK.size + 4)   # 64, 68 (with the OutSim ID)
_W, _HPR, _ACC = 1, 4, 7


class Decoder:
    """``(t, f, omega)`` of one OutSimPack; remembers the last time (module docstring)."""

    def __init__(self) -> None:
        self._last: int | None = None

    def __call__(self, data: bytes):
        if len(data) not in SIZES:
            raise PacketError("wrong size", f"{len(data)} bytes; OutSimPack has {SIZES[0]} or {SIZES[1]}")
        v = _PACK.unpack_from(data)
        ms = v[0]
        if self._last is not None and ms == self._last:
            raise PacketError("paused", "OutSim time stands still")
        self._last = ms
        wx, wy, wz = v[_W:_W + 3]
        heading, pitch, roll = v[_HPR:_HPR + 3]
        ax, ay, az = v[_ACC:_ACC + 3]
        C = body_from_ned(roll, pitch, -heading)
        return ms / 1000.0, to_body(C, (ay, ax, -az - G)), to_body(C, (wy, wx, -wz))


def encode(t: float, f, omega, attitude, ident: int | None = None) -> bytes:
    """The OutSimPack for specific force ``f``, rates ``omega`` (body axes) at attitude
    ``(phi, theta, psi)`` and time ``t``: the inverse of :class:`Decoder`; velocity and position
    zero."""
    phi, theta, psi = attitude
    C = body_from_ned(phi, theta, psi)
    n, e, d = to_ned(C, f)                 # specific force, north-east-down
    wn, we, wd = to_ned(C, omega)
    out = _PACK.pack(int(round(t * 1000.0)) & 0xFFFFFFFF, we, wn, -wd, -psi, theta, phi,
                     e, n, -(d + G), 0, 0, 0, 0, 0, 0)
    return out if ident is None else out + struct.pack("<i", ident)
