"""The fixed-rate loop: sources -> driver -> sinks, on the monotonic clock, with its statistics.

Each tick: poll every source and the control port (non-blocking, at most ``budget`` datagrams each,
by default :data:`BUDGET_PER_S` a second spread over the ticks: the rest waits for the next tick, so a
flood cannot stall the commands; what the socket cannot hold the kernel drops), :meth:`Driver.tick`, send
the command to every sink, record the tick in the streamed log (:mod:`motionbase.live.log`). The
next tick is due one period after the last one was *due* (no drift). The loop sleeps until ``spin``
s before it (default: never, it spins the whole period) and spins the rest, so the interval between
outputs stays within tens of microseconds. Spinning keeps the core awake: after a longer sleep the
first microseconds of work run on cold caches at a low clock (measured: loop work p99 185 us after
1.6 ms of sleep, 61 us spinning); spinning all the time is what a motion computer with a core of its
own does. The garbage collector is frozen and disabled for the run (what exists before the loop is
never scanned again; the loop's own objects are freed by reference counting).

**Nothing but the operator stops the loop.** An exception in a source, the control port or a sink
removes that piece and an exception in the driver's tick is caught: each is a *fault* (``faults``:
time, where, what), and the first one parks the machine (an operator's ``stop``: nothing re-engages
it), after which the run ends and the command line exits with status 1 naming it. When the tick
itself fails again while parking, the loop stops sending (a machine's own watchdog takes over:
the Moog 6DOF2000E's does) and ends at once.

Statistics (:class:`LoopStats`): output-interval jitter (the interval between two commands minus the
period), packet-to-command latency (a packet's arrival stamp to the first command sent after it),
the work per tick (poll + tick + send), overruns; every statistic over a bounded window (the last
``window`` ticks), so an hour's run keeps its memory.

A tick that starts more than half a period after its due time is an *overrun*: it is counted, it
runs at once and the schedule restarts from it, so two commands are never less than half a period
apart (the guard moves the machine one period per tick: bunched commands would ask for a tick's
motion in no time). The commands' time ``t`` is the tick's, ``seq / rate``: after an overrun the
stream runs that much behind the wall clock.
"""

from __future__ import annotations

import gc
import math
import time
import traceback
from dataclasses import dataclass

import numpy as np

from .driver import Driver
from .log import LogWriter, log_columns

__all__ = ["LiveLoop", "LoopStats", "log_columns", "BUDGET_PER_S", "budget_per_tick"]

_SPIN = math.inf
#: datagrams a second a source (or the control port) may hand over: 32 a tick at 500 Hz, far above any
#: simulator's 50-1,000 packets a second. Refusing a garbage datagram costs 15-18 us on this project's
#: 2-core test host (5-6 us of it the receive itself), so a tick's worst is about 0.5 ms a socket at
#: 500 Hz; a flood beyond it waits in the socket, and what the socket cannot hold the kernel drops
BUDGET_PER_S = 16_000


def budget_per_tick(rate: float) -> int:
    """The datagrams a source may hand over in one tick at ``rate`` Hz: :data:`BUDGET_PER_S` spread over
    the ticks, at least 8."""
    return max(8, int(round(BUDGET_PER_S / float(rate))))

_WINDOW = 1 << 20   # ticks of jitter and work kept (35 min at 500 Hz), packets of latency


@dataclass
class LoopStats:
    ticks: int
    overruns: int
    jitter: np.ndarray      # s, |interval - period| per tick after the first (the last window)
    latency: np.ndarray     # s, per packet taken (the last window)
    work: np.ndarray        # s, per tick (the last window)
    duration: float
    max_gap: float = math.nan   # s, the longest interval between two commands over the whole run

    @staticmethod
    def _pct(a: np.ndarray) -> tuple[float, float, float]:
        if a.size == 0:
            return (math.nan,) * 3
        return float(np.percentile(a, 50)), float(np.percentile(a, 99)), float(a.max())

    def as_dict(self) -> dict:
        j, lat, w = self._pct(self.jitter), self._pct(self.latency), self._pct(self.work)
        return {"ticks": self.ticks, "overruns": self.overruns, "duration_s": self.duration,
                "max_gap_ms": 1e3 * self.max_gap,
                "jitter_ms": dict(zip(("p50", "p99", "max"), (1e3 * v for v in j), strict=True)),
                "latency_ms": dict(zip(("p50", "p99", "max"), (1e3 * v for v in lat), strict=True)),
                "work_us": dict(zip(("p50", "p99", "max"), (1e6 * v for v in w), strict=True))}


def _name(obj) -> str:
    describe = getattr(obj, "describe", None)
    try:
        return describe() if describe else type(obj).__name__
    except Exception:  # noqa: BLE001 - a name for a message, whatever the piece
        return type(obj).__name__


class LiveLoop:
    """Run ``driver`` at its rate with ``sources`` (each with ``poll(now, driver, budget)``), an
    optional control port, and ``sinks`` (each with ``send(seq, t, state, command)``); the per-tick
    log streamed to ``log`` (a ``.csv`` or ``.parquet`` path; ``None``: not written)."""

    def __init__(self, driver: Driver, sources: list, sinks: list, control=None,
                 duration: float | None = None, spin: float = _SPIN,
                 clock=time.perf_counter, sleep=time.sleep, log=None, budget: int | None = None,
                 window: int = _WINDOW, status=None) -> None:
        self.driver = driver
        self.status = status   # a motionbase.live.status.Status, told every tick
        self.longest_braked, self._braked = 0, 0   # ticks
        self.sources = list(sources)
        self.sinks = list(sinks)
        self.control = control
        self.duration = duration
        self.clock, self.sleep = clock, sleep
        self.spin = float(spin)
        self.budget = budget_per_tick(driver.rate) if budget is None else int(budget)
        self.window = int(window)
        self.interrupts = 0
        self.faults: list[tuple[float, str, str]] = []
        self._faulted: list = []
        self.removed: list = []   # pieces taken out after a fault (closed by their owner)
        self.columns = log_columns(driver.machine)
        self.logger = LogWriter(driver.machine, log, chunk=max(1, int(round(driver.rate))), dt=driver.dt)
        self.stats: LoopStats | None = None
        self.t_start = 0.0
        self.stopped_sending = False
        gc.collect()  # here, not at the first tick: a full collection takes a few hundred ms
        gc.freeze()

    def interrupt(self) -> None:
        """SIGINT, SIGTERM, SIGHUP, SIGTSTP: the first parks the machine and then ends the run (final:
        nothing re-engages it); a second ends it at once."""
        self.interrupts += 1
        self.driver.request("stop")

    def fault(self, now: float, where: str, exc: BaseException) -> None:
        """A piece failed (module docstring): recorded, and the machine parks."""
        what = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        self.faults.append((now, where, what))
        self.driver.request("stop")

    def _record(self, t: float, cmd: np.ndarray) -> None:
        d = self.driver
        row = self.logger.row()
        n, m = d.machine.n_dof, d.machine.n_legs
        row[0], row[1] = t, d.state
        row[2:8] = d.inputs
        row[8:8 + 3 * n + 3 * m] = cmd
        row[-2] = d.age if d.age < 1e9 else np.nan
        row[-1] = d.guard.last_code
        self.logger.commit()

    def run(self) -> LoopStats:
        d = self.driver
        clock, period = self.clock, d.dt
        W = self.window
        gaps = np.empty(W)
        works = np.empty(W)
        lat = np.empty(W)
        n_lat = 0
        overruns = 0
        seq = 0
        max_gap = 0.0
        tick_faults = 0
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
                    try:
                        s.poll(now, d, self.budget)
                    except Exception as exc:  # noqa: BLE001 - a source must never stop the loop
                        self.sources.remove(s)
                        self.removed.append(s)
                        self.fault(now, f"source {_name(s)}", exc)
                        break
                if self.control is not None:
                    try:
                        self.control.poll(now, d, self.budget)
                    except Exception as exc:  # noqa: BLE001
                        self.removed.append(self.control)
                        self.control = None
                        self.fault(now, "control port", exc)
                for s in self.sinks:   # a sink with a state machine of its own gates the driver
                    if hasattr(s, "update"):
                        try:
                            s.update(d)
                        except Exception as exc:  # noqa: BLE001
                            self.fault(now, f"sink {_name(s)}", exc)
                        if getattr(s, "fault", None) and s not in self._faulted:
                            self._faulted.append(s)
                            self.fault(now, f"sink {_name(s)}", RuntimeError(s.fault))
                try:
                    cmd = d.tick(now)
                except Exception as exc:  # noqa: BLE001 - park on what is left, or stop sending
                    tick_faults += 1
                    self.fault(now, f"the driver's tick ({d.state_name})", exc)
                    if tick_faults > 1:
                        self.stopped_sending = True
                        break
                    cmd = d.command
                t = seq * period  # the tick's time: the guard moves the machine one period per tick
                for s in self.sinks:
                    try:
                        s.send(seq, t, d.state, cmd)
                    except Exception as exc:  # noqa: BLE001 - a sink must never stop the loop
                        self.sinks.remove(s)
                        self.removed.append(s)
                        self.fault(now, f"sink {_name(s)}", exc)
                        break
                sent = clock()
                if d.last_packet > seen_packet:
                    seen_packet = d.last_packet
                    lat[n_lat % W] = sent - d.last_packet
                    n_lat += 1
                gap = sent - last_sent
                if gap > max_gap:
                    max_gap = gap
                gaps[seq % W] = gap
                works[seq % W] = sent - now
                last_sent = sent
                self._record(t, cmd)
                if d.guard.last_code == 3:   # braked: the longest stretch for the summary
                    self._braked += 1
                    if self._braked > self.longest_braked:
                        self.longest_braked = self._braked
                else:
                    self._braked = 0
                if self.status is not None:
                    try:
                        self.status.tick(now, cmd)
                    except Exception as exc:  # noqa: BLE001 - a status line must never stop the loop
                        self.status = None
                        self.fault(now, "the status line", exc)
                seq += 1
                if self.interrupts > 1:
                    break
                # a sink with a machine of its own (Moog) keeps its frames going until that machine is at
                # rest: between the loop's end and the sink's close nothing else feeds its watchdog
                if (d.finished or (self.duration is not None and t >= self.duration and d.state == 0)) \
                        and all(getattr(s, "at_rest", True) for s in self.sinks):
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
            self.logger.close(wait=self.interrupts <= 1)
        m = min(seq, W)
        order = np.arange(max(0, seq - m), seq) % W
        g = gaps[order]
        jit = np.abs(g[1:] - period) if seq <= W else np.abs(g - period)
        ln = min(n_lat, W)
        self.stats = LoopStats(seq, overruns, jit, lat[np.arange(max(0, n_lat - ln), n_lat) % W].copy(),
                               works[order].copy(), clock() - t0, max_gap)
        return self.stats

    def summary(self) -> list[str]:
        """The lines printed at exit."""
        d, st = self.driver, self.stats
        s = st.as_dict()
        j, lat, w = s["jitter_ms"], s["latency_ms"], s["work_us"]
        lines = [
            f"{st.ticks} ticks at {d.rate:g} Hz in {st.duration:.1f} s, {st.overruns} overruns; "
            f"output-interval jitter p50 {j['p50']:.3f} / p99 {j['p99']:.3f} / max {j['max']:.3f} ms, "
            f"largest interval {s['max_gap_ms']:.2f} ms; "
            f"work per tick p50 {w['p50']:.0f} / p99 {w['p99']:.0f} / max {w['max']:.0f} us",
            f"packet-to-command latency p50 {lat['p50']:.3f} / p99 {lat['p99']:.3f} / "
            f"max {lat['max']:.3f} ms",
        ]
        dropped = sum(d.drops.values())
        why = ", ".join(f"{k} {v}" for k, v in sorted(d.drops.items(), key=lambda kv: -kv[1]))
        lines.append(f"{d.accepted + dropped} packets received, {d.accepted} taken, {dropped} dropped"
                     + (f" ({why})" if why else ""))
        strangers = {}
        for s_ in self.sources + [p for p in self.removed if hasattr(p, "strangers")]:
            for addr, k in getattr(s_, "strangers", {}).items():
                strangers[addr] = strangers.get(addr, 0) + k
        if strangers:
            lines.append("senders not allowed: "
                         + ", ".join(f"{a} ({k} packets)" for a, k in strangers.items()))
        if self.control is not None and (self.control.refused or self.control.accepted):
            ref = ", ".join(f"{k} {v}" for k, v in self.control.refused.items())
            lines.append(f"control: {len(self.control.accepted)} commands accepted, "
                         f"{sum(self.control.refused.values())} refused" + (f" ({ref})" if ref else ""))
        sinks = [(s_, getattr(s_, "dropped", None)) for s_ in self.sinks + self.removed]
        sinks = [(s_, k) for s_, k in sinks if k is not None and hasattr(s_, "send")]
        if sinks:
            lines.append("sinks: " + ", ".join(f"{_name(s_)} {k} frames dropped" for s_, k in sinks))
        for s_ in self.sinks + self.removed:
            if hasattr(s_, "responses"):
                lines.append(f"{_name(s_)}: {s_.sent} frames sent, {s_.responses} responses, machine "
                             f"{s_.state}" + (f"; FAULT: {s_.fault}" if s_.fault else ""))
        g = d.guard
        acted = ", ".join(f"{name} {int(k)}" for name, k in zip(("passed", "tracked", "limited", "braked",
                                                                 "override"), g.counts, strict=True) if k)
        n = max(1.0, float(np.sum(g.counts)))
        share = float(g.counts[2] + g.counts[3] + g.counts[4]) / n
        lines.append(f"guard: {acted} of {int(n)} ticks; longest braked {self.longest_braked * d.dt:.2f} s")
        if share > 0.01:
            lines.append(f"WARNING: the cueing asks for more than this machine can do: the guard limited or "
                         f"braked {100 * share:.1f} % of the ticks")
        sm = self.logger.smoothness()
        if sm is not None:
            lines.append("motion from the commanded poses: " + ", ".join(
                f"{name} jerk p99 {sm.jerk_p99[k]:.3g} / max {sm.jerk_max[k]:.3g}"
                for k, name in enumerate(sm.dof_names))
                + "; head specific force above 5 Hz RMS " + "/".join(f"{v:.3g}" for v in sm.head_rms_above_hz)
                + " m/s^2 (x/y/z)")
            for why in sm.rough():
                lines.append(f"WARNING: the commands are rough: {why}")
        shares = self.limit_shares()
        if shares:
            lines.append("largest share of each limit used while running: " + ", ".join(
                f"{k} {v:.0%}" for k, v in shares.items()))
        ls = self.logger.stats
        if self.logger.path is not None:
            lines.append(f"log: {self.logger.path} ({ls.error})" if self.logger.detached else
                         f"log: {ls.rows} ticks written to {self.logger.path}"
                         + (f", {ls.lost} lost" if ls.lost else "")
                         + (f" ({ls.error})" if ls.error else ""))
        lines += [f"ALARM at {t - self.t_start:.2f} s: {msg}" for t, msg in d.alarms]
        lines += [f"FAULT at {t - self.t_start:.2f} s in {where}: {what}" for t, where, what in self.faults]
        if self.stopped_sending:
            lines.append("FAULT: the driver's tick failed again while parking: the loop stopped sending")
        lines.append("states: parked (0.00 s) -> " + " -> ".join(
            f"{name} ({t - self.t_start:.2f} s)" for t, name in d.transitions[:12])
            + (" ..." if len(d.transitions) > 12 else ""))
        return lines

    def limit_shares(self) -> dict[str, float]:
        """The largest share of each given motion limit used over the run (1 = at the limit)."""
        return self.logger.shares()
