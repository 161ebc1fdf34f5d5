"""A fair comparison of the cueing algorithms on one machine: the default washout, a washout that
``motionbase tune`` tuned for the machine, the optimal cueing (constant prediction; default or tuned
weights) and its oracle, on the six flights of docs/mpc.md, every motion through the guard.

Per flight and algorithm: the summed perceived error over the default washout's (the metric the MPC
and the tuner minimise) and, beside it, measures neither optimises: the raw cue error at the head
(RMS per channel over the channel's threshold, summed), the mean over the channels of the correlation
at the best lag and of that lag, and the false cues (episodes, seconds; :func:`report.false_cues`).

Run: python scripts/cueing_fair.py --params FILE [--tuned TUNED.toml] [--mpc-tuned MPC.toml] [--adaptive]
     [--flights a,b] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from motionbase.cueing import run_jsbsim
from motionbase.cueing.mpc import load_mpc_settings
from motionbase.cueing.tune import score_flight
from motionbase.cueing.washout import CueingSettings, load_settings
from motionbase.machines import load_machine_params

FLIGHTS = ("c172_takeoff_climb_turn", "c172_cruise_turbulence", "c172_elevator_doublet", "rudder_kick",
           "737_cruise_steady_turn", "T37")


def measures(score, thr) -> dict:
    ch = score.channels
    names = list(ch)
    corr = [ch[c]["lag_correlation"] for c in names if ch[c]["lag_correlation"] is not None]
    lag = [ch[c]["lag_s"] for c in names if ch[c]["lag_s"] is not None]
    return {"perceived": score.total,
            "raw": float(sum(ch[c]["rms_error"] / thr[j] for j, c in enumerate(names))),
            "corr": float(np.mean(corr)) if corr else float("nan"),
            "lag_s": float(np.mean(lag)) if lag else float("nan"),
            "false_cues": int(sum(ch[c]["false_cues"] for c in names)),
            "false_s": float(sum(ch[c]["false_cue_seconds"] for c in names)),
            "guard_share": score.guard_share}


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--params", required=True)
    p.add_argument("--tuned", help="a washout tuned by motionbase tune")
    p.add_argument("--mpc-tuned", help="MPC weights tuned by motionbase tune --algorithm mpc")
    p.add_argument("--adaptive", action="store_true", help="the MPC with prediction = \"adaptive\" beside it")
    p.add_argument("--flights", default=",".join(FLIGHTS))
    p.add_argument("--no-oracle", action="store_true")
    p.add_argument("--json")
    args = p.parse_args()
    params = load_machine_params(args.params)
    default = CueingSettings()
    thr = default.thresholds
    algs = {"washout": ("classical", default, None)}
    if args.tuned:
        algs["washout tuned"] = ("classical", load_settings(args.tuned), None)
    algs["mpc"] = ("mpc", default, load_mpc_settings(None))
    if args.adaptive:
        algs["mpc adaptive"] = ("mpc", default, load_mpc_settings(None, prediction="adaptive"))
    if args.mpc_tuned:
        algs["mpc tuned"] = ("mpc", load_settings(args.mpc_tuned), load_mpc_settings(args.mpc_tuned))
    if not args.no_oracle:
        algs["mpc oracle"] = ("mpc-oracle", default, load_mpc_settings(None))
    out: dict = {}
    for name in args.flights.split(","):
        fl = run_jsbsim(name, rate=100)
        row = {}
        for alg, (kind, cs, mp) in algs.items():
            row[alg] = measures(score_flight(params, fl, kind, cs, mp), thr)
        base = row["washout"]["perceived"]
        for alg in row:
            row[alg]["ratio"] = row[alg]["perceived"] / base
        out[name] = row
        print(f"{name}: " + "; ".join(f"{a} {v['ratio']:.3f} (raw {v['raw']:.1f}, corr {v['corr']:.2f}, "
                                      f"lag {v['lag_s']:.2f} s, false {v['false_cues']}/{v['false_s']:.1f} s)"
                                      for a, v in row.items()), flush=True)
    mean = {a: float(np.mean([out[f][a]["ratio"] for f in out])) for a in algs}
    worst = {a: max(out[f][a]["ratio"] for f in out) for a in algs}
    print("mean ratio to the default washout: " + ", ".join(f"{a} {mean[a]:.3f} (worst {worst[a]:.3f})"
                                                            for a in algs))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
