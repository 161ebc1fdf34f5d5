"""Convex pose regions about a machine's neutral pose, certified inside its workspace: what the optimal
cueing keeps its plans in (:mod:`motionbase.cueing.mpc`). A box cut by the octahedron (cross-polytope)
through its axis ends; the largest such region whose points on a grid of its box (and its vertices)
pass every pose limit.
Generic over the machine: each room certifies its own with its own pose test."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PoseRegion", "RegionCache", "region_of", "largest_region", "best_centred_region",
           "unit_points", "surface_points"]


@dataclass(frozen=True)
class PoseRegion:
    """A convex set of poses about neutral, ``lo <= P (x - x_n) <= hi`` (rows normalised): a box
    ``[box_lo, box_hi]`` (absolute poses) cut by the octahedron through the axis excursions scaled by
    ``corner`` (``sum_j (x - x_n)_j / v_j <= corner`` in each octant, ``v_j`` the box's bound on that
    side). ``corner >= 3`` leaves the box whole; ``corner = 1`` is the octahedron. ``centre``: the pose
    the octahedron is centred on when it is not ``x_n`` (:func:`best_centred_region`)."""

    P: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    corner: float
    centre: np.ndarray | None = None

    def contains(self, x: np.ndarray, x_n: np.ndarray, tol: float = 0.0) -> np.ndarray:
        r = (np.atleast_2d(x) - x_n) @ self.P.T
        return np.all((r >= self.lo - tol) & (r <= self.hi + tol), axis=1)


def region_of(x_n: np.ndarray, lo: np.ndarray, hi: np.ndarray, corner: float) -> PoseRegion:
    n = x_n.size
    half = 0.5 * (hi - lo)
    rows, rlo, rhi = [np.diag(1.0 / half)], [(lo - x_n) / half], [(hi - x_n) / half]
    if corner < n:
        for signs in np.array(np.meshgrid(*[[-1.0, 1.0]] * n, indexing="ij")).reshape(n, -1).T:
            v = np.where(signs > 0, hi - x_n, lo - x_n)
            rows.append((1.0 / v)[None])
            rlo.append(np.array([-1e30]))
            rhi.append(np.array([corner]))
    return PoseRegion(np.vstack(rows), np.concatenate(rlo), np.concatenate(rhi), lo, hi, float(corner))


def unit_points(dim: int, n: int, sobol: int) -> np.ndarray:
    """The points a region is certified on, in unit-box coordinates: the ``n^dim`` grid (faces and
    corners included), then ``sobol`` points of the scrambled Sobol' sequence (seed 1) between them."""
    from scipy.stats import qmc

    grid = np.stack(np.meshgrid(*[np.linspace(0.0, 1.0, n)] * dim, indexing="ij"), -1).reshape(-1, dim)
    return np.concatenate([grid, qmc.Sobol(dim, seed=1).random(sobol)])


def surface_points(lo0: np.ndarray, hi0: np.ndarray, corners, count: int = 2000, seed: int = 0) -> np.ndarray:
    """Points on the surface of each candidate region and a shell at 3/4 of it, in unit-box coordinates
    (:func:`unit_points`' frame, the same for every box scale): per corner ``c``, ``count`` rays (seeded)
    to the surface of ``|y|_inf <= 1, |y|_1 <= c``, ``y_j`` the pose's offset from neutral over the box's
    bound on that side. Where limits couple the axes (a surge and a yaw that each pass alone fail
    together), a cut region's faces hold a small share of its box, which the grid and the box's Sobol'
    points leave unseen (on the Stewart platform 150 of 50,000 points of its region's surface were
    outside the workspace without them)."""
    rng = np.random.default_rng(seed)
    out = []
    for c in corners:
        d = rng.standard_normal((count, lo0.size))
        y = d / np.maximum(np.abs(d).max(axis=1), np.abs(d).sum(axis=1) / c)[:, None]
        for shell in (1.0, 0.75):
            off = shell * y * np.where(y > 0, hi0, -lo0)
            out.append((off - lo0) / (hi0 - lo0))
    return np.concatenate(out)


def largest_region(x0, lo0, hi0, u, feasible, scales, corners) -> PoseRegion:
    """Over box scales ``lam`` (the box ``x0 + lam [lo0, hi0]``) and, for each, the largest octahedron
    cut ``corner`` whose points of ``u`` (unit-box coordinates) inside the region, its centre and its
    octahedron's 2n vertices (the axis ends) are all ``feasible``: the region of largest volume (box
    volume times the share of ``u`` inside)."""
    return _largest(x0, lo0, hi0, u, feasible, scales, corners)[0]


def shifted(reg: PoseRegion, centre: np.ndarray, x_n: np.ndarray) -> PoseRegion:
    """The region ``lo <= P (x - centre) <= hi`` written about ``x_n`` instead:
    ``lo + P (centre - x_n) <= P (x - x_n) <= hi + P (centre - x_n)`` (the same set)."""
    d = reg.P @ (np.asarray(centre, float) - np.asarray(x_n, float))
    return PoseRegion(reg.P, reg.lo + d, reg.hi + d, reg.box_lo, reg.box_hi, reg.corner,
                      np.array(centre, float))


def best_centred_region(x_n, centres, bounds_about, u, feasible, scales, corners) -> PoseRegion:
    """:func:`largest_region` about each of ``centres`` (poses, with ``bounds_about(c) -> (lo0, hi0)``
    the box about ``c`` to scale), kept where it holds the neutral pose ``x_n``: the one of largest
    volume, written about ``x_n`` (:func:`shifted`; its ``centre`` says which). A parallel machine's
    workspace is no box: where the neutral pose sits near a stroke end (a short-stroke machine parked
    low), the tilt it leaves is a sliver of what the machine has a little higher, and a region about
    the neutral pose alone would keep a plan to that sliver."""
    best, best_vol, best_c = None, -1.0, None
    x_n = np.asarray(x_n, float)
    for c in centres:
        c = np.asarray(c, float)
        if not feasible(c[None])[0]:
            continue
        lo0, hi0 = bounds_about(c)
        try:
            reg, vol = _largest(c, lo0, hi0, u, feasible, scales, corners)
        except ValueError:
            continue
        if not reg.contains(x_n, c)[0]:
            continue
        if vol > best_vol * (1.0 + 1e-9):   # the first (the neutral pose) wins a tie
            best, best_vol, best_c = reg, vol, c
    if best is None:
        raise ValueError("no convex region about the neutral pose is inside the workspace")
    return shifted(best, best_c, x_n)


class RegionCache:
    """The regions a room has certified in this process, by a key of everything that decides them
    (the newest ``size`` kept): an optimal cueing and its oracle on the same machine certify once."""

    def __init__(self, size: int = 16) -> None:
        self.size = size
        self._regions: dict = {}

    def get(self, key, certify) -> PoseRegion:
        """The region of ``key``, made by ``certify()`` the first time it is asked for."""
        if key not in self._regions:
            if len(self._regions) >= self.size:
                self._regions.pop(next(iter(self._regions)))
            self._regions[key] = certify()
        return self._regions[key]


def _largest(x0, lo0, hi0, u, feasible, scales, corners) -> tuple[PoseRegion, float]:
    best, best_vol = None, -1.0
    n, k = x0.size, u.shape[0]
    for lam in scales:
        lo, hi = x0 + lam * lo0, x0 + lam * hi0
        # the grid's points, then the centre and the 2n axis ends (the octahedron's vertices): where
        # the centre is not a grid coordinate (a box asymmetric about it) no grid point lies on the
        # axes, and a vertex poking out of the workspace went unseen
        ends = np.repeat(x0[None], 2 * n + 1, 0)
        ends[1:n + 1][np.arange(n), np.arange(n)] = lo
        ends[n + 1:][np.arange(n), np.arange(n)] = hi
        pts = np.concatenate([lo + u * (hi - lo), ends])
        ok = feasible(pts)
        for corner in corners:
            reg = region_of(x0, lo, hi, corner)
            inside = reg.contains(pts, x0, 1e-12)
            if ok[inside].all():
                vol = float(np.prod(hi - lo)) * float(inside[:k].mean())
                if vol > best_vol:
                    best, best_vol = reg, vol
                break
    if best is None:
        raise ValueError("no convex region about the neutral pose is inside the workspace")
    return best, best_vol


