"""The rotary hexapod's part ``motion`` (the interface: :mod:`motionbase.machines.rph3.motion`).

Its actuator coordinate is the crank angle: the columns ``q1..q6``, ``dq1..dq6``, ``ddq1..ddq6`` that
``kinematics`` writes (the names every machine's table has) hold ``theta_i`` (rad), its rate (rad/s) and
its acceleration (rad/s^2); the limits :func:`check_rows` names are ``docs/model.md``'s (``assembly leg N``,
``angle_range leg N``, ``transmission leg N``, ``singular``, ``speed_max leg N`` in rad/s, ``torque_range
leg N`` in N m).

Its own manoeuvre is ``rph``: heave, roll and pitch at once about the neutral pose, each a third of the
smaller travel of that axis alone from neutral (the workspace's excursions, :func:`.workspace.excursions`),
on the paper's cycloid from ``-A`` to ``+A`` over 3 s. ``compare`` runs that family: ``heave``, ``roll``
and ``pitch`` alone (each half its smaller travel) and ``rph``. The amplitudes follow the machine's own
workspace, so that a smaller or a larger rotary hexapod than the example is compared inside its limits
(the Stewart platform's fixed +-0.1 m and +-15 deg leave this one's workspace)."""

from __future__ import annotations

import weakref

import numpy as np

from ...trajectory import Trajectory
from ..stewart6.motion import about_neutral
from .params import DOF_NAMES, RotaryParameters

__all__ = ["LABEL", "SHORT", "MANOEUVRES", "HEAVE_MANOEUVRES", "SAME_AXIS", "manoeuvre", "compare_manoeuvres",
           "check_poses", "kinematics_columns", "massless_legs", "shared", "excursions", "check_rows",
           "checked_text", "amplitudes"]

LABEL = "a rotary6 machine"
SHORT = "the rotary hexapod"
MANOEUVRES = ("rph",)
HEAVE_MANOEUVRES: tuple[str, ...] = ()
#: the paper's machine's coordinate names mean these of its DOFs
SAME_AXIS = {"h": "heave", "phi": "roll", "psi": "pitch"}

#: the share of the smaller travel from neutral each comparison manoeuvre goes: one axis alone, all three
_ALONE, _TOGETHER = 0.5, 1.0 / 3.0
_HRP = (2, 3, 4)
_AMPLITUDES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def amplitudes(rp: RotaryParameters) -> dict[str, tuple[float, float, float]]:
    """The comparison manoeuvres' amplitudes on (heave, roll, pitch), m and rad (module docstring);
    computed once per parameter set. A neutral pose outside the workspace raises ``ValueError``."""
    try:
        return _AMPLITUDES[rp]
    except KeyError:
        pass
    from .workspace import excursions as ex

    table = ex(rp)
    x0 = rp.neutral_pose
    travel = []
    for j in _HRP:
        lo, hi = table[DOF_NAMES[j]]["excursion"]
        travel.append(min(x0[j] - lo, hi - x0[j]))
    out = {name: tuple(_ALONE * travel[k] if k == j else 0.0 for k in range(3))
           for j, name in enumerate(("heave", "roll", "pitch"))}
    out["rph"] = tuple(_TOGETHER * v for v in travel)
    _AMPLITUDES[rp] = out
    return out


def manoeuvre(rp: RotaryParameters, name: str, samples: int, period: float | None = None,
              heave: float | None = None) -> Trajectory:
    """``rph`` about the neutral pose (module docstring), period 3 s unless given (``heave`` is not
    taken)."""
    return about_neutral(rp, amplitudes(rp)[name], samples, 3.0 if period is None else period)


def compare_manoeuvres(rp: RotaryParameters, samples: int, period: float = 3.0,
                       heave: float | None = None) -> list[tuple[str, Trajectory]]:
    """``heave``, ``roll``, ``pitch`` and ``rph`` about the neutral pose (module docstring)."""
    return [(name, about_neutral(rp, a, samples, period)) for name, a in amplitudes(rp).items()]


def check_poses(rp: RotaryParameters, x: np.ndarray, label: str = "sample", first: int = 0,
                t: np.ndarray | None = None) -> None:
    """Every pose limit (:func:`.workspace.inside_batch`); the message names the first limit broken."""
    from ...errors import OutsideWorkspaceError
    from .workspace import inside_batch, pose_margins

    ok = inside_batch(rp, x)
    if not ok.all():
        i = int(np.argmin(ok))
        m = pose_margins(rp, x[i])
        when = f" (t = {t[i]:g} s)" if t is not None else ""
        worst = min(m, key=m.get)
        raise OutsideWorkspaceError(f"{label} {i + first}{when} is outside the workspace: {worst}")


def kinematics_columns(rp: RotaryParameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """``q, dq, ddq`` per leg: the crank angles ``theta_i`` (rad), their rates and accelerations (the
    closed-form IK, :func:`.kinematics.inverse_kinematics`)."""
    from .kinematics import inverse_kinematics

    k = inverse_kinematics(rp, np.atleast_2d(x), np.atleast_2d(dx), np.atleast_2d(ddx))
    cols = {}
    for name, key in (("q", "theta"), ("dq", "dtheta"), ("ddq", "ddtheta")):
        for leg in range(6):
            cols[f"{name}{leg + 1}"] = k[key][:, leg]
    return cols


def massless_legs(rp: RotaryParameters) -> RotaryParameters:
    """The same machine with cranks and rods of zero mass (and the cranks of zero inertia)."""
    return rp.replace(crank_mass=0.0, crank_inertia=0.0, rod_mass=0.0)


def shared(rp: RotaryParameters):
    """The :class:`~motionbase.params.Parameters` the capabilities read the optional limits and the legs'
    masses of: the identification's (:func:`.regressor.shared_parameters`: gravity, the platform, the head,
    the ``[motion]`` limits, the cranks in the legs' ``lower_*`` keys and the rods in their ``upper_*``
    keys) with the cranks' limits in the legs' limit keys, ``speed_max`` = ``cranks.speed_max`` (rad/s) and
    ``force_range`` = ``cranks.torque_range`` (N m)."""
    from .regressor import shared_parameters

    tr = rp.torque_range
    return shared_parameters(rp).replace(speed_max=rp.speed_max,
                                         force_range=None if tr is None else np.array(tr, float))


def excursions(rp: RotaryParameters) -> tuple[np.ndarray, tuple[tuple[float, float], ...]]:
    """From :func:`.workspace.excursions`."""
    from .workspace import excursions as ex

    table = ex(rp)
    return np.asarray(rp.neutral_pose, float), tuple(tuple(table[n]["excursion"]) for n in DOF_NAMES)


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def check_rows(rp: RotaryParameters, t: np.ndarray, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
               first: int = 1, dense: bool = False) -> tuple[list[dict], dict, dict]:
    """Every pose limit per sample (:func:`.workspace.margins_batch`), ``speed_max`` per crank (``dtheta``
    of the IK) and ``torque_range`` per motor (the Newton-Euler torques, :func:`.dynamics.motor_torques`;
    ``dense``, the points between samples: the compiled kernel), as
    :func:`motionbase.machines.rph3.motion.check_rows` (rows with ``worst_margin``, in the limit's unit).
    Where a leg does not assemble (``assembly leg N`` is violated there), the limits that have no value there
    are not judged (:func:`_defined`); the singularity beyond the neutral pose's assembly branch has the
    margin ``-inf``; a limit with no value at any sample has ``None`` in ``smallest``."""
    from .workspace import motion_margins

    F = None
    X, DX, DDX = (np.ascontiguousarray(np.atleast_2d(np.asarray(a, float))) for a in (x, dx, ddx))
    if rp.torque_range is not None:
        if not dense:
            from .dynamics import motor_torques

            F = motor_torques(rp, X, DX, DDX, check=False)
        else:
            from . import fast

            F, det = np.empty_like(X), np.empty(X.shape[0])   # NaN where a leg does not assemble
            fast._forces_many(fast.build_model(rp).theta, X, DX, DDX, F, det, np.empty(fast.WORK_SIZE))
            F[~(np.abs(det) > 1e-12)] = np.nan                  # singular: no torque holds the platform
    M, names, _ = motion_margins(rp, X, DX, F)
    M = _defined(M, names)
    low = np.where(np.isnan(M), np.inf, M)
    worst = {n: (float(low[:, k].min()), int(np.argmin(low[:, k]))) for k, n in enumerate(names)}
    bad = {n: int(np.argmax(M[:, k] < 0)) for k, n in enumerate(names) if (M[:, k] < 0).any()}
    rows = [{"limit": n, "first_row": bad[n] + first, "first_t": float(t[bad[n]]),
             "worst_margin": worst[n][0],
             "worst_row": worst[n][1] + first, "worst_t": float(t[worst[n][1]])}
            for n in sorted(bad, key=lambda k: bad[k])]
    return rows, {k: _finite(v[0]) for k, v in worst.items()}, {}


def _defined(M: np.ndarray, names: list[str]) -> np.ndarray:
    """The margins ``M`` (N, k) with those that have no value where a leg does not assemble (its crank
    angle, transmission angle and rate; every torque and the singularity, as the platform has no
    equilibrium then) set to NaN: ``assembly leg N`` says what breaks there."""
    M = np.array(M, float)
    col = {n: k for k, n in enumerate(names)}
    apart = np.stack([M[:, col[f"assembly leg {i}"]] < 0 for i in range(1, 7)], 1)
    for n, k in col.items():
        kind, _, leg = n.partition(" leg ")
        if kind in ("angle_range", "transmission", "speed_max"):
            M[apart[:, int(leg) - 1], k] = np.nan
        elif kind == "torque_range" or n == "singular":
            M[apart.any(axis=1), k] = np.nan
    return M


def checked_text(rp: RotaryParameters, info: dict) -> str:
    """What ``check``'s "within limits" line says was checked."""
    given = [k for k, v in (("angle_range", rp.angle_range), ("transmission", rp.transmission_max_deg),
                            ("speed_max", rp.speed_max), ("torque_range", rp.torque_range)) if v is not None]
    return ("every pose limit per leg (heave_range, attitude_range, assembly, singular"
            + "".join(f", {g}" for g in given) + ")")
