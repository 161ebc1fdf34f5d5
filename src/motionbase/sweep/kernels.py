"""The compiled evaluation of the default machine's designs (the machine of a parameter file that names
none: the paper's machine) is its room's part ``sweep`` (``machines/<room>/sweep.py``); this name is kept
for existing code (the same module object, reached through :func:`motionbase.machines.part`). A sweep
asks its own machine (:func:`motionbase.sweep.schema.schema_for`)."""

import sys

from .schema import _default_params


def _module():
    from ..machines import part

    return part(_default_params(), "sweep")


sys.modules[__name__] = _module()
