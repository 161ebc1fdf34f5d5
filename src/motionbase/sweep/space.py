"""The design space of a sweep: which parameters vary, over which values, sampled how.

A ``SPACE.toml``::

    [sweep]
    "geometry.base_side" = [1.8, 2.0, 2.2]                 # listed values
    "platform.com[2]" = { min = 0.0, max = 0.6, count = 7 } # evenly spaced, ends included
    "platform.mass" = { min = 300.0, max = 600.0 }         # a range, for sampled spaces

    [sampling]
    method = "grid"      # "grid" (default) | "latin" | "sobol"
    samples = 1024       # latin/sobol: points drawn in the ranges
    seed = 0             # latin/sobol: scrambling seed (reproducible sweeps)

A grid is the Cartesian product of every key's values (``{min, max}`` alone has no values,
so it needs ``count`` in a grid). A sampled space draws ``samples`` points of the ranges
(``scipy.stats.qmc``'s Latin hypercube or scrambled Sobol' sequence) and crosses them with
the listed keys' values. Designs are numbered in that order (listed values slowest, keys
in file order), so a design is found again from its number; :meth:`DesignSpace.values`
gives any slice without materialising a large grid.

The space is validated once, before any work: unknown keys, malformed values, and values
the parameter schema rejects. Every rule of the schema defines a convex set of the
parameters it couples (orderings, positivity, positive definite inertias and their
triangle inequality), so checking every corner of each coupled group of swept keys
through :class:`~motionbase.params.Parameters` proves every design of the box valid; no
design needs a ``Parameters`` afterwards.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..params import ParameterError, Parameters
from .schema import Schema, schema_for

__all__ = ["SpaceError", "Axis", "DesignSpace", "load_space", "space_from_dict", "METHODS"]

METHODS = ("grid", "latin", "sobol")

#: Parameters whose schema rules couple several keys (checked on the corners of the group).
_GROUPS = (
    ("geometry.base_side", "geometry.platform_side"),
    ("geometry.heave_range", "geometry.neutral"),
    ("platform.mass", "platform.inertia"),
    ("legs.lower_mass", "legs.lower_inertia"),
    ("legs.upper_mass", "legs.upper_inertia"),
    ("legs.length_range",),
    ("legs.force_range",),
    ("cranks.mass", "cranks.com", "cranks.inertia"),
    ("cranks.angle_range",),
    ("cranks.torque_range",),
)
#: A corner check of at most this many keys at once (2**12 = 4096 parameter sets).
_MAX_GROUP = 12


class SpaceError(ValueError):
    """A design space is invalid; the message names the key or value."""


@dataclass(frozen=True)
class Axis:
    """One swept key: listed ``values``, or a range ``[low, high]`` to sample."""

    key: str
    values: np.ndarray | None = None
    low: float | None = None
    high: float | None = None

    @property
    def sampled(self) -> bool:
        return self.values is None

    @property
    def bounds(self) -> tuple[float, float]:
        if self.values is None:
            return float(self.low), float(self.high)
        return float(self.values.min()), float(self.values.max())


@dataclass(frozen=True, eq=False)
class DesignSpace:
    """A validated design space over a base parameter set.

    ``keys`` in file order; ``slots`` (K, S) their flat-vector slots (-1 padded; an
    off-diagonal inertia entry sets two); ``size`` designs, numbered as the module says."""

    base: Any
    axes: tuple[Axis, ...]
    method: str = "grid"
    samples: int = 0
    seed: int | None = None
    _unit: np.ndarray | None = field(default=None, repr=False)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.axes)

    @property
    def schema(self) -> Schema:
        """The base machine's design vector and kernel (:mod:`.schema`)."""
        return schema_for(self.base)

    @property
    def listed(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if not a.sampled)

    @property
    def ranged(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if a.sampled)

    @property
    def grid_shape(self) -> tuple[int, ...]:
        return tuple(len(a.values) for a in self.listed)

    @property
    def size(self) -> int:
        if self.method == "search":
            raise SpaceError("a search space (motionbase optimize) has no numbered designs")
        n = math.prod(self.grid_shape)
        return n * (self.samples if self.method != "grid" else 1)

    @property
    def base_flat(self) -> np.ndarray:
        return self.schema.flat_of(self.base)

    @property
    def slots(self) -> np.ndarray:
        per = [self.schema.slots_of(k) for k in self.keys]
        out = np.full((len(per), max((len(s) for s in per), default=1)), -1, dtype=np.int64)
        for i, s in enumerate(per):
            out[i, : len(s)] = s
        return out

    def values(self, start: int = 0, stop: int | None = None) -> np.ndarray:
        """The swept values (n, K) of designs ``start .. stop - 1``, columns in key order."""
        stop = self.size if stop is None else min(stop, self.size)
        index = np.arange(start, max(start, stop), dtype=np.int64)
        out = np.empty((index.size, len(self.axes)))
        per = self.samples if self.method != "grid" else 1
        cell, sample = np.divmod(index, per)
        shape = self.grid_shape
        coords = np.unravel_index(cell, shape) if shape else ()
        listed = iter(coords)
        col_of_range = {a.key: j for j, a in enumerate(self.ranged)}
        for i, axis in enumerate(self.axes):
            if axis.sampled:
                u = self._unit[sample, col_of_range[axis.key]]
                out[:, i] = axis.low + u * (axis.high - axis.low)
            else:
                out[:, i] = axis.values[next(listed)]
        return out

    def flat(self, values: np.ndarray) -> np.ndarray:
        """Flat parameter vectors (n, NFLAT) of swept ``values`` (n, K)."""
        values = np.atleast_2d(values)
        f = np.repeat(self.base_flat[None, :], values.shape[0], axis=0)
        for k, slots in enumerate(self.schema.slots_of(key) for key in self.keys):
            for s in slots:
                f[:, s] = values[:, k]
        return f

    def parameters(self, values: np.ndarray) -> Any:
        """The validated parameters (the base's machine) of one design's swept ``values`` (K,)."""
        return self.schema.params_from_flat(self.base, self.flat(np.asarray(values, float))[0])

    def describe(self) -> dict[str, Any]:
        """A JSON-able description: what a results dataset records to be resumed."""
        return {
            "method": self.method,
            "samples": self.samples,
            "seed": self.seed,
            "axes": [
                {"key": a.key, "values": a.values.tolist()}
                if not a.sampled
                else {"key": a.key, "min": a.low, "max": a.high}
                for a in self.axes
            ],
            "size": None if self.method == "search" else self.size,
            "base": self.base.to_dict(),
        }

    def fingerprint(self) -> str:
        text = json.dumps(self.describe(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _number(key: str, what: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpaceError(f"{key}: {what} must be a number, got {_plain(value)}")
    if not math.isfinite(value):
        raise SpaceError(f"{key}: {what} must be finite, got {value}")
    return float(value)


def _plain(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_plain(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_plain(v) for v in value) + "]"
    return str(value)


def _axis(key: str, spec: Any, method: str, schema: Schema) -> Axis:
    try:
        schema.slots_of(key)
    except ValueError as exc:  # the room's SweepKeyError, naming the key
        raise SpaceError(str(exc)) from None
    if isinstance(spec, list):
        if not spec:
            raise SpaceError(f"{key}: the list of values is empty")
        values = np.array([_number(key, f"value {i + 1}", v) for i, v in enumerate(spec)])
        return Axis(key, values=values)
    if isinstance(spec, Mapping):
        unknown = sorted(set(spec) - {"min", "max", "count"})
        if unknown:
            raise SpaceError(f"{key}: unknown field {unknown[0]!r} (give min, max and, for a grid, count)")
        for need in ("min", "max"):
            if need not in spec:
                raise SpaceError(f"{key}: a range needs {need}")
        lo, hi = _number(key, "min", spec["min"]), _number(key, "max", spec["max"])
        if lo > hi:
            raise SpaceError(f"{key}: min {lo:g} is greater than max {hi:g}")
        if "count" in spec:
            count = spec["count"]
            if isinstance(count, bool) or not isinstance(count, int):
                raise SpaceError(f"{key}: count must be a whole number, got {_plain(count)}")
            if count < 1:
                raise SpaceError(f"{key}: count must be >= 1, got {count}")
            if count > 1 and lo == hi:
                raise SpaceError(f"{key}: min equals max ({lo:g}); give count = 1 or a range")
            return Axis(key, values=np.linspace(lo, hi, count) if count > 1 else np.array([lo]))
        if method == "grid":
            raise SpaceError(
                f"{key}: a range without count has no grid values; give count, or sample it "
                'with [sampling] method = "latin" or "sobol"'
            )
        if lo == hi:
            raise SpaceError(f"{key}: min equals max ({lo:g}); give it as a single value [{lo:g}]")
        return Axis(key, low=lo, high=hi)
    raise SpaceError(f"{key}: give a list of values, {{min, max, count}} or {{min, max}}, got {_plain(spec)}")


def _unit_samples(method: str, d: int, n: int, seed: int | None) -> np.ndarray:
    from scipy.stats import qmc

    if d == 0:
        return np.zeros((n, 0))
    if method == "latin":
        return qmc.LatinHypercube(d=d, rng=seed).random(n)
    with warnings.catch_warnings():  # balance needs n = 2^m; any n is still a valid design
        warnings.simplefilter("ignore", UserWarning)
        return qmc.Sobol(d=d, scramble=True, rng=seed).random(n)


def space_from_dict(
    data: Mapping[str, Any], base: Any = None, where: str = "", search: bool = False
) -> DesignSpace:
    """A validated :class:`DesignSpace` from a parsed ``SPACE.toml``; :class:`SpaceError`
    names what is wrong (``where`` prefixes messages, e.g. the file name).

    ``search=True`` reads it as an optimiser's search space: ranges need no ``count`` and
    ``[sampling]`` does not apply (the space then has no design numbering)."""
    base = base or Parameters()
    pre = f"{where}: " if where else ""
    try:
        return _space(data, base, search)
    except SpaceError as exc:
        raise SpaceError(f"{pre}{exc}") from None


def _space(data: Mapping[str, Any], base: Any, search: bool) -> DesignSpace:
    unknown = sorted(set(data) - {"sweep", "sampling"})
    if unknown:
        raise SpaceError(f"unknown table [{unknown[0]}] (a space has [sweep] and [sampling])")
    sampling = data.get("sampling", {})
    if not isinstance(sampling, Mapping):
        raise SpaceError("[sampling] must be a table")
    bad = sorted(set(sampling) - {"method", "samples", "seed"})
    if bad:
        raise SpaceError(f"sampling.{bad[0]}: unknown key (method, samples, seed)")
    method = sampling.get("method", "grid")
    if method not in METHODS:
        raise SpaceError(f"sampling.method: must be one of {', '.join(METHODS)}, got {_plain(method)}")
    samples, seed = 0, sampling.get("seed")
    if search:
        method = "search"
    elif seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise SpaceError(f"sampling.seed: must be a whole number >= 0, got {_plain(seed)}")
    if method in ("latin", "sobol"):
        samples = sampling.get("samples")
        if samples is None:
            raise SpaceError(f'sampling.samples: method = "{method}" needs the number of samples')
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise SpaceError(f"sampling.samples: must be a whole number >= 1, got {_plain(samples)}")
    elif "samples" in sampling and method == "grid":
        raise SpaceError('sampling.samples: a grid has no samples (use method = "latin" or "sobol")')
    sweep = data.get("sweep")
    if not isinstance(sweep, Mapping) or not sweep:
        raise SpaceError('[sweep] needs at least one parameter key, e.g. "geometry.base_side" = [1.8, 2.0]')
    schema = schema_for(base)
    axes = tuple(_axis(key, spec, method, schema) for key, spec in sweep.items())
    seen: dict[int, str] = {}
    for a in axes:
        for s in schema.slots_of(a.key):
            if s in seen:
                raise SpaceError(f"{a.key}: sets the same parameter as {seen[s]}")
            seen[s] = a.key
    if method in ("latin", "sobol") and not any(a.sampled for a in axes):
        raise SpaceError(f'method = "{method}" samples ranges: give at least one key as {{min, max}}')
    ranged = [a for a in axes if a.sampled]
    unit = _unit_samples(method, len(ranged), samples, seed) if method in ("latin", "sobol") else None
    space = DesignSpace(base, axes, method, samples, seed, unit)
    _check_optional(space)
    _check_schema(space)
    return space


def _check_optional(space: DesignSpace) -> None:
    """A component of an optional vector limit needs its other components (swept or given)."""
    flat = space.base_flat
    for key in space.keys:
        if "[" not in key:
            continue
        name = key.split("[")[0]
        missing = [k for k in _components(name, space.schema.slots)
                   if k not in space.keys and math.isnan(flat[space.schema.slots_of(k)[0]])]
        if missing:
            raise SpaceError(
                f"{key}: the base parameters give no {name}; give it in --params or sweep "
                f"{', '.join(missing)} too"
            )


def _components(name: str, slots: dict[str, tuple[int, ...]]) -> list[str]:
    return [k for k in slots if k.split("[")[0] == name]


def _check_schema(space: DesignSpace) -> None:
    """Every design of the box is valid: the corners of each coupled group (module docstring)."""
    field_of = {a.key: a.key.split("[")[0] for a in space.axes}
    groups: list[list[Axis]] = []
    placed: set[str] = set()
    for members in _GROUPS:
        group = [a for a in space.axes if field_of[a.key] in members]
        if group:
            groups.append(group)
            placed.update(a.key for a in group)
    groups += [[a] for a in space.axes if a.key not in placed]
    for group in groups:
        if len(group) > _MAX_GROUP:  # pragma: no cover - 13+ entries of one inertia cannot exist
            raise SpaceError(f"{group[0].key}: too many coupled keys")
        ends = [a.bounds for a in group]
        for corner in itertools.product(*ends):  # the other keys at their base values
            flat = space.base_flat.copy()
            for a, v in zip(group, corner, strict=True):
                for s in space.schema.slots_of(a.key):
                    flat[s] = v
            try:
                space.schema.params_from_flat(space.base, flat)
            except ParameterError as exc:
                at = ", ".join(f"{a.key} = {v:g}" for a, v in zip(group, corner, strict=True))
                raise SpaceError(f"at {at}: {exc}") from None


def load_space(path: str | Path, base: Any = None, search: bool = False) -> DesignSpace:
    """Read and validate ``SPACE.toml`` (see the module docstring)."""
    from ..tables import read_toml

    path = Path(path)
    try:
        data = read_toml(path, "design space")
    except ValueError as exc:
        raise SpaceError(str(exc)) from None
    return space_from_dict(data, base, where=str(path), search=search)
