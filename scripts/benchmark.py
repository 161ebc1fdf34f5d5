"""Time leg forces, kinematics and forward dynamics against bare Pinocchio and MuJoCo.

Run: python scripts/benchmark.py [samples] [results.json]   (same as `motionbase bench`)
"""

import json
import sys

from motionbase.bench import format_benchmark, run_benchmark

samples = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
result = run_benchmark(samples=samples, repeats=7)
print(format_benchmark(result))
if len(sys.argv) > 2:
    with open(sys.argv[2], "w", encoding="utf-8") as fh:
        json.dump(result, fh, indent=2)
