"""Bathymetry formats: NetCDF, GeoTIFF and point files read to the same bottom; land, missing
data and the grid's edge never make a false bounce; ordinary kriging; one-line errors."""

from __future__ import annotations

import importlib.util

import netCDF4  # noqa: F401  - before anything that could bring codac in (codac first crashes)

import math
import os
import subprocess
import sys

import numpy as np
import pytest
import rasterio
import xarray as xr
from pyproj import CRS, Geod, Transformer
from affine import Affine

from bathymetry import kriging as bathymetry_kriging
from bathymetry import (DEEP, LAND, SHALLOW, UNKNOWN, Bathymetry, BathymetryError,
                                 file_kind)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ORIGIN = (48.43, -4.62)            # lat, lon: off Brest, UTM zone 30 (convergence ~ -1.2 deg)
UTM = CRS.from_epsg(32630)
GEOD = Geod(ellps="WGS84")
TOL = 0.03                         # metres: bilinear and triangulation error on this bottom


def from_origin(west, north, dx, dy):
    """The affine transform of a north-up raster (rasterio's from_origin, without its
    deprecated operator)."""
    return Affine(dx, 0.0, west, 0.0, -dy, north)


def bottom(e, n):
    """The true depth (m, positive down) at metres east/north of ORIGIN: land to the
    north-west (depth < 0), deepening to the south-east, a gentle swell."""
    return 3.0 + 0.002 * e - 0.003 * n + 0.8 * np.sin(e / 200.0) * np.cos(n / 170.0)


def local_of(lon, lat):
    """Metres east and north of ORIGIN, by geodesic distance and azimuth (the definition of
    the azimuthal equidistant projection, computed without it)."""
    lon, lat = np.broadcast_arrays(np.asarray(lon, float), np.asarray(lat, float))
    az, _, dist = GEOD.inv(np.full(lon.shape, ORIGIN[1]), np.full(lon.shape, ORIGIN[0]),
                           lon, lat)
    az = np.radians(az)
    return dist * np.sin(az), dist * np.cos(az)


# the source grids: geographic (about 25 m cells) and UTM (25 m)
LON = np.linspace(-4.638, -4.602, 110)
LAT = np.linspace(48.4205, 48.4395, 90)
X0, Y0 = Transformer.from_crs("EPSG:4326", UTM, always_xy=True).transform(ORIGIN[1], ORIGIN[0])
UX = np.round(X0) + 25.0 * np.arange(-55, 56)
UY = np.round(Y0) + 25.0 * np.arange(-42, 43)


def geographic_depths():
    glon, glat = np.meshgrid(LON, LAT)
    return bottom(*local_of(glon, glat))                 # rows along LAT (south to north)


def utm_depths():
    gx, gy = np.meshgrid(UX, UY)
    lon, lat = Transformer.from_crs(UTM, "EPSG:4326", always_xy=True).transform(gx, gy)
    return bottom(*local_of(lon, lat))


def hole(values, rows, cols):
    out = values.copy()
    out[rows, cols] = np.nan
    return out


HOLE = (slice(40, 50), slice(60, 72))   # a block of missing cells in each source grid


def write_geo_netcdf(path, engine):
    depth = hole(geographic_depths(), *HOLE)
    ds = xr.Dataset({"elevation": (("lat", "lon"), -depth[::-1])},   # north-up rows
                    coords={"lat": LAT[::-1], "lon": LON})
    ds.lat.attrs.update(units="degrees_north", standard_name="latitude")
    ds.lon.attrs.update(units="degrees_east", standard_name="longitude")
    ds.elevation.attrs.update(units="m")                 # positive up, said by its name
    ds.to_netcdf(path, engine=engine, encoding={"elevation": {"_FillValue": -9999.0}})


def write_utm_netcdf(path):
    depth = hole(utm_depths(), *HOLE)
    ds = xr.Dataset({"bottom": (("y", "x"), depth.astype(np.float32)),
                     "crs": ((), np.int32(0))}, coords={"x": UX, "y": UY})
    ds.x.attrs.update(units="m", standard_name="projection_x_coordinate")
    ds.y.attrs.update(units="m", standard_name="projection_y_coordinate")
    ds.bottom.attrs.update(positive="down", units="m", grid_mapping="crs")
    ds.crs.attrs.update(crs_wkt=UTM.to_wkt())
    ds.to_netcdf(path, engine="netcdf4", encoding={"bottom": {"_FillValue": np.float32(-1e20)}})


def write_geo_tiff(path):
    elevation = -hole(geographic_depths(), *HOLE)[::-1]   # rows north to south
    elevation = np.where(np.isnan(elevation), -32768.0, elevation).astype(np.float32)
    dlon, dlat = LON[1] - LON[0], LAT[1] - LAT[0]
    transform = from_origin(LON[0] - dlon / 2, LAT[-1] + dlat / 2, dlon, dlat)
    with rasterio.open(path, "w", driver="GTiff", width=len(LON), height=len(LAT), count=1,
                       dtype="float32", crs="EPSG:4326", transform=transform,
                       nodata=-32768.0) as dst:
        dst.write(elevation, 1)


def write_utm_tiff(path):
    depth = hole(utm_depths(), *HOLE)[::-1]
    depth = np.where(np.isnan(depth), -9999.0, depth).astype(np.float32)
    transform = from_origin(UX[0] - 12.5, UY[-1] + 12.5, 25.0, 25.0)
    with rasterio.open(path, "w", driver="GTiff", width=len(UX), height=len(UY), count=1,
                       dtype="float32", crs=UTM, transform=transform, nodata=-9999.0) as dst:
        dst.write(depth, 1)
        dst.set_band_description(1, "water depth (m)")   # depth, not elevation


def write_xyz(path, seed=3):
    # soundings about every 20 m, as a survey's lines would give them
    rng = np.random.default_rng(seed)
    e, n = np.meshgrid(np.arange(-1300.0, 1301.0, 20.0), np.arange(-1000.0, 1001.0, 20.0))
    e = e.ravel() + rng.uniform(-4, 4, e.size)
    n = n.ravel() + rng.uniform(-4, 4, n.size)
    with open(path, "w") as f:
        f.write("# east north depth: a survey in local metres, land as negative depths\n")
        for a, b, d in zip(e, n, bottom(e, n)):
            f.write(f"{a:.3f} {b:.3f} {d:.5f}\n")


WRITERS = {"geo4.nc": lambda p: write_geo_netcdf(p, "netcdf4"),
           "geo3.nc": lambda p: write_geo_netcdf(p, "scipy"),
           "utm.nc": write_utm_netcdf, "geo.tif": write_geo_tiff, "utm.tif": write_utm_tiff,
           "survey.xyz": write_xyz}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("formats")
    out = {}
    for name, write in WRITERS.items():
        out[name] = str(folder / name)
        write(out[name])
    return out


@pytest.fixture(scope="module")
def loaded(files):
    return {name: Bathymetry.load(path, origin=ORIGIN, resolution=20.0)
            for name, path in files.items()}


# ---------------------------------------------------------------------------------------------
# The same bottom in every format

@pytest.mark.parametrize("name", list(WRITERS))
def test_each_format_reads_the_true_bottom(loaded, files, name):
    bathy = loaded[name]
    assert file_kind(files[name]) == ("points" if name.endswith(".xyz") else
                                      "netcdf" if name.endswith(".nc") else "geotiff")
    assert bathy.resolution == (20.0, 20.0) and bathy.x[0] % 20.0 == 0.0
    gx, gy = np.meshgrid(bathy.x, bathy.y)
    known = bathy.known
    assert 0.6 < known.mean() < 1.0
    err = np.abs(bathy.depths - bottom(gx, gy))[known]
    assert err.max() < TOL, (name, err.max())
    # land is kept as land, with its (negative) depth, on every format
    assert bathy.land.any() and (bathy.depths[bathy.land] <= 0).all()
    truly_land = bottom(gx, gy) < -0.1
    assert np.array_equal(bathy.land[known & truly_land], np.ones((known & truly_land).sum(),
                                                                  bool))
    if not name.endswith(".xyz"):
        # the hole in the source is unknown here, around (east, north) of its centre cell
        assert bathy.origin == ORIGIN and bathy.crs is not None
        e, n = _hole_centre(name)
        assert math.isnan(bathy.depth(e, n))
        assert math.isnan(float(bathy.depth_many(e, n)))


def _hole_centre(name):
    r, c = 45, 66
    if name.startswith("geo"):
        e, n = local_of(LON[c], LAT[r])
    else:
        lon, lat = Transformer.from_crs(UTM, "EPSG:4326", always_xy=True).transform(UX[c],
                                                                                   UY[r])
        e, n = local_of(lon, lat)
    return float(e), float(n)


def test_formats_agree_with_each_other(loaded):
    rng = np.random.default_rng(5)
    e = rng.uniform(-1000, 1000, 3000)
    n = rng.uniform(-800, 800, 3000)
    reads = {name: b.depth_many(e, n) for name, b in loaded.items()}
    reference = reads["survey.xyz"]
    for name, values in reads.items():
        both = np.isfinite(values) & np.isfinite(reference)
        assert both.mean() > 0.7, name
        assert np.abs(values - reference)[both].max() < 2 * TOL, name
    # NetCDF 3 (scipy) and NetCDF 4 (netCDF4) hold the same numbers: the same grid
    assert np.array_equal(loaded["geo4.nc"].depths, loaded["geo3.nc"].depths, equal_nan=True)


def test_a_projected_grid_is_reprojected_not_taken_as_local_metres(files, loaded):
    # the UTM grid's north is 1.2 degrees off true north here: taken as metres from the
    # origin's UTM position, positions 1 km away would be off by ~20 m, depths by ~0.05 m
    bathy = loaded["utm.tif"]
    naive = Bathymetry(UX - X0, UY - Y0, utm_depths())
    gx, gy = np.meshgrid(bathy.x, bathy.y)
    inside = bathy.known & (np.hypot(gx, gy) > 800)
    naive_err = np.abs(naive.depth_many(gx, gy) - bottom(gx, gy))
    assert naive_err[inside & np.isfinite(naive_err)].max() > 2 * TOL
    assert np.abs(bathy.depths - bottom(gx, gy))[inside].max() < TOL


def test_origin_defaults_to_the_grid_centre(files):
    centred = Bathymetry.load(files["geo.tif"], resolution=20.0)
    lat, lon = centred.origin
    assert lat == pytest.approx(LAT.mean(), abs=1e-6) and lon == pytest.approx(LON.mean(),
                                                                               abs=1e-6)
    # the same place read in both frames: the origin of one is at local_of(centre) in the other
    at = local_of(lon, lat)
    placed = Bathymetry.load(files["geo.tif"], origin=ORIGIN, resolution=20.0)
    assert placed.depth(float(at[0]), float(at[1])) == pytest.approx(centred.depth(0.0, 0.0),
                                                                     abs=TOL)
    assert centred.depth(0.0, 0.0) == pytest.approx(float(bottom(*at)), abs=TOL)


def test_default_resolution_is_the_sources(files):
    b = Bathymetry.load(files["utm.nc"], origin=ORIGIN)
    assert b.resolution == (25.0, 25.0)
    b = Bathymetry.load(files["geo4.nc"], origin=ORIGIN)
    assert 20.0 <= b.resolution[0] <= 26.0  # about 0.00033 deg of latitude or longitude


def test_a_local_metre_grid_is_read_as_it_is(tmp_path):
    # x/y in metres and no grid_mapping: the mission's own metres, not moved or resampled
    x = np.arange(-10.0, 30.0, 2.0)
    y = np.arange(5.0, 25.0, 2.5)
    depth = 1.0 + 0.1 * x[None, :] - 0.05 * y[:, None]
    depth[3, 4] = np.nan
    path = str(tmp_path / "local.nc")
    xr.Dataset({"depth": (("y", "x"), depth)}, coords={"x": x, "y": y}).to_netcdf(path)
    b = Bathymetry.load(path, origin=ORIGIN)   # no CRS: the origin changes nothing
    assert b.origin is None and b.crs is None
    assert np.array_equal(b.x, x) and np.array_equal(b.y, y)
    assert np.array_equal(b.depths, depth, equal_nan=True)
    path = str(tmp_path / "local.tif")
    with rasterio.open(path, "w", driver="GTiff", width=len(x), height=len(y), count=1,
                       dtype="float64", transform=from_origin(-11.0, 23.75, 2.0, 2.5)) as dst:
        dst.write(-depth[::-1], 1)   # elevation, rows north to south, no CRS
    b = Bathymetry.load(path)
    assert np.allclose(b.x, x) and np.allclose(b.y, y)
    assert np.allclose(b.depths, depth, equal_nan=True)


def test_an_esri_ascii_grid_is_read_as_a_raster(tmp_path):
    # elevation models often come as ESRI ASCII grids: elevation, nodata, no CRS
    text = ("ncols 4\nnrows 3\nxllcorner 100\nyllcorner 200\ncellsize 10\n"
            "NODATA_value -9999\n-1 -2 -3 -9999\n-1 -2 -3 -4\n1 -2 -3 -4\n")
    for name in ("mnt.asc", "mnt.grid"):   # by the extension, and by the content
        path = tmp_path / name
        path.write_text(text)
        assert file_kind(path) == "geotiff"
        b = Bathymetry.load(str(path))
        assert b.x.tolist() == [105.0, 115.0, 125.0, 135.0] and b.y.tolist() == [205.0, 215.0,
                                                                                   225.0]
        assert b.depths.tolist()[0] == [-1.0, 2.0, 3.0, 4.0]     # the last row is the south
        assert math.isnan(b.depths[2, 3]) and b.is_land(105.0, 205.0)


def test_uneven_axes_are_resampled(tmp_path):
    x = np.array([0.0, 1.0, 3.0, 6.0, 10.0])
    y = np.array([0.0, 2.0, 4.0])
    path = str(tmp_path / "uneven.nc")
    xr.Dataset({"depth": (("y", "x"), 2.0 + 0.5 * x[None, :] + 0 * y[:, None])},
               coords={"x": x, "y": y}).to_netcdf(path)
    b = Bathymetry.load(path)
    assert b.resolution == (1.0, 1.0) and b.bounds == (0.0, 0.0, 10.0, 4.0)
    assert np.allclose(b.depths, 2.0 + 0.5 * b.x[None, :])


def test_cf_depth_and_elevation_markers(tmp_path):
    x, y = np.arange(4.0), np.arange(3.0)
    values = np.full((3, 4), 2.0)
    cases = [({"positive": "down"}, "z", 2.0), ({"positive": "up"}, "depth", -2.0),
             ({"standard_name": "sea_floor_depth_below_sea_surface"}, "v", 2.0),
             ({"standard_name": "height_above_mean_sea_level"}, "v", -2.0),
             ({}, "water_depth", 2.0), ({}, "elevation", -2.0), ({}, "Band1", -2.0)]
    for k, (attrs, name, expected) in enumerate(cases):
        path = str(tmp_path / f"m{k}.nc")
        ds = xr.Dataset({name: (("y", "x"), values)}, coords={"x": x, "y": y})
        ds[name].attrs.update(attrs)
        ds.to_netcdf(path)
        assert Bathymetry.load(path).depth(1.5, 1.0) == expected, (attrs, name)
    # several grids: the one that says it is the bathymetry (EMODnet holds stdev, min, max...)
    path = str(tmp_path / "several.nc")
    xr.Dataset({"stdev": (("y", "x"), values * 0.1), "elevation": (("y", "x"), -values),
                "interpolations": (("y", "x"), values * 0)},
               coords={"x": x, "y": y}).to_netcdf(path)
    assert Bathymetry.load(path).depth(1.5, 1.0) == 2.0
    path = str(tmp_path / "tagged.tif")
    with rasterio.open(path, "w", driver="GTiff", width=4, height=3, count=1, dtype="float64",
                       transform=from_origin(0, 3, 1, 1)) as dst:
        dst.write(values, 1)
        dst.update_tags(1, positive="down")
    assert Bathymetry.load(path).depth(1.5, 1.0) == 2.0


# ---------------------------------------------------------------------------------------------
# Land, missing data and the edge never bounce

def _crossings(s, d, level):
    """Where consecutive known samples straddle ``level``: (s, 'deeper'|'shallower')."""
    a, b = d[:-1] - level, d[1:] - level
    ok = np.isfinite(a) & np.isfinite(b)
    out = []
    for k in np.nonzero(ok & (a < 0) & (b >= 0))[0]:
        out.append((float(s[k]), "deeper"))
    for k in np.nonzero(ok & (a > 0) & (b <= 0))[0]:
        out.append((float(s[k]), "shallower"))
    return sorted(out)


def _sentinel_grids(tmp_path):
    """One water bottom (2 m at east 0 to 4 m at east 100) with a block of missing cells
    (east 40..60, north 40..60), in each grid format: missing as NaN, as a NetCDF _FillValue
    and as a GeoTIFF nodata value that would read as 32 m of water if taken as data (the
    GeoTIFF holds millimetres, in int16)."""
    x = np.arange(0.0, 101.0, 2.0)
    y = np.arange(0.0, 101.0, 2.0)
    depth = np.broadcast_to(2.0 + 0.02 * x[None, :], (len(y), len(x))).copy()
    gap = (np.abs(y[:, None] - 50.0) <= 10.0) & (np.abs(x[None, :] - 50.0) <= 10.0)
    depth[gap] = np.nan
    nc = str(tmp_path / "gap.nc")
    ds = xr.Dataset({"depth": (("y", "x"), depth)}, coords={"x": x, "y": y})
    ds.to_netcdf(nc, encoding={"depth": {"_FillValue": -9999.0}})
    tif = str(tmp_path / "gap.tif")
    with rasterio.open(tif, "w", driver="GTiff", width=len(x), height=len(y), count=1,
                       dtype="int16", transform=from_origin(-1, 101, 2, 2), nodata=-32768) as dst:
        elev = np.where(np.isnan(depth), -32768, np.round(-depth * 1000))[::-1]
        dst.write(elev.astype(np.int16), 1)
    tif_bathy = Bathymetry.load(tif)
    tif_bathy_m = Bathymetry(tif_bathy.x, tif_bathy.y, tif_bathy.depths / 1000.0)
    return {"array": Bathymetry(x, y, depth), "netcdf": Bathymetry.load(nc),
            "geotiff": tif_bathy_m}


def test_missing_cells_and_the_edge_never_make_a_crossing(tmp_path):
    s = np.arange(-60.0, 160.0, 0.05)   # along north = 50, heading east, from off the grid
    for name, bathy in _sentinel_grids(tmp_path).items():
        d = bathy.depth_many(s, np.full_like(s, 50.0))
        assert np.isnan(d[s < -1e-6]).all() and np.isnan(d[s > 100 + 1e-6]).all(), name
        assert np.isnan(d[(s > 40) & (s < 60)]).all(), name
        scalar = np.array([bathy.depth(v, 50.0) for v in s[::37]])
        assert np.array_equal(np.isnan(scalar), np.isnan(d[::37])), name
        for level, expected in ((1.0, []), (2.5, [25.0]), (3.0, []), (3.5, [75.0]),
                                (4.5, []), (10.0, [])):
            # 3.0 m lies in the missing block: unknown, so not seen; the edges (2 m, 4 m) and
            # the nodata value are no isobath
            seen = _crossings(s, d, level)
            assert [round(at) for at, _ in seen] == expected, (name, level, seen)
            assert all(way == "deeper" for _, way in seen)
            hit = bathy.first_crossing(-60.0, 50.0, 90.0, level, max_distance=220.0)
            assert (hit is None) == (not expected), (name, level)
            if hit is not None:
                assert hit == pytest.approx((expected[0], 50.0), abs=1e-6)
        assert bathy.first_crossing(150.0, 50.0, 270.0, 3.0, max_distance=200.0) is None
        assert bathy.classify(3.0)[25, 25] == UNKNOWN and bathy.classify(3.0)[25, 5] == SHALLOW


def test_the_contours_stop_at_unknown_ground(tmp_path):
    for name, bathy in _sentinel_grids(tmp_path).items():
        lines = bathy.contours([3.0])[3.0]
        pts = np.concatenate(lines)
        assert np.allclose(pts[:, 0], 50.0)          # the isobath itself, north-south
        assert not ((pts[:, 1] > 40.5) & (pts[:, 1] < 59.5)).any(), name   # not across the gap


def test_land_is_kept_and_only_its_shore_is_crossed(tmp_path):
    # water 3 m at east 0, shoaling to the shore at east 60, land 2 m high at east 100
    x = np.arange(0.0, 101.0, 2.0)
    y = np.arange(0.0, 41.0, 2.0)
    truth = lambda e, n: 3.0 - 0.05 * e + 0 * n  # noqa: E731
    gx, gy = np.meshgrid(x, y)
    pts = np.column_stack([gx.ravel(), gy.ravel(), truth(gx, gy).ravel()])
    xyz = tmp_path / "shore.xyz"
    xyz.write_text("".join(f"{a:g} {b:g} {c:.4f}\n" for a, b, c in pts))
    nc = str(tmp_path / "shore.nc")
    xr.Dataset({"elevation": (("y", "x"), -truth(gx, gy))},
               coords={"x": x, "y": y}).to_netcdf(nc)
    s = np.arange(-20.0, 120.0, 0.05)
    for bathy in (Bathymetry.load(str(xyz), 2.0), Bathymetry.load(nc), Bathymetry(x, y,
                                                                             truth(gx, gy))):
        assert bathy.land.sum() == (truth(gx, gy) <= 0).sum()
        assert bathy.depth(80.0, 20.0) == pytest.approx(-1.0, abs=1e-3)   # kept, not clipped
        assert bathy.is_land(80.0, 20.0) and bathy.is_land(60.0, 20.0)
        assert not bathy.is_land(59.0, 20.0) and not bathy.is_land(130.0, 20.0)  # off-grid
        d = bathy.depth_many(s, 20.0)
        for level in (0.5, 1.0, 2.0):
            # the only crossing is the real one, on the way to the shore, shoaling
            assert [(round(a, 1), w) for a, w in _crossings(s, d, level)] == \
                [(round((3.0 - level) / 0.05, 1), "shallower")]
        codes = bathy.classify(1.0)
        assert set(np.unique(codes[:, x <= 38])) == {DEEP} and \
            set(np.unique(codes[:, (x >= 42) & (x < 60)])) == {SHALLOW}
        assert set(np.unique(codes[:, x >= 60])) == {LAND}


# ---------------------------------------------------------------------------------------------
# Ordinary kriging

def smooth(e, n):
    return 2.0 + 0.6 * np.sin(e / 30.0) + 0.4 * np.cos(n / 25.0)


@pytest.fixture(scope="module")
def survey():
    rng = np.random.default_rng(21)
    xy = rng.uniform(0.0, 100.0, size=(500, 2))
    return np.column_stack([xy, smooth(xy[:, 0], xy[:, 1])])


def test_kriging_reproduces_a_smooth_surface(survey):
    kriged = Bathymetry.from_points(survey, resolution=2.0, kriging="ordinary")
    linear = Bathymetry.from_points(survey, resolution=2.0)
    assert np.array_equal(kriged.known, linear.known)    # the same hull: NaN outside it
    gx, gy = np.meshgrid(kriged.x, kriged.y)
    inner = kriged.known & (gx > 10) & (gx < 90) & (gy > 10) & (gy < 90)
    err_k = np.abs(kriged.depths - smooth(gx, gy))[inner]
    err_l = np.abs(linear.depths - smooth(gx, gy))[inner]
    assert err_k.max() < 0.05 and err_k.mean() < 0.01
    assert err_k.mean() < 1.2 * err_l.mean()
    assert not np.array_equal(kriged.depths[inner], linear.depths[inner])


def _ordinary_kriging_by_hand(points, at, slope, nugget, k):
    """The textbook ordinary kriging system with a linear variogram, nearest k points."""
    d = np.hypot(points[:, 0] - at[0], points[:, 1] - at[1])
    near = np.argsort(d)[:k]
    p = points[near]
    gamma = lambda h: np.where(h > 0, slope * h + nugget, 0.0)  # noqa: E731
    h = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
    a = np.ones((k + 1, k + 1))
    a[:k, :k] = gamma(h)
    a[k, k] = 0.0
    b = np.append(gamma(d[near]), 1.0)
    w = np.linalg.solve(a, b)
    return float(w[:k] @ p[:, 2])


def test_kriging_equals_the_textbook_system(survey, monkeypatch):
    nodes = np.array([[20.0, 30.0], [50.5, 50.5], [77.0, 12.0], [5.0, 95.0], [63.3, 81.9]])
    params = bathymetry_kriging.fit_variogram(survey, "linear")
    assert set(params) == {"slope", "nugget"} and params["slope"] > 0
    ours = bathymetry_kriging.krige(survey, nodes, neighbours=12)
    by_hand = [_ordinary_kriging_by_hand(survey, q, params["slope"], params["nugget"], 12)
               for q in nodes]
    assert np.abs(ours - by_hand).max() < 1e-6
    # tiles of 2 nodes give exactly what one tile gives: every node sees its own neighbours
    monkeypatch.setattr(bathymetry_kriging, "TILE_NODES", 2)
    assert np.abs(bathymetry_kriging.krige(survey, nodes, neighbours=12) - ours).max() < 1e-9
    # and so do tiles halved for a dense survey (at most 30 points per kriging system)
    monkeypatch.setattr(bathymetry_kriging, "TILE_NODES", 4096)
    monkeypatch.setattr(bathymetry_kriging, "TILE_POINTS", 30)
    assert np.abs(bathymetry_kriging.krige(survey, nodes, neighbours=12) - ours).max() < 1e-9
    grid = np.column_stack([np.repeat(np.arange(10.0, 90.0, 8.0), 10),
                            np.tile(np.arange(10.0, 90.0, 8.0), 10)])
    split = bathymetry_kriging.krige(survey, grid, neighbours=12)
    monkeypatch.setattr(bathymetry_kriging, "TILE_POINTS", 3000)
    assert np.abs(split - bathymetry_kriging.krige(survey, grid, neighbours=12)).max() < 1e-9


def test_kriging_options_and_errors(survey, tmp_path):
    path = tmp_path / "s.xyz"
    path.write_text("".join(f"{a!r} {b!r} {c!r}\n" for a, b, c in survey.tolist()))
    b = Bathymetry.load(str(path), resolution=5.0, kriging="ordinary")
    assert b.known.mean() > 0.8 and b.points.shape == (500, 3)
    spherical = Bathymetry.from_points(survey, resolution=5.0, kriging="ordinary",
                                       variogram_model="spherical")
    assert np.nanmax(np.abs(spherical.depths - b.depths)) > 0  # another model, another grid
    flat = Bathymetry.from_points([[0, 0, 2.0], [10, 0, 2.0], [0, 10, 2.0], [10, 10, 2.0]],
                                  resolution=1.0, kriging="ordinary")
    assert np.allclose(flat.depths, 2.0)
    with pytest.raises(BathymetryError, match="unknown kriging 'universal'"):
        Bathymetry.from_points(survey, kriging="universal")
    with pytest.raises(BathymetryError, match="unknown variogram model"):
        Bathymetry.from_points(survey, kriging="ordinary", variogram_model="cubic")


# ---------------------------------------------------------------------------------------------
# Malformed files: one line, naming the file

def _bad_files(tmp_path, files):
    out = []

    def add(name, writer, message):
        path = str(tmp_path / name)
        writer(path)
        out.append((path, message))

    add("garbage.nc", lambda p: open(p, "w").write("not a netcdf\n"), "not a NetCDF file")
    add("garbage.tif", lambda p: open(p, "w").write("not a tiff\n"), "not a GeoTIFF")
    add("cut.nc", lambda p: open(p, "wb").write(open(files["geo4.nc"], "rb").read()[:3000]),
        "cannot read the NetCDF file")
    add("empty.nc", lambda p: xr.Dataset({"v": ("t", np.arange(3.0))}).to_netcdf(p),
        "no depth or elevation variable")
    add("two.nc", lambda p: xr.Dataset({"a": (("y", "x"), np.ones((2, 2))),
                                        "b": (("y", "x"), np.ones((2, 2)))},
                                       coords={"x": [0.0, 1.0], "y": [0.0, 1.0]}).to_netcdf(p),
        "several grids ('a', 'b')")
    add("zigzag.nc", lambda p: xr.Dataset({"depth": (("y", "x"), np.ones((2, 3)))},
                                          coords={"x": [0.0, 2.0, 1.0],
                                                  "y": [0.0, 1.0]}).to_netcdf(p),
        "x coordinates are not monotonic")

    def feet(p):
        ds = xr.Dataset({"depth": (("y", "x"), np.ones((2, 2)))},
                        coords={"x": [0.0, 1.0], "y": [0.0, 1.0]})
        ds.x.attrs["units"] = "ft"
        ds.to_netcdf(p)
    add("feet.nc", feet, "coordinate 'x' is in 'ft'")
    add("void.nc", lambda p: xr.Dataset({"depth": (("y", "x"), np.full((2, 2), np.nan))},
                                        coords={"x": [0.0, 1.0], "y": [0.0, 1.0]}).to_netcdf(p),
        "no known depth")

    def tiny(p):
        with rasterio.open(p, "w", driver="GTiff", width=1, height=1, count=1,
                           dtype="float32", transform=from_origin(0, 1, 1, 1)) as dst:
            dst.write(np.ones((1, 1), np.float32), 1)
    add("tiny.tif", tiny, "at least 2 x 2 cells")
    out.append((str(tmp_path / "missing.nc"), "cannot read the file"))
    out.append((str(tmp_path / "missing.tif"), "cannot read the file"))
    return out


def test_malformed_files_give_one_line_errors(tmp_path, files):
    for path, message in _bad_files(tmp_path, files):
        with pytest.raises(BathymetryError) as info:
            Bathymetry.load(path)
        text = str(info.value)
        assert text.startswith(f"{path}: ") and message in text, (path, text)
        assert "\n" not in text and info.value.line is None
    with pytest.raises(BathymetryError, match="kriging interpolates survey points"):
        Bathymetry.load(files["utm.tif"], kriging="ordinary")
    with pytest.raises(BathymetryError, match="origin must be"):
        Bathymetry.load(files["utm.tif"], origin=(95.0, 0.0))
    with pytest.raises(BathymetryError, match="resolution"):
        Bathymetry.load(files["utm.nc"], resolution=-1.0)


def test_cli_flies_a_grid_and_reports_bad_ones(tmp_path):
    # ty_colo's survey, gridded and written as a NetCDF grid in the mission's metres
    survey = Bathymetry.load(os.path.join(ROOT, "examples", "ty_colo_bathy.xyz"))
    grid = str(tmp_path / "ty_colo.nc")
    xr.Dataset({"depth": (("y", "x"), np.asarray(survey.depths))},
               coords={"x": survey.x, "y": survey.y}).to_netcdf(grid)
    gozone = [sys.executable, "-m", "cli"]
    mission = os.path.join(ROOT, "examples", "ty_colo.yaml")
    run = lambda *a: subprocess.run(gozone + list(a), capture_output=True, text=True,  # noqa
                                    cwd=ROOT, timeout=120)
    ok = run("simulate", mission, "loop small_l 1 times", "--bathymetry", grid, "--json")
    assert ok.returncode == 0, ok.stderr
    assert '"status": "done"' in ok.stdout and ok.stderr == ""
    bad = tmp_path / "bad.nc"
    bad.write_text("nope\n")
    for extra in (["--bathymetry", str(bad)], ["--bathymetry", grid, "--kriging", "ordinary"]):
        out = run("simulate", mission, "loop small_l 1 times", *extra)
        assert out.returncode == 2 and out.stdout == ""
        lines = out.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("gozone: error: "), out.stderr


def test_longitudes_from_0_to_360(tmp_path, loaded):
    depth = geographic_depths()
    path = str(tmp_path / "east.nc")
    ds = xr.Dataset({"depth": (("lat", "lon"), depth)}, coords={"lat": LAT, "lon": LON + 360})
    ds.lon.attrs["units"] = "degrees_east"
    ds.lat.attrs["units"] = "degrees_north"
    ds.to_netcdf(path)
    b = Bathymetry.load(path, origin=ORIGIN, resolution=20.0)
    same = loaded["geo4.nc"]
    assert b.known.mean() > 0.9
    both = b.known & same.known if b.depths.shape == same.depths.shape else None
    assert both is not None and both.mean() > 0.8
    assert np.abs(b.depths - same.depths)[both].max() < 1e-9


def test_netcdf4_after_codac_is_an_error_not_a_crash(files):
    # importing netCDF4 after codac crashes the process: the reader refuses instead
    if importlib.util.find_spec("codac") is None:  # not importorskip: importing codac here
        pytest.skip("codac is not installed")       # would switch this process's rounding
    code = ("import codac, sys\n"
            "from bathymetry import Bathymetry, BathymetryError\n"
            f"print(Bathymetry.load({files['geo3.nc']!r}).known.any())\n"   # NetCDF 3: fine
            "try:\n"
            f"    Bathymetry.load({files['geo4.nc']!r})\n"
            "except BathymetryError as e:\n"
            "    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[0] == "True"
    assert "after codac was imported" in out.stdout.splitlines()[1]
