"""The Stewart platform's part ``compile`` (the interface: :mod:`motionbase.machines.rph3.compile`)."""

from __future__ import annotations

import numpy as np

from ...params import Parameters
from .params import StewartParameters

__all__ = ["sample_params", "PARTS", "SECONDS", "REUSING", "SWEEP"]


def sample_params() -> StewartParameters:
    return StewartParameters(base_radius=1.0, platform_radius=0.52, base_half_angle_deg=7.0,
                             platform_half_angle_deg=12.0, heave_range=(0.6, 1.4),
                             shared=Parameters(length_range=np.array([1.078, 1.369]),
                                               force_range=np.array([-12000.0, 15000.0]), speed_max=0.6,
                                               diameter=0.12, base_cone_deg=45.0, platform_cone_deg=60.0))


def _forces(sp: StewartParameters) -> None:
    from . import fast

    model = fast.build_model(sp)
    X = np.tile(sp.neutral_pose, (4, 1))
    fast.leg_forces_batch(model, X, np.zeros_like(X), np.zeros_like(X))
    fast.leg_forces_sample(model, X[0], np.zeros(6), np.zeros(6), np.empty(fast.WORK_SIZE), np.empty(6))
    fast.inside_batch(model, fast.build_limits(sp), X)


PARTS = (("leg forces", _forces, 30.0),)
#: the guard's step and the closed-loop plant are one kernel for every machine (by machine id): the
#: paper's machine's parts compile them, this machine's only load them
SECONDS = {"guard and live driver": 7.0, "washout offline": 5.0, "closed loop": 2.0, "sweep": 84.0}
REUSING = ("guard and live driver", "closed loop")
SWEEP = ("geometry.base_radius", 0.95, 1.05)
