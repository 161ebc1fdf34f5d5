"""The plant to close the loop on: rigid-body dynamics of the machine plus its actuators.

State ``s = (x, dx, actuator states)``: the platform pose ``x = (h, phi, psi)`` and its
rates, then per leg the actuator's states (hydraulic: spool position and velocity,
chamber pressures ``xv, vv, pa, pb``; electric: motor torque ``tau``; ideal: none).
Input ``u`` (3,): the actuators' commands (force N, valve command -1..1, or motor torque
N m). Outputs: leg lengths ``q`` and rates ``dq`` (what the machine measures), the forces
``f`` the actuators apply to the legs (and the chamber pressures), and the pose.

The right-hand side is the library's forward dynamics (:mod:`motionbase.fast`): the leg
forces are affine in the task acceleration, ``f = A(x) ddx + f0(x, dx)`` (four compiled
inverse-dynamics evaluations give ``A`` and ``f0``), so ``ddx = A^-1 (f - f0)``; with a
ball screw the rotor's reflected mass adds ``m_r J_x`` to ``A``. It is integrated by
classical RK4 with the command held over each control period, in substeps short enough
to resolve the stiffest actuator mode: ``h <= 2 / w_max`` (inside RK4's stability region,
which reaches 2.78 on the negative real axis), ``w_max`` the larger of the servo-valve's
mode and the chamber-pressure build-up through the orifice at the current chamber
volumes (hydraulic), or ``1/T_e`` (electric current loop). Halving the substeps changes
the RPH closed-loop poses by less than 1e-8 (measured).

A payload the controller does not know is modelled by ``payload_error``: the plant's
platform mass and inertia are ``(1 + e)`` times those of the parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..machines.rph3.fast import (
    _JIT,
    _forces,
    _jacobian_row,
    _leg_axis,
    _platform_rates,
    _rotation,
    _tip_motion,
)
from ..machines.rph3.fast import build_model as build_fast_model
from ..params import Parameters
from .actuators import ACTUATORS, ActuatorError, make_actuator

__all__ = ["Plant", "build_plant", "Measurement"]

_KIND = {"ideal": 0, "hydraulic": 1, "electric": 2}


# ---------------------------------------------------------------------------
# compiled model
# ---------------------------------------------------------------------------
@nb.njit(**_JIT)
def _legs(th, x, dx, q, dq, bias, J):
    """Leg lengths, rates ``dq = J_x dx`` and ``bias = ddq`` at ``ddx = 0`` (eq. 9-11); ``J`` = J_x."""
    R = _rotation(x[1], x[2])
    w0, w1, w2, dw0, dw1, dw2 = _platform_rates(R, dx[1], dx[2], 0.0, 0.0)
    for i in range(3):
        rho0, rho1, rho2, qi, ex, ey, ez = _leg_axis(th, i, x[0], R)
        _jacobian_row(J, i, R, rho0, rho1, rho2, ex, ey, ez)
        va0, va1, va2, a0, a1, a2 = _tip_motion(R, rho0, rho1, rho2, dx[0], 0.0, w0, w1, w2, dw0, dw1, dw2)
        qd = ex * va0 + ey * va1 + ez * va2
        q[i], dq[i] = qi, qd
        bias[i] = ex * a0 + ey * a1 + ez * a2 + (va0 * va0 + va1 * va1 + va2 * va2 - qd * qd) / qi


@nb.njit(**_JIT)
def _affine(th, x, dx, f0, A, Jw, tau, col):
    """``f = A ddx + f0``: ``f0 = f(x, dx, 0)``, ``A e_j = f(x, dx, e_j) - f0``."""
    _forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], 0.0, 0.0, 0.0, Jw, tau, f0)
    for j in range(3):
        _forces(th, x[0], x[1], x[2], dx[0], dx[1], dx[2], 1.0 if j == 0 else 0.0, 1.0 if j == 1 else 0.0,
                1.0 if j == 2 else 0.0, Jw, tau, col)
        for i in range(3):
            A[i, j] = col[i] - f0[i]


@nb.njit(**_JIT)
def _solve3(A, b, out):
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = (A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2],
                                                   A[2, 0], A[2, 1], A[2, 2])
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    inv = 1.0 / det
    out[0] = (c00 * b[0] + (a02 * a21 - a01 * a22) * b[1] + (a01 * a12 - a02 * a11) * b[2]) * inv
    out[1] = (c01 * b[0] + (a00 * a22 - a02 * a20) * b[1] + (a02 * a10 - a00 * a12) * b[2]) * inv
    out[2] = (c02 * b[0] + (a01 * a20 - a00 * a21) * b[1] + (a00 * a11 - a01 * a10) * b[2]) * inv
    return det


@nb.njit(**_JIT)
def _sqrt_reg(dp, delta):
    """``sign(dp) sqrt|dp|``, smooth through zero: ``dp / (dp^2 + delta^2)^(1/4)``."""
    return dp / math.sqrt(math.sqrt(dp * dp + delta * delta))


@nb.njit(**_JIT)
def _friction(ap, k, v):
    return ap[k] * v + ap[k + 1] * math.tanh(v / ap[k + 2])


@nb.njit(**_JIT)
def _rhs(th, kind, ap, s, u, ds, f, w):
    """``ds/dt`` (into ``ds``) and the applied leg forces (into ``f``) at state ``s``, input ``u``.

    ``w`` (64,) scratch."""
    x, dx = s[0:3], s[3:6]
    q, dq, bias, rhs, ddx = w[0:3], w[3:6], w[6:9], w[9:12], w[12:15]
    f0, tau, col = w[15:18], w[18:21], w[21:24]
    J = w[24:33].reshape((3, 3))
    Jw = w[33:42].reshape((3, 3))
    A = w[42:51].reshape((3, 3))
    _legs(th, x, dx, q, dq, bias, J)
    _affine(th, x, dx, f0, A, Jw, tau, col)
    if kind == 0:
        for i in range(3):
            f[i] = u[i]
            rhs[i] = u[i] - f0[i]
        _solve3(A, rhs, ddx)
    elif kind == 1:
        ps, pr, aa, ab, qc, stroke, v0, beta = ap[0], ap[1], ap[2], ap[3], ap[4], ap[5], ap[6], ap[7]
        kv, wv, zv, ci, dlt = ap[8], ap[9], ap[10], ap[11], ap[15]
        for i in range(3):
            pa, pb = s[8 + 4 * i], s[9 + 4 * i]
            f[i] = pa * aa - pb * ab - _friction(ap, 12, dq[i])
            rhs[i] = f[i] - f0[i]
        _solve3(A, rhs, ddx)
        for i in range(3):
            k = 6 + 4 * i
            xv, vv, pa, pb = s[k], s[k + 1], s[k + 2], s[k + 3]
            cmd = min(1.0, max(-1.0, u[i]))
            ds[k] = vv
            ds[k + 1] = wv * wv * (cmd - xv) - 2.0 * zv * wv * vv
            pa_e, pb_e = max(pa, 0.0), max(pb, 0.0)  # no flow out of a cavitating chamber
            if xv >= 0.0:
                qa = kv * xv * _sqrt_reg(ps - pa_e, dlt)
                qb = -kv * xv * _sqrt_reg(pb_e - pr, dlt)
            else:
                qa = kv * xv * _sqrt_reg(pa_e - pr, dlt)
                qb = -kv * xv * _sqrt_reg(ps - pb_e, dlt)
            leak = ci * (pa - pb)
            sd = q[i] - qc
            va = max(v0 + aa * sd, 0.1 * v0)
            vb = max(v0 + ab * (stroke - sd), 0.1 * v0)
            ds[k + 2] = beta / va * (qa - aa * dq[i] - leak)
            ds[k + 3] = beta / vb * (qb + ab * dq[i] + leak)
    else:
        kt, mr, tmax, te = ap[0], ap[1], ap[2], ap[3]
        # (A + m_r J) ddx = k tau - m_r bias - friction - f0
        for i in range(3):
            rhs[i] = kt * s[6 + i] - mr * bias[i] - _friction(ap, 4, dq[i]) - f0[i]
            for j in range(3):
                Jw[i, j] = A[i, j] + mr * J[i, j]
        _solve3(Jw, rhs, ddx)
        for i in range(3):
            ddq = bias[i] + J[i, 0] * ddx[0] + J[i, 1] * ddx[1] + J[i, 2] * ddx[2]
            f[i] = kt * s[6 + i] - mr * ddq - _friction(ap, 4, dq[i])
            ds[6 + i] = (min(tmax, max(-tmax, u[i])) - s[6 + i]) / te
    for j in range(3):
        ds[j] = dx[j]
        ds[3 + j] = ddx[j]


@nb.njit(**_JIT)
def _stiffness(th, kind, ap, s, w_base):
    """The fastest mode at state ``s`` (rad/s) for the substeps."""
    if kind != 1:
        return w_base
    aa, ab, qc, stroke, v0, beta = ap[2], ap[3], ap[4], ap[5], ap[6], ap[7]
    R = _rotation(s[1], s[2])
    vmin = 1e300
    for i in range(3):
        _, _, _, qi, _, _, _ = _leg_axis(th, i, s[0], R)
        sd = qi - qc
        vmin = min(vmin, max(v0 + aa * sd, 0.1 * v0), max(v0 + ab * (stroke - sd), 0.1 * v0))
    dqdp = ap[8] / math.sqrt(ap[15]) + ap[11]
    return max(w_base, beta / vmin * dqdp)


@nb.njit(**_JIT)
def _step(th, kind, ap, w_base, s, u, dt, f, ds0, w, k):
    """Advance ``s`` over ``dt`` by RK4 substeps (``h <= 2/w_max``). The applied forces and
    ``ds/dt`` at the start (with ``u``) go to ``f`` and ``ds0``. ``k`` (5, n) scratch.
    Returns the number of substeps."""
    n = s.shape[0]
    wmax = _stiffness(th, kind, ap, s, w_base)
    nsub = max(1, int(math.ceil(dt * wmax / 2.0)))
    h = dt / nsub
    k1, k2, k3, k4, st = k[0], k[1], k[2], k[3], k[4]
    fs = w[52:55]
    for sub in range(nsub):
        _rhs(th, kind, ap, s, u, k1, fs, w)
        if sub == 0:
            for i in range(3):
                f[i] = fs[i]
            for i in range(n):
                ds0[i] = k1[i]
        for i in range(n):
            st[i] = s[i] + 0.5 * h * k1[i]
        _rhs(th, kind, ap, st, u, k2, fs, w)
        for i in range(n):
            st[i] = s[i] + 0.5 * h * k2[i]
        _rhs(th, kind, ap, st, u, k3, fs, w)
        for i in range(n):
            st[i] = s[i] + h * k3[i]
        _rhs(th, kind, ap, st, u, k4, fs, w)
        for i in range(n):
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return nsub


@nb.njit(**_JIT)
def _measure(th, kind, ap, s, f_applied, q, dq, f, pa, pb, w):
    """Leg lengths and rates, and the measured leg forces, in place."""
    J = w[3:12].reshape((3, 3))
    _legs(th, s[0:3], s[3:6], q, dq, w[0:3], J)
    for i in range(3):
        if kind == 1:
            pa[i], pb[i] = s[8 + 4 * i], s[9 + 4 * i]
            f[i] = pa[i] * ap[2] - pb[i] * ap[3]
        elif kind == 2:
            f[i] = s[6 + i] * ap[0]
        else:
            f[i] = f_applied[i]


# ---------------------------------------------------------------------------
# Python API
# ---------------------------------------------------------------------------
@dataclass
class Measurement:
    """What the machine measures at a sample: leg lengths ``q`` and rates ``dq`` (3,), the leg
    forces ``f`` (3,) (hydraulic: from the chamber pressures, ``p_a A_a - p_b A_b``; electric:
    from the motor torque; ideal: the applied force) and, for hydraulic legs, ``pa, pb``."""

    q: np.ndarray
    dq: np.ndarray
    f: np.ndarray
    pa: np.ndarray | None = None
    pb: np.ndarray | None = None


class Plant:
    """Rigid body + actuators of one machine (immutable model; the state is the caller's array).

    ``params``: the controller's view of the machine (and its ``[actuator]`` table);
    ``actuator``: ``ideal`` | ``hydraulic`` | ``electric`` (default: the table's ``model``);
    ``payload_error``: the plant's platform mass and inertia are ``(1 + e)`` times those of
    ``params``. ``true_params`` is the machine the plant integrates.
    """

    def __init__(self, params: Parameters | None = None, actuator: str | None = None,
                 payload_error: float = 0.0) -> None:
        params = Parameters() if params is None else params
        if actuator is not None and actuator not in ACTUATORS:
            raise ActuatorError(f"actuator.model: must be one of {', '.join(ACTUATORS)}, got {actuator!r}")
        if not (math.isfinite(payload_error) and payload_error > -1.0):
            raise ValueError(f"payload error must be a number > -1, got {payload_error:g}")
        self.params = params
        self.payload_error = float(payload_error)
        self.true_params = params.replace(platform_mass=params.platform_mass * (1 + payload_error),
                                          platform_inertia=params.platform_inertia * (1 + payload_error))
        self.actuator = make_actuator(params, actuator)
        self.kind = self.actuator.kind
        self._kind = _KIND[self.kind]
        self._th = build_fast_model(self.true_params).theta
        self._ap = np.ascontiguousarray(self.actuator.vector(), dtype=np.float64)
        self._w_base = float(self.actuator.stiffest_mode(self.true_params))
        self.n_states = 6 + 3 * self.actuator.n_states
        self._w = np.zeros(64)
        self._k = np.zeros((5, self.n_states))
        self._scratch3 = np.zeros(3)
        self.f = np.zeros(3)  # the applied forces at the start of the last step
        self.ds = np.zeros(self.n_states)  # ds/dt at the start of the last step

    # -- names (python-control) ----------------------------------------------
    @property
    def state_names(self) -> list[str]:
        names = ["h", "phi", "psi", "dh", "dphi", "dpsi"]
        for i in (1, 2, 3):
            names += [f"{n}{i}" for n in self.actuator.state_names]
        return names

    @property
    def input_names(self) -> list[str]:
        return [f"u{i}" for i in (1, 2, 3)]

    @property
    def output_names(self) -> list[str]:
        names = [f"q{i}" for i in (1, 2, 3)] + [f"dq{i}" for i in (1, 2, 3)] + [f"f{i}" for i in (1, 2, 3)]
        names += ["h", "phi", "psi"]
        if self.kind == "hydraulic":
            names += [f"pa{i}" for i in (1, 2, 3)] + [f"pb{i}" for i in (1, 2, 3)]
        return names

    # -- states and the operating point -----------------------------------------
    def _check_state(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=np.float64)
        if s.shape != (self.n_states,):
            raise ValueError(f"the {self.kind} plant's state has {self.n_states} entries, "
                             f"got shape {s.shape}")
        return s

    def static_forces(self, x: np.ndarray) -> np.ndarray:
        """Leg forces that hold the true platform at rest at pose ``x``."""
        from ..machines.rph3 import fast

        m = fast.Model(self.true_params, self._th)
        return fast.leg_forces_batch(m, np.asarray(x, float)[None])[0]

    def rest_state(self, x: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """State at rest at pose ``x`` (default neutral) and the input that keeps it there.

        Hydraulic: spool slightly open so that the orifice flows balance the internal
        leakage, chamber pressures with ``p_a + p_b = p_s + p_r`` and ``p_a A_a - p_b A_b = f``;
        electric: the torque that holds the static force."""
        x = np.array(self.params.neutral_pose if x is None else x, dtype=np.float64)
        fs = self.static_forces(x)
        s = np.zeros(self.n_states)
        s[:3] = x
        if self.kind == "ideal":
            return s, fs.copy()
        a = self.actuator
        if self.kind == "electric":
            tau = fs / a.force_per_torque
            s[6:9] = tau
            return s, tau.copy()
        u = np.empty(3)
        ps, pr = a.supply_pressure, a.return_pressure
        for i in range(3):
            pa = (fs[i] + (ps + pr) * a.area_b) / (a.area_a + a.area_b)
            pb = ps + pr - pa
            if not (pr < pa < ps and pr < pb < ps):
                raise ActuatorError(f"actuator.supply_pressure: {ps:g} Pa cannot hold the static force of "
                                    f"leg {i + 1} ({fs[i]:.0f} N) with these areas")
            # the spool opening whose (regularised) orifice flows carry the internal leakage
            leak = a.leakage * (pa - pb)
            root = _sqrt_reg(ps - pa, a.delta_p) if leak >= 0 else _sqrt_reg(pa - pr, a.delta_p)
            xv = leak / (a.valve_flow_gain * root)
            s[6 + 4 * i:10 + 4 * i] = (xv, 0.0, pa, pb)
            u[i] = xv
        return s, u

    # -- dynamics ---------------------------------------------------------------
    def derivative(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``ds/dt`` at state ``s`` and input ``u`` (new array)."""
        s = self._check_state(s)
        ds = np.zeros(self.n_states)
        _rhs(self._th, self._kind, self._ap, s, np.asarray(u, np.float64), ds, self.f, self._w)
        return ds

    def forces(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The forces the actuators apply to the legs at ``(s, u)`` (new array)."""
        self.derivative(s, u)
        return self.f.copy()

    def step(self, s: np.ndarray, u: np.ndarray, dt: float) -> int:
        """Advance ``s`` in place over ``dt`` with ``u`` held (RK4 substeps, see the module
        docstring). ``self.f`` and ``self.ds`` then hold the applied forces and ``ds/dt`` at the
        start of the step (what a log of that instant records). Returns the substeps taken."""
        return _step(self._th, self._kind, self._ap, self._w_base, s, u, float(dt), self.f, self.ds, self._w,
                     self._k)

    def outputs(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Outputs (names :attr:`output_names`) at ``(s, u)``."""
        s = self._check_state(s)
        f = self.forces(s, u)
        q, dq, bias = np.zeros(3), np.zeros(3), np.zeros(3)
        _legs(self._th, s[:3], s[3:6], q, dq, bias, np.zeros((3, 3)))
        y = [q, dq, f, s[:3]]
        if self.kind == "hydraulic":
            y += [s[8::4], s[9::4]]
        return np.concatenate(y)

    def new_measurement(self) -> Measurement:
        """A measurement with room for this plant's signals (reused by :meth:`measure`)."""
        hyd = self.kind == "hydraulic"
        return Measurement(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3) if hyd else None,
                           np.zeros(3) if hyd else None)

    def measure(self, s: np.ndarray, out: Measurement | None = None) -> Measurement:
        """Exact measurement at state ``s``, into ``out`` when given (add sensor effects with
        :class:`~motionbase.control.controllers.Sensor`). Ideal legs report the force of the
        last step."""
        m = self.new_measurement() if out is None else out
        pa = m.pa if m.pa is not None else self._scratch3
        pb = m.pb if m.pb is not None else self._scratch3
        _measure(self._th, self._kind, self._ap, s, self.f, m.q, m.dq, m.f, pa, pb, self._w)
        return m

    # -- python-control ------------------------------------------------------------
    def to_control(self, name: str = "motionbase"):
        """The plant as a ``control.NonlinearIOSystem`` with named states, inputs and outputs."""
        import control

        def update(t, x, u, params):
            return self.derivative(x, u)

        def output(t, x, u, params):
            return self.outputs(x, u)

        return control.nlsys(update, output, states=self.state_names, inputs=self.input_names,
                             outputs=self.output_names, name=name)


def build_plant(params: Parameters | None = None, actuator: str | None = None,
                payload_error: float = 0.0) -> Plant:
    """:class:`Plant` of ``params`` (the function form, Pinocchio style)."""
    return Plant(params, actuator, payload_error)
