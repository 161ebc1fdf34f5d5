"""The identification section: 30 s of 1 kHz data identified, the spline included."""

from __future__ import annotations

import numpy as np

from ..machines import machine_model
from ..params import Parameters
from .common import Entry, time_runs

__all__ = ["section_identification"]

def section_identification(params: Parameters, repeats: int, say, add_entry, seconds: float = 30.0) -> dict:
    """Identification of ``seconds`` of 1 kHz data (sums of sines; forces of a heavier platform
    with 1 % noise; rates from the smoothing spline). Agreement: the identified mass within
    0.5 % of the truth."""
    from ..identification import identify
    from ..identification.fit import rates_from_samples

    truth = params.replace(platform_mass=params.platform_mass * 1.17)
    t = np.arange(int(seconds * 1000)) / 1000.0
    rng = np.random.default_rng(11)
    x = np.broadcast_to(params.neutral_pose, (t.size, 3)).copy()
    dx, ddx = np.zeros_like(x), np.zeros_like(x)
    for j, amp in enumerate((0.05, 0.1, 0.1)):
        for fr in (0.13, 0.29, 0.47, 0.71):
            ph, w = rng.uniform(0, 2 * np.pi), 2 * np.pi * fr
            x[:, j] += amp / 2 * np.sin(w * t + ph)
            dx[:, j] += amp / 2 * w * np.cos(w * t + ph)
            ddx[:, j] -= amp / 2 * w * w * np.sin(w * t + ph)
    f = machine_model(truth).leg_forces(x, dx, ddx, route="compiled")   # the machine's compiled kernel
    f += 0.01 * np.abs(f).max() * rng.normal(size=f.shape)

    def run():
        d1, d2 = rates_from_samples(t, x, 5.0)
        return identify(params, t, x, d1, d2, f)

    say("identify")
    times, res = time_runs(run, 1, max(1, min(repeats, 3)))
    add_entry(Entry("identify_30s", "ours", f"identify {seconds:g} s at 1 kHz incl. the spline, per run",
                     times))
    err = abs(res.params.platform_mass / truth.platform_mass - 1)
    return {"values": {"identify_30s_1khz_s": float(np.median(times)) * 30.0 / seconds},
            "agreement": {"identify_mass_relative_error": err},
            "failures": [] if err < 5e-3 else [f"identification: the mass is off by {100 * err:.2f} %"]}


