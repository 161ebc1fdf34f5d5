import numpy as np
import pytest
from bodies import body_poses, body_velocities, energy, potential

from motionbase import noc
from motionbase.kinematics import inverse_kinematics, task_jacobian
from motionbase.params import Parameters
from motionbase.trajectory import MANOEUVRES, manoeuvre

P = Parameters()


def _random_motion(rng, n, params):
    lo, hi = params.heave_range
    x = np.column_stack([rng.uniform(lo + 0.02, hi - 0.02, n), rng.uniform(-0.5, 0.5, (n, 2))])
    return x, rng.normal(scale=0.6, size=(n, 3)), rng.normal(scale=0.6, size=(n, 3))


def _skew_vec(S):
    return 0.5 * np.stack([S[..., 2, 1] - S[..., 1, 2], S[..., 0, 2] - S[..., 2, 0],
                           S[..., 1, 0] - S[..., 0, 1]], -1)


@pytest.mark.parametrize("which", ["default", "other"])
def test_twists_from_N_match_finite_differences_of_body_poses(which, other_params):
    params = P if which == "default" else other_params
    rng = np.random.default_rng(21)
    x, dx, ddx = _random_motion(rng, 100, params)
    k = inverse_kinematics(params, x, dx, ddx)
    t = noc.body_twists(noc.natural_orthogonal_complement(params, k), k.dq)
    d = 1e-5
    (Rp, cp), (Rm, cm) = body_poses(params, x + d * dx), body_poses(params, x - d * dx)
    R0, _ = body_poses(params, x)
    omega_fd = _skew_vec((Rp - Rm) / (2 * d) @ np.swapaxes(R0, -1, -2))
    np.testing.assert_allclose(t[..., :3], omega_fd, atol=1e-8)
    np.testing.assert_allclose(t[..., 3:], (cp - cm) / (2 * d), atol=1e-8)


def test_dN_matches_finite_differences_of_N(other_params):
    rng = np.random.default_rng(4)
    x, dx, ddx = _random_motion(rng, 60, other_params)
    k = inverse_kinematics(other_params, x, dx, ddx)
    nc = noc.natural_orthogonal_complement(other_params, k)
    d = 1e-5

    def N_at(s):  # along x(t) = x + s dx + s^2/2 ddx
        xs, dxs = x + s * dx + 0.5 * s * s * ddx, dx + s * ddx
        return noc.natural_orthogonal_complement(other_params, inverse_kinematics(other_params, xs, dxs)).N

    fd = (8 * (N_at(d) - N_at(-d)) - (N_at(2 * d) - N_at(-2 * d))) / (12 * d)
    np.testing.assert_allclose(nc.dN, fd, atol=1e-7)
    # and eq. (42): N = N1 + N2 J
    np.testing.assert_allclose(nc.N, nc.N1 + nc.N2 @ nc.J, atol=1e-14)


@pytest.mark.parametrize("name", MANOEUVRES)
@pytest.mark.parametrize("which", ["default", "other", "massless"])
def test_power_balance_along_the_manoeuvres(name, which, other_params):
    params = {"default": P, "other": other_params, "massless": P.with_massless_legs()}[which]
    lo, hi = params.heave_range
    T = 3.0
    times = np.linspace(0.05, T - 0.05, 41)

    def traj(tt):
        return manoeuvre(name, period=T, heave=0.5 * (lo + hi), heave_range=(lo, hi), times=tt)

    tr = traj(times)
    f = noc.leg_forces(params, tr)
    power = np.einsum("ni,ni->n", f, inverse_kinematics(params, tr.x, tr.dx).dq)
    d = 1e-3

    def E(s):
        tt = traj(times + s)
        return energy(params, tt.x, tt.dx)

    dE = (8 * (E(d) - E(-d)) - (E(2 * d) - E(-2 * d))) / (12 * d)
    scale = np.abs(power).max()
    assert np.abs(power - dE).max() <= 1e-8 * scale


@pytest.mark.parametrize("which", ["default", "other"])
def test_statics_equal_virtual_work_on_the_potential(which, other_params):
    params = P if which == "default" else other_params
    rng = np.random.default_rng(8)
    x, _, _ = _random_motion(rng, 50, params)
    f = noc.leg_forces(params, x, np.zeros_like(x), np.zeros_like(x))
    d = 1e-3
    grad = np.empty_like(x)
    for c in range(3):
        e = np.zeros(3)
        e[c] = d
        grad[:, c] = (8 * (potential(params, x + e) - potential(params, x - e))
                      - (potential(params, x + 2 * e) - potential(params, x - 2 * e))) / (12 * d)
    # virtual work: J_x^T f = dV/dx
    Jx = task_jacobian(params, x)
    np.testing.assert_allclose(np.einsum("nji,nj->ni", Jx, f), grad, atol=1e-6)


def test_statics_by_hand_for_a_level_platform():
    params = P.with_massless_legs().with_platform_com([0.0, 0.0, 0.0])
    h = 1.2
    f = noc.leg_forces(params, np.array([h, 0.0, 0.0]), np.zeros(3), np.zeros(3))
    run = (params.base_side - params.platform_side) / np.sqrt(3)
    cos_beta = h / np.hypot(run, h)
    np.testing.assert_allclose(f, params.platform_mass * params.gravity / (3 * cos_beta), rtol=1e-12)


def test_reduced_model_reproduces_the_forces(other_params):
    rng = np.random.default_rng(9)
    x, dx, ddx = _random_motion(rng, 80, other_params)
    k = inverse_kinematics(other_params, x, dx, ddx)
    model = noc.reduced_model(other_params, x, dx)
    f = noc.leg_forces(other_params, x, dx, ddx)
    np.testing.assert_allclose(model.leg_forces(k.ddq), f, rtol=1e-10, atol=1e-8)
    # the mass matrix is symmetric positive definite and equals twice the kinetic energy form
    M = model.mass
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), atol=1e-9)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    w, v = body_velocities(other_params, x, dx)
    kinetic = energy(other_params, x, dx) - potential(other_params, x)
    np.testing.assert_allclose(0.5 * np.einsum("ni,nij,nj->n", k.dq, M, k.dq), kinetic, rtol=1e-10)
    # task coordinates: forward dynamics inverts inverse dynamics
    np.testing.assert_allclose(model.task_acceleration(f), ddx, atol=1e-9)


def test_ur5_newton_euler_assembly_equals_rnea():
    pin = pytest.importorskip("pinocchio")
    from example_robot_data import load

    model = load("ur5").model
    frames = []
    for j in range(1, model.njoints):
        Y = model.inertias[j]
        frames.append(model.addFrame(pin.Frame(f"com{j}", j, pin.SE3(np.eye(3), Y.lever),
                                               pin.FrameType.OP_FRAME)))
    data = model.createData()
    rng = np.random.default_rng(0)
    masses = np.array([model.inertias[j].mass for j in range(1, model.njoints)])
    for _ in range(20):
        q = pin.randomConfiguration(model)
        v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacements(model, data)
        N = np.empty((1, 6 * len(frames), model.nv))
        dN = np.empty_like(N)
        inertia = np.empty((1, len(frames), 3, 3))
        for b, (fid, j) in enumerate(zip(frames, range(1, model.njoints), strict=True)):
            LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            Jf = pin.getFrameJacobian(model, data, fid, LWA)
            dJf = pin.getFrameJacobianTimeVariation(model, data, fid, LWA)
            N[0, 6 * b:6 * b + 3], N[0, 6 * b + 3:6 * b + 6] = Jf[3:], Jf[:3]
            dN[0, 6 * b:6 * b + 3], dN[0, 6 * b + 3:6 * b + 6] = dJf[3:], dJf[:3]
            Rb = data.oMf[fid].rotation
            inertia[0, b] = Rb @ model.inertias[j].inertia @ Rb.T
        tau = noc.generalized_forces(masses, inertia, N, dN, v[None], a[None], model.gravity.linear)
        np.testing.assert_allclose(tau[0], pin.rnea(model, data, q, v, a), atol=1e-9)


@pytest.mark.parametrize("name", MANOEUVRES)
def test_replay_forces_through_forward_dynamics(name):
    T = 3.0

    def forces(t):
        return noc.leg_forces(P, manoeuvre(name, period=T, times=[t]))[0]

    ref = manoeuvre(name, period=T, samples=61)
    sim = noc.forward_dynamics(P, forces, ref.t, ref.x[0], ref.dx[0])
    assert np.abs(sim.x[:, 0] - ref.x[:, 0]).max() < 1e-6
    assert np.abs(sim.x[:, 1:] - ref.x[:, 1:]).max() < 1e-6


def test_fixed_step_rk4_replay():
    ref = manoeuvre("rph", samples=301)

    def forces(t):
        return noc.leg_forces(P, manoeuvre("rph", times=[t]))[0]

    sim = noc.forward_dynamics(P, forces, ref.t, ref.x[0], ref.dx[0], method="rk4")
    assert np.abs(sim.x - ref.x).max() < 1e-6
