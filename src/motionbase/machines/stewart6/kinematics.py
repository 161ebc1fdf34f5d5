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
"""

from __future__ import annotations

import numpy as np

from .params import StewartParameters

__all__ = ["rotation", "omega_map", "inverse_kinematics", "jacobian", "leg_rates_batch", "forward_kinematics",
           "rotation_batch", "omega_map_batch", "legs_batch", "jacobian_batch", "FKError",
           "leg_forces_massless", "leg_forces", "body_motion"]


class FKError(ValueError):
    """Forward kinematics did not converge (the message says how far it got)."""


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R = Rz(yaw) Rx(roll) Ry(pitch)`` (3, 3)."""
    return _rz(yaw) @ _rx(roll) @ _ry(pitch)


def omega_map(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``E`` (3, 3) with ``omega = E (droll, dpitch, dyaw)`` in ``X0Y0Z0``."""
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
    R = rotation(x[3], x[4], x[5])
    r = sp.platform_points @ R.T                       # r_i = R Mp_i (6, 3)
    d = x[:3] + r - sp.base_points
    q = np.linalg.norm(d, axis=1)
    u = d / q[:, None]
    out = {"q": q, "u": u, "r": r, "R": R}
    if dx is not None:
        dx = np.asarray(dx, float)
        E = omega_map(*x[3:])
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


def inverse_kinematics(sp: StewartParameters, x, dx=None, ddx=None) -> dict:
    """Leg lengths ``q`` (6,), and with ``dx`` (``ddx``) their rates ``dq`` (``ddq``), for one pose
    ``x`` (6,); also the unit leg vectors ``u`` (6, 3), ``r_i = R Mp_i`` and ``R``."""
    return _one(sp, x, dx, ddx)


def jacobian(sp: StewartParameters, x) -> np.ndarray:
    """``J`` (6, 6), ``dq = J dx`` (module docstring)."""
    k = _one(sp, x)
    E = omega_map(*np.asarray(x, float)[3:])
    return np.concatenate([k["u"], np.cross(k["r"], k["u"]) @ E], 1)


def rotation_batch(X) -> np.ndarray:
    """``R = Rz(yaw) Rx(roll) Ry(pitch)`` (N, 3, 3) of poses ``X`` (N, 6), written out (:func:`rotation`
    for one pose)."""
    X = np.atleast_2d(np.asarray(X, float))
    cr, sr, cp, spi = np.cos(X[:, 3]), np.sin(X[:, 3]), np.cos(X[:, 4]), np.sin(X[:, 4])
    cy, sy = np.cos(X[:, 5]), np.sin(X[:, 5])
    R = np.empty((X.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cp - sy * sr * spi, -sy * cr, cy * spi + sy * sr * cp
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sy * cp + cy * sr * spi, cy * cr, sy * spi - cy * sr * cp
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -cr * spi, sr, cr * cp
    return R


def omega_map_batch(X) -> np.ndarray:
    """``E`` (N, 3, 3) of poses ``X`` (N, 6): ``omega = E (droll, dpitch, dyaw)`` (:func:`omega_map`)."""
    X = np.atleast_2d(np.asarray(X, float))
    cr, sr, cy, sy = np.cos(X[:, 3]), np.sin(X[:, 3]), np.cos(X[:, 5]), np.sin(X[:, 5])
    E = np.zeros((X.shape[0], 3, 3))
    E[:, 0, 0], E[:, 1, 0] = cy, sy
    E[:, 0, 1], E[:, 1, 1], E[:, 2, 1] = -sy * cr, cy * cr, sr
    E[:, 2, 2] = 1.0
    return E


def legs_batch(sp: StewartParameters, X) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The legs of poses ``X`` (N, 6): ``R`` (N, 3, 3), ``r_i = R Mp_i`` and the unit leg vectors ``u_i``
    (N, 6, 3), the lengths ``q`` (N, 6)."""
    R = rotation_batch(X)
    X = np.atleast_2d(np.asarray(X, float))
    r = np.einsum("nab,ib->nia", R, sp.platform_points)
    d = X[:, None, :3] + r - sp.base_points
    q = np.linalg.norm(d, axis=-1)
    return R, r, d / q[..., None], q


def jacobian_batch(sp: StewartParameters, X) -> np.ndarray:
    """``J = dq/dx`` (N, 6, 6) of poses ``X`` (N, 6): rows ``[u_i^T, (r_i x u_i)^T E]`` (:func:`jacobian`)."""
    _, r, u, _ = legs_batch(sp, X)
    return np.concatenate([u, np.cross(r, u) @ omega_map_batch(X)], axis=-1)


def leg_rates_batch(sp: StewartParameters, X, DX) -> np.ndarray:
    """Leg rates ``dq = J dx`` (N, 6) of many samples at once (:func:`jacobian_batch`)."""
    DX = np.atleast_2d(np.asarray(DX, float))
    return (jacobian_batch(sp, X) @ DX[..., None])[..., 0]


def forward_kinematics(sp: StewartParameters, q, x0=None, tol: float = 1e-13,
                       max_iter: int = 50) -> np.ndarray:
    """The pose (6,) with leg lengths ``q`` (6,), by Newton from ``x0`` (default neutral)."""
    q = np.asarray(q, float)
    x = sp.neutral_pose if x0 is None else np.array(x0, float)
    for _ in range(max_iter):
        res = _one(sp, x)["q"] - q
        J = jacobian(sp, x)
        try:
            step = np.linalg.solve(J, res)
        except np.linalg.LinAlgError:
            raise FKError("forward kinematics met a singular pose (the Jacobian is not invertible)") from None
        x = x - step
        if np.abs(step).max() < tol:
            return x
    raise FKError(f"forward kinematics did not converge in {max_iter} steps "
                  f"(last step {np.abs(step).max():.3g})")


def leg_forces_massless(sp: StewartParameters, x, dx=None, ddx=None) -> np.ndarray:
    """Leg forces (6,) (N, + push) that move the platform along ``x, dx, ddx`` with massless legs:
    the platform's Newton-Euler equations about ``M`` (module docstring), solved for ``f``."""
    z = np.zeros(6)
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


def body_motion(sp: StewartParameters, x, dx, ddx) -> dict:
    """Centre-of-mass velocity and acceleration, angular velocity and acceleration, rotation (world)
    of the platform and of each leg's lower and upper link (13 bodies: platform, then lower 1..6,
    then upper 1..6). Each leg's links turn with its universal joint ``Rz(alpha) Ry(beta)``:
    ``omega_L = dalpha e_z + dbeta Rz(alpha) e_y``; the lower link's centre is ``l_1`` from ``b_i``,
    the upper link's ``l_2`` back from ``A_i`` (``docs/model.md``)."""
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


def leg_forces(sp: StewartParameters, x, dx=None, ddx=None) -> np.ndarray:
    """Leg forces (6,) (N, + push) along ``x, dx, ddx`` with the legs' links' masses and inertias:
    by virtual power (the natural orthogonal complement), ``J^T f = sum_b N_b^T w_b`` with each body's
    inertial-and-gravity wrench ``w_b = (m_b (a_b - g), I_b domega_b + omega_b x I_b omega_b)`` and its
    twist map ``N_b = d(v_b, omega_b)/d(dx)`` (exact: the twists are linear in ``dx``)."""
    z = np.zeros(6)
    dx = z if dx is None else np.asarray(dx, float)
    ddx = z if ddx is None else np.asarray(ddx, float)
    bm = body_motion(sp, x, dx, ddx)
    g = sp.shared.gravity_vector
    tau = np.zeros(6)
    cols = [body_motion(sp, x, e, z) for e in np.eye(6)]   # twists for unit rates (no acceleration)
    for j in range(len(bm["m"])):
        Iw = bm["R"][j] @ bm["I"][j] @ bm["R"][j].T
        F = bm["m"][j] * (bm["a"][j] - g)
        M = Iw @ bm["dw"][j] + np.cross(bm["w"][j], Iw @ bm["w"][j])
        for c in range(6):
            tau[c] += F @ cols[c]["v"][j] + M @ cols[c]["w"][j]
    return np.linalg.solve(jacobian(sp, x).T, tau)
