"""The guard (motionbase.guard) judged the way a machine follows it: by the poses alone (their second
and third differences against acceleration_max and jerk_max), by the workspace's independent motion
check for every pose, leg-speed and leg-force limit, by the constant-jerk motion between the samples,
and its braking profile against Ruckig's."""

import math
from pathlib import Path

import numpy as np
import pytest

from motionbase.guard import BRAKE, OVERRIDE, PASS, TRACK, Guard, stop_profile, stop_state
from motionbase.machines import machine_for
from motionbase.machines.stewart6 import load_stewart
from motionbase.params import load_params
from motionbase.workspace import build_workspace, check_motion

ROOT = Path(__file__).resolve().parents[1]
LIMITS = ROOT / "examples" / "limits.toml"
STEWART = ROOT / "examples" / "stewart.toml"


def pose_differences(X: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations and jerks of a pose stream from its second and third differences alone."""
    return np.diff(X, 2, axis=0) / dt ** 2, np.diff(X, 3, axis=0) / dt ** 3


def within_motion_limits(machine, X: np.ndarray, dt: float, rel: float = 1e-6) -> None:
    acc, jerk = pose_differences(X, dt)
    A, J = machine.acceleration_max, machine.jerk_max
    assert np.all(np.abs(acc) <= A * (1 + rel)), np.abs(acc).max(0) / A
    assert np.all(np.abs(jerk) <= J * (1 + rel)), np.abs(jerk).max(0) / J


# ---------------------------------------------------------------------------- the braking profile
def test_stop_profile_equals_ruckigs_time_optimal_stop():
    """Ruckig (velocity interface, target at rest, the same acceleration and jerk limits) is the
    independent reference: the same duration and the same stopping distance."""
    from ruckig import ControlInterface, InputParameter, Ruckig, Trajectory

    rng = np.random.default_rng(5)
    otg, inp = Ruckig(1), InputParameter(1)
    inp.control_interface = ControlInterface.Velocity
    worst_d, worst_t = 0.0, 0.0
    for _ in range(2000):
        A, Jm = rng.uniform(0.3, 6.0), rng.uniform(3.0, 80.0)
        v0, a0 = rng.normal(0.0, 1.0), rng.uniform(-A, A)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [v0], [a0]
        inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1e3], [A], [Jm]
        traj = Trajectory(1)
        otg.calculate(inp, traj)
        p_end = traj.at_time(traj.duration)[0][0]
        s, t1, t2, t3 = stop_profile(v0, a0, A, Jm)
        d, v, a = stop_state(v0, a0, s, t1, t2, t3, Jm, math.inf)
        assert v == 0.0 and a == 0.0
        worst_d = max(worst_d, abs(d - p_end) / max(1.0, abs(p_end)))
        worst_t = max(worst_t, abs(t1 + t2 + t3 - traj.duration))
    assert worst_d < 1e-9 and worst_t < 1e-9


def test_stop_profile_by_finite_differences_keeps_its_boxes():
    """Sampled finely, the profile's own differences: rate and acceleration continuous, jerk inside
    the box, acceleration inside ``max(ab, |a0|)``, and at rest at the end."""
    rng = np.random.default_rng(8)
    for _ in range(200):
        ab, Jm = rng.uniform(0.5, 5.0), rng.uniform(5.0, 60.0)
        v0, a0 = rng.normal(0.0, 1.0), rng.uniform(-1.5 * ab, 1.5 * ab)
        s, t1, t2, t3 = stop_profile(v0, a0, ab, Jm)
        T = t1 + t2 + t3
        h = T / 4000 if T > 0 else 1e-3
        t = np.arange(0.0, T + 10 * h, h)
        X = np.array([stop_state(v0, a0, s, t1, t2, t3, Jm, tk) for tk in t])
        np.testing.assert_allclose(np.gradient(X[:, 0], h)[2:-2], X[2:-2, 1], atol=5 * Jm * h * h + 1e-9)
        assert np.abs(np.diff(X[:, 2])).max() <= Jm * h * (1 + 1e-9)
        assert np.abs(X[:, 2]).max() <= max(ab, abs(a0)) * (1 + 1e-12)
        assert X[-1, 1] == 0.0 and X[-1, 2] == 0.0


# ---------------------------------------------------------------------------- viability
def _hostile(rng, M, k, scale):
    n = M.n_dof
    T = np.zeros(3 * n)
    T[:n] = M.neutral + rng.normal(0.0, 1.0, n) * scale
    T[n:] = rng.normal(0.0, 3.0 if k % 2 else 0.3, 2 * n)
    if k % 97 == 0:
        T[k % (3 * n)] = (math.nan, math.inf, -math.inf, 1e6)[k % 4]
    return T


@pytest.mark.parametrize("rate", [100.0, 500.0])
def test_guard_keeps_every_limit_and_the_motion_limits_under_50000_random_targets(rate):
    """Random targets (poses, rates and accelerations far outside the machine, some NaN, inf, 1e6)
    on the paper's machine with every limit of examples/limits.toml: 0 commands outside the
    untightened limits (the workspace's own motion check: NumPy IK leg rates, batch forces), and the
    poses' own second and third differences inside acceleration_max and jerk_max."""
    params = load_params(LIMITS)
    M = machine_for(params)
    g = Guard(M, 1.0 / rate)
    rng = np.random.default_rng(1)
    X = np.empty((50_000, 9))
    for k in range(X.shape[0]):
        X[k] = g.step(_hostile(rng, M, k, np.array([0.3, 1.0, 1.0])))[:9]
    assert np.isfinite(X).all()
    violations, _ = check_motion(build_workspace(params), X[:, :3], X[:, 3:6], X[:, 6:9])
    assert not violations, [v.name for v in violations]
    within_motion_limits(M, X[:, :3], 1.0 / rate)
    assert np.all(np.abs(X[:, 6:9]) <= M.acceleration_max)


def test_guard_keeps_every_limit_of_the_stewart_platform_under_50000_random_targets():
    """The same on the Stewart platform of examples/stewart.toml, its limits checked by its NumPy
    margins, the leg rates of its batched NumPy Jacobian, and the leg forces of every command by the
    13 bodies' virtual power batched in NumPy (the regressor's ``Y pi``, not the compiled kernel the
    guard predicts with)."""
    from motionbase.machines.stewart6 import leg_forces_many
    from motionbase.machines.stewart6.kinematics import leg_rates_batch
    from motionbase.machines.stewart6.workspace import margins_batch

    sp = load_stewart(STEWART)
    M = machine_for(sp)
    g = Guard(M, 1.0 / 500)
    rng = np.random.default_rng(11)
    C = np.empty((50_000, 18))
    for k in range(len(C)):
        C[k] = g.step(_hostile(rng, M, k, np.r_[0.5, 0.5, 0.5, 1.0, 1.0, 1.0]))[:18]
    assert np.isfinite(C).all()
    X, D, A = C[:, :6], C[:, 6:12], C[:, 12:18]
    assert min(float(v.min()) for v in margins_batch(sp, X).values()) >= 0.0
    assert np.abs(leg_rates_batch(sp, X, D)).max() <= sp.shared.speed_max + 1e-12
    lo, hi = sp.shared.force_range
    f = leg_forces_many(sp, X, D, A)
    assert lo - 1e-6 <= f.min() and f.max() <= hi + 1e-6
    within_motion_limits(M, X, 1.0 / 500)


def test_between_the_samples_the_constant_jerk_motion_keeps_every_limit():
    """The motion a machine follows between two commands (the constant-jerk segment through both,
    ten points a tick) keeps every untightened limit too, leg forces from its own accelerations."""
    params = load_params(LIMITS)
    M = machine_for(params)
    dt = 1.0 / 100
    g = Guard(M, dt)
    rng = np.random.default_rng(4)
    C = np.empty((3000, 9))
    for k in range(len(C)):
        C[k] = g.step(_hostile(rng, M, k, np.array([0.3, 1.0, 1.0])))[:9]
    x, v, a = C[:-1, :3], C[:-1, 3:6], C[:-1, 6:9]
    jerk = (C[1:, 6:9] - a) / dt
    dense = []
    for s in np.linspace(0.1, 0.9, 9):
        h = s * dt
        dense.append(np.concatenate([x + v * h + a * h * h / 2 + jerk * h ** 3 / 6,
                                     v + a * h + jerk * h * h / 2, a + jerk * h], 1))
    D = np.concatenate(dense)
    violations, _ = check_motion(build_workspace(params), D[:, :3], D[:, 3:6], D[:, 6:9])
    assert not violations, [v.name for v in violations]


SHORT = """# a machine nobody tuned for: short stroke, slow and weak legs (issue 33)
[legs]
length_range = [1.30, 1.70]
force_range = [-4000.0, 7000.0]
speed_max = 0.45
"""


@pytest.mark.parametrize("rate", [100.0, 500.0])
def test_a_target_beyond_the_legs_speed_is_limited_without_chatter(rate, tmp_path):
    """A smooth target twice as fast as the short machine's 0.45 m/s legs allow (heave, roll and pitch
    sines) keeps the guard on its limits most of the time: every command inside every untightened
    limit (the workspace's own motion check) and, from the poses alone, the acceleration's change
    flipping sign and back on at most 1 % of the samples per coordinate (the smooth-motion criterion;
    riding the limit's boundary exactly on every tick made it zig-zag on 3 % at 100 Hz)."""
    from motionbase.machines import load_machine_params
    from motionbase.machines.rph3.margins import build_workspace as build_rph3_workspace
    from motionbase.motion import sign_flip_share

    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    params = load_machine_params(p)
    M = machine_for(params)
    dt = 1.0 / rate
    t = np.arange(0.0, 20.0, dt)
    amp, w = np.array([0.12, 0.25, 0.25]), 2 * np.pi * np.array([1.1, 0.8, 0.95])
    X = M.neutral + amp * np.sin(w * t[:, None])
    D, A = amp * w * np.cos(w * t[:, None]), -amp * w * w * np.sin(w * t[:, None])
    g = Guard(M, dt)
    C = np.empty((t.size, 9))
    codes = np.empty(t.size, int)
    for k in range(t.size):
        C[k] = g.step(np.r_[X[k], D[k], A[k]])[:9]
        codes[k] = g.last_code
    assert (codes > TRACK).mean() > 0.5          # held back by a limit most of the time
    violations, _ = check_motion(build_rph3_workspace(params), C[:, :3], C[:, 3:6], C[:, 6:9])
    assert not violations, [v.name for v in violations]
    within_motion_limits(M, C[:, :3], dt)
    flips = sign_flip_share(t, C[:, :3], M.jerk_max)
    assert flips.max() <= 0.01, flips


def test_the_short_machine_parks_after_its_guard_braked_it_against_a_leg_bound(tmp_path):
    """The live driver on the short machine at 200 Hz: a JSBSim elevator doublet at 60 Hz with a
    500 m/s^2 packet every 20th, cut for 3 s half-way (fading, parking, engaging again), then stopped.
    It parks and engages again, the stop parks at the park pose within 5 s, every command from its poses
    inside the motion limits. The guard's held rise of the tracker's share (after a brake, from 0)
    once held the machine at rest with a leg on its tightened bound, 4 cm above its park pose, braked
    for good (its blends towards rest left the bound); at rest nothing is ridden: the tracker's whole
    step is taken where it passes."""
    from motionbase.cueing import run_jsbsim
    from motionbase.live.driver import Driver
    from motionbase.machines import load_machine_params

    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    M = machine_for(load_machine_params(p))
    flight = run_jsbsim("c172_elevator_doublet", rate=60.0)
    rate = 200.0
    d = Driver(M, rate=rate, engage=2.0, park_after=2.0)
    t0, half = float(flight.t[0]), 0.5 * flight.duration
    stop_at = flight.duration + 2.0
    X, k, tick = [], 0, 0
    while not d.finished and tick < (stop_at + 5.0) * rate:
        now = tick / rate
        while k < len(flight.t) and flight.t[k] - t0 <= now:
            if not half <= flight.t[k] - t0 < half + 3.0:
                d.feed(float(flight.t[k]), tuple(flight.f[k]), tuple(flight.omega[k]), now)
                if k % 20 == 0:
                    d.feed(float(flight.t[k]) + 1e-3, (500.0, 0.0, -9.81), (0.0, 0.0, 0.0), now)
            k += 1
        if now >= stop_at:
            d.request("stop")
        d.tick(now)
        X.append(d.guard.x[:M.n_dof].copy())
        tick += 1
    states = [s for _, s in d.transitions]
    assert d.finished, (d.transitions, d.alarms, d.guard.x)
    assert states.count("parking") == 2 and states.count("running") == 2 and states[-1] == "parked", states
    assert not d.alarms
    assert np.allclose(d.guard.x[:M.n_dof], M.park, atol=1e-5)
    within_motion_limits(M, np.array(X), 1.0 / rate)


# ---------------------------------------------------------------------------- what it passes
def test_guard_passes_a_feasible_motion_bit_for_bit():
    params = load_params(None)
    g = Guard(machine_for(params), 0.002)
    t = np.arange(0, 6, 0.002)
    x = np.stack([1.2 + 0.05 * np.sin(t), 0.1 * np.sin(2 * t), 0.05 * np.cos(t) - 0.05], -1)
    dx = np.stack([0.05 * np.cos(t), 0.2 * np.cos(2 * t), -0.05 * np.sin(t)], -1)
    ddx = np.stack([-0.05 * np.sin(t), -0.4 * np.sin(2 * t), -0.05 * np.cos(t)], -1)
    g.reset(x[0])
    out = np.array([g.step(np.concatenate([x[k], dx[k], ddx[k]]))[:9].copy() for k in range(t.size)])
    # it starts moving (a jump in rate from rest): tracked until close, then joined (the offset faded
    # out over 0.25 s), then passed bit for bit
    first = int(np.argmax(np.all(out[:, :3] == x, axis=1)))
    assert first * 0.002 < 1.0 and g.counts[PASS] >= t.size - first and g.in_sync
    np.testing.assert_array_equal(out[first:, :3], x[first:])
    within_motion_limits(g.machine, out[:, :3], 0.002)


def test_guard_tracks_a_target_that_jumps_then_passes_it_again():
    """A feasible target that jumps 2 cm in heave (a late tick of a wall-clock ramp, a new source):
    the guard does not pass the jump through, the poses' differences stay inside the motion
    limits, the legs never move faster than speed_max, and the guard passes the target again once
    it has caught up, with no overshoot beyond 5 % of the jump."""
    from dataclasses import replace

    params = replace(load_params(None), speed_max=0.5)
    m = machine_for(params)
    g = Guard(m, 0.002)
    g.reset(m.neutral)
    T = np.r_[m.neutral, np.zeros(6)]
    assert g.step(T)[0] == m.neutral[0] and g.last_code == PASS
    T[0] += 0.02
    X = [g.x.copy()]
    for k in range(3000):
        g.step(T)
        X.append(g.x.copy())
        if k == 0:
            assert g.last_code == TRACK and abs(g.x[0] - m.neutral[0]) < m.jerk_max[0] * 0.002 ** 3
    X = np.array(X)
    within_motion_limits(m, X, 0.002)
    assert X[:, 0].max() - T[0] < 0.05 * 0.02
    assert g.in_sync and g.x[0] == T[0]


def test_guard_leg_speed_limit_binding_exactly():
    """A fast roll demand (1.5 rad/s) against speed_max = 0.3 m/s: the legs run up to the limit
    less the margin, never beyond; a braking tick (its acceleration turns at the jerk limit, so a
    leg may still speed up for a few ticks) within half the margin."""
    from dataclasses import replace

    params = replace(load_params(None), speed_max=0.3)
    m = machine_for(params)
    g = Guard(m, 0.002)
    g.reset(m.neutral)
    dq, codes = [], []
    for k in range(1500):
        t = k * 0.002
        T = np.array([1.2, 0.4 * math.sin(3.75 * t), 0.0, 0.0, 1.5 * math.cos(3.75 * t), 0.0,
                      0.0, -5.6 * math.sin(3.75 * t), 0.0])
        dq.append(np.abs(g.step(T)[12:15]).max())
        codes.append(g.last_code)
    dq, codes = np.array(dq), np.array(codes)
    assert 0.3 * 0.98 * 0.95 < dq.max() <= 0.3 * 0.99 + 1e-12
    assert dq[codes < BRAKE].max() <= 0.3 * 0.98 + 1e-12


# ---------------------------------------------------------------------------- it always brakes
def test_a_nan_target_brakes_to_rest_as_the_braking_profile_says():
    """Heave rising at 0.3 m/s, then NaN targets: the guard brakes (it does not coast) and comes to
    rest where the closed-form jerk-limited stop says (hand calculation: from rest in acceleration,
    v^2 / (2 a_b) + v a_b / (2 j) with a_b half the box)."""
    m = machine_for(load_params(None))
    dt = 0.002
    g = Guard(m, dt)
    g._S[:3], g._S[3:6], g._S[6:9] = (1.15, 0, 0), (0.3, 0, 0), (0, 0, 0)
    h0 = 1.15
    nan = np.full(9, math.nan)
    codes, v = [], []
    for _ in range(600):
        g.step(nan)
        codes.append(g.last_code)
        v.append(g.dx[0])
    assert set(codes) == {BRAKE}
    assert np.all(np.diff(v) <= 1e-12) and v[-1] == 0.0
    ab, jm, v0 = 0.5 * m.acceleration_max[0], m.jerk_max[0], 0.3
    assert g.x[0] - h0 == pytest.approx(v0 ** 2 / (2 * ab) + v0 * ab / (2 * jm), abs=1e-9)


def test_the_last_fallback_brakes_never_coasts():
    """At the top of the heave range rising at 0.5 m/s (a state no passing command leads to): every
    tick is braked or overridden, the rate falls every tick and the machine comes to rest; the
    overrides are counted."""
    m = machine_for(load_params(None))
    dt = 0.002
    g = Guard(m, dt)
    top = load_params(None).heave_range[1]
    g._S[:3], g._S[3:6], g._S[6:9] = (top - 0.0005, 0, 0), (0.5, 0, 0), (0, 0, 0)
    v = []
    for _ in range(300):
        g.step(np.array([top + 0.1, 0, 0, 0.5, 0, 0, 0, 0, 0]))
        assert g.last_code in (BRAKE, OVERRIDE)
        v.append(g.dx[0])
    v = np.array(v)
    assert np.all(np.diff(v)[v[:-1] > 0] < 0)
    assert v[-1] == 0.0 and g.counts[OVERRIDE] > 0
