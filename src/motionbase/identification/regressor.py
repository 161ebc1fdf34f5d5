"""The leg forces are linear in the inertial parameters: ``f = Y(x, dx, ddx) pi``, for either machine.

``pi`` stacks, per moving body, the ten inertial parameters in Pinocchio's order
(:mod:`motionbase.machines.body_regressor`): the platform, then the lower and the upper link of the
legs (shared by identical legs, the default, or per leg). Each machine builds its ``Y`` in its own
room by two independent routes, the natural orthogonal complement (NumPy, batched) and
``pin.computeJointTorqueRegressor`` on its opened tree: its part ``regressor``
(``machines/<room>/regressor.py``, the same functions in every room: the paper's machine's is
(N, 3, 30|70), the Stewart platform's (N, 6, 30|130)). This module asks the parameters' machine for
it (:func:`part_of`), so the fit, the base parameters and the excitation above it are generic.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np

from ..machines.body_regressor import N_BODY, PARAMETER_NAMES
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
    "part_of",
]


@cache
def _default_params() -> Any:
    from ..machines import load_machine_params

    return load_machine_params(None)


def part_of(params: Any = None) -> Any:
    """The machine's part ``regressor`` for ``params`` (``None``: the machine of a parameter file that
    names none): its regressor and what the identification needs of the machine besides
    (:mod:`motionbase.machines.rph3.regressor` lists the interface)."""
    from ..machines import part

    return part(_default_params() if params is None else params, "regressor")


def parameter_names(identical_legs: bool = True, params=None) -> list[str]:
    """``platform.m``, ``lower.mx``, ... (with separate legs: ``lower1.m``, ``upper3.Izz``; six legs
    when ``params`` is a Stewart platform's)."""
    return part_of(params).parameter_names(identical_legs)


def parameters_of(params: Parameters, identical_legs: bool = True) -> np.ndarray:
    """``pi`` of a parameter set (30,) or (70,) (a Stewart platform's: (30,) or (130,)), the order of
    :func:`parameter_names`."""
    return part_of(params).parameters_of(params, identical_legs)


def regressor(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, identical_legs: bool = True,
              platform_only: bool = False) -> np.ndarray:
    """``Y`` (N, n, P) with ``f = Y pi`` by the natural orthogonal complement (``n`` legs). Only the
    geometry and gravity of ``params`` are used, never its inertial values. ``platform_only``: the
    platform's ten columns alone (N, n, 10)."""
    return part_of(params).regressor(params, x, dx, ddx, identical_legs, platform_only)


def regressor_pinocchio(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
                        identical_legs: bool = True) -> np.ndarray:
    """``Y`` (N, n, P) from ``pin.computeJointTorqueRegressor`` on the machine's opened tree (a
    per-sample loop)."""
    return part_of(params).regressor_pinocchio(params, x, dx, ddx, identical_legs)
