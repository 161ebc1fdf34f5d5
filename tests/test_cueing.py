"""Motion cueing: steps and pulses by hand, derivatives by finite differences, the head's specific
force from the pose history, the workspace under extreme flights, the vestibular models against
their step responses, JSBSim against a level-flight script, bad flight files."""

import json
import math

import numpy as np
import pytest
from conftest import flight_with
from hypothesis import given, settings
from hypothesis import strategies as st

from motionbase.cli import main
from motionbase.cueing import Flight, MotionCueing, cue_flight, perceive, run_jsbsim
from motionbase.cueing.flight import load_flight_csv
from motionbase.cueing.limiter import build_limiter
from motionbase.cueing.washout import CueingSettings
from motionbase.params import Parameters
from motionbase.tables import read_csv_columns
from motionbase.workspace import build_workspace, check_poses

G = 9.81
LIMITED = Parameters(length_range=np.array([0.75, 1.65]), diameter=0.12, base_cone_deg=45.0,
                     platform_cone_deg=55.0)


@pytest.fixture(scope="module")
def limiters():
    return {name: build_limiter(build_workspace(p), degree=8)
            for name, p in (("defaults", Parameters()), ("limited", LIMITED))}


def _ref_rotation(phi, psi):
    c, s = np.cos(phi), np.sin(phi)
    Rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    c, s = np.cos(psi), np.sin(psi)
    Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return Rx @ Ry


def _head_force_by_differences(params, t, x):
    """Specific force at the head (aircraft axes) from the pose samples alone: positions of the
    head by the rotation matrices, accelerations by central differences."""
    R = np.array([_ref_rotation(a, b) for a, b in x[:, 1:]])
    head = np.stack([np.zeros(len(t)), np.zeros(len(t)), x[:, 0]], -1) + R @ params.head
    h = t[1] - t[0]
    acc = (head[2:] - 2 * head[1:-1] + head[:-2]) / h**2
    f_world = acc - np.array([0.0, 0.0, -params.gravity])
    f_platform = np.einsum("nji,nj->ni", R[1:-1], f_world)
    return f_platform * np.array([1.0, -1.0, -1.0])


def test_sustained_fx_is_rendered_by_tilt_at_unit_gain(limiters):
    p = Parameters()
    res = cue_flight(p, flight_with(60.0, fx=lambda t: np.where(t > 1.0, 1.5, 0.0)),
                     limiter=limiters["defaults"])
    from motionbase.cueing.cockpit import simulated_cues

    f_sim, w_sim = simulated_cues(p, res.x, res.dx, res.ddx)
    i = np.searchsorted(res.t, 55.0)
    assert res.x[i, 2] < 0  # nose up is -psi
    assert f_sim[i, 0] == pytest.approx(1.5, rel=0.02)
    assert -res.x[i, 2] == pytest.approx(math.asin(1.5 / G), rel=0.02)
    assert np.degrees(np.abs(res.dx[:, 2]).max()) <= 3.0 + 1e-6  # never faster than the tilt-rate limit
    assert np.abs(res.x[:, 1]).max() < 1e-9  # no roll


def test_sustained_fy_rolls_the_platform(limiters):
    p = Parameters()
    res = cue_flight(p, flight_with(60.0, fy=lambda t: np.where(t > 1.0, 1.0, 0.0)),
                     limiter=limiters["defaults"])
    from motionbase.cueing.cockpit import simulated_cues

    f_sim, _ = simulated_cues(p, res.x, res.dx, res.ddx)
    i = np.searchsorted(res.t, 55.0)
    assert res.x[i, 1] < 0  # pushed to the right (fy > 0) = gravity to the left: roll left
    assert f_sim[i, 1] == pytest.approx(1.0, rel=0.02)
    assert np.degrees(np.abs(res.dx[:, 1]).max()) <= 3.0 + 1e-6


def test_heave_onset_moves_up_first_and_washes_out(limiters):
    p = Parameters()
    step = flight_with(30.0, fz=lambda t: np.where(t > 1.0, -G - 3.0, -G))
    res = cue_flight(p, step, limiter=limiters["defaults"])
    dh = res.x[:, 0] - p.neutral_pose[0]
    first = np.flatnonzero(np.abs(dh) > 1e-4)[0]
    assert dh[first] > 0  # more g (pull-up): the platform accelerates upwards first
    assert dh.max() > 0.01
    i = np.searchsorted(res.t, 29.0)
    assert abs(dh[i]) < 2e-3 * dh.max() + 1e-5  # a sustained step returns to neutral (third-order high-pass)


def test_roll_rate_pulse_rolls_right_first_then_washes_out(limiters):
    p = Parameters()
    pulse = lambda t: np.where((t > 1.0) & (t < 2.0), math.radians(10.0), 0.0)  # noqa: E731
    res = cue_flight(p, flight_with(30.0, p=pulse), limiter=limiters["defaults"])
    phi = res.x[:, 1]
    first = np.flatnonzero(np.abs(phi) > 1e-5)[0]
    assert phi[first] > 0  # an aircraft roll to the right is +phi
    assert phi.max() > math.radians(1.0)
    assert abs(phi[np.searchsorted(res.t, 29.0)]) < 0.01 * phi.max()


def test_rates_and_accelerations_are_the_derivatives_of_the_poses(limiters):
    from scipy.integrate import cumulative_simpson

    fl = run_jsbsim("c172_cruise_turbulence", rate=200.0, end=40.0)
    res = cue_flight(LIMITED, fl, limiter=limiters["limited"])
    t, x, dx, ddx = res.t, res.x, res.dx, res.ddx
    assert res.radius.max() > 0.3
    h = t[1] - t[0]
    fd1 = (x[2:] - x[:-2]) / (2 * h)
    fd2 = (dx[2:] - dx[:-2]) / (2 * h)
    scale1, scale2 = np.abs(dx).max(axis=0), np.abs(ddx).max(axis=0)
    assert np.all(np.abs(fd1 - dx[1:-1]).max(axis=0) < 2e-3 * scale1)
    # the input is held per sample, so the jerk jumps where it does: differences of dx are off
    # by h^2 jerk there; the integrals are not
    assert np.all(np.abs(fd2 - ddx[1:-1]).max(axis=0) < 5e-2 * scale2)
    assert np.all(np.abs(x - x[0] - cumulative_simpson(dx, x=t, axis=0, initial=0)).max(axis=0)
                  < 1e-5 * (np.ptp(x, axis=0) + 1e-12))
    assert np.all(np.abs(dx - dx[0] - cumulative_simpson(ddx, x=t, axis=0, initial=0)).max(axis=0)
                  < 5e-3 * scale1)


def test_the_head_gets_the_specific_force_the_pose_history_implies(limiters):
    p = LIMITED
    fl = run_jsbsim("c172_takeoff_climb_turn", rate=200.0, end=60.0)
    res = cue_flight(p, fl, limiter=limiters["limited"])
    from motionbase.cueing.report import platform_columns

    cols = platform_columns(p, res)
    ref = _head_force_by_differences(p, res.t, res.x)
    got = np.stack([cols["fx_sim"], cols["fy_sim"], cols["fz_sim"]], -1)[1:-1]
    assert np.abs(got - ref).max() < 0.02  # m/s^2, second differences at 200 Hz
    # body rates from the rotation history: Omega = R^T dR/dt
    R = np.array([_ref_rotation(a, b) for a, b in res.x[:, 1:]])
    dR = (R[2:] - R[:-2]) / (2 * (res.t[1] - res.t[0]))
    W = np.einsum("nji,njk->nik", R[1:-1], dR)
    w = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], -1) * np.array([1.0, -1.0, -1.0])
    got_w = np.stack([cols["p_sim"], cols["q_sim"], cols["r_sim"]], -1)[1:-1]
    assert np.abs(got_w - w).max() < 1e-4


def test_starts_and_ends_at_neutral_and_at_rest(limiters):
    p = Parameters()
    fl = run_jsbsim("c172_takeoff_climb_turn", rate=50.0, end=60.0)
    res = cue_flight(p, fl, limiter=limiters["defaults"])
    for k in (0, -1):
        np.testing.assert_allclose(res.x[k], p.neutral_pose, atol=1e-12)
        np.testing.assert_allclose(res.dx[k], 0.0, atol=1e-12)
        np.testing.assert_allclose(res.ddx[k], 0.0, atol=1e-9)


extreme = st.tuples(st.floats(-3 * G, 3 * G), st.floats(-3 * G, 3 * G), st.floats(-4 * G, 2 * G),
                    st.floats(-1.05, 1.05), st.floats(-1.05, 1.05), st.floats(-1.05, 1.05))


@settings(max_examples=25, deadline=None)
@given(levels=st.lists(extreme, min_size=1, max_size=6), noise=st.floats(0.0, 20.0),
       seed=st.integers(0, 10_000), machine=st.sampled_from(["defaults", "limited"]))
def test_random_and_extreme_flights_stay_inside_the_workspace(limiters, levels, noise, seed, machine):
    """3 g pull-ups, 60 deg/s rolls, noise: the output never leaves the workspace, never NaN."""
    p = Parameters() if machine == "defaults" else LIMITED
    rng = np.random.default_rng(seed)
    t = np.arange(0, 12.0, 0.01)
    seg = np.minimum((t / 12.0 * len(levels)).astype(int), len(levels) - 1)
    u = np.array(levels)[seg] + noise * rng.normal(size=(t.size, 6)) * np.array([1, 1, 1, 0.05, 0.05, 0.05])
    res = cue_flight(p, Flight(t, u[:, :3], u[:, 3:]), limiter=limiters[machine])
    assert np.isfinite(res.x).all() and np.isfinite(res.dx).all() and np.isfinite(res.ddx).all()
    assert check_poses(build_workspace(p), res.x).feasible.all()


def test_streaming_step_stays_inside_the_workspace(limiters):
    cue = MotionCueing(LIMITED, limiter=limiters["limited"])
    m = build_workspace(LIMITED)
    rng = np.random.default_rng(4)
    xs = []
    for _ in range(3000):  # 60 Hz, violent
        f = np.array([rng.normal(0, 15), rng.normal(0, 15), -G + rng.normal(0, 15)])
        w = rng.normal(0, 1.0, 3)
        x, dx, ddx = cue.step(f, w, 1 / 60)
        xs.append(x.copy())
    assert check_poses(m, np.array(xs)).feasible.all()
    with pytest.raises(ValueError, match="shape"):
        cue.step([0.0, 0.0, -G], np.zeros(3), 0.01)


def test_vestibular_models_match_their_step_responses():
    """Closed-form step responses of the published transfer functions, by partial fractions."""
    t = np.arange(0.0, 120.0, 0.005)
    f = np.zeros((t.size, 3))
    f[:, 2] = -G
    f[:, 0] = 1.0  # a unit step of specific force along x from t = 0
    w = np.zeros((t.size, 3))
    w[:, 1] = 1.0  # a unit step of pitch rate
    P = perceive(t, f, w)
    # otolith (Young & Meiry 1968): 0.4 (13.2 s + 1)/((5.33 s + 1)(0.66 s + 1)), unit step
    K, ta, tl, ts = 0.4, 13.2, 5.33, 0.66
    a, b = 1 / tl, 1 / ts
    gain = K * ta / (tl * ts)  # numerator K ta (s + 1/ta) over tl ts (s + a)(s + b)
    z = 1 / ta
    y = gain * (z / (a * b) + (z - a) / (a * (a - b)) * np.exp(-a * t)
                + (z - b) / (b * (b - a)) * np.exp(-b * t))
    assert np.abs(P[:, 0] - y).max() < 2e-3
    assert P[-1, 0] == pytest.approx(0.4, abs=1e-3)  # the published DC gain
    # canals: tl ta s^2 / ((tl s + 1)(ta s + 1)(ts s + 1)); the unit step is the sum of the
    # residues of s / ((s + p1)(s + p2)(s + p3)) times exp(-p t)
    tl, ta, ts = 5.73, 80.0, 0.005
    p_ = np.array([1 / tl, 1 / ta, 1 / ts])
    gain = tl * ta / (tl * ta * ts)
    y = np.zeros_like(t)
    for i in range(3):
        others = [p_[j] for j in range(3) if j != i]
        y += gain * (-p_[i]) / ((others[0] - p_[i]) * (others[1] - p_[i])) * np.exp(-p_[i] * t)
    assert np.abs(P[:, 4] - y).max() < 2e-3
    i6 = np.searchsorted(t, 5.73)
    assert 0.3 < P[i6, 4] < 0.4  # the sensation decays with the ~6 s cupula time constant


def test_perception_on_a_uniform_grid_is_python_controls_own_simulation():
    """The uniform grid's fast path (exact ZOH pulse transfer function run by lfilter) against
    python-control's own state-space simulation (forced_response of the c2d models) on a random input."""
    import control

    from motionbase.cueing.perception import otolith, semicircular_canal

    rng = np.random.default_rng(7)
    t = np.arange(3000) * 0.01
    f = rng.normal(0, 2, (t.size, 3))
    f[:, 2] -= G
    w = rng.normal(0, 0.3, (t.size, 3))
    P = perceive(t, f, w, G)
    for j in range(6):
        sys = otolith() if j < 3 else semicircular_canal()
        u = (f[:, j] - (-G if j == 2 else 0.0)) if j < 3 else w[:, j - 3]
        ref = control.forced_response(control.c2d(control.ss(sys), 0.01, method="zoh"), T=t, U=u).outputs
        assert np.abs(P[:, j] - ref).max() <= 1e-9 * np.abs(ref).max()


def test_jsbsim_level_flight_feels_one_g(tmp_path):
    script = tmp_path / "level.xml"
    script.write_text("""<?xml version="1.0"?>
<runscript name="level flight test">
  <use aircraft="c172x" initialize="reset01"/>
  <run start="0.0" end="8" dt="0.00833333333333333333">
    <event name="trim">
      <condition> simulation/sim-time-sec ge 0.0 </condition>
      <set name="propulsion/set-running" value="-1"/>
      <set name="fcs/throttle-cmd-norm" value="0.75"/>
      <set name="simulation/do_simple_trim" value="1"/>
    </event>
  </run>
</runscript>
""")
    fl = run_jsbsim(script, rate=50.0)
    assert fl.t[-1] == pytest.approx(8.0, abs=0.02) and np.allclose(np.diff(fl.t), 0.02)
    late = fl.t > 1.0
    assert np.mean(fl.f[late, 2]) == pytest.approx(-9.81, abs=0.15)
    assert np.abs(fl.f[late, :2]).max() < 0.5 and np.abs(fl.omega[late]).max() < 0.02


BAD_FLIGHTS = [
    ("t,fx,fy,fz,p,q\n0,0,0,-9.81,0,0\n", "missing column"),
    ("t,fx,fy,fz,p,q,r\n0,0,0,-9.81,0,0,0\n0.1,nan,0,-9.81,0,0,0\n0.2,0,0,-9.81,0,0,0\n", "row 2: fx is NaN"),
    ("t,fx,fy,fz,p,q,r\n0,0,0,-9.81,0,0,0\n0.1,0,0,-9.81,0,0,0\n0.1,0,0,-9.81,0,0,0\n", "row 3"),
    ("t,fx,fy,fz,p,q,r\n0,0,0,-32.2,0,0,0\n0.1,0,0,-32.1,0,0,0\n0.2,0,0,-32.2,0,0,0\n", "ft/s"),
    ("t,fx,fy,fz,p,q,r\n0,0,0,-9.81,0,0,0\n0.1,0,0,-9.81,30,0,0\n", "deg/s"),
    ("t,fx,fy,fz,p,q,r\n0,0,0,-9.81,0,0,0\n", "at least 2"),
]


@pytest.mark.parametrize(("text", "what"), BAD_FLIGHTS)
def test_bad_flight_files_exit_2_naming_the_row(tmp_path, capsys, text, what):
    f = tmp_path / "flight.csv"
    f.write_text(text)
    out = tmp_path / "p.csv"
    assert main(["cue", "--input", str(f), "--output", str(out)]) == 2
    err = capsys.readouterr().err
    assert what in err and err.count("\n") == 1 and "flight.csv" in err
    assert not out.exists()


def test_cue_command_writes_a_trajectory_the_other_commands_read(tmp_path, capsys):
    flight = tmp_path / "flight.csv"
    assert main(["flight", "--jsbsim", "c172_takeoff_climb_turn", "--rate", "50", "--end", "40",
                 "--output", str(flight)]) == 0
    fl = load_flight_csv(flight)
    assert fl.t[-1] == pytest.approx(40.0)
    out = tmp_path / "platform.csv"
    report = tmp_path / "report"
    assert main(["cue", "--input", str(flight), "--output", str(out), "--report", str(report)]) == 0
    cols = read_csv_columns(out)
    assert list(cols)[:10] == ["t", "h", "phi", "psi", "dh", "dphi", "dpsi", "ddh", "ddphi", "ddpsi"]
    assert {"fx_sim", "fy_sim", "fz_sim", "p_sim", "q_sim", "r_sim"} <= set(cols)
    metrics = json.loads((report / "metrics.json").read_text())
    assert set(metrics["channels"]) == {"fx", "fy", "fz", "p", "q", "r"}
    assert metrics["within_workspace"] and metrics["channels"]["fx"]["correlation"] > 0.8
    assert sorted(p.name for p in report.glob("*.png")) == ["leg_forces.png", "platform_motion.png",
                                                            "rates.png", "specific_force.png"]
    capsys.readouterr()
    for command in (["forces"], ["check"], ["size"]):
        assert main([*command, "--trajectory", str(out)]) == 0, command
    assert main(["flight", "--list"]) == 0
    assert "c172_cruise_turbulence" in capsys.readouterr().out


def test_cueing_settings_are_validated(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text("[heave]\nomega = -1.0\n")
    flight = tmp_path / "flight.csv"
    flight.write_text("t,fx,fy,fz,p,q,r\n0,0,0,-9.81,0,0,0\n1,0,0,-9.81,0,0,0\n")
    assert main(["cue", "--input", str(flight), "--cueing", str(f), "--output", str(tmp_path / "o.csv")]) == 2
    assert "heave.omega" in capsys.readouterr().err
    f.write_text("[heave]\nomegaa = 1.0\n")
    assert main(["cue", "--input", str(flight), "--cueing", str(f), "--output", str(tmp_path / "o.csv")]) == 2
    assert "heave.omegaa: unknown key" in capsys.readouterr().err
    f.write_text("[heave\nomega = 1.0\n")
    assert main(["cue", "--input", str(flight), "--cueing", str(f), "--output", str(tmp_path / "o.csv")]) == 2
    assert f"{f}: not valid TOML" in capsys.readouterr().err
    with pytest.raises(ValueError, match="tilt.rate_limit_deg"):
        CueingSettings(tilt_rate_limit_deg=0.0)


def test_unknown_jsbsim_script(capsys, tmp_path):
    assert main(["flight", "--jsbsim", "no_such_flight", "--output", str(tmp_path / "f.csv")]) == 2
    assert "no such JSBSim script" in capsys.readouterr().err


@pytest.mark.browser
def test_a_cued_flight_plays_in_the_viewer(tmp_path):
    """The take-off flight, cued, as the viewer's page in headless Chromium: the platform tilts."""
    import os
    import shutil
    from pathlib import Path

    from browser import _chrome, _frame, _open_animation

    platform = tmp_path / "platform.csv"
    report = tmp_path / "report"
    assert main(["cue", "--jsbsim", "c172_takeoff_climb_turn", "--rate", "50", "--output", str(platform),
                 "--report", str(report)]) == 0
    page = tmp_path / "flight.html"
    assert main(["view", "--trajectory", str(platform), "--fps", "5", "--html", str(page)]) == 0
    cols = read_csv_columns(platform)
    t_roll = float(cols["t"][np.argmax(np.abs(cols["phi"]))])  # the largest tilt of the flight
    browser = _chrome()
    try:
        _open_animation(browser, page)
        level, tilted = _frame(browser, 0.0), _frame(browser, t_roll)
    finally:
        browser.quit()
    assert np.abs(level - tilted).max(-1).__gt__(0.1).mean() > 0.002  # the machine moved
    if os.environ.get("MOTIONBASE_UPDATE_DOCS"):
        import matplotlib.image as mpimg

        docs = Path(__file__).resolve().parents[1] / "docs"
        mpimg.imsave(docs / "cue_c172_view.png", tilted)
        for name in ("leg_forces", "specific_force"):
            shutil.copy(report / f"{name}.png", docs / f"cue_c172_{name}.png")


def test_cue_keeps_leg_speed_and_force_limits():
    """JSBSim's elevator doublet asks the washout for 0.85 m/s of leg speed against speed_max = 0.8:
    with the limits given, the cued motion keeps them (the workspace's motion check, and the leg
    forces by the Pinocchio route), and the washout alone would not. (The [motion] limits are
    opened wide here: this doublet's washout also asks for 200 m/s^3 of heave jerk, which the guard
    limits too, tests/test_guard.py and test_cued_flight_keeps_the_motion_limits.)"""
    from dataclasses import replace

    from motionbase import MotionBaseModel
    from motionbase.params import load_params
    from motionbase.workspace import check_motion

    params = replace(load_params("examples/limits.toml"), acceleration_max=[50.0, 50.0, 50.0],
                     jerk_max=[1e4, 1e4, 1e4])
    flight = run_jsbsim("c172_elevator_doublet", rate=100)
    bare = cue_flight(replace(params, speed_max=None, force_range=None), flight)
    assert (bare.guarded == 0).all()   # the guard, knowing the wide [motion] limits only, passed all
    names = [v.name for v in check_motion(build_workspace(params), bare.x, bare.dx, bare.ddx)[0]]
    assert any(n.startswith("speed_max") for n in names)
    res = cue_flight(params, flight)
    assert check_motion(build_workspace(params), res.x, res.dx, res.ddx)[0] == []
    assert 0 < (res.guarded != 0).sum() < 0.1 * res.t.size and (res.guarded != 4).all()
    passed = res.guarded == 0
    np.testing.assert_array_equal(res.x[passed], bare.x[passed])  # untouched where it could
    f = MotionBaseModel(params).inverse_dynamics(res.x, res.dx, res.ddx)
    lo, hi = params.force_range
    assert lo <= f.min() and f.max() <= hi



def test_cue_keeps_the_motion_limits_without_leg_limits():
    """A car's braking step (0 to -8 m/s^2 in one sample, released the same way) on the spec's own
    parameters (no leg speed or force limit): the poses' own third differences stay inside
    ``jerk_max``, the second inside ``acceleration_max`` (the guard used to run only when a leg limit
    was given: 76 rad/s^3 of pitch jerk against 40 was written)."""
    from motionbase.machines import machine_for
    from motionbase.motion import pose_differences

    t = np.arange(0, 10, 0.01)
    f = np.zeros((t.size, 3))
    f[:, 2] = -G
    f[(t >= 2) & (t < 5), 0] = -8.0
    params = Parameters()
    res = cue_flight(params, Flight(t, f, np.zeros_like(f), "braking step"))
    acc, jerk = pose_differences(res.t, res.x)
    m = machine_for(params)
    assert (np.abs(jerk).max(0) <= 1.001 * m.jerk_max).all(), np.abs(jerk).max(0)
    assert (np.abs(acc).max(0) <= 1.001 * m.acceleration_max).all()
    # the guard ran (without a leg limit too), and passed every sample: the cueing kept the boxes itself
    assert res.guarded is not None and (res.guarded == 0).all()


def test_lag_correlation_finds_a_known_delay():
    """A sine and its copy 0.12 s later at 0.4 of the amplitude: lag 0.12 s, correlation 1 (a hand
    case); a constant signal has none."""
    from motionbase.cueing.report import lag_correlation

    t = np.arange(0, 20, 0.01)
    a = np.sin(2 * np.pi * 0.5 * t) + 0.3 * np.sin(2 * np.pi * 1.3 * t)
    s = 0.4 * (np.sin(2 * np.pi * 0.5 * (t - 0.12)) + 0.3 * np.sin(2 * np.pi * 1.3 * (t - 0.12)))
    lag, corr = lag_correlation(t, a, s)
    assert abs(lag - 0.12) < 1e-9 and corr > 0.9999
    assert lag_correlation(t, a, 0 * t) == (None, None)


def test_false_cues_by_hand():
    """Ten samples 0.1 s apart, threshold 1: the platform felt (|s| > 1) where the aircraft was not
    (samples 1, 2), the wrong way (sample 5), and rightly (3, 4: no false cue); two episodes, 0.3 s."""
    from motionbase.cueing.report import false_cues

    t = np.arange(10) * 0.1
    a = np.array([0.0, 0.5, 0.9, 2.0, 2.0, -2.0, -2.0, 0.0, 0.0, 0.0])
    s = np.array([0.0, 1.5, 1.2, 1.5, 3.0, 1.5, -1.5, 0.8, -0.2, 0.0])
    got = false_cues(t, a, s, 1.0)
    assert got["false_cues"] == 2
    assert got["false_cue_seconds"] == pytest.approx(0.3)
    assert got["false_cue_share"] == pytest.approx(0.3)
    assert false_cues(t, a, a, 1.0)["false_cues"] == 0


def test_report_judges_by_the_raw_cues_too():
    """Level flight: the platform stays at neutral and gives the pilot exactly the aircraft's cues,
    so every channel's raw RMS error is zero; a sustained surge: the raw fx error at the end of the
    flight is what the tilt has not yet rendered, below 2 % of the input once settled."""
    from motionbase.cueing.flight import level_flight
    from motionbase.cueing.report import cue_metrics

    p = Parameters()
    m, _ = cue_metrics(p, cue_flight(p, level_flight(5.0)))
    assert all(v["rms_error"] < 1e-9 for v in m["channels"].values())
    assert all(set(v) >= {"rms_error", "lag_s", "lag_correlation"} for v in m["channels"].values())
    t = np.arange(0, 30, 0.01)
    f = np.zeros((t.size, 3))
    f[:, 2] = -G
    f[:, 0] = 1.0 * np.clip(t - 1.0, 0.0, 1.0)   # 1 m/s^2 of surge, ramped in over a second
    res = cue_flight(p, Flight(t, f, np.zeros_like(f), "surge"))
    from motionbase.machines import machine_for

    f_sim, _ = machine_for(p).cues(res.x, res.dx, res.ddx)
    k = (res.t > 25.0) & (res.t < 30.0)
    assert np.abs(f_sim[k, 0] - 1.0).max() < 0.02


def test_compare_has_the_raw_measures_and_the_still_platform_misses_all_of_the_input():
    """``cue --compare``'s metrics carry the raw cue error too: for the platform held at neutral
    (``none``) the raw fx error is the aircraft's whole fx, its RMS over the flight by hand; the
    washout's tilt renders a slow surge sine with a fraction of that error and a lag under 1 s."""
    from motionbase.cueing.compare import compare_cueing

    t = np.arange(0, 40, 0.01)
    f = np.zeros((t.size, 3))
    f[:, 2] = -G
    f[:, 0] = 0.8 * np.sin(0.3 * t)   # slow: the tilt renders it with a small lag
    metrics, _ = compare_cueing(Parameters(), Flight(t, f, np.zeros_like(f), "sine"), ("classical",))
    none = metrics["none"]["channels"]["fx"]
    assert abs(none["rms_error"] - np.sqrt(np.mean(f[:, 0] ** 2))) < 1e-9
    cl = metrics["classical"]["channels"]["fx"]
    assert cl["rms_error"] < 0.5 * none["rms_error"] and cl["lag_s"] is not None and cl["lag_s"] < 1.0


def _inverted_flight(rate=100.0):
    """Level, a 2 s roll through 180 deg at 90 deg/s, 20 s inverted at +1 g (fz = +g: the pilot
    hangs in the straps), rolled back, level: what a real aerobatic sortie records."""
    t = np.arange(0, 40, 1 / rate)
    phi = np.interp(t, [0, 5, 7, 27, 29, 40], [0, 0, math.pi, math.pi, 0, 0])
    p = np.gradient(phi, t)
    f = np.zeros((t.size, 3))
    f[:, 2] = -G * np.cos(phi)
    f[:, 1] = 0.0
    return Flight(t, f, np.stack([p, 0 * t, 0 * t], -1), "inverted")


def _pull(rate=100.0):
    """A 6 g pull: fz from -1 g to -6 g in 1 s, held 3 s, back; pitch rate 20 deg/s."""
    t = np.arange(0, 30, 1 / rate)
    n = np.interp(t, [0, 5, 6, 9, 10, 30], [1, 1, 6, 6, 1, 1])
    q = math.radians(20.0) * (n - 1) / 5
    f = np.zeros((t.size, 3))
    f[:, 2] = -G * n
    return Flight(t, f, np.stack([0 * t, q, 0 * t], -1), "6 g pull")


@pytest.mark.filterwarnings("ignore::motionbase.cueing.flight.FlightWarning")  # inverted: fz > 0
@pytest.mark.parametrize("flight", [_inverted_flight(), _pull()], ids=["inverted", "6g"])
def test_inverted_and_high_g_flight_cued_inside_every_limit(flight):
    from motionbase.params import load_params
    from motionbase.workspace import check_motion

    params = load_params("examples/limits.toml")
    res = cue_flight(params, flight.validated("test"))
    assert np.isfinite(res.x).all() and np.isfinite(res.ddx).all()
    assert check_motion(build_workspace(params), res.x, res.dx, res.ddx)[0] == []
    # no jumps: the pose moves by its rate, and the rates by the accelerations, sample to sample
    dt = np.diff(res.t)[:, None]
    assert np.abs(np.diff(res.x, axis=0) - 0.5 * (res.dx[1:] + res.dx[:-1]) * dt).max() < 1e-3
    assert np.abs(np.diff(res.dx, axis=0)).max() < 0.1
    if flight.source == "inverted":
        # the sustained inverted part cannot be rendered: the washout holds neutral through it
        mid = (res.t > 20) & (res.t < 26)
        assert np.abs(res.x[mid] - params.neutral_pose).max() < 0.01


def test_a_negated_fz_warns_and_is_cued(tmp_path, capsys):
    from motionbase.cueing.flight import write_flight_csv

    fl = run_jsbsim("c172_takeoff_climb_turn", rate=50, end=30)
    bad = tmp_path / "flipped.csv"
    write_flight_csv(bad, Flight(fl.t, fl.f * [1, 1, -1], fl.omega))
    out = tmp_path / "p.csv"
    assert main(["cue", "--input", str(bad), "--output", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.startswith("motionbase: warning:") and "column fz" in err and "flipped.csv" in err
    assert out.exists()
    assert main(["cue", "--input", str(bad), "--output", str(out), "--no-sign-check"]) == 0
    assert "warning" not in capsys.readouterr().err
    # with the attitude in the file the sign is checked against it: flipped is an error
    import csv

    rows = list(csv.reader(bad.open()))
    with (tmp_path / "att.csv").open("w") as fh:
        fh.write(",".join(rows[0] + ["phi", "theta"]) + "\n")
        for r in rows[1:]:
            fh.write(",".join(r + ["0.0", "0.05"]) + "\n")
    assert main(["cue", "--input", str(tmp_path / "att.csv"), "--output", str(out)]) == 2
    assert "cos(phi) cos(theta)" in capsys.readouterr().err


def test_f16_test_script_cues_and_checks(tmp_path, capsys):
    """JSBSim's f16_test rolls inverted and hits the ground at 128 s (1000 g for a few samples):
    cued as it is, with a warning, and the output passes check."""
    out = tmp_path / "f16.csv"
    argv = ["cue", "--jsbsim", "f16_test", "--params", "examples/limits.toml", "--output", str(out)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "crash or ground impact" in err
    assert main(["check", "--trajectory", str(out), "--params", "examples/limits.toml"]) == 0


@pytest.mark.parametrize("algorithm", ["classical", "mpc"])
@pytest.mark.parametrize("params_file", ["examples/limits.toml", "examples/stewart.toml"])
def test_an_input_alternating_on_every_sample_does_not_make_the_motion_zig_zag(params_file, algorithm):
    """10 s of +-10 m/s^2 and +-2 rad/s alternating on every sample (a simulator's frame-to-frame jitter
    gone wild, or garbage: the sampling's Nyquist frequency) on top of level flight: judged from the
    poses alone, the acceleration's change flips sign and back on at most 1 % of the samples per
    coordinate (the smooth-motion criterion; 0.00 % on all four). Without the two-sample mean in front
    of the input smoothing the roll and pitch zig-zagged on 84 % of that segment's samples with the
    classical washout and 97-98 % with the MPC, on both machines (the rotational channels' jerk has
    the input in it; the guard only kept it inside jerk_max)."""
    from motionbase.cueing.compare import cue_with
    from motionbase.machines import load_machine_params, machine_for
    from motionbase.motion import sign_flip_share

    params = load_machine_params(params_file)
    fl = flight_with(12.0, 100.0)
    t = fl.t
    sign = np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)[:, None]
    on = ((t >= 1.0) & (t < 11.0))[:, None]
    f = fl.f + on * sign * 10.0
    w = fl.omega + on * sign * 2.0
    res, _ = cue_with(algorithm, params, Flight(t, f, w, "alternating"))
    machine = machine_for(params)
    flips = sign_flip_share(res.t, res.x, machine.jerk_max)
    assert flips.max() <= 0.01, flips
