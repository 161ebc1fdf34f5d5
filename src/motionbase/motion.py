"""The motion a machine follows: judged from its poses alone, between the samples as well as at them.

A machine's servo loop does not see the rates and accelerations written beside the poses it
receives: it follows the poses. So every judgement here starts from the poses and their times:

- **Accelerations and jerks from the poses alone** (:func:`pose_differences`): second and third
  divided differences, ``2 x[t0, t1, t2]`` and ``6 x[t0, t1, t2, t3]`` (for evenly spaced samples
  ``(x_{k+1} - 2 x_k + x_{k-1}) / dt^2`` and the third difference over ``dt^3``). For a motion
  with bounded acceleration and jerk they are weighted means of them (B-spline weights: positive,
  summing to one), so they can be held against ``acceleration_max`` and ``jerk_max`` directly.
- **Between the samples** (:func:`between_samples`): the interpolation a machine's servo would
  follow, documented as the not-a-knot cubic spline through the poses alone (SciPy's
  ``CubicSpline``), evaluated ``per_interval`` times in every interval; its first and second
  derivatives give the rates and accelerations from which leg speeds and leg forces follow.
- **Smoothness** (:func:`smoothness`): per pose coordinate the jerk p99 and maximum from the poses,
  the share of samples where the acceleration's change flips sign and flips back at once
  (*chatter*, a zig-zag of the acceleration: three successive changes of alternating signs, each
  above 5 % of ``jerk_max dt``; a smooth motion through an extremum of its acceleration flips once,
  turbulence cued at 100 Hz on a 1-2 Hz carrier does so on 1-2 % of the samples, a plan that
  alternates on every sample on all of them), and per axis the RMS of the specific force at the
  pilot's head above 5 Hz (a fourth-order Butterworth high-pass run forwards and backwards): a buzz
  a rider feels.
- **Limits** (:func:`motion_limit_violations`): ``acceleration_max`` and ``jerk_max`` against the
  poses' own differences, as ``motionbase check`` reports them beside every other limit.
- **Ramps** (:func:`ramp_profile`): the time scaling ``s(t)`` from 0 to 1 at rest at both ends
  that the live driver's engaging and parking ramps follow, planned by Ruckig (time-optimal and
  jerk-limited, with a minimum duration) under the velocity, acceleration and jerk that keep the
  ramp's path inside the leg speed and the ``[motion]`` limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["pose_differences", "between_samples", "sign_flip_share", "smoothness", "Smoothness",
           "RunningSmoothness", "MotionViolation", "motion_limit_violations",
           "ramp_profile", "resample_uniform", "HIGH_PASS_HZ", "FLIP_SHARE"]

#: the frequency above which the head's specific force counts as buzz (Hz)
HIGH_PASS_HZ = 5.0
#: an acceleration change below this share of ``jerk_max dt`` is too small to count as a flip
FLIP_SHARE = 0.05


def pose_differences(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations (N - 2, n) and jerks (N - 3, n) of the poses ``x`` (N, n) at times ``t`` (N,)
    from their divided differences alone: ``2 x[t_k, t_k+1, t_k+2]`` and ``6 x[t_k .. t_k+3]``."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    d1 = np.diff(x, axis=0) / np.diff(t)[:, None]
    d2 = np.diff(d1, axis=0) / (t[2:] - t[:-2])[:, None]
    d3 = np.diff(d2, axis=0) / (t[3:] - t[:-3])[:, None]
    return 2.0 * d2, 6.0 * d3


def _zigzag(da: np.ndarray, big: np.ndarray) -> np.ndarray:
    """Where three successive changes alternate in sign, each above the threshold ((k - 2, n) bools)."""
    s = np.sign(da)
    return (s[1:-1] != s[:-2]) & (s[2:] != s[1:-1]) & big[:-2] & big[1:-1] & big[2:]


def sign_flip_share(t: np.ndarray, x: np.ndarray, jerk_max: np.ndarray) -> np.ndarray:
    """Per coordinate, the share of samples where the acceleration's change (from the poses) flips
    sign and flips back at once, each change above ``FLIP_SHARE`` of ``jerk_max dt`` (module
    docstring: chatter, not an extremum)."""
    acc, _ = pose_differences(t, x)
    if acc.shape[0] < 4:
        return np.zeros(acc.shape[1])
    da = np.diff(acc, axis=0)
    dt = float(np.median(np.diff(t)))
    big = np.abs(da) > FLIP_SHARE * np.asarray(jerk_max, float) * dt
    return _zigzag(da, big).sum(0) / float(np.asarray(t).size)


def between_samples(t: np.ndarray, x: np.ndarray, per_interval: int = 8
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The motion a machine follows through the poses ``x`` (N, n) at times ``t``: the not-a-knot cubic
    spline through the poses alone, at the samples and ``per_interval - 1`` points inside every
    interval; returns ``t, x, dx, ddx`` there."""
    from scipy.interpolate import CubicSpline

    t = np.asarray(t, float)
    if t.size < 4:
        raise ValueError("a motion needs at least 4 samples to be interpolated")
    if per_interval < 1:
        raise ValueError(f"per_interval must be >= 1, got {per_interval}")
    sp = CubicSpline(t, np.asarray(x, float), axis=0, bc_type="not-a-knot")
    u = np.linspace(0.0, 1.0, per_interval, endpoint=False)
    td = np.concatenate([(t[:-1, None] + u[None] * np.diff(t)[:, None]).ravel(), t[-1:]])
    return td, sp(td), sp(td, 1), sp(td, 2)


@dataclass(frozen=True)
class Smoothness:
    """How smooth a commanded motion is (:func:`smoothness`), per pose coordinate (``dof_names``)
    and per head axis (aircraft x, y, z)."""

    dof_names: tuple[str, ...]
    acceleration_max: np.ndarray     # from the poses, per coordinate
    jerk_p99: np.ndarray
    jerk_max: np.ndarray
    flip_share: np.ndarray
    head_rms_above_hz: np.ndarray    # m/s^2, specific force at the head above HIGH_PASS_HZ
    limits_acceleration: np.ndarray
    limits_jerk: np.ndarray

    def rough(self, tolerance: float = 0.05, flips: float = 0.01) -> list[str]:
        """What makes the motion rough: an acceleration or jerk from the poses above its
        ``[motion]`` limit (by more than ``tolerance``, for discretisation), or acceleration changes
        flipping sign on more than ``flips`` of the samples; each as the user reads it."""
        out = []
        for k, name in enumerate(self.dof_names):
            if self.acceleration_max[k] > self.limits_acceleration[k] * (1 + tolerance):
                out.append(f"acceleration_max {name}: {self.acceleration_max[k]:.3g} from the poses against "
                           f"{self.limits_acceleration[k]:g}")
            if self.jerk_max[k] > self.limits_jerk[k] * (1 + tolerance):
                out.append(f"jerk_max {name}: {self.jerk_max[k]:.3g} from the poses against "
                           f"{self.limits_jerk[k]:g}")
            if self.flip_share[k] > flips:
                out.append(f"chatter {name}: the acceleration's change flips sign on "
                           f"{100 * self.flip_share[k]:.1f} % of the samples")
        return out

    def as_dict(self) -> dict[str, Any]:
        per = {name: {"acceleration_max": float(self.acceleration_max[k]),
                      "jerk_p99": float(self.jerk_p99[k]), "jerk_max": float(self.jerk_max[k]),
                      "flip_share": float(self.flip_share[k]),
                      "limit_acceleration": float(self.limits_acceleration[k]),
                      "limit_jerk": float(self.limits_jerk[k])}
               for k, name in enumerate(self.dof_names)}
        head = {a: float(v) for a, v in zip(("x", "y", "z"), self.head_rms_above_hz, strict=True)}
        return {"per_dof": per, f"head_specific_force_rms_above_{HIGH_PASS_HZ:g}_hz": head,
                "rough": self.rough()}


def _high_pass_rms(t: np.ndarray, y: np.ndarray, hz: float) -> np.ndarray:
    from scipy.signal import butter, sosfiltfilt

    dt = float(np.median(np.diff(t)))
    nyq = 0.5 / dt
    if hz >= 0.95 * nyq or y.shape[0] < 30:
        return np.zeros(y.shape[1])
    sos = butter(4, hz / nyq, btype="highpass", output="sos")
    return np.sqrt(np.mean(sosfiltfilt(sos, y, axis=0) ** 2, axis=0))


def smoothness(machine, t: np.ndarray, x: np.ndarray) -> Smoothness:
    """The smoothness of the poses ``x`` (N, n) at times ``t`` commanded to ``machine`` (module
    docstring): everything from the poses alone (the head's specific force from the rates and
    accelerations of the spline through them, :func:`between_samples` at the samples)."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    acc, jerk = pose_differences(t, x)
    n = x.shape[1]
    amax = np.abs(acc).max(0) if acc.size else np.zeros(n)
    jp99 = np.percentile(np.abs(jerk), 99, axis=0) if jerk.size else np.zeros(n)
    jmax = np.abs(jerk).max(0) if jerk.size else np.zeros(n)
    flips = sign_flip_share(t, x, machine.jerk_max)
    if t.size >= 4:
        _, xs, dxs, ddxs = between_samples(t, x, 1)
        f, _ = machine.cues(xs, dxs, ddxs)
        head = _high_pass_rms(t, np.asarray(f, float), HIGH_PASS_HZ)
    else:
        head = np.zeros(3)
    return Smoothness(tuple(machine.dof_names), amax, jp99, jmax, flips, head,
                      np.asarray(machine.acceleration_max, float), np.asarray(machine.jerk_max, float))


def resample_uniform(t: np.ndarray, rate: float) -> np.ndarray:
    """The times ``t[0], t[0] + 1/rate, ...`` up to ``t[-1]``: a fixed-rate grid over a recording."""
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"the rate must be > 0 Hz, got {rate!r}")
    n = int(math.floor((t[-1] - t[0]) * rate + 1e-9)) + 1
    return t[0] + np.arange(n) / rate


def ramp_profile(vmax: float, amax: float, jmax: float, minimum_duration: float):
    """A time scaling ``s(t)`` from 0 to 1, at rest at both ends, planned by Ruckig: time-optimal under
    ``|s'| <= vmax``, ``|s''| <= amax``, ``|s'''| <= jmax`` and at least ``minimum_duration`` long.
    Returns ``(duration, at)`` with ``at(t) -> (s, s', s'')`` (held at 1 after the end)."""
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    for name, v in (("vmax", vmax), ("amax", amax), ("jmax", jmax)):
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"ramp_profile: {name} must be finite and > 0, got {v!r}")
    otg, inp = Ruckig(1), InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [vmax], [amax], [jmax]
    inp.minimum_duration = max(0.0, float(minimum_duration))
    traj = Trajectory(1)
    res = otg.calculate(inp, traj)
    if res not in (Result.Working, Result.Finished):
        raise ValueError(f"ramp_profile: Ruckig could not plan the ramp ({res})")
    T = float(traj.duration)

    def at(t: float) -> tuple[float, float, float]:
        if t >= T:
            return 1.0, 0.0, 0.0
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        p, v, a = traj.at_time(t)
        return float(p[0]), float(v[0]), float(a[0])

    return T, at


class RunningSmoothness:
    """:func:`smoothness` of a command stream fed in chunks (the live loop's log, one second at a time),
    in bounded memory: the jerk's p99 from a histogram (64 bins a decade from ``1e-4 jerk_max`` to
    ``1e3 jerk_max``: within 4 % of the exact percentile), its maximum, the acceleration's maximum and
    the flips exactly (the last samples carried from chunk to chunk), the head's specific force above
    ``HIGH_PASS_HZ`` by a causal fourth-order Butterworth high-pass (its state carried), RMS over the
    stream after the filter's first second."""

    def __init__(self, machine, dt: float) -> None:
        from scipy.signal import butter

        self.machine = machine
        self.dt = float(dt)
        n = machine.n_dof
        self.J = np.asarray(machine.jerk_max, float)
        self.A = np.asarray(machine.acceleration_max, float)
        self.edges = np.logspace(-4, 3, 7 * 64 + 1)   # in units of jerk_max
        self.hist = np.zeros((n, self.edges.size + 1), np.int64)
        self.jmax = np.zeros(n)
        self.amax = np.zeros(n)
        self.flips = np.zeros(n, np.int64)
        self.samples = 0
        self._tail = np.empty((0, n))   # the last three poses
        self._da = np.full((2, n), np.nan)   # the last two changes of the acceleration
        nyq = 0.5 / self.dt
        self._sos = (butter(4, HIGH_PASS_HZ / nyq, btype="highpass", output="sos")
                     if HIGH_PASS_HZ < 0.95 * nyq else None)
        self._zi = None
        self._sq = np.zeros(3)
        self._nsq = 0
        self._skip = int(round(1.0 / self.dt))

    def update(self, x: np.ndarray, dx: np.ndarray, ddx: np.ndarray) -> None:
        """The next commanded samples (evenly ``dt`` apart): poses, rates and accelerations (k, n)."""
        from scipy.signal import sosfilt, sosfilt_zi

        x = np.asarray(x, float)
        if x.shape[0] == 0:
            return
        self.samples += x.shape[0]
        X = np.concatenate([self._tail, x])
        self._tail = X[-3:].copy()
        dt = self.dt
        if X.shape[0] >= 3:
            acc = np.diff(X, 2, axis=0) / dt ** 2
            self.amax = np.maximum(self.amax, np.abs(acc).max(0))
        if X.shape[0] >= 4:
            jerk = np.abs(np.diff(X, 3, axis=0) / dt ** 3)
            self.jmax = np.maximum(self.jmax, jerk.max(0))
            for j in range(x.shape[1]):
                self.hist[j] += np.bincount(np.searchsorted(self.edges, jerk[:, j] / self.J[j]),
                                            minlength=self.hist.shape[1])
            da = np.diff(X, 3, axis=0) * 1.0 / dt ** 2   # the acceleration's change per sample
            da = np.concatenate([self._da, da])
            big = np.abs(da) > FLIP_SHARE * self.J * dt
            self.flips += _zigzag(da, big).sum(0)
            self._da = da[-2:].copy()
        if self._sos is not None:
            f, _ = self.machine.cues(x, dx, ddx)
            f = np.asarray(f, float)
            if self._zi is None:
                self._zi = sosfilt_zi(self._sos)[:, :, None] * f[0][None, None, :]
            y, self._zi = sosfilt(self._sos, f, axis=0, zi=self._zi)
            k = max(0, min(y.shape[0], self._skip))
            self._skip -= k
            self._sq += (y[k:] ** 2).sum(0)
            self._nsq += y.shape[0] - k

    def result(self) -> Smoothness | None:
        """What has been fed so far (``None`` before four samples)."""
        if self.samples < 4:
            return None
        p99 = np.zeros(self.J.size)
        for j in range(self.J.size):
            c = np.cumsum(self.hist[j])
            k = int(np.searchsorted(c, 0.99 * c[-1]))
            top = self.J[j] * (self.edges[min(k, self.edges.size - 1)] if k > 0 else 0.0)
            p99[j] = min(self.jmax[j], top)   # the bin's upper edge, never above the largest seen
        head = np.sqrt(self._sq / self._nsq) if self._nsq else np.zeros(3)
        return Smoothness(tuple(self.machine.dof_names), self.amax.copy(), p99, self.jmax.copy(),
                          self.flips / float(self.samples), head, self.A, self.J)


@dataclass(frozen=True)
class MotionViolation:
    """A ``[motion]`` limit exceeded by the poses' own differences: ``name`` (``jerk_max pitch``), the
    first and worst sample (the first of the samples the difference spans), the worst value, the
    limit and the unit."""

    name: str
    first: int
    worst: int
    value: float
    limit: float
    unit: str

    def as_dict(self, t: np.ndarray | None = None, row_offset: int = 1) -> dict:
        d = {"limit": self.name, "first_row": self.first + row_offset, "worst_row": self.worst + row_offset,
             "worst_value": self.value, "allowed": self.limit, "unit": self.unit}
        if t is not None:
            d["first_t"], d["worst_t"] = float(t[self.first]), float(t[self.worst])
        return d


def motion_limit_violations(machine, t: np.ndarray, x: np.ndarray) -> list[MotionViolation]:
    """``acceleration_max`` and ``jerk_max`` per pose coordinate against the poses' own second and third
    divided differences (:func:`pose_differences`), to within their rounding (a difference of poses of
    size ``|x|`` carries ``2^k eps |x| / dt^k``, and one part in a million of the limit)."""
    acc, jerk = pose_differences(t, x)
    dt = float(np.min(np.diff(t))) if len(t) > 1 else 1.0
    scale = float(np.abs(x).max()) if np.size(x) else 0.0
    eps = np.finfo(float).eps
    out = []
    for what, arr, lim, unit_t, unit_r in (("acceleration_max", acc, machine.acceleration_max, "m/s^2",
                                            "rad/s^2"),
                                           ("jerk_max", jerk, machine.jerk_max, "m/s^3", "rad/s^3")):
        for j, name in enumerate(machine.dof_names):
            if arr.shape[0] == 0:
                continue
            a = np.abs(arr[:, j])
            k = 2 if what == "acceleration_max" else 3
            tol = 1e-6 * lim[j] + 2 ** (k + 1) * eps * scale / dt ** k
            bad = ~(a <= lim[j] + tol)
            if bad.any():
                worst = int(np.nanargmax(np.where(np.isnan(a), np.inf, a)))
                out.append(MotionViolation(f"{what} {name}", int(np.argmax(bad)), worst, float(a[worst]),
                                           float(lim[j]), unit_t if machine.dof_units[j] == "m" else unit_r))
    return out
