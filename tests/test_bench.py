"""The benchmark runs end to end (short mode) and its agreement check bites."""

import json

import numpy as np
import pytest

from motionbase import fast
from motionbase.bench import TARGETS, BenchmarkError, format_benchmark, run_benchmark
from motionbase.cli import main


def test_short_benchmark_runs_and_agrees():
    result = run_benchmark(samples=30, repeats=2, paper=False, grid=15, cue_hours=0.01)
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
    json.dumps(result)  # JSON-ready
    text = format_benchmark(result)
    assert "peer_mujoco / noc_batch" in text and "agreement (passed" in text


def test_a_fast_wrong_answer_is_caught(monkeypatch):
    real = fast.leg_forces_batch

    def off_by_a_newton(model, x, dx=None, ddx=None, out=None):
        f = real(model, x, dx, ddx, out)
        f += 1.0
        return f

    monkeypatch.setattr(fast, "leg_forces_batch", off_by_a_newton)
    with pytest.raises(BenchmarkError, match="noc_batch"):
        run_benchmark(samples=10, repeats=1, paper=False, grid=5, cue_hours=0.01)


def test_cli_bench_writes_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--samples", "20", "--repeats", "1", "--no-paper", "--quiet", "--grid", "9",
                 "--cue-hours", "0.005",
                 "--output", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["samples"] == 20 and result["agreement"]["passed"]
    assert np.isfinite([e["median_us"] for e in result["entries"]]).all()
    assert "targets:" in capsys.readouterr().out
    assert main(["bench", "--output", "b.csv"]) == 2
    assert main(["bench", "--samples", "1"]) == 2
