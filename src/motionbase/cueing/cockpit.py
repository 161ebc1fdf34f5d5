"""The cockpit on any machine: the axis convention every machine's cockpit shares, and what the
platform gives the pilot, asked of the machine (its part ``cockpit``,
``machines/<room>/cockpit.py``).

The pilot sits on the platform facing ``+x``; aircraft body axes (x forward, y right, z down) are
platform ``x, -y, -z`` (``docs/model.md``, *The cockpit*)."""

from __future__ import annotations

import numpy as np

__all__ = ["AIRCRAFT_FROM_PLATFORM", "to_platform_axes", "to_aircraft_axes", "head_motion", "simulated_cues"]

#: ``v_aircraft = AIRCRAFT_FROM_PLATFORM * v_platform`` (component-wise): x, -y, -z.
AIRCRAFT_FROM_PLATFORM = np.array([1.0, -1.0, -1.0])
AIRCRAFT_FROM_PLATFORM.flags.writeable = False


def to_platform_axes(v_aircraft: np.ndarray) -> np.ndarray:
    """Aircraft body-axis vectors (..., 3) in platform axes (the map is its own inverse)."""
    return np.asarray(v_aircraft, float) * AIRCRAFT_FROM_PLATFORM


to_aircraft_axes = to_platform_axes


def _cockpit(params):
    from ..machines import part

    return part(params, "cockpit")


def simulated_cues(params, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What the platform of the machine ``params`` describes gives the pilot, in aircraft body axes: the
    specific force at the head ``f = R^T (a_H - g)`` (N, 3), m/s^2, and the body rates ``(p, q, r)``
    (N, 3), rad/s, for poses ``x`` and their rates (N, n) in the machine's pose coordinates."""
    return _cockpit(params).simulated_cues(params, x, dx, ddx)


def head_motion(params, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration (N, 3) of the pilot's head in the base frame:
    ``p_H = p + R r_H``, ``v_H = dp + omega x R r_H``,
    ``a_H = ddp + domega x R r_H + omega x (omega x R r_H)``."""
    return _cockpit(params).head_motion(params, x, dx, ddx)
