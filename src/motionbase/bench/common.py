"""What every section of the benchmark shares: timed runs, their rows, the machine it ran on."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["BenchmarkError", "Entry", "time_runs", "one_core", "cpu_model", "SPEC_LIMITS", "shipped_example"]

#: The spec's example limits, used by the workspace section where the parameters give none.
SPEC_LIMITS = {"length_range": (0.7, 1.7), "force_range": (-12000.0, 15000.0), "speed_max": 0.6,
               "diameter": 0.12, "base_cone_deg": 45.0, "platform_cone_deg": 55.0}


class BenchmarkError(RuntimeError):
    """The contenders disagree: a timing of a wrong answer is worthless."""


@dataclass
class Entry:
    name: str
    kind: str  # "ours" or "peer"
    what: str
    per_sample: np.ndarray  # seconds per sample, one per repeat

    def row(self) -> dict:
        t = self.per_sample
        med = float(np.median(t))
        q25, q75 = np.percentile(t, [25, 75])
        return {"name": self.name, "kind": self.kind, "what": self.what,
                "min_us": float(t.min()) * 1e6, "median_us": med * 1e6, "max_us": float(t.max()) * 1e6,
                "iqr_pct": float((q75 - q25) / med * 100.0),
                "samples_per_s": 1.0 / med, "repeats": int(t.size)}


def time_runs(fn: Callable[[], object], n: int, repeats: int) -> tuple[np.ndarray, object]:
    """Seconds per sample of each timed run of ``fn`` (after one warm-up), and its last result."""
    result = fn()  # warm-up: compilation, caches
    out = np.empty(repeats)
    for r in range(repeats):
        start = time.perf_counter()
        result = fn()
        out[r] = (time.perf_counter() - start) / n
    return out, result


def one_core() -> Callable[[], None]:
    """Pin the process to one CPU while timing (where the OS allows); returns the undo."""
    if not hasattr(os, "sched_getaffinity"):
        return lambda: None
    before = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, {min(before)})
    except OSError:
        return lambda: None
    return lambda: os.sched_setaffinity(0, before)


def cpu_model() -> str | None:
    """The CPU's model name (``/proc/cpuinfo``): timings move 2-3x between hosts (seen: the same code ran
    the rph3 batch at 11.8-12.5 M samples/s on one host and 4.4 M/s on an AMD EPYC one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def shipped_example(name: str):
    """The parameters of ``examples/NAME`` of a source checkout (any machine's, by its ``machine`` key),
    or ``None`` when this install has no such file."""
    from ..machines import load_machine_params

    shipped = Path(__file__).resolve().parents[3] / "examples" / name
    return load_machine_params(shipped) if shipped.is_file() else None
