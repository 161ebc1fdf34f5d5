"""What the cued flight feels like and what it costs the machine: metrics and figures, the same for every
machine.

Everything machine-specific is asked of the machine: its pose coordinates (``dof_names``, ``dof_units``),
what the platform gives the pilot (``Machine.cues``), and its part ``cueing`` (``machines/<room>/cueing.py``:
the axes spelled out, the channels it cannot render, every limit's margin along a motion with the legs'
lengths, rates and forces, the excursions, the legs' limits). ``cue --report`` writes the same files,
columns and JSON keys on every machine (:func:`write_report`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..figures import figure_saver
from .perception import CHANNELS, perceive
from .washout import CueingSettings, CueResult

__all__ = ["cue_metrics", "write_report", "platform_columns", "lag_correlation", "raw_cue_measures",
           "false_cues", "perceived_error", "delay", "channel_measures", "motion_measures", "held_still",
           "OCCUPANTS"]

#: who sits in the vehicle the input is of (``Flight.vehicle``): the labels of the figures
OCCUPANTS = {"aircraft": "pilot", "car": "driver"}


def _cueing_part(params):
    from ..machines import part

    return part(params, "cueing")


def _actuator_part(params):
    """The machine's part ``actuator``: what its actuators' coordinate and force are called and measured
    in (the leg figure's labels, the metrics' ``actuator``)."""
    from ..machines import part

    return part(params, "actuator")


def platform_columns(params, res: CueResult) -> dict[str, np.ndarray]:
    """The ``--trajectory`` columns of the cued motion (``t``, the machine's ``dof_names``, their rates
    ``d<name>`` and accelerations ``dd<name>``) plus what the pilot gets (``fx_sim ... r_sim``: aircraft
    body axes, at the head)."""
    from ..machines import machine_for

    machine = machine_for(params)
    f_sim, w_sim = machine.cues(res.x, res.dx, res.ddx)
    cols = {"t": res.t}
    for prefix, arr in (("", res.x), ("d", res.dx), ("dd", res.ddx)):
        for j, n in enumerate(machine.dof_names):
            cols[f"{prefix}{n}"] = arr[:, j]
    for j, n in enumerate(("fx_sim", "fy_sim", "fz_sim")):
        cols[n] = f_sim[:, j]
    for j, n in enumerate(("p_sim", "q_sim", "r_sim")):
        cols[n] = w_sim[:, j]
    return cols


def lag_correlation(t: np.ndarray, a: np.ndarray, s: np.ndarray, max_lag: float = 1.0
                    ) -> tuple[float | None, float | None]:
    """The lag (s, >= 0: ``s`` behind ``a``) in ``[0, max_lag]`` at which the Pearson correlation of
    ``a(t)`` and ``s(t + lag)`` is largest, and that correlation (sampled at the median step of ``t``;
    ``None, None`` when either signal is constant)."""
    a, s = np.asarray(a, float), np.asarray(s, float)
    if a.std() == 0 or s.std() == 0:
        return None, None
    dt = float(np.median(np.diff(t)))
    best, lag = -2.0, 0
    for k in range(0, min(int(round(max_lag / dt)), a.size - 3) + 1):
        x, y = a[:a.size - k], s[k:]
        if x.std() == 0 or y.std() == 0:
            continue
        c = float(np.corrcoef(x, y)[0, 1])
        if c > best:
            best, lag = c, k
    return lag * dt, best


def raw_cue_measures(t: np.ndarray, aircraft: np.ndarray, platform: np.ndarray) -> dict:
    """One channel judged without the perception model: ``rms_error`` (the platform's cue at the head
    minus the aircraft's), ``lag_s`` and ``lag_correlation`` (:func:`lag_correlation`, up to 1 s)."""
    lag, corr = lag_correlation(t, aircraft, platform)
    return {"rms_error": float(np.sqrt(np.mean((platform - aircraft) ** 2))), "lag_s": lag,
            "lag_correlation": corr}


def false_cues(t: np.ndarray, aircraft: np.ndarray, platform: np.ndarray, threshold: float) -> dict:
    """False cues of one channel, on the perceived cues: the platform's above ``threshold`` while the
    aircraft's is below it (a cue the aircraft did not give) or of the other sign (a cue the wrong way).
    ``false_cue_share`` of the samples, ``false_cue_seconds``, and ``false_cues``: how many separate
    episodes (runs of consecutive false samples)."""
    a, s = np.asarray(aircraft, float), np.asarray(platform, float)
    felt = np.abs(s) > threshold
    false = felt & ((np.abs(a) <= threshold) | (np.sign(s) != np.sign(a)))
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2])) if t.size > 1 else np.zeros(t.size)
    starts = int(false[0]) + int(np.count_nonzero(false[1:] & ~false[:-1])) if false.size else 0
    return {"false_cue_share": float(false.mean()) if false.size else 0.0,
            "false_cue_seconds": float(np.sum(dt[false])), "false_cues": starts}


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


def channel_measures(params, res: CueResult, settings: CueingSettings, machine=None) -> dict:
    """What the machine gives the pilot on ``res`` (its cues at the head), judged per channel over the
    flight (``t < t_end``): ``error`` (the perceived error over the threshold: RMS of the perceived
    platform cue minus the perceived aircraft cue, :mod:`motionbase.cueing.compare`), ``correlation``
    and ``delay_s`` of the perceived cues, the false cues (:func:`false_cues`) and the raw cue measures
    (:func:`raw_cue_measures`). Returns ``{"total": ..., "channels": ..., "_P": (P_air, P_sim, f_sim,
    w_sim)}`` (``total`` the sum of the six errors). ``machine``: the machine of ``params``, when
    already built."""
    from ..machines import machine_for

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


def motion_measures(params, res: CueResult) -> dict:
    """What the motion of ``res`` costs the machine, from its part ``cueing``'s margins: per limit the
    peak share used (``limit_share_used``: ``1 - margin / margin at neutral``, limits with room at
    neutral), ``within_limits`` (every limit), ``within_workspace`` (every pose limit), the peak leg
    force and speed; ``_raw`` the margins and the legs' ``q, dq, f`` (N, m)."""
    cp = _cueing_part(params)
    raw = cp.margins(params, res.x, res.dx, res.ddx)
    x0 = np.asarray(params.neutral_pose, float)[None]
    M, M0 = raw["M"], cp.margins(params, x0, np.zeros_like(x0), np.zeros_like(x0))["M"]
    shares = {}
    for k, name in enumerate(raw["names"]):
        if np.isfinite(M0[0, k]) and M0[0, k] > 0:
            shares[name] = float(np.max(1.0 - M[:, k] / M0[0, k]))
    f = raw["f"]
    return {"limit_share_used": shares, "within_limits": bool(np.all(M >= -1e-9)),
            "within_workspace": bool(np.all(M[:, :raw["pose"]] >= 0)),
            "peak_leg_force_N": float(np.nanmax(np.abs(f))) if np.isfinite(f).any() else float("nan"),
            "peak_leg_speed_m_s": float(np.abs(raw["dq"]).max()), "_raw": raw}


def held_still(params, res: CueResult) -> CueResult:
    """The platform held at neutral on ``res``'s time grid and inputs: the yardstick every cueing should
    beat (its perceived error is the aircraft's own perceived motion)."""
    return CueResult(res.t, np.broadcast_to(params.neutral_pose, res.x.shape).copy(), np.zeros_like(res.dx),
                     np.zeros_like(res.ddx), res.command, res.radius, res.tail_from, res.f_in, res.omega_in)


def _unit_scale(unit: str) -> tuple[str, float]:
    """A pose coordinate's unit as shown (m, or degrees for radians) and the factor to it."""
    return ("m", 1.0) if unit == "m" else ("deg", 180.0 / math.pi)


def cue_metrics(params, res: CueResult, settings: CueingSettings | None = None,
                forces: np.ndarray | None = None) -> tuple[dict, tuple]:
    """The metrics of a cued flight, the same keys on every machine. Per channel (``channels``): RMS of
    the perceived error (over the whole output), correlation of perceived aircraft and platform cues,
    false cues (the platform's perceived cue above threshold with the wrong sign, share of time and
    seconds); beside them, judged without the perception model the optimal cueing minimises, the RMS of
    the raw cue error at the head (``rms_error``: the platform's specific force or rate minus the
    aircraft's) and the lag of the raw cue behind the aircraft's with the correlation there
    (:func:`lag_correlation`, up to 1 s); ``error`` and ``delay_s`` as ``cue --compare`` has them (over
    the flight) and ``rendered`` (false for a channel the machine cannot give: ``unrendered`` says
    why). ``total_error`` the sum of the six ``error`` (``held_still_total_error`` the platform held at
    neutral's); per limit the peak share used (``1 - margin/margin at neutral``); ``within_workspace``
    (the pose limits), ``within_limits`` (every limit); the peak tilt rate; the peak excursion per axis
    (``<axis>_m`` or ``<axis>_deg``, ``axes``: the machine's axes and units); the limiter's activity;
    the leg forces; what the guard did; the smoothness; ``actuator``: what the legs' entries hold (the
    machine's actuator coordinate and force and their units, its part ``actuator``: the keys named
    ``_N`` and ``_m_s`` hold a rotary machine's motor torques in N m and crank speeds in rad/s). Returns
    the metrics and ``(P_air, P_sim, f_sim, w_sim, f, q)`` for the figures."""
    from ..guard import guard_summary
    from ..machines import machine_for
    from ..motion import smoothness

    settings = CueingSettings() if settings is None else settings
    machine = machine_for(params)
    cp = _cueing_part(params)
    f_sim, w_sim = machine.cues(res.x, res.dx, res.ddx)
    P_air = perceive(res.t, res.f_in, res.omega_in, params.gravity)
    P_sim = perceive(res.t, f_sim, w_sim, params.gravity)
    flight_measures = channel_measures(params, res, settings, machine)
    still = channel_measures(params, held_still(params, res), settings, machine)
    thr = settings.thresholds
    channels = {}
    raw_air = np.concatenate([res.f_in, res.omega_in], 1)
    raw_sim = np.concatenate([f_sim, w_sim], 1)
    for j, name in enumerate(CHANNELS):
        a, s = P_air[:, j], P_sim[:, j]
        err = s - a
        corr = float(np.corrcoef(a, s)[0, 1]) if a.std() > 0 and s.std() > 0 else None
        fm = flight_measures["channels"][name]
        channels[name] = {"rms_perceived_error": float(np.sqrt(np.mean(err**2))),
                          "rms_perceived_aircraft": float(np.sqrt(np.mean(a**2))),
                          "correlation": corr, **false_cues(res.t, a, s, thr[j]), "threshold": float(thr[j]),
                          **raw_cue_measures(res.t, raw_air[:, j], raw_sim[:, j]),
                          "unit": "m/s^2" if j < 3 else "rad/s",
                          "error": fm["error"], "delay_s": fm["delay_s"],
                          "rendered": name not in cp.UNRENDERED}
    mm = motion_measures(params, res)
    raw = mm.pop("_raw")
    f = raw["f"] if forces is None else forces
    flight = slice(0, res.tail_from)
    x0 = np.asarray(params.neutral_pose, float)
    axes = tuple(cp.AXES)
    units = {a: _unit_scale(u) for a, u in zip(axes, machine.dof_units, strict=True)}
    tilt = {a: math.degrees(float(np.abs(res.dx[:, j]).max())) for j, a in enumerate(axes)
            if a in ("roll", "pitch")}
    excursion = {f"{a}_{units[a][0]}": float(np.abs(res.x[:, j] - x0[j]).max()) * units[a][1]
                 for j, a in enumerate(axes)}
    legs = cp.leg_limits(params)
    act = _actuator_part(params)
    dt = float(res.t[1] - res.t[0]) if res.t.size > 1 else 0.0
    out = {
        "machine": machine.name,
        "axes": {a: units[a][0] for a in axes},
        "actuator": {"coordinate": act.COORDINATE, "coordinate_unit": act.COORDINATE_UNIT,
                     "rate_unit": act.RATE_UNIT, "force": act.FORCE, "force_unit": act.FORCE_UNIT},
        "guard": guard_summary(res.guarded, dt) if res.guarded is not None and res.t.size > 1 else None,
        "smoothness": smoothness(machine, res.t, res.x).as_dict(),
        "samples": int(res.t.size), "flight_samples": int(res.tail_from),
        "duration_s": float(res.t[-1] - res.t[0]),
        "washout_tail_s": float(res.t[-1] - res.t[res.tail_from - 1]),
        "total_error": flight_measures["total"],
        "held_still_total_error": still["total"],
        "channels": channels,
        "unrendered": dict(cp.UNRENDERED),
        **mm,
        "peak_tilt_rate_deg_s": tilt,
        "peak_excursion": excursion,
        "limiter": {"knee": settings.limits_knee, "max_radius": 1.0 - settings.limits_margin,
                    "active_share": float(np.mean(res.radius[flight] > settings.limits_knee)),
                    "peak_command_radius": float(res.radius.max())},
        "leg_forces": {"peak_abs_N": [float(v) for v in np.nanmax(np.abs(f), axis=0)],
                       "max_N": [float(v) for v in np.nanmax(f, axis=0)],
                       "min_N": [float(v) for v in np.nanmin(f, axis=0)],
                       "force_range": None if legs["force_range"] is None else list(legs["force_range"])},
    }
    return out, (P_air, P_sim, f_sim, w_sim, f, raw["q"])


def write_report(params, res: CueResult, folder: str | Path, settings: CueingSettings | None = None,
                 title: str = "", vehicle: str = "aircraft") -> tuple[dict, list[Path]]:
    """``metrics.json`` (:func:`cue_metrics`) and the figures into ``folder``, the same on every machine:
    ``specific_force.png`` and ``rates.png`` (every channel, raw and perceived; a channel the machine
    cannot render said so in its panel), ``platform_motion.png`` (every pose coordinate against its
    excursions, and the limiter's or the guard's activity) and ``leg_forces.png`` (every leg's force
    against ``legs.force_range`` and length against ``legs.length_range``: the actuators' force and
    coordinate against their ranges, named and in the units of the machine's part ``actuator``). Every
    figure covers the
    whole output, the wash-out and the fade to neutral after the flight shaded. ``vehicle``: what the
    input is of (``"aircraft"``, ``"car"``: :data:`OCCUPANTS`), for the labels."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..machines import machine_for
    from ..tables import write_text_atomic

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    metrics, (P_air, P_sim, f_sim, w_sim, f, q) = cue_metrics(params, res, settings)
    settings = CueingSettings() if settings is None else settings
    machine = machine_for(params)
    cp = _cueing_part(params)
    occupant = OCCUPANTS.get(vehicle, "pilot")
    files = []
    t = res.t
    t_end = t[res.tail_from - 1]
    tail = "grey band: after the flight, the wash-out and the fade to neutral"
    if vehicle == "car":
        tail = "grey band: after the drive, the wash-out and the fade to neutral"

    save = figure_saver(folder, files, dpi=100)

    def mark_tail(ax):
        ax.axvspan(t_end, t[-1], color="0.9", zorder=0)

    def unrendered(ax, channel):
        why = cp.UNRENDERED.get(channel)
        if why:
            ax.text(0.01, 0.94, f"not rendered by this machine: {why}", transform=ax.transAxes, fontsize=8,
                    va="top", color="C3")

    deg = 180.0 / math.pi
    for name, air, sim, pa, ps, labels, scale, unit in (
            ("specific_force", res.f_in, f_sim, P_air[:, :3], P_sim[:, :3], ("fx", "fy", "fz"), 1.0,
             "m/s$^2$"),
            ("rates", res.omega_in, w_sim, P_air[:, 3:], P_sim[:, 3:], ("p", "q", "r"), deg, "deg/s")):
        fig, axes = plt.subplots(3, 2, figsize=(13, 8.5), sharex=True)
        for j, lab in enumerate(labels):
            ax = axes[j, 0]
            ax.plot(t, air[:, j] * scale, color="0.45", lw=0.9, label=vehicle)
            ax.plot(t, sim[:, j] * scale, color="C0", lw=1.0, label=f"platform (at the {occupant}'s head)")
            ax.set_ylabel(f"{lab} [{unit}]")
            unrendered(ax, lab)
            mark_tail(ax)
            ax = axes[j, 1]
            ax.plot(t, pa[:, j] * scale, color="0.45", lw=0.9, label=f"{vehicle}, perceived")
            ax.plot(t, ps[:, j] * scale, color="C1", lw=1.0, label="platform, perceived")
            thr = settings.thresholds[j if name == "specific_force" else 3 + j] * scale
            ax.axhspan(-thr, thr, color="C2", alpha=0.15, label="threshold")
            ax.set_ylabel(f"perceived {lab} [{unit}]" + (" (from 1 g)" if name == "specific_force" else ""))
            unrendered(ax, lab)
            mark_tail(ax)
        for ax in axes[0]:
            ax.legend(loc="upper right", fontsize=8)
        for ax in axes[-1]:
            ax.set_xlabel(f"time [s] ({tail})")
        what = f"specific force at the {occupant}'s head" if name == "specific_force" else \
            f"body rates of the {occupant}"
        fig.suptitle(f"{title}: {what}, raw (left) and perceived (right)")
        save(fig, name)

    # platform motion against its limits
    exc = cp.excursions(params)
    axis_names = tuple(cp.AXES)
    n = len(axis_names)
    fig, axes = plt.subplots(n + 1, 1, figsize=(12, 2.375 * (n + 1)), sharex=True)
    for j, (axis, u) in enumerate(zip(axis_names, machine.dof_units, strict=True)):
        unit, s = _unit_scale(u)
        ax = axes[j]
        ax.plot(t, res.x[:, j] * s, color="C0", lw=1.0)
        lo, hi = exc[axis]["excursion"]
        for v, lab, va in zip((lo, hi), exc[axis]["limited_by"], ("bottom", "top"), strict=True):
            ax.axhline(v * s, color="C3", ls="--", lw=1.0)  # label inside the frame, beside its line
            ax.text(t[0], v * s, f" {lab} (this axis alone)", color="C3", fontsize=8, va=va)
        ax.margins(y=0.06)
        ax.set_ylabel(f"{axis} [{unit}]")
        mark_tail(ax)
    ax = axes[n]
    if np.any(res.radius > 0.0) or res.guarded is None:
        ax.plot(t, res.radius, color="C1", lw=1.0, label="command")
        ax.axhline(settings.limits_knee, color="C2", ls=":", label="limiter knee")
        ax.axhline(1 - settings.limits_margin, color="C3", ls="--", label="largest output (1 - margin)")
        ax.set_ylim(0, max(1.1, min(3.0, float(res.radius.max()) * 1.05)))
        ax.set_ylabel("radius / workspace radius")
        ax.legend(loc="upper right", fontsize=8)
        bottom = "bottom: the smooth limiter"
    else:   # no fitted limiter (the optimal cueing, a washout that keeps itself inside): what the guard did
        from ..guard import CODE_NAMES

        codes = np.asarray(res.guarded)
        ax.step(t, codes, where="post", color="C1", lw=0.8)
        ax.set_yticks(range(len(CODE_NAMES)), CODE_NAMES)
        ax.set_ylim(-0.5, len(CODE_NAMES) - 0.5)
        ax.set_ylabel("the guard")
        shares = ", ".join(f"{name} {100 * np.mean(codes == k):.0f} %" for k, name in enumerate(CODE_NAMES)
                           if np.any(codes == k))
        ax.text(0.01, 0.95, shares, transform=ax.transAxes, fontsize=8, va="top")
        bottom = "bottom: what the guard did with each sample"
    ax.set_xlabel(f"time [s] ({tail})")
    mark_tail(ax)
    # tight_layout leaves the title a share of the height: a tall figure's title 0.2 in from the top
    fig.suptitle(f"{title}: platform motion and the workspace (red: limits; {bottom})",
                 y=1.0 - 0.2 / fig.get_figheight())
    save(fig, "platform_motion")

    legs = cp.leg_limits(params)
    act = _actuator_part(params)
    (f_unit, f_s), (q_unit, q_s) = act.FORCE_SHOWN, act.COORDINATE_SHOWN
    fig, axes = plt.subplots(2, 1, figsize=(12, 7), sharex=True)
    for i, leg in enumerate(machine.leg_names):
        axes[0].plot(t, f[:, i] * f_s, lw=0.9, label=f"leg {leg}")
        axes[1].plot(t, q[:, i] * q_s, lw=0.9, label=f"leg {leg}")
    for k, key in enumerate(("force_range", "length_range")):
        if legs[key] is not None:
            s = f_s if key == "force_range" else q_s
            for v in legs[key]:
                axes[k].axhline(v * s, color="C3", ls="--", lw=1.0)
            axes[k].text(t[0], legs[key][1] * s, f" {act.LIMITS[key]}", color="C3", va="top", fontsize=8)
    axes[0].set_ylabel(f"{act.FORCE} [{f_unit}] (+ {act.FORCE_SIGNS[0]})")
    axes[1].set_ylabel(f"{act.COORDINATE} [{q_unit}]")
    axes[1].set_xlabel(f"time [s] ({tail})")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=8, ncol=2 if machine.n_legs > 3 else 1)
        mark_tail(ax)
    fig.suptitle(f"{title}: what the cueing costs the legs" + (
        "" if legs["force_range"] is not None else f" (no {act.TABLE}.{act.LIMITS['force_range']} given)"))
    save(fig, "leg_forces")
    path = folder / "metrics.json"
    write_text_atomic(path, json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    files.append(path)
    return metrics, files
