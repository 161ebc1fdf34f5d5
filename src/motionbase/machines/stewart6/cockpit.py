"""What the Stewart platform gives the pilot (``docs/model.md``, *The cockpit*): the specific force at
the head ``f = R^T (a_H - g)`` and the body rates ``R^T omega``, in aircraft body axes (platform ``x``,
``-y``, ``-z``), with ``a_H = ddp + domega x R r_H + omega x (omega x R r_H)``."""

from __future__ import annotations

import numpy as np

from .kinematics import omega_map_batch, rotation_batch
from .params import StewartParameters

__all__ = ["simulated_cues"]

_AIRCRAFT = np.array([1.0, -1.0, -1.0])


def simulated_cues(sp: StewartParameters, x, dx, ddx) -> tuple[np.ndarray, np.ndarray]:
    """``f`` (N, 3) m/s^2 and ``(p, q, r)`` (N, 3) rad/s for poses ``x`` and rates (N, 6) (or (6,)),
    vectorised over the samples. ``omega = E(theta) dtheta`` (:func:`.kinematics.omega_map`) and
    ``domega = E ddtheta + dE dtheta`` with ``dE = [wz x Rz e_x, (wz + droll Rz e_x) x Rz Rx e_y, 0]``,
    ``wz = dyaw e_z``."""
    X, DX, DDX = (np.atleast_2d(np.asarray(v, float)) for v in (x, dx, ddx))
    head = sp.shared.head
    g = sp.shared.gravity_vector
    R = rotation_batch(X)
    E = omega_map_batch(X)
    d = DX[:, 3:]
    w = np.einsum("nij,nj->ni", E, d)
    cr, sr, cy, sy = np.cos(X[:, 3]), np.sin(X[:, 3]), np.cos(X[:, 5]), np.sin(X[:, 5])
    zero = np.zeros_like(cr)
    rz_x = np.stack([cy, sy, zero], 1)                  # Rz e_x
    rzx_y = np.stack([-sy * cr, cy * cr, sr], 1)        # Rz Rx e_y
    wz = np.stack([zero, zero, d[:, 2]], 1)
    dw = (np.einsum("nij,nj->ni", E, DDX[:, 3:]) + np.cross(wz, rz_x) * d[:, :1]
          + np.cross(wz + d[:, :1] * rz_x, rzx_y) * d[:, 1:2])
    r = np.einsum("nij,j->ni", R, head)
    a = DDX[:, :3] + np.cross(dw, r) + np.cross(w, np.cross(w, r))
    F = _AIRCRAFT * np.einsum("nji,nj->ni", R, a - g)
    W = _AIRCRAFT * np.einsum("nji,nj->ni", R, w)
    return F, W
