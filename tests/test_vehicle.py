"""The vehicle model's manoeuvres as cueing input (motionbase.cueing.vehicle), against hand
calculations from the model's own trajectory: the steady circle's specific force from its speed,
radius and roll; the braking deceleration from the finite difference of the speed; the lane
change's lateral force from the second difference of the path."""

from __future__ import annotations

import numpy as np
import pytest

from motionbase.cueing.vehicle import DriveError, drive, write_drive_csv

G = 9.81


def test_steady_circle_matches_its_hand_calculation(drives):
    """On the circle (after 6 s): radius fitted to the positions, f_y = (v^2/R) cos(phi) - g sin(phi),
    f_z = -(v^2/R) sin(phi) - g cos(phi) (the centripetal acceleration and gravity in the rolled body),
    r = v/R, nose right, the body rolled outward (left side down: phi < 0) in a right-hand circle."""
    d = drives["circle"]
    k = d.t > 6.0
    x, y = d.position[k].T
    A = np.stack([x, y, np.ones_like(x)], 1)   # circle fit x^2 + y^2 = 2 a x + 2 b y + c
    a, b, c = np.linalg.lstsq(A, x * x + y * y, rcond=None)[0] * np.array([0.5, 0.5, 1.0])
    R = np.sqrt(c + a * a + b * b)
    assert 38.0 < R < 42.0
    v, phi = d.speed[k], d.attitude[k, 0]
    np.testing.assert_allclose(d.f[k, 1], v ** 2 / R * np.cos(phi) - G * np.sin(phi), atol=0.05)
    np.testing.assert_allclose(d.omega[k, 2], v / R, rtol=0.01)
    assert phi.max() < -0.02 and np.abs(d.omega[k, 0]).max() < 0.01
    np.testing.assert_allclose(d.f[k, 2], -v ** 2 / R * np.sin(phi) - G * np.cos(phi), atol=0.05)


def test_left_circle_is_the_mirror_image():
    """On the circle the left turn mirrors the right (before it, both share the model's own small
    sway of straight driving, which is not mirrored: module docstring)."""
    left = drive("circle", direction="left", rate=50)
    right = drive("circle", rate=50)
    k = left.t > 6.0
    np.testing.assert_allclose(left.f[k, 1], -right.f[k, 1], atol=0.02)
    np.testing.assert_allclose(left.attitude[k, 0], -right.attitude[k, 0], atol=1e-3)
    np.testing.assert_allclose(left.omega[k, 2], -right.omega[k, 2], atol=2e-3)


def test_braking_matches_the_speed_and_pitches_nose_down(drives):
    """While braking: f_x = dv/dt + g sin(theta) (the deceleration from the speed's central
    difference, and gravity in the pitched body); about 8 m/s^2, the nose down (theta < 0)."""
    d = drives["braking"]
    dv = np.gradient(d.speed, d.t)
    k = (d.t > 2.5) & (d.speed > 5.0)
    theta = d.attitude[k, 1]
    np.testing.assert_allclose(d.f[k, 0], dv[k] + G * np.sin(theta), atol=0.05)
    assert -8.6 < d.f[k, 0].mean() < -7.4
    assert theta.max() < -0.02
    assert np.abs(d.f[:, 1]).max() < 0.5 and np.abs(d.omega[:, 2]).max() < 0.02


def test_lane_change_goes_left_and_back(drives):
    """The double lane change: the path moves left by the standard's lane offset and back; the
    lateral force first to the left (f_y < 0), then right, then left, and the car ends straight."""
    d = drives["lane-change"]
    y = d.position[:, 1]
    assert 2.2 < y.max() < 3.6 and abs(y[-1]) < 0.3
    fy = d.f[:, 1]
    k_left, k_right = np.argmin(fy), np.argmax(fy)
    assert fy[k_left] < -3.0 and fy[k_right] > 3.0 and k_left < k_right
    # the lateral acceleration is the path's: second difference of y(x) times v^2 (small angles)
    x = d.position[:, 0]
    curv = np.gradient(np.gradient(y, x), x)
    k = (d.t > 1.0) & (d.t < d.t[-1] - 0.5)
    resid = -fy[k] - d.speed[k] ** 2 * curv[k] * np.cos(d.attitude[k, 0]) - G * np.sin(d.attitude[k, 0])
    assert np.sqrt(np.mean(resid ** 2)) < 0.35


def test_bad_requests_are_refused_in_the_users_terms():
    with pytest.raises(DriveError, match="manoeuvre 'slalom'"):
        drive("slalom")
    with pytest.raises(DriveError, match="vehicle 7"):
        drive("braking", vehicle=7)
    with pytest.raises(DriveError, match="direction"):
        drive("circle", direction="up")


def test_drive_csv_is_a_flight_cue_takes(tmp_path, drives):
    from motionbase.cueing.flight import load_flight_csv

    path = tmp_path / "d.csv"
    write_drive_csv(path, drives["braking"])
    flight = load_flight_csv(path)
    np.testing.assert_array_equal(flight.f, drives["braking"].f)
