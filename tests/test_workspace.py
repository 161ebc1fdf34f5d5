"""Workspace, limits, envelope and singularities against references built here from scratch.

The reference geometry below does not use the library: rotation matrices, attachment
points, a complex-step task Jacobian, segment distances by numerical minimisation, and
bisection. Accelerations come from the Pinocchio route.
"""

import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize

from motionbase import MotionBaseModel
from motionbase import workspace as W
from motionbase.cli import main
from motionbase.params import ParameterError, Parameters

ALL_LIMITS = dict(length_range=np.array([0.7, 1.7]), force_range=np.array([-12000.0, 15000.0]),
                  speed_max=0.6, diameter=0.12, base_cone_deg=45.0, platform_cone_deg=55.0)


# ---------------------------------------------------------------------------
# the independent reference
# ---------------------------------------------------------------------------
def ref_points(p: Parameters, x):
    """Base points, platform points A_i (world), R; x may be complex (complex step)."""
    h, phi, psi = x
    th = np.deg2rad([90.0, 210.0, 330.0])
    ring = np.stack([np.cos(th), np.sin(th), np.zeros(3)], 1)
    u = p.base_side / math.sqrt(3) * ring
    mr = p.platform_side / math.sqrt(3) * ring
    c, s = np.cos(phi), np.sin(phi)
    Rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    c, s = np.cos(psi), np.sin(psi)
    Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    R = Rx @ Ry
    A = np.array([0, 0, h]) + mr @ R.T
    return u, A, R


def ref_lengths(p, x):
    u, A, _ = ref_points(p, x)
    return np.sqrt(np.sum((A - u) ** 2, axis=1))


def ref_jacobian(p, x):
    """dq/dx by complex step (exact to round-off, no library code)."""
    J = np.empty((3, 3))
    for j in range(3):
        xc = np.array(x, dtype=complex)
        xc[j] += 1e-30j
        J[:, j] = ref_lengths(p, xc).imag / 1e-30
    return J


_GRID = np.array([(s, t) for s in np.linspace(0, 1, 7) for t in np.linspace(0, 1, 7)])


def ref_distance(p0, p1, q0, q1, above=None):
    """Segment-segment distance by minimising over (s, t) in [0, 1]^2 from a grid of starts. With
    ``above``: when the grid alone proves the distance is above it (the distance moves at most
    ``|p1 - p0| ds + |q1 - q0| dt`` between grid points, so the minimum is within half of that of the
    grid's), that bound is returned without the minimisation."""
    def d2(z):
        s, t = z
        v = p0 + s * (p1 - p0) - q0 - t * (q1 - q0)
        return float(v @ v)

    # d2 on the 7 x 7 grid at once (the same function, vectorised), its smallest as the start
    P = p0[None] + _GRID[:, :1] * (p1 - p0)[None] - q0[None] - _GRID[:, 1:] * (q1 - q0)[None]
    start = tuple(_GRID[int(np.argmin(np.einsum("ij,ij->i", P, P)))])
    if above is not None:
        slack = 0.5 * (np.linalg.norm(p1 - p0) + np.linalg.norm(q1 - q0)) / 6
        if math.sqrt(d2(start)) - slack > above:
            return math.sqrt(d2(start)) - slack
    res = minimize(d2, start, bounds=[(0, 1), (0, 1)], method="L-BFGS-B",
                   options={"ftol": 1e-20, "gtol": 1e-14})
    return math.sqrt(min(res.fun, d2(start)))


def ref_violations(p: Parameters, x, det0_sign: float) -> list[str]:
    """Names of the pose limits violated at x."""
    h, phi, psi = x
    out = []
    if not p.heave_range[0] <= h <= p.heave_range[1]:
        out.append("heave_range")
    if max(abs(phi), abs(psi)) >= math.pi / 2:
        out.append("attitude_range")
    u, A, R = ref_points(p, x)
    e = (A - u) / ref_lengths(p, x)[:, None]
    q = ref_lengths(p, x)
    for i in range(3):
        if p.length_range is not None and not p.length_range[0] <= q[i] <= p.length_range[1]:
            out.append(f"length_range leg {i + 1}")
        if p.base_cone_deg is not None and math.degrees(math.acos(e[i, 2])) > p.base_cone_deg:
            out.append(f"base_cone leg {i + 1}")
        if p.platform_cone_deg is not None and math.degrees(math.acos(e[i] @ R[:, 2])) > p.platform_cone_deg:
            out.append(f"platform_cone leg {i + 1}")
    if p.diameter is not None:
        segs = [(u[i], A[i]) for i in range(3)] + [(np.zeros(3), np.array([0, 0, h]))]
        for i, j in ((0, 1), (0, 2), (1, 2), (0, 3), (1, 3), (2, 3)):
            if ref_distance(*segs[i], *segs[j], above=p.diameter) < p.diameter:
                out.append(f"interference legs {i + 1}-{'central' if j == 3 else j + 1}")
    L = p.platform_side / math.sqrt(3)
    J = ref_jacobian(p, x) * np.array([1, 1 / L, 1 / L])
    sv = np.linalg.svd(J, compute_uv=False)
    if np.sign(np.linalg.det(J)) != det0_sign or sv[0] / sv[-1] > p.singular_cond:
        out.append("singular")
    return out


def ref_excursion(p: Parameters, x0, axis, sign, step=0.002, tol=1e-11):
    det0 = np.sign(np.linalg.det(ref_jacobian(p, x0)))
    x = np.array(x0, float)
    s = 0.0
    while True:  # scan, then bisect
        x[axis] = x0[axis] + sign * (s + step)
        bad = ref_violations(p, x, det0)
        if bad:
            lo, hi = s, s + step
            break
        s += step
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        x[axis] = x0[axis] + sign * mid
        if ref_violations(p, x, det0):
            hi = mid
        else:
            lo = mid
    x[axis] = x0[axis] + sign * hi
    return x0[axis] + sign * lo, ref_violations(p, x, det0)


# machines where each pose limit binds at least once along some axis
MACHINES = {
    "defaults": {},
    "all_limits": ALL_LIMITS,
    "base_cone": {**ALL_LIMITS, "base_cone_deg": 30.0, "platform_cone_deg": 80.0},
    "interference": {**ALL_LIMITS, "diameter": 0.5, "platform_cone_deg": 89.0, "base_cone_deg": 80.0},
    "stroke": {**ALL_LIMITS, "length_range": np.array([0.9, 1.55]), "platform_cone_deg": 89.0,
               "base_cone_deg": 80.0},
}


@pytest.fixture(scope="module")
def models():
    return {k: W.build_workspace(Parameters(**v)) for k, v in MACHINES.items()}


@pytest.mark.parametrize("machine", list(MACHINES))
def test_excursions_match_bisection_on_the_reference_geometry(models, machine):
    model = models[machine]
    p = model.params
    got = W.excursions(model)
    for axis, name in enumerate(W.AXES):
        for end, sign in enumerate((-1.0, 1.0)):
            value, violated = ref_excursion(p, p.neutral_pose, axis, sign)
            assert got[name]["excursion"][end] == pytest.approx(value, abs=1e-9), (name, sign)
            assert got[name]["excursion_limited_by"][end] in violated


def test_every_pose_limit_binds_somewhere(models):
    seen = set()
    for model in models.values():
        for row in W.excursions(model).values():
            seen.update(n.rsplit(" leg", 1)[0].rsplit(" legs", 1)[0] for n in row["excursion_limited_by"])
    # attitude_range binds on the grid's edge (test_grid_...) and along motions (test_check_...)
    assert seen >= {"heave_range", "length_range", "base_cone", "platform_cone", "interference", "singular"}


@pytest.mark.parametrize("machine", ["all_limits", "stroke"])
def test_envelope_against_complex_step_jacobian_and_pinocchio(models, machine):
    model = models[machine]
    p = model.params
    x0 = p.neutral_pose
    env = W.envelope(model)
    J = ref_jacobian(p, x0)
    pin = MotionBaseModel(p)
    zero = np.zeros((1, 3))
    f0 = pin.inverse_dynamics(x0[None], zero, zero)[0]
    np.testing.assert_allclose(env["static_forces_N"], f0, rtol=1e-9)
    lo, hi = p.force_range
    for j, axis in enumerate(W.AXES):
        row = env[axis]
        leg = int(np.argmax(np.abs(J[:, j])))
        assert row["velocity_max"] == pytest.approx(p.speed_max / abs(J[leg, j]), rel=1e-12)
        assert row["velocity_limited_by"] == f"speed_max leg {leg + 1}"
        e = np.zeros((1, 3))
        e[0, j] = 1.0
        col = pin.inverse_dynamics(x0[None], zero, e)[0] - f0
        bounds = [sorted(((lo - f0[i]) / col[i], (hi - f0[i]) / col[i])) for i in range(3)]
        a_min, a_max = max(b[0] for b in bounds), min(b[1] for b in bounds)
        assert row["acceleration"] == pytest.approx([a_min, a_max], rel=1e-9)
        for a, name in zip(row["acceleration"], row["acceleration_limited_by"], strict=True):
            f = pin.inverse_dynamics(x0[None], zero, a * e)[0]  # at the bound one leg sits on its limit
            i = int(name[-1]) - 1
            assert min(abs(f[i] - lo), abs(f[i] - hi)) < 1e-6 * hi
            assert np.all(f >= lo - 1e-6) and np.all(f <= hi + 1e-6)


def test_envelope_is_null_without_rate_and_force_limits(models):
    env = W.envelope(models["defaults"])
    for axis in W.AXES:
        assert env[axis]["velocity_max"] is None and env[axis]["acceleration"] is None


def test_segment_distance_against_brute_force_sampling():
    from motionbase.workspace.limits import _segment_distance

    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 1.0, 801)
    cases = [rng.normal(size=(4, 3)) for _ in range(30)]
    base = rng.normal(size=3)
    cases.append(np.array([base, base + [1, 0, 0], base + [0, 0.3, 0], base + [1, 0.3, 0]]))  # parallel
    cases.append(np.array([base, base, base + [0, 1, 0], base + [2, 1, 0]]))  # a point
    for p0, p1, q0, q1 in cases:
        P = p0 + s[:, None] * (p1 - p0)
        Q = q0 + s[:, None] * (q1 - q0)
        brute = np.sqrt(((P[:, None] - Q[None]) ** 2).sum(-1)).min()
        d = _segment_distance(*p0, *p1, *q0, *q1)
        assert d <= brute + 1e-12 and brute - d < 1e-5 * (1 + np.abs(cases[0]).max())


def test_cone_angles_by_hand():
    p = Parameters(**ALL_LIMITS)
    model = W.build_workspace(p)
    rb, rp = p.base_side / math.sqrt(3), p.platform_side / math.sqrt(3)
    h = 1.25
    m = W.limit_margins(model, [h, 0.0, 0.0])[0]
    beta = math.atan((rb - rp) / h)  # level: every leg leans inwards by this much, platform normal = Z0
    names = W.POSE_LIMITS
    for i in range(3):
        base, plat = m[names.index(f"base_cone leg {i + 1}")], m[names.index(f"platform_cone leg {i + 1}")]
        assert base == pytest.approx(math.radians(45) - beta, abs=1e-13)
        assert plat == pytest.approx(math.radians(55) - beta, abs=1e-13)
    phi = 0.3  # roll: leg 1 stays in the Y0Z0 plane
    e1 = np.array([0.0, rp * math.cos(phi) - rb, h + rp * math.sin(phi)])
    e1 /= np.linalg.norm(e1)
    n = np.array([0.0, -math.sin(phi), math.cos(phi)])
    m = W.limit_margins(model, [h, phi, 0.0])[0]
    assert m[names.index("base_cone leg 1")] == pytest.approx(math.radians(45) - math.acos(e1[2]), abs=1e-13)
    assert m[names.index("platform_cone leg 1")] == pytest.approx(math.radians(55) - math.acos(e1 @ n),
                                                                  abs=1e-13)


def test_pose_margins_agree_with_the_reference_at_random_poses():
    p = Parameters(**MACHINES["interference"])
    model = W.build_workspace(p)
    rng = np.random.default_rng(7)
    X = np.column_stack([rng.uniform(0.9, 1.5, 200), rng.uniform(-1.6, 1.6, (200, 2))])
    check = W.check_poses(model, X)
    det0 = np.sign(np.linalg.det(ref_jacobian(p, p.neutral_pose)))
    for x, ok in zip(X, check.feasible, strict=True):
        assert ok == (not ref_violations(p, x, det0))


def test_static_forces_against_both_dynamics_routes():
    from motionbase import noc

    p = Parameters(**ALL_LIMITS)
    model = W.build_workspace(p)
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.uniform(1.0, 1.4, 40), rng.uniform(-0.3, 0.3, (40, 2))])
    f = W.static_forces(model, X)
    zero = np.zeros_like(X)
    np.testing.assert_allclose(f, noc.leg_forces(p, X, zero, zero), rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(f, MotionBaseModel(p).inverse_dynamics(X, zero, zero), rtol=1e-9, atol=1e-6)


def test_singular_pose_is_singular_and_holding_forces_diverge():
    p = Parameters()
    model = W.build_workspace(p)
    s = W.singularities(model)
    x_s = np.array(s["type_ii"]["pose"])
    J = ref_jacobian(p, x_s)
    L = p.platform_side / math.sqrt(3)
    sv = np.linalg.svd(J * np.array([1, 1 / L, 1 / L]), compute_uv=False)
    assert sv[-1] < 1e-8 * sv[0]
    assert s["type_ii"]["wrench_sigma_min"] < 1e-8  # the 6x6 wrench matrix loses rank there too
    # distance from neutral in the homogeneous metric
    d = np.sqrt(np.sum(np.array([1, L * L, L * L]) * (x_s - p.neutral_pose) ** 2))
    assert s["type_ii"]["distance_m"] == pytest.approx(d, rel=1e-9)
    # approach it from neutral: the static holding force grows like 1/distance
    x0 = p.neutral_pose
    gaps = np.array([1e-2, 1e-3, 1e-4, 1e-5])
    X = x_s - gaps[:, None] * (x_s - x0)
    f = np.abs(W.static_forces(model, X)).max(axis=1)
    assert np.all(np.diff(f) > 0)
    assert f[-1] > 1e3 * np.abs(W.static_forces(model, x0)).max()
    np.testing.assert_allclose(f[1:] * gaps[1:], f[-1] * gaps[-1], rtol=0.05)
    # no singular pose is nearer: sample poses closer than it and check det J keeps its sign
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(3000, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    X = x0 + 0.999 * d * rng.uniform(0, 1, (3000, 1)) * dirs / np.array([1, L, L])
    X = X[(X[:, 0] >= 1.0) & (X[:, 0] <= 1.4)]
    from motionbase.kinematics import task_jacobian

    assert np.all(np.linalg.det(task_jacobian(p, X)) > 0)
    # tr H = 0 (the paper's FK route) is not a singularity of the machine
    xt = np.array(s["paper_fk_trace_h"]["pose"])
    assert abs(W.trace_h(model, xt)[0]) < 1e-9
    assert W.check_poses(model, xt).cond[0] < 10


def test_wrench_matrix_loses_rank_with_the_task_jacobian():
    p = Parameters()
    model = W.build_workspace(p)
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(1.0, 1.4, 300), rng.uniform(-1.4, 1.4, (300, 2))])
    dW = np.linalg.det(W.wrench_matrix(model, X))
    dJ = np.linalg.det(W.homogeneous_jacobian(model, X))
    ratio = dW / dJ  # det W = det J~ times a factor that never vanishes
    assert np.all(np.abs(ratio) > 0.1) and np.all(np.sign(ratio) == np.sign(ratio[0]))
    W3 = W.wrench_matrix(model, X)[:, :, 3:]
    np.testing.assert_allclose(np.einsum("nji,njk->nik", W3, W3), np.broadcast_to(np.eye(3), (300, 3, 3)),
                               atol=1e-15)


def test_grid_matches_the_reference_and_attitude_binds_on_its_edge():
    p = Parameters(**ALL_LIMITS)
    model = W.build_workspace(p)
    g = W.workspace_grid(model, 9, capability=False)
    det0 = np.sign(np.linalg.det(ref_jacobian(p, p.neutral_pose)))
    for a, h in enumerate(g.h):
        for b, phi in enumerate(g.phi):
            for c, psi in enumerate(g.psi):
                assert g.feasible[a, b, c] == (not ref_violations(p, (h, phi, psi), det0))
    s = g.summary()
    assert s["volume_m_rad2"] == pytest.approx(g.reachable.sum() * 0.4 / 9 * (math.pi / 9) ** 2)
    d = W.workspace_grid(W.build_workspace(Parameters()), 21).summary()
    assert d["boundary_binding_counts"].get("attitude_range", 0) > 0  # default machine reaches +-90 deg


def test_report_schema_and_units():
    model = W.build_workspace(Parameters(**ALL_LIMITS))
    r = W.workspace_report(model, grid=11)
    assert set(r) >= {"neutral", "limits", "axes", "grid", "singularity"}
    for axis in W.AXES:
        row = r["axes"][axis]
        assert set(row) == {"excursion", "excursion_limited_by", "velocity_max", "velocity_limited_by",
                            "acceleration", "acceleration_limited_by"}
        names = row["excursion_limited_by"] + row["acceleration_limited_by"] + [row["velocity_limited_by"]]
        assert all(name in W.LIMIT_NAMES for name in names)
    assert r["limits"]["given"]["legs.diameter"] == 0.12 and r["limits"]["not_given"] == []
    json.dumps(r, allow_nan=False)


# ---------------------------------------------------------------------------
# motions and commands
# ---------------------------------------------------------------------------
def test_check_names_the_violations_of_the_papers_rph(tmp_path, capsys):
    from motionbase.kinematics import inverse_kinematics
    from motionbase.trajectory import manoeuvre

    f = tmp_path / "lim.toml"
    f.write_text("[legs]\nlength_range = [0.7, 1.7]\nspeed_max = 0.6\nforce_range = [-12000.0, 15000.0]\n")
    out = tmp_path / "c.json"
    assert main(["check", "--manoeuvre", "rph", "--params", str(f), "--output", str(out)]) == 1
    text = capsys.readouterr().out
    got = {v["limit"]: v for v in json.loads(out.read_text())["violations"]}
    traj = manoeuvre("rph")
    k = inverse_kinematics(Parameters(), traj.x, traj.dx)
    q1 = np.array([ref_lengths(Parameters(), x)[0] for x in traj.x])
    assert set(got) == {"length_range leg 1", "speed_max leg 1"}
    assert got["length_range leg 1"]["first_row"] == int(np.argmax(q1 > 1.7)) + 1
    assert got["length_range leg 1"]["worst_value"] == pytest.approx(q1.max(), rel=1e-12)
    assert got["speed_max leg 1"]["worst_value"] == pytest.approx(np.abs(k.dq[:, 0]).max(), rel=1e-12)
    assert "length_range leg 1: first at row" in text
    assert main(["check", "--manoeuvre", "heave", "--params", str(f)]) == 0
    assert capsys.readouterr().out.startswith("within limits")


def test_check_reports_attitude_and_forces(tmp_path, capsys):
    rows = ["t,h,phi,psi"] + [f"{t / 10},1.2,{0.3 * t},0.0" for t in range(0, 11)]
    f = tmp_path / "tilt.csv"
    f.write_text("\n".join(rows) + "\n")  # roll up to 3 rad: beyond +-90 deg
    p = tmp_path / "p.toml"
    p.write_text("[legs]\nforce_range = [-500.0, 500.0]\n")
    assert main(["check", "--trajectory", str(f), "--params", str(p)]) == 1
    text = capsys.readouterr().out
    assert "attitude_range: first at row" in text and "force_range leg 1" in text and "singular" in text


def test_workspace_command_prints_the_datasheet_and_writes_json_and_plots(tmp_path, capsys):
    f = tmp_path / "lim.toml"
    f.write_text("[legs]\nlength_range = [0.7, 1.7]\nspeed_max = 0.6\n")
    out = tmp_path / "w.json"
    assert main(["workspace", "--params", str(f), "--grid", "11", "--output", str(out),
                 "--plots", str(tmp_path / "plots")]) == 0
    text = capsys.readouterr().out
    assert "excursion from neutral" in text and "speed_max leg" in text
    r = json.loads(out.read_text())
    assert r["axes"]["heave"]["velocity_limited_by"].startswith("speed_max leg")
    names = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert names == ["force_capability.png", "heave_roll_binding.png", "roll_pitch_binding.png",
                     "roll_pitch_condition.png"]


BAD_LIMITS = [
    ("[legs]\nlength_range = [1.7, 0.7]\n", "legs.length_range"),
    ("[legs]\nforce_range = [15000.0, -12000.0]\n", "legs.force_range"),
    ("[legs]\ndiameter = -0.1\n", "legs.diameter"),
    ("[legs]\nspeed_max = 0.0\n", "legs.speed_max"),
    ("[joints]\nbase_cone_deg = 90.0\n", "joints.base_cone_deg"),
    ("[joints]\nplatform_cone_deg = 120.0\n", "joints.platform_cone_deg"),
    ("[geometry]\nneutral = [2.0, 0.0, 0.0]\n", "geometry.neutral"),
    ("[geometry]\nsingular_cond = 0.5\n", "geometry.singular_cond"),
]
COMMANDS = [["workspace"], ["check", "--manoeuvre", "heave"], ["size", "--manoeuvre", "heave"]]


def _exit_2_naming(capsys, argv, key):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and key in err and err.count("\n") == 1 and err.startswith("motionbase: error:")


@pytest.mark.parametrize(("text", "key"), BAD_LIMITS)
@pytest.mark.parametrize("command", COMMANDS)
def test_bad_limits_exit_2_naming_the_key(tmp_path, capsys, text, key, command):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    _exit_2_naming(capsys, [*command, "--params", str(f)], key)


def test_a_neutral_pose_beyond_a_limit_exits_2_naming_it(tmp_path, capsys):
    # inside the heave range, but the platform cone is exceeded there; check and size take the
    # motion as given (the neutral pose is not theirs), workspace starts from it
    f = tmp_path / "bad.toml"
    f.write_text("[geometry]\nneutral = [1.2, 0.6, 0.0]\n[joints]\nplatform_cone_deg = 55.0\n")
    _exit_2_naming(capsys, ["workspace", "--params", str(f)], "geometry.neutral")
    with pytest.raises(ParameterError, match="platform_cone leg"):
        W.build_workspace(Parameters(neutral=np.array([1.2, 0.6, 0.0]), platform_cone_deg=55.0))


def test_neutral_option_outside_the_workspace(capsys):
    assert main(["workspace", "--neutral", "1.2", "0", "2"]) == 2
    assert "--neutral" in capsys.readouterr().err


def test_parameter_limits_read_back():
    p = Parameters(**ALL_LIMITS, neutral=np.array([1.1, 0.05, -0.02]))
    import tomllib

    from motionbase.params import params_from_dict

    q = params_from_dict(tomllib.loads(p.to_toml()))
    assert q == p and q.limits_given()["joints.platform_cone_deg"] == 55.0
    with pytest.raises(ParameterError, match="legs.diameter"):
        Parameters(diameter=-1.0)


# ---------------------------------------------------------------------------
# the DOF manoeuvres are sized by the excursions
# ---------------------------------------------------------------------------
def test_dof_manoeuvres_run_about_the_neutral_pose_inside_the_workspace(tmp_path, capsys):
    """About ``geometry.neutral``, to the excursions from there: every pose inside the workspace even at
    the whole excursion (the segment from neutral to each end is, by the excursions' definition), and
    ``check --manoeuvre all`` passes; a neutral pose outside the workspace has no excursion to size by."""
    from motionbase.cli._common import manoeuvre_room
    from motionbase.trajectory import dof_manoeuvres

    def _sized(params, *args, **kwargs):
        return dof_manoeuvres(manoeuvre_room(params), *args, **kwargs)

    p = Parameters(neutral=np.array([1.25, 0.1, -0.05]), **ALL_LIMITS)
    model = W.build_workspace(p)
    ex = W.excursions(model)
    for extent in (0.8, 1.0):
        for m, axis in zip(_sized(p, samples=401, extent=extent), W.AXES, strict=True):
            x = m.trajectory.x
            np.testing.assert_allclose(x[[0, -1]], [p.neutral_pose] * 2, atol=1e-15)
            lo, hi = ex[axis]["excursion"]
            assert m.low == pytest.approx(p.neutral_pose[m.axis] + extent * (lo - p.neutral_pose[m.axis]))
            assert m.high == pytest.approx(p.neutral_pose[m.axis] + extent * (hi - p.neutral_pose[m.axis]))
            assert W.check_poses(model, x).feasible.all(), (axis, extent)
    f = tmp_path / "n.toml"
    f.write_text("[geometry]\nneutral = [1.25, 0.1, -0.05]\n[legs]\nlength_range = [0.7, 1.7]\n"
                 "force_range = [-12000.0, 15000.0]\nspeed_max = 0.6\ndiameter = 0.12\n"
                 "[joints]\nbase_cone_deg = 45.0\nplatform_cone_deg = 55.0\n")
    assert main(["check", "--manoeuvre", "all", "--params", str(f)]) == 0
    out = capsys.readouterr().out
    assert "\nh: " in "\n" + out and " m about 1.25 m (80 % of the way" in out
    assert "all: 3 of 3 DOF manoeuvres within limits" in out
    f.write_text("[geometry]\nneutral = [1.2, 0.6, 0.0]\n[joints]\nplatform_cone_deg = 55.0\n")
    _exit_2_naming(capsys, ["check", "--manoeuvre", "all", "--params", str(f)], "geometry.neutral")
