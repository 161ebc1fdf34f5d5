"""motionbase: kinematics, dynamics, cueing, control and live driving of simulator motion bases.

The machine and its analysis follow the paper *Kinematics and dynamics of a parallel
manipulator with a new architecture* (Robotica, 2000; a moving platform on three UPS legs
and a central leg); conventions and defaults follow ``docs/model.md``. Modules, one
concept each:

- :mod:`motionbase.params` - geometric and inertial parameters, TOML loading;
- :mod:`motionbase.trajectory` - the paper's manoeuvres and user trajectories;
- :mod:`motionbase.machines` - one room per machine, what each declares (DOF names, legs,
  neutral and park poses, the compiled evaluation kernel), and the UPS leg they share:

  - :mod:`motionbase.machines.rph3` (the paper's machine, the default):
    :mod:`~motionbase.machines.rph3.kinematics` (closed-form IK and the two FK routes),
    :mod:`~motionbase.machines.rph3.noc` (Newton-Euler + natural orthogonal complement),
    :mod:`~motionbase.machines.rph3.fast` (the same compiled, model/data split),
    :mod:`~motionbase.machines.rph3.margins` (every limit, compiled),
    :mod:`~motionbase.machines.rph3.urdf` / :mod:`~motionbase.machines.rph3.mjcf` (the opened tree);
    the old names ``motionbase.kinematics``, ``.noc``, ``.fast``, ``.urdf``, ``.mjcf`` and
    ``motionbase.workspace.limits`` are the same modules;
  - :mod:`motionbase.machines.stewart6` (the 6-UPS Stewart platform): parameters, kinematics,
    dynamics, workspace, URDF/MJCF, its compiled kernel;
- :func:`motionbase.load_machine` - either machine from its parameter file as one *machine model*
  (:class:`~motionbase.machines.base.MachineModel`): the same methods, shapes and units for both
  (``docs/python-api.md``);
- :mod:`motionbase.pinocchio_model` - URDF + loop closures in Pinocchio (any mechanism);
- :mod:`motionbase.study` / :mod:`motionbase.sizing` - the paper's study, actuator sizing;
- :mod:`motionbase.viz` - meshcat view, live or as an HTML animation;
- :mod:`motionbase.bench` - timings against bare Pinocchio and MuJoCo;
- :mod:`motionbase.tables` - CSV/JSON tables and files written whole or not at all.

Capabilities built on that core (each a package; imports run from them to the core):

- :mod:`motionbase.workspace` - limits, excursions, envelope, maps, singular poses;
- :mod:`motionbase.cueing` - flight data, washout, workspace limiter, vestibular models;
- :mod:`motionbase.control` - plant with actuators, controllers, closed loops, linear models;
- :mod:`motionbase.identification` - regressor, base parameters, fits, excitation;
- :mod:`motionbase.sweep` - design spaces, compiled per-design evaluation, Dask, Optuna;
- :mod:`motionbase.guard` - every command inside every pose, leg-speed and leg-force limit;
- :mod:`motionbase.live` - telemetry in, commands out at a fixed rate (``motionbase live``);
- :mod:`motionbase.cli` - the ``motionbase`` command, one module per command group.
"""

from .errors import InputError
from .machines import load_machine
from .machines.rph3 import noc
from .machines.rph3.kinematics import (
    KinematicsError,
    NoAssemblyError,
    NotConvergedError,
    OutsideWorkspaceError,
    SingularityError,
    forward_kinematics,
    forward_kinematics_paper,
    inverse_kinematics,
    raw_jacobian_condition,
    task_jacobian,
)
from .params import ParameterError, Parameters, load_params
from .trajectory import Trajectory, TrajectoryError, manoeuvre

__version__ = "0.1.0"


def __getattr__(name: str):
    # Pinocchio (and numba, meshcat) are imported only when their module is used, so
    # that the NOC route (motionbase.noc) runs without them.
    if name in ("pinocchio_model", "urdf", "viz", "fast", "mjcf", "bench", "study", "sizing"):
        import importlib

        return importlib.import_module(f".{name}", __name__)
    if name == "jacobian_condition":   # renamed: it was the raw number, beside the homogeneous one's name
        from .machines.rph3 import kinematics

        return kinematics.__getattr__(name)
    if name == "MotionBaseModel":   # the paper's machine's closed chain in Pinocchio, from its room
        from .machines.rph3.closed_chain import MotionBaseModel

        return MotionBaseModel
    raise AttributeError(f"module 'motionbase' has no attribute {name!r}")

__all__ = [
    "noc",
    "Parameters",
    "ParameterError",
    "load_params",
    "Trajectory",
    "TrajectoryError",
    "manoeuvre",
    "inverse_kinematics",
    "forward_kinematics",
    "forward_kinematics_paper",
    "task_jacobian",
    "raw_jacobian_condition",
    "InputError",
    "KinematicsError",
    "NoAssemblyError",
    "NotConvergedError",
    "OutsideWorkspaceError",
    "SingularityError",
    "MotionBaseModel",
    "load_machine",
]
