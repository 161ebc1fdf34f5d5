"""The MJCF model against the Pinocchio model of the same tree (two engines)."""

import numpy as np
import pytest
from conftest import random_poses

from motionbase import MotionBaseModel
from motionbase.mjcf import JOINT_NAMES, mjcf_text

mujoco = pytest.importorskip("mujoco")


@pytest.mark.parametrize("which", ["default", "other"])
def test_mass_matrix_bias_and_closures_match_pinocchio(which, params, other_params):
    import pinocchio as pin

    p = params if which == "default" else other_params
    m = mujoco.MjModel.from_xml_string(mjcf_text(p))
    d = mujoco.MjData(m)
    assert tuple(m.joint(i).name for i in range(m.njnt)) == JOINT_NAMES
    mb = MotionBaseModel(p)
    rng = np.random.default_rng(2)
    x = random_poses(rng, 10, p)
    Q, V, _ = mb.tree_state(x, rng.normal(size=(10, 3)))
    M = np.zeros((m.nv, m.nv))
    for q, v in zip(Q, V, strict=True):
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        Mp = pin.crba(mb.model, mb.chain.data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(M, Mp, atol=1e-6)  # the massless bodies weigh 1e-9 kg here
        np.testing.assert_allclose(d.qfrc_bias, pin.rnea(mb.model, mb.chain.data, q, v, 0 * v),
                                   atol=1e-6)
        for i in (1, 2, 3):  # the loops close at the IK's tree state
            tip, plat = d.site(f"leg{i}_tip").xpos, d.site(f"platform_A{i}").xpos
            np.testing.assert_allclose(tip, plat, atol=1e-12)
