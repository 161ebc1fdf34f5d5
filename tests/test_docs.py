"""The documentation cannot rot: the conventions page against the code's defaults, every
Python and shell example of the pages and the README run as written, the tutorial
notebook executed from a clean kernel.

An example is a fenced ``python``, ``sh`` or ``bash`` block. The blocks of one page run in
order in one fresh folder (holding a copy of ``examples/``), so a later block may use what
an earlier one wrote, as a reader would. A block preceded by
``<!-- example: skip (reason) -->`` is not run; the reason is required.
"""

from __future__ import annotations

import inspect
import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from motionbase import Parameters
from motionbase.params import LEG_ANGLES, params_from_dict
from motionbase.trajectory import manoeuvre
from motionbase.workspace.limits import LIMIT_NAMES

ROOT = Path(__file__).resolve().parents[1]
MODEL = (ROOT / "docs" / "model.md").read_text()
# every user page: the reference, the tutorials and the how-to guides (the development notes keep the
# record of earlier code as it was, and are not run)
PAGES = [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").rglob("*.md") if "notes" not in p.parts)]
_FENCE = re.compile(
    r"(?:<!-- example: skip(?P<skip>[^>]*)-->\n)?```(?P<lang>python|sh|bash)\n(?P<code>.*?)\n```", re.S
)


def examples(page: Path) -> list[tuple[str, str, str | None]]:
    """(language, code, skip reason or None) of each example block of ``page``, in order."""
    out = []
    for m in _FENCE.finditer(page.read_text()):
        skip = m.group("skip")
        out.append((m.group("lang"), m.group("code"), None if skip is None else skip.strip(" ()")))
    return out


# ---------------------------------------------------------------------------
# the conventions page
# ---------------------------------------------------------------------------
def _numbers(text: str) -> list[float]:
    return [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", text)]


def _row(body: str) -> list[str]:
    line = next(line for line in MODEL.splitlines() if line.startswith(f"| {body}"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_model_page_states_the_code_defaults():
    p = Parameters()
    assert re.search(r"g = 9\.81 m/s\^2", MODEL) and p.gravity == 9.81
    angles = re.search(r"theta_i = (\d+)°, (\d+)°, (\d+)°", MODEL).groups()
    np.testing.assert_allclose(np.deg2rad([float(a) for a in angles]), LEG_ANGLES)
    assert float(re.search(r"base side `s_b = ([\d.]+) m`", MODEL).group(1)) == p.base_side
    assert float(re.search(r"platform side `s_p = ([\d.]+) m`", MODEL).group(1)) == p.platform_side
    _, mass, com, inertia = _row("moving platform")
    assert _numbers(mass) == [p.platform_mass]
    assert _numbers(com) == list(p.platform_com)
    assert _numbers(inertia.split("kg")[0]) == list(np.diag(p.platform_inertia))
    assert np.count_nonzero(p.platform_inertia) == 3
    for body, m, l1, inertia in (
        ("lower link", p.lower_mass, p.lower_com, p.lower_inertia),
        ("upper link", p.upper_mass, p.upper_com, p.upper_inertia),
    ):
        _, mass, com, inert = _row(body)
        assert _numbers(mass) == [m] and _numbers(com)[0] == l1
        if "same as" not in inert:
            assert _numbers(inert.split("kg")[0]) == list(inertia.ravel())
    np.testing.assert_array_equal(p.lower_inertia, p.upper_inertia)
    lo, span = _numbers(re.search(r"heave: `h = ([\d.]+) \+ ([\d.]+) c\(t\)`", MODEL).group(0))[:2]
    assert (lo, lo + span) == tuple(p.heave_range)
    defaults = inspect.signature(manoeuvre).parameters
    assert f"(default {defaults['period'].default:g} s)" in MODEL
    assert "`h = 1.2 m` (mid-stroke)" in MODEL and defaults["heave"].default == 1.2
    assert "(pi/6)" in MODEL and defaults["amplitude"].default == math.pi / 6
    head = _numbers(re.search(r"head = \[([^\]]+)\]", MODEL).group(1))
    assert head == list(p.head)
    assert int(re.search(r"singular_cond = (\d+)", MODEL).group(1)) == p.singular_cond
    assert "`s_p/sqrt(3)`" in MODEL and p.characteristic_length == pytest.approx(
        p.platform_side / math.sqrt(3)
    )


def test_model_page_limits_example_is_a_valid_parameter_file_and_names_every_limit():
    block = re.search(r"## Limits.*?```toml\n(.*?)```", MODEL, re.S).group(1)
    p = params_from_dict(tomllib.loads(block))
    from motionbase.bench import SPEC_LIMITS

    for key, value in SPEC_LIMITS.items():
        np.testing.assert_array_equal(getattr(p, key), value)
    names = re.search(r"Names of limits in messages and reports:(.*?)\n- |\n## ", MODEL, re.S)
    text = MODEL[MODEL.index("Names of limits") :]
    generics = (
        "heave_range",
        "attitude_range",
        "length_range leg N",
        "base_cone leg N",
        "platform_cone leg N",
        "interference legs N-M",
        "singular",
        "speed_max leg N",
        "force_range leg N",
    )
    for generic in generics:
        assert f"`{generic}`" in text, generic
    assert names is not None
    patterns = [re.escape(g).replace("N\\-M", r"\d-(\d|central)").replace("N", r"\d") for g in generics]
    for name in LIMIT_NAMES:  # every name the code uses is one the page defines
        assert any(re.fullmatch(pat, name) for pat in patterns), name


def test_readme_links_the_projects_own_conventions():
    readme = (ROOT / "README.md").read_text()
    assert "../shared" not in readme and "(docs/model.md)" in readme


# ---------------------------------------------------------------------------
# every example runs
# ---------------------------------------------------------------------------
def test_every_page_has_runnable_examples_and_skips_say_why():
    total = 0
    for page in PAGES:
        for _, _, skip in examples(page):
            assert skip != "", f"{page.name}: a skipped example needs a reason"
            total += skip is None
    assert total >= 15  # the fence pattern still finds the examples


@pytest.mark.parametrize(
    "page", [p for p in PAGES if any(s is None for *_, s in examples(p))],
    ids=lambda p: str(p.relative_to(ROOT))
)
def test_examples_of_a_page_run(page, tmp_path):
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    env = {
        **os.environ,
        "MPLBACKEND": "Agg",
        "PYTHONWARNINGS": "ignore",
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
    }
    for k, (lang, code, skip) in enumerate(examples(page)):
        if skip is not None:
            continue
        if lang == "python":
            cmd = [sys.executable, "-c", code]
        else:
            cmd = ["bash", "-euo", "pipefail", "-c", code]
        res = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
        assert res.returncode == 0, (
            f"{page.name}, example {k + 1} ({lang}):\n{code}\n--- stderr:\n{res.stderr[-3000:]}"
        )
        assert "Traceback" not in res.stderr, res.stderr[-3000:]


# ---------------------------------------------------------------------------
# the notebook
# ---------------------------------------------------------------------------
def test_tutorial_notebook_runs_from_a_clean_kernel(tmp_path):
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(ROOT / "examples" / "tutorial.ipynb", as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None  # stored clean
    client = NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    kinds = {k for o in outputs for k in o.get("data", {})}
    assert "image/png" in kinds and "text/html" in kinds  # the figure and the viewer
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "NOC - Pinocchio" in text


def test_model_page_carries_the_specs_motion_limits_and_the_codes_defaults():
    """The spec's [motion] bullet word for word, and the defaults this page states are the rooms'."""
    from motionbase.machines import rph3, stewart6

    spec = ROOT.parent / "shared" / "spec" / "model.md"
    bullet = MODEL[MODEL.index("- Motion limits of the motion computer"):MODEL.index("- Names of limits in")]
    if spec.exists():
        assert bullet in spec.read_text()
    block = re.search(r"\[motion\]\n  acceleration_max = \[([^\]]+)\].*?\n  jerk_max = \[([^\]]+)\]",
                      bullet, re.S)
    assert _numbers(block.group(1)) == list(rph3.ACCELERATION_MAX)
    assert _numbers(block.group(2)) == list(rph3.JERK_MAX)
    adds = MODEL[MODEL.index("`[motion]` defaults"):]
    for room in (rph3, stewart6):
        assert f"acceleration_max = {list(room.ACCELERATION_MAX)}" in adds.replace("\n  ", " ")
        assert f"jerk_max = {list(room.JERK_MAX)}" in adds.replace("\n  ", " ")


def test_model_page_carries_the_spec_stewart_section_and_its_defaults():
    from motionbase.machines.stewart6 import StewartParameters

    spec = (ROOT.parent / "shared" / "spec" / "model.md")
    section = MODEL[MODEL.index("## The Stewart platform"):MODEL.index("What exists for it so far")].strip()
    if spec.exists():  # the project's copy is the spec's section, word for word
        text = spec.read_text()
        assert section in text
    sp = StewartParameters()
    for key, value in (("base_radius", sp.base_radius), ("platform_radius", sp.platform_radius),
                       ("base_half_angle_deg", sp.base_half_angle_deg),
                       ("platform_half_angle_deg", sp.platform_half_angle_deg)):
        assert float(re.search(rf"{key} = ([\d.]+)", section).group(1)) == value
    assert _numbers(re.search(r"heave_range = \[([^\]]+)\]", section).group(1)) == list(sp.heave_range)
    assert "R = Rz(yaw) @ Rx(roll) @ Ry(pitch)" in section
