"""The Stewart platform's part ``actuator`` (the interface: :mod:`motionbase.machines.rph3.actuator`): six
prismatic legs, lengths in m, forces in N (positive pushing the platform away from the base), their
limits in the file's ``[legs]`` table: the same legs as the paper's machine's, so its names."""

from __future__ import annotations

from ..rph3.actuator import (
    COORDINATE,
    COORDINATE_SHOWN,
    COORDINATE_UNIT,
    ELEMENT,
    FORCE,
    FORCE_SHOWN,
    FORCE_SIGNS,
    FORCE_SYMBOL,
    FORCE_UNIT,
    LIMITS,
    RATE,
    RATE_UNIT,
    TABLE,
)

__all__ = ["ELEMENT", "COORDINATE", "COORDINATE_UNIT", "RATE", "RATE_UNIT", "FORCE", "FORCE_UNIT",
           "FORCE_SYMBOL",
           "FORCE_SIGNS", "COORDINATE_SHOWN", "FORCE_SHOWN", "TABLE", "LIMITS"]
