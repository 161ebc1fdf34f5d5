"""The paper's machine's ``kinematics`` lives in :mod:`motionbase.machines.rph3.kinematics`; this name is kept
for existing code (it is the same module object, so patching either patches both)."""

import sys

from .machines.rph3 import kinematics as _module

sys.modules[__name__] = _module
