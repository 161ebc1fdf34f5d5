"""One hour of ``motionbase live`` at 500 Hz with a replayed flight and ``--log``: is the resident memory
flat, and is the log complete on disk when the process is killed with SIGKILL at the end?

A JSBSim flight (c172_cruise_turbulence, 60 Hz) is tiled end to end into a flight CSV longer than the
run and replayed at wall-clock speed; the commands go to a UDP port read here. Every ``--every`` s the
resident set of the loop's process and of its log writer (from /proc) is written to ``--rss``. After
``--seconds`` the loop is killed with SIGKILL (no park, no flush: the worst case), the writer is given
its time to drain what it had, and the log's rows are compared with the commands received.

Run: python scripts/memory_hour.py [--seconds 3600] [--every 10] [--out DIR]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np


def rss_mb(pid: int) -> float:
    """VmRSS of a process in MB (0 when it has gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def tiled_flight(path: Path, seconds: float) -> None:
    """A flight CSV of at least ``seconds``: a JSBSim flight repeated, its time made continuous."""
    one = path.with_name("one.csv")
    subprocess.run([sys.executable, "-m", "motionbase", "flight", "--jsbsim", "c172_cruise_turbulence",
                    "--rate", "60", "--output", str(one)], check=True)
    rows = np.loadtxt(one, delimiter=",", skiprows=1)
    period = rows[-1, 0] - rows[0, 0] + (rows[1, 0] - rows[0, 0])
    reps = int(np.ceil(seconds / period)) + 1
    big = np.vstack([np.c_[rows[:, 0] - rows[0, 0] + k * period, rows[:, 1:]] for k in range(reps)])
    with open(path, "w", newline="") as fh:
        fh.write("t,fx,fy,fz,p,q,r\n")
        np.savetxt(fh, big, delimiter=",", fmt="%.9g")


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=3600.0)
    p.add_argument("--every", type=float, default=10.0)
    p.add_argument("--out", default="memory_hour")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    flight = out / "flight.csv"
    tiled_flight(flight, args.seconds + 60)
    log = out / "live.csv"
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.5)
    port = rx.getsockname()[1]
    received = [0]
    hs: list[float] = []
    stop = threading.Event()

    def receive():
        while not stop.is_set():
            try:
                data = rx.recv(4096)
            except TimeoutError:
                continue
            row = json.loads(data)
            received[0] += 1
            hs.append(row["h"])

    threading.Thread(target=receive, daemon=True).start()
    live = subprocess.Popen([sys.executable, "-m", "motionbase", "live", "--source", f"replay:{flight}",
                             "--output", f"udp:127.0.0.1:{port}", "--rate", "500", "--log", str(log),
                             "--duration", f"{args.seconds + 120:g}"], stderr=subprocess.DEVNULL)
    t0 = time.time()
    with open(out / "rss.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "loop_rss_mb", "writer_rss_mb", "commands"])
        while time.time() - t0 < args.seconds and live.poll() is None:
            kids = children(live.pid)
            w.writerow([f"{time.time() - t0:.1f}", f"{rss_mb(live.pid):.2f}",
                        f"{sum(rss_mb(k) for k in kids):.2f}", received[0]])
            fh.flush()
            time.sleep(args.every)
    kids = children(live.pid)
    os.kill(live.pid, signal.SIGKILL)
    live.wait()
    sent = received[0]
    time.sleep(1.0)
    stop.set()
    t1 = time.time()
    while time.time() - t1 < 60 and any(Path(f"/proc/{k}").exists() for k in kids):
        time.sleep(0.5)   # the writer drains the pipe, then sees its end
    lines = log.read_text().splitlines()
    rows = len(lines) - 1
    r = np.loadtxt(out / "rss.csv", delimiter=",", skiprows=1, ndmin=2)
    after = r[r[:, 0] >= 60]
    k = lines[0].split(",").index("h")
    same = all(float(line.split(",")[k]) == h for line, h in zip(lines[1:], hs, strict=False))
    print(f"run {r[-1, 0]:.0f} s, {sent} commands received, {rows} rows in the log ({sent - rows} "
          f"missing = {(sent - rows) / 500:.2f} s at 500 Hz), rows equal to the commands: {same}")
    print(f"loop RSS after the first minute: {after[:, 1].min():.1f} to {after[:, 1].max():.1f} MB "
          f"(range {np.ptp(after[:, 1]):.1f} MB); writer {after[:, 2].min():.1f} to "
          f"{after[:, 2].max():.1f} MB")
    ok = np.ptp(after[:, 1]) < 20 and np.ptp(after[:, 2]) < 20 and 0 <= sent - rows <= 500 and same
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
