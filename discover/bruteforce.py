"""The report's brute-force search for stable cycles (task 5, section 3.3.1.2), kept as the
reference the fast lap map (:mod:`discover.lapmap`, :mod:`discover.cycles`) is tested and
benchmarked against.

It follows the report's steps as written:

- *binarisation*: a grid node is on the isobath (1) when its depth is within ``margin`` of
  ``D``; the other nodes are water (0), land or unknown, kept apart (a ray that reaches land,
  unknown ground or water shallower than the safety depth before the isobath is lost, and so is
  one that reaches the grid's edge: neither is a bounce);
- *bounce*: a line drawn from the start on the heading to the grid's edge, on an array the size
  of the map (a DDA line, as ``skimage.draw.line`` draws it), multiplied by the binary map: the
  non-zero products are the intersections; the first one after the start's own band is the
  bounce;
- a *complete sequence* is the list of bounces of one pass over the headings; a *pseudo-cycle*
  one whose last bounce is an ``eps``-neighbour of its start; an *m-pseudo-cycle* one that can
  be iterated ``m`` times;
- a *stable cycle* is a sequence that repeats (each bounce an ``eps``-neighbour of the same
  bounce a lap before) and to which neighbouring starts converge, their bounces getting closer
  to the cycle's lap after lap.

Deliberately straightforward (a full-size array per line, as the report did): its cost grows
with the grid's area for every line, which is what bench/discover.py measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

__all__ = ["BruteForce", "BruteCycle"]

WATER, ISOBATH, LAND, UNKNOWN = 0, 1, 2, 3


@dataclass
class BruteCycle:
    """A stable cycle found by brute force: its bounces (metres) and the starts that reached
    it."""

    headings: tuple
    bounces: np.ndarray
    starts: list = field(default_factory=list)

    @property
    def track(self) -> np.ndarray:
        return np.vstack([self.bounces, self.bounces[:1]])


class BruteForce:
    """The binarised map of one isobath and the report's sequence search on it.

    Parameters
    ----------
    bathymetry : object with ``x``, ``y``, ``depths``
    isobath : float
    margin : float
        Half-width of the isobath band, metres of depth.
    min_depth : float
        Shallower water blocks a line like land.
    """

    def __init__(self, bathymetry, isobath: float, margin: float, min_depth: float = 0.5):
        self.x = np.asarray(bathymetry.x, dtype=float)
        self.y = np.asarray(bathymetry.y, dtype=float)
        z = np.asarray(bathymetry.depths, dtype=float)
        self.isobath = float(isobath)
        known = np.isfinite(z)
        with np.errstate(invalid="ignore"):
            band = known & (np.abs(z - isobath) <= margin)
            shallow = known & (z < min_depth)
        self.classes = np.full(z.shape, WATER, dtype=np.int8)
        self.classes[band] = ISOBATH
        self.classes[shallow] = LAND
        self.classes[~known] = UNKNOWN
        self.binary = (self.classes == ISOBATH).astype(np.float64)
        self.blocked = ((self.classes == LAND) | (self.classes == UNKNOWN)).astype(np.float64)
        self.lines_drawn = 0

    # -- pixels and metres ---------------------------------------------------------------

    def pixel(self, east: float, north: float) -> tuple:
        dx = self.x[1] - self.x[0]
        dy = self.y[1] - self.y[0]
        return (int(round((north - self.y[0]) / dy)), int(round((east - self.x[0]) / dx)))

    def metres(self, rc) -> tuple:
        return (float(self.x[rc[1]]), float(self.y[rc[0]]))

    def band_pixels(self) -> np.ndarray:
        """(row, col) of every isobath pixel."""
        return np.argwhere(self.classes == ISOBATH)

    # -- one bounce ----------------------------------------------------------------------

    def _line(self, r0: int, c0: int, heading: float):
        """Pixels of the line from (r0, c0) on ``heading`` to the grid's edge, in order."""
        ny, nx = self.binary.shape
        de, dn = math.sin(math.radians(heading)), math.cos(math.radians(heading))
        ts = []
        for d, p, hi in ((dn, r0, ny - 1), (de, c0, nx - 1)):
            if d > 1e-12:
                ts.append((hi - p) / d)
            elif d < -1e-12:
                ts.append(-p / d)
        t = min(ts)
        r1, c1 = r0 + t * dn, c0 + t * de
        n = int(max(abs(r1 - r0), abs(c1 - c0))) + 1
        rr = np.clip(np.round(np.linspace(r0, r1, n)).astype(np.intp), 0, ny - 1)
        cc = np.clip(np.round(np.linspace(c0, c1, n)).astype(np.intp), 0, nx - 1)
        return rr, cc

    def next_bounce(self, rc, heading: float) -> Optional[tuple]:
        """The bounce from pixel ``rc`` on ``heading``, or None (lost)."""
        r0, c0 = rc
        rr, cc = self._line(r0, c0, heading)
        image = np.zeros_like(self.binary)  # the line drawn on a map-sized array
        image[rr, cc] = 1.0
        self.lines_drawn += 1
        hits = image * self.binary  # intersections by multiplication
        walls = image * self.blocked
        on_line = hits[rr, cc] > 0
        blocked = walls[rr, cc] > 0
        k = 0
        while k < len(rr) and on_line[k]:  # leave the start's own band first
            k += 1
        for j in range(k, len(rr)):
            if blocked[j]:
                return None
            if on_line[j]:
                return (int(rr[j]), int(cc[j]))
        return None  # the grid's edge: lost, never a bounce

    def sequence(self, rc, headings: Sequence[float], laps: int) -> Optional[list]:
        """Bounces of ``laps`` passes over ``headings`` from ``rc``; None once lost."""
        out = []
        p = tuple(rc)
        for _ in range(laps):
            for h in headings:
                p = self.next_bounce(p, h)
                if p is None:
                    return None
                out.append(p)
        return out

    # -- cycles --------------------------------------------------------------------------

    def stable_cycles(self, starts, headings: Sequence[float], *, laps: int = 8,
                      eps: float = 2.5, neighbourhood: float = 6.0,
                      min_travel: float = 3.0) -> list:
        """The stable cycles reached from ``starts`` (pixels).

        Parameters
        ----------
        starts : sequence of (row, col)
        headings : sequence of float
        laps : int
            Iterations ``m`` of each complete sequence.
        eps : float
            The neighbour threshold of equation 3.12, pixels.
        neighbourhood : float
            Starts closer than this (pixels) are neighbours.
        min_travel : float
            A start converges (rather than sitting where it began) when its first bounces were
            at least this far (pixels) from the cycle's.

        Returns
        -------
        list of BruteCycle
        """
        n = len(headings)
        finals = []
        for rc in starts:
            seq = self.sequence(rc, headings, laps)
            if seq is None or laps < 2:
                continue
            arr = np.array(seq, dtype=float).reshape(laps, n, 2)
            last, before = arr[-1], arr[-2]
            # a cycle: the last lap repeats the one before (every bounce eps-neighbours) and
            # closes (a pseudo-cycle: its last bounce is where its first leg started)
            if np.hypot(*(last - before).T).max() > eps:
                continue
            if np.hypot(*(last[-1] - before[-1])) > eps:
                continue
            dist = np.array([np.hypot(*(arr[i] - last).T).max() for i in range(laps)])
            travel = float(dist[0])
            shrinking = bool(np.all(np.diff(dist) <= eps))
            finals.append((tuple(rc), last, travel, shrinking))
        cycles: list = []
        for rc, last, travel, shrinking in finals:
            for c in cycles:
                if np.hypot(*(c["last"] - last).T).max() <= eps:
                    c["members"].append((rc, travel, shrinking))
                    break
            else:
                cycles.append({"last": last, "members": [(rc, travel, shrinking)]})
        out = []
        for c in cycles:
            movers = [m for m in c["members"] if m[1] >= min_travel and m[2]]
            if not movers:
                continue
            # neighbouring starts converge: two starts within the neighbourhood, one of them
            # having come from further than min_travel
            pts = np.array([m[0] for m in c["members"]], dtype=float)
            ok = False
            for m in movers:
                d = np.hypot(*(pts - np.array(m[0], dtype=float)).T)
                if ((d > 0) & (d <= neighbourhood)).any():
                    ok = True
                    break
            if not ok:
                continue
            bounces = np.array([self.metres(tuple(int(v) for v in p))
                                for p in np.roll(c["last"], 1, axis=0)])
            out.append(BruteCycle(tuple(float(h) for h in headings), bounces,
                                  [m[0] for m in c["members"]]))
        return out
