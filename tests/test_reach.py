"""The workspace limiter of the six-axis washout (motionbase.cueing.reach) makes the guard a net: on the
Stewart platform the cued take-off and the vehicle model's drives (default and driving cueing) are
limited or braked by the guard on at most 1 % of the samples, no leg comes within 3 % of a stroke end
on more than 2 %, the platform is never held there at rest, and the perceived error is at most 5 %
worse than without the limiter. Judged from the guarded poses alone, the legs by the closed-form
inverse kinematics (another route than the kernel the limiter asks), on the shipped file and on a
seeded family of machines not tuned by hand."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_cueing_fit import stewart_family

from motionbase.cueing.compare import perceived_error
from motionbase.cueing.flight import Flight
from motionbase.cueing.washout import load_settings
from motionbase.cueing.washout6 import cue_flight6
from motionbase.machines import load_machine_params, machine_for
from motionbase.machines.stewart6.kinematics import legs_batch

ROOT = Path(__file__).resolve().parents[1]


def _judge(sp, flight, settings):
    """(limited + braked share, near-end share, longest rest near an end (s), error, error without)."""
    m = machine_for(sp)
    out = {}
    for reach in (True, False):
        res = cue_flight6(sp, flight, settings, reach=reach)
        f_sim, w_sim = m.cues(res.x, res.dx, res.ddx)
        e, _, _ = perceived_error(res.t, res.f_in, res.omega_in, f_sim, w_sim, settings.thresholds,
                                  res.tail_from)
        out[reach] = (res, float(e.sum()))
    res, err = out[True]
    lo, hi = m.stroke
    Q = legs_batch(sp, res.x)[3]
    near = (((Q - lo) < 0.03 * (hi - lo)) | ((hi - Q) < 0.03 * (hi - lo))).any(1)
    slow = np.abs(np.gradient(Q, res.t, axis=0)).max(1) < 1e-3
    run = longest = 0
    for held in near & slow:
        run = run + 1 if held else 0
        longest = max(longest, run)
    codes = np.bincount(res.guarded, minlength=5)
    acted = (codes[2] + codes[3]) / len(res.t)
    return acted, near.mean(), longest * (res.t[1] - res.t[0]), err, out[False][1]


@pytest.fixture(scope="module")
def cases(drives):
    from motionbase.cueing.flight import run_jsbsim

    out = {"take-off": (run_jsbsim("c172_takeoff_climb_turn", rate=100, end=120), None)}
    for name in ("braking", "circle"):
        d = drives[name]
        flight = Flight(d.t, d.f, d.omega, name).resampled(100)
        out[name] = (flight, None)
        out[f"{name}, driving"] = (flight, ROOT / "examples" / "driving.toml")
    return out


@pytest.mark.slow
def test_the_guard_is_a_net_on_the_shipped_stewart_platform(cases):
    sp = load_machine_params(ROOT / "examples" / "stewart.toml")
    for name, (flight, cfg) in cases.items():
        acted, near, held, err, before = _judge(sp, flight, load_settings(cfg))
        assert acted <= 0.01 and near <= 0.02 and held <= 0.5, (name, acted, near, held)
        assert err <= 1.05 * before, (name, err, before)


@pytest.mark.slow
def test_the_guard_is_a_net_on_a_seeded_family_of_machines(cases, tmp_path):
    rng = np.random.default_rng(51)
    for k in range(3):
        sp = load_machine_params(stewart_family(rng, tmp_path, k))
        for name in ("take-off", "circle, driving"):
            flight, cfg = cases[name]
            acted, near, held, err, before = _judge(sp, flight, load_settings(cfg))
            assert acted <= 0.01 and near <= 0.02 and held <= 0.5, (k, name, acted, near, held)
            assert err <= 1.05 * before, (k, name, err, before)


def test_the_limiter_pulls_a_pose_inside_and_passes_one_well_inside():
    """Poses far beyond the strokes come back inside every stroke (closed-form legs) with 3 % to
    spare; a pose below the knee passes bit for bit, its rates too."""
    from motionbase.cueing.washout6 import reach_limiter

    sp = load_machine_params(ROOT / "examples" / "stewart.toml")
    m = machine_for(sp)
    lim = reach_limiter(m, load_settings(None))
    lo, hi = m.stroke
    rng = np.random.default_rng(3)
    xn = np.array(m.neutral)
    for _ in range(50):
        x = xn + rng.normal(0, 1, 6) * np.array([0.5, 0.5, 0.3, 0.5, 0.5, 0.5])
        y, _, _ = lim.apply(x, np.zeros(6), np.zeros(6))
        q = legs_batch(sp, y[None])[3][0]
        assert q.min() >= lo + 0.03 * (hi - lo) - 1e-9 and q.max() <= hi - 0.03 * (hi - lo) + 1e-9
    x = xn + np.array([0.01, 0.0, 0.005, 0.01, 0.0, 0.0])
    dx = np.array([0.01, 0.02, 0.0, 0.0, 0.01, 0.0])
    y, dy, ddy = lim.apply(x, dx, dx)
    assert np.array_equal(y, x) and np.array_equal(dy, dx) and np.array_equal(ddy, dx)
