"""The whole identification loop on a simulated machine: excite -> measure -> identify -> compare.

A pilot, a seat and a cockpit change the platform's mass, centre of mass and inertia; the
leg forces are "measured" on the designed excitation by the library's dynamics with 1 % of
their peak as white noise, the poses with 10 um of noise (the rates then come from the
smoothing spline); the identified machine predicts the paper's RPH manoeuvre, a motion it
was not fitted on.

Run: python scripts/identify_payload.py [seed]
"""

import sys
import time

import numpy as np

from motionbase import Parameters, fast, manoeuvre
from motionbase.identification import design_excitation, identify
from motionbase.identification.fit import rates_from_samples

seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
rng = np.random.default_rng(seed)
prior = Parameters()  # what the controller believes: the empty platform
truth = prior.replace(
    platform_mass=592.0,
    platform_com=np.array([0.03, 0.21, 0.52]),
    platform_inertia=np.array([[905.0, 12.0, -20.0], [12.0, 870.0, 9.0], [-20.0, 9.0, 760.0]]),
)

start = time.perf_counter()
exc = design_excitation(prior, seed=seed).trajectory
t_design = time.perf_counter() - start
f_true = fast.leg_forces_batch(fast.build_model(truth), exc.x, exc.dx, exc.ddx)
f_meas = f_true + 0.01 * np.abs(f_true).max() * rng.normal(size=f_true.shape)
x_meas = exc.x + 1e-5 * rng.normal(size=exc.x.shape)

start = time.perf_counter()
dx, ddx = rates_from_samples(exc.t, x_meas, 5.0)
res = identify(prior, exc.t, x_meas, dx, ddx, f_meas)
t_fit = time.perf_counter() - start

ident = res.params
rph = manoeuvre("rph", samples=3001)
f_rph = fast.leg_forces_batch(fast.build_model(truth), rph.x, rph.dx, rph.ddx)
f_pred = fast.leg_forces_batch(fast.build_model(ident), rph.x, rph.dx, rph.ddx)
f_prior = fast.leg_forces_batch(fast.build_model(prior), rph.x, rph.dx, rph.ddx)
peak = np.abs(f_rph).max()
print(
    f"excitation designed in {t_design:.1f} s, cond {res.cond:.3g}; {exc.t.size} samples identified in "
    f"{t_fit:.2f} s (rates from the spline)"
)
print(
    f"mass: truth {truth.platform_mass:.2f} kg, identified {ident.platform_mass:.2f} kg "
    f"({100 * (ident.platform_mass / truth.platform_mass - 1):+.3f} %)"
)
print(f"centre of mass error: {1e3 * np.linalg.norm(ident.platform_com - truth.platform_com):.2f} mm")
print(
    "inertia error (largest entry): "
    f"{np.abs(ident.platform_inertia - truth.platform_inertia).max():.1f} kg m^2"
)
print(
    f"RPH leg forces, identified vs truth: max {100 * np.abs(f_pred - f_rph).max() / peak:.3f} % of the peak "
    f"{peak:.0f} N (the prior's model: {100 * np.abs(f_prior - f_rph).max() / peak:.1f} %)"
)
