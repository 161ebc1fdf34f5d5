"""The Stewart platform behind the machine model (:class:`~motionbase.machines.base.MachineModel`).

Each method of the adapter :class:`Room` calls the room's own functions on batches ``(N, 6)``:

=====================  ============================================================================
question               the room's function
=====================  ============================================================================
inverse kinematics     :func:`.kinematics.legs_batch` (``q``), :func:`.kinematics.jacobian_batch`
                       (``dq = J dx``), :func:`.kinematics.inverse_kinematics` per sample (``ddq``)
forward kinematics     :func:`.kinematics.forward_kinematics` per sample (Newton from ``x0``, else
                       from the neutral pose), ``dx = J^-1 dq``
Jacobian               :func:`.kinematics.jacobian_batch` (``dq/dx``, Euler-angle rates)
condition              ``cond_2`` of :func:`.kinematics.jacobian_batch` with its angle columns
                       divided by ``L = platform_radius`` (the ``singular`` margin of
                       :func:`.workspace.margins_batch`)
leg forces             ``analytic``: :func:`.regressor.leg_forces_many`; ``pinocchio``:
                       :func:`.urdf.pinocchio_leg_forces` per sample; ``compiled``:
                       :func:`.fast.leg_forces_batch` and, one sample, :func:`.fast.leg_forces_sample`
forward dynamics       the compiled affine form ``f = A ddx + f0`` (``fast._affine6``), per sample
mass matrix            ``J^T A`` with ``A e_j = f(x, 0, e_j) - f(x, 0, 0)`` by the analytic route
Pinocchio              :func:`.urdf.closed_chain` and :func:`.urdf.tree_state`
derivatives            :class:`..derivatives.TaskDerivatives` on the tree's coordinates, rates and
                       their partials from :func:`.fast._tree6` (compiled, :func:`.fast._tree_partials6`)
=====================  ============================================================================
"""

from __future__ import annotations

import functools

import numpy as np

from ...errors import SingularityError
from ..base import Machine, MachineModel
from ..hexapod import HexapodRoom
from .params import DOF_NAMES, StewartParameters

__all__ = ["Room", "machine_model"]

#: tree joints of the pose coordinates (:mod:`.urdf`), in the pose's order
_VIRTUAL = DOF_NAMES


class Room(HexapodRoom):
    """The Stewart platform's answers to the machine model's questions, on batches (N, 6)."""

    PACKAGE = __package__

    def _leg_forces_batch(self, X, DX, DDX):
        """The leg forces of a batch by the room's own route (the mass matrix's linear part)."""
        from .regressor import leg_forces_many

        return leg_forces_many(self.params, X, DX, DDX, check=False)

    @functools.cached_property
    def _fast(self):
        from . import fast

        model = fast.build_model(self.params)
        return model, np.empty(fast.WORK_SIZE + 12)

    @functools.cached_property
    def _chain(self):
        from .urdf import closed_chain

        return closed_chain(self.params)

    def inverse_kinematics(self, X, DX, DDX):
        from .kinematics import inverse_kinematics, jacobian_batch, legs_batch

        sp = self.params
        Q = legs_batch(sp, X, check=False)[3]
        DQ = (jacobian_batch(sp, X, check=False) @ DX[..., None])[..., 0]
        DDQ = np.zeros_like(Q)
        if DX.any() or DDX.any():
            for i in range(X.shape[0]):
                DDQ[i] = inverse_kinematics(sp, X[i], DX[i], DDX[i], check=False)["ddq"]
        return Q, DQ, DDQ

    def forward_kinematics(self, Q, DQ, X0):
        from .kinematics import forward_kinematics, jacobian_batch

        sp = self.params
        X = np.empty((Q.shape[0], 6))
        for i in range(Q.shape[0]):
            X[i] = forward_kinematics(sp, Q[i], None if X0 is None else X0[i], check=False)
        DX = np.linalg.solve(jacobian_batch(sp, X, check=False), DQ[..., None])[..., 0]
        return X, DX

    def jacobian(self, X):
        from .kinematics import jacobian_batch

        return jacobian_batch(self.params, X, check=False)

    def condition(self, X):
        from .kinematics import jacobian_batch

        J = jacobian_batch(self.params, X, check=False)
        J[:, :, 3:] /= self.params.platform_radius
        sv = np.linalg.svd(J, compute_uv=False)
        with np.errstate(divide="ignore"):
            return np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)

    def leg_forces(self, X, DX, DDX, route: str, check: bool):
        if route == "analytic":
            from .regressor import leg_forces_many

            return leg_forces_many(self.params, X, DX, DDX, check=check)
        if route == "pinocchio":
            from .urdf import pinocchio_leg_forces

            F = np.empty((X.shape[0], 6))
            for i in range(X.shape[0]):
                F[i], res = pinocchio_leg_forces(self.params, X[i], DX[i], DDX[i], chain=self._chain,
                                                 check=check)
                if not res["relative_residual"] <= 1e-8:
                    raise SingularityError(f"sample {i}: no leg forces balance the motion (relative residual "
                                           f"{res['relative_residual']:.2g}): the machine is singular there")
            return F
        from .fast import leg_forces_batch

        return leg_forces_batch(self._fast[0], X, DX, DDX, check=check)

    def leg_forces_one(self, x, dx, ddx, check: bool):
        from .fast import leg_forces_sample

        model, work = self._fast
        out = np.empty(6)
        det = leg_forces_sample(model, x, dx, ddx, work, out, check=check)
        if not abs(det) > 1e-12:
            raise SingularityError(f"the legs' wrenches are singular at pose {np.round(x, 6).tolist()}")
        return out

    def forward_dynamics_one(self, x, dx, f):
        from .fast import _affine6

        model, work = self._fast
        f0, A = np.empty(6), np.empty((6, 6))
        det = _affine6(model.theta, x, dx, f0, A, work)
        if not abs(det) > 1e-12:
            raise SingularityError(f"the legs' wrenches are singular at pose {np.round(x, 6).tolist()}")
        return np.linalg.solve(A, f - f0)

    def tree_configuration(self, x):
        """The opened tree's coordinates (nq,) at pose ``x`` (6,), float64, on the loop closures: the
        virtual joints take the pose, each leg ``alpha = atan2(e_y, e_x)``, ``beta = acos(e_z)`` of its
        unit axis ``e`` and its length (:func:`.urdf.tree_state`'s ``q``), from the compiled leg geometry
        (:func:`.fast._geometry6`). The array is reused by the next call."""
        import math

        from .fast import _W_E, _W_Q, _geometry6

        q, work, z, pose, alpha, beta, length = self._tree_layout
        sr, cr, sp, cp = math.sin(x[3]), math.cos(x[3]), math.sin(x[4]), math.cos(x[4])
        _geometry6(self._fast[0].theta, x, z, sr, cr, sp, cp, math.sin(x[5]), math.cos(x[5]), work)
        e = work[_W_E:_W_E + 18].reshape(6, 3)
        q[pose] = x
        q[alpha] = np.arctan2(e[:, 1], e[:, 0])
        q[beta] = np.arccos(np.clip(e[:, 2], -1.0, 1.0))
        q[length] = work[_W_Q:_W_Q + 6]
        return q

    @functools.cached_property
    def _tree_layout(self):
        from .fast import WORK_SIZE

        m = self._chain.model

        def idx(names):
            return np.array([m.joints[m.getJointId(name)].idx_q for name in names])

        legs = range(1, 7)
        return (np.zeros(m.nq), np.zeros(WORK_SIZE), np.zeros(6), idx(_VIRTUAL),
                idx([f"leg{i}_alpha" for i in legs]), idx([f"leg{i}_beta" for i in legs]),
                idx([f"leg{i}_actuator" for i in legs]))

    def tree_partials(self):
        """``partials(x, dx, q, v, Phi, dvdx) -> ok``: the tree's coordinates, rates, ``Phi = dq_tree/dx``
        and ``dv_tree/dx`` at one sample into the arrays given, compiled (:func:`.fast._tree_partials6` on
        :func:`.fast._tree6`, the ``partials`` of :class:`..derivatives.TaskDerivatives`). Its scratch is
        its own."""
        from .fast import _tree_partials6

        _, _, _, pose, alpha, beta, length = self._tree_layout
        order = np.concatenate([pose, np.stack([alpha, beta, length], 1).ravel()]).astype(np.int64)
        th, work = self._fast[0].theta, np.zeros(4 * self._chain.model.nv + 12)

        def partials(x, dx, q, v, Phi, dvdx):
            return _tree_partials6(th, x, dx, order, q, v, Phi, dvdx, work)

        return partials


def machine_model(sp: StewartParameters, machine: Machine | None = None) -> MachineModel:
    """The Stewart platform as a :class:`~motionbase.machines.base.MachineModel` (``machine``: its
    capability view, built from ``sp`` when not given)."""
    if machine is None:
        from . import machine as declare

        machine = declare(sp)
    return MachineModel(machine, Room(sp))
