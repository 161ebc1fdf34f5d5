"""The Stewart platform's part ``viewer`` (the interface: :mod:`motionbase.machines.rph3.viewer`).

The tree is :mod:`.urdf`'s (:func:`.urdf.closed_chain`), its configuration from the closed-form IK
(:func:`.urdf.tree_state`, the six loops closed); the workspace drawing is the constant-orientation
workspace (``"translations"``): where the platform's centre ``(surge, sway, heave)`` can go with roll,
pitch and yaw at neutral, and the marker follows the centre.
"""

from __future__ import annotations

import numpy as np

from ..rph3.viewer import Scene
from .params import DOF_NAMES, StewartParameters

__all__ = ["ROOT", "CAMERA", "WORKSPACE_OUTLINE", "SIZE", "Scene", "scene"]

ROOT = "stewart6"
CAMERA = ((0.0, 0.0, 0.6), (2.2, -2.0, 1.0))
WORKSPACE_OUTLINE = "translations"
#: the viewer's default size (the force arrows, the workspace drawing's offset and camera)
SIZE = 1.0


def _leg_axes(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    sb = np.sin(beta)
    return np.stack([sb * np.cos(alpha), sb * np.sin(alpha), np.cos(beta)], -1)


def scene(sp: StewartParameters) -> Scene:
    from .urdf import closed_chain, tree_state, urdf_text

    chain = closed_chain(sp)
    model = chain.model
    iq = np.array([model.joints[model.getJointId(f"leg{i}_{j}")].idx_q for j in ("alpha", "beta", "actuator")
                   for i in range(1, 7)]).reshape(3, 6)
    centre = np.array([model.joints[model.getJointId(name)].idx_q for name in ("surge", "sway", "heave")])
    z = np.zeros(6)

    def tree_configuration(x: np.ndarray) -> np.ndarray:
        return np.array([tree_state(chain, sp, p, z, z)[0] for p in np.atleast_2d(x)])

    def leg_angles(q: np.ndarray):
        return q[iq[0]], q[iq[1]], q[iq[2]]

    def workspace_coordinates(q: np.ndarray) -> np.ndarray:
        return q[centre]

    return Scene(model, urdf_text(sp), chain, tuple(DOF_NAMES), np.asarray(sp.base_points, float),
                 tree_configuration, leg_angles, _leg_axes, workspace_coordinates)
