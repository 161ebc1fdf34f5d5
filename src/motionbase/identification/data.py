"""Measured data for identification: poses and leg forces (CSV), rates from a smoothing spline."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fit import IdentificationError, rates_from_samples

__all__ = ["MeasuredData", "load_measurements", "columns_for", "DATA_COLUMNS", "RATE_COLUMNS"]

DATA_COLUMNS = ("t", "h", "phi", "psi", "f1", "f2", "f3")
RATE_COLUMNS = ("dh", "dphi", "dpsi", "ddh", "ddphi", "ddpsi")
#: the pose columns a file has by default (the spec's machine's, :data:`DATA_COLUMNS`)
_DEFAULT_DOFS = DATA_COLUMNS[1:4]


@dataclass(frozen=True)
class MeasuredData:
    """``t`` (N,), pose ``x`` and its rates (N, n), measured leg forces ``f`` (N, m); ``rates`` says
    where the rates came from (the file, or the smoothing spline and its cut-off)."""

    t: np.ndarray
    x: np.ndarray
    dx: np.ndarray
    ddx: np.ndarray
    f: np.ndarray
    rates: str


def columns_for(dof_names: tuple[str, ...] = _DEFAULT_DOFS, n_legs: int = 3
                ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The required and the optional (rate) columns of a machine's measurement file."""
    need = ("t", *dof_names, *(f"f{i}" for i in range(1, n_legs + 1)))
    return need, tuple(f"d{a}" for a in dof_names) + tuple(f"dd{a}" for a in dof_names)


def load_measurements(path: str | Path, cutoff_hz: float = 5.0,
                      dof_names: tuple[str, ...] = _DEFAULT_DOFS, n_legs: int = 3) -> MeasuredData:
    """Columns ``t, h, phi, psi, f1, f2, f3`` (SI), optionally ``dh ... ddpsi`` (a Stewart platform's:
    ``dof_names`` ``surge .. yaw`` and ``n_legs`` 6); without the rates they come from
    :func:`~motionbase.identification.fit.rates_from_samples` at ``cutoff_hz``. Errors name the file
    and the row (from 1)."""
    from ..tables import read_csv_columns

    need, rates = columns_for(tuple(dof_names), n_legs)
    pose, legs = tuple(dof_names), need[1 + len(dof_names):]
    try:
        cols = read_csv_columns(path, need)
    except ValueError as exc:
        raise IdentificationError(str(exc)) from None
    t = cols["t"]
    x = np.stack([cols[c] for c in pose], -1)
    f = np.stack([cols[c] for c in legs], -1)
    if t.size < 20:
        raise IdentificationError(f"{path}: need at least 20 rows to identify anything, got {t.size}")
    from ..tables import first_nonfinite

    bad = first_nonfinite([(("t",), t[:, None]), (pose, x), (legs, f)])
    if bad:
        raise IdentificationError(f"{path}: row {bad[0]}: {bad[1]} is NaN or infinite")
    step = np.diff(t)
    if np.any(step <= 0):
        i = int(np.argmax(step <= 0)) + 1
        raise IdentificationError(
            f"{path}: row {i + 1}: time {t[i]:.6g} s is not after the previous time {t[i - 1]:.6g} s"
        )
    n = len(pose)
    if all(c in cols for c in rates):
        dx = np.stack([cols[c] for c in rates[:n]], -1)
        ddx = np.stack([cols[c] for c in rates[n:]], -1)
        bad = first_nonfinite([(rates[:n], dx), (rates[n:], ddx)])
        if bad:
            raise IdentificationError(f"{path}: row {bad[0]}: {bad[1]} is NaN or infinite")
        how = "from the file"
    else:
        if not (np.isfinite(cutoff_hz) and cutoff_hz > 0):
            raise IdentificationError(f"the smoothing cut-off must be > 0 Hz, got {cutoff_hz:g}")
        dx, ddx = rates_from_samples(t, x, cutoff_hz)
        how = f"penalised cubic smoothing spline, half amplitude at {cutoff_hz:g} Hz"
    return MeasuredData(t, x, dx, ddx, f, how)
