"""Is the motion a machine receives one it can follow? The six flights of docs/mpc.md, cued by both
algorithms at a fixed 100 Hz on the given parameter files, judged from the written poses alone: the
acceleration and jerk from their second and third differences against ``[motion]`` (and the share of
samples whose acceleration zig-zags: its change flips sign and back at once), the leg forces along the
cubic spline through them against ``force_range``, and the perceived error beside them.

Run: python scripts/smooth_motion.py [PARAMS.toml ...] [--flights a,b,...] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from motionbase.cueing import run_jsbsim
from motionbase.cueing.compare import compare_cueing
from motionbase.cueing.mpc import load_mpc_settings
from motionbase.cueing.washout import load_settings
from motionbase.machines import load_machine_params, machine_for
from motionbase.motion import between_samples, pose_differences, sign_flip_share

FLIGHTS = ("c172_takeoff_climb_turn", "c172_cruise_turbulence", "c172_elevator_doublet", "rudder_kick",
           "737_cruise_steady_turn", "T37")


def load(path):
    return load_machine_params(path)


def spline_forces(params, machine, t, x):
    """Actuator forces (a leg's force, a crank's motor torque) along the not-a-knot cubic spline through the
    poses (8 points a sample interval), by the machine model's compiled route."""
    from motionbase.machines import machine_model

    _, xd, dxd, ddxd = between_samples(t, x, 8)
    return machine_model(params).leg_forces(xd, dxd, ddxd, route="compiled", check=False)


def judge(params, machine, t, x):
    acc, jerk = pose_differences(t, x)
    a = float(np.max(np.abs(acc).max(0) / machine.acceleration_max))
    j = float(np.max(np.abs(jerk).max(0) / machine.jerk_max))
    flips = float(sign_flip_share(t, x, machine.jerk_max).max())
    from motionbase.machines import part

    fr = part(params, "cueing").leg_limits(params)["force_range"]
    over = float("nan")
    if fr is not None:
        f = spline_forces(params, machine, t, x)
        lo, hi = fr
        over = float(max(0.0, (f.max() - hi), (lo - f.min())) / (hi - lo))
    return {"acc_over_limit": a, "jerk_over_limit": j, "flip_share": flips, "force_excess_share": over}


def outside_criteria(row: dict) -> bool:
    """Whether a judged motion misses the smooth-motion issue's criteria: acceleration or jerk above its
    limit by more than 5 % (discretisation), zig-zags on more than 1 % of the samples, spline forces
    beyond the range by more than 1 % of it."""
    return (row["acc_over_limit"] > 1.05 or row["jerk_over_limit"] > 1.05 or row["flip_share"] > 0.01
            or row["force_excess_share"] > 0.01)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("params", nargs="*", default=["examples/limits.toml"])
    p.add_argument("--flights", default=",".join(FLIGHTS))
    p.add_argument("--algorithms", default="classical,mpc")
    p.add_argument("--cueing", help="a cueing TOML: the washout's sections and the MPC's [mpc] table")
    p.add_argument("--json")
    args = p.parse_args()
    settings = load_settings(args.cueing) if args.cueing else None
    mpc = load_mpc_settings(args.cueing) if args.cueing else None
    rows = []
    for path in args.params:
        params = load(path)
        machine = machine_for(params)
        for name in args.flights.split(","):
            flight = run_jsbsim(name, rate=100.0)
            algs = tuple(args.algorithms.split(","))
            metrics, results = compare_cueing(params, flight, algs, settings, mpc)
            for alg in ("none", *algs):
                r = results[alg]
                m = metrics[alg]
                row = {"params": path, "flight": name, "algorithm": alg, "error": m["total_error"],
                       "channels": {c: v["error"] for c, v in m["channels"].items()},
                       "peak_leg_speed": m["peak_leg_speed_m_s"], "peak_leg_force": m["peak_leg_force_N"],
                       "solve_p99_ms": m.get("solve_ms", {}).get("p99"), **judge(params, machine, r.t, r.x)}
                rows.append(row)
                print(f"{path:>24} {name:>24} {alg:>9}: error {row['error']:6.2f}, acceleration/limit "
                      f"{row['acc_over_limit']:.3f}, jerk/limit {row['jerk_over_limit']:.3f}, zig-zags "
                      f"{100 * row['flip_share']:.2f} %, spline force beyond the range "
                      f"{100 * row['force_excess_share']:.2f} % of it", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    bad = [r for r in rows if outside_criteria(r)]
    print(f"{len(rows)} motions, {len(bad)} outside the criteria")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
