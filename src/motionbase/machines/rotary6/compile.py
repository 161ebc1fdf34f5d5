"""The rotary hexapod's part ``compile`` (the interface: :mod:`motionbase.machines.rph3.compile`)."""

from __future__ import annotations

import numpy as np

from .params import RotaryParameters

__all__ = ["sample_params", "PARTS", "SECONDS", "REUSING", "SWEEP"]


def sample_params() -> RotaryParameters:
    """The spec's geometry (``examples/rotary.toml``) with every optional limit given."""
    return RotaryParameters(crank_inertia=0.1, angle_range=(-1.2, 1.2), torque_range=(-200.0, 200.0),
                            speed_max=6.0, transmission_max_deg=70.0)


def _forces(rp: RotaryParameters) -> None:
    """The kernels of :mod:`.fast` that are called on their own (the machine model's compiled route, its
    forward dynamics, the machine's declaration and the workspace test), each on a few samples."""
    from . import fast

    model = fast.build_model(rp)
    lim = fast.build_limits(rp)
    X = np.tile(rp.neutral_pose, (4, 1))
    z = np.zeros(6)
    work = np.empty(fast.WORK_SIZE + 12)
    fast.leg_forces_batch(model, X, np.zeros_like(X), np.zeros_like(X))
    fast.leg_forces_sample(model, X[0], z, z, work, np.empty(6))
    fast.inside_batch(model, lim, X)
    fast._affine(model.theta, X[0], z, np.empty(6), np.empty((6, 6)), work)
    fast.evaluate(model.theta, lim, X[0], z, z, np.empty((6, 6)), work, np.empty(18))
    q = np.empty(6)
    fast._legs(model.theta, X[0], z, q, np.empty(6), np.empty(6), np.empty((6, 6)))
    fast._fk(model.theta, q, z, X[0].copy(), np.empty(6), np.empty((6, 6)), work, 1e-12, 30)


PARTS = (("leg forces, kinematics, forward dynamics", _forces, 7.0),)
#: the guard's step and the closed-loop plant are one kernel for every machine (by machine id): the
#: paper's machine's parts compile them, this machine's only load them
SECONDS = {"guard and live driver": 7.0, "washout offline": 6.0, "closed loop": 2.0, "sweep": 42.0}
REUSING = ("guard and live driver", "closed loop")
SWEEP = ("geometry.base_radius", 0.58, 0.62)
