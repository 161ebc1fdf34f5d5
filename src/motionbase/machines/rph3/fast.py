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

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from ...params import Parameters
from ..ups import _JIT, _apply, _cross, _leg_joint_rates, _leg_tip_force, _sincos, _sym_moment, _tip_force
from .kinematics import NotConvergedError, SingularityError, forward_kinematics, legs_text, pose_text

__all__ = [
    "Model",
    "Data",
    "build_model",
    "leg_forces",
    "leg_forces_batch",
    "forces_soa",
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
def _rotation(phi, psi):
    """``R = Rx(phi) Ry(psi)`` (eq. 47), row by row as a 9-tuple."""
    cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
    return cp, 0.0, sp, sf * sp, cf, -sf * cp, -cf * sp, sf, cf * cp



@nb.njit(**_JIT, inline="always")
def _apply_t(R, v0, v1, v2):
    return (R[0] * v0 + R[3] * v1 + R[6] * v2, R[1] * v0 + R[4] * v1 + R[7] * v2,
            R[2] * v0 + R[5] * v1 + R[8] * v2)


@nb.njit(**_JIT)
def _leg_axis(th, i, h, R):
    """``rho_i = R Mr_i``, the leg length ``q_i = |p + rho_i - a_i|`` and unit axis ``e_i``
    (eq. 1-2)."""
    rho0, rho1, rho2 = _apply(R, th[_MR + 3 * i], th[_MR + 3 * i + 1], th[_MR + 3 * i + 2])
    d0 = rho0 - th[_U + 3 * i]
    d1 = rho1 - th[_U + 3 * i + 1]
    d2 = h + rho2 - th[_U + 3 * i + 2]
    q = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    return rho0, rho1, rho2, q, d0 / q, d1 / q, d2 / q


@nb.njit(**_JIT)
def _jacobian_row(J, i, R, rho0, rho1, rho2, ex, ey, ez):
    """Row ``i`` of the task Jacobian, ``J_i = e_i^T G_i`` with ``G_i = dA_i/dx = [Z0, X0 x rho,
    y' x rho]``, ``y' = [0, cf, sf]``; returns columns 2 and 3 of ``G_i``."""
    cf, sf = R[4], R[7]
    ga0, ga1, ga2 = 0.0, -rho2, rho1
    gb0, gb1, gb2 = cf * rho2 - sf * rho1, sf * rho0, -cf * rho0
    J[i, 0] = ez
    J[i, 1] = ex * ga0 + ey * ga1 + ez * ga2
    J[i, 2] = ex * gb0 + ey * gb1 + ez * gb2
    return ga0, ga1, ga2, gb0, gb1, gb2


@nb.njit(**_JIT, inline="always")
def _platform_rates(R, dx1, dx2, ddx1, ddx2):
    """Platform angular velocity and acceleration in ``X0Y0Z0``: ``omega = dphi X0 + dpsi y'``."""
    cf, sf = R[4], R[7]
    return (dx1, dx2 * cf, dx2 * sf,
            ddx1, ddx2 * cf - dx2 * dx1 * sf, ddx2 * sf + dx2 * dx1 * cf)




@nb.njit(**_JIT, inline="always")
def _tip_motion(R, rho0, rho1, rho2, dh, ddh, w0, w1, w2, dw0, dw1, dw2):
    """Velocity and acceleration of ``A_i = p + rho_i``: ``v_M + w x rho``,
    ``a_M + dw x rho + w x (w x rho)``."""
    t0, t1, t2 = _cross(w0, w1, w2, rho0, rho1, rho2)
    u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
    k0, k1, k2 = _cross(dw0, dw1, dw2, rho0, rho1, rho2)
    return t0, t1, dh + t2, k0 + u0, k1 + u1, ddh + k2 + u2








@nb.njit(**_JIT)
def _unpack(th):
    """The model vector as scalar tuples for the per-sample code (no arrays inside sample loops,
    so that nothing needs reference counting and the loops vectorise)."""
    U = (th[_U], th[_U + 1], th[_U + 2], th[_U + 3], th[_U + 4], th[_U + 5], th[_U + 6], th[_U + 7],
         th[_U + 8])
    M = (th[_MR], th[_MR + 1], th[_MR + 2], th[_MR + 3], th[_MR + 4], th[_MR + 5], th[_MR + 6], th[_MR + 7],
         th[_MR + 8])
    Pp = (th[_MP], th[_RS], th[_RS + 1], th[_RS + 2], th[_IP], th[_IP + 1], th[_IP + 2], th[_IP + 4],
          th[_IP + 5], th[_IP + 8], th[_G], th[_G + 1], th[_G + 2])
    P = (th[_M1], th[_L1], th[_M2], th[_L2], th[_I12], th[_I12 + 1], th[_I12 + 2], th[_I12 + 4],
         th[_I12 + 5], th[_I12 + 8], th[_G], th[_G + 1], th[_G + 2])
    return U, M, Pp, P


@nb.njit(**_JIT, inline="always")
def _platform_share(R, cf, sf, W, ddh, Pp):
    """The platform's share of ``N_x^T w`` (module docstring)."""
    w0, w1, w2, dw0, dw1, dw2 = W
    m, rs0, rs1, rs2, i00, i01, i02, i11, i12, i22, g0, g1, g2 = Pp
    c0 = R[0] * rs0 + R[1] * rs1 + R[2] * rs2
    c1 = R[3] * rs0 + R[4] * rs1 + R[5] * rs2
    c2 = R[6] * rs0 + R[7] * rs1 + R[8] * rs2
    _, _, _, k0, k1, k2 = _tip_motion(R, c0, c1, c2, 0.0, ddh, w0, w1, w2, dw0, dw1, dw2)
    F0, F1, F2 = m * (k0 - g0), m * (k1 - g1), m * (k2 - g2)
    wl0, wl1, wl2 = _apply_t(R, w0, w1, w2)
    al0, al1, al2 = _apply_t(R, dw0, dw1, dw2)
    nl0, nl1, nl2 = _sym_moment((i00, i01, i02, i11, i12, i22), wl0, wl1, wl2, al0, al1, al2)
    n0, n1, n2 = _apply(R, nl0, nl1, nl2)
    e0, e1, e2 = _cross(c0, c1, c2, F0, F1, F2)
    return F2, n0 + e0, cf * (n1 + e1) + sf * (n2 + e2)


@nb.njit(**_JIT, inline="always")
def _leg_share(u0, u1, u2, r0, r1, r2, h, R, cf, sf, dh, ddh, W, P):
    """Row ``J_i`` of the task Jacobian and leg ``i``'s share of ``N_x^T w`` (module docstring):
    the links' wrenches give ``Q = (Z0 . N_a, u_alpha . N_a, F_upper . e)``, acting at ``A_i``
    as ``K^-T Q``; its share is ``G_i^T K^-T Q``."""
    w0, w1, w2, dw0, dw1, dw2 = W
    rho0 = R[0] * r0 + R[1] * r1 + R[2] * r2
    rho1 = R[3] * r0 + R[4] * r1 + R[5] * r2
    rho2 = R[6] * r0 + R[7] * r1 + R[8] * r2
    d0, d1, d2 = rho0 - u0, rho1 - u1, h + rho2 - u2
    q = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    ex, ey, ez = d0 / q, d1 / q, d2 / q
    ga0, ga1, ga2 = 0.0, -rho2, rho1
    gb0, gb1, gb2 = cf * rho2 - sf * rho1, sf * rho0, -cf * rho0
    j0 = ez
    j1 = ex * ga0 + ey * ga1 + ez * ga2
    j2 = ex * gb0 + ey * gb1 + ez * gb2
    va0, va1, va2, aa0, aa1, aa2 = _tip_motion(R, rho0, rho1, rho2, dh, ddh, w0, w1, w2, dw0, dw1, dw2)
    FA0, FA1, FA2 = _leg_tip_force(q, ex, ey, ez, va0, va1, va2, aa0, aa1, aa2, P)
    return j0, j1, j2, FA2, FA0 * ga0 + FA1 * ga1 + FA2 * ga2, FA0 * gb0 + FA1 * gb1 + FA2 * gb2


@nb.njit(**_JIT, inline="always")
def _sample(U, M, Pp, P, h, sf, cf, sp, cp, dh, dphi, dpsi, ddh, ddphi, ddpsi):
    """Leg forces at one sample, from the sines and cosines of roll and pitch: ``f = J_x^-T
    N_x^T w``; returns ``(f0, f1, f2, det J_x, J_x row by row)``."""
    R = (cp, 0.0, sp, sf * sp, cf, -sf * cp, -cf * sp, sf, cf * cp)
    W = _platform_rates(R, dphi, dpsi, ddphi, ddpsi)
    t0, t1, t2 = _platform_share(R, cf, sf, W, ddh, Pp)
    a00, a01, a02, p0, p1, p2 = _leg_share(U[0], U[1], U[2], M[0], M[1], M[2], h, R, cf, sf, dh, ddh, W, P)
    a10, a11, a12, q0, q1, q2 = _leg_share(U[3], U[4], U[5], M[3], M[4], M[5], h, R, cf, sf, dh, ddh, W, P)
    a20, a21, a22, r0, r1, r2 = _leg_share(U[6], U[7], U[8], M[6], M[7], M[8], h, R, cf, sf, dh, ddh, W, P)
    t0 += p0 + q0 + r0
    t1 += p1 + q1 + r1
    t2 += p2 + q2 + r2
    # solve J^T f = t (adjugate / determinant of the transpose)
    d00 = a11 * a22 - a21 * a12
    d01 = a21 * a02 - a01 * a22
    d02 = a01 * a12 - a11 * a02
    det = a00 * d00 + a10 * d01 + a20 * d02
    inv = 1.0 / det
    f0 = (d00 * t0 + (a20 * a12 - a10 * a22) * t1 + (a10 * a21 - a20 * a11) * t2) * inv
    f1 = (d01 * t0 + (a00 * a22 - a20 * a02) * t1 + (a20 * a01 - a00 * a21) * t2) * inv
    f2 = (d02 * t0 + (a10 * a02 - a00 * a12) * t1 + (a00 * a11 - a10 * a01) * t2) * inv
    return f0, f1, f2, det, (a00, a01, a02, a10, a11, a12, a20, a21, a22), (t0, t1, t2)


@nb.njit(**_JIT)
def _forces(th, h, phi, psi, dh, dphi, dpsi, ddh, ddphi, ddpsi, J, tau, out):
    """Leg forces ``out`` (3,) at one sample; fills the task Jacobian ``J`` and ``tau = N_x^T w``;
    returns det J."""
    U, M, Pp, P = _unpack(th)
    f0, f1, f2, det, Jr, t = _sample(U, M, Pp, P, h, math.sin(phi), math.cos(phi), math.sin(psi),
                                     math.cos(psi), dh, dphi, dpsi, ddh, ddphi, ddpsi)
    out[0], out[1], out[2] = f0, f1, f2
    J[0, 0], J[0, 1], J[0, 2], J[1, 0], J[1, 1], J[1, 2], J[2, 0], J[2, 1], J[2, 2] = Jr
    tau[0], tau[1], tau[2] = t
    return det


@nb.njit(**_JIT)
def _forces_one(th, x, dx, ddx, J, work, out):
    return _forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], ddx[0], ddx[1], ddx[2], J, work, out)


@nb.njit(**_JIT)
def _forces_soa(th, IN, OUT):
    """Leg forces of N samples in structure-of-arrays layout: ``IN`` (9, N) rows ``h, phi, psi``,
    their rates and accelerations; ``OUT`` (4, N) rows ``f1, f2, f3, det J_x``. One loop over
    samples of scalar code (the sines and cosines included), which LLVM vectorises (8 samples
    per AVX-512 register; one input and one output array, so one run-time overlap check)."""
    U, M, Pp, P = _unpack(th)
    for k in range(IN.shape[1]):
        sf, cf = _sincos(IN[1, k])
        sp, cp = _sincos(IN[2, k])
        f0, f1, f2, det, _, _ = _sample(U, M, Pp, P, IN[0, k], sf, cf, sp, cp, IN[3, k], IN[4, k], IN[5, k],
                                        IN[6, k], IN[7, k], IN[8, k])
        OUT[0, k], OUT[1, k], OUT[2, k], OUT[3, k] = f0, f1, f2, det


@nb.njit(**_JIT)
def _forces_many(th, X, DX, DDX, out):
    """Leg forces (N, 3) of samples (N, 3) one by one (libm trigonometry); returns the first
    singular sample or -1."""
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
    R = _rotation(phi, psi)
    for i in range(3):
        rho0, rho1, rho2, q, ex, ey, ez = _leg_axis(th, i, h, R)
        _jacobian_row(J, i, R, rho0, rho1, rho2, ex, ey, ez)
        r[i] = q - legs[i]


@nb.njit(**_JIT)
def _legs(th, x, dx, q, dq, bias, J):
    """Leg lengths, rates ``dq = J_x dx`` and ``bias = ddq`` at ``ddx = 0`` (eq. 9-11); ``J`` = J_x."""
    R = _rotation(x[1], x[2])
    w0, w1, w2, dw0, dw1, dw2 = _platform_rates(R, dx[1], dx[2], 0.0, 0.0)
    for i in range(3):
        rho0, rho1, rho2, qi, ex, ey, ez = _leg_axis(th, i, x[0], R)
        _jacobian_row(J, i, R, rho0, rho1, rho2, ex, ey, ez)
        va0, va1, va2, a0, a1, a2 = _tip_motion(R, rho0, rho1, rho2, dx[0], 0.0, w0, w1, w2, dw0, dw1, dw2)
        qd = ex * va0 + ey * va1 + ez * va2
        q[i], dq[i] = qi, qd
        bias[i] = ex * a0 + ey * a1 + ez * a2 + (va0 * va0 + va1 * va1 + va2 * va2 - qd * qd) / qi


@nb.njit(**_JIT)
def _affine(th, x, dx, f0, A, Jw, tau, col):
    """``f = A ddx + f0``: ``f0 = f(x, dx, 0)``, ``A e_j = f(x, dx, e_j) - f0``."""
    _forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], 0.0, 0.0, 0.0, Jw, tau, f0)
    for j in range(3):
        _forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], 1.0 if j == 0 else 0.0, 1.0 if j == 1 else 0.0,
                1.0 if j == 2 else 0.0, Jw, tau, col)
        for i in range(3):
            A[i, j] = col[i] - f0[i]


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
        # ddq_i = e_i . a_A + (|v_A|^2 - dq_i^2) / q_i, a_A = G_i ddx + a_A0 (ddx = 0 part)
        R = _rotation(x[1], x[2])
        w0, w1, w2, dw0, dw1, dw2 = _platform_rates(R, dx[1], dx[2], 0.0, 0.0)
        b = work[6:9]
        for i in range(3):
            rho0, rho1, rho2, q, ex, ey, ez = _leg_axis(th, i, x[0], R)
            va0, va1, va2, a0, a1, a2 = _tip_motion(R, rho0, rho1, rho2, dx[0], 0.0,
                                                    w0, w1, w2, dw0, dw1, dw2)
            qd = ex * va0 + ey * va1 + ez * va2
            vv = va0 * va0 + va1 * va1 + va2 * va2
            b[i] = ddlegs[i] - (ex * a0 + ey * a1 + ez * a2) - (vv - qd * qd) / q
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
    R = _rotation(x[1], x[2])
    w0, w1, w2, dw0, dw1, dw2 = _platform_rates(R, dx[1], dx[2], ddx[1], ddx[2])
    for j in range(3):
        q[order[j]], v[order[j]], a[order[j]] = x[j], dx[j], ddx[j]
    for i in range(3):
        rho0, rho1, rho2, ql, ex, ey, ez = _leg_axis(th, i, x[0], R)
        va0, va1, va2, aa0, aa1, aa2 = _tip_motion(R, rho0, rho1, rho2, dx[0], ddx[0],
                                                   w0, w1, w2, dw0, dw1, dw2)
        rates = _leg_joint_rates(ql, ex, ey, ez, va0, va1, va2, aa0, aa1, aa2)
        ia, ib, iq = order[3 + 3 * i], order[4 + 3 * i], order[5 + 3 * i]
        q[ia], q[ib], q[iq] = np.arctan2(ey, ex), np.arccos(min(1.0, max(-1.0, ez))), ql
        v[ia], v[ib], v[iq] = rates[6], rates[7], rates[8]
        a[ia], a[ib], a[iq] = rates[17], rates[18], rates[19]


@nb.njit(**_JIT)
def _project(th, x, tau, order, J, work, out):
    """Leg forces from tree joint forces: ``f = J_x^-T N_tree^T tau`` (``N_tree = d(tree)/dx``).

    Leg ``i``'s joint forces ``(tau_alpha, tau_beta, tau_q)`` act on the platform as
    ``K^-T tau`` at ``A_i`` (the same map as the Newton-Euler leg share in
    :func:`_forces`); returns ``det J_x``."""
    R = _rotation(x[1], x[2])
    t = work[0:3]
    t[0], t[1], t[2] = tau[order[0]], tau[order[1]], tau[order[2]]
    for i in range(3):
        rho0, rho1, rho2, q, ex, ey, ez = _leg_axis(th, i, x[0], R)
        ga0, ga1, ga2, gb0, gb1, gb2 = _jacobian_row(J, i, R, rho0, rho1, rho2, ex, ey, ez)
        sb = np.sqrt(ex * ex + ey * ey)
        FA0, FA1, FA2 = _tip_force(ex, ey, ez, q, sb, ex / sb, ey / sb, tau[order[3 + 3 * i]],
                                   tau[order[4 + 3 * i]], tau[order[5 + 3 * i]])
        t[0] += FA2
        t[1] += FA0 * ga0 + FA1 * ga1 + FA2 * ga2
        t[2] += FA0 * gb0 + FA1 * gb1 + FA2 * gb2
    return _solve3t(J, t, out)


# ---------------------------------------------------------------------------
# Python API
# ---------------------------------------------------------------------------
_S3, _S12 = (3,), (12,)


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
    allocated; the arrays' shapes are checked (a few tenths of a microsecond; use
    :func:`leg_forces_batch` for lists and batches). Also leaves the task Jacobian ``dq/dx``
    in ``data.J``. The compiled kernel releases the GIL: threads with a ``Data`` each run
    in parallel.
    """
    if not _three(x, dx, ddx):
        raise _shape_error(x=x, dx=dx, ddx=ddx)
    det = _forces_one(model.theta, x, dx, ddx, data.J, data._work, data.f)
    if not abs(det) > 1e-12:
        raise SingularityError(f"task Jacobian is singular at {pose_text(x)}")
    return data.f


def leg_forces_batch(model: Model, x: np.ndarray, dx: np.ndarray | None = None,
                     ddx: np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
    """Leg forces (N, 3) for N samples ``x, dx, ddx`` (N, 3); ``dx, ddx`` default to zero.

    The samples are laid out as structure of arrays and go through one vectorised loop
    (:func:`_forces_soa`, about 20 M samples per second on one AVX-512 core)."""
    X = np.atleast_2d(np.asarray(x, dtype=np.float64))
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"x must have shape (N, 3), got {np.shape(x)}")
    F, det = forces_soa(model, X, dx, ddx)
    bad = np.flatnonzero(~(np.abs(det) > 1e-12))
    if bad.size:
        raise SingularityError(f"task Jacobian is singular at sample {bad[0]} ({pose_text(X[bad[0]])})")
    if out is None:
        return np.ascontiguousarray(F.T)
    if out.shape != X.shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float64 array of shape {X.shape}")
    out[:] = F.T
    return out


def forces_soa(model: Model, x: np.ndarray, dx: np.ndarray | None = None, ddx: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Leg forces (3, N) and ``det J_x`` (N,) of samples (N, 3), without checks for singular
    samples (their forces are not finite or meaningless): for sweeps and limit checks."""
    X = np.atleast_2d(np.asarray(x, dtype=np.float64))
    n = X.shape[0]
    IN = np.zeros((9, n))
    IN[0:3] = X.T
    if dx is not None:
        IN[3:6] = np.asarray(dx, np.float64).reshape(n, 3).T
    if ddx is not None:
        IN[6:9] = np.asarray(ddx, np.float64).reshape(n, 3).T
    if n and np.abs(IN[1:3]).max() > 1e4:  # beyond the plain-arithmetic sine's range: libm, per sample
        from .kinematics import task_jacobian

        out = np.empty((n, 3))
        _forces_many(model.theta, np.ascontiguousarray(IN[0:3].T), np.ascontiguousarray(IN[3:6].T),
                     np.ascontiguousarray(IN[6:9].T), out)
        return np.ascontiguousarray(out.T), np.linalg.det(task_jacobian(model.params, X))
    OUT = np.empty((4, n))
    _forces_soa(model.theta, IN, OUT)
    return OUT[:3], OUT[3]


def _raise_fk(status: int, legs, where: str = "") -> None:
    if status == -1:
        raise NotConvergedError(f"forward kinematics did not converge{where} for the legs "
                                f"{legs_text(legs)} from the warm start")
    raise SingularityError(f"task Jacobian is singular{where} for legs {legs_text(legs)}")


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
                             tol: float = 1e-12, max_iter: int = 30
                             ) -> np.ndarray | tuple[np.ndarray, ...]:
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
        raise SingularityError(f"mass matrix singular at {pose_text(x)}")
    return data.ddx


def rk4_step(model: Model, data: Data, x: np.ndarray, dx: np.ndarray, f: np.ndarray, dt: float
             ) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of the task dynamics under constant leg forces ``f``.

    Returns ``(x, dx)`` after ``dt``, written to ``data.x, data.dx``.
    """
    if not _three(x, dx, f):
        raise _shape_error(x=x, dx=dx, f=f)
    if not _rk4(model.theta, x, dx, f, float(dt), data.J, data._work, data.x, data.dx) > 0:
        raise SingularityError(f"mass matrix singular near {pose_text(x)}")
    data.valid = False  # data.x is a dynamics state now, not an FK warm start
    return data.x, data.dx


def forces_from_tree(model: Model, data: Data, x: np.ndarray, tau: np.ndarray, order: np.ndarray
                     ) -> np.ndarray:
    """Leg forces (3,) from the joint forces ``tau`` a tree inverse dynamics (e.g. ``pin.rnea``)
    needs along a motion the loops allow: ``f = J_x^-T N_tree^T tau`` (eq. 34 with the tree's
    ``N``; the constraint forces drop out because ``N_tree`` spans the closed-chain
    motions). ``order`` as in :func:`tree_state`; result in ``data.f``."""
    if not _three(x) or getattr(tau, "shape", None) != _S12:
        raise ValueError(f"need x of shape (3,) and tau of shape (12,), got {np.shape(x)}, {np.shape(tau)}")
    det = _project(model.theta, x, tau, order, data.J, data._work, data.f)
    if not abs(det) > 1e-12:
        raise SingularityError(f"task Jacobian is singular at {pose_text(x)}")
    return data.f


def tree_state(model: Model, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, order: np.ndarray,
               q: np.ndarray, v: np.ndarray, a: np.ndarray) -> None:
    """Fill tree joint vectors ``q, v, a`` in place from the platform motion (closed-form IK).

    ``order`` (12,) int64: indices of ``h, phi, psi`` and of ``alpha_i, beta_i, q_i``
    (legs 1-3) in the tree vectors (the URDF tree of :mod:`motionbase.urdf`).
    """
    if not (_three(x, dx, ddx) and getattr(q, "shape", None) == _S12 and getattr(v, "shape", None) == _S12
            and getattr(a, "shape", None) == _S12 and getattr(order, "shape", None) == _S12):
        raise ValueError("need x, dx, ddx of shape (3,) and q, v, a, order of shape (12,)")
    _tree(model.theta, x, dx, ddx, q, v, a, order)
