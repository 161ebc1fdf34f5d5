"""The Stewart platform's compiled kernel, its Machine and the guard on it, against independent
references: the NumPy virtual-power forces over 13 bodies (:func:`stewart6.kinematics.leg_forces`),
Pinocchio's closed chain, the NumPy pose margins (:mod:`stewart6.workspace`), the closed-form IK."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from motionbase.guard import Guard
from motionbase.machines import MachineError, machine_for
from motionbase.machines.stewart6 import fast as SF
from motionbase.machines.stewart6 import inverse_kinematics, jacobian, leg_forces, load_stewart
from motionbase.machines.stewart6.workspace import inside_batch as np_inside
from motionbase.machines.stewart6.workspace import margins_batch

STEWART = Path(__file__).resolve().parents[1] / "examples" / "stewart.toml"
SPAN = np.array([0.25, 0.25, 0.2, 0.35, 0.35, 0.45])


@pytest.fixture(scope="module")
def sp():
    return load_stewart(STEWART)


def _samples(sp, n, seed=0):
    r = np.random.default_rng(seed)
    X = sp.neutral_pose + r.uniform(-1, 1, (n, 6)) * SPAN
    return X, r.normal(0, 0.5, (n, 6)), r.normal(0, 3.0, (n, 6))


def test_fast_forces_match_virtual_power_over_13_bodies(sp):
    X, D, A = _samples(sp, 300)
    f = SF.leg_forces_batch(SF.build_model(sp), X, D, A)
    ref = np.array([leg_forces(sp, X[k], D[k], A[k]) for k in range(len(X))])
    assert np.abs(f - ref).max() < 1e-6 * max(1.0, np.abs(ref).max() / 1e4)
    # the single-sample path (pivoted LU, libm sines) agrees with the batch (Cody-Waite sines)
    m, w, out = SF.build_model(sp), np.empty(SF.WORK_SIZE), np.empty(6)
    for k in range(0, 300, 37):
        SF.leg_forces_sample(m, X[k], D[k], A[k], w, out)
        assert np.abs(out - f[k]).max() < 1e-8


def test_fast_forces_match_pinocchio(sp):
    from motionbase.machines.stewart6.urdf import closed_chain, pinocchio_leg_forces

    X, D, A = _samples(sp, 6, seed=3)
    f = SF.leg_forces_batch(SF.build_model(sp), X, D, A)
    chain = closed_chain(sp)
    for k in range(len(X)):
        ref, check = pinocchio_leg_forces(sp, X[k], D[k], A[k], chain)
        assert check["acceleration"] < 1e-9
        assert np.abs(ref - f[k]).max() < 1e-6


@pytest.mark.parametrize("kind, extra", [("length_range", {}), ("base_cone", {"base_cone_deg": 42.0}),
                                         ("platform_cone", {"platform_cone_deg": 45.0}),
                                         ("interference", {"diameter": 0.0906}),
                                         ("singular", {"singular_cond": 2.4})])
def test_fast_pose_limits_match_numpy_margins(kind, extra):
    """Each limit kind made to bind on part of 4000 random poses: the compiled verdict equals the
    NumPy margins' (poses within 1e-9 of a boundary excluded)."""
    sp = load_stewart(STEWART)
    geometry = {}
    if kind == "interference":   # pairs of legs that come close between their ends
        geometry = {"base_half_angle_deg": 40.0, "platform_half_angle_deg": 5.0}
        extra = {**extra, "length_range": None}
    sp = dataclasses.replace(sp, **geometry, shared=dataclasses.replace(sp.shared, **extra))
    r = np.random.default_rng(7)
    X = sp.neutral_pose + r.uniform(-1, 1, (4000, 6)) * SPAN * 0.4
    got = SF.inside_batch(SF.build_model(sp), SF.build_limits(sp), X)
    margins = margins_batch(sp, X)
    want = np.logical_and.reduce([v >= 0 for v in margins.values()])
    near = np.logical_or.reduce([np.abs(v) < 1e-9 for v in margins.values()])
    binds = np.logical_or.reduce([v < 0 for k, v in margins.items() if k.startswith(kind)])
    assert 0.01 < binds.mean() and 0.05 < want.mean() < 0.99
    assert (got == want)[~near].all()


def test_evaluate_legs_rates_and_bits(sp):
    m = SF.build_model(sp)
    lim = SF.build_limits(sp)
    X, D, A = _samples(sp, 50, seed=5)
    w, J, out = np.empty(SF.WORK_SIZE), np.empty((6, 6)), np.empty(18)
    for k in range(len(X)):
        bad = SF.evaluate(m.theta, lim, X[k], D[k], A[k], J, w, out)
        ik = inverse_kinematics(sp, X[k], D[k])
        np.testing.assert_allclose(out[:6], ik["q"], atol=1e-12)
        np.testing.assert_allclose(J, jacobian(sp, X[k]), atol=1e-12)
        np.testing.assert_allclose(out[6:12], ik["dq"], atol=1e-12)
        f = leg_forces(sp, X[k], D[k], A[k])
        assert bool(bad & 1) == (not np_inside(sp, X[k][None])[0])
        assert bool(bad & 2) == bool(np.abs(ik["dq"]).max() > sp.shared.speed_max)
        lo, hi = sp.shared.force_range
        assert bool(bad & 4) == bool(((f < lo) | (f > hi)).any())


def test_machine_park_and_errors(sp):
    M = machine_for(sp)
    assert M.name == "stewart6" and M.n_dof == 6 and M.n_legs == 6
    assert M.park[2] < M.neutral[2] and np.all(M.park[[0, 1, 3, 4, 5]] == 0)
    # the park pose is the lowest level pose inside the limits tightened by 2 %, to a millimetre
    lim = SF.build_limits(sp, 0.02)
    mdl = SF.build_model(sp)
    assert SF.inside_batch(mdl, lim, M.park[None])[0]
    below = M.park.copy()
    below[2] -= 1e-3
    w, J, out = np.empty(SF.WORK_SIZE), np.empty((6, 6)), np.empty(18)
    assert SF.evaluate(mdl.theta, lim, below, np.zeros(6), np.zeros(6), J, w, out) != 0
    with pytest.raises(ValueError, match="margin"):
        machine_for(sp, 0.7)
    bad = dataclasses.replace(sp, neutral=(0, 0, 1.39, 0, 0, 0))
    with pytest.raises(MachineError, match="neutral"):
        machine_for(bad)


def _check_commands(sp, C):
    """Every command inside every limit, by the NumPy margins, the closed-form IK's leg rates and the
    13-body forces."""
    X, D, A = C[:, :6], C[:, 6:12], C[:, 12:18]
    worst = min(float(v.min()) for v in margins_batch(sp, X).values())
    assert worst >= 0.0, worst
    lo, hi = sp.shared.force_range
    for k in range(0, len(C), 7):
        dq = inverse_kinematics(sp, X[k], D[k])["dq"]
        assert np.abs(dq).max() <= sp.shared.speed_max + 1e-12
        f = leg_forces(sp, X[k], D[k], A[k])
        assert lo - 1e-6 <= f.min() and f.max() <= hi + 1e-6


@pytest.mark.parametrize("accel", [1.0, 5.0])
def test_guard_keeps_every_limit_of_the_stewart_platform_under_hostile_targets(sp, accel):
    """Random targets far outside the machine, then NaN, inf and 1e6: every command inside every
    limit. (Before the guard kept its braking in its own scratch, the Stewart kernel overwrote it
    and 46 % of these ticks left the limits.)"""
    M = machine_for(sp)
    g = Guard(M, 1 / 500, accel_max=np.full(6, accel))
    r = np.random.default_rng(11)
    C = np.empty((4000, 18))
    for k in range(len(C)):
        T = np.zeros(18)
        T[:6] = M.neutral + r.uniform(-1, 1, 6) * np.r_[0.5, 0.5, 0.5, 1.0, 1.0, 1.0]
        if k % 3 == 0:
            T[6:] = r.normal(0, 5.0, 12)
        if k > 3000:
            T[(k % 18)] = (math.nan, math.inf, -math.inf, 1e6)[k % 4]
        C[k] = g.step(T)[:18]
    assert np.isfinite(C).all()
    _check_commands(sp, C)
    # the commands are a motion inside the guard's boxes, by the poses' own differences
    dt = 1 / 500
    acc, jerk = np.diff(C[:, :6], 2, axis=0) / dt ** 2, np.diff(C[:, :6], 3, axis=0) / dt ** 3
    assert np.all(np.abs(acc) <= accel * (1 + 1e-6)) and np.all(np.abs(jerk) <= M.jerk_max * (1 + 1e-6))


def test_cli_forces_fast_and_compare(tmp_path):
    import json

    from motionbase.cli import main
    from motionbase.tables import read_csv_columns

    out = tmp_path / "f.csv"
    assert main(["forces", "--params", str(STEWART), "--manoeuvre", "roll", "--samples", "9",
                 "--method", "fast", "--output", str(out)]) in (0, None)
    cols = read_csv_columns(out)
    sp = load_stewart(STEWART)
    from motionbase.cli._common import machine_manoeuvre as _machine_manoeuvre

    tr = _machine_manoeuvre(sp, "roll", 9, 3.0)
    x, dx, ddx = tr.x, tr.dx, tr.ddx
    ref = np.array([leg_forces(sp, *s) for s in zip(x, dx, ddx, strict=True)])
    np.testing.assert_allclose(np.stack([cols[f"f{i}"] for i in range(1, 7)], 1), ref, atol=1e-6)
    js = tmp_path / "c.json"
    assert main(["compare", "--params", str(STEWART), "--samples", "5", "--output", str(js)]) in (0, None)
    rows = json.loads(js.read_text())
    assert {r["manoeuvre"] for r in rows} == {"heave", "roll", "pitch", "rph"} and len(rows) == 8
    assert all(r["max_diff_N"] < 1e-6 and r["max_diff_fast_N"] < 1e-6 and r["peak_N"] > 1000 for r in rows)
    assert main(["compare", "--params", str(STEWART), "--heave", "1.0"]) == 2


def test_live_driver_runs_the_stewart_platform_through_its_states_and_parks(sp):
    """Engage, run the MPC on a surge pulse and a roll-rate doublet, fade, park: every command inside
    every limit, and the machine at its park pose at the end. (With the parking ramp straight in pose
    coordinates the guard held this machine at its stroke limit, sway 0.17 m, for good.)"""
    from motionbase.cueing.mpc import MPCSettings
    from motionbase.live.driver import Driver

    M = machine_for(sp)
    d = Driver(M, rate=100.0, mpc=MPCSettings())
    out, k_in = [], 0
    for i in range(int(24.0 * d.rate)):
        now = i * d.dt
        while k_in / 60.0 <= min(now, 12.0):
            t = k_in / 60.0
            f = (2.9 if 5 < t < 8 else 0.0, 0.0, -9.81)
            d.feed(math.nan, f, (0.3 if 6 < t < 7 else 0.0, 0.0, 0.0), t)
            k_in += 1
        out.append(d.tick(now)[:18].copy())
    assert [s for _, s in d.transitions] == ["engaging", "running", "fading", "parking", "parked"]
    C = np.array(out)
    np.testing.assert_allclose(C[-1, :6], M.park, atol=1e-9)
    assert np.abs(C[:, 0]).max() > 0.1      # it moved: a surge cue
    _check_commands(sp, C)
    assert d.cueing.failures == 0


def test_cli_live_drives_the_stewart_platform_inside_its_limits(tmp_path):
    """``motionbase live`` with a stewart6 file: a replayed JSBSim take-off drives it (the MPC at
    100 Hz), the log names the pose by the DOF names, and ``motionbase check`` (the NumPy margins,
    the Jacobian's leg rates and the 13-body forces) finds every logged command inside every limit."""
    import subprocess
    import sys

    from motionbase.cli import main
    from motionbase.cueing import run_jsbsim
    from motionbase.cueing.flight import write_flight_csv
    from motionbase.tables import read_csv_columns

    flight = tmp_path / "f.csv"
    write_flight_csv(flight, run_jsbsim("c172_takeoff_climb_turn", rate=60, end=12))
    log = tmp_path / "live.csv"
    p = subprocess.run([sys.executable, "-m", "motionbase", "live", "--params", str(STEWART), "--algorithm",
                        "mpc", "--source", f"replay:{flight}", "--duration", "6", "--engage", "1", "--log",
                        str(log)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "live at 100 Hz" in p.stderr and "parked at heave = " in p.stderr
    import csv

    with open(log, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) > 600 and "q6" in rows[0] and "f6" in rows[0] and rows[-1]["state"] == "parked"
    dofs = ("surge", "sway", "heave", "roll", "pitch", "yaw")
    names = ["t"] + [f"{p}{n}" for p in ("", "d", "dd") for n in dofs]
    motion = tmp_path / "motion.csv"
    with open(motion, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        w.writerows([r[k] for k in names] for r in rows)
    assert read_csv_columns(motion)["sway"].size == len(rows)
    assert main(["check", "--params", str(STEWART), "--trajectory", str(motion)]) == 0
    r = subprocess.run([sys.executable, "-m", "motionbase", "live", "--params", str(STEWART),
                        "--source", f"replay:{flight}", "--algorithm", "mpc", "--rate", "200"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "150 Hz at most" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_sim_sink_flies_the_stewart_platform(tmp_path):
    """``live --output sim`` with a stewart6 file: its hydraulic plant under computed torque, in its own
    process, follows the commands of a replayed flight to a millimetre and a milliradian while running;
    the log names the six DOF and six legs."""
    import subprocess
    import sys

    from motionbase.cueing import run_jsbsim
    from motionbase.cueing.flight import write_flight_csv

    flight = tmp_path / "f.csv"
    write_flight_csv(flight, run_jsbsim("c172_takeoff_climb_turn", rate=60, end=12))
    log = tmp_path / "sim.csv"
    p = subprocess.run([sys.executable, "-m", "motionbase", "live", "--params", str(STEWART), "--source",
                        f"replay:{flight}", "--output", "sim", "--sim-log", str(log), "--duration", "8",
                        "--engage", "1"], capture_output=True, text=True, timeout=180)
    assert p.returncode == 0, p.stderr
    assert "sim: hydraulic legs under computed torque followed" in p.stderr
    assert "mm in surge/sway/heave" in p.stderr and "mrad in roll/pitch/yaw" in p.stderr
    L = np.genfromtxt(log, delimiter=",", names=True)
    dofs = ("surge", "sway", "heave", "roll", "pitch", "yaw")
    assert {"f6", "pa6", "pb6", "yaw_ref"} <= set(L.dtype.names)
    assert L.size > 0.9 * 500 * 9
    err = np.abs(np.stack([L[f"{a}_ref"] - L[a] for a in dofs], -1))
    running = L["state"] == 2
    assert running.sum() > 500
    # heave lags more: with the force loop's default gain the linearised loop has a -4.5 dB shelf in
    # heave from 2.6 to 60 Hz on this machine (measured; the other axes are flat to 60 Hz): 1.3 mm seen
    # while running (the engaging ramp's lag carried in), 3.6 mm on the ramp
    assert np.delete(err[running], 2, axis=1).max() < 1e-3 and err[running, 2].max() < 2.5e-3
    assert err.max() < 6e-3
    assert np.nanmax(L["pa1"]) < 210e5  # below the supply pressure


def test_a_child_sink_reading_other_pose_slots_is_refused(tmp_path):
    """The child tells how many pose coordinates it reads from a datagram; a parent packing another
    number (it once packed three for the Stewart platform: the child read roll as surge rate) stops."""
    from motionbase.live.children import SimSink

    with pytest.raises(OSError, match="reads \\['6'\\] pose coordinates per command, the machine has 3"):
        SimSink(str(STEWART), "ideal", None, n_dof=3)
    sink = SimSink(str(STEWART), "ideal", None, n_dof=6)
    sink.close()


def test_size_of_the_stewart_platform(tmp_path, capsys):
    """``size`` with a stewart6 file: with massless legs each leg is a two-force member, so Pinocchio's
    spherical-joint reaction equals the virtual-power leg force in size; the stroke is the IK's; a
    manoeuvre that leaves the stroke is sized with negative margins, as ``check`` finds it."""
    import json

    from motionbase.cli import main
    from motionbase.cli._common import machine_manoeuvre as _machine_manoeuvre
    from motionbase.sizing import sizing_table_stewart

    sp = load_stewart(STEWART)
    light = dataclasses.replace(sp, shared=sp.shared.with_massless_legs())
    tr = _machine_manoeuvre(light, "roll", 31, 3.0)
    x, dx, ddx = tr.x, tr.dx, tr.ddx
    table = sizing_table_stewart(light, x, dx, ddx)
    f = np.array([leg_forces(light, *s) for s in zip(x, dx, ddx, strict=True)])
    np.testing.assert_allclose(table["joints"]["spherical_N"], np.abs(f).max(axis=0), rtol=1e-9)
    q = np.array([inverse_kinematics(light, p)["q"] for p in x])
    np.testing.assert_allclose([r["stroke_m"] for r in table["legs"]], np.ptp(q, axis=0), atol=1e-12)
    assert table["within_limits"]
    out = tmp_path / "s.json"
    assert main(["size", "--params", str(STEWART), "--manoeuvre", "rph", "--samples", "31",
                 "--output", str(out)]) in (0, None)
    big = json.loads(out.read_text())
    assert not big["within_limits"] and any(v.startswith("length_range leg") for v in big["violated"])
    assert main(["check", "--params", str(STEWART), "--manoeuvre", "rph", "--samples", "31"]) == 1
    assert main(["size", "--params", str(STEWART), "--manoeuvre", "roll", "--samples", "11"]) in (0, None)
    text = capsys.readouterr().out
    assert "peak spherical-joint force" in text and "central" not in text


def test_view_of_the_stewart_platform(tmp_path, capsys):
    """``view --html`` with a stewart6 file: every frame's tree configuration closes the six loops
    (Pinocchio's frame placements: each leg's tip on its platform point), the page is written, also
    with the workspace drawing."""
    from motionbase.cli import main
    from motionbase.pinocchio_model import loop_residual
    from motionbase.viz import StewartVisualizer

    sp = load_stewart(STEWART)
    X, _, _ = _samples(sp, 5, seed=9)
    import meshcat

    class _Null(meshcat.Visualizer):   # no server: the scene is drawn into nothing
        def __init__(self):
            pass

        def __getitem__(self, path):
            return self

        def set_object(self, *a, **k):
            pass

        def set_transform(self, *a, **k):
            pass

        def set_property(self, *a, **k):
            pass

        def delete(self):
            pass

    vis = StewartVisualizer(sp, viewer=_Null())
    Q = vis._tree_configuration(X)
    assert max(float(np.abs(loop_residual(vis._chain, q)).max()) for q in Q) < 1e-12
    alpha, beta, length = vis._leg_angles(Q[0])
    np.testing.assert_allclose(length, inverse_kinematics(sp, X[0])["q"], atol=1e-12)
    page = tmp_path / "v.html"
    assert main(["view", "--params", str(STEWART), "--manoeuvre", "roll", "--samples", "9",
                 "--html", str(page)]) in (0, None)
    assert page.stat().st_size > 100_000
    assert main(["view", "--params", str(STEWART), "--manoeuvre", "roll", "--samples", "9", "--workspace",
                 "--html", str(page)]) in (0, None)
    assert "length_range green" in capsys.readouterr().out
    # the drawing follows the centre: its marker is placed at the pose's surge, sway, heave
    vis.show_workspace(n=9)
    np.testing.assert_allclose(vis._workspace_coordinates(Q[0]), X[0, :3], atol=1e-15)


def test_constant_orientation_workspace_by_the_compiled_check_and_the_excursions():
    """The drawn boundary (NumPy margins on a grid): every point inside by the compiled kernel's check
    (``fast.inside_batch``, other code), each with a grid neighbour it calls outside; the inside run
    along each axis through neutral ends within one grid step of that axis' excursion by bisection."""
    from motionbase.machines.stewart6.workspace import excursions
    from motionbase.viz import constant_orientation_workspace

    sp = load_stewart(STEWART)
    n = 31
    g = constant_orientation_workspace(sp, n)
    x0 = sp.neutral_pose
    model = SF.build_model(sp)
    lim = SF.build_limits(sp)

    def inside(P):
        X = np.concatenate([P, np.broadcast_to(x0[3:], (len(P), 3))], 1)
        return SF.inside_batch(model, lim, X)

    P = g["points"]
    assert len(P) > 200 and inside(P).all()
    steps = np.array([a[1] - a[0] for a in g["axes"]])
    out = np.zeros(len(P), bool)
    for ax in range(3):
        for sgn in (1, -1):
            Q = P.copy()
            Q[:, ax] += sgn * steps[ax]
            out |= ~inside(Q)
    assert out.all()
    ex = excursions(sp)
    centre = [int(np.argmin(np.abs(a - x0[j]))) for j, a in enumerate(g["axes"])]
    for j, name in enumerate(("surge", "sway", "heave")):
        assert abs(g["axes"][j][centre[j]] - x0[j]) < 1e-12
        idx = [slice(c, c + 1) for c in centre]
        idx[j] = slice(None)
        line = g["inside"][tuple(idx)].ravel()
        run = np.flatnonzero(line)
        lo, hi = ex[name]["excursion"]
        assert g["axes"][j][run[0]] - steps[j] <= lo <= g["axes"][j][run[0]] + 1e-12
        assert g["axes"][j][run[-1]] - 1e-12 <= hi <= g["axes"][j][run[-1]] + steps[j]


def test_the_child_sinks_datagram_carries_either_machines_command():
    """The loop's datagram to the viewer and sim processes: pose, rate and acceleration of a 6-DOF
    command in six slots each, a 3-DOF one in the first three of each (unpacked by the struct)."""
    import socket

    from motionbase.live.children import PACKET, _ChildSink

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5)
    for n in (6, 3):
        sink = object.__new__(_ChildSink)
        sink.n_dof, sink._vals, sink.every, sink.dropped = n, np.zeros(18), 1, 0
        sink._buf = bytearray(PACKET.size)
        sink.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sink.sock.connect(rx.getsockname())
        cmd = np.arange(1.0, 6 * n + 1)          # x, dx, ddx, then the legs' q, dq, f
        sink.send(7, 1.25, 2, cmd)
        seq, t, state, *v = PACKET.unpack(rx.recv(1024))
        assert (seq, t, state) == (7, 1.25, 2)
        v = np.array(v)
        for k in range(3):
            np.testing.assert_array_equal(v[6 * k:6 * k + n], cmd[n * k:n * (k + 1)])
            assert not v[6 * k + n:6 * (k + 1)].any()
        sink.sock.close()
    rx.close()


def test_live_view_follows_the_stewart_platform(tmp_path):
    """``live --view`` with a stewart6 file: the viewer process starts (its URL on stderr), follows the
    replayed flight, and the run ends cleanly."""
    import subprocess
    import sys

    from motionbase.cueing import run_jsbsim
    from motionbase.cueing.flight import write_flight_csv

    flight = tmp_path / "f.csv"
    write_flight_csv(flight, run_jsbsim("c172_takeoff_climb_turn", rate=60, end=6))
    p = subprocess.run([sys.executable, "-m", "motionbase", "live", "--params", str(STEWART), "--source",
                        f"replay:{flight}", "--view", "--duration", "4", "--engage", "1"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "viewer at http://127.0.0.1:" in p.stderr and "viewer (meshcat, 30 frames/s)" in p.stderr


def test_a_child_sink_ends_when_its_parent_is_killed(tmp_path):
    """A ``live`` killed outright (SIGKILL: no end datagram) does not leave its viewer process running."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from motionbase.cueing import run_jsbsim
    from motionbase.cueing.flight import write_flight_csv

    flight = tmp_path / "f.csv"
    write_flight_csv(flight, run_jsbsim("c172_takeoff_climb_turn", rate=60, end=6))
    p = subprocess.Popen([sys.executable, "-m", "motionbase", "live", "--params", str(STEWART), "--source",
                          f"replay:{flight}", "--view"], stderr=subprocess.PIPE, text=True)
    try:
        for line in p.stderr:        # the loop runs once the viewer has said where it is
            if "live at" in line:
                break
        kids = [int(pid) for pid in os.listdir("/proc") if pid.isdigit() and _parent_of(int(pid)) == p.pid]
        assert kids, "no child process"
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.2)
    assert not any(_alive(k) for k in kids)


def _parent_of(pid: int) -> int:
    try:
        return int(open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[1])
    except (OSError, ValueError, IndexError):
        return -1


def _alive(pid: int) -> bool:
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
