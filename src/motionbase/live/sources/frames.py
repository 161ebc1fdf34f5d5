"""The axes every driving protocol is turned into: the spec's cockpit body axes (x forward, y right,
z down; ``docs/model.md``), specific force ``f = a - g`` at the driver (m/s^2; standing still on
level ground ``(0, 0, -9.81)``) and body rates ``(p, q, r)`` (rad/s: right side down, nose up, nose
right positive).

Attitude is the aerospace yaw-pitch-roll sequence: heading ``psi`` clockwise from north seen from
above, pitch ``theta`` nose up, roll ``phi`` right side down, ``C = Rx(phi) Ry(theta) Rz(psi)``
taking a vector from the local-level north-east-down axes to the body axes (Stevens & Lewis,
*Aircraft Control and Simulation*, eq. 1.3-20). Gravity in body axes is then
``g_b = C (0, 0, g) = g (-sin theta, sin phi cos theta, cos phi cos theta)``, so a protocol that sends
the vehicle's kinematic acceleration ``a`` (gravity not included) gives ``f = a - g_b``.
"""

from __future__ import annotations

import math

__all__ = ["G", "body_from_ned", "gravity_body", "to_body", "to_ned", "specific_force", "kinematic"]

G = 9.80665  # standard gravity (m/s^2)


def body_from_ned(phi: float, theta: float, psi: float) -> tuple[tuple[float, float, float], ...]:
    """``C`` (rows), local-level north-east-down to body axes, for roll, pitch, heading (rad)."""
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    return ((ct * cp, ct * sp, -st),
            (sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct),
            (cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct))


def to_body(C, v) -> tuple[float, float, float]:
    """``C v``."""
    return (C[0][0] * v[0] + C[0][1] * v[1] + C[0][2] * v[2],
            C[1][0] * v[0] + C[1][1] * v[1] + C[1][2] * v[2],
            C[2][0] * v[0] + C[2][1] * v[1] + C[2][2] * v[2])


def to_ned(C, v) -> tuple[float, float, float]:
    """``C^T v`` (body to north-east-down)."""
    return (C[0][0] * v[0] + C[1][0] * v[1] + C[2][0] * v[2],
            C[0][1] * v[0] + C[1][1] * v[1] + C[2][1] * v[2],
            C[0][2] * v[0] + C[1][2] * v[1] + C[2][2] * v[2])


def gravity_body(phi: float, theta: float) -> tuple[float, float, float]:
    """Gravity in body axes, ``g (-sin theta, sin phi cos theta, cos phi cos theta)`` (m/s^2)."""
    ct = math.cos(theta)
    return (-G * math.sin(theta), G * math.sin(phi) * ct, G * math.cos(phi) * ct)


def specific_force(a, phi: float, theta: float) -> tuple[float, float, float]:
    """``f = a - g_b(phi, theta)``: the specific force of a kinematic acceleration ``a`` (body axes)."""
    gx, gy, gz = gravity_body(phi, theta)
    return (a[0] - gx, a[1] - gy, a[2] - gz)


def kinematic(f, phi: float, theta: float) -> tuple[float, float, float]:
    """``a = f + g_b(phi, theta)``: the inverse of :func:`specific_force`."""
    gx, gy, gz = gravity_body(phi, theta)
    return (f[0] + gx, f[1] + gy, f[2] + gz)
