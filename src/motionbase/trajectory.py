"""Platform trajectories in task coordinates ``x = (h, phi, psi)``.

A :class:`Trajectory` holds samples of the pose and its first two time
derivatives with a leading time axis. The paper's cycloidal manoeuvres (eq. 46,
48; spec: ``c(t) = t/T - sin(2 pi t/T)/(2 pi)``) are built analytically by
:func:`manoeuvre`; a user's own samples become a trajectory through
:meth:`Trajectory.from_samples`, differentiated by a spline.

Every machine also has one *DOF manoeuvre* per degree of freedom, sized to its own workspace and
limits (:func:`dof_manoeuvres`, named by :func:`manoeuvre_names`): that coordinate alone, the others
held at the neutral pose, on three rest-to-rest cycloids, neutral -> ``neutral + e (high - neutral)``
in ``T/4`` -> ``neutral + e (low - neutral)`` in ``T/2`` -> neutral in ``T/4``, where ``[low, high]``
is the machine's excursion in that coordinate from neutral (the workspace's ``excursions``) and ``e``
the extent (default :data:`EXTENT`, 80 %). This module imports no machine: what the sizing needs of
one comes as a :class:`ManoeuvreRoom` (the CLI builds it from a parameter file,
:func:`motionbase.cli._common.manoeuvre_room`). The period ``T`` is the shortest, at least
:data:`MIN_PERIOD`, that keeps every leg speed within ``LIMIT_SHARE`` (90 %) of ``legs.speed_max``,
every leg force's dynamic part within 90 % of the room ``legs.force_range`` leaves the static force,
and each coordinate's acceleration and jerk within 90 % of the ``[motion]`` limits, rounded up to
0.1 s. The time-scaled path makes this exact: speeds go as ``1/T``, accelerations and the dynamic
forces ``f - f_static`` as ``1/T^2``, jerks as ``1/T^3``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

__all__ = ["Trajectory", "TrajectoryError", "manoeuvre", "MANOEUVRES", "cycloid", "DofManoeuvre",
           "dof_manoeuvres", "manoeuvre_names", "dof_manoeuvre_names", "excursion_profile", "join",
           "EXTENT", "MIN_PERIOD", "LIMIT_SHARE", "RPH3_DOF_MANOEUVRES", "STEWART6_DOF_MANOEUVRES",
           "ManoeuvreRoom"]

#: the paper's manoeuvres (eq. 46, 48) of the paper's machine
MANOEUVRES = ("heave", "roll", "pitch", "rph")
#: the paper's machine's DOF manoeuvres are named by its coordinates (``heave``, ``roll``, ``pitch``,
#: ``rph`` stay the paper's manoeuvres, whose amplitudes its study and figures are made of)
RPH3_DOF_MANOEUVRES = ("h", "phi", "psi")
#: the Stewart platform's DOF manoeuvres, named by its DOFs
STEWART6_DOF_MANOEUVRES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: a DOF manoeuvre goes this fraction of the machine's excursion from neutral, each way
EXTENT = 0.8
#: the shortest period of a DOF manoeuvre (the paper's T), s
MIN_PERIOD = 3.0
#: the share of each limit a DOF manoeuvre's period leaves it at most
LIMIT_SHARE = 0.9
SPLINES = ("quintic", "cubic", "smoothing")


class TrajectoryError(ValueError):
    """Trajectory samples are unusable (the message names the row or the option)."""


@dataclass(frozen=True)
class Trajectory:
    """Samples ``t`` (N,), pose ``x`` (N, n) = ``[h, phi, psi]`` (the paper's machine; a Stewart
    platform's six coordinates ``surge .. yaw`` when n = 6), ``dx`` and ``ddx`` (N, n).

    Units: seconds, metres, radians.
    """

    t: np.ndarray
    x: np.ndarray
    dx: np.ndarray
    ddx: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1:
            raise TrajectoryError(f"t must be one-dimensional, got shape {t.shape}")
        x = np.asarray(self.x, dtype=float)
        n = x.shape[1] if x.ndim == 2 and x.shape[1] > 0 else 3   # the pose coordinates of any machine
        for name in ("x", "dx", "ddx"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (t.size, n):
                raise TrajectoryError(f"{name} must have shape ({t.size}, {n}), got {a.shape}")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "t", t)

    def __len__(self) -> int:
        return self.t.size

    @property
    def h(self) -> np.ndarray:
        return self.x[:, 0]

    @property
    def phi(self) -> np.ndarray:
        return self.x[:, 1]

    @property
    def psi(self) -> np.ndarray:
        return self.x[:, 2]

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter((self.x, self.dx, self.ddx))

    @classmethod
    def from_samples(
        cls,
        t: np.ndarray,
        x: np.ndarray,
        dx: np.ndarray | None = None,
        ddx: np.ndarray | None = None,
        spline: str = "quintic",
        smoothing: float | None = None,
        names: tuple[str, ...] = ("h", "phi", "psi"),
    ) -> Trajectory:
        """A trajectory from pose samples ``x`` (N, n) named ``names`` (default the paper's machine's
        ``h, phi, psi``); missing rates come from a spline.

        ``spline`` is ``"quintic"`` (default: interpolating B-spline of degree 5,
        exact for polynomials up to degree 5, good second derivatives on a fine
        grid), ``"cubic"`` (interpolating, not-a-knot) or ``"smoothing"`` (a
        penalised cubic smoothing spline, for noisy data; ``smoothing`` is its
        ``lam``, ``None`` picks it by generalised cross-validation). Rates given
        by the caller are used as they are. Times must be finite and strictly
        increasing; the error names the first bad row, counted from 1 (in a CSV file
        with a header, row ``k`` is line ``k + 1``).
        """
        t = np.asarray(t, dtype=float)
        x = np.asarray(x, dtype=float)
        names = tuple(names)
        if t.ndim != 1 or x.shape != (t.size, len(names)):
            raise TrajectoryError(f"need t (N,) and x (N, {len(names)}), got {t.shape} and {x.shape}")
        from .tables import first_nonfinite

        groups = [(cols, a) for cols, a in ((("t",), t[:, None]), (names, x),
                                            (tuple(f"d{n}" for n in names), dx),
                                            (tuple(f"dd{n}" for n in names), ddx))
                  if a is not None]
        bad = first_nonfinite(groups)
        if bad:
            raise TrajectoryError(f"row {bad[0]}: {bad[1]} is NaN or infinite")
        if t.size < 6:
            raise TrajectoryError(f"need at least 6 samples, got {t.size}")
        step = np.diff(t)
        if np.any(step <= 0):
            i = int(np.argmax(step <= 0)) + 1
            raise TrajectoryError(
                f"row {i + 1}: time {float(t[i]):.10g} s is not after the previous time "
                f"{float(t[i - 1]):.10g} s"
            )
        if (dx is None or ddx is None):
            dx_s, ddx_s = _spline_rates(t, x, spline, smoothing)
            dx = dx_s if dx is None else dx
            ddx = ddx_s if ddx is None else ddx
        return cls(t, x, np.asarray(dx, float), np.asarray(ddx, float))


def _spline_rates(
    t: np.ndarray, x: np.ndarray, spline: str, smoothing: float | None
) -> tuple[np.ndarray, np.ndarray]:
    from scipy import interpolate

    if spline == "quintic":
        f = interpolate.make_interp_spline(t, x, k=5, axis=0)
        return f(t, 1), f(t, 2)
    if spline == "cubic":
        f = interpolate.CubicSpline(t, x, axis=0, bc_type="not-a-knot")
        return f(t, 1), f(t, 2)
    if spline == "smoothing":
        f = interpolate.make_smoothing_spline(t, x, lam=smoothing, axis=0)
        return f(t, 1), f(t, 2)
    raise TrajectoryError(f"spline must be one of {', '.join(SPLINES)}, got {spline!r}")


TRAJECTORY_COLUMNS = ("t", "h", "phi", "psi")
RATE_COLUMNS = ("dh", "dphi", "dpsi", "ddh", "ddphi", "ddpsi")


def load_trajectory_csv(path: str, spline: str = "quintic", smoothing: float | None = None,
                        names: tuple[str, ...] = TRAJECTORY_COLUMNS[1:]) -> Trajectory:
    """A trajectory from a CSV file with columns ``t`` and the pose coordinates ``names`` (SI, radians;
    default the paper's machine's ``h,phi,psi``, a machine model's ``dof_names`` for another machine).

    If the file also has every ``d<name>`` and ``dd<name>`` they are used; otherwise the rates come
    from the spline (see :meth:`Trajectory.from_samples`). Errors (:class:`TrajectoryError`) name the
    file and the data row (from 1).
    """
    from .tables import read_csv_columns

    names = tuple(names)
    try:
        cols = read_csv_columns(path, ("t",) + names)
    except ValueError as exc:
        raise TrajectoryError(f"{exc} (a trajectory has columns t,{','.join(names)})") from None
    x = np.stack([cols[c] for c in names], -1)
    dx = ddx = None
    rates = tuple(f"d{n}" for n in names) + tuple(f"dd{n}" for n in names)
    if all(c in cols for c in rates):
        dx = np.stack([cols[c] for c in rates[: len(names)]], -1)
        ddx = np.stack([cols[c] for c in rates[len(names):]], -1)
    try:
        return Trajectory.from_samples(cols["t"], x, dx, ddx, spline=spline, smoothing=smoothing, names=names)
    except TrajectoryError as exc:
        raise TrajectoryError(f"{path}: {exc}") from None


def cycloid(t: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cycloidal rise ``c(t) = t/T - sin(2 pi t/T)/(2 pi)`` and its two derivatives."""
    w = 2.0 * np.pi / period
    c = t / period - np.sin(w * t) / (2.0 * np.pi)
    dc = (1.0 - np.cos(w * t)) / period
    ddc = w * np.sin(w * t) / period
    return c, dc, ddc


def manoeuvre(
    name: str,
    period: float = 3.0,
    samples: int = 301,
    heave: float = 1.2,
    heave_range: tuple[float, float] = (1.0, 1.4),
    amplitude: float = np.pi / 6,
    times: np.ndarray | None = None,
) -> Trajectory:
    """One of the paper's cycloidal manoeuvres (eq. 46, 48) on ``t = linspace(0, T, samples)``.

    ``times`` evaluates it at other instants instead (any shape-(N,) array in ``[0, T]``).

    - ``heave``: ``h = h_min + (h_max - h_min) c(t)``, ``phi = psi = 0``;
    - ``roll``: ``phi = amplitude (2 c(t) - 1)``, ``psi = 0``, ``h = heave``;
    - ``pitch``: ``psi = amplitude (2 c(t) - 1)``, ``phi = 0``, ``h = heave``;
    - ``rph``: all three at once.

    Pose, velocity and acceleration are analytic.
    """
    if name not in MANOEUVRES:
        raise TrajectoryError(f"manoeuvre must be one of {', '.join(MANOEUVRES)}, got {name!r}")
    if not (np.isfinite(period) and period > 0):
        raise TrajectoryError(f"period must be a positive number of seconds, got {period}")
    if int(samples) != samples or samples < 2:
        raise TrajectoryError(f"samples must be an integer >= 2, got {samples}")
    if not np.isfinite(heave):
        raise TrajectoryError(f"heave must be finite, got {heave}")
    t = np.linspace(0.0, period, int(samples)) if times is None else np.atleast_1d(
        np.asarray(times, dtype=float))
    c, dc, ddc = cycloid(t, period)
    lo, hi = heave_range
    x = np.zeros((t.size, 3))
    dx = np.zeros_like(x)
    ddx = np.zeros_like(x)
    if name in ("heave", "rph"):
        x[:, 0], dx[:, 0], ddx[:, 0] = lo + (hi - lo) * c, (hi - lo) * dc, (hi - lo) * ddc
    else:
        x[:, 0] = heave
    angle = (amplitude * (2 * c - 1), 2 * amplitude * dc, 2 * amplitude * ddc)
    for j, active in ((1, ("roll", "rph")), (2, ("pitch", "rph"))):
        if name in active:
            x[:, j], dx[:, j], ddx[:, j] = angle
    return Trajectory(t, x, dx, ddx)


# ---------------------------------------------------------------------------- DOF manoeuvres
def dof_manoeuvre_names(machine: str = "rph3") -> tuple[str, ...]:
    """The names of a machine's DOF manoeuvres (``"rph3"`` or ``"stewart6"``), in its DOF order: its
    coordinates' names (this module imports no machine: the test suite holds them equal)."""
    return STEWART6_DOF_MANOEUVRES if machine == "stewart6" else RPH3_DOF_MANOEUVRES


def manoeuvre_names(machine: str = "rph3") -> tuple[str, ...]:
    """Every manoeuvre name a machine takes: the paper's machine the paper's four and ``h, phi, psi``;
    the Stewart platform its six DOF names and ``rph`` (the machine comparison's ±0.1 m, ±15°, ±15°,
    :func:`motionbase.compare_machines.standard_manoeuvre`); both ``all`` (every DOF manoeuvre)."""
    if machine == "stewart6":
        return dof_manoeuvre_names(machine) + ("rph", "all")
    return MANOEUVRES + RPH3_DOF_MANOEUVRES + ("all",)


def excursion_profile(t: np.ndarray, period: float, start: float, high: float, low: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One coordinate on three rest-to-rest cycloids: ``start -> high`` over ``[0, T/4]``, ``high -> low``
    over ``[T/4, 3T/4]``, ``low -> start`` over ``[3T/4, T]``; value, rate and acceleration. Rate and
    acceleration are zero at each joint, so the motion is twice continuously differentiable."""
    t = np.asarray(t, dtype=float)
    knots = (0.0, 0.25 * period, 0.75 * period, period)
    ends = (start, high, low, start)
    x = np.full(t.shape, float(start))
    dx, ddx = np.zeros(t.shape), np.zeros(t.shape)
    for k in range(3):
        a, b = knots[k], knots[k + 1]
        sel = (t >= a) & (t <= b)
        c, dc, ddc = cycloid(t[sel] - a, b - a)
        d = ends[k + 1] - ends[k]
        x[sel], dx[sel], ddx[sel] = ends[k] + d * c, d * dc, d * ddc
    return x, dx, ddx


def _peaks(period: float, start: float, high: float, low: float) -> tuple[float, float]:
    """Peak |acceleration| and |jerk| of :func:`excursion_profile` (a cycloid of ``d`` over ``tau``:
    ``2 pi d / tau^2`` and ``4 pi^2 d / tau^3``)."""
    moves = ((high - start, 0.25 * period), (low - high, 0.5 * period), (start - low, 0.25 * period))
    acc = max(2.0 * np.pi * abs(d) / tau**2 for d, tau in moves)
    jerk = max(4.0 * np.pi**2 * abs(d) / tau**3 for d, tau in moves)
    return float(acc), float(jerk)


@dataclass(frozen=True)
class DofManoeuvre:
    """One DOF manoeuvre (module docstring): ``name`` (the DOF's), ``axis`` its pose column, ``unit``
    (``m`` or ``rad``), the ``neutral`` value, the ``low`` and ``high`` ends reached, the machine's
    ``excursion`` ends in that coordinate, the ``extent``, the ``period`` and what set it
    (``period_set_by``), and the :class:`Trajectory`."""

    name: str
    axis: int
    unit: str
    neutral: float
    low: float
    high: float
    excursion: tuple[float, float]
    extent: float
    period: float
    period_set_by: str
    trajectory: Trajectory

    def describe(self) -> str:
        """One line: where it goes and why its period is what it is."""
        s, u = (180.0 / np.pi, "deg") if self.unit == "rad" else (1.0, "m")
        lo, hi = (v * s for v in self.excursion)
        return (f"{self.name}: {self.low * s:.4g} .. {self.high * s:.4g} {u} about "
                f"{self.neutral * s:.4g} {u} ({100 * self.extent:.3g} % of the way to each end of the "
                f"excursion {lo:.4g} .. {hi:.4g} {u}), T = {self.period:g} s ({self.period_set_by})")

    def as_dict(self) -> dict:
        return {"manoeuvre": self.name, "unit": self.unit, "neutral": self.neutral, "low": self.low,
                "high": self.high, "excursion": list(self.excursion), "extent": self.extent,
                "period_s": self.period, "period_set_by": self.period_set_by}


@dataclass(frozen=True)
class ManoeuvreRoom:
    """What sizing a machine's DOF manoeuvres needs of it, given by the caller (this module imports no
    machine; the CLI builds it for either machine, :func:`motionbase.cli._common.manoeuvre_room`):
    ``dof_names`` and ``dof_units`` (``m``/``rad``) of its pose coordinates, the ``neutral`` pose (n,),
    per coordinate its ``excursions`` ``(low, high)`` from neutral (absolute), the ``[motion]`` limits
    ``acceleration_max`` and ``jerk_max`` (n,), ``legs.speed_max`` and ``legs.force_range`` (``None``:
    not given), and ``leg_rates(x, dx)`` and ``leg_forces(x, dx, ddx)`` of sample batches (N, n) ->
    (N, legs) (needed only with a speed or force limit)."""

    dof_names: tuple[str, ...]
    dof_units: tuple[str, ...]
    neutral: np.ndarray
    excursions: tuple[tuple[float, float], ...]
    acceleration_max: np.ndarray
    jerk_max: np.ndarray
    speed_max: float | None = None
    force_range: tuple[float, float] | None = None
    leg_rates: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    leg_forces: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None


def _shortest_period(room: ManoeuvreRoom, axis: int, high: float, low: float, grid: int = 1201
                     ) -> tuple[float, str]:
    """The shortest period of a DOF manoeuvre that keeps every given limit within :data:`LIMIT_SHARE`
    (module docstring), at least :data:`MIN_PERIOD`, rounded up to 0.1 s; and the limit that sets it."""
    x0 = room.neutral[axis]
    need = {f"the {MIN_PERIOD:g} s minimum": MIN_PERIOD}
    name = room.dof_names[axis]
    acc, jerk = _peaks(1.0, x0, high, low)
    need[f"acceleration_max {name}"] = float(np.sqrt(acc / (LIMIT_SHARE * room.acceleration_max[axis])))
    need[f"jerk_max {name}"] = float(np.cbrt(jerk / (LIMIT_SHARE * room.jerk_max[axis])))
    if room.speed_max is not None or room.force_range is not None:
        s = np.linspace(0.0, 1.0, grid)
        x = np.tile(room.neutral, (grid, 1))
        dx, ddx = np.zeros_like(x), np.zeros_like(x)
        x[:, axis], dx[:, axis], ddx[:, axis] = excursion_profile(s, 1.0, x0, high, low)
        if room.speed_max is not None:
            dq = np.abs(room.leg_rates(x, dx))       # leg rates at T = 1 s; at T they are dq / T
            leg = int(np.argmax(dq.max(axis=0)))
            need[f"speed_max leg {leg + 1}"] = float(dq[:, leg].max() / (LIMIT_SHARE * room.speed_max))
        if room.force_range is not None:
            lo_f, hi_f = room.force_range
            f_static = room.leg_forces(x, np.zeros_like(x), np.zeros_like(x))
            static = np.flatnonzero(((f_static < lo_f) | (f_static > hi_f)).any(axis=0))
            if not static.size:
                dyn = room.leg_forces(x, dx, ddx) - f_static  # at T = 1 s; at T it is dyn / T^2
                up = np.where(dyn > 0, hi_f - f_static, f_static - lo_f)   # what the static force leaves
                t2 = np.abs(dyn) / (LIMIT_SHARE * np.maximum(up, 1e-300))
                i, leg = np.unravel_index(int(np.argmax(t2)), t2.shape)
                need[f"force_range leg {leg + 1}"] = float(np.sqrt(t2[i, leg]))
    why = max(need, key=need.get)
    period = float(np.ceil(need[why] * 10.0 - 1e-9) / 10.0)
    if room.force_range is not None and static.size:
        # no period mends it, and the room left near where it is broken would ask for any period:
        # the force limit does not size this one, check reports it
        legs = ("leg " if static.size == 1 else "legs ") + ", ".join(str(k + 1) for k in static)
        why += (f"; not sized by force_range: the static force of {legs} alone leaves it on the way, "
                "which no period mends (a smaller extent does)")
    return period, why


def dof_manoeuvres(room: ManoeuvreRoom, names: tuple[str, ...] | list[str] | None = None,
                   samples: int = 301, period: float | None = None, extent: float | None = None
                   ) -> list[DofManoeuvre]:
    """The DOF manoeuvres ``names`` (default one per coordinate, in order) of the machine ``room``
    describes (:class:`ManoeuvreRoom`; for a parameter file's machine
    :func:`motionbase.cli._common.manoeuvre_room`), each on ``samples`` samples over its period:
    ``period`` (s) for all, or by default the shortest its limits allow (module docstring); ``extent``
    the fraction of the excursion (default :data:`EXTENT`)."""
    extent = EXTENT if extent is None else float(extent)
    if not (np.isfinite(extent) and 0.0 < extent <= 1.0):
        raise TrajectoryError(f"extent must be in (0, 1], got {extent:g}")
    if int(samples) != samples or samples < 2:
        raise TrajectoryError(f"samples must be an integer >= 2, got {samples}")
    if period is not None and not (np.isfinite(period) and period > 0):
        raise TrajectoryError(f"period must be a positive number of seconds, got {period}")
    names = room.dof_names if names is None else tuple(names)
    out = []
    for name in names:
        if name not in room.dof_names:
            raise TrajectoryError(f"DOF manoeuvre must be one of {', '.join(room.dof_names)}, got {name!r}")
        j = room.dof_names.index(name)
        x0 = float(room.neutral[j])
        lo, hi = room.excursions[j]
        low, high = x0 + extent * (lo - x0), x0 + extent * (hi - x0)
        if period is None:
            T, why = _shortest_period(room, j, high, low)
        else:
            T, why = float(period), "as given"
        t = np.linspace(0.0, T, int(samples))
        x = np.tile(room.neutral, (t.size, 1))
        dx, ddx = np.zeros_like(x), np.zeros_like(x)
        x[:, j], dx[:, j], ddx[:, j] = excursion_profile(t, T, x0, high, low)
        out.append(DofManoeuvre(name, j, room.dof_units[j], x0, low, high, (float(lo), float(hi)), extent,
                                T, why, Trajectory(t, x, dx, ddx)))
    return out


def join(trajectories: list[Trajectory]) -> Trajectory:
    """Trajectories one after another, each one's time going on from the previous one's end, where it
    must begin (pose and rates): the joint sample is kept once. The DOF manoeuvres begin and end at rest
    at neutral, so they join smoothly."""
    if not trajectories:
        raise TrajectoryError("nothing to join")
    first = trajectories[0]
    ts, xs, dxs, ddxs = [first.t - first.t[0]], [first.x], [first.dx], [first.ddx]
    for k, tr in enumerate(trajectories[1:], start=2):
        end = (xs[-1][-1], dxs[-1][-1], ddxs[-1][-1])
        begin = (tr.x[0], tr.dx[0], tr.ddx[0])
        if not all(np.allclose(a, b, rtol=0.0, atol=1e-12) for a, b in zip(end, begin, strict=True)):
            raise TrajectoryError(f"trajectory {k} does not begin where trajectory {k - 1} ends")
        ts.append(tr.t[1:] - tr.t[0] + ts[-1][-1])
        xs.append(tr.x[1:])
        dxs.append(tr.dx[1:])
        ddxs.append(tr.ddx[1:])
    return Trajectory(np.concatenate(ts), np.concatenate(xs), np.concatenate(dxs), np.concatenate(ddxs))
