"""The rotary hexapod's part ``viewer`` (the interface: :mod:`motionbase.machines.rph3.viewer`).

The tree is :mod:`.urdf`'s (:func:`.urdf.closed_chain`: the base and platform discs, each crank's arm and
each rod drawn as cylinders, the joints as spheres), its configuration of a pose the closed-form IK's
(:meth:`.model.Room.tree_configuration`, compiled: the pose joints take the pose, each crank its angle, each
rod's two joints the angles that point it at its platform joint, so every loop is closed); the workspace
drawing is the constant-orientation workspace (``"translations"``), as the Stewart platform's.

A leg's force is its motor torque (N m): the viewer draws it as an arrow beside the line from the crank's
pivot ``b_i`` to the rod's platform joint ``A_i`` (``leg_angles`` give that line's angles and length), red
and pointing up the line when the torque raises the tip (``tau_i > 0``), blue when it lowers it.
"""

from __future__ import annotations

import numpy as np

from ..rph3.viewer import Scene
from .params import DOF_NAMES, RotaryParameters

__all__ = ["ROOT", "CAMERA", "WORKSPACE_OUTLINE", "SIZE", "Scene", "scene"]

ROOT = "rotary6"
CAMERA = ((0.0, 0.0, 0.3), (0.95, -0.85, 0.45))
WORKSPACE_OUTLINE = "translations"
#: half the viewer's default size (the force arrows, the workspace drawing's offset and camera): the
#: machine is about half the others' size (a 1.2 m pivot circle, 0.47 m high at neutral)
SIZE = 0.5


def _leg_axes(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    sb = np.sin(beta)
    return np.stack([sb * np.cos(alpha), sb * np.sin(alpha), np.cos(beta)], -1)


def scene(rp: RotaryParameters) -> Scene:
    """The tree of :mod:`.urdf` and its configuration from the compiled IK (module docstring)."""
    from ..stewart6.kinematics import rotation
    from .model import Room
    from .urdf import urdf_text

    room = Room(rp)
    chain = room.pinocchio().chain
    model = chain.model
    pose = np.array([model.joints[model.getJointId(name)].idx_q for name in DOF_NAMES])
    base, joints = np.asarray(rp.base_points, float), np.asarray(rp.platform_points, float)

    def tree_configuration(x: np.ndarray) -> np.ndarray:
        return np.array([room.tree_configuration(p).copy() for p in np.atleast_2d(np.asarray(x, float))])

    def leg_angles(q: np.ndarray):
        """The line from each crank's pivot to its rod's platform joint: ``alpha`` about ``Z0``, ``beta``
        from ``Z0`` and its length (6,) each, of one tree configuration."""
        x = q[pose]
        d = x[:3] + joints @ rotation(*x[3:]).T - base
        length = np.linalg.norm(d, axis=1)
        return np.arctan2(d[:, 1], d[:, 0]), np.arccos(np.clip(d[:, 2] / length, -1.0, 1.0)), length

    def workspace_coordinates(q: np.ndarray) -> np.ndarray:
        return q[pose[:3]]

    return Scene(model, urdf_text(rp), chain, tuple(DOF_NAMES), base, tree_configuration, leg_angles,
                 _leg_axes, workspace_coordinates)
