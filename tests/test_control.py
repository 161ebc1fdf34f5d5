"""Control: the plant obeys both dynamics routes, the hydraulic chambers obey the hand formulas and
flow continuity, linearisation agrees with finite differences and python-control, an LQR
stabilises the nonlinear plant, the controllers reach their targets, bad inputs exit 2."""

import json
import math

import numpy as np
import pytest

from motionbase import MotionBaseModel, noc
from motionbase.cli import main
from motionbase.control import ActuatorError, HydraulicActuator, Plant
from motionbase.control.controllers import Reference, Sensor, make_controller
from motionbase.control.linear import bandwidth, linearize, lqr
from motionbase.control.simulate import track
from motionbase.params import Parameters
from motionbase.trajectory import manoeuvre


@pytest.fixture(scope="module")
def rph():
    return manoeuvre("rph")


@pytest.mark.parametrize(("actuator", "controller", "payload"), [
    ("ideal", "ctc", 0.0), ("hydraulic", "ctc-task", 0.0), ("electric", "pid", 0.0),
    ("hydraulic", "pid", 0.3), ("ideal", "ctc", 0.3),
])
def test_applied_forces_are_the_inverse_dynamics_of_the_actual_motion(rph, actuator, controller, payload):
    """Along a closed-loop run the forces the actuators apply equal the leg forces both dynamics
    routes need for the motion that happened - of the heavier platform when the payload is off."""
    p = Parameters()
    plant = Plant(p, actuator, payload_error=payload)
    res = track(plant, make_controller(controller, p, plant), rph, sensor=Sensor.realistic(), settle=0.2)
    sel = slice(None, None, 7)
    x, dx, ddx, f = res.x[sel], res.dx[sel], res.ddx[sel], res.f[sel]
    truth = plant.true_params
    assert truth.platform_mass == pytest.approx(500.0 * (1 + payload))
    peak = np.abs(f).max()
    np.testing.assert_allclose(noc.leg_forces(truth, x, dx, ddx), f, atol=1e-6 * peak)
    np.testing.assert_allclose(MotionBaseModel(truth).inverse_dynamics(x, dx, ddx), f, atol=1e-6 * peak)
    if payload:  # the controller's (lighter) model would need other forces
        assert np.abs(noc.leg_forces(p, x, dx, ddx) - f).max() > 1e-2 * peak


def test_hydraulic_rest_state_balances_pressure_and_area():
    p = Parameters()
    plant = Plant(p, "hydraulic")
    a = plant.actuator
    s, u = plant.rest_state()
    static = MotionBaseModel(p).inverse_dynamics(p.neutral_pose[None], np.zeros((1, 3)), np.zeros((1, 3)))[0]
    pa, pb = s[8::4], s[9::4]
    np.testing.assert_allclose(pa * a.area_a - pb * a.area_b, static, rtol=1e-12)
    np.testing.assert_allclose(pa + pb, a.supply_pressure + a.return_pressure, rtol=1e-12)
    assert np.abs(plant.derivative(s, u)).max() < 1e-6  # it stays there
    assert a.area_a == pytest.approx(math.pi * 0.036**2 / 4) and a.area_b == pytest.approx(
        math.pi * (0.036**2 - 0.025**2) / 4)


def _blocked(p: Parameters) -> Plant:
    """Closed valves, no leakage, no friction: the legs are oil springs."""
    table = {"model": "hydraulic", "leakage": 0.0, "viscous_friction": 0.0, "coulomb_friction": 0.0}
    return Plant(p.replace(actuator=table))


def test_blocked_cylinders_ring_at_the_oil_spring_frequency():
    """Eigenfrequencies of the linearised plant with the valves shut against the hand formula:
    leg-space stiffness k_i = beta (A_a^2/V_a + A_b^2/V_b) and mass matrix M_q = A J^-1
    (f = A ddx at rest, A from the Pinocchio route, ddq = J ddx), omega^2 = eig(M_q^-1 K);
    one leg alone, omega_h^2 = k/m."""
    p = Parameters()
    plant = _blocked(p)
    a = plant.actuator
    s, u = plant.rest_state()
    s[6::4] = 0.0  # valves exactly shut
    u = np.zeros(3)
    from motionbase.kinematics import inverse_kinematics, task_jacobian

    x0 = p.neutral_pose
    q = inverse_kinematics(p, x0).q[0]
    va, vb = a.volumes(q)
    k = a.bulk_modulus * (a.area_a**2 / va + a.area_b**2 / vb)
    pin = MotionBaseModel(p)
    zero = np.zeros((1, 3))
    f0 = pin.inverse_dynamics(x0[None], zero, zero)[0]
    A = np.stack([pin.inverse_dynamics(x0[None], zero, np.eye(3)[j][None])[0] - f0 for j in range(3)], -1)
    Jinv = np.linalg.inv(task_jacobian(p, x0)[0])
    Mq = A @ Jinv
    np.testing.assert_allclose(Mq, Mq.T, rtol=1e-9, atol=1e-9 * np.abs(Mq).max())  # a mass matrix
    w_hand = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(Mq, np.diag(k))).real))
    sys = linearize(plant, s, u)
    ev = np.linalg.eigvals(sys.A)
    osc = np.sort(np.abs(ev.imag[(ev.imag > 1.0) & (np.abs(ev) < 300)]))  # not the valves' 448 rad/s
    # within 0.3 %: the linearised plant also has gravity's geometric stiffness (the static
    # forces change with the pose), which the oil-spring formula leaves out
    np.testing.assert_allclose(osc, w_hand, rtol=3e-3)
    # one leg on its own: the hand formula of Merritt (1967) with its own mass
    m = 250.0
    assert a.oil_spring_frequency(q[0], m) == pytest.approx(math.sqrt(k[0] / m), rel=1e-12)


def test_flow_continuity_on_a_blocked_cylinder():
    """Valves shut, no leakage: the oil in each chamber is conserved, dp = -beta dV / V, so
    p(t) = p(0) + beta ln(V(0) / V(t)) along a free oscillation."""
    p = Parameters()
    plant = _blocked(p)
    a = plant.actuator
    s, _ = plant.rest_state()
    s[6::4] = 0.0
    s[3] = 0.05  # a push upwards (5 cm/s): the oil springs ring
    from motionbase.kinematics import inverse_kinematics

    va0, vb0 = a.volumes(inverse_kinematics(p, s[:3]).q[0])
    pa0, pb0 = s[8::4].copy(), s[9::4].copy()
    u = np.zeros(3)
    for _ in range(60):  # 60 ms: a third of the slowest oil-spring period
        plant.step(s, u, 1e-3)
    va, vb = a.volumes(inverse_kinematics(p, s[:3]).q[0])
    assert np.abs(va - va0).max() > 1e-7  # it moved (tenths of a millimetre: the oil is stiff)
    np.testing.assert_allclose(s[8::4], pa0 + a.bulk_modulus * np.log(va0 / va), rtol=1e-7)
    np.testing.assert_allclose(s[9::4], pb0 + a.bulk_modulus * np.log(vb0 / vb), rtol=1e-7)


@pytest.mark.parametrize("actuator", ["ideal", "hydraulic", "electric"])
def test_linearize_matches_finite_differences_and_python_control(actuator):
    import control

    p = Parameters()
    plant = Plant(p, actuator)
    s, u = plant.rest_state([1.25, 0.1, -0.05])
    s[3:6] = [0.05, 0.1, -0.2]  # moving: an operating point that is not an equilibrium
    sys = linearize(plant, s, u)
    # plain forward differences at another step
    A_fd = np.empty_like(sys.A)
    f0 = plant.derivative(s, u)
    scale = np.where(np.arange(s.size) < 6, 1.0, np.abs(s) + 1.0)
    for j in range(s.size):
        h = 1e-7 * scale[j]
        sp = s.copy()
        sp[j] += h
        A_fd[:, j] = (plant.derivative(sp, u) - f0) / h
    big = np.abs(sys.A).max(axis=1, keepdims=True) + 1e-12
    assert np.abs((sys.A - A_fd) / big).max() < 1e-4
    lin = control.linearize(plant.to_control(), s, u)
    assert np.abs((lin.A - sys.A) / big).max() < 1e-3
    np.testing.assert_allclose(lin.B, sys.B, atol=1e-4 * np.abs(sys.B).max())
    assert list(sys.state_labels) == plant.state_names and list(sys.output_labels) == plant.output_names
    if actuator == "ideal":  # the input enters as A(x)^-1 exactly: ddx = A^-1 (f - f0)
        from motionbase import fast

        m = fast.build_model(p)
        cols = np.stack([fast.leg_forces_batch(m, s[None, :3], s[None, 3:6], np.eye(3)[j][None])[0]
                         - fast.leg_forces_batch(m, s[None, :3], s[None, 3:6])[0] for j in range(3)], -1)
        np.testing.assert_allclose(sys.B[3:6], np.linalg.inv(cols), rtol=1e-6)
    d = linearize(plant, s, u, dt=1e-3)
    assert d.dt == 1e-3


@pytest.mark.parametrize("actuator", ["ideal", "electric"])
def test_lqr_stabilises_the_nonlinear_plant(actuator):
    p = Parameters()
    plant = Plant(p, actuator)
    s0, u0 = plant.rest_state()
    K = lqr(plant, s0, u0)
    s = s0.copy()
    s[0] += 0.03
    s[1] += math.radians(4.0)
    s[2] -= math.radians(3.0)
    start = np.abs(s[:6] - s0[:6]).max()
    seen = []
    for k in range(8000):  # 8 s at 1 kHz
        plant.step(s, u0 - K @ (s - s0), 1e-3)
        if k % 2000 == 1999:
            seen.append(np.abs(s[:6] - s0[:6]).max())
    assert all(b < 0.2 * a for a, b in zip(seen, seen[1:], strict=False))  # keeps converging
    assert seen[-1] < 1e-5 * start


def test_computed_torque_beats_pid_with_the_same_gains(rph):
    p = Parameters()
    err = {}
    for payload in (0.0, 0.3):
        plant = Plant(p, "ideal", payload_error=payload)
        for name in ("pid", "ctc", "ctc-task"):
            res = track(plant, make_controller(name, p, plant), rph, settle=0.2)
            err[name, payload] = np.abs(res.error[:, 0]).max() / 0.4 + np.abs(res.error[:, 1:]).max() / 1.05
    assert err["pid", 0.0] > 10 * err["ctc", 0.0] and err["pid", 0.0] > 10 * err["ctc-task", 0.0]
    assert err["pid", 0.3] > 3 * err["ctc", 0.3] and err["pid", 0.3] > 3 * err["ctc-task", 0.3]


def test_hydraulic_force_loop_is_stable_with_five_hertz_of_bandwidth(rph):
    p = Parameters()
    plant = Plant(p, "hydraulic")
    for name in ("ctc", "ctc-task", "pid"):
        b = bandwidth(plant, make_controller(name, p, plant))
        assert b["stable"], name
        assert all(v is None or v >= 5.0 for v in b["bandwidth_hz"].values()), (name, b["bandwidth_hz"])
    res = track(plant, make_controller("ctc", p, plant), rph, settle=0.2)
    assert np.abs(res.error[:, 0]).max() < 2e-3 and np.abs(res.error[:, 1:]).max() < math.radians(0.1)


def test_a_users_own_controller_plugs_in(rph):
    class Hold:  # a crude PD on leg lengths around the static forces, written by a user
        rate = 500.0

        def __init__(self, plant):
            self.q0 = None
            self.f0 = plant.static_forces(rph.x[0])

        def update(self, t, m, r: Reference):
            if self.q0 is None:
                self.q0 = m.q.copy()
            return self.f0 + 4e5 * (self.q0 - m.q) - 2e4 * m.dq

    p = Parameters()
    plant = Plant(p, "ideal")
    res = track(plant, Hold(plant), manoeuvre("heave", heave_range=(1.0, 1.0001)), settle=0.0)
    assert res.t[1] - res.t[0] == pytest.approx(1 / 500) and np.abs(res.x[:, 0] - 1.0).max() < 5e-3


def test_sensor_noise_and_quantisation():
    p = Parameters()
    plant = Plant(p, "ideal")
    s, _ = plant.rest_state()
    sensor = Sensor(noise=10e-6, resolution=1e-6, seed=3)
    q = np.array([sensor.measure(plant, s, 1e-3).q.copy() for _ in range(4000)])  # one object, refilled
    exact = plant.measure(s).q
    assert np.allclose(q / 1e-6, np.round(q / 1e-6), atol=1e-6)
    assert np.std(q - exact, axis=0) == pytest.approx([1e-5] * 3, rel=0.1)


def test_track_command_writes_the_table_and_the_report(tmp_path, capsys):
    out = tmp_path / "track.csv"
    report = tmp_path / "report"
    assert main(["track", "--manoeuvre", "rph", "--samples", "61", "--actuator", "hydraulic", "--controller",
                 "ctc", "--noise", "--output", str(out), "--report", str(report)]) == 0
    from motionbase.tables import read_csv_columns

    cols = read_csv_columns(out)
    for name in ("t", "h_ref", "phi_ref", "psi_ref", "h", "phi", "psi", "dh", "dphi", "dpsi", "ddh", "ddphi",
                 "ddpsi", "q1", "q2", "q3", "f1", "f2", "f3", "xv1", "pa1", "pb3", "u1"):
        assert name in cols, name
    m = json.loads((report / "metrics.json").read_text())
    assert m["closed_loop"]["stable"] and set(m["error"]) == {"heave", "roll", "pitch"}
    assert m["peak_pressure_Pa"]["a"] < 21e6 * 1.01
    assert sorted(f.name for f in report.glob("*.png")) == ["actuators.png", "bode.png", "tracking.png"]
    assert "max error heave" in capsys.readouterr().out


BAD = [
    (["--controller", "lqg"], "--controller"),
    (["--actuator", "pneumatic"], "--actuator"),
    (["--rate", "-5"], "--rate"),
    (["--bandwidth-hz", "0"], "--bandwidth-hz"),
    (["--zeta", "-1"], "--zeta"),
    (["--payload-error", "-2"], "--payload-error"),
]


@pytest.mark.parametrize(("extra", "key"), BAD)
def test_bad_track_options_exit_2(tmp_path, capsys, extra, key):
    assert main(["track", "--manoeuvre", "heave", "--output", str(tmp_path / "o.csv"), *extra]) == 2
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1


@pytest.mark.parametrize(("table", "key"), [
    ('model = "hydraulic"\nbore = -0.03\n', "actuator.bore"),
    ('model = "hydraulic"\nrod = 0.05\n', "actuator.rod"),
    ('model = "hydraulic"\nsupply_pressure = 1e5\n', "actuator.supply_pressure"),
    ('model = "electric"\nefficiency = 1.5\n', "actuator.efficiency"),
    ('model = "electric"\nlead = 0.0\n', "actuator.lead"),
    ('model = "hydraulic"\nbogus = 1.0\n', "actuator.bogus"),
    ('model = "steam"\n', "actuator.model"),
])
def test_impossible_actuator_parameters_exit_2_naming_the_key(tmp_path, capsys, table, key):
    f = tmp_path / "p.toml"
    f.write_text("[actuator]\n" + table)
    argv = ["track", "--manoeuvre", "heave", "--params", str(f), "--output", str(tmp_path / "o.csv")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1


def test_actuator_defaults_reach_the_papers_peak():
    a = HydraulicActuator()
    assert a.supply_pressure * a.area_a > 1.1 * 10_682  # stall push above the RPH peak
    with pytest.raises(ActuatorError, match="actuator.stroke"):
        HydraulicActuator(stroke=-1.0)


def test_bandwidth_reports_the_resonance_a_high_force_gain_makes_and_the_plant_shows_it():
    """A -3 dB bandwidth alone hides a resonance: with ``force_gain=3`` the linear model's heave gain
    peaks above +10 dB (``peak_db``, ``peak_hz``). The nonlinear closed loop (valve, chambers, friction;
    ``track``) driven by a 20 um heave sine at that frequency amplifies it (more than +6 dB), where the
    default gain attenuates it (below 0 dB)."""
    from motionbase.trajectory import Trajectory

    p = Parameters()
    plant = Plant(p, "hydraulic")
    b = bandwidth(plant, make_controller("ctc", p, plant, force_gain=3.0))
    fr = b["peak_hz"]["heave"]
    assert b["stable"] and b["peak_db"]["heave"] > 10.0 and 40.0 < fr < 200.0
    assert bandwidth(plant, make_controller("ctc", p, plant))["peak_db"]["heave"] < 3.0
    x0 = np.asarray(p.neutral_pose, float)
    a, w = 2e-5, 2 * math.pi * fr
    t = np.arange(0.0, 0.5, 1e-3)
    X, DX, DDX = np.tile(x0, (t.size, 1)), np.zeros((t.size, 3)), np.zeros((t.size, 3))
    X[:, 0] += a * np.sin(w * t)
    DX[:, 0], DDX[:, 0] = a * w * np.cos(w * t), -a * w * w * np.sin(w * t)

    def simulated_db(gain):
        res = track(plant, make_controller("ctc", p, plant, force_gain=gain), Trajectory(t, X, DX, DDX),
                    settle=0.2)
        sel = res.t > res.t[-1] - 0.25      # after the start-up transient
        tt = res.t[sel]
        M = np.stack([np.sin(w * tt), np.cos(w * tt), np.ones(tt.size), tt], 1)
        c, *_ = np.linalg.lstsq(M, res.x[sel, 0] - x0[0], rcond=None)
        return 20 * math.log10(math.hypot(c[0], c[1]) / a)

    assert simulated_db(3.0) > 6.0 and simulated_db(1.0) < 0.0


def test_an_unstable_loop_is_said_in_the_users_terms(tmp_path, capsys):
    """--rate 20 with a 4 Hz bandwidth: exit 2, one line, what to change, and no solver internals (it used
    to end on the forward kinematics' NaN legs)."""
    from motionbase.cli import main

    assert main(["track", "--manoeuvre", "rph", "--rate", "20", "--output", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "went unstable" in err and "at least 80 Hz" in err
    assert "nan" not in err.lower() and "converge" not in err and not (tmp_path / "t.csv").exists()
