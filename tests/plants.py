"""What the closed-loop tests share about the actuators a machine takes."""

from __future__ import annotations

import pytest

#: a geared motor turning a crank, 50:1 (docs/control.md's example without its speed limit)
GEARED_MOTOR = {"model": "electric", "gear_ratio": 50, "torque_max": 4.0, "rotor_inertia": 2e-4,
                "viscous_friction": 0.5, "coulomb_friction": 0.2}


def params_for(params, actuator: str):
    """``params`` as a plant with ``actuator`` takes them, or ``None`` when the machine refuses that
    actuator: on a machine whose actuators turn cranks a hydraulic cylinder is refused (asserted here),
    and an electric motor without its gearbox too (asserted), so the motor gets :data:`GEARED_MOTOR`."""
    from motionbase.control import Plant
    from motionbase.control.actuators import ActuatorError
    from motionbase.machines import part

    if part(params, "actuator").COORDINATE_UNIT != "rad" or actuator == "ideal":
        return params
    with pytest.raises(ActuatorError):
        Plant(params, actuator)
    if actuator == "hydraulic":
        return None
    return params.replace(shared=params.shared.replace(actuator=dict(GEARED_MOTOR)))


def geared_motor_table(**more) -> str:
    """:data:`GEARED_MOTOR` (and ``more`` keys) as a parameter file's ``[actuator]`` table, to append to a
    rotary6 file's text."""
    from motionbase.params import dict_to_toml

    return "\n" + dict_to_toml({"actuator": {**GEARED_MOTOR, **more}})
