"""Survey points gridded by the linear interpolation of their Delaunay triangulation, fast.

:func:`scipy.interpolate.griddata` (``method="linear"``) locates every grid node in the
triangulation one by one (a walk per node): on a survey of 10^5 points gridded at 3 x 10^6
nodes that is most of the time. :func:`linear_on_grid` turns the loop around: for every
triangle it lists the nodes of its bounding box (on a regular grid they are a rectangle of
indices), keeps those inside by their barycentric coordinates and interpolates them, all
triangles at once in numpy chunks. The result is the same interpolant: the plane of the
triangle holding the node (a node on a shared edge or vertex gets the same value from either
triangle, up to rounding); nodes outside the points' convex hull stay NaN.

Examples
--------
>>> import numpy as np
>>> pts = np.array([[0, 0], [10, 0], [0, 10], [10, 10]], dtype=float)
>>> z = np.array([1.0, 2.0, 1.0, 2.0])
>>> g = linear_on_grid(pts, z, np.arange(0, 11.0), np.arange(0, 11.0))
>>> float(g[5, 5]), float(g[0, 10]), bool(np.isnan(g).any())
(1.5, 2.0, False)
"""

from __future__ import annotations

import numpy as np

__all__ = ["linear_on_grid"]

_CHUNK = 2_000_000  # candidate nodes per numpy pass: a few tens of MB of temporaries


def linear_on_grid(xy, z, x, y, *, tri=None) -> np.ndarray:
    """The triangulation's linear interpolant of ``z`` at the nodes of the grid ``x`` by ``y``.

    Parameters
    ----------
    xy : array_like, shape (N, 2)
        The points (east, north).
    z : array_like, shape (N,)
        Their values.
    x, y : array_like
        Evenly spaced, increasing grid axes.
    tri : scipy.spatial.Delaunay, optional
        The points' triangulation, if already built.

    Returns
    -------
    numpy.ndarray, shape (len(y), len(x))
        NaN outside the convex hull.

    Raises
    ------
    scipy.spatial.QhullError
        The points cannot be triangulated (all on a line).
    """
    from scipy.spatial import Delaunay

    xy = np.asarray(xy, dtype=float)
    z = np.asarray(z, dtype=float)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    tri = tri if tri is not None else Delaunay(xy)
    simp = tri.simplices
    corners = xy[simp]  # (T, 3, 2)
    # barycentric coordinates b[:2] = T (p - r), b[2] = 1 - b[0] - b[1], r the third corner
    # and T the inverse of the matrix of the edges to it (scipy's Delaunay.transform, which
    # costs far more than the gridding): NaN for a degenerate triangle, never inside
    ex = corners[:, :2, 0] - corners[:, 2:, 0]  # (T, 2): x of the edges to corner 2
    ey = corners[:, :2, 1] - corners[:, 2:, 1]
    det = ex[:, 0] * ey[:, 1] - ex[:, 1] * ey[:, 0]
    scale = np.abs(ex).max(axis=1) * np.abs(ey).max(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(np.abs(det) > 1e-12 * scale, 1.0 / det, np.nan)
    transform = np.empty((len(simp), 3, 2))
    transform[:, 0, 0] = ey[:, 1] * inv
    transform[:, 0, 1] = -ex[:, 1] * inv
    transform[:, 1, 0] = -ey[:, 0] * inv
    transform[:, 1, 1] = ex[:, 0] * inv
    transform[:, 2] = corners[:, 2]
    x0, dx, nx = float(x[0]), float(x[1] - x[0]), len(x)
    y0, dy, ny = float(y[0]), float(y[1] - y[0]), len(y)
    eps = 1e-9
    i0 = np.clip(np.ceil((corners[:, :, 0].min(axis=1) - x0) / dx - eps), 0, nx).astype(np.intp)
    i1 = np.clip(np.floor((corners[:, :, 0].max(axis=1) - x0) / dx + eps), -1,
                 nx - 1).astype(np.intp)
    j0 = np.clip(np.ceil((corners[:, :, 1].min(axis=1) - y0) / dy - eps), 0, ny).astype(np.intp)
    j1 = np.clip(np.floor((corners[:, :, 1].max(axis=1) - y0) / dy + eps), -1,
                 ny - 1).astype(np.intp)
    ni = np.maximum(i1 - i0 + 1, 0)
    nj = np.maximum(j1 - j0 + 1, 0)
    count = ni * nj
    # per triangle, b0 and b1 are affine in the node's indices: b = A + Bi * i + Bj * j
    ox, oy = x0 - transform[:, 2, 0], y0 - transform[:, 2, 1]
    a0 = transform[:, 0, 0] * ox + transform[:, 0, 1] * oy
    a1 = transform[:, 1, 0] * ox + transform[:, 1, 1] * oy
    bi0, bj0 = transform[:, 0, 0] * dx, transform[:, 0, 1] * dy
    bi1, bj1 = transform[:, 1, 0] * dx, transform[:, 1, 1] * dy
    out = np.full(ny * nx, np.nan)
    has = np.nonzero(count)[0]
    total = np.cumsum(count[has])
    start = 0
    while start < len(has):
        base = total[start - 1] if start else 0
        stop = int(np.searchsorted(total, base + _CHUNK, side="right"))
        stop = max(stop, start + 1)
        t = has[start:stop]
        c = count[t]
        # np.repeat of each triangle's numbers (a sequential copy) rather than gathers
        off = np.arange(int(c.sum()), dtype=np.int64) - np.repeat(np.cumsum(c) - c, c)
        width = np.repeat(ni[t], c)
        jj_off = off // width
        ii = np.repeat(i0[t], c) + (off - jj_off * width)
        jj = np.repeat(j0[t], c) + jj_off
        b0 = np.repeat(a0[t], c) + np.repeat(bi0[t], c) * ii + np.repeat(bj0[t], c) * jj
        b1 = np.repeat(a1[t], c) + np.repeat(bi1[t], c) * ii + np.repeat(bj1[t], c) * jj
        b2 = 1.0 - b0 - b1
        with np.errstate(invalid="ignore"):
            inside = (b0 >= -eps) & (b1 >= -eps) & (b2 >= -eps)
        s = simp[np.repeat(t, c)[inside]]
        value = (b0[inside] * z[s[:, 0]] + b1[inside] * z[s[:, 1]] + b2[inside] * z[s[:, 2]])
        out[jj[inside] * nx + ii[inside]] = value
        start = stop
    return out.reshape(ny, nx)
