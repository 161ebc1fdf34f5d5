"""The README's speed table, written from ``motionbase bench --output`` files (one per run).

``python -m motionbase.bench.readme RUN.json [RUN.json ...] [--write README.md]`` prints the table
(or replaces the one between the README's ``<!-- speed-table: begin -->`` and ``<!-- speed-table:
end -->`` markers): for each target its range over the runs (``min–max``, or the one value), the
target, and whether every run, some or none reached it, under a line naming the host's CPU, its core
count, the runs' dates and their load. The runs must come from one host (one CPU model): numbers from
two hosts in one range would describe neither.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["speed_table", "write_speed_table", "BEGIN", "END"]

BEGIN = "<!-- speed-table: begin -->"
END = "<!-- speed-table: end -->"

#: the rows of the README's table: (label, target keys; their values are joined by " / ")
ROWS = (
    ("leg forces, compiled batch (samples/s)", ("batch_forces_samples_per_s",)),
    ("leg forces, compiled batch vs a bare MuJoCo `mj_inverse` call", ("batch_forces_vs_bare_mj_inverse",)),
    ("leg forces, one compiled call (µs)", ("noc_single_us",)),
    ("Stewart platform: leg forces, compiled batch (samples/s)", ("stewart6_batch_forces_samples_per_s",)),
    ("workspace check, 101³ grid (poses/s)", ("workspace_grid_poses_per_s",)),
    ("cueing step (µs) / an hour of flight offline (x real time)",
     ("cueing_step_us", "cueing_offline_x_realtime")),
    ("optimal cueing (MPC) step at 100 Hz, p99 (ms) / an hour offline (s)",
     ("mpc_step_p99_ms", "mpc_hour_s")),
    ("control step, computed torque + ideal plant (µs) / hydraulic loop (x real time)",
     ("control_step_us", "control_hydraulic_x_realtime")),
    ("identification, 30 s at 1 kHz (s)", ("identify_30s_1khz_s",)),
    ("sweep: designs/s on one core / 2 workers vs 1", ("sweep_designs_per_s", "sweep_scaling_2_workers")),
    ("Stewart sweep: designs/s on one core", ("stewart6_sweep_designs_per_s",)),
    ("live at 500 Hz: jitter p99 / max (ms), latency p99 (ms), work p99 (µs)",
     ("live_500_jitter_p99_ms", "live_500_jitter_max_ms", "live_500_latency_p99_ms", "live_500_work_p99_us")),
    ("live at 1 kHz: jitter p99 / max (ms), latency p99 (ms), work p99 (µs)",
     ("live_1000_jitter_p99_ms", "live_1000_jitter_max_ms", "live_1000_latency_p99_ms",
      "live_1000_work_p99_us")),
    ("`motionbase paper` (s)", ("paper_wall_s",)),
)


def _num(v: float) -> str:
    if v is None:
        return "n/a"
    a = abs(v)
    if a >= 1e6:
        return f"{v / 1e6:.2f} M"
    if a >= 1e4:
        return f"{v:,.0f}"
    if a >= 100:
        return f"{v:.0f}"
    if a >= 10:
        return f"{v:.1f}"
    return f"{v:.2f}"


def _range(vals: list) -> str:
    vals = [v for v in vals if v is not None]
    if not vals:
        return "n/a"
    lo, hi = min(vals), max(vals)
    a, b = _num(lo), _num(hi)
    return a if a == b else f"{a}–{b}"


def _goal(key: str, t: dict) -> str:
    from .targets import TARGETS

    return f"{'≤' if TARGETS[key][2] == 'max' else '≥'} {_num(t['goal'])}"


def speed_table(runs: list[dict]) -> str:
    """The README's speed section's table (Markdown) from benchmark results (module docstring)."""
    if not runs:
        raise ValueError("speed_table needs at least one benchmark result")
    cpus = {r["machine"].get("cpu_model") for r in runs}
    if len(cpus) != 1:
        raise ValueError(f"the runs come from more than one host ({', '.join(sorted(map(str, cpus)))}): "
                         "one table describes one host")
    m = runs[0]["machine"]
    dates = sorted({r.get("date", "?") for r in runs})
    loads = [r["machine"].get("load_avg_1min") for r in runs if r["machine"].get("load_avg_1min") is not None]
    head = (f"{len(runs)} run{'s' if len(runs) > 1 else ''} of `motionbase bench` on {', '.join(dates)}: "
            f"{m.get('cpu_model') or 'an unnamed CPU'}, {m['cpus']} cores, timed on one"
            + (f", load average {min(loads):.1f}–{max(loads):.1f} during the runs" if loads else "")
            + "; the range over the runs.")
    lines = [head, "", "| what | measured | target | reached |", "| --- | --- | --- | --- |"]
    for label, keys in ROWS:
        measured, goals, reached = [], [], []
        for k in keys:
            ts = [r["targets"].get(k) for r in runs]
            ts = [t for t in ts if t is not None]
            if not ts:
                continue
            measured.append(_range([t["value"] for t in ts]))
            goals.append(_goal(k, ts[0]))
            got = [t["reached"] for t in ts if t["reached"] is not None]
            reached.append("—" if not got else ("yes" if all(got) else ("no" if not any(got) else
                                                                        f"{sum(got)} of {len(got)} runs")))
        if measured:
            lines.append(f"| {label} | {' / '.join(measured)} | {' / '.join(goals)} | "
                         f"{' / '.join(reached)} |")
    return "\n".join(lines) + "\n"


def write_speed_table(readme: str | Path, runs: list[dict]) -> None:
    """Replace the table between the README's markers with :func:`speed_table` of ``runs``."""
    path = Path(readme)
    text = path.read_text()
    if BEGIN not in text or END not in text:
        raise ValueError(f"{path}: no {BEGIN} ... {END} markers to write the table between")
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    path.write_text(text[:a] + "\n" + speed_table(runs) + text[b:])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m motionbase.bench.readme",
                                description="The README's speed table from motionbase bench --output files")
    p.add_argument("runs", nargs="+", metavar="RUN.json")
    p.add_argument("--write", metavar="README.md", help="replace the table between the README's markers")
    args = p.parse_args(argv)
    try:
        runs = [json.loads(Path(f).read_text()) for f in args.runs]
        if args.write:
            write_speed_table(args.write, runs)
        else:
            sys.stdout.write(speed_table(runs))
    except (OSError, ValueError, KeyError) as exc:
        print(f"motionbase: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
