"""Discovery on a real survey: the Salish Sea and the Strait of Juan de Fuca (48-50 N,
122-126 W), a 2 arc-minute grid of topography and bathymetry (91 x 120 nodes, -1437 to
+2205 m) that ships with matplotlib (``sample_data/topobathy.npz``, matplotlib's licence),
kept here as ``tests/fixtures/salish_topobathy.nc`` (CF NetCDF, elevation positive up, in
latitude and longitude; tests/fixtures/README.md says how it was made).

The strait's floor lies at 200 to 250 m: a cycle on the 200 m isobath is found, flown,
written to a mission that checks, plans and validates; the same grid as a GeoTIFF gives the
same cycle.
"""

from __future__ import annotations

import netCDF4  # noqa: F401  - before anything that could bring codac in (codac first crashes)

import contextlib
import io
import json
import os

import numpy as np
import pytest

from bathymetry import Bathymetry

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURE = os.path.join(HERE, "fixtures", "salish_topobathy.nc")
LISTS = ["0,225,90,225", "45,180,315,180"]


def _gozone(*argv):
    from cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def discovered(tmp_path_factory):
    mission = tmp_path_factory.mktemp("salish") / "salish.yaml"
    code, out, err = _gozone("discover", FIXTURE, "--isobath", "200", "--min-depth", "20",
                             "--headings", *LISTS, "-o", mission, "--json")
    assert code == 0, (out, err)
    return mission, json.loads(out)


def test_the_fixture_is_the_real_grid():
    b = Bathymetry.load(FIXTURE)
    assert b.origin == pytest.approx((49.0, -124.0), abs=0.05)
    depths = b.depths[np.isfinite(b.depths)]
    assert 1000 < depths.max() <= 1437.0  # the deepest node, resampled onto local metres
    assert 0.4 < (depths <= 0).mean() < 0.7  # Vancouver Island and the mainland


def test_a_cycle_in_the_strait_is_found_flown_and_written(discovered):
    mission, doc = discovered
    assert doc["status"] == "ok" and doc["cycles"]
    for c in doc["cycles"]:
        assert c["isobath"] == 200.0 and 0 <= c["lap_factor"] < 1
        assert c["perimeter"] > 20_000  # kilometres of strait, not a lake's metres
    assert not [r for r in doc["rejected"] if r["reason"] == "flight"
                and any(r["headings"] == c["headings"] for c in doc["cycles"])]
    assert _gozone("check", mission)[0] == 0
    assert _gozone("query", mission, "survey all")[0] == 0
    # the net is sound; the proof in the world then says SAFE, or names each problem (with
    # the default safety.errors, a 78 km cycle's long legs may spread past a shore)
    code, out, _ = _gozone("validate", mission, "survey all", "--json")
    report = json.loads(out)
    assert report["deadlocks"] == 0 and report["goal_reachable"] and not report["hangs"]
    world = report["world"]
    assert world["status"] in ("safe", "unsafe")
    problems = [p for s in world["steps"] for p in s["problems"]]
    assert (code == 0) == (world["status"] == "safe" and not report["defects"])
    assert world["status"] == "safe" or all(p["kind"] in ("isobath_not_reached",
                                                         "shallow_reachable", "off_survey")
                                            and p["message"] for p in problems) and problems


def test_the_same_grid_as_a_geotiff_gives_the_same_cycles(discovered, tmp_path):
    rasterio = pytest.importorskip("rasterio")
    import xarray as xr
    from affine import Affine

    _, doc = discovered
    ds = xr.open_dataset(FIXTURE)
    lon, lat = ds.lon.values, ds.lat.values
    elevation = ds.elevation.values[::-1]  # rows north to south
    dlon, dlat = lon[1] - lon[0], lat[1] - lat[0]
    path = tmp_path / "salish.tif"
    transform = Affine(dlon, 0.0, lon[0] - dlon / 2, 0.0, -dlat, lat[-1] + dlat / 2)
    with rasterio.open(path, "w", driver="GTiff", width=len(lon), height=len(lat), count=1,
                       dtype="float32", crs="EPSG:4326", transform=transform) as dst:
        dst.write(elevation.astype(np.float32), 1)
    code, out, err = _gozone("discover", path, "--isobath", "200", "--min-depth", "20",
                             "--headings", *LISTS, "--json")
    assert code == 0, err
    other = json.loads(out)
    assert [(c["isobath"], c["headings"]) for c in other["cycles"]] == \
        [(c["isobath"], c["headings"]) for c in doc["cycles"]]
    for a, b in zip(doc["cycles"], other["cycles"]):
        # the two readers put the origin (the grid's centre) 3 m apart; the resampled
        # depths differ by a metre at most: the bounces by a few metres of a 2.4 km cell
        np.testing.assert_allclose(a["bounces"], b["bounces"], atol=50.0)
