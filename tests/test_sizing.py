import json

import numpy as np

from motionbase import noc
from motionbase.cli import main
from motionbase.kinematics import inverse_kinematics
from motionbase.params import Parameters
from motionbase.pinocchio_model import MotionBaseModel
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
    assert "row 3: x is NaN" in capsys.readouterr().err
