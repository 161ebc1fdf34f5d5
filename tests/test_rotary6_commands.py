"""The rotary hexapod through the CLI as a user runs it: every motion command on ``examples/rotary.toml``,
each held to one invariant against a direct call (its parts ``motion``, ``sizing``, ``compile``,
``design``, ``sweep`` and ``regressor``: ``machines/rotary6/``)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from motionbase.cli import main
from motionbase.machines import load_machine_params, machine_model, part
from motionbase.tables import read_csv_columns

ROOT = Path(__file__).resolve().parents[1]
ROTARY = str(ROOT / "examples" / "rotary.toml")
LEGS = range(1, 7)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def rp():
    return load_machine_params(ROTARY)


@pytest.fixture(scope="module")
def model(rp):
    return machine_model(rp)


def _motion(rp, name, samples):
    from motionbase.cli._common import machine_manoeuvre

    return machine_manoeuvre(rp, name, samples)


def _columns(cols, stem):
    return np.stack([cols[f"{stem}{i}"] for i in LEGS], 1)


# ----------------------------------------------------------------------------------------------- kinematics
@pytest.mark.parametrize("name", ["roll", "rph", "all"])
def test_kinematics_writes_the_crank_angles_of_the_ik(tmp_path, capsys, rp, model, name):
    out = tmp_path / "k.csv"
    assert run(capsys, "kinematics", "--params", ROTARY, "--manoeuvre", name, "--samples", "41",
               "--output", str(out))[0] == 0
    cols = read_csv_columns(out)
    assert list(cols)[:7] == ["t", "surge", "sway", "heave", "roll", "pitch", "yaw"]
    assert list(cols)[7:] == [f"{s}{i}" for s in ("q", "dq", "ddq") for i in LEGS]
    tr = _motion(rp, name, 41)
    np.testing.assert_array_equal(np.stack([cols[n] for n in model.dof_names], 1), tr.x)
    ik = model.inverse_kinematics(tr.x, tr.dx, tr.ddx)
    for stem, ref in (("q", ik.q), ("dq", ik.dq), ("ddq", ik.ddq)):
        np.testing.assert_allclose(_columns(cols, stem), ref, rtol=0, atol=1e-12)
    # the crank angles are the spec's: at neutral every crank sits at the same angle, near level
    k0 = model.inverse_kinematics(rp.neutral_pose).q
    assert np.ptp(k0) < 1e-12 and abs(k0[0]) < 0.1


def test_fk_gives_back_the_pose_of_the_crank_angles(capsys, model):
    x = np.array([0.02, -0.015, 0.48, 0.05, -0.04, 0.03])
    dx = np.array([0.1, -0.05, 0.02, 0.2, -0.1, 0.05])
    ik = model.inverse_kinematics(x, dx)
    code, out, _ = run(capsys, "fk", "--params", ROTARY, "--legs", *map(repr, ik.q.tolist()),
                       "--rates", *map(repr, ik.dq.tolist()))
    assert code == 0
    got = json.loads(out)
    np.testing.assert_allclose([got[n] for n in model.dof_names], x, atol=1e-10)
    np.testing.assert_allclose([got[f"d{n}"] for n in model.dof_names], dx, atol=1e-9)
    code, _, err = run(capsys, "fk", "--params", ROTARY, "--legs", "0.02", "0.02", "0.02")
    assert code == 2 and "six legs" in err


# --------------------------------------------------------------------------------------------------- forces
def test_forces_both_routes_agree_below_1e6_of_the_peak_and_fast_is_the_compiled_route(tmp_path, capsys, rp,
                                                                                       model):
    both, fast = tmp_path / "both.csv", tmp_path / "fast.csv"
    for method, out in (("both", both), ("fast", fast)):
        assert run(capsys, "forces", "--params", ROTARY, "--manoeuvre", "roll", "--samples", "31",
                   "--method", method, "--output", str(out))[0] == 0
    cols, cf = read_csv_columns(both), read_csv_columns(fast)
    noc = np.stack([cols[f"f{i}_noc"] for i in LEGS], 1)
    pin = np.stack([cols[f"f{i}_pinocchio"] for i in LEGS], 1)
    diff = _columns(cols, "df")
    peak = np.abs(noc).max()
    assert peak > 30.0                                    # N m: the platform's weight on six cranks at least
    assert np.abs(diff).max() < 1e-6 * peak
    np.testing.assert_allclose(diff, noc - pin, rtol=0, atol=1e-12)
    tr = _motion(rp, "roll", 31)
    np.testing.assert_allclose(noc, model.leg_forces(tr.x, tr.dx, tr.ddx), rtol=0, atol=1e-12)
    np.testing.assert_allclose(_columns(cf, "f"), noc, rtol=0, atol=1e-9 * peak)


def test_forces_of_massless_cranks_and_rods_are_the_platforms_alone(tmp_path, capsys, rp):
    out = tmp_path / "f.csv"
    assert run(capsys, "forces", "--params", ROTARY, "--manoeuvre", "heave", "--samples", "21",
               "--massless-legs", "--output", str(out))[0] == 0
    light = part(rp, "motion").massless_legs(rp)
    assert light.crank_mass == light.crank_inertia == light.rod_mass == 0.0
    tr = _motion(rp, "heave", 21)
    np.testing.assert_allclose(_columns(read_csv_columns(out), "f"),
                               machine_model(light).leg_forces(tr.x, tr.dx, tr.ddx), rtol=0, atol=1e-12)
    # at rest the static torques carry the platform's weight alone: by virtual power sum tau dtheta = m g dz
    J = machine_model(light).jacobian(rp.neutral_pose)
    tau = machine_model(light).leg_forces(rp.neutral_pose)
    assert tau @ J[:, 2] == pytest.approx(rp.shared.platform_mass * rp.gravity, rel=1e-12)


def test_compare_runs_its_family_inside_the_workspace_and_the_routes_agree(tmp_path, capsys, rp):
    out = tmp_path / "c.json"
    assert run(capsys, "compare", "--params", ROTARY, "--samples", "41", "--output", str(out))[0] == 0
    rows = json.loads(out.read_text())
    assert [(r["manoeuvre"], r["legs"]) for r in rows] == [
        (m, legs) for legs in ("with", "massless") for m in ("heave", "roll", "pitch", "rph")]
    for r in rows:
        assert r["relative"] < 1e-10 and r["max_diff_fast_N"] < 1e-9 * r["peak_N"]
    mp = part(rp, "motion")
    for _, tr in mp.compare_manoeuvres(rp, 41):
        mp.check_poses(rp, tr.x)                            # the family is inside the workspace
    # each axis alone goes half its smaller travel from neutral, rph a third of each at once
    neutral, ends = mp.excursions(rp)
    travel = [min(neutral[j] - ends[j][0], ends[j][1] - neutral[j]) for j in (2, 3, 4)]
    amp = mp.amplitudes(rp)
    np.testing.assert_allclose(amp["roll"], [0.0, 0.5 * travel[1], 0.0], rtol=1e-15)
    np.testing.assert_allclose(amp["rph"], np.array(travel) / 3, rtol=1e-15)
    code, _, err = run(capsys, "compare", "--params", ROTARY, "--heave", "0.5")
    assert code == 2 and "the rotary hexapod's run about its neutral pose" in err


# ----------------------------------------------------------------------------------------------------- size
def test_size_peaks_are_the_forces_and_kinematics_maxima(tmp_path, capsys, rp):
    size, forces, kin = tmp_path / "s.json", tmp_path / "f.csv", tmp_path / "k.csv"
    argv = ("--params", ROTARY, "--manoeuvre", "pitch", "--samples", "61")
    assert run(capsys, "size", *argv, "--output", str(size))[0] == 0
    assert run(capsys, "forces", *argv, "--output", str(forces))[0] == 0
    assert run(capsys, "kinematics", *argv, "--output", str(kin))[0] == 0
    table = json.loads(size.read_text())
    f, k = read_csv_columns(forces), read_csv_columns(kin)
    assert table["units"]["push_N"] == "N m" and table["units"]["speed_m_s"] == "rad/s"
    for row in table["legs"]:
        i = row["leg"]
        tau, q, dq = f[f"f{i}"], k[f"q{i}"], k[f"dq{i}"]
        assert row["push_N"] == pytest.approx(max(tau.max(), 0.0), rel=1e-12)
        assert row["pull_N"] == pytest.approx(max(-tau.min(), 0.0), abs=1e-12)
        assert row["speed_m_s"] == pytest.approx(np.abs(dq).max(), rel=1e-12)
        assert row["acceleration_m_s2"] == pytest.approx(np.abs(k[f"ddq{i}"]).max(), rel=1e-12)
        assert row["power_W"] == pytest.approx(np.abs(tau * dq).max(), rel=1e-12)
        assert (row["length_min_m"], row["length_max_m"]) == pytest.approx((q.min(), q.max()), rel=1e-12)
        assert row["stroke_share"] == pytest.approx(np.ptp(q) / 2.4, rel=1e-12)
        lo, hi = rp.torque_range
        assert row["margins"][f"torque_range leg {i}"] == pytest.approx(min(tau.min() - lo, hi - tau.max()),
                                                                        rel=1e-12)
        assert row["margins"][f"speed_max leg {i}"] == pytest.approx(6.0 - np.abs(dq).max(), rel=1e-12)
        assert row["within_limits"]
    assert table["within_limits"] and table["violated"] == []
    # the text table names the crank's units and every margin's
    code, out, _ = run(capsys, "size", *argv)
    assert code == 0 and "raise_torque_Nm" in out and "speed_rad_s" in out
    assert "rad/s; torque_range leg 1: " in out and out.count(" N m\n") == 6
    assert "within every limit: yes" in out


def test_size_ball_joint_forces_are_pinocchios_closure_forces(rp):
    """The peak ball-joint force at the platform (``|f n - m_h (a_A - g)|``) against the closure forces of
    Pinocchio's constrained inverse dynamics on the opened tree (an independent route)."""
    from motionbase.machines.rotary6.urdf import closed_chain, tree_state
    from motionbase.pinocchio_model import constrained_inverse_dynamics

    tr = _motion(rp, "rph", 15)
    table = part(rp, "sizing").sizing_table(rp, tr)
    chain = closed_chain(rp)
    lam = np.array([np.linalg.norm(constrained_inverse_dynamics(chain, *tree_state(chain, rp, *s)).lam
                                   .reshape(6, 3), axis=1) for s in zip(tr.x, tr.dx, tr.ddx, strict=True)])
    np.testing.assert_allclose(table["joints"]["spherical_N"], lam.max(axis=0), rtol=1e-8)


# ---------------------------------------------------------------------------------------------------- check
def _tight(tmp_path, peak: float) -> str:
    text = Path(ROTARY).read_text().replace("torque_range = [-200.0, 200.0]",
                                            f"torque_range = [-200.0, {peak:.6f}]")
    path = tmp_path / "tight.toml"
    path.write_text(text)
    return str(path)


def test_check_agrees_with_forces_and_the_torque_range(tmp_path, capsys, rp):
    argv = ("--manoeuvre", "rph", "--samples", "61")     # its own manoeuvre: not sized by the limits
    forces, result = tmp_path / "f.csv", tmp_path / "c.json"
    assert run(capsys, "forces", "--params", ROTARY, *argv, "--output", str(forces))[0] == 0
    tau = _columns(read_csv_columns(forces), "f")
    code, out, _ = run(capsys, "check", "--params", ROTARY, *argv, "--between", "0", "--output", str(result))
    assert code == 0 and "within limits: 61 samples of rph" in out and "torque_range" in out
    got = json.loads(result.read_text())
    assert got["machine"] == "rotary6" and got["within_limits"]
    for i in LEGS:
        assert got["smallest_margin"][f"torque_range leg {i}"] == pytest.approx(
            min(tau[:, i - 1].min() + 200.0, 200.0 - tau[:, i - 1].max()), rel=1e-12)
    # a torque range below the motion's peak: check names the motors and the first row that breaks it
    cap = round(float(np.quantile(tau.max(axis=0), 0.5)), 6)
    tight = _tight(tmp_path, cap)
    code, out, _ = run(capsys, "check", "--params", tight, *argv, "--between", "0", "--output", str(result))
    assert code == 1
    rows = {r["limit"]: r for r in json.loads(result.read_text())["violations"]}
    over = [i for i in LEGS if tau[:, i - 1].max() > cap + 1e-9]
    assert sorted(rows) == [f"torque_range leg {i}" for i in over]
    for i in over:
        r = rows[f"torque_range leg {i}"]
        assert r["first_row"] == int(np.argmax(tau[:, i - 1] > cap)) + 1
        assert r["worst_margin"] == pytest.approx(cap - tau[:, i - 1].max(), rel=1e-9)
        assert f"torque_range leg {i}: first at row {r['first_row']}" in out


def test_check_all_flies_every_dof_manoeuvre_within_limits(capsys):
    code, out, _ = run(capsys, "check", "--params", ROTARY, "--manoeuvre", "all", "--samples", "61")
    assert code == 0
    for name in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        assert f"within limits: 61 samples of {name} (" in out
    assert out.strip().splitlines()[-1] == "all: 6 of 6 DOF manoeuvres within limits"
    code, _, err = run(capsys, "check", "--params", ROTARY, "--manoeuvre", "phi")
    assert code == 2 and "no phi axis" in err and "did you mean roll?" in err


def test_check_refuses_the_heave_limit_by_name_outside_the_workspace(tmp_path, capsys, rp):
    t = np.linspace(0.0, 2.0, 21)
    x = np.tile(rp.neutral_pose, (21, 1))
    x[:, 2] = 0.47 + 0.08 * np.sin(np.pi * t / 2.0)          # 0.55 m: above the heave range
    path = tmp_path / "up.csv"
    path.write_text("t,surge,sway,heave,roll,pitch,yaw\n"
                    + "".join(",".join(map(repr, [float(ti), *xi.tolist()])) + "\n"
                            for ti, xi in zip(t, x, strict=True)))
    code, out, _ = run(capsys, "check", "--params", ROTARY, "--trajectory", str(path), "--between", "0")
    first = int(np.argmax(x[:, 2] > 0.53)) + 1
    assert code == 1 and f"heave_range: first at row {first}" in out
    code, _, err = run(capsys, "forces", "--params", ROTARY, "--trajectory", str(path))
    assert code != 0 and "outside the workspace: heave_range" in err


# --------------------------------------------------------------------------------------------------- compile
def test_compile_runs_every_part_of_the_rotary_hexapod():
    """What ``motionbase compile`` runs for this machine, part by part (``--machine`` lists the machines by
    name in :mod:`motionbase.cli.study`; ``compile`` with no option compiles every machine's, this one's
    too)."""
    from motionbase import compile as c

    assert "rotary6" in c.MACHINES
    assert c.part_names("rotary6") == ("leg forces, kinematics, forward dynamics", "guard and live driver",
                                       "washout offline", "closed loop", "sweep")
    assert {("rotary6", "guard and live driver"), ("rotary6", "closed loop")} <= c._REUSING
    cp = part("rotary6", "compile")
    sp = cp.sample_params()
    assert None not in (sp.angle_range, sp.torque_range, sp.speed_max, sp.transmission_max_deg)
    for name in c.part_names("rotary6"):
        assert c.compile_part("rotary6", name) >= 0.0


# ----------------------------------------------------------------------------------------------------- sweep
SPACE = """[sweep]
"geometry.base_radius" = { min = 0.56, max = 0.64, count = 3 }
"geometry.crank_length" = [0.14, 0.16]
"""


def _far(path: Path, rp, surge: float = 0.3) -> Path:
    """A motion of ``surge`` m of surge and back over 2 s (0.3 m: three times the excursion, where the
    cranks' rods cannot reach)."""
    t = np.linspace(0.0, 2.0, 21)
    x = np.tile(rp.neutral_pose, (21, 1))
    x[:, 0] = surge * np.sin(np.pi * t / 2.0)
    path.write_text("t,surge,sway,heave,roll,pitch,yaw\n"
                    + "".join(",".join(map(repr, [float(ti), *xi.tolist()])) + "\n"
                              for ti, xi in zip(t, x, strict=True)))
    return path


@pytest.mark.parametrize("leave", [False, True], ids=["manoeuvres", "and-a-trajectory-beyond-the-assembly"])
def test_sweep_rows_are_the_direct_calls_of_each_design(tmp_path, capsys, rp, leave):
    """Every number of a row against the room's own functions: the peaks and margins along the motions
    (the four standard manoeuvres; ``leave``: and a trajectory that leaves the assembly, where the limits
    without a value are not judged, as ``check``), the excursions and the envelope at neutral."""
    import pyarrow.parquet as pq

    from motionbase.machines.rotary6 import workspace as ws
    from motionbase.machines.rotary6.motion import _defined
    from motionbase.sweep.schema import schema_for

    space, out, far = tmp_path / "space.toml", tmp_path / "r.parquet", _far(tmp_path / "far.csv", rp)
    space.write_text(SPACE)
    more = ("--trajectory", str(far), "--manoeuvres", "heave,roll,pitch,rph") if leave else ()
    code, text, _ = run(capsys, "sweep", "--space", str(space), "--params", ROTARY, "--samples", "31", *more,
                        "--workers", "1", "--output", str(out))
    assert code == 0 and "swept 6 designs" in text
    table = pq.read_table(out).sort_by("design").to_pylist()
    schema = schema_for(rp)
    assert schema.machine == "rotary6" and len(table) == 6
    assert sum(r["feasible"] for r in table) == (0 if leave else 5)   # the widest base, longest crank: not
    mp = part(rp, "motion")
    motions = [mp.manoeuvre(rp, name, 31) for name in ("heave", "roll", "pitch", "rph")]
    if leave:
        motions.append(schema.read_trajectory(str(far), "quintic"))
    X = np.concatenate([m.x for m in motions])
    DX = np.concatenate([m.dx for m in motions])
    DDX = np.concatenate([m.ddx for m in motions])
    for row in table:
        p = rp.replace(base_radius=row["geometry.base_radius"], crank_length=row["geometry.crank_length"])
        x0 = p.neutral_pose
        if not ws.is_inside(p, x0):
            assert row["feasible"] is False and row["peak_force_N"] is None
            continue
        tau = machine_model(p).leg_forces(X, DX, DDX, check=False)
        M, names, dth = ws.motion_margins(p, X, DX, tau)
        M = _defined(M, names)
        assert np.isnan(M).any() == leave                     # the trajectory leaves the assembly
        worst = dict(zip(names, np.nanmin(M, axis=0), strict=True))
        for i in LEGS:
            assert row[f"peak_force_leg{i}_N"] == pytest.approx(np.nanmax(np.abs(tau[:, i - 1])), rel=1e-10)
            assert row[f"peak_speed_leg{i}_m_s"] == pytest.approx(np.nanmax(np.abs(dth[:, i - 1])), rel=1e-10)
            for limit in ("assembly", "angle_range", "transmission", "speed_max", "torque_range"):
                key = f"margin_{limit}_leg{i}"
                assert row[key] == pytest.approx(worst[f"{limit} leg {i}"], rel=1e-9, abs=1e-12), key
        assert row["margin_heave_range"] == pytest.approx(worst["heave_range"], abs=1e-12)
        # the singularity in the sweeps' log form: log(singular_cond) - log(cond)
        assert row["margin_singular"] == pytest.approx(
            math.log(100.0) - math.log(100.0 - worst["singular"]), rel=1e-9)
        assert row["feasible"] == bool(np.nanmin(M) >= 0)
        if leave:
            assert row["feasible"] is False and row["binding"].startswith("assembly leg ")
        exc = ws.excursions(p)
        for a, (axis, e) in enumerate(exc.items()):
            assert row[f"{axis}_excursion_min"] == pytest.approx(e["excursion"][0], abs=1e-11)
            assert row[f"{axis}_excursion_max"] == pytest.approx(e["excursion"][1], abs=1e-11)
            for side, k in (("min", 0), ("max", 1)):
                # the limit at the end: the reference's, or one as tightly broken (symmetric legs)
                name = row[f"{axis}_excursion_{side}_limited_by"]
                j = p.neutral_pose.copy()
                j[a] = e["excursion"][k] + (1e-11 if k else -1e-11)
                m = ws.pose_margins(p, j)
                assert m[name] == pytest.approx(m[e["limited_by"][k]], abs=1e-9)
        # the envelope at rest at neutral (the workspace part's): speed_max / max |J_ia|, and the
        # accelerations that keep every torque in torque_range, by hand too
        env = ws.envelope(p)
        J = machine_model(p).jacobian(x0)
        f0 = machine_model(p).leg_forces(x0)
        A = np.stack([machine_model(p).leg_forces(x0, None, np.eye(6)[a]) - f0 for a in range(6)], 1)
        for a, axis in enumerate(exc):
            assert row[f"{axis}_velocity_max"] == pytest.approx(6.0 / np.abs(J[:, a]).max(), rel=1e-10)
            assert row[f"{axis}_velocity_max"] == pytest.approx(env[axis]["velocity_max"], rel=1e-10)
            leg = int(row[f"{axis}_velocity_limited_by"].split()[-1])      # of symmetric cranks, either
            assert abs(J[leg - 1, a]) == pytest.approx(np.abs(J[:, a]).max(), rel=1e-12)
            b1, b2 = (-200.0 - f0) / A[:, a], (200.0 - f0) / A[:, a]
            lo, hi = np.where(A[:, a] > 0, b1, b2).max(), np.where(A[:, a] > 0, b2, b1).min()
            got = (row[f"{axis}_acceleration_min"], row[f"{axis}_acceleration_max"])
            assert got == pytest.approx((lo, hi), rel=1e-9)
            assert got == pytest.approx(tuple(env[axis]["acceleration"]), rel=1e-9)
            ends = (("min", np.where(A[:, a] > 0, b1, b2)), ("max", np.where(A[:, a] > 0, b2, b1)))
            for end, bounds in ends:
                # the motor named sets that end (of two symmetric ones, either)
                leg = int(row[f"{axis}_acceleration_{end}_limited_by"].split()[-1])
                assert bounds[leg - 1] == pytest.approx(row[f"{axis}_acceleration_{end}"], rel=1e-9)


def test_workspace_prints_each_axis_alone_as_the_workspace_part_finds_it(tmp_path, capsys, rp):
    from motionbase.machines.rotary6 import workspace as ws

    out = tmp_path / "w.json"
    code, text, _ = run(capsys, "workspace", "--params", ROTARY, "--output", str(out))
    assert code in (0, None) and "each axis alone from neutral" in text
    got = json.loads(out.read_text())
    exc, env = ws.excursions(rp), ws.envelope(rp)
    for axis, row in got["axes"].items():
        assert row["excursion"] == pytest.approx(exc[axis]["excursion"], abs=1e-12)
        assert row["velocity_max"] == pytest.approx(env[axis]["velocity_max"], rel=1e-12)
        assert row["acceleration_limited_by"] == env[axis]["acceleration_limited_by"]
    # the example's header: what it reaches from neutral, one axis at a time
    assert got["axes"]["surge"]["excursion"] == pytest.approx([-0.097, 0.104], abs=5e-4)
    assert np.degrees(got["axes"]["roll"]["excursion"][1]) == pytest.approx(11.6, abs=0.05)


def test_the_design_vector_reads_back_and_builds_the_kernels_model(rp):
    from motionbase.machines.rotary6 import design, fast

    d = part(rp, "design")
    assert d is design
    flat = d.flat_of(rp)
    assert d.params_from_flat(rp, flat).to_dict() == rp.to_dict()
    th, lim, x0 = np.empty(fast._SIZE), np.empty(fast._LIMSIZE), np.empty(6)
    design._build(flat, th, lim, x0)
    np.testing.assert_allclose(th, fast.build_model(rp).theta, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(lim[:-1], fast.build_limits(rp)[:-1])     # the branch: set by the sweep
    np.testing.assert_array_equal(x0, rp.neutral_pose)
    assert d.slots_of("cranks.torque_range[1]") == (36,)
    assert d.slots_of("platform.inertia[0][1]") == (10, 12)
    with pytest.raises(ValueError, match="unknown parameter"):
        d.slots_of("legs.force_range[0]")


def test_a_space_whose_corners_break_the_cranks_inertia_is_refused(rp):
    from motionbase.sweep.space import SpaceError, space_from_dict

    with pytest.raises(SpaceError, match="cranks.mass = 5, cranks.inertia = 0.02"):
        space_from_dict({"sweep": {"cranks.mass": [1.0, 5.0], "cranks.inertia": [0.02, 0.1]}}, rp)


def test_optimize_writes_a_rotary_file_that_check_passes(tmp_path, capsys):
    space, best = tmp_path / "search.toml", tmp_path / "best.toml"
    space.write_text('[sweep]\n"geometry.base_radius" = { min = 0.57, max = 0.62 }\n')
    code, out, _ = run(capsys, "optimize", "--space", str(space), "--params", ROTARY, "--objective",
                       "peak_force", "--require", "feasible", "--trials", "6", "--workers", "1",
                       "--samples", "31", "--output", str(best))
    assert code in (0, None) and best.exists()
    p = load_machine_params(best)
    assert type(p).__name__ == "RotaryParameters" and 0.57 <= p.base_radius <= 0.62
    assert run(capsys, "check", "--params", str(best), "--manoeuvre", "rph", "--samples", "31")[0] == 0


# ------------------------------------------------------------------------------------------------ regressor
@pytest.mark.parametrize("identical", [True, False])
def test_the_regressor_times_the_parameters_is_the_torques_by_both_routes(rp, identical):
    from motionbase.identification.regressor import parameter_names, regressor, regressor_pinocchio

    reg = part(rp, "regressor")
    x, dx, ddx = reg.workspace_samples(rp, 40, seed=3)
    assert part(rp, "motion").check_poses(rp, x) is None      # the samples are inside the workspace
    Y = regressor(rp, x, dx, ddx, identical_legs=identical)
    pi = reg.parameters_of(rp, identical)
    assert Y.shape == (40, 6, 30 if identical else 130) and len(parameter_names(identical, rp)) == pi.size
    tau = machine_model(rp).leg_forces(x, dx, ddx)
    np.testing.assert_allclose(Y @ pi, tau, rtol=0, atol=1e-10 * np.abs(tau).max())
    # Pinocchio's joint-torque regressor on the opened tree: the same columns, every one of them
    Yp = regressor_pinocchio(rp, x[:6], dx[:6], ddx[:6], identical_legs=identical)
    np.testing.assert_allclose(Yp, Y[:6], rtol=0, atol=1e-9 * np.abs(Y).max())
    # the platform's columns alone; a crank's mass and its moment along the axis never act
    np.testing.assert_allclose(regressor(rp, x, dx, ddx, platform_only=True), Y[..., :10], rtol=0, atol=1e-12)
    if identical:
        names = parameter_names(True, rp)
        for quiet in ("crank.m", "crank.mx"):
            assert np.abs(Y[..., names.index(quiet)]).max() < 1e-12


def test_shared_parameters_read_back_into_the_same_machine(rp):
    reg = part(rp, "regressor")
    p = reg.with_shared_parameters(rp, reg.shared_parameters(rp))
    for key in ("crank_mass", "crank_com", "crank_inertia", "rod_mass"):
        assert getattr(p, key) == pytest.approx(getattr(rp, key), rel=1e-12)
    np.testing.assert_array_equal(p.shared.platform_inertia, rp.shared.platform_inertia)


def test_excite_and_identify_recover_the_payload(tmp_path, capsys, rp):
    """``excite`` designs a motion inside every limit; the torques of a heavier payload along it (the
    Newton-Euler route) are measured; ``identify`` gives the payload back."""
    from motionbase.tables import write_table

    motion, data, out, report = (tmp_path / n for n in ("e.csv", "m.csv", "id.toml", "id.json"))
    code, text, _ = run(capsys, "excite", "--params", ROTARY, "--duration", "8", "--rate", "100",
                        "--harmonics", "3", "--output", str(motion))
    assert code in (0, None) and "largest share of a limit used" in text
    c = read_csv_columns(motion)
    names = ("surge", "sway", "heave", "roll", "pitch", "yaw")
    x, dx, ddx = (np.stack([c[p + n] for n in names], 1) for p in ("", "d", "dd"))
    assert part(rp, "motion").check_rows(rp, c["t"], x, dx, ddx)[0] == []
    heavier = rp.shared.replace(platform_mass=185.0, platform_com=np.array([0.02, -0.01, 0.35]))
    true = rp.replace(shared=heavier)
    tau = machine_model(true).leg_forces(x, dx, ddx)
    write_table(data, {**c, **{f"f{i}": tau[:, i - 1] for i in LEGS}})
    code, text, _ = run(capsys, "identify", "--params", ROTARY, "--data", str(data), "--output", str(out),
                        "--report", str(report))
    assert code in (0, None) and "platform: mass 185 kg" in text
    got = load_machine_params(out)
    assert got.shared.platform_mass == pytest.approx(185.0, rel=1e-9)
    np.testing.assert_allclose(got.shared.platform_com, [0.02, -0.01, 0.35], atol=1e-9)
    assert (got.crank_mass, got.crank_inertia, got.rod_mass) == (rp.crank_mass, rp.crank_inertia, rp.rod_mass)
    assert json.loads(report.read_text())["unknown"][0] == "platform.m"


def test_a_motion_that_leaves_the_assembly_is_checked_and_sized_alike(tmp_path, capsys, rp):
    """Where a leg does not assemble, ``check`` and ``size`` report ``assembly leg N`` and judge nothing that
    has no value there (the leg's crank angle, transmission and rate, every torque): both write their JSON,
    and name the same violated limits."""
    path, checked, sized = _far(tmp_path / "far.csv", rp), tmp_path / "c.json", tmp_path / "s.json"
    code, out, _ = run(capsys, "check", "--params", ROTARY, "--trajectory", str(path), "--between", "0",
                       "--output", str(checked))
    assert code == 1 and "assembly leg 3: first at row" in out and "-inf" not in out
    got = json.loads(checked.read_text())
    assert run(capsys, "size", "--params", ROTARY, "--trajectory", str(path), "--output", str(sized))[0] == 0
    table = json.loads(sized.read_text())
    assert sorted(r["limit"] for r in got["violations"]) == sorted(table["violated"])
    assert {"assembly leg 3", "assembly leg 6"} <= set(table["violated"])
    assert not table["within_limits"] and not table["legs"][2]["within_limits"]
    for row in table["legs"]:
        for name, v in row["margins"].items():
            assert v == pytest.approx(got["smallest_margin"][name], rel=1e-12)


# ------------------------------------------------------------------------------ a seeded family of machines
@pytest.mark.parametrize("k", [0, 1])
def test_every_command_runs_on_a_member_of_the_seeded_family(tmp_path, capsys, k):
    """Machines drawn by the cueing fit's generator (test_cueing_fit.rotary_family: radii, crank and rod
    lengths within 20 % of examples/rotary.toml's, seeded): kinematics (the IK's crank angles and every
    rod closed to 1e-12 m), forces (the two routes within 1e-6 of the peak), size (the peaks are the
    forces' and the kinematics' maxima), check (every axis's manoeuvre within limits, the margins the
    forces'), workspace (neutral inside each axis's excursion), view (the scene closes every loop)."""
    from test_cueing_fit import rotary_family

    rng = np.random.default_rng(50)
    for j in range(k + 1):
        path = rotary_family(rng, tmp_path, j)
    params = load_machine_params(path)
    model = machine_model(params)
    f = str(path)
    # kinematics: the crank angles are the IK's, and every rod keeps its length
    kin = tmp_path / "k.csv"
    assert run(capsys, "kinematics", "--params", f, "--manoeuvre", "rph", "--samples", "31", "--output",
               str(kin))[0] == 0
    cols = read_csv_columns(kin)
    x = np.stack([cols[n] for n in model.dof_names], 1)
    q = _columns(cols, "q")
    np.testing.assert_allclose(q, model.inverse_kinematics(x).q, rtol=0, atol=1e-12)
    c = params.base_points + params.crank_length * (np.cos(q)[..., None] * params.crank_directions
                                                    + np.sin(q)[..., None] * np.array([0.0, 0.0, 1.0]))
    A = np.asarray(part(params, "kinematics").inverse_kinematics(params, x)["A"])   # the rods' platform ends
    assert np.abs(np.linalg.norm(A - c, axis=-1) - params.rod_length).max() < 1e-12
    # forces by both routes
    both = tmp_path / "both.csv"
    assert run(capsys, "forces", "--params", f, "--manoeuvre", "rph", "--samples", "31", "--method", "both",
               "--output", str(both))[0] == 0
    fc = read_csv_columns(both)
    noc = np.stack([fc[f"f{i}_noc"] for i in LEGS], 1)
    assert np.abs(_columns(fc, "df")).max() < 1e-6 * np.abs(noc).max()
    # size: its peaks are the forces' and the kinematics' maxima
    size = tmp_path / "s.json"
    assert run(capsys, "size", "--params", f, "--manoeuvre", "rph", "--samples", "31", "--output",
               str(size))[0] == 0
    for row in json.loads(size.read_text())["legs"]:
        i = row["leg"]
        assert row["push_N"] == pytest.approx(max(noc[:, i - 1].max(), 0.0), rel=1e-9)
        assert row["speed_m_s"] == pytest.approx(np.abs(cols[f"dq{i}"]).max(), rel=1e-12)
    # check: every axis's own manoeuvre within limits, and the torque margins are the forces'
    code, out, _ = run(capsys, "check", "--params", f, "--manoeuvre", "all", "--samples", "31")
    assert code == 0 and out.strip().splitlines()[-1] == "all: 6 of 6 DOF manoeuvres within limits"
    result = tmp_path / "c.json"
    assert run(capsys, "check", "--params", f, "--manoeuvre", "rph", "--samples", "31", "--between", "0",
               "--output", str(result))[0] == 0
    lo, hi = params.torque_range
    got = json.loads(result.read_text())["smallest_margin"]
    for i in LEGS:
        assert got[f"torque_range leg {i}"] == pytest.approx(
            min(noc[:, i - 1].min() - lo, hi - noc[:, i - 1].max()), rel=1e-9)
    # workspace: neutral lies inside every axis's excursion
    ws = tmp_path / "w.json"
    assert run(capsys, "workspace", "--params", f, "--output", str(ws))[0] in (0, None)
    neutral = dict(zip(model.dof_names, params.neutral_pose, strict=True))
    for axis, row in json.loads(ws.read_text())["axes"].items():
        lo_x, hi_x = row["excursion"]
        assert lo_x < 0.0 < hi_x if axis != "heave" else lo_x < neutral["heave"] < hi_x, axis
    # view: the scene's tree closes every loop at the motion's poses
    from motionbase.pinocchio_model import loop_residual

    sc = part(params, "viewer").scene(params)
    frames = sc.tree_configuration(x[::5])
    assert max(float(np.abs(loop_residual(sc.chain, qt)).max()) for qt in frames) < 1e-9
