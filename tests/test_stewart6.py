"""The Stewart platform's kinematics and massless-leg dynamics against independent references:
finite differences, a hand-computed static case, the power balance, the spec's layout."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from motionbase.cli import main
from motionbase.machines.stewart6 import (
    StewartParameters,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    leg_forces_massless,
    load_stewart,
    omega_map,
    rotation,
)
from motionbase.params import ParameterError, load_params

SP = StewartParameters()
#: anisotropic inertias (the default's 800 I makes omega x I omega vanish, its links are nearly
#: isotropic too), heavier links and an off-axis centre of mass: every term of the dynamics shows
_LINK = [[10.0, 0.5, 0.0], [0.5, 12.0, 0.0], [0.0, 0.0, 4.0]]
SPA = StewartParameters(shared=load_params(None).replace(
    platform_com=[0.1, 0.3, 0.4],
    platform_inertia=[[600.0, 20.0, 0.0], [20.0, 800.0, 30.0], [0.0, 30.0, 1000.0]],
    lower_mass=20.0, upper_mass=15.0, lower_inertia=_LINK, upper_inertia=_LINK, upper_com=0.3))


def _random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    x = SP.neutral_pose + rng.uniform(-1, 1, (n, 6)) * np.array([0.2, 0.2, 0.15, 0.3, 0.3, 0.3])
    return x


def _motion(t):
    """A smooth motion in all six axes and its two derivatives (analytic)."""
    a = np.array([0.15, 0.12, 0.1, 0.25, 0.2, 0.3])
    w = np.array([1.1, 0.7, 1.9, 1.3, 0.9, 0.5])
    x = SP.neutral_pose + a * np.sin(w * t)
    return x, a * w * np.cos(w * t), -a * w * w * np.sin(w * t)


def test_layout_and_rotation_follow_the_spec():
    b, m = SP.base_points, SP.platform_points
    ang_b = np.degrees(np.arctan2(b[:, 1], b[:, 0])) % 360
    ang_p = np.degrees(np.arctan2(m[:, 1], m[:, 0])) % 360
    np.testing.assert_allclose(ang_b, np.array([-10, 10, 110, 130, 230, 250]) % 360, atol=1e-12)
    np.testing.assert_allclose(ang_p, np.array([-45, 45, 75, 165, 195, 285]) % 360, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), 1.2)
    np.testing.assert_allclose(np.linalg.norm(m, axis=1), 0.8)
    # R = Rz(yaw) Rx(roll) Ry(pitch): at yaw 0 the paper's Rx(phi) Ry(psi); a small yaw turns x towards y
    r, p = 0.3, -0.2
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    np.testing.assert_allclose(rotation(r, p, 0.0), Rx @ Ry, atol=1e-15)
    assert rotation(0, 0, 0.1)[1, 0] > 0


def test_neutral_leg_length_by_hand():
    """Leg 1 at neutral: from r_b(cos -10, sin -10, 0) to (0, 0, 1.25) + r_p(cos -45, sin -45, 0)."""
    b = 1.2 * np.array([math.cos(math.radians(-10)), math.sin(math.radians(-10)), 0.0])
    c = math.radians(-45)
    a = np.array([0.0, 0.0, 1.25]) + 0.8 * np.array([math.cos(c), math.sin(c), 0.0])
    q = inverse_kinematics(SP, SP.neutral_pose)["q"]
    assert q[0] == pytest.approx(float(np.linalg.norm(a - b)), rel=1e-15)
    np.testing.assert_allclose(q, q[0], rtol=1e-14)   # the layout's symmetry: six equal legs


def test_ik_fk_round_trip_to_1e12():
    for x in _random_poses(200):
        q = inverse_kinematics(SP, x)["q"]
        back = forward_kinematics(SP, q)
        assert np.abs(back - x).max() <= 1e-12
        assert np.abs(inverse_kinematics(SP, back)["q"] - q).max() <= 1e-12


def test_rates_accelerations_and_jacobian_by_finite_differences():
    h = 1e-5
    for t in np.linspace(0.0, 6.0, 13):
        x, dx, ddx = _motion(t)
        k = inverse_kinematics(SP, x, dx, ddx)
        qp = inverse_kinematics(SP, _motion(t + h)[0])["q"]
        qm = inverse_kinematics(SP, _motion(t - h)[0])["q"]
        np.testing.assert_allclose(k["dq"], (qp - qm) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(k["ddq"], (qp - 2 * k["q"] + qm) / h**2, atol=2e-4)
        dqp = inverse_kinematics(SP, *_motion(t + h)[:2])["dq"]
        dqm = inverse_kinematics(SP, *_motion(t - h)[:2])["dq"]
        np.testing.assert_allclose(k["ddq"], (dqp - dqm) / (2 * h), atol=1e-7)
        J = jacobian(SP, x)
        fd = np.empty((6, 6))
        for j in range(6):
            e = np.zeros(6)
            e[j] = h
            fd[:, j] = (inverse_kinematics(SP, x + e)["q"] - inverse_kinematics(SP, x - e)["q"]) / (2 * h)
        np.testing.assert_allclose(J, fd, atol=1e-8)


def test_angular_velocity_map_by_finite_differences_of_R():
    h = 1e-6
    for t in (0.3, 1.7, 4.1):
        x, dx, _ = _motion(t)
        dR = (rotation(*_motion(t + h)[0][3:]) - rotation(*_motion(t - h)[0][3:])) / (2 * h)
        W = dR @ rotation(*x[3:]).T                          # skew(omega)
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(omega_map(*x[3:]) @ dx[3:], w, atol=1e-8)


def test_static_hand_case_six_equal_forces_carry_the_weight():
    """Level at neutral, at rest, centre of mass on the axis, massless legs: by the layout's symmetry
    the six forces are equal and their vertical parts carry the weight, f = m g q / (6 z)."""
    sp = StewartParameters(shared=load_params(None).replace(platform_com=[0.0, 0.0, 0.4]))
    f = leg_forces_massless(sp, sp.neutral_pose)
    q = inverse_kinematics(sp, sp.neutral_pose)["q"][0]
    hand = 500.0 * 9.81 * q / (6 * 1.25)
    np.testing.assert_allclose(f, hand, rtol=1e-12)


def test_massless_leg_forces_meet_the_power_balance():
    """Along a motion, sum f_i dq_i = d/dt (kinetic + potential energy of the platform), the energy
    computed here from the body's own velocity, not from the code under test."""
    P = SPA.shared
    h = 1e-5

    def energy(t):
        x, dx, _ = _motion(t)
        R = rotation(*x[3:])
        w = omega_map(*x[3:]) @ dx[3:]
        rG = R @ P.platform_com
        vG = dx[:3] + np.cross(w, rG)
        IG = R @ P.platform_inertia @ R.T
        kinetic = 0.5 * P.platform_mass * vG @ vG + 0.5 * w @ IG @ w
        return kinetic + P.platform_mass * P.gravity * (x[2] + rG[2])

    for t in np.linspace(0.2, 5.0, 9):
        x, dx, ddx = _motion(t)
        f = leg_forces_massless(SPA, x, dx, ddx)
        power = f @ inverse_kinematics(SPA, x, dx)["dq"]
        dE = (energy(t + h) - energy(t - h)) / (2 * h)
        assert power == pytest.approx(dE, rel=1e-6, abs=1e-3)


def test_stewart_files_load_and_the_rph3_commands_refuse_them_in_one_line(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text('machine = "stewart6"\n[geometry]\nbase_radius = 1.3\nheave_range = [1.0, 1.6]\n'
                 '[platform]\nmass = 600.0\n[legs]\nspeed_max = 0.7\n')
    sp = load_stewart(p)
    assert sp.base_radius == 1.3 and sp.shared.platform_mass == 600.0 and sp.shared.speed_max == 0.7
    np.testing.assert_allclose(sp.neutral_pose, [0, 0, 1.3, 0, 0, 0])
    bad = tmp_path / "b.toml"
    bad.write_text('machine = "stewart6"\n[geometry]\nbase_side = 2.0\n')
    with pytest.raises(ParameterError, match="geometry.base_side: unknown key for a stewart6"):
        load_stewart(bad)
    with pytest.raises(ParameterError, match='machine = "stewart6"'):
        load_params(p)
    assert main(["paper", "--params", str(p), "--out", str(tmp_path / "study")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "stewart6" in err[0]
    other = tmp_path / "o.toml"
    other.write_text('machine = "hexapod9"\n')
    with pytest.raises(ParameterError, match='machine = "hexapod9": this command runs the paper'):
        load_params(other)
    from motionbase.machines import load_machine_params

    with pytest.raises(ParameterError, match=r"unknown machine 'hexapod9' \(known: rph3, stewart6, rotary6"):
        load_machine_params(other)   # the machines' registry: any machine's commands
    rotary = Path(__file__).resolve().parents[1] / "examples" / "rotary.toml"   # the third machine too
    assert main(["paper", "--params", str(rotary), "--out", str(tmp_path / "study2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'machine = "rotary6": this command runs the paper' in err[0]


def test_massless_leg_forces_meet_the_momentum_balance():
    """The legs' resultant equals d/dt of the linear momentum plus the weight, and their moment about
    the centre of mass equals d/dt of the angular momentum ``R I R^T omega`` (finite differences of
    momenta computed here): catches what the power balance cannot (gyroscopic terms do no work)."""
    P = SPA.shared
    m = P.platform_mass
    h = 1e-5

    def momenta(t):
        x, dx, _ = _motion(t)
        R = rotation(*x[3:])
        w = omega_map(*x[3:]) @ dx[3:]
        rG = R @ P.platform_com
        return m * (dx[:3] + np.cross(w, rG)), R @ P.platform_inertia @ R.T @ w

    for t in np.linspace(0.2, 5.0, 9):
        x, dx, ddx = _motion(t)
        k = inverse_kinematics(SPA, x, dx)
        f = leg_forces_massless(SPA, x, dx, ddx)
        rG = k["R"] @ P.platform_com
        resultant = (f[:, None] * k["u"]).sum(0)
        moment_G = (np.cross(k["r"] - rG, k["u"]) * f[:, None]).sum(0)
        (Lp, Hp), (Lm, Hm) = momenta(t + h), momenta(t - h)
        np.testing.assert_allclose(resultant, (Lp - Lm) / (2 * h) - m * P.gravity_vector, atol=1e-4)
        np.testing.assert_allclose(moment_G, (Hp - Hm) / (2 * h), atol=1e-4)


def _bodies_by_position(sp, x):
    """Masses, centres, rotations and inertias of the 13 bodies from the pose alone (no rates):
    the reference for the energy route."""
    from motionbase.machines.stewart6.kinematics import _ry, _rz

    P = sp.shared
    R = rotation(*x[3:])
    A = x[:3] + sp.platform_points @ R.T
    d = A - sp.base_points
    u = d / np.linalg.norm(d, axis=1)[:, None]
    out = [(P.platform_mass, x[:3] + R @ P.platform_com, R, P.platform_inertia)]
    for i in range(6):
        RL = _rz(math.atan2(u[i, 1], u[i, 0])) @ _ry(math.acos(u[i, 2]))
        out.append((P.lower_mass, sp.base_points[i] + P.lower_com * u[i], RL, P.lower_inertia))
        out.append((P.upper_mass, A[i] - P.upper_com * u[i], RL, P.upper_inertia))
    return out


def test_leg_forces_with_leg_masses_meet_the_power_balance():
    """sum f_i dq_i = d/dt of the kinetic and potential energy of all 13 bodies, their velocities
    taken by finite differences of their positions and rotations (nothing of the code's rates); the
    per-sample route and the one vectorised over samples (leg_forces_many = Y pi, which check uses)
    alike."""
    from motionbase.machines.stewart6 import leg_forces

    h = 1e-5

    def energy(t):
        now = _bodies_by_position(SPA, _motion(t)[0])
        ahead = _bodies_by_position(SPA, _motion(t + h)[0])
        back = _bodies_by_position(SPA, _motion(t - h)[0])
        e = 0.0
        for (m, c, R, I), (_, cp, Rp, _), (_, cm, Rm, _) in zip(now, ahead, back, strict=True):
            v = (cp - cm) / (2 * h)
            W = (Rp - Rm) / (2 * h) @ R.T
            w = np.array([W[2, 1], W[0, 2], W[1, 0]])
            e += 0.5 * m * v @ v + 0.5 * w @ (R @ I @ R.T) @ w + m * 9.81 * c[2]
        return e

    from motionbase.machines.stewart6 import leg_forces_many

    H = 1e-3
    ts = np.linspace(0.3, 5.0, 7)
    X, DX, DDX = (np.array([_motion(t)[k] for t in ts]) for k in range(3))
    many = leg_forces_many(SPA, X, DX, DDX)   # the vectorised route, judged by the same balance
    for k, t in enumerate(ts):
        x, dx, ddx = X[k], DX[k], DDX[k]
        dq = inverse_kinematics(SPA, x, dx)["dq"]
        dE = (energy(t + H) - energy(t - H)) / (2 * H)
        assert leg_forces(SPA, x, dx, ddx) @ dq == pytest.approx(dE, rel=2e-5, abs=0.05)
        assert many[k] @ dq == pytest.approx(dE, rel=2e-5, abs=0.05)


def test_leg_forces_reduce_to_the_massless_newton_euler_route():
    """With massless legs the virtual-power route equals the platform's Newton-Euler equations (two
    formulations), along a motion in all six axes."""
    from motionbase.machines.stewart6 import leg_forces

    sm = StewartParameters(shared=SPA.shared.with_massless_legs())
    for t in np.linspace(0.0, 6.0, 7):
        x, dx, ddx = _motion(t)
        np.testing.assert_allclose(leg_forces(sm, x, dx, ddx), leg_forces_massless(sm, x, dx, ddx),
                                   rtol=1e-10, atol=1e-8)


def test_static_hand_case_with_leg_masses_by_virtual_work():
    """Level, at rest, centre of mass on the axis: six equal forces f with, for a virtual heave dz
    (dq = u_z dz, du_z = (1 - u_z^2)/q dz), 6 f u_z = m_p g + 6 g (m_1 l_1 + m_2 (q / (1 - u_z^2) - l_2))
    (1 - u_z^2)/q."""
    from motionbase.machines.stewart6 import leg_forces

    P = load_params(None).replace(platform_com=[0.0, 0.0, 0.4])
    sp = StewartParameters(shared=P)
    f = leg_forces(sp, sp.neutral_pose)
    q = inverse_kinematics(sp, sp.neutral_pose)["q"][0]
    uz = 1.25 / q
    k = (1 - uz**2) / q
    g = 9.81
    hand = (P.platform_mass * g + 6 * g * (P.lower_mass * P.lower_com * k
                                             + P.upper_mass * (1 - P.upper_com * k))) / (6 * uz)
    np.testing.assert_allclose(f, hand, rtol=1e-12)


# ---------------------------------------------------------------------------- workspace
def _shipped():
    return load_stewart("examples/stewart.toml")


def test_heave_and_yaw_excursions_equal_their_closed_forms():
    """Level, at neutral x = y = 0: every leg has the horizontal reach rho_i(yaw)^2 = r_p^2 + r_b^2 -
    2 r_p r_b cos(pi_i + yaw - beta_i), and its length is sqrt(z^2 + rho_i^2); the heave ends are where
    the stroke's ends meet sqrt(q^2 - rho^2), the yaw ends where some leg first meets a stroke end."""
    from motionbase.machines.stewart6.workspace import excursions

    sp = _shipped()
    lo_q, hi_q = sp.shared.length_range
    exc = excursions(sp)
    rho = np.linalg.norm((sp.platform_points - sp.base_points)[0, :2])
    assert exc["heave"]["excursion"][1] == pytest.approx(math.sqrt(hi_q**2 - rho**2), abs=1e-9)
    assert exc["heave"]["excursion"][0] == pytest.approx(math.sqrt(lo_q**2 - rho**2), abs=1e-9)
    z = sp.neutral_pose[2]
    g_b, g_p = sp.base_half_angle_deg, sp.platform_half_angle_deg
    beta = np.radians([-g_b, g_b, 120 - g_b, 120 + g_b, 240 - g_b, 240 + g_b])
    pi_ = np.radians([-60 + g_p, 60 - g_p, 60 + g_p, 180 - g_p, 180 + g_p, 300 - g_p])
    rb, rp = sp.base_radius, sp.platform_radius
    ends = []
    for sign in (1.0, -1.0):
        best = math.inf
        for i in range(6):
            for q in (lo_q, hi_q):
                c = (rp**2 + rb**2 + z**2 - q**2) / (2 * rp * rb)
                if abs(c) <= 1:
                    for root in (math.acos(c), -math.acos(c)):
                        y = (root - (pi_[i] - beta[i])) % (2 * math.pi)   # the first yaw > 0 ...
                        y = y if sign > 0 else 2 * math.pi - y            # ... or < 0 (as a size)
                        best = min(best, y)
        ends.append(sign * best)
    assert exc["yaw"]["excursion"][1] == pytest.approx(ends[0], abs=1e-9)
    assert exc["yaw"]["excursion"][0] == pytest.approx(ends[1], abs=1e-9)
    assert all("length_range" in w for w in exc["yaw"]["limited_by"] + exc["heave"]["limited_by"])


def test_the_shipped_stewart_machine_reaches_roughly_the_datasheet():
    """examples/stewart.toml against the Moog 6DOF2000E excursions it was sized to: every end within
    -10 % / +25 % of the datasheet's."""
    from motionbase.machines.stewart6.workspace import excursions

    sp = _shipped()
    exc = excursions(sp)
    target = {"surge": 0.259, "sway": 0.249, "heave": 0.178, "roll": math.radians(21),
              "pitch": math.radians(22), "yaw": math.radians(22)}
    for j, (name, t) in enumerate(target.items()):
        lo, hi = (v - sp.neutral_pose[j] for v in exc[name]["excursion"])
        assert 0.9 * t <= -lo <= 1.25 * t and 0.9 * t <= hi <= 1.25 * t, (name, lo, hi)


def test_workspace_command_names_the_axes_by_the_dof_names(tmp_path, capsys):
    import json

    out = tmp_path / "w.json"
    assert main(["workspace", "--params", "examples/stewart.toml", "--output", str(out)]) in (0, None)
    data = json.loads(out.read_text())
    assert list(data["axes"]) == ["surge", "sway", "heave", "roll", "pitch", "yaw"]
    assert "yaw" in capsys.readouterr().out
    assert main(["workspace", "--params", "examples/stewart.toml", "--neutral", "1", "0", "0"]) == 2
    assert "--neutral: not for the Stewart platform" in capsys.readouterr().err


# ---------------------------------------------------------------------------- Pinocchio
def test_pinocchio_closed_chain_agrees_with_the_virtual_power_route_to_1e6_newton(tmp_path):
    """The URDF of the opened tree + six point closures through the generic constrained inverse
    dynamics (tree RNEA, S^T f + J^T lambda) against leg_forces, along motions in all six axes, with
    the anisotropic test inertias and heavy links; the joint values given to Pinocchio close its loops
    (position, velocity and acceleration residuals from Pinocchio's own frames)."""
    from motionbase.machines.stewart6 import leg_forces
    from motionbase.machines.stewart6.urdf import closed_chain, pinocchio_leg_forces

    for sp in (SPA, _shipped()):
        chain = closed_chain(sp)
        for t in np.linspace(0.0, 6.0, 9):
            x, dx, ddx = _motion(t)
            f_pin, check = pinocchio_leg_forces(sp, x, dx, ddx, chain)
            assert check["position"] < 1e-12 and check["velocity"] < 1e-12 and check["acceleration"] < 1e-11
            assert check["relative_residual"] < 1e-12
            np.testing.assert_allclose(f_pin, leg_forces(sp, x, dx, ddx), rtol=0, atol=1e-6)
    assert main(["urdf", "--params", "examples/stewart.toml", "--out", str(tmp_path)]) in (0, None)
    # joints: the virtual chain, the platform points, each leg's alpha, beta, actuator and tip
    assert (tmp_path / "stewart6.urdf").read_text().count("<joint ") == 6 + 6 + 6 * 4


def test_mujoco_on_the_mjcf_agrees_with_the_virtual_power_route():
    """MuJoCo (another engine): mj_inverse of the same tree in MJCF, its own site Jacobians for the six
    connect points, the 24 x 24 solve; against leg_forces to 1e-6 N (its massless bodies weigh 1e-9 kg)."""
    pytest.importorskip("mujoco")
    from motionbase.machines.stewart6 import leg_forces
    from motionbase.machines.stewart6.mjcf import mujoco_leg_forces

    for sp in (SPA, _shipped()):
        for t in np.linspace(0.0, 6.0, 5):
            x, dx, ddx = _motion(t)
            np.testing.assert_allclose(mujoco_leg_forces(sp, x, dx, ddx), leg_forces(sp, x, dx, ddx),
                                       rtol=0, atol=1e-6)


# ---------------------------------------------------------------------------- commands
def test_motion_commands_take_a_stewart_file(tmp_path, capsys):
    """kinematics (against the library's IK), forces --method both (the two routes agree), fk (back to
    the pose), check (the shipped machine flies roll but not rph), a CSV with the DOF names and its
    spline rates (against the analytic rates of the motion)."""
    import json

    from motionbase.tables import read_csv_columns

    sp = _shipped()
    out = tmp_path / "k.csv"
    assert main(["kinematics", "--params", "examples/stewart.toml", "--manoeuvre", "roll", "--samples", "7",
                 "--output", str(out)]) in (0, None)
    cols = read_csv_columns(out)
    x = np.stack([cols[n] for n in ("surge", "sway", "heave", "roll", "pitch", "yaw")], 1)
    np.testing.assert_allclose(cols["q4"], [inverse_kinematics(sp, p)["q"][3] for p in x], rtol=1e-12)
    out = tmp_path / "f.csv"
    assert main(["forces", "--params", "examples/stewart.toml", "--manoeuvre", "pitch", "--samples", "5",
                 "--method", "both", "--output", str(out)]) in (0, None)
    cols = read_csv_columns(out)
    assert max(np.abs(cols[f"df{i}"]).max() for i in range(1, 7)) < 1e-6
    q = inverse_kinematics(sp, x[3])["q"]
    assert main(["fk", "--params", "examples/stewart.toml", "--legs", *map(str, q)]) in (0, None)
    pose = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    np.testing.assert_allclose([pose[n] for n in ("surge", "sway", "heave", "roll", "pitch", "yaw")], x[3],
                               atol=1e-9)
    assert main(["check", "--params", "examples/stewart.toml", "--manoeuvre", "roll", "--samples", "31"]) == 0
    assert main(["check", "--params", "examples/stewart.toml", "--manoeuvre", "rph", "--samples", "31"]) == 1
    assert "length_range leg" in capsys.readouterr().out
    # a trajectory CSV by the DOF names, rates from the spline
    t = np.linspace(0.0, 6.0, 601)
    X, DX, _ = zip(*(_motion(tt) for tt in t), strict=True)   # a third of _motion: inside this machine
    X = sp.neutral_pose + (np.array(X) - SP.neutral_pose) / 3
    DX = np.array(DX) / 3
    names = ("surge", "sway", "heave", "roll", "pitch", "yaw")
    src = tmp_path / "traj.csv"
    src.write_text("t," + ",".join(names) + "\n" + "\n".join(
        ",".join(repr(float(v)) for v in (tt, *row)) for tt, row in zip(t, X, strict=True)) + "\n")
    out = tmp_path / "k2.csv"
    assert main(["kinematics", "--params", "examples/stewart.toml", "--trajectory", str(src), "--output",
                 str(out)]) in (0, None)
    cols = read_csv_columns(out)
    dq_ref = np.array([inverse_kinematics(sp, a, b)["dq"] for a, b in zip(X, DX, strict=True)])
    np.testing.assert_allclose(cols["dq2"][5:-5], dq_ref[5:-5, 1], atol=1e-7)
    assert main(["fk", "--params", "examples/stewart.toml", "--legs", "1", "1", "1"]) == 2
    assert "six legs" in capsys.readouterr().err


def test_cue_with_the_mpc_writes_a_motion_that_check_accepts(tmp_path, capsys):
    """cue --algorithm mpc on a stewart6 file: the motion by the DOF names with rates and the cues at
    the head; motionbase check (the Stewart limits, independent of the MPC's own rows) accepts it;
    --report writes the report every machine writes (metrics.json and the four figures)."""
    from motionbase.cueing import Flight
    from motionbase.cueing.flight import level_flight, write_flight_csv
    from motionbase.tables import read_csv_columns

    fl = level_flight(6.0, 100.0)
    f, w = fl.f.copy(), fl.omega.copy()
    f[fl.t > 1, 0] += 3.0
    f[(fl.t > 2) & (fl.t < 3), 1] -= 2.0
    w[fl.t > 3, 2] += 0.2
    src = tmp_path / "f.csv"
    write_flight_csv(src, Flight(fl.t, f, w, "t"))
    out = tmp_path / "m.csv"
    rep = tmp_path / "r"
    assert main(["cue", "--params", "examples/stewart.toml", "--algorithm", "mpc", "--input", str(src),
                 "--output", str(out), "--report", str(rep)]) in (0, None)
    assert {"metrics.json", "specific_force.png", "rates.png", "platform_motion.png", "leg_forces.png"} \
        == {p.name for p in rep.iterdir()}
    assert "within limits: yes" in capsys.readouterr().out
    cols = read_csv_columns(out)
    assert {"surge", "ddyaw", "fx_sim", "r_sim"} <= set(cols)
    assert cols["pitch"][(cols["t"] > 3) & (cols["t"] < 6)].max() < -0.02     # surge rendered nose-up
    assert main(["check", "--params", "examples/stewart.toml", "--trajectory", str(out)]) == 0


def test_workspace_plots_of_a_stewart_file_agree_with_the_compiled_check(tmp_path, capsys):
    """The figures are written, and a slice's inside region (NumPy margins) is the compiled kernel's
    (``fast.inside_batch``: other code, the condition number by its bound and Jacobi)."""
    from motionbase.machines.stewart6 import fast, load_stewart
    from motionbase.workspace.plots import _stewart_slice

    assert main(["workspace", "--params", "examples/stewart.toml", "--plots", str(tmp_path)]) == 0
    assert "wrote 3 figures" in capsys.readouterr().out
    for name in ("roll_pitch_binding", "surge_sway_binding", "heave_yaw_binding"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    sp = load_stewart("examples/stewart.toml")
    x0 = sp.neutral_pose
    a, b, kind, _ = _stewart_slice(sp, (3, 4), x0, ((-0.6, 0.6), (-0.6, 0.6)), 61)
    A, B = np.meshgrid(a, b, indexing="ij")
    X = np.tile(x0, (A.size, 1))
    X[:, 3], X[:, 4] = A.ravel(), B.ravel()
    inside = fast.inside_batch(fast.build_model(sp), fast.build_limits(sp), X).reshape(kind.shape)
    assert 0.05 < inside.mean() < 0.95
    np.testing.assert_array_equal(inside, kind < 0)


# ---------------------------------------------------------------------------- its DOF manoeuvres
def test_check_all_checks_each_of_the_six_dof_manoeuvres_of_the_shipped_machine(tmp_path, capsys):
    """The bug report's pre-ride check: ``check --manoeuvre rph`` was the only combined one and breaks
    the shipped machine's strokes (it still does: it is the machine comparison's); ``all`` checks the
    six DOF manoeuvres, each sized to the workspace, and passes."""
    out = tmp_path / "c.json"
    assert main(["check", "--params", "examples/stewart.toml", "--manoeuvre", "all",
                 "--output", str(out)]) == 0
    text = capsys.readouterr().out
    for name in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
        assert f"within limits: 301 samples of {name} (stewart6: every pose limit per leg, speed_max, " \
               "force_range;" in text
    assert text.strip().splitlines()[-1] == "all: 6 of 6 DOF manoeuvres within limits"
    data = json.loads(out.read_text())
    assert data["machine"] == "stewart6" and data["motion"] == "all" and data["within_limits"]
    sized = {m["motion"]: m["sizing"] for m in data["manoeuvres"]}
    assert list(sized) == ["surge", "sway", "heave", "roll", "pitch", "yaw"]
    from motionbase.machines.stewart6.workspace import excursions

    ex = {n: v["excursion"] for n, v in excursions(_shipped()).items()}
    for name, s in sized.items():
        x0 = s["neutral"]
        assert s["excursion"] == pytest.approx(ex[name])
        assert s["high"] - x0 == pytest.approx(0.8 * (ex[name][1] - x0))
        assert s["low"] - x0 == pytest.approx(0.8 * (ex[name][0] - x0))
        assert s["period_s"] >= 3.0
    assert main(["check", "--params", "examples/stewart.toml", "--manoeuvre", "rph"]) == 1
    # one DOF manoeuvre that fails: the yaw manoeuvre squeezed into a second
    assert main(["check", "--params", "examples/stewart.toml", "--manoeuvre", "yaw", "--period", "1"]) == 1
    assert "acceleration_max yaw" in capsys.readouterr().out


def test_surge_sway_and_yaw_go_through_every_motion_command(tmp_path, capsys):
    from motionbase.cli._common import machine_manoeuvre as _machine_manoeuvre
    from motionbase.tables import read_csv_columns

    sp = _shipped()
    for j, name in ((0, "surge"), (1, "sway"), (5, "yaw")):
        out = tmp_path / f"{name}.csv"
        assert main(["kinematics", "--params", "examples/stewart.toml", "--manoeuvre", name,
                     "--samples", "13", "--output", str(out)]) in (0, None)
        cols = read_csv_columns(out)
        x = np.stack([cols[n] for n in ("surge", "sway", "heave", "roll", "pitch", "yaw")], 1)
        moving = np.flatnonzero(np.ptp(x, axis=0) > 0)
        assert moving.tolist() == [j]
        tr = _machine_manoeuvre(sp, name, 13)
        xr = tr.x
        np.testing.assert_allclose(x, xr, atol=1e-15)
        np.testing.assert_allclose(cols["q2"], [inverse_kinematics(sp, p)["q"][1] for p in x], rtol=1e-12)
    out = tmp_path / "f.csv"
    assert main(["forces", "--params", "examples/stewart.toml", "--manoeuvre", "all", "--samples", "5",
                 "--method", "both", "--output", str(out)]) in (0, None)
    cols = read_csv_columns(out)
    assert cols["t"].size == 6 * 5 - 5 and max(np.abs(cols[f"df{i}"]).max() for i in range(1, 7)) < 1e-6
    assert main(["size", "--params", "examples/stewart.toml", "--manoeuvre", "all", "--samples", "21",
                 "--output", str(tmp_path / "s.json")]) in (0, None)
    assert json.loads((tmp_path / "s.json").read_text())["within_limits"] is True


def test_the_plan_region_holds_on_its_surface_too():
    """The Stewart platform's certified region (what the optimal cueing keeps its plans in), judged by
    50,000 points its certification never looked at (seeded, on its surface and inside it): all inside
    the workspace by the NumPy pose test (150 of the surface's were outside before the surface points)."""
    from motionbase.machines import load_machine_params, part
    from motionbase.machines.stewart6.workspace import inside_batch

    sp = load_machine_params("examples/stewart.toml")
    reg = part(sp, "plan").certified_region(sp)
    x0 = sp.neutral_pose
    rng = np.random.default_rng(7)
    y = rng.standard_normal((50000, 6))
    y /= np.maximum(np.abs(y).max(axis=1), np.abs(y).sum(axis=1) / reg.corner)[:, None]
    for scale in (np.ones((y.shape[0], 1)), rng.uniform(0.3, 1.0, (y.shape[0], 1)) ** (1 / 6)):
        X = x0 + (y * scale) * np.where(y > 0, reg.box_hi - x0, x0 - reg.box_lo)
        assert reg.contains(X, x0, 1e-9).all() and inside_batch(sp, X).all()
