"""Dynamic parameter identification: the real payload's mass, centre of mass and inertia.

- :mod:`~motionbase.identification.regressor` - ``f = Y(x, dx, ddx) pi``, by the NOC route and by
  Pinocchio's joint-torque regressor;
- :mod:`~motionbase.identification.base` - the identifiable combinations (base parameters);
- :mod:`~motionbase.identification.fit` - least squares, standard deviations, physical
  consistency, the identified parameter set;
- :mod:`~motionbase.identification.excitation` - the excitation trajectory to measure on;
- :mod:`~motionbase.identification.data` - measured data in (CSV).
"""

from .base import BaseParameters, base_parameters
from .data import MeasuredData, load_measurements
from .excitation import Excitation, design_excitation
from .fit import Identification, IdentificationError, identify, is_consistent
from .regressor import parameter_names, parameters_of, regressor, regressor_pinocchio

__all__ = [
    "BaseParameters",
    "base_parameters",
    "MeasuredData",
    "load_measurements",
    "Excitation",
    "design_excitation",
    "Identification",
    "IdentificationError",
    "identify",
    "is_consistent",
    "parameter_names",
    "parameters_of",
    "regressor",
    "regressor_pinocchio",
]
