"""The plant to close the loop on: rigid-body dynamics of the machine plus its actuators.

State ``s = (x, dx, actuator states)``: the platform pose ``x`` (the machine's coordinates:
``h, phi, psi`` for the paper's machine, ``surge .. yaw`` for the Stewart platform) and its
rates, then per leg the actuator's states (hydraulic: spool position and velocity,
chamber pressures ``xv, vv, pa, pb``; electric: motor torque ``tau``; ideal: none).
Input ``u`` (one per leg): the actuators' commands (force N, valve command -1..1, or motor torque
N m). Outputs: leg lengths ``q`` and rates ``dq`` (what the machine measures), the forces
``f`` the actuators apply to the legs (and the chamber pressures), and the pose.

The right-hand side is the library's forward dynamics (the machine's compiled inverse dynamics,
:mod:`motionbase.machines.dynamics`): the leg forces are affine in the task acceleration,
``f = A(x) ddx + f0(x, dx)`` (n + 1 compiled inverse-dynamics evaluations give ``A`` and ``f0``),
so ``ddx = A^-1 (f - f0)``; with a ball screw the rotor's reflected mass adds ``m_r J_x`` to ``A``.
It is integrated by classical RK4 with the command held over each control period, in substeps short enough
to resolve the stiffest actuator mode: ``h <= 2 / w_max`` (inside RK4's stability region,
which reaches 2.78 on the negative real axis), ``w_max`` the larger of the servo-valve's
mode and the chamber-pressure build-up through the orifice at the current chamber
volumes (hydraulic), or ``1/T_e`` (electric current loop; with ``speed_max``, the larger of it and
the torque-speed curve's slope through the machine's inertia, :func:`_stiffness`). Halving the
substeps changes the RPH closed-loop poses by less than 1e-8 (measured).

A payload the controller does not know is modelled by ``payload_error``: the plant's
platform mass and inertia are ``(1 + e)`` times those of the parameters.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

from ..errors import require_finite
from ..machines.dynamics import WORK_SIZE, affine, kernel_for, legs
from ..machines.ups import _JIT
from ..params import Parameters
from .actuators import ACTUATORS, SPEED_BAND, ActuatorError, make_actuator, motor_torque_cap

__all__ = ["Plant", "build_plant", "Measurement"]

_KIND = {"ideal": 0, "hydraulic": 1, "electric": 2}


# ---------------------------------------------------------------------------
# compiled model (generic over the machine: ``mid`` picks its kernels, n pose coordinates, n legs)
# ---------------------------------------------------------------------------
# layout of the scratch vector ``w``: room for six legs
_PQ, _PDQ, _PB, _PR, _PDDX, _PF0, _PFS = 0, 6, 12, 18, 24, 30, 36   # (6) each
_PJ, _PA, _PM = 42, 78, 114      # J = dq/dx, A of f = A ddx + f0, the electric legs' A + m_r J (6 x 6)
_PAUG = 150                      # the augmented system of the n x n solve (6 x 7)
_PW = 192                        # the machine kernels' scratch (dynamics.WORK_SIZE)
W_SIZE = _PW + WORK_SIZE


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
def _solve(A, b, out, aug):
    """``A out = b`` for an n x n ``A`` (kept): Cramer's rule for n = 3 (the paper's machine, as
    before), else Gaussian elimination with partial pivoting on a copy in ``aug`` (n (n + 1),);
    returns ``det A`` (0 when singular: ``out`` is then NaN)."""
    n = b.shape[0]
    if n == 3:
        return _solve3(A, b, out)
    m = n + 1
    for i in range(n):
        for j in range(n):
            aug[m * i + j] = A[i, j]
        aug[m * i + n] = b[i]
    det = 1.0
    for k in range(n):
        p, big = k, abs(aug[m * k + k])
        for i in range(k + 1, n):
            v = abs(aug[m * i + k])
            if v > big:
                p, big = i, v
        if not big > 0.0:
            out[:] = np.nan
            return 0.0
        if p != k:
            det = -det
            for j in range(k, m):
                aug[m * k + j], aug[m * p + j] = aug[m * p + j], aug[m * k + j]
        piv = aug[m * k + k]
        det *= piv
        for i in range(k + 1, n):
            c = aug[m * i + k] / piv
            for j in range(k + 1, m):
                aug[m * i + j] -= c * aug[m * k + j]
    for i in range(n - 1, -1, -1):
        acc = aug[m * i + n]
        for j in range(i + 1, n):
            acc -= aug[m * i + j] * out[j]
        out[i] = acc / aug[m * i + i]
    return det


@nb.njit(**_JIT, inline="always")
def _leg_acceleration(J, bias, ddx, i):
    """Leg ``i``'s acceleration ``ddq_i = bias_i + J[i] . ddx`` (``bias``: ``ddq`` at ``ddx = 0``)."""
    acc = bias[i]
    for j in range(ddx.shape[0]):
        acc += J[i, j] * ddx[j]
    return acc


@nb.njit(**_JIT)
def _sqrt_reg(dp, delta):
    """``sign(dp) sqrt|dp|``, smooth through zero: ``dp / (dp^2 + delta^2)^(1/4)``."""
    return dp / math.sqrt(math.sqrt(dp * dp + delta * delta))


@nb.njit(**_JIT)
def _friction(ap, k, v):
    return ap[k] * v + ap[k + 1] * math.tanh(v / ap[k + 2])


@nb.njit(**_JIT)
def _rhs(mid, n, th, kind, ap, s, u, ds, f, w):
    """``ds/dt`` (into ``ds``) and the applied leg forces (into ``f``) at state ``s``, input ``u``,
    for machine ``mid`` with ``n`` pose coordinates and legs; ``w`` of :data:`W_SIZE`."""
    x, dx = s[0:n], s[n:2 * n]
    q, dq, bias, rhs, ddx = w[_PQ:_PQ + n], w[_PDQ:_PDQ + n], w[_PB:_PB + n], w[_PR:_PR + n], \
        w[_PDDX:_PDDX + n]
    f0 = w[_PF0:_PF0 + n]
    J = w[_PJ:_PJ + n * n].reshape((n, n))
    A = w[_PA:_PA + n * n].reshape((n, n))
    aug, work = w[_PAUG:_PAUG + n * (n + 1)], w[_PW:]
    legs(mid, th, x, dx, q, dq, bias, J, work)
    affine(mid, th, x, dx, f0, A, work)
    a0 = 2 * n  # the actuators' states
    if kind == 0:
        for i in range(n):
            f[i] = u[i]
            rhs[i] = u[i] - f0[i]
        _solve(A, rhs, ddx, aug)
    elif kind == 1:
        ps, pr, aa, ab, qc, stroke, v0, beta = ap[0], ap[1], ap[2], ap[3], ap[4], ap[5], ap[6], ap[7]
        kv, wv, zv, ci, dlt = ap[8], ap[9], ap[10], ap[11], ap[15]
        for i in range(n):
            pa, pb = s[a0 + 2 + 4 * i], s[a0 + 3 + 4 * i]
            f[i] = pa * aa - pb * ab - _friction(ap, 12, dq[i])
            rhs[i] = f[i] - f0[i]
        _solve(A, rhs, ddx, aug)
        for i in range(n):
            k = a0 + 4 * i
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
        M = w[_PM:_PM + n * n].reshape((n, n))
        # (A + m_r J) ddx = k tau - m_r bias - friction - f0
        for i in range(n):
            rhs[i] = kt * s[a0 + i] - mr * bias[i] - _friction(ap, 4, dq[i]) - f0[i]
            for j in range(n):
                M[i, j] = A[i, j] + mr * J[i, j]
        _solve(M, rhs, ddx, aug)
        for i in range(n):
            f[i] = kt * s[a0 + i] - mr * _leg_acceleration(J, bias, ddx, i) - _friction(ap, 4, dq[i])
            uc = min(tmax, max(-tmax, u[i]))
            wm = ap[8] * dq[i]                   # the motor's speed
            if wm != 0.0 and ap[7] < math.inf:   # the torque-speed curve, in the direction of turning
                sg = 1.0 if wm > 0.0 else -1.0
                cap = motor_torque_cap(tmax, ap[7], wm)
                uc = sg * min(sg * uc, cap)
            ds[a0 + i] = (uc - s[a0 + i]) / te
    for j in range(n):
        ds[j] = dx[j]
        ds[n + j] = ddx[j]


@nb.njit(**_JIT)
def _stiffness(mid, n, th, kind, ap, s, w_base, w):
    """The fastest mode at state ``s`` (rad/s) for the substeps."""
    if kind == 2 and ap[7] < math.inf:
        # an electric motor's torque-speed curve: between 90 % and 110 % of speed_max its torque falls by
        # k = tau_max / (0.1 speed_max) per rad/s, fed back through the current loop and the machine's
        # inertia: s^2 + s / T_e + mu / T_e = 0 with mu the largest of k_t r k J (A + m_r J)^-1 (bounded by
        # its row sums), so the pair's |s| is sqrt(mu / T_e) (without it, a 10 rad/s limit stepped at 2 ms
        # chattered the torque and let the motors run at 184 % of it)
        Jm, A, M = w[_PJ:_PJ + n * n].reshape((n, n)), w[_PA:_PA + n * n].reshape((n, n)), \
            w[_PM:_PM + n * n].reshape((n, n))
        b, y, aug, work = w[_PF0:_PF0 + n], w[_PR:_PR + n], w[_PAUG:_PAUG + n * (n + 1)], w[_PW:]
        legs(mid, th, s[0:n], s[n:2 * n], w[_PQ:_PQ + n], w[_PDQ:_PDQ + n], w[_PB:_PB + n], Jm, work)
        affine(mid, th, s[0:n], s[n:2 * n], b, A, work)
        for i in range(n):
            for j in range(n):
                M[j, i] = A[i, j] + ap[1] * Jm[i, j]   # transposed: row i of J M^-1 is M^-T J_i
        g = 0.0
        for i in range(n):
            for j in range(n):
                b[j] = Jm[i, j]
            _solve(M, b, y, aug)
            r = 0.0
            for j in range(n):
                r += abs(y[j])
            g = max(g, r)
        mu = ap[0] * ap[8] * ap[2] / (SPEED_BAND * ap[7]) * g
        if not mu < math.inf:   # a singular pose: the right-hand side says so
            return w_base
        return max(w_base, math.sqrt(mu / ap[3]))
    if kind != 1:
        return w_base
    aa, ab, qc, stroke, v0, beta = ap[2], ap[3], ap[4], ap[5], ap[6], ap[7]
    q = w[_PQ:_PQ + n]
    legs(mid, th, s[0:n], s[n:2 * n], q, w[_PDQ:_PDQ + n], w[_PB:_PB + n], w[_PJ:_PJ + n * n].reshape((n, n)),
         w[_PW:])
    vmin = 1e300
    for i in range(n):
        sd = q[i] - qc
        vmin = min(vmin, max(v0 + aa * sd, 0.1 * v0), max(v0 + ab * (stroke - sd), 0.1 * v0))
    dqdp = ap[8] / math.sqrt(ap[15]) + ap[11]
    return max(w_base, beta / vmin * dqdp)


@nb.njit(**_JIT)
def _step(mid, n, th, kind, ap, w_base, s, u, dt, f, ds0, w, k):
    """Advance ``s`` over ``dt`` by RK4 substeps (``h <= 2/w_max``). The applied forces and
    ``ds/dt`` at the start (with ``u``) go to ``f`` and ``ds0``. ``k`` (5, N) scratch.
    Returns the number of substeps."""
    ns = s.shape[0]
    wmax = _stiffness(mid, n, th, kind, ap, s, w_base, w)
    nsub = max(1, int(math.ceil(dt * wmax / 2.0)))
    h = dt / nsub
    k1, k2, k3, k4, st = k[0], k[1], k[2], k[3], k[4]
    fs = w[_PFS:_PFS + n]
    for sub in range(nsub):
        _rhs(mid, n, th, kind, ap, s, u, k1, fs, w)
        if sub == 0:
            for i in range(n):
                f[i] = fs[i]
            for i in range(ns):
                ds0[i] = k1[i]
        for i in range(ns):
            st[i] = s[i] + 0.5 * h * k1[i]
        _rhs(mid, n, th, kind, ap, st, u, k2, fs, w)
        for i in range(ns):
            st[i] = s[i] + 0.5 * h * k2[i]
        _rhs(mid, n, th, kind, ap, st, u, k3, fs, w)
        for i in range(ns):
            st[i] = s[i] + h * k3[i]
        _rhs(mid, n, th, kind, ap, st, u, k4, fs, w)
        for i in range(ns):
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return nsub


@nb.njit(**_JIT)
def _measure(mid, n, th, kind, ap, s, f_applied, q, dq, f, pa, pb, w):
    """Leg lengths and rates, and the measured leg forces, in place."""
    legs(mid, th, s[0:n], s[n:2 * n], q, dq, w[_PB:_PB + n], w[_PJ:_PJ + n * n].reshape((n, n)), w[_PW:])
    a0 = 2 * n
    for i in range(n):
        if kind == 1:
            pa[i], pb[i] = s[a0 + 2 + 4 * i], s[a0 + 3 + 4 * i]
            f[i] = pa[i] * ap[2] - pb[i] * ap[3]
        elif kind == 2:
            f[i] = s[a0 + i] * ap[0]
        else:
            f[i] = f_applied[i]


@nb.njit(**_JIT)
def _lengths_many(mid, n, th, X, Q, w):
    z = np.zeros(n)
    for k in range(X.shape[0]):
        J = w[_PJ:_PJ + n * n].reshape((n, n))
        legs(mid, th, X[k], z, Q[k], w[_PDQ:_PDQ + n], w[_PB:_PB + n], J, w[_PW:])


# ---------------------------------------------------------------------------
# Python API
# ---------------------------------------------------------------------------
@dataclass
class Measurement:
    """What the machine measures at a sample: leg lengths ``q`` and rates ``dq`` (one per leg), the leg
    forces ``f`` (hydraulic: from the chamber pressures, ``p_a A_a - p_b A_b``; electric:
    from the motor torque; ideal: the applied force) and, for hydraulic legs, ``pa, pb``."""

    q: np.ndarray
    dq: np.ndarray
    f: np.ndarray
    pa: np.ndarray | None = None
    pb: np.ndarray | None = None


def _axis_names(params, dof_names: tuple[str, ...]) -> tuple[str, ...]:
    """The pose coordinates spelled out (``heave``, ``roll``, ...), asked of the machine (its part
    ``cueing``'s ``AXES``); its ``dof_names`` for a machine without that part."""
    from ..machines import MachineError, part

    try:
        return tuple(part(params, "cueing").AXES)
    except MachineError:
        return tuple(dof_names)


class Plant:
    """Rigid body + actuators of one machine (immutable model; the state is the caller's array).

    ``params``: the controller's view of the machine (and its ``[actuator]`` table);
    ``actuator``: ``ideal`` | ``hydraulic`` | ``electric`` (default: the table's ``model``);
    ``payload_error``: the plant's platform mass and inertia are ``(1 + e)`` times those of
    ``params``. ``true_params`` is the machine the plant integrates.
    """

    def __init__(self, params: Parameters | Any | None = None, actuator: str | None = None,
                 payload_error: float = 0.0) -> None:
        params = Parameters() if params is None else params
        if actuator is not None and actuator not in ACTUATORS:
            raise ActuatorError(f"actuator.model: must be one of {', '.join(ACTUATORS)}, got {actuator!r}")
        if not (math.isfinite(payload_error) and payload_error > -1.0):
            raise ValueError(f"payload error must be a number > -1, got {payload_error:g}")
        self.params = params
        self.payload_error = float(payload_error)
        self.true_params = _with_payload(params, payload_error)
        shared = _shared(params)
        from ..machines import part

        turning = part(params, "actuator").COORDINATE_UNIT == "rad"   # the machine's answer: a crank's angle
        self.actuator = make_actuator(shared, actuator, turning)
        self.kind = self.actuator.kind
        self._kind = _KIND[self.kind]
        self.kernel = kernel_for(self.true_params)
        self.dof_names = self.kernel.dof_names
        self.n_dof = n = self.kernel.n_dof
        self.n_legs = self.kernel.n_legs
        self.axis_names = _axis_names(params, self.dof_names)  # for people
        self.dof_units = self.kernel.dof_units
        self._mid, self._th = self.kernel.mid, self.kernel.theta
        self._ap = np.ascontiguousarray(self.actuator.vector(), dtype=np.float64)
        self._w_base = float(self.actuator.stiffest_mode(_shared(self.true_params)))
        self.n_states = 2 * n + n * self.actuator.n_states
        self._w = np.zeros(W_SIZE)
        self._k = np.zeros((5, self.n_states))
        self._scratch = np.zeros(n)
        self.f = np.zeros(n)  # the applied forces at the start of the last step
        self.ds = np.zeros(self.n_states)  # ds/dt at the start of the last step

    # -- names (python-control) ----------------------------------------------
    @property
    def state_names(self) -> list[str]:
        names = list(self.dof_names) + [f"d{a}" for a in self.dof_names]
        for i in self._legs:
            names += [f"{n}{i}" for n in self.actuator.state_names]
        return names

    @property
    def _legs(self) -> range:
        return range(1, self.n_legs + 1)

    @property
    def input_names(self) -> list[str]:
        """One per leg, the unit in the name (python-control 0.10 takes any name without a ``.``;
        it reads ``name[i]`` as element ``i`` of a vector signal, so the unit is a suffix): ideal
        ``f1_N ..`` (the commanded force, N; the applied one is the output ``f1``; on cranks ``tau1_Nm ..``,
        the commanded motor torque, N m: the machine's ``actuator`` part names it), electric
        ``tau1_Nm ..`` (the motor torque command, N m), hydraulic ``xv1_cmd ..`` (the spool position
        command, -1..1)."""
        if self.kind == "ideal":   # the commanded actuator force, named and in the unit the machine gives it
            from ..machines import part

            a = part(self.params, "actuator")
            return [f"{a.FORCE_SYMBOL}{i}_{a.FORCE_UNIT.replace(' ', '')}" for i in self._legs]
        return [self.actuator.input_name.format(i=i) for i in self._legs]

    @property
    def input_units(self) -> list[str]:
        """The unit of each input (:attr:`input_names`)."""
        if self.kind == "ideal":
            from ..machines import part

            return [part(self.params, "actuator").FORCE_UNIT] * self.n_legs
        return [self.actuator.input_unit] * self.n_legs

    @property
    def output_names(self) -> list[str]:
        legs = self._legs
        names = [f"q{i}" for i in legs] + [f"dq{i}" for i in legs] + [f"f{i}" for i in legs]
        names += list(self.dof_names)
        if self.kind == "hydraulic":
            names += [f"pa{i}" for i in legs] + [f"pb{i}" for i in legs]
        return names

    # -- states and the operating point -----------------------------------------
    def _check_state(self, s: np.ndarray, check: bool = False) -> np.ndarray:
        s = np.asarray(s, dtype=np.float64)
        if s.shape != (self.n_states,):
            raise ValueError(f"the {self.kind} plant's state has {self.n_states} entries, "
                             f"got shape {s.shape}")
        if check:
            require_finite("s", s, self.state_names)
        return s

    def _input(self, u: np.ndarray, check: bool = False) -> np.ndarray:
        u = np.asarray(u, dtype=np.float64)
        if u.shape != (self.n_legs,):
            raise ValueError(f"the plant takes {self.n_legs} actuator commands, got shape {u.shape}")
        if check:
            require_finite("u", u, self.input_names)
        return u

    def static_forces(self, x: np.ndarray) -> np.ndarray:
        """Leg forces that hold the true platform at rest at pose ``x``."""
        return self.kernel.inverse_dynamics(x)

    def rest_state(self, x: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """State at rest at pose ``x`` (default neutral) and the input that keeps it there.

        Hydraulic: spool slightly open so that the orifice flows balance the internal
        leakage, chamber pressures with ``p_a + p_b = p_s + p_r`` and ``p_a A_a - p_b A_b = f``;
        electric: the torque that holds the static force."""
        x = np.array(self.params.neutral_pose if x is None else x, dtype=np.float64)
        fs = self.static_forces(x)
        n = self.n_dof
        s = np.zeros(self.n_states)
        s[:n] = x
        if self.kind == "ideal":
            return s, fs.copy()
        a = self.actuator
        if self.kind == "electric":
            tau = fs / a.force_per_torque
            s[2 * n:3 * n] = tau
            return s, tau.copy()
        u = np.empty(n)
        ps, pr = a.supply_pressure, a.return_pressure
        for i in range(n):
            pa = (fs[i] + (ps + pr) * a.area_b) / (a.area_a + a.area_b)
            pb = ps + pr - pa
            if not (pr < pa < ps and pr < pb < ps):
                raise ActuatorError(f"actuator.supply_pressure: {ps:g} Pa cannot hold the static force of "
                                    f"leg {i + 1} ({fs[i]:.0f} N) with these areas")
            # the spool opening whose (regularised) orifice flows carry the internal leakage
            leak = a.leakage * (pa - pb)
            root = _sqrt_reg(ps - pa, a.delta_p) if leak >= 0 else _sqrt_reg(pa - pr, a.delta_p)
            xv = leak / (a.valve_flow_gain * root)
            s[2 * n + 4 * i:2 * n + 4 * i + 4] = (xv, 0.0, pa, pb)
            u[i] = xv
        return s, u

    def state_on(self, x: np.ndarray, dx: np.ndarray | None = None, ddx: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """State on a motion: at pose ``x`` with rate ``dx``, the actuators applying the forces that give
        the true platform the acceleration ``ddx`` (its inverse dynamics), and the command that keeps
        them applying it. At rest (``dx = ddx = 0``) it is :meth:`rest_state`.

        Ideal: the force; electric: the torque that also accelerates the rotor and overcomes the
        screw's friction at the leg rate; hydraulic: the spool opening and chamber pressures at which
        the pressure force is the inverse dynamics plus the seal friction and the pressures are steady
        (the orifice flows feed the piston's motion and the leakage)."""
        n = self.n_dof
        z = np.zeros(n)
        dx = z if dx is None else np.asarray(dx, dtype=np.float64)
        ddx = z if ddx is None else np.asarray(ddx, dtype=np.float64)
        if not (dx.any() or ddx.any()):
            return self.rest_state(x)
        x = np.array(x, dtype=np.float64)
        s, _ = self.rest_state(x)
        s[n:2 * n] = dx
        f = self.kernel.inverse_dynamics(x, dx, ddx)  # the true machine's rigid-body forces
        if self.kind == "ideal":
            return s, f
        q, dq, bias, J = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, n))
        legs(self._mid, self._th, x, dx, q, dq, bias, J, np.zeros(WORK_SIZE))
        a = self.actuator
        friction = a.viscous_friction * dq + a.coulomb_friction * np.tanh(dq / a.friction_velocity)
        if self.kind == "electric":
            tau = (f + a.reflected_mass * (J @ ddx + bias) + friction) / a.force_per_torque
            if np.abs(tau).max() > a.torque_max:
                i = int(np.argmax(np.abs(tau)))
                raise ActuatorError(f"actuator.torque_max: {a.torque_max:g} N m cannot move leg {i + 1} so "
                                    f"(it needs {tau[i]:.1f} N m)")
            s[2 * n:3 * n] = tau
            return s, tau
        return self._hydraulic_on(s, f + friction)

    def _hydraulic_on(self, s: np.ndarray, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The spool openings and pressures of state ``s`` (pose and rate set) at which each leg's
        pressure force ``p_a A_a - p_b A_b`` is ``force`` and ``dp_a/dt = dp_b/dt = 0``: the orifice
        flows feed the piston's motion and the leakage. Per leg, with ``p_b`` from the force, the flow
        equations' ratio is one equation in ``p_a`` (bracketed, Brent), for the spool opening either way."""
        from scipy.optimize import brentq

        a, n = self.actuator, self.n_dof
        ps, pr, aa, ab, kv, ci, dlt = (a.supply_pressure, a.return_pressure, a.area_a, a.area_b,
                                       a.valve_flow_gain, a.leakage, a.delta_p)
        q, dq = np.zeros(n), np.zeros(n)
        legs(self._mid, self._th, s[:n], s[n:2 * n], q, dq, np.zeros(n), np.zeros((n, n)),
             np.zeros(WORK_SIZE))
        s = s.copy()
        u = np.empty(self.n_legs)
        for i in range(self.n_legs):
            F, v = float(force[i]), float(dq[i])
            lo, hi = max(pr, (F + ab * pr) / aa), min(ps, (F + ab * ps) / aa)  # p_a, p_b inside (p_r, p_s)
            found = None
            if lo < hi:
                for sign in (1.0, -1.0):  # spool open towards A (supply -> A, B -> return), or towards B
                    def flows(pa, sign=sign, F=F, v=v):
                        pb = (aa * pa - F) / ab
                        leak = ci * (pa - pb)
                        ra = _sqrt_reg(ps - pa, dlt) if sign > 0 else _sqrt_reg(pa - pr, dlt)
                        rb = _sqrt_reg(pb - pr, dlt) if sign > 0 else _sqrt_reg(ps - pb, dlt)
                        return aa * v + leak, ab * v + leak, ra, rb

                    def g(pa, flows=flows):
                        qa, qb, ra, rb = flows(pa)
                        return qa * rb - qb * ra
                    e = 1e-9 * (hi - lo)
                    if g(lo + e) * g(hi - e) > 0:
                        continue
                    pa = brentq(g, lo + e, hi - e, xtol=1e-9, rtol=1e-15)
                    qa, qb, ra, rb = flows(pa)
                    xv = qa / (kv * ra) if abs(ra) > abs(rb) else qb / (kv * rb)
                    if sign * xv >= 0 and abs(xv) <= 1.0:
                        found = pa, (aa * pa - F) / ab, xv
                        break
            if found is None:
                raise ActuatorError(f"actuator.supply_pressure: {ps:g} Pa and this valve cannot push leg "
                                    f"{i + 1} with {F:.0f} N at {v:.3g} m/s (the flow needs a larger valve "
                                    "or supply)")
            k = 2 * n + 4 * i
            s[k:k + 4] = found[2], 0.0, found[0], found[1]
            u[i] = found[2]
        return s, u

    # -- dynamics ---------------------------------------------------------------
    def derivative(self, s: np.ndarray, u: np.ndarray, check: bool = True) -> np.ndarray:
        """``ds/dt`` at state ``s`` and input ``u`` (new array). NaN or infinite values in ``s`` or
        ``u`` raise :class:`~motionbase.errors.InputError` naming the argument, unless
        ``check=False``."""
        s = self._check_state(s, check)
        ds = np.zeros(self.n_states)
        _rhs(self._mid, self.n_dof, self._th, self._kind, self._ap, s, self._input(u, check), ds, self.f,
             self._w)
        return ds

    def forces(self, s: np.ndarray, u: np.ndarray, check: bool = True) -> np.ndarray:
        """The forces the actuators apply to the legs at ``(s, u)`` (new array; ``check`` as in
        :meth:`derivative`)."""
        self.derivative(s, u, check)
        return self.f.copy()

    def step(self, s: np.ndarray, u: np.ndarray, dt: float, check: bool = True) -> int:
        """Advance ``s`` in place over ``dt`` with ``u`` held (RK4 substeps, see the module
        docstring). ``self.f`` and ``self.ds`` then hold the applied forces and ``ds/dt`` at the
        start of the step (what a log of that instant records). Returns the substeps taken. NaN or
        infinite values in ``s``, ``u`` or ``dt`` raise :class:`~motionbase.errors.InputError` naming the
        argument, unless ``check=False`` (a hot loop that checks its own result, as
        :func:`~motionbase.control.simulate.track` does)."""
        if check:
            require_finite("s", s, self.state_names)
            require_finite("u", u, self.input_names)
            if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
                from ..errors import InputError

                raise InputError(f"dt: must be a finite number > 0, got {dt!r}")
        return _step(self._mid, self.n_dof, self._th, self._kind, self._ap, self._w_base, s, self._input(u),
                     float(dt), self.f, self.ds, self._w, self._k)

    def outputs(self, s: np.ndarray, u: np.ndarray, check: bool = True) -> np.ndarray:
        """Outputs (names :attr:`output_names`) at ``(s, u)`` (``check`` as in :meth:`derivative`)."""
        s = self._check_state(s, check)
        return self._outputs(s, self._input(u, check), np.zeros(self.n_states))

    def _outputs(self, s: np.ndarray, u: np.ndarray, ds: np.ndarray) -> np.ndarray:
        # one right-hand side: it leaves the leg lengths and rates of ``s`` in its scratch
        n = self.n_dof
        _rhs(self._mid, n, self._th, self._kind, self._ap, s, u, ds, self.f, self._w)
        y = [self._w[_PQ:_PQ + n], self._w[_PDQ:_PDQ + n], self.f, s[:n]]
        if self.kind == "hydraulic":
            y += [s[2 * n + 2::4], s[2 * n + 3::4]]
        return np.concatenate(y)

    def leg_lengths(self, x: np.ndarray, check: bool = True) -> np.ndarray:
        """Leg lengths (N, m) of the true machine at poses ``x`` (N, n). NaN or infinite poses raise
        :class:`~motionbase.errors.InputError` naming ``x``, unless ``check=False``."""
        X = np.ascontiguousarray(np.atleast_2d(np.asarray(x, np.float64)))
        if X.shape[1] != self.n_dof:
            raise ValueError(f"poses of {self.n_dof} coordinates expected, got shape {X.shape}")
        if check:
            require_finite("x", X, self.dof_names)
        Q = np.empty((X.shape[0], self.n_legs))
        _lengths_many(self._mid, self.n_dof, self._th, X, Q, np.zeros(W_SIZE))
        return Q

    def new_measurement(self) -> Measurement:
        """A measurement with room for this plant's signals (reused by :meth:`measure`)."""
        hyd = self.kind == "hydraulic"
        n = self.n_legs
        return Measurement(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n) if hyd else None,
                           np.zeros(n) if hyd else None)

    def measure(self, s: np.ndarray, out: Measurement | None = None, check: bool = True) -> Measurement:
        """Exact measurement at state ``s``, into ``out`` when given (add sensor effects with
        :class:`~motionbase.control.controllers.Sensor`). Ideal legs report the force of the
        last step. A NaN or infinite state raises :class:`~motionbase.errors.InputError` naming ``s``,
        unless ``check=False`` (a loop whose states come from :meth:`step`)."""
        if check:
            self._check_state(s, True)
        m = self.new_measurement() if out is None else out
        pa = m.pa if m.pa is not None else self._scratch
        pb = m.pb if m.pb is not None else self._scratch
        _measure(self._mid, self.n_dof, self._th, self._kind, self._ap, s, self.f, m.q, m.dq, m.f, pa, pb,
                 self._w)
        return m

    # -- python-control ------------------------------------------------------------
    def to_control(self, name: str = "motionbase", dt: float | None = None):
        """The plant as a ``control.NonlinearIOSystem`` with named states, inputs (:attr:`input_names`,
        the unit in each name: ``f1_N``, ``tau1_Nm``, ``xv1_cmd``) and outputs.

        ``dt=None``: continuous time, ``ds/dt`` from the compiled right-hand side (about 15 us a call;
        ``control.input_output_response`` over 0.5 s takes about 0.03 s once the kernels are compiled,
        see docs/control.md). ``dt`` (s): discrete time, one update is one period of :meth:`step`
        with the input held (zero-order hold, the closed loop's RK4 substeps), for a stiff
        (hydraulic) plant or a controller sampled at ``1 / dt``."""
        import control

        n_s = self.n_states
        ds = np.zeros(n_s)

        def vec(v, size):
            v = np.asarray(v, dtype=np.float64)
            return v if v.flags.c_contiguous and v.shape == (size,) else np.ascontiguousarray(v).reshape(size)

        def derivative(t, x, u, params):
            out = np.empty(n_s)
            _rhs(self._mid, self.n_dof, self._th, self._kind, self._ap, vec(x, n_s), vec(u, self.n_legs), out,
                 self.f, self._w)
            return out

        def period(t, x, u, params):
            s = np.array(x, dtype=np.float64).reshape(n_s)
            self.step(s, vec(u, self.n_legs), h)
            return s

        def output(t, x, u, params):
            return self._outputs(vec(x, n_s), vec(u, self.n_legs), ds)

        names = dict(states=self.state_names, inputs=self.input_names, outputs=self.output_names, name=name)
        if dt is None:
            return control.nlsys(derivative, output, **names)
        h = float(dt)
        if not (math.isfinite(h) and h > 0):
            raise ValueError(f"the sampling time must be > 0 s, got {dt!r}")
        return control.nlsys(period, output, dt=h, **names)


def _shared(params: Any) -> Parameters:
    """The :class:`~motionbase.params.Parameters` holding the inertial keys and the ``[actuator]`` table
    (a Stewart platform's ``shared``)."""
    return getattr(params, "shared", params)


def _with_payload(params: Any, e: float) -> Any:
    """``params`` with the platform's mass and inertia ``(1 + e)`` times theirs."""
    P = _shared(params)
    heavy = P.replace(platform_mass=P.platform_mass * (1 + e), platform_inertia=P.platform_inertia * (1 + e))
    if heavy is P or P is params:
        return heavy
    return dataclasses.replace(params, shared=heavy)


def build_plant(params: Parameters | Any | None = None, actuator: str | None = None,
                payload_error: float = 0.0) -> Plant:
    """:class:`Plant` of ``params`` (the function form, Pinocchio style)."""
    return Plant(params, actuator, payload_error)
