"""Analytical derivatives of the closed-chain dynamics in task coordinates, for every machine whose opened
tree has the pose coordinates as joints (both rooms: ``docs/python-api.md``, *Derivatives*).

**The route.** Pinocchio's constrained forward dynamics on the opened tree with its loop closures,
``a = FD(q, v, tau)`` (``pin.constraintDynamics``: ``M a + h = tau + C^T lambda``, ``C a + gamma = 0``),
has analytical partials ``da/dq``, ``da/dv``, ``da/dtau`` (``pin.computeConstraintDynamicsDerivatives``;
Carpentier & Mansard 2018, *Analytical derivatives of rigid body dynamics algorithms*, RSS, extended
to constraints by Pinocchio's ``constrained-dynamics-derivatives``). The pose coordinates are joints
of the tree (rph3: ``central_heave/roll/pitch``; stewart6: ``surge .. yaw``), so ``ddx = P a`` with
``P`` selecting them. Along the machine's motion the tree state is a function of the pose motion:
``q = phi(x)`` on the closure manifold (closed form, the room's IK), ``v = Phi(x) dx`` and
``tau = S^T f`` (``S``: the legs' actuator rows ``chain.actuated_v``). The chain rule gives, exactly,

    ``d ddx/dx  = P (da/dq Phi + da/dv dv/dx)``,
    ``d ddx/ddx = P da/dv Phi``,
    ``d ddx/df  = P da/dtau S^T``.

``Phi`` and ``dv/dx`` come from the loop closures themselves, not from differences: with ``C(q)`` the
closures' velocity Jacobian (world point-velocity differences, 3 rows per closure) split into the pose
columns ``C_t`` and the others ``C_o`` (square: one tree coordinate per closure row besides the pose),
``C(phi(x)) Phi(x) = 0`` and ``P Phi = I`` give ``Phi = [I; -C_o^-1 C_t]``; differentiating
``C(q(x)) v(x, dx) = 0`` along ``x_j`` at fixed ``dx`` gives ``D Phi e_j + C_o (dv_o/dx_j) = 0``, with
``D = d(C v)/dq`` at fixed ``v`` (``pin.getPointVelocityDerivatives``, after
``pin.computeForwardKinematicsDerivatives``), so ``dv/dx = [0; -C_o^-1 D Phi]``. This needs no second
derivative of the IK and no symmetric bilinear form: it holds in tangent coordinates for any joint
(the suggested polarisation of the tree accelerations, ``B(dx, e_j) = (a(dx + e_j) - a(dx - e_j)) / 4``,
is exact too for flat trees, but costs ``2 n`` tree states per sample and needs ``B`` symmetric).
Only the configuration ``q = phi(x)`` is the room's (:attr:`TaskDerivatives.configuration`).

The leg-force derivatives follow from the implicit-function theorem at ``f = leg_forces(x, dx, ddx)``
(``FD(x, dx, f(x, dx, ddx)) = ddx``): ``df/dddx = (d ddx/df)^-1``, ``df/dx = -(d ddx/df)^-1 d ddx/dx``,
``df/ddx = -(d ddx/df)^-1 d ddx/ddx`` (``d ddx/df`` is ``M_x^-1 J_x^T``, square and invertible off
singularities).

**A Pinocchio 4.1 defect, worked around.** ``RigidConstraintModel``'s constructor fills its
``loop_span_indexes`` with ``nv`` zeros before the true indexes, so the ``d/dq`` loop of
``computeConstraintDynamicsDerivatives`` adds the loop term of velocity column 0 ``nv`` more times. The
term is ``J_col.angular() x ...``: harmless when joint 1 is prismatic (the paper's machine:
``central_heave``), wrong by up to 100 % in column 0 when it turns (the Stewart platform's tree starts
with ``leg1_alpha``). Such a tree is differentiated on a copy with one more, decoupled joint in front
(a slider with a 1 kg body, no force, no closure: it changes no other acceleration), whose column is
the one spoiled and is dropped. The tests check every derivative against finite differences of
routes that are not Pinocchio's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

__all__ = ["TaskDerivatives", "SamplePartials", "PRISMATIC", "tree_state_configuration"]

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: joints whose motion subspace has no angular part (Pinocchio's short names)
PRISMATIC = frozenset({"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"})


@dataclass(frozen=True, eq=False)
class SamplePartials:
    """One sample's derivatives (:meth:`TaskDerivatives.sample`), ``n`` pose coordinates, ``m`` legs.

    ``ddx`` (n,) the pose acceleration under the leg forces; ``dacc_dx, dacc_dv`` (n, n) and ``dacc_df``
    (n, m) its partials; ``ddq`` (m,) the legs' accelerations and ``dddq_dx, dddq_dv`` (m, n),
    ``dddq_df`` (m, m) theirs; ``J`` (m, n) the leg Jacobian ``dq/dx`` (the actuator rows of ``Phi``) and
    ``dJdx`` (m, n) ``d(J dx)/dx`` at fixed ``dx`` (so that ``d dq = J d dx + dJdx d x``); ``q`` (m,) the
    actuators' coordinates (the leg lengths of the UPS machines)."""

    ddx: np.ndarray
    dacc_dx: np.ndarray
    dacc_dv: np.ndarray
    dacc_df: np.ndarray
    ddq: np.ndarray
    dddq_dx: np.ndarray
    dddq_dv: np.ndarray
    dddq_df: np.ndarray
    J: np.ndarray
    dJdx: np.ndarray
    q: np.ndarray


def tree_state_configuration(objects, n: int) -> Callable[[np.ndarray], np.ndarray]:
    """``x -> q`` (nq,) through ``objects.tree_state`` (the generic, slower configuration of a room that
    has no compiled one)."""
    zero = np.zeros((1, n))

    def configuration(x: np.ndarray) -> np.ndarray:
        return objects.tree_state(x[None], zero, zero, check=False)[0][0]

    return configuration


def _leading_slider(model: pin.Model) -> pin.Model:
    """``model`` with one more joint in front: a slider along x under the universe carrying a 1 kg body,
    the other joints as they were (ids and velocity indexes shifted by one)."""
    new = pin.Model()
    new.name = model.name
    new.gravity = model.gravity
    s = new.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "derivatives_slider")
    new.appendBodyToJoint(s, pin.Inertia(1.0, np.zeros(3), np.eye(3)), pin.SE3.Identity())
    for j in range(1, model.njoints):
        parent = model.parents[j]
        jid = new.addJoint(parent + 1 if parent > 0 else 0, model.joints[j], model.jointPlacements[j],
                           model.names[j])
        new.appendBodyToJoint(jid, model.inertias[j], pin.SE3.Identity())
    armature = np.zeros(new.nv)
    armature[1:] = model.armature
    new.armature = armature
    return new


class TaskDerivatives:
    """The analytical derivatives of one machine's closed-chain dynamics in its pose coordinates (module
    docstring: the route and the equations). Built once per machine model
    (:meth:`~motionbase.machines.base.MachineModel.forward_dynamics_derivatives` keeps it); holds its own
    Pinocchio data, so it shares no scratch with the ``"pinocchio"`` route. One sample at a time
    (:meth:`sample`), batches in a loop (:meth:`forward`, :meth:`inverse`).

    ``objects``: the machine's :class:`~motionbase.machines.base.PinocchioObjects`; ``configuration(x)
    -> q`` (nq,): the room's closed-form tree configuration at pose ``x`` (n,), on the closure manifold
    (the ``q`` of ``objects.tree_state``, fast)."""

    def __init__(self, objects, configuration: Callable[[np.ndarray], np.ndarray]) -> None:
        from ..errors import InputError

        m0 = objects.model
        if m0.nq != m0.nv or any(m0.joints[j].nv != 1 for j in range(1, m0.njoints)):
            raise InputError("analytical derivatives need a tree of one-coordinate joints (nq == nv)")
        self.configuration = configuration
        self.offset = 0 if m0.joints[1].shortname() in PRISMATIC else 1
        model = m0 if self.offset == 0 else _leading_slider(m0)
        self.model, self.data = model, model.createData()
        o = self.offset
        self.cmodels = pin.StdVec_RigidConstraintModel()
        for c in objects.constraint_models:
            if c.type != pin.ContactType.CONTACT_3D:
                raise InputError("analytical derivatives handle point closures (CONTACT_3D) only")
            j2 = c.joint2_id + o if c.joint2_id > 0 else 0
            self.cmodels.append(pin.RigidConstraintModel(c.type, model, c.joint1_id + o, c.joint1_placement,
                                                         j2, c.joint2_placement, c.reference_frame))
        self.cdatas = pin.StdVec_RigidConstraintData()
        for c in self.cmodels:
            self.cdatas.append(c.createData())
        pin.initConstraintDynamics(model, self.data, self.cmodels, self.cdatas)
        # mu = 0: the KKT system is solved exactly by the contact Cholesky, one pass
        self.settings = pin.ProximalSettings(1e-14, 0.0, 1)
        nq = m0.nq
        task = np.asarray(objects.task_of(np.arange(nq, dtype=float)[None], check=False)[0]).astype(np.int64)
        self.n = task.size
        self.task = task + o
        self.act = np.asarray(objects.chain.actuated_v, np.int64) + o
        self.other = np.setdiff1d(np.arange(o, model.nv), self.task)
        if 3 * len(self.cmodels) != self.other.size:
            raise InputError(f"analytical derivatives need one closure row per tree coordinate besides the "
                             f"pose: {3 * len(self.cmodels)} rows, {self.other.size} coordinates")
        self.points = [(c.joint1_id, c.joint1_placement, c.joint2_id, c.joint2_placement)
                       for c in self.cmodels]

        self._q = np.zeros(model.nq)
        self._tau = np.zeros(model.nv)
        self._zero = np.zeros(model.nv)
        self._rows = np.concatenate([self.task, self.act])
        self._rows_act = np.ix_(self._rows, self.act)
        # Phi = dq_tree/dx and dv_tree/dx, in place: pose rows I and 0, the others filled per sample
        self._Phi = np.zeros((model.nv, self.n))
        self._Phi[self.task] = np.eye(self.n)
        self._dvdx = np.zeros((model.nv, self.n))

    # ----- one sample ----------------------------------------------------------
    def sample(self, x: np.ndarray, dx: np.ndarray, f: np.ndarray) -> SamplePartials:
        """Every derivative at one sample ``x, dx`` (n,) under leg forces ``f`` (m,) (module docstring)."""
        md, d, pts = self.model, self.data, self.points
        q = self._q
        q[self.offset:] = self.configuration(x)
        # C: the closures' velocity Jacobian, world velocity of each first point minus its second's
        pin.computeJointJacobians(md, d, q)
        frame = pin.getFrameJacobian
        C = np.concatenate([frame(md, d, a, pa, LWA)[:3] - frame(md, d, b, pb, LWA)[:3]
                            for a, pa, b, pb in pts])
        task, other = self.task, self.other
        try:
            Co_inv = np.linalg.inv(C[:, other])
        except np.linalg.LinAlgError:
            from ..errors import SingularityError

            raise SingularityError(f"the loop closures are singular at pose "
                                   f"{np.round(x, 6).tolist()}") from None
        Phi, dvdx = self._Phi, self._dvdx
        Phi[other] = -Co_inv @ C[:, task]
        v = Phi @ dx
        # D = d(C v)/dq at fixed v; d/dx_j of C(q(x)) v(x, dx) = 0 gives dv_o/dx = -C_o^-1 D Phi
        pin.computeForwardKinematicsDerivatives(md, d, q, v, self._zero)
        point = pin.getPointVelocityDerivatives
        D = np.concatenate([point(md, d, a, pa, LWA)[0] - point(md, d, b, pb, LWA)[0]
                            for a, pa, b, pb in pts])
        dvdx[other] = -Co_inv @ (D @ Phi)
        tau = self._tau
        tau[self.act] = f
        a = pin.constraintDynamics(md, d, q, v, tau, self.cmodels, self.cdatas, self.settings)
        da_dq, da_dv, da_dtau = pin.computeConstraintDynamicsDerivatives(md, d, self.cmodels, self.cdatas,
                                                                         self.settings)[:3]
        rows, n = self._rows, self.n
        Av = da_dv[rows]
        ax = da_dq[rows] @ Phi + Av @ dvdx
        av = Av @ Phi
        af = da_dtau[self._rows_act]
        acc = a[rows]
        return SamplePartials(acc[:n], ax[:n], av[:n], af[:n], acc[n:], ax[n:], av[n:], af[n:],
                              Phi[self.act], dvdx[self.act], q[self.act])

    # ----- batches ---------------------------------------------------------------
    def forward(self, X: np.ndarray, DX: np.ndarray, F: np.ndarray):
        """``d ddx/dx, d ddx/ddx`` (N, n, n) and ``d ddx/df`` (N, n, m) at samples (N, n), (N, n), (N, m)."""
        N, n, m = X.shape[0], self.n, F.shape[1]
        ax, av, af = np.empty((N, n, n)), np.empty((N, n, n)), np.empty((N, n, m))
        for i in range(N):
            s = self.sample(X[i], DX[i], F[i])
            ax[i], av[i], af[i] = s.dacc_dx, s.dacc_dv, s.dacc_df
        return ax, av, af

    def inverse(self, X: np.ndarray, DX: np.ndarray, F: np.ndarray):
        """``df/dx, df/ddx, df/dddx`` (N, m, n) at samples ``X, DX`` (N, n) whose leg forces are ``F``
        (N, m) (the implicit-function identity, module docstring)."""
        from ..errors import SingularityError

        ax, av, af = self.forward(X, DX, F)
        try:
            inv = np.linalg.inv(af)
        except np.linalg.LinAlgError:
            raise SingularityError("the legs cannot accelerate the platform in every direction (d ddx/df is "
                                   "singular): the machine is singular there") from None
        return -inv @ ax, -inv @ av, inv
