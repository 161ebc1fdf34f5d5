import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from motionbase import kinematics as K
from motionbase.params import Parameters

P = Parameters()
ANGLE = np.deg2rad(30.0)

# batches of 50 poses across the paper's workspace (heave range x +-30 deg roll and pitch)
unit = st.floats(0.0, 1.0, allow_nan=False)
pose_batches = arrays(np.float64, (50, 3), elements=unit).map(
    lambda u: np.column_stack([1.0 + 0.4 * u[:, 0], ANGLE * (2 * u[:, 1:] - 1)])
)


@pytest.mark.parametrize("route", [K.forward_kinematics, K.forward_kinematics_paper])
@settings(max_examples=60, deadline=None)
@given(x=pose_batches)
def test_ik_then_fk_returns_the_pose(route, x):
    q = K.inverse_kinematics(P, x).q
    assert np.abs(route(P, q).x - x).max() < 1e-12


@pytest.mark.parametrize("route", [K.forward_kinematics, K.forward_kinematics_paper])
def test_warm_started_fk_follows_the_branch_of_a_trajectory(route):
    # wider than the paper's workspace, where leg lengths alone do not fix the pose
    rng = np.random.default_rng(17)
    x = np.column_stack([rng.uniform(1.0, 1.4, 2000), rng.uniform(-0.65, 0.65, (2000, 2))])
    # near a singularity two assemblies come arbitrarily close: keep well-conditioned poses
    x = x[K.raw_jacobian_condition(P, x) < 200]
    assert len(x) > 1900
    q = K.inverse_kinematics(P, x).q
    guess = x + rng.uniform(-5e-3, 5e-3, x.shape)
    assert np.abs(route(P, q, x0=guess).x - x).max() < 1e-12


@pytest.mark.parametrize("route", [K.forward_kinematics, K.forward_kinematics_paper])
def test_cold_fk_refuses_to_guess_between_assemblies(route):
    x = np.array([1.0, np.deg2rad(40), np.deg2rad(40)])
    q = K.inverse_kinematics(P, x).q
    with pytest.raises(K.AmbiguousAssemblyError, match="several poses"):
        route(P, q)
    np.testing.assert_allclose(route(P, q, x0=x + 0.02).x[0], x, atol=1e-12)


def test_fk_rates_both_routes_agree_with_ik(other_params):
    rng = np.random.default_rng(7)
    lo, hi = other_params.heave_range
    x = np.column_stack([rng.uniform(lo, hi, 400), rng.uniform(-0.6, 0.6, (400, 2))])
    dx, ddx = rng.normal(size=(400, 3)), rng.normal(size=(400, 3))
    k = K.inverse_kinematics(other_params, x, dx, ddx)
    for fk in (K.forward_kinematics(other_params, k.q, k.dq, k.ddq, x0=x + 0.01),
               K.forward_kinematics_paper(other_params, k.q, k.dq, k.ddq, x0=x - 0.01)):
        np.testing.assert_allclose(fk.x, x, atol=1e-12)
        np.testing.assert_allclose(fk.dx, dx, atol=1e-10)
        np.testing.assert_allclose(fk.ddx, ddx, atol=1e-9)


def _poly_pose(x0, v, a, j, t):
    t = float(t)
    return x0 + v * t + a * t**2 / 2 + j * t**3 / 6


def test_ik_rates_match_finite_differences():
    rng = np.random.default_rng(3)
    n = 200
    x0 = np.column_stack([rng.uniform(1.05, 1.35, n), rng.uniform(-0.5, 0.5, (n, 2))])
    v, a, j = (rng.normal(scale=0.5, size=(n, 3)) for _ in range(3))
    k = K.inverse_kinematics(P, x0, v, a)
    d = 1e-4
    pos = {s: K.inverse_kinematics(P, _poly_pose(x0, v, a, j, s * d)) for s in (-2, -1, 1, 2)}

    def d1(name):
        g = {s: getattr(pos[s], name) for s in pos}
        return (8 * (g[1] - g[-1]) - (g[2] - g[-2])) / (12 * d)

    def d2(name):
        g = {s: getattr(pos[s], name) for s in pos}
        g[0] = getattr(k, name)
        return (-g[2] + 16 * g[1] - 30 * g[0] + 16 * g[-1] - g[-2]) / (12 * d**2)

    for name, rate, acc in (("q", "dq", "ddq"), ("alpha", "dalpha", "ddalpha"),
                            ("beta", "dbeta", "ddbeta"), ("e", "de", "dde")):
        np.testing.assert_allclose(getattr(k, rate), d1(name), atol=1e-8, err_msg=rate)
        np.testing.assert_allclose(getattr(k, acc), d2(name), atol=2e-5, err_msg=acc)


def test_task_jacobian_is_the_derivative_of_q():
    rng = np.random.default_rng(5)
    x = np.column_stack([rng.uniform(1.0, 1.4, 50), rng.uniform(-0.5, 0.5, (50, 2))])
    J = K.task_jacobian(P, x)
    d = 1e-6
    for c in range(3):
        dx = np.zeros(3)
        dx[c] = d
        fd = (K.inverse_kinematics(P, x + dx).q - K.inverse_kinematics(P, x - dx).q) / (2 * d)
        np.testing.assert_allclose(J[:, :, c], fd, atol=1e-9)
    cond = K.raw_jacobian_condition(P, x)
    assert np.all(cond >= 1) and np.all(np.isfinite(cond))


def test_paper_J_gives_the_passive_rates_of_ik(other_params):
    rng = np.random.default_rng(11)
    x = np.column_stack([rng.uniform(1.1, 1.6, 300), rng.uniform(-0.6, 0.6, (300, 2))])
    dx, ddx = rng.normal(size=(300, 3)), rng.normal(size=(300, 3))
    k = K.inverse_kinematics(other_params, x, dx, ddx)
    pj = K.passive_jacobian(other_params, k.q, k.alpha, k.beta, k.dq)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", pj.J, k.dq), k.dpassive, atol=1e-11)
    dd = np.einsum("nij,nj->ni", pj.J, k.ddq) + np.einsum("nij,nj->ni", pj.dJ, k.dq)
    np.testing.assert_allclose(dd, k.ddpassive, atol=1e-9)
    # the IK angles satisfy the six constraints (12)-(13)
    res = K.constraint_residual(other_params, k.q, k.alpha, k.beta)
    assert np.abs(res).max() < 1e-12


def test_three_point_angular_velocity_of_a_rigid_motion():
    rng = np.random.default_rng(2)
    R = K.rotation(rng.uniform(-0.5, 0.5, 20), rng.uniform(-0.5, 0.5, 20))
    H = R @ P.platform_points.T  # columns: the three points relative to their centroid
    w = rng.normal(size=(20, 3))
    dH = np.cross(w[:, :, None], H, axis=1)
    np.testing.assert_allclose(K.three_point_angular_velocity(H, dH), w, atol=1e-12)


def test_angles_convention():
    k = K.inverse_kinematics(P, np.array([1.2, 0.0, 0.0]))
    np.testing.assert_allclose(np.rad2deg(k.alpha[0]), [-90.0, 30.0, 150.0], atol=1e-12)
    np.testing.assert_allclose(K.leg_direction(k.alpha, k.beta), k.e, atol=1e-15)
    # by hand: horizontal run (s_b - s_p)/sqrt(3), rise h
    run = 1 / np.sqrt(3)
    np.testing.assert_allclose(k.q[0], np.hypot(run, 1.2), rtol=1e-15)
    np.testing.assert_allclose(k.beta[0], np.arctan2(run, 1.2), rtol=1e-14)


def test_fk_errors_say_why():
    with pytest.raises(K.NoAssemblyError, match="no assembly"):
        K.forward_kinematics(P, [0.1, 0.1, 0.1])
    with pytest.raises(K.NoAssemblyError, match="no assembly"):
        K.forward_kinematics_paper(P, [1.2, 1.2, 5.0])
    with pytest.raises(K.NoAssemblyError, match="finite and > 0"):
        K.forward_kinematics(P, [1.2, np.nan, 1.2])
    with pytest.raises(K.OutsideWorkspaceError, match="only outside the workspace"):
        K.forward_kinematics(P, [0.9, 0.9, 0.9])
    with pytest.raises(K.OutsideWorkspaceError, match="only outside the workspace"):
        K.forward_kinematics_paper(P, [0.9, 0.9, 0.9])
    with pytest.raises(K.OutsideWorkspaceError, match="outside the heave range"):
        K.forward_kinematics(P, [0.9, 0.9, 0.9], x0=[1.0, 0, 0])
    with pytest.raises(K.NotConvergedError, match="did not converge"):
        K.forward_kinematics(P, [1.3, 1.2, 1.25], max_iter=1)
    ok = K.forward_kinematics(P, [0.9, 0.9, 0.9], check_range=False)
    assert ok.x[0, 0] < 1.0


def test_workspace_check_names_the_sample():
    p = P.replace(length_range=np.array([0.9, 1.5]))
    x = np.array([[1.2, 0, 0], [1.2, 0, 0], [1.4, 0.5, 0.5]])
    with pytest.raises(K.OutsideWorkspaceError, match="sample 2: leg 1 length"):
        K.check_workspace(p, x)
    with pytest.raises(K.OutsideWorkspaceError, match="row 2: roll/pitch"):
        K.check_workspace(P, np.array([[1.2, 0, 0], [1.2, 2.0, 0]]), label="row", first=1)


def test_the_old_name_of_the_raw_condition_number_warns_and_forwards():
    """One name per quantity: ``jacobian_condition`` was the raw ``cond(J_x)`` here and the homogeneous
    ``cond(J~)`` in the workspace; the raw one is ``raw_jacobian_condition`` now, the old name warns."""
    import motionbase
    from motionbase import workspace

    x = np.array([[1.2, 0.0, 0.0]])
    with pytest.warns(DeprecationWarning, match="raw_jacobian_condition"):
        old = motionbase.jacobian_condition
    assert old is motionbase.raw_jacobian_condition
    raw = float(motionbase.raw_jacobian_condition(P, x)[0])
    homogeneous = float(workspace.jacobian_condition(workspace.build_workspace(P), x)[0])
    assert raw == pytest.approx(np.sqrt(6), rel=1e-9) and homogeneous == pytest.approx(np.sqrt(2), rel=1e-6)
