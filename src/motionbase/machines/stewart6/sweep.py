"""The Stewart platform's part ``sweep``: the compiled evaluation of its designs, one row of numbers per
design.

The part's interface is that of every room's ``sweep.py`` (:mod:`motionbase.machines.rph3.sweep`):
``NAME``, ``AXES``, ``NUMERIC_COLUMNS``, ``ID_COLUMNS``, ``LIMIT_NAMES``, ``EXCURSION_STEP``,
``MANOEUVRES``, ``TRAJECTORY_SPLINES``, ``evaluate(base, slots, values, motions, steps)``,
``neutral_of(flat)``, ``manoeuvre(base, name, samples)`` and ``read_trajectory(path, spline)``.

The same row as the paper's machine's (:mod:`motionbase.machines.rph3.sweep`), with six legs and six axes:
along the motions the leg forces (:func:`.fast._forces_soa`), rates ``dq = e . (v + omega x r)``
and powers, every pose limit's margin (:mod:`.workspace`'s definitions), the speed and force limits;
from the neutral pose the excursions along each DOF (the scan and bisection of
:func:`.workspace.excursions`, to ``1e-12``), the speed envelope ``speed_max / max_i |J_ia|`` and the
acceleration interval of each axis at rest with every leg force in ``force_range``.

Margins along a motion are kept in a monotone form (cosines for the cones, so ``acos`` is taken once at
the end) and the singularity by its bound ``cond_2 <= ||J~||_F^6 / (5^(5/2) |det J~|)``
(:func:`.fast._cond_bound`): the exact condition number (Jacobi) is computed at every sample whose
bound reaches ``geometry.singular_cond`` and at the sample of the largest bound, so feasibility is
exact and the reported singular margin is exact at those samples. Margins are in each limit's unit
(m, rad, m/s, N; the singularity as ``log(singular_cond) - log(cond)``, as the paper's machine's).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...trajectory import TrajectoryError
from ..rows import id_columns, row_columns
from ..ups import _JIT, _accel_bounds, _apply, _cross, _segment_distance, _sincos
from . import NAME
from .design import NFLAT, _build, neutral_pose_of
from .fast import (
    _ATT,
    _B,
    _BOUND,
    _CBASE,
    _COND,
    _CPLAT,
    _DIAM,
    _FHI,
    _FLO,
    _HHI,
    _HLO,
    _L,
    _LIMSIZE,
    _MPT,
    _QHI,
    _QLO,
    _SIZE,
    _VMAX,
    _W_A,
    _W_E,
    _W_Q,
    WORK_SIZE,
    _cond,
    _cond_bound,
    _euler_row,
    _forces6,
    _forces_soa,
    _geometry6,
    _rotation6,
)
from .params import DOF_NAMES

__all__ = ["NAME", "AXES", "POSE_LIMITS", "LIMIT_NAMES", "NUMERIC_COLUMNS", "ID_COLUMNS", "EXCURSION_STEP",
           "MANOEUVRES", "TRAJECTORY_SPLINES", "evaluate", "neutral_of", "manoeuvre", "read_trajectory"]

AXES = DOF_NAMES
PAIRS = tuple((i, j) for i in range(6) for j in range(i + 1, 6))
#: The pose limits in the order of the margin vector (the names of :func:`.workspace.margins_batch`).
POSE_LIMITS = (
    ("heave_range", "attitude_range")
    + tuple(f"length_range leg {i + 1}" for i in range(6))
    + tuple(f"base_cone leg {i + 1}" for i in range(6))
    + tuple(f"platform_cone leg {i + 1}" for i in range(6))
    + tuple(f"interference legs {i + 1}-{j + 1}" for i, j in PAIRS)
    + ("singular",)
)
LIMIT_NAMES = (POSE_LIMITS + tuple(f"speed_max leg {i + 1}" for i in range(6))
               + tuple(f"force_range leg {i + 1}" for i in range(6)))
_NPOSE = len(POSE_LIMITS)
# offsets in the margin vector
_M_HEAVE, _M_ATT, _M_Q, _M_CB, _M_CP, _M_GAP, _M_SING = 0, 1, 2, 8, 14, 20, 35
#: Scan steps of the excursions before bisection: 1 % of :func:`.workspace.excursions`' search spans
#: (2 m; 90 deg roll and pitch; 180 deg yaw), 100 steps at most.
_SPAN = (2.0, 2.0, 2.0, 0.5 * math.pi, 0.5 * math.pi, math.pi)
EXCURSION_STEP = tuple(0.01 * s for s in _SPAN)
_NSTEPS = 100
_TOL = 1e-12

#: the standard manoeuvres a sweep flies by default: the combined one (``rph``: heave, roll and pitch at
#: once) leaves the default Stewart platform's stroke; it can still be asked for
MANOEUVRES = ("heave", "roll", "pitch")
#: a trajectory CSV's missing rates come from the quintic spline
TRAJECTORY_SPLINES = ("quintic",)
#: the neutral poses (n, 6) of flat vectors (n, NFLAT) (:func:`.design.neutral_pose_of`)
neutral_of = neutral_pose_of

NUMERIC_COLUMNS = row_columns(6, AXES, len(LIMIT_NAMES))
ID_COLUMNS = id_columns(NUMERIC_COLUMNS)
_NC = len(NUMERIC_COLUMNS)
_C_FORCE, _C_SPEED, _C_POWER = 3, 10, 17     # the peak, then leg 1..6
_C_AX = 24                                    # 10 columns per axis
_C_MARGIN = _C_AX + 60


@nb.njit(**_JIT)
def _margins(th, lim, x, sr, cr, sp, cp, sy, cy, work, m, exact):
    """Every pose limit's margin at ``x`` into ``m`` (:data:`POSE_LIMITS` order) from the legs that
    :func:`.fast._geometry6` left in ``work``. ``exact``: the cones in rad and the singularity as
    ``log(singular_cond / cond)``; else the cones as ``cos(angle) - cos(limit)`` and ``m[_M_SING]`` the
    bound of :func:`.fast._cond_bound`."""
    m[_M_HEAVE] = min(x[2] - lim[_HLO], lim[_HHI] - x[2])
    m[_M_ATT] = lim[_ATT] - max(abs(x[3]), abs(x[4]))
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    nz0, nz1, nz2 = R[2], R[5], R[8]
    for i in range(6):
        q = work[_W_Q + i]
        m[_M_Q + i] = min(q - lim[_QLO], lim[_QHI] - q)
        ex, ey, ez = work[_W_E + 3 * i], work[_W_E + 3 * i + 1], work[_W_E + 3 * i + 2]
        m[_M_CB + i] = ez - lim[_CBASE]
        m[_M_CP + i] = ex * nz0 + ey * nz1 + ez * nz2 - lim[_CPLAT]
    k = _M_GAP
    for i in range(6):
        for j in range(i + 1, 6):
            if lim[_DIAM] > 0.0:
                m[k] = _segment_distance(th[_B + 3 * i], th[_B + 3 * i + 1], th[_B + 3 * i + 2],
                                         work[_W_A + 3 * i], work[_W_A + 3 * i + 1], work[_W_A + 3 * i + 2],
                                         th[_B + 3 * j], th[_B + 3 * j + 1], th[_B + 3 * j + 2],
                                         work[_W_A + 3 * j], work[_W_A + 3 * j + 1],
                                         work[_W_A + 3 * j + 2]) - lim[_DIAM]
            else:
                m[k] = np.inf
            k += 1
    if exact:
        _cones_to_angles(lim, m)
        c = _cond(lim, x, sr, cr, sy, cy, work)
        m[_M_SING] = math.log(lim[_COND]) - math.log(c) if c < np.inf else -np.inf
    else:
        m[_M_SING] = _cond_bound(lim, x, sr, cr, sy, cy, work)


@nb.njit(**_JIT)
def _cones_to_angles(lim, m):
    """Cone margins from ``cos(angle) - cos(limit)`` to ``limit - angle`` (rad); ``inf`` when not given."""
    for r in range(_M_CB, _M_GAP):
        cos_lim = lim[_CBASE] if r < _M_CP else lim[_CPLAT]
        if cos_lim < -1.5:
            m[r] = np.inf
        else:
            m[r] = math.acos(cos_lim) - math.acos(min(1.0, max(-1.0, m[r] + cos_lim)))


@nb.njit(**_JIT, inline="always")
def _metric(r):
    return r == _M_HEAVE or _M_Q <= r < _M_CB or _M_GAP <= r < _M_SING


@nb.njit(**_JIT)
def _binding(m, inv_l):
    """The pose limit with the smallest margin, lengths relative to ``L`` (``r_p``)."""
    b, bv = 0, np.inf
    for r in range(_NPOSE):
        v = m[r] * inv_l if _metric(r) else m[r]
        if v < bv:
            b, bv = r, v
    return b


@nb.njit(**_JIT)
def _sines(x):
    return (math.sin(x[3]), math.cos(x[3]), math.sin(x[4]), math.cos(x[4]), math.sin(x[5]), math.cos(x[5]))


@nb.njit(**_JIT)
def _worst(th, lim, x, zero, work, m, inv_l):
    """The smallest pose margin at ``x`` in a continuous form whose sign is inside/outside: the fast form
    of :func:`_margins` (lengths relative to ``L``), the singularity exactly (``log(singular_cond / cond)``)
    only where its bound reaches the limit (elsewhere it cannot bind)."""
    sr, cr, sp, cp, sy, cy = _sines(x)
    _geometry6(th, x, zero, sr, cr, sp, cp, sy, cy, work)
    _margins(th, lim, x, sr, cr, sp, cp, sy, cy, work, m, False)
    g = np.inf
    for r in range(_M_SING):
        g = min(g, m[r] * inv_l if _metric(r) else m[r])
    if m[_M_SING] > lim[_COND]:
        c = _cond(lim, x, sr, cr, sy, cy, work)
        g = min(g, math.log(lim[_COND]) - math.log(c) if c < np.inf else -np.inf)
    return g


@nb.njit(**_JIT)
def _safe_travel(lim, a, m, work):
    """How far along axis ``a`` every pose limit but the singularity certainly still holds, from the fast
    margins ``m`` and the legs in ``work`` at the current pose: the tips move at most ``lam = 1`` a metre
    of translation or ``r_p`` a radian of rotation (``E``'s columns are unit vectors), a leg's axis turns
    at most ``lam / q`` and the platform normal at most 1 a radian; the gaps are 1-Lipschitz in the tips
    (the base points are fixed), the stroke too."""
    lam = 1.0 if a < 3 else lim[_L]
    d = np.inf
    if a == 2:
        d = m[_M_HEAVE]
    if a == 3 or a == 4:
        d = m[_M_ATT]
    qmin = np.inf
    for i in range(6):
        qmin = min(qmin, work[_W_Q + i])
        d = min(d, m[_M_Q + i] / lam)
    d = min(d, 0.5 * qmin / lam)        # so that no leg is shorter than half its length meanwhile
    rate = lam / (0.5 * qmin)
    for i in range(6):
        if lim[_CBASE] > -1.5:
            d = min(d, m[_M_CB + i] / rate)
        if lim[_CPLAT] > -1.5:
            d = min(d, m[_M_CP + i] / (rate + (0.0 if a < 3 else 1.0)))
    if lim[_DIAM] > 0.0:
        for p in range(15):
            d = min(d, m[_M_GAP + p] / lam)
    return max(d, 0.0)


@nb.njit(**_JIT)
def _excursion(th, lim, x0, a, sign, step, x, zero, work, m):
    """From ``x0`` along axis ``a`` (direction ``sign``): the scan in ``step`` (at most :data:`_NSTEPS`) of
    :func:`.workspace.excursions`, then the boundary inside the step to :data:`_TOL` by the Illinois
    variant of regula falsi on :func:`_worst` (a bisection step after any three steps that did not
    halve the bracket, so it never does much worse than bisection). Returns the last travel inside and
    whether a limit stopped it (``x`` is then the pose just outside). Scan points within
    :func:`_safe_travel` of the last full check test only the singularity."""
    inv_l = 1.0 / lim[_L]
    for j in range(6):
        x[j] = x0[j]
    lo, hi, flo, fhi = 0.0, -1.0, _worst(th, lim, x, zero, work, m, inv_l), 0.0
    safe = _safe_travel(lim, a, m, work)
    known = True        # whether flo is g(lo)
    for k in range(1, _NSTEPS + 1):
        s = step * k
        x[a] = x0[a] + sign * s
        if s <= safe:
            sr, cr, sp, cp, sy, cy = _sines(x)
            _geometry6(th, x, zero, sr, cr, sp, cp, sy, cy, work)
            if (_cond_bound(lim, x, sr, cr, sy, cy, work) <= lim[_COND]
                    or _cond(lim, x, sr, cr, sy, cy, work) <= lim[_COND]):
                lo, known = s, False
                continue
        g = _worst(th, lim, x, zero, work, m, inv_l)
        if not g >= 0.0:
            hi, fhi = s, g if g > -np.inf else -1e300
            break
        lo, flo, known = s, g, True
        safe = s + _safe_travel(lim, a, m, work)
    if hi < 0.0:
        return step * _NSTEPS, False
    if not known:
        x[a] = x0[a] + sign * lo
        flo = _worst(th, lim, x, zero, work, m, inv_l)
    side, width = 0, hi - lo
    for it in range(400):
        if not hi - lo > _TOL:
            break
        if it % 3 == 2:     # three steps that did not halve the bracket: bisect once
            bisect, width = hi - lo > 0.5 * width, hi - lo
        else:
            bisect = False
        c = 0.5 * (lo + hi) if bisect else lo - flo * (hi - lo) / (fhi - flo)
        if not lo < c < hi:
            c = 0.5 * (lo + hi)
        x[a] = x0[a] + sign * c
        g = _worst(th, lim, x, zero, work, m, inv_l)
        if g >= 0.0:
            lo, flo = c, g
            if side == 1:
                fhi *= 0.5
            side = 1
        else:
            hi, fhi = c, g if g > -np.inf else -1e300
            if side == -1:
                flo *= 0.5
            side = -1
    x[a] = x0[a] + sign * hi
    return lo, True


@nb.njit(**_JIT, inline="always")
def _clamp01(v):
    return min(1.0, max(0.0, v))


#: Rows of :func:`_legs_soa`'s output (then ``_R_FRO``: ``sum_i |(r_i x e_i)^T E|^2``).
_R_Q, _R_DQ, _R_EZ, _R_EN, _R_TIP, _R_FRO = 0, 6, 12, 18, 24, 42
_NL = 43


@nb.njit(**_JIT, inline="always")
def _leg_soa(b0, b1, b2, m0, m1, m2, p0, p1, p2, R, w0, w1, w2, v0, v1, v2, nz0, nz1, nz2, cy, sy, cr, sr):
    """Leg ``i`` at one sample: length, rate, ``e_z``, ``e . R e_z``, its tip, and ``|(r x e)^T E|^2``."""
    r0, r1, r2 = _apply(R, m0, m1, m2)
    a0, a1, a2 = p0 + r0, p1 + r1, p2 + r2
    d0, d1, d2 = a0 - b0, a1 - b1, a2 - b2
    q = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    ex, ey, ez = d0 / q, d1 / q, d2 / q
    t0, t1, t2 = _cross(w0, w1, w2, r0, r1, r2)
    dq = ex * (v0 + t0) + ey * (v1 + t1) + ez * (v2 + t2)
    k0, k1, k2 = _cross(r0, r1, r2, ex, ey, ez)
    # fast._euler_row written out: this is the vectorised hot loop, kept straight-line (an A/B of the
    # helper here was inside this host's run-to-run spread, 590-875 designs/s, so not worth the risk)
    h3, h4 = k0 * cy + k1 * sy, -k0 * sy * cr + k1 * cy * cr + k2 * sr
    return q, dq, ez, ex * nz0 + ey * nz1 + ez * nz2, a0, a1, a2, h3 * h3 + h4 * h4 + k2 * k2


@nb.njit(**_JIT, inline="always")
def _store(OUT, o, i, L):
    """Leg ``i``'s numbers ``L`` (:func:`_leg_soa`) into a sample's block at ``o``."""
    OUT[o + _R_Q + i], OUT[o + _R_DQ + i], OUT[o + _R_EZ + i], OUT[o + _R_EN + i] = L[0], L[1], L[2], L[3]
    OUT[o + _R_TIP + 3 * i], OUT[o + _R_TIP + 3 * i + 1], OUT[o + _R_TIP + 3 * i + 2] = L[4], L[5], L[6]


@nb.njit(**_JIT)
def _legs_soa(th, IN):
    """The legs along N samples ``IN`` (18, N), :data:`_NL` numbers a sample (offsets :data:`_R_Q` ...) in a
    flat array allocated here:
    straight-line code over the six legs, so that the loop over samples vectorises (as
    :func:`.fast._forces_soa`)."""
    n = IN.shape[1]
    OUT = np.empty(_NL * n)
    B, M = th[_B:_B + 18], th[_MPT:_MPT + 18]
    b = (B[0], B[1], B[2], B[3], B[4], B[5], B[6], B[7], B[8], B[9], B[10], B[11], B[12], B[13], B[14],
         B[15], B[16], B[17])
    mp = (M[0], M[1], M[2], M[3], M[4], M[5], M[6], M[7], M[8], M[9], M[10], M[11], M[12], M[13], M[14],
          M[15], M[16], M[17])
    for k in range(n):
        sr, cr = _sincos(IN[3, k])
        sp, cp = _sincos(IN[4, k])
        sy, cy = _sincos(IN[5, k])
        R = _rotation6(sr, cr, sp, cp, sy, cy)
        dr, dp = IN[9, k], IN[10, k]
        w0, w1, w2 = dr * cy - dp * sy * cr, dr * sy + dp * cy * cr, dp * sr + IN[11, k]
        p0, p1, p2, v0, v1, v2 = IN[0, k], IN[1, k], IN[2, k], IN[6, k], IN[7, k], IN[8, k]
        nz0, nz1, nz2 = R[2], R[5], R[8]
        L0 = _leg_soa(b[0], b[1], b[2], mp[0], mp[1], mp[2], p0, p1, p2, R, w0, w1, w2, v0, v1, v2, nz0, nz1,
                      nz2, cy, sy, cr, sr)
        L1 = _leg_soa(b[3], b[4], b[5], mp[3], mp[4], mp[5], p0, p1, p2, R, w0, w1, w2, v0, v1, v2, nz0, nz1,
                      nz2, cy, sy, cr, sr)
        L2 = _leg_soa(b[6], b[7], b[8], mp[6], mp[7], mp[8], p0, p1, p2, R, w0, w1, w2, v0, v1, v2, nz0, nz1,
                      nz2, cy, sy, cr, sr)
        L3 = _leg_soa(b[9], b[10], b[11], mp[9], mp[10], mp[11], p0, p1, p2, R, w0, w1, w2, v0, v1, v2, nz0,
                      nz1, nz2, cy, sy, cr, sr)
        L4 = _leg_soa(b[12], b[13], b[14], mp[12], mp[13], mp[14], p0, p1, p2, R, w0, w1, w2, v0, v1, v2, nz0,
                      nz1, nz2, cy, sy, cr, sr)
        L5 = _leg_soa(b[15], b[16], b[17], mp[15], mp[16], mp[17], p0, p1, p2, R, w0, w1, w2, v0, v1, v2,
                      nz0, nz1, nz2, cy, sy, cr, sr)
        o = _NL * k
        _store(OUT, o, 0, L0)
        _store(OUT, o, 1, L1)
        _store(OUT, o, 2, L2)
        _store(OUT, o, 3, L3)
        _store(OUT, o, 4, L4)
        _store(OUT, o, 5, L5)
        OUT[o + _R_FRO] = L0[7] + L1[7] + L2[7] + L3[7] + L4[7] + L5[7]
    return OUT


@nb.njit(**_JIT)
def _pair_min(T, bi0, bi1, bi2, bj0, bj1, bj2, i, j):
    """The smallest distance over the samples between the leg axes ``b_i -> A_i`` and ``b_j -> A_j``
    (tips ``T`` (18, N), leg by leg): the closest points of
    :func:`motionbase.machines.ups._segment_distance` without branches (clamp ``s``, then ``t``, then
    ``s`` again given ``t``) into an array allocated here, so that the loop vectorises; then the minimum."""
    n = T.shape[1]
    out = np.empty(n)
    r0, r1, r2 = bi0 - bj0, bi1 - bj1, bi2 - bj2
    ri, rj = 3 * i, 3 * j
    for k in range(n):
        d10, d11, d12 = T[ri, k] - bi0, T[ri + 1, k] - bi1, T[ri + 2, k] - bi2
        d20, d21, d22 = T[rj, k] - bj0, T[rj + 1, k] - bj1, T[rj + 2, k] - bj2
        a = d10 * d10 + d11 * d11 + d12 * d12
        e = d20 * d20 + d21 * d21 + d22 * d22
        f = d20 * r0 + d21 * r1 + d22 * r2
        c = d10 * r0 + d11 * r1 + d12 * r2
        b = d10 * d20 + d11 * d21 + d12 * d22
        den = a * e - b * b
        sn = (b * f - c * e) / den if den > 1e-18 * a * e else 0.0
        s = _clamp01(sn)
        t = _clamp01((b * s + f) / e)
        s = _clamp01((b * t - c) / a)
        x0, x1, x2 = r0 + d10 * s - d20 * t, r1 + d11 * s - d21 * t, r2 + d12 * s - d22 * t
        out[k] = x0 * x0 + x1 * x1 + x2 * x2
    lo = np.inf
    for k in range(n):
        lo = min(lo, out[k])
    return math.sqrt(lo)


@nb.njit(**_JIT)
def _evaluate_one(f, IN, steps, row, th, lim, x0, work, m, mins, bound, x, zero, peaks):
    """One design: flat vector ``f``, the motions ``IN`` (18, N); the row of numbers into ``row``."""
    row[:] = np.nan
    _build(f, th, lim, x0)
    inv_l = 1.0 / lim[_L]
    sr, cr, sp, cp, sy, cy = _sines(x0)
    _geometry6(th, x0, zero, sr, cr, sp, cp, sy, cy, work)
    _margins(th, lim, x0, sr, cr, sp, cp, sy, cy, work, m, True)
    for r in range(_NPOSE):
        if not m[r] >= 0.0:  # the neutral pose itself is outside: nothing else is defined
            b = _binding(m, inv_l)
            row[0], row[1] = 0.0, b
            row[2] = m[b] * inv_l if _metric(b) else m[b]
            return
    # ---- along the motions
    F = _forces_soa(th, IN)
    LEG = _legs_soa(th, IN)
    n = IN.shape[1]
    for r in range(_NPOSE + 12):
        mins[r] = np.inf
    peaks[:] = 0.0
    inv_l2 = inv_l * inv_l
    for k in range(n):
        mins[_M_HEAVE] = min(mins[_M_HEAVE], IN[2, k] - lim[_HLO], lim[_HHI] - IN[2, k])
        mins[_M_ATT] = min(mins[_M_ATT], lim[_ATT] - max(abs(IN[3, k]), abs(IN[4, k])))
        for i in range(6):
            q, v, fi = LEG[_NL * k + _R_Q + i], LEG[_NL * k + _R_DQ + i], F[7 * k + i]
            mins[_M_Q + i] = min(mins[_M_Q + i], q - lim[_QLO], lim[_QHI] - q)
            mins[_M_CB + i] = min(mins[_M_CB + i], LEG[_NL * k + _R_EZ + i] - lim[_CBASE])
            mins[_M_CP + i] = min(mins[_M_CP + i], LEG[_NL * k + _R_EN + i] - lim[_CPLAT])
            peaks[6 + i] = max(peaks[6 + i], abs(v))
            if not math.isfinite(fi):  # the legs' wrenches are singular here (the singular limit says so)
                mins[_NPOSE + 6 + i] = -np.inf
                continue
            peaks[i] = max(peaks[i], abs(fi))
            peaks[12 + i] = max(peaks[12 + i], abs(fi * v))
            mins[_NPOSE + 6 + i] = min(mins[_NPOSE + 6 + i], fi - lim[_FLO], lim[_FHI] - fi)
        # the singularity's bound from the forces' |det W| (det J~ = det W cos(roll), J~ = W^T diag(I, E / L))
        fro = 6.0 + LEG[_NL * k + _R_FRO] * inv_l2
        b = fro * fro * fro / (_BOUND * F[7 * k + 6] * abs(math.cos(IN[3, k])))
        bound[k] = b if b >= 0.0 else np.inf    # nan or a negative det: singular
    if lim[_DIAM] > 0.0:
        tips = np.empty((18, n))
        for k in range(n):
            for r in range(18):
                tips[r, k] = LEG[_NL * k + _R_TIP + r]
        p = _M_GAP
        for i in range(6):
            for j in range(i + 1, 6):
                bi, bj = _B + 3 * i, _B + 3 * j
                mins[p] = _pair_min(tips, th[bi], th[bi + 1], th[bi + 2], th[bj], th[bj + 1], th[bj + 2],
                                    i, j) - lim[_DIAM]
                p += 1
    for i in range(6):
        row[_C_FORCE + 1 + i], row[_C_SPEED + 1 + i] = peaks[i], peaks[6 + i]
        row[_C_POWER + 1 + i] = peaks[12 + i]
        mins[_NPOSE + i] = lim[_VMAX] - peaks[6 + i]
    row[_C_FORCE] = peaks[0:6].max()
    row[_C_SPEED] = peaks[6:12].max()
    row[_C_POWER] = peaks[12:18].max()
    _cones_to_angles(lim, mins)
    # the singularity: exact where the bound reaches the limit, and at the largest bound
    arg, best = 0, -1.0
    for k in range(n):
        if bound[k] > best:
            best, arg = bound[k], k
    worst = 0.0
    for k in range(n):
        if bound[k] > lim[_COND] or k == arg:
            for j in range(6):
                x[j] = IN[j, k]
            sr, cr, sp, cp, sy, cy = _sines(x)
            _geometry6(th, x, zero, sr, cr, sp, cp, sy, cy, work)
            worst = max(worst, _cond(lim, x, sr, cr, sy, cy, work))
    mins[_M_SING] = math.log(lim[_COND]) - math.log(worst) if worst < np.inf else -np.inf
    feasible = True
    for r in range(_NPOSE + 12):
        row[_C_MARGIN + r] = mins[r]
        if not mins[r] >= 0.0:
            feasible = False
    row[0] = 1.0 if feasible else 0.0
    b = _binding(mins[:_NPOSE], inv_l)
    bv = mins[b] * inv_l if _metric(b) else mins[b]
    for r in range(_NPOSE, _NPOSE + 12):  # speeds and forces, relative to their limit
        scale = lim[_VMAX] if r < _NPOSE + 6 else max(abs(lim[_FLO]), abs(lim[_FHI]))
        v = mins[r] / scale if scale < np.inf else np.inf
        if v < bv - 1e-9 * (1.0 + abs(bv)):
            b, bv = r, v
    row[1], row[2] = b, bv
    # ---- excursions and envelope at the neutral pose
    for a in range(6):
        c = _C_AX + 10 * a
        for side in range(2):
            sign = -1.0 if side == 0 else 1.0
            s, stopped = _excursion(th, lim, x0, a, sign, steps[a], x, zero, work, m)
            row[c + side] = x0[a] + sign * s
            if stopped:
                sr, cr, sp, cp, sy, cy = _sines(x)
                _geometry6(th, x, zero, sr, cr, sp, cp, sy, cy, work)
                _margins(th, lim, x, sr, cr, sp, cp, sy, cy, work, m, True)
                row[c + 2 + side] = _binding(m, inv_l)
            else:
                row[c + 2 + side] = -1.0
    f0, col, dx = peaks[0:6], peaks[6:12], x[6:12]
    A = np.empty((6, 6))
    res = np.empty(4)
    sr, cr, sp, cp, sy, cy = _sines(x0)
    _forces6(th, x0, zero, zero, sr, cr, sp, cp, sy, cy, work, f0)
    for j in range(6):  # A e_j = f(ddx = e_j) - f0
        for i in range(6):
            dx[i] = 1.0 if i == j else 0.0
        _forces6(th, x0, zero, dx, sr, cr, sp, cp, sy, cy, work, col)
        for i in range(6):
            A[i, j] = col[i] - f0[i]
    _geometry6(th, x0, zero, sr, cr, sp, cp, sy, cy, work)
    for a in range(6):
        c = _C_AX + 10 * a
        if lim[_VMAX] < np.inf:
            leg, big = 0, 0.0
            for i in range(6):
                ex, ey, ez = work[_W_E + 3 * i], work[_W_E + 3 * i + 1], work[_W_E + 3 * i + 2]
                if a < 3:
                    jia = (ex, ey, ez)[a]
                else:
                    # dq/dtheta_a = (r x e) . E_a, E's columns (cy, sy, 0), (-sy cr, cy cr, sr), (0, 0, 1)
                    r0, r1, r2 = (work[_W_A + 3 * i] - x0[0], work[_W_A + 3 * i + 1] - x0[1],
                                  work[_W_A + 3 * i + 2] - x0[2])
                    m0, m1, m2 = r1 * ez - r2 * ey, r2 * ex - r0 * ez, r0 * ey - r1 * ex
                    jia = _euler_row(m0, m1, m2, sr, cr, sy, cy)[a - 3]
                if abs(jia) > big:
                    big, leg = abs(jia), i
            row[c + 4] = lim[_VMAX] / big if big > 0.0 else np.inf
            row[c + 5] = _NPOSE + leg
        if lim[_FLO] > -np.inf or lim[_FHI] < np.inf:
            _accel_bounds(f0, A, lim[_FLO], lim[_FHI], a, res)
            row[c + 6], row[c + 7] = res[0], res[1]
            row[c + 8] = _NPOSE + 6 + res[2] if res[2] >= 0 else -1
            row[c + 9] = _NPOSE + 6 + res[3] if res[3] >= 0 else -1


@nb.njit(**_JIT)
def _evaluate_many(base, slots, values, IN, steps, OUT):
    """Rows ``OUT`` (D, C) of designs: ``base`` flat vector with ``slots`` (K, S) (-1 padded) set to
    ``values`` (D, K)."""
    th = np.empty(_SIZE)
    lim = np.empty(_LIMSIZE)
    x0 = np.empty(6)
    work = np.empty(WORK_SIZE)
    m = np.empty(_NPOSE)
    mins = np.empty(_NPOSE + 12)
    bound = np.empty(IN.shape[1])
    x = np.empty(12)
    zero = np.zeros(6)
    peaks = np.empty(18)
    f = base.copy()
    for d in range(values.shape[0]):
        f[:] = base
        for k in range(slots.shape[0]):
            for s in range(slots.shape[1]):
                if slots[k, s] >= 0:
                    f[slots[k, s]] = values[d, k]
        _evaluate_one(f, IN, steps, OUT[d], th, lim, x0, work, m, mins, bound, x, zero, peaks)


def evaluate(base: np.ndarray, slots: np.ndarray, values: np.ndarray, motions: np.ndarray,
             steps: tuple[float, ...] = EXCURSION_STEP) -> np.ndarray:
    """Rows (D, len(NUMERIC_COLUMNS)) of designs (see :func:`_evaluate_many`); ``motions`` (18, N)."""
    if np.asarray(base).shape != (NFLAT,):
        raise ValueError(f"a Stewart design vector has {NFLAT} numbers, got {np.shape(base)}")
    out = np.empty((values.shape[0], _NC))
    _evaluate_many(
        np.ascontiguousarray(base, np.float64),
        np.ascontiguousarray(slots, np.int64),
        np.ascontiguousarray(values, np.float64),
        np.ascontiguousarray(motions, np.float64),
        np.asarray(steps, np.float64),
        out,
    )
    return out


def manoeuvre(base, name: str, samples: int, period: float = 3.0
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x, dx, ddx`` (N, 6) of a standard manoeuvre about the base's neutral pose: heave, roll and pitch
    offsets on the paper's cycloid from ``-A`` to ``+A`` over ``period`` s (the part ``motion``'s
    comparison amplitudes, :func:`.motion.about_neutral`)."""
    from .motion import _COMPARE, about_neutral

    tr = about_neutral(base, _COMPARE[name], samples, period)
    return tr.x, tr.dx, tr.ddx


def read_trajectory(path: str, spline: str = "quintic") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x, dx, ddx`` (N, 6) of a Stewart trajectory CSV: columns ``t,surge,sway,heave,roll,pitch,yaw``
    and, optionally, all of ``dsurge .. dyaw`` and ``ddsurge .. ddyaw``; missing rates from the quintic
    interpolating spline (``spline``: :data:`TRAJECTORY_SPLINES`). Errors
    (:class:`~motionbase.trajectory.TrajectoryError`) name the file."""
    from scipy.interpolate import make_interp_spline

    from ...tables import read_csv_columns

    if spline not in TRAJECTORY_SPLINES:
        raise TrajectoryError(f"a {NAME} trajectory's missing rates come from the quintic spline, not "
                              f"{spline!r}")
    try:
        cols = read_csv_columns(path, required=("t",) + DOF_NAMES)
    except ValueError as exc:
        raise TrajectoryError(f"{exc} (a {NAME} trajectory has columns t,{','.join(DOF_NAMES)})") from None
    t = cols["t"]
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise TrajectoryError(f"{path}: column t must increase strictly, with at least two rows")
    x = np.stack([cols[n] for n in DOF_NAMES], 1)
    have_d = all(f"d{n}" in cols for n in DOF_NAMES)
    have_dd = all(f"dd{n}" in cols for n in DOF_NAMES)
    if not (have_d and have_dd):
        if t.size < 6:
            raise TrajectoryError(f"{path}: the rates are missing and 6 rows are needed for the quintic "
                                  "spline")
        s = make_interp_spline(t, x, k=5)
    dx = np.stack([cols[f"d{n}"] for n in DOF_NAMES], 1) if have_d else s.derivative(1)(t)
    ddx = np.stack([cols[f"dd{n}"] for n in DOF_NAMES], 1) if have_dd else s.derivative(2)(t)
    return x, dx, ddx
