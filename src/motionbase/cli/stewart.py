"""The motion commands for a ``machine = "stewart6"`` parameter file: ``kinematics``, ``fk``, ``forces``
and ``check`` dispatch here (:mod:`motionbase.machines.stewart6`).

A trajectory CSV names its pose columns by the DOF names, ``t,surge,sway,heave,roll,pitch,yaw``, the
rates ``d<name>`` and ``dd<name>`` optional (an interpolating quintic spline gives the missing ones).
The manoeuvres are the DOF manoeuvres ``surge .. yaw``, each coordinate alone from the neutral pose to
80 % of its excursion each way and back, with the shortest period (at least 3 s) its limits allow
(:func:`motionbase.trajectory.dof_manoeuvres`), ``all`` (the six one after another; ``check`` checks
each), and ``rph``: the machine comparison's cycloid of heave ±0.1 m, roll and pitch ±15 deg at once
(:func:`motionbase.compare_machines.standard_manoeuvre`), which the shipped machine cannot fly.
Outputs number the legs ``q1..q6``, ``f1..f6``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from ._common import UsageError, manoeuvre_choice


def _params(args):
    from ..machines.stewart6 import load_stewart
    from ..params import ParameterError

    try:
        sp = load_stewart(args.params)
    except ParameterError as exc:
        raise UsageError(str(exc)) from None
    if getattr(args, "massless_legs", False):
        from dataclasses import replace

        sp = replace(sp, shared=sp.shared.with_massless_legs())
    return sp


def _sampling(samples: int, period: float | None, name: str = "") -> None:
    from ._common import refuse_if_too_large

    if samples < 2:
        raise UsageError(f"--samples must be >= 2, got {samples}")
    if period is not None and not (math.isfinite(period) and period > 0):
        raise UsageError(f"--period must be > 0, got {period:g}")
    # twice the paper's machine's default bytes a sample: a six-axis sample is larger (not measured)
    refuse_if_too_large((6 if name == "all" else 1) * samples, 4000,
                        f"--manoeuvre {name}" if name else "a manoeuvre")


def _dof(sp, name: str, samples: int, period: float | None = None, extent: float | None = None):
    """The DOF manoeuvres ``name`` names (one of ``surge .. yaw``, or ``all``), as
    :class:`~motionbase.trajectory.DofManoeuvre` s."""
    from ..trajectory import dof_manoeuvres
    from ._common import manoeuvre_room

    _sampling(samples, period, name)
    try:
        return dof_manoeuvres(manoeuvre_room(sp), None if name == "all" else [name], samples=samples,
                              period=period, extent=extent)
    except ValueError as exc:   # e.g. the neutral pose outside the workspace: no excursion to size by
        raise UsageError(f"--manoeuvre {name}: {exc}") from None


def _manoeuvre(sp, name: str, samples: int, period: float | None = None, extent: float | None = None):
    """``t, x, dx, ddx`` of a manoeuvre of the module docstring; ``period`` ``None``: 3 s for ``rph``,
    the sized period for a DOF manoeuvre."""
    from ..compare_machines import MachineSpec, standard_manoeuvre
    from ..trajectory import join

    _sampling(samples, period, name)
    if name == "rph":
        return standard_manoeuvre(MachineSpec("stewart6", sp, ""), name, samples,
                                  3.0 if period is None else period)
    tr = join([m.trajectory for m in _dof(sp, name, samples, period, extent)])
    return tr.t, tr.x, tr.dx, tr.ddx


def _csv(path: str):
    """``t, x, dx, ddx`` from a Stewart trajectory CSV (module docstring)."""
    from scipy.interpolate import make_interp_spline

    from ..machines.stewart6 import DOF_NAMES
    from ..tables import read_csv_columns

    try:
        cols = read_csv_columns(path, required=("t",) + DOF_NAMES)
    except ValueError as exc:
        raise UsageError(f"{exc} (a stewart6 trajectory has columns t,{','.join(DOF_NAMES)})") from None
    t = cols["t"]
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise UsageError(f"{path}: column t must increase strictly, with at least two rows")
    x = np.stack([cols[n] for n in DOF_NAMES], 1)
    have_d = all(f"d{n}" in cols for n in DOF_NAMES)
    have_dd = all(f"dd{n}" in cols for n in DOF_NAMES)
    if not (have_d and have_dd):
        if t.size < 6:
            raise UsageError(f"{path}: the rates are missing and 6 rows are needed for the quintic spline")
        s = make_interp_spline(t, x, k=5)
    dx = np.stack([cols[f"d{n}"] for n in DOF_NAMES], 1) if have_d else s.derivative(1)(t)
    ddx = np.stack([cols[f"dd{n}"] for n in DOF_NAMES], 1) if have_dd else s.derivative(2)(t)
    return t, x, dx, ddx


def _motion(args, sp, check: bool = True):
    from ..machines.stewart6.workspace import inside_batch, pose_margins

    if getattr(args, "trajectory", None):
        t, x, dx, ddx = _csv(args.trajectory)
        where = f"{args.trajectory}: row"
    else:
        name = manoeuvre_choice(args, "stewart6")
        t, x, dx, ddx = _manoeuvre(sp, name, args.samples, args.period, getattr(args, "extent", None))
        where = f"{name}: sample"
    if check:
        ok = inside_batch(sp, x)
        if not ok.all():
            i = int(np.argmin(ok))
            m = pose_margins(sp, x[i])
            raise UsageError(f"{where} {i + 1} (t = {t[i]:g} s) is outside the workspace: "
                             f"{min(m, key=m.get)}")
    return t, x, dx, ddx


def check_results(args: argparse.Namespace) -> list[dict]:
    """``check`` of a stewart6 file (``motionbase.cli.workspace.cmd_check`` ends it): every pose limit
    per sample, ``speed_max`` per leg (through the Jacobian) and ``force_range`` per leg (virtual-power
    leg forces), one line per violated limit; ``--manoeuvre all`` checks each DOF manoeuvre. Prints
    the verdicts, returns each motion's result."""
    sp = _params(args)
    name = args.manoeuvre or args.trajectory
    if getattr(args, "trajectory", None) or manoeuvre_choice(args, "stewart6") == "rph":
        motions = [(name, *_motion(args, sp, check=False), None)]
    else:
        motions = [(m.name, m.trajectory.t, m.trajectory.x, m.trajectory.dx, m.trajectory.ddx, m)
                   for m in _dof(sp, name, args.samples, args.period, getattr(args, "extent", None))]
    return [_check_one(args, sp, *motion) for motion in motions]


def _check_one(args, sp, name, t, x, dx, ddx, sizing) -> dict:
    """One motion checked (:func:`check_results`): prints the verdict, returns the JSON's dict."""
    from ..machines.stewart6 import leg_forces_many
    from ..machines.stewart6.workspace import motion_margins
    from ._check import MotionBoxes, between_rows, motion_rows

    P = sp.shared

    def violated(t, x, dx, ddx, forces):
        F = forces(x, dx, ddx) if P.force_range is not None else None
        M, names, _ = motion_margins(sp, x, dx, F)
        worst = {n: (float(M[:, k].min()), int(np.argmin(M[:, k]))) for k, n in enumerate(names)}
        first = {n: int(np.argmax(M[:, k] < 0)) for k, n in enumerate(names) if (M[:, k] < 0).any()}
        rows = [{"limit": n, "first_row": first[n] + 1, "first_t": float(t[first[n]]),
                 "worst_margin": worst[n][0], "worst_row": worst[n][1] + 1, "worst_t": float(t[worst[n][1]])}
                for n in sorted(first, key=lambda k: first[k])]
        return rows, worst

    if sizing is not None:
        print(sizing.describe())
    # check reports every limit a motion breaks (exit 1), a pose outside the workspace too: no refusal here
    rows, worst = violated(t, x, dx, ddx, lambda a, b, c: leg_forces_many(sp, a, b, c, check=False))
    from ..machines import stewart6

    rows += motion_rows(MotionBoxes.of(sp, stewart6), t, x)
    if args.between and t.size >= 4:
        from ..machines.stewart6 import fast
        from ..motion import between_samples

        model = fast.build_model(sp)
        td, xd, dxd, ddxd = between_samples(t, x, args.between)
        dense, _ = violated(td, xd, dxd, ddxd,
                            lambda a, b, c: fast.leg_forces_batch(model, a, b, c, check=False))
        rows += between_rows([{**d, "first_row": d["first_row"] - 1, "worst_row": d["worst_row"] - 1}
                              for d in dense], rows, t, args.between)
    result = {"machine": "stewart6", "motion": name, "samples": int(t.size), "within_limits": not rows,
              "violations": rows, "smallest_margin": {k: v[0] for k, v in worst.items()}}
    if sizing is not None:
        result["sizing"] = sizing.as_dict()
    if not rows:
        extra = (", speed_max" if P.speed_max is not None else "") + (
            ", force_range" if P.force_range is not None else "")
        from ._check import between_text

        print(f"within limits: {t.size} samples of {name} (stewart6: every pose limit per leg{extra}; "
              f"acceleration_max and jerk_max from the poses; {between_text(args)})")
        return result
    print(f"{len(rows)} limit(s) violated along {name} ({t.size} samples):")
    for r in rows:
        worst = (f"worst margin {r['worst_margin']:.6g}" if "worst_margin" in r else
                 f"worst {r['worst_value']:.6g} {r['unit']} (allowed {r['allowed']:g} {r['unit']})")
        print(f"  {r['limit']}: first at row {r['first_row']} (t = {r['first_t']:g} s), {worst} at row "
              f"{r['worst_row']}")
    return result
