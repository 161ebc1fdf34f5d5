"""Base parameters: the combinations of inertial parameters that the leg forces determine.

The columns of the stacked regressor (random poses, rates and accelerations of the
workspace) are reduced by QR with column pivoting (Gautier & Khalil 1990, *Direct
calculation of minimum set of inertial parameters of serial robots*, IEEE T-RA 6(3)):
zero columns are parameters that never act on the leg forces; of the others, the first
``r`` pivots are independent and each remaining column is a combination of them,
``Y_2 = Y_1 beta``, so ``f = Y_1 (pi_1 + beta pi_2)``: the base parameters are
``pi_1 + beta pi_2``, each named by its regrouping, e.g. ``platform.m + 3 upper.m``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import Parameters
from .regressor import parameter_names, part_of, regressor

__all__ = ["BaseParameters", "base_parameters", "workspace_samples", "describe"]

#: Why each kind of regrouping happens (the physics behind the numbers).
_WHY = {
    ("platform.m", "upper.m"): "the upper links' masses ride on the platform's joints A_i",
    ("platform.Ixx", "upper.m"): "the upper links' masses at A_i add to the platform's inertia about M",
    ("platform.Iyy", "upper.m"): "the upper links' masses at A_i add to the platform's inertia about M",
    ("platform.Izz", "upper.m"): "the upper links' masses at A_i add to the platform's inertia about M",
}


def workspace_samples(
    params: Parameters, n: int = 400, seed: int = 0, angle: float = 0.5
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random poses of the machine's workspace with random rates and accelerations, ``(x, dx, ddx)``
    (N, n) each, asked of the machine (its part ``regressor``): the paper's machine's within the heave
    range and ``+-angle`` rad; a Stewart platform's within its heave range, +-0.1 m of surge and sway
    and ``+-angle / 2`` rad about its neutral pose, where no leg lines up with another."""
    return part_of(params).workspace_samples(params, n, seed, angle)


@dataclass(frozen=True)
class BaseParameters:
    """``independent`` (r,) and ``dependent`` indices into the parameter vector, ``beta`` (r, d)
    with ``base = pi[independent] + beta @ pi[dependent]``, ``zero`` the parameters without
    effect, ``names`` of the base parameters (their regrouping), ``labels`` of all parameters."""

    independent: np.ndarray
    dependent: np.ndarray
    beta: np.ndarray
    zero: np.ndarray
    names: list[str]
    labels: list[str]

    @property
    def rank(self) -> int:
        return int(self.independent.size)

    def of(self, pi: np.ndarray) -> np.ndarray:
        """The base parameters of a full parameter vector."""
        pi = np.asarray(pi, float)
        return pi[self.independent] + self.beta @ pi[self.dependent]

    def matrix(self, Y: np.ndarray) -> np.ndarray:
        """The base regressor ``Y_1`` (the independent columns): ``f = Y_1 base``."""
        return Y[..., self.independent]

    def groups(self) -> list[dict]:
        """Per base parameter, its members with their coefficients and why they group."""
        out = []
        for a, i in enumerate(self.independent):
            members = [(self.labels[i], 1.0)] + [
                (self.labels[self.dependent[b]], float(self.beta[a, b]))
                for b in range(self.dependent.size)
                if self.beta[a, b] != 0
            ]
            why = sorted(
                {_WHY.get((members[0][0], m), "the two links of a leg turn together") for m, _ in members[1:]}
            )
            out.append({"name": self.names[a], "members": members, "why": why})
        return out


def _nice(c: float) -> float:
    r = round(c * 24) / 24  # simple fractions (thirds, quarters, halves) are exact in the geometry
    return r if abs(r - c) < 1e-9 * max(1.0, abs(c)) else c


def describe(members: list[tuple[str, float]]) -> str:
    text = members[0][0]
    for name, c in members[1:]:
        mag = f"{abs(c):.6g} " if abs(c) != 1 else ""
        text += f" {'+' if c > 0 else '-'} {mag}{name}"
    return text


def base_parameters(
    params: Parameters, identical_legs: bool = True, samples: int = 400, seed: int = 0, tol: float = 1e-10
) -> BaseParameters:
    """The base parameters of the machine's geometry (module docstring); about 20 ms."""
    from scipy.linalg import qr, solve_triangular

    x, dx, ddx = workspace_samples(params, samples, seed)
    labels = parameter_names(identical_legs, params)
    Y = regressor(params, x, dx, ddx, identical_legs).reshape(-1, len(labels))
    norms = np.linalg.norm(Y, axis=0)
    zero = np.flatnonzero(norms <= tol * norms.max())
    keep = np.flatnonzero(norms > tol * norms.max())
    scale = norms[keep]
    _, R, piv = qr(Y[:, keep] / scale, pivoting=True, mode="economic")
    d = np.abs(np.diag(R))
    r = int(np.sum(d > tol * d[0]))
    i1, i2 = keep[piv[:r]], keep[piv[r:]]
    beta = solve_triangular(R[:r, :r], R[:r, r:]) * scale[piv[r:]][None, :] / scale[piv[:r]][:, None]
    beta = np.vectorize(_nice)(np.where(np.abs(beta) < 1e-9, 0.0, beta)) if beta.size else beta
    order = np.argsort(i1)  # list the base parameters in the order of the physical ones
    i1, beta = i1[order], beta[order]
    names = []
    for a, i in enumerate(i1):
        members = [(labels[i], 1.0)] + [
            (labels[i2[b]], float(beta[a, b])) for b in range(i2.size) if beta[a, b] != 0
        ]
        names.append(describe(members))
    return BaseParameters(i1, i2, np.asarray(beta, float).reshape(r, i2.size), zero, names, labels)
