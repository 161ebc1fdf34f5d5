"""The rotary hexapod's part ``regressor``: its motor torques are linear in its inertial parameters,
``tau = Y(x, dx, ddx) pi``, and what the identification needs of the machine besides.

The part's interface is that of every room's ``regressor.py`` (:mod:`motionbase.machines.rph3.regressor`):
``N_LEGS``, ``parameter_names``, ``parameters_of``, ``regressor``, ``regressor_pinocchio``,
``workspace_samples``, ``excitation_limits``, ``shared_parameters``, ``with_shared_parameters``,
``check_neutral`` and ``data_columns_note``. ``Y``'s rows are the six motor torques (N m).

``pi`` stacks ten parameters per body in Pinocchio's order, ``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy,
I_xz, I_yz, I_zz)``, about the body frame's origin in its axes, in the layout of the other machines
(platform, then the legs' two bodies; ``crank`` where they say ``lower``, ``rod`` where they say
``upper``):

- the platform: frame at ``M``, axes ``R``;
- each crank: frame at its pivot ``b_i``, axes ``[k_i, -d_i, t_i]`` (``x`` the pivot axis, ``z`` along the
  arm, :mod:`.kinematics`): its centre of mass ``l_c`` along ``+z``. Turning about a fixed axis, it acts on
  the torques through ``I_xx`` (``cranks.inertia``) and its first moments ``m c_y``, ``m c_z`` alone;
- each rod: frame at its platform end ``A_i``, ``z`` along the rod ``n_i`` (from the crank's tip to ``A_i``),
  ``x`` and ``y`` those of the universal joint that points it in the Pinocchio tree (:mod:`.urdf`: ``x``
  along ``-sin psi u_i + cos psi e_z``, ``psi = theta_i + phi_a``): its centre of mass ``s / 2`` along
  ``-z``. The rotary6 model's rod is the dumbbell of ``docs/model.md`` (``cranks.rod_mass`` halved at the
  two ends: inertia ``rod_mass s^2 / 4`` about the midpoint across the rod, none about it); the regressor
  has the columns of any rigid rod on that universal joint.

With identical legs the six share their bodies' parameters: 30 columns; otherwise 130.

Two routes that share nothing but the joint values:

- :func:`regressor` (the natural orthogonal complement's way, numpy): each body's wrench per unit
  parameter (:func:`motionbase.machines.body_regressor.body_columns`), its virtual power through the body's
  task-velocity Jacobians (columns per task rate; the rod's angular velocity from the rates of its
  universal joint's angles ``psi = atan2(n . e_z, n . u_i)``, ``phi_b = -asin(n . k_i)``) gives the task
  forces ``Q``, and ``tau = J^-T Q`` with ``J = dtheta/dx`` (:func:`.kinematics.jacobian_batch`);
- :func:`regressor_pinocchio`: ``pin.computeJointTorqueRegressor`` on the opened tree (:mod:`.urdf`), each
  body's ten columns carried from its link frame to the frame above (a rigid change of frame of the ten
  parameters) and mapped to torques as the torques are: ``tau_tree = S^T tau + J_c^T lambda``.

The identification reads the machine's inertial keys through :func:`shared_parameters`: the platform's, and
the cranks' and rods' in the legs' keys (``lower_mass`` = ``cranks.mass``, ``lower_com`` = ``cranks.com``,
``lower_inertia`` ``(I_c - m l_c^2) 1`` about the centre; ``upper_mass`` = ``cranks.rod_mass``, ``upper_com``
``s / 2``, ``upper_inertia`` the dumbbell's); :func:`with_shared_parameters` writes them back (a rod keeps
its mass alone: a parameter file holds no other rod).
"""

from __future__ import annotations

import numpy as np

from ..body_regressor import N_BODY, PARAMETER_NAMES, assemble, body_columns, cross, ten_parameters
from .kinematics import jacobian_batch, legs_batch
from .params import DOF_NAMES, RotaryParameters

__all__ = ["N_LEGS", "BODIES", "parameter_names", "parameters_of", "regressor", "regressor_pinocchio",
           "workspace_samples", "excitation_limits", "shared_parameters", "with_shared_parameters",
           "check_neutral", "data_columns_note"]

#: the number of legs (the rows of ``Y``)
N_LEGS = 6
#: the bodies' names in :func:`parameter_names` (the other machines' ``platform, lower, upper``)
BODIES = ("platform", "crank", "rod")
_EZ = np.array([0.0, 0.0, 1.0])


def parameter_names(identical_legs: bool = True) -> list[str]:
    """``platform.m``, ``crank.mx``, ``rod.Izz``, ... (with separate legs: ``crank1.m`` .. ``rod6.Izz``)."""
    bodies = list(BODIES) if identical_legs else (
        ["platform"] + [f"{b}{i}" for i in range(1, 7) for b in BODIES[1:]])
    return [f"{b}.{n}" for b in bodies for n in PARAMETER_NAMES]


def _bodies_of(rp: RotaryParameters) -> tuple[tuple, tuple]:
    """The crank's and the rod's mass, centre of mass and inertia about it, in the frames of the module
    docstring."""
    ic = max(rp.crank_inertia - rp.crank_mass * rp.crank_com ** 2, 0.0)
    s, mr = rp.rod_length, rp.rod_mass
    crank = (rp.crank_mass, np.array([0.0, 0.0, rp.crank_com]), ic * np.eye(3))
    rod = (mr, np.array([0.0, 0.0, -0.5 * s]), np.diag([mr * s * s / 4, mr * s * s / 4, 0.0]))
    return crank, rod


def shared_parameters(rp: RotaryParameters):
    """The :class:`~motionbase.params.Parameters` that holds the keys every machine has (the inertial ones;
    the ``[motion]`` limits): ``rp.shared`` with the cranks in the legs' ``lower_*`` keys and the rods in
    their ``upper_*`` keys (module docstring; a ``Parameters`` link's inertia is positive definite, so the
    rod's spin inertia there is a millionth of its inertia across, and a crank whose moment is its mass's
    alone has a ``1e-12`` kg m^2 inertia about its centre: :func:`parameters_of` has the machine's exact
    values)."""
    (mc, cc, Ic), (mr, _, Ir) = _bodies_of(rp)
    if mc > 0 and not Ic[0, 0] > 0:
        Ic = 1e-12 * np.eye(3)
    Ir = Ir + np.diag([0.0, 0.0, 1e-6 * Ir[0, 0]])
    return rp.shared.replace(lower_mass=mc, lower_com=float(cc[2]), lower_inertia=Ic,
                             upper_mass=mr, upper_com=0.5 * rp.rod_length, upper_inertia=Ir)


def with_shared_parameters(rp: RotaryParameters, shared) -> RotaryParameters:
    """``rp`` with the keys of :func:`shared_parameters` those of ``shared``: the platform's inertial keys,
    the cranks' mass, centre of mass and moment about the pivot axis (``I_xx`` about the centre plus ``m
    l_c^2``) and the rods' mass."""
    m, lc = float(shared.lower_mass), float(shared.lower_com)
    ic = float(shared.lower_inertia[0, 0]) + m * lc * lc
    return rp.replace(crank_mass=m, crank_com=lc, crank_inertia=ic, rod_mass=float(shared.upper_mass),
                      shared=rp.shared.replace(platform_mass=shared.platform_mass,
                                               platform_com=shared.platform_com,
                                               platform_inertia=shared.platform_inertia))


def parameters_of(rp: RotaryParameters, identical_legs: bool = True) -> np.ndarray:
    """``pi`` (30,) or (130,) of a parameter set, the order of :func:`parameter_names`."""
    P = rp.shared
    crank, rod = (ten_parameters(*b) for b in _bodies_of(rp))
    plat = ten_parameters(P.platform_mass, P.platform_com, P.platform_inertia)
    if identical_legs:
        return np.concatenate([plat, crank, rod])
    return np.concatenate([plat] + [crank, rod] * 6)


def _rod_angle_rates(n, dn, ddn, u, k):
    """``psi = atan2(n . e_z, n . u)``, ``phi_b = -asin(n . k)``: their rates (and, with ``ddn``, their
    accelerations) from the rod direction's (N, 6, 3 each)."""
    nu, nz, nk = np.einsum("nia,ia->ni", n, u), n[..., 2], np.einsum("nia,ia->ni", n, k)
    du, dz, dk = np.einsum("nia,ia->ni", dn, u), dn[..., 2], np.einsum("nia,ia->ni", dn, k)
    rho2 = nu * nu + nz * nz
    rho = np.sqrt(rho2)
    num = nu * dz - nz * du
    dpsi, dphi = num / rho2, -dk / rho
    if ddn is None:
        return dpsi, dphi
    ddu, ddz, ddk = np.einsum("nia,ia->ni", ddn, u), ddn[..., 2], np.einsum("nia,ia->ni", ddn, k)
    ddpsi = (nu * ddz - nz * ddu) / rho2 - num * 2 * (nu * du + nz * dz) / rho2 ** 2
    ddphi = -ddk / rho - dk * (nk * dk) / rho ** 3
    return dpsi, dphi, ddpsi, ddphi


def _bodies(rp: RotaryParameters, X, DX, DDX) -> dict:
    """The bodies' motion and task Jacobians for N samples (module docstring)."""
    n = X.shape[0]
    k = legs_batch(rp, X, DX, DDX, check=False)
    a, s = rp.crank_length, rp.rod_length
    u, kax = rp.crank_directions, rp.crank_axes
    E = k["E"]
    J = jacobian_batch(rp, X, k=k)                                  # dtheta/dx (N, 6, 6)
    Wp = np.zeros((n, 3, 6))
    Wp[:, :, 3:] = E
    # per unit task rate j: the platform points' velocities
    GA = np.zeros((n, 6, 3, 6))
    for j in range(6):
        v = np.zeros((n, 6, 3))
        if j < 3:
            v[..., j] = 1.0
        GA[..., j] = v + cross(Wp[:, None, :, j], k["r"])
    d, t, nv = k["dir"], k["t"], k["n"]
    dn = (k["vA"] - k["vc"]) / s
    ac = a * k["ddtheta"][..., None] * d - a * (k["dtheta"] ** 2)[..., None] * t
    ddn = (k["aA"] - ac) / s
    dpsi, dphi, ddpsi, ddphi = _rod_angle_rates(nv, dn, ddn, u, kax)
    psi = np.arctan2(nv[..., 2], np.einsum("nia,ia->ni", nv, u))
    yp = -np.sin(psi)[..., None] * u + np.cos(psi)[..., None] * _EZ          # the universal joint's y
    zp = cross(nv, yp)
    K = np.broadcast_to(kax, (n, 6, 3))
    w_rod = dpsi[..., None] * K + dphi[..., None] * yp
    dw_rod = ddpsi[..., None] * K + ddphi[..., None] * yp + (dphi * dpsi)[..., None] * cross(K, yp)
    W_rod = np.empty((n, 6, 3, 6))
    for j in range(6):
        dnj = (GA[..., j] - a * J[:, :, j, None] * d) / s
        pj, fj = _rod_angle_rates(nv, dnj, None, u, kax)
        W_rod[..., j] = pj[..., None] * K + fj[..., None] * yp
    R_rod = np.stack([yp, zp, nv], -1)                                           # columns x, y, z
    R_crank = np.stack([K, -d, t], -1)
    W_crank = K[..., None] * J[:, :, None, :]                                    # (N, 6, 3, 6)
    return {"k": k, "J": J, "Wp": Wp, "GA": GA, "w_rod": w_rod, "dw_rod": dw_rod, "W_rod": W_rod,
            "R_rod": R_rod, "R_crank": R_crank, "W_crank": W_crank}


def regressor(rp: RotaryParameters, x, dx, ddx, identical_legs: bool = True, platform_only: bool = False
              ) -> np.ndarray:
    """``Y`` (N, 6, 30) (or (N, 6, 130)) with ``tau = Y pi`` (module docstring). Only the geometry and
    gravity of ``rp`` are used, never its inertial values. ``platform_only``: the platform's ten columns
    alone (N, 6, 10)."""
    X, DX, DDX = (np.ascontiguousarray(np.atleast_2d(np.asarray(a, float))) for a in (x, dx, ddx))
    n = X.shape[0]
    g = np.asarray(rp.gravity_vector, float)
    b = _bodies(rp, X, DX, DDX)
    k = b["k"]
    Gp = np.zeros((n, 3, 6))
    Gp[:, :, :3] = np.eye(3)
    plat = body_columns(k["R"], k["w"], k["dw"], DDX[:, :3], g, Gp, b["Wp"])
    JT = np.swapaxes(b["J"], 1, 2)
    if platform_only:
        return np.linalg.solve(JT, plat)
    cranks, rods = [], []
    zero = np.zeros((n, 3))
    for i in range(6):
        dth, ddth = k["dtheta"][:, i, None], k["ddtheta"][:, i, None]
        kax = np.broadcast_to(rp.crank_axes[i], (n, 3))
        cranks.append(body_columns(b["R_crank"][:, i], dth * kax, ddth * kax, zero, g, None,
                                   b["W_crank"][:, i]))
        rods.append(body_columns(b["R_rod"][:, i], b["w_rod"][:, i], b["dw_rod"][:, i], k["aA"][:, i], g,
                                 b["GA"][:, i], b["W_rod"][:, i]))
    Q = assemble(plat, cranks, rods, identical_legs)                   # (N, 6, P) task forces
    return np.linalg.solve(JT, Q)


def _frame_change(C: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``P`` (10, 10): a body's ten parameters in a frame ``F`` from those in a frame ``F'`` whose axes are
    the columns of ``C`` and origin ``p`` in ``F`` (``m' = m``, ``h = C h' + m p``, ``I_O = C I_O' C^T -
    [p]x [C h']x - [C h']x [p]x - m [p]x^2``, linear in the parameters)."""
    def skew(v):
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])

    idx = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))
    P = np.zeros((10, 10))
    for c in range(10):
        e = np.zeros(10)
        e[c] = 1.0
        m, h = e[0], e[1:4]
        I = np.zeros((3, 3))
        for q, (r, s) in enumerate(idx):
            I[r, s] = I[s, r] = e[4 + q]
        Ch, sp = C @ h, skew(p)
        I2 = C @ I @ C.T - sp @ skew(Ch) - skew(Ch) @ sp - m * sp @ sp
        P[:, c] = [m, *(Ch + m * p), *(I2[r, s] for r, s in idx)]
    return P


def regressor_pinocchio(rp: RotaryParameters, x, dx, ddx, identical_legs: bool = True) -> np.ndarray:
    """``Y`` (N, 6, 30|130) from ``pin.computeJointTorqueRegressor`` on the opened tree: per body its link
    frame's ten columns carried to the frame of the module docstring, each solved for the motor torques
    with the closures' forces (``tau_tree = S^T tau + J_c^T lambda``, least squares), summed over the legs
    when they are identical."""
    import pinocchio as pin

    from ...pinocchio_model import loop_jacobian
    from .urdf import closed_chain, tree_state

    chain = closed_chain(rp)
    m, data = chain.model, chain.model.createData()
    X, DX, DDX = (np.atleast_2d(np.asarray(a, float)) for a in (x, dx, ddx))
    order = [chain.actuated_joints.index(f"crank{i}") for i in range(1, 7)]
    na = len(chain.actuated_v)
    u, kax = rp.crank_directions, rp.crank_axes
    # the frames of the module docstring in each link frame (world-aligned at zero joint values)
    P_crank = [_frame_change(np.stack([kax[i], -_EZ, u[i]], 1), np.zeros(3)) for i in range(6)]
    P_rod = [_frame_change(np.stack([_EZ, kax[i], u[i]], 1), rp.rod_length * u[i]) for i in range(6)]
    out = []
    for smp in zip(X, DX, DDX, strict=True):
        Q, V, A = tree_state(chain, rp, *smp)
        Yt = pin.computeJointTorqueRegressor(m, data, Q, V, A)

        def block(name, Yt=Yt):
            j = m.getJointId(name)
            return Yt[:, N_BODY * (j - 1):N_BODY * j]

        T = assemble(block("pitch"), [block(f"crank{i + 1}") @ P_crank[i] for i in range(6)],
                     [block(f"rod{i + 1}_b") @ P_rod[i] for i in range(6)], identical_legs)
        S = np.hstack([chain.selection.T, loop_jacobian(chain, Q).T])
        sol, *_ = np.linalg.lstsq(S, T, rcond=None)
        out.append(sol[:na][order])
    return np.stack(out)


# ---------------------------------------------------------------------------
# what the identification needs of the machine besides the regressor
# ---------------------------------------------------------------------------
def workspace_samples(rp: RotaryParameters, n: int = 400, seed: int = 0, angle: float = 0.5
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random poses inside the workspace (every pose limit, :func:`.workspace.inside_batch`), drawn in the
    box of each axis' excursions from neutral (:func:`.workspace.excursions`; the rotations at most ``+-angle
    / 2`` rad) and kept where inside, with random rates and accelerations (N, 6) each."""
    from .workspace import excursions, inside_batch

    rng = np.random.default_rng(seed)
    table = excursions(rp)
    lo = np.array([table[d]["excursion"][0] for d in DOF_NAMES])
    hi = np.array([table[d]["excursion"][1] for d in DOF_NAMES])
    x0 = rp.neutral_pose
    cap = np.array([np.inf] * 3 + [0.5 * angle] * 3)
    lo, hi = np.maximum(lo, x0 - cap), np.minimum(hi, x0 + cap)
    poses: list[np.ndarray] = []
    have = 0
    while have < n:
        X = rng.uniform(lo, hi, (max(2 * n, 64), 6))
        X = X[inside_batch(rp, X)]
        poses.append(X)
        have += X.shape[0]
    x = np.concatenate(poses)[:n]
    return x, rng.normal(0.0, 0.5, (n, 6)), rng.normal(0.0, 2.0, (n, 6))


def excitation_limits(rp: RotaryParameters):
    """``margins(x, dx, ddx) -> (N, k)``: every pose limit per leg, the crank rates and the motor torques
    (the compiled kernel's) along a motion (:func:`.workspace.motion_margins`), the names of its columns,
    and the typical amplitude of each pose axis (m, rad) an excitation's Fourier coefficients are scaled
    by (a third of the smaller travel of each axis alone from neutral)."""
    from . import fast
    from .workspace import excursions, motion_margins

    model = fast.build_model(rp)
    x0 = np.asarray(rp.neutral_pose, float)
    names = motion_margins(rp, x0[None], np.zeros((1, 6)), np.zeros((1, 6)))[1]

    def margins(x, dx, ddx):
        X, DX, DDX = (np.ascontiguousarray(np.atleast_2d(np.asarray(a, float))) for a in (x, dx, ddx))
        tau = None
        if rp.torque_range is not None:   # NaN where a leg does not assemble: its margins are -inf
            tau, det = np.empty_like(X), np.empty(X.shape[0])
            fast._forces_many(model.theta, X, DX, DDX, tau, det, np.empty(fast.WORK_SIZE))
        return np.where(np.isnan(M := motion_margins(rp, X, DX, tau)[0]), -np.inf, M)

    table = excursions(rp)
    travel = np.array([min(x0[j] - table[d]["excursion"][0], table[d]["excursion"][1] - x0[j])
                       for j, d in enumerate(DOF_NAMES)])
    return margins, names, travel / 3.0


def check_neutral(rp: RotaryParameters, where: str = "") -> None:
    """Refuse a neutral pose outside the workspace: :class:`~motionbase.params.ParameterError` naming
    ``where`` (the file) and the limit with the smallest margin there."""
    from ...params import ParameterError
    from .workspace import is_inside, pose_margins

    if not is_inside(rp, rp.neutral_pose):
        m = pose_margins(rp, rp.neutral_pose)
        pre = f"{where}: " if where else ""
        raise ParameterError(f"{pre}the neutral pose is outside the workspace: {min(m, key=m.get)}")


def data_columns_note() -> str:
    """What an error about a measurement file's missing column adds: the rotary hexapod's columns."""
    return (f" (a rotary6 file's data has columns t,{','.join(DOF_NAMES)},f1..f{N_LEGS}: the motor torques, "
            "N m)")

