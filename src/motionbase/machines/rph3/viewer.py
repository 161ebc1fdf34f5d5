"""The paper's machine's part ``viewer``: the geometry the meshcat viewer draws
(:class:`motionbase.viz.Visualizer`).

Every room's ``viewer`` module offers the same names:

``ROOT``
    the scene's default root node (its path in the viewer).
``CAMERA``
    ``(target, offset)`` of the camera on the machine alone (m, world; the camera sits at
    ``target + offset``).
``WORKSPACE_OUTLINE``
    how ``show_workspace`` draws the workspace beside the machine: ``"task space"`` (the boundary of the
    reachable set of the pose coordinates on a grid, in a box that maps them to the world:
    :class:`motionbase.viz.WorkspaceBox`; a machine with a compiled workspace model of three
    coordinates) or ``"translations"`` (the constant-orientation workspace of the first three
    coordinates, to scale: :func:`motionbase.viz.constant_orientation_workspace`).
``SIZE``
    the machine's size as a share of the viewer's defaults, 1 for a machine about 2 m across: the force
    arrows' (shaft, head, offset from the leg, the largest force's length
    :data:`motionbase.viz.ARROW_LENGTH`), and the ``"translations"`` workspace drawing's offset beside
    the machine and its camera scale with it.
``scene(params) -> Scene``
    the tree drawn and how a pose becomes its configuration: ``model`` (the Pinocchio tree), ``urdf``
    (its URDF text, whose visuals are drawn), ``chain`` (the room's Pinocchio object), ``dof_names``,
    ``base_points`` (m, 3) (the legs' base joints), ``tree_configuration(X) -> Q`` (N, nq) for poses
    (N, n), closing every loop; ``leg_angles(q) -> (alpha, beta, length)`` (m,) each of a
    configuration; ``leg_axes(alpha, beta) -> e`` (m, 3), the unit leg axes
    ``[sin b cos a, sin b sin a, cos b]``; ``workspace_coordinates(q)`` (3,), what the workspace
    drawing places of a configuration.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...params import Parameters

__all__ = ["ROOT", "CAMERA", "WORKSPACE_OUTLINE", "SIZE", "Scene", "scene"]

ROOT = "motionbase"
CAMERA = ((0.0, 0.0, 0.7), (1.7, -1.5, 0.8))
WORKSPACE_OUTLINE = "task space"
#: the viewer's default size (the force arrows, the workspace drawing's offset and camera)
SIZE = 1.0


@dataclass(frozen=True, eq=False)
class Scene:
    """What the viewer draws of a machine (module docstring)."""

    model: Any
    urdf: str
    chain: Any
    dof_names: tuple[str, ...]
    base_points: np.ndarray
    tree_configuration: Callable[[np.ndarray], np.ndarray]
    leg_angles: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
    leg_axes: Callable[[np.ndarray, np.ndarray], np.ndarray]
    workspace_coordinates: Callable[[np.ndarray], np.ndarray]


def scene(params: Parameters) -> Scene:
    """The Pinocchio tree of :mod:`.urdf` (:class:`.closed_chain.MotionBaseModel`), its configuration
    from the closed-form IK; the workspace drawing places the pose ``h, phi, psi``."""
    from . import DOF_NAMES
    from .closed_chain import MotionBaseModel
    from .kinematics import leg_direction
    from .urdf import urdf_text

    mb = MotionBaseModel(params)

    def tree_configuration(x: np.ndarray) -> np.ndarray:
        return mb.tree_state(np.atleast_2d(x))[0]

    def leg_angles(q: np.ndarray):
        return q[mb.iv_alpha], q[mb.iv_beta], q[mb.iv_q]

    def workspace_coordinates(q: np.ndarray) -> np.ndarray:
        return q[mb.iv_task]

    return Scene(mb.model, urdf_text(params), mb, tuple(DOF_NAMES), np.asarray(params.base_points, float),
                 tree_configuration, leg_angles, leg_direction, workspace_coordinates)
