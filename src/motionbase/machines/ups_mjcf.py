"""The UPS leg as MuJoCo MJCF bodies, shared by every machine built of them (:func:`leg_bodies`)."""

from __future__ import annotations

import numpy as np

from ..params import Parameters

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
