"""Sweeps and optimisation against the single-design library calls, on a local and a real
Dask cluster, with a worker killed and a sweep killed and resumed.

References: the leg forces of :func:`motionbase.fast.leg_forces_batch` and the leg rates
of the numpy IK (:func:`motionbase.kinematics.inverse_kinematics`) for one
``Parameters`` at a time, the excursions and envelope of :mod:`motionbase.workspace`, the
per-pose margins of :func:`motionbase.workspace.limit_margins`; the sampling properties of
a Latin hypercube; a brute-force Pareto front.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from motionbase import Parameters, fast
from motionbase.cli import main
from motionbase.kinematics import inverse_kinematics
from motionbase.sweep.design import SLOTS, _build, flat_of, params_from_flat
from motionbase.sweep.engine import SweepError, cluster, read_results, run_sweep
from motionbase.sweep.plots import pareto_mask, write_plots
from motionbase.sweep.space import SpaceError, space_from_dict
from motionbase.sweep.table import build_job, evaluate_range, margin_column
from motionbase.workspace import build_workspace, envelope, excursions, limit_margins
from motionbase.workspace.limits import LIMIT_NAMES, POSE_LIMITS

LIMITS = dict(
    length_range=np.array([0.8, 2.0]),
    force_range=np.array([-12000.0, 15000.0]),
    speed_max=0.8,
    diameter=0.12,
    base_cone_deg=50.0,
    platform_cone_deg=70.0,
)
BASE = Parameters().replace(**LIMITS)
SPACE = {
    "sweep": {
        "geometry.base_side": [1.6, 1.9, 2.4],
        "platform.com[2]": {"min": 0.0, "max": 0.6, "count": 3},
        "legs.length_range[1]": [1.7, 2.0],
    }
}
BASE_TOML = """
[legs]
length_range = [0.8, 2.0]
force_range = [-12000.0, 15000.0]
speed_max = 0.8
diameter = 0.12
[joints]
base_cone_deg = 50.0
platform_cone_deg = 70.0
"""
SPACE_TOML = """
[sweep]
"geometry.base_side" = [1.6, 1.9, 2.4]
"platform.com[2]" = { min = 0.0, max = 0.6, count = 3 }
"legs.length_range[1]" = [1.7, 2.0]
"""


def small_job(samples: int = 61):
    return build_job(space_from_dict(SPACE, BASE), samples=samples)


# ---------------------------------------------------------------------------
# the design vector
# ---------------------------------------------------------------------------
def test_flat_vector_builds_the_models_of_the_library():
    p = BASE.replace(platform_com=[0.01, 0.3, 0.2], neutral=[1.15, 0.02, -0.01], singular_cond=50.0)
    th, lim, x0 = np.empty(47), np.empty(15), np.empty(3)
    _build(flat_of(p), th, lim, x0)
    np.testing.assert_allclose(th, fast.build_model(p).theta, rtol=0, atol=1e-15)
    ws = build_workspace(p)
    keep = np.ones(15, bool)
    keep[11] = False  # the assembly branch is set by the kernel from the neutral pose
    np.testing.assert_allclose(lim[keep], ws.lim[keep], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(x0, p.neutral)
    assert params_from_flat(Parameters(), flat_of(p)) == p


def test_every_scalar_of_the_schema_has_a_slot():
    keys = set(SLOTS)
    d = Parameters().to_dict()
    for section, table in d.items():
        for leaf, value in table.items() if isinstance(table, dict) else [(None, table)]:
            key = f"{section}.{leaf}" if leaf else section
            if key == "cockpit.head":
                continue  # not a property of the machine's mechanics
            arr = np.asarray(value)
            names = (
                [key]
                if arr.ndim == 0
                else [key + "".join(f"[{i}]" for i in idx) for idx in np.ndindex(arr.shape)]
            )
            assert set(names) <= keys, key


# ---------------------------------------------------------------------------
# rows against the single-design library calls
# ---------------------------------------------------------------------------
def _reference(p: Parameters, motions: np.ndarray) -> dict:
    X, DX, DDX = motions[0:3].T, motions[3:6].T, motions[6:9].T
    F = fast.leg_forces_batch(fast.build_model(p), X, DX, DDX)
    dq = inverse_kinematics(p, X, DX, DDX).dq
    out = {"F": F, "dq": dq}
    try:
        ws = build_workspace(p)
    except Exception:
        return out
    out["ex"], out["env"] = excursions(ws), envelope(ws)
    out["margins"] = limit_margins(ws, X).min(axis=0)
    return out


def _check_rows(rows: list[dict], job) -> None:
    space = job.space
    assert [r["design"] for r in rows] == list(range(space.size))
    for r in rows:
        p = space.parameters([r[k] for k in space.keys])
        ref = _reference(p, job.motions)
        peak = np.abs(ref["F"]).max(axis=0)
        if "ex" not in ref:  # the neutral pose is outside: only feasibility and the binding limit
            assert r["feasible"] is False and r["binding"] in POSE_LIMITS
            continue
        tol = 1e-9 * peak.max()
        assert abs(r["peak_force_N"] - peak.max()) <= tol
        for i in range(3):
            assert abs(r[f"peak_force_leg{i + 1}_N"] - peak[i]) <= tol
            assert r[f"peak_speed_leg{i + 1}_m_s"] == pytest.approx(np.abs(ref["dq"][:, i]).max(), rel=1e-9)
            assert r[f"peak_power_leg{i + 1}_W"] == pytest.approx(
                np.abs(ref["F"][:, i] * ref["dq"][:, i]).max(), rel=1e-8
            )
        for axis in ("heave", "roll", "pitch"):
            lo, hi = ref["ex"][axis]["excursion"]
            assert r[f"{axis}_excursion_min"] == pytest.approx(lo, abs=1e-9)
            assert r[f"{axis}_excursion_max"] == pytest.approx(hi, abs=1e-9)
            assert [r[f"{axis}_excursion_min_limited_by"], r[f"{axis}_excursion_max_limited_by"]] == ref[
                "ex"
            ][axis]["excursion_limited_by"]
            env = ref["env"][axis]
            assert r[f"{axis}_velocity_max"] == pytest.approx(env["velocity_max"], rel=1e-12)
            assert [r[f"{axis}_acceleration_min"], r[f"{axis}_acceleration_max"]] == pytest.approx(
                env["acceleration"], rel=1e-9
            )
        for k, name in enumerate(POSE_LIMITS):
            assert r[margin_column(name)] == pytest.approx(ref["margins"][k], abs=1e-9), name
        lo_f, hi_f = LIMITS["force_range"]
        inside = (
            (ref["margins"] >= 0).all()
            and (np.abs(ref["dq"]) <= LIMITS["speed_max"]).all()
            and ((ref["F"] >= lo_f) & (ref["F"] <= hi_f)).all()
        )
        assert r["feasible"] == bool(inside)


def test_rows_equal_the_single_design_calls():
    job = small_job()
    rows = evaluate_range(job, 0, job.space.size).to_pylist()
    assert sum(r["feasible"] for r in rows) not in (0, len(rows))  # both kinds are tested
    _check_rows(rows, job)


def test_a_design_whose_neutral_pose_is_outside_is_an_infeasible_row():
    space = space_from_dict({"sweep": {"legs.length_range[1]": [1.1, 2.0]}}, BASE)
    rows = evaluate_range(build_job(space, samples=11), 0, 2).to_pylist()
    with pytest.raises(Exception, match="geometry.neutral"):
        build_workspace(space.parameters([1.1]))
    assert rows[0]["feasible"] is False and rows[0]["binding"].startswith("length_range")
    assert rows[0]["peak_force_N"] is None and rows[1]["peak_force_N"] > 0


# ---------------------------------------------------------------------------
# spaces
# ---------------------------------------------------------------------------
def test_grid_order_latin_strata_and_sobol_seeds():
    g = space_from_dict(
        {
            "sweep": {
                "platform.mass": [300.0, 400.0],
                "geometry.base_side": {"min": 1.8, "max": 2.2, "count": 3},
            }
        }
    )
    np.testing.assert_allclose(
        g.values(), [[300, 1.8], [300, 2.0], [300, 2.2], [400, 1.8], [400, 2.0], [400, 2.2]]
    )
    np.testing.assert_allclose(g.values(2, 5), g.values()[2:5])
    n = 50
    lhs = space_from_dict(
        {
            "sweep": {
                "platform.mass": {"min": 300.0, "max": 500.0},
                "platform.com[2]": {"min": 0.0, "max": 0.5},
            },
            "sampling": {"method": "latin", "samples": n, "seed": 3},
        }
    )
    v = lhs.values()
    for col, (lo, hi) in enumerate([(300, 500), (0, 0.5)]):
        strata = np.floor((v[:, col] - lo) / (hi - lo) * n).astype(int)
        assert sorted(strata) == list(range(n))  # one sample per stratum: a Latin hypercube
    spec = {
        "sweep": {"platform.mass": {"min": 300.0, "max": 500.0}, "geometry.base_side": [1.8, 2.2]},
        "sampling": {"method": "sobol", "samples": 16, "seed": 1},
    }
    a, b = space_from_dict(spec).values(), space_from_dict(spec).values()
    np.testing.assert_array_equal(a, b)
    assert a.shape == (32, 2) and set(a[:, 1]) == {1.8, 2.2}
    np.testing.assert_array_equal(a[:16, 0], a[16:, 0])  # the samples crossed with the listed values
    spec["sampling"]["seed"] = 2
    assert not np.array_equal(space_from_dict(spec).values(), a)
    assert ((a[:, 0] >= 300) & (a[:, 0] <= 500)).all()


@pytest.mark.parametrize(
    "sweep,sampling,message",
    [
        ({"geometry.bse_side": [1.8]}, None, "geometry.bse_side: unknown parameter"),
        ({"platform.com[3]": [0.1]}, None, "platform.com[3]: no such component"),
        (
            {"platform.mass": {"min": 500.0, "max": 300.0, "count": 3}},
            None,
            "platform.mass: min 500 is greater than max 300",
        ),
        (
            {"platform.mass": {"min": 300.0, "max": 500.0, "count": 0}},
            None,
            "platform.mass: count must be >= 1, got 0",
        ),
        ({"platform.mass": [300.0, -5.0]}, None, "platform.mass = -5: platform.mass: must be >= 0"),
        ({"geometry.platform_side": [1.0, 2.5]}, None, "geometry.platform_side = 2.5"),
        ({"platform.mass": {"min": 300.0, "max": 500.0}}, None, "platform.mass: a range without count"),
        ({"platform.mass": [300.0, "heavy"]}, None, "platform.mass: value 2 must be a number, got 'heavy'"),
        ({"platform.mass": []}, None, "platform.mass: the list of values is empty"),
        (
            {"platform.mass": {"min": 300.0, "max": 500.0}},
            {"method": "sobol"},
            'sampling.samples: method = "sobol" needs',
        ),
        (
            {"platform.mass": [300.0]},
            {"method": "random"},
            "sampling.method: must be one of grid, latin, sobol",
        ),
    ],
)
def test_bad_spaces_are_refused_naming_the_problem(tmp_path, capsys, sweep, sampling, message):
    with pytest.raises(SpaceError, match=None) as err:
        space_from_dict({"sweep": sweep, **({"sampling": sampling} if sampling else {})}, BASE)
    assert message in str(err.value)
    lines = [f'"{k}" = {_toml(v)}' for k, v in sweep.items()]
    text = "[sweep]\n" + "\n".join(lines) + "\n"
    if sampling:
        text += "[sampling]\n" + "\n".join(f"{k} = {_toml(v)}" for k, v in sampling.items()) + "\n"
    (tmp_path / "s.toml").write_text(text)
    out = tmp_path / "r.parquet"
    assert main(["sweep", "--space", str(tmp_path / "s.toml"), "--output", str(out)]) == 2
    err_lines = capsys.readouterr().err.strip().splitlines()
    assert len(err_lines) == 1 and err_lines[0].startswith("motionbase: error: ") and message in err_lines[0]
    assert not out.exists()


def _toml(v):
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, str):
        return f'"{v}"'
    return repr(v)


def test_unreachable_scheduler_is_named(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SPACE_TOML)
    (tmp_path / "b.toml").write_text(BASE_TOML)
    port = _free_port()
    code = main(
        [
            "sweep",
            "--space",
            str(tmp_path / "s.toml"),
            "--params",
            str(tmp_path / "b.toml"),
            "--scheduler",
            f"tcp://127.0.0.1:{port}",
            "--timeout",
            "1",
            "--output",
            str(tmp_path / "r.parquet"),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in err[0]
    assert not (tmp_path / "r.parquet").exists()


# ---------------------------------------------------------------------------
# the engine: local cluster, real cluster, killed worker, killed sweep
# ---------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _table_rows(path):
    return read_results(path).to_pylist()


def test_local_sweep_rows_equal_the_library(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SPACE_TOML)
    (tmp_path / "b.toml").write_text(BASE_TOML)
    out = tmp_path / "r.parquet"
    assert (
        main(
            [
                "sweep",
                "--space",
                str(tmp_path / "s.toml"),
                "--params",
                str(tmp_path / "b.toml"),
                "--samples",
                "61",
                "--workers",
                "2",
                "--output",
                str(out),
                "--plots",
                str(tmp_path / "plots"),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "swept 18 designs" in text and f"wrote {out}" in text
    _check_rows(_table_rows(out), small_job())
    pngs = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert "pareto.png" in pngs and len(pngs) == 4
    # the columns are the swept keys, exactly as written, then the results
    names = pq.read_schema(next(out.glob("part-*.parquet"))).names
    assert names[:4] == ["design", "geometry.base_side", "platform.com[2]", "legs.length_range[1]"]
    assert {margin_column(n) for n in LIMIT_NAMES} <= set(names)


@pytest.fixture
def dask_cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1, stopped afterwards."""
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    log = open(tmp_path / "dask.log", "w")  # noqa: SIM115 - closed below
    procs = [
        subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            stdout=log,
            stderr=log,
            env=env,
            start_new_session=True,
        )
    ]
    workers = []
    try:
        _wait_port(port)
        for _ in range(2):
            w = subprocess.Popen(
                [
                    dask,
                    "worker",
                    address,
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--no-dashboard",
                    "--no-nanny",
                ],
                stdout=log,
                stderr=log,
                env=env,
                start_new_session=True,
            )
            workers.append(w)
            procs.append(w)
        from distributed import Client

        with Client(address, timeout="20s") as c:
            c.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in procs[::-1]:  # workers first, then the scheduler
            if p.poll() is None:
                p.terminate()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        log.close()


def _wait_port(port: int, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise RuntimeError(f"the scheduler did not open port {port}")


def test_real_cluster_rows_and_a_killed_worker(tmp_path, capsys, dask_cluster):
    address, workers = dask_cluster
    (tmp_path / "s.toml").write_text(SPACE_TOML)
    (tmp_path / "b.toml").write_text(BASE_TOML)
    out = tmp_path / "r.parquet"
    assert (
        main(
            [
                "sweep",
                "--space",
                str(tmp_path / "s.toml"),
                "--params",
                str(tmp_path / "b.toml"),
                "--samples",
                "61",
                "--scheduler",
                address,
                "--output",
                str(out),
            ]
        )
        == 0
    )
    assert "on 2 workers" in capsys.readouterr().out
    _check_rows(_table_rows(out), small_job())

    # a longer sweep; one worker is killed (SIGKILL) once the first chunks are written
    space = space_from_dict(
        {
            "sweep": {
                "geometry.base_side": {"min": 1.6, "max": 2.4, "count": 30},
                "platform.com[2]": {"min": 0.0, "max": 0.6, "count": 8},
            }
        },
        BASE,
    )
    job = build_job(space, samples=2001)
    reference = evaluate_range(job, 0, space.size)
    killed = []

    def kill_one(index):
        if not killed:
            os.kill(workers[0].pid, signal.SIGKILL)
            killed.append(index)

    from distributed import Client

    with Client(address, timeout="20s") as client:
        summary = run_sweep(job, tmp_path / "k.parquet", client, chunk=6, on_chunk=kill_one)
        alive = len(client.scheduler_info(n_workers=-1)["workers"])
    assert killed and workers[0].wait(timeout=10) == -signal.SIGKILL and alive == 1
    table = read_results(tmp_path / "k.parquet")
    assert summary.computed == space.size == table.num_rows
    assert table["design"].to_pylist() == list(range(space.size))  # every design exactly once
    assert table.equals(reference)


def test_a_killed_sweep_resumes_to_the_uninterrupted_dataset(tmp_path):
    (tmp_path / "s.toml").write_text("""
[sweep]
"geometry.base_side" = { min = 1.6, max = 2.4, count = 40 }
"platform.mass" = { min = 300.0, max = 600.0 }
[sampling]
method = "sobol"
samples = 16
seed = 7
""")
    args = [
        "-m",
        "motionbase",
        "sweep",
        "--space",
        str(tmp_path / "s.toml"),
        "--samples",
        "1001",
        "--chunk",
        "8",
        "--workers",
        "1",
    ]
    whole = tmp_path / "whole.parquet"
    subprocess.run([sys.executable, *args, "--output", str(whole)], check=True, capture_output=True)
    part = tmp_path / "part.parquet"
    proc = subprocess.Popen(
        [sys.executable, *args, "--output", str(part)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    end = time.monotonic() + 60
    while len(list(part.glob("part-*.parquet"))) < 3 and time.monotonic() < end and proc.poll() is None:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list(part.glob("part-*.parquet")))
    assert 3 <= done < 80, done  # killed part-way
    with pytest.raises(SweepError, match="chunks are missing"):
        read_results(part)
    res = subprocess.run([sys.executable, *args, "--output", str(part)], capture_output=True, text=True)
    assert res.returncode == 2 and "pass --resume" in res.stderr
    res = subprocess.run(
        [sys.executable, *args, "--output", str(part), "--resume"], capture_output=True, text=True
    )
    assert res.returncode == 0, res.stderr
    assert f"resumed: {8 * done} designs were already done" in res.stdout
    assert read_results(part).equals(read_results(whole))
    # the same --output with another space is refused
    (tmp_path / "s.toml").write_text((tmp_path / "s.toml").read_text().replace("seed = 7", "seed = 8"))
    res = subprocess.run(
        [sys.executable, *args, "--output", str(part), "--resume"], capture_output=True, text=True
    )
    assert res.returncode == 2 and "holds another sweep" in res.stderr


# ---------------------------------------------------------------------------
# optimisation
# ---------------------------------------------------------------------------
def test_optimize_finds_the_optimum_known_by_construction(tmp_path, capsys):
    """Peak force grows with the platform mass, so the lightest platform whose peak force is at
    least F(430 kg) is 430 kg."""
    m_star = 430.0
    job = build_job(space_from_dict({"sweep": {"platform.mass": {"min": 200.0, "max": 800.0}}}, search=True))
    X = job.motions
    F_star = np.abs(
        fast.leg_forces_batch(
            fast.build_model(Parameters().replace(platform_mass=m_star)), X[0:3].T, X[3:6].T, X[6:9].T
        )
    ).max()
    (tmp_path / "s.toml").write_text('[sweep]\n"platform.mass" = { min = 200.0, max = 800.0 }\n')
    best = tmp_path / "best.toml"
    assert (
        main(
            [
                "optimize",
                "--space",
                str(tmp_path / "s.toml"),
                "--objective",
                "peak_force",
                "--require",
                f"peak_force >= {float(F_star)!r}",
                "--trials",
                "60",
                "--workers",
                "2",
                "--output",
                str(best),
            ]
        )
        == 0
    )
    from motionbase.params import load_params

    found = load_params(best)
    assert found.platform_mass == pytest.approx(m_star, rel=2e-3)
    history = pq.read_table(tmp_path / "best_trials.parquet")
    assert history.num_rows == 60 and history["trial"].to_pylist() == list(range(60))
    assert "best: trial" in capsys.readouterr().out
    # requirements nothing meets: exit 1, no parameter file
    best.unlink()
    assert (
        main(
            [
                "optimize",
                "--space",
                str(tmp_path / "s.toml"),
                "--objective",
                "peak_force",
                "--require",
                "peak_force <= 10",
                "--trials",
                "5",
                "--workers",
                "1",
                "--output",
                str(best),
            ]
        )
        == 1
    )
    assert not best.exists()
    assert "peak_force <= 10: met by 0 of 5 trials" in capsys.readouterr().out


def test_multi_objective_optimize_writes_the_pareto_set(tmp_path, capsys):
    """Lightest force against heaviest platform over platform mass x base size: the Pareto
    set written is exactly the non-dominated trials (brute force), it is monotone in the way
    the directions say, its files are complete parameter sets whose peak force the compiled
    single-design route gives again, and it lies near the true front (a scan of the base size
    at each point's mass: median within 3 %, every point within 20 %; measured 1.0-1.2 % and
    7-10 % over runs at 90 trials)."""
    from motionbase.params import load_params

    (tmp_path / "s.toml").write_text(
        '[sweep]\n"platform.mass" = { min = 200.0, max = 800.0 }\n'
        '"geometry.base_side" = { min = 1.4, max = 2.6 }\n'
    )
    out = tmp_path / "front"
    code = main(
        [
            "optimize",
            "--space",
            str(tmp_path / "s.toml"),
            "--objective",
            "peak_force",
            "--objective",
            "max:platform.mass",
            "--require",
            "peak_force <= 9000",
            "--trials",
            "90",
            "--workers",
            "2",
            "--output",
            str(out),
        ]
    )
    assert code == 0
    assert "Pareto set:" in capsys.readouterr().out
    history = pq.read_table(out / "trials.parquet").to_pylist()
    assert len(history) == 90
    met = [r for r in history if r["peak_force_N"] <= 9000]
    assert [r["trial"] for r in history if r["meets_requirements"]] == [r["trial"] for r in met]
    brute = {
        a["trial"]
        for a in met
        if not any(
            b["peak_force_N"] <= a["peak_force_N"]
            and b["platform.mass"] >= a["platform.mass"]
            and (b["peak_force_N"] < a["peak_force_N"] or b["platform.mass"] > a["platform.mass"])
            for b in met
        )
    }
    assert {r["trial"] for r in history if r["pareto"]} == brute and len(brute) >= 5
    listed = (out / "pareto.csv").read_text().splitlines()
    assert listed[0] == "file,trial,peak_force_N,platform.mass,geometry.base_side"
    front = [line.split(",") for line in listed[1:]]
    assert {int(f[1]) for f in front} == brute
    force, mass = np.array([[float(f[2]), float(f[3])] for f in front]).T
    assert np.all(np.diff(force) > 0) and np.all(np.diff(mass) > 0)  # min force, max mass
    X = build_job(space_from_dict({"sweep": {"platform.mass": [300.0]}})).motions
    ratio = []
    for f in front:
        params = load_params(out / f[0])
        assert params.platform_mass == float(f[3]) and params.base_side == float(f[4])
        peak = np.abs(fast.leg_forces_batch(fast.build_model(params), X[0:3].T, X[3:6].T, X[6:9].T)).max()
        assert peak == pytest.approx(float(f[2]), rel=1e-9)
        sides = np.linspace(1.4, 2.6, 121)
        true = min(
            np.abs(
                fast.leg_forces_batch(
                    fast.build_model(params.replace(base_side=b)), X[0:3].T, X[3:6].T, X[6:9].T
                )
            ).max()
            for b in sides
        )
        assert peak >= true * (1 - 1e-12)
        ratio.append(peak / true)
    assert np.median(ratio) <= 1.03 and max(ratio) <= 1.2, ratio
    # nothing may be written into a folder that holds something
    code = main(
        [
            "optimize",
            "--space",
            str(tmp_path / "s.toml"),
            "--objective",
            "peak_force",
            "--objective",
            "max:platform.mass",
            "--output",
            str(out),
        ]
    )
    assert code == 2 and "new or empty folder" in capsys.readouterr().err


def test_optimize_progress_bar_counts_trials(tmp_path, capsys):
    (tmp_path / "s.toml").write_text('[sweep]\n"platform.mass" = { min = 200.0, max = 800.0 }\n')
    args = ["optimize", "--space", str(tmp_path / "s.toml"), "--objective", "peak_force", "--trials", "7"]
    args += ["--workers", "1", "--output", str(tmp_path / "b.toml")]
    assert main([*args, "--progress"]) == 0
    err = capsys.readouterr().err
    assert "optimize" in err and "7/7" in err and "trials/s" in err
    (tmp_path / "b.toml").unlink()
    assert main([*args, "--no-progress"]) == 0
    assert capsys.readouterr().err == ""


def test_killed_optimize_resumes_from_its_study_journal(tmp_path):
    """SIGKILL an optimisation keeping its trials in a journal, then --resume: the trials done
    are read back, not evaluated again (their rows are the stored ones, each equal to the
    single-design evaluation), the total is --trials, and the known optimum is still found."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    from motionbase.sweep.table import evaluate_values

    m_star, trials = 430.0, 70
    space = space_from_dict({"sweep": {"platform.mass": {"min": 200.0, "max": 800.0}}}, search=True)
    job = build_job(space)
    X = job.motions
    F_star = np.abs(
        fast.leg_forces_batch(
            fast.build_model(Parameters().replace(platform_mass=m_star)), X[0:3].T, X[3:6].T, X[6:9].T
        )
    ).max()
    (tmp_path / "s.toml").write_text('[sweep]\n"platform.mass" = { min = 200.0, max = 800.0 }\n')
    journal = tmp_path / "study.journal"
    args = [
        sys.executable,
        "-m",
        "motionbase",
        "optimize",
        "--space",
        str(tmp_path / "s.toml"),
        "--objective",
        "peak_force",
        "--require",
        f"peak_force >= {float(F_star)!r}",
        "--trials",
        str(trials),
        "--workers",
        "1",
        "--study",
        str(journal),
        "--output",
        str(tmp_path / "best.toml"),
    ]
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    end = time.monotonic() + 120
    while time.monotonic() < end and proc.poll() is None:
        if journal.exists() and journal.read_text(errors="replace").count('"row"') >= 12:
            break
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "best.toml").exists()
    study = optuna.load_study(
        study_name="motionbase-optimize", storage=JournalStorage(JournalFileBackend(str(journal)))
    )
    stored = {t.number: t.user_attrs["row"] for t in study.get_trials() if "row" in t.user_attrs}
    assert 12 <= len(stored) < trials, len(stored)  # killed part-way
    # the journal is not overwritten by accident, nor resumed into another optimisation
    res = subprocess.run(args, capture_output=True, text=True)
    assert res.returncode == 2 and "pass --resume" in res.stderr
    other = [a if a != "peak_force" else "peak_speed" for a in args]
    res = subprocess.run([*other, "--resume"], capture_output=True, text=True)
    assert res.returncode == 2 and "holds another optimisation" in res.stderr
    res = subprocess.run([*args, "--resume"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert f"resumed: {len(stored)} trials were already done" in res.stdout
    history = pq.read_table(tmp_path / "best_trials.parquet").to_pylist()
    assert len(history) == trials
    by_trial = {r["trial"]: r for r in history}
    for number, row in stored.items():  # read back, not recomputed under another number
        kept = {
            k: v for k, v in by_trial[number].items() if k not in ("trial", "meets_requirements", "pareto")
        }
        assert kept == {k: v for k, v in row.items() if k != "design"}
    masses = np.array([r["platform.mass"] for r in history])
    again = evaluate_values(job, masses[:, None]).to_pylist()
    for r, ref in zip(history, again, strict=True):
        for key in ("peak_force_N", "peak_force_leg1_N", "roll_excursion", "peak_speed_m_s"):
            assert r[key] == pytest.approx(ref[key], rel=1e-12), key
    study = optuna.load_study(
        study_name="motionbase-optimize", storage=JournalStorage(JournalFileBackend(str(journal)))
    )
    evaluated = [t for t in study.get_trials() if "row" in t.user_attrs]
    assert len(evaluated) == trials and all(t.state.is_finished() for t in study.get_trials())
    from motionbase.params import load_params

    assert load_params(tmp_path / "best.toml").platform_mass == pytest.approx(m_star, rel=2e-3)


@pytest.mark.parametrize(
    "args,message",
    [
        (["--objective", "peak_forse"], "unknown objective 'peak_forse'"),
        (["--objective", "peak_force", "--require", "roll_excursion > 0.3"], "write COLUMN >= VALUE"),
        (["--objective", "peak_force", "--require", "rol_excursion >= 0.3"], "no column 'rol_excursion'"),
        (["--objective", "peak_force", "--trials", "0"], "--trials must be >= 1"),
        (["--objective", "peak_force", "--resume"], "--resume continues the journal of --study"),
        (["--objective", "peak_force", "--objective", "max:roll_excursion", "--maximize"], "write max:NAME"),
        (["--objective", "peak_force", "--objective", "min:peak_force_N"], "an objective is given twice"),
        (["--objective", "max:peak_forse"], "unknown objective 'peak_forse'"),
        (["--objective", "peak_force", "--study", "/no/such/dir/s.journal"], "folder /no/such/dir does not"),
    ],
)
def test_optimize_refuses_bad_objectives_and_requirements(tmp_path, capsys, args, message):
    (tmp_path / "s.toml").write_text('[sweep]\n"platform.mass" = { min = 200.0, max = 800.0 }\n')
    code = main(
        [
            "optimize",
            "--space",
            str(tmp_path / "s.toml"),
            *args,
            "--output",
            str(tmp_path / ("b.toml" if args.count("--objective") == 1 else "front")),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0]


# ---------------------------------------------------------------------------
# plots
# ---------------------------------------------------------------------------
def test_pareto_front_against_brute_force():
    rng = np.random.default_rng(0)
    cost, gain = rng.random(300), rng.random(300)
    cost[5] = np.nan
    brute = np.array(
        [
            np.isfinite(cost[i])
            and not any(
                (cost[j] <= cost[i] and gain[j] >= gain[i] and (cost[j] < cost[i] or gain[j] > gain[i]))
                for j in range(300)
                if np.isfinite(cost[j])
            )
            for i in range(300)
        ]
    )
    np.testing.assert_array_equal(pareto_mask(cost, gain), brute)


def test_plots_are_written(tmp_path):
    job = small_job(samples=21)
    paths = write_plots(evaluate_range(job, 0, job.space.size), list(job.space.keys), tmp_path)
    assert len(paths) == 4
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 20_000


def test_cluster_context_runs_a_sweep_in_process(tmp_path):
    job = small_job(samples=21)
    with cluster(workers=2) as client:
        s = run_sweep(job, tmp_path / "r.parquet", client)
    assert s.workers == 2 and s.computed == job.space.size
    assert read_results(tmp_path / "r.parquet").equals(evaluate_range(job, 0, job.space.size))


def test_rates_are_printed_for_people():
    """A first run's rate (compiling included) once printed as "0 designs/s": small rates keep two
    significant digits, large ones are grouped by thousands."""
    from motionbase.cli.sweep import _rate

    assert [_rate(v) for v in (0.168, 3.04, 51.4, 1234.0, 98765.4)] == ["0.17", "3", "51", "1,234", "98,765"]
    assert _rate(math.inf) == "too fast to time"
