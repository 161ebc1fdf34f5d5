"""The package as a user gets it: ``python -m build`` makes a wheel and an sdist; the wheel,
installed with its dependencies into a fresh virtual environment (not editable, no source
tree on the path, run from an empty folder), runs the command line. The installer is uv (``uv pip
install``: the same wheel metadata resolved as pip resolves it, 13 s from a cold cache where pip takes
77 s from a warm one on the reference host), in a venv made by this Python."""

from __future__ import annotations

import re
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

import motionbase

ROOT = Path(__file__).resolve().parents[1]


def test_one_version_in_one_place():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "version" not in project and "version" in project["dynamic"]
    hits = [p for p in (ROOT / "src").rglob("*.py") if re.search(r"__version__\s*=", p.read_text())]
    assert hits == [ROOT / "src" / "motionbase" / "__init__.py"]
    assert re.fullmatch(r"\d+\.\d+\.\d+", motionbase.__version__)


@pytest.fixture(scope="module")
def dist(tmp_path_factory):
    """The wheel and the sdist, built once for the run (whichever xdist worker asks first)."""
    from conftest import shared

    def build():
        out = tmp_path_factory.mktemp("dist")
        res = subprocess.run(
            [sys.executable, "-m", "build", "--installer", "uv", "--outdir", str(out), str(ROOT)],
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert res.returncode == 0, res.stderr[-3000:]
        return out

    return shared(tmp_path_factory, "dist", build)


def test_build_gives_a_wheel_and_an_sdist_with_the_data(dist):
    v = motionbase.__version__
    wheel, sdist = dist / f"motionbase-{v}-py3-none-any.whl", dist / f"motionbase-{v}.tar.gz"
    assert wheel.exists() and sdist.exists()
    names = zipfile.ZipFile(wheel).namelist()
    for need in (
        "motionbase/data/flights/c172_takeoff_climb_turn.xml",
        "motionbase/sweep/engine.py",
        "motionbase/cli/__main__.py",
        "motionbase/__main__.py",
    ):
        assert need in names, need
    assert not [n for n in names if n.startswith(("tests/", "docs/"))]
    meta = zipfile.ZipFile(wheel).read(f"motionbase-{v}.dist-info/METADATA").decode()
    for dep in ("dask[distributed]", "pyarrow", "optuna", "numba", "pin", "jsbsim", "control"):
        assert re.search(rf"^Requires-Dist: {re.escape(dep)}(?![\w-])", meta, re.M), dep
    # the core needs the dynamics' packages only; each capability's come with its extra
    for dep in ("numba", "pin", "scipy", "meshcat"):
        assert re.search(rf"^Requires-Dist: {dep}[^;\n]*$", meta, re.M), dep
    for dep, extra in (("jsbsim", "cueing"), ("pyserial", "live"), ("pyarrow", "sweep"),
                       ("commonroad-vehicle-models", "drive"), ("control", "control")):
        assert re.search(rf"^Requires-Dist: {dep}\b.*extra == \"{extra}\"", meta, re.M), dep
    with tarfile.open(sdist) as tar:
        members = tar.getnames()
    assert f"motionbase-{v}/pyproject.toml" in members and f"motionbase-{v}/tests/test_cli.py" in members


def test_the_wheel_in_a_fresh_environment_runs_the_cli(dist, tmp_path):
    """The core install (no extra): none of the capabilities' packages; the dynamics by both routes,
    the URDF, the paper's study and the viewer's page work; a command whose extra is missing exits 2
    naming it."""
    v = motionbase.__version__
    env_dir = tmp_path / "fresh"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True, timeout=300)
    py, cli = env_dir / "bin" / "python", env_dir / "bin" / "motionbase"
    res = subprocess.run(
        [sys.executable, "-m", "uv", "pip", "install", "-q", "--python", str(py),
         str(dist / f"motionbase-{v}-py3-none-any.whl")],
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    work = tmp_path / "work"
    work.mkdir()

    def run(*args):
        r = subprocess.run(
            [*args],
            cwd=work,
            capture_output=True,
            text=True,
            timeout=900,
            env={"PATH": f"{env_dir / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)},
        )
        assert r.returncode == 0, f"{args}: {r.stderr[-3000:]}"
        return r.stdout

    listed = subprocess.run([sys.executable, "-m", "uv", "pip", "list", "--python", str(py)],
                            capture_output=True, text=True, timeout=300).stdout.lower()
    for heavy in ("jsbsim", "dask", "distributed", "optuna", "pyarrow", "commonroad-vehicle-models",
                  "control"):
        assert not re.search(rf"^{heavy}\s", listed, re.M), heavy
    where = run(str(py), "-c", "import motionbase, sys; print(motionbase.__file__); print(sys.path)")
    assert where.splitlines()[0].startswith(str(env_dir))  # the installed copy, not the source tree
    assert str(ROOT) not in where
    assert run(str(cli), "--version").strip() == f"motionbase {v}"
    assert run(str(py), "-m", "motionbase", "--version").strip() == f"motionbase {v}"
    both = run(str(cli), "forces", "--manoeuvre", "rph", "--samples", "5", "--method", "both")
    assert len(both.strip().splitlines()) >= 5
    for argv, extra in ((["live", "--source", "udp-json:5999"], "live"),
                        (["flight", "--jsbsim", "c172_takeoff_climb_turn", "--output", "f.csv"], "cueing"),
                        (["sweep", "--space", "s.toml", "--output", "r.parquet"], "sweep")):
        r = subprocess.run([str(cli), *argv], cwd=work, capture_output=True, text=True, timeout=300,
                           env={"PATH": f"{env_dir / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)})
        assert r.returncode == 2 and f'pip install "motionbase[{extra}]"' in r.stderr, (argv, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    run(str(cli), "urdf", "--out", "model")
    assert (work / "model" / "motionbase.urdf").stat().st_size > 1000
    run(str(cli), "paper", "--out", "paper")
    figures = {p.stem for p in (work / "paper").glob("fig*.png")}
    assert figures >= {"fig3_legs", "fig4_alpha", "fig5_beta", "fig6_forces", "fig7_leg_mass", "fig8_com"}
    assert "conclusion" in (work / "paper" / "report.md").read_text().lower()
    run(str(cli), "view", "--manoeuvre", "rph", "--samples", "31", "--html", "rph.html")
    page = (work / "rph.html").read_text()
    assert page.startswith("<!DOCTYPE html>") or "<html" in page[:500]
