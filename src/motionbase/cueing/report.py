"""What the cued flight feels like and what it costs the machine: metrics and figures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..figures import figure_saver
from ..params import Parameters
from .cockpit import simulated_cues
from .perception import CHANNELS, perceive
from .washout import CueingSettings, CueResult

__all__ = ["cue_metrics", "write_report", "platform_columns", "lag_correlation", "raw_cue_measures"]


def platform_columns(params: Parameters, res: CueResult) -> dict[str, np.ndarray]:
    """The ``--trajectory`` columns of the cued motion plus what the pilot gets
    (``fx_sim ... r_sim``: aircraft body axes, at the head)."""
    f_sim, w_sim = simulated_cues(params, res.x, res.dx, res.ddx)
    cols = {"t": res.t}
    for j, n in enumerate(("h", "phi", "psi")):
        cols[n] = res.x[:, j]
    for j, n in enumerate(("dh", "dphi", "dpsi")):
        cols[n] = res.dx[:, j]
    for j, n in enumerate(("ddh", "ddphi", "ddpsi")):
        cols[n] = res.ddx[:, j]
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


def cue_metrics(params: Parameters, res: CueResult, settings: CueingSettings | None = None,
                forces: np.ndarray | None = None) -> dict:
    """Per channel: RMS of the perceived error, correlation of perceived aircraft and platform
    cues, false cues (the platform's perceived cue above threshold with the wrong sign, share
    of time and seconds); beside them, judged without the perception model the optimal cueing
    minimises, the RMS of the raw cue error at the head (``rms_error``: the platform's specific force
    or rate minus the aircraft's) and the lag of the raw cue behind the aircraft's with the
    correlation there (:func:`lag_correlation`, up to 1 s); per limit the peak share used
    (``1 - margin/margin at neutral``); the peak tilt rate; the limiter's activity; and the leg
    forces."""
    from ..workspace import LIMIT_NAMES, build_workspace, motion_margins

    settings = CueingSettings() if settings is None else settings
    f_sim, w_sim = simulated_cues(params, res.x, res.dx, res.ddx)
    P_air = perceive(res.t, res.f_in, res.omega_in, params.gravity)
    P_sim = perceive(res.t, f_sim, w_sim, params.gravity)
    thr = settings.thresholds
    channels = {}
    raw_air = np.concatenate([res.f_in, res.omega_in], 1)
    raw_sim = np.concatenate([f_sim, w_sim], 1)
    for j, name in enumerate(CHANNELS):
        a, s = P_air[:, j], P_sim[:, j]
        err = s - a
        corr = float(np.corrcoef(a, s)[0, 1]) if a.std() > 0 and s.std() > 0 else None
        channels[name] = {"rms_perceived_error": float(np.sqrt(np.mean(err**2))),
                          "rms_perceived_aircraft": float(np.sqrt(np.mean(a**2))),
                          "correlation": corr, **false_cues(res.t, a, s, thr[j]), "threshold": float(thr[j]),
                          **raw_cue_measures(res.t, raw_air[:, j], raw_sim[:, j]),
                          "unit": "m/s^2" if j < 3 else "rad/s"}
    model = build_workspace(params)
    M, raw = motion_margins(model, res.x, res.dx, res.ddx)
    x0 = params.neutral_pose[None]
    M0, _ = motion_margins(model, x0, np.zeros_like(x0), np.zeros_like(x0))
    shares = {}
    for k, name in enumerate(LIMIT_NAMES):
        m0 = M0[0, k]
        if np.isfinite(m0) and m0 > 0:
            shares[name] = float(np.max(1.0 - M[:, k] / m0))
    f = raw["f"] if forces is None else forces
    flight = slice(0, res.tail_from)
    from ..guard import guard_summary
    from ..machines import machine_for
    from ..motion import smoothness

    out = {
        "guard": (guard_summary(res.guarded, float(res.t[1] - res.t[0])) if res.guarded is not None
                  and res.t.size > 1 else None),
        "smoothness": smoothness(machine_for(params), res.t, res.x).as_dict(),
        "samples": int(res.t.size), "flight_samples": int(res.tail_from),
        "duration_s": float(res.t[-1] - res.t[0]),
        "washout_tail_s": float(res.t[-1] - res.t[res.tail_from - 1]),
        "channels": channels,
        "limit_share_used": shares,
        "within_workspace": bool(np.all(M[:, : len(LIMIT_NAMES) - 6] >= 0)),
        "peak_tilt_rate_deg_s": {"roll": math.degrees(float(np.abs(res.dx[:, 1]).max())),
                                 "pitch": math.degrees(float(np.abs(res.dx[:, 2]).max()))},
        "peak_excursion": {"heave_m": float(np.abs(res.x[:, 0] - x0[0, 0]).max()),
                           "roll_deg": math.degrees(float(np.abs(res.x[:, 1] - x0[0, 1]).max())),
                           "pitch_deg": math.degrees(float(np.abs(res.x[:, 2] - x0[0, 2]).max()))},
        "limiter": {"knee": settings.limits_knee, "max_radius": 1.0 - settings.limits_margin,
                    "active_share": float(np.mean(res.radius[flight] > settings.limits_knee)),
                    "peak_command_radius": float(res.radius.max())},
        "leg_forces": {"peak_abs_N": [float(v) for v in np.nanmax(np.abs(f), axis=0)],
                       "max_N": [float(v) for v in np.nanmax(f, axis=0)],
                       "min_N": [float(v) for v in np.nanmin(f, axis=0)],
                       "force_range": None if params.force_range is None else params.force_range.tolist()},
    }
    return out, (P_air, P_sim, f_sim, w_sim, f, raw["q"])


def write_report(params: Parameters, res: CueResult, folder: str | Path,
                 settings: CueingSettings | None = None, title: str = "") -> tuple[dict, list[Path]]:
    """``metrics.json`` and the figures (specific force, rates, platform motion against its
    limits, leg forces against ``legs.force_range``) into ``folder``."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..tables import write_text_atomic
    from ..workspace import build_workspace, excursions

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    metrics, (P_air, P_sim, f_sim, w_sim, f, q) = cue_metrics(params, res, settings)
    settings = CueingSettings() if settings is None else settings
    files = []
    t = res.t
    t_end = t[res.tail_from - 1]

    save = figure_saver(folder, files, dpi=100)

    def mark_tail(ax):
        ax.axvspan(t_end, t[-1], color="0.9", zorder=0)

    deg = 180.0 / math.pi
    for name, air, sim, pa, ps, labels, scale, unit in (
            ("specific_force", res.f_in, f_sim, P_air[:, :3], P_sim[:, :3], ("fx", "fy", "fz"), 1.0,
             "m/s$^2$"),
            ("rates", res.omega_in, w_sim, P_air[:, 3:], P_sim[:, 3:], ("p", "q", "r"), deg, "deg/s")):
        fig, axes = plt.subplots(3, 2, figsize=(13, 8.5), sharex=True)
        for j, lab in enumerate(labels):
            ax = axes[j, 0]
            ax.plot(t, air[:, j] * scale, color="0.45", lw=0.9, label="aircraft")
            ax.plot(t, sim[:, j] * scale, color="C0", lw=1.0, label="platform (at the head)")
            ax.set_ylabel(f"{lab} [{unit}]")
            mark_tail(ax)
            ax = axes[j, 1]
            ax.plot(t, pa[:, j] * scale, color="0.45", lw=0.9, label="aircraft, perceived")
            ax.plot(t, ps[:, j] * scale, color="C1", lw=1.0, label="platform, perceived")
            thr = settings.thresholds[j if name == "specific_force" else 3 + j] * scale
            ax.axhspan(-thr, thr, color="C2", alpha=0.15, label="threshold")
            ax.set_ylabel(f"perceived {lab} [{unit}]" + (" (from 1 g)" if name == "specific_force" else ""))
            mark_tail(ax)
        for ax in axes[0]:
            ax.legend(loc="upper right", fontsize=8)
        for ax in axes[-1]:
            ax.set_xlabel("time [s] (grey band: wash-out after the flight)")
        what = "specific force at the pilot's head" if name == "specific_force" else "body rates"
        fig.suptitle(f"{title}: {what}, raw (left) and perceived (right)")
        save(fig, name)

    # platform motion against its limits
    model = build_workspace(params)
    exc = excursions(model)
    fig, axes = plt.subplots(4, 1, figsize=(12, 9.5), sharex=True)
    for j, (axis, unit, s) in enumerate((("heave", "m", 1.0), ("roll", "deg", deg), ("pitch", "deg", deg))):
        ax = axes[j]
        ax.plot(t, res.x[:, j] * s, color="C0", lw=1.0)
        lo, hi = exc[axis]["excursion"]
        for v, lab, va in zip((lo, hi), exc[axis]["excursion_limited_by"], ("bottom", "top"), strict=True):
            ax.axhline(v * s, color="C3", ls="--", lw=1.0)  # label inside the frame, beside its line
            ax.text(t[0], v * s, f" {lab} (this axis alone)", color="C3", fontsize=8, va=va)
        ax.margins(y=0.06)
        ax.set_ylabel(f"{axis} [{unit}]")
        mark_tail(ax)
    ax = axes[3]
    if np.any(res.radius > 0.0) or res.guarded is None:
        ax.plot(t, res.radius, color="C1", lw=1.0, label="command")
        ax.axhline(settings.limits_knee, color="C2", ls=":", label="limiter knee")
        ax.axhline(1 - settings.limits_margin, color="C3", ls="--", label="largest output (1 - margin)")
        ax.set_ylim(0, max(1.1, min(3.0, float(res.radius.max()) * 1.05)))
        ax.set_ylabel("radius / workspace radius")
        ax.legend(loc="upper right", fontsize=8)
        bottom = "bottom: the smooth limiter"
    else:   # no limiter (the optimal cueing keeps its own region): what the guard did, sample by sample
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
    ax.set_xlabel("time [s]")
    mark_tail(ax)
    fig.suptitle(f"{title}: platform motion and the workspace (red: limits; {bottom})")
    save(fig, "platform_motion")

    fig, axes = plt.subplots(2, 1, figsize=(12, 7), sharex=True)
    for i in range(3):
        axes[0].plot(t, f[:, i] / 1e3, lw=0.9, label=f"leg {i + 1}")
        axes[1].plot(t, q[:, i], lw=0.9, label=f"leg {i + 1}")
    if params.force_range is not None:
        for v in params.force_range:
            axes[0].axhline(v / 1e3, color="C3", ls="--", lw=1.0)
        axes[0].text(t[0], params.force_range[1] / 1e3, " force_range", color="C3", va="top", fontsize=8)
    if params.length_range is not None:
        for v in params.length_range:
            axes[1].axhline(v, color="C3", ls="--", lw=1.0)
        axes[1].text(t[0], params.length_range[1], " length_range", color="C3", va="top", fontsize=8)
    axes[0].set_ylabel("leg force [kN] (+ push)")
    axes[1].set_ylabel("leg length [m]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=8)
        mark_tail(ax)
    fig.suptitle(f"{title}: what the cueing costs the legs" + ("" if params.force_range is not None
                                                              else " (no legs.force_range given)"))
    save(fig, "leg_forces")
    path = folder / "metrics.json"
    write_text_atomic(path, json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    files.append(path)
    return metrics, files
