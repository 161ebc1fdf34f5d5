"""Analytical derivatives of the closed-chain dynamics in task coordinates, for every machine whose opened
tree has the pose coordinates as joints (the three rooms: ``docs/python-api.md``, *Derivatives*).

**The route.** Pinocchio's constrained forward dynamics on the opened tree with its loop closures,
``a = FD(q, v, tau)`` (``pin.constraintDynamics``: ``M a + h = tau + C^T lambda``, ``C a + gamma = 0``),
has analytical partials ``da/dq``, ``da/dv``, ``da/dtau`` (``pin.computeConstraintDynamicsDerivatives``;
Carpentier & Mansard 2018, *Analytical derivatives of rigid body dynamics algorithms*, RSS, extended
to constraints by Pinocchio's ``constrained-dynamics-derivatives``). The pose coordinates are joints
of the tree (rph3: ``central_heave/roll/pitch``; stewart6 and rotary6: ``surge .. yaw``), so
``ddx = P a`` with ``P`` selecting them. Along the machine's motion the tree state is a function of the
pose motion: ``q = phi(x)`` on the closure manifold (closed form, the room's IK), ``v = Phi(x) dx`` and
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
derivative of the IK and no symmetric bilinear form: it holds in tangent coordinates for any joint.
Only the configuration ``q = phi(x)`` is the room's (:attr:`TaskDerivatives.configuration`).

**The compiled route to ``Phi`` and ``dv/dx``.** A room whose tree state is compiled gives them
itself (:attr:`TaskDerivatives.partials`, the rooms' ``tree_partials``), with no Pinocchio kinematics
call: on a tree of one-coordinate joints (``nq == nv``, ``v = dq/dt``) the tree rates ``v(x, w) = Phi(x)
w`` are linear in the pose rates ``w`` and the tree accelerations at ``ddx = 0``, ``a(x, w, 0) = B_x(w,
w)``, quadratic, with ``B_x(u, w) = sum_jk d^2 phi/dx_j dx_k u_j w_k`` symmetric. So from the ``2 n``
tree states at ``w = dx +- s e_j`` (polarisation, exact: no truncation, only rounding; ``s = max(1,
|dx|_inf)`` keeps that at the level of ``eps``),

    ``Phi e_j = (v(dx + s e_j) - v(dx - s e_j)) / (2 s)``,
    ``dv/dx e_j = B_x(dx, e_j) = (a(dx + s e_j) - a(dx - s e_j)) / (4 s)``

(``d(Phi dx)/dx_j = (dPhi/dx_j) dx = B_x(e_j, dx)``). The closures' route above stays for the rooms
without one, and the tests check both against finite differences of routes that are not Pinocchio's.

The leg-force derivatives follow from the implicit-function theorem at ``f = leg_forces(x, dx, ddx)``
(``FD(x, dx, f(x, dx, ddx)) = ddx``): ``df/dddx = (d ddx/df)^-1``, ``df/dx = -(d ddx/df)^-1 d ddx/dx``,
``df/ddx = -(d ddx/df)^-1 d ddx/ddx`` (``d ddx/df`` is ``M_x^-1 J_x^T``, square and invertible off
singularities).

**A Pinocchio 4.1 defect, worked around.** ``RigidConstraintModel``'s constructor fills its
``loop_span_indexes`` with ``nv`` zeros before the true indexes, so the ``d/dq`` loop of
``computeConstraintDynamicsDerivatives`` adds the loop term of velocity column 0 ``nv`` more times. The
term is ``J_col.angular() x ...``: harmless when joint 1 is prismatic (the paper's machine:
``central_heave``), wrong by up to 100 % in column 0 when it turns (the Stewart platform's tree starts
with ``leg1_alpha``, the rotary hexapod's with ``crank1``). Such a tree is differentiated on a copy with
one more, decoupled joint in front (a slider with a 1 kg body, no force, no closure: it changes no other
acceleration), whose column is the one spoiled and is dropped. The tests check every derivative
against finite differences of routes that are not Pinocchio's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba as nb
import numpy as np
import pinocchio as pin

from ..jit import JIT as _JIT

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


# ---------------------------------------------------------------------------
# compiled glue: the closures' solve and the chain rule (small matrices: numpy's per-call cost
# would dominate)
# ---------------------------------------------------------------------------
@nb.njit(**_JIT)
def _closure_rates(C, task, other, dx, Phi, v, lu, piv):
    """``Phi[other] = -C_o^-1 C_t`` and ``v = Phi dx``; leaves the LU factors of ``C_o = C[:, other]``
    (partial pivoting) in ``lu, piv`` for :func:`_closure_dvdx`. Returns ``False`` when ``C_o`` is
    singular (a zero or non-finite pivot)."""
    nc, n = other.shape[0], task.shape[0]
    for i in range(nc):
        for j in range(nc):
            lu[i, j] = C[i, other[j]]
    for k in range(nc):
        p, big = k, abs(lu[k, k])
        for i in range(k + 1, nc):
            if abs(lu[i, k]) > big:
                p, big = i, abs(lu[i, k])
        if not (big > 0.0 and big < np.inf):
            return False
        piv[k] = p
        if p != k:
            for j in range(nc):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
        for i in range(k + 1, nc):
            c = lu[i, k] / lu[k, k]
            lu[i, k] = c
            for j in range(k + 1, nc):
                lu[i, j] -= c * lu[k, j]
    rhs = np.empty(nc)
    for j in range(n):
        for i in range(nc):
            rhs[i] = -C[i, task[j]]
        _lu_solve(lu, piv, rhs)
        for i in range(nc):
            Phi[other[i], j] = rhs[i]
    for i in range(Phi.shape[0]):
        s = 0.0
        for j in range(n):
            s += Phi[i, j] * dx[j]
        v[i] = s
    return True


@nb.njit(**_JIT)
def _lu_solve(lu, piv, b):
    """``b <- C_o^-1 b`` in place from :func:`_closure_rates`' factors."""
    nc = b.shape[0]
    for k in range(nc):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(nc):
        s = b[i]
        for j in range(i):
            s -= lu[i, j] * b[j]
        b[i] = s
    for i in range(nc - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, nc):
            s -= lu[i, j] * b[j]
        b[i] = s / lu[i, i]


@nb.njit(**_JIT)
def _closure_dvdx(D, Phi, other, lu, piv, dvdx):
    """``dvdx[other] = -C_o^-1 D Phi`` (``D = d(C v)/dq`` at fixed ``v``) from the factors of
    :func:`_closure_rates`."""
    nc, nv, n = other.shape[0], Phi.shape[0], Phi.shape[1]
    rhs = np.empty(nc)
    for j in range(n):
        for i in range(nc):
            s = 0.0
            for k in range(nv):
                s -= D[i, k] * Phi[k, j]
            rhs[i] = s
        _lu_solve(lu, piv, rhs)
        for i in range(nc):
            dvdx[other[i], j] = rhs[i]


@nb.njit(**_JIT)
def _rows_of(rows, a, da_dq, da_dv, da_dtau, Phi, dvdx, act):
    """Rows ``rows`` of ``a``, ``da/dq Phi + da/dv dv/dx``, ``da/dv Phi`` and ``da/dtau S^T`` (fresh)."""
    r, n, m, nv = rows.shape[0], Phi.shape[1], act.shape[0], Phi.shape[0]
    acc, ax, av, af = np.empty(r), np.empty((r, n)), np.empty((r, n)), np.empty((r, m))
    for ii in range(r):
        i = rows[ii]
        acc[ii] = a[i]
        for j in range(n):
            sx, sv = 0.0, 0.0
            for k in range(nv):
                sx += da_dq[i, k] * Phi[k, j] + da_dv[i, k] * dvdx[k, j]
                sv += da_dv[i, k] * Phi[k, j]
            ax[ii, j], av[ii, j] = sx, sv
        for j in range(m):
            af[ii, j] = da_dtau[i, act[j]]
    return acc, ax, av, af


@nb.njit(**_JIT)
def _chain_rule(a, da_dq, da_dv, da_dtau, Phi, dvdx, q, task, act):
    """:class:`SamplePartials`' fields (fresh arrays) from the tree's constrained accelerations ``a`` and
    their partials, ``Phi`` and ``dv/dx``: the pose rows ``task`` and the legs' rows ``act``."""
    acc, ax, av, af = _rows_of(task, a, da_dq, da_dv, da_dtau, Phi, dvdx, act)
    ddq, qx, qv, qf = _rows_of(act, a, da_dq, da_dv, da_dtau, Phi, dvdx, act)
    m, n = act.shape[0], Phi.shape[1]
    J, dJdx, qa = np.empty((m, n)), np.empty((m, n)), np.empty(m)
    for ii in range(m):
        i = act[ii]
        qa[ii] = q[i]
        for j in range(n):
            J[ii, j], dJdx[ii, j] = Phi[i, j], dvdx[i, j]
    return acc, ax, av, af, ddq, qx, qv, qf, J, dJdx, qa


class TaskDerivatives:
    """The analytical derivatives of one machine's closed-chain dynamics in its pose coordinates (module
    docstring: the route and the equations). Built once per machine model
    (:meth:`~motionbase.machines.base.MachineModel.forward_dynamics_derivatives` keeps it); holds its own
    Pinocchio data and scratch, so it shares none with the ``"pinocchio"`` route (use one per thread).
    One sample at a time (:meth:`sample`), batches in a loop (:meth:`forward`, :meth:`inverse`).

    ``objects``: the machine's :class:`~motionbase.machines.base.PinocchioObjects`; ``configuration(x)
    -> q`` (nq,): the room's closed-form tree configuration at pose ``x`` (n,), on the closure manifold
    (the ``q`` of ``objects.tree_state``, fast); ``partials``: optionally the room's compiled
    ``partials(x, dx, q, v, Phi, dvdx) -> ok``, which writes the tree's coordinates ``q`` (nq,), rates
    ``v`` (nv,), ``Phi = dq_tree/dx`` and ``dv_tree/dx`` (nv, n) at pose ``x`` moving at ``dx`` into the
    arrays it is given and returns whether they are finite (module docstring, *the compiled route*);
    without it ``Phi`` and ``dv/dx`` come from the closures' Jacobians."""

    def __init__(self, objects, configuration: Callable[[np.ndarray], np.ndarray],
                 partials: Callable | None = None) -> None:
        from ..errors import InputError

        m0 = objects.model
        if m0.nq != m0.nv or any(m0.joints[j].nv != 1 for j in range(1, m0.njoints)):
            raise InputError("analytical derivatives need a tree of one-coordinate joints (nq == nv)")
        self.configuration = configuration
        self.partials = partials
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
        self.other = np.setdiff1d(np.arange(o, model.nv), self.task).astype(np.int64)
        if 3 * len(self.cmodels) != self.other.size:
            raise InputError(f"analytical derivatives need one closure row per tree coordinate besides the "
                             f"pose: {3 * len(self.cmodels)} rows, {self.other.size} coordinates")
        self.points = [(c.joint1_id, c.joint1_placement, c.joint2_id, c.joint2_placement)
                       for c in self.cmodels]

        nv, nc = model.nv, self.other.size
        self._q, self._v = np.zeros(model.nq), np.zeros(nv)
        self._tau = np.zeros(nv)
        self._zero = np.zeros(nv)
        # Phi = dq_tree/dx and dv_tree/dx: pose rows I and 0, the others filled per sample (the slider's
        # row stays 0)
        self._Phi = np.zeros((nv, self.n))
        self._Phi[self.task] = np.eye(self.n)
        self._dvdx = np.zeros((nv, self.n))
        # the room's tree in these buffers (past the slider), for `partials`
        self._tree = (self._q[o:], self._v[o:], self._Phi[o:], self._dvdx[o:])
        self._lu, self._piv = np.zeros((nc, nc)), np.zeros(nc, np.int64)

    # ----- one sample ----------------------------------------------------------
    def _closures(self, x: np.ndarray, dx: np.ndarray) -> None:
        """``q``, ``Phi``, ``v = Phi dx`` and ``dv/dx`` into the buffers by the closures' Jacobians (module
        docstring): ``C`` the world velocity of each closure's first point minus its second's."""
        md, d, pts = self.model, self.data, self.points
        q = self._q
        q[self.offset:] = self.configuration(x)
        pin.computeJointJacobians(md, d, q)
        frame = pin.getFrameJacobian
        C = np.concatenate([frame(md, d, a, pa, LWA)[:3] - frame(md, d, b, pb, LWA)[:3]
                            for a, pa, b, pb in pts])
        if not _closure_rates(C, self.task, self.other, dx, self._Phi, self._v, self._lu, self._piv):
            from ..errors import SingularityError

            raise SingularityError(f"the loop closures are singular at pose "
                                   f"{np.round(x, 6).tolist()}") from None
        # D = d(C v)/dq at fixed v; d/dx_j of C(q(x)) v(x, dx) = 0 gives dv_o/dx = -C_o^-1 D Phi
        pin.computeForwardKinematicsDerivatives(md, d, q, self._v, self._zero)
        point = pin.getPointVelocityDerivatives
        D = np.concatenate([point(md, d, a, pa, LWA)[0] - point(md, d, b, pb, LWA)[0]
                            for a, pa, b, pb in pts])
        _closure_dvdx(D, self._Phi, self.other, self._lu, self._piv, self._dvdx)

    def sample(self, x: np.ndarray, dx: np.ndarray, f: np.ndarray) -> SamplePartials:
        """Every derivative at one sample ``x, dx`` (n,) under leg forces ``f`` (m,) (module docstring).
        The arrays are fresh."""
        x, dx = np.asarray(x, np.float64), np.asarray(dx, np.float64)
        if self.partials is None:
            self._closures(x, dx)
        elif not self.partials(x, dx, *self._tree):
            from ..errors import SingularityError

            raise SingularityError(f"the tree state is singular at pose {np.round(x, 6).tolist()}")
        md, d = self.model, self.data
        tau = self._tau
        tau[self.act] = f
        a = pin.constraintDynamics(md, d, self._q, self._v, tau, self.cmodels, self.cdatas, self.settings)
        da = pin.computeConstraintDynamicsDerivatives(md, d, self.cmodels, self.cdatas, self.settings)
        return SamplePartials(*_chain_rule(a, da[0], da[1], da[2], self._Phi, self._dvdx, self._q, self.task,
                                           self.act))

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
