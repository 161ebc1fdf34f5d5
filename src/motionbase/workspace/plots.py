"""Figures of the workspace: slices coloured by binding limit and by dexterity, force capability."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ._machine import compiled_part

__all__ = ["write_plots", "write_stewart_plots", "write_kind_plots", "binding_kinds", "LIMIT_KINDS",
           "SLICE_POINTS"]

#: Points per axis of each slice.
SLICE_POINTS = 181
_DEG = 180.0 / math.pi


def _slice(model: Any, axes: tuple[int, int], fixed: np.ndarray, ranges, n: int):
    """Poses (n, n, 3) on a plane of two task axes through ``fixed``, and their checks."""
    m = compiled_part(model.params, "margins")
    a = np.linspace(*ranges[0], n)
    b = np.linspace(*ranges[1], n)
    A, B = np.meshgrid(a, b, indexing="ij")
    X = np.broadcast_to(fixed, (n, n, 3)).copy()
    X[..., axes[0]], X[..., axes[1]] = A, B
    flat = X.reshape(-1, 3)
    c = m.check_poses(model, flat)
    det = m.type_ii_determinant(model, flat).reshape(n, n)
    return a, b, X, c.feasible.reshape(n, n), c.binding.reshape(n, n), c.cond.reshape(n, n), det


def _limit_colours(limits) -> dict:
    """A colour per pose limit name (matplotlib's tab20 in order, the viewer's too)."""
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    return {name: cmap(k % 20) for k, name in enumerate(limits)}


def _extent(a, b, sa, sb):
    return [a[0] * sa, a[-1] * sa, b[0] * sb, b[-1] * sb]


def _binding_panel(ax, a, b, feasible, binding, det, trh, colours, sa, sb, present, limits):
    from matplotlib.colors import to_rgba

    img = np.empty(feasible.shape + (4,))
    for k in np.unique(binding):
        c = np.array(to_rgba(colours[limits[k]]))
        img[binding == k] = c
    img[feasible] = to_rgba("#f4f4f4")
    present.update(limits[k] for k in np.unique(binding[~feasible]))
    ax.imshow(np.swapaxes(img, 0, 1), origin="lower", extent=_extent(a, b, sa, sb), aspect="auto",
              interpolation="nearest")
    A, B = np.meshgrid(a * sa, b * sb, indexing="ij")
    ax.contour(A, B, feasible.astype(float), levels=[0.5], colors="k", linewidths=1.2)
    if (det > 0).any() and (det < 0).any():
        ax.contour(A, B, det, levels=[0.0], colors="crimson", linewidths=1.8)
    if trh is not None and (trh > 0).any() and (trh < 0).any():
        ax.contour(A, B, trh, levels=[0.0], colors="royalblue", linewidths=1.6, linestyles="--")


def write_plots(model: Any, out: str | Path, n: int = SLICE_POINTS) -> list[Path]:
    """Write the workspace figures into folder ``out``; returns their paths.

    - ``roll_pitch_binding.png``: roll-pitch slices at the lowest, neutral and highest heave,
      inside the workspace light grey, outside coloured by the binding limit, with the
      type-II singularity ``det J_x = 0`` (red) and ``tr H = 0`` (blue dashes, where only the
      paper's FK route fails);
    - ``roll_pitch_condition.png``: the same slices coloured by ``log10 cond(J~)``;
    - ``heave_roll_binding.png``: the heave-roll slice at the neutral pitch;
    - ``force_capability.png``: at the neutral heave, the static leg force needed to hold
      each pose and (with ``legs.force_range``) the acceleration available per axis.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    m = compiled_part(model.params, "margins")
    limits = m.POSE_LIMITS
    colours = _limit_colours(limits)
    x0 = model.neutral
    lo, hi = model.params.heave_range
    span = hi - lo
    heaves = (lo + 0.02 * span, float(x0[0]), hi - 0.02 * span)
    ang = (-0.5 * math.pi * (1 - 1e-6), 0.5 * math.pi * (1 - 1e-6))

    def save(fig, name):
        path = out / f"{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        files.append(path)

    def legend(fig, present):
        handles = [Patch(color=colours[k], label=k) for k in limits if k in present]
        handles += [Patch(color="#f4f4f4", label="inside the workspace"),
                    plt.Line2D([], [], color="crimson", lw=1.8, label="type-II singularity (det $J_x$ = 0)"),
                    plt.Line2D([], [], color="royalblue", lw=1.6, ls="--",
                               label="tr H = 0 (paper's FK route only)")]
        fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False,
                   bbox_to_anchor=(0.5, -0.02))

    # roll-pitch slices: binding limit and condition number
    slices = []
    for h in heaves:
        a, b, X, feas, bind, cond, det = _slice(model, (1, 2), np.array([h, 0.0, 0.0]), (ang, ang), n)
        trh = m.trace_h(model, X.reshape(-1, 3)).reshape(n, n)
        slices.append((h, a, b, feas, bind, cond, det, trh))
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.4), sharey=True)
    present: set[str] = set()
    for ax, (h, a, b, feas, bind, _, det, trh) in zip(axes, slices, strict=True):
        _binding_panel(ax, a, b, feas, bind, det, trh, colours, _DEG, _DEG, present, limits)
        ax.plot(x0[1] * _DEG, x0[2] * _DEG, "k+", ms=12, mew=2)
        ax.set_title(f"heave h = {h:.3f} m")
        ax.set_xlabel("roll $\\phi$ [deg]")
    axes[0].set_ylabel("pitch $\\psi$ [deg]")
    fig.suptitle("Workspace: binding limit outside, + = neutral pose", y=1.0)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    legend(fig, present)
    save(fig, "roll_pitch_binding")

    fig, axes = plt.subplots(1, 3, figsize=(15, 5), sharey=True)
    lc_max = math.log10(model.params.singular_cond)
    for ax, (h, a, b, feas, _, cond, _, _) in zip(axes, slices, strict=True):
        A, B = np.meshgrid(a * _DEG, b * _DEG, indexing="ij")
        im = ax.pcolormesh(A, B, np.log10(np.minimum(cond, 1e6)), cmap="viridis", vmin=0.0,
                           vmax=max(lc_max, 0.5), shading="auto")
        ax.contour(A, B, feas.astype(float), levels=[0.5], colors="w", linewidths=1.5)
        ax.plot(x0[1] * _DEG, x0[2] * _DEG, "w+", ms=12, mew=2)
        ax.set_title(f"heave h = {h:.3f} m")
        ax.set_xlabel("roll $\\phi$ [deg]")
    axes[0].set_ylabel("pitch $\\psi$ [deg]")
    fig.colorbar(im, ax=axes, shrink=0.9,
                 label=f"log10 cond($\\tilde J$), L = {model.characteristic_length:.3f} m "
                       f"(singular above {lc_max:.1f})")
    fig.suptitle("Dexterity: condition number of the homogeneous task Jacobian; white = workspace boundary")
    save(fig, "roll_pitch_condition")

    # heave-roll slice at the neutral pitch
    hr = (lo - 0.1 * span, hi + 0.1 * span)
    a, b, X, feas, bind, cond, det = _slice(model, (1, 0), np.array([0.0, 0.0, x0[2]]), (ang, hr), n)
    fig, ax = plt.subplots(figsize=(8, 5.8))
    present = set()
    trh = m.trace_h(model, X.reshape(-1, 3)).reshape(n, n)
    _binding_panel(ax, a, b, feas, bind, det, trh, colours, _DEG, 1.0, present, limits)
    ax.plot(x0[1] * _DEG, x0[0], "k+", ms=12, mew=2)
    ax.set_xlabel("roll $\\phi$ [deg]")
    ax.set_ylabel("heave h [m]")
    ax.set_title(f"Heave-roll slice at pitch $\\psi$ = {x0[2] * _DEG:.1f} deg")
    fig.tight_layout(rect=(0, 0.07, 1, 1))  # room for the two legend rows, no more
    legend(fig, present)
    save(fig, "heave_roll_binding")

    # force capability at the neutral heave
    h, a, b, feas, bind, cond, det, trh = slices[1]
    A, B = np.meshgrid(a, b, indexing="ij")
    X = np.stack([np.full(A.size, h), A.ravel(), B.ravel()], -1)
    f0, amin, amax = compiled_part(model.params, "envelope").capability_arrays(model, X[feas.ravel()])
    has_force = np.isfinite(model.lim[m._FLO]) or np.isfinite(model.lim[m._FHI])
    rows = 3 if has_force else 1
    fig, axes = plt.subplots(rows, 3, figsize=(15, 4.6 * rows), squeeze=False)

    from matplotlib.colors import TwoSlopeNorm

    # zoom on the workspace: its bounding box and a tenth more on each side
    ia, ib = np.flatnonzero(feas.any(axis=1)), np.flatnonzero(feas.any(axis=0))
    pad_a, pad_b = 0.1 * (a[ia[-1]] - a[ia[0]]) + 1e-3, 0.1 * (b[ib[-1]] - b[ib[0]]) + 1e-3
    box = ((a[ia[0]] - pad_a) * _DEG, (a[ia[-1]] + pad_a) * _DEG,
           (b[ib[0]] - pad_b) * _DEG, (b[ib[-1]] + pad_b) * _DEG)

    def panel(ax, values, title, label, cmap):
        grid = np.full(feas.shape, np.nan)
        grid[feas] = values
        lo_v, hi_v = np.nanmin(values), np.nanmax(values)
        norm = TwoSlopeNorm(0.0, lo_v, hi_v) if lo_v < 0 < hi_v and cmap == "coolwarm" else None
        im = ax.pcolormesh(A * _DEG, B * _DEG, grid, cmap=cmap, shading="auto", norm=norm)
        ax.contour(A * _DEG, B * _DEG, feas.astype(float), levels=[0.5], colors="k", linewidths=1.0)
        ax.set_xlim(box[0], box[1])
        ax.set_ylim(box[2], box[3])
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("roll $\\phi$ [deg]")
        ax.set_ylabel("pitch $\\psi$ [deg]")
        fig.colorbar(im, ax=ax, label=label)

    for i in range(3):
        panel(axes[0, i], f0[:, i] / 1e3, f"static force of leg {i + 1} to hold the pose (+ push)", "kN",
              "coolwarm")
    if has_force:
        units = (("heave", "m/s$^2$", 1.0), ("roll", "deg/s$^2$", _DEG), ("pitch", "deg/s$^2$", _DEG))
        for j, (axis, unit, s) in enumerate(units):
            panel(axes[1, j], amax[:, j] * s, f"largest {axis} acceleration at rest", unit, "viridis")
            panel(axes[2, j], amin[:, j] * s, f"most negative {axis} acceleration at rest", unit, "viridis_r")
    fig.suptitle(f"Force capability at heave h = {h:.3f} m"
                 + ("" if has_force else " (no legs.force_range given: static forces only)"))
    fig.tight_layout()
    save(fig, "force_capability")
    return files


#: The kinds of pose limit (docs/model.md: the first word of a limit's name), what the figures of a
#: machine with many legs colour by (one colour each: its per-leg names are too many to tell)
LIMIT_KINDS = ("heave_range", "attitude_range", "length_range", "base_cone", "platform_cone",
               "interference", "singular")
#: the old name of :data:`LIMIT_KINDS` (the Stewart platform's drawings were the first to use them)
STEWART_KINDS = LIMIT_KINDS


def binding_kinds(params: Any, X: np.ndarray) -> np.ndarray:
    """Per pose of ``X`` (N, n): the index of the binding limit in the machine's ``LIMIT_KINDS`` (its
    part ``workspace``), -1 where every limit holds."""
    return compiled_part(params, "workspace").binding_kinds(params, X)


#: the old name of :func:`binding_kinds`
stewart_binding_kinds = binding_kinds


def _kind_slice(params: Any, axes: tuple[int, int], fixed: np.ndarray, ranges, n: int):
    """Poses on a plane of two of the pose coordinates through ``fixed``: the binding kind
    (:func:`binding_kinds`, -1 inside) and the machine's singular determinant (zero at its type-II
    singularities)."""
    ws = compiled_part(params, "workspace")
    a, b = np.linspace(*ranges[0], n), np.linspace(*ranges[1], n)
    A, B = np.meshgrid(a, b, indexing="ij")
    k = len(fixed)
    X = np.broadcast_to(fixed, (n, n, k)).copy()
    X[..., axes[0]], X[..., axes[1]] = A, B
    flat = X.reshape(-1, k)
    kind = ws.binding_kinds(params, flat)
    det = ws.singular_determinant(params, flat)
    return a, b, kind.reshape(n, n), det.reshape(n, n)


#: the old name of :func:`_kind_slice`
_stewart_slice = _kind_slice


def write_stewart_plots(sp: Any, out: str | Path, n: int = 121) -> list[Path]:
    """:func:`write_kind_plots` (the old name: the Stewart platform's figures were the first)."""
    return write_kind_plots(sp, out, n)


def write_kind_plots(sp: Any, out: str | Path, n: int = 121) -> list[Path]:
    """The workspace figures of a six-axis machine (its axes ``surge, sway, heave, roll, pitch, yaw``, the
    part ``workspace``'s ``AXES``) into folder ``out``, the other DOF at neutral in each:

    - ``roll_pitch_binding.png``: roll-pitch slices at neutral heave and 60 % of the way to either end of
      the heave excursion;
    - ``surge_sway_binding.png``: surge-sway slices at yaw -15, 0 and +15 deg (or at 60 % of the way to
      either end of the yaw excursion, where that is nearer);
    - ``heave_yaw_binding.png``: the heave-yaw slice;

    inside the workspace light grey, outside coloured by the kind of the binding limit (the part's
    ``LIMIT_KINDS``), the type-II singularity (the part's ``singular_determinant``, the Stewart
    platform's ``det J_w``) in red where the slice meets it, + the neutral pose. Each axis spans 2.5
    times the larger excursion of that DOF alone (the part's ``excursions``) each way."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    ws = compiled_part(sp, "workspace")
    kinds = ws.LIMIT_KINDS
    who = compiled_part(sp, "motion").SHORT   # the machine, as its messages name it
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cmap = matplotlib.colormaps["tab10"]
    colours = ["#f4f4f4"] + [cmap(k) for k in range(len(kinds))]
    x0 = sp.neutral_pose
    lo, hi = sp.heave_range
    files: list[Path] = []
    names = ws.AXES
    ex = ws.excursions(sp)
    top = (np.inf, np.inf, np.inf, 0.5 * math.pi * (1 - 1e-6), 0.5 * math.pi * (1 - 1e-6), math.pi)

    def span_of(j):
        reach = 2.5 * max(abs(v - x0[j]) for v in ex[names[j]]["excursion"])
        return (max(x0[j] - reach, -top[j]), min(x0[j] + reach, top[j]))

    def panel(ax, a, b, kind, det, sa, sb, present):
        present.update(int(k) for k in np.unique(kind) if k >= 0)
        ax.imshow((kind + 1).T, origin="lower", extent=_extent(a, b, sa, sb), aspect="auto",
                  interpolation="nearest", cmap=ListedColormap(colours), vmin=-0.5, vmax=len(colours) - 0.5)
        A, B = np.meshgrid(a * sa, b * sb, indexing="ij")
        ax.contour(A, B, (kind < 0).astype(float), levels=[0.5], colors="k", linewidths=1.2)
        if (det > 0).any() and (det < 0).any():
            ax.contour(A, B, det, levels=[0.0], colors="crimson", linewidths=1.8)

    def finish(fig, present, name):
        handles = [Patch(color=colours[k + 1], label=kinds[k]) for k in sorted(present)]
        handles += [Patch(color=colours[0], label="inside the workspace"),
                    plt.Line2D([], [], color="crimson", lw=1.8, label="type-II singularity (det $J_w$ = 0)")]
        fig.tight_layout(rect=(0, 0.1, 1, 1))
        fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=8, frameon=False,
                   bbox_to_anchor=(0.5, -0.01))
        path = out / f"{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        files.append(path)

    span = hi - lo
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.4), sharey=True)
    present: set[int] = set()
    e_lo, e_hi = ex["heave"]["excursion"]
    for ax, h in zip(axes, (x0[2] + 0.6 * (e_lo - x0[2]), float(x0[2]), x0[2] + 0.6 * (e_hi - x0[2])),
                     strict=True):
        fixed = x0.copy()
        fixed[2] = h
        a, b, kind, det = _kind_slice(sp, (3, 4), fixed, (span_of(3), span_of(4)), n)
        panel(ax, a, b, kind, det, _DEG, _DEG, present)
        ax.plot(x0[3] * _DEG, x0[4] * _DEG, "k+", ms=12, mew=2)
        ax.set_title(f"heave z = {h:.3f} m")
        ax.set_xlabel("roll [deg]")
    axes[0].set_ylabel("pitch [deg]")
    fig.suptitle(f"Workspace of {who}, roll-pitch: binding limit outside (surge, sway, yaw at neutral)",
                 y=1.0)
    finish(fig, present, "roll_pitch_binding")

    fig, axes = plt.subplots(1, 3, figsize=(15, 5.4), sharey=True)
    present = set()
    y_lo, y_hi = ex[names[5]]["excursion"]   # 15 deg, or 60 % of a smaller yaw excursion: inside it
    step = min(15.0, 0.6 * math.degrees(min(x0[5] - y_lo, y_hi - x0[5])))
    for ax, yaw in zip(axes, (-step, 0.0, step), strict=True):
        fixed = x0.copy()
        fixed[5] = x0[5] + math.radians(yaw)
        a, b, kind, det = _kind_slice(sp, (0, 1), fixed, (span_of(0), span_of(1)), n)
        panel(ax, a, b, kind, det, 1.0, 1.0, present)
        ax.plot(x0[0], x0[1], "k+", ms=12, mew=2)
        ax.set_title(f"yaw {math.degrees(fixed[5]):+.0f} deg")
        ax.set_xlabel("surge [m]")
    axes[0].set_ylabel("sway [m]")
    fig.suptitle(f"Workspace of {who}, surge-sway at neutral heave: binding limit outside", y=1.0)
    finish(fig, present, "surge_sway_binding")

    fig, ax = plt.subplots(figsize=(8, 5.8))
    present = set()
    heaves = (lo - 0.1 * span, hi + 0.1 * span)
    a, b, kind, det = _kind_slice(sp, (5, 2), x0, (span_of(5), heaves), n)
    panel(ax, a, b, kind, det, _DEG, 1.0, present)
    ax.plot(x0[5] * _DEG, x0[2], "k+", ms=12, mew=2)
    ax.set_xlabel("yaw [deg]")
    ax.set_ylabel("heave z [m]")
    ax.set_title(f"Workspace of {who}, heave-yaw (surge, sway, roll, pitch at neutral)")
    finish(fig, present, "heave_yaw_binding")
    return files
