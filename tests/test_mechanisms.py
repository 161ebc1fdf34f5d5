"""The generic closed-chain loader (``motionbase.pinocchio_model``) on two mechanisms it was not
written for, each as URDF + closure file: a 3-RPS parallel platform (3 DOF, two loops) and an RUSR
spatial four-bar (1 DOF). Physical checks that share nothing with the loader's code: the power
balance (actuator power = d/dt of the kinetic and potential energy, the energy taken from finite
differences of the bodies' placements) along motions that keep the loops closed, and the
conservation of energy in an unactuated simulation (Pinocchio's own energy functions)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from motionbase import pinocchio_model as pm

G = 9.81


def _link(name, mass=0.0, com=(0, 0, 0), inertia=(0, 0, 0)):
    if mass == 0:
        return f'<link name="{name}"/>\n'
    ixx, iyy, izz = inertia
    return (f'<link name="{name}"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
            f'<mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>'
            f'</inertial></link>\n')


def _joint(name, kind, parent, child, xyz=(0, 0, 0), axis=(0, 0, 1)):
    lim = '<limit lower="-10" upper="10" effort="1e5" velocity="10"/>' if kind != "fixed" else ""
    ax = f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>' if kind != "fixed" else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>{ax}{lim}</joint>\n')


def _closures(pairs, actuated):
    out = []
    for k, (a, b) in enumerate(pairs):
        out += ["[[closure]]", f'name = "c{k}"', 'type = "point3d"', f'frame1 = "{a}"', f'frame2 = "{b}"', ""]
    out += ["[actuated]", "joints = [" + ", ".join(f'"{j}"' for j in actuated) + "]", ""]
    return "\n".join(out)


# ---------------------------------------------------------------------------- 3-RPS
RB, RP = 0.8, 0.5
ANG = np.radians([90.0, 210.0, 330.0])


def rps_chain():
    """Base revolutes at ``RB`` with tangent axes, prismatic legs, spherical joints at ``RP`` on the
    platform; the platform hangs from leg 1's tip on three revolutes (x, y, z), legs 2 and 3 close."""
    s = '<?xml version="1.0"?>\n<robot name="rps">\n' + _link("base")
    for i, a in enumerate(ANG, start=1):
        b = (RB * math.cos(a), RB * math.sin(a), 0.0)
        axis = (-math.sin(a), math.cos(a), 0.0)
        s += _joint(f"rev{i}", "revolute", "base", f"lower{i}", b, axis)
        s += _link(f"lower{i}", 4.0, (0, 0, 0.3), (0.2, 0.2, 0.01))
        s += _joint(f"slide{i}", "prismatic", f"lower{i}", f"upper{i}", (0, 0, 0), (0, 0, 1))
        s += _link(f"upper{i}", 2.0, (0, 0, -0.2), (0.05, 0.05, 0.004))
        s += _joint(f"tip{i}_fixed", "fixed", f"upper{i}", f"tip{i}")
        s += _link(f"tip{i}")
    s += _joint("sph_x", "revolute", "tip1", "sx", axis=(1, 0, 0)) + _link("sx")
    s += _joint("sph_y", "revolute", "sx", "sy", axis=(0, 1, 0)) + _link("sy")
    s += _joint("sph_z", "revolute", "sy", "platform", axis=(0, 0, 1))
    p1 = np.array([RP * math.cos(ANG[0]), RP * math.sin(ANG[0]), 0.0])
    s += _link("platform", 60.0, tuple(-p1 + (0.02, -0.01, 0.05)), (4.0, 5.0, 8.0))
    for i, a in enumerate(ANG[1:], start=2):
        p = np.array([RP * math.cos(a), RP * math.sin(a), 0.0]) - p1
        s += _joint(f"pp{i}_fixed", "fixed", "platform", f"pp{i}", tuple(p)) + _link(f"pp{i}")
    s += "</robot>\n"
    return pm.closed_chain_from_strings(s, _closures([("tip2", "pp2"), ("tip3", "pp3")],
                                                     ["slide1", "slide2", "slide3"]))


def _set(chain, values: dict, base=None):
    m = chain.model
    q = np.zeros(m.nq) if base is None else base.copy()
    for name, v in values.items():
        q[m.joints[m.getJointId(name)].idx_q] = v
    return q


# ---------------------------------------------------------------------------- RUSR
def rusr_chain():
    """Crank (revolute z at the origin, 0.3 m) -> universal joint (z, y) -> coupler (1.0 m along its x)
    whose end is glued to the tip of a rocker (revolute y at (0.9, 0, 0.3), 0.6 m)."""
    s = '<?xml version="1.0"?>\n<robot name="rusr">\n' + _link("base")
    s += _joint("crank", "revolute", "base", "crank_link", axis=(0, 0, 1))
    s += _link("crank_link", 1.5, (0.15, 0, 0), (0.002, 0.012, 0.012))
    s += _joint("u_z", "revolute", "crank_link", "u_mid", (0.3, 0, 0), (0, 0, 1)) + _link("u_mid")
    s += _joint("u_y", "revolute", "u_mid", "coupler", axis=(0, 1, 0))
    s += _link("coupler", 2.0, (0.5, 0, 0), (0.003, 0.17, 0.17))
    s += _joint("coupler_end_fixed", "fixed", "coupler", "coupler_end", (1.0, 0, 0)) + _link("coupler_end")
    s += _joint("rocker", "revolute", "base", "rocker_link", (0.9, 0, 0.3), (0, 1, 0))
    s += _link("rocker_link", 1.2, (0, 0, 0.3), (0.036, 0.036, 0.001))
    s += _joint("rocker_tip_fixed", "fixed", "rocker_link", "rocker_tip", (0, 0, 0.6)) + _link("rocker_tip")
    s += "</robot>\n"
    return pm.closed_chain_from_strings(s, _closures([("coupler_end", "rocker_tip")], ["crank"]))


# ---------------------------------------------------------------------------- checks
def _energy_by_placements(chain, q_of, t, h=1e-6):
    """Kinetic + potential energy at ``t`` from the bodies' placements at ``t - h, t, t + h`` (their
    velocities by central differences), masses and inertias from the model's inertias."""
    m, d = chain.model, chain.model.createData()
    states = []
    for tt in (t - h, t, t + h):
        pin.forwardKinematics(m, d, q_of(tt))
        states.append([d.oMi[j].copy() for j in range(m.njoints)])
    e = 0.0
    for j in range(1, m.njoints):
        I = m.inertias[j]
        if I.mass == 0:
            continue
        M0, M1, M2 = states[1][j], states[0][j], states[2][j]

        def c(M, lever=I.lever):
            return M.translation + M.rotation @ lever

        v = (c(M2) - c(M1)) / (2 * h)
        W = (M2.rotation - M1.rotation) / (2 * h) @ M0.rotation.T
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        Iw = M0.rotation @ I.inertia @ M0.rotation.T
        e += 0.5 * I.mass * v @ v + 0.5 * w @ Iw @ w + I.mass * G * c(M0)[2]
    return e


def _drive(chain, guess, actuated, amp, freq, phase, t):
    """The tree configuration, rates and accelerations with the actuated joints on sines, the passive
    ones from the loops (assembly and projections of the loader)."""
    m = chain.model
    idx = [m.joints[m.getJointId(n)].idx_q for n in actuated]
    vdx = [m.joints[m.getJointId(n)].idx_v for n in actuated]
    q = guess.copy()
    for k, i in enumerate(idx):
        q[i] = guess[i] + amp[k] * math.sin(freq[k] * t + phase[k])
    q = pm.assemble(chain, q, tol=1e-13)
    v = np.zeros(m.nv)
    a = np.zeros(m.nv)
    for k, i in enumerate(vdx):
        v[i] = amp[k] * freq[k] * math.cos(freq[k] * t + phase[k])
        a[i] = -amp[k] * freq[k] ** 2 * math.sin(freq[k] * t + phase[k])
    v = pm.project_velocity(chain, q, v)
    a = pm.project_acceleration(chain, q, v, a)
    return q, v, a, vdx


CASES = {
    "3-RPS": (rps_chain, lambda ch: _set(ch, {"slide1": 1.2, "slide2": 1.2, "slide3": 1.2, "rev1": -0.25,
                                             "rev2": -0.25, "rev3": -0.25}),
              ["slide1", "slide2", "slide3"], (0.08, 0.06, 0.07), (2.0, 2.7, 1.6), (0.0, 1.0, 2.0)),
    "RUSR": (rusr_chain, lambda ch: _set(ch, {"u_z": 0.3, "u_y": -0.6, "rocker": -0.7}),
             ["crank"], (0.6,), (1.5,), (0.3,)),
}


@pytest.mark.parametrize("name", list(CASES))
def test_power_balance_of_a_mechanism_nobody_tuned_the_loader_for(name):
    build, guess_of, actuated, amp, freq, phase = CASES[name]
    chain = build()
    guess = pm.assemble(chain, guess_of(chain), tol=1e-13)

    def q_of(tt):
        return _drive(chain, guess, actuated, amp, freq, phase, tt)[0]

    H = 1e-4
    for t in np.linspace(0.1, 3.0, 8):
        q, v, a, vdx = _drive(chain, guess, actuated, amp, freq, phase, t)
        assert np.abs(pm.loop_residual(chain, q)).max() < 1e-12
        res = pm.constrained_inverse_dynamics(chain, q, v, a)
        assert res.relative_residual < 1e-10
        power = float(res.f @ v[vdx])
        dE = (_energy_by_placements(chain, q_of, t + H) - _energy_by_placements(chain, q_of, t - H)) / (2 * H)
        assert power == pytest.approx(dE, rel=1e-5, abs=1e-4), (t, power, dE)


@pytest.mark.parametrize("name, seconds, rate", [("3-RPS", 0.3, 0.0), ("RUSR", 2.0, 3.0)])
def test_an_unactuated_simulation_conserves_energy(name, seconds, rate):
    """Released (actuators free, gravity only; the 3-RPS from rest, the RUSR with its crank turning at
    ``rate``): kinetic + potential energy (Pinocchio's functions) stays constant to 1e-6 of the
    kinetic energy it reaches; the loops stay closed."""
    build, guess_of, *_ = CASES[name]
    chain = build()
    m, d = chain.model, chain.model.createData()
    q0 = pm.assemble(chain, guess_of(chain), tol=1e-13)
    t = np.linspace(0.0, seconds, 31)
    zero = np.zeros(len(chain.actuated_v))
    v0 = np.zeros(m.nv)
    v0[chain.actuated_v] = rate
    v0 = pm.project_velocity(chain, q0, v0)
    qs, vs = pm.simulate(chain, lambda time: zero, t, q0, v0, dt=1e-3)

    def energy(q, v):
        return pin.computeKineticEnergy(m, d, q, v) + pin.computePotentialEnergy(m, d, q)

    E = np.array([energy(q, v) for q, v in zip(qs, vs, strict=True)])
    K = np.array([pin.computeKineticEnergy(m, d, q, v) for q, v in zip(qs, vs, strict=True)])
    assert K.max() > 1.0                                 # it did move: joules exchanged
    assert np.abs(E - E[0]).max() < 1e-6 * K.max()
    assert max(np.abs(pm.loop_residual(chain, q)).max() for q in qs) < 1e-8
