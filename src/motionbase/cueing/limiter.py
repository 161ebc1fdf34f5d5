"""Keep a commanded pose inside the workspace smoothly: a radial soft saturation about neutral.

In scaled task coordinates ``u = D (x - x_n)`` (``D = diag(1/a)``, ``a`` the mean
excursion per axis) the workspace is star-shaped about the neutral pose ``x_n``:
along each direction ``u/|u|`` it reaches the radius ``rho(u/|u|)``, the first
boundary crossing (:func:`motionbase.workspace.reach_along`, every limit of the
parameters). ``rho`` is fitted by ``R(d) = exp(P(d))``, ``P`` a polynomial of degree
``degree`` in the unit direction's components, then lowered until ``R <= rho`` on
a set of directions four times denser than the fit's, so the fitted surface lies
inside the workspace.

The limiter maps ``u`` to ``u sigma(n)/n`` with ``n = |u|/R(u/|u|)`` the normalised
radius and

    sigma(n) = n                                            for n <= k
    sigma(n) = k + (s - k) tanh((n - k)/(s - k))            for n > k

(``k`` the knee, ``s = 1 - margin``): the identity inside ``k`` of the way to the
boundary, ``C^2`` everywhere, and never beyond ``s`` of it, whatever the command.
Because the map is smooth, the output's velocity and acceleration follow from the
command's by the chain rule; they are carried exactly as second-order Taylor jets
``(v, dv/dt, d2v/dt2)`` through every operation, so accelerations never jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..jit import JIT as _JIT
from ..workspace import WorkspaceModel, excursions, reach_along

__all__ = ["WorkspaceLimiter", "build_limiter", "limit_poses"]


@dataclass(frozen=True, eq=False)
class WorkspaceLimiter:
    """The fitted radius and the saturation: ``lp`` packs ``x_n (3), D (3), knee, s, R_min``,
    then the polynomial coefficients; ``powers`` (K, 3) their exponents. ``lost`` is the mean
    share of the radius given up by the conservative fit (``1 - R/rho``)."""

    lp: np.ndarray
    powers: np.ndarray
    degree: int
    lost: float
    worst_lost: float


def _monomials(degree: int) -> np.ndarray:
    return np.array([(a, b, d - a - b) for d in range(degree + 1) for a in range(d, -1, -1)
                     for b in range(d - a, -1, -1)], dtype=np.int64)


def _features(U: np.ndarray, powers: np.ndarray) -> np.ndarray:
    return np.prod(U[:, None, :] ** powers[None, :, :], axis=-1)


def _fibonacci(n: int, offset: float = 0.5) -> np.ndarray:
    k = np.arange(n) + offset
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    a = math.pi * (3.0 - math.sqrt(5.0)) * k
    return np.stack([z, r * np.cos(a), r * np.sin(a)], -1)


def build_limiter(model: WorkspaceModel, margin: float = 0.05, knee: float = 0.7, degree: int = 6,
                  directions: int = 1500) -> WorkspaceLimiter:
    """Fit the workspace's radius about neutral (see the module docstring); about 0.3 s."""
    if not 0.0 < margin < 1.0:
        raise ValueError(f"margin must be between 0 and 1, got {margin:g}")
    if not 0.0 < knee < 1.0 - margin:
        raise ValueError(f"knee must be between 0 and 1 - margin = {1 - margin:g}, got {knee:g}")
    exc = excursions(model)
    x0 = model.neutral
    a = np.array([0.5 * (exc[ax]["excursion"][1] - exc[ax]["excursion"][0]) for ax in exc])
    a = np.maximum(a, 1e-6)
    powers = _monomials(degree)

    def radius(U):
        return reach_along(model, U * a, step=0.01, reach=50.0, tol=1e-9)

    U = _fibonacci(directions)
    rho = radius(U)
    A = _features(U, powers)
    coef, *_ = np.linalg.lstsq(A, np.log(rho), rcond=1e-10)
    V = _fibonacci(4 * directions, offset=0.25)
    rho_v = radius(V)
    P = np.concatenate([A @ coef, _features(V, powers) @ coef])
    logrho = np.log(np.concatenate([rho, rho_v]))
    coef[0] -= float(np.max(P - logrho)) + 1e-3  # powers[0] is the constant monomial
    ratio = np.exp(P - float(np.max(P - logrho)) - 1e-3 - logrho)
    r_min = float(np.exp(np.min(_features(V, powers) @ coef)))
    lp = np.concatenate([x0, 1.0 / a, [knee, 1.0 - margin, r_min], coef])
    lp.flags.writeable = False
    powers.flags.writeable = False
    return WorkspaceLimiter(lp, powers, degree, float(np.mean(1.0 - ratio)), float(np.max(1.0 - ratio)))


# ---------------------------------------------------------------------------
# second-order jets: (value, first, second time derivative)
# ---------------------------------------------------------------------------
@nb.njit(**_JIT)
def _jmul(a0, a1, a2, b0, b1, b2):
    return a0 * b0, a1 * b0 + a0 * b1, a2 * b0 + 2.0 * a1 * b1 + a0 * b2


@nb.njit(**_JIT)
def _jdiv(a0, a1, a2, b0, b1, b2):
    q0 = a0 / b0
    q1 = (a1 - q0 * b1) / b0
    q2 = (a2 - 2.0 * q1 * b1 - q0 * b2) / b0
    return q0, q1, q2


@nb.njit(**_JIT)
def _jsqrt(a0, a1, a2):
    s0 = math.sqrt(a0)
    s1 = a1 / (2.0 * s0)
    return s0, s1, (a2 - 2.0 * s1 * s1) / (2.0 * s0)


@nb.njit(**_JIT)
def _japply(f0, f1, f2, a1, a2):
    """``f(a)`` for a jet ``a`` given ``f, f', f''`` at its value."""
    return f0, f1 * a1, f2 * a1 * a1 + f1 * a2


@nb.njit(**_JIT)
def _saturation(n, k, s):
    """``sigma(n)`` and its first two derivatives (module docstring)."""
    if n <= k:
        return n, 1.0, 0.0
    w = s - k
    t = math.tanh((n - k) / w)
    d = 1.0 - t * t
    return k + w * t, d, -2.0 * t * d / w


@nb.njit(**_JIT)
def _limit(lp, powers, x, dx, ddx, out):
    """Limited pose, velocity and acceleration into ``out`` (9,); returns the normalised radius."""
    k, s, rmin = lp[6], lp[7], lp[8]
    u0 = np.empty(3)
    u1 = np.empty(3)
    u2 = np.empty(3)
    r2 = 0.0
    for i in range(3):
        d = lp[3 + i]
        u0[i], u1[i], u2[i] = d * (x[i] - lp[i]), d * dx[i], d * ddx[i]
        r2 += u0[i] * u0[i]
    for i in range(3):
        out[i], out[3 + i], out[6 + i] = x[i], dx[i], ddx[i]
    if r2 <= (k * rmin) ** 2:  # inside the knee for every direction: the identity
        return math.sqrt(r2) / rmin
    # |u| as a jet
    q0, q1, q2 = 0.0, 0.0, 0.0
    for i in range(3):
        a0, a1, a2 = _jmul(u0[i], u1[i], u2[i], u0[i], u1[i], u2[i])
        q0, q1, q2 = q0 + a0, q1 + a1, q2 + a2
    r0, r1, rr2 = _jsqrt(q0, q1, q2)
    # unit direction and its powers
    deg = 0
    for m in range(powers.shape[0]):
        deg = max(deg, powers[m, 0] + powers[m, 1] + powers[m, 2])
    pw = np.empty((3, deg + 1, 3))
    for i in range(3):
        d0, d1, d2 = _jdiv(u0[i], u1[i], u2[i], r0, r1, rr2)
        pw[i, 0, 0], pw[i, 0, 1], pw[i, 0, 2] = 1.0, 0.0, 0.0
        for e in range(1, deg + 1):
            pw[i, e, 0], pw[i, e, 1], pw[i, e, 2] = _jmul(pw[i, e - 1, 0], pw[i, e - 1, 1], pw[i, e - 1, 2],
                                                          d0, d1, d2)
    p0, p1, p2 = 0.0, 0.0, 0.0
    for m in range(powers.shape[0]):
        a, b, c = powers[m, 0], powers[m, 1], powers[m, 2]
        t0, t1, t2 = _jmul(pw[0, a, 0], pw[0, a, 1], pw[0, a, 2], pw[1, b, 0], pw[1, b, 1], pw[1, b, 2])
        t0, t1, t2 = _jmul(t0, t1, t2, pw[2, c, 0], pw[2, c, 1], pw[2, c, 2])
        cm = lp[9 + m]
        p0, p1, p2 = p0 + cm * t0, p1 + cm * t1, p2 + cm * t2
    e0 = math.exp(p0)
    R0, R1, R2 = _japply(e0, e0, e0, p1, p2)
    n0, n1, n2 = _jdiv(r0, r1, rr2, R0, R1, R2)
    if n0 <= k:
        return n0
    g0, g1, g2 = _saturation(n0, k, s)
    S0, S1, S2 = _japply(g0, g1, g2, n1, n2)
    f0, f1, f2 = _jdiv(S0, S1, S2, n0, n1, n2)  # sigma(n)/n
    for i in range(3):
        v0, v1, v2 = _jmul(u0[i], u1[i], u2[i], f0, f1, f2)
        d = lp[3 + i]
        out[i], out[3 + i], out[6 + i] = lp[i] + v0 / d, v1 / d, v2 / d
    return n0


@nb.njit(**_JIT)
def _limit_many(lp, powers, X, DX, DDX, OUT, N):
    out = np.empty(9)
    for n in range(X.shape[0]):
        N[n] = _limit(lp, powers, X[n], DX[n], DDX[n], out)
        OUT[n, :] = out


def limit_poses(limiter: WorkspaceLimiter, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Limited ``x, dx, ddx`` (N, 3) of commanded ones, and the normalised radius ``n`` (N,)
    of each command (``n <= knee``: unchanged)."""
    X = np.ascontiguousarray(np.atleast_2d(np.asarray(x, np.float64)))
    DX = np.ascontiguousarray(np.atleast_2d(np.asarray(dx, np.float64)))
    DDX = np.ascontiguousarray(np.atleast_2d(np.asarray(ddx, np.float64)))
    OUT = np.empty((X.shape[0], 9))
    N = np.empty(X.shape[0])
    _limit_many(limiter.lp, limiter.powers, X, DX, DDX, OUT, N)
    return OUT[:, :3], OUT[:, 3:6], OUT[:, 6:], N
