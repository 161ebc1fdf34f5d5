"""The axis test (``motionbase live --test AXIS[:AMPLITUDE[:FREQUENCY]]``): one degree of freedom, or one
leg, moved by a known small sine about neutral through the guard to the real outputs, before anyone
sits on a new rig: to check the motors' mapping, their directions and the end stops.

:class:`AxisTest` takes the cueing's place in the :class:`~motionbase.live.driver.Driver` (the same
``step`` and ``reset``): once engaged it asks for ``neutral + a(t) sin(2 pi f t)`` in the named degree of
freedom and nothing in the others, or, for ``legN``, the pose whose leg ``N`` is ``q0 + a(t) sin(2 pi f
t)`` and whose other legs keep their neutral lengths (one Newton step on the leg lengths a tick, from the
pose before: the legs move by far less than a millimetre a tick). The amplitude ``a(t)`` rises from 0 over
the first period by the quintic ``10 z^3 - 15 z^4 + 6 z^5``, so the motion starts at rest. The guard
keeps every limit as for any cueing. :class:`TestSource` feeds level flight every tick, so the driver
engages, runs and, when stopped, parks as usual.
"""

from __future__ import annotations

import math

import numpy as np

from ..machines import Machine

__all__ = ["AxisTest", "TestSource", "parse_test", "TestError"]

#: the defaults: amplitude (m or rad: a degree of freedom's, a leg's actuator coordinate's) and frequency (Hz)
AMPLITUDE = {"m": 0.02, "rad": 0.03}
FREQUENCY = 0.5
_F_MAX = 5.0


class TestError(ValueError):
    """A ``--test`` the machine cannot do (its axis, amplitude or frequency named)."""


def parse_test(text: str, machine: Machine) -> tuple[str, int, float, float]:
    """``AXIS[:AMPLITUDE[:FREQUENCY]]`` -> ``(kind, index, amplitude, frequency)``, ``kind`` ``"dof"``
    or ``"leg"``; amplitudes in m or rad (legs: the actuator coordinate's unit, m or rad), frequency in
    Hz."""
    parts = text.split(":")
    if len(parts) > 3 or not parts[0]:
        raise TestError(f"--test {text}: expected AXIS[:AMPLITUDE[:FREQUENCY]], e.g. roll:0.05:0.5 or leg3")
    axis = parts[0]
    names = machine.dof_names
    if axis in names:
        kind, index = "dof", names.index(axis)
        unit = machine.dof_units[index]
    elif axis.startswith("leg") and axis[3:].isdigit() and 1 <= int(axis[3:]) <= machine.n_legs:
        kind, index, unit = "leg", int(axis[3:]) - 1, machine.actuator_unit   # m of a leg, rad of a crank
    else:
        import difflib

        known = list(names) + [f"leg{i}" for i in machine.leg_names]
        close = difflib.get_close_matches(axis, known, n=1)
        raise TestError(f"--test {text}: {axis!r} is neither a degree of freedom of this machine nor a leg "
                        f"({', '.join(known)})" + (f"; did you mean {close[0]}?" if close else ""))
    try:
        amp = float(parts[1]) if len(parts) > 1 else AMPLITUDE.get(unit, 0.02)
        freq = float(parts[2]) if len(parts) > 2 else FREQUENCY
    except ValueError:
        raise TestError(f"--test {text}: the amplitude and frequency must be numbers") from None
    if not (math.isfinite(amp) and amp > 0):
        raise TestError(f"--test {text}: the amplitude must be > 0 ({unit}), got {amp:g}")
    if not (math.isfinite(freq) and 0 < freq <= _F_MAX):
        raise TestError(f"--test {text}: the frequency must be > 0 and at most {_F_MAX:g} Hz, got {freq:g}")
    return kind, index, amp, freq


def _envelope(t: float, period: float) -> tuple[float, float, float]:
    z = t / period
    if z >= 1.0:
        return 1.0, 0.0, 0.0
    if z <= 0.0:
        return 0.0, 0.0, 0.0
    return (z ** 3 * (10 - 15 * z + 6 * z * z), 30 * z * z * (1 - z) ** 2 / period,
            60 * z * (1 - z) * (1 - 2 * z) / period ** 2)


class AxisTest:
    """The sine of :func:`parse_test` in place of a cueing (module docstring)."""

    def __init__(self, machine: Machine, spec: str) -> None:
        self.machine = machine
        self.kind, self.index, self.amplitude, self.frequency = parse_test(spec, machine)
        self.spec = spec
        n, m = machine.n_dof, machine.n_legs
        if self.kind == "leg" and m != n:
            raise TestError(f"--test {spec}: moving one leg alone needs as many legs as degrees of freedom")
        self.t = 0.0
        self._x = np.array(machine.neutral, float)
        self._out = np.zeros(3 * n)
        self._J, self._work, self._ev = np.zeros((m, n)), np.zeros(machine.work_size), np.zeros(3 * m)
        self._lim = machine.limits(0.0)
        self._zero = np.zeros(n)
        self._scratch = np.zeros((n, n + 3))
        self.q0 = self._legs(self._x).copy()
        self._check_reach()

    def describe(self) -> str:
        unit = self.machine.actuator_unit if self.kind == "leg" else self.machine.dof_units[self.index]
        name = f"leg {self.index + 1}" if self.kind == "leg" else self.machine.dof_names[self.index]
        return f"axis test: {name} {self.amplitude:g} {unit} at {self.frequency:g} Hz about neutral"

    def _legs(self, x: np.ndarray) -> np.ndarray:
        m = self.machine
        m.evaluate(m.theta, self._lim, x, self._zero, self._zero, self._J, self._work, self._ev)
        return self._ev[:m.n_legs]

    def _check_reach(self) -> None:
        """Both ends of the sine inside the machine's pose limits (the guard would hold it short)."""
        from ..machines.base import POSE, SINGULAR

        m = self.machine
        for sign in (-1.0, 1.0):
            x = np.array(m.neutral, float)
            if self.kind == "dof":
                x[self.index] += sign * self.amplitude
            else:
                qt = self.q0.copy()
                qt[self.index] += sign * self.amplitude
                for _ in range(20):
                    q = self._legs(x).copy()
                    if not _newton(self, q, qt, x):
                        break
            lim = m.limits(0.0)
            bits = int(m.evaluate(m.theta, lim, x, self._zero, self._zero, self._J, self._work, self._ev))
            if bits & (POSE | SINGULAR):
                raise TestError(f"--test {self.spec}: the sine's end at {sign * self.amplitude:+g} leaves "
                                "the machine's pose limits; give a smaller amplitude")

    def reset(self, f=None, w=None) -> None:   # noqa: ARG002 - the cueing's signature
        self.t = 0.0
        self._x[:] = self.machine.neutral

    def step(self, f, w, dt: float):   # noqa: ARG002 - the inputs do not move a test
        n = self.machine.n_dof
        period = 1.0 / self.frequency
        e, de, dde = _envelope(self.t, period)
        om = 2 * math.pi * self.frequency
        s, c = math.sin(om * self.t), math.cos(om * self.t)
        a = self.amplitude
        y, dy, ddy = a * e * s, a * (de * s + e * om * c), a * (dde * s + 2 * de * om * c - e * om * om * s)
        self.t += dt
        out = self._out
        if self.kind == "dof":
            out[:] = 0.0
            out[:n] = self.machine.neutral
            j = self.index
            out[j], out[n + j], out[2 * n + j] = out[j] + y, dy, ddy
            return out[:n], out[n:2 * n], out[2 * n:]
        from .driver import _ramp_step

        qt = self.q0.copy()
        qt[self.index] += y
        dq = np.zeros(n)
        ddq = np.zeros(n)
        dq[self.index], ddq[self.index] = dy, ddy
        q = self._legs(self._x).copy()
        if _ramp_step(self._J, q, qt, dq, ddq, self._x, out, self._scratch) and np.all(np.isfinite(out)):
            self._x[:] = out[:n]
        return out[:n], out[n:2 * n], out[2 * n:]


def _newton(test: AxisTest, q, qt, x) -> bool:
    from .driver import _ramp_step

    n = test.machine.n_dof
    out = np.zeros(3 * n)
    z = np.zeros(n)
    if not _ramp_step(test._J, q, qt, z, z, x, out, test._scratch):
        return False
    x[:] = out[:n]
    return bool(np.abs(q - qt).max() > 1e-12)


class TestSource:
    """Level flight (``f = (0, 0, -g)``, no rates) every tick: the driver engages and runs the test."""

    kind = "test"

    def __init__(self, test: AxisTest, gravity: float = 9.81) -> None:
        self.test = test
        self.g = float(gravity)
        self.strangers: dict = {}

    def describe(self) -> str:
        return self.test.describe()

    def poll(self, now: float, driver, budget: int = 32) -> None:   # noqa: ARG002
        driver.feed(float("nan"), (0.0, 0.0, -self.g), (0.0, 0.0, 0.0), now)

    def close(self) -> None:
        pass
