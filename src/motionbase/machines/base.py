"""What every machine declares (:class:`Machine`), and the bits of the evaluation kernel's answer: the
ground the rooms build on (:mod:`motionbase.machines` re-exports it and picks a room by type)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Machine", "MachineModel", "ROOMS", "PARTS", "room", "room_of", "part", "has_part",
           "machine_name",
           "LegMotion", "PoseMotion", "PinocchioObjects", "ROUTES",
           "motion_limits", "gravity_cue", "POSE", "SPEED", "FORCE", "SINGULAR", "MachineError"]

#: bits of the evaluation kernel's answer
POSE, SPEED, FORCE, SINGULAR = 1, 2, 4, 8


def gravity_cue(g: float, roll: float, pitch: float) -> np.ndarray:
    """What a cockpit at rest gives the pilot (aircraft axes: specific force, then body rates): gravity's
    specific force ``R^T (0, 0, g)`` for ``R = Rz(yaw) Rx(roll) Ry(pitch)`` (yaw drops out: the third row
    of ``R`` is that of ``Rx Ry``, ``(-cos roll sin pitch, sin roll, cos roll cos pitch)``), in aircraft
    axes ``(x, -y, -z)``, and no rates. Both rooms' attitudes are of this form (``docs/model.md``)."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([-g * cr * sp, -g * sr, -g * cr * cp, 0.0, 0.0, 0.0])


class MachineError(ValueError):
    """A machine question has no answer (e.g. no park pose inside the limits)."""


@dataclass(frozen=True, eq=False)
class Machine:
    """A machine as the capabilities see it (immutable).

    ``dof_names`` (n,) name the pose coordinates in order (their units in ``dof_units``);
    ``n_legs`` actuators; ``neutral`` and ``park`` poses (n,); ``stroke`` the range ``[q_min, q_max]``
    of the actuator coordinate (in :attr:`actuator_unit`: a leg's length in m, a crank's angle in rad)
    that integer output formats scale over; ``stroke_missing`` the parameter key that declares it
    (``"cranks.angle_range"``) when the file leaves it out and ``stroke`` is then only the room's
    estimate, no range to scale a motor controller over: the outputs that scale over the stroke
    (templates, ``smc3``, ``odrive:``) refuse to start and name the key; ``None`` (the default):
    ``stroke`` serves them, given or estimated;
    ``theta`` the packed model and ``evaluate`` the compiled kernel (module docstring);
    ``limits(margin)`` packs the limits tightened by ``margin`` (a share of each range);
    ``work_size`` the length of the scratch vector the kernel needs; ``acceleration_max`` and
    ``jerk_max`` (n,) the motion computer's limits per pose coordinate (the file's ``[motion]``
    table, else the room's documented defaults), which the guard keeps on every command; ``cues(x, dx,
    ddx)`` what the platform gives the pilot (``docs/model.md``, *The cockpit*): the specific force at
    the head and the body rates, (N, 3) each, in aircraft body axes; ``leg_speed_max`` the legs'
    speed limit (m/s, ``inf``: none given); ``kernel_id`` its id in :mod:`motionbase.machines.dynamics`,
    where the compiled capabilities (the guard, the closed loop) reach its kernels by id and so keep
    numba's on-disk cache; ``plant_parts(share)`` what the optimal cueing needs of it (its room's
    ``plan.py``: the certified pose region, the cues, the leg speeds and forces), so that the cueing asks
    the machine instead of telling machines apart."""

    name: str
    params: Any
    dof_names: tuple[str, ...]
    dof_units: tuple[str, ...]
    n_legs: int
    neutral: np.ndarray
    park: np.ndarray
    stroke: np.ndarray
    theta: np.ndarray
    evaluate: Any
    limits: Any
    work_size: int = 64
    acceleration_max: np.ndarray | None = None
    jerk_max: np.ndarray | None = None
    cues: Any = None
    leg_speed_max: float = float("inf")
    kernel_id: int = -1
    plant_parts: Any = None
    stroke_missing: str | None = None

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    @property
    def actuator_unit(self) -> str:
        """The unit of the actuator coordinate ``q`` and of :attr:`stroke`: ``"m"`` for legs, ``"rad"``
        for cranks (the room's part ``actuator``; ``"m"`` for a machine without one, a UPS leg)."""
        try:
            return str(part(self, "actuator").COORDINATE_UNIT)
        except (ValueError, ImportError, TypeError, AttributeError):   # not a room's machine: legs
            return "m"

    @property
    def leg_names(self) -> tuple[str, ...]:
        return tuple(str(i + 1) for i in range(self.n_legs))

    def part(self, name: str) -> Any:
        """The room's module ``name`` (:func:`motionbase.machines.part`): its machine-specific piece for a
        capability (``"plan"``, ``"regressor"``, ``"sweep"``, ...)."""
        return part(self, name)


def motion_limits(given: np.ndarray | None, default: tuple[float, ...]) -> np.ndarray:
    """A ``[motion]`` limit of the file, or the machine's default, as a read-only (n,) array."""
    out = np.array(default if given is None else given, np.float64)
    out.flags.writeable = False
    return out




# ---------------------------------------------------------------------------
# the machine model: one Python API for every machine
# ---------------------------------------------------------------------------
#: the leg-force routes every machine answers (:meth:`MachineModel.leg_forces`)
ROUTES = ("analytic", "pinocchio", "compiled")


@dataclass(frozen=True, eq=False)
class LegMotion:
    """Leg lengths ``q`` (m), rates ``dq`` (m/s) and accelerations ``ddq`` (m/s^2): (N, m) each, or
    (m,) for one sample (:meth:`MachineModel.inverse_kinematics`)."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray


@dataclass(frozen=True, eq=False)
class PoseMotion:
    """Poses ``x`` and pose rates ``dx`` in the machine's pose coordinates (``dof_names``, units
    ``dof_units`` and per second): (N, n) each, or (n,) for one sample
    (:meth:`MachineModel.forward_kinematics`)."""

    x: np.ndarray
    dx: np.ndarray


@dataclass(frozen=True, eq=False)
class PinocchioObjects:
    """What the Pinocchio route of a machine is built of (:meth:`MachineModel.pinocchio`).

    ``model``, ``data``: the opened tree (``pin.Model``, gravity set) and its data; ``constraint_models``,
    ``constraint_datas``: the loop closures (``pin.RigidConstraintModel``, 3D point contacts at the
    spherical joints) and their datas, initialised for ``pin.constraintDynamics``; ``chain``: the
    :class:`motionbase.pinocchio_model.ClosedChain` holding them (its ``actuated_v``: the legs' actuator
    velocity indices, in leg order); ``tree_state(x, dx, ddx) -> (q, v, a)``: tree coordinates (N, nq),
    rates and accelerations that close the loops, from the pose motion (closed form, through the IK);
    ``task_of(q) -> x``: the pose coordinates (N, n) read from tree coordinates (N, nq); ``room``: the
    room's own Pinocchio object, when it has one (the paper's machine's
    :class:`~motionbase.machines.rph3.closed_chain.MotionBaseModel`), else ``None``."""

    model: Any
    data: Any
    constraint_models: list
    constraint_datas: list
    chain: Any
    tree_state: Any
    task_of: Any
    room: Any = None


def _plain(n: int, *arrays) -> bool:
    """Whether every array is a C-contiguous float64 ndarray of shape (n,) (the one-sample kernels'
    input, which they check for NaN and infinite values themselves)."""
    for a in arrays:
        if type(a) is not np.ndarray or a.shape != (n,) or a.dtype != np.float64 or not a.flags.c_contiguous:
            return False
    return True


class MachineModel:
    """One machine behind the same methods, names, shapes, units and return types for every machine.

    Built by :func:`motionbase.machines.load_machine` (or :func:`motionbase.load_machine`). Pose
    arguments are batches ``(N, n)`` or one sample ``(n,)`` (then the results drop the sample axis:
    ``(m,)``, ``(n,)``, ``(m, n)``); ``n = n_dof`` pose coordinates named ``dof_names`` (units
    ``dof_units``), ``m = n_legs`` legs named ``leg_names``. Rates not given are zero. A ``(n, n)``
    array is ``n`` samples. ``check=True`` (every method): NaN or infinite values and transposed
    batches raise :class:`~motionbase.errors.InputError` naming the argument; the leg forces also
    refuse poses outside the heave or attitude range or singular
    (:class:`~motionbase.errors.OutsideWorkspaceError`), as each room's routes do.

    ``machine`` is the capability view (:class:`Machine`: limits, park pose, cues, the guard's
    kernel); its attributes are the model's too (``model.park``, ``model.limits(margin)``,
    ``model.kernel_id``), so the model is the one object to hand to any capability. Each method calls
    the room's own functions (``room`` below, one adapter per machine in ``machines/<room>/model.py``);
    nothing is computed here but shapes."""

    def __init__(self, machine: Machine | Any, room: Any) -> None:
        # ``machine``: the capability view, or a function building it on first use (the kinematics and
        # dynamics answer without it, so that a machine whose park pose breaks a limit can still be asked)
        self._machine = machine if isinstance(machine, Machine) else None
        self._declare = None if isinstance(machine, Machine) else machine
        self._room = room
        self._pin: PinocchioObjects | None = None

    @property
    def machine(self) -> Machine:
        """The capability view (:class:`Machine`), built on first use."""
        if self._machine is None:
            self._machine = self._declare()
        return self._machine

    def _package(self) -> Any:
        return room(machine_name(self._room.params))

    # ----- names -------------------------------------------------------------
    @property
    def name(self) -> str:
        return self._package().NAME

    @property
    def params(self) -> Any:
        return self._room.params

    @property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(self._package().DOF_NAMES)

    @property
    def dof_units(self) -> tuple[str, ...]:
        return tuple(self._package().DOF_UNITS)

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    @property
    def n_legs(self) -> int:
        return self.machine.n_legs

    @property
    def leg_names(self) -> tuple[str, ...]:
        return self.machine.leg_names

    @property
    def neutral(self) -> np.ndarray:
        return self.machine.neutral

    @property
    def routes(self) -> tuple[str, ...]:
        """The leg-force routes: :data:`ROUTES` (and the room's aliases, :attr:`route_aliases`)."""
        return ROUTES

    @property
    def route_aliases(self) -> dict[str, str]:
        """Other names of routes this machine accepts (the paper's machine: ``noc``, ``fast``)."""
        return dict(self._room.ALIASES)

    def __getattr__(self, name: str) -> Any:
        # what the capability view declares (limits, park, stroke, cues, the guard's kernel, ...) is the
        # model's too: one object for a user to hold and to hand to any capability
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return getattr(self.machine, name)
        except AttributeError:
            raise AttributeError(f"{type(self).__name__} {self.name!r} has no attribute {name!r}") from None

    def __repr__(self) -> str:
        dofs = ", ".join(self.dof_names)
        return f"<MachineModel {self.name}: {self.n_dof} DOF ({dofs}), {self.n_legs} legs>"

    # ----- shapes ------------------------------------------------------------
    def _pose_columns(self) -> tuple[str, ...]:
        return self.dof_names

    def _leg_columns(self) -> tuple[str, ...]:
        return tuple(f"leg {s}" for s in self.leg_names)

    def _samples(self, name: str, a, width: int, columns, rows: int | None = None, check: bool = True,
                 single: bool | None = None) -> np.ndarray:
        """``a`` as ``(N, width)`` float samples (``None``: zeros of ``rows`` rows); a one-sample call
        (``single``) takes only ``(width,)``."""
        from ..errors import InputError, as_sample, as_samples

        if a is None:
            return np.zeros((rows, width))
        if single:
            return np.ascontiguousarray(as_sample(name, a, width, columns, check=check)[None])
        if single is False and np.ndim(a) == 1:
            raise InputError(f"{name}: expected a batch ({rows}, {width}) like the first argument, got "
                             f"{np.shape(a)}")
        return np.ascontiguousarray(as_samples(name, a, width, columns, rows=rows, check=check))

    def _poses(self, name: str, x, check: bool) -> tuple[np.ndarray, bool]:
        single = np.ndim(x) == 1
        return self._samples(name, x, self.n_dof, self._pose_columns(), check=check, single=single), single

    def _route(self, route: str) -> str:
        from ..errors import InputError

        r = self._room.ALIASES.get(route, route)
        if r not in ROUTES:
            extra = f", or {', '.join(repr(a) for a in self._room.ALIASES)}" if self._room.ALIASES else ""
            raise InputError(f"route: expected one of {', '.join(repr(r) for r in ROUTES)}{extra} for the "
                             f"{self.name} machine, got {route!r}")
        return r

    # ----- kinematics --------------------------------------------------------
    def inverse_kinematics(self, x, dx=None, ddx=None, check: bool = True) -> LegMotion:
        """Leg lengths (m), rates (m/s) and accelerations (m/s^2) of the pose motion ``x, dx, ddx``
        (closed form): a :class:`LegMotion` with ``q, dq, ddq`` (N, m), or (m,) for one sample."""
        X, one = self._poses("x", x, check)
        cols, n = self._pose_columns(), X.shape[0]
        DX = self._samples("dx", dx, self.n_dof, cols, n, check, one if dx is not None else None)
        DDX = self._samples("ddx", ddx, self.n_dof, cols, n, check, one if ddx is not None else None)
        Q, DQ, DDQ = self._room.inverse_kinematics(X, DX, DDX)
        return LegMotion(*(a[0] if one else a for a in (Q, DQ, DDQ)))

    def forward_kinematics(self, q, dq=None, x0=None, check: bool = True) -> PoseMotion:
        """The pose (and its rates) with leg lengths ``q`` (m) and rates ``dq`` (m/s): a
        :class:`PoseMotion` with ``x, dx`` (N, n), or (n,) for one sample. Newton on the closed-form
        IK from ``x0`` ((n,) for every sample, or (N, n)); without it the room's cold start (the
        paper's machine: a multi-start that refuses ambiguous legs; the Stewart platform: from
        the neutral pose). ``dx = J^-1 dq``."""
        one = np.ndim(q) == 1
        Q = self._samples("q", q, self.n_legs, self._leg_columns(), check=check, single=one)
        n = Q.shape[0]
        DQ = self._samples("dq", dq, self.n_legs, self._leg_columns(), n, check,
                           one if dq is not None else None)
        X0 = None
        if x0 is not None:
            X0 = self._samples("x0", x0, self.n_dof, self._pose_columns(), check=check,
                               single=np.ndim(x0) == 1)
            if X0.shape[0] not in (1, n):
                from ..errors import InputError

                raise InputError(f"x0: expected ({self.n_dof},) or ({n}, {self.n_dof}), got {np.shape(x0)}")
            X0 = np.ascontiguousarray(np.broadcast_to(X0, (n, self.n_dof)))
        X, DX = self._room.forward_kinematics(Q, DQ, X0)
        return PoseMotion(X[0], DX[0]) if one else PoseMotion(X, DX)

    def jacobian(self, x, check: bool = True) -> np.ndarray:
        """``J = dq/dx`` (N, m, n), or (m, n) for one sample: ``dq = J dx`` (m/m for translations,
        m/rad for rotations; the 6-DOF machine's angles are its Euler angles)."""
        X, one = self._poses("x", x, check)
        J = self._room.jacobian(X)
        return J[0] if one else J

    def condition(self, x, check: bool = True) -> np.ndarray:
        """``cond_2(J~)`` (N,), or a float for one sample, of the dimensionally homogeneous Jacobian
        ``J~ = J diag(1 for lengths, 1/L for angles)``, ``L`` the machine's characteristic length (the
        paper's machine: the platform's circumradius; the Stewart platform: ``platform_radius``): the
        number ``geometry.singular_cond`` bounds (:func:`motionbase.workspace.jacobian_condition`,
        not the raw :func:`motionbase.raw_jacobian_condition`)."""
        X, one = self._poses("x", x, check)
        c = self._room.condition(X)
        return float(c[0]) if one else c

    # ----- dynamics ----------------------------------------------------------
    def _motion(self, x, dx, ddx, check: bool, third: str = "ddx", width: int | None = None):
        X, one = self._poses("x", x, check)
        n, cols = X.shape[0], self._pose_columns()
        DX = self._samples("dx", dx, self.n_dof, cols, n, check, one if dx is not None else None)
        w, c3 = (self.n_dof, cols) if width is None else (width, self._leg_columns())
        DDX = self._samples(third, ddx, w, c3, n, check, one if ddx is not None else None)
        return X, DX, DDX, one

    def leg_forces(self, x, dx=None, ddx=None, route: str = "analytic", check: bool = True) -> np.ndarray:
        """Leg forces (N, m), or (m,) for one sample, in N (positive pushes the platform away from the
        base), of the full dynamics (platform and legs' links, gravity) along ``x, dx, ddx``.

        ``route``: ``"analytic"`` (the room's closed-form virtual-power / NOC equations, numpy),
        ``"pinocchio"`` (constrained inverse dynamics on the opened tree with its loop closures) or
        ``"compiled"`` (the room's numba kernel; one sample goes straight to the one-sample kernel).
        The paper's machine also accepts ``"noc"`` (analytic) and ``"fast"`` (compiled)."""
        r = self._route(route)
        if r == "compiled" and _plain(self.n_dof, x, dx, ddx):
            # one sample of float64 (n,) arrays: straight to the kernel, which checks them itself
            return self._room.leg_forces_one(x, dx, ddx, check)
        X, DX, DDX, one = self._motion(x, dx, ddx, check)
        if one and r == "compiled":
            return self._room.leg_forces_one(X[0], DX[0], DDX[0], check)
        F = self._room.leg_forces(X, DX, DDX, r, check)
        return F[0] if one else F

    def forward_dynamics(self, x, dx, f, check: bool = True) -> np.ndarray:
        """Pose accelerations ``ddx`` (N, n), or (n,) for one sample, under leg forces ``f`` (N) at the
        state ``x, dx``: the inverse of :meth:`leg_forces` (``M ddx = J^T f - h``), by the room's
        compiled kernels. The workspace is not tested (a simulation may leave it)."""
        X, DX, F, one = self._motion(x, dx, f, check, "f", self.n_legs)
        if one:
            return self._room.forward_dynamics_one(X[0], DX[0], F[0])
        return self._room.forward_dynamics(X, DX, F)

    def mass_matrix(self, x, check: bool = True) -> np.ndarray:
        """The task-space mass matrix ``M(x)`` (N, n, n), or (n, n) for one sample, in the pose
        coordinates (kg, kg m, kg m^2; the 6-DOF machine's angles are Euler angles, so ``M`` is for
        Euler-angle accelerations): ``J^T f = M ddx + h(x, dx)`` with ``f`` the :meth:`leg_forces`,
        ``J`` the :meth:`jacobian` and ``h = J^T f(x, dx, 0)`` (velocity and gravity terms).
        Symmetric positive definite. From the room's analytic route."""
        X, one = self._poses("x", x, check)
        M = self._room.mass_matrix(X)
        return M[0] if one else M

    # ----- Pinocchio ---------------------------------------------------------
    def pinocchio(self) -> PinocchioObjects:
        """The Pinocchio objects of the machine (:class:`PinocchioObjects`), built on first use (and
        kept: the ``"pinocchio"`` route runs on them)."""
        if self._pin is None:
            self._pin = self._room.pinocchio()
        return self._pin

    # ----- derivatives (issue 48) ------------------------------------------------
    def derivatives(self):
        """The analytical-derivative engine of the machine
        (:class:`~motionbase.machines.derivatives.TaskDerivatives`), built on first use and kept: its
        :meth:`~motionbase.machines.derivatives.TaskDerivatives.sample` gives every partial of one sample
        (also the legs' accelerations and the leg Jacobian's), for linearisations."""
        engine = self.__dict__.get("_derivatives")
        if engine is None:
            from .derivatives import TaskDerivatives, tree_state_configuration

            objects, room = self.pinocchio(), self._room
            if hasattr(room, "tree_partials"):   # the room's compiled tree configuration and its partials
                engine = TaskDerivatives(objects, room.tree_configuration, room.tree_partials())
            else:   # a room without them: through its tree_state
                engine = TaskDerivatives(objects, tree_state_configuration(objects, self.n_dof))
            self.__dict__["_derivatives"] = engine
        return engine

    def forward_dynamics_derivatives(self, x, dx, f, check: bool = True):
        """The partials of :meth:`forward_dynamics` ``ddx(x, dx, f)``: ``(dacc_dx, dacc_dv, dacc_df)``,
        ``(N, n, n)``, ``(N, n, n)``, ``(N, n, m)``, or without the sample axis for one sample
        (``dacc_dv`` is ``d ddx / d dx``).

        Analytical, not differences (:mod:`motionbase.machines.derivatives`): Pinocchio's constrained
        dynamics derivatives on the opened tree (Carpentier & Mansard 2018, *Analytical derivatives of rigid
        body dynamics algorithms*), carried to the pose coordinates through the loop closures,

        ``dacc_dx = P (da/dq Phi + da/dv dv/dx)``, ``dacc_dv = P da/dv Phi``, ``dacc_df = P da/dtau S^T``,

        with ``P`` the pose joints of the tree, ``Phi = dq_tree/dx = [I; -C_o^-1 C_t]`` and ``dv/dx =
        [0; -C_o^-1 d(C v)/dq Phi]`` from the closures' velocity Jacobian ``C``, ``S`` the actuators. The
        pose coordinates being tree joints, this is exact, with no second derivative of the IK.
        ``check=True``: NaN or infinite values and transposed batches raise
        :class:`~motionbase.errors.InputError` naming the argument; the workspace is not tested (as
        :meth:`forward_dynamics`)."""
        X, DX, F, one = self._motion(x, dx, f, check, "f", self.n_legs)
        ax, av, af = self.derivatives().forward(X, DX, F)
        return (ax[0], av[0], af[0]) if one else (ax, av, af)

    def leg_forces_derivatives(self, x, dx=None, ddx=None, check: bool = True):
        """The partials of :meth:`leg_forces` ``f(x, dx, ddx)``: ``(df_dx, df_dv, df_da)``, ``(N, m, n)``
        each, or ``(m, n)`` for one sample.

        By the implicit-function theorem on ``forward_dynamics(x, dx, f(x, dx, ddx)) = ddx`` at the forces
        of the compiled route: ``df_da = dacc_df^-1``, ``df_dx = -dacc_df^-1 dacc_dx``, ``df_dv =
        -dacc_df^-1 dacc_dv`` (:meth:`forward_dynamics_derivatives`; ``df_da`` is the task-space
        ``J^-T M``). ``check=True``: bad input as :meth:`leg_forces` (:class:`~motionbase.errors.InputError`
        naming the argument; poses outside the workspace or singular:
        :class:`~motionbase.errors.OutsideWorkspaceError`)."""
        X, DX, DDX, one = self._motion(x, dx, ddx, check)
        F = self._room.leg_forces(X, DX, DDX, "compiled", check)
        dfx, dfv, dfa = self.derivatives().inverse(X, DX, F)
        return (dfx[0], dfv[0], dfa[0]) if one else (dfx, dfv, dfa)


# ---------------------------------------------------------------------------
# the rooms
# ---------------------------------------------------------------------------
#: the rooms, by the name a parameter file's ``machine`` key gives: the one place that lists them. Each
#: room package defines ``NAME``, ``PARAMETERS`` (its parameter class), ``load(path)``,
#: ``machine(params, margin)`` (the :class:`Machine`) and, in its ``model.py``,
#: ``machine_model(params, machine)`` (the :class:`MachineModel`).
ROOMS: dict[str, str] = {
    "rph3": "motionbase.machines.rph3",
    "stewart6": "motionbase.machines.stewart6",
    "rotary6": "motionbase.machines.rotary6",
}


def room(name: str) -> Any:
    """The room package of the machine named ``name`` (a key of :data:`ROOMS`); an unknown name raises
    :class:`motionbase.params.ParameterError` listing the known ones."""
    import importlib

    from ..params import ParameterError

    if name not in ROOMS:
        raise ParameterError(f"machine: unknown machine {name!r} (known: {', '.join(ROOMS)})")
    return importlib.import_module(ROOMS[name])


#: what a room's parts answer, by the module name a capability asks for (:func:`part`)
PARTS: dict[str, str] = {
    "plan": "the optimal cueing's plan parts (certified pose region, cues, leg speeds and forces)",
    "cockpit": "the cues a pose motion gives the pilot",
    "regressor": "what identification needs: the inertial-parameter regressor of the leg forces, sample "
                 "poses, excitation limits, where the inertial keys live",
    "design": "the flat design vector a sweep varies",
    "sweep": "the compiled evaluation of a sweep's designs",
    "workspace": "the pose limits' margins and the workspace's excursions",
    "urdf": "the opened tree and its loop closures for Pinocchio",
    "mjcf": "the MJCF model for MuJoCo",
    "kinematics": "the closed-form inverse and the Newton forward kinematics",
    "motion": "what the motion commands need: its manoeuvres, its workspace test, its table columns",
    "sizing": "the sizing table of a motion",
    "viewer": "the geometry the meshcat viewer draws",
    "margins": "the compiled workspace model and its pose and motion checks",
    "envelope": "the compiled excursions and speed and acceleration envelope",
    "compile": "what motionbase compile runs of the room's own kernels",
    "cueing": "what the cue and its report need: the axes, the margins along a motion, the excursions",
    "actuator": "what the actuator is: its coordinate, rate and force with their units, its limits' names",
}


def _name_of(of: Any) -> str:
    if isinstance(of, str):
        return of
    if isinstance(of, (Machine, MachineModel)):
        return of.name
    return machine_name(of)


def room_of(of: Any) -> Any:
    """The room package of ``of`` (a :class:`Machine`, a :class:`MachineModel`, a room's name or its
    parameters): its ``DOF_NAMES``, ``DOF_UNITS``, ``ACCELERATION_MAX``, ``JERK_MAX``, ``load``,
    ``machine``, without building the machine (a file being checked need not have its neutral pose
    inside the limits)."""
    return room(_name_of(of))


def part(of: Any, name: str) -> Any:
    """The module ``name`` (a key of :data:`PARTS`) of the room of ``of`` (a :class:`Machine`, a
    :class:`MachineModel`, a room's name or its parameters): how a capability asks the machine for its
    machine-specific piece without naming the machine. Each room's module of that name offers the same
    functions. A room without it raises :class:`MachineError` naming the machine and the part."""
    import importlib

    name_of = _name_of(of)
    room(name_of)
    module = f"{ROOMS[name_of]}.{name}"
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name != module:
            raise
        what = PARTS.get(name, name)
        raise MachineError(f"the {name_of} machine has no {name} part ({what})") from None


def has_part(of: Any, name: str) -> bool:
    """Whether the room of ``of`` (as :func:`part` takes it) has the part ``name``."""
    try:
        part(of, name)
    except MachineError:
        return False
    return True


def machine_name(params: Any) -> str:
    """The name of the machine a parameter set describes (a key of :data:`ROOMS`), by the type of its
    parameters."""
    for name in ROOMS:   # the room whose parameters' type it is, before one whose type it derives from
        if type(params) is room(name).PARAMETERS:
            return name
    for name in ROOMS:
        if isinstance(params, room(name).PARAMETERS):
            return name
    raise TypeError(f"not the parameters of a known machine: {type(params).__name__}")
