"""The UPS leg, shared by every machine built of them: a universal joint at the base point, a
prismatic actuator, a spherical joint at the platform point (``docs/model.md``, *legs*).

Compiled scalar helpers (numba) that the machines' kernels inline: vector algebra on scalar
triples, the leg's joint rates from the motion of its tip, and the force at the tip equivalent to
the inertia and weight of its two links (:func:`_leg_tip_force`). Both machines' leg forces are
``J^T f = (platform's share) + sum_i G_i^T F_Ai`` (the natural orthogonal complement, the paper's
eq. 34, body by body): only ``G_i = dA_i/dx`` and the platform's share are machine-specific.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..jit import JIT as _JIT


def _allow_wide_loops() -> None:
    """Let LLVM's loop vectoriser emit the runtime checks a loop over samples with many output rows
    needs. Its default budget of 16 overflow assumptions ("Too many SCEV assumptions need to be made and
    checked at runtime", seen through ``--pass-remarks-missed=loop-vectorize``) kept the Stewart sweep's
    leg pass scalar (0.28 against 0.10 us a sample). The option changes what the vectoriser may try,
    not what the code computes; it must be set before the first kernel compiles."""
    import llvmlite.binding as llvm

    try:
        llvm.set_option("motionbase", "-vectorize-scev-check-threshold=256")
    except Exception:  # pragma: no cover - an LLVM without the option: the loops stay scalar
        pass


_allow_wide_loops()


@nb.njit(**_JIT, inline="always")
def _apply(R, v0, v1, v2):
    """``R v`` for a rotation given row by row as a 9-tuple."""
    return (R[0] * v0 + R[1] * v1 + R[2] * v2, R[3] * v0 + R[4] * v1 + R[5] * v2,
            R[6] * v0 + R[7] * v1 + R[8] * v2)


@nb.njit(**_JIT, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@nb.njit(**_JIT, inline="always")
def _leg_joint_rates(q, ex, ey, ez, va0, va1, va2, aa0, aa1, aa2):
    """Joint rates of a UP leg from the velocity and acceleration of its tip ``A_i``.

    ``v_A = K [dalpha, dbeta, dq]``, ``K = [q sin(beta) u_alpha, q u_beta, e]`` (orthogonal
    columns of the leg frame ``Rz(alpha) Ry(beta)``); ``a_A = K [ddalpha, ddbeta, ddq] + c``
    with ``c = 2 dq de + q (d(u_alpha)/dt dbeta x e + omega_L x de)``. Returns the frame
    columns, the rates, ``de``, ``omega_L x de`` and the joint accelerations."""
    sb = np.sqrt(ex * ex + ey * ey)
    ca, sa = ex / sb, ey / sb
    ua0, ua1 = -sa, ca
    ub0, ub1, ub2 = ca * ez, sa * ez, -sb
    qd = ex * va0 + ey * va1 + ez * va2
    bd = (ub0 * va0 + ub1 * va1 + ub2 * va2) / q
    ad = (ua0 * va0 + ua1 * va1) / (q * sb)
    # omega_L = ad Z0 + bd u_alpha ; de = omega_L x e = ad sb u_alpha + bd u_beta
    de0 = ad * sb * ua0 + bd * ub0
    de1 = ad * sb * ua1 + bd * ub1
    de2 = bd * ub2
    z0, z1 = -ad * bd * ca, -ad * bd * sa  # dbeta d(u_alpha)/dt, along (ca, sa, 0)
    y0, y1, y2 = _cross(z0, z1, 0.0, ex, ey, ez)
    v0, v1, v2 = _cross(bd * ua0, bd * ua1, ad, de0, de1, de2)
    r0 = aa0 - 2.0 * qd * de0 - q * (y0 + v0)
    r1 = aa1 - 2.0 * qd * de1 - q * (y1 + v1)
    r2 = aa2 - 2.0 * qd * de2 - q * (y2 + v2)
    qdd = ex * r0 + ey * r1 + ez * r2
    bdd = (ub0 * r0 + ub1 * r1 + ub2 * r2) / q
    add = (ua0 * r0 + ua1 * r1) / (q * sb)
    return (sb, ca, sa, ub0, ub1, ub2, ad, bd, qd, de0, de1, de2, z0, z1, v0, v1, v2,
            add, bdd, qdd)


@nb.njit(**_JIT, inline="always")
def _tip_force(ex, ey, ez, q, sb, ca, sa, Qa, Qb, Qq):
    """``K^-T [Qa, Qb, Qq]``: the force at ``A_i`` equivalent to a leg's joint forces."""
    fa, fb = Qa / (q * sb), Qb / q
    return (-fa * sa + fb * ca * ez + Qq * ex, fa * ca + fb * sa * ez + Qq * ey, -fb * sb + Qq * ez)


@nb.njit(**_JIT, inline="always")
def _sincos(x):
    """``(sin x, cos x)`` in plain arithmetic, so that loops over samples vectorise (libm's calls
    do not, and numba's SVML path is not available): Cody-Waite reduction by ``pi/2`` (two-term
    constant) and Taylor polynomials on ``|r| <= pi/4`` (error below 2e-16 for ``|x| < 1e4``)."""
    k = math.floor(x * 0.6366197723675814 + 0.5)
    r = (x - k * 1.5707963267341256) - k * 6.077100506506192e-11
    r2 = r * r
    s = r * (1.0 + r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040 + r2 * (1.0 / 362880 + r2 * (
        -1.0 / 39916800 + r2 * (1.0 / 6227020800 + r2 * (-1.0 / 1307674368000))))))))
    c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24 + r2 * (-1.0 / 720 + r2 * (1.0 / 40320 + r2 * (
        -1.0 / 3628800 + r2 * (1.0 / 479001600 + r2 * (-1.0 / 87178291200 + r2 * (1.0 / 20922789888000))))))))
    q = k - 4.0 * math.floor(k * 0.25)  # the quadrant, 0..3
    sn = s if q == 0.0 else (c if q == 1.0 else (-s if q == 2.0 else -c))
    cs = c if q == 0.0 else (-s if q == 1.0 else (-c if q == 2.0 else s))
    return sn, cs


@nb.njit(**_JIT, inline="always")
def _sym_moment(I, w0, w1, w2, a0, a1, a2):
    """``I a + w x I w`` for a symmetric ``I = (i00, i01, i02, i11, i12, i22)``."""
    i00, i01, i02, i11, i12, i22 = I
    Iw0 = i00 * w0 + i01 * w1 + i02 * w2
    Iw1 = i01 * w0 + i11 * w1 + i12 * w2
    Iw2 = i02 * w0 + i12 * w1 + i22 * w2
    x0, x1, x2 = _cross(w0, w1, w2, Iw0, Iw1, Iw2)
    return (i00 * a0 + i01 * a1 + i02 * a2 + x0, i01 * a0 + i11 * a1 + i12 * a2 + x1,
            i02 * a0 + i12 * a1 + i22 * a2 + x2)


@nb.njit(**_JIT, inline="always")
def _leg_tip_force(q, ex, ey, ez, va0, va1, va2, aa0, aa1, aa2, P):
    """The force at the tip ``A_i`` equivalent to the inertial and gravity wrenches of a leg's two
    links, for the tip moving with ``v_A, a_A`` (the base point fixed): the links' wrenches give the
    generalised forces ``Q = (Z0 . N_a, u_alpha . N_a, F_upper . e)`` (``N_a`` their moment about the
    base point), acting at ``A_i`` as ``K^-T Q`` (:func:`_tip_force`). ``P`` = ``(m1, l1, m2, l2,
    I_lower + I_upper (6, symmetric, leg axes), g (3))``."""
    m1, l1, m2, l2, c00, c01, c02, c11, c12, c22, g0, g1, g2 = P
    (sb, ca, sa, ub0, ub1, ub2, ad, bd, qd, de0, de1, de2, z0, z1, v0, v1, v2,
     add, bdd, qdd) = _leg_joint_rates(q, ex, ey, ez, va0, va1, va2, aa0, aa1, aa2)
    ua0, ua1 = -sa, ca
    # leg angular acceleration and e'' = aL x e + omega_L x de
    aL0, aL1, aL2 = bdd * ua0 + z0, bdd * ua1 + z1, add
    y0, y1, y2 = _cross(aL0, aL1, aL2, ex, ey, ez)
    edd0, edd1, edd2 = y0 + v0, y1 + v1, y2 + v2
    # link centres of mass: c1 = a + l1 e ; c2 = a + (q - l2) e
    s2 = q - l2
    Fa0, Fa1, Fa2 = m1 * (l1 * edd0 - g0), m1 * (l1 * edd1 - g1), m1 * (l1 * edd2 - g2)
    Fb0 = m2 * (qdd * ex + 2.0 * qd * de0 + s2 * edd0 - g0)
    Fb1 = m2 * (qdd * ey + 2.0 * qd * de1 + s2 * edd1 - g1)
    Fb2 = m2 * (qdd * ez + 2.0 * qd * de2 + s2 * edd2 - g2)
    # both links turn together: inertial moment in leg axes, omega_local = (-ad sb, bd, ad cb)
    nl0, nl1, nl2 = _sym_moment((c00, c01, c02, c11, c12, c22), -ad * sb, bd, ad * ez,
                                ub0 * aL0 + ub1 * aL1 + ub2 * aL2, ua0 * aL0 + ua1 * aL1,
                                ex * aL0 + ey * aL1 + ez * aL2)
    # moment about a_i: R_L n_local + e x (l1 F_lower + (q - l2) F_upper)
    y0, y1, y2 = _cross(ex, ey, ez, l1 * Fa0 + s2 * Fb0, l1 * Fa1 + s2 * Fb1, l1 * Fa2 + s2 * Fb2)
    Na0 = ub0 * nl0 + ua0 * nl1 + ex * nl2 + y0
    Na1 = ub1 * nl0 + ua1 * nl1 + ey * nl2 + y1
    Na2 = ub2 * nl0 + ez * nl2 + y2
    return _tip_force(ex, ey, ez, q, sb, ca, sa, Na2, ua0 * Na0 + ua1 * Na1, Fb0 * ex + Fb1 * ey + Fb2 * ez)


@nb.njit(**_JIT)
def _segment_distance(p0, p1, p2, q0, q1, q2, r0, r1, r2, s0, s1, s2):
    """Distance between the segments ``p -> q`` and ``r -> s`` (Ericson 2005, 5.1.9): two
    legs' axes, for the interference limit."""
    d10, d11, d12 = q0 - p0, q1 - p1, q2 - p2
    d20, d21, d22 = s0 - r0, s1 - r1, s2 - r2
    w0, w1, w2 = p0 - r0, p1 - r1, p2 - r2
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * w0 + d21 * w1 + d22 * w2
    eps = 1e-300
    if a <= eps and e <= eps:
        s, t = 0.0, 0.0
    elif a <= eps:
        s, t = 0.0, min(1.0, max(0.0, f / e))
    else:
        c = d10 * w0 + d11 * w1 + d12 * w2
        if e <= eps:
            s, t = min(1.0, max(0.0, -c / a)), 0.0
        else:
            b = d10 * d20 + d11 * d21 + d12 * d22
            den = a * e - b * b
            s = min(1.0, max(0.0, (b * f - c * e) / den)) if den > 0.0 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, min(1.0, max(0.0, -c / a))
            elif t > 1.0:
                t, s = 1.0, min(1.0, max(0.0, (b - c) / a))
    x0 = w0 + d10 * s - d20 * t
    x1 = w1 + d11 * s - d21 * t
    x2 = w2 + d12 * s - d22 * t
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@nb.njit(**_JIT)
def _accel_bounds(f0, A, flo, fhi, j, res):
    """Acceleration interval along task axis ``j`` at rest with every leg force in ``[flo, fhi]``, for
    ``f = A ddx + f0`` and any number of legs: ``res = [a_min, a_max, leg_min, leg_max]`` (legs -1 when
    unbounded)."""
    amin, amax, lmin, lmax = -np.inf, np.inf, -1, -1
    for i in range(f0.shape[0]):
        a = A[i, j]
        if a == 0.0:
            if f0[i] < flo or f0[i] > fhi:
                amin, amax, lmin, lmax = np.nan, np.nan, i, i
                break
            continue
        b1, b2 = (flo - f0[i]) / a, (fhi - f0[i]) / a
        lo, hi = (b1, b2) if a > 0.0 else (b2, b1)
        if lo > amin:
            amin, lmin = lo, i
        if hi < amax:
            amax, lmax = hi, i
    res[0], res[1], res[2], res[3] = amin, amax, lmin, lmax
