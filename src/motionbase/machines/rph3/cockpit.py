"""The cockpit on the platform (``docs/model.md``, "The cockpit"): frames and what the pilot gets.

The pilot sits on the platform facing ``+x``; aircraft body axes (x forward, y right,
z down) are platform ``x, -y, -z``. So an aircraft roll to the right is ``+phi`` and a
nose-up pitch is ``-psi``. The specific force ``f = a - g`` is evaluated at the pilot's
head, ``cockpit.head`` in the platform frame (from ``M``).

The room's part ``cockpit``; its interface (the same in every room's ``cockpit.py``):
``simulated_cues(params, x, dx, ddx) -> (f, w)``, what the platform gives the pilot (N, 3) each, in
aircraft body axes; ``head_motion(params, x, dx, ddx) -> (p, v, a)``, the head's position, velocity
and acceleration (N, 3) each in the base frame. The rest (:func:`body_rates_platform`, the axis maps)
is this machine's own.
"""

from __future__ import annotations

import numpy as np

from ...params import Parameters
from .kinematics import platform_motion

__all__ = ["AIRCRAFT_FROM_PLATFORM", "to_platform_axes", "to_aircraft_axes", "head_motion",
           "simulated_cues", "body_rates_platform"]

#: ``v_aircraft = AIRCRAFT_FROM_PLATFORM * v_platform`` (component-wise): x, -y, -z.
AIRCRAFT_FROM_PLATFORM = np.array([1.0, -1.0, -1.0])


def to_platform_axes(v_aircraft: np.ndarray) -> np.ndarray:
    """Aircraft body-axis vectors (..., 3) in platform axes (the map is its own inverse)."""
    return np.asarray(v_aircraft, float) * AIRCRAFT_FROM_PLATFORM


to_aircraft_axes = to_platform_axes


def body_rates_platform(phi: np.ndarray, psi: np.ndarray, dphi: np.ndarray, dpsi: np.ndarray) -> np.ndarray:
    """Platform angular velocity in platform axes: ``R^T omega = (dphi cos psi, dpsi, dphi sin psi)``
    for ``R = Rx(phi) Ry(psi)``, ``omega = [dphi, dpsi cos phi, dpsi sin phi]`` (eq. 47)."""
    return np.stack([dphi * np.cos(psi), dpsi, dphi * np.sin(psi)], -1)


def head_motion(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration (N, 3) of the pilot's head in ``X0Y0Z0``:
    ``p_H = p + R r_H``, ``v_H = dp + omega x R r_H``,
    ``a_H = ddp + domega x R r_H + omega x (omega x R r_H)``."""
    m = platform_motion(x, dx, ddx)
    r = np.einsum("nij,j->ni", m.R, params.head)
    w = m.omega
    v = m.dp + np.cross(w, r)
    a = m.ddp + np.cross(m.domega, r) + np.cross(w, np.cross(w, r))
    return m.p + r, v, a


def simulated_cues(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """What the platform gives the pilot, in aircraft body axes: the specific force at the head
    ``f = R^T (a_H - g)`` (N, 3), m/s^2, and the body rates ``(p, q, r)`` (N, 3), rad/s."""
    m = platform_motion(x, dx, ddx)
    _, _, a = head_motion(params, x, dx, ddx)
    f_world = a - params.gravity_vector
    f_platform = np.einsum("nji,nj->ni", m.R, f_world)
    X = np.atleast_2d(x)
    DX = np.atleast_2d(dx)
    w_platform = body_rates_platform(X[:, 1], X[:, 2], DX[:, 1], DX[:, 2])
    return to_aircraft_axes(f_platform), to_aircraft_axes(w_platform)
