"""One model file, both engines: Pinocchio's own MJCF reader (``buildModelAndConstraintsFromMJCF``)
gives the same closed chain as the URDF + closure-file route, for both machines: the same leg forces
and closure reactions by constrained inverse dynamics, and forward dynamics on the MJCF chain
recovers the motion from the URDF route's forces; MuJoCo reads the same file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motionbase import MotionBaseModel
from motionbase.machines.rph3.mjcf import mjcf_text as rph3_mjcf
from motionbase.machines.stewart6 import load_stewart
from motionbase.machines.stewart6.mjcf import mjcf_text as stewart_mjcf
from motionbase.machines.stewart6.urdf import closed_chain, tree_state
from motionbase.params import load_params
from motionbase.pinocchio_model import (
    ClosureError,
    closed_chain_from_mjcf,
    constrained_forward_dynamics,
    constrained_inverse_dynamics,
    single_root,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _order(src, dst) -> np.ndarray:
    """``dst``'s joint values from ``src``'s, by joint name (the two readers order joints alike here,
    but nothing promises it)."""
    return np.array([src.model.joints[src.model.getJointId(dst.model.names[j])].idx_q
                     for j in range(1, dst.model.njoints)])


def _states_rph3(n=5):
    params = load_params(EXAMPLES / "limits.toml")
    mb = MotionBaseModel(params)
    r = np.random.default_rng(0)
    X = np.c_[1.2 + 0.1 * r.uniform(-1, 1, n), 0.25 * r.uniform(-1, 1, (n, 2))]
    Q, V, A = mb.tree_state(X, r.normal(size=(n, 3)), r.normal(size=(n, 3)))
    chain = closed_chain_from_mjcf(single_root(rph3_mjcf(params)), [f"leg{i}_actuator" for i in (1, 2, 3)])
    return mb.chain, chain, list(zip(Q, V, A, strict=True))


def _states_stewart(n=5):
    sp = load_stewart(EXAMPLES / "stewart.toml")
    cu = closed_chain(sp)
    r = np.random.default_rng(1)
    states = [tree_state(cu, sp, sp.neutral_pose + r.uniform(-1, 1, 6) * [0.1, 0.1, 0.08, 0.15, 0.15, 0.2],
                         0.3 * r.normal(size=6), r.normal(size=6)) for _ in range(n)]
    return cu, closed_chain_from_mjcf(stewart_mjcf(sp), [f"leg{i}_actuator" for i in range(1, 7)]), states


@pytest.mark.parametrize("build", [_states_rph3, _states_stewart], ids=["rph3", "stewart6"])
def test_mjcf_reader_gives_the_urdf_route_s_forces_and_reactions(build):
    cu, cm, states = build()
    assert cm.model.nv == cu.model.nv and len(cm.frames) == len(cu.frames)
    P = _order(cu, cm)
    for q, v, a in states:
        ru = constrained_inverse_dynamics(cu, q, v, a)
        rm = constrained_inverse_dynamics(cm, q[P], v[P], a[P])
        # the MJCF's bodies without mass carry 1e-9 kg (MuJoCo wants a positive mass)
        assert np.abs(ru.f - rm.f).max() < 1e-6 and np.abs(ru.f).max() > 100
        assert np.abs(ru.lam - rm.lam).max() < 1e-6 and rm.relative_residual < 1e-12
        # forward dynamics on the MJCF chain, driven by the URDF route's forces, gives back the motion
        acc = constrained_forward_dynamics(cm, q[P], v[P], ru.f)
        assert np.abs(acc - a[P]).max() < 1e-6 * max(1.0, np.abs(a).max())


def test_mjcf_reader_needs_one_root_and_a_loop():
    params = load_params(None)
    text = rph3_mjcf(params)
    with pytest.raises(ClosureError, match="one root body"):   # Pinocchio reads the first body only
        closed_chain_from_mjcf(text, ["leg1_actuator"])
    no_loop = single_root(text)
    no_loop = no_loop[:no_loop.index("<equality>")] + no_loop[no_loop.index("</equality>") + 11:]
    with pytest.raises(ClosureError, match="no <equality><connect>"):
        closed_chain_from_mjcf(no_loop, ["leg1_actuator"])


def test_mujoco_reads_the_same_file():
    mujoco = pytest.importorskip("mujoco")
    m = mujoco.MjModel.from_xml_string(single_root(rph3_mjcf(load_params(None))))
    assert m.nq == 12 and m.neq == 3
