from pathlib import Path

import numpy as np
import pytest

from motionbase.trajectory import (
    LIMIT_SHARE,
    MIN_PERIOD,
    RPH3_DOF_MANOEUVRES,
    STEWART6_DOF_MANOEUVRES,
    ManoeuvreRoom,
    Trajectory,
    TrajectoryError,
    dof_manoeuvres,
    excursion_profile,
    join,
    load_trajectory_csv,
    manoeuvre,
    manoeuvre_names,
)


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


# ---------------------------------------------------------------------------- DOF manoeuvres
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _sized(params, *args, **kwargs):
    """The DOF manoeuvres of a parameter file's machine (its room as the CLI builds it)."""
    from motionbase.cli._common import manoeuvre_room

    return dof_manoeuvres(manoeuvre_room(params), *args, **kwargs)


def test_the_dof_manoeuvre_names_are_the_machines_coordinates():
    from motionbase.machines import rph3, stewart6

    assert RPH3_DOF_MANOEUVRES == rph3.DOF_NAMES and STEWART6_DOF_MANOEUVRES == stewart6.DOF_NAMES


def test_the_sizing_rule_on_a_machine_of_one_coordinate_by_hand():
    """One leg along the first of three coordinates (``q = x``, ``f = m (g + ddx)``), neutral 0,
    excursion -1 .. +2 m: the manoeuvre's fastest move is the first quarter's, 1.6 m in T/4 (the T/2
    move's 2.4 m is slower), a cycloid of peak speed ``2 d / tau``, acceleration ``2 pi d / tau^2``,
    jerk ``4 pi^2 d / tau^3``, so each rule's period in closed form."""
    m, g = 100.0, 9.81

    def room(**limits):
        base = dict(acceleration_max=np.full(3, 1e9), jerk_max=np.full(3, 1e9))
        base.update({k: np.array([v[0], 1e9, 1e9]) if k.endswith("_max") and k != "speed_max" else v
                     for k, v in limits.items()})
        return ManoeuvreRoom(("x", "y", "z"), ("m",) * 3, np.zeros(3), ((-1.0, 2.0),) * 3,
                             leg_rates=lambda x, dx: dx[:, :1],
                             leg_forces=lambda x, dx, ddx: m * (g + ddx[:, :1]), **base)

    def period(**limits):
        (man,) = dof_manoeuvres(room(**limits), ["x"], samples=11)
        assert np.ptp(man.trajectory.x[:, 1:]) == 0
        return man.period, man.period_set_by

    def up(t):
        return np.ceil(t * 10 - 1e-9) / 10

    assert period() == (MIN_PERIOD, "the 3 s minimum")
    # speed: 2 * 1.6 m / (T/4) <= 0.9 v
    assert period(speed_max=0.2) == (up(2 * 1.6 * 4 / (0.9 * 0.2)), "speed_max leg 1")
    # acceleration: the first quarter, 2 pi 1.6 / (T/4)^2 <= 0.9 a
    assert period(acceleration_max=np.array([0.5])) == (up(np.sqrt(2 * np.pi * 1.6 * 16 / 0.45)),
                                                        "acceleration_max x")
    assert period(jerk_max=np.array([0.5])) == (up(np.cbrt(4 * np.pi**2 * 1.6 * 64 / 0.45)), "jerk_max x")
    # force: m ddx within 90 % of what m g leaves of [-1000, 1100] N: push 0.9 * 119 N
    # (the acceleration's peak, at T/8, is a sample of the sizing's grid)
    T, why = period(force_range=(-1000.0, 1100.0))
    assert (T, why) == (up(np.sqrt(m * 2 * np.pi * 1.6 * 16 / (0.9 * (1100 - m * g)))), "force_range leg 1")
    # a static force outside the range: not sized by it (no period would do)
    T, why = period(force_range=(-1000.0, 900.0))
    assert T == MIN_PERIOD and "not sized by force_range: the static force of leg 1" in why


def test_manoeuvre_names_keep_the_papers_and_add_each_machines_dofs():
    assert manoeuvre_names("rph3") == ("heave", "roll", "pitch", "rph", "h", "phi", "psi", "all")
    assert manoeuvre_names("stewart6") == ("surge", "sway", "heave", "roll", "pitch", "yaw", "rph", "all")


def test_excursion_profile_is_rest_to_rest_through_both_ends():
    T, start, high, low = 4.0, 0.2, 0.5, -0.1
    t = np.linspace(0.0, T, 4001)
    x, dx, ddx = excursion_profile(t, T, start, high, low)
    knots = [0, 1000, 3000, 4000]
    np.testing.assert_allclose(x[knots], [start, high, low, start], atol=1e-15)
    np.testing.assert_allclose(dx[knots], 0.0, atol=1e-15)
    np.testing.assert_allclose(ddx[knots], 0.0, atol=1e-12)
    assert x.max() == pytest.approx(high) and x.min() == pytest.approx(low)
    # rates by central differences, through the joints too (twice continuously differentiable)
    h = t[1] - t[0]
    np.testing.assert_allclose(dx[1:-1], (x[2:] - x[:-2]) / (2 * h), atol=1e-5)
    # (the jerk jumps at the joints: there the second difference is off by about h/2 times the jump)
    np.testing.assert_allclose(ddx[1:-1], (x[2:] - 2 * x[1:-1] + x[:-2]) / h**2, atol=5e-3)
    # peaks of the three cycloids: 2 pi d / tau^2 (first segment: d = 0.3 m in T/4)
    assert np.abs(ddx).max() == pytest.approx(2 * np.pi * 0.3 / (T / 4) ** 2, rel=1e-5)


def test_dof_manoeuvres_go_the_extent_of_the_workspace_excursions_from_neutral():
    from motionbase import workspace as ws
    from motionbase.params import Parameters

    p = Parameters()
    model = ws.build_workspace(p)
    ex = ws.excursions(model)
    ms = _sized(p, samples=201)
    assert [m.name for m in ms] == ["h", "phi", "psi"]
    for m, axis in zip(ms, ws.AXES, strict=True):
        lo, hi = ex[axis]["excursion"]
        x0 = model.neutral[m.axis]
        assert (m.low, m.high) == pytest.approx((x0 + 0.8 * (lo - x0), x0 + 0.8 * (hi - x0)), abs=1e-12)
        tr = m.trajectory
        assert tr.x[:, m.axis].max() == pytest.approx(m.high)
        assert tr.x[:, m.axis].min() == pytest.approx(m.low)
        others = [j for j in range(3) if j != m.axis]
        np.testing.assert_array_equal(tr.x[:, others], np.broadcast_to(model.neutral[others], (201, 2)))
        np.testing.assert_allclose(tr.x[[0, -1]], [model.neutral] * 2, atol=1e-15)
        np.testing.assert_allclose(tr.dx[[0, -1]], 0.0, atol=1e-15)
        assert m.period >= MIN_PERIOD and tr.t[-1] == pytest.approx(m.period)
    half = _sized(p, ["psi"], extent=0.5, period=7.0)[0]
    assert half.period == 7.0 and half.period_set_by == "as given"
    assert half.high == pytest.approx(0.5 * ex["pitch"]["excursion"][1])
    with pytest.raises(TrajectoryError, match="extent"):
        _sized(p, ["h"], extent=1.5)
    with pytest.raises(TrajectoryError, match="one of h, phi, psi"):
        _sized(p, ["yaw"])


def _limited(tmp_path, text):
    from motionbase.params import load_params

    f = tmp_path / "p.toml"
    f.write_text(text)
    return load_params(f)


@pytest.mark.filterwarnings("ignore::motionbase.noc.NOCAccuracyWarning")   # 4 of 16 digits: plenty here
def test_the_period_is_the_shortest_that_leaves_each_limit_ten_percent(tmp_path):
    """Each rule by an independent route at the period chosen and 0.1 s shorter: leg speed (the
    kinematics' dq), leg force (the paper's NOC route, not the compiled kernel the sizing uses), the
    pose acceleration; at the period at most 90 % of the limit (the force: of the room the static force
    leaves), 0.1 s shorter more than that."""
    from motionbase import noc
    from motionbase.kinematics import inverse_kinematics

    def again(m, period):
        return _sized(p, [m.name], samples=2001, period=period)[0].trajectory

    # leg speed: speed_max 0.15 m/s binds the heave manoeuvre
    p = _limited(tmp_path, "[legs]\nspeed_max = 0.15\n")
    m = _sized(p, ["h"], samples=2001)[0]
    assert m.period_set_by.startswith("speed_max leg") and m.period > MIN_PERIOD

    def speed(tr):
        return np.abs(inverse_kinematics(p, tr.x, tr.dx).dq).max() / 0.15

    assert speed(m.trajectory) <= LIMIT_SHARE + 1e-6 < speed(again(m, m.period - 0.1))

    # leg force: a push limit of 12 kN binds the pitch manoeuvre
    p = _limited(tmp_path, "[legs]\nforce_range = [-20000.0, 12000.0]\n")
    m = _sized(p, ["psi"], samples=2001)[0]
    assert m.period_set_by == "force_range leg 3"

    def force(tr):
        f = noc.leg_forces(p, tr)
        still = noc.leg_forces(p, Trajectory(tr.t, tr.x, 0 * tr.dx, 0 * tr.ddx))
        room = np.where(f > still, 12000.0 - still, still + 20000.0)
        return (np.abs(f - still) / room).max()

    assert force(m.trajectory) <= LIMIT_SHARE + 1e-4 < force(again(m, m.period - 0.1))
    assert noc.leg_forces(p, m.trajectory).max() < 12000.0

    # pose acceleration: the default [motion] limit of 4 rad/s^2 binds the roll manoeuvre
    from motionbase.params import Parameters

    p = Parameters()
    m = _sized(p, ["phi"], samples=2001)[0]
    assert m.period_set_by == "acceleration_max phi"
    assert np.abs(m.trajectory.ddx).max() / 4.0 <= LIMIT_SHARE + 1e-6
    assert np.abs(again(m, m.period - 0.1).ddx).max() / 4.0 > LIMIT_SHARE


def test_a_static_force_beyond_the_range_does_not_size_the_period(tmp_path):
    p = _limited(tmp_path, "[legs]\nforce_range = [-20000.0, 12000.0]\n")
    m = _sized(p, ["phi"])[0]   # 51 deg of roll: leg 1 holds more than 12 kN at rest
    assert m.period_set_by.startswith("acceleration_max phi; not sized by force_range")
    assert "leg 1" in m.period_set_by and m.period < 10


def test_the_stewart_platforms_dof_manoeuvres_move_one_coordinate_each():
    from motionbase.machines.stewart6 import load_stewart
    from motionbase.machines.stewart6.workspace import excursions

    sp = load_stewart(EXAMPLES / "stewart.toml")
    ms = _sized(sp, samples=101)
    ex = excursions(sp)
    assert [m.name for m in ms] == ["surge", "sway", "heave", "roll", "pitch", "yaw"]
    for j, m in enumerate(ms):
        assert m.axis == j and m.unit == ("m" if j < 3 else "rad")
        lo, hi = ex[m.name]["excursion"]
        x0 = sp.neutral_pose[j]
        assert (m.low, m.high) == pytest.approx((x0 + 0.8 * (lo - x0), x0 + 0.8 * (hi - x0)))
        moved = np.flatnonzero(np.ptp(m.trajectory.x, axis=0) > 0)
        assert moved.tolist() == [j]
    assert {m.name: m.period for m in ms}["heave"] == MIN_PERIOD   # its limits leave it the 3 s
    assert "3 s minimum" in ms[2].describe() and "80 %" in ms[2].describe()


def test_join_runs_trajectories_one_after_another():
    from motionbase.params import Parameters

    ms = _sized(Parameters(), samples=11)
    tr = join([m.trajectory for m in ms])
    assert len(tr) == 3 * 11 - 2 and np.all(np.diff(tr.t) > 0)
    assert tr.t[-1] == pytest.approx(sum(m.period for m in ms))
    np.testing.assert_array_equal(tr.x[10], ms[1].trajectory.x[0])
    with pytest.raises(TrajectoryError, match="does not begin where"):
        join([manoeuvre("heave"), manoeuvre("roll")])
