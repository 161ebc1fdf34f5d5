"""Classical washout for heave, roll and pitch (Reid & Nahon), compiled, streaming or offline.

Channels (aircraft inputs turned into platform axes first: ``f_P = (fx, -fy, -fz)``,
``omega_P = (p, -q, -r)``, see :mod:`motionbase.cueing.cockpit`):

0. **Input smoothing**: every channel through the mean of its last two samples
   (``(1 + z^-1) / 2``: no gain at the sampling's Nyquist frequency, :func:`_mean_with_last`)
   and a second-order Butterworth low-pass (``input.smoothing_hz``). Not part of the
   classical scheme: it makes every output pose, rate and acceleration a function of the
   filter state, so the accelerations are continuous and exactly the derivatives of the
   rates, and an input alternating on every sample does not make the output's acceleration
   zig-zag with it.
1. **Heave** (Reid & Nahon 1985, translational channel): the deviation of the specific
   force from 1 g level is scaled by ``specific_force.gain`` and soft-limited to
   ``specific_force.limit``; turned to the inertial frame with the simulator attitude,
   ``a_z = (R f_s)_z - g``; then the third-order high-pass
   ``s^3 / ((s^2 + 2 zeta w s + w^2)(s + w_b))`` (``heave.*``) so that a sustained
   step returns to neutral; integrated twice.
2. **Roll and pitch onsets** (rotational channel): rates scaled by ``rate.gain`` and
   soft-limited to ``rate.limit``, turned to Euler rates of ``R = Rx(phi) Ry(psi)``
   (``dphi = w_x cos psi + w_z sin psi``, ``dpsi = w_y``; yaw has no degree of freedom),
   second-order high-pass ``s^2/(s^2 + 2 zeta w s + w^2)`` (``rotation.*``), integrated.
3. **Tilt coordination**: ``f_x, f_y`` times ``tilt.gain`` through the second-order
   low-pass (``tilt.omega``, ``tilt.zeta``), turning with the demand now (:func:`_turning`: the
   low-pass delays a tilt's build-up, never its return); the tilt that renders them with gravity,
   ``phi_t = asin(F_y/g)``, ``psi_t = -asin(F_x/g)`` (``F`` soft-limited to
   ``g sin(tilt.max_deg)``, or to the machine's tilt budget when smaller: :func:`tilt_budget`),
   approached at a rate smoothly limited to ``tilt.rate_limit_deg``, ``r tanh(k (beta_t - beta)/r)``
   (``k`` ``tilt.tracking``), its angular acceleration and jerk smoothly limited to half the machine's
   ``[motion]`` limits (:func:`_tilt_jerk`, :func:`tilt_motion`). At steady state the head then feels
   exactly the sustained ``f_x, f_y`` (unit gain by default).
4. The sum about the neutral pose goes through the workspace limiter
   (:mod:`motionbase.cueing.limiter`); a held tilt within the budget, below its knee, is never bent.

Soft limits are the identity up to 70 % of the limit and ``C^2`` saturations beyond.
The ODE is integrated by classical RK4 with the input held over each step (substeps
so that ``w dt <= 0.5`` for the fastest filter).

Defaults and their sources (:class:`CueingSettings`): the structure and the
specific-force thresholds follow Reid & Nahon (1985), *Flight simulation motion-base
drive algorithms, part 1*, UTIAS Report 296; the filter constants are within the
ranges tuned there and in Reid & Nahon (1986), part 2, UTIAS Report 307, for a small
synergistic base, scaled to this machine's +-0.2 m of heave; the 3 deg/s tilt-rate
limit is the rotation threshold used for tilt coordination by Reid & Nahon and
Groen & Bles (2004), *How to use body tilt for the simulation of linear self motion*,
J. Vestibular Research 14.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path

import numba as nb
import numpy as np

from ..jit import JIT as _JIT
from ..params import Parameters, _show
from .limiter import WorkspaceLimiter, _limit, build_limiter, limit_poses

__all__ = ["CueingSettings", "CueingError", "MotionCueing", "CueResult", "cue_flight", "load_settings",
           "SETTINGS_KEYS", "POSE_NAMES"]

#: the pose coordinates this washout cues (heave, roll, pitch): a machine whose ``dof_names`` are these
#: takes it (:func:`motionbase.cueing.classical.washout_for`)
POSE_NAMES = ("h", "phi", "psi")


#: the shaper's share of the [motion] boxes after this washout (and its limiter): the washout's onsets rounded
#: off inside 95 % of them (at 100 Hz the braking with the driving cueing asked 2.9 times the pitch jerk box)
FINAL_SHARE = 0.95


class CueingError(ValueError):
    """Cueing settings or inputs are unusable (the message names the key)."""


@dataclass(frozen=True)
class CueingSettings:
    """Every constant of the washout, by TOML key (``section.key``). Units: Hz, rad/s, m/s^2, deg."""

    input_smoothing_hz: float = 5.0
    specific_force_gain: float = 0.5
    specific_force_limit: float = 9.81
    rate_gain: float = 0.5
    rate_limit: float = 0.5
    heave_omega: float = 4.0
    heave_zeta: float = 1.0
    heave_omega_b: float = 1.0
    translation_omega: float = 2.5
    translation_zeta: float = 1.0
    translation_omega_b: float = 0.5
    rotation_omega: float = 1.0
    rotation_zeta: float = 1.0
    tilt_gain: float = 1.0
    tilt_omega: float = 5.0
    tilt_zeta: float = 1.0
    tilt_rate_limit_deg: float = 3.0
    tilt_max_deg: float = 25.0
    tilt_tracking: float = 3.0
    limits_margin: float = 0.05
    limits_knee: float = 0.7
    end_washout_s: float = 20.0
    end_fade_s: float = 3.0
    perception_threshold_p_deg: float = 3.0
    perception_threshold_q_deg: float = 3.6
    perception_threshold_r_deg: float = 2.6
    perception_threshold_fx: float = 0.17
    perception_threshold_fy: float = 0.17
    perception_threshold_fz: float = 0.28
    limiter_degree: int = field(default=8)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise CueingError(f"{_key(f.name)}: expected a finite number, got {v!r}")
        positive = [f.name for f in fields(self) if f.name not in ("limits_margin", "limits_knee")]
        for name in positive:
            if not getattr(self, name) > 0:
                raise CueingError(f"{_key(name)}: must be > 0, got {getattr(self, name):g}")
        if not 0 < self.limits_margin < 1:
            raise CueingError(f"limits.margin: must be between 0 and 1, got {self.limits_margin:g}")
        if not 0 < self.limits_knee < 1 - self.limits_margin:
            raise CueingError(f"limits.knee: must be between 0 and 1 - limits.margin, "
                              f"got {self.limits_knee:g}")
        if not self.tilt_max_deg < 90:
            raise CueingError(f"tilt.max_deg: must be < 90, got {self.tilt_max_deg:g}")
        if int(self.limiter_degree) != self.limiter_degree or not 2 <= self.limiter_degree <= 12:
            raise CueingError(f"limiter.degree: must be an integer from 2 to 12, got {self.limiter_degree}")

    @property
    def thresholds(self) -> np.ndarray:
        """Perception thresholds (6,): fx, fy, fz (m/s^2), p, q, r (rad/s)."""
        return np.array([self.perception_threshold_fx, self.perception_threshold_fy,
                         self.perception_threshold_fz, math.radians(self.perception_threshold_p_deg),
                         math.radians(self.perception_threshold_q_deg),
                         math.radians(self.perception_threshold_r_deg)])

    def to_dict(self) -> dict:
        out: dict = {}
        for f in fields(self):
            section, _, key = _key(f.name).partition(".")
            out.setdefault(section, {})[key] = getattr(self, f.name)
        return out


_SECTIONS = ("input", "specific_force", "rate", "heave", "translation", "rotation", "tilt", "limits", "end",
             "perception", "limiter")


def _key(name: str) -> str:
    for s in sorted(_SECTIONS, key=len, reverse=True):
        if name.startswith(s + "_"):
            return f"{s}.{name[len(s) + 1:]}"
    return name


#: TOML keys of the settings.
SETTINGS_KEYS = tuple(_key(f.name) for f in fields(CueingSettings))


def load_settings(path: str | Path | None) -> CueingSettings:
    """Settings from a TOML file (``[heave] omega = 3.0`` ...); missing keys keep the defaults."""
    if path is None:
        return CueingSettings()
    from ..tables import read_toml

    try:
        data = read_toml(path, "cueing file")
    except ValueError as exc:  # missing, unreadable or not TOML; the message names the file
        raise CueingError(str(exc)) from None
    changes = {}
    for section, table in data.items():
        if section in ("mpc", "source", "gain"):  # the optimal cueing's (motionbase.cueing.mpc), the live
            continue   # sources' corrections (motionbase.live.corrections), the axis gains (.gains)
        if not isinstance(table, dict):
            raise CueingError(f"{path}: {section}: expected a [section] of keys")
        for key, value in table.items():
            name = f"{section}_{key}"
            if f"{section}.{key}" not in SETTINGS_KEYS:
                raise CueingError(f"{path}: {section}.{key}: unknown key")
            changes[name] = value
    try:
        return CueingSettings(**changes)
    except CueingError as exc:
        raise CueingError(f"{path}: {exc}") from None


# ---------------------------------------------------------------------------
# compiled washout
# ---------------------------------------------------------------------------
# the state vector
_S_SM = 0     # input smoothing, 6 channels x (y, dy): fx, fy, fz, p, q, r in platform axes
_S_HH = 12    # heave high-pass (3, controllable canonical form)
_S_ZH = 15    # heave about neutral
_S_VH = 16    # its rate
_S_HR = 17    # roll and pitch onset high-pass, 2 x 2
_S_AR = 21    # onset angles, roll and pitch (2)
_S_LT = 23    # tilt low-pass of f_x, f_y: (F_x, dF_x, F_y, dF_y)
_S_BT = 27    # tilt angles, roll and pitch (2)
_S_VB = 29    # their rates (2)
_S_AB = 31    # their accelerations (2)
NSTATE = 33

# the settings vector
_C_WS, _C_ZS = 0, 1                       # input smoothing: omega, zeta
_C_FG, _C_FL, _C_RG, _C_RL = 2, 3, 4, 5   # specific force gain, limit; rate gain, limit
_C_WH, _C_ZH, _C_BH = 6, 7, 8             # heave high-pass: omega, zeta, omega_b
_C_WR, _C_ZR = 9, 10                      # rotation high-pass: omega, zeta
_C_TG, _C_TW, _C_TZ = 11, 12, 13          # tilt: gain, low-pass omega, zeta
_C_TR, _C_TM, _C_TK = 14, 15, 16          # tilt: rate limit (rad/s), max (rad), tracking gain
_C_G, _C_KNEE, _C_FAST = 17, 18, 19       # gravity, knee of the soft limits, fastest mode (RK4 substeps)
_C_TMP, _C_TA, _C_TJ = 20, 21, 22         # tilt: pitch max (rad; _C_TM the roll's), largest accel., jerk
_CPSIZE = 23
_TILT_AXES = (1, 2)                       # the pose coordinates the tilt moves: roll, pitch


def _pack(s: CueingSettings, g: float, tilt_max: tuple[float, float] | None = None,
          tilt_motion: tuple[float, float] | None = None) -> np.ndarray:
    """The settings vector; ``tilt_max``: the largest roll and pitch (rad) the machine gives a held tilt
    (:func:`tilt_budget`; ``tilt.max_deg`` when smaller or ``None``); ``tilt_motion``: the tilt's largest
    angular acceleration and jerk (:func:`tilt_motion`; ``None``: :data:`TILT_MOTION`)."""
    cp = np.empty(_CPSIZE)
    cp[_C_WS], cp[_C_ZS] = 2.0 * math.pi * s.input_smoothing_hz, math.sqrt(0.5)
    cp[_C_FG], cp[_C_FL] = s.specific_force_gain, s.specific_force_limit
    cp[_C_RG], cp[_C_RL] = s.rate_gain, s.rate_limit
    cp[_C_WH], cp[_C_ZH], cp[_C_BH] = s.heave_omega, s.heave_zeta, s.heave_omega_b
    cp[_C_WR], cp[_C_ZR] = s.rotation_omega, s.rotation_zeta
    cp[_C_TG], cp[_C_TW], cp[_C_TZ] = s.tilt_gain, s.tilt_omega, s.tilt_zeta
    cp[_C_TR], cp[_C_TM] = math.radians(s.tilt_rate_limit_deg), math.radians(s.tilt_max_deg)
    cp[_C_TK] = s.tilt_tracking
    cp[_C_TMP] = cp[_C_TM]
    if tilt_max is not None:
        cp[_C_TM], cp[_C_TMP] = min(cp[_C_TM], tilt_max[0]), min(cp[_C_TM], tilt_max[1])
    cp[_C_TA], cp[_C_TJ] = TILT_MOTION if tilt_motion is None else tilt_motion
    cp[_C_G] = g
    cp[_C_KNEE] = 0.7  # knee of the soft limits
    # the fastest mode sets the RK4 substeps
    cp[_C_FAST] = max(cp[_C_WS], s.heave_omega * (1 + s.heave_zeta), s.heave_omega_b, s.rotation_omega * 2,
                      s.tilt_omega * 2, _TILT_LOOPS ** 2 * s.tilt_tracking)
    cp.flags.writeable = False
    return cp


@nb.njit(**_JIT)
def _soft(v, L, k):
    """Soft limit ``|out| < L``, identity for ``|v| <= k L``; returns value, first, second derivative."""
    a = abs(v)
    if a <= k * L:
        return v, 1.0, 0.0
    w = L - k * L
    t = math.tanh((a - k * L) / w)
    d = 1.0 - t * t
    sg = 1.0 if v >= 0 else -1.0
    return sg * (k * L + w * t), d, -sg * 2.0 * t * d / w


#: the tilt's largest angular acceleration (rad/s^2) and jerk (rad/s^3) when the machine gives none: half
#: the rooms' default ``[motion]`` limits (:func:`tilt_motion`)
TILT_MOTION = (2.0, 20.0)
_TURN = 0.1         # the width of _turning's rounded corners, as a share of the low-passed demand
_TILT_LOOPS = 4.0   # each of the tilt's inner loops (rate, acceleration) this much faster than the outer


def tilt_motion(machine, axes) -> tuple[float, float]:
    """The tilt's largest angular acceleration and jerk on ``machine``: half its ``[motion]`` limits on
    the pose coordinates ``axes`` (the tilt's roll and pitch), the smaller of the two; the onsets and
    the rest of the motion keep the other half, so the guard need not track a tilt's turn."""
    acc, jerk = machine.acceleration_max, machine.jerk_max
    if acc is None or jerk is None:
        return TILT_MOTION
    return 0.5 * float(min(acc[j] for j in axes)), 0.5 * float(min(jerk[j] for j in axes))


@nb.njit(**_JIT)
def _relu(x, d):
    """``max(x, 0)`` with its corner rounded over ``|x| < d`` (a parabola: ``C^1``), and its slope."""
    if x <= -d:
        return 0.0, 0.0
    if x >= d:
        return x, 1.0
    return (x + d) * (x + d) / (4.0 * d), (x + d) / (2.0 * d)


@nb.njit(**_JIT)
def _turning(a, da, b, db, d):
    """What the tilt renders of a demand: the low-passed demand ``a`` while the demand now, ``b``, is as
    large or larger (a rise), ``b`` where it is smaller (a fall), nothing where it has turned to the other
    sign: ``a sigma(b / a)``, ``sigma`` the ramp from 0 at ``b = 0`` to 1 at ``b = a`` and on to at most
    ``1 + d``, its corners rounded over ``d`` (exact at ``b = a``: a held demand is rendered whole; 0 for
    ``a = 0``: the washout starts settled). With its rate from ``da``, ``db``. The low-pass's lag then
    delays a tilt's build-up but never its return: after a reversal the tilt turns back at once instead
    of leaning on into the old demand, the false cue that made a lane change feel worse than none."""
    if a == 0.0:
        return 0.0, 0.0
    z = b / a
    r0, s0 = _relu(z, d)
    r1, s1 = _relu(z - 1.0 - d, d)
    sg, dsg = r0 - r1, s0 - s1
    return a * sg, da * sg + dsg * (db - z * da)


@nb.njit(**_JIT)
def _tilt_jerk(r, k, A, J, target, beta, v, a):
    """The jerk of a tilt ``beta`` (rate ``v``, acceleration ``a``) towards ``target``: three nested smooth
    saturations, the rate asked ``r tanh(k e / r)`` (``e`` the tilt still to go: at most the tilt-rate
    limit ``r``), the acceleration asked to reach it (at most ``A``) and the jerk to reach that (at most
    ``J``), each loop ``_TILT_LOOPS`` times faster than the one outside it (critically damped where none
    saturates). Rate, acceleration and jerk are then functions of the state, bounded by ``r``, ``A`` and
    ``J`` up to the inner loops' small overshoot, also where the target jumps."""
    vc = r * math.tanh(k * (target - beta) / r)
    ac = A * math.tanh(_TILT_LOOPS * k * (vc - v) / A)
    return J * math.tanh(_TILT_LOOPS * _TILT_LOOPS * k * (ac - a) / J)


@nb.njit(**_JIT)
def _channels(cp, s):
    """Intermediate signals from the state: Euler-rate inputs, heave input and tilt targets
    with the first derivatives needed for the accelerations."""
    g, k = cp[_C_G], cp[_C_KNEE]
    # commanded attitude (about neutral; the neutral offset is added by the caller)
    phi = s[_S_AR] + s[_S_BT]
    psi = s[_S_AR + 1] + s[_S_BT + 1]
    # rotational inputs, scaled and soft-limited; their rates from the smoothing states
    wx, dwx1, _ = _soft(s[_S_SM + 6], cp[_C_RL], k)
    wy, dwy1, _ = _soft(s[_S_SM + 8], cp[_C_RL], k)
    wz, dwz1, _ = _soft(s[_S_SM + 10], cp[_C_RL], k)
    wx, wy, wz = cp[_C_RG] * wx, cp[_C_RG] * wy, cp[_C_RG] * wz
    G = cp[_C_RG]
    dwx, dwy, dwz = G * dwx1 * s[_S_SM + 7], G * dwy1 * s[_S_SM + 9], G * dwz1 * s[_S_SM + 11]
    e_phi = wx * math.cos(psi) + wz * math.sin(psi)
    e_psi = wy
    # heave input: scaled deviation from 1 g level, to the inertial frame with R = Rx(phi) Ry(psi)
    fx, _, _ = _soft(s[_S_SM], cp[_C_FL], k)
    fy, _, _ = _soft(s[_S_SM + 2], cp[_C_FL], k)
    fz, _, _ = _soft(s[_S_SM + 4] - g, cp[_C_FL], k)
    fx, fy, fz = cp[_C_FG] * fx, cp[_C_FG] * fy, cp[_C_FG] * fz + g
    cf, sf, cpsi, spsi = math.cos(phi), math.sin(phi), math.cos(psi), math.sin(psi)
    a_z = -cf * spsi * fx + sf * fy + cf * cpsi * fz - g
    # tilt targets from the low-passed f_x, f_y turning with the demand now (_turning)
    G = cp[_C_TG]
    ax, _ = _turning(s[_S_LT], s[_S_LT + 1], G * s[_S_SM], G * s[_S_SM + 1], _TURN)
    ay, _ = _turning(s[_S_LT + 2], s[_S_LT + 3], G * s[_S_SM + 2], G * s[_S_SM + 3], _TURN)
    Fy, _, _ = _soft(ay, g * math.sin(cp[_C_TM]), k)
    Fx, _, _ = _soft(ax, g * math.sin(cp[_C_TMP]), k)
    phi_t = math.asin(Fy / g)
    psi_t = -math.asin(Fx / g)
    return e_phi, e_psi, dwx, dwy, dwz, wx, wz, psi, a_z, phi_t, psi_t


@nb.njit(**_JIT)
def _rhs(cp, s, u, ds):
    """``ds/dt`` for raw platform-axis input ``u`` (6,): smoothing, heave, rotation, tilt."""
    wp, zp = cp[_C_WS], cp[_C_ZS]
    for c in range(6):
        y, dy = s[_S_SM + 2 * c], s[_S_SM + 2 * c + 1]
        ds[_S_SM + 2 * c] = dy
        ds[_S_SM + 2 * c + 1] = wp * wp * (u[c] - y) - 2.0 * zp * wp * dy
    e_phi, e_psi, _, _, _, _, _, _, a_z, phi_t, psi_t = _channels(cp, s)
    # heave: s^3 / ((s^2 + 2 z w s + w^2)(s + wb)), controllable canonical form
    w, z, wb = cp[_C_WH], cp[_C_ZH], cp[_C_BH]
    a1, a0 = 2.0 * z * w, w * w
    c2, c1, c0 = a1 + wb, a0 + a1 * wb, a0 * wb
    ds[_S_HH], ds[_S_HH + 1] = s[_S_HH + 1], s[_S_HH + 2]
    ds[_S_HH + 2] = -c0 * s[_S_HH] - c1 * s[_S_HH + 1] - c2 * s[_S_HH + 2] + a_z
    y_h = a_z - (c0 * s[_S_HH] + c1 * s[_S_HH + 1] + c2 * s[_S_HH + 2])
    ds[_S_ZH], ds[_S_VH] = s[_S_VH], y_h
    # roll and pitch onsets: s^2 / (s^2 + 2 z w s + w^2) on the Euler rates
    w, z = cp[_C_WR], cp[_C_ZR]
    b1, b0 = 2.0 * z * w, w * w
    ds[_S_HR], ds[_S_HR + 1] = s[_S_HR + 1], -b0 * s[_S_HR] - b1 * s[_S_HR + 1] + e_phi
    ds[_S_HR + 2], ds[_S_HR + 3] = s[_S_HR + 3], -b0 * s[_S_HR + 2] - b1 * s[_S_HR + 3] + e_psi
    ds[_S_AR] = e_phi - (b0 * s[_S_HR] + b1 * s[_S_HR + 1])
    ds[_S_AR + 1] = e_psi - (b0 * s[_S_HR + 2] + b1 * s[_S_HR + 3])
    # tilt coordination: low-pass of the platform-axis f_x, f_y, then rate-limited tilt
    w, z = cp[_C_TW], cp[_C_TZ]
    for j in range(2):   # platform f_x (channel 0) and f_y (channel 1)
        o = _S_LT + 2 * j
        ds[o], ds[o + 1] = s[o + 1], w * w * (cp[_C_TG] * s[_S_SM + 2 * j] - s[o]) - 2.0 * z * w * s[o + 1]
    # the tilt: at most at the tilt-rate limit, its acceleration and jerk bounded (_tilt_jerk)
    for j in range(2):
        ds[_S_BT + j], ds[_S_VB + j] = s[_S_VB + j], s[_S_AB + j]
        ds[_S_AB + j] = _tilt_jerk(cp[_C_TR], cp[_C_TK], cp[_C_TA], cp[_C_TJ], phi_t if j == 0 else psi_t,
                                   s[_S_BT + j], s[_S_VB + j], s[_S_AB + j])


@nb.njit(**_JIT)
def _command(cp, xn, s, out):
    """Commanded ``x, dx, ddx`` (9,) about the neutral pose ``xn``, from the state only."""
    e_phi, e_psi, dwx, dwy, dwz, wx, wz, psi, a_z, _, _ = _channels(cp, s)
    w, z, wb = cp[_C_WH], cp[_C_ZH], cp[_C_BH]
    a1, a0 = 2.0 * z * w, w * w
    c2, c1, c0 = a1 + wb, a0 + a1 * wb, a0 * wb
    y_h = a_z - (c0 * s[_S_HH] + c1 * s[_S_HH + 1] + c2 * s[_S_HH + 2])
    w, z = cp[_C_WR], cp[_C_ZR]
    b1, b0 = 2.0 * z * w, w * w
    y_phi = e_phi - (b0 * s[_S_HR] + b1 * s[_S_HR + 1])
    y_psi = e_psi - (b0 * s[_S_HR + 2] + b1 * s[_S_HR + 3])
    dphi_tc, dpsi_tc = s[_S_VB], s[_S_VB + 1]
    dpsi = y_psi + dpsi_tc
    # derivatives of the high-pass outputs: y' = e' - (b0 z2 + b1 z2'), z2' = -b0 z1 - b1 z2 + e
    de_phi = (dwx * math.cos(psi) - wx * math.sin(psi) * dpsi + dwz * math.sin(psi)
              + wz * math.cos(psi) * dpsi)
    de_psi = dwy
    dy_phi = de_phi - (b0 * s[_S_HR + 1] + b1 * (-b0 * s[_S_HR] - b1 * s[_S_HR + 1] + e_phi))
    dy_psi = de_psi - (b0 * s[_S_HR + 3] + b1 * (-b0 * s[_S_HR + 2] - b1 * s[_S_HR + 3] + e_psi))
    ddphi_tc, ddpsi_tc = s[_S_AB], s[_S_AB + 1]
    out[0] = xn[0] + s[_S_ZH]
    out[1], out[2] = xn[1] + s[_S_AR] + s[_S_BT], xn[2] + s[_S_AR + 1] + s[_S_BT + 1]
    out[3], out[4], out[5] = s[_S_VH], y_phi + dphi_tc, dpsi
    out[6], out[7], out[8] = y_h, dy_phi + ddphi_tc, dy_psi + ddpsi_tc


@nb.njit(**_JIT)
def _advance(cp, s, u, dt, work):
    """RK4 over ``dt`` with the input held; substeps keep ``w dt <= 0.5`` for the fastest mode."""
    nsub = max(1, int(math.ceil(dt * cp[_C_FAST] / 0.5)))
    h = dt / nsub
    k1, k2, k3, k4, st = work[0], work[1], work[2], work[3], work[4]
    n = s.shape[0]
    for _ in range(nsub):
        _rhs(cp, s, u, k1)
        for i in range(n):
            st[i] = s[i] + 0.5 * h * k1[i]
        _rhs(cp, st, u, k2)
        for i in range(n):
            st[i] = s[i] + 0.5 * h * k2[i]
        _rhs(cp, st, u, k3)
        for i in range(n):
            st[i] = s[i] + h * k3[i]
        _rhs(cp, st, u, k4)
        for i in range(n):
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@nb.njit(**_JIT)
def _to_platform(f, w, u):
    u[0], u[1], u[2] = f[0], -f[1], -f[2]
    u[3], u[4], u[5] = w[0], -w[1], -w[2]


@nb.njit(**_JIT)
def _mean_with_last(u, last):
    """The input's first smoothing stage, in place: ``u`` (6,) becomes its mean with ``last``, the
    sample before, which becomes ``u``: ``(1 + z^-1) / 2``, zero gain at the sampling's Nyquist
    frequency (half the sample rate) and ``cos(w dt / 2)`` below it, half a sample of delay. An input
    alternating from one sample to the next (a simulator's frame-to-frame jitter, or garbage) leaves
    the second-order smoothing alone with the jerk of a rate-driven angle proportional to the input
    itself, so the output's acceleration zig-zagged on every sample (the rotational channels'
    ``d^3 x / dt^3`` has the input in it); after the mean it is gone."""
    for c in range(6):
        raw = u[c]
        u[c] = 0.5 * (raw + last[c])
        last[c] = raw


@nb.njit(**_JIT)
def _init(cp, s, u):
    """Steady state for a constant input ``u``: smoothing at ``u``, high-pass filters settled (no
    output), tilt low-pass and tilt at zero (the platform starts at neutral and at rest)."""
    for i in range(NSTATE):
        s[i] = 0.0
    for c in range(6):
        s[_S_SM + 2 * c] = u[c]
    e_phi, e_psi, _, _, _, _, _, _, a_z, _, _ = _channels(cp, s)
    w, wb = cp[_C_WH], cp[_C_BH]
    s[_S_HH] = a_z / (w * w * wb)
    b0 = cp[_C_WR] * cp[_C_WR]
    s[_S_HR] = e_phi / b0
    s[_S_HR + 2] = e_psi / b0


@nb.njit(**_JIT)
def _step(cp, xn, lp, powers, s, last, f, w, dt, u, work, cmd, out):
    """One streaming step: advance the state over ``dt`` under input ``(f, w)`` (aircraft axes; its mean
    with the sample before, ``last``), then the limited pose and rates at the new time into ``out`` (9,)."""
    _to_platform(f, w, u)
    _mean_with_last(u, last)
    _advance(cp, s, u, dt, work)
    _command(cp, xn, s, cmd)
    return _limit(lp, powers, cmd[0:3], cmd[3:6], cmd[6:9], out)


@nb.njit(**_JIT)
def _run(cp, xn, lp, powers, s, last, T, F, W, OUT, CMD, NRM):
    """Offline: sample ``n`` is the output at ``T[n]``; the mean of the inputs of samples ``n`` and
    ``n - 1`` (``last`` before the first) is held to ``T[n+1]``."""
    u = np.empty(6)
    work = np.empty((5, s.shape[0]))
    cmd = np.empty(9)
    out = np.empty(9)
    for n in range(T.shape[0]):
        _command(cp, xn, s, cmd)
        NRM[n] = _limit(lp, powers, cmd[0:3], cmd[3:6], cmd[6:9], out)
        OUT[n, :] = out
        CMD[n, :] = cmd
        if n + 1 < T.shape[0]:
            _to_platform(F[n], W[n], u)
            _mean_with_last(u, last)
            _advance(cp, s, u, T[n + 1] - T[n], work)


# ---------------------------------------------------------------------------
# Python API
# ---------------------------------------------------------------------------
def _workspace_limiter(params: Parameters, settings: CueingSettings) -> WorkspaceLimiter:
    from ..workspace import build_workspace

    return build_limiter(build_workspace(params), margin=settings.limits_margin, knee=settings.limits_knee,
                         degree=int(settings.limiter_degree))


def tilt_budget(limiter: WorkspaceLimiter) -> tuple[float, float]:
    """The largest held roll and pitch (rad) on the machine of ``limiter``: its knee of the fitted reach
    along each axis alone (the smaller of the two ends). The limiter bends the whole pose about neutral,
    so a held tilt kept below its knee is never bent, nor moved by the heave beside it, and never winds
    up beyond what it can render."""
    x0 = limiter.lp[0:3]
    out = []
    for j in _TILT_AXES:
        n = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[j] += sign * 0.1
            n.append(float(limit_poses(limiter, x, np.zeros(3), np.zeros(3))[3][0]))
        out.append(limiter.lp[6] * 0.1 / max(n))
    return out[0], out[1]


def _pack_for(params: Parameters, settings: CueingSettings, limiter: WorkspaceLimiter) -> np.ndarray:
    """:func:`_pack` with the tilt's budget on ``limiter`` and its motion limits on the machine."""
    from ..machines import machine_for

    return _pack(settings, params.gravity, tilt_budget(limiter), tilt_motion(machine_for(params), _TILT_AXES))


def check_step(f, omega, dt) -> None:
    """A streaming step's inputs: ``f`` and ``omega`` float arrays of shape (3,), ``dt > 0``, else
    :class:`CueingError`."""
    try:
        ok = f.shape == (3,) and omega.shape == (3,) and dt > 0
    except AttributeError:
        ok = False
    if not ok:
        raise CueingError(f"step needs f and omega as float arrays of shape (3,) and dt > 0, got "
                          f"{np.shape(f)}, {np.shape(omega)}, {_show(dt)}")


class MotionCueing:
    """Streaming motion cueing for a live loop (60-1000 Hz): ``step(f, omega, dt)`` -> pose, rates.

    ``f`` (3,) the specific force at the pilot's head and ``omega`` (3,) the body rates, in
    aircraft body axes (m/s^2, rad/s), as float64 arrays; ``dt`` the time since the last
    call. Returns ``(x, dx, ddx)``, views of one buffer that the next call overwrites. The
    limiter is fitted once at construction (about 0.5 s); nothing is allocated per step.
    """

    #: the share of the [motion] boxes of the shaper a live loop puts after it (as :func:`cue_flight`)
    final_share = FINAL_SHARE

    def __init__(self, params: Parameters | None = None, settings: CueingSettings | None = None,
                 limiter: WorkspaceLimiter | None = None) -> None:
        self.params = Parameters() if params is None else params
        self.settings = CueingSettings() if settings is None else settings
        self.limiter = limiter if limiter is not None else _workspace_limiter(self.params, self.settings)
        self._cp = _pack_for(self.params, self.settings, self.limiter)
        self._xn = np.array(self.params.neutral_pose, dtype=np.float64)
        self._state = np.zeros(NSTATE)
        self._u = np.zeros(6)
        self._last = np.zeros(6)   # the last sample's input, platform axes (the two-sample mean)
        self._work = np.empty((5, NSTATE))
        self._cmd = np.empty(9)
        self._out = np.empty(9)
        self.x, self.dx, self.ddx = self._out[0:3], self._out[3:6], self._out[6:9]
        self.radius = 0.0  # normalised radius of the last command (> knee: the limiter acted)
        self.reset()

    def reset(self, f: np.ndarray | None = None, omega: np.ndarray | None = None) -> None:
        """Start at neutral and at rest, settled for a constant input (default: level flight)."""
        f = np.array([0.0, 0.0, -self.params.gravity]) if f is None else np.asarray(f, float)
        omega = np.zeros(3) if omega is None else np.asarray(omega, float)
        _to_platform(f, omega, self._u)
        _init(self._cp, self._state, self._u)
        self._last[:] = self._u
        _command(self._cp, self._xn, self._state, self._cmd)
        self.radius = _limit(self.limiter.lp, self.limiter.powers, self._cmd[0:3], self._cmd[3:6],
                             self._cmd[6:9], self._out)

    def step(self, f: np.ndarray, omega: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        check_step(f, omega, dt)
        self.radius = _step(self._cp, self._xn, self.limiter.lp, self.limiter.powers, self._state, self._last,
                            f, omega, float(dt), self._u, self._work, self._cmd, self._out)
        return self.x, self.dx, self.ddx


@dataclass(frozen=True)
class CueResult:
    """Offline cueing of a flight: platform motion ``x, dx, ddx`` (N, 3) at times ``t`` (N,);
    ``command`` (N, 9) before the limiter, ``radius`` (N,) its normalised radius (the limiter
    acts above the knee); ``tail_from`` the first sample after the flight (wash-out tail);
    ``f_in``, ``omega_in`` (N, 3) the input held at each sample (level flight in the tail);
    ``guarded`` (N,) what :mod:`motionbase.guard` did per sample (0 passed, 1 tracked, 2 limited,
    3 braked, 4 override) when the parameters give leg speed or force limits, else ``None``;
    ``asked`` (N, 3 n) the motion the cueing asked of the guard (pose, rate, acceleration: after its
    workspace limiter and the platform gains), where the cueing hands the guard one."""

    t: np.ndarray
    x: np.ndarray
    dx: np.ndarray
    ddx: np.ndarray
    command: np.ndarray
    radius: np.ndarray
    tail_from: int
    f_in: np.ndarray
    omega_in: np.ndarray
    guarded: np.ndarray | None = None
    asked: np.ndarray | None = None


def _smoothstep(t: np.ndarray, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``w`` going 1 -> 0 on ``[t0, t1]`` as a quintic (zero rate and acceleration at both ends)."""
    T = t1 - t0
    z = np.clip((t - t0) / T, 0.0, 1.0)
    w = 1.0 - (10 * z**3 - 15 * z**4 + 6 * z**5)
    inside = (t > t0) & (t < t1)
    dw = np.where(inside, -(30 * z**2 - 60 * z**3 + 30 * z**4) / T, 0.0)
    ddw = np.where(inside, -(60 * z - 180 * z**2 + 120 * z**3) / T**2, 0.0)
    return w, dw, ddw


def flight_with_tail(flight, settings: CueingSettings, g: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The flight's time grid continued by the wash-out tail (``end.washout_s + end.fade_s`` at its
    median step ``dt``) and the input held at each sample: the flight's, then easing from its last
    sample to level flight over 1 s (no onset at the end); returns ``t, F, W, dt``."""
    dt = float(np.median(np.diff(flight.t)))
    n_tail = int(math.ceil((settings.end_washout_s + settings.end_fade_s) / dt)) + 1
    t = np.concatenate([flight.t, flight.t[-1] + dt * np.arange(1, n_tail + 1)])
    level_f = np.array([0.0, 0.0, -g])
    ease = _smoothstep(t[flight.t.size:], flight.t[-1], flight.t[-1] + 1.0)[0][:, None]
    F = np.concatenate([flight.f, level_f + ease * (flight.f[-1] - level_f)])
    W = np.concatenate([flight.omega, ease * flight.omega[-1]])
    return t, F, W, dt


def fade_to_neutral(t: np.ndarray, OUT: np.ndarray, xn: np.ndarray, n0: int, dt: float,
                    settings: CueingSettings) -> tuple[slice, np.ndarray, np.ndarray, np.ndarray]:
    """Cut the tail of a cued motion ``OUT`` (N, 3 n: pose, rates, accelerations) once washed out
    (within 1e-6 of neutral and rest), keeping ``end.fade_s``, over which a quintic fade brings it
    exactly to neutral and rest; returns the samples kept and the faded ``X, DX, DDX``."""
    n = xn.size
    n_tail = t.size - n0
    dev = np.abs(OUT[n0:, :n] - xn).max(axis=1) + np.abs(OUT[n0:, n:]).max(axis=1)
    settled = np.flatnonzero(dev < 1e-6)
    n_fade = int(math.ceil(settings.end_fade_s / dt))
    end_wash = n0 + (int(settled[0]) if settled.size else n_tail - n_fade - 1)
    last = min(t.size - 1, end_wash + n_fade)
    keep = slice(0, last + 1)
    t, OUT = t[keep], OUT[keep]
    w, dw, ddw = _smoothstep(t, t[end_wash], t[last])
    x, dx, ddx = OUT[:, :n] - xn, OUT[:, n:2 * n], OUT[:, 2 * n:]
    X = xn + w[:, None] * x
    DX = dw[:, None] * x + w[:, None] * dx
    DDX = ddw[:, None] * x + 2.0 * dw[:, None] * dx + w[:, None] * ddx
    return keep, X, DX, DDX


def cue_flight(params: Parameters, flight, settings: CueingSettings | None = None,
               limiter: WorkspaceLimiter | None = None, guard: bool = True,
               platform_gain: np.ndarray | None = None) -> CueResult:
    """The platform motion for a whole flight (:class:`~motionbase.cueing.flight.Flight`).

    Starts settled for the first sample's input at neutral and at rest; after the last
    sample the input eases to level flight within 1 s and stays there until the platform
    has washed out (or ``end.washout_s``), then a quintic fade over ``end.fade_s`` brings
    it exactly to neutral and rest. Compiled; the tail's samples use the flight's median
    time step. The motion then goes through the guard (:mod:`motionbase.guard`), which keeps every
    pose, ``[motion]`` acceleration and jerk, leg speed and leg force limit (those the parameters
    give) with a 2 % margin and passes every sample it can through untouched. ``guard=False``
    gives the washout's own motion (``guarded`` is ``None``), e.g. to compare it with the streaming
    :class:`MotionCueing`, which is the washout alone too (``live`` puts the guard after it): not a
    motion to send to a machine.
    """
    settings = CueingSettings() if settings is None else settings
    limiter = limiter if limiter is not None else _workspace_limiter(params, settings)
    cp = _pack_for(params, settings, limiter)
    xn = np.array(params.neutral_pose, dtype=np.float64)
    t, F, W, dt = flight_with_tail(flight, settings, params.gravity)
    s = np.zeros(NSTATE)
    u = np.empty(6)
    _to_platform(np.ascontiguousarray(F[0]), np.ascontiguousarray(W[0]), u)
    _init(cp, s, u)
    OUT, CMD, NRM = np.empty((t.size, 9)), np.empty((t.size, 9)), np.empty(t.size)
    _run(cp, xn, limiter.lp, limiter.powers, s, u.copy(), np.ascontiguousarray(t), np.ascontiguousarray(F),
         np.ascontiguousarray(W), OUT, CMD, NRM)
    n0 = flight.t.size
    keep, X, DX, DDX = fade_to_neutral(t, OUT, xn, n0, dt, settings)
    t, CMD, NRM, F, W = t[keep], CMD[keep], NRM[keep], F[keep], W[keep]
    # the washout knows the pose limits only (through the limiter): the guard keeps the [motion]
    # acceleration and jerk limits (which always apply: their defaults when the file has none), the
    # leg speeds and forces when given, and passes the motion through untouched where it can
    codes = None
    if platform_gain is not None:   # the [gain.platform] table (motionbase.cueing.gains), before the guard
        from .gains import scale_platform

        X, DX, DDX = scale_platform(platform_gain, xn, X, DX, DDX)
    asked = np.concatenate([X, DX, DDX], 1)
    if guard:
        from ..guard import guard_motion
        from ..machines import machine_for
        from .shaper import shape_motion

        machine = machine_for(params)
        # the shaper (motionbase.cueing.shaper): the motion as the machine follows it, inside the
        # [motion] boxes; then the guard
        X, DX, DDX, _ = shape_motion(machine, t, X, DX, DDX, share=FINAL_SHARE)
        asked = np.concatenate([X, DX, DDX], 1)
        X, DX, DDX, codes = guard_motion(machine, t, X, DX, DDX)
    return CueResult(t, X, DX, DDX, CMD, NRM, n0, F, W, codes, asked)
