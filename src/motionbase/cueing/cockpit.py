"""The cockpit on the paper's machine: :mod:`motionbase.machines.rph3.cockpit` (its room), under the
name the cueing has always used."""

from ..machines.rph3.cockpit import (
    AIRCRAFT_FROM_PLATFORM,
    body_rates_platform,
    head_motion,
    simulated_cues,
    to_aircraft_axes,
    to_platform_axes,
)

__all__ = ["AIRCRAFT_FROM_PLATFORM", "to_platform_axes", "to_aircraft_axes", "head_motion",
           "simulated_cues", "body_rates_platform"]
