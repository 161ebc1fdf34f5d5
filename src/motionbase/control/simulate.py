"""Closing the loop: a controller at its own rate, a zero-order hold, the plant in between."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..trajectory import Trajectory
from .controllers import Reference, Sensor
from .plant import Plant

__all__ = ["TrackResult", "track", "reference_at"]


@dataclass(frozen=True)
class TrackResult:
    """A closed-loop run, one row per control period: ``t`` (N,), the reference ``x_ref,
    dx_ref, ddx_ref`` (N, n) (n pose coordinates), the plant's state ``state`` (N, S) (``x =
    state[:, :n]``, ``dx = state[:, n:2n]``), its acceleration ``ddx`` (N, n) and the forces ``f`` (N, m)
    the actuators apply at that instant, the commands ``u`` (N, m), the measured legs ``q_meas``
    (N, m), and the wall time of the run (timed from the second step, scaled to all of them:
    the first loads the compiled kernels)."""

    t: np.ndarray
    x_ref: np.ndarray
    dx_ref: np.ndarray
    ddx_ref: np.ndarray
    state: np.ndarray
    ddx: np.ndarray
    f: np.ndarray
    u: np.ndarray
    q_meas: np.ndarray
    wall_s: float
    substeps: int

    @property
    def n_dof(self) -> int:
        return self.x_ref.shape[1]

    @property
    def x(self) -> np.ndarray:
        return self.state[:, :self.n_dof]

    @property
    def dx(self) -> np.ndarray:
        return self.state[:, self.n_dof:2 * self.n_dof]

    @property
    def error(self) -> np.ndarray:
        """``x_ref - x`` (N, n)."""
        return self.x_ref - self.x


def reference_at(traj: Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The trajectory's pose, rate and acceleration at times ``t``: a quintic Hermite
    interpolation of its samples (exact for the samples; held at the ends)."""
    from scipy.interpolate import BPoly

    tt = np.clip(t, traj.t[0], traj.t[-1])
    if np.array_equal(tt, traj.t):
        return traj.x.copy(), traj.dx.copy(), traj.ddx.copy()
    out = []
    for j in range(traj.x.shape[1]):
        yi = np.stack([traj.x[:, j], traj.dx[:, j], traj.ddx[:, j]], -1)
        p = BPoly.from_derivatives(traj.t, yi)
        out.append((p(tt), p(tt, 1), p(tt, 2)))
    return tuple(np.stack([o[k] for o in out], -1) for k in range(3))


def track(plant: Plant, controller, traj: Trajectory, rate: float | None = None, sensor: Sensor | None = None,
          settle: float = 0.0, start: np.ndarray | None = None) -> TrackResult:
    """Run ``controller`` on ``plant`` along ``traj``.

    The controller runs at ``rate`` (default its own ``rate``): at each tick it gets the
    sensor's measurement and the reference, and its command is held until the next tick.
    The plant starts at rest at ``start`` (default: the trajectory's first pose) with the
    actuators holding it, and a controller with a ``start`` method is told those holding
    forces (a bumpless start); ``settle`` seconds at the first pose come first.
    """
    if traj.x.shape[1] != plant.n_dof:
        raise ValueError(f"the trajectory has {traj.x.shape[1]} pose coordinates, the plant's machine "
                         f"{plant.n_dof} ({', '.join(plant.dof_names)})")
    rate = float(controller.rate if rate is None else rate)
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"the control rate must be > 0 Hz, got {rate:g}")
    dt = 1.0 / rate
    n = int(math.floor((traj.t[-1] - traj.t[0] + settle) * rate + 1e-9)) + 1
    t = traj.t[0] - settle + dt * np.arange(n)
    xr, dxr, ddxr = reference_at(traj, t)
    s, _ = plant.rest_state(traj.x[0] if start is None else start)
    nd, m = plant.n_dof, plant.n_legs
    sensor = Sensor() if sensor is None else sensor
    sensor.reset()
    if hasattr(controller, "reset"):
        controller.reset()
    if hasattr(controller, "start"):  # bumpless: the loop closes on the forces holding the machine
        controller.start(plant.forces(s, plant.rest_state(s[:nd])[1]))
    N = plant.n_states
    S = np.empty((n, N))
    DDX = np.empty((n, nd))
    F, U, QM = (np.empty((n, m)) for _ in range(3))
    ref = Reference()
    substeps = 0
    began = time.perf_counter()
    for k in range(n):
        if k == 1:  # time from the second step: the first loads the compiled kernels
            began = time.perf_counter()
        m = sensor.measure(plant, s, dt)
        ref.x, ref.dx, ref.ddx = xr[k], dxr[k], ddxr[k]
        u = controller.update(t[k], m, ref)
        S[k] = s
        U[k] = u
        QM[k] = m.q
        substeps += plant.step(s, u, dt)
        F[k] = plant.f
        DDX[k] = plant.ds[nd:2 * nd]
        if k % 64 == 0 and not np.isfinite(s).all():
            raise FloatingPointError(f"the closed loop diverged by t = {t[k]:.4g} s (state not finite)")
    if not np.isfinite(S).all():
        raise FloatingPointError("the closed loop diverged (state not finite)")
    wall = (time.perf_counter() - began) * n / max(n - 1, 1)
    return TrackResult(t, xr, dxr, ddxr, S, DDX, F, U, QM, wall, substeps)
