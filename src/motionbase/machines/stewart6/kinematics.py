"""Kinematics and massless-leg dynamics of the Stewart platform (``docs/model.md``).

Pose ``x = (x, y, z, roll, pitch, yaw)`` with ``R = Rz(yaw) Rx(roll) Ry(pitch)``; leg ``i`` runs
from the base point ``b_i`` to ``A_i = p + R Mp_i``.

- **IK**: ``q_i = |A_i - b_i|``, ``u_i = (A_i - b_i) / q_i``; ``dq_i = u_i . v_Ai`` with
  ``v_Ai = dp + omega x R Mp_i``; ``ddq_i = u_i . a_Ai + (|v_Ai|^2 - dq_i^2) / q_i`` with
  ``a_Ai = ddp + domega x r_i + omega x (omega x r_i)`` (differentiating ``q_i^2 = |A_i - b_i|^2``
  twice).
- **Angular velocity** of ``Rz(c) Rx(a) Ry(b)``: ``omega = E(x) (da, db, dc)`` with columns
  ``Rz e_x``, ``Rz Rx e_y``, ``e_z`` (:func:`omega_map`); ``domega = E ddtheta + dE dtheta``.
- **Jacobian** ``dq = J dx``: row ``i`` is ``[u_i^T, (r_i x u_i)^T E]`` (the leg's unit wrench).
- **FK**: Newton on ``q(x) = q*`` with ``J``, from ``x0`` (default neutral), to ``|dx| < 1e-13``.
- **Massless legs** (a static or dynamic check): the platform's Newton-Euler equations
  ``sum f_i u_i = m (a_G - g)``, ``sum r_i x f_i u_i = I_O domega + omega x I_O omega + m r_G x (a_P - g)``
  about ``M`` (``I_O = R I R^T`` about ``M``), i.e. ``J^-T``-free: ``W f = w`` with ``W = [u; r x u]``.

Bad input is refused by name (:mod:`motionbase.errors`): NaN or infinite values in any array argument
raise :class:`~motionbase.errors.InputError` (``x: NaN at column roll (x[3])``), so does a wrong shape
(a batch ``(6, N)``, ``N != 6``, is told to transpose; ``(6, 6)`` is six samples). The leg forces
(:func:`leg_forces`, :func:`leg_forces_massless`) also refuse a pose outside ``geometry.heave_range``
or the attitude range, or singular, with :class:`~motionbase.errors.OutsideWorkspaceError`
(:func:`.workspace.check_forces_workspace`). ``check=False`` skips the tests.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from ...errors import OutsideWorkspaceError, as_sample, as_samples, require_finite
from .params import DOF_NAMES, StewartParameters

__all__ = ["rotation", "omega_map", "inverse_kinematics", "jacobian", "leg_rates_batch", "forward_kinematics",
           "rotation_batch", "omega_map_batch", "legs_batch", "jacobian_batch", "FKError",
           "leg_forces_massless", "leg_forces", "body_motion"]

#: the legs, as messages name a column of ``q`` (and of ``dq``, ``f``)
LEG_COLUMNS = tuple(f"leg {i}" for i in range(1, 7))


class FKError(ValueError):
    """Forward kinematics did not converge (the message says how far it got)."""


def _pose(name: str, x, check: bool = True) -> np.ndarray:
    """One pose (or its rates) ``(6,)``, checked (:func:`motionbase.errors.as_sample`)."""
    return as_sample(name, x, 6, DOF_NAMES, check=check)


def _poses(name: str, X, check: bool = True, rows: int | None = None) -> np.ndarray:
    """Poses (or rates) ``(N, 6)`` (``(6,)`` is one), checked (:func:`motionbase.errors.as_samples`)."""
    return as_samples(name, X, 6, DOF_NAMES, rows=rows, check=check)


def _angles3(check: bool, **angles) -> list[float]:
    return [float(require_finite(k, v)) if check else v for k, v in angles.items()]


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rotation(roll: float, pitch: float, yaw: float, check: bool = True) -> np.ndarray:
    """``R = Rz(yaw) Rx(roll) Ry(pitch)`` (3, 3); NaN or infinite angles raise
    :class:`~motionbase.errors.InputError` (``check=False`` skips the test)."""
    if check:
        roll, pitch, yaw = _angles3(check, roll=roll, pitch=pitch, yaw=yaw)
    return _rotation(roll, pitch, yaw)


def _rotation(roll, pitch, yaw) -> np.ndarray:
    return _rz(yaw) @ _rx(roll) @ _ry(pitch)


def omega_map(roll: float, pitch: float, yaw: float, check: bool = True) -> np.ndarray:
    """``E`` (3, 3) with ``omega = E (droll, dpitch, dyaw)`` in ``X0Y0Z0``."""
    if check:
        roll, pitch, yaw = _angles3(check, roll=roll, pitch=pitch, yaw=yaw)
    return _omega_map(roll, pitch, yaw)


def _omega_map(roll, pitch, yaw) -> np.ndarray:
    Rz = _rz(yaw)
    return np.stack([Rz[:, 0], (Rz @ _rx(roll))[:, 1], np.array([0.0, 0.0, 1.0])], 1)


def _omega_dot_map(roll, pitch, yaw, d):
    """``dE/dt`` for Euler rates ``d`` = (droll, dpitch, dyaw)."""
    Rz = _rz(yaw)
    Rzx = Rz @ _rx(roll)
    wz = np.array([0.0, 0.0, d[2]])
    wzx = wz + d[0] * Rz[:, 0]
    return np.stack([np.cross(wz, Rz[:, 0]), np.cross(wzx, Rzx[:, 1]), np.zeros(3)], 1)


def _one(sp: StewartParameters, x, dx=None, ddx=None):
    x = np.asarray(x, float)
    R = _rotation(x[3], x[4], x[5])
    r = sp.platform_points @ R.T                       # r_i = R Mp_i (6, 3)
    d = x[:3] + r - sp.base_points
    q = np.linalg.norm(d, axis=1)
    u = d / q[:, None]
    out = {"q": q, "u": u, "r": r, "R": R}
    if dx is not None:
        dx = np.asarray(dx, float)
        E = _omega_map(*x[3:])
        w = E @ dx[3:]
        v = dx[:3] + np.cross(w, r)
        dq = np.einsum("ij,ij->i", u, v)
        out.update(dq=dq, omega=w, v=v)
        if ddx is not None:
            ddx = np.asarray(ddx, float)
            dw = E @ ddx[3:] + _omega_dot_map(*x[3:], dx[3:]) @ dx[3:]
            a = ddx[:3] + np.cross(dw, r) + np.cross(w, np.cross(w, r))
            ddq = np.einsum("ij,ij->i", u, a) + (np.einsum("ij,ij->i", v, v) - dq**2) / q
            out.update(ddq=ddq, domega=dw)
    return out


def _checked(x, dx, ddx, check: bool):
    x = _pose("x", x, check)
    dx = None if dx is None else _pose("dx", dx, check)
    ddx = None if ddx is None else _pose("ddx", ddx, check)
    return x, dx, ddx


def inverse_kinematics(sp: StewartParameters, x, dx=None, ddx=None, check: bool = True) -> dict:
    """Leg lengths ``q`` (6,), and with ``dx`` (``ddx``) their rates ``dq`` (``ddq``), for one pose
    ``x`` (6,); also the unit leg vectors ``u`` (6, 3), ``r_i = R Mp_i`` and ``R``. NaN or infinite
    values, or another shape, raise :class:`~motionbase.errors.InputError` (``check=False`` skips the
    finiteness test); the workspace is not tested."""
    x, dx, ddx = _checked(x, dx, ddx, check)
    return _one(sp, x, dx, ddx)


def jacobian(sp: StewartParameters, x, check: bool = True) -> np.ndarray:
    """``J`` (6, 6), ``dq = J dx`` (module docstring) at one pose ``x`` (6,)."""
    return _jacobian(sp, _pose("x", x, check))


def _jacobian(sp: StewartParameters, x: np.ndarray) -> np.ndarray:
    k = _one(sp, x)
    E = _omega_map(*x[3:])
    return np.concatenate([k["u"], np.cross(k["r"], k["u"]) @ E], 1)


def rotation_batch(X, check: bool = True) -> np.ndarray:
    """``R = Rz(yaw) Rx(roll) Ry(pitch)`` (N, 3, 3) of poses ``X`` (N, 6), written out (:func:`rotation`
    for one pose)."""
    X = _poses("X", X, check)
    cr, sr, cp, spi = np.cos(X[:, 3]), np.sin(X[:, 3]), np.cos(X[:, 4]), np.sin(X[:, 4])
    cy, sy = np.cos(X[:, 5]), np.sin(X[:, 5])
    R = np.empty((X.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cp - sy * sr * spi, -sy * cr, cy * spi + sy * sr * cp
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sy * cp + cy * sr * spi, cy * cr, sy * spi - cy * sr * cp
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -cr * spi, sr, cr * cp
    return R


def omega_map_batch(X, check: bool = True) -> np.ndarray:
    """``E`` (N, 3, 3) of poses ``X`` (N, 6): ``omega = E (droll, dpitch, dyaw)`` (:func:`omega_map`)."""
    X = _poses("X", X, check)
    cr, sr, cy, sy = np.cos(X[:, 3]), np.sin(X[:, 3]), np.cos(X[:, 5]), np.sin(X[:, 5])
    E = np.zeros((X.shape[0], 3, 3))
    E[:, 0, 0], E[:, 1, 0] = cy, sy
    E[:, 0, 1], E[:, 1, 1], E[:, 2, 1] = -sy * cr, cy * cr, sr
    E[:, 2, 2] = 1.0
    return E


def legs_batch(sp: StewartParameters, X, check: bool = True
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The legs of poses ``X`` (N, 6): ``R`` (N, 3, 3), ``r_i = R Mp_i`` and the unit leg vectors ``u_i``
    (N, 6, 3), the lengths ``q`` (N, 6). NaN or infinite poses and transposed batches raise
    :class:`~motionbase.errors.InputError` (``check=False`` skips the finiteness test)."""
    X = _poses("X", X, check)
    R = rotation_batch(X, check=False)
    r = np.einsum("nab,ib->nia", R, sp.platform_points)
    d = X[:, None, :3] + r - sp.base_points
    q = np.linalg.norm(d, axis=-1)
    return R, r, d / q[..., None], q


def jacobian_batch(sp: StewartParameters, X, check: bool = True) -> np.ndarray:
    """``J = dq/dx`` (N, 6, 6) of poses ``X`` (N, 6): rows ``[u_i^T, (r_i x u_i)^T E]`` (:func:`jacobian`)."""
    X = _poses("X", X, check)
    _, r, u, _ = legs_batch(sp, X, check=False)
    return np.concatenate([u, np.cross(r, u) @ omega_map_batch(X, check=False)], axis=-1)


def leg_rates_batch(sp: StewartParameters, X, DX, check: bool = True) -> np.ndarray:
    """Leg rates ``dq = J dx`` (N, 6) of many samples at once (:func:`jacobian_batch`)."""
    X = _poses("X", X, check)
    DX = _poses("DX", DX, check, rows=X.shape[0])
    return (jacobian_batch(sp, X, check=False) @ DX[..., None])[..., 0]


def forward_kinematics(sp: StewartParameters, q, x0=None, tol: float = 1e-13,
                       max_iter: int = 50, check: bool = True) -> np.ndarray:
    """The pose (6,) with leg lengths ``q`` (6,), by Newton from ``x0`` (default neutral). NaN or
    infinite ``q, x0`` raise :class:`~motionbase.errors.InputError` (``check=False`` skips it)."""
    q = as_sample("q", q, 6, LEG_COLUMNS, check=check)
    x = sp.neutral_pose if x0 is None else _pose("x0", x0, check).copy()
    for _ in range(max_iter):
        res = _one(sp, x)["q"] - q
        J = _jacobian(sp, x)
        try:
            step = np.linalg.solve(J, res)
        except np.linalg.LinAlgError:
            raise FKError("forward kinematics met a singular pose (the Jacobian is not invertible)") from None
        x = x - step
        if np.abs(step).max() < tol:
            return x
    raise FKError(f"forward kinematics did not converge in {max_iter} steps "
                  f"(last step {np.abs(step).max():.3g})")


def _refuse_pose(sp: StewartParameters, x: np.ndarray, check: bool) -> None:
    if check:
        check_forces_workspace(sp, x[None], label="x", first=None, check=False)


def leg_forces_massless(sp: StewartParameters, x, dx=None, ddx=None, check: bool = True) -> np.ndarray:
    """Leg forces (6,) (N, + push) that move the platform along ``x, dx, ddx`` with massless legs:
    the platform's Newton-Euler equations about ``M`` (module docstring), solved for ``f``.

    ``check=True``: NaN or infinite values or another shape than (6,) raise
    :class:`~motionbase.errors.InputError`, a pose outside the heave range or the attitude range, or
    singular, :class:`~motionbase.errors.OutsideWorkspaceError`."""
    z = np.zeros(6)
    x, dx, ddx = _checked(x, dx, ddx, check)
    _refuse_pose(sp, x, check)
    dx = z if dx is None else dx
    ddx = z if ddx is None else ddx
    k = _one(sp, x, dx, ddx)
    P = sp.shared
    R, w, dw = k["R"], k["omega"], k["domega"]
    rG = R @ P.platform_com
    aP = np.asarray(ddx, float)[:3]
    g = P.gravity_vector
    aG = aP + np.cross(dw, rG) + np.cross(w, np.cross(w, rG))
    IG = R @ P.platform_inertia @ R.T
    force = P.platform_mass * (aG - g)
    moment = IG @ dw + np.cross(w, IG @ w) + np.cross(rG, force)   # about M
    W = np.concatenate([k["u"].T, np.cross(k["r"], k["u"]).T], 0)  # (6, 6): columns are unit wrenches
    return np.linalg.solve(W, np.r_[force, moment])


# ---------------------------------------------------------------------------
# legs with mass: every body's twist, and the virtual-power (NOC) route to the leg forces
# ---------------------------------------------------------------------------
def _leg_angles(u, du, ddu):
    """``alpha, beta`` of ``u = Rz(alpha) Ry(beta) e_z = [s_b c_a, s_b s_a, c_b]`` and their first
    and second rates from those of ``u`` (6,) each."""
    ux, uy, uz = u.T
    alpha, beta = np.arctan2(uy, ux), np.arccos(np.clip(uz, -1.0, 1.0))
    sb, cb = np.sin(beta), np.cos(beta)
    rho = ux**2 + uy**2
    num = ux * du[:, 1] - uy * du[:, 0]
    dalpha = num / rho
    dbeta = -du[:, 2] / sb
    dnum = ux * ddu[:, 1] - uy * ddu[:, 0]
    drho = 2 * (ux * du[:, 0] + uy * du[:, 1])
    ddalpha = (dnum * rho - num * drho) / rho**2
    ddbeta = -ddu[:, 2] / sb + du[:, 2] * cb * dbeta / sb**2
    return alpha, beta, dalpha, dbeta, ddalpha, ddbeta


def body_motion(sp: StewartParameters, x, dx, ddx, check: bool = True) -> dict:
    """Centre-of-mass velocity and acceleration, angular velocity and acceleration, rotation (world)
    of the platform and of each leg's lower and upper link (13 bodies: platform, then lower 1..6,
    then upper 1..6). Each leg's links turn with its universal joint ``Rz(alpha) Ry(beta)``:
    ``omega_L = dalpha e_z + dbeta Rz(alpha) e_y``; the lower link's centre is ``l_1`` from ``b_i``,
    the upper link's ``l_2`` back from ``A_i`` (``docs/model.md``). ``x, dx, ddx`` (6,) each (NaN or
    infinite: :class:`~motionbase.errors.InputError`, unless ``check=False``)."""
    x, dx, ddx = _pose("x", x, check), _pose("dx", dx, check), _pose("ddx", ddx, check)
    return _body_motion(sp, x, dx, ddx)


def _body_motion(sp: StewartParameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    P = sp.shared
    k = _one(sp, x, dx, ddx)
    q, u, dq, ddq = k["q"], k["u"], k["dq"], k["ddq"]
    R, w, dw, r = k["R"], k["omega"], k["domega"], k["r"]
    ddx = np.asarray(ddx, float)
    vA = k["v"]
    aA = ddx[:3] + np.cross(dw, r) + np.cross(w, np.cross(w, r))
    du = (vA - dq[:, None] * u) / q[:, None]
    ddu = (aA - ddq[:, None] * u - 2 * dq[:, None] * du) / q[:, None]
    al, be, dal, dbe, ddal, ddbe = _leg_angles(u, du, ddu)
    ez = np.array([0.0, 0.0, 1.0])
    ey_a = np.stack([-np.sin(al), np.cos(al), np.zeros(6)], 1)      # Rz(alpha) e_y
    ex_a = np.stack([np.cos(al), np.sin(al), np.zeros(6)], 1)
    wL = dal[:, None] * ez + dbe[:, None] * ey_a
    dwL = ddal[:, None] * ez + ddbe[:, None] * ey_a - (dbe * dal)[:, None] * ex_a
    RL = np.stack([_rz(a) @ _ry(b) for a, b in zip(al, be, strict=True)])
    rG = R @ P.platform_com
    out = {
        "v": [np.asarray(dx, float)[:3] + np.cross(w, rG)],
        "a": [ddx[:3] + np.cross(dw, rG) + np.cross(w, np.cross(w, rG))],
        "w": [w], "dw": [dw], "R": [R], "c": [np.asarray(x, float)[:3] + rG],
        "m": [P.platform_mass], "I": [P.platform_inertia],
    }
    l1, l2 = P.lower_com, P.upper_com
    b, A = sp.base_points, np.asarray(x, float)[:3] + r
    for i in range(6):
        out["v"].append(l1 * du[i])
        out["a"].append(l1 * ddu[i])
        out["c"].append(b[i] + l1 * u[i])
        out["w"].append(wL[i])
        out["dw"].append(dwL[i])
        out["R"].append(RL[i])
        out["m"].append(P.lower_mass)
        out["I"].append(P.lower_inertia)
    for i in range(6):
        out["v"].append(vA[i] - l2 * du[i])
        out["a"].append(aA[i] - l2 * ddu[i])
        out["c"].append(A[i] - l2 * u[i])
        out["w"].append(wL[i])
        out["dw"].append(dwL[i])
        out["R"].append(RL[i])
        out["m"].append(P.upper_mass)
        out["I"].append(P.upper_inertia)
    return out


def leg_forces(sp: StewartParameters, x, dx=None, ddx=None, check: bool = True) -> np.ndarray:
    """Leg forces (6,) (N, + push) along ``x, dx, ddx`` with the legs' links' masses and inertias:
    by virtual power (the natural orthogonal complement), ``J^T f = sum_b N_b^T w_b`` with each body's
    inertial-and-gravity wrench ``w_b = (m_b (a_b - g), I_b domega_b + omega_b x I_b omega_b)`` and its
    twist map ``N_b = d(v_b, omega_b)/d(dx)`` (exact: the twists are linear in ``dx``).

    ``check=True``: NaN or infinite values or another shape than (6,) raise
    :class:`~motionbase.errors.InputError`, a pose outside the heave range or the attitude range, or
    singular, :class:`~motionbase.errors.OutsideWorkspaceError`."""
    z = np.zeros(6)
    x, dx, ddx = _checked(x, dx, ddx, check)
    _refuse_pose(sp, x, check)
    dx = z if dx is None else dx
    ddx = z if ddx is None else ddx
    bm = _body_motion(sp, x, dx, ddx)
    g = sp.shared.gravity_vector
    tau = np.zeros(6)
    cols = [_body_motion(sp, x, e, z) for e in np.eye(6)]   # twists for unit rates (no acceleration)
    for j in range(len(bm["m"])):
        Iw = bm["R"][j] @ bm["I"][j] @ bm["R"][j].T
        F = bm["m"][j] * (bm["a"][j] - g)
        M = Iw @ bm["dw"][j] + np.cross(bm["w"][j], Iw @ bm["w"][j])
        for c in range(6):
            tau[c] += F @ cols[c]["v"][j] + M @ cols[c]["w"][j]
    return np.linalg.solve(_jacobian(sp, x).T, tau)


# ---------------------------------------------------------------- the pose test of the leg forces
def pose_text(x) -> str:
    """A pose as a user reads it: ``surge = 0 m, ..., roll = 10 deg, ...``."""
    x = np.asarray(x, float).reshape(6)
    lengths = [f"{n} = {v:.6g} m" for n, v in zip(DOF_NAMES[:3], x[:3], strict=True)]
    return ", ".join(lengths + [f"{n} = {math.degrees(v):.6g} deg" for n, v in zip(DOF_NAMES[3:], x[3:],
                                                                                   strict=True)])


#: ``5^(5/2)``: ``cond_2(J~) <= ||J~||_F^6 / (5^(5/2) |det J~|)`` (the bound of :mod:`.fast`)
_BOUND6 = 5.0 ** 2.5
#: The pose test of the leg forces counts a pose as singular where ``cond_2(J~)`` exceeds this (as the
#: paper's machine's, :data:`motionbase.machines.rph3.kinematics.FORCES_SINGULAR_COND`);
#: ``geometry.singular_cond`` is a limit ``motionbase check`` reports, not an error of the leg forces.
FORCES_SINGULAR_COND = 1e10
#: The heave may pass ``geometry.heave_range`` by this share of its width before the leg forces are
#: refused (as the paper's machine's, :data:`motionbase.machines.rph3.kinematics.HEAVE_TOLERANCE`).
HEAVE_TOLERANCE = 0.01
_BRANCH: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def branch_sign(sp: StewartParameters) -> float:
    """The sign of ``det J`` at the neutral pose (1, -1; 0 when singular there): the assembly branch.
    ``det J = det J_w cos(roll)``, so inside the attitude range a pose with the other sign lies beyond a
    type-II singularity (:func:`twist_jacobian_batch`). Computed once per parameter set."""
    try:
        return _BRANCH[sp]
    except (KeyError, TypeError):
        pass
    d = float(np.linalg.det(jacobian_batch(sp, sp.neutral_pose[None], check=False)[0]))
    sign = 1.0 if d > 0 else (-1.0 if d < 0 else 0.0)
    try:
        _BRANCH[sp] = sign
    except TypeError:
        pass
    return sign


def check_forces_workspace(sp: StewartParameters, X: np.ndarray, J: np.ndarray | None = None,
                           label: str = "sample", first: int | None = 0, check: bool = True) -> None:
    """Raise :class:`~motionbase.errors.OutsideWorkspaceError` naming the first pose of ``X`` (N, 6)
    where the leg forces are refused: outside ``geometry.heave_range`` (by more than
    :data:`HEAVE_TOLERANCE` of its width), outside the
    attitude range ``|roll|, |pitch| < 90 deg`` (the pose limits ``heave_range`` and ``attitude_range``
    of :func:`margins_batch`), or ``singular``: beyond a singularity (``det J`` of the other sign than
    at the neutral pose, :func:`branch_sign`) or at one (the homogeneous Jacobian's condition number
    above :data:`FORCES_SINGULAR_COND`; a bound settles most poses without an SVD). ``J`` is ``dq/dx``
    (N, 6, 6) when the caller has it. The limits (``geometry.singular_cond``, stroke, cones, leg
    interference, forces, speeds) are not errors here: ``motionbase check`` and ``size`` report them.
    Samples are named ``f"{label} {index + first}"`` (``first=None``: ``label`` alone, one pose). NaN or
    infinite poses raise :class:`~motionbase.errors.InputError` (``check=False``: tested already)."""
    X = as_samples("x", X, 6, DOF_NAMES, check=check)
    lo, hi = sp.heave_range
    tol = HEAVE_TOLERANCE * (hi - lo)
    bad_h = ~((X[:, 2] >= lo - tol) & (X[:, 2] <= hi + tol))
    bad_a = ~(np.abs(X[:, 3:5]) < 0.5 * math.pi).all(axis=1)
    if J is None:
        J = jacobian_batch(sp, X, check=False)
    Jt = J.copy()
    Jt[:, :, 3:] /= sp.platform_radius
    cmax = FORCES_SINGULAR_COND
    T = np.einsum("nij,nij->n", Jt, Jt)
    det = np.linalg.det(Jt)
    sign = branch_sign(sp)
    beyond = ~(det * sign > 0) if sign != 0 else ~(np.abs(det) > 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        loose = ~(T ** 3 <= _BOUND6 * cmax * np.abs(det)) & ~beyond
    cond = np.full(X.shape[0], np.nan)
    if loose.any():
        sv = np.linalg.svd(Jt[loose], compute_uv=False)
        with np.errstate(divide="ignore", invalid="ignore"):
            cond[loose] = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
    ill = loose & ~(cond <= cmax)
    bad = bad_h | bad_a | beyond | ill
    if not bad.any():
        return
    i = int(np.argmax(bad))
    where = f"{label} ({pose_text(X[i])})" if first is None else f"{label} {i + first} ({pose_text(X[i])})"
    if bad_h[i]:
        why = f"heave = {X[i, 2]:.6g} m is outside geometry.heave_range [{lo:g}, {hi:g}] m"
    elif bad_a[i]:
        why = "roll/pitch outside the attitude range (-90, 90) deg"
    elif beyond[i]:
        why = ("singular: det J has the other sign than at the neutral pose (the pose lies beyond a "
               "singularity, on another assembly branch)")
    else:
        why = f"singular: cond(J~) = {cond[i]:.4g} > {cmax:g}"
    raise OutsideWorkspaceError(f"{where}: {why}; no leg forces there (check=False skips this test)")
