"""Tuning the cueing for a machine (motionbase.cueing.tune, ``motionbase tune``), judged against
references outside the tuner: an exhaustive scan of one knob, the user's own ``cue --compare`` on the
written TOML, the poses' finite differences against the machine's limits, and the search's
independence of the flights it holds out."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionbase.cueing import run_jsbsim
from motionbase.cueing.compare import compare_cueing
from motionbase.cueing.tune import GUARD_WEIGHT, Knob, TuneError, score_flight, tune
from motionbase.cueing.washout import CueingSettings, load_settings
from motionbase.machines import load_machine_params, machine_for
from motionbase.machines.rph3.kinematics import inverse_kinematics
from motionbase.motion import pose_differences

ROOT = Path(__file__).resolve().parents[1]
LIMITS = ROOT / "examples" / "limits.toml"
TIGHT = """# a machine nobody tuned for: short stroke, slow and weak legs
[legs]
length_range = [1.30, 1.70]
force_range = [-4000.0, 7000.0]
speed_max = 0.45
"""


@pytest.fixture(scope="module")
def flights():
    return {"doublet": run_jsbsim("c172_elevator_doublet", rate=50, end=25.0),
            "kick": run_jsbsim("rudder_kick", rate=50, end=25.0)}


@pytest.fixture(scope="module")
def tight(tmp_path_factory):
    p = tmp_path_factory.mktemp("tight") / "tight.toml"
    p.write_text(TIGHT)
    return p


@pytest.fixture(scope="module")
def gain_scan(flights):
    """The doublet's score over the default washout's for 31 specific-force gains evenly from 0.1 to 1
    (score_flight, tied to cue --compare's metric by a test below): the exhaustive reference."""
    from motionbase.cueing.washout import _workspace_limiter

    params = load_machine_params(LIMITS)
    lim = _workspace_limiter(params, CueingSettings())
    ref = score_flight(params, flights["doublet"], limiter=lim).total
    scan = [_objective(score_flight(params, flights["doublet"], "classical",
                                    CueingSettings(specific_force_gain=g),
                                    limiter=lim), ref) for g in np.linspace(0.1, 1.0, 31)]
    return ref, scan


def _objective(score, ref: float) -> float:
    """The tuner's objective of one flight's score, written out (tune's module docstring): the ratio to
    the default washout plus GUARD_WEIGHT times the share of samples the guard limited or braked."""
    return score.total / ref + GUARD_WEIGHT * score.held_share


def test_one_knob_reaches_the_minimum_an_exhaustive_scan_finds(flights, gain_scan):
    """The specific-force gain alone, on the doublet (two minima, at both ends of the range): the tuner's
    best within 0.5 % of the best of 31 settings scanned evenly."""
    params = load_machine_params(LIMITS)
    fl = {"doublet": flights["doublet"]}
    knob = Knob("specific_force.gain", 0.1, 1.0)
    res = tune(params, fl, "classical", trials=25, knobs=(knob,), seed=1)
    ref, scan = gain_scan
    best = _objective(res.scores["doublet"]["tuned"], ref)
    assert best <= min(scan) * 1.005, (best, min(scan), res.best)
    assert min(scan) < 0.99   # the default is not already the best: the search had something to find
    # the first trial is the starting setting: the default washout, its ratio 1 and its own guard penalty
    assert res.history[0] == pytest.approx(_objective(res.scores["doublet"]["start"], ref))


def test_two_processes_reach_the_scan_minimum_and_repeat_their_trials(flights, gain_scan):
    """jobs = 2 (trials scored two at a time in spawned processes): the same search reaches the
    exhaustive scan's minimum as well, every trial's objective is the score of its gain as this
    process computes it (nothing carried from one trial to the next in a worker), and a second run with
    the same seed gives the same trials."""
    params = load_machine_params(LIMITS)
    fl = {"doublet": flights["doublet"]}
    knob = Knob("specific_force.gain", 0.1, 1.0)
    a = tune(params, fl, "classical", trials=24, knobs=(knob,), seed=1, jobs=2)
    ref, scan = gain_scan
    assert _objective(a.scores["doublet"]["tuned"], ref) <= min(scan) * 1.005, (a.best, min(scan))
    assert len(a.history) == 24
    assert a.history[0] == pytest.approx(_objective(a.scores["doublet"]["start"], ref))
    g = a.best["specific_force.gain"]
    own = score_flight(params, fl["doublet"], "classical", CueingSettings(specific_force_gain=g))
    assert min(a.history) == pytest.approx(_objective(own, ref), rel=1e-12)
    b = tune(params, fl, "classical", trials=24, knobs=(knob,), seed=1, jobs=2)
    assert b.history == a.history and b.best == a.best
    with pytest.raises(TuneError, match="jobs must be"):
        tune(params, fl, trials=2, jobs=0)


def test_held_out_flights_do_not_steer_the_search(flights):
    """With the same seed the search finds the same setting whether a flight is held out or not there
    at all: a held-out flight is scored, never tuned on."""
    params = load_machine_params(LIMITS)
    knobs = (Knob("specific_force.gain", 0.2, 1.0), Knob("rotation.omega", 0.2, 3.0, True))
    a = tune(params, {"doublet": flights["doublet"]}, trials=8, knobs=knobs, seed=3)
    b = tune(params, {"doublet": flights["doublet"]}, trials=8, knobs=knobs, seed=3,
             held_out={"kick": flights["kick"]})
    assert a.best == b.best and a.history == b.history
    assert set(b.summary()) == {"tuning", "held_out"}
    with pytest.raises(TuneError, match="both tuned on and held out"):
        tune(params, {"doublet": flights["doublet"]}, trials=2, held_out={"doublet": flights["doublet"]})


def test_every_tuned_motion_keeps_the_machines_limits(flights, tight):
    """On the short, slow machine: the tuned washout's motion on both flights, judged from the poses
    alone (second and third differences) against [motion] and by the leg speeds against speed_max."""
    params = load_machine_params(tight)
    m = machine_for(params)
    res = tune(params, flights, trials=6, seed=0)
    from motionbase.cueing.washout import cue_flight

    for fl in flights.values():
        r = cue_flight(params, fl, res.settings)
        acc, jerk = pose_differences(r.t, r.x)
        assert np.all(np.abs(acc).max(0) <= 1.05 * m.acceleration_max)
        assert np.all(np.abs(jerk).max(0) <= 1.05 * m.jerk_max)
        legs = inverse_kinematics(params, r.x).q
        assert np.abs(np.diff(legs, axis=0) / np.diff(r.t)[:, None]).max() <= 0.45 * 1.02
        assert legs.min() >= 1.30 - 1e-9 and legs.max() <= 1.70 + 1e-9


def test_cli_writes_a_toml_cue_takes_and_resumes_its_journal(tmp_path, flights):
    """tune writes the settings; cue --compare on them (the user's path, another process) gives the
    summed perceived error tune reported for the flight; a resumed journal keeps its trials and goes on
    to the new count (in two processes, --jobs 2); another tuning refused on that journal; bad input exit 2
    with one line."""
    csv = tmp_path / "doublet.csv"
    from motionbase.cueing.flight import write_flight_csv

    write_flight_csv(csv, flights["doublet"])
    base = [sys.executable, "-m", "motionbase", "tune", "--params", str(LIMITS), "--flights", str(csv),
            "--rate", "50", "--study", str(tmp_path / "s.journal"), "--output", str(tmp_path / "t.toml"),
            "--report", str(tmp_path / "rep")]
    r = subprocess.run(base + ["--trials", "4"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    r = subprocess.run(base + ["--trials", "7", "--resume", "--jobs", "2"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "rep" / "tune.json").read_text())
    assert doc["trials"] == 7 and doc["trials_this_run"] == 3 and doc["resumed"]
    assert len(doc["objective_per_trial"]) == 7
    assert (tmp_path / "rep" / "tune.png").stat().st_size > 10_000
    tuned = load_settings(tmp_path / "t.toml")
    for k, v in doc["best"].items():
        section, _, key = k.partition(".")
        assert getattr(tuned, f"{section}_{key}") == pytest.approx(v)
    c = subprocess.run([sys.executable, "-m", "motionbase", "cue", "--input", str(csv), "--rate", "50",
                        "--params", str(LIMITS), "--cueing", str(tmp_path / "t.toml"), "--compare",
                        "classical", "--report", str(tmp_path / "cmp")], capture_output=True, text=True,
                       timeout=600)
    assert c.returncode == 0, c.stderr
    got = json.loads((tmp_path / "cmp" / "comparison.json").read_text())["algorithms"]
    got = got["classical"]["total_error"]
    assert got == pytest.approx(doc["flights"]["doublet"]["tuned"]["total"], rel=1e-6)
    other = [a if a != str(csv) else f"{csv},rudder_kick" for a in base]
    r = subprocess.run(other + ["--trials", "8", "--resume"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "holds another tuning" in r.stderr and len(r.stderr.splitlines()) == 1
    r = subprocess.run(base[:-4] + ["--output", str(tmp_path / "t.txt")], capture_output=True, text=True)
    assert r.returncode == 2 and "name the file *.toml" in r.stderr
    r = subprocess.run(base[:-4] + ["--output", str(tmp_path / "u.toml"), "--jobs", "0"], capture_output=True,
                       text=True)
    assert r.returncode == 2 and "--jobs must be >= 1" in r.stderr and len(r.stderr.splitlines()) == 1


def test_score_is_the_comparisons_perceived_error(flights):
    """The tuner's score of the default washout is cue --compare's total on the same flight (the tuner
    reuses the fitted limiter and skips the comparison's limit margins: the score must not change)."""
    params = load_machine_params(LIMITS)
    s = score_flight(params, flights["kick"])
    ref = compare_cueing(params, flights["kick"], ("classical",))[0]["classical"]["total_error"]
    assert s.total == pytest.approx(ref, rel=1e-12)
    assert 0.0 <= s.guard_share <= 1.0 and set(s.channels) == {"fx", "fy", "fz", "p", "q", "r"}


def test_mpc_tuning_with_the_adaptive_prediction_tunes_its_fit_and_cue_reads_it_back(tmp_path, flights):
    """tune --algorithm mpc from an [mpc] table with prediction = "adaptive" (its lag and window off
    their defaults) searches the fit's lag and window beside the weights, and the TOML it writes gives,
    through the user's own ``cue --compare mpc`` in another process, the summed perceived error tune
    reported; from the constant prediction those two knobs are not searched."""
    from motionbase.cueing.mpc import MPCSettings, load_mpc_settings
    from motionbase.cueing.tune import ADAPTIVE_KNOBS, tuned_toml

    params = load_machine_params(LIMITS)
    doublet = {"doublet": flights["doublet"]}
    start = MPCSettings(prediction="adaptive", prediction_lag=0.5, prediction_window=3.0)
    res = tune(params, doublet, "mpc", trials=3, mpc=start, seed=2)
    assert {k.key for k in ADAPTIVE_KNOBS} <= set(res.best)
    toml = tmp_path / "mpc.toml"
    toml.write_text(tuned_toml(res))
    back = load_mpc_settings(toml)
    assert back.prediction == "adaptive"
    assert back.prediction_lag == pytest.approx(res.best["mpc.prediction_lag"])
    assert back.prediction_window == pytest.approx(res.best["mpc.prediction_window"])
    csv = tmp_path / "doublet.csv"
    from motionbase.cueing.flight import write_flight_csv

    write_flight_csv(csv, flights["doublet"])
    c = subprocess.run([sys.executable, "-m", "motionbase", "cue", "--input", str(csv), "--rate", "50",
                        "--params", str(LIMITS), "--cueing", str(toml), "--compare", "mpc", "--report",
                        str(tmp_path / "cmp")], capture_output=True, text=True, timeout=600)
    assert c.returncode == 0, c.stderr
    got = json.loads((tmp_path / "cmp" / "comparison.json").read_text())["algorithms"]["mpc"]["total_error"]
    assert got == pytest.approx(res.scores["doublet"]["tuned"].total, rel=1e-6)
    plain = tune(params, doublet, "mpc", trials=1)
    assert not {k.key for k in ADAPTIVE_KNOBS} & set(plain.best)


def test_a_script_without_the_main_guard_gets_an_error_not_a_hang(tmp_path):
    """tune(jobs=2) from a script with no ``if __name__ == "__main__":``: each spawned process imports the
    script again and dies starting; the call ends with a TuneError that names the guard."""
    script = tmp_path / "unguarded.py"
    script.write_text(
        "from motionbase.cueing import run_jsbsim\n"
        "from motionbase.cueing.tune import Knob, tune\n"
        "from motionbase.machines import load_machine_params\n"
        f"params = load_machine_params({str(LIMITS)!r})\n"
        "fl = {'doublet': run_jsbsim('c172_elevator_doublet', rate=50, end=5.0)}\n"
        "tune(params, fl, trials=4, knobs=(Knob('specific_force.gain', 0.1, 1.0),), jobs=2)\n")
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert r.returncode != 0
    assert "TuneError: a tuning process died" in r.stderr and "__main__" in r.stderr.splitlines()[-1]
