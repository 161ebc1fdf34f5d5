"""What a sweep needs to know of a machine: its design vector, its kernel and the names of its results.

A sweep, a design space and an optimisation are the same for every machine; a :class:`Schema` is the
machine's part: the flat design vector (``slots``, :attr:`flat_of`, :attr:`params_from_flat`), the
compiled evaluation of designs (:attr:`evaluate`, one row of :attr:`numeric_columns` per design),
the names of its limits and axes, its excursion steps and its standard motions. :func:`schema_for`
picks it from the base parameters' type: the paper's machine (:mod:`motionbase.machines.rph3.design`,
:mod:`motionbase.sweep.kernels`) or the Stewart platform (:mod:`motionbase.machines.stewart6.design`,
:mod:`motionbase.machines.stewart6.sweep`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

__all__ = ["Schema", "schema_for"]


@dataclass(frozen=True, eq=False)
class Schema:
    """A machine's design vector, kernel and result names (module docstring)."""

    machine: str
    slots: dict[str, tuple[int, ...]]
    flat_of: Callable[[Any], np.ndarray]
    params_from_flat: Callable[[Any, np.ndarray], Any]
    evaluate: Callable[..., np.ndarray]
    numeric_columns: tuple[str, ...]
    id_columns: tuple[str, ...]
    limit_names: tuple[str, ...]
    axes: tuple[str, ...]
    steps: tuple[float, ...]
    #: the neutral poses (n, DOF) of flat vectors (n, NFLAT)
    neutral_of: Callable[[np.ndarray], np.ndarray]
    #: the standard manoeuvres a sweep flies by default
    manoeuvres: tuple[str, ...]
    #: ``(x, dx, ddx)`` (N, DOF) each of a standard manoeuvre about the base's neutral pose
    manoeuvre: Callable[[Any, str, int], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _rph3_neutral(flat: np.ndarray) -> np.ndarray:
    flat = np.atleast_2d(flat)
    given = flat[:, 48:51]
    default = np.zeros_like(given)
    default[:, 0] = 0.5 * (flat[:, 3] + flat[:, 4])
    return np.where(np.isnan(given).any(axis=1)[:, None], default, given)


def _rph3_manoeuvre(base, name: str, samples: int):
    from ..trajectory import manoeuvre

    t = manoeuvre(name, samples=samples, heave_range=tuple(base.heave_range))
    return t.x, t.dx, t.ddx


def _stewart_manoeuvre(base, name: str, samples: int):
    from ..compare_machines import MachineSpec, standard_manoeuvre

    _, x, dx, ddx = standard_manoeuvre(MachineSpec("stewart6", base, ""), name, samples)
    return x, dx, ddx


@cache
def _rph3() -> Schema:
    from ..machines.rph3 import design
    from ..trajectory import MANOEUVRES
    from ..workspace.envelope import EXCURSION_STEP
    from ..workspace.limits import LIMIT_NAMES
    from . import kernels

    return Schema("rph3", design.SLOTS, design.flat_of, design.params_from_flat, kernels.evaluate,
                  tuple(kernels.NUMERIC_COLUMNS), tuple(kernels.ID_COLUMNS), tuple(LIMIT_NAMES),
                  tuple(kernels.AXES), tuple(EXCURSION_STEP), _rph3_neutral, tuple(MANOEUVRES),
                  _rph3_manoeuvre)


@cache
def _stewart6() -> Schema:
    from ..machines.stewart6 import design, sweep

    # the combined manoeuvre ("rph": heave, roll and pitch at once) leaves the default Stewart
    # platform's stroke; it can still be asked for
    return Schema("stewart6", design.SLOTS, design.flat_of, design.params_from_flat, sweep.evaluate,
                  tuple(sweep.NUMERIC_COLUMNS), tuple(sweep.ID_COLUMNS), tuple(sweep.LIMIT_NAMES),
                  tuple(sweep.AXES), tuple(sweep.EXCURSION_STEP), design.neutral_pose_of,
                  ("heave", "roll", "pitch"), _stewart_manoeuvre)


def schema_for(params: Any) -> Schema:
    """The schema of a parameter set's machine."""
    from ..machines import machine_name

    return _stewart6() if machine_name(params) == "stewart6" else _rph3()
