"""The results blocks of the user pages, rendered from the committed data they describe.

Each block sits between ``<!-- results: NAME begin -->`` and ``<!-- results: NAME end -->`` in its
page. Its caption (date, host, command) and its table come from the data alone:

| block | page | data |
| --- | --- | --- |
| ``speed`` | docs/speed.md | docs/bench/*.json (``motionbase bench --output``) |
| ``live-timing`` | docs/live.md | docs/bench/*.json, the live loop's section |
| ``machines-compare`` | docs/machines.md | docs/results/machines-compare.json (``comparison.json``) |
| ``mpc-fair`` | docs/mpc.md | docs/results/mpc-fair.json (``scripts/cueing_fair.py``) |

Run: python scripts/results_blocks.py            (exit 1 and name each block that differs from its data)
     python scripts/results_blocks.py --write    (rewrite every block from its data)

The README's speed table has its own writer, ``python -m motionbase.bench.readme``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def begin(name: str) -> str:
    return f"<!-- results: {name} begin -->"


def end(name: str) -> str:
    return f"<!-- results: {name} end -->"


# ---------------------------------------------------------------------------
# numbers
# ---------------------------------------------------------------------------
def num(v: float | None) -> str:
    """Three significant digits below 1000, whole numbers with thousands separated above; counts whole."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    a = abs(v)
    if a >= 1000 or isinstance(v, int):
        return f"{v:,.0f}"
    if a == 0:
        return "0"
    return f"{v:.{max(0, 2 - math.floor(math.log10(a)))}f}"


def span(vals, scale: float = 1.0) -> str:
    """``lo–hi`` of the values (``scale`` applied), or the one value when both ends read the same."""
    vals = [v if scale == 1.0 else v * scale for v in vals if v is not None]
    if not vals:
        return "n/a"
    lo, hi = num(min(vals)), num(max(vals))
    return lo if lo == hi else f"{lo}–{hi}"


def row(cells) -> str:
    """A Markdown table row; an empty cell as ``| |``."""
    return "|" + "|".join(f" {c} " if c else " " for c in cells) + "|"


def reached(flags) -> str:
    flags = [f for f in flags if f is not None]
    if not flags:
        return "—"
    if all(flags):
        return "yes"
    if not any(flags):
        return "no"
    return f"{sum(flags)} of {len(flags)} runs"


# ---------------------------------------------------------------------------
# the benchmark's runs (docs/bench/)
# ---------------------------------------------------------------------------
def bench_runs(folder: Path | None = None) -> list[dict]:
    """The runs of ``motionbase bench --output`` in ``folder`` (docs/bench/), from one host."""
    folder = ROOT / "docs" / "bench" if folder is None else folder
    runs = [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]
    if not runs:
        raise ValueError(f"{folder}: no motionbase bench --output files")
    cpus = {r["machine"].get("cpu_model") for r in runs}
    if len(cpus) != 1:
        raise ValueError(f"{folder}: runs from more than one host ({', '.join(sorted(map(str, cpus)))})")
    return runs


def _entry(runs, name, stat="median_us"):
    return [next(e[stat] for e in r["entries"] if e["name"] == name) for r in runs]


def _target(runs, key):
    return [r["targets"][key]["value"] for r in runs]


def _goal(runs, key) -> str:
    from motionbase.bench.targets import TARGETS

    return f"{'≤' if TARGETS[key][2] == 'max' else '≥'} {_plain(runs[0]['targets'][key]['goal'])}"


def _plain(goal: float) -> str:
    """A target as it is written: 0.5, 10, 2,000."""
    return f"{goal:,g}"


def _reached(runs, key) -> str:
    return reached([r["targets"][key]["reached"] for r in runs])


def _measure(runs, key):
    return [r["measures"][key] for r in runs]


def _bench_caption(runs, load: str) -> str:
    m = runs[0]["machine"]
    dates = ", ".join(sorted({r.get("date", "?") for r in runs}))
    return (f"*{len(runs)} runs of `motionbase bench` on {dates} (`docs/bench/`): "
            f"{m.get('cpu_model') or 'an unnamed CPU'}, {m['cpus']} cores, {load}; the range over the runs.*")


def speed_block(runs: list[dict]) -> str:
    """docs/speed.md's table: every timing of the benchmark, the peers beside ours, and the targets."""
    loads = [r["machine"].get("load_avg_1min") for r in runs]
    load = "timed on one" + (f", load average {min(loads):.1f}–{max(loads):.1f}" if None not in loads else "")
    def e(name, stat="median_us"):
        return _entry(runs, name, stat)

    def t(key):
        return _target(runs, key)

    def m(key):
        return _measure(runs, key)

    def g(key):
        return _goal(runs, key)

    def ok(key):
        return _reached(runs, key)

    rows = [
        ("NOC leg forces, compiled batch, µs/sample",
         f"{span(e('noc_batch'))} ({span(e('noc_batch', 'samples_per_s'), 1e-6)} M samples/s)",
         f"MuJoCo `mj_inverse` + site Jacobians + solve {span(e('peer_mujoco'))}; bare Pinocchio loop "
         f"{span(e('peer_pinocchio'))}; a bare `mj_inverse` call {span(e('peer_mj_inverse'))}",
         f"≥ {_plain(runs[0]['targets']['batch_forces_samples_per_s']['goal'] / 1e6)} M samples/s; "
         f"{g('batch_forces_vs_bare_mj_inverse')}x a bare `mj_inverse`",
         f"{ok('batch_forces_samples_per_s')}; {ok('batch_forces_vs_bare_mj_inverse')}: "
         f"{span(t('batch_forces_vs_bare_mj_inverse'))}x"),
        ("NOC leg forces, one compiled call, µs", span(t("noc_single_us")), "", g("noc_single_us"),
         ok("noc_single_us")),
        ("NOC leg forces, the paper's `N = N1 + N2 J`, NumPy batch, µs/sample", span(e("noc_matrix")),
         "", "", ""),
        ("Pinocchio route, per sample, µs", span(e("pinocchio_single")),
         f"the bare `rnea` + Jacobian + solve loop {span(e('peer_pinocchio'))}",
         f"{g('pinocchio_single_vs_peer')}x the bare loop",
         f"{ok('pinocchio_single_vs_peer')}: {span(t('pinocchio_single_vs_peer'))}x"),
        ("Pinocchio constrained route, per sample, µs", span(e("pinocchio_constraint")), "", "", ""),
        ("FK, warm, one call per sample, µs", f"{span(t('fk_single_us'))}; batch {span(e('fk_batch'))}",
         f"NumPy Newton {span(e('fk_numpy'))}", g("fk_single_us"), ok("fk_single_us")),
        ("forward dynamics: one `ddx` / one RK4 step, µs",
         f"{span(e('fd_accel'))} / {span(e('fd_step_rk4'))}",
         f"`pin.constraintDynamics` {span(e('fd_accel_pinocchio'))} per `ddx`", "", ""),
        ("IK pose + rates, NumPy batch, µs/sample", span(e("ik_batch")), "", "", ""),
        ("workspace: IK + every limit + condition, 101³ grid",
         f"{span(t('workspace_grid_poses_per_s'), 1e-6)} M poses/s", "",
         f"≥ {_plain(runs[0]['targets']['workspace_grid_poses_per_s']['goal'] / 1e6)} M poses/s",
         ok("workspace_grid_poses_per_s")),
        ("excursions, 6 ends to 1e-12, + envelope, per machine, ms", span(m("workspace_envelope_ms")),
         "", "", ""),
        ("cueing: `MotionCueing.step`, µs", span(t("cueing_step_us")), "", g("cueing_step_us"),
         ok("cueing_step_us")),
        ("cueing: an hour of 100 Hz flight + IK + limits",
         f"{span(m('cueing_offline_s'))} s: {span(t('cueing_offline_x_realtime'))}x real time", "",
         f"{g('cueing_offline_x_realtime')}x", ok("cueing_offline_x_realtime")),
        ("optimal cueing: one MPC step at 100 Hz, p50 / p99 / max, ms",
         f"{span(m('mpc_step_p50_ms'))} / {span(t('mpc_step_p99_ms'))} / {span(m('mpc_step_max_ms'))}", "",
         f"p99 {g('mpc_step_p99_ms')}", ok("mpc_step_p99_ms")),
        ("optimal cueing: an hour offline, s", span(t("mpc_hour_s")), "", g("mpc_hour_s"), ok("mpc_hour_s")),
        ("control: ctc + ideal plant, one 1 kHz step, µs", span(t("control_step_us")), "",
         g("control_step_us"), ok("control_step_us")),
        ("control: ctc + hydraulic plant + force loop",
         f"{span(e('control_ctc_hydraulic'))} µs a step: "
         f"{span(t('control_hydraulic_x_realtime'))}x real time",
         "", f"{g('control_hydraulic_x_realtime')}x", ok("control_hydraulic_x_realtime")),
        ("identification: 30 s at 1 kHz, spline rates included, s", span(t("identify_30s_1khz_s")), "",
         g("identify_30s_1khz_s"), ok("identify_30s_1khz_s")),
        ("sweep: one design, 4 manoeuvres x 301 samples, every limit, excursions + envelope",
         f"{span(e('sweep_design'))} µs: {span(t('sweep_designs_per_s'))} designs/s", "",
         f"{g('sweep_designs_per_s')} designs/s", ok("sweep_designs_per_s")),
        ("sweep: 2 in-process workers against one", f"{span(t('sweep_scaling_2_workers'))}x", "",
         f"{g('sweep_scaling_2_workers')}x", ok("sweep_scaling_2_workers")),
        ("Stewart platform: leg forces, compiled batch, µs/sample",
         f"{span(e('stewart6_forces_batch'))} "
         f"({span(t('stewart6_batch_forces_samples_per_s'), 1e-6)} M samples/s)",
         f"the 13-body NumPy route {span(e('stewart6_forces_numpy'))}",
         f"≥ {_plain(runs[0]['targets']['stewart6_batch_forces_samples_per_s']['goal'] / 1e6)} M samples/s",
         ok("stewart6_batch_forces_samples_per_s")),
        ("Stewart platform: one compiled call / one guard tick, µs",
         f"{span(m('stewart6_single_forces_us'))} / {span(m('stewart6_guard_step_us'))}", "", "", ""),
        ("Stewart sweep: one design on 4 x 301 samples",
         f"{span(e('stewart6_sweep'))} µs: {span(t('stewart6_sweep_designs_per_s'))} designs/s", "",
         f"{g('stewart6_sweep_designs_per_s')} designs/s", ok("stewart6_sweep_designs_per_s")),
    ]
    for rate, label in (("500", "500 Hz"), ("1000", "1 kHz")):
        keys = [f"live_{rate}_{k}"
                for k in ("jitter_p99_ms", "jitter_max_ms", "latency_p99_ms", "work_p99_us")]
        v = [span(t(k)) for k in keys]
        rows.append((f"live at {label}: jitter p99 / max, ms; latency p99, ms; work p99, µs",
                     f"{v[0]} / {v[1]}; {v[2]}; {v[3]}", "",
                     f"{g(keys[0])} / {g(keys[1])}; {g(keys[2])}; {g(keys[3])}",
                     f"{ok(keys[0])} / {ok(keys[1])}; {ok(keys[2])}; {ok(keys[3])}"))
    rows.append(("`motionbase paper`, s", span(t("paper_wall_s")), "", g("paper_wall_s"), ok("paper_wall_s")))
    lines = [_bench_caption(runs, load), "", "| what | ours | peer | target | reached |",
             "| --- | --- | --- | --- | --- |"]
    lines += [row(r) for r in rows]
    return "\n".join(lines)


def live_block(runs: list[dict]) -> str:
    """docs/live.md's timing: the benchmark's live loop at 500 Hz and 1 kHz against its targets."""
    loads = [r["live"][rate].get("load_avg_1min_before") for r in runs for rate in ("500", "1000")]
    load = "the loop not pinned" + (f", load average {min(loads):.1f}–{max(loads):.1f} before each rate"
                                    if None not in loads else "")
    rates = (("500", "500 Hz"), ("1000", "1 kHz"))
    rows = []
    for what, key, goal in (("jitter p99, ms", "jitter_p99_ms", None),
                            ("jitter max, ms", "jitter_max_ms", None),
                            ("latency p99, ms", "latency_p99_ms", "a tick + 0.5"),
                            ("work per tick p99, µs", "work_p99_us", None)):
        vals = [span(_target(runs, f"live_{r}_{key}")) for r, _ in rates]
        goals = [_goal(runs, f"live_{r}_{key}") for r, _ in rates]
        target = goals[0] if goal is None else f"≤ {goal}: {' / '.join(g.removeprefix('≤ ') for g in goals)}"
        rows.append([what, *vals, target, " / ".join(_reached(runs, f"live_{r}_{key}") for r, _ in rates)])
    for what, key in (("overruns in a run", "overruns"), ("ticks in a run", "ticks")):
        rows.append([what, *(span([x["live"][r][key] for x in runs]) for r, _ in rates), "", ""])
    lines = [_bench_caption(runs, load), "", "| what | 500 Hz | 1 kHz | target | reached at 500 Hz / 1 kHz |",
             "| --- | --- | --- | --- | --- |"]
    lines += [row(r) for r in rows]
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# docs/results/
# ---------------------------------------------------------------------------
def machines_block(data: dict) -> str:
    """docs/machines.md's comparison: ``machines compare``'s table of its comparison.json."""
    from motionbase.compare_machines import markdown

    table = markdown(data["comparison"]).split("\n\n", 1)[0]
    h = data["host"]
    files = " against ".join(f"`{p}`" for p in data["params"])
    flights = ", ".join(f"`{f}`" for f in data["comparison"]["machines"][0]["flights"])
    caption = (f"*Measured on {data['date']} with `machines compare`, {files}, on {data['flights']} "
               f"({flights}): "
               f"{data['wall_s']:.0f} s on a {h['cpus']}-core {h['cpu_model']}, {h['load']}. "
               "Only the time depends on the host.*")
    return caption + "\n\n" + table


def mpc_block(data: dict) -> str:
    """docs/mpc.md's comparison: the perceived error of each cueing over the default washout's, per flight."""
    names = {"washout tuned": "tuned washout", "mpc": "MPC, constant", "mpc adaptive": "MPC, adaptive",
             "mpc oracle": "MPC oracle"}
    host = ("deterministic runs: the host does not change the numbers" if data.get("deterministic")
            else f"on {data['host']}")
    caption = (f"*Measured on {data['date']} with `scripts/cueing_fair.py --adaptive`, {host}; "
               f"{data['tuned']}.*")
    lines = [caption, "", "| machine | " + " | ".join(names[c] for c in data["columns"]) + " |",
             "| --- |" + " --- |" * len(data["columns"])]
    for m in data["machines"]:
        cells = []
        for c in data["columns"]:
            a = m["algorithms"].get(c)
            if a is None:
                cells.append("")
            elif a.get("ratios"):
                if len(a["ratios"]) != len(data["flights"]):
                    raise ValueError(f"mpc-fair: {m['label']}, {c}: {len(a['ratios'])} ratios for "
                                     f"{len(data['flights'])} flights")
                cells.append(", ".join(f"{r:.3f}" for r in a["ratios"]) + f"; mean **{a['mean']:.3f}**")
            else:
                cells.append(f"mean {a['mean']:.3f} (worst {a['worst']:.3f})")
        lines.append(row([m["label"], *cells]))
    return "\n".join(lines)


def _load(rel: str) -> dict:
    return json.loads((ROOT / rel).read_text())


#: name -> (page, the data it is rendered from, the renderer)
BLOCKS = {
    "speed": ("docs/speed.md", "docs/bench/*.json", lambda: speed_block(bench_runs())),
    "live-timing": ("docs/live.md", "docs/bench/*.json", lambda: live_block(bench_runs())),
    "machines-compare": ("docs/machines.md", "docs/results/machines-compare.json",
                         lambda: machines_block(_load("docs/results/machines-compare.json"))),
    "mpc-fair": ("docs/mpc.md", "docs/results/mpc-fair.json",
                 lambda: mpc_block(_load("docs/results/mpc-fair.json"))),
}


def render(name: str) -> str:
    """The block ``name`` as its data gives it (the text between its markers, without them)."""
    return BLOCKS[name][2]()


def on_page(name: str, text: str | None = None) -> str:
    """The block ``name`` as its page has it now (the text between its markers, without them)."""
    page = BLOCKS[name][0]
    text = (ROOT / page).read_text() if text is None else text
    if text.count(begin(name)) != 1 or text.count(end(name)) != 1:
        raise ValueError(f"{page}: needs one {begin(name)} and one {end(name)}")
    return text[text.index(begin(name)) + len(begin(name)):text.index(end(name))].strip("\n")


def write(name: str) -> bool:
    """Rewrite the block ``name`` in its page from its data; whether the page changed."""
    path = ROOT / BLOCKS[name][0]
    text = path.read_text()
    on_page(name, text)
    a, b = text.index(begin(name)) + len(begin(name)), text.index(end(name))
    new = text[:a] + "\n" + render(name) + "\n" + text[b:]
    if new != text:
        path.write_text(new)
    return new != text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="The results blocks of the user pages, from their data")
    p.add_argument("--write", action="store_true", help="rewrite every block from its data")
    p.add_argument("names", nargs="*", help=f"blocks (default: all: {', '.join(BLOCKS)})")
    args = p.parse_args(argv)
    names = args.names or list(BLOCKS)
    unknown = [n for n in names if n not in BLOCKS]
    if unknown:
        print(f"unknown block(s) {', '.join(unknown)}; known: {', '.join(BLOCKS)}", file=sys.stderr)
        return 2
    stale = []
    for name in names:
        page, data, _ = BLOCKS[name]
        if args.write:
            print(f"{page}: {name} {'rewritten' if write(name) else 'unchanged'} from {data}")
        elif on_page(name) != render(name):
            stale.append(name)
            print(f"{page}: {name} differs from {data}", file=sys.stderr)
    if stale:
        print("rewrite with: python scripts/results_blocks.py --write", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
