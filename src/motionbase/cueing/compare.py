"""One flight through several cueing algorithms, compared on what the pilot perceives and what it costs.

Algorithms by name: ``classical`` (the machine's classical washout,
:func:`~motionbase.cueing.classical.washout_for`), ``mpc`` (the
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
from .perception import CHANNELS
from .report import channel_measures, delay, held_still, motion_measures, perceived_error
from .washout import CueingSettings, CueResult

__all__ = ["ALGORITHMS", "cue_with", "limiter_for", "perceived_error", "channel_measures", "delay",
           "compare_cueing", "comparison_rows", "actuator_columns",
           "write_comparison"]

#: The algorithms ``--compare`` and ``--algorithm`` know.
ALGORITHMS = ("classical", "mpc", "mpc-oracle")


def cue_with(algorithm: str, params, flight, settings: CueingSettings | None = None,
             mpc=None, limiter=None, gains=None) -> tuple[CueResult, dict]:
    """The flight cued by ``algorithm`` (:data:`ALGORITHMS`) on the machine ``params`` describes:
    ``classical`` its classical washout (:func:`~motionbase.cueing.classical.washout_for`: the one that
    cues its pose coordinates); ``mpc`` the :class:`~motionbase.cueing.mpc.MPCSettings`
    (``mpc-oracle`` sets its ``prediction``; ``mpc`` keeps a live one, ``constant`` or ``decay``).
    Returns the result and what it took: ``seconds``, and for the MPC
    ``solve_ms`` (p50, p99, max), ``failures``. ``limiter``: the washout's limiter, fitted once for many
    flights (:func:`limiter_for`; it depends on the machine and ``limits.*`` only). ``gains``: the
    cueing file's axis gains (:mod:`motionbase.cueing.gains`), the inputs' before the cueing, the
    platform's before the guard."""
    from dataclasses import replace

    from ..machines import machine_for
    from .classical import washout_for
    from .mpc import MPCSettings, mpc_cue_flight

    if algorithm not in ALGORITHMS:
        raise ValueError(f"unknown cueing algorithm {algorithm!r} (known: {', '.join(ALGORITHMS)})")
    t0 = time.perf_counter()
    k = None
    machine = machine_for(params)
    if gains is not None:
        flight = gains.scale_flight(flight, params.gravity)
        if gains.platform:
            k = gains.platform_vector(machine.dof_names)
    if algorithm == "classical":
        washout = washout_for(machine)
        res = washout.cue_flight(params, flight, settings, limiter=limiter, platform_gain=k)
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


def limiter_for(params, settings: CueingSettings | None = None):
    """The classical washout's workspace limiter for ``params`` (about 1 s to fit), to hand to
    :func:`cue_with` for many flights; ``None`` for a washout that fits none beforehand (the six-axis
    washout keeps itself inside the workspace by :mod:`motionbase.cueing.reach`)."""
    from .classical import washout_for

    return washout_for(params).limiter(params, settings)


def _metrics(params, res: CueResult, settings: CueingSettings) -> dict:
    from ..guard import guard_summary
    from ..machines import machine_for
    from ..motion import smoothness

    machine = machine_for(params)
    cues = channel_measures(params, res, settings, machine)
    mm = motion_measures(params, res)
    smooth = smoothness(machine, res.t, res.x).as_dict()
    guarded = getattr(res, "guarded", None)
    guard = (guard_summary(guarded, float(res.t[1] - res.t[0])) if guarded is not None and res.t.size > 1
             else None)
    return {"guard": guard, "total_error": cues["total"], "channels": cues["channels"],
            "limit_share_used": mm["limit_share_used"],
            "within_limits": mm["within_limits"], "smoothness": smooth,
            "peak_leg_force_N": mm["peak_leg_force_N"],
            "peak_leg_speed_m_s": mm["peak_leg_speed_m_s"],
            "_P": cues["_P"]}


def compare_cueing(params, flight, algorithms=ALGORITHMS,
                   settings: CueingSettings | None = None, mpc=None, done: dict | None = None
                   ) -> tuple[dict, dict]:
    """Each algorithm on ``flight`` (module docstring): ``{name: metrics}`` (``none`` first, the platform
    held at neutral), and ``{name: CueResult}``. ``done``: algorithms already cued on this flight,
    ``{name: (CueResult, info)}`` as :func:`cue_with` returns them (not cued again)."""
    from ..machines import part

    settings = CueingSettings() if settings is None else settings
    part(params, "cueing").check_neutral(params)   # a neutral pose outside the workspace: refused first
    results, out = {}, {}
    # the classical run is also the time grid of "none": cued once when it is compared
    done = dict(done or {})
    if "classical" in algorithms and "classical" not in done:
        done["classical"] = cue_with("classical", params, flight, settings)
    ref = done["classical"][0] if "classical" in done else cue_with("classical", params, flight, settings)[0]
    still = held_still(params, ref)
    out["none"] = _metrics(params, still, settings)
    results["none"] = still
    for name in algorithms:
        res, info = done[name] if name in done else cue_with(name, params, flight, settings, mpc)
        m = _metrics(params, res, settings)
        m.update(info)
        out[name] = m
        results[name] = res
    return out, results


def _pct(a: float, b: float) -> str:
    return f"{100.0 * (a - b) / b:+.0f} %"


def actuator_columns(params=None) -> tuple[str, str, float]:
    """The comparison table's columns of the legs' peak force and speed, named in the machine's units
    (its part ``actuator``: ``peak force kN`` and ``peak leg speed m/s`` for legs, ``peak torque N m`` and
    ``peak crank speed rad/s`` for a rotary machine's cranks), and the factor from the metrics' SI value
    to the force column's unit. ``params`` ``None``: the legs' names."""
    if params is None:
        return "peak force kN", "peak leg speed m/s", 1e-3
    from ..machines import part

    act = part(params, "actuator")
    unit, scale = act.FORCE_SHOWN
    return f"peak {act.FORCE.split()[-1]} {unit}", f"peak {act.RATE} {act.RATE_UNIT}", float(scale)


def comparison_rows(name: str, metrics: dict, params=None) -> list[dict]:
    """One table row per algorithm: the total and per-channel error, limits and time (the legs' peak
    force and speed in the columns of :func:`actuator_columns` of the machine ``params``)."""
    force_col, speed_col, scale = actuator_columns(params)
    rows = []
    base = metrics.get("classical", {}).get("total_error")
    for alg, m in metrics.items():
        row = {"flight": name, "algorithm": alg, "total": m["total_error"]}
        for c in CHANNELS:
            row[c] = m["channels"][c]["error"]
        row["vs classical"] = _pct(m["total_error"], base) if base else ""
        row["false cues"] = sum(m["channels"][c]["false_cues"] for c in CHANNELS)
        row["false cue s"] = sum(m["channels"][c]["false_cue_seconds"] for c in CHANNELS)
        row[force_col] = m["peak_leg_force_N"] * scale
        row[speed_col] = m["peak_leg_speed_m_s"]
        row["within limits"] = "yes" if m["within_limits"] else "NO"
        sm = m["smoothness"]
        row["jerk p99 / limit"] = max(d["jerk_p99"] / d["limit_jerk"] for d in sm["per_dof"].values())
        row["flips %"] = 100.0 * max(d["flip_share"] for d in sm["per_dof"].values())
        row["buzz m/s2"] = max(next(v for k, v in sm.items() if k.startswith("head_")).values())
        row["smooth"] = "NO" if sm["rough"] else "yes"
        row["solve p99 ms"] = m["solve_ms"]["p99"] if "solve_ms" in m else float("nan")
        rows.append(row)
    return rows


def write_comparison(params, flight, folder: str | Path, algorithms=ALGORITHMS,
                     settings: CueingSettings | None = None, mpc=None,
                     title: str = "", done: dict | None = None, vehicle: str | None = None
                     ) -> tuple[dict, list[Path]]:
    """:func:`compare_cueing` into ``folder``: ``comparison.json``, ``comparison.csv`` (one row per
    algorithm) and side-by-side plots of the six perceived channels (``perceived.png``; a channel the
    machine cannot render said so) and of the platform poses (``poses.png``), each over the whole
    output, the wash-out and the fade to neutral after the flight shaded; ``done`` as
    :func:`compare_cueing`'s; ``vehicle`` what the flight is of (``"aircraft"``, ``"car"``; default the
    flight's own ``vehicle``), for the labels."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..machines import machine_for, part
    from ..tables import write_text_atomic
    from .report import OCCUPANTS

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    settings = CueingSettings() if settings is None else settings
    vehicle = getattr(flight, "vehicle", "aircraft") if vehicle is None else vehicle
    occupant = OCCUPANTS.get(vehicle, "pilot")
    metrics, results = compare_cueing(params, flight, algorithms, settings, mpc, done)
    files = []
    clean = {k: {kk: vv for kk, vv in v.items() if not kk.startswith("_")} for k, v in metrics.items()}
    path = folder / "comparison.json"
    write_text_atomic(path, json.dumps({"flight": title, "metric": "RMS perceived error over the threshold, "
                                        "per channel, over the flight; total = sum of the six",
                                        "algorithms": clean}, indent=2) + "\n")
    files.append(path)
    rows = comparison_rows(title, metrics, params)
    path = folder / "comparison.csv"
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    write_text_atomic(path, buf.getvalue())
    files.append(path)

    save = figure_saver(folder, files, dpi=90)
    cp = part(params, "cueing")
    machine = machine_for(params)
    t = results["none"].t
    t_end = t[results["none"].tail_from - 1]
    t_last = max(float(results[a].t[-1]) for a in results)
    what = "drive" if vehicle == "car" else "flight"
    tail = f"grey band: after the {what}, the wash-out and the fade to neutral"
    deg = 180.0 / math.pi
    fig, axes = plt.subplots(6, 1, figsize=(12, 14), sharex=True)
    P_air = metrics["none"]["_P"][0]
    for j, c in enumerate(CHANNELS):
        unit, s = ("m/s$^2$", 1.0) if j < 3 else ("deg/s", deg)
        ax = axes[j]
        ax.axvspan(t_end, t_last, color="0.9", zorder=0)
        ax.plot(t, P_air[:, j] * s, color="0.3", lw=1.2, label=vehicle)
        for k, alg in enumerate(algorithms):
            P_sim = metrics[alg]["_P"][1]
            ax.plot(results[alg].t, P_sim[:, j] * s, lw=0.9, color=f"C{k}",
                    label=f"{alg} (error {metrics[alg]['channels'][c]['error']:.2f})")
        ax.set_ylabel(f"perceived {c} [{unit}]" + (" (from 1 g)" if j < 3 else ""))
        if c in cp.UNRENDERED:
            ax.text(0.01, 0.94, f"not rendered by this machine: {cp.UNRENDERED[c]}", transform=ax.transAxes,
                    fontsize=8, va="top", color="C3")
        ax.legend(loc="upper right", fontsize=8, ncol=2)
    axes[-1].set_xlabel(f"time [s] ({tail})")
    fig.suptitle(f"{title}: what the {occupant} perceives (error: RMS over the threshold, over the {what})",
                 y=1.0 - 0.2 / fig.get_figheight())   # tight_layout leaves a tall figure's title no room
    save(fig, "perceived")

    axes_of = [(a, "m" if u == "m" else "deg") for a, u in zip(cp.AXES, machine.dof_units, strict=True)]
    fig, axes = plt.subplots(len(axes_of), 1, figsize=(12, 2.7 * len(axes_of)), sharex=True)
    x0 = np.asarray(params.neutral_pose, float)
    for ax in axes:
        ax.axvspan(t_end, t_last, color="0.9", zorder=0)
    for k, alg in enumerate(algorithms):
        r = results[alg]
        for j, (d, unit) in enumerate(axes_of):
            s = 1.0 if unit == "m" else deg
            axes[j].plot(r.t, (r.x[:, j] - x0[j]) * s, lw=0.9, color=f"C{k}", label=alg)
            axes[j].set_ylabel(f"{d} [{unit}] from neutral")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel(f"time [s] ({tail})")
    fig.suptitle(f"{title}: the platform's motion", y=1.0 - 0.2 / fig.get_figheight())
    save(fig, "poses")
    return clean, files
