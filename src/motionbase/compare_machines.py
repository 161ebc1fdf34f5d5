"""Two machines side by side: the paper's 3-DOF machine (``rph3``) and the Stewart platform
(``stewart6``), or any two parameter files, on the same numbers.

Per machine: actuators, moving mass (platform and every leg link), the datasheet table (excursion of
each axis alone from neutral, and at neutral the largest speed the leg speed limit allows along it
and the acceleration interval the leg force range allows), the volume of the heave-roll-pitch slice
of its workspace (both machines have those three; Monte Carlo on 200,000 poses), the homogeneous
Jacobian's condition number at neutral and the nearest type-II singularity (its homogeneous
distance from neutral, :func:`motionbase.workspace.singularity.singularities` and
:func:`motionbase.machines.stewart6.workspace.nearest_singularity`); peak and RMS leg force and power
on the same standard manoeuvres (about each machine's neutral pose: heave +-0.1 m, roll and pitch
+-15 deg, cycloidal over 3 s as the paper's, and all three at once); and on the same flights each
machine's optimal cueing (:mod:`motionbase.cueing.mpc`, constant prediction: the algorithm both
machines run) with the perceived error per channel (:mod:`motionbase.cueing.compare`) and the share
of the workspace used.

The Stewart platform's outputs are checked offline against all its limits (its poses by the
workspace's checks, its leg speeds through the Jacobian, its leg forces on every 10th sample); the
paper's machine's go through its guard as in ``cue``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .cueing.perception import CHANNELS

__all__ = ["MachineSpec", "load_machine", "datasheet", "standard_manoeuvre", "manoeuvre_costs",
           "flight_fidelity", "compare", "write_comparison"]

_MANOEUVRES = {"heave": (0.1, 0.0, 0.0), "roll": (0.0, math.radians(15), 0.0),
               "pitch": (0.0, 0.0, math.radians(15)), "rph": (0.1, math.radians(15), math.radians(15))}


@dataclass(frozen=True)
class MachineSpec:
    """A parameter file read as its machine: ``kind`` (``rph3`` or ``stewart6``), ``params`` (a
    :class:`~motionbase.params.Parameters` or a
    :class:`~motionbase.machines.stewart6.StewartParameters`), ``name`` (the file's)."""

    kind: str
    params: Any
    name: str

    @property
    def dof_names(self) -> tuple[str, ...]:
        from .machines.stewart6 import DOF_NAMES

        return DOF_NAMES if self.kind == "stewart6" else ("heave", "roll", "pitch")

    @property
    def shared(self):
        return self.params.shared if self.kind == "stewart6" else self.params


def load_machine(path: str | None) -> MachineSpec:
    """A parameter file (``None``: the paper's machine with the defaults) as a :class:`MachineSpec`."""
    from .machines.stewart6 import load_stewart
    from .params import load_params, machine_of

    if machine_of(path) == "stewart6":
        return MachineSpec("stewart6", load_stewart(path), Path(path).name)
    return MachineSpec("rph3", load_params(path), Path(path).name if path else "defaults")


# ---------------------------------------------------------------------------- per-machine numbers
def _forces(spec: MachineSpec, x, dx, ddx) -> np.ndarray:
    if spec.kind == "stewart6":
        from .machines.stewart6 import leg_forces_many

        return leg_forces_many(spec.params, x, dx, ddx)
    from .machines.rph3 import fast

    return fast.leg_forces_batch(fast.build_model(spec.params), x, dx, ddx)


def _leg_rates(spec: MachineSpec, x, dx) -> np.ndarray:
    if spec.kind == "stewart6":
        from .machines.stewart6 import jacobian

        return np.array([jacobian(spec.params, a) @ b for a, b in zip(x, dx, strict=True)])
    from .machines.rph3.kinematics import inverse_kinematics

    return inverse_kinematics(spec.params, x, dx).dq


def datasheet(spec: MachineSpec) -> dict:
    """Actuators, moving mass, per axis excursion / speed / acceleration at neutral, slice volume,
    condition number at neutral (module docstring)."""
    P = spec.shared
    legs = 6 if spec.kind == "stewart6" else 3
    out: dict = {"machine": spec.kind, "file": spec.name, "actuators": legs,
                 "moving_mass_kg": P.platform_mass + legs * (P.lower_mass + P.upper_mass),
                 "axes": {}}
    x0 = np.array(spec.params.neutral_pose, float)
    if spec.kind == "stewart6":
        from .machines.stewart6 import jacobian, leg_forces
        from .machines.stewart6.workspace import envelope, excursions, inside_batch

        exc = {k: {"excursion": v["excursion"], "excursion_limited_by": v["limited_by"]}
               for k, v in excursions(spec.params).items()}
        env = envelope(spec.params)
        J = jacobian(spec.params, x0)
        f0 = leg_forces(spec.params, x0)
        L = spec.params.platform_radius

        def inside(h, r, p):
            X = np.zeros((h.size, 6)) + x0
            X[:, 2] += h
            X[:, 3] += r
            X[:, 4] += p
            return inside_batch(spec.params, X)
    else:
        from .machines.rph3.kinematics import task_jacobian
        from .workspace import build_workspace, check_poses, envelope
        from .workspace import excursions as exc3

        model = build_workspace(spec.params)
        exc = exc3(model)
        exc = {k: exc[k] for k in ("heave", "roll", "pitch")}
        env = envelope(model, x0)
        J = task_jacobian(spec.params, x0[None])[0]
        f0 = np.asarray(env["static_forces_N"])
        L = P.characteristic_length

        def inside(h, r, p):
            return check_poses(model, np.stack([x0[0] + h, x0[1] + r, x0[2] + p], 1)).feasible
    for j, name in enumerate(spec.dof_names):
        rad = spec.kind == "stewart6" and j >= 3 or spec.kind == "rph3" and j >= 1
        lo, hi = exc[name]["excursion"]
        row = {"unit": "rad" if rad else "m", "excursion": [lo - x0[j], hi - x0[j]],
               "limited_by": list(exc[name]["excursion_limited_by"])}
        # each machine's own envelope at neutral (workspace.envelope, stewart6.workspace.envelope)
        row["speed_max"] = env[name]["velocity_max"]
        row["acceleration"] = env[name]["acceleration"]
        out["axes"][name] = row
    # heave-roll-pitch slice: Monte Carlo in a box that holds it
    rng = np.random.default_rng(11)
    m = 200_000
    box = np.array([0.5, math.radians(60), math.radians(60)])
    s = rng.uniform(-1, 1, (m, 3)) * box
    ok = inside(s[:, 0], s[:, 1], s[:, 2])
    out["hrp_slice_volume_m_rad2"] = float(ok.mean() * np.prod(2 * box))
    Jh = J.copy()
    Jh[:, (3 if spec.kind == "stewart6" else 1):] /= L
    sv = np.linalg.svd(Jh, compute_uv=False)
    out["condition_at_neutral"] = float(sv[0] / sv[-1])
    out["static_leg_force_N"] = [float(v) for v in f0]
    # the nearest type-II singularity in each machine's homogeneous metric (L: r_p; the paper's
    # machine's characteristic length)
    if spec.kind == "stewart6":
        from .machines.stewart6.workspace import nearest_singularity

        hit = nearest_singularity(spec.params)
    else:
        from .workspace.singularity import singularities

        hit = singularities(model)["type_ii"]
    out["nearest_singularity"] = (None if hit is None else
                                  {"distance_m": hit["distance_m"], "pose": hit["pose"],
                                   "characteristic_length_m": float(L)})
    return out


def standard_manoeuvre(spec: MachineSpec, name: str, samples: int = 301, period: float = 3.0):
    """``t, x, dx, ddx`` of a standard manoeuvre (module docstring) about the machine's neutral pose:
    heave, roll and pitch offsets on the paper's cycloid from ``-A`` to ``+A``."""
    from .trajectory import cycloid

    t = np.linspace(0.0, period, samples)
    c, dc, ddc = cycloid(t, period)
    a = np.array(_MANOEUVRES[name])
    axes = [2, 3, 4] if spec.kind == "stewart6" else [0, 1, 2]
    n = len(spec.dof_names)
    x = np.tile(np.asarray(spec.params.neutral_pose, float), (samples, 1))
    dx, ddx = np.zeros((samples, n)), np.zeros((samples, n))
    x[:, axes] += (2 * c - 1)[:, None] * a
    dx[:, axes], ddx[:, axes] = 2 * dc[:, None] * a, 2 * ddc[:, None] * a
    return t, x, dx, ddx


def manoeuvre_costs(spec: MachineSpec, samples: int = 301, period: float = 3.0) -> dict:
    """Per standard manoeuvre: peak and RMS leg force (N), peak leg speed (m/s) and peak total power
    (W, sum of f_i dq_i, positive out of the actuators)."""
    out = {}
    for name in _MANOEUVRES:
        _, x, dx, ddx = standard_manoeuvre(spec, name, samples, period)
        f = _forces(spec, x, dx, ddx)
        dq = _leg_rates(spec, x, dx)
        p = (f * dq).sum(1)
        if spec.kind == "stewart6":
            from .machines.stewart6.workspace import inside_batch

            inside = bool(inside_batch(spec.params, x).all())
        else:
            from .workspace import build_workspace, check_poses

            inside = bool(check_poses(build_workspace(spec.params), x).feasible.all())
        out[name] = {"peak_force_N": float(np.abs(f).max()), "rms_force_N": float(np.sqrt((f**2).mean())),
                     "peak_speed_m_s": float(np.abs(dq).max()), "peak_power_W": float(np.abs(p).max()),
                     "inside_workspace": inside}
    return out


def _fidelity(spec: MachineSpec, res, cs) -> dict:
    """Per channel the perceived error of a cued flight ``res``, its total, the peak offset per axis,
    peak leg speed and force, and whether every limit held."""
    from .cueing.compare import perceived_error

    if spec.kind == "stewart6":
        from .machines.stewart6.cockpit import simulated_cues
        from .machines.stewart6.workspace import inside_batch

        f_sim, w_sim = simulated_cues(spec.params, res.x, res.dx, res.ddx)
        poses_ok = bool(inside_batch(spec.params, res.x).all())
    else:
        from .cueing.cockpit import simulated_cues
        from .workspace import build_workspace, check_motion

        f_sim, w_sim = simulated_cues(spec.params, res.x, res.dx, res.ddx)
        poses_ok = not check_motion(build_workspace(spec.params), res.x, res.dx, res.ddx)[0]
    err, P_air, P_sim = perceived_error(res.t, res.f_in, res.omega_in, f_sim, w_sim, cs.thresholds,
                                        res.tail_from, spec.shared.gravity)
    dq = _leg_rates(spec, res.x, res.dx)
    every = slice(None, None, 10)
    f = _forces(spec, res.x[every], res.dx[every], res.ddx[every])
    P = spec.shared
    ok = poses_ok
    if P.speed_max is not None:
        ok &= bool(np.abs(dq).max() <= P.speed_max * (1 + 1e-9))
    if P.force_range is not None:
        ok &= bool(f.min() >= P.force_range[0] and f.max() <= P.force_range[1])
    x0 = np.array(spec.params.neutral_pose)
    n = res.tail_from
    return {"channels": {c: float(err[j]) for j, c in enumerate(CHANNELS)}, "total": float(err.sum()),
            "peak_offset": {d: float(np.abs(res.x[:, j] - x0[j]).max())
                            for j, d in enumerate(spec.dof_names)},
            "peak_leg_speed_m_s": float(np.abs(dq).max()), "peak_leg_force_N": float(np.abs(f).max()),
            "within_limits": bool(ok), "_P": (res.t[:n], P_air[:n], P_sim[:n]), "share_used": {}}


#: the cueing algorithms each machine is flown with; its best (lowest total) is its fidelity
FIDELITY_ALGORITHMS = ("classical", "mpc")


def flight_fidelity(spec: MachineSpec, flight, settings=None, algorithms=FIDELITY_ALGORITHMS) -> dict:
    """The flight cued by each of ``algorithms`` (the classical washout, then the guard; the MPC with
    constant prediction: :func:`motionbase.cueing.compare.cue_with`): the best one's perceived error
    per channel (RMS over the threshold), its total, the largest share of each axis' excursion used,
    peak leg speed and force, and whether every limit held; ``algorithm`` names it and ``totals``
    gives every algorithm's total (``solve_p99_ms`` and ``failures``: the MPC's)."""
    from .cueing.compare import cue_with
    from .cueing.mpc import MPCSettings
    from .cueing.washout import CueingSettings

    cs = CueingSettings() if settings is None else settings
    runs = {}
    for alg in algorithms:
        res, info = cue_with(alg, spec.params, flight, cs, MPCSettings())
        runs[alg] = (_fidelity(spec, res, cs), info)
    best = min(runs, key=lambda a: runs[a][0]["total"])
    out = dict(runs[best][0])
    out["algorithm"] = best
    out["totals"] = {a: runs[a][0]["total"] for a in runs}
    out["within_limits_all"] = all(r[0]["within_limits"] for r in runs.values())
    mpc = runs.get("mpc", (None, {}))[1]
    out["solve_p99_ms"] = mpc.get("solve_ms", {}).get("p99")
    out["failures"] = mpc.get("failures")
    return out


def compare(specs: list[MachineSpec], flights: dict) -> dict:
    """Everything of the module docstring for each machine, and a plain-language summary."""
    out = {"machines": []}
    for spec in specs:
        sheet = datasheet(spec)
        entry = {"datasheet": sheet, "manoeuvres": manoeuvre_costs(spec), "flights": {}}
        for name, fl in flights.items():
            fid = flight_fidelity(spec, fl)
            fid["share_used"] = {n: fid["peak_offset"][n] / max(abs(v) for v in sheet["axes"][n]["excursion"])
                             for n in spec.dof_names}
            entry["flights"][name] = fid
        out["machines"].append(entry)
    out["summary"] = summary(out)
    return out


def summary(result: dict) -> list[str]:
    """What the 3-DOF machine gives up and what it saves against the other, in plain words."""
    ms = result["machines"]
    if len(ms) != 2:
        return []
    a, b = ms
    da, db = a["datasheet"], b["datasheet"]
    lines = []
    names = f"{da['machine']} ({da['file']})", f"{db['machine']} ({db['file']})"
    lines.append(f"{names[0]} has {da['actuators']} actuators and {da['moving_mass_kg']:.0f} kg moving; "
                 f"{names[1]} has {db['actuators']} and {db['moving_mass_kg']:.0f} kg.")
    missing = [n for n in db["axes"] if n not in da["axes"]]
    if missing:
        lines.append(f"{names[0]} has no {', '.join(missing)}: those cues come only from tilt, "
                     "or not at all.")
    for axis in ("heave", "roll", "pitch"):
        ea = da["axes"][axis]["excursion"]
        eb = db["axes"][axis]["excursion"]
        unit, s = ("m", 1.0) if axis == "heave" else ("deg", 180 / math.pi)
        lines.append(f"{axis}: {names[0]} {ea[0] * s:+.3g}/{ea[1] * s:+.3g} {unit}, "
                     f"{names[1]} {eb[0] * s:+.3g}/{eb[1] * s:+.3g} {unit}.")
    lines.append(f"heave-roll-pitch slice of the workspace: {da['hrp_slice_volume_m_rad2']:.4g} against "
                 f"{db['hrp_slice_volume_m_rad2']:.4g} m rad^2.")
    both = [n for n in ("rph", "roll", "pitch", "heave")
            if a["manoeuvres"][n]["inside_workspace"] and b["manoeuvres"][n]["inside_workspace"]]
    if both:
        man = both[0]
        fa, fb = a["manoeuvres"][man], b["manoeuvres"][man]
        lines.append(f"on the {man} manoeuvre (the largest both machines can fly) the peak leg force is "
                     f"{fa['peak_force_N'] / 1e3:.2f} kN against {fb['peak_force_N'] / 1e3:.2f} kN, the peak "
                     f"power {fa['peak_power_W'] / 1e3:.2f} against {fb['peak_power_W'] / 1e3:.2f} kW.")
    for name in a["flights"]:
        ta, tb = a["flights"][name]["total"], b["flights"][name]["total"]
        ca, cb = a["flights"][name]["channels"], b["flights"][name]["channels"]
        worse = [c for c in CHANNELS if ca[c] > 1.05 * cb[c]]
        tail = f"; worse on {', '.join(worse)}" if worse else ""
        alg_a, alg_b = a["flights"][name]["algorithm"], b["flights"][name]["algorithm"]
        lines.append(f"{name}: total perceived error {ta:.2f} ({alg_a}) against {tb:.2f} ({alg_b}), "
                     f"each machine's best cueing ({100 * (ta - tb) / tb:+.0f} %){tail}.")
    return lines


def write_comparison(specs: list[MachineSpec], flights: dict, folder: str | Path) -> tuple[dict, list[Path]]:
    """:func:`compare` into ``folder``: ``comparison.json``, ``summary.md`` and figures of the
    excursions and of each flight's perceived motion on both machines."""
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .figures import figure_saver
    from .tables import write_text_atomic

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    result = compare(specs, flights)
    files = []

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(w) for k, w in v.items() if not str(k).startswith("_")}
        if isinstance(v, list):
            return [clean(w) for w in v]
        return v

    path = folder / "comparison.json"
    write_text_atomic(path, json.dumps(clean(result), indent=2) + "\n")
    files.append(path)
    path = folder / "summary.md"
    write_text_atomic(path, markdown(result) + "\n")
    files.append(path)
    # excursions side by side
    from .machines.stewart6 import DOF_NAMES

    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for k, entry in enumerate(result["machines"]):
        d = entry["datasheet"]
        lin = [n for n in DOF_NAMES[:3]]
        ang = [n for n in DOF_NAMES[3:]]
        for axis_set, a, s, unit in ((lin, ax[0], 1.0, "m"), (ang, ax[1], 180 / math.pi, "deg")):
            pos = np.arange(len(axis_set)) + (k - 0.5) * 0.38
            lo = [d["axes"][n]["excursion"][0] * s if n in d["axes"] else 0.0 for n in axis_set]
            hi = [d["axes"][n]["excursion"][1] * s if n in d["axes"] else 0.0 for n in axis_set]
            a.bar(pos, np.array(hi) - np.array(lo), 0.36, bottom=lo, color=f"C{k}",
                  label=f"{d['machine']} ({d['file']})")
            a.set_xticks(np.arange(len(axis_set)), axis_set)
            a.set_ylabel(f"excursion from neutral [{unit}]")
            a.axhline(0, color="0.5", lw=0.8)
    for a in ax:   # bars drawn from a bottom are not autoscaled below it: set the range from the data
        lows = [p.get_y() for p in a.patches] + [0.0]
        highs = [p.get_y() + p.get_height() for p in a.patches] + [0.0]
        span = max(highs) - min(lows)
        a.set_ylim(min(lows) - 0.08 * span, max(highs) + 0.08 * span)
    ax[0].legend(fontsize=8)
    fig.suptitle("Each axis alone from the neutral pose (no bar: the machine has no such axis)")
    figure_saver(folder, files, dpi=90)(fig, "excursions")
    save_small = figure_saver(folder, files, dpi=80)
    for name in flights:
        fig, axes = plt.subplots(6, 1, figsize=(12, 13), sharex=True)
        for k, entry in enumerate(result["machines"]):
            t, Pa, Ps = entry["flights"][name]["_P"]
            lab = f"{entry['datasheet']['machine']} (error {entry['flights'][name]['total']:.2f})"
            for j, c in enumerate(CHANNELS):
                s = 1.0 if j < 3 else 180 / math.pi
                if k == 0:
                    axes[j].plot(t, Pa[:, j] * s, color="0.3", lw=1.1, label="aircraft")
                axes[j].plot(t, Ps[:, j] * s, color=f"C{k}", lw=0.9, label=lab)
                axes[j].set_ylabel(f"perceived {c} [{'m/s$^2$' if j < 3 else 'deg/s'}]")
        axes[0].legend(fontsize=8, loc="upper right")
        axes[-1].set_xlabel("time [s]")
        algs = ", ".join(f"{e['datasheet']['machine']}: {e['flights'][name]['algorithm']}"
                         for e in result["machines"])
        fig.suptitle(f"{name}: what the pilot perceives on each machine (its best cueing; {algs})")
        save_small(fig, f"perceived_{name}")
    return clean(result), files


def markdown(result: dict) -> str:
    """The comparison as Markdown tables and the summary."""
    ms = result["machines"]
    heads = [f"{m['datasheet']['machine']} ({m['datasheet']['file']})" for m in ms]
    out = ["| | " + " | ".join(heads) + " |", "| --- |" + " --- |" * len(ms)]

    def row(label, vals):
        out.append(f"| {label} | " + " | ".join(vals) + " |")

    row("actuators", [str(m["datasheet"]["actuators"]) for m in ms])
    row("moving mass", [f"{m['datasheet']['moving_mass_kg']:.0f} kg" for m in ms])
    from .machines.stewart6 import DOF_NAMES

    for axis in DOF_NAMES:
        vals = []
        for m in ms:
            a = m["datasheet"]["axes"].get(axis)
            if a is None:
                vals.append("—")
                continue
            s, u = (1.0, "m") if a["unit"] == "m" else (180 / math.pi, "°")
            text = f"{a['excursion'][0] * s:+.3g} / {a['excursion'][1] * s:+.3g} {u}"
            if a["speed_max"] is not None:
                text += f"; ≤ {a['speed_max'] * s:.3g} {u}/s"
            if a["acceleration"] is not None:
                text += f"; {a['acceleration'][0] * s:+.3g} / {a['acceleration'][1] * s:+.3g} {u}/s²"
            vals.append(text)
        row(f"{axis}: excursion; speed; acceleration", vals)
    row("heave-roll-pitch slice volume",
        [f"{m['datasheet']['hrp_slice_volume_m_rad2']:.3g} m rad²" for m in ms])
    row("condition number at neutral", [f"{m['datasheet']['condition_at_neutral']:.3g}" for m in ms])
    row("nearest type-II singularity (homogeneous distance)",
        ["none found" if m["datasheet"]["nearest_singularity"] is None else
         f"{m['datasheet']['nearest_singularity']['distance_m']:.3g} m "
         f"(L = {m['datasheet']['nearest_singularity']['characteristic_length_m']:.3g} m)" for m in ms])
    for man in _MANOEUVRES:
        row(f"{man} manoeuvre: peak / RMS force, peak power",
            [f"{m['manoeuvres'][man]['peak_force_N'] / 1e3:.2f} / "
             f"{m['manoeuvres'][man]['rms_force_N'] / 1e3:.2f} kN, "
             f"{m['manoeuvres'][man]['peak_power_W'] / 1e3:.2f} kW"
             + ("" if m["manoeuvres"][man]["inside_workspace"] else " (leaves the workspace)") for m in ms])
    for name in ms[0]["flights"]:
        row(f"{name}: perceived error (total), by the machine's best cueing",
            [f"{m['flights'][name]['total']:.2f} ({m['flights'][name]['algorithm']}; "
             + ", ".join(f"{a} {v:.2f}" for a, v in m["flights"][name]["totals"].items()) + ")" for m in ms])
        row(f"{name}: per channel " + ", ".join(CHANNELS),
            [", ".join(f"{m['flights'][name]['channels'][c]:.2f}" for c in CHANNELS) for m in ms])
        row(f"{name}: largest share of an axis used",
            [", ".join(f"{k} {100 * v:.0f} %" for k, v in m["flights"][name]["share_used"].items())
             for m in ms])
        row(f"{name}: within every limit (every algorithm)",
            ["yes" if m["flights"][name]["within_limits_all"] else "NO" for m in ms])
    return "\n".join(out) + "\n\n" + "\n".join(f"- {s}" for s in result["summary"])
