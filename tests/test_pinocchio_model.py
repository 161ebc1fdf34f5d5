import numpy as np
import pinocchio as pin
import pytest

from motionbase import MotionBaseModel, noc
from motionbase import pinocchio_model as pm
from motionbase.machines.rph3 import closed_chain
from motionbase.params import Parameters, load_params
from motionbase.trajectory import MANOEUVRES, manoeuvre
from motionbase.urdf import CLOSURES_NAME, URDF_NAME, closures_text, urdf_text, write_model_files

P = Parameters()
REPO = __import__("pathlib").Path(__file__).resolve().parents[1]


def test_checked_in_files_equal_the_generator_byte_for_byte(tmp_path):
    urdf, closures = write_model_files(P, tmp_path)
    assert urdf.read_bytes() == (REPO / "urdf" / URDF_NAME).read_bytes()
    assert closures.read_bytes() == (REPO / "urdf" / CLOSURES_NAME).read_bytes()


def test_urdf_in_pinocchio_and_yourdfpy_gives_the_same_placements(tmp_path):
    yourdfpy = pytest.importorskip("yourdfpy")
    urdf, _ = write_model_files(P, tmp_path)
    chain = pm.load_closed_chain(urdf, tmp_path / CLOSURES_NAME)
    model, data = chain.model, chain.data
    robot = yourdfpy.URDF.load(str(urdf), load_meshes=False, build_scene_graph=True)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(-0.5, 0.5, model.nq)
        q[[model.joints[model.getJointId(n)].idx_q for n in
           ("central_heave", "leg1_actuator", "leg2_actuator", "leg3_actuator")]] += 1.2
        cfg = {model.names[j]: q[model.joints[j].idx_q] for j in range(1, model.njoints)}
        robot.update_cfg(cfg)  # by name: the two libraries order joints differently
        pin.framesForwardKinematics(model, data, q)
        for link in robot.link_map:
            fid = model.getFrameId(link, pin.FrameType.BODY)
            T = robot.get_transform(frame_to=link, frame_from="base")
            np.testing.assert_allclose(data.oMf[fid].homogeneous, T, atol=1e-12, err_msg=link)


def test_tree_state_closes_the_loops():
    mb = MotionBaseModel(P)
    tr = manoeuvre("rph", samples=31)
    Q, V, A = mb.tree_state(tr.x, tr.dx, tr.ddx)
    for q, v, a in zip(Q, V, A, strict=True):
        J = pm.loop_jacobian(mb.chain, q)
        assert np.abs(pm.loop_residual(mb.chain, q)).max() < 1e-14
        assert np.abs(J @ v).max() < 1e-13
        assert np.abs(J @ a + pm.loop_drift(mb.chain, q, v)).max() < 1e-12


def test_gauss_newton_assembly_and_projection_recover_the_ik():
    mb = MotionBaseModel(P)
    x, dx, ddx = np.array([1.25, 0.2, -0.3]), np.array([0.1, -0.4, 0.3]), np.array([0.5, 1.0, -2.0])
    Q, V, A = mb.tree_state(x, dx, ddx)
    rng = np.random.default_rng(1)
    guess = Q[0].copy()
    guess[mb.chain.passive_v] += rng.uniform(-0.05, 0.05, mb.chain.passive_v.size)
    q = pm.assemble(mb.chain, guess)
    np.testing.assert_allclose(q, Q[0], atol=1e-10)
    v = pm.project_velocity(mb.chain, q, np.where(np.isin(np.arange(12), mb.iv_q), V[0], 0.0))
    np.testing.assert_allclose(v, V[0], atol=1e-10)
    a = pm.project_acceleration(mb.chain, q, v, np.where(np.isin(np.arange(12), mb.iv_q), A[0], 0.0))
    np.testing.assert_allclose(a, A[0], atol=1e-9)
    with pytest.raises(pm.ClosureError, match="did not converge"):
        bad = Q[0].copy()
        bad[mb.iv_q] = 0.1  # legs far too short: no assembly
        pm.assemble(mb.chain, bad, max_iter=20)


@pytest.mark.parametrize("name", MANOEUVRES)
@pytest.mark.parametrize("which", ["default", "massless", "file"])
def test_noc_and_pinocchio_leg_forces_agree(name, which, other_params, tmp_path):
    if which == "file":
        f = tmp_path / "p.toml"
        f.write_text("gravity = 9.7\n[geometry]\nbase_side = 2.4\nplatform_side = 1.1\n"
                     "heave_range = [1.05, 1.5]\n[platform]\nmass = 640.0\ncom = [0.1, -0.2, 0.3]\n"
                     "inertia = [[700.0, 10.0, 0.0], [10.0, 650.0, -5.0], [0.0, -5.0, 900.0]]\n"
                     "[legs]\nlower_mass = 8.0\nlower_com = 0.3\nupper_mass = 4.0\nupper_com = 0.45\n")
        params = load_params(f)
    else:
        params = P if which == "default" else P.with_massless_legs()
    lo, hi = params.heave_range
    tr = manoeuvre(name, samples=301, heave=0.5 * (lo + hi), heave_range=(lo, hi))
    f_pin = closed_chain.leg_forces(params, tr)
    f_noc = noc.leg_forces(params, tr)
    assert np.abs(f_pin - f_noc).max() < 1e-6


def test_reactions_satisfy_the_joint_models():
    mb = MotionBaseModel(P)
    tr = manoeuvre("rph", samples=21)
    r = mb.inverse_dynamics(tr.x, tr.dx, tr.ddx, reactions=True)
    # the central prismatic joint is passive: no force along Z0
    assert np.abs(r.central_force[:, 2]).max() < 1e-8
    # about M, the universal joint transmits no moment about its two axes X0 and Rx(phi) Y0
    M = np.column_stack([np.zeros(21), np.zeros(21), tr.h])
    moment_M = r.central_moment - np.cross(M, r.central_force)
    phi = tr.phi
    assert np.abs(moment_M[:, 0]).max() < 1e-7
    assert np.abs(np.cos(phi) * moment_M[:, 1] + np.sin(phi) * moment_M[:, 2]).max() < 1e-7
    # Newton-Euler of the platform alone, in the test: sum of the forces = m (a_c - g)
    from motionbase.kinematics import inverse_kinematics

    k = inverse_kinematics(P, tr.x, tr.dx, tr.ddx)
    m = k.platform
    c = np.einsum("nij,j->ni", m.R, P.platform_com)
    a_c = m.ddp + np.cross(m.domega, c) + np.cross(m.omega, np.cross(m.omega, c))
    total = r.spherical.sum(axis=1) + r.central_force  # massless central leg passes its force on
    np.testing.assert_allclose(total, P.platform_mass * (a_c - P.gravity_vector), atol=1e-7)


@pytest.mark.parametrize("name", ["rph", "heave"])
def test_forward_replay_with_constraint_dynamics(name):
    T = 3.0
    mb = MotionBaseModel(P, baumgarte=(100.0, 20.0))
    ref = manoeuvre(name, period=T, samples=61)

    # the NOC forces at every RK4 stage time (the half steps of dt), in one batch: the same forces as one
    # call per stage, without 12,000 calls
    half = np.arange(int(round(T / 0.5e-3)) + 1) * 0.5e-3
    table = noc.leg_forces(P, manoeuvre(name, period=T, times=half))

    def forces(t):
        k = int(round(t / 0.5e-3))
        assert abs(half[k] - t) < 1e-9
        return table[k]

    Q, V, _ = mb.tree_state(ref.x[:1], ref.dx[:1], ref.ddx[:1])
    qs, _ = pm.simulate(mb.chain, forces, ref.t, Q[0], V[0], dt=1e-3)
    x = mb.task_of(qs)
    assert np.abs(x - ref.x).max() < 1e-5
    drift = max(np.abs(pm.loop_residual(mb.chain, q)).max() for q in qs)
    assert drift < 1e-9


def test_inverse_then_forward_recovers_the_acceleration():
    mb = MotionBaseModel(P)
    tr = manoeuvre("rph", samples=11)
    Q, V, A = mb.tree_state(tr.x, tr.dx, tr.ddx)
    for q, v, a in zip(Q, V, A, strict=True):
        res = pm.constrained_inverse_dynamics(mb.chain, q, v, a)
        np.testing.assert_allclose(pm.constrained_forward_dynamics(mb.chain, q, v, res.f), a, atol=1e-9)


FOURBAR_URDF = """<?xml version="1.0"?>
<robot name="fourbar">
  <link name="ground"/>
  <joint name="crank1" type="revolute"><parent link="ground"/><child link="bar1"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="bar1"><inertial><origin xyz="0 0 -{h}"/><mass value="{m}"/>
    <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="coupler_pin" type="revolute"><parent link="bar1"/><child link="coupler"/>
    <origin xyz="0 0 -{L}"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="coupler"><inertial><origin xyz="{hd} 0 0"/><mass value="{mc}"/>
    <inertia ixx="1e-6" ixy="0" ixz="0" iyy="{ic}" iyz="0" izz="{ic}"/></inertial></link>
  <joint name="coupler_end_fixed" type="fixed"><parent link="coupler"/><child link="coupler_end"/>
    <origin xyz="{d} 0 0"/></joint>
  <link name="coupler_end"/>
  <joint name="crank2" type="revolute"><parent link="ground"/><child link="bar2"/>
    <origin xyz="{d} 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="bar2"><inertial><origin xyz="0 0 -{h}"/><mass value="{m}"/>
    <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="bar2_tip_fixed" type="fixed"><parent link="bar2"/><child link="bar2_tip"/>
    <origin xyz="0 0 -{L}"/></joint>
  <link name="bar2_tip"/>
</robot>
"""
FOURBAR_CLOSURES = """[[closure]]
name = "pin2"
type = "point3d"
frame1 = "bar2_tip"
frame2 = "coupler_end"
[actuated]
joints = ["crank1"]
"""


def test_loader_on_a_parallelogram_four_bar_against_a_hand_computation(tmp_path):
    """Cranks of length L, mass m (uniform rods), coupler of length d, mass mc, hanging.

    By hand: the coupler translates with the crank tips, so T = (2 m L^2/3 + mc L^2) th'^2/2
    and V = -(m L + mc L) g cos th: tau = (2 m L^2/3 + mc L^2) th'' + (m + mc) g L sin th.
    """
    L, d, m, mc, g = 0.8, 1.5, 2.0, 3.0, 9.81
    i_c, ic_c = m * L**2 / 12, mc * d**2 / 12
    (tmp_path / "fourbar.urdf").write_text(FOURBAR_URDF.format(h=L / 2, m=m, i=i_c, L=L, hd=d / 2, mc=mc,
                                                               ic=ic_c, d=d))
    (tmp_path / "fourbar.toml").write_text(FOURBAR_CLOSURES)
    chain = pm.load_closed_chain(tmp_path / "fourbar.urdf", tmp_path / "fourbar.toml",
                                 baumgarte=(0.0, 0.0))
    model = chain.model
    ids = {n: model.joints[model.getJointId(n)].idx_q for n in ("crank1", "coupler_pin", "crank2")}
    M_hand = 2 * m * L**2 / 3 + mc * L**2
    rng = np.random.default_rng(3)
    for _ in range(10):
        th, dth, ddth = rng.uniform(-1, 1), rng.normal(), rng.normal()
        guess = np.zeros(model.nq)
        guess[ids["crank1"]] = th
        guess[ids["crank2"]] = th + 0.05
        guess[ids["coupler_pin"]] = -th - 0.05
        q = pm.assemble(chain, guess)
        assert q[ids["crank2"]] == pytest.approx(th, abs=1e-10)
        v = np.zeros(model.nv)
        v[ids["crank1"]] = dth
        v = pm.project_velocity(chain, q, v)
        a = np.zeros(model.nv)
        a[ids["crank1"]] = ddth
        a = pm.project_acceleration(chain, q, v, a)
        res = pm.constrained_inverse_dynamics(chain, q, v, a)
        tau_hand = M_hand * ddth + (m + mc) * g * L * np.sin(th)
        assert res.f[0] == pytest.approx(tau_hand, rel=1e-10, abs=1e-10)
        # forward: the planar loop has a redundant out-of-plane row, so regularise (mu > 0)
        a_fd = pm.constrained_forward_dynamics(chain, q, v, [tau_hand + 1.0], mu=1e-9, max_iter=200)
        assert a_fd[ids["crank1"]] == pytest.approx(ddth + 1.0 / M_hand, rel=1e-6)


def test_closure_file_errors(tmp_path):
    with pytest.raises(pm.ClosureError, match="no frame"):
        pm.closed_chain_from_strings(urdf_text(P), closures_text().replace("leg1_tip", "leg9_tip"))
    with pytest.raises(pm.ClosureError, match="unsupported type"):
        hinge = closures_text().replace('type = "point3d"', 'type = "hinge"', 1)
        pm.closed_chain_from_strings(urdf_text(P), hinge)
    with pytest.raises(pm.ClosureError, match="actuated joint"):
        pm.closed_chain_from_strings(urdf_text(P), closures_text().replace('"leg1_actuator"', '"x"'))
