"""Where the machine can go and what it can do there: limits, excursions, envelope, maps, singularities.

Limits follow ``docs/model.md`` ("Limits"): a limit that is not given is not checked.
Every pose gets one *margin* per limit, positive inside, negative outside, in the
limit's own unit, and the pose is in the workspace when all are >= 0:

======================  =================================================  ======
name                    margin                                             unit
======================  =================================================  ======
heave_range             ``min(h - h_min, h_max - h)``                      m
attitude_range          ``pi/2 - max(|phi|, |psi|)``                       rad
length_range leg N      ``min(q_N - q_min, q_max - q_N)``                  m
base_cone leg N         ``cone - beta_N``, ``beta_N = acos(e_N . Z0)``     rad
platform_cone leg N     ``cone - acos(e_N . R z)``                         rad
interference legs N-M   distance between the leg axes minus ``diameter``   m
singular                ``log(singular_cond) - log(cond(J~))``, and        --
                        ``-inf`` where ``det J_x`` has the other sign than
                        at the neutral pose (the other assembly branch,
                        beyond a type-II singularity)
======================  =================================================  ======

``J~ = J_x diag(1, 1/L, 1/L)`` is the dimensionally homogeneous task Jacobian
(``J_x = dq/d(h, phi, psi)``, eq. 6-9): an angle counts as the arc it sweeps at
the characteristic length ``L`` = the platform's circumradius ``s_p/sqrt 3``.
The leg axes are the segments ``a_i -> A_i`` and, for the central leg, ``O -> M``;
their distance is the exact segment-to-segment distance (Ericson, *Real-Time
Collision Detection*, 2005, section 5.1.9).

Along a motion two more limits apply: ``speed_max leg N`` (``speed_max - |dq_N|``,
m/s) and ``force_range leg N`` (N, the leg force of the full dynamics,
:func:`motionbase.fast.leg_forces_batch`).

The margins are compiled (numba) as one scalar kernel per pose, on the same
closed-form leg geometry as :mod:`motionbase.fast`; batches, excursions and maps
loop over it without allocating. The binding limit at a pose is the one with the
smallest margin normalised to a length (metres divided by ``L``, radians as they
are): outside the workspace the most violated limit, inside the nearest.

What is compiled belongs to the machine: a machine with a compiled workspace model has the parts
``margins`` (the model, its pose and motion checks) and ``envelope`` (excursions, speed and
acceleration envelope; :func:`motionbase.machines.part`). :func:`build_workspace` asks the machine of
the parameters for its model; every function here taking a model asks the model's machine. The
names of the limits, axes and classes (:data:`POSE_LIMITS`, :data:`AXES`, :class:`WorkspaceModel`,
...) are those of the default machine (the one a parameter file without a ``machine`` key
describes). What every machine answers by its parameters (margins, excursions, envelope, nearest
singularity) is its part ``workspace`` (:mod:`motionbase.machines.rph3.workspace` lists it).
"""

from __future__ import annotations

from typing import Any

import numpy as np

# the submodule shims load first: importing them later would set the package's attribute ``envelope``
# to the module, over the function below
from . import envelope as _envelope_module  # noqa: F401
from . import limits as _limits_module  # noqa: F401
from ._machine import compiled_part, default_part
from .maps import WorkspaceGrid, workspace_grid
from .report import format_report, workspace_report
from .singularity import singularities

#: the default machine's names (module docstring), by the part that holds each
_DEFAULT_NAMES = {
    "margins": ("AXES", "LIMIT_NAMES", "MOTION_LIMITS", "POSE_LIMITS", "PoseCheck", "Violation",
                "WorkspaceError", "WorkspaceModel"),
    "envelope": ("EXCURSION_STEP",),
}


def __getattr__(name: str) -> Any:
    for part_name, names in _DEFAULT_NAMES.items():
        if name in names:
            return getattr(default_part(part_name), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def build_workspace(params: Any, check_neutral: bool = True) -> Any:
    """The machine's compiled workspace model of ``params`` (its part ``margins``): the machine and its
    limits packed for the kernels, the assembly branch that of the neutral pose. With
    ``check_neutral`` (default) a neutral pose outside the workspace raises
    :class:`~motionbase.params.ParameterError` naming ``geometry.neutral`` and the limit."""
    return compiled_part(params, "margins").build_workspace(params, check_neutral=check_neutral)


def limit_margins(model: Any, x: np.ndarray) -> np.ndarray:
    """Margins (N, k) of every pose limit at poses ``x`` (N, n), columns as :data:`POSE_LIMITS`."""
    return compiled_part(model.params, "margins").limit_margins(model, x)


def check_poses(model: Any, x: np.ndarray) -> Any:
    """Workspace membership, binding limit and dexterity of poses ``x`` (a :class:`PoseCheck`)."""
    return compiled_part(model.params, "margins").check_poses(model, x)


def homogeneous_jacobian(model: Any, x: np.ndarray) -> np.ndarray:
    """``J~``, the dimensionally homogeneous task Jacobian (N, m, n)."""
    return compiled_part(model.params, "margins").homogeneous_jacobian(model, x)


def jacobian_condition(model: Any, x: np.ndarray) -> np.ndarray:
    """``cond_2(J~)`` (N,), compiled."""
    return compiled_part(model.params, "margins").jacobian_condition(model, x)


def wrench_matrix(model: Any, x: np.ndarray) -> np.ndarray:
    """The platform's wrench matrix (N, 6, 6), dimensionally homogeneous."""
    return compiled_part(model.params, "margins").wrench_matrix(model, x)


def trace_h(model: Any, x: np.ndarray) -> np.ndarray:
    """``tr H`` (N,) of eq. (23), where the paper's forward-kinematics route divides by zero."""
    return compiled_part(model.params, "margins").trace_h(model, x)


def motion_margins(model: Any, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> tuple[np.ndarray, dict]:
    """Margins (N, k) of every limit along a motion (columns :data:`LIMIT_NAMES`) and the raw values."""
    return compiled_part(model.params, "margins").motion_margins(model, x, dx, ddx)


def check_motion(model: Any, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> tuple[list, np.ndarray]:
    """Every limit along a motion: the violations (:class:`Violation`, empty when within limits) and
    the smallest margin of each limit over the motion."""
    return compiled_part(model.params, "margins").check_motion(model, x, dx, ddx)


def excursions(model: Any, neutral: np.ndarray | None = None, tol: float = 1e-12) -> dict:
    """From the neutral pose, along each axis alone, the smallest and largest reachable value:
    ``{axis: {"excursion": [lo, hi], "excursion_limited_by": [name, name]}}``."""
    return compiled_part(model.params, "envelope").excursions(model, neutral, tol)


def envelope(model: Any, neutral: np.ndarray | None = None) -> dict:
    """Speed and acceleration per axis at the neutral pose, the legs that limit them, and the static
    leg forces there."""
    return compiled_part(model.params, "envelope").envelope(model, neutral)


def reach_along(model: Any, directions: np.ndarray, step: float, x0: np.ndarray | None = None,
                reach: float = 1e3, tol: float = 1e-12) -> np.ndarray:
    """For each direction (K, n), the largest ``s`` with the segment from ``x0`` (default neutral) to
    ``x0 + s d`` inside the workspace."""
    return compiled_part(model.params, "envelope").reach_along(model, directions, step, x0, reach, tol)


def static_forces(model: Any, x: np.ndarray) -> np.ndarray:
    """Leg forces (N, m) that hold poses ``x`` at rest (gravity, full dynamics)."""
    return compiled_part(model.params, "envelope").static_forces(model, x)


def capability_arrays(model: Any, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static forces (N, m) and the acceleration interval per axis at rest, ``a_min, a_max`` (N, n)."""
    return compiled_part(model.params, "envelope").capability_arrays(model, x)


def acceleration_capability(model: Any, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Most negative and most positive acceleration (N, n) along each axis at rest at poses ``x``."""
    return compiled_part(model.params, "envelope").acceleration_capability(model, x)


__all__ = [
    "POSE_LIMITS", "MOTION_LIMITS", "LIMIT_NAMES", "AXES", "EXCURSION_STEP",
    "WorkspaceModel", "WorkspaceError", "build_workspace",
    "limit_margins", "check_poses", "PoseCheck", "homogeneous_jacobian", "jacobian_condition",
    "wrench_matrix", "trace_h",
    "excursions", "envelope", "reach_along", "static_forces", "capability_arrays", "acceleration_capability",
    "motion_margins", "check_motion", "Violation",
    "workspace_grid", "WorkspaceGrid", "singularities", "workspace_report", "format_report",
]
