"""Closed-form inverse kinematics and the two forward-kinematics routes (paper, section 2).

All functions take arrays with a leading time axis: a pose ``x = (h, phi, psi)``
of shape ``(N, 3)`` (or ``(3,)`` for one sample, which then gives unbatched
results). Leg-indexed results have shape ``(N, 3)`` (sample, leg) and vectors of
legs ``(N, 3, 3)`` (sample, leg, xyz in ``X0Y0Z0``). No Python loop runs per
sample and no finite difference is taken.

Platform pose (spec, eq. 47): ``p = [0, 0, h]``, ``R = Rx(phi) Ry(psi)``, hence the
platform angular velocity ``omega = [dphi, dpsi cos phi, dpsi sin phi]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Parameters

__all__ = [
    "KinematicsError",
    "NoAssemblyError",
    "OutsideWorkspaceError",
    "SingularityError",
    "NotConvergedError",
    "PlatformMotion",
    "LegKinematics",
    "PassiveAngles",
    "ForwardResult",
    "rotation",
    "pose_from_rotation",
    "platform_motion",
    "inverse_kinematics",
    "task_jacobian",
    "jacobian_condition",
    "check_workspace",
    "leg_direction",
    "constraint_residual",
    "passive_jacobian",
    "three_point_angular_velocity",
    "forward_kinematics",
    "forward_kinematics_paper",
]


class KinematicsError(ValueError):
    """Base class of the kinematics errors."""


class NoAssemblyError(KinematicsError):
    """No platform pose has these leg lengths."""


class OutsideWorkspaceError(KinematicsError):
    """The pose (or its solution) lies outside the heave range, angle range or leg strokes."""


class SingularityError(KinematicsError):
    """The pose is (close to) a singularity: the Jacobian cannot be inverted."""


class NotConvergedError(KinematicsError):
    """Newton iterations did not reach the tolerance."""


# ---------------------------------------------------------------------------
# small batched helpers
# ---------------------------------------------------------------------------
def _skew(w: np.ndarray) -> np.ndarray:
    """Cross-product matrices of ``w`` (..., 3) -> (..., 3, 3)."""
    z = np.zeros(w.shape[:-1])
    return np.stack(
        [
            np.stack([z, -w[..., 2], w[..., 1]], -1),
            np.stack([w[..., 2], z, -w[..., 0]], -1),
            np.stack([-w[..., 1], w[..., 0], z], -1),
        ],
        -2,
    )


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _as_batch(x: np.ndarray | None, name: str, like: np.ndarray | None = None) -> np.ndarray:
    if x is None:
        assert like is not None
        return np.zeros_like(like)
    a = np.asarray(x, dtype=float)
    if a.shape[-1:] != (3,) or a.ndim > 2:
        raise ValueError(f"{name} must have shape (3,) or (N, 3), got {a.shape}")
    a = np.atleast_2d(a)
    if like is not None and a.shape != like.shape:
        raise ValueError(f"{name} must have the shape of the pose {like.shape}, got {a.shape}")
    return a


def rotation(phi: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """``R = Rx(phi) Ry(psi)`` (eq. 47, ``R_RPH = R_R R_P``), shape (..., 3, 3)."""
    cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
    z = np.zeros_like(cf)
    return np.stack(
        [
            np.stack([cp, z, sp], -1),
            np.stack([sf * sp, cf, -sf * cp], -1),
            np.stack([-cf * sp, sf, cf * cp], -1),
        ],
        -2,
    )


def pose_from_rotation(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch from ``R = Rx(phi) Ry(psi)``: ``phi = atan2(R32, R22)``, ``psi = atan2(R13, R11)``."""
    return np.arctan2(R[..., 2, 1], R[..., 1, 1]), np.arctan2(R[..., 0, 2], R[..., 0, 0])


def leg_direction(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """``e = [sin b cos a, sin b sin a, cos b]`` (eq. 4), the ``z`` axis of ``Rz(a) Ry(b)``."""
    sb = np.sin(beta)
    return np.stack([sb * np.cos(alpha), sb * np.sin(alpha), np.cos(beta)], -1)


def _leg_partials(alpha: np.ndarray, beta: np.ndarray):
    """First and second partials of ``e(alpha, beta)``: e_a, e_b, e_aa, e_ab, e_bb."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    z = np.zeros_like(ca)
    e_a = np.stack([-sb * sa, sb * ca, z], -1)
    e_b = np.stack([cb * ca, cb * sa, -sb], -1)
    e_aa = np.stack([-sb * ca, -sb * sa, z], -1)
    e_ab = np.stack([-cb * sa, cb * ca, z], -1)
    e_bb = -np.stack([sb * ca, sb * sa, cb], -1)
    return e_a, e_b, e_aa, e_ab, e_bb


# ---------------------------------------------------------------------------
# platform motion
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class PlatformMotion:
    """Pose and motion of the platform frame ``xyz`` at ``M`` in ``X0Y0Z0`` (batched).

    ``p, dp, ddp, omega, domega`` have shape (N, 3), ``R`` (N, 3, 3).
    """

    p: np.ndarray
    R: np.ndarray
    dp: np.ndarray
    omega: np.ndarray
    ddp: np.ndarray
    domega: np.ndarray


def platform_motion(x: np.ndarray, dx: np.ndarray | None = None,
                    ddx: np.ndarray | None = None) -> PlatformMotion:
    """Platform pose, twist and acceleration from ``x = (h, phi, psi)`` and its rates.

    ``omega = dphi X0 + dpsi Rx(phi) Y0 = [dphi, dpsi cos phi, dpsi sin phi]`` and
    ``domega = [ddphi, ddpsi cos phi - dpsi dphi sin phi, ddpsi sin phi + dpsi dphi cos phi]``.
    """
    x = _as_batch(x, "x")
    dx = _as_batch(dx, "dx", x)
    ddx = _as_batch(ddx, "ddx", x)
    h, phi, psi = x.T
    dh, dphi, dpsi = dx.T
    ddh, ddphi, ddpsi = ddx.T
    cf, sf = np.cos(phi), np.sin(phi)
    z = np.zeros_like(h)
    return PlatformMotion(
        p=np.stack([z, z, h], -1),
        R=rotation(phi, psi),
        dp=np.stack([z, z, dh], -1),
        omega=np.stack([dphi, dpsi * cf, dpsi * sf], -1),
        ddp=np.stack([z, z, ddh], -1),
        domega=np.stack(
            [ddphi, ddpsi * cf - dpsi * dphi * sf, ddpsi * sf + dpsi * dphi * cf], -1
        ),
    )


# ---------------------------------------------------------------------------
# inverse kinematics (section 2.1)
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class LegKinematics:
    """Leg motion from inverse kinematics (batched; squeeze for one sample is up to the caller).

    Shapes: ``q, dq, ddq, alpha, ..., ddbeta`` (N, 3) indexed (sample, leg);
    ``e, de, dde`` and ``r`` (N, 3, 3) indexed (sample, leg, xyz). ``r`` is
    ``r_i = R Mr_i``, the platform point relative to ``M`` in ``X0Y0Z0``.
    """

    platform: PlatformMotion
    r: np.ndarray
    q: np.ndarray
    e: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    dq: np.ndarray
    de: np.ndarray
    dalpha: np.ndarray
    dbeta: np.ndarray
    ddq: np.ndarray
    dde: np.ndarray
    ddalpha: np.ndarray
    ddbeta: np.ndarray

    @property
    def passive(self) -> np.ndarray:
        """Passive angles ``[a1, b1, a2, b2, a3, b3]`` (N, 6), the order of eq. (20)."""
        return np.stack([self.alpha, self.beta], -1).reshape(-1, 6)

    @property
    def dpassive(self) -> np.ndarray:
        """Passive rates ``[da1, db1, da2, db2, da3, db3]`` (N, 6), eq. (20)."""
        return np.stack([self.dalpha, self.dbeta], -1).reshape(-1, 6)

    @property
    def ddpassive(self) -> np.ndarray:
        return np.stack([self.ddalpha, self.ddbeta], -1).reshape(-1, 6)


def inverse_kinematics(params: Parameters, x: np.ndarray, dx: np.ndarray | None = None,
                       ddx: np.ndarray | None = None) -> LegKinematics:
    """Leg lengths, directions and angles with their first two rates (eq. 1-11).

    - position (eq. 1-4): ``l_i = q_i e_i = -u_i + p + R Mr_i``, ``alpha_i = atan2(e_iy, e_ix)``,
      ``beta_i = acos(e_iz)``;
    - velocity (eq. 6-10): with ``v_i = dp + omega x r_i`` (velocity of ``A_i``),
      ``dq_i = e_i . v_i`` (eq. 6 divided by ``q_i``, i.e. eq. 9 row ``i``) and
      ``de_i = (v_i - dq_i e_i)/q_i`` (eq. 10);
    - acceleration: with ``a_i = ddp + domega x r_i + omega x (omega x r_i)``,
      ``ddq_i = e_i . a_i + de_i . v_i`` (the derivative of eq. 9; eq. 11 as
      printed writes ``(dB)^-1`` where ``d(B^-1)/dt`` is meant) and
      ``dde_i = (a_i - ddq_i e_i - 2 dq_i de_i)/q_i``.
    Angle rates follow from differentiating eq. (4) once and twice.
    """
    m = platform_motion(x, dx, ddx)
    r = np.einsum("nij,kj->nki", m.R, params.platform_points)
    l = m.p[:, None, :] + r - params.base_points[None]
    q = np.linalg.norm(l, axis=-1)
    e = l / q[..., None]
    v = m.dp[:, None, :] + np.cross(m.omega[:, None, :], r)
    dq = _dot(e, v)
    de = (v - dq[..., None] * e) / q[..., None]
    a = (m.ddp[:, None, :] + np.cross(m.domega[:, None, :], r)
         + np.cross(m.omega[:, None, :], np.cross(m.omega[:, None, :], r)))
    ddq = _dot(e, a) + _dot(de, v)
    dde = (a - ddq[..., None] * e - 2.0 * dq[..., None] * de) / q[..., None]
    alpha, dalpha, ddalpha, beta, dbeta, ddbeta = _angles(e, de, dde)
    return LegKinematics(m, r, q, e, alpha, beta, dq, de, dalpha, dbeta, ddq, dde,
                         ddalpha, ddbeta)


def _angles(e: np.ndarray, de: np.ndarray, dde: np.ndarray):
    """``alpha, beta`` of eq. (4) and their first two rates from ``e`` and its rates."""
    ex, ey, ez = np.moveaxis(e, -1, 0)
    dex, dey, dez = np.moveaxis(de, -1, 0)
    ddex, ddey, ddez = np.moveaxis(dde, -1, 0)
    rho2 = ex * ex + ey * ey
    sb = np.sqrt(rho2)
    alpha = np.arctan2(ey, ex)
    beta = np.arccos(np.clip(ez, -1.0, 1.0))
    num = ex * dey - ey * dex
    dalpha = num / rho2
    ddalpha = (ex * ddey - ey * ddex) / rho2 - 2.0 * num * (ex * dex + ey * dey) / rho2**2
    dbeta = -dez / sb
    ddbeta = -(ddez + ez * dbeta**2) / sb
    return alpha, dalpha, ddalpha, beta, dbeta, ddbeta


def task_jacobian(params: Parameters, x: np.ndarray) -> np.ndarray:
    """``J_x = d q / d (h, phi, psi)`` (N, 3, 3): ``dq = J_x dx``.

    Row ``i`` is ``[e_iz, (r_i x e_i) . X0, (r_i x e_i) . Rx(phi) Y0]``, i.e. eq. (6)
    with ``dp = dh Z0`` and ``omega = [dphi, dpsi cos phi, dpsi sin phi]``.
    """
    x = _as_batch(x, "x")
    k = inverse_kinematics(params, x)
    return _task_jacobian(k, x[:, 1])


def _task_jacobian(k: LegKinematics, phi: np.ndarray) -> np.ndarray:
    rxe = np.cross(k.r, k.e)
    col_psi = np.cos(phi)[:, None] * rxe[..., 1] + np.sin(phi)[:, None] * rxe[..., 2]
    return np.stack([k.e[..., 2], rxe[..., 0], col_psi], -1)


def jacobian_condition(params: Parameters, x: np.ndarray) -> np.ndarray:
    """Singularity measure: 2-norm condition number of :func:`task_jacobian` (N,).

    Heave, roll and pitch have different units, so the number depends on them
    (metres and radians here); it grows without bound at a singular pose.
    """
    return np.linalg.cond(task_jacobian(params, x))


def check_workspace(params: Parameters, x: np.ndarray, q: np.ndarray | None = None,
                    tol: float = 1e-9) -> None:
    """Raise :class:`OutsideWorkspaceError` naming the first sample outside the workspace.

    The workspace is the heave range ``geometry.heave_range``, roll and pitch in
    ``(-90, 90)`` degrees, and the leg strokes ``legs.length_range`` when given.
    """
    x = _as_batch(x, "x")
    lo, hi = params.heave_range
    h = x[:, 0]
    bad = (h < lo - tol) | (h > hi + tol)
    if bad.any():
        i = int(np.argmax(bad))
        raise OutsideWorkspaceError(
            f"sample {i}: heave h = {h[i]:.6g} m is outside the heave range [{lo:g}, {hi:g}] m"
        )
    ang = np.abs(x[:, 1:]) >= np.pi / 2
    if ang.any():
        i = int(np.argmax(ang.any(axis=1)))
        raise OutsideWorkspaceError(
            f"sample {i}: roll/pitch ({x[i, 1]:.6g}, {x[i, 2]:.6g}) rad is outside (-pi/2, pi/2)"
        )
    if params.length_range is not None:
        if q is None:
            q = inverse_kinematics(params, x).q
        q = np.atleast_2d(q)
        lo, hi = params.length_range
        bad = (q < lo - tol) | (q > hi + tol)
        if bad.any():
            i, leg = np.argwhere(bad)[0]
            raise OutsideWorkspaceError(
                f"sample {i}: leg {leg + 1} length {q[i, leg]:.6g} m is outside "
                f"legs.length_range [{lo:g}, {hi:g}] m"
            )


# ---------------------------------------------------------------------------
# forward kinematics, the paper's route (section 2.2)
# ---------------------------------------------------------------------------
_SIDES = ((0, 1), (1, 2), (2, 0))


@dataclass(frozen=True)
class PassiveAngles:
    """Passive-joint quantities used by the paper's route and by the NOC (batched).

    ``J`` (N, 6, 3) is the matrix of eq. (19), ``dbeta = J dq`` with the passive
    rates ordered as eq. (20); ``dJ`` its time derivative (when rates were given).
    """

    J: np.ndarray
    dJ: np.ndarray | None


def _points(params: Parameters, q: np.ndarray, alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """``s_i = u_i + q_i e_i`` (eq. 14), shape (N, 3, 3)."""
    return params.base_points[None] + q[..., None] * leg_direction(alpha, beta)


def constraint_residual(params: Parameters, q: np.ndarray, alpha: np.ndarray,
                        beta: np.ndarray) -> np.ndarray:
    """The six constraints (eq. 12-13) in the passive angles (N, 6).

    ``[|A1A2|^2 - s_p^2, |A2A3|^2 - s_p^2, |A3A1|^2 - s_p^2, p.X0, p.Y0, s_1.X0]`` with
    ``p`` from eq. (16). ``s_1`` is the point that stays in the ``Y0Z0`` plane (no swivel).
    """
    s = _points(params, q, alpha, beta)
    return _residual(params, s)


def _residual(params: Parameters, s: np.ndarray) -> np.ndarray:
    sides = [_dot(s[:, i] - s[:, j], s[:, i] - s[:, j]) - params.platform_side**2
             for i, j in _SIDES]
    p = s.mean(axis=1)
    return np.stack([*sides, p[:, 0], p[:, 1], s[:, 0, 0]], -1)


def _phi_s(s: np.ndarray) -> np.ndarray:
    """Jacobian of the constraints with respect to ``s`` (N, 6, 3 legs, 3)."""
    n = s.shape[0]
    out = np.zeros((n, 6, 3, 3))
    for row, (i, j) in enumerate(_SIDES):
        d = 2.0 * (s[:, i] - s[:, j])
        out[:, row, i] = d
        out[:, row, j] = -d
    out[:, 3, :, 0] = 1.0 / 3.0
    out[:, 4, :, 1] = 1.0 / 3.0
    out[:, 5, 0, 0] = 1.0
    return out


def _phi_s_rate(ds: np.ndarray) -> np.ndarray:
    n = ds.shape[0]
    out = np.zeros((n, 6, 3, 3))
    for row, (i, j) in enumerate(_SIDES):
        d = 2.0 * (ds[:, i] - ds[:, j])
        out[:, row, i] = d
        out[:, row, j] = -d
    return out


def _split(phi_s: np.ndarray, e: np.ndarray, q: np.ndarray, gam: np.ndarray):
    """``Phi_q`` (N, 6, 3) and ``Phi_beta`` (N, 6, 6) from ``Phi_s`` and ``ds = e dq + q Gamma dbeta``."""
    phi_q = np.einsum("nrlk,nlk->nrl", phi_s, e)
    phi_b = np.einsum("nrlk,nlkj->nrlj", phi_s, q[..., None, None] * gam).reshape(-1, 6, 6)
    return phi_q, phi_b


def _gamma(alpha: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, tuple]:
    """``Gamma = [e_alpha, e_beta]`` (N, 3, 3, 2): ``de = Gamma [dalpha, dbeta]``."""
    parts = _leg_partials(alpha, beta)
    return np.stack(parts[:2], -1), parts


def passive_jacobian(params: Parameters, q: np.ndarray, alpha: np.ndarray, beta: np.ndarray,
                     dq: np.ndarray | None = None) -> PassiveAngles:
    """``J`` of eq. (19): ``dbeta = J dq`` (N, 6, 3), from the time derivative of eq. (12)-(13).

    With ``Phi(s(q, beta)) = 0`` and ``ds_i = e_i dq_i + q_i Gamma_i [dalpha_i, dbeta_i]``,
    ``J = -Phi_beta^-1 Phi_q``. With ``dq`` given, also
    ``dJ = -Phi_beta^-1 (dPhi_beta J + dPhi_q)``.
    """
    q, alpha, beta = (np.atleast_2d(np.asarray(a, float)) for a in (q, alpha, beta))
    s = _points(params, q, alpha, beta)
    e = leg_direction(alpha, beta)
    gam, (e_a, e_b, e_aa, e_ab, e_bb) = _gamma(alpha, beta)
    phi_s = _phi_s(s)
    phi_q, phi_b = _split(phi_s, e, q, gam)
    J = -_solve(phi_b, phi_q)
    if dq is None:
        return PassiveAngles(J, None)
    dq = np.atleast_2d(np.asarray(dq, float))
    db = np.einsum("nij,nj->ni", J, dq).reshape(-1, 3, 2)
    da, dbt = db[..., 0], db[..., 1]
    de = np.einsum("nlkj,nlj->nlk", gam, db)
    ds = dq[..., None] * e + q[..., None] * de
    dgam = np.stack([e_aa * da[..., None] + e_ab * dbt[..., None],
                     e_ab * da[..., None] + e_bb * dbt[..., None]], -1)
    dphi_s = _phi_s_rate(ds)
    dphi_q = np.einsum("nrlk,nlk->nrl", dphi_s, e) + np.einsum("nrlk,nlk->nrl", phi_s, de)
    dS2 = dq[..., None, None] * gam + q[..., None, None] * dgam
    dphi_b = (np.einsum("nrlk,nlkj->nrlj", dphi_s, q[..., None, None] * gam)
              + np.einsum("nrlk,nlkj->nrlj", phi_s, dS2)).reshape(-1, 6, 6)
    dJ = -_solve(phi_b, dphi_b @ J + dphi_q)
    return PassiveAngles(J, dJ)


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        raise SingularityError("constraint Jacobian is singular at this configuration") from None


def three_point_angular_velocity(H: np.ndarray, dH: np.ndarray) -> np.ndarray:
    """``omega = T^-1 vect(dH)`` (eq. 22-24) from three points relative to their centroid.

    ``T^-1 = 2/tr H 1 + 4/(tr H (tr^2 H - tr H^2)) H^2`` (eq. 23), the inverse of
    ``T = (tr H 1 - H)/2`` for a singular ``H`` (its columns sum to zero). Raises
    :class:`SingularityError` where ``tr H`` or ``tr^2 H - tr H^2`` vanishes.
    """
    return np.einsum("nij,nj->ni", _t_inverse(H), _vect(dH))


def _t_inverse(H: np.ndarray) -> np.ndarray:
    tr = np.trace(H, axis1=-2, axis2=-1)
    H2 = H @ H
    den = tr**2 - np.trace(H2, axis1=-2, axis2=-1)
    scale = np.einsum("nij,nij->n", H, H)
    if np.any(np.abs(tr) < 1e-9 * np.sqrt(scale)) or np.any(np.abs(den) < 1e-9 * scale):
        raise SingularityError("three-point angular velocity (eq. 23): tr H or tr^2 H - tr H^2 "
                               "vanishes at this pose")
    eye = np.broadcast_to(np.eye(3), H.shape)
    return (2.0 / tr)[:, None, None] * eye + (4.0 / (tr * den))[:, None, None] * H2


def _vect(A: np.ndarray) -> np.ndarray:
    return 0.5 * np.stack([A[..., 2, 1] - A[..., 1, 2], A[..., 0, 2] - A[..., 2, 0],
                           A[..., 1, 0] - A[..., 0, 1]], -1)


@dataclass(frozen=True)
class ForwardResult:
    """Forward kinematics: pose ``x`` and, when leg rates were given, ``dx`` and ``ddx`` (N, 3).

    ``iterations`` is the number of Newton steps taken (largest over the batch),
    ``residual`` the final constraint residual per sample.
    """

    x: np.ndarray
    dx: np.ndarray | None
    ddx: np.ndarray | None
    iterations: int
    residual: np.ndarray


def _initial_heave(params: Parameters, q: np.ndarray) -> np.ndarray:
    d = (params.base_side - params.platform_side) / np.sqrt(3.0)
    h2 = np.mean(q**2, axis=-1) - d**2
    lo, hi = params.heave_range
    return np.where(h2 > 0, np.sqrt(np.abs(h2)), 0.5 * (lo + hi))


def _check_lengths(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (3,) or q.ndim > 2:
        raise ValueError(f"leg lengths must have shape (3,) or (N, 3), got {q.shape}")
    q = np.atleast_2d(q)
    bad = ~np.isfinite(q).all(axis=1) | (q <= 0).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise NoAssemblyError(f"sample {i}: leg lengths {q[i].tolist()} must be finite and > 0")
    return q


def _newton(residual_and_jacobian, z0: np.ndarray, tol: float, max_iter: int, what: str):
    """Batched damped Newton; returns the solution, iterations, final residual norms."""
    z = z0.copy()
    r, J = residual_and_jacobian(z)
    norm = np.linalg.norm(r, axis=-1)
    it = 0
    while np.any(norm > tol) and it < max_iter:
        it += 1
        active = norm > tol
        try:
            step = np.linalg.solve(J[active], r[active][..., None])[..., 0]
        except np.linalg.LinAlgError:
            raise SingularityError(f"{what}: Jacobian is singular during the Newton iteration") \
                from None
        lam = np.ones(step.shape[0])
        z_act, n_act = z[active], norm[active]
        for _ in range(30):  # backtracking keeps each accepted step decreasing |r|
            trial = z_act - lam[:, None] * step
            full = z.copy()
            full[active] = trial
            r_t, J_t = residual_and_jacobian(full)
            n_t = np.linalg.norm(r_t[active], axis=-1)
            worse = ~(n_t < n_act) & (n_t > tol)
            if not worse.any():
                break
            lam = np.where(worse, lam * 0.5, lam)
        z, r, J = full, r_t, J_t
        norm = np.linalg.norm(r, axis=-1)
    return z, it, norm, J, r


def _fail(norm: np.ndarray, J: np.ndarray, r: np.ndarray, tol: float, what: str) -> None:
    bad = norm > tol
    if not bad.any():
        return
    i = int(np.argmax(bad))
    grad = np.linalg.norm(np.einsum("ji,j->i", J[i], r[i]))
    if grad < 1e-6 * norm[i] * np.linalg.norm(J[i]):
        raise NoAssemblyError(
            f"sample {i}: no assembly for these leg lengths ({what} stalls at a residual "
            f"of {norm[i]:.3g})"
        )
    raise NotConvergedError(
        f"sample {i}: {what} did not converge (residual {norm[i]:.3g} > tolerance {tol:g})"
    )


def forward_kinematics(params: Parameters, q: np.ndarray, dq: np.ndarray | None = None,
                       ddq: np.ndarray | None = None, x0: np.ndarray | None = None,
                       tol: float = 1e-12, max_iter: int = 50,
                       check_range: bool = True) -> ForwardResult:
    """Direct forward kinematics: Newton on ``(h, phi, psi)`` with the closed-form IK.

    Solves ``q(x) = q_target`` with ``J_x`` of :func:`task_jacobian` (exact
    derivative), from ``x0`` (warm start) or from ``h0 = sqrt(mean q^2 - d^2)``,
    ``phi = psi = 0``. Then ``dx = J_x^-1 dq`` and ``ddx = J_x^-1 (ddq - dJ_x dx)``,
    where ``dJ_x dx`` is the IK leg acceleration at ``ddx = 0``. Converges to
    ``tol`` (metres of leg length) or raises :class:`NoAssemblyError`,
    :class:`SingularityError`, :class:`NotConvergedError`, or
    :class:`OutsideWorkspaceError` (solution outside the heave range; skip with
    ``check_range=False``).
    """
    q = _check_lengths(q)
    if x0 is None:
        x = np.zeros((q.shape[0], 3))
        x[:, 0] = _initial_heave(params, q)
    else:
        x = np.array(np.broadcast_to(np.atleast_2d(np.asarray(x0, float)), q.shape))

    def fun(z):
        k = inverse_kinematics(params, z)
        return k.q - q, _task_jacobian(k, z[:, 1])

    x, it, norm, J, r = _newton(fun, x, tol, max_iter, "forward kinematics (h, phi, psi)")
    _fail(norm, J, r, tol, "forward kinematics (h, phi, psi)")
    _check_solution(params, x, J, check_range)
    dx = ddx = None
    if dq is not None:
        dqb = _as_batch(dq, "dq", q)
        dx = np.linalg.solve(J, dqb[..., None])[..., 0]
        if ddq is not None:
            bias = inverse_kinematics(params, x, dx).ddq
            ddx = np.linalg.solve(J, (_as_batch(ddq, "ddq", q) - bias)[..., None])[..., 0]
    return ForwardResult(x, dx, ddx, it, norm)


def _check_solution(params: Parameters, x: np.ndarray, J: np.ndarray, check_range: bool) -> None:
    cond = np.linalg.cond(J)
    if np.any(~np.isfinite(cond) | (cond > 1e10)):
        i = int(np.argmax(~np.isfinite(cond) | (cond > 1e10)))
        raise SingularityError(f"sample {i}: singular pose (condition number {cond[i]:.3g})")
    if check_range:
        check_workspace(params, x)


def forward_kinematics_paper(params: Parameters, q: np.ndarray, dq: np.ndarray | None = None,
                             ddq: np.ndarray | None = None, passive0: np.ndarray | None = None,
                             tol: float = 1e-12, max_iter: int = 50,
                             check_range: bool = True) -> ForwardResult:
    """Forward kinematics by the paper's route (section 2.2).

    1. Newton on the six passive angles ``[a1, b1, a2, b2, a3, b3]`` with the six
       constraints (12)-(13), from ``passive0`` or the angles of a level platform.
    2. ``p`` from eq. (16); ``R = [e_x e_y e_z]`` from eq. (17)-(18); roll and pitch
       read from ``R``.
    3. Velocity: ``dbeta = J dq`` (eq. 19), ``ds_i = e_i dq_i + q_i de_i``,
       ``dp`` from eq. (21), ``omega`` from the three points (eq. 22-24).
    4. Acceleration: ``ddbeta = J ddq + dJ dq``, ``dds_i``, ``ddp = mean dds_i``, and
       ``domega = T^-1 vect(ddH - Omega dH)`` (the derivative of ``dH = Omega H``).
    """
    q = _check_lengths(q)
    n = q.shape[0]
    if passive0 is None:
        x_guess = np.zeros((n, 3))
        x_guess[:, 0] = _initial_heave(params, q)
        z = inverse_kinematics(params, x_guess).passive
    else:
        z = np.array(np.broadcast_to(np.atleast_2d(np.asarray(passive0, float)), (n, 6)))

    def fun(zz):
        a, b = zz[:, 0::2], zz[:, 1::2]
        s = _points(params, q, a, b)
        gam, _ = _gamma(a, b)
        _, phi_b = _split(_phi_s(s), leg_direction(a, b), q, gam)
        return _residual(params, s), phi_b

    z, it, norm, Jc, r = _newton(fun, z, tol, max_iter, "passive-angle constraints (12)-(13)")
    _fail(norm, Jc, r, tol, "passive-angle constraints (12)-(13)")
    alpha, beta = z[:, 0::2], z[:, 1::2]
    e = leg_direction(alpha, beta)
    s = params.base_points[None] + q[..., None] * e
    p = s.mean(axis=1)
    ex = _unit(s[:, 2] - s[:, 1])
    ez = _unit(np.cross(ex, _unit(s[:, 0] - s[:, 1])))
    ey = np.cross(ez, ex)
    R = np.stack([ex, ey, ez], -1)
    phi, psi = pose_from_rotation(R)
    x = np.stack([p[:, 2], phi, psi], -1)
    if np.abs(p[:, :2]).max() > 1e-9:
        raise NotConvergedError("paper's forward kinematics: p left the Z0 axis")
    Jx = task_jacobian(params, x)
    _check_solution(params, x, Jx, check_range)
    dx = ddx = None
    if dq is not None:
        dq = _as_batch(dq, "dq", q)
        pj = passive_jacobian(params, q, alpha, beta, dq)
        gam, _ = _gamma(alpha, beta)
        db = np.einsum("nij,nj->ni", pj.J, dq).reshape(n, 3, 2)
        de = np.einsum("nlkj,nlj->nlk", gam, db)
        ds = dq[..., None] * e + q[..., None] * de
        dp = ds.mean(axis=1)
        H = np.swapaxes(s - p[:, None], 1, 2)
        dH = np.swapaxes(ds - dp[:, None], 1, 2)
        omega = three_point_angular_velocity(H, dH)
        dx = np.stack([dp[:, 2], *_angle_rates(phi, omega)], -1)
        if ddq is not None:
            ddq = _as_batch(ddq, "ddq", q)
            ddb = (np.einsum("nij,nj->ni", pj.J, ddq)
                   + np.einsum("nij,nj->ni", pj.dJ, dq)).reshape(n, 3, 2)
            _, _, e_aa, e_ab, e_bb = _leg_partials(alpha, beta)
            da, dbt = db[..., 0, None], db[..., 1, None]
            dde = (np.einsum("nlkj,nlj->nlk", gam, ddb)
                   + e_aa * da**2 + 2.0 * e_ab * da * dbt + e_bb * dbt**2)
            dds = ddq[..., None] * e + 2.0 * dq[..., None] * de + q[..., None] * dde
            ddp = dds.mean(axis=1)
            ddH = np.swapaxes(dds - ddp[:, None], 1, 2)
            domega = np.einsum("nij,nj->ni", _t_inverse(H), _vect(ddH - _skew(omega) @ dH))
            ddphi = domega[:, 0]
            ddpsi = np.cos(phi) * domega[:, 1] + np.sin(phi) * domega[:, 2]
            ddx = np.stack([ddp[:, 2], ddphi, ddpsi], -1)
    return ForwardResult(x, dx, ddx, it, norm)


def _angle_rates(phi: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``dphi = omega_x``, ``dpsi = omega_y cos phi + omega_z sin phi`` (inverse of omega(dx))."""
    return omega[:, 0], np.cos(phi) * omega[:, 1] + np.sin(phi) * omega[:, 2]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)
