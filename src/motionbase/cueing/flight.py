"""Flight data in: a CSV of specific force and body rates at the pilot's head, or a JSBSim run.

A :class:`Flight` holds samples ``t`` (N,), the specific force ``f = a - g`` at the
pilot's head in aircraft body axes (x forward, y right, z down; level flight
``f = (0, 0, -9.81)``) ``f`` (N, 3) in m/s^2, and the body rates ``omega = (p, q, r)``
(N, 3) in rad/s. Any sample rate; times strictly increasing.

JSBSim (https://jsbsim.sourceforge.net, pip ``jsbsim``) provides the flights: it
flies a script and :func:`run_jsbsim` records the pilot-station properties
``accelerations/a-pilot-{x,y,z}-ft_sec2`` (the specific force at the eye point, body
axes) and ``velocities/{p,q,r}-rad_sec``, converted to SI and resampled to a uniform
rate. Two flights ship with motionbase (:data:`SHIPPED_FLIGHTS`); any script JSBSim
ships (e.g. ``c1723``) or a path works too.
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["Flight", "FlightError", "FlightWarning", "FLIGHT_COLUMNS", "SHIPPED_FLIGHTS", "load_flight_csv",
           "write_flight_csv", "run_jsbsim", "find_script", "level_flight"]

FLIGHT_COLUMNS = ("t", "fx", "fy", "fz", "p", "q", "r")
FT = 0.3048  # m per ft
#: Flights that come with motionbase (package data, JSBSim scripts for the c172x model).
SHIPPED_FLIGHTS = {
    "c172_takeoff_climb_turn": "Cessna 172 take-off from rest, climb to 1200 ft, a right turn and back "
                               "(200 s)",
    "c172_cruise_turbulence": "Cessna 172 in cruise at 4000 ft in moderate turbulence, a left turn and a "
                              "descent (120 s)",
}


class FlightError(ValueError):
    """Flight data are unusable (the message names the row, the column or the reason)."""


class FlightWarning(UserWarning):
    """Flight data that look suspicious but may be right (e.g. a median ``fz`` of the wrong sign:
    inverted flight, or a sign flipped by mistake); the data are used as they are."""


@dataclass(frozen=True)
class Flight:
    """Samples of the specific force ``f`` (N, 3) and body rates ``omega`` (N, 3) at times ``t``;
    ``vehicle`` what they are of, ``"aircraft"`` (a flight: the pilot's) or ``"car"`` (a drive: the
    driver's; a CSV with the ``speed`` or ``steer`` column ``drive`` and ``telemetry decode`` write),
    for the labels of the reports."""

    t: np.ndarray
    f: np.ndarray
    omega: np.ndarray
    source: str = ""
    vehicle: str = "aircraft"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, float)
        f, w = np.asarray(self.f, float), np.asarray(self.omega, float)
        if t.ndim != 1 or f.shape != (t.size, 3) or w.shape != (t.size, 3):
            raise FlightError(f"need t (N,), f (N, 3) and omega (N, 3), got {t.shape}, {f.shape}, {w.shape}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "f", f)
        object.__setattr__(self, "omega", w)

    def __len__(self) -> int:
        return self.t.size

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def columns(self) -> dict[str, np.ndarray]:
        return {"t": self.t, "fx": self.f[:, 0], "fy": self.f[:, 1], "fz": self.f[:, 2],
                "p": self.omega[:, 0], "q": self.omega[:, 1], "r": self.omega[:, 2]}

    def resampled(self, rate: float) -> Flight:
        """The flight on the fixed grid ``t0, t0 + 1/rate, ...`` (up to its last sample), every
        channel linearly interpolated: a recording whose samples come at uneven times (a CSV from
        JSBSim's 120 Hz steps written at 100 Hz has 8.3 and 16.7 ms steps) made a stream a machine can
        play."""
        if not (math.isfinite(rate) and rate > 0):
            raise FlightError(f"the rate must be > 0 Hz, got {rate:g}")
        n = int(math.floor(self.duration * rate + 1e-9)) + 1
        t = self.t[0] + np.arange(n) / rate
        f = np.stack([np.interp(t, self.t, self.f[:, j]) for j in range(3)], -1)
        w = np.stack([np.interp(t, self.t, self.omega[:, j]) for j in range(3)], -1)
        return Flight(t, f, w, self.source, self.vehicle)

    def validated(self, label: str = "") -> Flight:
        """``self`` after the checks of :func:`load_flight_csv` (raises :class:`FlightError`)."""
        _validate(self.t, self.f, self.omega, label)
        return self


def level_flight(duration: float, rate: float = 100.0, g: float = 9.81) -> Flight:
    """Straight and level: ``f = (0, 0, -g)``, no rotation."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    f = np.zeros((t.size, 3))
    f[:, 2] = -g
    return Flight(t, f, np.zeros((t.size, 3)), "level flight")


def _sign_by_attitude(f: np.ndarray, phi: np.ndarray, theta: np.ndarray, pre: str) -> None:
    """The specific force against the aircraft's own attitude: in unaccelerated flight
    ``f = -g_body``, ``g_body = g (-sin theta, sin phi cos theta, cos phi cos theta)``, so ``fz``
    has the sign of ``-cos phi cos theta`` wherever the attitude makes it large (inverted flight
    included: there ``fz > 0``). Where most such samples disagree, z is flipped."""
    c = np.cos(phi) * np.cos(theta)
    use = (np.abs(c) > 0.5) & (np.abs(f[:, 2]) > 2.0)
    if use.sum() < 10:
        return
    agree = float(np.mean(np.sign(f[use, 2]) == -np.sign(c[use])))
    if agree < 0.5:
        raise FlightError(f"{pre}fz has the sign of +cos(phi) cos(theta) in {100 * (1 - agree):.0f} % of the "
                          "samples where the attitude sets it: body z points down, so fz = -g cos(phi) "
                          "cos(theta) in steady flight (is the sign flipped?)")


def _validate(t: np.ndarray, f: np.ndarray, w: np.ndarray, label: str, sign_check: bool = True,
              attitude: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    pre = f"{label}: " if label else ""
    if t.size < 2:
        raise FlightError(f"{pre}need at least 2 samples, got {t.size}")
    from ..tables import first_nonfinite

    bad = first_nonfinite([(("t",), t[:, None]), (("fx", "fy", "fz"), f), (("p", "q", "r"), w)])
    if bad:
        raise FlightError(f"{pre}row {bad[0]}: {bad[1]} is NaN or infinite")
    step = np.diff(t)
    if np.any(step <= 0):
        i = int(np.argmax(step <= 0)) + 1
        raise FlightError(f"{pre}row {i + 1}: time {t[i]:.6g} s is not after the previous time "
                          f"{t[i - 1]:.6g} s")
    fz = float(np.median(f[:, 2]))
    if -40.0 < fz < -25.0:
        raise FlightError(f"{pre}fz is {fz:.4g} in the median, which looks like ft/s^2: the specific force "
                          "must be in m/s^2 (level flight has fz = -9.81)")
    if attitude is not None:
        _sign_by_attitude(f, attitude[0], attitude[1], pre)
    elif fz > 5.0 and sign_check:
        up = float(np.mean(f[:, 2] > 0))
        warnings.warn(FlightWarning(
            f"{pre}column fz is {fz:+.4g} m/s^2 in the median and positive in {100 * up:.0f} % of the rows: "
            "body z points down, so upright flight has fz near -9.81; right for inverted flight, "
            "otherwise the sign is flipped (cued as it is; --no-sign-check silences this)"), stacklevel=3)
    mag = np.linalg.norm(f, axis=1)
    if not 3.0 < float(np.median(mag)) < 25.0:
        raise FlightError(f"{pre}the specific force is {float(np.median(mag)):.4g} m/s^2 in the median; in "
                          "flight it stays near 9.81 m/s^2 (1 g): check the unit")
    big = mag > 150.0
    fast = np.abs(w).max(axis=1) > 10.0
    for bad, what, unit in ((big, "a specific force", "m/s^2"), (fast, "a body rate", "rad/s")):
        if not bad.any():
            continue
        rows = np.flatnonzero(bad)
        peak = float(mag[rows].max()) if unit == "m/s^2" else float(np.abs(w[rows]).max())
        if bad.mean() > 0.05:  # most of the data: a unit, not an event
            i = int(rows[0])
            if unit == "m/s^2":
                raise FlightError(f"{pre}row {i + 1}: a specific force of {mag[i]:.4g} m/s^2 "
                                  f"({mag[i] / 9.81:.1f} g) is beyond any aircraft; check the unit (m/s^2)")
            raise FlightError(f"{pre}row {i + 1}: a body rate of {float(np.abs(w[i]).max()):.4g} rad/s "
                              f"({math.degrees(float(np.abs(w[i]).max())):.0f} deg/s) looks like deg/s: "
                              "rates must be in rad/s")
        size = f"{peak / 9.81:.0f} g" if unit == "m/s^2" else f"{math.degrees(peak):.0f} deg/s"
        warnings.warn(FlightWarning(
            f"{pre}rows {rows[0] + 1}-{rows[-1] + 1} ({rows.size} rows): {what} up to {peak:.4g} {unit} "
            f"({size}), beyond flight (a crash or ground impact?); cued as they are, the washout's soft "
            "limits and the guard bound the motion"), stacklevel=3)


def load_flight_csv(path: str | Path, sign_check: bool = True) -> Flight:
    """Flight data from a CSV with columns ``t, fx, fy, fz, p, q, r`` (SI; other columns ignored, a
    ``dropped`` column of words too: ``motionbase telemetry decode`` writes one).

    Raises :class:`FlightError` naming the file and the data row (from 1) for missing
    columns, non-numbers, NaN, times that do not increase, or values whose unit is
    obviously wrong (``fz`` near -32: ft/s^2; rates above 10 rad/s: deg/s). A median ``fz``
    above +5 m/s^2 (inverted flight, or a flipped sign) gives a :class:`FlightWarning`, unless
    ``sign_check`` is false; the data are used as they are. With columns ``phi`` and ``theta``
    (rad) the sign is checked against the attitude instead (see :func:`run_jsbsim`).
    """
    from ..tables import read_csv_columns

    try:
        cols = read_csv_columns(path, FLIGHT_COLUMNS, words=("dropped",))
    except ValueError as exc:
        raise FlightError(str(exc)) from None
    t = cols["t"]
    f = np.stack([cols["fx"], cols["fy"], cols["fz"]], -1)
    w = np.stack([cols["p"], cols["q"], cols["r"]], -1)
    att = (cols["phi"], cols["theta"]) if sign_check and "phi" in cols and "theta" in cols else None
    _validate(t, f, w, str(path), sign_check, att)
    vehicle = "car" if "speed" in cols or "steer" in cols else "aircraft"   # drive, telemetry decode
    return Flight(t, f, w, str(path), vehicle)


def write_flight_csv(path: str | Path, flight: Flight) -> None:
    """Write the flight's columns ``t, fx, fy, fz, p, q, r`` (whole or not at all)."""
    from ..tables import write_table

    write_table(path, flight.columns())


# ---------------------------------------------------------------------------
# JSBSim
# ---------------------------------------------------------------------------
def _shipped_dir() -> Path:
    return Path(str(resources.files("motionbase") / "data" / "flights"))


def find_script(script: str | Path) -> Path:
    """A JSBSim script from a path, a flight shipped with motionbase, or a script JSBSim ships."""
    import jsbsim

    p = Path(script)
    if p.is_file():
        return p.resolve()
    name = p.name.removesuffix(".xml")
    for folder in (_shipped_dir(), Path(jsbsim.get_default_root_dir()) / "scripts"):
        cand = folder / f"{name}.xml"
        if cand.is_file():
            return cand
    shipped = ", ".join(SHIPPED_FLIGHTS)
    raise FlightError(f"{script}: no such JSBSim script (give a path, one of motionbase's flights: "
                      f"{shipped}, or the name of a script JSBSim ships, e.g. c1723)")


@contextlib.contextmanager
def _quiet_stdout():
    """JSBSim prints from C++ to file descriptor 1; keep it off the command's output."""
    try:
        fd = os.dup(1)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(fd, 1)
        os.close(fd)


_PROPS = ("accelerations/a-pilot-x-ft_sec2", "accelerations/a-pilot-y-ft_sec2",
          "accelerations/a-pilot-z-ft_sec2", "velocities/p-rad_sec", "velocities/q-rad_sec",
          "velocities/r-rad_sec", "attitude/phi-rad", "attitude/theta-rad")


def run_jsbsim(script: str | Path, rate: float = 100.0, end: float | None = None) -> Flight:
    """Fly a JSBSim script and return the pilot-station specific force and body rates.

    ``rate`` (Hz): the output samples, ``t = 0, 1/rate, ...``, linearly interpolated from
    JSBSim's own steps (the script's ``dt``, typically 1/120 s). ``end`` stops early (s).
    The specific force is JSBSim's ``a-pilot`` (ft/s^2, body axes, at the eye point)
    times 0.3048. Its sign is checked against the aircraft's attitude (``attitude/phi-rad``,
    ``theta-rad``), not a median, so inverted and aerobatic flight pass as they are.
    """
    import jsbsim

    if not (np.isfinite(rate) and rate > 0):
        raise FlightError(f"the output rate must be > 0 Hz, got {rate:g}")
    path = find_script(script)
    jsbsim.FGJSBBase().debug_lvl = 0
    with _quiet_stdout():
        fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
        fdm.set_debug_level(0)
        try:
            loaded = fdm.load_script(str(path))
        except Exception as exc:  # noqa: BLE001 - JSBSim raises its own types for XML and model errors
            why = " ".join(str(exc).split())
            raise FlightError(f"{script}: JSBSim cannot load the script ({why})") from None
        if not loaded or not fdm.run_ic():
            raise FlightError(f"{script}: JSBSim cannot load the script or its initial conditions")
        rows = [[fdm.get_sim_time()] + [fdm[p] for p in _PROPS]]
        while fdm.run():
            rows.append([fdm.get_sim_time()] + [fdm[p] for p in _PROPS])
            if end is not None and rows[-1][0] >= end:
                break
    a = np.array(rows)
    keep = np.concatenate([[True], np.diff(a[:, 0]) > 0])
    a = a[keep]
    if a.shape[0] < 2:
        raise FlightError(f"{script}: JSBSim produced fewer than 2 samples")
    t_end = a[-1, 0] if end is None else min(a[-1, 0], end)
    t = np.arange(int(np.floor((t_end - a[0, 0]) * rate + 1e-9)) + 1) / rate + a[0, 0]
    cols = [np.interp(t, a[:, 0], a[:, k]) for k in range(1, 7)]
    f = np.stack(cols[:3], -1) * FT
    w = np.stack(cols[3:6], -1)
    flight = Flight(t - t[0], f, w, f"JSBSim {path.name}")
    # the sign of z against the aircraft's own attitude (inverted flight has fz > 0)
    phi, theta = (np.interp(t, a[:, 0], a[:, k]) for k in (7, 8))
    _validate(flight.t, flight.f, flight.omega, f"{script} (JSBSim)", attitude=(phi, theta))
    return flight
