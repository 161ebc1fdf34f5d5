"""The live stream judged as scripts/smooth_motion.py judges a cued file: ``motionbase live`` fed a JSBSim
flight over udp-json at 60 Hz with garbage in it (every 5th datagram: random bytes, truncated, NaN,
500 m/s^2, a packet from the past), the telemetry cut half-way for a few seconds (fade, and back),
then stopped (park); the per-tick log from the first engaging tick to the last parked one, judged from
its poses alone: accelerations and jerks from their differences against [motion], the zig-zag share,
the leg forces along the cubic spline through them against force_range.

Run: python scripts/smooth_live.py [PARAMS.toml ...] [--rates 200,500] [--algorithms classical,mpc]
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from smooth_motion import judge, load, outside_criteria  # noqa: E402

from motionbase.cueing import run_jsbsim  # noqa: E402
from motionbase.machines import machine_for  # noqa: E402


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def send(port: int, flight, gap: tuple[float, float], stop: threading.Event) -> None:
    rng = np.random.default_rng(5)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    t0 = time.perf_counter()
    for k in range(len(flight.t)):
        if stop.is_set():
            break
        t = float(flight.t[k])
        if not gap[0] <= t < gap[1]:
            f, w = flight.f[k], flight.omega[k]
            s.sendto(json.dumps({"t": t, "fx": f[0], "fy": f[1], "fz": f[2], "p": w[0], "q": w[1],
                                 "r": w[2]}).encode(), ("127.0.0.1", port))
            if k % 5 == 0:
                junk = [rng.bytes(int(rng.integers(1, 600))), b'{"t": 1, "fx": NaN}',
                        json.dumps({"t": t + 0.001, "fx": 500.0, "fy": 0, "fz": -9.81, "p": 0, "q": 0,
                                    "r": 0}).encode(),
                        json.dumps({"t": t - 3.0, "fx": 3.0, "fy": 0, "fz": -9.81, "p": 0, "q": 0,
                                    "r": 0}).encode()]
                s.sendto(junk[(k // 5) % len(junk)], ("127.0.0.1", port))
        time.sleep(max(0.0, t0 + (t - flight.t[0]) - time.perf_counter()))
    s.close()


def run(path: str, rate: float, alg: str, flight, folder: Path, cueing: str | None = None) -> dict:
    port = free_port()
    log = folder / f"live-{rate:g}-{alg}.csv"
    duration = flight.duration + 12.0
    args = [sys.executable, "-m", "motionbase", "live", "--source", f"udp-json:{port}", "--params", path,
            "--rate", f"{rate:g}", "--algorithm", alg, "--engage", "2", "--park-after", "2",
            "--duration", f"{duration:g}", "--log", str(log)] + (["--cueing", cueing] if cueing else [])
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    line = ""
    while "live at" not in line:
        line = proc.stderr.readline()
        if not line:
            raise RuntimeError(proc.stderr.read())
    stop = threading.Event()
    th = threading.Thread(target=send, args=(port, flight, (0.5 * flight.duration, 0.5 * flight.duration + 3),
                                             stop))
    th.start()
    _, err = proc.communicate(timeout=duration + 120)
    stop.set()
    th.join()
    if proc.returncode != 0:
        raise RuntimeError(err)
    cols = log.read_text().splitlines()
    head = cols[0].split(",")
    rows = [r.split(",") for r in cols[1:]]
    state = np.array([r[head.index("state")] for r in rows])
    ticks = np.flatnonzero(state != "parked")
    k0, k1 = max(0, ticks[0] - 1), min(len(rows), ticks[-1] + 2)   # first engaging .. last parked tick
    params = load(path)
    machine = machine_for(params)
    names = machine.dof_names
    t = np.array([float(r[0]) for r in rows[k0:k1]])
    x = np.array([[float(r[head.index(n)]) for n in names] for r in rows[k0:k1]])
    out = judge(params, machine, t, x)
    states = [s for i, s in enumerate(state[k0:k1]) if i == 0 or s != state[k0 + i - 1]]
    out.update({"params": path, "rate": rate, "algorithm": alg, "ticks": int(k1 - k0), "states": states,
                "dropped": [ln for ln in err.splitlines() if "packets received" in ln],
                "timing": [ln for ln in err.splitlines() if "work per tick" in ln]})
    return out


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("params", nargs="*", default=["examples/limits.toml"])
    p.add_argument("--rates", default="200,500")
    p.add_argument("--algorithms", default="classical,mpc")
    p.add_argument("--flight", default="c172_elevator_doublet")
    p.add_argument("--cueing", help="a cueing TOML for live --cueing (e.g. an [mpc] table's prediction)")
    p.add_argument("--json")
    args = p.parse_args()
    flight = run_jsbsim(args.flight, rate=60.0)
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for path in args.params:
            for rate in (float(r) for r in args.rates.split(",")):
                for alg in args.algorithms.split(","):
                    r = run(path, rate, alg, flight, Path(folder), args.cueing)
                    rows.append(r)
                    print(f"{path:>24} {rate:5g} Hz {alg:>9}: acceleration/limit {r['acc_over_limit']:.3f}, "
                          f"jerk/limit {r['jerk_over_limit']:.3f}, zig-zags {100 * r['flip_share']:.3f} %, "
                          f"spline force beyond the range {100 * r['force_excess_share']:.2f} % of it; "
                          f"{r['ticks']} ticks, {' -> '.join(r['states'])}; "
                          f"{r['dropped'][0].split(': ', 1)[-1]}", flush=True)
                    for ln in r["timing"]:   # the live run's own timing line
                        print(f"{'':>24}   {ln.split(': ', 1)[-1]}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    bad = [r for r in rows if outside_criteria(r)]
    print(f"{len(rows)} live runs, {len(bad)} outside the criteria")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
