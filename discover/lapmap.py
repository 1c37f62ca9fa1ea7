"""The lap map of a heading list on an isobath, for many starts at once.

A vehicle on heading ``h_k`` holds it until the water depth crosses the isobath ``D`` (the
*bounce*), then turns to ``h_{k+1}``; one *lap* is one pass over the heading list. Starting on
the isobath, a lap ends on the isobath again: the lap map ``G`` takes the point where a lap
starts (a position along the isobath, in metres of arc length) to where the next lap starts.
A fixed point ``G(s) = s`` is a closed cycle; it is *stable* when ``|G'(s)| < 1`` (the lap
factor: each lap multiplies a small error along the isobath by it).

:class:`Isobath` holds one isobath of a gridded bathymetry as straight segments (the contour
of the grid at ``D``, marching squares through :mod:`contourpy`) with, for each segment, the
side where the water is deeper, and the *blocking* boundary: water shallower than the safety
depth, land (depth <= 0) and unknown ground (NaN cells and their neighbours). The grid's edge
and missing data are never an isobath: a ray that meets a blocking segment, or leaves the grid,
before it meets the isobath is *lost*, not bounced.

:meth:`Isobath.cast` finds the first crossing of many rays at once: for each heading the
segments are binned across the heading's direction (bins one cell wide), so that a ray only
tests the few segments of its bin. :func:`lap` flies a heading list for many starts.

Examples
--------
A bowl whose 5 m isobath is a circle of radius 100 m: flying East from the western shore
bounces on the eastern one.

>>> import numpy as np
>>> from bathymetry import Bathymetry
>>> bowl = Bathymetry.from_function(lambda e, n: 10.0 - 5.0 * np.hypot(e, n) / 100.0,
...                                 (-150, -150, 150, 150), 2.0)
>>> iso = Isobath(bowl, 5.0)
>>> hit = iso.cast(np.array([-100.0]), np.array([0.0]), 90.0)
>>> round(float(hit.east[0]), 1), round(float(hit.north[0]), 1), int(hit.going[0])
(100.0, 0.0, -1)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

__all__ = ["Grid", "Isobath", "Hits", "LapResult", "lap", "unit"]

DEEPER, SHALLOWER = 1, -1
GOING = {DEEPER: "deeper", SHALLOWER: "shallower"}


def unit(heading: float) -> tuple[float, float]:
    """The (east, north) unit vector of a nautical heading in degrees.

    >>> [round(v, 6) for v in unit(90.0)]
    [1.0, 0.0]
    """
    r = math.radians(heading)
    return math.sin(r), math.cos(r)


class Grid:
    """A depth grid with bilinear interpolation that is NaN off the grid and near NaN nodes.

    Parameters
    ----------
    bathymetry : object
        Anything with regular axes ``x`` (east), ``y`` (north) and ``depths`` of shape
        ``(len(y), len(x))`` (metres, positive down; NaN unknown; <= 0 land), such as
        :class:`bathymetry.Bathymetry`.
    """

    def __init__(self, bathymetry):
        self.x = np.asarray(bathymetry.x, dtype=float)
        self.y = np.asarray(bathymetry.y, dtype=float)
        self.z = np.asarray(bathymetry.depths, dtype=float)
        if self.z.shape != (len(self.y), len(self.x)) or len(self.x) < 2 or len(self.y) < 2:
            raise ValueError(f"depth grid of shape {self.z.shape} does not match its axes "
                             f"({len(self.y)} x {len(self.x)})")
        self.dx = float(self.x[1] - self.x[0])
        self.dy = float(self.y[1] - self.y[0])
        self.cell = min(self.dx, self.dy)
        self.bounds = (float(self.x[0]), float(self.y[0]), float(self.x[-1]), float(self.y[-1]))

    def depth_many(self, east, north) -> np.ndarray:
        """Bilinear depths at many positions; NaN off the grid or in a cell with a NaN node."""
        e, n = np.broadcast_arrays(np.asarray(east, dtype=float), np.asarray(north, dtype=float))
        fx = (e - self.x[0]) / self.dx
        fy = (n - self.y[0]) / self.dy
        nx, ny = len(self.x), len(self.y)
        inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
        fx = np.where(inside, fx, 0.0)
        fy = np.where(inside, fy, 0.0)
        i = np.minimum(fx.astype(np.intp), nx - 2)
        j = np.minimum(fy.astype(np.intp), ny - 2)
        tx, ty = fx - i, fy - j
        z = self.z
        south = z[j, i] + (z[j, i + 1] - z[j, i]) * tx
        north_ = z[j + 1, i] + (z[j + 1, i + 1] - z[j + 1, i]) * tx
        return np.where(inside, south + (north_ - south) * ty, np.nan)

    def smoothed(self, sigma: float) -> "Grid":
        """The grid low-passed by a Gaussian of ``sigma`` metres (unknown nodes stay unknown
        and do not leak into their neighbours: a normalised convolution over known nodes).

        A survey's noise makes its isobaths wiggle at the grid's scale, and a wiggle turns a
        smooth lap map into one that jumps; the vehicle's detector (hysteresis, confirmation)
        does not see those wiggles. Discovery models the bottom smoothed, then flies what it
        found over the bottom as it is.
        """
        from scipy.ndimage import gaussian_filter

        if not sigma > 0:
            return self
        known = np.isfinite(self.z)
        s = (sigma / self.dy, sigma / self.dx)
        weight = gaussian_filter(known.astype(float), s, mode="nearest")
        total = gaussian_filter(np.where(known, self.z, 0.0), s, mode="nearest")
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.where(known, total / weight, np.nan)
        return Grid(type("Smoothed", (), {"x": self.x, "y": self.y, "depths": z})())

    def water(self, min_depth: float) -> np.ndarray:
        """Nodes where the vehicle may go: known, and at least ``min_depth`` deep."""
        with np.errstate(invalid="ignore"):
            return np.isfinite(self.z) & (self.z >= min_depth)


@dataclass
class Hits:
    """Where rays first meet the isobath (NaN where they are lost).

    Attributes
    ----------
    east, north : numpy.ndarray
        The bounce positions.
    seg : numpy.ndarray of int
        The isobath segment hit, -1 when lost.
    going : numpy.ndarray of int
        +1 crossing to deeper water, -1 to shallower, 0 when lost.
    distance : numpy.ndarray
        Metres flown to the bounce (NaN when lost).
    """

    east: np.ndarray
    north: np.ndarray
    seg: np.ndarray
    going: np.ndarray
    distance: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        return self.seg >= 0


class _Bins:
    """The segments of an isobath and its blocking boundary binned across one heading."""

    __slots__ = ("u0", "w", "nbins", "start", "seg", "uA", "uB", "vA", "vB", "dirs")


class Isobath:
    """One isobath of a bathymetry as segments, with the blocking boundary.

    Parameters
    ----------
    bathymetry : Bathymetry or Grid
    depth : float
        The isobath, metres.
    min_depth : float
        Water shallower than this (and land, and unknown ground) blocks a ray: a vehicle
        there would abort or ground.

    Attributes
    ----------
    depth : float
    segments : numpy.ndarray, shape (K, 2, 2)
        Segment end points ``[[eA, nA], [eB, nB]]``.
    component : numpy.ndarray of int, shape (K,)
        Which polyline each segment belongs to.
    closed : numpy.ndarray of bool
        Per component: the polyline closes on itself.
    length : numpy.ndarray
        Per component: arc length, metres.
    """

    def __init__(self, bathymetry, depth: float, *, min_depth: float = 0.5):
        import contourpy

        self.grid = grid = bathymetry if isinstance(bathymetry, Grid) else Grid(bathymetry)
        self.depth = float(depth)
        self.min_depth = float(min_depth)
        z = grid.z
        gen = contourpy.contour_generator(grid.x, grid.y, z, line_type="Separate")
        lines = [np.asarray(p, dtype=float) for p in gen.lines(self.depth)]
        lines = [p for p in lines if len(p) >= 2]
        a, b, comp, closed, s0 = [], [], [], [], []
        for c, p in enumerate(lines):
            seg_a, seg_b = p[:-1], p[1:]
            keep = np.hypot(*(seg_b - seg_a).T) > 1e-12
            seg_a, seg_b = seg_a[keep], seg_b[keep]
            a.append(seg_a)
            b.append(seg_b)
            comp.append(np.full(len(seg_a), c, dtype=np.intp))
            closed.append(bool(len(p) > 2 and np.allclose(p[0], p[-1])))
        if a:
            self._a = np.concatenate(a)
            self._b = np.concatenate(b)
            self.component = np.concatenate(comp)
        else:
            self._a = self._b = np.zeros((0, 2))
            self.component = np.zeros(0, dtype=np.intp)
        self.segments = np.stack([self._a, self._b], axis=1) if len(self._a) else \
            np.zeros((0, 2, 2))
        self.closed = np.array(closed, dtype=bool)
        seglen = np.hypot(*(self._b - self._a).T)
        self._seglen = seglen
        self._tangent = (self._b - self._a) / np.maximum(seglen, 1e-300)[:, None]
        # arc length: one global axis, the components one after the other
        self._s0 = np.concatenate([[0.0], np.cumsum(seglen)])[:-1] if len(seglen) else \
            np.zeros(0)
        ncomp = len(lines)
        self.length = np.array([seglen[self.component == c].sum() for c in range(ncomp)])
        self.comp_start = np.array([self._s0[self.component == c][0] if (self.component == c).any()
                                    else 0.0 for c in range(ncomp)])
        # the deeper side of each segment: sample the grid a little to each side of its middle
        mid = 0.5 * (self._a + self._b)
        left = np.column_stack([-self._tangent[:, 1], self._tangent[:, 0]])
        eps = 0.05 * grid.cell
        zl = grid.depth_many(*(mid + eps * left).T)
        zr = grid.depth_many(*(mid - eps * left).T)
        deeper_left = np.where(np.isfinite(zl) & np.isfinite(zr), zl > zr,
                               np.where(np.isfinite(zl), zl > self.depth, zr < self.depth))
        self._deeper = np.where(deeper_left[:, None], left, -left)
        # the blocking boundary: contour at min_depth of the depths with unknown ground (NaN
        # nodes and their 8 neighbours: a cell with a NaN corner has no interpolated depth)
        unknown = ~np.isfinite(z)
        if unknown.any():
            grown = unknown.copy()
            grown[1:, :] |= unknown[:-1, :]
            grown[:-1, :] |= unknown[1:, :]
            grown[:, 1:] |= grown[:, :-1].copy()
            grown[:, :-1] |= grown[:, 1:].copy()
            unknown = grown
        if unknown.any():
            zb = np.where(unknown, -1.0, z)
            gen_b = contourpy.contour_generator(grid.x, grid.y, zb, line_type="Separate")
        else:  # every node known: the same contour generator gives the safety depth too
            gen_b = gen
        blk = [np.asarray(p, dtype=float) for p in gen_b.lines(self.min_depth) if len(p) >= 2]
        if blk:
            self._ba = np.concatenate([p[:-1] for p in blk])
            self._bb = np.concatenate([p[1:] for p in blk])
        else:
            self._ba = self._bb = np.zeros((0, 2))
        self._bins: dict[float, _Bins] = {}

    # -- parametrisation along the isobath ------------------------------------------------

    @property
    def total_length(self) -> float:
        return float(self._seglen.sum())

    def __len__(self) -> int:
        return len(self._a)

    def param(self, seg: np.ndarray, east: np.ndarray, north: np.ndarray) -> np.ndarray:
        """Global arc length of points lying on segments ``seg``."""
        seg = np.asarray(seg)
        s = self._s0[seg] + np.hypot(east - self._a[seg, 0], north - self._a[seg, 1])
        return s

    def point(self, s: np.ndarray):
        """(east, north, seg) of global arc lengths ``s``."""
        s = np.asarray(s, dtype=float)
        k = np.clip(np.searchsorted(self._s0, s, side="right") - 1, 0, len(self._s0) - 1)
        t = np.clip(s - self._s0[k], 0.0, self._seglen[k])
        p = self._a[k] + t[:, None] * self._tangent[k] if s.ndim else \
            self._a[k] + t * self._tangent[k]
        return p[..., 0], p[..., 1], k

    def comp_of(self, s: np.ndarray) -> np.ndarray:
        """Component of global arc lengths."""
        return self.component[np.clip(np.searchsorted(self._s0, s, side="right") - 1, 0,
                                      len(self._s0) - 1)]

    def arc_diff(self, s1: np.ndarray, s0: np.ndarray, comp: np.ndarray) -> np.ndarray:
        """``s1 - s0`` along one component, the short way round on a closed one."""
        d = np.asarray(s1, dtype=float) - np.asarray(s0, dtype=float)
        length = self.length[comp]
        wrap = self.closed[comp] & (length > 0)
        d = np.where(wrap, (d + 0.5 * length) % np.where(wrap, length, 1.0) - 0.5 * length, d)
        return d

    def arc_add(self, s: np.ndarray, ds: np.ndarray, comp: np.ndarray) -> np.ndarray:
        """``s + ds`` along a component (wrapping on a closed one, clamped on an open one)."""
        lo = self.comp_start[comp]
        length = self.length[comp]
        t = np.asarray(s, dtype=float) - lo + ds
        t = np.where(self.closed[comp], np.mod(t, np.maximum(length, 1e-300)),
                     np.clip(t, 0.0, length))
        return lo + t

    def tangent(self, seg: np.ndarray) -> np.ndarray:
        return self._tangent[seg]

    def deeper_normal(self, seg: np.ndarray) -> np.ndarray:
        return self._deeper[seg]

    # -- rays ------------------------------------------------------------------------------

    def _binned(self, heading: float) -> _Bins:
        key = round(float(heading) % 360.0, 9)
        bins = self._bins.get(key)
        if bins is not None:
            return bins
        de, dn = unit(key)
        pe, pn = dn, -de  # across the heading (to starboard)
        a = np.concatenate([self._a, self._ba])
        b = np.concatenate([self._b, self._bb])
        uA = a[:, 0] * pe + a[:, 1] * pn
        uB = b[:, 0] * pe + b[:, 1] * pn
        vA = a[:, 0] * de + a[:, 1] * dn
        vB = b[:, 0] * de + b[:, 1] * dn
        w = self.grid.cell
        bins = _Bins()
        if len(a) == 0:
            bins.u0, bins.w, bins.nbins = 0.0, w, 1
            bins.start = np.zeros(2, dtype=np.intp)
            bins.seg = np.zeros(0, dtype=np.intp)
        else:
            lo = np.minimum(uA, uB)
            hi = np.maximum(uA, uB)
            u0 = float(lo.min()) - w
            first = np.floor((lo - u0) / w).astype(np.intp)
            last = np.floor((hi - u0) / w).astype(np.intp)
            span = last - first + 1
            seg = np.repeat(np.arange(len(a), dtype=np.intp), span)
            offs = np.arange(len(seg)) - np.repeat(np.cumsum(span) - span, span)
            binid = np.repeat(first, span) + offs
            order = np.argsort(binid, kind="stable")
            nbins = int(last.max()) + 2
            bins.u0, bins.w, bins.nbins = u0, w, nbins
            bins.start = np.searchsorted(binid[order], np.arange(nbins + 1))
            bins.seg = seg[order]
        bins.uA, bins.uB, bins.vA, bins.vB = uA, uB, vA, vB
        # crossing direction of each isobath segment along this heading: +1 deeper, -1
        # shallower, 0 tangent; blocking segments get 2
        dots = self._deeper[:, 0] * de + self._deeper[:, 1] * dn
        dirs = np.where(dots > 1e-9, DEEPER, np.where(dots < -1e-9, SHALLOWER, 0))
        bins.dirs = np.concatenate([dirs, np.full(len(self._ba), 2)]).astype(np.int8)
        self._bins[key] = bins
        return bins

    def cast(self, east, north, heading: float, going=None, skip: Optional[float] = None
             ) -> Hits:
        """The first crossing of the isobath by rays from many starts on one heading.

        Parameters
        ----------
        east, north : array_like, shape (M,)
            The starts (NaN starts are lost).
        heading : float
            Nautical degrees.
        going : None, int or array of int
            Only crossings in this direction count (+1 deeper, -1 shallower; 0 or None:
            either). A start on the isobath itself is never its own crossing.
        skip : float, optional
            Crossings closer than this (metres) are ignored; 1e-6 of a cell by default.

        Returns
        -------
        Hits
        """
        e0 = np.asarray(east, dtype=float).ravel()
        n0 = np.asarray(north, dtype=float).ravel()
        m = len(e0)
        bins = self._binned(heading)
        de, dn = unit(heading)
        pe, pn = dn, -de
        u = e0 * pe + n0 * pn
        v = e0 * de + n0 * dn
        skip = 1e-6 * self.grid.cell if skip is None else skip
        out_seg = np.full(m, -1, dtype=np.intp)
        out_v = np.full(m, np.nan)
        with np.errstate(invalid="ignore"):
            b = np.floor((u - bins.u0) / bins.w)
        okb = np.isfinite(b) & (b >= 0) & (b < bins.nbins)
        q_all = np.nonzero(okb)[0]
        if len(q_all) and len(bins.seg):
            bi = b[q_all].astype(np.intp)
            counts = bins.start[bi + 1] - bins.start[bi]
            q = np.repeat(q_all, counts)
            offs = np.arange(len(q)) - np.repeat(np.cumsum(counts) - counts, counts)
            seg = bins.seg[np.repeat(bins.start[bi], counts) + offs]
            uA, uB = bins.uA[seg], bins.uB[seg]
            du = uB - uA
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (u[q] - uA) / du
                vv = bins.vA[seg] + t * (bins.vB[seg] - bins.vA[seg])
            valid = (du != 0) & (t >= 0) & (t <= 1) & (vv > v[q] + skip)
            d = bins.dirs[seg]
            valid &= d != 0
            if going is not None:
                g = np.broadcast_to(np.asarray(going, dtype=np.int8), (m,))[q]
                valid &= (d == 2) | (g == 0) | (d == g)
            q, seg, vv = q[valid], seg[valid], vv[valid]
            if len(q):
                order = np.lexsort((vv, q))
                q, seg, vv = q[order], seg[order], vv[order]
                first = np.ones(len(q), dtype=bool)
                first[1:] = q[1:] != q[:-1]
                qf, sf, vf = q[first], seg[first], vv[first]
                hit = sf < len(self._a)  # the isobath, not the blocking boundary
                out_seg[qf[hit]] = sf[hit]
                out_v[qf[hit]] = vf[hit]
        ok = out_seg >= 0
        dist = np.where(ok, out_v - v, np.nan)
        he = np.where(ok, e0 + dist * de, np.nan)
        hn = np.where(ok, n0 + dist * dn, np.nan)
        gd = np.zeros(m, dtype=np.int8)
        if ok.any():
            gd[ok] = bins.dirs[out_seg[ok]]
        return Hits(he, hn, out_seg, gd, dist)


@dataclass
class LapResult:
    """Laps flown from many starts.

    Attributes
    ----------
    east, north : numpy.ndarray, shape (M, laps * n)
        Every bounce, lap after lap (NaN once lost).
    seg, going : numpy.ndarray, shape (M, laps * n)
        The segment hit and the crossing direction of each bounce (-1 / 0 once lost).
    ok : numpy.ndarray of bool, shape (M,)
        Every bounce happened.
    """

    east: np.ndarray
    north: np.ndarray
    seg: np.ndarray
    going: np.ndarray
    ok: np.ndarray


def lap(isobath: Isobath, headings: Sequence[float], east, north, *, laps: int = 1,
        goings: Optional[Sequence[int]] = None) -> LapResult:
    """Fly ``laps`` laps of ``headings`` from many starts.

    Parameters
    ----------
    isobath : Isobath
    headings : sequence of float
        The heading list (nautical degrees).
    east, north : array_like, shape (M,)
        The starts.
    laps : int
    goings : sequence of int, optional
        Per leg, the crossing direction that ends it (+1 deeper, -1 shallower), as a mission's
        ``until: {crosses: D, going: ...}`` says; None: the first crossing either way.

    Returns
    -------
    LapResult
    """
    e = np.asarray(east, dtype=float).ravel().copy()
    n = np.asarray(north, dtype=float).ravel().copy()
    m, k = len(e), len(headings)
    E = np.full((m, laps * k), np.nan)
    N = np.full((m, laps * k), np.nan)
    S = np.full((m, laps * k), -1, dtype=np.intp)
    G = np.zeros((m, laps * k), dtype=np.int8)
    alive = np.isfinite(e) & np.isfinite(n)
    for step in range(laps * k):
        idx = np.nonzero(alive)[0]
        if not len(idx):
            break
        g = None if goings is None else goings[step % k]
        hits = isobath.cast(e[idx], n[idx], headings[step % k], going=g)
        ok = hits.ok
        alive[idx[~ok]] = False
        good = idx[ok]
        e[good], n[good] = hits.east[ok], hits.north[ok]
        E[good, step], N[good, step] = hits.east[ok], hits.north[ok]
        S[good, step], G[good, step] = hits.seg[ok], hits.going[ok]
    return LapResult(E, N, S, G, alive)
