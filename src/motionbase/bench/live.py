"""The live section: the loop at 500 Hz and 1 kHz with a sender in another process."""

from __future__ import annotations

import os
import time

from ..params import Parameters

__all__ = ["section_live"]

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


def section_live(params: Parameters, say, seconds: float = 10.0) -> dict:
    """The live loop at 500 Hz and 1 kHz: a 60 Hz udp-json sender in another process, a JSON UDP
    sink, ``seconds`` per rate after a 3 s engage. Not pinned: the sender has the other core."""
    import socket
    import subprocess
    import sys

    from ..live.driver import Driver
    from ..live.loop import LiveLoop
    from ..live.sinks import Formatter, UdpSink
    from ..live.sources import UdpSource
    from ..machines import machine_for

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

