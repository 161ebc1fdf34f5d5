"""The optimal cueing's certified pose regions (motionbase.machines.region and the paper's machine's
plan.certified_region), judged by points the certification never looked at: random poses inside a
region pass every pose limit of the machine (the workspace's own pose check), the region holds the
neutral pose, and where the neutral pose sits near a stroke end the region found about another centre
reaches the tilt the axis excursions (a bisection along each axis) say the machine has there."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motionbase.machines import load_machine_params, machine_for
from motionbase.machines.rph3.envelope import excursions
from motionbase.machines.rph3.margins import WorkspaceModel, build_workspace, check_poses
from motionbase.machines.rph3.plan import certified_region

ROOT = Path(__file__).resolve().parents[1]
SHORT = """# a machine nobody tuned for: short stroke, slow and weak legs (issue 33)
[legs]
length_range = [1.30, 1.70]
force_range = [-4000.0, 7000.0]
speed_max = 0.45
"""


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    p = tmp_path_factory.mktemp("short") / "short.toml"
    p.write_text(SHORT)
    return load_machine_params(p)


@pytest.mark.parametrize("which", ["limits", "short"])
def test_random_poses_inside_the_region_are_inside_the_workspace(which, short):
    params = short if which == "short" else load_machine_params(ROOT / "examples" / "limits.toml")
    lim = machine_for(params).limits(0.02)
    reg = certified_region(params, lim=lim)
    xn = np.asarray(params.neutral_pose, float)
    assert reg.contains(xn, xn)[0]
    rng = np.random.default_rng(5)
    pts = reg.box_lo + rng.uniform(size=(40_000, 3)) * (reg.box_hi - reg.box_lo)
    inside = reg.contains(pts, xn)
    assert inside.sum() > 5_000
    # certified on a 13^3 grid and 4096 Sobol' points against the limits tightened by the guard's 2 %:
    # between those points the untightened limits hold (the workspace's own pose check, not the
    # certification's), and so do the guard's own, else the guard holds the machine short of a plan
    # that the region allows (the short machine's region poked 6 mm above the guard's heave limit
    # at its octahedron's tip, off the grid: the guard froze it there for 7 s of a doublet)
    model = build_workspace(params)
    assert check_poses(model, pts[inside]).feasible.all()
    guard_model = WorkspaceModel(model.params, model.theta, lim, model.neutral)
    assert check_poses(guard_model, pts[inside]).feasible.all()


def test_a_machine_parked_near_its_stroke_end_gets_the_tilt_it_has_higher_up(short):
    """The short machine parks 3 cm above its legs' shortest: about the neutral pose alone the
    region's pitch is a few degrees; the centred search finds one with ten times the volume, whose
    pitch at its centre is what the machine has there by the axis excursions (within the box share
    and the guard's margin) and never more."""
    lim = machine_for(short).limits(0.02)
    alone = certified_region(short, lim=lim, centres=0)
    reg = certified_region(short, lim=lim)
    vol = np.prod(reg.box_hi - reg.box_lo)
    assert vol > 10 * np.prod(alone.box_hi - alone.box_lo)
    assert np.degrees(alone.box_hi[2]) < 5.0
    centre = reg.centre
    assert centre[0] > short.neutral_pose[0] + 0.05 and np.all(centre[1:] == 0.0)
    exc = excursions(build_workspace(short), centre)["pitch"]["excursion"]
    assert 0.8 * 0.95 * exc[1] <= reg.box_hi[2] <= exc[1]
    assert exc[0] <= reg.box_lo[2] <= 0.8 * 0.95 * exc[0]
    assert np.degrees(reg.box_hi[2]) > 15.0
