"""The rotary hexapod cued, viewed and mapped as a user runs it (``examples/rotary.toml``): its parts
``cueing``, ``plan``, ``viewer``, ``actuator`` and the rest of ``workspace`` (``machines/rotary6/``).

A cued flight and a cued drive are judged from what ``cue`` writes alone: the IK of the written poses
(every leg assembled, the crank angles in ``cranks.angle_range``, the transmission angles under
``cranks.transmission_max_deg``), the crank rates against ``cranks.speed_max`` and the motor torques of the
analytic route (Newton-Euler) against ``cranks.torque_range``; ``check`` agrees. The report's
``metrics.json`` is read by the code that reads the other machines' (:mod:`test_cue_report`)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from motionbase.cli import main
from motionbase.cueing.flight import Flight, level_flight, write_flight_csv
from motionbase.machines import load_machine_params, machine_for, machine_model, part
from motionbase.tables import read_csv_columns

ROOT = Path(__file__).resolve().parents[1]
ROTARY = str(ROOT / "examples" / "rotary.toml")
STEWART = str(ROOT / "examples" / "stewart.toml")


@pytest.fixture(scope="module")
def rp():
    return load_machine_params(ROTARY)


@pytest.fixture(scope="module")
def model(rp):
    return machine_model(rp)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A flight (surge, sway and roll pulses and a yaw-rate pulse, 6 s at 50 Hz, as
    :mod:`test_cue_report`'s) and a drive (``drive circle``: a steady 40 m circle)."""
    folder = tmp_path_factory.mktemp("inputs")
    fl = level_flight(6.0, 50.0)
    f, w = fl.f.copy(), fl.omega.copy()
    f[fl.t > 1, 0] += 2.0
    f[(fl.t > 2) & (fl.t < 3), 1] -= 1.5
    w[(fl.t > 3) & (fl.t < 4), 2] += 0.2
    w[(fl.t > 4) & (fl.t < 5), 0] += 0.1
    write_flight_csv(folder / "flight.csv", Flight(fl.t, f, w, "pulses"))
    assert main(["drive", "circle", "--output", str(folder / "drive.csv")]) in (0, None)
    return {"flight": folder / "flight.csv", "drive": folder / "drive.csv"}


_CUED: dict = {}


def _cue(inputs, tmp_path_factory, what: str, algorithm: str, params: str = ROTARY, report: bool = False):
    """``cue`` of ``inputs[what]`` on ``params`` (cached per module run): the motion CSV and the report."""
    key = (what, algorithm, params, report)
    if key not in _CUED:
        folder = tmp_path_factory.mktemp(f"{what}-{algorithm}")
        argv = ["cue", "--params", params, "--input", str(inputs[what]), "--output", str(folder / "m.csv"),
                "--algorithm", algorithm]
        if report:
            argv += ["--report", str(folder / "report")]
        assert main(argv) in (0, None)
        _CUED[key] = (folder / "m.csv", folder / "report")
    return _CUED[key]


def _written(model, path):
    cols = read_csv_columns(path)
    names = model.dof_names
    return tuple(np.column_stack([cols[f"{p}{n}"] for n in names]) for p in ("", "d", "dd"))


# ------------------------------------------------------------------ the cued motion inside every limit
@pytest.mark.parametrize("algorithm", ["classical", pytest.param("mpc", marks=pytest.mark.slow)])
@pytest.mark.parametrize("what", ["flight", "drive"])
def test_the_cued_motion_is_inside_every_limit_by_its_crank_angles_and_torques(
        inputs, tmp_path_factory, capsys, rp, model, what, algorithm):
    from motionbase.machines.rotary6.kinematics import transmission_angles

    motion, _ = _cue(inputs, tmp_path_factory, what, algorithm)
    x, dx, ddx = _written(model, motion)
    assert x.shape[1] == 6 and x.shape[0] > 100
    assert np.abs(x[-1] - rp.neutral_pose).max() < 1e-9       # washed out back to neutral
    ik = model.inverse_kinematics(x, dx, ddx)               # every leg assembles (else AssemblyError)
    lo, hi = rp.angle_range
    assert lo < ik.q.min() and ik.q.max() < hi
    assert np.abs(ik.dq).max() < rp.speed_max
    tau = model.leg_forces(x, dx, ddx, route="analytic")    # Newton-Euler, body by body
    t_lo, t_hi = rp.torque_range
    assert t_lo < tau.min() and tau.max() < t_hi
    assert np.degrees(transmission_angles(rp, x)).max() < rp.transmission_max_deg
    h_lo, h_hi = rp.heave_range
    assert h_lo <= x[:, 2].min() and x[:, 2].max() <= h_hi
    assert np.abs(x[:, 3:5]).max() < math.pi / 2
    assert np.all(model.condition(x) < rp.shared.singular_cond)
    # the motion moved the machine: the cranks turned and the motors worked
    assert np.ptp(ik.q, axis=0).max() > 0.05 and np.ptp(tau, axis=0).max() > 5.0
    capsys.readouterr()
    assert main(["check", "--params", ROTARY, "--trajectory", str(motion)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("within limits:") and "torque_range" in out and "transmission" in out


# ------------------------------------------------------------------------------ the report
def test_the_report_is_read_by_the_code_that_reads_every_machines(inputs, tmp_path_factory, capsys, rp):
    from test_cue_report import FILES, GUARD, _read

    _, rep = _cue(inputs, tmp_path_factory, "flight", "classical", report=True)
    out = capsys.readouterr().out
    _, ref = _cue(inputs, tmp_path_factory, "flight", "classical", STEWART, report=True)
    mine, theirs = _read(rep), _read(ref)
    assert {p.name for p in rep.iterdir()} == FILES
    assert all((rep / f).stat().st_size > 10_000 for f in FILES if f.endswith(".png"))
    for k in ("keys", "channel_keys", "limiter", "leg_force_keys"):
        assert mine[k] == theirs[k], k
    assert mine["machine"] == "rotary6" and mine["legs"] == 6
    assert list(mine["axes"]) == ["surge", "sway", "heave", "roll", "pitch", "yaw"]
    assert set(mine["guard"]) == GUARD and mine["within"] == (True, True)
    assert mine["total"] < mine["still"] and mine["unrendered"] == {}
    force, speed, legs = mine["peaks"]
    assert force == pytest.approx(legs) and 0 < force < rp.torque_range[1] and 0 < speed < rp.speed_max
    m = json.loads((rep / "metrics.json").read_text())
    # the legs' entries are the cranks' and the motors': said so, as the other machines say theirs
    assert m["actuator"] == {"coordinate": "crank angle", "coordinate_unit": "rad", "rate_unit": "rad/s",
                             "force": "motor torque", "force_unit": "N m"}
    assert json.loads((ref / "metrics.json").read_text())["actuator"]["force_unit"] == "N"
    assert m["leg_forces"]["force_range"] == list(rp.torque_range)
    assert {"transmission leg 1", "angle_range leg 1", "torque_range leg 1", "speed_max leg 1"} <= \
        set(m["limit_share_used"])
    # the summary line names the motors' torque and the cranks' speed in their units
    line = next(s for s in out.splitlines() if s.startswith("largest share"))
    assert " N m, peak crank speed " in line and "peak motor torque" in line and line.rstrip().endswith("yes")
    assert "rad/s" in line


def test_the_comparison_names_the_motors_torque_and_the_cranks_speed(inputs, tmp_path, capsys, rp):
    from motionbase.cueing.compare import actuator_columns

    assert actuator_columns(load_machine_params(STEWART)) == ("peak force kN", "peak leg speed m/s", 1e-3)
    assert main(["cue", "--params", ROTARY, "--input", str(inputs["flight"]), "--compare", "classical",
                 "--report", str(tmp_path)]) in (0, None)
    head = capsys.readouterr().out.splitlines()[1]
    assert "peak torque N m" in head and "peak crank speed rad/s" in head and "kN" not in head
    import csv

    rows = {r["algorithm"]: r for r in csv.DictReader((tmp_path / "comparison.csv").open())}
    metrics = json.loads((tmp_path / "comparison.json").read_text())["algorithms"]
    assert float(rows["classical"]["peak torque N m"]) == pytest.approx(
        metrics["classical"]["peak_leg_force_N"], rel=1e-5)
    assert 0 < float(rows["classical"]["peak crank speed rad/s"]) < rp.speed_max


def test_the_cueing_part_answers_the_interface(rp):
    cp = part(rp, "cueing")
    ref = part("stewart6", "cueing")
    assert set(cp.__all__) == set(ref.__all__)
    assert cp.AXES == tuple(machine_for(rp).dof_names) and cp.UNRENDERED == {}
    cp.check_neutral(rp)
    with pytest.raises(ValueError, match="outside the workspace"):
        cp.check_neutral(rp.replace(neutral=(0.0, 0.0, 0.47, 0.0, 0.0, 0.21)))
    x = np.tile(rp.neutral_pose, (3, 1))
    x[1, 3], x[2, 0] = 0.1, 0.5                                   # the last pose: no leg assembles
    z = np.zeros_like(x)
    m = cp.margins(rp, x, z, z)
    assert m["M"].shape == (3, len(m["names"])) and m["q"].shape == m["dq"].shape == m["f"].shape == (3, 6)
    assert m["names"][:m["pose"]] == list(part(rp, "workspace").margins_batch(rp, x[:1]))
    assert all(n.startswith(("speed_max", "torque_range")) for n in m["names"][m["pose"]:])
    np.testing.assert_allclose(m["f"][:2], machine_model(rp).leg_forces(x[:2], route="analytic"), atol=1e-9)
    assert np.isnan(m["f"][2]).all() and np.isnan(m["q"][2]).any()
    assert (m["M"][:2] >= 0).all() and (m["M"][2] < 0).any()
    ex = cp.excursions(rp)
    assert list(ex) == list(cp.AXES)
    lo, hi = ex["yaw"]["excursion"]
    assert lo < 0 < hi and all(isinstance(s, str) for s in ex["yaw"]["limited_by"])
    assert cp.leg_limits(rp) == {"length_range": rp.angle_range, "force_range": rp.torque_range,
                                 "speed_max": rp.speed_max}


def test_every_room_names_its_actuators_with_the_same_interface():
    names = set(part("rph3", "actuator").__all__)
    for room in ("stewart6", "rotary6"):
        act = part(room, "actuator")
        assert set(act.__all__) == names
        assert set(act.LIMITS) == {"length_range", "force_range", "speed_max"}
    act = part("rotary6", "actuator")
    assert (act.FORCE_UNIT, act.COORDINATE_UNIT, act.RATE_UNIT) == ("N m", "rad", "rad/s")
    assert act.TABLE == "cranks"
    assert act.LIMITS["force_range"] == "torque_range" and act.LIMITS["length_range"] == "angle_range"
    assert act.COORDINATE_SHOWN == ("deg", pytest.approx(180 / math.pi))


# ------------------------------------------------------------------------------ the optimal cueing's plan
def test_the_plan_region_is_inside_every_pose_limit_but_the_crank_angles(rp):
    from motionbase.cueing.mpc import plant_for
    from motionbase.machines.rotary6 import fast
    from motionbase.machines.rotary6.workspace import inside_batch

    plan = part(rp, "plan")
    assert set(plan.__all__) == set(part("stewart6", "plan").__all__)
    assert plan.LIVE_RATE_HZ <= plan.LIVE_RATE_MAX_HZ and plan.LIVE_RATE_WHY
    reg = plan.certified_region(rp)
    x0 = rp.neutral_pose
    assert reg.contains(x0[None], x0)[0]
    # poses of the region's surface and inside it (the certification's own points are a grid and its rays)
    rng = np.random.default_rng(7)
    y = rng.standard_normal((20000, 6))
    y /= np.maximum(np.abs(y).max(axis=1), np.abs(y).sum(axis=1) / reg.corner)[:, None]
    y *= rng.uniform(0.3, 1.0, (y.shape[0], 1)) ** (1 / 6)
    X = x0 + y * np.where(y > 0, reg.box_hi - x0, x0 - reg.box_lo)
    assert reg.contains(X, x0, 1e-9).all()
    assert inside_batch(rp.replace(angle_range=None), X).all()
    lim = machine_for(rp).limits(0.02).copy()
    lim[fast._TLO], lim[fast._THI] = -np.inf, np.inf
    assert fast.inside_batch(fast.build_model(rp), lim, X).all()   # the guard's margin kept too
    # it reaches most of each axis' excursion alone
    ex = part(rp, "workspace").excursions(rp)
    for j, a in enumerate(ex):
        lo, hi = ex[a]["excursion"]
        assert reg.box_hi[j] - x0[j] > 0.4 * (hi - x0[j]) and x0[j] - reg.box_lo[j] > 0.4 * (x0[j] - lo), a
    p = plant_for(rp)
    assert (p.n, p.legs) == (6, 6) and p.stroke[0] > rp.angle_range[0] and p.stroke[1] < rp.angle_range[1]
    assert p.vmax == pytest.approx(0.98 * rp.speed_max)
    assert p.force_range == pytest.approx((0.96 * rp.torque_range[0], 0.96 * rp.torque_range[1]))
    x = x0 + np.array([0.01, -0.02, 0.01, 0.03, -0.02, 0.04])
    v = np.array([0.1, 0.0, -0.05, 0.2, 0.1, -0.1])
    f0, A = p.force_map(x, v)
    a = np.array([1.0, -2.0, 0.5, 3.0, -1.0, 2.0])
    np.testing.assert_allclose(f0 + A @ a, machine_model(rp).leg_forces(x, v, a, route="analytic"),
                               atol=1e-8)
    np.testing.assert_allclose(p.speed_jacobian(x), machine_model(rp).jacobian(x), atol=1e-12)
    np.testing.assert_allclose(p.lengths(x), machine_model(rp).inverse_kinematics(x).q, atol=1e-12)


def test_live_takes_its_rate_from_the_plan(rp):
    from motionbase.cli.live import _plan

    assert _plan(rp) is part(rp, "plan") and _plan(rp).LIVE_RATE_HZ == 100.0


# ------------------------------------------------------------------------------ the workspace part
def test_the_workspace_part_offers_every_name_of_the_interface(rp):
    from motionbase.machines.rotary6.dynamics import motor_torques

    ws = part(rp, "workspace")
    wanted = set(part("rph3", "workspace").__all__) - {"workspace_model"}
    assert wanted <= set(ws.__all__) and all(hasattr(ws, n) for n in wanted)
    assert ws.AXES == tuple(machine_for(rp).dof_names) and ws.AXIS_UNITS == ("m",) * 3 + ("rad",) * 3
    assert ws.characteristic_length(rp) == rp.platform_radius
    x0 = rp.neutral_pose
    X = np.array([x0, x0 + [0, 0, 0, 0.0, 0.0, 0.21], x0 + [0.3, 0, 0, 0, 0, 0], x0 + [0, 0, 0.1, 0, 0, 0]])
    kinds = ws.binding_kinds(rp, X)
    assert kinds[0] == -1 and [ws.LIMIT_KINDS[k] for k in kinds[1:]] == \
        ["transmission", "assembly", "heave_range"]
    det = ws.singular_determinant(rp, X)
    assert np.sign(det[0]) == ws.branch_sign(rp) and np.isnan(det[2])
    np.testing.assert_allclose(ws.static_forces(rp, X[:2]), motor_torques(rp, X[:2]), atol=1e-12)
    env = ws.envelope(rp)
    assert list(env) == list(ws.AXES)
    assert env["heave"]["acceleration"][0] < 0 < env["heave"]["acceleration"][1]
    # at the ends of the heave acceleration interval a motor reaches its torque limit
    a = np.zeros(6)
    a[2] = env["heave"]["acceleration"][1]
    tau = motor_torques(rp, x0, np.zeros(6), a)
    assert np.isclose(np.abs(tau).max(), rp.torque_range[1], rtol=1e-9)
    hit = ws.nearest_singularity(rp, directions=200)
    if hit is not None:   # none meets one before a leg stops assembling, with the example's geometry
        d = ws.singular_determinant(rp, np.array(hit["pose"])[None])[0]
        assert abs(d) < 1e-6 and hit["distance_m"] > 0


def test_workspace_plots_are_the_machines_own(tmp_path, capsys):
    assert main(["workspace", "--params", ROTARY, "--plots", str(tmp_path)]) in (0, None)
    out = capsys.readouterr().out
    assert "transmission leg" in out and "wrote 3 figures" in out
    for name in ("roll_pitch_binding", "surge_sway_binding", "heave_yaw_binding"):
        assert (tmp_path / f"{name}.png").stat().st_size > 20_000


# ------------------------------------------------------------------------------ the viewer
def test_the_viewer_scene_closes_every_loop_and_draws_the_cranks_and_rods(rp):
    import pinocchio as pin

    from motionbase.pinocchio_model import loop_residual

    v = part(rp, "viewer")
    assert set(v.__all__) == set(part("stewart6", "viewer").__all__)
    assert v.WORKSPACE_OUTLINE == "translations" and 0 < v.SIZE < 1
    sc = v.scene(rp)
    assert sc.dof_names == tuple(machine_for(rp).dof_names) and sc.base_points.shape == (6, 3)
    rng = np.random.default_rng(3)
    X = rp.neutral_pose + rng.uniform(-1, 1, (40, 6)) * [0.04, 0.04, 0.03, 0.08, 0.08, 0.08]
    X = X[part(rp, "workspace").inside_batch(rp, X)]
    Q = sc.tree_configuration(X)
    assert Q.shape == (len(X), sc.model.nq) and len(X) > 10
    assert max(float(np.abs(loop_residual(sc.chain, q)).max()) for q in Q) < 1e-9
    np.testing.assert_allclose(np.array([sc.workspace_coordinates(q) for q in Q]), X[:, :3], atol=1e-12)
    # the legs' arrows run along the line from each pivot to its rod's platform joint
    from motionbase.machines.rotary6.kinematics import inverse_kinematics

    for q, x in zip(Q[:5], X[:5], strict=True):
        alpha, beta, length = sc.leg_angles(q)
        tips = sc.base_points + length[:, None] * sc.leg_axes(alpha, beta)
        np.testing.assert_allclose(tips, inverse_kinematics(rp, x)["A"], atol=1e-12)
    # the URDF draws each crank's arm, each rod, each motor and its pedestal as a cylinder (and the discs)
    visuals = re.findall(r"<visual>.*?</visual>", sc.urdf, re.S)
    assert sum("<cylinder" in v for v in visuals) == 2 + 6 * 4
    geom = pin.buildGeomFromUrdfString(sc.model, sc.urdf, pin.GeometryType.VISUAL)
    assert geom.ngeoms == len(visuals)


def test_the_view_legend_names_torques(tmp_path, capsys):
    page = tmp_path / "roll.html"
    assert main(["view", "--params", ROTARY, "--manoeuvre", "roll", "--samples", "21", "--html",
                 str(page)]) in (0, None)
    out = capsys.readouterr().out
    assert "red raising the tip, blue lowering the tip" in out and " N m = 0.3 m" in out
    assert page.stat().st_size > 100_000


@pytest.mark.browser
def test_the_rotary_hexapod_in_headless_chromium(tmp_path):
    """The page draws the platform (orange) and the cranks (blue) and moves them with the roll."""
    from browser import _chrome, _frame, _open_animation

    page = tmp_path / "roll.html"
    assert main(["view", "--params", ROTARY, "--manoeuvre", "roll", "--samples", "31", "--html",
                 str(page)]) in (0, None)
    browser = _chrome()
    try:
        _open_animation(browser, page)
        start, quarter = _frame(browser, 0.0), _frame(browser, 0.75)
    finally:
        browser.quit()

    def orange(img):
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        return (r > 0.35) & (r > 1.4 * g) & (g > 1.5 * b) & (g > 0.15)

    def crank_blue(img):   # the arms' (0.2, 0.4, 0.8), lit; not the sky's gradient (checked on the frame)
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        return (b > 0.45) & (b > 1.6 * g) & (g > 1.5 * r) & (r < 0.25)

    for img in (start, quarter):
        assert orange(img).sum() > 5000 and crank_blue(img).sum() > 100
    assert (np.abs(start - quarter).max(-1) > 0.1).mean() > 0.01   # the roll moved the platform


# ------------------------------------------------------------------------------ live, from JSBSim and a game
def _judge_live_log(log, rp, model):
    """A rotary hexapod's ``live --log`` judged from the log alone: engaged, ran and parked, no override, the
    logged crank angles the closed-form IK's of the logged poses (every leg assembled), crank rates and
    Newton-Euler motor torques inside the file's limits, the transmission angles under theirs. Returns the
    log's columns, the poses and which rows ran."""
    import csv

    from motionbase.machines.rotary6.kinematics import transmission_angles

    with open(log, newline="") as fh:
        rows = list(csv.DictReader(fh))
    cols = {k: [r[k] for r in rows] for k in rows[0]}
    names = model.dof_names
    x, dx, ddx = (np.column_stack([np.asarray(cols[f"{pre}{n}"], float) for n in names])
                  for pre in ("", "d", "dd"))
    states = list(dict.fromkeys(s for s in cols["state"] if s != "parked"))   # parked while it waits
    assert states[:2] == ["engaging", "running"] and cols["state"][-1] == "parked", states
    assert "override" not in set(cols["guard"])
    ik = model.inverse_kinematics(x, dx, ddx)
    logged = np.column_stack([np.asarray(cols[f"q{i}"], float) for i in range(1, 7)])
    np.testing.assert_allclose(logged, ik.q, atol=1e-9)
    lo, hi = rp.angle_range
    assert lo < ik.q.min() and ik.q.max() < hi and np.abs(ik.dq).max() < rp.speed_max
    tau = model.leg_forces(x, dx, ddx, route="analytic")
    assert rp.torque_range[0] < tau.min() and tau.max() < rp.torque_range[1]
    assert np.degrees(transmission_angles(rp, x)).max() < rp.transmission_max_deg
    running = np.asarray(cols["state"]) == "running"
    # the cueing fit's criterion (tests/test_cueing_fit.py): the guard a net, limiting or braking at most
    # 1 % of the running ticks
    acted = np.isin(np.asarray(cols["guard"])[running], ("limited", "braked")).mean()
    print(f"guard limited or braked {acted:.2%} of {running.sum()} running ticks")
    assert acted <= 0.01, acted
    return cols, x, running


@pytest.fixture(scope="module", params=["example", "family"])
def live_machine(request, tmp_path_factory, rp, model):
    """The machine a live test drives: examples/rotary.toml, and a member of the cueing fit's seeded
    family (test_cueing_fit.rotary_family: radii, crank and rod lengths within 20 % of the example's)."""
    if request.param == "example":
        return ROTARY, rp, model
    from test_cueing_fit import rotary_family

    from motionbase.machines import load_machine_params, machine_model

    path = rotary_family(np.random.default_rng(52), tmp_path_factory.mktemp("family"), 0)
    params = load_machine_params(path)
    return str(path), params, machine_model(params)


def test_a_jsbsim_flight_drives_the_rotary_hexapod_live(tmp_path, live_machine):
    """``live --source jsbsim:`` on the rotary hexapod (15 s of the take-off, the virtual clock), judged from
    its log alone (:func:`_judge_live_log`), and the platform pitched nose up as the aircraft accelerates
    down the runway (the cue's sign)."""
    import subprocess
    import sys

    path, rp, model = live_machine
    log = tmp_path / "live.csv"
    argv = ["live", "--source", "jsbsim:c172_takeoff_climb_turn", "--params", path, "--duration", "15",
            "--engage", "1", "--log", str(log), "--quiet", "--realtime", "off"]
    p = subprocess.run([sys.executable, "-m", "motionbase", *argv], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    _, x, running = _judge_live_log(log, rp, model)
    assert running.sum() > 500 * 8
    assert x[running, 4].min() < -0.005   # nose up (pitch < 0 in the platform's axes) on the take-off run


def test_a_game_drives_the_rotary_hexapod_live(tmp_path, live_machine):
    """A car as a game sends it: ``motionbase drive circle --send forza:`` (the right-hand 40 m circle at
    12 m/s, Forza's Data Out at 60 Hz, wall-clock paced) into ``live --source forza:`` on the rotary
    hexapod. Judged from the log alone (:func:`_judge_live_log`); every datagram taken; through the
    circle's last 5 s the platform rolled left side down (roll < 0, the driver pressed outward as the spec's
    cockpit axes say)."""
    import subprocess
    import sys

    from livetools import free_port

    path, rp, model = live_machine
    port = free_port()
    log = tmp_path / "forza.csv"
    argv = ["live", "--source", f"forza:127.0.0.1:{port}", "--params", path, "--engage", "1",
            "--park-after", "1", "--log", str(log), "--quiet", "--realtime", "off"]
    live = subprocess.Popen([sys.executable, "-m", "motionbase", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        said = ""
        while "live at " not in said:
            line = live.stderr.readline()
            assert line, f"live ended before it listened: {said}"
            said += line
        d = subprocess.run([sys.executable, "-m", "motionbase", "drive", "circle", "--send",
                            f"forza:127.0.0.1:{port}"], capture_output=True, text=True, timeout=120)
        assert d.returncode == 0, d.stderr
        import time

        time.sleep(4.0)   # the fade and the park after the stream stops
    finally:
        live.send_signal(2)
        _, err = live.communicate(timeout=60)
    assert live.returncode == 0, err
    assert "840 packets received, 840 taken, 0 dropped" in err, err
    cols, x, running = _judge_live_log(log, rp, model)
    t = np.asarray(cols["t"], float)
    k = np.flatnonzero(running)
    last = k[t[k] > t[k[-1]] - 5.0]
    assert x[last, 3].max() < -0.02, x[last, 3].max()
