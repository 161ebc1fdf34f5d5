"""The paper's machine's part ``compile``: what ``motionbase compile`` runs of its own kernels.

Every room's ``compile`` module offers the same names:

``sample_params()``
    a parameter set with every optional limit given (so that every limit's kernel path runs).
``PARTS``
    ``(name, run(params), seconds)``: the room's own compiled kernels, each run on a few samples, and
    the seconds each took to compile on a cold cache on the 2-core host (for the scheduler).
``SECONDS``
    the seconds the capabilities' parts (``"guard and live driver"``, ``"washout offline"``,
    ``"closed loop"``, ``"sweep"``) take for this machine, and ``REUSING`` those of them whose kernels
    another machine's parts compile (with several jobs they are queued last).
``SWEEP``
    ``(key, min, max)``: a two-design sweep of one geometry key.
"""

from __future__ import annotations

import numpy as np

from ...params import Parameters

__all__ = ["sample_params", "PARTS", "SECONDS", "REUSING", "SWEEP"]


def sample_params() -> Parameters:
    return Parameters(length_range=np.array([0.7, 1.7]), force_range=np.array([-12000.0, 15000.0]),
                      speed_max=0.6, diameter=0.12, base_cone_deg=45.0, platform_cone_deg=55.0)


def _forces(p: Parameters) -> None:
    from ...trajectory import manoeuvre
    from . import fast
    from .closed_chain import MotionBaseModel
    from .kinematics import inverse_kinematics

    tr = manoeuvre("rph", samples=11)
    model, data = fast.build_model(p), fast.Data()
    F = fast.leg_forces_batch(model, tr.x, tr.dx, tr.ddx)
    fast.leg_forces(model, data, tr.x[0], tr.dx[0], tr.ddx[0])
    k = inverse_kinematics(p, tr.x, tr.dx, tr.ddx)
    fast.forward_kinematics_batch(model, k.q, k.dq, k.ddq, x0=tr.x[0])
    data.x[:], data.valid = tr.x[0], True
    fast.forward_kinematics_sample(model, data, k.q[0], k.dq[0], k.ddq[0])
    fast.task_acceleration(model, data, tr.x[0], tr.dx[0], F[0])
    fast.rk4_step(model, data, tr.x[0], tr.dx[0], F[0], 0.001)
    MotionBaseModel(p).leg_forces_sample(tr.x[0], tr.dx[0], tr.ddx[0])   # the Pinocchio route's kernels


def _workspace(p: Parameters) -> None:
    from ...trajectory import manoeuvre
    from .envelope import capability_arrays, envelope, excursions
    from .margins import build_workspace, check_poses, grid_cells, trace_h

    ws = build_workspace(p)
    x = manoeuvre("rph", samples=11).x
    check_poses(ws, x)
    excursions(ws)
    envelope(ws)
    grid_cells(ws, 5)        # what the workspace maps run (motionbase.workspace.workspace_grid)
    capability_arrays(ws, x)
    trace_h(ws, x)


def _motion_pass(p: Parameters) -> None:
    """The sweep's motion pass called on its own, as ``motionbase bench`` times it: the sweep inlines
    it into each design's kernel, so that call is a specialisation of its own (30 s to compile)."""
    from .margins import build_workspace
    from .sweep import _motion_soa, manoeuvre

    ws = build_workspace(p)
    motions = np.ascontiguousarray(np.concatenate(manoeuvre(p, "rph", 25), 1).T)   # (9, N), as a sweep's
    _motion_soa(ws.theta, ws.lim.copy(), motions, np.empty((25, motions.shape[1])))


PARTS = (
    ("leg forces, kinematics, forward dynamics", _forces, 34.0),
    ("workspace", _workspace, 28.0),
    ("the benchmark's sweep motion pass", _motion_pass, 30.0),
)
SECONDS = {"guard and live driver": 40.0, "washout offline": 2.0, "closed loop": 29.0, "sweep": 76.0}
REUSING: tuple[str, ...] = ()
SWEEP = ("geometry.base_side", 1.9, 2.1)
