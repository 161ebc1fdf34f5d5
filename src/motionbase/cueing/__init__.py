"""Motion cueing: turn a flight's specific force and body rates into motion this machine can do.

- :mod:`~motionbase.cueing.flight` - flight data: CSV (``t, fx, fy, fz, p, q, r``) and JSBSim runs;
- :mod:`~motionbase.cueing.cockpit` - the cockpit's axes and what the pilot gets at the head;
- :mod:`~motionbase.cueing.washout` - classical washout (heave, roll, pitch, tilt coordination),
  compiled, streaming (:class:`MotionCueing`) or offline (:func:`cue_flight`);
- :mod:`~motionbase.cueing.limiter` - the smooth limiter that keeps the motion inside the workspace;
- :mod:`~motionbase.cueing.perception` - otolith and semicircular-canal models;
- :mod:`~motionbase.cueing.report` - metrics and figures of a cued flight.

Example::

    from motionbase import Parameters
    from motionbase.cueing import MotionCueing, cue_flight, run_jsbsim

    params = Parameters()
    flight = run_jsbsim("c172_takeoff_climb_turn", rate=100)   # a flight shipped with motionbase
    res = cue_flight(params, flight)                           # res.t, res.x, res.dx, res.ddx
    live = MotionCueing(params)                                # for a 60-1000 Hz loop
    x, dx, ddx = live.step(flight.f[0], flight.omega[0], 0.01)
"""

from .cockpit import simulated_cues
from .flight import SHIPPED_FLIGHTS, Flight, FlightError, load_flight_csv, run_jsbsim, write_flight_csv
from .limiter import WorkspaceLimiter, build_limiter, limit_poses
from .perception import otolith, perceive, semicircular_canal
from .washout import CueingError, CueingSettings, CueResult, MotionCueing, cue_flight, load_settings

__all__ = ["Flight", "FlightError", "SHIPPED_FLIGHTS", "load_flight_csv", "write_flight_csv", "run_jsbsim",
           "simulated_cues", "WorkspaceLimiter", "build_limiter", "limit_poses", "otolith",
           "semicircular_canal", "perceive", "CueingError", "CueingSettings", "CueResult", "MotionCueing",
           "cue_flight", "load_settings"]
