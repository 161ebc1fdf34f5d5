"""Identification on the Stewart platform: the regressor by the natural orthogonal complement equals
Pinocchio's joint-torque regressor mapped through the closures and reproduces the 13-body NumPy and the
compiled leg forces; the base parameters regroup as the geometry says (hand-computed coefficients);
the fit recovers a payload from forces of an independent route; ``excite`` and ``identify`` take a
Stewart file."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from motionbase.cli import main
from motionbase.identification import (
    base_parameters,
    identify,
    parameter_names,
    parameters_of,
    regressor,
    regressor_pinocchio,
)
from motionbase.machines.stewart6 import fast as f6
from motionbase.machines.stewart6 import kinematics as k6
from motionbase.machines.stewart6.params import DOF_NAMES, load_stewart
from motionbase.machines.stewart6.urdf import pinocchio_leg_forces

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def sp():
    return load_stewart(EXAMPLES / "stewart.toml")


def samples(sp, n, seed=0):
    rng = np.random.default_rng(seed)
    x = sp.neutral_pose + rng.uniform(-1, 1, (n, 6)) * [0.05, 0.05, 0.04, 0.1, 0.1, 0.1]
    return x, rng.normal(0, 0.4, (n, 6)), rng.normal(0, 2.0, (n, 6))


def payload(sp):
    """A heavier platform with its centre of mass off the axis and a full inertia."""
    P = sp.shared
    return dataclasses.replace(sp, shared=P.replace(
        platform_mass=640.0, platform_com=np.array([0.03, -0.02, 0.25]),
        platform_inertia=np.array([[180.0, 5.0, -3.0], [5.0, 160.0, 2.0], [-3.0, 2.0, 210.0]])))


def test_regressor_times_the_parameters_is_the_leg_forces(sp):
    x, dx, ddx = samples(sp, 15)
    truth = payload(sp)
    Y = regressor(sp, x, dx, ddx)   # the prior's geometry only: its inertial values are never read
    assert Y.shape == (15, 6, 30)
    f = np.array([k6.leg_forces(truth, *s) for s in zip(x, dx, ddx, strict=True)])
    np.testing.assert_allclose(Y @ parameters_of(truth), f, atol=1e-9 * np.abs(f).max())
    fast = f6.leg_forces_batch(f6.build_model(truth), x, dx, ddx)
    np.testing.assert_allclose(Y @ parameters_of(truth), fast, atol=1e-9 * np.abs(f).max())
    Y130 = regressor(sp, x, dx, ddx, identical_legs=False)
    assert Y130.shape == (15, 6, 130) and len(parameter_names(False, sp)) == 130
    np.testing.assert_allclose(Y130 @ parameters_of(truth, False), f, atol=1e-9 * np.abs(f).max())


def test_regressor_by_pinocchio_agrees(sp):
    x, dx, ddx = samples(sp, 6, seed=4)
    Y = regressor(sp, x, dx, ddx)
    Yp = regressor_pinocchio(sp, x, dx, ddx)
    np.testing.assert_allclose(Yp, Y, atol=1e-10 * np.abs(Y).max())
    f = np.array([pinocchio_leg_forces(sp, *s)[0] for s in zip(x, dx, ddx, strict=True)])
    np.testing.assert_allclose(Yp @ parameters_of(sp), f, atol=1e-9 * np.abs(f).max())


def test_base_parameters_regroup_as_the_geometry_says(sp):
    """The upper links' masses ride on the platform's points ``A_i``: with ``M p_i`` on a circle of
    radius ``r_p`` in the platform's plane, they add ``6 m_u`` to the mass and ``m_u sum(y^2 + z^2) =
    3 r_p^2 m_u`` to ``I_xx`` (and ``I_yy``), ``6 r_p^2 m_u`` to ``I_zz`` (hand calculation)."""
    b = base_parameters(sp)
    rp = sp.platform_radius
    assert "platform.m + 6 upper.m" in b.names
    by = {g["members"][0][0]: dict(g["members"][1:]) for g in b.groups()}
    assert by["platform.Ixx"]["upper.m"] == pytest.approx(3 * rp**2, rel=1e-9)
    assert by["platform.Iyy"]["upper.m"] == pytest.approx(3 * rp**2, rel=1e-9)
    assert by["platform.Izz"]["upper.m"] == pytest.approx(6 * rp**2, rel=1e-9)
    # the base regressor carries the forces: f = Y_1 base(pi) for any pi
    x, dx, ddx = samples(sp, 10, seed=2)
    Y = regressor(sp, x, dx, ddx)
    pi = parameters_of(payload(sp)) + np.random.default_rng(0).normal(0, 1, 30)
    np.testing.assert_allclose(b.matrix(Y) @ b.of(pi), Y @ pi, atol=1e-8 * np.abs(Y @ pi).max())


def six_axis(sp, duration=20.0, n=2001):
    t = np.linspace(0, duration, n)
    w = 2 * np.pi * np.array([0.31, 0.43, 0.57, 0.37, 0.51, 0.29])
    amp = np.array([0.05, 0.05, 0.04, 0.08, 0.08, 0.1])
    s, c = np.sin(w * t[:, None]), np.cos(w * t[:, None])
    return t, sp.neutral_pose + amp * s, amp * w * c, -amp * w**2 * s


def test_identify_recovers_a_payload_from_the_compiled_forces(sp):
    truth = payload(sp)
    t, x, dx, ddx = six_axis(sp)
    f = f6.leg_forces_batch(f6.build_model(truth), x, dx, ddx)
    r = identify(sp, t, x, dx, ddx, f)
    q = r.params.shared
    assert q.platform_mass == pytest.approx(640.0, rel=1e-9)
    np.testing.assert_allclose(q.platform_com, [0.03, -0.02, 0.25], atol=1e-9)
    np.testing.assert_allclose(q.platform_inertia, truth.shared.platform_inertia, atol=1e-6)
    # with 20 N of noise on every force: within three standard deviations of the truth
    noisy = f + np.random.default_rng(1).normal(0, 20.0, f.shape)
    r = identify(sp, t, x, dx, ddx, noisy)
    k = r.base.names.index("platform.m + 6 upper.m")
    true_base = r.base.of(parameters_of(truth))
    assert abs(r.base_estimate[k] - true_base[k]) < 3 * r.base_std[k]
    # its deviation is at least that of a lone mass column, sigma / ||Y_m|| over the fitted samples
    # (correlation with the other columns can only add to it)
    lone = 20.0 / np.linalg.norm(regressor(sp, x, dx, ddx)[: int(0.8 * t.size), :, 0])
    assert 0.95 * lone < r.base_std[k] < 2.0 * lone, (r.base_std[k], lone)
    assert r.residual_rms == pytest.approx(np.full(6, 20.0), rel=0.1)


def test_excite_and_identify_commands_take_a_stewart_file(tmp_path, capsys):
    stewart = str(EXAMPLES / "stewart.toml")
    ex = tmp_path / "ex.csv"
    assert main(["excite", "--params", stewart, "--duration", "12", "--rate", "100",
                 "--output", str(ex)]) in (0, None)
    assert main(["check", "--params", stewart, "--trajectory", str(ex)]) == 0    # inside every limit
    from motionbase.tables import read_csv_columns, write_table

    cols = read_csv_columns(ex)
    assert list(cols)[:7] == ["t", *DOF_NAMES] and "ddyaw" in cols
    x = np.stack([cols[a] for a in DOF_NAMES], 1)
    dx = np.stack([cols[f"d{a}"] for a in DOF_NAMES], 1)
    ddx = np.stack([cols[f"dd{a}"] for a in DOF_NAMES], 1)
    # the measurement: Pinocchio's closed chain carrying the payload (a route the fit does not use)
    truth = payload(load_stewart(EXAMPLES / "stewart.toml"))
    sel = slice(None, None, 4)
    f = np.array([pinocchio_leg_forces(truth, *s)[0] for s in zip(x[sel], dx[sel], ddx[sel], strict=True)])
    data = {"t": cols["t"][sel], **{a: x[sel, j] for j, a in enumerate(DOF_NAMES)},
            **{f"d{a}": dx[sel, j] for j, a in enumerate(DOF_NAMES)},
            **{f"dd{a}": ddx[sel, j] for j, a in enumerate(DOF_NAMES)},
            **{f"f{i + 1}": f[:, i] for i in range(6)}}
    meas = tmp_path / "meas.csv"
    write_table(meas, data)
    out, rep = tmp_path / "id.toml", tmp_path / "id.json"
    assert main(["identify", "--params", stewart, "--data", str(meas), "--output", str(out), "--report",
                 str(rep)]) in (0, None)
    got = load_stewart(out)
    assert got.shared.platform_mass == pytest.approx(640.0, rel=1e-6)
    np.testing.assert_allclose(got.shared.platform_com, [0.03, -0.02, 0.25], atol=1e-6)
    assert got.base_radius == pytest.approx(truth.base_radius)
    report = json.loads(rep.read_text())
    assert len(report["residual_rms_N"]) == 6 and report["platform"]["mass"] == pytest.approx(640.0, rel=1e-6)
    said = capsys.readouterr().out
    assert "platform: mass 640" in said and math.isfinite(report["regressor_condition_number"])


def test_identify_names_the_stewart_columns_when_they_are_missing(tmp_path, capsys):
    bad = tmp_path / "rph.csv"
    bad.write_text("t,h,phi,psi,f1,f2,f3\n" + "".join(f"{i},1,0,0,1,1,1\n" for i in range(30)))
    assert main(["identify", "--params", str(EXAMPLES / "stewart.toml"), "--data", str(bad), "--output",
                 str(tmp_path / "o.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "surge" in err[0] and "f1..f6" in err[0]
    assert not (tmp_path / "o.toml").exists()
