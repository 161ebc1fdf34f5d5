"""The rotary hexapod's motor torques against independent references, on ``examples/rotary.toml`` and the
seeded family of :func:`test_rotary6.family`:

- the power balance ``sum_i tau_i dtheta_i = d(T + V)/dt`` along a smooth motion, ``T`` and ``V`` from every
  body's position and attitude alone (velocities by differences in time), to 1e-6 of the peak power;
- virtual work at rest: ``sum_i tau_i dtheta_i/dx_j = dV/dx_j`` for every pose coordinate (differences of
  ``V`` and of the IK), and the level neutral pose's six equal torques by hand;
- Pinocchio's constrained inverse dynamics on the opened tree (route 2) and MuJoCo's (if installed);
- the compiled kernels (route 3), directly and through :mod:`motionbase.machines.dynamics`'s dispatch.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_rotary6 import EXAMPLE, IDS, MACHINES, family, poses, smooth

from motionbase.machines.rotary6 import RotaryParameters, inverse_kinematics, load_rotary, machine
from motionbase.machines.rotary6.dynamics import motor_torques, rod_forces

EZ = np.array([0.0, 0.0, 1.0])


def _rotation(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Rx @ Ry


def bodies(rp: RotaryParameters, x: np.ndarray) -> dict:
    """Where every body is at pose ``x``: the platform's centre of mass and axes, the ``A_i`` point masses,
    the cranks' angles, centres of mass and tips (the ``c_i`` point masses)."""
    R = _rotation(*x[3:])
    th = inverse_kinematics(rp, x)["theta"]
    t = np.cos(th)[:, None] * rp.crank_directions + np.sin(th)[:, None] * EZ
    return {"G": x[:3] + R @ rp.shared.platform_com, "R": R, "A": x[:3] + rp.platform_points @ R.T,
            "theta": th, "crank": rp.base_points + rp.crank_com * t,
            "c": rp.base_points + rp.crank_length * t}


def potential(rp: RotaryParameters, b: dict) -> float:
    g = rp.gravity_vector
    mh = rp.rod_half_mass
    return -float(g @ (rp.shared.platform_mass * b["G"] + mh * b["A"].sum(0)
                       + rp.crank_mass * b["crank"].sum(0)
                       + mh * b["c"].sum(0)))


def _d1(f, t, h):
    """``f'(t)`` by the fourth-order central difference."""
    return (-f(t + 2 * h) + 8 * f(t + h) - 8 * f(t - h) + f(t - 2 * h)) / (12 * h)


def energy(rp: RotaryParameters, path, t: float, h: float = 2e-4) -> float:
    """``T + V`` at time ``t`` along ``path(t) -> x``: every body's velocity by differences in time of its
    position (and the platform's angular velocity from those of ``R``: ``[omega]x = dR R^T``)."""
    def at(s):
        b = bodies(rp, path(s))
        return np.concatenate([b["G"], b["R"].ravel(), b["A"].ravel(), b["theta"], b["c"].ravel()])

    p, dp = at(t), _d1(at, t, h)
    dG = dp[:3]
    R, dR = p[3:12].reshape(3, 3), dp[3:12].reshape(3, 3)
    W = dR @ R.T
    w = np.array([W[2, 1], W[0, 2], W[1, 0]])
    dA = dp[12:30].reshape(6, 3)
    dth = dp[30:36]
    dc = dp[36:54].reshape(6, 3)
    P = rp.shared
    Iw = R @ P.platform_inertia @ R.T
    mh = rp.rod_half_mass
    T = (0.5 * P.platform_mass * dG @ dG + 0.5 * w @ Iw @ w + 0.5 * mh * np.sum(dA * dA)
         + 0.5 * rp.crank_inertia * dth @ dth + 0.5 * mh * np.sum(dc * dc))
    return T + potential(rp, bodies(rp, path(t)))


# ---------------------------------------------------------------------------- power and virtual work
@pytest.mark.parametrize("weightless", (False, True), ids=("gravity", "weightless"))
@pytest.mark.parametrize("name, rp", MACHINES, ids=IDS)
def test_power_balance_along_a_smooth_motion(name, rp, weightless):
    """``sum tau_i dtheta_i = d(T + V)/dt`` (no friction, no other force does work), the crank rates by
    differences of the position IK too: to 1e-6 of the peak motor power. Weightless (``g = 0``) the power
    is the kinetic energy's alone, along a motion three times as fast (every inertial term shows)."""
    speed = 3.0 if weightless else 1.0
    if weightless:
        rp = rp.replace(shared=rp.shared.replace(gravity=0.0))

    def path(s):
        return smooth(rp, speed * s)[0]

    ts = np.linspace(0.2, 3.0, 15) / speed
    power, rate = [], []
    for t in ts:
        x, dx, ddx = smooth(rp, speed * t)
        tau = motor_torques(rp, x, speed * dx, speed**2 * ddx)
        dth = _d1(lambda s: inverse_kinematics(rp, path(s))["theta"], t, 2e-4 / speed)
        power.append(float(tau @ dth))
        rate.append(_d1(lambda s: energy(rp, path, s, 2e-4 / speed), t, 1e-3 / speed))
    power, rate = np.array(power), np.array(rate)
    peak = np.abs(power).max()
    assert peak > 1.0                                  # the motion does work
    assert np.abs(power - rate).max() < 1e-6 * peak, (np.abs(power - rate).max(), peak)


@pytest.mark.parametrize("name, rp", MACHINES, ids=IDS)
def test_virtual_work_at_rest(name, rp):
    """At rest ``J^T tau = dV/dx``: for every pose coordinate ``j``, ``sum_i tau_i dtheta_i/dx_j`` (by central
    differences of the IK) is ``dV/dx_j`` (by central differences of the bodies' potential energy)."""
    h = 1e-6
    for x in poses(rp, 4, seed=7):
        tau = motor_torques(rp, x)
        for j in range(6):
            e = np.zeros(6)
            e[j] = h
            dth = (inverse_kinematics(rp, x + e)["theta"] - inverse_kinematics(rp, x - e)["theta"]) / (2 * h)
            dV = (potential(rp, bodies(rp, x + e)) - potential(rp, bodies(rp, x - e))) / (2 * h)
            assert tau @ dth == pytest.approx(dV, rel=1e-7, abs=1e-6 * np.abs(tau).max())


def test_static_torques_by_hand_at_the_level_neutral_pose():
    """The example's platform level at neutral, at rest, its centre of mass on the axis: by the layout's
    symmetry the six torques are equal, and raising the platform by ``dz`` turns every crank by
    ``theta_z dz``, so ``6 tau theta_z = g (m + 6 m_h) + 6 g (m_c l_c + m_h a) cos theta theta_z``: the
    weight on the platform (with the rods' upper halves) and the cranks' own (with the lower halves)."""
    rp = load_rotary(EXAMPLE)
    x = rp.neutral_pose
    tau = motor_torques(rp, x)
    np.testing.assert_allclose(tau, tau[0], rtol=1e-12)
    h = 1e-6
    e = np.array([0, 0, h, 0, 0, 0])
    th = inverse_kinematics(rp, x)["theta"][0]
    th_z = (inverse_kinematics(rp, x + e)["theta"][0] - inverse_kinematics(rp, x - e)["theta"][0]) / (2 * h)
    g, mh, a = 9.81, 0.4, 0.15
    hand = (g * (150.0 + 6 * mh) + 6 * g * (2.0 * 0.075 + mh * a) * math.cos(th) * th_z) / (6 * th_z)
    assert tau[0] == pytest.approx(hand, rel=1e-8)
    # the rods then carry the platform's weight: their vertical parts sum to it (m + 6 m_h) g
    f = rod_forces(rp, x)
    n = inverse_kinematics(rp, x)["n"]
    assert float(f @ n[:, 2]) == pytest.approx(g * (150.0 + 6 * mh), rel=1e-12)


def test_torques_are_affine_in_the_acceleration_and_gravity_enters_once():
    rp = family(2)
    x, dx, ddx = smooth(rp, 0.7)
    t0, t1, t2 = (motor_torques(rp, x, dx, s * ddx) for s in (0.0, 1.0, 2.0))
    np.testing.assert_allclose(t2 - t1, t1 - t0, rtol=0, atol=1e-11 * np.abs(t1).max())
    weightless = rp.replace(shared=rp.shared.replace(gravity=0.0))
    static = motor_torques(rp, x) - motor_torques(weightless, x)
    np.testing.assert_allclose(motor_torques(rp, x, dx, ddx) - motor_torques(weightless, x, dx, ddx), static,
                               rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------- route 2: Pinocchio
@pytest.mark.parametrize("name, rp", MACHINES, ids=IDS)
def test_pinocchio_closed_chain_agrees_with_the_newton_euler_route(name, rp):
    """The opened tree (cranks, a universal joint at each tip, the rods' two point masses on the rod body)
    with six point closures, through the generic constrained inverse dynamics (tree RNEA, ``S^T tau + J^T
    lambda``): the joint values given close its loops to 1e-12 (Pinocchio's own frames), and its torques are
    route 1's to 1e-6 of the peak."""
    from motionbase.machines.rotary6.urdf import closed_chain, pinocchio_leg_forces

    chain = closed_chain(rp)
    assert (chain.model.nq, chain.model.nv, chain.n_constraints) == (24, 24, 18)
    F1, F2 = [], []
    for t in np.linspace(0.0, 6.0, 9):
        x, dx, ddx = smooth(rp, t)
        ddx = ddx * 20.0                               # brisk: the inertial terms show
        f, res = pinocchio_leg_forces(rp, x, dx, ddx, chain)
        assert res["position"] < 1e-12 and res["velocity"] < 1e-12 and res["acceleration"] < 1e-11, res
        assert res["relative_residual"] < 1e-12
        F1.append(motor_torques(rp, x, dx, ddx))
        F2.append(f)
    F1, F2 = np.array(F1), np.array(F2)
    peak = np.abs(F1).max()
    assert np.abs(F2 - F1).max() < 1e-6 * peak


def test_urdf_files_and_joints(tmp_path):
    from motionbase.machines.rotary6.urdf import closures_text, urdf_text, write_model_files

    rp = load_rotary(EXAMPLE)
    u, c = write_model_files(rp, tmp_path)
    text = u.read_text()
    assert text == urdf_text(rp) and c.read_text() == closures_text()
    # the virtual chain, the platform points, each leg's crank, two rod joints and the rod's end
    assert text.count("<joint ") == 6 + 6 + 6 * 4
    assert text.count('type="revolute"') == 3 + 6 * 3
    assert closures_text().count("[[closure]]") == 6


# ---------------------------------------------------------------------------- MuJoCo
def test_mujoco_on_the_mjcf_agrees_with_the_newton_euler_route():
    """MuJoCo (another engine): ``mj_inverse`` of the same tree in MJCF, its own site Jacobians for the six
    connect points, the 24 x 24 solve; against route 1 to 1e-6 of the peak (its massless bodies weigh 1e-9
    kg, the rods' own axis 1e-9 kg m^2)."""
    pytest.importorskip("mujoco")
    from motionbase.machines.rotary6.mjcf import mujoco_leg_forces

    for rp in (load_rotary(EXAMPLE), family(1), family(4)):
        F1, F2 = [], []
        for t in np.linspace(0.0, 6.0, 5):
            x, dx, ddx = smooth(rp, t)
            F1.append(motor_torques(rp, x, dx, 20 * ddx))
            F2.append(mujoco_leg_forces(rp, x, dx, 20 * ddx))
        F1, F2 = np.array(F1), np.array(F2)
        assert np.abs(F2 - F1).max() < 1e-6 * np.abs(F1).max()


def test_pinocchio_reads_the_mjcf_as_the_same_chain():
    from motionbase.machines.rotary6.mjcf import mjcf_text
    from motionbase.machines.rotary6.urdf import closed_chain, tree_state
    from motionbase.pinocchio_model import closed_chain_from_mjcf, constrained_inverse_dynamics

    rp = family(3)
    cu = closed_chain(rp)
    cm = closed_chain_from_mjcf(mjcf_text(rp), [f"crank{i}" for i in range(1, 7)])
    assert cm.model.nv == cu.model.nv and len(cm.frames) == 6
    order = np.array([cu.model.joints[cu.model.getJointId(cm.model.names[j])].idx_q
                      for j in range(1, cm.model.njoints)])
    x, dx, ddx = smooth(rp, 1.3)
    Q, V, A = tree_state(cu, rp, x, dx, 10 * ddx)
    fu = constrained_inverse_dynamics(cu, Q, V, A).f
    fm = constrained_inverse_dynamics(cm, Q[order], V[order], A[order]).f
    np.testing.assert_allclose(fm, fu, rtol=0, atol=1e-6 * np.abs(fu).max())


# ---------------------------------------------------------------------------- route 3: the compiled kernels
@pytest.mark.parametrize("name, rp", MACHINES, ids=IDS)
def test_compiled_kernels_agree_with_route_1(name, rp):
    from motionbase.machines.rotary6 import fast
    from motionbase.machines.rotary6.kinematics import homogeneous_condition, jacobian

    model = fast.build_model(rp)
    rng = np.random.default_rng(11)
    X = poses(rp, 12, seed=12)
    DX = rng.uniform(-1, 1, (12, 6)) * 0.3
    DDX = rng.uniform(-1, 1, (12, 6)) * 3.0
    ref = motor_torques(rp, X, DX, DDX)
    peak = np.abs(ref).max()
    np.testing.assert_allclose(fast.leg_forces_batch(model, X, DX, DDX), ref, rtol=0, atol=1e-10 * peak)
    lim = fast.build_limits(rp, 0.0)
    work = np.empty(fast.WORK_SIZE + 12)
    for x, dx, ddx, t in zip(X, DX, DDX, ref, strict=True):
        out, J = np.empty(18), np.empty((6, 6))
        fast.evaluate(model.theta, lim, x, dx, ddx, J, work, out)
        k = inverse_kinematics(rp, x, dx, ddx)
        np.testing.assert_allclose(out[:6], k["theta"], rtol=0, atol=1e-13)
        np.testing.assert_allclose(out[6:12], k["dtheta"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[12:], t, rtol=0, atol=1e-10 * peak)
        np.testing.assert_allclose(J, jacobian(rp, x), rtol=1e-12, atol=1e-12)
        assert fast._cond(lim, J, work) == pytest.approx(homogeneous_condition(rp, x[None])[0], rel=1e-9)
        one = np.empty(6)
        fast.leg_forces_sample(model, x, dx, ddx, work, one)
        np.testing.assert_allclose(one, t, rtol=0, atol=1e-10 * peak)
        # the rates' bias: ddtheta at ddx = 0
        q, dq, bias = np.empty(6), np.empty(6), np.empty(6)
        fast._legs(model.theta, x, dx, q, dq, bias, J)
        k0 = inverse_kinematics(rp, x, dx, np.zeros(6))
        np.testing.assert_allclose(bias, k0["ddtheta"], rtol=0, atol=1e-11)
        np.testing.assert_allclose(J @ dx, dq, rtol=0, atol=1e-13)
        # the affine form: tau = A ddx + tau0
        f0, A = np.empty(6), np.empty((6, 6))
        fast._affine(model.theta, x, dx, f0, A, work)
        np.testing.assert_allclose(A @ ddx + f0, t, rtol=0, atol=1e-10 * peak)
        # forward kinematics: from neutral to the pose, dx = J^-1 dtheta
        xf, dxf = rp.neutral_pose.copy(), np.empty(6)
        assert fast._fk(model.theta, k["theta"], k["dtheta"], xf, dxf, J, np.empty(80), 1e-13, 50) > 0
        np.testing.assert_allclose(xf, x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dxf, dx, rtol=0, atol=1e-11)


def test_the_dynamics_dispatch_reaches_the_rotary_kernels():
    from motionbase.machines import dynamics as dyn
    from motionbase.machines.rotary6 import fast

    rp = load_rotary(EXAMPLE)
    k = dyn.kernel_for(rp)
    assert k.mid == dyn.ROTARY6 == 2 and (k.n_dof, k.n_legs) == (6, 6) and k.params is rp
    np.testing.assert_array_equal(k.theta, fast.build_model(rp).theta)
    x, dx, ddx = smooth(rp, 0.4)
    ref = motor_torques(rp, x, dx, ddx)
    np.testing.assert_allclose(k.inverse_dynamics(x, dx, ddx), ref, rtol=1e-12)
    w = np.zeros(dyn.WORK_SIZE)
    f = np.empty(6)
    det = dyn.forces(k.mid, k.theta, x, dx, ddx, w, f)
    assert abs(det) > 1e-6
    np.testing.assert_allclose(f, ref, rtol=1e-12)
    f0, A = np.empty(6), np.empty((6, 6))
    dyn.affine(k.mid, k.theta, x, dx, f0, A, w)
    np.testing.assert_allclose(A @ ddx + f0, ref, rtol=1e-12)
    q, dq, bias, J = np.empty(6), np.empty(6), np.empty(6), np.empty((6, 6))
    dyn.legs(k.mid, k.theta, x, dx, q, dq, bias, J, w)
    np.testing.assert_allclose(q, inverse_kinematics(rp, x)["theta"], rtol=0, atol=1e-14)
    xf, dxf = rp.neutral_pose.copy(), np.empty(6)
    assert dyn.fk(k.mid, k.theta, q, dq, xf, dxf, J, w, 1e-12, 30) >= 0
    np.testing.assert_allclose(xf, x, rtol=0, atol=1e-11)
    np.testing.assert_allclose(dxf, dx, rtol=0, atol=1e-10)
    m = machine(rp)
    out = np.empty(18)
    bits = dyn.evaluate(m.kernel_id, m.theta, m.limits(0.0), x, dx, ddx, J, w, out)
    assert bits == 0
    np.testing.assert_allclose(out[12:], ref, rtol=1e-12)


def test_the_kernels_bits_name_what_is_violated():
    from motionbase.machines.base import FORCE, POSE, SINGULAR, SPEED

    rp = load_rotary(EXAMPLE)
    m = machine(rp)
    lim = m.limits(0.0)
    z = np.zeros(6)

    def bits(x, dx=z, ddx=z):
        return m.evaluate(m.theta, lim, np.asarray(x, float), np.asarray(dx, float), np.asarray(ddx, float),
                          np.empty((6, 6)), np.empty(m.work_size), np.empty(18))

    x0 = rp.neutral_pose
    assert bits(x0) == 0
    assert bits(x0, [0, 0, 0, 0, 0, 4.0]) == SPEED                      # yaw 4 rad/s: the cranks past 6 rad/s
    assert bits(x0, z, [0, 0, 40.0, 0, 0, 0]) == FORCE                  # 4 g up: past 200 N m
    high = x0.copy()
    high[2] = 0.54                                                      # above the heave range, assembled
    assert bits(high) == POSE
    tilt = x0.copy()
    tilt[4] = 0.35                                                      # past the transmission limit
    assert bits(tilt) & POSE
    away = x0.copy()
    away[2] = 1.0                                                       # no assembly: no torque at all
    assert bits(away) & POSE and bits(away) & SINGULAR
    # the margins tighten the limits: a pose just inside the heave range fails with 2 %
    edge = x0.copy()
    edge[2] = rp.heave_range[1] - 1e-3
    assert bits(edge) == 0
    assert m.evaluate(m.theta, m.limits(0.02), edge, z, z, np.empty((6, 6)), np.empty(m.work_size),
                      np.empty(18)) == POSE


def test_the_guard_drives_the_rotary_machine():
    """The live path's guard reaches the kernel by its id: a gentle motion from park is joined, then passed
    through (no limit holds it back, nothing is braked or overridden)."""
    from motionbase.guard import PASS, TRACK, guard_motion

    m = machine(load_rotary(EXAMPLE))
    t = np.linspace(0.0, 2.0, 201)
    s = (1 - np.cos(np.pi * t / 2.0)) / 2                                # 0 -> 1, at rest at both ends
    ds = np.pi / 4.0 * np.sin(np.pi * t / 2.0)
    dds = np.pi**2 / 8.0 * np.cos(np.pi * t / 2.0)
    x = np.tile(m.park, (t.size, 1))
    amp = np.array([0.0, 0.0, 0.04, 0.05, 0.0, 0.0])
    x += s[:, None] * amp
    X, _, _, codes = guard_motion(m, t, x, ds[:, None] * amp, dds[:, None] * amp)
    assert np.all(codes <= TRACK) and np.all(codes[40:] == PASS)
    assert np.abs(X - x)[40:].max() < 1e-6
