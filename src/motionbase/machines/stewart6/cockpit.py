"""What the Stewart platform gives the pilot (``docs/model.md``, *The cockpit*): the specific force at
the head ``f = R^T (a_H - g)`` and the body rates ``R^T omega``, in aircraft body axes (platform ``x``,
``-y``, ``-z``), with ``a_H = ddp + domega x R r_H + omega x (omega x R r_H)``."""

from __future__ import annotations

import numpy as np

from .kinematics import _omega_dot_map, omega_map, rotation
from .params import StewartParameters

__all__ = ["simulated_cues"]

_AIRCRAFT = np.array([1.0, -1.0, -1.0])


def simulated_cues(sp: StewartParameters, x, dx, ddx) -> tuple[np.ndarray, np.ndarray]:
    """``f`` (N, 3) m/s^2 and ``(p, q, r)`` (N, 3) rad/s for poses ``x`` and rates (N, 6) (or (6,))."""
    X, DX, DDX = (np.atleast_2d(np.asarray(v, float)) for v in (x, dx, ddx))
    head = sp.shared.head
    g = sp.shared.gravity_vector
    F, W = np.empty((X.shape[0], 3)), np.empty((X.shape[0], 3))
    for n in range(X.shape[0]):
        e = X[n, 3:]
        R = rotation(*e)
        E = omega_map(*e)
        w = E @ DX[n, 3:]
        dw = E @ DDX[n, 3:] + _omega_dot_map(*e, DX[n, 3:]) @ DX[n, 3:]
        r = R @ head
        a = DDX[n, :3] + np.cross(dw, r) + np.cross(w, np.cross(w, r))
        F[n] = _AIRCRAFT * (R.T @ (a - g))
        W[n] = _AIRCRAFT * (R.T @ w)
    return F, W
