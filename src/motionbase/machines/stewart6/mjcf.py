"""The Stewart platform as MuJoCo MJCF: the opened tree of :mod:`.urdf` (the virtual pose chain, six
UPS legs) with six ``connect`` equalities at the spherical joints, all under one fixed root body
``base`` (Pinocchio's MJCF reader takes only the first body under ``<worldbody>``).

An independent engine for the leg forces: :func:`mujoco_leg_forces` runs ``mj_inverse`` on the tree
(constraints disabled) and solves ``qfrc_inverse = S^T f + J^T lambda`` with MuJoCo's own site
Jacobians. Massless bodies weigh 1e-9 kg (MuJoCo wants positive masses on moving bodies).
"""

from __future__ import annotations

import numpy as np

from ..ups_mjcf import _inertial, _v, leg_bodies
from .params import StewartParameters

__all__ = ["mjcf_text", "mujoco_leg_forces"]

_VIRTUAL = (("surge", "slide", "1 0 0"), ("sway", "slide", "0 1 0"), ("heave", "slide", "0 0 1"),
            ("yaw", "hinge", "0 0 1"), ("roll", "hinge", "1 0 0"), ("pitch", "hinge", "0 1 0"))


def mjcf_text(sp: StewartParameters) -> str:
    P = sp.shared
    tiny = _inertial(0.0, (0, 0, 0), np.zeros((3, 3)))
    chain_open, chain_close = "", ""
    for k, (name, kind, axis) in enumerate(_VIRTUAL):
        body = "platform" if name == "pitch" else f"virtual_{name}"
        inertial = (_inertial(P.platform_mass, P.platform_com, P.platform_inertia) if name == "pitch"
                    else tiny)
        sites = ("".join(f'\n        <site name="platform_A{i}" pos="{_v(p)}"/>'
                         for i, p in enumerate(sp.platform_points, start=1)) if name == "pitch" else "")
        chain_open += (f'\n      {"  " * k}<body name="{body}">\n      {"  " * k}  <joint name="{name}" '
                       f'type="{kind}" axis="{axis}"/>\n      {"  " * k}  {inertial}{sites}')
        chain_close = f"\n      {'  ' * k}</body>" + chain_close
    legs = [leg_bodies(P, sp.base_points, indent="      ")]
    connects = "".join(f'\n    <connect site1="leg{i}_tip" site2="platform_A{i}"/>' for i in range(1, 7))
    return f"""<mujoco model="stewart6">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="{_v(P.gravity_vector)}" timestep="0.001"/>
  <worldbody>
    <body name="base">
      {tiny}{chain_open}{chain_close}{"".join(legs)}
    </body>
  </worldbody>
  <equality>{connects}
  </equality>
</mujoco>
"""


def mujoco_leg_forces(sp: StewartParameters, x, dx, ddx) -> np.ndarray:
    """Leg forces (6,) by MuJoCo: ``mj_inverse`` of the tree at the joint values of
    :func:`.urdf.tree_state` (set by joint name), then the 24 x 24 solve with its site Jacobians."""
    import mujoco

    from .urdf import closed_chain, tree_state

    m = mujoco.MjModel.from_xml_string(mjcf_text(sp))
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    d = mujoco.MjData(m)
    chain = closed_chain(sp)
    Q, V, A = tree_state(chain, sp, x, dx, ddx)
    pm = chain.model
    for jid in range(1, pm.njoints):
        name = pm.names[jid]
        jm = pm.joints[jid]
        j = m.joint(name)
        d.qpos[j.qposadr[0]], d.qvel[j.dofadr[0]], d.qacc[j.dofadr[0]] = Q[jm.idx_q], V[jm.idx_v], A[jm.idx_v]
    mujoco.mj_inverse(m, d)
    act = [m.joint(f"leg{i}_actuator").dofadr[0] for i in range(1, 7)]
    M = np.zeros((m.nv, 6 + 18))
    M[act, range(6)] = 1.0
    j1, j2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for k in range(6):
        mujoco.mj_jacSite(m, d, j1, None, m.site(f"leg{k + 1}_tip").id)
        mujoco.mj_jacSite(m, d, j2, None, m.site(f"platform_A{k + 1}").id)
        M[:, 6 + 3 * k:9 + 3 * k] = (j1 - j2).T
    return np.linalg.solve(M, d.qfrc_inverse)[:6]
