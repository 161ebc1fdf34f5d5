"""NOC against Pinocchio leg forces for all four manoeuvres, with and without leg masses.

Run: python scripts/compare.py [params.toml]
"""

import sys

from motionbase import load_params
from motionbase.cli import compare_rows

for row in compare_rows(load_params(sys.argv[1] if len(sys.argv) > 1 else None)):
    print(f"{row['manoeuvre']:>6} {row['legs']:>9} legs: max diff {row['max_diff_N']:.2e} N "
          f"({row['relative']:.1e} of the peak {row['peak_N']:.0f} N)")
