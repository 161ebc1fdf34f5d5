"""Platform trajectories in task coordinates ``x = (h, phi, psi)``.

A :class:`Trajectory` holds samples of the pose and its first two time
derivatives with a leading time axis. The paper's cycloidal manoeuvres (eq. 46,
48; spec: ``c(t) = t/T - sin(2 pi t/T)/(2 pi)``) are built analytically by
:func:`manoeuvre`; a user's own samples become a trajectory through
:meth:`Trajectory.from_samples`, differentiated by a spline.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

__all__ = ["Trajectory", "TrajectoryError", "manoeuvre", "MANOEUVRES", "cycloid"]

MANOEUVRES = ("heave", "roll", "pitch", "rph")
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
        n = x.shape[1] if x.ndim == 2 and x.shape[1] == 6 else 3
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
    ) -> Trajectory:
        """A trajectory from pose samples; missing rates come from a spline.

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
        if t.ndim != 1 or x.shape != (t.size, 3):
            raise TrajectoryError(f"need t (N,) and x (N, 3), got {t.shape} and {x.shape}")
        from .tables import first_nonfinite

        groups = [(names, a) for names, a in ((("t",), t[:, None]), (("h", "phi", "psi"), x),
                                              (("dh", "dphi", "dpsi"), dx), (("ddh", "ddphi", "ddpsi"), ddx))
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


def load_trajectory_csv(path: str, spline: str = "quintic",
                        smoothing: float | None = None) -> Trajectory:
    """A trajectory from a CSV file with columns ``t,h,phi,psi`` (SI, radians).

    If the file also has all of ``dh,dphi,dpsi,ddh,ddphi,ddpsi`` they are used;
    otherwise the rates come from the spline (see :meth:`Trajectory.from_samples`).
    Errors (:class:`TrajectoryError`) name the file and the data row (from 1).
    """
    from .tables import read_csv_columns

    try:
        cols = read_csv_columns(path, TRAJECTORY_COLUMNS)
    except ValueError as exc:
        raise TrajectoryError(str(exc)) from None
    x = np.stack([cols[c] for c in TRAJECTORY_COLUMNS[1:]], -1)
    dx = ddx = None
    if all(c in cols for c in RATE_COLUMNS):
        dx = np.stack([cols[c] for c in RATE_COLUMNS[:3]], -1)
        ddx = np.stack([cols[c] for c in RATE_COLUMNS[3:]], -1)
    try:
        return Trajectory.from_samples(cols["t"], x, dx, ddx, spline=spline, smoothing=smoothing)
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
