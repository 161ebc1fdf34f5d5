"""What the Stewart platform gives the pilot (``docs/model.md``, *The cockpit*): the specific force at
the head ``f = R^T (a_H - g)`` and the body rates ``R^T omega``, in aircraft body axes (platform ``x``,
``-y``, ``-z``), with ``a_H = ddp + domega x R r_H + omega x (omega x R r_H)``. The room's part
``cockpit`` (the interface: :mod:`motionbase.machines.rph3.cockpit`)."""

from __future__ import annotations

import numpy as np

from ..body_regressor import cross
from .params import StewartParameters
from .regressor import _batch_kinematics

__all__ = ["simulated_cues", "head_motion"]

_AIRCRAFT = np.array([1.0, -1.0, -1.0])


def simulated_cues(sp: StewartParameters, x, dx, ddx) -> tuple[np.ndarray, np.ndarray]:
    """``f`` (N, 3) m/s^2 and ``(p, q, r)`` (N, 3) rad/s for poses ``x`` and rates (N, 6) (or (6,)),
    vectorised over the samples: the platform's ``R, omega, domega`` of the regressor's batched body
    motion (:func:`.regressor._batch_kinematics`, ``domega = E ddtheta + dE dtheta``)."""
    X, DX, DDX = (np.atleast_2d(np.asarray(v, float)) for v in (x, dx, ddx))
    head = sp.shared.head
    g = sp.shared.gravity_vector
    m = _batch_kinematics(sp, X, DX, DDX, legs=False)
    R, w, dw = m["R"], m["w"], m["dw"]
    r = np.einsum("nij,j->ni", R, head)
    a = DDX[:, :3] + cross(dw, r) + cross(w, cross(w, r))
    F = _AIRCRAFT * np.einsum("nji,nj->ni", R, a - g)
    W = _AIRCRAFT * np.einsum("nji,nj->ni", R, w)
    return F, W


def head_motion(sp: StewartParameters, x, dx, ddx) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration (N, 3) of the pilot's head in the base frame:
    ``p_H = p + R r_H``, ``v_H = dp + omega x R r_H``,
    ``a_H = ddp + domega x R r_H + omega x (omega x R r_H)``."""
    X, DX, DDX = (np.atleast_2d(np.asarray(v, float)) for v in (x, dx, ddx))
    m = _batch_kinematics(sp, X, DX, DDX, legs=False)
    R, w, dw = m["R"], m["w"], m["dw"]
    r = np.einsum("nij,j->ni", R, sp.shared.head)
    v = DX[:, :3] + cross(w, r)
    a = DDX[:, :3] + cross(dw, r) + cross(w, cross(w, r))
    return X[:, :3] + r, v, a
