"""The Stewart platform's part ``regressor``: its leg forces are linear in its inertial parameters,
``f = Y(x, dx, ddx) pi``, and what the identification needs of the machine besides.

The part's interface is that of every room's ``regressor.py`` (:mod:`motionbase.machines.rph3.regressor`):
``N_LEGS``, ``parameter_names``, ``parameters_of``, ``regressor``, ``regressor_pinocchio``,
``workspace_samples``, ``excitation_limits``, ``shared_parameters``, ``with_shared_parameters``,
``check_neutral`` and ``data_columns_note``
(and, of this room alone, :func:`leg_forces_many`).

``pi`` as for the paper's machine (:mod:`motionbase.identification.regressor`): ten parameters per
body in Pinocchio's order, about the body frame's origin in its axes: the platform (frame at ``M``,
axes ``R``), each leg's lower link (frame at ``b_i``, axes ``Rz(alpha) Ry(beta)``: its centre of mass
``l_1`` along +z) and upper link (frame at ``A_i``, the same axes: centre of mass ``l_2`` along -z).
With identical legs the six share their link parameters: 30 columns; otherwise 130.

Two routes that share nothing but the joint values:

- :func:`regressor` (the natural orthogonal complement's way, numpy): each body's wrench per unit
  parameter (:func:`motionbase.machines.body_regressor.body_columns`), its virtual power through the
  body's task-velocity Jacobians (columns per task rate ``dsurge .. dyaw``, from the kinematics with
  unit rates: the bodies' velocities are linear in ``dx``) gives the task forces ``Q``, and
  ``f = J^-T Q`` with ``J = dq/dx`` (:func:`.kinematics.jacobian`);
- :func:`regressor_pinocchio`: ``pin.computeJointTorqueRegressor`` on the opened tree
  (:mod:`.urdf`), each column mapped to leg forces as the forces are: ``tau = S^T f + J_c^T lambda``.
"""

from __future__ import annotations

import numpy as np

from ...errors import as_samples
from ..body_regressor import N_BODY, assemble, body_columns, cross, names_of_bodies, ups_parameters
from .kinematics import jacobian_batch, legs_batch, omega_map_batch
from .params import DOF_NAMES, StewartParameters

__all__ = ["N_LEGS", "parameter_names", "parameters_of", "regressor", "regressor_pinocchio",
           "leg_forces_many", "workspace_samples", "excitation_limits", "shared_parameters",
           "with_shared_parameters", "check_neutral", "data_columns_note"]

#: the number of legs (the rows of ``Y``)
N_LEGS = 6


def parameter_names(identical_legs: bool = True) -> list[str]:
    """``platform.m``, ``lower.mx``, ... (with separate legs: ``lower1.m`` .. ``upper6.Izz``)."""
    return names_of_bodies(6, identical_legs)


def parameters_of(sp: StewartParameters, identical_legs: bool = True) -> np.ndarray:
    """``pi`` (30,) or (130,) of a parameter set, the order of :func:`parameter_names`."""
    return ups_parameters(sp.shared, 6, identical_legs)


def _batch_kinematics(sp: StewartParameters, X, DX, DDX, legs: bool = True) -> dict:
    """The bodies' motion for N samples at once (the formulas of :func:`.kinematics.body_motion`,
    batched): platform ``R, omega, domega``, per leg ``r_i``, tip velocity and acceleration, the link
    axes ``Rz(alpha) Ry(beta)``, their angular velocity and acceleration, and the per-unit-rate
    Jacobians ``W_p`` (platform), ``W_L`` (links) and ``G_A`` (tips), (N, [6,] 3, 6); ``legs=False``:
    the platform's part and the leg axes only."""
    n = X.shape[0]
    R, r, u, q = legs_batch(sp, X)
    E = omega_map_batch(X)
    cy, sy = np.cos(X[:, 5]), np.sin(X[:, 5])
    dr, dp, dy = DX[:, 3], DX[:, 4], DX[:, 5]
    w = (E @ DX[:, 3:, None])[..., 0]
    c = cross(np.stack([dr * cy, dr * sy, dy], -1), E[:, :, 1])
    dw = (E @ DDX[:, 3:, None])[..., 0] + np.stack([-dr * dy * sy + dp * c[:, 0], dr * dy * cy + dp * c[:, 1],
                                                    dp * c[:, 2]], -1)             # E ddtheta + dE dtheta
    Wp = np.zeros((n, 3, 6))
    Wp[:, :, 3:] = E
    if not legs:
        return {"R": R, "w": w, "dw": dw, "Wp": Wp, "u": u, "r": r}
    W1 = w[:, None, :]
    vA = DX[:, None, :3] + cross(W1, r)
    aA = DDX[:, None, :3] + cross(dw[:, None, :], r) + cross(W1, cross(W1, r))
    dq = np.einsum("nia,nia->ni", u, vA)
    ddq = np.einsum("nia,nia->ni", u, aA) + (np.einsum("nia,nia->ni", vA, vA) - dq**2) / q
    du = (vA - dq[..., None] * u) / q[..., None]
    ddu = (aA - ddq[..., None] * u - 2 * dq[..., None] * du) / q[..., None]
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    al, be = np.arctan2(uy, ux), np.arccos(np.clip(uz, -1.0, 1.0))
    sb, cb, sa, ca = np.sin(be), np.cos(be), np.sin(al), np.cos(al)
    rho = ux**2 + uy**2
    num = ux * du[..., 1] - uy * du[..., 0]
    dal, dbe = num / rho, -du[..., 2] / sb
    drho = 2 * (ux * du[..., 0] + uy * du[..., 1])
    ddal = ((ux * ddu[..., 1] - uy * ddu[..., 0]) * rho - num * drho) / rho**2
    ddbe = -ddu[..., 2] / sb + du[..., 2] * cb * dbe / sb**2
    zz = np.zeros_like(al)
    ez = np.stack([zz, zz, zz + 1], -1)
    ey_a = np.stack([-sa, ca, zz], -1)                                             # Rz(alpha) e_y
    ex_a = np.stack([ca, sa, zz], -1)
    wL = dal[..., None] * ez + dbe[..., None] * ey_a
    dwL = ddal[..., None] * ez + ddbe[..., None] * ey_a - (dbe * dal)[..., None] * ex_a
    RL = np.stack([np.stack([ca * cb, -sa, ca * sb], -1), np.stack([sa * cb, ca, sa * sb], -1),
                   np.stack([-sb, zz, cb], -1)], -2)                               # Rz(alpha) Ry(beta)
    # per unit task rate j (everything is linear in dx): omega, the tip velocity, the links' omega
    GA = np.zeros((n, 6, 3, 6))
    WL = np.zeros((n, 6, 3, 6))
    for j in range(6):
        vj = np.broadcast_to(np.eye(3)[j] if j < 3 else np.zeros(3), (n, 6, 3)) + cross(Wp[:, None, :, j], r)
        dqj = np.einsum("nia,nia->ni", u, vj)
        duj = (vj - dqj[..., None] * u) / q[..., None]
        dalj, dbej = (ux * duj[..., 1] - uy * duj[..., 0]) / rho, -duj[..., 2] / sb
        GA[..., j] = vj
        WL[..., j] = dalj[..., None] * ez + dbej[..., None] * ey_a
    return {"R": R, "w": w, "dw": dw, "aA": aA, "RL": RL, "wL": wL, "dwL": dwL, "Wp": Wp, "GA": GA,
            "WL": WL, "u": u, "r": r}


def regressor(sp: StewartParameters, x, dx, ddx, identical_legs: bool = True, platform_only: bool = False
              ) -> np.ndarray:
    """``Y`` (N, 6, 30) (or (N, 6, 130)) with ``f = Y pi`` (module docstring). Only the geometry and
    gravity of ``sp`` are used, never its inertial values. ``platform_only``: the platform's ten
    columns alone (N, 6, 10)."""
    X, DX, DDX = (np.atleast_2d(np.asarray(a, float)) for a in (x, dx, ddx))
    g = np.asarray(sp.shared.gravity_vector, float)
    k = _batch_kinematics(sp, X, DX, DDX, legs=not platform_only)
    n = X.shape[0]
    Gp = np.zeros((n, 3, 6))
    Gp[:, :, :3] = np.eye(3)
    plat = body_columns(k["R"], k["w"], k["dw"], DDX[:, :3], g, Gp, k["Wp"])
    J = jacobian_batch(sp, X)  # dq/dx
    if platform_only:
        return np.linalg.solve(np.swapaxes(J, 1, 2), plat)
    lower, upper = [], []
    for i in range(6):
        R, w, dw, W = k["RL"][:, i], k["wL"][:, i], k["dwL"][:, i], k["WL"][:, i]
        lower.append(body_columns(R, w, dw, np.zeros((n, 3)), g, None, W))
        upper.append(body_columns(R, w, dw, k["aA"][:, i], g, k["GA"][:, i], W))
    Q = assemble(plat, lower, upper, identical_legs)                   # (N, 6, P) task forces
    return np.linalg.solve(np.swapaxes(J, 1, 2), Q)


def leg_forces_many(sp: StewartParameters, x, dx=None, ddx=None, check: bool = True) -> np.ndarray:
    """Leg forces (N, 6) (N, + push) of N samples at once with the legs' masses: ``Y pi``
    (:func:`regressor` and :func:`parameters_of`), the virtual-power route of
    :func:`.kinematics.leg_forces` over the 13 bodies, vectorised over the samples; a route independent
    of the compiled kernel (``fast``), which ``check`` judges the sample instants by.

    ``x, dx, ddx`` (N, 6) (``(6, 6)`` is six samples). ``check=True``: NaN or infinite values and a
    transposed ``(6, N)`` batch raise :class:`~motionbase.errors.InputError`, a pose outside the heave
    range or the attitude range, or singular, :class:`~motionbase.errors.OutsideWorkspaceError` naming
    the first such sample (:func:`.workspace.check_forces_workspace`)."""
    from .workspace import check_forces_workspace

    X = as_samples("x", x, 6, DOF_NAMES, check=check)
    z = np.zeros_like(X)
    DX = z if dx is None else as_samples("dx", dx, 6, DOF_NAMES, rows=X.shape[0], check=check)
    DDX = z if ddx is None else as_samples("ddx", ddx, 6, DOF_NAMES, rows=X.shape[0], check=check)
    if check:
        check_forces_workspace(sp, X, check=False)
    return regressor(sp, X, DX, DDX) @ parameters_of(sp)


def regressor_pinocchio(sp: StewartParameters, x, dx, ddx, identical_legs: bool = True) -> np.ndarray:
    """``Y`` (N, 6, 30|130) from ``pin.computeJointTorqueRegressor`` on the opened tree: per joint ten
    columns of tree torques, each solved for the leg forces with the closures' forces
    (``tau = S^T f + J_c^T lambda``, least squares), summed over the legs when they are identical."""
    import pinocchio as pin

    from ...pinocchio_model import loop_jacobian
    from .urdf import closed_chain, tree_state

    chain = closed_chain(sp)
    m, d = chain.model, chain.model.createData()
    X, DX, DDX = (np.atleast_2d(np.asarray(a, float)) for a in (x, dx, ddx))
    order = [chain.actuated_joints.index(f"leg{i}_actuator") for i in range(1, 7)]
    na = len(chain.actuated_v)
    out = []
    for s in zip(X, DX, DDX, strict=True):
        Q, V, A = tree_state(chain, sp, *s)
        Yt = pin.computeJointTorqueRegressor(m, d, Q, V, A)

        def block(name, Yt=Yt):
            j = m.getJointId(name)
            return Yt[:, N_BODY * (j - 1):N_BODY * j]

        T = assemble(block("pitch"), [block(f"leg{i}_beta") for i in range(1, 7)],
                     [block(f"leg{i}_actuator") for i in range(1, 7)], identical_legs)
        S = np.hstack([chain.selection.T, loop_jacobian(chain, Q).T])
        sol, *_ = np.linalg.lstsq(S, T, rcond=None)
        out.append(sol[:na][order])
    return np.stack(out)


# ---------------------------------------------------------------------------
# what the identification needs of the machine besides the regressor
# ---------------------------------------------------------------------------
def workspace_samples(sp: StewartParameters, n: int = 400, seed: int = 0, angle: float = 0.5
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random poses within the heave range, +-0.1 m of surge and sway and ``+-angle / 2`` rad about the
    neutral pose (where no leg lines up with another), with random rates and accelerations (N, 6) each."""
    rng = np.random.default_rng(seed)
    lo, hi = sp.heave_range
    x = sp.neutral_pose + rng.uniform(-1.0, 1.0, (n, 6)) * [0.1, 0.1, 0.0, *[0.5 * angle] * 3]
    x[:, 2] = rng.uniform(lo, hi, n)
    return x, rng.normal(0.0, 0.5, (n, 6)), rng.normal(0.0, 2.0, (n, 6))


def excitation_limits(sp: StewartParameters):
    """``margins(x, dx, ddx) -> (N, k)``: every pose limit per leg, the leg speeds and the leg forces
    (the compiled kernel's) along a motion (:func:`.workspace.motion_margins`), the names of its columns,
    and the typical amplitude of each pose axis (m, rad) an excitation's Fourier coefficients are scaled
    by."""
    from . import fast
    from .workspace import motion_margins

    model = fast.build_model(sp)
    x0 = np.asarray(sp.neutral_pose, float)[None]
    names = motion_margins(sp, x0, np.zeros((1, 6)), np.zeros((1, 6)))[1]

    def margins(x, dx, ddx):
        return motion_margins(sp, x, dx, fast.forces_unchecked(model, x, dx, ddx)[0])[0]

    return margins, names, np.array([0.15, 0.15, 0.1, 0.25, 0.25, 0.3])


def shared_parameters(sp: StewartParameters):
    """The parameter set that holds the keys every machine has (the inertial ones, ``platform_mass``
    ...; the ``[motion]`` limits): ``sp.shared``."""
    return sp.shared


def with_shared_parameters(sp: StewartParameters, shared) -> StewartParameters:
    """``sp`` with its shared keys (:func:`shared_parameters`) those of ``shared``."""
    import dataclasses

    return dataclasses.replace(sp, shared=shared)


def check_neutral(sp: StewartParameters, where: str = "") -> None:
    """Refuse a neutral pose outside the workspace: :class:`~motionbase.params.ParameterError` naming
    ``where`` (the file) and the limit with the smallest margin there."""
    from ...params import ParameterError
    from .workspace import is_inside, pose_margins

    if not is_inside(sp, sp.neutral_pose):
        m = pose_margins(sp, sp.neutral_pose)
        pre = f"{where}: " if where else ""
        raise ParameterError(f"{pre}the neutral pose is outside the workspace: {min(m, key=m.get)}")


def data_columns_note() -> str:
    """What an error about a measurement file's missing column adds: the Stewart platform's columns."""
    return f" (a stewart6 file's data has columns t,{','.join(DOF_NAMES)},f1..f{N_LEGS})"
