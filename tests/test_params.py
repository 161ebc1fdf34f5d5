import math

import numpy as np
import pytest

from motionbase.params import ParameterError, Parameters, load_params


def test_defaults_follow_the_spec(params):
    assert params.platform_mass == 500.0 and params.leg_mass == 10.0
    np.testing.assert_array_equal(params.platform_com, [0.0, 0.3, 0.4])
    # base and platform are equilateral with the given sides, centred at O and M
    for pts, side in ((params.base_points, 2.0), (params.platform_points, 1.0)):
        d = np.linalg.norm(pts - np.roll(pts, 1, axis=0), axis=1)
        np.testing.assert_allclose(d, side, rtol=1e-15)
        np.testing.assert_allclose(pts.sum(axis=0), 0.0, atol=1e-15)
    # A1 lies in the Y0Z0 plane and A2 -> A3 is +x (spec)
    Mr = params.platform_points
    assert Mr[0, 0] == pytest.approx(0.0, abs=1e-16) and Mr[0, 1] > 0
    np.testing.assert_allclose(Mr[2] - Mr[1], [1.0, 0.0, 0.0], atol=1e-15)
    assert params.base_points[0, 1] == pytest.approx(2 / math.sqrt(3))


def test_partial_file_keeps_defaults(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[platform]\nmass = 650.0\n[legs]\nlength_range = [0.7, 1.9]\n")
    p = load_params(f)
    assert p.platform_mass == 650.0
    np.testing.assert_array_equal(p.length_range, [0.7, 1.9])
    assert p.base_side == 2.0 and p.lower_mass == 5.0


def test_round_trip_through_dict(other_params):
    from motionbase.params import params_from_dict

    assert params_from_dict(other_params.to_dict()) == other_params


def test_arrays_are_read_only(params):
    with pytest.raises(ValueError):
        params.platform_com[0] = 1.0


BAD = [
    ("gravity = 9.81\ncolour = 3\n", "colour: unknown key"),
    ("[geometry]\nbase_sidez = 2.0\n", "geometry.base_sidez: unknown key"),
    ("[wheels]\nn = 4\n", "wheels: unknown section"),
    ("[platform]\ncom = [0.0, 0.3]\n", "platform.com"),
    ("[platform]\ninertia = [[1.0, 0.0], [0.0, 1.0]]\n", "platform.inertia"),
    ("[platform]\nmass = nan\n", "platform.mass: must be finite"),
    ("[legs]\nlower_com = inf\n", "legs.lower_com: must be finite"),
    ("[legs]\nupper_mass = -1.0\n", "legs.upper_mass: must be >= 0"),
    ("[platform]\nmass = \"heavy\"\n", "platform.mass: expected a number"),
    ("[platform]\ninertia = [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
     "platform.inertia: must be symmetric"),
    ("[legs]\nlower_inertia = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]\n",
     "legs.lower_inertia: must be positive definite"),
    ("[legs]\nupper_inertia = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]]\n",
     "legs.upper_inertia: violates the triangle inequality"),
    ("[geometry]\nplatform_side = 2.5\n", "geometry.platform_side: must be smaller"),
    ("[geometry]\nheave_range = [1.4, 1.0]\n", "geometry.heave_range"),
    ("[legs]\nlength_range = [0.0, 1.0]\n", "legs.length_range"),
    ("[geometry\nbase_side = 2\n", "not valid TOML"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_files_name_the_key(tmp_path, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=message.replace("[", r"\[")) as info:
        load_params(f)
    assert "\n" not in str(info.value)


def test_missing_and_unreadable_file(tmp_path):
    with pytest.raises(ParameterError, match="not found"):
        load_params(tmp_path / "nope.toml")
    with pytest.raises(ParameterError, match="cannot read"):
        load_params(tmp_path)  # a directory
    f = tmp_path / "bin.toml"
    f.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ParameterError):
        load_params(f)


def test_study_variants(params):
    m = params.with_massless_legs()
    assert m.leg_mass == 0.0 and not m.lower_inertia.any()
    assert not params.with_platform_com([0, 0, 0]).platform_com.any()
    with pytest.raises(ParameterError, match="platform.mass"):
        Parameters(platform_mass=0.0)


def test_a_parameter_set_pickles_with_its_actuator_table(tmp_path):
    """Worker processes (tune --jobs) get the machine by pickle: the copy writes the same file, and its
    [actuator] table is read-only again."""
    import pickle

    f = tmp_path / "p.toml"
    f.write_text('[actuator]\nmodel = "hydraulic"\nbandwidth_hz = 8.0\ngains = [1.0, 2.5]\n'
                 '[legs]\nspeed_max = 0.45\n')
    p = load_params(f)
    q = pickle.loads(pickle.dumps(p))
    assert q.to_toml() == p.to_toml() and dict(q.actuator) == dict(p.actuator)
    assert q.actuator["gains"] == (1.0, 2.5)
    with pytest.raises(TypeError):
        q.actuator["model"] = "electric"
