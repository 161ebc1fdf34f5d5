"""The sweep section: designs per second on one core, and on one and two Dask workers."""

from __future__ import annotations

import numpy as np

from ..params import Parameters
from .common import SPEC_LIMITS, Entry, time_runs

__all__ = ["section_sweep", "sweep_scaling"]

def _sweep_space(params: Parameters, n_side: int = 40, n_com: int = 25):
    from ..sweep.space import space_from_dict

    given = {k: (np.array(v) if isinstance(v, tuple) else v) for k, v in SPEC_LIMITS.items()
             if getattr(params, k) is None}
    base = params.replace(**given)
    return space_from_dict({"sweep": {"geometry.base_side": {"min": 1.7, "max": 2.4, "count": n_side},
                                      "platform.com[2]": {"min": 0.0, "max": 0.6, "count": n_com}}}, base)


def section_sweep(params: Parameters, repeats: int, say, add_entry, designs: int) -> dict:
    """Designs per second of the sweep kernel on one core (the spec's example limits, so every
    check runs), what bounds it (the motion pass against the excursions), and the agreement
    of one row with the single-design calls."""
    from ..sweep.kernels import _motion_soa, evaluate
    from ..sweep.table import build_job, evaluate_range
    from ..workspace import build_workspace, excursions
    from ..workspace.envelope import EXCURSION_STEP

    space = _sweep_space(params)
    job = build_job(space)
    values = space.values(0, designs)
    base, slots = space.base_flat, space.slots
    evaluate(base, slots, values[:2], job.motions, EXCURSION_STEP)  # compile / load
    say("sweep")
    times, _ = time_runs(lambda: evaluate(base, slots, values, job.motions, EXCURSION_STEP), designs, repeats)
    add_entry(Entry("sweep_design", "ours", f"one design: {job.motions.shape[1]} samples, every limit, "
                     "excursions + envelope", times))
    per_design = float(np.median(times))
    ws = build_workspace(space.parameters(values[0]))
    W = np.empty((25, job.motions.shape[1]))
    lim = ws.lim.copy()
    t_motion, _ = time_runs(lambda: _motion_soa(ws.theta, lim, job.motions, W), 1, repeats)
    t_exc, ex = time_runs(lambda: excursions(ws), 1, repeats)
    row = evaluate_range(job, 0, 1).to_pylist()[0]
    diff = max(abs(row[f"{a}_excursion_{s}"] - ex[a]["excursion"][k]) for a in ("heave", "roll", "pitch")
               for k, s in enumerate(("min", "max")))
    return {"values": {"sweep_designs_per_s": 1.0 / per_design,
                       "sweep_motion_pass_us": float(np.median(t_motion)) * 1e6,
                       "sweep_excursions_us": float(np.median(t_exc)) * 1e6},
            "agreement": {"sweep_excursion_max_diff": diff},
            "failures": [] if diff <= 1e-9 else
            [f"sweep: excursions differ from the library's by {diff:.3g}"]}




def sweep_scaling(params: Parameters, say, repeats: int = 3, designs: int = 16_000) -> dict:
    """A sweep of ``designs`` designs (a grid of base sides and centres of mass) on an in-process
    cluster of one and of two workers (not pinned), from end to end: tasks, the rows as tables, the
    Parquet parts; the median rate of ``repeats`` runs each (one run moves by 10-15 % with the
    machine's load)."""
    import tempfile

    from ..sweep.engine import cluster, run_sweep
    from ..sweep.table import build_job

    side = max(2, int(round((designs / 0.625) ** 0.5)))   # 160 x 100 for 16,000
    job = build_job(_sweep_space(params, side, max(2, int(round(0.625 * side)))))
    rate = {}
    for n in (1, 2):
        say(f"sweep on {n} worker(s)")
        with tempfile.TemporaryDirectory() as folder, cluster(workers=n) as client:
            warm = build_job(_sweep_space(params, 4, 5))
            run_sweep(warm, f"{folder}/warm", client, chunk=1)  # every worker loads the kernels
            runs = [run_sweep(job, f"{folder}/r{k}", client, chunk=1000).designs_per_s
                    for k in range(repeats)]
        rate[n] = float(np.median(runs))
    return {"sweep_local_1_worker_designs_per_s": rate[1], "sweep_local_2_workers_designs_per_s": rate[2],
            "sweep_scaling_2_workers": rate[2] / rate[1]}


