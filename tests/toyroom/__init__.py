"""A toy machine registered from the tests alone (``tests/test_toy_machine.py``): the Stewart platform's
mechanism under another name, its own parameter type and its own room. Nothing in ``src/`` knows it:
the capabilities that serve it prove they ask the machine rather than its name."""

from __future__ import annotations

import dataclasses
import tempfile
import tomllib
from pathlib import Path

from motionbase.machines import stewart6 as _six
from motionbase.machines.stewart6 import ACCELERATION_MAX, DOF_NAMES, JERK_MAX, StewartParameters  # noqa: F401
from motionbase.machines.stewart6.params import DOF_UNITS  # noqa: F401
from motionbase.params import ParameterError

NAME = "toy6"


@dataclasses.dataclass(frozen=True, eq=False)
class ToyParameters(StewartParameters):
    """The toy's parameters (the Stewart platform's keys)."""


PARAMETERS = ToyParameters


def load(path) -> ToyParameters:
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    if data.get("machine") != NAME:
        raise ParameterError(f'machine: this file is not a "{NAME}" one')
    text = Path(path).read_text().replace(f'machine = "{NAME}"', 'machine = "stewart6"')
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as fh:
        fh.write(text)
    sp = _six.load_stewart(fh.name)
    Path(fh.name).unlink()
    return ToyParameters(**{f.name: getattr(sp, f.name) for f in dataclasses.fields(StewartParameters)})


def machine(params: ToyParameters, margin: float = 0.02):
    return dataclasses.replace(_six.machine(params, margin), name=NAME)
