import json

import numpy as np
import pytest

from motionbase import MotionBaseModel, noc
from motionbase.cli import main
from motionbase.kinematics import inverse_kinematics
from motionbase.params import Parameters
from motionbase.tables import read_csv_columns, write_table
from motionbase.trajectory import manoeuvre

P = Parameters()


def test_sizing_numbers_are_the_maxima_of_the_histories(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["size", "--manoeuvre", "rph", "--samples", "101", "--output", str(out)]) == 0
    table = json.loads(out.read_text())
    tr = manoeuvre("rph", samples=101)
    f = noc.leg_forces(P, tr)
    k = inverse_kinematics(P, tr.x, tr.dx, tr.ddx)
    r = MotionBaseModel(P).inverse_dynamics(tr.x, tr.dx, tr.ddx, reactions=True)
    for i, row in enumerate(table["legs"]):
        assert row["push_N"] == f[:, i].max() and row["pull_N"] == -f[:, i].min()
        assert row["speed_m_s"] == np.abs(k.dq[:, i]).max()
        assert row["power_W"] == np.abs(f[:, i] * k.dq[:, i]).max()
        assert row["stroke_m"] == k.q[:, i].max() - k.q[:, i].min()
    np.testing.assert_allclose(table["joints"]["spherical_N"],
                               np.linalg.norm(r.spherical, axis=-1).max(axis=0), rtol=1e-12)
    assert main(["size", "--manoeuvre", "heave"]) == 0
    assert "peak central-leg force" in capsys.readouterr().out


def test_user_trajectory_gives_the_manoeuvre_forces(tmp_path, capsys):
    tr = manoeuvre("rph", samples=301)
    src = tmp_path / "traj.csv"
    write_table(src, {"t": tr.t, "h": tr.h, "phi": tr.phi, "psi": tr.psi})
    out = tmp_path / "f.csv"
    assert main(["forces", "--trajectory", str(src), "--output", str(out)]) == 0
    got = read_csv_columns(out)
    ref = noc.leg_forces(P, tr)
    for i in range(3):
        assert np.abs(got[f"f{i + 1}"][5:-5] - ref[5:-5, i]).max() < 1e-3


def test_bad_trajectory_files_name_the_row(tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text("t,h,phi,psi\n0,1.2,0,0\n0.1,1.2,0,0\n0.1,1.2,0,0\n" + "".join(
        f"{0.2 + 0.1 * i},1.2,0,0\n" for i in range(5)))
    assert main(["forces", "--trajectory", str(f)]) == 2
    assert "row 3: time" in capsys.readouterr().err
    f.write_text("t,h,phi,psi\n" + "".join(f"{0.1 * i},{1.2 if i != 4 else 1.9},0,0\n" for i in range(8)))
    assert main(["forces", "--trajectory", str(f)]) == 2
    assert "row 5: heave" in capsys.readouterr().err
    f.write_text("t,h,phi,psi\n" + "".join(f"{0.1 * i},1.2,{'nan' if i == 2 else 0},0\n" for i in range(8)))
    assert main(["forces", "--trajectory", str(f)]) == 2
    assert "row 3: phi is NaN" in capsys.readouterr().err


LIMIT_CASES = {  # one limit of the spec made binding on the rph manoeuvre, the others loose
    "length_range": {"legs": {"length_range": [0.9, 1.7]}},
    "base_cone": {"joints": {"base_cone_deg": 30.0}},
    "platform_cone": {"joints": {"platform_cone_deg": 60.0}},
    "speed_max": {"legs": {"speed_max": 0.4}},
    "force_range": {"legs": {"force_range": [-2000.0, 9000.0]}},
    "interference": {"legs": {"diameter": 0.5}},
    "none": {"legs": {"length_range": [0.5, 2.5], "speed_max": 2.0, "force_range": [-5e4, 5e4],
                      "diameter": 0.05}, "joints": {"base_cone_deg": 80.0, "platform_cone_deg": 85.0}},
}


@pytest.mark.parametrize("case", list(LIMIT_CASES))
def test_size_and_check_agree_on_every_limit(tmp_path, capsys, case):
    """size's within_limits flags (per leg and overall) and check's exit status and violations
    answer the same question from every limit."""
    import json
    import tomllib

    from motionbase.cli import main

    text = ""
    for section, keys in LIMIT_CASES[case].items():
        text += f"[{section}]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in keys.items())
    p = tmp_path / "p.toml"
    p.write_text(text)
    tomllib.loads(text)
    out = tmp_path / "size.json"
    assert main(["size", "--params", str(p), "--manoeuvre", "rph", "--output", str(out)]) == 0
    size = json.loads(out.read_text())
    chk = tmp_path / "check.json"
    code = main(["check", "--params", str(p), "--manoeuvre", "rph", "--output", str(chk)])
    capsys.readouterr()
    check = json.loads(chk.read_text())
    names = {v["limit"] for v in check["violations"]}
    assert (code == 0) == size["within_limits"] == check["within_limits"] == (case == "none")
    assert set(size["violated"]) == names
    if case != "none":
        assert any(n.startswith(case) for n in names), names
    for leg in size["legs"]:
        mine = {n for n in names if f"leg {leg['leg']}" in n or (n.startswith("interference")
                                                                   and str(leg["leg"]) in n.split()[-1])}
        assert leg["within_limits"] == (not mine), (leg["leg"], mine)
