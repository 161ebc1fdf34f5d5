"""Classical washout for the six axes of the Stewart platform (Reid & Nahon), compiled, streaming or offline.

The scheme of :mod:`motionbase.cueing.washout` (the paper's machine) with the surge, sway and yaw
channels a six-axis machine has; the same settings (:class:`~motionbase.cueing.washout.CueingSettings`)
and the same platform axes (``f_P = (fx, -fy, -fz)``, ``omega_P = (p, -q, -r)``):

0. **Input smoothing**: every channel through the mean of its last two samples (no gain at the
   sampling's Nyquist frequency, :func:`~motionbase.cueing.washout._mean_with_last`) and the
   second-order Butterworth low-pass (``input.smoothing_hz``), so that every output is a function of
   the filter state.
1. **Translation** (surge, sway, heave): the specific force's deviation from 1 g level scaled by
   ``specific_force.gain`` and soft-limited to ``specific_force.limit``, turned to the inertial frame
   with the platform's attitude, ``a = R f_s - g Z0``; each axis through the third-order high-pass
   ``s^3 / ((s^2 + 2 zeta w s + w^2)(s + w_b))`` (``translation.*`` for surge and sway, ``heave.*``
   for heave); integrated twice.
2. **Rotation onsets** (roll, pitch, yaw): the rates scaled by ``rate.gain`` and soft-limited to
   ``rate.limit`` are the body rates ``omega_b`` the onset should render; the Euler rates that do so
   at the platform's attitude are ``e = B^-1 omega_b`` with ``omega_b = B(theta) dtheta`` for
   ``R = Rz(yaw) Rx(roll) Ry(pitch)``: ``e_roll = cb w0 + sb w2``, ``e_yaw = (-sb w0 + cb w2)/ca``,
   ``e_pitch = w1 - sa e_yaw`` (``a`` roll, ``b`` pitch). The second-order high-pass
   ``s^2/(s^2 + 2 zeta w s + w^2)`` (``rotation.*``) acts on ``de/dt`` (exact, from the smoothed
   rates' derivatives and the platform's own Euler rates), integrated twice: the same onset as the
   filter on ``e`` integrated once, with the angular accelerations as functions of the state.
3. **Tilt coordination** (roll and pitch): as the paper's machine's (the targets turning with the demand,
   the tilt's rate, acceleration and jerk bounded: :mod:`motionbase.cueing.washout`), the largest held
   tilt the machine's budget (:func:`tilt_budget`).
4. **The workspace limiter** (:mod:`motionbase.cueing.reach`): the held tilt pulled in on its own, then
   the rotation onsets along their ray from it, then the translations along theirs, each with a soft
   knee (``limits.knee``) and as far as its stopping point needs, inside every pose limit tightened by
   3.5 % (the guard's 2 % and 1.5 % of room), so the washout keeps itself inside the workspace and the
   tilt is never moved by the onsets beside it; the guard
   (:mod:`motionbase.guard`, on the machine's compiled kernel) stands after it, offline and live, and
   keeps every pose, leg-speed and leg-force limit and the ``[motion]`` limits.

Packed vectors name every offset (``_S_*`` the state, ``_C_*`` the settings).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..jit import JIT as _JIT
from .shaper import PRE_SHARE, MotionShaper, shape_motion
from .washout import (
    _TILT_LOOPS,
    _TURN,
    TILT_MOTION,
    CueingSettings,
    CueResult,
    _mean_with_last,
    _soft,
    _tilt_jerk,
    _to_platform,
    _turning,
    check_step,
    fade_to_neutral,
    flight_with_tail,
    tilt_motion,
)

#: the last shaper's share of the [motion] boxes (after the limiter): none, it only makes the motion one
#: constant-jerk segment a tick (the limiter's output keeps the pose inside the workspace, and a shaper
#: rounding it off there would carry the pose out: 16 cm beyond a heave limit on the elevator doublet)
FINAL_SHARE = None

__all__ = ["MotionCueing6", "cue_flight6", "NSTATE6", "POSE_NAMES"]

#: the pose coordinates this washout cues (surge, sway, heave, roll, pitch, yaw; the angles those of
#: ``R = Rz(yaw) Rx(roll) Ry(pitch)``): a machine whose ``dof_names`` are these takes it
#: (:func:`motionbase.cueing.classical.washout_for`)
POSE_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")

# the state vector
_S_SM = 0     # input smoothing, 6 channels x (y, dy): fx, fy, fz, p, q, r in platform axes
_S_HT = 12    # translational high-pass, 3 axes x 3 (controllable canonical form)
_S_PT = 21    # translation, position (3)
_S_VT = 24    # translation, velocity (3)
_S_HR = 27    # rotational onset high-pass on de/dt, 3 axes x 2
_S_AR = 33    # onset angle (3: roll, pitch, yaw)
_S_WR = 36    # onset Euler rate (3)
_S_LT = 39    # tilt low-pass of f_x, f_y: (F_x, dF_x, F_y, dF_y)
_S_BT = 43    # tilt angles roll, pitch (2)
_S_VB = 45    # their rates (2)
_S_AB = 47    # their accelerations (2)
NSTATE6 = 49

# the settings vector
_C_WS, _C_ZS = 0, 1                       # input smoothing: omega, zeta
_C_FG, _C_FL, _C_RG, _C_RL = 2, 3, 4, 5   # specific force gain, limit; rate gain, limit
_C_HP3 = 6                                # translational high-pass: (w, zeta, w_b) for x, y, z (9)
_C_WR, _C_ZR = 15, 16                     # rotation high-pass: omega, zeta
_C_TG, _C_TW, _C_TZ = 17, 18, 19          # tilt: gain, low-pass omega, zeta
_C_TR, _C_TM, _C_TK = 20, 21, 22          # tilt: rate limit (rad/s), max (rad), tracking gain
_C_G, _C_KNEE, _C_FAST = 23, 24, 25       # gravity, knee of the soft limits, fastest mode (RK4 substeps)
_C_TMP = 26                               # tilt: pitch max (rad; _C_TM the roll's)
_C_TA, _C_TJ = 27, 28                     # tilt: largest acceleration (rad/s^2) and jerk (rad/s^3)
_CPSIZE6 = 29
_TILT_AXES = (3, 4)                       # the pose coordinates the tilt moves: roll, pitch

# the intermediate signals (:func:`_signals`)
_G_A = 0      # translational inputs a = R f_s - g Z0 (3)
_G_DE = 3     # Euler-acceleration inputs de/dt of the onsets (3)
_G_DB = 6     # tilt rates, roll and pitch (2)
_G_DDB = 8    # their rates (2)
_G_TGT = 10   # tilt targets (2)
_G_JB = 12    # the tilts' jerks (2)
_NSIG = 14


def _pack6(s: CueingSettings, g: float, tilt_max: tuple[float, float] | None = None,
           tilt_motion: tuple[float, float] = TILT_MOTION) -> np.ndarray:
    """The settings vector; ``tilt_max``: the largest roll and pitch (rad) the machine gives a held tilt
    (:func:`tilt_budget`; ``tilt.max_deg`` when smaller or ``None``); ``tilt_motion``: the tilt's largest
    angular acceleration and jerk (:func:`tilt_motion`)."""
    cp = np.empty(_CPSIZE6)
    cp[_C_WS], cp[_C_ZS] = 2.0 * math.pi * s.input_smoothing_hz, math.sqrt(0.5)
    cp[_C_FG], cp[_C_FL], cp[_C_RG], cp[_C_RL] = (s.specific_force_gain, s.specific_force_limit, s.rate_gain,
                                                  s.rate_limit)
    xy = (s.translation_omega, s.translation_zeta, s.translation_omega_b)
    cp[_C_HP3:_C_HP3 + 9] = (*xy, *xy, s.heave_omega, s.heave_zeta, s.heave_omega_b)
    cp[_C_WR], cp[_C_ZR] = s.rotation_omega, s.rotation_zeta
    cp[_C_TG], cp[_C_TW], cp[_C_TZ] = s.tilt_gain, s.tilt_omega, s.tilt_zeta
    cp[_C_TR], cp[_C_TM], cp[_C_TK] = math.radians(s.tilt_rate_limit_deg), math.radians(s.tilt_max_deg), \
        s.tilt_tracking
    cp[_C_TMP] = cp[_C_TM]
    if tilt_max is not None:
        cp[_C_TM], cp[_C_TMP] = min(cp[_C_TM], tilt_max[0]), min(cp[_C_TM], tilt_max[1])
    cp[_C_TA], cp[_C_TJ] = tilt_motion
    cp[_C_G], cp[_C_KNEE] = g, 0.7
    cp[_C_FAST] = max(cp[_C_WS], s.heave_omega * (1 + s.heave_zeta), s.heave_omega_b,
                      s.translation_omega * (1 + s.translation_zeta), s.translation_omega_b,
                      s.rotation_omega * 2, s.tilt_omega * 2, _TILT_LOOPS ** 2 * s.tilt_tracking)
    cp.flags.writeable = False
    return cp


@nb.njit(**_JIT)
def _hp3(cp, s, j, e):
    """Output ``y`` of axis ``j``'s third-order high-pass for input ``e``, and its coefficients."""
    w, z, wb = cp[_C_HP3 + 3 * j], cp[_C_HP3 + 3 * j + 1], cp[_C_HP3 + 3 * j + 2]
    a1, a0 = 2.0 * z * w, w * w
    c2, c1, c0 = a1 + wb, a0 + a1 * wb, a0 * wb
    o = _S_HT + 3 * j
    return e - (c0 * s[o] + c1 * s[o + 1] + c2 * s[o + 2]), c0, c1, c2


@nb.njit(**_JIT)
def _signals(cp, s, sig):
    """The intermediate signals from the state into ``sig`` (``_G_*``): translational inputs, the
    onsets' Euler-acceleration inputs, tilt rates, their rates and the tilt targets."""
    g, k = cp[_C_G], cp[_C_KNEE]
    # the tilt: the targets from the low-passed f_x, f_y turning with the demand now (_turning), each
    # approached at most at the tilt-rate limit, its acceleration and jerk bounded (_tilt_jerk)
    G = cp[_C_TG]
    ax, _ = _turning(s[_S_LT], s[_S_LT + 1], G * s[_S_SM], G * s[_S_SM + 1], _TURN)
    ay, _ = _turning(s[_S_LT + 2], s[_S_LT + 3], G * s[_S_SM + 2], G * s[_S_SM + 3], _TURN)
    Fx, _, _ = _soft(ax, g * math.sin(cp[_C_TMP]), k)
    Fy, _, _ = _soft(ay, g * math.sin(cp[_C_TM]), k)
    phi_t, psi_t = math.asin(Fy / g), -math.asin(Fx / g)
    db_r, db_p = s[_S_VB], s[_S_VB + 1]
    ddb_r, ddb_p = s[_S_AB], s[_S_AB + 1]
    sig[_G_JB] = _tilt_jerk(cp[_C_TR], cp[_C_TK], cp[_C_TA], cp[_C_TJ], phi_t, s[_S_BT], db_r, ddb_r)
    sig[_G_JB + 1] = _tilt_jerk(cp[_C_TR], cp[_C_TK], cp[_C_TA], cp[_C_TJ], psi_t, s[_S_BT + 1], db_p, ddb_p)
    # the platform's attitude and Euler rates (onset + tilt)
    a = s[_S_AR] + s[_S_BT]
    b = s[_S_AR + 1] + s[_S_BT + 1]
    c = s[_S_AR + 2]
    da, db = s[_S_WR] + db_r, s[_S_WR + 1] + db_p   # B(roll, pitch) has no yaw: dyaw is not needed
    sa, ca, sb, cb, sc, cc = math.sin(a), math.cos(a), math.sin(b), math.cos(b), math.sin(c), math.cos(c)
    # rotational inputs: scaled, soft-limited body rates and their rates
    w0, d0, _ = _soft(s[_S_SM + 6], cp[_C_RL], k)
    w1, d1, _ = _soft(s[_S_SM + 8], cp[_C_RL], k)
    w2, d2, _ = _soft(s[_S_SM + 10], cp[_C_RL], k)
    G = cp[_C_RG]
    w0, w1, w2 = G * w0, G * w1, G * w2
    dw0, dw1, dw2 = G * d0 * s[_S_SM + 7], G * d1 * s[_S_SM + 9], G * d2 * s[_S_SM + 11]
    e_a = cb * w0 + sb * w2
    e_c = (-sb * w0 + cb * w2) / ca
    de_a = cb * dw0 + sb * dw2 + db * ca * e_c
    dm = -db * e_a + (-sb * dw0 + cb * dw2)
    de_c = (dm + sa * da * e_c) / ca
    de_b = dw1 - ca * da * e_c - sa * de_c
    # translational inputs: a = R f_s - g Z0, R = Rz(c) Rx(a) Ry(b)
    fx, _, _ = _soft(s[_S_SM], cp[_C_FL], k)
    fy, _, _ = _soft(s[_S_SM + 2], cp[_C_FL], k)
    fz, _, _ = _soft(s[_S_SM + 4] - g, cp[_C_FL], k)
    fx, fy, fz = cp[_C_FG] * fx, cp[_C_FG] * fy, cp[_C_FG] * fz + g
    sig[_G_A] = (cc * cb - sc * sa * sb) * fx - sc * ca * fy + (cc * sb + sc * sa * cb) * fz
    sig[_G_A + 1] = (sc * cb + cc * sa * sb) * fx + cc * ca * fy + (sc * sb - cc * sa * cb) * fz
    sig[_G_A + 2] = -ca * sb * fx + sa * fy + ca * cb * fz - g
    sig[_G_DE], sig[_G_DE + 1], sig[_G_DE + 2] = de_a, de_b, de_c
    sig[_G_DB], sig[_G_DB + 1], sig[_G_DDB], sig[_G_DDB + 1] = db_r, db_p, ddb_r, ddb_p
    sig[_G_TGT], sig[_G_TGT + 1] = phi_t, psi_t


@nb.njit(**_JIT)
def _rhs6(cp, s, u, ds, sig):
    """``ds/dt`` for the platform-axis input ``u`` (6,)."""
    wp, zp = cp[_C_WS], cp[_C_ZS]
    for ch in range(6):
        o = _S_SM + 2 * ch
        ds[o] = s[o + 1]
        ds[o + 1] = wp * wp * (u[ch] - s[o]) - 2.0 * zp * wp * s[o + 1]
    _signals(cp, s, sig)
    for j in range(3):
        y, c0, c1, c2 = _hp3(cp, s, j, sig[_G_A + j])
        o = _S_HT + 3 * j
        ds[o], ds[o + 1] = s[o + 1], s[o + 2]
        ds[o + 2] = -c0 * s[o] - c1 * s[o + 1] - c2 * s[o + 2] + sig[_G_A + j]
        ds[_S_PT + j], ds[_S_VT + j] = s[_S_VT + j], y
    w, z = cp[_C_WR], cp[_C_ZR]
    b1, b0 = 2.0 * z * w, w * w
    for j in range(3):
        o = _S_HR + 2 * j
        e = sig[_G_DE + j]
        ds[o], ds[o + 1] = s[o + 1], -b0 * s[o] - b1 * s[o + 1] + e
        ds[_S_AR + j] = s[_S_WR + j]
        ds[_S_WR + j] = e - (b0 * s[o] + b1 * s[o + 1])
    w, z = cp[_C_TW], cp[_C_TZ]
    for j in range(2):   # platform f_x (channel 0) and f_y (channel 1)
        o = _S_LT + 2 * j
        ds[o], ds[o + 1] = s[o + 1], w * w * (cp[_C_TG] * s[_S_SM + 2 * j] - s[o]) - 2.0 * z * w * s[o + 1]
    ds[_S_BT], ds[_S_BT + 1] = sig[_G_DB], sig[_G_DB + 1]
    ds[_S_VB], ds[_S_VB + 1] = sig[_G_DDB], sig[_G_DDB + 1]
    ds[_S_AB], ds[_S_AB + 1] = sig[_G_JB], sig[_G_JB + 1]


@nb.njit(**_JIT)
def _command6(cp, xn, s, out, sig):
    """Commanded ``x, dx, ddx`` (18,) about the neutral pose ``xn``, from the state only."""
    _signals(cp, s, sig)
    for j in range(3):
        y, _, _, _ = _hp3(cp, s, j, sig[_G_A + j])
        out[j], out[6 + j], out[12 + j] = xn[j] + s[_S_PT + j], s[_S_VT + j], y
    w, z = cp[_C_WR], cp[_C_ZR]
    b1, b0 = 2.0 * z * w, w * w
    tilt = (s[_S_BT], s[_S_BT + 1], 0.0)
    dtilt = (sig[_G_DB], sig[_G_DB + 1], 0.0)
    ddtilt = (sig[_G_DDB], sig[_G_DDB + 1], 0.0)
    for j in range(3):
        o = _S_HR + 2 * j
        y = sig[_G_DE + j] - (b0 * s[o] + b1 * s[o + 1])
        out[3 + j] = xn[3 + j] + s[_S_AR + j] + tilt[j]
        out[9 + j] = s[_S_WR + j] + dtilt[j]
        out[15 + j] = y + ddtilt[j]


@nb.njit(**_JIT)
def _advance6(cp, s, u, dt, work, sig):
    """RK4 over ``dt`` with the input held; substeps keep ``w dt <= 0.5`` for the fastest mode."""
    nsub = max(1, int(math.ceil(dt * cp[_C_FAST] / 0.5)))
    h = dt / nsub
    k1, k2, k3, k4, st = work[0], work[1], work[2], work[3], work[4]
    n = s.shape[0]
    for _ in range(nsub):
        _rhs6(cp, s, u, k1, sig)
        for i in range(n):
            st[i] = s[i] + 0.5 * h * k1[i]
        _rhs6(cp, st, u, k2, sig)
        for i in range(n):
            st[i] = s[i] + 0.5 * h * k2[i]
        _rhs6(cp, st, u, k3, sig)
        for i in range(n):
            st[i] = s[i] + h * k3[i]
        _rhs6(cp, st, u, k4, sig)
        for i in range(n):
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@nb.njit(**_JIT)
def _init6(cp, s, u, sig):
    """Steady state for a constant input ``u``: smoothing at ``u``, high-pass filters settled (no
    output), tilt low-pass and tilt at zero (the platform starts at neutral and at rest)."""
    for i in range(NSTATE6):
        s[i] = 0.0
    for ch in range(6):
        s[_S_SM + 2 * ch] = u[ch]
    _signals(cp, s, sig)
    for j in range(3):
        _, c0, _, _ = _hp3(cp, s, j, sig[_G_A + j])
        s[_S_HT + 3 * j] = sig[_G_A + j] / c0


@nb.njit(**_JIT)
def _tilt6(s, sig, out):
    """The held tilt's part of the command (18,): its roll and pitch, their rates and accelerations, in
    the pose's columns (zero elsewhere); ``sig`` from the same state (:func:`_signals`)."""
    for i in range(18):
        out[i] = 0.0
    out[3], out[4] = s[_S_BT], s[_S_BT + 1]
    out[9], out[10] = sig[_G_DB], sig[_G_DB + 1]
    out[15], out[16] = sig[_G_DDB], sig[_G_DDB + 1]


@nb.njit(**_JIT)
def _run6(cp, xn, s, last, T, F, W, OUT, TILT):
    """Offline: sample ``n`` is the output at ``T[n]`` (its held tilt's part in ``TILT``); the mean of the
    inputs of samples ``n`` and ``n - 1`` (``last`` before the first) is held to ``T[n+1]``."""
    u = np.empty(6)
    work = np.empty((5, s.shape[0]))
    sig = np.empty(_NSIG)
    out = np.empty(18)
    tilt = np.empty(18)
    for n in range(T.shape[0]):
        _command6(cp, xn, s, out, sig)
        _tilt6(s, sig, tilt)
        OUT[n, :] = out
        TILT[n, :] = tilt
        if n + 1 < T.shape[0]:
            _to_platform(F[n], W[n], u)
            _mean_with_last(u, last)
            _advance6(cp, s, u, T[n + 1] - T[n], work, sig)


@nb.njit(**_JIT)
def _step6(cp, xn, s, last, f, w, dt, u, work, sig, out):
    _to_platform(f, w, u)
    _mean_with_last(u, last)
    _advance6(cp, s, u, dt, work, sig)
    _command6(cp, xn, s, out, sig)


class MotionCueing6:
    """Streaming classical washout of the Stewart platform: ``step(f, omega, dt)`` -> ``(x, dx, ddx)``
    (6,) each, views of one buffer that the next call overwrites (aircraft axes in, as
    :class:`~motionbase.cueing.washout.MotionCueing`); nothing is allocated per step. ``final_share``:
    the share of the [motion] boxes of the shaper a live loop puts after it (:data:`FINAL_SHARE`)."""

    final_share = FINAL_SHARE

    def __init__(self, sp, settings: CueingSettings | None = None, reach: bool = True) -> None:
        self.params = sp
        self.settings = CueingSettings() if settings is None else settings
        from ..machines import machine_for

        machine = machine_for(sp)
        self._reach = reach_limiter(machine, self.settings) if reach else None
        # the limiter's input inside PRE_SHARE of the [motion] boxes (as cue_flight6's)
        self._shaper = MotionShaper(machine, 0.01, share=PRE_SHARE) if reach else None
        self._cp = _pack6(self.settings, sp.gravity, tilt_budget(self._reach) if reach else None,
                          tilt_motion(machine, _TILT_AXES))
        self._tilt = np.empty(18)   # the held tilt's part of the command (_tilt6)
        self._xn = np.array(sp.neutral_pose, dtype=np.float64)
        self._state = np.zeros(NSTATE6)
        self._u = np.zeros(6)
        self._last = np.zeros(6)   # the last sample's input, platform axes (the two-sample mean)
        self._work = np.empty((5, NSTATE6))
        self._sig = np.empty(_NSIG)
        self._out = np.empty(18)
        self.x, self.dx, self.ddx = self._out[0:6], self._out[6:12], self._out[12:18]
        self.reset()

    def reset(self, f: np.ndarray | None = None, omega: np.ndarray | None = None) -> None:
        """At neutral and at rest, settled for a constant input (default: level flight)."""
        f = np.array([0.0, 0.0, -self.params.gravity]) if f is None else np.asarray(f, float)
        omega = np.zeros(3) if omega is None else np.asarray(omega, float)
        _to_platform(f, omega, self._u)
        _init6(self._cp, self._state, self._u, self._sig)
        self._last[:] = self._u
        _command6(self._cp, self._xn, self._state, self._out, self._sig)
        if self._shaper is not None:
            self._shaper.reset(self.x, self.dx, self.ddx)
        if self._reach is not None:
            self._reach.reset()

    def step(self, f: np.ndarray, omega: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        check_step(f, omega, dt)
        _step6(self._cp, self._xn, self._state, self._last, f, omega, float(dt), self._u, self._work,
               self._sig, self._out)
        if self._reach is not None:
            self.x[:], self.dx[:], self.ddx[:] = self._shaper.step(self.x, self.dx, self.ddx, float(dt))
            _tilt6(self._state, self._sig, self._tilt)
            tilt = (self._tilt[0:6], self._tilt[6:12], self._tilt[12:18])
            limited = self._reach.apply(self.x, self.dx, self.ddx, tilt, float(dt))
            self.x[:], self.dx[:], self.ddx[:] = limited
        return self.x, self.dx, self.ddx


#: the reach limiter's margin: the guard's 2 % and 1.5 % of room (a bent reach comes close to its
#: ceiling: with 1 %, a leg stood within 3 % of its stroke's end on 4.7 % of the circle's samples)
REACH_MARGIN = 0.02 + 0.015


def reach_limiter(machine, settings: CueingSettings):
    """The washout's workspace limiter (:class:`~motionbase.cueing.reach.ReachLimiter`) for ``machine``:
    every pose limit tightened by :data:`REACH_MARGIN` (the guard's 2 % margin and 1.5 % more of room:
    the guard then passes the poses), the knee ``limits.knee``."""
    from .reach import ReachLimiter

    return ReachLimiter(machine, REACH_MARGIN, settings.limits_knee)


def tilt_budget(limiter) -> tuple[float, float]:
    """The largest held roll and pitch (rad) on ``limiter``'s machine: the share of the reach along each
    axis alone (the smaller of its two ends) that the limiter passes a held tilt unbent
    (:attr:`~motionbase.cueing.reach.ReachLimiter.tilt_share`), so that the tilt never winds up beyond
    what the machine can render and then stands there while it returns."""
    out = []
    for j in _TILT_AXES:
        e = np.zeros(limiter.xn.size)
        e[j] = 1.0
        out.append(limiter.tilt_share * min(limiter.reach(e, 2.0), limiter.reach(-e, 2.0)))
    return out[0], out[1]


def cue_flight6(sp, flight, settings: CueingSettings | None = None, platform_gain=None,
                reach: bool = True) -> CueResult:
    """The Stewart platform's motion for a whole flight by the classical washout: as
    :func:`~motionbase.cueing.washout.cue_flight` (settled start, level-flight tail until washed out,
    a quintic fade to neutral), then the guard on the machine's compiled kernel (every pose, leg-speed
    and leg-force limit with a 2 % margin). ``command`` holds the washout's own motion (N, 18)."""
    from ..guard import guard_motion
    from ..machines import machine_for

    settings = CueingSettings() if settings is None else settings
    machine = machine_for(sp)
    limiter = reach_limiter(machine, settings) if reach else None
    cp = _pack6(settings, sp.gravity, tilt_budget(limiter) if reach else None,
                tilt_motion(machine, _TILT_AXES))
    xn = np.array(sp.neutral_pose, dtype=np.float64)
    t, F, W, dt = flight_with_tail(flight, settings, sp.gravity)
    s, u, sig = np.zeros(NSTATE6), np.empty(6), np.empty(_NSIG)
    _to_platform(np.ascontiguousarray(F[0]), np.ascontiguousarray(W[0]), u)
    _init6(cp, s, u, sig)
    OUT, TILT = np.empty((t.size, 18)), np.empty((t.size, 18))
    _run6(cp, xn, s, u.copy(), np.ascontiguousarray(t), np.ascontiguousarray(F), np.ascontiguousarray(W), OUT,
          TILT)
    n0 = flight.t.size
    # the motion and its held tilt faded together (the columns side by side: one fade, one cut)
    both = np.concatenate([OUT[:, :6], TILT[:, :6], OUT[:, 6:12], TILT[:, 6:12], OUT[:, 12:], TILT[:, 12:]],
                          1)
    keep, X2, DX2, DDX2 = fade_to_neutral(t, both, np.concatenate([xn, np.zeros(6)]), n0, dt, settings)
    X, DX, DDX = X2[:, :6], DX2[:, :6], DDX2[:, :6]
    TL = np.concatenate([X2[:, 6:], DX2[:, 6:], DDX2[:, 6:]], 1)
    t, OUT, F, W = t[keep], OUT[keep], F[keep], W[keep]
    if platform_gain is not None:   # the [gain.platform] table (motionbase.cueing.gains), before the guard
        from .gains import scale_platform

        X, DX, DDX = scale_platform(platform_gain, xn, X, DX, DDX)
        k = np.asarray(platform_gain, float)
        TL = TL * np.tile(k, 3)
    if reach:   # the workspace limiter: the washout keeps itself inside every pose limit
        # its input inside PRE_SHARE of the [motion] boxes first (motionbase.cueing.shaper): an onset
        # rounded off after the limiter would leave the workspace the limiter kept it in
        X, DX, DDX, _ = shape_motion(machine, t, X, DX, DDX, share=PRE_SHARE)
        X, DX, DDX = limiter.apply_batch(X, DX, DDX, TL, t)
    # the shaper (motionbase.cueing.shaper): the motion as the machine follows it, inside the [motion] boxes
    X, DX, DDX, _ = shape_motion(machine, t, X, DX, DDX, share=FINAL_SHARE)
    asked = np.concatenate([X, DX, DDX], 1)
    X, DX, DDX, codes = guard_motion(machine, t, X, DX, DDX)
    return CueResult(t, X, DX, DDX, OUT, np.zeros(t.size), n0, F, W, codes, asked)
