"""The paper's machine's part ``regressor``: its leg forces are linear in the inertial parameters,
``f = Y(x, dx, ddx) pi``, and what the identification needs of the machine besides.

The part's interface (the same names in every room's ``regressor.py``,
:mod:`motionbase.identification`): ``N_LEGS`` (the legs: the rows of ``Y``; the pose coordinates are
the room's ``DOF_NAMES``), ``parameter_names(identical_legs)``, ``parameters_of(params,
identical_legs)``, ``regressor(params, x, dx, ddx, identical_legs, platform_only)``,
``regressor_pinocchio(params, x, dx, ddx, identical_legs)``, ``workspace_samples(params, n, seed,
angle)`` (random poses, rates and accelerations to find the base parameters on),
``excitation_limits(params)`` (every limit's margin along a motion, their names and the pose axes'
typical amplitudes), ``shared_parameters(params)`` and ``with_shared_parameters(params, shared)`` (the
:class:`~motionbase.params.Parameters` holding the keys every machine has: the inertial ones, the
``[motion]`` limits; and the machine's parameters with it replaced), ``check_neutral(params, where)``
(refuses a neutral pose outside the workspace) and ``data_columns_note()`` (what an error about a
measurement file's missing column adds).

``pi`` stacks, per moving body, the ten inertial parameters in Pinocchio's order,
``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)``, with the first moment
``m c`` and the inertia ``I`` about the body frame's origin, in the body frame: the
platform (frame ``xyz`` at ``M``), the lower link (cylinder, frame ``Rz(alpha) Ry(beta)``
at ``a_i``) and the upper link (rod, the same axes at ``A_i``) of each leg. With
identical legs (the default) the three legs share their link parameters: 30 columns;
otherwise 70.

Two independent routes build ``Y``:

- :func:`regressor` (the natural orthogonal complement's way, numpy, batched): each
  body's Newton-Euler wrench about its frame origin is linear in its parameters,
  ``F = m (a_O - g) + alpha x R h + omega x (omega x R h)``,
  ``N_O = R I R^T alpha + omega x (R I R^T omega) + R h x (a_O - g)``; the virtual power
  of the wrenches, ``Q = sum_k G_k^T F_k + Omega_k^T N_k`` (``G_k``, ``Omega_k`` the
  task-velocity Jacobians of the origin and of the angular velocity), are the task
  forces, and ``f = J_x^-T Q`` (eq. 34 with ``N`` at the frame origins);
- :func:`regressor_pinocchio`: ``pin.computeJointTorqueRegressor`` on the opened tree
  (10 columns per joint) along the closed-chain motion, each column mapped to leg forces
  the way the forces are, ``f = J_x^-T N_tree^T tau`` (the loop forces drop out;
  :func:`motionbase.fast.forces_from_tree`).
"""

from __future__ import annotations

import numpy as np

from ...params import Parameters
from ..body_regressor import N_BODY, assemble, names_of_bodies, ups_parameters
from ..body_regressor import body_columns as _body_columns
from ..body_regressor import cross as _cross
from .kinematics import _task_jacobian, inverse_kinematics

__all__ = ["N_LEGS", "parameter_names", "parameters_of", "regressor", "regressor_pinocchio",
           "workspace_samples", "excitation_limits", "shared_parameters",
           "with_shared_parameters", "check_neutral", "data_columns_note"]

#: the number of legs (the rows of ``Y``)
N_LEGS = 3


def parameter_names(identical_legs: bool = True) -> list[str]:
    """``platform.m``, ``lower.mx``, ... (separate legs: ``lower1.m`` .. ``upper3.Izz``)."""
    return names_of_bodies(3, identical_legs)


def parameters_of(params: Parameters, identical_legs: bool = True) -> np.ndarray:
    """``pi`` (30,) or (70,), the order of :func:`parameter_names`."""
    return ups_parameters(params, 3, identical_legs)


def _leg_frames(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    z = np.zeros_like(ca)
    Rz = np.stack([np.stack([ca, -sa, z], -1), np.stack([sa, ca, z], -1), np.stack([z, z, z + 1], -1)], -2)
    Ry = np.stack([np.stack([cb, z, sb], -1), np.stack([z, z + 1, z], -1), np.stack([-sb, z, cb], -1)], -2)
    return Rz @ Ry


def regressor(
    params: Parameters,
    x: np.ndarray,
    dx: np.ndarray,
    ddx: np.ndarray,
    identical_legs: bool = True,
    platform_only: bool = False,
) -> np.ndarray:
    """``Y`` (N, 3, 30) (or (N, 3, 70)) with ``f = Y pi`` (NOC route, module docstring). Only the
    geometry and gravity of ``params`` are used, never its inertial values. ``platform_only``:
    the platform's ten columns alone (N, 3, 10)."""
    x, dx, ddx = (np.atleast_2d(np.asarray(a, float)) for a in (x, dx, ddx))
    n = x.shape[0]
    k = inverse_kinematics(params, x, dx, ddx)
    m = k.platform
    g = params.gravity_vector
    phi = x[:, 1]
    cf, sf = np.cos(phi), np.sin(phi)
    z = np.zeros(n)
    # task Jacobians: columns are d/d(dh), d/d(dphi), d/d(dpsi)
    W_p = np.zeros((n, 3, 3))
    W_p[:, 0, 1] = 1.0
    W_p[:, 1, 2], W_p[:, 2, 2] = cf, sf
    G_p = np.zeros((n, 3, 3))
    G_p[:, 2, 0] = 1.0
    plat = _body_columns(m.R, m.omega, m.domega, m.ddp, g, G_p, W_p)
    if platform_only:
        return np.linalg.solve(np.swapaxes(_task_jacobian(k, phi), 1, 2), plat)
    # each unit task rate gives the legs' joint rates and tip velocity (they are linear in dx)
    unit = [inverse_kinematics(params, x, np.broadcast_to(np.eye(3)[j], x.shape)) for j in range(3)]
    lower, upper = [], []
    for i in range(3):
        a, b = k.alpha[:, i], k.beta[:, i]
        da, db, dda, ddb = k.dalpha[:, i], k.dbeta[:, i], k.ddalpha[:, i], k.ddbeta[:, i]
        R = _leg_frames(a, b)
        ua = np.stack([-np.sin(a), np.cos(a), z], -1)
        Z0 = np.broadcast_to([0.0, 0.0, 1.0], (n, 3))
        w = da[:, None] * Z0 + db[:, None] * ua
        dua = da[:, None] * _cross(Z0, ua)
        dw = dda[:, None] * Z0 + ddb[:, None] * ua + db[:, None] * dua
        W = np.stack([u.dalpha[:, i, None] * Z0 + u.dbeta[:, i, None] * ua for u in unit], -1)
        r = k.r[:, i]
        aA = m.ddp + _cross(m.domega, r) + _cross(m.omega, _cross(m.omega, r))
        GA = np.stack([u.dq[:, i, None] * u.e[:, i] + u.q[:, i, None] * u.de[:, i] for u in unit], -1)
        lower.append(_body_columns(R, w, dw, np.zeros((n, 3)), g, None, W))
        upper.append(_body_columns(R, w, dw, aA, g, GA, W))
    Q = assemble(plat, lower, upper, identical_legs)  # (N, 3, P) task forces
    J = _task_jacobian(k, phi)
    return np.linalg.solve(np.swapaxes(J, 1, 2), Q)


def regressor_pinocchio(
    params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, identical_legs: bool = True
) -> np.ndarray:
    """``Y`` (N, 3, 30|70) from ``pin.computeJointTorqueRegressor`` on the opened tree (a
    per-sample loop; module docstring)."""
    import pinocchio as pin

    from . import fast
    from .closed_chain import MotionBaseModel

    mb = MotionBaseModel(params)
    model = mb.model
    data = model.createData()
    fm = fast.build_model(params)
    fd = fm.create_data()
    jid = {
        name: model.getJointId(name)
        for name in ["central_pitch"] + [f"leg{i}_{j}" for i in (1, 2, 3) for j in ("beta", "actuator")]
    }
    X, DX, DDX = (np.ascontiguousarray(np.atleast_2d(np.asarray(a, float))) for a in (x, dx, ddx))
    Q, V, A = mb.tree_state(X, DX, DDX)
    P = 30 if identical_legs else 70
    out = np.zeros((X.shape[0], 3, P))
    order = mb._order
    for s in range(X.shape[0]):
        Yt = pin.computeJointTorqueRegressor(model, data, Q[s], V[s], A[s])

        def block(name, Yt=Yt):
            j = jid[name]
            return Yt[:, N_BODY * (j - 1):N_BODY * j]

        T = np.ascontiguousarray(assemble(block("central_pitch"), [block(f"leg{i}_beta") for i in (1, 2, 3)],
                                          [block(f"leg{i}_actuator") for i in (1, 2, 3)], identical_legs))
        for c in range(P):
            out[s, :, c] = fast.forces_from_tree(fm, fd, X[s], np.ascontiguousarray(T[:, c]), order,
                                                 check=False)   # a regressor column, any pose
    return out


# ---------------------------------------------------------------------------
# what the identification needs of the machine besides the regressor
# ---------------------------------------------------------------------------
def workspace_samples(params: Parameters, n: int = 400, seed: int = 0, angle: float = 0.5
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random poses within the heave range and ``+-angle`` rad of roll and pitch, with random rates and
    accelerations (N, 3) each."""
    rng = np.random.default_rng(seed)
    lo, hi = params.heave_range
    x = np.column_stack([rng.uniform(lo, hi, n), rng.uniform(-angle, angle, (n, 2))])
    return x, rng.normal(0.0, 0.5, (n, 3)), rng.normal(0.0, 2.0, (n, 3))


def excitation_limits(params: Parameters):
    """``margins(x, dx, ddx) -> (N, k)``: every limit's margin along a motion
    (:func:`.margins.motion_margins`), the names of its columns, and the typical amplitude of each pose
    axis (m, rad) an excitation's Fourier coefficients are scaled by. A neutral pose outside the
    workspace raises :class:`~motionbase.params.ParameterError` (:func:`.margins.build_workspace`)."""
    from .margins import LIMIT_NAMES, build_workspace, motion_margins

    model = build_workspace(params)
    return (lambda x, dx, ddx: motion_margins(model, x, dx, ddx)[0]), list(LIMIT_NAMES), \
        np.array([0.2, 0.5, 0.5])


def shared_parameters(params: Parameters) -> Parameters:
    """The parameter set that holds the keys every machine has (the inertial ones, ``platform_mass``
    ...; the ``[motion]`` limits): ``params`` itself."""
    return params


def with_shared_parameters(params: Parameters, shared: Parameters) -> Parameters:
    """``params`` with the keys of :func:`shared_parameters` those of ``shared``: ``shared`` itself."""
    return shared


def check_neutral(params: Parameters, where: str = "") -> None:
    """Refuse a neutral pose outside the workspace: :class:`~motionbase.params.ParameterError` naming
    ``geometry.neutral`` and the limit (:func:`.margins.build_workspace`; ``where`` is not needed)."""
    from .margins import build_workspace

    build_workspace(params)


def data_columns_note() -> str:
    """What an error about a measurement file's missing column adds: nothing (its columns are the
    spec's, ``t,h,phi,psi,f1,f2,f3``)."""
    return ""
