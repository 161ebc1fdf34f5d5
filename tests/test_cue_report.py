"""``cue --report`` is one report on every machine (issue 51): the same files, the same columns (by the
machine's own DOF names), the same JSON keys, read here by the same code for the paper's machine
(``examples/limits.toml``) and the Stewart platform (``examples/stewart.toml``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from motionbase.cli import main
from motionbase.cueing.flight import Flight, level_flight, load_flight_csv, write_flight_csv
from motionbase.tables import read_csv_columns

ROOT = Path(__file__).resolve().parents[1]
MACHINES = {"paper": ROOT / "examples" / "limits.toml", "stewart": ROOT / "examples" / "stewart.toml"}
FILES = {"metrics.json", "specific_force.png", "rates.png", "platform_motion.png", "leg_forces.png"}
GUARD = {"passed", "tracked", "limited", "braked", "override", "samples", "limited_or_braked_share",
         "longest_braked_s", "warning"}
CHANNELS = ("fx", "fy", "fz", "p", "q", "r")


@pytest.fixture(scope="module")
def flight_csv(tmp_path_factory):
    """Surge, sway and roll pulses and a yaw-rate pulse over 8 s at 50 Hz."""
    fl = level_flight(8.0, 50.0)
    f, w = fl.f.copy(), fl.omega.copy()
    f[fl.t > 1, 0] += 2.0
    f[(fl.t > 2) & (fl.t < 3), 1] -= 1.5
    w[(fl.t > 3) & (fl.t < 4), 2] += 0.2
    w[(fl.t > 4) & (fl.t < 5), 0] += 0.1
    path = tmp_path_factory.mktemp("flight") / "pulses.csv"
    write_flight_csv(path, Flight(fl.t, f, w, "pulses"))
    return path


@pytest.fixture(scope="module")
def reports(flight_csv, tmp_path_factory):
    """``cue --report`` of the same flight on both machines: ``{machine: (folder, motion CSV)}``."""
    out = {}
    for name, params in MACHINES.items():
        folder = tmp_path_factory.mktemp(name)
        motion = folder / "motion.csv"
        assert main(["cue", "--params", str(params), "--input", str(flight_csv), "--output", str(motion),
                     "--report", str(folder / "report")]) in (0, None)
        out[name] = (folder / "report", motion)
    return out


def _read(folder: Path) -> dict:
    """What the report says, read the same way whatever the machine."""
    m = json.loads((folder / "metrics.json").read_text())
    axes = m["axes"]
    return {
        "machine": m["machine"],
        "guard": m["guard"],
        "total": m["total_error"], "still": m["held_still_total_error"],
        "channels": {c: m["channels"][c] for c in CHANNELS},
        "rendered": {c: m["channels"][c]["rendered"] for c in CHANNELS},
        "unrendered": m["unrendered"],
        "excursion": {a: m["peak_excursion"][f"{a}_{u}"] for a, u in axes.items()},
        "within": (m["within_limits"], m["within_workspace"]),
        "peaks": (m["peak_leg_force_N"], m["peak_leg_speed_m_s"], max(m["leg_forces"]["peak_abs_N"])),
        "keys": set(m), "channel_keys": {c: set(m["channels"][c]) for c in CHANNELS},
        "limiter": set(m["limiter"]), "leg_force_keys": set(m["leg_forces"]),
        "legs": len(m["leg_forces"]["peak_abs_N"]), "axes": axes,
    }


def test_the_report_is_the_same_on_every_machine(reports):
    read = {name: _read(folder) for name, (folder, _) in reports.items()}
    paper, stewart = read["paper"], read["stewart"]
    # the same files, the same keys (the per-limit and per-axis keys are the machine's own)
    for name, (folder, _) in reports.items():
        assert {p.name for p in folder.iterdir()} == FILES, name
        assert all((folder / f).stat().st_size > 10_000 for f in FILES if f.endswith(".png")), name
    for k in ("keys", "channel_keys", "limiter", "leg_force_keys"):
        assert paper[k] == stewart[k], k
    assert (paper["machine"], stewart["machine"]) == ("rph3", "stewart6")
    assert list(paper["axes"]) == ["heave", "roll", "pitch"]
    assert list(stewart["axes"]) == ["surge", "sway", "heave", "roll", "pitch", "yaw"]
    assert (paper["legs"], stewart["legs"]) == (3, 6)
    for name, r in read.items():
        # the guard's summary: passed, tracked, limited, braked and the longest braked stretch
        assert set(r["guard"]) == GUARD, name
        assert sum(r["guard"][k] for k in ("passed", "tracked", "limited", "braked", "override")) == \
            r["guard"]["samples"]
        assert r["within"] == (True, True), name
        assert r["total"] < r["still"], name               # better than the platform held still
        force, speed, legs = r["peaks"]
        assert force == pytest.approx(legs) and speed > 0
        # a channel the machine cannot render says so, the others are rendered
        assert {c for c, ok in r["rendered"].items() if not ok} == set(r["unrendered"]), name
        assert r["excursion"]["roll"] > 0.5 and r["excursion"]["pitch"] > 0.5   # degrees
    assert paper["unrendered"] == {"r": "no yaw axis"} and stewart["unrendered"] == {}
    # surge and yaw are the six-axis machine's own: it renders the yaw pulse, the paper's machine cannot
    assert stewart["channels"]["r"]["error"] < paper["channels"]["r"]["error"]
    assert stewart["excursion"]["surge"] > 0.01 and stewart["excursion"]["yaw"] > 0.1


def test_the_motion_columns_are_the_machines_dof_names(reports):
    from motionbase.machines import load_machine

    for name, (_, motion) in reports.items():
        names = load_machine(MACHINES[name]).dof_names
        cols = read_csv_columns(motion)
        assert list(cols) == ["t", *names, *(f"d{n}" for n in names), *(f"dd{n}" for n in names),
                              "fx_sim", "fy_sim", "fz_sim", "p_sim", "q_sim", "r_sim"], name
        x = np.column_stack([cols[n] for n in names])
        assert np.abs(x[-1] - x[0]).max() < 1e-9   # washed out back to neutral


def test_a_drive_is_labelled_as_a_car(tmp_path):
    """A flight CSV with the ``speed`` column ``drive`` writes (or ``steer``, telemetry decode's) is a
    car's: the report's labels say car and driver."""
    fl = level_flight(2.0, 50.0)
    path = tmp_path / "drive.csv"
    from motionbase.tables import write_table

    write_table(path, {**fl.columns(), "speed": np.full(fl.t.size, 20.0)})
    assert load_flight_csv(path).vehicle == "car"
    assert load_flight_csv(path).resampled(25.0).vehicle == "car"
    write_flight_csv(tmp_path / "f.csv", fl)
    assert load_flight_csv(tmp_path / "f.csv").vehicle == "aircraft"
