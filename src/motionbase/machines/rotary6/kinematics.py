"""Kinematics of the rotary hexapod (6-RSS, ``docs/model.md``, *The rotary hexapod*).

Pose ``x = (x, y, z, roll, pitch, yaw)``, ``R = Rz(yaw) Rx(roll) Ry(pitch)`` (the Stewart platform's,
:func:`motionbase.machines.stewart6.kinematics.rotation_batch`), ``A_i = p + r_i``, ``r_i = R Mp_i``.
Crank ``i`` turns about ``k_i = u_i x e_z`` through the pivot ``b_i``; its tip is
``c_i = b_i + a t_i`` with ``t_i = cos theta_i u_i + sin theta_i e_z``; the tip moves along
``d_i = -sin theta_i u_i + cos theta_i e_z``; the rod ``e_i = A_i - c_i`` has length ``s``.

- **IK** (closed form, the spec's branch): ``D = A_i - b_i``, ``M = D . u_i``, ``N = D . e_z``,
  ``L = (|D|^2 + a^2 - s^2) / (2 a)``, ``theta_i = atan2(N, M) - acos(L / sqrt(M^2 + N^2))`` wrapped to
  ``(-pi, pi]``; no assembly when ``|L| > sqrt(M^2 + N^2)`` (``assembly leg N``). On this branch
  ``e_i . d_i = sqrt(M^2 + N^2) sin(acos(L / sqrt(M^2 + N^2))) >= 0``.
- **Rates**: differentiating ``|e_i|^2 = s^2`` with ``v_c = a dtheta d_i``:
  ``dtheta_i = e_i . v_Ai / (a e_i . d_i)``, ``v_Ai = dp + omega x r_i``; once more, with
  ``a_c = a ddtheta d_i - a dtheta^2 t_i``:
  ``ddtheta_i = (e_i . a_Ai + a dtheta_i^2 e_i . t_i + |v_Ai - v_ci|^2) / (a e_i . d_i)``,
  ``a_Ai = ddp + domega x r_i + omega x (omega x r_i)``.
- **Jacobian** ``dtheta = J dx``: row ``i`` is ``[e_i^T, (r_i x e_i)^T E] / (a e_i . d_i)`` (``E`` the
  Euler-rate map, ``omega = E (droll, dpitch, dyaw)``, as the Stewart platform's).
- **Transmission angle** ``mu_i = acos(n_i . d_i)``, ``n_i = e_i / s``: 0 when the rod pushes along the
  tip's motion, 90 deg at the crank-rod alignment (the edge of the assembly).
- **FK**: Newton on the six closure equations ``g_i(x) = (|A_i(x) - c_i|^2 - s^2) / (2 s) = 0`` (the
  tips ``c_i`` of the given crank angles), Jacobian rows ``[n_i^T, (r_i x n_i)^T E]``, from ``x0``
  (default neutral) to ``|dx| < 1e-13``; the pose found must give the crank angles back through the IK
  (else it lies on another branch). Errors: :class:`~motionbase.machines.stewart6.kinematics.FKError`.

Bad input is refused by name (:mod:`motionbase.errors`); ``check=False`` skips the tests.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from ...errors import NoAssemblyError, OutsideWorkspaceError, as_sample, as_samples
from ..body_regressor import cross
from ..stewart6.kinematics import FKError, omega_map_batch, pose_text, rotation_batch
from .params import DOF_NAMES, RotaryParameters

__all__ = ["AssemblyError", "FKError", "platform_motion", "legs_batch", "inverse_kinematics", "jacobian",
           "jacobian_batch", "wrench_matrix", "forward_kinematics", "transmission_angles", "branch_sign",
           "check_forces_workspace", "pose_text", "LEG_COLUMNS", "FORCES_SINGULAR_COND", "HEAVE_TOLERANCE"]

#: the legs, as messages name a column of ``theta`` (and of ``dtheta``, ``tau``)
LEG_COLUMNS = tuple(f"leg {i}" for i in range(1, 7))
#: the leg forces are refused where ``cond_2(J~)`` exceeds this (as the other rooms')
FORCES_SINGULAR_COND = 1e10
#: the heave may pass ``geometry.heave_range`` by this share of its width before the forces are refused
HEAVE_TOLERANCE = 0.01
_EZ = np.array([0.0, 0.0, 1.0])


class AssemblyError(NoAssemblyError, OutsideWorkspaceError):
    """A leg does not assemble at the pose (``assembly leg N``): no crank angle joins its rod."""


def platform_motion(X: np.ndarray, DX: np.ndarray | None = None, DDX: np.ndarray | None = None) -> dict:
    """The platform's ``R`` (N, 3, 3), Euler-rate map ``E``, angular velocity ``w = E dtheta`` and
    acceleration ``dw = E ddtheta + dE dtheta`` (N, 3) for poses and rates (N, 6). ``dE dtheta`` from
    ``E``'s columns ``E_0 = Rz e_x``, ``E_1 = Rz Rx e_y``, ``e_z``:
    ``droll (w_z x E_0) + dpitch (w_zx x E_1)``
    with ``w_z = dyaw e_z``, ``w_zx = w_z + droll E_0``."""
    R = rotation_batch(X, check=False)
    E = omega_map_batch(X, check=False)
    out = {"R": R, "E": E}
    if DX is not None:
        w = np.einsum("nij,nj->ni", E, DX[:, 3:])
        out["w"] = w
        if DDX is not None:
            dr, dp, dy = DX[:, 3:4], DX[:, 4:5], DX[:, 5:6]
            wz = np.zeros_like(w)
            wz[:, 2] = dy[:, 0]
            wzx = wz + dr * E[:, :, 0]
            out["dw"] = (np.einsum("nij,nj->ni", E, DDX[:, 3:]) + dr * cross(wz, E[:, :, 0])
                         + dp * cross(wzx, E[:, :, 1]))
    return out


def legs_batch(rp: RotaryParameters, X, DX=None, DDX=None, check: bool = True) -> dict:
    """Every leg's geometry (and motion) at poses ``X`` (N, 6), without refusing anything: ``R``, ``r``,
    ``A``, ``d = A - b`` (N, 6, 3), ``M, N, L, rho`` and ``ok`` (assembled, (N, 6)), ``theta`` (NaN where not
    assembled), ``t``, ``dir`` (``d_i``), the tip ``c``, the rod ``e`` and ``n = e / s`` (N, 6, 3),
    ``ed = e . d_i``
    and ``nd = n . d_i`` (N, 6); with ``DX``: ``w``, ``vA``, ``dtheta``, ``vc``; with ``DDX`` too: ``dw``,
    ``aA``, ``ddtheta`` (module docstring)."""
    X = as_samples("x", X, 6, DOF_NAMES, check=check)
    n = X.shape[0]
    if DX is not None:
        DX = as_samples("dx", DX, 6, DOF_NAMES, rows=n, check=check)
    if DDX is not None:
        DDX = as_samples("ddx", DDX, 6, DOF_NAMES, rows=n, check=check)
    pm = platform_motion(X, DX, DDX)
    R = pm["R"]
    a, s = rp.crank_length, rp.rod_length
    b, u = rp.base_points, rp.crank_directions
    r = np.einsum("nab,ib->nia", R, rp.platform_points)
    A = X[:, None, :3] + r
    d = A - b
    M = np.einsum("nia,ia->ni", d, u)
    N = d[..., 2]
    L = (np.einsum("nia,nia->ni", d, d) + a * a - s * s) / (2 * a)
    rho = np.hypot(M, N)
    ok = np.abs(L) <= rho
    with np.errstate(invalid="ignore", divide="ignore"):
        th = np.arctan2(N, M) - np.arccos(np.clip(L / rho, -1.0, 1.0))
    th = np.where(th <= -math.pi, th + 2 * math.pi, th)
    th = np.where(ok, th, np.nan)
    ct, st = np.cos(th)[..., None], np.sin(th)[..., None]
    t = ct * u + st * _EZ
    dirv = -st * u + ct * _EZ
    c = b + a * t
    e = A - c
    ed = np.einsum("nia,nia->ni", e, dirv)
    out = {"R": R, "E": pm["E"], "r": r, "A": A, "d": d, "M": M, "N": N, "L": L, "rho": rho, "ok": ok,
           "theta": th, "t": t, "dir": dirv, "c": c, "e": e, "n": e / s, "ed": ed, "nd": ed / s}
    if DX is not None:
        w = pm["w"]
        vA = DX[:, None, :3] + cross(w[:, None, :], r)
        with np.errstate(invalid="ignore", divide="ignore"):
            dth = np.einsum("nia,nia->ni", e, vA) / (a * ed)
        vc = a * dth[..., None] * dirv
        out.update(w=w, vA=vA, dtheta=dth, vc=vc)
        if DDX is not None:
            dw = pm["dw"]
            W1 = w[:, None, :]
            aA = DDX[:, None, :3] + cross(dw[:, None, :], r) + cross(W1, cross(W1, r))
            rel = vA - vc
            with np.errstate(invalid="ignore", divide="ignore"):
                ddth = (np.einsum("nia,nia->ni", e, aA) + a * dth**2 * np.einsum("nia,nia->ni", e, t)
                        + np.einsum("nia,nia->ni", rel, rel)) / (a * ed)
            out.update(dw=dw, aA=aA, ddtheta=ddth)
    return out


def _refuse_unassembled(k: dict, X: np.ndarray, label: str, first: int | None) -> None:
    bad = ~k["ok"]
    if not bad.any():
        return
    s, i = np.argwhere(bad)[0]
    where = f"{label} ({pose_text(X[s])})" if first is None else f"{label} {s + first} ({pose_text(X[s])})"
    raise AssemblyError(f"{where}: assembly leg {i + 1}: the rod cannot join the crank to its platform point "
                        f"(|L| = {abs(k['L'][s, i]):.6g} m > sqrt(M^2 + N^2) = {k['rho'][s, i]:.6g} m)")


def inverse_kinematics(rp: RotaryParameters, x, dx=None, ddx=None, check: bool = True) -> dict:
    """Crank angles ``theta`` (rad), rates ``dtheta`` and accelerations ``ddtheta`` of the pose motion
    ``x, dx, ddx`` (rates not given are zero), (N, 6) for a batch (N, 6) or (6,) for one pose; also the
    rods' unit vectors ``n``, the tips ``c`` and ``r_i = R Mp_i`` (module docstring). A leg that does not
    assemble raises :class:`AssemblyError` (``assembly leg N``); NaN or infinite values, or another
    shape, :class:`~motionbase.errors.InputError` (``check=False`` skips the finiteness test)."""
    one = np.ndim(x) == 1
    X = as_samples("x", np.atleast_2d(x) if one else x, 6, DOF_NAMES, check=check)
    z = np.zeros_like(X)
    DX = z if dx is None else as_samples("dx", np.atleast_2d(dx) if one else dx, 6, DOF_NAMES,
                                         rows=X.shape[0], check=check)
    DDX = z if ddx is None else as_samples("ddx", np.atleast_2d(ddx) if one else ddx, 6, DOF_NAMES,
                                           rows=X.shape[0], check=check)
    k = legs_batch(rp, X, DX, DDX, check=False)
    _refuse_unassembled(k, X, "x", None if one else 0)
    keys = ("theta", "dtheta", "ddtheta", "n", "c", "r", "A", "nd")
    return {key: (k[key][0] if one else k[key]) for key in keys}


def jacobian_batch(rp: RotaryParameters, X, check: bool = True, k: dict | None = None) -> np.ndarray:
    """``J = dtheta/dx`` (N, 6, 6) at poses ``X`` (N, 6): rows ``[e_i^T, (r_i x e_i)^T E] / (a e_i . d_i)``
    (NaN rows where a leg does not assemble)."""
    if k is None:
        k = legs_batch(rp, X, check=check)
    e = k["e"]
    with np.errstate(invalid="ignore", divide="ignore"):
        J = np.concatenate([e, np.einsum("nia,nab->nib", cross(k["r"], e), k["E"])], -1)
        return J / (rp.crank_length * k["ed"])[..., None]


def jacobian(rp: RotaryParameters, x, check: bool = True) -> np.ndarray:
    """``J = dtheta/dx`` (6, 6) at one pose (or (N, 6, 6) for a batch); a leg that does not assemble raises
    :class:`AssemblyError`."""
    one = np.ndim(x) == 1
    X = as_samples("x", np.atleast_2d(x) if one else x, 6, DOF_NAMES, check=check)
    k = legs_batch(rp, X, check=False)
    _refuse_unassembled(k, X, "x", None if one else 0)
    J = jacobian_batch(rp, X, k=k)
    return J[0] if one else J


def wrench_matrix(k: dict) -> np.ndarray:
    """``J_w`` (N, 6, 6), rows ``[n_i^T, (r_i x n_i)^T]``: the rods' unit wrenches about ``M``. ``J =
    diag(1 / (a n_i . d_i)) J_w diag(I, E)``: its determinant vanishes at the type-II singularities."""
    return np.concatenate([k["n"], cross(k["r"], k["n"])], -1)


def transmission_angles(rp: RotaryParameters, X, check: bool = True) -> np.ndarray:
    """``mu_i = acos(n_i . d_i)`` (N, 6) rad at poses ``X`` (N, 6): the angle between the rod and the tip's
    direction of motion (90 deg: the crank-rod alignment; NaN where a leg does not assemble)."""
    k = legs_batch(rp, X, check=check)
    return np.arccos(np.clip(k["nd"], -1.0, 1.0))


def _closure(rp: RotaryParameters, x: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The closure residuals ``g_i = (|A_i - c_i|^2 - s^2) / (2 s)`` (6,) and their Jacobian (6, 6)."""
    s = rp.rod_length
    X = x[None]
    R = rotation_batch(X, check=False)[0]
    E = omega_map_batch(X, check=False)[0]
    r = rp.platform_points @ R.T
    e = x[:3] + r - c
    g = (np.einsum("ia,ia->i", e, e) - s * s) / (2 * s)
    G = np.concatenate([e, np.cross(r, e) @ E], 1) / s
    return g, G


def forward_kinematics(rp: RotaryParameters, theta, x0=None, tol: float = 1e-13, max_iter: int = 50,
                       check: bool = True) -> np.ndarray:
    """The pose (6,) with crank angles ``theta`` (6,), by Newton on the closure equations from ``x0``
    (default neutral; module docstring). Raises :class:`FKError` when Newton does not converge, meets a
    singular closure Jacobian, or ends on a pose whose IK gives other crank angles (another branch); NaN
    or infinite ``theta, x0`` raise :class:`~motionbase.errors.InputError` (``check=False`` skips it)."""
    th = as_sample("theta", theta, 6, LEG_COLUMNS, check=check)
    x = rp.neutral_pose if x0 is None else as_sample("x0", x0, 6, DOF_NAMES, check=check).copy()
    c = rp.base_points + rp.crank_length * (np.cos(th)[:, None] * rp.crank_directions
                                            + np.sin(th)[:, None] * _EZ)
    step = np.full(6, np.inf)
    for _ in range(max_iter):
        g, G = _closure(rp, x, c)
        try:
            step = np.linalg.solve(G, g)
        except np.linalg.LinAlgError:
            raise FKError("forward kinematics met a singular pose (the closure Jacobian is not "
                          "invertible)") from None
        if not np.all(np.isfinite(step)):
            raise FKError("forward kinematics met a singular pose (the closure Jacobian is not invertible)")
        x = x - step
        if np.abs(step).max() < tol:
            k = legs_batch(rp, x[None], check=False)
            back = k["theta"][0]
            diff = np.abs(np.angle(np.exp(1j * (back - th))))
            if not np.all(diff < 1e-7):
                i = int(np.argmax(np.where(np.isfinite(diff), diff, np.inf)))
                raise FKError(f"forward kinematics converged to a pose ({pose_text(x)}) where crank {i + 1} "
                              "is on "
                              "the other branch of the inverse kinematics (start nearer, x0)")
            return x
    raise FKError(f"forward kinematics did not converge in {max_iter} steps "
                  f"(last step {np.abs(step).max():.3g})")


_BRANCH: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def branch_sign(rp: RotaryParameters) -> float:
    """The sign of ``det J_w`` (:func:`wrench_matrix`) at the neutral pose (1, -1; 0 when singular there):
    the assembly branch of the platform. Computed once per parameter set."""
    try:
        return _BRANCH[rp]
    except (KeyError, TypeError):
        pass
    k = legs_batch(rp, rp.neutral_pose[None], check=False)
    d = float(np.linalg.det(wrench_matrix(k)[0]))
    sign = 1.0 if d > 0 else (-1.0 if d < 0 else 0.0)
    try:
        _BRANCH[rp] = sign
    except TypeError:
        pass
    return sign


def homogeneous_condition(rp: RotaryParameters, X=None, k: dict | None = None) -> np.ndarray:
    """``cond_2(J~)`` (N,) of ``J~ = J diag(1, 1, 1, 1/L, 1/L, 1/L)``, ``L = platform_radius``: ``inf`` where
    a leg does not assemble or sits at the crank-rod alignment (``n . d = 0``)."""
    if k is None:
        k = legs_batch(rp, X, check=False)
    J = jacobian_batch(rp, None, k=k)
    J[:, :, 3:] /= rp.platform_radius
    good = np.all(k["ok"] & (k["nd"] > 1e-12), axis=1) & np.all(np.isfinite(J), axis=(1, 2))
    cond = np.full(J.shape[0], np.inf)
    if good.any():
        sv = np.linalg.svd(J[good], compute_uv=False)
        with np.errstate(divide="ignore"):
            cond[good] = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
    return cond


def check_forces_workspace(rp: RotaryParameters, X: np.ndarray, label: str = "sample", first: int | None = 0,
                           check: bool = True) -> None:
    """Raise :class:`~motionbase.errors.OutsideWorkspaceError` naming the first pose of ``X`` (N, 6) where
    the torques are refused: outside ``geometry.heave_range`` (by more than :data:`HEAVE_TOLERANCE` of its
    width), outside the attitude range ``|roll|, |pitch| < 90 deg``, a leg not assembled
    (:class:`AssemblyError`, ``assembly leg N``), or ``singular``: beyond a type-II singularity (``det J_w``
    of the other sign than at neutral, :func:`branch_sign`) or at one (``cond_2(J~)`` above
    :data:`FORCES_SINGULAR_COND`). The limits (angle range, torques, speeds, transmission,
    ``geometry.singular_cond``) are not errors here: the workspace's margins report them."""
    X = as_samples("x", X, 6, DOF_NAMES, check=check)
    lo, hi = rp.heave_range
    tol = HEAVE_TOLERANCE * (hi - lo)
    bad_h = ~((X[:, 2] >= lo - tol) & (X[:, 2] <= hi + tol))
    bad_a = ~(np.abs(X[:, 3:5]) < 0.5 * math.pi).all(axis=1)
    k = legs_batch(rp, X, check=False)
    bad_k = ~k["ok"].all(axis=1)
    with np.errstate(invalid="ignore"):
        det = np.linalg.det(np.nan_to_num(wrench_matrix(k)))
    sign = branch_sign(rp)
    beyond = (~(det * sign > 0) if sign != 0 else ~(np.abs(det) > 0)) & ~bad_k
    cond = homogeneous_condition(rp, k=k)
    ill = ~(cond <= FORCES_SINGULAR_COND) & ~bad_k & ~beyond
    bad = bad_h | bad_a | bad_k | beyond | ill
    if not bad.any():
        return
    i = int(np.argmax(bad))
    where = f"{label} ({pose_text(X[i])})" if first is None else f"{label} {i + first} ({pose_text(X[i])})"
    if bad_h[i]:
        why = f"heave = {X[i, 2]:.6g} m is outside geometry.heave_range [{lo:g}, {hi:g}] m"
    elif bad_a[i]:
        why = "roll/pitch outside the attitude range (-90, 90) deg"
    elif bad_k[i]:
        leg = int(np.argmin(k["ok"][i]))
        raise AssemblyError(f"{where}: assembly leg {leg + 1}: the rod cannot join the crank to its platform "
                            "point; no torques there (check=False skips this test)")
    elif beyond[i]:
        why = ("singular: det J_w has the other sign than at the neutral pose (the pose lies beyond a "
               "singularity, on another assembly branch)")
    else:
        why = f"singular: cond(J~) = {cond[i]:.4g} > {FORCES_SINGULAR_COND:g}"
    raise OutsideWorkspaceError(f"{where}: {why}; no torques there (check=False skips this test)")
