"""What every machine declares, so that capabilities above can be generic over the machine.

A :class:`Machine` is the boundary between a mechanism and what the library does with it:
its degrees of freedom by name, its legs, its neutral and park poses, and the compiled
*evaluation kernel* the live path's guard (:mod:`motionbase.guard`) calls every tick:

``evaluate(th, lim, x, dx, ddx, J, work, out) -> int``
    at the pose ``x`` (n,) moving with ``dx, ddx``: leg lengths, leg rates and the predicted
    leg forces into ``out`` (3 m,) as ``q_1..q_m, dq_1..dq_m, f_1..f_m``, and a bit mask of
    what is violated: :data:`POSE` (a pose limit of ``lim``), :data:`SPEED` (``|dq_i|`` above
    ``lim``'s speed limit), :data:`FORCE` (a force outside ``lim``'s force range),
    :data:`SINGULAR` (no finite force). ``th`` is the machine's packed model and ``lim`` its
    packed limits (tightened by the caller's margin); ``J`` (m, n) and ``work`` are scratch.

The paper's machine (:mod:`motionbase.machines.rph3`) is the default of every parameter file; the
Stewart platform (:mod:`motionbase.machines.stewart6`, ``machine = "stewart6"``) is declared with
its compiled kernel too (:mod:`motionbase.machines.stewart6.fast`). Both are built of the same UPS
legs (:mod:`motionbase.machines.ups`). A third machine is one more folder: its parameters, IK/FK,
its kernel, and a ``machine(params, margin)`` declaring it, and one entry in :data:`ROOMS`.

The *machine model* (:class:`~motionbase.machines.base.MachineModel`, ``docs/python-api.md``) is the
same machine for a Python user: one set of methods, names, shapes and units for every machine
(inverse and forward kinematics, leg forces by three routes, forward dynamics, mass matrix, Jacobian,
the Pinocchio objects). :func:`load_machine` builds it from any parameter file; each room answers
through its ``model.py`` adapter.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..params import Parameters
from .base import (
    FORCE,
    PARTS,
    POSE,
    ROOMS,
    SINGULAR,
    SPEED,
    Machine,
    MachineError,
    MachineModel,
    has_part,
    machine_name,
    motion_limits,
    part,
    room,
    room_of,
)

__all__ = ["Machine", "MachineModel", "ROOMS", "PARTS", "room", "room_of", "part", "has_part", "machine_for",
           "machine_name", "load_machine_params", "load_machine",
           "machine_model", "motion_limits", "POSE", "SPEED", "FORCE", "SINGULAR", "MachineError"]


def load_machine_params(path: str | Path | None) -> Parameters | Any:
    """The parameters of a file of any machine, by its ``machine`` key (``None``: the paper's
    machine's defaults). Raises :class:`motionbase.params.ParameterError` as each room's loader does."""
    from ..params import machine_of

    return room(machine_of(path)).load(path)


def machine_for(params: Parameters | Any, margin: float = 0.02) -> Machine:
    """The :class:`Machine` a parameter set describes (its park pose inside every limit
    tightened by ``margin``)."""
    return room(machine_name(params)).machine(params, margin)


def machine_model(params: Parameters | Any, margin: float = 0.02) -> MachineModel:
    """The :class:`~motionbase.machines.base.MachineModel` of a parameter set (its capability view:
    :func:`machine_for` with ``margin``, built when first asked for)."""
    import importlib

    name = machine_name(params)
    build = importlib.import_module(ROOMS[name] + ".model").machine_model
    return build(params, lambda: machine_for(params, margin))


def load_machine(path: str | Path | None = None, margin: float = 0.02) -> MachineModel:
    """The machine model of any parameter file, picked by its ``machine`` key (``None``: the paper's
    machine with the default parameters). Raises :class:`motionbase.params.ParameterError` for a bad
    file, as the rooms' loaders do; ``margin`` is the capability view's safety margin
    (:func:`machine_for`)."""
    return machine_model(load_machine_params(path), margin)
