"""Closed-chain dynamics in Pinocchio 4.1: URDF of the opened tree + loop closures.

Generic part (any URDF + closure file): :func:`load_closed_chain`, loop residual
and Jacobian, Gauss-Newton assembly, velocity/acceleration projection,
constrained inverse dynamics (tree RNEA + ``S^T f + J^T lambda``) and
constrained forward dynamics (``pin.constraintDynamics`` with Baumgarte
stabilisation). Generic over the mechanism: the machines' rooms build on it
(the paper's machine's :class:`~motionbase.machines.rph3.closed_chain.MotionBaseModel`,
the Stewart platform's :mod:`motionbase.machines.stewart6.urdf`); ``MotionBaseModel`` is importable
from the package, ``from motionbase import MotionBaseModel`` (this generic loader imports no
machine, so it cannot lend the name: it would close an import circle).

Constraint convention: closure ``k`` glues point ``frame1`` to point ``frame2``;
``J = J_1 - J_2`` (linear rows, world axes) and ``lambda_k`` is the force applied
to ``frame1``'s body in world axes (``-lambda_k`` acts on ``frame2``'s body), so
``M a + h = S^T f + J^T lambda``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

__all__ = [
    "ClosedChain",
    "ClosureError",
    "load_closed_chain",
    "closed_chain_from_strings",
    "closed_chain_from_mjcf",
    "single_root",
    "loop_residual",
    "loop_jacobian",
    "loop_drift",
    "assemble",
    "project_velocity",
    "project_acceleration",
    "constrained_inverse_dynamics",
    "constrained_forward_dynamics",
    "simulate",
]

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ClosureError(ValueError):
    """A closure file is invalid or an assembly / projection failed."""


@dataclass
class ClosedChain:
    """A Pinocchio tree model with its loop closures (3D point constraints) and actuators.

    ``frames`` holds ``(frame1_id, frame2_id)`` per closure; ``actuated_v`` the
    velocity indices of the actuated joints; ``constraint_models`` the
    ``pin.RigidConstraintModel`` list used by ``pin.constraintDynamics``.
    """

    model: pin.Model
    names: list[str]
    frames: list[tuple[int, int]]
    actuated_joints: list[str]
    actuated_v: np.ndarray
    constraint_models: list
    data: pin.Data = field(init=False)
    constraint_datas: list = field(init=False)

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        self.constraint_datas = [cm.createData() for cm in self.constraint_models]
        pin.initConstraintDynamics(self.model, self.data, self.constraint_models, self.constraint_datas)
        self.passive_v = np.setdiff1d(np.arange(self.model.nv), self.actuated_v)
        self.selection = np.zeros((len(self.actuated_v), self.model.nv))
        self.selection[np.arange(len(self.actuated_v)), self.actuated_v] = 1.0

    @property
    def n_constraints(self) -> int:
        return 3 * len(self.frames)


def _chain(model, pairs: list[tuple[str, int, int]], actuated: list[str], baumgarte: tuple[float, float],
           source: str) -> ClosedChain:
    """The :class:`ClosedChain` of ``model`` with a point closure per ``(name, frame1_id, frame2_id)``
    and ``actuated`` joints by name (``source`` names the file kind in errors)."""
    frames, names, cms = [], [], []
    for name, i1, i2 in pairs:
        f1, f2 = model.frames[i1], model.frames[i2]
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, f1.parentJoint, f1.placement,
                                      f2.parentJoint, f2.placement, pin.ReferenceFrame.LOCAL)
        cm.name = name
        cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(*map(float, baumgarte)))
        frames.append((i1, i2))
        names.append(name)
        cms.append(cm)
    idx = []
    for name in actuated:
        if not model.existJointName(name):
            raise ClosureError(f"actuated joint {name!r} is not in the {source}")
        j = model.joints[model.getJointId(name)]
        idx.extend(range(j.idx_v, j.idx_v + j.nv))
    return ClosedChain(model, names, frames, list(actuated), np.array(idx, dtype=int), cms)


def closed_chain_from_strings(urdf: str, closures: str, baumgarte: tuple[float, float] = (0.0, 0.0)
                              ) -> ClosedChain:
    """Build a :class:`ClosedChain` from URDF text and closure-file (TOML) text."""
    model = pin.buildModelFromXML(urdf)
    try:
        spec = tomllib.loads(closures)
    except tomllib.TOMLDecodeError as exc:
        raise ClosureError(f"closure file is not valid TOML ({exc})") from None
    pairs = []
    for k, c in enumerate(spec.get("closure", [])):
        for key in ("name", "type", "frame1", "frame2"):
            if key not in c:
                raise ClosureError(f"closure {k + 1}: missing key {key!r}")
        if c["type"] != "point3d":
            raise ClosureError(f"closure {c['name']}: unsupported type {c['type']!r} (only point3d)")
        ids = []
        for key in ("frame1", "frame2"):
            if not model.existFrame(c[key]):
                raise ClosureError(f"closure {c['name']}: no frame {c[key]!r} in the URDF")
            ids.append(model.getFrameId(c[key]))
        pairs.append((c["name"], ids[0], ids[1]))
    if not pairs:
        raise ClosureError("closure file lists no [[closure]]")
    return _chain(model, pairs, spec.get("actuated", {}).get("joints", []), baumgarte, "URDF")


def single_root(mjcf: str) -> str:
    """``mjcf`` with everything under ``<worldbody>`` wrapped in one fixed root body ``mjcf_root``
    (Pinocchio's MJCF reader parses only the first body under ``<worldbody>``); a fixed body changes
    nothing for MuJoCo."""
    a = mjcf.index("<worldbody>") + len("<worldbody>")
    b = mjcf.index("</worldbody>")
    root = ('\n    <body name="mjcf_root">'
            '\n      <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-9 1e-9 1e-9"/>'
            + mjcf[a:b] + "    </body>\n  ")
    return mjcf[:a] + root + mjcf[b:]


def closed_chain_from_mjcf(mjcf: str, actuated: list[str], baumgarte: tuple[float, float] = (0.0, 0.0)
                           ) -> ClosedChain:
    """Build a :class:`ClosedChain` with Pinocchio's own MJCF reader: the model and the point
    constraints of the file's ``<equality><connect site1=... site2=...>`` from
    ``pin.buildModelAndConstraintsFromMJCF`` (one root body under ``<worldbody>``: see
    :func:`single_root`), each constraint's two anchors as frames (the sites'), ``actuated`` joints
    by name. The same chain as the URDF + closure-file route (:func:`closed_chain_from_strings`),
    from one file that MuJoCo reads too."""
    import os
    import tempfile
    import xml.etree.ElementTree as ET

    try:
        world = ET.fromstring(mjcf).find("worldbody")
    except ET.ParseError as exc:
        raise ClosureError(f"the MJCF is not valid XML ({exc})") from None
    if world is None or len(world.findall("body")) != 1:
        raise ClosureError("Pinocchio reads the first body under <worldbody> only: wrap the machine in one "
                           "root body (motionbase.pinocchio_model.single_root)")
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "model.xml")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(mjcf)
        try:
            model, points, _ = pin.buildModelAndConstraintsFromMJCF(path)
        except Exception as exc:  # Pinocchio raises plain ValueError/RuntimeError for a bad file
            raise ClosureError(f"Pinocchio cannot read this MJCF: {exc}") from None
    if len(points) == 0:
        raise ClosureError("the MJCF has no <equality><connect> (no closed loop)")
    if any(not (0 <= j < model.njoints) for c in points for j in (c.joint1_id, c.joint2_id)):
        raise ClosureError("the MJCF's connect equalities name bodies Pinocchio did not read (it reads "
                           "the first body under <worldbody> only): wrap them in one root body "
                           "(motionbase.pinocchio_model.single_root)")
    pairs = []
    for k, c in enumerate(points):
        ids = []
        for j, M in ((c.joint1_id, c.joint1_placement), (c.joint2_id, c.joint2_placement)):
            found = sorted((fr.type != pin.FrameType.OP_FRAME, i) for i, fr in enumerate(model.frames)
                           if fr.parentJoint == j and np.allclose(fr.placement.translation, M.translation,
                                                                  atol=1e-12))   # a site's frame first
            found = [i for _, i in found]
            ids.append(found[0] if found else model.addFrame(
                pin.Frame(f"connect{k + 1}_{len(ids) + 1}", j, M, pin.FrameType.OP_FRAME)))
        pairs.append((f"{model.frames[ids[0]].name}-{model.frames[ids[1]].name}", ids[0], ids[1]))
    return _chain(model, pairs, actuated, baumgarte, "MJCF")


def load_closed_chain(urdf: str | Path, closures: str | Path,
                      baumgarte: tuple[float, float] = (0.0, 0.0)) -> ClosedChain:
    """Load a URDF and its closure sidecar (``[[closure]]`` tables and ``[actuated] joints``).

    Works for any mechanism whose loops are cut at spherical joints (``point3d``).
    ``baumgarte = (Kp, Kd)`` sets the stabilisation gains of every closure.
    """
    return closed_chain_from_strings(Path(urdf).read_text(encoding="utf-8"),
                                     Path(closures).read_text(encoding="utf-8"), baumgarte)


def loop_residual(chain: ClosedChain, q: np.ndarray) -> np.ndarray:
    """Stacked position errors ``p(frame1) - p(frame2)`` in world axes (3 per closure)."""
    m, d = chain.model, chain.data
    pin.framesForwardKinematics(m, d, q)
    return np.concatenate([d.oMf[a].translation - d.oMf[b].translation for a, b in chain.frames])


def loop_jacobian(chain: ClosedChain, q: np.ndarray, computed: bool = False) -> np.ndarray:
    """``J = J_1 - J_2`` (3 per closure x nv): linear frame Jacobians in world axes."""
    m, d = chain.model, chain.data
    if not computed:
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
    return np.vstack([pin.getFrameJacobian(m, d, a, LWA)[:3] - pin.getFrameJacobian(m, d, b, LWA)[:3]
                      for a, b in chain.frames])


def loop_drift(chain: ClosedChain, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``gamma = dJ v``: the relative classical acceleration of the closure points at ``a = 0``."""
    m, d = chain.model, chain.data
    pin.forwardKinematics(m, d, q, v, np.zeros(m.nv))
    pin.updateFramePlacements(m, d)
    return np.concatenate([pin.getFrameClassicalAcceleration(m, d, a, LWA).linear
                           - pin.getFrameClassicalAcceleration(m, d, b, LWA).linear
                           for a, b in chain.frames])


def _passive_solve(chain: ClosedChain, J: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    sol, *_ = np.linalg.lstsq(J[:, chain.passive_v], rhs, rcond=None)
    return sol


def assemble(chain: ClosedChain, q: np.ndarray, tol: float = 1e-12, max_iter: int = 50,
             fix_actuated: bool = True) -> np.ndarray:
    """Project ``q`` onto the loop manifold by Gauss-Newton with ``pin.integrate``.

    With ``fix_actuated`` the actuated joints keep their values (forward
    kinematics); otherwise all joints move (minimum-norm steps). Raises
    :class:`ClosureError` if the residual does not fall below ``tol``.
    """
    q = np.array(q, dtype=float)
    for _ in range(max_iter):
        r = loop_residual(chain, q)
        if np.linalg.norm(r) < tol:
            return q
        J = loop_jacobian(chain, q)
        dv = np.zeros(chain.model.nv)
        if fix_actuated:
            dv[chain.passive_v] = -_passive_solve(chain, J, r)
        else:
            dv = -np.linalg.lstsq(J, r, rcond=None)[0]
        q = pin.integrate(chain.model, q, dv)
    raise ClosureError(f"assembly did not converge (loop residual {np.linalg.norm(r):.3g} m)")


def project_velocity(chain: ClosedChain, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Passive joint rates with ``J v = 0``, actuated rates of ``v`` kept."""
    v = np.array(v, dtype=float)
    J = loop_jacobian(chain, q)
    v[chain.passive_v] = _passive_solve(chain, J, -J[:, chain.actuated_v] @ v[chain.actuated_v])
    return v


def project_acceleration(chain: ClosedChain, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Passive joint accelerations with ``J a + dJ v = 0``, actuated ones of ``a`` kept."""
    a = np.array(a, dtype=float)
    gamma = loop_drift(chain, q, v)
    J = loop_jacobian(chain, q)
    a[chain.passive_v] = _passive_solve(chain, J, -gamma - J[:, chain.actuated_v] @ a[chain.actuated_v])
    return a


@dataclass(frozen=True)
class InverseDynamicsResult:
    """Actuator forces ``f``, closure forces ``lam`` (3 per closure, on frame1's body, world
    axes), and the residual of ``tau_tree = S^T f + J^T lam`` (absolute, and relative to
    ``max(|tau_tree|, 1)``: not small where no forces balance the tree, at a singularity)."""

    f: np.ndarray
    lam: np.ndarray
    residual: float
    relative_residual: float = 0.0


def constrained_inverse_dynamics(chain: ClosedChain, q: np.ndarray, v: np.ndarray,
                                 a: np.ndarray) -> InverseDynamicsResult:
    """Solve ``rnea(q, v, a) = S^T f + J^T lambda`` for ``f`` and ``lambda``.

    ``(q, v, a)`` must satisfy the loops. Least squares (minimum norm in
    ``lambda``) where the closures are redundant, e.g. a planar loop.
    """
    m, d = chain.model, chain.data
    tau = pin.rnea(m, d, q, v, a)
    J = loop_jacobian(chain, q)
    A = np.hstack([chain.selection.T, J.T])
    sol, *_ = np.linalg.lstsq(A, tau, rcond=None)
    na = len(chain.actuated_v)
    residual = float(np.linalg.norm(A @ sol - tau))
    relative = residual / max(float(np.linalg.norm(tau)), 1.0)
    return InverseDynamicsResult(sol[:na], sol[na:], residual, relative)


def constrained_forward_dynamics(chain: ClosedChain, q: np.ndarray, v: np.ndarray, f: np.ndarray,
                                 mu: float = 0.0, accuracy: float = 1e-12, max_iter: int = 20
                                 ) -> np.ndarray:
    """Joint accelerations from ``pin.constraintDynamics`` with ``tau = S^T f``.

    Solves ``M a + h = tau + J_c^T lambda_c``, ``J_c a + gamma = -(Kp e + Kd de)``
    (Baumgarte gains of the closures). ``mu > 0`` regularises redundant loops.
    """
    m, d = chain.model, chain.data
    tau = chain.selection.T @ np.asarray(f, float)
    settings = pin.ProximalSettings(accuracy, mu, max_iter)
    return pin.constraintDynamics(m, d, q, v, tau, chain.constraint_models, chain.constraint_datas,
                                  settings)


def simulate(chain: ClosedChain, forces, t: np.ndarray, q0: np.ndarray, v0: np.ndarray,
             dt: float = 1e-3, mu: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Integrate constrained forward dynamics with classical RK4 at step ``dt``.

    ``forces(t) -> (n_actuated,)``. Returns ``q, v`` sampled at ``t`` (which should
    be multiples of ``dt`` from ``t[0]``). ``pin.integrate`` keeps ``q`` on the
    configuration manifold; the Baumgarte terms keep it on the loops.
    """
    m = chain.model
    t = np.asarray(t, float)

    def deriv(time, q, v):
        return v, constrained_forward_dynamics(chain, q, v, forces(time), mu=mu)

    qs, vs = np.empty((t.size, m.nq)), np.empty((t.size, m.nv))
    q, v = np.array(q0, float), np.array(v0, float)
    qs[0], vs[0] = q, v
    time = t[0]
    for i in range(1, t.size):
        steps = max(1, int(round((t[i] - t[i - 1]) / dt)))
        h = (t[i] - t[i - 1]) / steps
        for _ in range(steps):
            k1q, k1v = deriv(time, q, v)
            q2, v2 = pin.integrate(m, q, k1q * h / 2), v + k1v * h / 2
            k2q, k2v = deriv(time + h / 2, q2, v2)
            q3, v3 = pin.integrate(m, q, k2q * h / 2), v + k2v * h / 2
            k3q, k3v = deriv(time + h / 2, q3, v3)
            q4, v4 = pin.integrate(m, q, k3q * h), v + k3v * h
            k4q, k4v = deriv(time + h, q4, v4)
            q = pin.integrate(m, q, (k1q + 2 * k2q + 2 * k3q + k4q) * h / 6)
            v = v + (k1v + 2 * k2v + 2 * k3v + k4v) * h / 6
            time += h
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise ClosureError(f"simulation diverged at t = {time:.6g} s")
        qs[i], vs[i] = q, v
    return qs, vs
