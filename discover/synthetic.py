"""Synthetic bottoms for tests, benchmarks and the bundled survey.

:func:`polygon_bottom` makes a lake or a bay from its shoreline: the depth grows with the
distance from the shore (``slope`` metres per metre) up to ``max_depth``, islands rise to land
the same way, and everything outside the shoreline is land (depth 0). Its isobaths are the
shoreline's inward offsets, polygons with rounded corners: fixed heading lists bounce on them
in closed cycles, and because the sides have different directions those cycles contract (a
circle or an ellipse would give neutral cycles: every start is its own cycle).

Examples
--------
>>> b = polygon_bottom([(0, 0), (100, 0), (100, 100), (0, 100)], bounds=(-10, -10, 110, 110),
...                    resolution=5.0, slope=0.1, max_depth=4.0)
>>> round(b.depth(50.0, 50.0), 3), round(b.depth(50.0, 10.0), 3), b.depth(-5.0, 50.0)
(4.0, 1.0, 0.0)
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

__all__ = ["polygon_bottom", "polygon_depths"]


def polygon_depths(east, north, shore: Sequence, *, islands: Sequence = (), slope: float = 0.05,
                   max_depth: float = 10.0, smooth: float = 0.0) -> np.ndarray:
    """Depths at points for the shoreline ``shore`` (and ``islands``), see the module.

    ``smooth`` (metres) rounds the isobaths' corners: the depth is that of the shoreline
    buffered inward by ``smooth`` and back out again.
    """
    import shapely

    e = np.asarray(east, dtype=float)
    n = np.asarray(north, dtype=float)
    water = shapely.Polygon(shore)
    for island in islands:
        water = water.difference(shapely.Polygon(island))
    if smooth > 0:
        water = water.buffer(-smooth).buffer(smooth)
    pts = shapely.points(e.ravel(), n.ravel())
    inside = shapely.contains(water, pts)
    dist = shapely.distance(water.boundary, pts)
    depth = np.where(inside, np.minimum(slope * dist, max_depth), 0.0)
    return depth.reshape(e.shape)


def polygon_bottom(shore: Sequence, *, bounds: Sequence[float], resolution: float,
                   islands: Sequence = (), slope: float = 0.05, max_depth: float = 10.0,
                   smooth: float = 0.0, source: Optional[str] = None):
    """A :class:`bathymetry.Bathymetry` of the lake ``shore`` (see the module).

    Parameters
    ----------
    shore : sequence of (east, north)
        The shoreline, a simple polygon.
    bounds : (east_min, north_min, east_max, north_max)
    resolution : float
        Grid spacing, metres.
    islands : sequence of polygons
    slope : float
        Metres of depth per metre from the shore.
    max_depth : float
    smooth : float
        Corner rounding, metres.
    """
    from bathymetry import Bathymetry

    return Bathymetry.from_function(
        lambda e, n: polygon_depths(e, n, shore, islands=islands, slope=slope,
                                    max_depth=max_depth, smooth=smooth),
        bounds, resolution, source=source)
