"""The leg forces are linear in the inertial parameters: ``f = Y(x, dx, ddx) pi``, for either machine.

``pi`` stacks, per moving body, the ten inertial parameters in Pinocchio's order
(:mod:`motionbase.machines.body_regressor`): the platform, then the lower and the upper link of the
legs (shared by identical legs, the default, or per leg). Each machine builds its ``Y`` in its own
room by two independent routes, the natural orthogonal complement (NumPy, batched) and
``pin.computeJointTorqueRegressor`` on its opened tree:
:mod:`motionbase.machines.rph3.regressor` (the paper's machine: (N, 3, 30|70)) and
:mod:`motionbase.machines.stewart6.regressor` ((N, 6, 30|130)). This module chooses by the
parameters' type, so the fit, the base parameters and the excitation above it are generic.
"""

from __future__ import annotations

import numpy as np

from ..machines.body_regressor import N_BODY, PARAMETER_NAMES
from ..machines.rph3 import regressor as _rph3
from ..params import Parameters

BODIES = ("platform", "lower", "upper")

__all__ = [
    "BODIES",
    "PARAMETER_NAMES",
    "parameter_names",
    "parameters_of",
    "regressor",
    "regressor_pinocchio",
    "N_BODY",
]


def _room(params):
    """The machine's regressor module for ``params`` (the paper's machine's when ``None``)."""
    from ..machines import machine_name

    if machine_name(params) == "stewart6":
        from ..machines.stewart6 import regressor as room

        return room
    return _rph3


def parameter_names(identical_legs: bool = True, params=None) -> list[str]:
    """``platform.m``, ``lower.mx``, ... (with separate legs: ``lower1.m``, ``upper3.Izz``; six legs
    when ``params`` is a Stewart platform's)."""
    return _room(params).parameter_names(identical_legs)


def parameters_of(params: Parameters, identical_legs: bool = True) -> np.ndarray:
    """``pi`` of a parameter set (30,) or (70,) (a Stewart platform's: (30,) or (130,)), the order of
    :func:`parameter_names`."""
    return _room(params).parameters_of(params, identical_legs)


def regressor(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, identical_legs: bool = True,
              platform_only: bool = False) -> np.ndarray:
    """``Y`` (N, n, P) with ``f = Y pi`` by the natural orthogonal complement (``n`` legs). Only the
    geometry and gravity of ``params`` are used, never its inertial values. ``platform_only``: the
    platform's ten columns alone (N, n, 10)."""
    return _room(params).regressor(params, x, dx, ddx, identical_legs, platform_only)


def regressor_pinocchio(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
                        identical_legs: bool = True) -> np.ndarray:
    """``Y`` (N, n, P) from ``pin.computeJointTorqueRegressor`` on the machine's opened tree (a
    per-sample loop)."""
    return _room(params).regressor_pinocchio(params, x, dx, ddx, identical_legs)
