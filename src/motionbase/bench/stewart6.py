"""The Stewart platform's section: its compiled forces, a guard tick, its sweep."""

from __future__ import annotations

import numpy as np

from .common import Entry, shipped_example, time_runs

__all__ = ["section_stewart", "section_stewart_sweep", "shipped_stewart"]


def shipped_stewart():
    """``examples/stewart.toml`` of a source checkout (sized to the Moog 6DOF2000E), else the defaults."""
    from ..machines.stewart6 import StewartParameters

    sp = shipped_example("stewart.toml")
    return StewartParameters() if sp is None else sp


def section_stewart(repeats: int, say, add_entry, samples: int) -> dict:
    """The Stewart platform (``examples/stewart.toml``) beside the paper's machine: its compiled leg
    forces (batch and one call per sample), the 13-body NumPy forces, one guard tick; agreement of
    the compiled forces with Pinocchio's closed chain."""
    from ..compare_machines import MachineSpec, standard_manoeuvre
    from ..guard import Guard
    from ..machines import machine_for
    from ..machines.stewart6 import fast as sfast
    from ..machines.stewart6 import leg_forces
    from ..machines.stewart6.urdf import closed_chain, pinocchio_leg_forces

    sp = shipped_stewart()
    t, X, DX, DDX = standard_manoeuvre(MachineSpec("stewart6", sp, ""), "roll", samples, 3.0)
    model = sfast.build_model(sp)
    say("stewart6")
    times, F = time_runs(lambda: sfast.leg_forces_batch(model, X, DX, DDX), samples, repeats)
    add_entry(Entry("stewart6_forces_batch", "ours", "stewart6: leg forces, compiled batch", times))
    work, out = np.empty(sfast.WORK_SIZE), np.empty(6)

    def single():
        for i in range(samples):
            sfast.leg_forces_sample(model, X[i], DX[i], DDX[i], work, out)

    times_1, _ = time_runs(single, samples, repeats)
    add_entry(Entry("stewart6_forces_single", "ours", "stewart6: leg forces, compiled, one call per sample",
                     times_1))
    few = min(samples, 100)
    times_np, _ = time_runs(lambda: [leg_forces(sp, X[i], DX[i], DDX[i]) for i in range(few)], few,
                        min(repeats, 3))
    add_entry(Entry("stewart6_forces_numpy", "ours",
                     "stewart6: leg forces, 13 bodies by virtual power, numpy", times_np))
    guard = Guard(machine_for(sp), float(t[1] - t[0]))
    target = np.concatenate([X, DX, DDX], 1)

    def ticks():
        guard.reset(X[0], synced=True)
        for i in range(samples):
            guard.step(target[i])

    times_g, _ = time_runs(ticks, samples, repeats)
    add_entry(Entry("stewart6_guard_step", "ours", "stewart6: one guard tick (every limit, stopping pose)",
                     times_g))
    chain = closed_chain(sp)
    idx = np.linspace(0, samples - 1, 5).astype(int)
    diff = max(float(np.abs(pinocchio_leg_forces(sp, X[i], DX[i], DDX[i], chain)[0] - F[i]).max())
               for i in idx)
    return {"values": {"stewart6_batch_forces_samples_per_s": 1.0 / float(np.median(times)),
                       "stewart6_single_forces_us": float(np.median(times_1)) * 1e6,
                       "stewart6_guard_step_us": float(np.median(times_g)) * 1e6},
            "agreement": {"stewart6_fast_vs_pinocchio_max_diff_N": diff},
            "failures": [] if diff <= 1e-6 * float(np.abs(F).max()) else
            [f"stewart6: compiled forces differ from Pinocchio's by {diff:.3g} N"]}


def section_stewart_sweep(repeats: int, say, add_entry, designs: int) -> dict:
    """Designs per second of the Stewart sweep kernel on one core, on the same four manoeuvres x 301
    samples as the paper's machine's row (and on its default three), every limit given (the shipped
    file with both joint cones added); agreement of one row's excursions with the NumPy search."""
    import dataclasses

    from ..machines.stewart6.workspace import excursions
    from ..sweep.space import space_from_dict
    from ..sweep.table import build_job, evaluate_values

    sp = shipped_stewart()
    sp = dataclasses.replace(sp, shared=sp.shared.replace(base_cone_deg=45.0, platform_cone_deg=60.0))
    n = max(2, int(round(designs ** 0.5)))
    space = space_from_dict({"sweep": {"geometry.base_radius": {"min": 0.9, "max": 1.2, "count": n},
                                       "geometry.platform_half_angle_deg": {"min": 5.0, "max": 20.0,
                                                                            "count": n}}}, sp)
    say("stewart6 sweep")
    out = {}
    for key, names in (("stewart6_sweep_designs_per_s", ("heave", "roll", "pitch", "rph")),
                       ("stewart6_sweep_default_designs_per_s", None)):
        job = build_job(space, manoeuvres=names)
        values = space.values(0, n * n)
        ev = space.schema.evaluate
        ev(space.base_flat, space.slots, values[:2], job.motions, job.steps)   # compile / load
        times, _ = time_runs(lambda job=job, values=values, ev=ev: ev(space.base_flat, space.slots, values,
                                                                  job.motions, job.steps), n * n, repeats)
        add_entry(Entry(key.removesuffix("_designs_per_s"), "ours",
                         f"stewart6: one design, {job.motions.shape[1]} samples, every limit, excursions + "
                         "envelope", times))
        out[key] = 1.0 / float(np.median(times))
    row = evaluate_values(job, [[sp.base_radius, sp.platform_half_angle_deg]]).to_pylist()[0]  # the file's
    ex = excursions(sp)
    diff = max(abs(row[f"{a}_excursion_{s}"] - ex[a]["excursion"][k]) for a in ex
               for k, s in enumerate(("min", "max")))
    return {"values": out, "agreement": {"stewart6_sweep_excursion_max_diff": diff},
            "failures": [] if diff <= 1e-9 else
            [f"stewart6 sweep: excursions differ from the NumPy search by {diff:.3g}"]}


