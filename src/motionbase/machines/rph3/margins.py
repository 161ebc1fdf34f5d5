"""Limit margins of poses and motions, compiled: the core every other workspace question uses.

Margin table, units and the binding rule: see :mod:`motionbase.workspace`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np

from ...params import ParameterError, Parameters
from ..ups import _segment_distance
from . import fast
from .fast import _JIT, _apply, _leg_axis, _rotation, _sym_eig3

AXES = ("heave", "roll", "pitch")
_PAIRS = ((0, 1), (0, 2), (1, 2), (0, 3), (1, 3), (2, 3))  # leg 3 == the central leg


def _pair_name(i: int, j: int) -> str:
    return f"interference legs {i + 1}-{'central' if j == 3 else j + 1}"


#: Names of the pose limits, in the order of the margin vector (spec, "names of limits").
POSE_LIMITS = (("heave_range", "attitude_range")
               + tuple(f"length_range leg {i}" for i in (1, 2, 3))
               + tuple(f"base_cone leg {i}" for i in (1, 2, 3))
               + tuple(f"platform_cone leg {i}" for i in (1, 2, 3))
               + tuple(_pair_name(i, j) for i, j in _PAIRS)
               + ("singular",))
#: Limits that only a motion has (rates and forces), after the pose limits.
MOTION_LIMITS = (tuple(f"speed_max leg {i}" for i in (1, 2, 3))
                 + tuple(f"force_range leg {i}" for i in (1, 2, 3)))
LIMIT_NAMES = POSE_LIMITS + MOTION_LIMITS
_NPOSE = len(POSE_LIMITS)  # 18
_SING = _NPOSE - 1
#: unit of each pose margin: 0 = metres, 1 = radians, 2 = dimensionless
_UNIT = np.array([0, 1, 0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 2], dtype=np.int64)

# layout of the flat limit vector
_HLO, _HHI, _QLO, _QHI, _CBASE, _BASE, _CPLAT, _PLAT, _DIAM, _LOGC, _L, _DETS = range(12)
_VMAX, _FLO, _FHI = 12, 13, 14
_LIMSIZE = 15


class WorkspaceError(ValueError):
    """A workspace question has no answer: e.g. the neutral pose is outside the workspace."""


# ---------------------------------------------------------------------------
# compiled kernels
# ---------------------------------------------------------------------------


@nb.njit(**_JIT)
def _geometry(th, h, phi, psi, P, E, Q):
    """Platform points ``A_i`` (P, 3x3), unit leg axes (E) and lengths (Q); returns the rotation
    (9-tuple) and ``det J~`` with ``J~`` the homogeneous task Jacobian, and its condition number."""
    R = _rotation(phi, psi)
    cf, sf = R[4], R[7]
    for i in range(3):
        rho0, rho1, rho2, q, ex, ey, ez = _leg_axis(th, i, h, R)
        P[3 * i], P[3 * i + 1], P[3 * i + 2] = rho0, rho1, h + rho2
        E[3 * i], E[3 * i + 1], E[3 * i + 2] = ex, ey, ez
        Q[i] = q
    return R, cf, sf


@nb.njit(**_JIT)
def _condition(th, lim, R, P, E, h):
    """``det J_x`` and ``cond_2(J~)`` from the leg axes (rows ``e_i^T G_i``, see fast._jacobian_row)."""
    cf, sf = R[4], R[7]
    inv_l = 1.0 / lim[_L]
    j = np.empty(9)
    for i in range(3):
        rho0, rho1, rho2 = P[3 * i], P[3 * i + 1], P[3 * i + 2] - h
        ex, ey, ez = E[3 * i], E[3 * i + 1], E[3 * i + 2]
        j[3 * i] = ez
        j[3 * i + 1] = (-ey * rho2 + ez * rho1) * inv_l
        j[3 * i + 2] = (ex * (cf * rho2 - sf * rho1) + ey * sf * rho0 - ez * cf * rho0) * inv_l
    det = (j[0] * (j[4] * j[8] - j[5] * j[7]) - j[1] * (j[3] * j[8] - j[5] * j[6])
           + j[2] * (j[3] * j[7] - j[4] * j[6]))
    m00 = j[0] * j[0] + j[3] * j[3] + j[6] * j[6]
    m01 = j[0] * j[1] + j[3] * j[4] + j[6] * j[7]
    m02 = j[0] * j[2] + j[3] * j[5] + j[6] * j[8]
    m11 = j[1] * j[1] + j[4] * j[4] + j[7] * j[7]
    m12 = j[1] * j[2] + j[4] * j[5] + j[7] * j[8]
    m22 = j[2] * j[2] + j[5] * j[5] + j[8] * j[8]
    e1, e2 = _sym_eig3(m00, m01, m02, m11, m12, m22)
    # smallest eigenvalue det(M)/(e1 e2) = det(J~)^2/(e1 e2): accurate near a singularity
    if det == 0.0 or e2 <= 0.0:
        return det / (lim[_L] * lim[_L]), np.inf
    return det / (lim[_L] * lim[_L]), e1 * math.sqrt(e2) / abs(det)


@nb.njit(**_JIT)
def _pose_margins(th, lim, h, phi, psi, m, P, E, Q):
    """All 18 pose margins into ``m`` (order of :data:`POSE_LIMITS`); returns ``cond(J~)`` and
    ``det J_x``. ``P, E`` (9,), ``Q`` (3,) are scratch."""
    R, cf, sf = _geometry(th, h, phi, psi, P, E, Q)
    m[0] = min(h - lim[_HLO], lim[_HHI] - h)
    m[1] = 0.5 * math.pi - max(abs(phi), abs(psi))
    nx, ny, nz = R[2], R[5], R[8]  # platform normal R z
    for i in range(3):
        q = Q[i]
        ex, ey, ez = E[3 * i], E[3 * i + 1], E[3 * i + 2]
        m[2 + i] = min(q - lim[_QLO], lim[_QHI] - q)
        if lim[_BASE] < np.inf:
            m[5 + i] = lim[_BASE] - math.acos(min(1.0, max(-1.0, ez)))
        else:
            m[5 + i] = np.inf
        if lim[_PLAT] < np.inf:
            m[8 + i] = lim[_PLAT] - math.acos(min(1.0, max(-1.0, ex * nx + ey * ny + ez * nz)))
        else:
            m[8 + i] = np.inf
    d = lim[_DIAM]
    for k in range(6):
        if d > -np.inf:
            m[11 + k] = _pair_distance(th, k, h, P) - d
        else:
            m[11 + k] = np.inf
    det, cond = _condition(th, lim, R, P, E, h)
    if lim[_DETS] != 0.0 and det * lim[_DETS] <= 0.0:
        m[_SING] = -np.inf
    else:
        m[_SING] = lim[_LOGC] - math.log(cond)
    return cond, det


@nb.njit(**_JIT)
def _pair_distance(th, k, h, P):
    """Distance between the axes of pair ``k`` of ``_PAIRS`` (legs 1-2, 1-3, 2-3, i-central)."""
    if k < 3:
        i, j = (0, 1) if k == 0 else ((0, 2) if k == 1 else (1, 2))
        return _segment_distance(th[3 * i], th[3 * i + 1], th[3 * i + 2],
                                 P[3 * i], P[3 * i + 1], P[3 * i + 2],
                                 th[3 * j], th[3 * j + 1], th[3 * j + 2],
                                 P[3 * j], P[3 * j + 1], P[3 * j + 2])
    i = k - 3
    return _segment_distance(th[3 * i], th[3 * i + 1], th[3 * i + 2],
                             P[3 * i], P[3 * i + 1], P[3 * i + 2], 0.0, 0.0, 0.0, 0.0, 0.0, h)


@nb.njit(**_JIT)
def _feasible(th, lim, h, phi, psi, P, E, Q):
    """True when every pose limit holds (cheap path: cosines instead of angles, early exit)."""
    if h < lim[_HLO] or h > lim[_HHI] or abs(phi) >= 0.5 * math.pi or abs(psi) >= 0.5 * math.pi:
        return False
    R, cf, sf = _geometry(th, h, phi, psi, P, E, Q)
    nx, ny, nz = R[2], R[5], R[8]
    for i in range(3):
        if Q[i] < lim[_QLO] or Q[i] > lim[_QHI]:
            return False
        ex, ey, ez = E[3 * i], E[3 * i + 1], E[3 * i + 2]
        if ez < lim[_CBASE] or ex * nx + ey * ny + ez * nz < lim[_CPLAT]:
            return False
    d = lim[_DIAM]
    if d > -np.inf:
        for k in range(6):
            if _pair_distance(th, k, h, P) < d:
                return False
    det, cond = _condition(th, lim, R, P, E, h)
    if lim[_DETS] != 0.0 and det * lim[_DETS] <= 0.0:
        return False
    return math.log(cond) <= lim[_LOGC]


@nb.njit(**_JIT)
def _binding(m, inv_l):
    """Index of the smallest margin normalised to a length (metres / L, radians, log-cond)."""
    best, arg = np.inf, 0
    for k in range(m.shape[0]):
        v = m[k] * inv_l if (k == 0 or 2 <= k <= 4 or 11 <= k <= 16) else m[k]
        if v < best - 1e-9 * (1.0 + abs(best)) or k == 0:  # ties (symmetric legs) go to the first
            best, arg = v, k
    return arg


@nb.njit(**_JIT)
def _margins_many(th, lim, X, M, cond, det):
    P, E, Q = np.empty(9), np.empty(9), np.empty(3)
    for n in range(X.shape[0]):
        cond[n], det[n] = _pose_margins(th, lim, X[n, 0], X[n, 1], X[n, 2], M[n], P, E, Q)


@nb.njit(**_JIT)
def _check_many(th, lim, X, feasible, binding, cond):
    """Per pose: in the workspace, binding limit and ``cond(J~)``, without storing margins."""
    P, E, Q = np.empty(9), np.empty(9), np.empty(3)
    m = np.empty(_NPOSE)
    inv_l = 1.0 / lim[_L]
    for n in range(X.shape[0]):
        cond[n], _ = _pose_margins(th, lim, X[n, 0], X[n, 1], X[n, 2], m, P, E, Q)
        ok = True
        for k in range(_NPOSE):
            if not m[k] >= 0.0:
                ok = False
                break
        feasible[n] = ok
        binding[n] = _binding(m, inv_l)


@nb.njit(**_JIT)
def _check_grid(th, lim, H, PHI, PSI, feasible, binding, cond):
    """:func:`_check_many` on the grid ``H x PHI x PSI`` (outputs shaped (nh, nphi, npsi))."""
    P, E, Q = np.empty(9), np.empty(9), np.empty(3)
    m = np.empty(_NPOSE)
    inv_l = 1.0 / lim[_L]
    for a in range(H.shape[0]):
        for b in range(PHI.shape[0]):
            for c in range(PSI.shape[0]):
                cond[a, b, c], _ = _pose_margins(th, lim, H[a], PHI[b], PSI[c], m, P, E, Q)
                ok = True
                for k in range(_NPOSE):
                    if not m[k] >= 0.0:
                        ok = False
                        break
                feasible[a, b, c] = ok
                binding[a, b, c] = _binding(m, inv_l)


@nb.njit(**_JIT)
def _trace_h(th, phi, psi):
    """``tr H`` of eq. (23): ``H = [A_1 - M, A_2 - M, A_3 - M]`` in ``X0Y0Z0`` (columns)."""
    R = _rotation(phi, psi)
    t = 0.0
    for k in range(3):
        r = _apply(R, th[9 + 3 * k], th[10 + 3 * k], th[11 + 3 * k])
        t += r[k]
    return t


# ---------------------------------------------------------------------------
# the model
# ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class WorkspaceModel:
    """The machine and its limits packed for the compiled kernels (immutable).

    ``theta`` is :func:`motionbase.fast.build_model`'s vector; ``lim`` the limits
    (``inf`` where a limit is not given); ``neutral`` the neutral pose.
    """

    params: Parameters
    theta: np.ndarray
    lim: np.ndarray
    neutral: np.ndarray

    @cached_property
    def fast_model(self) -> fast.Model:
        return fast.Model(self.params, self.theta)

    @property
    def characteristic_length(self) -> float:
        return float(self.lim[_L])

    def limits_used(self) -> dict:
        """Which limits are checked, with their values (for every report)."""
        p = self.params
        given = p.limits_given()
        return {
            "given": given,
            "not_given": [k for k in ("legs.length_range", "legs.force_range", "legs.speed_max",
                                      "legs.diameter", "joints.base_cone_deg", "joints.platform_cone_deg")
                          if k not in given],
            "always": {"geometry.heave_range": p.heave_range.tolist(),
                       "attitude_range_rad": [-0.5 * math.pi, 0.5 * math.pi],
                       "geometry.singular_cond": p.singular_cond,
                       "characteristic_length_m": self.characteristic_length},
        }


def _limit_vector(params: Parameters, det_sign: float) -> np.ndarray:
    lim = np.empty(_LIMSIZE)
    lim[_HLO], lim[_HHI] = params.heave_range
    lim[_QLO], lim[_QHI] = params.length_range if params.length_range is not None else (-np.inf, np.inf)
    for ic, ia, value in ((_CBASE, _BASE, params.base_cone_deg), (_CPLAT, _PLAT, params.platform_cone_deg)):
        if value is None:
            lim[ic], lim[ia] = -2.0, np.inf
        else:
            lim[ia] = math.radians(value)
            lim[ic] = math.cos(lim[ia])
    lim[_DIAM] = params.diameter if params.diameter is not None else -np.inf
    lim[_LOGC] = math.log(params.singular_cond)
    lim[_L] = params.characteristic_length
    lim[_DETS] = det_sign
    lim[_VMAX] = params.speed_max if params.speed_max is not None else np.inf
    lim[_FLO], lim[_FHI] = params.force_range if params.force_range is not None else (-np.inf, np.inf)
    return lim


def build_workspace(params: Parameters, check_neutral: bool = True) -> WorkspaceModel:
    """Pack ``params`` and its limits for the kernels (once per machine).

    The assembly branch is the one of the neutral pose (the sign of ``det J_x`` there).
    With ``check_neutral`` (default) a neutral pose outside the workspace raises
    :class:`~motionbase.params.ParameterError` naming ``geometry.neutral`` and the limit.
    """
    theta = fast.build_model(params).theta
    x0 = params.neutral_pose
    lim = _limit_vector(params, 0.0)
    m = np.empty((1, _NPOSE))
    cond, det = np.empty(1), np.empty(1)
    _margins_many(theta, lim, x0[None], m, cond, det)
    lim[_DETS] = 1.0 if det[0] > 0 else (-1.0 if det[0] < 0 else 0.0)
    lim.flags.writeable = False
    x0.flags.writeable = False
    model = WorkspaceModel(params, theta, lim, x0)
    if check_neutral:
        bad = [POSE_LIMITS[k] for k in range(_NPOSE) if not m[0, k] >= 0.0]
        if bad:
            what = "geometry.neutral" if params.neutral is not None else \
                "geometry.neutral (default: mid heave, level)"
            raise ParameterError(f"{what}: the neutral pose ({x0[0]:g} m, {x0[1]:g} rad, {x0[2]:g} rad) "
                                 f"is outside the workspace: {', '.join(bad)}")
    return model


def _poses(x: np.ndarray) -> np.ndarray:
    X = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=np.float64)))
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"poses must have shape (3,) or (N, 3), got {np.shape(x)}")
    return X


# ---------------------------------------------------------------------------
# poses
# ---------------------------------------------------------------------------
def limit_margins(model: WorkspaceModel, x: np.ndarray) -> np.ndarray:
    """Margins (N, 18) of every pose limit at poses ``x`` (N, 3), columns as :data:`POSE_LIMITS`
    (``inf`` for a limit that is not given)."""
    X = _poses(x)
    M = np.empty((X.shape[0], _NPOSE))
    cond, det = np.empty(X.shape[0]), np.empty(X.shape[0])
    _margins_many(model.theta, model.lim, X, M, cond, det)
    return M


@dataclass(frozen=True)
class PoseCheck:
    """Per pose: ``feasible`` (N,) bool, ``binding`` (N,) index into :data:`POSE_LIMITS`
    (outside: the most violated limit; inside: the nearest), ``cond`` (N,) of ``J~``."""

    feasible: np.ndarray
    binding: np.ndarray
    cond: np.ndarray

    def binding_names(self) -> list[str]:
        return [POSE_LIMITS[k] for k in self.binding]


def check_poses(model: WorkspaceModel, x: np.ndarray) -> PoseCheck:
    """Workspace membership, binding limit and dexterity of poses ``x`` (N, 3), compiled."""
    X = _poses(x)
    n = X.shape[0]
    feasible, binding, cond = np.empty(n, bool), np.empty(n, np.int8), np.empty(n)
    _check_many(model.theta, model.lim, X, feasible, binding, cond)
    return PoseCheck(feasible, binding, cond)


def homogeneous_jacobian(model: WorkspaceModel, x: np.ndarray) -> np.ndarray:
    """``J~ = J_x diag(1, 1/L, 1/L)`` (N, 3, 3): leg rates per (m/s, arc speed at ``L``)."""
    from .kinematics import task_jacobian

    L = model.characteristic_length
    return task_jacobian(model.params, _poses(x)) * np.array([1.0, 1.0 / L, 1.0 / L])


def jacobian_condition(model: WorkspaceModel, x: np.ndarray) -> np.ndarray:
    """``cond_2(J~)`` (N,), compiled (the kernel's closed-form eigenvalues)."""
    return check_poses(model, x).cond


def wrench_matrix(model: WorkspaceModel, x: np.ndarray) -> np.ndarray:
    """The 6x6 wrench matrix (N, 6, 6) of the platform, dimensionally homogeneous.

    Columns 0-2: the actuation wrenches, unit forces along ``e_i`` through ``A_i``;
    columns 3-5: the central leg's constraint wrenches, unit forces along ``X0`` and
    ``Y0`` through ``M`` and a unit couple along ``X0 x y'`` (``y' = Rx(phi) Y0``), which
    do no work on its three freedoms (heave, roll about ``X0``, pitch about ``y'``).
    Rows: force, then moment about ``M`` divided by ``L``. It loses rank exactly where
    ``J_x`` does (the constraint wrenches never lose rank: rows 3-5 of columns 3-5 are
    orthonormal), see :func:`singularities`.
    """
    from .kinematics import inverse_kinematics

    X = _poses(x)
    k = inverse_kinematics(model.params, X)
    L = model.characteristic_length
    n = X.shape[0]
    W = np.zeros((n, 6, 6))
    W[:, :3, :3] = np.swapaxes(k.e, 1, 2)
    W[:, 3:, :3] = np.swapaxes(np.cross(k.r, k.e), 1, 2) / L
    phi = X[:, 1]
    W[:, 0, 3] = 1.0
    W[:, 1, 4] = 1.0
    W[:, 3:, 5] = np.stack([np.zeros(n), -np.sin(phi), np.cos(phi)], -1)
    return W


def trace_h(model: WorkspaceModel, x: np.ndarray) -> np.ndarray:
    """``tr H`` (N,) of eq. (23), where the paper's forward-kinematics route divides by zero."""
    from .kinematics import rotation

    X = _poses(x)
    r = np.einsum("nij,kj->nki", rotation(X[:, 1], X[:, 2]), model.params.platform_points)
    return r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]


# ---------------------------------------------------------------------------
# along a motion
# ---------------------------------------------------------------------------
def motion_margins(model: WorkspaceModel, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray
                   ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Margins (N, 24) of every limit along a motion (columns :data:`LIMIT_NAMES`) and the raw
    values they come from: ``q, dq`` (N, 3) leg lengths and rates, ``f`` (N, 3) leg forces
    (NaN at singular samples), ``cond`` (N,)."""
    from .kinematics import inverse_kinematics

    X = _poses(x)
    DX, DDX = _poses(dx), _poses(ddx)
    if DX.shape != X.shape or DDX.shape != X.shape:
        raise ValueError("x, dx and ddx must have the same shape (N, 3)")
    n = X.shape[0]
    M = np.empty((n, len(LIMIT_NAMES)))
    cond, det = np.empty(n), np.empty(n)
    _margins_many(model.theta, model.lim, X, M[:, :_NPOSE], cond, det)
    k = inverse_kinematics(model.params, X, DX)
    M[:, _NPOSE:_NPOSE + 3] = model.lim[_VMAX] - np.abs(k.dq)
    F, _ = fast.forces_soa(model.fast_model, X, DX, DDX)
    f = np.ascontiguousarray(F.T)
    f[~(cond < 1e12)] = np.nan
    flo, fhi = model.lim[_FLO], model.lim[_FHI]
    if np.isfinite(flo) or np.isfinite(fhi):
        fm = np.minimum(f - flo, fhi - f)
        M[:, _NPOSE + 3:] = np.where(np.isnan(fm), -np.inf, fm)
    else:
        M[:, _NPOSE + 3:] = np.inf
    return M, {"q": k.q, "dq": k.dq, "f": f, "cond": cond}


@dataclass(frozen=True)
class Violation:
    """One violated limit along a motion: ``first`` and ``worst`` sample (0-based), the
    ``value`` there (m, rad, m/s, N or the condition number) and the ``limit`` it breaks."""

    name: str
    first: int
    worst: int
    value: float
    limit: float | list[float]
    unit: str

    def as_dict(self, t: np.ndarray | None = None, row_offset: int = 1) -> dict:
        d = {"limit": self.name, "first_row": self.first + row_offset, "worst_row": self.worst + row_offset,
             "worst_value": self.value, "allowed": self.limit, "unit": self.unit}
        if t is not None:
            d["first_t"], d["worst_t"] = float(t[self.first]), float(t[self.worst])
        return d


def check_motion(model: WorkspaceModel, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray
                 ) -> tuple[list[Violation], np.ndarray]:
    """Every limit along a motion: the violations (empty when within limits) and the smallest
    margin of each limit over the motion (24,)."""
    M, raw = motion_margins(model, x, dx, ddx)
    X = _poses(x)
    out = []
    for k, name in enumerate(LIMIT_NAMES):
        bad = ~(M[:, k] >= 0)
        if not bad.any():
            continue
        first = int(np.argmax(bad))
        worst = int(np.argmin(np.where(np.isnan(M[:, k]), -np.inf, M[:, k])))
        value, limit, unit = _raw_value(model, k, worst, M[worst, k], X, raw)
        out.append(Violation(name, first, worst, value, limit, unit))
    return out, np.min(M, axis=0)


def _raw_value(model: WorkspaceModel, k: int, n: int, margin: float, X: np.ndarray, raw: dict):
    p, lim = model.params, model.lim
    name = LIMIT_NAMES[k]
    leg = int(name[-1]) - 1 if name[-1].isdigit() else None
    if name == "heave_range":
        return float(X[n, 0]), p.heave_range.tolist(), "m"
    if name == "attitude_range":
        return float(0.5 * math.pi - margin), [-0.5 * math.pi, 0.5 * math.pi], "rad"
    if name.startswith("length_range"):
        return float(raw["q"][n, leg]), p.length_range.tolist(), "m"
    if name.startswith("base_cone"):
        return float(lim[_BASE] - margin), float(lim[_BASE]), "rad"
    if name.startswith("platform_cone"):
        return float(lim[_PLAT] - margin), float(lim[_PLAT]), "rad"
    if name.startswith("interference"):
        return float(margin + lim[_DIAM]), float(lim[_DIAM]), "m"
    if name == "singular":
        return float(raw["cond"][n]), p.singular_cond, "condition number"
    if name.startswith("speed_max"):
        return float(abs(raw["dq"][n, leg])), float(lim[_VMAX]), "m/s"
    f = raw["f"][n, leg]
    return (float(f) if np.isfinite(f) else math.inf), p.force_range.tolist(), "N"




# ---------------------------------------------------------------------------
# on a grid, and the nearest pose where a function vanishes
# ---------------------------------------------------------------------------
def _centres(lo: float, hi: float, n: int) -> np.ndarray:
    edges = np.linspace(lo, hi, n + 1)
    return 0.5 * (edges[:-1] + edges[1:])


@dataclass(frozen=True)
class GridCells:
    """The workspace at cell centres of ``heave_range x (-pi/2, pi/2)^2``: axes ``h, phi, psi``, and
    (nh, nphi, npsi) arrays ``feasible`` (every limit holds), ``reachable`` (feasible and connected to
    the neutral pose through feasible cells), ``binding`` (index into :data:`POSE_LIMITS`), ``cond``
    of ``J~`` and ``boundary`` (reachable with a neighbour that is not)."""

    h: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    feasible: np.ndarray
    reachable: np.ndarray
    binding: np.ndarray
    cond: np.ndarray
    boundary: np.ndarray


def grid_cells(model: WorkspaceModel, n: int | tuple[int, int, int] = 41) -> GridCells:
    """The workspace on an ``n x n x n`` grid of cell centres (:class:`GridCells`), compiled: what
    :func:`motionbase.workspace.workspace_grid` maps and the viewer draws the boundary of."""
    from scipy import ndimage

    nh, nphi, npsi = (n, n, n) if isinstance(n, int) else n
    if min(nh, nphi, npsi) < 2:
        raise ValueError(f"the grid needs at least 2 points per axis, got {nh, nphi, npsi}")
    lo, hi = model.params.heave_range
    H = _centres(lo, hi, nh)
    PHI = _centres(-0.5 * math.pi, 0.5 * math.pi, nphi)
    PSI = _centres(-0.5 * math.pi, 0.5 * math.pi, npsi)
    shape = (nh, nphi, npsi)
    feasible, binding, cond = np.empty(shape, bool), np.empty(shape, np.int8), np.empty(shape)
    _check_grid(model.theta, model.lim, H, PHI, PSI, feasible, binding, cond)
    labels, _ = ndimage.label(feasible)
    x0 = model.neutral
    cell = (int(np.argmin(np.abs(H - x0[0]))), int(np.argmin(np.abs(PHI - x0[1]))),
            int(np.argmin(np.abs(PSI - x0[2]))))
    if labels[cell] == 0:  # the neutral cell's centre is outside: take the nearest feasible cell
        idx = np.argwhere(feasible)
        if idx.size:
            cell = tuple(idx[np.argmin(np.abs(idx - np.array(cell)).sum(axis=1))])
    reachable = (labels == labels[cell]) & (labels > 0)
    inner = ndimage.binary_erosion(reachable, structure=ndimage.generate_binary_structure(3, 1),
                                   border_value=0)
    return GridCells(H, PHI, PSI, feasible, reachable, binding, cond, reachable & ~inner)


def _fibonacci_directions(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    a = math.pi * (3.0 - math.sqrt(5.0)) * k
    return np.stack([z, r * np.cos(a), r * np.sin(a)], -1)  # (heave, roll, pitch) in homogeneous units


def _surface_along_rays(model: WorkspaceModel, fun, directions: int, steps: int, inside_heave: bool):
    """First zero of ``fun(x)`` (vectorised over (N, 3) poses) along rays from neutral in the
    homogeneous metric ``(dh, L dphi, L dpsi)``; returns candidate poses (K, 3) and distances (K,)."""
    x0 = model.neutral
    L = model.characteristic_length
    D = _fibonacci_directions(directions)
    scale = np.array([1.0, 1.0 / L, 1.0 / L])
    lo, hi = model.params.heave_range
    # how far each ray may go: heave range (or +-2 heave ranges) and |angle| < pi/2
    with np.errstate(divide="ignore", invalid="ignore"):
        lim_h = np.where(D[:, 0] > 0, (hi - x0[0]) / D[:, 0], (lo - x0[0]) / D[:, 0])
        lim_h = np.where(D[:, 0] == 0, np.inf, lim_h)
        if not inside_heave:
            lim_h = 3.0 * lim_h
        lim_a = [np.where(D[:, j] == 0, np.inf,
                          (0.5 * math.pi - np.sign(D[:, j]) * x0[j]) * L / np.abs(D[:, j])) for j in (1, 2)]
    smax = np.minimum(lim_h, np.minimum(*lim_a)) * (1 - 1e-9)
    s = np.linspace(0.0, 1.0, steps)[None, :] * smax[:, None]
    X = x0 + (s[..., None] * D[:, None, :] * scale)
    v = fun(X.reshape(-1, 3)).reshape(s.shape)
    sign0 = np.sign(v[:, :1])
    change = np.sign(v) != sign0
    hit = change.any(axis=1)
    if not hit.any():
        return np.empty((0, 3)), np.empty(0)
    idx = np.argmax(change, axis=1)[hit]
    rows = np.flatnonzero(hit)
    a, b = s[rows, idx - 1], s[rows, idx]
    f0 = sign0[rows, 0]
    for _ in range(60):
        mid = 0.5 * (a + b)
        vm = fun(x0 + mid[:, None] * D[rows] * scale)
        same = np.sign(vm) == f0
        a, b = np.where(same, mid, a), np.where(same, b, mid)
    s_hit = 0.5 * (a + b)
    return x0 + s_hit[:, None] * D[rows] * scale, s_hit


def closest_on_surface(model: WorkspaceModel, fun, directions: int = 600, steps: int = 240,
                       inside_heave: bool = True) -> dict | None:
    """The pose on ``fun = 0`` nearest to neutral in the homogeneous metric
    ``sqrt(dh^2 + L^2 (dphi^2 + dpsi^2))``: the first sign change along ``directions`` rays (a Fibonacci
    sphere), bisected, then polished by SLSQP; ``{"pose", "distance_m"}``, or ``None`` when no ray meets
    one. ``fun`` maps poses (N, 3) to (N,)."""
    from scipy.optimize import minimize

    X, s = _surface_along_rays(model, fun, directions, steps, inside_heave)
    if not s.size:
        return None
    best = X[int(np.argmin(s))]
    x0 = model.neutral
    L = model.characteristic_length
    w = np.array([1.0, L * L, L * L])
    lo, hi = model.params.heave_range
    bounds = [(lo, hi) if inside_heave else (None, None), (-0.5 * math.pi, 0.5 * math.pi),
              (-0.5 * math.pi, 0.5 * math.pi)]
    res = minimize(lambda x: float(np.sum(w * (x - x0) ** 2)), best, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": lambda x: float(fun(x[None])[0])}],
                   options={"ftol": 1e-16, "maxiter": 200})
    cand = res.x if res.success and abs(float(fun(res.x[None])[0])) < 1e-9 else best
    d_best = float(np.sqrt(np.sum(w * (best - x0) ** 2)))
    d_cand = float(np.sqrt(np.sum(w * (cand - x0) ** 2)))
    x = cand if d_cand <= d_best else best
    return {"pose": x.tolist(), "distance_m": float(min(d_cand, d_best))}


def type_ii_determinant(model: WorkspaceModel, x: np.ndarray) -> np.ndarray:
    """``det J_x`` (N,) at poses ``x`` (N, 3): zero at the type-II singularities (the platform moves
    with the legs locked)."""
    from .kinematics import task_jacobian

    return np.linalg.det(task_jacobian(model.params, _poses(x)))
