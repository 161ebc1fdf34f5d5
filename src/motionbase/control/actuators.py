"""The actuators that move the legs: ideal force sources, servo-hydraulic cylinders, electric ball screws.

Each leg has one actuator along its axis; ``f_i`` is the force it applies to its leg
(positive extends the leg, the convention of ``motionbase forces``).

- ``ideal``: the commanded force is applied, ``f = u`` (N).
- ``hydraulic`` (Merritt, *Hydraulic Control Systems*, Wiley 1967, ch. 5-6; Jelali & Kroll,
  *Hydraulic Servo-systems*, Springer 2003): a critically centred four-way servo-valve whose
  spool follows the normalised command ``u`` in ``[-1, 1]`` as a second-order system
  ``x_v'' = w_v^2 (sat(u) - x_v) - 2 zeta_v w_v x_v'``; orifice flows ``Q = K_v x_v sqrt(dp)``
  from the supply ``p_s`` into one chamber and from the other to the return ``p_r``
  (``sqrt`` regularised below ``delta_p`` so that it stays differentiable); chamber
  pressures with oil compressibility and volumes that change with the stroke,
  ``p_a' = beta/V_a (Q_a - A_a q' - C_i (p_a - p_b))``,
  ``p_b' = beta/V_b (Q_b + A_b q' + C_i (p_a - p_b))``, ``V_a = V_0 + A_a (q - q_closed)``,
  ``V_b = V_0 + A_b (q_closed + stroke - q)``; the force
  ``f = p_a A_a - p_b A_b - b q' - F_c tanh(q'/v_s)`` (viscous and Coulomb seal friction).
  Defaults: a 210 bar supply, a 36/25 mm cylinder (21.4 kN push, 11.1 kN pull at stall,
  so the 10.7 kN peak of the paper's RPH manoeuvre is reachable) and a 100 Hz servo-valve
  rated 40 L/min at 35 bar per land (of the class of a Moog G761), oil bulk modulus
  1.4 GPa (Merritt's design value with entrained air).
- ``electric``: a servo motor on a ball screw of lead ``lead`` (m per turn),
  ``f = eta (2 pi / lead) tau - J_r (2 pi / lead)^2 q'' - b q' - F_c tanh(q'/v_s)``: the
  rotor's inertia is reflected onto the leg; the motor torque follows the command through
  the current loop, ``tau' = (sat(u) - tau)/T_e``, ``|u| <= tau_max``. Defaults: a 55 N m
  servo motor with a 1.2e-3 kg m^2 rotor on a 20 mm-lead screw (15.6 kN, the spec's push
  limit; 1 m/s at 3000 rpm), a 1 ms current loop. ``speed_max`` (rad/s at the motor, default none): the
  most torque in the motor's direction of turning is ``torque_max`` up to 90 % of it and falls linearly to
  zero at it (the drive's voltage limit, a servo's torque-speed curve reduced to its corner); the motor
  speed is ``(2 pi / lead) q'``; back-driven past ``speed_max`` it brakes, down to ``-torque_max`` at
  110 % of it.

Parameters come from the ``[actuator]`` table of the parameter file, ``model`` choosing
the kind; a bad key or value raises :class:`ActuatorError` naming ``actuator.<key>``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numba as nb
import numpy as np

from ..jit import JIT as _JIT

__all__ = ["ActuatorError", "ACTUATORS", "IdealActuator", "HydraulicActuator", "ElectricActuator",
           "actuator_from_table", "make_actuator"]

ACTUATORS = ("ideal", "hydraulic", "electric")


#: the share of ``speed_max`` either side of it over which an electric motor's torque runs from
#: ``torque_max`` (at 90 %) through zero (at 100 %) to braking at ``-torque_max`` (at 110 %)
SPEED_BAND = 0.1


@nb.njit(**_JIT)
def motor_torque_cap(torque_max: float, speed_max: float, motor_speed: float) -> float:
    """The most torque an electric motor gives in its direction of turning at ``motor_speed`` (rad/s):
    ``torque_max`` up to ``(1 - SPEED_BAND) speed_max``, falling linearly to zero at ``speed_max`` (the
    drive's voltage limit) and on to ``-torque_max`` (braking: back-driven past its speed, the motor
    generates) at ``(1 + SPEED_BAND) speed_max``; ``torque_max`` without a limit (``inf``). The plant's
    kernel and :meth:`ElectricActuator.torque_cap` both use it."""
    if not speed_max < math.inf:
        return torque_max
    w = abs(motor_speed)
    return torque_max * min(1.0, max(-1.0, (speed_max - w) / (SPEED_BAND * speed_max)))


class ActuatorError(ValueError):
    """An actuator name or parameter is invalid (the message names ``actuator.<key>``)."""


def _check(obj, positive=(), nonneg=(), may_be_inf=()) -> None:
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.name in may_be_inf and isinstance(v, (int, float)) and v == math.inf:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ActuatorError(f"actuator.{f.name}: expected a finite number, got {v!r}")
    for name in positive:
        if not getattr(obj, name) > 0:
            raise ActuatorError(f"actuator.{name}: must be > 0, got {getattr(obj, name):g}")
    for name in nonneg:
        if not getattr(obj, name) >= 0:
            raise ActuatorError(f"actuator.{name}: must be >= 0, got {getattr(obj, name):g}")


@dataclass(frozen=True)
class IdealActuator:
    """The commanded force is applied."""

    kind = "ideal"
    n_states = 0
    state_names = ()
    input_unit = "N"
    input_name = "f{i}_N"  # the commanded leg force, N (python-control's input names)

    def vector(self) -> np.ndarray:
        return np.zeros(1)

    def stiffest_mode(self, params) -> float:
        return 0.0


@dataclass(frozen=True)
class HydraulicActuator:
    """Servo-valve + double-acting cylinder (see the module docstring); SI units."""

    supply_pressure: float = 21e6
    return_pressure: float = 0.0
    bore: float = 0.036
    rod: float = 0.025
    closed_length: float = 0.7
    stroke: float = 1.2
    dead_volume: float = 1e-4
    bulk_modulus: float = 1.4e9
    valve_flow_gain: float = (40e-3 / 60.0) / math.sqrt(35e5)
    valve_bandwidth_hz: float = 100.0
    valve_damping: float = 0.7
    leakage: float = 2e-13
    viscous_friction: float = 1500.0
    coulomb_friction: float = 150.0
    friction_velocity: float = 0.01
    delta_p: float = 2e5

    kind = "hydraulic"
    n_states = 4
    state_names = ("xv", "vv", "pa", "pb")
    input_unit = "valve command, -1..1"
    input_name = "xv{i}_cmd"  # the spool position command, -1..1 (dimensionless)

    def __post_init__(self) -> None:
        _check(self, positive=("supply_pressure", "bore", "rod", "closed_length", "stroke", "dead_volume",
                               "bulk_modulus", "valve_flow_gain", "valve_bandwidth_hz", "valve_damping",
                               "friction_velocity", "delta_p"),
               nonneg=("return_pressure", "leakage", "viscous_friction", "coulomb_friction"))
        if not self.rod < self.bore:
            raise ActuatorError(f"actuator.rod: the rod ({self.rod:g} m) must be thinner than the bore "
                                f"({self.bore:g} m)")
        if not self.return_pressure < self.supply_pressure:
            raise ActuatorError(f"actuator.return_pressure: must be below actuator.supply_pressure "
                                f"({self.supply_pressure:g} Pa), got {self.return_pressure:g}")

    @property
    def area_a(self) -> float:
        """Piston area (extending side), m^2."""
        return math.pi * self.bore**2 / 4

    @property
    def area_b(self) -> float:
        """Annulus area (retracting side), m^2."""
        return math.pi * (self.bore**2 - self.rod**2) / 4

    def volumes(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chamber volumes at leg length ``q``."""
        s = np.asarray(q) - self.closed_length
        return self.dead_volume + self.area_a * s, self.dead_volume + self.area_b * (self.stroke - s)

    def oil_spring_frequency(self, q: float, mass: float) -> float:
        """``w_h = sqrt(beta (A_a^2 / V_a + A_b^2 / V_b) / m)`` (rad/s): the blocked cylinder's
        natural frequency with a mass ``m`` (Merritt 1967, eq. 6-53 for unequal areas)."""
        va, vb = self.volumes(q)
        return math.sqrt(self.bulk_modulus * (self.area_a**2 / va + self.area_b**2 / vb) / mass)

    def vector(self) -> np.ndarray:
        """The flat parameter vector of the compiled model (see :mod:`motionbase.control.plant`)."""
        return np.array([self.supply_pressure, self.return_pressure, self.area_a, self.area_b,
                         self.closed_length, self.stroke, self.dead_volume, self.bulk_modulus,
                         self.valve_flow_gain, 2 * math.pi * self.valve_bandwidth_hz, self.valve_damping,
                         self.leakage, self.viscous_friction, self.coulomb_friction, self.friction_velocity,
                         self.delta_p])

    def stiffest_mode(self, params) -> float:
        """The servo-valve's fastest mode (rad/s); the chamber pressures' own mode depends on the
        volumes and is added by the plant at each step (:func:`motionbase.control.plant._stiffness`)."""
        return 2 * math.pi * self.valve_bandwidth_hz * (1 + self.valve_damping)


@dataclass(frozen=True)
class ElectricActuator:
    """Servo motor on a ball screw (see the module docstring); SI units."""

    lead: float = 0.02
    efficiency: float = 0.9
    torque_max: float = 55.0
    rotor_inertia: float = 1.2e-3
    current_loop_time: float = 1e-3
    viscous_friction: float = 200.0
    coulomb_friction: float = 100.0
    friction_velocity: float = 0.01
    speed_max: float = math.inf

    kind = "electric"
    n_states = 1
    state_names = ("tau",)
    input_unit = "N m"
    input_name = "tau{i}_Nm"  # the commanded motor torque, N m

    def __post_init__(self) -> None:
        _check(self, positive=("lead", "efficiency", "torque_max", "current_loop_time", "friction_velocity",
                               "speed_max"),
               nonneg=("rotor_inertia", "viscous_friction", "coulomb_friction"), may_be_inf=("speed_max",))
        if not self.efficiency <= 1:
            raise ActuatorError(f"actuator.efficiency: must be at most 1, got {self.efficiency:g}")

    @property
    def force_per_torque(self) -> float:
        """``eta 2 pi / lead`` (N per N m)."""
        return self.efficiency * 2 * math.pi / self.lead

    @property
    def reflected_mass(self) -> float:
        """``J_r (2 pi / lead)^2`` (kg): the rotor's inertia seen along the leg."""
        return self.rotor_inertia * (2 * math.pi / self.lead) ** 2

    @property
    def motor_speed_per_rate(self) -> float:
        """``2 pi / lead``: the motor's speed (rad/s) per unit of the actuator's rate (m/s of a leg; rad/s of
        a crank through a gearbox, where it is the gear ratio)."""
        return 2 * math.pi / self.lead

    def torque_cap(self, motor_speed: float) -> float:
        """The most torque the motor gives in its direction of turning at ``motor_speed`` (rad/s)
        (:func:`motor_torque_cap`); against its turning it gives ``torque_max``."""
        return float(motor_torque_cap(self.torque_max, self.speed_max, motor_speed))

    def vector(self) -> np.ndarray:
        return np.array([self.force_per_torque, self.reflected_mass, self.torque_max, self.current_loop_time,
                         self.viscous_friction, self.coulomb_friction, self.friction_velocity,
                         self.speed_max, self.motor_speed_per_rate])

    def stiffest_mode(self, params) -> float:
        return 1.0 / self.current_loop_time


_CLASSES = {"ideal": IdealActuator, "hydraulic": HydraulicActuator, "electric": ElectricActuator}


#: what a geared motor turning a crank must give (``gear_ratio``): the keys and their units at the crank
_GEARED_KEYS = {"torque_max": "N m at the motor", "rotor_inertia": "kg m^2 at the motor",
                "viscous_friction": "N m s/rad at the crank", "coulomb_friction": "N m at the crank"}


def actuator_from_table(table: Mapping, kind: str | None = None, turning: bool | None = None):
    """The actuator of a parameter file's ``[actuator]`` table (``model`` = kind, the rest its
    parameters); ``kind`` overrides ``model`` (a table naming another model is that model's: ``kind`` then
    takes its defaults, so ``track --actuator ideal`` runs a file that describes its geared motor). An
    electric motor turning a crank through a gearbox gives ``gear_ratio`` (motor turns per crank turn)
    instead of ``lead``: the crank's angle per motor turn is
    then ``lead = 2 pi / gear_ratio`` rad, and ``force_per_torque = eta * gear_ratio`` (N m at the crank
    per N m of the motor), ``reflected_mass = J_r gear_ratio^2`` (kg m^2 at the crank).

    ``turning``: whether the machine's actuator coordinate is an angle (a crank's; its actuator part's
    ``COORDINATE_UNIT`` is ``rad``) or a length (``False``); ``None`` checks neither. On a turning
    machine an electric actuator needs its gearbox (``gear_ratio``; a ball screw's lead and defaults,
    read at a crank, would be wrong by orders of magnitude) and a hydraulic cylinder has nothing to
    push; on a linear one a gearbox has no place (a ball screw gives ``lead``)."""
    table = dict(table)
    named = table.pop("model", None)
    if kind is not None and named is not None and kind != named:
        table = {}   # the table's parameters are its own model's: ``kind`` takes its own defaults
    name = kind if kind is not None else (named if named is not None else "ideal")
    if turning and name == "hydraulic":
        raise ActuatorError("actuator.model: this machine's actuators turn cranks (their coordinate is an "
                            "angle): a hydraulic cylinder cannot drive them; use electric (a motor with a "
                            "gearbox, gear_ratio) or ideal")
    if turning and name == "electric" and "gear_ratio" not in table:
        raise ActuatorError("actuator.gear_ratio: this machine's actuators turn cranks: an electric motor "
                            "turns one through a gearbox; give [actuator] gear_ratio, " + ", ".join(
                                f"{k} ({u})" for k, u in _GEARED_KEYS.items()))
    if turning is False and "gear_ratio" in table:
        raise ActuatorError("actuator.gear_ratio: this machine's legs change length (no crank to turn): "
                            "an electric motor drives one through a ball screw; give lead (m per turn)")
    if "gear_ratio" in table:
        ratio = table.pop("gear_ratio")
        if name != "electric":
            raise ActuatorError(f"actuator.gear_ratio: only an electric actuator has a gearbox, not {name!r}")
        if "lead" in table:
            raise ActuatorError("actuator.gear_ratio: give gear_ratio (a crank's gearbox) or lead (a ball "
                                "screw), not both")
        if not (isinstance(ratio, (int, float)) and math.isfinite(ratio) and ratio > 0):
            raise ActuatorError(f"actuator.gear_ratio: must be a number > 0, got {ratio!r}")
        # the defaults are a ball screw's (its friction in N and N s/m, a 55 N m motor): on a crank's
        # gearbox they would be N m of friction and thousands of N m of torque: a geared drive gives its own
        missing = [k for k in _GEARED_KEYS if k not in table]
        if missing:
            raise ActuatorError(f"actuator.gear_ratio: a geared motor has no default {', '.join(missing)} "
                                "(the defaults are a ball screw's): give " + ", ".join(
                                    f"{k} ({_GEARED_KEYS[k]})" for k in missing))
        table["lead"] = 2.0 * math.pi / float(ratio)
    if name not in _CLASSES:
        raise ActuatorError(f"actuator.model: must be one of {', '.join(ACTUATORS)}, got {name!r}")
    cls = _CLASSES[name]
    known = {f.name for f in fields(cls)}
    for key in table:
        if key not in known:
            raise ActuatorError(f"actuator.{key}: unknown key for the {name} actuator "
                                f"(known: {', '.join(sorted(known)) or 'none'})")
    return cls(**table)


def make_actuator(params, kind: str | None = None, turning: bool | None = None):
    """The actuator described by ``params.actuator`` (kind from ``kind`` or its ``model``; ``turning``
    as :func:`actuator_from_table`'s)."""
    return actuator_from_table(params.actuator, kind, turning)
