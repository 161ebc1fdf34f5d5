"""The paper's machine's compiled limit margins live in :mod:`motionbase.machines.rph3.margins`; this
name is kept for existing code (the same module object)."""

import sys

from ..machines.rph3 import margins as _module

sys.modules[__name__] = _module
