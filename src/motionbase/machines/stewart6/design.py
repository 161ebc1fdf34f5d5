"""The Stewart platform's part ``design``: a design as a flat vector of numbers, and its compiled model,
built without parameters.

The part's interface is that of every room's ``design.py`` (:mod:`motionbase.machines.rph3.design`):
``SLOTS``, ``NFLAT``, ``flat_of(sp)``, ``params_from_flat(base, flat)``, ``neutral_pose_of(flat)``,
``slots_of(key, slots=None)`` and ``SweepKeyError``.

The layout extends the paper's machine's (:mod:`motionbase.machines.rph3.design`): the inertial keys and the
optional limits keep their slots there (they are the same keys, in ``StewartParameters.shared``),
``geometry.heave_range`` keeps slots 3-4, and the Stewart geometry and its six-value neutral pose take
new slots. The paper's ``geometry.base_side``, ``platform_side`` and three-value ``neutral`` are not keys
of this schema. :func:`_build` turns a vector into :mod:`.fast`'s ``theta``, its limit vector (margin 0,
as :func:`.fast.build_limits`) and the neutral pose in compiled code, so a sweep never builds a
:class:`~.params.StewartParameters` per design.
"""

from __future__ import annotations

import dataclasses
import math

import numba as nb
import numpy as np

from ..rph3 import design as rph3_design
from ..ups import _JIT
from .fast import (
    _ATT,
    _B,
    _CBASE,
    _COND,
    _CPLAT,
    _DIAM,
    _FHI,
    _FLO,
    _G,
    _HHI,
    _HLO,
    _I12,
    _IP,
    _L,
    _L1,
    _L2,
    _M1,
    _M2,
    _MP,
    _MPT,
    _QHI,
    _QLO,
    _RS,
    _VMAX,
)
from .params import StewartParameters

__all__ = ["SLOTS", "NFLAT", "flat_of", "params_from_flat", "neutral_pose_of", "slots_of", "SweepKeyError"]

# slots of the Stewart keys (after the paper's machine's 52)
_NEUTRAL = 52       # geometry.neutral (6)
_RB, _RP, _GB, _GP = 58, 59, 60, 61   # radii and half-angles
NFLAT = 62

_UNUSED = ("geometry.base_side", "geometry.platform_side", "geometry.neutral")
#: key -> slots of the flat vector.
SLOTS: dict[str, tuple[int, ...]] = {
    **{k: v for k, v in rph3_design.SLOTS.items() if k.split("[")[0] not in _UNUSED},
    "geometry.base_radius": (_RB,),
    "geometry.platform_radius": (_RP,),
    "geometry.base_half_angle_deg": (_GB,),
    "geometry.platform_half_angle_deg": (_GP,),
    **{f"geometry.neutral[{i}]": (_NEUTRAL + i,) for i in range(6)},
}


#: an unknown design-space key (the paper's machine's error: the same class for every machine)
SweepKeyError = rph3_design.SweepKeyError


def slots_of(key: str, slots: dict[str, tuple[int, ...]] | None = None) -> tuple[int, ...]:
    """The flat slots of a key in ``slots`` (default this machine's :data:`SLOTS`);
    :class:`SweepKeyError` names an unknown one."""
    return rph3_design.slots_of(key, SLOTS if slots is None else slots)


def flat_of(sp: StewartParameters) -> np.ndarray:
    """The flat vector of a Stewart parameter set (``nan`` for optional limits that are not given)."""
    f = np.full(NFLAT, np.nan)
    f[: rph3_design.NFLAT] = rph3_design.flat_of(sp.shared)
    f[1:3] = np.nan
    f[48:51] = np.nan
    f[3:5] = sp.heave_range
    if sp.neutral is not None:
        f[_NEUTRAL : _NEUTRAL + 6] = sp.neutral
    f[_RB], f[_RP] = sp.base_radius, sp.platform_radius
    f[_GB], f[_GP] = sp.base_half_angle_deg, sp.platform_half_angle_deg
    return f


def params_from_flat(base: StewartParameters, flat: np.ndarray) -> StewartParameters:
    """A validated :class:`StewartParameters` of a flat vector (the reference path, and for reports)."""
    f = np.asarray(flat, float).copy()
    shared = f[: rph3_design.NFLAT].copy()
    shared[1], shared[2] = base.shared.base_side, base.shared.platform_side
    shared[3:5] = base.shared.heave_range
    shared[48:51] = np.nan
    neutral = f[_NEUTRAL : _NEUTRAL + 6]
    return dataclasses.replace(
        base,
        base_radius=float(f[_RB]),
        platform_radius=float(f[_RP]),
        base_half_angle_deg=float(f[_GB]),
        platform_half_angle_deg=float(f[_GP]),
        heave_range=(float(f[3]), float(f[4])),
        neutral=None if np.isnan(neutral).any() else tuple(float(v) for v in neutral),
        shared=rph3_design.params_from_flat(base.shared, shared),
    )


def neutral_pose_of(flat: np.ndarray) -> np.ndarray:
    """The neutral poses (n, 6) of flat vectors (n, NFLAT) (the kernels' rule)."""
    flat = np.atleast_2d(flat)
    given = flat[:, _NEUTRAL : _NEUTRAL + 6]
    default = np.zeros_like(given)
    default[:, 2] = 0.5 * (flat[:, 3] + flat[:, 4])
    return np.where(np.isnan(given).any(axis=1)[:, None], default, given)


@nb.njit(**_JIT)
def _build(f, th, lim, x0):
    """``theta`` (:mod:`.fast`'s layout), the limit vector (margin 0) and the neutral pose of ``f``.

    Joint points as :attr:`StewartParameters.base_points` and ``platform_points``."""
    gb, gp = math.radians(f[_GB]), math.radians(f[_GP])
    third = 2.0 * math.pi / 3.0
    for k in range(3):
        for j in range(2):
            i = 2 * k + j
            beta = k * third + (gb if j == 1 else -gb)
            # platform: -60 + g, 60 - g, 60 + g, 180 - g, 180 + g, 300 - g (deg)
            c = (2 * k - 1) * math.pi / 3.0 if j == 0 else (2 * k + 1) * math.pi / 3.0
            pi_ = c + gp if j == 0 else c - gp
            th[_B + 3 * i], th[_B + 3 * i + 1], th[_B + 3 * i + 2] = (f[_RB] * math.cos(beta),
                                                                      f[_RB] * math.sin(beta), 0.0)
            th[_MPT + 3 * i], th[_MPT + 3 * i + 1], th[_MPT + 3 * i + 2] = (f[_RP] * math.cos(pi_),
                                                                            f[_RP] * math.sin(pi_), 0.0)
    th[_MP] = f[5]
    for k in range(3):
        th[_RS + k] = f[6 + k]
    for k in range(9):
        th[_IP + k] = f[9 + k]
        th[_I12 + k] = f[20 + k] + f[31 + k]
    th[_M1], th[_L1], th[_M2], th[_L2] = f[18], f[19], f[29], f[30]
    th[_G], th[_G + 1], th[_G + 2] = 0.0, 0.0, -f[0]
    lim[_HLO], lim[_HHI] = f[3], f[4]
    lim[_ATT] = 0.5 * math.pi
    ok = not (math.isnan(f[40]) or math.isnan(f[41]))
    lim[_QLO], lim[_QHI] = (f[40], f[41]) if ok else (-np.inf, np.inf)
    lim[_CBASE] = -2.0 if math.isnan(f[46]) else math.cos(math.radians(f[46]))
    lim[_CPLAT] = -2.0 if math.isnan(f[47]) else math.cos(math.radians(f[47]))
    lim[_DIAM] = -1.0 if math.isnan(f[45]) else f[45]
    lim[_COND] = max(1.0 + 1e-9, f[51])
    lim[_L] = f[_RP]
    lim[_VMAX] = np.inf if math.isnan(f[44]) else f[44]
    ok = not (math.isnan(f[42]) or math.isnan(f[43]))
    lim[_FLO], lim[_FHI] = (f[42], f[43]) if ok else (-np.inf, np.inf)
    given = True
    for k in range(6):
        if math.isnan(f[_NEUTRAL + k]):
            given = False
    for k in range(6):
        x0[k] = f[_NEUTRAL + k] if given else 0.0
    if not given:
        x0[2] = 0.5 * (f[3] + f[4])
