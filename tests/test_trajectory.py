import numpy as np
import pytest

from motionbase.trajectory import Trajectory, TrajectoryError, load_trajectory_csv, manoeuvre


@pytest.mark.parametrize("name", ["heave", "roll", "pitch", "rph"])
def test_manoeuvre_rates_match_finite_differences(name):
    T, t0, d = 3.0, np.linspace(0.2, 2.8, 14), 1e-5
    tr = manoeuvre(name, period=T, times=t0)
    plus, minus = manoeuvre(name, period=T, times=t0 + d), manoeuvre(name, period=T, times=t0 - d)
    np.testing.assert_allclose(tr.dx, (plus.x - minus.x) / (2 * d), atol=1e-8)
    np.testing.assert_allclose(tr.ddx, (plus.x - 2 * tr.x + minus.x) / d**2, atol=2e-4)


def test_manoeuvre_ends_and_ranges():
    tr = manoeuvre("rph", samples=301)
    np.testing.assert_allclose(tr.x[0], [1.0, -np.pi / 6, -np.pi / 6], atol=1e-15)
    np.testing.assert_allclose(tr.x[-1], [1.4, np.pi / 6, np.pi / 6], atol=1e-12)
    np.testing.assert_allclose(tr.dx[[0, -1]], 0.0, atol=1e-15)
    np.testing.assert_allclose(tr.ddx[[0, -1]], 0.0, atol=1e-12)
    roll = manoeuvre("roll", heave=1.25)
    assert np.all(roll.h == 1.25) and np.all(roll.psi == 0)


def test_bad_manoeuvre_options():
    with pytest.raises(TrajectoryError, match="manoeuvre must be one of"):
        manoeuvre("yaw")
    with pytest.raises(TrajectoryError, match="period"):
        manoeuvre("rph", period=-1)
    with pytest.raises(TrajectoryError, match="samples"):
        manoeuvre("rph", samples=1)


def test_spline_rates_of_a_polynomial_are_exact():
    t = np.sort(np.random.default_rng(1).uniform(0, 2, 40))
    t[0], t[-1] = 0.0, 2.0
    x = np.column_stack([1 + 0.1 * t**3, 0.2 * t**2 - 0.1 * t**5, 0.3 * t])
    tr = Trajectory.from_samples(t, x)
    np.testing.assert_allclose(tr.dx[:, 0], 0.3 * t**2, atol=1e-9)
    np.testing.assert_allclose(tr.ddx[:, 1], 0.4 - 2.0 * t**3, atol=1e-7)


def test_bad_samples_name_the_row(tmp_path):
    t = np.linspace(0, 1, 10)
    x = np.zeros((10, 3))
    t_bad = t.copy()
    t_bad[4] = t_bad[3]
    with pytest.raises(TrajectoryError, match="row 5: time"):
        Trajectory.from_samples(t_bad, x)
    x_bad = x.copy()
    x_bad[6, 2] = np.nan
    with pytest.raises(TrajectoryError, match="row 7: psi is NaN"):
        Trajectory.from_samples(t, x_bad)
    f = tmp_path / "tr.csv"
    f.write_text("t,h,phi,psi\n0,1.2,0,0\n0.1,1.2,zero,0\n")
    with pytest.raises(TrajectoryError, match="row 2, column phi"):
        load_trajectory_csv(str(f))
    f.write_text("t,h,phi\n0,1.2,0\n")
    with pytest.raises(TrajectoryError, match="missing column"):
        load_trajectory_csv(str(f))


def test_a_nan_cell_is_named_by_its_column(tmp_path):
    f = tmp_path / "t.csv"
    rows = "".join(f"{k / 10},1.2,{'nan' if k == 3 else 0},0\n" for k in range(8))
    f.write_text("t,h,phi,psi\n" + rows)
    with pytest.raises(TrajectoryError, match="row 4: phi is NaN or infinite"):
        load_trajectory_csv(f)
