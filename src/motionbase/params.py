"""Geometric and inertial parameters of the motion base.

One immutable :class:`Parameters` value describes the whole machine. Its defaults
are those of ``docs/model.md`` (the paper's numerical example, section 4,
eq. 44-45, with the project's choices where the paper is silent). Parameters are
loaded from a TOML file in which any key may be left out; every key that is
given is checked and a bad one raises :class:`ParameterError` naming the key.

Besides geometry and inertia the file may give the optional limits of the spec
(``legs.length_range``, ``legs.force_range``, ``legs.speed_max``, ``legs.diameter``,
``joints.base_cone_deg``, ``joints.platform_cone_deg``; a limit that is not given
is not checked), the neutral pose ``geometry.neutral``, the condition number above
which the task Jacobian counts as singular ``geometry.singular_cond``, the pilot's
head ``cockpit.head`` and an ``[actuator]`` table for :mod:`motionbase.control`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Parameters", "ParameterError", "load_params", "params_from_dict", "dict_to_toml", "LEG_ANGLES",
           "machine_of", "check_motion_dofs"]

#: Angles ``theta_i`` of legs 1, 2, 3 about ``Z0`` (spec: 90, 210, 330 degrees).
LEG_ANGLES = np.deg2rad([90.0, 210.0, 330.0])

_DEFAULT_LINK_INERTIA = ((4.0, 0.0, 0.0), (0.0, 4.0, 0.02), (0.0, 0.02, 4.0))


class ParameterError(ValueError):
    """A parameter value or parameter file is invalid; the message names the key."""


def _frozen(a: Any, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"expected shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


def _vec(default: tuple[float, ...]) -> Any:
    return field(default_factory=lambda: _frozen(default, (len(default),)))


def _mat(default: tuple[tuple[float, ...], ...]) -> Any:
    return field(default_factory=lambda: _frozen(default, (3, 3)))


@dataclass(frozen=True, eq=False)
class Parameters:
    """Every geometric and inertial parameter of the machine (SI units).

    Frames and conventions follow ``docs/model.md``: base points
    ``u_i = (s_b/sqrt 3)[cos theta_i, sin theta_i, 0]``, platform points
    ``Mr_i = (s_p/sqrt 3)[cos theta_i, sin theta_i, 0]`` in the platform frame,
    link centres of mass on the leg axis ``e_i``.
    """

    gravity: float = 9.81
    base_side: float = 2.0
    platform_side: float = 1.0
    heave_range: np.ndarray = _vec((1.0, 1.4))
    platform_mass: float = 500.0
    platform_com: np.ndarray = _vec((0.0, 0.3, 0.4))
    platform_inertia: np.ndarray = _mat(((800.0, 0.0, 0.0), (0.0, 800.0, 0.0), (0.0, 0.0, 800.0)))
    lower_mass: float = 5.0
    lower_com: float = 0.4
    lower_inertia: np.ndarray = _mat(_DEFAULT_LINK_INERTIA)
    upper_mass: float = 5.0
    upper_com: float = 0.4
    upper_inertia: np.ndarray = _mat(_DEFAULT_LINK_INERTIA)
    length_range: np.ndarray | None = None
    # optional limits (spec, "Limits"): None means "not given, not checked"
    force_range: np.ndarray | None = None
    speed_max: float | None = None
    diameter: float | None = None
    base_cone_deg: float | None = None
    platform_cone_deg: float | None = None
    neutral: np.ndarray | None = None
    singular_cond: float = 100.0
    # the cockpit (spec, "The cockpit"): the pilot's head in the platform frame, from M
    head: np.ndarray = _vec((0.0, 0.0, 0.9))
    # actuator models of motionbase.control (``[actuator]``): kept as given, checked there
    actuator: Mapping[str, Any] = field(default_factory=dict)
    # motion limits of the motion computer (spec, "Limits", ``[motion]``): one value per pose
    # coordinate in the machine's DOF order; None: the machine's documented defaults
    acceleration_max: np.ndarray | None = None
    jerk_max: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name, shape in _ARRAY_SHAPES.items():
            value = getattr(self, name)
            if value is None and name in _OPTIONAL:
                continue
            try:
                object.__setattr__(self, name, _frozen(value, shape))
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"{_KEY_OF[name]}: {_plain(exc)}") from None
        for name in _SCALARS:
            value = getattr(self, name)
            if value is None and name in _OPTIONAL:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ParameterError(f"{_KEY_OF[name]}: expected a number, got {_show(value)}")
            object.__setattr__(self, name, float(value))
        object.__setattr__(self, "actuator", _actuator_table(self.actuator))
        for name in _MOTION_FIELDS:
            value = getattr(self, name)
            if value is None:
                continue
            try:
                arr = np.array(value, dtype=float)
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"{_KEY_OF[name]}: {_plain(exc)}") from None
            if arr.ndim != 1 or arr.size == 0:
                raise ParameterError(f"{_KEY_OF[name]}: expected one value per pose coordinate, got "
                                     f"{_show(value)}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        _validate(self)

    # ----- derived values -------------------------------------------------
    @property
    def base_points(self) -> np.ndarray:
        """``u_i`` (3, 3): row ``i`` is the base attachment point ``a_i`` in ``X0Y0Z0``."""
        return _triangle(self.base_side)

    @property
    def platform_points(self) -> np.ndarray:
        """``Mr_i`` (3, 3): row ``i`` is ``A_i`` relative to ``M`` in the platform frame."""
        return _triangle(self.platform_side)

    @property
    def leg_mass(self) -> float:
        """Mass of one leg (lower + upper link)."""
        return self.lower_mass + self.upper_mass

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravity acceleration in ``X0Y0Z0``: ``[0, 0, -g]``."""
        return np.array([0.0, 0.0, -self.gravity])

    def __getstate__(self) -> dict[str, Any]:
        # pickled for worker processes (motionbase tune --jobs): the read-only [actuator] table as a dict
        state = dict(self.__dict__)
        state["actuator"] = dict(self.actuator)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "actuator", _actuator_table(state["actuator"]))

    @property
    def neutral_pose(self) -> np.ndarray:
        """The neutral pose ``(h, phi, psi)``: ``geometry.neutral`` when given, else mid heave, level."""
        if self.neutral is not None:
            return np.array(self.neutral, dtype=float)
        return np.array([0.5 * (self.heave_range[0] + self.heave_range[1]), 0.0, 0.0])

    @property
    def characteristic_length(self) -> float:
        """Length that makes the task Jacobian dimensionally homogeneous: the platform's
        circumradius ``s_p / sqrt 3`` (an angle of 1 rad counts as this many metres)."""
        return self.platform_side / math.sqrt(3.0)

    def limits_given(self) -> dict[str, Any]:
        """The optional limits that are set, by TOML key, as plain numbers and lists."""
        return {_KEY_OF[name]: _plain_value(getattr(self, name)) for name in _LIMIT_FIELDS
                if getattr(self, name) is not None}

    # ----- variants used by the paper's studies ---------------------------
    def replace(self, **changes: Any) -> Parameters:
        """A copy with some fields changed (validated like any new value)."""
        return dataclasses.replace(self, **changes)

    def with_massless_legs(self) -> Parameters:
        """The same machine with leg links of zero mass and inertia (paper, figure 7)."""
        zero = np.zeros((3, 3))
        return self.replace(lower_mass=0.0, upper_mass=0.0, lower_inertia=zero, upper_inertia=zero)

    def with_platform_com(self, com: Any) -> Parameters:
        """The same machine with another platform centre of mass ``r*`` (paper, figure 8)."""
        return self.replace(platform_com=com)

    def to_dict(self) -> dict[str, Any]:
        """The parameters in the TOML schema's nested layout (plain floats and lists)."""
        out: dict[str, Any] = {}
        for name, key in _KEY_OF.items():
            value = getattr(self, name)
            if value is None:
                continue
            section, _, leaf = key.rpartition(".")
            target = out.setdefault(section, {}) if section else out
            target[leaf] = _plain_value(value)
        if self.actuator:
            out["actuator"] = _thaw(self.actuator)
        return out

    def to_toml(self, header: str = "") -> str:
        """The complete parameter file (every key, so that it does not depend on defaults).

        ``load_params`` reads it back to an equal :class:`Parameters`; ``header`` lines are
        written first as TOML comments."""
        return dict_to_toml(self.to_dict(), header)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Parameters):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(repr(self.to_dict()))


def _triangle(side: float) -> np.ndarray:
    radius = side / math.sqrt(3.0)
    return radius * np.stack(
        [np.cos(LEG_ANGLES), np.sin(LEG_ANGLES), np.zeros(3)], axis=1
    )


# TOML key of each field, and the reverse map.
_KEY_OF = {
    "gravity": "gravity",
    "base_side": "geometry.base_side",
    "platform_side": "geometry.platform_side",
    "heave_range": "geometry.heave_range",
    "platform_mass": "platform.mass",
    "platform_com": "platform.com",
    "platform_inertia": "platform.inertia",
    "lower_mass": "legs.lower_mass",
    "lower_com": "legs.lower_com",
    "lower_inertia": "legs.lower_inertia",
    "upper_mass": "legs.upper_mass",
    "upper_com": "legs.upper_com",
    "upper_inertia": "legs.upper_inertia",
    "length_range": "legs.length_range",
    "force_range": "legs.force_range",
    "speed_max": "legs.speed_max",
    "diameter": "legs.diameter",
    "base_cone_deg": "joints.base_cone_deg",
    "platform_cone_deg": "joints.platform_cone_deg",
    "neutral": "geometry.neutral",
    "singular_cond": "geometry.singular_cond",
    "head": "cockpit.head",
    "acceleration_max": "motion.acceleration_max",
    "jerk_max": "motion.jerk_max",
}
_FIELD_OF = {key: name for name, key in _KEY_OF.items()}
#: TOML sections with fixed keys; ``actuator`` is a free table checked by motionbase.control.
SECTIONS = ("geometry", "platform", "legs", "joints", "cockpit", "motion")
_ARRAY_SHAPES = {
    "heave_range": (2,),
    "platform_com": (3,),
    "platform_inertia": (3, 3),
    "lower_inertia": (3, 3),
    "upper_inertia": (3, 3),
    "length_range": (2,),
    "force_range": (2,),
    "neutral": (3,),
    "head": (3,),
}
_SCALARS = ("gravity", "base_side", "platform_side", "platform_mass", "lower_mass",
            "lower_com", "upper_mass", "upper_com", "speed_max", "diameter", "base_cone_deg",
            "platform_cone_deg", "singular_cond")
_OPTIONAL = ("length_range", "force_range", "speed_max", "diameter", "base_cone_deg",
             "platform_cone_deg", "neutral")
#: The motion computer's limits per pose coordinate (``[motion]``; absent: the machine's defaults).
_MOTION_FIELDS = ("acceleration_max", "jerk_max")
#: The optional limits of the spec (a limit that is not given is not checked).
_LIMIT_FIELDS = ("length_range", "force_range", "speed_max", "diameter", "base_cone_deg",
                 "platform_cone_deg")


def _plain_value(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else value


def _show(value: Any) -> str:
    """A value as the user wrote it: plain numbers, never NumPy reprs."""
    if isinstance(value, np.ndarray):
        return str(value.tolist())
    if isinstance(value, np.generic):
        return repr(value.item())
    return repr(value)


def _plain(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _actuator_table(table: Any) -> Mapping[str, Any]:
    """``[actuator]`` as a read-only mapping of numbers, strings and number lists."""
    from types import MappingProxyType

    if not isinstance(table, Mapping):
        raise ParameterError(f"actuator: must be a table, got {_show(table)}")
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, Mapping):
            raise ParameterError(f"actuator.{key}: unknown section")
        if isinstance(value, (list, tuple, np.ndarray)):
            try:
                value = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise ParameterError(f"actuator.{key}: expected numbers, got {_show(value)}") from None
        elif isinstance(value, bool) or not isinstance(value, (int, float, str, np.floating)):
            raise ParameterError(f"actuator.{key}: expected a number or a name, got {_show(value)}")
        out[str(key)] = float(value) if isinstance(value, (int, float, np.floating)) else value
    return MappingProxyType(out)


def _thaw(table: Mapping[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in table.items()}


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value))


def dict_to_toml(data: Mapping[str, Any], header: str = "") -> str:
    """A nested dict of numbers, strings, lists and one level of tables as TOML text."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    tables = {k: v for k, v in data.items() if isinstance(v, Mapping)}
    for key, value in data.items():
        if key not in tables:
            lines.append(f"{key} = {_toml_value(value)}")
    for name, table in tables.items():
        lines += ["", f"[{name}]"]
        lines += [f"{key} = {_toml_value(value)}" for key, value in table.items()]
    return "\n".join(lines) + "\n"


def _validate(p: Parameters) -> None:
    def fail(name: str, why: str) -> None:
        raise ParameterError(f"{_KEY_OF[name]}: {why}")

    for name in _KEY_OF:
        value = getattr(p, name)
        if value is not None and not np.all(np.isfinite(value)):
            fail(name, "must be finite (got NaN or inf)")
    if p.gravity < 0:
        fail("gravity", f"must be >= 0, got {p.gravity:g}")
    for name in ("base_side", "platform_side"):
        if getattr(p, name) <= 0:
            fail(name, f"must be > 0, got {getattr(p, name):g}")
    if p.platform_side >= p.base_side:
        fail(
            "platform_side",
            f"must be smaller than geometry.base_side ({p.base_side:g}); got {p.platform_side:g}"
            " (legs would be vertical or lean outwards, a singular layout)",
        )
    lo, hi = p.heave_range
    if not 0 < lo < hi:
        fail("heave_range", f"needs 0 < minimum < maximum, got [{lo:g}, {hi:g}]")
    for name in ("platform_mass", "lower_mass", "upper_mass"):
        if getattr(p, name) < 0:
            fail(name, f"must be >= 0, got {getattr(p, name):g}")
    if p.platform_mass <= 0:
        fail("platform_mass", "must be > 0 (the platform carries the motion)")
    for name in ("lower_com", "upper_com"):
        if getattr(p, name) < 0:
            fail(name, f"must be >= 0 (a distance along the leg), got {getattr(p, name):g}")
    for name, mass in (("platform_inertia", p.platform_mass), ("lower_inertia", p.lower_mass),
                       ("upper_inertia", p.upper_mass)):
        why = _inertia_problem(getattr(p, name), allow_zero=mass == 0 and name != "platform_inertia")
        if why:
            fail(name, why)
    if p.length_range is not None:
        lo, hi = p.length_range
        if not 0 < lo < hi:
            fail("length_range", f"needs 0 < minimum < maximum, got [{lo:g}, {hi:g}]")
    if p.force_range is not None:
        lo, hi = p.force_range
        if not lo < hi:
            fail("force_range", f"needs minimum (pull) < maximum (push), got [{lo:g}, {hi:g}]")
    for name in ("speed_max", "diameter"):
        value = getattr(p, name)
        if value is not None and not value > 0:
            fail(name, f"must be > 0, got {value:g}")
    for name in ("base_cone_deg", "platform_cone_deg"):
        value = getattr(p, name)
        if value is not None and not 0 < value < 90:
            fail(name, f"must be between 0 and 90 degrees (exclusive), got {value:g}")
    for name in _MOTION_FIELDS:
        value = getattr(p, name)
        if value is not None and not np.all(value > 0):
            fail(name, f"every value must be > 0, got {_show(value)}")
    if not p.singular_cond > 1:
        fail("singular_cond", f"must be > 1 (a condition number), got {p.singular_cond:g}")
    if p.neutral is not None:
        h, phi, psi = p.neutral
        lo, hi = p.heave_range
        if not lo <= h <= hi:
            fail("neutral", f"heave {h:g} m is outside geometry.heave_range [{lo:g}, {hi:g}] m")
        if not (abs(phi) < math.pi / 2 and abs(psi) < math.pi / 2):
            fail("neutral", f"roll and pitch must be within (-pi/2, pi/2) rad, got {phi:g}, {psi:g}")


def _inertia_problem(inertia: np.ndarray, allow_zero: bool) -> str | None:
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12 * scale):
        return "must be symmetric"
    if allow_zero and not np.any(inertia):
        return None
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] <= 0:
        return f"must be positive definite (eigenvalues {', '.join(f'{v:.6g}' for v in eig)})"
    if eig[0] + eig[1] < eig[2] * (1 - 1e-12):
        return (
            "violates the triangle inequality of principal moments "
            f"({eig[0]:.6g} + {eig[1]:.6g} < {eig[2]:.6g})"
        )
    return None


def check_motion_dofs(p: Parameters, dof_names: tuple[str, ...]) -> None:
    """``[motion]`` gives one value per pose coordinate of the machine (``dof_names``, in order)."""
    for name in _MOTION_FIELDS:
        value = getattr(p, name)
        if value is not None and value.size != len(dof_names):
            raise ParameterError(f"{_KEY_OF[name]}: needs {len(dof_names)} values ({', '.join(dof_names)}), "
                                 f"got {value.size}")


def params_from_dict(data: Mapping[str, Any], base: Parameters | None = None,
                     dof_names: tuple[str, ...] = ("h", "phi", "psi")) -> Parameters:
    """Parameters from the nested TOML layout; missing keys keep ``base``'s values; ``[motion]``
    needs one value per name of ``dof_names`` (the machine's pose coordinates)."""
    changes: dict[str, Any] = {}
    data = dict(data)
    machine = data.pop("machine", "rph3")
    if machine != "rph3":   # another machine's file, or an unknown name (the machines' registry lists them)
        raise ParameterError(f'machine = "{machine}": this command runs the paper\'s machine (rph3) only '
                             "(another machine's file goes to kinematics, fk, forces, compare, size, check, "
                             "workspace, urdf, cue, live, track, excite, identify, view, sweep, optimize, "
                             "machines compare)")

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for key, value in node.items():
            full = f"{prefix}{key}"
            if full == "actuator":
                changes["actuator"] = value
            elif isinstance(value, Mapping):
                if full not in SECTIONS:
                    raise ParameterError(f"{full}: unknown section")
                walk(value, f"{full}.")
            elif full in _FIELD_OF:
                changes[_FIELD_OF[full]] = value
            elif full in SECTIONS:
                raise ParameterError(f"{full}: must be a table")
            else:
                raise ParameterError(f"{full}: unknown key")

    walk(data, "")
    p = dataclasses.replace(base or Parameters(), **changes)
    check_motion_dofs(p, dof_names)
    return p


def load_params(path: str | Path | None) -> Parameters:
    """Load parameters from a TOML file (``None`` gives the defaults).

    Raises :class:`ParameterError` for a missing or unreadable file, a TOML syntax
    error, an unknown key, a wrong shape, a non-finite value, a negative mass, an
    inertia that is not symmetric positive definite or violates the triangle
    inequality, or a platform that is not smaller than the base.
    """
    if path is None:
        return Parameters()
    from .tables import read_toml

    path = Path(path)
    try:
        data = read_toml(path, "parameter file")
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    try:
        return params_from_dict(data)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def machine_of(path: str | Path | None) -> str:
    """The ``machine`` a parameter file names (``rph3`` when none, or when the file cannot be read:
    the loader then says why in the user's terms)."""
    if not path:
        return "rph3"
    import tomllib

    try:
        with open(path, "rb") as fh:
            return str(tomllib.load(fh).get("machine", "rph3"))
    except (OSError, tomllib.TOMLDecodeError):
        return "rph3"
