"""Leg forces of the paper's RPH manoeuvre by both routes (NOC and Pinocchio).

Run: python scripts/leg_forces.py [params.toml]
"""

import sys

import numpy as np

from motionbase import load_params, manoeuvre, noc
from motionbase.machines.rph3 import closed_chain

params = load_params(sys.argv[1] if len(sys.argv) > 1 else None)
traj = manoeuvre("rph", period=3.0, samples=301)
f_noc = noc.leg_forces(params, traj)
f_pin = closed_chain.leg_forces(params, traj)   # the Pinocchio route

for i in (0, 150, 300):
    print(f"t = {traj.t[i]:4.2f} s   f = {np.round(f_noc[i], 2)} N")
print(f"largest |NOC - Pinocchio| = {np.abs(f_noc - f_pin).max():.2e} N")
