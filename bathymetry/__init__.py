"""The seabed: survey points and grids read, gridded and queried.

The ground floor beside :mod:`reasoning`: discovery, certificates, the proof in the world, the
simulator and the plots all read the bottom through :class:`Bathymetry`.

* :mod:`bathymetry.grid` — :class:`Bathymetry`, the depth anywhere on a regular grid, its
  isobaths, its first crossings and its drawing;
* :mod:`bathymetry.points` — point files (``east north depth``), read and checked line by line;
* :mod:`bathymetry.formats` — NetCDF (CF) and GeoTIFF grids, geographic ones projected to
  metres east/north of an origin;
* :mod:`bathymetry.triangles` — the linear interpolation of the points' triangulation on a
  grid, triangle by triangle;
* :mod:`bathymetry.kriging` — ordinary kriging of points (pykrige), the alternative to the
  linear interpolation of their triangulation;
* :mod:`bathymetry.chart` — what every map shares: the land's and the isobaths' colours,
  distinct colours for laps, cycles and steps, labels that do not overlap;
* :mod:`bathymetry.axes` and :mod:`bathymetry.errors` — the grid's axes and
  :class:`BathymetryError`, shared by the readers.
"""

from .errors import BathymetryError
from .grid import DEEP, KRIGING_METHODS, LAND, SHALLOW, UNKNOWN, Bathymetry, file_kind
from .points import read_points

__all__ = ["Bathymetry", "BathymetryError", "read_points", "file_kind", "UNKNOWN", "LAND",
           "SHALLOW", "DEEP", "KRIGING_METHODS"]
