"""An exciting trajectory to identify on: band-limited Fourier series inside every limit.

Each axis is a finite Fourier series about the neutral pose (Swevers, Ganseman, Tukel,
De Schutter & Van Brussel 1997, *Optimal robot excitation and identification*, IEEE
T-RA 13(5)), ``F_j(t) = sum_k a_jk sin(k w_f t) + b_jk cos(k w_f t)``, ``w_f = 2 pi /
T_f`` with three periods ``T_f`` in the duration, times a window that rises from zero to
one over the first and falls back over the last ``ramp`` seconds as a quintic (so the
motion starts and ends at neutral at rest, with zero acceleration): every rate and
acceleration is analytic. The ``2 H`` coefficients per axis minimise the condition
number of the column-scaled regressor of the unknown (platform) parameters, sampled over
the motion, subject to every limit of the parameters - workspace margins, leg speeds and
leg forces of the prior machine - by SLSQP from the best of several random, feasible
starts (``seed``); a final check on the full-rate samples shrinks the amplitude until the
motion is inside every limit with the margin.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..params import Parameters
from ..trajectory import Trajectory
from .regressor import N_BODY, part_of, regressor

__all__ = ["Excitation", "design_excitation", "fourier_motion"]


@dataclass(frozen=True)
class Excitation:
    """The designed motion (``trajectory``, sampled at ``rate``), its coefficients (n, 2H), the
    condition number of its regressor and the smallest share of each limit left."""

    trajectory: Trajectory
    coefficients: np.ndarray
    condition_number: float
    period: float
    ramp: float
    limit_share_used: dict


def _window(t: np.ndarray, T: float, ramp: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    def up(z):
        inside = (z > 0.0) & (z < 1.0)
        z = np.clip(z, 0.0, 1.0)
        return (
            10 * z**3 - 15 * z**4 + 6 * z**5,
            (30 * z**2 - 60 * z**3 + 30 * z**4),
            (60 * z - 180 * z**2 + 120 * z**3),
            np.where(inside, 60 - 360 * z + 360 * z**2, 0.0),
        )

    a, da, dda, ddda = up(t / ramp)
    b, db, ddb, dddb = up((T - t) / ramp)
    # w = a b; the two ramps do not overlap when T >= 2 ramp
    w = a * b
    dw = da / ramp * b - a * db / ramp
    ddw = dda / ramp**2 * b - 2 * da * db / ramp**2 + a * ddb / ramp**2
    dddw = (ddda * b - 3 * dda * db + 3 * da * ddb - a * dddb) / ramp**3
    return w, dw, ddw, dddw


def fourier_motion(
    coef: np.ndarray, t: np.ndarray, neutral: np.ndarray, duration: float, ramp: float, periods: int = 3,
    jerk: bool = False,
) -> tuple[np.ndarray, ...]:
    """Pose, rate and acceleration (N, n) of the windowed Fourier series with coefficients
    ``coef`` (n, 2H): ``[a_1..a_H, b_1..b_H]`` per axis; with ``jerk`` its jerk too."""
    H = coef.shape[1] // 2
    wf = 2 * math.pi * periods / duration
    k = np.arange(1, H + 1)
    arg = np.outer(t, k) * wf
    S, C = np.sin(arg), np.cos(arg)
    F = S @ coef[:, :H].T + C @ coef[:, H:].T
    dF = (C * k * wf) @ coef[:, :H].T - (S * k * wf) @ coef[:, H:].T
    ddF = -(S * (k * wf) ** 2) @ coef[:, :H].T - (C * (k * wf) ** 2) @ coef[:, H:].T
    w, dw, ddw, dddw = _window(t, duration, ramp)
    x = neutral + w[:, None] * F
    dx = dw[:, None] * F + w[:, None] * dF
    ddx = ddw[:, None] * F + 2 * dw[:, None] * dF + w[:, None] * ddF
    if not jerk:
        return x, dx, ddx
    dddF = -(C * (k * wf) ** 3) @ coef[:, :H].T + (S * (k * wf) ** 3) @ coef[:, H:].T
    dddx = dddw[:, None] * F + 3 * ddw[:, None] * dF + 3 * dw[:, None] * ddF + w[:, None] * dddF
    return x, dx, ddx, dddx


def _cond(params: Parameters, x, dx, ddx) -> float:
    """The condition number of the platform's regressor along the motion (:func:`condition_number`)."""
    return condition_number(regressor(params, x, dx, ddx, platform_only=True).reshape(-1, N_BODY))


def condition_number(Y: np.ndarray) -> float:
    """The 2-norm condition number of ``Y`` (m, n), m >> n, its columns scaled to unit norm first: the
    square root of the extreme eigenvalues' ratio of its n x n Gram matrix (a tenth of the time of the
    tall matrix's SVD; the design evaluates it thousands of times, mostly near 1); the Gram matrix
    squares the condition, so from 100 on (where its relative error, ~1e-16 cond^2, would pass 1e-12
    and blur the optimiser's finite differences) the SVD of ``Y`` itself."""
    n = np.linalg.norm(Y, axis=0)
    Y = Y / np.where(n > 0, n, 1.0)
    lam = np.linalg.eigvalsh(Y.T @ Y)
    if lam[0] > 1e-4 * lam[-1]:
        return float(math.sqrt(lam[-1] / lam[0]))
    s = np.linalg.svd(Y, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else 1e300


def _limits_of(params) -> tuple[Callable, list[str], np.ndarray]:
    """The machine's margins along a motion ``margins(x, dx, ddx) -> (N, k)``, their names, and the
    typical amplitude of each pose axis (m, rad) the Fourier coefficients are scaled by (asked of the
    machine: its part ``regressor``)."""
    margins, names, scale = part_of(params).excitation_limits(params)
    return margins, list(names), np.asarray(scale, float)


def _motion_boxes(params) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The machine's ``[motion]`` limits (the file's, else its room's defaults) and its DOF names, without
    building the machine."""
    from ..machines import motion_limits, room_of

    room = room_of(params)
    shared = part_of(params).shared_parameters(params)
    return (motion_limits(shared.acceleration_max, room.ACCELERATION_MAX),
            motion_limits(shared.jerk_max, room.JERK_MAX), tuple(room.DOF_NAMES))


def design_excitation(
    params: Parameters,
    duration: float = 30.0,
    harmonics: int = 5,
    seed: int = 0,
    rate: float = 1000.0,
    ramp: float = 2.0,
    margin: float = 0.1,
    starts: int = 8,
    maxiter: int = 30,
) -> Excitation:
    """Design the excitation (module docstring). ``margin``: share of each limit kept free (at
    neutral the margin is 100 % of the limit's distance). About 5-15 s."""
    from scipy.optimize import minimize

    if not (math.isfinite(duration) and duration >= 2 * ramp + 1.0):
        raise ValueError(
            f"duration must be at least {2 * ramp + 1:g} s (two {ramp:g} s ramps and some motion), "
            f"got {duration:g}"
        )
    if int(harmonics) != harmonics or not 1 <= harmonics <= 20:
        raise ValueError(f"harmonics must be an integer from 1 to 20, got {harmonics}")
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be > 0 Hz, got {rate:g}")
    H = int(harmonics)
    margins, all_names, scale = _limits_of(params)
    nd = scale.size
    x0 = np.asarray(params.neutral_pose, float)
    tc = np.linspace(0.0, duration, 240)
    zero = np.zeros((1, nd))
    M0 = margins(x0[None], zero, zero)
    finite = np.isfinite(M0[0]) & (M0[0] > 0)
    amax, jmax, dofs = _motion_boxes(params)
    names = ([n for n, ok in zip(all_names, finite, strict=True) if ok]
             + [f"acceleration_max {d}" for d in dofs] + [f"jerk_max {d}" for d in dofs])
    nvar = nd * 2 * H

    def unpack(v):
        return (v.reshape(nd, 2 * H) * scale[:, None]) / np.sqrt(H)

    def share(v, t):
        x, dx, ddx, dddx = fourier_motion(unpack(v), t, x0, duration, ramp, jerk=True)
        M = margins(x, dx, ddx)
        # 0 at neutral at rest, 1 at the limit: every limit of the file, and the [motion] boxes
        return np.concatenate([1.0 - M[:, finite] / M0[0, finite], np.abs(ddx) / amax, np.abs(dddx) / jmax],
                              1)

    def objective(v):
        x, dx, ddx = fourier_motion(unpack(v), tc, x0, duration, ramp)
        return math.log(_cond(params, x, dx, ddx))

    def constraint(v):
        return (1.0 - margin) - share(v, tc).max(axis=0)

    def fit_scale(v):
        """Shrink ``v`` until the motion is inside every limit with the margin."""
        lo, hi = 0.0, 1.0
        if np.all(constraint(v) >= 0):
            return v
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if np.all(constraint(mid * v) >= 0):
                lo = mid
            else:
                hi = mid
        return lo * v

    rng = np.random.default_rng(seed)
    best, best_f = None, math.inf
    for _ in range(starts):
        v = fit_scale(rng.normal(0.0, 1.0, nvar))
        if not np.any(v):
            continue
        f = objective(v)
        if f < best_f:
            best, best_f = v, f
    if best is None:
        raise ValueError("no exciting motion fits inside the limits around the neutral pose")
    res = minimize(
        objective,
        best,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": constraint}],
        options={"maxiter": maxiter, "ftol": 1e-4},
    )
    v = res.x if np.all(constraint(res.x) >= -1e-9) and res.fun < best_f else best
    # the full-rate check: shrink until every sample is inside with the margin
    t = np.arange(int(round(duration * rate)) + 1) / rate
    for _ in range(40):
        used = share(v, t).max(axis=0)
        if used.max() <= 1.0 - margin + 1e-9:
            break
        v = v * 0.98
    x, dx, ddx = fourier_motion(unpack(v), t, x0, duration, ramp)
    cond = _cond(params, x[::10], dx[::10], ddx[::10])
    used = share(v, t).max(axis=0)
    return Excitation(
        Trajectory(t, x, dx, ddx),
        unpack(v),
        cond,
        duration / 3,
        ramp,
        {n: float(u) for n, u in zip(names, used, strict=True)},
    )
