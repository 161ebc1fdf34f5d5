"""The fixed-rate loop: sources -> driver -> sinks, on the monotonic clock, with its statistics.

Each tick: poll every source and the control port (non-blocking), :meth:`Driver.tick`, send
the command to every sink, record the tick in a preallocated log. The next tick is due one
period after the last one was *due* (no drift). The loop sleeps until ``spin`` s before it
(default: never, it spins the whole period) and spins the rest, so the interval between
outputs stays within tens of microseconds. Spinning keeps the core awake: after a longer
sleep the first microseconds of work run on cold caches at a low clock (measured: loop work
p99 185 us after 1.6 ms of sleep, 61 us spinning); spinning all the time is what a motion
computer with a core of its own does. The garbage collector is frozen and disabled for the
run (what exists before the loop is never scanned again; the loop's own objects are freed by
reference counting).

Statistics (:class:`LoopStats`): output-interval jitter (the interval between two commands
minus the period), packet-to-command latency (a packet's arrival stamp to the first command
sent after it), the work per tick (poll + tick + send), overruns.

A tick that starts more than half a period after its due time is an *overrun*: it is counted,
it runs at once and the schedule restarts from it, so two commands are never less than half a
period apart (the guard moves the machine one period per tick: bunched commands would ask for
a tick's motion in no time). The commands' time ``t`` is the tick's, ``seq / rate``: after an
overrun the stream runs that much behind the wall clock.
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass

import numpy as np

from .driver import Driver

__all__ = ["LiveLoop", "LoopStats", "log_columns"]

_SPIN = math.inf
_CHUNK = 65536


def log_columns(driver: Driver) -> tuple[str, ...]:
    m = driver.machine
    return (("t", "state", "fx", "fy", "fz", "p", "q", "r") + m.dof_names
            + tuple(f"d{d}" for d in m.dof_names) + tuple(f"dd{d}" for d in m.dof_names)
            + tuple(f"q{i}" for i in m.leg_names) + tuple(f"dq{i}" for i in m.leg_names)
            + tuple(f"f{i}" for i in m.leg_names) + ("age", "guard"))


@dataclass
class LoopStats:
    ticks: int
    overruns: int
    jitter: np.ndarray      # s, |interval - period| per tick after the first
    latency: np.ndarray     # s, per packet taken
    work: np.ndarray        # s, per tick
    duration: float

    @staticmethod
    def _pct(a: np.ndarray) -> tuple[float, float, float]:
        if a.size == 0:
            return (math.nan,) * 3
        return float(np.percentile(a, 50)), float(np.percentile(a, 99)), float(a.max())

    def as_dict(self) -> dict:
        j, lat, w = self._pct(self.jitter), self._pct(self.latency), self._pct(self.work)
        return {"ticks": self.ticks, "overruns": self.overruns, "duration_s": self.duration,
                "jitter_ms": dict(zip(("p50", "p99", "max"), (1e3 * v for v in j), strict=True)),
                "latency_ms": dict(zip(("p50", "p99", "max"), (1e3 * v for v in lat), strict=True)),
                "work_us": dict(zip(("p50", "p99", "max"), (1e6 * v for v in w), strict=True))}


class LiveLoop:
    """Run ``driver`` at its rate with ``sources`` (each with ``poll(now, driver)``), an optional
    control port, and ``sinks`` (each with ``send(seq, t, state, command)``)."""

    def __init__(self, driver: Driver, sources: list, sinks: list, control=None,
                 duration: float | None = None, spin: float = _SPIN,
                 clock=time.perf_counter, sleep=time.sleep) -> None:
        self.driver = driver
        self.sources = sources
        self.sinks = sinks
        self.control = control
        self.duration = duration
        self.clock, self.sleep = clock, sleep
        self.spin = float(spin)
        self.interrupts = 0
        self.columns = log_columns(driver)
        self._log = [np.empty((_CHUNK, len(self.columns)))]
        self._rows = 0
        self.stats: LoopStats | None = None
        self.t_start = 0.0
        gc.collect()  # here, not at the first tick: a full collection takes a few hundred ms
        gc.freeze()

    def interrupt(self) -> None:
        """SIGINT/SIGTERM: the first parks the machine and then ends the run."""
        self.interrupts += 1
        self.driver.request("stop")

    def log(self) -> np.ndarray:
        """The per-tick log (ticks, columns of :func:`log_columns`)."""
        return np.concatenate(self._log)[:self._rows]

    def _record(self, t: float, cmd: np.ndarray) -> None:
        d = self.driver
        k = self._rows % _CHUNK
        if self._rows and k == 0:
            self._log.append(np.empty((_CHUNK, len(self.columns))))
        row = self._log[-1][k]
        n, m = d.machine.n_dof, d.machine.n_legs
        row[0], row[1] = t, d.state
        row[2:8] = d.inputs
        row[8:8 + 3 * n + 3 * m] = cmd
        row[-2] = d.age if d.age < 1e9 else np.nan
        row[-1] = d.guard.last_code
        self._rows += 1

    def run(self) -> LoopStats:
        d = self.driver
        clock, period = self.clock, d.dt
        n_est = int((self.duration or 3600.0) * d.rate) + 16
        gaps = np.empty(min(n_est, 50_000_000))
        works = np.empty_like(gaps)
        lat = np.empty(min(n_est, 10_000_000))
        n_lat = 0
        overruns = 0
        seq = 0
        gc.freeze()
        was_enabled = gc.isenabled()
        gc.disable()
        try:
            t0 = self.t_start = clock()
            due = t0
            last_sent = math.nan
            seen_packet = -math.inf
            while True:
                now = clock()
                if now - due > 0.5 * period:  # late: this tick now, the next a whole period on
                    overruns += 1
                    due = now
                for s in self.sources:
                    s.poll(now, d)
                if self.control is not None:
                    self.control.poll(now, d)
                cmd = d.tick(now)
                t = seq * period  # the tick's time: the guard moves the machine one period per tick
                for s in self.sinks:
                    s.send(seq, t, d.state, cmd)
                sent = clock()
                if d.last_packet > seen_packet:
                    seen_packet = d.last_packet
                    if n_lat < lat.size:
                        lat[n_lat] = sent - d.last_packet
                        n_lat += 1
                if seq < gaps.size:
                    gaps[seq] = sent - last_sent
                    works[seq] = sent - now
                last_sent = sent
                self._record(t, cmd)
                seq += 1
                if d.finished or self.interrupts > 1:
                    break
                if self.duration is not None and t >= self.duration and d.state == 0:
                    break
                if self.duration is not None and t >= self.duration and not d.stop_requested:
                    d.request("stop")
                due += period
                wait = due - clock() - self.spin
                if wait > 0:
                    self.sleep(wait)
                while clock() < due:
                    pass
        finally:
            if was_enabled:
                gc.enable()
            gc.unfreeze()
        m = min(seq, gaps.size)
        jit = np.abs(gaps[1:m] - period)
        self.stats = LoopStats(seq, overruns, jit, lat[:n_lat].copy(), works[:m].copy(), clock() - t0)
        return self.stats

    def summary(self) -> list[str]:
        """The lines printed at exit."""
        d, st = self.driver, self.stats
        s = st.as_dict()
        j, lat, w = s["jitter_ms"], s["latency_ms"], s["work_us"]
        lines = [
            f"{st.ticks} ticks at {d.rate:g} Hz in {st.duration:.1f} s, {st.overruns} overruns; "
            f"output-interval jitter p50 {j['p50']:.3f} / p99 {j['p99']:.3f} / max {j['max']:.3f} ms; "
            f"work per tick p50 {w['p50']:.0f} / p99 {w['p99']:.0f} / max {w['max']:.0f} us",
            f"packet-to-command latency p50 {lat['p50']:.3f} / p99 {lat['p99']:.3f} / "
            f"max {lat['max']:.3f} ms",
        ]
        dropped = sum(d.drops.values())
        why = ", ".join(f"{k} {v}" for k, v in sorted(d.drops.items(), key=lambda kv: -kv[1]))
        lines.append(f"{d.accepted + dropped} packets received, {d.accepted} taken, {dropped} dropped"
                     + (f" ({why})" if why else ""))
        strangers = {}
        for s_ in self.sources:
            for addr, k in getattr(s_, "strangers", {}).items():
                strangers[addr] = strangers.get(addr, 0) + k
        if strangers:
            lines.append("senders not allowed: "
                         + ", ".join(f"{a} ({k} packets)" for a, k in strangers.items()))
        if self.control is not None and (self.control.refused or self.control.accepted):
            ref = ", ".join(f"{k} {v}" for k, v in self.control.refused.items())
            lines.append(f"control: {len(self.control.accepted)} commands accepted, "
                         f"{sum(self.control.refused.values())} refused" + (f" ({ref})" if ref else ""))
        g = d.guard
        acted = ", ".join(f"{name} {int(k)}" for name, k in zip(("passed", "tracked", "limited", "braked",
                                                                 "override"), g.counts, strict=True) if k)
        lines.append(f"guard: {acted}")
        shares = self.limit_shares()
        if shares:
            lines.append("largest share of each limit used while running: " + ", ".join(
                f"{k} {v:.0%}" for k, v in shares.items()))
        lines += [f"ALARM at {t - self.t_start:.2f} s: {msg}" for t, msg in d.alarms]
        lines.append("states: parked (0.00 s) -> " + " -> ".join(
            f"{name} ({t - self.t_start:.2f} s)" for t, name in d.transitions[:12])
            + (" ..." if len(d.transitions) > 12 else ""))
        return lines

    def limit_shares(self) -> dict[str, float]:
        """The largest share of each given motion limit used over the run (1 = at the limit)."""
        d = self.driver
        p = d.machine.params
        L = self.log()
        n, m = d.machine.n_dof, d.machine.n_legs
        L = L[(L[:, 1] == 2) | (L[:, 1] == 3)]  # running and fading: what the cueing used
        if L.shape[0] == 0:
            return {}
        o = 8 + 3 * n
        q, dq, f = L[:, o:o + m], L[:, o + m:o + 2 * m], L[:, o + 2 * m:o + 3 * m]
        out = {}
        names = d.machine.dof_names
        j = names.index("heave") if "heave" in names else names.index("h")
        lo, hi = p.heave_range
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        out["heave_range"] = float(np.max(np.abs(L[:, 8 + j] - mid)) / half) if L.size else 0.0
        p = getattr(p, "shared", p)   # a Stewart platform's leg limits
        if p.length_range is not None:
            a, b = p.length_range
            out["length_range"] = float(np.max(np.abs(q - 0.5 * (a + b))) / (0.5 * (b - a)))
        if p.speed_max is not None:
            out["speed_max"] = float(np.max(np.abs(dq)) / p.speed_max)
        if p.force_range is not None:
            a, b = p.force_range
            out["force_range"] = float(max(np.max(f) / b if b > 0 else 0.0, np.min(f) / a if a < 0 else 0.0))
        return out


