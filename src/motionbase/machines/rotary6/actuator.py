"""The rotary hexapod's part ``actuator`` (the interface: :mod:`motionbase.machines.rph3.actuator`): six
motors turning cranks. The actuator coordinate is the crank angle ``theta_i`` (rad; figures show degrees),
its rate the crank speed (rad/s), its force the motor torque ``tau_i`` (N m, positive raising the tip);
their limits are the file's ``[cranks]`` ``angle_range``, ``torque_range`` and ``speed_max``."""

from __future__ import annotations

import math

__all__ = ["ELEMENT", "COORDINATE", "COORDINATE_UNIT", "RATE", "RATE_UNIT", "FORCE", "FORCE_UNIT",
           "FORCE_SYMBOL",
           "FORCE_SIGNS", "COORDINATE_SHOWN", "FORCE_SHOWN", "TABLE", "LIMITS"]

ELEMENT = "crank"
COORDINATE, COORDINATE_UNIT = "crank angle", "rad"
RATE, RATE_UNIT = "crank speed", "rad/s"
FORCE, FORCE_UNIT = "motor torque", "N m"
FORCE_SYMBOL = "tau"
FORCE_SIGNS = ("raising the tip", "lowering the tip")
COORDINATE_SHOWN = ("deg", 180.0 / math.pi)
FORCE_SHOWN = ("N m", 1.0)
TABLE = "cranks"
LIMITS = {"length_range": "angle_range", "force_range": "torque_range", "speed_max": "speed_max"}
