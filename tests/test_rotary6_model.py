"""The rotary hexapod behind the machine model (``motionbase.load_machine``, docs/python-api.md): the same
script, names, shapes and types as the other machines, each answer checked against a reference it does not
compute itself (finite differences of the IK, the IK itself, the other routes, the leg forces, the room's
margins, the guard's kernel). On ``examples/rotary.toml`` and a file of the seeded family."""

from __future__ import annotations

import numpy as np
import pytest
from test_rotary6 import EXAMPLE, family

import motionbase
from motionbase.errors import InputError
from motionbase.machines import Machine, MachineModel, load_machine, machine_name
from motionbase.machines.base import LegMotion, PoseMotion

STEWART = EXAMPLE.parent / "stewart.toml"


@pytest.fixture(scope="module", params=("example", "family"))
def model(request, tmp_path_factory) -> MachineModel:
    if request.param == "example":
        return load_machine(EXAMPLE)
    path = tmp_path_factory.mktemp("rotary6") / "family.toml"
    path.write_text(family(5).to_toml("a member of the test family"))
    return load_machine(path)


def motion(m: MachineModel, n: int = 7, seed: int = 0):
    """``n`` samples about the neutral pose: +-1 cm, +-0.03 rad; rates and accelerations of a brisk motion."""
    rng = np.random.default_rng(seed)
    amp = np.array([0.01 if u == "m" else 0.03 for u in m.dof_units])
    x = m.neutral + amp * rng.uniform(-1, 1, (n, m.n_dof))
    return x, 10 * amp * rng.uniform(-1, 1, (n, m.n_dof)), 100 * amp * rng.uniform(-1, 1, (n, m.n_dof))


def run_everything(m: MachineModel) -> dict:
    """Every method once with a batch and once with one sample: (type, shape in the symbols N, n, m)."""
    x, dx, ddx = motion(m, 5)
    dims = {"N": 5, "n": m.n_dof, "m": m.n_legs}

    def shape(a, *expect):
        if isinstance(a, float):
            return ("float",)
        want = tuple(dims[e] for e in expect)
        return (type(a).__name__, *(expect if np.shape(a) == want else np.shape(a)))

    out = {}
    for tag, (X, DX, DDX) in (("batch", (x, dx, ddx)), ("one", (x[0], dx[0], ddx[0]))):
        N = ("N",) if tag == "batch" else ()
        k = m.inverse_kinematics(X, DX, DDX)
        fk = m.forward_kinematics(k.q, k.dq, x0=m.neutral)
        out[tag] = {
            "ik": (type(k).__name__, shape(k.q, *N, "m"), shape(k.dq, *N, "m"), shape(k.ddq, *N, "m")),
            "fk": (type(fk).__name__, shape(fk.x, *N, "n"), shape(fk.dx, *N, "n")),
            "jacobian": shape(m.jacobian(X), *N, "m", "n"),
            "condition": shape(m.condition(X), *N),
            "mass_matrix": shape(m.mass_matrix(X), *N, "n", "n"),
            **{f"leg_forces {r}": shape(m.leg_forces(X, DX, DDX, route=r), *N, "m") for r in m.routes},
            "forward_dynamics": shape(m.forward_dynamics(X, DX, m.leg_forces(X, DX, DDX)), *N, "n"),
        }
    out["names"] = (len(m.dof_names) == m.n_dof, len(m.leg_names) == m.n_legs, type(m.machine).__name__,
                    m.routes)
    p = m.pinocchio()
    out["pinocchio"] = tuple(type(getattr(p, k)).__name__ for k in ("model", "data", "constraint_models",
                                                                    "constraint_datas"))
    return out


def test_the_same_script_gives_the_same_types_and_shapes_as_on_the_stewart_platform():
    rotary, stewart = load_machine(EXAMPLE), load_machine(STEWART)
    assert (rotary.n_dof, rotary.n_legs, rotary.name) == (6, 6, "rotary6")
    assert run_everything(rotary) == run_everything(stewart)


def test_names_and_the_capability_view(model):
    m = model
    assert isinstance(m.machine, Machine) and m.machine.params is m.params
    assert m.name == "rotary6" == machine_name(m.params) and type(m.params).__name__ == "RotaryParameters"
    assert m.dof_names == ("surge", "sway", "heave", "roll", "pitch", "yaw") == m.machine.dof_names
    assert m.dof_units == ("m", "m", "m", "rad", "rad", "rad")
    assert m.leg_names == tuple(str(i) for i in range(1, 7))
    assert m.routes == ("analytic", "pinocchio", "compiled") and m.route_aliases == {}
    assert repr(m).startswith("<MachineModel rotary6: 6 DOF (surge, sway, heave, roll, pitch, yaw), 6 legs")
    assert motionbase.load_machine(str(EXAMPLE)).name == "rotary6"


def test_inverse_then_forward_kinematics_round_trip(model):
    x, dx, _ = motion(model)
    k = model.inverse_kinematics(x, dx)
    assert isinstance(k, LegMotion)
    for x0 in (None, model.neutral):
        fk = model.forward_kinematics(k.q, k.dq, x0=x0)
        assert isinstance(fk, PoseMotion)
        assert np.abs(fk.x - x).max() < 1e-10 and np.abs(fk.dx - dx).max() < 1e-10
    assert np.abs(model.inverse_kinematics(fk.x).q - k.q).max() < 1e-12


def test_jacobian_against_central_differences_of_the_ik(model):
    x, dx, _ = motion(model, 4, seed=1)
    J = model.jacobian(x)
    h = 1e-6
    fd = np.empty_like(J)
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        fd[:, :, j] = (model.inverse_kinematics(x + e).q - model.inverse_kinematics(x - e).q) / (2 * h)
    assert np.abs(J - fd).max() < 1e-7 * np.abs(J).max()
    assert np.abs(model.inverse_kinematics(x, dx).dq - np.einsum("nij,nj->ni", J, dx)).max() < 1e-12


def test_leg_accelerations_against_differences_of_the_leg_rates_in_time(model):
    x, dx, ddx = motion(model, 4, seed=2)
    t = 1e-5

    def dq(s):
        return model.inverse_kinematics(x + dx * s + 0.5 * ddx * s * s, dx + ddx * s).dq

    k = model.inverse_kinematics(x, dx, ddx)
    assert np.abs(k.ddq - (dq(t) - dq(-t)) / (2 * t)).max() < 1e-6 * max(1.0, np.abs(k.ddq).max())


def test_the_three_leg_force_routes_agree(model):
    x, dx, ddx = motion(model, 5, seed=3)
    F = {r: model.leg_forces(x, dx, ddx, route=r) for r in model.routes}
    peak = np.abs(F["analytic"]).max()
    assert peak > 30.0
    for r in ("pinocchio", "compiled"):
        assert np.abs(F[r] - F["analytic"]).max() < 1e-6 * peak, r


def test_forward_dynamics_inverts_every_leg_force_route(model):
    x, dx, ddx = motion(model, 5, seed=4)
    for r in model.routes:
        back = model.forward_dynamics(x, dx, model.leg_forces(x, dx, ddx, route=r))
        assert np.abs(back - ddx).max() < 1e-8 * np.abs(ddx).max(), r


def test_mass_matrix_is_the_linear_part_of_the_leg_forces(model):
    x, dx, ddx = motion(model, 5, seed=5)
    M, J = model.mass_matrix(x), model.jacobian(x)
    Mddx = np.einsum("nij,nj->ni", M, ddx)
    for r in model.routes:
        df = model.leg_forces(x, dx, ddx, route=r) - model.leg_forces(x, dx, None, route=r)
        assert np.abs(np.einsum("nji,nj->ni", J, df) - Mddx).max() < 1e-7 * np.abs(Mddx).max(), r
    assert np.abs(M - np.swapaxes(M, 1, 2)).max() < 1e-9 * np.abs(M).max()
    assert (np.linalg.eigvalsh(M) > 0).all()


def test_one_sample_and_batched_calls_agree(model):
    x, dx, ddx = motion(model, 3, seed=6)
    k = model.inverse_kinematics(x, dx, ddx)
    F = {r: model.leg_forces(x, dx, ddx, route=r) for r in model.routes}
    fd = model.forward_dynamics(x, dx, F["analytic"])
    M, J, c = model.mass_matrix(x), model.jacobian(x), model.condition(x)
    for i in range(3):
        ki = model.inverse_kinematics(x[i], dx[i], ddx[i])
        for a, b in ((ki.q, k.q[i]), (ki.dq, k.dq[i]), (ki.ddq, k.ddq[i])):
            assert a.shape == (6,) and np.allclose(a, b, rtol=0, atol=1e-12)
        for r in model.routes:
            fi = model.leg_forces(x[i], dx[i], ddx[i], route=r)
            assert fi.shape == (6,) and np.abs(fi - F[r][i]).max() < 1e-9 * np.abs(F[r]).max()
            assert np.allclose(model.leg_forces(list(x[i]), list(dx[i]), list(ddx[i]), route=r), fi,
                               rtol=0, atol=1e-9)
        assert np.abs(model.forward_dynamics(x[i], dx[i], F["analytic"][i]) - fd[i]).max() < 1e-9
        assert np.allclose(model.mass_matrix(x[i]), M[i], rtol=1e-12, atol=1e-9)
        assert np.array_equal(model.jacobian(x[i]), J[i])
        assert model.condition(x[i]) == pytest.approx(c[i], rel=1e-12)
    assert np.array_equal(model.leg_forces(x[0]), model.leg_forces(x[0], np.zeros(6), np.zeros(6)))


def test_the_compiled_route_agrees_with_the_guards_kernel(model):
    mc = model.machine
    x, dx, ddx = motion(model, 3, seed=7)
    for i in range(3):
        out = np.empty(18)
        mc.evaluate(mc.theta, mc.limits(0.0), x[i], dx[i], ddx[i], np.empty((6, 6)), np.empty(mc.work_size),
                    out)
        k = model.inverse_kinematics(x[i], dx[i])
        assert np.abs(out[:6] - k.q).max() < 1e-12 and np.abs(out[6:12] - k.dq).max() < 1e-12
        f = model.leg_forces(x[i], dx[i], ddx[i], route="compiled")
        assert np.abs(out[12:] - f).max() < 1e-9 * np.abs(f).max()


def test_condition_is_the_homogeneous_one(model):
    from motionbase.machines.rotary6.workspace import margins_batch

    x, _, _ = motion(model, 4, seed=8)
    c = model.condition(x)
    J = model.jacobian(x)
    J[:, :, 3:] /= model.params.platform_radius
    np.testing.assert_allclose(c, np.linalg.cond(J), rtol=1e-9)
    ref = model.params.shared.singular_cond - margins_batch(model.params, x)["singular"]
    np.testing.assert_allclose(c, ref,
                               rtol=1e-9)


def test_pinocchio_objects_close_the_loops_and_map_back(model):
    from motionbase.pinocchio_model import loop_jacobian, loop_residual

    p = model.pinocchio()
    assert p is model.pinocchio()
    assert len(p.constraint_models) == len(p.constraint_datas) == 6 and len(p.chain.actuated_v) == 6
    x, dx, ddx = motion(model, 3, seed=9)
    q, v, a = p.tree_state(x, dx, ddx)
    assert q.shape == (3, p.model.nq) and v.shape == a.shape == (3, p.model.nv)
    assert np.abs(p.task_of(q) - x).max() == 0.0
    k = model.inverse_kinematics(x, dx)
    for i in range(3):
        assert np.abs(loop_residual(p.chain, q[i])).max() < 1e-12
        assert np.abs(loop_jacobian(p.chain, q[i]) @ v[i]).max() < 1e-12
        assert np.abs(q[i, p.chain.actuated_v] - k.q[i]).max() < 1e-12     # the actuators are the cranks
        assert np.abs(v[i, p.chain.actuated_v] - k.dq[i]).max() < 1e-12


def test_bad_input_is_refused_by_name(model):
    with pytest.raises(InputError, match="x"):
        model.leg_forces(np.full(6, np.nan))
    with pytest.raises(InputError, match="transpose"):
        model.jacobian(np.tile(model.neutral, (8, 1)).T)
    with pytest.raises(InputError, match="dx"):
        model.inverse_kinematics(np.tile(model.neutral, (4, 1)), model.neutral)
    x = model.neutral.copy()
    x[2] += 10.0
    for route in model.routes:
        with pytest.raises(motionbase.OutsideWorkspaceError):
            model.leg_forces(x, route=route)
    with pytest.raises(motionbase.errors.NoAssemblyError, match="assembly leg"):
        model.inverse_kinematics(x)


def test_forward_dynamics_derivatives_against_differences(model):
    """The machine model's analytical derivatives (Pinocchio's, through the room's tree state) against
    central differences of the compiled forward dynamics, to 1e-6 of each block's size."""
    x, dx, ddx = motion(model, 2, seed=10)
    f = model.leg_forces(x, dx, ddx)
    ax, av, af = model.forward_dynamics_derivatives(x, dx, f)
    for i in range(2):
        for got, arg, h in ((ax[i], 0, 1e-6), (av[i], 1, 1e-6), (af[i], 2, 1e-3)):
            fd = np.empty_like(got)
            for j in range(got.shape[1]):
                args = [x[i].copy(), dx[i].copy(), f[i].copy()]
                args[arg][j] += h
                up = model.forward_dynamics(*args)
                args[arg][j] -= 2 * h
                fd[:, j] = (up - model.forward_dynamics(*args)) / (2 * h)
            assert np.abs(got - fd).max() < 1e-6 * max(1.0, np.abs(got).max())
