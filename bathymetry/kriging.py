"""Ordinary kriging of survey points, as the report grids its MNT (section 3.3.1), with pykrige.

The report interpolates the soundings onto a regular grid by ordinary kriging with a fitted
semi-variogram, and notes that the points may have to be thinned to keep the computation
short. Here the semi-variogram is fitted by pykrige on at most :data:`FIT_POINTS` of the points
(a seeded subsample of larger surveys: the fit costs memory in the square of the count), and
each node is kriged from its ``neighbours`` nearest points (pykrige's moving neighbourhood,
``n_closest_points``, compiled backend). The nodes are done in tiles, each tile with a
:class:`pykrige.ok.OrdinaryKriging` of only the points some node of the tile needs (tiles are
halved until that is at most :data:`TILE_POINTS`), so that memory stays bounded for any survey
while every node sees exactly the neighbourhood a single kriging of all the points would give
it.

Only :func:`krige` is public; :class:`bathymetry.Bathymetry` calls it for
``from_points(..., kriging="ordinary")`` and ``load(..., kriging="ordinary")``.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ["krige", "fit_variogram", "FIT_POINTS", "TILE_NODES", "TILE_POINTS", "VARIOGRAM_MODELS"]

FIT_POINTS = 2000   # points used to fit the semi-variogram
TILE_NODES = 4096   # grid nodes kriged per pykrige object, at most
TILE_POINTS = 3000  # survey points per pykrige object, at most (unless one node needs more)
VARIOGRAM_MODELS = ("linear", "power", "gaussian", "spherical", "exponential")
_SEED = 20200224    # the thinning is reproducible: the same file grids the same way
_PARAMETER_NAMES = {"linear": ("slope", "nugget"), "power": ("scale", "exponent", "nugget")}


def _error(message: str, source: Optional[str]):
    from .errors import BathymetryError

    return BathymetryError(message, source)


def fit_variogram(points: np.ndarray, variogram_model: str = "linear",
                  source: Optional[str] = None) -> list:
    """Fit pykrige's semi-variogram ``variogram_model`` to survey points.

    Parameters
    ----------
    points : numpy.ndarray, shape (N, 3)
        East, north, depth.
    variogram_model : str
        One of :data:`VARIOGRAM_MODELS`.
    source : str, optional
        For messages.

    Returns
    -------
    dict
        The model's parameters, by pykrige's names: ``slope, nugget`` ("linear"),
        ``scale, exponent, nugget`` ("power"), ``psill, range, nugget`` (the bounded models).

    Raises
    ------
    BathymetryError
        An unknown model; a fit that fails (all depths equal, say).
    """
    from pykrige.ok import OrdinaryKriging

    if variogram_model not in VARIOGRAM_MODELS:
        raise _error(f"unknown variogram model {variogram_model!r}: expected one of "
                     f"{', '.join(VARIOGRAM_MODELS)}", source)
    pts = np.asarray(points, dtype=float)
    if len(pts) > FIT_POINTS:
        keep = np.random.default_rng(_SEED).choice(len(pts), FIT_POINTS, replace=False)
        pts = pts[np.sort(keep)]
    if np.ptp(pts[:, 2]) == 0.0:
        # a flat bottom: any variogram krigs it to the same constant; pykrige's fit of a
        # zero semivariance would be singular, so take a unit one
        values = [1.0, 0.0] if variogram_model == "linear" else [1.0, 1.0, 0.0] \
            if variogram_model == "power" else [1.0, float(np.ptp(pts[:, :2], axis=0).max()), 0.0]
    else:
        try:
            ok = OrdinaryKriging(pts[:, 0], pts[:, 1], pts[:, 2],
                                 variogram_model=variogram_model)
        except (ValueError, np.linalg.LinAlgError) as e:
            raise _error(f"ordinary kriging: cannot fit a {variogram_model} variogram: {e}",
                         source) from None
        values = [float(v) for v in ok.variogram_model_parameters]
    names = _PARAMETER_NAMES.get(variogram_model, ("psill", "range", "nugget"))
    return dict(zip(names, values))


def krige(points, nodes, *, variogram_model: str = "linear", neighbours: int = 24,
          source: Optional[str] = None) -> np.ndarray:
    """Ordinary kriging of survey points at given nodes.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        East, north, depth of the soundings (metres).
    nodes : array_like, shape (M, 2)
        East, north of the places to estimate.
    variogram_model : str
        pykrige's semi-variogram model, fitted to the points (:func:`fit_variogram`).
    neighbours : int
        Each node is kriged from this many nearest points (all of them if fewer).
    source : str, optional
        For messages.

    Returns
    -------
    numpy.ndarray, shape (M,)
        The kriged depths.

    Raises
    ------
    BathymetryError
        A bad model or neighbour count, or a kriging pykrige cannot do.

    Examples
    --------
    >>> pts = [(0, 0, 1.0), (10, 0, 2.0), (0, 10, 1.0), (10, 10, 2.0), (5, 5, 1.5)]
    >>> [round(float(v), 6) for v in krige(pts, [(0, 0), (10, 10)])]   # exact at the points
    [1.0, 2.0]
    """
    from pykrige.ok import OrdinaryKriging
    from scipy.spatial import cKDTree

    pts = np.asarray(points, dtype=float)
    at = np.asarray(nodes, dtype=float).reshape(-1, 2)
    if isinstance(neighbours, bool) or not isinstance(neighbours, (int, np.integer)) or \
            neighbours < 3:
        raise _error(f"kriging neighbours must be a whole number >= 3, not {neighbours!r}",
                     source)
    parameters = fit_variogram(pts, variogram_model, source)
    k = int(min(neighbours, len(pts)))
    out = np.empty(len(at))
    if len(at) == 0:
        return out
    tree = cKDTree(pts[:, :2])
    # tiles of nodes close together (sorted along a coarse raster), so that a tile's
    # neighbourhoods overlap and its point set stays small
    span = max(float(np.ptp(at[:, 0])), float(np.ptp(at[:, 1])), 1e-9)
    cell = span / max(1.0, np.sqrt(len(at) / TILE_NODES))
    order = np.lexsort((np.floor((at[:, 0] - at[:, 0].min()) / cell),
                        np.floor((at[:, 1] - at[:, 1].min()) / cell)))
    pending = [order[start:start + TILE_NODES] for start in range(0, len(at), TILE_NODES)]
    while pending:
        tile = pending.pop()
        _, near = tree.query(at[tile], k=k)
        used = np.unique(np.asarray(near).reshape(-1))
        if len(used) > TILE_POINTS and len(tile) > 1:
            # a dense survey: halve the tile across its longer side until its point set is
            # small enough for one kriging system (pykrige's memory grows as its square)
            side = int(np.ptp(at[tile, 1]) > np.ptp(at[tile, 0]))
            tile = tile[np.argsort(at[tile, side], kind="stable")]
            pending += [tile[:len(tile) // 2], tile[len(tile) // 2:]]
            continue
        sub = pts[used]
        try:
            ok = OrdinaryKriging(sub[:, 0], sub[:, 1], sub[:, 2],
                                 variogram_model=variogram_model,
                                 variogram_parameters=parameters)
            z, _ = ok.execute("points", at[tile, 0], at[tile, 1], backend="C",
                              n_closest_points=k)
        except (ValueError, np.linalg.LinAlgError) as e:
            raise _error(f"ordinary kriging failed: {e}", source) from None
        out[tile] = np.asarray(z, dtype=float)
    return out
