"""A drive (or any cueing input with an attitude) written as the datagrams of a driving game's
protocol, as that game would send them: for the end-to-end tests of every driving source and for a
demonstration without a game (``motionbase drive --send``).

:func:`packets` yields ``(t, datagram)`` at the game's own rate (60 Hz by default), each protocol's
encoder the inverse of its decoder (:mod:`.forza`, :mod:`.f1`, :mod:`.pcars2`, :mod:`.beamng`,
:mod:`.outsim`). A pause ``(t0, t1)`` is sent the way each game shows it: Forza ``IsRaceOn = 0``,
Project CARS 2 a game-state packet "paused" (then telemetry as usual, which the source drops), F1
and OutSim the last packet again with its clock stopped, BeamNG nothing at all.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from . import beamng, f1, forza, outsim, pcars2

__all__ = ["packets", "send"]


def packets(t: np.ndarray, f: np.ndarray, omega: np.ndarray, attitude: np.ndarray, kind: str,
            rate: float = 60.0, pause: tuple[float, float] | None = None,
            f1_motion_ex: bool = True) -> Iterator[tuple[float, bytes]]:
    """``(time, datagram)`` of protocol ``kind`` for the samples ``t, f, omega, attitude``
    (interpolated linearly to ``rate`` Hz); ``pause`` from ``t0`` to ``t1`` (module docstring)."""
    if kind not in ("forza", "f1", "pcars2", "beamng", "outsim"):
        raise ValueError(f"protocol {kind!r}: expected forza, f1, pcars2, beamng or outsim")
    times = np.arange(t[0], t[-1], 1.0 / rate)
    cols = [np.interp(times, t, a[:, j]) for a in (f, omega) for j in range(3)]
    att = [np.interp(times, t, np.unwrap(attitude[:, j])) for j in range(3)]
    frozen = None
    was_paused = False
    for k, tk in enumerate(times):
        fk = (cols[0][k], cols[1][k], cols[2][k])
        wk = (cols[3][k], cols[4][k], cols[5][k])
        ak = (att[0][k], att[1][k], math.remainder(att[2][k], 2 * math.pi))
        paused = pause is not None and pause[0] <= tk < pause[1]
        frame = k + 1
        if kind == "forza":
            yield tk, forza.encode(tk, fk, wk, ak, size=331, race_on=not paused)
        elif kind == "pcars2":
            if paused != was_paused:   # the game says so when its state changes
                yield tk, pcars2.encode_game_state(3 if paused else pcars2.PLAYING, frame)
            yield tk, pcars2.encode(fk, wk, ak, frame)
        elif kind == "beamng":
            if not paused:
                yield tk, beamng.encode(fk, wk, ak)
        elif kind == "outsim":
            if paused:
                frozen = frozen or outsim.encode(pause[0], fk, wk, ak)
                yield tk, frozen
            else:
                yield tk, outsim.encode(tk, fk, wk, ak)
        else:   # f1
            ts = min(tk, pause[0]) if paused else tk
            if f1_motion_ex:
                yield tk, f1.encode_motion_ex(ts, wk, frame, attitude=ak)
            yield tk, f1.encode(ts, fk, ak, frame)
        was_paused = paused


def send(stream: Iterator[tuple[float, bytes]], host: str, port: int, speed: float = 1.0,
         stop=None) -> int:
    """Send ``stream`` (of :func:`packets`) over UDP to ``host:port`` paced at wall-clock time
    times ``speed``; ``stop`` an optional :class:`threading.Event`. Returns the datagrams sent."""
    import socket
    import time

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    n = 0
    start = t0 = None
    try:
        for tk, data in stream:
            if stop is not None and stop.is_set():
                break
            if start is None:
                start, t0 = time.perf_counter(), tk
            wait = start + (tk - t0) / speed - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            sock.sendto(data, (host, port))
            n += 1
    finally:
        sock.close()
    return n
