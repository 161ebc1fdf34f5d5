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
from motionbase.control.linear import bandwidth, linearize, linearize_plant, lqr, lqr_plant
from motionbase.control.simulate import track
from motionbase.params import Parameters
from motionbase.trajectory import Trajectory, manoeuvre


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
    sys = linearize_plant(plant, s, u)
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
    sys = linearize_plant(plant, s, u)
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
    d = linearize_plant(plant, s, u, dt=1e-3)
    assert d.dt == 1e-3


@pytest.mark.parametrize("actuator", ["ideal", "electric"])
def test_lqr_stabilises_the_nonlinear_plant(actuator):
    p = Parameters()
    plant = Plant(p, actuator)
    s0, u0 = plant.rest_state()
    K, _, _ = lqr_plant(plant, s0, u0)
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


# ---------------------------------------------------------------------------
# a reference that does not start at rest
# ---------------------------------------------------------------------------
TEN_DEG = math.radians(10.0)


def roll_reference(x0, kind, t, axis=1, amp=TEN_DEG, hz=1.0):
    """The analytic reference about ``x0`` on ``axis``: ``sine``, ``amp sin(w t)`` (full rate at t = 0,
    no acceleration), or ``1-cos``, ``amp (1 - cos w t)`` (at rest, full acceleration at t = 0), with
    exact rates and accelerations: pose, rate, acceleration (N, n)."""
    w = 2 * math.pi * hz
    c, sn = np.cos(w * t), np.sin(w * t)
    shape = {"sine": (sn, w * c, -w * w * sn), "1-cos": (1 - c, w * sn, w * w * c)}[kind]
    n = np.size(x0)
    out = [np.tile(np.asarray(x0, float), (t.size, 1)), np.zeros((t.size, n)), np.zeros((t.size, n))]
    for o, v in zip(out, shape, strict=True):
        o[:, axis] += amp * v
    return out


def errors_against_the_analytic_reference(plant, controller, x0, kind, settle, axis=1, duration=2.5):
    """Run ``controller`` along :func:`roll_reference` sampled at 1 kHz; the error of the motion against
    the analytic reference at the run's instants (not the loop's interpolation of it), from the
    reference's first sample on: ``(peak (n,), after the first second (n,))``."""
    t = np.arange(0.0, duration + 1e-9, 1e-3)
    res = track(plant, controller, Trajectory(t, *roll_reference(x0, kind, t, axis)), settle=settle)
    assert res.lead_in == round(settle * 1000) and res.t[res.given][0] == pytest.approx(0.0, abs=1e-9)
    tt = res.t[res.given]
    err = np.abs(roll_reference(x0, kind, tt, axis)[0] - res.x[res.given])
    return err.max(axis=0), err[tt >= 1.0].max(axis=0)


@pytest.mark.parametrize("settle", [0.2, 0.0])
@pytest.mark.parametrize("kind", ["sine", "1-cos"])
def test_computed_torque_tracks_a_reference_that_does_not_start_at_rest(kind, settle):
    """A 1 Hz, 10 deg roll sine starting at full rate (1.1 rad/s) and a (1 - cos) starting at rest with
    6.9 rad/s^2: ideal legs, 1 kHz, error against the analytic reference. After the first second at most
    1e-4 m and 1e-4 rad (measured 4.6e-6 m, 4.0e-5 rad: the command held over a period); the peak over the
    run below 2e-4 (measured 1.1e-4 rad on the sine with the 0.2 s lead-in, 4.1e-5 otherwise). It used
    to settle at rest on the first sample's rate and acceleration and keep the offset that made (-8.6 /
    +3.7 / +3.7 kN): 1.2e-2 m and 9.6e-3 rad after a second on the sine, 1.6 mm on the (1 - cos)."""
    p = Parameters()
    x0 = np.asarray(p.neutral_pose, float)
    plant = Plant(p, "ideal")
    ctc = make_controller("ctc", p, plant)
    peak, late = errors_against_the_analytic_reference(plant, ctc, x0, kind, settle)
    assert late.max() < 1e-4, late
    assert peak.max() < 2e-4, peak
    _, pid = errors_against_the_analytic_reference(plant, make_controller("pid", p, plant), x0, kind, settle)
    assert pid.max() > 50 * late.max()  # PID beside it: 6e-4..1.2e-3 m, 5.8e-3..8.4e-3 rad


@pytest.mark.parametrize("settle", [0.2, 0.0])
@pytest.mark.parametrize("kind", ["sine", "1-cos"])
def test_computed_torque_with_a_heavier_platform_from_a_moving_start(kind, settle):
    """The same with the platform 30 % heavier than the controller's model: after the first second at
    most 1e-3 m and 5e-3 rad (measured 1.9e-4..6.6e-4 m, 4.0e-3..4.1e-3 rad; the 6.6e-4 m is the (1 -
    cos) closing at once on its 6.9 rad/s^2, whose offset keeps 30 % of that inertial force), below
    half of PID's roll error (1.2e-2..1.5e-2 rad)."""
    p = Parameters()
    x0 = np.asarray(p.neutral_pose, float)
    plant = Plant(p, "ideal", payload_error=0.3)
    _, late = errors_against_the_analytic_reference(plant, make_controller("ctc", p, plant), x0, kind, settle)
    assert late[0] < 1e-3 and late[1:].max() < 5e-3, late
    _, pid = errors_against_the_analytic_reference(plant, make_controller("pid", p, plant), x0, kind, settle)
    assert late[1] < 0.5 * pid[1], (late, pid)


def test_the_settle_is_a_smooth_lead_in_from_rest_and_a_hold_for_a_reference_at_rest(rph):
    """``settle > 0``: the reference the controller follows leaves the first pose at rest and joins the
    trajectory with its rate and acceleration (pose, rate and acceleration continuous: each is the
    derivative of the one before, to the differences' accuracy); from a trajectory at rest it is a hold
    at the first pose, as it always was."""
    p = Parameters()
    x0 = np.asarray(p.neutral_pose, float)
    plant = Plant(p, "ideal")
    t = np.arange(0.0, 0.5 + 1e-9, 1e-3)
    res = track(plant, make_controller("ctc", p, plant), Trajectory(t, *roll_reference(x0, "sine", t)),
                settle=0.2)
    n = res.lead_in
    np.testing.assert_allclose(res.x_ref[0], x0, atol=1e-15)
    assert not res.dx_ref[0].any() and not res.ddx_ref[0].any()
    # central differences: h^2/6 of the jerk (1.6e-4 rad/s measured) and, where the lead-in's jerk meets
    # the sine's (continuous to the acceleration, not beyond), h/2 of that jump (0.23 rad/s^2); a jump in
    # the rate (1.1 rad/s) or the acceleration (6.9 rad/s^2 of the 1 - cos) would show as 0.55 or 3.4
    h = 1e-3
    np.testing.assert_allclose(np.gradient(res.x_ref, h, axis=0)[1:-1], res.dx_ref[1:-1], atol=3e-4)
    np.testing.assert_allclose(np.gradient(res.dx_ref, h, axis=0)[1:-1], res.ddx_ref[1:-1], atol=0.5)
    # it backs off by 0.198 v settle first
    assert res.x_ref[:n, 1].min() == pytest.approx(-0.198 * TEN_DEG * 2 * math.pi * 0.2, rel=0.01)
    held = track(plant, make_controller("ctc", p, plant), rph, settle=0.2)
    assert held.lead_in == 200
    assert (held.x_ref[:200] == rph.x[0]).all()
    assert not held.dx_ref[:200].any() and not held.ddx_ref[:200].any()


@pytest.mark.parametrize(("actuator", "payload"), [("ideal", 0.3), ("electric", 0.0), ("hydraulic", 0.0),
                                                   ("hydraulic", 0.3)])
def test_a_moving_start_state_accelerates_the_true_platform_as_the_reference(actuator, payload):
    """``state_on(x, dx, ddx)``: the plant's own right-hand side there gives the rate ``dx`` and the
    acceleration ``ddx``, the actuators' states are steady (chamber pressures, spool, motor torque), and
    the forces applied are the NOC inverse dynamics of the (heavier) platform for that motion."""
    p = Parameters()
    plant = Plant(p, actuator, payload_error=payload)
    x = np.asarray(p.neutral_pose, float)
    dx, ddx = np.array([0.05, 1.1, -0.2]), np.array([0.5, 6.9, -1.0])
    s, u = plant.state_on(x, dx, ddx)
    ds = plant.derivative(s, u)
    np.testing.assert_allclose(ds[:3], dx, rtol=0, atol=0)
    np.testing.assert_allclose(ds[3:6], ddx, atol=1e-12)
    if actuator == "hydraulic":
        assert np.abs(ds[6::4]).max() == 0 and np.abs(ds[7::4]).max() < 1e-9        # the spool holds
        assert np.abs(ds[8:]).max() < 1e-3                                       # Pa/s: the pressures too
    elif actuator == "electric":
        assert np.abs(ds[6:]).max() < 1e-9
    want = noc.leg_forces(plant.true_params, x[None], dx[None], ddx[None])[0]
    np.testing.assert_allclose(plant.forces(s, u), want, rtol=1e-9)
    s0, u0 = plant.state_on(x)
    r0, ur0 = plant.rest_state(x)
    assert (s0 == r0).all() and (u0 == ur0).all()
    if actuator == "electric":  # beyond the motor: said, not returned
        with pytest.raises(ActuatorError, match="actuator.torque_max"):
            plant.state_on(x, dx, 3 * ddx)


# ---------------------------------------------------------------------------
# python-control
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("actuator", "names", "unit"), [
    ("ideal", ["f1_N", "f2_N", "f3_N"], "N"),
    ("electric", ["tau1_Nm", "tau2_Nm", "tau3_Nm"], "N m"),
    ("hydraulic", ["xv1_cmd", "xv2_cmd", "xv3_cmd"], "valve command, -1..1"),
])
def test_python_control_inputs_are_named_by_leg_with_their_unit(actuator, names, unit):
    """The inputs carry the leg and the unit (python-control refuses a '.' and reads ``name[i]`` as a
    vector's element, so the unit is a suffix), in the nonlinear, discrete and linear systems alike, and
    no input shares a name with an output or a state (python-control's ``interconnect`` joins equal
    names: the ideal plant's commanded ``f1_N`` is not its applied ``f1``)."""
    plant = Plant(Parameters(), actuator)
    s0, u0 = plant.rest_state()
    assert plant.input_names == names and plant.input_units == [unit] * 3
    for sys in (plant.to_control(), plant.to_control(dt=1e-3), linearize_plant(plant, s0, u0)):
        assert list(sys.input_labels) == names
        assert sys.find_input(names[1]) == 1 and sys.find_output("f2") == plant.output_names.index("f2")
    assert not set(names) & (set(plant.output_names) | set(plant.state_names))


@pytest.mark.parametrize("actuator", ["ideal", "electric", "hydraulic"])
def test_lqr_plant_returns_what_control_lqr_returns(actuator):
    """``lqr_plant`` is ``control.lqr`` on the plant's ``A, B``: the same ``K, S, E`` (``E`` the
    eigenvalues of ``A - B K``); the old ``lqr`` (``K`` only) and ``linearize`` still work and warn."""
    import control

    plant = Plant(Parameters(), actuator)
    s0, u0 = plant.rest_state()
    n, m = plant.n_states, plant.n_legs
    rng = np.random.default_rng(7)
    Q = np.diag(np.r_[rng.uniform(0.5, 2.0, 3), rng.uniform(0.05, 0.2, 3), np.full(n - 6, 1e-9)])
    R = np.eye(m) * {"ideal": 1e-8, "hydraulic": 1e-3, "electric": 1e-5}[actuator]
    K, S, E = lqr_plant(plant, s0, u0, Q, R)
    sys = linearize_plant(plant, s0, u0)
    K2, S2, E2 = control.lqr(sys.A, sys.B, Q, R)
    assert K.shape == (m, n) and S.shape == (n, n) and E.shape == (n,)
    np.testing.assert_allclose(K, K2, rtol=1e-9, atol=1e-12 * np.abs(K2).max())
    np.testing.assert_allclose(S, S2, rtol=1e-9, atol=1e-12 * np.abs(S2).max())
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(E2), rtol=1e-9)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(sys.A - sys.B @ K)), np.sort_complex(E),
                               rtol=1e-6)
    assert (E.real < 0).all()
    with pytest.warns(DeprecationWarning, match="lqr_plant"):
        K_old = lqr(plant, s0, u0, Q, R)
    np.testing.assert_allclose(K_old, K, rtol=1e-12)
    with pytest.warns(DeprecationWarning, match="linearize_plant"):
        old = linearize(plant, s0, u0)
    np.testing.assert_allclose(old.A, sys.A, rtol=1e-12)


def test_python_control_simulations_agree_continuous_and_discrete():
    """``to_control()`` (python-control's ``solve_ivp``) and ``to_control(dt)`` (the loop's held command
    and RK4 substeps) give the same motion for a held force, and the continuous run is cheap (0.5 s of
    ``input_output_response``: 0.02 s measured once the kernels are compiled; the user's 13.4 s was the
    kernels' first compilation)."""
    import control

    plant = Plant(Parameters(), "ideal")
    s0, u0 = plant.rest_state()
    T = np.arange(0.0, 0.3 + 1e-9, 1e-3)
    U = np.tile((u0 + np.array([300.0, -150.0, 80.0]))[:, None], (1, T.size))
    cont = control.input_output_response(plant.to_control(), T, U, X0=s0,
                                         solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})
    disc = control.input_output_response(plant.to_control(dt=1e-3), T, U, X0=s0)
    moved = np.abs(cont.states[:3, -1] - s0[:3]).max()
    assert moved > 1e-3
    np.testing.assert_allclose(disc.states, cont.states, atol=1e-7 * moved)
    np.testing.assert_allclose(disc.outputs, cont.outputs, rtol=1e-6, atol=1e-6)
    s = s0.copy()
    for _ in range(T.size - 1):
        plant.step(s, U[:, 0], 1e-3)
    np.testing.assert_allclose(disc.states[:, -1], s, rtol=1e-13, atol=1e-15)


def test_the_ideal_plant_of_cranks_is_commanded_in_motor_torques():
    """On the rotary hexapod the ideal plant's inputs are the cranks' motor torques, named and in the unit
    its actuator part gives (``tau1_Nm``, N m), in python-control's systems too; its applied torques are
    the outputs ``f1 ..`` as on every machine."""
    from pathlib import Path

    from motionbase.machines import load_machine_params

    rotary = Path(__file__).resolve().parents[1] / "examples" / "rotary.toml"
    plant = Plant(load_machine_params(rotary), "ideal")
    names = [f"tau{i}_Nm" for i in range(1, 7)]
    assert plant.input_names == names and plant.input_units == ["N m"] * 6
    sys = plant.to_control()
    assert list(sys.input_labels) == names and sys.find_output("f3") == plant.output_names.index("f3")
    assert not set(names) & (set(plant.output_names) | set(plant.state_names))
