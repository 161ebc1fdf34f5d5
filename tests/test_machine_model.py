"""The machine model (``motionbase.load_machine``, docs/python-api.md): one API for every machine, each
answer checked against a reference it does not compute itself.

The checks are written once (functions of a model) and run on both machines: the paper's machine
(defaults, and ``examples/limits.toml``) and the Stewart platform (``examples/stewart.toml``, and a
copy with other radii written here). References: finite differences of the IK (Jacobian, leg
accelerations), the IK itself (forward kinematics), the other routes (leg forces), the leg forces
(forward dynamics, mass matrix), the rooms' own condition numbers and the guard's kernel.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import motionbase
from motionbase.errors import InputError
from motionbase.machines import Machine, MachineModel, load_machine
from motionbase.machines.base import LegMotion, PoseMotion

ROOT = Path(__file__).resolve().parents[1]
STEWART = ROOT / "examples" / "stewart.toml"


def _other_stewart(folder: Path) -> Path:
    """examples/stewart.toml with other radii and half angles (and no stroke limit)."""
    text = STEWART.read_text()
    for old, new in (("base_radius = 1.0 ", "base_radius = 1.15 "),
                     ("platform_radius = 0.52 ", "platform_radius = 0.61 "),
                     ("base_half_angle_deg = 7.0 ", "base_half_angle_deg = 9.0 "),
                     ("platform_half_angle_deg = 12.0 ", "platform_half_angle_deg = 17.0 "),
                     ("length_range = [1.078, 1.369]", "# length_range")):
        assert old in text, old
        text = text.replace(old, new)
    path = folder / "other_stewart.toml"
    path.write_text(text)
    return path


FILES = ("default", "limits", "stewart", "other_stewart")


@pytest.fixture(scope="module", params=FILES)
def model(request, tmp_path_factory) -> MachineModel:
    name = request.param
    if name == "default":
        return load_machine()
    if name == "limits":
        return load_machine(ROOT / "examples" / "limits.toml")
    if name == "stewart":
        return load_machine(STEWART)
    return load_machine(_other_stewart(tmp_path_factory.mktemp("machine_model")))


def motion(m: MachineModel, n: int = 7, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` samples about the neutral pose: lengths +-3 cm (+-2 cm for heave), angles +-0.1 rad; rates
    and accelerations of a brisk motion."""
    rng = np.random.default_rng(seed)
    amp = np.array([0.03 if u == "m" else 0.1 for u in m.dof_units])
    x = m.neutral + amp * rng.uniform(-1, 1, (n, m.n_dof))
    dx = 3 * amp * rng.uniform(-1, 1, (n, m.n_dof))
    ddx = 30 * amp * rng.uniform(-1, 1, (n, m.n_dof))
    return x, dx, ddx


# ---------------------------------------------------------------------------
# the same script on every machine
# ---------------------------------------------------------------------------
def run_everything(m: MachineModel) -> dict:
    """Every method once with a batch and once with one sample; what came back, as (type, shape in
    the symbols N, n, m): the same for every machine."""
    x, dx, ddx = motion(m, 5)
    dims = {"N": 5, "n": m.n_dof, "m": m.n_legs}

    def shape(a, *expect):   # (type, the expected symbols) when the shape is that, else the shape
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
                    type(m.params).__name__ in ("Parameters", "StewartParameters"), m.routes)
    p = m.pinocchio()
    out["pinocchio"] = tuple(type(getattr(p, k)).__name__ for k in ("model", "data", "constraint_models",
                                                                    "constraint_datas"))
    return out


def test_the_same_script_gives_the_same_types_and_shapes_on_both_machines():
    paper, stewart = load_machine(), load_machine(STEWART)
    assert (paper.n_dof, paper.n_legs, stewart.n_dof, stewart.n_legs) == (3, 3, 6, 6)
    a, b = run_everything(paper), run_everything(stewart)
    assert a == b
    legs = ("ndarray", "N", "m")
    assert a["batch"]["ik"] == ("LegMotion", legs, legs, legs)
    assert a["one"]["fk"] == ("PoseMotion", ("ndarray", "n"), ("ndarray", "n"))
    assert a["batch"]["jacobian"] == ("ndarray", "N", "m", "n")
    assert a["one"]["jacobian"] == ("ndarray", "m", "n")
    assert a["batch"]["mass_matrix"] == ("ndarray", "N", "n", "n") and a["one"]["condition"] == ("float",)
    assert a["one"]["leg_forces compiled"] == ("ndarray", "m")


def test_names_and_the_capability_view(model):
    m = model
    assert isinstance(m.machine, Machine) and m.machine.params is m.params
    assert m.dof_names == m.machine.dof_names and m.n_dof == len(m.dof_names) == len(m.dof_units)
    assert m.leg_names == tuple(str(i) for i in range(1, m.n_legs + 1))
    assert m.name == ("stewart6" if m.n_dof == 6 else "rph3")
    assert repr(m).startswith(f"<MachineModel {m.name}")


# ---------------------------------------------------------------------------
# kinematics
# ---------------------------------------------------------------------------
def test_inverse_then_forward_kinematics_round_trip(model):
    x, dx, _ = motion(model)
    k = model.inverse_kinematics(x, dx)
    assert isinstance(k, LegMotion)
    for x0 in (None, model.neutral):
        fk = model.forward_kinematics(k.q, k.dq, x0=x0)
        assert isinstance(fk, PoseMotion)
        assert np.abs(fk.x - x).max() < 1e-10
        assert np.abs(fk.dx - dx).max() < 1e-10
    assert np.abs(model.inverse_kinematics(fk.x).q - k.q).max() < 1e-12


def test_jacobian_against_central_differences_of_the_ik(model):
    x, dx, _ = motion(model, 4, seed=1)
    J = model.jacobian(x)
    h = 1e-6
    fd = np.empty_like(J)
    for j in range(model.n_dof):
        e = np.zeros(model.n_dof)
        e[j] = h
        fd[:, :, j] = (model.inverse_kinematics(x + e).q - model.inverse_kinematics(x - e).q) / (2 * h)
    assert np.abs(J - fd).max() < 1e-8
    # and the leg rates are J dx
    assert np.abs(model.inverse_kinematics(x, dx).dq - np.einsum("nij,nj->ni", J, dx)).max() < 1e-12


def test_leg_accelerations_against_differences_of_the_leg_rates_in_time(model):
    x, dx, ddx = motion(model, 4, seed=2)
    t = 1e-5

    def dq(s):   # the leg rates along x(t) = x + dx t + ddx t^2 / 2
        return model.inverse_kinematics(x + dx * s + 0.5 * ddx * s * s, dx + ddx * s).dq

    k = model.inverse_kinematics(x, dx, ddx)
    assert np.abs(k.ddq - (dq(t) - dq(-t)) / (2 * t)).max() < 1e-6 * max(1.0, np.abs(k.ddq).max())


# ---------------------------------------------------------------------------
# dynamics
# ---------------------------------------------------------------------------
def test_the_three_leg_force_routes_agree(model):
    x, dx, ddx = motion(model, 5, seed=3)
    F = {r: model.leg_forces(x, dx, ddx, route=r) for r in model.routes}
    peak = np.abs(F["analytic"]).max()
    assert peak > 100.0
    for r in ("pinocchio", "compiled"):
        assert np.abs(F[r] - F["analytic"]).max() < 1e-6 * peak, r


def test_the_paper_machines_route_names_are_aliases_there_only():
    paper, stewart = load_machine(), load_machine(STEWART)
    x, dx, ddx = motion(paper, 3)
    assert np.array_equal(paper.leg_forces(x, dx, ddx, route="noc"), paper.leg_forces(x, dx, ddx))
    assert np.array_equal(paper.leg_forces(x, dx, ddx, route="fast"),
                          paper.leg_forces(x, dx, ddx, route="compiled"))
    with pytest.raises(InputError, match="route"):
        stewart.leg_forces(stewart.neutral, route="noc")
    with pytest.raises(InputError, match="route"):
        paper.leg_forces(paper.neutral, route="mujoco")


def test_forward_dynamics_inverts_every_leg_force_route(model):
    x, dx, ddx = motion(model, 5, seed=4)
    for r in model.routes:
        back = model.forward_dynamics(x, dx, model.leg_forces(x, dx, ddx, route=r))
        assert np.abs(back - ddx).max() < 1e-8 * np.abs(ddx).max(), r


def test_mass_matrix_is_the_linear_part_of_the_leg_forces(model):
    """``J^T f(x, dx, ddx) - J^T f(x, dx, 0) = M ddx`` for every route; ``M`` symmetric positive
    definite."""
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
    fk = model.forward_kinematics(k.q, k.dq, x0=model.neutral)
    for i in range(3):
        ki = model.inverse_kinematics(x[i], dx[i], ddx[i])
        for a, b in ((ki.q, k.q[i]), (ki.dq, k.dq[i]), (ki.ddq, k.ddq[i])):
            assert a.shape == (model.n_legs,) and np.allclose(a, b, rtol=0, atol=1e-12)
        for r in model.routes:
            fi = model.leg_forces(x[i], dx[i], ddx[i], route=r)
            assert fi.shape == (model.n_legs,) and np.abs(fi - F[r][i]).max() < 1e-9 * np.abs(F[r]).max()
            # lists and other dtypes take the checked path: the same numbers
            assert np.allclose(model.leg_forces(list(x[i]), list(dx[i]), list(ddx[i]), route=r), fi,
                               rtol=0, atol=1e-9)
        assert np.abs(model.forward_dynamics(x[i], dx[i], F["analytic"][i]) - fd[i]).max() < 1e-9
        assert np.allclose(model.mass_matrix(x[i]), M[i], rtol=1e-12, atol=1e-9)
        assert np.array_equal(model.jacobian(x[i]), J[i])
        assert model.condition(x[i]) == pytest.approx(c[i], rel=1e-12)
        fki = model.forward_kinematics(k.q[i], k.dq[i], x0=model.neutral)
        assert fki.x.shape == (model.n_dof,) and np.abs(fki.x - fk.x[i]).max() < 1e-12
    # rates not given are zero
    assert np.array_equal(model.leg_forces(x[0]), model.leg_forces(x[0], np.zeros(model.n_dof),
                                                                   np.zeros(model.n_dof)))


def test_the_compiled_route_agrees_with_the_guards_kernel(model):
    """The capability view's evaluation kernel (what the guard asks every tick) predicts the same leg
    lengths, rates and forces."""
    mc = model.machine
    x, dx, ddx = motion(model, 3, seed=7)
    m = model.n_legs
    for i in range(3):
        out = np.empty(3 * m)
        mc.evaluate(mc.theta, mc.limits(0.0), x[i], dx[i], ddx[i], np.empty((m, model.n_dof)),
                    np.empty(max(mc.work_size, 64)), out)
        k = model.inverse_kinematics(x[i], dx[i])
        assert np.abs(out[:m] - k.q).max() < 1e-12 and np.abs(out[m:2 * m] - k.dq).max() < 1e-12
        f = model.leg_forces(x[i], dx[i], ddx[i], route="compiled")
        assert np.abs(out[2 * m:] - f).max() < 1e-9 * np.abs(f).max()


# ---------------------------------------------------------------------------
# condition, Pinocchio, refusals
# ---------------------------------------------------------------------------
def test_condition_is_the_homogeneous_one(model):
    x, _, _ = motion(model, 4, seed=8)
    c = model.condition(x)
    if model.name == "rph3":
        from motionbase.workspace import build_workspace, homogeneous_jacobian

        ref = np.linalg.cond(homogeneous_jacobian(build_workspace(model.params), x))
        assert not np.allclose(c, motionbase.raw_jacobian_condition(model.params, x))   # not the raw one
    else:
        from motionbase.machines.stewart6.workspace import margins_batch

        ref = model.params.shared.singular_cond - margins_batch(model.params, x)["singular"]
    assert np.allclose(c, ref, rtol=1e-9)


def test_pinocchio_objects_close_the_loops_and_map_back(model):
    from motionbase.pinocchio_model import loop_jacobian, loop_residual

    p = model.pinocchio()
    assert p is model.pinocchio()
    assert len(p.constraint_models) == len(p.constraint_datas) == model.n_legs
    assert len(p.chain.actuated_v) == model.n_legs
    x, dx, ddx = motion(model, 3, seed=9)
    q, v, a = p.tree_state(x, dx, ddx)
    assert q.shape == (3, p.model.nq) and v.shape == a.shape == (3, p.model.nv)
    assert np.abs(p.task_of(q) - x).max() == 0.0
    k = model.inverse_kinematics(x, dx)
    for i in range(3):
        assert np.abs(loop_residual(p.chain, q[i])).max() < 1e-12
        assert np.abs(loop_jacobian(p.chain, q[i]) @ v[i]).max() < 1e-12
        assert np.abs(q[i, p.chain.actuated_v] - k.q[i]).max() < 1e-12   # the actuators are the legs


def test_bad_input_is_refused_by_name(model):
    n = model.n_dof
    with pytest.raises(InputError, match="x"):
        model.leg_forces(np.full(n, np.nan))
    with pytest.raises(InputError, match="transpose"):
        model.jacobian(np.tile(model.neutral, (n + 2, 1)).T)
    with pytest.raises(InputError, match="dx"):
        model.inverse_kinematics(np.tile(model.neutral, (4, 1)), model.neutral)   # a sample for a batch
    x = model.neutral.copy()
    x[model.dof_names.index("heave") if "heave" in model.dof_names else 0] += 10.0
    with pytest.raises(motionbase.OutsideWorkspaceError):
        model.leg_forces(x, route="compiled")


def test_load_machine_reads_either_file_from_the_package():
    assert motionbase.load_machine is load_machine
    assert motionbase.load_machine(str(STEWART)).name == "stewart6"
    assert motionbase.load_machine(None).name == "rph3"


@pytest.mark.parametrize("path", [None, "examples/stewart.toml", "examples/rotary.toml"])
def test_the_model_is_the_one_object_a_capability_takes(path):
    """The capability view's attributes are the model's: the guard takes a model as it takes a Machine,
    and keeps the same limits (its first command from park equals the Machine's)."""
    from motionbase.guard import Guard
    from motionbase.machines import machine_for

    model = motionbase.load_machine(path)
    machine = machine_for(model.params)
    assert np.array_equal(model.park, machine.park) and model.kernel_id == machine.kernel_id
    n = model.n_dof
    target = np.zeros(3 * n)
    target[:n] = model.neutral
    a, b = Guard(model, 0.002).step(target.copy()), Guard(machine, 0.002).step(target.copy())
    assert np.array_equal(a, b)
    with pytest.raises(AttributeError, match="has no attribute 'nonsense'"):
        model.nonsense  # noqa: B018
