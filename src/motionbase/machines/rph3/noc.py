"""Newton-Euler equations reduced by the natural orthogonal complement (paper, section 3).

The seven moving bodies, in the order of eq. (39), are the lower and upper link
of legs 1, 2, 3 and the moving platform (the central leg is massless). Each has
the twist ``t_k = [omega_k; dc_k]`` (eq. 27), the extended mass matrix
``M_k = diag(I_k, m_k 1)`` and the angular-velocity matrix
``Omega_k = diag(omega_k x, 0)`` (eq. 28), assembled into the 42-dimensional
system ``M dt + Omega M t = w^E + w^C`` (eq. 29-33). With ``t = N dq`` (eq. 41),
premultiplying by ``N^T`` removes the constraint wrenches (eq. 34):

    tau = N^T (M N ddq + (M dN + Omega M N) dq - w^G)

and ``tau`` is the vector of actuator forces, because the leg lengths are the
independent coordinates. This module does not import Pinocchio.

Bad input is refused by name (:mod:`motionbase.errors`): NaN or infinite values, or a batch
given transposed, raise :class:`~motionbase.errors.InputError`; :func:`leg_forces` also refuses
poses outside the heave range or the attitude range and singular ones with
:class:`~motionbase.errors.OutsideWorkspaceError`
(:func:`~motionbase.machines.rph3.kinematics.check_forces_workspace`). ``check=False`` skips both.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...errors import InputError, as_samples, require_finite
from ...params import Parameters
from ...trajectory import Trajectory
from .kinematics import (
    LEG_COLUMNS,
    LegKinematics,
    _as_batch,
    _leg_partials,
    _skew,
    _t_inverse,
    _task_jacobian,
    check_forces_workspace,
    inverse_kinematics,
    passive_jacobian,
    require_finite_forces,
)

__all__ = [
    "BODY_NAMES",
    "NaturalComplement",
    "ReducedModel",
    "natural_orthogonal_complement",
    "body_inertias",
    "body_twists",
    "generalized_forces",
    "leg_forces",
    "reduced_model",
    "forward_dynamics",
    "DynamicsError",
]

#: Body order of the generalised twist (eq. 39).
BODY_NAMES = ("leg1_lower", "leg1_upper", "leg2_lower", "leg2_upper", "leg3_lower",
              "leg3_upper", "platform")


class DynamicsError(RuntimeError):
    """Forward dynamics failed (integrator error or a pose that cannot be continued)."""


@dataclass(frozen=True)
class NaturalComplement:
    """``N`` and ``dN`` (n, 42, 3) with the parts of eq. (40)-(43).

    ``N1`` (n, 42, 3) and ``N2`` (n, 42, 6): ``t = N1 dq + N2 dbeta``; ``J`` (n, 6, 3)
    of eq. (19) and its rate ``dJ``.
    """

    N: np.ndarray
    dN: np.ndarray
    N1: np.ndarray
    N2: np.ndarray
    J: np.ndarray
    dJ: np.ndarray


def _lambda(alpha: np.ndarray) -> np.ndarray:
    """``Lambda`` (n, 3, 3, 2): ``omega_leg = Lambda [dalpha, dbeta]``.

    The leg frame is ``Rz(alpha) Ry(beta)``, so ``omega = dalpha Z0 + dbeta Rz(alpha) Y0``
    ``= [-dbeta sin alpha, dbeta cos alpha, dalpha]`` (eq. 37 as printed has slips).
    """
    ca, sa = np.cos(alpha), np.sin(alpha)
    z, o = np.zeros_like(ca), np.ones_like(ca)
    return np.stack([np.stack([z, -sa], -1), np.stack([z, ca], -1), np.stack([o, z], -1)], -2)


def _lambda_rate(alpha: np.ndarray, dalpha: np.ndarray) -> np.ndarray:
    ca, sa = np.cos(alpha), np.sin(alpha)
    z = np.zeros_like(ca)
    return np.stack([np.stack([z, -ca * dalpha], -1), np.stack([z, -sa * dalpha], -1),
                     np.stack([z, z], -1)], -2)


# vect(dH) = V ds for ds = [ds_1; ds_2; ds_3] (9,), with dH columns ds_k - dp.
_V = np.zeros((3, 9))
for _k in range(3):
    _V[:, 3 * _k:3 * _k + 3] = 0.5 * (_skew(np.eye(3)[_k]) - _skew(np.ones(3)) / 3.0)
_MEAN = np.tile(np.eye(3), 3) / 3.0  # dp = _MEAN ds (eq. 21)


def natural_orthogonal_complement(params: Parameters, k: LegKinematics) -> NaturalComplement:
    """The NOC ``N = N1 + N2 J`` (eq. 42) and ``dN = dN1 + dN2 J + N2 dJ`` (eq. 43).

    Leg ``i``, with ``Gamma_i = [de/dalpha, de/dbeta]`` (``de_i = Gamma_i [dalpha_i, dbeta_i]``):

    - lower link (eq. 35): ``t_1i = [Lambda_i; l_1 Gamma_i] [dalpha_i, dbeta_i]``;
    - upper link (eq. 36): ``t_2i = [0; e_i] dq_i + [Lambda_i; (q_i - l_2) Gamma_i] [dalpha_i, dbeta_i]``;
    - platform (eq. 38): the points ``s_i`` move with ``ds_i = e_i dq_i + q_i Gamma_i [...]``;
      ``dp`` is their mean (eq. 21), ``omega = T^-1 vect(dH)`` (eq. 22-23) and the centre of
      mass moves with ``dp + omega x R r*``.

    ``l_1`` is ``legs.lower_com`` and ``l_2`` is ``legs.upper_com``.
    """
    n = k.q.shape[0]
    alpha, beta, q, dq = k.alpha, k.beta, k.q, k.dq
    pj = passive_jacobian(params, q, alpha, beta, dq, check=False)
    e_a, e_b, e_aa, e_ab, e_bb = _leg_partials(alpha, beta)
    gam = np.stack([e_a, e_b], -1)
    da, db = k.dalpha[..., None], k.dbeta[..., None]
    dgam = np.stack([e_aa * da + e_ab * db, e_ab * da + e_bb * db], -1)
    lam, dlam = _lambda(alpha), _lambda_rate(alpha, k.dalpha)
    l1, l2 = params.lower_com, params.upper_com

    N1 = np.zeros((n, 7, 6, 3))
    N2 = np.zeros((n, 7, 6, 6))
    dN1 = np.zeros_like(N1)
    dN2 = np.zeros_like(N2)
    for leg in range(3):
        lo, up, cols = 2 * leg, 2 * leg + 1, slice(2 * leg, 2 * leg + 2)
        N2[:, lo, :3, cols] = lam[:, leg]
        N2[:, lo, 3:, cols] = l1 * gam[:, leg]
        N2[:, up, :3, cols] = lam[:, leg]
        N2[:, up, 3:, cols] = (q[:, leg] - l2)[:, None, None] * gam[:, leg]
        N1[:, up, 3:, leg] = k.e[:, leg]
        dN2[:, lo, :3, cols] = dlam[:, leg]
        dN2[:, lo, 3:, cols] = l1 * dgam[:, leg]
        dN2[:, up, :3, cols] = dlam[:, leg]
        dN2[:, up, 3:, cols] = (dq[:, leg, None, None] * gam[:, leg]
                                + (q[:, leg] - l2)[:, None, None] * dgam[:, leg])
        dN1[:, up, 3:, leg] = k.de[:, leg]

    # platform: t_MP = W ds, ds = S1 dq + S2 dbeta
    H = np.swapaxes(k.r, 1, 2)
    _warn_near_trace_zero(H, k.platform)
    dH = np.swapaxes(np.cross(k.platform.omega[:, None, :], k.r), 1, 2)
    Ti = _t_inverse(H)
    tr_dH = np.trace(dH, axis1=1, axis2=2)
    dT = 0.5 * (tr_dH[:, None, None] * np.eye(3) - dH)
    dTi = -Ti @ dT @ Ti
    c_rel = np.einsum("nij,j->ni", k.platform.R, params.platform_com)
    dc_rel = np.cross(k.platform.omega, c_rel)
    W_w, dW_w = Ti @ _V, dTi @ _V
    W = np.concatenate([W_w, _MEAN - _skew(c_rel) @ W_w], axis=1)
    dW = np.concatenate([dW_w, -_skew(dc_rel) @ W_w - _skew(c_rel) @ dW_w], axis=1)
    S1 = np.zeros((n, 9, 3))
    S2 = np.zeros((n, 9, 6))
    dS1 = np.zeros_like(S1)
    dS2 = np.zeros_like(S2)
    for leg in range(3):
        rows, cols = slice(3 * leg, 3 * leg + 3), slice(2 * leg, 2 * leg + 2)
        S1[:, rows, leg] = k.e[:, leg]
        dS1[:, rows, leg] = k.de[:, leg]
        S2[:, rows, cols] = q[:, leg, None, None] * gam[:, leg]
        dS2[:, rows, cols] = dq[:, leg, None, None] * gam[:, leg] + q[:, leg, None, None] * dgam[:, leg]
    N1[:, 6] = W @ S1
    N2[:, 6] = W @ S2
    dN1[:, 6] = dW @ S1 + W @ dS1
    dN2[:, 6] = dW @ S2 + W @ dS2

    N1, N2 = N1.reshape(n, 42, 3), N2.reshape(n, 42, 6)
    dN1, dN2 = dN1.reshape(n, 42, 3), dN2.reshape(n, 42, 6)
    N = N1 + N2 @ pj.J
    dN = dN1 + dN2 @ pj.J + N2 @ pj.dJ
    return NaturalComplement(N, dN, N1, N2, pj.J, pj.dJ)


class NOCAccuracyWarning(UserWarning):
    """The paper's route loses digits near ``tr H = 0`` (eq. 23; ``docs/errata.md``)."""


#: ``cond(T)`` above which :func:`natural_orthogonal_complement` warns (5 with the platform
#: level; at 1e3 about two and a half digits of the level pose's accuracy are gone).
TRACE_WARNING_COND = 1e3


def _warn_near_trace_zero(H: np.ndarray, platform) -> None:
    """Warn, naming the worst pose, where ``T = (tr H 1 - H)/2`` of eq. (23) is ill-conditioned."""
    tr = np.trace(H, axis1=1, axis2=2)
    T = 0.5 * (tr[:, None, None] * np.eye(3) - H)
    cond = np.linalg.cond(T)
    bad = cond > TRACE_WARNING_COND
    if not bad.any():
        return
    i = int(np.argmax(cond))
    R = platform.R[i]
    h, phi, psi = platform.p[i, 2], math.atan2(-R[1, 2], R[2, 2]), math.asin(max(-1.0, min(1.0, R[0, 2])))
    digits = math.log10(cond[i] / 5.0)
    warnings.warn(
        f"the paper's NOC route (eq. 23 divides by tr H) loses about {digits:.0f} digits near tr H = 0: "
        f"{int(bad.sum())} sample(s) with cond(T) > {TRACE_WARNING_COND:g}, the worst at sample {i} "
        f"(h = {h:.4f} m, phi = {math.degrees(phi):.2f} deg, psi = {math.degrees(psi):.2f} deg; "
        f"tr H = {tr[i]:.3g}, cond(T) = {cond[i]:.3g}); motionbase.fast.leg_forces has no such loss",
        NOCAccuracyWarning,
        stacklevel=4,
    )


def _leg_frames(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """``Rz(alpha) Ry(beta)`` (..., 3, 3): the leg frame, ``z`` along ``e`` (spec)."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    z = np.zeros_like(ca)
    return np.stack([np.stack([ca * cb, -sa, ca * sb], -1), np.stack([sa * cb, ca, sa * sb], -1),
                     np.stack([-sb, z, cb], -1)], -2)


def body_inertias(params: Parameters, k: LegKinematics) -> tuple[np.ndarray, np.ndarray]:
    """Masses (7,) and inertias about the centres of mass in ``X0Y0Z0`` (n, 7, 3, 3).

    Leg links carry ``legs.*_inertia`` in the leg frame ``Rz(alpha) Ry(beta)``; the
    platform ``platform.inertia`` in ``xyz``: ``I = R I_local R^T``.
    """
    n = k.q.shape[0]
    masses = np.array([params.lower_mass, params.upper_mass] * 3 + [params.platform_mass])
    frames = _leg_frames(k.alpha, k.beta)  # (n, 3, 3, 3)
    inertia = np.empty((n, 7, 3, 3))
    for leg in range(3):
        Rl = frames[:, leg]
        inertia[:, 2 * leg] = Rl @ params.lower_inertia @ np.swapaxes(Rl, 1, 2)
        inertia[:, 2 * leg + 1] = Rl @ params.upper_inertia @ np.swapaxes(Rl, 1, 2)
    R = k.platform.R
    inertia[:, 6] = R @ params.platform_inertia @ np.swapaxes(R, 1, 2)
    return masses, inertia


def body_twists(nc: NaturalComplement, dq: np.ndarray, check: bool = True) -> np.ndarray:
    """Body twists ``t = N dq`` (n, 7, 6), rows ``[omega; dc]`` per body (eq. 41); ``dq`` (n, 3)."""
    if check:
        dq = as_samples("dq", dq, 3, LEG_COLUMNS, rows=nc.N.shape[0])
    return np.einsum("nij,nj->ni", nc.N, dq).reshape(-1, 7, 6)


def generalized_forces(masses: np.ndarray, inertias: np.ndarray, N: np.ndarray, dN: np.ndarray,
                       dq: np.ndarray, ddq: np.ndarray, gravity: np.ndarray,
                       check: bool = True) -> np.ndarray:
    """``N^T (M N ddq + (M dN + Omega M N) dq - w^G)`` (eq. 34) for any system of rigid bodies.

    ``masses`` (B,), ``inertias`` (n, B, 3, 3) about the centres of mass in the
    world frame, ``N, dN`` (n, 6B, m) mapping generalised speeds to twists
    ``[omega_k; dc_k]``, ``gravity`` the acceleration vector (3,). The gravity
    wrench of body ``k`` is ``[0; m_k g]``. Returns (n, m) generalised forces.
    Nothing here is specific to the motion base. NaN or infinite values in any argument raise
    :class:`~motionbase.errors.InputError` naming it (``check=False`` skips the test).
    """
    if check:
        masses, inertias, N, dN, dq, ddq, gravity = (
            require_finite(k, v) for k, v in (("masses", masses), ("inertias", inertias), ("N", N),
                                              ("dN", dN), ("dq", dq), ("ddq", ddq), ("gravity", gravity)))
        if (N.ndim != 3 or dN.shape != N.shape or dq.shape != (N.shape[0], N.shape[2])
                or ddq.shape != dq.shape):
            raise InputError(f"N, dN (n, 6B, m) and dq, ddq (n, m) expected, got {N.shape}, {dN.shape}, "
                             f"{dq.shape}, {ddq.shape}")
    n, rows, m = N.shape
    B = rows // 6
    t = np.einsum("nij,nj->ni", N, dq).reshape(n, B, 6)
    dt = (np.einsum("nij,nj->ni", N, ddq) + np.einsum("nij,nj->ni", dN, dq)).reshape(n, B, 6)
    w = t[..., :3]
    Iw = np.einsum("nbij,nbj->nbi", inertias, w)
    moment = np.einsum("nbij,nbj->nbi", inertias, dt[..., :3]) + np.cross(w, Iw)
    force = masses[None, :, None] * (dt[..., 3:] - gravity)
    wrench = np.concatenate([moment, force], axis=-1).reshape(n, rows)
    return np.einsum("nij,ni->nj", N, wrench)


def leg_forces(params: Parameters, x: np.ndarray | Trajectory, dx: np.ndarray | None = None,
               ddx: np.ndarray | None = None, check: bool = True) -> np.ndarray:
    """Actuator forces ``f_i`` (N, 3) along a platform motion, eq. (34) with ``tau = N^T w^M``.

    ``x, dx, ddx`` are task samples ``(h, phi, psi)`` (N, 3) and rates (or pass a
    :class:`~motionbase.trajectory.Trajectory`); one sample ``(3,)`` gives ``(3,)``. A ``(3, 3)``
    array is three samples. Positive ``f_i`` pushes the platform away from the base (spec).
    Gravity acts along ``-Z0``.

    Refused, before anything is computed: NaN or infinite values and a transposed ``(3, N)``
    batch (:class:`~motionbase.errors.InputError` naming the argument, row and column), and a
    pose outside ``geometry.heave_range`` or the attitude range, or singular
    (:class:`~motionbase.errors.OutsideWorkspaceError` naming the sample,
    :func:`~motionbase.machines.rph3.kinematics.check_forces_workspace`). ``check=False`` skips
    both tests (the forces of such poses are then whatever the equations give).
    """
    if isinstance(x, Trajectory):
        x, dx, ddx = x.x, x.dx, x.ddx
    single = np.ndim(x) == 1
    X = _as_batch(x, "x", check=check)
    DX = _as_batch(dx, "dx", X, check=check)
    DDX = _as_batch(ddx, "ddx", X, check=check)
    n = X.shape[0]
    if n <= _BLOCK:
        f = _leg_forces(params, X, DX, DDX, check)
        return f[0] if single else f
    out = np.empty((n, 3))
    for a in range(0, n, _BLOCK):  # blocks: the intermediates (~14 kB a sample) stay small
        b = min(n, a + _BLOCK)
        out[a:b] = _leg_forces(params, X[a:b], DX[a:b], DDX[a:b], check, a)
    return out


def _leg_forces(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, check: bool,
                first: int = 0) -> np.ndarray:
    """:func:`leg_forces` of checked samples (n, 3); the workspace test (``check``) names samples
    from ``first``."""
    k = inverse_kinematics(params, x, dx, ddx, check=False)
    if check:
        check_forces_workspace(params, x, _task_jacobian(k, x[:, 1]), first=first, check=False)
    nc = natural_orthogonal_complement(params, k)
    masses, inertia = body_inertias(params, k)
    f = generalized_forces(masses, inertia, nc.N, nc.dN, k.dq, k.ddq, params.gravity_vector, check=False)
    require_finite_forces(f, x)
    return f


#: Samples per block of :func:`leg_forces` (its arrays of a block take about 60 MB).
_BLOCK = 4096


@dataclass(frozen=True)
class ReducedModel:
    """The reduced equations of motion (batched), in leg and in task coordinates.

    Leg coordinates: ``mass @ ddq + velocity + gravity = f`` with ``mass = N^T M N``
    (n, 3, 3), ``velocity = N^T (M dN + Omega M N) dq`` and ``gravity = -N^T w^G`` (n, 3).

    Task coordinates ``x = (h, phi, psi)``, with ``dq = J_x dx`` and
    ``ddq = J_x ddx + dJ_x dx``: ``task_mass @ ddx + task_velocity + task_gravity = J_x^T f``,
    ``task_mass = J_x^T mass J_x``, ``task_velocity = J_x^T (mass dJ_x dx + velocity)``,
    ``task_gravity = J_x^T gravity``. ``jacobian`` is ``J_x`` (n, 3, 3).
    """

    mass: np.ndarray
    velocity: np.ndarray
    gravity: np.ndarray
    jacobian: np.ndarray
    task_mass: np.ndarray
    task_velocity: np.ndarray
    task_gravity: np.ndarray

    def leg_forces(self, ddq: np.ndarray, check: bool = True) -> np.ndarray:
        """``f = mass ddq + velocity + gravity``; ``ddq`` (n, 3) leg accelerations (NaN or infinite:
        :class:`~motionbase.errors.InputError`, unless ``check=False``)."""
        ddq = as_samples("ddq", ddq, 3, LEG_COLUMNS, rows=self.mass.shape[0], check=check)
        return np.einsum("nij,nj->ni", self.mass, ddq) + self.velocity + self.gravity

    def task_acceleration(self, f: np.ndarray, check: bool = True) -> np.ndarray:
        """``ddx`` for leg forces ``f`` (n, 3): forward dynamics in task coordinates (NaN or infinite
        forces: :class:`~motionbase.errors.InputError`, unless ``check=False``)."""
        f = as_samples("f", f, 3, LEG_COLUMNS, rows=self.mass.shape[0], check=check)
        rhs = np.einsum("nji,nj->ni", self.jacobian, f) - self.task_velocity - self.task_gravity
        return np.linalg.solve(self.task_mass, rhs[..., None])[..., 0]


def reduced_model(params: Parameters, x: np.ndarray, dx: np.ndarray | None = None,
                  check: bool = True) -> ReducedModel:
    """Mass matrix, velocity and gravity terms at poses ``x`` (N, 3) with rates ``dx`` (eq. 34).

    NaN or infinite values and transposed batches raise :class:`~motionbase.errors.InputError`
    (``check=False`` skips the finiteness test); the workspace is not checked (forward dynamics
    may leave it)."""
    x = _as_batch(x, "x", check=check)
    dx = _as_batch(dx, "dx", x, check=check)
    k = inverse_kinematics(params, x, dx, check=False)  # ddx = 0: k.ddq is the bias dJ_x dx
    nc = natural_orthogonal_complement(params, k)
    masses, inertia = body_inertias(params, k)
    n = x.shape[0]
    zero = np.zeros((n, 3))
    g = params.gravity_vector
    velocity = generalized_forces(masses, inertia, nc.N, nc.dN, k.dq, zero, np.zeros(3), check=False)
    gravity = generalized_forces(masses, inertia, nc.N, nc.dN, zero, zero, g, check=False)
    Nb = nc.N.reshape(n, 7, 6, 3)
    mass = (np.einsum("nbki,nbkl,nblj->nij", Nb[:, :, :3], inertia, Nb[:, :, :3])
            + np.einsum("b,nbki,nbkj->nij", masses, Nb[:, :, 3:], Nb[:, :, 3:]))
    Jx = _task_jacobian(k, x[:, 1])
    JT = np.swapaxes(Jx, 1, 2)
    task_velocity = np.einsum("nij,nj->ni", JT, np.einsum("nij,nj->ni", mass, k.ddq) + velocity)
    return ReducedModel(mass, velocity, gravity, Jx, JT @ mass @ Jx, task_velocity,
                        np.einsum("nij,nj->ni", JT, gravity))


def forward_dynamics(
    params: Parameters,
    forces: Callable[[float], np.ndarray] | tuple[np.ndarray, np.ndarray],
    t: np.ndarray,
    x0: np.ndarray,
    dx0: np.ndarray | None = None,
    method: str = "DOP853",
    rtol: float = 1e-11,
    atol: float = 1e-12,
    dt: float | None = None,
) -> Trajectory:
    """Integrate the reduced equations in task coordinates under given leg forces.

    ``task_mass ddx = J_x^T f - task_velocity - task_gravity`` (see :class:`ReducedModel`)
    from ``x0, dx0`` at ``t[0]``; returns the motion sampled at ``t``. ``forces`` is a
    callable ``f(t) -> (3,)`` or samples ``(t_f, f)`` interpolated by a cubic spline.
    ``method`` is any :func:`scipy.integrate.solve_ivp` method (adaptive, ``rtol`` and
    ``atol``) or ``"rk4"``: classical fixed-step Runge-Kutta with step ``dt``
    (default: the spacing of ``t``, which must then be uniform or ``dt`` given
    as a divisor of every spacing).

    NaN or infinite values in ``t``, ``x0``, ``dx0``, the force samples or a force the callable
    returns raise :class:`~motionbase.errors.InputError` naming them.
    """
    from scipy import integrate, interpolate

    from ...errors import as_sample

    t = require_finite("t", t)
    if callable(forces):
        def force_at(time: float) -> np.ndarray:
            f = np.asarray(forces(time), float)
            if f.shape != (3,) or not np.isfinite(f).all():
                raise InputError(f"forces({time:.6g}): expected three finite leg forces, got {f.tolist()}")
            return f
    else:
        tf, ff = forces
        tf = require_finite("forces[0] (t_f)", tf)
        ff = as_samples("forces[1] (f)", ff, 3, LEG_COLUMNS, rows=tf.shape[0] if tf.ndim == 1 else None)
        spline = interpolate.CubicSpline(tf, ff, axis=0)

        def force_at(time: float) -> np.ndarray:
            return spline(time)

    def rhs(time: float, state: np.ndarray) -> np.ndarray:
        x, dx = state[:3], state[3:]
        model = reduced_model(params, x[None], dx[None], check=False)
        ddx = model.task_acceleration(force_at(time)[None], check=False)[0]
        return np.concatenate([dx, ddx])

    x0 = as_sample("x0", x0, 3, ("h", "phi", "psi"))
    dx0 = np.zeros(3) if dx0 is None else as_sample("dx0", dx0, 3, ("h", "phi", "psi"))
    s0 = np.concatenate([x0, dx0])
    if method == "rk4":
        states = _rk4(rhs, t, s0, dt)
    else:
        sol = integrate.solve_ivp(rhs, (t[0], t[-1]), s0, method=method, t_eval=t,
                                  rtol=rtol, atol=atol)
        if not sol.success:
            raise DynamicsError(f"forward dynamics failed: {sol.message}")
        states = sol.y.T
    ddx = np.array([rhs(ti, si)[3:] for ti, si in zip(t, states, strict=True)])
    return Trajectory(t, states[:, :3], states[:, 3:], ddx)


def _rk4(rhs, t: np.ndarray, s0: np.ndarray, dt: float | None) -> np.ndarray:
    out = np.empty((t.size, s0.size))
    out[0] = s0
    s = s0.copy()
    for i in range(1, t.size):
        span = t[i] - t[i - 1]
        steps = 1 if dt is None else max(1, int(round(span / dt)))
        hstep = span / steps
        time = t[i - 1]
        for _ in range(steps):
            k1 = rhs(time, s)
            k2 = rhs(time + hstep / 2, s + hstep / 2 * k1)
            k3 = rhs(time + hstep / 2, s + hstep / 2 * k2)
            k4 = rhs(time + hstep, s + hstep * k3)
            s = s + hstep / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            time += hstep
        if not np.all(np.isfinite(s)):
            raise DynamicsError(f"forward dynamics diverged at t = {t[i]:.6g} s")
        out[i] = s
    return out
