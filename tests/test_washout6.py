"""The Stewart platform's six-axis classical washout (motionbase.cueing.washout6) against independent
references: SciPy's linear simulation of the same filter chains (surge, sway, heave, roll, yaw
onsets), the rates and accelerations as derivatives of the motion, the tilt's steady state felt at
the head (the cockpit model), the streaming and offline paths, the guard, the CLI and the live driver."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from motionbase.cueing.flight import Flight
from motionbase.cueing.washout import CueingSettings
from motionbase.cueing.washout6 import MotionCueing6, cue_flight6
from motionbase.machines.stewart6 import load_stewart
from motionbase.machines.stewart6.cockpit import simulated_cues
from motionbase.machines.stewart6.workspace import margins_batch

STEWART = Path(__file__).resolve().parents[1] / "examples" / "stewart.toml"
G = 9.81


@pytest.fixture(scope="module")
def sp():
    return load_stewart(STEWART)


def _flight(t, **ch):
    f = np.zeros((t.size, 3))
    f[:, 2] = -G
    w = np.zeros((t.size, 3))
    for k, v in ch.items():
        i = "fx fy fz p q r".split().index(k)
        (f if i < 3 else w)[:, i % 3] += v
    return Flight(t, f, w)


def _smooth(s: CueingSettings):
    ws = 2 * math.pi * s.input_smoothing_hz
    return [ws * ws], [1.0, math.sqrt(2.0) * ws, ws * ws]


def _series(*tfs):
    num, den = [1.0], [1.0]
    for n, d in tfs:
        num, den = np.polymul(num, n), np.polymul(den, d)
    return num, den


def test_onsets_match_scipy_linear_simulation(sp):
    """Small inputs (below the soft limits' knee), tilt coordination off: each axis is a linear
    chain (smoothing, gain, high-pass), simulated by SciPy from its transfer function."""
    s = CueingSettings(tilt_gain=1e-12)
    dt = 0.002
    t = np.arange(0.0, 12.0, dt)
    bump = np.where((t > 1) & (t < 4), np.sin(math.pi * (t - 1) / 3) ** 2, 0.0)
    num_s, den_s = _smooth(s)
    hp3 = lambda w, z, wb: ([1, 0, 0, 0], np.polymul([1, 2 * z * w, w * w], [1, wb]))  # noqa: E731
    hp2 = ([1, 0, 0], [1, 2 * s.rotation_zeta * s.rotation_omega, s.rotation_omega ** 2])
    cases = [  # input channel, amplitude, platform axis, sign (platform axes), chain, which output
        ("fx", 0.8, 0, 1.0, hp3(s.translation_omega, s.translation_zeta, s.translation_omega_b), "ddx"),
        ("fy", 0.8, 1, -1.0, hp3(s.translation_omega, s.translation_zeta, s.translation_omega_b), "ddx"),
        ("fz", 1.0, 2, -1.0, hp3(s.heave_omega, s.heave_zeta, s.heave_omega_b), "ddx"),
        ("p", 0.2, 3, 1.0, hp2, "dx"),
        ("r", 0.2, 5, -1.0, hp2, "dx"),
    ]
    for name, amp, axis, sign, hp, which in cases:
        gain = s.specific_force_gain if name.startswith("f") else s.rate_gain
        res = cue_flight6(sp, _flight(t, **{name: amp * bump}), s)
        n = t.size
        out = (res.command[:n, 12 + axis] if which == "ddx" else res.command[:n, 6 + axis])
        num, den = _series((num_s, den_s), hp)
        _, y, _ = signal.lsim((gain * sign * np.asarray(num), den), amp * bump, t)
        peak = np.abs(y).max()
        assert peak > 0.02 * amp
        # the washout holds each input over a sample (RK4 inside it): a sample's delay at most
        assert np.abs(out[1:] - y[:-1]).max() < 0.02 * peak, name


def test_rates_and_accelerations_are_the_motion_s_derivatives(sp):
    dt = 0.002
    t = np.arange(0.0, 16.0, dt)
    smooth = lambda a, b: np.where((t > a) & (t < b), np.sin(math.pi * (t - a) / (b - a)) ** 2, 0.0)  # noqa: E731
    fl = _flight(t, fx=2.0 * smooth(1, 5), fy=-1.5 * smooth(3, 7), fz=1.0 * smooth(6, 8),
                 p=0.3 * smooth(8, 10), q=-0.2 * smooth(9, 11), r=0.4 * smooth(10, 13))
    C = cue_flight6(sp, fl).command
    for j in range(6):
        rate = np.gradient(C[:, j], dt)
        acc = np.gradient(C[:, 6 + j], dt)
        assert np.abs(rate - C[:, 6 + j])[2:-2].max() < 1e-3 * max(1e-3, np.abs(C[:, 6 + j]).max()) + 1e-6
        assert np.abs(acc - C[:, 12 + j])[2:-2].max() < 1e-2 * max(1e-3, np.abs(C[:, 12 + j]).max()) + 1e-5


def test_the_cockpit_model_is_the_head_s_motion_by_finite_differences(sp):
    """simulated_cues (batched) against a route that differentiates nothing analytically: the head's
    position ``p + R(theta) r_H`` and the rotation along a smooth six-axis motion, differentiated by
    central differences (step 1e-4 s): ``f = R^T (d2 p_H - g)`` and the body rates from
    ``R^T dR = [omega_b]x``, both in aircraft axes (x, -y, -z of the platform's)."""
    from motionbase.machines.stewart6.kinematics import rotation

    amp = np.array([0.1, -0.08, 0.06, 0.2, -0.15, 0.25])
    om = np.array([1.3, 0.7, 2.1, 1.1, 1.7, 0.9])
    ph = np.array([0.2, 1.0, -0.4, 0.5, 2.0, -1.2])
    x0 = np.asarray(sp.neutral_pose, float)

    def pose(t):
        return x0 + amp * np.sin(om * t + ph)

    ts = np.linspace(0.0, 4.0, 41)
    x = np.array([pose(t) for t in ts])
    dx = np.array([amp * om * np.cos(om * t + ph) for t in ts])
    ddx = np.array([-amp * om ** 2 * np.sin(om * t + ph) for t in ts])
    f, w = simulated_cues(sp, x, dx, ddx)
    h, head, g = 1e-4, sp.shared.head, sp.shared.gravity_vector
    flip = np.array([1.0, -1.0, -1.0])
    for k, t in enumerate(ts):
        Rs = [rotation(*pose(t + s * h)[3:]) for s in (-1, 0, 1)]
        ps = [pose(t + s * h)[:3] + Rs[i] @ head for i, s in enumerate((-1, 0, 1))]
        a = (ps[2] - 2 * ps[1] + ps[0]) / h ** 2
        S = Rs[1].T @ (Rs[2] - Rs[0]) / (2 * h)
        wb = np.array([S[2, 1], S[0, 2], S[1, 0]])
        np.testing.assert_allclose(f[k], flip * (Rs[1].T @ (a - g)), atol=2e-5)
        np.testing.assert_allclose(w[k], flip * wb, atol=1e-7)
    f1, w1 = simulated_cues(sp, x[7], dx[7], ddx[7])   # one sample (6,) gives one row
    assert f1.shape == (1, 3) and np.array_equal(f1[0], f[7]) and np.array_equal(w1[0], w[7])


def test_sustained_surge_is_felt_through_tilt(sp):
    """40 s of 2 m/s^2 forward: the platform washes the translation out and pitches nose up by
    asin(2/g), and the pilot's head (the cockpit model, independent of the washout) feels 2 m/s^2."""
    t = np.arange(0.0, 40.0, 0.01)
    res = cue_flight6(sp, _flight(t, fx=np.where(t > 1, 2.0, 0.0)))
    n = t.size - 1
    x = res.x[n]
    assert abs(x[4] + math.asin(2.0 / G)) < 2e-3 and np.abs(x[:3] - sp.neutral_pose[:3]).max() < 5e-3
    f, w = simulated_cues(sp, res.x[n], res.dx[n], res.ddx[n])
    assert abs(f[0, 0] - 2.0) < 0.02 and abs(f[0, 2] + G) < 0.3


def test_streaming_is_the_offline_washout(sp):
    """The streaming washout alone is the offline one bit for bit (to 1e-12); with its shaper and limiter
    (what live runs) it is what the offline cueing hands the guard, within 1 um and 1 urad in pose (the
    offline motion's last shaper only makes it one constant-jerk segment a tick)."""
    t = np.arange(0.0, 6.0, 0.01)
    fl = _flight(t, fx=1.0 * np.sin(t), r=0.2 * np.sin(2 * t), p=0.1 * np.cos(t))
    res = cue_flight6(sp, fl)
    for reach, ref, cols, tol in ((False, res.command, slice(0, 18), 1e-12),
                                  (True, res.asked, slice(0, 6), 1e-6)):
        cue = MotionCueing6(sp, reach=reach)
        cue.reset(fl.f[0], fl.omega[0])
        worst = 0.0
        for n in range(1, t.size):
            f, w = np.ascontiguousarray(fl.f[n - 1]), np.ascontiguousarray(fl.omega[n - 1])
            x, dx, ddx = cue.step(f, w, 0.01)
            worst = max(worst, float(np.abs(np.concatenate([x, dx, ddx])[cols] - ref[n, cols]).max()))
        assert worst < tol, (reach, worst)


def test_a_hard_flight_stays_inside_every_limit(sp):
    """A violent six-axis flight: the washout alone leaves the workspace; after the guard every
    sample is inside every pose limit (the NumPy margins)."""
    t = np.arange(0.0, 30.0, 0.01)
    r = np.random.default_rng(3)
    noise = np.cumsum(r.normal(0, 0.4, (t.size, 6)), axis=0) * 0.01
    fl = _flight(t, fx=6 * np.sin(0.7 * t) + noise[:, 0], fy=5 * np.sin(1.3 * t), fz=8 * np.sin(0.9 * t),
                 p=1.0 * np.sin(2.1 * t), q=0.8 * np.sin(1.7 * t), r=1.2 * np.sin(0.5 * t))
    res = cue_flight6(sp, fl)
    raw = min(float(v.min()) for v in margins_batch(sp, res.command[:, :6]).values())
    worst = min(float(v.min()) for v in margins_batch(sp, res.x).values())
    assert raw < 0 <= worst
    assert np.count_nonzero(res.guarded) > 0


def test_bad_step_input_is_refused(sp):
    from motionbase.cueing.washout import CueingError

    cue = MotionCueing6(sp)
    with pytest.raises(CueingError, match="shape"):
        cue.step(np.zeros(2), np.zeros(3), 0.01)
    with pytest.raises(CueingError, match="dt > 0"):
        cue.step(np.zeros(3), np.zeros(3), 0.0)


def test_cli_cue_classical_and_live_driver(sp, tmp_path):
    from motionbase.cli import main
    from motionbase.cueing.flight import write_flight_csv
    from motionbase.live.driver import Driver
    from motionbase.machines import machine_for

    t = np.arange(0.0, 10.0, 0.01)
    src = tmp_path / "f.csv"
    write_flight_csv(src, _flight(t, fx=np.where((t > 2) & (t < 5), 2.5, 0.0), r=np.where(t > 6, 0.2, 0.0)))
    out = tmp_path / "m.csv"
    assert main(["cue", "--params", str(STEWART), "--input", str(src), "--output", str(out)]) in (0, None)
    assert main(["check", "--params", str(STEWART), "--trajectory", str(out)]) == 0
    d = Driver(machine_for(sp), rate=200.0)
    assert type(d.cueing).__name__ == "MotionCueing6"
    states = []
    for i in range(int(18 * 200)):
        now = i / 200
        if now < 6:
            d.feed(math.nan, (2.0 if 2 < now < 4 else 0.0, 0.0, -G), (0.0, 0.0, 0.1), now)
        d.tick(now)
        states.append(d.state)
    assert [s for _, s in d.transitions] == ["engaging", "running", "fading", "parking", "parked"]
    np.testing.assert_allclose(d.command[:6], d.machine.park, atol=1e-9)


def test_settings_for_surge_and_sway(tmp_path):
    from motionbase.cueing.washout import CueingError, load_settings

    p = tmp_path / "c.toml"
    p.write_text("[translation]\nomega = 3.0\nomega_b = 0.8\n")
    s = load_settings(p)
    assert s.translation_omega == 3.0 and s.translation_omega_b == 0.8
    assert dataclasses.replace(s, translation_zeta=0.7).translation_zeta == 0.7
    p.write_text("[translation]\nomega = -1\n")
    with pytest.raises(CueingError, match="translation.omega"):
        load_settings(p)


def test_cli_compare_classical_and_mpc_on_the_stewart_platform(sp, tmp_path, capsys):
    """``cue --compare classical,mpc --report DIR`` with a stewart6 file: on a surge pulse and a
    yaw-rate pulse both algorithms render surge and yaw better than the platform held still, inside
    every limit."""
    import json

    from motionbase.cli import main
    from motionbase.cueing.flight import write_flight_csv

    t = np.arange(0.0, 12.0, 0.02)
    src = tmp_path / "f.csv"
    write_flight_csv(src, _flight(t, fx=np.where((t > 2) & (t < 5), 2.5, 0.0),
                                  r=np.where((t > 6) & (t < 6.8), 0.3, 0.0)))
    rep = tmp_path / "rep"
    assert main(["cue", "--params", str(STEWART), "--input", str(src), "--compare", "classical,mpc",
                 "--report", str(rep)]) in (0, None)
    out = json.loads((rep / "comparison.json").read_text())["algorithms"]
    assert set(out) == {"none", "classical", "mpc"}
    for alg in ("classical", "mpc"):   # surge and yaw rendered (the classical tilt's false pitch costs q)
        assert out[alg]["within_limits"]
        for c in ("fx", "r"):
            assert out[alg]["channels"][c]["error"] < out["none"]["channels"][c]["error"]
    assert out["mpc"]["total_error"] < out["none"]["total_error"]
    assert (rep / "poses.png").stat().st_size > 20_000
    # one algorithm with --report: the report every machine writes (metrics.json), with the classical
    # washout's comparison metrics those of --compare and the platform held still's total beside them,
    # and its peak leg speed that of a finite difference of the NumPy IK's leg lengths along the motion
    from motionbase.machines.stewart6 import DOF_NAMES
    from motionbase.machines.stewart6.kinematics import inverse_kinematics
    from motionbase.tables import read_csv_columns

    one, motion = tmp_path / "one", tmp_path / "m.csv"
    assert main(["cue", "--params", str(STEWART), "--input", str(src), "--output", str(motion),
                 "--report", str(one)]) in (0, None)
    got = json.loads((one / "metrics.json").read_text())
    for k in ("total_error", "peak_leg_speed_m_s", "peak_leg_force_N"):
        assert got[k] == pytest.approx(out["classical"][k], rel=1e-12)
    assert got["within_limits"] is out["classical"]["within_limits"] is True
    assert got["held_still_total_error"] == pytest.approx(out["none"]["total_error"], rel=1e-12)
    cols = read_csv_columns(motion)
    q = np.array([inverse_kinematics(sp, x)["q"] for x in np.column_stack([cols[n] for n in DOF_NAMES])])
    dq = np.gradient(q, cols["t"], axis=0)
    assert np.abs(dq).max() == pytest.approx(got["peak_leg_speed_m_s"], rel=0.02)
    assert "perceived error" in capsys.readouterr().out
