"""The paper's machine behind the machine model (:class:`~motionbase.machines.base.MachineModel`).

Each method of the adapter :class:`Room` calls the room's own functions on batches ``(N, 3)``:

=====================  ============================================================================
question               the room's function
=====================  ============================================================================
inverse kinematics     :func:`.kinematics.inverse_kinematics` (eq. 1-11)
forward kinematics     :func:`.kinematics.forward_kinematics` (Newton; multi-start without ``x0``)
Jacobian               :func:`.kinematics.task_jacobian` (``J_x``)
condition              :func:`.margins.jacobian_condition` (``cond(J~)``, compiled)
leg forces             ``analytic``: :func:`.noc.leg_forces`; ``pinocchio``:
                       :meth:`.closed_chain.MotionBaseModel.inverse_dynamics`; ``compiled``:
                       :func:`.fast.leg_forces_batch` and, one sample, :func:`.fast.leg_forces`
forward dynamics       :func:`.fast.task_acceleration` (compiled, per sample)
mass matrix            :func:`.noc.reduced_model` (``task_mass = J_x^T N^T M N J_x``)
Pinocchio              :class:`.closed_chain.MotionBaseModel`
derivatives            :class:`..derivatives.TaskDerivatives` on the tree's coordinates, rates and
                       their partials from :func:`.fast._tree` (compiled closed form,
                       :func:`.fast._tree_partials`)
=====================  ============================================================================
"""

from __future__ import annotations

import functools

import numpy as np

from ...params import Parameters
from ..base import Machine, MachineModel, PinocchioObjects

__all__ = ["Room", "machine_model"]


class Room:
    """The paper's machine's answers to the machine model's questions, on batches (N, 3)."""

    #: other names of the leg-force routes (the names this room's modules have)
    ALIASES = {"noc": "analytic", "fast": "compiled"}

    def __init__(self, params: Parameters) -> None:
        self.params = params

    @functools.cached_property
    def _fast(self):
        from . import fast

        model = fast.build_model(self.params)
        return model, model.create_data()

    @functools.cached_property
    def _closed(self):
        from .closed_chain import MotionBaseModel

        return MotionBaseModel(self.params)

    @functools.cached_property
    def _workspace(self):
        from .margins import build_workspace

        return build_workspace(self.params, check_neutral=False)

    def inverse_kinematics(self, X, DX, DDX):
        from .kinematics import inverse_kinematics

        k = inverse_kinematics(self.params, X, DX, DDX, check=False)
        return k.q, k.dq, k.ddq

    def forward_kinematics(self, Q, DQ, X0):
        from .kinematics import forward_kinematics

        r = forward_kinematics(self.params, Q, DQ, x0=X0)
        return r.x, r.dx

    def jacobian(self, X):
        from .kinematics import task_jacobian

        return task_jacobian(self.params, X, check=False)

    def condition(self, X):
        from .margins import jacobian_condition

        return np.asarray(jacobian_condition(self._workspace, X), float)

    def leg_forces(self, X, DX, DDX, route: str, check: bool):
        if route == "analytic":
            from .noc import leg_forces

            return leg_forces(self.params, X, DX, DDX, check=check)
        if route == "pinocchio":
            from .kinematics import require_finite_forces

            return require_finite_forces(self._closed.inverse_dynamics(X, DX, DDX, check=check), X)
        from .fast import leg_forces_batch

        return leg_forces_batch(self._fast[0], X, DX, DDX, check=check)

    def leg_forces_one(self, x, dx, ddx, check: bool):
        from .fast import leg_forces

        model, data = self._fast
        return leg_forces(model, data, x, dx, ddx, check=check)

    def forward_dynamics_one(self, x, dx, f):
        from .fast import task_acceleration

        model, data = self._fast
        return task_acceleration(model, data, x, dx, f, check=False)

    def forward_dynamics(self, X, DX, F):
        out = np.empty_like(X)
        for i in range(X.shape[0]):
            out[i] = self.forward_dynamics_one(X[i], DX[i], F[i])
        return out

    def mass_matrix(self, X):
        from .noc import reduced_model

        return reduced_model(self.params, X, check=False).task_mass

    def tree_configuration(self, x):
        """The opened tree's coordinates (nq,) at pose ``x`` (3,), float64, on the loop closures: the
        closed form of :meth:`.closed_chain.MotionBaseModel.tree_state`, compiled (:func:`.fast._tree`).
        The array is reused by the next call."""
        from .fast import _tree

        mb = self._closed
        q, v, a, z = self._tree_scratch
        _tree(mb._fast_model.theta, x, z, z, q, v, a, mb._order)
        return q

    @functools.cached_property
    def _tree_scratch(self):
        nq = self._closed.model.nq
        return np.zeros(nq), np.zeros(nq), np.zeros(nq), np.zeros(3)

    def tree_partials(self):
        """``partials(x, dx, q, v, Phi, dvdx) -> ok``: the tree's coordinates, rates, ``Phi = dq_tree/dx``
        and ``dv_tree/dx`` at one sample into the arrays given, compiled (:func:`.fast._tree_partials`,
        the ``partials`` of :class:`..derivatives.TaskDerivatives`). Its scratch is its own."""
        from .fast import _tree_partials

        mb = self._closed
        th, order, work = mb._fast_model.theta, mb._order, np.zeros(4 * mb.model.nv + 6)

        def partials(x, dx, q, v, Phi, dvdx):
            return _tree_partials(th, x, dx, order, q, v, Phi, dvdx, work)

        return partials

    def pinocchio(self) -> PinocchioObjects:
        mb = self._closed
        ch = mb.chain
        return PinocchioObjects(model=mb.model, data=ch.data, constraint_models=ch.constraint_models,
                                constraint_datas=ch.constraint_datas, chain=ch, tree_state=mb.tree_state,
                                task_of=mb.task_of, room=mb)


def machine_model(params: Parameters, machine: Machine | None = None) -> MachineModel:
    """The paper's machine as a :class:`~motionbase.machines.base.MachineModel` (``machine``: its
    capability view, built from ``params`` when not given)."""
    if machine is None:
        from . import machine as declare

        machine = declare(params)
    return MachineModel(machine, Room(params))
