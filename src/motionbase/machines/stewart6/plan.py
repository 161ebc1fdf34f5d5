"""What the optimal cueing (:mod:`motionbase.cueing.mpc`) needs of the Stewart platform: the pose region
its plans stay in, certified inside the workspace (every pose limit but the stroke, which linearised rows
keep), and the plant's pieces (cues, leg speeds, forces, strokes). The room's part ``plan`` (the
interface: :mod:`motionbase.machines.rph3.plan`)."""

from __future__ import annotations

import math

import numpy as np

from ..base import gravity_cue
from ..hexapod import affine_force_map
from ..region import PoseRegion, RegionCache

__all__ = ["certified_region", "plant_parts", "LIVE_RATE_HZ", "LIVE_RATE_MAX_HZ", "LIVE_RATE_WHY"]

#: the live loop with the optimal cueing: its step takes 3.1-3.2 ms p50 and 5.9-6.6 ms p99
#: (docs/machines.md), so 100 Hz by default and a tick of 6.7 ms (150 Hz) at most
LIVE_RATE_HZ = 100.0
LIVE_RATE_MAX_HZ = 150.0
LIVE_RATE_WHY = "the Stewart platform's MPC step takes 3-7 ms"

#: the regions certified in this process, by the machine's parameter file, share and grid (a few
#: seconds each: an optimal cueing and its oracle on the same machine certify once)
_REGIONS = RegionCache()


def certified_region(sp, share: float = 0.95, n: int = 5) -> PoseRegion:
    """The largest (by volume) box cut by a cross-polytope about the Stewart platform's neutral pose
    found inside its workspace (as :func:`motionbase.machines.rph3.plan.certified_region`, in six
    dimensions): each candidate
    certified on the points of an ``n^6`` grid of its box (faces and corners included), 8192
    Sobol' points of it that lie in the region and points on its surface and a shell inside it
    (:func:`~motionbase.machines.region.surface_points`), by :func:`.workspace.inside_batch`."""
    return _REGIONS.get((sp.to_toml(), float(share), int(n)), lambda: _certify(sp, share, n))


def _certify(sp, share: float, n: int) -> PoseRegion:
    from ..hexapod import certify_region
    from .workspace import excursions, inside_batch

    return certify_region(sp.neutral_pose, excursions(sp, tol=1e-9), share, n,
                          lambda pts: inside_batch(sp, pts))


def plant_parts(sp, share: float, machine) -> dict:
    """The Stewart platform: its cues, a region certified inside its workspace for every pose limit
    but the stroke, the stroke as linearised rows 3 % inside each end (the guard keeps 2 %: the plan
    stays clear of the guard's limit by the linearisation's error), leg speeds through its Jacobian
    and leg forces through its compiled kernel (both limits tightened by 2 %), and its guard after it
    offline; the weights of heave, roll, pitch serve surge/sway/heave, roll/yaw and pitch."""
    from dataclasses import replace

    from . import fast
    from .cockpit import simulated_cues
    from .kinematics import inverse_kinematics, jacobian

    def cues(x, v, a):
        f, w = simulated_cues(sp, x, v, a)
        return f[0], w[0]

    lim = fast.build_limits(sp, 0.02)
    force_map = affine_force_map(fast, fast.build_model(sp))

    g = float(sp.shared.gravity)

    def static_cues(x):   # the cue at rest: R = Rz(yaw) Rx(roll) Ry(pitch)
        return gravity_cue(g, x[3], x[4])

    vmax = sp.shared.speed_max
    stroke = None
    if sp.shared.length_range is not None:
        lo, hi = sp.shared.length_range
        stroke = (lo + 0.03 * (hi - lo), hi - 0.03 * (hi - lo))
    has_force = sp.shared.force_range is not None
    # the region keeps the other pose limits (certified without the stroke, which the rows keep)
    free = replace(sp, shared=sp.shared.replace(length_range=None))
    return dict(n=6, neutral=sp.neutral_pose, cues=cues, static_cues=static_cues,
                region=certified_region(free, share), legs=6,
                speed_jacobian=lambda x: jacobian(sp, x), vmax=math.inf if vmax is None else 0.98 * vmax,
                force_map=force_map if has_force else None,
                force_range=(float(lim[fast._FLO]), float(lim[fast._FHI])) if has_force else None,
                guard=machine, weights_of=lambda w: np.array([w[0], w[0], w[0], w[1], w[2], w[1]], float),
                lengths=lambda x: inverse_kinematics(sp, x)["q"], stroke=stroke)


