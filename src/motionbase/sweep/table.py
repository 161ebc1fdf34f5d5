"""A sweep's job and its rows: the design space, the motions every design must fly, and the
table of results (one row per design, a column per swept key and per result).

Columns, in order:

- ``design``: the design's number in its space (:class:`~motionbase.sweep.space.DesignSpace`);
- every swept key, named exactly as in ``SPACE.toml`` (``"platform.com[2]"``);
- ``feasible``: every given limit holds along every motion (and the neutral pose is inside
  the workspace); ``binding``: the limit with the smallest margin, named as in the spec,
  and ``binding_margin`` that margin relative to its limit (metres / L, rad, log-condition,
  or a fraction of the speed or force limit);
- ``peak_force_N``, ``peak_force_leg{1,2,3}_N``: the largest ``|f_i|`` over the motions;
  ``peak_speed_m_s`` (``|dq_i|``) and ``peak_power_W`` (``|f_i dq_i|``) the same way;
- per axis (``heave`` in m, ``roll`` and ``pitch`` in rad) from the neutral pose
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

from ..params import Parameters
from ..trajectory import MANOEUVRES, Trajectory, manoeuvre
from ..workspace.envelope import EXCURSION_STEP
from ..workspace.limits import LIMIT_NAMES
from .kernels import AXES, ID_COLUMNS, NUMERIC_COLUMNS, evaluate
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


_RENAME = {f"margin_{k}": margin_column(name) for k, name in enumerate(LIMIT_NAMES)}


def result_names() -> list[str]:
    """Result columns in order (after ``design`` and the swept keys)."""
    names = []
    for c in NUMERIC_COLUMNS:
        names.append(_RENAME.get(c, c))
        if c.endswith("excursion_max_limited_by"):
            names.append(c.replace("_max_limited_by", ""))  # {axis}_excursion
    return names


@dataclass(frozen=True, eq=False)
class SweepJob:
    """Everything a worker needs: the space, the motions (9, N) and their names."""

    space: DesignSpace
    motions: np.ndarray
    motion_names: tuple[str, ...]
    steps: tuple[float, float, float] = EXCURSION_STEP

    def fingerprint(self) -> str:
        """Changes whenever a row could change (space, base, motions, excursion steps)."""
        h = hashlib.sha256(self.space.fingerprint().encode())
        h.update(np.ascontiguousarray(self.motions).tobytes())
        h.update(repr(tuple(float(s) for s in self.steps)).encode())
        return h.hexdigest()[:16]


def motions_array(trajectories: Sequence[Trajectory]) -> np.ndarray:
    """The motions as the kernels read them: rows ``h, phi, psi``, rates, accelerations."""
    x = np.concatenate([t.x for t in trajectories])
    dx = np.concatenate([t.dx for t in trajectories])
    ddx = np.concatenate([t.ddx for t in trajectories])
    return np.ascontiguousarray(np.vstack([x.T, dx.T, ddx.T]))


def build_job(
    space: DesignSpace,
    manoeuvres: Sequence[str] = MANOEUVRES,
    samples: int = 301,
    trajectories: Sequence[tuple[str, Trajectory]] = (),
) -> SweepJob:
    """A job over ``space``: the paper's ``manoeuvres`` with ``samples`` each (built once from
    the base parameters' heave range, the same motions for every design) and the named
    ``trajectories`` (e.g. cued flights)."""
    base: Parameters = space.base
    motions = [manoeuvre(m, samples=samples, heave_range=tuple(base.heave_range)) for m in manoeuvres]
    motions += [t for _, t in trajectories]
    if not motions:
        raise ValueError("a sweep needs at least one motion (--manoeuvres or --trajectory)")
    names = tuple(manoeuvres) + tuple(n for n, _ in trajectories)
    return SweepJob(space, motions_array(motions), names)


def evaluate_range(job: SweepJob, start: int, stop: int) -> pa.Table:
    """The rows of designs ``start .. stop - 1`` as a table (columns: module docstring)."""
    space = job.space
    values = space.values(start, stop)
    rows = evaluate(space.base_flat, space.slots, values, job.motions, job.steps)
    return _table(space, np.arange(start, start + values.shape[0], dtype=np.int64), values, rows)


def _limit_names(codes: np.ndarray) -> pa.Array:
    names = np.array(list(LIMIT_NAMES) + [""], dtype=object)
    idx = np.where(np.isnan(codes) | (codes < 0), len(LIMIT_NAMES), codes).astype(np.int64)
    out = names[idx]
    return pa.array([None if v == "" else v for v in out], type=pa.string())


def _table(space: DesignSpace, design: np.ndarray, values: np.ndarray, rows: np.ndarray) -> pa.Table:
    cols: dict[str, pa.Array] = {"design": pa.array(design)}
    for k, key in enumerate(space.keys):
        cols[key] = pa.array(values[:, k])
    ids = set(ID_COLUMNS)
    for j, c in enumerate(NUMERIC_COLUMNS):
        name = _RENAME.get(c, c)
        v = rows[:, j]
        if c == "feasible":
            cols[name] = pa.array(v == 1.0)
        elif c in ids:
            cols[name] = _limit_names(v)
        else:
            cols[name] = pa.array(v, from_pandas=True)  # NaN (not defined) is stored as null
        if c.endswith("excursion_max_limited_by"):
            axis = c.split("_")[0]
            lo = rows[:, NUMERIC_COLUMNS.index(f"{axis}_excursion_min")]
            hi = rows[:, NUMERIC_COLUMNS.index(f"{axis}_excursion_max")]
            x0 = _neutral_axis(space, values, AXES.index(axis))
            cols[f"{axis}_excursion"] = pa.array(np.minimum(x0 - lo, hi - x0), from_pandas=True)
    return pa.table(cols)


def _neutral_axis(space: DesignSpace, values: np.ndarray, axis: int) -> np.ndarray:
    """The neutral pose's coordinate ``axis`` of each design (the kernels' rule)."""
    flat = space.flat(values)
    neutral = flat[:, 48 + axis]
    if axis == 0:
        mid = 0.5 * (flat[:, 3] + flat[:, 4])
        return np.where(np.isnan(flat[:, 48:51]).any(axis=1), mid, neutral)
    return np.where(np.isnan(flat[:, 48:51]).any(axis=1), 0.0, neutral)


def evaluate_values(job: SweepJob, values: np.ndarray, design: np.ndarray | None = None) -> pa.Table:
    """The rows of designs given by their swept ``values`` (n, K) (numbered ``design``,
    default 0..n-1), e.g. an optimiser's trials."""
    space = job.space
    values = np.atleast_2d(np.asarray(values, float))
    rows = evaluate(space.base_flat, space.slots, values, job.motions, job.steps)
    design = np.arange(values.shape[0], dtype=np.int64) if design is None else np.asarray(design, np.int64)
    return _table(space, design, values, rows)
