"""The Stewart platform's part ``motion`` (the interface: :mod:`motionbase.machines.rph3.motion`).

Its own manoeuvre is ``rph``: the machine comparison's cycloid of heave +-0.1 m, roll and pitch +-15 deg
at once about the neutral pose (:func:`motionbase.compare_machines.standard_manoeuvre`); ``compare``
runs that family (``heave``, ``roll``, ``pitch``, ``rph``)."""

from __future__ import annotations

import math

import numpy as np

from ...trajectory import Trajectory, cycloid
from .params import DOF_NAMES, StewartParameters

__all__ = ["LABEL", "SHORT", "MANOEUVRES", "HEAVE_MANOEUVRES", "SAME_AXIS", "manoeuvre", "compare_manoeuvres",
           "check_poses", "kinematics_columns", "massless_legs", "shared", "excursions"]

LABEL = "a stewart6 machine"
SHORT = "the Stewart platform"
MANOEUVRES = ("rph",)
HEAVE_MANOEUVRES: tuple[str, ...] = ()
#: the paper's machine's coordinate names mean these of its DOFs
SAME_AXIS = {"h": "heave", "phi": "roll", "psi": "pitch"}

#: the comparison's amplitudes on (heave, roll, pitch), m and rad
_COMPARE = {"heave": (0.1, 0.0, 0.0), "roll": (0.0, math.radians(15), 0.0),
            "pitch": (0.0, 0.0, math.radians(15)), "rph": (0.1, math.radians(15), math.radians(15))}


def about_neutral(sp, amplitude, samples: int, period: float) -> Trajectory:
    """The paper's cycloid from ``-A`` to ``+A`` on heave, roll and pitch (``amplitude`` ``A``: m, rad,
    rad) about a six-axis machine's neutral pose, over ``period`` s (the rotary hexapod's too)."""
    t = np.linspace(0.0, period, samples)
    c, dc, ddc = cycloid(t, period)
    a = np.asarray(amplitude, float)
    x = np.tile(np.asarray(sp.neutral_pose, float), (samples, 1))
    dx, ddx = np.zeros((samples, 6)), np.zeros((samples, 6))
    x[:, 2:5] += (2 * c - 1)[:, None] * a
    dx[:, 2:5], ddx[:, 2:5] = 2 * dc[:, None] * a, 2 * ddc[:, None] * a
    return Trajectory(t, x, dx, ddx)


def manoeuvre(sp: StewartParameters, name: str, samples: int, period: float | None = None,
              heave: float | None = None) -> Trajectory:
    """``rph`` about the neutral pose, period 3 s unless given (``heave`` is not taken)."""
    return about_neutral(sp, _COMPARE[name], samples, 3.0 if period is None else period)


def compare_manoeuvres(sp: StewartParameters, samples: int, period: float = 3.0,
                       heave: float | None = None) -> list[tuple[str, Trajectory]]:
    return [(name, about_neutral(sp, a, samples, period)) for name, a in _COMPARE.items()]


def check_poses(sp: StewartParameters, x: np.ndarray, label: str = "sample", first: int = 0,
                t: np.ndarray | None = None) -> None:
    """Every pose limit (:func:`.workspace.inside_batch`); the message names the first limit broken."""
    from ...errors import OutsideWorkspaceError
    from .workspace import inside_batch, pose_margins

    ok = inside_batch(sp, x)
    if not ok.all():
        i = int(np.argmin(ok))
        m = pose_margins(sp, x[i])
        when = f" (t = {t[i]:g} s)" if t is not None else ""
        worst = min(m, key=m.get)
        raise OutsideWorkspaceError(f"{label} {i + first}{when} is outside the workspace: {worst}")


def kinematics_columns(sp: StewartParameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """``q, dq, ddq`` per leg (closed-form IK)."""
    from .kinematics import inverse_kinematics

    ks = [inverse_kinematics(sp, a, b, c) for a, b, c in zip(x, dx, ddx, strict=True)]
    cols = {}
    for name in ("q", "dq", "ddq"):
        v = np.array([k[name] for k in ks])
        for leg in range(6):
            cols[f"{name}{leg + 1}"] = v[:, leg]
    return cols


def massless_legs(sp: StewartParameters) -> StewartParameters:
    from dataclasses import replace

    return replace(sp, shared=sp.shared.with_massless_legs())


def shared(sp: StewartParameters):
    return sp.shared


def excursions(sp: StewartParameters) -> tuple[np.ndarray, tuple[tuple[float, float], ...]]:
    """From :func:`.workspace.excursions`."""
    from .workspace import excursions as ex

    table = ex(sp)
    return np.asarray(sp.neutral_pose, float), tuple(tuple(table[n]["excursion"]) for n in DOF_NAMES)


def check_rows(sp: StewartParameters, t: np.ndarray, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
               first: int = 1, dense: bool = False) -> tuple[list[dict], dict, dict]:
    """Every pose limit per sample, ``speed_max`` per leg (through the Jacobian) and ``force_range`` per
    leg (the virtual-power leg forces; ``dense``, the points between samples: the compiled kernel), as
    :func:`motionbase.machines.rph3.motion.check_rows` (rows with ``worst_margin``)."""
    from .regressor import leg_forces_many
    from .workspace import motion_margins

    P = sp.shared
    F = None
    if P.force_range is not None:
        if not dense:
            F = leg_forces_many(sp, x, dx, ddx, check=False)
        else:
            from . import fast

            F = fast.leg_forces_batch(fast.build_model(sp), x, dx, ddx, check=False)
    M, names, _ = motion_margins(sp, x, dx, F)
    worst = {n: (float(M[:, k].min()), int(np.argmin(M[:, k]))) for k, n in enumerate(names)}
    bad = {n: int(np.argmax(M[:, k] < 0)) for k, n in enumerate(names) if (M[:, k] < 0).any()}
    rows = [{"limit": n, "first_row": bad[n] + first, "first_t": float(t[bad[n]]),
             "worst_margin": worst[n][0], "worst_row": worst[n][1] + first, "worst_t": float(t[worst[n][1]])}
            for n in sorted(bad, key=lambda k: bad[k])]
    return rows, {k: v[0] for k, v in worst.items()}, {}


def checked_text(sp: StewartParameters, info: dict) -> str:
    P = sp.shared
    extra = (", speed_max" if P.speed_max is not None else "") + (
        ", force_range" if P.force_range is not None else "")
    return f"stewart6: every pose limit per leg{extra}"
