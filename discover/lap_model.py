"""The cycle as the certificate sees it, and its lap map in floats.

:func:`cycle_model` reads a mission's cycle into :class:`CycleModel` (its legs' headings,
isobaths, directions and durations); :func:`float_crossing` and :func:`float_lap` fly it over a
:class:`~discover.intervals.BottomGrid` in ordinary floats, for the fixed point the certificate
is centred on and as the reference the interval enclosures (:mod:`discover.lap_intervals`) are
checked against; :func:`lap_factor_fd` is the lap factor by finite differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .intervals import BottomGrid

__all__ = ["NotCertifiable", "LegModel", "CycleModel", "cycle_model", "float_crossing",
           "float_lap", "lap_factor_fd"]


class NotCertifiable(ValueError):
    """A cycle the certificate cannot even be stated for (no crossing leg), bad parameters."""



# ---------------------------------------------------------------------------------------------
# The cycle as the certificate sees it

@dataclass(frozen=True)
class LegModel:
    """One leg: hold ``heading`` until the isobath ``depth`` is crossed ``going`` (+1 deeper,
    -1 shallower, 0 either way), or for ``duration`` seconds (``depth`` None)."""

    source: str
    target: str
    heading: float
    depth: Optional[float] = None
    going: int = 0
    duration: Optional[float] = None

    @property
    def crosses(self) -> bool:
        return self.depth is not None


@dataclass(frozen=True)
class CycleModel:
    """A cycle's legs, rotated so that the last one ends on an isobath (the section's)."""

    id: str
    legs: tuple
    speed: float
    hysteresis: float
    zones: dict  # zone id -> (east, north) from the mission
    min_depth: float = 0.0  # the mission's safety depth: shallower water ends the mission

    @property
    def section_zone(self) -> str:
        return self.legs[-1].target


def cycle_model(mission, cycle_id: str) -> CycleModel:
    """The :class:`CycleModel` of a mission's cycle.

    ``elapsed`` legs are translations at the mission speed; ``elapsed_as`` legs last as long as
    the mission expects the leg they copy to take (its ``cost``, or their ``default``).

    Raises
    ------
    NotCertifiable
        The cycle has no leg that ends on an isobath (a dead-reckoning loop: its lap map is a
        translation, lap factor 1, never a contraction).
    """
    from reasoning.mission import Crosses, Elapsed, ElapsedAs

    cycle = mission.cycles[cycle_id]
    legs = []
    for leg in cycle.legs:
        u = leg.until
        if isinstance(u, Crosses):
            going = {"deeper": 1, "shallower": -1, None: 0}[u.going]
            legs.append(LegModel(leg.source, leg.target, leg.heading, depth=u.depth,
                                 going=going))
        elif isinstance(u, Elapsed):
            legs.append(LegModel(leg.source, leg.target, leg.heading, duration=u.seconds))
        elif isinstance(u, ElapsedAs):
            if u.default is not None:
                duration = u.default
            else:
                copied = mission.leg(*u.source) or next(
                    (s for s in mission.steps if s.key == tuple(u.source)), None)
                duration = copied.cost if copied is not None else leg.cost
            legs.append(LegModel(leg.source, leg.target, leg.heading, duration=duration))
        else:  # pragma: no cover - the loader knows no other condition
            raise NotCertifiable(f"cycle {cycle_id}: leg {leg.source} -> {leg.target}: unknown "
                                 "arrival condition")
    last = max((i for i, leg in enumerate(legs) if leg.crosses), default=None)
    if last is None:
        raise NotCertifiable(f"not certifiable: cycle {cycle_id} has no leg that ends on an "
                             "isobath (a dead-reckoning loop is a translation, lap factor 1)")
    legs = legs[last + 1:] + legs[:last + 1]
    zones = {z: (mission.zones[z].east, mission.zones[z].north) for z in cycle.zones}
    return CycleModel(cycle_id, tuple(legs), float(mission.speed),
                      float(mission.detection.hysteresis), zones,
                      float(mission.safety.min_depth))


# ---------------------------------------------------------------------------------------------
# The lap map in floats (the fixed point, and the reference the intervals are checked against)

def _unit(heading: float) -> np.ndarray:
    r = math.radians(heading)
    return np.array([math.sin(r), math.cos(r)])


def float_crossing(grid: BottomGrid, start, heading: float, depth: float, going: int,
                   hysteresis: float = 0.0, max_distance: Optional[float] = None,
                   offset: float = 0.0, min_depth: float = 0.0):
    """Where a vehicle holding ``heading`` from ``start`` bounces on the isobath ``depth``.

    The detector arms once the depth is on the near side by more than ``hysteresis`` (shallower
    for ``going=+1``, deeper for -1; with 0 the first side reached), then fires on the first
    depth at or beyond the isobath; the crossing is refined by bisection.

    Parameters
    ----------
    grid : BottomGrid
    start : (east, north)
    heading : float
        Nautical degrees.
    depth : float
        The isobath, metres.
    going : {+1, -1, 0}
    hysteresis : float
    max_distance : float, optional
        How far to look; the grid's diagonal by default.
    offset : float
        Added to the grid's depths (a depth error).
    min_depth : float
        Water shallower than this before the crossing stops the vehicle (the mission's safety
        depth), as land (depth <= 0) does.

    Returns
    -------
    (numpy.ndarray or None, str)
        The bounce ``[east, north]`` and ``""``, or None and why not (``"land"``: land or
        water shallower than ``min_depth``, ``"unknown"``: unknown cells or off the grid,
        ``"none"``: no crossing).
    """
    p = np.asarray(start, dtype=float)
    u = _unit(heading)
    if max_distance is None:
        max_distance = math.hypot(grid.x1 - grid.x0, grid.y1 - grid.y0)
    step = grid.cell / 8.0
    total = int(math.ceil(max_distance / step)) + 1
    chunk = 256
    while True:  # sample in growing chunks: most crossings are near
        count = min(chunk, total)
        s = np.arange(count) * step
        d = grid.depth_many(p[0] + s * u[0], p[1] + s * u[1]) + offset
        if count == total:
            break
        f = (d - depth) * (going or 1.0)
        if going and (np.flatnonzero(f < -hysteresis).size and
                      (f[np.argmax(f < -hysteresis):] >= 0).any()) or not np.isfinite(d).all():
            break
        chunk *= 4
    side = going
    if side == 0:
        first = np.flatnonzero(np.abs(d - depth) > hysteresis)
        if not first.size or not np.isfinite(d[first[0]]):
            return None, "none" if not first.size else "unknown"
        side = 1 if d[first[0]] < depth else -1
    f = side * (d - depth)  # < 0 near side, >= 0 fired
    bad = ~np.isfinite(d) | (d <= 0.0) | (d < min_depth)
    armed = np.flatnonzero(f < -hysteresis)
    if not armed.size:
        return None, _why(d, bad, len(d))
    a = armed[0]
    fired = np.flatnonzero(f[a:] >= 0.0)
    end = a + fired[0] if fired.size else len(d)
    if bad[:end].any():
        return None, _why(d, bad, end)
    if not fired.size:
        return None, "none"
    lo, hi = float(s[end - 1]), float(s[end])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        q = p + mid * u
        if side * (grid.depth(q[0], q[1]) + offset - depth) >= 0.0:
            hi = mid
        else:
            lo = mid
    return p + hi * u, ""


def _why(d, bad, end) -> str:
    k = np.flatnonzero(bad[:end])
    if not k.size:
        return "none"
    return "unknown" if not np.isfinite(d[k[0]]) else "land"


def float_lap(grid: BottomGrid, model: CycleModel, start, errors: Sequence[float] = (),
              offsets: Sequence[float] = ()):
    """One lap of the cycle from ``start`` (the section zone's position): the bounces.

    ``errors[i]`` (degrees) is added to leg ``i``'s heading, ``offsets[i]`` (metres) to the
    depth on leg ``i``'s crossing. Returns ``(points, why)``: the end of each leg, or None
    and the reason of :func:`float_crossing` with the leg.
    """
    p = np.asarray(start, dtype=float)
    points = []
    for i, leg in enumerate(model.legs):
        heading = leg.heading + (errors[i] if i < len(errors) else 0.0)
        if leg.crosses:
            p, why = float_crossing(grid, p, heading, leg.depth, leg.going, model.hysteresis,
                                    offset=offsets[i] if i < len(offsets) else 0.0,
                                    min_depth=model.min_depth)
            if p is None:
                return None, f"leg {leg.source} -> {leg.target}: {why}"
        else:
            p = p + model.speed * leg.duration * _unit(heading)
        points.append(p)
    return points, ""


def _fixed_point(grid: BottomGrid, model: CycleModel):
    """The float fixed point of the lap map near the mission's zones, and its bounces."""
    p = np.array(model.zones[model.section_zone], dtype=float)
    tol = 1e-9 * (grid.cell + 1.0)
    moves = []
    for _ in range(200):
        points, why = float_lap(grid, model, p)
        if points is None:
            return None, why
        q = points[-1]
        moves.append(float(np.hypot(*(q - p))))
        p = q
        if moves[-1] < tol:
            break
        if len(moves) > 20 and moves[-1] > 0.5 * moves[-11]:
            break  # not converging fast (neutral, slow or periodic): the secant steps decide
    # a few secant steps on the section coordinate for slowly contracting cycles
    u = _unit(model.legs[-1].heading)
    n = np.array([u[1], -u[0]])
    for _ in range(20):
        g0 = _section_map(grid, model, p, n, 0.0)
        if g0 is None:
            break
        h = 1e-3 * grid.cell
        g1 = _section_map(grid, model, p, n, h)
        if g1 is None or abs(g0) < tol:
            break
        slope = (g1 - g0) / h - 1.0
        if abs(slope) < 1e-6:
            break
        q = _section_point(grid, model, p, n, -g0 / slope)
        if q is None:
            break
        p = q
    points, why = float_lap(grid, model, p)
    if points is None:
        return None, why
    return points, ""


def _section_point(grid, model, p, n, w):
    """The point of the section at offset ``w``: the last leg's ray through ``p + w n``."""
    leg = model.legs[-1]
    u = _unit(leg.heading)
    back = 4.0 * grid.cell + 2.0 * model.hysteresis / max(_slope_along(grid, p, u), 1e-6)
    start = p + w * n - back * u
    q, _ = float_crossing(grid, start, leg.heading, leg.depth, leg.going, 0.0,
                          max_distance=3.0 * back)
    return q


def _slope_along(grid, p, u) -> float:
    h = 0.25 * grid.cell
    a = grid.depth(*(p - h * u))
    b = grid.depth(*(p + h * u))
    v = abs(b - a) / (2 * h)
    return v if math.isfinite(v) else 0.0


def _section_map(grid, model, p, n, w):
    """``g(w) - w`` in floats on the section through the fixed point guess ``p``."""
    q = _section_point(grid, model, p, n, w)
    if q is None:
        return None
    points, _ = float_lap(grid, model, q)
    if points is None:
        return None
    return float(n @ (points[-1] - p)) - w


def lap_factor_fd(grid: BottomGrid, model: CycleModel, fixed, h: float = 0.05) -> float:
    """The derivative ``g'`` of the section map at ``fixed``, by a central difference (floats)."""
    u = _unit(model.legs[-1].heading)
    n = np.array([u[1], -u[0]])
    a = _section_map(grid, model, fixed, n, -h)
    b = _section_map(grid, model, fixed, n, h)
    return ((b + h) - (a - h)) / (2 * h)
