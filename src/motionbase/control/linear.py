"""Linear models: the plant at any operating point, the closed loop, its bandwidth, an LQR.

The names are not python-control's (whose ``control.linearize(sys, xeq, ueq)`` and
``control.lqr(A, B, Q, R)`` take other arguments): :func:`linearize_plant` and :func:`lqr_plant` take a
:class:`~motionbase.control.plant.Plant` and an operating point; :func:`lqr_plant` returns what
``control.lqr`` returns, ``K, S, E``. The old ``linearize`` and ``lqr`` (``K`` only) still work and
warn (``DeprecationWarning``).

:func:`linearize_plant` differentiates the right-hand side ``ds/dt = F(s, u)`` and the outputs
``y = G(s, u)`` at any ``(s, u)`` (not only an equilibrium: then ``A, B`` describe the deviations
along the trajectory through that point). It returns a python-control ``StateSpace`` with the plant's
signal names, sampled with a zero-order hold on request. Two methods:

- ``method="analytic"`` (the default): the rigid body by the machine's analytical derivatives
  (:meth:`~motionbase.machines.base.MachineModel.derivatives`: Pinocchio's constrained-dynamics
  derivatives carried to the pose coordinates; Carpentier & Mansard 2018), ``d ddx = A_x dx + A_v ddx +
  A_f df``, with the leg Jacobian ``J`` and ``d(J dx)/dx`` for the leg rates, and the actuators' force
  laws in closed form (``f = u``; ``f = p_a A_a - p_b A_b - F_fr(dq)``; ``f = k tau - m_r ddq -
  F_fr(dq)``, whose ``ddq`` makes ``df`` the solution of ``(I + m_r dddq/df) df = ...``). The
  actuators' own state equations keep central differences, taken per leg at once: leg ``i``'s
  equations depend on its own states, command, length and rate only, so one perturbation of a state
  (or of every leg's length, or rate) in all legs together gives every leg's column; the leg
  perturbations are pose motions ``dx = J^-1 dq`` that move the lengths (rates) alone.
- ``method="fd"``: central differences of the compiled right-hand side and outputs with one Richardson
  extrapolation, ``D = (4 D(h/2) - D(h)) / 3`` (truncation error ``O(h^4)``), each state perturbed
  on its own scale (metres and radians, their rates, spool strokes, pascals): for comparison.

:func:`closed_loop` linearises one control period of a closed loop - sensor, controller
update, held command, plant step - as a discrete map ``z+ = Phi z + Gamma r`` of the
plant's and the controller's states ``z`` and the reference ``r = (x, dx, ddx)``;
:func:`bandwidth` evaluates its frequency response from each axis's reference (a
sinusoid with its exact rate and acceleration) to the same axis of the pose.
"""

from __future__ import annotations

import math
import warnings
import weakref

import numpy as np

from .controllers import Reference
from .plant import Plant

__all__ = ["linearize_plant", "plant_matrices", "plant_matrices_fd",
           "lqr_plant", "lqr_weights", "closed_loop", "ClosedLoop", "bandwidth",
           "linearize", "lqr"]


def _scales(plant: Plant) -> np.ndarray:
    """A typical size per state, for the perturbations."""
    sc = [1.0] * (2 * plant.n_dof)
    per = {"hydraulic": [1.0, 100.0, 1e6, 1e6], "electric": [10.0], "ideal": []}[plant.kind]
    return np.array(sc + per * plant.n_legs, dtype=float)


def _jacobian(fun, z: np.ndarray, scale: np.ndarray, rel: float = 1e-4) -> np.ndarray:
    """``d fun / d z`` by Richardson-extrapolated central differences."""
    z = np.asarray(z, float)
    y0 = np.asarray(fun(z))
    J = np.empty((y0.size, z.size))
    def central(j, step):
        zp, zm = z.copy(), z.copy()
        zp[j] += step
        zm[j] -= step
        return (np.asarray(fun(zp)) - np.asarray(fun(zm))) / (2 * step)

    for j in range(z.size):
        h = rel * max(scale[j], abs(z[j]))
        J[:, j] = (4.0 * central(j, h / 2) - central(j, h)) / 3.0
    return J


def _input_scales(plant: Plant) -> np.ndarray:
    return {"ideal": 1e3, "hydraulic": 1.0, "electric": 10.0}[plant.kind] * np.ones(plant.n_legs)


def plant_matrices_fd(plant: Plant, state: np.ndarray, input: np.ndarray):
    """``A, B, C, D`` of the plant at ``(state, input)`` by Richardson-extrapolated central differences
    of the compiled right-hand side and outputs (``method="fd"`` of :func:`linearize_plant`)."""
    s0 = np.array(state, dtype=float)
    u0 = np.array(input, dtype=float)
    sc, usc = _scales(plant), _input_scales(plant)
    A = _jacobian(lambda s: plant.derivative(s, u0), s0, sc)
    B = _jacobian(lambda u: plant.derivative(s0, u), u0, usc)
    C = _jacobian(lambda s: plant.outputs(s, u0), s0, sc)
    D = _jacobian(lambda u: plant.outputs(s0, u), u0, usc)
    return A, B, C, D


class _Linearizer:
    """What :func:`plant_matrices` needs of one plant, built once (:func:`_linearizer`): its true machine's
    derivative engine, the index sets of the actuators' states and the scratch of the compiled
    right-hand side (called directly: the inputs are ours)."""

    def __init__(self, plant: Plant) -> None:
        from ..machines import machine_model
        from .plant import W_SIZE

        self.plant = plant
        self.engine = machine_model(plant.true_params).derivatives()
        n, m, na = plant.n_dof, plant.n_legs, plant.actuator.n_states
        self.n, self.m, self.na, self.ns = n, m, na, plant.n_states
        self.legs = np.arange(m)
        a0 = 2 * n
        #: leg i's actuator-state rows (m, na); its state t's column a0 + na i + t
        self.rows = a0 + na * self.legs[:, None] + np.arange(na)
        self.scales, self.input_scales = _scales(plant), _input_scales(plant)
        self.args = (plant._mid, n, plant._th, plant._kind, plant._ap)
        self.ds, self.f, self.w = np.zeros(self.ns), np.zeros(m), np.zeros(W_SIZE)
        ny = len(plant.output_names)
        self.ny = ny
        # the constant entries of A, B, C, D, copied per call: dx/dt = dx; the outputs x (and the
        # chamber pressures); for ideal legs f = u
        A, B = np.zeros((self.ns, self.ns)), np.zeros((self.ns, m))
        A[:n, n:a0] = np.eye(n)
        C, D = np.zeros((ny, self.ns)), np.zeros((ny, m))
        C[3 * m:3 * m + n, :n] = np.eye(n)
        if plant.kind == "ideal":
            D[2 * m:3 * m] = np.eye(m)
        if plant.kind == "hydraulic":
            base = 3 * m + n
            C[base + self.legs, a0 + na * self.legs + 2] = 1.0
            C[base + m + self.legs, a0 + na * self.legs + 3] = 1.0
        self.constant = (A, B, C, D)

    def rhs(self, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``ds/dt`` (a view of the scratch: copy what you keep) and the applied forces in ``self.f``."""
        from .plant import _rhs

        _rhs(*self.args, s, u, self.ds, self.f, self.w)
        return self.ds

    def per_leg(self, s0: np.ndarray, u0: np.ndarray, cols: np.ndarray, steps: np.ndarray, on_input: bool
                ) -> np.ndarray:
        """``d ds[rows[i]] / d z[cols[i]]`` (m, na) for every leg ``i`` at once, ``z`` the state (or the
        input): Richardson-extrapolated central differences, all legs perturbed together (leg ``i``'s
        actuator equations depend on no other leg's states or command)."""
        rows = self.rows

        def central(h):
            zp, zm = (u0 if on_input else s0).copy(), (u0 if on_input else s0).copy()
            zp[cols] += h
            zm[cols] -= h
            hi = self.rhs(s0, zp)[rows] if on_input else self.rhs(zp, u0)[rows]
            lo = self.rhs(s0, zm)[rows] if on_input else self.rhs(zm, u0)[rows]
            return (hi - lo) / (2 * h[:, None])

        return (4.0 * central(steps / 2) - central(steps)) / 3.0

    def along_legs(self, s0: np.ndarray, u0: np.ndarray, Jinv: np.ndarray, dJdx: np.ndarray, q: np.ndarray,
                   dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``d ds[rows[i]] / d q_i`` and ``/ d dq_i`` (m, na) each: central differences along pose motions
        that move every leg's length (or rate) by its own step and nothing else to first order:
        ``d x = J^-1 d q`` with ``d dx = -J^-1 d(J dx)/dx d x`` (the rates kept), or ``d dx = J^-1 d dq``."""
        n, rows = self.n, self.rows

        def along(step, rate: bool):
            def central(h):
                ds = np.zeros_like(s0)
                if rate:
                    ds[n:2 * n] = Jinv @ h
                else:
                    ds[:n] = Jinv @ h
                    ds[n:2 * n] = -Jinv @ (dJdx @ ds[:n])
                hi = self.rhs(s0 + ds, u0)[rows]
                return (hi - self.rhs(s0 - ds, u0)[rows]) / (2 * h[:, None])

            return (4.0 * central(step / 2) - central(step)) / 3.0

        return (along(1e-4 * np.maximum(1.0, np.abs(q)), False),
                along(1e-4 * np.maximum(1.0, np.abs(dq)), True))

    def matrices(self, s0: np.ndarray, u0: np.ndarray):
        plant = self.plant
        n, m, na = self.n, self.m, self.na
        kind = plant.kind
        a0 = 2 * n
        x, dx = s0[:n], s0[n:a0]
        if kind == "ideal":
            f = u0
        else:
            self.rhs(s0, u0)
            f = self.f.copy()       # the applied leg forces at the operating point
        p = self.engine.sample(x, dx, f)
        J, dJdx, af = p.J, p.dJdx, p.dacc_df
        A, B, C, D = (M.copy() for M in self.constant)
        # outputs: q, dq, f, x (and the chamber pressures)
        C[:m, :n] = J
        C[m:2 * m, :n], C[m:2 * m, n:a0] = dJdx, J
        if kind == "ideal":     # f = u: df = du
            A[n:a0, :n], A[n:a0, n:a0], B[n:a0] = p.dacc_dx, p.dacc_dv, af
            return A, B, C, D
        # the applied forces' partials: df = Fx d x + Fv d dx + Fa d(actuator states) + Fu d u
        act, ns, legs = plant.actuator, self.ns, self.legs
        dq = J @ dx
        Fa = np.zeros((m, ns - a0))
        Fr = (act.viscous_friction + act.coulomb_friction / act.friction_velocity
              / np.cosh(dq / act.friction_velocity) ** 2)[:, None]     # d F_fr / d dq
        Fx, Fv = -Fr * dJdx, -Fr * J
        if kind == "hydraulic":
            Fa[legs, na * legs + 2] = act.area_a
            Fa[legs, na * legs + 3] = -act.area_b
        else:   # electric: f = k tau - m_r ddq(x, dx, f) - F_fr(dq)
            mr = act.reflected_mass
            K = np.linalg.inv(np.eye(m) + mr * p.dddq_df)
            Fx, Fv = K @ (Fx - mr * p.dddq_dx), K @ (Fv - mr * p.dddq_dv)
            Fa = K * act.force_per_torque
        A[n:a0, :n] = p.dacc_dx + af @ Fx
        A[n:a0, n:a0] = p.dacc_dv + af @ Fv
        A[n:a0, a0:] = af @ Fa
        # the actuators' own equations: central differences, every leg at once
        rows, sc = self.rows, self.scales
        for t in range(na):
            cols = a0 + na * legs + t
            h = 1e-4 * np.maximum(sc[cols], np.abs(s0[cols]))
            A[rows, cols[:, None]] = self.per_leg(s0, u0, cols, h, False)
        usc = self.input_scales
        B[rows, legs[:, None]] = self.per_leg(s0, u0, legs, 1e-4 * np.maximum(usc, np.abs(u0)), True)
        Gq, Gdq = self.along_legs(s0, u0, np.linalg.inv(J), dJdx, p.q, dq)
        for t in range(na):   # row (i, t): dg/dq_i J_i + dg/d dq_i d(J dx)/dx_i, and dg/d dq_i J_i
            r = a0 + na * legs + t
            A[r, :n] = Gq[:, t, None] * J + Gdq[:, t, None] * dJdx
            A[r, n:a0] = Gdq[:, t, None] * J
        C[2 * m:3 * m, :n], C[2 * m:3 * m, n:a0], C[2 * m:3 * m, a0:] = Fx, Fv, Fa
        return A, B, C, D


#: each plant's :class:`_Linearizer`, built on first use
_LINEARIZERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def plant_matrices(plant: Plant, state: np.ndarray, input: np.ndarray):
    """``A, B, C, D`` of the plant at ``(state, input)``: the rigid body by the machine's analytical
    derivatives, the actuators' force laws in closed form, their state equations by central differences
    per leg (``method="analytic"`` of :func:`linearize_plant`; the module docstring)."""
    lin = _LINEARIZERS.get(plant)
    if lin is None:
        lin = _LINEARIZERS[plant] = _Linearizer(plant)
    s0 = np.array(plant._check_state(state), dtype=np.float64)
    u0 = np.array(plant._input(input), dtype=np.float64)
    return lin.matrices(s0, u0)


class _Systems:
    """python-control ``StateSpace`` objects of one plant's layout (its signal names), built fast for
    both methods of :func:`linearize_plant` (the same fixed cost in the comparison).

    ``control.ss`` spends some 25 µs a call on checking and indexing the signal names, the same ones
    at every call. The systems are made instead from one built by ``control.ss`` (the template): its
    attributes as they are, fresh copies of its name indexes and parameter dictionaries, the matrices
    given and the update and output functions that ``StateSpace`` itself defines (about 1 µs). That
    is used only when, at build time, systems made so equal ``control.ss``'s on random matrices
    attribute by attribute, in their dynamics and their outputs, and while python-control's defaults
    that its constructor reads (``control.default_dt``, ``statesp.remove_useless_states``) are those it
    was built with; otherwise every call is ``control.ss``."""

    #: the attributes copied per system (mutable: a system's own)
    OWN = ("input_index", "output_index", "state_index", "params", "_current_params")
    #: the attributes set per system
    SET = ("A", "B", "C", "D", "updfcn", "outfcn")

    def __init__(self, plant: Plant) -> None:
        import control

        self.names = {"states": plant.state_names, "inputs": plant.input_names,
                      "outputs": plant.output_names, "name": f"{plant.kind} plant, linearised"}
        ns, m, ny = plant.n_states, plant.n_legs, len(self.names["outputs"])
        self.defaults = self._defaults()
        self.template = control.ss(np.zeros((ns, ns)), np.zeros((ns, m)), np.zeros((ny, ns)),
                                   np.zeros((ny, m)), **self.names)
        rng = np.random.default_rng(0)
        mats = [rng.standard_normal(shape) for shape in ((ns, ns), (ns, m), (ny, ns), (ny, m))]
        if not self._same(control.ss(*[M.copy() for M in mats], **self.names), self.make(*mats), ns, m):
            self.template = None

    @staticmethod
    def _defaults() -> tuple:
        from control import config

        return config.defaults["control.default_dt"], config.defaults["statesp.remove_useless_states"]

    def make(self, A, B, C, D):
        """A ``StateSpace`` of ``A, B, C, D`` (float64 arrays of the plant's shapes, kept as they are)."""
        t = self.template
        SS = type(t)
        sys = SS.__new__(SS)
        own = sys.__dict__
        own.update(t.__dict__)
        for k in self.OWN:
            own[k] = dict(own[k])
        own["A"], own["B"], own["C"], own["D"] = A, B, C, D
        # StateSpace's own update and output functions
        own["updfcn"] = lambda t, x, u, params: sys.A @ np.atleast_1d(x) + sys.B @ np.atleast_1d(u)
        own["outfcn"] = lambda t, x, u, params: sys.C @ np.atleast_1d(x) + sys.D @ np.atleast_1d(u)
        return sys

    def _same(self, ref, sys, ns: int, m: int) -> bool:
        """Whether ``sys`` (:meth:`make`) is what ``control.ss`` made, ``ref``, on the same matrices."""
        a, b = vars(ref), vars(sys)
        if type(ref) is not type(sys) or a.keys() != b.keys() or not set(self.OWN + self.SET) <= a.keys():
            return False
        for k, v in a.items():
            if k in self.SET[:4]:
                if not np.array_equal(v, b[k]):
                    return False
            elif k not in self.SET:
                if callable(v) or isinstance(v, (list, set, np.ndarray)) or not (v == b[k]) \
                        or (k in self.OWN) != (isinstance(v, dict)):
                    return False
        x, u = np.linspace(-1.0, 1.0, ns), np.linspace(0.5, 2.0, m)
        return all(np.array_equal(f(ref), f(sys)) for f in (
            lambda s: s.dynamics(0.0, x, u), lambda s: s.output(0.0, x, u), lambda s: s._rhs(0.0, x, u),
            lambda s: s._out(0.0, x, u)))

    def __call__(self, A, B, C, D):
        if self.template is None or self._defaults() != self.defaults:
            import control

            return control.ss(A, B, C, D, **self.names)
        return self.make(A, B, C, D)


#: each plant's :class:`_Systems`, built on first use
_SYSTEMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def linearize_plant(plant: Plant, state: np.ndarray, input: np.ndarray, dt: float | None = None,
                    method: str = "analytic"):
    """``control.StateSpace`` of the plant at ``(state, input)`` (continuous; ``dt``: ZOH-sampled), with
    the plant's state, input (``f1_N ..``, ``xv1_cmd ..``, ``tau1_Nm ..``) and output names.

    Its matrices describe small deviations: ``d(ds)/dt = A ds + B du``, ``dy = C ds + D du``. A
    linear model to simulate fast: ``control.forced_response`` on it needs no compiled kernel.
    ``method``: ``"analytic"`` (the rigid body's analytical derivatives, :func:`plant_matrices`) or
    ``"fd"`` (central differences of everything, :func:`plant_matrices_fd`), see the module docstring.
    """
    if method == "analytic":
        A, B, C, D = plant_matrices(plant, state, input)
    elif method == "fd":
        A, B, C, D = plant_matrices_fd(plant, state, input)
    else:
        raise ValueError(f"method: expected 'analytic' or 'fd', got {method!r}")
    systems = _SYSTEMS.get(plant)
    if systems is None:
        systems = _SYSTEMS[plant] = _Systems(plant)
    sys = systems(A, B, C, D)
    if dt is not None:
        import control

        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"the sampling time must be > 0 s, got {dt:g}")
        sys = control.c2d(sys, float(dt), method="zoh")
    return sys


class ClosedLoop:
    """One control period of ``controller`` on ``plant`` as a map of ``z = (plant state,
    controller state)`` and the reference ``r`` (3 n,: pose, rate, acceleration) (exact sensor)."""

    def __init__(self, plant: Plant, controller, rate: float | None = None) -> None:
        self.plant, self.controller = plant, controller
        self.rate = float(controller.rate if rate is None else rate)
        self.n_plant = plant.n_states
        st = getattr(controller, "state", None)
        self.n_ctrl = 0 if st is None else int(np.size(st))

    def step(self, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        s = np.array(z[: self.n_plant], dtype=float)
        n = self.plant.n_dof
        if self.n_ctrl:
            self.controller.state[:] = z[self.n_plant:]
        est = getattr(getattr(self.controller, "inner", self.controller), "x", None)
        if est is not None:  # the forward kinematics starts from the true pose (it converges to it)
            est[:] = s[:n]
        ref = Reference(r[0:n], r[n:2 * n], r[2 * n:3 * n])
        u = np.array(self.controller.update(0.0, self.plant.measure(s), ref), dtype=float)
        self.plant.step(s, u, 1.0 / self.rate)
        out = [s]
        if self.n_ctrl:
            out.append(np.array(self.controller.state, dtype=float))
        return np.concatenate(out)


def closed_loop(plant: Plant, controller, x0: np.ndarray | None = None, rate: float | None = None
                ) -> tuple[np.ndarray, np.ndarray, ClosedLoop]:
    """``Phi, Gamma`` of the closed loop at rest at pose ``x0`` (default neutral), the controller
    started bumplessly there. Stable when every eigenvalue of ``Phi`` is inside the unit circle."""
    cl = ClosedLoop(plant, controller, rate)
    s0, _ = plant.rest_state(x0)
    nd = plant.n_dof
    if hasattr(controller, "reset"):
        controller.reset()
    if hasattr(controller, "start"):
        controller.start(plant.forces(s0, plant.rest_state(s0[:nd])[1]))
    r0 = np.concatenate([s0[:nd], np.zeros(2 * nd)])
    # the first update fixes the bumpless offset; the operating point is what it settles to
    z0 = cl.step(np.concatenate([s0, np.zeros(cl.n_ctrl)]), r0)
    z0[: cl.n_plant] = s0
    scale = np.concatenate([_scales(plant), np.ones(cl.n_ctrl) * 1e-3])
    Phi = _jacobian(lambda z: cl.step(z, r0), z0, scale, rel=1e-5)
    Gam = _jacobian(lambda r: cl.step(z0, r), r0, np.ones(3 * nd), rel=1e-5)
    return Phi, Gam, cl


def bandwidth(plant: Plant, controller, x0: np.ndarray | None = None, rate: float | None = None,
              frequencies: np.ndarray | None = None) -> dict:
    """Closed-loop -3 dB bandwidth per axis (Hz) of reference -> pose, from :func:`closed_loop`.

    Returns ``{"stable": bool, "spectral_radius": .., "frequencies_hz": (K,), "gain": {axis: (K,)},
    "phase_deg": {axis: (K,)}, "bandwidth_hz": {axis: f | None}, "peak_db": {axis: dB},
    "peak_hz": {axis: f}}`` (``None``: above the frequencies examined, which end at the Nyquist
    frequency). ``peak_db`` is the largest gain per axis: a -3 dB bandwidth alone hides a resonance
    (a loop tuned to a high bandwidth can amplify the reference 20 times near it)."""
    Phi, Gam, cl = closed_loop(plant, controller, x0, rate)
    h = 1.0 / cl.rate
    f = np.logspace(-1, math.log10(0.5 * cl.rate), 300) if frequencies is None else np.asarray(frequencies)
    radius = float(np.max(np.abs(np.linalg.eigvals(Phi))))
    n, nd = Phi.shape[0], plant.n_dof
    out = {"stable": radius < 1.0, "spectral_radius": radius, "frequencies_hz": f, "gain": {},
           "phase_deg": {}, "bandwidth_hz": {}, "peak_db": {}, "peak_hz": {}}
    for j, axis in enumerate(plant.axis_names):
        H = np.empty(f.size, complex)
        for k, fk in enumerate(f):
            w = 2 * math.pi * fk
            zk = np.exp(1j * w * h)
            drive = Gam[:, j] + 1j * w * Gam[:, nd + j] - w * w * Gam[:, 2 * nd + j]
            H[k] = np.linalg.solve(zk * np.eye(n) - Phi, drive)[j]
        g = np.abs(H)
        out["gain"][axis] = g
        out["phase_deg"][axis] = np.degrees(np.unwrap(np.angle(H)))
        below = np.flatnonzero(g < 1 / math.sqrt(2))
        out["bandwidth_hz"][axis] = float(f[below[0]]) if below.size else None
        k = int(np.argmax(g))
        out["peak_db"][axis], out["peak_hz"][axis] = float(20 * math.log10(g[k])), float(f[k])
    return out


def lqr_weights(plant: Plant) -> tuple[np.ndarray, np.ndarray]:
    """The default ``Q, R`` of :func:`lqr_plant`: 1 per metre / radian of pose error, 0.1 per unit of
    rate, nothing on the actuators' states; ``R`` scaled to the input's unit."""
    n = plant.n_states
    q = np.zeros(n)
    q[:plant.n_dof], q[plant.n_dof:2 * plant.n_dof] = 1.0, 0.1
    R = np.eye(plant.n_legs) * {"ideal": 1e-8, "hydraulic": 1e-3, "electric": 1e-5}[plant.kind]
    return np.diag(q), R


def lqr_plant(plant: Plant, state: np.ndarray, input: np.ndarray, Q: np.ndarray | None = None,
              R: np.ndarray | None = None, N: np.ndarray | None = None):
    """The LQR of the plant linearised at ``(state, input)`` (:func:`linearize_plant`): what
    ``control.lqr(A, B, Q, R, N)`` returns on its ``A, B``, ``K, S, E``: the gain ``K`` (m, S) of
    ``u = input - K (s - state)``, the Riccati equation's solution ``S`` and the closed loop's
    eigenvalues ``E``. Default weights :func:`lqr_weights`."""
    import control

    sys = linearize_plant(plant, state, input)
    Q0, R0 = lqr_weights(plant)
    Q = Q0 if Q is None else Q
    R = R0 if R is None else R
    return control.lqr(sys.A, sys.B, Q, R) if N is None else control.lqr(sys.A, sys.B, Q, R, N)


def linearize(plant: Plant, state: np.ndarray, input: np.ndarray, dt: float | None = None):
    """Deprecated: :func:`linearize_plant` (``control.linearize`` takes other arguments)."""
    warnings.warn("motionbase.control.linear.linearize is deprecated: use linearize_plant (the name "
                  "control.linearize takes a system and xeq, ueq)", DeprecationWarning, stacklevel=2)
    return linearize_plant(plant, state, input, dt)


def lqr(plant: Plant, state: np.ndarray, input: np.ndarray, Q: np.ndarray | None = None,
        R: np.ndarray | None = None) -> np.ndarray:
    """Deprecated: :func:`lqr_plant`, which returns ``K, S, E`` as ``control.lqr`` does; this returns
    ``K`` only."""
    warnings.warn("motionbase.control.linear.lqr is deprecated: use lqr_plant, which returns K, S, E "
                  "as control.lqr does", DeprecationWarning, stacklevel=2)
    return np.asarray(lqr_plant(plant, state, input, Q, R)[0])
