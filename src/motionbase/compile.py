"""Compile every kernel now (``motionbase compile``), not at its first use.

The compiled paths (numba) are built the first time a process calls them and cached on disk beside
the package (``__pycache__``); every later process loads them in a fraction of a second. The first
``motionbase live`` after an installation would otherwise spend half a minute compiling before its
first tick, and a test run would compile the same kernels in several processes at once. This runs a
few samples through every compiled capability of one machine: the leg forces, kinematics and forward
dynamics, the workspace and its envelope, the guard and the live driver, the classical washout
(streamed and offline), the closed-loop plants with every actuator and controller, and the sweep
(with the motion pass the benchmark times on its own).

Each machine's work is cut into parts (:func:`part_names`). ``jobs`` > 1 compiles the parts of
the machines asked for in that many processes at once, the longest first (numba compiles in one
thread); the kernels both machines share (the guard's step, the closed-loop plant behind one
machine id) are compiled by the paper's machine's parts, so the Stewart platform's parts that
only load them run last.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context

import numpy as np

__all__ = ["compile_machine", "compile_machines", "compile_part", "part_names", "MACHINES"]

MACHINES = ("rph3", "stewart6")


def _rph3_params():
    from .params import Parameters

    return Parameters(length_range=np.array([0.7, 1.7]), force_range=np.array([-12000.0, 15000.0]),
                      speed_max=0.6, diameter=0.12, base_cone_deg=45.0, platform_cone_deg=55.0)


def _stewart6_params():
    from .machines.stewart6 import StewartParameters
    from .params import Parameters

    return StewartParameters(base_radius=1.0, platform_radius=0.52, base_half_angle_deg=7.0,
                             platform_half_angle_deg=12.0, heave_range=(0.6, 1.4),
                             shared=Parameters(length_range=np.array([1.078, 1.369]),
                                               force_range=np.array([-12000.0, 15000.0]), speed_max=0.6,
                                               diameter=0.12, base_cone_deg=45.0, platform_cone_deg=60.0))


def _rph3_forces() -> None:
    from .machines.rph3 import fast
    from .machines.rph3.kinematics import inverse_kinematics
    from .trajectory import manoeuvre

    p, tr = _rph3_params(), manoeuvre("rph", samples=11)
    model, data = fast.build_model(p), fast.Data()
    F = fast.leg_forces_batch(model, tr.x, tr.dx, tr.ddx)
    fast.leg_forces(model, data, tr.x[0], tr.dx[0], tr.ddx[0])
    k = inverse_kinematics(p, tr.x, tr.dx, tr.ddx)
    fast.forward_kinematics_batch(model, k.q, k.dq, k.ddq, x0=tr.x[0])
    data.x[:], data.valid = tr.x[0], True
    fast.forward_kinematics_sample(model, data, k.q[0], k.dq[0], k.ddq[0])
    fast.task_acceleration(model, data, tr.x[0], tr.dx[0], F[0])
    fast.rk4_step(model, data, tr.x[0], tr.dx[0], F[0], 0.001)
    from .machines.rph3.closed_chain import MotionBaseModel

    MotionBaseModel(p).leg_forces_sample(tr.x[0], tr.dx[0], tr.ddx[0])   # the Pinocchio route's kernels


def _rph3_workspace() -> None:
    from .trajectory import manoeuvre
    from .workspace import build_workspace, check_poses, envelope, excursions, workspace_grid

    ws = build_workspace(_rph3_params())
    check_poses(ws, manoeuvre("rph", samples=11).x)
    excursions(ws)
    envelope(ws)
    workspace_grid(ws, 5)


def _rph3_washout() -> None:
    from .cueing import cue_flight
    from .cueing.flight import level_flight

    cue_flight(_rph3_params(), level_flight(2.0))


def _rph3_loops() -> None:
    from .trajectory import manoeuvre

    _loops(_rph3_params(), manoeuvre("heave", samples=5, period=0.02))


def _rph3_sweep_space():
    from .sweep.space import space_from_dict

    return space_from_dict({"sweep": {"geometry.base_side": {"min": 1.9, "max": 2.1, "count": 2}}},
                           _rph3_params())


def _rph3_sweep() -> None:
    from .sweep.table import build_job, evaluate_values

    space = _rph3_sweep_space()
    evaluate_values(build_job(space), space.values(0, 2))


def _rph3_motion_pass() -> None:
    """The sweep's motion pass called on its own, as ``motionbase bench`` times it: the sweep inlines
    it into each design's kernel, so that call is a specialisation of its own (30 s to compile)."""
    from .sweep.kernels import _motion_soa
    from .sweep.table import build_job
    from .workspace import build_workspace

    space = _rph3_sweep_space()
    job = build_job(space)
    ws = build_workspace(space.parameters(space.values(0, 1)[0]))
    _motion_soa(ws.theta, ws.lim.copy(), job.motions, np.empty((25, job.motions.shape[1])))


def _stewart6_forces() -> None:
    from .machines.stewart6 import fast

    sp = _stewart6_params()
    model = fast.build_model(sp)
    X = np.tile(sp.neutral_pose, (4, 1))
    fast.leg_forces_batch(model, X, np.zeros_like(X), np.zeros_like(X))
    fast.leg_forces_sample(model, X[0], np.zeros(6), np.zeros(6), np.empty(fast.WORK_SIZE), np.empty(6))
    fast.inside_batch(model, fast.build_limits(sp), X)


def _stewart6_washout() -> None:
    from .cueing.flight import level_flight
    from .cueing.washout6 import cue_flight6

    cue_flight6(_stewart6_params(), level_flight(2.0))


def _stewart6_loops() -> None:
    from .compare_machines import MachineSpec, standard_manoeuvre
    from .trajectory import Trajectory

    sp = _stewart6_params()
    t, x, dx, ddx = standard_manoeuvre(MachineSpec("stewart6", sp, ""), "heave", 5, 0.02)
    _loops(sp, Trajectory(t, x, dx, ddx))


def _stewart6_sweep() -> None:
    from .sweep.space import space_from_dict
    from .sweep.table import build_job, evaluate_values

    space = space_from_dict({"sweep": {"geometry.base_radius": {"min": 0.95, "max": 1.05, "count": 2}}},
                            _stewart6_params())
    evaluate_values(build_job(space), space.values(0, 2))


def _live(params) -> None:
    """The guard and the live driver with the classical washout (streamed), for ``params``."""
    from .guard import Guard
    from .live.driver import Driver
    from .machines import machine_for

    machine = machine_for(params)
    n = machine.n_dof
    g = Guard(machine, 0.002)
    T = np.zeros(3 * n)
    T[:n] = machine.neutral
    g.step(T)
    d = Driver(machine, 500.0)
    d.feed(float("nan"), (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), 0.0)
    for i in range(3):
        d.tick(i * 0.002)


def _loops(params, traj) -> None:
    from .control import Plant
    from .control.controllers import CONTROLLERS, make_controller
    from .control.simulate import track

    for act in ("ideal", "hydraulic", "electric"):
        plant = Plant(params, act)
        for name in CONTROLLERS:
            track(plant, make_controller(name, params, plant), traj, settle=0.0)


# machine -> its parts in the order one process runs them: (name, function, seconds to compile on a
# cold cache, one after the other on the 2-core host of 2026-12-22, the paper's machine's first: the
# Stewart platform's "guard and live driver" and "closed loop" then load the shared kernels).
_PARTS: dict[str, tuple[tuple[str, Callable[[], None], float], ...]] = {
    "rph3": (
        ("leg forces, kinematics, forward dynamics", _rph3_forces, 34.0),
        ("workspace", _rph3_workspace, 28.0),
        ("guard and live driver", lambda: _live(_rph3_params()), 40.0),
        ("washout offline", _rph3_washout, 2.0),
        ("closed loop", _rph3_loops, 29.0),
        ("sweep", _rph3_sweep, 76.0),
        ("the benchmark's sweep motion pass", _rph3_motion_pass, 30.0),
    ),
    "stewart6": (
        ("leg forces", _stewart6_forces, 30.0),
        ("guard and live driver", lambda: _live(_stewart6_params()), 7.0),
        ("washout offline", _stewart6_washout, 5.0),
        ("closed loop", _stewart6_loops, 2.0),
        ("sweep", _stewart6_sweep, 84.0),
    ),
}
# the parts whose kernels the paper's machine's parts compile: with several jobs, queued last
_REUSING = {("stewart6", "guard and live driver"), ("stewart6", "closed loop")}


def part_names(machine: str) -> tuple[str, ...]:
    """The parts of ``machine``'s compile work, in the order :func:`compile_machine` runs them."""
    return tuple(name for name, _, _ in _parts(machine))


def _parts(machine: str):
    if machine not in MACHINES:
        raise ValueError(f"unknown machine {machine!r} (known: {', '.join(MACHINES)})")
    return _PARTS[machine]


def compile_part(machine: str, part: str) -> float:
    """Run one part (:func:`part_names`) of ``machine``'s compiled capabilities once; the seconds."""
    for name, run, _ in _parts(machine):
        if name == part:
            t0 = time.perf_counter()
            run()
            return time.perf_counter() - t0
    raise ValueError(f"unknown part {part!r} of {machine} (known: {', '.join(part_names(machine))})")


def compile_machine(name: str, progress: Callable[[str], None] | None = None) -> float:
    """Run every compiled capability of the machine ``name`` (:data:`MACHINES`) once, in this
    process; the seconds it took (compiling, on a cold cache; loading, on a warm one)."""
    parts = _parts(name)
    say = progress or (lambda what: None)
    t0 = time.perf_counter()
    for part, run, _ in parts:
        say(part)
        run()
    return time.perf_counter() - t0


def compile_machines(names: tuple[str, ...] = MACHINES, jobs: int = 1,
                     progress: Callable[[str, str, float], None] | None = None) -> dict[str, float]:
    """Every part of the machines ``names`` in ``jobs`` processes at once (spawned: each loads the
    package itself), the longest parts first and the ones that reuse shared kernels last (module
    docstring). ``progress(machine, part, seconds)`` as each part ends. Returns, per machine, the
    sum of its parts' seconds."""
    for name in names:
        _parts(name)
    if int(jobs) != jobs or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs}")
    queue = sorted(((m, part, cost) for m in names for part, _, cost in _PARTS[m]),
                   key=lambda item: ((item[0], item[1]) in _REUSING, -item[2]))
    took = dict.fromkeys(names, 0.0)
    with ProcessPoolExecutor(max_workers=int(jobs), mp_context=get_context("spawn")) as pool:
        running = {pool.submit(compile_part, m, part): (m, part) for m, part, _ in queue}
        while running:
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                m, part = running.pop(future)
                seconds = future.result()
                took[m] += seconds
                if progress is not None:
                    progress(m, part, seconds)
    return took
