"""Control: the closed-loop plant with real actuators, reference controllers, python-control models.

- :mod:`~motionbase.control.actuators` - ideal, hydraulic (Merritt) and electric (ball screw) legs;
- :mod:`~motionbase.control.plant` - rigid body + actuators, compiled, ``to_control()``;
- :mod:`~motionbase.control.linear` - linearisation at any operating point, closed-loop bandwidth;
- :mod:`~motionbase.control.controllers` - PID, computed torque in leg and task space, the
  hydraulic force loop, the sensor model;
- :mod:`~motionbase.control.simulate` - closing the loop at a control rate (zero-order hold).
"""

from .actuators import ACTUATORS, ActuatorError, ElectricActuator, HydraulicActuator, IdealActuator
from .plant import Measurement, Plant, build_plant

__all__ = ["ACTUATORS", "ActuatorError", "IdealActuator", "HydraulicActuator", "ElectricActuator", "Plant",
           "build_plant", "Measurement"]
