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

from ..params import Parameters
from .engine import SweepError, _check_workers, _reason
from .space import DesignSpace
from .table import SweepJob, evaluate_values, result_names

__all__ = ["Requirement", "parse_requirement", "objective_column", "OptimizeResult", "optimize"]

ALIASES = {"peak_force": "peak_force_N", "peak_speed": "peak_speed_m_s", "peak_power": "peak_power_W"}
_TEXT = {"binding"} | {c for c in result_names() if c.endswith("limited_by")}


def _columns(space: DesignSpace) -> list[str]:
    return list(space.keys) + [c for c in result_names() if c not in _TEXT]


def objective_column(name: str, space: DesignSpace) -> str:
    """The column an objective name means; :class:`ValueError` names an unknown one."""
    column = ALIASES.get(name, name)
    if column not in _columns(space) or column == "feasible":
        raise ValueError(
            f"unknown objective {name!r}: give a numeric result column (peak_force, peak_speed, "
            "peak_power, roll_excursion, ...) or a swept key"
        )
    return column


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
    """The best design meeting every requirement (``None`` when no trial met them)."""

    objective: str
    direction: str
    requirements: tuple[Requirement, ...]
    best_trial: int | None
    best_value: float | None
    best_values: dict[str, float] | None
    best_parameters: Parameters | None
    history: pa.Table
    seconds: float
    resumed: int = 0

    @property
    def trials(self) -> int:
        return self.history.num_rows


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


def _study_fingerprint(job: SweepJob, column: str, maximize: bool, reqs: tuple[Requirement, ...]) -> str:
    h = hashlib.sha256(job.fingerprint().encode())
    h.update(repr((column, maximize, [(r.column, r.op, r.bound) for r in reqs])).encode())
    return h.hexdigest()[:16]


def _open_study(
    path: Path | None, fingerprint: str, direction: str, sampler: Any, resume: bool
) -> tuple[Any, bool]:
    """The study (in memory, or in the journal at ``path``) and whether it was resumed."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    if path is None:
        return optuna.create_study(direction=direction, sampler=sampler), False
    if path.is_dir():
        raise SweepError(f"{path}: is a folder; the study is a journal file")
    exists = path.exists() and path.stat().st_size > 0
    if exists and not resume:
        raise SweepError(
            f"{path}: already holds an optimisation; pass --resume to continue it, or choose another --study"
        )
    try:
        storage = JournalStorage(JournalFileBackend(str(path)))
        names = [s.study_name for s in storage.get_all_studies()]
    except OSError as exc:
        raise SweepError(f"{path}: cannot be used as a study journal ({exc.strerror or exc})") from None
    except Exception as exc:  # a file that is not an Optuna journal
        raise SweepError(f"{path}: is not an Optuna study journal ({_reason(exc)})") from None
    if exists:
        if STUDY_NAME not in names:
            raise SweepError(f"{path}: is not a motionbase optimisation journal")
        study = optuna.load_study(study_name=STUDY_NAME, storage=storage, sampler=sampler)
        if study.user_attrs.get("fingerprint") != fingerprint:
            raise SweepError(
                f"{path}: holds another optimisation (its space, base parameters, motions, objective "
                "or requirements differ); resume it with the same inputs, or choose another --study"
            )
        return study, True
    study = optuna.create_study(study_name=STUDY_NAME, storage=storage, direction=direction, sampler=sampler)
    study.set_user_attr("fingerprint", fingerprint)
    return study, False


def _restore(study: Any, column: str) -> list[dict]:
    """The rows of the trials a journal holds; trials cut short by a kill are closed."""
    import optuna

    State = optuna.trial.TrialState
    rows = []
    for t in study.get_trials(deepcopy=False):
        row = t.user_attrs.get("row")
        if row is not None:
            rows.append(row)
            if t.state == State.RUNNING:  # killed between storing the row and telling the value
                _tell(study, t.number, row, column)
        elif t.state in (State.RUNNING, State.WAITING):
            study.tell(t.number, state=State.FAIL)
    return rows


def _tell(study: Any, number: int, row: dict, column: str) -> None:
    import optuna

    value = row[column]
    if value is None or not math.isfinite(value):  # the neutral pose itself is outside
        study.tell(number, state=optuna.trial.TrialState.FAIL)
    else:
        study.tell(number, float(value))


def optimize(
    job: SweepJob,
    objective: str,
    requirements: Sequence[Requirement],
    client: Any,
    trials: int = 200,
    seed: int | None = 0,
    maximize: bool = False,
    study: str | Path | None = None,
    resume: bool = False,
) -> OptimizeResult:
    """Search ``job.space`` for the design with the smallest (``maximize``: largest)
    ``objective`` meeting every requirement, ``trials`` designs evaluated on ``client``.

    ``study``: a journal file keeping every trial as it finishes; ``resume`` continues the
    one it holds (module docstring). :class:`SweepError` names a journal that cannot be used."""
    import time

    import optuna
    from distributed import wait

    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    space = job.space
    column = objective_column(objective, space)
    reqs = tuple(requirements)
    direction = "maximize" if maximize else "minimize"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(
        seed=seed,
        multivariate=True,
        constant_liar=True,
        n_startup_trials=min(10, max(2, trials // 5)),
    )
    path = None if study is None else Path(study)
    opt, resumed = _open_study(
        path, _study_fingerprint(job, column, maximize, reqs), direction, sampler, resume
    )
    restored = _restore(opt, column) if resumed else []
    _check_workers(client)
    parallel = max(1, len(client.scheduler_info(n_workers=-1)["workers"]))
    job_f = client.scatter(job, broadcast=True, hash=False)
    start = time.perf_counter()
    running: dict[Any, Any] = {}
    rows: list[pa.Table] = []
    asked = len(restored)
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
            _tell(opt, trial.number, row, column)
            rows.append(table)
    seconds = time.perf_counter() - start
    if restored:
        schema = (rows[0] if rows else evaluate_values(job, [[restored[0][k] for k in space.keys]])).schema
        rows.insert(0, pa.Table.from_pylist(restored, schema=schema))
    history = _history(rows, column, reqs)
    best = _best(history, column, maximize)
    best_values = None if best is None else {k: float(history[k][best].as_py()) for k in space.keys}
    return OptimizeResult(
        objective=column,
        direction=direction,
        requirements=reqs,
        best_trial=None if best is None else int(history["trial"][best].as_py()),
        best_value=None if best is None else float(history[column][best].as_py()),
        best_values=best_values,
        best_parameters=None if best is None else space.parameters([best_values[k] for k in space.keys]),
        history=history,
        seconds=seconds,
        resumed=len(restored),
    )


def _number(value: Any) -> float:
    if isinstance(value, bool):
        return 1.0 if value else 0.0
    return math.nan if value is None else float(value)


def _history(rows: list[pa.Table], column: str, reqs: tuple[Requirement, ...]) -> pa.Table:
    table = (
        pa.concat_tables(rows)
        .sort_by("design")
        .rename_columns(["trial" if c == "design" else c for c in pa.concat_tables(rows).column_names])
    )
    met = np.ones(table.num_rows, dtype=bool)
    for r in reqs:
        values = np.array([_number(v) for v in table[r.column].to_pylist()])
        met &= np.array([r.met(v) for v in values], dtype=bool)
    objective = np.array([_number(v) for v in table[column].to_pylist()])
    met &= np.isfinite(objective)
    return table.add_column(1, "meets_requirements", pa.array(met))


def _best(history: pa.Table, column: str, maximize: bool) -> int | None:
    met = np.asarray(history["meets_requirements"].to_numpy(zero_copy_only=False), dtype=bool)
    if not met.any():
        return None
    values = np.array([_number(v) for v in history[column].to_pylist()])
    values = np.where(met, values if not maximize else -values, np.inf)
    return int(np.argmin(values))
