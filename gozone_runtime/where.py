"""Where it can be: the set of the vehicle's possible positions, kept on line.

DESIGN section 7. The supervisor runs the proof's set (:mod:`petri.world`) on line: from the
start disc, the set is carried at every observation by the command in force (its heading
within the heading error, its speed within the speed error, the current within its bound, a
turn at :data:`petri.world.TURN_RATE` or faster after a control period), and contracted by the
fresh depth readings: a cell stays when its surveyed depth range, within the depth error, holds
the reading. A reading that no possible position explains is *inconsistent*; ``confirm`` of them
in a row mean a sensor that lies (a sounder stuck or biased, a compass off, a current beyond its
bound): :meth:`PossiblePositions.inconsistent` says so, and the supervisor aborts
``sensor_inconsistent``.

Representation. A window of the proof's raster (:class:`petri.world.CellRaster`) around the set's
bounding box, so the cost follows the set's size, not the grid's. The motion since the last
*anchor* is kept as a few phases (a convex set of velocities and a duration each); every
``every`` seconds (:data:`ANCHOR_CELLS` cells of travel, at most 30 s) the anchor moves on: the
anchored cells are dilated by the exact Minkowski sum of the phases (rounded outward to cells
once per anchor, not once per observation) and contracted by :data:`SAMPLES` readings of the
interval, each carried to the anchor by the motion since it (one dilation of the cells that
explain it). Every reading is also checked at once against the depth range of the box the
vehicle may reach before the next refresh of that test, whatever its heading (a cheap test, so
that an impossible reading never reaches the isobath detectors). The inconsistent readings in a
row are those the cheap test refused and the samples no reachable cell explains.

A reading is taken as up to ``latency`` seconds old: a cell's depth range is widened to its
neighbours within ``latency`` of travel. Unknown cells explain any reading.

>>> from bathymetry import Bathymetry
>>> from petri.world import Assumptions
>>> slope = Bathymetry.from_function(lambda e, n: 2.0 + 0.02 * e + 0 * n, (0, -60, 200, 60), 1.0)
>>> where = PossiblePositions(slope, Assumptions(speed=1.0), (50.0, 0.0), heading=90.0)
>>> for k in range(1, 51):                       # 10 s east at 1 m/s, readings of the truth
...     where.move(0.2)
...     _ = where.reading(where.time, 2.0 + 0.02 * (50.0 + 0.2 * k))
>>> where.contains(60.0, 0.0), where.inconsistent
(True, None)
>>> for k in range(3):                           # a sounder that reads 1.5 m too deep
...     where.move(0.2)
...     _ = where.reading(where.time, 2.0 + 0.02 * (60.0 + 0.2 * k) + 1.5)
>>> where.inconsistent is not None
True
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Optional

import numpy as np

from petri.world import (Assumptions, CellRaster, convex_hull, dilate_cells, disc_polygon,
                         minkowski_sum, velocity_polygon)

__all__ = ["PossiblePositions", "ANCHOR_CELLS", "SAMPLES", "TURN_STEP"]

#: cells of travel between two anchors (each anchor rounds the set outward by a cell)
ANCHOR_CELLS = 24.0
#: readings an anchor interval that contract the set (each carried to the anchor)
SAMPLES = 5
#: deg: a turn's arc of headings is rounded outward to multiples of this (fewer phases)
TURN_STEP = 5.0
_ZERO = np.zeros((1, 2))


class PossiblePositions:
    """The cells of a bathymetry the vehicle may occupy now, kept on line.

    Parameters
    ----------
    bathymetry : bathymetry.Bathymetry or petri.world.CellRaster
    assumptions : petri.world.Assumptions
        The mission's ``safety.errors`` and the named constants (:meth:`Assumptions.of`).
    start : (float, float)
        The start zone (east, north); the set starts as the disc of ``start_radius``.
    heading : float, optional
        The first command's heading (no turn before it, as in the proof).
    speed : float, optional
        The first command's speed (default the cruise speed).
    latency : float, optional
        s: how old a depth reading may be (default the ping period).
    confirm : int, optional
        Inconsistent readings in a row that mean a sensor fault (default the detection's).

    Attributes
    ----------
    time : float
        Mission time of the set (s since the start).
    readings, rejected : int
        Depth readings taken, and of those found inconsistent.
    inconsistent : str or None
        Once ``confirm`` readings in a row were inconsistent: what was seen.
    """

    def __init__(self, bathymetry, assumptions: Assumptions, start: tuple, *,
                 heading: Optional[float] = None, speed: Optional[float] = None,
                 latency: Optional[float] = None, confirm: Optional[int] = None,
                 every: Optional[float] = None):
        a = assumptions
        self.a = a
        r = bathymetry if isinstance(bathymetry, CellRaster) else CellRaster(bathymetry)
        self.raster = r
        self.confirm = int(confirm if confirm is not None else a.confirm)
        self.latency = float(a.ping_period if latency is None else latency)
        ed = a.depth_error
        lo = np.where(r.known, r.dmin - ed, -np.inf)
        hi = np.where(r.known, r.dmax + ed, np.inf)
        reach = a.ground_speed * self.latency
        if reach > 0:  # a reading of any cell within reach, a moment ago
            lo, hi = _spread(r, lo, hi, disc_polygon(reach))
        self._lo, self._hi = lo, hi
        self.every = float(every if every is not None
                           else max(2.0, min(30.0, ANCHOR_CELLS * min(r.cell) / a.ground_speed)))
        cells = r.disc(float(start[0]), float(start[1]), a.start_radius)
        rows, cols = np.flatnonzero(cells.any(axis=1)), np.flatnonzero(cells.any(axis=0))
        self._r0, self._c0 = int(rows[0]), int(cols[0])
        self._cells = cells[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1].copy()
        self.time = 0.0
        self._anchor_time = 0.0
        self._phases: list = []  # [key, shortest, longest] since the anchor, in order
        self._since = 0.0  # s since the anchor, the longest
        self._pending: list = []  # readings since the anchor: [depth, refused]
        self._samples: list = []  # (depth, index in pending, phases, last phase's times)
        self._next_sample = 0.0  # s since the anchor of the next sample
        self._streak = 0  # inconsistent readings in a row, at the last anchor
        self._quick_streak = 0  # refused by the cheap test in a row
        self.readings = self.rejected = 0
        self.inconsistent: Optional[str] = None
        self.lost: Optional[str] = None
        self._kernels: dict = {}
        self._velocities: dict = {}
        self._boxes: dict = {}
        h = 0.0 if heading is None else float(heading)
        self._psi = h
        self._arc = (h, h)  # the headings the vehicle may steer, from the last command's turn
        self._turn_start = self._turn_end = -math.inf
        v = a.speed if speed is None else float(speed)
        self._band = (v * (1 - a.speed_error), v * (1 + a.speed_error))
        self._speed = v
        self._band_end = -math.inf
        self._given = (heading, speed)
        self._fast_until = -math.inf  # the last phase holds until then
        self._quick()

    @classmethod
    def of_mission(cls, mission, plan, bathymetry, **kwargs) -> "PossiblePositions":
        """The set of a mission's plan: its assumptions, the plan's start zone and first
        heading."""
        z = mission.zones[plan.start]
        first = plan.steps[0] if plan.steps else None
        return cls(bathymetry, Assumptions.of(mission), (z.east, z.north),
                   heading=getattr(first, "heading", None), speed=mission.speed, **kwargs)

    # --- the command --------------------------------------------------------------------
    def command(self, heading: Optional[float], speed: Optional[float]) -> None:
        """A new command from now (mission time :attr:`time`): the vehicle turns the shortest
        way from any heading it may hold, and its speed moves to the new one."""
        if heading == self._given[0] and speed == self._given[1]:
            return  # the same command again (each observation)
        self._given = (heading, speed)
        self._fast_until = -math.inf
        a, t = self.a, self.time
        if heading is not None and math.isfinite(heading):
            lo, hi = self._arc_at(t)
            mid = (lo + hi) / 2
            psi = mid + (float(heading) - mid + 180.0) % 360.0 - 180.0
            if abs((psi - self._psi + 180.0) % 360.0 - 180.0) > 1e-9:  # a new heading
                lo, hi = min(lo, psi), max(hi, psi)
                if hi - lo >= 180.0 - 1e-9:  # either way round
                    lo, hi = psi - 180.0, psi + 180.0
                turned = max(psi - lo, hi - psi)
                if turned > 1e-9:
                    self._arc = (lo, hi)
                    self._turn_start = t
                    self._turn_end = t + a.control_period + turned / a.turn_rate
            self._psi = psi
        if speed is not None and math.isfinite(speed) and abs(speed - self._speed) > 1e-9:
            new = (speed * (1 - a.speed_error), speed * (1 + a.speed_error))
            lo, hi = self._band if t < self._band_end else self._steady_band()
            self._band = (min(lo, new[0]), max(hi, new[1]))
            self._band_end = t + a.control_period + 5.0 * a.stop_time
            self._speed = float(speed)

    def _steady_band(self) -> tuple:
        e = self.a.speed_error
        return (self._speed * (1 - e), self._speed * (1 + e))

    # --- time and readings --------------------------------------------------------------
    def move(self, dt: float, longest: Optional[float] = None) -> None:
        """The vehicle flew the command in force for ``dt`` s (between ``dt`` and ``longest``
        when the clock is in doubt)."""
        if self.lost or not dt >= 0.0:
            return
        longest = dt if longest is None or not longest >= dt else float(longest)
        t0, t1 = self.time, self.time + longest
        if t1 <= self._fast_until and self._phases:  # the same phase goes on
            last = self._phases[-1]
            last[1] += dt
            last[2] += longest
            self.time = t0 + dt
            self._since += longest
            return
        cuts = sorted({c for c in (self._turn_end, self._band_end) if t0 < c < t1})
        edges = [t0] + cuts + [t1]
        for u, v in zip(edges[:-1], edges[1:]):
            share = (v - u) / longest if longest > 0 else 0.0
            self._fly(self._key(u), dt * share, v - u)
        self.time = t0 + dt
        self._since += longest
        # until the next change of the heading's arc or the speed's band, the phase holds
        self._fast_until = (t1 if t1 < self._turn_end else
                            min([c for c in (self._band_end,) if c > t1], default=math.inf))

    def _arc_at(self, t: float) -> tuple:
        """The headings the vehicle may steer from ``t`` on (unwrapped degrees): in a turn,
        each heading of the arc it may have held has come toward the command by the turn rate
        since a control period after the command, not past it."""
        psi = self._psi
        if t >= self._turn_end:
            return (psi, psi)
        lo, hi = self._arc
        if hi - lo >= 360.0 - 1e-9:  # either way round: anywhere until the turn is over
            return (lo, hi)
        g = max(0.0, t - self._turn_start - self.a.control_period) * self.a.turn_rate
        return (min(psi, lo + g), max(psi, hi - g))

    def _key(self, t: float) -> tuple:
        eh = self.a.heading_error
        lo, hi = self._arc_at(t)
        if t < self._turn_end:  # TURN_STEP degrees outward: a turn's phases merge, cached
            lo = TURN_STEP * math.floor(lo / TURN_STEP - 1e-9)
            hi = TURN_STEP * math.ceil(hi / TURN_STEP + 1e-9)
        turns = 360.0 * math.floor(lo / 360.0)
        lo, hi = lo - turns, hi - turns
        vlo, vhi = self._band if t < self._band_end else self._steady_band()
        return (round(lo - eh, 6), round(hi + eh, 6), round(vlo, 6), round(vhi, 6))

    def _fly(self, key: tuple, shortest: float, longest: float) -> None:
        if self._phases and self._phases[-1][0] == key:
            self._phases[-1][1] += shortest
            self._phases[-1][2] += longest
        else:
            self._phases.append([key, shortest, longest])

    def plausible(self, depth: float) -> bool:
        """The cheap test: could a cell within reach of the set now (its box, grown by the
        travel until the test's next refresh, at any heading) give ``depth``?"""
        if self._since >= self._quick_until:
            self._quick()
        return self._qlo <= depth <= self._qhi

    def reading(self, time: float, depth: Optional[float]) -> bool:
        """A fresh depth reading at mission time ``time`` (None: none at this observation).
        Returns False when it is inconsistent by the cheap test (it must confirm nothing).
        Runs the anchor when due."""
        if self.lost:
            return True
        ok = True
        if depth is not None:
            self.readings += 1
            ok = self.plausible(depth)
            if ok:
                self._quick_streak = 0
                if self._since >= self._next_sample or self._since >= self.every:
                    # a sample: contracts the set at the anchor; its motion since is kept
                    self._samples.append((depth, len(self._pending), len(self._phases),
                                          tuple(self._phases[-1][1:]) if self._phases
                                          else (0.0, 0.0)))
                    self._next_sample = self._since + self.every / SAMPLES
            else:
                self.rejected += 1
                self._quick_streak += 1
                if self._quick_streak >= self.confirm:
                    self._say(depth, self._quick_streak, "the depths within reach of every "
                              "heading")
            self._pending.append([depth, not ok])
        if self._since >= self.every:
            self.anchor()
        return ok

    def _say(self, depth: float, streak: int, how: str) -> None:
        if self.inconsistent is not None:
            return
        e = self.extent
        where = "" if e is None else (f" (possible positions [{e[0][0]:g}, {e[0][1]:g}] to "
                                      f"[{e[1][0]:g}, {e[1][1]:g}], {self.count} cells)")
        self.inconsistent = (
            f"echosounder reading {depth:.2f} m at {self.time:.1f} s: no possible position "
            f"explains it nor the {streak - 1} reading(s) before it ({how}){where}: the sounder "
            f"or the compass lies, or the vehicle is off its assumptions ({self.a.text()})")

    # --- the anchor ---------------------------------------------------------------------
    def _piece(self, key: tuple, shortest: float, longest: float) -> np.ndarray:
        vel = self._velocity(key)
        piece = vel * shortest
        if longest > shortest + 1e-12:
            piece = minkowski_sum(piece, convex_hull(np.vstack([_ZERO, vel * (longest
                                                                           - shortest)])))
        return piece

    def _motion(self, phases=None) -> tuple:
        """(the displacement over ``phases`` (default: since the anchor), a convex polygon,
        and None)."""
        total = None
        for key, shortest, longest in (self._phases if phases is None else phases):
            piece = self._piece(key, shortest, longest)
            total = piece if total is None else minkowski_sum(total, piece)
        return (_ZERO if total is None else total), None

    def _motion_box(self) -> tuple:
        """(east0, north0, east1, north1): the box of the displacement since the anchor (the
        box of a Minkowski sum is the sum of the boxes)."""
        e0 = n0 = e1 = n1 = 0.0
        for key, shortest, longest in self._phases:
            box = self._boxes.get(key)
            if box is None:
                v = self._velocity(key)
                box = self._boxes[key] = (*v.min(axis=0).tolist(), *v.max(axis=0).tolist())
            a, b, c, d = box
            e0 += min(a * shortest, a * longest)
            n0 += min(b * shortest, b * longest)
            e1 += max(c * shortest, c * longest)
            n1 += max(d * shortest, d * longest)
        return e0, n0, e1, n1

    def anchor(self) -> None:
        """Carry the anchored cells to now and contract them by the samples since the last
        anchor, each carried to now (rounded once): a sample no cell reachable now comes from
        is inconsistent."""
        if self.lost:
            return
        phases = self._phases
        suffix = [None] * (len(phases) + 1)  # the motion over phases i.. (None: none)
        for i in range(len(phases) - 1, -1, -1):
            piece = self._piece(*phases[i])
            suffix[i] = piece if suffix[i + 1] is None else minkowski_sum(piece, suffix[i + 1])
        total = _ZERO if suffix[0] is None else suffix[0]
        pending = self._pending  # [depth, refused by the cheap test]
        cells, r0, c0 = self._dilate(total)
        verdict: dict = {}
        for depth, index, n, (shortest, longest) in self._samples:
            # the motion from the sample to now: the rest of its phase, and the later ones
            rest = suffix[n] if n < len(suffix) else None
            if n > 0:
                key, s1, l1 = phases[n - 1]
                if l1 - longest > 1e-12:
                    piece = self._piece(key, s1 - shortest, l1 - longest)
                    rest = piece if rest is None else minkowski_sum(piece, rest)
            rest = _ZERO if rest is None else rest
            keep = cells & self._explaining(depth, rest, cells.shape, r0, c0)
            verdict[index] = bool(keep.any())
            if verdict[index]:
                cells = keep
        # inconsistent in a row: the cheap test's refusals and the samples' verdicts (the
        # readings in between, past the cheap test, were not tested further)
        streak = self._streak
        for i, (depth, refused) in enumerate(pending):
            if refused:  # counted then
                streak += 1
            elif i in verdict:
                if verdict[i]:
                    streak = 0
                    continue
                self.rejected += 1
                streak += 1
            else:
                continue
            if streak >= self.confirm:
                self._say(depth, streak, "the cells the vehicle may reach from the cells that "
                          "explain the readings before")
        self._streak = streak
        self._set(cells, r0, c0)
        self._anchor_time = self.time
        self._phases = []
        self._fast_until = -math.inf
        self._since = 0.0
        self._pending = []
        self._samples = []
        self._next_sample = self.every / SAMPLES
        self._quick()

    def _explaining(self, depth: float, motion: np.ndarray, shape: tuple, r0: int,
                    c0: int) -> np.ndarray:
        """On the window (``shape`` at ``r0, c0``): the cells a vehicle may reach by
        ``motion`` from a cell that explains ``depth``."""
        kernel, kr, kc = self._kernel(motion)
        kh, kw = kernel.shape
        R, C = self.raster.shape
        h, w = shape
        y0, y1 = max(0, r0 - kr - kh + 1), min(R, r0 + h - kr)
        x0, x1 = max(0, c0 - kc - kw + 1), min(C, c0 + w - kc)
        out = np.zeros(shape, dtype=bool)
        if y1 <= y0 or x1 <= x0:
            return out
        source = (self._lo[y0:y1, x0:x1] <= depth) & (depth <= self._hi[y0:y1, x0:x1])
        full = dilate_cells(source, kernel)  # full[a, b] is the cell (y0 + kr + a, x0 + kc + b)
        a0, b0 = r0 - (y0 + kr), c0 - (x0 + kc)
        ya, xa = max(0, a0), max(0, b0)
        yb, xb = min(full.shape[0], a0 + h), min(full.shape[1], b0 + w)
        if yb > ya and xb > xa:
            out[ya - a0:yb - a0, xa - b0:xb - b0] = full[ya:yb, xa:xb]
        return out

    def _velocity(self, key: tuple) -> np.ndarray:
        v = self._velocities.get(key)
        if v is None:
            lo, hi, vlo, vhi = key
            mid = (vlo + vhi) / 2
            a = replace(self.a, speed=mid, speed_error=(vhi - vlo) / (2 * mid) if mid > 0 else 0)
            v = self._velocities[key] = velocity_polygon(a, lo, hi)
        return v

    def _kernel(self, polygon: np.ndarray) -> tuple:
        key = np.round(polygon, 4).tobytes()
        k = self._kernels.get(key)
        if k is None:
            if len(self._kernels) > 256:
                self._kernels.clear()
            k = self._kernels[key] = self.raster.kernel(polygon)
        return k

    def _dilate(self, polygon: np.ndarray) -> tuple:
        """The set's window dilated by ``polygon``: (cells, row0, col0), clipped to the raster."""
        kernel, kr, kc = self._kernel(polygon)
        full = dilate_cells(self._cells, kernel)
        r0, c0 = self._r0 + kr, self._c0 + kc
        R, C = self.raster.shape
        a0, b0 = max(0, -r0), max(0, -c0)
        a1, b1 = min(full.shape[0], R - r0), min(full.shape[1], C - c0)
        return full[a0:a1, b0:b1], r0 + a0, c0 + b0

    def _set(self, cells: np.ndarray, r0: int, c0: int) -> None:
        rows, cols = np.flatnonzero(cells.any(axis=1)), np.flatnonzero(cells.any(axis=0))
        if not len(rows):  # cannot happen (the contraction never empties it); keep the old
            return
        self._cells = cells[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1].copy()
        self._r0, self._c0 = r0 + int(rows[0]), c0 + int(cols[0])

    def _quick(self) -> None:
        """The cheap test's depth range: every cell of the box of the set carried to now,
        grown by the travel, at any heading, until the next refresh (a sample period)."""
        a, r = self.a, self.raster
        vmax = max(self._band[1], self._steady_band()[1])
        step = self.every / SAMPLES
        self._quick_until = self._since + step
        e0, n0, e1, n1 = self._motion_box()
        reach = (vmax + a.current) * (step + a.control_period)
        mx0, my0, mx1, my1 = e0 - reach, n0 - reach, e1 + reach, n1 + reach
        dx, dy = r.cell
        h, w = self._cells.shape
        R, C = r.shape
        y0 = max(0, self._r0 + int(math.floor(my0 / dy)) - 1)
        y1 = min(R, self._r0 + h + int(math.ceil(my1 / dy)) + 1)
        x0 = max(0, self._c0 + int(math.floor(mx0 / dx)) - 1)
        x1 = min(C, self._c0 + w + int(math.ceil(mx1 / dx)) + 1)
        lo, hi = self._lo[y0:y1, x0:x1], self._hi[y0:y1, x0:x1]
        self._qlo = float(lo.min()) if lo.size else -math.inf
        self._qhi = float(hi.max()) if hi.size else math.inf

    # --- what it says -------------------------------------------------------------------
    def forget(self, why: str) -> None:
        """The set no longer holds (a manual pause: the vehicle went where it was driven):
        plausibility stops for the rest of the run."""
        self.lost = why

    @property
    def count(self) -> int:
        """Cells in the set (at the last anchor, carried to now by the cells' rounding)."""
        return int(self._cells.sum())

    @property
    def cells(self) -> np.ndarray:
        """The set on the whole raster (a full-size mask: for tests and plots)."""
        out = np.zeros(self.raster.shape, dtype=bool)
        h, w = self._cells.shape
        out[self._r0:self._r0 + h, self._c0:self._c0 + w] = self._cells
        return out

    @property
    def extent(self) -> Optional[tuple]:
        """((e0, n0), (e1, n1)) of the anchored set, metres."""
        r = self.raster
        dx, dy = r.cell
        h, w = self._cells.shape
        return ((round(r.x0 + self._c0 * dx, 3), round(r.y0 + self._r0 * dy, 3)),
                (round(r.x0 + (self._c0 + w) * dx, 3), round(r.y0 + (self._r0 + h) * dy, 3)))

    def now(self) -> tuple:
        """(cells, row0, col0): the set carried to :attr:`time` (a dilation: not free)."""
        return self._dilate(self._motion()[0])

    def contains(self, east: float, north: float) -> bool:
        """Whether the set carried to now holds the point (east, north)."""
        cells, r0, c0 = self.now()
        r = self.raster
        i = int(math.floor((east - r.x0) / r.cell[0])) - c0
        j = int(math.floor((north - r.y0) / r.cell[1])) - r0
        return 0 <= j < cells.shape[0] and 0 <= i < cells.shape[1] and bool(cells[j, i])

    def summary(self) -> dict:
        """What ``/gozone/state`` and the journal say of it: ``extent``, ``cells``, the
        readings taken and found inconsistent, and whether it was lost."""
        e = self.extent
        return {"extent": [list(e[0]), list(e[1])], "cells": self.count,
                "time": round(self._anchor_time, 3), "readings": self.readings,
                "inconsistent": self.rejected, "lost": self.lost}


def _spread(r: CellRaster, lo: np.ndarray, hi: np.ndarray, polygon: np.ndarray) -> tuple:
    """Each cell's depth bounds widened to those of the cells within ``polygon`` of it."""
    kernel, kr, kc = r.kernel(polygon)
    out_lo, out_hi = lo.copy(), hi.copy()
    R, C = lo.shape
    for i, j in zip(*np.nonzero(kernel)):
        di, dj = i + kr, j + kc  # a cell (y, x) reads the cell (y - di, x - dj) too
        ys, yd = (slice(0, R - di), slice(di, R)) if di >= 0 else (slice(-di, R),
                                                                   slice(0, R + di))
        xs, xd = (slice(0, C - dj), slice(dj, C)) if dj >= 0 else (slice(-dj, C),
                                                                   slice(0, C + dj))
        np.minimum(out_lo[yd, xd], lo[ys, xs], out=out_lo[yd, xd])
        np.maximum(out_hi[yd, xd], hi[ys, xs], out=out_hi[yd, xd])
    return out_lo, out_hi
