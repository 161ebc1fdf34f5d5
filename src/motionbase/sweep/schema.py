"""What a sweep needs to know of a machine: its design vector, its kernel and the names of its results.

A sweep, a design space and an optimisation are the same for every machine; a :class:`Schema` is the
machine's part: the flat design vector (``slots``, :attr:`flat_of`, :attr:`params_from_flat`), the
compiled evaluation of designs (:attr:`evaluate`, one row of :attr:`numeric_columns` per design),
the names of its limits and axes, its excursion steps and its standard motions. :func:`schema_for`
asks the base parameters' machine for it: its room's parts ``design`` (``machines/<room>/design.py``)
and ``sweep`` (``machines/<room>/sweep.py``), which offer the same names in every room
(:mod:`motionbase.machines.rph3.design`, :mod:`motionbase.machines.rph3.sweep`).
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
    #: ``key_slots(key, slots)``: the flat slots of a design-space key, a ``ValueError`` naming an
    #: unknown one (the room's ``design.slots_of``)
    key_slots: Callable[[str, dict], tuple[int, ...]] | None = None
    #: the splines a trajectory CSV's missing rates may come from (:attr:`read_trajectory`)
    trajectory_splines: tuple[str, ...] = ()
    #: ``read_trajectory(path, spline)``: a trajectory CSV in the machine's pose columns, as a
    #: :class:`~motionbase.trajectory.Trajectory` or ``(x, dx, ddx)``
    read_trajectory: Callable[[str, str], Any] | None = None

    def slots_of(self, key: str) -> tuple[int, ...]:
        """The flat slots of a design-space key; a ``ValueError`` names an unknown one."""
        return self.key_slots(key, self.slots)


@cache
def _schema(design: Any, sweep: Any) -> Schema:
    """The schema of a room's ``design`` and ``sweep`` parts (one per machine)."""
    return Schema(sweep.NAME, design.SLOTS, design.flat_of, design.params_from_flat, sweep.evaluate,
                  tuple(sweep.NUMERIC_COLUMNS), tuple(sweep.ID_COLUMNS), tuple(sweep.LIMIT_NAMES),
                  tuple(sweep.AXES), tuple(sweep.EXCURSION_STEP), sweep.neutral_of, tuple(sweep.MANOEUVRES),
                  sweep.manoeuvre, design.slots_of, tuple(sweep.TRAJECTORY_SPLINES), sweep.read_trajectory)


@cache
def _default_params() -> Any:
    from ..machines import load_machine_params

    return load_machine_params(None)


def schema_for(params: Any = None) -> Schema:
    """The schema of a parameter set's machine (``None``: the machine of a parameter file that names
    none, with its defaults)."""
    from ..machines import part

    of = _default_params() if params is None else params
    return _schema(part(of, "design"), part(of, "sweep"))
