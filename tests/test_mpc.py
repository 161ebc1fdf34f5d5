"""The optimal (MPC) cueing: its QP against a second solver and the KKT conditions, limits it must
keep (pose, leg speed), the perceived-error metric against a hand computation, the fallback."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import flight_with

from motionbase.cli import main
from motionbase.cueing import Flight
from motionbase.cueing.compare import perceived_error
from motionbase.cueing.flight import level_flight, write_flight_csv
from motionbase.cueing.mpc import MPCCueing, MPCError, MPCSettings, load_mpc_settings, mpc_cue_flight
from motionbase.cueing.perception import OTOLITH
from motionbase.kinematics import inverse_kinematics
from motionbase.params import Parameters, load_params
from motionbase.workspace import build_workspace, check_motion, check_poses

LIMITS = "examples/limits.toml"
G = 9.81


def _qp(m: MPCCueing):
    """The QP of the last update as dense arrays: min 1/2 x'Hx + g'x, bl <= [I; A] x <= bu."""
    n = m.n
    M = np.vstack([np.eye(n), m._A])
    return m._H.copy(), m._g.copy(), M, m._bl.copy(), m._bu.copy()


@pytest.fixture(scope="module")
def limited():
    return load_params(LIMITS)


def test_qp_solution_matches_osqp_and_satisfies_kkt(limited):
    """From random states and inputs the DAQP solution equals OSQP's on the same QP (a different
    algorithm: ADMM) and meets the KKT conditions with DAQP's multipliers."""
    import daqp
    import osqp
    from scipy import sparse

    rng = np.random.default_rng(3)
    s = MPCSettings(horizon=0.6, step=0.1, blocks=(1, 1, 2, 2), constrained_steps=3)
    m = MPCCueing(limited, s, dt=0.01)
    for trial in range(6):
        m.reset()
        m.x = m.xn + rng.uniform(-1, 1, 3) * np.array([0.08, 0.15, 0.15])
        m.v = rng.uniform(-1, 1, 3) * np.array([0.2, 0.3, 0.3])
        m.xi = rng.normal(0, 0.5, m.npz)
        f = np.array([rng.normal(0, 3), rng.normal(0, 3), -G + rng.normal(0, 2)])
        w = rng.normal(0, 0.3, 3)
        m._update(f, w)
        H, g, M, bl, bu = _qp(m)
        x, _, flag, info = daqp.solve(m._H, m._g, m._A, m._bu, m._bl, m._sense)
        assert flag in (1, 2)
        big = np.abs(bu) >= 1e29
        lo = np.where(np.abs(bl) >= 1e29, -np.inf, bl)
        hi = np.where(big, np.inf, bu)
        solver = osqp.OSQP()
        solver.setup(P=sparse.csc_matrix(np.triu(H)), q=g, A=sparse.csc_matrix(M), l=lo, u=hi, verbose=False,
                     eps_abs=1e-10, eps_rel=1e-10, max_iter=200000, polishing=True)
        ref = solver.solve()
        assert ref.info.status == "solved", ref.info.status
        scale = 1.0 + np.abs(ref.x).max()
        assert np.allclose(x, ref.x, atol=1e-5 * scale), (trial, np.abs(x - ref.x).max())
        # KKT: H x + g + M' lam = 0, lam > 0 only on upper-active rows, < 0 only on lower-active rows
        lam = np.asarray(info["lam"])
        assert np.abs(H @ x + g + M.T @ lam).max() < 1e-6 * (1 + np.abs(g).max())
        r = M @ x
        assert np.all(r <= hi + 1e-7) and np.all(r >= lo - 1e-7)
        assert np.all((lam <= 1e-9) | (np.abs(r - hi) < 1e-6))
        assert np.all((lam >= -1e-9) | (np.abs(r - lo) < 1e-6))


def test_sustained_surge_beyond_the_tilt_drives_pitch_to_its_limit_and_holds_it():
    """0.6 g of sustained surge would need 37 deg of tilt: more than the certified pose region of
    examples/limits.toml with legs of 0.9-1.7 m gives (30 deg). The MPC pitches nose up (psi < 0,
    docs/model.md) to the region's limit, holds it while the demand lasts, never beyond it, every
    pose inside the workspace."""
    params = dataclasses.replace(load_params(LIMITS), length_range=np.array([0.9, 1.7]))
    fl = flight_with(30.0, fx=lambda t: np.where(t > 1.0, 0.6 * G, 0.0))
    res, m = mpc_cue_flight(params, fl)
    psi = res.x[:, 2]
    held = (res.t > 12.0) & (res.t < 30.0)
    # the region's pitch limit at the heave and roll held: the largest of the lower bounds its rows
    # lo <= P (x - x_n) <= hi put on psi there (a box cut by an octahedron: not the box's own bound)
    reg, xn = m.region, m.xn
    at = np.r_[res.x[held].mean(0)[:2], xn[2]]
    a, r = reg.P[:, 2], reg.P @ (at - xn)
    lo = xn[2] + max(((reg.hi[i] if a[i] < 0 else reg.lo[i]) - r[i]) / a[i] for i in np.flatnonzero(a))
    # (the rows' bound may be the box's face itself: equal but for rounding)
    assert reg.box_lo[2] <= lo + 1e-12 and reg.contains(np.r_[at[:2], lo + 1e-9], xn)[0]
    assert -math.asin(0.6) < lo < -0.1                       # a real pitch range, less than 37 deg
    # never beyond it but by the jerk-limited approach between the plan's grid points (0.1 s apart):
    # the first move is bounded by a sample's jerk, so the next sample's pose is a soft row now
    # (measured 8.8e-5 rad at 0.5 g on the region about the neutral pose alone, 2.4e-4 rad at 0.6 g on
    # the larger region of a centre searched: 0.05 % of the pitch half-width; before the jerk limit a
    # hard row held it to DAQP's tolerance)
    assert psi.min() >= lo - 5e-4
    assert np.all(psi[held] < lo + 0.05 * abs(lo))           # at the limit and held there
    assert check_poses(build_workspace(params), res.x).feasible.all()
    assert m.failures == 0


def test_fast_roll_demand_meets_the_leg_speed_limit_exactly():
    """A 60 deg/s roll-rate demand: unlimited, the MPC's answer moves a leg at ~0.12 m/s; with
    speed_max = 0.08 m/s its own output (before any guard) keeps every leg at or below it, by IK leg
    rates computed separately, and uses the limit (it binds, within the 2 % margin)."""
    vmax = 0.08
    params = dataclasses.replace(Parameters(), speed_max=vmax)
    fl = flight_with(6.0, p=lambda t: np.where((t > 1.0) & (t < 1.6), math.radians(60.0), 0.0))
    m = MPCCueing(params, dt=0.01)
    X, DX = [], []
    for n in range(fl.t.size):
        x, dx, _ = m.step(fl.f[n], fl.omega[n], 0.01)
        X.append(x.copy())
        DX.append(dx.copy())
    k = inverse_kinematics(params, np.array(X), np.array(DX))
    peak = np.abs(k.dq).max()
    assert peak <= vmax * (1 + 1e-6), peak
    assert peak >= 0.95 * vmax * 0.98, peak
    assert m.failures == 0


def test_perceived_error_of_a_surge_step_matches_the_hand_computation():
    """A 1 m/s^2 surge step from t = 0 that the platform does not render: the error is the otolith's
    step response, ``K (1 - (tau_L - tau_a)/(tau_L - tau_s) e^(-t/tau_L) - (tau_s - tau_a)/(tau_s -
    tau_L) e^(-t/tau_s))``, whose RMS over 20 s over the 0.17 m/s^2 threshold is computed here."""
    t = np.arange(0, 20.0, 0.01)
    f_air = np.tile([0.0, 0.0, -G], (t.size, 1))
    f_air[:, 0] = 1.0
    f_sim = np.tile([0.0, 0.0, -G], (t.size, 1))
    w = np.zeros((t.size, 3))
    thr = np.array([0.17, 0.17, 0.28, 0.05, 0.06, 0.045])
    err, _, _ = perceived_error(t, f_air, w, f_sim, w, thr, g=G)
    K, ta, tL, ts = OTOLITH["K"], OTOLITH["tau_a"], OTOLITH["tau_L"], OTOLITH["tau_s"]
    y = K * (1 - (tL - ta) / (tL - ts) * np.exp(-t / tL) - (ts - ta) / (ts - tL) * np.exp(-t / ts))
    hand = math.sqrt(np.mean(y**2)) / 0.17
    assert err[0] == pytest.approx(hand, rel=1e-9)
    assert np.all(err[1:] == 0)


def test_a_failing_solver_applies_the_shifted_previous_plan_then_returns_to_neutral(monkeypatch, limited):
    import daqp

    fl = flight_with(12.0, fx=lambda t: np.where(t > 0.5, 2.0, 0.0))
    m = MPCCueing(limited, dt=0.01)
    for n in range(150):
        m.step(fl.f[n], fl.omega[n], 0.01)
    plan = m.plan.copy()
    real = daqp.solve

    def broken(*a, **k):
        x, fval, _, info = real(*a, **k)
        return np.full_like(np.asarray(x), np.nan), fval, -4, info

    monkeypatch.setattr(daqp, "solve", broken)
    out = []
    for n in range(150, 1100):
        x, dx, ddx = m.step(fl.f[n], fl.omega[n], 0.01)
        out.append((x.copy(), dx.copy(), ddx.copy()))
        if n == 150:
            assert np.array_equal(ddx, plan[0:3])                # the plan as it was made
        if n == 165:
            assert np.array_equal(ddx, plan[3:6])                # shifted by its age (0.16 s: step 1)
    assert m.failures == 950 and m.statuses["iteration limit"] == 950
    X = np.array([o[0] for o in out])
    assert np.all(np.isfinite(X))
    assert np.abs(X[-1] - m.xn).max() < 1e-3                     # back at neutral once the plan ran out
    assert check_poses(build_workspace(limited), X).feasible.all()


@pytest.mark.parametrize("prediction, back", [("constant", 0.01), ("adaptive", 0.02)])
def test_hostile_inputs_never_leave_the_limits(limited, prediction, back):
    """NaN, infinite and absurd inputs (1e6 m/s^2, -1e5 rad/s for a second each) through the MPC and
    the guard: every output inside every limit of examples/limits.toml by the workspace's motion
    check, and the MPC's own plan near its region throughout and back inside it after them (the
    adaptive prediction's plan, expecting the noise to pass, moves harder: 1.7 % of a half-width out
    after them, measured; the guard holds the machine inside its limits either way)."""
    rng = np.random.default_rng(7)
    fl = level_flight(20.0, 100.0)
    f = fl.f + rng.normal(0, 30, fl.f.shape)
    w = fl.omega + rng.normal(0, 3, fl.omega.shape)
    f[200:210] = np.nan
    w[400:405] = np.inf
    f[600:700, 0] = 1e6
    w[800:900, 1] = -1e5
    res, m = mpc_cue_flight(limited, Flight(fl.t, f, w, "hostile"), MPCSettings(prediction=prediction))
    assert np.all(np.isfinite(res.x))
    viol, _ = check_motion(build_workspace(limited), res.x, res.dx, res.ddx)
    assert viol == []
    # the plan itself (before the guard) stays near its region throughout (within 10 % of a
    # half-width: 7 % measured while 1e6 m/s^2 is clipped to 10 g; its rows are exact penalties) and
    # is back in it, within 1 %, once the absurd inputs have passed. Unclipped they took it away for
    # good (pitch 12 rad), the guard holding the machine braked to the end; the NaN and inf samples
    # hold the last finite input (applying the previous plan open loop took it 1.2 half-widths out)
    assert m.clipped >= 200 and m.held_inputs == 15 and m.failures == 0
    assert m.region.contains(res.command[:, :3], m.xn, 0.1).all()
    assert m.region.contains(res.command[res.t > 12.0, :3], m.xn, back).all()


SHORT = """# a machine nobody tuned for: short stroke, slow and weak legs (issue 33)
[legs]
length_range = [1.30, 1.70]
force_range = [-4000.0, 7000.0]
speed_max = 0.45
"""


@pytest.mark.parametrize("prediction", ["constant", "adaptive"])
def test_hostile_steps_on_a_short_machine_keep_every_limit_without_chatter(tmp_path, prediction):
    """+-1 g steps in fx and fy (+-0.5 g in fz) and +-60 deg/s rate steps of random lengths, a 30 m/s^2
    fy spike every 0.37 s and a chirp on top, cued by the MPC on the short, slow machine, whose plans
    the guard has to hold back for most of the flight: every output inside every limit (the
    workspace's motion check) and, from the poses alone, the acceleration's change flipping sign and
    back on at most 1 % of the samples per coordinate (9-13 % before the guard's held release)."""
    from motionbase.machines import load_machine_params, machine_for
    from motionbase.machines.rph3.margins import build_workspace as build_rph3_workspace
    from motionbase.motion import sign_flip_share

    (tmp_path / "short.toml").write_text(SHORT)
    params = load_machine_params(tmp_path / "short.toml")
    rng = np.random.default_rng(5)
    fl = level_flight(20.0, 100.0)
    f, w, t = fl.f.copy(), fl.omega.copy(), fl.t
    k = 0
    while k < t.size:
        d = int(rng.integers(20, 150))
        f[k:k + d] += rng.choice([-1, 1], 3) * np.array([G, G, G / 2]) * rng.uniform(0.3, 1.0, 3)
        w[k:k + d] += rng.choice([-1, 1], 3) * math.radians(60)
        k += d
    f[np.floor(t / 0.37) != np.floor((t - 0.01) / 0.37), 1] += 30.0
    chirp = np.sin(2 * np.pi * (0.05 * t + 0.5 * (48 - 0.05) / 20 * t ** 2))
    f[:, 0] += 3 * chirp
    w[:, 0] += 0.5 * chirp
    res, _ = mpc_cue_flight(params, Flight(t, f, w, "hostile steps"), MPCSettings(prediction=prediction))
    assert (res.guarded[:t.size] != 0).mean() > 0.5     # the guard held the plans back most of the time
    viol, _ = check_motion(build_rph3_workspace(params), res.x, res.dx, res.ddx)
    assert viol == []
    flips = sign_flip_share(res.t, res.x, machine_for(params).jerk_max)
    assert flips.max() <= 0.01, flips


@pytest.mark.parametrize("params_file", [LIMITS, "examples/stewart.toml"])
def test_the_relinearised_plan_predicts_what_the_pilot_perceives_from_a_tilted_pose(params_file):
    """The condensed prediction of the weighted perceived error the QP minimises
    (``L_m M + L_z z0 + L_xi xi + L_w (y0 - Y)``) against a step-by-step simulation of the same moves
    through the cockpit's nonlinear cues and the perception model, from a pose tilted 25 deg in roll
    and -15 deg in pitch: taken again at that pose the map predicts it to a few per cent of what the
    map at neutral misses (it has no d f_z / d phi at all: g (1 - cos 25 deg) = 0.9 m/s^2 unseen).
    First the closed form it differentiates (gravity's specific force in the tilted cockpit) against
    the cockpit's own kinematic chain at rest, at random poses."""
    from motionbase.cueing.mpc import _c2d, perception_model
    from motionbase.cueing.washout import CueingSettings
    from motionbase.machines import load_machine_params

    params = load_machine_params(params_file)
    rng = np.random.default_rng(7)
    errs = {}
    for relin in (False, True):
        m = MPCCueing(params, MPCSettings(relinearise=relin), 0.01)
        pl, z = m.plant, np.zeros(m.nd)
        for _ in range(50 if relin else 0):
            x = m.xn + rng.uniform(-0.6, 0.6, m.nd)
            f, w = pl.cues(x, z, z)
            assert np.allclose(pl.static_cues(x), np.r_[f, w], atol=1e-12)
        nd, N, D = m.nd, m.N, m.settings.step
        x0 = m.xn.copy()
        roll = 1 if nd == 3 else 3
        x0[roll], x0[roll + 1] = math.radians(25), math.radians(-15)
        m.x, m.v = x0, np.zeros(nd)
        z0 = np.r_[m.x - m.xn, m.v]
        if relin:
            m._relinearise(z0[:nd])
        M = rng.normal(0.0, 0.05, nd * m.nm)
        Y = np.tile(m._level, N)    # level flight
        pred = m._L_m @ M + m._L_z @ z0 + m._L_w @ (np.tile(m._y0, N) - Y)
        # the reference: the moves held over the model steps, the cues of each step's start, the
        # perception stepped exactly (zero-order hold over the step)
        Ap, Bp, Cp, _ = perception_model()
        Apd, Bpd = _c2d(Ap, Bp, D)
        U = (m._T @ M).reshape(N, nd)
        x, v, xi = m.x.copy(), m.v.copy(), np.zeros(Ap.shape[0])
        ref = []
        for k in range(N):
            f, w = m.plant.cues(x, v, U[k])
            xi = Apd @ xi + Bpd @ (np.r_[f, w] - Y[:6])
            ref.append(Cp @ xi)
            x, v = x + v * D + 0.5 * U[k] * D * D, v + U[k] * D
        thr = CueingSettings().thresholds
        errs[relin] = np.abs(pred - (np.array(ref) / thr).reshape(-1)).max()
    assert errs[True] < 0.1 * errs[False], errs


def test_the_plan_sees_its_input_through_its_own_smoothing(limited):
    """``mpc.input_smoothing_hz``: a unit step of f_x reaches the plan as the step response of the
    second-order Butterworth at that frequency (scipy's, of the analytic transfer function), sampled
    at the output period; 10 Hz by default, not the washout's 5 Hz."""
    from scipy import signal

    with pytest.raises(MPCError, match="mpc.input_smoothing_hz"):
        MPCSettings(input_smoothing_hz=0.0)
    for hz in (MPCSettings().input_smoothing_hz, 3.0):
        m = MPCCueing(limited, MPCSettings(input_smoothing_hz=hz), 0.01)
        z = np.zeros(12)
        got = []
        for _ in range(40):
            z = m._Ain @ z + m._Bin @ np.r_[1.0, 0, 0, 0, 0, 0]
            got.append(z[0])
        w = 2 * math.pi * hz
        _, want = signal.step(signal.lti([w * w], [1.0, math.sqrt(2.0) * w, w * w]), T=0.01 * np.arange(41))
        assert np.abs(np.array(got) - want[1:]).max() < 1e-9
    assert MPCSettings().input_smoothing_hz == 10.0


def test_settings_are_checked_and_read_from_the_cueing_toml(tmp_path):
    with pytest.raises(MPCError, match="mpc.blocks"):
        MPCSettings(blocks=(1, 2))
    with pytest.raises(MPCError, match="mpc.horizon"):
        MPCSettings(horizon=0.05)
    with pytest.raises(MPCError, match="mpc.prediction"):
        MPCSettings(prediction="psychic")
    p = tmp_path / "c.toml"
    p.write_text("[heave]\nomega = 3.0\n[mpc]\nhorizon = 1.0\nblocks = [2, 2, 2, 4]\n")
    s = load_mpc_settings(p)
    assert s.horizon == 1.0 and s.blocks == (2, 2, 2, 4) and s.steps == 10
    p.write_text("[mpc]\nhorizont = 1.0\n")
    with pytest.raises(MPCError, match="unknown key mpc.horizont"):
        load_mpc_settings(p)


def test_cli_compare_and_mpc_output_that_check_accepts(tmp_path, capsys):
    fl = flight_with(8.0, fx=lambda t: np.where(t > 1.0, 2.0, 0.0), p=lambda t: 0.2 * np.sin(2 * t))
    src = tmp_path / "f.csv"
    write_flight_csv(src, fl)
    out = tmp_path / "m.csv"
    assert main(["cue", "--input", str(src), "--params", LIMITS, "--algorithm", "mpc",
                 "--output", str(out), "--report", str(tmp_path / "one")]) in (0, None)
    assert "MPC:" in capsys.readouterr().out
    # no limiter: the motion figure's bottom panel is what the guard did, not an empty radius
    assert (tmp_path / "one" / "platform_motion.png").stat().st_size > 10000
    assert main(["check", "--trajectory", str(out), "--params", LIMITS]) in (0, None)
    rep = tmp_path / "rep"
    assert main(["cue", "--input", str(src), "--params", LIMITS, "--compare", "classical,mpc,mpc-oracle",
                 "--report", str(rep)]) in (0, None)
    text = capsys.readouterr().out
    assert "mpc-oracle" in text and "vs classical" in text
    data = json.loads((rep / "comparison.json").read_text())["algorithms"]
    assert set(data) == {"none", "classical", "mpc", "mpc-oracle"}
    for name in ("classical", "mpc", "mpc-oracle"):
        assert data[name]["within_limits"]
        assert data[name]["total_error"] < data["none"]["total_error"]   # better than standing still
    assert (rep / "perceived.png").stat().st_size > 10000


@pytest.mark.parametrize("argv, what", [
    (["--compare", "classical,magic", "--report", "{d}"], "unknown algorithm 'magic'"),
    (["--compare", "classical,mpc"], "--compare needs --report"),
    (["--prediction", "oracle", "--output", "{d}/o.csv"], "--prediction is for --algorithm mpc"),
])
def test_cli_refuses_bad_cueing_options_in_one_line(tmp_path, capsys, argv, what):
    src = tmp_path / "f.csv"
    write_flight_csv(src, level_flight(2.0, 50.0))
    argv = [a.replace("{d}", str(tmp_path)) for a in argv]
    assert main(["cue", "--input", str(src)] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and what in err[0]


def test_the_live_driver_runs_the_mpc_through_its_states(limited):
    """``motionbase live --algorithm mpc``'s driver: engage, run, fade and park as with the washout;
    every command inside every limit by the workspace's motion check; a surge pulse pitches nose up."""
    from motionbase.live.driver import Driver
    from motionbase.machines import machine_for

    m = machine_for(limited)
    d = Driver(m, rate=100.0, mpc=MPCSettings())
    out, states = [], []
    k_in = 0
    for i in range(int(25.0 * d.rate)):
        now = i * d.dt
        while k_in / 60.0 <= min(now, 12.0):
            t = k_in / 60.0
            d.feed(math.nan, (2.9 if 5 < t < 8 else 0.0, 0.0, -G), (0.3 if 6 < t < 7 else 0.0, 0.0, 0.0), t)
            k_in += 1
        out.append(d.tick(now)[:9].copy())
        states.append(d.state)
    out = np.array(out)
    assert [s for _, s in d.transitions] == ["engaging", "running", "fading", "parking", "parked"]
    np.testing.assert_allclose(out[-1, :3], m.park, atol=1e-9)
    viol, _ = check_motion(build_workspace(limited), out[:, :3], out[:, 3:6], out[:, 6:9])
    assert viol == []
    assert np.min(out[np.array(states) == 2, 2]) < -0.02
    assert d.cueing.failures == 0


def test_the_decaying_prediction_is_the_oracle_shown_a_decaying_flight(limited):
    """``prediction = "decay"``: one step from a held surge-and-pitch-rate input plans exactly as the
    oracle does when shown, by hand, that input relaxing to level flight as e^(-t_k / tau) at the
    horizon's step times; and differently from holding it (the prediction is used)."""
    g = limited.gravity
    f = np.array([2.0, -0.5, -g + 0.8])
    w = np.array([0.02, 0.08, -0.03])
    tau = 1.3
    outs = {}
    for name in ("decay", "oracle", "constant"):
        s = MPCSettings(prediction=name, prediction_tau=tau)
        m = MPCCueing(limited, s, 0.01)
        m.hold_input(f, w)
        if name == "oracle":
            tk = np.arange(s.steps) * s.step
            level = np.array([0.0, 0.0, -g, 0.0, 0.0, 0.0])
            m.future = level + np.exp(-tk / tau)[:, None] * (np.r_[f, w] - level)
        outs[name] = np.concatenate([v.copy() for v in m.step(f, w, 0.01)])
    assert np.allclose(outs["decay"], outs["oracle"], rtol=0, atol=1e-9), outs
    assert np.abs(outs["decay"] - outs["constant"]).max() > 1e-4
    with pytest.raises(MPCError, match="prediction_tau"):
        MPCSettings(prediction="decay", prediction_tau=0.0)


def test_the_adaptive_prediction_fits_each_channels_persistence_and_plans_with_it(limited):
    """``prediction = "adaptive"``: the AR(1) coefficient at the lag L fitted to the input as it comes
    is, against the analytic values, cos(2 pi f L) for a sine of frequency f (a sinusoid's lag-L
    autocorrelation; the input's smoothing shifts its phase and gain but not that ratio), 1 for a held
    deviation and near 0 for white noise; and one step then plans exactly as the oracle shown, by
    hand, each channel's deviation from level flight shrinking as rho^(t_k / L)."""
    g = limited.gravity
    s = MPCSettings(prediction="adaptive", prediction_lag=0.3, prediction_window=5.0)
    m = MPCCueing(limited, s, 0.01)
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 30.0, 0.01)
    hz = 0.5
    F = np.zeros((t.size, 3))
    F[:, 0] = 1.5 * np.sin(2 * np.pi * hz * t)        # f_x: a sine
    F[:, 1] = 0.8                                    # f_y: held off level
    F[:, 2] = -g + rng.normal(0.0, 2.0, t.size)      # f_z: white noise about level
    W = np.zeros((t.size, 3))
    W[:, 0] = 0.1 * np.sin(2 * np.pi * 1.3 * hz * t)   # p: a sine of another frequency
    m.hold_input(np.array([0.0, 0.0, -g]), np.zeros(3))
    for k in range(t.size):
        m.step(F[k], W[k], 0.01)
    rho = m.persistence()
    assert abs(rho[0] - math.cos(2 * np.pi * hz * 0.3)) < 0.03, rho
    assert abs(rho[3] - math.cos(2 * np.pi * 1.3 * hz * 0.3)) < 0.03, rho
    assert rho[1] > 0.999 and rho[2] < 0.1, rho
    assert rho[4] == 1.0 and rho[5] == 1.0        # q and r: no history (exactly level): held
    # the plan: the oracle shown lvl + rho^(t_k / L) (y_now - lvl) plans the same next move
    f, w = F[-1], W[-1]
    others = {}
    for name in ("oracle", "constant"):
        o = others[name] = MPCCueing(limited, dataclasses.replace(s, prediction=name), 0.01)
        for key in ("x", "v", "a", "xi", "_zin", "_lam", "plan"):
            setattr(o, key, getattr(m, key).copy())
    held = np.concatenate([v.copy() for v in others["constant"].step(f, w, 0.01)])
    oracle = others["oracle"]
    mine = np.concatenate([v.copy() for v in m.step(f, w, 0.01)])
    tk = np.arange(s.steps) * s.step
    level = np.array([0.0, 0.0, -g, 0.0, 0.0, 0.0])
    oracle.future = level + m.persistence()[None, :] ** (tk[:, None] / 0.3) * (m._zin[:6] - level)
    theirs = np.concatenate([v.copy() for v in oracle.step(f, w, 0.01)])
    assert np.allclose(mine, theirs, rtol=0, atol=1e-9), (mine, theirs)
    assert np.abs(mine - held).max() > 1e-4          # and not as holding the inputs does
    for key in ("prediction_lag", "prediction_window"):
        with pytest.raises(MPCError, match=key):
            MPCSettings(prediction="adaptive", **{key: -1.0})
