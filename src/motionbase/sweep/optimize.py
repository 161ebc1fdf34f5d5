"""Constrained design optimisation: Optuna's TPE over a design space, trials on Dask.

Each trial is one design, evaluated exactly as a sweep row (:mod:`motionbase.sweep.table`).
The objective is a column of that row (``peak_force`` is ``peak_force_N``, ``peak_speed`` is
``peak_speed_m_s``, ``peak_power`` is ``peak_power_W``; any numeric column or swept key
works); requirements are ``COLUMN >= VALUE`` or ``COLUMN <= VALUE``, or the word
``feasible`` (every given limit holds along every motion). They go to TPE as constraints
(``c <= 0`` satisfied; Optuna's constrained TPE, Watanabe & Hutter 2023), so it learns
where the feasible designs are instead of discarding the infeasible ones.

The space's ranges (``{min, max}``) are searched continuously, ``{min, max, count}`` on
its steps, listed values as categories. Trials run in parallel, as many as the cluster
has workers, with the ``constant liar`` strategy so that parallel trials do not all go
to the same place.

Several objectives (``objective=["peak_force", "roll_excursion"]``, ``maximize=[False,
True]``) make a multi-objective search (the same TPE, Ozaki et al. 2020/2022): the result is
the Pareto set of the trials meeting every requirement, the designs no other such trial
beats in one objective without losing in another. With one objective the Pareto set is the
best design.

With ``study=FILE`` every trial is kept in an Optuna journal file (``JournalFileBackend``)
the moment it finishes: its parameters, its constraints, its value and its whole row. A
run that is killed continues with ``resume=True``: the finished trials are read back (not
evaluated again), trials that were running when it died are marked failed and asked again,
and the search goes on until ``trials`` designs have been evaluated in all. The journal
records a fingerprint of the job, the objective and the requirements; another optimisation
is refused. The resumed sampler learns from every stored trial, but its random stream is
not the one the uninterrupted run would have drawn, so a resumed search is as good, not
identical.
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ..params import Parameters
from .engine import SweepError, _bar, _check_workers, _reason
from .space import DesignSpace
from .table import SweepJob, evaluate_values, result_names

__all__ = [
    "Requirement",
    "parse_requirement",
    "objective_column",
    "parse_objective",
    "nondominated",
    "OptimizeResult",
    "optimize",
]

ALIASES = {"peak_force": "peak_force_N", "peak_speed": "peak_speed_m_s", "peak_power": "peak_power_W"}
def _text(space: DesignSpace) -> set[str]:
    """The result columns that hold names (of limits), not numbers."""
    return {"binding"} | {c for c in result_names(space.schema) if c.endswith("limited_by")}


def _columns(space: DesignSpace) -> list[str]:
    text = _text(space)
    return list(space.keys) + [c for c in result_names(space.schema) if c not in text]


def objective_column(name: str, space: DesignSpace) -> str:
    """The column an objective name means; :class:`ValueError` names an unknown one."""
    column = ALIASES.get(name, name)
    if column not in _columns(space) or column == "feasible":
        raise ValueError(
            f"unknown objective {name!r}: give a numeric result column (peak_force, peak_speed, "
            "peak_power, roll_excursion, ...) or a swept key"
        )
    return column


def parse_objective(text: str, space: DesignSpace) -> tuple[str, bool]:
    """``'peak_force'`` or ``'min:peak_force'`` (minimise), ``'max:roll_excursion'``
    (maximise): the column and whether it is maximised."""
    name, maximize = text.strip(), False
    if name.startswith(("min:", "max:")):
        maximize, name = name.startswith("max:"), name[4:].strip()
    return objective_column(name, space), maximize


def nondominated(values: np.ndarray) -> np.ndarray:
    """Rows of ``values`` (n, k), every column minimised, that no other row dominates (no
    worse in every column and better in one); rows with a NaN are never on the front."""
    values = np.asarray(values, float)
    ok = np.isfinite(values).all(axis=1)
    v = values[ok]
    no_worse = (v[:, None, :] <= v[None, :, :]).all(axis=2)  # [j, i]: j no worse than i
    better = (v[:, None, :] < v[None, :, :]).any(axis=2)
    dominated = (no_worse & better).any(axis=0)
    out = np.zeros(values.shape[0], dtype=bool)
    out[np.flatnonzero(ok)[~dominated]] = True
    return out


@dataclass(frozen=True)
class Requirement:
    """``column op bound`` (``op`` is ``>=`` or ``<=``); ``feasible`` is ``feasible >= 1``."""

    column: str
    op: str
    bound: float
    text: str

    def violation(self, value: float) -> float:
        """Optuna's constraint value: ``<= 0`` when met, the shortfall otherwise."""
        if not math.isfinite(value):
            return math.inf
        return self.bound - value if self.op == ">=" else value - self.bound

    def met(self, value: float) -> bool:
        return self.violation(value) <= 0.0


_REQ = re.compile(r"^\s*([A-Za-z_][\w.\[\]]*)\s*(>=|<=)\s*(\S+)\s*$")


def parse_requirement(text: str, space: DesignSpace) -> Requirement:
    """``'roll_excursion >= 0.35'``, ``'peak_force <= 9000'``, ``'feasible'``."""
    if text.strip() == "feasible":
        return Requirement("feasible", ">=", 1.0, "feasible")
    m = _REQ.match(text)
    if not m:
        raise ValueError(f"requirement {text!r}: write COLUMN >= VALUE, COLUMN <= VALUE or feasible")
    name, op, bound = m.groups()
    column = ALIASES.get(name, name)
    if column not in _columns(space):
        raise ValueError(f"requirement {text!r}: no column {name!r} (a result column or a swept key)")
    try:
        value = float(bound)
    except ValueError:
        raise ValueError(f"requirement {text!r}: {bound!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"requirement {text!r}: the bound must be finite")
    return Requirement(column, op, value, text.strip())


@dataclass(frozen=True)
class OptimizeResult:
    """The outcome of :func:`optimize`. ``pareto``: the trial numbers of the Pareto set of
    the trials meeting every requirement, ordered by the first objective (one trial, the
    best, for a single objective; empty when no trial met them). ``best_*`` describe the
    first of them (``None`` when there is none)."""

    objectives: tuple[str, ...]
    directions: tuple[str, ...]
    requirements: tuple[Requirement, ...]
    pareto: tuple[int, ...]
    history: pa.Table
    seconds: float
    space: DesignSpace
    resumed: int = 0

    @property
    def trials(self) -> int:
        return self.history.num_rows

    @property
    def objective(self) -> str:
        return self.objectives[0]

    @property
    def direction(self) -> str:
        return self.directions[0]

    def row(self, trial: int) -> dict[str, Any]:
        """The history row of trial number ``trial``."""
        rows = self.history.filter(pc.equal(self.history["trial"], trial)).to_pylist()
        if not rows:
            raise KeyError(f"no trial {trial}")
        return rows[0]

    def values(self, trial: int) -> dict[str, float]:
        """The swept values of trial ``trial``."""
        row = self.row(trial)
        return {k: float(row[k]) for k in self.space.keys}

    def parameters(self, trial: int) -> Parameters:
        """The complete parameter set of trial ``trial``."""
        return self.space.parameters(list(self.values(trial).values()))

    @property
    def best_trial(self) -> int | None:
        return self.pareto[0] if self.pareto else None

    @property
    def best_value(self) -> float | None:
        return None if not self.pareto else float(self.row(self.pareto[0])[self.objectives[0]])

    @property
    def best_values(self) -> dict[str, float] | None:
        return None if not self.pareto else self.values(self.pareto[0])

    @property
    def best_parameters(self) -> Parameters | None:
        return None if not self.pareto else self.parameters(self.pareto[0])


def _evaluate_trial(job: SweepJob, number: int, values: np.ndarray) -> pa.Table:
    return evaluate_values(job, values[None, :], np.array([number]))


def _suggest(trial: Any, space: DesignSpace) -> np.ndarray:
    out = np.empty(len(space.axes))
    for i, axis in enumerate(space.axes):
        if axis.sampled:
            out[i] = trial.suggest_float(axis.key, axis.low, axis.high)
        elif len(axis.values) > 1 and np.allclose(np.diff(axis.values), axis.values[1] - axis.values[0]):
            lo, hi = float(axis.values[0]), float(axis.values[-1])
            step = (hi - lo) / (len(axis.values) - 1)
            k = trial.suggest_int(axis.key + " step", 0, len(axis.values) - 1)
            out[i] = lo + k * step if k < len(axis.values) - 1 else hi
        else:
            out[i] = trial.suggest_categorical(axis.key, [float(v) for v in axis.values])
    return out


STUDY_NAME = "motionbase-optimize"


def _study_fingerprint(
    job: SweepJob, columns: tuple[str, ...], directions: tuple[str, ...], reqs: tuple[Requirement, ...]
) -> str:
    h = hashlib.sha256(job.fingerprint().encode())
    h.update(repr((columns, directions, [(r.column, r.op, r.bound) for r in reqs])).encode())
    return h.hexdigest()[:16]


def _open_study(
    path: Path | None, fingerprint: str, directions: tuple[str, ...], sampler: Any, resume: bool
) -> tuple[Any, bool]:
    """The study (in memory, or in the journal at ``path``) and whether it was resumed."""
    from ..journal import open_journal_study

    return open_journal_study(path, STUDY_NAME, fingerprint, list(directions), sampler, resume, SweepError,
                              "an optimisation", "its space, base parameters, motions, objective or "
                              "requirements differ")


def _restore(study: Any, columns: tuple[str, ...]) -> list[dict]:
    """The rows of the trials a journal holds; trials cut short by a kill are closed."""
    import optuna

    State = optuna.trial.TrialState
    rows = []
    for t in study.get_trials(deepcopy=False):
        row = t.user_attrs.get("row")
        if row is not None:
            rows.append(row)
            if t.state == State.RUNNING:  # killed between storing the row and telling the value
                _tell(study, t.number, row, columns)
        elif t.state in (State.RUNNING, State.WAITING):
            study.tell(t.number, state=State.FAIL)
    return rows


def _tell(study: Any, number: int, row: dict, columns: tuple[str, ...]) -> None:
    import optuna

    values = [_number(row[c]) for c in columns]
    if not all(math.isfinite(v) for v in values):  # e.g. the neutral pose itself is outside
        study.tell(number, state=optuna.trial.TrialState.FAIL)
    else:
        study.tell(number, values if len(values) > 1 else values[0])


def optimize(
    job: SweepJob,
    objective: str | Sequence[str],
    requirements: Sequence[Requirement],
    client: Any,
    trials: int = 200,
    seed: int | None = 0,
    maximize: bool | Sequence[bool] = False,
    study: str | Path | None = None,
    resume: bool = False,
    progress: bool | None = None,
) -> OptimizeResult:
    """Search ``job.space`` for the designs with the smallest (``maximize``: largest)
    ``objective`` (one column, or several for a Pareto set) meeting every requirement,
    ``trials`` designs evaluated on ``client``.

    ``study``: a journal file keeping every trial as it finishes; ``resume`` continues the
    one it holds (module docstring). :class:`SweepError` names a journal that cannot be used.
    ``progress`` shows a bar with trials/s on stderr (default: when stderr is a terminal)."""
    import time

    import optuna
    from distributed import wait

    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    space = job.space
    names = (objective,) if isinstance(objective, str) else tuple(objective)
    flags = (maximize,) * len(names) if isinstance(maximize, bool) else tuple(maximize)
    if not names or len(flags) != len(names):
        raise ValueError(f"{len(names)} objectives and {len(flags)} directions: give one direction each")
    columns = tuple(objective_column(n, space) for n in names)
    if len(set(columns)) != len(columns):
        raise ValueError(f"an objective is given twice ({', '.join(names)})")
    directions = tuple("maximize" if f else "minimize" for f in flags)
    reqs = tuple(requirements)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(
        seed=seed,
        multivariate=True,
        constant_liar=True,
        n_startup_trials=min(10, max(2, trials // 5)),
    )
    path = None if study is None else Path(study)
    fingerprint = _study_fingerprint(job, columns, directions, reqs)
    opt, resumed = _open_study(path, fingerprint, directions, sampler, resume)
    restored = _restore(opt, columns) if resumed else []
    _check_workers(client)
    parallel = max(1, len(client.scheduler_info(n_workers=-1)["workers"]))
    job_f = client.scatter(job, broadcast=True, hash=False)
    start = time.perf_counter()
    running: dict[Any, Any] = {}
    rows: list[pa.Table] = []
    asked = len(restored)
    bar = _bar(progress, trials, min(asked, trials), unit=" trials", desc="optimize", scale=False)
    while asked < trials or running:
        while asked < trials and len(running) < parallel:
            trial = opt.ask()
            values = _suggest(trial, space)
            running[client.submit(_evaluate_trial, job_f, trial.number, values, pure=False, retries=2)] = (
                trial
            )
            asked += 1
        done, _ = wait(list(running), return_when="FIRST_COMPLETED")
        for future in done:
            trial = running.pop(future)
            try:
                table = future.result()
            except Exception as exc:
                raise SweepError(f"trial {trial.number} failed: {_reason(exc)}") from None
            row = table.to_pylist()[0]
            for r in reqs:
                trial.set_constraint(r.text, r.violation(_number(row[r.column])))
            if path is not None:
                trial.set_user_attr("row", row)
            _tell(opt, trial.number, row, columns)
            rows.append(table)
            bar(1)
    bar(None)
    seconds = time.perf_counter() - start
    if restored:
        schema = (rows[0] if rows else evaluate_values(job, [[restored[0][k] for k in space.keys]])).schema
        rows.insert(0, pa.Table.from_pylist(restored, schema=schema))
    history = _history(rows, columns, directions, reqs)
    front = np.flatnonzero(np.asarray(history["pareto"].to_numpy(zero_copy_only=False), dtype=bool))
    first = _signed(history, columns[:1], directions[:1])[front, 0]
    order = front[np.lexsort((history["trial"].to_numpy()[front], first))]
    return OptimizeResult(
        objectives=columns,
        directions=directions,
        requirements=reqs,
        pareto=tuple(int(history["trial"][int(i)].as_py()) for i in order),
        history=history,
        seconds=seconds,
        space=space,
        resumed=len(restored),
    )


def _number(value: Any) -> float:
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    return math.nan if value is None else float(value)


def _signed(history: pa.Table, columns: Sequence[str], directions: Sequence[str]) -> np.ndarray:
    """The objectives (n, k) as minimised quantities (a maximised column negated)."""
    out = np.array([[_number(v) for v in history[c].to_pylist()] for c in columns]).T.reshape(
        -1, len(columns)
    )
    return out * np.array([-1.0 if d == "maximize" else 1.0 for d in directions])


def _history(
    rows: list[pa.Table], columns: tuple[str, ...], directions: tuple[str, ...], reqs: tuple[Requirement, ...]
) -> pa.Table:
    table = pa.concat_tables(rows).sort_by("design")
    table = table.rename_columns(["trial" if c == "design" else c for c in table.column_names])
    met = np.ones(table.num_rows, dtype=bool)
    for r in reqs:
        values = np.array([_number(v) for v in table[r.column].to_pylist()])
        met &= np.array([r.met(v) for v in values], dtype=bool)
    signed = _signed(table, columns, directions)
    met &= np.isfinite(signed).all(axis=1)
    front = np.zeros(table.num_rows, dtype=bool)
    front[np.flatnonzero(met)[nondominated(signed[met])]] = True
    table = table.add_column(1, "meets_requirements", pa.array(met))
    return table.add_column(2, "pareto", pa.array(front))
