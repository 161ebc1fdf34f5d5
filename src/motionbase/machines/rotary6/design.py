"""The rotary hexapod's part ``design``: a design as a flat vector of numbers, and its compiled model,
built without parameters.

The part's interface is that of every room's ``design.py`` (:mod:`motionbase.machines.rph3.design`):
``SLOTS``, ``NFLAT``, ``flat_of(rp)``, ``params_from_flat(base, flat)``, ``neutral_pose_of(flat)``,
``slots_of(key, slots=None)`` and ``SweepKeyError``.

Every scalar of the rotary6 schema (``docs/model.md``, *The rotary hexapod*) has a slot: the keys of the
file as written there (``"geometry.crank_length"``, ``"cranks.torque_range[1]"``, ``"platform.inertia[0][1]"``
(an off-diagonal entry sets both symmetric ones), ``"geometry.neutral[3]"``); an optional limit the file does
not give is ``nan``. :func:`_build` turns a vector into :mod:`.fast`'s ``theta``, its limit vector (margin 0,
as :func:`.fast.build_limits`, but for the assembly branch: its sign is the caller's, from the neutral pose)
and the neutral pose in compiled code, so a sweep never builds a :class:`~.params.RotaryParameters` per
design.
"""

from __future__ import annotations

import dataclasses
import math

import numba as nb
import numpy as np

from ..rph3 import design as rph3_design
from ..ups import _JIT
from .fast import (
    _A,
    _ATT,
    _B,
    _COND,
    _CTR,
    _FHI,
    _FLO,
    _G,
    _HHI,
    _HLO,
    _IC,
    _IP,
    _L,
    _LEV,
    _MH,
    _MP,
    _MPT,
    _RS,
    _S,
    _SIGN,
    _THI,
    _TLO,
    _U,
    _VMAX,
)
from .params import RotaryParameters

__all__ = ["SLOTS", "NFLAT", "flat_of", "params_from_flat", "neutral_pose_of", "slots_of", "SweepKeyError"]

# the flat vector's slots
_GRAV, _RB, _RP = 0, 1, 2            # gravity, the radii
_HEAVE = 3                           # geometry.heave_range (2), as every machine's
_PMASS, _PCOM, _PINERTIA = 5, 6, 9   # platform mass, centre of mass (3), inertia (3 x 3)
_GB, _GP, _CRANK, _ROD = 18, 19, 20, 21
_NEUTRAL = 22                        # geometry.neutral (6)
_SCOND = 28                          # geometry.singular_cond
_CMASS, _CCOM, _CINERTIA, _RMASS = 29, 30, 31, 32
_ANGLE, _TORQUE, _SPEED, _TRANS = 33, 35, 37, 38
NFLAT = 39

#: key -> slots of the flat vector.
SLOTS: dict[str, tuple[int, ...]] = {
    "gravity": (_GRAV,),
    "geometry.base_radius": (_RB,),
    "geometry.platform_radius": (_RP,),
    **rph3_design._vec("geometry.heave_range", _HEAVE, 2),
    "platform.mass": (_PMASS,),
    **rph3_design._vec("platform.com", _PCOM, 3),
    **rph3_design._mat("platform.inertia", _PINERTIA),
    "geometry.base_half_angle_deg": (_GB,),
    "geometry.platform_half_angle_deg": (_GP,),
    "geometry.crank_length": (_CRANK,),
    "geometry.rod_length": (_ROD,),
    **rph3_design._vec("geometry.neutral", _NEUTRAL, 6),
    "geometry.singular_cond": (_SCOND,),
    "cranks.mass": (_CMASS,),
    "cranks.com": (_CCOM,),
    "cranks.inertia": (_CINERTIA,),
    "cranks.rod_mass": (_RMASS,),
    **rph3_design._vec("cranks.angle_range", _ANGLE, 2),
    **rph3_design._vec("cranks.torque_range", _TORQUE, 2),
    "cranks.speed_max": (_SPEED,),
    "cranks.transmission_max_deg": (_TRANS,),
}

#: an unknown design-space key (the paper's machine's error: the same class for every machine)
SweepKeyError = rph3_design.SweepKeyError


def slots_of(key: str, slots: dict[str, tuple[int, ...]] | None = None) -> tuple[int, ...]:
    """The flat slots of a key in ``slots`` (default this machine's :data:`SLOTS`); :class:`SweepKeyError`
    names an unknown one."""
    table = SLOTS if slots is None else slots
    if key in table:
        return table[key]
    try:
        return rph3_design.slots_of(key, table)
    except SweepKeyError as exc:
        if "unknown parameter" not in str(exc):
            raise
        raise SweepKeyError(f"{key}: unknown parameter (a key of a rotary6 parameter file, e.g. "
                            "geometry.crank_length, platform.com[2], cranks.torque_range[1])") from None


def flat_of(rp: RotaryParameters) -> np.ndarray:
    """The flat vector of a parameter set (``nan`` for the optional limits it does not give)."""
    P = rp.shared
    f = np.full(NFLAT, np.nan)
    f[_GRAV], f[_RB], f[_RP] = P.gravity, rp.base_radius, rp.platform_radius
    f[_HEAVE:_HEAVE + 2] = rp.heave_range
    f[_PMASS], f[_PCOM:_PCOM + 3] = P.platform_mass, P.platform_com
    f[_PINERTIA:_PINERTIA + 9] = np.asarray(P.platform_inertia, float).ravel()
    f[_GB], f[_GP] = rp.base_half_angle_deg, rp.platform_half_angle_deg
    f[_CRANK], f[_ROD] = rp.crank_length, rp.rod_length
    if rp.neutral is not None:
        f[_NEUTRAL:_NEUTRAL + 6] = rp.neutral
    f[_SCOND] = P.singular_cond
    f[_CMASS], f[_CCOM], f[_CINERTIA], f[_RMASS] = rp.crank_mass, rp.crank_com, rp.crank_inertia, rp.rod_mass
    if rp.angle_range is not None:
        f[_ANGLE:_ANGLE + 2] = rp.angle_range
    if rp.torque_range is not None:
        f[_TORQUE:_TORQUE + 2] = rp.torque_range
    if rp.speed_max is not None:
        f[_SPEED] = rp.speed_max
    if rp.transmission_max_deg is not None:
        f[_TRANS] = rp.transmission_max_deg
    return f


def params_from_flat(base: RotaryParameters, flat: np.ndarray) -> RotaryParameters:
    """A validated :class:`RotaryParameters` of a flat vector (the reference path, and for reports): the
    base's with every slot's value (:class:`~motionbase.params.ParameterError` names a bad one)."""
    f = np.asarray(flat, float)

    def pair(k):
        v = f[k:k + 2]
        return None if np.isnan(v).any() else (float(v[0]), float(v[1]))

    def one(k):
        return None if math.isnan(f[k]) else float(f[k])

    neutral = f[_NEUTRAL:_NEUTRAL + 6]
    shared = base.shared.replace(gravity=f[_GRAV], platform_mass=f[_PMASS],
                                 platform_com=f[_PCOM:_PCOM + 3].copy(),
                                 platform_inertia=f[_PINERTIA:_PINERTIA + 9].reshape(3, 3).copy(),
                                 singular_cond=f[_SCOND])
    return dataclasses.replace(
        base, base_radius=float(f[_RB]), platform_radius=float(f[_RP]),
        base_half_angle_deg=float(f[_GB]), platform_half_angle_deg=float(f[_GP]),
        crank_length=float(f[_CRANK]), rod_length=float(f[_ROD]),
        heave_range=(float(f[_HEAVE]), float(f[_HEAVE + 1])),
        neutral=None if np.isnan(neutral).any() else tuple(float(v) for v in neutral),
        crank_mass=float(f[_CMASS]), crank_com=float(f[_CCOM]), crank_inertia=float(f[_CINERTIA]),
        rod_mass=float(f[_RMASS]), angle_range=pair(_ANGLE), torque_range=pair(_TORQUE),
        speed_max=one(_SPEED), transmission_max_deg=one(_TRANS), shared=shared)


def neutral_pose_of(flat: np.ndarray) -> np.ndarray:
    """The neutral poses (n, 6) of flat vectors (n, NFLAT) (the kernels' rule: ``geometry.neutral``, else
    centred and level at mid heave)."""
    flat = np.atleast_2d(flat)
    given = flat[:, _NEUTRAL:_NEUTRAL + 6]
    default = np.zeros_like(given)
    default[:, 2] = 0.5 * (flat[:, _HEAVE] + flat[:, _HEAVE + 1])
    return np.where(np.isnan(given).any(axis=1)[:, None], default, given)


@nb.njit(**_JIT)
def _build(f, th, lim, x0):
    """``theta`` (:mod:`.fast`'s layout), the limit vector (margin 0; ``lim[_SIGN]`` left 0: the caller sets
    the assembly branch) and the neutral pose of ``f``. Pivots, platform points and crank directions as
    :attr:`RotaryParameters.base_points`, ``platform_points`` and ``crank_directions``."""
    gb, gp = math.radians(f[_GB]), math.radians(f[_GP])
    third = 2.0 * math.pi / 3.0
    for k in range(3):
        for j in range(2):
            i = 2 * k + j
            beta = k * third + (gb if j == 1 else -gb)
            # platform: -60 + g, 60 - g, 60 + g, 180 - g, 180 + g, 300 - g (deg)
            c = (2 * k - 1) * math.pi / 3.0 if j == 0 else (2 * k + 1) * math.pi / 3.0
            pi_ = c + gp if j == 0 else c - gp
            gamma = beta + (0.5 * math.pi if j == 1 else -0.5 * math.pi)
            th[_B + 3 * i], th[_B + 3 * i + 1], th[_B + 3 * i + 2] = (f[_RB] * math.cos(beta),
                                                                      f[_RB] * math.sin(beta), 0.0)
            th[_MPT + 3 * i], th[_MPT + 3 * i + 1], th[_MPT + 3 * i + 2] = (f[_RP] * math.cos(pi_),
                                                                            f[_RP] * math.sin(pi_), 0.0)
            th[_U + 3 * i], th[_U + 3 * i + 1], th[_U + 3 * i + 2] = math.cos(gamma), math.sin(gamma), 0.0
    a = f[_CRANK]
    th[_A], th[_S] = a, f[_ROD]
    th[_MP] = f[_PMASS]
    for k in range(3):
        th[_RS + k] = f[_PCOM + k]
    for k in range(9):
        th[_IP + k] = f[_PINERTIA + k]
    mh = 0.5 * f[_RMASS]
    th[_IC] = f[_CINERTIA] + mh * a * a
    th[_LEV] = f[_CMASS] * f[_CCOM] + mh * a
    th[_MH] = mh
    th[_G], th[_G + 1], th[_G + 2] = 0.0, 0.0, -f[_GRAV]
    lim[_HLO], lim[_HHI] = f[_HEAVE], f[_HEAVE + 1]
    lim[_ATT] = 0.5 * math.pi
    ok = not (math.isnan(f[_ANGLE]) or math.isnan(f[_ANGLE + 1]))
    lim[_TLO], lim[_THI] = (f[_ANGLE], f[_ANGLE + 1]) if ok else (-np.inf, np.inf)
    lim[_CTR] = -2.0 if math.isnan(f[_TRANS]) else math.cos(math.radians(f[_TRANS]))
    lim[_COND] = max(1.0 + 1e-9, f[_SCOND])
    lim[_L] = f[_RP]
    lim[_VMAX] = np.inf if math.isnan(f[_SPEED]) else f[_SPEED]
    ok = not (math.isnan(f[_TORQUE]) or math.isnan(f[_TORQUE + 1]))
    lim[_FLO], lim[_FHI] = (f[_TORQUE], f[_TORQUE + 1]) if ok else (-np.inf, np.inf)
    lim[_SIGN] = 0.0
    given = True
    for k in range(6):
        if math.isnan(f[_NEUTRAL + k]):
            given = False
    for k in range(6):
        x0[k] = f[_NEUTRAL + k] if given else 0.0
    if not given:
        x0[2] = 0.5 * (f[_HEAVE] + f[_HEAVE + 1])
