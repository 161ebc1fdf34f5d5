"""Intensity per axis: a gain per input channel and per platform degree of freedom, from the cueing
file's ``[gain]`` table, as rig builders set them per game (SimTools', FlyPT Mover's axis intensity)::

    [gain]                 # each input channel: 1 as sent, 0 off, below 0 inverted (|k| <= 5)
    fy = 0.6               # sway and the lateral tilt at 60 %
    r = 0.0                # no yaw cue
    [gain.platform]        # each platform motion, by the machine's degree of freedom (|k| <= 1)
    yaw = 0.0

The input gains act before the cueing: ``p, q, r`` are multiplied, and the specific force's departure
from level flight, ``f - (0, 0, -g)``, so that ``fz = 0`` leaves gravity and removes the heave cue. The
platform gains scale the cueing's motion about the neutral pose (``x_n + k (x - x_n)``, its rates and
accelerations by ``k``) before the guard, which keeps every limit as for any cueing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["AxisGains", "GainError", "load_gains", "CHANNELS"]

CHANNELS = ("fx", "fy", "fz", "p", "q", "r")
_INPUT_MAX, _PLATFORM_MAX = 5.0, 1.0


class GainError(ValueError):
    """A ``[gain]`` table that cannot be used (its key named)."""


@dataclass(frozen=True)
class AxisGains:
    """``inputs`` (6,) for ``fx, fy, fz, p, q, r``; ``platform`` by degree-of-freedom name."""

    inputs: tuple = (1.0,) * 6
    platform: dict = field(default_factory=dict)

    @property
    def identity(self) -> bool:
        return all(k == 1.0 for k in self.inputs) and all(k == 1.0 for k in self.platform.values())

    def describe(self) -> str:
        parts = [f"{c} x{k:g}" for c, k in zip(CHANNELS, self.inputs, strict=True) if k != 1.0]
        parts += [f"platform {d} x{k:g}" for d, k in self.platform.items() if k != 1.0]
        return ", ".join(parts) or "none"

    def platform_vector(self, dof_names) -> np.ndarray:
        """The platform gains in the order of ``dof_names``; an unknown name raises :class:`GainError`."""
        unknown = [d for d in self.platform if d not in dof_names]
        if unknown:
            raise GainError(f"gain.platform.{unknown[0]}: not a degree of freedom of this machine "
                            f"({', '.join(dof_names)})")
        return np.array([float(self.platform.get(d, 1.0)) for d in dof_names])

    def scale_inputs(self, f: np.ndarray, w: np.ndarray, g: float) -> tuple[np.ndarray, np.ndarray]:
        """``(f, w)`` (3,) or (N, 3) with the input gains (module docstring)."""
        k = np.asarray(self.inputs, float)
        level = np.array([0.0, 0.0, -g])
        return level + k[:3] * (np.asarray(f, float) - level), k[3:] * np.asarray(w, float)

    def scale_flight(self, flight, g: float):
        """A :class:`~motionbase.cueing.flight.Flight` with the input gains applied."""
        if all(k == 1.0 for k in self.inputs):
            return flight
        from dataclasses import replace

        f, w = self.scale_inputs(flight.f, flight.omega, g)
        return replace(flight, f=f, omega=w)


def scale_platform(k: np.ndarray | None, neutral, X, DX, DDX):
    """The motion scaled about ``neutral`` by ``k`` (n,), (N, n) arrays or (n,) samples; ``k`` ``None``:
    unchanged."""
    if k is None:
        return X, DX, DDX
    xn = np.asarray(neutral, float)
    return xn + k * (np.asarray(X) - xn), k * np.asarray(DX), k * np.asarray(DDX)


def load_gains(path) -> AxisGains:
    """The ``[gain]`` table of the cueing file ``path`` (``None``: every gain 1)."""
    if path is None:
        return AxisGains()
    from ..tables import read_toml

    table = read_toml(path, "cueing file").get("gain", {})
    if not isinstance(table, dict):
        raise GainError(f"{path}: gain: expected a [gain] table")
    inputs = [1.0] * 6
    platform = {}
    for key, value in table.items():
        if key == "platform":
            if not isinstance(value, dict):
                raise GainError(f"{path}: gain.platform: expected a table of degree of freedom = gain")
            for dof, k in value.items():
                platform[dof] = _number(path, f"gain.platform.{dof}", k, _PLATFORM_MAX)
            continue
        if key not in CHANNELS:
            raise GainError(f"{path}: gain.{key}: unknown key (the input channels {', '.join(CHANNELS)}, "
                            "and [gain.platform])")
        inputs[CHANNELS.index(key)] = _number(path, f"gain.{key}", value, _INPUT_MAX)
    return AxisGains(tuple(inputs), platform)


def _number(path, key: str, value, limit: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise GainError(f"{path}: {key}: expected a number, got {value!r}")
    if abs(value) > limit:
        raise GainError(f"{path}: {key}: at most {limit:g} in size, got {value:g}")
    return float(value)
