"""What the optimal cueing (:mod:`motionbase.cueing.mpc`) needs of the rotary hexapod: the pose region its
plans stay in, certified inside the workspace (every pose limit but the cranks' angle range, which
linearised rows keep, as the Stewart platform's stroke), and the plant's pieces (cues, crank speeds, motor
torques, crank angles). The room's part ``plan`` (the interface: :mod:`motionbase.machines.rph3.plan`).

The actuators' coordinate is the crank angle: the plant's ``lengths`` are the crank angles ``theta`` (rad),
its ``stroke`` ``cranks.angle_range``, its ``speed_jacobian`` ``J = dtheta/dx`` against ``cranks.speed_max``
(rad/s) and its ``force_map`` the motor torques (N m) against ``cranks.torque_range``."""

from __future__ import annotations

import math

import numpy as np

from ..base import gravity_cue
from ..hexapod import affine_force_map
from ..region import PoseRegion, RegionCache

__all__ = ["certified_region", "plant_parts", "LIVE_RATE_HZ", "LIVE_RATE_MAX_HZ", "LIVE_RATE_WHY"]

#: the live loop with the optimal cueing: its step is the Stewart platform's problem (six axes, six
#: actuators, the affine torques by seven compiled evaluations): 1.4-3.1 ms p50 and 3.5-6.1 ms p99 measured
#: (``cue --algorithm mpc`` on a shared machine), so 100 Hz by default and a tick of 6.7 ms (150 Hz) at most
LIVE_RATE_HZ = 100.0
LIVE_RATE_MAX_HZ = 150.0
LIVE_RATE_WHY = "the rotary hexapod's MPC step takes 1.5-6 ms"

#: the regions certified in this process, by the machine's parameter file, share and grid
_REGIONS = RegionCache()


def _free_limits(rp, margin: float) -> np.ndarray:
    """The packed limits (:func:`.fast.build_limits`) tightened by ``margin``, the crank angles' range
    open (the plant's stroke rows keep it)."""
    from . import fast

    lim = fast.build_limits(rp, margin).copy()
    lim[fast._TLO], lim[fast._THI] = -np.inf, np.inf
    return lim


def certified_region(rp, share: float = 0.95, n: int = 5) -> PoseRegion:
    """The largest (by volume) box cut by a cross-polytope about the rotary hexapod's neutral pose found
    inside its workspace (as :func:`motionbase.machines.stewart6.plan.certified_region`): each candidate
    certified on the points of an ``n^6`` grid of its box (faces and corners included), 8192 Sobol'
    points of it that lie in the region and its axis ends, by the compiled pose test
    (:func:`.fast.inside_batch`) against every pose limit tightened by the guard's 2 % but the crank
    angles' range; the box scaled from the excursions of that limit set (:func:`.workspace.excursions`)."""
    return _REGIONS.get((rp.to_toml(), float(share), int(n)), lambda: _certify(rp, share, n))


def _certify(rp, share: float, n: int) -> PoseRegion:
    from ..hexapod import certify_region
    from . import fast
    from .workspace import excursions

    model, lim = fast.build_model(rp), _free_limits(rp, 0.02)

    def feasible(pts):
        return fast.inside_batch(model, lim, np.ascontiguousarray(pts, dtype=np.float64), check=False)

    return certify_region(rp.neutral_pose, excursions(rp.replace(angle_range=None), tol=1e-9), share, n,
                          feasible)


def plant_parts(rp, share: float, machine) -> dict:
    """The rotary hexapod: its cues, a region certified inside its workspace for every pose limit but the
    crank angles' range, that range as linearised rows 3 % inside each end (the guard keeps 2 %: the plan
    stays clear of the guard's limit by the linearisation's error), crank speeds through its Jacobian
    ``dtheta/dx`` and motor torques through its compiled kernel (both limits tightened by 2 %), and its
    guard after it offline; the weights of heave, roll, pitch serve surge/sway/heave, roll/yaw and
    pitch."""
    from . import fast
    from .cockpit import simulated_cues
    from .kinematics import inverse_kinematics, jacobian

    def cues(x, v, a):
        f, w = simulated_cues(rp, x, v, a)
        return f[0], w[0]

    lim = fast.build_limits(rp, 0.02)
    force_map = affine_force_map(fast, fast.build_model(rp))

    g = float(rp.gravity)

    def static_cues(x):   # the cue at rest: R = Rz(yaw) Rx(roll) Ry(pitch)
        return gravity_cue(g, x[3], x[4])

    stroke = None
    if rp.angle_range is not None:
        lo, hi = rp.angle_range
        stroke = (lo + 0.03 * (hi - lo), hi - 0.03 * (hi - lo))
    has_force = rp.torque_range is not None
    return dict(n=6, neutral=rp.neutral_pose, cues=cues, static_cues=static_cues,
                region=certified_region(rp, share), legs=6,
                speed_jacobian=lambda x: jacobian(rp, x, check=False),
                vmax=math.inf if rp.speed_max is None else 0.98 * rp.speed_max,
                force_map=force_map if has_force else None,
                force_range=(float(lim[fast._FLO]), float(lim[fast._FHI])) if has_force else None,
                guard=machine, weights_of=lambda w: np.array([w[0], w[0], w[0], w[1], w[2], w[1]], float),
                lengths=lambda x: inverse_kinematics(rp, x, check=False)["theta"], stroke=stroke)
