"""Time leg forces, kinematics, forward dynamics and every capability against bare Pinocchio and MuJoCo.

Run: python scripts/benchmark.py [samples] [repeats] [results.json]   (as `motionbase bench`), or with
the command's own options, e.g. python scripts/benchmark.py --samples 30 --no-paper --output b.json
"""

import sys

from motionbase.cli import main

args = sys.argv[1:]
if args and not args[0].startswith("-"):   # the positional form: samples, repeats, results file
    pos = dict(zip(("--samples", "--repeats", "--output"), args, strict=False))
    args = [v for kv in pos.items() for v in kv] + args[3:]
sys.exit(main(["bench", *args]))
