"""Transitions between cycles: open-loop legs that land inside the next cycle's capture region.

A transition leaves a zone of one cycle on a fixed heading for a fixed time (``until:
{elapsed: T}``) and must end within the capture radius of a zone of the next cycle, from where
flying that cycle converges to it. :func:`find_transition` finds the heading and the time by
shooting: it flies the leg in the project's kinematic simulator (:class:`vehicles.sim.KinematicSim`,
the Folaga's turn rate, starting on the heading of the leg that arrived at the zone, at cruise
speed), measures where it ends, corrects the heading and the time, and flies again. A leg is
kept only if it ends within ``fraction`` of the target zone's capture radius and stays in water
at least ``min_depth`` deep, known, on the grid, all the way.

:func:`connect` joins the chosen cycles: pairs of cycles by increasing distance, as in
Kruskal's spanning tree, each pair joined both ways (so that any visiting order can be flown),
trying the closest zone pairs first.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from .mission_writer import zone_id

__all__ = ["find_transition", "connect"]


def _bearing(a, b) -> float:
    return math.degrees(math.atan2(b[0] - a[0], b[1] - a[1])) % 360.0


def _fly(seabed, start, heading_in: float, heading: float, elapsed: float, speed: float,
         dt: float = 0.2):
    from vehicles.sim import FOLAGA, KinematicSim
    from vehicles.protocol import Command

    sim = KinematicSim(seabed, profile=FOLAGA, speed=speed, dt=dt, east=float(start[0]),
                       north=float(start[1]), heading=float(heading_in), depth_sigma=0.0,
                       seed=0, record_every=max(1, int(round(2.0 / dt))))
    sim.command(Command(heading=float(heading), speed=float(speed)))
    sim.advance(elapsed)
    tr = sim.trajectory.as_arrays()
    return (sim.east, sim.north), np.asarray(tr["east"]), np.asarray(tr["north"])


def find_transition(grid, source: tuple, heading_in: float, target: tuple, radius: float, *,
                    speed: float = 1.0, min_depth: float = 0.5, fraction: float = 0.5,
                    tries: int = 6, dt: float = 0.2) -> Optional[dict]:
    """An open-loop leg from ``source`` landing within ``fraction * radius`` of ``target``.

    Parameters
    ----------
    grid : discover.lapmap.Grid
        The depths (NaN off the grid), also the simulator's seabed.
    source, target : (east, north)
    heading_in : float
        The vehicle's heading on arrival at ``source``.
    radius : float
        The capture radius at ``target``, metres.
    dt : float
        The simulator's time step, seconds (coarser on a coarser survey).

    Returns
    -------
    dict or None
        ``{"heading", "elapsed", "landing": [e, n], "miss"}``; None when no leg lands close
        enough or one leaves safe water.
    """
    seabed = _Seabed(grid)
    dist = math.hypot(target[0] - source[0], target[1] - source[1])
    if dist < 1e-6:
        return None
    heading = _bearing(source, target)
    elapsed = dist / speed
    best = None
    for _ in range(tries):
        end, te, tn = _fly(seabed, source, heading_in, heading, elapsed, speed, dt)
        miss_e, miss_n = target[0] - end[0], target[1] - end[1]
        miss = math.hypot(miss_e, miss_n)
        if best is None or miss < best[0]:
            best = (miss, heading, elapsed, end, te, tn)
        if miss <= 0.05 * radius:
            break
        ue, un = math.sin(math.radians(heading)), math.cos(math.radians(heading))
        along = miss_e * ue + miss_n * un
        across = miss_e * un - miss_n * ue
        elapsed = max(1.0, elapsed + along / speed)
        heading = (heading + math.degrees(math.atan2(across, max(dist, 1.0)))) % 360.0
    miss, heading, elapsed, end, te, tn = best
    if not miss <= fraction * radius:
        return None
    depths = grid.depth_many(te, tn)
    if not (np.isfinite(depths).all() and (depths >= min_depth).all()):
        return None
    return {"heading": heading, "elapsed": elapsed, "landing": [end[0], end[1]], "miss": miss}


class _Seabed:
    """The grid as the simulator's seabed (NaN off the grid: no bottom found)."""

    def __init__(self, grid):
        self.grid = grid

    def depth(self, east: float, north: float) -> float:
        return float(self.grid.depth_many(east, north))


def connect(grid, cycles: Sequence, *, speed: float = 1.0, min_depth: float = 0.5,
            max_length: float = 1000.0, candidates: int = 4, dt: float = 0.2) -> list:
    """Transitions joining ``cycles`` (both ways along a spanning tree), as mission dicts.

    Pairs of cycles whose nearest zones are more than ``max_length`` metres apart are not
    tried; ``dt`` is the simulator's time step (see :func:`find_transition`).

    Returns
    -------
    list of dict
        ``{"from", "to", "heading", "elapsed", "landing", "miss", "from_cycle", "to_cycle"}``.
        Cycles that could not be joined are left out of every transition (the caller drops
        them if the mission must be connected).
    """
    n = len(cycles)
    parent = list(range(n))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    pairs = []
    for i in range(n):
        for j in range(i + 1, n):
            bi, bj = np.asarray(cycles[i].bounces), np.asarray(cycles[j].bounces)
            d = np.hypot(bi[:, None, 0] - bj[None, :, 0], bi[:, None, 1] - bj[None, :, 1])
            pairs.append((float(d.min()), i, j, d))
    pairs.sort(key=lambda p: p[0])
    out = []
    for dmin, i, j, d in pairs:
        if root(i) == root(j) or dmin > max_length:
            continue
        order = np.dstack(np.unravel_index(np.argsort(d, axis=None), d.shape))[0][:candidates]
        there = back = None
        for ki, kj in order:
            if there is None:
                there = _leg(grid, cycles[i], int(ki), cycles[j], int(kj), speed, min_depth, dt)
            if back is None:
                back = _leg(grid, cycles[j], int(kj), cycles[i], int(ki), speed, min_depth, dt)
            if there and back:
                break
        if there and back:
            out += [there, back]
            parent[root(i)] = root(j)
    return out


def _leg(grid, ca, ka: int, cb, kb: int, speed: float, min_depth: float,
         dt: float = 0.2) -> Optional[dict]:
    a = tuple(np.asarray(ca.bounces)[ka])
    b = tuple(np.asarray(cb.bounces)[kb])
    heading_in = ca.headings[ka - 1]  # the leg arriving at zone ka
    radii = cb.capture_radii or (cb.capture_radius,) * len(cb.bounces)
    t = find_transition(grid, a, heading_in, b, float(radii[kb]), speed=speed,
                        min_depth=min_depth, dt=dt)
    if t is None:
        return None
    t.update({"from": zone_id(ca.id, ka), "to": zone_id(cb.id, kb), "from_cycle": ca.id,
              "to_cycle": cb.id})
    return t
