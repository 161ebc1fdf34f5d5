"""Least-squares identification of the inertial parameters from measured motion and leg forces.

``f = Y pi``: with the parameters of the bodies that are known (by default the legs:
actuators are weighed and drawn) moved to the left, ``f - Y_K pi_K = Y_U pi_U``, the
unknown ones are the least-squares solution; their covariance is
``sigma^2 (Y_U^T Y_U)^-1`` with ``sigma^2`` the residual variance, and every base
parameter (:mod:`~motionbase.identification.base`) gets its estimate and standard
deviation from them.

Physical consistency (Wensing, Kim & Slotine 2017, *Linear matrix inequalities for
physically consistent inertial parameter identification*, IEEE RA-L 3(1)): a body's ten
parameters are realisable by a positive mass distribution iff its pseudo-inertia
``J = [[S, h], [h^T, m]]``, ``S = tr(I)/2 1 - I``, is positive definite, which implies a
positive mass and an inertia about the centre of mass that is positive definite and
satisfies the triangle inequality. When the plain estimate is not consistent, the fit is
redone over ``J = U U^T`` with ``U`` upper triangular and a positive, exponentiated
diagonal (the log-Cholesky parameterisation of Rucker & Wensing 2022, *Smooth
parameterization of rigid-body inertia*, IEEE RA-L 7(2)), by nonlinear least squares
from the nearest consistent point.

When every body is unknown (``known="none"``), every base parameter is estimated and
the groups are split by the prior: the dependent and the zero columns keep the prior's
values, the independent member of each group takes the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..params import Parameters
from .base import BaseParameters, base_parameters
from .regressor import N_BODY, parameter_names, parameters_of, part_of, regressor

__all__ = [
    "IdentificationError",
    "Identification",
    "identify",
    "pseudo_inertia",
    "is_consistent",
    "params_from_pi",
    "rates_from_samples",
    "KNOWN",
]

KNOWN = ("legs", "none")


class IdentificationError(ValueError):
    """The data cannot identify what was asked (the message says which parameters or why)."""


# ---------------------------------------------------------------------------
# consistency
# ---------------------------------------------------------------------------
def _inertia(p10: np.ndarray) -> np.ndarray:
    Ixx, Ixy, Iyy, Ixz, Iyz, Izz = p10[4:10]
    return np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])


def pseudo_inertia(p10: np.ndarray) -> np.ndarray:
    """The 4x4 pseudo-inertia ``[[tr(I)/2 1 - I, h], [h^T, m]]`` of ten parameters."""
    I = _inertia(p10)
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(I) * np.eye(3) - I
    J[:3, 3] = J[3, :3] = p10[1:4]
    J[3, 3] = p10[0]
    return J


def _from_pseudo(J: np.ndarray) -> np.ndarray:
    S, h, m = J[:3, :3], J[:3, 3], J[3, 3]
    I = np.trace(S) * np.eye(3) - S
    return np.array([m, *h, I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])


def is_consistent(p10: np.ndarray, rtol: float = 1e-10) -> bool:
    """A positive semi-definite pseudo-inertia (to ``rtol`` of its largest eigenvalue): a mass
    distribution exists with these parameters (on the boundary it lies on a plane or a line)."""
    w = np.linalg.eigvalsh(pseudo_inertia(p10))
    return bool(w[-1] > 0 and w[0] >= -rtol * w[-1])


def _cholesky_params(p10: np.ndarray) -> np.ndarray:
    """The log-Cholesky coordinates (10,) of the nearest consistent point to ``p10``."""
    J = pseudo_inertia(p10)
    w, V = np.linalg.eigh(J)
    floor = 1e-6 * max(abs(w).max(), 1e-9)
    J = (V * np.maximum(w, floor)) @ V.T
    # J = U U^T with U upper triangular: reverse the rows and columns of a lower Cholesky factor
    P = np.eye(4)[::-1]
    L = np.linalg.cholesky(P @ J @ P)
    U = P @ L @ P
    iu = np.triu_indices(4)
    theta = U[iu].copy()
    diag = [k for k, (a, b) in enumerate(zip(*iu, strict=True)) if a == b]
    theta[diag] = np.log(theta[diag])
    return theta


def _from_cholesky(theta: np.ndarray) -> np.ndarray:
    iu = np.triu_indices(4)
    U = np.zeros((4, 4))
    U[iu] = theta
    d = np.arange(4)
    U[d, d] = np.exp(np.minimum(U[d, d], 50.0))  # trial steps of the optimiser must not overflow
    return _from_pseudo(U @ U.T)


def params_from_pi(prior: Parameters | Any, pi: np.ndarray) -> tuple[Parameters | Any, list[str]]:
    """A complete parameter set from ``pi`` (30,), and notes on what it could not hold.

    The platform gets its mass, centre of mass ``h/m`` and inertia about it. A link gets its
    mass, its centre of mass along the leg axis and its inertia when they are a valid link
    (positive mass, centre of mass on the positive side of its joint, a valid inertia);
    otherwise the prior's values are kept and a note says so; first moments off the leg axis
    cannot be written to a parameter file and are noted when they are not negligible. A Stewart
    platform's prior gets the same in its shared inertial keys (the machine says where its inertial keys
    are: its part ``regressor``)."""
    room = part_of(prior)
    inertial = room.shared_parameters(prior)   # where the machine keeps its inertial keys
    pi_prior = room.parameters_of(prior)
    notes: list[str] = []

    def body(p10):
        m = p10[0]
        c = p10[1:4] / m
        I = _inertia(p10) - m * (c @ c * np.eye(3) - np.outer(c, c))
        return m, c, 0.5 * (I + I.T)

    mp, cp, Ip = body(pi[:10])
    out = inertial.replace(platform_mass=mp, platform_com=cp, platform_inertia=Ip)
    for name, k, sign, key in (("lower", 10, 1.0, "lower"), ("upper", 20, -1.0, "upper")):
        p10 = pi[k : k + 10]
        if np.allclose(p10, pi_prior[k : k + 10], rtol=1e-12, atol=0.0):
            continue
        try:
            if not p10[0] > 0:
                raise ValueError(f"mass {p10[0]:.4g} kg")
            m, c, I = body(p10)
            if np.hypot(c[0], c[1]) > 1e-3:
                notes.append(
                    f"{name} link: the centre of mass is {1e3 * np.hypot(c[0], c[1]):.1f} mm off the leg "
                    "axis, which a parameter file cannot hold; only its position along the axis is written"
                )
            out = out.replace(**{f"{key}_mass": m, f"{key}_com": float(sign * c[2]), f"{key}_inertia": I})
        except ValueError as exc:
            notes.append(
                f"{name} link: the identified values are not a valid link ({' '.join(str(exc).split())}); "
                "the prior's are kept"
            )
    return room.with_shared_parameters(prior, out), notes


# ---------------------------------------------------------------------------
# rates from measured poses
# ---------------------------------------------------------------------------
def rates_from_samples(t: np.ndarray, x: np.ndarray, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives of noisy samples by a penalised cubic smoothing spline
    (``scipy.interpolate.make_smoothing_spline``) whose transfer ``1 / (1 + lam h w^4)``
    halves the amplitude at ``cutoff_hz`` (``lam = 1/(h (2 pi f_c)^4)``, ``h`` the mean step)."""
    from scipy.interpolate import make_smoothing_spline

    h = float(np.mean(np.diff(t)))
    lam = 1.0 / (h * (2 * math.pi * cutoff_hz) ** 4)
    s = make_smoothing_spline(t, x, lam=lam, axis=0)  # every channel in one fit (SciPy >= 1.16)
    return s(t, 1), s(t, 2)


# ---------------------------------------------------------------------------
# the fit
# ---------------------------------------------------------------------------
@dataclass
class Identification:
    """The result: ``params`` (complete, consistent), ``pi`` (30,) the physical parameters used,
    the base parameters with ``base_estimate``, ``base_std``, which physical values came from
    the prior (``from_prior``), the scaled condition number ``cond`` of the unknowns'
    regressor, residual RMS per leg, the held-out prediction error, and the consistency."""

    params: Parameters
    pi: np.ndarray
    base: BaseParameters
    base_estimate: np.ndarray
    base_std: np.ndarray
    from_prior: list[str]
    unknown: list[str]
    cond: float
    residual_rms: np.ndarray
    heldout: dict
    least_squares_consistent: bool
    projected: bool
    samples: int
    notes: list[str] = field(default_factory=list)

    def report(self) -> dict:
        rows = []
        for k, name in enumerate(self.base.names):
            est, sd = float(self.base_estimate[k]), float(self.base_std[k])
            rows.append(
                {
                    "name": name,
                    "estimate": est,
                    "std": sd,
                    "rel_std_pct": (100 * sd / abs(est)) if est != 0 else None,
                }
            )
        p = part_of(self.params).shared_parameters(self.params)
        return {
            "samples": self.samples,
            "unknown": self.unknown,
            "from_prior": self.from_prior,
            "base_parameters": rows,
            "regressor_condition_number": self.cond,
            "residual_rms_N": [float(v) for v in self.residual_rms],
            "heldout": self.heldout,
            "least_squares_consistent": self.least_squares_consistent,
            "projected_to_consistent": self.projected,
            "platform": {
                "mass": p.platform_mass,
                "com": p.platform_com.tolist(),
                "inertia": p.platform_inertia.tolist(),
            },
            "notes": self.notes,
        }


def _scaled_cond(Y: np.ndarray) -> float:
    n = np.linalg.norm(Y, axis=0)
    s = np.linalg.svd(Y / np.where(n > 0, n, 1.0), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


def _unidentifiable(Y: np.ndarray, labels: list[str], tol: float = 1e-7) -> list[str]:
    """The parameters (columns) that the data cannot separate: zero columns and the dependent
    ones of a pivoted QR."""
    from scipy.linalg import qr

    n = np.linalg.norm(Y, axis=0)
    if n.max() == 0:
        return list(labels)
    zero = [labels[i] for i in np.flatnonzero(n <= tol * n.max())]
    keep = np.flatnonzero(n > tol * n.max())
    _, R, piv = qr(Y[:, keep] / n[keep], pivoting=True, mode="economic")
    d = np.abs(np.diag(R))
    r = int(np.sum(d > tol * d[0]))
    return zero + [labels[keep[i]] for i in piv[r:]]


def identify(
    prior: Parameters,
    t: np.ndarray,
    x: np.ndarray,
    dx: np.ndarray,
    ddx: np.ndarray,
    f: np.ndarray,
    known: str = "legs",
    holdout: float = 0.2,
) -> Identification:
    """Identify the unknown bodies' inertial parameters from a motion and its leg forces.

    ``known="legs"``: the links' parameters come from ``prior``, the platform's ten are
    identified; ``known="none"``: every base parameter is identified and the groups are split
    by ``prior``'s values. The last ``holdout`` share of the samples is kept out of the fit
    and predicted. Raises :class:`IdentificationError` naming the parameters the data
    cannot identify (e.g. a platform standing still)."""
    if known not in KNOWN:
        raise IdentificationError(f"known must be one of {', '.join(KNOWN)}, got {known!r}")
    if not 0.0 <= holdout < 0.9:
        raise IdentificationError(f"holdout must be in [0, 0.9), got {holdout:g}")
    n = len(t)
    if n < 20:
        raise IdentificationError(f"need at least 20 samples, got {n}")
    labels = parameter_names(params=prior)
    base = base_parameters(prior)
    Y = regressor(prior, x, dx, ddx)  # (N, m, 30): m legs
    pi_prior = parameters_of(prior)
    n_fit = n - int(round(holdout * n)) if holdout > 0 else n
    if n_fit < 20:
        raise IdentificationError(
            f"need at least 20 samples to fit after holding {holdout:.0%} out, got {n_fit}"
        )
    Yf, ff = Y[:n_fit].reshape(-1, 30), f[:n_fit].reshape(-1)
    notes = []
    if known == "legs":
        U = np.arange(N_BODY)  # the platform
    else:
        U = np.setdiff1d(np.arange(30), base.zero)
    K = np.setdiff1d(np.arange(30), U)
    y = ff - Yf[:, K] @ pi_prior[K]
    YU = Yf[:, U]
    if known == "legs":
        missing = _unidentifiable(YU, [labels[i] for i in U])
        if missing:
            raise IdentificationError(
                "the data do not excite " + ", ".join(missing) + ": they cannot be "
                "identified from these leg forces (move the platform in all three "
                "axes, with accelerations; motionbase excite designs such a motion)"
            )
        sol, *_ = np.linalg.lstsq(YU, y, rcond=None)
        pi = pi_prior.copy()
        pi[U] = sol
        cols = U
        YB = YU
    else:
        # every base parameter: the independent columns; the dependent ones keep the prior's values
        B1 = base.independent
        YB = Yf[:, B1]
        missing = _unidentifiable(YB, base.names)
        if missing:
            raise IdentificationError(
                "the data do not excite " + ", ".join(missing) + ": they cannot be "
                "identified from these leg forces"
            )
        yb = ff - Yf[:, base.dependent] @ pi_prior[base.dependent] * 0.0
        theta, *_ = np.linalg.lstsq(YB, yb, rcond=None)  # the base parameters
        pi = pi_prior.copy()
        pi[B1] = theta - base.beta @ pi_prior[base.dependent]
        cols = B1
        notes.append(
            "groups split by the prior: "
            + ", ".join(labels[i] for i in base.dependent)
            + " taken from --params"
        )
    resid = YB @ (pi[cols] if known == "legs" else base.of(pi)) - (y if known == "legs" else ff)
    dof = max(YB.shape[0] - YB.shape[1], 1)
    sigma2 = float(resid @ resid) / dof
    cov = sigma2 * np.linalg.inv(YB.T @ YB)
    # the base parameters' estimates and deviations from those of the unknowns
    if known == "legs":
        M = np.zeros((base.rank, 30))
        for a in range(base.rank):
            M[a, base.independent[a]] = 1.0
            M[a, base.dependent] = base.beta[a]
        Mu = M[:, U]
        base_std = np.sqrt(np.einsum("ij,jk,ik->i", Mu, cov, Mu))
    else:
        base_std = np.sqrt(np.diag(cov))
    consistent = is_consistent(pi[:10])
    projected = False
    if not consistent:
        pi = _constrained_fit(Yf, ff, pi)
        projected = True
        notes.append(
            "the least-squares estimate of the platform was not physically consistent: refitted over "
            "consistent parameters (log-Cholesky of the pseudo-inertia), the links held"
        )
    base_est = base.of(pi)
    r_all = (Yf @ pi - ff).reshape(-1, Y.shape[1])
    rms = np.sqrt(np.mean(r_all**2, axis=0))
    held = {}
    if n_fit < n:
        pred = np.einsum("nij,j->ni", Y[n_fit:], pi)
        err = pred - f[n_fit:]
        peak = float(np.abs(f).max())
        held = {
            "samples": int(n - n_fit),
            "rms_N": [float(v) for v in np.sqrt(np.mean(err**2, axis=0))],
            "rms_share_of_peak": float(np.sqrt(np.mean(err**2)) / peak),
            "max_N": float(np.abs(err).max()),
            "max_share_of_peak": float(np.abs(err).max() / peak),
            "note": "measured minus predicted forces on the samples kept out of the fit (measurement "
            "noise included)",
        }
    from_prior = [labels[i] for i in K if known == "legs"] + (
        [labels[i] for i in base.dependent] + [labels[i] for i in base.zero] if known == "none" else []
    )
    try:
        identified, more = params_from_pi(prior, pi)
    except ValueError as exc:
        raise IdentificationError(
            f"the identified platform is not valid: {' '.join(str(exc).split())}"
        ) from None
    notes += more
    return Identification(
        identified,
        pi,
        base,
        base_est,
        base_std,
        from_prior,
        [labels[i] for i in U],
        _scaled_cond(YB),
        rms,
        held,
        consistent,
        projected,
        n,
        notes,
    )


def _constrained_fit(Y: np.ndarray, f: np.ndarray, pi0: np.ndarray) -> np.ndarray:
    """Least squares over consistent platform parameters (log-Cholesky coordinates of its
    pseudo-inertia, from the nearest consistent point to ``pi0``), the links held at ``pi0``."""
    from scipy.optimize import least_squares

    fixed = pi0.copy()
    y = f - Y[:, 10:] @ pi0[10:]
    Yp = Y[:, :10]

    def res(theta):
        return Yp @ _from_cholesky(theta) - y

    sol = least_squares(res, _cholesky_params(pi0[:10]), method="trf", x_scale="jac", max_nfev=2000)
    fixed[:10] = _from_cholesky(sol.x)
    return fixed
