"""Figures of a sweep: the Pareto front of peak force against excursion, and heatmaps of
any two swept parameters (PNG, matplotlib's Agg backend)."""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import numpy as np
import pyarrow as pa

__all__ = ["write_plots", "pareto_mask", "axis_label", "MAX_HEATMAPS"]

#: Heatmaps drawn at most (pairs of the first swept keys, in file order).
MAX_HEATMAPS = 15
_UNIT = {"surge": ("m", 1.0), "sway": ("m", 1.0), "heave": ("m", 1.0), "roll": ("deg", 180.0 / math.pi),
         "pitch": ("deg", 180.0 / math.pi), "yaw": ("deg", 180.0 / math.pi)}


def _axes(table: pa.Table) -> list[str]:
    """The machine's axes with an excursion column (heave, roll, pitch; surge .. yaw for a Stewart
    platform)."""
    return [a for a in _UNIT if f"{a}_excursion" in table.column_names]


def pareto_mask(cost: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Designs no other design beats on both (lower ``cost`` and higher ``gain``)."""
    cost, gain = np.asarray(cost, float), np.asarray(gain, float)
    ok = np.isfinite(cost) & np.isfinite(gain)
    mask = np.zeros(cost.size, dtype=bool)
    idx = np.flatnonzero(ok)
    order = idx[np.lexsort((-gain[idx], cost[idx]))]  # by cost, then the larger gain first
    best = -np.inf
    for i in order:
        if gain[i] > best:
            mask[i] = True
            best = gain[i]
    return mask


def _numpy(table: pa.Table, name: str) -> np.ndarray:
    col = table[name].to_numpy(zero_copy_only=False)
    return np.asarray(col, dtype=float)


def _slug(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", key).strip("_")


def write_plots(table: pa.Table, keys: list[str], folder: str | Path) -> list[Path]:
    """``pareto.png`` and ``heatmap_<key>__<key>.png`` per pair of swept keys into ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = [_pareto(plt, table, folder / "pareto.png")]
    for a, b in itertools.islice(itertools.combinations(keys, 2), MAX_HEATMAPS):
        written.append(_heatmap(plt, table, a, b, folder / f"heatmap_{_slug(a)}__{_slug(b)}.png"))
    if len(keys) == 1:
        written.append(_line(plt, table, keys[0], folder / f"line_{_slug(keys[0])}.png"))
    return written


def _pareto(plt, table: pa.Table, path: Path) -> Path:
    force = _numpy(table, "peak_force_N") / 1e3
    feasible = np.asarray(table["feasible"].to_numpy(zero_copy_only=False), dtype=bool)
    varying = []
    every = _axes(table)
    for axis in every:
        r = _numpy(table, f"{axis}_excursion")
        if np.isfinite(r).any() and np.nanmax(r) - np.nanmin(r) > 1e-9:
            varying.append(axis)
    shown = varying or every  # an axis no design changes says nothing
    cols = min(3, len(shown))
    rows = math.ceil(len(shown) / cols)
    fig, grid = plt.subplots(
        rows,
        cols,
        figsize=(5 * cols + 0.5, 4.4 * rows + 0.4),
        sharey=True,
        constrained_layout=True,
        squeeze=False,
    )
    axes = grid.ravel()
    for ax in axes[len(shown):]:
        ax.set_visible(False)
    for ax, axis in zip(axes, shown, strict=False):
        unit, scale = _UNIT[axis]
        reach = _numpy(table, f"{axis}_excursion") * scale
        ax.scatter(reach[~feasible], force[~feasible], s=8, c="#c8c8c8", label="infeasible", rasterized=True)
        ax.scatter(reach[feasible], force[feasible], s=10, c="#1f77b4", label="feasible", rasterized=True)
        fronts = [(pareto_mask(force, reach), "#555555", "--", "Pareto front, all designs")]
        if feasible.any():
            f, r = np.where(feasible, force, np.nan), np.where(feasible, reach, np.nan)
            fronts.append((pareto_mask(f, r), "crimson", "-", "Pareto front, feasible designs"))
        for mask, colour, style, label in fronts:
            if mask.any():
                order = np.argsort(reach[mask])
                ax.plot(
                    reach[mask][order],
                    force[mask][order],
                    style,
                    marker="o",
                    c=colour,
                    ms=4,
                    lw=1.5,
                    label=label,
                )
        ax.set_xlabel(f"{axis} excursion from neutral, both ways [{unit}]")
        ax.grid(alpha=0.3)
        ax.set_title(f"peak leg force against {axis} excursion")
    for row in grid:
        row[0].set_ylabel("peak |leg force| over the motions [kN]")
    axes[0].legend(loc="best", fontsize=9)
    same = [a for a in every if a not in shown]
    note = f"; the {' and '.join(same)} excursion is the same for every design" if same else ""
    fig.suptitle(f"{table.num_rows} designs, {int(feasible.sum())} feasible (every given limit holds){note}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _axis(values: np.ndarray, most: int = 40):
    """Where each design sits on a heatmap axis: ``(coord, edges, ticks, labels)``. Up to ``most``
    distinct values (a grid sweep) are categories, one cell each labelled by its value, so a
    2-level sweep over [300, 500] shows two cells marked 300 and 500, not a 200-600 axis;
    more values share ``most`` equal bins of their range."""
    u = np.unique(values[np.isfinite(values)])
    if u.size <= most:
        coord = np.searchsorted(u, values).astype(float)
        coord[~np.isfinite(values)] = np.nan
        step = max(1, int(math.ceil(u.size / 10)))
        ticks = np.arange(0, u.size, step)
        return coord, np.arange(u.size + 1) - 0.5, ticks, [f"{u[k]:.4g}" for k in ticks]
    edges = np.linspace(u[0], u[-1], most + 1)
    return values, edges, None, None


#: plain names and units of the schema's keys (heatmap and line axes)
_KEY_NAMES = {"gravity": ("gravity", "m/s²"), "base_side": ("base side s_b", "m"),
              "platform_side": ("platform side s_p", "m"), "heave_range": ("heave range", "m"),
              "mass": ("mass", "kg"), "com": ("centre of mass", "m"), "inertia": ("inertia", "kg m²"),
              "lower_mass": ("lower-link mass", "kg"), "upper_mass": ("upper-link mass", "kg"),
              "lower_com": ("lower-link centre of mass", "m"),
              "upper_com": ("upper-link centre of mass", "m"),
              "length_range": ("leg length range", "m"), "force_range": ("leg force range", "N"),
              "speed_max": ("leg speed limit", "m/s"), "diameter": ("leg diameter", "m"),
              "base_cone_deg": ("base cone", "deg"), "platform_cone_deg": ("platform cone", "deg"),
              "singular_cond": ("singular condition number", ""), "head": ("pilot's head", "m"),
              "base_radius": ("base joint radius r_b", "m"),
              "platform_radius": ("platform joint radius r_p", "m"),
              "base_half_angle_deg": ("base half-angle g_b", "deg"),
              "platform_half_angle_deg": ("platform half-angle g_p", "deg"), "neutral": ("neutral pose", "")}


def axis_label(key: str) -> str:
    """``platform.mass`` -> ``platform mass [kg]``; ``geometry.base_side`` -> ``base side s_b [m]``;
    an element of a vector key (``platform.com[1]``) keeps its index."""
    m = re.fullmatch(r"(?:(\w+)\.)?(\w+?)(\[[\d, ]+\])?", key)
    if not m:
        return key
    section, name, index = m.group(1), m.group(2), m.group(3) or ""
    plain, unit = _KEY_NAMES.get(name, (name.replace("_", " "), ""))
    if section == "platform" and name in ("mass", "com", "inertia"):
        plain = f"platform {plain}"
    return f"{plain}{index} [{unit}]" if unit else f"{plain}{index}"


def _cells(x, y, bx, by, value, flag):
    """Per cell of the bins: the smallest finite ``value`` (nan if none) and the mean ``flag``."""
    i = np.clip(np.searchsorted(bx, x, side="right") - 1, 0, bx.size - 2)
    j = np.clip(np.searchsorted(by, y, side="right") - 1, 0, by.size - 2)
    ok = np.isfinite(x) & np.isfinite(y)
    shape = (bx.size - 1, by.size - 1)
    low = np.full(shape, np.nan)
    np.fmin.at(low, (i[ok], j[ok]), value[ok])
    count, total = np.zeros(shape), np.zeros(shape)
    np.add.at(count, (i[ok], j[ok]), 1.0)
    np.add.at(total, (i[ok], j[ok]), flag[ok])
    with np.errstate(invalid="ignore", divide="ignore"):
        return low, np.where(count > 0, total / count, np.nan)


def _heatmap(plt, table: pa.Table, a: str, b: str, path: Path) -> Path:
    x, bx, tx, lx = _axis(_numpy(table, a))
    y, by, ty, ly = _axis(_numpy(table, b))
    force = _numpy(table, "peak_force_N") / 1e3
    feasible = np.asarray(table["feasible"].to_numpy(zero_copy_only=False), dtype=float)
    best, share = _cells(x, y, bx, by, force, feasible)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    extent = [bx[0], bx[-1], by[0], by[-1]]
    im = axes[0].imshow(best.T, origin="lower", extent=extent, aspect="auto", cmap="viridis")
    fig.colorbar(im, ax=axes[0], label="smallest peak |leg force| in the cell [kN]")
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    empty = [  # whole cells (a contour through the cell centres hatched only their inner parts)
        Rectangle((bx[i], by[j]), bx[i + 1] - bx[i], by[j + 1] - by[j])
        for i, j in zip(*np.nonzero(share == 0.0), strict=True)
    ]
    if empty:
        axes[0].add_collection(
            PatchCollection(empty, facecolor="none", edgecolor="k", linewidth=0, hatch="//")
        )
    axes[0].set_title("peak force (hatched: no feasible design in the cell)")
    im = axes[1].imshow(
        100 * share.T, origin="lower", extent=extent, aspect="auto", cmap="RdYlGn", vmin=0, vmax=100
    )
    fig.colorbar(im, ax=axes[1], label="feasible designs [%]")
    axes[1].set_title("share of the designs that are feasible")
    for ax in axes:
        ax.set_xlabel(axis_label(a))
        ax.set_ylabel(axis_label(b))
        if tx is not None:
            ax.set_xticks(tx, lx)
        if ty is not None:
            ax.set_yticks(ty, ly)
    fig.suptitle(f"{axis_label(a)} against {axis_label(b)} ({table.num_rows} designs; each cell over the "
                 "other swept keys)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _line(plt, table: pa.Table, key: str, path: Path) -> Path:
    x = _numpy(table, key)
    order = np.argsort(x)
    force = _numpy(table, "peak_force_N")[order] / 1e3
    feasible = np.asarray(table["feasible"].to_numpy(zero_copy_only=False), dtype=bool)[order]
    fig, ax = plt.subplots(figsize=(8, 4.8), constrained_layout=True)
    ax.plot(x[order], force, "-", c="#1f77b4", lw=1)
    ax.scatter(x[order][feasible], force[feasible], s=12, c="#1f77b4", label="feasible")
    ax.scatter(x[order][~feasible], force[~feasible], s=12, c="#c8c8c8", label="infeasible")
    ax.set_xlabel(axis_label(key))
    ax.set_ylabel("peak |leg force| over the motions [kN]")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
