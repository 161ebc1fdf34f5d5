"""The paper's machine, ``rph3``: heave ``h``, roll ``phi``, pitch ``psi`` on three UPS legs.

Declares the machine for the capabilities that are generic over it (see
:mod:`motionbase.machines`) on top of the modules that hold its equations:
:mod:`.kinematics`, :mod:`.noc`, :mod:`.fast`, the compiled limit margins of :mod:`.margins`,
the opened tree as :mod:`.urdf` and :mod:`.mjcf` (the room's modules; ``motionbase.kinematics`` and
the other old names are the same module objects).

The evaluation kernel :func:`evaluate` is the pose test of
:func:`.margins._feasible` (every pose limit of ``docs/model.md``),
the leg lengths of the closed-form IK (eq. 1-4), the leg rates ``dq = J_x dx`` (eq. 6-9)
and the leg forces of :func:`.fast._forces` (eq. 34, body by body).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ...errors import InputError, OutsideWorkspaceError, SingularityError
from ...params import Parameters, check_motion_dofs
from ..base import FORCE, POSE, SINGULAR, SPEED, Machine, MachineError, motion_limits
from .cockpit import simulated_cues
from .fast import _JIT, _forces
from .margins import (
    _BASE,
    _CBASE,
    _CPLAT,
    _DIAM,
    _FHI,
    _FLO,
    _HHI,
    _HLO,
    _LOGC,
    _PLAT,
    _QHI,
    _QLO,
    _VMAX,
    _feasible,
    _geometry,
    build_workspace,
)

__all__ = ["NAME", "PARAMETERS", "load",
           "machine", "evaluate", "DOF_NAMES", "DOF_UNITS", "ACCELERATION_MAX", "JERK_MAX", "InputError",
           "OutsideWorkspaceError", "SingularityError"]

#: the room's name in :data:`motionbase.machines.ROOMS`, its parameters' type and their loader
NAME = "rph3"
PARAMETERS = Parameters


def load(path) -> Parameters:
    """The paper's machine's parameters of a file (``None``: the defaults):
    :func:`motionbase.params.load_params`."""
    from ...params import load_params

    return load_params(path)


DOF_NAMES = ("h", "phi", "psi")
DOF_UNITS = ("m", "rad", "rad")
#: ``[motion]`` defaults (docs/model.md): 5 m/s^2 in heave (the guard's box before the motion table,
#: about half a g), 4 rad/s^2 in roll and pitch; jerk ten times that per second (full acceleration
#: reached in 0.1 s, the order of a hydraulic motion base's response)
ACCELERATION_MAX = (5.0, 4.0, 4.0)
JERK_MAX = (50.0, 40.0, 40.0)
_W_P, _W_E, _W_Q, _W_T = 0, 9, 18, 21  # offsets in the scratch vector: A_i (9), e_i (9), q (3), tau (3)
_WORK = 24


@nb.njit(**_JIT)
def evaluate(th, lim, x, dx, ddx, J, work, out):
    """Leg lengths, rates and forces at ``(x, dx, ddx)`` into ``out`` (9,); the violated limits
    as a bit mask (:mod:`motionbase.machines`)."""
    P, E, Q, tau = work[_W_P:_W_E], work[_W_E:_W_Q], work[_W_Q:_W_T], work[_W_T:_WORK]
    bad = 0
    if not _feasible(th, lim, x[0], x[1], x[2], P, E, Q):
        bad |= POSE
    _geometry(th, x[0], x[1], x[2], P, E, Q)
    f = out[6:9]
    det = _forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], ddx[0], ddx[1], ddx[2], J, tau, f)
    for i in range(3):
        out[i] = Q[i]
        dq = J[i, 0] * dx[0] + J[i, 1] * dx[1] + J[i, 2] * dx[2]
        out[3 + i] = dq
        if not abs(dq) <= lim[_VMAX]:
            bad |= SPEED
        if not (lim[_FLO] <= f[i] <= lim[_FHI]):
            bad |= FORCE
    if not abs(det) > 1e-12:
        bad |= SINGULAR
    return bad


def _plan():
    from . import plan

    return plan


def _shrink(lo: float, hi: float, margin: float) -> tuple[float, float]:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return lo, hi
    w = margin * (hi - lo)
    return lo + w, hi - w


def limits(params: Parameters, margin: float) -> np.ndarray:
    """The packed limit vector of :mod:`.margins` with every limit tightened by
    ``margin``: ranges (heave, length, force) lose ``margin`` of their width at each end, the cones
    and ``singular_cond`` a share ``margin`` of their value, ``diameter`` grows by it, ``speed_max``
    shrinks by it."""
    if not 0.0 <= margin < 0.5:
        raise MachineError(f"the safety margin must be from 0 to 0.5, got {margin:g}")
    lim = np.array(build_workspace(params, check_neutral=False).lim)
    lim[_HLO], lim[_HHI] = _shrink(lim[_HLO], lim[_HHI], margin)
    lim[_QLO], lim[_QHI] = _shrink(lim[_QLO], lim[_QHI], margin)
    lim[_FLO], lim[_FHI] = _shrink(lim[_FLO], lim[_FHI], margin)
    for ic, ia in ((_CBASE, _BASE), (_CPLAT, _PLAT)):
        if math.isfinite(lim[ia]):
            lim[ia] *= 1.0 - margin
            lim[ic] = math.cos(lim[ia])
    if math.isfinite(lim[_DIAM]):
        lim[_DIAM] *= 1.0 + margin
    lim[_LOGC] = math.log(max(1.0 + 1e-9, params.singular_cond * (1.0 - margin)))
    lim[_VMAX] *= 1.0 - margin
    lim.flags.writeable = False
    return lim


def _static_ok(th: np.ndarray, lim: np.ndarray, x: np.ndarray) -> int:
    z = np.zeros(3)
    return int(evaluate(th, lim, np.asarray(x, np.float64), z, z, np.empty((3, 3)), np.empty(_WORK),
                        np.empty(9)))


def machine(params: Parameters, margin: float = 0.02) -> Machine:
    """The paper's machine; park pose: level at the lowest heave (1 mm steps) where every limit
    tightened by ``margin`` holds at rest (static leg forces included)."""
    check_motion_dofs(params, DOF_NAMES)
    th = np.asarray(build_workspace(params, check_neutral=False).theta)
    lim = limits(params, margin)
    neutral = np.array(params.neutral_pose, np.float64)
    if _static_ok(th, lim, neutral):
        raise MachineError(f"the neutral pose (h = {neutral[0]:.4f} m, phi = {math.degrees(neutral[1]):.2f} "
                           f"deg, psi = {math.degrees(neutral[2]):.2f} deg) is not inside every limit with "
                           f"a {100 * margin:g} % margin")
    lo = params.heave_range[0]
    park = None
    for h in np.arange(lo, neutral[0] + 5e-4, 1e-3):
        if not _static_ok(th, lim, np.array([h, 0.0, 0.0])):
            park = np.array([h, 0.0, 0.0])
            break
    if park is None:
        park = neutral.copy()
    q = params.length_range
    if q is None:  # the stroke the legs use over the heave range x +-45 deg (for integer formats)
        from .kinematics import inverse_kinematics

        hs = np.linspace(*params.heave_range, 9)
        a = np.radians(np.linspace(-45, 45, 9))
        X = np.array([[h, p, s] for h in hs for p in a for s in a])
        Q = inverse_kinematics(params, X).q
        q = np.array([float(Q.min()), float(Q.max())])
    for a in (neutral, park, th):
        a.flags.writeable = False
    stroke = np.array(q, np.float64)
    stroke.flags.writeable = False
    m = Machine("rph3", params, DOF_NAMES, DOF_UNITS, 3, neutral, park, stroke, th, evaluate,
                   lambda m: limits(params, m),
                   acceleration_max=motion_limits(params.acceleration_max, ACCELERATION_MAX),
                   jerk_max=motion_limits(params.jerk_max, JERK_MAX),
                   cues=lambda x, dx, ddx: simulated_cues(params, x, dx, ddx),
                   leg_speed_max=math.inf if params.speed_max is None else float(params.speed_max),
                   kernel_id=0,
                   # without legs.length_range the legs' sweep over the heave range and +-45 deg is the
                   # stroke the integer output formats scale over (docs/live.md): nothing missing
                   stroke_missing=None)
    # what the optimal cueing needs of it, given the machine itself (its room's plan.py, imported on use)
    object.__setattr__(m, "plant_parts", lambda share=0.95: _plan().plant_parts(params, share, m))
    return m
