"""The rotary hexapod (6-RSS, ``machine = "rotary6"``): its parameters, kinematics, workspace and capability
view against independent references: the spec's layout by hand, the closure equations themselves, finite
differences of the position IK, and every refusal of a bad file by the key's name.

Each check runs on ``examples/rotary.toml`` and on a seeded family of rotary6 machines (:func:`family`:
radii, crank and rod lengths +-20 %, other half angles, masses, an off-axis centre of mass and an
anisotropic platform inertia; the heave range about the height where the cranks are level).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from motionbase.errors import InputError, NoAssemblyError, OutsideWorkspaceError
from motionbase.machines.rotary6 import (
    AssemblyError,
    FKError,
    RotaryParameters,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    load_rotary,
    machine,
    transmission_angles,
)
from motionbase.machines.rotary6.params import default_shared
from motionbase.params import ParameterError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "rotary.toml"
SEEDS = (0, 1, 2, 3, 4, 5)


def family(seed: int) -> RotaryParameters:
    """A rotary6 machine of the seeded family: radii, crank and rod lengths of the spec's example times
    U(0.8, 1.2), half angles g_b in [8, 16] deg and g_p in [5, 12] deg, the heave range +-0.4 a about the
    height where the cranks are level; platform 100-200 kg, its centre of mass off the axis, an anisotropic
    inertia with products; crank and rod masses, the crank's centre and moment drawn too."""
    rng = np.random.default_rng(seed)

    def f():
        return rng.uniform(0.8, 1.2)

    rb, rp, a, s = 0.6 * f(), 0.45 * f(), 0.15 * f(), 0.55 * f()
    gb, gp = rng.uniform(8, 16), rng.uniform(5, 12)
    b = rb * np.array([math.cos(math.radians(-gb)), math.sin(math.radians(-gb)), 0.0])
    gam = math.radians(-gb - 90)
    u = np.array([math.cos(gam), math.sin(gam), 0.0])
    m = rp * np.array([math.cos(math.radians(-60 + gp)), math.sin(math.radians(-60 + gp)), 0.0])
    h0 = math.sqrt(s * s - float(np.sum((m - b - a * u) ** 2)))       # level cranks: |A - c| = s
    L = rng.normal(size=(3, 3)) * 1.5
    inertia = np.diag(rng.uniform(15, 30, 3)) + (L + L.T) / 2
    shared = default_shared().replace(
        platform_mass=rng.uniform(100, 200),
        platform_com=[rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0.2, 0.4)],
        platform_inertia=inertia)
    mc, lc = rng.uniform(1, 3), rng.uniform(0.3, 0.6) * a
    return RotaryParameters(base_radius=rb, platform_radius=rp, crank_length=a, rod_length=s,
                            base_half_angle_deg=gb, platform_half_angle_deg=gp,
                            heave_range=(h0 - 0.4 * a, h0 + 0.4 * a), crank_mass=mc, crank_com=lc,
                            crank_inertia=mc * lc * lc + rng.uniform(0.005, 0.1),
                            rod_mass=rng.uniform(0.5, 1.5),
                            shared=shared)


def machines() -> list[tuple[str, RotaryParameters]]:
    return [("example", load_rotary(EXAMPLE))] + [(f"family {s}", family(s)) for s in SEEDS]


MACHINES = machines()
IDS = [n for n, _ in MACHINES]


def poses(rp: RotaryParameters, n: int, seed: int = 0) -> np.ndarray:
    """``n`` poses about the neutral one: +-1 cm, +-0.03 rad (inside every family member's reach)."""
    rng = np.random.default_rng(seed)
    return rp.neutral_pose + rng.uniform(-1, 1, (n, 6)) * np.array([0.01, 0.01, 0.01, 0.03, 0.03, 0.03])


def smooth(rp: RotaryParameters, t):
    """A smooth motion in all six axes and its two derivatives (analytic), about the neutral pose."""
    t = np.asarray(t, float)[..., None]
    a = np.array([0.01, 0.008, 0.01, 0.03, 0.025, 0.03])
    w = np.array([1.1, 0.7, 1.9, 1.3, 0.9, 0.5]) * 2.0
    s, c = np.sin(w * t + 0.3), np.cos(w * t + 0.3)
    return rp.neutral_pose + a * s, a * w * c, -a * w * w * s


# ---------------------------------------------------------------------------- the layout
def test_layout_follows_the_spec_by_hand():
    rp = RotaryParameters()
    b, m, u, k = rp.base_points, rp.platform_points, rp.crank_directions, rp.crank_axes
    ang = np.degrees(np.arctan2(b[:, 1], b[:, 0])) % 360
    np.testing.assert_allclose(ang, np.array([-12, 12, 108, 132, 228, 252]) % 360, atol=1e-12)
    ang = np.degrees(np.arctan2(m[:, 1], m[:, 0])) % 360
    np.testing.assert_allclose(ang, np.array([-52, 52, 68, 172, 188, 292]) % 360, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), 0.6)
    np.testing.assert_allclose(np.linalg.norm(m, axis=1), 0.45)
    # gamma = beta - 90 (legs 1, 3, 5), beta + 90 (2, 4, 6): the two cranks of a pair point apart
    gam = np.degrees(np.arctan2(u[:, 1], u[:, 0])) % 360
    np.testing.assert_allclose(gam, np.array([-102, 102, 18, 222, 138, 342]) % 360, atol=1e-12)
    assert np.dot(u[0], b[1] - b[0]) < 0 < np.dot(u[1], b[1] - b[0])
    # k_i = u_i x e_z: horizontal, radial (inwards for legs 1, 3, 5, outwards for 2, 4, 6)
    np.testing.assert_allclose(k[:, 2], 0.0, atol=1e-15)
    np.testing.assert_allclose(np.einsum("ij,ij->i", k, b) / 0.6, [-1, 1, -1, 1, -1, 1], atol=1e-15)
    # a small positive turn about k_i raises the tip: d/dtheta of c = b + a (cos u + sin e_z) is e_z at 0
    th = 1e-3
    R = _axis_angle(k[0], th)
    assert (R @ (0.15 * u[0]))[2] > 0 and abs((R @ (0.15 * u[0]))[2] - 0.15 * math.sin(th)) < 1e-15


def _axis_angle(k, a):
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K


def test_neutral_crank_angle_by_hand():
    """Leg 1 at the level neutral pose: the crank angle that puts the tip at rod length from A_1, found by
    bisection on |A - c(theta)| - s, is the IK's (and the same for every leg by the layout's symmetry)."""
    rp = RotaryParameters()
    A = np.array([0.0, 0.0, 0.47]) + rp.platform_points[0]
    b, u = rp.base_points[0], rp.crank_directions[0]

    def gap(th):
        c = b + 0.15 * (math.cos(th) * u + math.sin(th) * np.array([0.0, 0.0, 1.0]))
        return float(np.linalg.norm(A - c)) - 0.55

    lo, hi = -0.5, 0.5           # the branch near horizontal: gap > 0 below, < 0 above
    assert gap(lo) > 0 > gap(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) > 0 else (lo, mid)
    th = inverse_kinematics(rp, rp.neutral_pose)["theta"]
    assert th[0] == pytest.approx(0.5 * (lo + hi), abs=1e-14)
    np.testing.assert_allclose(th, th[0], rtol=1e-12)


# ---------------------------------------------------------------------------- kinematics
@pytest.mark.parametrize("name, rp", MACHINES, ids=IDS)
def test_ik_closes_every_rod_to_1e12(name, rp):
    X = poses(rp, 200, seed=1)
    k = inverse_kinematics(rp, X)
    th = k["theta"]
    assert th.shape == (200, 6) and np.all(np.abs(th) < math.pi)
    c = rp.base_points + rp.crank_length * (np.cos(th)[..., None] * rp.crank_directions
                                            + np.sin(th)[..., None] * np.array([0.0, 0.0, 1.0]))
    R = np.stack([_rotation(*x[3:]) for x in X])
    A = X[:, None, :3] + np.einsum("nab,ib->nia", R, rp.platform_points)
    res = np.abs(np.linalg.norm(A - c, axis=-1) - rp.rod_length)
    assert res.max() < 1e-12
    # the crank arm really is a length a from the pivot, turned about k_i
    assert np.abs(np.linalg.norm(c - rp.base_points, axis=-1) - rp.crank_length).max() < 1e-15
    assert np.abs(np.einsum("nia,ia->ni", c - rp.base_points, rp.crank_axes)).max() < 1e-15
    # one pose gives the batch's row
    np.testing.assert_array_equal(inverse_kinematics(rp, X[3])["theta"], th[3])


def _rotation(roll, pitch, yaw):
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Rx @ Ry


@pytest.mark.parametrize("name, rp", MACHINES, ids=IDS)
def test_fk_round_trip_to_1e10(name, rp):
    X = poses(rp, 60, seed=2)
    worst = 0.0
    for x in X:
        th = inverse_kinematics(rp, x)["theta"]
        back = forward_kinematics(rp, th)
        worst = max(worst, float(np.abs(back - x).max()))
        assert np.abs(inverse_kinematics(rp, back)["theta"] - th).max() < 1e-12
    assert worst < 1e-10


def test_fk_refuses_as_the_stewart_platforms_does():
    rp = load_rotary(EXAMPLE)
    th = inverse_kinematics(rp, rp.neutral_pose)["theta"]
    near = rp.neutral_pose + np.array([0.01, 0.0, 0.01, 0.02, 0.0, 0.0])
    with pytest.raises(FKError, match="did not converge in 1 steps"):
        forward_kinematics(rp, th, x0=near, max_iter=1)
    with pytest.raises(InputError, match="theta"):
        forward_kinematics(rp, np.full(6, np.nan))
    # a guess on the base plane lands on the mirror pose under it (the same tips, |A - c| = s): refused, not
    # returned, since the IK there gives other crank angles
    other = rp.neutral_pose.copy()
    other[2] = 0.0
    with pytest.raises(FKError, match="other branch"):
        forward_kinematics(rp, th, x0=other)


@pytest.mark.parametrize("name, rp", MACHINES, ids=IDS)
def test_rates_accelerations_and_jacobian_against_differences_of_the_position_ik(name, rp):
    h = 1e-5
    for t in np.linspace(0.0, 5.0, 7):
        x, dx, ddx = smooth(rp, t)
        k = inverse_kinematics(rp, x, dx, ddx)

        def th(s):
            return inverse_kinematics(rp, smooth(rp, s)[0])["theta"]

        fd1 = (th(t + h) - th(t - h)) / (2 * h)
        H = 1e-4                  # the second difference's own step (its rounding grows as 1 / H^2)
        fd2 = (th(t + H) - 2 * th(t) + th(t - H)) / H**2
        assert np.abs(k["dtheta"] - fd1).max() < 1e-8 * max(1.0, np.abs(fd1).max())
        assert np.abs(k["ddtheta"] - fd2).max() < 1e-5 * max(1.0, np.abs(fd2).max())
        # and against differences of the velocity IK (position-exact, so tighter)
        dth = [inverse_kinematics(rp, *smooth(rp, s)[:2])["dtheta"] for s in (t + h, t - h)]
        assert np.abs(k["ddtheta"] - (dth[0] - dth[1]) / (2 * h)).max() < 1e-7 * max(1.0, np.abs(fd2).max())
        J = jacobian(rp, x)
        fd = np.empty((6, 6))
        for j in range(6):
            e = np.zeros(6)
            e[j] = 1e-6
            fd[:, j] = (inverse_kinematics(rp, x + e)["theta"]
                        - inverse_kinematics(rp, x - e)["theta"]) / 2e-6
        assert np.abs(J - fd).max() < 1e-7 * np.abs(J).max()
        np.testing.assert_allclose(J @ dx, k["dtheta"], rtol=0, atol=1e-13)


def test_assembly_is_refused_by_name():
    rp = load_rotary(EXAMPLE)
    x = rp.neutral_pose.copy()
    x[2] = 1.0                  # far above what a 0.15 m crank and a 0.55 m rod reach
    with pytest.raises(AssemblyError, match="assembly leg 1"):
        inverse_kinematics(rp, x)
    X = np.tile(rp.neutral_pose, (3, 1))
    X[2, 0] = 0.5               # surge 0.5 m: the far legs cannot reach
    with pytest.raises(NoAssemblyError, match=r"x 2 .*assembly leg \d"):
        inverse_kinematics(rp, X)
    with pytest.raises(OutsideWorkspaceError):       # the same error is an OutsideWorkspaceError
        jacobian(rp, X)


def test_transmission_angle_is_the_rod_against_the_tips_motion():
    rp = load_rotary(EXAMPLE)
    X = poses(rp, 20, seed=3)
    mu = transmission_angles(rp, X)
    k = inverse_kinematics(rp, X)
    th = k["theta"]
    d = -np.sin(th)[..., None] * rp.crank_directions + np.cos(th)[..., None] * np.array([0.0, 0.0, 1.0])
    tip = rp.base_points + rp.crank_length * (np.cos(th)[..., None] * rp.crank_directions
                                              + np.sin(th)[..., None] * np.array([0.0, 0.0, 1.0]))
    rod = k["A"] - tip
    ref = np.arccos(np.einsum("nia,nia->ni", rod, d) / np.linalg.norm(rod, axis=-1))
    np.testing.assert_allclose(mu, ref, atol=1e-12)
    assert np.all((mu > 0) & (mu < math.pi / 2))
    # at the edge of the assembly the crank and the rod align: 90 deg
    lo, hi = 0.4, 0.8
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        x = rp.neutral_pose.copy()
        x[2] = mid
        try:
            inverse_kinematics(rp, x)
            lo = mid
        except AssemblyError:
            hi = mid
    x = rp.neutral_pose.copy()
    x[2] = lo
    assert math.degrees(transmission_angles(rp, x[None])[0, 0]) == pytest.approx(90.0, abs=0.01)


# ---------------------------------------------------------------------------- workspace
def test_workspace_margins_name_every_limit_and_are_positive_inside():
    from motionbase.machines.rotary6.workspace import excursions, margins_batch, motion_margins, pose_margins

    rp = load_rotary(EXAMPLE)
    m = pose_margins(rp, rp.neutral_pose)
    names = set(m)
    for i in range(1, 7):
        assert {f"assembly leg {i}", f"angle_range leg {i}", f"transmission leg {i}"} <= names
    assert {"heave_range", "attitude_range", "singular"} <= names
    assert min(m.values()) > 0
    th = inverse_kinematics(rp, rp.neutral_pose)["theta"]
    assert m["angle_range leg 1"] == pytest.approx(1.2 - th[0], rel=1e-12)
    mu = transmission_angles(rp, rp.neutral_pose[None])[0, 0]
    assert m["transmission leg 1"] == pytest.approx(math.radians(70) - mu, rel=1e-12)
    # the speed and torque limits along a motion
    X, DX, _ = smooth(rp, np.linspace(0, 1, 5))
    F = np.full((5, 6), 150.0)
    M, cols, dth = motion_margins(rp, X, DX, F)
    assert cols[-12:] == ([f"speed_max leg {i}" for i in range(1, 7)]
                          + [f"torque_range leg {i}" for i in range(1, 7)])
    np.testing.assert_allclose(M[:, -6:], 50.0)
    np.testing.assert_allclose(M[:, -12:-6], 6.0 - np.abs(dth))
    # a pose beyond the reach: assembly and the limits that need it are negative
    x = rp.neutral_pose.copy()
    x[0] = 0.5
    out = margins_batch(rp, x[None])
    assert min(v[0] for k, v in out.items() if k.startswith("assembly")) < 0
    assert out["singular"][0] == -np.inf
    # excursions: about +-0.1 m of surge and sway, +-0.06 m of heave, 11-17 deg of roll, pitch and yaw
    ex = excursions(rp)
    assert ex["heave"]["excursion"] == pytest.approx([0.41, 0.53])
    assert ex["surge"]["limited_by"][0].startswith("transmission leg")
    for dof, lo, hi in (("surge", 0.08, 0.12), ("sway", 0.08, 0.12), ("roll", 0.17, 0.3),
                        ("pitch", 0.17, 0.3),
                        ("yaw", 0.17, 0.3)):
        a, b = ex[dof]["excursion"]
        assert lo < -a < hi and lo < b < hi, (dof, a, b)


def test_forces_workspace_refuses_by_name():
    from motionbase.machines.rotary6.dynamics import motor_torques

    rp = load_rotary(EXAMPLE)
    x = rp.neutral_pose.copy()
    x[2] = 0.7
    with pytest.raises(OutsideWorkspaceError, match="heave_range"):
        motor_torques(rp, x)
    x = rp.neutral_pose.copy()
    x[3] = 1.7
    with pytest.raises(OutsideWorkspaceError, match="attitude"):
        motor_torques(rp, x)
    x = rp.neutral_pose.copy()
    x[0] = 0.5
    with pytest.raises(AssemblyError, match="assembly leg"):
        motor_torques(rp, x)
    with pytest.raises(InputError, match="ddx"):
        motor_torques(rp, rp.neutral_pose, None, [0, 0, np.nan, 0, 0, 0])


# ---------------------------------------------------------------------------- the capability view
@pytest.mark.parametrize("name, rp", MACHINES, ids=IDS)
def test_machine_declares_the_room(name, rp):
    from motionbase.machines.base import Machine

    m = machine(rp)
    assert isinstance(m, Machine) and m.name == "rotary6" and m.n_legs == 6 and m.kernel_id == 2
    assert m.dof_names == ("surge", "sway", "heave", "roll", "pitch", "yaw")
    assert m.dof_units == ("m", "m", "m", "rad", "rad", "rad")
    np.testing.assert_array_equal(m.neutral, rp.neutral_pose)
    np.testing.assert_array_equal(m.acceleration_max, [5.0, 5.0, 5.0, 4.0, 4.0, 4.0])
    np.testing.assert_array_equal(m.jerk_max, [50.0, 50.0, 50.0, 40.0, 40.0, 40.0])
    # park: level, centred, the lowest heave (1 mm steps) where the kernel finds every limit held at rest
    assert m.park[2] < m.neutral[2] and np.all(m.park[[0, 1, 3, 4, 5]] == 0)
    z = np.zeros(6)
    lim = m.limits(0.02)

    def bits(x):
        return m.evaluate(m.theta, lim, np.asarray(x, float), z, z, np.empty((6, 6)), np.empty(m.work_size),
                          np.empty(18))

    assert bits(m.park) == 0
    below = m.park.copy()
    below[2] -= 1e-3
    assert bits(below) != 0 or below[2] < rp.heave_range[0]
    if rp.angle_range is not None:
        np.testing.assert_array_equal(m.stroke, rp.angle_range)
        assert m.leg_speed_max == rp.speed_max
    else:
        th = [inverse_kinematics(rp, [0, 0, h, 0, 0, 0])["theta"] for h in rp.heave_range]
        np.testing.assert_allclose(m.stroke, [np.min(th), np.max(th)])
        assert m.leg_speed_max == math.inf
    # cues: at rest and level, gravity alone (fz = -g in aircraft axes)
    F, W = m.cues(m.neutral[None], z[None], z[None])
    np.testing.assert_allclose(F[0], [0.0, 0.0, -rp.gravity], atol=1e-12)
    np.testing.assert_allclose(W[0], 0.0, atol=0)


def test_the_example_is_sized_for_a_seated_person_and_its_drive():
    """examples/rotary.toml: 150 kg on the platform, 0.15 m cranks and 0.55 m rods (inside the 150-200 mm and
    400-600 mm of six-crank rigs), the neutral pose inside every limit, park found, the static torque a fifth
    of the drive's 200 N m, a 0.5 g heave acceleration inside the torque range."""
    from motionbase.machines.rotary6.dynamics import motor_torques

    rp = load_rotary(EXAMPLE)
    assert rp.shared.platform_mass == 150.0 and 0.15 <= rp.crank_length <= 0.2 and 0.4 <= rp.rod_length <= 0.6
    m = machine(rp)
    assert m.park[2] == pytest.approx(0.413)
    tau0 = motor_torques(rp, rp.neutral_pose)
    assert np.allclose(tau0, tau0[0]) and 30 < tau0[0] < 50
    up = motor_torques(rp, rp.neutral_pose, None, [0, 0, 4.9, 0, 0, 0])
    assert np.all(up < rp.torque_range[1]) and up[0] > 1.4 * tau0[0]
    text = EXAMPLE.read_text()
    assert 'machine = "rotary6"' in text and "150 kg" in text


# ---------------------------------------------------------------------------- the file
def _write(tmp_path, text: str) -> Path:
    p = tmp_path / "r.toml"
    p.write_text('machine = "rotary6"\n' + text)
    return p


BAD = [
    ("[legs]\nspeed_max = 1.0", r"legs: unknown table"),
    ("[motors]\nmodel = 'servo'", r"motors: unknown table"),
    ("colour = 3", r"colour: unknown key"),
    ("[geometry]\nbase_side = 2.0", r"geometry\.base_side: unknown key"),
    ("[cranks]\nlength = 0.2", r"cranks\.length: unknown key"),
    ("[platform]\nweight = 3.0", r"platform\.weight: unknown key"),
    ("[cockpit]\neyes = [0, 0, 1]", r"cockpit\.eyes: unknown key"),
    ("geometry = 3", r"geometry: must be a table"),
    ("[geometry]\nheave_range = [0.4, 0.5, 0.6]", r"geometry\.heave_range: expected two"),
    ("[geometry]\nheave_range = [0.5, 0.4]", r"geometry\.heave_range: two heights"),
    ("[geometry]\nneutral = [0, 0, 0.47]", r"geometry\.neutral: six finite values"),
    ("[geometry]\nneutral = [0, 0, 0.6, 0, 0, 0]",
     r"geometry\.neutral: heave 0\.6 m is outside geometry\.heave_range"),
    ("[geometry]\nneutral = [0, 0, 0.47, 1.6, 0, 0]", r"geometry\.neutral: roll and pitch"),
    ("[geometry]\nbase_radius = -0.6", r"geometry\.base_radius: must be >= 0"),
    ("[geometry]\ncrank_length = 0.0", r"geometry\.crank_length: must be > 0"),
    ("[geometry]\nrod_length = 'long'", r"geometry\.rod_length: expected a finite number"),
    ("[geometry]\nbase_half_angle_deg = 60.0", r"geometry\.base_half_angle_deg: must be in \[0, 60\)"),
    ("[geometry]\nrod_length = 0.3", r"geometry\.rod_length: leg 1 does not assemble at the neutral pose"),
    ("[geometry]\nsingular_cond = 1.0", r"geometry\.singular_cond: must be > 1"),
    ("[platform]\nmass = -1.0", r"platform\.mass: must be >= 0"),
    ("[platform]\ncom = [0, 0]", r"platform\.com"),
    ("[platform]\ninertia = [[1, 0, 0], [0, 1, 0], [0, 0, 5]]", r"platform\.inertia: violates the triangle"),
    ("[cranks]\nmass = -2.0", r"cranks\.mass: must be >= 0"),
    ("[cranks]\ninertia = 0.01",
     r"cranks\.inertia: 0\.01 kg m\^2 about the pivot is less than cranks\.mass \* cranks\.com\^2 = "
     r"0\.01125"),
    ("[cranks]\nmass = 4.0\ncom = 0.1", r"cranks\.inertia: 0\.02 .* less than .* = 0\.04"),
    ("[cranks]\nrod_mass = -0.8", r"cranks\.rod_mass: must be >= 0"),
    ("[cranks]\nangle_range = [1.2, -1.2]", r"cranks\.angle_range: needs -pi <= minimum < maximum <= pi"),
    ("[cranks]\nangle_range = [-4.0, 1.2]", r"cranks\.angle_range: needs -pi"),
    ("[cranks]\nangle_range = [-1.2]", r"cranks\.angle_range: expected two finite numbers"),
    ("[cranks]\nangle_range = 1.2", r"cranks\.angle_range: expected a list"),
    ("[cranks]\ntorque_range = [150.0, -150.0]", r"cranks\.torque_range: needs minimum < maximum"),
    ("[cranks]\nspeed_max = 0.0", r"cranks\.speed_max: must be > 0"),
    ("[cranks]\ntransmission_max_deg = 90.0", r"cranks\.transmission_max_deg: must be between 0 and 90"),
    ("[cranks]\nmass = true", r"cranks\.mass: expected a finite number"),
    ("[motion]\nacceleration_max = [5.0, 4.0, 4.0]",
     r"motion\.acceleration_max: needs 6 values \(surge, sway"),
    ("[motion]\njerk_max = [50, 50, 50, 40, 40, -1]", r"motion\.jerk_max: every value must be > 0"),
    ("gravity = -9.81", r"gravity: must be >= 0"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m.split(":")[0].replace("\\", "") for _, m in BAD])
def test_every_bad_file_is_refused_naming_the_key(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError, match=message) as err:
        load_rotary(path)
    assert str(err.value).startswith(f"{path}: ")
    # the machine model's loader picks the room by the machine key and says the same
    from motionbase.machines import load_machine

    with pytest.raises(ParameterError, match=message):
        load_machine(path)


def test_a_file_of_another_machine_and_unreadable_files_are_refused(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('machine = "stewart6"\n')
    with pytest.raises(ParameterError, match=r'machine: this file is not a "rotary6" one'):
        load_rotary(p)
    p.write_text('machine = "rotary6"\n[geometry\n')
    with pytest.raises(ParameterError):
        load_rotary(p)
    with pytest.raises(ParameterError):
        load_rotary(tmp_path / "missing.toml")


def test_defaults_and_every_key_read_back(tmp_path):
    rp = RotaryParameters()
    assert (rp.base_radius, rp.platform_radius, rp.base_half_angle_deg, rp.platform_half_angle_deg,
            rp.crank_length, rp.rod_length, rp.heave_range) == (0.6, 0.45, 12.0, 8.0, 0.15, 0.55,
                                                                (0.41, 0.53))
    assert (rp.crank_mass, rp.crank_com, rp.crank_inertia, rp.rod_mass) == (2.0, 0.075, 0.02, 0.8)
    assert rp.angle_range is rp.torque_range is rp.speed_max is rp.transmission_max_deg is None
    assert rp.shared.platform_mass == 150.0
    np.testing.assert_array_equal(rp.shared.platform_com, [0, 0, 0.3])
    np.testing.assert_array_equal(rp.shared.platform_inertia, np.diag([20.0, 20.0, 25.0]))
    np.testing.assert_array_equal(rp.neutral_pose, [0, 0, 0.47, 0, 0, 0])
    # an empty file is the defaults; a written file reads back to the same numbers
    p = _write(tmp_path, "")
    assert load_rotary(p).to_dict() == rp.to_dict()
    for src in (load_rotary(EXAMPLE), family(3)):
        p.write_text(src.to_toml("round trip"))
        assert load_rotary(p).to_dict() == src.to_dict()
    p.write_text(load_rotary(EXAMPLE).replace(neutral=(0.01, 0, 0.46, 0.02, 0, 0.03)).to_toml())
    assert load_rotary(p).neutral == (0.01, 0, 0.46, 0.02, 0, 0.03)


# ---------------------------------------------------------------------------- the docs
def test_model_page_carries_the_spec_rotary_section_and_its_defaults(tmp_path):
    """docs/model.md carries the spec's rotary6 section word for word, and its numbers are the code's
    defaults."""
    model = (ROOT / "docs" / "model.md").read_text()
    start = model.index("## The rotary hexapod")
    section = model[start:model.index("```\n", model.index("```toml", start) + 7) + 3].strip()
    spec = ROOT.parent / "shared" / "spec" / "model.md"
    if spec.exists():
        assert section in spec.read_text()
    rp = RotaryParameters()
    for key in ("base_radius", "platform_radius", "base_half_angle_deg", "platform_half_angle_deg",
                "crank_length", "rod_length"):
        assert float(re.search(rf"{key} = ([\d.]+)", section).group(1)) == getattr(rp, key)
    assert [float(v) for v in re.search(r"heave_range = \[([^\]]+)\]", section).group(1).split(",")] == \
        list(rp.heave_range)
    cranks = section[section.index("[cranks]"):]
    for key, value in (("mass", rp.crank_mass), ("com", rp.crank_com), ("inertia", rp.crank_inertia),
                       ("rod_mass", rp.rod_mass)):
        assert float(re.search(rf"\n{key} = ([\d.]+)", cranks).group(1)) == value
    assert "`mass = 150.0`" in section and "`com = [0.0, 0.0, 0.3]`" in section
    assert "`inertia = diag(20, 20, 25)`" in section
    # the spec's example limits load, and the machine is inside them at neutral
    block = section[section.index("```toml") + 7:section.rindex("```")]
    p = tmp_path / "spec_example.toml"
    p.write_text(block)
    spec_rp = load_rotary(p)
    assert spec_rp.angle_range == (-1.2, 1.2) and spec_rp.torque_range == (-150.0, 150.0)
    assert machine(spec_rp).park[2] < spec_rp.neutral_pose[2]


def test_the_actuator_table_is_controls_and_is_checked_there(tmp_path):
    """``[actuator]`` is motionbase.control's table on every machine: a rotary6 file keeps it as given (and
    writes it back), and the plant refuses a model it does not know, naming the key."""
    from motionbase.control import Plant
    from motionbase.control.actuators import ActuatorError

    rp = load_rotary(_write(tmp_path, "[actuator]\nmodel = 'electric'\ngear_ratio = 40\n"))
    assert dict(rp.shared.actuator) == {"model": "electric", "gear_ratio": 40}
    assert rp.to_dict()["actuator"] == {"model": "electric", "gear_ratio": 40}
    with pytest.raises(ActuatorError, match=r"actuator\.model: must be one of"):
        Plant(load_rotary(_write(tmp_path, "[actuator]\nmodel = 'servo'\n")))
