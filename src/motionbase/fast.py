"""Compiled leg forces and forward kinematics for control loops and design sweeps.

Same machine, same equations as :mod:`motionbase.noc`, evaluated body by body in
closed form and compiled with numba, in the Pinocchio style: an immutable
:class:`Model` built once from :class:`~motionbase.params.Parameters`, a mutable
:class:`Data` workspace, and plain functions ``fn(model, data, ...)`` that
allocate nothing per call.

Leg forces (the NOC reduction, eq. 34, without forming the 42 x 3 matrix ``N``).
Write ``N = N_x J_x^-1``, where ``N_x`` maps the task rates ``dx = (dh, dphi,
dpsi)`` to the body twists and ``J_x = dq/dx`` is the 3 x 3 task Jacobian. Then
``f = N^T w = J_x^-T (N_x^T w)``, and ``N_x^T w`` is summed body by body:

- platform: ``omega = [dphi, dpsi cos phi, dpsi sin phi]`` (``R = Rx(phi) Ry(psi)``,
  eq. 47), Newton-Euler wrench ``F = m (a_c - g)``, ``n_M = I dw + w x I w + R r* x F``;
  its share is ``(F_z, n_M . X0, n_M . [0, cos phi, sin phi])``;
- leg ``i`` (two links sharing the rotation ``Rz(alpha) Ry(beta)``, eq. 4): from
  the velocity and acceleration of ``A_i`` follow ``dalpha, dbeta, dq`` and their
  rates (``v_A = K [dalpha, dbeta, dq]`` with ``K = [q sin(beta) u_alpha, q u_beta, e]``
  orthogonal columns); the links' wrenches give the generalised forces
  ``Q = (Z0 . N_a, u_alpha . N_a, F_upper . e)`` (``N_a``: their moment about
  ``a_i``), which act on the platform as the force ``K^-T Q`` at ``A_i``; its share
  is ``G_i^T K^-T Q`` with ``G_i = dA_i/dx``.

Forward kinematics: Newton's method on ``|A_i(x) - a_i| = q_i`` with the
closed-form ``J_x`` (rows ``e_i^T G_i``), warm-started from the previous solution;
rates by ``J_x dx = dq`` and ``J_x ddx = ddq - e_i . a_A0 - (|v_A|^2 - dq_i^2)/q_i``
(eq. 9-11 solved for the task). Forward dynamics: the forces are affine in
``ddx``, ``f = A(x) ddx + b(x, dx)``, so ``ddx = A^-1 (f - b)`` from four
evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np

from .kinematics import NotConvergedError, SingularityError, forward_kinematics
from .params import Parameters

__all__ = [
    "Model",
    "Data",
    "build_model",
    "leg_forces",
    "leg_forces_batch",
    "forward_kinematics_sample",
    "forward_kinematics_batch",
    "task_acceleration",
    "rk4_step",
    "tree_state",
    "forces_from_tree",
]

# layout of the flat model vector
_U, _MR = 0, 9  # base points u_i (3x3), platform points Mr_i (3x3), rows = legs
_MP, _RS, _IP = 18, 19, 22  # platform mass, r* (3), inertia in xyz (3x3)
_M1, _L1, _M2, _L2, _I12 = 31, 32, 33, 34, 35  # link masses, com distances, I_lower + I_upper
_G = 44  # gravity vector (3)
_SIZE = 47

_JIT = {"nogil": True, "cache": True, "error_model": "numpy"}


@dataclass(frozen=True, eq=False)
class Model:
    """The machine as a flat float vector for the compiled kernels (immutable).

    ``theta`` packs the base and platform points, the inertial parameters and
    gravity; ``params`` is kept for reference.
    """

    params: Parameters
    theta: np.ndarray

    def create_data(self) -> Data:
        """A fresh workspace for the single-sample functions."""
        return Data()


@dataclass(eq=False)
class Data:
    """Mutable workspace: outputs of the last call and the FK warm start.

    ``f`` (3,) leg forces; ``x, dx, ddx`` (3,) the last forward-kinematics solution
    (``x`` is also the next warm start; ``valid`` says whether it is one); ``iterations``
    Newton steps of the last FK call; ``J`` (3, 3) the task Jacobian ``dq/dx``.
    """

    f: np.ndarray = field(default_factory=lambda: np.zeros(3))
    x: np.ndarray = field(default_factory=lambda: np.zeros(3))
    dx: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ddx: np.ndarray = field(default_factory=lambda: np.zeros(3))
    J: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    valid: bool = False
    iterations: int = 0
    _work: np.ndarray = field(default_factory=lambda: np.zeros(64))
    _zero: np.ndarray = field(default_factory=lambda: np.zeros(3))


def build_model(params: Parameters) -> Model:
    """Pack ``params`` for the compiled kernels (done once; the kernels never read ``params``)."""
    th = np.zeros(_SIZE)
    th[_U:_U + 9] = np.asarray(params.base_points, float).ravel()
    th[_MR:_MR + 9] = np.asarray(params.platform_points, float).ravel()
    th[_MP] = params.platform_mass
    th[_RS:_RS + 3] = params.platform_com
    th[_IP:_IP + 9] = np.asarray(params.platform_inertia, float).ravel()
    th[_M1], th[_L1] = params.lower_mass, params.lower_com
    th[_M2], th[_L2] = params.upper_mass, params.upper_com
    th[_I12:_I12 + 9] = (np.asarray(params.lower_inertia, float)
                         + np.asarray(params.upper_inertia, float)).ravel()
    th[_G:_G + 3] = params.gravity_vector
    th.flags.writeable = False
    return Model(params, th)


# ---------------------------------------------------------------------------
# compiled kernels (scalars and small fixed loops only)
# ---------------------------------------------------------------------------
@nb.njit(**_JIT)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@nb.njit(**_JIT)
def _solve(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2, out):
    """Solve ``A out = b`` for a 3x3 ``A`` given by its entries (adjugate / determinant);
    returns ``det A``."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    inv = 1.0 / det
    out[0] = (c00 * b0 + (a02 * a21 - a01 * a22) * b1 + (a01 * a12 - a02 * a11) * b2) * inv
    out[1] = (c01 * b0 + (a00 * a22 - a02 * a20) * b1 + (a02 * a10 - a00 * a12) * b2) * inv
    out[2] = (c02 * b0 + (a01 * a20 - a00 * a21) * b1 + (a00 * a11 - a01 * a10) * b2) * inv
    return det


@nb.njit(**_JIT)
def _solve3(J, b, out):
    """Solve ``J out = b``."""
    return _solve(J[0, 0], J[0, 1], J[0, 2], J[1, 0], J[1, 1], J[1, 2], J[2, 0], J[2, 1], J[2, 2],
                  b[0], b[1], b[2], out)


@nb.njit(**_JIT)
def _solve3t(J, b, out):
    """Solve ``J^T out = b``."""
    return _solve(J[0, 0], J[1, 0], J[2, 0], J[0, 1], J[1, 1], J[2, 1], J[0, 2], J[1, 2], J[2, 2],
                  b[0], b[1], b[2], out)


@nb.njit(**_JIT)
def _forces(th, h, phi, psi, dh, dphi, dpsi, ddh, ddphi, ddpsi, J, tau, out):
    """Leg forces ``out`` (3,) at one sample; fills the task Jacobian ``J``; returns det J."""
    cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
    # R = Rx(phi) Ry(psi)
    r00, r01, r02 = cp, 0.0, sp
    r10, r11, r12 = sf * sp, cf, -sf * cp
    r20, r21, r22 = -cf * sp, sf, cf * cp
    w0, w1, w2 = dphi, dpsi * cf, dpsi * sf
    dw0, dw1, dw2 = ddphi, ddpsi * cf - dpsi * dphi * sf, ddpsi * sf + dpsi * dphi * cf
    g0, g1, g2 = th[_G], th[_G + 1], th[_G + 2]

    # platform
    m = th[_MP]
    s0, s1, s2 = th[_RS], th[_RS + 1], th[_RS + 2]
    c0 = r00 * s0 + r01 * s1 + r02 * s2
    c1 = r10 * s0 + r11 * s1 + r12 * s2
    c2 = r20 * s0 + r21 * s1 + r22 * s2
    t0, t1, t2 = _cross(w0, w1, w2, c0, c1, c2)
    u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
    k0, k1, k2 = _cross(dw0, dw1, dw2, c0, c1, c2)
    F0 = m * (k0 + u0 - g0)
    F1 = m * (k1 + u1 - g1)
    F2 = m * (ddh + k2 + u2 - g2)
    # I_c = R I R^T: work in platform axes, wl = R^T w
    wl0 = r00 * w0 + r10 * w1 + r20 * w2
    wl1 = r01 * w0 + r11 * w1 + r21 * w2
    wl2 = r02 * w0 + r12 * w1 + r22 * w2
    al0 = r00 * dw0 + r10 * dw1 + r20 * dw2
    al1 = r01 * dw0 + r11 * dw1 + r21 * dw2
    al2 = r02 * dw0 + r12 * dw1 + r22 * dw2
    I = th[_IP:_IP + 9]
    Iw0 = I[0] * wl0 + I[1] * wl1 + I[2] * wl2
    Iw1 = I[3] * wl0 + I[4] * wl1 + I[5] * wl2
    Iw2 = I[6] * wl0 + I[7] * wl1 + I[8] * wl2
    x0, x1, x2 = _cross(wl0, wl1, wl2, Iw0, Iw1, Iw2)
    nl0 = I[0] * al0 + I[1] * al1 + I[2] * al2 + x0
    nl1 = I[3] * al0 + I[4] * al1 + I[5] * al2 + x1
    nl2 = I[6] * al0 + I[7] * al1 + I[8] * al2 + x2
    e0, e1, e2 = _cross(c0, c1, c2, F0, F1, F2)
    n0 = r00 * nl0 + r01 * nl1 + r02 * nl2 + e0
    n1 = r10 * nl0 + r11 * nl1 + r12 * nl2 + e1
    n2 = r20 * nl0 + r21 * nl1 + r22 * nl2 + e2
    tau[0] = F2
    tau[1] = n0
    tau[2] = cf * n1 + sf * n2

    m1, l1, m2, l2 = th[_M1], th[_L1], th[_M2], th[_L2]
    Ic = th[_I12:_I12 + 9]
    legs_have_mass = m1 != 0.0 or m2 != 0.0 or Ic[0] != 0.0 or Ic[4] != 0.0 or Ic[8] != 0.0
    for i in range(3):
        p0, p1, p2 = th[_MR + 3 * i], th[_MR + 3 * i + 1], th[_MR + 3 * i + 2]
        rho0 = r00 * p0 + r01 * p1 + r02 * p2
        rho1 = r10 * p0 + r11 * p1 + r12 * p2
        rho2 = r20 * p0 + r21 * p1 + r22 * p2
        d0 = rho0 - th[_U + 3 * i]
        d1 = rho1 - th[_U + 3 * i + 1]
        d2 = h + rho2 - th[_U + 3 * i + 2]
        q = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        ex, ey, ez = d0 / q, d1 / q, d2 / q
        # G = dA/dx: columns Z0, X0 x rho, y' x rho with y' = [0, cf, sf]
        ga0, ga1, ga2 = 0.0, -rho2, rho1
        gb0, gb1, gb2 = cf * rho2 - sf * rho1, sf * rho0, -cf * rho0
        J[i, 0] = ez
        J[i, 1] = ex * ga0 + ey * ga1 + ez * ga2
        J[i, 2] = ex * gb0 + ey * gb1 + ez * gb2
        if not legs_have_mass:
            continue
        # velocity and acceleration of A_i
        t0, t1, t2 = _cross(w0, w1, w2, rho0, rho1, rho2)
        va0, va1, va2 = t0, t1, dh + t2
        u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
        k0, k1, k2 = _cross(dw0, dw1, dw2, rho0, rho1, rho2)
        aa0, aa1, aa2 = k0 + u0, k1 + u1, ddh + k2 + u2
        # leg frame Rz(alpha) Ry(beta): columns u_beta, u_alpha, e
        sb = np.sqrt(ex * ex + ey * ey)
        cb = ez
        ca, sa = ex / sb, ey / sb
        ua0, ua1 = -sa, ca
        ub0, ub1, ub2 = ca * cb, sa * cb, -sb
        qd = ex * va0 + ey * va1 + ez * va2
        bd = (ub0 * va0 + ub1 * va1 + ub2 * va2) / q
        ad = (ua0 * va0 + ua1 * va1) / (q * sb)
        # omega_L = ad Z0 + bd u_alpha ; de = omega_L x e = ad sb u_alpha + bd u_beta
        oL0, oL1, oL2 = bd * ua0, bd * ua1, ad
        de0 = ad * sb * ua0 + bd * ub0
        de1 = ad * sb * ua1 + bd * ub1
        de2 = bd * ub2
        # zero-joint-acceleration part of a_A: 2 qd de + q (dw0 x e + omega_L x de)
        z0, z1 = -ad * bd * ca, -ad * bd * sa  # d(u_alpha)/dt * bd, along (ca, sa, 0)
        y0, y1, y2 = _cross(z0, z1, 0.0, ex, ey, ez)
        v0, v1, v2 = _cross(oL0, oL1, oL2, de0, de1, de2)
        rr0 = aa0 - 2.0 * qd * de0 - q * (y0 + v0)
        rr1 = aa1 - 2.0 * qd * de1 - q * (y1 + v1)
        rr2 = aa2 - 2.0 * qd * de2 - q * (y2 + v2)
        qdd = ex * rr0 + ey * rr1 + ez * rr2
        bdd = (ub0 * rr0 + ub1 * rr1 + ub2 * rr2) / q
        add = (ua0 * rr0 + ua1 * rr1) / (q * sb)
        aL0 = bdd * ua0 + z0
        aL1 = bdd * ua1 + z1
        aL2 = add
        # e'' = aL x e + oL x de
        y0, y1, y2 = _cross(aL0, aL1, aL2, ex, ey, ez)
        edd0, edd1, edd2 = y0 + v0, y1 + v1, y2 + v2
        # link accelerations: c1 = a + l1 e ; c2 = a + (q - l2) e
        s2 = q - l2
        Fa0 = m1 * (l1 * edd0 - g0)
        Fa1 = m1 * (l1 * edd1 - g1)
        Fa2 = m1 * (l1 * edd2 - g2)
        Fb0 = m2 * (qdd * ex + 2.0 * qd * de0 + s2 * edd0 - g0)
        Fb1 = m2 * (qdd * ey + 2.0 * qd * de1 + s2 * edd1 - g1)
        Fb2 = m2 * (qdd * ez + 2.0 * qd * de2 + s2 * edd2 - g2)
        # rotational part in leg axes: omega_local = (-ad sb, bd, ad cb)
        ol0, ol1, ol2 = -ad * sb, bd, ad * cb
        al0 = ub0 * aL0 + ub1 * aL1 + ub2 * aL2
        al1 = ua0 * aL0 + ua1 * aL1
        al2 = ex * aL0 + ey * aL1 + ez * aL2
        Iw0 = Ic[0] * ol0 + Ic[1] * ol1 + Ic[2] * ol2
        Iw1 = Ic[3] * ol0 + Ic[4] * ol1 + Ic[5] * ol2
        Iw2 = Ic[6] * ol0 + Ic[7] * ol1 + Ic[8] * ol2
        x0, x1, x2 = _cross(ol0, ol1, ol2, Iw0, Iw1, Iw2)
        nl0 = Ic[0] * al0 + Ic[1] * al1 + Ic[2] * al2 + x0
        nl1 = Ic[3] * al0 + Ic[4] * al1 + Ic[5] * al2 + x1
        nl2 = Ic[6] * al0 + Ic[7] * al1 + Ic[8] * al2 + x2
        # moment about a_i: R_L n_local + e x (l1 F_lower + (q - l2) F_upper)
        S0, S1, S2 = l1 * Fa0 + s2 * Fb0, l1 * Fa1 + s2 * Fb1, l1 * Fa2 + s2 * Fb2
        y0, y1, y2 = _cross(ex, ey, ez, S0, S1, S2)
        Na0 = ub0 * nl0 + ua0 * nl1 + ex * nl2 + y0
        Na1 = ub1 * nl0 + ua1 * nl1 + ey * nl2 + y1
        Na2 = ub2 * nl0 + ez * nl2 + y2
        Qa = Na2
        Qb = ua0 * Na0 + ua1 * Na1
        Qq = Fb0 * ex + Fb1 * ey + Fb2 * ez
        # force at A_i: K^-T Q
        ca_ = Qa / (q * sb)
        cb_ = Qb / q
        FA0 = ca_ * ua0 + cb_ * ub0 + Qq * ex
        FA1 = ca_ * ua1 + cb_ * ub1 + Qq * ey
        FA2 = cb_ * ub2 + Qq * ez
        tau[0] += FA2
        tau[1] += FA0 * ga0 + FA1 * ga1 + FA2 * ga2
        tau[2] += FA0 * gb0 + FA1 * gb1 + FA2 * gb2
    return _solve3t(J, tau, out)


@nb.njit(**_JIT)
def _forces_one(th, x, dx, ddx, J, work, out):
    return _forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], ddx[0], ddx[1], ddx[2], J, work, out)


@nb.njit(**_JIT)
def _forces_many(th, X, DX, DDX, out):
    J = np.empty((3, 3))
    tau = np.empty(3)
    bad = -1
    for n in range(X.shape[0]):
        det = _forces(th, X[n, 0], X[n, 1], X[n, 2], DX[n, 0], DX[n, 1], DX[n, 2],
                      DDX[n, 0], DDX[n, 1], DDX[n, 2], J, tau, out[n])
        if bad < 0 and not abs(det) > 1e-12:
            bad = n
    return bad


@nb.njit(**_JIT)
def _residual(th, h, phi, psi, legs, r, J):
    """``r_i = |A_i - a_i| - q_i`` and the task Jacobian ``J`` (rows ``e_i^T G_i``)."""
    cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
    r00, r01, r02 = cp, 0.0, sp
    r10, r11, r12 = sf * sp, cf, -sf * cp
    r20, r21, r22 = -cf * sp, sf, cf * cp
    for i in range(3):
        p0, p1, p2 = th[_MR + 3 * i], th[_MR + 3 * i + 1], th[_MR + 3 * i + 2]
        rho0 = r00 * p0 + r01 * p1 + r02 * p2
        rho1 = r10 * p0 + r11 * p1 + r12 * p2
        rho2 = r20 * p0 + r21 * p1 + r22 * p2
        d0 = rho0 - th[_U + 3 * i]
        d1 = rho1 - th[_U + 3 * i + 1]
        d2 = h + rho2 - th[_U + 3 * i + 2]
        q = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        ex, ey, ez = d0 / q, d1 / q, d2 / q
        r[i] = q - legs[i]
        J[i, 0] = ez
        J[i, 1] = -ey * rho2 + ez * rho1
        J[i, 2] = ex * (cf * rho2 - sf * rho1) + ey * sf * rho0 - ez * cf * rho0


@nb.njit(**_JIT)
def _fk(th, legs, dlegs, ddlegs, x, dx, ddx, J, work, tol, max_iter, rates):
    """Newton on the leg lengths from the guess in ``x`` (updated in place); then rates.

    Returns the number of iterations, or -1 (not converged) / -2 (singular)."""
    r = work[0:3]
    step = work[3:6]
    it = 0
    while True:
        _residual(th, x[0], x[1], x[2], legs, r, J)
        if max(abs(r[0]), abs(r[1]), abs(r[2])) <= tol:
            break
        if it >= max_iter:
            return -1
        det = _solve3(J, r, step)
        if not abs(det) > 1e-12:
            return -2
        x[0] -= step[0]
        x[1] -= step[1]
        x[2] -= step[2]
        it += 1
    if rates >= 1:
        if not abs(_solve3(J, dlegs, dx)) > 1e-12:
            return -2
    if rates >= 2:
        h, phi, psi = x[0], x[1], x[2]
        dphi, dpsi = dx[1], dx[2]
        cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
        r00, r01, r02 = cp, 0.0, sp
        r10, r11, r12 = sf * sp, cf, -sf * cp
        r20, r21, r22 = -cf * sp, sf, cf * cp
        w0, w1, w2 = dphi, dpsi * cf, dpsi * sf
        dw1, dw2 = -dpsi * dphi * sf, dpsi * dphi * cf  # the part not multiplying ddx
        b = work[6:9]
        for i in range(3):
            p0, p1, p2 = th[_MR + 3 * i], th[_MR + 3 * i + 1], th[_MR + 3 * i + 2]
            rho0 = r00 * p0 + r01 * p1 + r02 * p2
            rho1 = r10 * p0 + r11 * p1 + r12 * p2
            rho2 = r20 * p0 + r21 * p1 + r22 * p2
            d0 = rho0 - th[_U + 3 * i]
            d1 = rho1 - th[_U + 3 * i + 1]
            d2 = h + rho2 - th[_U + 3 * i + 2]
            q = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            ex, ey, ez = d0 / q, d1 / q, d2 / q
            t0, t1, t2 = _cross(w0, w1, w2, rho0, rho1, rho2)
            va0, va1, va2 = t0, t1, dx[0] + t2
            u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
            k0, k1, k2 = _cross(0.0, dw1, dw2, rho0, rho1, rho2)
            qd = ex * va0 + ey * va1 + ez * va2
            vv = va0 * va0 + va1 * va1 + va2 * va2
            b[i] = ddlegs[i] - (ex * (k0 + u0) + ey * (k1 + u1) + ez * (k2 + u2)) - (vv - qd * qd) / q
        _solve3(J, b, ddx)
    return it


@nb.njit(**_JIT)
def _fk_many(th, Q, DQ, DDQ, x0, X, DX, DDX, tol, max_iter, rates, info):
    J = np.empty((3, 3))
    work = np.empty(16)
    x = x0.copy()
    dx = np.zeros(3)
    ddx = np.zeros(3)
    for n in range(Q.shape[0]):
        status = _fk(th, Q[n], DQ[n], DDQ[n], x, dx, ddx, J, work, tol, max_iter, rates)
        if status < 0:
            info[0] = n
            info[1] = status
            return
        X[n, 0], X[n, 1], X[n, 2] = x[0], x[1], x[2]
        if rates >= 1:
            DX[n, 0], DX[n, 1], DX[n, 2] = dx[0], dx[1], dx[2]
        if rates >= 2:
            DDX[n, 0], DDX[n, 1], DDX[n, 2] = ddx[0], ddx[1], ddx[2]
    info[0] = -1
    info[1] = 0


@nb.njit(**_JIT)
def _task_acc(th, x, dx, f, J, work, out):
    """``ddx`` with ``A ddx + b = f``: ``b = f(x, dx, 0)``, ``A e_j = f(x, 0, e_j) - f(x, 0, 0)``.

    Uses ``work[0:24]``; returns ``det A``."""
    tau, b, base, A = work[0:3], work[3:6], work[6:9], work[9:18]
    col = work[18:21]
    _forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], 0.0, 0.0, 0.0, J, tau, b)
    _forces(th, x[0], x[1], x[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, J, tau, base)
    for j in range(3):
        _forces(th, x[0], x[1], x[2], 0.0, 0.0, 0.0, 1.0 if j == 0 else 0.0, 1.0 if j == 1 else 0.0,
                1.0 if j == 2 else 0.0, J, tau, col)
        for i in range(3):
            A[3 * i + j] = col[i] - base[i]
    return _solve(A[0], A[1], A[2], A[3], A[4], A[5], A[6], A[7], A[8],
                  f[0] - b[0], f[1] - b[1], f[2] - b[2], out)


@nb.njit(**_JIT)
def _rk4(th, x, dx, f, dt, J, work, xo, dxo):
    """Classical RK4 for ``(x, dx)`` under constant ``f``; uses ``work[0:48]``; returns the
    smallest ``|det A|`` met (0 flags a singular mass matrix)."""
    w = work[0:24]
    k1, k2, k3, k4 = work[24:27], work[27:30], work[30:33], work[33:36]
    xt, v2, v3, v4 = work[36:39], work[39:42], work[42:45], work[45:48]
    worst = abs(_task_acc(th, x, dx, f, J, w, k1))
    for i in range(3):
        xt[i] = x[i] + 0.5 * dt * dx[i]
        v2[i] = dx[i] + 0.5 * dt * k1[i]
    worst = min(worst, abs(_task_acc(th, xt, v2, f, J, w, k2)))
    for i in range(3):
        xt[i] = x[i] + 0.5 * dt * v2[i]
        v3[i] = dx[i] + 0.5 * dt * k2[i]
    worst = min(worst, abs(_task_acc(th, xt, v3, f, J, w, k3)))
    for i in range(3):
        xt[i] = x[i] + dt * v3[i]
        v4[i] = dx[i] + dt * k3[i]
    worst = min(worst, abs(_task_acc(th, xt, v4, f, J, w, k4)))
    for i in range(3):
        xo[i] = x[i] + dt / 6.0 * (dx[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        dxo[i] = dx[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return worst


@nb.njit(**_JIT)
def _tree(th, x, dx, ddx, q, v, a, order):
    """Tree joint values (h, phi, psi, then alpha, beta, q of each leg) and their rates."""
    h, phi, psi = x[0], x[1], x[2]
    cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
    r00, r01, r02 = cp, 0.0, sp
    r10, r11, r12 = sf * sp, cf, -sf * cp
    r20, r21, r22 = -cf * sp, sf, cf * cp
    w0, w1, w2 = dx[1], dx[2] * cf, dx[2] * sf
    dw0 = ddx[1]
    dw1 = ddx[2] * cf - dx[2] * dx[1] * sf
    dw2 = ddx[2] * sf + dx[2] * dx[1] * cf
    for j in range(3):
        q[order[j]], v[order[j]], a[order[j]] = x[j], dx[j], ddx[j]
    for i in range(3):
        p0, p1, p2 = th[_MR + 3 * i], th[_MR + 3 * i + 1], th[_MR + 3 * i + 2]
        rho0 = r00 * p0 + r01 * p1 + r02 * p2
        rho1 = r10 * p0 + r11 * p1 + r12 * p2
        rho2 = r20 * p0 + r21 * p1 + r22 * p2
        d0 = rho0 - th[_U + 3 * i]
        d1 = rho1 - th[_U + 3 * i + 1]
        d2 = h + rho2 - th[_U + 3 * i + 2]
        ql = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        ex, ey, ez = d0 / ql, d1 / ql, d2 / ql
        t0, t1, t2 = _cross(w0, w1, w2, rho0, rho1, rho2)
        va0, va1, va2 = t0, t1, dx[0] + t2
        u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
        k0, k1, k2 = _cross(dw0, dw1, dw2, rho0, rho1, rho2)
        aa0, aa1, aa2 = k0 + u0, k1 + u1, ddx[0] + k2 + u2
        sb = np.sqrt(ex * ex + ey * ey)
        cb = ez
        ca, sa = ex / sb, ey / sb
        ua0, ua1 = -sa, ca
        ub0, ub1, ub2 = ca * cb, sa * cb, -sb
        qd = ex * va0 + ey * va1 + ez * va2
        bd = (ub0 * va0 + ub1 * va1 + ub2 * va2) / ql
        ad = (ua0 * va0 + ua1 * va1) / (ql * sb)
        oL0, oL1, oL2 = bd * ua0, bd * ua1, ad
        de0 = ad * sb * ua0 + bd * ub0
        de1 = ad * sb * ua1 + bd * ub1
        de2 = bd * ub2
        z0, z1 = -ad * bd * ca, -ad * bd * sa
        y0, y1, y2 = _cross(z0, z1, 0.0, ex, ey, ez)
        c0, c1, c2 = _cross(oL0, oL1, oL2, de0, de1, de2)
        rr0 = aa0 - 2.0 * qd * de0 - ql * (y0 + c0)
        rr1 = aa1 - 2.0 * qd * de1 - ql * (y1 + c1)
        rr2 = aa2 - 2.0 * qd * de2 - ql * (y2 + c2)
        ia, ib, iq = order[3 + 3 * i], order[4 + 3 * i], order[5 + 3 * i]
        q[ia], q[ib], q[iq] = np.arctan2(ey, ex), np.arccos(min(1.0, max(-1.0, ez))), ql
        v[ia], v[ib], v[iq] = ad, bd, qd
        a[ia] = (ua0 * rr0 + ua1 * rr1) / (ql * sb)
        a[ib] = (ub0 * rr0 + ub1 * rr1 + ub2 * rr2) / ql
        a[iq] = ex * rr0 + ey * rr1 + ez * rr2


@nb.njit(**_JIT)
def _project(th, x, tau, order, J, work, out):
    """Leg forces from tree joint forces: ``f = J_x^-T N_tree^T tau`` (``N_tree = d(tree)/dx``).

    Leg ``i``'s joint forces ``(tau_alpha, tau_beta, tau_q)`` act on the platform as
    ``K^-T tau`` at ``A_i`` (the same map as the Newton-Euler leg share in
    :func:`_forces`); returns ``det J_x``."""
    h, phi, psi = x[0], x[1], x[2]
    cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
    r00, r01, r02 = cp, 0.0, sp
    r10, r11, r12 = sf * sp, cf, -sf * cp
    r20, r21, r22 = -cf * sp, sf, cf * cp
    t = work[0:3]
    t[0], t[1], t[2] = tau[order[0]], tau[order[1]], tau[order[2]]
    for i in range(3):
        p0, p1, p2 = th[_MR + 3 * i], th[_MR + 3 * i + 1], th[_MR + 3 * i + 2]
        rho0 = r00 * p0 + r01 * p1 + r02 * p2
        rho1 = r10 * p0 + r11 * p1 + r12 * p2
        rho2 = r20 * p0 + r21 * p1 + r22 * p2
        d0 = rho0 - th[_U + 3 * i]
        d1 = rho1 - th[_U + 3 * i + 1]
        d2 = h + rho2 - th[_U + 3 * i + 2]
        q = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        ex, ey, ez = d0 / q, d1 / q, d2 / q
        ga1, ga2 = -rho2, rho1
        gb0, gb1, gb2 = cf * rho2 - sf * rho1, sf * rho0, -cf * rho0
        J[i, 0] = ez
        J[i, 1] = ey * ga1 + ez * ga2
        J[i, 2] = ex * gb0 + ey * gb1 + ez * gb2
        sb = np.sqrt(ex * ex + ey * ey)
        ca, sa = ex / sb, ey / sb
        ca_ = tau[order[3 + 3 * i]] / (q * sb)
        cb_ = tau[order[4 + 3 * i]] / q
        tq = tau[order[5 + 3 * i]]
        FA0 = -ca_ * sa + cb_ * ca * ez + tq * ex
        FA1 = ca_ * ca + cb_ * sa * ez + tq * ey
        FA2 = -cb_ * sb + tq * ez
        t[0] += FA2
        t[1] += FA1 * ga1 + FA2 * ga2
        t[2] += FA0 * gb0 + FA1 * gb1 + FA2 * gb2
    return _solve3t(J, t, out)


# ---------------------------------------------------------------------------
# Python API
# ---------------------------------------------------------------------------
_S3 = (3,)


def _shape_error(**arrays) -> ValueError:
    parts = [f"{k} is a {type(v).__name__}, not a numpy array" if not isinstance(v, np.ndarray)
             else f"{k} has shape {v.shape}" for k, v in arrays.items()
             if not isinstance(v, np.ndarray) or v.shape != _S3]
    return ValueError("expected float64 arrays of shape (3,): " + ", ".join(parts))


def _three(*arrays) -> bool:
    """Cheap guard of the single-sample calls: every argument an array of shape (3,)."""
    try:
        for a in arrays:
            if a.shape != _S3:
                return False
    except AttributeError:
        return False
    return True


def _vec3(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {a.shape}")
    return a


def leg_forces(model: Model, data: Data, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> np.ndarray:
    """Leg forces ``f`` (3,) at one sample, eq. (34) body by body; result in ``data.f``.

    ``x, dx, ddx``: float64 arrays (3,) of ``(h, phi, psi)`` and rates. Nothing is
    allocated; shapes are the caller's promise (use :func:`leg_forces_batch` for
    allocated; the arrays' shapes are checked (a few tenths of a microsecond; use
    :func:`leg_forces_batch` for lists and batches). Also leaves the task Jacobian ``dq/dx`` in ``data.J``.
    """
    if not _three(x, dx, ddx):
        raise _shape_error(x=x, dx=dx, ddx=ddx)
    det = _forces_one(model.theta, x, dx, ddx, data.J, data._work, data.f)
    if not abs(det) > 1e-12:
        raise SingularityError(f"task Jacobian is singular at x = {np.asarray(x).tolist()}")
    return data.f


def leg_forces_batch(model: Model, x: np.ndarray, dx: np.ndarray | None = None,
                     ddx: np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
    """Leg forces (N, 3) for N samples ``x, dx, ddx`` (N, 3); ``dx, ddx`` default to zero."""
    X = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=np.float64)))
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"x must have shape (N, 3), got {np.shape(x)}")
    DX = np.zeros_like(X) if dx is None else np.ascontiguousarray(np.asarray(dx, np.float64).reshape(X.shape))
    DDX = (np.zeros_like(X) if ddx is None
           else np.ascontiguousarray(np.asarray(ddx, np.float64).reshape(X.shape)))
    if out is None:
        out = np.empty_like(X)
    elif out.shape != X.shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float64 array of shape {X.shape}")
    bad = _forces_many(model.theta, X, DX, DDX, out)
    if bad >= 0:
        raise SingularityError(f"task Jacobian is singular at sample {bad} (x = {X[bad].tolist()})")
    return out


def _raise_fk(status: int, legs, where: str = "") -> None:
    if status == -1:
        raise NotConvergedError(f"forward kinematics did not converge{where} for legs "
                                f"{np.asarray(legs).tolist()} from the warm start")
    raise SingularityError(f"task Jacobian singular{where} for legs {np.asarray(legs).tolist()}")


def forward_kinematics_sample(model: Model, data: Data, q: np.ndarray, dq: np.ndarray | None = None,
                              ddq: np.ndarray | None = None, tol: float = 1e-12,
                              max_iter: int = 30) -> np.ndarray:
    """Pose ``x`` (3,) from leg lengths ``q`` (3,), warm-started from ``data.x``.

    The first call (``data.valid`` false) solves from a cold start with
    :func:`motionbase.kinematics.forward_kinematics` (multi-start, ambiguity check);
    later calls follow the branch by Newton's method from the previous pose. Rates
    ``dq, ddq`` give ``data.dx, data.ddx``. Raises ``NotConvergedError`` or
    ``SingularityError`` instead of returning a wrong pose; then ``data.valid`` is false.
    """
    if not _three(q, *(a for a in (dq, ddq) if a is not None)):
        raise _shape_error(q=q, **{k: v for k, v in (("dq", dq), ("ddq", ddq)) if v is not None})
    if not data.valid:
        data.x[:] = forward_kinematics(model.params, np.asarray(q, float)).x[0]
        data.valid = True
    rates = 0 if dq is None else (1 if ddq is None else 2)
    zero = data._zero
    status = _fk(model.theta, q, zero if dq is None else dq, zero if ddq is None else ddq,
                 data.x, data.dx, data.ddx, data.J, data._work, tol, max_iter, rates)
    if status < 0:
        data.valid = False
        _raise_fk(status, q)
    data.iterations = status
    return data.x


def forward_kinematics_batch(model: Model, q: np.ndarray, dq: np.ndarray | None = None,
                             ddq: np.ndarray | None = None, x0: np.ndarray | None = None,
                             tol: float = 1e-12, max_iter: int = 30):
    """Poses (N, 3) (and rates, when ``dq``/``ddq`` are given) along a sequence of leg lengths.

    Sample ``n`` starts from sample ``n - 1``'s pose; sample 0 from ``x0`` or, without
    it, a cold multi-start solve. Returns ``x`` or ``(x, dx)`` or ``(x, dx, ddx)``.
    """
    Q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, np.float64)))
    if Q.ndim != 2 or Q.shape[1] != 3:
        raise ValueError(f"q must have shape (N, 3), got {np.shape(q)}")
    rates = 0 if dq is None else (1 if ddq is None else 2)
    DQ = np.zeros_like(Q) if dq is None else np.ascontiguousarray(np.asarray(dq, np.float64).reshape(Q.shape))
    DDQ = (np.zeros_like(Q) if ddq is None
           else np.ascontiguousarray(np.asarray(ddq, np.float64).reshape(Q.shape)))
    start = (forward_kinematics(model.params, Q[0]).x[0] if x0 is None
             else _vec3(x0, "x0").astype(np.float64))
    X, DX, DDX = np.empty_like(Q), np.empty_like(Q), np.empty_like(Q)
    info = np.zeros(2, dtype=np.int64)
    _fk_many(model.theta, Q, DQ, DDQ, start, X, DX, DDX, tol, max_iter, rates, info)
    if info[0] >= 0:
        _raise_fk(int(info[1]), Q[info[0]], f" at sample {info[0]}")
    return X if rates == 0 else ((X, DX) if rates == 1 else (X, DX, DDX))


def task_acceleration(model: Model, data: Data, x: np.ndarray, dx: np.ndarray, f: np.ndarray
                      ) -> np.ndarray:
    """Forward dynamics: ``ddx`` (3,) under leg forces ``f`` (3,), in ``data.ddx``."""
    if not _three(x, dx, f):
        raise _shape_error(x=x, dx=dx, f=f)
    det = _task_acc(model.theta, x, dx, f, data.J, data._work, data.ddx)
    if not abs(det) > 0:
        raise SingularityError(f"mass matrix singular at x = {np.asarray(x).tolist()}")
    return data.ddx


def rk4_step(model: Model, data: Data, x: np.ndarray, dx: np.ndarray, f: np.ndarray, dt: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of the task dynamics under constant leg forces ``f``.

    Returns ``(x, dx)`` after ``dt``, written to ``data.x, data.dx``.
    """
    if not _three(x, dx, f):
        raise _shape_error(x=x, dx=dx, f=f)
    if not _rk4(model.theta, x, dx, f, float(dt), data.J, data._work, data.x, data.dx) > 0:
        raise SingularityError(f"mass matrix singular near x = {np.asarray(x).tolist()}")
    data.valid = False  # data.x is a dynamics state now, not an FK warm start
    return data.x, data.dx


def forces_from_tree(model: Model, data: Data, x: np.ndarray, tau: np.ndarray, order: np.ndarray
                     ) -> np.ndarray:
    """Leg forces (3,) from the joint forces ``tau`` a tree inverse dynamics (e.g. ``pin.rnea``)
    needs along a motion the loops allow: ``f = J_x^-T N_tree^T tau`` (eq. 34 with the tree's
    ``N``; the constraint forces drop out because ``N_tree`` spans the closed-chain
    motions). ``order`` as in :func:`tree_state`; result in ``data.f``."""
    if not _three(x) or np.shape(tau) != (12,):
        raise ValueError(f"need x of shape (3,) and tau of shape (12,), got {np.shape(x)}, {np.shape(tau)}")
    det = _project(model.theta, x, tau, order, data.J, data._work, data.f)
    if not abs(det) > 1e-12:
        raise SingularityError(f"task Jacobian is singular at x = {np.asarray(x).tolist()}")
    return data.f


def tree_state(model: Model, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, order: np.ndarray,
               q: np.ndarray, v: np.ndarray, a: np.ndarray) -> None:
    """Fill tree joint vectors ``q, v, a`` in place from the platform motion (closed-form IK).

    ``order`` (12,) int64: indices of ``h, phi, psi`` and of ``alpha_i, beta_i, q_i``
    (legs 1-3) in the tree vectors (the URDF tree of :mod:`motionbase.urdf`).
    """
    if not _three(x, dx, ddx) or not all(np.shape(z) == (12,) for z in (q, v, a, order)):
        raise ValueError("need x, dx, ddx of shape (3,) and q, v, a, order of shape (12,)")
    _tree(model.theta, x, dx, ddx, q, v, a, order)
