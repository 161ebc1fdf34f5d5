import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motionbase import noc
from motionbase.cli import KINEMATICS_COLUMNS, main
from motionbase.kinematics import inverse_kinematics
from motionbase.params import Parameters
from motionbase.tables import read_csv_columns
from motionbase.trajectory import dof_manoeuvres, join, manoeuvre


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_kinematics_csv_and_json(tmp_path, capsys):
    f = tmp_path / "k.csv"
    assert run(capsys, "kinematics", "--manoeuvre", "rph", "--samples", "11", "--output", str(f))[0] == 0
    cols = read_csv_columns(f)
    assert tuple(cols) == KINEMATICS_COLUMNS
    ref = inverse_kinematics(Parameters(), manoeuvre("rph", samples=11).x)
    np.testing.assert_array_equal(cols["q2"], ref.q[:, 1])
    g = tmp_path / "k.json"
    assert run(capsys, "kinematics", "--manoeuvre", "roll", "--samples", "5", "--output", str(g))[0] == 0
    data = json.loads(g.read_text())
    assert list(data) == list(KINEMATICS_COLUMNS) and len(data["t"]) == 5
    code, out, _ = run(capsys, "kinematics", "--manoeuvre", "pitch", "--samples", "3")
    assert code == 0 and out.splitlines()[0].split()[:3] == ["t[s]", "h[m]", "phi[rad]"]


def test_fk_prints_the_pose(capsys):
    x = np.array([1.25, 0.1, -0.2])
    k = inverse_kinematics(Parameters(), x, np.array([0.1, 0.2, 0.3]))
    legs, rates = map(repr, k.q[0].tolist()), map(repr, k.dq[0].tolist())
    code, out, _ = run(capsys, "fk", "--legs", *legs, "--rates", *rates)
    assert code == 0
    got = json.loads(out)
    np.testing.assert_allclose([got["h"], got["phi"], got["psi"]], x, atol=1e-12)
    np.testing.assert_allclose([got["dh"], got["dphi"], got["dpsi"]], [0.1, 0.2, 0.3], atol=1e-10)


@pytest.mark.parametrize("method", ["noc", "pinocchio", "both", "fast"])
def test_forces_methods(tmp_path, capsys, method):
    f = tmp_path / "f.csv"
    code, _, _ = run(capsys, "forces", "--manoeuvre", "rph", "--samples", "21", "--method", method,
                     "--output", str(f))
    assert code == 0
    cols = read_csv_columns(f)
    ref = noc.leg_forces(Parameters(), manoeuvre("rph", samples=21))
    key = "f1" if method != "both" else "f1_noc"
    np.testing.assert_allclose(cols[key], ref[:, 0], rtol=1e-12)
    if method == "both":
        assert np.abs(cols["df3"]).max() < 1e-6


def test_massless_legs_option(tmp_path, capsys):
    f = tmp_path / "f.csv"
    assert run(capsys, "forces", "--manoeuvre", "heave", "--samples", "5", "--massless-legs",
               "--output", str(f))[0] == 0
    ref = noc.leg_forces(Parameters().with_massless_legs(), manoeuvre("heave", samples=5))
    np.testing.assert_allclose(read_csv_columns(f)["f2"], ref[:, 1], rtol=1e-12)


BAD_CALLS = [
    (["forces", "--manoeuvre", "yaw"], "invalid choice"),
    (["forces", "--manoeuvre", "roll", "--heave", "2.0"], "outside the heave range"),
    (["forces", "--manoeuvre", "roll", "--samples", "1"], "--samples"),
    (["forces", "--manoeuvre", "roll", "--params", "/nonexistent.toml"], "not found"),
    (["fk", "--legs", "0.1", "0.1", "0.1"], "no assembly"),
    (["fk", "--legs", "1", "2"], "three legs"),
    (["kinematics", "--manoeuvre", "rph", "--output", "/nonexistent/dir/k.csv"], "does not exist"),
    (["kinematics", "--manoeuvre", "rph", "--output", "k.txt"], "*.csv or *.json"),
    (["nonsense"], "invalid choice"),
]


@pytest.mark.parametrize(("argv", "message"), BAD_CALLS)
def test_user_mistakes_exit_2_with_one_line(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_bad_params_file_names_the_key(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text("[platform]\nmass = -3.0\n")
    code, _, err = run(capsys, "forces", "--manoeuvre", "rph", "--params", str(f))
    assert code == 2 and "platform.mass" in err


def test_failed_run_writes_no_file(tmp_path, capsys):
    f = tmp_path / "f.csv"
    assert run(capsys, "forces", "--manoeuvre", "roll", "--heave", "3", "--output", str(f))[0] == 2
    assert not f.exists() and not list(tmp_path.iterdir())


def test_console_script_and_noc_without_pinocchio():
    r = subprocess.run([sys.executable, "-m", "motionbase.cli", "fk", "--legs", "1.3", "1.3", "1.3"],
                       capture_output=True, text=True, check=True)
    assert json.loads(r.stdout)["phi"] == pytest.approx(0.0, abs=1e-12)
    code = "import sys, motionbase.noc; assert 'pinocchio' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_compare_reports_agreement(capsys, tmp_path):
    f = tmp_path / "c.json"
    assert run(capsys, "compare", "--samples", "31", "--output", str(f))[0] == 0
    rows = json.loads(f.read_text())
    assert len(rows) == 8 and max(r["max_diff_N"] for r in rows) < 1e-6


def test_urdf_command_writes_the_checked_in_files(tmp_path, capsys):
    from pathlib import Path

    assert run(capsys, "urdf", "--out", str(tmp_path))[0] == 0
    repo = Path(__file__).resolve().parents[1] / "urdf"
    for name in ("motionbase.urdf", "motionbase.closures.toml"):
        assert (tmp_path / name).read_bytes() == (repo / name).read_bytes()


def _subparsers():
    import argparse

    from motionbase.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def test_every_option_of_every_command_has_help():
    parser, commands = _subparsers()
    assert not (parser.description or "").lower().startswith("the motionbase command: a thin layer")
    missing = []
    for name, p in commands.items():
        for a in p._actions:
            if a.help is None and a.dest != "help":
                missing.append(f"{name} {'/'.join(a.option_strings) or a.dest}")
    assert not missing, missing


def test_american_spelling_and_a_misspelt_option(capsys):
    code, out, _ = run(capsys, "kinematics", "--maneuver", "heave", "--samples", "3")
    assert code == 0 and len(out.splitlines()) == 4
    code, _, err = run(capsys, "kinematics", "--manoeuver", "heave")
    assert code == 2 and ("did you mean --manoeuvre" in err or "did you mean --maneuver" in err)
    assert err.count("\n") == 1


@pytest.mark.parametrize("argv", [
    ["kinematics", "--manoeuvre", "rph", "--samples", "41"],
    ["forces", "--manoeuvre", "rph", "--method", "both", "--samples", "41"],
    ["forces", "--manoeuvre", "roll", "--method", "fast", "--samples", "41"],
    ["forces", "--manoeuvre", "pitch", "--method", "pinocchio", "--samples", "41"],
    ["compare", "--samples", "21"],
    ["size", "--manoeuvre", "rph", "--samples", "41"],
])
def test_stdout_tables_split_into_their_header_fields(capsys, argv):
    """Every row of every stdout table splits by white space into as many fields as its header
    (tables are blocks of lines up to a blank line; prose lines after a blank are not tables)."""
    code, out, _ = run(capsys, *argv)
    assert code == 0
    block = out.split("\n\n")[0].strip("\n").splitlines()
    n = len(block[0].split())
    assert len(block) > 3 and all(len(line.split()) == n for line in block), block[:3]


FILE_OUTPUTS = [  # (argv with {out}, the output name): every command that writes a file
    (["kinematics", "--manoeuvre", "rph", "--output", "{out}"], "k.csv"),
    (["forces", "--manoeuvre", "rph", "--method", "both", "--output", "{out}"], "f.csv"),
    (["size", "--manoeuvre", "rph", "--output", "{out}"], "s.json"),
    (["compare", "--output", "{out}"], "c.json"),
    (["check", "--manoeuvre", "rph", "--output", "{out}"], "c.json"),
    (["workspace", "--output", "{out}"], "w.json"),
    (["flight", "--jsbsim", "c172_takeoff_climb_turn", "--output", "{out}"], "fl.csv"),
    (["cue", "--jsbsim", "c172_takeoff_climb_turn", "--output", "{out}"], "p.csv"),
    (["track", "--manoeuvre", "rph", "--output", "{out}"], "t.csv"),
    (["excite", "--output", "{out}"], "e.csv"),
    (["identify", "--data", "missing.csv", "--output", "{out}"], "i.toml"),
    (["optimize", "--space", "examples/space.toml", "--objective", "peak_force", "--output", "{out}"],
     "best.toml"),
    (["live", "--source", "udp-json:5990", "--duration", "1", "--log", "{out}"], "l.csv"),
    (["bench", "--output", "{out}"], "b.json"),
]


@pytest.mark.parametrize(("argv", "name"), FILE_OUTPUTS, ids=[a[0] for a, _ in FILE_OUTPUTS])
def test_an_output_that_is_a_folder_fails_before_any_work(tmp_path, capsys, monkeypatch, argv, name):
    """A folder given as the output file: exit 2 with the up-front check's message (the only place
    it is written: the command did not compute first), nothing else written."""
    import shutil
    from pathlib import Path

    shutil.copytree(Path(__file__).resolve().parents[1] / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    (tmp_path / name).mkdir()
    before = sorted(p.name for p in tmp_path.iterdir())
    code = main([a.replace("{out}", name) for a in argv])
    err = capsys.readouterr().err
    assert code == 2 and "must be a file, and this is a folder" in err and err.count("\n") == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_paper_interrupted_leaves_nothing(tmp_path, monkeypatch):
    import motionbase.study as study

    real = study._figures

    def interrupted(res, out):
        real(res, out)
        raise KeyboardInterrupt

    monkeypatch.setattr(study, "_figures", interrupted)
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--quiet"]) == 130
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_compile_runs_every_compiled_capability(capsys):
    """motionbase compile: every capability of each machine once (its kernels built or loaded)."""
    from motionbase.cli import main

    assert main(["compile"]) in (0, None)
    out = capsys.readouterr().out
    assert "rph3: every kernel ready" in out and "stewart6: every kernel ready" in out
    assert main(["compile", "--machine", "nope"]) == 2
    assert main(["compile", "--jobs", "0"]) == 2


def test_compile_in_two_processes_runs_every_part_once(capsys):
    """--jobs 2: each part of each machine once, in spawned processes; the parts that load the
    kernels the paper's machine's parts compile are queued after every other part."""
    from motionbase.cli import main
    from motionbase.compile import _REUSING, MACHINES, part_names

    assert main(["compile", "--jobs", "2"]) in (0, None)
    out = capsys.readouterr()
    ended = [line.strip() for line in out.err.splitlines() if line.startswith("  ")]
    want = sorted(f"{m}: {p}" for m in MACHINES for p in part_names(m))
    assert sorted(line.rsplit(" (", 1)[0] for line in ended) == want
    assert "rph3: every kernel ready" in out.out and "on 2 processes" in out.out
    # a reusing part starts only after every other part has been taken: at most one other (the
    # other process's last) ends after it
    order = [tuple(line.rsplit(" (", 1)[0].split(": ", 1)) for line in ended]
    first_reuse = min(i for i, mp in enumerate(order) if mp in _REUSING)
    assert sum(mp not in _REUSING for mp in order[first_reuse:]) <= 1


# ---------------------------------------------------------------------------- every machine's manoeuvres
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _sized(params, *args, **kwargs):
    from motionbase.cli._common import manoeuvre_room

    return dof_manoeuvres(manoeuvre_room(params), *args, **kwargs)


def _machine_files() -> list[str]:
    """The shipped files that describe a machine (the others are sweeps' spaces and cueing settings)."""
    from motionbase.machines import load_machine_params
    from motionbase.params import ParameterError

    files = []
    for f in sorted(EXAMPLES.glob("*.toml")):
        try:
            load_machine_params(f)
        except ParameterError:
            continue
        files.append(str(f))
    return files


def test_the_shipped_machine_files_are_the_three_examples():
    assert [Path(f).name for f in _machine_files()] == ["limits.toml", "rotary.toml", "stewart.toml"]


@pytest.mark.parametrize("params", [None, *_machine_files()], ids=lambda p: Path(p).name if p else "default")
def test_check_all_passes_on_every_shipped_machine_and_reports_each(capsys, params):
    from motionbase.machines import load_machine_params, room_of

    code, out, err = run(capsys, "check", "--manoeuvre", "all", *(["--params", params] if params else []))
    assert code == 0, out + err
    names = room_of(load_machine_params(params)).DOF_NAMES
    for name in names:
        assert f"\nwithin limits: 301 samples of {name} (" in "\n" + out
        assert any(line.startswith(f"{name}: ") and "80 % of the way" in line and " T = " in line
                   for line in out.splitlines())
    assert out.strip().splitlines()[-1] == f"all: {len(names)} of {len(names)} DOF manoeuvres within limits"


def test_the_papers_rph_still_breaks_the_teaching_limits_while_all_passes():
    """README: ``check --params examples/limits.toml --manoeuvre rph`` exits 1 (platform cones of legs 1
    and 3); the DOF manoeuvres sized to that machine pass. As the console script runs them."""
    limits = str(EXAMPLES / "limits.toml")

    def status(*argv):
        return subprocess.run([sys.executable, "-m", "motionbase.cli", "check", *argv], capture_output=True,
                              text=True)

    rph = status("--manoeuvre", "rph", "--params", limits)
    assert rph.returncode == 1 and "platform_cone leg 1" in rph.stdout and "platform_cone leg 3" in rph.stdout
    every = status("--manoeuvre", "all", "--params", limits)
    assert every.returncode == 0 and "all: 3 of 3 DOF manoeuvres within limits" in every.stdout, every.stderr


def test_check_all_exits_1_if_one_fails_and_writes_each_result(tmp_path, capsys):
    out = tmp_path / "c.json"
    code, text, _ = run(capsys, "check", "--manoeuvre", "all", "--period", "1", "--output", str(out))
    assert code == 1
    assert "acceleration_max phi" in text and "T = 1 s (as given)" in text
    last = text.strip().splitlines()[-1]
    assert last.startswith("all: ") and "violated along" in last and "phi" in last
    data = json.loads(out.read_text())
    assert data["motion"] == "all" and data["within_limits"] is False
    assert [m["motion"] for m in data["manoeuvres"]] == ["h", "phi", "psi"]
    assert all(m["sizing"]["period_s"] == 1.0 and m["sizing"]["extent"] == 0.8 for m in data["manoeuvres"])
    assert not data["manoeuvres"][1]["within_limits"]
    # one DOF manoeuvre: the result as for any motion, with its sizing
    assert run(capsys, "check", "--manoeuvre", "h", "--output", str(out))[0] == 0
    one = json.loads(out.read_text())
    assert one["motion"] == "h" and one["within_limits"]
    assert one["sizing"]["period_set_by"] == "the 3 s minimum"


@pytest.mark.parametrize(("argv", "message"), [
    (["forces", "--manoeuvre", "rol"], "did you mean roll?"),
    (["check", "--manoeuvre", "alll"], "did you mean all?"),
    (["check", "--manoeuvre", "surge"], "the paper's machine (rph3) has no surge axis"),
    (["kinematics", "--manoeuvre", "yaw"], "its manoeuvres: heave, roll, pitch, rph, h, phi, psi, all"),
    (["size", "--manoeuvre", "phi", "--params", str(EXAMPLES / "stewart.toml")], "did you mean roll?"),
    (["view", "--manoeuvre", "Yaw", "--params", str(EXAMPLES / "stewart.toml")], "did you mean yaw?"),
    (["check", "--manoeuvre", "h", "--heave", "1.1"], "--heave: only for the paper's machine's"),
    (["check", "--manoeuvre", "heave", "--heave", "1.1", "--params", str(EXAMPLES / "stewart.toml")],
     "--heave: only for"),
    (["check", "--manoeuvre", "rph", "--extent", "0.5"], "--extent: only for the DOF manoeuvres"),
    (["check", "--manoeuvre", "all", "--extent", "0"], "--extent must be a fraction in (0, 1]"),
    (["check", "--manoeuvre", "phi", "--period", "-2"], "--period must be > 0"),
])
def test_a_manoeuvre_the_machine_has_not_exits_2_in_one_line(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 2 and message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err



@pytest.mark.parametrize(("argv", "message"), [
    (["live", "--source", "Forza:5300"], "(did you mean forza:5300?)"),
    (["live", "--source", "pcars:5606"], "(did you mean pcars2:5606?)"),
    (["drive", "lane-change", "--send", "Forza:5300"], "(did you mean forza:5300?)"),
    (["drive", "lane-change", "--send", "F1:20777"], "(did you mean f1:20777?)"),
    (["telemetry", "check", "--source", "Forza:5300"], "(did you mean forza?)"),
])
def test_a_protocol_name_misspelt_gets_did_you_mean(capsys, argv, message):
    """A protocol's name as a player writes it (capitalised, cut short): exit 2, one line naming the
    protocol meant, before anything opens."""
    code, _, err = run(capsys, *argv)
    assert code == 2 and message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err

def test_every_motion_command_takes_the_dof_manoeuvres(tmp_path, capsys):
    from motionbase.sizing import sizing_table

    k = tmp_path / "k.csv"
    assert run(capsys, "kinematics", "--manoeuvre", "all", "--samples", "11", "--output", str(k))[0] == 0
    cols = read_csv_columns(k)
    ref = join([m.trajectory for m in _sized(Parameters(), samples=11)])
    assert cols["t"].size == 31 and np.all(np.diff(cols["t"]) > 0)
    np.testing.assert_allclose(cols["t"], ref.t, rtol=1e-12)
    np.testing.assert_allclose(cols["q1"], inverse_kinematics(Parameters(), ref.x).q[:, 0], rtol=1e-12)
    f = tmp_path / "f.csv"
    assert run(capsys, "forces", "--manoeuvre", "psi", "--samples", "9", "--output", str(f))[0] == 0
    psi = _sized(Parameters(), ["psi"], samples=9)[0].trajectory
    np.testing.assert_allclose(read_csv_columns(f)["f3"], noc.leg_forces(Parameters(), psi)[:, 2], rtol=1e-9)
    s = tmp_path / "s.json"
    limits = str(EXAMPLES / "limits.toml")
    assert run(capsys, "size", "--manoeuvre", "all", "--samples", "31", "--params", limits,
               "--output", str(s))[0] == 0
    assert json.loads(s.read_text())["within_limits"] is True
    from motionbase.params import load_params

    p = load_params(limits)
    table = sizing_table(p, join([m.trajectory for m in _sized(p, samples=31)]))
    assert json.loads(s.read_text())["legs"] == json.loads(json.dumps(table["legs"]))
    html = tmp_path / "v.html"
    assert run(capsys, "view", "--manoeuvre", "phi", "--samples", "7", "--html", str(html))[0] == 0
    assert html.stat().st_size > 10_000


def test_a_command_that_compiles_on_first_use_says_so_once(capsys):
    """numba's own compile events drive the notice: a function compiled inside it (a fresh one, so numba
    compiles it) makes one line on stderr when the compile time passes the threshold, none below it."""
    import time

    import numba as nb

    from motionbase.cli import _CompileNotice

    def fresh():
        @nb.njit(cache=False)
        def f(x):
            return x * 2.0 + 1.0

        return f

    with _CompileNotice("cue", after=0.0) as notice:
        fresh()(1.0)
        time.sleep(0.6)   # the watcher looks every 0.25 s
    err = capsys.readouterr().err
    assert notice.said and err.count("compiling its kernels on first use") == 1 and err.startswith(
        "motionbase: cue: ")
    with _CompileNotice("cue", after=100.0) as notice:
        fresh()(1.0)
        time.sleep(0.6)
    assert not notice.said and capsys.readouterr().err == ""


def test_a_command_rate_too_low_for_a_machine_is_refused(capsys):
    """``cue`` and ``live`` below 10 Hz: one line naming --rate and the least rate, exit 2, before any
    work (the shaper's and the guard's tracking law lowers its bandwidth on long ticks, but a machine is
    not driven at 3 Hz)."""
    for argv in (["cue", "--jsbsim", "c172_takeoff_climb_turn", "--rate", "3", "--output", "x.csv"],
                 ["live", "--test", "roll", "--rate", "5"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "--rate" in err and "at least 10 Hz" in err
