"""The cueing fits the machine it runs on (issue 51): on the shipped files of the three machines and a
seeded family of each machine's files drawn over stated ranges (strokes 0.3 to 0.6 m, radii, heights,
crank and rod lengths within 20 % of the shipped files', not tuned by hand), the
classical washout with the default and the driving cueing keeps itself inside the workspace so that the
guard is a net, never feels worse than the platform held still, and turns no faster than its own
tilt-rate limit outside the cues' onsets. Judged from the written (guarded) poses alone, the legs by the
machine's own inverse kinematics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
DRIVING = ROOT / "examples" / "driving.toml"

#: the criteria of the issue's "Done when"
ACTED_MAX = 0.01       # the guard limited or braked at most this share of the samples
NEAR_SHARE_MAX = 0.02  # a leg within NEAR of a stroke end on at most this share of the samples
NEAR = 0.03            # of the stroke
HELD_MAX_S = 0.5       # never held near an end, every leg slower than 1 mm/s, for longer
TILT_RATE_MAX = 1.05   # the tilt-rate ratio (tilt_rate_ratio): the limit, and 5 % for the differences


def tilt_rate_ratio(t, x, axes, omega_in, settings, onset: float) -> float:
    """How fast the platform rolls and pitches against what its cueing lets it, at its worst: the largest
    over the samples of ``|rate| / (r + onset G M(t))``, ``rate`` the roll and pitch rates of the poses
    ``x`` (their differences), ``r`` the cueing's ``tilt.rate_limit_deg``, ``G`` its ``rate.gain`` and
    ``M(t)`` the vehicle's largest roll or pitch rate over the onsets' wash-back time
    (``2 / rotation.omega``) before ``t``. Outside the onsets (``M`` below the thresholds) the bound is
    the tilt-rate limit; in an onset, the onset's own rate on top (``onset`` 1), or half of it again on
    the written poses (``onset`` 1.5: what the guard's jerk-limited tracking of a sharp onset adds). A
    tilt, a washout's return or a limiter's release faster than the tilt-rate limit makes it exceed 1."""
    rate = np.abs(np.gradient(x[:, list(axes)], t, axis=0)).max(1)
    w = np.abs(omega_in[:, :2]).max(1)
    k = max(1, int(round(2.0 / settings.rotation_omega / float(t[1] - t[0]))))
    M = np.lib.stride_tricks.sliding_window_view(np.concatenate([np.zeros(k - 1), w]), k).max(1)
    return float(np.max(rate / (math.radians(settings.tilt_rate_limit_deg) + onset * settings.rate_gain * M)))


def judge(params, flight, settings, limiter=None) -> dict:
    """The case cued by the machine's classical washout, then the guard: the share of samples the guard
    limited or braked (``acted``), the share with a leg within 3 % of a stroke end (``near``), the
    longest stretch held there at rest (``held_s``), the summed perceived error of the motion and of the
    platform held still (``error``, ``still``), the tilt-rate ratio of the written poses (``tilt``) and
    of the motion the cueing asked of the guard (``tilt_asked``; both with half an onset's rate again, the
    jerk-limited rounding of a sharp onset: the cueing's shaper does it now, before the guard, so the guard
    passes the motion; outside the onsets the bound is the tilt-rate limit alone for both), and of the
    washout's own motion before its limiter and shapers (``tilt_washout``, with the onset's rate alone)."""
    from motionbase.cueing.compare import cue_with
    from motionbase.cueing.report import perceived_error
    from motionbase.machines import machine_for, part

    m = machine_for(params)
    res, _ = cue_with("classical", params, flight, settings, limiter=limiter)
    thr, n = settings.thresholds, res.tail_from
    f_sim, w_sim = m.cues(res.x, res.dx, res.ddx)
    err = perceived_error(res.t, res.f_in, res.omega_in, f_sim, w_sim, thr, n, params.gravity)[0].sum()
    x0 = np.broadcast_to(np.asarray(m.neutral, float), res.x.shape)
    f0, w0 = m.cues(x0, np.zeros_like(x0), np.zeros_like(x0))
    still = perceived_error(res.t, res.f_in, res.omega_in, f0, w0, thr, n, params.gravity)[0].sum()
    Q = part(params, "cueing").margins(params, res.x, res.dx, res.ddx)["q"]
    lo, hi = m.stroke
    near = (((Q - lo) < NEAR * (hi - lo)) | ((hi - Q) < NEAR * (hi - lo))).any(1)
    rest = near & (np.abs(np.gradient(Q, res.t, axis=0)).max(1) < 1e-3)
    run = longest = 0
    for r in rest:
        run = run + 1 if r else 0
        longest = max(longest, run)
    codes = np.bincount(res.guarded, minlength=5)
    axes = [m.dof_names.index(a) for a in m.dof_names if a in ("roll", "pitch", "phi", "psi")]
    return {"acted": float(codes[2] + codes[3]) / res.t.size, "near": float(near.mean()),
            "held_s": longest * float(res.t[1] - res.t[0]), "error": float(err), "still": float(still),
            "tilt": tilt_rate_ratio(res.t, res.x, axes, res.omega_in, settings, 1.5),
            "tilt_asked": tilt_rate_ratio(res.t, res.asked[:, :m.n_dof], axes, res.omega_in, settings, 1.5),
            "tilt_washout": tilt_rate_ratio(res.t, res.command[:, :m.n_dof], axes, res.omega_in, settings,
                                            1.0)}


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def stewart_family(rng: np.random.Generator, folder: Path, k: int) -> Path:
    """A 6-UPS file: base and platform radii and the neutral height within +-20 % of
    examples/stewart.toml's, a stroke of 0.3 to 0.6 m centred on the neutral leg length."""
    from motionbase.machines.stewart6 import StewartParameters
    from motionbase.machines.stewart6.kinematics import legs_batch

    rb, rp, z = 1.0 * rng.uniform(0.8, 1.2), 0.52 * rng.uniform(0.8, 1.2), 1.0 * rng.uniform(0.8, 1.2)
    stroke = rng.uniform(0.3, 0.6)
    sp = StewartParameters(base_radius=rb, platform_radius=rp, base_half_angle_deg=7.0,
                           platform_half_angle_deg=12.0, heave_range=(0.6 * z, 1.4 * z))
    q0 = float(legs_batch(sp, np.array([[0.0, 0.0, z, 0.0, 0.0, 0.0]]))[3].mean())
    return _write(folder / f"stewart_{k}.toml", f'''machine = "stewart6"
[geometry]
base_radius = {rb}
platform_radius = {rp}
base_half_angle_deg = 7.0
platform_half_angle_deg = 12.0
heave_range = [{0.6 * z}, {1.4 * z}]
neutral = [0.0, 0.0, {z}, 0.0, 0.0, 0.0]
[legs]
length_range = [{q0 - stroke / 2}, {q0 + stroke / 2}]
force_range = [-12000.0, 15000.0]
speed_max = 0.6
diameter = 0.12
''')


def paper_family(rng: np.random.Generator, folder: Path, k: int) -> Path:
    """A file of the paper's machine: the base and platform sides and the neutral height within +-20 % of
    examples/limits.toml's (the defaults: 2.0 m, 1.0 m, 1.2 m in a heave range of 1.0 to 1.4 m), a stroke
    of 0.3 to 0.6 m centred on the neutral leg length, limits.toml's other limits."""
    from motionbase import Parameters
    from motionbase.machines import part

    sb, s_p, z = 2.0 * rng.uniform(0.8, 1.2), 1.0 * rng.uniform(0.8, 1.2), 1.2 * rng.uniform(0.8, 1.2)
    stroke = rng.uniform(0.3, 0.6)
    p = Parameters(base_side=sb, platform_side=s_p, heave_range=np.array([z - 0.2, z + 0.2]))
    x0 = np.array([[z, 0.0, 0.0]])
    q0 = float(part(p, "cueing").margins(p, x0, 0 * x0, 0 * x0)["q"].mean())
    return _write(folder / f"paper_{k}.toml", f'''[geometry]
base_side = {sb}
platform_side = {s_p}
heave_range = [{z - 0.2}, {z + 0.2}]
[legs]
length_range = [{q0 - stroke / 2}, {q0 + stroke / 2}]
force_range = [-12000.0, 15000.0]
speed_max = 0.8
diameter = 0.12
[joints]
base_cone_deg = 50.0
platform_cone_deg = 70.0
''')


def rotary_family(rng: np.random.Generator, folder: Path, k: int) -> Path:
    """A rotary6 file: examples/rotary.toml with its pivot and joint radii and its crank and rod lengths
    each times U(0.8, 1.2), the heave range +-0.4 crank lengths about the height where the cranks are
    level (as the shipped file's), its masses and limits."""
    import tomllib

    from motionbase.params import dict_to_toml

    data = tomllib.loads((ROOT / "examples" / "rotary.toml").read_text())
    g = data["geometry"]
    for key in ("base_radius", "platform_radius", "crank_length", "rod_length"):
        g[key] = g[key] * rng.uniform(0.8, 1.2)
    a, s = g["crank_length"], g["rod_length"]
    gb, gp = math.radians(g["base_half_angle_deg"]), math.radians(g["platform_half_angle_deg"])
    pivot = g["base_radius"] * np.array([math.cos(-gb), math.sin(-gb)])
    arm = a * np.array([math.cos(-gb - math.pi / 2), math.sin(-gb - math.pi / 2)])   # the crank level
    joint = g["platform_radius"] * np.array([math.cos(gp - math.pi / 3), math.sin(gp - math.pi / 3)])
    h0 = math.sqrt(s * s - float(np.sum((joint - pivot - arm) ** 2)))    # |A - c| = s, the cranks level
    g["heave_range"] = [h0 - 0.4 * a, h0 + 0.4 * a]
    return _write(folder / f"rotary_{k}.toml", dict_to_toml(data, f"the cueing fit's rotary family ({k})"))


def _failures(judged: dict) -> list[str]:
    """The criteria a judged case breaks (``judge``'s keys), by name."""
    bad = []
    if judged["acted"] > ACTED_MAX:
        bad.append(f"guard limited or braked {judged['acted']:.2%}")
    if judged["near"] > NEAR_SHARE_MAX:
        bad.append(f"a leg near a stroke end on {judged['near']:.2%}")
    if judged["held_s"] > HELD_MAX_S:
        bad.append(f"held near an end {judged['held_s']:.2f} s")
    if not judged["error"] < judged["still"]:
        bad.append(f"perceived error {judged['error']:.2f} against {judged['still']:.2f} held still")
    if max(judged["tilt"], judged["tilt_asked"], judged["tilt_washout"]) > TILT_RATE_MAX:
        bad.append(f"tilt-rate ratio {judged['tilt']:.2f} (asked {judged['tilt_asked']:.2f}, the washout's "
                   f"own {judged['tilt_washout']:.2f})")
    return bad


@pytest.fixture(scope="module")
def drive_cases(drives):
    """The vehicle model's three drives at 100 Hz, each with the default and the driving cueing."""
    from motionbase.cueing.flight import Flight
    from motionbase.cueing.washout import load_settings

    out = {}
    for name in ("braking", "circle", "lane-change"):
        d = drives[name]
        flight = Flight(d.t, d.f, d.omega, name, vehicle="car").resampled(100)
        out[name] = (flight, load_settings(None))
        out[f"{name}, driving"] = (flight, load_settings(DRIVING))
    return out


def _check(path: Path, cases: dict) -> list[str]:
    from motionbase.cueing.compare import limiter_for
    from motionbase.machines import load_machine_params

    params = load_machine_params(path)
    limiters = {}
    bad = []
    for name, (flight, settings) in cases.items():
        key = (settings.limits_margin, settings.limits_knee, settings.limiter_degree)
        if key not in limiters:   # the paper's machine's fitted limiter, once per machine (about 1 s)
            limiters[key] = limiter_for(params, settings)
        judged = judge(params, flight, settings, limiters[key])
        bad += [f"{path.name}, {name}: {b}" for b in _failures(judged)]
    return bad


@pytest.mark.parametrize("machine", ["limits.toml", "stewart.toml", "rotary.toml"])
def test_the_cueing_fits_the_shipped_machines(machine, drive_cases):
    """The shipped files (the rotary hexapod's too), the three drives with both cueings and a minute of the
    JSBSim take-off."""
    from motionbase.cueing.flight import run_jsbsim
    from motionbase.cueing.washout import load_settings

    cases = dict(drive_cases)
    cases["take-off"] = (run_jsbsim("c172_takeoff_climb_turn", rate=100, end=60), load_settings(None))
    assert _check(ROOT / "examples" / machine, cases) == []


@pytest.mark.parametrize("kind", ["paper", "stewart", "rotary"])
def test_the_cueing_fits_a_seeded_family_of_machines(kind, drive_cases, tmp_path):
    """Three machine files of each kind drawn by a seeded generator over the ranges of
    :func:`paper_family`, :func:`stewart_family` and :func:`rotary_family`, the three drives with both
    cueings."""
    draw = {"paper": paper_family, "stewart": stewart_family, "rotary": rotary_family}[kind]
    rng = np.random.default_rng(51)
    bad = []
    for k in range(3):
        bad += _check(draw(rng, tmp_path, k), drive_cases)
    assert bad == []


def test_the_tilt_rate_ratio_sees_a_tilt_faster_than_its_limit():
    """The measure itself: a platform that tilts at the limit scores 1, twice as fast 2, and an onset's
    own rate is allowed on top while the vehicle rotates (and only then)."""
    from motionbase.cueing.washout import load_settings

    s = load_settings(None)
    t = np.arange(0.0, 10.0, 0.01)
    r = math.radians(s.tilt_rate_limit_deg)
    x = np.zeros((t.size, 3))
    x[:, 1] = r * t
    still = np.zeros((t.size, 3))
    assert tilt_rate_ratio(t, x, (1, 2), still, s, 1.0) == pytest.approx(1.0)
    assert tilt_rate_ratio(t, 2 * x, (1, 2), still, s, 1.0) == pytest.approx(2.0)
    rolling = still.copy()
    rolling[:, 0] = 2 * r / s.rate_gain   # the vehicle rolls: its onset may add G times its rate
    assert tilt_rate_ratio(t, 3 * x, (1, 2), rolling, s, 1.0) == pytest.approx(1.0)
