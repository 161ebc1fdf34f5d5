"""Compile every kernel now (``motionbase compile``), not at its first use.

The compiled paths (numba) are built the first time a process calls them and cached on disk beside
the package (``__pycache__``); every later process loads them in a fraction of a second. The first
``motionbase live`` after an installation would otherwise spend half a minute compiling before its
first tick, and a test run would compile the same kernels in several processes at once. This runs a
few samples through every compiled capability of one machine: the leg forces, kinematics and forward
dynamics, the workspace and its envelope, the guard and the live driver, the classical washout
(streamed and offline), the closed-loop plants with every actuator and controller, and the sweep.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["compile_machine", "MACHINES"]

MACHINES = ("rph3", "stewart6")


def _rph3(say) -> None:
    from .control import Plant
    from .control.controllers import CONTROLLERS, make_controller
    from .control.simulate import track
    from .cueing import cue_flight
    from .cueing.flight import level_flight
    from .machines import machine_for
    from .machines.rph3 import fast
    from .params import Parameters
    from .sweep.space import space_from_dict
    from .sweep.table import build_job, evaluate_values
    from .trajectory import manoeuvre
    from .workspace import build_workspace, check_poses, envelope, excursions, workspace_grid

    p = Parameters(length_range=np.array([0.7, 1.7]), force_range=np.array([-12000.0, 15000.0]),
                   speed_max=0.6, diameter=0.12, base_cone_deg=45.0, platform_cone_deg=55.0)
    tr = manoeuvre("rph", samples=11)
    say("leg forces, kinematics, forward dynamics")
    model, data = fast.build_model(p), fast.Data()
    F = fast.leg_forces_batch(model, tr.x, tr.dx, tr.ddx)
    fast.leg_forces(model, data, tr.x[0], tr.dx[0], tr.ddx[0])
    from .machines.rph3.kinematics import inverse_kinematics

    k = inverse_kinematics(p, tr.x, tr.dx, tr.ddx)
    fast.forward_kinematics_batch(model, k.q, k.dq, k.ddq, x0=tr.x[0])
    data.x[:], data.valid = tr.x[0], True
    fast.forward_kinematics_sample(model, data, k.q[0], k.dq[0], k.ddq[0])
    fast.task_acceleration(model, data, tr.x[0], tr.dx[0], F[0])
    fast.rk4_step(model, data, tr.x[0], tr.dx[0], F[0], 0.001)
    say("workspace")
    ws = build_workspace(p)
    check_poses(ws, tr.x)
    excursions(ws)
    envelope(ws)
    workspace_grid(ws, 5)
    _common(machine_for(p), say)
    say("washout offline")
    cue_flight(p, level_flight(2.0))
    say("closed loop")
    _loops(p, Plant, CONTROLLERS, make_controller, track, manoeuvre("heave", samples=5, period=0.02))
    say("sweep")
    space = space_from_dict({"sweep": {"geometry.base_side": {"min": 1.9, "max": 2.1, "count": 2}}}, p)
    evaluate_values(build_job(space), space.values(0, 2))


def _stewart6(say) -> None:
    from .control import Plant
    from .control.controllers import CONTROLLERS, make_controller
    from .control.simulate import track
    from .cueing.flight import level_flight
    from .cueing.washout6 import cue_flight6
    from .machines import machine_for
    from .machines.stewart6 import StewartParameters, fast
    from .params import Parameters
    from .sweep.space import space_from_dict
    from .sweep.table import build_job, evaluate_values

    sp = StewartParameters(base_radius=1.0, platform_radius=0.52, base_half_angle_deg=7.0,
                           platform_half_angle_deg=12.0, heave_range=(0.6, 1.4),
                           shared=Parameters(length_range=np.array([1.078, 1.369]),
                                             force_range=np.array([-12000.0, 15000.0]), speed_max=0.6,
                                             diameter=0.12, base_cone_deg=45.0, platform_cone_deg=60.0))
    say("leg forces")
    model = fast.build_model(sp)
    X = np.tile(sp.neutral_pose, (4, 1))
    fast.leg_forces_batch(model, X, np.zeros_like(X), np.zeros_like(X))
    fast.leg_forces_sample(model, X[0], np.zeros(6), np.zeros(6), np.empty(fast.WORK_SIZE), np.empty(6))
    fast.inside_batch(model, fast.build_limits(sp), X)
    _common(machine_for(sp), say)
    say("washout offline")
    cue_flight6(sp, level_flight(2.0))
    say("closed loop")
    from .compare_machines import MachineSpec, standard_manoeuvre
    from .trajectory import Trajectory

    t, x, dx, ddx = standard_manoeuvre(MachineSpec("stewart6", sp, ""), "heave", 5, 0.02)
    _loops(sp, Plant, CONTROLLERS, make_controller, track, Trajectory(t, x, dx, ddx))
    say("sweep")
    space = space_from_dict({"sweep": {"geometry.base_radius": {"min": 0.95, "max": 1.05, "count": 2}}}, sp)
    evaluate_values(build_job(space), space.values(0, 2))


def _common(machine, say) -> None:
    """The guard and the live driver with the classical washout (streamed), for ``machine``."""
    from .guard import Guard
    from .live.driver import Driver

    say("guard and live driver")
    n = machine.n_dof
    g = Guard(machine, 0.002)
    T = np.zeros(3 * n)
    T[:n] = machine.neutral
    g.step(T)
    d = Driver(machine, 500.0)
    d.feed(float("nan"), (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), 0.0)
    for i in range(3):
        d.tick(i * 0.002)


def _loops(params, Plant, controllers, make_controller, track, traj) -> None:
    for act in ("ideal", "hydraulic", "electric"):
        plant = Plant(params, act)
        for name in controllers:
            track(plant, make_controller(name, params, plant), traj, settle=0.0)


def compile_machine(name: str, progress=None) -> float:
    """Run every compiled capability of the machine ``name`` (:data:`MACHINES`) once; the seconds it
    took (compiling, on a cold cache; loading, on a warm one)."""
    if name not in MACHINES:
        raise ValueError(f"unknown machine {name!r} (known: {', '.join(MACHINES)})")
    say = progress or (lambda what: None)
    t0 = time.perf_counter()
    (_rph3 if name == "rph3" else _stewart6)(say)
    return time.perf_counter() - t0
