"""The UPS leg as URDF links and joints, shared by every machine built of them (:func:`leg_links`), and
the URDF writing helpers both machines' files use."""

from __future__ import annotations

import numpy as np

from ..params import Parameters

_LEG_RADIUS = (0.05, 0.035)  # lower cylinder, upper rod
_JOINT_SPHERE = 0.06


def _f(v: float) -> str:
    return repr(float(v)) if v != 0 else "0"


def _xyz(v) -> str:
    return " ".join(_f(c) for c in v)


def _inertial(mass: float, com, inertia: np.ndarray) -> str:
    if mass == 0:
        return ""
    I = np.asarray(inertia)
    return (f'    <inertial>\n      <origin xyz="{_xyz(com)}" rpy="0 0 0"/>\n'
            f'      <mass value="{_f(mass)}"/>\n'
            f'      <inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" '
            f'iyy="{_f(I[1, 1])}" iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/>\n    </inertial>\n')


def _shape(kind: str, xyz, geometry: str, material: str) -> str:
    out = ""
    for tag in kind:
        extra = f'\n      <material name="{material}"/>' if tag == "visual" else ""
        out += (f'    <{tag}>\n      <origin xyz="{_xyz(xyz)}" rpy="0 0 0"/>\n'
                f'      <geometry>{geometry}</geometry>{extra}\n    </{tag}>\n')
    return out


def _both(xyz, geometry: str, material: str) -> str:
    return _shape(("visual", "collision"), xyz, geometry, material)


def _link(name: str, body: str = "") -> str:
    return f'  <link name="{name}">\n{body}  </link>\n'


def _joint(name: str, kind: str, parent: str, child: str, xyz, axis=None, limit=None) -> str:
    s = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
         f'    <child link="{child}"/>\n    <origin xyz="{_xyz(xyz)}" rpy="0 0 0"/>\n')
    if axis is not None:
        s += f'    <axis xyz="{_xyz(axis)}"/>\n'
    if limit is not None:
        s += (f'    <limit lower="{_f(limit[0])}" upper="{_f(limit[1])}" effort="{_f(limit[2])}" '
              f'velocity="{_f(limit[3])}"/>\n')
    return s + "  </joint>\n"


def leg_links(i: int, base_point, params: Parameters, drawn: float, stroke: tuple[float, float]) -> list[str]:
    """Leg ``i``'s links and joints: ``leg{i}_alpha`` (revolute z at the base point) -> yoke ->
    ``leg{i}_beta`` (revolute y) -> lower link -> ``leg{i}_actuator`` (prismatic z, ``stroke``) -> upper
    link -> ``leg{i}_tip`` (the spherical joint's frame, closed by the machine's closure file); the
    links' masses and inertias of ``params``; drawn as a cylinder and a rod ``drawn`` long each."""
    return [
        _joint(f"leg{i}_alpha", "revolute", "base", f"leg{i}_yoke", base_point, (0, 0, 1),
               (-2 * np.pi, 2 * np.pi, 1e5, 5.0)),
        _link(f"leg{i}_yoke", _both((0, 0, 0), f'<sphere radius="{_f(_JOINT_SPHERE)}"/>', "joint_red")),
        _joint(f"leg{i}_beta", "revolute", f"leg{i}_yoke", f"leg{i}_lower", (0, 0, 0), (0, 1, 0),
               (-np.pi / 2, np.pi / 2, 1e5, 5.0)),
        _link(f"leg{i}_lower", _inertial(params.lower_mass, (0, 0, params.lower_com), params.lower_inertia)
              + _both((0, 0, 0.5 * drawn), f'<cylinder radius="{_f(_LEG_RADIUS[0])}" length="{_f(drawn)}"/>',
                      "leg_blue")),
        _joint(f"leg{i}_actuator", "prismatic", f"leg{i}_lower", f"leg{i}_upper", (0, 0, 0), (0, 0, 1),
               (stroke[0], stroke[1], 1e5, 2.0)),
        _link(f"leg{i}_upper", _inertial(params.upper_mass, (0, 0, -params.upper_com), params.upper_inertia)
              + _both((0, 0, -0.5 * drawn), f'<cylinder radius="{_f(_LEG_RADIUS[1])}" length="{_f(drawn)}"/>',
                      "rod_silver")),
        _joint(f"leg{i}_tip_fixed", "fixed", f"leg{i}_upper", f"leg{i}_tip", (0, 0, 0)),
        _link(f"leg{i}_tip"),
    ]
