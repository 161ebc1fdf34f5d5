"""The paper's machine as a Pinocchio closed chain: its URDF of the opened tree + closures read by
the generic loader (:func:`motionbase.pinocchio_model.closed_chain_from_strings`), the tree motion in
closed form from the IK, and the leg forces, the spherical-joint reactions and the wrench carried by
the central leg by constrained inverse dynamics (``M a + h = S^T f + J^T lambda``).

The leg forces are refused as on the other routes (``check=True``, the default): NaN or infinite
inputs and transposed batches with :class:`~motionbase.errors.InputError`, poses outside the heave
range or the attitude range and singular ones with :class:`~motionbase.errors.OutsideWorkspaceError`
(:func:`~motionbase.machines.rph3.kinematics.check_forces_workspace`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ...errors import InputError, require_finite
from ...params import Parameters
from ...pinocchio_model import ClosureError, closed_chain_from_strings, constrained_inverse_dynamics
from ...trajectory import Trajectory
from .kinematics import SingularityError, _as_batch, check_forces_workspace, inverse_kinematics, pose_text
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

    def tree_state(self, x: np.ndarray, dx: np.ndarray | None = None, ddx: np.ndarray | None = None,
                   check: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tree ``q, v, a`` (N, nq) consistent with the loops, from platform motion (closed form).

        ``x, dx, ddx`` (N, 3) or (3,); NaN or infinite values and a transposed batch raise
        :class:`~motionbase.errors.InputError` (``check=False`` skips the finiteness test)."""
        xs = _as_batch(x, "x", check=check)
        dxs = _as_batch(dx, "dx", xs, check=check)
        ddxs = _as_batch(ddx, "ddx", xs, check=check)
        k = inverse_kinematics(self.params, xs, dxs, ddxs, check=False)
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

    def leg_forces_sample(self, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
                          out: np.ndarray | None = None, check: bool = True) -> np.ndarray:
        """Leg forces (3,) at one sample, for control loops: ``f = J_x^-T N_tree^T rnea(q, v, a)``.

        The tree motion ``(q, v, a)`` comes from the closed-form IK
        (:func:`motionbase.fast.tree_state`), ``pin.rnea`` gives the joint forces of the
        opened tree, and the closed-chain velocity map ``N_tree`` (columns
        ``d(tree)/dx``) removes the loop-closure forces (eq. 34 applied to Pinocchio's
        tree) - no constraint Jacobian or 12 x 12 solve. Buffers are preallocated; the
        result is a fresh array, or ``out`` (3,) when given. ``x, dx, ddx``: float64 (3,).

        ``check=True`` (in the compiled kernels): NaN or infinite inputs raise
        :class:`~motionbase.errors.InputError` naming them, a pose outside the heave range or
        the attitude range, or singular, :class:`~motionbase.errors.OutsideWorkspaceError`.
        """
        from . import fast

        if not fast._three(x, dx, ddx):  # the buffers below are ours; only the inputs need a check
            raise fast._shape_error(x=x, dx=dx, ddx=ddx)
        if out is None:
            out = np.empty(3)
        elif getattr(out, "shape", None) != fast._S3:
            raise fast._shape_error(out=out)
        fm = self._fast_model
        th = fm.theta
        d = self._fast_data
        if check:
            status = fast._tree_checked(th, x, dx, ddx, self._q, self._v, self._a, self._order)
            if status:
                fast._refuse(fm, status, fast._XDD(x, dx, ddx), x)
            tau = pin.rnea(self.model, self._sample_data, self._q, self._v, self._a)
            status = fast._project_checked(fm._thc, x, tau, self._order, d.J, d._work, out)
            if status:
                fast._refuse(fm, status, (("x", x, None), ("tau", tau, None)), x)
            return out
        fast._tree(th, x, dx, ddx, self._q, self._v, self._a, self._order)
        tau = pin.rnea(self.model, self._sample_data, self._q, self._v, self._a)
        if not abs(fast._project(th, x, tau, self._order, d.J, d._work, out)) > 1e-12:
            raise fast.SingularityError(f"task Jacobian is singular at x = {np.asarray(x).tolist()}")
        return out

    def task_of(self, q: np.ndarray, check: bool = True) -> np.ndarray:
        """``(h, phi, psi)`` from tree configurations (N, nq) (NaN or infinite:
        :class:`~motionbase.errors.InputError`, unless ``check=False``)."""
        q = np.atleast_2d(require_finite("q", q) if check else q)
        if q.ndim != 2 or q.shape[1] != self.model.nq:
            raise InputError(f"q: expected tree configurations (N, {self.model.nq}), got {np.shape(q)}")
        return q[:, self.iv_task]

    def inverse_dynamics(self, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
                         reactions: bool = False, check: bool = True) -> np.ndarray | Reactions:
        """Leg forces (N, 3) along a platform motion: tree RNEA + ``S^T f + J^T lambda``.

        With ``reactions=True`` also the spherical-joint forces and the central-leg wrench.
        ``x, dx, ddx`` (N, 3) (a ``(3, 3)`` array is three samples). ``check=True``: NaN or
        infinite values and a transposed ``(3, N)`` batch raise :class:`~motionbase.errors.InputError`,
        a pose outside the heave range or the attitude range, or singular,
        :class:`~motionbase.errors.OutsideWorkspaceError` naming the sample, before any solve.
        """
        xs = _as_batch(x, "x", check=check)
        if check:
            check_forces_workspace(self.params, xs, check=False)
        Q, V, A = self.tree_state(xs, dx, ddx, check=check)
        n = Q.shape[0]
        f = np.empty((n, 3))
        sph = np.empty((n, 3, 3))
        cf, cmom = np.empty((n, 3)), np.empty((n, 3))
        for i in range(n):
            res = constrained_inverse_dynamics(self.chain, Q[i], V[i], A[i])
            if not res.relative_residual <= 1e-8:
                raise SingularityError(
                    f"no leg forces balance the motion at sample {i} ({pose_text(xs[i])}; "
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


def leg_forces(params: Parameters, traj: Trajectory, check: bool = True) -> np.ndarray:
    """Leg forces (N, 3) along a trajectory by the Pinocchio route (refused as
    :meth:`MotionBaseModel.inverse_dynamics` refuses them, unless ``check=False``)."""
    from .kinematics import require_finite_forces

    f = MotionBaseModel(params).inverse_dynamics(traj.x, traj.dx, traj.ddx, check=check)
    return require_finite_forces(f, traj.x)
