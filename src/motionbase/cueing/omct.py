"""The frequency response of the whole cueing chain, in the spirit of the Objective Motion Cueing
Test (OMCT: ICAO 9625 *Manual of Criteria for the Qualification of Flight Simulation Training
Devices*, 4th edition, Vol. 1, Appendix on the OMCT; Hosman & Advani, *Design and evaluation of
the objective motion cueing test and criterion*, The Aeronautical Journal 120, 2016).

Each test drives one input channel of the cueing with a sine at ``omega`` (the others at level flight
standing still: ``f = (0, 0, -g)``, zero rates), runs the chain exactly as ``cue`` does (the cueing
algorithm, then the guard with every limit of the machine), takes what the pilot gets at the head
(:meth:`motionbase.machines.Machine.cues`: specific force in body axes, body rates; or the
platform's own attitude for the tilt tests), and fits a sine at ``omega`` to its steady state (the
last ``fit_periods`` whole periods, least squares with an offset): the gain is the fitted amplitude
over the input's, the phase the output's lead in degrees.

Tests (:data:`TESTS`, the OMCT's six direct and four cross-coupling ones):

====== ============================ =========================================================
name   input                        output
====== ============================ =========================================================
``p``  roll rate ``p`` (rad/s)      roll rate at the head
``q``  pitch rate ``q``             pitch rate at the head
``r``  yaw rate ``r``               yaw rate at the head
``fx`` surge specific force (m/s^2) ``fx`` at the head
``fy`` sway specific force          ``fy`` at the head
``fz`` heave specific force         ``fz`` at the head
``fx-theta`` surge ``fx``           the platform's pitch attitude (rad; tilt coordination)
``fy-phi`` sway ``fy``              the platform's roll attitude (rad)
``q-fx`` pitch rate ``q``           ``fx`` at the head (the false cue of a pitch onset)
``p-fy`` roll rate ``p``            ``fy`` at the head
====== ============================ =========================================================

Frequencies: the OMCT's, ``10^(k/5)`` rad/s for ``k = -5 .. 6`` (0.1 to 15.85 rad/s, :data:`FREQUENCIES`).
Input amplitudes (:data:`AMPLITUDES`, a parameter): small enough that a default washout on the
shipped machines stays linear (no soft limit, rate limit or workspace limit reached) over the whole
band, as the OMCT asks (its inputs are chosen so that the motion system stays in its linear range):
0.01 rad/s for the rates and 0.02 m/s^2 for the specific forces (the tilt's 3 deg/s rate limit
binds above about 0.03 m/s^2 at the top frequency). Where a limit binds the response is not the
algorithm's transfer function any more; the result says, per point, the largest share of the guard's
work (``guarded``: the share of samples the guard changed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["TESTS", "FREQUENCIES", "AMPLITUDES", "OmctPoint", "omct", "fit_sine", "write_bode"]

FREQUENCIES = tuple(10.0 ** (k / 5.0) for k in range(-5, 7))
_CH = {"fx": 0, "fy": 1, "fz": 2, "p": 3, "q": 4, "r": 5}
#: test -> (input channel, output: a head cue channel or the platform's "theta" / "phi" attitude)
TESTS = {"p": ("p", "p"), "q": ("q", "q"), "r": ("r", "r"), "fx": ("fx", "fx"), "fy": ("fy", "fy"),
         "fz": ("fz", "fz"), "fx-theta": ("fx", "theta"), "fy-phi": ("fy", "phi"), "q-fx": ("q", "fx"),
         "p-fy": ("p", "fy")}
AMPLITUDES = {"fx": 0.02, "fy": 0.02, "fz": 0.02, "p": 0.01, "q": 0.01, "r": 0.01}


@dataclass(frozen=True)
class OmctPoint:
    """One test at one frequency: ``gain`` (output over input amplitude), ``phase_deg`` (the output's
    lead), ``guarded`` (share of the samples the guard changed: 0 where the algorithm alone ran)."""

    test: str
    omega: float
    gain: float
    phase_deg: float
    guarded: float


def fit_sine(t: np.ndarray, y: np.ndarray, omega: float) -> tuple[float, float]:
    """Amplitude and phase (rad) of ``y ~ A sin(omega t + phase) + c`` by least squares."""
    M = np.stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)], 1)
    a, b, _ = np.linalg.lstsq(M, y, rcond=None)[0]
    return float(math.hypot(a, b)), float(math.atan2(b, a))


def _attitude(machine, x: np.ndarray, which: str) -> np.ndarray:
    """The platform's pitch (nose up) or roll (right side down) in aircraft axes (docs/model.md)."""
    names = machine.dof_names
    if which == "theta":
        j = names.index("psi") if "psi" in names else names.index("pitch")
        return -x[:, j]
    j = names.index("phi") if "phi" in names else names.index("roll")
    return x[:, j]


def omct(params, algorithm: str = "classical", settings=None, mpc=None, tests=None, frequencies=None,
         amplitudes=None, rate: float = 200.0, settle_s: float = 20.0, fit_periods: int = 2
         ) -> list[OmctPoint]:
    """The frequency response of ``algorithm`` (``classical``, ``mpc``) on the machine of ``params``
    for ``tests`` (default all of :data:`TESTS`) at ``frequencies`` (rad/s, default the OMCT's)."""
    from ..machines import machine_for
    from .compare import cue_with, limiter_for
    from .flight import Flight

    tests = list(TESTS) if tests is None else list(tests)
    for name in tests:
        if name not in TESTS:
            raise ValueError(f"omct test {name!r}: expected one of {', '.join(TESTS)}")
    freqs = FREQUENCIES if frequencies is None else tuple(float(w) for w in frequencies)
    amps = dict(AMPLITUDES, **(amplitudes or {}))
    machine = machine_for(params)
    g = float(params.gravity)
    out = []
    limiter = limiter_for(params, settings) if algorithm == "classical" else None   # fitted once
    for name in tests:
        cin, cout = TESTS[name]
        A = float(amps[cin])
        for w in freqs:
            period = 2 * math.pi / w
            duration = max(settle_s, period) + fit_periods * period
            t = np.arange(0.0, duration, 1.0 / rate)
            u = np.zeros((t.size, 6))
            u[:, 2] = -g
            ramp = np.clip(t / min(period, 2.0), 0.0, 1.0)     # eased in, no step at t = 0
            ramp = ramp * ramp * (3 - 2 * ramp)
            u[:, _CH[cin]] += A * ramp * np.sin(w * t)
            res, _ = cue_with(algorithm, params, Flight(t, u[:, :3], u[:, 3:], f"omct {name}"), settings, mpc,
                              limiter)
            n = t.size                                      # the flight's samples (the tail follows)
            x, dx, ddx = res.x[:n], res.dx[:n], res.ddx[:n]
            if cout in ("theta", "phi"):
                y = _attitude(machine, x, cout)
            else:
                f_sim, w_sim = machine.cues(x, dx, ddx)
                y = np.concatenate([f_sim, w_sim], 1)[:, _CH[cout]]
            k = t >= t[-1] - fit_periods * period
            amp, ph = fit_sine(res.t[:n][k], y[k], w)
            guarded = 0.0 if res.guarded is None else float(np.mean(res.guarded[:n][k] != 0))
            out.append(OmctPoint(name, w, amp / A, math.degrees(math.remainder(ph, 2 * math.pi)), guarded))
    return out


def write_bode(points: list[OmctPoint], path, title: str = "") -> None:
    """Bode plots of the points, five tests a row: gain and phase against frequency (a test whose gain
    is zero everywhere, such as yaw on a machine without it, is marked as not rendered)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tests = list(dict.fromkeys(p.test for p in points))
    cols = min(5, len(tests))
    blocks = (len(tests) + cols - 1) // cols
    fig, axes = plt.subplots(2 * blocks, cols, figsize=(3.0 * cols, 4.4 * blocks), squeeze=False)
    for j, name in enumerate(tests):
        ag, ap = axes[2 * (j // cols), j % cols], axes[2 * (j // cols) + 1, j % cols]
        pts = [p for p in points if p.test == name]
        w = np.array([p.omega for p in pts])
        gain = np.array([p.gain for p in pts])
        cin, cout = TESTS[name]
        ag.set_title(f"{name}: {cout} / {cin}", fontsize=9)
        if gain.max() < 1e-9:
            ag.text(0.5, 0.5, "gain 0: not rendered\non this machine", ha="center", va="center",
                    transform=ag.transAxes, fontsize=9)
            ap.text(0.5, 0.5, "-", ha="center", va="center", transform=ap.transAxes)
            ag.set_xscale("log")
            ap.set_xscale("log")
        else:
            ph = np.unwrap(np.radians([p.phase_deg for p in pts]))   # from the lowest frequency up
            ph -= 2 * np.pi * np.round(np.median(ph) / (2 * np.pi))   # the curve's middle in (-180, 180]
            ag.loglog(w, gain, "o-", ms=3)
            ap.semilogx(w, np.degrees(ph), "o-", ms=3)
        ap.set_xlabel("frequency (rad/s)", fontsize=8)
        if j % cols == 0:
            ag.set_ylabel("gain (out / in)", fontsize=8)
            ap.set_ylabel("phase (deg)", fontsize=8)
        for a in (ag, ap):
            a.grid(True, which="both", alpha=0.3)
            a.tick_params(labelsize=7)
    for j in range(len(tests), blocks * cols):
        axes[2 * (j // cols), j % cols].axis("off")
        axes[2 * (j // cols) + 1, j % cols].axis("off")
    fig.suptitle((title or "cueing frequency response at the pilot's head (OMCT-style)")
                 + "\ngain in rad/s per rad/s, m/s² per m/s², rad per m/s² (tilt tests), m/s² per rad/s",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
