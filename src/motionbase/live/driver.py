"""The motion computer's core: telemetry in, one safe command per tick out.

:class:`Driver` is what a control engineer embeds in a loop of their own: ``feed`` it each
telemetry sample as it arrives, call ``tick`` once per period, send the command it returns.
It composes what exists: the cueing (the machine's classical washout,
:func:`~motionbase.cueing.classical.washout_for`, or the optimal cueing, stepped at
the tick rate with the latest valid inputs), the supervisor's states, and the guard
(:mod:`motionbase.guard`), which every command passes last.

States (the names of the datagrams and the log):

``parked``
    at rest at the machine's park pose (level, lowest heave inside every limit with the
    guard's margin). The first valid telemetry starts ``engaging`` (unless an operator's
    ``park`` holds the machine).
``engaging``
    a quintic ramp (zero rate and acceleration at both ends) from where the machine is to the
    neutral pose over ``engage`` s; then the cueing starts settled for the latest input
    (neutral, at rest) and the state is ``running``. Ramps run in the legs' lengths (each leg
    from its length to the goal's, so each stays inside its stroke all the way: a straight line
    in pose coordinates can leave it, and was seen to hold a Stewart platform at its stroke limit
    for good), the pose by a Newton step a tick on ``q(x) = q_ramp(t)`` from the last one (``J = dq/dx`` of
    the machine's kernel), the goal itself at the end; in pose coordinates where the Jacobian is
    singular.
``running``
    the cueing's output for the latest valid inputs.
``fading``
    no valid packet for ``timeout`` s: the inputs ease to level 1 g flight over one second (a
    quintic) and the washout brings the platform back to neutral; valid telemetry again:
    ``running``. Still nothing ``park_after`` s after the last packet: ``parking``.
``parking``
    a quintic ramp from where the machine is to the park pose over ``engage`` s, then
    ``parked``. SIGINT, SIGTERM, an operator's ``park`` or ``stop`` lead here from any state.

**Held ramps.** When an engaging or parking ramp has reached its goal but the guard has not (it keeps
every limit, so a goal it cannot reach is held short of it) for ``held_after`` s (default
``max(1 s, engage)``), the driver raises an alarm once per ramp: ``alarms`` gets ``(time, message)``
naming the state, the distance left in each DOF and what the guard did last; ``on_alarm(message)`` is
called when given. The machine stays where the guard holds it, inside every limit; ``parked`` (and so a
``stop``'s finish) is only ever entered at the park pose itself.

A packet is dropped and counted by reason, and never reaches the cueing, when it is not
finite ("non-finite"), physically absurd (``|f| > 10 g``: "specific force > 10 g"; a rate
above 10 rad/s: "rate > 10 rad/s"), or carries a simulator time that is not after the last
one ("out of order") or more than ``max_time_jump`` s after it ("time jump"; the last good time stays
the reference, so one bogus time does not make every good packet after it "out of order"). After
``timeout`` s without a valid packet any time is taken (a simulator restarted, or reset its clock).

**A stop is final**: after SIGINT, SIGTERM or an operator's ``stop`` nothing re-engages the machine in
this run (an ``engage`` is refused). **A guard override** (no command kept the guard's half margin, so
it brakes at the whole acceleration box, :mod:`motionbase.guard`) raises an alarm and parks the machine
once it is at rest; an operator's ``engage`` resumes.
"""

from __future__ import annotations

import math
from collections import Counter

import numba as nb
import numpy as np

from ..cueing import CueingSettings
from ..guard import CODE_NAMES, OVERRIDE, Guard
from ..machines import Machine
from ..machines.ups import _JIT

__all__ = ["Driver", "STATES", "PARKED", "ENGAGING", "RUNNING", "FADING", "PARKING"]

STATES = ("parked", "engaging", "running", "fading", "parking")
PARKED, ENGAGING, RUNNING, FADING, PARKING = range(5)
G0 = 9.81
_FMAX = 10.0 * G0
_WMAX = 10.0


@nb.njit(**_JIT)
def _ramp_step(J, q, qt, dq1, dq2, x, out, A):
    """One Newton step of the leg-space ramp: ``x <- x - J^-1 (q - qt)`` into ``out[:n]``, and the rates
    ``J^-1 dq1``, ``J^-1 dq2`` into ``out[n:2n]``, ``out[2n:]`` (Gaussian elimination with partial
    pivoting on the scratch ``A`` (n, n + 3): no BLAS call in the loop); returns False when ``J`` is
    singular."""
    n = J.shape[0]
    for i in range(n):
        for j in range(n):
            A[i, j] = J[i, j]
        A[i, n], A[i, n + 1], A[i, n + 2] = q[i] - qt[i], dq1[i], dq2[i]
    for k in range(n):
        p, big = k, abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                p, big = i, abs(A[i, k])
        if not big > 1e-12:
            return False
        if p != k:
            for j in range(n + 3):
                A[k, j], A[p, j] = A[p, j], A[k, j]
        for i in range(k + 1, n):
            c = A[i, k] / A[k, k]
            for j in range(k, n + 3):
                A[i, j] -= c * A[k, j]
    for r in range(3):
        for i in range(n - 1, -1, -1):
            v = A[i, n + r]
            for j in range(i + 1, n):
                v -= A[i, j] * out[r * n + j]
            out[r * n + i] = v / A[i, i]
    for i in range(n):
        out[i] = x[i] - out[i]
    return True


def _quintic(z: float) -> tuple[float, float, float]:
    """``s(z) = 10 z^3 - 15 z^4 + 6 z^5`` and its first two derivatives, ``z`` clipped to [0, 1]."""
    if z <= 0.0:
        return 0.0, 0.0, 0.0
    if z >= 1.0:
        return 1.0, 0.0, 0.0
    return (z ** 3 * (10 - 15 * z + 6 * z * z), 30 * z * z * (1 - z) ** 2, 60 * z * (1 - z) * (1 - 2 * z))


class Driver:
    """Telemetry -> cueing -> supervisor -> guard, at a fixed tick ``1/rate`` (module docstring).

    ``machine`` from :func:`motionbase.machines.machine_for`; ``cueing`` settings of the classical
    washout (its perception thresholds for the MPC); ``mpc`` an
    :class:`~motionbase.cueing.mpc.MPCSettings` to run the optimal cueing instead; times in s.
    After :meth:`tick`, ``state``, ``command`` (the guard's buffer
    ``x, dx, ddx, q, dq, f``), ``inputs`` (the ``f, omega`` the cueing used, aircraft axes) and
    ``age`` (s since the last valid packet) describe the tick; ``drops`` counts dropped packets
    by reason; ``finished`` is true once a ``stop`` has parked the machine; ``alarms`` lists the held
    ramps (module docstring), each also passed to ``on_alarm``."""

    def __init__(self, machine: Machine, rate: float = 500.0, cueing: CueingSettings | None = None,
                 timeout: float = 0.5, park_after: float = 5.0, engage: float = 3.0, margin: float = 0.02,
                 max_time_jump: float = 2.0, hold: bool = False, mpc=None, held_after: float | None = None,
                 on_alarm=None, gains=None) -> None:
        for name, v in (("rate", rate), ("timeout", timeout), ("park_after", park_after), ("engage", engage)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v:g}")
        if park_after < timeout:
            raise ValueError(f"park_after ({park_after:g} s) must be at least timeout ({timeout:g} s)")
        held_after = max(1.0, float(engage)) if held_after is None else float(held_after)
        if not (math.isfinite(held_after) and held_after > 0):
            raise ValueError(f"held_after must be > 0, got {held_after:g}")
        self.held_after = held_after
        self.on_alarm = on_alarm
        # the cueing file's [gain] table (motionbase.cueing.gains): inputs before the cueing, the platform
        # motion about neutral after it and before the guard
        self._gain_in = None if gains is None or all(k == 1.0 for k in gains.inputs) else \
            np.asarray(gains.inputs, float)
        self._gain_out = (None if gains is None or not gains.platform
                          else gains.platform_vector(machine.dof_names))
        self.alarms: list[tuple[float, str]] = []
        self._ramp_done = math.nan     # tick time when the current ramp reached its goal
        self._alarmed = False
        self._overridden = False       # the guard's override alarm was raised (once per run)
        self.machine = machine
        self.rate = float(rate)
        self.dt = 1.0 / self.rate
        self.timeout, self.park_after, self.engage_s = float(timeout), float(park_after), float(engage)
        self.max_time_jump = float(max_time_jump)
        if mpc is None:   # the classical washout that cues the machine's pose coordinates
            from ..cueing.classical import washout_for

            self.cueing = washout_for(machine).streaming(machine.params, cueing)
        else:  # the optimal cueing (constant prediction: what a live simulator gives), same step()
            from ..cueing.mpc import MPCCueing

            self.cueing = MPCCueing(machine.params, mpc, dt=self.dt, cueing=cueing)
        self.guard = Guard(machine, self.dt, margin)
        # the cueing's last stage, as offline (motionbase.cueing.shaper): its motion one constant-jerk
        # segment a tick, inside the share of the [motion] boxes its washout keeps there (none: the MPC's)
        from ..cueing.shaper import MotionShaper

        self.shaper = MotionShaper(machine, self.dt, share=getattr(self.cueing, "final_share", None))
        n = machine.n_dof
        self._target = np.zeros(3 * n)
        self._level = np.array([0.0, 0.0, -machine.params.gravity])
        self._f = self._level.copy()
        self._w = np.zeros(3)
        self._f_last = self._level.copy()   # the latest valid packet
        self._w_last = np.zeros(3)
        self._f_fade = self._level.copy()   # inputs when the fade began
        self._w_fade = np.zeros(3)
        self.inputs = np.zeros(6)
        self.drops: Counter[str] = Counter()
        self.accepted = 0
        self.last_packet = -math.inf    # local time of the last valid packet
        self._t_sim = math.nan
        self.state = PARKED
        self.hold = bool(hold)
        self.stop_requested = False
        self.gate = True                # False: a sink with a state machine of its own (a Moog) is not ready
        self.wants_to_engage = False    # parked, fresh telemetry, not held: what such a sink waits for
        self.finished = False
        self._ramp_from = np.array(machine.park)
        self._ramp_to = np.array(machine.park)
        self._ramp_t0 = 0.0
        m = machine.n_legs
        self._lim0 = machine.limits(0.0)
        self._J, self._work, self._ev = np.zeros((m, n)), np.zeros(machine.work_size), np.zeros(3 * m)
        self._zero = np.zeros(n)
        self._q_from, self._q_to, self._x_ramp = np.zeros(m), np.zeros(m), np.array(machine.park, float)
        self._leg_ramp = False
        self._ramp_scratch = np.zeros((n, n + 3))
        self._fade_t0 = 0.0
        self.ticks = 0  # the tick clock (ticks * dt): ramps and fades run on it, not on the wall clock
        self.command = self.guard.out
        self.age = math.inf
        self.transitions: list[tuple[float, str]] = []
        self.guard.reset(machine.park)
        self._target[:n] = machine.park
        self.cueing.step(self._f, self._w, self.dt)  # load the compiled step now, not at the first tick
        self.cueing.reset()
        rest = np.zeros(machine.n_dof)
        self.shaper.step(np.asarray(machine.neutral, float), rest, rest)   # and the shaper's
        self.shaper.reset(machine.neutral)
        self._ramp_to[:] = machine.neutral            # and plan a ramp once (Ruckig's import: ~1 s)
        self._plan_ramp()
        self._ramp_to[:] = machine.park

    # ------------------------------------------------------------------ inputs
    @property
    def state_name(self) -> str:
        return STATES[self.state]

    def drop(self, reason: str) -> None:
        self.drops[reason] += 1

    def feed(self, t: float, f: tuple[float, float, float], omega: tuple[float, float, float],
             arrived: float) -> bool:
        """One telemetry sample (aircraft axes, SI; ``t`` the simulator's time or ``nan``) that
        arrived at local time ``arrived`` (``time.perf_counter``). Returns whether it was taken."""
        fx, fy, fz = f
        p, q, r = omega
        vals = (fx, fy, fz, p, q, r)
        if not all(math.isfinite(v) for v in vals) or (t == t and not math.isfinite(t)):
            self.drop("non-finite")
            return False
        if fx * fx + fy * fy + fz * fz > _FMAX * _FMAX:
            self.drop("specific force > 10 g")
            return False
        if max(abs(p), abs(q), abs(r)) > _WMAX:
            self.drop("rate > 10 rad/s")
            return False
        if t == t:
            last = self._t_sim
            if last == last and arrived - self.last_packet <= self.timeout:
                if t <= last:
                    self.drop("out of order")
                    return False
                if t - last > self.max_time_jump:   # dropped, and not the new reference: one bogus
                    self.drop("time jump")          # time must not blind the driver to the good ones
                    return False
            self._t_sim = t
        if self._gain_in is not None:
            k, g = self._gain_in, -self._level[2]
            fx, fy, fz = k[0] * fx, k[1] * fy, -g + k[2] * (fz + g)
            p, q, r = k[3] * p, k[4] * q, k[5] * r
        self._f_last[0], self._f_last[1], self._f_last[2] = fx, fy, fz
        self._w_last[0], self._w_last[1], self._w_last[2] = p, q, r
        self.last_packet = arrived
        self.accepted += 1
        return True

    def request(self, cmd: str) -> None:
        """An operator's ``engage``, ``park`` or ``stop`` (``stop``: park, then finish)."""
        if cmd == "stop":
            self.stop_requested = True
            self.hold = True
        elif cmd == "park":
            self.hold = True
        elif cmd == "engage":   # a stop is final for the run: nothing re-engages it
            if not self.stop_requested:
                self.hold = False
        else:
            raise ValueError(f"unknown command {cmd!r}: expected engage, park or stop")

    # ------------------------------------------------------------------ the tick
    def _enter(self, state: int, now: float) -> None:
        self.state = state
        self.transitions.append((now, STATES[state]))
        tick = self.ticks * self.dt
        n = self.machine.n_dof
        if state in (ENGAGING, PARKING):
            self._ramp_from[:] = self.guard.x
            self._ramp_to[:] = self.machine.neutral if state == ENGAGING else self.machine.park
            self._ramp_t0 = tick
            self._ramp_done, self._alarmed = math.nan, False
            self._x_ramp[:] = self.guard.x
            self._leg_ramp = self.machine.n_legs == n
            if self._leg_ramp:
                self._q_from[:] = self._legs(self._ramp_from)
                self._q_to[:] = self._legs(self._ramp_to)
            self._plan_ramp()
            self.guard.unsync()
        elif state == RUNNING:
            self.cueing.reset(self._f_last, self._w_last)
            self.shaper.reset(self.guard.x, self.guard.dx, self.guard.ddx)
            self.guard.unsync()
        elif state == FADING:
            self._f_fade[:] = self._f_last
            self._w_fade[:] = self._w_last
            self._fade_t0 = tick
        elif state == PARKED:
            self._target[:n] = self.machine.park
            self._target[n:] = 0.0

    def _legs(self, x: np.ndarray) -> np.ndarray:
        """Leg lengths at ``x`` (a view); ``self._J`` = ``dq/dx`` there."""
        m = self.machine
        m.evaluate(m.theta, self._lim0, x, self._zero, self._zero, self._J, self._work, self._ev)
        return self._ev[:m.n_legs]

    def _plan_ramp(self) -> None:
        """The ramp's time scaling ``s(t)`` (:func:`motionbase.motion.ramp_profile`, Ruckig): at least
        ``engage`` s, its legs at most 90 % of their speed limit, its pose's acceleration within the
        guard's braking share of the ``[motion]`` box and its jerk within 80 % of ``jerk_max`` along
        the chord (so the ramp brakes to its goal as the guard's stopping pose assumes; the path bends
        a little in leg space: the guard keeps the rest)."""
        from ..motion import ramp_profile

        m = self.machine
        dxa = np.abs(self._ramp_to - self._ramp_from)
        dqa = np.abs(self._q_to - self._q_from) if self._leg_ramp else np.zeros(1)
        vlim = m.leg_speed_max
        big = 1e9
        vs = (0.9 * vlim * (1 - self.guard.margin) / dqa.max() if dqa.max() > 0 and math.isfinite(vlim)
              else big)
        with np.errstate(divide="ignore"):
            share = m.acceleration_max / np.maximum(dxa, 1e-300)
            a_s = self.guard.braking * float(np.min(np.where(dxa > 0, share, big)))
            j_s = 0.8 * float(np.min(np.where(dxa > 0, m.jerk_max / np.maximum(dxa, 1e-300), big)))
        self._ramp_T, self._ramp_at = ramp_profile(min(vs, big), min(a_s, big), min(j_s, big), self.engage_s)

    def _ramp(self) -> bool:
        n = self.machine.n_dof
        s, ds, dds = self._ramp_at(self.ticks * self.dt - self._ramp_t0)
        if self._leg_ramp:
            if s >= 1.0:   # there: the goal itself, at rest
                self._target[:n] = self._ramp_to
                self._target[n:] = 0.0
                return True
            dq = self._q_to - self._q_from   # one Newton step a tick from the last pose (about 1 mm a tick)
            q = self._legs(self._x_ramp)
            if _ramp_step(self._J, q, self._q_from + s * dq, ds * dq, dds * dq, self._x_ramp,
                          self._target, self._ramp_scratch) and np.all(np.isfinite(self._target)):
                self._x_ramp[:] = self._target[:n]
                return False
            self._leg_ramp = False   # singular: on in pose coordinates from here
            self._ramp_from[:] = self.guard.x
            self._ramp_t0 = self.ticks * self.dt
            self._plan_ramp()
            s, ds, dds = 0.0, 0.0, 0.0
        d = self._ramp_to - self._ramp_from
        self._target[:n] = self._ramp_from + s * d
        self._target[n:2 * n] = ds * d
        self._target[2 * n:] = dds * d
        return s >= 1.0

    def _cue(self, f: np.ndarray, w: np.ndarray) -> None:
        x, dx, ddx = self.cueing.step(f, w, self.dt)
        n = self.machine.n_dof
        if self._gain_out is not None:
            k, xn = self._gain_out, self.machine.neutral
            x, dx, ddx = xn + k * (x - xn), k * dx, k * ddx
        x, dx, ddx = self.shaper.step(x, dx, ddx)
        self._target[:n], self._target[n:2 * n], self._target[2 * n:] = x, dx, ddx
        self.inputs[:3], self.inputs[3:] = f, w

    def tick(self, now: float) -> np.ndarray:
        """Advance one period at local time ``now``; returns the command buffer."""
        self.age = now - self.last_packet
        fresh = self.age <= self.timeout
        st = self.state
        self.wants_to_engage = st == PARKED and fresh and not self.hold and not self.stop_requested
        if self.stop_requested or (self.hold and st not in (PARKED, PARKING)):
            if st not in (PARKED, PARKING):
                self._enter(PARKING, now)
        elif st == PARKED and fresh and not self.hold and self.gate:
            self._enter(ENGAGING, now)
        elif st == ENGAGING and not fresh:
            self._enter(PARKING, now)
        elif st == RUNNING and not fresh:
            self._enter(FADING, now)
        elif st == FADING:
            if fresh:
                self._resume(now)
            elif self.age > self.park_after:
                self._enter(PARKING, now)
        elif st == PARKING and fresh and not self.hold and not self.stop_requested:
            self._enter(ENGAGING, now)
        st = self.state
        if st == PARKED and self.stop_requested:
            self.finished = True
        self.inputs[:] = 0.0
        if st == ENGAGING:
            if self._ramp() and self._arrived(now):
                self._enter(RUNNING, now)
                self._cue(self._f_last, self._w_last)
        elif st == RUNNING:
            self._cue(self._f_last, self._w_last)
        elif st == FADING:
            s, _, _ = _quintic(self.ticks * self.dt - self._fade_t0)
            self._f[:] = self._f_fade + s * (self._level - self._f_fade)
            self._w[:] = (1.0 - s) * self._w_fade
            self._cue(self._f, self._w)
        elif st == PARKING:
            if self._ramp() and self._arrived(now):
                self._enter(PARKED, now)
                if self.stop_requested:
                    self.finished = True
        self.guard.step(self._target)
        if self.guard.last_code == OVERRIDE and not self._overridden:
            # nothing kept the guard's half margin: it brakes at the whole box; park once at rest
            self._overridden = True
            self.hold = True
            msg = (f"guard override in {STATES[self.state]}: no command kept the half margin, braking at the "
                   "whole acceleration box; parking (engage to resume)")
            self.alarms.append((now, msg))
            if self.on_alarm is not None:
                self.on_alarm(msg)
        self.ticks += 1
        return self.command

    def _arrived(self, now: float) -> bool:
        """The ramp is at its goal: whether the guard is there too; if it is not ``held_after`` s later,
        the alarm (module docstring)."""
        if self.guard.at(self._target):
            return True
        t = self.ticks * self.dt
        if math.isnan(self._ramp_done):
            self._ramp_done = t
        elif not self._alarmed and t - self._ramp_done >= self.held_after:
            self._alarmed = True
            m = self.machine
            n = m.n_dof
            gap = self._ramp_to - self.guard.x[:n]
            left = ", ".join(f"{name} {d:+.4g}" for name, d in zip(m.dof_names, gap, strict=True)
                             if abs(d) > 1e-9)
            acted = CODE_NAMES[getattr(self.guard, "last_code", 0)]
            msg = (f"{STATES[self.state]} held: the guard has not reached the goal {self.held_after:g} s "
                   f"after the ramp ended (left: {left or 'none'}; guard {acted}); the machine stays inside "
                   "every limit where it is")
            self.alarms.append((now, msg))
            if self.on_alarm is not None:
                self.on_alarm(msg)
        return False

    def _resume(self, now: float) -> None:
        # back from fading: the washout keeps its state, so the motion stays continuous
        self.state = RUNNING
        self.transitions.append((now, STATES[RUNNING]))
