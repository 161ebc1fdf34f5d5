"""Identification: the regressor against both dynamics routes and Pinocchio's regressor, the base
parameters' rank and null space, round trips on synthetic data, physical consistency, the
excitation inside the limits, bad data."""

import json
import math

import numpy as np
import pytest

from motionbase import MotionBaseModel, fast, noc
from motionbase.cli import main
from motionbase.identification import (
    base_parameters,
    design_excitation,
    identify,
    is_consistent,
    parameter_names,
    parameters_of,
    regressor,
    regressor_pinocchio,
)
from motionbase.identification.fit import IdentificationError, rates_from_samples
from motionbase.params import load_params


def _motion(params, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = params.heave_range
    x = np.column_stack([rng.uniform(lo, hi, n), rng.uniform(-0.5, 0.5, (n, 2))])
    return x, rng.normal(0, 0.5, (n, 3)), rng.normal(0, 2.0, (n, 3))


@pytest.mark.parametrize("machine", ["params", "other_params"])
@pytest.mark.parametrize("identical", [True, False])
def test_regressor_equals_both_dynamics_routes(request, machine, identical):
    p = request.getfixturevalue(machine)
    x, dx, ddx = _motion(p, 60, seed=1)
    Y = regressor(p, x, dx, ddx, identical_legs=identical)
    pi = parameters_of(p, identical_legs=identical)
    f = np.einsum("nij,j->ni", Y, pi)
    peak = np.abs(f).max()
    assert np.abs(f - noc.leg_forces(p, x, dx, ddx)).max() < 1e-9 * peak
    assert np.abs(f - MotionBaseModel(p).inverse_dynamics(x, dx, ddx)).max() < 1e-9 * peak
    Yp = regressor_pinocchio(p, x[:20], dx[:20], ddx[:20], identical_legs=identical)
    assert np.abs(Yp - Y[:20]).max() < 1e-9 * np.abs(Y).max()


def test_base_parameters_have_exactly_the_rank_of_the_regressor(params):
    b = base_parameters(params)
    x, dx, ddx = _motion(params, 500, seed=5)
    Y = regressor(params, x, dx, ddx).reshape(-1, 30)
    norms = np.linalg.norm(Y, axis=0)
    live = norms > 1e-10 * norms.max()  # two columns are zero to round-off: they never act
    s = np.linalg.svd(Y[:, live] / norms[live], compute_uv=False)
    assert int(np.sum(s > 1e-9 * s[0])) == b.rank == 21
    names = parameter_names()
    assert {names[i] for i in b.zero} == {"lower.m", "lower.my"}
    assert "platform.m + 3 upper.m" in b.names
    assert "lower.Ixx + upper.Ixx" in b.names
    # f = Y_1 base: the base regressor reproduces the forces of the full one
    pi = parameters_of(params)
    np.testing.assert_allclose(b.matrix(Y) @ b.of(pi), Y @ pi, rtol=1e-9, atol=1e-9 * np.abs(Y @ pi).max())


def test_a_non_identifiable_direction_changes_no_force(params):
    """Move along the null space: a heavier upper link with a platform lighter by three times as
    much (and the inertia it adds about M taken back), the lower links' mass, their first moment
    along the beta axis: no leg force changes. A base parameter does change them."""
    b = base_parameters(params)
    x, dx, ddx = _motion(params, 200, seed=9)
    Y = regressor(params, x, dx, ddx)
    pi = parameters_of(params)
    names = parameter_names()
    d = np.zeros(30)
    delta = 2.0
    d[names.index("upper.m")] = delta
    for a, k in enumerate(b.independent):
        for c, j in enumerate(b.dependent):
            if j == names.index("upper.m") and b.beta[a, c]:
                d[k] -= b.beta[a, c] * delta
    d[names.index("lower.m")] = 3.0
    d[names.index("lower.my")] = 0.7
    assert np.allclose(b.of(pi + d), b.of(pi))
    f0, f1 = np.einsum("nij,j->ni", Y, pi), np.einsum("nij,j->ni", Y, pi + d)
    assert np.abs(f1 - f0).max() < 1e-9 * np.abs(f0).max()
    e = np.zeros(30)
    e[names.index("platform.m")] = 1.0
    assert np.abs(np.einsum("nij,j->ni", Y, pi + e) - f0).max() > 1.0  # 1 kg of payload is felt


def _data(truth, seconds=20.0, rate=200.0, seed=0):
    t = np.arange(int(seconds * rate)) / rate
    rng = np.random.default_rng(seed)
    x = np.zeros((t.size, 3))
    dx, ddx = np.zeros_like(x), np.zeros_like(x)
    for j, amp in enumerate((0.05, 0.1, 0.1)):
        for fr in (0.13, 0.29, 0.47, 0.71):
            ph = rng.uniform(0, 2 * np.pi)
            w = 2 * np.pi * fr
            x[:, j] += amp / 2 * np.sin(w * t + ph)
            dx[:, j] += amp / 2 * w * np.cos(w * t + ph)
            ddx[:, j] -= amp / 2 * w * w * np.sin(w * t + ph)
    x += truth.neutral_pose
    return t, x, dx, ddx, fast.leg_forces_batch(fast.build_model(truth), x, dx, ddx)


def _payload(
    prior, dm=85.0, dc=(0.03, -0.08, 0.1), dI=((60.0, 5.0, -3.0), (5.0, 40.0, 2.0), (-3.0, 2.0, 55.0))
):
    return prior.replace(
        platform_mass=prior.platform_mass + dm,
        platform_com=prior.platform_com + np.array(dc),
        platform_inertia=prior.platform_inertia + np.array(dI),
    )


@pytest.mark.parametrize("machine", ["params", "other_params"])
def test_round_trip_recovers_the_truth(request, machine):
    prior = request.getfixturevalue(machine)
    truth = _payload(prior)
    t, x, dx, ddx, f = _data(truth)
    res = identify(prior, t, x, dx, ddx, f)  # noise-free: to round-off
    np.testing.assert_allclose(
        res.pi, parameters_of(truth), rtol=1e-8, atol=1e-8 * np.abs(parameters_of(truth)).max()
    )
    assert not res.projected and res.least_squares_consistent
    # all base parameters from the data, groups split by the prior (the truth's links are the prior's)
    res = identify(prior, t, x, dx, ddx, f, known="none")
    np.testing.assert_allclose(
        res.base_estimate,
        base_parameters(prior).of(parameters_of(truth)),
        rtol=1e-7,
        atol=1e-7 * np.abs(parameters_of(truth)).max(),
    )
    # with 1 % of the peak as noise: inside a few standard deviations the fit reports
    rng = np.random.default_rng(3)
    fn = f + 0.01 * np.abs(f).max() * rng.normal(size=f.shape)
    res = identify(prior, t, x, dx, ddx, fn)
    true_base = res.base.of(parameters_of(truth))
    z = np.abs(res.base_estimate - true_base) / np.where(res.base_std > 0, res.base_std, np.inf)
    assert z.max() < 5.0
    assert abs(res.params.platform_mass / truth.platform_mass - 1) < 0.005
    assert np.linalg.norm(res.params.platform_com - truth.platform_com) < 5e-3


def test_inconsistent_least_squares_is_projected_to_a_consistent_set(params):
    """A thin plate (principal moments at the triangle inequality's edge) measured with heavy noise:
    plain least squares breaks the inequality; the constrained fit returns a realisable body."""
    plate = params.replace(
        platform_inertia=np.diag([400.0, 420.0, 820.0]), platform_com=np.array([0.0, 0.3, 0.0])
    )
    t, x, dx, ddx, f = _data(plate, seconds=4.0, rate=100.0, seed=2)
    projected = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        fn = f + 0.3 * np.abs(f).max() * rng.normal(size=f.shape)
        res = identify(params, t, x, dx, ddx, fn, holdout=0.0)
        assert is_consistent(res.pi[:10])
        assert res.params.platform_mass > 0  # a valid Parameters (validated on construction)
        if res.projected:
            projected += 1
            assert not res.least_squares_consistent and "not physically consistent" in res.notes[0]
            # the constrained fit is the best consistent one: no worse than the nearest consistent
            # point to the plain least-squares estimate (its pseudo-inertia with eigenvalues clipped)
            from motionbase.identification.fit import _from_pseudo, pseudo_inertia

            Y = regressor(params, x, dx, ddx).reshape(-1, 30)
            pi = parameters_of(params)
            y = fn.reshape(-1) - Y[:, 10:] @ pi[10:]
            ls = np.linalg.lstsq(Y[:, :10], y, rcond=None)[0]
            w, V = np.linalg.eigh(pseudo_inertia(ls))
            clipped = _from_pseudo((V * np.maximum(w, 0.0)) @ V.T)
            r_fit = np.linalg.norm(Y[:, :10] @ res.pi[:10] - y)
            r_clip = np.linalg.norm(Y[:, :10] @ clipped - y)
            assert r_fit <= r_clip * (1 + 1e-9)
            assert r_fit >= np.linalg.norm(Y[:, :10] @ ls - y)  # and no better than unconstrained
    assert projected >= 1


def test_standing_still_says_what_cannot_be_identified(params):
    t = np.arange(200) / 100.0
    x = np.broadcast_to(params.neutral_pose, (200, 3)).copy()
    zero = np.zeros_like(x)
    f = fast.leg_forces_batch(fast.build_model(params), x, zero, zero)
    with pytest.raises(IdentificationError, match="do not excite .*platform.Ixx"):
        identify(params, t, x, zero, zero, f)


def test_the_spline_halves_the_amplitude_at_its_cut_off():
    t = np.arange(0, 20, 1e-3)
    for f, gain in ((1.0, 1.0), (5.0, 0.5), (10.0, 1 / 17)):
        x = np.sin(2 * np.pi * f * t)[:, None]
        d1, _ = rates_from_samples(t, x, 5.0)
        mid = slice(4000, -4000)
        assert np.abs(d1[mid, 0]).max() / (2 * np.pi * f) == pytest.approx(gain, rel=0.02)


def test_excitation_stays_inside_every_limit_and_excites(tmp_path, capsys):
    from motionbase.trajectory import load_trajectory_csv
    from motionbase.workspace import build_workspace, check_motion

    f = tmp_path / "lim.toml"
    f.write_text(
        "[legs]\nlength_range = [0.75, 1.65]\nspeed_max = 0.5\nforce_range = [-12000.0, 15000.0]\n"
        "[joints]\nplatform_cone_deg = 55.0\n"
    )
    out = tmp_path / "excite.csv"
    assert (
        main(
            [
                "excite",
                "--params",
                str(f),
                "--duration",
                "12",
                "--harmonics",
                "3",
                "--rate",
                "200",
                "--output",
                str(out),
            ]
        )
        == 0
    )
    assert "condition number" in capsys.readouterr().out
    traj = load_trajectory_csv(str(out))
    p = load_params(f)
    violations, _ = check_motion(build_workspace(p), traj.x, traj.dx, traj.ddx)
    assert violations == []
    np.testing.assert_allclose(traj.x[[0, -1]], [p.neutral_pose] * 2, atol=1e-12)
    np.testing.assert_allclose(traj.dx[[0, -1]], 0.0, atol=1e-12)
    e = design_excitation(p, duration=12.0, harmonics=3, rate=50.0)
    assert e.condition_number < 20 and max(e.limit_share_used.values()) <= 0.9 + 1e-9


def test_identify_command_writes_a_parameter_file_everything_accepts(tmp_path, capsys, params):
    truth = _payload(params)
    t, x, dx, ddx, f = _data(truth, seconds=10.0, rate=200.0)
    rng = np.random.default_rng(0)
    rows = ["t,h,phi,psi,f1,f2,f3"] + [
        ",".join(repr(float(v)) for v in (t[k], *x[k], *f[k])) for k in range(t.size)
    ]
    data = tmp_path / "data.csv"
    data.write_text("\n".join(rows) + "\n")
    out, report = tmp_path / "identified.toml", tmp_path / "report.json"
    assert main(["identify", "--data", str(data), "--output", str(out), "--report", str(report)]) == 0
    text = capsys.readouterr().out
    assert "platform: mass" in text
    ident = load_params(out)
    assert (
        abs(ident.platform_mass - truth.platform_mass) < 0.01 * truth.platform_mass
    )  # rates from the spline
    rep = json.loads(report.read_text())
    assert rep["data"]["rates"].startswith("penalised cubic smoothing spline")
    assert {r["name"] for r in rep["base_parameters"]} >= {"platform.m + 3 upper.m", "platform.mx"}
    assert "legs.upper_mass" not in rep["unknown"] and "upper.m" in rep["from_prior"]
    assert main(["forces", "--manoeuvre", "rph", "--params", str(out)]) == 0
    assert rng is not None


BAD = [
    ("t,h,phi,psi,f1,f2,f3\n" + "".join(f"{k / 100},1.2,0,0,1,1,1\n" for k in range(10)), "at least 20 rows"),
    ("t,h,phi,psi,f1,f2\n0,1.2,0,0,1,1\n", "missing column"),
    (
        "t,h,phi,psi,f1,f2,f3\n"
        + "".join(f"{k / 100},1.2,0,0,{'nan' if k == 7 else 1},1,1\n" for k in range(30)),
        "row 8",
    ),
    (
        "t,h,phi,psi,f1,f2,f3\n"
        + "".join(f"{(k if k != 12 else 3) / 100},1.2,0,0,1,1,1\n" for k in range(30)),
        "row 13",
    ),
    (
        "t,h,phi,psi,f1,f2,f3\n" + "".join(f"{k / 100},1.2,0,0,3754.4,926.0,926.0\n" for k in range(100)),
        "do not excite",
    ),
]


@pytest.mark.parametrize(("text", "what"), BAD)
def test_bad_data_exit_2_with_the_row_or_the_reason(tmp_path, capsys, text, what):
    data = tmp_path / "d.csv"
    data.write_text(text)
    out = tmp_path / "i.toml"
    assert main(["identify", "--data", str(data), "--output", str(out)]) == 2
    err = capsys.readouterr().err
    assert what in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("cond", [1.0, 12.0, 80.0, 130.0, 3e3, 1e9, 1e13])
def test_excitation_condition_number_is_numpys(cond):
    """The design's objective, a tall matrix's condition number with its columns scaled to unit norm,
    against NumPy's SVD-based ``cond`` of the scaled matrix, on both sides of the Gram route's 100
    (matrices of a known condition: random orthonormal factors about the singular values)."""
    from motionbase.identification.excitation import condition_number

    rng = np.random.default_rng(int(math.log10(cond) * 10))
    U, _ = np.linalg.qr(rng.normal(size=(1200, 10)))
    V, _ = np.linalg.qr(rng.normal(size=(10, 10)))
    Y = (U * np.geomspace(1.0, 1.0 / cond, 10)) @ V.T * rng.uniform(0.1, 10.0, 10)
    ref = np.linalg.cond(Y / np.linalg.norm(Y, axis=0))
    assert condition_number(Y) == pytest.approx(ref, rel=1e-11)
    assert condition_number(np.zeros((50, 3))) == 1e300    # no motion at all


def test_the_design_objective_is_the_regressors_condition(params):
    """``_cond`` along a motion is the condition number of the platform's regressor on it (the
    regressor's own test ties it to both dynamics routes)."""
    from motionbase.identification.excitation import _cond
    from motionbase.identification.regressor import N_BODY, regressor

    t = np.linspace(0.0, 4.0, 200)[:, None]
    w, a, p = np.array([[1.3, 2.1, 3.4]]), np.array([[0.1, 0.3, 0.3]]), np.array([[0.0, 0.7, 1.9]])
    x = np.array([[1.2, 0.0, 0.0]]) + a * np.sin(w * t + p)
    dx, ddx = a * w * np.cos(w * t + p), -a * w**2 * np.sin(w * t + p)
    Y = regressor(params, x, dx, ddx, platform_only=True).reshape(-1, N_BODY)
    assert _cond(params, x, dx, ddx) == pytest.approx(np.linalg.cond(Y / np.linalg.norm(Y, axis=0)),
                                                      rel=1e-9)
