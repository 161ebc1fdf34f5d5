"""Robustness: every input the CLI reads, fuzzed; large inputs; threads; the NOC route's
warning near ``tr H = 0``.

The property, for any parameter TOML, trajectory CSV, flight CSV or argument list: the
command ends with exit 0 and complete, valid output, or exit 1 (a check that found
problems) with its report, or exit 2 with exactly one line on stderr starting
``motionbase: error:``, and then no output file at all. Never a traceback, never a partial
file. ``MOTIONBASE_FUZZ=N`` runs about N cases in all instead of the default 475, shared
among the four kinds in the default proportions.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motionbase import MotionBaseModel, Parameters, fast, manoeuvre, noc
from motionbase.cli import main

FUZZ = int(os.environ.get("MOTIONBASE_FUZZ", "0"))
SETTINGS = settings(
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=not FUZZ,
)


_DEFAULT_TOTAL = 150 + 150 + 25 + 150


def cases(default: int) -> settings:
    n = round(FUZZ * default / _DEFAULT_TOTAL) if FUZZ else default
    return settings(SETTINGS, max_examples=max(1, n))


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def check_outcome(code: int, err: str, outputs: list[Path], validate) -> None:
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if not line.startswith("motionbase: warning: ")]
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("motionbase: error: "), err
        assert "np.float64" not in lines[0] and "/tmp/." not in lines[0]  # plain numbers, the user's names
        for path in outputs:
            assert not path.exists(), f"{path} written although the command failed"
        leftovers = [p for path in outputs for p in path.parent.glob(f".{path.name}*")]
        assert not leftovers, leftovers
    else:
        assert code in (0, 1), (code, err)
        assert not lines, err
        validate()


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    rows = list(csv.reader(path.read_text().splitlines()))
    return rows[0], np.array(rows[1:], dtype=float)


# ---------------------------------------------------------------------------
# parameter files
# ---------------------------------------------------------------------------
_KEYS = {
    "gravity": "s",
    "geometry.base_side": "s",
    "geometry.platform_side": "s",
    "geometry.heave_range": 2,
    "geometry.neutral": 3,
    "geometry.singular_cond": "s",
    "platform.mass": "s",
    "platform.com": 3,
    "platform.inertia": (3, 3),
    "legs.lower_mass": "s",
    "legs.lower_com": "s",
    "legs.lower_inertia": (3, 3),
    "legs.upper_mass": "s",
    "legs.upper_com": "s",
    "legs.length_range": 2,
    "legs.force_range": 2,
    "legs.speed_max": "s",
    "legs.diameter": "s",
    "joints.base_cone_deg": "s",
    "joints.platform_cone_deg": "s",
    "cockpit.head": 3,
}
_REASONABLE = {
    "gravity": 9.81,
    "geometry.base_side": 2.0,
    "geometry.platform_side": 1.0,
    "platform.mass": 500.0,
    "legs.lower_mass": 5.0,
    "legs.upper_mass": 5.0,
    "legs.lower_com": 0.4,
    "legs.upper_com": 0.4,
    "geometry.singular_cond": 100.0,
    "legs.speed_max": 0.6,
    "legs.diameter": 0.12,
    "joints.base_cone_deg": 45.0,
    "joints.platform_cone_deg": 55.0,
}

numbers = st.one_of(
    st.floats(min_value=-3.0, max_value=3.0),
    st.floats(min_value=-1e4, max_value=1e4),
    st.just(0.0),
    st.just(float("nan")),
    st.just(float("inf")),
    st.integers(-3, 1000),
)


def toml_value(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


@st.composite
def values_for(draw, key):
    shape = _KEYS.get(key, "s")
    near = _REASONABLE.get(key)
    scalar = st.one_of(
        numbers,
        st.just(near) if near is not None else numbers,
        st.floats(min_value=0.5 * (near or 1), max_value=1.5 * (near or 1)),
    )
    if draw(st.integers(0, 9)) == 0:  # the wrong kind of value
        return draw(st.one_of(st.text(max_size=5), st.booleans(), st.lists(numbers, max_size=4)))
    if shape == "s":
        return draw(scalar)
    if isinstance(shape, int):
        n = shape if draw(st.integers(0, 6)) else draw(st.integers(0, 5))
        return [draw(scalar) for _ in range(n)]
    rows = [[draw(scalar) for _ in range(3)] for _ in range(3)]
    if draw(st.booleans()):
        rows = [[800.0 if i == j else 0.0 for j in range(3)] for i in range(3)]
        rows[0][0] = draw(scalar)
    return rows


@st.composite
def parameter_files(draw) -> str:
    if draw(st.integers(0, 14)) == 0:
        return draw(st.text(max_size=60))  # anything, usually not TOML
    keys = draw(
        st.lists(
            st.sampled_from(sorted(_KEYS) + ["geometry.bogus", "bogus", "legs.lenght_range"]),
            max_size=5,
            unique=True,
        )
    )
    tables: dict[str, dict] = {}
    top = []
    for key in keys:
        section, _, leaf = key.rpartition(".")
        value = draw(values_for(key))
        if section:
            tables.setdefault(section, {})[leaf] = value
        else:
            top.append(f"{leaf} = {toml_value(value)}")
    text = "\n".join(top) + "\n"
    for section, table in tables.items():
        text += f"[{section}]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in table.items())
    return text


@cases(150)
@given(text=parameter_files(), command=st.sampled_from(["forces", "kinematics", "size"]))
def test_fuzz_parameter_files(tmp_path_factory, text, command):
    folder = tmp_path_factory.mktemp("params")
    (folder / "p.toml").write_text(text)
    out = folder / ("out.json" if command == "size" else "out.csv")
    argv = [
        command,
        "--manoeuvre",
        "rph",
        "--samples",
        "7",
        "--params",
        str(folder / "p.toml"),
        "--output",
        str(out),
    ]
    code, _, err = run_cli(argv)

    def valid():
        if command == "size":
            assert json.loads(out.read_text())
        else:
            header, data = read_csv(out)
            assert data.shape == (7, len(header)) and np.isfinite(data).all()

    check_outcome(code, err, [out], valid)


# ---------------------------------------------------------------------------
# trajectory CSVs
# ---------------------------------------------------------------------------
cells = st.one_of(st.floats(-2.0, 2.0).map(repr), st.sampled_from(["", "nan", "inf", "x", "1e400", " 1.2 "]))


@st.composite
def corrupt(draw, lines: list[str]) -> list[str]:
    """One kind of damage to a CSV's lines, or none (about half the files stay clean)."""
    kind = draw(st.integers(0, 9))
    if kind < 5 or len(lines) < 2:
        return lines
    i = draw(st.integers(1, len(lines) - 1))
    cols = lines[i].split(",")
    if kind == 5:
        cols[draw(st.integers(0, len(cols) - 1))] = draw(cells)
    elif kind == 6:
        cols = cols[:-1]
    elif kind == 7:
        cols.append("1.0")
    elif kind == 8:
        lines = lines[: draw(st.integers(0, len(lines)))]
        return lines
    else:
        j, k = sorted(draw(st.lists(st.integers(1, len(lines) - 1), min_size=2, max_size=2)))
        lines[j], lines[k] = lines[k], lines[j]  # time out of order (or a duplicate row)
        return lines
    lines[i] = ",".join(cols)
    return lines


@st.composite
def trajectory_files(draw) -> str:
    kind = draw(st.integers(0, 5))
    n = draw(st.integers(0, 40))
    header = ["t", "h", "phi", "psi"]
    if kind == 1:
        header = draw(st.permutations(header + ["dh", "dphi", "dpsi", "ddh", "ddphi", "ddpsi"]))
    elif kind == 2:
        header = draw(st.lists(st.sampled_from(header + ["q", "T", ""]), min_size=1, max_size=5))
    wide = kind == 3  # poses that may leave the workspace
    t = np.cumsum(draw(st.lists(st.floats(0.005, 0.1), min_size=n, max_size=n))) if n else np.array([])
    lines = [",".join(header)]
    for i in range(n):
        row = []
        for name in header:
            if name == "t":
                row.append(repr(float(t[i])))
            elif name == "h":
                row.append(repr(draw(st.floats(0.9, 1.5) if wide else st.floats(1.15, 1.25))))
            else:
                row.append(repr(draw(st.floats(-0.6, 0.6) if wide else st.floats(-0.1, 0.1))))
        lines.append(",".join(row))
    return "\n".join(draw(corrupt(lines))) + "\n"


@cases(150)
@given(text=trajectory_files(), command=st.sampled_from(["forces", "kinematics", "check"]))
def test_fuzz_trajectory_files(tmp_path_factory, text, command):
    folder = tmp_path_factory.mktemp("traj")
    (folder / "m.csv").write_text(text)
    out = folder / ("out.json" if command == "check" else "out.csv")
    code, _, err = run_cli([command, "--trajectory", str(folder / "m.csv"), "--output", str(out)])

    def valid():
        if command == "check":
            report = json.loads(out.read_text())
            assert isinstance(report, dict)
        else:
            header, data = read_csv(out)
            rows = len([line for line in text.splitlines()[1:] if line.strip()])
            assert data.shape == (rows, len(header)) and np.isfinite(data).all()

    check_outcome(code, err, [out], valid)


# ---------------------------------------------------------------------------
# flight CSVs (motion cueing)
# ---------------------------------------------------------------------------
@st.composite
def flight_files(draw) -> str:
    n = draw(st.integers(0, 60))
    header = ["t", "fx", "fy", "fz", "p", "q", "r"]
    if draw(st.integers(0, 5)) == 0:
        header = draw(st.lists(st.sampled_from(header + ["alt"]), min_size=1, max_size=8))
    dt = draw(st.sampled_from([0.01, 0.01, 0.02, 0.05, 0.0]))
    lines = [",".join(header)]
    for i in range(n):
        row = []
        for name in header:
            if name == "t":
                row.append(repr(i * dt))
            elif name == "fz":
                row.append(repr(draw(st.floats(-30.0, 10.0))))
            elif name in ("fx", "fy"):
                row.append(repr(draw(st.floats(-20.0, 20.0))))
            else:
                row.append(repr(draw(st.floats(-2.0, 2.0))))
        lines.append(",".join(row))
    return "\n".join(draw(corrupt(lines))) + "\n"


@cases(25)
@given(text=flight_files())
def test_fuzz_flight_files(tmp_path_factory, text):
    folder = tmp_path_factory.mktemp("flight")
    (folder / "f.csv").write_text(text)
    out = folder / "platform.csv"
    code, _, err = run_cli(["cue", "--input", str(folder / "f.csv"), "--output", str(out)])

    def valid():
        header, data = read_csv(out)
        assert {"t", "h", "phi", "psi"} <= set(header) and data.shape[0] > 0 and np.isfinite(data).all()

    check_outcome(code, err, [out], valid)


# ---------------------------------------------------------------------------
# argument lists
# ---------------------------------------------------------------------------
_OPTIONS = {
    "kinematics": ["--manoeuvre", "--samples", "--period", "--heave", "--output", "--params"],
    "forces": ["--manoeuvre", "--samples", "--period", "--heave", "--method", "--massless-legs", "--output"],
    "fk": ["--legs", "--rates"],
    "size": ["--manoeuvre", "--samples", "--output"],
    "check": ["--manoeuvre", "--samples", "--output"],
    "workspace": ["--grid", "--neutral", "--output"],
    "flight": ["--list", "--jsbsim", "--rate", "--end", "--output"],
}
_VALUES = st.one_of(
    st.sampled_from(
        [
            "rph",
            "heave",
            "roll",
            "pitch",
            "noc",
            "fast",
            "both",
            "pinocchio",
            "x",
            "",
            "-1",
            "0",
            "1",
            "2",
            "3",
            "1e9",
            "nan",
            "inf",
            "-inf",
            "1.2",
            "0.5",
            "7",
        ]
    ),
    st.floats(-10, 10).map(repr),
    st.integers(-5, 50).map(str),
)


@st.composite
def argument_lists(draw, folder: Path):
    command = draw(st.sampled_from(sorted(_OPTIONS)))
    argv = [command]
    for opt in draw(st.lists(st.sampled_from(_OPTIONS[command] + ["--bogus"]), max_size=5)):
        argv.append(opt)
        if opt == "--output":
            argv.append(str(folder / draw(st.sampled_from(["o.csv", "o.json", "o.txt", "missing/o.csv"]))))
        elif opt in ("--legs", "--rates", "--neutral"):
            argv += [draw(_VALUES) for _ in range(draw(st.sampled_from([3, 3, 3, 2])))]
        elif opt in ("--massless-legs", "--list"):
            pass
        elif opt == "--params":
            argv.append(str(folder / "nope.toml"))
        elif draw(st.integers(0, 10)):
            argv.append(draw(_VALUES))
    if command == "workspace" and "--grid" not in argv:
        argv += ["--grid", "5"]
    return argv


def _grid_small(argv: list[str]) -> bool:
    if "--grid" in argv:
        i = argv.index("--grid")
        try:
            return i + 1 < len(argv) and float(argv[i + 1]) <= 21
        except ValueError:
            return True
    return True


def _samples_small(argv: list[str]) -> bool:
    for opt in ("--samples", "--rate", "--end"):
        if opt in argv:
            i = argv.index(opt)
            try:
                if i + 1 < len(argv) and float(argv[i + 1]) > 1000:
                    return False
            except ValueError:
                pass
    return True


@cases(150)
@given(data=st.data())
def test_fuzz_argument_lists(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("args")
    argv = data.draw(argument_lists(folder))
    if not (_grid_small(argv) and _samples_small(argv)):
        argv = argv[:1] + ["--bogus"]  # keep each case short: large grids are a timing matter
    outputs = [Path(argv[i + 1]) for i, a in enumerate(argv[:-1]) if a == "--output"]
    code, _, err = run_cli(argv)

    def valid():
        for path in outputs:
            if path.exists() and path.suffix == ".json":
                json.loads(path.read_text())
            elif path.exists() and path.suffix == ".csv":
                header, values = read_csv(path)
                assert values.ndim == 2 and values.shape[1] == len(header)

    check_outcome(code, err, outputs, valid)


# ---------------------------------------------------------------------------
# large inputs, messages
# ---------------------------------------------------------------------------
def test_a_manoeuvre_too_large_for_memory_is_refused_with_the_estimate(tmp_path):
    out = tmp_path / "f.csv"
    code, _, err = run_cli(["forces", "--manoeuvre", "rph", "--samples", "100000000", "--output", str(out)])
    assert code == 2 and "needs about 140.0 GB of memory" in err and "use fewer samples" in err
    assert not out.exists()


def test_unwritable_output_names_the_users_file(tmp_path):
    code, _, err = run_cli(["view", "--manoeuvre", "rph", "--samples", "5", "--html", "/proc/x.html"])
    assert code == 2 and "/proc/x.html" in err and "/proc/." not in err


def test_time_errors_show_plain_numbers(tmp_path):
    rows = ["t,h,phi,psi"] + [
        f"{t!r},1.2,0,0" for t in (0.0, 0.1, 0.2, 0.3, 0.4, 0.6000000000000001, 0.5, 0.7)
    ]
    (tmp_path / "m.csv").write_text("\n".join(rows) + "\n")
    code, _, err = run_cli(["forces", "--trajectory", str(tmp_path / "m.csv")])
    assert code == 2
    assert err.strip().endswith("row 7: time 0.5 s is not after the previous time 0.6 s")


# ---------------------------------------------------------------------------
# threads
# ---------------------------------------------------------------------------
def test_compiled_single_sample_functions_release_the_gil_and_are_thread_safe():
    from motionbase.fast import _fk, _forces_one, _task_acc

    for kernel in (_forces_one, _fk, _task_acc):
        assert kernel.targetoptions.get("nogil") is True, kernel
    params = Parameters()
    model = fast.build_model(params)
    traj = manoeuvre("rph", samples=2001)
    from motionbase import inverse_kinematics

    legs = inverse_kinematics(params, traj.x, traj.dx, traj.ddx)
    F = fast.leg_forces_batch(model, traj.x, traj.dx, traj.ddx)

    def work(data, rows):
        out = np.empty((len(rows), 12))
        for j, i in enumerate(rows):
            out[j, :3] = fast.leg_forces(model, data, traj.x[i], traj.dx[i], traj.ddx[i])
            data.x[:], data.valid = traj.x[i], True  # warm start at the true pose (rk4_step used data.x)
            out[j, 3:6] = fast.forward_kinematics_sample(model, data, legs.q[i], legs.dq[i], legs.ddq[i])
            out[j, 6:9] = fast.task_acceleration(model, data, traj.x[i], traj.dx[i], F[i])
            out[j, 9:12] = fast.rk4_step(model, data, traj.x[i], traj.dx[i], F[i], 1e-3)[0]
        return out

    rows = list(range(len(traj))) * 2
    serial = work(model.create_data(), rows)
    results: dict[int, np.ndarray] = {}
    barrier = threading.Barrier(4)

    def thread(k):
        data = model.create_data()
        barrier.wait()
        results[k] = work(data, rows)

    threads = [threading.Thread(target=thread, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        np.testing.assert_array_equal(results[k], serial)
    np.testing.assert_allclose(serial[: len(traj), 6:9], traj.ddx, atol=1e-8)  # and they are right


# ---------------------------------------------------------------------------
# the paper's NOC route near tr H = 0
# ---------------------------------------------------------------------------
def test_noc_warns_near_trace_zero_naming_the_pose_and_its_error_is_real():
    params = Parameters()
    near = np.array([[1.2, 0.0, 0.0], [1.0135, math.radians(23.3), math.radians(-27.6)]])
    zero = np.zeros_like(near)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        noc.leg_forces(params, near[:1], zero[:1], zero[:1])  # level: no warning
    with pytest.warns(
        noc.NOCAccuracyWarning, match=r"sample 1 \(h = 1.0135 m, phi = 23.30 deg, psi = -27.60 deg"
    ):
        f = noc.leg_forces(params, near, zero, zero)
    ref = MotionBaseModel(params).inverse_dynamics(near, zero, zero)
    errs = np.abs(f - ref).max(axis=1)
    assert errs[1] > 1e3 * errs[0]  # the digits it warns about are really lost
    code, _, err = run_cli(["forces", "--manoeuvre", "rph", "--samples", "5"])
    assert code == 0 and "warning" not in err  # the paper's manoeuvres stay far from it


@pytest.mark.parametrize("method", ["noc", "fast", "pinocchio", "both"])
def test_a_degenerate_machine_is_refused_by_every_force_route(tmp_path, method):
    """Found by the long fuzz run: a platform of 1e-121 m passed as a machine and the NOC route
    wrote non-finite forces, the Pinocchio route least-squares forces that balance nothing."""
    (tmp_path / "p.toml").write_text("[geometry]\nplatform_side = 8.948461575352072e-122\n")
    out = tmp_path / "f.csv"
    code, _, err = run_cli(
        [
            "forces",
            "--manoeuvre",
            "rph",
            "--samples",
            "7",
            "--method",
            method,
            "--params",
            str(tmp_path / "p.toml"),
            "--output",
            str(out),
        ]
    )
    assert code == 2 and "singular" in err and not out.exists()
