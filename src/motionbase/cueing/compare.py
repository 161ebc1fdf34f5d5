"""One flight through several cueing algorithms, compared on what the pilot perceives and what it costs.

Algorithms by name: ``classical`` (:func:`~motionbase.cueing.washout.cue_flight`), ``mpc`` (the
optimal cueing with constant prediction, :mod:`~motionbase.cueing.mpc`) and ``mpc-oracle`` (the
whole flight known). Every metric is taken over the flight itself (``t < t_end``), not the
wash-out tail, whose length differs between algorithms.

**Perceived error** of channel ``c`` (:data:`~motionbase.cueing.perception.CHANNELS`): the RMS over
the flight of ``pi_sim - pi_air``, the perceived platform cue minus the perceived aircraft cue
(:func:`~motionbase.cueing.perception.perceive`), divided by the channel's perception threshold;
the **total** is the sum over the six channels (dimensionless: thresholds). ``none`` (the platform
held at neutral) is the yardstick every cueing should beat: its error is the aircraft's own
perceived motion.
"""

from __future__ import annotations

import csv
import io
import math
import time
from pathlib import Path

import numpy as np

from ..figures import figure_saver
from ..machines import machine_name
from ..params import Parameters
from .perception import CHANNELS, perceive
from .washout import CueingSettings, CueResult

__all__ = ["ALGORITHMS", "cue_with", "limiter_for", "perceived_error", "channel_measures", "delay",
           "compare_cueing", "comparison_rows",
           "write_comparison"]

#: The algorithms ``--compare`` and ``--algorithm`` know.
ALGORITHMS = ("classical", "mpc", "mpc-oracle")


def cue_with(algorithm: str, params: Parameters, flight, settings: CueingSettings | None = None,
             mpc=None, limiter=None, gains=None) -> tuple[CueResult, dict]:
    """The flight cued by ``algorithm`` (:data:`ALGORITHMS`); ``mpc`` the
    :class:`~motionbase.cueing.mpc.MPCSettings` (``mpc-oracle`` sets its ``prediction``; ``mpc`` keeps
    a live one, ``constant`` or ``decay``). Returns the result and what it took: ``seconds``, and for
    the MPC ``solve_ms`` (p50, p99, max), ``failures``. ``limiter``: the paper's machine's washout
    limiter, fitted once for many flights (:func:`limiter_for`; it depends on the machine and
    ``limits.*`` only). ``gains``: the cueing file's axis gains (:mod:`motionbase.cueing.gains`),
    the inputs' before the cueing, the platform's before the guard."""
    from dataclasses import replace

    from .mpc import MPCSettings, mpc_cue_flight
    from .washout import cue_flight
    from .washout6 import cue_flight6

    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown cueing algorithm {algorithm!r} (known: {', '.join(ALGORITHMS)})")
    t0 = time.perf_counter()
    k = None
    if gains is not None:
        flight = gains.scale_flight(flight, params.gravity)
        if gains.platform:
            from ..machines import machine_for

            k = gains.platform_vector(machine_for(params).dof_names)
    if algorithm == "classical":
        res = (cue_flight6(params, flight, settings, platform_gain=k) if machine_name(params) == "stewart6"
               else cue_flight(params, flight, settings, limiter=limiter, platform_gain=k))
        return res, {"seconds": time.perf_counter() - t0}
    mpc = MPCSettings() if mpc is None else mpc
    # mpc: the settings' own live prediction (constant, or decay); mpc-oracle: the flight ahead known
    live = mpc.prediction if mpc.prediction != "oracle" else "constant"
    mpc = replace(mpc, prediction="oracle" if algorithm == "mpc-oracle" else live)
    res, obj = mpc_cue_flight(params, flight, mpc, cueing=settings, platform_gain=k)
    st = np.asarray(obj.solve_times) * 1e3
    return res, {"seconds": time.perf_counter() - t0,
                 "solve_ms": {"p50": float(np.percentile(st, 50)), "p99": float(np.percentile(st, 99)),
                              "max": float(st.max())},
                 "solves": int(st.size), "failures": int(obj.failures), "statuses": dict(obj.statuses),
                 "clipped": int(obj.clipped)}


def limiter_for(params: Parameters, settings: CueingSettings | None = None):
    """The classical washout's workspace limiter for ``params`` (about 1 s to fit), to hand to
    :func:`cue_with` for many flights; ``None`` for a machine whose washout has none (stewart6)."""
    if machine_name(params) == "stewart6":
        return None
    from .washout import _workspace_limiter

    return _workspace_limiter(params, CueingSettings() if settings is None else settings)


def perceived_error(t: np.ndarray, f_air: np.ndarray, w_air: np.ndarray, f_sim: np.ndarray,
                    w_sim: np.ndarray, thresholds: np.ndarray, n: int | None = None,
                    g: float = 9.81) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per channel (6,): RMS of ``pi_sim - pi_air`` over the first ``n`` samples over the threshold;
    and the perceived cues ``P_air, P_sim`` (N, 6) they come from."""
    P_air = perceive(t, f_air, w_air, g)
    P_sim = perceive(t, f_sim, w_sim, g)
    n = t.size if n is None else n
    err = np.sqrt(np.mean((P_sim[:n] - P_air[:n]) ** 2, axis=0)) / np.asarray(thresholds, float)
    return err, P_air, P_sim


def delay(a: np.ndarray, b: np.ndarray, dt: float, max_s: float = 2.0) -> float | None:
    """The lag (s, > 0: ``b`` behind ``a``) that maximises the cross-correlation of ``a`` and ``b``
    within ``max_s``; ``None`` when either is flat."""
    a = a - a.mean()
    b = b - b.mean()
    if a.std() == 0 or b.std() == 0:
        return None
    m = int(max_s / dt)
    lags = np.arange(-m, m + 1)
    c = [np.dot(a[max(0, -k):a.size - max(0, k)], b[max(0, k):b.size - max(0, -k)]) for k in lags]
    return float(lags[int(np.argmax(c))] * dt)


def _stewart_margins(sp, x, dx, ddx) -> tuple[np.ndarray, list[str], dict]:
    """The Stewart platform's margins (:func:`motionbase.machines.stewart6.workspace.motion_margins`, the
    forces by the compiled kernel) and the legs' ``dq``, ``f``."""
    from ..machines.stewart6 import fast
    from ..machines.stewart6.workspace import motion_margins

    f = fast.leg_forces_batch(fast.build_model(sp), x, dx, ddx)
    M, names, dq = motion_margins(sp, x, dx, f)
    return M, names, {"dq": dq, "f": f}


def channel_measures(params: Parameters, res: CueResult, settings: CueingSettings, machine=None) -> dict:
    """What the machine gives the pilot on ``res`` (its cues at the head), judged per channel over the
    flight (``t < t_end``): ``error`` (the perceived error over the threshold, module docstring),
    ``correlation`` and ``delay_s`` of the perceived cues, the false cues
    (:func:`~motionbase.cueing.report.false_cues`) and the raw cue measures
    (:func:`~motionbase.cueing.report.raw_cue_measures`). Returns ``{"total": ..., "channels": ...,
    "_P": (P_air, P_sim, f_sim, w_sim)}``. ``machine``: the machine of ``params``, when already built."""
    from ..machines import machine_for
    from .report import false_cues, raw_cue_measures

    n = res.tail_from
    machine = machine_for(params) if machine is None else machine
    f_sim, w_sim = machine.cues(res.x, res.dx, res.ddx)
    thr = settings.thresholds
    err, P_air, P_sim = perceived_error(res.t, res.f_in, res.omega_in, f_sim, w_sim, thr, n, params.gravity)
    dt = float(np.median(np.diff(res.t)))
    channels = {}
    raw_air = np.concatenate([res.f_in, res.omega_in], 1)[:n]
    raw_sim = np.concatenate([f_sim, w_sim], 1)[:n]
    for j, c in enumerate(CHANNELS):
        a, s = P_air[:n, j], P_sim[:n, j]
        corr = float(np.corrcoef(a, s)[0, 1]) if a.std() > 0 and s.std() > 0 else None
        channels[c] = {"error": float(err[j]), "correlation": corr, "delay_s": delay(a, s, dt),
                       **false_cues(res.t[:n], a, s, thr[j]),
                       **raw_cue_measures(res.t[:n], raw_air[:, j], raw_sim[:, j])}
    return {"total": float(err.sum()), "channels": channels, "_P": (P_air, P_sim, f_sim, w_sim)}


def _metrics(params: Parameters, res: CueResult, settings: CueingSettings, model) -> dict:
    from ..machines import machine_for

    machine = machine_for(params)
    cues = channel_measures(params, res, settings, machine)
    x0 = np.asarray(params.neutral_pose, float)[None]
    if machine_name(params) == "stewart6":
        M, names, raw = _stewart_margins(params, res.x, res.dx, res.ddx)
        M0, _, _ = _stewart_margins(params, x0, np.zeros_like(x0), np.zeros_like(x0))
    else:
        from ..workspace import LIMIT_NAMES, motion_margins

        names = LIMIT_NAMES
        M, raw = motion_margins(model, res.x, res.dx, res.ddx)
        M0, _ = motion_margins(model, x0, np.zeros_like(x0), np.zeros_like(x0))
    shares = {}
    for k, name in enumerate(names):
        if np.isfinite(M0[0, k]) and M0[0, k] > 0:
            shares[name] = float(np.max(1.0 - M[:, k] / M0[0, k]))
    from ..motion import smoothness

    smooth = smoothness(machine, res.t, res.x).as_dict()
    from ..guard import guard_summary

    guarded = getattr(res, "guarded", None)
    guard = (guard_summary(guarded, float(res.t[1] - res.t[0])) if guarded is not None and res.t.size > 1
             else None)
    return {"guard": guard, "total_error": cues["total"], "channels": cues["channels"],
            "limit_share_used": shares,
            "within_limits": bool(np.all(M >= -1e-9)), "smoothness": smooth,
            "peak_leg_force_N": float(np.abs(raw["f"]).max()),
            "peak_leg_speed_m_s": float(np.abs(raw["dq"]).max()),
            "_P": cues["_P"]}


def compare_cueing(params: Parameters, flight, algorithms=ALGORITHMS,
                   settings: CueingSettings | None = None, mpc=None, done: dict | None = None
                   ) -> tuple[dict, dict]:
    """Each algorithm on ``flight`` (module docstring): ``{name: metrics}`` (``none`` first, the platform
    held at neutral), and ``{name: CueResult}``. ``done``: algorithms already cued on this flight,
    ``{name: (CueResult, info)}`` as :func:`cue_with` returns them (not cued again)."""
    settings = CueingSettings() if settings is None else settings
    if machine_name(params) == "stewart6":
        model = None
    else:
        from ..workspace import build_workspace

        model = build_workspace(params)
    results, out = {}, {}
    # the classical run is also the time grid of "none": cued once when it is compared
    done = dict(done or {})
    if "classical" in algorithms and "classical" not in done:
        done["classical"] = cue_with("classical", params, flight, settings)
    ref = done["classical"][0] if "classical" in done else cue_with("classical", params, flight, settings)[0]
    still = CueResult(ref.t, np.broadcast_to(params.neutral_pose, ref.x.shape).copy(),
                      np.zeros_like(ref.dx), np.zeros_like(ref.ddx), ref.command, ref.radius, ref.tail_from,
                      ref.f_in, ref.omega_in)
    out["none"] = _metrics(params, still, settings, model)
    results["none"] = still
    for name in algorithms:
        res, info = done[name] if name in done else cue_with(name, params, flight, settings, mpc)
        m = _metrics(params, res, settings, model)
        m.update(info)
        out[name] = m
        results[name] = res
    return out, results


def _pct(a: float, b: float) -> str:
    return f"{100.0 * (a - b) / b:+.0f} %"


def comparison_rows(name: str, metrics: dict) -> list[dict]:
    """One table row per algorithm: the total and per-channel error, limits and time."""
    rows = []
    base = metrics.get("classical", {}).get("total_error")
    for alg, m in metrics.items():
        row = {"flight": name, "algorithm": alg, "total": m["total_error"]}
        for c in CHANNELS:
            row[c] = m["channels"][c]["error"]
        row["vs classical"] = _pct(m["total_error"], base) if base else ""
        row["false cues"] = sum(m["channels"][c]["false_cues"] for c in CHANNELS)
        row["false cue s"] = sum(m["channels"][c]["false_cue_seconds"] for c in CHANNELS)
        row["peak force kN"] = m["peak_leg_force_N"] / 1e3
        row["peak leg speed m/s"] = m["peak_leg_speed_m_s"]
        row["within limits"] = "yes" if m["within_limits"] else "NO"
        sm = m["smoothness"]
        row["jerk p99 / limit"] = max(d["jerk_p99"] / d["limit_jerk"] for d in sm["per_dof"].values())
        row["flips %"] = 100.0 * max(d["flip_share"] for d in sm["per_dof"].values())
        row["buzz m/s2"] = max(next(v for k, v in sm.items() if k.startswith("head_")).values())
        row["smooth"] = "NO" if sm["rough"] else "yes"
        row["solve p99 ms"] = m["solve_ms"]["p99"] if "solve_ms" in m else float("nan")
        rows.append(row)
    return rows


def write_comparison(params: Parameters, flight, folder: str | Path, algorithms=ALGORITHMS,
                     settings: CueingSettings | None = None, mpc=None,
                     title: str = "", done: dict | None = None) -> tuple[dict, list[Path]]:
    """:func:`compare_cueing` into ``folder``: ``comparison.json``, ``comparison.csv`` (one row per
    algorithm) and side-by-side plots of perceived ``fx, fy, fz, p, q`` (``perceived.png``) and of the
    platform poses (``poses.png``); ``done`` as :func:`compare_cueing`'s."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..tables import write_text_atomic

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    settings = CueingSettings() if settings is None else settings
    metrics, results = compare_cueing(params, flight, algorithms, settings, mpc, done)
    files = []
    clean = {k: {kk: vv for kk, vv in v.items() if not kk.startswith("_")} for k, v in metrics.items()}
    path = folder / "comparison.json"
    write_text_atomic(path, json.dumps({"flight": title, "metric": "RMS perceived error over the threshold, "
                                        "per channel, over the flight; total = sum of the six",
                                        "algorithms": clean}, indent=2) + "\n")
    files.append(path)
    rows = comparison_rows(title, metrics)
    path = folder / "comparison.csv"
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    write_text_atomic(path, buf.getvalue())
    files.append(path)

    save = figure_saver(folder, files, dpi=90)

    t = results["none"].t
    n = results["none"].tail_from
    deg = 180.0 / math.pi
    fig, axes = plt.subplots(5, 1, figsize=(12, 12), sharex=True)
    P_air = metrics["none"]["_P"][0]
    for j, (c, unit, s) in enumerate((("fx", "m/s$^2$", 1), ("fy", "m/s$^2$", 1), ("fz", "m/s$^2$", 1),
                                      ("p", "deg/s", deg), ("q", "deg/s", deg))):
        ax = axes[j]
        ax.plot(t[:n], P_air[:n, j] * s, color="0.3", lw=1.2, label="aircraft")
        for k, alg in enumerate(algorithms):
            P_sim = metrics[alg]["_P"][1]
            tt = results[alg].t
            m = results[alg].tail_from
            ax.plot(tt[:m], P_sim[:m, j] * s, lw=0.9, color=f"C{k}",
                    label=f"{alg} (error {metrics[alg]['channels'][c]['error']:.2f})")
        ax.set_ylabel(f"perceived {c} [{unit}]" + (" (from 1 g)" if j < 3 else ""))
        ax.legend(loc="upper right", fontsize=8, ncol=2)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}: what the pilot perceives (error: RMS over the threshold)")
    save(fig, "perceived")
    from ..machines import machine_for

    machine = machine_for(params)
    names = {"h": "heave", "phi": "roll", "psi": "pitch"}   # the paper's machine's coordinates, spelled out
    axes_of = [(names.get(d, d), "m" if u == "m" else "deg")
               for d, u in zip(machine.dof_names, machine.dof_units, strict=True)]
    dofs = [d for d, _ in axes_of]
    fig, axes = plt.subplots(len(dofs), 1, figsize=(12, 2.7 * len(dofs)), sharex=True)
    x0 = np.asarray(params.neutral_pose, float)
    for k, alg in enumerate(algorithms):
        r = results[alg]
        for j, (d, unit) in enumerate(axes_of):
            s = 1.0 if unit == "m" else deg
            axes[j].plot(r.t, (r.x[:, j] - x0[j]) * s, lw=0.9, color=f"C{k}", label=alg)
            axes[j].set_ylabel(f"{d} [{unit}] from neutral")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}: the platform's motion")
    save(fig, "poses")
    return clean, files
