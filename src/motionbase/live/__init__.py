"""Drive a machine live: telemetry in, a safe command per tick out (``motionbase live``).

The chain of FlyPT Mover's kind, each piece small and replaceable:
source -> cueing -> supervisor -> guard -> sinks.

- :mod:`~motionbase.live.telemetry` - packet decoders: FGNetFDM v24, X-Plane DATA, JSON;
- :mod:`~motionbase.live.sources` - UDP ports (bound to 127.0.0.1 by default, with an allow
  list) and flights replayed at wall-clock speed;
- :mod:`~motionbase.live.driver` - the supervisor's states around the cueing and the guard,
  for a loop of the caller's own (``feed``, ``tick``);
- :mod:`~motionbase.live.sinks` - UDP and serial outputs in JSON, binary or a byte template;
- :mod:`~motionbase.live.control` - the operator's control port, keyed with HMAC-SHA256;
- :mod:`~motionbase.live.loop` - the fixed-rate loop, its log and statistics;
- the last stage is :mod:`motionbase.guard` (shared with the offline cueing): every command
  inside every pose, leg speed and leg force limit, with a margin, and always able to stop.

Example (a loop of one's own)::

    import time
    from motionbase import load_params
    from motionbase.machines import machine_for
    from motionbase.live import Driver

    driver = Driver(machine_for(load_params(None)), rate=500)
    driver.feed(float("nan"), (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), time.perf_counter())
    command = driver.tick(time.perf_counter())   # h, phi, psi, rates, accelerations, q, dq, f
"""

from ..guard import Guard
from .driver import STATES, Driver

__all__ = ["Driver", "Guard", "STATES"]
