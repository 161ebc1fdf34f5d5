"""Benchmark: our routes against the engines a user would pick instead, on the same samples.

One process, one sample set (the RPH manoeuvre), every contender timed over
``repeats`` runs of all ``samples`` (minimum, median, maximum and interquartile
spread of the time per sample; throughput and ratios from the medians), then
checked against the others: leg forces must agree to ``1e-6`` of the peak (N),
poses to ``1e-9``, so that a fast wrong answer cannot win.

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
"""

from __future__ import annotations

import os
import platform
import tempfile
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .machines.rph3 import fast, noc
from .machines.rph3.kinematics import forward_kinematics, inverse_kinematics
from .params import Parameters
from .trajectory import manoeuvre

__all__ = ["run_benchmark", "format_benchmark", "BenchmarkError", "TARGETS"]

#: The targets of the benchmark issue: key -> (description, goal, "min" | "max" the value must reach).
TARGETS = {
    "noc_single_us": ("single-sample NOC <= 10 us per call", 10.0, "max"),
    "pinocchio_single_vs_peer": ("Pinocchio route within 1.5x of the bare rnea+Jacobian+solve loop",
                                 1.5, "max"),
    "fk_single_us": ("FK single sample (warm) <= 10 us", 10.0, "max"),
    "paper_wall_s": ("motionbase paper < 10 s wall", 10.0, "max"),
    "workspace_grid_poses_per_s": ("workspace: 101^3 grid, IK + every limit + cond >= 1,000,000 poses/s",
                                   1e6, "min"),
    "cueing_step_us": ("cueing: streaming step(f, omega, dt) <= 20 us per call", 20.0, "max"),
    "cueing_offline_x_realtime": ("cueing: an hour of 100 Hz flight, cue + IK + limits >= 1000x real time",
                                  1000.0, "min"),
    "mpc_step_p99_ms": ("cueing: one MPC step (default horizon, 100 Hz) p99 <= 2 ms", 2.0, "max"),
    "mpc_hour_s": ("cueing: an hour of 100 Hz flight by the MPC offline <= 600 s", 600.0, "max"),
    "control_step_us": ("control: ctc update + ideal plant step <= 20 us", 20.0, "max"),
    "control_hydraulic_x_realtime": ("control: hydraulic closed loop (ctc + force loop) >= 20x real time",
                                     20.0, "min"),
    "control_ctc_vs_pid": ("control: RPH, ideal legs, ctc max error >= 10x smaller than pid", 10.0, "min"),
    "control_ctc_vs_pid_payload": ("control: the same with --payload-error 0.3 >= 3x", 3.0, "min"),
    "identify_30s_1khz_s": ("identification: 30 s at 1 kHz (rates from the spline) < 2 s", 2.0, "max"),
    "sweep_designs_per_s": ("sweep: 4 manoeuvres x 301 samples + excursions + envelope >= 2,000 designs/s",
                            2000.0, "min"),
    "stewart6_sweep_designs_per_s": ("stewart6: sweep, 4 manoeuvres x 301 samples + excursions + envelope "
                                     ">= 1,000 designs/s (one core)", 1000.0, "min"),
    "batch_forces_samples_per_s": ("batch leg forces >= 8,000,000 samples/s (one core)", 8e6, "min"),
    "stewart6_batch_forces_samples_per_s": ("stewart6: batch leg forces >= 5,000,000 samples/s (one core)",
                                            5e6, "min"),
    "batch_forces_vs_bare_mj_inverse": ("batch leg forces >= 50x a bare mj_inverse call per sample",
                                        50.0, "min"),
    "sweep_scaling_2_workers": ("sweep: 2 local workers >= 1.7x one worker", 1.7, "min"),
    "live_500_jitter_p99_ms": ("live at 500 Hz: output-interval jitter p99 <= 0.5 ms", 0.5, "max"),
    "live_500_jitter_max_ms": ("live at 500 Hz: output-interval jitter max <= 2 ms", 2.0, "max"),
    "live_500_latency_p99_ms": ("live at 500 Hz: packet-to-command latency p99 <= 2.5 ms (a tick + 0.5)",
                                2.5, "max"),
    "live_500_work_p99_us": ("live at 500 Hz: loop work per tick p99 <= 100 us", 100.0, "max"),
    "live_1000_jitter_p99_ms": ("live at 1 kHz: output-interval jitter p99 <= 0.5 ms", 0.5, "max"),
    "live_1000_jitter_max_ms": ("live at 1 kHz: output-interval jitter max <= 2 ms", 2.0, "max"),
    "live_1000_latency_p99_ms": ("live at 1 kHz: packet-to-command latency p99 <= 1.5 ms (a tick + 0.5)",
                                 1.5, "max"),
    "live_1000_work_p99_us": ("live at 1 kHz: loop work per tick p99 <= 100 us", 100.0, "max"),
}

_SENDER = """
import json, socket, sys, time, math
port, seconds = int(sys.argv[1]), float(sys.argv[2])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
t0 = time.perf_counter(); k = 0
while time.perf_counter() - t0 < seconds:
    t = k / 60.0
    s.sendto(json.dumps({"t": t, "fx": 2.0 * math.sin(0.7 * t), "fy": 1.0 * math.sin(0.4 * t), "fz": -9.81,
                         "p": 0.1 * math.sin(1.1 * t), "q": 0.1 * math.sin(0.9 * t), "r": 0.0}).encode(),
             ("127.0.0.1", port))
    k += 1
    time.sleep(max(0.0, t0 + k / 60.0 - time.perf_counter()))
"""


def _section_live(params: Parameters, say, seconds: float = 10.0) -> dict:
    """The live loop at 500 Hz and 1 kHz: a 60 Hz udp-json sender in another process, a JSON UDP
    sink, ``seconds`` per rate after a 3 s engage. Not pinned: the sender has the other core."""
    import socket
    import subprocess
    import sys

    from .live.driver import Driver
    from .live.loop import LiveLoop
    from .live.sinks import Formatter, UdpSink
    from .live.sources import UdpSource
    from .machines import machine_for

    machine = machine_for(params)
    values: dict = {}
    rows = {}
    import gc

    gc.collect()
    time.sleep(3.0)  # the sweep's Dask worker processes are still exiting: let the machine settle
    for rate in (500, 1000):
        say(f"live_{rate}")
        src = UdpSource("udp-json", "127.0.0.1", 0)
        sink_rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sink_rx.bind(("127.0.0.1", 0))
        sink = UdpSink("127.0.0.1", sink_rx.getsockname()[1], Formatter(machine, "json"))
        driver = Driver(machine, float(rate), engage=1.0)
        loop = LiveLoop(driver, [src], [sink], duration=seconds)
        load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        sender = subprocess.Popen([sys.executable, "-c", _SENDER, str(src.address[1]), str(seconds + 5)])
        try:
            st = loop.run().as_dict()
        finally:
            sender.kill()
            sender.wait()
            src.close()
            sink.close()
            sink_rx.close()
        st["load_avg_1min_before"] = load0
        rows[str(rate)] = st
        values[f"live_{rate}_jitter_p99_ms"] = st["jitter_ms"]["p99"]
        values[f"live_{rate}_jitter_max_ms"] = st["jitter_ms"]["max"]
        values[f"live_{rate}_latency_p99_ms"] = st["latency_ms"]["p99"]
        values[f"live_{rate}_work_p99_us"] = st["work_us"]["p99"]
        values[f"live_{rate}_overruns"] = st["overruns"]
    return {"values": values, "live": rows}

#: The spec's example limits, used by the workspace section where the parameters give none.
SPEC_LIMITS = {"length_range": (0.7, 1.7), "force_range": (-12000.0, 15000.0), "speed_max": 0.6,
               "diameter": 0.12, "base_cone_deg": 45.0, "platform_cone_deg": 55.0}


class BenchmarkError(RuntimeError):
    """The contenders disagree: a timing of a wrong answer is worthless."""


@dataclass
class _Entry:
    name: str
    kind: str  # "ours" or "peer"
    what: str
    per_sample: np.ndarray  # seconds per sample, one per repeat

    def row(self) -> dict:
        t = self.per_sample
        med = float(np.median(t))
        q25, q75 = np.percentile(t, [25, 75])
        return {"name": self.name, "kind": self.kind, "what": self.what,
                "min_us": float(t.min()) * 1e6, "median_us": med * 1e6, "max_us": float(t.max()) * 1e6,
                "iqr_pct": float((q75 - q25) / med * 100.0),
                "samples_per_s": 1.0 / med, "repeats": int(t.size)}


def _time(fn: Callable[[], object], n: int, repeats: int) -> tuple[np.ndarray, object]:
    """Seconds per sample of each timed run of ``fn`` (after one warm-up), and its last result."""
    result = fn()  # warm-up: compilation, caches
    out = np.empty(repeats)
    for r in range(repeats):
        start = time.perf_counter()
        result = fn()
        out[r] = (time.perf_counter() - start) / n
    return out, result


def _peer_pinocchio(params: Parameters):
    """What a user writes with Pinocchio alone: rnea + loop Jacobian + solve, per sample."""
    import pinocchio as pin

    from .machines.rph3.urdf import closures_text, urdf_text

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

    from .machines.rph3.mjcf import mjcf_text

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


def _one_core() -> Callable[[], None]:
    """Pin the process to one CPU while timing (where the OS allows); returns the undo."""
    if not hasattr(os, "sched_getaffinity"):
        return lambda: None
    before = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, {min(before)})
    except OSError:
        return lambda: None
    return lambda: os.sched_setaffinity(0, before)


def _section_workspace(params: Parameters, repeats: int, grid: int, add_entry, say) -> dict:
    """Workspace: the grid check (IK + every limit + cond per pose) and excursions + envelope.

    Limits the parameters do not give are taken from :data:`SPEC_LIMITS` (every check runs).
    Agreement: the cheap feasibility test of the excursions (cosines, early exit) against the
    full margins on the grid's poses."""
    from . import workspace as ws
    from .workspace.limits import _feasible

    given = {k: (np.array(v) if isinstance(v, tuple) else v) for k, v in SPEC_LIMITS.items()
             if getattr(params, k) is None}
    p = params.replace(**given)
    model = ws.build_workspace(p)
    lo, hi = p.heave_range
    H = np.linspace(lo, hi, grid)
    A = np.linspace(-np.pi / 2, np.pi / 2, grid + 2)[1:-1]
    X = np.ascontiguousarray(np.stack(np.meshgrid(H, A, A, indexing="ij"), -1).reshape(-1, 3))
    say("workspace_grid")
    t_grid, _ = _time(lambda: ws.check_poses(model, X), X.shape[0], repeats)
    add_entry(_Entry("workspace_grid", "ours",
                     f"workspace check, {grid}^3 grid: IK + every limit + cond, per pose", t_grid))
    say("workspace_envelope")
    t_env, _ = _time(lambda: (ws.excursions(model), ws.envelope(model)), 1, repeats)
    add_entry(_Entry("workspace_envelope", "ours",
                     "excursions (6 ends, to 1e-12) + envelope at neutral, per machine", t_env))
    P, E, Qs = np.empty(9), np.empty(9), np.empty(3)
    sample = X[:: max(1, X.shape[0] // 20000)]
    cheap = np.array([_feasible(model.theta, model.lim, *x, P, E, Qs) for x in sample])
    full = np.all(ws.limit_margins(model, sample) >= 0, axis=1)
    mismatch = int(np.sum(cheap != full))
    failures = ([f"workspace: the excursions' feasibility test disagrees with the margins at {mismatch} "
                 "poses"] if mismatch else [])
    return {"values": {"workspace_grid_poses_per_s": 1.0 / float(np.median(t_grid)),
                       "workspace_envelope_ms": 1e3 * float(np.median(t_env))},
            "agreement": {"workspace_feasible_mismatches": mismatch,
                          "workspace_poses_compared": int(sample.shape[0]),
                          "workspace_limits_taken_from_spec": sorted(given)},
            "failures": failures}


def _section_cueing(params: Parameters, repeats: int, say, add_entry, hours: float = 1.0) -> dict:
    """Cueing: the streaming step, and an hour of 100 Hz flight offline (cue + IK + limits).

    The flight is broadband and seeded (sums of sines in every channel, +-0.5 g, +-20 deg/s).
    Agreement: every offline pose inside the workspace, and the streaming step's poses equal
    the offline path's at the same samples (two compiled loops)."""
    from .cueing import Flight, MotionCueing, cue_flight
    from .workspace import build_workspace, check_poses

    rate = 100.0
    n = int(hours * 3600 * rate)
    t = np.arange(n) / rate
    rng = np.random.default_rng(7)
    freq = rng.uniform(0.05, 3.0, (6, 8))
    phase = rng.uniform(0, 2 * np.pi, (6, 8))
    amp = np.array([4.9, 4.9, 4.9, 0.35, 0.35, 0.35])[:, None] / 8
    sig = np.stack([np.sum(amp[c] * np.sin(2 * np.pi * freq[c] * t[:, None] + phase[c]), axis=1)
                    for c in range(6)], -1)
    sig[:, 2] -= params.gravity
    flight = Flight(t, sig[:, :3], sig[:, 3:])
    cue = MotionCueing(params)
    model = build_workspace(params)
    from .machines.rph3.kinematics import inverse_kinematics

    def offline():
        res = cue_flight(params, flight, limiter=cue.limiter)
        inverse_kinematics(params, res.x, res.dx)
        return res, check_poses(model, res.x)

    say("cueing_offline")
    t_off, (res, check) = _time(offline, 1, max(1, min(repeats, 3)))
    add_entry(_Entry("cueing_offline", "ours", f"cue {hours:g} h of 100 Hz flight + IK + limits, per run",
                     t_off))
    m = min(2000, n)
    F, W = np.ascontiguousarray(sig[:m, :3]), np.ascontiguousarray(sig[:m, 3:])
    X = np.empty((m, 3))

    def stream():
        cue.reset(F[0], W[0])
        for i in range(1, m):
            X[i] = cue.step(F[i - 1], W[i - 1], 0.01)[0]
        return X

    say("cueing_step")
    t_step, xs = _time(stream, m - 1, repeats)
    add_entry(_Entry("cueing_step", "ours", "MotionCueing.step(f, omega, dt), one call per sample", t_step))
    diff = float(np.abs(xs[1:] - res.x[1:m]).max())
    # the optimal cueing: every step of 60 s of the same flight timed (not a mean: its p99 is the
    # target), the hour by the MPC offline from the mean step (the loop is the same per sample)
    from .cueing.mpc import MPCCueing

    say("mpc_step")
    mpc = MPCCueing(params, dt=0.01)
    k = max(repeats, min(6000, n) // repeats * repeats)
    steps = np.empty(k)
    for i in range(k):
        t0 = time.perf_counter()
        mpc.step(F[i % m], W[i % m], 0.01)
        steps[i] = time.perf_counter() - t0
    add_entry(_Entry("mpc_step", "ours", "MPCCueing.step(f, omega, dt): plan (DAQP) + apply, per sample",
                     steps.reshape(repeats, -1).mean(axis=1)))
    failures = []
    if mpc.failures:
        failures.append(f"mpc: {mpc.failures} of {k} solves failed")
    if not check.feasible.all():
        failures.append(f"cueing: {int((~check.feasible).sum())} offline poses outside the workspace")
    if not diff <= 1e-12:
        failures.append(f"cueing: the streaming and offline poses differ by {diff:.3g}")
    return {"values": {"cueing_step_us": 1e6 * float(np.median(t_step)),
                       "mpc_step_p50_ms": 1e3 * float(np.percentile(steps, 50)),
                       "mpc_step_p99_ms": 1e3 * float(np.percentile(steps, 99)),
                       "mpc_step_max_ms": 1e3 * float(steps.max()),
                       "mpc_solve_p99_ms": 1e3 * float(np.percentile(mpc.solve_times, 99)),
                       "mpc_hour_s": 3600 * 100 * float(steps.mean()),
                       "cueing_offline_x_realtime": hours * 3600 / float(np.median(t_off)),
                       "cueing_offline_s": float(np.median(t_off))},
            "agreement": {"cueing_stream_vs_offline_max_diff": diff,
                          "cueing_poses_outside_workspace_mismatches": int((~check.feasible).sum())},
            "failures": failures}


def _section_control(params: Parameters, repeats: int, say, add_entry, short: bool = False) -> dict:
    """Control: one control step (controller update + plant step) with ideal legs, the hydraulic
    closed loop's real-time factor, and the tracking targets on the RPH manoeuvre. Agreement:
    the applied forces of the run equal the NOC inverse dynamics of the motion it produced."""
    from .control import Plant
    from .control.controllers import make_controller
    from .control.simulate import track

    traj = manoeuvre("rph", samples=61 if short else 301, heave_range=tuple(params.heave_range))
    settle = 0.05 if short else 0.5
    rows = {}
    runs = {}
    for act in ("ideal", "hydraulic"):
        plant = Plant(params, act)
        controller = make_controller("ctc", params, plant)
        say(f"control_{act}")
        track(plant, controller, traj, settle=settle)  # warm-up
        # the loop's own time (track's wall_s): sensor, controller update, plant step, logging
        per_step = []
        for _ in range(repeats):
            res = track(plant, controller, traj, settle=settle)
            per_step.append(res.wall_s / res.t.size)
        rows[act] = np.array(per_step)
        runs[act] = res
        add_entry(_Entry(f"control_ctc_{act}", "ours", f"ctc + {act} plant, one control step (1 kHz)",
                         rows[act]))
    errs = {}
    for payload in (0.0, 0.3):
        plant = Plant(params, "ideal", payload_error=payload)
        for name in ("pid", "ctc"):
            r = track(plant, make_controller(name, params, plant), traj, settle=settle)
            e = r.error
            errs[name, payload] = float(np.abs(e[:, 0]).max() / 0.4 + np.abs(e[:, 1:]).max() / 1.05)
    res = runs["hydraulic"]
    f_id = noc.leg_forces(params, res.x, res.dx, res.ddx)
    diff = float(np.abs(f_id - res.f).max())
    tol = 1e-6 * float(np.abs(res.f).max())
    return {"values": {"control_step_us": 1e6 * float(np.median(rows["ideal"])),
                       "control_hydraulic_x_realtime": 1e-3 / float(np.median(rows["hydraulic"])),
                       "control_ctc_vs_pid": errs["pid", 0.0] / errs["ctc", 0.0],
                       "control_ctc_vs_pid_payload": errs["pid", 0.3] / errs["ctc", 0.3]},
            "agreement": {"control_forces_vs_noc_max_diff_N": diff},
            "failures": [] if diff <= tol else [f"control: applied forces differ from the inverse dynamics "
                                                f"of the motion by {diff:.3g} N"]}


def _section_identification(params: Parameters, repeats: int, say, add_entry, seconds: float = 30.0) -> dict:
    """Identification of ``seconds`` of 1 kHz data (sums of sines; forces of a heavier platform
    with 1 % noise; rates from the smoothing spline). Agreement: the identified mass within
    0.5 % of the truth."""
    from .identification import identify
    from .identification.fit import rates_from_samples

    truth = params.replace(platform_mass=params.platform_mass * 1.17)
    t = np.arange(int(seconds * 1000)) / 1000.0
    rng = np.random.default_rng(11)
    x = np.broadcast_to(params.neutral_pose, (t.size, 3)).copy()
    dx, ddx = np.zeros_like(x), np.zeros_like(x)
    for j, amp in enumerate((0.05, 0.1, 0.1)):
        for fr in (0.13, 0.29, 0.47, 0.71):
            ph, w = rng.uniform(0, 2 * np.pi), 2 * np.pi * fr
            x[:, j] += amp / 2 * np.sin(w * t + ph)
            dx[:, j] += amp / 2 * w * np.cos(w * t + ph)
            ddx[:, j] -= amp / 2 * w * w * np.sin(w * t + ph)
    f = fast.leg_forces_batch(fast.build_model(truth), x, dx, ddx)
    f += 0.01 * np.abs(f).max() * rng.normal(size=f.shape)

    def run():
        d1, d2 = rates_from_samples(t, x, 5.0)
        return identify(params, t, x, d1, d2, f)

    say("identify")
    times, res = _time(run, 1, max(1, min(repeats, 3)))
    add_entry(_Entry("identify_30s", "ours", f"identify {seconds:g} s at 1 kHz incl. the spline, per run",
                     times))
    err = abs(res.params.platform_mass / truth.platform_mass - 1)
    return {"values": {"identify_30s_1khz_s": float(np.median(times)) * 30.0 / seconds},
            "agreement": {"identify_mass_relative_error": err},
            "failures": [] if err < 5e-3 else [f"identification: the mass is off by {100 * err:.2f} %"]}


def _peer_mj_inverse(params: Parameters):
    """A bare ``mj_inverse`` of the opened tree per sample (no Jacobians, no loop closure)."""
    import mujoco

    from .machines.rph3.mjcf import mjcf_text

    m = mujoco.MjModel.from_xml_string(mjcf_text(params))
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    d = mujoco.MjData(m)

    def run(q, v, a):
        for i in range(q.shape[0]):
            d.qpos[:], d.qvel[:], d.qacc[:] = q[i], v[i], a[i]
            mujoco.mj_inverse(m, d)
        return None

    return run


def _sweep_space(params: Parameters, n_side: int = 40, n_com: int = 25):
    from .sweep.space import space_from_dict

    given = {k: (np.array(v) if isinstance(v, tuple) else v) for k, v in SPEC_LIMITS.items()
             if getattr(params, k) is None}
    base = params.replace(**given)
    return space_from_dict({"sweep": {"geometry.base_side": {"min": 1.7, "max": 2.4, "count": n_side},
                                      "platform.com[2]": {"min": 0.0, "max": 0.6, "count": n_com}}}, base)


def _section_sweep(params: Parameters, repeats: int, say, add_entry, designs: int) -> dict:
    """Designs per second of the sweep kernel on one core (the spec's example limits, so every
    check runs), what bounds it (the motion pass against the excursions), and the agreement
    of one row with the single-design calls."""
    from .sweep.kernels import _motion_soa, evaluate
    from .sweep.table import build_job, evaluate_range
    from .workspace import build_workspace, excursions
    from .workspace.envelope import EXCURSION_STEP

    space = _sweep_space(params)
    job = build_job(space)
    values = space.values(0, designs)
    base, slots = space.base_flat, space.slots
    evaluate(base, slots, values[:2], job.motions, EXCURSION_STEP)  # compile / load
    say("sweep")
    times, _ = _time(lambda: evaluate(base, slots, values, job.motions, EXCURSION_STEP), designs, repeats)
    add_entry(_Entry("sweep_design", "ours", f"one design: {job.motions.shape[1]} samples, every limit, "
                     "excursions + envelope", times))
    per_design = float(np.median(times))
    ws = build_workspace(space.parameters(values[0]))
    W = np.empty((25, job.motions.shape[1]))
    lim = ws.lim.copy()
    t_motion, _ = _time(lambda: _motion_soa(ws.theta, lim, job.motions, W), 1, repeats)
    t_exc, ex = _time(lambda: excursions(ws), 1, repeats)
    row = evaluate_range(job, 0, 1).to_pylist()[0]
    diff = max(abs(row[f"{a}_excursion_{s}"] - ex[a]["excursion"][k]) for a in ("heave", "roll", "pitch")
               for k, s in enumerate(("min", "max")))
    return {"values": {"sweep_designs_per_s": 1.0 / per_design,
                       "sweep_motion_pass_us": float(np.median(t_motion)) * 1e6,
                       "sweep_excursions_us": float(np.median(t_exc)) * 1e6},
            "agreement": {"sweep_excursion_max_diff": diff},
            "failures": [] if diff <= 1e-9 else
            [f"sweep: excursions differ from the library's by {diff:.3g}"]}


def _section_stewart(repeats: int, say, add_entry, samples: int) -> dict:
    """The Stewart platform (``examples/stewart.toml``) beside the paper's machine: its compiled leg
    forces (batch and one call per sample), the 13-body NumPy forces, one guard tick; agreement of
    the compiled forces with Pinocchio's closed chain."""
    from .compare_machines import MachineSpec, standard_manoeuvre
    from .guard import Guard
    from .machines import machine_for
    from .machines.stewart6 import StewartParameters, leg_forces, load_stewart
    from .machines.stewart6 import fast as sfast
    from .machines.stewart6.urdf import closed_chain, pinocchio_leg_forces

    shipped = Path(__file__).resolve().parents[2] / "examples" / "stewart.toml"   # a source checkout
    sp = load_stewart(shipped) if shipped.is_file() else StewartParameters()
    t, X, DX, DDX = standard_manoeuvre(MachineSpec("stewart6", sp, ""), "roll", samples, 3.0)
    model = sfast.build_model(sp)
    say("stewart6")
    times, F = _time(lambda: sfast.leg_forces_batch(model, X, DX, DDX), samples, repeats)
    add_entry(_Entry("stewart6_forces_batch", "ours", "stewart6: leg forces, compiled batch", times))
    work, out = np.empty(sfast.WORK_SIZE), np.empty(6)

    def single():
        for i in range(samples):
            sfast.leg_forces_sample(model, X[i], DX[i], DDX[i], work, out)

    times_1, _ = _time(single, samples, repeats)
    add_entry(_Entry("stewart6_forces_single", "ours", "stewart6: leg forces, compiled, one call per sample",
                     times_1))
    few = min(samples, 100)
    times_np, _ = _time(lambda: [leg_forces(sp, X[i], DX[i], DDX[i]) for i in range(few)], few,
                        min(repeats, 3))
    add_entry(_Entry("stewart6_forces_numpy", "ours",
                     "stewart6: leg forces, 13 bodies by virtual power, numpy", times_np))
    guard = Guard(machine_for(sp), float(t[1] - t[0]))
    target = np.concatenate([X, DX, DDX], 1)

    def ticks():
        guard.reset(X[0], synced=True)
        for i in range(samples):
            guard.step(target[i])

    times_g, _ = _time(ticks, samples, repeats)
    add_entry(_Entry("stewart6_guard_step", "ours", "stewart6: one guard tick (every limit, stopping pose)",
                     times_g))
    chain = closed_chain(sp)
    idx = np.linspace(0, samples - 1, 5).astype(int)
    diff = max(float(np.abs(pinocchio_leg_forces(sp, X[i], DX[i], DDX[i], chain)[0] - F[i]).max())
               for i in idx)
    return {"values": {"stewart6_batch_forces_samples_per_s": 1.0 / float(np.median(times)),
                       "stewart6_single_forces_us": float(np.median(times_1)) * 1e6,
                       "stewart6_guard_step_us": float(np.median(times_g)) * 1e6},
            "agreement": {"stewart6_fast_vs_pinocchio_max_diff_N": diff},
            "failures": [] if diff <= 1e-6 * float(np.abs(F).max()) else
            [f"stewart6: compiled forces differ from Pinocchio's by {diff:.3g} N"]}


def _section_stewart_sweep(repeats: int, say, add_entry, designs: int) -> dict:
    """Designs per second of the Stewart sweep kernel on one core, on the same four manoeuvres x 301
    samples as the paper's machine's row (and on its default three), every limit given (the shipped
    file with both joint cones added); agreement of one row's excursions with the NumPy search."""
    import dataclasses

    from .machines.stewart6 import StewartParameters, load_stewart
    from .machines.stewart6.workspace import excursions
    from .sweep.space import space_from_dict
    from .sweep.table import build_job, evaluate_values

    shipped = Path(__file__).resolve().parents[2] / "examples" / "stewart.toml"
    sp = load_stewart(shipped) if shipped.is_file() else StewartParameters()
    sp = dataclasses.replace(sp, shared=sp.shared.replace(base_cone_deg=45.0, platform_cone_deg=60.0))
    n = max(2, int(round(designs ** 0.5)))
    space = space_from_dict({"sweep": {"geometry.base_radius": {"min": 0.9, "max": 1.2, "count": n},
                                       "geometry.platform_half_angle_deg": {"min": 5.0, "max": 20.0,
                                                                            "count": n}}}, sp)
    say("stewart6 sweep")
    out = {}
    for key, names in (("stewart6_sweep_designs_per_s", ("heave", "roll", "pitch", "rph")),
                       ("stewart6_sweep_default_designs_per_s", None)):
        job = build_job(space, manoeuvres=names)
        values = space.values(0, n * n)
        ev = space.schema.evaluate
        ev(space.base_flat, space.slots, values[:2], job.motions, job.steps)   # compile / load
        times, _ = _time(lambda job=job, values=values, ev=ev: ev(space.base_flat, space.slots, values,
                                                                  job.motions, job.steps), n * n, repeats)
        add_entry(_Entry(key.removesuffix("_designs_per_s"), "ours",
                         f"stewart6: one design, {job.motions.shape[1]} samples, every limit, excursions + "
                         "envelope", times))
        out[key] = 1.0 / float(np.median(times))
    row = evaluate_values(job, [[sp.base_radius, sp.platform_half_angle_deg]]).to_pylist()[0]  # the file's
    ex = excursions(sp)
    diff = max(abs(row[f"{a}_excursion_{s}"] - ex[a]["excursion"][k]) for a in ex
               for k, s in enumerate(("min", "max")))
    return {"values": out, "agreement": {"stewart6_sweep_excursion_max_diff": diff},
            "failures": [] if diff <= 1e-9 else
            [f"stewart6 sweep: excursions differ from the NumPy search by {diff:.3g}"]}


def _sweep_scaling(params: Parameters, say, repeats: int = 3) -> dict:
    """A sweep of 16,000 designs on an in-process cluster of one and of two workers (not
    pinned), from end to end: tasks, the rows as tables, the Parquet parts; the median rate of
    ``repeats`` runs each (one run moves by 10-15 % with the machine's load)."""
    import tempfile

    from .sweep.engine import cluster, run_sweep
    from .sweep.table import build_job

    job = build_job(_sweep_space(params, 160, 100))
    rate = {}
    for n in (1, 2):
        say(f"sweep on {n} worker(s)")
        with tempfile.TemporaryDirectory() as folder, cluster(workers=n) as client:
            warm = build_job(_sweep_space(params, 4, 5))
            run_sweep(warm, f"{folder}/warm", client, chunk=1)  # every worker loads the kernels
            runs = [run_sweep(job, f"{folder}/r{k}", client, chunk=1000).designs_per_s
                    for k in range(repeats)]
        rate[n] = float(np.median(runs))
    return {"sweep_local_1_worker_designs_per_s": rate[1], "sweep_local_2_workers_designs_per_s": rate[2],
            "sweep_scaling_2_workers": rate[2] / rate[1]}


def run_benchmark(params: Parameters | None = None, samples: int = 2000, repeats: int = 7,
                  paper: bool = True, progress: Callable[[str], None] | None = None,
                  grid: int = 101, cue_hours: float = 1.0, live_seconds: float = 10.0) -> dict:
    """Time every contender on the same ``samples`` RPH samples; check they agree.

    The workspace section times the limit checks on a ``grid``-cubed pose grid.

    Returns a JSON-ready dict: ``entries`` (per contender), ``ratios`` (peer time /
    our time, > 1 means ours is faster), ``agreement`` (max differences and
    tolerances), ``targets`` (value, target, reached). Raises :class:`BenchmarkError`
    when a contender's answer disagrees.
    """
    from .machines.rph3.closed_chain import MotionBaseModel
    from .pinocchio_model import constrained_forward_dynamics

    if samples < 2 or repeats < 1:
        raise ValueError(f"need samples >= 2 and repeats >= 1, got {samples} and {repeats}")
    params = Parameters() if params is None else params
    say = progress or (lambda name: None)
    traj = manoeuvre("rph", samples=samples, heave_range=tuple(params.heave_range))
    X, DX, DDX = (np.ascontiguousarray(a) for a in (traj.x, traj.dx, traj.ddx))
    k = inverse_kinematics(params, X, DX, DDX)
    Q, DQ, DDQ = (np.ascontiguousarray(a) for a in (k.q, k.dq, k.ddq))
    model, data = fast.build_model(params), fast.Data()
    mb = MotionBaseModel(params)
    tq, tv, ta = mb.tree_state(X, DX, DDX)
    n = samples
    entries: list[_Entry] = []
    results: dict[str, object] = {}  # each contender's answer, for the agreement check

    def add(name: str, kind: str, what: str, fn: Callable[[], object]) -> None:
        say(name)
        times, results[name] = _time(fn, n, repeats)
        entries.append(_Entry(name, kind, what, times))

    def loop(fn, *arrays):
        out = np.empty((n, 3))

        def run():
            for i in range(n):
                out[i] = fn(*(a[i] for a in arrays))
            return out

        return run

    undo = _one_core()
    try:
        add("ik_batch", "ours", "IK pose+rates, numpy batch", lambda: inverse_kinematics(params, X, DX, DDX))
        add("fk_batch", "ours", "FK pose+rates, compiled, warm chain",
            lambda: fast.forward_kinematics_batch(model, Q, DQ, DDQ, x0=X[0]))

        def fk_single_run():
            data.x[:], data.valid = X[0], True
            return loop(lambda q, dq, ddq: fast.forward_kinematics_sample(model, data, q, dq, ddq),
                        Q, DQ, DDQ)()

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
        mujoco_note = None
        try:
            peer_mj = _peer_mujoco(params)
        except ImportError:
            mujoco_note = ("mujoco is not installed, so the MuJoCo peers and their targets show n/a: "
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
        sections = [_section_workspace(params, repeats, grid, entries.append, say),
                    _section_cueing(params, repeats, say, entries.append, cue_hours),
                    _section_control(params, min(repeats, 3), say, entries.append, short=samples < 100),
                    _section_identification(params, repeats, say, entries.append,
                                            seconds=3.0 if samples < 100 else 30.0),
                    _section_sweep(params, repeats, say, entries.append,
                                   designs=100 if samples < 100 else 1000),
                    _section_stewart(repeats, say, entries.append, samples),
                    _section_stewart_sweep(repeats, say, entries.append,
                                           designs=16 if samples < 100 else 400)]
    finally:
        undo()
    scaling = _sweep_scaling(params, say)
    live = _section_live(params, say, seconds=2.0 if samples < 100 else live_seconds)

    paper_wall = None
    if paper:
        say("paper")
        from .study import run_study, write_study

        start = time.perf_counter()
        with tempfile.TemporaryDirectory() as folder:
            write_study(run_study(params), folder)
        paper_wall = time.perf_counter() - start

    # -- agreement -------------------------------------------------------------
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
    for section in sections:
        agreement.update(section["agreement"])
        failures += section["failures"]
    agreement["passed"] = not failures

    rows = {e.name: e.row() for e in entries}
    med = {name: r["median_us"] for name, r in rows.items()}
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
        "paper_wall_s": paper_wall,
        "batch_forces_samples_per_s": 1e6 / med["noc_batch"],
        "batch_forces_vs_bare_mj_inverse": (med["peer_mj_inverse"] / med["noc_batch"]
                                            if "peer_mj_inverse" in med else None),
        **scaling,
        **live["values"],
    }
    for section in sections:
        values.update(section["values"])
    targets = {}
    for key, (text, goal, bound) in TARGETS.items():
        value = values[key]
        reached = None if value is None else (value <= goal if bound == "max" else value >= goal)
        targets[key] = {"target": text, "value": value, "goal": goal, "reached": reached}
    extra = {k: v for k, v in values.items() if k not in TARGETS}
    result = {
        "samples": n, "repeats": repeats, "manoeuvre": "rph",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "processor": platform.machine(), "cpu_model": _cpu_model(),
                    "pinned_to_one_core": hasattr(os, "sched_setaffinity"),
                    "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None},
        "entries": [rows[e.name] for e in entries], "ratios": ratios, "agreement": agreement,
        "targets": targets, "measures": extra, "notes": [mujoco_note] if mujoco_note else [],
        "live": live["live"],
    }
    if failures:
        raise BenchmarkError("; ".join(failures))
    return result


def _cpu_model() -> str | None:
    """The CPU's model name (``/proc/cpuinfo``): timings move 2-3x between hosts (seen: the same code ran
    the rph3 batch at 11.8-12.5 M samples/s on one host and 4.4 M/s on an AMD EPYC one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def format_benchmark(result: dict) -> str:
    """The result as text tables: timings, ratios, agreement, targets."""
    cpu = result["machine"].get("cpu_model")
    lines = [f"motionbase bench: {result['samples']} RPH samples x {result['repeats']} repeats "
             f"({result['machine']['cpus']} CPUs{f', {cpu}' if cpu else ''}, timed on one)", "",
             f"{'contender':<22} {'kind':<5} {'min us':>8} {'median us':>9} {'max us':>8} {'IQR %':>6} "
             f"{'samples/s':>10}  what"]
    for r in result["entries"]:
        lines.append(f"{r['name']:<22} {r['kind']:<5} {r['min_us']:>8.3f} {r['median_us']:>9.3f} "
                     f"{r['max_us']:>8.3f} {r['iqr_pct']:>6.1f} {r['samples_per_s']:>10.3g}  {r['what']}")
    lines += ["", "speed-up (peer median / our median):"]
    lines += [f"  {k:<40} {v:>8.1f}x" for k, v in result["ratios"].items()]
    a = result["agreement"]
    lines += ["", f"agreement ({'passed' if a['passed'] else 'FAILED'}; forces vs {a['reference']}, "
                  f"tolerance {a['force_tol_N']:.2g} N of peak {a['peak_N']:.0f} N):"]
    lines += [f"  {k:<36} {v:.3g}" for k, v in a.items()
              if k.endswith(("_diff_N", "_diff", "_mismatches"))]
    if result.get("measures"):
        lines += ["", "other measures:"]
        lines += [f"  {k:<36} {v:.4g}" for k, v in result["measures"].items() if v is not None]
    load = result["machine"].get("load_avg_1min")
    load_note = load is not None and load > 1.5  # the bench itself keeps one core busy
    lines += ["", "targets:"]
    if load_note:
        lines.append(f"  (load average {load:.2f} during the run: timings of a loaded machine)")
    for t in result["targets"].values():
        state = "n/a" if t["reached"] is None else ("reached" if t["reached"] else "MISSED")
        if t["reached"] is False and load_note:
            state += " (loaded machine)"
        value = "-" if t["value"] is None else f"{t['value']:.4g}"
        lines.append(f"  {t['target']:<66} {value:>12}  {state}")
    lines += [f"note: {n}" for n in result["notes"]]
    return "\n".join(lines)
