"""Per-source corrections of the decoded cues: a ``[source.PROTOCOL]`` table in the cueing file.

Games differ and change between versions; rig builders invert and scale axes per game (SimTools,
FlyPT Mover and SimHub let them). A table per protocol in the ``--cueing`` TOML says what to change
in that protocol's decoded specific force and rates before the cueing sees them::

    [source.f1]
    invert = ["fy", "r"]          # channels whose sense is reversed
    scale = { fx = 0.8 }          # channels multiplied (after invert)
    gravity = "add"               # "as-decoded" (default), "add" or "remove"

Channels are ``fx, fy, fz`` (the specific force, body axes x forward, y right, z down, m/s^2) and
``p, q, r`` (body rates, rad/s). ``invert`` and ``scale`` act on the force's **motion part**, the
specific force less gravity (``a = f + g_b``), so inverting ``fy`` reverses the car's lateral
acceleration and leaves gravity where it is; gravity in body axes is taken from the protocol's attitude
when its decoder gives one (``fields["attitude"]``), else level (``g_b = (0, 0, G)``). ``gravity =
"add"`` takes the decoded force for the motion alone and adds gravity (a game that sends no gravity
and a decoder that took it for an accelerometer), ``"remove"`` takes gravity out once (a decoder that
added gravity to a force that already held it). ``motionbase
telemetry check`` says which table to write.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .sources.frames import G, gravity_body

__all__ = ["CHANNELS", "CorrectionError", "SourceCorrection", "load_corrections"]

CHANNELS = ("fx", "fy", "fz", "p", "q", "r")
_GRAVITY = ("as-decoded", "add", "remove")


class CorrectionError(ValueError):
    """A ``[source.PROTOCOL]`` table that cannot be used (its key named)."""


@dataclass(frozen=True)
class SourceCorrection:
    """What to change in one protocol's decoded cues (module docstring); the identity by default."""

    invert: tuple[str, ...] = ()
    scale: dict = field(default_factory=dict)
    gravity: str = "as-decoded"

    def __post_init__(self) -> None:
        for ch in self.invert:
            if ch not in CHANNELS:
                raise CorrectionError(f"invert: {ch!r} is not a channel ({', '.join(CHANNELS)})")
        for ch, k in self.scale.items():
            if ch not in CHANNELS:
                raise CorrectionError(f"scale.{ch}: not a channel ({', '.join(CHANNELS)})")
            if not (isinstance(k, int | float) and math.isfinite(k) and k >= 0):
                raise CorrectionError(f"scale.{ch}: must be a number >= 0 (use invert to reverse), got {k!r}")
        if self.gravity not in _GRAVITY:
            raise CorrectionError(f"gravity: must be one of {', '.join(_GRAVITY)}, got {self.gravity!r}")
        gain = [(-1.0 if ch in self.invert else 1.0) * float(self.scale.get(ch, 1.0)) for ch in CHANNELS]
        object.__setattr__(self, "_gain", tuple(gain))

    @property
    def identity(self) -> bool:
        return self.gravity == "as-decoded" and all(g == 1.0 for g in self._gain)

    def describe(self) -> str:
        parts = []
        if self.invert:
            parts.append("invert " + ", ".join(self.invert))
        if self.scale:
            parts.append("scale " + ", ".join(f"{k} x{v:g}" for k, v in self.scale.items()))
        if self.gravity != "as-decoded":
            parts.append(f"gravity {self.gravity}")
        return "; ".join(parts) or "none"

    def apply(self, f, omega, attitude=None):
        """``(f, omega)`` corrected; ``attitude`` ``(phi, theta, ...)`` (rad) when the protocol gives it."""
        if self.identity:
            return f, omega
        gx, gy, gz = gravity_body(attitude[0], attitude[1]) if attitude is not None else (0.0, 0.0, G)
        k = self._gain
        held = {"as-decoded": 1.0, "add": 0.0, "remove": 2.0}[self.gravity]   # gravity the motion part lacks
        ax, ay, az = f[0] + held * gx, f[1] + held * gy, f[2] + held * gz
        return ((k[0] * ax - gx, k[1] * ay - gy, k[2] * az - gz),
                (k[3] * omega[0], k[4] * omega[1], k[5] * omega[2]))

    def to_toml(self, kind: str) -> str:
        """The table that gives this correction, for ``kind``'s section."""
        lines = [f"[source.{kind}]"]
        if self.invert:
            lines.append("invert = [" + ", ".join(f'"{c}"' for c in self.invert) + "]")
        if self.scale:
            lines.append("scale = { " + ", ".join(f"{k} = {v:g}" for k, v in self.scale.items()) + " }")
        if self.gravity != "as-decoded":
            lines.append(f'gravity = "{self.gravity}"')
        return "\n".join(lines)


def load_corrections(path, kinds) -> dict[str, SourceCorrection]:
    """The ``[source.PROTOCOL]`` tables of the cueing file ``path`` (``None``: none), for the protocols
    ``kinds``; an unknown protocol or key raises :class:`CorrectionError` naming it."""
    if path is None:
        return {}
    from ..tables import read_toml

    data = read_toml(path, "cueing file").get("source", {})
    if not isinstance(data, dict):
        raise CorrectionError(f"{path}: source: expected [source.PROTOCOL] tables")
    out = {}
    for kind, table in data.items():
        if kind not in kinds:
            raise CorrectionError(f"{path}: source.{kind}: not a protocol ({', '.join(kinds)})")
        if not isinstance(table, dict):
            raise CorrectionError(f"{path}: source.{kind}: expected a table of keys")
        unknown = set(table) - {"invert", "scale", "gravity"}
        if unknown:
            raise CorrectionError(f"{path}: source.{kind}.{sorted(unknown)[0]}: unknown key "
                                  "(invert, scale, gravity)")
        try:
            invert = table.get("invert", [])
            scale = table.get("scale", {})
            if not isinstance(invert, list) or not isinstance(scale, dict):
                raise CorrectionError("invert is a list of channels, scale a table of channel = number")
            out[kind] = SourceCorrection(tuple(invert), dict(scale), table.get("gravity", "as-decoded"))
        except CorrectionError as exc:
            raise CorrectionError(f"{path}: source.{kind}: {exc}") from None
    return out
