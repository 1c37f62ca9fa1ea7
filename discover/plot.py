"""The discovery plot: bathymetry, the isobaths used, every cycle with its capture region, and
the coverage (``gozone discover --plot``).

The stable cycles found but not chosen are thin grey dashed tracks. Each chosen cycle is drawn
as its closed track (one colour per cycle) with its zones numbered, its
footprint (track buffered by half the swath) shaded lightly, its capture arcs (the parts of
the isobath from which flying the cycle converges) drawn thick in the same colour, and a
dashed circle of its capture radius around each zone. Transitions are black arrows; the area to
cover is outlined in black. Land and the isobaths are in :mod:`bathymetry.chart`'s colours, as
in every plot; the zones' labels do not overlap.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_discovery", "discovery_figure"]


def discovery_figure(bathymetry, found: dict, isobaths, swath: float):
    """The figure of ``found`` (what :func:`gozone_runtime.cli_discover.discover` returns)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Circle

    from bathymetry.chart import (ISOBATH_COLOUR, LAND_COLOUR, agg_figure, distinct_colours,
                                  place_labels)

    from .coverage import footprint

    grid = found["grid"]
    fig = agg_figure(figsize=(10, 8))
    ax = fig.add_subplot()
    z = np.ma.masked_invalid(grid.z)
    lo, hi = 0.0, float(np.nanmax(grid.z)) if np.isfinite(grid.z).any() else 1.0
    shade = ax.pcolormesh(grid.x, grid.y, np.ma.masked_less_equal(z, 0.0), cmap="Blues",
                          vmin=lo, vmax=hi, shading="auto")
    land = np.ma.masked_where(~(np.isfinite(grid.z) & (grid.z <= 0)), np.ones_like(grid.z))
    ax.pcolormesh(grid.x, grid.y, land, cmap=ListedColormap([LAND_COLOUR]), vmin=0, vmax=1,
                  shading="auto", gid="land")
    fig.colorbar(shade, ax=ax, label="depth (m)")
    levels = sorted(float(d) for d in isobaths)
    if levels:
        cs = ax.contour(grid.x, grid.y, np.ma.masked_invalid(grid.z), levels=levels,
                        colors=ISOBATH_COLOUR, linewidths=1.0)
        ax.clabel(cs, fmt=lambda v: f"{v:g} m", fontsize=7)
    region = found.get("area")
    if region is not None and not region.is_empty:
        geoms = getattr(region, "geoms", [region])
        for g in geoms:
            if g.geom_type != "Polygon":
                continue
            xs, ys = g.exterior.xy
            ax.plot(xs, ys, color="black", linewidth=0.8)
    chosen = {id(c) for c in found["cycles"]}
    others = [c for c in found.get("candidates", []) if id(c) not in chosen]
    for j, c in enumerate(others):  # stable cycles found but not chosen: thin and grey
        tr = c.track
        ax.plot(tr[:, 0], tr[:, 1], "--", color="0.45", linewidth=0.6,
                label="other stable cycles found" if j == 0 else None)
    palette = distinct_colours(len(found["cycles"]))  # one per cycle, none the isobaths' red
    labels = []
    for k, c in enumerate(found["cycles"]):
        col = palette[k]
        fp = footprint(c, swath)
        for g in getattr(fp, "geoms", [fp]):
            if g.geom_type == "Polygon":
                xs, ys = g.exterior.xy
                ax.fill(xs, ys, color=col, alpha=0.22, linewidth=0)
                ax.plot(xs, ys, color=col, linewidth=0.4, alpha=0.8)
        tr = c.track
        ax.plot(tr[:, 0], tr[:, 1], "-", color=col, linewidth=1.8,
                label=f"{c.id}: {c.isobath:g} m, k={c.lap_factor:.2f}, r={c.capture_radius:.0f} m")
        for arc in c.capture_arcs:
            ax.plot(arc[:, 0], arc[:, 1], "-", color=col, linewidth=4, alpha=0.45,
                    solid_capstyle="round")
        for j, (e, n) in enumerate(c.bounces):
            ax.plot(e, n, "o", color=col, markersize=4)
            labels.append((f"{c.id}_{j + 1}", (e, n)))
            ax.add_patch(Circle((e, n), c.capture_radius, fill=False, color=col,
                                linestyle="--", linewidth=0.8))
    zones = {f"{c.id}_{j + 1}": b for c in found["cycles"] for j, b in enumerate(c.bounces)}
    for t in found["transitions"]:
        a = zones.get(t["from"])
        if a is None:
            continue
        e1, n1 = t["landing"]
        ax.annotate("", xy=(e1, n1), xytext=(a[0], a[1]),
                    arrowprops=dict(arrowstyle="-|>", color="black", linewidth=1.2))
    cov = found["coverage"]
    ax.set_title(f"{len(found['cycles'])} cycles, coverage {100 * cov['fraction']:.1f}% "
                 f"(swath {swath:g} m)")
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    if found["cycles"] or others:
        ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    place_labels(ax, labels, fontsize=6, offset=(3, 3))
    return fig


def plot_discovery(path, bathymetry, found: dict, isobaths, swath: float) -> None:
    """Write the discovery plot of ``found`` (what :func:`gozone_runtime.cli_discover.discover`
    returns) to ``path`` (PNG). Raises OSError when the file cannot be written."""
    discovery_figure(bathymetry, found, isobaths, swath).savefig(path, dpi=120)
