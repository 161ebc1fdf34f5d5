"""Reproduce the paper's figures 3-8, their CSVs and report.md.

Run: python scripts/paper_figures.py OUT_DIR [params.toml]
"""

import sys

from motionbase import load_params
from motionbase.study import run_study, write_study

out = sys.argv[1] if len(sys.argv) > 1 else "paper_out"
params = load_params(sys.argv[2] if len(sys.argv) > 2 else None)
files = write_study(run_study(params, progress=lambda step: print("...", step)), out)
print(f"wrote {len(files)} files to {out}")
