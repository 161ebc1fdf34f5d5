"""Write tests/slow.txt, the quick loop's list (pytest -m "not slow"), from a pytest run's durations.

Run: python -m pytest --durations=0 -q ... > durations.txt; python scripts/slow_tests.py durations.txt [3.0]
A test is slow when its setup, call and teardown together took more than the threshold (s, default 3).
"""

import re
import sys
from pathlib import Path

text = Path(sys.argv[1]).read_text()
limit = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
slow: dict[str, float] = {}
for m in re.finditer(r"^([\d.]+)s (?:setup|call|teardown)\s+(\S+)$", text, re.M):
    seconds, node = float(m.group(1)), m.group(2)
    slow[node] = slow.get(node, 0.0) + seconds
slow = {node: s for node, s in slow.items() if s > limit}
out = Path(__file__).resolve().parents[1] / "tests" / "slow.txt"
out.write_text(f"# tests that took more than {limit:g} s (scripts/slow_tests.py); the quick loop skips them\n"
               + "".join(f"{node}  # {s:.0f} s\n" for node, s in sorted(slow.items())))
print(f"{len(slow)} slow tests written to {out}")
