"""The paper's machine's part ``design``: a design as a flat vector of numbers, and its compiled model,
built without ``Parameters``.

The part's interface (the same names in every room's ``design.py``, :mod:`motionbase.sweep.schema`):
``SLOTS`` (key -> slots of the flat vector), ``NFLAT`` (its length), ``flat_of(params)``,
``params_from_flat(base, flat)`` (validated parameters of a flat vector), ``neutral_pose_of(flat)``
(the neutral poses (n, DOF) of flat vectors (n, NFLAT)), ``slots_of(key, slots=None)`` (a key's slots,
:class:`SweepKeyError` naming an unknown key) and ``SweepKeyError``.

Every scalar of the parameter schema has a slot in a flat vector (:data:`SLOTS`); a design
is the base machine's vector with the swept slots replaced. :func:`_build` turns a vector
into the kernels' model vectors (:mod:`motionbase.fast`'s ``theta`` and
:mod:`motionbase.workspace`'s limits) in compiled code, so a sweep validates the design
space once (its corners, through ``Parameters``) and never builds a ``Parameters`` per
design.

Keys are the TOML keys of the schema, a vector component by its index and a matrix entry
by two: ``"geometry.base_side"``, ``"platform.com[2]"``, ``"legs.length_range[1]"``,
``"platform.inertia[0][1]"`` (an off-diagonal entry sets both symmetric ones).
``motionbase.sweep.design`` is this module (an older name).
"""

from __future__ import annotations

import math
import re

import numba as nb
import numpy as np

from ...params import LEG_ANGLES, Parameters
from .fast import _G, _I12, _IP, _JIT, _L1, _L2, _M1, _M2, _MP, _MR, _RS, _SIZE, _U
from .margins import (
    _BASE,
    _CBASE,
    _CPLAT,
    _DETS,
    _DIAM,
    _FHI,
    _FLO,
    _HHI,
    _HLO,
    _L,
    _LIMSIZE,
    _LOGC,
    _PLAT,
    _QHI,
    _QLO,
    _VMAX,
)

__all__ = ["SLOTS", "NFLAT", "flat_of", "params_from_flat", "neutral_pose_of", "slots_of", "SweepKeyError"]


class SweepKeyError(ValueError):
    """A design-space key is not a parameter of the schema (the message names it)."""


def _vec(name, base, n):
    return {f"{name}[{i}]": (base + i,) for i in range(n)}


def _mat(name, base):
    out = {}
    for i in range(3):
        for j in range(3):
            out[f"{name}[{i}][{j}]"] = tuple(sorted({base + 3 * i + j, base + 3 * j + i}))
    return out


#: key -> slots of the flat vector.
SLOTS: dict[str, tuple[int, ...]] = {
    "gravity": (0,),
    "geometry.base_side": (1,),
    "geometry.platform_side": (2,),
    **_vec("geometry.heave_range", 3, 2),
    "platform.mass": (5,),
    **_vec("platform.com", 6, 3),
    **_mat("platform.inertia", 9),
    "legs.lower_mass": (18,),
    "legs.lower_com": (19,),
    **_mat("legs.lower_inertia", 20),
    "legs.upper_mass": (29,),
    "legs.upper_com": (30,),
    **_mat("legs.upper_inertia", 31),
    **_vec("legs.length_range", 40, 2),
    **_vec("legs.force_range", 42, 2),
    "legs.speed_max": (44,),
    "legs.diameter": (45,),
    "joints.base_cone_deg": (46,),
    "joints.platform_cone_deg": (47,),
    **_vec("geometry.neutral", 48, 3),
    "geometry.singular_cond": (51,),
}
NFLAT = 52
_OPTIONAL = {
    "legs.length_range": 40,
    "legs.force_range": 42,
    "legs.speed_max": 44,
    "legs.diameter": 45,
    "joints.base_cone_deg": 46,
    "joints.platform_cone_deg": 47,
    "geometry.neutral": 48,
}


def slots_of(key: str, slots: dict[str, tuple[int, ...]] | None = None) -> tuple[int, ...]:
    """The flat slots of a key in ``slots`` (default this machine's :data:`SLOTS`);
    :class:`SweepKeyError` names an unknown one."""
    table = SLOTS if slots is None else slots
    if key in table:
        return table[key]
    base = re.sub(r"\[\d+\]", "", key)
    vectors = {k.split("[")[0] for k in table if "[" in k}
    if base in vectors:
        raise SweepKeyError(
            f"{key}: no such component (give the index of one number, e.g. "
            f"{next(k for k in table if k.startswith(base + '['))})"
        )
    raise SweepKeyError(
        f"{key}: unknown parameter (a key of the parameter file, e.g. platform.mass, "
        "platform.com[2], legs.length_range[1])"
    )


def flat_of(params: Parameters) -> np.ndarray:
    """The flat vector of a parameter set (``nan`` for optional limits that are not given)."""
    f = np.full(NFLAT, np.nan)
    f[0], f[1], f[2] = params.gravity, params.base_side, params.platform_side
    f[3:5] = params.heave_range
    f[5], f[6:9], f[9:18] = params.platform_mass, params.platform_com, params.platform_inertia.ravel()
    f[18], f[19], f[20:29] = params.lower_mass, params.lower_com, params.lower_inertia.ravel()
    f[29], f[30], f[31:40] = params.upper_mass, params.upper_com, params.upper_inertia.ravel()
    for name, value in (
        ("length_range", params.length_range),
        ("force_range", params.force_range),
        ("neutral", params.neutral),
    ):
        if value is not None:
            k = _OPTIONAL[f"legs.{name}" if name != "neutral" else "geometry.neutral"]
            f[k : k + len(value)] = value
    for key, value in (
        ("legs.speed_max", params.speed_max),
        ("legs.diameter", params.diameter),
        ("joints.base_cone_deg", params.base_cone_deg),
        ("joints.platform_cone_deg", params.platform_cone_deg),
    ):
        if value is not None:
            f[_OPTIONAL[key]] = value
    f[51] = params.singular_cond
    return f


def params_from_flat(base: Parameters, flat: np.ndarray) -> Parameters:
    """A validated ``Parameters`` of a flat vector (the reference path, and for reports)."""
    f = np.asarray(flat, float)

    def opt(a, b):
        v = f[a:b]
        return None if np.isnan(v).any() else v.copy()

    def sc(k):
        return None if math.isnan(f[k]) else float(f[k])

    return base.replace(
        gravity=f[0],
        base_side=f[1],
        platform_side=f[2],
        heave_range=f[3:5].copy(),
        platform_mass=f[5],
        platform_com=f[6:9].copy(),
        platform_inertia=f[9:18].reshape(3, 3).copy(),
        lower_mass=f[18],
        lower_com=f[19],
        lower_inertia=f[20:29].reshape(3, 3).copy(),
        upper_mass=f[29],
        upper_com=f[30],
        upper_inertia=f[31:40].reshape(3, 3).copy(),
        length_range=opt(40, 42),
        force_range=opt(42, 44),
        speed_max=sc(44),
        diameter=sc(45),
        base_cone_deg=sc(46),
        platform_cone_deg=sc(47),
        neutral=opt(48, 51),
        singular_cond=f[51],
    )


def neutral_pose_of(flat: np.ndarray) -> np.ndarray:
    """The neutral poses (n, 3) of flat vectors (n, NFLAT) (the kernels' rule: ``geometry.neutral``, else
    mid heave, level)."""
    flat = np.atleast_2d(flat)
    given = flat[:, 48:51]
    default = np.zeros_like(given)
    default[:, 0] = 0.5 * (flat[:, 3] + flat[:, 4])
    return np.where(np.isnan(given).any(axis=1)[:, None], default, given)


_COS = np.cos(LEG_ANGLES)
_SIN = np.sin(LEG_ANGLES)


@nb.njit(**_JIT)
def _build(f, th, lim, x0):
    """``theta`` (fast's layout), the limit vector (workspace's layout, without the assembly
    branch) and the neutral pose of flat vector ``f``."""
    rb, rp = f[1] / math.sqrt(3.0), f[2] / math.sqrt(3.0)
    for i in range(3):
        c, s = _COS[i], _SIN[i]
        th[_U + 3 * i], th[_U + 3 * i + 1], th[_U + 3 * i + 2] = rb * c, rb * s, 0.0
        th[_MR + 3 * i], th[_MR + 3 * i + 1], th[_MR + 3 * i + 2] = rp * c, rp * s, 0.0
    th[_MP] = f[5]
    for k in range(3):
        th[_RS + k] = f[6 + k]
    for k in range(9):
        th[_IP + k] = f[9 + k]
        th[_I12 + k] = f[20 + k] + f[31 + k]
    th[_M1], th[_L1], th[_M2], th[_L2] = f[18], f[19], f[29], f[30]
    th[_G], th[_G + 1], th[_G + 2] = 0.0, 0.0, -f[0]
    lim[_HLO], lim[_HHI] = f[3], f[4]
    ok = not (math.isnan(f[40]) or math.isnan(f[41]))
    lim[_QLO], lim[_QHI] = (f[40], f[41]) if ok else (-np.inf, np.inf)
    if math.isnan(f[46]):
        lim[_CBASE], lim[_BASE] = -2.0, np.inf
    else:
        lim[_BASE] = math.radians(f[46])
        lim[_CBASE] = math.cos(lim[_BASE])
    if math.isnan(f[47]):
        lim[_CPLAT], lim[_PLAT] = -2.0, np.inf
    else:
        lim[_PLAT] = math.radians(f[47])
        lim[_CPLAT] = math.cos(lim[_PLAT])
    lim[_DIAM] = -np.inf if math.isnan(f[45]) else f[45]
    lim[_LOGC] = math.log(f[51])
    lim[_L] = rp
    lim[_DETS] = 0.0
    lim[_VMAX] = np.inf if math.isnan(f[44]) else f[44]
    ok = not (math.isnan(f[42]) or math.isnan(f[43]))
    lim[_FLO], lim[_FHI] = (f[42], f[43]) if ok else (-np.inf, np.inf)
    if math.isnan(f[48]) or math.isnan(f[49]) or math.isnan(f[50]):
        x0[0], x0[1], x0[2] = 0.5 * (f[3] + f[4]), 0.0, 0.0
    else:
        x0[0], x0[1], x0[2] = f[48], f[49], f[50]


def _sizes() -> tuple[int, int]:
    return _SIZE, _LIMSIZE
