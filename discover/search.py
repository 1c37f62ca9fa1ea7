"""Search the stable cycles of a bathymetry: heading lists, isobaths, the report's filters.

Given isobaths and heading lists (or a lattice of headings to build the lists from), the search
finds every attracting fixed point of each list's lap map on each isobath
(:func:`discover.cycles.fixed_points`), measures its capture radius, and filters the cycles as
the report's task 5 does:

1. cycles with a side shorter than ``min_side`` are dropped;
2. cycles too close to a better one (Hausdorff distance between their tracks below
   ``min_distance``; the better has the smaller lap factor) are dropped;
3. at most the ``max_cycles`` largest (by enclosed area) are kept (the coverage choice of
   :mod:`discover.coverage` picks among them instead when an area is to be covered).

Every default length comes from the survey's scale (:class:`discover.scale.SurveyScale`: the
grid's cell and the survey's extent) unless given in metres, so that a shape scaled up finds
the same cycles; a lap longer than ``max_lap`` seconds at ``speed`` is dropped too.

Cycles with a grazing crossing (a leg meeting or leaving the isobath at less than
``min_angle`` degrees, 5 by default, above the +/-3 deg heading error a mission's safety
assumes: there a small heading or depth error moves the bounce far), cycles whose lap factor
is above ``max_lap_factor`` and cycles that do not hold their starts are not stable enough to
fly and are dropped too. A cycle holds its starts when its capture disc
(:attr:`Cycle.capture_radius`) reaches ``min_capture`` (by default :func:`capture_floor`) or,
failing that, its capture along the isobath (:attr:`Cycle.isobath_capture`: starts on the
isobath either side of its best zone) reaches ``min_capture`` (by default a cell: the
report's stable cycle is one its neighbouring starts converge to, and a cell is the grid's
neighbour); the disc alone measures nil on a cycle whose zone sits in a corner of a basin,
where the disc holds the isobath's far side too.

Heading lists from a lattice (``lattice`` degrees apart, lists of 3 and 4) skip what cannot
close or is neutral: a heading repeated or reversed by the next leg (the vehicle comes back
along the same line, every start a cycle of its own), and lists whose headings all lie within
a half-plane (the legs could never close). Rotations of one list give the same cycles, so only
the rotation that starts with its smallest heading is searched.

What each filter drops is told: :func:`search` appends to its ``rejected`` list one record
per dropped cycle, ``{"isobath", "headings", "reason", "value", "limit", "detail"}`` (see
:func:`rejection`).

The work is a list of independent tasks (one per isobath and first heading) handed to a
``map`` callable: the builtin :func:`map` by default, or a Dask executor's ``map`` (see
``gozone discover --workers``).
"""

from __future__ import annotations

import functools
import hashlib
import math
import itertools
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .cycles import (Cycle, capture_arcs_of, fixed_points, measure_capture,
                     measure_isobath_capture, refine)
from .lapmap import Grid, Isobath
from .scale import SurveyScale

__all__ = ["SearchOptions", "heading_lists", "why_excluded", "search", "filter_cycles",
           "default_isobaths", "capture_arcs", "refine_on", "rejection", "REASONS",
           "capture_floor"]

# why a stable cycle found was not kept, and the unit of its value and limit
REASONS = {
    "lap_factor": "its lap factor is not below --max-lap-factor",
    "side": "a side is shorter than --min-side (m)",
    "angle": "a leg grazes the isobath, below --min-angle (deg)",
    "capture": "it holds too few starts: its capture disc below --min-capture (m; by default "
               "a cell and 5 % of its shortest side) and its capture along the isobath too "
               "(by default a cell)",
    "lap_time": "a lap lasts longer than --max-lap (s)",
    "near_better": "it is within --min-distance of a better cycle (m, Hausdorff)",
    "coverage": "it adds too little of --area (fraction of the area)",
    "max_cycles": "--max-cycles were chosen before it",
    "flight": "the simulated vehicle does not keep it",
    "no_transition": "no transition joins it to the other cycles (m, the nearest zone)",
}


def rejection(cycle, reason: str, value=None, limit=None, detail: str = "") -> dict:
    """One record of a cycle dropped, as ``discover --json`` prints it in ``rejected``."""
    def num(v):
        return None if v is None else round(float(v), 6)

    return {"isobath": float(cycle.isobath), "headings": [float(h) for h in cycle.headings],
            "reason": reason, "value": num(value), "limit": num(limit),
            "detail": detail or REASONS.get(reason, reason),
            "bounces": [[round(float(e), 3), round(float(n), 3)] for e, n in cycle.bounces]}


@dataclass
class SearchOptions:
    """What to search and how to filter (metres, degrees).

    Attributes
    ----------
    isobaths : sequence of float
    heading_lists : sequence of sequence of float, optional
        Explicit lists; None: build them from the lattice.
    lattice : float
        Degrees between lattice headings.
    sizes : sequence of int
        Lengths of lattice lists.
    min_depth : float
        Water shallower than this blocks a leg (the mission's ``safety.min_depth``).
    spacing : float, optional
        Metres of isobath between starts (default: the grid's cell).
    max_lap_factor : float
    min_side, min_distance, min_capture : float, optional
        Metres; None: from the survey's scale (:class:`discover.scale.SurveyScale`).
    min_angle : float
        Degrees: cycles with a leg meeting or leaving the isobath at a smaller angle (a
        grazing crossing) are dropped.
    max_cycles : int, optional
    speed : float
        The vehicle's speed, m/s (for ``max_lap``).
    max_lap : float, optional
        Seconds: cycles whose lap (straight legs) lasts longer are dropped; None: no limit.
    max_capture : float, optional
        Metres: the largest capture radius measured; None: from the survey's scale.
    """

    isobaths: Sequence[float] = ()
    heading_lists: Optional[Sequence[Sequence[float]]] = None
    lattice: float = 45.0
    sizes: Sequence[int] = (3, 4)
    min_depth: float = 0.5
    spacing: Optional[float] = None
    max_lap_factor: float = 0.9
    min_side: Optional[float] = None
    min_distance: Optional[float] = None
    min_capture: Optional[float] = None
    min_angle: float = 5.0
    max_cycles: Optional[int] = None
    speed: float = 1.0
    max_lap: Optional[float] = None
    max_capture: Optional[float] = None

    def scaled(self, scale: SurveyScale) -> "SearchOptions":
        """A copy with every length not given taken from ``scale``."""
        import dataclasses

        return dataclasses.replace(
            self,
            min_side=scale.min_side if self.min_side is None else self.min_side,
            min_distance=scale.min_distance if self.min_distance is None
            else self.min_distance,
            min_capture=self.min_capture,  # None: per cycle, see capture_floor
            max_capture=scale.max_capture if self.max_capture is None else self.max_capture)


def capture_floor(cell: float, shortest_side: float) -> float:
    """The smallest capture radius a cycle may have when none is given: a cell (less is
    below what the grid tells), and 5 % of its own shortest side (a cycle is judged by its
    own size, not by the survey's: a small basin's cycle on a wide survey is as good)."""
    return max(float(cell), 0.05 * float(shortest_side))


def why_excluded(headings: Sequence[float]) -> Optional[str]:
    """Why a heading list cannot give a usable cycle, or None.

    >>> why_excluded([0, 180, 90])
    'legs 1 and 2 are opposite (0 and 180)'
    >>> why_excluded([0, 45, 90])
    'every heading lies within a half-plane: the legs cannot close'
    >>> why_excluded([0, 90])
    'every heading lies within a half-plane: the legs cannot close'
    >>> why_excluded([0, 120, 240]) is None
    True
    """
    h = [float(v) % 360.0 for v in headings]
    n = len(h)
    if n < 2:
        return "a cycle needs at least 2 headings"
    for k in range(n):
        a, b = h[k], h[(k + 1) % n]
        d = (b - a) % 360.0
        if min(d, 360.0 - d) < 1e-9:
            return f"legs {k + 1} and {(k + 1) % n + 1} repeat heading {a:g}"
        if abs(d - 180.0) < 1e-9:
            return f"legs {k + 1} and {(k + 1) % n + 1} are opposite ({a:g} and {b:g})"
    # the legs close only if the origin is inside the hull of the directions: no gap of
    # 180 degrees or more between consecutive directions
    s = sorted(h)
    gaps = [(s[(i + 1) % n] - s[i]) % 360.0 for i in range(n)]
    if max(gaps) >= 180.0 - 1e-9:  # two legs close only when opposite: excluded above
        return "every heading lies within a half-plane: the legs cannot close"
    return None


def heading_lists(lattice: float = 45.0, sizes: Sequence[int] = (3, 4)) -> list:
    """Heading lists on a lattice, one rotation of each, the excluded ones left out.

    >>> len(heading_lists(90.0, (4,)))  # only 0, 90, 180, 270 and its mirror 0, 270, 180, 90
    2
    """
    if not (0 < lattice <= 180):
        raise ValueError(f"the heading lattice step must be in (0, 180] degrees, not {lattice}")
    count = int(round(360.0 / lattice))
    base = [round(k * 360.0 / count, 9) for k in range(count)]
    out = []
    for n in sizes:
        for combo in itertools.product(range(count), repeat=n):
            if combo[0] != min(combo):
                continue
            rot = min(combo[k:] + combo[:k] for k in range(n))
            if rot != combo:
                continue
            hl = tuple(base[k] for k in combo)
            if why_excluded(hl) is None:
                out.append(hl)
    return out


def default_isobaths(bathymetry, min_depth: float = 0.5, count: int = 3) -> list:
    """``count`` round isobaths spread over the water's depths (quartiles, to 0.5 m)."""
    z = np.asarray(bathymetry.depths, dtype=float)
    with np.errstate(invalid="ignore"):
        water = z[np.isfinite(z) & (z > min_depth)]
    if not len(water):
        return []
    qs = np.quantile(water, np.linspace(0, 1, count + 2)[1:-1])
    levels = sorted({round(float(q) * 2) / 2 for q in qs if q > min_depth + 0.25})
    return [v for v in levels if v > min_depth]


# -- the tasks ---------------------------------------------------------------------------------

_ISOBATHS: dict = {}


def _isobath(grid: Grid, token: str, depth: float, min_depth: float) -> Isobath:
    key = (token, float(depth), float(min_depth))
    iso = _ISOBATHS.get(key)
    if iso is None:
        if len(_ISOBATHS) > 16:
            _ISOBATHS.clear()
        iso = _ISOBATHS[key] = Isobath(grid, depth, min_depth=min_depth)
    return iso


def grid_token(grid: Grid) -> str:
    """A digest of the grid, so that worker processes can cache its isobaths."""
    h = hashlib.blake2b(digest_size=12)
    h.update(np.ascontiguousarray(grid.z).tobytes())
    h.update(np.array([grid.x[0], grid.y[0], grid.dx, grid.dy]).tobytes())
    return h.hexdigest()


def find_task(grid: Grid, token: str, options: SearchOptions, task) -> tuple:
    """The stable cycles of some heading lists on one isobath, through the filters that
    need no flight (lap factor, side, angle, lap time); capture not measured.

    ``options`` has its lengths resolved (:meth:`SearchOptions.scaled`). Returns ``(found,
    rejected)``, a :func:`rejection` record for each cycle dropped.
    """
    depth, lists = task
    iso = _isobath(grid, token, depth, options.min_depth)
    found, rejected = [], []
    for hl in lists:
        for c in fixed_points(iso, hl, spacing=options.spacing, max_lap_factor=1.0):
            if not c.lap_factor < options.max_lap_factor:
                rejected.append(rejection(c, "lap_factor", c.lap_factor,
                                          options.max_lap_factor))
                continue
            side = float(c.sides.min())
            if side < options.min_side:
                rejected.append(rejection(c, "side", side, options.min_side))
                continue
            if c.crossing_angle < options.min_angle:
                rejected.append(rejection(c, "angle", c.crossing_angle, options.min_angle))
                continue
            if options.max_lap is not None and c.period(options.speed) > options.max_lap:
                rejected.append(rejection(c, "lap_time", c.period(options.speed),
                                          options.max_lap))
                continue
            found.append(c)
    return found, rejected


def capture_task(grid: Grid, token: str, options: SearchOptions, cycles) -> tuple:
    """The capture filter on ``cycles`` (found on ``grid``): the disc measured, and when it
    is below the floor the capture along the isobath; returns ``(kept, rejected)``."""
    kept, rejected = [], []
    for c in cycles:
        iso = _isobath(grid, token, c.isobath, options.min_depth)
        side = float(c.sides.min())
        reach = min(0.5 * side, options.max_capture)
        measure_capture(iso, c, arcs=False, max_radius=reach)
        floor = options.min_capture if options.min_capture is not None else \
            capture_floor(iso.grid.cell, side)
        if c.capture_radius >= floor:
            kept.append(c)
            continue
        # the disc fails: the isobath may hold (a zone in a basin's corner)
        measure_isobath_capture(iso, c, max_radius=reach)
        along = options.min_capture if options.min_capture is not None else iso.grid.cell
        if c.isobath_capture >= along:
            kept.append(c)
        else:
            rejected.append(rejection(c, "capture", c.isobath_capture, along,
                                      f"its capture disc ({c.capture_radius:.3g} m) is below "
                                      f"{floor:.3g} m and its capture along the isobath "
                                      f"({c.isobath_capture:.3g} m) below {along:.3g} m"))
    return kept, rejected


def search_task(grid: Grid, token: str, options: SearchOptions, task) -> tuple:
    """One task: the stable cycles of some heading lists on one isobath, every per-cycle
    filter applied (capture measured); returns ``(kept, rejected)``."""
    found, rejected = find_task(grid, token, options, task)
    kept, dropped = capture_task(grid, token, options, found)
    return kept, rejected + dropped


def search(bathymetry, options: SearchOptions, map: Callable = map,
           rejected: Optional[list] = None, bottom=None) -> list:
    """Every stable cycle of ``bathymetry`` for ``options``, filtered (see the module).

    Parameters
    ----------
    bathymetry : Bathymetry or Grid
        The bottom searched: a smoothed model of the survey, or the survey itself.
    bottom : Bathymetry or Grid, optional
        The survey as it is, when ``bathymetry`` is its smoothed model: the model's cycles
        are moved to where their legs settle on it (:func:`discover.cycles.refine`), it is
        searched too, and a cycle found on both is kept as the survey has it (the model's
        smoothing rounds a basin's corners and shortens a short side, and can lose a cycle
        the bottom as it is holds; the survey's own noise breaks some of its lap maps, which
        the model finds). ``found_on`` says which bottom gave each cycle.
    options : SearchOptions
    map : callable
        ``map(fn, items)`` returning the results in order: the builtin, or a Dask
        executor's.
    rejected : list, optional
        Receives a :func:`rejection` record for every cycle a filter dropped.

    Returns
    -------
    list of Cycle
        Best lap factor first, with ids ``c1``, ``c2``, ... in that order.
    """
    grid = bathymetry if isinstance(bathymetry, Grid) else Grid(bathymetry)
    options = options.scaled(SurveyScale.of(grid))
    lists = options.heading_lists
    if lists is None:
        lists = heading_lists(options.lattice, options.sizes)
    else:
        lists = [tuple(float(h) % 360.0 for h in hl) for hl in lists]
    groups: dict = {}
    for hl in lists:
        groups.setdefault(hl[0], []).append(hl)
    tasks = [(float(d), groups[h]) for d in options.isobaths for h in sorted(groups)]
    survey = None if bottom is None else \
        (bottom if isinstance(bottom, Grid) else Grid(bottom))
    if survey is not None and survey is not grid:
        cycles, dropped = _both(grid, survey, options, tasks, map)
    else:
        fn = functools.partial(search_task, grid, grid_token(grid), options)
        parts = list(map(fn, tasks))
        cycles = [c for kept, _ in parts for c in kept]
        dropped = [r for _, out in parts for r in out]
        for c in cycles:
            c.found_on = "survey" if survey is not None else c.found_on
    if rejected is not None:
        rejected.extend(dropped)
    cycles = filter_cycles(cycles, min_distance=options.min_distance,
                           max_cycles=options.max_cycles, rejected=rejected)
    for k, c in enumerate(cycles, start=1):
        c.id = f"c{k}"
    return cycles


def _same_cycle(a_headings, a_bounces, b_headings, b_bounces, tol: float) -> bool:
    """One cycle twice: the same heading list and every zone of one within ``tol`` of a
    zone of the other, both ways."""
    if tuple(a_headings) != tuple(b_headings):
        return False
    a = np.asarray(a_bounces, dtype=float)
    b = np.asarray(b_bounces, dtype=float)
    if not len(a) or not len(b):
        return False
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    return bool(d.min(axis=1).max() <= tol and d.min(axis=0).max() <= tol)


def _on_either(model: tuple, survey: tuple, options: SearchOptions, item) -> tuple:
    """``(task_fn, k, arg)``: ``task_fn`` (:func:`find_task` or :func:`capture_task`) on the
    model (``k`` = 0) or on the survey (1), each a ``(grid, token)``."""
    fn, k, arg = item
    grid, token = survey if k else model
    return fn(grid, token, options, arg)


def _both(model: Grid, survey: Grid, options: SearchOptions, tasks, map) -> tuple:
    """The cycles of the model and of the survey (see :func:`search`), each found once:
    both bottoms are searched through the filters that need no flight, a model cycle the
    survey repeats (same heading list, every zone within three cells) gives way to the
    survey's, and the capture is measured once per cycle, on the bottom that gave it; the
    model's own cycles are then refined on the survey. Returns ``(kept, rejected)``, each
    cycle accounted for once."""
    mtoken, stoken = grid_token(model), grid_token(survey)
    bottoms = functools.partial(_on_either, (model, mtoken), (survey, stoken), options)
    parts = list(map(bottoms, [(find_task, k, t) for k in (0, 1) for t in tasks]))
    mparts, sparts = parts[:len(tasks)], parts[len(tasks):]
    tol = 3.0 * survey.cell  # the model's zones are a smoothing's width off the survey's
    sfound = [c for f, _ in sparts for c in f]

    def repeated(h, b, pool):
        return any(_same_cycle(h, b, o.headings, o.bounces, tol) for o in pool)

    own = [[c for c in f if not repeated(c.headings, c.bounces, sfound)] for f, _ in mparts]
    parts = list(map(bottoms, [(capture_task, 1, f) for f, _ in sparts]
                     + [(capture_task, 0, f) for f in own]))
    skept, mkept = parts[:len(sparts)], parts[len(sparts):]
    kept = []
    for k, _ in skept:
        for c in k:
            c.found_on = "survey"
            kept.append(c)
    model_kept = []
    for k, _ in mkept:
        for c in k:
            c.found_on = "model"
            refine(_isobath(survey, stoken, c.isobath, options.min_depth), c)
            model_kept.append(c)
    kept += model_kept
    srecs = [r for _, rs in sparts for r in rs] + [r for _, rs in skept for r in rs]
    mrecs = [r for _, rs in mparts for r in rs] + [r for _, rs in mkept for r in rs]
    out = [r for r in srecs  # the survey dropped it, the model keeps it: not dropped
           if not any(_same_cycle(r["headings"], r["bounces"], c.headings,
                                  c.model_bounces if c.model_bounces is not None
                                  else c.bounces, tol) for c in model_kept)]
    for r in mrecs:  # the model dropped it: unless the survey found it (kept or dropped)
        if repeated(r["headings"], r["bounces"], sfound):
            continue
        if any(_same_cycle(r["headings"], r["bounces"], q["headings"], q["bounces"], tol)
               for q in srecs):
            continue
        out.append(r)
    return kept, out


def capture_arcs(bathymetry, cycles: Sequence[Cycle], min_depth: float = 0.5) -> None:
    """Fill in the capture arcs of ``cycles`` (for plots), on the bottom they were found on;
    their capture radii are left as they are."""
    grid = bathymetry if isinstance(bathymetry, Grid) else Grid(bathymetry)
    token = grid_token(grid)
    for c in cycles:
        c.capture_arcs = capture_arcs_of(_isobath(grid, token, c.isobath, min_depth), c)


def refine_on(bathymetry, cycles: Sequence[Cycle], min_depth: float = 0.5) -> int:
    """Move each cycle's zones to where its legs settle on ``bathymetry`` (see
    :func:`discover.cycles.refine`); returns how many moved."""
    grid = bathymetry if isinstance(bathymetry, Grid) else Grid(bathymetry)
    token = grid_token(grid)
    return sum(bool(refine(_isobath(grid, token, c.isobath, min_depth), c)) for c in cycles)


def filter_cycles(cycles: Sequence[Cycle], *, min_side: float = 0.0, min_distance: float = 0.0,
                  max_cycles: Optional[int] = None, rejected: Optional[list] = None) -> list:
    """The report's filters: sides too short, cycles too close to a better one, the largest.

    Returns the kept cycles, best (smallest) lap factor first; with ``max_cycles``, the
    largest by enclosed area among them, still in that order. ``rejected`` receives a
    :func:`rejection` record for each cycle dropped.
    """
    def drop(c, *why):
        if rejected is not None:
            rejected.append(rejection(c, *why))

    import shapely

    kept: list = []
    tracks: list = []
    for c in sorted(cycles, key=lambda c: (c.lap_factor, -c.capture_radius)):
        if float(c.sides.min()) < min_side:
            drop(c, "side", float(c.sides.min()), min_side)
            continue
        line = shapely.LineString(c.track)
        near = min((line.hausdorff_distance(t) for t in tracks), default=math.inf)
        if near < min_distance:
            drop(c, "near_better", near, min_distance)
            continue
        kept.append(c)
        tracks.append(line)
    if max_cycles is not None and len(kept) > max_cycles:
        big = sorted(kept, key=lambda c: -c.area)[:max_cycles]
        for c in kept:
            if not any(c is b for b in big):
                drop(c, "max_cycles", None, max_cycles)
        kept = [c for c in kept if any(c is b for b in big)]
    return kept
