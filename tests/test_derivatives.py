"""Analytical derivatives of the closed-chain dynamics (issue 48): on the three machines, at seeded random
states inside the workspace, every derivative agrees with central differences of routes that are not
Pinocchio's (the forward dynamics of the compiled kernels, the leg forces of the analytic NumPy route);
the two derivative sets satisfy the implicit-function identity; shapes of one sample and of batches;
bad input is refused naming the argument; the analytical linearisation of the plant agrees with the
finite-difference one."""

import numpy as np
import pytest

from motionbase import load_machine
from motionbase.errors import InputError

PATHS = {"rph3": None, "stewart6": "examples/stewart.toml", "rotary6": "examples/rotary.toml"}
TOL = 1e-6   # relative to the matrix's largest entry
#: the sampled poses' spread per machine: the rotary hexapod reaches less (heave +-0.06 m, about 11 deg
#: of roll and yaw from neutral: examples/rotary.toml), half the others' keeps every leg assembled
SPREAD = {"rph3": 1.0, "stewart6": 1.0, "rotary6": 0.5}


@pytest.fixture(scope="module", params=list(PATHS))
def machine(request):
    return load_machine(PATHS[request.param])


def _states(model, count: int, seed: int = 48):
    """Poses well inside the workspace, rates and accelerations of a brisk motion."""
    rng = np.random.default_rng(seed)
    amp = SPREAD[model.name] * np.array([0.05 if unit == "m" else 0.1 for unit in model.dof_units])
    x = model.neutral + amp * rng.uniform(-1, 1, (count, model.n_dof))
    dx = 4 * amp * rng.uniform(-1, 1, x.shape)
    ddx = 40 * amp * rng.uniform(-1, 1, x.shape)
    assert model.condition(x).max() < 20
    return x, dx, ddx


def _central(fun, z: np.ndarray, h: float) -> np.ndarray:
    """``d fun / d z`` (columns) by central differences with one Richardson step (error O(h^4))."""
    cols = []
    for j in range(z.size):
        e = np.zeros(z.size)
        e[j] = h
        wide = (fun(z + e) - fun(z - e)) / (2 * h)
        narrow = (fun(z + e / 2) - fun(z - e / 2)) / h
        cols.append((4 * narrow - wide) / 3)
    return np.stack(cols, -1)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_forward_dynamics_derivatives_match_differences_of_the_compiled_route(machine):
    X, DX, DDX = _states(machine, 3)
    F = machine.leg_forces(X, DX, DDX, route="analytic")
    ax, av, af = machine.forward_dynamics_derivatives(X, DX, F)
    fd = machine.forward_dynamics
    for i in range(X.shape[0]):
        x, dx, f = X[i], DX[i], F[i]
        assert _rel(ax[i], _central(lambda z, dx=dx, f=f: fd(z, dx, f), x, 1e-4)) < TOL
        assert _rel(av[i], _central(lambda z, x=x, f=f: fd(x, z, f), dx, 1e-3)) < TOL
        assert _rel(af[i], _central(lambda z, x=x, dx=dx: fd(x, dx, z), f, 10.0)) < TOL


def test_leg_forces_derivatives_match_differences_of_the_analytic_route(machine):
    X, DX, DDX = _states(machine, 3, seed=7)
    fx, fv, fa = machine.leg_forces_derivatives(X, DX, DDX)

    def lf(x, dx, ddx):
        return machine.leg_forces(x, dx, ddx, route="analytic")

    for i in range(X.shape[0]):
        x, dx, ddx = X[i], DX[i], DDX[i]
        assert _rel(fx[i], _central(lambda z, dx=dx, ddx=ddx: lf(z, dx, ddx), x, 1e-4)) < TOL
        assert _rel(fv[i], _central(lambda z, x=x, ddx=ddx: lf(x, z, ddx), dx, 1e-3)) < TOL
        assert _rel(fa[i], _central(lambda z, x=x, dx=dx: lf(x, dx, z), ddx, 1e-2)) < TOL
    # df/dddx is the inverse-dynamics map J^-T M: J^T df_da = M
    M, J = machine.mass_matrix(X), machine.jacobian(X)
    np.testing.assert_allclose(np.swapaxes(J, 1, 2) @ fa, M, atol=1e-9 * np.abs(M).max())


def test_the_two_derivative_sets_satisfy_the_implicit_function_identity(machine):
    X, DX, DDX = _states(machine, 4, seed=3)
    fx, fv, fa = machine.leg_forces_derivatives(X, DX, DDX)
    F = machine.leg_forces(X, DX, DDX, route="compiled")
    ax, av, af = machine.forward_dynamics_derivatives(X, DX, F)
    eye = np.broadcast_to(np.eye(machine.n_dof), fa.shape)
    np.testing.assert_allclose(fa @ af, eye, atol=1e-10)
    np.testing.assert_allclose(af @ fa, eye, atol=1e-10)
    np.testing.assert_allclose(af @ fx, -ax, atol=1e-10 * np.abs(ax).max())
    np.testing.assert_allclose(af @ fv, -av, atol=1e-10 * np.abs(av).max())
    # the accelerations they are the derivatives of close the loop: ddx = forward_dynamics(f(ddx))
    np.testing.assert_allclose(machine.forward_dynamics(X, DX, F), DDX, atol=1e-9 * np.abs(DDX).max())


def test_the_compiled_tree_partials_agree_with_the_closures_route(machine):
    """Each room's compiled ``Phi`` and ``dv/dx`` (the polarisation of its tree states) against those of the
    closures' Jacobians (the route of a room without them): the same partials, to rounding."""
    from motionbase.machines.derivatives import TaskDerivatives

    engine = machine.derivatives()
    assert engine.partials is not None
    closures = TaskDerivatives(machine.pinocchio(), engine.configuration)
    X, DX, DDX = _states(machine, 3, seed=13)
    F = machine.leg_forces(X, DX, DDX)
    for i in range(X.shape[0]):
        a, b = engine.sample(X[i], DX[i], F[i]), closures.sample(X[i], DX[i], F[i])
        for name in ("dacc_dx", "dacc_dv", "dacc_df", "dddq_dx", "dddq_dv", "dddq_df", "J", "dJdx", "q"):
            ref = getattr(b, name)
            np.testing.assert_allclose(getattr(a, name), ref, rtol=0, atol=1e-12 * np.abs(ref).max(),
                                       err_msg=name)
        np.testing.assert_allclose(a.ddx, DDX[i], atol=1e-9 * np.abs(DDX[i]).max())
        np.testing.assert_allclose(b.ddx, DDX[i], atol=1e-9 * np.abs(DDX[i]).max())


def test_a_pose_where_a_leg_cannot_assemble_is_refused_as_singular():
    """The rotary hexapod's rods cannot reach a platform far above its heave range: no tree state, and the
    derivatives say so (the workspace itself is not tested, as in ``forward_dynamics``)."""
    from motionbase.errors import SingularityError

    model = load_machine(PATHS["rotary6"])
    x = model.neutral + np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    with pytest.raises(SingularityError, match="singular"):
        model.forward_dynamics_derivatives(x, np.zeros(6), np.zeros(6))


def test_shapes_of_one_sample_and_of_batches(machine):
    n, m = machine.n_dof, machine.n_legs
    X, DX, DDX = _states(machine, 2, seed=11)
    F = machine.leg_forces(X, DX, DDX)
    batch = machine.forward_dynamics_derivatives(X, DX, F)
    assert [a.shape for a in batch] == [(2, n, n), (2, n, n), (2, n, m)]
    one = machine.forward_dynamics_derivatives(X[1], DX[1], F[1])
    assert [a.shape for a in one] == [(n, n), (n, n), (n, m)]
    for a, b in zip(one, batch, strict=True):
        np.testing.assert_allclose(a, b[1], rtol=1e-13, atol=1e-13 * np.abs(b).max())
    lbatch = machine.leg_forces_derivatives(X, DX, DDX)
    assert [a.shape for a in lbatch] == [(2, m, n)] * 3
    lone = machine.leg_forces_derivatives(list(X[0]), list(DX[0]), list(DDX[0]))
    assert [a.shape for a in lone] == [(m, n)] * 3
    for a, b in zip(lone, lbatch, strict=True):
        np.testing.assert_allclose(a, b[0], rtol=1e-13, atol=1e-13 * np.abs(b).max())
    # rates not given are zero
    rest = machine.leg_forces_derivatives(X[0])
    np.testing.assert_allclose(rest[1], 0.0, atol=1e-9 * np.abs(rest[2]).max())


@pytest.mark.parametrize("which", ["x", "dx", "f"])
def test_forward_dynamics_derivatives_refuse_nan_naming_the_argument(machine, which):
    x, dx, ddx = _states(machine, 1)
    args = {"x": x[0].copy(), "dx": dx[0].copy(), "f": machine.leg_forces(x, dx, ddx)[0]}
    args[which][0] = np.nan
    with pytest.raises(InputError, match=rf"^{which}\b"):
        machine.forward_dynamics_derivatives(args["x"], args["dx"], args["f"])


@pytest.mark.parametrize("which", ["x", "dx", "ddx"])
def test_leg_forces_derivatives_refuse_nan_naming_the_argument(machine, which):
    x, dx, ddx = _states(machine, 2)
    args = {"x": x.copy(), "dx": dx.copy(), "ddx": ddx.copy()}
    args[which][1, 0] = np.inf
    with pytest.raises(InputError, match=rf"^{which}\b"):
        machine.leg_forces_derivatives(args["x"], args["dx"], args["ddx"])


@pytest.mark.parametrize("actuator", ["ideal", "hydraulic", "electric"])
def test_analytic_linearisation_agrees_with_finite_differences(machine, actuator):
    """The plant's ``A, B, C, D`` by the analytical rigid body (and the actuators' equations per leg)
    equal the central differences of the whole compiled right-hand side, row by row."""
    from plants import params_for

    from motionbase.control import Plant
    from motionbase.control.linear import linearize_plant, plant_matrices, plant_matrices_fd

    n = machine.n_dof
    params = params_for(machine.params, actuator)
    if params is None:   # not an actuator of this machine (refused, as params_for asserts)
        return
    plant = Plant(params, actuator, payload_error=0.2)
    x, dx, _ = _states(machine, 1, seed=5)
    s, u = plant.rest_state(x[0])
    s[n:2 * n] = dx[0] / 4          # moving: not an equilibrium
    for a, b in zip(plant_matrices(plant, s, u), plant_matrices_fd(plant, s, u), strict=True):
        big = np.abs(b).max(axis=1, keepdims=True) + 1e-300
        assert np.abs((a - b) / big).max() < 1e-6
    sys = linearize_plant(plant, s, u)
    assert list(sys.state_labels) == plant.state_names and list(sys.output_labels) == plant.output_names
    with pytest.raises(ValueError, match="method"):
        linearize_plant(plant, s, u, method="spline")


def test_linearize_plant_builds_what_control_ss_builds(machine):
    """Both methods' ``StateSpace`` (made from a template of the plant's signal names) is what
    ``control.ss`` makes of the same matrices, and every call's is its own."""
    import control

    from motionbase.control import Plant
    from motionbase.control.linear import linearize_plant

    plant = Plant(machine.params, "ideal")
    s, u = plant.rest_state()
    sys, other = linearize_plant(plant, s, u), linearize_plant(plant, s, u, method="fd")
    ref = control.ss(sys.A, sys.B, sys.C, sys.D, states=plant.state_names, inputs=plant.input_names,
                     outputs=plant.output_names, name=sys.name)
    assert type(sys) is type(ref) and vars(sys).keys() == vars(ref).keys()
    assert (sys.name, sys.dt, sys.nstates, sys.ninputs, sys.noutputs) == \
        (ref.name, ref.dt, ref.nstates, ref.ninputs, ref.noutputs)
    for labels in ("state_labels", "input_labels", "output_labels"):
        assert list(getattr(sys, labels)) == list(getattr(ref, labels))
    z, w = np.linspace(-1, 1, plant.n_states), np.linspace(1, 2, plant.n_legs)
    for fn in ("dynamics", "output"):
        np.testing.assert_array_equal(getattr(sys, fn)(0.0, z, w), getattr(ref, fn)(0.0, z, w))
    np.testing.assert_allclose(other.A, sys.A, atol=1e-6 * np.abs(sys.A).max())
    sys.set_inputs([f"w{i}" for i in range(plant.n_legs)])
    assert list(other.input_labels) == plant.input_names
    assert list(linearize_plant(plant, s, u).input_labels) == plant.input_names
