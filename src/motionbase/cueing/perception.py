"""Vestibular models: what a pilot perceives of a specific force and of body rates.

- Otoliths (specific force, per axis): Young & Meiry (1968), *A revised dynamic otolith
  model*, Aerospace Medicine 39(6):606-608,
  ``H_o(s) = K (tau_a s + 1) / ((tau_L s + 1)(tau_s s + 1))`` with ``K = 0.4``,
  ``tau_a = 13.2 s``, ``tau_L = 5.33 s``, ``tau_s = 0.66 s`` (poles 0.19 and 1.5 rad/s,
  zero 0.076 rad/s).
- Semicircular canals (angular velocity, per axis): the torsion-pendulum model with
  adaptation, ``H_c(s) = tau_L tau_a s^2 / ((tau_L s + 1)(tau_a s + 1)(tau_s s + 1))``,
  ``tau_L = 5.73 s`` (long time constant, Young & Oman 1969), ``tau_a = 80 s``
  (adaptation), ``tau_s = 0.005 s``, as used by Telban & Cardullo (2005), *Motion cueing
  algorithm development: human-centered linear and nonlinear approaches*, NASA
  CR-2005-213747, and Merfeld et al.'s observer (5.7 s, 80 s).

Both are python-control transfer functions (:func:`otolith`, :func:`semicircular_canal`),
discretised exactly for the grid's step (``control.c2d``, zero-order hold) and run with
``scipy.signal.lfilter`` (``control.forced_response`` on a non-uniform grid). The otoliths see
the deviation of the specific force from 1 g level (the models are linear, so this only removes the common
static part); thresholds, by default those of Reid & Nahon (1985), decide what counts
as felt (:class:`~motionbase.cueing.washout.CueingSettings`).
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["OTOLITH", "CANAL", "otolith", "semicircular_canal", "perceive", "CHANNELS"]

#: Young & Meiry (1968): gain, tau_a (lead), tau_L, tau_s, s.
OTOLITH = {"K": 0.4, "tau_a": 13.2, "tau_L": 5.33, "tau_s": 0.66}
#: Semicircular canals: tau_L, tau_a (adaptation), tau_s, s.
CANAL = {"tau_L": 5.73, "tau_a": 80.0, "tau_s": 0.005}
#: The six channels, in the order of :func:`perceive`'s columns.
CHANNELS = ("fx", "fy", "fz", "p", "q", "r")


def otolith(K: float = OTOLITH["K"], tau_a: float = OTOLITH["tau_a"], tau_L: float = OTOLITH["tau_L"],
            tau_s: float = OTOLITH["tau_s"]):
    """The otolith transfer function (specific force -> perceived), a ``control.TransferFunction``."""
    import control

    den = np.polymul([tau_L, 1.0], [tau_s, 1.0])
    return control.tf([K * tau_a, K], den, inputs="f", outputs="f_perceived")


def semicircular_canal(tau_L: float = CANAL["tau_L"], tau_a: float = CANAL["tau_a"],
                       tau_s: float = CANAL["tau_s"]):
    """The canal transfer function (angular velocity -> perceived angular velocity)."""
    import control

    den = np.polymul(np.polymul([tau_L, 1.0], [tau_a, 1.0]), [tau_s, 1.0])
    return control.tf([tau_L * tau_a, 0.0, 0.0], den, inputs="omega", outputs="omega_perceived")


_MODELS = {"otolith": otolith, "canal": semicircular_canal}


@functools.lru_cache(maxsize=64)
def _discrete(kind: str, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The model's exact zero-order-hold discretisation at ``dt`` (``control.c2d``), as the numerator
    and denominator of its pulse transfer function (``scipy.signal.ss2tf`` of the discrete state
    space): the same recursion ``forced_response`` runs, in one C loop (``lfilter``)."""
    import control
    from scipy.signal import ss2tf

    d = control.c2d(control.ss(_MODELS[kind]()), dt, method="zoh")
    num, den = ss2tf(d.A, d.B, d.C, d.D)
    return np.asarray(num[0], float), np.asarray(den, float)


def _simulate(kind: str, t: np.ndarray, u: np.ndarray) -> np.ndarray:
    import control

    t0 = t - t[0]
    step = np.diff(t0)
    if step.size and np.allclose(step, step[0], rtol=1e-6, atol=1e-12):
        # a uniform grid: exact discretisation once per step size, input held per sample, from rest
        from scipy.signal import lfilter

        num, den = _discrete(kind, float(step[0]))
        return lfilter(num, den, u)
    return np.asarray(control.forced_response(control.ss(_MODELS[kind]()), T=t0, U=u).outputs)


def perceive(t: np.ndarray, f: np.ndarray, omega: np.ndarray, g: float = 9.81) -> np.ndarray:
    """Perceived specific-force deviation from 1 g level and perceived rates (N, 6), columns
    :data:`CHANNELS`, for body-axis ``f`` (N, 3) (m/s^2) and ``omega`` (N, 3) (rad/s); each
    model starts at rest in its steady state for zero input."""
    t = np.asarray(t, float)
    dev = np.asarray(f, float) - np.array([0.0, 0.0, -g])
    out = np.empty((t.size, 6))
    for j in range(3):
        out[:, j] = _simulate("otolith", t, dev[:, j])
        out[:, 3 + j] = _simulate("canal", t, np.asarray(omega, float)[:, j])
    return out
