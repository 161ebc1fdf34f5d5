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

from ...params import Parameters
from ..ups_mjcf import _inertial, _v, leg_bodies

__all__ = ["mjcf_text", "JOINT_NAMES"]

JOINT_NAMES = ("central_heave", "central_roll", "central_pitch") + tuple(
    f"leg{i}_{j}" for i in (1, 2, 3) for j in ("alpha", "beta", "actuator"))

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
