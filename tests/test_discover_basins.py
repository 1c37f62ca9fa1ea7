"""Discover on a bottom of many basins finds every stable cycle the report's brute force and an
independent vehicle agree on (issue 16, item 3).

The bottom is :func:`discover.synthetic.multi_basin` (12 irregular basins joined by shallows,
its 2 m isobath) on a 1 km lake of 250 x 250 nodes: the same shape as the benchmark's 5 km
lake (the filters are scale-free). The reference does not come from the code under test: the
report's brute force (:mod:`discover.bruteforce`, binarised map, pixel lines) proposes cycles,
and the independent point vehicle of ``tests/point_vehicle.py`` (its own bilinear depths and
ray march) keeps those it flies into from the cycle's bounce and from two cells either side
along the isobath. Discovery is run as ``gozone discover`` runs it (the default filters, the
model smoothed by two cells, the survey as it is searched too) and must find every reference
cycle: the same heading list, every zone within three cells of a reference bounce and back.
"""

from __future__ import annotations

import numpy as np
import pytest

from discover.bruteforce import BruteForce
from discover.lapmap import Grid, Isobath
from discover.search import SearchOptions, search
from discover.synthetic import multi_basin
from point_vehicle import PointVehicle, confirmed_cycles

SIZE = 1000.0
NODES = 250
ISOBATH = 2.0
LISTS = [(0.0, 225.0, 90.0, 225.0), (45.0, 180.0, 315.0, 180.0)]
STARTS_PER_BASIN = 30


@pytest.fixture(scope="module")
def basins():
    bathy, polygons = multi_basin(SIZE, SIZE / (NODES - 1) * 1.08)
    return bathy, polygons


@pytest.fixture(scope="module")
def reference(basins):
    return brute_and_reference(*basins)


def brute_and_reference(bathy, polygons):
    """The brute force's cycles, and those the independent vehicle confirms."""
    cell = bathy.resolution[0]
    slope = 4.0 / (0.15 * SIZE)  # multi_basin's
    bf = BruteForce(bathy, ISOBATH, margin=0.75 * slope * cell)
    px = bf.band_pixels()
    # the brute force's starts: spread evenly over the band's pixels, basin by basin (the
    # report's starts are pixels of the isobath; this picks them without the lap map)
    rows = (px[:, 0] * cell + bathy.y[0])
    cols = (px[:, 1] * cell + bathy.x[0])
    centres = np.array([np.mean(p, axis=0) for p in polygons])
    gap = min(np.hypot(*(centres[i] - centres[j])) for i in range(len(centres))
              for j in range(i))
    starts = []
    for ce, cn in centres:
        mine = px[np.hypot(cols - ce, rows - cn) < 0.5 * gap]
        ang = np.arctan2(mine[:, 1] * cell + bathy.x[0] - ce, mine[:, 0] * cell + bathy.y[0] - cn)
        order = np.argsort(ang)
        pick = order[np.linspace(0, len(order), STARTS_PER_BASIN, endpoint=False).astype(int)]
        starts += [tuple(int(v) for v in mine[k]) for k in pick]
    brute = [c for hl in LISTS for c in bf.stable_cycles(starts, hl, laps=10, neighbourhood=6.0)]
    return brute, confirmed_cycles(bathy, brute, ISOBATH)


def _matches(headings, bounces, cycle, tol) -> bool:
    if sorted(cycle.headings) != sorted(headings) or len(cycle.bounces) != len(bounces):
        return False
    a = np.asarray(bounces, dtype=float)
    b = np.asarray(cycle.bounces, dtype=float)
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    return bool(d.min(axis=1).max() <= tol and d.min(axis=0).max() <= tol)


@pytest.fixture(scope="module")
def discovered(basins):
    rejected: list = []
    return _discover(basins[0], rejected), rejected


def _discover(bathy, rejected=None):
    """The candidates of ``gozone discover`` (cli/survey.py's discover, before the coverage
    choice): default filters, the smoothed model, the survey searched too."""
    grid = Grid(bathy)
    model = grid.smoothed(2.0 * grid.cell)
    return search(model, SearchOptions(isobaths=[ISOBATH], heading_lists=LISTS),
                  rejected=rejected, bottom=grid)


def test_the_reference_has_many_cycles_in_many_basins(basins, reference):
    bathy, polygons = basins
    brute, ref = reference
    assert len(polygons) >= 10
    assert len(ref) >= 10, (len(brute), len(ref))
    # in at least 8 different basins (a cycle's basin: the one nearest its first bounce)
    centres = np.array([np.mean(p, axis=0) for p in polygons])
    homes = {int(np.argmin(np.hypot(*(centres - b[0]).T))) for _, b in ref}
    assert len(homes) >= 8


def test_discover_finds_every_reference_cycle(basins, reference, discovered):
    bathy, _ = basins
    _, ref = reference
    cell = bathy.resolution[0]
    found, rejected = discovered
    missed = []
    for headings, bounces in ref:
        if not any(_matches(headings, bounces, c, 3 * cell) for c in found):
            why = [(r["reason"], r["value"], r["limit"]) for r in rejected
                   if _matches(headings, bounces, type("C", (), {
                       "headings": r["headings"], "bounces": np.array(r["bounces"])}), 3 * cell)]
            missed.append((headings, np.round(bounces[0]), why))
    assert not missed, missed


def test_a_cycle_kept_by_its_isobath_capture_holds_starts_along_the_isobath(basins,
                                                                          discovered):
    """Cycles whose capture disc measures nil (a zone in a basin's corner) are kept when the
    starts along the isobath either side of a zone converge: the independent vehicle, started
    on the isobath 0.9 of that capture either side of some zone, settles on the cycle."""
    bathy, _ = basins
    cell = bathy.resolution[0]
    found, _ = discovered
    by_isobath = [c for c in found if c.found_on == "survey" and not c.capture_radius
                  >= max(cell, 0.05 * c.sides.min())]
    assert by_isobath, "no cycle here is kept by its isobath capture alone"
    v = PointVehicle(bathy, ISOBATH)
    for c in by_isobath:
        b = np.asarray(c.bounces, dtype=float)
        n = len(b)
        r = 0.9 * c.isobath_capture
        held = False
        for z in range(n):
            heads = tuple(c.headings[z:]) + tuple(c.headings[:z])
            goings = [v.going(v.on_isobath_near(p, 0.0), h)
                      for p, h in zip(np.roll(b, -z, axis=0), heads)]
            ends = []
            for off in (r, -r):
                s = v.on_isobath_near(b[z], off)
                run = None if s is None else v.fly(s, heads, goings, laps=30)
                ends.append(None if run is None else run[-1])
            target = np.roll(b, -(z + 1), axis=0)
            if all(e is not None and np.hypot(*(e - target).T).max() <= cell for e in ends):
                held = True
                break
        assert held, (c.headings, b[0], c.isobath_capture)


def test_the_isobath_a_leg_crosses_is_the_one_the_lap_map_bounces_on(basins):
    """The independent vehicle and the lap map agree leg by leg (a check of the reference)."""
    from discover.lapmap import lap

    bathy, _ = basins
    iso = Isobath(bathy, ISOBATH)
    v = PointVehicle(bathy, ISOBATH)
    s = np.linspace(0.0, iso.total_length, 40, endpoint=False)
    e, n, _ = iso.point(s)
    agree = tried = 0
    for k in range(len(s)):
        p = np.array([e[k], n[k]])
        g = v.going(p, 45.0)
        q = v.leg(p, 45.0, g)
        res = lap(iso, (45.0,), e[k:k + 1], n[k:k + 1], goings=(g,))
        if q is None or not res.ok[0]:
            continue
        tried += 1
        agree += np.hypot(q[0] - res.east[0, -1], q[1] - res.north[0, -1]) <= 0.5 * iso.grid.cell
    assert tried >= 20 and agree >= 0.9 * tried, (agree, tried)
