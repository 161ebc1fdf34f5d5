"""Time leg forces, kinematics and forward dynamics against bare Pinocchio and MuJoCo.

Run: python scripts/benchmark.py [samples] [repeats] [results.json]   (as `motionbase bench`)
"""

import json
import sys

from motionbase.bench import format_benchmark, run_benchmark

samples = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 7
result = run_benchmark(samples=samples, repeats=repeats)
print(format_benchmark(result))
if len(sys.argv) > 3:
    with open(sys.argv[3], "w", encoding="utf-8") as fh:
        json.dump(result, fh, indent=2)
