"""The linearisation case: the plant's linear model by the machines' analytical derivatives against
central differences (issue 48), per call, on both machines."""

from __future__ import annotations

import time

import numpy as np

from ..params import Parameters
from .common import Entry, shipped_example

__all__ = ["section_linearize"]


def _contenders(plant, s: np.ndarray, u: np.ndarray) -> dict:
    """The four timed calls at the operating point ``(s, u)``."""
    from ..control.linear import linearize_plant, plant_matrices, plant_matrices_fd

    return {"analytic": lambda: linearize_plant(plant, s, u),
            "fd": lambda: linearize_plant(plant, s, u, method="fd"),
            "matrices_analytic": lambda: plant_matrices(plant, s, u),
            "matrices_fd": lambda: plant_matrices_fd(plant, s, u)}


def section_linearize(params: Parameters, repeats: int, say, add_entry, short: bool = False) -> dict:
    """``linearize_plant`` by the machine's analytical derivatives (``method="analytic"``) against central
    differences of the compiled right-hand side (``"fd"``), on both machines (the Stewart platform's
    ``examples/stewart.toml`` where this install has it), ideal and hydraulic legs, at a moving operating
    point. The timed runs of the two methods alternate (at least five each), so that a loaded host slows
    both alike. Values: the ratio of the medians (fd / analytic) of ``linearize_plant`` (python-control's
    ``StateSpace`` included) and of its matrices alone (``plant_matrices``), the medians and the ranges
    (µs per call). Agreement: the largest difference of the two ``A, B, C, D``, relative to each row's
    largest entry (at most 1e-6)."""
    from ..control import Plant
    from ..control.linear import plant_matrices, plant_matrices_fd
    from ..machines import room_of

    stewart = shipped_example("stewart.toml")
    machines = {room_of(p).NAME: p for p in (params, stewart) if p is not None}
    values: dict = {} if stewart is not None else {"linearize_stewart6_ideal_analytic_vs_fd": None}
    calls, rounds = (5, repeats) if short else (40, max(repeats, 7))   # short: the asked repeats
    agreement, failures = {}, []
    for name, p in machines.items():
        for act in ("ideal", "hydraulic"):
            plant = Plant(p, act)
            n = plant.n_dof
            s, u = plant.rest_state()
            s[n:2 * n] = 0.05 * np.cos(np.arange(n))                 # moving: not an equilibrium
            worst = 0.0
            for a, b in zip(plant_matrices(plant, s, u), plant_matrices_fd(plant, s, u), strict=True):
                big = np.abs(b).max(axis=1, keepdims=True) + 1e-300
                worst = max(worst, float(np.abs((a - b) / big).max()))
            key = f"linearize_{name}_{act}"
            agreement[f"{key}_analytic_vs_fd_max_rel_diff"] = worst
            if not worst <= 1e-6:
                failures.append(f"{key}: the analytical linear model differs from the finite differences by "
                                f"{worst:.3g} of a row's largest entry")
            say(key)
            fns = _contenders(plant, s, u)
            for fn in fns.values():
                fn()                                                   # warm-up: compilation, caches
            times = {k: [] for k in fns}
            for _ in range(rounds):
                for k, fn in fns.items():
                    start = time.perf_counter()
                    for _ in range(calls):
                        fn()
                    times[k].append((time.perf_counter() - start) / calls)
            for k in ("analytic", "fd"):
                add_entry(Entry(f"{key}_{k}", "ours", f"{name}, {act} legs: linearize_plant(method={k!r}), "
                                                      "per call", np.array(times[k])))
            med = {k: float(np.median(v)) for k, v in times.items()}
            values[f"{key}_analytic_vs_fd"] = med["fd"] / med["analytic"]
            values[f"{key}_matrices_analytic_vs_fd"] = med["matrices_fd"] / med["matrices_analytic"]
            for k in ("analytic", "fd"):
                values[f"{key}_{k}_us"] = 1e6 * med[k]
                values[f"{key}_{k}_us_range"] = [1e6 * float(np.min(times[k])), 1e6 * float(np.max(times[k]))]
    return {"values": values, "agreement": agreement, "failures": failures}
