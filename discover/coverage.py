"""Cover an area with cycles: footprints, a greedy set cover, the covered fraction.

A cycle's *footprint* is its track buffered by half the sensor's swath (``swath / 2`` each
side): what the vehicle sees flying it. :func:`choose` picks cycles to cover an area: greedily
the cycle that adds the most new covered area, until ``max_cycles`` are chosen or none adds
more than ``min_gain`` of the area nor a quarter of its own footprint (so that on a survey far
wider than the swath, cycles over ground not yet seen are still chosen), then a swap pass replaces a chosen cycle by an unchosen one
whenever that covers more (greedy alone is within 1 - 1/e of the best cover of that many
cycles). The covered fraction is measured with shapely: area(union of footprints & area) /
area(area).

The default area is the *navigable area*: the water at least ``min_depth`` deep, known and on
the grid (:func:`navigable_area`, the filled contour of the grid).

Examples
--------
>>> import numpy as np
>>> from discover.cycles import Cycle
>>> c = Cycle(3.0, (90.0, 0.0, 270.0, 180.0),
...           np.array([[0, 0], [100, 0], [100, 100], [0, 100]]), (1, 1, 1, 1), 0.5, id="c1")
>>> round(footprint(c, 20.0).area)  # a band 20 m wide along 400 m, outer corners rounded
7914
"""

from __future__ import annotations

import json
from typing import Optional, Sequence

import numpy as np

from reasoning.errors import GozoneError

__all__ = ["footprint", "navigable_area", "read_area", "choose", "covered_fraction",
           "AreaError"]


class AreaError(GozoneError):
    """An ``--area`` file that is not a polygon (GeoJSON or WKT)."""


def footprint(cycle, swath: float):
    """The cycle's track buffered by ``swath / 2`` (a shapely geometry)."""
    import shapely

    return shapely.LineString(np.asarray(cycle.track, dtype=float)).buffer(0.5 * float(swath))


def navigable_area(grid, min_depth: float = 0.5):
    """The water at least ``min_depth`` deep, known, on the grid, as a shapely geometry."""
    import contourpy
    import shapely

    gen = contourpy.contour_generator(grid.x, grid.y, grid.z, fill_type="OuterOffset")
    points, offsets = gen.filled(float(min_depth), np.inf)
    polys = []
    for pts, offs in zip(points, offsets):
        rings = [pts[offs[k]:offs[k + 1]] for k in range(len(offs) - 1)]
        rings = [r for r in rings if len(r) >= 4]
        if rings:
            polys.append(shapely.Polygon(rings[0], rings[1:]).buffer(0))
    return shapely.union_all(polys) if polys else shapely.Polygon()


def read_area(path: str):
    """Read a polygon (mission metres) from a GeoJSON or WKT file.

    Raises
    ------
    AreaError
        Unreadable, not GeoJSON nor WKT, not a (multi)polygon, or empty.
    """
    import shapely
    from shapely.geometry import shape

    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as e:
        raise AreaError(f"{path}: cannot read the area: {getattr(e, 'strerror', None) or e}") \
            from None
    geom = None
    stripped = text.strip()
    if stripped.startswith("{"):
        try:
            doc = json.loads(stripped)
            if doc.get("type") == "FeatureCollection":
                geom = shapely.union_all([shape(f["geometry"]) for f in doc["features"]])
            elif doc.get("type") == "Feature":
                geom = shape(doc["geometry"])
            else:
                geom = shape(doc)
        except Exception as e:  # json, keys, shapely: all say the same to the user
            raise AreaError(f"{path}: not a GeoJSON polygon: {e}") from None
    else:
        try:
            geom = shapely.from_wkt(stripped)
        except Exception as e:
            raise AreaError(f"{path}: neither GeoJSON nor WKT: "
                            f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") \
                from None
    if geom is None or geom.is_empty or geom.geom_type not in ("Polygon", "MultiPolygon"):
        kind = "empty" if geom is None or geom.is_empty else geom.geom_type
        raise AreaError(f"{path}: the area must be a Polygon or MultiPolygon, not {kind}")
    if not geom.is_valid:
        geom = geom.buffer(0)
    return geom


def covered_fraction(cycles: Sequence, area, swath: float) -> float:
    """Fraction of ``area`` inside the union of the cycles' footprints."""
    import shapely

    if area.is_empty or area.area <= 0:
        return 0.0
    if not cycles:
        return 0.0
    union = shapely.union_all([footprint(c, swath) for c in cycles])
    return float(union.intersection(area).area / area.area)


def choose(cycles: Sequence, area, swath: float, *, max_cycles: Optional[int] = None,
           min_gain: float = 0.002) -> tuple:
    """Cycles covering ``area``: greedy, then swaps (see the module).

    Returns
    -------
    (list of Cycle, dict)
        The chosen cycles in the order chosen, and ``{"area", "covered", "fraction",
        "swath"}`` (square metres, metres).
    """
    import shapely

    total = float(area.area)
    prints = [footprint(c, swath).intersection(area) for c in cycles]
    limit = len(cycles) if max_cycles is None else max(0, int(max_cycles))
    chosen: list = []
    covered = shapely.Polygon()
    while len(chosen) < limit:
        best, gain = None, 0.0
        for k, fp in enumerate(prints):
            if k in chosen or fp.is_empty:
                continue
            g = fp.difference(covered).area
            if g > gain:
                best, gain = k, g
        if best is None or (gain <= min_gain * total and gain <= 0.25 * prints[best].area):
            break
        chosen.append(best)
        covered = covered.union(prints[best])
    # swap pass: replace a chosen cycle by an unchosen one when that covers more
    improved = True
    rounds = 0
    while improved and chosen and rounds < 3:
        improved = False
        rounds += 1
        for pos in range(len(chosen)):
            others = shapely.union_all([prints[k] for p, k in enumerate(chosen) if p != pos])
            here = others.union(prints[chosen[pos]]).area
            for k, fp in enumerate(prints):
                if k in chosen:
                    continue
                if others.union(fp).area > here * (1 + 1e-9) + 1e-6:
                    chosen[pos] = k
                    here = others.union(fp).area
                    improved = True
    picked = [cycles[k] for k in chosen]
    union = shapely.union_all([prints[k] for k in chosen]) if chosen else shapely.Polygon()
    covered_area = float(union.area)
    return picked, {"area": total, "covered": covered_area,
                    "fraction": covered_area / total if total > 0 else 0.0,
                    "swath": float(swath)}
