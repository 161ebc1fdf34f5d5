"""The dynamics section: kinematics, leg forces and forward dynamics of the paper's machine, ours
against the engines a user would pick instead, on the same samples.

Contenders (``ours`` / ``peer``):

- ``ik_batch``: closed-form inverse kinematics, positions + rates (numpy);
- ``fk_single`` / ``fk_batch``: compiled warm-started forward kinematics with rates;
  ``fk_numpy``: the numpy Newton route of :mod:`motionbase.kinematics`;
- ``noc_batch`` / ``noc_single``: compiled body-by-body NOC leg forces;
  ``noc_matrix``: the paper's explicit ``N = N1 + N2 J`` in numpy;
- ``pinocchio_single``: ``pin.rnea`` + closed-form tree map (per sample);
  ``pinocchio_constraint``: ``pin.rnea`` + loop Jacobian + least squares (per sample);
- peers: ``peer_pinocchio`` - a per-sample loop of ``pin.rnea`` + the loop-closure
  Jacobian (``computeJointJacobians``, ``getFrameJacobian``) + ``numpy.linalg.solve``
  of ``[S^T J^T] [f; lambda] = tau`` on the URDF model; ``peer_mujoco`` - the same
  tree in MJCF (:mod:`motionbase.mjcf`) with ``connect`` constraints, ``mj_inverse``
  (constraints disabled) + ``mj_jacSite`` + the same solve. Both are given the tree
  states ``(q, v, a)`` ready-made; ours start from the platform motion.
- forward dynamics: ``fd_accel`` (compiled ``ddx`` from forces), ``fd_step_rk4``
  (one RK4 step = 4 of those) and ``fd_accel_pinocchio`` (``pin.constraintDynamics``).

Agreement: leg forces to ``1e-6`` of the peak against ``peer_pinocchio``, poses to ``1e-9``,
accelerations from the forces to ``1e-6`` of the motion's: a fast wrong answer cannot win.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable

import numpy as np

from ..machines.rph3 import fast, noc
from ..machines.rph3.kinematics import forward_kinematics, inverse_kinematics
from ..params import Parameters
from ..trajectory import manoeuvre
from .common import Entry, time_runs

__all__ = ["section_dynamics"]


def _peer_pinocchio(params: Parameters):
    """What a user writes with Pinocchio alone: rnea + loop Jacobian + solve, per sample."""
    import pinocchio as pin

    from ..machines.rph3.urdf import closures_text, urdf_text

    model = pin.buildModelFromXML(urdf_text(params))
    model.gravity = pin.Motion(params.gravity_vector, np.zeros(3))
    data = model.createData()
    spec = tomllib.loads(closures_text())
    pairs = [(model.getFrameId(c["frame1"]), model.getFrameId(c["frame2"])) for c in spec["closure"]]
    act = [model.joints[model.getJointId(j)].idx_v for j in spec["actuated"]["joints"]]
    S = np.zeros((3, model.nv))
    S[range(3), act] = 1.0
    A = np.zeros((model.nv, model.nv))
    A[:, :3] = S.T
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def forces(q, v, a):
        tau = pin.rnea(model, data, q, v, a)
        pin.computeJointJacobians(model, data, q)
        for k, (f1, f2) in enumerate(pairs):
            A[:, 3 + 3 * k:6 + 3 * k] = (pin.getFrameJacobian(model, data, f1, lwa)[:3]
                                         - pin.getFrameJacobian(model, data, f2, lwa)[:3]).T
        return np.linalg.solve(A, tau)[:3]

    return forces


def _peer_mujoco(params: Parameters):
    """The same with MuJoCo: mj_inverse of the opened tree + site Jacobians + solve."""
    import mujoco

    from ..machines.rph3.mjcf import mjcf_text

    m = mujoco.MjModel.from_xml_string(mjcf_text(params))
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT  # tree inverse dynamics only
    d = mujoco.MjData(m)
    tips = [m.site(f"leg{i}_tip").id for i in (1, 2, 3)]
    plats = [m.site(f"platform_A{i}").id for i in (1, 2, 3)]
    act = [m.joint(f"leg{i}_actuator").dofadr[0] for i in (1, 2, 3)]
    A = np.zeros((m.nv, m.nv))
    A[act, [0, 1, 2]] = 1.0
    j1, j2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))

    def forces(q, v, a):
        d.qpos[:], d.qvel[:], d.qacc[:] = q, v, a
        mujoco.mj_inverse(m, d)
        for k in range(3):
            mujoco.mj_jacSite(m, d, j1, None, tips[k])
            mujoco.mj_jacSite(m, d, j2, None, plats[k])
            A[:, 3 + 3 * k:6 + 3 * k] = (j1 - j2).T
        return np.linalg.solve(A, d.qfrc_inverse)[:3]

    return forces


def _peer_mj_inverse(params: Parameters):
    """A bare ``mj_inverse`` of the opened tree per sample (no Jacobians, no loop closure)."""
    import mujoco

    from ..machines.rph3.mjcf import mjcf_text

    m = mujoco.MjModel.from_xml_string(mjcf_text(params))
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    d = mujoco.MjData(m)

    def run(q, v, a):
        for i in range(q.shape[0]):
            d.qpos[:], d.qvel[:], d.qacc[:] = q[i], v[i], a[i]
            mujoco.mj_inverse(m, d)
        return None

    return run




def section_dynamics(params: Parameters, samples: int, repeats: int, say, add_entry) -> dict:
    """Every contender of the module docstring on ``samples`` RPH samples; ``ratios`` peer median /
    our median (> 1: ours is faster)."""
    from ..machines.rph3.closed_chain import MotionBaseModel
    from ..pinocchio_model import constrained_forward_dynamics

    traj = manoeuvre("rph", samples=samples, heave_range=tuple(params.heave_range))
    X, DX, DDX = (np.ascontiguousarray(a) for a in (traj.x, traj.dx, traj.ddx))
    k = inverse_kinematics(params, X, DX, DDX)
    Q, DQ, DDQ = (np.ascontiguousarray(a) for a in (k.q, k.dq, k.ddq))
    model, data = fast.build_model(params), fast.Data()
    mb = MotionBaseModel(params)
    tq, tv, ta = mb.tree_state(X, DX, DDX)
    n = samples
    entries: dict[str, Entry] = {}
    results: dict[str, object] = {}  # each contender's answer, for the agreement check
    notes = []

    def add(name: str, kind: str, what: str, fn: Callable[[], object]) -> None:
        say(name)
        times, results[name] = time_runs(fn, n, repeats)
        entries[name] = Entry(name, kind, what, times)
        add_entry(entries[name])

    def loop(fn, *arrays):
        out = np.empty((n, 3))

        def run():
            for i in range(n):
                out[i] = fn(*(a[i] for a in arrays))
            return out

        return run

    add("ik_batch", "ours", "IK pose+rates, numpy batch", lambda: inverse_kinematics(params, X, DX, DDX))
    add("fk_batch", "ours", "FK pose+rates, compiled, warm chain",
        lambda: fast.forward_kinematics_batch(model, Q, DQ, DDQ, x0=X[0]))

    def fk_single_run():
        data.x[:], data.valid = X[0], True
        return loop(lambda q, dq, ddq: fast.forward_kinematics_sample(model, data, q, dq, ddq), Q, DQ, DDQ)()

    add("fk_single", "ours", "FK pose+rates, compiled, one call per sample", fk_single_run)
    previous = np.vstack([X[:1], X[:-1]])  # each sample warm-started from the one before
    add("fk_numpy", "ours", "FK pose+rates, numpy Newton (kinematics module)",
        lambda: forward_kinematics(params, Q, DQ, x0=previous).x)
    out = np.empty((n, 3))
    add("noc_batch", "ours", "NOC leg forces, compiled batch",
        lambda: fast.leg_forces_batch(model, X, DX, DDX, out=out))
    add("noc_single", "ours", "NOC leg forces, compiled, one call per sample",
        loop(lambda x, dx, ddx: fast.leg_forces(model, data, x, dx, ddx), X, DX, DDX))
    add("noc_matrix", "ours", "NOC leg forces, paper's N = N1 + N2 J, numpy batch",
        lambda: noc.leg_forces(params, X, DX, DDX))
    add("pinocchio_single", "ours", "pin.rnea + closed-form tree map, per sample",
        loop(mb.leg_forces_sample, X, DX, DDX))
    add("pinocchio_constraint", "ours", "pin.rnea + loop Jacobian + lstsq, per sample",
        lambda: mb.inverse_dynamics(X, DX, DDX))
    add("peer_pinocchio", "peer", "bare loop: pin.rnea + Jacobian + 12x12 solve",
        loop(_peer_pinocchio(params), tq, tv, ta))
    try:
        peer_mj = _peer_mujoco(params)
    except ImportError:
        notes.append("mujoco is not installed, so the MuJoCo peers and their targets show n/a: "
                     "pip install -e '.[bench]' (or '.[test]') brings it")
    else:
        add("peer_mujoco", "peer", "MuJoCo: mj_inverse + site Jacobians + 12x12 solve",
            loop(peer_mj, tq, tv, ta))
        bare = _peer_mj_inverse(params)
        add("peer_mj_inverse", "peer", "MuJoCo: a bare mj_inverse call per sample (no forces)",
            lambda: bare(tq, tv, ta))
    F = results["noc_batch"].copy()
    add("fd_accel", "ours", "forward dynamics ddx(x, dx, f), compiled, per sample",
        loop(lambda x, dx, f: fast.task_acceleration(model, data, x, dx, f), X, DX, F))
    dt = float(traj.t[1] - traj.t[0])
    add("fd_step_rk4", "ours", "one RK4 step of the task dynamics, compiled, per sample",
        loop(lambda x, dx, f: fast.rk4_step(model, data, x, dx, f, dt)[0], X, DX, F))
    chain = mb.chain
    add("fd_accel_pinocchio", "ours", "pin.constraintDynamics acceleration, per sample",
        loop(lambda q, v, f: constrained_forward_dynamics(chain, q, v, f)[mb.iv_task], tq, tv, F))

    ref = results["peer_pinocchio"]
    peak = float(np.abs(ref).max())
    force_tol = 1e-6 * peak
    agreement = {"reference": "peer_pinocchio", "peak_N": peak, "force_tol_N": force_tol}
    failures = []
    for name in ("noc_batch", "noc_single", "noc_matrix", "pinocchio_single", "pinocchio_constraint",
                 "peer_mujoco"):
        if name in results:
            diff = float(np.abs(results[name] - ref).max())
            agreement[f"{name}_max_diff_N"] = diff
            if not diff <= force_tol:
                failures.append(f"{name} leg forces differ from peer_pinocchio by {diff:.3g} N")
    xb, dxb, ddxb = results["fk_batch"]
    fk_diffs = {"fk_batch": float(np.abs(xb - X).max()),
                "fk_single": float(np.abs(results["fk_single"] - X).max()),
                "fk_numpy": float(np.abs(results["fk_numpy"] - X).max()),
                "fk_batch_rates": float(max(np.abs(dxb - DX).max(), np.abs(ddxb - DDX).max() / 10))}
    for name, diff in fk_diffs.items():
        agreement[f"{name}_max_diff"] = diff
        if not diff <= 1e-9:
            failures.append(f"{name} poses differ from the IK's by {diff:.3g}")
    acc_diff = float(np.abs(results["fd_accel"] - DDX).max())
    acc_pin = float(np.abs(results["fd_accel_pinocchio"] - DDX).max())
    agreement["fd_accel_max_diff"] = acc_diff
    agreement["fd_accel_pinocchio_max_diff"] = acc_pin
    for name, diff in (("fd_accel", acc_diff), ("fd_accel_pinocchio", acc_pin)):
        if not diff <= 1e-6 * max(1.0, float(np.abs(DDX).max())):
            failures.append(f"{name}: accelerations from the forces differ from the motion's by {diff:.3g}")
    med = {name: float(np.median(e.per_sample)) * 1e6 for name, e in entries.items()}
    ratios = {}
    for ours in ("noc_batch", "noc_single", "noc_matrix", "pinocchio_single", "pinocchio_constraint"):
        for peer in ("peer_pinocchio", "peer_mujoco"):
            if peer in med:
                ratios[f"{peer} / {ours}"] = med[peer] / med[ours]
    values = {
        "noc_batch_samples_per_s": 1e6 / med["noc_batch"],
        "noc_batch_vs_mujoco": ratios.get("peer_mujoco / noc_batch"),
        "noc_single_us": med["noc_single"],
        "pinocchio_single_vs_peer": med["pinocchio_single"] / med["peer_pinocchio"],
        "fk_single_us": med["fk_single"],
        "batch_forces_samples_per_s": 1e6 / med["noc_batch"],
        "batch_forces_vs_bare_mj_inverse": (med["peer_mj_inverse"] / med["noc_batch"]
                                            if "peer_mj_inverse" in med else None),
    }
    return {"values": values, "agreement": agreement, "failures": failures, "ratios": ratios, "notes": notes}
