"""Project CARS 2 and Automobilista 2 UDP ("Project CARS 2" protocol): ``--source pcars2:[HOST:]PORT``.

Read from Slightly Mad Studios' *SMS_UDP_Definitions.hpp* (protocol version 2, "patch 5"), as
published with the game and reproduced by its readers (e.g. MacManley/project-cars-2-udp). Little-
endian. Every datagram opens with the 12-byte ``PacketBase`` (``u32`` packet number, ``u32``
category packet number, ``u8`` partial index, ``u8`` partial count, ``u8 mPacketType`` at offset
10, ``u8`` version). Used:

- **Telemetry** (type 0, 559 bytes), the viewed car: ``f32 sOrientation[3]`` at 52 (Euler angles,
  rad), ``sAngularVelocity[3]`` at 88 (rad/s) and ``sLocalAcceleration[3]`` at 100 (m/s^2), in the
  car's local axes.
- **Game state** (type 4, 24 bytes): the low three bits of ``mGameState`` (offset 14); anything but
  2 (``GAME_INGAME_PLAYING``: menus 1, paused 3, in a menu with time ticking 4, restarting 5,
  replays 6 and 7) drops the telemetry that follows as "paused" until the state is 2 again.

Every other packet type is counted as "not a motion packet". The packets carry no simulator time
(``t`` is ``nan``: the arrival time orders them).

Axes: the local frame is the one the game inherits from the ISI/gMotor engine, +x out of the left
side, +y up, +z out of the back (rFactor 2's ``InternalsPlugin.hpp`` documents it for the same
ancestry; lmirel/mfc's notes for this packet: ``sLocalAcceleration[2]`` negative accelerating,
positive braking, ``[0]`` positive in a left turn). Taken here, and said so: the acceleration is the
car's own, gravity not included, and rotations follow the usual matrices in that frame (about x: up
towards back, nose up; about y: back towards left, nose right; about z: left towards up, right side
down). Then ``a = (-az, -ax, -ay)``, ``(p, q, r) = (wz, wx, wy)``, pitch ``theta = o[0]``, roll
``phi = o[2]``, ``f = a - g_b(phi, theta)``. Not checked against a recording from a game.
"""

from __future__ import annotations

import struct

from ..telemetry import PacketError
from .frames import kinematic, specific_force

__all__ = ["KIND", "TELEMETRY_SIZE", "GAME_STATE_SIZE", "PLAYING", "Decoder", "encode", "encode_game_state"]

KIND = "pcars2"
TELEMETRY, GAME_STATE = 0, 4
TELEMETRY_SIZE, GAME_STATE_SIZE = 559, 24
PLAYING = 2
_BASE = struct.Struct("<IIBBBB")
_V3 = struct.Struct("<3f")
_ORIENT, _W, _ACC, _STATE = 52, 88, 100, 14


class Decoder:
    """``(t, f, omega)`` of one Telemetry packet; remembers the last game state (module docstring)."""

    def __init__(self) -> None:
        self.state = PLAYING

    def __call__(self, data: bytes):
        if len(data) < _BASE.size:
            raise PacketError("wrong size", f"{len(data)} bytes is shorter than the packet base")
        kind = data[10]
        if kind == GAME_STATE:
            if len(data) != GAME_STATE_SIZE:
                raise PacketError("wrong size", f"game state packet of {len(data)} bytes")
            self.state = data[_STATE] & 0x7
            raise PacketError("not a motion packet", "game state kept")
        if kind != TELEMETRY:
            raise PacketError("not a motion packet", f"packet type {kind}")
        if len(data) != TELEMETRY_SIZE:
            raise PacketError("wrong size",
                              f"telemetry packet of {len(data)} bytes, expected {TELEMETRY_SIZE}")
        if self.state != PLAYING:
            raise PacketError("paused", f"game state {self.state}, not playing")
        o0, _, o2 = _V3.unpack_from(data, _ORIENT)
        wx, wy, wz = _V3.unpack_from(data, _W)
        ax, ay, az = _V3.unpack_from(data, _ACC)
        return float("nan"), specific_force((-az, -ax, -ay), o2, o0), (wz, wx, wy)


def encode(f, omega, attitude, number: int = 0) -> bytes:
    """The Telemetry packet for specific force ``f``, rates ``omega`` (body axes) at attitude
    ``(phi, theta, psi)``: the inverse of :class:`Decoder`; unused fields zero."""
    phi, theta, psi = attitude
    a = kinematic(f, phi, theta)
    p, q, r = omega
    buf = bytearray(TELEMETRY_SIZE)
    _BASE.pack_into(buf, 0, number, number, 1, 1, TELEMETRY, 2)
    _V3.pack_into(buf, _ORIENT, theta, psi, phi)
    _V3.pack_into(buf, _W, q, r, p)
    _V3.pack_into(buf, _ACC, -a[1], -a[2], -a[0])
    return bytes(buf)


def encode_game_state(state: int, number: int = 0) -> bytes:
    """A game state packet (``state`` 2: playing, 3: paused, 1: menus)."""
    buf = bytearray(GAME_STATE_SIZE)
    _BASE.pack_into(buf, 0, number, number, 1, 1, GAME_STATE, 2)
    buf[_STATE] = state & 0x7
    return bytes(buf)
