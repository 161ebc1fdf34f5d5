"""Design sweep: peak actuator force over the four manoeuvres, for a grid of platform
centre-of-mass heights and base sizes (compiled batch leg forces, motionbase.fast).

Run: python scripts/design_sweep.py [points per axis]
"""

import sys
import time

import numpy as np

from motionbase import Parameters, fast, manoeuvre
from motionbase.trajectory import MANOEUVRES

n = int(sys.argv[1]) if len(sys.argv) > 1 else 9
heights = np.linspace(0.0, 0.6, n)  # r*_z [m]
bases = np.linspace(1.6, 2.4, n)  # base side s_b [m]
motions = [manoeuvre(name, samples=301) for name in MANOEUVRES]
x, dx, ddx = (np.concatenate([getattr(m, a) for m in motions]) for a in ("x", "dx", "ddx"))

fast.leg_forces_batch(fast.build_model(Parameters()), x[:2])  # load the compiled kernel once
start = time.perf_counter()
peak = np.empty((n, n))
for i, z in enumerate(heights):
    for j, side in enumerate(bases):
        params = Parameters(base_side=side, platform_com=[0.0, 0.3, z])
        peak[i, j] = np.abs(fast.leg_forces_batch(fast.build_model(params), x, dx, ddx)).max()
elapsed = time.perf_counter() - start

print("peak |f| [kN] over heave, roll, pitch, rph; rows r*_z [m], columns base side [m]")
print("r*_z \\ s_b " + " ".join(f"{b:7.2f}" for b in bases))
for z, row in zip(heights, peak, strict=True):
    print(f"{z:10.2f} " + " ".join(f"{v / 1e3:7.2f}" for v in row))
print(f"{n * n} designs x {len(x)} samples in {elapsed:.2f} s "
      f"({n * n * len(x) / elapsed:.3g} samples/s including model building)")
