"""Compiled kinematics, motor torques and pose limits of the rotary hexapod, for the guard and the loops.

The equations of :mod:`.kinematics` (closed-form IK of the crank angles, their rates and accelerations)
and :mod:`.dynamics` (the platform's Newton-Euler equations with the rods' ``A_i`` halves, ``J_w^T f = w``
for the rod forces, then each crank about its axis), sample by sample in closed form and compiled with
numba as the Stewart platform's kernels (:mod:`motionbase.machines.stewart6.fast`, whose 6 x 6 elimination
and Euler-row helpers are reused): an immutable :class:`Model` (the packed vector ``theta``) built once
from :class:`~.params.RotaryParameters`, plain functions that allocate nothing per sample.

Kernels (the signatures :mod:`motionbase.machines.dynamics` dispatches to by the id ``ROTARY6``):

- :func:`evaluate` ``(th, lim, x, dx, ddx, J, work, out) -> bits``: crank angles, rates and torques into
  ``out`` (18,), ``J = dtheta/dx`` and the violated limits (``POSE``: heave, attitude, a leg not assembled,
  ``angle_range``, ``transmission``, ``singular`` (``cond_2(J~)`` above ``geometry.singular_cond`` by
  cyclic Jacobi on ``J~^T J~``, or ``det J_w`` of the other sign than at neutral); ``SPEED``: ``|dtheta_i|``
  above ``speed_max``; ``FORCE``: a torque outside ``torque_range``; ``SINGULAR``: no finite torque);
- :func:`_legs` ``(th, x, dx, q, dq, bias, J)``: ``theta``, ``dtheta = J dx``, ``J`` and ``bias = ddtheta`` at
  ``ddx = 0``;
- :func:`_affine` ``(th, x, dx, f0, A, work)``: ``tau = A ddx + f0`` by seven torque evaluations;
- :func:`_forces_r6` ``(th, x, dx, ddx, sr, cr, sp, cp, sy, cy, work, f)``: the torques, returns ``det J_w``;
- :func:`_fk` ``(th, q, dq, x, dx, J, work, tol, max_iter)``: Newton on the closure equations from the guess
  in ``x``, then the IK's branch is checked and ``dx = J^-1 dq``; returns the iterations, -1 (not converged,
  or another branch) or -2 (singular).

``work`` holds :data:`WORK_SIZE` floats (:func:`_affine`: 12 more).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ...errors import InputError, SingularityError, as_sample, as_samples
from ..stewart6.fast import _euler_row, _rotation6, _solve6, _solve6_matrix
from ..ups import _JIT, _apply, _cross, _sym_moment
from .params import DOF_NAMES, RotaryParameters

__all__ = ["Model", "build_model", "build_limits", "evaluate", "forces", "fk", "leg_forces_batch",
           "leg_forces_sample", "inside_batch", "WORK_SIZE"]

# layout of the flat model vector
_B, _MPT, _U = 0, 18, 36       # pivots b_i, platform points Mp_i, crank directions u_i (6 x 3 each)
_A, _S = 54, 55                # crank length a, rod length s
_MP, _RS, _IP = 56, 57, 60     # platform mass, centre of mass (3), inertia about it (3 x 3)
_IC, _LEV, _MH = 69, 70, 71    # I_c + m_h a^2, m_c l_c + m_h a, m_h = rod_mass / 2
_G = 72                        # gravity vector (3)
_SIZE = 75

# layout of the flat limit vector
_HLO, _HHI, _ATT, _TLO, _THI, _CTR, _COND, _L, _VMAX, _FLO, _FHI, _SIGN = range(12)
_LIMSIZE = 12

# layout of the scratch vector
_W_W = 0         # the augmented system [J_w^T | w] (6 x 7, row-major); then the Gram matrix of J~
_W_Q = 42        # crank angles (6)
_W_DQ = 48       # crank rates (6)
_W_N = 54        # unit rod vectors n_i (6 x 3)
_W_R = 72        # r_i = R Mp_i (6 x 3)
_W_ND = 90       # n_i . d_i (6)
_W_C = 96        # the cranks' own torque (I ddtheta and weight) (6)
_W_OK = 102      # 1.0 where the leg assembles (6)
_W_H = 108       # J~ (6 x 6, row-major)
WORK_SIZE = 144


@dataclass(frozen=True, eq=False)
class Model:
    """The rotary hexapod as a flat float vector for the compiled kernels (immutable)."""

    params: RotaryParameters
    theta: np.ndarray


def build_model(rp: RotaryParameters) -> Model:
    """Pack ``rp`` for the compiled kernels (done once; the kernels never read ``rp``)."""
    P = rp.shared
    th = np.zeros(_SIZE)
    th[_B:_B + 18] = rp.base_points.ravel()
    th[_MPT:_MPT + 18] = rp.platform_points.ravel()
    th[_U:_U + 18] = rp.crank_directions.ravel()
    th[_A], th[_S] = rp.crank_length, rp.rod_length
    th[_MP] = P.platform_mass
    th[_RS:_RS + 3] = P.platform_com
    th[_IP:_IP + 9] = np.asarray(P.platform_inertia, float).ravel()
    mh = rp.rod_half_mass
    th[_IC] = rp.crank_inertia + mh * rp.crank_length ** 2
    th[_LEV] = rp.crank_mass * rp.crank_com + mh * rp.crank_length
    th[_MH] = mh
    th[_G:_G + 3] = P.gravity_vector
    th.flags.writeable = False
    return Model(rp, th)


def _shrink(lo: float, hi: float, margin: float) -> tuple[float, float]:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return lo, hi
    w = margin * (hi - lo)
    return lo + w, hi - w


def build_limits(rp: RotaryParameters, margin: float = 0.0) -> np.ndarray:
    """The packed limit vector, every limit tightened by ``margin``: ranges (heave, crank angle, torque)
    lose ``margin`` of their width at each end; the attitude range, the transmission limit and
    ``singular_cond`` a share ``margin`` of their value; ``speed_max`` shrinks by it. A limit the file does
    not give is open. The assembly of the legs has no margin (the transmission limit is the one near it)."""
    from .kinematics import branch_sign

    if not 0.0 <= margin < 0.5:
        raise ValueError(f"the safety margin must be from 0 to 0.5, got {margin:g}")
    lim = np.empty(_LIMSIZE)
    lim[_HLO], lim[_HHI] = _shrink(*rp.heave_range, margin)
    lim[_ATT] = 0.5 * math.pi * (1.0 - margin)
    lim[_TLO], lim[_THI] = _shrink(*(rp.angle_range if rp.angle_range is not None else (-np.inf, np.inf)),
                                   margin)
    lim[_CTR] = (math.cos(math.radians(rp.transmission_max_deg) * (1 - margin))
                 if rp.transmission_max_deg is not None else -2.0)
    lim[_COND] = max(1.0 + 1e-9, rp.shared.singular_cond * (1.0 - margin))
    lim[_L] = rp.platform_radius
    lim[_VMAX] = rp.speed_max * (1.0 - margin) if rp.speed_max is not None else np.inf
    lim[_FLO], lim[_FHI] = _shrink(*(rp.torque_range if rp.torque_range is not None else (-np.inf, np.inf)),
                                   margin)
    lim[_SIGN] = branch_sign(rp)
    lim.flags.writeable = False
    return lim


# ---------------------------------------------------------------------------
# compiled kernels
# ---------------------------------------------------------------------------
@nb.njit(**_JIT, inline="always")
def _leg(th, i, R, x, v0, v1, v2, w0, w1, w2, b0, b1, b2, ap0, ap1, ap2):
    """Leg ``i`` at pose ``x`` (rotation ``R``) with the platform moving at ``v = dp``, ``omega = w``,
    ``domega = b`` and ``ddp = ap`` (:mod:`.kinematics`): ``(ok, theta, dtheta, ddtheta, n (3), r (3), n . d,
    a_A (3), d (3))``."""
    a, s = th[_A], th[_S]
    r0, r1, r2 = _apply(R, th[_MPT + 3 * i], th[_MPT + 3 * i + 1], th[_MPT + 3 * i + 2])
    A0, A1, A2 = x[0] + r0, x[1] + r1, x[2] + r2
    bx, by, bz = th[_B + 3 * i], th[_B + 3 * i + 1], th[_B + 3 * i + 2]
    u0, u1, u2 = th[_U + 3 * i], th[_U + 3 * i + 1], th[_U + 3 * i + 2]
    D0, D1, D2 = A0 - bx, A1 - by, A2 - bz
    M = D0 * u0 + D1 * u1 + D2 * u2
    N = D2
    L = (D0 * D0 + D1 * D1 + D2 * D2 + a * a - s * s) / (2.0 * a)
    rho = math.sqrt(M * M + N * N)
    ok = abs(L) <= rho
    if ok:
        q = math.atan2(N, M) - math.acos(min(1.0, max(-1.0, L / rho)))
        if q <= -math.pi:
            q += 2.0 * math.pi
    else:
        q = np.nan
    ct, st = math.cos(q), math.sin(q)
    t0, t1, t2 = ct * u0, ct * u1, ct * u2 + st
    d0, d1, d2 = -st * u0, -st * u1, -st * u2 + ct
    e0, e1, e2 = A0 - bx - a * t0, A1 - by - a * t1, A2 - bz - a * t2
    ed = e0 * d0 + e1 * d1 + e2 * d2
    # the platform point's velocity and acceleration
    c0, c1, c2 = _cross(w0, w1, w2, r0, r1, r2)
    va0, va1, va2 = v0 + c0, v1 + c1, v2 + c2
    k0, k1, k2 = _cross(b0, b1, b2, r0, r1, r2)
    y0, y1, y2 = _cross(w0, w1, w2, c0, c1, c2)
    aa0, aa1, aa2 = ap0 + k0 + y0, ap1 + k1 + y1, ap2 + k2 + y2
    dq = (e0 * va0 + e1 * va1 + e2 * va2) / (a * ed)
    g0, g1, g2 = va0 - a * dq * d0, va1 - a * dq * d1, va2 - a * dq * d2
    ddq = (e0 * aa0 + e1 * aa1 + e2 * aa2 + a * dq * dq * (e0 * t0 + e1 * t1 + e2 * t2)
           + g0 * g0 + g1 * g1 + g2 * g2) / (a * ed)
    return ok, q, dq, ddq, e0 / s, e1 / s, e2 / s, r0, r1, r2, ed / s, aa0, aa1, aa2, d0, d1, d2


@nb.njit(**_JIT, inline="always")
def _omega(dx, ddx, sr, cr, sy, cy):
    """``omega = E dtheta`` and ``domega = E ddtheta + dE dtheta`` (:func:`.kinematics.platform_motion`)."""
    dr, dp, dy = dx[3], dx[4], dx[5]
    e10, e11, e12 = -sy * cr, cy * cr, sr
    w0, w1, w2 = dr * cy + dp * e10, dr * sy + dp * e11, dp * e12 + dy
    c0, c1, c2 = _cross(dr * cy, dr * sy, dy, e10, e11, e12)
    a0 = ddx[3] * cy + ddx[4] * e10 - dr * dy * sy + dp * c0
    a1 = ddx[3] * sy + ddx[4] * e11 + dr * dy * cy + dp * c1
    a2 = ddx[4] * e12 + ddx[5] + dp * c2
    return w0, w1, w2, a0, a1, a2


@nb.njit(**_JIT)
def _forces_r6(th, x, dx, ddx, sr, cr, sp, cp, sy, cy, work, f):
    """Motor torques ``f`` (6,) at ``x, dx, ddx`` (6,) each, given the sines and cosines of roll, pitch and
    yaw (:mod:`.dynamics`); leaves the crank angles, rates, rods, ``r_i``, ``n . d`` and the assembly flags in
    ``work``; returns ``det J_w`` (0 where a leg does not assemble; the torques are NaN there)."""
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    w0, w1, w2, a0, a1, a2 = _omega(dx, ddx, sr, cr, sy, cy)
    g0, g1, g2 = th[_G], th[_G + 1], th[_G + 2]
    # platform: Newton-Euler wrench about M
    m = th[_MP]
    rg0, rg1, rg2 = _apply(R, th[_RS], th[_RS + 1], th[_RS + 2])
    t0, t1, t2 = _cross(w0, w1, w2, rg0, rg1, rg2)
    u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
    k0, k1, k2 = _cross(a0, a1, a2, rg0, rg1, rg2)
    F0, F1, F2 = m * (ddx[0] + k0 + u0 - g0), m * (ddx[1] + k1 + u1 - g1), m * (ddx[2] + k2 + u2 - g2)
    wl0, wl1, wl2 = R[0] * w0 + R[3] * w1 + R[6] * w2, R[1] * w0 + R[4] * w1 + R[7] * w2, \
        R[2] * w0 + R[5] * w1 + R[8] * w2
    al0, al1, al2 = R[0] * a0 + R[3] * a1 + R[6] * a2, R[1] * a0 + R[4] * a1 + R[7] * a2, \
        R[2] * a0 + R[5] * a1 + R[8] * a2
    nl0, nl1, nl2 = _sym_moment((th[_IP], th[_IP + 1], th[_IP + 2], th[_IP + 4], th[_IP + 5], th[_IP + 8]),
                                wl0, wl1, wl2, al0, al1, al2)
    n0, n1, n2 = _apply(R, nl0, nl1, nl2)
    y0, y1, y2 = _cross(rg0, rg1, rg2, F0, F1, F2)
    n0, n1, n2 = n0 + y0, n1 + y1, n2 + y2
    mh, ic, lev, a = th[_MH], th[_IC], th[_LEV], th[_A]
    W = work
    every = True
    for i in range(6):
        (ok, q, dq, ddq, m0, m1, m2, r0, r1, r2, nd, aa0, aa1, aa2, d0, d1, d2) = _leg(
            th, i, R, x, dx[0], dx[1], dx[2], w0, w1, w2, a0, a1, a2, ddx[0], ddx[1], ddx[2])
        every = every and ok
        FA0, FA1, FA2 = mh * (aa0 - g0), mh * (aa1 - g1), mh * (aa2 - g2)
        F0, F1, F2 = F0 + FA0, F1 + FA1, F2 + FA2
        y0, y1, y2 = _cross(r0, r1, r2, FA0, FA1, FA2)
        n0, n1, n2 = n0 + y0, n1 + y1, n2 + y2
        z0, z1, z2 = _cross(r0, r1, r2, m0, m1, m2)
        W[_W_W + i], W[_W_W + 7 + i], W[_W_W + 14 + i] = m0, m1, m2
        W[_W_W + 21 + i], W[_W_W + 28 + i], W[_W_W + 35 + i] = z0, z1, z2
        work[_W_Q + i], work[_W_DQ + i], work[_W_ND + i] = q, dq, nd
        work[_W_N + 3 * i], work[_W_N + 3 * i + 1], work[_W_N + 3 * i + 2] = m0, m1, m2
        work[_W_R + 3 * i], work[_W_R + 3 * i + 1], work[_W_R + 3 * i + 2] = r0, r1, r2
        work[_W_C + i] = ic * ddq - lev * (g0 * d0 + g1 * d1 + g2 * d2)
        work[_W_OK + i] = 1.0 if ok else 0.0
    if not every:
        for i in range(6):
            f[i] = np.nan
        return 0.0
    W[_W_W + 6], W[_W_W + 13], W[_W_W + 20] = F0, F1, F2
    W[_W_W + 27], W[_W_W + 34], W[_W_W + 41] = n0, n1, n2
    det = _solve6(W[_W_W:_W_W + 42], f)
    for i in range(6):
        f[i] = work[_W_C + i] + f[i] * a * work[_W_ND + i]
    return det


@nb.njit(**_JIT)
def _jacobian_rows(th, work, sr, cr, sy, cy, J):
    """``J = dtheta/dx`` (6 x 6) from the rods and ``r_i`` in ``work``: rows ``[n_i^T, (r_i x n_i)^T E] /
    (a n_i . d_i)`` (NaN rows where a leg does not assemble)."""
    a = th[_A]
    for i in range(6):
        m0, m1, m2 = work[_W_N + 3 * i], work[_W_N + 3 * i + 1], work[_W_N + 3 * i + 2]
        z0, z1, z2 = _cross(work[_W_R + 3 * i], work[_W_R + 3 * i + 1], work[_W_R + 3 * i + 2], m0, m1, m2)
        j3, j4, j5 = _euler_row(z0, z1, z2, sr, cr, sy, cy)
        inv = 1.0 / (a * work[_W_ND + i]) if work[_W_OK + i] > 0.0 else np.nan
        J[i, 0], J[i, 1], J[i, 2] = m0 * inv, m1 * inv, m2 * inv
        J[i, 3], J[i, 4], J[i, 5] = j3 * inv, j4 * inv, j5 * inv


@nb.njit(**_JIT)
def _cond(lim, J, work):
    """``cond_2(J~)``, ``J~ = J diag(1, 1, 1, 1/L, 1/L, 1/L)``: the square root of the extreme eigenvalues'
    ratio of ``J~^T J~`` by cyclic Jacobi (in ``work[_W_W:]``, spent by then); ``inf`` when singular."""
    H, G = work[_W_H:_W_H + 36], work[_W_W:_W_W + 36]
    il = 1.0 / lim[_L]
    for i in range(6):
        for j in range(6):
            v = J[i, j] * (il if j >= 3 else 1.0)
            if not math.isfinite(v):
                return np.inf
            H[6 * i + j] = v
    for p in range(6):
        for q in range(p, 6):
            s = 0.0
            for i in range(6):
                s += H[6 * i + p] * H[6 * i + q]
            G[6 * p + q] = s
            G[6 * q + p] = s
    for _ in range(30):
        off = 0.0
        for p in range(6):
            for q in range(p + 1, 6):
                off += G[6 * p + q] * G[6 * p + q]
        if off < 1e-30 * (G[0] * G[0] + G[7] * G[7] + G[14] * G[14] + G[21] * G[21] + G[28] * G[28]
                          + G[35] * G[35]):
            break
        for p in range(6):
            for q in range(p + 1, 6):
                apq = G[6 * p + q]
                if apq == 0.0:
                    continue
                tau = (G[6 * q + q] - G[6 * p + p]) / (2.0 * apq)
                t = (1.0 if tau >= 0.0 else -1.0) / (abs(tau) + math.sqrt(1.0 + tau * tau))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = t * c
                for k in range(6):
                    gkp, gkq = G[6 * k + p], G[6 * k + q]
                    G[6 * k + p] = c * gkp - s * gkq
                    G[6 * k + q] = s * gkp + c * gkq
                for k in range(6):
                    gpk, gqk = G[6 * p + k], G[6 * q + k]
                    G[6 * p + k] = c * gpk - s * gqk
                    G[6 * q + k] = s * gpk + c * gqk
    lo, hi = G[0], G[0]
    for i in range(1, 6):
        lo, hi = min(lo, G[7 * i]), max(hi, G[7 * i])
    if not lo > 0.0:
        return np.inf
    return math.sqrt(hi / lo)


@nb.njit(**_JIT)
def _pose_ok(lim, x, det, J, work):
    """Whether ``x`` is inside every pose limit of ``lim`` (module docstring), from what
    :func:`_forces_r6` left in ``work``, its ``det J_w`` and the Jacobian ``J``."""
    if not (lim[_HLO] <= x[2] <= lim[_HHI]) or not (abs(x[3]) < lim[_ATT] and abs(x[4]) < lim[_ATT]):
        return False
    for i in range(6):
        if not work[_W_OK + i] > 0.0:
            return False
        if not (lim[_TLO] <= work[_W_Q + i] <= lim[_THI]) or not work[_W_ND + i] >= lim[_CTR]:
            return False
    sign = lim[_SIGN]
    if not (det * sign > 0.0 if sign != 0.0 else abs(det) > 0.0):
        return False
    return _cond(lim, J, work) <= lim[_COND]


@nb.njit(**_JIT)
def evaluate(th, lim, x, dx, ddx, J, work, out):
    """The machine's evaluation kernel (:mod:`motionbase.machines`): crank angles, rates and torques at
    ``(x, dx, ddx)`` into ``out`` (18,), the Jacobian ``J = dtheta/dx`` (6, 6) and the violated limits as a
    bit mask (module docstring); ``work`` of :data:`WORK_SIZE`."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    f = out[12:18]
    det = _forces_r6(th, x, dx, ddx, sr, cr, sp, cp, sy, cy, work, f)
    _jacobian_rows(th, work, sr, cr, sy, cy, J)
    bad = 0
    if not _pose_ok(lim, x, det, J, work):
        bad |= 1
    singular = not abs(det) > 1e-12
    for i in range(6):
        out[i] = work[_W_Q + i]
        dq = work[_W_DQ + i]
        out[6 + i] = dq
        if not abs(dq) <= lim[_VMAX]:
            bad |= 2
        if not (lim[_FLO] <= f[i] <= lim[_FHI]):
            bad |= 4
        if not (work[_W_ND + i] > 1e-12) or not math.isfinite(f[i]):
            singular = True
    if singular:
        bad |= 8
    return bad


@nb.njit(**_JIT)
def _legs(th, x, dx, q, dq, bias, J):
    """Crank angles ``q``, rates ``dq = J dx``, the Jacobian ``J = dtheta/dx`` (6 x 6) and ``bias = ddtheta``
    at ``ddx = 0`` (the tips' acceleration of ``dE dtheta`` and the centripetal terms alone)."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    dr, dpi, dy = dx[3], dx[4], dx[5]
    e10, e11, e12 = -sy * cr, cy * cr, sr
    w0, w1, w2 = dr * cy + dpi * e10, dr * sy + dpi * e11, dpi * e12 + dy
    c0, c1, c2 = _cross(dr * cy, dr * sy, dy, e10, e11, e12)
    a0, a1, a2 = -dr * dy * sy + dpi * c0, dr * dy * cy + dpi * c1, dpi * c2     # dE dtheta
    a = th[_A]
    for i in range(6):
        (ok, qi, dqi, ddqi, m0, m1, m2, r0, r1, r2, nd, _, _, _, _, _, _) = _leg(
            th, i, R, x, dx[0], dx[1], dx[2], w0, w1, w2, a0, a1, a2, 0.0, 0.0, 0.0)
        q[i], dq[i], bias[i] = qi, dqi, ddqi
        z0, z1, z2 = _cross(r0, r1, r2, m0, m1, m2)
        j3, j4, j5 = _euler_row(z0, z1, z2, sr, cr, sy, cy)
        inv = 1.0 / (a * nd) if ok else np.nan
        J[i, 0], J[i, 1], J[i, 2] = m0 * inv, m1 * inv, m2 * inv
        J[i, 3], J[i, 4], J[i, 5] = j3 * inv, j4 * inv, j5 * inv


@nb.njit(**_JIT)
def _affine(th, x, dx, f0, A, work):
    """``tau = A ddx + f0``: ``f0 = tau(x, dx, 0)`` and ``A e_j = tau(x, dx, e_j) - f0``, seven
    :func:`_forces_r6` evaluations (the torques are affine in ``ddx``); ``work`` of :data:`WORK_SIZE` + 12.
    Returns ``det J_w``."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    e, col = work[WORK_SIZE:WORK_SIZE + 6], work[WORK_SIZE + 6:WORK_SIZE + 12]
    e[:] = 0.0
    det = _forces_r6(th, x, dx, e, sr, cr, sp, cp, sy, cy, work, f0)
    for j in range(6):
        e[j] = 1.0
        _forces_r6(th, x, dx, e, sr, cr, sp, cp, sy, cy, work, col)
        e[j] = 0.0
        for i in range(6):
            A[i, j] = col[i] - f0[i]
    return det


@nb.njit(**_JIT)
def _fk(th, qm, dqm, x, dx, J, work, tol, max_iter):
    """Forward kinematics: Newton on the closure equations ``g_i = (|A_i(x) - c_i|^2 - s^2) / (2 s)`` (the
    tips ``c_i`` of the crank angles ``qm``) from the guess in ``x`` (updated in place) until ``max |g| <=
    tol``; then the IK at ``x`` must give ``qm`` back (else -1: another branch) and ``dx = J^-1 dqm``.
    ``work`` of 78 at least. Returns the iterations, or -1 (not converged) / -2 (singular)."""
    g, step, q, dq, bias = work[0:6], work[6:12], work[12:18], work[18:24], work[24:30]
    aug, zero = work[30:72], work[72:78]
    zero[:] = 0.0
    a, s = th[_A], th[_S]
    it = 0
    while True:
        sr, cr = math.sin(x[3]), math.cos(x[3])
        sp, cp = math.sin(x[4]), math.cos(x[4])
        sy, cy = math.sin(x[5]), math.cos(x[5])
        R = _rotation6(sr, cr, sp, cp, sy, cy)
        big = 0.0
        for i in range(6):
            r0, r1, r2 = _apply(R, th[_MPT + 3 * i], th[_MPT + 3 * i + 1], th[_MPT + 3 * i + 2])
            ct, st = math.cos(qm[i]), math.sin(qm[i])
            e0 = x[0] + r0 - th[_B + 3 * i] - a * ct * th[_U + 3 * i]
            e1 = x[1] + r1 - th[_B + 3 * i + 1] - a * ct * th[_U + 3 * i + 1]
            e2 = x[2] + r2 - th[_B + 3 * i + 2] - a * (ct * th[_U + 3 * i + 2] + st)
            g[i] = (e0 * e0 + e1 * e1 + e2 * e2 - s * s) / (2.0 * s)
            if not abs(g[i]) <= big:  # a NaN residual is never small
                big = abs(g[i])
            z0, z1, z2 = _cross(r0, r1, r2, e0, e1, e2)
            j3, j4, j5 = _euler_row(z0, z1, z2, sr, cr, sy, cy)
            J[i, 0], J[i, 1], J[i, 2] = e0 / s, e1 / s, e2 / s
            J[i, 3], J[i, 4], J[i, 5] = j3 / s, j4 / s, j5 / s
        if big <= tol:
            break
        if it >= max_iter:
            return -1
        if not abs(_solve6_matrix(J, g, step, aug)) > 1e-12:
            return -2
        for i in range(6):
            x[i] -= step[i]
        it += 1
    _legs(th, x, zero, q, dq, bias, J)
    for i in range(6):
        d = q[i] - qm[i]
        d -= 2.0 * math.pi * math.floor(d / (2.0 * math.pi) + 0.5)
        if not abs(d) <= 1e-7:
            return -1
    if not abs(_solve6_matrix(J, dqm, dx, aug)) > 1e-12:
        return -2
    return it


#: the kernels by the names of :mod:`motionbase.machines.dynamics` (the same compiled functions)
forces, fk = _forces_r6, _fk


@nb.njit(**_JIT)
def _forces_many(th, X, DX, DDX, F, det, work):
    for k in range(X.shape[0]):
        x = X[k]
        det[k] = _forces_r6(th, x, DX[k], DDX[k], math.sin(x[3]), math.cos(x[3]), math.sin(x[4]),
                            math.cos(x[4]), math.sin(x[5]), math.cos(x[5]), work, F[k])


@nb.njit(**_JIT)
def _inside_many(th, lim, X, work, ok):
    z = np.zeros(6)
    J = np.empty((6, 6))
    f = np.empty(6)
    for k in range(X.shape[0]):
        x = X[k]
        sr, cr = math.sin(x[3]), math.cos(x[3])
        sp, cp = math.sin(x[4]), math.cos(x[4])
        sy, cy = math.sin(x[5]), math.cos(x[5])
        det = _forces_r6(th, x, z, z, sr, cr, sp, cp, sy, cy, work, f)
        _jacobian_rows(th, work, sr, cr, sy, cy, J)
        ok[k] = _pose_ok(lim, x, det, J, work)


# ---------------------------------------------------------------------------
# public functions
# ---------------------------------------------------------------------------
def _rows(a, n: int | None, name: str, check: bool = True) -> np.ndarray:
    return np.ascontiguousarray(as_samples(name, a, 6, DOF_NAMES, rows=n, check=check))


def leg_forces_batch(model: Model, x, dx=None, ddx=None, check: bool = True) -> np.ndarray:
    """Motor torques (N, 6) (N m, positive raising the tip) of samples (N, 6), compiled; a singular sample
    raises :class:`~motionbase.errors.SingularityError` naming it. ``check=True``: NaN or infinite values and
    a transposed batch raise :class:`~motionbase.errors.InputError`, a pose outside the heave or attitude
    range, with a leg not assembled, or singular, :class:`~motionbase.errors.OutsideWorkspaceError`
    (:func:`.kinematics.check_forces_workspace`)."""
    from .kinematics import check_forces_workspace

    X = _rows(x, None, "x", check)
    n = X.shape[0]
    DX = np.zeros_like(X) if dx is None else _rows(dx, n, "dx", check)
    DDX = np.zeros_like(X) if ddx is None else _rows(ddx, n, "ddx", check)
    if check:
        check_forces_workspace(model.params, X, check=False)
    F, det = np.empty((n, 6)), np.empty(n)
    _forces_many(model.theta, X, DX, DDX, F, det, np.empty(WORK_SIZE))
    bad = np.flatnonzero(~(np.abs(det) > 1e-12) | ~np.isfinite(F).all(axis=1))
    if bad.size:
        k = int(bad[0])
        raise SingularityError(f"sample {k}: the rods' wrenches are singular at pose "
                               f"{np.round(X[k], 6).tolist()}")
    return F


def leg_forces_sample(model: Model, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray, work: np.ndarray,
                      out: np.ndarray, check: bool = True) -> float:
    """Motor torques of one sample into ``out`` (6,), with a caller's scratch ``work`` (:data:`WORK_SIZE`);
    returns ``det J_w``. ``check=True``: NaN or infinite values or another shape raise
    :class:`~motionbase.errors.InputError`, a pose outside the workspace of the forces
    :class:`~motionbase.errors.OutsideWorkspaceError`, singular wrenches
    :class:`~motionbase.errors.SingularityError`; ``check=False`` is the bare kernel."""
    if check:
        from .kinematics import check_forces_workspace, pose_text

        x, dx, ddx = (as_sample(nm, a, 6, DOF_NAMES) for nm, a in (("x", x), ("dx", dx), ("ddx", ddx)))
        if np.ndim(work) != 1 or np.size(work) < WORK_SIZE or np.shape(out) != (6,):
            raise InputError(f"expected out of shape (6,) and work of ({WORK_SIZE},), got {np.shape(out)}, "
                             f"{np.shape(work)}")
        check_forces_workspace(model.params, x[None], label="x", first=None, check=False)
    det = _forces_r6(model.theta, x, dx, ddx, math.sin(x[3]), math.cos(x[3]), math.sin(x[4]), math.cos(x[4]),
                     math.sin(x[5]), math.cos(x[5]), work, out)
    if check and not (abs(det) > 1e-12 and np.isfinite(out).all()):
        raise SingularityError(f"x ({pose_text(x)}): the rods' wrenches are singular")
    return det


def inside_batch(model: Model, lim: np.ndarray, X, check: bool = True) -> np.ndarray:
    """Whether each pose of ``X`` (N, 6) is inside every pose limit of ``lim`` (:func:`build_limits`)."""
    X = _rows(X, None, "X", check)
    ok = np.empty(X.shape[0], np.bool_)
    _inside_many(model.theta, lim, X, np.empty(WORK_SIZE), ok)
    return ok
