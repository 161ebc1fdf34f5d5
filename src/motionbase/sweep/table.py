"""A sweep's job and its rows: the design space, the motions every design must fly, and the
table of results (one row per design, a column per swept key and per result).

Columns, in order:

- ``design``: the design's number in its space (:class:`~motionbase.sweep.space.DesignSpace`);
- every swept key, named exactly as in ``SPACE.toml`` (``"platform.com[2]"``);
- ``feasible``: every given limit holds along every motion (and the neutral pose is inside
  the workspace); ``binding``: the limit with the smallest margin, named as in the spec,
  and ``binding_margin`` that margin relative to its limit (metres / L, rad, log-condition,
  or a fraction of the speed or force limit);
- ``peak_force_N``, ``peak_force_leg{1,2,3}_N`` (``1..6`` for the Stewart platform): the largest
  ``|f_i|`` over the motions;
  ``peak_speed_m_s`` (``|dq_i|``) and ``peak_power_W`` (``|f_i dq_i|``) the same way;
- per axis (``heave`` in m, ``roll`` and ``pitch`` in rad; the Stewart platform's six DOF names,
  ``surge .. yaw``) from the neutral pose
  (:mod:`motionbase.workspace.envelope`): ``{axis}_excursion_min``/``_max`` and the limit
  stopping each (``_limited_by``), ``{axis}_excursion`` = the smaller of the two travels
  from neutral (what the machine reaches both ways); at rest at neutral the
  ``{axis}_velocity_max`` (speed limit) and ``{axis}_acceleration_min``/``_max`` (force
  limits) with their limiting legs;
- null where a value is not defined (no speed or force limit for the envelope; every
  result of a design whose neutral pose is outside its workspace);
- ``margin_{limit}`` per limit of the spec (``margin_length_range_leg1`` ...): the smallest
  margin over the motions in the limit's unit (m, rad, log-condition, m/s, N; ``inf`` where
  the limit is not given).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from ..trajectory import Trajectory
from .schema import Schema, schema_for
from .space import DesignSpace

__all__ = [
    "SweepJob",
    "build_job",
    "motions_array",
    "result_names",
    "evaluate_range",
    "evaluate_values",
    "margin_column",
]


def margin_column(limit: str) -> str:
    """Column of a limit's margin: ``"length_range leg 1"`` -> ``margin_length_range_leg1``."""
    return "margin_" + limit.replace(" leg ", "_leg").replace(" legs ", "_legs").replace(" ", "_").replace(
        "-", "_"
    )


def _rename(schema: Schema) -> dict[str, str]:
    return {f"margin_{k}": margin_column(name) for k, name in enumerate(schema.limit_names)}


def result_names(schema: Schema | None = None) -> list[str]:
    """Result columns in order (after ``design`` and the swept keys), of ``schema`` (default the
    paper's machine)."""
    schema = schema or schema_for(None)
    rename = _rename(schema)
    names = []
    for c in schema.numeric_columns:
        names.append(rename.get(c, c))
        if c.endswith("excursion_max_limited_by"):
            names.append(c.replace("_max_limited_by", ""))  # {axis}_excursion
    return names


@dataclass(frozen=True, eq=False)
class SweepJob:
    """Everything a worker needs: the space, the motions (3 DOF rows: 9 for the paper's machine, 18
    for the Stewart platform, N) and their names; ``steps`` the excursion scan (default the schema's)."""

    space: DesignSpace
    motions: np.ndarray
    motion_names: tuple[str, ...]
    steps: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.steps is None:
            object.__setattr__(self, "steps", self.space.schema.steps)

    def fingerprint(self) -> str:
        """Changes whenever a row could change (space, base, motions, excursion steps)."""
        h = hashlib.sha256(self.space.fingerprint().encode())
        h.update(np.ascontiguousarray(self.motions).tobytes())
        h.update(repr(tuple(float(s) for s in self.steps)).encode())
        return h.hexdigest()[:16]


def motions_array(trajectories: Sequence[Trajectory | tuple[np.ndarray, ...]]) -> np.ndarray:
    """The motions as the kernels read them: rows the pose (``h, phi, psi``; the Stewart platform's six
    DOF), then the rates, then the accelerations; each motion a :class:`Trajectory` or ``(x, dx, ddx)``."""
    parts = [(t.x, t.dx, t.ddx) if isinstance(t, Trajectory) else t for t in trajectories]
    x = np.concatenate([p[0] for p in parts])
    dx = np.concatenate([p[1] for p in parts])
    ddx = np.concatenate([p[2] for p in parts])
    return np.ascontiguousarray(np.vstack([x.T, dx.T, ddx.T]))


def build_job(
    space: DesignSpace,
    manoeuvres: Sequence[str] | None = None,
    samples: int = 301,
    trajectories: Sequence[tuple[str, Trajectory | tuple[np.ndarray, np.ndarray, np.ndarray]]] = (),
) -> SweepJob:
    """A job over ``space``: the standard ``manoeuvres`` (default the schema's: the paper's four for
    its machine; heave, roll and pitch for the Stewart platform) with ``samples`` each (built once
    about the base parameters' neutral pose, the same motions for every design) and the named
    ``trajectories`` (e.g. cued flights)."""
    schema = space.schema
    manoeuvres = schema.manoeuvres if manoeuvres is None else tuple(manoeuvres)
    motions = [schema.manoeuvre(space.base, m, samples) for m in manoeuvres]
    motions += [t for _, t in trajectories]
    if not motions:
        raise ValueError("a sweep needs at least one motion (--manoeuvres or --trajectory)")
    names = tuple(manoeuvres) + tuple(n for n, _ in trajectories)
    return SweepJob(space, motions_array(motions), names)


def evaluate_range(job: SweepJob, start: int, stop: int) -> pa.Table:
    """The rows of designs ``start .. stop - 1`` as a table (columns: module docstring)."""
    space = job.space
    values = space.values(start, stop)
    rows = space.schema.evaluate(space.base_flat, space.slots, values, job.motions, job.steps)
    return _table(space, np.arange(start, start + values.shape[0], dtype=np.int64), values, rows)


def _limit_names(codes: np.ndarray, limits: Sequence[str]) -> pa.Array:
    names = np.array(list(limits) + [""], dtype=object)
    idx = np.where(np.isnan(codes) | (codes < 0), len(limits), codes).astype(np.int64)
    out = names[idx]
    return pa.array([None if v == "" else v for v in out], type=pa.string())


def _table(space: DesignSpace, design: np.ndarray, values: np.ndarray, rows: np.ndarray) -> pa.Table:
    schema = space.schema
    columns = list(schema.numeric_columns)
    rename = _rename(schema)
    neutral = schema.neutral_of(space.flat(values))
    cols: dict[str, pa.Array] = {"design": pa.array(design)}
    for k, key in enumerate(space.keys):
        cols[key] = pa.array(values[:, k])
    ids = set(schema.id_columns)
    for j, c in enumerate(columns):
        name = rename.get(c, c)
        v = rows[:, j]
        if c == "feasible":
            cols[name] = pa.array(v == 1.0)
        elif c in ids:
            cols[name] = _limit_names(v, schema.limit_names)
        else:
            cols[name] = pa.array(v, from_pandas=True)  # NaN (not defined) is stored as null
        if c.endswith("excursion_max_limited_by"):
            axis = c.split("_")[0]
            lo = rows[:, columns.index(f"{axis}_excursion_min")]
            hi = rows[:, columns.index(f"{axis}_excursion_max")]
            x0 = neutral[:, schema.axes.index(axis)]
            cols[f"{axis}_excursion"] = pa.array(np.minimum(x0 - lo, hi - x0), from_pandas=True)
    return pa.table(cols)


def evaluate_values(job: SweepJob, values: np.ndarray, design: np.ndarray | None = None) -> pa.Table:
    """The rows of designs given by their swept ``values`` (n, K) (numbered ``design``,
    default 0..n-1), e.g. an optimiser's trials."""
    space = job.space
    values = np.atleast_2d(np.asarray(values, float))
    rows = space.schema.evaluate(space.base_flat, space.slots, values, job.motions, job.steps)
    design = np.arange(values.shape[0], dtype=np.int64) if design is None else np.asarray(design, np.int64)
    return _table(space, design, values, rows)
