"""A bathymetry: the water depth of an area, from survey points or a grid, on a regular grid.

Point files hold one survey point per line, ``east north depth``: metres east and north of the
mission origin, and the water depth in metres, positive down (zero or negative on land and
drying ground, which real surveys hold). Fields are separated by spaces, tabs, commas or
semicolons (runs of blanks count as one separator); ``#`` starts a comment, whole-line or
trailing; blank lines are ignored, and so is a first line of column names (``x y z``,
``east,north,depth``), as spreadsheet and GIS exports write it::

    # Ty Colo, survey of 2024-06-11
    0.0   0.0   1.02
    4.5,  0.1,  1.05      # a trailing comment
    9.0;  0.0;  1.08
    -3.0  0.0  -0.40      # on the shore: 0.4 m above the water

:func:`read_points` reads such a file and reports every problem as a :class:`BathymetryError`
naming the file and the line. :class:`Bathymetry` grids the points (linear interpolation of
their triangulation by default, or ordinary kriging with pykrige, inside their convex hull) or
reads a NetCDF or GeoTIFF grid (:mod:`bathymetry.formats`), and answers the depth
anywhere: :meth:`Bathymetry.depth` for one position, fast enough for a simulator that asks at
every time step, :meth:`Bathymetry.depth_many` for arrays.

Three kinds of place, never confused:

* water: a finite depth > 0;
* land (and drying ground): a finite depth <= 0, kept as data (:meth:`Bathymetry.is_land`,
  :attr:`Bathymetry.land`);
* unknown: NaN. Off the grid, outside a point survey's convex hull, in a grid's missing cells
  (NaN, ``_FillValue``, ``nodata``) and in any grid cell with a missing corner. The grid's
  edge is not an isobath: beyond it nothing is known, so nothing is crossed.

:meth:`Bathymetry.contours` gives the isobaths as polylines, :meth:`Bathymetry.first_crossing`
where a vehicle holding a heading first crosses one, :meth:`Bathymetry.classify` the grid
binarised at an isobath, and :meth:`Bathymetry.draw` shows the area on a matplotlib Axes.

Examples
--------
>>> bathy = Bathymetry.from_function(lambda e, n: 1.0 + 0.01 * e, (0, 0, 100, 50), 1.0)
>>> bathy
Bathymetry(101 x 51 grid at 1 m, east 0..100, north 0..50, depth 1..2 m)
>>> round(bathy.depth(25.0, 10.0), 6)
1.25
>>> bathy.depth(-5.0, 10.0)                  # off the grid: unknown, not the edge's depth
nan
>>> [(round(float(p[0, 0]), 6), round(float(p[-1, 0]), 6)) for p in bathy.contours([1.5])[1.5]]
[(50.0, 50.0)]
>>> bathy.first_crossing(0.0, 20.0, heading=90, depth=1.5, going="deeper")
(50.0, 20.0)
"""

from __future__ import annotations

import math
import os
from typing import Callable, Iterable, Optional, Sequence, Union

import numpy as np

try:  # the contour generator behind matplotlib; a marching squares of our own otherwise
    import contourpy as _contourpy
except ImportError:  # pragma: no cover - depends on the environment
    _contourpy = None

from .axes import _axis, _check_grid_size, _nice_step, _resolution
from .errors import BathymetryError
from .points import _validated_points, read_points

__all__ = ["Bathymetry", "BathymetryError", "read_points", "file_kind", "bilinear", "UNKNOWN",
           "LAND", "SHALLOW", "DEEP", "KRIGING_METHODS"]

# Codes of Bathymetry.classify(isobath): one int8 per grid node.
UNKNOWN = -1   #: no data: off the survey, a missing cell
LAND = 0       #: depth <= 0: land or drying ground
SHALLOW = 1    #: water shallower than the isobath: 0 < depth < isobath
DEEP = 2       #: water at least as deep as the isobath: depth >= isobath

KRIGING_METHODS = ("ordinary",)

_MAX_GRID_SIDE = 2000  # nodes on the longer side, for the default resolution
_EDGE = 1e-9  # grid cells: how far past the last node a position still reads the edge's depth



_NETCDF_EXTENSIONS = (".nc", ".nc4", ".cdf", ".netcdf")
# GeoTIFF, and the ESRI ASCII grids many elevation models come in (read by GDAL likewise)
_GEOTIFF_EXTENSIONS = (".tif", ".tiff", ".gtiff", ".asc")
_NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF\r\n\x1a\n")
_TIFF_MAGIC = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")


def file_kind(path: Union[str, os.PathLike]) -> str:
    """What a bathymetry file holds: ``"netcdf"``, ``"geotiff"`` or ``"points"``.

    By the extension first, else by the first bytes; an unreadable file is ``"points"`` (the
    point reader then says why it cannot be read).

    >>> file_kind("survey.xyz"), file_kind("gebco.NC"), file_kind("dem.tif")
    ('points', 'netcdf', 'geotiff')
    """
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext in _NETCDF_EXTENSIONS:
        return "netcdf"
    if ext in _GEOTIFF_EXTENSIONS:
        return "geotiff"
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError:
        return "points"
    if head.startswith(_NETCDF_MAGIC):
        return "netcdf"
    if head.startswith(_TIFF_MAGIC) or head.lower().startswith(b"ncols"):
        return "geotiff"
    return "points"


def bilinear(z: np.ndarray, i, j, tx, ty):
    """Bilinear interpolation in the cells of the node grid ``z`` (rows north, columns
    east): at fractions ``tx`` (east) and ``ty`` (north) of the cells whose south-west nodes
    are ``z[j, i]`` (arrays or numbers; a NaN node makes the result NaN).

    >>> float(bilinear(np.array([[0.0, 1.0], [2.0, 3.0]]), 0, 0, 0.5, 0.25))
    1.0
    """
    south = z[j, i] + (z[j, i + 1] - z[j, i]) * tx
    north = z[j + 1, i] + (z[j + 1, i + 1] - z[j + 1, i]) * tx
    return south + (north - south) * ty


# ---------------------------------------------------------------------------------------------
# The bathymetry


class Bathymetry:
    """Water depth on a regular grid, with bilinear interpolation between the nodes.

    Build one with :meth:`load` (a point file, a NetCDF or a GeoTIFF grid),
    :meth:`from_points` (an ``(N, 3)`` array) or :meth:`from_function` (a synthetic area);
    the constructor takes a grid directly.

    Parameters
    ----------
    x : array_like, shape (nx,)
        East coordinates of the grid columns, metres, evenly spaced, increasing.
    y : array_like, shape (ny,)
        North coordinates of the grid rows, metres, evenly spaced, increasing.
    depths : array_like, shape (ny, nx)
        Water depth at each node, metres, positive down: ``depths[j, i]`` is at
        ``(x[i], y[j])``. Zero or negative is land (kept as it is); NaN is unknown.
    points : array_like, shape (N, 3), optional
        The survey points the grid was made from, kept for plots.
    source : str, optional
        Where the data came from (a file name), for messages.
    origin : (lat, lon), optional
        The geographic position of east = north = 0, when the data were geographic or
        projected (set by the grid readers); None for local metres.
    crs : str, optional
        The source's coordinate reference system (WKT), when it had one.

    Attributes
    ----------
    x, y : numpy.ndarray
        The grid axes (read-only).
    depths : numpy.ndarray
        The depth grid, shape ``(len(y), len(x))`` (read-only), NaN where unknown.
    land, known : numpy.ndarray of bool
        Per node: land (depth <= 0) and known (not NaN). Water is ``known & ~land``.
    bounds : tuple of float
        ``(east_min, north_min, east_max, north_max)`` of the grid.
    resolution : tuple of float
        ``(dx, dy)``, the node spacing east and north.
    points : numpy.ndarray or None
        The survey points, when there were any.
    source, origin, crs
        As given.

    Raises
    ------
    BathymetryError
        Axes not evenly spaced and increasing, fewer than 2 nodes a side, a grid of the wrong
        shape, an infinite depth, no known depth at all.

    Examples
    --------
    >>> b = Bathymetry([0, 10, 20], [0, 10], [[-1.0, 2.0, np.nan], [-1.0, 2.0, 4.0]])
    >>> b.depth(5.0, 5.0), b.is_land(0.0, 0.0), b.is_land(5.0, 5.0)
    (0.5, True, False)
    >>> b.depth(15.0, 5.0), b.depth(25.0, 5.0)    # a cell with a missing corner; off the grid
    (nan, nan)
    >>> b.classify(3.0).tolist()
    [[0, 1, -1], [0, 1, 2]]
    """

    def __init__(self, x, y, depths, points=None, source: Optional[str] = None, *,
                 origin: Optional[tuple] = None, crs: Optional[str] = None):
        x = np.array(x, dtype=float)
        y = np.array(y, dtype=float)
        depths = np.array(depths, dtype=float)
        for name, axis in (("x", x), ("y", y)):
            if axis.ndim != 1 or len(axis) < 2:
                raise BathymetryError(f"grid axis {name} needs at least 2 nodes", source)
            step = np.diff(axis)
            if not np.isfinite(axis).all() or (step <= 0).any() or \
                    np.ptp(step) > 1e-9 * max(1.0, abs(axis).max()):
                raise BathymetryError(f"grid axis {name} must be evenly spaced and increasing",
                                      source)
        if depths.shape != (len(y), len(x)):
            raise BathymetryError(f"depth grid has shape {depths.shape}, expected "
                                  f"{(len(y), len(x))} (rows north, columns east)", source)
        if np.isinf(depths).any():
            raise BathymetryError("depth grid holds infinite values (missing cells are NaN)",
                                  source)
        known = ~np.isnan(depths)
        if not known.any():
            raise BathymetryError("no known depth: every grid cell is missing", source)
        land = known & (np.where(known, depths, 1.0) <= 0.0)
        for array in (x, y, depths, known, land):
            array.flags.writeable = False  # the scalar look-up below keeps its own copy
        self.x, self.y, self.depths = x, y, depths
        self.known, self.land = known, land
        self.points = None if points is None else np.array(points, dtype=float)
        self.source = source
        self.origin = None if origin is None else (float(origin[0]), float(origin[1]))
        self.crs = crs
        self.resolution = (float(x[-1] - x[0]) / (len(x) - 1),
                           float(y[-1] - y[0]) / (len(y) - 1))
        self.bounds = (float(x[0]), float(y[0]), float(x[-1]), float(y[-1]))
        # Scalar look-up state: plain Python floats and lists, so that depth() does no numpy
        # call (a simulator asks 10^5..10^6 times a run, a numpy call costs ~1 us each).
        self._x0, self._y0 = float(x[0]), float(y[0])
        self._kx, self._ky = 1.0 / self.resolution[0], 1.0 / self.resolution[1]
        self._imax, self._jmax = len(x) - 1, len(y) - 1
        self._iedge, self._jedge = self._imax + _EDGE, self._jmax + _EDGE
        self._rows = depths.tolist()

    # -- construction --------------------------------------------------------------------

    @classmethod
    def from_points(cls, points, resolution: Optional[float] = None, margin: float = 0.0,
                    *, source: Optional[str] = None, kriging: Optional[str] = None,
                    variogram_model: str = "linear",
                    neighbours: int = 24) -> "Bathymetry":
        """Grid scattered survey points.

        Nodes inside the points' convex hull get the linear interpolation of the points'
        Delaunay triangulation (the default; :func:`bathymetry.triangles.linear_on_grid`,
        the interpolant of :func:`scipy.interpolate.griddata` with ``method="linear"``
        computed triangle by triangle: 10^5 points on 3 x 10^6 nodes in a few seconds), or
        their ordinary kriging (``kriging="ordinary"``, pykrige, see
        :func:`bathymetry.kriging.krige`). Nodes outside the hull are unknown (NaN):
        a survey says nothing beyond its last soundings.

        Parameters
        ----------
        points : array_like, shape (N, 3)
            East, north, depth of each point (metres, depth positive down, <= 0 on land),
            N >= 3, not all on one line.
        resolution : float, optional
            Node spacing in metres, both ways. By default a round number (1, 2 or 5 times a
            power of ten) near a third of the mean point spacing, so that the grid follows
            the triangulation closely, within 50 to 2000 nodes on the longer side.
        margin : float
            How far (metres) the grid extends beyond the points' bounding box (unknown
            there: outside the hull).
        source : str, optional
            Where the points came from, for messages.
        kriging : {None, "ordinary"}
            None for the linear interpolation, "ordinary" for ordinary kriging.
        variogram_model : str
            Kriging only: pykrige's semi-variogram model ("linear", "power", "gaussian",
            "spherical", "exponential"), fitted to the points.
        neighbours : int
            Kriging only: how many nearest points each node is kriged from.

        Returns
        -------
        Bathymetry

        Raises
        ------
        BathymetryError
            Points of the wrong shape or not finite, fewer than 3 or all on one line; a
            resolution that is not a positive number; an unknown kriging method.

        Examples
        --------
        >>> pts = [(0, 0, 1.0), (10, 0, 2.0), (0, 10, 1.0), (10, 10, 2.0)]
        >>> b = Bathymetry.from_points(pts, resolution=1.0)
        >>> b.bounds, round(b.depth(5.0, 5.0), 6)
        ((0.0, 0.0, 10.0, 10.0), 1.5)
        >>> b = Bathymetry.from_points(pts, resolution=1.0, margin=2.0)
        >>> b.bounds, b.depth(-1.0, 5.0)               # beyond the survey: unknown
        ((-2.0, -2.0, 12.0, 12.0), nan)
        """
        from scipy.spatial import QhullError

        from .triangles import linear_on_grid

        if kriging is not None and kriging not in KRIGING_METHODS:
            raise BathymetryError(f"unknown kriging {kriging!r}: expected one of "
                                  f"{', '.join(KRIGING_METHODS)}", source)
        pts = _validated_points(points, source)
        xy, z = pts[:, :2], pts[:, 2]
        margin = float(margin)
        if not (math.isfinite(margin) and margin >= 0.0):
            raise BathymetryError(f"margin must be a number of metres >= 0, not {margin!r}",
                                  source)
        lo, hi = xy.min(axis=0) - margin, xy.max(axis=0) + margin
        extent = float(max(hi - lo))
        if resolution is None:
            width, height = (xy.max(axis=0) - xy.min(axis=0)) + 1e-12
            spacing = math.sqrt(width * height / len(pts))
            resolution = _nice_step(min(max(spacing / 3.0, extent / _MAX_GRID_SIDE),
                                        extent / 50.0))
        else:
            resolution = _resolution(resolution, source)
        x = _axis(float(lo[0]), float(hi[0]), resolution, snap=True)
        y = _axis(float(lo[1]), float(hi[1]), resolution, snap=True)
        _check_grid_size(x, y, source)
        try:
            # linear inside the hull, NaN outside it: the hull is what the survey knows
            grid = linear_on_grid(xy, z, x, y).ravel()
        except QhullError as e:  # nearly collinear points that passed the check above
            raise BathymetryError(f"the points cannot be triangulated: "
                                  f"{str(e).splitlines()[0]}", source) from None
        if kriging == "ordinary":
            from .kriging import krige

            gx, gy = np.meshgrid(x, y)
            nodes = np.column_stack([gx.ravel(), gy.ravel()])
            inside = ~np.isnan(grid)
            grid[inside] = krige(pts, nodes[inside], variogram_model=variogram_model,
                                 neighbours=neighbours, source=source)
        return cls(x, y, grid.reshape(len(y), len(x)), points=pts, source=source)

    @classmethod
    def load(cls, path: Union[str, os.PathLike], resolution: Optional[float] = None,
             margin: float = 0.0, *, origin: Optional[tuple] = None,
             kriging: Optional[str] = None) -> "Bathymetry":
        """Read a bathymetry file: a point file, a NetCDF grid or a GeoTIFF.

        The format is told by the extension (``.nc``, ``.nc4``, ``.cdf``, ``.netcdf``:
        NetCDF; ``.tif``, ``.tiff``: GeoTIFF; ``.asc``: an ESRI ASCII grid, read as a
        GeoTIFF is), else by the file's first bytes (NetCDF 3 and HDF5 / NetCDF 4
        signatures, TIFF byte orders, ``ncols``); anything else is a point file.

        Parameters
        ----------
        path : str or path-like
        resolution : float, optional
            Node spacing of the grid, metres. Point files: see :meth:`from_points`. Grids:
            by default the source's own spacing (in metres at the grid's centre).
        margin : float
            Point files only: see :meth:`from_points`.
        origin : (lat, lon), optional
            Grids in geographic or projected coordinates: the position (degrees, WGS 84)
            that becomes east = north = 0, the mission's ``origin``; by default the grid's
            centre. Point files are in metres already and ignore it.
        kriging : {None, "ordinary"}
            Point files only: see :meth:`from_points`.

        Returns
        -------
        Bathymetry

        Raises
        ------
        BathymetryError
            Anything :func:`read_points` or the grid readers
            (:mod:`bathymetry.formats`) reject; kriging asked of a grid.
        """
        shown = os.fspath(path)
        kind = file_kind(path)
        if kind == "points":
            return cls.from_points(read_points(path), resolution, margin, source=shown,
                                   kriging=kriging)
        if kriging is not None:
            raise BathymetryError(f"kriging interpolates survey points; this is a "
                                  f"{'NetCDF' if kind == 'netcdf' else 'GeoTIFF'} grid", shown)
        from . import formats as bathymetry_formats

        reader = bathymetry_formats.read_netcdf if kind == "netcdf" else \
            bathymetry_formats.read_geotiff
        grid = reader(path, origin=origin, resolution=resolution)
        return cls(grid.x, grid.y, grid.depths, source=shown, origin=grid.origin,
                   crs=grid.crs)

    @classmethod
    def from_function(cls, f: Callable, bounds: Sequence[float], resolution: float,
                      *, source: Optional[str] = None) -> "Bathymetry":
        """Sample ``f(east, north) -> depth`` on a grid, for tests and synthetic areas.

        Parameters
        ----------
        f : callable
            Depth (metres, positive down) at a position; called once with two 2-D arrays
            (``numpy.meshgrid``), or point by point when it does not accept arrays.
        bounds : (east_min, north_min, east_max, north_max)
            The area; the grid starts at the minimum corner and covers the maximum one.
        resolution : float
            Node spacing, metres.

        Examples
        --------
        >>> b = Bathymetry.from_function(lambda e, n: 2.0 + 0 * e, (0, 0, 10, 5), 2.5)
        >>> b.x.tolist(), b.y.tolist(), b.depth(3.0, 4.0)
        ([0.0, 2.5, 5.0, 7.5, 10.0], [0.0, 2.5, 5.0], 2.0)
        """
        x0, y0, x1, y1 = (float(v) for v in bounds)
        if not x1 > x0 or not y1 > y0:
            raise BathymetryError(f"bounds must be (east_min, north_min, east_max, north_max) "
                                  f"with min < max, not {tuple(bounds)}", source)
        resolution = _resolution(resolution, source)
        x = _axis(x0, x1, resolution, snap=False)
        y = _axis(y0, y1, resolution, snap=False)
        _check_grid_size(x, y, source)
        gx, gy = np.meshgrid(x, y)
        try:
            values = np.asarray(f(gx, gy), dtype=float)
        except TypeError:  # a function of floats only (math.sin and the like)
            values = np.vectorize(lambda e, n: float(f(e, n)))(gx, gy)
        return cls(x, y, np.broadcast_to(values, gx.shape), source=source)

    # -- depth ---------------------------------------------------------------------------

    def depth(self, east: float, north: float) -> float:
        """Water depth at one position, bilinear between the grid nodes.

        Plain Python arithmetic on cached rows, so a call costs about a microsecond.

        Parameters
        ----------
        east, north : float
            Metres from the mission origin.

        Returns
        -------
        float
            Metres, positive down (<= 0 on land). NaN where unknown: off the grid, in a
            cell with a missing corner, or for a NaN coordinate.
        """
        fx = (east - self._x0) * self._kx
        if fx >= 0.0:
            if fx < self._imax:
                i = int(fx)
                tx = fx - i
            elif fx <= self._iedge:
                i, tx = self._imax - 1, 1.0
            else:
                return math.nan
        elif fx >= -_EDGE:
            i, tx = 0, 0.0
        else:  # west of the grid, or NaN
            return math.nan
        fy = (north - self._y0) * self._ky
        if fy >= 0.0:
            if fy < self._jmax:
                j = int(fy)
                ty = fy - j
            elif fy <= self._jedge:
                j, ty = self._jmax - 1, 1.0
            else:
                return math.nan
        elif fy >= -_EDGE:
            j, ty = 0, 0.0
        else:
            return math.nan
        # a NaN corner makes the result NaN: the arithmetic propagates it
        row = self._rows[j]
        a = row[i]
        south = a + (row[i + 1] - a) * tx
        row = self._rows[j + 1]
        a = row[i]
        return south + (a + (row[i + 1] - a) * tx - south) * ty

    def depth_many(self, east, north) -> np.ndarray:
        """Water depths at many positions (vectorised :meth:`depth`, the same values).

        Parameters
        ----------
        east, north : array_like
            Broadcastable arrays of positions, metres.

        Returns
        -------
        numpy.ndarray
            The depths, of the broadcast shape; NaN where unknown (off the grid, a cell with
            a missing corner, a NaN coordinate).

        Examples
        --------
        >>> b = Bathymetry.from_function(lambda e, n: e + 2 * n, (0, 0, 10, 10), 1.0)
        >>> b.depth_many([0.5, 3.25, 20.0], 1.0).tolist()
        [2.5, 5.25, nan]
        """
        e, n = np.broadcast_arrays(np.asarray(east, dtype=float),
                                   np.asarray(north, dtype=float))
        fx = (e - self._x0) * self._kx
        fy = (n - self._y0) * self._ky
        with np.errstate(invalid="ignore"):
            on = (fx >= -_EDGE) & (fx <= self._iedge) & (fy >= -_EDGE) & (fy <= self._jedge)
        fx = np.clip(np.where(on, fx, 0.0), 0.0, self._imax)
        fy = np.clip(np.where(on, fy, 0.0), 0.0, self._jmax)
        i = np.minimum(fx.astype(np.intp), self._imax - 1)
        j = np.minimum(fy.astype(np.intp), self._jmax - 1)
        tx, ty = fx - i, fy - j
        out = bilinear(self.depths, i, j, tx, ty)
        if not on.all():
            out = np.where(on, out, np.nan)
        return out

    def is_land(self, east: float, north: float) -> bool:
        """Whether a position is on land or drying ground: a known depth <= 0.

        Unknown places (off the grid, missing cells) are not land: they are unknown, see
        :meth:`depth`.

        >>> b = Bathymetry.from_function(lambda e, n: 1.0 - 0.1 * e, (0, 0, 20, 5), 1.0)
        >>> b.is_land(5.0, 2.0), b.is_land(10.0, 2.0), b.is_land(15.0, 2.0), b.is_land(30, 2)
        (False, True, True, False)
        """
        return self.depth(east, north) <= 0.0  # NaN compares False

    def classify(self, isobath: float) -> np.ndarray:
        """The grid binarised at an isobath, with land and unknown kept apart.

        Parameters
        ----------
        isobath : float
            A depth, metres (> 0).

        Returns
        -------
        numpy.ndarray of int8, shape ``(len(y), len(x))``
            Per node: :data:`DEEP` (2, depth >= isobath), :data:`SHALLOW` (1, water
            shallower than the isobath), :data:`LAND` (0, depth <= 0) or :data:`UNKNOWN`
            (-1, NaN).

        >>> b = Bathymetry([0, 1, 2, 3], [0, 1], [[-1, 1, 3, np.nan], [0, 2, 2.5, 9]])
        >>> b.classify(2.0).tolist()
        [[0, 1, 2, -1], [0, 2, 2, 2]]
        """
        level = float(isobath)
        out = np.full(self.depths.shape, UNKNOWN, dtype=np.int8)
        z = np.where(self.known, self.depths, 0.0)
        water = self.known & ~self.land
        out[self.land] = LAND
        out[water & (z < level)] = SHALLOW
        out[water & (z >= level)] = DEEP
        return out

    def first_crossing(self, east: float, north: float, heading: float, depth: float,
                       going: Optional[str] = None, max_distance: float = 1000.0,
                       step: Optional[float] = None) -> Optional[tuple[float, float]]:
        """Where a vehicle holding ``heading`` from ``(east, north)`` first crosses an isobath.

        Parameters
        ----------
        east, north : float
            The start, metres.
        heading : float
            Nautical degrees (0 = North, 90 = East).
        depth : float
            The isobath, metres.
        going : {"deeper", "shallower", None}
            The direction of the crossing; None for either.
        max_distance : float
            How far to look, metres.
        step : float, optional
            Sampling step along the way; a quarter of the grid spacing by default. The
            crossing is then refined by bisection.

        Returns
        -------
        (east, north) or None
            The first crossing, or None when there is none within ``max_distance``. A start
            exactly on the isobath is not a crossing: the depth must first be on the near side.
            A crossing is between two consecutive samples of known depth: unknown ground
            (off the grid, missing cells) is never crossed, whatever lies beyond it.
        """
        if going not in ("deeper", "shallower", None):
            raise ValueError(f"going must be 'deeper', 'shallower' or None, not {going!r}")
        step = step or min(self.resolution) / 4.0
        count = max(2, int(math.ceil(max_distance / step)) + 1)
        s = np.linspace(0.0, max_distance, count)
        ue, un = math.sin(math.radians(heading)), math.cos(math.radians(heading))
        d = self.depth_many(east + s * ue, north + s * un) - depth
        deeper = (d[:-1] < 0) & (d[1:] >= 0)
        shallower = (d[:-1] > 0) & (d[1:] <= 0)
        hits = deeper if going == "deeper" else shallower if going == "shallower" else \
            deeper | shallower
        if not hits.any():
            return None
        k = int(np.argmax(hits))
        lo, hi, sign = float(s[k]), float(s[k + 1]), float(d[k])
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if (self.depth(east + mid * ue, north + mid * un) - depth) * sign > 0:
                lo = mid
            else:
                hi = mid
        at = 0.5 * (lo + hi)
        return (round(east + at * ue, 9), round(north + at * un, 9))

    # -- isobaths and pictures -----------------------------------------------------------

    def contours(self, levels: Union[float, Iterable[float]]) -> dict[float, list[np.ndarray]]:
        """The isobaths at ``levels`` as polylines on the grid.

        Parameters
        ----------
        levels : float or iterable of float
            Depths, metres.

        Returns
        -------
        dict
            ``{level: [polyline, ...]}``, each polyline an ``(M, 2)`` array of east, north
            points; a closed isobath repeats its first point at the end. A level outside the
            depth range has an empty list. Isobaths stop where the grid is unknown (cells with
            a missing corner); the grid's edge is not an isobath.
        """
        levels = [float(levels)] if np.isscalar(levels) else [float(v) for v in levels]
        result: dict[float, list[np.ndarray]] = {}
        if _contourpy is not None:
            gen = _contourpy.contour_generator(self.x, self.y, self.depths,
                                               line_type="Separate")
            for level in levels:
                result[level] = [np.asarray(p, dtype=float) for p in gen.lines(level)]
        else:  # pragma: no cover - exercised through _marching_squares in the tests
            for level in levels:
                result[level] = _marching_squares(self.x, self.y, self.depths, level)
        return result

    def draw(self, ax, levels: Optional[Iterable[float]] = None,
             highlight: Iterable[float] = (), *, cmap: str = "Blues", points: bool = False):
        """Draw the area on a matplotlib Axes: depth shading, isobaths, highlighted isobaths.

        Water is shaded by depth, land in sand colour; unknown ground is left blank.

        Parameters
        ----------
        ax : matplotlib.axes.Axes
        levels : iterable of float, optional
            Isobaths drawn as thin lines; by default about ten round depths over the range.
        highlight : iterable of float
            Isobaths drawn thick and labelled (the ones a mission navigates by); levels
            outside the depth range are skipped.
        cmap : str
            Colour map of the shading, darker deeper by default.
        points : bool
            Also mark the survey points.

        Returns
        -------
        matplotlib.contour.QuadContourSet
            The shading, for ``fig.colorbar``.
        """
        from matplotlib.ticker import MaxNLocator

        from .chart import ISOBATH_COLOUR, LAND_COLOUR

        water = np.where(self.known & ~self.land, self.depths, np.nan)
        if np.isnan(water).all():  # all land: shade nothing but the land
            water = np.where(self.known, 0.0, np.nan)
        lo, hi = float(np.nanmin(water)), float(np.nanmax(water))
        shading_levels = MaxNLocator(nbins=16).tick_values(lo, hi if hi > lo else lo + 1.0)
        filled = ax.contourf(self.x, self.y, water, levels=shading_levels, cmap=cmap)
        if self.land.any():  # land in sand colour; unknown ground stays blank
            land = ax.contourf(self.x, self.y, np.where(self.land, 1.0, np.nan),
                               levels=[0.5, 1.5], colors=[LAND_COLOUR])
            land.set_gid("land")
        if levels is None:
            levels = MaxNLocator(nbins=10).tick_values(lo, hi)
        inside = lambda vs: sorted(v for v in vs if lo < v < hi)  # noqa: E731
        strong = inside(float(v) for v in highlight)
        thin = [v for v in inside(float(v) for v in levels) if v not in strong]
        if thin:
            ax.contour(self.x, self.y, self.depths, levels=thin, colors="0.35",
                       linewidths=0.5)
        if strong:
            lines = ax.contour(self.x, self.y, self.depths, levels=strong, colors=ISOBATH_COLOUR,
                               linewidths=2.0)
            ax.clabel(lines, fmt=lambda v: f"{v:g} m", fontsize=8)
        if points and self.points is not None:
            ax.plot(self.points[:, 0], self.points[:, 1], ".", color="0.2", markersize=1.5)
        ax.set_aspect("equal")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        return filled

    def __repr__(self) -> str:
        dx, dy = self.resolution
        at = f"{dx:g} m" if math.isclose(dx, dy) else f"{dx:g} x {dy:g} m"
        x0, y0, x1, y1 = self.bounds
        lo, hi = float(np.nanmin(self.depths)), float(np.nanmax(self.depths))
        extra = ""
        for name, mask in (("land", self.land), ("unknown", ~self.known)):
            if mask.any():
                extra += f", {100.0 * mask.mean():.3g}% {name}"
        src = f", from {self.source!r}" if self.source else ""
        return (f"Bathymetry({len(self.x)} x {len(self.y)} grid at {at}, east {x0:g}..{x1:g}, "
                f"north {y0:g}..{y1:g}, depth {lo:.3g}..{hi:.3g} m{extra}{src})")


# ---------------------------------------------------------------------------------------------
# Isobaths without contourpy

def _marching_squares(x: np.ndarray, y: np.ndarray, z: np.ndarray,
                      level: float) -> list[np.ndarray]:
    """Polylines of ``z == level`` on the grid (marching squares, saddles by the cell mean).

    A node counts as above the level when ``z > level``; cells with a NaN corner are skipped
    (the isobath stops at unknown ground, as contourpy's does). Each crossed cell edge holds one
    point; cells join points pairwise, and chains of joined points are the polylines.
    """
    ny, nx = z.shape
    above = z > level
    # edge ids: horizontal edge (j, i)-(j, i+1) is j*nx + i; vertical (j, i)-(j+1, i) is
    # nx*ny + j*nx + i
    vbase = nx * ny

    def point(edge: int) -> tuple[float, float]:
        if edge < vbase:
            j, i = divmod(edge, nx)
            t = (level - z[j, i]) / (z[j, i + 1] - z[j, i])
            return x[i] + t * (x[i + 1] - x[i]), y[j]
        j, i = divmod(edge - vbase, nx)
        t = (level - z[j, i]) / (z[j + 1, i] - z[j, i])
        return x[i], y[j] + t * (y[j + 1] - y[j])

    neighbours: dict[int, list[int]] = {}

    def join(a: int, b: int) -> None:
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)

    corners = (above[:-1, :-1].astype(np.int8) + above[:-1, 1:] + above[1:, 1:] + above[1:, :-1])
    # a cell with a missing corner holds no isobath: unknown is neither above nor below
    missing = np.isnan(z)
    complete = ~(missing[:-1, :-1] | missing[:-1, 1:] | missing[1:, 1:] | missing[1:, :-1])
    for j, i in zip(*np.nonzero((corners > 0) & (corners < 4) & complete)):
        j, i = int(j), int(i)
        bl, br, tr, tl = above[j, i], above[j, i + 1], above[j + 1, i + 1], above[j + 1, i]
        bottom, top = j * nx + i, (j + 1) * nx + i
        left, right = vbase + j * nx + i, vbase + j * nx + i + 1
        crossed = [e for e, c in ((bottom, bl != br), (right, br != tr), (top, tr != tl),
                                  (left, tl != bl)) if c]
        if len(crossed) == 2:
            join(*crossed)
        else:  # a saddle: the cell mean says which diagonal is connected
            centre = (z[j, i] + z[j, i + 1] + z[j + 1, i + 1] + z[j + 1, i]) / 4.0 > level
            if centre == bl:
                join(bottom, right)
                join(top, left)
            else:
                join(left, bottom)
                join(right, top)

    lines: list[np.ndarray] = []
    seen: set[int] = set()

    def walk(start: int) -> list[int]:
        chain, previous, current = [start], None, start
        seen.add(start)
        while True:
            following = [n for n in neighbours[current] if n != previous and n not in seen]
            if not following:
                if len(chain) > 2 and start in neighbours[current]:
                    chain.append(start)  # closed isobath
                return chain
            previous, current = current, following[0]
            seen.add(current)
            chain.append(current)

    ends = [e for e, ns in neighbours.items() if len(ns) == 1]
    for start in ends + list(neighbours):
        if start not in seen:
            lines.append(np.array([point(e) for e in walk(start)], dtype=float))
    return lines
