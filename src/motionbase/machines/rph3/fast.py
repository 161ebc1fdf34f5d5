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

Checks (``check=True``, the default of every function): NaN or infinite inputs raise
:class:`~motionbase.errors.InputError` naming the argument and the coordinate; the leg forces
(:func:`leg_forces`, :func:`leg_forces_batch`, :func:`forces_from_tree`) are refused with
:class:`~motionbase.errors.OutsideWorkspaceError` outside the heave range or the attitude range
and at singular poses (the test of
:func:`~motionbase.machines.rph3.kinematics.check_forces_workspace`). In the one-sample calls
the test runs inside the compiled kernel (a few scalar comparisons; the limits it needs are
packed in :attr:`Model.checks`); ``check=False`` skips it. The one-sample calls return a fresh
array, or write into ``out=`` when given (nothing allocated then): a result is never
overwritten by the next call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from ...errors import InputError, OutsideWorkspaceError, as_sample, as_samples, nonfinite_text
from ...params import Parameters
from ..ups import _JIT, _apply, _cross, _leg_joint_rates, _leg_tip_force, _sincos, _sym_moment, _tip_force
from .kinematics import (
    FORCES_SINGULAR_COND,
    HEAVE_TOLERANCE,
    LEG_COLUMNS,
    POSE_COLUMNS,
    NotConvergedError,
    SingularityError,
    branch_sign,
    check_forces_workspace,
    forward_kinematics,
    legs_text,
    pose_text,
)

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
# layout of the checks vector (Model.checks, the pose test of check_forces_workspace): heave range
# (with its tolerance), the neutral pose's sign of det J_x, the largest cond(J~), 1 / L and
# that cond times 3^(3/2) / 2 (the bound 2 T^(3/2) / (3^(3/2) |det J~|) must stay below it)
_CK_HLO, _CK_HHI, _CK_SIGN, _CK_COND, _CK_INVL, _CK_BOUND = range(6)
_NCK = 6


@dataclass(frozen=True, eq=False)
class Model:
    """The machine as a flat float vector for the compiled kernels (immutable).

    ``theta`` packs the base and platform points, the inertial parameters and
    gravity; ``params`` is kept for reference. ``checks`` packs the limits of the
    checked kernels' pose test (the heave range, the neutral pose's assembly branch,
    :data:`~motionbase.machines.rph3.kinematics.FORCES_SINGULAR_COND`), from ``params``
    unless given.
    """

    params: Parameters
    theta: np.ndarray
    checks: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.checks is None:
            object.__setattr__(self, "checks", _checks_of(self.params))
        # theta and the checks in one vector for the checked one-sample kernels (an eighth array
        # argument costs a numba call about 0.1 us, measured)
        thc = np.concatenate([np.asarray(self.theta, np.float64)[:_SIZE], self.checks])
        thc.flags.writeable = False
        object.__setattr__(self, "_thc", thc)

    def create_data(self) -> Data:
        """A fresh workspace for the single-sample functions."""
        return Data()


@dataclass(eq=False)
class Data:
    """Mutable workspace: scratch of the single-sample calls and the FK warm start.

    ``x, dx, ddx`` (3,) the last forward-kinematics solution (``x`` is also the next
    warm start; ``valid`` says whether it is one) or, after :func:`rk4_step`, its state;
    ``iterations`` Newton steps of the last FK call; ``J`` (3, 3) the task Jacobian
    ``dq/dx`` of the last call. The functions return their results as arrays of the
    caller's (fresh, or ``out=``), never these buffers; ``f`` is kept for old code and is
    no longer written.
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


def _checks_of(params: Parameters) -> np.ndarray:
    """The pose test's limits (``check_forces_workspace``'s, for the compiled kernels)."""
    ck = np.empty(_NCK)
    lo, hi = params.heave_range
    tol = HEAVE_TOLERANCE * (hi - lo)
    ck[_CK_HLO], ck[_CK_HHI] = lo - tol, hi + tol
    ck[_CK_SIGN] = branch_sign(params)
    ck[_CK_COND] = FORCES_SINGULAR_COND
    ck[_CK_INVL] = 1.0 / params.characteristic_length
    ck[_CK_BOUND] = FORCES_SINGULAR_COND * 3.0 ** 1.5 / 2.0
    ck.flags.writeable = False
    return ck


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
def _tree_partials(th, x, dx, order, q, v, Phi, dvdx, work):
    """The tree's coordinates ``q`` (12,) and rates ``v`` at pose ``x`` moving at ``dx``, ``Phi =
    dq_tree/dx`` and ``dv_tree/dx`` at fixed ``dx`` (12, 3) each, for the analytical derivatives
    (:mod:`motionbase.machines.derivatives`, *the compiled route*): from the ``2 n`` tree states of
    :func:`_tree` at ``w = dx +- s e_j``, ``ddx = 0`` (``v`` linear in ``w``, ``a`` quadratic: polarisation,
    exact but for rounding). ``work``: 4 x 12 + 6 floats. Returns whether every value is finite."""
    nt = q.shape[0]
    vp, ap, vm, am = work[0:nt], work[nt:2 * nt], work[2 * nt:3 * nt], work[3 * nt:4 * nt]
    w, z = work[4 * nt:4 * nt + 3], work[4 * nt + 3:4 * nt + 6]
    s = 1.0
    for j in range(3):
        s = max(s, abs(dx[j]))
        w[j], z[j] = dx[j], 0.0
    ok = True
    for j in range(3):
        w[j] = dx[j] + s
        _tree(th, x, w, z, q, vp, ap, order)
        w[j] = dx[j] - s
        _tree(th, x, w, z, q, vm, am, order)
        w[j] = dx[j]
        for i in range(nt):
            Phi[i, j] = (vp[i] - vm[i]) / (2.0 * s)
            dvdx[i, j] = (ap[i] - am[i]) / (4.0 * s)
            ok = ok and math.isfinite(Phi[i, j]) and math.isfinite(dvdx[i, j])
    _tree(th, x, dx, z, q, v, ap, order)
    return ok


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
# the checks, compiled (status codes: 0 fine; 1-5 the pose; 100 k + i a non-finite input)
# ---------------------------------------------------------------------------
_S_HEAVE, _S_ATTITUDE, _S_BRANCH, _S_COND, _S_SINGULAR = 1, 2, 3, 4, 5


@nb.njit(**_JIT)
def _sym_eig3(a00, a01, a02, a11, a12, a22):
    """Largest and middle eigenvalue of a symmetric 3x3 matrix (Smith 1961, trigonometric)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if p2 <= 0.0:
        return q, q
    p = math.sqrt(p2 / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02)
           + a02 * (a01 * a12 - b11 * a02)) / (p * p * p)
    r = min(1.0, max(-1.0, 0.5 * det))
    ang = math.acos(r) / 3.0
    e1 = q + 2.0 * p * math.cos(ang)
    e3 = q + 2.0 * p * math.cos(ang + 2.0 * math.pi / 3.0)
    return e1, 3.0 * q - e1 - e3


@nb.njit(**_JIT)
def _bad_input(a, code):
    """``code + i`` for the first non-finite ``a[i]``, else 0."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return code + i
    return 0


@nb.njit(**_JIT)
def _bad_inputs(a, b, c):
    """The first non-finite value of ``a``, ``b``, ``c`` as ``100 k + i`` (:func:`_bad_input`), else 0."""
    s = _bad_input(a, 100)
    if s == 0:
        s = _bad_input(b, 200)
    if s == 0:
        s = _bad_input(c, 300)
    return s


@nb.njit(**_JIT, inline="always")
def _pose_flags(ck, h, phi, psi, J, det):
    """The cheap part of the pose test, branch-free (it runs in the vectorised batch loop): 0, the
    first limit broken (heave, attitude, branch), or ``_S_COND`` where the bound
    ``cond(J~) <= 2 T^(3/2) / (3^(3/2) |det J~|)`` does not settle ``cond(J~) <= singular_cond``
    (then :func:`_cond_ok` decides). ``J`` is ``J_x`` row by row (a 9-tuple)."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = J
    il2 = ck[_CK_INVL] * ck[_CK_INVL]
    t = (a00 * a00 + a10 * a10 + a20 * a20
         + il2 * (a01 * a01 + a11 * a11 + a21 * a21 + a02 * a02 + a12 * a12 + a22 * a22))
    sign = ck[_CK_SIGN]
    code = 0 if t * math.sqrt(t) <= ck[_CK_BOUND] * abs(det) * il2 else _S_COND
    code = _S_BRANCH if not (det * sign > 0.0 if sign != 0.0 else abs(det) > 0.0) else code
    code = _S_ATTITUDE if not (abs(phi) < 0.5 * math.pi and abs(psi) < 0.5 * math.pi) else code
    return _S_HEAVE if not (ck[_CK_HLO] <= h <= ck[_CK_HHI]) else code


@nb.njit(**_JIT)
def _cond_ok(ck, J, det):
    """``cond_2(J~) <= FORCES_SINGULAR_COND`` exactly: the closed-form eigenvalues of ``J~^T J~``
    (``cond = e1 sqrt(e2) / |det J~|``, as :mod:`.margins`). ``J`` is ``J_x`` row by row."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = J
    il = ck[_CK_INVL]
    d0, d1, d2 = a01 * il, a11 * il, a21 * il
    g0, g1, g2 = a02 * il, a12 * il, a22 * il
    e1, e2 = _sym_eig3(a00 * a00 + a10 * a10 + a20 * a20, a00 * d0 + a10 * d1 + a20 * d2,
                       a00 * g0 + a10 * g1 + a20 * g2, d0 * d0 + d1 * d1 + d2 * d2,
                       d0 * g0 + d1 * g1 + d2 * g2, g0 * g0 + g1 * g1 + g2 * g2)
    return e2 > 0.0 and e1 * math.sqrt(e2) <= ck[_CK_COND] * abs(det) * il * il


@nb.njit(**_JIT)
def _result_status(thc, x, J, det, out):
    """The checked kernels' last word on a computed result: the pose test at ``x``
    (:func:`_pose_status`), then ``_S_SINGULAR`` for a vanishing ``det`` or a non-finite result."""
    s = _pose_status(thc[_SIZE:], x[0], x[1], x[2], J, det)
    if s != 0:
        return s
    if not (abs(det) > 1e-12 and math.isfinite(out[0] + out[1] + out[2])):
        return _S_SINGULAR
    return 0


@nb.njit(**_JIT)
def _pose_status(ck, h, phi, psi, J, det):
    """The pose test of ``check_forces_workspace`` at ``(h, phi, psi)`` from ``J = J_x`` (3, 3) and
    its determinant: 0, or the first limit broken (heave, attitude, branch, cond)."""
    Jr = (J[0, 0], J[0, 1], J[0, 2], J[1, 0], J[1, 1], J[1, 2], J[2, 0], J[2, 1], J[2, 2])
    s = _pose_flags(ck, h, phi, psi, Jr, det)
    if s == _S_COND and _cond_ok(ck, Jr, det):
        return 0
    return s


@nb.njit(**_JIT)
def _forces_checked(thc, x, dx, ddx, J, work, out):
    """:func:`_forces_one` behind the checks: the status (module section), 0 when ``out`` holds the
    forces. ``thc``: ``theta`` then ``checks`` (``Model._thc``)."""
    s = _bad_inputs(x, dx, ddx)
    if s != 0:
        return s
    det = _forces(thc, x[0], x[1], x[2], dx[0], dx[1], dx[2], ddx[0], ddx[1], ddx[2], J, work, out)
    return _result_status(thc, x, J, det, out)


@nb.njit(**_JIT)
def _task_acc_checked(th, x, dx, f, J, work, out):
    """:func:`_task_acc` behind the input checks: 0, ``_S_SINGULAR`` or ``100 k + i``."""
    s = _bad_inputs(x, dx, f)
    if s != 0:
        return s
    if not abs(_task_acc(th, x, dx, f, J, work, out)) > 0:
        return _S_SINGULAR
    return 0


@nb.njit(**_JIT)
def _rk4_checked(th, x, dx, f, dt, J, work, xo, dxo, xr, dxr):
    """:func:`_rk4` behind the input checks into ``xo, dxo`` and copies ``xr, dxr``: 0,
    ``_S_SINGULAR`` or ``100 k + i`` (``dt`` is argument 4)."""
    s = _bad_inputs(x, dx, f)
    if s == 0 and not math.isfinite(dt):
        s = 400
    if s != 0:
        return s
    if not _rk4(th, x, dx, f, dt, J, work, xo, dxo) > 0:
        return _S_SINGULAR
    for i in range(3):
        xr[i], dxr[i] = xo[i], dxo[i]
    return 0


@nb.njit(**_JIT)
def _fk_checked(th, legs, dlegs, ddlegs, x, dx, ddx, J, work, tol, max_iter, rates):
    """:func:`_fk` behind the input checks: the iterations, -1 / -2 as :func:`_fk`, or
    ``-(100 k + i)`` for a non-finite input."""
    s = _bad_input(legs, 100)
    if s == 0 and rates >= 1:
        s = _bad_input(dlegs, 200)
    if s == 0 and rates >= 2:
        s = _bad_input(ddlegs, 300)
    if s != 0:
        return -s
    return _fk(th, legs, dlegs, ddlegs, x, dx, ddx, J, work, tol, max_iter, rates)


@nb.njit(**_JIT)
def _project_checked(thc, x, tau, order, J, work, out):
    """:func:`_project` behind the input checks and the pose test: the status (``thc`` as
    :func:`_forces_checked`'s)."""
    s = _bad_input(x, 100)
    if s == 0:
        s = _bad_input(tau, 200)
    if s != 0:
        return s
    det = _project(thc, x, tau, order, J, work, out)
    return _result_status(thc, x, J, det, out)


@nb.njit(**_JIT)
def _tree_checked(th, x, dx, ddx, q, v, a, order):
    """:func:`_tree` behind the input checks: 0 or ``100 k + i``."""
    s = _bad_inputs(x, dx, ddx)
    if s != 0:
        return s
    _tree(th, x, dx, ddx, q, v, a, order)
    return 0


@nb.njit(**_JIT)
def _forces_soa_checked(th, ck, IN, OUT):
    """:func:`_forces_soa` with the pose test: ``OUT`` (5, N) rows ``f1, f2, f3, det J_x`` and the
    status of :func:`_pose_flags` (``_S_COND``: the bound did not settle it; the exact test runs
    afterwards on those samples only, so that this loop stays vectorised)."""
    U, M, Pp, P = _unpack(th)
    for k in range(IN.shape[1]):
        sf, cf = _sincos(IN[1, k])
        sp, cp = _sincos(IN[2, k])
        f0, f1, f2, det, Jr, _ = _sample(U, M, Pp, P, IN[0, k], sf, cf, sp, cp, IN[3, k], IN[4, k], IN[5, k],
                                         IN[6, k], IN[7, k], IN[8, k])
        OUT[0, k], OUT[1, k], OUT[2, k], OUT[3, k] = f0, f1, f2, det
        OUT[4, k] = _pose_flags(ck, IN[0, k], IN[1, k], IN[2, k], Jr, det)


@nb.njit(**_JIT)
def _cond_many(th, ck, X, det, idx, ok):
    """The exact test of :func:`_cond_ok` at the samples ``idx`` of ``X`` (N, 3) into ``ok``."""
    J = np.empty((3, 3))
    r = np.empty(3)
    for n in range(idx.shape[0]):
        k = idx[n]
        _residual(th, X[k, 0], X[k, 1], X[k, 2], X[k], r, J)   # J_x (the residual is not used)
        Jr = (J[0, 0], J[0, 1], J[0, 2], J[1, 0], J[1, 1], J[1, 2], J[2, 0], J[2, 1], J[2, 2])
        ok[n] = _cond_ok(ck, Jr, det[k])


_WHAT = {_S_HEAVE: "heave", _S_ATTITUDE: "attitude", _S_BRANCH: "branch", _S_COND: "cond"}


def _refuse(model: Model, status: int, named: tuple, pose: np.ndarray | None = None,
            what: str = "leg forces") -> None:
    """Raise what ``status`` of a checked kernel says: :class:`InputError` naming the argument
    (``named``: ``(name, array, columns)`` in the kernel's order) or, for the pose, the
    :class:`OutsideWorkspaceError` of :func:`check_forces_workspace` (or :class:`SingularityError`)."""
    if status >= 100:
        name, a, columns = named[status // 100 - 1]
        raise InputError(nonfinite_text(name, np.asarray(a, float), columns))
    if status == _S_SINGULAR:
        raise SingularityError(f"{what}: the task Jacobian is singular at {pose_text(pose)}")
    check_forces_workspace(model.params, np.asarray(pose, float)[None], label="x", first=None, check=False)
    raise OutsideWorkspaceError(f"x ({pose_text(pose)}): outside the workspace ({_WHAT[status]}); no "
                                f"{what} there (check=False skips this test)")


# ---------------------------------------------------------------------------
# Python API
# ---------------------------------------------------------------------------
_S3, _S12 = (3,), (12,)


def _shape_error(**arrays) -> InputError:
    parts = [f"{k} is a {type(v).__name__}, not a numpy array" if not isinstance(v, np.ndarray)
             else f"{k} has shape {v.shape}" for k, v in arrays.items()
             if not isinstance(v, np.ndarray) or v.shape != _S3]
    return InputError("expected float64 arrays of shape (3,): " + ", ".join(parts))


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
    return as_sample(name, v, 3, POSE_COLUMNS)


def _XDD(x, dx, ddx) -> tuple:
    """The named inputs of a kernel taking ``x, dx, ddx`` (for :func:`_refuse`)."""
    return ("x", x, POSE_COLUMNS), ("dx", dx, POSE_COLUMNS), ("ddx", ddx, POSE_COLUMNS)


def leg_forces(model: Model, data: Data, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
               out: np.ndarray | None = None, check: bool = True) -> np.ndarray:
    """Leg forces ``f`` (3,) at one sample, eq. (34) body by body: a fresh array, or ``out`` (3,)
    when given (then nothing is allocated).

    ``x, dx, ddx``: float64 arrays (3,) of ``(h, phi, psi)`` and rates; their shapes are
    checked (use :func:`leg_forces_batch` for lists and batches). Also leaves the task Jacobian
    ``dq/dx`` in ``data.J``. The compiled kernel releases the GIL: threads with a ``Data`` each
    run in parallel.

    Inside the kernel (``check=True``): a NaN or infinite input raises
    :class:`~motionbase.errors.InputError` naming it (``ddx: NaN at column phi (ddx[1])``), and
    a pose outside the heave range or the attitude range, or singular, raises
    :class:`~motionbase.errors.OutsideWorkspaceError`. ``check=False`` skips both (a loop whose
    poses are known to be inside); a singular task Jacobian still raises ``SingularityError``.
    """
    if not _three(x, dx, ddx):
        raise _shape_error(x=x, dx=dx, ddx=ddx)
    if out is None:
        out = np.empty(3)
    elif getattr(out, "shape", None) != _S3:
        raise _shape_error(out=out)
    if check:
        status = _forces_checked(model._thc, x, dx, ddx, data.J, data._work, out)
        if status:
            _refuse(model, status, _XDD(x, dx, ddx), x)
        return out
    det = _forces_one(model.theta, x, dx, ddx, data.J, data._work, out)
    if not abs(det) > 1e-12:
        raise SingularityError(f"task Jacobian is singular at {pose_text(x)}")
    return out


def _batch(model: Model, x, dx, ddx, check: bool) -> tuple[np.ndarray, np.ndarray]:
    """``X`` (N, 3) and the structure-of-arrays input ``IN`` (9, N) of samples and their rates."""
    X = as_samples("x", x, 3, POSE_COLUMNS, check=check)
    n = X.shape[0]
    IN = np.zeros((9, n))
    IN[0:3] = X.T
    if dx is not None:
        IN[3:6] = as_samples("dx", dx, 3, POSE_COLUMNS, rows=n, check=check).T
    if ddx is not None:
        IN[6:9] = as_samples("ddx", ddx, 3, POSE_COLUMNS, rows=n, check=check).T
    return X, IN


def leg_forces_batch(model: Model, x: np.ndarray, dx: np.ndarray | None = None,
                     ddx: np.ndarray | None = None, out: np.ndarray | None = None,
                     check: bool = True) -> np.ndarray:
    """Leg forces (N, 3) for N samples ``x, dx, ddx`` (N, 3); ``dx, ddx`` default to zero.

    The samples are laid out as structure of arrays and go through one vectorised loop
    (:func:`_forces_soa`, about 20 M samples per second on one AVX-512 core). A ``(3, N)``
    array (``N != 3``) is refused ("transpose it"); ``(3, 3)`` is three samples.

    ``check=True``: NaN or infinite values raise :class:`~motionbase.errors.InputError`
    (``dx: NaN at row 3, column phi (dx[3, 1])``), and a pose outside the heave range or the
    attitude range, or singular, raises :class:`~motionbase.errors.OutsideWorkspaceError` naming
    the first such sample (the pose test runs in the same vectorised loop; its exact condition
    number only where a bound does not settle it). A singular task Jacobian raises
    ``SingularityError`` either way."""
    X, IN = _batch(model, x, dx, ddx, check)
    n = X.shape[0]
    if check:
        OUT = np.empty((5, n))
        _forces_soa_checked(model.theta, model.checks, IN, OUT)
        F, det = OUT[:3], OUT[3]
        _refuse_samples(model, X, det, OUT[4])
    else:
        F, det = _forces_of(model, X, IN)
    bad = np.flatnonzero(~(np.abs(det) > 1e-12))
    if bad.size:
        raise SingularityError(f"task Jacobian is singular at sample {bad[0]} ({pose_text(X[bad[0]])})")
    if out is None:
        return np.ascontiguousarray(F.T)
    if out.shape != X.shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise InputError(f"out must be a C-contiguous float64 array of shape {X.shape}")
    out[:] = F.T
    return out


def _refuse_samples(model: Model, X: np.ndarray, det: np.ndarray, status: np.ndarray) -> None:
    """Raise for the first sample the pose test refuses (``status`` of :func:`_forces_soa_checked`;
    the samples it left to the exact condition number are decided here)."""
    flagged = np.flatnonzero(status)
    if not flagged.size:
        return
    cand = flagged[status[flagged] == _S_COND]
    if cand.size:
        ok = np.empty(cand.size, np.bool_)
        _cond_many(model.theta, model.checks, np.ascontiguousarray(X), det, cand, ok)
        flagged = np.setdiff1d(flagged, cand[ok])
        if not flagged.size:
            return
    i = int(flagged[0])
    check_forces_workspace(model.params, X[i:i + 1], first=i, check=False)
    raise OutsideWorkspaceError(f"sample {i} ({pose_text(X[i])}): outside the workspace "
                                f"({_WHAT[int(status[i])]}); no leg forces there (check=False skips it)")


def _forces_of(model: Model, X: np.ndarray, IN: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = X.shape[0]
    if n and np.abs(IN[1:3]).max() > 1e4:  # beyond the plain-arithmetic sine's range: libm, per sample
        from .kinematics import task_jacobian

        out = np.empty((n, 3))
        _forces_many(model.theta, np.ascontiguousarray(IN[0:3].T), np.ascontiguousarray(IN[3:6].T),
                     np.ascontiguousarray(IN[6:9].T), out)
        return np.ascontiguousarray(out.T), np.linalg.det(task_jacobian(model.params, X, check=False))
    OUT = np.empty((4, n))
    _forces_soa(model.theta, IN, OUT)
    return OUT[:3], OUT[3]


def forces_soa(model: Model, x: np.ndarray, dx: np.ndarray | None = None, ddx: np.ndarray | None = None,
               check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Leg forces (3, N) and ``det J_x`` (N,) of samples (N, 3), without the workspace test and
    without checks for singular samples (their forces are not finite or meaningless): for sweeps
    and limit checks. NaN or infinite inputs still raise :class:`~motionbase.errors.InputError`
    (``check=False`` skips that too)."""
    X, IN = _batch(model, x, dx, ddx, check)
    return _forces_of(model, X, IN)


def _raise_fk(status: int, legs, where: str = "", named: tuple = ()) -> None:
    if status <= -100:
        name, a, columns = named[-status // 100 - 1]
        raise InputError(nonfinite_text(name, np.asarray(a, float), columns))
    if status == -1:
        raise NotConvergedError(f"forward kinematics did not converge{where} for the legs "
                                f"{legs_text(legs)} from the warm start")
    raise SingularityError(f"task Jacobian is singular{where} for legs {legs_text(legs)}")


def forward_kinematics_sample(model: Model, data: Data, q: np.ndarray, dq: np.ndarray | None = None,
                              ddq: np.ndarray | None = None, tol: float = 1e-12,
                              max_iter: int = 30, out: np.ndarray | None = None,
                              check: bool = True) -> np.ndarray:
    """Pose ``x`` (3,) from leg lengths ``q`` (3,), warm-started from ``data.x``: a fresh array, or
    ``out`` (3,) when given.

    The first call (``data.valid`` false) solves from a cold start with
    :func:`motionbase.kinematics.forward_kinematics` (multi-start, ambiguity check);
    later calls follow the branch by Newton's method from the previous pose (kept in
    ``data.x``). Rates ``dq, ddq`` give ``data.dx, data.ddx``. Raises ``NotConvergedError``
    or ``SingularityError`` instead of returning a wrong pose; then ``data.valid`` is false.
    NaN or infinite ``q, dq, ddq`` raise :class:`~motionbase.errors.InputError` (checked in the
    kernel; ``check=False`` skips it).
    """
    if not _three(q, *(a for a in (dq, ddq) if a is not None)):
        raise _shape_error(q=q, **{k: v for k, v in (("dq", dq), ("ddq", ddq)) if v is not None})
    if out is not None and getattr(out, "shape", None) != _S3:
        raise _shape_error(out=out)
    if not data.valid:
        data.x[:] = forward_kinematics(model.params, np.asarray(q, float)).x[0]
        data.valid = True
    rates = 0 if dq is None else (1 if ddq is None else 2)
    zero = data._zero
    status = (_fk_checked if check else _fk)(model.theta, q, zero if dq is None else dq,
                                             zero if ddq is None else ddq, data.x, data.dx, data.ddx,
                                             data.J, data._work, tol, max_iter, rates)
    if status < 0:
        data.valid = False
        _raise_fk(status, q, named=(("q", q, LEG_COLUMNS), ("dq", dq, LEG_COLUMNS),
                                    ("ddq", ddq, LEG_COLUMNS)))
    data.iterations = status
    if out is None:
        return data.x.copy()
    out[:] = data.x
    return out


def forward_kinematics_batch(model: Model, q: np.ndarray, dq: np.ndarray | None = None,
                             ddq: np.ndarray | None = None, x0: np.ndarray | None = None,
                             tol: float = 1e-12, max_iter: int = 30, check: bool = True
                             ) -> np.ndarray | tuple[np.ndarray, ...]:
    """Poses (N, 3) (and rates, when ``dq``/``ddq`` are given) along a sequence of leg lengths.

    Sample ``n`` starts from sample ``n - 1``'s pose; sample 0 from ``x0`` or, without
    it, a cold multi-start solve. Returns ``x`` or ``(x, dx)`` or ``(x, dx, ddx)``. NaN or
    infinite values, or a transposed ``(3, N)`` batch, raise :class:`~motionbase.errors.InputError`.
    """
    Q = np.ascontiguousarray(as_samples("q", q, 3, LEG_COLUMNS, check=check))
    rates = 0 if dq is None else (1 if ddq is None else 2)
    DQ = (np.zeros_like(Q) if dq is None
          else np.ascontiguousarray(as_samples("dq", dq, 3, LEG_COLUMNS, rows=Q.shape[0], check=check)))
    DDQ = (np.zeros_like(Q) if ddq is None
           else np.ascontiguousarray(as_samples("ddq", ddq, 3, LEG_COLUMNS, rows=Q.shape[0], check=check)))
    start = (forward_kinematics(model.params, Q[0]).x[0] if x0 is None
             else _vec3(x0, "x0").astype(np.float64))
    X, DX, DDX = np.empty_like(Q), np.empty_like(Q), np.empty_like(Q)
    info = np.zeros(2, dtype=np.int64)
    _fk_many(model.theta, Q, DQ, DDQ, start, X, DX, DDX, tol, max_iter, rates, info)
    if info[0] >= 0:
        _raise_fk(int(info[1]), Q[info[0]], f" at sample {info[0]}")
    return X if rates == 0 else ((X, DX) if rates == 1 else (X, DX, DDX))


def task_acceleration(model: Model, data: Data, x: np.ndarray, dx: np.ndarray, f: np.ndarray,
                      out: np.ndarray | None = None, check: bool = True) -> np.ndarray:
    """Forward dynamics: ``ddx`` (3,) under leg forces ``f`` (3,): a fresh array, or ``out`` (3,).

    NaN or infinite ``x, dx, f`` raise :class:`~motionbase.errors.InputError` (checked in the
    kernel; ``check=False`` skips it). The workspace is not tested (forward dynamics may leave it)."""
    if not _three(x, dx, f):
        raise _shape_error(x=x, dx=dx, f=f)
    if out is None:
        out = np.empty(3)
    elif getattr(out, "shape", None) != _S3:
        raise _shape_error(out=out)
    if check:
        status = _task_acc_checked(model.theta, x, dx, f, data.J, data._work, out)
        if status >= 100:
            _refuse(model, status, (("x", x, POSE_COLUMNS), ("dx", dx, POSE_COLUMNS),
                                    ("f", f, LEG_COLUMNS)), x)
        det = 0.0 if status else 1.0
    else:
        det = _task_acc(model.theta, x, dx, f, data.J, data._work, out)
    if not abs(det) > 0:
        raise SingularityError(f"mass matrix singular at {pose_text(x)}")
    return out


def rk4_step(model: Model, data: Data, x: np.ndarray, dx: np.ndarray, f: np.ndarray, dt: float,
             check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of the task dynamics under constant leg forces ``f``.

    Returns ``(x, dx)`` after ``dt``: fresh arrays (the same values stay in ``data.x,
    data.dx``). NaN or infinite ``x, dx, f, dt`` raise :class:`~motionbase.errors.InputError`
    (checked in the kernel; ``check=False`` skips it).
    """
    if not _three(x, dx, f):
        raise _shape_error(x=x, dx=dx, f=f)
    xr, dxr = np.empty(3), np.empty(3)
    if check:
        status = _rk4_checked(model.theta, x, dx, f, float(dt), data.J, data._work, data.x, data.dx, xr, dxr)
        if status >= 100:
            _refuse(model, status, (("x", x, POSE_COLUMNS), ("dx", dx, POSE_COLUMNS), ("f", f, LEG_COLUMNS),
                                    ("dt", np.asarray(dt, float), None)), x)
        ok = status == 0
    else:
        ok = _rk4(model.theta, x, dx, f, float(dt), data.J, data._work, data.x, data.dx) > 0
        xr[:], dxr[:] = data.x, data.dx
    if not ok:
        raise SingularityError(f"mass matrix singular near {pose_text(x)}")
    data.valid = False  # data.x is a dynamics state now, not an FK warm start
    return xr, dxr


def forces_from_tree(model: Model, data: Data, x: np.ndarray, tau: np.ndarray, order: np.ndarray,
                     out: np.ndarray | None = None, check: bool = True) -> np.ndarray:
    """Leg forces (3,) from the joint forces ``tau`` a tree inverse dynamics (e.g. ``pin.rnea``)
    needs along a motion the loops allow: ``f = J_x^-T N_tree^T tau`` (eq. 34 with the tree's
    ``N``; the constraint forces drop out because ``N_tree`` spans the closed-chain
    motions). ``order`` as in :func:`tree_state`. A fresh array, or ``out`` (3,).

    ``check=True`` (in the kernel): NaN or infinite ``x, tau`` raise
    :class:`~motionbase.errors.InputError`, and a pose outside the heave range or the attitude
    range, or singular, raises :class:`~motionbase.errors.OutsideWorkspaceError`."""
    if not _three(x) or getattr(tau, "shape", None) != _S12:
        raise InputError(f"need x of shape (3,) and tau of shape (12,), got {np.shape(x)}, {np.shape(tau)}")
    if out is None:
        out = np.empty(3)
    elif getattr(out, "shape", None) != _S3:
        raise _shape_error(out=out)
    if check:
        status = _project_checked(model._thc, x, tau, order, data.J, data._work, out)
        if status:
            _refuse(model, status, (("x", x, POSE_COLUMNS), ("tau", tau, None)), x)
        return out
    if not abs(_project(model.theta, x, tau, order, data.J, data._work, out)) > 1e-12:
        raise SingularityError(f"task Jacobian is singular at {pose_text(x)}")
    return out


def tree_state(model: Model, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, order: np.ndarray,
               q: np.ndarray, v: np.ndarray, a: np.ndarray, check: bool = True) -> None:
    """Fill tree joint vectors ``q, v, a`` in place from the platform motion (closed-form IK).

    ``order`` (12,) int64: indices of ``h, phi, psi`` and of ``alpha_i, beta_i, q_i``
    (legs 1-3) in the tree vectors (the URDF tree of :mod:`motionbase.urdf`). NaN or infinite
    ``x, dx, ddx`` raise :class:`~motionbase.errors.InputError` (``check=False`` skips it).
    """
    if not (_three(x, dx, ddx) and getattr(q, "shape", None) == _S12 and getattr(v, "shape", None) == _S12
            and getattr(a, "shape", None) == _S12 and getattr(order, "shape", None) == _S12):
        raise InputError("need x, dx, ddx of shape (3,) and q, v, a, order of shape (12,)")
    if check:
        status = _tree_checked(model.theta, x, dx, ddx, q, v, a, order)
        if status:
            _refuse(model, status, _XDD(x, dx, ddx), x)
        return
    _tree(model.theta, x, dx, ddx, q, v, a, order)
