"""Bathymetry: point files, gridding, depth look-ups, isobaths, and the bundled example areas."""

from __future__ import annotations

import importlib.util
import math
import os

import numpy as np
import pytest
import yaml
from scipy.interpolate import RegularGridInterpolator
from scipy.spatial import Delaunay

from bathymetry import grid as bathymetry_module
from bathymetry import Bathymetry, BathymetryError, read_points

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLES = os.path.join(ROOT, "examples")


def write(tmp_path, text, name="area.xyz", mode="w"):
    path = tmp_path / name
    if mode == "wb":
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return str(path)


def plane(e, n):
    return 1.0 + 0.02 * e + 0.01 * n


# ---------------------------------------------------------------------------------------------
# Reading point files

TRIANGLE = [[0.0, 0.0, 1.0], [10.0, 0.0, 1.5], [0.0, 10.0, 2.0]]


@pytest.mark.parametrize("body", [
    "0 0 1\n10 0 1.5\n0 10 2\n",                          # spaces
    "0\t0\t1\n10\t0\t1.5\n0\t10\t2\n",                    # tabs
    "0,0,1\n10,0,1.5\n0,10,2\n",                          # commas
    "0;0;1\n10;0;1.5\n0;10;2\n",                          # semicolons
    "0, 0, 1\n10 ,0 ,1.5\n0 ; 10\t;  2\n",                # separators with blanks around
    "0    0     1\n  10 \t 0  1.5  \n0 10,2\n",           # repeated blanks, a mix
    "0 0 1\r\n10 0 1.5\r\n0 10 2\r\n",                    # CRLF line ends
    "0 0 1\n10 0 1.5\n0 10 2",                            # no newline at the end
    "0.0e0 +0 1.000\n1e1 0. 15e-1\n.0 10 2\n",            # number forms
])
def test_read_points_separators(tmp_path, body):
    assert read_points(write(tmp_path, body)).tolist() == TRIANGLE


def test_read_points_comments_and_blank_lines(tmp_path):
    body = ("# a survey\n"
            "   # indented comment\n"
            "\n"
            "0 0 1   # trailing comment\n"
            "   \t  \n"
            "10,0,1.5# no blank before it\n"
            "#0 0 99 commented-out point\n"
            "0;10;2 # the last one\n"
            "# 5 5 5\n")
    pts = read_points(write(tmp_path, body))
    assert pts.shape == (3, 3) and pts.dtype == float
    assert pts.tolist() == TRIANGLE


@pytest.mark.parametrize("header", ["x y z", "east,north,depth", "X;Y;Z(m)", "# c\nE N depth_m"])
def test_read_points_header_line(tmp_path, header):
    assert read_points(write(tmp_path, f"{header}\n0 0 1\n10 0 1.5\n0 10 2\n")).tolist() == \
        TRIANGLE


@pytest.mark.parametrize("body, line", [("x y 3\n0 0 1\n10 0 1.5\n0 10 2\n", 1),      # mixed
                                        ("0 0 1\nx y z\n10 0 1.5\n0 10 2\n", 2),      # late
                                        ("x y z\nx y z\n0 0 1\n10 0 1.5\n0 10 2\n", 2)])
def test_read_points_header_only_first(tmp_path, body, line):
    with pytest.raises(BathymetryError, match="is not a number") as info:
        read_points(write(tmp_path, body))
    assert info.value.line == line


def test_read_points_byte_order_mark(tmp_path):
    path = write(tmp_path, b"\xef\xbb\xbf0 0 1\n10 0 1.5\n0 10 2\n", mode="wb")
    assert read_points(path).tolist() == TRIANGLE


def test_read_points_zero_depth_is_the_shoreline(tmp_path):
    assert read_points(write(tmp_path, "0 0 0\n10 0 0\n0 10 1\n"))[:, 2].tolist() == [0, 0, 1]


def test_read_points_land_is_data(tmp_path):
    # real surveys hold land and drying ground: depth <= 0 is kept, never an error
    pts = read_points(write(tmp_path, "0 0 -0.3\n10 0 1.5\n0 10 -2\n10 10 0\n"))
    assert pts[:, 2].tolist() == [-0.3, 1.5, -2.0, 0.0]
    bathy = Bathymetry.from_points(pts, resolution=1.0)
    assert bathy.depth(0.0, 0.0) == pytest.approx(-0.3) and bathy.is_land(0.0, 0.0)
    assert not bathy.is_land(10.0, 0.0) and bathy.is_land(10.0, 10.0)


@pytest.mark.parametrize("bad_line, message", [
    ("1 2", "expected 3 fields"),
    ("1 2 3 4", "expected 3 fields"),
    ("1,5 2,5 3,5", "decimal commas"),
    ("1,,2", "empty field"),
    ("1 2 3;", "empty field"),
    (",1 2 3", "empty field"),
    ("east north depth", "east is not a number: 'east'"),
    ("1 x 3", "north is not a number: 'x'"),
    ("1 2 3m", "depth is not a number: '3m'"),
    ("1 2 1_000", "depth is not a number"),
    ("1 2 0x1", "depth is not a number"),
    ("nan 2 3", "east is not a finite number"),
    ("1 inf 3", "north is not a finite number"),
    ("1 2 -Infinity", "depth is not a finite number"),
    ("1 2 NaN", "depth is not a finite number"),
])
def test_read_points_errors_name_the_line(tmp_path, bad_line, message):
    path = write(tmp_path, f"# header\n0 0 1\n\n10 0 1\n{bad_line}\n0 10 1\n")
    with pytest.raises(BathymetryError) as info:
        read_points(path)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.path == path and err.line == 5
    assert message in err.message
    assert str(err) == f"{path}:5: {err.message}"


def test_read_points_not_utf8(tmp_path):
    path = write(tmp_path, b"0 0 1\n10 0 1\n# caf\xe9\n0 10 1\n", mode="wb")
    with pytest.raises(BathymetryError) as info:
        read_points(path)
    assert info.value.line == 3
    assert str(info.value) == f"{path}:3: not UTF-8 text (byte 0xe9 at column 6)"


@pytest.mark.parametrize("body, count", [("", 0), ("# only comments\n\n", 0), ("0 0 1\n", 1),
                                          ("0 0 1\n1 1 1\n", 2)])
def test_read_points_too_few(tmp_path, body, count):
    path = write(tmp_path, body)
    with pytest.raises(BathymetryError) as info:
        read_points(path)
    assert info.value.line is None
    assert str(info.value).startswith(f"{path}: only {count} point")


@pytest.mark.parametrize("body", ["0 0 1\n1 1 2\n2 2 3\n5 5 1\n",      # on a diagonal
                                  "3 0 1\n3 5 1\n3 -2 1\n",            # on a meridian
                                  "1 1 1\n1 1 2\n1 1 3\n"])            # all the same place
def test_read_points_collinear(tmp_path, body):
    path = write(tmp_path, body)
    with pytest.raises(BathymetryError, match="one straight line") as info:
        read_points(path)
    assert info.value.line is None and info.value.path == path


def test_read_points_unreadable(tmp_path):
    missing = str(tmp_path / "nowhere.xyz")
    with pytest.raises(BathymetryError) as info:
        read_points(missing)
    assert str(info.value).startswith(f"{missing}: cannot read the file")
    assert info.value.line is None
    with pytest.raises(BathymetryError, match="cannot read the file"):
        read_points(tmp_path)  # a folder


def test_error_without_a_file():
    assert str(BathymetryError("bad grid")) == "bad grid"
    assert Bathymetry.from_points([[0, 0, 1], [1, 0, -1], [0, 1, 1]]).land.any()  # land
    with pytest.raises(BathymetryError, match="shape"):
        Bathymetry.from_points([[0, 0], [1, 0], [0, 1]])
    with pytest.raises(BathymetryError, match="array of numbers"):
        Bathymetry.from_points([[0, 0, 1], [1, 0], [0, 1, "x"]])
    with pytest.raises(BathymetryError, match="not finite"):
        Bathymetry.from_points([[0, 0, 1], [1, np.nan, 1], [0, 1, 1]])
    with pytest.raises(BathymetryError, match="one straight line"):
        Bathymetry.from_points([[0, 0, 1], [1, 1, 1], [2, 2, 1]])
    for bad in (0, -1.0, math.nan, "1", True):
        with pytest.raises(BathymetryError, match="resolution"):
            Bathymetry.from_points(TRIANGLE, resolution=bad)
    assert Bathymetry.from_points(TRIANGLE, resolution=np.int64(2)).resolution == (2.0, 2.0)
    with pytest.raises(BathymetryError, match="too large"):
        Bathymetry.from_points(TRIANGLE, resolution=1e-3)
    # the same point twice, with two depths, still grids
    Bathymetry.from_points(TRIANGLE + [[0.0, 0.0, 1.2], [5.0, 5.0, 1.4]], resolution=1.0)


# ---------------------------------------------------------------------------------------------
# Gridding

@pytest.fixture(scope="module")
def scattered():
    rng = np.random.default_rng(7)
    xy = rng.uniform([-50, 20], [150, 120], size=(400, 2))
    return xy


def test_linear_gridding_reproduces_a_plane_inside_the_hull(scattered):
    pts = np.column_stack([scattered, plane(scattered[:, 0], scattered[:, 1])])
    bathy = Bathymetry.from_points(pts, resolution=2.0)
    gx, gy = np.meshgrid(bathy.x, bathy.y)
    inside = Delaunay(scattered).find_simplex(np.column_stack([gx.ravel(), gy.ravel()])) >= 0
    inside = inside.reshape(gx.shape)
    assert inside.mean() > 0.8
    assert np.abs(bathy.depths - plane(gx, gy))[inside].max() < 1e-9
    # between nodes inside the hull, bilinear interpolation of a plane is the plane
    rng = np.random.default_rng(8)
    q = rng.uniform([-50, 20], [150, 120], size=(2000, 2))
    i = np.floor((q[:, 0] - bathy.x[0]) / 2.0).astype(int)
    j = np.floor((q[:, 1] - bathy.y[0]) / 2.0).astype(int)
    ok = inside[j, i] & inside[j + 1, i] & inside[j, i + 1] & inside[j + 1, i + 1]
    assert ok.sum() > 1000
    got = np.array([bathy.depth(e, n) for e, n in q[ok]])
    assert np.abs(got - plane(q[ok, 0], q[ok, 1])).max() < 1e-9


def test_unknown_outside_the_hull(scattered):
    # (this test asserted a nearest-point fill before land and unknown ground were told
    # apart: outside the survey's hull nothing is known, so the depth is NaN)
    rng = np.random.default_rng(9)
    depth = rng.uniform(0.5, 5.0, len(scattered))
    bathy = Bathymetry.from_points(np.column_stack([scattered, depth]), resolution=2.5,
                                   margin=10.0)
    x0, y0, x1, y1 = bathy.bounds
    assert x0 <= scattered[:, 0].min() - 10 and x1 >= scattered[:, 0].max() + 10
    assert y0 <= scattered[:, 1].min() - 10 and y1 >= scattered[:, 1].max() + 10
    gx, gy = np.meshgrid(bathy.x, bathy.y)
    nodes = np.column_stack([gx.ravel(), gy.ravel()])
    outside = Delaunay(scattered).find_simplex(nodes) < 0
    assert outside.sum() > 100
    assert np.isnan(bathy.depths.ravel()[outside]).all()
    assert np.isfinite(bathy.depths.ravel()[~outside]).all()
    assert not bathy.known.ravel()[outside].any()
    # positions: NaN outside the hull, a depth in cells whose four nodes are inside
    far = nodes[outside][::7]
    assert np.isnan(bathy.depth_many(far[:, 0], far[:, 1])).all()
    assert all(math.isnan(bathy.depth(e, n)) for e, n in far[:50])


def test_grid_attributes_and_default_resolution(scattered):
    pts = np.column_stack([scattered, plane(scattered[:, 0], scattered[:, 1])])
    bathy = Bathymetry.from_points(pts, source="survey.xyz")
    dx, dy = bathy.resolution
    assert dx == dy and dx in (0.5, 1.0, 2.0, 5.0)
    assert bathy.depths.shape == (len(bathy.y), len(bathy.x))
    assert bathy.bounds == (bathy.x[0], bathy.y[0], bathy.x[-1], bathy.y[-1])
    assert bathy.bounds[0] <= scattered[:, 0].min() and bathy.bounds[2] >= scattered[:, 0].max()
    assert np.allclose(np.diff(bathy.x), dx) and np.allclose(np.diff(bathy.y), dy)
    assert bathy.x[0] % dx == 0  # nodes on round coordinates
    assert bathy.points.shape == (400, 3)
    assert "from 'survey.xyz'" in repr(bathy)
    with pytest.raises(ValueError):
        bathy.depths[0, 0] = 9.0  # read-only: the scalar look-up keeps its own copy


def test_load_equals_from_points(tmp_path, scattered):
    pts = np.column_stack([scattered, plane(scattered[:, 0], scattered[:, 1])])
    path = write(tmp_path, "".join(f"{e!r} {n!r} {d!r}\n" for e, n, d in pts.tolist()))
    loaded = Bathymetry.load(path, resolution=2.0)
    direct = Bathymetry.from_points(pts, resolution=2.0)
    assert np.array_equal(loaded.depths, direct.depths, equal_nan=True) and loaded.source == path


def test_from_function():
    bathy = Bathymetry.from_function(plane, (0, 0, 10, 7), 2.0)
    assert bathy.x.tolist() == [0, 2, 4, 6, 8, 10]
    assert bathy.y.tolist() == [0, 2, 4, 6, 8]   # covers the maximum corner
    assert bathy.depth(3.0, 5.0) == pytest.approx(plane(3.0, 5.0), abs=1e-12)
    scalar_only = Bathymetry.from_function(lambda e, n: 2.0 + math.sin(e / 10.0),
                                           (0, 0, 10, 10), 1.0)
    assert scalar_only.depth(5.0, 3.0) == pytest.approx(2.0 + math.sin(0.5))
    assert Bathymetry.from_function(lambda e, n: 3.0, (0, 0, 4, 4), 1.0).depth(1, 1) == 3.0
    # land (depth <= 0) and unknown ground (NaN) are data, no longer errors
    sloped = Bathymetry.from_function(lambda e, n: e - 1.0, (0, 0, 4, 4), 1.0)
    assert sloped.land[:, :2].all() and not sloped.land[:, 2:].any()
    holed = Bathymetry.from_function(lambda e, n: np.where(e > 2, np.nan, 1.0), (0, 0, 4, 4),
                                     1.0)
    assert holed.known[:, :3].all() and not holed.known[:, 3:].any()
    assert holed.depth(1.5, 1.0) == 1.0 and math.isnan(holed.depth(2.5, 1.0))
    with pytest.raises(BathymetryError, match="no known depth"):
        Bathymetry.from_function(lambda e, n: np.nan + e, (0, 0, 4, 4), 1.0)
    with pytest.raises(BathymetryError, match="infinite"):
        Bathymetry.from_function(lambda e, n: np.inf + e, (0, 0, 4, 4), 1.0)
    with pytest.raises(BathymetryError):
        Bathymetry.from_function(plane, (0, 0, 0, 4), 1.0)


def test_constructor_checks_the_grid():
    with pytest.raises(BathymetryError, match="evenly spaced"):
        Bathymetry([0, 1, 3], [0, 1], np.ones((2, 3)))
    with pytest.raises(BathymetryError, match="evenly spaced"):
        Bathymetry([2, 1, 0], [0, 1], np.ones((2, 3)))
    with pytest.raises(BathymetryError, match="at least 2"):
        Bathymetry([0], [0, 1], np.ones((2, 1)))
    with pytest.raises(BathymetryError, match="shape"):
        Bathymetry([0, 1, 2], [0, 1], np.ones((3, 2)))


# ---------------------------------------------------------------------------------------------
# Depth look-ups

@pytest.fixture(scope="module")
def rough():
    rng = np.random.default_rng(11)
    x = -20.0 + 1.5 * np.arange(41)
    y = 5.0 + 1.5 * np.arange(31)
    return Bathymetry(x, y, rng.uniform(0.5, 4.0, (31, 41)))


def test_scalar_depth_equals_vectorised_and_scipy(rough):
    rng = np.random.default_rng(12)
    e = rng.uniform(rough.bounds[0], rough.bounds[2], 3000)
    n = rng.uniform(rough.bounds[1], rough.bounds[3], 3000)
    e[:4], n[:4] = rough.x[[0, -1, 3, 7]], rough.y[[0, -1, 5, 2]]  # on nodes and corners
    reference = RegularGridInterpolator((rough.y, rough.x), rough.depths)(np.column_stack([n, e]))
    scalar = np.array([rough.depth(a, b) for a, b in zip(e, n)])
    assert all(type(v) is float for v in scalar.tolist())
    assert np.abs(scalar - reference).max() < 1e-12
    assert np.abs(rough.depth_many(e, n) - reference).max() < 1e-12
    assert rough.depth(float(rough.x[3]), float(rough.y[5])) == rough.depths[5, 3]


def test_outside_the_grid_is_unknown(rough):
    # (this test asserted a clamp to the grid's edge before; the edge must never act as an
    # isobath, so off the grid the depth is unknown: NaN)
    rng = np.random.default_rng(13)
    x0, y0, x1, y1 = rough.bounds
    e = rng.uniform(x0 - 30, x1 + 30, 2000)
    n = rng.uniform(y0 - 30, y1 + 30, 2000)
    on = (e >= x0) & (e <= x1) & (n >= y0) & (n <= y1)
    assert 200 < on.sum() < 1800
    reference = RegularGridInterpolator((rough.y, rough.x), rough.depths, bounds_error=False,
                                        fill_value=np.nan)(np.column_stack([n, e]))
    assert np.isnan(reference[~on]).all()
    scalar = np.array([rough.depth(a, b) for a, b in zip(e, n)])
    assert np.array_equal(np.isnan(scalar), ~on) and np.array_equal(np.isnan(reference), ~on)
    assert np.abs(scalar[on] - reference[on]).max() < 1e-12
    many = rough.depth_many(e, n)
    assert np.array_equal(np.isnan(many), ~on)
    assert np.abs(many[on] - reference[on]).max() < 1e-12
    for e_, n_ in ((-math.inf, math.inf), (math.inf, y0), (x0, -math.inf)):
        assert math.isnan(rough.depth(e_, n_)) and math.isnan(float(rough.depth_many(e_, n_)))
    # the edges and the corners themselves are on the grid
    assert rough.depth(x0, y0) == rough.depths[0, 0]
    assert rough.depth(x1, y1) == pytest.approx(rough.depths[-1, -1], abs=1e-12)
    assert rough.depth_many(x1, y1) == pytest.approx(rough.depths[-1, -1], abs=1e-12)
    assert math.isnan(rough.depth(x1 + 1e-6, y1)) and math.isnan(rough.depth(x0, y0 - 1e-6))


def test_depth_many_broadcasts_and_nan(rough):
    e = np.linspace(-10, 20, 5)
    n = np.linspace(10, 40, 4)[:, None]
    out = rough.depth_many(e, n)
    assert out.shape == (4, 5)
    assert out[2, 3] == pytest.approx(rough.depth(e[3], n[2, 0]), abs=1e-12)
    assert rough.depth_many(3.0, 12.0).shape == ()
    got = rough.depth_many([0.0, np.nan, 1.0], [10.0, 10.0, np.nan])
    assert np.isnan(got[1:]).all() and np.isfinite(got[0])
    assert math.isnan(rough.depth(math.nan, 10.0)) and math.isnan(rough.depth(0.0, math.nan))


def test_first_crossing_on_a_plane():
    bathy = Bathymetry.from_function(plane, (-10, -10, 150, 150), 2.0)
    # heading north from (0, 0): depth 1 + 0.01 n reaches 1.5 at n = 50
    assert bathy.first_crossing(0, 0, 0, 1.5, "deeper") == pytest.approx((0, 50), abs=1e-6)
    assert bathy.first_crossing(0, 0, 0, 1.5) == pytest.approx((0, 50), abs=1e-6)
    assert bathy.first_crossing(0, 0, 0, 1.5, "shallower") is None
    assert bathy.first_crossing(0, 0, 0, 3.0, "deeper", max_distance=100) is None
    # heading south-west from (100, 100) (depth 4): 0.03 per metre east+north, 1/sqrt 2 each
    e, n = bathy.first_crossing(100, 100, 225, 2.5, "shallower")
    assert (e, n) == pytest.approx((50, 50), abs=1e-6)
    with pytest.raises(ValueError):
        bathy.first_crossing(0, 0, 0, 1.5, "down")


# ---------------------------------------------------------------------------------------------
# Isobaths

def _check_plane_isobaths(lines, bathy, level):
    assert len(lines) == 1
    line = lines[0]
    assert line.ndim == 2 and line.shape[1] == 2 and len(line) > 10
    # on the straight line 0.02 e + 0.01 n = level - 1
    assert np.abs(plane(line[:, 0], line[:, 1]) - level).max() < 1e-9
    # from edge to edge of the grid, where the straight line meets it
    x0, y0, x1, y1 = bathy.bounds
    for end in (line[0], line[-1]):
        assert min(abs(end[0] - x0), abs(end[0] - x1), abs(end[1] - y0), abs(end[1] - y1)) \
            < 1e-9
    ends = sorted(map(tuple, np.round([line[0], line[-1]], 9)))
    n_at = lambda e: (level - 1.0 - 0.02 * e) / 0.01  # noqa: E731
    e_at = lambda n: (level - 1.0 - 0.01 * n) / 0.02  # noqa: E731
    expected = sorted([p for p in [(x0, n_at(x0)), (x1, n_at(x1)), (e_at(y0), y0),
                                   (e_at(y1), y1)] if x0 <= p[0] <= x1 and y0 <= p[1] <= y1])
    assert np.allclose(ends, expected, atol=1e-9)


PLANE_LEVELS = [1.1234, 1.8, 2.5555]


@pytest.mark.skipif(bathymetry_module._contourpy is None, reason="contourpy is not installed")
def test_contours_of_a_plane_are_straight_lines():
    bathy = Bathymetry.from_function(plane, (0, 0, 100, 60), 1.0)
    result = bathy.contours(PLANE_LEVELS)
    assert list(result) == PLANE_LEVELS
    for level in PLANE_LEVELS:
        _check_plane_isobaths(result[level], bathy, level)
    assert bathy.contours(1.8)[1.8][0].shape == result[1.8][0].shape  # one level alone
    assert bathy.contours([0.5, 9.0]) == {0.5: [], 9.0: []}          # outside the range


def test_marching_squares_fallback_on_a_plane():
    bathy = Bathymetry.from_function(plane, (0, 0, 100, 60), 1.0)
    for level in PLANE_LEVELS:
        lines = bathymetry_module._marching_squares(bathy.x, bathy.y, bathy.depths, level)
        _check_plane_isobaths(lines, bathy, level)
    assert bathymetry_module._marching_squares(bathy.x, bathy.y, bathy.depths, 9.0) == []


def _bowl():
    # a round hole: closed isobaths, plus a saddle-rich ripple where they meet a ridge
    return Bathymetry.from_function(lambda e, n: 5.0 - 4.0 * np.exp(-(e**2 + n**2) / 800.0),
                                    (-60, -60, 60, 60), 1.5)


def test_closed_isobaths():
    bathy = _bowl()
    r = math.sqrt(-800.0 * math.log((5.0 - 3.0) / 4.0))  # where the depth is 3.0
    engines = [bathymetry_module._marching_squares(bathy.x, bathy.y, bathy.depths, 3.0)]
    if bathymetry_module._contourpy is not None:
        engines.append(bathy.contours(3.0)[3.0])
    for lines in engines:
        assert len(lines) == 1
        ring = lines[0]
        assert np.array_equal(ring[0], ring[-1])  # closed: the first point repeated
        radius = np.hypot(ring[:, 0], ring[:, 1])
        assert np.abs(radius - r).max() < 0.1
        assert np.abs(bathy.depth_many(ring[:, 0], ring[:, 1]) - 3.0).max() < 1e-9


def test_marching_squares_agrees_with_contourpy_on_rough_ground(rough):
    if bathymetry_module._contourpy is None:
        pytest.skip("contourpy is not installed")
    for level in (1.0, 2.25, 3.5):
        ours = bathymetry_module._marching_squares(rough.x, rough.y, rough.depths, level)
        theirs = rough.contours(level)[level]
        # the same points on the cell edges (saddles may join them differently)
        key = lambda lines: sorted(map(tuple, np.round(np.concatenate(lines), 6)))  # noqa
        assert set(key(ours)) == set(key(theirs))
        for line in ours:
            assert np.abs(rough.depth_many(line[:, 0], line[:, 1]) - level).max() < 1e-9


def test_draw():
    pytest.importorskip("matplotlib")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bathy = Bathymetry.from_function(plane, (0, 0, 100, 60), 2.0)
    fig, ax = plt.subplots()
    try:
        filled = bathy.draw(ax, highlight=(1.5, 2.0, 40.0))
        fig.colorbar(filled, ax=ax)
        labels = {t.get_text() for t in ax.texts}
        assert {"1.5 m", "2 m"} <= labels and "40 m" not in labels
        assert ax.get_xlabel() == "east (m)" and ax.get_ylabel() == "north (m)"
        fig.canvas.draw()
    finally:
        plt.close(fig)
    fig, ax = plt.subplots()
    try:
        Bathymetry.from_points([[0, 0, 1.0], [10, 0, 1.5], [0, 10, 2.0], [10, 10, 2.5]]).draw(
            ax, levels=[1.25, 2.0], points=True)
        fig.canvas.draw()
    finally:
        plt.close(fig)


# ---------------------------------------------------------------------------------------------
# The bundled areas close the examples' cycles

def _walk_to_isobath(bathy, start, heading, depth, going, reach=200.0, step=0.01):
    """First crossing of ``depth`` in direction ``going`` walking along ``heading``."""
    s = np.arange(0.0, reach, step)
    ue, un = math.sin(math.radians(heading)), math.cos(math.radians(heading))
    d = bathy.depth_many(start[0] + s * ue, start[1] + s * un) - depth
    hits = (d[:-1] < 0) & (d[1:] >= 0) if going == "deeper" else (d[:-1] > 0) & (d[1:] <= 0)
    if not hits.any():
        return None
    k = int(np.argmax(hits))
    at = s[k] + step * d[k] / (d[k] - d[k + 1])
    return start[0] + at * ue, start[1] + at * un


def _isobath_legs(mission):
    for cycle, legs in mission["cycles"].items():
        for leg in legs:
            if "crosses" in leg["until"]:
                yield cycle, leg


@pytest.fixture(scope="module", params=["ty_colo", "bay"])
def bundled(request):
    name = request.param
    with open(os.path.join(EXAMPLES, f"{name}.yaml"), encoding="utf-8") as f:
        mission = yaml.safe_load(f)
    return name, mission, Bathymetry.load(os.path.join(EXAMPLES, f"{name}_bathy.xyz"))


def test_bundled_files_load(bundled):
    name, mission, bathy = bundled
    path = os.path.join(EXAMPLES, f"{name}_bathy.xyz")
    with open(path, encoding="utf-8") as f:
        assert f.readline().startswith("# ")  # says what it is
    assert 300 <= len(bathy.points) <= 6000
    x0, y0, x1, y1 = bathy.bounds
    for zone, (e, n) in mission["zones"].items():
        assert x0 <= e <= x1 and y0 <= n <= y1, zone
        assert bathy.depth(e, n) > 0.0, zone  # known water: inside the survey's hull
    # the shores are surveyed too: land as negative depths, kept as land, no deeper than the
    # 0.6 m the shores rise to (examples/make_bathymetry.py)
    assert -0.62 <= np.nanmin(bathy.depths) < 0.0
    assert 0.02 < np.nanmean(np.asarray(bathy.depths) <= 0.0) < 0.2


def test_bundled_files_close_the_cycles(bundled):
    name, mission, bathy = bundled
    zones = mission["zones"]
    legs = list(_isobath_legs(mission))
    assert len(legs) == 2 * len(mission["cycles"])
    misses = {}
    for cycle, leg in legs:
        until = leg["until"]
        hit = _walk_to_isobath(bathy, zones[leg["from"]], leg["heading"], until["crosses"],
                               until["going"])
        assert hit is not None, (cycle, leg)
        end = zones[leg["to"]]
        misses[f"{leg['from']}->{leg['to']}"] = math.hypot(hit[0] - end[0], hit[1] - end[1])
        # the library's own search agrees with the walk
        assert bathy.first_crossing(*zones[leg["from"]], leg["heading"], until["crosses"],
                                    until["going"], max_distance=200) == \
            pytest.approx(hit, abs=0.02)
    assert max(misses.values()) <= 2.0, misses


def test_bundled_files_let_the_detector_arm(bundled):
    # each isobath leg starts on the near side of its isobath, beyond the hysteresis band
    name, mission, bathy = bundled
    band = mission["detection"]["hysteresis"]
    for cycle, leg in _isobath_legs(mission):
        until = leg["until"]
        start = bathy.depth(*mission["zones"][leg["from"]])
        margin = until["crosses"] - start if until["going"] == "deeper" else \
            start - until["crosses"]
        assert margin > band, (cycle, leg, start)


def test_bay_dock_is_at_the_shore():
    with open(os.path.join(EXAMPLES, "bay.yaml"), encoding="utf-8") as f:
        zones = yaml.safe_load(f)["zones"]
    bathy = Bathymetry.load(os.path.join(EXAMPLES, "bay_bathy.xyz"))
    assert bathy.depth(*zones["dock"]) == pytest.approx(1.0, abs=0.1)
    # the bottom comes up towards the shore south of the dock, to the survey's last
    # soundings; beyond them (the boat stayed off the shallows) the ground is unknown
    assert bathy.depth(zones["dock"][0], zones["dock"][1] - 12) < 0.6
    assert math.isnan(bathy.depth(zones["dock"][0], zones["dock"][1] - 25))


def test_bundled_files_regenerate_identically(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "make_bathymetry", os.path.join(EXAMPLES, "make_bathymetry.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for path in module.make_all(str(tmp_path)):
        with open(path, "rb") as made, \
                open(os.path.join(EXAMPLES, os.path.basename(path)), "rb") as bundled_file:
            assert made.read() == bundled_file.read(), os.path.basename(path)


def test_draw_land_and_unknown_ground():
    pytest.importorskip("matplotlib")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    depth = lambda e, n: np.where(n > 40, np.nan, 2.0 - 0.05 * e)  # noqa: E731
    bathy = Bathymetry.from_function(depth, (0, 0, 100, 60), 2.0)
    assert bathy.land.any() and not bathy.known.all()
    assert "land" in repr(bathy) and "unknown" in repr(bathy)
    fig, ax = plt.subplots()
    try:
        bathy.draw(ax, highlight=(1.0,))
        fig.canvas.draw()
        assert len(ax.collections) >= 2  # water shading and land
    finally:
        plt.close(fig)


def test_a_survey_of_100000_points_grids_like_the_analytic_bottom_and_griddata(tmp_path):
    """10^5 scattered soundings of a known bottom, written to a point file and gridded: the
    nodes match the bottom within the linear interpolation's error (curvature x spacing^2)
    and match scipy's griddata (the slow obvious reference) on a sample of nodes. The timing
    is in bench, not here."""
    from scipy.interpolate import griddata

    rng = np.random.default_rng(7)
    n = 100_000
    east, north = rng.uniform(0, 20_000, n), rng.uniform(0, 15_000, n)

    def bottom(e, nn):
        return 50.0 + 30.0 * np.sin(e / 3000.0) * np.cos(nn / 2000.0)

    path = tmp_path / "survey.xyz"
    np.savetxt(path, np.column_stack([east, north, bottom(east, north)]), fmt="%.4f")
    b = Bathymetry.load(str(path), resolution=25.0)  # 0.5 M nodes: the test stays short
    assert b.depths.shape == (601, 801)
    gx, gy = np.meshgrid(b.x, b.y)
    known = ~np.isnan(b.depths)
    assert known.mean() > 0.97  # the hull of uniform points is nearly the box
    assert np.allclose(b.points[:, :2], np.column_stack([east, north]), atol=1e-4)
    # inside, a triangle's side is under 200 m (spacing about 50 m) and the curvature at most
    # 30 / 2000^2 per m: the error is under 0.05 m; the hull's own edge has long slivers
    err = np.abs(b.depths[known] - bottom(gx[known], gy[known]))
    inner = (gx[known] > 500) & (gx[known] < 19_500) & (gy[known] > 500) & (gy[known] < 14_500)
    assert err[inner].max() < 0.05 and err.mean() < 0.005 and err.max() < 1.0
    # griddata on the points of a 3 km window (a Delaunay triangle is local: its empty
    # circle, some 100 m across here, lies well inside the window) at the nodes of its
    # middle 2 km
    pts = b.points
    win = (pts[:, 0] > 4000) & (pts[:, 0] < 7000) & (pts[:, 1] > 4000) & (pts[:, 1] < 7000)
    mid = (gx >= 4500) & (gx <= 6500) & (gy >= 4500) & (gy <= 6500)
    ref = griddata(pts[win, :2], pts[win, 2], np.column_stack([gx[mid], gy[mid]]))
    assert not np.isnan(ref).any() and len(ref) > 6000
    np.testing.assert_allclose(b.depths[mid], ref, atol=1e-9)
