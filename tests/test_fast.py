"""Compiled leg forces, FK and forward dynamics against other engines, conservation and hand
calculations."""

import numpy as np
import pytest
from bodies import energy
from conftest import random_poses

from motionbase import MotionBaseModel, fast, inverse_kinematics, manoeuvre, noc
from motionbase.kinematics import NotConvergedError, SingularityError, task_jacobian
from motionbase.pinocchio_model import constrained_forward_dynamics
from motionbase.trajectory import MANOEUVRES


def _variants(params, other_params):
    return {"default": params, "massless": params.with_massless_legs(),
            "com0": params.with_platform_com([0.0, 0.0, 0.0]), "other": other_params}


def _motion(rng, n, params, angle=0.5):
    return random_poses(rng, n, params, angle), rng.normal(size=(n, 3)), 3 * rng.normal(size=(n, 3))


@pytest.mark.parametrize("which", ["default", "massless", "com0", "other"])
def test_batch_forces_equal_pinocchio_constraint_route(which, params, other_params):
    p = _variants(params, other_params)[which]
    x, dx, ddx = _motion(np.random.default_rng(1), 300, p)
    ref = MotionBaseModel(p).inverse_dynamics(x, dx, ddx)  # rnea + loop Jacobian + lstsq
    f = fast.leg_forces_batch(fast.build_model(p), x, dx, ddx)
    assert np.abs(f - ref).max() <= 1e-10 * np.abs(ref).max()


@pytest.mark.parametrize("name", MANOEUVRES)
def test_forces_equal_the_papers_matrix_noc_on_the_manoeuvres(name, params):
    traj = manoeuvre(name)
    f = fast.leg_forces_batch(fast.build_model(params), traj.x, traj.dx, traj.ddx)
    np.testing.assert_allclose(f, noc.leg_forces(params, traj), atol=1e-8)


@pytest.mark.parametrize("which", ["default", "other"])
def test_power_balance(which, params, other_params):
    """f . dq = d/dt (kinetic + potential energy), energies from the tests' own body formulas."""
    p = params if which == "default" else other_params
    lo, hi = p.heave_range
    times = np.linspace(0.05, 2.95, 31)

    def traj(tt):
        return manoeuvre("rph", heave=0.5 * (lo + hi), heave_range=(lo, hi), times=tt)

    tr = traj(times)
    f = fast.leg_forces_batch(fast.build_model(p), tr.x, tr.dx, tr.ddx)
    power = np.einsum("ni,ni->n", f, inverse_kinematics(p, tr.x, tr.dx).dq)
    d = 1e-3
    E = [energy(p, traj(times + s).x, traj(times + s).dx) for s in (-2 * d, -d, d, 2 * d)]
    dE = (8 * (E[2] - E[1]) - (E[3] - E[0])) / (12 * d)
    assert np.abs(power - dE).max() <= 1e-8 * np.abs(power).max()


def test_single_sample_by_hand_for_a_level_platform(params):
    p = params.with_massless_legs().with_platform_com([0.0, 0.0, 0.0])
    model = fast.build_model(p)
    data = model.create_data()
    h = 1.3
    f = fast.leg_forces(model, data, np.array([h, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    run = (p.base_side - p.platform_side) / np.sqrt(3)
    np.testing.assert_allclose(f, p.platform_mass * p.gravity / (3 * h / np.hypot(run, h)), rtol=1e-13)
    # heaving up at 2 m/s^2 adds m a / (3 cos beta)
    f = fast.leg_forces(model, data, np.array([h, 0.0, 0.0]), np.zeros(3), np.array([2.0, 0, 0]))
    np.testing.assert_allclose(f, p.platform_mass * (p.gravity + 2.0) / (3 * h / np.hypot(run, h)),
                               rtol=1e-13)


def test_single_sample_reuses_its_workspace_and_matches_pinocchio(params):
    """One workspace for every call; each call's result the caller's to keep (a fresh array, or the
    caller's own ``out``), and the forces Pinocchio's."""
    model = fast.build_model(params)
    data = model.create_data()
    mb = MotionBaseModel(params)
    x, dx, ddx = _motion(np.random.default_rng(3), 50, params)
    first = fast.leg_forces(model, data, x[0], dx[0], ddx[0])
    kept = first.copy()
    buf = np.empty(3)
    for i in range(50):
        out = fast.leg_forces(model, data, x[i], dx[i], ddx[i], out=buf)
        assert out is buf  # written where the caller asked, no new array
        assert fast.leg_forces(model, data, x[i], dx[i], ddx[i]) is not first
        np.testing.assert_array_equal(first, kept)   # an earlier result stays put
        np.testing.assert_allclose(out, mb.inverse_dynamics(x[i], dx[i], ddx[i])[0], atol=1e-9)
        np.testing.assert_allclose(data.J, task_jacobian(params, x[i])[0], atol=1e-12)


def test_pinocchio_single_sample_route(params, other_params):
    for p in (params, other_params):
        mb = MotionBaseModel(p)
        x, dx, ddx = _motion(np.random.default_rng(4), 40, p)
        ref = mb.inverse_dynamics(x, dx, ddx)
        got = np.array([mb.leg_forces_sample(x[i], dx[i], ddx[i]).copy() for i in range(40)])
        assert np.abs(got - ref).max() <= 1e-10 * np.abs(ref).max()


def test_tree_state_equals_the_numpy_ik(other_params):
    mb = MotionBaseModel(other_params)
    x, dx, ddx = _motion(np.random.default_rng(5), 30, other_params)
    Q, V, A = mb.tree_state(x, dx, ddx)
    q, v, a = np.zeros(12), np.zeros(12), np.zeros(12)
    for i in range(30):
        fast.tree_state(mb._fast_model, x[i], dx[i], ddx[i], mb._order, q, v, a)
        np.testing.assert_allclose(q, Q[i], atol=1e-13)
        np.testing.assert_allclose(v, V[i], atol=1e-12)
        np.testing.assert_allclose(a, A[i], atol=1e-11)


def test_fk_batch_and_single_invert_the_ik_with_rates(other_params):
    p = other_params
    rng = np.random.default_rng(6)
    n = 400  # a random walk: each pose near the one before, as in a control loop
    steps = rng.normal(scale=[0.003, 0.01, 0.01], size=(n, 3))
    x = np.array([np.mean(p.heave_range), 0.0, 0.0]) + np.cumsum(steps, 0)
    x[:, 0] = np.clip(x[:, 0], *p.heave_range)
    x[:, 1:] = np.clip(x[:, 1:], -0.5, 0.5)
    dx, ddx = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    k = inverse_kinematics(p, x, dx, ddx)
    model = fast.build_model(p)
    X, DX, DDX = fast.forward_kinematics_batch(model, k.q, k.dq, k.ddq)
    np.testing.assert_allclose(X, x, atol=1e-10)
    np.testing.assert_allclose(DX, dx, atol=1e-9)
    np.testing.assert_allclose(DDX, ddx, atol=1e-8)
    data = model.create_data()
    for i in range(n):
        fast.forward_kinematics_sample(model, data, k.q[i], k.dq[i], k.ddq[i])
        np.testing.assert_allclose(data.x, x[i], atol=1e-10)
        np.testing.assert_allclose(data.ddx, ddx[i], atol=1e-8)
        assert data.iterations <= 4


def test_fk_says_when_it_cannot_solve(params):
    model = fast.build_model(params)
    data = model.create_data()
    q0 = inverse_kinematics(params, np.array([1.2, 0.0, 0.0])).q[0]
    fast.forward_kinematics_sample(model, data, q0)
    with pytest.raises((NotConvergedError, SingularityError)):
        fast.forward_kinematics_sample(model, data, q0 + np.array([5.0, -0.5, 0.0]))  # no assembly
    assert not data.valid
    with pytest.raises((NotConvergedError, SingularityError), match="sample 1"):
        fast.forward_kinematics_batch(model, np.array([q0, q0 + [5.0, -0.5, 0.0]]), x0=[1.2, 0, 0])
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        fast.forward_kinematics_batch(model, np.ones((4, 2)))


def test_forward_dynamics_against_pinocchio_and_the_reduced_model(params, other_params):
    for p in (params, other_params):
        mb = MotionBaseModel(p)
        model = fast.build_model(p)
        data = model.create_data()
        x, dx, _ = _motion(np.random.default_rng(7), 20, p)
        f = 2000 * np.random.default_rng(8).normal(size=(20, 3))
        ref = noc.reduced_model(p, x, dx).task_acceleration(f)
        Q, V, _ = mb.tree_state(x, dx)
        for i in range(20):
            got = fast.task_acceleration(model, data, x[i], dx[i], f[i])
            np.testing.assert_allclose(got, ref[i], rtol=1e-9, atol=1e-9)
            pin_acc = constrained_forward_dynamics(mb.chain, Q[i], V[i], f[i])[mb.iv_task]
            np.testing.assert_allclose(got, pin_acc, rtol=1e-8, atol=1e-8)


def test_rk4_steps_follow_the_manoeuvre_under_its_own_forces(params):
    """Replay: forces of the RPH manoeuvre, held per step (midpoint), integrated by RK4."""
    traj = manoeuvre("rph", samples=3001)
    model = fast.build_model(params)
    data = model.create_data()
    mid = manoeuvre("rph", times=0.5 * (traj.t[1:] + traj.t[:-1]))
    f_mid = fast.leg_forces_batch(model, mid.x, mid.dx, mid.ddx)
    x, dx = traj.x[0].copy(), traj.dx[0].copy()
    dt = traj.t[1] - traj.t[0]
    for i in range(len(f_mid)):
        x, dx = (a.copy() for a in fast.rk4_step(model, data, x, dx, f_mid[i], dt))
    # piecewise-constant forces: O(dt^2) error; 1 ms steps give well under a millimetre
    assert np.abs(x - traj.x[-1]).max() < 1e-4


def test_model_is_immutable_and_inputs_are_checked(params):
    model = fast.build_model(params)
    with pytest.raises(ValueError):
        model.theta[0] = 1.0
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        fast.leg_forces_batch(model, np.ones((5, 4)))
    with pytest.raises(ValueError, match="out"):
        fast.leg_forces_batch(model, np.ones((5, 3)) * [1.2, 0, 0], out=np.empty((4, 3)))
    data = model.create_data()
    x = np.array([1.2, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"dx has shape \(2,\)"):
        fast.leg_forces(model, data, x, np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="x is a list"):
        fast.leg_forces(model, data, [1.2, 0.0, 0.0], np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"f has shape \(4,\)"):
        fast.task_acceleration(model, data, x, np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"q has shape \(3, 1\)"):
        fast.forward_kinematics_sample(model, data, np.ones((3, 1)))
