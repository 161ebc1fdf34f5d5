"""The cueing section: the washout streamed and offline, the optimal cueing's step."""

from __future__ import annotations

import time

import numpy as np

from ..params import Parameters
from .common import Entry, time_runs

__all__ = ["section_cueing"]

def section_cueing(params: Parameters, repeats: int, say, add_entry, hours: float = 1.0) -> dict:
    """Cueing: the streaming step, and an hour of 100 Hz flight offline (cue + IK + limits).

    The flight is broadband and seeded (sums of sines in every channel, +-0.5 g, +-20 deg/s).
    Agreement: every offline pose inside the workspace, and the streaming step's poses equal
    the offline path's at the same samples (two compiled loops)."""
    from ..cueing import Flight, MotionCueing, cue_flight
    from ..workspace import build_workspace, check_poses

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
    from ..machines import machine_model

    machine = machine_model(params)

    def offline():
        # the washout alone, as the streaming contender is (the guard has its own entries)
        res = cue_flight(params, flight, limiter=cue.limiter, guard=False)
        machine.inverse_kinematics(res.x, res.dx)
        return res, check_poses(model, res.x)

    say("cueing_offline")
    t_off, (res, check) = time_runs(offline, 1, max(1, min(repeats, 3)))
    add_entry(Entry("cueing_offline", "ours", f"cue {hours:g} h of 100 Hz flight + IK + limits, per run",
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
    t_step, xs = time_runs(stream, m - 1, repeats)
    add_entry(Entry("cueing_step", "ours", "MotionCueing.step(f, omega, dt), one call per sample", t_step))
    diff = float(np.abs(xs[1:] - res.x[1:m]).max())
    # the optimal cueing: every step of 60 s of the same flight timed (not a mean: its p99 is the
    # target), the hour by the MPC offline from the mean step (the loop is the same per sample); a
    # shorter run (--cue-hours below 1) times a 60th of its flight, the short benchmark 6 s
    from ..cueing.mpc import MPCCueing

    say("mpc_step")
    mpc = MPCCueing(params, dt=0.01)
    k = max(repeats, min(6000, n // 60) // repeats * repeats)
    steps = np.empty(k)
    for i in range(k):
        t0 = time.perf_counter()
        mpc.step(F[i % m], W[i % m], 0.01)
        steps[i] = time.perf_counter() - t0
    add_entry(Entry("mpc_step", "ours", "MPCCueing.step(f, omega, dt): plan (DAQP) + apply, per sample",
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


