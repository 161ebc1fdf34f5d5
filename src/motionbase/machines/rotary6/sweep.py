"""The rotary hexapod's part ``sweep``: the compiled evaluation of its designs, one row of numbers per
design.

The part's interface is that of every room's ``sweep.py`` (:mod:`motionbase.machines.rph3.sweep`):
``NAME``, ``AXES``, ``NUMERIC_COLUMNS``, ``ID_COLUMNS``, ``LIMIT_NAMES``, ``EXCURSION_STEP``,
``MANOEUVRES``, ``TRAJECTORY_SPLINES``, ``evaluate(base, slots, values, motions, steps)``,
``neutral_of(flat)``, ``manoeuvre(base, name, samples)`` and ``read_trajectory(path, spline)``.

The row has the layout of every machine's (:mod:`motionbase.machines.rows`), six legs and six axes, in the
rotary hexapod's units: the ``force`` columns hold the motor torques (N m), the ``speed`` columns the crank
rates (rad/s), the ``power`` columns ``|tau_i dtheta_i|`` (W), the acceleration envelope the pose
accelerations the ``torque_range`` allows. Along the motions: the torques, crank angles and rates of the
compiled kernel (:func:`.fast._forces_r6`), every pose limit's margin (the definitions of
:func:`.workspace.margins_batch`: ``heave_range`` m, ``attitude_range`` rad, ``assembly leg N`` m,
``angle_range leg N`` rad, ``transmission leg N`` rad, and ``singular`` as ``log(singular_cond) -
log(cond)``, as the other machines' sweeps; ``-inf`` beyond the neutral pose's assembly branch), then
``speed_max leg N`` (rad/s) and ``torque_range leg N`` (N m); ``inf`` where the limit is not given. Where a
leg does not assemble, the limits without a value there (its crank angle, transmission and rate; every
torque and the singularity) are not judged, as ``motionbase check`` does (:func:`.motion._defined`): the
``assembly leg N`` margin says what breaks, and a given limit without a value at any sample is not
defined (null in the table); the peaks are over the samples where they have a value. From the
neutral pose: the excursions along each DOF, the scan and bisection of :func:`.workspace.excursions` (1 % of
its search spans, 100 steps, to ``1e-12``) on the compiled pose test (:func:`.fast._pose_ok`), each end's
limit the one with the smallest margin just outside (as :func:`.workspace.binding_limit`); at rest there the
crank-rate envelope ``speed_max / max_i |J_ia|`` and the acceleration interval of each axis with every
torque in ``torque_range``. ``binding`` is the limit with the smallest margin over the motions, lengths
relative to ``platform_radius`` and the speed and torque margins relative to their limits (as the other
machines').
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...trajectory import SPLINES, load_trajectory_csv
from ..rows import id_columns, row_columns
from ..ups import _JIT, _accel_bounds, _apply
from . import NAME
from .design import NFLAT, _build, neutral_pose_of
from .fast import (
    _A,
    _ATT,
    _B,
    _COND,
    _CTR,
    _FHI,
    _FLO,
    _HHI,
    _HLO,
    _L,
    _LIMSIZE,
    _MPT,
    _S,
    _SIGN,
    _SIZE,
    _THI,
    _TLO,
    _U,
    _VMAX,
    _W_DQ,
    _W_ND,
    _W_OK,
    _W_Q,
    WORK_SIZE,
    _affine,
    _cond,
    _forces_r6,
    _jacobian_rows,
    _pose_ok,
    _rotation6,
)
from .params import DOF_NAMES

__all__ = ["NAME", "AXES", "POSE_LIMITS", "LIMIT_NAMES", "NUMERIC_COLUMNS", "ID_COLUMNS", "EXCURSION_STEP",
           "MANOEUVRES", "TRAJECTORY_SPLINES", "evaluate", "neutral_of", "manoeuvre", "read_trajectory"]

AXES = DOF_NAMES
#: The pose limits in the order of the margin vector (the names of :func:`.workspace.margins_batch`).
POSE_LIMITS = (("heave_range", "attitude_range")
               + tuple(f"assembly leg {i + 1}" for i in range(6))
               + tuple(f"angle_range leg {i + 1}" for i in range(6))
               + tuple(f"transmission leg {i + 1}" for i in range(6))
               + ("singular",))
LIMIT_NAMES = (POSE_LIMITS + tuple(f"speed_max leg {i + 1}" for i in range(6))
               + tuple(f"torque_range leg {i + 1}" for i in range(6)))
_NPOSE = len(POSE_LIMITS)
# offsets in the margin vector
_M_HEAVE, _M_ATT, _M_ASM, _M_ANG, _M_TR, _M_SING = 0, 1, 2, 8, 14, 20
#: the search spans of :func:`.workspace.excursions` (m; roll and pitch 90 deg, yaw 180 deg): scanned in
#: 1 % steps, 100 at most
_SPAN = (1.0, 1.0, 1.0, 0.5 * math.pi, 0.5 * math.pi, math.pi)
EXCURSION_STEP = tuple(0.01 * s for s in _SPAN)
_NSTEPS = 100
_TOL = 1e-12

#: the standard manoeuvres a sweep flies by default: the comparison's family of :mod:`.motion` (heave, roll,
#: pitch alone and all three at once, sized by the base's own workspace)
MANOEUVRES = ("heave", "roll", "pitch", "rph")
#: the splines a trajectory CSV's missing rates may come from
TRAJECTORY_SPLINES = SPLINES
#: the neutral poses (n, 6) of flat vectors (n, NFLAT) (:func:`.design.neutral_pose_of`)
neutral_of = neutral_pose_of

NUMERIC_COLUMNS = row_columns(6, AXES, len(LIMIT_NAMES))
ID_COLUMNS = id_columns(NUMERIC_COLUMNS)
_NC = len(NUMERIC_COLUMNS)
_C_FORCE, _C_SPEED, _C_POWER = 3, 10, 17     # the peak, then leg 1..6
_C_AX = 24                                    # 10 columns per axis
_C_MARGIN = _C_AX + 60


@nb.njit(**_JIT)
def _state(th, lim, x, dx, ddx, work, J, f):
    """The torques ``f`` at ``x, dx, ddx``, the legs in ``work``, ``J = dtheta/dx``; returns ``det J_w``."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    det = _forces_r6(th, x, dx, ddx, sr, cr, sp, cp, sy, cy, work, f)
    _jacobian_rows(th, work, sr, cr, sy, cy, J)
    return det


@nb.njit(**_JIT)
def _margins(th, lim, x, det, J, work, m, raw):
    """Every pose limit's margin at ``x`` into ``m`` (:data:`POSE_LIMITS` order) from what :func:`_state`
    left (module docstring); ``raw``: the singularity as ``singular_cond - cond`` (the unit of
    :func:`.workspace.margins_batch`, whose smallest margin names an excursion's end) instead of its
    logarithm. ``inf`` where a limit is not given."""
    m[_M_HEAVE] = min(x[2] - lim[_HLO], lim[_HHI] - x[2])
    m[_M_ATT] = lim[_ATT] - max(abs(x[3]), abs(x[4]))
    R = _rotation6(math.sin(x[3]), math.cos(x[3]), math.sin(x[4]), math.cos(x[4]), math.sin(x[5]),
                   math.cos(x[5]))
    a, s = th[_A], th[_S]
    angles = lim[_TLO] > -np.inf or lim[_THI] < np.inf
    trans = lim[_CTR] > -1.5
    mu_max = math.acos(lim[_CTR]) if trans else 0.0
    for i in range(6):
        r0, r1, r2 = _apply(R, th[_MPT + 3 * i], th[_MPT + 3 * i + 1], th[_MPT + 3 * i + 2])
        d0 = x[0] + r0 - th[_B + 3 * i]
        d1 = x[1] + r1 - th[_B + 3 * i + 1]
        d2 = x[2] + r2 - th[_B + 3 * i + 2]
        M = d0 * th[_U + 3 * i] + d1 * th[_U + 3 * i + 1] + d2 * th[_U + 3 * i + 2]
        L = (d0 * d0 + d1 * d1 + d2 * d2 + a * a - s * s) / (2.0 * a)
        m[_M_ASM + i] = math.sqrt(M * M + d2 * d2) - abs(L)
        ok = work[_W_OK + i] > 0.0
        q = work[_W_Q + i]
        if not angles:
            m[_M_ANG + i] = np.inf
        else:
            m[_M_ANG + i] = min(q - lim[_TLO], lim[_THI] - q) if ok else -np.inf
        if not trans:
            m[_M_TR + i] = np.inf
        else:
            m[_M_TR + i] = mu_max - math.acos(min(1.0, max(-1.0, work[_W_ND + i]))) if ok else -np.inf
    sign = lim[_SIGN]
    beyond = not (det * sign > 0.0) if sign != 0.0 else not (abs(det) > 0.0)
    if beyond:
        m[_M_SING] = -np.inf
    else:
        c = _cond(lim, J, work)
        if raw:
            m[_M_SING] = lim[_COND] - c
        else:
            m[_M_SING] = math.log(lim[_COND]) - math.log(c) if c < np.inf else -np.inf


@nb.njit(**_JIT, inline="always")
def _metric(r):
    return r == _M_HEAVE or _M_ASM <= r < _M_ANG


@nb.njit(**_JIT)
def _binding(m, inv_l):
    """The pose limit with the smallest margin, lengths relative to ``L`` (``platform_radius``)."""
    b, bv = 0, np.inf
    for r in range(_NPOSE):
        v = m[r] * inv_l if _metric(r) else m[r]
        if v < bv:
            b, bv = r, v
    return b


@nb.njit(**_JIT)
def _smallest(m):
    """The pose limit with the smallest margin in its own unit, the first of equals (as
    :func:`.workspace.binding_limit`)."""
    b, bv = 0, m[0]
    for r in range(1, _NPOSE):
        if m[r] < bv:
            b, bv = r, m[r]
    return b


@nb.njit(**_JIT)
def _inside(th, lim, x, zero, work, J, f):
    """Whether ``x`` is inside every pose limit (the compiled test of the machine's kernel)."""
    det = _state(th, lim, x, zero, zero, work, J, f)
    return _pose_ok(lim, x, det, J, work)


@nb.njit(**_JIT)
def _excursion(th, lim, x0, a, sign, step, x, zero, work, J, f):
    """From ``x0`` along axis ``a`` (direction ``sign``): the scan in ``step`` (at most :data:`_NSTEPS`) and
    the bisection to :data:`_TOL` of :func:`.workspace.excursions`. Returns the last travel inside and
    whether a limit stopped it (``x`` is then the pose just outside)."""
    for j in range(6):
        x[j] = x0[j]
    lo, hi = 0.0, -1.0
    for k in range(1, _NSTEPS + 1):
        s = step * k
        x[a] = x0[a] + sign * s
        if not _inside(th, lim, x, zero, work, J, f):
            hi = s
            break
        lo = s
    if hi < 0.0:
        return step * _NSTEPS, False
    while hi - lo > _TOL:
        mid = 0.5 * (lo + hi)
        x[a] = x0[a] + sign * mid
        if _inside(th, lim, x, zero, work, J, f):
            lo = mid
        else:
            hi = mid
    x[a] = x0[a] + sign * hi
    return lo, True


@nb.njit(**_JIT)
def _evaluate_one(fl, IN, steps, row, th, lim, x0, work, J, m, mins, seen, peaks, x, dx, ddx, f, zero, A,
                  res):
    """One design: flat vector ``fl``, the motions ``IN`` (18, N); the row of numbers into ``row``."""
    row[:] = np.nan
    _build(fl, th, lim, x0)
    inv_l = 1.0 / lim[_L]
    det = _state(th, lim, x0, zero, zero, work, J, f)
    lim[_SIGN] = 1.0 if det > 0.0 else (-1.0 if det < 0.0 else 0.0)     # the neutral pose's branch
    _margins(th, lim, x0, det, J, work, m, False)
    for r in range(_NPOSE):
        if not m[r] >= 0.0:  # the neutral pose itself is outside: nothing else is defined
            b = _binding(m, inv_l)
            row[0], row[1] = 0.0, b
            row[2] = m[b] * inv_l if _metric(b) else m[b]
            return
    # ---- along the motions: where a leg does not assemble, the limits without a value there are not judged
    # (its crank angle, transmission and rate; every torque and the singularity): its assembly margin says
    # what breaks (as motionbase check, :func:`.motion._defined`)
    for r in range(_NPOSE + 12):
        mins[r] = np.inf
        seen[r] = False
    peaks[:] = 0.0
    n = IN.shape[1]
    for k in range(n):
        for j in range(6):
            x[j], dx[j], ddx[j] = IN[j, k], IN[6 + j, k], IN[12 + j, k]
        det = _state(th, lim, x, dx, ddx, work, J, f)
        _margins(th, lim, x, det, J, work, m, False)
        apart = False
        for i in range(6):
            if not work[_W_OK + i] > 0.0:
                apart = True
        for r in range(_NPOSE):
            if _M_ANG <= r < _M_SING and not work[_W_OK + (r - _M_ANG) % 6] > 0.0:
                continue
            if r == _M_SING and apart:
                continue
            mins[r] = min(mins[r], m[r])
            seen[r] = True
        for i in range(6):
            v, fi = work[_W_DQ + i], f[i]
            if work[_W_OK + i] > 0.0:
                peaks[6 + i] = max(peaks[6 + i], abs(v))
                seen[_NPOSE + i] = True
            if apart:
                continue
            seen[_NPOSE + 6 + i] = True
            if not (math.isfinite(fi) and abs(det) > 1e-12):   # singular (the singular limit says so)
                mins[_NPOSE + 6 + i] = -np.inf
                continue
            peaks[i] = max(peaks[i], abs(fi))
            peaks[12 + i] = max(peaks[12 + i], abs(fi * v))
            mins[_NPOSE + 6 + i] = min(mins[_NPOSE + 6 + i], fi - lim[_FLO], lim[_FHI] - fi)
    given_angle = lim[_TLO] > -np.inf or lim[_THI] < np.inf
    given_torque = lim[_FLO] > -np.inf or lim[_FHI] < np.inf
    for i in range(6):
        row[_C_FORCE + 1 + i], row[_C_SPEED + 1 + i] = peaks[i], peaks[6 + i]
        row[_C_POWER + 1 + i] = peaks[12 + i]
        mins[_NPOSE + i] = min(mins[_NPOSE + i], lim[_VMAX] - peaks[6 + i])
        # a given limit that has no value at any sample: not defined (null in the table)
        if not seen[_M_ANG + i] and given_angle:
            mins[_M_ANG + i] = np.nan
        if not seen[_M_TR + i] and lim[_CTR] > -1.5:
            mins[_M_TR + i] = np.nan
        if not seen[_NPOSE + i] and lim[_VMAX] < np.inf:
            mins[_NPOSE + i] = np.nan
        if not seen[_NPOSE + 6 + i] and given_torque:
            mins[_NPOSE + 6 + i] = np.nan
    if not seen[_M_SING]:
        mins[_M_SING] = np.nan
    row[_C_FORCE] = peaks[0:6].max()
    row[_C_SPEED] = peaks[6:12].max()
    row[_C_POWER] = peaks[12:18].max()
    feasible = True
    for r in range(_NPOSE + 12):
        row[_C_MARGIN + r] = mins[r]
        if not mins[r] >= 0.0:
            feasible = False
    row[0] = 1.0 if feasible else 0.0
    b = _binding(mins[:_NPOSE], inv_l)
    bv = mins[b] * inv_l if _metric(b) else mins[b]
    for r in range(_NPOSE, _NPOSE + 12):  # speeds and torques, relative to their limit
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
            s, stopped = _excursion(th, lim, x0, a, sign, steps[a], x, zero, work, J, f)
            row[c + side] = x0[a] + sign * s
            if stopped:
                det = _state(th, lim, x, zero, zero, work, J, f)
                _margins(th, lim, x, det, J, work, m, True)
                row[c + 2 + side] = _smallest(m)
            else:
                row[c + 2 + side] = -1.0
    det = _affine(th, x0, zero, f, A, work)
    _state(th, lim, x0, zero, zero, work, J, dx)
    for a in range(6):
        c = _C_AX + 10 * a
        if lim[_VMAX] < np.inf:
            leg, big = 0, 0.0
            for i in range(6):
                if abs(J[i, a]) > big:
                    big, leg = abs(J[i, a]), i
            row[c + 4] = lim[_VMAX] / big if big > 0.0 else np.inf
            row[c + 5] = _NPOSE + leg
        if lim[_FLO] > -np.inf or lim[_FHI] < np.inf:
            _accel_bounds(f, A, lim[_FLO], lim[_FHI], a, res)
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
    work = np.empty(WORK_SIZE + 12)
    J = np.empty((6, 6))
    m = np.empty(_NPOSE)
    mins = np.empty(_NPOSE + 12)
    seen = np.zeros(_NPOSE + 12, np.bool_)
    peaks = np.empty(18)
    x, dx, ddx, f, zero = np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.zeros(6)
    A = np.empty((6, 6))
    res = np.empty(4)
    fl = base.copy()
    for d in range(values.shape[0]):
        fl[:] = base
        for k in range(slots.shape[0]):
            for s in range(slots.shape[1]):
                if slots[k, s] >= 0:
                    fl[slots[k, s]] = values[d, k]
        _evaluate_one(fl, IN, steps, OUT[d], th, lim, x0, work, J, m, mins, seen, peaks, x, dx, ddx, f, zero,
                      A, res)


def evaluate(base: np.ndarray, slots: np.ndarray, values: np.ndarray, motions: np.ndarray,
             steps: tuple[float, ...] = EXCURSION_STEP) -> np.ndarray:
    """Rows (D, len(NUMERIC_COLUMNS)) of designs (see :func:`_evaluate_many`); ``motions`` (18, N)."""
    if np.asarray(base).shape != (NFLAT,):
        raise ValueError(f"a rotary6 design vector has {NFLAT} numbers, got {np.shape(base)}")
    out = np.empty((np.shape(values)[0], _NC))
    _evaluate_many(np.ascontiguousarray(base, np.float64), np.ascontiguousarray(slots, np.int64),
                   np.ascontiguousarray(values, np.float64), np.ascontiguousarray(motions, np.float64),
                   np.asarray(steps, np.float64), out)
    return out


def manoeuvre(base, name: str, samples: int, period: float = 3.0
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``x, dx, ddx`` (N, 6) of a standard manoeuvre about the base's neutral pose: the comparison's
    ``heave``, ``roll``, ``pitch`` or ``rph`` (:func:`.motion.compare_manoeuvres`, sized by the base's
    workspace) over ``period`` s."""
    from .motion import manoeuvre as own

    tr = own(base, name, samples, period)
    return tr.x, tr.dx, tr.ddx


def read_trajectory(path: str, spline: str = "quintic"):
    """A trajectory CSV (``t,surge,sway,heave,roll,pitch,yaw`` and optionally the rates) as a
    :class:`~motionbase.trajectory.Trajectory` (:func:`motionbase.trajectory.load_trajectory_csv`)."""
    return load_trajectory_csv(path, spline=spline, names=DOF_NAMES)
