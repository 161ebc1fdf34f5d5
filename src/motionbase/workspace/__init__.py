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
"""

from ..machines.rph3.margins import (
    AXES,
    LIMIT_NAMES,
    MOTION_LIMITS,
    POSE_LIMITS,
    PoseCheck,
    Violation,
    WorkspaceError,
    WorkspaceModel,
    build_workspace,
    check_motion,
    check_poses,
    homogeneous_jacobian,
    jacobian_condition,
    limit_margins,
    motion_margins,
    trace_h,
    wrench_matrix,
)
from .envelope import (
    EXCURSION_STEP,
    acceleration_capability,
    capability_arrays,
    envelope,
    excursions,
    reach_along,
    static_forces,
)
from .maps import WorkspaceGrid, workspace_grid
from .report import format_report, workspace_report
from .singularity import singularities

__all__ = [
    "POSE_LIMITS", "MOTION_LIMITS", "LIMIT_NAMES", "AXES", "EXCURSION_STEP",
    "WorkspaceModel", "WorkspaceError", "build_workspace",
    "limit_margins", "check_poses", "PoseCheck", "homogeneous_jacobian", "jacobian_condition",
    "wrench_matrix", "trace_h",
    "excursions", "envelope", "reach_along", "static_forces", "capability_arrays", "acceleration_capability",
    "motion_margins", "check_motion", "Violation",
    "workspace_grid", "WorkspaceGrid", "singularities", "workspace_report", "format_report",
]
