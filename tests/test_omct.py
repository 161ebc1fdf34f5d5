"""The OMCT-style frequency response (motionbase.cueing.omct) of the classical washout on the paper's
machine against the washout's own transfer functions, written out by hand from its filters (an analytic
reference: below every limit the chain is linear): input smoothing, gains, the rotation and heave
high-passes, the tilt's low-pass, its turning with the demand (a describing function) and its tracking
loops, the rigid-body kinematics at the head 0.9 m above
the platform's centre, the two-sample mean in front of the smoothing ((1 + z^-1) / 2) and the zero-order
hold of the offline cueing (the input held over each step). To 1 % in gain and 1 deg in phase at the
OMCT's frequencies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motionbase.cueing.omct import FREQUENCIES, TESTS, fit_sine, omct, write_bode
from motionbase.cueing.washout import CueingSettings
from motionbase.params import Parameters

RATE = 200.0
OMEGAS = [FREQUENCIES[k] for k in (0, 3, 6, 9, 11)]   # 0.1, 0.40, 1.58, 6.31, 15.85 rad/s


def tilt_response(w: float, s_: CueingSettings, turn: float = 0.1, loops: float = 4.0,
                  n: int = 8192) -> complex:
    """The tilt's response at ``w`` to a unit sine of demand, by the rule the washout's documentation
    states (written out here, not called): the low-pass ``wt^2 / (s^2 + 2 zt wt s + wt^2)`` gives ``a``;
    the tilt aims at ``a sigma(b / a)``, ``b`` the demand now and ``sigma`` the ramp from 0 at ``b = 0``
    to 1 at ``b = a`` and on to ``1 + turn``, its corners rounded over ``turn`` by parabolas (the
    low-pass delays a rise, never a fall); its fundamental by quadrature over one period (the
    describing function: the rule scales with the amplitude, so any amplitude gives it); then the
    tracking loops below their bounds, rate ``k``, acceleration ``loops k``, jerk ``loops^2 k``
    (``k`` = ``tilt.tracking``): ``loops^3 k^3 / (s^3 + loops^2 k s^2 + loops^3 k^2 s + loops^3 k^3)``."""
    s = 1j * w
    wt, zt, k = s_.tilt_omega, s_.tilt_zeta, s_.tilt_tracking
    lp = wt * wt / (s * s + 2 * zt * wt * s + wt * wt)
    th = 2 * np.pi * np.arange(n) / n
    b = np.sin(th)
    a = abs(lp) * np.sin(th + np.angle(lp))

    def relu(x):
        return np.where(x <= -turn, 0.0, np.where(x >= turn, x, (x + turn) ** 2 / (4 * turn)))

    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(a != 0, b / a, 0.0)
    target = a * (relu(z) - relu(z - 1 - turn))
    fundamental = 2j * np.mean(target * np.exp(-1j * th))   # x = Im(C e^{i th}) -> C
    L, K = loops, k
    track = L**3 * K**3 / (s**3 + L * L * K * s * s + L**3 * K * K * s + L**3 * K**3)
    return complex(fundamental * track)


def reference(test: str, w: float, s_: CueingSettings, g: float, h: float) -> complex:
    """The washout's transfer function for ``test`` at ``w`` rad/s, by hand (module docstring)."""
    s = 1j * w
    wp = 2 * math.pi * s_.input_smoothing_hz
    L = wp ** 2 / (s * s + 2 * math.sqrt(0.5) * wp * s + wp ** 2)
    T = 1 / RATE
    zoh = (1 - np.exp(-s * T)) / (s * T)
    mean2 = (1 + np.exp(-s * T)) / 2
    wr, zr = s_.rotation_omega, s_.rotation_zeta
    hp_rot = s * s / (s * s + 2 * zr * wr * s + wr * wr)
    wh, zh, wb = s_.heave_omega, s_.heave_zeta, s_.heave_omega_b
    hp_heave = s ** 3 / ((s * s + 2 * zh * wh * s + wh * wh) * (s + wb))
    tilt = s_.tilt_gain * tilt_response(w, s_) / g
    head_x = g - h * s * s          # fx at the head per rad of nose-up pitch; -(...) per rad of roll for fy
    onset = s_.rate_gain * hp_rot / s   # attitude per rate input, through the rotation channel
    H = {"q": s_.rate_gain * hp_rot, "p": s_.rate_gain * hp_rot, "r": 0.0,
         "fz": s_.specific_force_gain * hp_heave, "fx-theta": tilt, "fy-phi": -tilt,
         "fx": head_x * tilt, "fy": head_x * tilt, "q-fx": head_x * onset, "p-fy": -head_x * onset}[test]
    return H * L * zoh * mean2


@pytest.fixture(scope="module")
def points():
    return omct(Parameters(), tests=[t for t in TESTS if t != "r"] + ["r"], frequencies=OMEGAS, rate=RATE)


def test_classical_washout_matches_its_transfer_functions(points):
    p = Parameters()
    s_ = CueingSettings()
    h = float(p.head[2]) if hasattr(p, "head") else 0.9
    worst_gain = worst_phase = 0.0
    for pt in points:
        assert pt.guarded == 0.0, pt           # the algorithm alone: no limit reached
        H = reference(pt.test, pt.omega, s_, p.gravity, h)
        if pt.test == "r":                     # no yaw on this machine
            assert pt.gain < 1e-9
            continue
        g_ref, ph_ref = abs(H), math.degrees(np.angle(H))
        rel = abs(pt.gain / g_ref - 1)
        dph = abs(math.remainder(pt.phase_deg - ph_ref, 360))
        worst_gain, worst_phase = max(worst_gain, rel), max(worst_phase, dph)
        assert rel < 0.01 and dph < 1.0, (pt, g_ref, ph_ref)
    print(f"worst gain error {100 * worst_gain:.3f} %, phase {worst_phase:.3f} deg")


def test_fit_sine_by_hand():
    t = np.linspace(0, 10, 2001)
    a, ph = fit_sine(t, 0.3 * np.sin(2.0 * t + 0.4) + 5.0, 2.0)
    assert abs(a - 0.3) < 1e-12 and abs(ph - 0.4) < 1e-12


def test_bode_plot_is_written(tmp_path, points):
    path = tmp_path / "bode.png"
    write_bode(points, path)
    assert path.stat().st_size > 10_000


def test_an_unknown_test_is_refused():
    with pytest.raises(ValueError, match="omct test 'yaw'"):
        omct(Parameters(), tests=["yaw"])


def test_cli_refuses_bad_tests_and_amplitudes_before_any_work(tmp_path, capsys):
    from motionbase.cli import main

    assert main(["omct", "--output", str(tmp_path / "o"), "--tests", "yaw"]) == 2
    assert "--tests: 'yaw'" in capsys.readouterr().err
    assert main(["omct", "--output", str(tmp_path / "o"), "--amplitude", "q=-1"]) == 2
    assert "--amplitude 'q=-1'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
