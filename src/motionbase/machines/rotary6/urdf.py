"""The rotary hexapod in Pinocchio: URDF of the opened tree + six ball-joint closures at the platform.

The tree: the platform hangs from the base on the Stewart platform's chain of massless virtual joints
whose coordinates are the pose itself (``surge``, ``sway``, ``heave`` prismatic, ``yaw``, ``roll``, ``pitch``
revolute: ``p = (x, y, z)``, ``R = Rz(yaw) Rx(roll) Ry(pitch)``); leg ``i`` is ``crank{i}`` (revolute about
``k_i`` at the pivot ``b_i``: the actuated joint, its coordinate the crank angle ``theta_i``) -> the crank
(mass ``m_c`` at ``l_c u_i``, moment ``I_c`` about its axis) -> ``rod{i}_a`` (revolute about ``k_i`` at the
tip ``a u_i``) -> a massless yoke -> ``rod{i}_b`` (revolute about ``e_z`` of the yoke) -> the rod (two point
masses ``rod_mass / 2``, one on the joint at ``c_i``, one at its end ``s u_i``: mass ``rod_mass`` at
``s/2 u_i``, inertia
``rod_mass s^2 / 4 (I - u_i u_i^T)`` about it, none about its own axis) -> ``rod{i}_end``. Every link frame
is world-aligned at zero joint values, so in the constant triad ``T_i = [u_i, e_z, k_i]`` the rod's direction
is ``n = T_i Rz(theta_i + phi_a) Ry(phi_b) e_x``: ``phi_b = -asin(n . k_i)``, ``theta_i + phi_a =
atan2(n . e_z, n . u_i)`` (a universal joint: the rod's spin about itself carries no inertia, so any
two-angle joint that points it is the dumbbell). The six ball joints at ``A_i`` are cut: ``rod{i}_end`` and
``platform_A{i}`` are glued by 3D point closures
(:func:`motionbase.pinocchio_model.closed_chain_from_strings`).
24 tree coordinates, 18 closure rows, 6 degrees of freedom. Its visuals (what the viewer draws, nothing
of the dynamics): the base disc below the cranks' reach with a motor on a pedestal at each pivot, each
crank's arm and each rod as a cylinder, the joints as spheres, the platform disc.

:func:`pinocchio_leg_forces` runs the generic constrained inverse dynamics on it (tree RNEA, then
``tau = S^T tau_motor + J^T lambda``): a route that shares nothing with :mod:`.dynamics` but the joint
values it is given (and checks that those close the loops).
"""

from __future__ import annotations

import math

import numpy as np

from ..ups_urdf import _both, _f, _inertial, _joint, _link
from .kinematics import legs_batch
from .params import DOF_NAMES, RotaryParameters

__all__ = ["urdf_text", "closures_text", "tree_state", "pinocchio_leg_forces", "closed_chain",
           "write_model_files",
           "rod_angles"]

_VIRTUAL = (("surge", "prismatic", (1, 0, 0)), ("sway", "prismatic", (0, 1, 0)),
            ("heave", "prismatic", (0, 0, 1)), ("yaw", "revolute", (0, 0, 1)),
            ("roll", "revolute", (1, 0, 0)), ("pitch", "revolute", (0, 1, 0)))
_SPHERE = 0.03


def _sphere(xyz, material: str, radius: float = _SPHERE) -> str:
    return _both(xyz, f'<sphere radius="{_f(radius)}"/>', material)


#: the drawn radii of a crank's arm, of a rod, of a motor and its pedestal (visual only: the viewer draws the
#: URDF's visuals)
_ARM_RADIUS, _ROD_RADIUS, _MOTOR_RADIUS, _PEDESTAL_RADIUS = 0.022, 0.012, 0.045, 0.03


def _bar(start, d, length: float, radius: float, material: str) -> str:
    """A visual cylinder from ``start`` ``length`` along the unit vector ``d`` (in the link's frame, which
    is world-aligned at zero joint values: the crank's arm and the rod point along ``u_i`` there); URDF's
    cylinder axis is ``z``, turned onto ``d`` by ``Rz(atan2(d_y, d_x)) Ry(acos(d_z))``."""
    d = np.asarray(d, float)
    yaw, pitch = math.atan2(float(d[1]), float(d[0])), math.acos(max(-1.0, min(1.0, float(d[2]))))
    mid = np.asarray(start, float) + 0.5 * length * d
    return (f'    <visual>\n      <origin xyz="{_f(mid[0])} {_f(mid[1])} {_f(mid[2])}" '
            f'rpy="0 {_f(pitch)} {_f(yaw)}"/>\n'
            f'      <geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>\n'
            f'      <material name="{material}"/>\n    </visual>\n')


def _base_visuals(rp: RotaryParameters) -> str:
    """The base drawn: a disc below the cranks' reach (the crank pivots stand on the base plane ``z = 0``:
    a crank turned down would sink into a disc at that plane), and at each pivot its motor (a cylinder on
    the crank's axis, behind the arm) on a pedestal."""
    a = rp.crank_length
    top = -(a + 0.01)
    disc = f'<cylinder radius="{_f(1.1 * rp.base_radius)}" length="0.04"/>'
    out = _both((0, 0, top - 0.02), disc, "base_grey")
    for b, k in zip(rp.base_points, rp.crank_axes, strict=True):
        out += _bar(b - 0.03 * k, -k, 0.1, _MOTOR_RADIUS, "motor_dark")
        out += _bar(b - 0.08 * k + (0, 0, top), (0.0, 0.0, 1.0), -top, _PEDESTAL_RADIUS, "base_grey")
    return out


def _inertia(mass: float, com, inertia) -> str:
    """The ``<inertial>`` of a body, also of a massless one with a moment (a rotor on the crank)."""
    if mass > 0 or not np.any(inertia):
        return _inertial(mass, com, inertia)
    return _inertial(1.0, com, inertia).replace('<mass value="1.0"/>', '<mass value="0"/>')


def urdf_text(rp: RotaryParameters) -> str:
    """The URDF of the opened tree (deterministic text)."""
    P = rp.shared
    a, s = rp.crank_length, rp.rod_length
    out = ['<?xml version="1.0"?>\n',
           "<!-- motionbase: opened tree of the 6-RSS rotary hexapod (motionbase.machines.rotary6.urdf);\n"
           "     the ball joints at the platform are closures in rotary6.closures.toml. -->\n",
           '<robot name="rotary6">\n',
           '  <material name="base_grey"><color rgba="0.45 0.45 0.5 1"/></material>\n',
           '  <material name="crank_blue"><color rgba="0.2 0.4 0.8 1"/></material>\n',
           '  <material name="rod_silver"><color rgba="0.8 0.8 0.85 1"/></material>\n',
           '  <material name="joint_red"><color rgba="0.85 0.15 0.15 1"/></material>\n',
           '  <material name="platform_orange"><color rgba="0.95 0.55 0.15 0.8"/></material>\n',
           '  <material name="motor_dark"><color rgba="0.2 0.2 0.22 1"/></material>\n']
    out.append(_link("base", _base_visuals(rp)))
    parent = "base"
    for name, kind, axis in _VIRTUAL:
        child = "platform" if name == "pitch" else f"virtual_{name}"
        limit = (-10.0, 10.0, 1e5, 5.0) if kind == "prismatic" else (-np.pi, np.pi, 1e5, 5.0)
        out.append(_joint(name, kind, parent, child, (0, 0, 0), axis, limit))
        if child != "platform":
            out.append(_link(child))
        parent = child
    out.append(_link("platform", _inertial(P.platform_mass, P.platform_com, P.platform_inertia)
                     + _both((0, 0, 0.02), f'<cylinder radius="{_f(rp.platform_radius)}" length="0.04"/>',
                             "platform_orange")))
    for i, m in enumerate(rp.platform_points, start=1):
        out.append(_joint(f"platform_A{i}_fixed", "fixed", "platform", f"platform_A{i}", m))
        out.append(_link(f"platform_A{i}"))
    Ic = max(rp.crank_inertia - rp.crank_mass * rp.crank_com ** 2, 0.0) * np.eye(3)
    legs_of = zip(rp.base_points, rp.crank_directions, rp.crank_axes, strict=True)
    for i, (b, u, k) in enumerate(legs_of, start=1):
        lim = (-2 * np.pi, 2 * np.pi, 1e5, 20.0)
        out.append(_joint(f"crank{i}", "revolute", "base", f"crank{i}", b, k, lim))
        out.append(_link(f"crank{i}", _inertia(rp.crank_mass, rp.crank_com * u, Ic)
                         + _sphere(a * u, "crank_blue") + _bar((0, 0, 0), u, a, _ARM_RADIUS, "crank_blue")))
        out.append(_joint(f"rod{i}_a", "revolute", f"crank{i}", f"rod{i}_yoke", a * u, k, lim))
        out.append(_link(f"rod{i}_yoke", _sphere((0, 0, 0), "joint_red")))
        out.append(_joint(f"rod{i}_b", "revolute", f"rod{i}_yoke", f"rod{i}", (0, 0, 0), (0, 0, 1), lim))
        I_rod = rp.rod_mass * s * s / 4 * (np.eye(3) - np.outer(u, u))
        out.append(_link(f"rod{i}", _inertial(rp.rod_mass, 0.5 * s * u, I_rod)
                         + _sphere(s * u, "rod_silver") + _bar((0, 0, 0), u, s, _ROD_RADIUS, "rod_silver")))
        out.append(_joint(f"rod{i}_end_fixed", "fixed", f"rod{i}", f"rod{i}_end", s * u))
        out.append(_link(f"rod{i}_end"))
    out.append("</robot>\n")
    return "".join(out)


def closures_text() -> str:
    """The six ball joints at the platform as point closures; the six crank motors."""
    lines = ["# motionbase: loop closures of the rotary hexapod's opened tree (rotary6.urdf).", ""]
    for i in range(1, 7):
        lines += ["[[closure]]", f'name = "rod{i}_ball"', 'type = "point3d"',
                  f'frame1 = "rod{i}_end"', f'frame2 = "platform_A{i}"', ""]
    lines += ["[actuated]", "joints = [" + ", ".join(f'"crank{i}"' for i in range(1, 7)) + "]", ""]
    return "\n".join(lines)


def write_model_files(rp: RotaryParameters, folder) -> tuple:
    """``rotary6.urdf`` and ``rotary6.closures.toml`` into ``folder`` (each written whole)."""
    from pathlib import Path

    from ...tables import write_text_atomic

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    urdf, closures = folder / "rotary6.urdf", folder / "rotary6.closures.toml"
    write_text_atomic(urdf, urdf_text(rp))
    write_text_atomic(closures, closures_text())
    return urdf, closures


def closed_chain(rp: RotaryParameters):
    """The :class:`~motionbase.pinocchio_model.ClosedChain` of the URDF and closures above."""
    from ...pinocchio_model import closed_chain_from_strings

    return closed_chain_from_strings(urdf_text(rp), closures_text())


def rod_angles(rp: RotaryParameters, x, dx, ddx) -> dict:
    """The crank angles and the rods' two joint angles ``phi_a, phi_b`` (module docstring) with their first
    and second rates, (6,) each, for one pose motion (6,) each: from the rod's unit vector
    ``n = (A - c) / s``, ``dn = (v_A - v_c) / s``, ``ddn = (a_A - a_c) / s``
    (``a_c = a ddtheta d - a dtheta^2 t``) in the constant triad ``[u, e_z, k]``: ``psi = atan2(n_y, n_x)``,
    ``phi_b = -asin(n_z)`` and their derivatives."""
    k = legs_batch(rp, np.asarray(x, float)[None], np.asarray(dx, float)[None], np.asarray(ddx, float)[None],
                   check=False)
    th, dth, ddth = k["theta"][0], k["dtheta"][0], k["ddtheta"][0]
    a, s = rp.crank_length, rp.rod_length
    n = k["n"][0]
    dn = (k["vA"][0] - k["vc"][0]) / s
    ac = a * ddth[:, None] * k["dir"][0] - a * dth[:, None] ** 2 * k["t"][0]
    ddn = (k["aA"][0] - ac) / s
    T = np.stack([rp.crank_directions, np.broadcast_to([0.0, 0.0, 1.0], (6, 3)), rp.crank_axes], 1)
    nt, dnt, ddnt = (np.einsum("ija,ia->ij", T, v) for v in (n, dn, ddn))
    nx, ny, nz = nt.T
    dnx, dny, dnz = dnt.T
    ddnx, ddny, ddnz = ddnt.T
    rho = nx**2 + ny**2
    psi = np.arctan2(ny, nx)
    num = nx * dny - ny * dnx
    dpsi = num / rho
    ddpsi = ((nx * ddny - ny * ddnx) * rho - num * 2 * (nx * dnx + ny * dny)) / rho**2
    pb = -np.arcsin(np.clip(nz, -1.0, 1.0))
    cb, sb = np.cos(pb), np.sin(pb)
    dpb = -dnz / cb
    ddpb = (-ddnz + sb * dpb**2) / cb
    pa = psi - th
    pa = (pa + math.pi) % (2 * math.pi) - math.pi
    return {"theta": (th, dth, ddth), "a": (pa, dpsi - dth, ddpsi - ddth), "b": (pb, dpb, ddpb)}


def tree_state(chain, rp: RotaryParameters, x, dx, ddx, check: bool = True
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tree coordinates, rates and accelerations (by joint name, Pinocchio's order) for a platform motion:
    the virtual joints take the pose and its rates as they are; each crank its angle, each rod's two joints
    the angles that point it (:func:`rod_angles`). ``x, dx, ddx`` (6,) each (NaN or infinite:
    :class:`~motionbase.errors.InputError`, unless ``check=False``)."""
    from ...errors import as_sample

    x, dx, ddx = (as_sample(n, v, 6, DOF_NAMES, check=check) for n, v in (("x", x), ("dx", dx), ("ddx", ddx)))
    ang = rod_angles(rp, x, dx, ddx)
    vals = {}
    order = (0, 1, 2, 5, 3, 4)   # surge, sway, heave, yaw, roll, pitch from the pose order
    for (name, _, _), j in zip(_VIRTUAL, order, strict=True):
        vals[name] = (x[j], dx[j], ddx[j])
    for i in range(6):
        vals[f"crank{i + 1}"] = tuple(v[i] for v in ang["theta"])
        vals[f"rod{i + 1}_a"] = tuple(v[i] for v in ang["a"])
        vals[f"rod{i + 1}_b"] = tuple(v[i] for v in ang["b"])
    m = chain.model
    Q, V, A = np.zeros(m.nq), np.zeros(m.nv), np.zeros(m.nv)
    for jid in range(1, m.njoints):
        jm = m.joints[jid]
        Q[jm.idx_q], V[jm.idx_v], A[jm.idx_v] = vals[m.names[jid]]
    return Q, V, A


def pinocchio_leg_forces(rp: RotaryParameters, x, dx=None, ddx=None, chain=None, check: bool = True
                         ) -> tuple[np.ndarray, dict]:
    """Motor torques (6,) by Pinocchio's constrained inverse dynamics on the opened tree, and how well the
    given motion closes the loops: ``position``, ``velocity``, ``acceleration`` residuals (m, m/s, m/s^2) and
    the solve's relative residual.

    ``check=True``: NaN or infinite values or another shape than (6,) raise
    :class:`~motionbase.errors.InputError`, a pose outside the workspace of the forces
    :class:`~motionbase.errors.OutsideWorkspaceError` (before the tree is built)."""
    from ...errors import as_sample
    from ...pinocchio_model import constrained_inverse_dynamics, loop_drift, loop_jacobian, loop_residual
    from .kinematics import check_forces_workspace

    z = np.zeros(6)
    x = as_sample("x", x, 6, DOF_NAMES, check=check)
    dx = z if dx is None else as_sample("dx", dx, 6, DOF_NAMES, check=check)
    ddx = z if ddx is None else as_sample("ddx", ddx, 6, DOF_NAMES, check=check)
    if check:
        check_forces_workspace(rp, x[None], label="x", first=None, check=False)
    chain = closed_chain(rp) if chain is None else chain
    Q, V, A = tree_state(chain, rp, x, dx, ddx, check=False)
    J = loop_jacobian(chain, Q)
    res = {"position": float(np.abs(loop_residual(chain, Q)).max()),
           "velocity": float(np.abs(J @ V).max()),
           "acceleration": float(np.abs(J @ A + loop_drift(chain, Q, V)).max())}
    sol = constrained_inverse_dynamics(chain, Q, V, A)
    res["relative_residual"] = sol.relative_residual
    order = [chain.actuated_joints.index(f"crank{i}") for i in range(1, 7)]
    return sol.f[order], res
