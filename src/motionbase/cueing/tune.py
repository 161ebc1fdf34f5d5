"""Tuning a cueing algorithm for one machine on a set of flights (``motionbase tune``).

Tuning the motion drive algorithm for the machine it drives is most of a simulator engineer's cueing
work; here it is a search. The **objective** of a candidate setting is the mean over the tuning flights
of its summed perceived error (:func:`~motionbase.cueing.compare.perceived_error`: RMS of perceived
platform cue minus perceived aircraft cue per channel, in perception thresholds, summed over the six
channels, over the flight itself) divided by that of the default washout on the same flight: 1 is the
default washout, 0.8 a fifth better. Every candidate's motion is what the machine would receive: the
cueing, then the guard with every limit of the machine (pose, ``[motion]`` acceleration and jerk, leg
speed and force), so nothing outside a limit can score; the share of samples the guard had to change is
kept beside the score. A cueing the guard must correct is not a good cueing: the share of samples the
guard **limited or braked** (the jerk-limited tracking of a join is not counted), averaged over the
flights, is added to the objective times :data:`GUARD_WEIGHT` (10: 1 % of the samples held back costs
as much as a tenth of the default washout's perceived error). It costs nothing to compute: the guard
runs for every trial anyway.

The search is Optuna's TPE sampler (Bergstra et al. 2011, *Algorithms for hyper-parameter
optimization*, NeurIPS) over the knobs of :data:`CLASSICAL_KNOBS` (the washout's gains, break
frequencies and tilt coordination) or :data:`MPC_KNOBS` (the optimal cueing's weights, each group
scaled as a whole, and its tilt-rate threshold; with the adaptive prediction, :data:`ADAPTIVE_KNOBS`
too); the first trial is the setting it starts from (a knob's range widened to take it in), so the
result is never worse than that on the tuning flights. With a study journal (``study``) every finished
trial is kept on disk and a run killed or stopped is resumed with the same inputs.

With ``jobs`` > 1 the trials are asked in batches of ``jobs``, scored at once in as many processes
(spawned: each loads the package and is handed the machine and the flights once) and told in the
order asked, so that the same seed and ``jobs`` give the same trials whatever the processes' timing;
TPE's constant liar counts a batch's other trials as bad ones while they are scored, so a batch
spreads out. A script that calls it so needs Python's ``if __name__ == "__main__":`` guard (the spawn
start method imports the script again in each process, which then dies starting: a :class:`TuneError`
says so).

Flights held out (``held_out``) are cued with the starting and the tuned setting only, never seen by the
search: the gain there says whether the tuning generalises or fits the tuning flights.
"""

from __future__ import annotations

import hashlib
import math
import os
import time
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..params import Parameters
from .washout import SETTINGS_KEYS, CueingError, CueingSettings

__all__ = ["Knob", "CLASSICAL_KNOBS", "MPC_KNOBS", "ADAPTIVE_KNOBS", "TuneError", "FlightScore", "TuneResult",
           "score_flight", "tune", "tuned_toml", "write_tune_report", "STUDY_NAME"]

STUDY_NAME = "motionbase-tune"


class TuneError(ValueError):
    """Unusable tuning inputs or study journal (the message says which)."""


@dataclass(frozen=True)
class Knob:
    """One tuned setting: its TOML key, its range and whether it is searched on a log scale. For the
    MPC's weight groups (``mpc.weight_excursion`` ...) the value is a factor on the starting weights."""

    key: str
    low: float
    high: float
    log: bool = False


#: The classical washout's knobs: scaling (gains), the high-pass break frequencies of each channel,
#: tilt coordination's gain, rate limit and low-pass (their defaults lie inside every range).
CLASSICAL_KNOBS = (
    Knob("specific_force.gain", 0.2, 1.0),
    Knob("rate.gain", 0.2, 1.0),
    Knob("heave.omega", 1.0, 8.0, True),
    Knob("translation.omega", 0.5, 5.0, True),
    Knob("translation.omega_b", 0.1, 2.0, True),
    Knob("rotation.omega", 0.2, 3.0, True),
    Knob("tilt.gain", 0.3, 1.2),
    Knob("tilt.rate_limit_deg", 1.5, 6.0),
    Knob("tilt.omega", 2.0, 10.0, True),
)
#: The optimal cueing's knobs: each weight group scaled as a whole (heave, roll, pitch alike), the
#: jerk and false-rotation weights, the tilt-rate threshold.
MPC_KNOBS = (
    Knob("mpc.weight_excursion", 0.1, 10.0, True),
    Knob("mpc.weight_rate", 0.1, 10.0, True),
    Knob("mpc.weight_effort", 0.1, 10.0, True),
    Knob("mpc.weight_jerk", 0.05, 20.0, True),
    Knob("mpc.weight_false_rotation", 0.3, 30.0, True),
    Knob("mpc.tilt_rate_deg", 1.5, 6.0),
)
#: With ``prediction = "adaptive"`` in the starting ``[mpc]`` table, its fit's lag and window too.
ADAPTIVE_KNOBS = (
    Knob("mpc.prediction_lag", 0.1, 1.0, True),
    Knob("mpc.prediction_window", 1.0, 20.0, True),
)
_GROUPS = ("weight_excursion", "weight_rate", "weight_effort")


#: the objective's weight on the share of samples the guard limited or braked (module docstring)
GUARD_WEIGHT = 10.0


@dataclass(frozen=True)
class FlightScore:
    """One flight cued by one setting: summed perceived error (thresholds), per channel what
    :func:`~motionbase.cueing.compare.channel_measures` gives, and the share of samples the guard
    changed."""

    total: float
    channels: dict
    guard_share: float
    held_share: float = 0.0   # limited, braked or overridden: what the objective penalises


@dataclass
class TuneResult:
    """What :func:`tune` found: the ``best`` knob values (by TOML key), the settings they make, the
    trials run (this call and all in the journal), the time, the objective per trial, and the scores
    per flight of the reference (default washout), the starting and the tuned setting."""

    algorithm: str
    best: dict
    settings: CueingSettings
    mpc: Any
    trials: int
    trials_run: int
    seconds: float
    history: list = field(default_factory=list)
    scores: dict = field(default_factory=dict)     # flight -> {"reference", "start", "tuned"}: FlightScore
    held_out: tuple = ()
    resumed: bool = False

    def ratio(self, flight: str, which: str = "tuned") -> float:
        s = self.scores[flight]
        return s[which].total / s["reference"].total

    def summary(self) -> dict:
        """The mean ratio to the default washout, tuning and held-out flights apart, start and tuned."""
        out = {}
        for part, names in (("tuning", [f for f in self.scores if f not in self.held_out]),
                            ("held_out", list(self.held_out))):
            if names:
                out[part] = {w: float(np.mean([self.ratio(f, w) for f in names])) for w in ("start", "tuned")}
        return out


def score_flight(params: Parameters, flight, algorithm: str = "classical",
                 settings: CueingSettings | None = None, mpc=None, limiter=None) -> FlightScore:
    """``flight`` cued by ``algorithm`` with ``settings`` (and ``mpc``) on the machine of ``params``,
    the guard after it, judged as ``cue --compare`` judges it
    (:func:`~motionbase.cueing.compare.channel_measures`): the perceived error of what the machine gives
    the pilot (module docstring), and per channel the measures beside it. ``limiter``: the washout's
    fitted workspace limiter, reused (it depends on ``limits.*`` only)."""
    from ..guard import LIMIT, PASS
    from .compare import channel_measures, cue_with

    settings = CueingSettings() if settings is None else settings
    res = cue_with(algorithm, params, flight, settings, mpc, limiter)[0]
    cues = channel_measures(params, res, settings)
    share = 0.0 if res.guarded is None else float(np.mean(res.guarded != PASS))
    held = 0.0 if res.guarded is None else float(np.mean(res.guarded >= LIMIT))
    return FlightScore(cues["total"], cues["channels"], share, held)


def _knob_value(settings: CueingSettings, mpc, knob: Knob) -> float:
    """A knob's value in the starting setting (a weight group's factor is 1)."""
    section, _, key = knob.key.partition(".")
    if section == "mpc":
        return 1.0 if key in _GROUPS else float(getattr(mpc, key))
    return float(getattr(settings, f"{section}_{key}"))


def _apply(settings: CueingSettings, mpc, values: Mapping[str, float]) -> tuple[CueingSettings, Any]:
    """The settings with the knobs' ``values`` (by TOML key) put in."""
    cs, mp = {}, {}
    for key, v in values.items():
        section, _, name = key.partition(".")
        if section == "mpc":
            mp[name] = tuple(float(v) * w for w in getattr(mpc, name)) if name in _GROUPS else float(v)
        else:
            cs[f"{section}_{name}"] = float(v)
    return replace(settings, **cs), (replace(mpc, **mp) if mp else mpc)


def _fingerprint(params: Parameters, algorithm: str, flights: Mapping, knobs: Sequence[Knob],
                 settings: CueingSettings, mpc) -> str:
    h = hashlib.sha256(params.to_toml().encode())
    h.update(repr((algorithm, [(k.key, k.low, k.high, k.log) for k in knobs], settings, mpc)).encode())
    for name, fl in flights.items():
        h.update(name.encode())
        h.update(np.ascontiguousarray(np.c_[fl.t, fl.f, fl.omega]).tobytes())
    return h.hexdigest()[:16]


def _open_study(path: Path | None, fingerprint: str, seed: int, resume: bool, parallel: bool = False):
    import optuna

    from ..journal import open_journal_study

    # in parallel, the trials still being scored count as bad ones (constant liar) so that a batch
    # spreads out instead of sampling the same spot
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=10, multivariate=True,
                                         constant_liar=parallel)
    return open_journal_study(path, STUDY_NAME, fingerprint, ["minimize"], sampler, resume, TuneError,
                              "a tuning", "its machine, algorithm, flights or starting settings differ")


#: the settings the washout's workspace limiter is fitted from (washout._workspace_limiter)
_LIMITER_KEYS = ("limits_margin", "limits_knee", "limiter_degree")


class _Scorer:
    """What a trial needs to be scored, in the process that scores it: the machine, the flights, the
    starting settings, the fitted limiters (``limits.*`` are not tuned) and the default washout's totals
    the ratios are taken to."""

    def __init__(self, params: Parameters, flights: Mapping, algorithm: str, settings: CueingSettings,
                 mpc, reference: Mapping[str, float]) -> None:
        from .compare import limiter_for

        self.params, self.flights, self.algorithm = params, flights, algorithm
        self.settings, self.mpc, self.reference = settings, mpc, dict(reference)
        self.limiter = limiter_for(params, settings)
        default = CueingSettings()
        # the default washout's own limiter: the same fit unless the start's limits.* differ (about 1 s)
        same = all(getattr(settings, k) == getattr(default, k) for k in _LIMITER_KEYS)
        self.ref_limiter = self.limiter if same else limiter_for(params, default)

    def evaluate(self, values: Mapping[str, float]) -> tuple[float, dict]:
        """The objective of the knobs' ``values`` (module docstring) and the trial's attributes: each
        flight's ratio and the largest share of samples the guard changed, or why it was refused."""
        try:
            cs, mp = _apply(self.settings, self.mpc, values)
        except (CueingError, ValueError) as exc:
            return math.inf, {"refused": str(exc)}
        ratios, shares, held = [], [], []
        for name, fl in self.flights.items():
            sc = score_flight(self.params, fl, self.algorithm, cs, mp, self.limiter)
            ratios.append(sc.total / self.reference[name])
            shares.append(sc.guard_share)
            held.append(sc.held_share)
        return (float(np.mean(ratios)) + GUARD_WEIGHT * float(np.mean(held)),
                {"ratios": ratios, "guard_share": float(max(shares)), "held_share": float(np.mean(held))})

    def flight(self, flight, reference: bool, algorithm: str, settings: CueingSettings, mpc) -> FlightScore:
        return score_flight(self.params, flight, algorithm, settings, mpc,
                            self.ref_limiter if reference else self.limiter)


_WORKER: _Scorer | None = None   # a tuning worker process's scorer (_start_worker)


def _start_worker(*args) -> None:
    global _WORKER
    _WORKER = _Scorer(*args)


def _score_in_worker(task: tuple) -> tuple[float, dict]:
    return _WORKER.evaluate(*task)


def _flight_in_worker(task: tuple) -> FlightScore:
    return _WORKER.flight(*task)


#: the BLAS libraries' thread counts, one per worker: a process per core, each with OpenBLAS's own
#: threads on top, spun against each other (12 trials of four flights in two processes: 29.1 s, against
#: 18.6 s in one and 6.0 s in two with one thread each, on the 2-core host of 2026-12-24)
_BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _workers(jobs: int, initargs: tuple):
    """``None`` for one job; else ``jobs`` spawned processes, each given the scorer's inputs once
    (:func:`_start_worker`) and one BLAS thread (unless the caller's environment sets them), shut
    down on the way out (the trials not started cancelled when something went wrong)."""
    if jobs == 1:
        yield None
        return
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool
    from multiprocessing import get_context

    saved = {v: os.environ.get(v) for v in _BLAS_THREADS}
    for v in _BLAS_THREADS:   # read by each process as it starts (they start with the first trials)
        os.environ.setdefault(v, "1")
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"), initializer=_start_worker,
                               initargs=initargs)
    try:
        yield pool
    except BrokenProcessPool:
        pool.shutdown(wait=False, cancel_futures=True)
        raise TuneError("a tuning process died before its trial ended (its error is above; a script that "
                        "calls tune with jobs > 1 needs if __name__ == '__main__':)") from None
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    else:
        pool.shutdown()
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def tune(params: Parameters, flights: Mapping[str, Any], algorithm: str = "classical", trials: int = 100,
         held_out: Mapping[str, Any] | None = None, settings: CueingSettings | None = None, mpc=None,
         knobs: Sequence[Knob] | None = None, seed: int = 0, study: str | Path | None = None,
         resume: bool = False, progress=None, jobs: int = 1) -> TuneResult:
    """Tune ``algorithm`` (``classical`` or ``mpc``) for the machine of ``params`` on ``flights``
    (``{name: Flight}``) in ``trials`` trials in all (a resumed journal's count in), starting from
    ``settings`` / ``mpc`` (module docstring). ``progress(k, n, value, best)`` is called per trial.
    ``jobs`` > 1: that many trials at once, each in a process of its own (module docstring)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    from .mpc import MPCSettings

    if algorithm not in ("classical", "mpc"):
        raise TuneError(f"algorithm {algorithm!r}: tune knows classical and mpc")
    if not flights:
        raise TuneError("no flights to tune on")
    if not (isinstance(trials, int) and trials >= 1):
        raise TuneError(f"trials must be a whole number >= 1, got {trials!r}")
    if not (isinstance(jobs, int) and not isinstance(jobs, bool) and jobs >= 1):
        raise TuneError(f"jobs must be a whole number >= 1, got {jobs!r}")
    held_out = dict(held_out or {})
    both = set(flights) & set(held_out)
    if both:
        raise TuneError(f"flight {sorted(both)[0]} is both tuned on and held out")
    settings = CueingSettings() if settings is None else settings
    mpc = MPCSettings() if mpc is None else mpc
    if knobs is None:
        knobs = (CLASSICAL_KNOBS if algorithm == "classical" else
                 MPC_KNOBS + (ADAPTIVE_KNOBS if mpc.prediction == "adaptive" else ()))
    knobs = tuple(knobs)
    mpc_keys = {f"mpc.{f.name}" for f in fields(MPCSettings)}
    for k in knobs:
        if k.key not in SETTINGS_KEYS and k.key not in mpc_keys:
            raise TuneError(f"knob {k.key}: not a cueing setting")
    start = {k.key: _knob_value(settings, mpc, k) for k in knobs}
    # the starting point is the first trial: a knob's range is widened to take it in (a driving preset's
    # tilt-rate limit of 8 deg/s lies above the washout's 6), so the result is never worse than the start
    knobs = tuple(replace(k, low=min(k.low, start[k.key]), high=max(k.high, start[k.key])) for k in knobs)
    default = CueingSettings()
    t_start = time.perf_counter()
    ctx = _Scorer(params, flights, algorithm, settings, mpc, {})
    reference = {n: ctx.flight(fl, True, "classical", default, None) for n, fl in flights.items()}
    ctx.reference = {n: r.total for n, r in reference.items()}
    fp = _fingerprint(params, algorithm, flights, knobs, settings, mpc)
    st, resumed = _open_study(Path(study) if study is not None else None, fp, seed, resume, jobs > 1)
    State = optuna.trial.TrialState
    for t in st.get_trials(deepcopy=False):
        if t.state in (State.RUNNING, State.WAITING):   # cut short by a kill: never told
            st.tell(t.number, state=State.FAIL)
    done = [t for t in st.get_trials(deepcopy=False) if t.state == State.COMPLETE]
    if not done:
        st.enqueue_trial(start)
    todo = max(0, trials - len(done))

    ran = 0
    with _workers(jobs, (params, flights, algorithm, settings, mpc, ctx.reference)) as pool:
        def scored(items: list, one, many) -> list:
            return list(pool.map(many, items)) if pool is not None else [one(*i) for i in items]

        while ran < todo:
            # a batch of trials asked together, scored at once, told in the order asked: the same seed
            # and jobs give the same trials whatever the processes' timing
            batch = [st.ask() for _ in range(min(jobs, todo - ran))]
            values = [{k.key: t.suggest_float(k.key, k.low, k.high, log=k.log) for k in knobs} for t in batch]
            results = scored([(v,) for v in values], ctx.evaluate, _score_in_worker)
            for trial, (value, attrs) in zip(batch, results, strict=True):
                for key, v in attrs.items():
                    trial.set_user_attr(key, v)
                st.tell(trial, value if math.isfinite(value) else None,
                        state=State.COMPLETE if math.isfinite(value) else State.FAIL)
                ran += 1
                if progress is not None:
                    progress(len(done) + ran, trials, value, st.best_value)
        complete = [t for t in st.get_trials(deepcopy=False) if t.state == State.COMPLETE]
        if not complete:
            raise TuneError("no trial finished (every setting was refused)")
        best = dict(st.best_params)
        cs, mp = _apply(settings, mpc, best)
        s_cs, s_mp = _apply(settings, mpc, start)
        every = {**flights, **held_out}
        setting = {"reference": ("classical", default, None), "start": (algorithm, s_cs, s_mp),
                   "tuned": (algorithm, cs, mp)}
        tasks = [(name, "reference") for name in held_out] + [
            (name, which) for name in every for which in ("start", "tuned")]
        got = scored([(every[n], w == "reference", *setting[w]) for n, w in tasks], ctx.flight,
                     _flight_in_worker)
    scores = {name: {"reference": reference.get(name)} for name in every}
    for (name, which), score in zip(tasks, got, strict=True):
        scores[name][which] = score
    history = [t.value for t in sorted(complete, key=lambda t: t.number)]
    return TuneResult(algorithm, best, cs, mp if algorithm == "mpc" else None, len(complete), ran,
                      time.perf_counter() - t_start, history, scores, tuple(held_out), resumed)


def _toml_value(v) -> str:
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def tuned_toml(result: TuneResult, header: str = "") -> str:
    """A cueing TOML that ``cue --cueing`` and ``live --cueing`` take: every washout setting (the tuned
    ones among them), and for a tuned MPC its whole ``[mpc]`` table."""
    lines = [f"# {line}" for line in header.splitlines()] + [""] if header else []
    for section, table in result.settings.to_dict().items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines.append("")
    if result.mpc is not None:
        lines.append("[mpc]")
        for f in fields(result.mpc):
            if f.name != "prediction" or result.mpc.prediction != "oracle":
                lines.append(f"{f.name} = {_toml_value(getattr(result.mpc, f.name))}")
        lines.append("")
    return "\n".join(lines)


def write_tune_report(result: TuneResult, folder: str | Path) -> list[Path]:
    """``tune.json`` (settings, trials, time, the mean ratios, every flight's scores per channel),
    ``tune.csv`` (a row per flight and setting: summed and per-channel perceived error) and
    ``tune.png`` (the objective per trial; per flight the ratio to the default washout before and
    after) in ``folder``; returns the paths."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from ..figures import figure_saver
    from ..tables import write_text_atomic
    from .perception import CHANNELS

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []

    def flight_json(name):
        ref = result.scores[name]["reference"].total
        return {w: {"total": s.total, "ratio_to_default_washout": s.total / ref, "guard_share": s.guard_share,
                    "channels": s.channels} for w, s in result.scores[name].items()}

    doc = {"algorithm": result.algorithm, "trials": result.trials, "trials_this_run": result.trials_run,
           "resumed": result.resumed, "seconds": result.seconds, "best": result.best,
           "summary": result.summary(), "held_out": list(result.held_out),
           "objective_per_trial": result.history,
           "flights": {name: {"held_out": name in result.held_out, **flight_json(name)}
                       for name in result.scores}}
    write_text_atomic(folder / "tune.json", json.dumps(doc, indent=1, default=float))
    files.append(folder / "tune.json")
    rows = ["flight,part,setting,total,ratio," + ",".join(CHANNELS)]
    for name, by in result.scores.items():
        part = "held_out" if name in result.held_out else "tuning"
        for w, s in by.items():
            rows.append(",".join([name, part, w, f"{s.total:.6g}", f"{s.total / by['reference'].total:.6g}",
                                  *(f"{s.channels[c]['error']:.6g}" for c in CHANNELS)]))
    write_text_atomic(folder / "tune.csv", "\n".join(rows) + "\n")
    files.append(folder / "tune.csv")

    save = figure_saver(folder, files, dpi=90)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [1, 1.3]})
    h = np.asarray(result.history, float)
    k = np.arange(1, h.size + 1)
    a1.plot(k, h, ".", color="0.5", label="trial")
    a1.plot(k, np.minimum.accumulate(h), "-", color="C0", label="best so far")
    a1.axhline(1.0, color="k", lw=0.8, ls=":", label="default washout")
    a1.set_xlabel("trial")
    a1.xaxis.set_major_locator(MaxNLocator(integer=True))   # trials are whole: no 1.25, 1.5 on a short run
    a1.set_ylabel("mean perceived error / default washout's")
    a1.set_ylim(0, max(1.5, float(np.nanmin(h)) * 1.2) if h.size else 1.5)
    a1.set_title(f"{result.algorithm}: {result.trials} trials, {result.seconds / 60:.1f} min")
    a1.legend(loc="upper right", fontsize=8)
    names = list(result.scores)
    x = np.arange(len(names))
    start = [result.ratio(n, "start") for n in names]
    tuned = [result.ratio(n, "tuned") for n in names]
    a2.bar(x - 0.2, start, 0.4, label="before tuning", color="0.7")
    a2.bar(x + 0.2, tuned, 0.4, label="tuned", color="C0")
    a2.axhline(1.0, color="k", lw=0.8, ls=":")
    a2.set_xticks(x, [n + (" (held out)" if n in result.held_out else "") for n in names], rotation=25,
                  ha="right", fontsize=8)
    a2.set_ylabel("summed perceived error / default washout's")
    a2.set_title("per flight")
    top = max([1.0, *start, *tuned])
    a2.set_ylim(0, 1.25 * top)   # room above the bars: the legend hid the last flight's
    a2.legend(fontsize=8, loc="upper right", ncol=2)
    save(fig, "tune")
    return files
