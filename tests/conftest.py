import fcntl
import os
import pickle
from pathlib import Path

# one BLAS thread per process, set before NumPy loads: the suite runs one process per core (xdist) and
# more in subprocesses, and OpenBLAS's own threads on top of them spin against each other (under the
# suite's load a 1,500 x 84 least squares took 20-1,500 ms instead of 7 ms); subprocesses inherit it
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from motionbase.params import Parameters  # noqa: E402


@pytest.fixture(scope="session")
def params() -> Parameters:
    return Parameters()


@pytest.fixture(scope="session")
def other_params() -> Parameters:
    """A deliberately different machine: other sizes, masses, inertias, centres of mass."""
    return Parameters(
        gravity=9.7,
        base_side=2.6,
        platform_side=1.3,
        heave_range=np.array([1.1, 1.6]),
        platform_mass=730.0,
        platform_com=np.array([0.05, -0.12, 0.25]),
        platform_inertia=np.array([[600.0, 12.0, -8.0], [12.0, 900.0, 5.0], [-8.0, 5.0, 1100.0]]),
        lower_mass=7.5,
        lower_com=0.35,
        lower_inertia=np.array([[2.0, 0.01, 0.0], [0.01, 2.2, 0.03], [0.0, 0.03, 0.4]]),
        upper_mass=3.0,
        upper_com=0.25,
        upper_inertia=np.array([[1.2, 0.0, 0.02], [0.0, 1.1, 0.0], [0.02, 0.0, 0.2]]),
    )


def shared(tmp_path_factory, name: str, make):
    """``make()`` computed once for the whole run, however many pytest-xdist workers ask for it: the
    first to ask computes it under a file lock in the run's shared temporary folder, the others read
    its pickle (for inputs that are costly to make and the same for everyone, e.g. the vehicle model's
    manoeuvres)."""
    root = tmp_path_factory.getbasetemp()
    root = root.parent if root.name.startswith("popen-gw") else root
    path = root / f"shared-{name}.pickle"
    with open(root / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.exists():
            return pickle.loads(path.read_bytes())
        value = make()
        path.write_bytes(pickle.dumps(value))
        return value


@pytest.fixture(scope="session")
def drives(tmp_path_factory):
    """The vehicle model's three manoeuvres (CommonRoad's multi-body model, 10 s of CPU to make)."""
    from motionbase.cueing.vehicle import drive

    return shared(tmp_path_factory, "drives", lambda: {m: drive(m) for m in ("braking", "circle",
                                                                             "lane-change")})


def random_poses(rng: np.random.Generator, n: int, params: Parameters, angle: float = 0.6):
    lo, hi = params.heave_range
    return np.column_stack([rng.uniform(lo, hi, n), rng.uniform(-angle, angle, (n, 2))])


def flight_with(duration: float = 40.0, rate: float = 100.0, **channels):
    """Level flight with channels (``fx .. fz``, ``p .. r``) replaced by functions of time (aircraft axes)."""
    from motionbase.cueing import Flight
    from motionbase.cueing.flight import level_flight

    fl = level_flight(duration, rate)
    f, w = fl.f.copy(), fl.omega.copy()
    for j, name in enumerate(("fx", "fy", "fz")):
        if name in channels:
            f[:, j] = channels[name](fl.t)
    for j, name in enumerate(("p", "q", "r")):
        if name in channels:
            w[:, j] = channels[name](fl.t)
    return Flight(fl.t, f, w, "test")


# the quick loop (README: pytest -m "not slow"): the tests listed in tests/slow.txt, those that took more
# than 3 s on the reference host, are marked slow; regenerate the list with scripts/slow_tests.py from a
# run with --durations=0
_SLOW = Path(__file__).with_name("slow.txt")


def pytest_collection_modifyitems(config, items):
    lines = _SLOW.read_text().splitlines() if _SLOW.exists() else []
    slow = {line.split("#")[0].strip() for line in lines}
    for item in items:
        if item.nodeid in slow or item.nodeid.split("[")[0] in slow:
            item.add_marker(pytest.mark.slow)
