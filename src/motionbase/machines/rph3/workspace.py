"""The paper's machine's part ``workspace``: its pose limits, excursions and envelope asked by the
machine's parameters (a facade over the compiled :mod:`.margins` and :mod:`.envelope`).

Every room's ``workspace`` module offers the same names (the Stewart platform's:
:mod:`motionbase.machines.stewart6.workspace`), which the workspace capability, the machine
comparison and the viewer ask for:

``AXES``, ``AXIS_UNITS``
    the names the workspace's tables give the pose coordinates (in the pose's order) and their units.
``LIMIT_KINDS``
    what the workspace drawings colour by: :func:`binding_kinds` indexes it.
``characteristic_length(params) -> float``
    ``L`` of the homogeneous Jacobian ``J~`` (an angle of 1 rad counts as ``L`` metres).
``margins_batch(params, X) -> dict``
    every given pose limit's margin (N,) at poses ``X`` (N, n), by the spec's name (positive inside).
``pose_margins(params, x) -> dict``, ``inside_batch(params, X)``, ``is_inside(params, x)``,
``binding_limit(params, x) -> str``
    the same at one pose; whether each pose is inside every pose limit; the limit that binds at ``x``.
``motion_margins(params, X, DX, F=None) -> (M, names, dq)``
    every limit's margin along a motion: the pose limits, ``speed_max leg i`` when given, ``force_range
    leg i`` for leg forces ``F`` (N, m) when given and the file has a force range; and the leg rates.
``binding_kinds(params, X) -> (N,)``
    the index in ``LIMIT_KINDS`` of the limit that binds at each pose, ``-1`` where every limit holds.
``singular_determinant(params, X) -> (N,)``
    a determinant whose zeros are the machine's type-II singularities (here ``det J_x``).
``excursions(params, tol=1e-12) -> dict``
    per axis, ``{"excursion": [lo, hi], "limited_by": [name, name]}``: that coordinate alone from the
    neutral pose (absolute values) and the limit met at each end.
``envelope(params) -> dict``
    per axis at rest at neutral: ``velocity_max``, ``velocity_limited_by``, ``acceleration`` [min, max],
    ``acceleration_limited_by`` (``None`` where the file gives no such limit).
``static_forces(params, X) -> (N, m)``
    the leg forces that hold poses ``X`` at rest.
``nearest_singularity(params) -> dict | None``
    the type-II singularity nearest to neutral in the homogeneous metric: ``pose``, ``distance_m``,
    ``sigma_min`` of ``J~`` there.

Here the axes are ``heave, roll, pitch``; ``LIMIT_KINDS`` are the 18 pose limits of
:data:`.margins.POSE_LIMITS` (one colour each, as ``workspace --plots`` draws them); the binding limit is
the one of the smallest margin normalised to a length (:mod:`motionbase.workspace`).
"""

from __future__ import annotations

import numpy as np

from ...params import Parameters
from . import envelope as _env
from . import margins as _m

__all__ = ["AXES", "AXIS_UNITS", "LIMIT_KINDS", "characteristic_length", "margins_batch", "pose_margins",
           "inside_batch", "is_inside", "binding_limit", "motion_margins", "binding_kinds",
           "singular_determinant", "excursions", "envelope", "static_forces", "nearest_singularity",
           "workspace_model"]

AXES = _m.AXES
AXIS_UNITS = ("m", "rad", "rad")
LIMIT_KINDS = _m.POSE_LIMITS

_CACHE: dict[tuple[int, bool], tuple[Parameters, _m.WorkspaceModel]] = {}


def workspace_model(params: Parameters, check_neutral: bool = False) -> _m.WorkspaceModel:
    """The compiled workspace model of ``params`` (:func:`.margins.build_workspace`), kept for the
    last few parameter sets asked about. ``check_neutral``: a neutral pose outside the workspace raises
    :class:`~motionbase.params.ParameterError` naming ``geometry.neutral``."""
    key = (id(params), check_neutral)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is params:
        return hit[1]
    model = _m.build_workspace(params, check_neutral=check_neutral)
    if len(_CACHE) >= 8:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = (params, model)
    return model


def characteristic_length(params: Parameters) -> float:
    """The platform's circumradius ``s_p / sqrt 3``."""
    return float(params.characteristic_length)


def _given(params: Parameters) -> np.ndarray:
    """Which columns of :data:`.margins.POSE_LIMITS` the file gives (the others are never checked)."""
    keep = []
    for name in _m.POSE_LIMITS:
        kind = name.split(" ")[0]
        keep.append({"length_range": params.length_range is not None,
                     "base_cone": params.base_cone_deg is not None,
                     "platform_cone": params.platform_cone_deg is not None,
                     "interference": params.diameter is not None}.get(kind, True))
    return np.array(keep)


def margins_batch(params: Parameters, X: np.ndarray) -> dict[str, np.ndarray]:
    """Every given pose limit's margin (N,) at poses ``X`` (N, 3) (:func:`.margins.limit_margins`)."""
    M = _m.limit_margins(workspace_model(params), X)
    return {name: M[:, k] for k, (name, given) in enumerate(zip(_m.POSE_LIMITS, _given(params), strict=True))
            if given}


def pose_margins(params: Parameters, x) -> dict[str, float]:
    """Every given pose limit's margin at ``x`` (3,)."""
    return {k: float(v[0]) for k, v in margins_batch(params, np.asarray(x, float)[None]).items()}


def inside_batch(params: Parameters, X: np.ndarray) -> np.ndarray:
    """Whether each pose of ``X`` (N, 3) is inside every pose limit (:func:`.margins.check_poses`)."""
    return _m.check_poses(workspace_model(params), X).feasible


def is_inside(params: Parameters, x) -> bool:
    return bool(inside_batch(params, np.asarray(x, float)[None])[0])


def binding_limit(params: Parameters, x) -> str:
    """The limit that binds at ``x``: outside the most violated, inside the nearest."""
    return _m.check_poses(workspace_model(params), np.asarray(x, float)[None]).binding_names()[0]


def binding_kinds(params: Parameters, X: np.ndarray) -> np.ndarray:
    """Per pose of ``X`` (N, 3): the index in :data:`LIMIT_KINDS` of the binding limit, -1 inside."""
    c = _m.check_poses(workspace_model(params), X)
    kind = c.binding.astype(np.int64)
    kind[c.feasible] = -1
    return kind


def motion_margins(params: Parameters, X: np.ndarray, DX: np.ndarray, F: np.ndarray | None = None
                   ) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Every limit's margin along a motion, ``M`` (N, k) with the names of its columns: the given pose
    limits (:func:`margins_batch`), ``speed_max leg 1..3`` when the file gives it, ``force_range leg
    1..3`` for the leg forces ``F`` (N, 3) when given and the file has a force range; and the leg rates
    ``dq`` (N, 3)."""
    from .kinematics import inverse_kinematics

    X = np.atleast_2d(np.asarray(X, float))
    DX = np.atleast_2d(np.asarray(DX, float))
    pose = margins_batch(params, X)
    names, cols = list(pose), list(pose.values())
    dq = inverse_kinematics(params, X, DX).dq
    if params.speed_max is not None:
        names += [f"speed_max leg {i + 1}" for i in range(3)]
        cols += [params.speed_max - np.abs(dq[:, i]) for i in range(3)]
    if F is not None and params.force_range is not None:
        lo, hi = params.force_range
        names += [f"force_range leg {i + 1}" for i in range(3)]
        cols += [np.minimum(F[:, i] - lo, hi - F[:, i]) for i in range(3)]
    return np.stack(cols, 1), names, dq


def singular_determinant(params: Parameters, X: np.ndarray) -> np.ndarray:
    """``det J_x`` (N,) (:func:`.margins.type_ii_determinant`)."""
    return _m.type_ii_determinant(workspace_model(params), X)


def excursions(params: Parameters, tol: float = 1e-12) -> dict[str, dict]:
    """Per axis (``heave, roll, pitch``) from :func:`.envelope.excursions` (a neutral pose outside the
    workspace raises :class:`~motionbase.params.ParameterError`)."""
    table = _env.excursions(workspace_model(params, check_neutral=True), tol=tol)
    return {a: {"excursion": table[a]["excursion"], "limited_by": table[a]["excursion_limited_by"]}
            for a in AXES}


def envelope(params: Parameters) -> dict[str, dict]:
    """Per axis from :func:`.envelope.envelope` at the neutral pose."""
    model = workspace_model(params, check_neutral=True)
    env = _env.envelope(model, model.neutral)
    return {a: env[a] for a in AXES}


def static_forces(params: Parameters, X: np.ndarray) -> np.ndarray:
    """:func:`.envelope.static_forces` (compiled, gravity and the legs' masses)."""
    return _env.static_forces(workspace_model(params), X)


def nearest_singularity(params: Parameters, directions: int = 600, steps: int = 240, seed: int = 0
                        ) -> dict | None:
    """``det J_x = 0`` nearest to neutral (:func:`.margins.closest_on_surface` along ``directions`` rays
    of ``steps`` samples each, the search of :func:`motionbase.workspace.singularities`; the rays are a
    Fibonacci sphere, so ``seed`` changes nothing), with ``sigma_min`` and ``sigma_max`` of ``J~``
    there."""
    model = workspace_model(params, check_neutral=True)
    hit = _m.closest_on_surface(model, lambda X: _m.type_ii_determinant(model, X), directions, steps)
    if hit is not None:
        sv = np.linalg.svd(_m.homogeneous_jacobian(model, np.array(hit["pose"]))[0], compute_uv=False)
        hit.update(sigma_min=float(sv[-1]), sigma_max=float(sv[0]))
    return hit
