"""Closed-form inverse kinematics and the two forward-kinematics routes (paper, section 2).

All functions take arrays with a leading time axis: a pose ``x = (h, phi, psi)``
of shape ``(N, 3)`` (or ``(3,)`` for one sample, which then gives unbatched
results). Leg-indexed results have shape ``(N, 3)`` (sample, leg) and vectors of
legs ``(N, 3, 3)`` (sample, leg, xyz in ``X0Y0Z0``). No Python loop runs per
sample and no finite difference is taken.

Platform pose (spec, eq. 47): ``p = [0, 0, h]``, ``R = Rx(phi) Ry(psi)``, hence the
platform angular velocity ``omega = [dphi, dpsi cos phi, dpsi sin phi]``.

Bad input is refused by name (:mod:`motionbase.errors`): NaN or infinite values in any array
argument raise :class:`~motionbase.errors.InputError` (``x: NaN at row 3, column phi (x[3, 1])``),
and so does a batch given transposed, ``(3, N)`` with ``N != 3`` ("transpose it"); a ``(3, 3)``
array is read as three samples. ``check=False`` skips the finiteness test (hot loops with
inputs known to be good). :func:`check_forces_workspace` is the pose test every leg-force
route runs before it computes (heave range, attitude range, singular).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from ...errors import (
    InputError,
    KinematicsError,
    NoAssemblyError,
    NotConvergedError,
    OutsideWorkspaceError,
    SingularityError,
    as_samples,
    require_finite,
)
from ...params import Parameters
from ..body_regressor import cross

__all__ = [
    "InputError",
    "KinematicsError",
    "NoAssemblyError",
    "OutsideWorkspaceError",
    "SingularityError",
    "NotConvergedError",
    "AmbiguousAssemblyError",
    "InvalidLegLengthsError",
    "PlatformMotion",
    "LegKinematics",
    "PassiveAngles",
    "ForwardResult",
    "rotation",
    "pose_from_rotation",
    "platform_motion",
    "inverse_kinematics",
    "task_jacobian",
    "raw_jacobian_condition",
    "check_workspace",
    "check_forces_workspace",
    "branch_sign",
    "FORCES_SINGULAR_COND",
    "HEAVE_TOLERANCE",
    "leg_direction",
    "constraint_residual",
    "passive_jacobian",
    "three_point_angular_velocity",
    "forward_kinematics",
    "forward_kinematics_paper",
]


#: the pose's coordinates, as messages name a column of ``x`` (and of its rates)
POSE_COLUMNS = ("h", "phi", "psi")
#: the legs, as messages name a column of ``q`` (and of ``dq``, ``ddq``, ``f``)
LEG_COLUMNS = ("leg 1", "leg 2", "leg 3")


class InvalidLegLengthsError(InputError, NoAssemblyError):
    """Leg lengths that are NaN or infinite: a bad argument (:class:`InputError`) for which no pose
    exists either (:class:`NoAssemblyError`, what earlier versions raised)."""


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


def _as_batch(x: np.ndarray | None, name: str, like: np.ndarray | None = None, check: bool = True,
              columns: tuple[str, ...] = POSE_COLUMNS) -> np.ndarray:
    """Samples ``(N, 3)`` of ``x`` (``(3,)`` is one sample), with the shape of ``like`` when given;
    zeros like ``like`` for ``None``. :class:`InputError` naming ``name`` for another shape (a
    transposed batch: "transpose it") and, with ``check``, for NaN or infinite values."""
    if x is None:
        assert like is not None
        return np.zeros_like(like)
    if like is not None:
        return as_samples(name, x, 3, columns, rows=like.shape[0], check=check)
    return as_samples(name, x, 3, columns, check=check)


def rotation(phi: np.ndarray, psi: np.ndarray, check: bool = True) -> np.ndarray:
    """``R = Rx(phi) Ry(psi)`` (eq. 47, ``R_RPH = R_R R_P``), shape (..., 3, 3).

    NaN or infinite angles raise :class:`InputError` (``check=False`` skips the test)."""
    if check:
        phi, psi = require_finite("phi", phi), require_finite("psi", psi)
    return _rotation(phi, psi)


def _rotation(phi: np.ndarray, psi: np.ndarray) -> np.ndarray:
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


def pose_from_rotation(R: np.ndarray, check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch from ``R = Rx(phi) Ry(psi)``: ``phi = atan2(R32, R22)``, ``psi = atan2(R13, R11)``."""
    R = require_finite("R", R) if check else R
    if np.shape(R)[-2:] != (3, 3):
        raise InputError(f"R: expected rotation matrices (..., 3, 3), got {np.shape(R)}")
    return np.arctan2(R[..., 2, 1], R[..., 1, 1]), np.arctan2(R[..., 0, 2], R[..., 0, 0])


def leg_direction(alpha: np.ndarray, beta: np.ndarray, check: bool = True) -> np.ndarray:
    """``e = [sin b cos a, sin b sin a, cos b]`` (eq. 4), the ``z`` axis of ``Rz(a) Ry(b)``."""
    if check:
        alpha, beta = require_finite("alpha", alpha), require_finite("beta", beta)
    return _leg_direction(alpha, beta)


def _leg_direction(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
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
                    ddx: np.ndarray | None = None, check: bool = True) -> PlatformMotion:
    """Platform pose, twist and acceleration from ``x = (h, phi, psi)`` and its rates.

    ``omega = dphi X0 + dpsi Rx(phi) Y0 = [dphi, dpsi cos phi, dpsi sin phi]`` and
    ``domega = [ddphi, ddpsi cos phi - dpsi dphi sin phi, ddpsi sin phi + dpsi dphi cos phi]``.
    ``x`` is ``(N, 3)`` or one sample ``(3,)``; ``dx, ddx`` of the same shape (default zero).
    """
    x = _as_batch(x, "x", check=check)
    dx = _as_batch(dx, "dx", x, check=check)
    ddx = _as_batch(ddx, "ddx", x, check=check)
    h, phi, psi = x.T
    dh, dphi, dpsi = dx.T
    ddh, ddphi, ddpsi = ddx.T
    cf, sf = np.cos(phi), np.sin(phi)
    z = np.zeros_like(h)
    return PlatformMotion(
        p=np.stack([z, z, h], -1),
        R=_rotation(phi, psi),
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
                       ddx: np.ndarray | None = None, check: bool = True) -> LegKinematics:
    """Leg lengths, directions and angles with their first two rates (eq. 1-11).

    ``x`` (N, 3) poses ``(h, phi, psi)`` (or one ``(3,)``), ``dx, ddx`` the same shape (default
    zero). NaN or infinite values, or a transposed batch, raise :class:`InputError` naming the
    argument (``check=False`` skips the finiteness test). Any finite pose has leg lengths: the
    workspace is not checked here (:func:`check_workspace`).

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
    m = platform_motion(x, dx, ddx, check=check)
    r = np.einsum("nij,kj->nki", m.R, params.platform_points)
    l = m.p[:, None, :] + r - params.base_points[None]
    q = np.linalg.norm(l, axis=-1)
    e = l / q[..., None]
    v = m.dp[:, None, :] + cross(m.omega[:, None, :], r)
    dq = _dot(e, v)
    de = (v - dq[..., None] * e) / q[..., None]
    a = (m.ddp[:, None, :] + cross(m.domega[:, None, :], r)
         + cross(m.omega[:, None, :], cross(m.omega[:, None, :], r)))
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


def task_jacobian(params: Parameters, x: np.ndarray, check: bool = True) -> np.ndarray:
    """``J_x = d q / d (h, phi, psi)`` (N, 3, 3): ``dq = J_x dx``.

    Row ``i`` is ``[e_iz, (r_i x e_i) . X0, (r_i x e_i) . Rx(phi) Y0]``, i.e. eq. (6)
    with ``dp = dh Z0`` and ``omega = [dphi, dpsi cos phi, dpsi sin phi]``.
    """
    x = _as_batch(x, "x", check=check)
    k = inverse_kinematics(params, x, check=False)
    return _task_jacobian(k, x[:, 1])


def _task_jacobian(k: LegKinematics, phi: np.ndarray) -> np.ndarray:
    rxe = cross(k.r, k.e)
    col_psi = np.cos(phi)[:, None] * rxe[..., 1] + np.sin(phi)[:, None] * rxe[..., 2]
    return np.stack([k.e[..., 2], rxe[..., 0], col_psi], -1)


def raw_jacobian_condition(params: Parameters, x: np.ndarray, check: bool = True) -> np.ndarray:
    """The 2-norm condition number of the raw :func:`task_jacobian` ``J_x`` (N,), in mixed units.

    Heave, roll and pitch have different units, so the number depends on them (metres and radians
    here: 2.449 at the default neutral pose); it grows without bound at a singular pose. The number
    ``geometry.singular_cond`` bounds is that of the dimensionally homogeneous Jacobian
    (:func:`motionbase.workspace.jacobian_condition`, :meth:`MachineModel.condition
    <motionbase.machines.base.MachineModel.condition>`: 1.414 there). Until 2026-12 this was named
    ``jacobian_condition``, the homogeneous one's name too: that name now warns and forwards here.
    """
    return np.linalg.cond(task_jacobian(params, x, check=check))


def __getattr__(name: str):
    if name == "jacobian_condition":
        import warnings

        warnings.warn("motionbase.kinematics.jacobian_condition is the raw Jacobian's condition number, "
                      "renamed raw_jacobian_condition; the homogeneous one (what geometry.singular_cond "
                      "bounds) is motionbase.workspace.jacobian_condition or MachineModel.condition",
                      DeprecationWarning, stacklevel=2)
        return raw_jacobian_condition
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def check_workspace(params: Parameters, x: np.ndarray, q: np.ndarray | None = None,
                    tol: float = 1e-9, label: str = "sample", first: int = 0) -> None:
    """Raise :class:`OutsideWorkspaceError` naming the first sample outside the workspace.

    Samples are named ``f"{label} {index + first}"`` (e.g. ``label="row", first=1``).

    The workspace is the heave range ``geometry.heave_range``, roll and pitch in
    ``(-90, 90)`` degrees, and the leg strokes ``legs.length_range`` when given.
    NaN or infinite poses raise :class:`InputError` (they are in no workspace).
    """
    x = _as_batch(x, "x")
    if q is not None:
        q = _as_batch(q, "q", x, columns=LEG_COLUMNS)
    lo, hi = params.heave_range
    h = x[:, 0]
    bad = (h < lo - tol) | (h > hi + tol)
    if bad.any():
        i = int(np.argmax(bad))
        raise OutsideWorkspaceError(
            f"{label} {i + first}: heave h = {h[i]:.6g} m is outside the heave range [{lo:g}, {hi:g}] m"
        )
    ang = np.abs(x[:, 1:]) >= np.pi / 2
    if ang.any():
        i = int(np.argmax(ang.any(axis=1)))
        raise OutsideWorkspaceError(
            f"{label} {i + first}: roll/pitch ({x[i, 1]:.6g}, {x[i, 2]:.6g}) rad is outside (-pi/2, pi/2)"
        )
    if params.length_range is not None:
        if q is None:
            q = inverse_kinematics(params, x, check=False).q
        lo, hi = params.length_range
        bad = (q < lo - tol) | (q > hi + tol)
        if bad.any():
            i, leg = np.argwhere(bad)[0]
            raise OutsideWorkspaceError(
                f"{label} {i + first}: leg {leg + 1} length {q[i, leg]:.6g} m is outside "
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
    return params.base_points[None] + q[..., None] * _leg_direction(alpha, beta)


def constraint_residual(params: Parameters, q: np.ndarray, alpha: np.ndarray,
                        beta: np.ndarray, check: bool = True) -> np.ndarray:
    """The six constraints (eq. 12-13) in the passive angles (N, 6).

    ``[|A1A2|^2 - s_p^2, |A2A3|^2 - s_p^2, |A3A1|^2 - s_p^2, p.X0, p.Y0, s_1.X0]`` with
    ``p`` from eq. (16). ``s_1`` is the point that stays in the ``Y0Z0`` plane (no swivel).
    ``q, alpha, beta`` (N, 3) per leg (or (3,) for one sample).
    """
    q, alpha, beta = _legs3(check, q=q, alpha=alpha, beta=beta)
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
                     dq: np.ndarray | None = None, check: bool = True) -> PassiveAngles:
    """``J`` of eq. (19): ``dbeta = J dq`` (N, 6, 3), from the time derivative of eq. (12)-(13).

    With ``Phi(s(q, beta)) = 0`` and ``ds_i = e_i dq_i + q_i Gamma_i [dalpha_i, dbeta_i]``,
    ``J = -Phi_beta^-1 Phi_q``. With ``dq`` given, also
    ``dJ = -Phi_beta^-1 (dPhi_beta J + dPhi_q)``. ``q, alpha, beta, dq`` (N, 3) per leg.
    """
    if dq is None:
        q, alpha, beta = _legs3(check, q=q, alpha=alpha, beta=beta)
    else:
        q, alpha, beta, dq = _legs3(check, q=q, alpha=alpha, beta=beta, dq=dq)
    s = _points(params, q, alpha, beta)
    e = _leg_direction(alpha, beta)
    gam, (e_a, e_b, e_aa, e_ab, e_bb) = _gamma(alpha, beta)
    phi_s = _phi_s(s)
    phi_q, phi_b = _split(phi_s, e, q, gam)
    J = -_linsolve(phi_b, phi_q)
    if dq is None:
        return PassiveAngles(J, None)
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
    dJ = -_linsolve(phi_b, dphi_b @ J + dphi_q)
    return PassiveAngles(J, dJ)


def _legs3(check: bool, **arrays) -> list[np.ndarray]:
    """Per-leg arrays (N, 3) of the same shape, by name (messages name the argument and the leg)."""
    first = None
    out = []
    for name, a in arrays.items():
        b = as_samples(name, a, 3, LEG_COLUMNS, rows=None if first is None else first.shape[0], check=check)
        first = b if first is None else first
        out.append(b)
    return out


def branch_sign(params: Parameters) -> float:
    """The sign of ``det J_x`` at the neutral pose (1, -1; 0 when it is singular there): the assembly
    branch of the workspace, as :func:`motionbase.workspace.limits.build_workspace` takes it. A pose
    where ``det J_x`` has the other sign lies beyond a singularity. Computed once per parameter set."""
    try:
        return _BRANCH[params]
    except (KeyError, TypeError):
        pass
    x0 = np.asarray(params.neutral_pose, float)[None]
    d = float(_det3(task_jacobian(params, x0, check=False))[0])
    sign = 1.0 if d > 0 else (-1.0 if d < 0 else 0.0)
    try:
        _BRANCH[params] = sign
    except TypeError:
        pass
    return sign


_BRANCH: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _det3(J: np.ndarray) -> np.ndarray:
    """Determinants of a batch of 3 x 3 matrices (N,), written out (no LAPACK call per matrix)."""
    return (J[:, 0, 0] * (J[:, 1, 1] * J[:, 2, 2] - J[:, 1, 2] * J[:, 2, 1])
            - J[:, 0, 1] * (J[:, 1, 0] * J[:, 2, 2] - J[:, 1, 2] * J[:, 2, 0])
            + J[:, 0, 2] * (J[:, 1, 0] * J[:, 2, 1] - J[:, 1, 1] * J[:, 2, 0]))


#: The pose test of the leg forces counts a pose as singular where ``cond_2(J~)`` exceeds this (the
#: threshold of forward kinematics' ``SingularityError``); ``geometry.singular_cond`` is a limit
#: ``motionbase check`` reports, not an error of the leg forces.
FORCES_SINGULAR_COND = 1e10
#: The pose test of the leg forces lets the heave pass ``geometry.heave_range`` by this share of its
#: width (a tracked or measured motion at the range's end overshoots it a little; 4 mm on the paper's
#: machine's 0.4 m), so that only a pose clearly outside is refused.
HEAVE_TOLERANCE = 0.01

#: ``2 / 3^(3/2)``: with ``T = ||J~||_F^2``, ``cond_2(J~) = s1^2 s2 / |det J~|``
#: ``<= 2 T^(3/2) / (3^(3/2) |det J~|)`` (``s1^2 + s2^2 <= T``): settles the poses well inside, no SVD.
_BOUND3 = 2.0 / 3.0 ** 1.5


def check_forces_workspace(params: Parameters, x: np.ndarray, J: np.ndarray | None = None,
                           label: str = "sample", first: int | None = 0, check: bool = True) -> None:
    """Raise :class:`OutsideWorkspaceError` naming the first pose of ``x`` (N, 3) where the leg forces
    are refused: outside ``geometry.heave_range`` (by more than :data:`HEAVE_TOLERANCE` of its width),
    outside the attitude range
    ``|phi|, |psi| < 90 deg``, or ``singular``: beyond a singularity (``det J_x`` of the other sign than
    at the neutral pose, :func:`branch_sign`, the assembly branch of :mod:`motionbase.workspace`: the
    platform below the base, a roll or pitch near 90 deg) or at one (``cond_2(J~) >``
    :data:`FORCES_SINGULAR_COND`, ``J~ = J_x diag(1, 1/L, 1/L)``). ``J`` is ``J_x`` (N, 3, 3) when the
    caller has it. Samples are named ``f"{label} {index + first}"`` (``first=None``: ``label`` alone).

    The limits (``geometry.singular_cond``, ``legs.length_range``, cones, ``legs.diameter``; forces
    and speeds) are not errors here: ``motionbase check`` and ``size`` report them. NaN or infinite
    poses raise :class:`InputError` (``check=False``: the caller has tested them)."""
    x = _as_batch(x, "x", check=check)
    lo, hi = params.heave_range
    h = x[:, 0]
    tol = HEAVE_TOLERANCE * (hi - lo)
    bad_h = ~((h >= lo - tol) & (h <= hi + tol))
    bad_a = ~(np.abs(x[:, 1:]) < 0.5 * np.pi).all(axis=1)
    if J is None:
        J = task_jacobian(params, x, check=False)
    L = params.characteristic_length
    Jt = J * np.array([1.0, 1.0 / L, 1.0 / L])
    det = _det3(Jt)
    sign = branch_sign(params)
    beyond = ~(det * sign > 0) if sign != 0 else ~(np.abs(det) > 0)
    T = np.einsum("nij,nij->n", Jt, Jt)
    cmax = FORCES_SINGULAR_COND
    with np.errstate(divide="ignore", invalid="ignore"):
        loose = ~(_BOUND3 * T * np.sqrt(T) <= cmax * np.abs(det)) & ~beyond
    cond = np.full(x.shape[0], np.nan)
    if loose.any():
        cond[loose] = np.linalg.cond(Jt[loose])
    ill = loose & ~(cond <= cmax)
    bad = bad_h | bad_a | beyond | ill
    if not bad.any():
        return
    i = int(np.argmax(bad))
    where = f"{label} ({pose_text(x[i])})" if first is None else f"{label} {i + first} ({pose_text(x[i])})"
    if bad_h[i]:
        why = f"heave h = {h[i]:.6g} m is outside geometry.heave_range [{lo:g}, {hi:g}] m"
    elif bad_a[i]:
        why = "roll/pitch outside the attitude range (-90, 90) deg"
    elif beyond[i]:
        why = ("singular: det J_x has the other sign than at the neutral pose (the pose lies beyond a "
               "singularity, on another assembly branch)")
    else:
        why = f"singular: cond(J~) = {cond[i]:.4g} > {cmax:g}"
    raise OutsideWorkspaceError(f"{where}: {why}; no leg forces there (check=False skips this test)")


def pose_text(x: np.ndarray) -> str:
    """A pose ``(h, phi, psi)`` as a user reads it: ``h = 1.2 m, phi = 10 deg, psi = -5 deg``."""
    h, phi, psi = np.asarray(x, float).reshape(3)
    return f"h = {h:.6g} m, phi = {np.degrees(phi):.6g} deg, psi = {np.degrees(psi):.6g} deg"


def legs_text(q: np.ndarray) -> str:
    """Leg lengths as a user reads them: ``q = 1.2, 1.3, 1.25 m``."""
    return "q = " + ", ".join(f"{v:.6g}" for v in np.asarray(q, float).reshape(-1)) + " m"


def require_finite_forces(f: np.ndarray, x: np.ndarray, what: str = "leg forces") -> np.ndarray:
    """``f`` (N, 3) unchanged if finite; else :class:`SingularityError` naming the first
    sample and its pose (a degenerate machine or a pose at a singularity)."""
    bad = ~np.isfinite(f).reshape(len(f), -1).all(axis=1) if np.ndim(f) > 1 else ~np.isfinite(f)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise SingularityError(
            f"{what} are not finite at sample {i} ({pose_text(np.atleast_2d(x)[i])}): the machine is "
            "singular there"
        )
    return f


def _linsolve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(a, b)
    except np.linalg.LinAlgError:
        raise SingularityError("constraint Jacobian is singular at this configuration") from None


def three_point_angular_velocity(H: np.ndarray, dH: np.ndarray, check: bool = True) -> np.ndarray:
    """``omega = T^-1 vect(dH)`` (eq. 22-24) from three points relative to their centroid.

    ``T^-1 = 2/tr H 1 + 4/(tr H (tr^2 H - tr H^2)) H^2`` (eq. 23), the inverse of
    ``T = (tr H 1 - H)/2`` for a singular ``H`` (its columns sum to zero). Raises
    :class:`SingularityError` where ``tr H`` or ``tr^2 H - tr H^2`` vanishes. ``H, dH`` (N, 3, 3).
    """
    if check:
        H, dH = require_finite("H", H), require_finite("dH", dH)
        if H.ndim != 3 or H.shape[1:] != (3, 3) or dH.shape != H.shape:
            raise InputError(f"H, dH: expected (N, 3, 3) each, got {H.shape} and {dH.shape}")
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
    one = np.ndim(q) == 1
    q = as_samples("q", q, 3, LEG_COLUMNS, check=False)
    if not np.isfinite(q).all():
        from ...errors import nonfinite_text

        where = nonfinite_text("q", q[0] if one else q, LEG_COLUMNS)
        raise InvalidLegLengthsError(f"{where} (leg lengths must be finite and > 0)")
    bad = (q <= 0).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise NoAssemblyError(f"sample {i}: leg lengths must be finite and > 0, got {legs_text(q[i])}")
    return q


class AmbiguousAssemblyError(KinematicsError):
    """Several poses inside the workspace have these leg lengths; give a warm start ``x0``."""


def _newton(fun, z0: np.ndarray, tol: float, max_iter: int):
    """Batched damped Newton on ``fun(z, idx) -> (residual, jacobian)`` for samples ``idx``.

    Each accepted step decreases ``|r|`` (backtracking). Returns the iterates, the
    number of steps and the final residual norms.
    """
    z = z0.copy()
    idx = np.arange(z.shape[0])
    r, J = fun(z, idx)
    norm = np.linalg.norm(r, axis=-1)
    it = 0
    active = np.flatnonzero(norm > tol)
    while active.size and it < max_iter:
        it += 1
        ra, Ja = fun(z[active], active)
        try:
            step = np.linalg.solve(Ja, ra[..., None])[..., 0]
        except np.linalg.LinAlgError:
            # a singular seed: take a least-squares step for each sample instead
            step = np.stack([np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(Ja, ra,
                                                                                   strict=True)])
        lam = np.ones(active.size)
        n_old = norm[active]
        trial = z[active] - step
        pending = np.arange(active.size)
        new_norm = n_old.copy()
        for _ in range(30):  # backtracking
            rt, _ = fun(trial[pending], active[pending])
            nt = np.linalg.norm(rt, axis=-1)
            ok = (nt < n_old[pending]) | (nt <= tol)
            new_norm[pending[ok]] = nt[ok]
            pending = pending[~ok]
            if not pending.size:
                break
            lam[pending] *= 0.5
            trial[pending] = z[active[pending]] - lam[pending, None] * step[pending]
        accepted = np.setdiff1d(np.arange(active.size), pending)
        z[active[accepted]] = trial[accepted]
        norm[active[accepted]] = new_norm[accepted]
        stuck = active[pending]
        norm_stuck = norm[stuck]
        active = np.flatnonzero(norm > tol)
        if stuck.size:  # no decrease found: stop iterating these samples
            active = np.setdiff1d(active, stuck)
            norm[stuck] = norm_stuck
    done = np.flatnonzero(norm <= tol)
    if done.size:  # one polishing step: quadratic convergence takes it to round-off
        r, J = fun(z[done], done)
        try:
            trial = z[done] - np.linalg.solve(J, r[..., None])[..., 0]
            nt = np.linalg.norm(fun(trial, done)[0], axis=-1)
            better = nt <= norm[done]
            z[done[better]], norm[done[better]] = trial[better], nt[better]
        except np.linalg.LinAlgError:
            pass
    return z, it, norm


def _fail(fun, z: np.ndarray, norm: np.ndarray, tol: float, what: str) -> None:
    """Explain a failed Newton solve: no assembly (least-squares minimum is not zero) or not converged."""
    bad = norm > tol
    if not bad.any():
        return
    from scipy.optimize import least_squares

    i = int(np.argmax(bad))
    idx = np.array([i])

    def res(zi):
        return fun(zi[None], idx)[0][0]

    def jac(zi):
        return fun(zi[None], idx)[1][0]

    best = least_squares(res, z[i], jac=jac, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    miss = float(np.linalg.norm(best.fun))
    if miss > 1e-8:
        raise NoAssemblyError(
            f"sample {i}: no assembly for these leg lengths (the closest configuration misses "
            f"the {what} by {miss:.3g} m)"
        )
    raise NotConvergedError(
        f"sample {i}: {what} did not converge (residual {norm[i]:.3g} > tolerance {tol:g})"
    )


def _pose_seeds(params: Parameters, q: np.ndarray) -> np.ndarray:
    """Starting poses (n, S, 3): the level platform at ``h0``, then a 3x3x3 grid of the workspace."""
    lo, hi = params.heave_range
    grid = np.array([(h, a, b) for h in (lo, 0.5 * (lo + hi), hi) for a in (-0.6, 0.0, 0.6)
                     for b in (-0.6, 0.0, 0.6)])
    level = np.zeros((q.shape[0], 1, 3))
    level[:, 0, 0] = _initial_heave(params, q)
    return np.concatenate([level, np.broadcast_to(grid, (q.shape[0], *grid.shape))], axis=1)


def _select_assembly(params: Parameters, cand: np.ndarray, ok: np.ndarray,
                     tilt_limit: float) -> np.ndarray:
    """Index of the one converged candidate inside the workspace, per sample (n,).

    Raises :class:`AmbiguousAssemblyError` when several distinct poses qualify and
    :class:`OutsideWorkspaceError` when the only assemblies lie outside it.
    """
    lo, hi = params.heave_range
    inside = (ok & (cand[..., 0] >= lo - 1e-9) & (cand[..., 0] <= hi + 1e-9)
              & (np.abs(cand[..., 1:]) <= tilt_limit).all(-1))
    n = cand.shape[0]
    first = np.argmax(inside, axis=1)
    ref = cand[np.arange(n), first]
    distinct = inside & (np.abs(cand - ref[:, None]).max(-1) > 1e-7)
    if distinct.any():
        i = int(np.argmax(distinct.any(axis=1)))
        other = cand[i, int(np.argmax(distinct[i]))]
        raise AmbiguousAssemblyError(
            f"sample {i}: several poses have these leg lengths, e.g. {pose_text(ref[i])} and "
            f"{pose_text(other)}; "
            "pass a warm start x0 to choose the assembly"
        )
    none = ~inside.any(axis=1)
    if none.any():
        i = int(np.argmax(none))
        if ok[i].any():
            c = cand[i, int(np.argmax(ok[i]))]
            raise OutsideWorkspaceError(
                f"sample {i}: the leg lengths assemble only outside the workspace "
                f"(e.g. h = {c[0]:.10g} m, phi = {np.degrees(c[1]):.6g} deg, "
                f"psi = {np.degrees(c[2]):.6g} deg; "
                f"heave range [{lo:g}, {hi:g}] m, tilt limit {np.degrees(tilt_limit):.4g} deg)"
            )
    return first


def _solve(params: Parameters, fun, z0: np.ndarray, tol: float, max_iter: int, what: str,
           to_pose, tilt_limit: float):
    """Shared driver of both FK routes.

    ``z0`` (n, dim) is one start per sample (warm start); ``z0`` (n, S, dim) is a
    multi-start, after which the one assembly inside the workspace is selected.
    ``to_pose(z, idx)`` maps unknowns of samples ``idx`` to ``(h, phi, psi)``.
    """
    n = z0.shape[0]
    if z0.ndim == 2:
        z, it, norm = _newton(fun, z0, tol, max_iter)
        _fail(fun, z, norm, tol, what)
        return z, it, norm
    S = z0.shape[1]
    owner = np.repeat(np.arange(n), S)
    z, it, norm = _newton(lambda zz, idx: fun(zz, owner[idx]), z0.reshape(n * S, -1), tol, max_iter)
    ok = (norm <= tol).reshape(n, S)
    lost = ~ok.any(axis=1)
    if lost.any():
        _fail(fun, z0[:, 0], np.where(lost, np.inf, 0.0), tol, what)
    poses = to_pose(z, owner).reshape(n, S, 3)
    pick = _select_assembly(params, poses, ok, tilt_limit)
    rows = np.arange(n)
    return z.reshape(n, S, -1)[rows, pick], it, norm.reshape(n, S)[rows, pick]


def _check_solution(params: Parameters, x: np.ndarray, J: np.ndarray, check_range: bool) -> None:
    cond = np.linalg.cond(J)
    bad = ~np.isfinite(cond) | (cond > 1e10)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise SingularityError(f"sample {i}: singular pose (condition number {cond[i]:.3g})")
    if check_range:
        check_workspace(params, x)


_FK_DOC = """
    Without ``x0`` the solver starts from the level platform and from a 3x3x3 grid
    of the workspace, and returns the one solution inside it (heave range,
    ``|phi|, |psi| <= tilt_limit``); where several distinct poses have the same leg
    lengths it raises :class:`AmbiguousAssemblyError` instead of guessing. With
    ``x0`` (a warm start, e.g. the previous sample of a trajectory) a single Newton
    solve follows the assembly branch of ``x0``. Converged means a residual below
    ``tol``; otherwise :class:`NoAssemblyError` (the least-squares minimum is not
    zero), :class:`NotConvergedError`, :class:`SingularityError` or
    :class:`OutsideWorkspaceError` (solution outside the heave range; skip with
    ``check_range=False``, which also skips the multi-start).
"""


def forward_kinematics(params: Parameters, q: np.ndarray, dq: np.ndarray | None = None,
                       ddq: np.ndarray | None = None, x0: np.ndarray | None = None,
                       tol: float = 1e-12, max_iter: int = 50, check_range: bool = True,
                       tilt_limit: float = np.pi / 4) -> ForwardResult:
    """Direct forward kinematics: Newton on ``(h, phi, psi)`` with the closed-form IK.

    Solves ``q(x) = q_target`` with ``J_x`` of :func:`task_jacobian` (the exact
    derivative). Then ``dx = J_x^-1 dq`` and ``ddx = J_x^-1 (ddq - dJ_x dx)``, where
    ``dJ_x dx`` is the IK leg acceleration at ``ddx = 0``.
    """
    q = _check_lengths(q)
    n = q.shape[0]
    base, plat = params.base_points, params.platform_points

    def fun(z, idx):   # eq. (1)-(2) and the rows of task_jacobian, positions only (no rates)
        h, phi, psi = z[:, 0], z[:, 1], z[:, 2]
        cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
        # r_i = R Mr_i with R = Rx(phi) Ry(psi) written out (rotation()); Mr_i in the platform plane
        mx, my, mz = plat[:, 0], plat[:, 1], plat[:, 2]
        rx = cp[:, None] * mx + sp[:, None] * mz
        ry = (sf * sp)[:, None] * mx + cf[:, None] * my - (sf * cp)[:, None] * mz
        rz = -(cf * sp)[:, None] * mx + sf[:, None] * my + (cf * cp)[:, None] * mz
        lx, ly, lz = rx - base[:, 0], ry - base[:, 1], rz + h[:, None] - base[:, 2]
        length = np.sqrt(lx * lx + ly * ly + lz * lz)
        ex, ey, ez = lx / length, ly / length, lz / length
        # (r x e) . X0 and (r x e) . Rx(phi) Y0
        c0 = ry * ez - rz * ey
        c1, c2 = rz * ex - rx * ez, rx * ey - ry * ex
        J = np.stack([ez, c0, cf[:, None] * c1 + sf[:, None] * c2], -1)
        return length - q[idx], J

    dq, ddq, x0 = _fk_rates(q, dq, ddq, x0)
    if x0 is not None:
        z0 = np.array(np.broadcast_to(x0, (n, 3)))
    elif not check_range:
        z0 = _pose_seeds(params, q)[:, 0]
    else:
        z0 = _pose_seeds(params, q)
    x, it, norm = _solve(params, fun, z0, tol, max_iter, "leg lengths", lambda z, idx: z,
                         tilt_limit)
    J = task_jacobian(params, x, check=False)
    _check_solution(params, x, J, check_range)
    dx = ddx = None
    if dq is not None:
        dx = np.linalg.solve(J, dq[..., None])[..., 0]
        if ddq is not None:
            bias = inverse_kinematics(params, x, dx, check=False).ddq
            ddx = np.linalg.solve(J, (ddq - bias)[..., None])[..., 0]
    return ForwardResult(x, dx, ddx, it, norm)


forward_kinematics.__doc__ += _FK_DOC


def _pose_of_points(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``p`` (eq. 16), ``R = [e_x e_y e_z]`` (eq. 17-18) and ``x = (h, phi, psi)`` from ``s_i``."""
    p = s.mean(axis=1)
    ex = _unit(s[:, 2] - s[:, 1])
    ez = _unit(cross(ex, _unit(s[:, 0] - s[:, 1])))
    ey = cross(ez, ex)
    R = np.stack([ex, ey, ez], -1)
    phi, psi = pose_from_rotation(R, check=False)
    return p, R, np.stack([p[:, 2], phi, psi], -1)


def forward_kinematics_paper(params: Parameters, q: np.ndarray, dq: np.ndarray | None = None,
                             ddq: np.ndarray | None = None, x0: np.ndarray | None = None,
                             tol: float = 1e-12, max_iter: int = 50, check_range: bool = True,
                             tilt_limit: float = np.pi / 4) -> ForwardResult:
    """Forward kinematics by the paper's route (section 2.2).

    1. Newton on the six passive angles ``[a1, b1, a2, b2, a3, b3]`` with the six
       constraints (12)-(13), started from the leg angles of the seed poses.
    2. ``p`` from eq. (16); ``R = [e_x e_y e_z]`` from eq. (17)-(18); roll and pitch
       read from ``R``.
    3. Velocity: ``dbeta = J dq`` (eq. 19), ``ds_i = e_i dq_i + q_i de_i``,
       ``dp`` from eq. (21), ``omega`` from the three points (eq. 22-24).
    4. Acceleration: ``ddbeta = J ddq + dJ dq``, ``dds_i``, ``ddp = mean dds_i``, and
       ``domega = T^-1 vect(ddH - Omega dH)`` (the derivative of ``dH = Omega H``).
    """
    q = _check_lengths(q)
    n = q.shape[0]

    def fun(zz, idx):
        a, b = zz[:, 0::2], zz[:, 1::2]
        s = _points(params, q[idx], a, b)
        gam, _ = _gamma(a, b)
        _, phi_b = _split(_phi_s(s), _leg_direction(a, b), q[idx], gam)
        return _residual(params, s), phi_b

    def to_pose(zz, idx):
        return _pose_of_points(_points(params, q[idx], zz[:, 0::2], zz[:, 1::2]))[2]

    dq, ddq, x0 = _fk_rates(q, dq, ddq, x0)
    if x0 is not None:
        z0 = inverse_kinematics(params, np.broadcast_to(x0, (n, 3)), check=False).passive
    else:
        seeds = _pose_seeds(params, q)
        if not check_range:
            seeds = seeds[:, :1]
        z0 = inverse_kinematics(params, seeds.reshape(-1, 3), check=False).passive.reshape(n, -1, 6)
        if not check_range:
            z0 = z0[:, 0]
    z, it, norm = _solve(params, fun, z0, tol, max_iter, "constraints (12)-(13)", to_pose,
                         tilt_limit)
    alpha, beta = z[:, 0::2], z[:, 1::2]
    e = _leg_direction(alpha, beta)
    s = params.base_points[None] + q[..., None] * e
    p, R, x = _pose_of_points(s)
    phi = x[:, 1]
    if np.abs(p[:, :2]).max() > 1e-9:
        raise NotConvergedError("paper's forward kinematics: p left the Z0 axis")
    _check_solution(params, x, task_jacobian(params, x, check=False), check_range)
    dx = ddx = None
    if dq is not None:
        pj = passive_jacobian(params, q, alpha, beta, dq, check=False)
        gam, _ = _gamma(alpha, beta)
        db = np.einsum("nij,nj->ni", pj.J, dq).reshape(n, 3, 2)
        de = np.einsum("nlkj,nlj->nlk", gam, db)
        ds = dq[..., None] * e + q[..., None] * de
        dp = ds.mean(axis=1)
        H = np.swapaxes(s - p[:, None], 1, 2)
        dH = np.swapaxes(ds - dp[:, None], 1, 2)
        omega = three_point_angular_velocity(H, dH, check=False)
        dx = np.stack([dp[:, 2], *_angle_rates(phi, omega)], -1)
        if ddq is not None:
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


forward_kinematics_paper.__doc__ += _FK_DOC


def _fk_rates(q: np.ndarray, dq, ddq, x0):
    """The checked leg rates (N, 3) and warm start (N, 3) or (1, 3) of a forward-kinematics call."""
    dq = None if dq is None else _as_batch(dq, "dq", q, columns=LEG_COLUMNS)
    ddq = None if ddq is None else _as_batch(ddq, "ddq", q, columns=LEG_COLUMNS)
    if x0 is not None:
        x0 = _as_batch(x0, "x0")
        if x0.shape[0] not in (1, q.shape[0]):
            raise InputError(f"x0: expected (3,) or ({q.shape[0]}, 3), got {np.shape(x0)}")
    return dq, ddq, x0


def _angle_rates(phi: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``dphi = omega_x``, ``dpsi = omega_y cos phi + omega_z sin phi`` (inverse of omega(dx))."""
    return omega[:, 0], np.cos(phi) * omega[:, 1] + np.sin(phi) * omega[:, 2]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)
