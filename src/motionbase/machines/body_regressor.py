"""The rigid-body half of an identification regressor, shared by every machine.

A body's Newton-Euler wrench is linear in its ten inertial parameters, in Pinocchio's order
``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)`` (first moment ``m c`` and inertia
``I`` about the body frame's origin, in the body frame):
``F = m (a_O - g) + alpha x R h + omega x (omega x R h)``,
``N_O = R I R^T alpha + omega x (R I R^T omega) + R h x (a_O - g)``. Their virtual power through the
body's task-velocity Jacobians gives the task forces per unit parameter (:func:`body_columns`); each
machine maps those to leg forces with its own Jacobian (``f = J^-T Q``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["N_BODY", "PARAMETER_NAMES", "ten_parameters", "body_columns", "cross", "names_of_bodies",
           "ups_parameters", "assemble"]

N_BODY = 10
PARAMETER_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def ten_parameters(mass: float, com: np.ndarray, inertia_com: np.ndarray) -> np.ndarray:
    """Pinocchio's ten parameters from mass, centre of mass and inertia about it (body frame)."""
    c = np.asarray(com, float)
    I = np.asarray(inertia_com, float) + mass * (c @ c * np.eye(3) - np.outer(c, c))  # about the origin
    return np.array([mass, *(mass * c), I[0, 0], I[0, 1], I[1, 1], I[0, 2], I[1, 2], I[2, 2]])


def names_of_bodies(n_legs: int, identical_legs: bool = True) -> list[str]:
    """``platform.m``, ``lower.mx``, ... for a platform on ``n_legs`` UPS legs (separate legs:
    ``lower1.m`` .. ``upper{n}.Izz``)."""
    bodies = ["platform", "lower", "upper"] if identical_legs else (
        ["platform"] + [f"{b}{i}" for i in range(1, n_legs + 1) for b in ("lower", "upper")])
    return [f"{b}.{n}" for b in bodies for n in PARAMETER_NAMES]


def ups_parameters(P, n_legs: int, identical_legs: bool = True) -> np.ndarray:
    """``pi`` of a platform on ``n_legs`` UPS legs from the inertial keys of ``P`` (a
    :class:`~motionbase.params.Parameters`): the platform about ``M``, the lower link about ``b_i`` (its
    centre of mass ``l_1`` along +z of its axes), the upper link about ``A_i`` (``l_2`` along -z)."""
    plat = ten_parameters(P.platform_mass, P.platform_com, P.platform_inertia)
    lower = ten_parameters(P.lower_mass, [0.0, 0.0, P.lower_com], P.lower_inertia)
    upper = ten_parameters(P.upper_mass, [0.0, 0.0, -P.upper_com], P.upper_inertia)
    if identical_legs:
        return np.concatenate([plat, lower, upper])
    return np.concatenate([plat] + [np.concatenate([lower, upper])] * n_legs)


def assemble(platform: np.ndarray, lower: list, upper: list, identical_legs: bool = True) -> np.ndarray:
    """The regressor's columns in :func:`names_of_bodies`' order from the platform's ten and each
    leg's lower and upper link's ten (last axis): identical legs share their parameters, so their
    columns add (``platform, sum lower, sum upper``); otherwise ``platform, lower1, upper1, ...``."""
    if identical_legs:
        blocks = [platform, sum(lower), sum(upper)]
    else:
        blocks = [platform] + [b for pair in zip(lower, upper, strict=True) for b in pair]
    return np.concatenate(blocks, axis=-1)


_E = [np.zeros((3, 3)) for _ in range(6)]
for _k, (_a, _b) in enumerate(((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))):
    _E[_k][_a, _b] = _E[_k][_b, _a] = 1.0


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for (N, 3) arrays (what ``np.cross`` does, without its per-call overhead)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def body_columns(R, w, dw, a0, g, G, W) -> np.ndarray:
    """Task forces ``Q`` (N, n_rates, 10) of a body for each unit parameter.

    ``R`` (N, 3, 3) body axes, ``w, dw`` (N, 3) angular velocity and acceleration, ``a0``
    (N, 3) origin acceleration (all world), ``G, W`` (N, 3, 3) task Jacobians of the origin
    velocity and the angular velocity (N, 3, n_rates: columns per task rate; ``None`` for zero)."""
    n = R.shape[0]
    F = np.zeros((n, 10, 3))
    N = np.zeros((n, 10, 3))
    acc = a0 - g
    F[:, 0] = acc
    for k in range(3):
        hk = R[:, :, k]
        F[:, 1 + k] = cross(dw, hk) + cross(w, cross(w, hk))
        N[:, 1 + k] = cross(hk, acc)
    Rt = np.swapaxes(R, 1, 2)
    wb = (Rt @ w[..., None])[..., 0]
    ab = (Rt @ dw[..., None])[..., 0]
    for k, E in enumerate(_E):
        Ew = wb @ E.T
        Nb = ab @ E.T + cross(wb, Ew)
        N[:, 4 + k] = (R @ Nb[..., None])[..., 0]
    rates = (G if G is not None else W).shape[2]
    Q = np.zeros((n, rates, 10))
    if G is not None:
        Q += np.swapaxes(G, 1, 2) @ np.swapaxes(F, 1, 2)
    if W is not None:
        Q += np.swapaxes(W, 1, 2) @ np.swapaxes(N, 1, 2)
    return Q


