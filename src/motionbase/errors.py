"""The exceptions of the machines' kinematics and dynamics, shared by both machines.

Every one is a :class:`ValueError`, so a caller that catches ``ValueError`` keeps working:

- :class:`InputError`: an argument the function cannot use - NaN or infinite values, or a
  wrong shape (a transposed batch among them). The message starts with the argument's name and
  says where, e.g. ``x: NaN at row 3, column phi (x[3, 1])``; rows are 0-based, as numpy's.
- :class:`KinematicsError` and its subclasses: the pose or the leg lengths are usable numbers
  but the machine cannot be there: :class:`NoAssemblyError`, :class:`OutsideWorkspaceError`,
  :class:`SingularityError`, :class:`NotConvergedError` (the paper's machine's kinematics
  defines one more, ``AmbiguousAssemblyError``).

The checks behind them cost an ``np.isfinite`` on the inputs (batched calls) or a few scalar
comparisons inside the compiled kernel (one-sample calls); ``check=False`` skips them in hot
loops whose inputs are known to be good (``docs/robustness.md``).

Arrays of samples are ``(N, n)``: one row per sample, one column per coordinate (``n = 3`` for
the paper's machine's ``(h, phi, psi)``, 6 for the Stewart platform). An ``(n, N)`` array with
``N != n`` is refused with "transpose it"; a square ``(n, n)`` array cannot be told apart and is
read as ``n`` samples.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["InputError", "KinematicsError", "NoAssemblyError", "OutsideWorkspaceError", "SingularityError",
           "NotConvergedError", "require_finite", "as_samples", "as_sample"]


class InputError(ValueError):
    """An argument is not usable: NaN or infinite values, or the wrong shape; the message names it."""


class KinematicsError(ValueError):
    """Base class of the kinematics errors."""


class NoAssemblyError(KinematicsError):
    """No platform pose has these leg lengths."""


class OutsideWorkspaceError(KinematicsError):
    """The pose (or its solution) lies outside the heave range, angle range or leg strokes."""


class SingularityError(KinematicsError):
    """The pose is (close to) a singularity: the Jacobian cannot be inverted."""


class NotConvergedError(KinematicsError):
    """Newton iterations did not reach the tolerance."""


def _kind(v: float) -> str:
    return "NaN" if np.isnan(v) else ("inf" if v > 0 else "-inf")


def nonfinite_text(name: str, a: np.ndarray, columns: Sequence[str] | None = None) -> str:
    """Where the first NaN or infinite value of ``a`` is, as the messages say it:
    ``x: NaN at row 3, column phi (x[3, 1])`` (``x: inf at column psi (x[2])`` for one sample)."""
    a = np.asarray(a)
    idx = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
    where = f"{name}[{', '.join(map(str, idx))}]"
    col = ""
    if a.ndim >= 1:
        j = idx[-1]
        col = f"column {columns[j]}" if columns is not None and j < len(columns) else f"column {j}"
    if a.ndim == 0:
        return f"{name}: {_kind(float(a))}"
    if a.ndim == 1:
        return f"{name}: {_kind(float(a[idx]))} at {col} ({where})"
    return f"{name}: {_kind(float(a[idx]))} at row {idx[0]}, {col} ({where})"


def require_finite(name: str, a, columns: Sequence[str] | None = None) -> np.ndarray:
    """``a`` as a float array, or :class:`InputError` naming ``name`` and the first NaN or infinite
    value (its row and column, named by ``columns``)."""
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected numbers, got {type(a).__name__}") from None
    if not np.isfinite(arr).all():
        raise InputError(nonfinite_text(name, arr, columns))
    return arr


def _coords(columns: Sequence[str] | None, n: int) -> str:
    return f" ({', '.join(columns)})" if columns is not None and len(columns) == n else ""


def as_samples(name: str, a, n: int, columns: Sequence[str] | None = None, rows: int | None = None,
               check: bool = True, single: bool = True) -> np.ndarray:
    """``a`` as a float array of samples ``(N, n)`` (a single sample ``(n,)`` becomes ``(1, n)`` when
    ``single``), with ``rows`` rows when given. :class:`InputError` for any other shape: an ``(n, N)``
    array (``N != n``) is told to transpose; a square ``(n, n)`` one is read as ``n`` samples. With
    ``check`` also NaN or infinite values are refused (:func:`require_finite`)."""
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected numbers, got {type(a).__name__}") from None
    if arr.ndim == 1 and single and arr.shape[0] == n:
        if check and not np.isfinite(arr).all():
            raise InputError(nonfinite_text(name, arr, columns))
        return arr[None]
    if arr.ndim != 2 or arr.shape[1] != n:
        if arr.ndim == 2 and arr.shape[0] == n:
            raise InputError(f"{name}: expected (N, {n}){_coords(columns, n)}, one row per sample, got "
                             f"{arr.shape}: transpose it")
        want = f"({n},) or (N, {n})" if single else f"(N, {n})"
        raise InputError(f"{name}: expected {want}{_coords(columns, n)}, got {arr.shape}")
    if rows is not None and arr.shape[0] != rows:
        raise InputError(f"{name}: expected ({rows}, {n}), the samples of the pose, got {arr.shape}")
    if check and not np.isfinite(arr).all():
        raise InputError(nonfinite_text(name, arr, columns))
    return arr


def as_sample(name: str, a, n: int, columns: Sequence[str] | None = None, check: bool = True) -> np.ndarray:
    """``a`` as one sample, a float array ``(n,)``; :class:`InputError` naming ``name`` for another
    shape (a batch among them) and, with ``check``, for NaN or infinite values."""
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected numbers, got {type(a).__name__}") from None
    if arr.shape != (n,):
        raise InputError(f"{name}: expected one sample of shape ({n},){_coords(columns, n)}, got {arr.shape}")
    if check and not np.isfinite(arr).all():
        raise InputError(nonfinite_text(name, arr, columns))
    return arr
