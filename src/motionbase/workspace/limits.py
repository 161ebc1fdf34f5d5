"""The default machine's compiled limit margins (its part ``margins``; the paper's machine's
:mod:`motionbase.machines.rph3.margins`): this old name is kept for existing code (the same module
object)."""

import sys

from ._machine import default_part

sys.modules[__name__] = default_part("margins")
