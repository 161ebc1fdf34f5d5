"""Reference controllers, the hydraulic force loop, and the sensor model.

Every controller is a small object with ``reset()``, ``update(t, measurement, reference)``
returning the command (one per leg), a ``rate`` (Hz) at which it runs (the loop holds its command
between updates) and an optional ``state`` array (its internal states, so that the
closed loop can be linearised, :func:`motionbase.control.linear.closed_loop`). A user's
own controller only needs ``update`` and ``rate``.

``reference`` is a :class:`Reference` (task pose, rate and acceleration at ``t``);
``measurement`` a :class:`~motionbase.control.plant.Measurement` (leg lengths and rates,
leg forces, chamber pressures). The rigid-body controllers below return leg forces (N);
:func:`actuator_driver` turns them into the actuator's command.

Feedback gains are given once, as a natural frequency ``omega`` (rad/s) and damping
``zeta`` of the error dynamics, ``Kp = omega^2``, ``Kd = 2 zeta omega``, and an integral gain
``Ki``. **Every controller here has integral action by default**, ``Ki = omega^3 / 8``
(:func:`default_ki`; 1984 s^-3 at the default 4 Hz): with ``zeta = 1`` the error dynamics
``s^3 + Kd s^2 + Kp s + Ki`` then has its roots at ``-0.19, -0.5, -1.31 omega`` (all real). It
removes what a constant offset leaves (a payload the model lacks, the force loop's static error).
``ki=0`` gives the plain PD (``make_controller(..., ki=0.0)``). The integrator stops while an
output is beyond the actuators' force limits (conditional integration).

- :class:`PID` per leg on the leg length (the industrial baseline): ``f_i = m_i (Kp e_i +
  Ki int e_i + Kd de_i + ddq_ref,i)`` with ``e = q_ref - q``; ``m_i`` the leg's diagonal
  entry of the joint-space mass matrix at the neutral pose (a constant, so the gains are
  the same as the model-based controllers'); the kinematic feed-forward is the reference's
  leg rate and acceleration from the inverse kinematics.
- :class:`ComputedTorque` in leg space: ``f = M_q(q) (ddq_ref + Kd de + Kp e + Ki int e) + n_q(q, dq)``
  with the library's inverse dynamics (:func:`motionbase.fast.leg_forces`) of the nominal
  machine as the model, at the pose from the forward kinematics of the measured legs.
- :class:`ComputedTorqueTask`: the same with the error in task space,
  ``ddx_cmd = ddx_ref + Kd (dx_ref - dx) + Kp (x_ref - x) + Ki int (x_ref - x)``, ``f = ID(x, dx, ddx_cmd)``.

Each adds the constant offset of its bumpless start (:meth:`_Base.start`): the forces the actuators
apply when the loop closes minus its first output, i.e. the machine's forces minus the model's at
that state (zero when the model is exact; a payload the model lacks, at rest: its weight).
- :class:`ForceLoop` (hydraulic legs are not force sources): valve command
  ``u = K_f (f_cmd - f_meas) / (p_s A_a) + A q_dot / Q_max`` (force feedback from the
  chamber pressures plus the flow the motion needs, Jelali & Kroll 2003, ch. 7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numba as nb
import numpy as np

from ..machines.dynamics import WORK_SIZE, affine, fk, forces, kernel_for, legs
from ..machines.ups import _JIT
from ..params import Parameters
from .plant import Measurement, Plant, _leg_acceleration, _solve

__all__ = ["Reference", "PID", "ComputedTorque", "ComputedTorqueTask", "ForceLoop", "TorqueMap", "Sensor",
           "CONTROLLERS", "ControllerError", "make_controller", "actuator_driver", "leg_masses",
           "force_limits", "default_ki"]

CONTROLLERS = ("pid", "ctc", "ctc-task")


class ControllerError(ValueError):
    """A controller name or gain is invalid (the message names it)."""


@dataclass
class Reference:
    """The task reference at one instant: pose, rate and acceleration (3,) each."""

    x: np.ndarray = field(default_factory=lambda: np.zeros(3))
    dx: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ddx: np.ndarray = field(default_factory=lambda: np.zeros(3))


def default_ki(omega: float) -> float:
    """The integral gain every controller has unless told otherwise: ``omega^3 / 8`` (s^-3)."""
    return omega**3 / 8.0


def _gains(omega: float, zeta: float, ki: float) -> tuple[float, float, float]:
    for name, v in (("omega", omega), ("zeta", zeta)):
        if not (math.isfinite(v) and v > 0):
            raise ControllerError(f"controller.{name}: must be > 0, got {v:g}")
    if not (math.isfinite(ki) and ki >= 0):
        raise ControllerError(f"controller.ki: must be >= 0, got {ki:g}")
    return omega * omega, 2.0 * zeta * omega, ki


def _rate(rate: float) -> float:
    if not (math.isfinite(rate) and rate > 0):
        raise ControllerError(f"controller.rate: must be > 0 Hz, got {rate:g}")
    return float(rate)


def leg_masses(params: Parameters | Any, x: np.ndarray | None = None) -> np.ndarray:
    """Diagonal of the joint-space mass matrix ``M_q = A J_x^-1`` at pose ``x`` (default neutral), kg,
    with ``f = A ddx + f0`` (the library's inverse dynamics) and ``J_x = dq/dx``: the mass each leg
    moves on its own."""
    k = kernel_for(params)
    n = k.n_dof
    x0 = np.array(params.neutral_pose if x is None else x, dtype=np.float64)
    z = np.zeros(n)
    J, A = np.zeros((n, n)), np.zeros((n, n))
    work = np.zeros(WORK_SIZE)
    legs(k.mid, k.theta, x0, z, np.zeros(n), np.zeros(n), np.zeros(n), J, work)
    affine(k.mid, k.theta, x0, z, np.zeros(n), A, work)
    return np.diag(A @ np.linalg.inv(J)).copy()


# ---------------------------------------------------------------------------
# compiled controller kernels (generic over the machine, as the plant's: ``mid``, n legs)
# ---------------------------------------------------------------------------
# layout of the scratch vector ``w``: room for six legs
_CJ = 0                          # J = dq/dx (6 x 6)
_CB, _CQR, _CDQR, _CDDQR = 36, 42, 48, 54          # bias ddq(ddx = 0); the reference's q, dq, ddq
_CQQ, _CDQQ, _CAQ, _CRHS, _CDDX, _CINC = 60, 66, 72, 78, 84, 90   # estimate's legs, commands, increment
_CAUG = 96                       # the n x n solve's augmented system (6 x 7)
_CW = 138                        # the machine kernels' scratch (dynamics.WORK_SIZE)
W_SIZE = _CW + WORK_SIZE


@nb.njit(**_JIT)
def _jac(w, n):
    return w[_CJ:_CJ + n * n].reshape((n, n))


@nb.njit(**_JIT)
def _leg_reference(mid, th, xr, dxr, ddxr, qr, dqr, ddqr, w):
    """Leg length, rate and acceleration of the task reference (inverse kinematics, eq. 1-11)."""
    n = xr.shape[0]
    J = _jac(w, n)
    bias = w[_CB:_CB + n]
    legs(mid, th, xr, dxr, qr, dqr, bias, J, w[_CW:])
    for i in range(n):
        ddqr[i] = _leg_acceleration(J, bias, ddxr, i)


@nb.njit(**_JIT)
def _pid(mid, th, gains, mass, xr, dxr, ddxr, q, dq, integ, dt, out, w, bias, lo, hi):
    kp, kd, ki = gains[0], gains[1], gains[2]
    n = xr.shape[0]
    qr, dqr, ddqr = w[_CQR:_CQR + n], w[_CDQR:_CDQR + n], w[_CDDQR:_CDDQR + n]
    _leg_reference(mid, th, xr, dxr, ddxr, qr, dqr, ddqr, w)
    for i in range(n):
        e = qr[i] - q[i]
        w[_CINC + i] = e * dt  # the integrator's increment, applied by _finish unless saturated
        out[i] = mass[i] * (kp * e + ki * integ[i] + kd * (dqr[i] - dq[i]) + ddqr[i])
    _finish(out, bias, lo, hi, integ, w)


@nb.njit(**_JIT)
def _finish(out, bias, lo, hi, integ, w):
    """Add the start-up bias; integrate the error unless the output is beyond its limits in
    the direction the error pushes (conditional integration, the usual anti-windup)."""
    sat = False
    n = out.shape[0]
    for i in range(n):
        out[i] += bias[i]
        if out[i] > hi[i] or out[i] < lo[i]:
            sat = True
    if not sat:
        for i in range(n):
            integ[i] += w[_CINC + i]


@nb.njit(**_JIT)
def _estimate(mid, th, q, dq, x, dx, w):
    """Pose and rate from the measured legs: warm-started forward kinematics (``x`` in/out),
    ``dx = J_x^-1 dq``; returns the FK status (< 0: failed)."""
    return fk(mid, th, q, dq, x, dx, _jac(w, x.shape[0]), w[_CW:], 1e-12, 30)


@nb.njit(**_JIT)
def _model_forces(mid, th, extra_mass, x, dx, ddx, out, w):
    """The nominal inverse dynamics at ``(x, dx, ddx)`` plus the legs' extra mass times their
    acceleration ``ddq = J ddx + bias`` (the rotor's reflected mass of electric legs)."""
    forces(mid, th, x, dx, ddx, w[_CW:], out)
    if extra_mass != 0.0:
        n = x.shape[0]
        J, bias = _jac(w, n), w[_CB:_CB + n]
        legs(mid, th, x, dx, w[_CQQ:_CQQ + n], w[_CDQQ:_CDQQ + n], bias, J, w[_CW:])
        for i in range(n):
            out[i] += extra_mass * _leg_acceleration(J, bias, ddx, i)


@nb.njit(**_JIT)
def _ctc_leg(mid, th, gains, extra_mass, xr, dxr, ddxr, q, dq, x, dx, integ, dt, out, w, bias0, lo, hi):
    kp, kd, ki = gains[0], gains[1], gains[2]
    n = xr.shape[0]
    qr, dqr, ddqr = w[_CQR:_CQR + n], w[_CDQR:_CDQR + n], w[_CDDQR:_CDDQR + n]
    _leg_reference(mid, th, xr, dxr, ddxr, qr, dqr, ddqr, w)
    status = _estimate(mid, th, q, dq, x, dx, w)
    if status < 0:
        return status
    J, bias = _jac(w, n), w[_CB:_CB + n]
    legs(mid, th, x, dx, w[_CQQ:_CQQ + n], w[_CDQQ:_CDQQ + n], bias, J, w[_CW:])
    aq, rhs, ddx = w[_CAQ:_CAQ + n], w[_CRHS:_CRHS + n], w[_CDDX:_CDDX + n]
    for i in range(n):
        e = qr[i] - q[i]
        w[_CINC + i] = e * dt
        aq[i] = ddqr[i] + kd * (dqr[i] - dq[i]) + kp * e + ki * integ[i]
        rhs[i] = aq[i] - bias[i]
    _solve(J, rhs, ddx, w[_CAUG:_CAUG + n * (n + 1)])
    forces(mid, th, x, dx, ddx, w[_CW:], out)
    for i in range(n):
        out[i] += extra_mass * aq[i]
    _finish(out, bias0, lo, hi, integ, w)
    return status


@nb.njit(**_JIT)
def _ctc_task(mid, th, gains, extra_mass, xr, dxr, ddxr, q, dq, x, dx, integ, dt, out, w, bias0, lo, hi):
    kp, kd, ki = gains[0], gains[1], gains[2]
    n = xr.shape[0]
    status = _estimate(mid, th, q, dq, x, dx, w)
    if status < 0:
        return status
    ddx = w[_CDDX:_CDDX + n]
    for j in range(n):
        e = xr[j] - x[j]
        w[_CINC + j] = e * dt
        ddx[j] = ddxr[j] + kd * (dxr[j] - dx[j]) + kp * e + ki * integ[j]
    _model_forces(mid, th, extra_mass, x, dx, ddx, out, w)
    _finish(out, bias0, lo, hi, integ, w)
    return status


# ---------------------------------------------------------------------------
# controllers
# ---------------------------------------------------------------------------
class _Base:
    """Shared parts: the nominal model, gains, rate, integrator state."""

    def __init__(self, params: Parameters | Any, omega: float, zeta: float, ki: float, rate: float) -> None:
        self.params = params
        self.gains = np.array(_gains(omega, zeta, ki))
        self.omega, self.zeta = float(omega), float(zeta)
        self.rate = _rate(rate)
        self._dt = 1.0 / self.rate
        k = kernel_for(params)
        self._mid, self._th = k.mid, k.theta
        self.n_legs = n = k.n_legs
        self._w = np.zeros(W_SIZE)
        self.state = np.zeros(n)  # integral of the error (leg or task)
        self.out = np.zeros(n)
        self.bias = np.zeros(n)  # force offset set by start() for a bumpless start
        self.lower, self.upper = np.full(n, -np.inf), np.full(n, np.inf)  # force limits (anti-windup)
        self._open = (np.zeros(n), np.full(n, -np.inf), np.full(n, np.inf))
        self._hold: np.ndarray | None = None

    def reset(self) -> None:
        self.state[:] = 0.0
        self.bias[:] = 0.0
        self._hold = None

    def start(self, holding_force: np.ndarray) -> None:
        """Bumpless start: the first update's output equals ``holding_force`` (the forces the
        actuators apply when the loop closes); the difference from what the controller would
        output there is kept as a constant offset. :func:`~motionbase.control.simulate.track`
        closes the loop on the reference's first state (or at rest, on a lead-in that starts at
        rest), so the offset is the model's error there, not a reference moving off a plant at rest."""
        self._hold = np.array(holding_force, dtype=np.float64)

    def set_limits(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """Leg-force limits of the actuators: beyond them the integrator stops (anti-windup)."""
        self.lower[:], self.upper[:] = lower, upper

    def _limits(self):
        """Bias and limits for the kernel: on the first update after :meth:`start` none, so that
        the raw output is seen; :meth:`_done` then fixes the bias."""
        if self._hold is not None:
            return self._open
        return self.bias, self.lower, self.upper

    def _done(self) -> np.ndarray:
        if self._hold is not None:
            self.bias[:] = self._hold - self.out
            self.out[:] = self._hold
            self._hold = None
        return self.out


class PID(_Base):
    """Per-leg PID on leg length with the reference's kinematic feed-forward (module docstring);
    ``ki=None``: :func:`default_ki` (``omega^3 / 8``), ``ki=0``: PD."""

    name = "pid"

    def __init__(self, params: Parameters, omega: float = 2 * math.pi * 4.0, zeta: float = 1.0,
                 ki: float | None = None, rate: float = 1000.0, masses: np.ndarray | None = None) -> None:
        super().__init__(params, omega, zeta, default_ki(omega) if ki is None else ki, rate)
        self.mass = np.ascontiguousarray(leg_masses(params) if masses is None else masses, dtype=np.float64)

    def update(self, t: float, m: Measurement, r: Reference) -> np.ndarray:
        _pid(self._mid, self._th, self.gains, self.mass, r.x, r.dx, r.ddx, m.q, m.dq, self.state, self._dt,
             self.out, self._w, *self._limits())
        return self._done()


class _ModelBased(_Base):
    def __init__(self, params, omega, zeta, ki, rate, extra_leg_mass):
        super().__init__(params, omega, zeta, default_ki(omega) if ki is None else ki, rate)
        self.extra_leg_mass = float(extra_leg_mass)
        self.x = np.array(params.neutral_pose, dtype=np.float64)  # the estimate, FK warm start
        self.dx = np.zeros(self.n_legs)

    def reset(self) -> None:
        super().reset()
        self.x[:] = self.params.neutral_pose
        self.dx[:] = 0.0

    def _check(self, status: int, m: Measurement) -> None:
        if status < 0:
            from ..errors import NotConvergedError

            raise NotConvergedError(f"{self.name}: forward kinematics of the measured legs "
                                    f"{m.q.tolist()} did not converge from the last pose")


class ComputedTorque(_ModelBased):
    """Computed torque in leg space: the library's inverse dynamics as feed-forward plus PID on the leg
    errors; ``ki=None``: :func:`default_ki` (``omega^3 / 8``), ``ki=0``: the textbook inverse dynamics +
    PD."""

    name = "ctc"

    def __init__(self, params: Parameters, omega: float = 2 * math.pi * 4.0, zeta: float = 1.0,
                 ki: float | None = None, rate: float = 1000.0, extra_leg_mass: float = 0.0) -> None:
        super().__init__(params, omega, zeta, ki, rate, extra_leg_mass)

    def update(self, t: float, m: Measurement, r: Reference) -> np.ndarray:
        status = _ctc_leg(self._mid, self._th, self.gains, self.extra_leg_mass, r.x, r.dx, r.ddx, m.q, m.dq,
                          self.x, self.dx, self.state, self._dt, self.out, self._w, *self._limits())
        if status < 0:
            self._check(status, m)
        return self._done()


class ComputedTorqueTask(_ModelBased):
    """Computed torque in task space: PID on the pose error from the forward kinematics (``ki`` as
    :class:`ComputedTorque`)."""

    name = "ctc-task"

    def __init__(self, params: Parameters, omega: float = 2 * math.pi * 4.0, zeta: float = 1.0,
                 ki: float | None = None, rate: float = 1000.0, extra_leg_mass: float = 0.0) -> None:
        super().__init__(params, omega, zeta, ki, rate, extra_leg_mass)

    def update(self, t: float, m: Measurement, r: Reference) -> np.ndarray:
        status = _ctc_task(self._mid, self._th, self.gains, self.extra_leg_mass, r.x, r.dx, r.ddx, m.q, m.dq,
                           self.x, self.dx, self.state, self._dt, self.out, self._w, *self._limits())
        if status < 0:
            self._check(status, m)
        return self._done()


def _seal_friction(a, v: float) -> float:
    """The actuator's own friction model at leg rate ``v`` (compensated by the drivers)."""
    return a.viscous_friction * v + a.coulomb_friction * math.tanh(v / a.friction_velocity)


class _ActuatorDriver:
    """What a driver around a force controller shares: it runs at the inner controller's
    rate, keeps the inner controller's state and start-up, and records the force command it
    turned into actuator commands (``force_command``)."""

    def __init__(self, inner, actuator) -> None:
        self.inner = inner
        self.a = actuator
        self.rate = inner.rate
        n = getattr(inner, "n_legs", 3)
        self.n_legs = n
        self.out = np.zeros(n)
        self.force_command = np.zeros(n)

    @property
    def state(self) -> np.ndarray:
        return self.inner.state

    def reset(self) -> None:
        self.inner.reset()

    def start(self, holding_force: np.ndarray) -> None:
        if hasattr(self.inner, "start"):
            self.inner.start(holding_force)


class ForceLoop(_ActuatorDriver):
    """Hydraulic force loop around a force controller: ``update`` returns valve commands.

    ``u = gain (f_cmd + f_friction(dq) - f_meas) / (p_s A_a) + flow feed-forward``, with the
    pressure force ``f_meas = p_a A_a - p_b A_b`` measured and the feed-forward the spool
    opening whose flow into the filling chamber moves the piston at the measured rate
    (``A_a dq / (K_v sqrt(p_s - p_a))`` extending, ``A_b dq / (K_v sqrt(p_s - p_b))``
    retracting: the load-compensated flow of Merritt's valve equation). It runs at the rate
    of the controller it wraps."""

    name = "force-loop"

    def __init__(self, inner, actuator, gain: float = 1.0) -> None:
        if not (math.isfinite(gain) and gain > 0):
            raise ControllerError(f"controller.force_gain: must be > 0, got {gain:g}")
        super().__init__(inner, actuator)
        self.gain = float(gain)
        self.scale = actuator.supply_pressure * actuator.area_a

    def update(self, t: float, m: Measurement, r: Reference) -> np.ndarray:
        f = self.inner.update(t, m, r)
        self.force_command[:] = f
        a = self.a
        ps, floor = a.supply_pressure, a.delta_p
        for i in range(self.n_legs):
            target = f[i] + _seal_friction(a, m.dq[i])  # the chambers also push the seals along
            # the spool opening whose flow into the filling chamber, at its measured pressure
            # drop from the supply, moves the piston at the measured rate
            if m.dq[i] >= 0:
                drop = ps - (m.pa[i] if m.pa is not None else 0.5 * ps)
                flow = a.area_a * m.dq[i]
            else:
                drop = ps - (m.pb[i] if m.pb is not None else 0.5 * ps)
                flow = a.area_b * m.dq[i]
            ff = flow / (a.valve_flow_gain * math.sqrt(max(drop, floor)))
            self.out[i] = self.gain * (target - m.f[i]) / self.scale + ff
        return self.out


class TorqueMap(_ActuatorDriver):
    """Electric legs: the motor torque for a force command, ``tau = (f + f_friction(dq)) / (eta 2 pi / lead)``
    (the screw's friction model at the measured rate is compensated)."""

    name = "torque-map"

    def __init__(self, inner, actuator) -> None:
        super().__init__(inner, actuator)
        self.k = actuator.force_per_torque

    def update(self, t: float, m: Measurement, r: Reference) -> np.ndarray:
        f = self.inner.update(t, m, r)
        self.force_command[:] = f
        for i in range(self.n_legs):
            self.out[i] = (f[i] + _seal_friction(self.a, m.dq[i])) / self.k
        return self.out


def actuator_driver(inner, plant: Plant, force_gain: float = 1.0):
    """Wrap a force controller for the plant's actuator (hydraulic: :class:`ForceLoop`; electric:
    :class:`TorqueMap`; ideal: the controller itself)."""
    if plant.kind == "hydraulic":
        return ForceLoop(inner, plant.actuator, force_gain)
    if plant.kind == "electric":
        return TorqueMap(inner, plant.actuator)
    return inner


def make_controller(name: str, params: Parameters, plant: Plant | None = None,
                    omega: float = 2 * math.pi * 4.0, zeta: float = 1.0, rate: float = 1000.0,
                    force_gain: float = 1.0, ki: float | None = None):
    """A controller by name (:data:`CONTROLLERS`), wrapped for the plant's actuator. For electric
    legs the computed-torque controllers add the rotor's reflected mass to their model. All three
    have integral action, ``ki`` (default :func:`default_ki`, ``omega^3 / 8``; ``0``: none)."""
    if name not in CONTROLLERS:
        raise ControllerError(f"controller: must be one of {', '.join(CONTROLLERS)}, got {name!r}")
    extra = plant.actuator.reflected_mass if plant is not None and plant.kind == "electric" else 0.0
    if name == "pid":
        inner = PID(params, omega, zeta, ki=ki, rate=rate)
    elif name == "ctc":
        inner = ComputedTorque(params, omega, zeta, ki=ki, rate=rate, extra_leg_mass=extra)
    else:
        inner = ComputedTorqueTask(params, omega, zeta, ki=ki, rate=rate, extra_leg_mass=extra)
    if plant is None:
        return inner
    lo, hi = force_limits(plant)
    inner.set_limits(lo, hi)
    return actuator_driver(inner, plant, force_gain)


def force_limits(plant: Plant) -> tuple[np.ndarray, np.ndarray]:
    """The leg forces the actuators can apply at stall (N): hydraulic ``-p_s A_b .. p_s A_a``,
    electric ``+-eta 2 pi tau_max / lead``, ideal unbounded."""
    a, n = plant.actuator, plant.n_legs
    if plant.kind == "hydraulic":
        return np.full(n, -a.supply_pressure * a.area_b), np.full(n, a.supply_pressure * a.area_a)
    if plant.kind == "electric":
        return np.full(n, -a.torque_max * a.force_per_torque), np.full(n, a.torque_max * a.force_per_torque)
    return np.full(n, -np.inf), np.full(n, np.inf)


# ---------------------------------------------------------------------------
# sensors
# ---------------------------------------------------------------------------
class Sensor:
    """What the controller sees: leg lengths with white noise ``noise`` (m, standard deviation)
    and quantisation ``resolution`` (m), rates from a first-order filtered difference of the
    measured lengths (cut-off ``velocity_cutoff_hz``) when there is noise, pressures with
    noise ``pressure_noise`` (Pa). Without noise and quantisation the exact values pass."""

    def __init__(self, noise: float = 0.0, resolution: float = 0.0, velocity_cutoff_hz: float = 150.0,
                 pressure_noise: float = 0.0, seed: int = 0) -> None:
        for name, v in (("noise", noise), ("resolution", resolution), ("pressure_noise", pressure_noise)):
            if not (math.isfinite(v) and v >= 0):
                raise ControllerError(f"sensor.{name}: must be >= 0, got {v:g}")
        self.noise, self.resolution = float(noise), float(resolution)
        self.pressure_noise = float(pressure_noise)
        self.cutoff = float(velocity_cutoff_hz)
        self.rng = np.random.default_rng(seed)
        self.exact = noise == 0 and resolution == 0 and pressure_noise == 0
        self._last_q: np.ndarray | None = None
        self._dq = np.zeros(0)
        self._m: Measurement | None = None
        self._plant = None

    @classmethod
    def realistic(cls, seed: int = 0) -> Sensor:
        """10 um noise, 1 um encoder resolution, 0.2 bar pressure noise."""
        return cls(noise=10e-6, resolution=1e-6, pressure_noise=2e4, seed=seed)

    def reset(self) -> None:
        self._last_q = None

    def measure(self, plant: Plant, s: np.ndarray, dt: float, check: bool = True) -> Measurement:
        """The measurement at state ``s`` (one object, refilled at every call; ``check`` as in
        :meth:`Plant.measure <motionbase.control.plant.Plant.measure>`)."""
        if self._plant is not plant:
            self._plant, self._m = plant, plant.new_measurement()
            self._dq = np.zeros(self._m.q.size)
        m = plant.measure(s, self._m, check)
        if self.exact:
            return m
        n = m.q.size
        q = m.q + self.noise * self.rng.standard_normal(n)
        if self.resolution > 0:
            q = np.round(q / self.resolution) * self.resolution
        if self._last_q is None:
            self._dq[:] = m.dq
        else:
            a = 1.0 - math.exp(-2 * math.pi * self.cutoff * dt)
            self._dq += a * ((q - self._last_q) / dt - self._dq)
        self._last_q = q
        m.q[:], m.dq[:] = q, self._dq
        if m.pa is not None and self.pressure_noise > 0:
            a = plant.actuator
            m.pa += self.pressure_noise * self.rng.standard_normal(n)
            m.pb += self.pressure_noise * self.rng.standard_normal(n)
            m.f[:] = m.pa * a.area_a - m.pb * a.area_b
        return m
