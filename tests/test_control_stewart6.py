"""The closed loop on the Stewart platform: the plant's motion is the one the 13-body NumPy dynamics and
Pinocchio's closed chain need for the applied forces, an unactuated-but-for-constant-forces plant
conserves energy computed body by body, the compiled kinematics of the loop (leg rates, bias, Jacobian,
forward kinematics) agree with the NumPy inverse kinematics, computed torque tracks a six-axis motion,
and ``motionbase track`` takes a Stewart file with its DOF names."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from motionbase.cli import main
from motionbase.control import Plant
from motionbase.control.controllers import Sensor, leg_masses, make_controller
from motionbase.control.linear import bandwidth
from motionbase.control.simulate import track
from motionbase.machines import dynamics
from motionbase.machines.stewart6 import kinematics as k6
from motionbase.machines.stewart6.params import DOF_NAMES, load_stewart
from motionbase.machines.stewart6.urdf import pinocchio_leg_forces
from motionbase.trajectory import Trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def sp():
    return load_stewart(EXAMPLES / "stewart.toml")


def six_axis_motion(sp, duration=1.5, n=301):
    """``A (1 - cos w t)^2`` on all six axes about neutral, from rest with no acceleration (the loop
    closes bumplessly on a machine at rest), exact rates and accelerations, inside the workspace."""
    t = np.linspace(0.0, duration, n)
    amp = np.array([0.008, 0.006, 0.005, math.radians(0.8), math.radians(0.6), math.radians(0.8)])
    w = 2 * np.pi * np.array([0.7, 0.9, 1.1, 0.8, 1.0, 0.6])
    c, dc, ddc = 1 - np.cos(w * t[:, None]), w * np.sin(w * t[:, None]), w**2 * np.cos(w * t[:, None])
    return Trajectory(t, sp.neutral_pose + amp * c**2, 2 * amp * c * dc, 2 * amp * (dc**2 + c * ddc))


def energy(sp, x, dx, u):
    """Kinetic + gravitational energy of the 13 bodies (NumPy, body by body) minus the work potential
    of the constant leg forces ``u``: conserved when nothing else acts."""
    b = k6.body_motion(sp, x, dx, np.zeros(6))
    g = np.asarray(sp.shared.gravity_vector, float)
    e = 0.0
    for v, w, R, c, m, inertia in zip(b["v"], b["w"], b["R"], b["c"], b["m"], b["I"], strict=True):
        inertia_w = R @ np.asarray(inertia, float) @ R.T
        e += 0.5 * m * v @ v + 0.5 * w @ inertia_w @ w - m * g @ c
    return e - u @ k6.inverse_kinematics(sp, x)["q"]


def test_compiled_loop_kinematics_agree_with_the_numpy_inverse_kinematics(sp):
    rng = np.random.default_rng(3)
    th = dynamics.kernel_for(sp).theta
    work = np.zeros(dynamics.WORK_SIZE)
    for _ in range(50):
        x = sp.neutral_pose + rng.uniform(-1, 1, 6) * [0.05, 0.05, 0.04, 0.08, 0.08, 0.08]
        dx = rng.normal(0, 0.3, 6)
        q, dq, bias, J = np.zeros(6), np.zeros(6), np.zeros(6), np.zeros((6, 6))
        dynamics.legs(dynamics.STEWART6, th, x, dx, q, dq, bias, J, work)
        ref = k6.inverse_kinematics(sp, x, dx, np.zeros(6))
        np.testing.assert_allclose(q, ref["q"], atol=1e-13)
        np.testing.assert_allclose(dq, ref["dq"], atol=1e-12)
        np.testing.assert_allclose(bias, ref["ddq"], atol=1e-11)
        np.testing.assert_allclose(J, k6.jacobian(sp, x), atol=1e-12)
        # forward kinematics of the loop's estimator, from neutral
        xe, dxe = sp.neutral_pose.copy(), np.zeros(6)
        it = dynamics.fk(dynamics.STEWART6, th, ref["q"], ref["dq"], xe, dxe, np.zeros((6, 6)), work,
                         1e-12, 30)
        assert it >= 0
        np.testing.assert_allclose(xe, x, atol=1e-12)
        np.testing.assert_allclose(dxe, dx, atol=1e-11)


def test_forward_kinematics_of_unreachable_legs_says_so(sp):
    th = dynamics.kernel_for(sp).theta
    x, dx = sp.neutral_pose.copy(), np.zeros(6)
    q = np.full(6, 50.0)  # legs 50 m long cannot meet a 0.8 m platform
    q[0] = 0.1
    it = dynamics.fk(dynamics.STEWART6, th, q, np.zeros(6), x, dx, np.zeros((6, 6)),
                     np.zeros(dynamics.WORK_SIZE), 1e-12, 30)
    assert it < 0
    nan = np.full(6, np.nan)
    x = sp.neutral_pose.copy()
    assert dynamics.fk(dynamics.STEWART6, th, nan, nan, x, dx, np.zeros((6, 6)),
                       np.zeros(dynamics.WORK_SIZE), 1e-12, 30) < 0


@pytest.mark.parametrize(("actuator", "controller", "payload"), [
    ("ideal", "ctc", 0.0), ("electric", "pid", 0.0), ("hydraulic", "ctc-task", 0.3),
])
def test_applied_forces_are_the_inverse_dynamics_of_the_actual_motion(sp, actuator, controller, payload):
    """The plant's ``ddx = A^-1 (f - f0)``: the forces it applied are what the 13-body NumPy dynamics and
    Pinocchio's closed chain need for the motion that happened (of the heavier platform)."""
    plant = Plant(sp, actuator, payload_error=payload)
    res = track(plant, make_controller(controller, sp, plant), six_axis_motion(sp), sensor=Sensor.realistic(),
                settle=0.1)
    sel = slice(None, None, 41)
    x, dx, ddx, f = res.x[sel], res.dx[sel], res.ddx[sel], res.f[sel]
    truth = plant.true_params
    assert truth.shared.platform_mass == pytest.approx(sp.shared.platform_mass * (1 + payload))
    peak = np.abs(f).max()
    numpy = np.array([k6.leg_forces(truth, *row) for row in zip(x, dx, ddx, strict=True)])
    pin = np.array([pinocchio_leg_forces(truth, *row)[0] for row in zip(x, dx, ddx, strict=True)])
    np.testing.assert_allclose(numpy, f, atol=1e-6 * peak)
    np.testing.assert_allclose(pin, f, atol=1e-6 * peak)
    if payload:
        nominal = np.array([k6.leg_forces(sp, *row) for row in zip(x, dx, ddx, strict=True)])
        assert np.abs(nominal - f).max() > 1e-2 * peak


def test_constant_leg_forces_conserve_energy(sp):
    """Ideal legs pushing with constant forces: kinetic + potential energy (13 bodies, NumPy) minus the
    forces' work ``u . q`` stays constant while the platform moves on its own."""
    plant = Plant(sp, "ideal")
    s, u = plant.rest_state()
    s[6:12] = [0.05, -0.04, 0.03, 0.1, -0.08, 0.12]  # push it off, every axis
    e0 = energy(sp, s[:6], s[6:12], u)
    ke0 = energy(sp, s[:6], s[6:12], u) - energy(sp, s[:6], np.zeros(6), u)
    drift, moved = 0.0, 0.0
    for _ in range(400):
        plant.step(s, u, 1e-3)
        drift = max(drift, abs(energy(sp, s[:6], s[6:12], u) - e0))
        moved = max(moved, np.abs(s[:6] - sp.neutral_pose).max())
    assert moved > 5e-3                       # it did move
    assert ke0 > 1.0
    assert drift < 1e-8 * ke0, (drift, ke0)


def test_computed_torque_tracks_six_axes_and_beats_pid(sp):
    """With the model exact, what is left of computed torque's error is the command held over each
    period: it shrinks with the period (4x faster: 3-5x smaller), and PID's is over 30x larger."""
    traj = six_axis_motion(sp)
    plant = Plant(sp, "ideal")
    err = {}
    for name, rate in (("pid", 1000.0), ("ctc", 1000.0), ("ctc-task", 1000.0), ("ctc", 4000.0)):
        res = track(plant, make_controller(name, sp, plant, rate=rate), traj, settle=0.1)
        err[name, rate] = np.abs(res.error).max(axis=0) / [0.008, 0.006, 0.005, 0.014, 0.010, 0.014]
    ctc, fine = err["ctc", 1000.0].max(), err["ctc", 4000.0].max()
    assert ctc < 5e-3 and err["ctc-task", 1000.0].max() < 5e-3
    assert 3.0 < ctc / fine < 5.0, ctc / fine
    assert err["pid", 1000.0].max() > 30 * ctc


def test_leg_masses_are_the_joint_space_mass_matrix_by_finite_differences(sp):
    """``diag(A J^-1)`` against the NumPy 13-body forces differenced in leg acceleration at rest."""
    x0 = sp.neutral_pose
    J = k6.jacobian(sp, x0)
    f0 = k6.leg_forces(sp, x0, np.zeros(6), np.zeros(6))
    ref = np.empty(6)
    for i in range(6):
        ddq = np.zeros(6)
        ddq[i] = 1.0
        ref[i] = (k6.leg_forces(sp, x0, np.zeros(6), np.linalg.solve(J, ddq)) - f0)[i]
    np.testing.assert_allclose(leg_masses(sp), ref, rtol=1e-9)


def test_hydraulic_closed_loop_is_stable_on_every_axis(sp):
    plant = Plant(sp, "hydraulic")
    bode = bandwidth(plant, make_controller("ctc", sp, plant), frequencies=np.logspace(-1, 2, 40))
    assert bode["stable"]
    assert set(bode["bandwidth_hz"]) == set(DOF_NAMES)


def test_track_command_takes_a_stewart_file(tmp_path, capsys):
    out, report = tmp_path / "track.csv", tmp_path / "report"
    assert main(["track", "--params", str(EXAMPLES / "stewart.toml"), "--manoeuvre", "roll", "--samples",
                 "61", "--actuator", "electric", "--controller", "ctc", "--output", str(out), "--report",
                 str(report)]) == 0
    from motionbase.tables import read_csv_columns

    cols = read_csv_columns(out)
    for name in ("t", *(f"{a}_ref" for a in DOF_NAMES), *DOF_NAMES, *(f"d{a}" for a in DOF_NAMES),
                 *(f"dd{a}" for a in DOF_NAMES), *(f"q{i}" for i in range(1, 7)),
                 *(f"f{i}" for i in range(1, 7)), "tau6", "u6"):
        assert name in cols, name
    assert "h" not in cols and "q7" not in cols
    # the table's leg lengths are the NumPy inverse kinematics of its poses
    sp = load_stewart(EXAMPLES / "stewart.toml")
    x = np.stack([cols[a] for a in DOF_NAMES], 1)
    np.testing.assert_allclose(np.stack([cols[f"q{i}"] for i in range(1, 7)], 1),
                               [k6.inverse_kinematics(sp, row)["q"] for row in x], atol=1e-12)
    m = json.loads((report / "metrics.json").read_text())
    assert m["machine"] == "stewart6" and m["closed_loop"]["stable"]
    assert set(m["error"]) == set(DOF_NAMES) and m["error"]["surge"]["unit"] == "m"
    assert len(m["peak_torque_Nm"]) == 6
    said = capsys.readouterr().out
    assert "max error surge" in said and "yaw" in said


def test_track_refuses_a_three_axis_trajectory_for_a_stewart_file(tmp_path, capsys):
    bad = tmp_path / "rph.csv"
    bad.write_text("t,h,phi,psi\n0,1,0,0\n1,1,0,0\n")
    assert main(["track", "--params", str(EXAMPLES / "stewart.toml"), "--trajectory", str(bad), "--output",
                 str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "surge" in err[0]
    assert not (tmp_path / "o.csv").exists()


# ---------------------------------------------------------------------------
# a reference that does not start at rest
# ---------------------------------------------------------------------------
TEN_DEG = math.radians(10.0)
ROLL = DOF_NAMES.index("roll")


def roll_reference(x0, kind, t, amp=TEN_DEG, hz=1.0):
    """The analytic roll reference about ``x0``: ``sine`` (full rate, 1.1 rad/s, at t = 0) or ``1-cos``
    (at rest, 6.9 rad/s^2 at t = 0), exact rates and accelerations."""
    w = 2 * math.pi * hz
    c, sn = np.cos(w * t), np.sin(w * t)
    shape = {"sine": (sn, w * c, -w * w * sn), "1-cos": (1 - c, w * sn, w * w * c)}[kind]
    out = [np.tile(np.asarray(x0, float), (t.size, 1)), np.zeros((t.size, 6)), np.zeros((t.size, 6))]
    for o, v in zip(out, shape, strict=True):
        o[:, ROLL] += amp * v
    return out


def roll_errors(plant, controller, x0, kind, settle, duration=2.5):
    """Error of the run against the analytic reference at its instants, from the reference's first sample
    on: ``(peak (6,), after the first second (6,))``."""
    t = np.arange(0.0, duration + 1e-9, 1e-3)
    res = track(plant, controller, Trajectory(t, *roll_reference(x0, kind, t)), settle=settle)
    tt = res.t[res.given]
    assert tt[0] == pytest.approx(0.0, abs=1e-9) and res.lead_in == round(1000 * settle)
    err = np.abs(roll_reference(x0, kind, tt)[0] - res.x[res.given])
    return err.max(axis=0), err[tt >= 1.0].max(axis=0)


@pytest.mark.parametrize("settle", [0.2, 0.0])
@pytest.mark.parametrize("kind", ["sine", "1-cos"])
def test_computed_torque_tracks_a_roll_that_does_not_start_at_rest(sp, kind, settle):
    """The paper's machine's test on six legs: a 10 deg, 1 Hz roll starting at full rate or at full
    acceleration, ideal legs, 1 kHz, against the analytic reference. After the first second at most 1e-4
    m and rad (measured 5.1e-6..5.9e-6 m, 3.9e-5..4.0e-5 rad); the peak below 2e-4 (1.1e-4 rad, the sine's
    0.2 s lead-in); PID beside it over 50x worse (3.8e-3..4.0e-3 m, 1.0e-2..1.4e-2 rad)."""
    x0 = np.asarray(sp.neutral_pose, float)
    plant = Plant(sp, "ideal")
    peak, late = roll_errors(plant, make_controller("ctc", sp, plant), x0, kind, settle)
    assert late.max() < 1e-4, late
    assert peak.max() < 2e-4, peak
    _, pid = roll_errors(plant, make_controller("pid", sp, plant), x0, kind, settle)
    assert pid.max() > 50 * late.max()


@pytest.mark.parametrize("settle", [0.2, 0.0])
@pytest.mark.parametrize("kind", ["sine", "1-cos"])
def test_computed_torque_with_a_heavier_platform_from_a_moving_roll(sp, kind, settle):
    """30 % heavier platform than the model: after the first second at most 1.5e-3 m and 5e-3 rad
    (measured 1.9e-4..8.9e-4 m, 3.5e-3..3.9e-3 rad), below half of PID's roll error (1.8e-2..2.3e-2)."""
    x0 = np.asarray(sp.neutral_pose, float)
    plant = Plant(sp, "ideal", payload_error=0.3)
    _, late = roll_errors(plant, make_controller("ctc", sp, plant), x0, kind, settle)
    assert late[:3].max() < 1.5e-3 and late[3:].max() < 5e-3, late
    _, pid = roll_errors(plant, make_controller("pid", sp, plant), x0, kind, settle)
    assert late[ROLL] < 0.5 * pid[ROLL], (late, pid)


def test_a_moving_start_state_on_six_hydraulic_legs(sp):
    """``state_on``: the plant's own right-hand side gives the reference's rate and acceleration with the
    spools and chamber pressures steady, and the applied forces are the 13-body NumPy dynamics'."""
    plant = Plant(sp, "hydraulic", payload_error=0.3)
    x = np.asarray(sp.neutral_pose, float)
    dx = np.array([0.02, -0.03, 0.05, 1.1, -0.2, 0.1])
    ddx = np.array([0.3, 0.1, -0.5, 6.9, 1.0, -0.5])
    s, u = plant.state_on(x, dx, ddx)
    ds = plant.derivative(s, u)
    np.testing.assert_allclose(ds[:6], dx, rtol=0, atol=0)
    np.testing.assert_allclose(ds[6:12], ddx, atol=1e-11)
    assert np.abs(ds[12::4]).max() == 0 and np.abs(ds[13::4]).max() < 1e-9 and np.abs(ds[12:]).max() < 1e-3
    np.testing.assert_allclose(plant.forces(s, u), k6.leg_forces(plant.true_params, x, dx, ddx), rtol=1e-9)


@pytest.mark.parametrize("kind", ["sine", "1-cos"])
def test_computed_torque_tracks_a_roll_on_the_rotary_hexapod(kind):
    """The same on the rotary hexapod (examples/rotary.toml), at 5 deg (its reach is +-11.6 deg and the
    (1 - cos) doubles the amplitude): after the first second at most 1e-4 m and rad against the analytic
    reference (measured 4.3e-6..4.6e-6 m, 3.4e-5..3.7e-5 rad)."""
    from motionbase.machines import load_machine_params

    rp = load_machine_params(EXAMPLES / "rotary.toml")
    x0 = np.asarray(rp.neutral_pose, float)
    plant = Plant(rp, "ideal")
    t = np.arange(0.0, 2.5 + 1e-9, 1e-3)
    ref = roll_reference(x0, kind, t, amp=math.radians(5.0))
    res = track(plant, make_controller("ctc", rp, plant), Trajectory(t, *ref), settle=0.2)
    tt = res.t[res.given]
    err = np.abs(roll_reference(x0, kind, tt, amp=math.radians(5.0))[0] - res.x[res.given])
    assert err[tt >= 1.0].max() < 1e-4, err[tt >= 1.0].max(0)


def test_a_reference_the_machine_cannot_hold_is_refused_before_the_run():
    """A 10 deg (1 - cos) roll (20 deg at its top) on the rotary hexapod, whose reach is +-11.6 deg: track
    raises OutsideWorkspaceError naming the reference's time, before any step (it failed in the
    controller's forward kinematics of legs that did not assemble)."""
    from motionbase.errors import OutsideWorkspaceError
    from motionbase.machines import load_machine_params

    rp = load_machine_params(EXAMPLES / "rotary.toml")
    plant = Plant(rp, "ideal")
    t = np.arange(0.0, 2.0 + 1e-9, 1e-3)
    where = r"the reference leaves the workspace at t = 0\.\d+ s: .*leg"
    with pytest.raises(OutsideWorkspaceError, match=where):
        track(plant, make_controller("ctc", rp, plant), Trajectory(t, *roll_reference(
            np.asarray(rp.neutral_pose, float), "1-cos", t)), settle=0.2)


def test_an_electric_motor_with_a_gearbox_turns_the_rotary_hexapods_cranks(tmp_path):
    """``[actuator] model = "electric", gear_ratio = 50`` in a rotary6 file: a motor turning the crank
    through a 50:1 gearbox, by hand 0.9 * 50 = 45 N m at the crank per N m of the motor and
    J_r 50^2 = 0.5 kg m^2 of rotor seen at the crank. Computed torque tracks a 5 deg, 1 Hz roll within
    1e-4 rad after the first second (measured 8.7e-5), and no crank torque goes past what the motor's
    4 N m give through the gearbox (180 N m)."""
    from plants import geared_motor_table

    from motionbase.control.actuators import ActuatorError, actuator_from_table
    from motionbase.machines import load_machine_params

    path = tmp_path / "rotary_electric.toml"
    path.write_text((EXAMPLES / "rotary.toml").read_text() + geared_motor_table())
    rp = load_machine_params(path)
    plant = Plant(rp)
    assert plant.kind == "electric" and plant.input_names[0] == "tau1_Nm"
    assert plant.actuator.force_per_torque == pytest.approx(45.0, rel=1e-12)
    assert plant.actuator.reflected_mass == pytest.approx(0.5, rel=1e-12)
    x0 = np.asarray(rp.neutral_pose, float)
    t = np.arange(0.0, 2.5 + 1e-9, 1e-3)
    amp = math.radians(5.0)
    ref = Trajectory(t, *roll_reference(x0, "sine", t, amp=amp))
    res = track(plant, make_controller("ctc", rp, plant), ref, settle=0.2)
    tt = res.t[res.given]
    err = np.abs(roll_reference(x0, "sine", tt, amp=amp)[0] - res.x[res.given])
    assert err[tt >= 1.0, ROLL].max() < 1e-4
    assert np.abs(res.f).max() <= 45.0 * 4.0 + 1e-9
    with pytest.raises(ActuatorError, match="gear_ratio.*or lead"):
        actuator_from_table({"model": "electric", "gear_ratio": 50, "lead": 0.1})
    with pytest.raises(ActuatorError, match="only an electric actuator"):
        actuator_from_table({"model": "hydraulic", "gear_ratio": 50})
    # the ball screw's defaults (friction in N, a 55 N m motor) are not a gearbox's: each is asked for
    with pytest.raises(ActuatorError, match=r"no default .*viscous_friction, coulomb_friction"):
        actuator_from_table({"model": "electric", "gear_ratio": 50, "torque_max": 4.0, "rotor_inertia": 2e-4})


def test_the_plant_asks_the_machine_whether_its_actuators_turn(sp, tmp_path, capsys):
    """The machine answers whether its actuator coordinate is an angle (its actuator part's unit): on the
    rotary hexapod a hydraulic cylinder is refused, and an electric motor without its gearbox (a ball
    screw's lead and defaults read at a crank: 100 N m of Coulomb friction); on the Stewart platform a
    gearbox. The CLI says so in one line with exit status 2."""
    from motionbase.control.actuators import ActuatorError
    from motionbase.machines import load_machine_params

    rp = load_machine_params(EXAMPLES / "rotary.toml")
    assert Plant(rp, "ideal").kind == "ideal"
    with pytest.raises(ActuatorError, match="^actuator.model: .*turn cranks.*hydraulic"):
        Plant(rp, "hydraulic")
    with pytest.raises(ActuatorError, match="^actuator.gear_ratio: .*turn cranks.*torque_max"):
        Plant(rp, "electric")
    geared = dataclasses.replace(sp, shared=sp.shared.replace(actuator={"model": "electric",
                                                                        "gear_ratio": 50}))
    with pytest.raises(ActuatorError, match="^actuator.gear_ratio: .*change length.*lead"):
        Plant(geared)
    assert Plant(sp, "electric").kind == "electric" and Plant(sp, "hydraulic").kind == "hydraulic"
    out = tmp_path / "track.csv"
    assert main(["track", "--params", str(EXAMPLES / "rotary.toml"), "--actuator", "hydraulic", "--manoeuvre",
                 "roll", "--samples", "61", "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hydraulic cylinder cannot drive" in err[0] and not out.exists()


def test_track_names_the_rotary_hexapods_actuators_as_cranks(tmp_path, capsys):
    """``track`` on the rotary hexapod says what drives it in the machine's own terms (its actuator part):
    cranks, not legs, in its summary; the report's actuator figure in the torque's unit (N m)."""
    from motionbase.control.report import track_metrics  # noqa: F401  (the report's module loads)
    from motionbase.machines import load_machine_params, part

    out = tmp_path / "track.csv"
    assert main(["track", "--params", str(EXAMPLES / "rotary.toml"), "--actuator", "ideal", "--controller",
                 "ctc", "--manoeuvre", "roll", "--samples", "61", "--output", str(out), "--report",
                 str(tmp_path / "report")]) == 0
    said = capsys.readouterr().out
    assert "ctc on ideal cranks" in said and " legs" not in said
    act = part(load_machine_params(EXAMPLES / "rotary.toml"), "actuator")
    assert (act.ELEMENT, act.FORCE_SHOWN) == ("crank", ("N m", 1.0))
    assert (tmp_path / "report" / "actuators.png").stat().st_size > 0


def test_the_geared_motors_speed_limit_holds_the_cranks_back(tmp_path):
    """``speed_max`` of a motor turning a crank through a 50:1 gearbox: an 8 deg, 1 Hz roll asks its
    motors for 126 rad/s. Below it (314 rad/s, 3000 rpm) tracking is as without a limit; at 100 rad/s the
    motors turn at most 110 % of it (the crank rates of the plant's poses by the machine's IK, times the
    ratio by hand), the torque-speed curve by hand at its corners, and the roll lags as a slower motor
    must."""
    from plants import geared_motor_table

    from motionbase.control.actuators import ActuatorError, actuator_from_table
    from motionbase.control.report import track_metrics
    from motionbase.machines import load_machine_params, machine_model

    amp = math.radians(8.0)
    got = {}
    for limit in (None, 314.0, 100.0):
        path = tmp_path / f"rotary_{limit}.toml"
        more = {} if limit is None else {"speed_max": limit}
        path.write_text((EXAMPLES / "rotary.toml").read_text() + geared_motor_table(**more))
        rp = load_machine_params(path)
        plant = Plant(rp)
        x0 = np.asarray(rp.neutral_pose, float)
        t = np.arange(0.0, 2.5 + 1e-9, 1e-3)
        ref = Trajectory(t, *roll_reference(x0, "sine", t, amp=amp))
        res = track(plant, make_controller("ctc", rp, plant), ref, settle=0.2)
        tt = res.t[res.given]
        err = np.abs(roll_reference(x0, "sine", tt, amp=amp)[0] - res.x[res.given])[tt >= 1.0, ROLL].max()
        n = plant.n_dof
        dtheta = machine_model(rp).inverse_kinematics(res.state[:, :n], res.state[:, n:2 * n]).dq
        speed = 50.0 * np.abs(dtheta).max()
        assert max(track_metrics(plant, res)["peak_motor_speed_rad_s"]) == pytest.approx(speed, rel=1e-9)
        got[limit] = (err, speed)
    assert got[None][1] > 120.0                       # what the roll asks of the motors
    assert got[314.0][0] == pytest.approx(got[None][0], rel=1e-6)
    assert got[100.0][1] <= 110.0 and got[100.0][0] > 10 * got[None][0]
    a = actuator_from_table({"model": "electric", "gear_ratio": 50, "torque_max": 4.0, "rotor_inertia": 2e-4,
                             "viscous_friction": 0.5, "coulomb_friction": 0.2, "speed_max": 100.0})
    assert [a.torque_cap(w) for w in (0.0, 90.0, 95.0, 100.0, 110.0, 200.0)] == pytest.approx(
        [4.0, 4.0, 2.0, 0.0, -4.0, -4.0], abs=1e-12)
    with pytest.raises(ActuatorError, match="actuator.speed_max: must be > 0"):
        actuator_from_table({"model": "electric", "speed_max": -1.0})


def test_a_low_motor_speed_limit_holds_at_a_slow_control_rate():
    """The torque-speed curve's slope is a feedback through the current loop (``tau_max / (0.1 speed_max)``
    per rad/s): at a 10 rad/s limit through 50:1 it is stiffer than the current loop itself, and the
    substeps must resolve it. The curve brakes with the whole torque past 110 % of ``speed_max``, so a
    resolved motor turns little faster than that, at any control rate; at 500 Hz with one 2 ms substep
    (the current loop's own rule) the torque chattered and the motors ran at 18.4 rad/s."""
    from motionbase.control.report import track_metrics
    from motionbase.machines import load_machine_params

    rp = load_machine_params(EXAMPLES / "rotary.toml")
    rp = rp.replace(shared=rp.shared.replace(actuator={
        "model": "electric", "gear_ratio": 50, "torque_max": 4.0, "rotor_inertia": 2e-4,
        "viscous_friction": 0.5, "coulomb_friction": 0.2, "speed_max": 10.0}))
    plant = Plant(rp)
    x0 = np.asarray(rp.neutral_pose, float)
    t = np.arange(0.0, 1.5 + 1e-9, 1e-3)
    ref = Trajectory(t, *roll_reference(x0, "sine", t, amp=math.radians(8.0)))
    for rate in (1000.0, 500.0):
        res = track(plant, make_controller("ctc", rp, plant), ref, rate=rate, settle=0.2)
        assert max(track_metrics(plant, res)["peak_motor_speed_rad_s"]) <= 1.1 * 10.0, rate


def test_the_actuator_option_runs_a_file_that_describes_another_actuator(tmp_path, capsys):
    """``track --actuator K`` overrides the file's ``actuator.model``: a rotary file describing its geared
    motor runs ``--actuator ideal`` (it was refused: 'only an electric actuator has a gearbox, not
    ideal'), a Stewart file describing its cylinders runs ``--actuator electric`` on the ball screw's
    defaults; without the option each runs its own table."""
    from motionbase.control.actuators import actuator_from_table

    geared = {"model": "electric", "gear_ratio": 50, "torque_max": 4.0, "rotor_inertia": 2e-4,
              "viscous_friction": 0.5, "coulomb_friction": 0.2, "speed_max": 100.0}
    assert actuator_from_table(geared, "ideal", turning=True).kind == "ideal"
    assert actuator_from_table(geared, turning=True).speed_max == 100.0
    hyd = actuator_from_table({"model": "hydraulic", "supply_pressure": 15e6}, "electric", turning=False)
    assert hyd.kind == "electric" and hyd.lead == actuator_from_table({"model": "electric"}).lead
    # a table without a model keeps its keys for the kind asked (nothing to say they are another's)
    assert actuator_from_table({"supply_pressure": 15e6}, "hydraulic").supply_pressure == 15e6
    path = tmp_path / "rotary.toml"
    path.write_text((EXAMPLES / "rotary.toml").read_text() + "\n[actuator]\n"
                    + "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in geared.items()))
    out = tmp_path / "track.csv"
    assert main(["track", "--params", str(path), "--actuator", "ideal", "--manoeuvre", "roll",
                 "--samples", "61", "--output", str(out)]) == 0
    assert "on ideal cranks" in capsys.readouterr().out and out.exists()


def test_the_plants_torque_speed_curve_is_the_documented_one():
    """The compiled plant's current loop at chosen motor speeds (the cranks' rates by the machine's IK,
    times the 50:1 ratio): its torque rises towards the command clipped by docs/control.md's curve,
    written out here from the doc's words for a 100 rad/s, 4 N m motor: the most torque in the direction
    of turning is 4 N m to 90 rad/s, linearly to 0 at 100, to -4 (braking) at 110 and beyond; against its
    turning down to -4 N m. (``ElectricActuator.torque_cap`` is a Python copy; this checks the kernel.)"""
    from motionbase.machines import load_machine_params, machine_model

    rp = load_machine_params(EXAMPLES / "rotary.toml")
    rp = rp.replace(shared=rp.shared.replace(actuator={
        "model": "electric", "gear_ratio": 50, "torque_max": 4.0, "rotor_inertia": 2e-4,
        "viscous_friction": 0.5, "coulomb_friction": 0.2, "speed_max": 100.0}))
    plant = Plant(rp)
    n, te = plant.n_dof, plant.actuator.current_loop_time
    s0, _ = plant.rest_state()

    def most(w):   # the doc's curve, in the direction of turning, at |w| rad/s
        if w <= 90.0:
            return 4.0
        if w <= 100.0:
            return 4.0 * (100.0 - w) / 10.0
        return max(-4.0, -4.0 * (w - 100.0) / 10.0)

    seen = []
    for scale in np.linspace(-0.6, 0.6, 25):
        s = s0.copy()
        s[n:2 * n] = scale * np.array([0.2, 0.3, 0.1, 1.0, 0.7, 0.4])   # a mix of rates, m/s and rad/s
        s[2 * n:] = 0.0
        w = 50.0 * np.asarray(machine_model(rp).inverse_kinematics(s[None, :n], s[None, n:2 * n]).dq)[0]
        for u in (4.0, -4.0, 1.5):
            ds = plant.derivative(s, np.full(n, u))[2 * n:]
            # the torque along the turning is at most the curve's (below zero past 100 %: braking even
            # against a smaller command, the drive's voltage short of the motor's); at rest the command
            want = [u if wi == 0.0 else np.sign(wi) * min(np.sign(wi) * u, most(abs(wi))) for wi in w]
            np.testing.assert_allclose(ds * te, want, rtol=0, atol=1e-9)
        seen += list(np.abs(w))
    assert min(seen) < 90.0 and any(90 < v < 100 for v in seen) and any(100 < v < 110 for v in seen) \
        and max(seen) > 110.0   # every piece of the curve visited
