"""The cueing's shaper (motionbase.cueing.shaper) hands the guard a motion it passes: a motion that is one
constant-jerk segment a tick inside the boxes comes out bit for bit (a piecewise cubic written by hand
here), any motion comes out inside the boxes by its own finite differences, and the guard passes what the
shaper gives; the reach limiter's acceleration is its rate's derivative (central differences)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionbase.cueing.shaper import PRE_SHARE, MotionShaper, shape_motion
from motionbase.guard import PASS, guard_motion, motion_boxes
from motionbase.machines import load_machine_params, machine_for

ROOT = Path(__file__).resolve().parents[1]


def _stewart():
    return machine_for(load_machine_params(ROOT / "examples" / "stewart.toml"))


def _cubic_spline(dt: float, jerks: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, ...]:
    """Samples of a motion whose jerk is ``jerks[k]`` on tick ``k`` (N - 1, n), integrated in closed form."""
    N, n = jerks.shape[0] + 1, x0.size
    X, V, A = np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, n))
    X[0] = x0
    for k in range(N - 1):
        j = jerks[k]
        X[k + 1] = X[k] + V[k] * dt + A[k] * dt ** 2 / 2 + j * dt ** 3 / 6
        V[k + 1] = V[k] + A[k] * dt + j * dt ** 2 / 2
        A[k + 1] = A[k] + j * dt
    return X, V, A


def test_a_constant_jerk_motion_inside_the_boxes_passes_unchanged():
    m = _stewart()
    amax, jmax = motion_boxes(m)
    dt = 0.01
    rng = np.random.default_rng(3)
    # a jerk that changes every tick, inside half its box, and an acceleration kept small by sign changes
    jerks = 0.5 * jmax * np.sign(np.sin(np.arange(600)[:, None] * 0.21 + rng.uniform(0, 6, 6))) * 0.4
    X, V, A = _cubic_spline(dt, jerks, np.asarray(m.neutral, float))
    assert np.abs(A).max(0).max() < 0.9 * amax.min()
    t = dt * np.arange(X.shape[0])
    Xs, Vs, As, clip = shape_motion(m, t, X, V, A)
    assert not clip.any()
    np.testing.assert_allclose(Xs, X, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Vs, V, rtol=0, atol=1e-10)
    np.testing.assert_allclose(As, A, rtol=0, atol=1e-8)


def test_any_motion_comes_out_inside_the_boxes_and_the_guard_passes_it():
    """A sampled motion that is not one segment a tick (a sine and a step in acceleration, sampled at
    100 Hz from its continuous formula): the shaper's poses have second and third differences inside
    95 % of the boxes, and the guard passes every sample (none tracked)."""
    m = _stewart()
    amax, jmax = motion_boxes(m)
    dt = 0.01
    t = dt * np.arange(1000)
    n = m.n_dof
    w = 2 * np.pi * 0.7
    amp = np.array([0.02, 0.02, 0.02, 0.02, 0.02, 0.02])
    X = np.asarray(m.neutral, float) + amp * np.sin(w * t)[:, None] * (1 - np.exp(-t))[:, None]
    V = np.gradient(X, t, axis=0)
    A = np.gradient(V, t, axis=0)
    A[400:420] += 3.0          # an acceleration step the jerk box cannot give in one tick
    V[0] = A[0] = 0.0          # at rest at its start, where the guard starts
    Xs, Vs, As, clip = shape_motion(m, t, X, V, A)
    assert clip.any()
    d2 = np.abs(np.diff(Xs, 2, axis=0)) / dt ** 2
    d3 = np.abs(np.diff(Xs, 3, axis=0)) / dt ** 3
    assert np.all(d2 <= 0.95 * amax + 1e-9)
    assert np.all(d3 <= 0.95 * jmax + 1e-6)
    *_, codes = guard_motion(m, t, Xs, Vs, As)
    assert np.all(codes == PASS)
    # the sampled formula itself, handed to the guard directly, is tracked
    *_, raw = guard_motion(m, t, X, V, A)
    assert np.mean(raw != PASS) > 0.01
    assert n == 6


def test_the_streaming_shaper_is_the_batch_one():
    m = _stewart()
    dt = 0.01
    t = dt * np.arange(300)
    X = np.asarray(m.neutral, float) + 0.03 * np.sin(3 * t)[:, None]
    V = 0.09 * np.cos(3 * t)[:, None] * np.ones((1, 6))
    A = -0.27 * np.sin(3 * t)[:, None] * np.ones((1, 6))
    Xs, Vs, As, _ = shape_motion(m, t, X, V, A)
    s = MotionShaper(m, dt)
    s.reset(X[0], V[0], A[0])
    for k in range(1, t.size):
        x, v, a = s.step(X[k], V[k], A[k], t[k] - t[k - 1])
        assert np.array_equal(x, Xs[k]) and np.array_equal(v, Vs[k]) and np.array_equal(a, As[k])


def _into_the_knee(m):
    """A pose driven into the limiter's knee and back on the Stewart platform ``m``: surge and heave, a
    0.3 Hz sine of 0.3 m and 0.1 m at 500 Hz for 5 s; ``t`` and the poses, rates and accelerations (their
    differences)."""
    t = 0.002 * np.arange(2500)
    d = np.zeros((t.size, 6))
    d[:, 0] = 0.3 * np.sin(2 * np.pi * 0.3 * t)
    d[:, 2] = 0.1 * np.sin(2 * np.pi * 0.3 * t)
    X = np.asarray(m.neutral, float) + d
    V = np.gradient(X, t, axis=0)
    return t, X, V, np.gradient(V, t, axis=0)


def test_the_reach_limiters_acceleration_is_its_rates_derivative():
    """A pose driven into the knee and back (surge and heave, a 0.3 Hz sine of 0.3 m): where the limiter
    bends the motion, its rate and acceleration agree with central differences of its own poses and rates.
    The pose's own bend within 2 % of the acceleration's peak (without ``lam''`` it was off by 3 to 4 m/s^2
    on a drive). With the stopping look-ahead within 5 % where the pose moves (its rate above 5 % of its
    peak): its ``lam`` depends on the rate and the acceleration, whose expansion misses the jerk the limiter
    is not given, and at a reversal (3 % of the samples here) the stopping profile's braking direction
    turns (measured: 40 % of the peak there, for a sample or two; the last shaper makes the motion one
    constant-jerk segment a tick after it)."""
    from motionbase.cueing.reach import ReachLimiter
    from motionbase.cueing.washout6 import REACH_MARGIN

    m = _stewart()
    t, X, V, A = _into_the_knee(m)
    moving = (np.abs(V).max(1) >= 0.05 * np.abs(V).max())[2:-2]
    for braking, bound, where in ((None, 0.02, np.ones_like(moving)), (0.5, 0.05, moving)):
        lim = ReachLimiter(m, REACH_MARGIN, 0.7, braking)
        Xl, Vl, Al = lim.apply_batch(X, V, A)
        assert lim.active > 100
        gv = np.gradient(Xl, t, axis=0)[2:-2]
        ga = np.gradient(Vl, t, axis=0)[2:-2]
        assert np.abs(gv - Vl[2:-2]).max() < 0.02 * np.abs(Vl).max()
        assert np.abs(ga - Al[2:-2])[where].max() < bound * np.abs(Al).max(), braking


def test_the_reach_limiters_look_ahead_is_what_lets_the_guard_pass():
    """The same sine through the six-axis washout's chain (the shaper inside 90 % of the boxes, the
    limiter with its release, the last shaper), then the guard (an independent check: its own stopping
    profiles on the machine's kernel): with the stopping look-ahead the guard limits or brakes at most
    two thirds of the samples it does without (measured: 99 against 150 of 2,500)."""
    from motionbase.cueing.reach import ReachLimiter
    from motionbase.cueing.washout6 import REACH_MARGIN
    from motionbase.guard import BRAKE, LIMIT, guard_motion

    m = _stewart()
    t, X, V, A = _into_the_knee(m)
    X, V, A, _ = shape_motion(m, t, X, V, A, share=PRE_SHARE)
    acted = {}
    for braking in (None, 0.5):
        Xl, Vl, Al = ReachLimiter(m, REACH_MARGIN, 0.7, braking).apply_batch(X, V, A, t=t)
        codes = np.asarray(guard_motion(m, t, *shape_motion(m, t, Xl, Vl, Al, share=None)[:3])[-1])
        acted[braking] = int(np.isin(codes, (LIMIT, BRAKE)).sum())
    assert acted[0.5] <= 2 * acted[None] / 3, acted


def test_a_non_finite_target_still_makes_the_guard_brake():
    """The guard brakes on a non-finite target (motionbase.guard); with the shaper before it, too: a surge
    at 0.1 m/s whose target turns NaN stops within the hand bound of a jerk-limited stop,
    ``v t_j + v^2 / (2 a_b)`` with ``a_b`` half the acceleration box and ``t_j = a_max / j_max``, and comes
    to rest (the shaper's old finite coast was followed by the guard at 0.1 m/s to the workspace's edge)."""
    from motionbase.guard import BRAKE, Guard

    m = _stewart()
    n, dt, xn = m.n_dof, 0.002, np.asarray(m.neutral, float)
    amax, jmax = motion_boxes(m)
    g = Guard(m, dt, 0.02)
    g.reset(xn)
    s = MotionShaper(m, dt, share=None)
    s.reset(xn)
    codes, at_nan = [], None
    for k in range(1500):
        t = k * dt
        x, v, a = xn.copy(), np.zeros(n), np.zeros(n)
        x[0] += 0.1 * (t - 0.25) if t > 0.5 else 0.1 * t * t   # 0.2 m/s^2 for 0.5 s, then 0.1 m/s
        v[0], a[0] = (0.1, 0.0) if t > 0.5 else (0.2 * t, 0.2)
        if t > 1.0:
            x[:] = np.nan
            if at_nan is None:
                at_nan = float(g.x[0])
        g.step(np.concatenate(s.step(x, v, a)))
        codes.append(g.last_code)
    assert all(c == BRAKE for c in codes[-500:])
    assert g.dx[0] == 0.0
    bound = 0.1 * amax[0] / jmax[0] + 0.1 ** 2 / (2 * 0.5 * amax[0])
    assert 0.0 < g.x[0] - at_nan < bound, (g.x[0] - at_nan, bound)


def test_a_coarsely_sampled_motion_is_followed_stably():
    """A 0.1 Hz sine of 5 cm sampled at 2 Hz (its rate and acceleration from the formula, so not one
    segment a tick): the shaper without boxes stays within 5 mm of it over 100 s (``w dt`` = 6.3 at the
    2 Hz bandwidth: its error grew 1.7 times a tick, to 1e8 m)."""
    m = _stewart()
    t = 0.5 * np.arange(200)
    w = 2 * np.pi * 0.1
    X = np.asarray(m.neutral, float) + 0.05 * np.sin(w * t)[:, None]
    V = 0.05 * w * np.cos(w * t)[:, None] * np.ones((1, 6))
    A = -0.05 * w * w * np.sin(w * t)[:, None] * np.ones((1, 6))
    Xs, *_ = shape_motion(m, t, X, V, A, share=None)
    assert np.abs(Xs - X).max() < 5e-3, np.abs(Xs - X).max()


def test_the_reach_limiter_lets_a_pulled_in_pose_go_as_a_first_order_lag():
    """A surge held far beyond the reach (pulled in to ``lam0``), then at once well inside the knee, at
    rest: with the samples' times given, the limited surge rises back as ``lam(t) = 1 + (lam0 - 1)
    exp(-t / release)`` times the pose (the hand formula of a first-order lag), at the rate and
    acceleration of that formula; a pull-in is never slowed (the pose far out is pulled in at once)."""
    from motionbase.cueing.reach import RELEASE_S, ReachLimiter
    from motionbase.cueing.washout6 import REACH_MARGIN

    m = _stewart()
    lim = ReachLimiter(m, REACH_MARGIN, 0.7)
    reach = lim.reach(np.eye(6)[0])
    dt = 0.01
    t = dt * np.arange(200)
    X = np.tile(np.asarray(m.neutral, float), (t.size, 1))
    X[:100, 0] += 2.0 * reach         # far out: pulled in
    X[100:, 0] += 0.3 * reach         # well inside the knee
    Z = np.zeros_like(X)
    Xl, Vl, Al = lim.apply_batch(X, Z, Z, None, t)
    assert Xl[0, 0] - m.neutral[0] < reach            # pulled in at once, from the first sample
    lam0 = (Xl[99, 0] - m.neutral[0]) / (2.0 * reach)
    s = t[100:] - t[99]
    lam = 1.0 + (lam0 - 1.0) * np.exp(-s / RELEASE_S)
    np.testing.assert_allclose(Xl[100:, 0] - m.neutral[0], lam * 0.3 * reach, rtol=1e-12)
    np.testing.assert_allclose(Vl[100:, 0], (1.0 - lam) / RELEASE_S * 0.3 * reach, rtol=1e-9)
    assert lam[0] < 0.7 and lam[-1] > 0.99
