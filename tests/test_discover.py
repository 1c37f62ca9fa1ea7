"""gozone discover: the lap map, fixed points and capture, against the report's brute force,
the project's simulator, an independent coverage computation, and the mission contract.

Everything runs on small synthetic lakes (a grid of about 130 x 90 nodes) so that the whole
file takes some seconds.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
import shapely

from discover.bruteforce import BruteForce
from discover.coverage import AreaError, choose, covered_fraction, navigable_area, read_area
from discover.cycles import fixed_points, measure_capture
from discover.lapmap import Grid, Isobath, lap
from discover.search import SearchOptions, heading_lists, search, why_excluded
from discover.synthetic import polygon_bottom
from bathymetry import Bathymetry

SHORE = [(0, 0), (360, -20), (440, 160), (280, 300), (100, 260), (-40, 140)]
RES = 4.0


@pytest.fixture(scope="module")
def lake():
    return polygon_bottom(SHORE, bounds=(-60, -40, 460, 320), resolution=RES, slope=0.05,
                          max_depth=8.0, smooth=20.0)


@pytest.fixture(scope="module")
def iso(lake):
    return Isobath(lake, 3.0)


def _track(c):
    return shapely.LineString(np.asarray(c.track, dtype=float))


# -- the lap map ---------------------------------------------------------------------------

def test_cast_on_a_bowl_meets_the_circle_going_shallower():
    bowl = Bathymetry.from_function(lambda e, n: 10.0 - 5.0 * np.hypot(e, n) / 100.0,
                                    (-150, -150, 150, 150), 2.0)
    iso = Isobath(bowl, 5.0)
    ys = np.linspace(-80, 80, 9)
    hits = iso.cast(np.full(9, -100.0), ys, 90.0, going=-1)
    assert hits.ok.all() and (hits.going == -1).all()
    np.testing.assert_allclose(np.hypot(hits.east, hits.north), 100.0, atol=0.1)
    assert (hits.east > 0).all()


def test_circle_and_ellipse_cycles_are_neutral_never_stable():
    """Fixed headings in a round or elliptic bowl: every start is its own cycle (|G'| = 1)."""
    for a, b in ((100.0, 100.0), (120.0, 70.0)):
        bowl = Bathymetry.from_function(
            lambda e, n: 10.0 - 5.0 * np.hypot(e / a, n / b), (-160, -160, 160, 160), 2.0)
        iso = Isobath(bowl, 5.0)
        for hl in ((0, 90, 180, 270), (0, 120, 240), (45, 160, 300)):
            assert fixed_points(iso, hl, max_lap_factor=0.9) == [], (a, b, hl)


def test_unknown_ground_and_the_grid_edge_never_bounce():
    """A plane deepening to the east: the 5 m isobath at east = 50. A NaN strip in between
    loses the ray; beyond the grid's edge there is nothing, and nothing bounces there."""
    x = np.arange(0.0, 101.0, 1.0)
    y = np.arange(0.0, 41.0, 1.0)
    z = np.tile(2.0 + 0.06 * x, (len(y), 1))
    holed = z.copy()
    holed[:20, 20:30] = np.nan  # missing soundings across the southern half
    grid = Grid(type("B", (), {"x": x, "y": y, "depths": holed})())
    iso = Isobath(grid, 5.0)
    hits = iso.cast(np.array([5.0, 5.0]), np.array([10.0, 30.0]), 90.0)
    assert not hits.ok[0]  # through the hole: lost
    assert hits.ok[1] and abs(hits.east[1] - 50.0) < 0.01
    # from beyond the isobath, eastwards: only the grid's edge ahead
    far = iso.cast(np.array([70.0]), np.array([30.0]), 90.0)
    assert not far.ok[0]
    # the brute force agrees on both
    bf = BruteForce(type("B", (), {"x": x, "y": y, "depths": holed})(), 5.0, margin=0.05)
    assert bf.next_bounce((10, 5), 90.0) is None
    assert bf.next_bounce((30, 5), 90.0) == (30, 50)
    assert bf.next_bounce((30, 70), 90.0) is None


def test_land_blocks_a_leg_that_needs_deeper_water_beyond_it():
    """Two basins split by an island: a leg that must end on a deeper crossing does not fly
    across the land to the far basin's isobath."""
    def depth(e, n):
        return np.clip(np.minimum(0.1 * np.abs(e - 100.0) - 1.0, 6.0), 0.0, None)

    b = Bathymetry.from_function(depth, (0, 0, 200, 40), 1.0)
    iso = Isobath(b, 3.0)  # at east = 60 and 140
    hit = iso.cast(np.array([20.0]), np.array([20.0]), 90.0, going=1)
    assert not hit.ok[0]
    hit = iso.cast(np.array([20.0]), np.array([20.0]), 90.0, going=-1)
    assert hit.ok[0] and abs(hit.east[0] - 60.0) < 0.05


def test_lap_factor_matches_a_finite_difference_of_the_lap_map(iso):
    found = fixed_points(iso, (0.0, 225.0, 90.0, 225.0))
    assert found
    c = found[0]
    e0, n0 = c.bounces[0]
    # neighbouring starts on the isobath: the error after one lap over the error before
    h = 2.0
    tangent = iso.tangent(np.array([c.segs[0]]))[0]
    starts = np.array([[e0, n0], [e0 + h * tangent[0], n0 + h * tangent[1]]])
    r = lap(iso, c.headings, starts[:, 0], starts[:, 1], goings=c.goings)
    moved = np.hypot(r.east[1, -1] - r.east[0, -1], r.north[1, -1] - r.north[0, -1])
    assert moved / h == pytest.approx(c.lap_factor, abs=0.05)


# -- the report's brute force ----------------------------------------------------------------

def test_the_lap_map_and_the_brute_force_find_the_same_cycles(lake, iso):
    """Every cycle the brute force finds, the lap map finds; every cycle the lap map finds
    that contracts clearly (lap factor <= 0.8) and holds its starts (a capture radius of two
    cells or more), the brute force finds. (Weakly contracting cycles and cycles perched on a
    corner of the isobath are the lap map's alone: the pixel grid blurs them.)"""
    bf = BruteForce(lake, 3.0, margin=0.75 * 0.05 * RES)
    px = bf.band_pixels()
    starts = px[::max(1, len(px) // 150)]
    found_ref = both = 0
    for hl in [(0, 225, 90, 225), (0, 90, 225), (0, 135, 270), (45, 180, 315),
               (0, 90, 180, 270), (90, 225, 315), (45, 180, 315, 180), (0, 270, 180, 90),
               (90, 180, 315)]:
        ours = fixed_points(iso, hl)
        refs = bf.stable_cycles(starts, hl, laps=12)
        for ref in refs:
            found_ref += 1
            d = [_track(ref).hausdorff_distance(_track(c)) for c in ours]
            # the brute force bounces on the band's first pixel: within a few cells
            assert d and min(d) <= 3 * RES, (hl, ref.bounces)
        for c in ours:
            measure_capture(iso, c, arcs=False)
            if c.lap_factor <= 0.8 and c.capture_radius >= 2 * RES:
                both += 1
                d = [_track(ref).hausdorff_distance(_track(c)) for ref in refs]
                assert d and min(d) <= 3 * RES, (hl, c.bounces, c.lap_factor)
    assert found_ref >= 3 and both >= 3


# -- stable cycles in the project's simulator ------------------------------------------------

def _fly(lake, cycle, offset, laps=4):
    from discover.mission_writer import mission_text
    from gozone_runtime.simulate import SimOptions, simulate
    from petri.mission_net import build_mission_net
    from reasoning import Reasoner
    from reasoning.loader import parse_mission

    cycle.id = "c1"
    mission = parse_mission(mission_text([cycle], [], name="t"), "t.yaml")
    with Reasoner(mission) as r:
        plan = r.query(f"loop c1 {laps} times")
    net = build_mission_net(plan, mission)
    z = mission.zones["c1_1"]
    return simulate(net, (z.east, z.north), lake, SimOptions(offset=offset, noise=0.01))


def test_cycles_converge_from_inside_their_capture_radius_not_from_far_outside(lake, iso):
    c = fixed_points(iso, (45.0, 180.0, 315.0, 180.0))[0]
    measure_capture(iso, c, arcs=False)
    r = c.capture_radius
    assert r > 10.0
    for angle in (30.0, 200.0):
        off = (0.8 * r * math.sin(math.radians(angle)), 0.8 * r * math.cos(math.radians(angle)))
        rep = _fly(lake, c, off)
        assert rep.status == "done"
        for k, (e, n) in enumerate(c.bounces):
            arr = rep.arrivals[f"c1_{(k % len(c.bounces)) + 1}"]
            last = arr[-1]
            # the simulated Folaga turns at 10 deg/s (a turn radius of 5.7 m at 1 m/s) after a
            # confirmed crossing: it settles on bounces within about two turn radii of the
            # ideal (instant-turn) ones
            assert math.hypot(last["east"] - e, last["north"] - n) < 15.0
            spread = rep.spread[f"c1_{k + 1}"]
            assert spread[-1] < 2.0
    # far outside: a start the lap map sends elsewhere does not come to the cycle
    e0, n0 = c.bounces[0]
    for far in ((-180.0, 0.0), (0.0, 200.0)):
        ideal = lap(iso, c.headings, [e0 + far[0]], [n0 + far[1]], laps=6, goings=c.goings)
        lands = ideal.ok[0] and math.hypot(ideal.east[0, -1] - c.bounces[0][0],
                                           ideal.north[0, -1] - c.bounces[0][1]) < 5
        assert not lands
        rep = _fly(lake, c, far, laps=3)
        arr = rep.arrivals.get("c1_1", [])
        close = [a for a in arr if math.hypot(a["east"] - e0, a["north"] - n0) < 8.0]
        assert rep.status != "done" or not close


# -- search and filters --------------------------------------------------------------------

def test_heading_lists_skip_neutral_and_unclosable_lists():
    lists = heading_lists(45.0, (3, 4))
    assert lists and all(why_excluded(hl) is None for hl in lists)
    assert (0.0, 180.0, 90.0) not in lists and (0.0, 45.0, 90.0) not in lists
    assert len(set(lists)) == len(lists)
    # one rotation of each list
    canon = {min(hl[k:] + hl[:k] for k in range(len(hl))) for hl in lists}
    assert len(canon) == len(lists)


def test_search_filters_short_sides_and_close_cycles(lake):
    options = SearchOptions(isobaths=[3.0], lattice=45.0, min_side=40.0, min_distance=25.0)
    cycles = search(lake, options)
    assert cycles
    for c in cycles:
        assert c.sides.min() >= 40.0 and c.lap_factor < 0.9 and c.capture_radius > 0
        assert c.crossing_angle >= options.min_angle
    for a in cycles:
        for b in cycles:
            if a is not b:
                assert _track(a).hausdorff_distance(_track(b)) >= 25.0
    fewer = search(lake, SearchOptions(isobaths=[3.0], lattice=45.0, min_side=40.0,
                                       min_distance=25.0, max_cycles=2))
    assert len(fewer) == min(2, len(cycles))


def test_search_takes_any_map_callable(lake):
    calls = []

    def recording_map(fn, items):
        items = list(items)
        calls.append(len(items))
        return [fn(x) for x in items]

    options = SearchOptions(isobaths=[3.0], heading_lists=[(0, 225, 90, 225), (0, 90, 225)])
    a = search(lake, options)
    b = search(lake, options, map=recording_map)
    assert calls and [c.bounces.tolist() for c in a] == [c.bounces.tolist() for c in b]


# -- coverage ------------------------------------------------------------------------------

def test_coverage_fraction_agrees_with_an_independent_count(lake):
    cycles = search(lake, SearchOptions(isobaths=[2.0, 3.0, 4.0], lattice=45.0, min_side=40.0))
    grid = Grid(lake)
    area = navigable_area(grid, 0.5)
    swath = 20.0
    chosen, cov = choose(cycles, area, swath, max_cycles=4)
    assert chosen and 0 < cov["fraction"] <= 1
    assert cov["fraction"] == pytest.approx(covered_fraction(chosen, area, swath), abs=1e-9)
    # independently: sample the lake on a fine lattice, water by the grid's own bilinear
    # depths, seen when within swath/2 of a track
    e, n = np.meshgrid(np.arange(-60, 460, 2.0), np.arange(-40, 320, 2.0))
    e, n = e.ravel(), n.ravel()
    with np.errstate(invalid="ignore"):
        water = grid.depth_many(e, n) >= 0.5
    tracks = shapely.MultiLineString([np.asarray(c.track) for c in chosen])
    seen = shapely.distance(tracks, shapely.points(e[water], n[water])) <= swath / 2
    assert 100 * cov["fraction"] == pytest.approx(100 * seen.mean(), abs=2.0)


def test_area_files_geojson_and_wkt(tmp_path):
    square = [[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]]
    gj = tmp_path / "a.geojson"
    gj.write_text(json.dumps({"type": "Feature", "properties": {},
                              "geometry": {"type": "Polygon", "coordinates": [square]}}))
    wkt = tmp_path / "a.wkt"
    wkt.write_text("POLYGON ((0 0, 100 0, 100 100, 0 100, 0 0))")
    assert read_area(str(gj)).area == pytest.approx(1e4)
    assert read_area(str(wkt)).area == pytest.approx(1e4)
    bad = tmp_path / "b.wkt"
    bad.write_text("LINESTRING (0 0, 1 1)")
    with pytest.raises(AreaError, match="Polygon"):
        read_area(str(bad))


# -- the command and the mission it writes ---------------------------------------------------

@pytest.fixture(scope="module")
def survey_file(lake, tmp_path_factory):
    path = tmp_path_factory.mktemp("survey") / "lake.xyz"
    gx, gy = np.meshgrid(lake.x[::2], lake.y[::2])
    z = lake.depths[::2, ::2]
    np.savetxt(path, np.column_stack([gx.ravel(), gy.ravel(), np.maximum(z.ravel(), 0.0)]),
               fmt="%.3f")
    return str(path)


def _gozone(*argv):
    import contextlib
    import io

    from cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def discovered(survey_file, tmp_path_factory):
    mission = tmp_path_factory.mktemp("mission") / "lake.yaml"
    code, out, err = _gozone("discover", survey_file, "--isobath", "2", "3", "--max-cycles",
                             "3", "-o", mission, "--json")
    assert code == 0, err
    return mission, json.loads(out)


def test_discover_writes_a_mission_that_checks_plans_and_validates(survey_file, discovered):
    mission, doc = discovered
    assert doc["status"] == "ok" and doc["cycles"]
    for c in doc["cycles"]:
        assert set(c) >= {"id", "isobath", "headings", "bounces", "lap_factor",
                          "capture_radius", "period", "perimeter"}
        assert 0 <= c["lap_factor"] < 1 and c["capture_radius"] > 0
    assert set(doc["coverage"]) >= {"area", "covered", "fraction", "swath"}
    from reasoning import load_mission
    m = load_mission(str(mission))
    assert os.path.samefile(m.bathymetry, survey_file)
    assert set(m.stability) == {c["id"] for c in doc["cycles"]}
    assert all(not s.certified for s in m.stability.values())
    assert _gozone("check", mission)[0] == 0
    assert _gozone("query", mission, "survey all")[0] == 0
    code, out, _ = _gozone("validate", mission, "survey all", "--json")
    report = json.loads(out)
    # the net is sound; the proof in the world on the survey (tests/test_world.py) may find
    # defects of its own, and only those
    world_kinds = {"isobath_not_reached", "shallow_reachable", "off_survey"}
    assert [d for d in report["defects"] if d["kind"] not in world_kinds] == []
    assert code == (0 if report["world"]["status"] == "safe" else 1)


def test_the_discovered_mission_flies_and_its_cycles_settle(discovered):
    """Every cycle, entered by the transitions discovery found, settles lap over lap."""
    mission, doc = discovered
    code, out, err = _gozone("simulate", mission, "survey all 6 times", "--json")
    assert code == 0, err
    rep = json.loads(out)
    assert rep["status"] == "done"
    assert rep["laps"] == {c["id"]: 6 for c in doc["cycles"]}
    for c in doc["cycles"]:
        spreads = [rep["spread"][f"{c['id']}_{k + 1}"] for k in range(len(c["bounces"]))]
        first = np.mean([s[0] for s in spreads])
        last = np.mean([s[-1] for s in spreads])
        # the spread shrinks at the lap factor's pace, down to what the echosounder's noise
        # keeps stirring (more for a weakly contracting cycle)
        assert last <= max(4.0, 0.8 * first), (c["id"], c["lap_factor"], spreads)
        if c["lap_factor"] <= 0.5:
            assert max(s[-1] for s in spreads) < 2.5, (c["id"], c["lap_factor"], spreads)


def test_discover_bad_input_is_one_line_exit_2(survey_file, tmp_path):
    for argv in (("discover", tmp_path / "nope.xyz"),
                 ("discover", survey_file, "--headings", "0,180"),
                 ("discover", survey_file, "--isobath", "0.2"),
                 ("discover", survey_file, "--isobath", "0.6"),  # too close to min_depth
                 ("discover", survey_file, "-o", survey_file),  # not ours: never clobbered
                 ("discover", survey_file, "--area", tmp_path / "nope.wkt")):
        code, out, err = _gozone(*argv)
        assert code == 2, (argv, err)
        assert err.startswith("gozone: error: ") and err.count("\n") == 1, err


def test_search_on_a_dask_cluster_finds_the_same_cycles(lake):
    from campaign.executor import open_executor

    options = SearchOptions(isobaths=[2.0, 3.0], heading_lists=[(0, 225, 90, 225), (0, 90, 225),
                                                                 (45, 180, 315, 180)])
    here = search(lake, options)
    with open_executor(workers=1) as ex:
        there = search(lake, options, map=ex.map)
    assert here and [(c.isobath, c.headings, c.bounces.round(6).tolist()) for c in here] == \
        [(c.isobath, c.headings, c.bounces.round(6).tolist()) for c in there]


def test_discover_covers_a_given_area_and_says_how_much(survey_file, tmp_path):
    area = tmp_path / "north.wkt"
    area.write_text("POLYGON ((0 100, 400 100, 400 300, 0 300, 0 100))")
    code, out, err = _gozone("discover", survey_file, "--isobath", "3", "--area", area,
                             "--swath", "30", "--json")
    assert code == 0, err
    doc = json.loads(out)
    cov = doc["coverage"]
    assert cov["area"] == pytest.approx(400 * 200) and cov["swath"] == 30
    tracks = shapely.MultiLineString([np.asarray(c["bounces"] + c["bounces"][:1])
                                      for c in doc["cycles"]])
    independent = tracks.buffer(15.0).intersection(shapely.from_wkt(area.read_text())).area
    assert cov["fraction"] == pytest.approx(independent / (400 * 200), abs=0.02)


def test_no_stable_cycle_is_a_negative_answer(survey_file, tmp_path):
    out_file = tmp_path / "none.yaml"
    code, out, err = _gozone("discover", survey_file, "--isobath", "20", "-o", out_file,
                             "--json")
    assert code == 1 and not err
    doc = json.loads(out)
    assert doc["status"] == "no_cycles" and doc["cycles"] == [] and doc["mission"] is None
    assert not out_file.exists()


def test_a_leg_across_a_shoal_ends_going_deeper_unless_the_shoal_is_too_shallow():
    """A round shoal rising to 2 m in 5 m of water: from its 3 m isobath, a leg across the
    top ends on the far side going deeper; with a safety depth of 2.5 m the top blocks it."""
    def depth(e, n):
        return 5.0 - 3.0 * np.exp(-(e ** 2 + n ** 2) / (2 * 30.0 ** 2))

    b = Bathymetry.from_function(depth, (-100, -100, 100, 100), 1.0)
    radius = 30.0 * math.sqrt(2 * math.log(3.0 / 2.0))  # where the depth is 3 m
    iso = Isobath(b, 3.0, min_depth=0.5)
    # just inside the 3 m ring (over the shoal), heading east across its top
    hit = iso.cast(np.array([-radius + 0.5]), np.array([0.0]), 90.0)
    assert hit.ok[0] and hit.going[0] == 1
    assert hit.east[0] == pytest.approx(radius, abs=0.1)
    blocked = Isobath(b, 3.0, min_depth=2.5)
    assert not blocked.cast(np.array([-radius + 0.5]), np.array([0.0]), 90.0).ok[0]


def test_the_smoothed_model_keeps_unknown_ground_unknown():
    x = np.arange(0.0, 50.0)
    y = np.arange(0.0, 40.0)
    z = np.tile(3.0 + 0.0 * x, (len(y), 1))
    z[10:15, 20:30] = np.nan
    z[30:, :] = 0.0  # a shore
    grid = Grid(type("B", (), {"x": x, "y": y, "depths": z})())
    smooth = grid.smoothed(3.0)
    assert np.array_equal(np.isnan(smooth.z), np.isnan(z))
    # unknown nodes do not pull their neighbours: flat water next to the hole stays flat
    assert smooth.z[12, 18] == pytest.approx(3.0)
    assert smooth.z[5, 5] == pytest.approx(3.0) and smooth.z[39, 5] < 0.5
    assert grid.smoothed(0.0) is grid


def test_discover_on_an_area_no_cycle_covers(survey_file, tmp_path):
    area = tmp_path / "far.wkt"
    area.write_text("POLYGON ((5000 5000, 5100 5000, 5100 5100, 5000 5100, 5000 5000))")
    code, out, err = _gozone("discover", survey_file, "--isobath", "3", "--area", area)
    assert code == 1
    found = int(out.split("stable cycles found")[0].rsplit(" ", 2)[-2])
    assert found >= 1
    # every candidate is named, with the area it would add: nothing
    lines = [line for line in out.splitlines() if line.startswith("rejected a cycle")]
    assert len(lines) == found and all(": coverage: it adds 0 % of the area" in line
                                       for line in lines), out
    code, out, err = _gozone("discover", survey_file, "--isobath", "3", "--area", area,
                             "--json")
    doc = json.loads(out)
    late = [r for r in doc["rejected"] if r["reason"] == "coverage"]
    assert len(late) == doc["candidates"] == found
    assert all(r["value"] == 0 and r["limit"] > 0 for r in late)


def test_every_rejected_cycle_says_which_filter_and_by_how_much(discovered):
    """Each record breaks the limit it names, and every candidate not chosen has one."""
    _, doc = discovered
    rejected = doc["rejected"]
    assert rejected
    for r in rejected:
        assert set(r) >= {"isobath", "headings", "reason", "value", "limit"}
        v, lim = r["value"], r["limit"]
        broken = {"lap_factor": lambda: v >= lim, "side": lambda: v < lim,
                  "angle": lambda: v < lim, "capture": lambda: v < lim,
                  "near_better": lambda: v < lim, "lap_time": lambda: v > lim,
                  "coverage": lambda: v <= lim, "max_cycles": lambda: lim == 3,
                  "flight": lambda: bool(r["detail"]),
                  "no_transition": lambda: True}[r["reason"]]
        assert broken(), r
    late = [r for r in rejected if r["reason"] in ("coverage", "max_cycles", "flight",
                                                   "no_transition")]
    assert len(late) == doc["candidates"] - len(doc["cycles"])


def test_a_transition_lands_inside_the_capture_radius_and_never_crosses_land():
    from discover.transitions import find_transition

    def depth(e, n):  # 5 m of water, a dry bar along east = 100 for north < 80
        bar = (np.abs(e - 100.0) < 5.0) & (n < 80.0)
        return np.where(bar, 0.0, 5.0)

    grid = Grid(Bathymetry.from_function(depth, (-50, -50, 250, 150), 1.0))
    t = find_transition(grid, (0.0, 100.0), 0.0, (200.0, 120.0), 10.0)
    assert t is not None and t["miss"] <= 5.0
    # flown again, independently, the leg ends where it says
    from vehicles.protocol import Command
    from vehicles.sim import FOLAGA, KinematicSim

    class Seabed:
        def depth(self, e, n):
            return float(grid.depth_many(e, n))

    sim = KinematicSim(Seabed(), profile=FOLAGA, speed=1.0, dt=0.2, east=0.0, north=100.0,
                       heading=0.0, depth_sigma=0.0, seed=0)
    sim.command(Command(heading=t["heading"], speed=1.0))
    sim.advance(t["elapsed"])
    assert math.hypot(sim.east - 200.0, sim.north - 120.0) <= 5.0
    # straight through the bar: refused
    assert find_transition(grid, (0.0, 0.0), 90.0, (200.0, 0.0), 10.0) is None
