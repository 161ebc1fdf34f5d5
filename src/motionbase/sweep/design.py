"""The paper's machine's flat design vector lives in :mod:`motionbase.machines.rph3.design`; this name
is kept for existing code (the same module object)."""

import sys

from ..machines.rph3 import design as _module

sys.modules[__name__] = _module
