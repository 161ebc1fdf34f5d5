"""The paper's machine's part ``actuator``: what its actuators are, as the capabilities name them in
figures, messages and tables (the units of the machine model's ``q``, ``dq`` and leg forces).

Every room's ``actuator`` module offers the same names:

``ELEMENT``
    what one actuator is called in a figure's legend or a summary (``"leg"``: ``leg 1``, ``ideal legs``);
``COORDINATE``, ``COORDINATE_UNIT``
    what the actuator coordinate ``q`` is (``"leg length"``) and its unit (SI, ``"m"``);
``RATE``, ``RATE_UNIT``
    what its rate ``dq`` is called in a summary (``"leg speed"``) and its unit (``"m/s"``);
``FORCE``, ``FORCE_UNIT``
    what the actuator's force is (``"leg force"``) and its unit (``"N"``);
``FORCE_SYMBOL``
    its symbol in signal names (``"f"``: the ideal plant's commanded forces ``f1_N ..``);
``FORCE_SIGNS``
    what a positive and a negative force do (``("push", "pull")``);
``COORDINATE_SHOWN``, ``FORCE_SHOWN``
    ``(unit, factor)``: the unit a figure shows them in and the factor from the SI unit to it;
``TABLE``, ``LIMITS``
    the parameter file's table of the actuators' limits (``"legs"``) and the names of those limits by
    the keys of the part ``cueing``'s ``leg_limits`` (``length_range``, ``force_range``, ``speed_max``).

Here three prismatic legs: lengths in m, forces in N, positive pushing the platform away from the base.
"""

from __future__ import annotations

__all__ = ["ELEMENT", "COORDINATE", "COORDINATE_UNIT", "RATE", "RATE_UNIT", "FORCE", "FORCE_UNIT",
           "FORCE_SYMBOL",
           "FORCE_SIGNS", "COORDINATE_SHOWN", "FORCE_SHOWN", "TABLE", "LIMITS"]

ELEMENT = "leg"
COORDINATE, COORDINATE_UNIT = "leg length", "m"
RATE, RATE_UNIT = "leg speed", "m/s"
FORCE, FORCE_UNIT = "leg force", "N"
FORCE_SYMBOL = "f"
FORCE_SIGNS = ("push", "pull")
COORDINATE_SHOWN = ("m", 1.0)
FORCE_SHOWN = ("kN", 1e-3)
TABLE = "legs"
LIMITS = {"length_range": "length_range", "force_range": "force_range", "speed_max": "speed_max"}
