"""The two-machine comparison: its datasheet numbers against independent routes, the Stewart
platform's MPC inside its limits, the command."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from motionbase.cli import main
from motionbase.compare_machines import datasheet, load_machine
from motionbase.cueing import Flight
from motionbase.cueing.flight import level_flight, write_flight_csv
from motionbase.machines.stewart6 import inverse_kinematics
from motionbase.machines.stewart6.urdf import pinocchio_leg_forces
from motionbase.machines.stewart6.workspace import inside_batch


@pytest.fixture(scope="module")
def stewart():
    return load_machine("examples/stewart.toml")


def test_stewart_datasheet_speed_and_acceleration_by_independent_routes(stewart):
    """Along each axis: moving at the datasheet's speed the fastest leg (IK lengths, finite
    differences) runs at exactly speed_max; accelerating at either end of the datasheet's interval,
    the leg forces by Pinocchio's constrained inverse dynamics touch the force range."""
    sp = stewart.params
    sheet = datasheet(stewart)
    x0 = sp.neutral_pose
    h = 1e-6
    lo_f, hi_f = sp.shared.force_range
    for j, name in enumerate(stewart.dof_names):
        row = sheet["axes"][name]
        e = np.zeros(6)
        e[j] = 1.0
        v = row["speed_max"]
        ahead, back = inverse_kinematics(sp, x0 + e * v * h)["q"], inverse_kinematics(sp, x0 - e * v * h)["q"]
        dq = (ahead - back) / (2 * h)
        assert np.abs(dq).max() == pytest.approx(sp.shared.speed_max, rel=1e-6)
        for a in row["acceleration"]:
            f, _ = pinocchio_leg_forces(sp, x0, np.zeros(6), e * a)
            assert min(abs(f.min() - lo_f), abs(f.max() - hi_f)) < 1e-6 * hi_f
            assert f.min() >= lo_f - 1e-6 * hi_f and f.max() <= hi_f * (1 + 1e-9)


def test_paper_machine_datasheet_speed_and_acceleration_by_independent_routes():
    """The same for the paper's machine (examples/limits.toml): the fastest leg by finite differences of
    the NumPy IK's lengths, the forces at either end of each interval by Pinocchio's closed chain."""
    from motionbase.machines.rph3.closed_chain import MotionBaseModel
    from motionbase.machines.rph3.kinematics import inverse_kinematics as ik3

    spec = load_machine("examples/limits.toml")
    P = spec.params
    sheet = datasheet(spec)
    x0 = np.asarray(P.neutral_pose, float)
    mb = MotionBaseModel(P)
    lo_f, hi_f = P.force_range
    h = 1e-6
    for j, name in enumerate(spec.dof_names):
        row = sheet["axes"][name]
        e = np.eye(3)[j]
        v = row["speed_max"]
        dq = (ik3(P, (x0 + e * v * h)[None]).q - ik3(P, (x0 - e * v * h)[None]).q)[0] / (2 * h)
        assert np.abs(dq).max() == pytest.approx(P.speed_max, rel=1e-6)
        for a in row["acceleration"]:
            f = mb.inverse_dynamics(x0[None], np.zeros((1, 3)), (e * a)[None])[0]
            assert min(abs(f.min() - lo_f), abs(f.max() - hi_f)) < 1e-6 * hi_f
            assert f.min() >= lo_f - 1e-6 * hi_f and f.max() <= hi_f * (1 + 1e-9)


def test_stewart_mpc_keeps_the_strokes_poses_and_leg_speeds(stewart):
    """A hard flight for six axes (a 0.4 g surge step, a lateral gust, a yaw rate, turbulence): every
    output pose inside the workspace, every leg inside its stroke and below speed_max."""
    from motionbase.cueing.mpc import MPCSettings, mpc_cue_flight
    from motionbase.machines.stewart6 import jacobian

    sp = stewart.params
    fl = level_flight(12.0, 100.0)
    rng = np.random.default_rng(5)
    f, w = fl.f.copy(), fl.omega.copy()
    f[fl.t > 1, 0] += 0.4 * 9.81
    f[(fl.t > 3) & (fl.t < 4), 1] += 3.0
    w[fl.t > 5, 2] += 0.3
    f += rng.normal(0, 0.8, f.shape)
    res, mpc = mpc_cue_flight(sp, Flight(fl.t, f, w, "hard"), MPCSettings())
    assert mpc.failures == 0
    assert inside_batch(sp, res.x).all()
    dq = np.array([jacobian(sp, x) @ v for x, v in zip(res.x, res.dx, strict=True)])
    assert np.abs(dq).max() <= sp.shared.speed_max
    assert res.x[(res.t > 6) & (res.t < 12), 4].max() < -0.05   # the surge is rendered nose-up (-pitch)


def test_machines_compare_command(tmp_path, capsys):
    fl = level_flight(4.0, 50.0)
    f = fl.f.copy()
    f[fl.t > 1, 0] += 2.0
    src = tmp_path / "f.csv"
    write_flight_csv(src, Flight(fl.t, f, fl.omega, "t"))
    out = tmp_path / "cmp"
    assert main(["machines", "compare", "--params", "examples/limits.toml", "--params",
                 "examples/stewart.toml", "--input", str(src), "--output", str(out)]) in (0, None)
    text = capsys.readouterr().out
    assert "| yaw: excursion" in text and "rph3" in text and "stewart6" in text
    data = json.loads((out / "comparison.json").read_text())
    kinds = [m["datasheet"]["machine"] for m in data["machines"]]
    assert kinds == ["rph3", "stewart6"]
    for m in data["machines"]:
        fl = m["flights"]["f"]
        assert fl["within_limits"] and fl["within_limits_all"]
        assert set(fl["totals"]) == {"classical", "mpc"} and fl["algorithm"] in fl["totals"]
        assert fl["total"] == min(fl["totals"].values()) and math.isfinite(fl["total"])
    assert (out / "excursions.png").stat().st_size > 10000
    assert main(["machines", "compare", "--params", "examples/limits.toml", "--output", str(out)]) == 2
    assert "two --params" in capsys.readouterr().err


def test_stewart_nearest_singularity_is_singular_by_an_independent_jacobian(stewart):
    """At the pose found the mechanism is singular by NumPy's IK Jacobian (``kinematics.jacobian``, which
    also carries the Euler map: divided out here), the pose is inside the searched box, and along every
    test ray the determinant keeps its sign short of the distance found (no nearer crossing on them)."""
    from motionbase.machines.stewart6 import jacobian, omega_map
    from motionbase.machines.stewart6.workspace import nearest_singularity, twist_jacobian_batch

    sp = stewart.params
    hit = nearest_singularity(sp)
    x = np.array(hit["pose"])
    L = sp.platform_radius
    J = jacobian(sp, x)
    Jw = J.copy()
    Jw[:, 3:] = J[:, 3:] @ np.linalg.inv(omega_map(*x[3:]))   # J = J_w diag(I, E)
    Jw[:, 3:] /= L
    sv = np.linalg.svd(Jw, compute_uv=False)
    assert sv[-1] < 1e-8 * sv[0]
    x0 = sp.neutral_pose
    w = np.array([1, 1, 1, L, L, L])
    assert np.linalg.norm(w * (x - x0)) == pytest.approx(hit["distance_m"], rel=1e-9)
    assert sp.heave_range[0] <= x[2] <= sp.heave_range[1] and max(abs(x[3]), abs(x[4])) < math.pi / 2
    rng = np.random.default_rng(5)
    D = rng.standard_normal((300, 6))
    D /= np.linalg.norm(D, axis=1)[:, None]
    s = np.linspace(0, 0.999 * hit["distance_m"], 50)
    X = x0 + (s[None, :, None] * D[:, None, :]) / w
    det = np.linalg.det(twist_jacobian_batch(sp, X.reshape(-1, 6))).reshape(300, 50)
    assert (np.sign(det) == np.sign(det[:, :1])).all()
    assert datasheet(stewart)["nearest_singularity"]["distance_m"] == pytest.approx(hit["distance_m"])


def test_machines_compare_of_three_machines(tmp_path, capsys):
    """Three machines side by side: each column its own machine; a standard manoeuvre a machine cannot
    hold is said so, not computed beyond its workspace; the excursions (from neutral) those of its
    workspace part."""
    from motionbase.machines import load_machine_params, part

    out = tmp_path / "cmp"
    files = ["examples/limits.toml", "examples/stewart.toml", "examples/rotary.toml"]
    assert main(["machines", "compare", *[a for f in files for a in ("--params", f)],
                 "--output", str(out)]) in (0, None)
    data = json.loads((out / "comparison.json").read_text())
    assert [m["datasheet"]["machine"] for m in data["machines"]] == ["rph3", "stewart6", "rotary6"]
    rotary = data["machines"][2]
    assert all(c["peak_force_N"] is None and not c["inside_workspace"] for c in rotary["manoeuvres"].values())
    assert "beyond the poses it can hold" in (out / "summary.md").read_text()
    rp = load_machine_params("examples/rotary.toml")
    ex = part(rp, "workspace").excursions(rp)   # absolute; the datasheet's are from neutral
    for j, (axis, row) in enumerate(rotary["datasheet"]["axes"].items()):
        np.testing.assert_allclose(row["excursion"], np.array(ex[axis]["excursion"]) - rp.neutral_pose[j],
                                   atol=1e-12)
