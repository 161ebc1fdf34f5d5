"""The default machine's excursions and envelope (its part ``envelope``; the paper's machine's
:mod:`motionbase.machines.rph3.envelope`): this old name is kept for existing code (the same module
object)."""

import sys

from ._machine import default_part

sys.modules[__name__] = default_part("envelope")
