"""A road vehicle through the standard driving manoeuvres, as cueing input: a driving source that
runs without a game.

The vehicle is CommonRoad's **multi-body model** (``commonroad-vehicle-models`` on PyPI, TUM:
M. Althoff, G. Würsching, *CommonRoad: Vehicle Models*, 2020; the model of the US DOT's vehicle
dynamics, 29 states: the sprung mass with roll, pitch and heave, two unsprung axles with their own
roll, four wheel speeds, the Pacejka tyre model), with its published parameter sets (1: Ford Escort,
2: BMW 320i, 3: VW Vanagon). It is integrated by SciPy (LSODA) under a driver written here: a pure-
pursuit steering law on the manoeuvre's path (steering rate ``k (delta* - delta)``) and a speed loop
or a braking demand.

Manoeuvres (``MANOEUVRES``):

- ``braking``: straight-line braking (after ISO 21994): 2 s at 100 km/h, then a braking demand of
  8 m/s^2 reached at 40 m/s^3, held down to 3 m/s, then released.
- ``circle``: steady-state circular driving (ISO 4138, constant radius): 2 s straight, then a 40 m
  circle at 12 m/s (3.6 m/s^2), to the right unless ``direction="left"``.
- ``lane-change``: the severe double lane change (ISO 3888-2) at 60 km/h: the standard's section
  lengths (12, 13.5, 11, 12.5, 12 m) and the lane offset for the model's track width ``w``,
  ``(1.1 w + 0.25)/2 + 1 + (w + 1)/2``, the path a cosine between the lanes' centres from the
  middle of each straight lane to the middle of the next; to the left, as the standard. Pure pursuit
  cuts the corners (the BMW reaches 2.8 of the 3.2 m offset): a manoeuvre of the standard's kind,
  not a cone-by-cone test.

Driven straight at speed the model sways on its own (about 0.3 m/s^2 lateral and 0.04 rad/s of roll
rate at 100 km/h, with any of SciPy's integrators and tolerances): the model's, kept, like a road's
texture; in a turn it dies out.

Output, in the spec's cockpit convention (``docs/model.md``; the driver faces forward): the specific
force at the sprung mass's centre (the driver's head offset neglected) in the body axes of the sprung
mass, x forward, y right, z down (standing still ``(0, 0, -9.81)``), the body rates ``(p, q, r)``
and the attitude (roll right side down, pitch nose up, heading clockwise). The model's own axes
differ (x forward, y left, z down for the heave; its roll and pitch were seen to be positive left
side down and nose up: a right turn rolls it negative, braking pitches it negative); the conversion
is in :func:`_outputs`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .flight import Flight

__all__ = ["MANOEUVRES", "VEHICLES", "Drive", "DriveError", "drive", "write_drive_csv"]

MANOEUVRES = ("braking", "circle", "lane-change")
VEHICLES = {1: "Ford Escort", 2: "BMW 320i", 3: "VW Vanagon"}
G_MODEL = 9.81   # the model's own gravity
#: s driven straight before the manoeuvre's time 0 and not output: the model's initial state
#: (``init_mb``) is not its equilibrium (a 0.2 g heave transient in the first second)
SETTLE = 2.0


class DriveError(ValueError):
    """A manoeuvre that cannot be driven as asked (unknown name, bad option), or that the model did
    not complete (the solver failed)."""


@dataclass(frozen=True)
class Drive:
    """A manoeuvre driven: per sample time ``t`` (s), specific force ``f`` (n, 3), body rates
    ``omega`` (n, 3), attitude ``(phi, theta, psi)`` (n, 3), speed (m/s) and position (n, 2; m, the
    model's ground frame)."""

    t: np.ndarray
    f: np.ndarray
    omega: np.ndarray
    attitude: np.ndarray
    speed: np.ndarray
    position: np.ndarray
    name: str

    def flight(self) -> Flight:
        """The cueing inputs as a flight (the format of ``cue`` and ``live --source replay:``)."""
        return Flight(self.t.copy(), self.f.copy(), self.omega.copy(), source=self.name, vehicle="car")


def _cosine(x: float, x0: float, x1: float) -> tuple[float, float]:
    """A 0 -> 1 cosine step over [x0, x1] and its slope."""
    if x <= x0:
        return 0.0, 0.0
    if x >= x1:
        return 1.0, 0.0
    u = (x - x0) / (x1 - x0)
    return 0.5 - 0.5 * math.cos(math.pi * u), 0.5 * math.pi * math.sin(math.pi * u) / (x1 - x0)


class _Path:
    """The manoeuvre's path, as the point ``lookahead`` ahead of the car's nearest point."""

    def __init__(self, manoeuvre: str, sign: float, track: float, radius: float, entry: float) -> None:
        self.m, self.sign, self.R, self.entry = manoeuvre, sign, radius, entry
        w = track
        self.offset = (1.1 * w + 0.25) / 2 + 1.0 + (w + 1.0) / 2
        # ISO 3888-2 sections from x = 0: 12, 13.5, 11, 12.5, 12 m
        self.x_lane = (6.0, 12.0 + 13.5 + 5.5, 12.0 + 13.5 + 11.0 + 12.5 + 6.0)

        self.on_circle = False

    def target(self, x: float, y: float, ahead: float) -> tuple[float, float]:
        if self.m == "circle":
            cx, cy = self.entry, self.sign * self.R
            self.on_circle = self.on_circle or x >= self.entry
            if not self.on_circle:        # on the straight: the target along it, or on the circle
                s = x + ahead - self.entry
                if s <= 0:
                    return x + ahead, 0.0
                a = s / self.R
            else:
                a = math.atan2(x - cx, self.sign * (cy - y)) + ahead / self.R
            return cx + self.R * math.sin(a), cy - self.sign * self.R * math.cos(a)
        if self.m == "lane-change":
            xa = x + ahead
            up, _ = _cosine(xa, self.x_lane[0], self.x_lane[1])
            down, _ = _cosine(xa, self.x_lane[1], self.x_lane[2])
            return xa, self.offset * (up - down)
        return x + ahead, 0.0


def _controls(manoeuvre: str, path: _Path, p, v_ref: float):
    """The driver: ``u(t, x) = (steering rate, acceleration)`` and the braking phase's state."""
    wheelbase = p.a + p.b
    state = {"braking": False, "released": False}

    def u(t: float, x) -> list[float]:
        t -= SETTLE
        px, py, delta, vx, yaw = x[0], x[1], x[2], x[3], x[4]
        ahead = max(6.0, 0.8 * abs(vx))
        tx, ty = path.target(px, py, ahead)
        alpha = math.atan2(ty - py, tx - px) - yaw
        d_star = math.atan2(2.0 * wheelbase * math.sin(alpha), ahead)
        steer = max(-p.steering.v_max, min(p.steering.v_max, 10.0 * (d_star - delta)))
        if manoeuvre == "braking" and t >= 2.0 and not state["released"]:
            if vx <= 3.0:
                state["released"] = True
                return [steer, 0.0]
            return [steer, -min(8.0, 40.0 * (t - 2.0))]
        acc = 2.0 * (v_ref - vx) if not state["released"] else 0.0
        return [steer, max(-p.longitudinal.a_max, min(p.longitudinal.a_max, acc))]

    return u


def _outputs(x: np.ndarray, dx: np.ndarray) -> tuple[tuple, tuple, tuple]:
    """Specific force, body rates and attitude in the spec's axes from one state ``x`` and its
    derivative ``dx`` of the multi-body model (module docstring)."""
    r_m = x[5]
    a_fwd = dx[3] - r_m * x[10]              # the sprung mass, in the heading frame
    a_left = dx[10] + r_m * x[3]
    a_down = dx[12]                          # the model's heave is positive down
    phi, theta, psi = -x[6], x[8], -x[4]
    dphi, dtheta, dpsi = -x[7], x[9], -x[5]
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    fl = (a_fwd, -a_left, a_down - G_MODEL)  # level-frame specific force, forward-right-down
    f = (ct * fl[0] - st * fl[2],
         sf * st * fl[0] + cf * fl[1] + sf * ct * fl[2],
         cf * st * fl[0] - sf * fl[1] + cf * ct * fl[2])
    w = (dphi - dpsi * st, dtheta * cf + dpsi * sf * ct, -dtheta * sf + dpsi * cf * ct)
    return f, w, (phi, theta, psi)


def drive(manoeuvre: str, rate: float = 100.0, vehicle: int = 2, direction: str | None = None) -> Drive:
    """Drive ``manoeuvre`` (of :data:`MANOEUVRES`) with CommonRoad vehicle ``vehicle`` and sample
    the cueing inputs at ``rate`` Hz (module docstring)."""
    if manoeuvre not in MANOEUVRES:
        raise DriveError(f"manoeuvre {manoeuvre!r}: expected one of {', '.join(MANOEUVRES)}")
    if vehicle not in VEHICLES:
        raise DriveError(f"vehicle {vehicle}: expected one of "
                         + ", ".join(f"{k} ({v})" for k, v in VEHICLES.items()))
    if not (math.isfinite(rate) and 10.0 <= rate <= 2000.0):
        raise DriveError(f"rate {rate:g} Hz: expected 10 to 2000")
    default = "left" if manoeuvre == "lane-change" else "right"
    direction = direction or default
    if direction not in ("left", "right"):
        raise DriveError(f"direction {direction!r}: expected left or right")
    import importlib

    from scipy.integrate import solve_ivp
    from vehiclemodels.init_mb import init_mb
    from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

    p = importlib.import_module(f"vehiclemodels.parameters_vehicle{vehicle}").__dict__[
        f"parameters_vehicle{vehicle}"]()
    v0, duration = {"braking": (100 / 3.6, 7.0), "circle": (12.0, 14.0),
                    "lane-change": (60 / 3.6, 6.5)}[manoeuvre]
    sign = -1.0 if direction == "right" else 1.0    # the model's y is to the left
    def new_path() -> _Path:
        return _Path(manoeuvre, sign, float(p.T_f), 40.0, 2.0 * v0)

    u = _controls(manoeuvre, new_path(), p, v0)
    x0 = init_mb([-SETTLE * v0, 0.0, 0.0, v0, 0.0, 0.0, 0.0], p)
    t_out = SETTLE + np.arange(0.0, duration, 1.0 / rate)
    sol = solve_ivp(lambda t, x: vehicle_dynamics_mb(x, u(t, x), p), (0.0, t_out[-1]), x0,
                    method="LSODA", t_eval=t_out, max_step=0.01, rtol=1e-6, atol=1e-8)
    if sol.status != 0:
        raise DriveError(f"{manoeuvre}: the vehicle model's integration failed ({sol.message})")
    n = t_out.size
    f, w, att = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    # the driver's own state (braking phase, on the circle yet), replayed in time order from a fresh one
    u_replay = _controls(manoeuvre, new_path(), p, v0)
    for k in range(n):
        xk = sol.y[:, k]
        dx = vehicle_dynamics_mb(xk, u_replay(t_out[k], xk), p)
        f[k], w[k], att[k] = _outputs(xk, dx)
    if not (np.isfinite(f).all() and np.isfinite(w).all()):
        raise DriveError(f"{manoeuvre}: the vehicle model gave non-finite outputs")
    name = f"{manoeuvre} ({VEHICLES[vehicle]}" + (f", {direction})" if manoeuvre != "braking" else ")")
    return Drive(t_out - SETTLE, f, w, att, np.hypot(sol.y[3], sol.y[10]), sol.y[:2].T.copy(), name)


def write_drive_csv(path, d: Drive) -> None:
    """The drive as a flight CSV (``t, fx, fy, fz, p, q, r``, which ``cue --input`` and ``live --source
    replay:`` read) with ``phi, theta, psi`` (rad) and ``speed`` (m/s) beside it; whole or not at all."""
    from ..tables import write_table

    cols = d.flight().columns()
    cols.update(phi=d.attitude[:, 0], theta=d.attitude[:, 1], psi=d.attitude[:, 2], speed=d.speed)
    write_table(path, cols)
