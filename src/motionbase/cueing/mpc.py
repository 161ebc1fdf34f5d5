"""Optimal motion cueing: model-predictive control of the perceived motion, inside the machine's limits.

At every output sample a quadratic program plans the platform's accelerations over a receding
horizon (``mpc.horizon`` s in model steps of ``mpc.step`` s, the moves blocked by
``mpc.blocks``) so that what the pilot would *perceive* on the platform follows what they would
perceive in the aircraft (Dagdelen et al. 2009, *Model-based predictive motion cueing strategy
for vehicle driving simulators*, Control Eng. Practice 17; Katliar et al. 2017 on the MPI
CyberMotion simulator); the first planned acceleration is applied until the next sample and the
plan is made again (receding horizon).

- **Platform**: a double integrator per pose coordinate about neutral, ``x~' = v``, ``v' = u``
  (``u = ddx``), exact over a step with ``u`` held.
- **What it gives the pilot**: the specific force at the head and the body rates in aircraft
  axes, ``y = y_0 + C_x x~ + C_v v + C_a u``, the linearisation at neutral of
  :func:`motionbase.cueing.cockpit.simulated_cues` (central differences; tilt coordination
  appears by itself through gravity: ``d f_x / d psi = -g``). With ``mpc.relinearise`` (default) its
  static part, gravity's specific force in the tilted cockpit, and that part's Jacobian are taken
  again at every sample at the current pose (:meth:`MPCCueing._relinearise`; the machine's room
  gives the closed form, ``static_cues``): at neutral ``d f_z / d phi`` is zero, so a plan held at
  30 deg of tilt did not see the ``g (1 - cos 30 deg) = 1.3 m/s^2`` of ``f_z`` it takes from the
  pilot. The rate and acceleration terms stay those at neutral.
- **Perception**: the otolith (Young & Meiry 1968) and semicircular-canal (Young & Oman 1969;
  Telban & Cardullo 2005) models of :mod:`motionbase.cueing.perception` as one linear state
  space, discretised exactly (zero-order hold) at the model step and driven by the error
  ``e = y_platform - y_aircraft`` (the models are linear, so the perceived error is the
  perception of the error); its state ``xi`` is carried between samples by the same
  realisation discretised at the sample time, so each plan starts from what the pilot has felt.
- **Cost** over the horizon, every term dimensionless:
  ``sum_k |pi_k / thr|^2 + |w_x x~_k / b|^2 + |w_v v_k|^2 + |w_u u_k|^2 + sum_j (w_s s_j^2 + w_l s_j)``
  with ``pi`` the perceived error, ``thr`` the perception thresholds
  (:class:`~motionbase.cueing.washout.CueingSettings`), ``b`` the half-widths of the pose box,
  and ``s`` the slacks of the softened constraints.
- **Constraints**: the pose inside a box about neutral certified inside the workspace (every
  point of an 11^3 grid of the box, corners included, passes every pose limit of the
  parameters: a convex inner approximation); leg speeds ``|J(x) v_k| <= speed_max`` and leg
  forces ``f(x, dx) + A_f(x) u_k`` inside ``force_range`` over the first
  ``mpc.constrained_steps`` steps, with ``J`` and the affine force map ``f = A_f ddx + b`` of the
  machine's compiled kernel (:mod:`motionbase.machines`) at the current state. The tilt-rate
  perception threshold bounds the *false* rotation, the platform's roll and pitch rates as the
  pilot gets them minus the aircraft's (tilt coordination must stay below it; a rotation the
  aircraft makes may be followed), with a quadratic penalty only (``weight_false_rotation``):
  a soft constraint. Each limit group has its own slack with an exact
  (linear) and a quadratic penalty, so the QP is always feasible; the rows are scaled so a
  slack of 0.01 is 1 % of the limit. The guard (:mod:`motionbase.guard`) stands after the
  cueing in every path and keeps the true limits by construction.
- **Solver**: DAQP (Arnstrom, Bemporad & Axehill 2022, *A dual active-set solver for embedded
  quadratic programming using recursive LDL updates*, IEEE TAC 67(8)), warm-started from the
  last solution's active set (its multipliers). The condensed problem is small and dense
  (``3 x len(blocks)`` moves plus 5 slacks, about a hundred two-sided rows): an active-set
  solver made for embedded MPC solves it exactly in ~0.1 ms. Measured while building this on
  the same problems: OSQP 1.1 (sparse ADMM) needed ~3.6 ms and mostly hit its time budget;
  ProxQP's dense backend was fast but declared feasible problems (slacks make every one
  feasible) primal infeasible on 13 % of the steps of a doublet. A solve that does not report
  success, or returns a non-finite plan, applies the previous plan shifted in time (then a
  critically damped return to neutral once it runs out), counted in ``failures``.
- **Prediction**: ``constant`` (the aircraft's latest specific force and rates held over the
  horizon: what a live simulator gives), ``decay`` (the latest cue relaxing to level flight's,
  ``y_k = y_level + e^(-t_k / tau) (y_now - y_level)`` at the horizon's step times ``t_k``, ``tau`` =
  ``prediction_tau``: a manoeuvre's cues do not last, and a plan that expects them to spends the
  workspace on holding them), ``adaptive`` (each channel's deviation ``d = y - y_level`` from level
  flight's cues taken for a first-order autoregressive process whose coefficient is fitted to the
  input itself as it comes: ``rho = sum_i lam^i d_(t-i) d_(t-i-L) / sum_i lam^i d_(t-i-L)^2``, the
  least-squares AR(1) coefficient at the lag ``L = prediction_lag`` with exponential forgetting
  ``lam = e^(-dt / prediction_window)`` (Ljung 1999, *System Identification*, 2nd ed., sec. 11.2),
  clipped to ``[0, 1]``; then ``y_k = y_level + rho^(t_k / L) d_now``: a sustained turn's cues,
  whose ``rho`` is near 1, are held as by ``constant``; a gust's, whose ``rho`` is small, are
  expected to pass, so the plan neither tilts for a lateral gust as if it lasted nor spends its
  roll on a rate that would integrate to a tilt; a channel with no history yet is held), or
  ``oracle`` (the whole flight known: the yardstick; Bruschetta et al. 2019).
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..machines.region import PoseRegion
from ..params import Parameters

__all__ = ["MPCSettings", "MPCCueing", "mpc_cue_flight", "certified_region", "PoseRegion", "MPCError",
           "load_mpc_settings",
           "perception_model"]


#: the solve times kept (the last ones; 2.9 h at 100 Hz)
SOLVE_TIMES_KEPT = 1 << 20


class MPCError(ValueError):
    """MPC settings that cannot work (the message names the TOML key)."""


#: what the MPC assumes of the aircraft's cues over its horizon (module docstring)
PREDICTIONS = ("constant", "decay", "adaptive", "oracle")
#: the inputs the plan is made for are clipped to these (per axis, aircraft axes; beyond any aircraft:
#: 10 g, 573 deg/s): a crash's 1e6 m/s^2 left the perceived-error cost so steep that the region's
#: exact penalty gave way and the plan's own pitch ran to 12 rad for the rest of the flight (the guard
#: held the machine, braked); a second held at these bounds takes the plan at most 7 % of a
#: half-width past the region (tests/test_mpc.py's hostile flight), the guard's margin beyond it
INPUT_FORCE_MAX = 10.0 * 9.80665   # m/s^2
INPUT_RATE_MAX = 10.0              # rad/s


@dataclass(frozen=True)
class MPCSettings:
    """The ``[mpc]`` table of the cueing TOML. Horizon and step in s; ``blocks`` the model steps
    each planned move is held for (they sum to ``horizon / step``); weights as in the module's
    cost: excursion per heave, roll, pitch (over the box half-width), rate (per m/s or rad/s),
    effort (per m/s^2 or rad/s^2); slack weights; tilt-rate threshold in deg/s; the pose box
    as a share of the axes' excursions."""

    horizon: float = 1.5
    step: float = 0.1
    blocks: tuple[int, ...] = (1, 1, 1, 1, 2, 2, 2, 2, 3)
    constrained_steps: int = 4
    weight_excursion: tuple[float, float, float] = (0.3, 0.3, 0.3)
    weight_rate: tuple[float, float, float] = (0.3, 0.3, 0.3)
    weight_effort: tuple[float, float, float] = (0.03, 0.03, 0.03)
    weight_jerk: float = 1.0
    weight_slack: float = 1e6
    weight_slack_linear: float = 1e5
    weight_false_rotation: float = 3.0
    tilt_rate_deg: float = 3.0
    box_share: float = 0.95
    max_iter: int = 200
    prediction: str = "constant"
    prediction_tau: float = 2.0
    prediction_lag: float = 0.3
    prediction_window: float = 5.0
    relinearise: bool = True
    input_smoothing_hz: float = 10.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if f.name == "prediction":
                continue
            if f.name == "relinearise":
                if not isinstance(v, bool):
                    raise MPCError(f"mpc.relinearise: expected true or false, got {v!r}")
                continue
            for x in vals:
                if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                    raise MPCError(f"mpc.{f.name}: expected finite numbers, got {v!r}")
        if self.prediction not in PREDICTIONS:
            raise MPCError(f"mpc.prediction: must be one of {', '.join(PREDICTIONS)}, "
                           f"got {self.prediction!r}")
        for name in ("prediction_tau", "prediction_lag", "prediction_window"):
            if not getattr(self, name) > 0:
                raise MPCError(f"mpc.{name}: must be > 0 s, got {getattr(self, name):g}")
        if not (self.step > 0 and self.horizon >= 2 * self.step):
            raise MPCError(f"mpc.horizon: must be at least two steps of mpc.step = {self.step:g} s, "
                           f"got {self.horizon:g} s")
        n = int(round(self.horizon / self.step))
        if abs(n * self.step - self.horizon) > 1e-9 * self.horizon:
            raise MPCError(f"mpc.horizon: must be a whole number of mpc.step = {self.step:g} s, "
                           f"got {self.horizon:g} s")
        if any(int(b) != b or b < 1 for b in self.blocks) or sum(self.blocks) != n:
            raise MPCError(f"mpc.blocks: whole numbers >= 1 summing to the horizon's {n} steps, got "
                           f"{list(self.blocks)} (sum {sum(self.blocks)})")
        if not 1 <= self.constrained_steps <= n:
            raise MPCError(f"mpc.constrained_steps: must be from 1 to the horizon's {n} steps, "
                           f"got {self.constrained_steps}")
        for name in ("weight_excursion", "weight_rate", "weight_effort"):
            v = getattr(self, name)
            if len(v) != 3 or min(v) < 0:
                raise MPCError(f"mpc.{name}: three weights >= 0 (heave, roll, pitch), got {list(v)}")
        if min(self.weight_effort) <= 0:
            raise MPCError(f"mpc.weight_effort: must be > 0 (the QP needs it), "
                           f"got {list(self.weight_effort)}")
        if not self.weight_jerk >= 0:
            raise MPCError(f"mpc.weight_jerk: must be >= 0, got {self.weight_jerk:g}")
        for name in ("weight_slack", "weight_slack_linear", "weight_false_rotation", "tilt_rate_deg",
                     "max_iter"):
            if not getattr(self, name) > 0:
                raise MPCError(f"mpc.{name}: must be > 0, got {getattr(self, name):g}")
        if not self.input_smoothing_hz > 0:
            raise MPCError(f"mpc.input_smoothing_hz: must be > 0 Hz, got {self.input_smoothing_hz:g}")
        if not 0 < self.box_share <= 1:
            raise MPCError(f"mpc.box_share: must be in (0, 1], got {self.box_share:g}")

    @property
    def steps(self) -> int:
        return int(round(self.horizon / self.step))

    def to_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}


def load_mpc_settings(path: str | Path | None, **override) -> MPCSettings:
    """The ``[mpc]`` table of a cueing TOML (every key optional), then ``override``."""
    import tomllib

    data: dict = {}
    if path is not None:
        with open(path, "rb") as fh:
            data = dict(tomllib.load(fh).get("mpc", {}))
    known = {f.name for f in fields(MPCSettings)}
    bad = sorted(set(data) - known)
    if bad:
        raise MPCError(f"{path}: unknown key mpc.{bad[0]} (known: {', '.join(sorted(known))})")
    data.update(override)
    for k, v in list(data.items()):
        if isinstance(v, list):
            data[k] = tuple(v)
    return MPCSettings(**data)


def cue_jacobians(plant: Plant) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``y_0`` (6,) and ``C_x, C_v, C_a`` (6, n) of the head's specific force and body rates (aircraft
    axes) about neutral and rest: central differences of the plant's cues (for the paper's machine
    :func:`~motionbase.cueing.cockpit.simulated_cues`)."""
    n = plant.n
    x0 = np.asarray(plant.neutral, float)
    z = np.zeros(n)

    def y(x, v, a):
        f, w = plant.cues(x, v, a)
        return np.r_[f, w]

    h = 1e-6
    C = []
    for which in range(3):
        M = np.empty((6, n))
        for j in range(n):
            d = np.zeros(n)
            d[j] = h
            plus = [x0 + d * (which == 0), z + d * (which == 1), z + d * (which == 2)]
            minus = [x0 - d * (which == 0), z - d * (which == 1), z - d * (which == 2)]
            M[:, j] = (y(*plus) - y(*minus)) / (2 * h)
        C.append(M)
    return y(x0, z, z), C[0], C[1], C[2]


def _static_jacobian(static_cues, x: np.ndarray, h: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """The plant's cue at rest at ``x`` (6,) and its Jacobian (6, n), central differences."""
    n = x.shape[0]
    J = np.empty((6, n))
    d = np.zeros(n)
    for j in range(n):
        d[j] = h
        J[:, j] = (static_cues(x + d) - static_cues(x - d)) / (2.0 * h)
        d[j] = 0.0
    return static_cues(x), J


def perception_model() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``A, B, C, D`` of the six channels (otoliths on ``f``, canals on ``omega``) as one continuous
    state space, the python-control realisations of :mod:`~motionbase.cueing.perception`."""
    import control
    from scipy.linalg import block_diag

    from .perception import otolith, semicircular_canal

    blocks = [control.ss(otolith())] * 3 + [control.ss(semicircular_canal())] * 3
    return tuple(block_diag(*[np.asarray(getattr(b, m), float) for b in blocks]) for m in "ABCD")


def _c2d(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: ``expm([[A, B], [0, 0]] dt)``."""
    from scipy.linalg import expm

    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * dt, B * dt
    E = expm(M)
    return E[:n, :n], E[:n, n:]


@dataclass
class Plant:
    """What the MPC needs of a machine: ``n`` pose coordinates about ``neutral``; ``cues(x, v, a)`` the
    specific force and body rates it gives the pilot (aircraft axes, (3,) each); the certified pose
    ``region``; ``legs`` actuators with ``speed_jacobian(x)`` (legs, n) and their speed limit ``vmax``
    (``inf``: none); ``force_map(x, v)`` the affine leg forces ``(f0, A_f)`` with ``f = f0 + A_f ddx``
    and ``force_range`` (``None``: no force rows); ``guard`` the :class:`~motionbase.machines.Machine`
    whose guard stands after the cueing offline (``None``: none)."""

    n: int
    neutral: np.ndarray
    cues: Any
    region: PoseRegion
    legs: int
    speed_jacobian: Any
    vmax: float
    force_map: Any = None
    force_range: tuple[float, float] | None = None
    guard: Any = None
    weights_of: Any = None
    lengths: Any = None
    stroke: tuple[float, float] | None = None
    static_cues: Any = None


def plant_for(params, share: float = 0.95) -> Plant:
    """The :class:`Plant` of a parameter set, from what its machine declares it needs
    (``Machine.plant_parts``: the machine's room, ``machines/<room>/plan.py``)."""
    from ..machines import machine_for

    machine = machine_for(params)
    try:
        return Plant(**machine.plant_parts(share))
    except ValueError as exc:   # no convex region about the neutral pose fits inside the workspace
        raise MPCError(str(exc)) from None


def certified_region(params, share: float = 0.95, n: int | None = None) -> PoseRegion:
    """The certified pose region of the machine ``params`` describes, asked of its part ``plan``
    (:func:`motionbase.machines.rph3.plan.certified_region` on the paper's machine: ``n`` 13 by default;
    the Stewart platform's, 5)."""
    from ..machines import part

    plan = part(params, "plan")
    return plan.certified_region(params, share) if n is None else plan.certified_region(params, share, n)


#: DAQP's exit flags (https://darnstrom.github.io/daqp/parameters)
_DAQP_EXIT = {1: "solved", 2: "solved (soft)", -1: "infeasible", -2: "cycling", -3: "unbounded",
              -4: "iteration limit", -5: "nonconvex", -6: "infeasible start"}

# slack variables, after the moves
_S_BOX, _S_SPEED, _S_FORCE, _S_ROLL, _S_PITCH = range(5)
_NS = 5


class MPCCueing:
    """The MPC cueing of one machine at output period ``dt`` (module docstring).

    ``step(f, omega, dt)`` as :class:`~motionbase.cueing.washout.MotionCueing` (aircraft axes in,
    ``(x, dx, ddx)`` views of one buffer out). For the oracle, set ``future`` (N, 6) to the
    aircraft's ``f, omega`` at the model steps ahead before each step. ``solve_times`` (s),
    ``failures`` and ``statuses`` count what the solver did.
    """

    def __init__(self, params: Parameters, settings: MPCSettings | None = None, dt: float = 0.01,
                 cueing=None) -> None:
        from .washout import CueingSettings

        self.params = params
        self.settings = s = MPCSettings() if settings is None else settings
        if not dt > 0:
            raise MPCError(f"the output period must be > 0 s, got {dt!r}")
        self.dt = float(dt)
        self._level = np.array([0.0, 0.0, -params.gravity, 0.0, 0.0, 0.0])
        self._decay = np.exp(-np.arange(s.steps) * s.step / s.prediction_tau)
        # the adaptive prediction's AR(1) fit: the last L samples of d (a ring), the forgetting sums
        # sum lam^i d_t d_(t-L) and sum lam^i d_(t-L)^2, and rho^(t_k / L)'s exponents
        self._lag_n = max(1, int(round(s.prediction_lag / self.dt)))
        self._ring = np.zeros((self._lag_n, 6))
        self._sxy, self._syy = np.zeros(6), np.zeros(6)
        self._expo = (np.arange(s.steps) * s.step / (self._lag_n * self.dt))[:, None]
        self.plant = plant = plant_for(params, s.box_share)
        self.machine = plant.guard
        self.nd = nd = plant.n
        N, D = s.steps, s.step
        self.N = N
        self.xn = np.array(plant.neutral, float)
        self.y0, Cx, Cv, Ca = cue_jacobians(plant)
        self._C = (Cx, Cv, Ca)
        Ap, Bp, Cp, Dp = perception_model()
        Apd, Bpd = _c2d(Ap, Bp, D)
        self.Aps, self.Bps = _c2d(Ap, Bp, self.dt)
        npz = Ap.shape[0]
        self.npz = npz
        cs = CueingSettings() if cueing is None else cueing
        thr = cs.thresholds
        # the input's smoothing: 6 channels of y'' = w^2 (u - y) - 2 zeta w y' (the washout's form, at the
        # MPC's own mpc.input_smoothing_hz), exact at dt
        w_in, z_in = 2.0 * math.pi * s.input_smoothing_hz, math.sqrt(0.5)
        Ac = np.zeros((12, 12))
        Bc = np.zeros((12, 6))
        Ac[:6, 6:] = np.eye(6)
        Ac[6:, :6] = -w_in * w_in * np.eye(6)
        Ac[6:, 6:] = -2.0 * z_in * w_in * np.eye(6)
        Bc[6:] = w_in * w_in * np.eye(6)
        self._Ain, self._Bin = _c2d(Ac, Bc, self.dt)
        self._zin = np.zeros(12)
        self._last_in = np.zeros(6)   # the last sample's (clipped) input: the smoothing's two-sample mean
        # move blocking: the full input sequence U (3N) = T M (3 n_moves)
        nm = len(s.blocks)
        T = np.zeros((nd * N, nd * nm))
        k = 0
        for j, b in enumerate(s.blocks):
            for _ in range(int(b)):
                T[nd * k:nd * k + nd, nd * j:nd * j + nd] = np.eye(nd)
                k += 1
        self._T = T
        nu = nd * N
        # pose and rate at the end of step k (k = 1..N) from z0 = (x~, v) and U
        Px = np.zeros((N, nd, 2 * nd))
        Gx = np.zeros((N, nd, nu))
        Pv = np.zeros((N, nd, 2 * nd))
        Gv = np.zeros((N, nd, nu))
        for k in range(1, N + 1):
            Px[k - 1, :, :nd] = np.eye(nd)
            Px[k - 1, :, nd:] = k * D * np.eye(nd)
            Pv[k - 1, :, nd:] = np.eye(nd)
            for j in range(k):
                Gx[k - 1, :, nd * j:nd * j + nd] = (k - j - 0.5) * D * D * np.eye(nd)
                Gv[k - 1, :, nd * j:nd * j + nd] = D * np.eye(nd)
        # the cue y_k of step k (k = 0..N-1) from the state at its start and u_k
        Sx = np.concatenate([np.eye(nd, 2 * nd)[None], Px[:-1]], 0)
        Sv = np.concatenate([np.eye(2 * nd)[nd:][None], Pv[:-1]], 0)
        SGx = np.concatenate([np.zeros((1, nd, nu)), Gx[:-1]], 0)
        SGv = np.concatenate([np.zeros((1, nd, nu)), Gv[:-1]], 0)
        Ey_z = np.einsum("ij,kjl->kil", Cx, Sx) + np.einsum("ij,kjl->kil", Cv, Sv)
        Ey_u = np.einsum("ij,kjl->kil", Cx, SGx) + np.einsum("ij,kjl->kil", Cv, SGv)
        for k in range(N):
            Ey_u[k, :, nd * k:nd * k + nd] += Ca
        # perceived error after step k (k = 1..N): xi_k = Apd xi_{k-1} + Bpd e_{k-1}, pi_k = Cp xi_k + Dp e_k
        # (Dp = 0: both models are strictly proper), so pi_k = Cp (Apd^k xi_0 + sum_j Apd^(k-1-j) Bpd e_j)
        Pi_xi = np.zeros((N, 6, npz))
        Pi_e = np.zeros((N, 6, 6 * N))
        powers = [np.eye(npz)]
        for _ in range(N):
            powers.append(Apd @ powers[-1])
        for k in range(1, N + 1):
            Pi_xi[k - 1] = Cp @ powers[k]
            for j in range(k):
                Pi_e[k - 1, :, 6 * j:6 * j + 6] = Cp @ powers[k - 1 - j] @ Bpd
        assert np.allclose(Dp, 0.0)
        Wbig = np.kron(np.eye(N), np.diag(1.0 / thr))
        PE = Wbig @ Pi_e.reshape(6 * N, 6 * N)
        self._L_m = PE @ Ey_u.reshape(6 * N, nu) @ T      # weighted perceived error = L_m M + L_z z0 + ...
        self._L_z = PE @ Ey_z.reshape(6 * N, 2 * nd)
        # re-linearisation: what changes with the pose is the static part's Jacobian (gravity's tilt)
        self._relin = bool(s.relinearise and plant.static_cues is not None)
        self._Cx = Cx.copy()       # the affine map's y0 and C_x in use (re-linearised each sample)
        self._y0 = self.y0.copy()
        if self._relin:
            self._Lm0, self._Lz0, self._Cx0 = self._L_m.copy(), self._L_z.copy(), Cx.copy()
            self._ys0, self._Js0 = _static_jacobian(plant.static_cues, self.xn)
            # the entries of C_x the static part moves (the others are zero at every pose: the rates
            # at rest, the translations), each with what one unit of it adds to L_z and L_m: the rows
            # of cue i over the horizon (every 6th of the stack) times coordinate j's rows of Sx, S G_x T
            rng = np.random.default_rng(0)
            moved = np.zeros((6, nd), bool)
            for _ in range(16):
                moved |= np.abs(_static_jacobian(plant.static_cues, self.xn + rng.uniform(-0.5, 0.5, nd))[1]
                                - self._Js0) > 1e-12
            self._moved = np.nonzero(moved)
            SGxT = np.einsum("kjl,lm->kjm", SGx, T)
            pairs = list(zip(*self._moved, strict=True))
            self._Bz = np.array([(PE[:, i::6] @ Sx[:, j, :]).ravel() for i, j in pairs])     # flat: one GEMV
            self._Bm = np.array([(PE[:, i::6] @ SGxT[:, j, :]).ravel() for i, j in pairs])
            self._Hm0 = self._Lm0.T @ self._Lm0
        self._L_xi = Wbig @ Pi_xi.reshape(6 * N, npz)
        self._L_w = PE                                      # times (y0 - Y_aircraft), stacked
        self.region = plant.region
        self.box_lo, self.box_hi = self.region.box_lo, self.region.box_hi
        half = 0.5 * (self.box_hi - self.box_lo)
        Preg = self.region.P
        nP = Preg.shape[0]
        self._nP = nP
        wx = np.tile(plant.weights_of(s.weight_excursion) / half, N)
        wv = np.tile(plant.weights_of(s.weight_rate), N)
        wu = np.tile(plant.weights_of(s.weight_effort), N)
        GX, GV = Gx.reshape(nd * N, nu) @ T, Gv.reshape(nd * N, nu) @ T
        self._PX, self._PV = Px.reshape(nd * N, 2 * nd), Pv.reshape(nd * N, 2 * nd)
        self._GX, self._GV = GX, GV
        self._wx2, self._wv2 = wx**2, wv**2
        Tu = (wu[:, None] * T)
        # jerk, over the jerk limit: between the moves (centre to centre) and from the acceleration
        # applied last to the first move over one output sample (its linear term in _update)
        self.amax = np.asarray(plant.guard.acceleration_max if plant.guard is not None
                               else np.full(nd, 5.0), float)
        self.jmax = np.asarray(plant.guard.jerk_max if plant.guard is not None else np.full(nd, 50.0), float)
        Dj = np.zeros((nd * nm, nd * nm))
        bl = np.asarray(s.blocks, float) * D
        for b in range(nm - 1):
            gap = 0.5 * (bl[b] + bl[b + 1])
            for j in range(nd):
                Dj[nd * b + j, nd * b + j] = -1.0 / (gap * self.jmax[j])
                Dj[nd * b + j, nd * (b + 1) + j] = 1.0 / (gap * self.jmax[j])
        self._wj0 = 1.0 / (self.dt * self.jmax)     # first move: (u_0 - a_prev) / (dt j_max)
        H_j = s.weight_jerk * (Dj[:nd * (nm - 1)].T @ Dj[:nd * (nm - 1)])
        H_j[:nd, :nd] += s.weight_jerk * np.diag(self._wj0 ** 2)
        H_m = (self._L_m.T @ self._L_m + GX.T @ (self._wx2[:, None] * GX) + GV.T @ (self._wv2[:, None] * GV)
               + Tu.T @ Tu + H_j)
        n = nd * nm + _NS
        self.nm, self.n = nm, n
        H = np.zeros((n, n))
        H[:nd * nm, :nd * nm] = H_m
        # the limits' slacks: an exact (linear) and a quadratic penalty; the false rotation's: quadratic
        H[nd * nm:, nd * nm:] = np.diag([s.weight_slack] * 3 + [s.weight_false_rotation] * 2)
        self._H = 2.0 * H
        self._H0 = self._H.copy()
        self._g = np.zeros(n)
        self._g[nd * nm:nd * nm + 3] = s.weight_slack_linear
        # soft constraints lo <= a M <= hi, each as two rows a M - s_g <= hi and a M + s_g >= lo with
        # the slack s_g >= 0 of its group: pose box (3N rows, scaled by the half-widths), leg speeds
        # (3 Kc, by speed_max), leg forces (3 Kc, by half the force range), false roll and pitch
        # rates (2N, by the threshold)
        self.Kc = Kc = s.constrained_steps
        self.ml = ml = plant.legs
        self._vmax = plant.vmax
        self._flo, self._fhi = plant.force_range if plant.force_range is not None else (-math.inf, math.inf)
        self._has_speed = bool(np.isfinite(self._vmax))
        self._has_force = plant.force_map is not None
        self._fmid = 0.5 * (self._fhi + self._flo) if self._has_force else 0.0
        self._fhalf = 0.5 * (self._fhi - self._flo) if self._has_force else 1.0
        self._r_speed, self._r_force, self._r_tilt = nP * N, nP * N + ml * Kc, nP * N + 2 * ml * Kc
        # the pose at the next output sample (dt) too, as a hard constraint (always feasible: the first
        # move is free and the pose is inside now): the grid points alone let a parabola that turns
        # back between them overshoot the box; a slack would need a penalty above a multiplier that
        # grows as 1/dt^2
        # leg strokes linearised through J over the horizon (machines whose region leaves them out)
        self._has_stroke = plant.stroke is not None
        ms = ml if self._has_stroke else 0
        self._ms = ms
        self._r_stroke = self._r_tilt + 2 * N
        self._r_next = self._r_stroke + ms * N
        S = self._r_next + nP + ms
        self.S = S
        group = np.empty(S, int)
        group[:self._r_speed], group[self._r_speed:self._r_force] = _S_BOX, _S_SPEED
        group[self._r_force:self._r_tilt] = _S_FORCE
        group[self._r_tilt:self._r_stroke:2], group[self._r_tilt + 1:self._r_stroke:2] = _S_ROLL, _S_PITCH
        group[self._r_stroke:] = _S_BOX
        Am = np.zeros((S, nd * nm))
        for k in range(N):
            Am[nP * k:nP * (k + 1)] = Preg @ GX[nd * k:nd * k + nd]
        Am[self._r_next:self._r_next + nP] = self.dt**2 / 6.0 * Preg @ T[:nd]   # constant jerk from a_prev
        if self._has_stroke:
            self._qc = 0.5 * (plant.stroke[0] + plant.stroke[1])
            self._qh = 0.5 * (plant.stroke[1] - plant.stroke[0])
        self.tilt_thr = math.radians(s.tilt_rate_deg)
        # false rotation: the platform's roll and pitch rates as the pilot gets them (rows of C_v for
        # p and q) minus the aircraft's, within the tilt-rate threshold
        self._Cw = Cv[3:5]
        for k in range(N):
            for c in range(2):
                Am[self._r_tilt + 2 * k + c] = (self._Cw[c] @ GV[nd * k:nd * k + nd]) / self.tilt_thr
        # the jerk between the moves, hard: |u_{b+1} - u_b| <= j_max (centre to centre), so the plan
        # brakes at the pose box as the jerk-limited machine can (always feasible: equal moves pass)
        nj = nd * (nm - 1)
        self._A = np.zeros((2 * S + nj, n))
        self._A[:S, :nd * nm] = Am
        self._A[S:2 * S, :nd * nm] = Am
        self._A[np.arange(S), nd * nm + group] = -1.0
        self._A[S + np.arange(S), nd * nm + group] = 1.0
        self._A[2 * S:, :nd * nm] = Dj[:nj]
        big = 1e30
        # DAQP: the first n entries of the bounds are simple bounds on the variables
        self._bu = np.full(n + 2 * S + nj, big)
        self._bl = np.full(n + 2 * S + nj, -big)
        self._bu[n + 2 * S:], self._bl[n + 2 * S:] = 1.0, -1.0
        self._bl[nd * nm:n] = 0.0                     # slacks >= 0
        self._bu[:nd * nm] = np.tile(self.amax, nm)   # every move inside the acceleration box
        self._bl[:nd * nm] = -np.tile(self.amax, nm)
        self._hi = self._bu[n:n + S]                 # views: a M - s <= hi
        self._lo = self._bl[n + S:n + 2 * S]         #        a M + s >= lo
        self._sense = np.zeros(n + 2 * S + nj, dtype=np.int32)
        self._lam: np.ndarray | None = None
        self.solve_times: deque[float] = deque(maxlen=SOLVE_TIMES_KEPT)   # bounded: a live run is long
        self.failures = 0
        self.clipped = 0     # samples whose input was beyond INPUT_FORCE_MAX or INPUT_RATE_MAX
        self.held_inputs = 0   # samples with a non-finite input: the last finite one held
        self._in_max = np.r_[np.full(3, INPUT_FORCE_MAX), np.full(3, INPUT_RATE_MAX)]
        self.statuses: dict[str, int] = {}
        self.future: np.ndarray | None = None
        self.out = np.zeros(3 * nd)
        self.reset()

    def reset(self, f: np.ndarray | None = None, omega: np.ndarray | None = None) -> None:
        """Neutral and at rest; the previous plan forgotten; the perception settled for the aircraft
        holding ``f, omega`` (aircraft axes) with the platform at neutral, as the washout's filters
        settle for the input they start on (nothing perceived yet when they are not given)."""
        self.x = self.xn.copy()
        self.v = np.zeros(self.nd)
        self.a = np.zeros(self.nd)
        self.xi = np.zeros(self.npz)
        self._zin[:] = 0.0
        self._zin[:6] = np.r_[self.y0[:3], 0.0, 0.0, 0.0]   # level flight held, until told otherwise
        if f is not None and omega is not None:
            if np.all(np.isfinite(f)) and np.all(np.isfinite(omega)):
                self._zin[:6] = np.r_[np.asarray(f, float), np.asarray(omega, float)]
            e = self.y0 - np.r_[np.asarray(f, float), np.asarray(omega, float)]
            if np.all(np.isfinite(e)):
                # the steady state of xi' = A xi + B e for the held error (the discrete map's fixed point)
                self.xi = np.linalg.solve(np.eye(self.npz) - self.Aps, self.Bps @ e)
        self._last_in[:] = self._zin[:6]
        self._ring[:] = 0.0
        self._sxy[:], self._syy[:] = 0.0, 0.0
        self._seen = 0     # samples in the ring
        self.plan = np.zeros(self.nd * self.N)   # the last solved full-step accelerations
        self.plan_age = 0.0
        self.out[:self.nd], self.out[self.nd:] = self.x, 0.0

    def hold_input(self, f: np.ndarray, omega: np.ndarray) -> None:
        """Start the input's smoothing at ``f, omega`` (aircraft axes), as if held for long; the
        perception is left as it is."""
        self._zin[:] = 0.0
        self._zin[:6] = np.r_[np.asarray(f, float), np.asarray(omega, float)]
        self._last_in[:] = self._zin[:6]

    def _smoothed(self, z: np.ndarray, last: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The input smoothing's state ``z`` (12,) one sample on under the input ``u`` (6,, clipped) after
        ``last``: the mean of the two (washout._mean_with_last: no gain at the Nyquist frequency; an
        input alternating on every sample made the first move, and so the jerk, alternate with it),
        then the second-order Butterworth, exact at ``dt``."""
        return self._Ain @ z + self._Bin @ (0.5 * (u + last))

    def _update(self, f_air: np.ndarray, w_air: np.ndarray) -> None:
        """The QP's linear term, rows and bounds for the current state and prediction."""
        s, N, nm, Kc, S, nd, ml = self.settings, self.N, self.nm, self.Kc, self.S, self.nd, self.ml
        z0 = np.r_[self.x - self.xn, self.v]
        if self._relin:
            self._relinearise(z0[:nd])
        if s.prediction == "oracle" and self.future is not None:
            Yair = np.asarray(self.future[:N], float).reshape(-1)
        elif s.prediction in ("decay", "adaptive"):
            # the latest cue relaxing to level flight's: e^(-t_k / tau), or each channel's own fitted
            # persistence rho^(t_k / L)
            shrink = self._decay[:, None] if s.prediction == "decay" else self.persistence() ** self._expo
            Yair = (self._level + shrink * (np.r_[f_air, w_air] - self._level)).reshape(-1)
        else:
            Yair = np.tile(np.r_[f_air, w_air], N)
        c = self._L_z @ z0 + self._L_xi @ self.xi + self._L_w @ (np.tile(self._y0, N) - Yair)
        cx = self._PX @ z0
        cv = self._PV @ z0
        g = self._g
        g[:nd * nm] = 2.0 * (self._L_m.T @ c + self._GX.T @ (self._wx2 * cx) + self._GV.T @ (self._wv2 * cv))
        g[:nd] -= 2.0 * s.weight_jerk * self._wj0 ** 2 * self.a
        # the first move within a sample's jerk of the acceleration applied last (and in the box)
        step = self.jmax * self.dt
        self._bu[:nd] = np.minimum(self.amax, self.a + step)
        self._bl[:nd] = np.maximum(-self.amax, self.a - step)
        hi, lo, A = self._hi, self._lo, self._A
        reg = self.region
        pc = (cx.reshape(N, nd) @ reg.P.T).reshape(-1)
        hi[:self._r_speed] = np.tile(reg.hi, N) - pc
        lo[:self._r_speed] = np.tile(reg.lo, N) - pc
        nxt = reg.P @ (z0[:nd] + self.dt * z0[nd:] + self.dt**2 / 3.0 * self.a)
        hi[self._r_next:self._r_next + self._nP] = reg.hi - nxt
        lo[self._r_next:self._r_next + self._nP] = reg.lo - nxt
        if self._has_stroke:
            Jq = self.plant.speed_jacobian(self.x)
            q0 = self.plant.lengths(self.x)
            xt = z0[:nd]
            for k in range(N):
                r = self._r_stroke + ml * k
                row = (Jq @ self._GX[nd * k:nd * k + nd]) / self._qh
                A[r:r + ml, :nd * nm] = A[S + r:S + r + ml, :nd * nm] = row
                c = (q0 + Jq @ (cx[nd * k:nd * k + nd] - xt) - self._qc) / self._qh
                hi[r:r + ml], lo[r:r + ml] = 1.0 - c, -1.0 - c
            r = self._r_next + self._nP
            A[r:r + ml, :nd * nm] = A[S + r:S + r + ml, :nd * nm] = (
                self.dt**2 / 6.0 * Jq @ self._T[:nd]) / self._qh
            c = (q0 + Jq @ (self.dt * z0[nd:] + self.dt**2 / 3.0 * self.a) - self._qc) / self._qh
            hi[r:r + ml], lo[r:r + ml] = 1.0 - c, -1.0 - c
        # leg speeds and forces, linearised at the current state (the machine's kernel for rph3)
        if self._has_speed:
            J = self.plant.speed_jacobian(self.x)
            for k in range(Kc):
                r = self._r_speed + ml * k
                row = (J @ self._GV[nd * k:nd * k + nd]) / self._vmax
                A[r:r + ml, :nd * nm] = A[S + r:S + r + ml, :nd * nm] = row
                jv = J @ cv[nd * k:nd * k + nd] / self._vmax
                hi[r:r + ml], lo[r:r + ml] = 1.0 - jv, -1.0 - jv
        if self._has_force:
            f0, Af = self.plant.force_map(self.x, self.v)
            d = (f0 - self._fmid) / self._fhalf
            for k in range(Kc):
                r = self._r_force + ml * k
                row = (Af @ self._T[nd * k:nd * k + nd]) / self._fhalf
                A[r:r + ml, :nd * nm] = A[S + r:S + r + ml, :nd * nm] = row
                hi[r:r + ml], lo[r:r + ml] = 1.0 - d, -1.0 - d
        r = self._r_tilt
        wp = (self._Cw @ cv.reshape(N, nd).T).T - Yair.reshape(N, 6)[:, 3:5]   # (N, 2) false rate, held moves
        hi[r:r + 2 * N] = 1.0 - wp.reshape(-1) / self.tilt_thr
        lo[r:r + 2 * N] = -1.0 - wp.reshape(-1) / self.tilt_thr

    def persistence(self) -> np.ndarray:
        """The adaptive prediction's AR(1) coefficient ``rho`` per channel (f_x, f_y, f_z, p, q, r) at
        the lag ``L`` (module docstring), in ``[0, 1]``; 1 (held) for a channel with no history yet."""
        syy = self._syy
        rho = np.ones(6)
        seen = syy > 0.0
        rho[seen] = np.clip(self._sxy[seen] / syy[seen], 0.0, 1.0)
        return rho

    def _fit_persistence(self, dt: float) -> None:
        """One sample of the AR(1) fit: the smoothed input's deviation from level flight against the
        one ``L`` earlier, into the forgetting sums."""
        d = self._zin[:6] - self._level
        k = self._seen % self._lag_n
        if self._seen >= self._lag_n:
            old = self._ring[k]
            lam = math.exp(-dt / self.settings.prediction_window)
            self._sxy *= lam
            self._sxy += d * old
            self._syy *= lam
            self._syy += old * old
        self._ring[k] = d
        self._seen += 1

    def _relinearise(self, xt: np.ndarray) -> None:
        """The cue map ``y = y_0 + C_x x~ + C_v v + C_a u`` taken again at the current pose ``x_c``: its
        static part (the specific force of gravity in the tilted cockpit, at rest) and that part's
        Jacobian at ``x_c`` in place of those at neutral, ``y_0' = y_s(x_c) - C_x' x~_c``,
        ``C_x' = C_x + J_s(x_c) - J_s(x_n)`` (the rate and acceleration terms stay those at neutral);
        ``L_z``, ``L_m`` and the Hessian follow (they are linear, and quadratic, in ``C_x``). A
        sustained tilt of 30 deg loses ``g (1 - cos 30) = 1.3 m/s^2`` of ``f_z`` that the map at
        neutral does not see at all (its ``d f_z / d phi`` is zero there)."""
        ys, Js = _static_jacobian(self.plant.static_cues, self.x)
        dC = Js - self._Js0
        self._Cx = self._Cx0 + dC
        self._y0 = self.y0 + (ys - self._ys0) - self._Cx @ xt
        c = dC[self._moved]
        self._L_z = self._Lz0 + (c @ self._Bz).reshape(self._Lz0.shape)
        self._L_m = self._Lm0 + (c @ self._Bm).reshape(self._Lm0.shape)
        k = self.nd * self.nm
        self._H[:k, :k] = self._H0[:k, :k] + 2.0 * (self._L_m.T @ self._L_m - self._Hm0)

    def _solve(self, f_air: np.ndarray, w_air: np.ndarray) -> np.ndarray:
        import daqp

        self._update(f_air, w_air)
        t0 = time.perf_counter()
        kw = {} if self._lam is None else {"dual_start": self._lam}
        x, _, flag, info = daqp.solve(self._H, self._g, self._A, self._bu, self._bl, self._sense,
                                      iter_limit=int(self.settings.max_iter), **kw)
        self.solve_times.append(time.perf_counter() - t0)
        name = _DAQP_EXIT.get(int(flag), f"exit {int(flag)}")
        self.statuses[name] = self.statuses.get(name, 0) + 1
        mv = np.asarray(x)[:self.nd * self.nm]
        if flag in (1, 2) and np.all(np.isfinite(mv)):
            self._lam = np.asarray(info["lam"], float).copy()
            self.plan = self._T @ mv
            self.plan_age = 0.0
            return self.plan[:self.nd]
        self._lam = None
        return self._fallback()

    def _fallback(self) -> np.ndarray:
        """The last plan shifted in time; past its end, a critically damped return to neutral."""
        self.failures += 1
        k = int(self.plan_age / self.settings.step)
        if k < self.N:
            return self.plan[self.nd * k:self.nd * k + self.nd]
        w = 2.0 * math.pi * 0.5
        return -w * w * (self.x - self.xn) - 2.0 * w * self.v

    def step(self, f: np.ndarray, omega: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance one output sample: plan from the current state and inputs (aircraft axes), apply
        the first acceleration over ``dt``; returns ``(x, dx, ddx)`` views of one buffer."""
        f = np.asarray(f, float)
        omega = np.asarray(omega, float)
        if f.shape != (3,) or omega.shape != (3,) or not dt > 0:
            raise MPCError(f"step needs f and omega of shape (3,) and dt > 0, got {f.shape}, {omega.shape}, "
                           f"{dt!r}")
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(omega))):
            # the last finite input held (the smoothing not advanced) and planned for as usual: the
            # previous plan applied open loop instead left the region by 1.2 half-widths after 0.1 s
            # of NaN in a noisy flight
            self.held_inputs += 1
        else:
            # the input smoothed as the washout smooths its own, at mpc.input_smoothing_hz (10 Hz: the
            # washout's 5 Hz cost the plan its lag; at 20 Hz white noise of 30 m/s^2 held the plan 2 %
            # outside its region, docs/mpc.md); the plan's jerk cost and the first move's jerk bound
            # keep what is left above a motion base's bandwidth from becoming buzz
            raw = np.r_[f, omega]
            u_in = np.clip(raw, -self._in_max, self._in_max)
            if not np.array_equal(u_in, raw):
                self.clipped += 1
            self._zin = self._smoothed(self._zin, self._last_in, u_in)
            self._last_in = u_in
        f, omega = self._zin[:3], self._zin[3:6]
        if self.settings.prediction == "adaptive":
            self._fit_persistence(dt)
        u = self._solve(f, omega)
        u = np.clip(u, np.maximum(-self.amax, self.a - self.jmax * dt),
                    np.minimum(self.amax, self.a + self.jmax * dt))
        _, Cv, Ca = self._C
        e = self._y0 + self._Cx @ (self.x - self.xn) + Cv @ self.v + Ca @ u - np.r_[f, omega]
        if np.all(np.isfinite(e)):
            self.xi = self.Aps @ self.xi + self.Bps @ e
        # constant jerk over the sample from the acceleration applied last to u: the output is a
        # twice continuously differentiable motion inside the [motion] limits
        self.x = self.x + self.v * dt + (2.0 * self.a + u) * dt * dt / 6.0
        self.v = self.v + 0.5 * (self.a + u) * dt
        self.a = u.copy()
        self.plan_age += dt
        nd = self.nd
        self.out[:nd], self.out[nd:2 * nd], self.out[2 * nd:] = self.x, self.v, u
        return self.out[:nd], self.out[nd:2 * nd], self.out[2 * nd:]


def mpc_cue_flight(params: Parameters, flight, settings: MPCSettings | None = None, tail_s: float = 8.0,
                   cueing=None, platform_gain=None) -> tuple:
    """A whole flight through :class:`MPCCueing` (the ``oracle`` is shown the flight ahead at the
    model steps), then ``tail_s`` of level flight to wash out (the input eased to level over 1 s),
    the last ``end.fade_s`` of it a quintic fade to exactly neutral and rest (as the classical
    washout ends); then the guard (:mod:`motionbase.guard`), which keeps every pose, leg-speed and
    leg-force limit with its 2 % margin and passes every sample it can through untouched. Returns
    a :class:`~motionbase.cueing.washout.CueResult` (``command`` the MPC's output before the
    guard, ``radius`` zero: no limiter) and the MPC object (solve times, failures)."""
    from ..guard import guard_motion
    from .washout import CueingSettings, CueResult, _smoothstep

    settings = MPCSettings() if settings is None else settings
    cs = CueingSettings() if cueing is None else cueing
    dt = float(np.median(np.diff(flight.t)))
    n_tail = int(round(max(tail_s, cs.end_fade_s + 1.0) / dt))
    t = np.concatenate([flight.t, flight.t[-1] + dt * np.arange(1, n_tail + 1)])
    level = np.array([0.0, 0.0, -params.gravity])
    ease = _smoothstep(t[flight.t.size:], flight.t[-1], flight.t[-1] + 1.0)[0][:, None]
    F = np.concatenate([flight.f, level + ease * (flight.f[-1] - level)])
    W = np.concatenate([flight.omega, ease * flight.omega[-1]])
    mpc = MPCCueing(params, settings, dt, cs)
    mpc.hold_input(F[0], W[0])   # the flight's first input, as the washout starts (nothing perceived yet)
    if settings.prediction == "oracle":   # the flight ahead as the MPC's own input smoothing gives it
        Z = np.empty((t.size, 6))
        z, last = mpc._zin.copy(), mpc._last_in.copy()
        for k in range(t.size):
            u_k = np.clip(np.r_[F[k], W[k]], -mpc._in_max, mpc._in_max)
            z, last = mpc._smoothed(z, last, u_k), u_k
            Z[k] = z[:6]
        FS, WS = Z[:, :3], Z[:, 3:]
    nd = mpc.nd
    X, DX, DDX = np.empty((t.size, nd)), np.empty((t.size, nd)), np.zeros((t.size, nd))
    X[0], DX[0] = mpc.x, mpc.v
    stride = max(1, int(round(settings.step / dt)))
    ahead = np.arange(settings.steps) * stride
    for n in range(1, t.size):
        if settings.prediction == "oracle":
            k = np.minimum(n - 1 + ahead, t.size - 1)
            mpc.future = np.concatenate([FS[k], WS[k]], 1)
        x, dx, ddx = mpc.step(F[n - 1], W[n - 1], float(t[n] - t[n - 1]))
        X[n], DX[n], DDX[n] = x, dx, ddx
    # sample n: the pose, rate and acceleration at t[n] (constant jerk between the samples)
    command = np.concatenate([X, DX, DDX], 1)
    xn = mpc.xn
    w, dw, ddw = _smoothstep(t, t[-1] - cs.end_fade_s, t[-1])
    x = X - xn
    X = xn + w[:, None] * x
    DX, DDX = dw[:, None] * x + w[:, None] * DX, ddw[:, None] * x + 2.0 * dw[:, None] * DX + w[:, None] * DDX
    codes = None
    if platform_gain is not None:   # the [gain.platform] table (motionbase.cueing.gains), before the guard
        from .gains import scale_platform

        X, DX, DDX = scale_platform(platform_gain, xn, X, DX, DDX)
    if mpc.machine is not None:   # the machine's guard, as live
        X, DX, DDX, codes = guard_motion(mpc.machine, t, X, DX, DDX)
    res = CueResult(t, X, DX, DDX, command, np.zeros(t.size), flight.t.size, F, W, codes)
    return res, mpc
