"""The cueing file's axis gains (motionbase.cueing.gains) through ``cue`` on both machines: a channel's
gain of 0 removes that channel's motion (the platform stays at neutral where only that channel
moved), a platform gain of 0 holds that degree of freedom at neutral, a gain of -1 mirrors the motion,
and bad tables are refused naming the key."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
STEWART = ROOT / "examples" / "stewart.toml"


def _flight(tmp_path, column: str, amplitude: float) -> Path:
    t = np.arange(0, 8, 0.01)
    cols = {"t": t, "fx": 0 * t, "fy": 0 * t, "fz": -9.81 + 0 * t, "p": 0 * t, "q": 0 * t, "r": 0 * t}
    cols[column] = cols[column] + amplitude * np.sin(2 * np.pi * 0.4 * t) * (t > 1)
    path = tmp_path / f"{column}.csv"
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="")
    return path


def _cue(tmp_path, flight, params, gain_toml):
    out = tmp_path / "p.csv"
    args = [sys.executable, "-m", "motionbase", "cue", "--input", str(flight), "--output", str(out)]
    if params:
        args += ["--params", str(params)]
    if gain_toml is not None:
        cfg = tmp_path / "g.toml"
        cfg.write_text(gain_toml)
        args += ["--cueing", str(cfg)]
    p = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    rows = np.genfromtxt(out, delimiter=",", names=True)
    return rows, p.stdout


@pytest.mark.parametrize("params, dofs", [(None, ("h", "phi", "psi")),
                                          (STEWART, ("surge", "sway", "heave", "roll", "pitch", "yaw"))])
def test_a_channel_gain_of_zero_removes_its_motion(tmp_path, params, dofs):
    flight = _flight(tmp_path, "fy", 2.0)
    moved, _ = _cue(tmp_path, flight, params, None)
    spread = {d: np.ptp(moved[d]) for d in dofs}
    assert max(spread.values()) > 0.01, spread            # the lateral force moves the platform
    still, out = _cue(tmp_path, flight, params, "[gain]\nfy = 0.0\n")
    assert "axis gains" in out and "fy x0" in out
    assert max(np.ptp(still[d]) for d in dofs) < 1e-9
    mirrored, _ = _cue(tmp_path, flight, params, "[gain]\nfy = -1.0\n")
    for d in dofs:   # -1 mirrors the lateral motion about neutral: the same motion, the other way
        centre = moved[d][0]
        np.testing.assert_allclose(mirrored[d] - centre, -(moved[d] - centre) if d in ("phi", "sway", "roll")
                                   else moved[d] - centre, atol=2e-6)


def test_a_platform_gain_of_zero_holds_that_degree_of_freedom():
    """Yaw off on the Stewart platform: a yaw-rate input leaves yaw at neutral and the rest as before."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        flight = _flight(tmp, "r", 0.3)
        moved, _ = _cue(tmp, flight, STEWART, None)
        assert np.ptp(moved["yaw"]) > 0.01
        held, _ = _cue(tmp, flight, STEWART, "[gain.platform]\nyaw = 0.0\n")
        assert np.abs(held["yaw"]).max() < 1e-9


@pytest.mark.parametrize("text, why", [("[gain]\nsway = 0.5\n", "unknown key"),
                                       ("[gain]\nfy = 9\n", "at most 5"),
                                       ("[gain.platform]\nroll = 1.5\n", "at most 1"),
                                       ("[gain.platform]\nyaw = 0\n", "not a degree of freedom"),
                                       ('[gain]\nfy = "x"\n', "expected a number")])
def test_bad_gain_tables_are_refused_by_key(tmp_path, text, why):
    cfg = tmp_path / "g.toml"
    cfg.write_text(text)
    flight = _flight(tmp_path, "fy", 1.0)
    p = subprocess.run([sys.executable, "-m", "motionbase", "cue", "--input", str(flight), "--output",
                        str(tmp_path / "p.csv"), "--cueing", str(cfg)], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2 and why in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert not (tmp_path / "p.csv").exists()
