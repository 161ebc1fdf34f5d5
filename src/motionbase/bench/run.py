"""``run_benchmark``: every section, each checked as soon as it has run (a fast wrong answer stops the
benchmark at once, before the long sections), then the targets."""

from __future__ import annotations

import os
import platform
import tempfile
import time
from collections.abc import Callable

from ..params import Parameters
from .common import BenchmarkError, Entry, cpu_model, one_core
from .targets import TARGETS

__all__ = ["run_benchmark"]


def run_benchmark(params: Parameters | None = None, samples: int = 2000, repeats: int = 7,
                  paper: bool = True, progress: Callable[[str], None] | None = None,
                  grid: int = 101, cue_hours: float = 1.0, live_seconds: float = 10.0) -> dict:
    """Time every contender on the same ``samples`` RPH samples; check they agree.

    The sections (one module each in this package): dynamics (kinematics, leg forces, forward
    dynamics and their peers), workspace (a ``grid``-cubed pose grid), cueing (``cue_hours`` of
    flight), control, the plant's linear model (analytical derivatives against finite differences),
    identification, sweep, the Stewart platform and its sweep, the sweep on one and two Dask workers,
    the live loop (``live_seconds`` per rate), the paper's study. Fewer than 100 ``samples`` is the
    short mode: every section runs, on less work.

    Returns a JSON-ready dict: ``entries`` (per contender), ``ratios`` (peer time / our time, > 1
    means ours is faster), ``agreement`` (max differences and tolerances), ``targets`` (value,
    target, reached). Raises :class:`BenchmarkError` as soon as a section's answers disagree.
    """
    from .control import section_control
    from .cueing import section_cueing
    from .dynamics import section_dynamics
    from .identification import section_identification
    from .linearize import section_linearize
    from .live import section_live
    from .stewart6 import section_stewart, section_stewart_sweep
    from .sweep import section_sweep, sweep_scaling
    from .workspace import section_workspace

    if samples < 2 or repeats < 1:
        raise ValueError(f"need samples >= 2 and repeats >= 1, got {samples} and {repeats}")
    params = Parameters() if params is None else params
    say = progress or (lambda name: None)
    short = samples < 100
    entries: list[Entry] = []
    agreement: dict = {}
    values: dict = {}

    def checked(section: dict) -> dict:
        agreement.update(section["agreement"])
        values.update(section["values"])
        if section["failures"]:
            raise BenchmarkError("; ".join(section["failures"]))
        return section

    undo = one_core()
    try:
        core = checked(section_dynamics(params, samples, repeats, say, entries.append))
        checked(section_workspace(params, repeats, grid, entries.append, say))
        checked(section_cueing(params, repeats, say, entries.append, cue_hours))
        checked(section_control(params, min(repeats, 3), say, entries.append, short=short))
        checked(section_linearize(params, repeats, say, entries.append, short=short))
        checked(section_identification(params, repeats, say, entries.append, seconds=3.0 if short else 30.0))
        checked(section_sweep(params, repeats, say, entries.append, designs=100 if short else 1000))
        checked(section_stewart(repeats, say, entries.append, samples))
        checked(section_stewart_sweep(repeats, say, entries.append, designs=16 if short else 400))
    finally:
        undo()
    values.update(sweep_scaling(params, say, repeats=1 if short else 3, designs=2000 if short else 16_000))
    live = section_live(params, say, seconds=2.0 if short else live_seconds)
    values.update(live["values"])
    paper_wall = None
    if paper:
        say("paper")
        from ..study import run_study, write_study

        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as folder:
            write_study(run_study(params), folder)
        paper_wall = time.perf_counter() - start
    values["paper_wall_s"] = paper_wall
    agreement["passed"] = True
    targets = {}
    for key, (text, goal, bound) in TARGETS.items():
        value = values[key]
        reached = None if value is None else (value <= goal if bound == "max" else value >= goal)
        targets[key] = {"target": text, "value": value, "goal": goal, "reached": reached}
    extra = {k: v for k, v in values.items() if k not in TARGETS}
    return {
        "samples": samples, "repeats": repeats, "manoeuvre": "rph",
        "date": time.strftime("%Y-%m-%d"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "processor": platform.machine(), "cpu_model": cpu_model(),
                    "pinned_to_one_core": hasattr(os, "sched_setaffinity"),
                    "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None},
        "entries": [e.row() for e in entries], "ratios": core["ratios"], "agreement": agreement,
        "targets": targets, "measures": extra, "notes": core["notes"],
        "live": live["live"],
    }

