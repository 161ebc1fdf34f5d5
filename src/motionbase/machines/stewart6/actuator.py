"""The Stewart platform's part ``actuator`` (the interface: :mod:`motionbase.machines.rph3.actuator`): six
prismatic legs, lengths in m, forces in N (positive pushing the platform away from the base), their
limits in the file's ``[legs]`` table."""

from __future__ import annotations

__all__ = ["COORDINATE", "COORDINATE_UNIT", "RATE", "RATE_UNIT", "FORCE", "FORCE_UNIT", "FORCE_SYMBOL",
           "FORCE_SIGNS", "COORDINATE_SHOWN", "FORCE_SHOWN", "TABLE", "LIMITS"]

COORDINATE, COORDINATE_UNIT = "leg length", "m"
RATE, RATE_UNIT = "leg speed", "m/s"
FORCE, FORCE_UNIT = "leg force", "N"
FORCE_SYMBOL = "f"
FORCE_SIGNS = ("push", "pull")
COORDINATE_SHOWN = ("m", 1.0)
FORCE_SHOWN = ("kN", 1e-3)
TABLE = "legs"
LIMITS = {"length_range": "length_range", "force_range": "force_range", "speed_max": "speed_max"}
