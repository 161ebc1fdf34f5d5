"""Bad input is refused by name on every public route of both machines (docs/robustness.md).

- NaN, inf and -inf in each array argument of each public kinematics and dynamics callable raise
  :class:`motionbase.errors.InputError` (a ``ValueError``) whose message starts with the argument's
  name; the list of callables is written out below and compared with the modules' ``__all__``, so a
  new public function fails here until it is checked (or exempted, with the reason);
- leg forces at poses outside the heave range (h = 5 m, h = -1.2 m) and at roll 89 deg raise
  :class:`motionbase.errors.OutsideWorkspaceError` on every route of both machines;
- a transposed batch is refused ("transpose it"), a square one is read row by row;
- the one-sample compiled calls return arrays the caller keeps (two calls, two arrays).
"""

from __future__ import annotations

import inspect
import math
import re
import types
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

import motionbase
import motionbase.kinematics as K
import motionbase.machines.rph3 as rph3
import motionbase.machines.stewart6 as s6
from motionbase import Parameters
from motionbase.errors import InputError, OutsideWorkspaceError
from motionbase.machines.rph3 import closed_chain, fast, noc
from motionbase.machines.stewart6 import fast as s6f
from motionbase.machines.stewart6 import kinematics as s6k
from motionbase.machines.stewart6 import regressor as s6r
from motionbase.machines.stewart6 import urdf as s6u
from motionbase.machines.stewart6 import workspace as s6w
from motionbase.trajectory import Trajectory

P = Parameters()
SP = s6.StewartParameters()
DEG = math.pi / 180

# the paper's machine: four poses inside, their rates; one sample of each
X3 = np.array([[1.2, 0.1, -0.05], [1.25, -0.05, 0.1], [1.15, 0.0, 0.02], [1.3, 0.05, 0.05]])
DX3 = np.array([[0.1, 0.2, 0.1], [0.0, -0.1, 0.2], [0.05, 0.0, 0.0], [-0.1, 0.1, -0.1]])
DDX3 = np.array([[0.5, 0.3, -0.2], [1.0, 0.0, 0.1], [-0.5, 0.2, 0.2], [0.0, -0.3, 0.4]])
K3 = K.inverse_kinematics(P, X3, DX3, DDX3)
# the Stewart platform: four poses about its neutral pose, their rates
X6 = SP.neutral_pose + np.array([[0.02, -0.01, 0.05, 0.05, -0.03, 0.02], [0.0, 0.02, -0.04, -0.02, 0.04, 0.0],
                                 [-0.03, 0.0, 0.0, 0.0, 0.0, -0.05], [0.01, 0.01, 0.02, 0.03, 0.02, 0.01]])
DX6 = np.array([[0.1, 0.0, 0.1, 0.2, -0.1, 0.0], [0.0, 0.1, 0.0, 0.0, 0.2, 0.1],
                [0.05, -0.05, 0.0, 0.1, 0.0, 0.0], [0.0, 0.0, -0.1, 0.0, 0.0, 0.3]])
DDX6 = 3.0 * DX6[::-1]


def _fm():
    return fast.build_model(P)


_CACHE: dict[str, Any] = {}


def _cached(key, make):
    if key not in _CACHE:
        _CACHE[key] = make()
    return _CACHE[key]


def model3():
    return _cached("model3", _fm)


def mbm():
    return _cached("mbm", lambda: motionbase.MotionBaseModel(P))


def model6():
    return _cached("model6", lambda: s6f.build_model(SP))


def chain6():
    return _cached("chain6", lambda: s6u.closed_chain(SP))


def _rnea_tau():
    """Tree joint forces (12,) at X3[0] (what forces_from_tree projects)."""
    import pinocchio as pin

    m = mbm()
    q, v, a = m.tree_state(X3[0], DX3[0], DDX3[0])
    return np.asarray(pin.rnea(m.model, m.model.createData(), q[0], v[0], a[0]), float)


def _noc_parts():
    k = K.inverse_kinematics(P, X3, DX3, DDX3)
    nc = noc.natural_orthogonal_complement(P, k)
    masses, inertia = noc.body_inertias(P, k)
    return k, nc, masses, inertia


@dataclass
class Case:
    """A public callable, its good arguments (by name; built lazily) and which of them to poison.
    ``names`` maps an argument to the name its message starts with (default: the argument's)."""

    call: Any
    args: Any
    poison: tuple[str, ...]
    names: dict[str, str] = field(default_factory=dict)


def _x1():
    return dict(x=X3[0].copy(), dx=DX3[0].copy(), ddx=DDX3[0].copy())


def _fk1():
    return dict(q=K3.q[0].copy(), dq=K3.dq[0].copy(), ddq=K3.ddq[0].copy())


def _traj(**over):
    a = dict(t=np.arange(4) * 0.1, x=X3.copy(), dx=DX3.copy(), ddx=DDX3.copy())
    a.update(over)
    return a


def _fd():
    return dict(t=np.linspace(0.0, 0.02, 3), x0=X3[0].copy(), dx0=np.zeros(3),
                tf=np.linspace(0.0, 0.02, 5), ff=np.tile(noc.leg_forces(P, X3[0]), (5, 1)))


def _fd_callable():
    f0 = noc.leg_forces(P, X3[0])
    return dict(f=f0.copy())


def _gf():
    k, nc, masses, inertia = _noc_parts()
    return dict(masses=masses, inertias=inertia, N=nc.N, dN=nc.dN, dq=k.dq, ddq=k.ddq,
                gravity=P.gravity_vector)


def _tree12():
    return dict(x=X3[0].copy(), dx=DX3[0].copy(), ddx=DDX3[0].copy(), q=np.zeros(12), v=np.zeros(12),
                a=np.zeros(12))


def _fdata():
    d = model3().create_data()
    fast.forward_kinematics_sample(model3(), d, K3.q[0].copy())   # a warm start
    return d


def _s6x1():
    return dict(x=X6[0].copy(), dx=DX6[0].copy(), ddx=DDX6[0].copy())


#: every public callable of both machines' kinematics and dynamics that takes poses, legs or forces,
#: by its defining module and name, with the arguments the test poisons (each in turn, one element
#: at a time, with NaN, inf and -inf)
CASES: dict[str, Case] = {
    # ---- the paper's machine: kinematics ----------------------------------------------------------
    "motionbase.machines.rph3.kinematics.rotation": Case(
        lambda a: K.rotation(a["phi"], a["psi"]), lambda: dict(phi=X3[:, 1].copy(), psi=X3[:, 2].copy()),
        ("phi", "psi")),
    "motionbase.machines.rph3.kinematics.pose_from_rotation": Case(
        lambda a: K.pose_from_rotation(a["R"]), lambda: dict(R=K.rotation(X3[:, 1], X3[:, 2])), ("R",)),
    "motionbase.machines.rph3.kinematics.leg_direction": Case(
        lambda a: K.leg_direction(a["alpha"], a["beta"]),
        lambda: dict(alpha=K3.alpha.copy(), beta=K3.beta.copy()), ("alpha", "beta")),
    "motionbase.machines.rph3.kinematics.platform_motion": Case(
        lambda a: K.platform_motion(a["x"], a["dx"], a["ddx"]), lambda: dict(x=X3, dx=DX3, ddx=DDX3),
        ("x", "dx", "ddx")),
    "motionbase.machines.rph3.kinematics.inverse_kinematics": Case(
        lambda a: K.inverse_kinematics(P, a["x"], a["dx"], a["ddx"]), lambda: dict(x=X3, dx=DX3, ddx=DDX3),
        ("x", "dx", "ddx")),
    "motionbase.machines.rph3.kinematics.task_jacobian": Case(
        lambda a: K.task_jacobian(P, a["x"]), lambda: dict(x=X3), ("x",)),
    "motionbase.machines.rph3.kinematics.raw_jacobian_condition": Case(
        lambda a: K.raw_jacobian_condition(P, a["x"]), lambda: dict(x=X3), ("x",)),
    "motionbase.machines.rph3.kinematics.check_workspace": Case(
        lambda a: K.check_workspace(P, a["x"], a["q"]), lambda: dict(x=X3, q=K3.q), ("x", "q")),
    "motionbase.machines.rph3.kinematics.check_forces_workspace": Case(
        lambda a: K.check_forces_workspace(P, a["x"]), lambda: dict(x=X3), ("x",)),
    "motionbase.machines.rph3.kinematics.constraint_residual": Case(
        lambda a: K.constraint_residual(P, a["q"], a["alpha"], a["beta"]),
        lambda: dict(q=K3.q, alpha=K3.alpha, beta=K3.beta), ("q", "alpha", "beta")),
    "motionbase.machines.rph3.kinematics.passive_jacobian": Case(
        lambda a: K.passive_jacobian(P, a["q"], a["alpha"], a["beta"], a["dq"]),
        lambda: dict(q=K3.q, alpha=K3.alpha, beta=K3.beta, dq=K3.dq), ("q", "alpha", "beta", "dq")),
    "motionbase.machines.rph3.kinematics.three_point_angular_velocity": Case(
        lambda a: K.three_point_angular_velocity(a["H"], a["dH"]),
        lambda: dict(H=np.swapaxes(K3.r, 1, 2).copy(), dH=np.swapaxes(K3.de, 1, 2).copy()), ("H", "dH")),
    "motionbase.machines.rph3.kinematics.forward_kinematics": Case(
        lambda a: K.forward_kinematics(P, a["q"], a["dq"], a["ddq"], x0=a["x0"]),
        lambda: dict(q=K3.q, dq=K3.dq, ddq=K3.ddq, x0=X3), ("q", "dq", "ddq", "x0")),
    "motionbase.machines.rph3.kinematics.forward_kinematics_paper": Case(
        lambda a: K.forward_kinematics_paper(P, a["q"], a["dq"], a["ddq"], x0=a["x0"]),
        lambda: dict(q=K3.q, dq=K3.dq, ddq=K3.ddq, x0=X3), ("q", "dq", "ddq", "x0")),
    # ---- the paper's machine: Newton-Euler + NOC ----------------------------------------------------
    "motionbase.machines.rph3.noc.leg_forces": Case(
        lambda a: noc.leg_forces(P, a["x"], a["dx"], a["ddx"]), lambda: dict(x=X3, dx=DX3, ddx=DDX3),
        ("x", "dx", "ddx")),
    "motionbase.machines.rph3.noc.reduced_model": Case(
        lambda a: noc.reduced_model(P, a["x"], a["dx"]), lambda: dict(x=X3, dx=DX3), ("x", "dx")),
    "motionbase.machines.rph3.noc.ReducedModel.leg_forces": Case(
        lambda a: noc.reduced_model(P, X3, DX3).leg_forces(a["ddq"]), lambda: dict(ddq=K3.ddq), ("ddq",)),
    "motionbase.machines.rph3.noc.ReducedModel.task_acceleration": Case(
        lambda a: noc.reduced_model(P, X3, DX3).task_acceleration(a["f"]),
        lambda: dict(f=noc.leg_forces(P, X3, DX3, DDX3)), ("f",)),
    "motionbase.machines.rph3.noc.body_twists": Case(
        lambda a: noc.body_twists(_noc_parts()[1], a["dq"]), lambda: dict(dq=K3.dq), ("dq",)),
    "motionbase.machines.rph3.noc.generalized_forces": Case(
        lambda a: noc.generalized_forces(**a), _gf,
        ("masses", "inertias", "N", "dN", "dq", "ddq", "gravity")),
    "motionbase.machines.rph3.noc.forward_dynamics": Case(
        lambda a: noc.forward_dynamics(P, (a["tf"], a["ff"]), a["t"], a["x0"], a["dx0"], method="rk4"),
        _fd, ("t", "x0", "dx0", "tf", "ff"), {"tf": "forces[0]", "ff": "forces[1]"}),
    "motionbase.machines.rph3.noc.forward_dynamics (callable forces)": Case(
        lambda a: noc.forward_dynamics(P, lambda t: a["f"], np.linspace(0, 0.02, 3), X3[0], method="rk4"),
        _fd_callable, ("f",), {"f": "forces("}),
    # ---- the paper's machine: compiled -------------------------------------------------------------
    "motionbase.machines.rph3.fast.leg_forces": Case(
        lambda a: fast.leg_forces(model3(), model3().create_data(), a["x"], a["dx"], a["ddx"]), _x1,
        ("x", "dx", "ddx")),
    "motionbase.machines.rph3.fast.leg_forces_batch": Case(
        lambda a: fast.leg_forces_batch(model3(), a["x"], a["dx"], a["ddx"]),
        lambda: dict(x=X3, dx=DX3, ddx=DDX3), ("x", "dx", "ddx")),
    "motionbase.machines.rph3.fast.forces_soa": Case(
        lambda a: fast.forces_soa(model3(), a["x"], a["dx"], a["ddx"]), lambda: dict(x=X3, dx=DX3, ddx=DDX3),
        ("x", "dx", "ddx")),
    "motionbase.machines.rph3.fast.forward_kinematics_sample": Case(
        lambda a: fast.forward_kinematics_sample(model3(), _fdata(), a["q"], a["dq"], a["ddq"]), _fk1,
        ("q", "dq", "ddq")),
    "motionbase.machines.rph3.fast.forward_kinematics_batch": Case(
        lambda a: fast.forward_kinematics_batch(model3(), a["q"], a["dq"], a["ddq"], x0=a["x0"]),
        lambda: dict(q=K3.q, dq=K3.dq, ddq=K3.ddq, x0=X3[0].copy()), ("q", "dq", "ddq", "x0")),
    "motionbase.machines.rph3.fast.task_acceleration": Case(
        lambda a: fast.task_acceleration(model3(), model3().create_data(), a["x"], a["dx"], a["f"]),
        lambda: dict(x=X3[0].copy(), dx=DX3[0].copy(), f=noc.leg_forces(P, X3[0])), ("x", "dx", "f")),
    "motionbase.machines.rph3.fast.rk4_step": Case(
        lambda a: fast.rk4_step(model3(), model3().create_data(), a["x"], a["dx"], a["f"], float(a["dt"])),
        lambda: dict(x=X3[0].copy(), dx=DX3[0].copy(), f=noc.leg_forces(P, X3[0]), dt=np.array(1e-3)),
        ("x", "dx", "f", "dt")),
    "motionbase.machines.rph3.fast.forces_from_tree": Case(
        lambda a: fast.forces_from_tree(model3(), model3().create_data(), a["x"], a["tau"], mbm()._order),
        lambda: dict(x=X3[0].copy(), tau=_rnea_tau()), ("x", "tau")),
    "motionbase.machines.rph3.fast.tree_state": Case(
        lambda a: fast.tree_state(model3(), a["x"], a["dx"], a["ddx"], mbm()._order, a["q"], a["v"], a["a"]),
        _tree12, ("x", "dx", "ddx")),
    # ---- the paper's machine: Pinocchio -------------------------------------------------------------
    "motionbase.machines.rph3.closed_chain.MotionBaseModel.tree_state": Case(
        lambda a: mbm().tree_state(a["x"], a["dx"], a["ddx"]), lambda: dict(x=X3, dx=DX3, ddx=DDX3),
        ("x", "dx", "ddx")),
    "motionbase.machines.rph3.closed_chain.MotionBaseModel.leg_forces_sample": Case(
        lambda a: mbm().leg_forces_sample(a["x"], a["dx"], a["ddx"]), _x1, ("x", "dx", "ddx")),
    "motionbase.machines.rph3.closed_chain.MotionBaseModel.task_of": Case(
        lambda a: mbm().task_of(a["q"]), lambda: dict(q=mbm().tree_state(X3)[0]), ("q",)),
    "motionbase.machines.rph3.closed_chain.MotionBaseModel.inverse_dynamics": Case(
        lambda a: mbm().inverse_dynamics(a["x"], a["dx"], a["ddx"]), lambda: dict(x=X3, dx=DX3, ddx=DDX3),
        ("x", "dx", "ddx")),
    "motionbase.machines.rph3.closed_chain.leg_forces": Case(
        lambda a: closed_chain.leg_forces(P, Trajectory(**a)), _traj, ("x", "dx", "ddx")),
    # ---- the Stewart platform: kinematics and dynamics ----------------------------------------------
    "motionbase.machines.stewart6.kinematics.rotation": Case(
        lambda a: s6k.rotation(a["roll"], a["pitch"], a["yaw"]),
        lambda: dict(roll=np.array(0.1), pitch=np.array(-0.1), yaw=np.array(0.2)), ("roll", "pitch", "yaw")),
    "motionbase.machines.stewart6.kinematics.omega_map": Case(
        lambda a: s6k.omega_map(a["roll"], a["pitch"], a["yaw"]),
        lambda: dict(roll=np.array(0.1), pitch=np.array(-0.1), yaw=np.array(0.2)), ("roll", "pitch", "yaw")),
    "motionbase.machines.stewart6.kinematics.inverse_kinematics": Case(
        lambda a: s6k.inverse_kinematics(SP, a["x"], a["dx"], a["ddx"]), _s6x1, ("x", "dx", "ddx")),
    "motionbase.machines.stewart6.kinematics.jacobian": Case(
        lambda a: s6k.jacobian(SP, a["x"]), lambda: dict(x=X6[0].copy()), ("x",)),
    "motionbase.machines.stewart6.kinematics.rotation_batch": Case(
        lambda a: s6k.rotation_batch(a["X"]), lambda: dict(X=X6), ("X",)),
    "motionbase.machines.stewart6.kinematics.omega_map_batch": Case(
        lambda a: s6k.omega_map_batch(a["X"]), lambda: dict(X=X6), ("X",)),
    "motionbase.machines.stewart6.kinematics.legs_batch": Case(
        lambda a: s6k.legs_batch(SP, a["X"]), lambda: dict(X=X6), ("X",)),
    "motionbase.machines.stewart6.kinematics.jacobian_batch": Case(
        lambda a: s6k.jacobian_batch(SP, a["X"]), lambda: dict(X=X6), ("X",)),
    "motionbase.machines.stewart6.kinematics.leg_rates_batch": Case(
        lambda a: s6k.leg_rates_batch(SP, a["X"], a["DX"]), lambda: dict(X=X6, DX=DX6), ("X", "DX")),
    "motionbase.machines.stewart6.kinematics.forward_kinematics": Case(
        lambda a: s6k.forward_kinematics(SP, a["q"], a["x0"]),
        lambda: dict(q=s6k.inverse_kinematics(SP, X6[0])["q"], x0=SP.neutral_pose), ("q", "x0")),
    "motionbase.machines.stewart6.kinematics.leg_forces_massless": Case(
        lambda a: s6k.leg_forces_massless(SP, a["x"], a["dx"], a["ddx"]), _s6x1, ("x", "dx", "ddx")),
    "motionbase.machines.stewart6.kinematics.leg_forces": Case(
        lambda a: s6k.leg_forces(SP, a["x"], a["dx"], a["ddx"]), _s6x1, ("x", "dx", "ddx")),
    "motionbase.machines.stewart6.kinematics.body_motion": Case(
        lambda a: s6k.body_motion(SP, a["x"], a["dx"], a["ddx"]), _s6x1, ("x", "dx", "ddx")),
    "motionbase.machines.stewart6.regressor.leg_forces_many": Case(
        lambda a: s6r.leg_forces_many(SP, a["x"], a["dx"], a["ddx"]), lambda: dict(x=X6, dx=DX6, ddx=DDX6),
        ("x", "dx", "ddx")),
    # ---- the Stewart platform: compiled -------------------------------------------------------------
    "motionbase.machines.stewart6.fast.leg_forces_batch": Case(
        lambda a: s6f.leg_forces_batch(model6(), a["x"], a["dx"], a["ddx"]),
        lambda: dict(x=X6, dx=DX6, ddx=DDX6), ("x", "dx", "ddx")),
    "motionbase.machines.stewart6.fast.forces_unchecked": Case(
        lambda a: s6f.forces_unchecked(model6(), a["x"], a["dx"], a["ddx"]),
        lambda: dict(x=X6, dx=DX6, ddx=DDX6), ("x", "dx", "ddx")),
    "motionbase.machines.stewart6.fast.leg_forces_sample": Case(
        lambda a: s6f.leg_forces_sample(model6(), a["x"], a["dx"], a["ddx"], np.empty(s6f.WORK_SIZE),
                                        np.empty(6)), _s6x1, ("x", "dx", "ddx")),
    "motionbase.machines.stewart6.fast.inside_batch": Case(
        lambda a: s6f.inside_batch(model6(), s6f.build_limits(SP), a["X"]), lambda: dict(X=X6), ("X",)),
    # ---- the Stewart platform: Pinocchio ------------------------------------------------------------
    "motionbase.machines.stewart6.urdf.pinocchio_leg_forces": Case(
        lambda a: s6u.pinocchio_leg_forces(SP, a["x"], a["dx"], a["ddx"], chain6()), _s6x1,
        ("x", "dx", "ddx")),
    "motionbase.machines.stewart6.urdf.tree_state": Case(
        lambda a: s6u.tree_state(chain6(), SP, a["x"], a["dx"], a["ddx"]), _s6x1, ("x", "dx", "ddx")),
}

#: public callables that take no pose, legs or forces, or whose inputs the checked routes build
EXEMPT = {
    "motionbase.params.Parameters": "parameters: ParameterError names the key",
    "motionbase.params.load_params": "parameters: ParameterError names the key",
    "motionbase.machines.load_machine": "a parameter file: ParameterError names the key (the machine model's "
                                        "methods refuse bad arrays: the machine model test below)",
    "motionbase.machines.stewart6.params.StewartParameters": "parameters: ParameterError names the key",
    "motionbase.machines.stewart6.params.load_stewart": "parameters: ParameterError names the key",
    "motionbase.machines.rph3.load": "parameters: load_params, ParameterError names the key",
    "motionbase.trajectory.Trajectory": "from_samples refuses NaN (TrajectoryError); routes check it",
    "motionbase.trajectory.manoeuvre": "builds its own samples from checked scalars (TrajectoryError)",
    "motionbase.machines.rph3.machine": "parameters and a margin",
    "motionbase.machines.stewart6.machine": "parameters and a margin",
    "motionbase.machines.rph3.evaluate": "the guard's kernel: NaN sets the POSE bit (tested below)",
    "motionbase.machines.stewart6.fast.evaluate": "the guard's kernel: NaN sets the POSE bit (tested below)",
    "motionbase.machines.rph3.kinematics.branch_sign": "parameters only",
    "motionbase.machines.rph3.kinematics.PlatformMotion": "a result",
    "motionbase.machines.rph3.kinematics.LegKinematics": "a result",
    "motionbase.machines.rph3.kinematics.PassiveAngles": "a result",
    "motionbase.machines.rph3.kinematics.ForwardResult": "a result",
    "motionbase.machines.rph3.noc.NaturalComplement": "a result",
    "motionbase.machines.rph3.noc.natural_orthogonal_complement": "takes the LegKinematics of the checked IK",
    "motionbase.machines.rph3.noc.body_inertias": "takes the LegKinematics of the checked IK",
    "motionbase.machines.rph3.closed_chain.Reactions": "a result",
    "motionbase.machines.rph3.fast.Model": "built by build_model",
    "motionbase.machines.rph3.fast.Data": "a workspace",
    "motionbase.machines.rph3.fast.build_model": "parameters only",
    "motionbase.machines.stewart6.fast.Model": "built by build_model",
    "motionbase.machines.stewart6.fast.build_model": "parameters only",
    "motionbase.machines.stewart6.fast.build_limits": "parameters and a margin",
    "motionbase.machines.stewart6.urdf.urdf_text": "parameters only",
    "motionbase.machines.stewart6.urdf.closures_text": "no input",
    "motionbase.machines.stewart6.urdf.closed_chain": "parameters only",
    "motionbase.machines.stewart6.urdf.write_model_files": "parameters and a folder",
}

MODULES = [motionbase, K, noc, fast, rph3, closed_chain, s6, s6k, s6f, s6u]


def _public_callables() -> set[str]:
    """Every public callable of the modules' ``__all__`` (a class counts as its public methods, when
    it has any; exceptions and constants do not count), by defining module and qualified name."""
    out = set()
    for mod in MODULES:
        for name in mod.__all__:
            obj = getattr(mod, name)
            if isinstance(obj, types.ModuleType) or not callable(obj):
                continue
            if isinstance(obj, type) and issubclass(obj, BaseException):
                continue
            f = getattr(obj, "py_func", obj)
            key = f"{f.__module__}.{f.__qualname__}"
            if isinstance(obj, type) and key not in EXEMPT:
                methods = [k for k, v in vars(obj).items() if not k.startswith("_")
                           and (inspect.isfunction(v) or isinstance(v, (classmethod, staticmethod)))]
                out.update(f"{key}.{m}" for m in methods)
                if not methods:
                    out.add(key)
            else:
                out.add(key)
    return out


def test_every_public_callable_is_checked_or_exempt():
    listed = {k.split(" (")[0] for k in CASES} | set(EXEMPT)
    missing = sorted(_public_callables() - listed)
    assert not missing, f"public callables without a bad-input case (add them to CASES or EXEMPT): {missing}"
    stale = sorted(k for k in listed if k not in _public_callables())
    assert not stale, f"CASES/EXEMPT name callables that are not public any more: {stale}"


def _poisoned(a, value):
    """A copy of ``a`` with its last row's second element (or its only element) set to ``value``."""
    b = np.array(a, dtype=float, copy=True)
    if b.ndim == 0:
        return np.array(value)
    index = (b.shape[0] - 1, 1) + (0,) * (b.ndim - 2) if b.ndim >= 2 else (min(1, b.shape[0] - 1),)
    b[index] = value
    return b


@pytest.mark.parametrize("key", list(CASES))
def test_nan_and_inf_in_each_argument_raise_input_error_naming_it(key):
    case = CASES[key]
    good = case.args()
    case.call(dict(good))   # the good arguments are fine
    for arg in case.poison:
        for value in (math.nan, math.inf, -math.inf):
            bad = dict(good)
            bad[arg] = _poisoned(good[arg], value)
            with pytest.raises(InputError) as err:
                case.call(bad)
            name = case.names.get(arg, arg)
            assert str(err.value).startswith(name), f"{key}({arg}={value}): {err.value}"
            assert ("NaN" if math.isnan(value) else ("-inf" if value < 0 else "inf")) in str(err.value) \
                or name.endswith("("), f"{key}({arg}={value}): {err.value}"
            assert isinstance(err.value, ValueError)


def test_the_message_names_row_and_column():
    X = X3.copy()
    X[3, 1] = math.nan
    with pytest.raises(InputError, match=re.escape("x: NaN at row 3, column phi (x[3, 1])")):
        noc.leg_forces(P, X)
    with pytest.raises(InputError, match=re.escape("ddx: inf at column psi (ddx[2])")):
        fast.leg_forces(model3(), model3().create_data(), X3[0], DX3[0], np.array([0.0, 0.0, math.inf]))
    X = X6.copy()
    X[2, 3] = -math.inf
    with pytest.raises(InputError, match=re.escape("x: -inf at row 2, column roll (x[2, 3])")):
        s6f.leg_forces_batch(model6(), X)


def test_nan_no_longer_reaches_lapack(capfd):
    """Issue: ``LinAlgError: SVD did not converge`` and LAPACK's "DLASCL parameter number 4" on stderr."""
    X = X3.copy()
    X[0, 2] = math.nan
    for call in (lambda: noc.leg_forces(P, X), lambda: mbm().inverse_dynamics(X, DX3, DDX3),
                 lambda: K.raw_jacobian_condition(P, X)):
        with pytest.raises(InputError):
            call()
    assert "DLASCL" not in capfd.readouterr().err


def test_the_guard_kernels_flag_nan_as_outside():
    for machine, n in ((rph3.machine(P), 3), (s6.machine(SP), 6)):
        x = machine.neutral.copy()
        x[1] = math.nan
        z = np.zeros(n)
        lim = machine.limits(0.02)
        bad = machine.evaluate(machine.theta, lim, x, z, z, np.empty((n, n)), np.empty(machine.work_size),
                               np.empty(3 * n))
        assert bad & 1


# ---------------------------------------------------------------------------------------------------
# leg forces outside the workspace, every route, both machines
# ---------------------------------------------------------------------------------------------------
OUTSIDE3 = {"h = 5 m": np.array([5.0, 0.0, 0.0]), "h = -1.2 m": np.array([-1.2, 0.0, 0.0]),
            "phi = 89 deg": np.array([1.2, 89 * DEG, 0.0]), "psi = 89 deg": np.array([1.2, 0.0, 89 * DEG])}
_Z3 = np.zeros(3)


def _traj_at(x):
    X = np.vstack([X3, x])
    return Trajectory(np.arange(5) * 0.1, X, np.zeros_like(X), np.zeros_like(X))


ROUTES3 = {
    "noc.leg_forces": lambda x: noc.leg_forces(P, np.vstack([X3, x])),
    "noc.leg_forces (one sample)": lambda x: noc.leg_forces(P, x, _Z3, _Z3),
    "noc.leg_forces (trajectory)": lambda x: noc.leg_forces(P, _traj_at(x)),
    "fast.leg_forces": lambda x: fast.leg_forces(model3(), model3().create_data(), x, _Z3, _Z3),
    "fast.leg_forces_batch": lambda x: fast.leg_forces_batch(model3(), np.vstack([X3, x])),
    "fast.forces_from_tree": lambda x: fast.forces_from_tree(model3(), model3().create_data(), x,
                                                             np.zeros(12), mbm()._order),
    "MotionBaseModel.inverse_dynamics": lambda x: mbm().inverse_dynamics(np.vstack([X3, x]), np.zeros((5, 3)),
                                                                          np.zeros((5, 3))),
    "MotionBaseModel.inverse_dynamics (reactions)": lambda x: mbm().inverse_dynamics(x, _Z3, _Z3,
                                                                                      reactions=True),
    "MotionBaseModel.leg_forces_sample": lambda x: mbm().leg_forces_sample(x, _Z3, _Z3),
    "closed_chain.leg_forces": lambda x: closed_chain.leg_forces(P, _traj_at(x)),
}


@pytest.mark.parametrize("route", list(ROUTES3))
@pytest.mark.parametrize("pose", list(OUTSIDE3))
def test_leg_forces_outside_the_workspace_are_refused_on_every_route_of_the_paper_machine(route, pose):
    with pytest.raises(OutsideWorkspaceError, match="heave_range|singular") as err:
        ROUTES3[route](OUTSIDE3[pose])
    assert "check=False" in str(err.value)


def test_check_false_computes_the_forces_anyway():
    x = OUTSIDE3["h = 5 m"]
    f = noc.leg_forces(P, x, _Z3, _Z3, check=False)
    g = fast.leg_forces(model3(), model3().create_data(), x, _Z3, _Z3, check=False)
    h = fast.leg_forces_batch(model3(), x[None], check=False)[0]
    np.testing.assert_allclose(g, f, rtol=1e-9)
    np.testing.assert_allclose(h, f, rtol=1e-9)
    np.testing.assert_allclose(mbm().inverse_dynamics(x, _Z3, _Z3, check=False)[0], f, rtol=1e-8)
    x6 = SP.neutral_pose + np.array([0, 0, 3.5, 0, 0, 0])
    np.testing.assert_allclose(s6f.leg_forces_batch(model6(), x6[None], check=False)[0],
                               s6k.leg_forces(SP, x6, check=False), rtol=1e-8)


def test_the_samples_inside_pass_and_the_first_outside_is_named():
    f = fast.leg_forces_batch(model3(), X3, DX3, DDX3)
    np.testing.assert_allclose(f, noc.leg_forces(P, X3, DX3, DDX3), rtol=1e-9, atol=1e-9)
    X = np.vstack([X3, X3])
    X[6, 0] = 1.5
    for call in (lambda: noc.leg_forces(P, X), lambda: fast.leg_forces_batch(model3(), X),
                 lambda: mbm().inverse_dynamics(X, np.zeros_like(X), np.zeros_like(X))):
        with pytest.raises(OutsideWorkspaceError, match="sample 6 .*heave_range"):
            call()


def test_singular_cond_is_a_limit_that_check_reports_not_an_error():
    """``geometry.singular_cond`` is a dexterity limit (``motionbase check`` reports it); the leg forces
    refuse only the poses at or beyond a singularity, so a design whose motion passes its singular_cond
    keeps its forces (the sweep's references need them)."""
    from motionbase.workspace.limits import build_workspace, check_motion

    x = np.array([1.2, 60 * DEG, 0.0])     # cond(J~) about 15, the neutral pose's branch
    strict = P.replace(singular_cond=10.0)
    m = fast.build_model(strict)
    f = noc.leg_forces(strict, x, _Z3, _Z3)
    np.testing.assert_allclose(fast.leg_forces(m, m.create_data(), x, _Z3, _Z3), f, rtol=1e-9)
    np.testing.assert_allclose(fast.leg_forces_batch(m, x[None])[0], f, rtol=1e-9)
    violations, _ = check_motion(build_workspace(strict, check_neutral=False), x[None], _Z3[None], _Z3[None])
    assert "singular" in [v.name for v in violations]
    sp = s6.StewartParameters(shared=s6.StewartParameters().shared.replace(singular_cond=1.5))
    x6 = sp.neutral_pose + np.array([0, 0, 0, 10 * DEG, 0, 0])
    f6 = s6k.leg_forces(sp, x6)
    np.testing.assert_allclose(s6f.leg_forces_batch(s6f.build_model(sp), x6[None])[0], f6, rtol=1e-8)


OUTSIDE6 = {"heave 5 m": np.array([0, 0, 5.0, 0, 0, 0]), "heave -1.2 m": np.array([0, 0, -1.2, 0, 0, 0]),
            "roll 89 deg": SP.neutral_pose + np.array([0, 0, 0, 89 * DEG, 0, 0]),
            "pitch 90 deg": SP.neutral_pose + np.array([0, 0, 0, 0, 90 * DEG, 0])}
_Z6 = np.zeros(6)
ROUTES6 = {
    "kinematics.leg_forces": lambda x: s6k.leg_forces(SP, x),
    "kinematics.leg_forces_massless": lambda x: s6k.leg_forces_massless(SP, x),
    "leg_forces_many": lambda x: s6.leg_forces_many(SP, np.vstack([X6, x])),
    "fast.leg_forces_batch": lambda x: s6f.leg_forces_batch(model6(), np.vstack([X6, x])),
    "fast.leg_forces_sample": lambda x: s6f.leg_forces_sample(model6(), x, _Z6, _Z6, np.empty(s6f.WORK_SIZE),
                                                              np.empty(6)),
    "urdf.pinocchio_leg_forces": lambda x: s6u.pinocchio_leg_forces(SP, x, chain=chain6()),
}


@pytest.mark.parametrize("route", list(ROUTES6))
@pytest.mark.parametrize("pose", list(OUTSIDE6))
def test_leg_forces_outside_the_workspace_are_refused_on_every_route_of_the_stewart_platform(route, pose):
    with pytest.raises(OutsideWorkspaceError, match="heave_range|attitude|singular") as err:
        ROUTES6[route](OUTSIDE6[pose].astype(float))
    assert "check=False" in str(err.value)


def test_the_stewart_routes_agree_inside():
    f = s6f.leg_forces_batch(model6(), X6, DX6, DDX6)
    np.testing.assert_allclose(f, s6.leg_forces_many(SP, X6, DX6, DDX6), rtol=1e-8, atol=1e-6)
    out = np.empty(6)
    for k in range(len(X6)):
        s6f.leg_forces_sample(model6(), X6[k], DX6[k], DDX6[k], np.empty(s6f.WORK_SIZE), out)
        np.testing.assert_allclose(out, f[k], rtol=1e-8, atol=1e-6)
        np.testing.assert_allclose(s6k.leg_forces(SP, X6[k], DX6[k], DDX6[k]), f[k], rtol=1e-8, atol=1e-6)


# ---------------------------------------------------------------------------------------------------
# shapes: (N, n), a transposed batch refused, a square one read by rows
# ---------------------------------------------------------------------------------------------------
def test_a_transposed_batch_is_refused():
    X = np.vstack([X3, X3[:1]])          # (5, 3)
    calls = {
        "noc.leg_forces": lambda a: noc.leg_forces(P, a),
        "fast.leg_forces_batch": lambda a: fast.leg_forces_batch(model3(), a),
        "fast.forces_soa": lambda a: fast.forces_soa(model3(), a),
        "inverse_kinematics": lambda a: K.inverse_kinematics(P, a),
        "MotionBaseModel.inverse_dynamics": lambda a: mbm().inverse_dynamics(a, np.zeros((3, 5)),
                                                                              np.zeros((3, 5))),
        "forward_kinematics_batch": lambda a: fast.forward_kinematics_batch(model3(), a),
    }
    message = re.escape("expected (N, 3)") + ".*" + re.escape("got (3, 5): transpose it")
    for name, call in calls.items():
        with pytest.raises(InputError, match=message):
            call(X.T)
        assert name
    with pytest.raises(InputError, match="dx: expected"):
        noc.leg_forces(P, X, X.T)
    X = np.vstack([X6, X6[:1]])          # (5, 6)
    for call in (lambda a: s6.leg_forces_many(SP, a), lambda a: s6f.leg_forces_batch(model6(), a),
                 lambda a: s6k.jacobian_batch(SP, a)):
        with pytest.raises(InputError, match=re.escape("got (6, 5): transpose it")):
            call(X.T)


def test_a_square_batch_is_read_row_by_row():
    X = X3[:3]                            # (3, 3): three samples
    f = noc.leg_forces(P, X, DX3[:3], DDX3[:3])
    rows = np.array([noc.leg_forces(P, X[i], DX3[i], DDX3[i]) for i in range(3)])
    np.testing.assert_allclose(f, rows, rtol=1e-12)
    np.testing.assert_allclose(fast.leg_forces_batch(model3(), X, DX3[:3], DDX3[:3]), rows, rtol=1e-9)
    X = np.vstack([X6, X6[:2]])         # (6, 6): six samples
    np.testing.assert_allclose(s6.leg_forces_many(SP, X), np.array([s6k.leg_forces(SP, x) for x in X]),
                               rtol=1e-8)


# ---------------------------------------------------------------------------------------------------
# results stay put
# ---------------------------------------------------------------------------------------------------
def test_two_calls_give_two_arrays():
    m, d = model3(), model3().create_data()
    calls = {
        "fast.leg_forces": lambda k: fast.leg_forces(m, d, X3[k], DX3[k], DDX3[k]),
        "fast.task_acceleration": lambda k: fast.task_acceleration(m, d, X3[k], DX3[k],
                                                                   noc.leg_forces(P, X3[k])),
        "fast.rk4_step": lambda k: fast.rk4_step(m, d, X3[k], DX3[k], noc.leg_forces(P, X3[k]), 1e-3)[0],
        "fast.forces_from_tree": lambda k: fast.forces_from_tree(m, d, X3[k], np.full(12, 10.0 * k + 1),
                                                                 mbm()._order),
        "MotionBaseModel.leg_forces_sample": lambda k: mbm().leg_forces_sample(X3[k], DX3[k], DDX3[k]),
    }
    for name, call in calls.items():
        results = [call(k) for k in range(3)]
        assert results[0] is not results[1], name
        assert not np.allclose(results[0], results[1]), name   # the first is not overwritten by the second
        np.testing.assert_array_equal(results[0], call(0))
    d2 = m.create_data()
    a = fast.forward_kinematics_sample(m, d2, K3.q[0].copy())
    b = fast.forward_kinematics_sample(m, d2, K3.q[1].copy())
    assert a is not b and a is not d2.x
    np.testing.assert_allclose(a, X3[0], atol=1e-9)
    np.testing.assert_allclose(b, X3[1], atol=1e-9)
    a[:] = 0.0                            # the caller's array: the warm start is not touched
    np.testing.assert_allclose(fast.forward_kinematics_sample(m, d2, K3.q[2].copy()), X3[2], atol=1e-9)


def test_out_makes_reuse_explicit():
    m, d = model3(), model3().create_data()
    buf = np.empty(3)
    assert fast.leg_forces(m, d, X3[0], DX3[0], DDX3[0], out=buf) is buf
    np.testing.assert_allclose(buf, noc.leg_forces(P, X3[0], DX3[0], DDX3[0]), rtol=1e-9)
    assert fast.task_acceleration(m, d, X3[0], DX3[0], buf.copy(), out=buf) is buf
    np.testing.assert_allclose(buf, DDX3[0], atol=1e-8)
    assert mbm().leg_forces_sample(X3[1], DX3[1], DDX3[1], out=buf) is buf
    with pytest.raises(InputError, match="out has shape"):
        fast.leg_forces(m, d, X3[0], DX3[0], DDX3[0], out=np.empty(2))
    # the Stewart platform's one-sample kernel writes into the caller's out
    o1, o2 = np.empty(6), np.empty(6)
    w = np.empty(s6f.WORK_SIZE)
    s6f.leg_forces_sample(model6(), X6[0], DX6[0], DDX6[0], w, o1)
    s6f.leg_forces_sample(model6(), X6[1], DX6[1], DDX6[1], w, o2)
    assert not np.allclose(o1, o2)
    np.testing.assert_allclose(o1, s6k.leg_forces(SP, X6[0], DX6[0], DDX6[0]), rtol=1e-8, atol=1e-6)
    with pytest.raises(InputError, match="expected x, dx, ddx, out of shape"):
        s6f.leg_forces_sample(model6(), X6[0], DX6[0], DDX6[0], w, np.empty(3))


def test_a_model_built_from_a_design_vector_gets_the_pose_test():
    """A ``Model(params, theta)`` built from a sweep's design vector gets the pose test's limits of
    ``params`` (``Model.checks``); ``theta`` keeps the machine's layout."""
    th = model3().theta.copy()
    m = fast.Model(P, th)
    assert th.size == fast._SIZE
    np.testing.assert_array_equal(m.checks, model3().checks)
    with pytest.raises(OutsideWorkspaceError):
        fast.leg_forces(m, m.create_data(), OUTSIDE3["h = 5 m"], _Z3, _Z3)
    m6 = s6f.Model(SP, model6().theta.copy())
    assert m6.theta.size == s6f._SIZE
    np.testing.assert_array_equal(m6.checks, model6().checks)


@pytest.mark.parametrize("machine", ["rph3", "stewart6"])
def test_the_compiled_pose_test_decides_as_the_numpy_one(machine):
    """Random poses in and around the workspace: the batch kernel, the one-sample kernel and the NumPy
    test (check_forces_workspace) refuse the same samples (the Stewart batch takes the sign of det W by
    Laplace, the one-sample kernel by elimination, NumPy by LU)."""
    rng = np.random.default_rng(7)
    n = 300
    if machine == "rph3":
        lo, hi = P.heave_range
        X = np.column_stack([rng.uniform(lo - 0.1, hi + 0.1, n), rng.uniform(-1.6, 1.6, (n, 2))])
        ref = []
        for x in X:
            try:
                K.check_forces_workspace(P, x[None])
                ref.append(False)
            except OutsideWorkspaceError:
                ref.append(True)
        m, d = model3(), model3().create_data()

        def one(x):
            return fast.leg_forces(m, d, x, _Z3, _Z3)

        def batch(X):
            return fast.leg_forces_batch(m, X)
    else:
        lo, hi = SP.heave_range
        X = np.column_stack([rng.uniform(-0.5, 0.5, (n, 2)), rng.uniform(lo - 0.1, hi + 0.1, n),
                             rng.uniform(-1.6, 1.6, (n, 2)), rng.uniform(-3.0, 3.0, n)])
        ref = []
        for x in X:
            try:
                s6w.check_forces_workspace(SP, x[None])
                ref.append(False)
            except OutsideWorkspaceError:
                ref.append(True)
        w, o = np.empty(s6f.WORK_SIZE), np.empty(6)

        def one(x):
            return s6f.leg_forces_sample(model6(), x, _Z6, _Z6, w, o)

        def batch(X):
            return s6f.leg_forces_batch(model6(), X)
    assert 0 < sum(ref) < n   # both kinds are drawn
    for x, refused in zip(X, ref, strict=True):
        for call in (lambda x=x: one(x), lambda x=x: batch(x[None])):
            if refused:
                with pytest.raises(OutsideWorkspaceError):
                    call()
            else:
                call()


# ---------------------------------------------------------------------------------------------------
# the machine model (motionbase.load_machine) and the closed loop's plant, all three machines
# ---------------------------------------------------------------------------------------------------
MACHINE_FILES = {"rph3": None, "stewart6": "examples/stewart.toml", "rotary6": "examples/rotary.toml"}


def _machine_file(name):
    from pathlib import Path

    f = MACHINE_FILES[name]
    return None if f is None else Path(__file__).resolve().parents[1] / f


def _model_cases(m):
    """Each public method of the machine model that takes poses, legs or forces, its good arguments at
    neutral, by name."""
    n = m.n_dof
    x, z = np.asarray(m.neutral, float), np.zeros(n)
    q = np.asarray(m.inverse_kinematics(x).q, float)
    f = np.asarray(m.leg_forces(x), float)
    cases = {
        "inverse_kinematics": (lambda a: m.inverse_kinematics(a["x"], a["dx"], a["ddx"]),
                               dict(x=x, dx=z, ddx=z)),
        "forward_kinematics": (lambda a: m.forward_kinematics(a["q"], a["dq"], a["x0"]),
                               dict(q=q, dq=np.zeros_like(q), x0=x)),
        "jacobian": (lambda a: m.jacobian(a["x"]), dict(x=x)),
        "condition": (lambda a: m.condition(a["x"]), dict(x=x)),
        "forward_dynamics": (lambda a: m.forward_dynamics(a["x"], a["dx"], a["f"]), dict(x=x, dx=z, f=f)),
        "mass_matrix": (lambda a: m.mass_matrix(a["x"]), dict(x=x)),
        "forward_dynamics_derivatives": (lambda a: m.forward_dynamics_derivatives(a["x"], a["dx"], a["f"]),
                                         dict(x=x, dx=z, f=f)),
        "leg_forces_derivatives": (lambda a: m.leg_forces_derivatives(a["x"], a["dx"], a["ddx"]),
                                   dict(x=x, dx=z, ddx=z)),
    }
    for r in m.routes:
        cases[f"leg_forces[{r}]"] = (lambda a, r=r: m.leg_forces(a["x"], a["dx"], a["ddx"], route=r),
                                     dict(x=x, dx=z, ddx=z))
    return cases


@pytest.mark.parametrize("machine", list(MACHINE_FILES))
def test_the_machine_model_refuses_nan_and_inf_by_name_on_every_machine(machine):
    """``motionbase.load_machine``'s methods on the paper's machine, the Stewart platform and the rotary
    hexapod: NaN, inf and -inf in each argument raise InputError starting with the argument's name;
    the leg forces at h = 5 m and h = -1.2 m raise OutsideWorkspaceError naming heave_range on each
    route."""
    m = motionbase.load_machine(_machine_file(machine))
    for key, (call, good) in _model_cases(m).items():
        call(dict(good))
        for arg in good:
            for value in (math.nan, math.inf, -math.inf):
                bad = dict(good)
                bad[arg] = _poisoned(good[arg], value)
                with pytest.raises(InputError) as err:
                    call(bad)
                assert str(err.value).startswith(f"{arg}: "), f"{machine}.{key}({arg}={value}): {err.value}"
    heave = m.dof_names.index("heave" if "heave" in m.dof_names else "h")
    for h in (5.0, -1.2):
        x = np.asarray(m.neutral, float).copy()
        x[heave] = h
        for r in m.routes:
            with pytest.raises(OutsideWorkspaceError, match="heave_range"):
                m.leg_forces(x, route=r)


@pytest.mark.parametrize("machine", list(MACHINE_FILES))
@pytest.mark.parametrize("actuator", ["ideal", "hydraulic", "electric"])
def test_the_plant_refuses_nan_and_inf_by_name(machine, actuator):
    """The closed loop's plant: ``step``, ``derivative``, ``forces``, ``outputs``, ``measure`` (the state
    ``s``, the input ``u``), ``leg_lengths``, ``rest_state`` and ``state_on`` (the pose ``x``) raise
    InputError naming the argument (the issue: NaN in Plant.step's input came back as NaN, and
    ``forces`` at a NaN state of ideal legs gave finite forces); ``check=False`` skips it."""
    from plants import params_for

    from motionbase.control import Plant
    from motionbase.machines import load_machine_params

    params = params_for(load_machine_params(_machine_file(machine)), actuator)
    if params is None:   # not an actuator of this machine (refused, as params_for asserts)
        return
    plant = Plant(params, actuator)
    s, u = plant.rest_state()
    x = np.asarray(s[:plant.n_dof], float)
    z = np.zeros(plant.n_dof)
    calls = {   # the call, the arguments it takes
        "step": (lambda a: plant.step(a["s"].copy(), a["u"], 1e-3), "su"),
        "derivative": (lambda a: plant.derivative(a["s"], a["u"]), "su"),
        "forces": (lambda a: plant.forces(a["s"], a["u"]), "su"),
        "outputs": (lambda a: plant.outputs(a["s"], a["u"]), "su"),
        "measure": (lambda a: plant.measure(a["s"]), "s"),
        "leg_lengths": (lambda a: plant.leg_lengths(a["x"]), "x"),
        "rest_state": (lambda a: plant.rest_state(a["x"]), "x"),
        "state_on": (lambda a: plant.state_on(a["x"], z, z), "x"),
    }
    good = {"s": s, "u": u, "x": x}
    for name, (call, args) in calls.items():
        call(dict(good))
        for arg in args:
            for value in (math.nan, math.inf, -math.inf):
                bad = dict(good)
                bad[arg] = _poisoned(good[arg], value)
                with pytest.raises(InputError) as err:
                    call(bad)
                assert str(err.value).startswith(f"{arg}: "), f"{name}({arg}={value}): {err.value}"
    bad = s.copy()
    bad[1] = math.nan
    plant.derivative(bad, u, check=False)      # check=False: no test
    plant.measure(bad, check=False)
