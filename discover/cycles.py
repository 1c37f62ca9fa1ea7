"""Stable cycles: the fixed points of a lap map, their lap factor and their capture region.

:func:`fixed_points` samples the lap map ``G`` of a heading list along every component of an
isobath (one start per ``spacing`` metres of arc), brackets the points where ``G(s) - s``
changes sign going down on a continuous branch (every start of the bracket bounces on the same
components in the same directions), refines them by bisection, and keeps those whose lap factor
``|G'(s)|`` (a central difference) is below ``max_lap_factor``: a downward crossing with
``|G'| < 1`` is exactly an attracting fixed point.

:func:`measure_capture` then measures, for each zone of a cycle (its bounce points), the largest
disc of starts from which the vehicle, flying the cycle's legs as the mission says (each leg
ends on a crossing of the isobath in its own direction), converges to the cycle: the cycle's
``capture_radius`` is the smallest of these radii. It also keeps the arcs of the isobath whose
starts converge (the capture region drawn by ``--plot``).

Examples
--------
A bay whose 5 m isobath is a triangle with rounded corners: the heading list 90, 210, 330
closes on it and contracts.

>>> import numpy as np
>>> from bathymetry import Bathymetry
>>> from discover.lapmap import Isobath
>>> from discover.synthetic import polygon_bottom
>>> tri = polygon_bottom([(0, 0), (400, 0), (150, 350)], bounds=(-60, -60, 460, 410),
...                      resolution=4.0)
>>> iso = Isobath(tri, 5.0)
>>> found = fixed_points(iso, (60.0, 180.0, 300.0))
>>> len(found), found[0].lap_factor < 1
(1, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from .lapmap import GOING, Isobath, lap

__all__ = ["Cycle", "fixed_points", "measure_capture", "measure_isobath_capture",
           "capture_arcs_of", "refine"]


@dataclass
class Cycle:
    """A closed cycle of bounces on one isobath.

    Attributes
    ----------
    isobath : float
        Metres.
    headings : tuple of float
        The heading list; leg ``k`` holds ``headings[k]`` from ``bounces[k]`` to
        ``bounces[k + 1]`` (the last one back to ``bounces[0]``).
    bounces : numpy.ndarray, shape (n, 2)
        East, north of each zone (a bounce point on the isobath).
    goings : tuple of int
        Per leg, the crossing that ends it: +1 deeper, -1 shallower.
    lap_factor : float
        ``|G'|`` at the fixed point: a small error along the isobath is multiplied by it
        each lap.
    capture_radius : float
        Metres: from anywhere within this distance of any zone, flying the cycle converges to
        it (NaN until measured).
    capture_arcs : list of numpy.ndarray
        The isobath arcs whose starts converge (for plots).
    id : str
    """

    isobath: float
    headings: tuple
    bounces: np.ndarray
    goings: tuple
    lap_factor: float
    capture_radius: float = math.nan
    capture_radii: tuple = ()
    capture_arcs: list = field(default_factory=list)
    id: str = ""
    segs: tuple = ()  # the isobath segment of each zone (for the capture arcs)
    crossing_angle: float = 90.0  # degrees: the most grazing leg at a zone
    model_bounces: Optional[np.ndarray] = None  # where the smoothed model had them
    found_on: str = ""  # "model" (the smoothed bottom) or "survey" (the bottom as it is)
    isobath_capture: float = math.nan  # metres of isobath either side of its best zone whose
    # starts converge (see measure_capture(along=True))

    @property
    def sides(self) -> np.ndarray:
        """Length of each leg, metres."""
        b = np.asarray(self.bounces)
        return np.hypot(*(np.roll(b, -1, axis=0) - b).T)

    @property
    def perimeter(self) -> float:
        return float(self.sides.sum())

    def period(self, speed: float) -> float:
        """Seconds a lap takes at ``speed`` m/s (straight legs, turns not counted)."""
        return self.perimeter / speed

    @property
    def track(self) -> np.ndarray:
        """The closed track, its first point repeated at the end."""
        b = np.asarray(self.bounces)
        return np.vstack([b, b[:1]])

    @property
    def area(self) -> float:
        """Area enclosed by the track (shoelace), square metres."""
        b = np.asarray(self.bounces)
        x, y = b[:, 0], b[:, 1]
        return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)

    def to_dict(self, speed: float = 1.0) -> dict:
        """The ``cycles`` entry of ``gozone discover --json`` (DESIGN 10)."""
        return {"id": self.id, "isobath": self.isobath,
                "headings": [float(h) for h in self.headings],
                "bounces": [[round(float(e), 3), round(float(n), 3)] for e, n in self.bounces],
                "goings": [GOING[g] for g in self.goings],
                "lap_factor": round(float(self.lap_factor), 6),
                "capture_radius": None if not math.isfinite(self.capture_radius)
                else round(float(self.capture_radius), 3),
                "period": round(self.period(speed), 3),
                "perimeter": round(self.perimeter, 3)}


def _starts(iso: Isobath, spacing: float):
    """Global arc lengths of starts every ``spacing`` metres along each component, and the
    index pairs of neighbouring starts (the closing pair of a closed component included)."""
    s_all, comps, pairs = [], [], []
    count = 0
    for c, length in enumerate(iso.length):
        if length < 4 * spacing:
            continue
        k = int(length // spacing)
        if iso.closed[c]:
            s = iso.comp_start[c] + np.arange(k) * (length / k)
            idx = count + np.arange(k)
            pairs.append(np.column_stack([idx, np.roll(idx, -1)]))
        else:
            s = iso.comp_start[c] + np.linspace(0.0, length, k + 1)
            idx = count + np.arange(k + 1)
            pairs.append(np.column_stack([idx[:-1], idx[1:]]))
        s_all.append(s)
        comps.append(np.full(len(s), c, dtype=np.intp))
        count += len(s)
    if not s_all:
        return np.zeros(0), np.zeros(0, dtype=np.intp), np.zeros((0, 2), dtype=np.intp)
    return np.concatenate(s_all), np.concatenate(comps), np.concatenate(pairs)


class _LapMap:
    """``G`` on global arc lengths, with the bounce signature used to tell branches apart."""

    def __init__(self, iso: Isobath, headings: Sequence[float]):
        self.iso = iso
        self.headings = tuple(float(h) for h in headings)

    def __call__(self, s: np.ndarray, comp: np.ndarray):
        iso = self.iso
        e, n, _ = iso.point(s)
        r = lap(iso, self.headings, e, n)
        ok = r.ok.copy()
        seg = np.where(r.seg >= 0, r.seg, 0)
        last = seg[:, -1]
        s_end = np.where(ok, iso.param(last, r.east[:, -1], r.north[:, -1]), np.nan)
        comp_seq = np.where(r.seg >= 0, iso.component[seg], -1)
        ok &= comp_seq[:, -1] == comp
        f = np.where(ok, iso.arc_diff(s_end, s, comp), np.nan)
        signature = comp_seq * 4 + (r.going.astype(np.intp) + 1)
        return f, ok, signature, r


def fixed_points(iso: Isobath, headings: Sequence[float], *, spacing: Optional[float] = None,
                 max_lap_factor: float = 1.0, continuity: float = 25.0) -> list:
    """The attracting fixed points of the lap map of ``headings`` on ``iso``.

    Parameters
    ----------
    iso : Isobath
    headings : sequence of float
        The heading list, nautical degrees.
    spacing : float, optional
        Metres of arc between starts; by default the grid's cell, or more on a long isobath
        (at most about 6000 starts).
    max_lap_factor : float
        Keep fixed points with ``|G'|`` below this (1: every attracting one).
    continuity : float
        Two neighbouring starts are on one branch of the map only if each of their bounces
        lies within ``continuity * spacing`` of the other's.

    Returns
    -------
    list of Cycle
        With ``capture_radius`` not yet measured (NaN).
    """
    spacing = float(spacing or max(iso.grid.cell, iso.total_length / 6000.0))
    s, comp, pairs = _starts(iso, spacing)
    if not len(s):
        return []
    G = _LapMap(iso, headings)
    f, ok, sig, r = G(s, comp)
    i, j = pairs[:, 0], pairs[:, 1]
    with np.errstate(invalid="ignore"):
        brk = ok[i] & ok[j] & (f[i] > 0) & (f[j] <= 0) & (sig[i] == sig[j]).all(axis=1)
        jump = np.hypot(r.east[i] - r.east[j], r.north[i] - r.north[j]).max(axis=1)
    brk &= jump <= continuity * spacing
    i, j = i[brk], j[brk]
    if not len(i):
        return []
    c = comp[i]
    lo = s[i]
    width = iso.arc_diff(s[j], s[i], c)
    t_lo, t_hi = np.zeros(len(i)), np.ones(len(i))
    alive = np.ones(len(i), dtype=bool)
    ref = sig[i]
    for _ in range(8):  # 2^-8 of a start spacing, then a secant step
        t = 0.5 * (t_lo + t_hi)
        fm, okm, sm, _ = G(iso.arc_add(lo, t * width, c), c)
        good = okm & (sm == ref).all(axis=1)
        alive &= good
        up = good & (fm > 0)
        t_lo = np.where(up, t, t_lo)
        t_hi = np.where(good & ~up, t, t_hi)
    # a last secant step inside the bracket: G is piecewise linear, so it is nearly exact
    f_lo, _, _, _ = G(iso.arc_add(lo, t_lo * width, c), c)
    f_hi, _, _, _ = G(iso.arc_add(lo, t_hi * width, c), c)
    with np.errstate(invalid="ignore", divide="ignore"):
        t_sec = t_lo + (t_hi - t_lo) * f_lo / (f_lo - f_hi)
    t_mid = np.where(np.isfinite(t_sec) & (t_sec >= t_lo) & (t_sec <= t_hi), t_sec,
                     0.5 * (t_lo + t_hi))
    star = iso.arc_add(lo, t_mid * width, c)
    h = 0.25 * spacing
    fp, okp, sp, _ = G(iso.arc_add(star, h, c), c)
    fm, okm, smm, _ = G(iso.arc_add(star, -h, c), c)
    f0, ok0, s0, r0 = G(star, c)
    same = (sp == ref).all(axis=1) & (smm == ref).all(axis=1) & (s0 == ref).all(axis=1)
    alive &= okp & okm & ok0 & same
    with np.errstate(invalid="ignore"):
        alive &= np.abs(f0) <= 0.05 * spacing
        dG = 1.0 + (fp - fm) / (2 * h)
    out = []
    for k in np.nonzero(alive)[0]:
        factor = abs(float(dG[k]))
        if not factor < max_lap_factor:
            continue
        e0, n0, _ = iso.point(np.array([star[k]]))
        pts = [(float(e0[0]), float(n0[0]))]
        pts += [(float(r0.east[k, m]), float(r0.north[k, m])) for m in range(len(headings) - 1)]
        goings = tuple(int(g) for g in r0.going[k])
        e_, n_, seg0 = iso.point(np.array([star[k]]))
        segs = (int(seg0[0]),) + tuple(int(v) for v in r0.seg[k, :len(headings) - 1])
        out.append(Cycle(iso.depth, tuple(float(h) for h in headings), np.array(pts), goings,
                         factor, segs=segs, crossing_angle=_crossing_angle(iso, headings, segs,
                                                        np.array(pts))))
    return out


def _crossing_angle(iso: Isobath, headings, segs, bounces=None) -> float:
    """The smallest angle (degrees) between the isobath and a leg arriving at or leaving
    one of the zones: a grazing crossing is where a small heading or depth error moves a
    bounce far (and where the detector may fire twice).

    The isobath's direction at a zone is the chord of its arc from two cells before the zone
    to two cells after (on an open piece, as far as it goes): a single segment of the
    marching squares turns by tens of degrees from one cell to the next where the contour
    cuts the grid at a slant, which a vehicle's heading error does not see."""
    n = len(headings)
    worst = 90.0
    half = 2.0 * iso.grid.cell
    for k in range(n):
        seg = np.array([segs[k]])
        tau = None
        if bounces is not None:
            c = iso.component[seg]
            s0 = iso.param(seg, np.asarray(bounces)[k:k + 1, 0], np.asarray(bounces)[k:k + 1, 1])
            ends = iso.arc_add(np.full(2, s0[0]), np.array([-half, half]), np.full(2, c[0]))
            e, nn, _ = iso.point(ends)
            if math.hypot(e[1] - e[0], nn[1] - nn[0]) > 0.5 * iso.grid.cell:
                tau = math.degrees(math.atan2(e[1] - e[0], nn[1] - nn[0]))
        if tau is None:
            te, tn = iso.tangent(seg)[0]
            tau = math.degrees(math.atan2(te, tn))
        for h in (headings[k - 1], headings[k]):  # arriving at zone k, leaving it
            a = abs(math.sin(math.radians(h - tau)))
            worst = min(worst, math.degrees(math.asin(min(1.0, a))))
    return worst


def _rotate(seq, k):
    return tuple(seq[k:]) + tuple(seq[:k])


def measure_capture(iso: Isobath, cycle: Cycle, *, max_radius: Optional[float] = None,
                    rings: int = 16, angles: int = 24, tol: Optional[float] = None,
                    laps: Optional[int] = None, arcs: bool = True,
                    along: bool = False) -> Cycle:
    """Measure the capture radius (and the capture arcs) of ``cycle``; returns it, updated.

    For each zone, starts on ``rings`` circles (``angles`` points each) up to ``max_radius``
    fly the cycle's legs, from that zone on, for ``laps`` laps; the zone's radius is the
    largest circle within which every start ends its last lap with every bounce within
    ``tol`` of the cycle's. ``capture_radius`` is the smallest radius over the zones (0 when
    a zone itself does not come back: the cycle is then not usable).

    Parameters
    ----------
    max_radius : float, optional
        Default: half the shortest side, at most 250 m.
    tol : float, optional
        Default: half a grid cell.
    laps : int, optional
        Default: enough laps for an error of ``max_radius`` to shrink below ``tol`` at the
        cycle's lap factor, plus 3 (6 to 80).
    along : bool
        Also measure ``isobath_capture``: the largest ``r`` (up to ``max_radius``, steps of
        half a cell, 64 at most) such that every start on the isobath within ``r`` of arc
        either side of some zone converges: entered there, the cycle holds (a zone perched on
        a corner of the isobath may hold its starts on one side only, the lap map's fixed
        point is attracting all the same). A vehicle comes to a zone along a leg and meets the isobath there;
        the disc also holds starts on the isobath's far side, which a leg from there crosses
        the wrong way: in a corner of a basin, where two sides of the isobath meet, the disc
        of a cycle that holds every start on its isobath can measure nil.
    """
    b = np.asarray(cycle.bounces, dtype=float)
    n = len(b)
    tol = float(tol or 0.5 * iso.grid.cell)
    max_radius = float(max_radius or min(0.5 * float(cycle.sides.min()), 250.0))
    k = min(max(cycle.lap_factor, 0.02), 0.99)
    if laps is None:
        laps = int(np.clip(math.ceil(math.log(tol / max(max_radius, tol * 1.01)) / math.log(k))
                           + 3, 6, 80))
    radii = max_radius * np.arange(1, rings + 1) / rings
    theta = np.linspace(0.0, 2 * np.pi, angles, endpoint=False)
    per_zone = []
    for z in range(n):
        heads = _rotate(cycle.headings, z)
        goes = _rotate(cycle.goings, z)
        target = np.roll(b, -(z + 1), axis=0)  # bounce m of a lap from zone z
        de = (radii[:, None] * np.sin(theta)[None, :]).ravel()
        dn = (radii[:, None] * np.cos(theta)[None, :]).ravel()
        e = np.concatenate([[b[z, 0]], b[z, 0] + de])
        nn = np.concatenate([[b[z, 1]], b[z, 1] + dn])
        groups = np.concatenate([[-1], np.repeat(np.arange(rings), angles)])
        conv = _converges(iso, heads, goes, e, nn, target, tol, laps, groups)
        if not conv[0]:
            per_zone.append(0.0)
            continue
        ring_ok = conv[1:].reshape(rings, angles).all(axis=1)
        bad = np.nonzero(~ring_ok)[0]
        per_zone.append(float(radii[bad[0] - 1]) if len(bad) and bad[0] > 0 else
                        (0.0 if len(bad) else float(radii[-1])))
    cycle.capture_radii = tuple(per_zone)
    cycle.capture_radius = float(min(per_zone))
    if along:
        measure_isobath_capture(iso, cycle, max_radius=max_radius, tol=tol, laps=laps)
    if arcs:
        cycle.capture_arcs = _capture_arcs(iso, cycle, tol, laps, 4 * max_radius)
    return cycle


def measure_isobath_capture(iso: Isobath, cycle: Cycle, *, max_radius: float,
                            tol: Optional[float] = None, laps: Optional[int] = None) -> Cycle:
    """Measure ``cycle.isobath_capture`` alone (see :func:`measure_capture`, ``along``):
    starts on the isobath, steps of half a cell (64 at most) up to ``max_radius`` either
    side of each zone."""
    tol = float(tol or 0.5 * iso.grid.cell)
    max_radius = float(max_radius)
    if laps is None:
        k = min(max(cycle.lap_factor, 0.02), 0.99)
        laps = int(np.clip(math.ceil(math.log(tol / max(max_radius, tol * 1.01)) / math.log(k))
                           + 3, 6, 80))
    step = max(0.5 * iso.grid.cell, max_radius / 64.0)
    cycle.isobath_capture = _capture_along(
        iso, cycle, np.arange(1, int(max_radius / step) + 1) * step, tol, laps)
    return cycle


def _capture_along(iso: Isobath, cycle: Cycle, radii: np.ndarray, tol: float,
                   laps: int) -> float:
    """Per zone, the largest of ``radii`` such that every start on the isobath at most that
    far along it either side of the zone converges (0 when the zone itself does not); the
    cycle's is its best zone's."""
    b = np.asarray(cycle.bounces, dtype=float)
    n = len(b)
    if len(cycle.segs) != n:
        return math.nan
    m = len(radii)
    best = 0.0
    for z in range(n):
        seg = np.array([cycle.segs[z]])
        c = iso.component[seg]
        s0 = iso.param(seg, b[z:z + 1, 0], b[z:z + 1, 1])
        offs = np.concatenate([radii, -radii])
        s = iso.arc_add(np.full(len(offs), s0[0]), offs, np.full(len(offs), c[0]))
        e, nn, _ = iso.point(s)
        target = np.roll(b, -(z + 1), axis=0)
        conv = _converges(iso, _rotate(cycle.headings, z), _rotate(cycle.goings, z),
                          np.concatenate([b[z:z + 1, 0], e]),
                          np.concatenate([b[z:z + 1, 1], nn]), target, tol, laps,
                          np.concatenate([[-1], np.arange(m), np.arange(m)]))
        if not conv[0]:
            continue
        ok = conv[1:1 + m] & conv[1 + m:]
        bad = np.nonzero(~ok)[0]
        best = max(best, float(radii[-1]) if not len(bad) else
                   (float(radii[bad[0] - 1]) if bad[0] > 0 else 0.0))
    return best


def _converges(iso: Isobath, headings, goings, east, north, target, tol: float,
               laps: int, groups: Optional[np.ndarray] = None) -> np.ndarray:
    """Which starts, flying ``laps`` laps at most, end a lap with every bounce within ``tol``
    of ``target`` (the cycle's bounces in flying order). Starts stop once they converge, are
    lost, or settle elsewhere (a lap repeating the one before within a thousandth of ``tol``,
    away from the target), so that a strongly contracting cycle costs a few laps only.

    ``groups`` (optional, one integer per start, e.g. a ring of a capture disc; -1: always
    flown) says what the caller reads: once a start of group ``g`` is known not to converge,
    the starts of groups above ``g`` are not flown further (reported as not converging)."""
    n = len(headings)
    e = np.asarray(east, dtype=float).copy()
    nn = np.asarray(north, dtype=float).copy()
    conv = np.zeros(len(e), dtype=bool)
    active = np.arange(len(e))
    prev = None
    worst = np.inf  # the lowest group with a start known not to converge
    for _ in range(laps):
        if not len(active):
            break
        res = lap(iso, headings, e[active], nn[active], goings=goings)
        with np.errstate(invalid="ignore"):
            err = np.hypot(res.east - target[:, 0], res.north - target[:, 1]).max(axis=1)
        done = res.ok & (err <= tol)
        conv[active[done]] = True
        failed = ~res.ok
        if prev is not None:
            with np.errstate(invalid="ignore"):
                still = np.hypot(res.east - prev[0][active], res.north - prev[1][active]) \
                    .max(axis=1) <= 1e-3 * tol
            failed |= res.ok & ~done & still
        if prev is None:
            prev = (np.full((len(e), n), np.nan), np.full((len(e), n), np.nan))
        prev[0][active], prev[1][active] = res.east, res.north
        e[active], nn[active] = res.east[:, -1], res.north[:, -1]
        if groups is not None and failed.any():
            g = groups[active[failed]]
            g = g[g >= 0]
            if len(g):
                worst = min(worst, int(g.min()))
        keep = ~done & ~failed
        if groups is not None and np.isfinite(worst):
            keep &= groups[active] <= worst
        active = active[keep]
    return conv


def capture_arcs_of(iso: Isobath, cycle: Cycle) -> list:
    """The capture arcs of ``cycle`` on ``iso`` (the isobath it was found on), leaving its
    capture radius as it is."""
    b = np.asarray(cycle.model_bounces if cycle.model_bounces is not None else cycle.bounces)
    sides = np.hypot(*(np.roll(b, -1, axis=0) - b).T)
    max_radius = min(0.5 * float(sides.min()), 250.0)
    tol = 0.5 * iso.grid.cell
    k = min(max(cycle.lap_factor, 0.02), 0.99)
    laps = int(np.clip(math.ceil(math.log(tol / max(max_radius, tol * 1.01)) / math.log(k)) + 3,
                       6, 80))
    return _capture_arcs(iso, cycle, tol, laps, 4 * max_radius)


def refine(iso: Isobath, cycle: Cycle, *, laps: int = 40) -> bool:
    """Move ``cycle``'s zones to where its legs settle on ``iso`` (the bottom as it is, when
    the cycle was found on a smoothed model); True when they settle there.

    From the model's first zone, ``laps`` laps are flown with the cycle's legs (instant turns,
    exact headings); if the last two laps agree within half a cell and the settled bounces
    are within half the capture radius (disc or along the isobath, the larger) of the model's, they become the zones (the model's
    are kept in ``model_bounces``). Otherwise nothing changes.
    """
    b = np.asarray(cycle.bounces, dtype=float)
    n = len(b)
    res = lap(iso, cycle.headings, b[:1, 0], b[:1, 1], laps=laps, goings=cycle.goings)
    if not res.ok[0]:
        return False
    last = np.column_stack([res.east[0, -n:], res.north[0, -n:]])
    prev = np.column_stack([res.east[0, -2 * n:-n], res.north[0, -2 * n:-n]])
    if np.hypot(*(last - prev).T).max() > 0.5 * iso.grid.cell:
        return False
    settled = np.vstack([last[-1:], last[:-1]])
    limit = 0.5 * float(np.nanmax([cycle.capture_radius, cycle.isobath_capture, 0.0]))
    if np.hypot(*(settled - b).T).max() > limit:
        return False
    if cycle.model_bounces is None:
        cycle.model_bounces = b.copy()
    cycle.bounces = settled
    return True


def _capture_arcs(iso: Isobath, cycle: Cycle, tol: float, laps: int, window: float) -> list:
    """Per zone, the isobath arc around it (within ``window``) whose starts converge."""
    b = np.asarray(cycle.model_bounces if cycle.model_bounces is not None else cycle.bounces,
                   dtype=float)
    n = len(b)
    out = []
    step = 0.5 * iso.grid.cell
    for z in range(n):
        if len(cycle.segs) != n:
            break
        seg = np.array([cycle.segs[z]])
        c = iso.component[seg]
        s0 = iso.param(seg, b[z:z + 1, 0], b[z:z + 1, 1])
        offs = np.arange(-window, window + step, step)
        s = iso.arc_add(np.full(len(offs), s0[0]), offs, np.full(len(offs), c[0]))
        e, nn, _ = iso.point(s)
        target = np.roll(b, -(z + 1), axis=0)
        conv = _converges(iso, _rotate(cycle.headings, z), _rotate(cycle.goings, z), e, nn,
                          target, tol, laps)
        mid = len(offs) // 2
        if not conv[mid]:
            continue
        lo = mid
        while lo > 0 and conv[lo - 1]:
            lo -= 1
        hi = mid
        while hi < len(offs) - 1 and conv[hi + 1]:
            hi += 1
        out.append(np.column_stack([e[lo:hi + 1], nn[lo:hi + 1]]))
    return out

