"""Compiled leg forces and pose limits of the Stewart platform, for loops, guards and sweeps.

Same machine and equations as :func:`.kinematics.leg_forces` (virtual power over the 13 bodies),
evaluated body by body in closed form and compiled with numba, in the Pinocchio style: an
immutable :class:`Model` (the packed vector ``theta``, offsets named below) built once from
:class:`~.params.StewartParameters`, and plain functions that allocate nothing per sample.

**Leg forces.** With ``G_i = dA_i/dx = [I, -[r_i]x E]`` (``E`` the Euler-rate map,
:func:`.kinematics.omega_map`) and ``J`` rows ``[e_i^T, (r_i x e_i)^T E]``, the virtual-power balance
``J^T f = N_x^T w`` (the paper's eq. 34 for this machine) reads, after cancelling ``E^T``,

    ``sum_i f_i e_i = F_P + sum_i F_Ai``,  ``sum_i f_i r_i x e_i = n_P + sum_i r_i x F_Ai``,

a 6 x 6 system ``W f = w`` (columns of ``W`` the legs' unit wrenches about ``M``). ``F_P = m (a_G - g)``
and ``n_P = R (I a_l + w_l x I w_l) + r_G x F_P`` are the platform's Newton-Euler wrench about ``M``;
``F_Ai`` is the force at the tip equivalent to leg ``i``'s two links
(:func:`motionbase.machines.ups._leg_tip_force`, shared with the paper's machine). One sample
(:func:`leg_forces_sample`, the guard's kernel) solves ``W f = w`` by Gaussian elimination with
partial pivoting; the batch (:func:`leg_forces_batch`) by Cholesky on the normal equations, written
out as straight-line code that LLVM vectorises (:func:`_forces_soa`).

**Pose limits** (:func:`_pose_ok`): those of :mod:`.workspace` (``docs/model.md``): heave range,
attitude, per leg stroke and the two joint cones, the 15 pairs of leg axes at least ``legs.diameter``
apart, and the homogeneous Jacobian's condition number ``sqrt(lambda_max / lambda_min)`` of ``J~^T J~``
(cyclic Jacobi on the 6 x 6 Gram matrix) below ``geometry.singular_cond``; a bound that costs one
elimination, ``cond_2 <= ||J~||_F^6 / (5^(5/2) |det J~|)``, settles the poses well inside first.

**Checks** (``check=True``, the default): NaN or infinite inputs raise
:class:`~motionbase.errors.InputError` naming the argument and coordinate; the leg forces
(:func:`leg_forces_sample`, :func:`leg_forces_batch`) are refused with
:class:`~motionbase.errors.OutsideWorkspaceError` outside ``geometry.heave_range`` or the attitude
range and at or beyond a singularity (:func:`.workspace.check_forces_workspace`, compiled: in the
one-sample kernel, after the forces, from the ``det W`` it already has; in the batch a second
vectorised loop, ``det W`` by Laplace; the exact condition number only where the bound does not
settle it). The limits it needs are packed in :attr:`Model.checks`. ``check=False`` skips the checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ...errors import InputError, OutsideWorkspaceError, SingularityError, as_samples, nonfinite_text
from ..ups import (
    _JIT,
    _apply,
    _cross,
    _leg_joint_rates,
    _leg_tip_force,
    _segment_distance,
    _sincos,
    _sym_moment,
)
from .params import DOF_NAMES, StewartParameters

__all__ = ["Model", "build_model", "build_limits", "leg_forces_batch", "forces_unchecked",
           "leg_forces_sample", "inside_batch", "evaluate", "WORK_SIZE"]

# layout of the flat model vector
_B, _MPT = 0, 18                # base points b_i (6 x 3), platform points Mp_i (6 x 3), rows = legs
_MP, _RS, _IP = 36, 37, 40      # platform mass, centre of mass r* (3), inertia about it (3 x 3)
_M1, _L1, _M2, _L2, _I12 = 49, 50, 51, 52, 53   # link masses, com distances, I_lower + I_upper (3 x 3)
_G = 62                         # gravity vector (3)
_SIZE = 65

# layout of the flat limit vector
_HLO, _HHI, _ATT, _QLO, _QHI, _CBASE, _CPLAT, _DIAM, _COND, _L, _VMAX, _FLO, _FHI = range(13)
_LIMSIZE = 13
_SIGN = 13                      # Model.checks: a limit vector (the pose test's), then the branch sign

# layout of the scratch vector
_W_W = 0         # the augmented system [W | w] (6 x 7, row-major)
_W_Q = 42        # leg lengths (6)
_W_DQ = 48       # leg rates (6)
_W_A = 54        # tips A_i (6 x 3)
_W_E = 72        # unit leg axes e_i (6 x 3)
_W_H = 90        # the homogeneous Jacobian J~ (6 x 6), then its Gram matrix
_W_G = 126       # Gram matrix J~^T J~ (6 x 6), diagonalised in place
WORK_SIZE = 162


@dataclass(frozen=True, eq=False)
class Model:
    """The Stewart platform as a flat float vector for the compiled kernels (immutable); ``checks`` the
    limits of the checked kernels' pose test (a limit vector with the heave range, the attitude range,
    :data:`~.workspace.FORCES_SINGULAR_COND` and ``L``, the others open; then the neutral pose's
    assembly branch), from ``params`` unless given."""

    params: StewartParameters
    theta: np.ndarray
    checks: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.checks is None:
            object.__setattr__(self, "checks", _checks_of(self.params))


def _checks_of(sp: StewartParameters) -> np.ndarray:
    """The pose test's limits (:func:`.workspace.check_forces_workspace`'s, for the compiled kernels)."""
    from .workspace import FORCES_SINGULAR_COND, HEAVE_TOLERANCE, branch_sign

    lim = np.empty(_LIMSIZE + 1)
    lim[:_LIMSIZE] = build_limits(sp, 0.0)
    lo, hi = sp.heave_range
    tol = HEAVE_TOLERANCE * (hi - lo)
    lim[_HLO], lim[_HHI] = lo - tol, hi + tol
    lim[_QLO], lim[_QHI], lim[_CBASE], lim[_CPLAT], lim[_DIAM] = -np.inf, np.inf, -2.0, -2.0, -1.0
    lim[_VMAX], lim[_FLO], lim[_FHI] = np.inf, -np.inf, np.inf
    lim[_COND] = FORCES_SINGULAR_COND
    lim[_SIGN] = branch_sign(sp)
    lim.flags.writeable = False
    return lim


def build_model(sp: StewartParameters) -> Model:
    """Pack ``sp`` for the compiled kernels (done once; the kernels never read ``sp``)."""
    P = sp.shared
    th = np.zeros(_SIZE)
    th[_B:_B + 18] = sp.base_points.ravel()
    th[_MPT:_MPT + 18] = sp.platform_points.ravel()
    th[_MP] = P.platform_mass
    th[_RS:_RS + 3] = P.platform_com
    th[_IP:_IP + 9] = np.asarray(P.platform_inertia, float).ravel()
    th[_M1], th[_L1], th[_M2], th[_L2] = P.lower_mass, P.lower_com, P.upper_mass, P.upper_com
    th[_I12:_I12 + 9] = (np.asarray(P.lower_inertia, float) + np.asarray(P.upper_inertia, float)).ravel()
    th[_G:_G + 3] = P.gravity_vector
    th.flags.writeable = False
    return Model(sp, th)


def _shrink(lo: float, hi: float, margin: float) -> tuple[float, float]:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return lo, hi
    w = margin * (hi - lo)
    return lo + w, hi - w


def build_limits(sp: StewartParameters, margin: float = 0.0) -> np.ndarray:
    """The packed limit vector, every limit tightened by ``margin``: ranges (heave, stroke, force)
    lose ``margin`` of their width at each end, the cones, the attitude range and ``singular_cond``
    a share ``margin`` of their value, ``diameter`` grows by it, ``speed_max`` shrinks by it. A limit
    the file does not give is open (infinite)."""
    if not 0.0 <= margin < 0.5:
        raise ValueError(f"the safety margin must be from 0 to 0.5, got {margin:g}")
    P = sp.shared
    lim = np.empty(_LIMSIZE)
    lim[_HLO], lim[_HHI] = _shrink(*sp.heave_range, margin)
    lim[_ATT] = 0.5 * math.pi * (1.0 - margin)
    lim[_QLO], lim[_QHI] = _shrink(*(P.length_range if P.length_range is not None else (-np.inf, np.inf)),
                                   margin)
    lim[_CBASE] = (math.cos(math.radians(P.base_cone_deg) * (1 - margin))
                   if P.base_cone_deg is not None else -2.0)
    lim[_CPLAT] = (math.cos(math.radians(P.platform_cone_deg) * (1 - margin))
                   if P.platform_cone_deg is not None else -2.0)
    lim[_DIAM] = P.diameter * (1.0 + margin) if P.diameter is not None else -1.0
    lim[_COND] = max(1.0 + 1e-9, P.singular_cond * (1.0 - margin))
    lim[_L] = sp.platform_radius
    lim[_VMAX] = P.speed_max * (1.0 - margin) if P.speed_max is not None else np.inf
    lim[_FLO], lim[_FHI] = _shrink(*(P.force_range if P.force_range is not None else (-np.inf, np.inf)),
                                   margin)
    lim.flags.writeable = False
    return lim


# ---------------------------------------------------------------------------
# compiled kernels
# ---------------------------------------------------------------------------
@nb.njit(**_JIT, inline="always")
def _rotation6(sr, cr, sp, cp, sy, cy):
    """``R = Rz(yaw) Rx(roll) Ry(pitch)``, row by row as a 9-tuple."""
    return (cy * cp - sy * sr * sp, -sy * cr, cy * sp + sy * sr * cp,
            sy * cp + cy * sr * sp, cy * cr, sy * sp - cy * sr * cp,
            -cr * sp, sr, cr * cp)



@nb.njit(**_JIT, inline="always")
def _euler_row(m0, m1, m2, sr, cr, sy, cy):
    """``m^T E``: the rotational half ``dq_i/dtheta`` of a Jacobian row from ``m = r_i x e_i``, with
    ``E``'s columns ``(cy, sy, 0)``, ``(-sy cr, cy cr, sr)``, ``(0, 0, 1)`` (:func:`.kinematics.omega_map`).
    """
    return m0 * cy + m1 * sy, -m0 * sy * cr + m1 * cy * cr + m2 * sr, m2


@nb.njit(**_JIT, inline="always")
def _leg6(th, i, R, x):
    """Leg ``i`` at pose ``x`` with rotation ``R``: ``r_i = R Mp_i``, the tip ``A_i = p + r_i``, the
    length ``q_i = |A_i - b_i|`` and the unit axis ``e_i`` (docs/model.md)."""
    r0, r1, r2 = _apply(R, th[_MPT + 3 * i], th[_MPT + 3 * i + 1], th[_MPT + 3 * i + 2])
    p0, p1, p2 = x[0] + r0, x[1] + r1, x[2] + r2
    d0, d1, d2 = p0 - th[_B + 3 * i], p1 - th[_B + 3 * i + 1], p2 - th[_B + 3 * i + 2]
    q = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    return r0, r1, r2, p0, p1, p2, q, d0 / q, d1 / q, d2 / q


@nb.njit(**_JIT, inline="always")
def _tip6(w0, w1, w2, b0, b1, b2, r0, r1, r2, dx):
    """The motion of a point ``p + r`` of the platform (a leg's tip, its centre of mass): its velocity
    ``v = dp + omega x r`` and the part of its acceleration the linear one does not give,
    ``b x r + omega x (omega x r)``, where ``b`` is ``domega`` with or without its ``E ddtheta`` term
    (the caller adds ``ddp``)."""
    t0, t1, t2 = _cross(w0, w1, w2, r0, r1, r2)
    u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
    k0, k1, k2 = _cross(b0, b1, b2, r0, r1, r2)
    return dx[0] + t0, dx[1] + t1, dx[2] + t2, k0 + u0, k1 + u1, k2 + u2


@nb.njit(**_JIT)
def _solve6(A, f):
    """Solve the augmented system ``A = [W | w]`` (6 x 7, row-major, overwritten) for ``f`` (6,) by
    Gaussian elimination with partial pivoting; returns ``det W`` (0 when singular)."""
    det = 1.0
    for k in range(6):
        p, big = k, abs(A[7 * k + k])
        for i in range(k + 1, 6):
            v = abs(A[7 * i + k])
            if v > big:
                p, big = i, v
        if not big > 0.0:
            for i in range(6):
                f[i] = np.nan
            return 0.0
        if p != k:
            det = -det
            for j in range(k, 7):
                A[7 * k + j], A[7 * p + j] = A[7 * p + j], A[7 * k + j]
        piv = A[7 * k + k]
        det *= piv
        for i in range(k + 1, 6):
            c = A[7 * i + k] / piv
            for j in range(k + 1, 7):
                A[7 * i + j] -= c * A[7 * k + j]
    for i in range(5, -1, -1):
        s = A[7 * i + 6]
        for j in range(i + 1, 6):
            s -= A[7 * i + j] * f[j]
        f[i] = s / A[7 * i + i]
    return det


@nb.njit(**_JIT)
def _forces6(th, x, dx, ddx, sr, cr, sp, cp, sy, cy, work, f):
    """Leg forces ``f`` (6,) at ``x, dx, ddx`` (6,) each, given the sines and cosines of roll, pitch
    and yaw (module docstring); leaves the leg lengths, rates, tips and axes in ``work``; returns
    ``det W``."""
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    dr, dp, dy = dx[3], dx[4], dx[5]
    # omega = E dtheta, domega = E ddtheta + dE dtheta (E's columns (cy, sy, 0), (-sy cr, cy cr, sr), Z0)
    e10, e11, e12 = -sy * cr, cy * cr, sr
    w0, w1, w2 = dr * cy + dp * e10, dr * sy + dp * e11, dp * e12 + dy
    c0, c1, c2 = _cross(dr * cy, dr * sy, dy, e10, e11, e12)
    a0 = ddx[3] * cy + ddx[4] * e10 - dr * dy * sy + dp * c0
    a1 = ddx[3] * sy + ddx[4] * e11 + dr * dy * cy + dp * c1
    a2 = ddx[4] * e12 + ddx[5] + dp * c2
    g0, g1, g2 = th[_G], th[_G + 1], th[_G + 2]
    # platform: Newton-Euler wrench about M
    m = th[_MP]
    rg0, rg1, rg2 = _apply(R, th[_RS], th[_RS + 1], th[_RS + 2])
    _, _, _, b0, b1, b2 = _tip6(w0, w1, w2, a0, a1, a2, rg0, rg1, rg2, dx)   # the centre of mass's
    F0, F1, F2 = m * (ddx[0] + b0 - g0), m * (ddx[1] + b1 - g1), m * (ddx[2] + b2 - g2)
    wl0, wl1, wl2 = R[0] * w0 + R[3] * w1 + R[6] * w2, R[1] * w0 + R[4] * w1 + R[7] * w2, \
        R[2] * w0 + R[5] * w1 + R[8] * w2
    al0, al1, al2 = R[0] * a0 + R[3] * a1 + R[6] * a2, R[1] * a0 + R[4] * a1 + R[7] * a2, \
        R[2] * a0 + R[5] * a1 + R[8] * a2
    nl0, nl1, nl2 = _sym_moment((th[_IP], th[_IP + 1], th[_IP + 2], th[_IP + 4], th[_IP + 5], th[_IP + 8]),
                                wl0, wl1, wl2, al0, al1, al2)
    n0, n1, n2 = _apply(R, nl0, nl1, nl2)
    y0, y1, y2 = _cross(rg0, rg1, rg2, F0, F1, F2)
    n0, n1, n2 = n0 + y0, n1 + y1, n2 + y2
    P = (th[_M1], th[_L1], th[_M2], th[_L2], th[_I12], th[_I12 + 1], th[_I12 + 2], th[_I12 + 4],
         th[_I12 + 5], th[_I12 + 8], g0, g1, g2)
    A = work
    for i in range(6):
        r0, r1, r2, p0, p1, p2, q, ex, ey, ez = _leg6(th, i, R, x)
        va0, va1, va2, b0, b1, b2 = _tip6(w0, w1, w2, a0, a1, a2, r0, r1, r2, dx)
        aa0, aa1, aa2 = ddx[0] + b0, ddx[1] + b1, ddx[2] + b2
        FA0, FA1, FA2 = _leg_tip_force(q, ex, ey, ez, va0, va1, va2, aa0, aa1, aa2, P)
        F0, F1, F2 = F0 + FA0, F1 + FA1, F2 + FA2
        y0, y1, y2 = _cross(r0, r1, r2, FA0, FA1, FA2)
        n0, n1, n2 = n0 + y0, n1 + y1, n2 + y2
        m0, m1, m2 = _cross(r0, r1, r2, ex, ey, ez)
        A[_W_W + i], A[_W_W + 7 + i], A[_W_W + 14 + i] = ex, ey, ez
        A[_W_W + 21 + i], A[_W_W + 28 + i], A[_W_W + 35 + i] = m0, m1, m2
        work[_W_Q + i] = q
        work[_W_DQ + i] = ex * va0 + ey * va1 + ez * va2
        work[_W_A + 3 * i], work[_W_A + 3 * i + 1], work[_W_A + 3 * i + 2] = p0, p1, p2
        work[_W_E + 3 * i], work[_W_E + 3 * i + 1], work[_W_E + 3 * i + 2] = ex, ey, ez
    A[_W_W + 6], A[_W_W + 13], A[_W_W + 20] = F0, F1, F2
    A[_W_W + 27], A[_W_W + 34], A[_W_W + 41] = n0, n1, n2
    return _solve6(A[_W_W:_W_W + 42], f)


@nb.njit(**_JIT, inline="always")
def _normal_solve6(c0, c1, c2, c3, c4, c5, w):
    """``W f = w`` for ``W``'s columns ``c_i`` (6-tuples) by Cholesky on the normal equations
    ``(W^T W) f = W^T w``, written out (straight-line code, no pivoting, so that a loop over samples
    vectorises); returns ``f`` and ``|det W| = prod l_ii``."""
    c0_0, c0_1, c0_2, c0_3, c0_4, c0_5 = c0
    c1_0, c1_1, c1_2, c1_3, c1_4, c1_5 = c1
    c2_0, c2_1, c2_2, c2_3, c2_4, c2_5 = c2
    c3_0, c3_1, c3_2, c3_3, c3_4, c3_5 = c3
    c4_0, c4_1, c4_2, c4_3, c4_4, c4_5 = c4
    c5_0, c5_1, c5_2, c5_3, c5_4, c5_5 = c5
    w0, w1, w2, w3, w4, w5 = w
    g00 = c0_0 * c0_0 + c0_1 * c0_1 + c0_2 * c0_2 + c0_3 * c0_3 + c0_4 * c0_4 + c0_5 * c0_5
    g10 = c1_0 * c0_0 + c1_1 * c0_1 + c1_2 * c0_2 + c1_3 * c0_3 + c1_4 * c0_4 + c1_5 * c0_5
    g11 = c1_0 * c1_0 + c1_1 * c1_1 + c1_2 * c1_2 + c1_3 * c1_3 + c1_4 * c1_4 + c1_5 * c1_5
    g20 = c2_0 * c0_0 + c2_1 * c0_1 + c2_2 * c0_2 + c2_3 * c0_3 + c2_4 * c0_4 + c2_5 * c0_5
    g21 = c2_0 * c1_0 + c2_1 * c1_1 + c2_2 * c1_2 + c2_3 * c1_3 + c2_4 * c1_4 + c2_5 * c1_5
    g22 = c2_0 * c2_0 + c2_1 * c2_1 + c2_2 * c2_2 + c2_3 * c2_3 + c2_4 * c2_4 + c2_5 * c2_5
    g30 = c3_0 * c0_0 + c3_1 * c0_1 + c3_2 * c0_2 + c3_3 * c0_3 + c3_4 * c0_4 + c3_5 * c0_5
    g31 = c3_0 * c1_0 + c3_1 * c1_1 + c3_2 * c1_2 + c3_3 * c1_3 + c3_4 * c1_4 + c3_5 * c1_5
    g32 = c3_0 * c2_0 + c3_1 * c2_1 + c3_2 * c2_2 + c3_3 * c2_3 + c3_4 * c2_4 + c3_5 * c2_5
    g33 = c3_0 * c3_0 + c3_1 * c3_1 + c3_2 * c3_2 + c3_3 * c3_3 + c3_4 * c3_4 + c3_5 * c3_5
    g40 = c4_0 * c0_0 + c4_1 * c0_1 + c4_2 * c0_2 + c4_3 * c0_3 + c4_4 * c0_4 + c4_5 * c0_5
    g41 = c4_0 * c1_0 + c4_1 * c1_1 + c4_2 * c1_2 + c4_3 * c1_3 + c4_4 * c1_4 + c4_5 * c1_5
    g42 = c4_0 * c2_0 + c4_1 * c2_1 + c4_2 * c2_2 + c4_3 * c2_3 + c4_4 * c2_4 + c4_5 * c2_5
    g43 = c4_0 * c3_0 + c4_1 * c3_1 + c4_2 * c3_2 + c4_3 * c3_3 + c4_4 * c3_4 + c4_5 * c3_5
    g44 = c4_0 * c4_0 + c4_1 * c4_1 + c4_2 * c4_2 + c4_3 * c4_3 + c4_4 * c4_4 + c4_5 * c4_5
    g50 = c5_0 * c0_0 + c5_1 * c0_1 + c5_2 * c0_2 + c5_3 * c0_3 + c5_4 * c0_4 + c5_5 * c0_5
    g51 = c5_0 * c1_0 + c5_1 * c1_1 + c5_2 * c1_2 + c5_3 * c1_3 + c5_4 * c1_4 + c5_5 * c1_5
    g52 = c5_0 * c2_0 + c5_1 * c2_1 + c5_2 * c2_2 + c5_3 * c2_3 + c5_4 * c2_4 + c5_5 * c2_5
    g53 = c5_0 * c3_0 + c5_1 * c3_1 + c5_2 * c3_2 + c5_3 * c3_3 + c5_4 * c3_4 + c5_5 * c3_5
    g54 = c5_0 * c4_0 + c5_1 * c4_1 + c5_2 * c4_2 + c5_3 * c4_3 + c5_4 * c4_4 + c5_5 * c4_5
    g55 = c5_0 * c5_0 + c5_1 * c5_1 + c5_2 * c5_2 + c5_3 * c5_3 + c5_4 * c5_4 + c5_5 * c5_5
    y0 = c0_0 * w0 + c0_1 * w1 + c0_2 * w2 + c0_3 * w3 + c0_4 * w4 + c0_5 * w5
    y1 = c1_0 * w0 + c1_1 * w1 + c1_2 * w2 + c1_3 * w3 + c1_4 * w4 + c1_5 * w5
    y2 = c2_0 * w0 + c2_1 * w1 + c2_2 * w2 + c2_3 * w3 + c2_4 * w4 + c2_5 * w5
    y3 = c3_0 * w0 + c3_1 * w1 + c3_2 * w2 + c3_3 * w3 + c3_4 * w4 + c3_5 * w5
    y4 = c4_0 * w0 + c4_1 * w1 + c4_2 * w2 + c4_3 * w3 + c4_4 * w4 + c4_5 * w5
    y5 = c5_0 * w0 + c5_1 * w1 + c5_2 * w2 + c5_3 * w3 + c5_4 * w4 + c5_5 * w5
    l00 = math.sqrt(g00)
    l10 = (g10) / l00
    l11 = math.sqrt(g11 - l10 * l10)
    l20 = (g20) / l00
    l21 = (g21 - l20 * l10) / l11
    l22 = math.sqrt(g22 - l20 * l20 - l21 * l21)
    l30 = (g30) / l00
    l31 = (g31 - l30 * l10) / l11
    l32 = (g32 - l30 * l20 - l31 * l21) / l22
    l33 = math.sqrt(g33 - l30 * l30 - l31 * l31 - l32 * l32)
    l40 = (g40) / l00
    l41 = (g41 - l40 * l10) / l11
    l42 = (g42 - l40 * l20 - l41 * l21) / l22
    l43 = (g43 - l40 * l30 - l41 * l31 - l42 * l32) / l33
    l44 = math.sqrt(g44 - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43)
    l50 = (g50) / l00
    l51 = (g51 - l50 * l10) / l11
    l52 = (g52 - l50 * l20 - l51 * l21) / l22
    l53 = (g53 - l50 * l30 - l51 * l31 - l52 * l32) / l33
    l54 = (g54 - l50 * l40 - l51 * l41 - l52 * l42 - l53 * l43) / l44
    l55 = math.sqrt(g55 - l50 * l50 - l51 * l51 - l52 * l52 - l53 * l53 - l54 * l54)
    z0 = (y0) / l00
    z1 = (y1 - l10 * z0) / l11
    z2 = (y2 - l20 * z0 - l21 * z1) / l22
    z3 = (y3 - l30 * z0 - l31 * z1 - l32 * z2) / l33
    z4 = (y4 - l40 * z0 - l41 * z1 - l42 * z2 - l43 * z3) / l44
    z5 = (y5 - l50 * z0 - l51 * z1 - l52 * z2 - l53 * z3 - l54 * z4) / l55
    f5 = (z5) / l55
    f4 = (z4 - l54 * f5) / l44
    f3 = (z3 - l43 * f4 - l53 * f5) / l33
    f2 = (z2 - l32 * f3 - l42 * f4 - l52 * f5) / l22
    f1 = (z1 - l21 * f2 - l31 * f3 - l41 * f4 - l51 * f5) / l11
    f0 = (z0 - l10 * f1 - l20 * f2 - l30 * f3 - l40 * f4 - l50 * f5) / l00
    return f0, f1, f2, f3, f4, f5, l00 * l11 * l22 * l33 * l44 * l55



@nb.njit(**_JIT, inline="always")
def _leg_scalar(b0, b1, b2, m0, m1, m2, p0, p1, p2, R, w0, w1, w2, a0, a1, a2, v0, v1, v2, c0, c1, c2, P,
                inv_l):
    """Leg ``i`` at one sample: its unit wrench about ``M`` (``e``, ``r x e / L``) as a column of ``W``,
    and its links' tip force ``F_A`` with its moment ``r x F_A / L`` (``v``, ``c``: the platform
    origin's velocity and acceleration)."""
    r0, r1, r2 = _apply(R, m0, m1, m2)
    d0, d1, d2 = p0 + r0 - b0, p1 + r1 - b1, p2 + r2 - b2
    q = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    ex, ey, ez = d0 / q, d1 / q, d2 / q
    t0, t1, t2 = _cross(w0, w1, w2, r0, r1, r2)
    u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
    k0, k1, k2 = _cross(a0, a1, a2, r0, r1, r2)
    FA0, FA1, FA2 = _leg_tip_force(q, ex, ey, ez, v0 + t0, v1 + t1, v2 + t2, c0 + k0 + u0, c1 + k1 + u1,
                                   c2 + k2 + u2, P)
    y0, y1, y2 = _cross(r0, r1, r2, FA0, FA1, FA2)
    z0, z1, z2 = _cross(r0, r1, r2, ex, ey, ez)
    column = (ex, ey, ez, z0 * inv_l, z1 * inv_l, z2 * inv_l)
    return column, (FA0, FA1, FA2, y0 * inv_l, y1 * inv_l, y2 * inv_l)


@nb.njit(**_JIT)
def _unpack(th):
    """The model vector as scalar tuples for the per-sample code (no arrays inside the sample loop, so
    that the loop vectorises): base points (18), platform points (18), the platform's mass, centre
    of mass, inertia (6, symmetric) and gravity (13), the legs' (13, as :func:`_leg_tip_force`)."""
    B = (th[_B], th[_B + 1], th[_B + 2], th[_B + 3], th[_B + 4], th[_B + 5], th[_B + 6], th[_B + 7],
         th[_B + 8], th[_B + 9], th[_B + 10], th[_B + 11], th[_B + 12], th[_B + 13], th[_B + 14],
         th[_B + 15], th[_B + 16], th[_B + 17])
    M = (th[_MPT], th[_MPT + 1], th[_MPT + 2], th[_MPT + 3], th[_MPT + 4], th[_MPT + 5], th[_MPT + 6],
         th[_MPT + 7], th[_MPT + 8], th[_MPT + 9], th[_MPT + 10], th[_MPT + 11], th[_MPT + 12],
         th[_MPT + 13], th[_MPT + 14], th[_MPT + 15], th[_MPT + 16], th[_MPT + 17])
    Pp = (th[_MP], th[_RS], th[_RS + 1], th[_RS + 2], th[_IP], th[_IP + 1], th[_IP + 2], th[_IP + 4],
          th[_IP + 5], th[_IP + 8], th[_G], th[_G + 1], th[_G + 2])
    P = (th[_M1], th[_L1], th[_M2], th[_L2], th[_I12], th[_I12 + 1], th[_I12 + 2], th[_I12 + 4],
         th[_I12 + 5], th[_I12 + 8], th[_G], th[_G + 1], th[_G + 2])
    return B, M, Pp, P


@nb.njit(**_JIT)
def _forces_soa(th, IN):
    """Leg forces of N samples ``IN`` (18, N: rows ``x`` (6), ``dx`` (6), ``ddx`` (6)), as ``F`` (7 N,
    sample by sample: ``f1..f6, |det W~|``; ``W~``: the moment rows scaled by ``1 / L``,
    ``L = |Mp_1|``). The equations of
    :func:`_forces6` as one loop over samples of straight-line code over scalars (the model unpacked
    into tuples first, the six legs written out, ``W f = w`` by :func:`_normal_solve6`), which LLVM
    vectorises: the inputs by rows, the output allocated here and flat (one group of addresses),
    else LLVM's loop vectorizer gives up ("too many memory checks needed"; measured: scalar
    1.7 M samples/s, vectorised 6.0 M/s on 2000 samples). The normal equations square the condition
    number: near singular poses (``|det W~|`` small, which the caller checks) the forces lose accuracy."""
    B, M, Pp, P = _unpack(th)
    m, rs0, rs1, rs2, g0, g1, g2 = Pp[0], Pp[1], Pp[2], Pp[3], Pp[10], Pp[11], Pp[12]
    Ip = (Pp[4], Pp[5], Pp[6], Pp[7], Pp[8], Pp[9])
    inv_l = 1.0 / math.sqrt(M[0] * M[0] + M[1] * M[1] + M[2] * M[2])
    n = IN.shape[1]
    F = np.empty(7 * n)   # one flat output: forces of sample k at 7 k .. 7 k + 5, |det W~| at 7 k + 6
    for k in range(n):
        sr, cr = _sincos(IN[3, k])
        sp, cp = _sincos(IN[4, k])
        sy, cy = _sincos(IN[5, k])
        R = _rotation6(sr, cr, sp, cp, sy, cy)
        dr, dp, dy = IN[9, k], IN[10, k], IN[11, k]
        e10, e11, e12 = -sy * cr, cy * cr, sr
        w0, w1, w2 = dr * cy + dp * e10, dr * sy + dp * e11, dp * e12 + dy
        h0, h1, h2 = _cross(dr * cy, dr * sy, dy, e10, e11, e12)
        a0 = IN[15, k] * cy + IN[16, k] * e10 - dr * dy * sy + dp * h0
        a1 = IN[15, k] * sy + IN[16, k] * e11 + dr * dy * cy + dp * h1
        a2 = IN[16, k] * e12 + IN[17, k] + dp * h2
        p0, p1, p2 = IN[0, k], IN[1, k], IN[2, k]
        v0, v1, v2 = IN[6, k], IN[7, k], IN[8, k]
        c0, c1, c2 = IN[12, k], IN[13, k], IN[14, k]
        rg0, rg1, rg2 = _apply(R, rs0, rs1, rs2)
        t0, t1, t2 = _cross(w0, w1, w2, rg0, rg1, rg2)
        u0, u1, u2 = _cross(w0, w1, w2, t0, t1, t2)
        k0, k1, k2 = _cross(a0, a1, a2, rg0, rg1, rg2)
        F0, F1, F2 = m * (c0 + k0 + u0 - g0), m * (c1 + k1 + u1 - g1), m * (c2 + k2 + u2 - g2)
        wl0, wl1, wl2 = R[0] * w0 + R[3] * w1 + R[6] * w2, R[1] * w0 + R[4] * w1 + R[7] * w2, \
            R[2] * w0 + R[5] * w1 + R[8] * w2
        al0, al1, al2 = R[0] * a0 + R[3] * a1 + R[6] * a2, R[1] * a0 + R[4] * a1 + R[7] * a2, \
            R[2] * a0 + R[5] * a1 + R[8] * a2
        nl0, nl1, nl2 = _sym_moment(Ip, wl0, wl1, wl2, al0, al1, al2)
        n0, n1, n2 = _apply(R, nl0, nl1, nl2)
        y0, y1, y2 = _cross(rg0, rg1, rg2, F0, F1, F2)
        W, S = _leg_scalar(B[0], B[1], B[2], M[0], M[1], M[2], p0, p1, p2, R, w0, w1, w2, a0, a1, a2,
                           v0, v1, v2, c0, c1, c2, P, inv_l)
        W1, S1 = _leg_scalar(B[3], B[4], B[5], M[3], M[4], M[5], p0, p1, p2, R, w0, w1, w2, a0, a1, a2,
                             v0, v1, v2, c0, c1, c2, P, inv_l)
        W2, S2 = _leg_scalar(B[6], B[7], B[8], M[6], M[7], M[8], p0, p1, p2, R, w0, w1, w2, a0, a1, a2,
                             v0, v1, v2, c0, c1, c2, P, inv_l)
        W3, S3 = _leg_scalar(B[9], B[10], B[11], M[9], M[10], M[11], p0, p1, p2, R, w0, w1, w2, a0, a1,
                             a2, v0, v1, v2, c0, c1, c2, P, inv_l)
        W4, S4 = _leg_scalar(B[12], B[13], B[14], M[12], M[13], M[14], p0, p1, p2, R, w0, w1, w2, a0, a1,
                             a2, v0, v1, v2, c0, c1, c2, P, inv_l)
        W5, S5 = _leg_scalar(B[15], B[16], B[17], M[15], M[16], M[17], p0, p1, p2, R, w0, w1, w2, a0, a1,
                             a2, v0, v1, v2, c0, c1, c2, P, inv_l)
        rhs = (F0 + S[0] + S1[0] + S2[0] + S3[0] + S4[0] + S5[0],
               F1 + S[1] + S1[1] + S2[1] + S3[1] + S4[1] + S5[1],
               F2 + S[2] + S1[2] + S2[2] + S3[2] + S4[2] + S5[2],
               (n0 + y0) * inv_l + S[3] + S1[3] + S2[3] + S3[3] + S4[3] + S5[3],
               (n1 + y1) * inv_l + S[4] + S1[4] + S2[4] + S3[4] + S4[4] + S5[4],
               (n2 + y2) * inv_l + S[5] + S1[5] + S2[5] + S3[5] + S4[5] + S5[5])
        f0, f1, f2, f3, f4, f5, det = _normal_solve6(W, W1, W2, W3, W4, W5, rhs)
        F[7 * k + 0], F[7 * k + 1], F[7 * k + 2], F[7 * k + 3], F[7 * k + 4], F[7 * k + 5], F[7 * k + 6] = \
            f0, f1, f2, f3, f4, f5, det
    return F


@nb.njit(**_JIT)
def _geometry6(th, x, dx, sr, cr, sp, cp, sy, cy, work):
    """The legs at ``x`` (6,) moving at ``dx``: lengths ``q``, rates ``dq = e . (v + omega x r)``, tips
    ``A`` and unit axes ``e`` into ``work`` (as :func:`_forces6` leaves them, without the forces)."""
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    dr, dp = dx[3], dx[4]
    w0, w1, w2 = dr * cy - dp * sy * cr, dr * sy + dp * cy * cr, dp * sr + dx[5]
    for i in range(6):
        r0, r1, r2, p0, p1, p2, q, ex, ey, ez = _leg6(th, i, R, x)
        t0, t1, t2 = _cross(w0, w1, w2, r0, r1, r2)
        work[_W_Q + i] = q
        work[_W_DQ + i] = ex * (dx[0] + t0) + ey * (dx[1] + t1) + ez * (dx[2] + t2)
        work[_W_A + 3 * i], work[_W_A + 3 * i + 1], work[_W_A + 3 * i + 2] = p0, p1, p2
        work[_W_E + 3 * i], work[_W_E + 3 * i + 1], work[_W_E + 3 * i + 2] = ex, ey, ez


@nb.njit(**_JIT)
def _legs6(th, x, dx, q, dq, bias, J):
    """Leg lengths ``q``, rates ``dq = J dx``, the Jacobian ``J = dq/dx`` (6 x 6, rows ``[e_i^T, (r_i x
    e_i)^T E]``) and ``bias = ddq`` at ``ddx = 0``: ``ddq_i = e_i . a_A0 + (|v_A|^2 - dq_i^2) / q_i``, with
    ``a_A0 = dE dtheta x r_i + omega x (omega x r_i)`` the tip's acceleration at zero pose acceleration
    (the paper's eq. 9-11 for six legs; ``E`` of :func:`.kinematics.omega_map`)."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    dr, dp, dy = dx[3], dx[4], dx[5]
    e10, e11, e12 = -sy * cr, cy * cr, sr
    w0, w1, w2 = dr * cy + dp * e10, dr * sy + dp * e11, dp * e12 + dy
    c0, c1, c2 = _cross(dr * cy, dr * sy, dy, e10, e11, e12)
    a0, a1, a2 = -dr * dy * sy + dp * c0, dr * dy * cy + dp * c1, dp * c2   # dE dtheta
    for i in range(6):
        r0, r1, r2, _, _, _, qi, ex, ey, ez = _leg6(th, i, R, x)
        va0, va1, va2, b0, b1, b2 = _tip6(w0, w1, w2, a0, a1, a2, r0, r1, r2, dx)
        qd = ex * va0 + ey * va1 + ez * va2
        q[i], dq[i] = qi, qd
        bias[i] = ex * b0 + ey * b1 + ez * b2 + (va0 * va0 + va1 * va1 + va2 * va2 - qd * qd) / qi
        m0, m1, m2 = _cross(r0, r1, r2, ex, ey, ez)
        J[i, 0], J[i, 1], J[i, 2] = ex, ey, ez
        J[i, 3], J[i, 4], J[i, 5] = _euler_row(m0, m1, m2, sr, cr, sy, cy)



@nb.njit(**_JIT)
def _tree6(th, x, dx, ddx, q, v, a, order):
    """The opened tree's coordinates, rates and accelerations (:func:`.urdf.tree_state`) at one pose
    motion, into ``q, v, a`` (24,) at the indexes ``order`` (the pose's six joints in the pose's order,
    then each leg's ``alpha, beta``, actuator): the pose joints take the motion as it is, each leg
    ``alpha = atan2(e_y, e_x)``, ``beta = acos(e_z)`` of its axis and its length, with their rates from
    its tip's velocity and acceleration (:func:`motionbase.machines.ups._leg_joint_rates`)."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    dr, dp, dy = dx[3], dx[4], dx[5]
    e10, e11, e12 = -sy * cr, cy * cr, sr
    w0, w1, w2 = dr * cy + dp * e10, dr * sy + dp * e11, dp * e12 + dy
    c0, c1, c2 = _cross(dr * cy, dr * sy, dy, e10, e11, e12)
    b0 = ddx[3] * cy + ddx[4] * e10 - dr * dy * sy + dp * c0      # domega = E ddtheta + dE dtheta
    b1 = ddx[3] * sy + ddx[4] * e11 + dr * dy * cy + dp * c1
    b2 = ddx[4] * e12 + ddx[5] + dp * c2
    for j in range(6):
        q[order[j]], v[order[j]], a[order[j]] = x[j], dx[j], ddx[j]
    for i in range(6):
        r0, r1, r2, _, _, _, ql, ex, ey, ez = _leg6(th, i, R, x)
        va0, va1, va2, k0, k1, k2 = _tip6(w0, w1, w2, b0, b1, b2, r0, r1, r2, dx)
        rates = _leg_joint_rates(ql, ex, ey, ez, va0, va1, va2, ddx[0] + k0, ddx[1] + k1, ddx[2] + k2)
        ia, ib, iq = order[6 + 3 * i], order[7 + 3 * i], order[8 + 3 * i]
        q[ia], q[ib], q[iq] = math.atan2(ey, ex), math.acos(min(1.0, max(-1.0, ez))), ql
        v[ia], v[ib], v[iq] = rates[6], rates[7], rates[8]
        a[ia], a[ib], a[iq] = rates[17], rates[18], rates[19]


@nb.njit(**_JIT)
def _tree_partials6(th, x, dx, order, q, v, Phi, dvdx, work):
    """The tree's coordinates ``q`` (24,) and rates ``v`` at pose ``x`` moving at ``dx``, ``Phi =
    dq_tree/dx`` and ``dv_tree/dx`` at fixed ``dx`` (24, 6) each, for the analytical derivatives
    (:mod:`motionbase.machines.derivatives`, *the compiled route*): from the ``2 n`` tree states of
    :func:`_tree6` at ``w = dx +- s e_j``, ``ddx = 0`` (``v`` linear in ``w``, ``a`` quadratic:
    polarisation, exact but for rounding). ``work``: 4 x 24 + 12 floats. Returns whether every value is
    finite."""
    nt = q.shape[0]
    vp, ap, vm, am = work[0:nt], work[nt:2 * nt], work[2 * nt:3 * nt], work[3 * nt:4 * nt]
    w, z = work[4 * nt:4 * nt + 6], work[4 * nt + 6:4 * nt + 12]
    s = 1.0
    for j in range(6):
        s = max(s, abs(dx[j]))
        w[j], z[j] = dx[j], 0.0
    ok = True
    for j in range(6):
        w[j] = dx[j] + s
        _tree6(th, x, w, z, q, vp, ap, order)
        w[j] = dx[j] - s
        _tree6(th, x, w, z, q, vm, am, order)
        w[j] = dx[j]
        for i in range(nt):
            Phi[i, j] = (vp[i] - vm[i]) / (2.0 * s)
            dvdx[i, j] = (ap[i] - am[i]) / (4.0 * s)
            ok = ok and math.isfinite(Phi[i, j]) and math.isfinite(dvdx[i, j])
    _tree6(th, x, dx, z, q, v, ap, order)
    return ok


@nb.njit(**_JIT)
def _affine6(th, x, dx, f0, A, work):
    """``f = A ddx + f0``: ``f0 = f(x, dx, 0)`` and ``A e_j = f(x, dx, e_j) - f0``, seven
    :func:`_forces6` evaluations (the forces are affine in ``ddx``); ``work`` of :data:`WORK_SIZE` + 12.
    Returns ``det W``."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    e, col = work[WORK_SIZE:WORK_SIZE + 6], work[WORK_SIZE + 6:WORK_SIZE + 12]
    e[:] = 0.0
    det = _forces6(th, x, dx, e, sr, cr, sp, cp, sy, cy, work, f0)
    for j in range(6):
        e[j] = 1.0
        _forces6(th, x, dx, e, sr, cr, sp, cp, sy, cy, work, col)
        e[j] = 0.0
        for i in range(6):
            A[i, j] = col[i] - f0[i]
    return det


@nb.njit(**_JIT)
def _solve6_matrix(J, b, out, work):
    """``J out = b`` for a 6 x 6 ``J`` (kept) by :func:`_solve6` on a copy in ``work`` (42,); returns
    ``det J``."""
    for i in range(6):
        for j in range(6):
            work[7 * i + j] = J[i, j]
        work[7 * i + 6] = b[i]
    return _solve6(work, out)


@nb.njit(**_JIT)
def _fk6(th, qm, dqm, x, dx, J, work, tol, max_iter):
    """Forward kinematics: Newton on the leg lengths ``qm`` from the guess in ``x`` (updated in place),
    ``x <- x - J^-1 (q(x) - qm)`` until ``max |q(x) - qm| <= tol``; then ``dx = J^-1 dqm``. ``work`` of
    :data:`WORK_SIZE` + 12 at least. Returns the iterations, or -1 (not converged) / -2 (singular)."""
    q, dq, bias, r, step = work[0:6], work[6:12], work[12:18], work[18:24], work[24:30]
    aug, zero = work[30:72], work[72:78]
    zero[:] = 0.0
    it = 0
    while True:
        _legs6(th, x, zero, q, dq, bias, J)
        big = 0.0
        for i in range(6):
            r[i] = q[i] - qm[i]
            if not abs(r[i]) <= big:  # a NaN residual is never small
                big = abs(r[i])
        if big <= tol:
            break
        if it >= max_iter:
            return -1
        if not abs(_solve6_matrix(J, r, step, aug)) > 1e-12:
            return -2
        for i in range(6):
            x[i] -= step[i]
        it += 1
    if not abs(_solve6_matrix(J, dqm, dx, aug)) > 1e-12:
        return -2
    return it


@nb.njit(**_JIT)
def _homogeneous(lim, x, sr, cr, sy, cy, work):
    """``J~`` (6 x 6, row-major into ``work[_W_H:]``) from the leg axes and tips in ``work``: rows
    ``[e_i^T, (r_i x e_i)^T E / L]``; returns ``||J~||_F^2``."""
    H = work[_W_H:_W_H + 36]
    inv_l = 1.0 / lim[_L]
    fro = 0.0
    for i in range(6):
        ex, ey, ez = work[_W_E + 3 * i], work[_W_E + 3 * i + 1], work[_W_E + 3 * i + 2]
        r0, r1, r2 = work[_W_A + 3 * i] - x[0], work[_W_A + 3 * i + 1] - x[1], work[_W_A + 3 * i + 2] - x[2]
        m0, m1, m2 = _cross(r0, r1, r2, ex, ey, ez)
        j3, j4, j5 = _euler_row(m0, m1, m2, sr, cr, sy, cy)
        h3, h4, h5 = j3 * inv_l, j4 * inv_l, j5 * inv_l
        H[6 * i], H[6 * i + 1], H[6 * i + 2] = ex, ey, ez
        H[6 * i + 3], H[6 * i + 4], H[6 * i + 5] = h3, h4, h5
        fro += ex * ex + ey * ey + ez * ez + h3 * h3 + h4 * h4 + h5 * h5
    return fro


#: ``5^(5/2)``: with ``T = ||J~||_F^2 >= sigma_max^2`` and ``prod sigma_i = |det J~|``, the other five
#: singular values' product is at most ``(T / 5)^(5/2)``, so ``cond_2 <= T^3 / (5^(5/2) |det J~|)``.
_BOUND = 5.0 ** 2.5


@nb.njit(**_JIT)
def _cond_bound(lim, x, sr, cr, sy, cy, work):
    """An upper bound of ``cond_2(J~)`` that costs one 6 x 6 elimination: ``T^3 / (5^(5/2) |det J~|)``
    (:data:`_BOUND`); ``inf`` when ``J~`` is singular. Leaves ``J~`` in ``work[_W_H:]``; overwrites the
    augmented system at ``work[_W_W:]`` (by :func:`_solve6`, after the forces have been solved)."""
    fro = _homogeneous(lim, x, sr, cr, sy, cy, work)
    A = work[_W_W:_W_W + 42]            # [J~ | 0] for _solve6 (the forces' system is spent by now)
    for i in range(6):
        for j in range(6):
            A[7 * i + j] = work[_W_H + 6 * i + j]
        A[7 * i + 6] = 0.0
    det = _solve6(A, work[_W_G:_W_G + 6])
    if det == 0.0:
        return np.inf
    return fro * fro * fro / (_BOUND * abs(det))


@nb.njit(**_JIT)
def _cond_below(lim, x, sr, cr, sy, cy, work):
    """Whether ``cond_2(J~) <= geometry.singular_cond``: the bound of :func:`_cond_bound` decides when
    it is below, the exact condition number (:func:`_cond`) otherwise."""
    if _cond_bound(lim, x, sr, cr, sy, cy, work) <= lim[_COND]:
        return True
    return _cond(lim, x, sr, cr, sy, cy, work) <= lim[_COND]


@nb.njit(**_JIT)
def _cond(lim, x, sr, cr, sy, cy, work):
    """``cond_2(J~)`` from the leg axes and tips in ``work``: ``J~`` rows ``[e_i^T, (r_i x e_i)^T E / L]``,
    the square root of the extreme eigenvalues' ratio of ``J~^T J~`` by cyclic Jacobi."""
    H, G = work[_W_H:_W_H + 36], work[_W_G:_W_G + 36]
    _homogeneous(lim, x, sr, cr, sy, cy, work)
    for a in range(6):
        for b in range(a, 6):
            s = 0.0
            for i in range(6):
                s += H[6 * i + a] * H[6 * i + b]
            G[6 * a + b] = s
            G[6 * b + a] = s
    for _ in range(30):
        off = 0.0
        for p in range(6):
            for q in range(p + 1, 6):
                off += G[6 * p + q] * G[6 * p + q]
        if off < 1e-30:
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
def _pose_ok(th, lim, x, sr, cr, sp, cp, sy, cy, work):
    """Whether the pose ``x`` is inside every pose limit of ``lim`` (module docstring), from the leg
    lengths, tips and axes that :func:`_forces6` left in ``work``."""
    if not (lim[_HLO] <= x[2] <= lim[_HHI]) or not (abs(x[3]) < lim[_ATT] and abs(x[4]) < lim[_ATT]):
        return False
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    nz0, nz1, nz2 = R[2], R[5], R[8]     # the platform normal R e_z
    for i in range(6):
        q = work[_W_Q + i]
        if not (lim[_QLO] <= q <= lim[_QHI]):
            return False
        ex, ey, ez = work[_W_E + 3 * i], work[_W_E + 3 * i + 1], work[_W_E + 3 * i + 2]
        if not ez >= lim[_CBASE] or not ex * nz0 + ey * nz1 + ez * nz2 >= lim[_CPLAT]:
            return False
    if lim[_DIAM] > 0.0:
        for i in range(6):
            for j in range(i + 1, 6):
                gap = _segment_distance(th[_B + 3 * i], th[_B + 3 * i + 1], th[_B + 3 * i + 2],
                                        work[_W_A + 3 * i], work[_W_A + 3 * i + 1], work[_W_A + 3 * i + 2],
                                        th[_B + 3 * j], th[_B + 3 * j + 1], th[_B + 3 * j + 2],
                                        work[_W_A + 3 * j], work[_W_A + 3 * j + 1], work[_W_A + 3 * j + 2])
                if not gap >= lim[_DIAM]:
                    return False
    return _cond_below(lim, x, sr, cr, sy, cy, work)


@nb.njit(**_JIT)
def evaluate(th, lim, x, dx, ddx, J, work, out):
    """The machine's evaluation kernel (:mod:`motionbase.machines`): leg lengths, rates and forces at
    ``(x, dx, ddx)`` into ``out`` (18,), the Jacobian ``J = dq/dx`` (6, 6; rows ``[e_i^T, (r_i x
    e_i)^T E]``) and the violated limits as a bit mask; ``work`` of :data:`WORK_SIZE`."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    f = out[12:18]
    det = _forces6(th, x, dx, ddx, sr, cr, sp, cp, sy, cy, work, f)
    bad = 0
    if not _pose_ok(th, lim, x, sr, cr, sp, cp, sy, cy, work):
        bad |= 1
    for i in range(6):
        ex, ey, ez = work[_W_E + 3 * i], work[_W_E + 3 * i + 1], work[_W_E + 3 * i + 2]
        m0, m1, m2 = _cross(work[_W_A + 3 * i] - x[0], work[_W_A + 3 * i + 1] - x[1],
                            work[_W_A + 3 * i + 2] - x[2], ex, ey, ez)
        J[i, 0], J[i, 1], J[i, 2] = ex, ey, ez
        J[i, 3], J[i, 4], J[i, 5] = _euler_row(m0, m1, m2, sr, cr, sy, cy)
        out[i] = work[_W_Q + i]
        dq = work[_W_DQ + i]
        out[6 + i] = dq
        if not abs(dq) <= lim[_VMAX]:
            bad |= 2
        if not (lim[_FLO] <= f[i] <= lim[_FHI]):
            bad |= 4
    if not abs(det) > 1e-12:
        bad |= 8
    return bad


@nb.njit(**_JIT)
def _inside_many(th, lim, X, work, ok):
    z = np.zeros(6)
    for k in range(X.shape[0]):
        x = X[k]
        sr, cr = math.sin(x[3]), math.cos(x[3])
        sp, cp = math.sin(x[4]), math.cos(x[4])
        sy, cy = math.sin(x[5]), math.cos(x[5])
        _geometry6(th, x, z, sr, cr, sp, cp, sy, cy, work)
        ok[k] = _pose_ok(th, lim, x, sr, cr, sp, cp, sy, cy, work)


# ---------------------------------------------------------------------------
# the checks, compiled (status: 0 fine; 1 heave, 2 attitude, 3 beyond a singularity, 4 at one, 5 the
# wrenches singular, 9 an array too short; 100 k + i a non-finite input)
# ---------------------------------------------------------------------------
_S_HEAVE, _S_ATTITUDE, _S_BRANCH, _S_COND, _S_SINGULAR, _S_SHAPE = 1, 2, 3, 4, 5, 9


@nb.njit(**_JIT)
def _bad_input6(a, code):
    """``code + i`` for the first non-finite ``a[i]`` of the six, else 0."""
    for i in range(6):
        if not math.isfinite(a[i]):
            return code + i
    return 0


@nb.njit(**_JIT)
def _pose_status6(lim, x, sr, cr, sy, cy, det, work):
    """The pose test (:func:`.workspace.check_forces_workspace`) at ``x`` from the leg axes and tips
    that :func:`_forces6` (or :func:`_geometry6`) left in ``work`` and ``det W`` (unscaled): 0 or the
    limit broken. ``det J~ = det W cos(roll) / L^3`` (``J~ = W^T diag(1, E / L)``, ``det E = cos(roll)``),
    so the bound of :func:`_cond_bound` costs no elimination here. ``lim``: ``Model.checks``."""
    if not (lim[_HLO] <= x[2] <= lim[_HHI]):
        return _S_HEAVE
    if not (abs(x[3]) < lim[_ATT] and abs(x[4]) < lim[_ATT]):
        return _S_ATTITUDE
    sign = lim[_SIGN]
    if not (det * sign > 0.0 if sign != 0.0 else abs(det) > 0.0):
        return _S_BRANCH
    fro = _homogeneous(lim, x, sr, cr, sy, cy, work)
    L = lim[_L]
    if fro * fro * fro <= _BOUND * lim[_COND] * abs(det * cr) / (L * L * L):
        return 0
    if _cond(lim, x, sr, cr, sy, cy, work) <= lim[_COND]:
        return 0
    return _S_COND


@nb.njit(**_JIT)
def _forces6_checked(th, ck, x, dx, ddx, work, f):
    """:func:`_forces6` behind the checks: ``(status, det W)``."""
    if x.shape[0] < 6 or dx.shape[0] < 6 or ddx.shape[0] < 6 or f.shape[0] < 6 or work.shape[0] < WORK_SIZE:
        return _S_SHAPE, 0.0
    s = _bad_input6(x, 100)
    if s == 0:
        s = _bad_input6(dx, 200)
    if s == 0:
        s = _bad_input6(ddx, 300)
    if s != 0:
        return s, 0.0
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    det = _forces6(th, x, dx, ddx, sr, cr, sp, cp, sy, cy, work, f)
    s = _pose_status6(ck, x, sr, cr, sy, cy, det, work)
    if s == 0 and not abs(det) > 1e-12:
        s = _S_SINGULAR
    return s, det


@nb.njit(**_JIT, inline="always")
def _leg_col(b0, b1, b2, m0, m1, m2, p0, p1, p2, R, sr, cr, sy, cy, il):
    """Leg ``i``'s column of ``W~`` (``e_i``, ``r_i x e_i / L``) and its share of ``||J~||_F^2``,
    ``1 + |(r_i x e_i)^T E|^2 / L^2``."""
    r0, r1, r2 = _apply(R, m0, m1, m2)
    d0, d1, d2 = p0 + r0 - b0, p1 + r1 - b1, p2 + r2 - b2
    q = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    ex, ey, ez = d0 / q, d1 / q, d2 / q
    z0, z1, z2 = _cross(r0, r1, r2, ex, ey, ez)
    j3, j4, j5 = _euler_row(z0, z1, z2, sr, cr, sy, cy)
    return (ex, ey, ez, z0 * il, z1 * il, z2 * il), 1.0 + (j3 * j3 + j4 * j4 + j5 * j5) * il * il


@nb.njit(**_JIT, inline="always")
def _det6(c0, c1, c2, c3, c4, c5):
    """``det W`` of the columns ``c_j`` (6-tuples) by Laplace along rows 0-2 against rows 3-5: 20 products
    of 3 x 3 minors, straight-line (no pivoting, no division: the loop over samples stays vectorised)."""
    a00, a01, a02, a03, a04, a05 = c0
    a10, a11, a12, a13, a14, a15 = c1
    a20, a21, a22, a23, a24, a25 = c2
    a30, a31, a32, a33, a34, a35 = c3
    a40, a41, a42, a43, a44, a45 = c4
    a50, a51, a52, a53, a54, a55 = c5
    t012 = a00 * (a11 * a22 - a21 * a12) - a10 * (a01 * a22 - a21 * a02) + a20 * (a01 * a12 - a11 * a02)
    b345 = a33 * (a44 * a55 - a54 * a45) - a43 * (a34 * a55 - a54 * a35) + a53 * (a34 * a45 - a44 * a35)
    t013 = a00 * (a11 * a32 - a31 * a12) - a10 * (a01 * a32 - a31 * a02) + a30 * (a01 * a12 - a11 * a02)
    b245 = a23 * (a44 * a55 - a54 * a45) - a43 * (a24 * a55 - a54 * a25) + a53 * (a24 * a45 - a44 * a25)
    t014 = a00 * (a11 * a42 - a41 * a12) - a10 * (a01 * a42 - a41 * a02) + a40 * (a01 * a12 - a11 * a02)
    b235 = a23 * (a34 * a55 - a54 * a35) - a33 * (a24 * a55 - a54 * a25) + a53 * (a24 * a35 - a34 * a25)
    t015 = a00 * (a11 * a52 - a51 * a12) - a10 * (a01 * a52 - a51 * a02) + a50 * (a01 * a12 - a11 * a02)
    b234 = a23 * (a34 * a45 - a44 * a35) - a33 * (a24 * a45 - a44 * a25) + a43 * (a24 * a35 - a34 * a25)
    t023 = a00 * (a21 * a32 - a31 * a22) - a20 * (a01 * a32 - a31 * a02) + a30 * (a01 * a22 - a21 * a02)
    b145 = a13 * (a44 * a55 - a54 * a45) - a43 * (a14 * a55 - a54 * a15) + a53 * (a14 * a45 - a44 * a15)
    t024 = a00 * (a21 * a42 - a41 * a22) - a20 * (a01 * a42 - a41 * a02) + a40 * (a01 * a22 - a21 * a02)
    b135 = a13 * (a34 * a55 - a54 * a35) - a33 * (a14 * a55 - a54 * a15) + a53 * (a14 * a35 - a34 * a15)
    t025 = a00 * (a21 * a52 - a51 * a22) - a20 * (a01 * a52 - a51 * a02) + a50 * (a01 * a22 - a21 * a02)
    b134 = a13 * (a34 * a45 - a44 * a35) - a33 * (a14 * a45 - a44 * a15) + a43 * (a14 * a35 - a34 * a15)
    t034 = a00 * (a31 * a42 - a41 * a32) - a30 * (a01 * a42 - a41 * a02) + a40 * (a01 * a32 - a31 * a02)
    b125 = a13 * (a24 * a55 - a54 * a25) - a23 * (a14 * a55 - a54 * a15) + a53 * (a14 * a25 - a24 * a15)
    t035 = a00 * (a31 * a52 - a51 * a32) - a30 * (a01 * a52 - a51 * a02) + a50 * (a01 * a32 - a31 * a02)
    b124 = a13 * (a24 * a45 - a44 * a25) - a23 * (a14 * a45 - a44 * a15) + a43 * (a14 * a25 - a24 * a15)
    t045 = a00 * (a41 * a52 - a51 * a42) - a40 * (a01 * a52 - a51 * a02) + a50 * (a01 * a42 - a41 * a02)
    b123 = a13 * (a24 * a35 - a34 * a25) - a23 * (a14 * a35 - a34 * a15) + a33 * (a14 * a25 - a24 * a15)
    t123 = a10 * (a21 * a32 - a31 * a22) - a20 * (a11 * a32 - a31 * a12) + a30 * (a11 * a22 - a21 * a12)
    b045 = a03 * (a44 * a55 - a54 * a45) - a43 * (a04 * a55 - a54 * a05) + a53 * (a04 * a45 - a44 * a05)
    t124 = a10 * (a21 * a42 - a41 * a22) - a20 * (a11 * a42 - a41 * a12) + a40 * (a11 * a22 - a21 * a12)
    b035 = a03 * (a34 * a55 - a54 * a35) - a33 * (a04 * a55 - a54 * a05) + a53 * (a04 * a35 - a34 * a05)
    t125 = a10 * (a21 * a52 - a51 * a22) - a20 * (a11 * a52 - a51 * a12) + a50 * (a11 * a22 - a21 * a12)
    b034 = a03 * (a34 * a45 - a44 * a35) - a33 * (a04 * a45 - a44 * a05) + a43 * (a04 * a35 - a34 * a05)
    t134 = a10 * (a31 * a42 - a41 * a32) - a30 * (a11 * a42 - a41 * a12) + a40 * (a11 * a32 - a31 * a12)
    b025 = a03 * (a24 * a55 - a54 * a25) - a23 * (a04 * a55 - a54 * a05) + a53 * (a04 * a25 - a24 * a05)
    t135 = a10 * (a31 * a52 - a51 * a32) - a30 * (a11 * a52 - a51 * a12) + a50 * (a11 * a32 - a31 * a12)
    b024 = a03 * (a24 * a45 - a44 * a25) - a23 * (a04 * a45 - a44 * a05) + a43 * (a04 * a25 - a24 * a05)
    t145 = a10 * (a41 * a52 - a51 * a42) - a40 * (a11 * a52 - a51 * a12) + a50 * (a11 * a42 - a41 * a12)
    b023 = a03 * (a24 * a35 - a34 * a25) - a23 * (a04 * a35 - a34 * a05) + a33 * (a04 * a25 - a24 * a05)
    t234 = a20 * (a31 * a42 - a41 * a32) - a30 * (a21 * a42 - a41 * a22) + a40 * (a21 * a32 - a31 * a22)
    b015 = a03 * (a14 * a55 - a54 * a15) - a13 * (a04 * a55 - a54 * a05) + a53 * (a04 * a15 - a14 * a05)
    t235 = a20 * (a31 * a52 - a51 * a32) - a30 * (a21 * a52 - a51 * a22) + a50 * (a21 * a32 - a31 * a22)
    b014 = a03 * (a14 * a45 - a44 * a15) - a13 * (a04 * a45 - a44 * a05) + a43 * (a04 * a15 - a14 * a05)
    t245 = a20 * (a41 * a52 - a51 * a42) - a40 * (a21 * a52 - a51 * a22) + a50 * (a21 * a42 - a41 * a22)
    b013 = a03 * (a14 * a35 - a34 * a15) - a13 * (a04 * a35 - a34 * a05) + a33 * (a04 * a15 - a14 * a05)
    t345 = a30 * (a41 * a52 - a51 * a42) - a40 * (a31 * a52 - a51 * a32) + a50 * (a31 * a42 - a41 * a32)
    b012 = a03 * (a14 * a25 - a24 * a15) - a13 * (a04 * a25 - a24 * a05) + a23 * (a04 * a15 - a14 * a05)
    return (t012 * b345
            - t013 * b245
            + t014 * b235
            - t015 * b234
            + t023 * b145
            - t024 * b135
            + t025 * b134
            + t034 * b125
            - t035 * b124
            + t045 * b123
            - t123 * b045
            + t124 * b035
            - t125 * b034
            - t134 * b025
            + t135 * b024
            - t145 * b023
            + t234 * b015
            - t235 * b014
            + t245 * b013
            - t345 * b012)



@nb.njit(**_JIT)
def _flags_soa6(th, ck, IN, status):
    """The cheap part of the pose test of N samples ``IN`` (18, N, as :func:`_forces_soa`): 0, heave,
    attitude, beyond a singularity (the sign of ``det W~`` by :func:`_det6` against the neutral pose's),
    or ``_S_COND`` where the bound does not settle the condition number (then :func:`_cond_many6`
    decides). Straight-line code over scalars (vectorised)."""
    B, M, _, _ = _unpack(th)
    hlo, hhi, att, sign = ck[_HLO], ck[_HHI], ck[_ATT], ck[_SIGN]
    cbound = _BOUND * ck[_COND]
    il = 1.0 / ck[_L]
    for k in range(IN.shape[1]):
        sr, cr = _sincos(IN[3, k])
        sp, cp = _sincos(IN[4, k])
        sy, cy = _sincos(IN[5, k])
        R = _rotation6(sr, cr, sp, cp, sy, cy)
        p0, p1, p2 = IN[0, k], IN[1, k], IN[2, k]
        c0, t0 = _leg_col(B[0], B[1], B[2], M[0], M[1], M[2], p0, p1, p2, R, sr, cr, sy, cy, il)
        c1, t1 = _leg_col(B[3], B[4], B[5], M[3], M[4], M[5], p0, p1, p2, R, sr, cr, sy, cy, il)
        c2, t2 = _leg_col(B[6], B[7], B[8], M[6], M[7], M[8], p0, p1, p2, R, sr, cr, sy, cy, il)
        c3, t3 = _leg_col(B[9], B[10], B[11], M[9], M[10], M[11], p0, p1, p2, R, sr, cr, sy, cy, il)
        c4, t4 = _leg_col(B[12], B[13], B[14], M[12], M[13], M[14], p0, p1, p2, R, sr, cr, sy, cy, il)
        c5, t5 = _leg_col(B[15], B[16], B[17], M[15], M[16], M[17], p0, p1, p2, R, sr, cr, sy, cy, il)
        t = t0 + t1 + t2 + t3 + t4 + t5
        det = _det6(c0, c1, c2, c3, c4, c5)
        code = 0 if t * t * t <= cbound * abs(det * cr) else _S_COND
        code = _S_BRANCH if not (det * sign > 0.0 if sign != 0.0 else abs(det) > 0.0) else code
        code = _S_ATTITUDE if not (abs(IN[3, k]) < att and abs(IN[4, k]) < att) else code
        status[k] = _S_HEAVE if not (hlo <= p2 <= hhi) else code


@nb.njit(**_JIT)
def _cond_many6(th, ck, X, idx, ok, work):
    """``cond_2(J~) <=`` the pose test's largest condition number exactly (:func:`_cond`) at the samples
    ``idx`` of ``X`` (N, 6)."""
    lim = ck
    z = np.zeros(6)
    for n in range(idx.shape[0]):
        x = X[idx[n]]
        sr, cr = math.sin(x[3]), math.cos(x[3])
        sp, cp = math.sin(x[4]), math.cos(x[4])
        sy, cy = math.sin(x[5]), math.cos(x[5])
        _geometry6(th, x, z, sr, cr, sp, cp, sy, cy, work)
        ok[n] = _cond(lim, x, sr, cr, sy, cy, work) <= lim[_COND]


_WHAT = {_S_HEAVE: "heave", _S_ATTITUDE: "attitude", _S_BRANCH: "beyond a singularity", _S_COND: "singular"}


# ---------------------------------------------------------------------------
# public functions
# ---------------------------------------------------------------------------
def _rows(a, n: int | None, name: str, check: bool = True) -> np.ndarray:
    """Samples ``(N, 6)`` (``n`` of them when given), checked (:func:`motionbase.errors.as_samples`)."""
    return as_samples(name, a, 6, DOF_NAMES, rows=n, check=check)


def _refuse_samples(model: Model, X: np.ndarray, status: np.ndarray) -> None:
    """Raise for the first sample the pose test refuses (``status`` of :func:`_flags_soa6`; the
    samples it left to the exact condition number are decided here)."""
    flagged = np.flatnonzero(status)
    if not flagged.size:
        return
    cand = flagged[status[flagged] == _S_COND]
    if cand.size:
        ok = np.empty(cand.size, np.bool_)
        _cond_many6(model.theta, model.checks, np.ascontiguousarray(X), cand, ok, np.empty(WORK_SIZE))
        flagged = np.setdiff1d(flagged, cand[ok])
        if not flagged.size:
            return
    i = int(flagged[0])
    from .workspace import check_forces_workspace, pose_text

    check_forces_workspace(model.params, X[i:i + 1], first=i, check=False)
    raise OutsideWorkspaceError(f"sample {i} ({pose_text(X[i])}): outside the workspace "
                                f"({_WHAT[int(status[i])]}); no leg forces there (check=False skips it)")


def _soa(x, dx, ddx, check: bool) -> tuple[np.ndarray, np.ndarray]:
    """``X`` (N, 6) and the structure-of-arrays input ``IN`` (18, N) of :func:`_forces_soa`."""
    X = _rows(x, None, "x", check)
    n = X.shape[0]
    IN = np.empty((18, n))
    IN[0:6] = X.T
    for o, a, name in ((6, dx, "dx"), (12, ddx, "ddx")):
        if a is None:
            IN[o:o + 6] = 0.0
        else:
            IN[o:o + 6] = _rows(a, n, name, check).T
    return X, IN


def forces_unchecked(model: Model, x: np.ndarray, dx: np.ndarray | None = None, ddx: np.ndarray | None = None,
                     check: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Leg forces (N, 6) and ``|det W~|`` (N,) of samples (N, 6), without the workspace test and without
    checks for singular samples (their forces are not finite or meaningless): for sweeps and limit
    checks. Angles beyond ``|1e4| rad`` lose the plain-arithmetic sine's accuracy
    (:func:`motionbase.machines.ups._sincos`). NaN or infinite inputs and transposed batches still
    raise :class:`~motionbase.errors.InputError` (``check=False`` skips the finiteness test)."""
    X, IN = _soa(x, dx, ddx, check)
    F = _forces_soa(model.theta, IN).reshape(X.shape[0], 7)
    return F[:, :6], F[:, 6]


def leg_forces_batch(model: Model, x: np.ndarray, dx: np.ndarray | None = None,
                     ddx: np.ndarray | None = None, check: bool = True) -> np.ndarray:
    """Leg forces (N, 6) (N, + push) of samples (N, 6) (``(6, 6)`` is six samples); a singular sample
    raises :class:`~motionbase.errors.SingularityError` (a ``ValueError``) naming it.

    ``check=True``: NaN or infinite values and a transposed ``(6, N)`` batch raise
    :class:`~motionbase.errors.InputError`, a pose outside the heave range or the attitude range, or
    singular, :class:`~motionbase.errors.OutsideWorkspaceError` naming the first such sample (a second
    vectorised loop; module docstring)."""
    X, IN = _soa(x, dx, ddx, check)
    n = X.shape[0]
    F = _forces_soa(model.theta, IN)
    if check:
        status = np.empty(n, np.int64)
        _flags_soa6(model.theta, model.checks, IN, status)
        _refuse_samples(model, X, status)
    F = F.reshape(n, 7)
    f, det = F[:, :6], F[:, 6]
    bad = np.flatnonzero(~(det > 1e-12))
    if bad.size:
        k = int(bad[0])
        raise SingularityError(f"sample {k}: the legs' wrenches are singular at pose "
                               f"{np.round(X[k], 6).tolist()}")
    return np.ascontiguousarray(f)


def leg_forces_sample(model: Model, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
                      work: np.ndarray, out: np.ndarray, check: bool = True) -> float:
    """Leg forces of one sample into ``out`` (6,), with a caller's scratch ``work`` (:data:`WORK_SIZE`):
    nothing allocated; returns ``det W``. The result is the caller's ``out``: the next call overwrites
    it only if given the same array.

    ``check=True`` (inside the kernel): arrays too short and NaN or infinite inputs raise
    :class:`~motionbase.errors.InputError` naming them, a pose outside the heave range or the attitude
    range, or singular, :class:`~motionbase.errors.OutsideWorkspaceError`, singular wrenches
    (``|det W| <= 1e-12``) :class:`~motionbase.errors.SingularityError`. ``check=False`` is the bare
    kernel (no test at all, as the guard and the planners call it)."""
    if not check:
        return _forces6(model.theta, x, dx, ddx, math.sin(x[3]), math.cos(x[3]), math.sin(x[4]),
                        math.cos(x[4]), math.sin(x[5]), math.cos(x[5]), work, out)
    status, det = _forces6_checked(model.theta, model.checks, x, dx, ddx, work, out)
    if status:
        _refuse_sample(model, status, x, dx, ddx, work, out)
    return det


def _refuse_sample(model: Model, status: int, x, dx, ddx, work, out) -> None:
    if status >= 100:
        name, a = (("x", x), ("dx", dx), ("ddx", ddx))[status // 100 - 1]
        raise InputError(nonfinite_text(name, np.asarray(a, float), DOF_NAMES))
    if status == _S_SHAPE:
        raise InputError(f"expected x, dx, ddx, out of shape (6,) and work of ({WORK_SIZE},), got "
                         f"{np.shape(x)}, {np.shape(dx)}, {np.shape(ddx)}, {np.shape(out)}, {np.shape(work)}")
    from .workspace import check_forces_workspace, pose_text

    if status == _S_SINGULAR:
        raise SingularityError(f"x ({pose_text(x)}): the legs' wrenches are singular")
    check_forces_workspace(model.params, np.asarray(x, float)[None], label="x", first=None, check=False)
    raise OutsideWorkspaceError(f"x ({pose_text(x)}): outside the workspace ({_WHAT[status]}); no leg forces "
                                "there (check=False skips this test)")


def inside_batch(model: Model, lim: np.ndarray, X: np.ndarray, check: bool = True) -> np.ndarray:
    """Whether each pose of ``X`` (N, 6) is inside every pose limit of ``lim`` (:func:`build_limits`);
    NaN or infinite poses raise :class:`~motionbase.errors.InputError` (``check=False``: they are
    outside)."""
    X = np.ascontiguousarray(_rows(X, None, "X", check))
    ok = np.empty(X.shape[0], np.bool_)
    _inside_many(model.theta, lim, X, np.empty(WORK_SIZE), ok)
    return ok
