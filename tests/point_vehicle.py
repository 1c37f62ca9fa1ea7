"""An independent point vehicle, the reference discovery is checked against (no Go-Zone code).

It reads the grid itself (bilinear depths over ``x``, ``y``, ``depths[j, i]``), flies each leg
as a straight ray marched a quarter of a cell at a time and refined by bisection, and ends the
leg on the first crossing of the isobath in the leg's own direction (``+1``: going deeper,
``-1``: going shallower), as the mission's ``until: {crosses: D, going: ...}`` does. A leg
that meets water shallower than ``min_depth``, unknown ground or the grid's edge first is lost.

:func:`confirmed_cycles` takes candidate cycles (the report's brute force's) and keeps those
this vehicle confirms: flown from the candidate's first bounce and from two starts on the
isobath two cells either side of it, the three runs settle (the last two laps agree within a
quarter of a cell) on one closed cycle (within a cell of each other) near the candidate's.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PointVehicle", "confirmed_cycles"]


class PointVehicle:
    """Straight legs on a gridded bottom, each ending on its own crossing of ``isobath``."""

    def __init__(self, bathymetry, isobath: float, min_depth: float = 0.5):
        self.x = np.asarray(bathymetry.x, dtype=float)
        self.y = np.asarray(bathymetry.y, dtype=float)
        self.z = np.asarray(bathymetry.depths, dtype=float)
        self.cell = float(min(self.x[1] - self.x[0], self.y[1] - self.y[0]))
        self.isobath = float(isobath)
        self.min_depth = float(min_depth)

    def depth(self, e, n) -> np.ndarray:
        """Bilinear depth at points; NaN off the grid or next to an unknown node."""
        e = np.atleast_1d(np.asarray(e, dtype=float))
        n = np.atleast_1d(np.asarray(n, dtype=float))
        fx = (e - self.x[0]) / (self.x[1] - self.x[0])
        fy = (n - self.y[0]) / (self.y[1] - self.y[0])
        nx, ny = len(self.x), len(self.y)
        out = np.full(e.shape, np.nan)
        inside = (fx >= 0) & (fx <= nx - 1) & (fy >= 0) & (fy <= ny - 1)
        i = np.clip(np.floor(fx[inside]).astype(int), 0, nx - 2)
        j = np.clip(np.floor(fy[inside]).astype(int), 0, ny - 2)
        tx, ty = fx[inside] - i, fy[inside] - j
        z = self.z
        out[inside] = ((1 - tx) * (1 - ty) * z[j, i] + tx * (1 - ty) * z[j, i + 1]
                       + (1 - tx) * ty * z[j + 1, i] + tx * ty * z[j + 1, i + 1])
        return out

    def going(self, p, heading: float) -> int:
        """The crossing that ends a leg leaving ``p`` (on the isobath) on ``heading``: into
        deeper water it ends going shallower (-1), into shallower water going deeper (+1)."""
        u = np.array([math.sin(math.radians(heading)), math.cos(math.radians(heading))])
        ahead = self.depth(*(np.asarray(p) + self.cell * u))[0]
        return -1 if ahead > self.isobath else +1

    def leg(self, p, heading: float, going: int):
        """Where the leg from ``p`` ends, or None when it is lost."""
        u = np.array([math.sin(math.radians(heading)), math.cos(math.radians(heading))])
        reach = math.hypot(self.x[-1] - self.x[0], self.y[-1] - self.y[0])
        step = 0.25 * self.cell
        chunk = 256 * step
        t0 = 0.0
        while t0 < reach:  # march a chunk at a time (legs are short beside the grid)
            t = t0 + np.arange(0.0, chunk + step, step)
            d = self.depth(p[0] + t * u[0], p[1] + t * u[1]) - self.isobath
            # the crossing in the leg's direction: going deeper, d goes from < 0 to >= 0;
            # going shallower, from > 0 to <= 0 (sign flipped)
            s = d * going
            with np.errstate(invalid="ignore"):
                cross = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
                stop = np.nonzero(~np.isfinite(d) | (d + self.isobath < self.min_depth))[0]
            # a crossing at the very start (the start on the isobath) is skipped
            cross = cross[t[cross] > 0.5 * self.cell]
            if len(cross):
                k = int(cross[0])
                if len(stop) and stop[0] <= k + 1:
                    return None
                break
            if len(stop):
                return None
            t0 += chunk
        else:
            return None
        lo, hi = t[k], t[k + 1]
        for _ in range(14):
            mid = 0.5 * (lo + hi)
            v = (self.depth(p[0] + mid * u[0], p[1] + mid * u[1])[0] - self.isobath) * going
            if v < 0:
                lo = mid
            else:
                hi = mid
        return np.asarray(p, dtype=float) + hi * u

    def fly(self, start, headings, goings, laps: int = 30):
        """The bounces of up to ``laps`` laps from ``start`` (array laps x legs x 2; fewer
        once three laps agree within a thousandth of a cell), or None once lost."""
        p = np.asarray(start, dtype=float)
        out = []
        for _ in range(laps):
            lap = []
            for h, g in zip(headings, goings):
                p = self.leg(p, h, g)
                if p is None:
                    return None
                lap.append(p)
            out.append(lap)
            if len(out) >= 3 and all(np.hypot(*(np.subtract(out[-1], out[-m])).T).max()
                                     < 1e-3 * self.cell for m in (2, 3)):
                break  # settled: further laps repeat it
        return np.asarray(out)

    def on_isobath_near(self, p, offset: float):
        """The point of the isobath ``offset`` metres of arc along it from ``p`` (signed;
        ``p`` itself is first brought onto the isobath), walked half a cell at a time."""
        q = self._step(p, 0.0)
        steps = int(math.ceil(abs(offset) / (0.5 * self.cell)))
        for _ in range(steps):
            if q is None:
                return None
            q = self._step(q, offset / steps)
        return q

    def _step(self, p, offset: float):
        """A point of the isobath about ``offset`` metres along the tangent from ``p``."""
        p = np.asarray(p, dtype=float)
        h = 0.25 * self.cell
        ge = (self.depth(p[0] + h, p[1])[0] - self.depth(p[0] - h, p[1])[0]) / (2 * h)
        gn = (self.depth(p[0], p[1] + h)[0] - self.depth(p[0], p[1] - h)[0]) / (2 * h)
        if not (math.isfinite(ge) and math.isfinite(gn)) or math.hypot(ge, gn) == 0:
            return None
        g = np.array([ge, gn]) / math.hypot(ge, gn)
        q = p + offset * np.array([-g[1], g[0]])
        for _ in range(20):  # back onto the isobath along the gradient (Newton)
            dz = self.depth(*q)[0] - self.isobath
            if not math.isfinite(dz):
                return None
            q = q - dz / math.hypot(ge, gn) * g
        return q


def _track_distance(a, b) -> float:
    """Hausdorff distance between two closed tracks (their bounces, in order)."""
    import shapely

    la = shapely.LineString(np.vstack([a, a[:1]]))
    lb = shapely.LineString(np.vstack([b, b[:1]]))
    return float(la.hausdorff_distance(lb))


def confirmed_cycles(bathymetry, candidates, isobath: float, min_depth: float = 0.5,
                     laps: int = 30):
    """The candidates (with ``headings`` and ``bounces``) this vehicle confirms, distinct.

    Returns a list of ``(headings, bounces)``: the settled bounces (flying order, the first
    the end of the last leg, i.e. where the first leg starts).
    """
    v = PointVehicle(bathymetry, isobath, min_depth)
    cell = v.cell
    out = []
    for c in candidates:
        b = np.asarray(c.bounces, dtype=float)
        heads = tuple(float(h) for h in c.headings)
        snapped = [v.on_isobath_near(p, 0.0) for p in b]  # a pixel is up to a cell off
        if any(p is None for p in snapped):
            continue
        goings = [v.going(p, h) for p, h in zip(snapped, heads)]
        ends = []
        for off in (0.0, 2.0 * cell, -2.0 * cell):
            s = v.on_isobath_near(b[0], off)
            run = None if s is None else v.fly(s, heads, goings, laps)
            if run is None or np.hypot(*(run[-1] - run[-2]).T).max() > 0.25 * cell:
                break
            ends.append(np.vstack([run[-1][-1:], run[-1][:-1]]))
        if len(ends) < 3:
            continue
        if max(_track_distance(ends[0], e) for e in ends[1:]) > cell:
            continue  # starts two cells apart end on different cycles
        if _track_distance(ends[0], b) > 3 * cell:
            continue  # settles, but not on what the candidate showed
        if all(h != heads or _track_distance(ends[0], e) > 2 * cell for h, e in out):
            out.append((heads, ends[0]))
    return out
