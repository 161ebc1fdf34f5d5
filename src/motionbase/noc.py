"""The paper's machine's ``noc`` lives in :mod:`motionbase.machines.rph3.noc`; this name is kept
for existing code (it is the same module object, so patching either patches both)."""

import sys

from .machines.rph3 import noc as _module

sys.modules[__name__] = _module
