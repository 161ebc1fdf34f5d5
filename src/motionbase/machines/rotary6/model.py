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
=====================  ============================================================================
"""

from __future__ import annotations

import functools

import numpy as np

from ...errors import SingularityError
from ..base import Machine, MachineModel, PinocchioObjects
from .params import DOF_NAMES, RotaryParameters

__all__ = ["Room", "machine_model"]

#: tree joints of the pose coordinates (:mod:`.urdf`), in the pose's order
_VIRTUAL = DOF_NAMES


class Room:
    """The rotary hexapod's answers to the machine model's questions, on batches (N, 6)."""

    ALIASES: dict[str, str] = {}

    def __init__(self, rp: RotaryParameters) -> None:
        self.params = rp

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

    def forward_dynamics(self, X, DX, F):
        out = np.empty_like(X)
        for i in range(X.shape[0]):
            out[i] = self.forward_dynamics_one(X[i], DX[i], F[i])
        return out

    def mass_matrix(self, X):
        from .dynamics import motor_torques
        from .kinematics import jacobian_batch

        n = X.shape[0]
        XX = np.tile(X, (7, 1))
        DDX = np.zeros_like(XX)
        for j in range(6):
            DDX[(j + 1) * n:(j + 2) * n, j] = 1.0
        F = motor_torques(self.params, XX, np.zeros_like(XX), DDX, check=False).reshape(7, n, 6)
        A = np.moveaxis(F[1:] - F[0], 0, -1)                     # (N, 6 legs, 6 pose coordinates)
        return np.swapaxes(jacobian_batch(self.params, X, check=False), 1, 2) @ A

    def _tree_state(self, x, dx=None, ddx=None, check: bool = True):
        from ...errors import as_samples
        from .urdf import tree_state

        X = as_samples("x", x, 6, DOF_NAMES, check=check)
        n = X.shape[0]
        DX = np.zeros_like(X) if dx is None else as_samples("dx", dx, 6, DOF_NAMES, rows=n, check=check)
        DDX = np.zeros_like(X) if ddx is None else as_samples("ddx", ddx, 6, DOF_NAMES, rows=n, check=check)
        nq = self._chain.model.nq
        out = [np.empty((n, nq)) for _ in range(3)]
        for i in range(n):
            out[0][i], out[1][i], out[2][i] = tree_state(self._chain, self.params, X[i], DX[i], DDX[i],
                                                         check=False)
        return tuple(out)

    def _task_of(self, q, check: bool = True):
        from ...errors import InputError, require_finite

        m = self._chain.model
        q = np.atleast_2d(require_finite("q", q) if check else q)
        if q.ndim != 2 or q.shape[1] != m.nq:
            raise InputError(f"q: expected tree configurations (N, {m.nq}), got {np.shape(q)}")
        idx = [m.joints[m.getJointId(name)].idx_q for name in _VIRTUAL]
        return q[:, idx]

    def pinocchio(self) -> PinocchioObjects:
        ch = self._chain
        return PinocchioObjects(model=ch.model, data=ch.data, constraint_models=ch.constraint_models,
                                constraint_datas=ch.constraint_datas, chain=ch, tree_state=self._tree_state,
                                task_of=self._task_of, room=None)


def machine_model(rp: RotaryParameters, machine: Machine | None = None) -> MachineModel:
    """The rotary hexapod as a :class:`~motionbase.machines.base.MachineModel` (``machine``: its capability
    view, built from ``rp`` when not given)."""
    if machine is None:
        from . import machine as declare

        machine = declare(rp)
    return MachineModel(machine, Room(rp))
