"""Compile every kernel now (``motionbase compile``), not at its first use.

The compiled paths (numba) are built the first time a process calls them and cached on disk beside
the package (``__pycache__``); every later process loads them in a fraction of a second. The first
``motionbase live`` after an installation would otherwise spend half a minute compiling before its
first tick, and a test run would compile the same kernels in several processes at once. This runs a
few samples through every compiled capability of one machine: the leg forces, kinematics and forward
dynamics, the workspace and its envelope, the guard and the live driver, the classical washout
(streamed and offline), the closed-loop plants with every actuator and controller, and the sweep
(with the motion pass the benchmark times on its own).

Each machine's work is cut into parts (:func:`part_names`): its room's own kernels (the room's part
``compile``, :mod:`motionbase.machines.rph3.compile`), then the capabilities' on its sample parameters.
``jobs`` > 1 compiles the parts of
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

def _machines() -> tuple[str, ...]:
    from .machines import ROOMS, has_part

    return tuple(name for name in ROOMS if has_part(name, "compile"))


#: the machines with compiled kernels (a room with a ``compile`` part), in the registry's order
MACHINES = _machines()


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


def _washout(params) -> None:
    from .cueing.classical import washout_for
    from .cueing.flight import level_flight

    washout_for(params).cue_flight(params, level_flight(2.0))


def _loops(params) -> None:
    from .control import Plant
    from .control.actuators import ACTUATORS, ActuatorError
    from .control.controllers import CONTROLLERS, make_controller
    from .control.simulate import track
    from .machines import part

    _, traj = part(params, "motion").compare_manoeuvres(params, 5, 0.02)[0]   # a heave cycloid in 20 ms
    for act in ACTUATORS:
        try:
            plant = Plant(params, act)
        except ActuatorError:   # not this machine's (a cylinder on a crank, a motor without its gearbox)
            continue
        for name in CONTROLLERS:
            track(plant, make_controller(name, params, plant), traj, settle=0.0)


def _sweep(params, key: str, lo: float, hi: float) -> None:
    from .sweep.space import space_from_dict
    from .sweep.table import build_job, evaluate_values

    space = space_from_dict({"sweep": {key: {"min": lo, "max": hi, "count": 2}}}, params)
    evaluate_values(build_job(space), space.values(0, 2))


def _plan(machine: str):
    """``machine``'s parts in the order one process runs them: its room's own kernels (its ``compile``
    part), then the capabilities' (:func:`_live`, :func:`_washout`, :func:`_loops`, :func:`_sweep`),
    each ``(name, run(), seconds to compile on a cold cache)``."""
    from .machines import part

    c = part(machine, "compile")

    def on(fn, *extra):
        return lambda: fn(c.sample_params(), *extra)

    own = [(name, on(fn), cost) for name, fn, cost in c.PARTS]
    caps = [("guard and live driver", on(_live)), ("washout offline", on(_washout)),
            ("closed loop", on(_loops)), ("sweep", on(_sweep, *c.SWEEP))]
    return tuple(own + [(n, f, c.SECONDS[n]) for n, f in caps]), set(c.REUSING)


#: the parts whose kernels another machine's parts compile: with several jobs, queued last
_REUSING = {(m, name) for m in MACHINES for name in _plan(m)[1]}


def part_names(machine: str) -> tuple[str, ...]:
    """The parts of ``machine``'s compile work, in the order :func:`compile_machine` runs them."""
    return tuple(name for name, _, _ in _parts(machine))


def _parts(machine: str):
    if machine not in MACHINES:
        raise ValueError(f"unknown machine {machine!r} (known: {', '.join(MACHINES)})")
    return _plan(machine)[0]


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
    queue = sorted(((m, part, cost) for m in names for part, _, cost in _parts(m)),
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
