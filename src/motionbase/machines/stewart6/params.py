"""Parameters of the Stewart platform: the spec's keys (``docs/model.md``, *The Stewart platform*).

Geometry: ``geometry.base_radius`` ``r_b``, ``platform_radius`` ``r_p``, ``base_half_angle_deg``
``g_b``, ``platform_half_angle_deg`` ``g_p``, ``heave_range`` (z of ``M``), ``neutral`` (6 values,
default ``[0, 0, mid heave, 0, 0, 0]``); platform and legs' inertial keys and every optional limit
as for the paper's machine (:class:`motionbase.params.Parameters`), per leg.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from ...params import ParameterError, Parameters, check_motion_dofs

__all__ = ["StewartParameters", "load_stewart", "DOF_NAMES", "DOF_UNITS"]

#: pose order of ``docs/model.md``
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
DOF_UNITS = ("m", "m", "m", "rad", "rad", "rad")

_GEOMETRY = ("base_radius", "platform_radius", "base_half_angle_deg", "platform_half_angle_deg")


@dataclasses.dataclass(frozen=True, eq=False)
class StewartParameters:
    """A Stewart platform: the spec's geometry and the inertial keys and limits of ``shared``
    (a :class:`~motionbase.params.Parameters`, whose triangle geometry is unused)."""

    base_radius: float = 1.2
    platform_radius: float = 0.8
    base_half_angle_deg: float = 10.0
    platform_half_angle_deg: float = 15.0
    heave_range: tuple[float, float] = (1.0, 1.5)
    neutral: tuple[float, ...] | None = None
    shared: Parameters = dataclasses.field(default_factory=Parameters)

    def __post_init__(self) -> None:
        for name in _GEOMETRY:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"geometry.{name}: expected a finite number, got {v!r}")
        if not (self.base_radius > 0 and self.platform_radius > 0):
            raise ParameterError("geometry.base_radius and platform_radius: must be > 0")
        for name in ("base_half_angle_deg", "platform_half_angle_deg"):
            if not 0 <= getattr(self, name) < 60:
                raise ParameterError(f"geometry.{name}: must be in [0, 60) deg, got {getattr(self, name):g}")
        h = tuple(float(v) for v in self.heave_range)
        if len(h) != 2 or not (0 < h[0] < h[1]):
            raise ParameterError(f"geometry.heave_range: two heights 0 < low < high, "
                                 f"got {list(self.heave_range)}")
        object.__setattr__(self, "heave_range", h)
        if self.neutral is not None:
            n = tuple(float(v) for v in self.neutral)
            if len(n) != 6 or not all(math.isfinite(v) for v in n):
                raise ParameterError(f"geometry.neutral: six finite values ({', '.join(DOF_NAMES)}), "
                                     f"got {list(self.neutral)}")
            object.__setattr__(self, "neutral", n)
        check_motion_dofs(self.shared, DOF_NAMES)

    # ----- derived ------------------------------------------------------------
    @property
    def gravity(self) -> float:
        return self.shared.gravity

    @property
    def neutral_pose(self) -> np.ndarray:
        if self.neutral is not None:
            return np.array(self.neutral)
        return np.array([0.0, 0.0, 0.5 * sum(self.heave_range), 0.0, 0.0, 0.0])

    @property
    def base_points(self) -> np.ndarray:
        """``b_i`` (6, 3) in ``X0Y0Z0``: ``r_b [cos beta_i, sin beta_i, 0]``,
        ``beta = (-g_b, g_b, 120 - g_b, 120 + g_b, 240 - g_b, 240 + g_b)`` deg."""
        g = self.base_half_angle_deg
        ang = np.radians([-g, g, 120 - g, 120 + g, 240 - g, 240 + g])
        return self.base_radius * np.stack([np.cos(ang), np.sin(ang), np.zeros(6)], 1)

    @property
    def platform_points(self) -> np.ndarray:
        """``Mp_i`` (6, 3) in the platform frame: ``r_p [cos pi_i, sin pi_i, 0]``,
        ``pi = (-60 + g_p, 60 - g_p, 60 + g_p, 180 - g_p, 180 + g_p, 300 - g_p)`` deg."""
        g = self.platform_half_angle_deg
        ang = np.radians([-60 + g, 60 - g, 60 + g, 180 - g, 180 + g, 300 - g])
        return self.platform_radius * np.stack([np.cos(ang), np.sin(ang), np.zeros(6)], 1)


    def to_dict(self) -> dict[str, Any]:
        """The parameters in the file's nested layout (``machine = "stewart6"``; what
        :func:`load_stewart` reads back)."""
        data = self.shared.to_dict()
        geometry = {k: v for k, v in data.get("geometry", {}).items()
                    if k not in ("base_side", "platform_side", "heave_range", "neutral")}
        geometry.update({k: float(getattr(self, k)) for k in _GEOMETRY})
        geometry["heave_range"] = list(self.heave_range)
        if self.neutral is not None:
            geometry["neutral"] = list(self.neutral)
        rest = {k: v for k, v in data.items() if k != "geometry"}
        return {"machine": "stewart6", **rest, "geometry": geometry}


    def to_toml(self, header: str = "") -> str:
        """The complete parameter file (:meth:`to_dict`), ``header`` lines first as TOML comments."""
        from ...params import dict_to_toml

        return dict_to_toml(self.to_dict(), header)


def load_stewart(path: str | Path) -> StewartParameters:
    """A ``machine = "stewart6"`` parameter file (every key optional; unknown keys refused)."""
    from ...params import params_from_dict
    from ...tables import read_toml

    try:
        data = dict(read_toml(Path(path), "parameter file"))
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    try:
        if data.pop("machine", "stewart6") != "stewart6":
            raise ParameterError('machine: this file is not a "stewart6" one')
        data["machine"] = "rph3"   # the shared inertial keys and limits are read by the rph3 schema
        geometry = dict(data.get("geometry", {}))
        geo: dict[str, Any] = {k: geometry.pop(k) for k in list(geometry) if k in _GEOMETRY}
        for k in ("heave_range", "neutral"):
            if k in geometry:
                geo[k] = tuple(geometry.pop(k))
        for k in geometry:
            if k != "singular_cond":
                raise ParameterError(f"geometry.{k}: unknown key for a stewart6 machine")
        rest = dict(data)
        if geometry:
            rest["geometry"] = geometry
        else:
            rest.pop("geometry", None)
        shared = params_from_dict(rest, dof_names=DOF_NAMES)
        return StewartParameters(**geo, shared=shared)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None
