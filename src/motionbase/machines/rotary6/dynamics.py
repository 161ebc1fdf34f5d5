"""The rotary hexapod's motor torques from the pose motion: Newton-Euler body by body (route 1, numpy).

Bodies (``docs/model.md``): the platform (mass ``m``, centre of mass ``r*`` and inertia ``I`` in its
axes); each crank turning about ``k_i`` (inertia ``I_c`` about the pivot axis, mass ``m_c`` with its
centre ``l_c`` along the arm); each rod two point masses ``m_h = rod_mass / 2`` at the tip ``c_i`` and
at ``A_i``, joined by a massless rod, so the rod is a two-force member: it pushes the platform with
``f_i n_i`` at ``A_i`` (``n_i = (A_i - c_i) / s``, ``f_i > 0`` in compression) and the tip with
``-f_i n_i``. The ``A_i`` halves move with the platform and the ``c_i`` halves with the tips.

**Platform** (Newton-Euler about ``M``, world axes; ``g`` the gravity vector)::

    sum_i f_i n_i         = m (a_G - g) + sum_i m_h (a_Ai - g)
    sum_i f_i r_i x n_i   = I_w domega + omega x I_w omega + r_G x m (a_G - g) + sum_i r_i x m_h (a_Ai - g)

with ``I_w = R I R^T``, ``r_G = R r*``, ``a_G = ddp + domega x r_G + omega x (omega x r_G)``, ``a_Ai`` of
:mod:`.kinematics`: six equations ``J_w^T f = w`` (:func:`.kinematics.wrench_matrix`) for the six rod
forces.

**Cranks** (each about its fixed axis ``k_i``; the tip mass ``m_h`` at ``a t_i``)::

    tau_i = (I_c + m_h a^2) ddtheta_i - (m_c l_c + m_h a) g . d_i + f_i a (n_i . d_i)

the last term the rod's push on the tip, ``-f_i n_i``, as a moment about ``k_i`` (``k_i x t_i = d_i``);
``- (m_c l_c + m_h a) g . d_i = (m_c l_c + m_h a) |g| cos theta_i`` the weight of the crank and of the tip
mass. ``tau_i`` is the motor torque, positive raising the tip. By virtual power these are the torques
of ``J^T tau = sum_bodies`` (each body's inertial-and-gravity wrench through its twist's map), with
``J = dtheta/dx`` of :mod:`.kinematics`.
"""

from __future__ import annotations

import numpy as np

from ...errors import as_samples
from ..body_regressor import cross
from .kinematics import check_forces_workspace, legs_batch, wrench_matrix
from .params import DOF_NAMES, RotaryParameters

__all__ = ["motor_torques", "leg_forces_many", "leg_forces", "rod_forces"]


def _solve(rp: RotaryParameters, X, DX, DDX) -> dict:
    """Torques ``tau`` (N, 6), rod forces ``f`` (N, 6), ``det J_w`` (N,) and the legs' motion ``k``."""
    P = rp.shared
    k = legs_batch(rp, X, DX, DDX, check=False)
    g = P.gravity_vector
    R, w, dw, r = k["R"], k["w"], k["dw"], k["r"]
    rG = R @ P.platform_com
    aG = DDX[:, :3] + cross(dw, rG) + cross(w, cross(w, rG))
    Fp = P.platform_mass * (aG - g)
    Iw = R @ P.platform_inertia @ np.swapaxes(R, 1, 2)
    Iww = np.einsum("nij,nj->ni", Iw, w)
    moment = np.einsum("nij,nj->ni", Iw, dw) + cross(w, Iww) + cross(rG, Fp)
    mh = rp.rod_half_mass
    FA = mh * (k["aA"] - g)                                  # (N, 6, 3): the A_i halves
    rhs = np.concatenate([Fp + FA.sum(1), moment + cross(r, FA).sum(1)], -1)
    Jw = np.nan_to_num(wrench_matrix(k))                     # rows per rod: [n, r x n]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        det = np.linalg.det(Jw)
        f = np.full_like(rhs, np.nan)
        good = np.abs(det) > 0
        if good.any():
            f[good] = np.linalg.solve(np.swapaxes(Jw[good], 1, 2), rhs[good][..., None])[..., 0]
    a = rp.crank_length
    inertia = rp.crank_inertia + mh * a * a
    lever = rp.crank_mass * rp.crank_com + mh * a
    tau = (inertia * k["ddtheta"] - lever * np.einsum("nia,a->ni", k["dir"], g)
           + f * a * k["nd"])
    return {"tau": tau, "f": f, "det": det, "k": k}


def _inputs(x, dx, ddx, check: bool):
    one = np.ndim(x) == 1
    X = as_samples("x", np.atleast_2d(x) if one else x, 6, DOF_NAMES, check=check)
    z = np.zeros_like(X)
    n = X.shape[0]
    DX = z if dx is None else as_samples("dx", np.atleast_2d(dx) if one else dx, 6, DOF_NAMES, rows=n,
                                         check=check)
    DDX = z if ddx is None else as_samples("ddx", np.atleast_2d(ddx) if one else ddx, 6, DOF_NAMES, rows=n,
                                           check=check)
    return X, DX, DDX, one


def motor_torques(rp: RotaryParameters, x, dx=None, ddx=None, check: bool = True) -> np.ndarray:
    """Motor torques ``tau`` (N, 6) (N m, positive raising the tip) along ``x, dx, ddx`` (N, 6) (or (6,) for
    one sample, then (6,)); rates not given are zero (module docstring).

    ``check=True``: NaN or infinite values and a transposed ``(6, N)`` batch raise
    :class:`~motionbase.errors.InputError`; a pose outside the heave range or the attitude range, with a
    leg not assembled, or singular, :class:`~motionbase.errors.OutsideWorkspaceError` naming the first such
    sample (:func:`.kinematics.check_forces_workspace`)."""
    X, DX, DDX, one = _inputs(x, dx, ddx, check)
    if check:
        check_forces_workspace(rp, X, label="x" if one else "sample", first=None if one else 0, check=False)
    tau = _solve(rp, X, DX, DDX)["tau"]
    return tau[0] if one else tau


def rod_forces(rp: RotaryParameters, x, dx=None, ddx=None, check: bool = True) -> np.ndarray:
    """The rods' forces ``f`` (N, 6) (N, positive in compression: pushing the platform away from the
    crank tip) of the same equations (the shapes and checks of :func:`motor_torques`)."""
    X, DX, DDX, one = _inputs(x, dx, ddx, check)
    if check:
        check_forces_workspace(rp, X, label="x" if one else "sample", first=None if one else 0, check=False)
    f = _solve(rp, X, DX, DDX)["f"]
    return f[0] if one else f


#: the Stewart platform's names for the same question (batches, and one sample)
leg_forces_many = motor_torques
leg_forces = motor_torques
