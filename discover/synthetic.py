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

__all__ = ["polygon_bottom", "polygon_depths", "basins_depths", "multi_basin"]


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


def basins_depths(east, north, shore: Sequence, basins: Sequence, *, sill: float = 1.2,
                  slope: float = 0.02, max_depth: float = 8.0) -> np.ndarray:
    """Depths of a lake ``shore`` whose water is ``sill`` metres deep at most but in its
    ``basins`` (polygons inside it), which deepen from ``sill`` at their edge by ``slope``
    metres per metre to ``max_depth``: each isobath deeper than the sill is one closed loop
    per basin, and the basins are joined by navigable shallows."""
    lake = polygon_depths(east, north, shore, slope=slope, max_depth=sill)
    out = lake
    for b in basins:
        deep = polygon_depths(east, north, b, slope=slope, max_depth=max_depth - sill)
        out = np.where(deep > 0, np.maximum(out, sill + deep), out)
    return out


def multi_basin(size: float = 5000.0, resolution: float = 5.0, *, rows: int = 3,
                cols: int = 4, seed: int = 3):
    """A square lake ``size`` metres across with ``rows x cols`` irregular basins (hexagons
    with jittered corners, so that fixed heading lists contract on them), joined by 1.2 m
    shallows (the benchmark's bottom of many basins). Returns the Bathymetry and the basins'
    polygons."""
    from bathymetry import Bathymetry

    rng = np.random.default_rng(seed)
    margin = 0.04 * size
    shore = [(0.0, 0.0), (size, 0.0), (size, size), (0.0, size)]
    cw, ch = (size - 2 * margin) / cols, (size - 2 * margin) / rows
    basins = []
    for r in range(rows):
        for c in range(cols):
            ce, cn = margin + (c + 0.5) * cw, margin + (r + 0.5) * ch
            rad = 0.42 * min(cw, ch)
            angles = np.linspace(0, 2 * np.pi, 6, endpoint=False) + rng.uniform(-0.35, 0.35, 6)
            radii = rad * rng.uniform(0.7, 1.0, 6)
            basins.append([(ce + q * np.sin(a), cn + q * np.cos(a))
                           for a, q in zip(angles, radii)])
    slope = 4.0 / (0.15 * size)  # 2 m isobath some 150 m inside a 5 km lake's basins
    return Bathymetry.from_function(
        lambda e, n: basins_depths(e, n, shore, basins, slope=slope),
        (-margin, -margin, size + margin, size + margin), resolution), basins
