"""A gridded bottom as float and interval functions: depth and slope over boxes.

The certificate of :mod:`discover.certify` reasons on the bathymetry's *bilinear interpolant*:
in each grid cell the depth is ``z00 (1-tx)(1-ty) + z10 tx (1-ty) + z01 (1-tx) ty + z11 tx ty``
(``tx, ty`` in [0, 1] across the cell). Over an axis-aligned box, :meth:`BottomGrid.box` gives
the range of that interpolant and of its two partial derivatives. For a box that touches at
most 100 cells the range is exact (plain floats up to 9 cells, numpy beyond): a bilinear
function attains its extremes over a rectangle at the rectangle's corners, and its partial
derivatives are linear in the other coordinate, so evaluating the corners of the box's part in
every cell it touches is exact. For larger boxes it is the range of the node values and cell
slopes of the cells it touches (looser, but valid: the interpolant is a convex combination of
a cell's nodes). The ranges are then widened outward by far more than the few ulps the
floating-point evaluation can be off (``_SLACK``), so they enclose the true values.

Where the interpolant is not defined the grid says so instead of guessing: a box that leaves
the grid is ``"off-grid"``, one that touches a cell with a NaN node is ``"unknown"`` (DESIGN 7:
off-grid is unknown, never shallow; the grid's edge must never act as an isobath). Land
(depth <= 0) is an ordinary value: the caller decides what a ray may cross.

>>> g = BottomGrid([0.0, 1.0, 2.0], [0.0, 1.0], [[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
>>> g.depth(0.5, 0.5), g.depth(3.0, 0.5)
(1.5, nan)
>>> e = g.box(0.25, 1.5, 0.0, 1.0)
>>> [round(v, 6) for v in e.depth], [round(v, 6) for v in e.slope_east]
([1.25, 2.5], [1.0, 1.0])
>>> g.box(1.5, 2.5, 0.0, 1.0)
'off-grid'
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Union

import numpy as np

from bathymetry.grid import bilinear

__all__ = ["BottomGrid", "BoxEnclosure"]

_EXACT_CELLS = 100  # boxes of at most this many cells get the exact range
_SLACK = 1e-9  # outward widening: of a box in cell units, of a value relative to its scale


@dataclass(frozen=True)
class BoxEnclosure:
    """Ranges of the interpolated depth and its slopes over a box (floats, lo <= hi).

    ``slope_east`` and ``slope_north`` are the partial derivatives (metres of depth per
    metre); across a cell edge, where the interpolant has a kink, both sides' slopes are in.
    """

    depth: tuple[float, float]
    slope_east: tuple[float, float]
    slope_north: tuple[float, float]


class BottomGrid:
    """The bilinear bottom of a regular grid, NaN-aware, as float and box functions.

    Parameters
    ----------
    x, y : array_like
        Evenly spaced increasing node coordinates east and north, metres.
    depths : array_like, shape (len(y), len(x))
        Depth at the nodes, metres, positive down; NaN for unknown; <= 0 is land.

    Raises
    ------
    ValueError
        Axes not evenly spaced and increasing, or a grid of the wrong shape.
    """

    def __init__(self, x, y, depths):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        z = np.asarray(depths, dtype=float)
        if x.ndim != 1 or y.ndim != 1 or len(x) < 2 or len(y) < 2 or z.shape != (len(y), len(x)):
            raise ValueError("a bottom grid needs axes of at least 2 nodes and depths of shape "
                             "(len(y), len(x))")
        if (np.diff(x) <= 0).any() or (np.diff(y) <= 0).any():
            raise ValueError("grid axes must be increasing")
        self.x, self.y, self.z = x, y, z
        self.x0, self.y0 = float(x[0]), float(y[0])
        self.x1, self.y1 = float(x[-1]), float(y[-1])
        self.nx, self.ny = len(x), len(y)
        self.dx = (self.x1 - self.x0) / (self.nx - 1)
        self.dy = (self.y1 - self.y0) / (self.ny - 1)
        finite = z[np.isfinite(z)]
        self.scale = float(np.abs(finite).max()) if finite.size else 1.0
        # a cell is unknown when any of its four nodes is
        nan = ~np.isfinite(z)
        self._bad_cell = nan[:-1, :-1] | nan[1:, :-1] | nan[:-1, 1:] | nan[1:, 1:]
        # prefix sums of unknown cells: "any unknown cell in a block" in O(1)
        self._bad_sum = np.zeros((self.ny, self.nx), dtype=np.int64)
        self._bad_sum[1:, 1:] = np.cumsum(np.cumsum(self._bad_cell, axis=0), axis=1)
        self._rows = z.tolist()
        with np.errstate(invalid="ignore"):
            corners = np.stack([z[:-1, :-1], z[:-1, 1:], z[1:, :-1], z[1:, 1:]])
            self._cell_lo, self._cell_hi = corners.min(axis=0), corners.max(axis=0)
            gx = np.stack([z[:-1, 1:] - z[:-1, :-1], z[1:, 1:] - z[1:, :-1]]) / self.dx
            gy = np.stack([z[1:, :-1] - z[:-1, :-1], z[1:, 1:] - z[:-1, 1:]]) / self.dy
            self._gx_lo, self._gx_hi = gx.min(axis=0), gx.max(axis=0)
            self._gy_lo, self._gy_hi = gy.min(axis=0), gy.max(axis=0)

    @classmethod
    def of(cls, bathymetry) -> "BottomGrid":
        """The grid of a :class:`bathymetry.Bathymetry` (its ``x``, ``y``, ``depths``)."""
        return cls(bathymetry.x, bathymetry.y, bathymetry.depths)

    @property
    def cell(self) -> float:
        """The smaller node spacing, metres."""
        return min(self.dx, self.dy)

    # -- floats --------------------------------------------------------------------------

    def depth_many(self, east, north) -> np.ndarray:
        """Bilinear depth at positions; NaN off the grid and in unknown cells."""
        e, n = np.broadcast_arrays(np.asarray(east, dtype=float), np.asarray(north, dtype=float))
        fx = (e - self.x0) / self.dx
        fy = (n - self.y0) / self.dy
        inside = (fx >= 0) & (fx <= self.nx - 1) & (fy >= 0) & (fy <= self.ny - 1)
        fx = np.where(inside, fx, 0.0)
        fy = np.where(inside, fy, 0.0)
        i = np.minimum(fx.astype(np.intp), self.nx - 2)
        j = np.minimum(fy.astype(np.intp), self.ny - 2)
        return np.where(inside, bilinear(self.z, i, j, fx - i, fy - j), np.nan)

    def depth(self, east: float, north: float) -> float:
        """Bilinear depth at one position; NaN off the grid and in unknown cells."""
        return float(self.depth_many(east, north))

    # -- boxes ---------------------------------------------------------------------------

    def box(self, east_lo: float, east_hi: float, north_lo: float,
            north_hi: float) -> Union[BoxEnclosure, str]:
        """Enclose the interpolated depth and slopes over a box.

        Parameters
        ----------
        east_lo, east_hi, north_lo, north_hi : float
            The box, metres (lo <= hi).

        Returns
        -------
        BoxEnclosure or str
            The ranges, or ``"off-grid"`` (the box is not inside the grid) or ``"unknown"``
            (it touches a cell with an unknown node).
        """
        if not (math.isfinite(east_lo) and math.isfinite(east_hi) and math.isfinite(north_lo)
                and math.isfinite(north_hi)):
            return "off-grid"
        fx_lo = (east_lo - self.x0) / self.dx - _SLACK
        fx_hi = (east_hi - self.x0) / self.dx + _SLACK
        fy_lo = (north_lo - self.y0) / self.dy - _SLACK
        fy_hi = (north_hi - self.y0) / self.dy + _SLACK
        if fx_lo < -2 * _SLACK or fy_lo < -2 * _SLACK or fx_hi > self.nx - 1 + 2 * _SLACK \
                or fy_hi > self.ny - 1 + 2 * _SLACK:
            return "off-grid"
        fx_lo, fy_lo = max(fx_lo, 0.0), max(fy_lo, 0.0)
        fx_hi, fy_hi = min(fx_hi, self.nx - 1.0), min(fy_hi, self.ny - 1.0)
        i0 = min(int(fx_lo), self.nx - 2)
        i1 = min(int(fx_hi), self.nx - 2)
        j0 = min(int(fy_lo), self.ny - 2)
        j1 = min(int(fy_hi), self.ny - 2)
        s = self._bad_sum
        if s[j1 + 1, i1 + 1] - s[j0, i1 + 1] - s[j1 + 1, i0] + s[j0, i0]:
            return "unknown"
        pad = _SLACK * (self.scale + 1.0)
        gpad = pad / self.cell
        if (i1 - i0 + 1) * (j1 - j0 + 1) <= 9:  # small boxes: plain floats beat numpy
            return self._box_small(fx_lo, fx_hi, fy_lo, fy_hi, i0, i1, j0, j1, pad, gpad)
        if (i1 - i0 + 1) * (j1 - j0 + 1) <= _EXACT_CELLS:
            return self._box_exact(fx_lo, fx_hi, fy_lo, fy_hi, i0, i1, j0, j1, pad, gpad)
        # larger boxes: the extremes of the cells they touch (node values, cell slopes)
        block = (slice(j0, j1 + 1), slice(i0, i1 + 1))
        return BoxEnclosure(
            (float(self._cell_lo[block].min()) - pad, float(self._cell_hi[block].max()) + pad),
            (float(self._gx_lo[block].min()) - gpad, float(self._gx_hi[block].max()) + gpad),
            (float(self._gy_lo[block].min()) - gpad, float(self._gy_hi[block].max()) + gpad))

    def _box_small(self, fx_lo, fx_hi, fy_lo, fy_hi, i0, i1, j0, j1, pad, gpad):
        rows = self._rows
        dlo = glo = hlo = math.inf
        dhi = ghi = hhi = -math.inf
        for j in range(j0, j1 + 1):
            ua = min(max(fy_lo - j, 0.0), 1.0)
            ub = min(max(fy_hi - j, 0.0), 1.0)
            r0, r1 = rows[j], rows[j + 1]
            for i in range(i0, i1 + 1):
                ta = min(max(fx_lo - i, 0.0), 1.0)
                tb = min(max(fx_hi - i, 0.0), 1.0)
                z00, z10, z01, z11 = r0[i], r0[i + 1], r1[i], r1[i + 1]
                for tx in (ta, tb):
                    for ty in (ua, ub):
                        v = z00 * (1 - tx) * (1 - ty) + z10 * tx * (1 - ty) + \
                            z01 * (1 - tx) * ty + z11 * tx * ty
                        dlo, dhi = min(dlo, v), max(dhi, v)
                for ty in (ua, ub):
                    g = (z10 - z00) * (1 - ty) + (z11 - z01) * ty
                    glo, ghi = min(glo, g), max(ghi, g)
                for tx in (ta, tb):
                    g = (z01 - z00) * (1 - tx) + (z11 - z10) * tx
                    hlo, hhi = min(hlo, g), max(hhi, g)
        return BoxEnclosure((dlo - pad, dhi + pad),
                            (glo / self.dx - gpad, ghi / self.dx + gpad),
                            (hlo / self.dy - gpad, hhi / self.dy + gpad))

    def _box_exact(self, fx_lo, fx_hi, fy_lo, fy_hi, i0, i1, j0, j1, pad, gpad):
        ii = np.arange(i0, i1 + 1, dtype=float)
        jj = np.arange(j0, j1 + 1, dtype=float)
        # the box's part of each cell, in cell units: tx in [ta, tb], ty in [ua, ub]
        t = np.minimum(np.maximum(np.stack([fx_lo - ii, fx_hi - ii]), 0.0), 1.0)[:, None, :]
        v = np.minimum(np.maximum(np.stack([fy_lo - jj, fy_hi - jj]), 0.0), 1.0)[:, :, None]
        z = self.z
        z00 = z[j0:j1 + 1, i0:i1 + 1]
        ex = z[j0:j1 + 1, i0 + 1:i1 + 2] - z00
        ey = z[j0 + 1:j1 + 2, i0:i1 + 1] - z00
        exy = z[j0 + 1:j1 + 2, i0 + 1:i1 + 2] - z00 - ex - ey
        # the four corners of each part: (tx, ty) in {ta, tb} x {ua, ub}
        corners = z00 + ex * t[:, None] + ey * v[None] + exy * (t[:, None] * v[None])
        gx = ex + exy * v  # d/dtx is linear in ty, d/dty in tx: extremes at the part's edges
        gy = ey + exy * t
        return BoxEnclosure(
            (float(corners.min()) - pad, float(corners.max()) + pad),
            (float(gx.min()) / self.dx - gpad, float(gx.max()) / self.dx + gpad),
            (float(gy.min()) / self.dy - gpad, float(gy.max()) / self.dy + gpad))
