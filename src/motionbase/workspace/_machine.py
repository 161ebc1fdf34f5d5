"""How the workspace capability asks the machine for its compiled pieces (:mod:`motionbase.workspace`)."""

from __future__ import annotations

from typing import Any

_BY_TYPE: dict[tuple[type, str], Any] = {}


def compiled_part(params: Any, name: str) -> Any:
    """The part ``name`` (``"margins"``, ``"envelope"``, ``"workspace"``) of the machine ``params``
    describes (:func:`motionbase.machines.part`), kept by the parameters' type."""
    from ..machines import part

    key = (type(params), name)
    module = _BY_TYPE.get(key)
    if module is None:
        module = _BY_TYPE[key] = part(params, name)
    return module


def default_part(name: str) -> Any:
    """The part ``name`` of the default machine (the one a parameter file without a ``machine`` key
    describes): where the workspace's module-level names (limit names, axes, classes) come from."""
    from ..machines import part
    from ..params import machine_of

    return part(machine_of(None), name)
