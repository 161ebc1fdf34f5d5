"""Geometric and inertial parameters of the motion base.

One immutable :class:`Parameters` value describes the whole machine. Its defaults
are those of ``shared/spec/model.md`` (the paper's numerical example, section 4,
eq. 44-45, with the project's choices where the paper is silent). Parameters are
loaded from a TOML file in which any key may be left out; every key that is
given is checked and a bad one raises :class:`ParameterError` naming the key.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Parameters", "ParameterError", "load_params", "LEG_ANGLES"]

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

    Frames and conventions follow ``shared/spec/model.md``: base points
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

    def __post_init__(self) -> None:
        for name, shape in _ARRAY_SHAPES.items():
            value = getattr(self, name)
            if value is None and name == "length_range":
                continue
            try:
                object.__setattr__(self, name, _frozen(value, shape))
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"{_KEY_OF[name]}: {exc}") from None
        for name in _SCALARS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ParameterError(f"{_KEY_OF[name]}: expected a number, got {value!r}")
            object.__setattr__(self, name, float(value))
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
            target[leaf] = value.tolist() if isinstance(value, np.ndarray) else value
        return out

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
}
_FIELD_OF = {key: name for name, key in _KEY_OF.items()}
_ARRAY_SHAPES = {
    "heave_range": (2,),
    "platform_com": (3,),
    "platform_inertia": (3, 3),
    "lower_inertia": (3, 3),
    "upper_inertia": (3, 3),
    "length_range": (2,),
}
_SCALARS = ("gravity", "base_side", "platform_side", "platform_mass", "lower_mass",
            "lower_com", "upper_mass", "upper_com")


def _validate(p: Parameters) -> None:
    def fail(name: str, why: str) -> None:
        raise ParameterError(f"{_KEY_OF[name]}: {why}")

    for name in _KEY_OF:
        value = getattr(p, name)
        if value is not None and not np.all(np.isfinite(value)):
            fail(name, "must be finite (got NaN or inf)")
    if p.gravity < 0:
        fail("gravity", f"must be >= 0, got {p.gravity}")
    for name in ("base_side", "platform_side"):
        if getattr(p, name) <= 0:
            fail(name, f"must be > 0, got {getattr(p, name)}")
    if p.platform_side >= p.base_side:
        fail(
            "platform_side",
            f"must be smaller than geometry.base_side ({p.base_side}); got {p.platform_side}"
            " (legs would be vertical or lean outwards, a singular layout)",
        )
    lo, hi = p.heave_range
    if not 0 < lo < hi:
        fail("heave_range", f"needs 0 < minimum < maximum, got [{lo}, {hi}]")
    for name in ("platform_mass", "lower_mass", "upper_mass"):
        if getattr(p, name) < 0:
            fail(name, f"must be >= 0, got {getattr(p, name)}")
    if p.platform_mass <= 0:
        fail("platform_mass", "must be > 0 (the platform carries the motion)")
    for name in ("lower_com", "upper_com"):
        if getattr(p, name) < 0:
            fail(name, f"must be >= 0 (a distance along the leg), got {getattr(p, name)}")
    for name, mass in (("platform_inertia", p.platform_mass), ("lower_inertia", p.lower_mass),
                       ("upper_inertia", p.upper_mass)):
        why = _inertia_problem(getattr(p, name), allow_zero=mass == 0 and name != "platform_inertia")
        if why:
            fail(name, why)
    if p.length_range is not None:
        lo, hi = p.length_range
        if not 0 < lo < hi:
            fail("length_range", f"needs 0 < minimum < maximum, got [{lo}, {hi}]")


def _inertia_problem(inertia: np.ndarray, allow_zero: bool) -> str | None:
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12 * scale):
        return "must be symmetric"
    if allow_zero and not np.any(inertia):
        return None
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] <= 0:
        return f"must be positive definite (eigenvalues {np.round(eig, 6).tolist()})"
    if eig[0] + eig[1] < eig[2] * (1 - 1e-12):
        return (
            "violates the triangle inequality of principal moments "
            f"({eig[0]:.6g} + {eig[1]:.6g} < {eig[2]:.6g})"
        )
    return None


def params_from_dict(data: Mapping[str, Any], base: Parameters | None = None) -> Parameters:
    """Parameters from the nested TOML layout; missing keys keep ``base``'s values."""
    changes: dict[str, Any] = {}

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for key, value in node.items():
            full = f"{prefix}{key}"
            if isinstance(value, Mapping):
                if full not in {"geometry", "platform", "legs"}:
                    raise ParameterError(f"{full}: unknown section")
                walk(value, f"{full}.")
            elif full in _FIELD_OF:
                changes[_FIELD_OF[full]] = value
            elif full in {"geometry", "platform", "legs"}:
                raise ParameterError(f"{full}: must be a table")
            else:
                raise ParameterError(f"{full}: unknown key")

    walk(data, "")
    return dataclasses.replace(base or Parameters(), **changes)


def load_params(path: str | Path | None) -> Parameters:
    """Load parameters from a TOML file (``None`` gives the defaults).

    Raises :class:`ParameterError` for a missing or unreadable file, a TOML syntax
    error, an unknown key, a wrong shape, a non-finite value, a negative mass, an
    inertia that is not symmetric positive definite or violates the triangle
    inequality, or a platform that is not smaller than the base.
    """
    if path is None:
        return Parameters()
    from .tables import read_text

    path = Path(path)
    try:
        text = read_text(path, "parameter file")
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML ({exc})") from None
    try:
        return params_from_dict(data)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None
