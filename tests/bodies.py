"""Body poses and velocities of the motion base computed in the tests' own way.

Independent of motionbase.noc: frames from scipy's Rotation, velocities from the
IK rates by elementary rigid-body formulas.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from motionbase.kinematics import inverse_kinematics


def body_poses(params, x):
    """Rotation matrices (n, 7, 3, 3) and centres of mass (n, 7, 3), order of eq. (39)."""
    x = np.atleast_2d(x)
    k = inverse_kinematics(params, x)
    n = x.shape[0]
    R = np.empty((n, 7, 3, 3))
    c = np.empty((n, 7, 3))
    u = params.base_points
    for leg in range(3):
        RL = Rotation.from_euler("ZY", np.column_stack([k.alpha[:, leg], k.beta[:, leg]])).as_matrix()
        R[:, 2 * leg] = R[:, 2 * leg + 1] = RL
        c[:, 2 * leg] = u[leg] + params.lower_com * k.e[:, leg]
        c[:, 2 * leg + 1] = u[leg] + (k.q[:, leg] - params.upper_com)[:, None] * k.e[:, leg]
    Rp = Rotation.from_euler("XY", x[:, 1:]).as_matrix()
    R[:, 6] = Rp
    c[:, 6] = np.column_stack([np.zeros(n), np.zeros(n), x[:, 0]]) + Rp @ params.platform_com
    return R, c


def body_velocities(params, x, dx):
    """Angular velocities and centre-of-mass velocities (n, 7, 3) from IK rates."""
    x, dx = np.atleast_2d(x), np.atleast_2d(dx)
    k = inverse_kinematics(params, x, dx)
    n = x.shape[0]
    w = np.empty((n, 7, 3))
    v = np.empty((n, 7, 3))
    z = np.array([0.0, 0.0, 1.0])
    for leg in range(3):
        a, da, db = k.alpha[:, leg], k.dalpha[:, leg], k.dbeta[:, leg]
        y_after_z = np.column_stack([-np.sin(a), np.cos(a), np.zeros(n)])
        w[:, 2 * leg] = w[:, 2 * leg + 1] = da[:, None] * z + db[:, None] * y_after_z
        v[:, 2 * leg] = params.lower_com * k.de[:, leg]
        v[:, 2 * leg + 1] = (k.dq[:, leg, None] * k.e[:, leg]
                             + (k.q[:, leg] - params.upper_com)[:, None] * k.de[:, leg])
    phi = x[:, 1]
    w[:, 6] = (dx[:, 1, None] * np.array([1.0, 0, 0])
               + dx[:, 2, None] * np.column_stack([np.zeros(n), np.cos(phi), np.sin(phi)]))
    Rp = Rotation.from_euler("XY", x[:, 1:]).as_matrix()
    v[:, 6] = np.column_stack([np.zeros(n), np.zeros(n), dx[:, 0]]) + np.cross(
        w[:, 6], Rp @ params.platform_com)
    return w, v


def inertias(params, R):
    local = [params.lower_inertia, params.upper_inertia] * 3 + [params.platform_inertia]
    return np.stack([R[:, b] @ local[b] @ np.swapaxes(R[:, b], 1, 2) for b in range(7)], 1)


def masses(params):
    return np.array([params.lower_mass, params.upper_mass] * 3 + [params.platform_mass])


def energy(params, x, dx):
    """Kinetic + potential energy of the seven bodies (n,)."""
    R, c = body_poses(params, x)
    w, v = body_velocities(params, x, dx)
    m = masses(params)
    I = inertias(params, R)
    kinetic = 0.5 * (np.einsum("b,nbi,nbi->n", m, v, v) + np.einsum("nbi,nbij,nbj->n", w, I, w))
    potential = params.gravity * np.einsum("b,nb->n", m, c[..., 2])
    return kinetic + potential


def potential(params, x):
    _, c = body_poses(params, x)
    return params.gravity * np.einsum("b,nb->n", masses(params), c[..., 2])
