"""Telemetry packets in: FlightGear's native FDM packet, X-Plane's ``DATA`` rows, JSON.

Each decoder turns one datagram into the cueing inputs of :mod:`motionbase.cueing`: the
specific force at the pilot's head ``f`` (m/s^2, aircraft body axes x forward, y right, z
down; level flight ``(0, 0, -9.81)``), the body rates ``omega = (p, q, r)`` (rad/s) and,
when the packet carries one, the simulator's time ``t`` (s; ``nan`` otherwise). A datagram
that is not the protocol's raises :class:`PacketError` whose ``reason`` is the name the
drop is counted under.

- **FGNetFDM** (FlightGear ``--native-fdm=socket,out,...``; JSBSim's output directive
  ``<output type="FLIGHTGEAR" protocol="UDP" port="..." rate="60"/>``): the struct of
  ``net_fdm.hxx``, version 24, 408 bytes, network byte order. ``f`` is ``A_X/Y/Z_pilot``
  (ft/s^2, body axes, at the pilot) times 0.3048. The packet carries the Euler angles
  ``phi, theta`` and Euler-angle rates, not body rates, so
  ``p = dphi - dpsi sin(theta)``, ``q = dtheta cos(phi) + dpsi sin(phi) cos(theta)``,
  ``r = -dtheta sin(phi) + dpsi cos(phi) cos(theta)`` (the kinematic equations of the
  3-2-1 Euler angles, e.g. Stevens & Lewis, *Aircraft Control and Simulation*, eq. 1.4-4).
- **X-Plane** ``DATA`` (Settings, Data Output, "send network data output"): ``b"DATA"``, one
  byte, then rows of an ``int32`` index and eight ``float32`` (little-endian). Used: row 4
  (``Mach, VVI, g-load``: normal, axial and side load factors in values 5-7), row 16 (angular
  velocities ``Q, P, R`` in rad/s) and row 17 (pitch, roll, heading in deg, kept for the
  log). ``f = g (G_axial, G_side, -G_normal)``; the sign of the axial and side loads follows
  X-Plane's datarefs ``g_axil``/``g_side`` taken as forward/right positive.
- **JSON**: one object per datagram with the flight CSV's keys ``t, fx, fy, fz, p, q, r``.
"""

from __future__ import annotations

import json
import math
import struct

__all__ = ["PacketError", "decode_fgnetfdm", "decode_xplane", "decode_json", "FGNETFDM_VERSION",
           "FGNETFDM_SIZE", "encode_fgnetfdm", "encode_xplane", "DECODERS"]

FT = 0.3048
G = 9.80665  # standard gravity: X-Plane's load factors are in units of it
FGNETFDM_VERSION = 24
# net_fdm.hxx, version 24: version, padding, lon, lat, alt (double), agl, phi, theta, psi, alpha,
# beta, phidot, thetadot, psidot, vcas, climb_rate, v_north, v_east, v_down, 3 wind-body
# velocities, A_X/Y/Z_pilot, stall_warning, slip_deg, then engines, tanks, gear, environment,
# controls (not used here)
_FG = struct.Struct("!II3d6f3f8f3f2fI4I36fI4fI3I9fIif10f")
FGNETFDM_SIZE = _FG.size  # 408
_NFIELDS = len(_FG.unpack(bytes(FGNETFDM_SIZE)))
_PHI, _THETA, _DPHI, _DTHETA, _DPSI = 6, 7, 11, 12, 13
_AX = 22


class PacketError(ValueError):
    """A datagram that is not a valid packet; ``reason`` names the drop counter."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


def decode_fgnetfdm(data: bytes) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
    """``(t, f, omega)`` of one FGNetFDM packet (``t`` is ``nan``: the packet has no sim time)."""
    if len(data) != FGNETFDM_SIZE:
        if len(data) >= 4 and struct.unpack_from("!I", data)[0] != FGNETFDM_VERSION:
            raise PacketError("wrong version", f"not an FGNetFDM v{FGNETFDM_VERSION} packet")
        raise PacketError("wrong size", f"{len(data)} bytes, an FGNetFDM v24 packet has {FGNETFDM_SIZE}")
    v = _FG.unpack(data)
    if v[0] != FGNETFDM_VERSION:
        raise PacketError("wrong version", f"version {v[0]}, expected {FGNETFDM_VERSION}")
    phi, theta = v[_PHI], v[_THETA]
    dphi, dtheta, dpsi = v[_DPHI], v[_DTHETA], v[_DPSI]
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    p = dphi - dpsi * st
    q = dtheta * cf + dpsi * sf * ct
    r = -dtheta * sf + dpsi * cf * ct
    return math.nan, (v[_AX] * FT, v[_AX + 1] * FT, v[_AX + 2] * FT), (p, q, r)


def encode_fgnetfdm(phi: float, theta: float, dphi: float, dtheta: float, dpsi: float,
                    a_pilot_ftps2: tuple[float, float, float], version: int = FGNETFDM_VERSION) -> bytes:
    """An FGNetFDM packet with the given attitude, Euler rates and pilot acceleration (ft/s^2),
    the rest zero: for tests and for users' own senders."""
    vals = [0] * _NFIELDS
    vals[0] = version
    vals[_PHI], vals[_THETA] = phi, theta
    vals[_DPHI], vals[_DTHETA], vals[_DPSI] = dphi, dtheta, dpsi
    vals[_AX:_AX + 3] = a_pilot_ftps2
    return _FG.pack(*vals)


_XROW = struct.Struct("<i8f")


def decode_xplane(data: bytes) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
    """``(t, f, omega)`` of one X-Plane ``DATA`` packet with rows 4 and 16 (``t`` is ``nan``)."""
    if len(data) < 5 or data[:4] != b"DATA":
        raise PacketError("malformed", "not an X-Plane DATA packet")
    body = memoryview(data)[5:]
    if len(body) == 0 or len(body) % _XROW.size:
        raise PacketError("wrong size", f"{len(data)} bytes is not 5 + a multiple of 36")
    rows = {}
    for k in range(len(body) // _XROW.size):
        idx, *vals = _XROW.unpack_from(body, k * _XROW.size)
        rows[idx] = vals
    if 4 not in rows or 16 not in rows:
        raise PacketError("missing rows", "X-Plane must send rows 4 (g-loads) and 16 (angular velocities)")
    g4, w16 = rows[4], rows[16]
    f = (G * g4[5], G * g4[6], -G * g4[4])
    return math.nan, f, (w16[1], w16[0], w16[2])


def encode_xplane(g_normal: float, g_axial: float, g_side: float, p: float, q: float, r: float) -> bytes:
    """An X-Plane DATA packet with rows 4 and 16 (for tests and users' own senders)."""
    return (b"DATA\x00" + _XROW.pack(4, 0, 0, 0, 0, g_normal, g_axial, g_side, 0)
            + _XROW.pack(16, q, p, r, 0, 0, 0, 0, 0))


_JSON_KEYS = ("t", "fx", "fy", "fz", "p", "q", "r")


def decode_json(data: bytes) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
    """``(t, f, omega)`` of one JSON datagram ``{"t": .., "fx": .., ..., "r": ..}`` (SI)."""
    if len(data) > 4096:
        raise PacketError("wrong size", f"{len(data)} bytes is too long for a telemetry object")
    if b"{" not in data[:16]:   # garbage refused before the JSON reader (an object opens early)
        raise PacketError("malformed", "not a JSON object")
    try:
        obj = json.loads(data)
    except (ValueError, UnicodeDecodeError):
        raise PacketError("malformed", "not JSON") from None
    if not isinstance(obj, dict):
        raise PacketError("malformed", "not a JSON object")
    vals = []
    for k in _JSON_KEYS:
        v = obj.get(k)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise PacketError("malformed", f"key {k!r} missing or not a number")
        vals.append(float(v))
    if not all(math.isfinite(v) for v in vals):   # JSON has no NaN, but Python's reader takes it
        raise PacketError("non-finite", "a value is NaN or infinite")
    return vals[0], (vals[1], vals[2], vals[3]), (vals[4], vals[5], vals[6])


DECODERS = {"fgnetfdm": decode_fgnetfdm, "xplane": decode_xplane, "udp-json": decode_json}
