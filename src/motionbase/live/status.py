"""The status line of a running ``motionbase live``: at least once a second, and the warnings a rig
builder needs while it runs (no telemetry, telemetry of another protocol).

:class:`Status` is called every tick by :class:`~motionbase.live.loop.LiveLoop` and costs a few
microseconds there: it keeps the largest share of the actuators' stroke used since the last line, and
once every ``every`` s it hands one line to ``say`` (:class:`~motionbase.live.messages.Messages`, which
never blocks the loop): the state, the packets a second taken and dropped with the main reason, what
the guard did since the last line, the stroke used and the largest share of the speed and force
limits (the leg's, a crank's torque). Warnings, each once until things change: no
packet taken for ``silence`` s from a telemetry source; datagrams arriving but refused for their
format that another protocol decodes (its name and the ``--source`` to give).
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ..guard import CODE_NAMES
from .driver import STATES

__all__ = ["Status"]


class Status:
    def __init__(self, say, driver, sources, every: float = 1.0, silence: float = 5.0,
                 quiet: bool = False) -> None:
        self.say, self.driver, self.sources = say, driver, list(sources)
        self.every, self.silence, self.quiet = float(every), float(silence), bool(quiet)
        m = driver.machine
        lo, hi = (float(v) for v in m.stroke)
        self._mid, self._half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        self._q0 = 3 * m.n_dof
        self._m = m.n_legs
        from ..machines import part

        self._vmax = float(m.leg_speed_max)
        # the actuators' force limits, whatever they are (a leg's force, a crank's motor torque)
        self._f = part(m.params, "cueing").leg_limits(m.params)["force_range"]
        self._speed = self._force = 0.0
        self._t0 = self._next = math.nan
        self._accepted = 0
        self._drops: Counter = Counter()
        self._guard = np.zeros(len(CODE_NAMES))
        self._stroke = 0.0
        self._stroke_leg = 0
        self._last_taken = math.nan
        self._warned_silent = False
        self._warned_protocol = False
        self.lines = 0

    def tick(self, now: float, cmd: np.ndarray) -> None:
        if math.isnan(self._t0):
            self._t0, self._next, self._last_taken = now, now + self.every, now
        q = cmd[self._q0:self._q0 + self._m]
        use = np.abs(q - self._mid)
        k = int(np.argmax(use))
        if use[k] > self._stroke:
            self._stroke, self._stroke_leg = float(use[k]), k
        m = self._m
        if math.isfinite(self._vmax):
            v = float(np.max(np.abs(cmd[self._q0 + m:self._q0 + 2 * m]))) / self._vmax
            if v > self._speed:
                self._speed = v
        if self._f is not None:
            f = cmd[self._q0 + 2 * m:self._q0 + 3 * m]
            a, b = self._f
            u = max(float(np.max(f)) / b if b > 0 else 0.0, float(np.min(f)) / a if a < 0 else 0.0)
            if u > self._force:
                self._force = u
        if now >= self._next:
            self._next += self.every * max(1.0, math.floor((now - self._next) / self.every) + 1.0)
            self._report(now)

    def _report(self, now: float) -> None:
        d = self.driver
        span = self.every
        taken = d.accepted - self._accepted
        drops = d.drops - self._drops
        self._accepted, self._drops = d.accepted, Counter(d.drops)
        counts = np.asarray(d.guard.counts, float)
        acted = counts - self._guard
        self._guard = counts.copy()
        if taken:
            self._last_taken, self._warned_silent = now, False
        telemetry = [s for s in self.sources if hasattr(s, "rejected") or hasattr(s, "datagrams")]
        if telemetry and not self._warned_silent and now - self._last_taken >= self.silence:
            self._warned_silent = True
            where = ", ".join(s.describe() for s in telemetry)
            why = f" (all dropped: {drops.most_common(1)[0][0]})" if drops else ""
            self.say(f"warning: no packet taken for {now - self._last_taken:.0f} s from {where}{why}: is the "
                     "game sending to this address and port, and not paused?")
        if not self._warned_protocol and not taken and drops:
            for s in telemetry:
                rejected = list(getattr(s, "rejected", ()))
                if len(rejected) >= 3:
                    from .sources import guess_protocol

                    kind, share = guess_protocol(rejected)
                    if kind != s.kind and share >= 0.9:
                        self._warned_protocol = True
                        port = s.address[1] if hasattr(s, "address") else "PORT"
                        self.say(f"warning: the datagrams refused by {s.kind} look like {kind}'s: "
                                 f"--source {kind}:{port}?")
        if self.quiet:
            return
        reason = f" ({drops.most_common(1)[0][0]})" if drops else ""
        packets = ("" if any(getattr(s, "kind", "") == "test" for s in self.sources) else
                   f"{taken / span:.0f} packets/s taken, {sum(drops.values()) / span:.0f}/s dropped"
                   f"{reason}; ")
        guard = ", ".join(f"{name} {int(k)}" for name, k in zip(CODE_NAMES, acted, strict=True) if k)
        share = self._stroke / self._half if self._half > 0 else math.nan
        limits = (f", speed {self._speed:.0%} of speed_max" if math.isfinite(self._vmax) else "") + \
            (f", force {self._force:.0%} of its range" if self._f is not None else "")
        self.say(f"status {now - self._t0:.0f} s: {STATES[d.state]}; {packets}guard {guard or 'idle'}; legs "
                 f"up to {share:.0%} of their half stroke from its middle (leg {self._stroke_leg + 1})"
                 + limits)
        self._stroke = self._speed = self._force = 0.0
        self.lines += 1
