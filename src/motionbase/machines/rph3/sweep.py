"""The paper's machine's part ``sweep``: the compiled evaluation of its designs, one row of numbers per
design.

The part's interface (the same names in every room's ``sweep.py``, :mod:`motionbase.sweep.schema`):
``NAME`` (the machine's name), ``AXES`` (the axes of the excursion columns), ``NUMERIC_COLUMNS`` and
``ID_COLUMNS`` (a row's numbers in order, and those that hold a limit's index,
:mod:`motionbase.machines.rows`), ``LIMIT_NAMES`` (the limits a row's margins follow),
``EXCURSION_STEP`` (the excursion scan's steps per axis), ``MANOEUVRES`` (the standard manoeuvres a
sweep flies by default), ``TRAJECTORY_SPLINES`` (the splines :func:`read_trajectory` can take the
missing rates from), ``evaluate(base, slots, values, motions, steps)`` (rows (D, C) of designs),
``neutral_of(flat)`` (the neutral poses (n, DOF) of flat vectors), ``manoeuvre(base, name, samples)``
(``x, dx, ddx`` (N, DOF) of a standard manoeuvre of the base parameters) and ``read_trajectory(path,
spline)`` (a trajectory CSV in the machine's pose columns, as a :class:`~motionbase.trajectory.Trajectory`
or ``(x, dx, ddx)``).

Along the motions the leg forces and rates come from the vectorised kernel of
:mod:`.fast` (``f = J_x^-T N_x^T w``, ``dq = J_x dx``), the pose limits from a
vectorised pass that keeps each limit's margin in a monotone form (cosines for the cone
angles, the Frobenius condition number ``||J~||_F ||J~^-1||_F >= cond_2`` for the
singularity); the worst sample of each limit is then turned into the spec's units (the
cone angle by ``acos``; the condition number exactly, by the eigenvalues, at the samples
where the Frobenius bound reaches ``geometry.singular_cond`` or else at its largest). The
excursions and the envelope at the neutral pose are those of :mod:`.envelope`
(:mod:`motionbase.workspace`). ``motionbase.sweep.kernels`` is this module (an older name).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...trajectory import MANOEUVRES, SPLINES, load_trajectory_csv
from ...trajectory import manoeuvre as _manoeuvre
from ..rows import id_columns, row_columns
from ..ups import _accel_bounds
from . import NAME
from .design import _build, neutral_pose_of
from .envelope import EXCURSION_STEP, _excursion, _static_and_capability
from .fast import _JIT, _forces, _sample, _sincos, _unpack
from .margins import (
    _BASE,
    _CBASE,
    _CPLAT,
    _DETS,
    _DIAM,
    _FHI,
    _FLO,
    _HHI,
    _HLO,
    _L,
    _LOGC,
    _NPOSE,
    _PLAT,
    _QHI,
    _QLO,
    _VMAX,
    LIMIT_NAMES,
    _binding,
    _pose_margins,
)

__all__ = ["NAME", "AXES", "NUMERIC_COLUMNS", "ID_COLUMNS", "LIMIT_NAMES", "EXCURSION_STEP", "MANOEUVRES",
           "TRAJECTORY_SPLINES", "evaluate", "neutral_of", "manoeuvre", "read_trajectory"]

AXES = ("heave", "roll", "pitch")
#: The numbers of a row, in order (:mod:`motionbase.machines.rows`).
NUMERIC_COLUMNS = row_columns(3, AXES, _NPOSE + 6)
ID_COLUMNS = id_columns(NUMERIC_COLUMNS)
#: the splines a trajectory CSV's missing rates may come from
#: (:meth:`~motionbase.trajectory.Trajectory.from_samples`)
TRAJECTORY_SPLINES = SPLINES
_NC = len(NUMERIC_COLUMNS)
_C_AX = 15
_C_MARGIN = _C_AX + 30
#: the neutral poses (n, 3) of flat vectors (n, NFLAT) (:func:`.design.neutral_pose_of`)
neutral_of = neutral_pose_of


def manoeuvre(base, name: str, samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x, dx, ddx`` (N, 3) of one of the paper's manoeuvres (:func:`motionbase.trajectory.manoeuvre`)
    over the base's heave range."""
    t = _manoeuvre(name, samples=samples, heave_range=tuple(base.heave_range))
    return t.x, t.dx, t.ddx


def read_trajectory(path: str, spline: str = "quintic"):
    """A trajectory CSV (``t,h,phi,psi`` and optionally the rates) as a
    :class:`~motionbase.trajectory.Trajectory` (:func:`motionbase.trajectory.load_trajectory_csv`)."""
    return load_trajectory_csv(path, spline=spline)


@nb.njit(**_JIT, inline="always")
def _leg_pose(u0, u1, u2, m0, m1, m2, h, sf, cf, sp, cp, qlo, qhi, cbase, cplat):
    """Stroke margin and the cosine margins of both cones of one leg (``e = h + R m - u``)."""
    e0 = cp * m0 + sp * m2 - u0
    e1 = sf * sp * m0 + cf * m1 - sf * cp * m2 - u1
    e2 = h - cf * sp * m0 + sf * m1 + cf * cp * m2 - u2
    q = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    inv_q = 1.0 / q
    plat = (e0 * sp - e1 * sf * cp + e2 * cf * cp) * inv_q  # against the platform normal R z
    return min(q - qlo, qhi - q), e2 * inv_q - cbase, plat - cplat


@nb.njit(**_JIT)
def _motion_soa(th, lim, IN, OUT):
    """Per sample (columns of ``IN`` (9, N)): rows of ``OUT`` (25, N) = leg forces (3), det J_x,
    leg rates (3), then the 18 pose margins in monotone form (module docstring).

    Straight scalar loops over samples reading only locals (the limits are copied out of
    ``lim`` first), which LLVM vectorises; split in three so that each writes few rows (LLVM
    gives up a loop that needs too many run-time overlap checks between its arrays). The
    leg-axis interference, with its branches, is a fourth loop run only when
    ``legs.diameter`` is given."""
    U, M, Pp, P = _unpack(th)
    inv_l = 1.0 / lim[_L]
    hlo, hhi, qlo, qhi = lim[_HLO], lim[_HHI], lim[_QLO], lim[_QHI]
    cbase, cplat, dets = lim[_CBASE], lim[_CPLAT], lim[_DETS]
    half_pi = 0.5 * math.pi
    n = IN.shape[1]
    for k in range(n):
        h = IN[0, k]
        sf, cf = _sincos(IN[1, k])
        sp, cp = _sincos(IN[2, k])
        dh, dphi, dpsi = IN[3, k], IN[4, k], IN[5, k]
        f0, f1, f2, det, Jr, _ = _sample(
            U, M, Pp, P, h, sf, cf, sp, cp, dh, dphi, dpsi, IN[6, k], IN[7, k], IN[8, k]
        )
        OUT[0, k], OUT[1, k], OUT[2, k], OUT[3, k] = f0, f1, f2, det
        OUT[4, k] = Jr[0] * dh + Jr[1] * dphi + Jr[2] * dpsi
        OUT[5, k] = Jr[3] * dh + Jr[4] * dphi + Jr[5] * dpsi
        OUT[6, k] = Jr[6] * dh + Jr[7] * dphi + Jr[8] * dpsi
        # Frobenius condition of J~ = J_x diag(1, 1/L, 1/L): ||J~|| ||adj J~|| / |det J~|
        a00, a01, a02 = Jr[0], Jr[1] * inv_l, Jr[2] * inv_l
        a10, a11, a12 = Jr[3], Jr[4] * inv_l, Jr[5] * inv_l
        a20, a21, a22 = Jr[6], Jr[7] * inv_l, Jr[8] * inv_l
        c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
        c10, c11, c12 = a02 * a21 - a01 * a22, a00 * a22 - a02 * a20, a01 * a20 - a00 * a21
        c20, c21, c22 = a01 * a12 - a02 * a11, a02 * a10 - a00 * a12, a00 * a11 - a01 * a10
        dt = a00 * c00 + a01 * c01 + a02 * c02
        nA = a00 * a00 + a01 * a01 + a02 * a02 + a10 * a10 + a11 * a11 + a12 * a12
        nA += a20 * a20 + a21 * a21 + a22 * a22
        nC = c00 * c00 + c01 * c01 + c02 * c02 + c10 * c10 + c11 * c11 + c12 * c12
        nC += c20 * c20 + c21 * c21 + c22 * c22
        bad = (dets != 0.0 and dt * dets <= 0.0) or dt == 0.0
        OUT[24, k] = np.inf if bad else math.sqrt(nA * nC) / abs(dt)
    for k in range(n):
        h = IN[0, k]
        sf, cf = _sincos(IN[1, k])
        sp, cp = _sincos(IN[2, k])
        a, b, c = _leg_pose(U[0], U[1], U[2], M[0], M[1], M[2], h, sf, cf, sp, cp, qlo, qhi, cbase, cplat)
        OUT[9, k], OUT[12, k], OUT[15, k] = a, b, c
        a, b, c = _leg_pose(U[3], U[4], U[5], M[3], M[4], M[5], h, sf, cf, sp, cp, qlo, qhi, cbase, cplat)
        OUT[10, k], OUT[13, k], OUT[16, k] = a, b, c
        a, b, c = _leg_pose(U[6], U[7], U[8], M[6], M[7], M[8], h, sf, cf, sp, cp, qlo, qhi, cbase, cplat)
        OUT[11, k], OUT[14, k], OUT[17, k] = a, b, c
    for k in range(n):
        h = IN[0, k]
        OUT[7, k] = min(h - hlo, hhi - h)
        OUT[8, k] = half_pi - max(abs(IN[1, k]), abs(IN[2, k]))
    d = lim[_DIAM]
    if not d > -np.inf:
        OUT[18:24, :] = np.inf
        return
    U0, U1, U2 = (U[0], U[1], U[2]), (U[3], U[4], U[5]), (U[6], U[7], U[8])
    M0, M1, M2 = (M[0], M[1], M[2]), (M[3], M[4], M[5]), (M[6], M[7], M[8])
    for k in range(n):
        h = IN[0, k]
        sf, cf = _sincos(IN[1, k])
        sp, cp = _sincos(IN[2, k])
        a0, a1, a2 = _rotated(M0, sf, cf, sp, cp)
        b0, b1, b2 = _rotated(M1, sf, cf, sp, cp)
        c0, c1, c2 = _rotated(M2, sf, cf, sp, cp)
        # leg axes u_i -> A_i = (a, b, c) + h z, pairwise and against the central leg 0 -> h z
        OUT[18, k] = _axis_distance(U0, a0, a1, h + a2, U1, b0, b1, h + b2) - d
        OUT[19, k] = _axis_distance(U0, a0, a1, h + a2, U2, c0, c1, h + c2) - d
        OUT[20, k] = _axis_distance(U1, b0, b1, h + b2, U2, c0, c1, h + c2) - d
        OUT[21, k] = _axis_distance(U0, a0, a1, h + a2, (0.0, 0.0, 0.0), 0.0, 0.0, h) - d
        OUT[22, k] = _axis_distance(U1, b0, b1, h + b2, (0.0, 0.0, 0.0), 0.0, 0.0, h) - d
        OUT[23, k] = _axis_distance(U2, c0, c1, h + c2, (0.0, 0.0, 0.0), 0.0, 0.0, h) - d


@nb.njit(**_JIT, inline="always")
def _clamp01(x):
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@nb.njit(**_JIT, inline="always")
def _axis_distance(p, q0, q1, q2, r, s0, s1, s2):
    """Distance between segments ``p -> q`` and ``r -> s`` of non-zero length (Ericson 2005,
    5.1.9, as :func:`motionbase.workspace.limits._segment_distance` without its degenerate
    branches, written as selects so that the sample loop vectorises)."""
    d10, d11, d12 = q0 - p[0], q1 - p[1], q2 - p[2]
    d20, d21, d22 = s0 - r[0], s1 - r[1], s2 - r[2]
    w0, w1, w2 = p[0] - r[0], p[1] - r[1], p[2] - r[2]
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * w0 + d21 * w1 + d22 * w2
    c = d10 * w0 + d11 * w1 + d12 * w2
    b = d10 * d20 + d11 * d21 + d12 * d22
    den = a * e - b * b
    s = _clamp01((b * f - c * e) / den) if den > 0.0 else 0.0
    t = (b * s + f) / e
    s = _clamp01(-c / a) if t < 0.0 else (_clamp01((b - c) / a) if t > 1.0 else s)
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    x0 = w0 + d10 * s - d20 * t
    x1 = w1 + d11 * s - d21 * t
    x2 = w2 + d12 * s - d22 * t
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@nb.njit(**_JIT, inline="always")
def _rotated(m, sf, cf, sp, cp):
    """``R m`` for ``R = R_x(phi) R_y(psi)``."""
    m0, m1, m2 = m
    return (
        cp * m0 + sp * m2,
        sf * sp * m0 + cf * m1 - sf * cp * m2,
        -cf * sp * m0 + sf * m1 + cf * cp * m2,
    )


@nb.njit(**_JIT)
def _evaluate_one(f, IN, steps, row, th, lim, x0, W, scratch):
    """One design: flat vector ``f``, the motions ``IN`` (9, N); the row of numbers into ``row``."""
    row[:] = np.nan
    _build(f, th, lim, x0)
    P9, E9, Q3 = scratch[0:9], scratch[9:18], scratch[18:21]
    m = scratch[32 : 32 + _NPOSE]
    J = np.empty((3, 3))
    tau, fs = np.empty(3), np.empty(3)
    det0 = _forces(th, x0[0], x0[1], x0[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, J, tau, fs)
    lim[_DETS] = 1.0 if det0 > 0 else (-1.0 if det0 < 0 else 0.0)
    inv_l = 1.0 / lim[_L]
    _pose_margins(th, lim, x0[0], x0[1], x0[2], m, P9, E9, Q3)
    ok0 = True
    for k in range(_NPOSE):
        if not m[k] >= 0.0:
            ok0 = False
    if not ok0:  # the neutral pose itself is outside: nothing else is defined
        row[0] = 0.0
        row[1] = _binding(m, inv_l)
        row[2] = m[int(row[1])]
        return
    # ---- along the motions
    _motion_soa(th, lim, IN, W)
    n = IN.shape[1]
    for i in range(3):
        pf, pv, pp = 0.0, 0.0, 0.0
        for k in range(n):
            a = abs(W[i, k])
            v = abs(W[4 + i, k])
            pf = a if a > pf else pf
            pv = v if v > pv else pv
            w = abs(W[i, k] * W[4 + i, k])
            pp = w if w > pp else pp
        row[4 + i], row[8 + i], row[12 + i] = pf, pv, pp
    row[3] = max(row[4], row[5], row[6])
    row[7] = max(row[8], row[9], row[10])
    row[11] = max(row[12], row[13], row[14])
    mins = scratch[64 : 64 + _NPOSE + 6]
    for r in range(_NPOSE - 1):  # rows 7.. of W follow the order of POSE_LIMITS
        lo = np.inf
        for k in range(n):
            v = W[7 + r, k]
            lo = v if v < lo else lo
        mins[r] = lo
    # cones: from cosine margins to angle margins (cos c - cos c_lim >= 0 <=> angle <= c_lim)
    for r in range(5, 11):
        cone = lim[_BASE] if r < 8 else lim[_PLAT]
        cos_lim = lim[_CBASE] if r < 8 else lim[_CPLAT]
        mins[r] = np.inf if not cone < np.inf else cone - math.acos(min(1.0, max(-1.0, mins[r] + cos_lim)))
    # singular: exact condition numbers where the Frobenius bound reaches the threshold, else at
    # the sample with the largest bound
    thr = math.exp(lim[_LOGC])
    arg, best = 0, -1.0
    for k in range(n):
        if W[24, k] > best:
            best, arg = W[24, k], k
    if best == np.inf:
        mins[_NPOSE - 1] = -np.inf
    else:
        worst = 0.0
        for k in range(n):
            if W[24, k] > thr or k == arg:
                cond, _ = _pose_margins(th, lim, IN[0, k], IN[1, k], IN[2, k], m, P9, E9, Q3)
                worst = cond if cond > worst else worst
        mins[_NPOSE - 1] = lim[_LOGC] - math.log(worst)
    # rates and forces
    for i in range(3):
        lo_f, hi_f = np.inf, np.inf
        for k in range(n):
            lo_f = min(lo_f, W[i, k] - lim[_FLO])
            hi_f = min(hi_f, lim[_FHI] - W[i, k])
        mins[_NPOSE + i] = lim[_VMAX] - row[8 + i]
        mins[_NPOSE + 3 + i] = min(lo_f, hi_f)
    for r in range(_NPOSE + 6):
        row[_C_MARGIN + r] = mins[r]
    feasible = True
    for r in range(_NPOSE + 6):
        if not mins[r] >= 0.0:
            feasible = False
    row[0] = 1.0 if feasible else 0.0
    b = _binding(mins[:_NPOSE], inv_l)
    bv = mins[b] * inv_l if (b == 0 or 2 <= b <= 4 or 11 <= b <= 16) else mins[b]
    for r in range(_NPOSE, _NPOSE + 6):  # speeds and forces, relative to their limit
        scale = lim[_VMAX] if r < _NPOSE + 3 else max(abs(lim[_FLO]), abs(lim[_FHI]))
        v = mins[r] / scale if scale < np.inf else np.inf
        if v < bv - 1e-9 * (1.0 + abs(bv)):
            b, bv = r, v
    row[1] = b
    row[2] = bv
    # ---- excursions and envelope at the neutral pose
    out = scratch[96:99]
    dvec = scratch[100:103]
    for a in range(3):
        for side in range(2):
            sign = -1.0 if side == 0 else 1.0
            dvec[0], dvec[1], dvec[2] = 0.0, 0.0, 0.0
            dvec[a] = sign
            if a == 0:
                reach = (lim[_HHI] - x0[0] if sign > 0 else x0[0] - lim[_HLO]) + 1.0
            else:
                reach = 0.5 * math.pi - sign * x0[a] + 0.1
            s = _excursion(th, lim, x0, dvec, steps[a], reach, 1e-12, out)
            row[_C_AX + 10 * a + side] = x0[a] + sign * s
            _pose_margins(th, lim, out[0], out[1], out[2], m, P9, E9, Q3)
            row[_C_AX + 10 * a + 2 + side] = _binding(m, inv_l)
    A = np.empty((3, 3))
    col = np.empty(3)
    f0 = np.empty(3)
    _static_and_capability(th, x0, f0, A, J, tau, col)
    _forces(th, x0[0], x0[1], x0[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, J, tau, fs)
    res = np.empty(4)
    for a in range(3):
        c = _C_AX + 10 * a
        if lim[_VMAX] < np.inf:
            leg, big = 0, 0.0
            for i in range(3):
                if abs(J[i, a]) > big:
                    big, leg = abs(J[i, a]), i
            row[c + 4] = lim[_VMAX] / big
            row[c + 5] = _NPOSE + leg
        if lim[_FLO] > -np.inf or lim[_FHI] < np.inf:
            _accel_bounds(f0, A, lim[_FLO], lim[_FHI], a, res)
            row[c + 6], row[c + 7] = res[0], res[1]
            row[c + 8] = _NPOSE + 3 + res[2] if res[2] >= 0 else -1
            row[c + 9] = _NPOSE + 3 + res[3] if res[3] >= 0 else -1


@nb.njit(**_JIT)
def _evaluate_many(base, slots, values, IN, steps, OUT):
    """Rows ``OUT`` (D, C) of designs: ``base`` flat vector with ``slots`` (K, S) (-1 padded)
    set to ``values`` (D, K)."""
    th = np.empty(47)
    lim = np.empty(15)
    x0 = np.empty(3)
    W = np.empty((25, IN.shape[1]))
    scratch = np.empty(128)
    f = base.copy()
    for d in range(values.shape[0]):
        f[:] = base
        for k in range(slots.shape[0]):
            for s in range(slots.shape[1]):
                if slots[k, s] >= 0:
                    f[slots[k, s]] = values[d, k]
        _evaluate_one(f, IN, steps, OUT[d], th, lim, x0, W, scratch)


def evaluate(
    base: np.ndarray,
    slots: np.ndarray,
    values: np.ndarray,
    motions: np.ndarray,
    steps: tuple[float, float, float],
) -> np.ndarray:
    """Rows (D, len(NUMERIC_COLUMNS)) of designs (see :func:`_evaluate_many`); ``motions`` (9, N)."""
    D = values.shape[0]
    out = np.empty((D, _NC))
    _evaluate_many(
        np.ascontiguousarray(base, np.float64),
        np.ascontiguousarray(slots, np.int64),
        np.ascontiguousarray(values, np.float64),
        np.ascontiguousarray(motions, np.float64),
        np.asarray(steps, np.float64),
        out,
    )
    return out
