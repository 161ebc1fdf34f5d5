"""Machines side by side: the paper's 3-DOF machine (``rph3``) and the Stewart platform
(``stewart6``), or any parameter files, two or more, on the same numbers, each asked of its machine
(its machine model, :func:`motionbase.machines.machine_model`, and its parts ``workspace``,
``motion`` and ``cockpit``).

Per machine: actuators, moving mass (platform and every leg link), the datasheet table (excursion of
each axis alone from neutral, and at neutral the largest speed the leg speed limit allows along it
and the acceleration interval the leg force range allows: the part ``workspace``'s ``excursions`` and
``envelope``), the volume of the heave-roll-pitch slice of its workspace (every machine here has those
three; Monte Carlo on 200,000 poses), the homogeneous Jacobian's condition number at neutral and the
nearest type-II singularity (its homogeneous distance from neutral, the part's
``nearest_singularity``: :func:`motionbase.workspace.singularity.singularities` for the paper's
machine, :func:`motionbase.machines.stewart6.workspace.nearest_singularity`); peak and RMS leg force
and power on the same standard manoeuvres (about each machine's neutral pose: heave +-0.1 m, roll and
pitch +-15 deg, cycloidal over 3 s as the paper's, and all three at once); and on the same flights
each machine's optimal cueing (:mod:`motionbase.cueing.mpc`, constant prediction: the algorithm every
machine runs) with the perceived error per channel (:mod:`motionbase.cueing.compare`) and the share
of the workspace used.

The cued outputs are checked offline against all the limits, the same way for every machine: the poses
by the part ``workspace``'s pose limits, the leg speeds through the machine model's inverse kinematics,
the leg forces (compiled) on every sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .cueing.perception import CHANNELS

__all__ = ["MachineSpec", "machine_spec", "load_machine", "datasheet", "standard_manoeuvre",
           "manoeuvre_costs", "flight_fidelity", "compare", "write_comparison"]

_MANOEUVRES = {"heave": (0.1, 0.0, 0.0), "roll": (0.0, math.radians(15), 0.0),
               "pitch": (0.0, 0.0, math.radians(15)), "rph": (0.1, math.radians(15), math.radians(15))}


@dataclass(frozen=True)
class MachineSpec:
    """A parameter file read as its machine: ``kind`` (the machine's name, ``machine.name``: ``rph3``,
    ``stewart6``, ...), ``params`` (its parameters: a :class:`~motionbase.params.Parameters`, a
    :class:`~motionbase.machines.stewart6.StewartParameters`, ...), ``name`` (the file's). Everything
    else is asked of the machine ``params`` describes."""

    kind: str
    params: Any
    name: str

    @property
    def workspace(self):
        """The machine's part ``workspace`` (:func:`motionbase.machines.part`)."""
        return _part(self.params, "workspace")

    @property
    def model(self):
        """The machine model (:func:`motionbase.machines.machine_model`)."""
        return _model(self.params)

    @property
    def dof_names(self) -> tuple[str, ...]:
        """The axes' names in the workspace's tables (``heave, roll, pitch``; ``surge .. yaw``)."""
        return tuple(self.workspace.AXES)

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(self.workspace.AXIS_UNITS)

    @property
    def shared(self):
        """The :class:`~motionbase.params.Parameters` holding the legs' masses and optional limits."""
        return _part(self.params, "motion").shared(self.params)


def _part(params, name: str):
    from .machines import part

    return part(params, name)


_MODELS: dict[int, tuple[Any, Any]] = {}


def _model(params):
    """The machine model of ``params``, kept for the parameter sets compared."""
    from .machines import machine_model

    hit = _MODELS.get(id(params))
    if hit is None or hit[0] is not params:
        if len(_MODELS) >= 8:
            _MODELS.pop(next(iter(_MODELS)))
        hit = _MODELS[id(params)] = (params, machine_model(params))
    return hit[1]


def _spec(of) -> MachineSpec:
    """``of`` as a :class:`MachineSpec`: itself, or a machine's parameters (no file name)."""
    if isinstance(of, MachineSpec):
        return of
    from .machines import machine_for

    return MachineSpec(machine_for(of).name, of, "")


def machine_spec(path: str | None) -> MachineSpec:
    """A parameter file of any machine (``None``: the default machine with its defaults) as a
    :class:`MachineSpec` (:func:`motionbase.machines.load_machine_params`)."""
    from .machines import load_machine_params, machine_for

    params = load_machine_params(path)
    return MachineSpec(machine_for(params).name, params, Path(path).name if path else "defaults")


#: the old name of :func:`machine_spec` (not :func:`motionbase.load_machine`, the machine model)
load_machine = machine_spec


# ---------------------------------------------------------------------------- per-machine numbers
def _forces(spec: MachineSpec, x, dx, ddx) -> np.ndarray:
    """Leg forces (N, m) by the machine's compiled kernel (the workspace is not tested)."""
    return spec.model.leg_forces(x, dx, ddx, route="compiled", check=False)


def _leg_rates(spec: MachineSpec, x, dx) -> np.ndarray:
    return spec.model.inverse_kinematics(x, dx, check=False).dq


def _axis(spec: MachineSpec, names) -> list[int]:
    """The indices of the axes ``names`` in the machine's pose."""
    return [spec.dof_names.index(n) for n in names]


def datasheet(spec: MachineSpec) -> dict:
    """Actuators, moving mass, per axis excursion / speed / acceleration at neutral, slice volume,
    condition number at neutral (module docstring)."""
    P = spec.shared
    ws = spec.workspace
    model = spec.model
    legs = model.n_legs
    out: dict = {"machine": spec.kind, "file": spec.name, "actuators": legs,
                 "moving_mass_kg": P.platform_mass + legs * (P.lower_mass + P.upper_mass),
                 "axes": {}}
    x0 = np.array(spec.params.neutral_pose, float)
    exc = ws.excursions(spec.params)
    env = ws.envelope(spec.params)
    J = model.jacobian(x0)
    f0 = ws.static_forces(spec.params, x0[None])[0]
    L = ws.characteristic_length(spec.params)
    hrp = _axis(spec, ("heave", "roll", "pitch"))

    def inside(h, r, p):
        X = np.zeros((h.size, len(x0))) + x0
        X[:, hrp[0]] += h
        X[:, hrp[1]] += r
        X[:, hrp[2]] += p
        return ws.inside_batch(spec.params, X)
    for j, name in enumerate(spec.dof_names):
        lo, hi = exc[name]["excursion"]
        row = {"unit": spec.units[j], "excursion": [lo - x0[j], hi - x0[j]],
               "limited_by": list(exc[name]["limited_by"])}
        # the machine's own envelope at neutral (its part workspace)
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
    Jh[:, np.array(spec.units) == "rad"] /= L
    sv = np.linalg.svd(Jh, compute_uv=False)
    out["condition_at_neutral"] = float(sv[0] / sv[-1])
    out["static_leg_force_N"] = [float(v) for v in f0]
    # the nearest type-II singularity in the machine's homogeneous metric (L: its characteristic length)
    hit = ws.nearest_singularity(spec.params)
    out["nearest_singularity"] = (None if hit is None else
                                  {"distance_m": hit["distance_m"], "pose": hit["pose"],
                                   "characteristic_length_m": float(L)})
    return out


def standard_manoeuvre(spec: MachineSpec, name: str, samples: int = 301, period: float = 3.0):
    """``t, x, dx, ddx`` of a standard manoeuvre (module docstring) about the machine's neutral pose:
    heave, roll and pitch offsets on the paper's cycloid from ``-A`` to ``+A``. ``spec``: a
    :class:`MachineSpec`, or the machine's parameters."""
    from .trajectory import cycloid

    spec = _spec(spec)
    t = np.linspace(0.0, period, samples)
    c, dc, ddc = cycloid(t, period)
    a = np.array(_MANOEUVRES[name])
    axes = _axis(spec, ("heave", "roll", "pitch"))
    n = len(spec.dof_names)
    x = np.tile(np.asarray(spec.params.neutral_pose, float), (samples, 1))
    dx, ddx = np.zeros((samples, n)), np.zeros((samples, n))
    x[:, axes] += (2 * c - 1)[:, None] * a
    dx[:, axes], ddx[:, axes] = 2 * dc[:, None] * a, 2 * ddc[:, None] * a
    return t, x, dx, ddx


def manoeuvre_costs(spec: MachineSpec, samples: int = 301, period: float = 3.0) -> dict:
    """Per standard manoeuvre: peak and RMS leg force (N), peak leg speed (m/s) and peak total power
    (W, sum of f_i dq_i, positive out of the actuators); ``None`` where the manoeuvre leaves the poses
    the machine can hold (``inside_workspace`` then false)."""
    out = {}
    for name in _MANOEUVRES:
        _, x, dx, ddx = standard_manoeuvre(spec, name, samples, period)
        inside = bool(spec.workspace.inside_batch(spec.params, x).all())
        try:
            f = _forces(spec, x, dx, ddx)
            dq = _leg_rates(spec, x, dx)
        except ValueError:   # beyond where the machine assembles or holds: no costs to compare
            f = dq = np.full((len(x), 1), np.nan)
        if not (np.isfinite(f).all() and np.isfinite(dq).all()):
            out[name] = {"peak_force_N": None, "rms_force_N": None, "peak_speed_m_s": None,
                         "peak_power_W": None, "inside_workspace": False}
            continue
        p = (f * dq).sum(1)
        out[name] = {"peak_force_N": float(np.abs(f).max()), "rms_force_N": float(np.sqrt((f**2).mean())),
                     "peak_speed_m_s": float(np.abs(dq).max()), "peak_power_W": float(np.abs(p).max()),
                     "inside_workspace": inside, "force_unit": _part(spec.params, "actuator").FORCE_UNIT}
    return out


def _fidelity(spec: MachineSpec, res, cs) -> dict:
    """Per channel the perceived error of a cued flight ``res``, its total, the peak offset per axis,
    peak leg speed and force, and whether every limit held."""
    from .cueing.compare import perceived_error

    f_sim, w_sim = _part(spec.params, "cockpit").simulated_cues(spec.params, res.x, res.dx, res.ddx)
    poses_ok = bool(spec.workspace.inside_batch(spec.params, res.x).all())
    err, P_air, P_sim = perceived_error(res.t, res.f_in, res.omega_in, f_sim, w_sim, cs.thresholds,
                                        res.tail_from, spec.shared.gravity)
    dq = _leg_rates(spec, res.x, res.dx)
    f_all = _forces(spec, res.x, res.dx, res.ddx)
    f = f_all[::10]   # the peak reported: on every 10th sample, as the comparison always has
    P = spec.shared
    ok = poses_ok
    if P.speed_max is not None:
        ok &= bool(np.abs(dq).max() <= P.speed_max * (1 + 1e-9))
    if P.force_range is not None:
        ok &= bool(np.isfinite(f_all).all() and f_all.min() >= P.force_range[0]
                   and f_all.max() <= P.force_range[1])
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
    """What the first machine gives up and what it saves against each other one, in plain words."""
    ms = result["machines"]
    lines: list[str] = []
    for b in ms[1:]:
        lines += _summary_pair(ms[0], b)
    return lines


def _summary_pair(a: dict, b: dict) -> list[str]:
    da, db = a["datasheet"], b["datasheet"]
    lines = []
    names = f"{da['machine']} ({da['file']})", f"{db['machine']} ({db['file']})"
    lines.append(f"{names[0]} has {da['actuators']} actuators and {da['moving_mass_kg']:.0f} kg moving; "
                 f"{names[1]} has {db['actuators']} and {db['moving_mass_kg']:.0f} kg.")
    missing = [n for n in db["axes"] if n not in da["axes"]]
    if missing:
        lines.append(f"{names[0]} has no {', '.join(missing)}: those cues come only from tilt, "
                     "or not at all.")
    for axis in [n for n in da["axes"] if n in db["axes"]]:
        ea = da["axes"][axis]["excursion"]
        eb = db["axes"][axis]["excursion"]
        unit, s = ("m", 1.0) if da["axes"][axis]["unit"] == "m" else ("deg", 180 / math.pi)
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


def _all_axes(result: dict) -> list[str]:
    """Every machine's axes, in the order of the machine with the most (then the others' new ones)."""
    sheets = sorted((m["datasheet"] for m in result["machines"]), key=lambda d: -len(d["axes"]))
    names: list[str] = []
    for d in sheets:
        names += [n for n in d["axes"] if n not in names]
    return names


def _axis_unit(result: dict, name: str) -> str:
    return next(m["datasheet"]["axes"][name]["unit"] for m in result["machines"]
                if name in m["datasheet"]["axes"])


def write_comparison(specs: list[MachineSpec], flights: dict, folder: str | Path) -> tuple[dict, list[Path]]:
    """:func:`compare` into ``folder``: ``comparison.json``, ``summary.md`` and figures of the
    excursions and of each flight's perceived motion on every machine."""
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
    axes_all = _all_axes(result)
    lin = [n for n in axes_all if _axis_unit(result, n) == "m"]
    ang = [n for n in axes_all if _axis_unit(result, n) != "m"]
    count = len(result["machines"])
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for k, entry in enumerate(result["machines"]):
        d = entry["datasheet"]
        for axis_set, a, s, unit in ((lin, ax[0], 1.0, "m"), (ang, ax[1], 180 / math.pi, "deg")):
            pos = np.arange(len(axis_set)) + (k - 0.5 * (count - 1)) * 0.76 / count
            lo = [d["axes"][n]["excursion"][0] * s if n in d["axes"] else 0.0 for n in axis_set]
            hi = [d["axes"][n]["excursion"][1] * s if n in d["axes"] else 0.0 for n in axis_set]
            a.bar(pos, np.array(hi) - np.array(lo), 0.72 / count, bottom=lo, color=f"C{k}",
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


def _costs_text(c: dict) -> str:
    """One machine's costs of a standard manoeuvre (:func:`manoeuvre_costs`) for the table."""
    if c["peak_force_N"] is None:
        return "beyond the poses it can hold"
    unit = c.get("force_unit", "N")
    if unit == "N":
        forces = f"{c['peak_force_N'] / 1e3:.2f} / {c['rms_force_N'] / 1e3:.2f} kN"
    else:
        forces = f"{c['peak_force_N']:.3g} / {c['rms_force_N']:.3g} {unit}"
    return (f"{forces}, {c['peak_power_W'] / 1e3:.2f} kW"
            + ("" if c["inside_workspace"] else " (leaves the workspace)"))


def markdown(result: dict) -> str:
    """The comparison as Markdown tables and the summary."""
    ms = result["machines"]
    heads = [f"{m['datasheet']['machine']} ({m['datasheet']['file']})" for m in ms]
    out = ["| | " + " | ".join(heads) + " |", "| --- |" + " --- |" * len(ms)]

    def row(label, vals):
        out.append(f"| {label} | " + " | ".join(vals) + " |")

    row("actuators", [str(m["datasheet"]["actuators"]) for m in ms])
    row("moving mass", [f"{m['datasheet']['moving_mass_kg']:.0f} kg" for m in ms])
    for axis in _all_axes(result):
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
        row(f"{man} manoeuvre: peak / RMS force, peak power", [_costs_text(m["manoeuvres"][man]) for m in ms])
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
