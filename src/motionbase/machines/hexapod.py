"""What the two six-axis rooms' machine-model adapters share (the Stewart platform, the rotary hexapod): both
answer the machine model's questions on batches ``(N, 6)`` of the same pose coordinates (surge .. yaw) and
open their closed chain into a tree whose first six joints are those coordinates (``urdf.closed_chain``).

:class:`HexapodRoom` holds the answers that do not depend on the legs: forward dynamics sample by sample,
the mass matrix as the linear part of the leg forces, the tree's state and its task coordinates and the
Pinocchio objects (the analytical derivatives the machine model builds from :meth:`tree_configuration`
and :meth:`tree_partials`). A room gives its parameters (``params``), its compiled
model (``_fast``: the compiled model and its scratch), its closed chain (``_chain``), its ``urdf`` module,
:meth:`forward_dynamics_one`, :meth:`tree_configuration`, :meth:`tree_partials` and
:meth:`_leg_forces_batch`, the leg forces of a batch by its own route (the one the mass matrix is the
linear part of)."""

from __future__ import annotations

import importlib

import numpy as np

from .base import PinocchioObjects

__all__ = ["HexapodRoom", "POSE_JOINTS", "certify_region", "affine_force_map"]

#: the opened tree's first six joints, the pose coordinates
POSE_JOINTS = ("surge", "sway", "heave", "roll", "pitch", "yaw")


#: the octahedron cuts a six-axis region is certified with (``corner``: 6 leaves the box whole)
_CORNERS = (6.0, 4.0, 3.0, 2.5, 2.0, 1.75, 1.5, 1.25, 1.0)


def certify_region(x0: np.ndarray, excursions: dict, share: float, n: int, feasible):
    """The six-axis machine's plan region (:func:`.region.largest_region`): the box ``share`` of each axis'
    ``excursions`` (a room's :func:`workspace.excursions`, by pose coordinate) about ``x0``, the largest
    candidate whose points pass ``feasible`` on an ``n^6`` grid, 8192 Sobol' points and the points on its
    surface and on a shell inside it (:func:`.region.surface_points`)."""
    from .region import largest_region, surface_points, unit_points

    lo0 = (np.array([excursions[a]["excursion"][0] for a in POSE_JOINTS]) - x0) * share
    hi0 = (np.array([excursions[a]["excursion"][1] for a in POSE_JOINTS]) - x0) * share
    u = np.concatenate([unit_points(6, n, 8192), surface_points(lo0, hi0, _CORNERS)])
    return largest_region(x0, lo0, hi0, u, feasible, np.linspace(1.0, 0.2, 9), _CORNERS)


def affine_force_map(fast, model):
    """``force_map(x, v) -> (f0, A)``: the actuator forces ``f0 + A ddx`` at pose ``x`` and rate ``v``, from
    the room's compiled ``fast.leg_forces_sample`` at ``ddx = 0`` and at each unit acceleration (the forces
    are affine in the acceleration)."""
    work, z, eye = np.zeros(fast.WORK_SIZE), np.zeros(6), np.eye(6)

    def force_map(x, v):
        f0, Af = np.empty(6), np.empty((6, 6))
        fast.leg_forces_sample(model, x, v, z, work, f0, check=False)   # the planner's own poses
        for j in range(6):
            fast.leg_forces_sample(model, x, v, eye[j], work, Af[:, j], check=False)
            Af[:, j] -= f0
        return f0, Af

    return force_map


class HexapodRoom:
    """The six-axis rooms' shared answers (module docstring)."""

    ALIASES: dict[str, str] = {}
    #: the room's package (``motionbase.machines.<room>``): its ``urdf`` module's ``tree_state``
    PACKAGE: str = ""

    def __init__(self, params) -> None:
        self.params = params

    def _leg_forces_batch(self, X, DX, DDX):   # pragma: no cover - each room's own
        raise NotImplementedError

    def forward_dynamics(self, X, DX, F):
        out = np.empty_like(X)
        for i in range(X.shape[0]):
            out[i] = self.forward_dynamics_one(X[i], DX[i], F[i])
        return out

    def mass_matrix(self, X):
        """``J^T (f(x, 0, e_j) - f(x, 0, 0))`` for each pose coordinate ``j``: the leg forces' linear part
        in the task acceleration, mapped to task forces."""
        n = X.shape[0]
        XX = np.tile(X, (7, 1))
        DDX = np.zeros_like(XX)
        for j in range(6):
            DDX[(j + 1) * n:(j + 2) * n, j] = 1.0
        F = self._leg_forces_batch(XX, np.zeros_like(XX), DDX).reshape(7, n, 6)
        A = np.moveaxis(F[1:] - F[0], 0, -1)                     # (N, 6 legs, 6 pose coordinates)
        jacobian_batch = importlib.import_module(f"{self.PACKAGE}.kinematics").jacobian_batch
        return np.swapaxes(jacobian_batch(self.params, X, check=False), 1, 2) @ A

    def _tree_state(self, x, dx=None, ddx=None, check: bool = True):
        from ..errors import as_samples

        tree_state = importlib.import_module(f"{self.PACKAGE}.urdf").tree_state
        X = as_samples("x", x, 6, POSE_JOINTS, check=check)
        n = X.shape[0]
        DX = np.zeros_like(X) if dx is None else as_samples("dx", dx, 6, POSE_JOINTS, rows=n, check=check)
        DDX = np.zeros_like(X) if ddx is None else as_samples("ddx", ddx, 6, POSE_JOINTS, rows=n, check=check)
        nq = self._chain.model.nq
        out = [np.empty((n, nq)) for _ in range(3)]
        for i in range(n):
            out[0][i], out[1][i], out[2][i] = tree_state(self._chain, self.params, X[i], DX[i], DDX[i],
                                                         check=False)
        return tuple(out)

    def _task_of(self, q, check: bool = True):
        from ..errors import InputError, require_finite

        m = self._chain.model
        q = np.atleast_2d(require_finite("q", q) if check else q)
        if q.ndim != 2 or q.shape[1] != m.nq:
            raise InputError(f"q: expected tree configurations (N, {m.nq}), got {np.shape(q)}")
        idx = [m.joints[m.getJointId(name)].idx_q for name in POSE_JOINTS]
        return q[:, idx]

    def pinocchio(self) -> PinocchioObjects:
        ch = self._chain
        return PinocchioObjects(model=ch.model, data=ch.data, constraint_models=ch.constraint_models,
                                constraint_datas=ch.constraint_datas, chain=ch, tree_state=self._tree_state,
                                task_of=self._task_of, room=None)
