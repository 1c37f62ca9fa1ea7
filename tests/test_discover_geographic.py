"""A geographic survey 150 km across at 60 N, as a NetCDF in latitude and longitude: the
areas, lengths and bounces discovery works with are true metres, checked against pyproj's
geodesics on the ellipsoid (pyproj.Geod), not against the projection discovery uses.

The bottom is defined on latitude and longitude: a lake whose shore is a hexagon given in
degrees, deepening away from it (distances taken on an equirectangular plane of the degrees:
whatever plane, the depth is a function of latitude and longitude, and the isobath a known
curve of them). A reader that took degrees for metres, or scaled longitude by the wrong
cosine, would be off by per cents over 150 km at this latitude.
"""

from __future__ import annotations

import netCDF4  # noqa: F401  - before anything that could bring codac in (codac first crashes)

import numpy as np
import pytest
import shapely
import xarray as xr
from pyproj import Geod, Transformer

from bathymetry import Bathymetry
from bathymetry.formats import local_crs
from discover.coverage import footprint, navigable_area
from discover.lapmap import Grid
from discover.synthetic import polygon_depths

GEOD = Geod(ellps="WGS84")
LAT0, LON0 = 60.0, 5.0
KM_PER_DEG = 111.2  # the equirectangular plane the depths are defined on (any would do)
COS0 = np.cos(np.radians(LAT0))
# the shore, degrees (lon, lat): about 150 km east-west and 110 km north-south
SHORE_DEG = [(3.8, 59.6), (6.0, 59.55), (6.3, 60.05), (5.6, 60.45), (4.3, 60.4), (3.7, 60.0)]
SLOPE = 0.05 / 300.0  # metres of depth per metre of the plane
ISOBATH = 3.0
SMOOTH = 6000.0


def plane(lon, lat):
    return ((np.asarray(lon) - LON0) * KM_PER_DEG * 1000.0 * COS0,
            (np.asarray(lat) - LAT0) * KM_PER_DEG * 1000.0)


def degrees(x, y):
    return (LON0 + np.asarray(x) / (KM_PER_DEG * 1000.0 * COS0),
            LAT0 + np.asarray(y) / (KM_PER_DEG * 1000.0))


SHORE = [tuple(float(v) for v in plane(lon, lat)) for lon, lat in SHORE_DEG]


def depth_at(lon, lat):
    x, y = plane(lon, lat)
    return polygon_depths(x, y, SHORE, slope=SLOPE, max_depth=8.0, smooth=SMOOTH)


@pytest.fixture(scope="module")
def survey(tmp_path_factory):
    lon = np.linspace(3.6, 6.4, 320)
    lat = np.linspace(59.5, 60.5, 240)
    glon, glat = np.meshgrid(lon, lat)
    ds = xr.Dataset({"depth": (("lat", "lon"), depth_at(glon, glat))},
                    coords={"lat": lat, "lon": lon})
    ds.lat.attrs.update(units="degrees_north", standard_name="latitude")
    ds.lon.attrs.update(units="degrees_east", standard_name="longitude")
    ds.depth.attrs.update(units="m", positive="down")
    path = tmp_path_factory.mktemp("geo") / "basin.nc"
    ds.to_netcdf(path, engine="netcdf4")
    return Bathymetry.load(str(path))


def _geodesic_area(lon, lat) -> float:
    area, _ = GEOD.polygon_area_perimeter(lon, lat)
    return abs(area)


def test_the_area_within_an_isobath_is_its_geodesic_area(survey):
    """The water at least 3 m deep, as discovery measures it in metres, against the
    ellipsoidal area of the analytic isobath (its curve in degrees, from the definition)."""
    water = shapely.Polygon(SHORE).buffer(-SMOOTH).buffer(SMOOTH)
    inner = water.buffer(-ISOBATH / SLOPE, quad_segs=64)  # depth >= 3 m: 18 km from shore
    lon, lat = degrees(*np.asarray(inner.exterior.coords).T)
    truth = _geodesic_area(lon, lat)
    measured = navigable_area(Grid(survey), ISOBATH).area
    assert truth > 5e9  # thousands of square kilometres
    assert measured == pytest.approx(truth, rel=3e-3)
    # degrees taken for squares of 111.2 km (no cosine) would be twice too big
    naive = shapely.Polygon(np.column_stack([lon * 111_200.0, lat * 111_200.0])).area
    assert abs(naive / truth - 1) > 0.5


def test_a_cycle_on_it_is_in_true_metres(survey):
    """Discover a cycle: its bounces, mapped back to degrees, lie on the analytic isobath;
    its sides are the geodesic distances between them; its footprint's area is geodesic."""
    from cli.survey import discover

    found = discover(survey, isobaths=[ISOBATH], heading_lists=[(45.0, 180.0, 315.0, 180.0)],
                     max_cycles=1)
    assert found["cycles"], found["rejected"]
    c = found["cycles"][0]
    to_geo = Transformer.from_crs(local_crs(survey.origin), "EPSG:4326", always_xy=True)
    lon, lat = to_geo.transform(*np.asarray(c.bounces).T)
    # on the isobath: within what a bounce's position error of one cell (~450 m) makes
    assert np.abs(depth_at(lon, lat) - ISOBATH) .max() < 450.0 * SLOPE * 1.5
    _, _, dist = GEOD.inv(lon, lat, np.roll(lon, -1), np.roll(lat, -1))
    np.testing.assert_allclose(c.sides, dist, rtol=2e-4)
    assert c.perimeter > 150e3
    fp = footprint(c, found["swath"])
    ring = np.asarray(fp.exterior.coords)
    flon, flat = to_geo.transform(*ring.T)
    holes = sum(_geodesic_area(*to_geo.transform(*np.asarray(h.coords).T))
                for h in fp.interiors)
    assert fp.area == pytest.approx(_geodesic_area(flon, flat) - holes, rel=1e-3)
    cov = found["coverage"]
    assert cov["covered"] == pytest.approx(fp.intersection(found["area"]).area, rel=1e-6)
