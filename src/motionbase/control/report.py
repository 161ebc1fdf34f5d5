"""What a closed-loop run did: its table, its metrics and its figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..figures import figure_saver
from .plant import Plant
from .simulate import TrackResult

__all__ = ["track_columns", "track_metrics", "write_track_report"]


def track_columns(plant: Plant, res: TrackResult) -> dict[str, np.ndarray]:
    """``t``, the reference, the actual motion, leg lengths, applied forces, actuator states and
    commands, one row per control period."""
    names, n, m = plant.dof_names, plant.n_dof, plant.n_legs
    cols: dict[str, np.ndarray] = {"t": res.t}
    for j, a in enumerate(names):
        cols[f"{a}_ref"] = res.x_ref[:, j]
    for j, a in enumerate(names):
        cols[a] = res.x[:, j]
    for j, a in enumerate(names):
        cols[f"d{a}"] = res.dx[:, j]
    for j, a in enumerate(names):
        cols[f"dd{a}"] = res.ddx[:, j]
    q = plant.leg_lengths(res.x)
    for i in range(m):
        cols[f"q{i + 1}"] = q[:, i]
    for i in range(m):
        cols[f"f{i + 1}"] = res.f[:, i]
    for k, name in enumerate(plant.state_names[2 * n:]):
        cols[name] = res.state[:, 2 * n + k]
    for i in range(m):
        cols[f"u{i + 1}"] = res.u[:, i]
    return cols


def _machine_name(plant: Plant) -> str:
    """The name of the plant's machine, as the machine gives it (written in the metrics)."""
    from ..machines import machine_for

    return machine_for(plant.params).name


def track_metrics(plant: Plant, res: TrackResult, bode: dict | None = None) -> dict:
    """RMS and max tracking error per axis (m, rad) against the reference as given (from its first
    sample on: not the settle's lead-in, ``res.given``), peak forces, pressures and valve openings,
    wall time and the real-time factor, and (given :func:`~motionbase.control.linear.bandwidth`'s
    result) the closed-loop bandwidth per axis."""
    err = res.error[res.given]
    a0 = 2 * plant.n_dof  # the actuators' states
    out = {
        "machine": _machine_name(plant),
        "actuator": plant.kind,
        "payload_error": plant.payload_error,
        "samples": int(res.t.size),
        "lead_in_samples": int(res.lead_in),
        "duration_s": float(res.t[-1] - res.t[0]),
        "error": {
            a: {
                "rms": float(np.sqrt(np.mean(err[:, j] ** 2))),
                "max": float(np.abs(err[:, j]).max()),
                "unit": plant.dof_units[j],
            }
            for j, a in enumerate(plant.axis_names)
        },
        "peak_force_N": [float(v) for v in np.abs(res.f).max(axis=0)],
        "wall_s": res.wall_s,
        "real_time_factor": float((res.t[-1] - res.t[0]) / res.wall_s),
        "us_per_control_step": 1e6 * res.wall_s / res.t.size,
        "plant_substeps_per_step": res.substeps / res.t.size,
    }
    if plant.kind == "hydraulic":
        out["peak_pressure_Pa"] = {
            "a": float(res.state[:, a0 + 2::4].max()),
            "b": float(res.state[:, a0 + 3::4].max()),
            "min": float(min(res.state[:, a0 + 2::4].min(), res.state[:, a0 + 3::4].min())),
        }
        out["peak_valve_opening"] = [float(v) for v in np.abs(res.state[:, a0::4]).max(axis=0)]
    if plant.kind == "electric":
        out["peak_torque_Nm"] = [float(v) for v in np.abs(res.state[:, a0:a0 + plant.n_legs]).max(axis=0)]
        # the motors' speeds from the actuators' rates (the legs' or the cranks', by the machine's IK)
        from ..machines import machine_model

        n = plant.n_dof
        ik = machine_model(plant.params).inverse_kinematics(res.state[:, :n], res.state[:, n:a0])
        dq = np.asarray(ik.dq)
        out["peak_motor_speed_rad_s"] = [float(v) for v in
                                         np.abs(plant.actuator.motor_speed_per_rate * dq).max(axis=0)]
        out["motor_speed_max_rad_s"] = (None if math.isinf(plant.actuator.speed_max)
                                        else float(plant.actuator.speed_max))
    if bode is not None:
        out["closed_loop"] = {
            "stable": bool(bode["stable"]),
            "spectral_radius": bode["spectral_radius"],
            "bandwidth_hz": bode["bandwidth_hz"],
            "peak_db": bode["peak_db"],
            "peak_hz": bode["peak_hz"],
            "note": "-3 dB of reference -> pose per axis, linearised at rest at neutral; "
            "None: above the Nyquist frequency; peak: the largest gain (a resonance when above 0 dB)",
        }
    return out


def write_track_report(
    plant: Plant, res: TrackResult, folder: str | Path, bode: dict | None = None, title: str = ""
) -> tuple[dict, list[Path]]:
    """``metrics.json``, ``tracking.png`` (reference, actual, error per axis), ``actuators.png``
    (forces, and pressures and valve openings or torques) and ``bode.png`` into ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..tables import write_text_atomic

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    metrics = track_metrics(plant, res, bode)
    files: list[Path] = []

    save = figure_saver(folder, files, dpi=100)

    deg = 180 / math.pi
    n, m, a0 = plant.n_dof, plant.n_legs, 2 * plant.n_dof
    shown = [(a, "m", 1.0, "mm", 1e3) if u == "m" else (a, "deg", deg, "deg", deg)
             for a, u in zip(plant.axis_names, plant.dof_units, strict=True)]
    fig, axes = plt.subplots(n, 2, figsize=(13, 2.8 * n + 0.5), sharex=True)
    for j, (a, unit, s, eu, es) in enumerate(shown):
        axes[j, 0].plot(res.t, res.x_ref[:, j] * s, color="0.4", lw=1.0, label="reference")
        axes[j, 0].plot(res.t, res.x[:, j] * s, color="C0", lw=1.0, ls="--", label="actual")
        axes[j, 0].set_ylabel(f"{a} [{unit}]")
        axes[j, 1].plot(res.t, res.error[:, j] * es, color="C3", lw=1.0)
        axes[j, 1].set_ylabel(f"{a} error [{eu}]")
    axes[0, 0].legend(loc="best", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{title}: tracking (error = reference - actual)")
    save(fig, "tracking")

    from ..machines import part

    act = part(plant.params, "actuator")   # what the machine's actuators are, and their units
    el, (f_unit, f_scale) = act.ELEMENT, act.FORCE_SHOWN
    rows = 2 if plant.kind != "ideal" else 1
    fig, axes = plt.subplots(rows, 1, figsize=(12, 3.8 * rows), sharex=True, squeeze=False)
    for i in range(m):
        axes[0, 0].plot(res.t, res.f[:, i] * f_scale, lw=1.0, label=f"{el} {i + 1}")
    axes[0, 0].set_ylabel(f"applied {act.FORCE} [{f_unit}]")
    axes[0, 0].legend(loc="best", fontsize=8)
    if plant.kind == "hydraulic":
        ax = axes[1, 0]
        for i in range(m):
            ax.plot(res.t, res.state[:, a0 + 2 + 4 * i] / 1e5, lw=1.0, color=f"C{i}",
                    label=f"p_a {el} {i + 1}")
            ax.plot(res.t, res.state[:, a0 + 3 + 4 * i] / 1e5, lw=1.0, color=f"C{i}", ls="--",
                    label=f"p_b {el} {i + 1}")
        ax.set_ylabel("chamber pressure [bar]")
        ax2 = ax.twinx()
        for i in range(m):
            ax2.plot(res.t, res.state[:, a0 + 4 * i], lw=0.8, color=f"C{i}", alpha=0.4)
        ax2.set_ylabel("valve opening (thin, -1..1)")
        ax.legend(loc="best", fontsize=7, ncol=3)
    elif plant.kind == "electric":
        for i in range(m):
            axes[1, 0].plot(res.t, res.state[:, a0 + i], lw=1.0, label=f"{el} {i + 1}")
        axes[1, 0].set_ylabel("motor torque [N m]")
        axes[1, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{title}: actuators")
    save(fig, "actuators")

    if bode is not None:
        fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
        for j, axis in enumerate(plant.axis_names):
            axes[0].semilogx(
                bode["frequencies_hz"], 20 * np.log10(bode["gain"][axis]), color=f"C{j}", label=axis
            )
            axes[1].semilogx(bode["frequencies_hz"], bode["phase_deg"][axis], color=f"C{j}")
            bw = bode["bandwidth_hz"][axis]
            if bw is not None:
                axes[0].axvline(bw, color=f"C{j}", ls=":", lw=1.0)
        axes[0].axhline(-3.0, color="k", ls="--", lw=0.8, label="-3 dB")
        axes[0].set_ylabel("gain [dB]")
        axes[0].legend(loc="best", fontsize=8)
        axes[1].set_ylabel("phase [deg]")
        axes[1].set_xlabel("frequency [Hz]")
        fig.suptitle(
            f"{title}: closed loop, reference -> pose, linearised at neutral "
            f"({'stable' if bode['stable'] else 'UNSTABLE'})"
        )
        save(fig, "bode")
    path = folder / "metrics.json"
    write_text_atomic(path, json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    files.append(path)
    return metrics, files
