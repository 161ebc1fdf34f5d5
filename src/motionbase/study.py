"""The paper's numerical study (section 4): figures 3-8, their CSVs and a report.

:func:`run_study` computes every number; :func:`write_study` writes one PNG and
one CSV per figure and ``report.md`` whose tables are recomputed from the CSVs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .figures import figure_saver
from .machines.rph3 import noc
from .machines.rph3.kinematics import forward_kinematics, forward_kinematics_paper, inverse_kinematics
from .params import Parameters
from .tables import read_csv_columns, write_table, write_text_atomic
from .trajectory import MANOEUVRES, manoeuvre

__all__ = ["StudyResult", "run_study", "write_study", "report_numbers", "NEGLIGIBLE", "IMPORTANT"]

#: A study effect below this fraction of the peak force is called negligible ...
NEGLIGIBLE = 0.05
#: ... and one above this fraction important.
IMPORTANT = 0.10
LEG_STYLES = ("-", "--", "-.")


@dataclass
class StudyResult:
    """Every time history of the study, keyed by figure; one dict of columns per CSV."""

    tables: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    ikfk_error: dict[str, float] = field(default_factory=dict)
    noc_vs_pinocchio: float = float("nan")


def _leg_cols(prefix: str, values: np.ndarray) -> dict[str, np.ndarray]:
    return {f"{prefix}{i + 1}": values[:, i] for i in range(3)}


def run_study(params: Parameters, period: float = 3.0, samples: int = 301, heave: float = 1.2,
              progress: Callable[[str], None] | None = None, pinocchio: bool = True) -> StudyResult:
    """Compute figures 3-8, the IK/FK agreement and the NOC-Pinocchio difference."""
    step = progress or (lambda _: None)
    res = StudyResult()
    hr = tuple(params.heave_range)
    trajs = {m: manoeuvre(m, period=period, samples=samples, heave=heave, heave_range=hr)
             for m in MANOEUVRES}
    rph = trajs["rph"]
    t = rph.t
    step("kinematics")
    k = inverse_kinematics(params, rph.x, rph.dx, rph.ddx)
    res.tables["fig3_legs"] = {"t": t, **_leg_cols("q", k.q), **_leg_cols("dq", k.dq),
                               **_leg_cols("ddq", k.ddq)}
    for name, fig in (("alpha", "fig4_alpha"), ("beta", "fig5_beta")):
        res.tables[fig] = {"t": t, **_leg_cols(name, getattr(k, name)),
                           **_leg_cols("d" + name, getattr(k, "d" + name)),
                           **_leg_cols("dd" + name, getattr(k, "dd" + name))}
    step("forward kinematics")
    for label, route in (("direct", forward_kinematics), ("paper", forward_kinematics_paper)):
        fk = route(params, k.q, k.dq, k.ddq)
        res.ikfk_error[label] = float(np.abs(fk.x - rph.x).max())
        res.ikfk_error[label + "_rates"] = float(np.abs(fk.dx - rph.dx).max())
    step("leg forces")
    fig6 = {"t": t}
    forces = {}
    for m in MANOEUVRES:
        forces[m] = noc.leg_forces(params, trajs[m])
        fig6.update(_leg_cols(f"{m}_f", forces[m]))
    res.tables["fig6_forces"] = fig6
    step("leg-mass study")
    light = noc.leg_forces(params.with_massless_legs(), rph)
    res.tables["fig7_leg_mass"] = {"t": t, **_leg_cols("f", forces["rph"]),
                                   **_leg_cols("f_massless", light),
                                   **_leg_cols("df", forces["rph"] - light)}
    step("centre-of-mass study")
    centred = noc.leg_forces(params.with_platform_com([0.0, 0.0, 0.0]), rph)
    res.tables["fig8_com"] = {"t": t, **_leg_cols("f", forces["rph"]),
                              **_leg_cols("f_com0", centred),
                              **_leg_cols("df", forces["rph"] - centred)}
    if pinocchio:
        step("Pinocchio cross-check")
        from .machines.rph3.closed_chain import MotionBaseModel

        mb = MotionBaseModel(params)
        res.noc_vs_pinocchio = max(
            float(np.abs(mb.inverse_dynamics(tr.x, tr.dx, tr.ddx) - forces[m]).max())
            for m, tr in trajs.items())
    return res


def _plot_legs(ax, t, cols, prefix, scale=1.0):
    for i in range(3):
        ax.plot(t, scale * cols[f"{prefix}{i + 1}"], LEG_STYLES[i], color=f"C{i}", lw=1.6,
                label=f"leg {i + 1}")


def _figures(res: StudyResult, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []

    save = figure_saver(out, files, dpi=110)

    c = res.tables["fig3_legs"]
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for ax, (pre, label) in zip(axes, (("q", "leg length $q_i$ [m]"), ("dq", "$\\dot q_i$ [m/s]"),
                                       ("ddq", "$\\ddot q_i$ [m/s$^2$]")), strict=True):
        _plot_legs(ax, c["t"], c, pre)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best")
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle("Figure 3: leg lengths and rates, RPH manoeuvre")
    save(fig, "fig3_legs")

    for key, sym, num in (("fig4_alpha", "alpha", 4), ("fig5_beta", "beta", 5)):
        c = res.tables[key]
        fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
        # the three alpha_i sit 120 deg apart and swing a few degrees: plot each leg's
        # change from t = 0 (start values in the legend) so the swings are readable
        offset = sym == "alpha"
        first = (f"$\\{sym}_i - \\{sym}_i(0)$ [deg]" if offset else f"$\\{sym}_i$ [deg]")
        for ax, (pre, label) in zip(axes, ((sym, first),
                                           ("d" + sym, f"$\\dot\\{sym}_i$ [deg/s]"),
                                           ("dd" + sym, f"$\\ddot\\{sym}_i$ [deg/s$^2$]")), strict=True):
            shown = dict(c)
            if offset and pre == sym:
                for i in range(3):
                    shown[f"{sym}{i + 1}"] = c[f"{sym}{i + 1}"] - c[f"{sym}{i + 1}"][0]
            _plot_legs(ax, c["t"], shown, pre, scale=180 / np.pi)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        if offset:
            for i, line in enumerate(axes[0].get_lines()):
                line.set_label(f"leg {i + 1} ($\\{sym}_{i + 1}(0)$ = "
                               f"{np.degrees(c[f'{sym}{i + 1}'][0]):.1f}°)")
        axes[0].legend(loc="best")
        axes[-1].set_xlabel("time t [s]")
        fig.suptitle(f"Figure {num}: leg angle $\\{sym}_i$ and its rates, RPH manoeuvre")
        save(fig, key)

    c = res.tables["fig6_forces"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ax, (m, title) in zip(axes.flat, (("rph", "a: RPH"), ("roll", "b: roll"), ("pitch", "c: pitch"),
                                          ("heave", "d: heave")), strict=True):
        _plot_legs(ax, c["t"], c, f"{m}_f", scale=1e-3)
        ax.set_title(title)
        ax.set_ylabel("leg force $f_i$ [kN]")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time t [s]")
    axes[0, 0].legend(loc="best")
    fig.suptitle("Figure 6: leg forces for the four manoeuvres")
    save(fig, "fig6_forces")

    for key, num, second, title_a, title_b in (
            ("fig7_leg_mass", 7, "df", "a: leg forces with leg masses",
             "b: difference with - without leg masses"),
            ("fig8_com", 8, "f_com0", "a: leg forces, $r^* = [0, 0.3, 0.4]$ m",
             "b: leg forces, $r^* = 0$")):
        c = res.tables[key]
        fig, axes = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
        _plot_legs(axes[0], c["t"], c, "f", scale=1e-3)
        axes[0].set_title(title_a)
        axes[0].set_ylabel("leg force [kN]")
        scale, unit = (1.0, "N") if second == "df" else (1e-3, "kN")
        _plot_legs(axes[1], c["t"], c, second, scale=scale)
        axes[1].set_title(title_b)
        axes[1].set_ylabel(f"{'force difference' if second == 'df' else 'leg force'} [{unit}]")
        axes[1].set_xlabel("time t [s]")
        for ax in axes:
            ax.grid(alpha=0.3)
        axes[0].legend(loc="best")
        fig.suptitle(f"Figure {num}: RPH manoeuvre, " + ("effect of leg masses" if num == 7 else
                                                        "effect of the platform centre of mass"))
        save(fig, key)
    return files


def report_numbers(folder: str | Path) -> dict[str, float | dict]:
    """The report's key numbers, recomputed from the CSVs in ``folder``."""
    folder = Path(folder)
    f6 = read_csv_columns(folder / "fig6_forces.csv")
    f7 = read_csv_columns(folder / "fig7_leg_mass.csv")
    f8 = read_csv_columns(folder / "fig8_com.csv")
    peaks = {m: [float(np.abs(f6[f"{m}_f{i}"]).max()) for i in (1, 2, 3)] for m in MANOEUVRES}
    peak7 = max(float(np.abs(f7[f"f{i}"]).max()) for i in (1, 2, 3))
    mass_eff = max(float(np.abs(f7[f"df{i}"]).max()) for i in (1, 2, 3))
    com_eff = max(float(np.abs(f8[f"df{i}"]).max()) for i in (1, 2, 3))
    return {"peaks": peaks, "peak_rph": peak7, "leg_mass_effect_N": mass_eff,
            "leg_mass_effect_rel": mass_eff / peak7, "com_effect_N": com_eff,
            "com_effect_rel": com_eff / peak7}


def write_study(res: StudyResult, out: str | Path) -> list[Path]:
    """Write the CSVs, PNGs and ``report.md`` into ``out``; returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for key, cols in res.tables.items():
        write_table(out / f"{key}.csv", cols)
        files.append(out / f"{key}.csv")
    files += _figures(res, out)
    n = report_numbers(out)
    lines = ["# The paper's numerical study, reproduced by motionbase", "",
             "RPH manoeuvre with `T = 3 s` unless stated; forces by the NOC route (eq. 34).", "",
             "## Key numbers", "",
             "| quantity | value |", "| --- | --- |",
             f"| IK/FK agreement, direct route (max pose error) | {res.ikfk_error['direct']:.2e} |",
             f"| IK/FK agreement, paper's route (max pose error) | {res.ikfk_error['paper']:.2e} |",
             f"| IK/FK agreement of the rates, paper's route | {res.ikfk_error['paper_rates']:.2e} |",
             f"| NOC vs Pinocchio, largest leg-force difference, all manoeuvres | "
             f"{res.noc_vs_pinocchio:.2e} N |",
             f"| largest leg-mass effect (RPH) | {n['leg_mass_effect_N']:.1f} N = "
             f"{100 * n['leg_mass_effect_rel']:.2f} % of the peak {n['peak_rph']:.0f} N |",
             f"| largest centre-of-mass effect (RPH) | {n['com_effect_N']:.1f} N = "
             f"{100 * n['com_effect_rel']:.1f} % of the peak |", "",
             "## Peak leg force |f_i| per manoeuvre [N]", "",
             "| manoeuvre | leg 1 | leg 2 | leg 3 |", "| --- | --- | --- | --- |"]
    for m, p in n["peaks"].items():
        lines.append(f"| {m} | {p[0]:.1f} | {p[1]:.1f} | {p[2]:.1f} |")
    negligible = n["leg_mass_effect_rel"] < NEGLIGIBLE
    important = n["com_effect_rel"] > IMPORTANT
    lines += ["", "## The paper's conclusions, checked", "",
              f"- *Leg masses are negligible*: the 10 kg legs change the leg forces by at most "
              f"{100 * n['leg_mass_effect_rel']:.2f} % of the peak force. "
              f"**{'Holds' if negligible else 'Does not hold'}** (threshold {100 * NEGLIGIBLE:.0f} %).",
              f"- *The platform's centre of mass is important*: moving `r*` to `0` changes the leg "
              f"forces by up to {100 * n['com_effect_rel']:.1f} % of the peak. "
              f"**{'Holds' if important else 'Does not hold'}** (threshold {100 * IMPORTANT:.0f} %).", "",
              "## Figures", ""]
    for key in res.tables:
        lines += [f"![{key}]({key}.png)", f"Data: [{key}.csv]({key}.csv)", ""]
    report = out / "report.md"
    write_text_atomic(report, "\n".join(lines))
    return files + [report]
