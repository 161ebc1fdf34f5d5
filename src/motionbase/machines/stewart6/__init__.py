"""The 6-UPS Stewart-Gough platform (``machine = "stewart6"``, ``docs/model.md``, *The Stewart platform*).

So far: its parameters (:mod:`.params`), closed-form inverse kinematics of position, velocity and
acceleration, the Jacobian, forward kinematics by Newton (:mod:`.kinematics`), the leg forces with
the legs' masses by virtual power (:func:`.kinematics.leg_forces`) and the platform's Newton-Euler
equations with massless legs (:func:`.kinematics.leg_forces_massless`). The capabilities
above (``forces``, ``workspace``, ``cue``, ...) do not take a Stewart parameter file yet: they refuse
it in one line.
"""

from .kinematics import (
    FKError,
    body_motion,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    leg_forces,
    leg_forces_massless,
    omega_map,
    rotation,
)
from .params import DOF_NAMES, StewartParameters, load_stewart

__all__ = ["StewartParameters", "load_stewart", "DOF_NAMES", "rotation", "omega_map", "inverse_kinematics",
           "jacobian", "forward_kinematics", "FKError", "leg_forces_massless", "leg_forces", "body_motion"]
