"""What the optimal cueing (:mod:`motionbase.cueing.mpc`) needs of the paper's machine: the pose region
its plans stay in, certified inside the workspace, and the plant's pieces (cues, leg speeds, forces).

The room's part ``plan``; its interface (the same in every room's ``plan.py``):
``certified_region(params, share=0.95, n=...)`` the :class:`~motionbase.machines.region.PoseRegion` the
plans stay in (``n`` the grid per axis it is certified on, the room's default when not given);
``plant_parts(params, share, machine)`` the fields of :class:`motionbase.cueing.mpc.Plant`;
``LIVE_RATE_HZ`` the ``live`` loop's default rate with the optimal cueing, and ``LIVE_RATE_MAX_HZ`` the
highest rate its step holds (``inf``: no bound known), ``LIVE_RATE_WHY`` why (empty when unbounded).
"""

from __future__ import annotations

import numpy as np

from ...params import Parameters
from ..base import gravity_cue
from ..region import PoseRegion, RegionCache

__all__ = ["certified_region", "plant_parts", "LIVE_RATE_HZ", "LIVE_RATE_MAX_HZ", "LIVE_RATE_WHY"]

#: the live loop with the optimal cueing: its default rate, no bound known on it (its step is about 0.5 ms
#: p50, 1 ms p99: docs/mpc.md)
LIVE_RATE_HZ = 500.0
LIVE_RATE_MAX_HZ = float("inf")
LIVE_RATE_WHY = ""


#: the regions certified in this process, by the machine's parameter file, share, grid, limits and
#: centres
_REGIONS = RegionCache()


def certified_region(params: Parameters, share: float = 0.95, n: int = 13,
                     lim: np.ndarray | None = None, centres: int = 9) -> PoseRegion:
    """The largest (by volume) :class:`PoseRegion` found inside the workspace that holds the neutral
    pose: about each of ``centres`` level poses spread over the heave excursion (the neutral pose
    first), box scales ``lam`` of each axis' excursion from that centre (times ``share``) and
    octahedron cuts ``corner`` tried, each certified when every point of an ``n^3`` grid of its box
    (faces and corners included), of 4096 Sobol' points of it and of the octahedron's vertices that
    lies in the region passes every pose limit of ``lim``
    (:func:`~motionbase.machines.region.best_centred_region`); the box is scaled from the
    excursions inside ``lim`` too (scaled from the parameters' own, its tip above a centre near
    the stroke's top lay beyond the guard's limit, off the grid: the guard froze the machine
    short of the plan). The convex set the QP keeps the pose in:
    the box alone reaches the corners but not the axis ends, the octahedron the axis ends but not the
    corners (the workspace of a parallel machine is rounder than a box), and a centre above or below
    the neutral pose gives the tilt a machine parked near a stroke end has only there (a short
    stroke: 3.5 deg of pitch about its neutral heave, 18 deg 11 cm higher). ``lim``: the packed limit
    vector certified against (default the parameters' own; :func:`plant_parts` gives the machine's
    limits tightened by the guard's margin, as the guard keeps them: a plan to the true stroke end is
    one the guard brakes). The region is written about the neutral pose (``P (x - x_n)``)."""
    key = (params.to_toml(), float(share), int(n), None if lim is None else np.asarray(lim).tobytes(),
           int(centres))
    return _REGIONS.get(key, lambda: _certify(params, share, n, lim, centres))


def _certify(params: Parameters, share: float, n: int, lim: np.ndarray | None, centres: int) -> PoseRegion:
    from ..region import best_centred_region, unit_points
    from .envelope import excursions
    from .margins import WorkspaceModel, build_workspace, check_poses

    model = build_workspace(params)
    tight = model if lim is None else WorkspaceModel(model.params, model.theta, lim, model.neutral)
    x_n = np.asarray(params.neutral_pose, float)
    axes = ("heave", "roll", "pitch")

    def bounds_about(c):   # the box from the excursions inside the limits certified against
        exc = excursions(tight, c)
        lo = np.array([exc[a]["excursion"][0] for a in axes])
        hi = np.array([exc[a]["excursion"][1] for a in axes])
        return (lo - c) * share, (hi - c) * share

    h_lo, h_hi = excursions(model)["heave"]["excursion"]
    heaves = np.linspace(h_lo, h_hi, centres + 2)[1:-1] if centres > 0 else np.empty(0)
    cands = [x_n] + [np.array([h, x_n[1], x_n[2]]) for h in heaves]

    def feasible(pts):
        return check_poses(tight, pts).feasible

    return best_centred_region(x_n, cands, bounds_about, unit_points(3, n, 4096), feasible,
                               np.linspace(1.0, 0.3, 15), (3.0, 2.5, 2.0, 1.75, 1.5, 1.3, 1.15, 1.0))


def plant_parts(params: Parameters, share: float, machine) -> dict:
    """What the optimal cueing needs of the paper's machine (:class:`motionbase.cueing.mpc.Plant`'s fields):
    its cues, the region certified inside its workspace, leg speeds and affine leg forces through its
    compiled kernel (every limit, the region's too, tightened by the guard's 2 %)."""
    from .cockpit import simulated_cues
    from .margins import _FHI, _FLO, _VMAX

    lim = machine.limits(0.02)
    J, work, ev, eye = np.zeros((3, 3)), np.zeros(64), np.zeros(9), np.eye(3)

    def legs(x, v, a):
        machine.evaluate(machine.theta, lim, x, v, a, J, work, ev)
        return J, ev[6:9]

    def speed_jacobian(x):
        return legs(x, np.zeros(3), np.zeros(3))[0].copy()

    def force_map(x, v):
        f0 = legs(x, v, np.zeros(3))[1].copy()
        Af = np.empty((3, 3))
        for j in range(3):
            Af[:, j] = legs(x, v, eye[j])[1] - f0
        return f0, Af

    def cues(x, v, a):
        f, w = simulated_cues(params, x[None], v[None], a[None])
        return f[0], w[0]

    g = float(params.gravity)

    def static_cues(x):   # the cue at rest: R = Rx(phi) Ry(psi)
        return gravity_cue(g, x[1], x[2])

    has_force = bool(np.isfinite(lim[_FLO]) and np.isfinite(lim[_FHI]))
    return dict(n=3, neutral=np.asarray(params.neutral_pose, float), cues=cues, static_cues=static_cues,
                region=certified_region(params, share, lim=lim), legs=3, speed_jacobian=speed_jacobian,
                vmax=float(lim[_VMAX]), force_map=force_map if has_force else None,
                force_range=(float(lim[_FLO]), float(lim[_FHI])) if has_force else None, guard=machine,
                weights_of=lambda w: np.asarray(w, float))


