"""The rotary hexapod behind the machine model (:class:`~motionbase.machines.base.MachineModel`).

Its legs' coordinate is the crank angle: the machine model's ``q, dq, ddq`` are ``theta, dtheta, ddtheta``
(rad, rad/s, rad/s^2), its ``J = dq/dx`` is ``dtheta/dx`` and its leg forces are the motor torques
``tau`` (N m, positive raising the tip). Each method of the adapter :class:`Room` calls the room's own
functions on batches ``(N, 6)``:

=====================  ============================================================================
question               the room's function
=====================  ============================================================================
inverse kinematics     :func:`.kinematics.inverse_kinematics` (closed form, batched)
forward kinematics     :func:`.kinematics.forward_kinematics` per sample (Newton on the closures from
                       ``x0``, else from the neutral pose), ``dx = J^-1 dtheta``
Jacobian               :func:`.kinematics.jacobian_batch` (``dtheta/dx``, Euler-angle rates)
condition              :func:`.kinematics.homogeneous_condition` (``J`` with its angle columns divided
                       by ``L = platform_radius``; the ``singular`` margin of
                       :func:`.workspace.margins_batch`)
leg forces             ``analytic``: :func:`.dynamics.motor_torques`; ``pinocchio``:
                       :func:`.urdf.pinocchio_leg_forces` per sample; ``compiled``:
                       :func:`.fast.leg_forces_batch` and, one sample, :func:`.fast.leg_forces_sample`
forward dynamics       the compiled affine form ``tau = A ddx + tau0`` (:func:`.fast._affine`), per sample
mass matrix            ``J^T A`` with ``A e_j = tau(x, 0, e_j) - tau(x, 0, 0)`` by the analytic route
Pinocchio              :func:`.urdf.closed_chain` and :func:`.urdf.tree_state`
derivatives            :class:`..derivatives.TaskDerivatives` on the tree's coordinates, rates and
                       their partials from :func:`_tree_r6` (compiled here: :func:`.urdf.tree_state`'s
                       equations on :func:`.fast._leg`, :func:`_tree_partials_r6`)
=====================  ============================================================================
"""

from __future__ import annotations

import functools
import math

import numba as nb
import numpy as np

from ...errors import SingularityError
from ...jit import JIT as _JIT
from ..base import Machine, MachineModel
from ..hexapod import HexapodRoom
from ..stewart6.fast import _rotation6
from ..ups import _cross
from .fast import _A, _S, _U, _leg, _omega
from .params import DOF_NAMES, RotaryParameters

__all__ = ["Room", "machine_model"]

#: tree joints of the pose coordinates (:mod:`.urdf`), in the pose's order
_VIRTUAL = DOF_NAMES


@nb.njit(**_JIT)
def _tree_r6(th, K, x, dx, ddx, q, v, a, order):
    """The opened tree's coordinates, rates and accelerations (:func:`.urdf.tree_state`) at one pose
    motion, into ``q, v, a`` (24,) at the indexes ``order`` (the pose's six joints in the pose's order,
    then each leg's ``crank``, ``rod_a``, ``rod_b``): the pose joints take the motion as it is, each crank
    its angle, each rod's two joints the angles that point it (:func:`.urdf.rod_angles`: the rod's unit
    vector ``n = (A - c) / s`` and its rates in the triad ``[u_i, e_z, k_i]``, ``K`` (6, 3) the crank axes
    ``k_i``). Returns whether every leg assembles."""
    sr, cr = math.sin(x[3]), math.cos(x[3])
    sp, cp = math.sin(x[4]), math.cos(x[4])
    sy, cy = math.sin(x[5]), math.cos(x[5])
    R = _rotation6(sr, cr, sp, cp, sy, cy)
    w0, w1, w2, b0, b1, b2 = _omega(dx, ddx, sr, cr, sy, cy)
    for j in range(6):
        q[order[j]], v[order[j]], a[order[j]] = x[j], dx[j], ddx[j]
    al, s = th[_A], th[_S]
    every = True
    for i in range(6):
        (ok, t, dt, ddt, n0, n1, n2, r0, r1, r2, _, aa0, aa1, aa2, d0, d1, d2) = _leg(
            th, i, R, x, dx[0], dx[1], dx[2], w0, w1, w2, b0, b1, b2, ddx[0], ddx[1], ddx[2])
        every = every and ok
        c0, c1, c2 = _cross(w0, w1, w2, r0, r1, r2)
        ct, st = math.cos(t), math.sin(t)
        u0, u1, u2 = th[_U + 3 * i], th[_U + 3 * i + 1], th[_U + 3 * i + 2]
        t0, t1, t2 = ct * u0, ct * u1, ct * u2 + st              # the arm's direction; d = dt/dtheta
        # dn = (v_A - v_c) / s, ddn = (a_A - a_c) / s with v_c = a dtheta d, a_c = a ddtheta d - a dtheta^2 t
        m0 = (dx[0] + c0 - al * dt * d0) / s
        m1 = (dx[1] + c1 - al * dt * d1) / s
        m2 = (dx[2] + c2 - al * dt * d2) / s
        g0 = (aa0 - al * ddt * d0 + al * dt * dt * t0) / s
        g1 = (aa1 - al * ddt * d1 + al * dt * dt * t1) / s
        g2 = (aa2 - al * ddt * d2 + al * dt * dt * t2) / s
        k0, k1, k2 = K[i, 0], K[i, 1], K[i, 2]
        nx, ny, nz = n0 * u0 + n1 * u1 + n2 * u2, n2, n0 * k0 + n1 * k1 + n2 * k2
        dnx, dny, dnz = m0 * u0 + m1 * u1 + m2 * u2, m2, m0 * k0 + m1 * k1 + m2 * k2
        ddnx, ddny, ddnz = g0 * u0 + g1 * u1 + g2 * u2, g2, g0 * k0 + g1 * k1 + g2 * k2
        rho = nx * nx + ny * ny
        num = nx * dny - ny * dnx
        dpsi = num / rho
        ddpsi = ((nx * ddny - ny * ddnx) * rho - num * 2.0 * (nx * dnx + ny * dny)) / (rho * rho)
        pb = -math.asin(min(1.0, max(-1.0, nz)))
        cb, sb = math.cos(pb), math.sin(pb)
        dpb = -dnz / cb
        pa = math.atan2(ny, nx) - t
        ic, ia, ib = order[6 + 3 * i], order[7 + 3 * i], order[8 + 3 * i]
        q[ic], v[ic], a[ic] = t, dt, ddt
        q[ia], v[ia], a[ia] = (pa + math.pi) % (2.0 * math.pi) - math.pi, dpsi - dt, ddpsi - ddt
        q[ib], v[ib], a[ib] = pb, dpb, (-ddnz + sb * dpb * dpb) / cb
    return every


@nb.njit(**_JIT)
def _tree_partials_r6(th, K, x, dx, order, q, v, Phi, dvdx, work):
    """The tree's coordinates ``q`` (24,) and rates ``v`` at pose ``x`` moving at ``dx``, ``Phi =
    dq_tree/dx`` and ``dv_tree/dx`` at fixed ``dx`` (24, 6) each, for the analytical derivatives
    (:mod:`motionbase.machines.derivatives`, *the compiled route*): from the ``2 n`` tree states of
    :func:`_tree_r6` at ``w = dx +- s e_j``, ``ddx = 0`` (``v`` linear in ``w``, ``a`` quadratic:
    polarisation, exact but for rounding). ``work``: 4 x 24 + 12 floats. Returns whether every leg
    assembles and every value is finite."""
    nt = q.shape[0]
    vp, ap, vm, am = work[0:nt], work[nt:2 * nt], work[2 * nt:3 * nt], work[3 * nt:4 * nt]
    w, z = work[4 * nt:4 * nt + 6], work[4 * nt + 6:4 * nt + 12]
    s = 1.0
    for j in range(6):
        s = max(s, abs(dx[j]))
        w[j], z[j] = dx[j], 0.0
    ok = True
    for j in range(6):
        w[j] = dx[j] + s
        ok = _tree_r6(th, K, x, w, z, q, vp, ap, order) and ok
        w[j] = dx[j] - s
        _tree_r6(th, K, x, w, z, q, vm, am, order)
        w[j] = dx[j]
        for i in range(nt):
            Phi[i, j] = (vp[i] - vm[i]) / (2.0 * s)
            dvdx[i, j] = (ap[i] - am[i]) / (4.0 * s)
            ok = ok and math.isfinite(Phi[i, j]) and math.isfinite(dvdx[i, j])
    _tree_r6(th, K, x, dx, z, q, v, ap, order)
    return ok


class Room(HexapodRoom):
    """The rotary hexapod's answers to the machine model's questions, on batches (N, 6)."""

    PACKAGE = __package__

    def _leg_forces_batch(self, X, DX, DDX):
        """The leg forces of a batch by the room's own route (the mass matrix's linear part)."""
        from .dynamics import motor_torques

        return motor_torques(self.params, X, DX, DDX, check=False)

    @functools.cached_property
    def _fast(self):
        from . import fast

        return fast.build_model(self.params), np.empty(fast.WORK_SIZE + 12)

    @functools.cached_property
    def _chain(self):
        from .urdf import closed_chain

        return closed_chain(self.params)

    def inverse_kinematics(self, X, DX, DDX):
        from .kinematics import inverse_kinematics

        k = inverse_kinematics(self.params, X, DX, DDX, check=False)
        return k["theta"], k["dtheta"], k["ddtheta"]

    def forward_kinematics(self, Q, DQ, X0):
        from .kinematics import forward_kinematics, jacobian_batch

        rp = self.params
        X = np.empty((Q.shape[0], 6))
        for i in range(Q.shape[0]):
            X[i] = forward_kinematics(rp, Q[i], None if X0 is None else X0[i], check=False)
        DX = np.linalg.solve(jacobian_batch(rp, X, check=False), DQ[..., None])[..., 0]
        return X, DX

    def jacobian(self, X):
        from .kinematics import jacobian

        return jacobian(self.params, X, check=False)

    def condition(self, X):
        from .kinematics import homogeneous_condition

        return homogeneous_condition(self.params, X)

    def leg_forces(self, X, DX, DDX, route: str, check: bool):
        if route == "analytic":
            from .dynamics import motor_torques

            return motor_torques(self.params, X, DX, DDX, check=check)
        if route == "pinocchio":
            from .urdf import pinocchio_leg_forces

            F = np.empty((X.shape[0], 6))
            for i in range(X.shape[0]):
                F[i], res = pinocchio_leg_forces(self.params, X[i], DX[i], DDX[i], chain=self._chain,
                                                 check=check)
                if not res["relative_residual"] <= 1e-8:
                    raise SingularityError(f"sample {i}: no torques balance the motion (relative residual "
                                           f"{res['relative_residual']:.2g}): the machine is singular there")
            return F
        from .fast import leg_forces_batch

        return leg_forces_batch(self._fast[0], X, DX, DDX, check=check)

    def leg_forces_one(self, x, dx, ddx, check: bool):
        from .fast import leg_forces_sample

        model, work = self._fast
        z = np.zeros(6)
        out = np.empty(6)
        x = np.ascontiguousarray(x, dtype=np.float64)
        dx = z if dx is None else np.ascontiguousarray(dx, dtype=np.float64)
        ddx = z if ddx is None else np.ascontiguousarray(ddx, dtype=np.float64)
        det = leg_forces_sample(model, x, dx, ddx, work, out, check=check)
        if not abs(det) > 1e-12:
            raise SingularityError(f"the rods' wrenches are singular at pose {np.round(x, 6).tolist()}")
        return out

    def forward_dynamics_one(self, x, dx, f):
        from .fast import _affine

        model, work = self._fast
        f0, A = np.empty(6), np.empty((6, 6))
        det = _affine(model.theta, np.ascontiguousarray(x, dtype=np.float64),
                      np.ascontiguousarray(dx, dtype=np.float64), f0, A, work)
        if not abs(det) > 1e-12:
            raise SingularityError(f"the rods' wrenches are singular at pose {np.round(x, 6).tolist()}")
        return np.linalg.solve(A, f - f0)

    @functools.cached_property
    def _tree_layout(self):
        """The tree's scratch ``q, v, a`` (nq,) and zero rates (6,), the indexes ``order`` of
        :func:`_tree_r6` and the crank axes (6, 3)."""
        m = self._chain.model

        def idx(name):
            return m.joints[m.getJointId(name)].idx_q

        order = [idx(name) for name in _VIRTUAL]
        for i in range(1, 7):
            order += [idx(f"crank{i}"), idx(f"rod{i}_a"), idx(f"rod{i}_b")]
        K = np.ascontiguousarray(self.params.crank_axes, dtype=np.float64)
        return (np.zeros(m.nq), np.zeros(m.nv), np.zeros(m.nv), np.zeros(6), np.array(order, np.int64), K)

    def tree_configuration(self, x):
        """The opened tree's coordinates (nq,) at pose ``x`` (6,), float64, on the loop closures: the
        virtual joints take the pose, each crank its angle, each rod's two joints the angles that point
        it (:func:`.urdf.tree_state`'s ``q``), compiled (:func:`_tree_r6`). NaN where a leg does not
        assemble. The array is reused by the next call."""
        q, v, a, z, order, K = self._tree_layout
        _tree_r6(self._fast[0].theta, K, np.ascontiguousarray(x, dtype=np.float64), z, z, q, v, a, order)
        return q

    def tree_partials(self):
        """``partials(x, dx, q, v, Phi, dvdx) -> ok``: the tree's coordinates, rates, ``Phi = dq_tree/dx``
        and ``dv_tree/dx`` at one sample into the arrays given, compiled (:func:`_tree_partials_r6`, the
        ``partials`` of :class:`..derivatives.TaskDerivatives`). Its scratch is its own."""
        *_, order, K = self._tree_layout
        th, work = self._fast[0].theta, np.zeros(4 * self._chain.model.nv + 12)

        def partials(x, dx, q, v, Phi, dvdx):
            return _tree_partials_r6(th, K, x, dx, order, q, v, Phi, dvdx, work)

        return partials


def machine_model(rp: RotaryParameters, machine: Machine | None = None) -> MachineModel:
    """The rotary hexapod as a :class:`~motionbase.machines.base.MachineModel` (``machine``: its capability
    view, built from ``rp`` when not given)."""
    if machine is None:
        from . import machine as declare

        machine = declare(rp)
    return MachineModel(machine, Room(rp))
