"""The paper's machine as a Pinocchio closed chain: its URDF of the opened tree + closures read by
the generic loader (:func:`motionbase.pinocchio_model.closed_chain_from_strings`), the tree motion in
closed form from the IK, and the leg forces, the spherical-joint reactions and the wrench carried by
the central leg by constrained inverse dynamics (``M a + h = S^T f + J^T lambda``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ...params import Parameters
from ...pinocchio_model import ClosureError, closed_chain_from_strings, constrained_inverse_dynamics
from ...trajectory import Trajectory
from .kinematics import SingularityError, inverse_kinematics, pose_text
from .urdf import closures_text, urdf_text

__all__ = ["Reactions", "MotionBaseModel", "leg_forces"]


@dataclass(frozen=True)
class Reactions:
    """Per sample: leg forces ``f`` (N, 3); spherical-joint forces on the platform
    ``spherical`` (N, 3, 3) (leg, xyz; world axes); the wrench the base exerts on the
    central leg at ``O``, ``central_force`` and ``central_moment`` (N, 3, world axes)."""

    f: np.ndarray
    spherical: np.ndarray
    central_force: np.ndarray
    central_moment: np.ndarray


class MotionBaseModel:
    """The motion base as a Pinocchio closed chain, built from :class:`Parameters`.

    Holds the model and its workspace (data) so that per-sample calls allocate
    little. ``tree_state(x, dx, ddx)`` gives consistent tree ``(q, v, a)`` in closed
    form from the IK; :meth:`inverse_dynamics` the forces.
    """

    def __init__(self, params: Parameters, baumgarte: tuple[float, float] = (0.0, 0.0)) -> None:
        self.params = params
        self.chain = closed_chain_from_strings(urdf_text(params), closures_text(), baumgarte)
        m = self.chain.model
        m.gravity = pin.Motion(params.gravity_vector, np.zeros(3))
        self.model = m

        def vi(name: str) -> int:
            return m.joints[m.getJointId(name)].idx_v

        self.iv_task = np.array([vi("central_heave"), vi("central_roll"), vi("central_pitch")])
        self.iv_alpha = np.array([vi(f"leg{i}_alpha") for i in (1, 2, 3)])
        self.iv_beta = np.array([vi(f"leg{i}_beta") for i in (1, 2, 3)])
        self.iv_q = np.array([vi(f"leg{i}_actuator") for i in (1, 2, 3)])
        self.central_joint = m.getJointId("central_heave")
        # single-sample path: closed-form tree state + rnea + projection, all preallocated (the
        # compiled model itself on first use, so that numba is imported only by those who call it)
        if m.nq != m.nv:
            raise ClosureError("the motion-base tree must have one coordinate per joint (nq == nv)")
        self._order = np.concatenate([self.iv_task] + [
            [self.iv_alpha[i], self.iv_beta[i], self.iv_q[i]] for i in range(3)]).astype(np.int64)
        self._sample_data = m.createData()
        self._q, self._v, self._a = np.zeros(m.nq), np.zeros(m.nv), np.zeros(m.nv)
        # joint of each closure body, to apply constraint forces as external forces
        self._closure_joints = [(m.frames[a].parentJoint, m.frames[b].parentJoint)
                                for a, b in self.chain.frames]

    def tree_state(self, x: np.ndarray, dx: np.ndarray | None = None, ddx: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tree ``q, v, a`` (N, nq) consistent with the loops, from platform motion (closed form)."""
        k = inverse_kinematics(self.params, x, dx, ddx)
        xs = np.atleast_2d(np.asarray(x, float))
        dxs = np.zeros_like(xs) if dx is None else np.atleast_2d(dx)
        ddxs = np.zeros_like(xs) if ddx is None else np.atleast_2d(ddx)
        out = []
        for task, alpha, beta, q in ((xs, k.alpha, k.beta, k.q), (dxs, k.dalpha, k.dbeta, k.dq),
                                     (ddxs, k.ddalpha, k.ddbeta, k.ddq)):
            z = np.zeros((xs.shape[0], self.model.nv))
            z[:, self.iv_task], z[:, self.iv_alpha] = task, alpha
            z[:, self.iv_beta], z[:, self.iv_q] = beta, q
            out.append(z)
        return out[0], out[1], out[2]

    @functools.cached_property
    def _fast_model(self):
        from . import fast

        return fast.build_model(self.params)

    @functools.cached_property
    def _fast_data(self):
        return self._fast_model.create_data()

    def leg_forces_sample(self, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> np.ndarray:
        """Leg forces (3,) at one sample, for control loops: ``f = J_x^-T N_tree^T rnea(q, v, a)``.

        The tree motion ``(q, v, a)`` comes from the closed-form IK
        (:func:`motionbase.fast.tree_state`), ``pin.rnea`` gives the joint forces of the
        opened tree, and the closed-chain velocity map ``N_tree`` (columns
        ``d(tree)/dx``) removes the loop-closure forces (eq. 34 applied to Pinocchio's
        tree) - no constraint Jacobian or 12 x 12 solve. Buffers are preallocated; the
        returned array is reused by the next call. ``x, dx, ddx``: float64 (3,).
        """
        from . import fast

        if not fast._three(x, dx, ddx):  # the buffers below are ours; only the inputs need a check
            raise fast._shape_error(x=x, dx=dx, ddx=ddx)
        th = self._fast_model.theta
        fast._tree(th, x, dx, ddx, self._q, self._v, self._a, self._order)
        tau = pin.rnea(self.model, self._sample_data, self._q, self._v, self._a)
        d = self._fast_data
        if not abs(fast._project(th, x, tau, self._order, d.J, d._work, d.f)) > 1e-12:
            raise fast.SingularityError(f"task Jacobian is singular at x = {np.asarray(x).tolist()}")
        return d.f

    def task_of(self, q: np.ndarray) -> np.ndarray:
        """``(h, phi, psi)`` from tree configurations (N, nq)."""
        return np.atleast_2d(q)[:, self.iv_task]

    def inverse_dynamics(self, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
                         reactions: bool = False) -> np.ndarray | Reactions:
        """Leg forces (N, 3) along a platform motion: tree RNEA + ``S^T f + J^T lambda``.

        With ``reactions=True`` also the spherical-joint forces and the central-leg wrench.
        """
        Q, V, A = self.tree_state(x, dx, ddx)
        n = Q.shape[0]
        f = np.empty((n, 3))
        sph = np.empty((n, 3, 3))
        cf, cmom = np.empty((n, 3)), np.empty((n, 3))
        for i in range(n):
            res = constrained_inverse_dynamics(self.chain, Q[i], V[i], A[i])
            if not res.relative_residual <= 1e-8:
                raise SingularityError(
                    f"no leg forces balance the motion at sample {i} ({pose_text(np.atleast_2d(x)[i])}; "
                    f"relative residual {res.relative_residual:.2g}): the machine is singular there"
                )
            f[i] = res.f
            if reactions:
                lam = res.lam.reshape(-1, 3)
                sph[i] = -lam  # the force of leg i on the platform is -lambda_i
                cf[i], cmom[i] = self._central_wrench(Q[i], V[i], A[i], res.f, lam)
        if reactions:
            return Reactions(f, sph, cf, cmom)
        return f

    def _central_wrench(self, q, v, a, f, lam):
        m, d = self.model, self.chain.data
        pin.framesForwardKinematics(m, d, q)
        fext = [pin.Force.Zero() for _ in range(m.njoints)]
        for (j1, j2), (a_id, b_id), force in zip(self._closure_joints, self.chain.frames, lam,
                                                 strict=True):
            for j, fid, sgn in ((j1, a_id, 1.0), (j2, b_id, -1.0)):
                oMj = d.oMi[j]
                point = d.oMf[fid].translation
                # world force at point -> spatial force at joint origin, local axes
                wf = pin.Force(sgn * force, np.cross(point - oMj.translation, sgn * force))
                fext[j] = fext[j] + pin.Force(oMj.rotation.T @ wf.linear, oMj.rotation.T @ wf.angular)
        pin.rnea(m, d, q, v, a, fext)
        fj = d.f[self.central_joint]  # base -> central subtree, local axes, about the joint origin
        oMj = d.oMi[self.central_joint]
        force = oMj.rotation @ fj.linear
        return force, oMj.rotation @ fj.angular + np.cross(oMj.translation, force)


def leg_forces(params: Parameters, traj: Trajectory) -> np.ndarray:
    """Leg forces (N, 3) along a trajectory by the Pinocchio route."""
    from .kinematics import require_finite_forces

    return require_finite_forces(MotionBaseModel(params).inverse_dynamics(traj.x, traj.dx, traj.ddx), traj.x)
