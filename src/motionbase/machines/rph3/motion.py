"""The paper's machine's part ``motion``: what the motion commands (``kinematics``, ``fk``, ``forces``,
``compare``, ``size``, ``check``) need of a machine beyond its model (:mod:`motionbase.machines.base`).

Every room's ``motion`` module offers the same names:

``LABEL``
    how messages name the machine (``"the paper's machine (rph3)"``); ``SHORT`` the shorter form.
``MANOEUVRES``
    the room's own named manoeuvres beside its DOF manoeuvres (one per pose coordinate, named by
    ``dof_names``, :func:`motionbase.trajectory.dof_manoeuvres`) and ``all``.
``HEAVE_MANOEUVRES``
    those of them that take ``--heave`` (the heave held during roll and pitch).
``SAME_AXIS``
    other machines' coordinate names that mean one of this machine's (for a "did you mean").
``manoeuvre(params, name, samples, period, heave) -> Trajectory``
    one of ``MANOEUVRES``; ``period``/``heave`` ``None``: the defaults.
``compare_manoeuvres(params, samples, period, heave)``
    ``[(name, Trajectory)]``: the motions ``compare`` runs each leg-force route along.
``check_poses(params, x, label, first, t)``
    raise :class:`~motionbase.errors.OutsideWorkspaceError` naming the first pose outside the workspace
    (``f"{label} {index + first}"``).
``kinematics_columns(params, x, dx, ddx) -> dict``
    the columns ``kinematics`` writes after the pose: the actuator coordinates, their rates and
    accelerations, then whatever joint coordinates the machine has.
``massless_legs(params)``
    the same machine with legs of zero mass and inertia (paper, figure 7).
``shared(params)``
    the :class:`~motionbase.params.Parameters` holding the optional limits (``speed_max``,
    ``force_range``, ``[motion]``).
``excursions(params) -> (neutral, ends)``
    the neutral pose and each coordinate's excursion from it alone (``workspace``'s table), in
    ``dof_names`` order.
``check_rows(params, t, x, dx, ddx, first, dense) -> (rows, smallest, info)``
    every limit along a motion for ``check``: violated limits as rows, the smallest margin of each,
    what the JSON adds about the limits; ``checked_text(params, info)`` what its verdict line names.
"""

from __future__ import annotations

import numpy as np

from ...params import Parameters
from ...trajectory import MANOEUVRES as _PAPER
from ...trajectory import Trajectory
from ...trajectory import manoeuvre as _manoeuvre

__all__ = ["LABEL", "SHORT", "MANOEUVRES", "HEAVE_MANOEUVRES", "SAME_AXIS", "manoeuvre", "compare_manoeuvres",
           "check_poses", "kinematics_columns", "massless_legs", "shared", "excursions"]

LABEL = "the paper's machine (rph3)"
SHORT = "the paper's machine"
#: the paper's manoeuvres (eq. 46, 48)
MANOEUVRES = tuple(_PAPER)
HEAVE_MANOEUVRES = tuple(_PAPER)
SAME_AXIS: dict[str, str] = {}


def manoeuvre(params: Parameters, name: str, samples: int, period: float | None = None,
              heave: float | None = None) -> Trajectory:
    """The paper's manoeuvre ``name`` (:func:`motionbase.trajectory.manoeuvre`): period 3 s and heave
    1.2 m unless given, over the file's heave range."""
    return _manoeuvre(name, period=3.0 if period is None else period, samples=samples,
                      heave=1.2 if heave is None else heave, heave_range=tuple(params.heave_range))


def compare_manoeuvres(params: Parameters, samples: int, period: float = 3.0,
                       heave: float | None = None) -> list[tuple[str, Trajectory]]:
    """The paper's four manoeuvres."""
    return [(name, manoeuvre(params, name, samples, period, heave)) for name in MANOEUVRES]


def check_poses(params: Parameters, x: np.ndarray, label: str = "sample", first: int = 0,
                t: np.ndarray | None = None) -> None:
    """:func:`motionbase.machines.rph3.kinematics.check_workspace` (its message names no time)."""
    from .kinematics import check_workspace

    check_workspace(params, x, label=label, first=first)


def kinematics_columns(params: Parameters, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> dict:
    """``q, dq, ddq`` and the universal joints' ``alpha, beta`` with their rates, per leg."""
    from .kinematics import inverse_kinematics

    k = inverse_kinematics(params, x, dx, ddx)
    cols = {}
    for name in ("q", "dq", "ddq", "alpha", "dalpha", "ddalpha", "beta", "dbeta", "ddbeta"):
        values = getattr(k, name)
        for leg in range(3):
            cols[f"{name}{leg + 1}"] = values[:, leg]
    return cols


def massless_legs(params: Parameters) -> Parameters:
    return params.with_massless_legs()


def shared(params: Parameters) -> Parameters:
    return params


def excursions(params: Parameters) -> tuple[np.ndarray, tuple[tuple[float, float], ...]]:
    """From :func:`motionbase.machines.rph3.envelope.excursions` of the workspace model."""
    from .envelope import excursions as ex
    from .margins import AXES, build_workspace

    wm = build_workspace(params)
    table = ex(wm)
    return np.asarray(wm.neutral, float), tuple(tuple(table[a]["excursion"]) for a in AXES)


def check_rows(params: Parameters, t: np.ndarray, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray,
               first: int = 1, dense: bool = False) -> tuple[list[dict], dict, dict]:
    """Every limit of the machine along a motion, for ``check`` (``dense``: the points between the
    samples, the same computation here): the violated limits as rows (``limit``,
    ``first_row``, ``first_t``, ``worst_row``, ``worst_t``, ``worst_value``, ``allowed``, ``unit``; rows
    counted from ``first``), the smallest margin of every limit (``None``: not given), and what the JSON
    says of the limits checked (``limits``: :meth:`~.margins.WorkspaceModel.limits_used`). A pose outside
    the workspace is a violated limit, not an error."""
    import math

    from .margins import LIMIT_NAMES, build_workspace, check_motion

    model = build_workspace(params, check_neutral=False)
    violations, worst = check_motion(model, x, dx, ddx)
    rows = [v.as_dict(t, first) for v in violations]
    smallest = {n: (float(m) if math.isfinite(m) else None) for n, m in zip(LIMIT_NAMES, worst, strict=True)}
    return rows, smallest, {"limits": model.limits_used()}


def checked_text(params: Parameters, info: dict) -> str:
    """What ``check``'s "within limits" line says was checked."""
    checked = ", ".join(info["limits"]["given"]) or "no optional limit given"
    return f"checked heave_range, attitude_range, singular and {checked}"
