"""Stewart sweeps and optimisation against the single-design library calls.

References that share no code with the compiled sweep kernel (:mod:`motionbase.machines.stewart6.sweep`):
the NumPy margins of every pose limit (:func:`motionbase.machines.stewart6.workspace.margins_batch`), the
13-body NumPy leg forces by virtual power (:func:`motionbase.machines.stewart6.kinematics.leg_forces`),
NumPy's Jacobian (:func:`.kinematics.jacobian`) for the leg rates and the speed envelope, the NumPy
excursion search (:func:`.workspace.excursions`), the parameters' own joint points for the design vector,
and SVD condition numbers for the singularity bound.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from motionbase.cli import main
from motionbase.compare_machines import MachineSpec, standard_manoeuvre
from motionbase.machines.stewart6 import fast, kinematics, load_stewart
from motionbase.machines.stewart6 import workspace as ws
from motionbase.machines.stewart6.design import SLOTS, _build, flat_of, params_from_flat
from motionbase.machines.stewart6.params import DOF_NAMES, StewartParameters
from motionbase.machines.stewart6.sweep import LIMIT_NAMES, NUMERIC_COLUMNS
from motionbase.params import ParameterError
from motionbase.sweep.space import SpaceError, space_from_dict
from motionbase.sweep.table import build_job, evaluate_range, evaluate_values, margin_column

EXAMPLE = "examples/stewart.toml"


def base() -> StewartParameters:
    """The shipped machine with both joint cones given, so every limit kind is checked."""
    sp = load_stewart(EXAMPLE)
    return dataclasses.replace(sp, shared=sp.shared.replace(base_cone_deg=45.0, platform_cone_deg=60.0))


def rows_of(sp: StewartParameters, space: dict, manoeuvres=("heave", "roll", "pitch"), samples: int = 61):
    job = build_job(space_from_dict(space, sp), manoeuvres=manoeuvres, samples=samples)
    return job, evaluate_range(job, 0, job.space.size).to_pylist()


def forces13(sp, X, DX, DDX) -> np.ndarray:
    """The 13-body NumPy leg forces, sample by sample."""
    return np.array([kinematics.leg_forces(sp, x, v, a) for x, v, a in zip(X, DX, DDX, strict=True)])


def motions(sp, names=("heave", "roll", "pitch"), samples=61):
    parts = [standard_manoeuvre(MachineSpec("stewart6", sp, ""), n, samples) for n in names]
    return (np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts]),
            np.concatenate([p[3] for p in parts]))


# ---------------------------------------------------------------------------
# the design vector
# ---------------------------------------------------------------------------
def test_flat_vector_round_trip_and_the_compiled_model():
    sp = dataclasses.replace(base(), neutral=(0.01, -0.02, 1.05, 0.02, -0.01, 0.03), base_half_angle_deg=9.0)
    again = params_from_flat(sp, flat_of(sp))
    assert again.to_dict() == sp.to_dict()
    th, lim, x0 = np.empty(fast._SIZE), np.empty(fast._LIMSIZE), np.empty(6)
    _build(flat_of(sp), th, lim, x0)
    # the joint points from the parameters' own formulas (NumPy), not the kernel's trigonometry
    np.testing.assert_allclose(th, fast.build_model(sp).theta, atol=1e-15)
    np.testing.assert_allclose(lim, fast.build_limits(sp, 0.0), atol=1e-15)
    np.testing.assert_array_equal(x0, sp.neutral_pose)


def test_unknown_and_rph3_only_keys_are_refused_by_name():
    with pytest.raises(SpaceError, match="geometry.base_side: unknown parameter"):
        space_from_dict({"sweep": {"geometry.base_side": [1.0, 2.0]}}, base())
    with pytest.raises(SpaceError, match=r"geometry.neutral\[6\]: no such component"):
        space_from_dict({"sweep": {"geometry.neutral[6]": [0.0]}}, base())
    # the schema's own rule (0 <= half-angle < 60 deg) at a corner of the box
    with pytest.raises(SpaceError, match="base_half_angle_deg"):
        space_from_dict({"sweep": {"geometry.base_half_angle_deg": [10.0, 65.0]}}, base())
    assert "geometry.platform_radius" in SLOTS and "geometry.neutral[5]" in SLOTS


def test_singularity_bound_is_an_upper_bound_of_the_condition_number():
    sp = base()
    model, lim = fast.build_model(sp), fast.build_limits(sp)
    rng = np.random.default_rng(3)
    work = np.empty(fast.WORK_SIZE)
    z = np.zeros(6)
    ratios = []
    for _ in range(300):
        x = sp.neutral_pose + rng.uniform(-1, 1, 6) * [0.3, 0.3, 0.25, 0.6, 0.6, 0.9]
        s = (math.sin(x[3]), math.cos(x[3]), math.sin(x[4]), math.cos(x[4]), math.sin(x[5]), math.cos(x[5]))
        fast._geometry6(model.theta, x, z, *s, work)
        bound = fast._cond_bound(lim, x, s[0], s[1], s[4], s[5], work)
        J = kinematics.jacobian(sp, x)
        J[:, 3:] /= sp.platform_radius
        sv = np.linalg.svd(J, compute_uv=False)
        exact = sv[0] / sv[-1]
        assert bound >= exact * (1 - 1e-12)
        ratios.append(bound / exact)
    assert max(ratios) < 1e4  # not vacuous: a bound that is also near enough to decide most poses


# ---------------------------------------------------------------------------
# one row against the library
# ---------------------------------------------------------------------------
def test_row_matches_numpy_margins_forces_and_rates():
    sp = base()
    space = {"sweep": {"platform.mass": [500.0, 560.0]}}
    _, rows = rows_of(sp, space)
    for row in rows:
        p = dataclasses.replace(sp, shared=sp.shared.replace(platform_mass=row["platform.mass"]))
        X, DX, DDX = motions(p)
        F = forces13(p, X, DX, DDX)           # 13 bodies, NumPy
        M, names, dq = ws.motion_margins(p, X, DX, F)
        ref = dict(zip(names, M.min(0), strict=True))
        for name in LIMIT_NAMES:
            got = row[margin_column(name)]
            if name not in ref:
                assert got == math.inf, name
                continue
            want = ref[name]
            if name == "singular":
                # the sweep's unit, log(limit / cond); exact at the sample of the largest bound (the
                # module's rule where no sample reaches the limit): one of the samples' margins, and no
                # smaller than the smallest
                c = p.shared.singular_cond
                each = math.log(c) - np.log(c - M[:, names.index("singular")])
                assert got >= each.min() - 1e-12
                assert np.abs(each - got).min() < 1e-9
                continue
            scale = 1.0 if not name.startswith("force_range") else 1e4
            assert got == pytest.approx(want, abs=1e-9 * scale), name
        for i in range(6):
            assert row[f"peak_force_leg{i + 1}_N"] == pytest.approx(np.abs(F[:, i]).max(), rel=1e-10)
            assert row[f"peak_speed_leg{i + 1}_m_s"] == pytest.approx(np.abs(dq[:, i]).max(), rel=1e-10)
            power = np.abs(F[:, i] * dq[:, i]).max()
            assert row[f"peak_power_leg{i + 1}_W"] == pytest.approx(power, rel=1e-9)
        assert row["feasible"] == bool((M >= 0).all())
    assert rows[0]["feasible"]  # the base machine flies these motions inside every limit


def test_excursions_and_envelope_match_the_library():
    sp = base()
    _, rows = rows_of(sp, {"sweep": {"geometry.platform_half_angle_deg": [8.0, 12.0, 25.0]}})
    for row in rows:
        p = dataclasses.replace(sp, platform_half_angle_deg=row["geometry.platform_half_angle_deg"])
        x0 = p.neutral_pose
        ex = ws.excursions(p)
        J = kinematics.jacobian(p, x0)
        f0 = kinematics.leg_forces(p, x0, np.zeros(6), np.zeros(6))
        A = np.stack([kinematics.leg_forces(p, x0, np.zeros(6), np.eye(6)[j]) - f0 for j in range(6)], 1)
        lo_f, hi_f = p.shared.force_range
        for a, name in enumerate(DOF_NAMES):
            for k, side in enumerate(("min", "max")):
                assert row[f"{name}_excursion_{side}"] == pytest.approx(ex[name]["excursion"][k], abs=1e-9)
                # the limit named is the one violated just outside (a tie of two legs may name either)
                x = x0.copy()
                x[a] = row[f"{name}_excursion_{side}"] + (1e-9 if side == "max" else -1e-9)
                m = ws.pose_margins(p, x)
                assert m[row[f"{name}_excursion_{side}_limited_by"]] <= min(m.values()) + 1e-9
            assert row[f"{name}_excursion"] == pytest.approx(min(x0[a] - ex[name]["excursion"][0],
                                                                 ex[name]["excursion"][1] - x0[a]), abs=1e-9)
            col = np.abs(J[:, a])
            assert row[f"{name}_velocity_max"] == pytest.approx(p.shared.speed_max / col.max(), rel=1e-10)
            leg = int(row[f"{name}_velocity_limited_by"].rsplit(" ", 1)[1]) - 1
            assert col[leg] == pytest.approx(col.max(), rel=1e-12)   # symmetric legs tie
            # the acceleration interval of f0 + A[:, a] s inside the force range, leg by leg
            b1, b2 = (lo_f - f0) / A[:, a], (hi_f - f0) / A[:, a]
            lo, hi = np.minimum(b1, b2), np.maximum(b1, b2)
            assert row[f"{name}_acceleration_min"] == pytest.approx(lo.max(), rel=1e-8)
            assert row[f"{name}_acceleration_max"] == pytest.approx(hi.min(), rel=1e-8)


@pytest.mark.parametrize("change, limit", [
    ({"diameter": 0.45}, "interference"),
    ({"base_cone_deg": 12.0}, "base_cone"),
    ({"platform_cone_deg": 20.0}, "platform_cone"),
    ({"speed_max": 0.05}, "speed_max"),
    ({"force_range": np.array([-12000.0, 1500.0])}, "force_range"),
    ({"singular_cond": 2.5}, "singular"),
])
def test_each_limit_kind_binds_where_numpy_says_it_fails(change, limit):
    sp = base()
    p = dataclasses.replace(sp, shared=sp.shared.replace(**change))
    job, rows = rows_of(p, {"sweep": {"platform.mass": [500.0]}})
    row = rows[0]
    X, DX, DDX = motions(p)
    M, names, _ = ws.motion_margins(p, X, DX, forces13(p, X, DX, DDX))
    neutral = ws.pose_margins(p, p.neutral_pose)
    assert not row["feasible"]
    failing = {n for n, v in zip(names, M.min(0), strict=True) if v < 0}
    failing |= {n for n, v in neutral.items() if v < 0}
    assert any(n.startswith(limit) for n in failing)  # the reference agrees the limit fails
    assert row["binding"] in failing
    assert row["binding_margin"] < 0
    if limit == "singular":  # where samples reach the limit the margin is exact (log(limit / cond))
        c = p.shared.singular_cond
        want = math.log(c) - math.log(c - M[:, names.index("singular")].min())
        assert row["margin_singular"] == pytest.approx(want, abs=1e-9)


def test_a_design_whose_neutral_pose_is_outside_is_infeasible_with_nothing_else():
    sp = base()
    _, rows = rows_of(sp, {"sweep": {"legs.length_range[1]": [1.369, 1.10]}})
    assert rows[0]["feasible"] and rows[0]["surge_excursion"] > 0
    bad = rows[1]
    assert not bad["feasible"] and bad["binding"].startswith("length_range")
    assert bad["peak_force_N"] is None and bad["yaw_excursion"] is None


def test_evaluate_values_rows_are_those_of_the_numbered_designs():
    sp = base()
    job, rows = rows_of(sp, {"sweep": {"geometry.base_radius": [0.95, 1.05]}})
    again = evaluate_values(job, [[1.05]]).to_pylist()[0]
    assert again["peak_force_N"] == rows[1]["peak_force_N"]
    assert again["yaw_excursion_max"] == rows[1]["yaw_excursion_max"]
    assert len(NUMERIC_COLUMNS) == 3 + 21 + 60 + len(LIMIT_NAMES)


# ---------------------------------------------------------------------------
# the commands
# ---------------------------------------------------------------------------
SPACE_TOML = """
[sweep]
"geometry.base_radius" = { min = 0.9, max = 1.1, count = 3 }
"geometry.platform_half_angle_deg" = [8.0, 14.0]
"""


def test_cli_sweep_and_optimize_a_stewart_file(tmp_path, capsys):
    space = tmp_path / "space.toml"
    space.write_text(SPACE_TOML)
    out = tmp_path / "res.parquet"
    assert main(["sweep", "--params", EXAMPLE, "--space", str(space), "--output", str(out), "--workers", "1",
                 "--samples", "41", "--plots", str(tmp_path / "plots")]) == 0
    text = capsys.readouterr().out
    assert "swept 6 designs" in text and "3 motions, 123 samples per design" in text
    table = pq.read_table(out).sort_by("design")
    for name in DOF_NAMES:
        assert f"{name}_excursion" in table.column_names
    assert "peak_force_leg6_N" in table.column_names and "margin_interference_legs1_2" in table.column_names
    assert (tmp_path / "plots" / "pareto.png").exists()
    search = tmp_path / "search.toml"
    search.write_text('[sweep]\n"geometry.base_radius" = { min = 0.9, max = 1.1 }\n')
    best = tmp_path / "best.toml"
    assert main(["optimize", "--params", EXAMPLE, "--space", str(search), "--objective", "peak_force",
                 "--require", "feasible", "--trials", "8", "--samples", "41", "--workers", "1",
                 "--output", str(best)]) == 0
    found = load_stewart(best)   # a Stewart parameter file again
    assert 0.9 <= found.base_radius <= 1.1
    X, DX, DDX = motions(found, samples=41)
    M, _, _ = ws.motion_margins(found, X, DX, forces13(found, X, DX, DDX))
    assert (M >= 0).all()  # the requirement holds by the independent reference


def test_cli_refuses_a_key_of_the_other_machine(tmp_path, capsys):
    space = tmp_path / "space.toml"
    space.write_text('[sweep]\n"geometry.base_side" = [1.8, 2.0]\n')
    assert main(["sweep", "--params", EXAMPLE, "--space", str(space), "--output", str(tmp_path / "o"),
                 "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "geometry.base_side: unknown parameter" in err[0]


def test_stewart_parameters_write_a_file_that_reads_back(tmp_path):
    sp = dataclasses.replace(base(), neutral=(0.0, 0.0, 1.0, 0.0, 0.0, 0.1))
    path = tmp_path / "p.toml"
    path.write_text(sp.to_toml("a header"))
    again = load_stewart(path)
    assert again.to_dict() == sp.to_dict()
    with pytest.raises(ParameterError):
        params_from_flat(sp, np.where(np.arange(len(flat_of(sp))) == SLOTS["geometry.base_radius"][0], -1.0,
                                      flat_of(sp)))


def test_workspace_envelope_puts_a_leg_on_its_limit_and_matches_the_sweep(tmp_path, capsys):
    """At each axis's speed and acceleration bounds the named leg sits exactly on its limit (the IK's leg
    rates, the 13-body forces) and no leg is beyond it; the sweep's compiled row gives the same numbers."""
    sp = base()
    env = ws.envelope(sp)
    x0, zero = sp.neutral_pose, np.zeros(6)
    _, rows = rows_of(sp, {"sweep": {"platform.mass": [sp.shared.platform_mass]}})
    row = rows[0]
    lo_f, hi_f = sp.shared.force_range
    for a, name in enumerate(DOF_NAMES):
        e = env[name]
        v = np.zeros(6)
        v[a] = e["velocity_max"]
        dq = kinematics.inverse_kinematics(sp, x0, v, zero)["dq"]
        leg = int(e["velocity_limited_by"].rsplit(" ", 1)[1]) - 1
        assert abs(dq[leg]) == pytest.approx(sp.shared.speed_max, rel=1e-12)
        assert np.abs(dq).max() <= sp.shared.speed_max * (1 + 1e-12)
        for k, bound in enumerate(e["acceleration"]):
            acc = np.zeros(6)
            acc[a] = bound
            f = kinematics.leg_forces(sp, x0, zero, acc)
            leg = int(e["acceleration_limited_by"][k].rsplit(" ", 1)[1]) - 1
            assert min(abs(f[leg] - lo_f), abs(f[leg] - hi_f)) < 1e-6
            assert (f >= lo_f - 1e-6).all() and (f <= hi_f + 1e-6).all()
        assert row[f"{name}_velocity_max"] == pytest.approx(e["velocity_max"], rel=1e-12)
        assert row[f"{name}_acceleration_min"] == pytest.approx(e["acceleration"][0], rel=1e-9)
        assert row[f"{name}_acceleration_max"] == pytest.approx(e["acceleration"][1], rel=1e-9)
    out = tmp_path / "ws.json"
    assert main(["workspace", "--params", EXAMPLE, "--output", str(out)]) == 0
    import json

    axes = json.loads(out.read_text())["axes"]
    assert list(axes) == list(DOF_NAMES)
    assert set(axes["yaw"]) >= {"excursion", "excursion_limited_by", "velocity_max", "velocity_limited_by",
                                "acceleration", "acceleration_limited_by"}
    assert "limited by (low / high)" in capsys.readouterr().out
