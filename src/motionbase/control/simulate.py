"""Closing the loop: a controller at its own rate, a zero-order hold, the plant in between."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..trajectory import Trajectory
from .controllers import Reference, Sensor
from .plant import Plant

__all__ = ["TrackResult", "track", "reference_at", "lead_in"]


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
    lead_in: int = 0

    @property
    def given(self) -> slice:
        """The rows on the reference as given (from its first sample on); the ``lead_in`` rows before
        them are the settle, on the lead-in :func:`track` made (``x_ref`` there is that lead-in)."""
        return slice(self.lead_in, None)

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
        """``x_ref - x`` (N, n): against the reference as given from row ``lead_in`` on
        (``res.error[res.given]``), against the lead-in before."""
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


def lead_in(x_start: np.ndarray, x0: np.ndarray, dx0: np.ndarray, ddx0: np.ndarray, duration: float,
            t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose, rate and acceleration at times ``t`` (``0 <= t <= duration``) of the quintic that leaves
    ``x_start`` at rest (rate and acceleration 0) at ``t = 0`` and arrives at ``duration`` on the state
    ``(x0, dx0, ddx0)`` (continuous in pose, rate and acceleration at both ends). From ``x_start = x0``
    at rest it stays there; with a rate ``v`` to reach it first backs off by ``0.2 v duration`` and
    peaks at about ``4 |v| / duration`` of acceleration (a 1 Hz, 10 deg roll sine over 0.2 s: 2.5 deg,
    21.6 rad/s^2)."""
    T = float(duration)
    tau = np.clip(np.asarray(t, float) / T, 0.0, 1.0)[:, None]
    t2, t3 = tau * tau, tau**3
    # the three shapes: pose (10 t^3 - 15 t^4 + 6 t^5), rate (-4 t^3 + 7 t^4 - 3 t^5), acceleration
    # (t^3 - 2 t^4 + t^5) / 2; and their first and second derivatives in tau
    P = np.stack([t3 * (10 - 15 * tau + 6 * t2), t3 * (-4 + 7 * tau - 3 * t2),
                  0.5 * t3 * (1 - 2 * tau + t2)])
    D = np.stack([t2 * (30 - 60 * tau + 30 * t2), t2 * (-12 + 28 * tau - 15 * t2),
                  0.5 * t2 * (3 - 8 * tau + 5 * t2)])
    A = np.stack([tau * (60 - 180 * tau + 120 * t2), tau * (-24 + 84 * tau - 60 * t2),
                  0.5 * tau * (6 - 24 * tau + 20 * t2)])
    x_start = np.asarray(x_start, float)
    c = np.stack([np.asarray(x0, float) - x_start, np.asarray(dx0, float) * T,
                  np.asarray(ddx0, float) * T * T])
    x = x_start + np.einsum("kij,kj->ij", P, c)
    return x, np.einsum("kij,kj->ij", D, c) / T, np.einsum("kij,kj->ij", A, c) / (T * T)


def _check_reference(plant: Plant, t: np.ndarray, xr: np.ndarray, dxr: np.ndarray, ddxr: np.ndarray) -> None:
    """The reference (lead-in included) inside the machine's workspace before the run: the machine
    model's leg forces along it, which refuse a pose outside the heave or attitude range, one a leg
    cannot reach, or a singular one (:class:`~motionbase.errors.OutsideWorkspaceError`, here naming the
    reference's time); a reference the machine cannot hold is said so, not found by a controller whose
    measured legs did not assemble."""
    from ..errors import OutsideWorkspaceError
    from ..machines import machine_model

    model = machine_model(plant.params)
    try:
        model.leg_forces(xr, dxr, ddxr)
    except OutsideWorkspaceError as exc:
        # the first sample it refuses, found sample by sample (the error path only): its time
        k = next((i for i in range(t.size) if not _holds(model, xr[i], dxr[i], ddxr[i])), None)
        at = f" at t = {t[k]:.4g} s" if k is not None else ""
        raise type(exc)(f"the reference leaves the workspace{at}: {exc}") from None


def _holds(model, x, dx, ddx) -> bool:
    from ..errors import OutsideWorkspaceError

    try:
        model.leg_forces(x[None], dx[None], ddx[None])
    except OutsideWorkspaceError:
        return False
    return True


def track(plant: Plant, controller, traj: Trajectory, rate: float | None = None, sensor: Sensor | None = None,
          settle: float = 0.0, start: np.ndarray | None = None) -> TrackResult:
    """Run ``controller`` on ``plant`` along ``traj``.

    The controller runs at ``rate`` (default its own ``rate``): at each tick it gets the
    sensor's measurement and the reference, and its command is held until the next tick.

    How the run starts, so that the controller tracks the trajectory as given from its first
    sample on, whatever its first rate and acceleration:

    - ``settle = 0``: the plant starts on the trajectory's first state, its pose *and* rate, the
      actuators applying the forces that give the (true) platform the first sample's acceleration
      (:meth:`~motionbase.control.plant.Plant.state_on`; at rest for a trajectory that starts at rest).
    - ``settle > 0``: the plant starts at rest at the first pose (or at ``start``) with the actuators
      holding it, and for ``settle`` seconds the controller follows a lead-in (:func:`lead_in`, a
      quintic) from there, at rest, to the first sample's pose, rate and acceleration; for a
      trajectory that starts at rest at its first pose that is ``settle`` seconds held there.
      The result's first ``lead_in`` rows are that settle (:attr:`TrackResult.given` selects the rest).
    - ``start`` with ``settle = 0``: the plant starts at rest at ``start`` and the trajectory begins at
      once (an initial-error response).

    A controller with a ``start`` method is told the forces the actuators apply at the first instant
    (a bumpless start): its first update, on the first reference sample (on the lead-in: at rest at
    its start), fixes its constant offset, so the offset is the difference between the machine and
    the controller's model at that state, not a reference moving away from a plant at rest.
    """
    if traj.x.shape[1] != plant.n_dof:
        raise ValueError(f"the trajectory has {traj.x.shape[1]} pose coordinates, the plant's machine "
                         f"{plant.n_dof} ({', '.join(plant.dof_names)})")
    rate = float(controller.rate if rate is None else rate)
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"the control rate must be > 0 Hz, got {rate:g}")
    if not (math.isfinite(settle) and settle >= 0):
        raise ValueError(f"the settle must be >= 0 s, got {settle:g}")
    dt = 1.0 / rate
    n = int(math.floor((traj.t[-1] - traj.t[0] + settle) * rate + 1e-9)) + 1
    t = traj.t[0] - settle + dt * np.arange(n)
    n_lead = int(np.count_nonzero(t < traj.t[0] - 1e-9 * dt)) if settle > 0 else 0
    xr, dxr, ddxr = reference_at(traj, t)
    x_first = np.asarray(traj.x[0] if start is None else start, dtype=np.float64)
    if n_lead:  # the settle: from rest at the first pose (or ``start``) onto the first sample's state
        xr[:n_lead], dxr[:n_lead], ddxr[:n_lead] = lead_in(x_first, traj.x[0], traj.dx[0], traj.ddx[0],
                                                           settle, t[:n_lead] - t[0])
    _check_reference(plant, t, xr, dxr, ddxr)
    if settle > 0 or start is not None:
        s, u0 = plant.rest_state(x_first)
    else:  # on the trajectory's first state, moving if it moves
        s, u0 = plant.state_on(traj.x[0], traj.dx[0], traj.ddx[0])
    nd, m = plant.n_dof, plant.n_legs
    sensor = Sensor() if sensor is None else sensor
    sensor.reset()
    if hasattr(controller, "reset"):
        controller.reset()
    if hasattr(controller, "start"):  # bumpless: the loop closes on the forces the actuators apply
        controller.start(plant.forces(s, u0))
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
        m = sensor.measure(plant, s, dt, check=False)   # checked every 64 steps
        ref.x, ref.dx, ref.ddx = xr[k], dxr[k], ddxr[k]
        u = controller.update(t[k], m, ref)
        S[k] = s
        U[k] = u
        QM[k] = m.q
        substeps += plant.step(s, u, dt, check=False)   # the run is checked whole at its end
        F[k] = plant.f
        DDX[k] = plant.ds[nd:2 * nd]
        if k % 64 == 0 and not np.isfinite(s).all():
            raise FloatingPointError(f"the closed loop diverged by t = {t[k]:.4g} s (state not finite)")
    if not np.isfinite(S).all():
        raise FloatingPointError("the closed loop diverged (state not finite)")
    wall = (time.perf_counter() - began) * n / max(n - 1, 1)
    return TrackResult(t, xr, dxr, ddxr, S, DDX, F, U, QM, wall, substeps, n_lead)
