"""Bathymetry grids from NetCDF (CF conventions, xarray) and GeoTIFF (rasterio) files.

Both readers return a :class:`Grid`: a regular grid in metres east and north of an origin,
depth positive down, NaN where the file has no data. :meth:`bathymetry.Bathymetry.load`
calls them by the file's extension or signature.

Coordinates
    A geographic grid (longitude, latitude) or a projected one with a known coordinate
    reference system (a CF ``grid_mapping``, a GeoTIFF's CRS) is *reprojected* onto a local
    azimuthal equidistant projection centred on the origin (pyproj, WGS 84): east and north are
    then true metres east and north of the origin, with true north up and no scale error at
    the origin, so that the mission's nautical headings and metres mean what they say (a UTM
    grid used as it is would be rotated by the meridian convergence, up to a few degrees, and
    scaled by up to 0.1 %). The origin is the mission's ``origin`` (lat, lon) when given, else
    the grid's centre; either way it is kept as ``Grid.origin``. A projected grid *without* a
    CRS (NetCDF ``x``/``y`` in metres and no ``grid_mapping``, a GeoTIFF without a CRS) is
    taken as local metres already (east = x, north = y) and is not moved.
    Reprojected grids are resampled bilinearly onto a regular grid at ``resolution`` metres (by
    default the source's own spacing at its centre, rounded down to two significant digits);
    so are local grids whose axes are not evenly spaced.

Values
    NetCDF: the depth variable is told by its ``positive`` attribute (``down``: depth,
    ``up``: elevation), else its ``standard_name`` (``...depth...``: depth;
    ``...height...``, ``...altitude...``, ``...elevation...``: elevation), else its name
    (``depth``, ``water_depth``, ``sounding``...: depth; anything else, such as
    ``elevation``, ``z``, ``Band1``: elevation, positive up, as GDAL and GMT write them).
    GeoTIFF: elevation, positive up, unless the band's description or tags say depth (a
    ``positive=down`` tag, or the word "depth" or "sounding"). Missing data (``_FillValue``,
    ``missing_value``, ``nodata``, NaN) is NaN: unknown, neither water nor land. A cell
    the resampling takes from a missing source cell is missing too.

Import order: netCDF4 (HDF5) crashes the process when codac was imported before it, so this
module imports netCDF4, xarray, rasterio and pyproj only inside the readers, and refuses to
read a NetCDF-4 file in a process that has already imported codac without netCDF4.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import warnings
from dataclasses import dataclass
from typing import Callable, Optional, Union

import numpy as np

__all__ = ["Grid", "read_netcdf", "read_geotiff", "local_crs"]

_MAX_SOURCE_CELLS = 100_000_000
_CHUNK = 1 << 20  # target nodes resampled at a time (bounded memory)

_DEPTH_NAMES = {"depth", "depths", "water_depth", "waterdepth", "sea_floor_depth",
                "seafloor_depth", "bottom_depth", "sounding", "soundings", "deptho"}
_ELEVATION_NAMES = {"elevation", "elev", "height", "altitude", "topo", "topography", "z",
                    "band1", "dem", "bathymetry", "bathy", "h"}
_LON_NAMES = {"lon", "longitude", "long", "nav_lon", "lons"}
_LAT_NAMES = {"lat", "latitude", "nav_lat", "lats"}
_X_NAMES = {"x", "easting", "east", "eastings", "projection_x_coordinate"}
_Y_NAMES = {"y", "northing", "north", "northings", "projection_y_coordinate"}
_LON_UNITS = {"degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese"}
_LAT_UNITS = {"degrees_north", "degree_north", "degree_n", "degrees_n", "degreen",
              "degreesn"}
_METRE_UNITS = {"m": 1.0, "metre": 1.0, "meter": 1.0, "metres": 1.0, "meters": 1.0,
                "km": 1000.0, "kilometre": 1000.0, "kilometer": 1000.0}


@dataclass
class Grid:
    """A regular grid read from a file: ``depths[j, i]`` at ``(x[i], y[j])`` (metres, NaN
    where unknown), the geographic ``origin`` (lat, lon) of x = y = 0 or None, the source's
    CRS as WKT or None."""

    x: np.ndarray
    y: np.ndarray
    depths: np.ndarray
    origin: Optional[tuple]
    crs: Optional[str]


def _error(message: str, path):
    from .errors import BathymetryError

    return BathymetryError(message, None if path is None else os.fspath(path))


def local_crs(origin: tuple):
    """The local projection of a mission: azimuthal equidistant on WGS 84 centred on
    ``origin`` (lat, lon), metres east (x) and north (y).

    >>> from pyproj import Transformer
    >>> t = Transformer.from_crs(local_crs((48.43, -4.62)), "EPSG:4326", always_xy=True)
    >>> [round(v, 6) for v in t.transform(0.0, 0.0)]
    [-4.62, 48.43]
    """
    from pyproj import CRS

    lat, lon = (float(v) for v in origin)
    return CRS.from_proj4(f"+proj=aeqd +lat_0={lat!r} +lon_0={lon!r} +x_0=0 +y_0=0 "
                          "+datum=WGS84 +units=m +no_defs +type=crs")


def _check_origin(origin, path):
    if origin is None:
        return None
    try:
        lat, lon = (float(v) for v in origin)
    except (TypeError, ValueError):
        raise _error(f"origin must be (lat, lon) in degrees, not {origin!r}", path) from None
    if not (math.isfinite(lat) and math.isfinite(lon) and -90.0 <= lat <= 90.0
            and -180.0 <= lon <= 360.0):
        raise _error(f"origin must be (lat, lon) in degrees, not {origin!r}", path)
    return lat, lon


def _round_down(value: float) -> float:
    """``value`` rounded down to two significant digits (a readable grid spacing)."""
    power = 10.0 ** (math.floor(math.log10(value)) - 1)
    return math.floor(value / power * (1 + 1e-9)) * power


# ---------------------------------------------------------------------------------------------
# Resampling onto the local grid

class _Source:
    """A grid in its own coordinates: ``values[r, c]``, and how to find the fractional
    (row, column) of a position given in the source's coordinates."""

    def __init__(self, values: np.ndarray, locate: Callable, corners: Callable,
                 spacing: tuple, centre: tuple, geographic_wrap: bool = False):
        self.values = values
        self.locate = locate      # (X, Y) -> (row, col) fractional, NaN outside
        self.corners = corners    # () -> (X, Y) arrays along the domain's boundary
        self.spacing = spacing    # (dX, dY) of one cell, at the centre, source units
        self.centre = centre      # (X, Y)
        self.wrap = geographic_wrap


def _axis_locator(axis: np.ndarray) -> Callable:
    """Fractional index along a monotonic 1-D axis (NaN beyond its ends)."""
    index = np.arange(len(axis), dtype=float)
    if axis[0] > axis[-1]:
        axis, index = axis[::-1], index[::-1]
    lo, hi = float(axis[0]), float(axis[-1])
    tol = 1e-9 * max(1.0, abs(hi - lo))

    def locate(q):
        q = np.asarray(q, dtype=float)
        with np.errstate(invalid="ignore"):
            inside = (q >= lo - tol) & (q <= hi + tol)
        return np.where(inside, np.interp(np.clip(q, lo, hi), axis, index), np.nan)

    return locate


def _bilinear(values: np.ndarray, row: np.ndarray, col: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of ``values`` at fractional (row, col); NaN outside or next to a
    missing cell."""
    nr, nc = values.shape
    ok = np.isfinite(row) & np.isfinite(col)
    r = np.where(ok, row, 0.0)
    c = np.where(ok, col, 0.0)
    ok &= (r >= -1e-9) & (r <= nr - 1 + 1e-9) & (c >= -1e-9) & (c <= nc - 1 + 1e-9)
    r = np.clip(r, 0.0, nr - 1)
    c = np.clip(c, 0.0, nc - 1)
    i = np.minimum(r.astype(np.intp), nr - 2)
    j = np.minimum(c.astype(np.intp), nc - 2)
    tr, tc = r - i, c - j
    v = values
    low = v[i, j] + (v[i, j + 1] - v[i, j]) * tc
    high = v[i + 1, j] + (v[i + 1, j + 1] - v[i + 1, j]) * tc
    return np.where(ok, low + (high - low) * tr, np.nan)


def _to_grid(source: _Source, crs, origin, resolution, path, exact_axes=None) -> Grid:
    """Resample a source grid onto a regular grid of local metres.

    ``crs`` None: the source's coordinates are local metres already. ``exact_axes``: the
    source's own regular node axes and values, ``(x, y, depths[j, i])`` in increasing order,
    used as they are when no resolution was asked for (no resampling at all).
    """
    from .axes import _axis, _check_grid_size, _resolution

    if crs is None:
        wkt = None
        to_source = None
        used_origin = None
        if resolution is None and exact_axes is not None:
            x, y, values = exact_axes
            _check_grid_size(x, y, path)
            if not np.isfinite(values).any():
                raise _error("no known depth on the grid (every cell is missing)", path)
            return Grid(np.asarray(x, dtype=float), np.asarray(y, dtype=float),
                        np.ascontiguousarray(values, dtype=float), None, None)
        if resolution is None:
            resolution = min(abs(source.spacing[0]), abs(source.spacing[1]))
        step = _resolution(resolution, path)
        bx, by = source.corners()
    else:
        from pyproj import CRS, Transformer
        from pyproj.exceptions import ProjError

        wkt = crs.to_wkt()
        if origin is None:
            to_geo = Transformer.from_crs(crs, CRS.from_epsg(4326), always_xy=True)
            lon, lat = to_geo.transform(*source.centre)
            if not (math.isfinite(lon) and math.isfinite(lat)):
                raise _error("cannot place the grid's centre on the globe", path)
            used_origin = (float(lat), float(lon))
        else:
            used_origin = origin
        local = local_crs(used_origin)
        try:
            to_local = Transformer.from_crs(crs, local, always_xy=True)
            to_source = Transformer.from_crs(local, crs, always_xy=True)
        except ProjError as e:
            raise _error(f"cannot reproject from the grid's CRS: {e}", path) from None
        cx, cy = source.centre
        dx, dy = source.spacing
        px, py = to_local.transform(np.array([cx, cx + dx, cx]), np.array([cy, cy, cy + dy]))
        if resolution is None:
            cell = min(math.hypot(px[1] - px[0], py[1] - py[0]),
                       math.hypot(px[2] - px[0], py[2] - py[0]))
            if not (math.isfinite(cell) and cell > 0):
                raise _error("cannot measure the grid's spacing in metres", path)
            resolution = _round_down(cell)
        step = _resolution(resolution, path)
        bx, by = to_local.transform(*source.corners())
        bx, by = np.asarray(bx, dtype=float), np.asarray(by, dtype=float)
    good = np.isfinite(bx) & np.isfinite(by)
    if not good.any():
        raise _error("the grid's extent cannot be projected to local metres", path)
    x = _axis(float(bx[good].min()), float(bx[good].max()), step, snap=True)
    y = _axis(float(by[good].min()), float(by[good].max()), step, snap=True)
    _check_grid_size(x, y, path)
    return _sample(source, x, y, to_source, path, used_origin, wkt)


def _sample(source: _Source, x, y, to_source, path, origin, wkt) -> Grid:
    from .axes import _check_grid_size

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    _check_grid_size(x, y, path)
    depths = np.empty((len(y), len(x)))
    flat = depths.reshape(-1)
    rows_per_chunk = max(1, _CHUNK // len(x))
    for j0 in range(0, len(y), rows_per_chunk):
        gx, gy = np.meshgrid(x, y[j0:j0 + rows_per_chunk])
        if to_source is None:
            sx, sy = gx.ravel(), gy.ravel()
        else:
            sx, sy = to_source.transform(gx.ravel(), gy.ravel())
            sx, sy = np.asarray(sx, dtype=float), np.asarray(sy, dtype=float)
            if source.wrap:
                sx = np.mod(sx, 360.0)
        r, c = source.locate(sx, sy)
        flat[j0 * len(x):j0 * len(x) + gx.size] = _bilinear(source.values, r, c)
    if not np.isfinite(depths).any():
        raise _error("no known depth on the grid (every cell is missing, or the grid is "
                     "nowhere near the origin)", path)
    return Grid(x, y, depths, origin, wkt)


def _grid_from_axes(values, cx, cy, crs, origin, resolution, path, geographic) -> Grid:
    """A source on 1-D axes (``values[row, col]``, rows along ``cy``)."""
    if len(cx) < 2 or len(cy) < 2:
        raise _error(f"the grid needs at least 2 x 2 cells, not {len(cy)} x {len(cx)}", path)
    for name, axis in (("x", cx), ("y", cy)):
        if not np.isfinite(axis).all():
            raise _error(f"the {name} coordinates hold missing or infinite values", path)
        d = np.diff(axis)
        if not ((d > 0).all() or (d < 0).all()):
            raise _error(f"the {name} coordinates are not monotonic", path)
    wrap = bool(geographic and float(np.max(cx)) > 180.0)
    lx, ly = _axis_locator(cx), _axis_locator(cy)

    def corners():
        n = 64
        ex = np.concatenate([np.linspace(cx[0], cx[-1], n), np.full(n, cx[-1]),
                             np.linspace(cx[-1], cx[0], n), np.full(n, cx[0])])
        ey = np.concatenate([np.full(n, cy[0]), np.linspace(cy[0], cy[-1], n),
                             np.full(n, cy[-1]), np.linspace(cy[-1], cy[0], n)])
        if wrap:
            ex = np.where(ex > 180.0, ex - 360.0, ex)
        return ex, ey

    mid_x, mid_y = len(cx) // 2, len(cy) // 2
    spacing = (float(abs(cx[min(mid_x + 1, len(cx) - 1)] - cx[mid_x - 1])) / 2.0
               if len(cx) > 2 else float(abs(cx[1] - cx[0])),
               float(abs(cy[min(mid_y + 1, len(cy) - 1)] - cy[mid_y - 1])) / 2.0
               if len(cy) > 2 else float(abs(cy[1] - cy[0])))
    if crs is None:  # local metres on uneven axes: resampled at their finest spacing
        spacing = (float(np.abs(np.diff(cx)).min()), float(np.abs(np.diff(cy)).min()))
    centre_x = 0.5 * (float(cx.min()) + float(cx.max()))
    if wrap and centre_x > 180.0:
        centre_x -= 360.0
    source = _Source(values, lambda sx, sy: (ly(sy), lx(sx)), corners, spacing,
                     (centre_x, 0.5 * (float(cy.min()) + float(cy.max()))), wrap)
    exact = None
    if crs is None:
        xs, ys = np.sort(cx), np.sort(cy)
        regular = all(np.ptp(np.diff(a)) <= 1e-9 * max(1.0, float(abs(a).max()))
                      for a in (xs, ys))
        if regular:
            ordered = values[::-1] if cy[0] > cy[-1] else values
            exact = (xs, ys, ordered[:, ::-1] if cx[0] > cx[-1] else ordered)
    return _to_grid(source, crs, origin, resolution, path, exact)


# ---------------------------------------------------------------------------------------------
# NetCDF

def _attr(var, name) -> str:
    value = var.attrs.get(name, "")
    return value.strip().lower() if isinstance(value, str) else ""


def _axis_kind(name: str, var) -> Optional[str]:
    """'lon', 'lat', 'x', 'y' or None for a coordinate variable."""
    standard = _attr(var, "standard_name")
    units = _attr(var, "units").replace(" ", "_")
    low = name.lower()
    if standard in ("longitude", "grid_longitude") or units in _LON_UNITS or low in _LON_NAMES:
        return "lon"
    if standard in ("latitude", "grid_latitude") or units in _LAT_UNITS or low in _LAT_NAMES:
        return "lat"
    if standard == "projection_x_coordinate" or low in _X_NAMES or _attr(var, "axis") == "x":
        return "x"
    if standard == "projection_y_coordinate" or low in _Y_NAMES or _attr(var, "axis") == "y":
        return "y"
    return None


def _sign(name: str, var) -> Optional[float]:
    """+1 for a depth (positive down), -1 for an elevation (positive up), None if the
    variable says neither by its attributes or name."""
    positive = _attr(var, "positive")
    if positive == "down":
        return 1.0
    if positive == "up":
        return -1.0
    standard = _attr(var, "standard_name")
    if "depth" in standard:
        return 1.0
    if any(word in standard for word in ("height", "altitude", "elevation")):
        return -1.0
    low = name.lower()
    if low in _DEPTH_NAMES:
        return 1.0
    if low in _ELEVATION_NAMES:
        return -1.0
    return None


def _mark_score(name: str, var) -> int:
    """How clearly a variable says it is the bathymetry: 4 for a ``positive`` attribute, 2
    for a depth or height ``standard_name``, 1 for a depth or elevation name (summed)."""
    score = 4 if _attr(var, "positive") in ("up", "down") else 0
    standard = _attr(var, "standard_name")
    if any(word in standard for word in ("depth", "height", "altitude", "elevation")):
        score += 2
    if name.lower() in _DEPTH_NAMES or name.lower() in _ELEVATION_NAMES:
        score += 1
    return score


def _netcdf_crs(ds, var, path):
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    mapping = var.attrs.get("grid_mapping")
    if not isinstance(mapping, str) or not mapping.strip():
        return None
    name = mapping.strip().split(":")[0].split()[0]
    if name not in ds.variables:
        raise _error(f"grid_mapping names {name!r}, which the file does not hold", path)
    attrs = dict(ds.variables[name].attrs)
    try:
        for key in ("crs_wkt", "spatial_ref"):
            if isinstance(attrs.get(key), str) and attrs[key].strip():
                return CRS.from_wkt(attrs[key])
        if "epsg_code" in attrs:
            return CRS.from_user_input(str(attrs["epsg_code"]))
        return CRS.from_cf(attrs)
    except (CRSError, ValueError, TypeError, KeyError) as e:
        raise _error(f"grid_mapping {name!r} is not a coordinate reference system pyproj "
                     f"can read: {str(e).splitlines()[0] if str(e) else type(e).__name__}",
                     path) from None


def _open_dataset(path):
    import xarray as xr

    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise _error(f"cannot read the file: {e.strerror or e}", path) from None
    if head.startswith(b"CDF"):
        engine = "scipy"            # NetCDF 3 (classic, 64-bit offset)
    elif head.startswith(b"\x89HDF"):
        if "codac" in sys.modules and "netCDF4" not in sys.modules:
            raise _error("cannot read a NetCDF-4 file after codac was imported (importing "
                         "netCDF4 then crashes); import netCDF4 first", path)
        import netCDF4  # noqa: F401  - HDF5 before anything else that links it
        engine = "netcdf4"
    else:
        raise _error("not a NetCDF file (no NetCDF-3 or HDF5 signature)", path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return xr.open_dataset(path, engine=engine, decode_times=False,
                                   mask_and_scale=True)
    except Exception as e:  # the engines raise anything from OSError to KeyError
        text = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise _error(f"cannot read the NetCDF file: {text}", path) from None


def read_netcdf(path: Union[str, os.PathLike], *, origin: Optional[tuple] = None,
                resolution: Optional[float] = None) -> Grid:
    """Read a NetCDF bathymetry grid (CF conventions).

    Parameters
    ----------
    path : str or path-like
        NetCDF-3 (read with xarray's scipy engine) or NetCDF-4 (netCDF4 engine).
    origin : (lat, lon), optional
        The local origin for geographic and projected grids; the grid's centre by default.
    resolution : float, optional
        Node spacing of the result, metres; the source's by default.

    Returns
    -------
    Grid

    Raises
    ------
    BathymetryError
        Not NetCDF; no 2-D variable on two coordinate axes; several candidates and none
        marked; coordinates not monotonic; an unreadable grid_mapping; no known depth.
    """
    from pyproj import CRS

    origin = _check_origin(origin, path)
    ds = _open_dataset(path)
    with ds:
        candidates = []
        for name, var in ds.data_vars.items():
            dims = [d for d in var.dims if ds.sizes[d] > 1]
            if len(dims) != 2 or var.dtype.kind not in "fiu":
                continue
            kinds = {d: _axis_kind(d, ds[d]) if d in ds.coords or d in ds.variables else None
                     for d in dims}
            if None in kinds.values():
                continue
            candidates.append((name, var, dims, kinds))
        if not candidates:
            raise _error("no depth or elevation variable: expected a 2-D variable on lat/lon "
                         "or x/y coordinate axes", path)
        if len(candidates) > 1:
            # the best marked: a 'positive' attribute, then a known standard_name, then a
            # known name (EMODnet, say, holds 'elevation' beside 'stdev', 'min', 'max'...)
            scores = [_mark_score(c[0], c[1]) for c in candidates]
            best = max(scores)
            if best == 0 or scores.count(best) > 1:
                names = ", ".join(repr(c[0]) for c, v in zip(candidates, scores) if v == best)
                raise _error(f"several grids ({names}): mark the bathymetry with a "
                             "'positive' attribute, or keep one", path)
            candidates = [candidates[scores.index(best)]]
        name, var, dims, kinds = candidates[0]
        east = [d for d in dims if kinds[d] in ("lon", "x")]
        north = [d for d in dims if kinds[d] in ("lat", "y")]
        if len(east) != 1 or len(north) != 1:
            raise _error(f"variable {name!r}: its axes {tuple(dims)} are not one east-west and "
                         "one north-south coordinate", path)
        ex, ny_ = east[0], north[0]
        geographic = kinds[ex] == "lon"
        if geographic != (kinds[ny_] == "lat"):
            raise _error(f"variable {name!r}: one geographic and one projected axis "
                         f"({ex!r}, {ny_!r})", path)
        size = ds.sizes[ex] * ds.sizes[ny_]
        if size > _MAX_SOURCE_CELLS:
            raise _error(f"a grid of {size} cells is too large; crop it first", path)
        sign = _sign(name, var)
        sign = -1.0 if sign is None else sign  # unmarked: an elevation, as GDAL and GMT write
        extra = [d for d in var.dims if d not in (ex, ny_)]
        data = var.isel({d: 0 for d in extra}).transpose(ny_, ex)
        values = sign * np.asarray(data.values, dtype=float)
        cx = np.asarray(ds[ex].values, dtype=float)
        cy = np.asarray(ds[ny_].values, dtype=float)
        if not geographic:
            for axis_name in (ex, ny_):
                units = _attr(ds[axis_name], "units")
                if units and units not in _METRE_UNITS:
                    raise _error(f"coordinate {axis_name!r} is in {units!r}; expected metres "
                                 "or kilometres (or lat/lon in degrees)", path)
            cx = cx * _METRE_UNITS.get(_attr(ds[ex], "units"), 1.0)
            cy = cy * _METRE_UNITS.get(_attr(ds[ny_], "units"), 1.0)
        crs = _netcdf_crs(ds, var, path)
        if crs is None and geographic:
            crs = CRS.from_epsg(4326)
    values[np.isinf(values)] = np.nan
    return _grid_from_axes(values, cx, cy, crs, origin, resolution, path, geographic)


# ---------------------------------------------------------------------------------------------
# GeoTIFF

def _band_says_depth(description: Optional[str], tags: dict) -> bool:
    """Whether a band's description or tags say its values are depths (positive down)."""
    for key, value in tags.items():
        if str(key).strip().lower() == "positive":
            return str(value).strip().lower() == "down"
    words = " ".join([description or ""] + [f"{k} {v}" for k, v in tags.items()]).lower()
    return "depth" in words or "sounding" in words


def read_geotiff(path: Union[str, os.PathLike], *, origin: Optional[tuple] = None,
                 resolution: Optional[float] = None) -> Grid:
    """Read a GeoTIFF bathymetry (band 1) with rasterio; any raster GDAL reads (an ESRI
    ASCII grid, say) is read the same way.

    Parameters
    ----------
    path : str or path-like
    origin : (lat, lon), optional
        The local origin for georeferenced rasters; the raster's centre by default.
    resolution : float, optional
        Node spacing of the result, metres; the raster's by default.

    Returns
    -------
    Grid
        Values are elevations (positive up) unless the band's description or tags say depth;
        ``nodata`` and NaN are missing.

    Raises
    ------
    BathymetryError
        Not a raster GDAL can read; a raster smaller than 2 x 2; no known depth.
    """
    import rasterio
    from rasterio.errors import RasterioError
    from pyproj import CRS

    # GDAL's warnings reach Python's logging; without a handler they would print on stderr
    logging.getLogger("rasterio").addHandler(logging.NullHandler())
    origin = _check_origin(origin, path)
    try:
        with open(path, "rb"):
            pass
    except OSError as e:
        raise _error(f"cannot read the file: {e.strerror or e}", path) from None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with rasterio.open(path) as src:
                if src.width * src.height > _MAX_SOURCE_CELLS:
                    raise _error(f"a raster of {src.width} x {src.height} cells is too large; "
                                 "crop it first", path)
                band = src.read(1, masked=True)
                values = np.ma.filled(band.astype(float), np.nan)
                transform = src.transform
                crs = None if src.crs is None else CRS.from_user_input(src.crs.to_wkt())
                depth = _band_says_depth(src.descriptions[0] if src.descriptions else None,
                                         {**src.tags(), **src.tags(1)})
    except RasterioError as e:
        text = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise _error(f"not a GeoTIFF (or raster) rasterio can read: {text}", path) from None
    values[np.isinf(values)] = np.nan
    if not depth:
        values = -values
    nr, nc = values.shape
    if nr < 2 or nc < 2:
        raise _error(f"the raster needs at least 2 x 2 cells, not {nr} x {nc}", path)
    inverse = ~transform
    ia, ib, ic, id_, ie, if_ = inverse.a, inverse.b, inverse.c, inverse.d, inverse.e, inverse.f

    def locate(sx, sy):
        col = ia * sx + ib * sy + ic - 0.5   # pixel centres sit at +0.5
        row = id_ * sx + ie * sy + if_ - 0.5
        return row, col

    def corners():
        n = 64
        c = np.concatenate([np.linspace(0, nc - 1, n), np.full(n, nc - 1.0),
                            np.linspace(nc - 1, 0, n), np.zeros(n)]) + 0.5
        r = np.concatenate([np.zeros(n), np.linspace(0, nr - 1, n), np.full(n, nr - 1.0),
                            np.linspace(nr - 1, 0, n)]) + 0.5
        return transform.a * c + transform.b * r + transform.c, \
            transform.d * c + transform.e * r + transform.f

    t = transform
    centre = (t.a * nc / 2 + t.b * nr / 2 + t.c, t.d * nc / 2 + t.e * nr / 2 + t.f)
    spacing = (math.hypot(t.a, t.d), math.hypot(t.b, t.e))
    source = _Source(values, locate, corners, spacing, centre)
    exact = None
    if crs is None and t.b == 0.0 and t.d == 0.0:  # local metres, north-up or south-up
        cols = t.c + t.a * (np.arange(nc) + 0.5)
        rows = t.f + t.e * (np.arange(nr) + 0.5)
        ordered = values[::-1] if t.e < 0 else values
        exact = (np.sort(cols), np.sort(rows), ordered[:, ::-1] if t.a < 0 else ordered)
    return _to_grid(source, crs, origin, resolution, path, exact)
