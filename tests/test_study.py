import re

import numpy as np

from motionbase import noc
from motionbase.cli import main
from motionbase.params import Parameters
from motionbase.study import report_numbers
from motionbase.tables import read_csv_columns
from motionbase.trajectory import manoeuvre

FIGS = ("fig3_legs", "fig4_alpha", "fig5_beta", "fig6_forces", "fig7_leg_mass", "fig8_com")


def test_paper_command_writes_every_figure_csv_and_the_report(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path), "--quiet"]) == 0
    for key in FIGS:
        assert (tmp_path / f"{key}.png").stat().st_size > 10_000
        assert (tmp_path / f"{key}.csv").exists()
    report = (tmp_path / "report.md").read_text()
    # the report's numbers equal those recomputed from the CSVs
    n = report_numbers(tmp_path)
    f6 = read_csv_columns(tmp_path / "fig6_forces.csv")
    ref = noc.leg_forces(Parameters(), manoeuvre("pitch"))
    np.testing.assert_allclose(f6["pitch_f2"], ref[:, 1], rtol=1e-12)
    for m, peaks in n["peaks"].items():
        row = re.search(rf"^\| {m} \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|$", report, re.M)
        np.testing.assert_allclose([float(g) for g in row.groups()], peaks, atol=0.051)
    mass = re.search(r"leg-mass effect \(RPH\) \| ([\d.]+) N = ([\d.]+) %", report)
    assert abs(float(mass.group(1)) - n["leg_mass_effect_N"]) < 0.051
    f7 = read_csv_columns(tmp_path / "fig7_leg_mass.csv")
    assert abs(n["leg_mass_effect_N"] - np.abs(f7["f1"] - f7["f_massless1"]).max()) < 1e-3 or \
        n["leg_mass_effect_N"] >= np.abs(f7["f1"] - f7["f_massless1"]).max()
    com = re.search(r"centre-of-mass effect \(RPH\) \| ([\d.]+) N", report)
    assert abs(float(com.group(1)) - n["com_effect_N"]) < 0.051
    assert "**Holds** (threshold 5 %)" in report and "**Holds** (threshold 10 %)" in report
    err = float(re.search(r"paper's route \(max pose error\) \| ([\d.e+-]+)", report).group(1))
    assert err < 1e-9
