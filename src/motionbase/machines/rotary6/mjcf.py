"""The rotary hexapod as MuJoCo MJCF: the opened tree of :mod:`.urdf` (the virtual pose chain, six cranks
with a two-hinge rod each) with six ``connect`` equalities at the platform's ball joints, all under one
fixed root body ``base`` (Pinocchio's MJCF reader takes only the first body under ``<worldbody>``).

An independent engine for the motor torques: :func:`mujoco_leg_forces` runs ``mj_inverse`` on the tree
(constraints disabled) and solves ``qfrc_inverse = S^T tau + J^T lambda`` with MuJoCo's own site Jacobians.
Massless bodies weigh 1e-9 kg and a rod's moment about its own axis is 1e-9 kg m^2 (MuJoCo wants positive
masses and moments on moving bodies; the torques move by less than 1e-7 N m).
"""

from __future__ import annotations

import numpy as np

from ..ups_mjcf import _MASSLESS, _inertial, _v
from .params import RotaryParameters

__all__ = ["mjcf_text", "mujoco_leg_forces"]

_VIRTUAL = (("surge", "slide", "1 0 0"), ("sway", "slide", "0 1 0"), ("heave", "slide", "0 0 1"),
            ("yaw", "hinge", "0 0 1"), ("roll", "hinge", "1 0 0"), ("pitch", "hinge", "0 1 0"))


def mjcf_text(rp: RotaryParameters) -> str:
    P = rp.shared
    a, s = rp.crank_length, rp.rod_length
    tiny = _inertial(0.0, (0, 0, 0), np.zeros((3, 3)))
    chain_open, chain_close = "", ""
    for k, (name, kind, axis) in enumerate(_VIRTUAL):
        body = "platform" if name == "pitch" else f"virtual_{name}"
        inertial = (_inertial(P.platform_mass, P.platform_com, P.platform_inertia) if name == "pitch"
                    else tiny)
        sites = ("".join(f'\n        <site name="platform_A{i}" pos="{_v(p)}"/>'
                         for i, p in enumerate(rp.platform_points, start=1)) if name == "pitch" else "")
        chain_open += (f'\n      {"  " * k}<body name="{body}">\n      {"  " * k}  <joint name="{name}" '
                       f'type="{kind}" axis="{axis}"/>\n      {"  " * k}  {inertial}{sites}')
        chain_close = f"\n      {'  ' * k}</body>" + chain_close
    Ic = max(rp.crank_inertia - rp.crank_mass * rp.crank_com ** 2, _MASSLESS) * np.eye(3)
    legs = ""
    legs_of = zip(rp.base_points, rp.crank_directions, rp.crank_axes, strict=True)
    for i, (b, u, kk) in enumerate(legs_of, start=1):
        crank = _inertial(max(rp.crank_mass, _MASSLESS), rp.crank_com * u, Ic)
        I_rod = rp.rod_mass * s * s / 4 * (np.eye(3) - np.outer(u, u)) + _MASSLESS * np.outer(u, u)
        rod = _inertial(rp.rod_mass, 0.5 * s * u, I_rod)
        legs += f"""
      <body name="crank{i}" pos="{_v(b)}">
        <joint name="crank{i}" type="hinge" axis="{_v(kk)}"/>
        {crank}
        <body name="rod{i}_yoke" pos="{_v(a * u)}">
          <joint name="rod{i}_a" type="hinge" axis="{_v(kk)}"/>
          {tiny}
          <body name="rod{i}">
            <joint name="rod{i}_b" type="hinge" axis="0 0 1"/>
            {rod}
            <site name="rod{i}_end" pos="{_v(s * u)}"/>
          </body>
        </body>
      </body>"""
    connects = "".join(f'\n    <connect site1="rod{i}_end" site2="platform_A{i}"/>' for i in range(1, 7))
    return f"""<mujoco model="rotary6">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option gravity="{_v(P.gravity_vector)}" timestep="0.001"/>
  <worldbody>
    <body name="base">
      {tiny}{chain_open}{chain_close}{legs}
    </body>
  </worldbody>
  <equality>{connects}
  </equality>
</mujoco>
"""


def mujoco_leg_forces(rp: RotaryParameters, x, dx, ddx) -> np.ndarray:
    """Motor torques (6,) by MuJoCo: ``mj_inverse`` of the tree at the joint values of
    :func:`.urdf.tree_state` (set by joint name), then the 24 x 24 solve with its site Jacobians."""
    import mujoco

    from .urdf import closed_chain, tree_state

    m = mujoco.MjModel.from_xml_string(mjcf_text(rp))
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    d = mujoco.MjData(m)
    chain = closed_chain(rp)
    Q, V, A = tree_state(chain, rp, x, dx, ddx)
    pm = chain.model
    for jid in range(1, pm.njoints):
        jm = pm.joints[jid]
        j = m.joint(pm.names[jid])
        d.qpos[j.qposadr[0]], d.qvel[j.dofadr[0]], d.qacc[j.dofadr[0]] = Q[jm.idx_q], V[jm.idx_v], A[jm.idx_v]
    mujoco.mj_inverse(m, d)
    act = [m.joint(f"crank{i}").dofadr[0] for i in range(1, 7)]
    M = np.zeros((m.nv, 6 + 18))
    M[act, range(6)] = 1.0
    j1, j2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for k in range(6):
        mujoco.mj_jacSite(m, d, j1, None, m.site(f"rod{k + 1}_end").id)
        mujoco.mj_jacSite(m, d, j2, None, m.site(f"platform_A{k + 1}").id)
        M[:, 6 + 3 * k:9 + 3 * k] = (j1 - j2).T
    return np.linalg.solve(M, d.qfrc_inverse)[:6]
