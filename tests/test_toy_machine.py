"""A machine registered from the tests alone runs ``kinematics``, ``forces``, ``check`` and ``cue``: the
proof that no capability above ``machines/`` needs to know a machine by its name (issue 48).

The toy (``tests/toyroom``) is the Stewart platform's mechanism under another name, with its own
parameter type and room; its parts re-export the Stewart platform's. So its answers must equal the
Stewart platform's on the same file, number for number, while every output names the toy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from motionbase.cli import main
from motionbase.tables import read_csv_columns

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture
def toy(tmp_path, monkeypatch):
    from motionbase.machines import ROOMS

    monkeypatch.setitem(ROOMS, "toy6", "toyroom")
    text = (EXAMPLES / "stewart.toml").read_text()
    assert 'machine = "stewart6"' in text
    path = tmp_path / "toy.toml"
    path.write_text(text.replace('machine = "stewart6"', 'machine = "toy6"'))
    return path


def _both(tmp_path, toy, *argv):
    """The command on the toy's file and on the Stewart platform's, each writing ``--output``."""
    out = {}
    for name, params in (("toy", toy), ("stewart", EXAMPLES / "stewart.toml")):
        path = tmp_path / f"{name}.csv"
        assert main([*argv, "--params", str(params), "--output", str(path)]) in (0, None)
        out[name] = read_csv_columns(path)
    return out["toy"], out["stewart"]


def test_the_toy_is_its_own_machine(toy):
    import motionbase as mb
    from motionbase.machines import load_machine_params, machine_for

    params = load_machine_params(toy)
    assert type(params).__name__ == "ToyParameters"
    assert machine_for(params).name == "toy6" and mb.load_machine(toy).name == "toy6"


def test_kinematics_and_forces_of_the_toy_equal_the_mechanism_it_is(tmp_path, toy):
    a, b = _both(tmp_path, toy, "kinematics", "--manoeuvre", "roll", "--samples", "21")
    assert set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)
    a, b = _both(tmp_path, toy, "forces", "--manoeuvre", "heave", "--samples", "21", "--method", "both")
    assert set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)
    assert max(np.abs(a[f"df{i}"]).max() for i in range(1, 7)) < 1e-6   # two routes agree on the toy


def test_check_of_the_toy_names_it(tmp_path, toy, capsys):
    out = tmp_path / "c.json"
    assert main(["check", "--params", str(toy), "--manoeuvre", "roll", "--samples", "31",
                 "--output", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["machine"] == "toy6" and result["within_limits"]
    assert main(["check", "--params", str(toy), "--manoeuvre", "surge", "--period", "0.5"]) == 1
    assert "acceleration_max surge" in capsys.readouterr().out
    code = main(["check", "--params", str(toy), "--manoeuvre", "phi"])
    assert code == 2 and "a toy6 machine" in capsys.readouterr().err


def test_the_toy_is_cued_inside_its_limits(tmp_path, toy, capsys):
    from motionbase.cueing.flight import level_flight, write_flight_csv

    flight = tmp_path / "flight.csv"
    write_flight_csv(flight, level_flight(3.0))
    cued = {}
    for name, params in (("toy", toy), ("stewart", EXAMPLES / "stewart.toml")):
        out, rep = tmp_path / f"{name}.csv", tmp_path / f"{name}_report"
        assert main(["cue", "--params", str(params), "--input", str(flight), "--output", str(out),
                     "--report", str(rep)]) in (0, None)
        cued[name] = read_csv_columns(out)
        metrics = json.loads((rep / "metrics.json").read_text())
        assert metrics["machine"] == ("toy6" if name == "toy" else "stewart6")
    a, b = cued["toy"], cued["stewart"]
    assert set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)
    capsys.readouterr()
    assert main(["check", "--params", str(toy), "--trajectory", str(tmp_path / "toy.csv")]) == 0
