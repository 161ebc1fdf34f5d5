"""The paper's machine's excursions and envelope live in :mod:`motionbase.machines.rph3.envelope`; this
name is kept for existing code (the same module object)."""

import sys

from ..machines.rph3 import envelope as _module

sys.modules[__name__] = _module
