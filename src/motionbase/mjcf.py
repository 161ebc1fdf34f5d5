"""The motion base as MuJoCo MJCF: the opened tree of :mod:`motionbase.urdf` with ``connect``
equality constraints at the spherical joints.

Used as an independent engine in the benchmark (``motionbase bench``): the same
bodies, joints and inertias, written for MuJoCo. Joint order (``qpos``/``qvel``):
``central_heave, central_roll, central_pitch``, then ``leg{i}_alpha, leg{i}_beta,
leg{i}_actuator`` for legs 1-3 - the Pinocchio tree's order. Each ``connect``
ties the site at leg ``i``'s tip to the site at ``A_i`` on the platform.
"""

from __future__ import annotations

import numpy as np

from .params import Parameters

__all__ = ["mjcf_text", "JOINT_NAMES"]

JOINT_NAMES = ("central_heave", "central_roll", "central_pitch") + tuple(
    f"leg{i}_{j}" for i in (1, 2, 3) for j in ("alpha", "beta", "actuator"))

_MASSLESS = 1e-9  # MuJoCo wants a positive mass on moving bodies; 1e-9 kg changes forces < 1e-7 N


def _v(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _inertial(mass: float, pos, inertia: np.ndarray) -> str:
    inertia = np.asarray(inertia, float)
    if mass <= 0:
        mass, inertia = _MASSLESS, np.eye(3) * _MASSLESS
    full = (inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
    if not np.any(full):
        full = (_MASSLESS,) * 3 + (0.0,) * 3
    return f'<inertial pos="{_v(pos)}" mass="{float(mass)!r}" fullinertia="{_v(full)}"/>'


def leg_bodies(params: Parameters, base_points, indent: str = "    ") -> str:
    """The UPS legs as MJCF bodies, one per base point (the universal joint ``leg{i}_alpha``,
    ``leg{i}_beta``, the actuator ``leg{i}_actuator``, the site ``leg{i}_tip`` at ``A_i``), the links'
    masses and inertias of ``params``: the same legs for every machine built of them."""
    import textwrap

    tiny = _inertial(0.0, (0, 0, 0), np.zeros((3, 3)))
    out = []
    for i, u in enumerate(base_points, start=1):
        body = f"""<body name="leg{i}_yoke" pos="{_v(u)}">
  <joint name="leg{i}_alpha" type="hinge" axis="0 0 1"/>
  {tiny}
  <body name="leg{i}_lower">
    <joint name="leg{i}_beta" type="hinge" axis="0 1 0"/>
    {_inertial(params.lower_mass, (0, 0, params.lower_com), params.lower_inertia)}
    <body name="leg{i}_upper">
      <joint name="leg{i}_actuator" type="slide" axis="0 0 1"/>
      {_inertial(params.upper_mass, (0, 0, -params.upper_com), params.upper_inertia)}
      <site name="leg{i}_tip"/>
    </body>
  </body>
</body>"""
        out.append("\n" + textwrap.indent(body, indent))
    return "".join(out)


def mjcf_text(params: Parameters) -> str:
    """MJCF of the opened tree for ``params``; gravity from ``params``; no contacts."""
    tiny = _inertial(0.0, (0, 0, 0), np.zeros((3, 3)))
    legs = [leg_bodies(params, params.base_points)]
    sites = "".join(f'\n          <site name="platform_A{i}" pos="{_v(p)}"/>'
                    for i, p in enumerate(params.platform_points, start=1))
    connects = "".join(f'\n    <connect site1="leg{i}_tip" site2="platform_A{i}"/>' for i in (1, 2, 3))
    return f"""<mujoco model="motionbase">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="{_v(params.gravity_vector)}" timestep="0.001"/>
  <worldbody>
    <body name="central_slider">
      <joint name="central_heave" type="slide" axis="0 0 1"/>
      {tiny}
      <body name="central_cross">
        <joint name="central_roll" type="hinge" axis="1 0 0"/>
        {tiny}
        <body name="platform">
          <joint name="central_pitch" type="hinge" axis="0 1 0"/>
          {_inertial(params.platform_mass, params.platform_com, params.platform_inertia)}{sites}
        </body>
      </body>
    </body>{"".join(legs)}
  </worldbody>
  <equality>{connects}
  </equality>
</mujoco>
"""
