"""The Stewart platform in Pinocchio: URDF of the opened tree + six spherical-joint closures.

The tree: the platform hangs from the base on a chain of massless virtual joints whose coordinates
are the pose itself, ``surge`` (prismatic x) -> ``sway`` (prismatic y) -> ``heave`` (prismatic z)
-> ``yaw`` (revolute z) -> ``roll`` (revolute x) -> ``pitch`` (revolute y), so that the platform's
placement is ``p = (x, y, z)``, ``R = Rz(yaw) Rx(roll) Ry(pitch)`` (``docs/model.md``); leg ``i`` is
``leg{i}_alpha`` (revolute z at ``b_i``) -> ``leg{i}_beta`` (revolute y) -> lower link ->
``leg{i}_actuator`` (prismatic z, the leg length) -> upper link, as the paper's machine's legs
(:mod:`motionbase.urdf`). The six spherical joints are cut: ``leg{i}_tip`` and ``platform_A{i}`` are
glued by 3D point closures (the closure-file format of :func:`motionbase.pinocchio_model.load_closed_chain`).
No joint is actuated but the legs', so the virtual chain carries no force: 24 tree coordinates,
18 closure rows, 6 degrees of freedom.

:func:`pinocchio_leg_forces` runs the generic constrained inverse dynamics on it (tree RNEA, then
``tau = S^T f + J^T lambda``): a route that shares nothing with :func:`.kinematics.leg_forces` but the
joint values it is given (and checks that those close the loops).
"""

from __future__ import annotations

import numpy as np

from ..ups_urdf import _both, _f, _inertial, _joint, _link, leg_links
from .kinematics import _leg_angles, inverse_kinematics
from .params import StewartParameters

__all__ = ["urdf_text", "closures_text", "tree_state", "pinocchio_leg_forces", "closed_chain",
           "write_model_files"]

_VIRTUAL = (("surge", "prismatic", (1, 0, 0)), ("sway", "prismatic", (0, 1, 0)),
            ("heave", "prismatic", (0, 0, 1)), ("yaw", "revolute", (0, 0, 1)),
            ("roll", "revolute", (1, 0, 0)), ("pitch", "revolute", (0, 1, 0)))


def urdf_text(sp: StewartParameters) -> str:
    """The URDF of the opened tree (deterministic text)."""
    P = sp.shared
    lo, hi = P.length_range if P.length_range is not None else (0.0, 10.0)
    # each leg drawn as a cylinder and a rod of 51 % of the longest leg: they overlap at every length
    longest = hi if P.length_range is not None else max(
        float(inverse_kinematics(sp, [0, 0, h, 0, 0, 0])["q"].max()) for h in sp.heave_range) * 1.2
    drawn = 0.51 * longest
    s = ['<?xml version="1.0"?>\n',
         "<!-- motionbase: opened tree of the 6-UPS Stewart platform (motionbase.machines.stewart6.urdf);\n"
         "     the spherical joints are closures in stewart6.closures.toml. -->\n",
         '<robot name="stewart6">\n',
         '  <material name="base_grey"><color rgba="0.45 0.45 0.5 1"/></material>\n',
         '  <material name="leg_blue"><color rgba="0.2 0.4 0.8 1"/></material>\n',
         '  <material name="rod_silver"><color rgba="0.8 0.8 0.85 1"/></material>\n',
         '  <material name="joint_red"><color rgba="0.85 0.15 0.15 1"/></material>\n',
         '  <material name="platform_orange"><color rgba="0.95 0.55 0.15 0.8"/></material>\n']
    base_disc = f'<cylinder radius="{_f(1.1 * sp.base_radius)}" length="0.04"/>'
    s.append(_link("base", _both((0, 0, -0.02), base_disc, "base_grey")))
    parent = "base"
    for name, kind, axis in _VIRTUAL:
        child = "platform" if name == "pitch" else f"virtual_{name}"
        limit = (-10.0, 10.0, 1e5, 5.0) if kind == "prismatic" else (-np.pi, np.pi, 1e5, 5.0)
        s.append(_joint(name, kind, parent, child, (0, 0, 0), axis, limit))
        if child != "platform":
            s.append(_link(child))
        parent = child
    s.append(_link("platform", _inertial(P.platform_mass, P.platform_com, P.platform_inertia)
                   + _both((0, 0, 0.02), f'<cylinder radius="{_f(sp.platform_radius)}" length="0.04"/>',
                           "platform_orange")))
    for i, m in enumerate(sp.platform_points, start=1):
        s.append(_joint(f"platform_A{i}_fixed", "fixed", "platform", f"platform_A{i}", m))
        s.append(_link(f"platform_A{i}"))
    for i, b in enumerate(sp.base_points, start=1):
        s += leg_links(i, b, P, drawn, (lo, hi))
    s.append("</robot>\n")
    return "".join(s)


def closures_text() -> str:
    """The six spherical joints as point closures; the six leg actuators."""
    lines = ["# motionbase: loop closures of the Stewart platform's opened tree (stewart6.urdf).", ""]
    for i in range(1, 7):
        lines += ["[[closure]]", f'name = "leg{i}_spherical"', 'type = "point3d"',
                  f'frame1 = "leg{i}_tip"', f'frame2 = "platform_A{i}"', ""]
    lines += ["[actuated]", "joints = [" + ", ".join(f'"leg{i}_actuator"' for i in range(1, 7)) + "]", ""]
    return "\n".join(lines)


def write_model_files(sp: StewartParameters, folder) -> tuple:
    """``stewart6.urdf`` and ``stewart6.closures.toml`` into ``folder`` (each written whole)."""
    from pathlib import Path

    from ...tables import write_text_atomic

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    urdf, closures = folder / "stewart6.urdf", folder / "stewart6.closures.toml"
    write_text_atomic(urdf, urdf_text(sp))
    write_text_atomic(closures, closures_text())
    return urdf, closures


def closed_chain(sp: StewartParameters):
    """The :class:`~motionbase.pinocchio_model.ClosedChain` of the URDF and closures above."""
    from ...pinocchio_model import closed_chain_from_strings

    return closed_chain_from_strings(urdf_text(sp), closures_text())


def tree_state(chain, sp: StewartParameters, x, dx, ddx, check: bool = True
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tree coordinates, rates and accelerations (by joint name, Pinocchio's order) for a platform
    motion: the virtual joints take the pose and its rates as they are; each leg's ``alpha, beta``
    and rates from its direction (``alpha = atan2(u_y, u_x)``, ``beta = acos(u_z)``), its actuator
    the leg length. ``x, dx, ddx`` (6,) each (NaN or infinite: :class:`~motionbase.errors.InputError`,
    unless ``check=False``)."""
    from ...errors import as_sample
    from .params import DOF_NAMES

    x, dx, ddx = (as_sample(n, v, 6, DOF_NAMES, check=check) for n, v in (("x", x), ("dx", dx), ("ddx", ddx)))
    k = inverse_kinematics(sp, x, dx, ddx, check=False)
    w, dw, r = k["omega"], k["domega"], k["r"]
    u, q, dq, ddq = k["u"], k["q"], k["dq"], k["ddq"]
    aA = ddx[:3] + np.cross(dw, r) + np.cross(w, np.cross(w, r))
    du = (k["v"] - dq[:, None] * u) / q[:, None]
    ddu = (aA - ddq[:, None] * u - 2 * dq[:, None] * du) / q[:, None]
    al, be, dal, dbe, ddal, ddbe = _leg_angles(u, du, ddu)
    vals = {}
    order = (0, 1, 2, 5, 3, 4)   # surge, sway, heave, yaw, roll, pitch from the pose order
    for (name, _, _), j in zip(_VIRTUAL, order, strict=True):
        vals[name] = (x[j], dx[j], ddx[j])
    for i in range(6):
        vals[f"leg{i + 1}_alpha"] = (al[i], dal[i], ddal[i])
        vals[f"leg{i + 1}_beta"] = (be[i], dbe[i], ddbe[i])
        vals[f"leg{i + 1}_actuator"] = (q[i], dq[i], ddq[i])
    m = chain.model
    Q, V, A = np.zeros(m.nq), np.zeros(m.nv), np.zeros(m.nv)
    for jid in range(1, m.njoints):
        name = m.names[jid]
        jm = m.joints[jid]
        Q[jm.idx_q], V[jm.idx_v], A[jm.idx_v] = vals[name]
    return Q, V, A


def pinocchio_leg_forces(sp: StewartParameters, x, dx=None, ddx=None, chain=None, check: bool = True
                         ) -> tuple[np.ndarray, dict]:
    """Leg forces (6,) by Pinocchio's constrained inverse dynamics on the opened tree, and how well
    the given motion closes the loops: ``position``, ``velocity``, ``acceleration`` residuals (m, m/s,
    m/s^2) and the solve's relative residual.

    ``check=True``: NaN or infinite values or another shape than (6,) raise
    :class:`~motionbase.errors.InputError`, a pose outside the heave range or the attitude range, or
    singular, :class:`~motionbase.errors.OutsideWorkspaceError` (before the tree is built)."""
    from ...errors import as_sample
    from ...pinocchio_model import constrained_inverse_dynamics, loop_drift, loop_jacobian, loop_residual
    from .params import DOF_NAMES
    from .workspace import check_forces_workspace

    z = np.zeros(6)
    x = as_sample("x", x, 6, DOF_NAMES, check=check)
    dx = z if dx is None else as_sample("dx", dx, 6, DOF_NAMES, check=check)
    ddx = z if ddx is None else as_sample("ddx", ddx, 6, DOF_NAMES, check=check)
    if check:
        check_forces_workspace(sp, x[None], label="x", first=None, check=False)
    chain = closed_chain(sp) if chain is None else chain
    Q, V, A = tree_state(chain, sp, x, dx, ddx, check=False)
    J = loop_jacobian(chain, Q)
    check = {"position": float(np.abs(loop_residual(chain, Q)).max()),
             "velocity": float(np.abs(J @ V).max()),
             "acceleration": float(np.abs(J @ A + loop_drift(chain, Q, V)).max())}
    res = constrained_inverse_dynamics(chain, Q, V, A)
    check["relative_residual"] = res.relative_residual
    names = [f"leg{i}_actuator" for i in range(1, 7)]
    order = [chain.actuated_joints.index(n) for n in names]
    return res.f[order], check

