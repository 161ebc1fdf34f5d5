"""The default machine's flat design vector (the machine of a parameter file that names none: the
paper's machine) is its room's part ``design`` (``machines/<room>/design.py``); this name is kept for
existing code (the same module object, reached through :func:`motionbase.machines.part`). A sweep asks
its own machine (:func:`motionbase.sweep.schema.schema_for`)."""

import sys

from .schema import _default_params


def _module():
    from ..machines import part

    return part(_default_params(), "design")


sys.modules[__name__] = _module()
