"""Parameters of the rotary hexapod (6-RSS): the spec's keys (``docs/model.md``, *The rotary hexapod*).

Tables ``[geometry]`` (``base_radius`` ``r_b`` of the crank pivots, ``platform_radius`` ``r_p``,
``base_half_angle_deg`` ``g_b``, ``platform_half_angle_deg`` ``g_p``, ``crank_length`` ``a``,
``rod_length`` ``s``, ``heave_range``, ``neutral`` (six values), and the library's ``singular_cond``),
``[platform]`` (``mass``, ``com``, ``inertia``: the other machines' keys, rotary6 defaults 150 kg, ``[0, 0,
0.3]`` m, ``diag(20, 20, 25)`` kg m^2), ``[cranks]`` (``mass``, ``com``, ``inertia`` about the pivot axis,
``rod_mass``, and the optional limits ``angle_range``, ``torque_range``, ``speed_max``,
``transmission_max_deg``), ``[motion]`` (six values each) and ``[cockpit]``; a top-level ``gravity``.
Any other table or key is refused by name (:class:`~motionbase.params.ParameterError`).

The platform's inertia, gravity, the pilot's head, ``singular_cond`` and the ``[motion]`` limits live in
``shared`` (a :class:`~motionbase.params.Parameters`, whose triangle geometry and leg keys are unused),
so that what the machines share (the cockpit's cues, the motion limits) reads them as for the others.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...params import ParameterError, Parameters, check_motion_dofs
from ..stewart6.params import DOF_NAMES, DOF_UNITS

__all__ = ["RotaryParameters", "load_rotary", "DOF_NAMES", "DOF_UNITS", "default_shared", "TABLES"]

#: the tables a rotary6 file may have (``docs/model.md``)
TABLES = ("geometry", "platform", "cranks", "motion", "cockpit", "actuator")

_GEOMETRY = ("base_radius", "platform_radius", "base_half_angle_deg", "platform_half_angle_deg",
             "crank_length", "rod_length")
#: ``[cranks]`` key -> field
_CRANKS = {"mass": "crank_mass", "com": "crank_com", "inertia": "crank_inertia", "rod_mass": "rod_mass",
           "angle_range": "angle_range", "torque_range": "torque_range", "speed_max": "speed_max",
           "transmission_max_deg": "transmission_max_deg"}
_KEY = {**{k: f"geometry.{k}" for k in _GEOMETRY}, "heave_range": "geometry.heave_range",
        "neutral": "geometry.neutral", **{f: f"cranks.{k}" for k, f in _CRANKS.items()}}

#: the platform's rotary6 defaults (a seat and a person, ``docs/model.md``)
PLATFORM_MASS = 150.0
PLATFORM_COM = (0.0, 0.0, 0.3)
PLATFORM_INERTIA = ((20.0, 0.0, 0.0), (0.0, 20.0, 0.0), (0.0, 0.0, 25.0))


def default_shared() -> Parameters:
    """The shared keys with the rotary6 platform defaults."""
    return Parameters(platform_mass=PLATFORM_MASS, platform_com=PLATFORM_COM,
                      platform_inertia=PLATFORM_INERTIA)


def _number(name: str, v: Any) -> float:
    number = isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
    if not number or not math.isfinite(v):
        raise ParameterError(f"{_KEY[name]}: expected a finite number, got {v!r}")
    return float(v)


def _pair(name: str, v: Any, what: str) -> tuple[float, float]:
    try:
        vals = [float(a) for a in v if not isinstance(a, bool)]
        if len(vals) != len(list(v)):
            raise TypeError
    except (TypeError, ValueError):
        raise ParameterError(f"{_KEY[name]}: expected two numbers ({what}), got {v!r}") from None
    if len(vals) != 2 or not all(math.isfinite(a) for a in vals):
        raise ParameterError(f"{_KEY[name]}: expected two finite numbers ({what}), got {list(v)!r}")
    return vals[0], vals[1]


@dataclasses.dataclass(frozen=True, eq=False)
class RotaryParameters:
    """A rotary hexapod (SI units, angles of the limits as named): the spec's geometry, the cranks' and
    rods' inertia and the optional limits (``None``: not given, not checked); ``shared`` holds the
    platform's inertial keys, gravity, the head, ``singular_cond`` and the ``[motion]`` limits."""

    base_radius: float = 0.6
    platform_radius: float = 0.45
    base_half_angle_deg: float = 12.0
    platform_half_angle_deg: float = 8.0
    crank_length: float = 0.15
    rod_length: float = 0.55
    heave_range: tuple[float, float] = (0.41, 0.53)
    neutral: tuple[float, ...] | None = None
    crank_mass: float = 2.0
    crank_com: float = 0.075
    crank_inertia: float = 0.02
    rod_mass: float = 0.8
    angle_range: tuple[float, float] | None = None
    torque_range: tuple[float, float] | None = None
    speed_max: float | None = None
    transmission_max_deg: float | None = None
    shared: Parameters = dataclasses.field(default_factory=default_shared)

    def __post_init__(self) -> None:
        for name in _GEOMETRY:
            object.__setattr__(self, name, _number(name, getattr(self, name)))
            if not getattr(self, name) >= 0:
                raise ParameterError(f"{_KEY[name]}: must be >= 0, got {getattr(self, name):g}")
        for name in ("base_radius", "platform_radius", "crank_length", "rod_length"):
            if not getattr(self, name) > 0:
                raise ParameterError(f"{_KEY[name]}: must be > 0 (a length), got {getattr(self, name):g}")
        for name in ("base_half_angle_deg", "platform_half_angle_deg"):
            if not getattr(self, name) < 60:
                raise ParameterError(f"{_KEY[name]}: must be in [0, 60) deg, got {getattr(self, name):g}")
        h = _pair("heave_range", self.heave_range, "low, high")
        if not 0 < h[0] < h[1]:
            raise ParameterError(f"geometry.heave_range: two heights 0 < low < high, got {list(h)}")
        object.__setattr__(self, "heave_range", h)
        if self.neutral is not None:
            try:
                n = tuple(float(v) for v in self.neutral)
            except (TypeError, ValueError):
                n = ()
            if len(n) != 6 or not all(math.isfinite(v) for v in n):
                raise ParameterError(f"geometry.neutral: six finite values ({', '.join(DOF_NAMES)}), "
                                     f"got {self.neutral!r}")
            if not h[0] <= n[2] <= h[1]:
                raise ParameterError(f"geometry.neutral: heave {n[2]:g} m is outside geometry.heave_range "
                                     f"[{h[0]:g}, {h[1]:g}] m")
            if not (abs(n[3]) < math.pi / 2 and abs(n[4]) < math.pi / 2):
                raise ParameterError(f"geometry.neutral: roll and pitch must be within (-pi/2, pi/2) rad, "
                                     "got "
                                     f"{n[3]:g}, {n[4]:g}")
            object.__setattr__(self, "neutral", n)
        for name in ("crank_mass", "crank_com", "crank_inertia", "rod_mass"):
            object.__setattr__(self, name, _number(name, getattr(self, name)))
        for name in ("crank_mass", "crank_inertia", "rod_mass"):
            if getattr(self, name) < 0:
                raise ParameterError(f"{_KEY[name]}: must be >= 0, got {getattr(self, name):g}")
        least = self.crank_mass * self.crank_com ** 2
        if self.crank_inertia < least * (1 - 1e-12):
            raise ParameterError(f"cranks.inertia: {self.crank_inertia:g} kg m^2 about the pivot is less "
                                 f"than cranks.mass * cranks.com^2 = {least:g} kg m^2 (a body's moment about "
                                 "an axis "
                                 "is at least its mass times the square of its centre's distance)")
        if self.angle_range is not None:
            lo, hi = _pair("angle_range", self.angle_range, "theta_min, theta_max in rad")
            if not -math.pi <= lo < hi <= math.pi:
                raise ParameterError(f"cranks.angle_range: needs -pi <= minimum < maximum <= pi rad, got "
                                     f"[{lo:g}, {hi:g}]")
            object.__setattr__(self, "angle_range", (lo, hi))
        if self.torque_range is not None:
            lo, hi = _pair("torque_range", self.torque_range, "tau_min, tau_max in N m")
            if not lo < hi:
                raise ParameterError(f"cranks.torque_range: needs minimum < maximum, got [{lo:g}, {hi:g}]")
            object.__setattr__(self, "torque_range", (lo, hi))
        if self.speed_max is not None:
            v = _number("speed_max", self.speed_max)
            if not v > 0:
                raise ParameterError(f"cranks.speed_max: must be > 0 rad/s, got {v:g}")
            object.__setattr__(self, "speed_max", v)
        if self.transmission_max_deg is not None:
            v = _number("transmission_max_deg", self.transmission_max_deg)
            if not 0 < v < 90:
                raise ParameterError(f"cranks.transmission_max_deg: must be between 0 and 90 degrees "
                                     f"(exclusive; 90 is the crank-rod alignment), got {v:g}")
            object.__setattr__(self, "transmission_max_deg", v)
        if not isinstance(self.shared, Parameters):
            raise ParameterError(f"shared: expected motionbase.params.Parameters, got "
                                 f"{type(self.shared).__name__}")
        check_motion_dofs(self.shared, DOF_NAMES)
        self._check_assembly()

    def _check_assembly(self) -> None:
        """Every leg assembles at the neutral pose (``docs/model.md``: ``|L| <= sqrt(M^2 + N^2)``)."""
        from ..stewart6.kinematics import rotation

        x = self.neutral_pose
        a, s = self.crank_length, self.rod_length
        d = x[:3] + self.platform_points @ rotation(*x[3:]).T - self.base_points   # A_i - b_i (6, 3)
        M = np.einsum("ia,ia->i", d, self.crank_directions)
        L = (np.einsum("ia,ia->i", d, d) + a * a - s * s) / (2 * a)
        bad = np.flatnonzero(~(np.abs(L) <= np.hypot(M, d[:, 2])))
        if bad.size:
            i = int(bad[0])
            key = "geometry.neutral" if self.neutral is not None else "geometry.rod_length"
            raise ParameterError(
                f"{key}: leg {i + 1} does not assemble at the neutral pose {np.round(x, 6).tolist()} "
                f"(assembly leg {i + 1}: a rod of {self.rod_length:g} m on a crank of "
                f"{self.crank_length:g} m cannot join the pivot to its platform point "
                f"{float(np.linalg.norm(d[i])):.4g} m away)")

    # ----- derived ------------------------------------------------------------
    @property
    def gravity(self) -> float:
        return self.shared.gravity

    @property
    def gravity_vector(self) -> np.ndarray:
        return self.shared.gravity_vector

    @property
    def neutral_pose(self) -> np.ndarray:
        if self.neutral is not None:
            return np.array(self.neutral)
        return np.array([0.0, 0.0, 0.5 * sum(self.heave_range), 0.0, 0.0, 0.0])

    @property
    def characteristic_length(self) -> float:
        """``L = platform_radius``: the homogeneous Jacobian's length for the angle columns."""
        return self.platform_radius

    @property
    def base_angles(self) -> np.ndarray:
        """``beta_i`` (6,) rad: ``(-g_b, g_b, 120 - g_b, 120 + g_b, 240 - g_b, 240 + g_b)`` deg."""
        g = self.base_half_angle_deg
        return np.radians([-g, g, 120 - g, 120 + g, 240 - g, 240 + g])

    @property
    def base_points(self) -> np.ndarray:
        """The crank pivots ``b_i`` (6, 3) on the base plane: ``r_b [cos beta_i, sin beta_i, 0]``."""
        ang = self.base_angles
        return self.base_radius * np.stack([np.cos(ang), np.sin(ang), np.zeros(6)], 1)

    @property
    def platform_points(self) -> np.ndarray:
        """``Mp_i`` (6, 3) in the platform frame: ``r_p [cos pi_i, sin pi_i, 0]``,
        ``pi = (-60 + g_p, 60 - g_p, 60 + g_p, 180 - g_p, 180 + g_p, 300 - g_p)`` deg."""
        g = self.platform_half_angle_deg
        ang = np.radians([-60 + g, 60 - g, 60 + g, 180 - g, 180 + g, 300 - g])
        return self.platform_radius * np.stack([np.cos(ang), np.sin(ang), np.zeros(6)], 1)

    @property
    def crank_angles(self) -> np.ndarray:
        """``gamma_i`` (6,) rad: ``beta_i - 90 deg`` for legs 1, 3, 5, ``beta_i + 90 deg`` for legs 2, 4, 6
        (the two cranks of a pair point away from each other)."""
        return self.base_angles + np.radians([-90.0, 90.0, -90.0, 90.0, -90.0, 90.0])

    @property
    def crank_directions(self) -> np.ndarray:
        """``u_i`` (6, 3): the arm's direction at ``theta_i = 0``."""
        g = self.crank_angles
        return np.stack([np.cos(g), np.sin(g), np.zeros(6)], 1)

    @property
    def crank_axes(self) -> np.ndarray:
        """``k_i = u_i x e_z`` (6, 3): a positive turn about it raises the tip."""
        return np.cross(self.crank_directions, [0.0, 0.0, 1.0])

    @property
    def rod_half_mass(self) -> float:
        return 0.5 * self.rod_mass

    def limits_given(self) -> dict[str, Any]:
        """The optional limits that are set, by key."""
        return {_KEY[f]: (list(v) if isinstance(v, tuple) else v) for f in
                ("angle_range", "torque_range", "speed_max", "transmission_max_deg")
                if (v := getattr(self, f)) is not None}

    def replace(self, **changes: Any) -> RotaryParameters:
        """A copy with some fields changed (validated like any new value)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The parameters in the file's nested layout (``machine = "rotary6"``; what :func:`load_rotary`
        reads back)."""
        data = self.shared.to_dict()
        geometry: dict[str, Any] = {k: float(getattr(self, k)) for k in _GEOMETRY}
        geometry["heave_range"] = list(self.heave_range)
        if self.neutral is not None:
            geometry["neutral"] = list(self.neutral)
        geometry["singular_cond"] = float(self.shared.singular_cond)
        cranks: dict[str, Any] = {}
        for key, f in _CRANKS.items():
            v = getattr(self, f)
            if v is not None:
                cranks[key] = list(v) if isinstance(v, tuple) else float(v)
        out: dict[str, Any] = {"machine": "rotary6", "gravity": float(self.shared.gravity),
                               "geometry": geometry,
                               "platform": data["platform"], "cranks": cranks, "cockpit": data["cockpit"]}
        if "motion" in data:
            out["motion"] = data["motion"]
        if "actuator" in data:
            out["actuator"] = data["actuator"]
        return out

    def to_toml(self, header: str = "") -> str:
        """The complete parameter file (:meth:`to_dict`), ``header`` lines first as TOML comments."""
        from ...params import dict_to_toml

        return dict_to_toml(self.to_dict(), header)


def rotary_from_dict(data: Mapping[str, Any]) -> RotaryParameters:
    """Parameters from the file's nested layout (every key optional; unknown tables and keys refused)."""
    from ...params import params_from_dict

    data = dict(data)
    machine = data.pop("machine", "rotary6")
    if machine != "rotary6":
        raise ParameterError(f'machine: this file is not a "rotary6" one (machine = {machine!r})')
    shared: dict[str, Any] = {}
    fields: dict[str, Any] = {}
    for key, value in data.items():
        if key == "gravity":
            shared["gravity"] = value
        elif key not in TABLES:
            kind = "table" if isinstance(value, Mapping) else "key"
            raise ParameterError(f"{key}: unknown {kind} for a rotary6 machine (tables: {', '.join(TABLES)}; "
                                 "top-level keys: machine, gravity)")
        elif not isinstance(value, Mapping):
            raise ParameterError(f"{key}: must be a table")
        elif key == "geometry":
            for k, v in value.items():
                if k in _GEOMETRY or k in ("heave_range", "neutral"):
                    fields[k] = v
                elif k == "singular_cond":
                    shared.setdefault("geometry", {})["singular_cond"] = v
                else:
                    raise ParameterError(f"geometry.{k}: unknown key for a rotary6 machine")
        elif key == "cranks":
            for k, v in value.items():
                if k not in _CRANKS:
                    raise ParameterError(f"cranks.{k}: unknown key (known: {', '.join(_CRANKS)})")
                if isinstance(v, Mapping):
                    raise ParameterError(f"cranks.{k}: expected a value, got a table")
                fields[_CRANKS[k]] = v
        else:    # platform, motion, cockpit, actuator: the shared schema's keys (actuator: control's table)
            shared[key] = value
    for k in ("heave_range", "angle_range", "torque_range", "neutral"):
        if k in fields and not isinstance(fields[k], (list, tuple)):
            raise ParameterError(f"{_KEY[k]}: expected a list of numbers, got {fields[k]!r}")
        if k in fields:
            fields[k] = tuple(fields[k])
    p = params_from_dict(shared, base=default_shared(), dof_names=DOF_NAMES)
    return RotaryParameters(**fields, shared=p)


def load_rotary(path: str | Path) -> RotaryParameters:
    """A ``machine = "rotary6"`` parameter file (every key optional; unknown tables and keys refused);
    every error a :class:`~motionbase.params.ParameterError` naming the file and the key."""
    from ...tables import read_toml

    try:
        data = dict(read_toml(Path(path), "parameter file"))
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    try:
        return rotary_from_dict(data)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None
