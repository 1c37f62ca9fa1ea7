"""Certificates of stability (``gozone certify``, discover/certify.py, DESIGN 10).

Analytic bottoms: a parabolic bowl where a triangle of 3 headings contracts, a circular bowl
where opposite headings (and 3 headings) are neutral. The certified lap factors are checked
against finite differences of an independent float lap map (bathymetry.grid's
``first_crossing``), on the nominal bottom and on bottoms shifted within the stated errors;
the float lap map of the certificate against a slow ray march.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from discover.certify import (NO_BOUNCE, NOT_CONTRACTION, POINT, certify_cycle, cycle_model,
                              float_crossing, float_lap)
from discover.intervals import BottomGrid
from cli.main import main
from reasoning import load_mission, parse_mission
from bathymetry import Bathymetry

BOUNDS = (-80, -40, 40, 80)


def parabola(e, n):
    """Isobaths are parabolas opening south: they curve, so bounces forget errors."""
    return 1.0 + 0.02 * n + 0.0005 * e * e


def bowl(e, n):
    """A circular bowl, 6 m deep in the middle: every isobath a circle."""
    return 6.0 - (e * e + n * n) / 400.0


TRIANGLE = """\
gozone: 1
name: tri
detection: {hysteresis: 0.05, confirm: 1}
zones: {a: [-17, 33], b: [8, 58], c: [8, 18]}
cycles:
  tri:
    - {from: a, to: b, heading: 45, until: {crosses: 2.2, going: deeper}}
    - {from: b, to: c, heading: 180, until: {crosses: 1.4, going: shallower}}
    - {from: c, to: a, heading: 300, until: {crosses: 1.8, going: deeper}}
"""

# opposite headings in the bowl: the vehicle runs up and down one chord, wherever it started
OPPOSITE = """\
gozone: 1
name: chord
detection: {hysteresis: 0.05, confirm: 1}
zones: {n: [5, 34], s: [5, -34]}
cycles:
  chord:
    - {from: s, to: n, heading: 0, until: {crosses: 3.0, going: shallower}}
    - {from: n, to: s, heading: 180, until: {crosses: 3.0, going: shallower}}
"""

# three headings on one circle: each chord map is a reflection, the lap an isometry
BOWL3 = """\
gozone: 1
name: bowl3
detection: {hysteresis: 0.05, confirm: 1}
zones: {a: [-17.3, 30], b: [34.6, 0], c: [-17.3, -30]}
cycles:
  tri3:
    - {from: c, to: a, heading: 0, until: {crosses: 3.0, going: shallower}}
    - {from: a, to: b, heading: 120, until: {crosses: 3.0, going: shallower}}
    - {from: b, to: c, heading: 240, until: {crosses: 3.0, going: shallower}}
"""


@pytest.fixture(scope="module")
def parabola_bottom():
    return Bathymetry.from_function(parabola, BOUNDS, 1.0)


@pytest.fixture(scope="module")
def triangle():
    return parse_mission(TRIANGLE, "tri.yaml")


@pytest.fixture(scope="module")
def certified(triangle, parabola_bottom):
    # the point vehicle: the independent float lap map below is one (instant turns, no delay)
    return certify_cycle(triangle, "tri", parabola_bottom, heading_error=0.5, depth_error=0.01,
                         vehicle=POINT)


# --- an independent float lap map, from bathymetry.grid -------------------------------

def _unit(h):
    return np.array([math.sin(math.radians(h)), math.cos(math.radians(h))])


def independent_lap(bathy, start, legs, bias=0.0, offset=0.0, reach=200.0):
    """One lap with Bathymetry.first_crossing; ``offset`` shifts the bottom (as an isobath
    read ``offset`` metres shallower), ``bias`` turns every heading."""
    p = np.asarray(start, dtype=float)
    for heading, depth, going in legs:
        if depth is None:  # an elapsed leg: ``going`` is its length (speed 1 m/s)
            p = p + going * _unit(heading + bias)
            continue
        hit = bathy.first_crossing(p[0], p[1], heading + bias, depth - offset, going,
                                   max_distance=reach, step=0.05)
        assert hit is not None
        p = np.array(hit)
    return p


TRI_LEGS = [(45, 2.2, "deeper"), (180, 1.4, "shallower"), (300, 1.8, "deeper")]


def independent_factor(bathy, legs, start, bias=0.0, offset=0.0, eps=0.02, reach=200.0):
    """Lap factor by finite differences: converge by plain iteration, then start two laps
    on the last isobath at +/- eps across the last heading."""
    p = np.asarray(start, dtype=float)
    for _ in range(60):
        p = independent_lap(bathy, p, legs, bias, offset, reach)
    last_heading, last_depth, last_going = legs[-1]
    u = _unit(last_heading + bias)
    n = np.array([u[1], -u[0]])
    prev = independent_lap(bathy, p, legs[:-1], bias, offset, reach)  # the last leg's start
    ends = []
    for w in (-eps, eps):
        q = bathy.first_crossing(*(prev + w * n), last_heading + bias, last_depth - offset,
                                 last_going, max_distance=reach, step=0.05)
        ends.append(float(n @ (independent_lap(bathy, q, legs, bias, offset, reach) - p)))
    return (ends[1] - ends[0]) / (2 * eps), p


# --- the float lap map against a slow ray march --------------------------------------------

def slow_crossing(bathy, start, heading, depth, going, hysteresis, step=0.005):
    """March 5 mm at a time; arm on the near side beyond the hysteresis, fire beyond."""
    u = _unit(heading)
    side = 1 if going == "deeper" else -1
    armed = False
    previous = None
    for k in range(int(200 / step)):
        p = np.asarray(start) + k * step * u
        f = side * (bathy.depth(*p) - depth)
        if not armed:
            armed = f < -hysteresis
        elif f >= 0:
            t = previous / (previous - f)  # linear between the last two samples
            return np.asarray(start) + (k - 1 + t) * step * u
        previous = f
    return None


def test_float_crossing_agrees_with_a_slow_ray_march(parabola_bottom, triangle):
    grid = BottomGrid.of(parabola_bottom)
    rng = np.random.default_rng(3)
    for _ in range(6):
        start = np.array([rng.uniform(-20, 10), rng.uniform(20, 40)])
        for heading, depth, going in TRI_LEGS:
            ours, why = float_crossing(grid, start, heading, depth,
                                       1 if going == "deeper" else -1, 0.05)
            slow = slow_crossing(parabola_bottom, start, heading, depth, going, 0.05)
            if slow is None:
                assert ours is None
            else:
                assert ours is not None, why
                assert np.hypot(*(ours - slow)) < 2e-3


def test_float_lap_agrees_with_the_independent_lap(parabola_bottom, triangle):
    model = cycle_model(triangle, "tri")
    grid = BottomGrid.of(parabola_bottom)
    points, why = float_lap(grid, model, (-17.0, 33.0))
    assert why == ""
    other = independent_lap(parabola_bottom, (-17.0, 33.0), TRI_LEGS)
    assert np.hypot(*(points[-1] - other)) < 1e-3


def test_float_crossing_never_bounces_on_unknown_ground():
    """A NaN band across the ray: the isobath beyond it is not reached."""
    x = np.arange(0.0, 41.0)
    y = np.arange(0.0, 11.0)
    z = np.tile(1.0 + 0.05 * x, (len(y), 1))
    z[:, 10:13] = np.nan
    grid = BottomGrid(x, y, z)
    hit, why = float_crossing(grid, (1.0, 5.0), 90.0, 2.0, 1)
    assert hit is None and why == "unknown"
    hit, why = float_crossing(grid, (15.0, 5.0), 90.0, 2.0, 1)  # beyond the band: fine
    assert hit is not None and abs(hit[0] - 20.0) < 1e-6


# --- certificates on analytic bottoms ----------------------------------------------------

def test_contracting_triangle_is_certified(certified):
    assert certified.certified, certified.reason
    lo, hi = certified.lap_factor
    assert 0.0 <= lo <= hi < 1.0
    assert certified.capture_radius > 0.1
    assert certified.failed is None


def test_certified_lap_factor_brackets_finite_differences(certified, parabola_bottom):
    """The nominal bottom and bottoms shifted within the errors: each one's finite-difference
    lap factor (an independent float computation) lies in the certified interval."""
    lo, hi = certified.derivative
    zone = (-17.0, 33.0)
    for bias, offset in ((0.0, 0.0), (0.4, 0.008), (-0.3, -0.01), (0.5, -0.005)):
        fd, _ = independent_factor(parabola_bottom, TRI_LEGS, zone, bias, offset)
        assert lo - 1e-6 <= fd <= hi + 1e-6, (bias, offset, fd, (lo, hi))


def test_exact_certificate_is_tight(triangle, parabola_bottom):
    cert = certify_cycle(triangle, "tri", parabola_bottom, vehicle=POINT)
    assert cert.certified
    lo, hi = cert.lap_factor_at_fixed_point
    fd, _ = independent_factor(parabola_bottom, TRI_LEGS, (-17.0, 33.0), eps=0.002)
    assert lo - 1e-6 <= abs(fd) <= hi + 1e-6
    assert hi - lo < 1e-4  # no errors: the enclosure at the fixed point is narrow
    # finite differences with steps up to a cell (1 m) fall in the reported lap factor
    lo, hi = cert.lap_factor
    for eps in (0.01, 0.1, 0.5, 0.9):
        fd, _ = independent_factor(parabola_bottom, TRI_LEGS, (-17.0, 33.0), eps=eps)
        assert lo - 1e-6 <= abs(fd) <= hi + 1e-6, (eps, fd, (lo, hi))


def separable(e, n):
    """depth = G(east) + H(north), G concave, H convex: an L cycle of two crossings and two
    timed legs contracts (the report's L on a lake shore)."""
    return 1 + 0.03 * e - 0.0002 * e * e + 0.02 * n + 0.0003 * n * n


ELL = """\
gozone: 1
name: ell
speed: 1.0
detection: {hysteresis: 0.05, confirm: 1}
zones: {a: [9.5, 10], b: [39.5, 10], c: [39.5, 40], d: [39.5, 10]}
cycles:
  ell:
    - {from: a, to: b, heading: 90, until: {elapsed: 30}}
    - {from: b, to: c, heading: 0, until: {crosses: 3.0, going: deeper}}
    - {from: c, to: d, heading: 180, until: {elapsed_as: [b, c]}}
    - {from: d, to: a, heading: 270, until: {crosses: 1.5, going: shallower}}
"""
# as the point vehicle's certificate reads it: the elapsed_as leg lasts the b -> c leg's cost,
# 30 m at 1 m/s
ELL_LEGS = [(90, None, 30.0), (0, 3.0, "deeper"), (180, None, 30.0), (270, 1.5, "shallower")]


def test_l_cycle_with_timed_legs_brackets_finite_differences():
    bottom = Bathymetry.from_function(separable, (-20, -20, 80, 80), 1.0)
    cert = certify_cycle(parse_mission(ELL, "ell.yaml"), "ell", bottom, 0.5, 0.01, POINT)
    assert cert.certified, cert.reason
    lo, hi = cert.derivative
    assert 0 < lo <= hi < 1
    for bias, offset in ((0.0, 0.0), (0.5, 0.01), (-0.4, 0.006)):
        fd, fixed = independent_factor(bottom, ELL_LEGS, (9.5, 10.0), bias, offset)
        assert lo - 1e-6 <= fd <= hi + 1e-6, (bias, offset, fd, (lo, hi))
    # the independent fixed point is the certificate's bounce (nominal bottom)
    _, fixed = independent_factor(bottom, ELL_LEGS, (9.5, 10.0))
    assert np.hypot(*(fixed - np.array(cert.bounces["a"]))) < 1e-3


def test_starts_within_the_capture_radius_converge(certified, parabola_bottom):
    fixed = np.array(certified.bounces["a"])
    r = certified.capture_radius
    for dx, dy in ((r, 0), (0, -r), (-0.7 * r, 0.7 * r)):
        p = fixed + 0.99 * np.array([dx, dy])
        for _ in range(8):
            p = independent_lap(parabola_bottom, p, TRI_LEGS)
        assert np.hypot(*(p - fixed)) < 0.05


def test_large_depth_error_is_not_certified(triangle, parabola_bottom):
    cert = certify_cycle(triangle, "tri", parabola_bottom, depth_error=0.5)
    assert not cert.certified
    assert cert.failed in ("no bounce", "tangent crossing", "image not inside the region",
                           "not a contraction")


@pytest.mark.parametrize("text, cycle", [(OPPOSITE, "chord"), (BOWL3, "tri3")])
@pytest.mark.parametrize("errors, resolution", [((0.0, 0.0), 1.0), ((0.5, 0.01), 1.0),
                                                ((0.0, 0.0), 5.0), ((0.0, 0.0), 7.0)])
@pytest.mark.parametrize("vehicle", [POINT, None])
def test_neutral_cycles_are_never_certified(text, cycle, errors, resolution, vehicle):
    """On coarse grids the interpolated circle is not quite one: still never certified. The
    point vehicle's chords are the cycle's (its lap is an isometry: not a contraction); the
    flown vehicle's turns shift the chords, an isometry too, which on the three headings
    walks the vehicle round the bowl until a turn runs it ashore (no bounce)."""
    bottom = Bathymetry.from_function(bowl, (-60, -60, 60, 60), resolution)
    cert = certify_cycle(parse_mission(text, "n.yaml"), cycle, bottom, *errors,
                         vehicle=vehicle)
    assert not cert.certified
    if vehicle is POINT or text is OPPOSITE:
        assert cert.failed == NOT_CONTRACTION
    assert cert.lap_factor is None and cert.capture_radius is None


def test_dead_reckoning_loop_is_not_a_contraction():
    mission = parse_mission("""\
gozone: 1
name: dr
zones: {a: [0, 0], b: [10, 0]}
cycles:
  dr:
    - {from: a, to: b, heading: 90, until: {elapsed: 10}}
    - {from: b, to: a, heading: 270, until: {elapsed: 10}}
""", "dr.yaml")
    bottom = Bathymetry.from_function(bowl, (-60, -60, 60, 60), 1.0)
    cert = certify_cycle(mission, "dr", bottom)
    assert not cert.certified and cert.failed == NOT_CONTRACTION
    assert "isobath" in cert.reason


def test_unknown_ground_before_the_isobath_is_no_bounce(triangle, parabola_bottom):
    z = np.array(parabola_bottom.depths)
    gx, gy = np.meshgrid(parabola_bottom.x, parabola_bottom.y)
    z[(np.abs(gx - 0.0) < 1.5) & (gy > 45) & (gy < 55)] = np.nan  # on the way a -> b
    grid = BottomGrid(parabola_bottom.x, parabola_bottom.y, z)
    # the point vehicle: the patch is on its path (the flown one turns 9 m away from it)
    cert = certify_cycle(triangle, "tri", grid, vehicle=POINT)
    assert not cert.certified and cert.failed == NO_BOUNCE and "unknown" in cert.reason


def test_grid_edge_is_not_an_isobath(triangle):
    """Cut the grid just north of b: the leg a -> b would have to bounce on the edge."""
    bottom = Bathymetry.from_function(parabola, (-80, -40, 40, 56), 1.0)
    cert = certify_cycle(triangle, "tri", bottom)
    assert not cert.certified and cert.failed == NO_BOUNCE


# --- the command line --------------------------------------------------------------------

def write_geotiff(path, bathy):
    """The grid as a north-up GeoTIFF of depths (pixel centres on the nodes)."""
    rasterio = pytest.importorskip("rasterio")
    from affine import Affine

    dx, dy = bathy.resolution
    transform = Affine(dx, 0.0, bathy.x[0] - dx / 2, 0.0, -dy, bathy.y[-1] + dy / 2)
    with rasterio.open(path, "w", driver="GTiff", height=len(bathy.y), width=len(bathy.x),
                       count=1, dtype="float64", transform=transform) as f:
        f.write(np.asarray(bathy.depths)[::-1], 1)
        f.set_band_description(1, "depth")


@pytest.fixture()
def mission_file(tmp_path, parabola_bottom):
    write_geotiff(tmp_path / "tri_bathy.tif", parabola_bottom)
    text = TRIANGLE.replace("detection:", "# the triangle of test_certify\n"
                            "bathymetry: tri_bathy.tif   # a gridded parabola\ndetection:")
    path = tmp_path / "tri.yaml"
    path.write_text(text + "# a trailing comment\n")
    return path


def test_cli_certifies_and_writes_stability(mission_file, tmp_path, capsys):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    target = out_dir / "tri_certified.yaml"
    # (the vehicle that flies, whose turns and confirmation the errors add to: 0.2 deg, 5 mm)
    code = main(["certify", str(mission_file), "--heading-error", "0.2", "--depth-error",
                 "0.005", "-o", str(target), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0
    assert doc["status"] == "certified"
    (c,) = doc["cycles"]
    assert set(c) >= {"id", "certified", "lap_factor", "capture_radius", "failed"}
    assert c["id"] == "tri" and c["certified"] and c["failed"] is None
    lo, hi = c["lap_factor"]  # signed
    mlo, mhi = c["lap_factor_magnitude"]
    assert -1 < lo <= hi < 1 and c["capture_radius"] > 0
    assert 0 <= mlo <= mhi < 1 and mhi == pytest.approx(max(abs(lo), abs(hi)), abs=1e-5)
    written = target.read_text()
    original = mission_file.read_text()
    assert "# the triangle of test_certify" in written and "# a trailing comment" in written
    assert "# a gridded parabola" in written
    # the rest of the file is kept, line for line, but for the bathymetry's moved path
    kept = [line for line in original.splitlines() if not line.startswith("bathymetry:")]
    assert all(line in written.splitlines() for line in kept)
    m = load_mission(target)
    assert os.path.samefile(m.bathymetry, tmp_path / "tri_bathy.tif")
    s = m.stability["tri"]
    assert s.certified and s.lap_factor == pytest.approx(mhi) and \
        s.capture_radius == pytest.approx(c["capture_radius"])
    # certifying the copy again updates the map in place (one stability: block)
    again = out_dir / "again.yaml"
    assert main(["certify", str(target), "tri", "--depth-error", "0.5", "-o", str(again)]) == 1
    text = again.read_text()
    assert text.count("stability:") == 1
    assert load_mission(again).stability["tri"].certified is False
    out = capsys.readouterr().out
    assert "NOT certified" in out


def test_cli_neutral_exit_1(tmp_path, capsys):
    write_geotiff(tmp_path / "bowl.tif", Bathymetry.from_function(bowl, (-60, -60, 60, 60), 2.0))
    path = tmp_path / "chord.yaml"
    path.write_text(OPPOSITE + "bathymetry: bowl.tif\n")
    code = main(["certify", str(path), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 1 and doc["status"] == "not_certified"
    assert doc["cycles"][0]["failed"] == "not a contraction"


@pytest.mark.parametrize("argv, needle", [
    (["certify", "MISSION", "nope"], "unknown cycle 'nope'"),
    (["certify", "MISSION", "--depth-error", "-1"], "expected a number >= 0"),
    (["certify", "MISSION", "--heading-error", "90"], "below 45"),
    (["certify", "MISSION", "--bathymetry", "missing.xyz"], "missing.xyz"),
    (["certify", "MISSION", "tri", "tri"], "given twice"),
    (["certify", "missing.yaml"], "missing.yaml"),
])
def test_cli_bad_input_exit_2(mission_file, argv, needle, capsys):
    argv = [str(mission_file) if a == "MISSION" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("gozone: error:") and needle in err and err.count("\n") == 1


def test_cli_refuses_to_overwrite_its_input(mission_file, capsys):
    assert main(["certify", str(mission_file), "-o", str(mission_file)]) == 2
    assert "must not overwrite" in capsys.readouterr().err


def test_land_before_the_isobath_is_no_bounce(triangle, parabola_bottom):
    """An islet (depth <= 0) on the way a -> b, in water shallower than the isobath."""
    z = np.array(parabola_bottom.depths)
    gx, gy = np.meshgrid(parabola_bottom.x, parabola_bottom.y)
    z[(np.hypot(gx - 0.0, gy - 50.0) < 2.0)] = -0.5
    grid = BottomGrid(parabola_bottom.x, parabola_bottom.y, z)
    cert = certify_cycle(triangle, "tri", grid, vehicle=POINT)  # the islet is on its path
    assert not cert.certified and cert.failed == NO_BOUNCE and "land" in cert.reason


def test_rounding_mode_is_given_back(triangle, parabola_bottom):
    """codac computes with the processor rounding upward; the rest of the process must not."""
    import ctypes
    import ctypes.util

    libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
    before = libm.fegetround()
    certify_cycle(triangle, "tri", parabola_bottom, heading_error=0.1)
    assert libm.fegetround() == before
    x = 1.0
    assert x / 3.0 == 0.3333333333333333 and 0.1 * x + 0.2 == 0.30000000000000004


def test_agrees_with_discovery_on_its_synthetic_bay():
    """A cycle discovery finds on its own synthetic bottom: certified, and discovery's float
    lap factor lies in the certified interval."""
    synthetic = pytest.importorskip("discover.synthetic")
    lapmap = pytest.importorskip("discover.lapmap")
    cycles = pytest.importorskip("discover.cycles")
    bottom = synthetic.polygon_bottom([(0, 0), (400, 0), (150, 350)],
                                      bounds=(-60, -60, 460, 410), resolution=4.0)
    (found,) = cycles.fixed_points(lapmap.Isobath(bottom, 5.0), (60.0, 180.0, 300.0))
    n = len(found.bounces)
    zones = ", ".join(f"z{i}: [{p[0]:.4f}, {p[1]:.4f}]" for i, p in enumerate(found.bounces))
    legs = "\n".join(
        f"    - {{from: z{i}, to: z{(i + 1) % n}, heading: {h}, until: {{crosses: 5.0, "
        f"going: {'deeper' if g > 0 else 'shallower'}}}}}"
        for i, (h, g) in enumerate(zip(found.headings, found.goings)))
    mission = parse_mission(f"gozone: 1\nname: t\nzones: {{{zones}}}\ncycles:\n  c:\n{legs}\n",
                            "t.yaml")
    # discovery's lap map is the point vehicle's
    cert = certify_cycle(mission, "c", bottom, heading_error=0.5, depth_error=0.02,
                         vehicle=POINT)
    assert cert.certified, cert.reason
    lo, hi = cert.lap_factor
    assert lo - 1e-6 <= found.lap_factor <= hi + 1e-6


def test_water_shallower_than_the_safety_depth_is_no_bounce(parabola_bottom):
    """The leg b -> c runs into 1.4 m of water: with safety min_depth 1.6 the supervisor
    would abort before the isobath, so nothing is certified."""
    mission = parse_mission(TRIANGLE.replace("detection:", "safety: {min_depth: 1.6}\n"
                                             "detection:"), "tri.yaml")
    cert = certify_cycle(mission, "tri", parabola_bottom)
    assert not cert.certified and cert.failed == NO_BOUNCE and "b -> c" in cert.reason


def test_the_process_still_rounds_to_nearest_after_codac(certified):
    # codac switches the processor to rounding upward when it loads and when it computes;
    # the certificate confines that to the proof, so every other float of the process (a
    # plan's cost, a simulation) comes out as it would without codac.
    from discover.certify import _codac
    _codac()
    assert repr(sum([0.1] * 10)) == "0.9999999999999999"  # 1.0000000000000007 rounding up
    assert 1.0 / 3.0 == 0.3333333333333333


def test_a_lap_that_flips_the_side_is_certified_with_a_negative_lap_factor(tmp_path, capsys):
    """On a polygon lake the list 90, 315, 225 closes on a cycle whose lap map reverses the
    isobath (an error east of the fixed point comes back west of it): the certified lap
    factor is negative and brackets an independent signed finite difference of the lap; the
    text and the JSON say it signed, never as its magnitude."""
    from discover.cycles import fixed_points
    from discover.lapmap import Isobath
    from discover.synthetic import polygon_bottom

    shore = [(0, 0), (360, -20), (440, 160), (280, 300), (100, 260), (-40, 140)]
    bottom = polygon_bottom(shore, bounds=(-60, -40, 460, 320), resolution=4.0, slope=0.05,
                            max_depth=8.0, smooth=20.0)
    (found,) = [c for c in fixed_points(Isobath(bottom, 3.0), (90.0, 315.0, 225.0))]
    n = len(found.bounces)
    zones = ", ".join(f"z{i}: [{p[0]:.4f}, {p[1]:.4f}]" for i, p in enumerate(found.bounces))
    legs = "\n".join(
        f"    - {{from: z{i}, to: z{(i + 1) % n}, heading: {h}, until: {{crosses: 3.0, "
        f"going: {'deeper' if g > 0 else 'shallower'}}}}}"
        for i, (h, g) in enumerate(zip(found.headings, found.goings)))
    text = f"gozone: 1\nname: flip\nzones: {{{zones}}}\ncycles:\n  c:\n{legs}\n"
    cert = certify_cycle(parse_mission(text, "flip.yaml"), "c", bottom, vehicle=POINT)
    assert cert.certified, cert.reason
    lo, hi = cert.derivative
    assert -1 < lo <= hi < 0
    legs3 = [(h, 3.0, "deeper" if g > 0 else "shallower")
             for h, g in zip(found.headings, found.goings)]
    fd, _ = independent_factor(bottom, legs3, tuple(found.bounces[0]), eps=0.5, reach=1000.0)
    assert lo - 1e-6 <= fd <= hi + 1e-6 and fd < 0
    # the command: JSON and text signed
    write_geotiff(tmp_path / "lake.tif", bottom)
    path = tmp_path / "flip.yaml"
    path.write_text(text.replace("name: flip\n", "name: flip\nbathymetry: lake.tif\n"))
    assert main(["certify", str(path), "--json", "--vehicle", "point"]) == 0
    doc = json.loads(capsys.readouterr().out)
    jlo, jhi = doc["cycles"][0]["lap_factor"]
    assert jlo <= jhi < 0 and jlo == pytest.approx(lo, abs=1e-5)
    assert main(["certify", str(path), "--vehicle", "point"]) == 0
    out = capsys.readouterr().out
    assert f"lap factor in [{jlo:.4g}, {jhi:.4g}]" in out and "changes side" in out
    assert "constant per leg" in out and "instantly" in out


TWO = TRIANGLE.replace("zones: {a: [-17, 33], b: [8, 58], c: [8, 18]}",
                       "zones: {a: [-17, 33], b: [8, 58], c: [8, 18], a2: [-17, 43], "
                       "b2: [8, 68], c2: [8, 28]}") + """\
  tri2:
    - {from: a2, to: b2, heading: 45, until: {crosses: 2.4, going: deeper}}
    - {from: b2, to: c2, heading: 180, until: {crosses: 1.6, going: shallower}}
    - {from: c2, to: a2, heading: 300, until: {crosses: 2.0, going: deeper}}
transitions:
  - {from: a, to: a2, heading: 0, until: {elapsed: 10}}
  - {from: a2, to: a, heading: 180, until: {elapsed: 10}}
"""


def test_a_certified_mission_holds_what_was_certified(tmp_path, parabola_bottom, capsys):
    """certify -o on one cycle keeps the other's certificate; survey all plans only the
    certified cycles (unless asked), says which it left out; check warns of the other."""
    import io
    import contextlib

    write_geotiff(tmp_path / "bottom.tif", parabola_bottom)
    source = tmp_path / "two.yaml"
    source.write_text(TWO.replace("detection:", "bathymetry: bottom.tif\ndetection:"))
    target = tmp_path / "two_certified.yaml"
    assert main(["certify", str(source), "-o", str(target)]) == 0
    m = load_mission(target)
    assert m.stability["tri"].certified and m.stability["tri2"].certified
    # the second run certifies tri2 only, and fails it: tri's certificate stays
    assert main(["certify", str(source), "tri2", "--depth-error", "0.5", "-o",
                 str(target)]) == 1
    m = load_mission(target)
    assert m.stability["tri"].certified and not m.stability["tri2"].certified
    capsys.readouterr()

    def query(text):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            code = main(["query", str(target), text, "--json"])
        return code, json.loads(out.getvalue())

    code, plan = query("survey all")
    assert code == 0
    looped = {s.get("cycle") for s in plan["steps"] if s.get("cycle")}
    assert looped == {"tri"}, plan["steps"]
    assert any("tri2" in n and "uncertified" in n for n in plan["notes"])
    code, plan = query("survey all including uncertified 2 times")
    assert code == 0
    assert {s.get("cycle") for s in plan["steps"] if s.get("cycle")} == {"tri", "tri2"}
    # check: one warning, for the uncertified cycle
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["check", str(target), "--strict"]) == 1
    warned = [line for line in out.getvalue().splitlines() if "not certified" in line]
    assert len(warned) == 1 and "tri2" in warned[0], out.getvalue()
    # a cycle changed since its certificate: the old entry is not carried over
    moved = tmp_path / "moved.yaml"
    moved.write_text(source.read_text().replace("b: [8, 58]", "b: [8, 57]"))
    assert main(["certify", str(moved), "tri2", "-o", str(target)]) == 0
    m = load_mission(target)
    assert m.stability["tri2"].certified and "tri" not in m.stability
