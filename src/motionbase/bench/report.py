"""The benchmark's result as text: timings, ratios, agreement, targets."""

from __future__ import annotations

__all__ = ["format_benchmark"]


def format_benchmark(result: dict) -> str:
    """The result as text tables: timings, ratios, agreement, targets."""
    cpu = result["machine"].get("cpu_model")
    lines = [f"motionbase bench: {result['samples']} RPH samples x {result['repeats']} repeats "
             f"({result['machine']['cpus']} CPUs{f', {cpu}' if cpu else ''}, timed on one)", "",
             f"{'contender':<22} {'kind':<5} {'min us':>8} {'median us':>9} {'max us':>8} {'IQR %':>6} "
             f"{'samples/s':>10}  what"]
    for r in result["entries"]:
        lines.append(f"{r['name']:<22} {r['kind']:<5} {r['min_us']:>8.3f} {r['median_us']:>9.3f} "
                     f"{r['max_us']:>8.3f} {r['iqr_pct']:>6.1f} {r['samples_per_s']:>10.3g}  {r['what']}")
    lines += ["", "speed-up (peer median / our median):"]
    lines += [f"  {k:<40} {v:>8.1f}x" for k, v in result["ratios"].items()]
    a = result["agreement"]
    lines += ["", f"agreement ({'passed' if a['passed'] else 'FAILED'}; forces vs {a['reference']}, "
                  f"tolerance {a['force_tol_N']:.2g} N of peak {a['peak_N']:.0f} N):"]
    lines += [f"  {k:<36} {v:.3g}" for k, v in a.items()
              if k.endswith(("_diff_N", "_diff", "_mismatches"))]
    if result.get("measures"):
        lines += ["", "other measures:"]
        lines += [f"  {k:<36} {_measure(v)}" for k, v in result["measures"].items() if v is not None]
    load = result["machine"].get("load_avg_1min")
    load_note = load is not None and load > 1.5  # the bench itself keeps one core busy
    lines += ["", "targets:"]
    if load_note:
        lines.append(f"  (load average {load:.2f} during the run: timings of a loaded machine)")
    for t in result["targets"].values():
        state = "n/a" if t["reached"] is None else ("reached" if t["reached"] else "MISSED")
        if t["reached"] is False and load_note:
            state += " (loaded machine)"
        value = "-" if t["value"] is None else f"{t['value']:.4g}"
        lines.append(f"  {t['target']:<66} {value:>12}  {state}")
    lines += [f"note: {n}" for n in result["notes"]]
    return "\n".join(lines)


def _measure(v) -> str:
    """A measure: a number, or a range ``[min, max]``."""
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
    return f"{v:.4g}"
