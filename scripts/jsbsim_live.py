"""Fly a JSBSim script at real time and stream FlightGear's native FDM packet (FGNetFDM v24) over UDP.

The simulator half of the *Run it live* example (docs/live.md): JSBSim's own FLIGHTGEAR output
directive does the sending; this script only paces the simulation to the wall clock.

    python scripts/jsbsim_live.py c172_takeoff_climb_turn --port 5550 [--rate 60] [--host 127.0.0.1]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import jsbsim

from motionbase.cueing.flight import _quiet_stdout, find_script


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("script",
                   help="a JSBSim script: a path, a flight shipped with motionbase or one JSBSim ships")
    p.add_argument("--port", type=int, default=5550, help="UDP port of motionbase live (default 5550)")
    p.add_argument("--host", default="127.0.0.1", help="its address (default 127.0.0.1)")
    p.add_argument("--rate", type=float, default=60.0, help="packets per second (default 60)")
    p.add_argument("--duration", type=float, help="stop after this many seconds of flight")
    args = p.parse_args()
    with tempfile.NamedTemporaryFile("w", suffix=".xml", delete=False) as fh:
        fh.write(f'<?xml version="1.0"?>\n<output type="FLIGHTGEAR" protocol="UDP" name="{args.host}" '
                 f'port="{args.port}" rate="{args.rate:g}"/>\n')
    try:
        with _quiet_stdout():
            fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
            fdm.set_debug_level(0)
            fdm.load_script(str(find_script(args.script)))
            fdm.set_output_directive(fh.name)
            fdm.run_ic()
        print(f"flying {args.script}, FGNetFDM to udp {args.host}:{args.port} at {args.rate:g} Hz; "
              "Ctrl-C stops")
        t0 = time.perf_counter()
        with _quiet_stdout():
            while fdm.run():
                t = fdm.get_sim_time()
                if args.duration is not None and t >= args.duration:
                    break
                lag = t - (time.perf_counter() - t0)
                if lag > 0:
                    time.sleep(lag)
    except KeyboardInterrupt:
        pass
    finally:
        os.unlink(fh.name)


if __name__ == "__main__":
    main()
