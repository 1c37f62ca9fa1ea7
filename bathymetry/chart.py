"""The conventions every Go-Zone map shares: its colours and its zone labels.

Every plot (``simulate --plot``, ``campaign --plot``, ``discover --plot``, ``validate --plot``
and the timelines) draws land, isobaths and tracks in these colours, so that a reader who has
seen one picture reads the next; and labels its points with :func:`place_labels`, so that
two zones at the same spot (a cycle's zone that is another cycle's zone too) stay legible.

=====================  ===========  ==========================================================
constant               colour       what it is
=====================  ===========  ==========================================================
``LAND_COLOUR``        sand         land and drying ground, in every plot
``ISOBATH_COLOUR``     dark red     the isobaths a mission navigates by (highlighted)
``ABORT_COLOUR``       crimson      an abort: its firing, its marker, the fault that caused it
``GROUNDED_COLOUR``    red          a grounding's marker
``FAULT_COLOUR``       dark orange  an injected fault's span
``TRANSIT_COLOUR``     dark grey    a track outside any lap (between cycles)
=====================  ===========  ==========================================================

:func:`distinct_colours` gives the colours of the things one plot tells apart (laps, cycles,
steps): never one of the above, never twice.
"""

from __future__ import annotations

from typing import Iterable, Sequence

__all__ = ["LAND_COLOUR", "ISOBATH_COLOUR", "ABORT_COLOUR", "GROUNDED_COLOUR", "FAULT_COLOUR",
           "TRANSIT_COLOUR", "START_COLOUR", "distinct_colours", "place_labels", "agg_figure"]

LAND_COLOUR = "#d8c79a"
ISOBATH_COLOUR = "#b2182b"
ABORT_COLOUR = "crimson"
GROUNDED_COLOUR = "red"
FAULT_COLOUR = "darkorange"
TRANSIT_COLOUR = "0.2"
START_COLOUR = "gold"

# Told-apart things first take these (tab10 without its red and grey), then lighter ones.
_FIRST = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink",
          "tab:olive", "tab:cyan", "navy", "teal", "darkkhaki", "indigo", "sienna",
          "lightseagreen", "slateblue", "yellowgreen")


def distinct_colours(n: int) -> list:
    """``n`` colours, no two alike and none of the reserved ones (land, isobaths, abort,
    grounding, fault, transit, start), as RGBA tuples.

    The first sixteen are named colours (tab10's without red and grey first); beyond them the
    ``turbo`` colour map is sampled evenly, skipping any sample equal to a colour taken.

    >>> cs = distinct_colours(40)
    >>> len(cs), len(set(cs))
    (40, 40)
    """
    from matplotlib import colormaps
    from matplotlib.colors import to_rgba

    reserved = {to_rgba(c) for c in (LAND_COLOUR, ISOBATH_COLOUR, ABORT_COLOUR, GROUNDED_COLOUR,
                                     FAULT_COLOUR, TRANSIT_COLOUR, START_COLOUR)}
    out = [to_rgba(c) for c in _FIRST[:n]]
    if n > len(out):
        turbo = colormaps["turbo"]
        k, extra = n - len(out), []
        m = k
        while len(extra) < k:
            extra = []
            for i in range(m):
                c = tuple(float(v) for v in turbo(0.05 + 0.9 * i / max(m - 1, 1)))
                if c not in reserved and c not in out and c not in extra:
                    extra.append(c)
            m += 1
        out += extra[:k]
    return out


def agg_figure(**kwargs):
    """A matplotlib Figure on the Agg canvas, outside pyplot (nothing global to close;
    ``savefig`` writes any format its suffix names)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def place_labels(ax, points: Iterable[tuple[str, Sequence[float]]], *, fontsize: float = 8,
                 offset: tuple[float, float] = (4.0, 4.0), avoid: Sequence = (),
                 **text_kw) -> list:
    """Label points of ``ax`` so that no two labels overlap: each text starts ``offset``
    points up and right of its point and moves up above any label it would cover.

    Call it once the axes are complete (limits, aspect, colour bar, legend): the labels are
    laid out on the axes as they will be drawn.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    points : iterable of (str, (x, y))
        The labels and the points, in data coordinates, in the order they are laid out.
    fontsize : float
    offset : (float, float)
        Points right and up of the point for a label nothing covers.
    avoid : sequence of matplotlib artists
        Texts drawn already that the labels must not cover either (a run's end, named).
    **text_kw
        More options of the annotations (``zorder``, ``color``...).

    Returns
    -------
    list of matplotlib.text.Annotation
    """
    fig = ax.figure
    texts = [ax.annotate(name, (float(x), float(y)), xytext=offset, textcoords="offset points",
                         fontsize=fontsize, **text_kw) for name, (x, y) in points]
    if len(texts) + len(avoid) < 2:
        return texts
    ax.apply_aspect()
    renderer = fig.canvas.get_renderer()
    gap = 1.0  # points between two stacked labels
    placed = [a.get_window_extent(renderer) for a in avoid]
    for t in texts:
        dx, dy = offset
        for _ in range(len(placed) + 1):
            box = t.get_window_extent(renderer)
            hit = [b for b in placed if b.overlaps(box)]
            if not hit:
                break
            dy += (max(b.y1 for b in hit) - box.y0) * 72.0 / fig.dpi + gap
            t.set_position((dx, dy))
        placed.append(t.get_window_extent(renderer))
    return texts
