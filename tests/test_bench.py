"""The benchmark runs end to end (short mode, once: the script, which is the command), its result holds
every section and target, and its agreement check bites (a fast wrong answer stops it at once)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionbase import fast
from motionbase.bench import TARGETS, BenchmarkError, run_benchmark
from motionbase.cli import main

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "benchmark.py"
SHORT = ["--samples", "30", "--repeats", "2", "--no-paper", "--grid", "15", "--cue-hours", "0.01", "--quiet"]


@pytest.fixture(scope="module")
def bench_run(tmp_path_factory):
    """One short benchmark through scripts/benchmark.py (the command ``motionbase bench``): its JSON
    file and what it printed."""
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    res = subprocess.run([sys.executable, str(SCRIPT), *SHORT, "--output", str(out)], capture_output=True,
                         text=True, timeout=1200)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(out.read_text()), res.stdout


def test_short_benchmark_runs_and_agrees(bench_run):
    result, _ = bench_run
    names = {e["name"] for e in result["entries"]}
    assert {"ik_batch", "fk_single", "fk_batch", "noc_batch", "noc_single", "pinocchio_single",
            "peer_pinocchio", "peer_mujoco", "fd_step_rk4", "workspace_grid", "workspace_envelope",
            "stewart6_forces_batch", "stewart6_forces_single", "stewart6_guard_step", "stewart6_sweep",
            "stewart6_sweep_default"} <= names
    assert result["agreement"]["stewart6_fast_vs_pinocchio_max_diff_N"] < 1e-6
    assert result["agreement"]["stewart6_sweep_excursion_max_diff"] < 1e-9
    assert result["targets"]["stewart6_sweep_designs_per_s"]["value"] > 0
    assert result["agreement"]["workspace_feasible_mismatches"] == 0
    assert result["measures"]["workspace_envelope_ms"] > 0
    assert result["agreement"]["cueing_stream_vs_offline_max_diff"] < 1e-12
    assert {"cueing_step", "cueing_offline"} <= names
    assert result["agreement"]["passed"]
    assert result["agreement"]["peer_mujoco_max_diff_N"] < 1e-6 * result["agreement"]["peak_N"]
    for e in result["entries"]:
        assert e["min_us"] <= e["median_us"] <= e["max_us"] and e["repeats"] == 2
    assert set(result["targets"]) == set(TARGETS)
    assert result["targets"]["paper_wall_s"]["reached"] is None  # not measured in short mode
    for rate in ("500", "1000"):  # the live loop ran at both rates with a sender process
        live = result["live"][rate]
        assert live["ticks"] > 0.9 * int(rate) * 2 and live["latency_ms"]["p50"] > 0
        assert result["targets"][f"live_{rate}_work_p99_us"]["value"] == live["work_us"]["p99"]
    assert result["samples"] == 30 and np.isfinite([e["median_us"] for e in result["entries"]]).all()
    assert result["machine"]["cpu_model"] and result["date"]


def test_the_script_prints_the_tables(bench_run):
    _, text = bench_run
    assert "peer_mujoco / noc_batch" in text and "agreement (passed" in text and "targets:" in text


def test_a_fast_wrong_answer_is_caught(monkeypatch):
    """Leg forces off by a newton: the benchmark stops at the dynamics section (the first), naming it."""
    real = fast.leg_forces_batch
    sections = []

    def off_by_a_newton(model, x, dx=None, ddx=None, out=None):
        f = real(model, x, dx, ddx, out)
        f += 1.0
        return f

    monkeypatch.setattr(fast, "leg_forces_batch", off_by_a_newton)
    with pytest.raises(BenchmarkError, match="noc_batch"):
        run_benchmark(samples=10, repeats=1, paper=False, grid=5, cue_hours=0.01, progress=sections.append)
    assert "workspace_grid" not in sections and "noc_batch" in sections


def test_cli_bench_refuses_bad_arguments():
    assert main(["bench", "--output", "b.csv"]) == 2
    assert main(["bench", "--samples", "1"]) == 2


def test_the_readmes_speed_table_is_the_one_its_bench_files_give():
    """The README's speed table is written by `python -m motionbase.bench.readme docs/bench/*.json --write
    README.md` from the committed runs: regenerated here, it is the same, and those runs come from one host
    (the CPU named in the table)."""
    from motionbase.bench.readme import BEGIN, END, speed_table

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    table = readme[readme.index(BEGIN) + len(BEGIN):readme.index(END)].strip()
    runs = [json.loads(p.read_text()) for p in sorted((root / "docs" / "bench").glob("*.json"))]
    assert len(runs) >= 3
    assert table == speed_table(runs).strip()
    assert runs[0]["machine"]["cpu_model"] in table


def test_the_speed_table_refuses_runs_from_two_hosts(bench_run):
    from motionbase.bench.readme import speed_table

    result, _ = bench_run
    other = json.loads(json.dumps(result))
    other["machine"]["cpu_model"] = "another CPU"
    with pytest.raises(ValueError, match="more than one host"):
        speed_table([result, other])
    assert "| leg forces, compiled batch (samples/s) |" in speed_table([result])
