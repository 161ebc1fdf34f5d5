"""A flood of garbage on the telemetry and the control port of a running ``motionbase live`` at 500 Hz:
do the commands keep their rate, does the state hold?

A flight goes in over udp-json at 60 Hz; once the machine is running, two other processes send garbage
datagrams to the telemetry port and to the control port as fast as they can for ``--seconds``. The
commands are received here: the largest gap between two of them during the flood, and the states.

Run: python scripts/flood.py [--seconds 10] [--rate 25000] [--nice 0] [--realtime auto|off] [--params FILE]
"""

from __future__ import annotations

import argparse
import json
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

FLOOD = """
import os, socket, sys, time
port, seconds, rate = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
junk = [os.urandom(n) for n in (8, 64, 200, 500)]
n, t0 = 0, time.perf_counter()
while time.perf_counter() - t0 < seconds:
    for j in junk:
        try:
            s.sendto(j, ("127.0.0.1", port))
            n += 1
        except OSError:
            pass
    if rate > 0:   # paced: sleep whenever ahead of the rate (0: as fast as it can)
        ahead = n / rate - (time.perf_counter() - t0)
        if ahead > 0.002:
            time.sleep(ahead)
print(n / (time.perf_counter() - t0))
"""


SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)   # Linux's value; Python names it from 3.13 on


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--nice", type=int, default=0,
                   help="the flooders' niceness (19: as if the flood came from another computer, the loop's "
                        "cores left to it)")
    p.add_argument("--rate", type=float, default=25_000.0,
                   help="datagrams a second on each port (0: as fast as the flooders can)")
    p.add_argument("--realtime", default="auto", choices=("auto", "on", "off"),
                   help="the loop's --realtime (default auto: a real-time priority when permitted)")
    p.add_argument("--params", default=str(Path(__file__).resolve().parents[1] / "examples" / "limits.toml"))
    args = p.parse_args()
    src, ctl, out = free_port(), free_port(), free_port()
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", out))
    rx.settimeout(0.5)
    rx.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    rows: list[tuple[float, str]] = []
    stop = threading.Event()
    offset = time.time() - time.perf_counter()

    def receive():
        # each command's time is the kernel's stamp of its arrival (SO_TIMESTAMPNS), not when this thread,
        # on the same busy cores, got round to reading it: the gaps are the loop's, not the receiver's
        while not stop.is_set():
            try:
                data, anc, _, _ = rx.recvmsg(4096, 64)
            except TimeoutError:
                continue
            stamp = next((struct.unpack("qq", d[:16]) for lv, ty, d in anc
                          if lv == socket.SOL_SOCKET and ty == SO_TIMESTAMPNS), None)
            t = stamp[0] + 1e-9 * stamp[1] - offset if stamp else time.perf_counter()
            rows.append((t, json.loads(data)["state"]))

    threading.Thread(target=receive, daemon=True).start()
    key = Path(tempfile.mkdtemp()) / "key"
    key.write_text("0123456789abcdef0123456789abcdef\n")
    key.chmod(0o600)
    live = subprocess.Popen([sys.executable, "-m", "motionbase", "live", "--source", f"udp-json:{src}",
                             "--control", f"127.0.0.1:{ctl}", "--control-key", str(key), "--output",
                             f"udp:127.0.0.1:{out}", "--params", args.params, "--rate", "500", "--engage",
                             "1", "--duration", f"{args.seconds + 12:g}",
                             "--realtime", args.realtime], stderr=subprocess.PIPE, text=True)

    def flight():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        k, t0 = 0, time.perf_counter()
        while not stop.is_set():
            t = k / 60
            s.sendto(json.dumps({"t": t, "fx": 1.0 * np.sin(0.5 * t), "fy": 0, "fz": -9.81, "p": 0,
                                 "q": 0.05 * np.sin(t), "r": 0}).encode(), ("127.0.0.1", src))
            k += 1
            time.sleep(max(0.0, t0 + k / 60 - time.perf_counter()))

    threading.Thread(target=flight, daemon=True).start()
    t0 = time.perf_counter()
    while not any(s == "running" for _, s in rows[-10:]) and time.perf_counter() - t0 < 60:
        time.sleep(0.05)
    time.sleep(1.0)
    floods = [subprocess.Popen(["nice", "-n", str(args.nice), sys.executable, "-c", FLOOD, str(port),
                                f"{args.seconds:g}", f"{args.rate:g}"], stdout=subprocess.PIPE, text=True)
              for port in (src, ctl)]
    f0 = time.perf_counter()
    rates = [float(f.communicate()[0]) for f in floods]
    f1 = time.perf_counter()
    _, err = live.communicate(timeout=120)
    stop.set()
    during = [(t, s) for t, s in rows if f0 <= t <= f1]
    gaps = np.diff([t for t, _ in during])
    states = sorted({s for _, s in during})
    print(f"flood: {rates[0]:,.0f} datagrams/s on the telemetry port, {rates[1]:,.0f} on the control port, "
          f"{f1 - f0:.1f} s")
    print(f"commands during the flood: {len(during)} ({len(during) / (f1 - f0):.0f}/s), largest gap "
          f"{1e3 * gaps.max():.2f} ms, p99 {1e3 * np.percentile(gaps, 99):.2f} ms; states {states}")
    print("\n".join(line for line in err.splitlines() if "packets received" in line or "control:" in line
                    or "ticks at" in line or "scheduling" in line))
    return 0 if states == ["running"] and gaps.max() <= 0.010 else 1


if __name__ == "__main__":
    sys.exit(main())
