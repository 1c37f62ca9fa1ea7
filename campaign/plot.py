"""The picture of a campaign: how its runs ended, how long they took, where the failed ones
went.

One figure: on the left the tracks of the failed runs (at most :data:`MAX_TRACKS`, flown again
here from their rows: a run is determined by its conditions) over the bathymetry, each ending
in a cross; on the right the count of runs per status and cause, and the distribution of the
mission durations by status.
"""

from __future__ import annotations

from typing import Sequence

__all__ = ["plot_campaign", "campaign_figure", "MAX_TRACKS", "STATUS_COLOURS"]

#: Failed runs whose tracks are drawn (the first ones, in run order).
MAX_TRACKS = 20

#: The colour of each way a run fails (red is the isobaths' alone: a track is a line too).
STATUS_COLOURS = {"aborted": "darkorange", "grounded": "black", "timeout": "tab:purple"}
DONE_COLOUR = "tab:green"
OTHER_COLOUR = "tab:brown"


def campaign_figure(mission, setup, rows: Sequence[dict], summary: dict):
    """The figure of the campaign of ``rows`` (from :func:`gozone_runtime.campaign.run_campaign`,
    flown with ``setup``): the map of the failed runs (``fig.axes[0]``), the count per status
    and cause, the durations."""
    import numpy as np

    from bathymetry.chart import agg_figure, place_labels
    from gozone_runtime.plot import isobaths_of

    from .flights import fly

    fig = agg_figure(figsize=(14, 7.5), dpi=100)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.5, 1.0), hspace=0.35, wspace=0.22)
    ax = fig.add_subplot(grid[:, 0])
    filled = setup.bathymetry.draw(ax, highlight=isobaths_of(setup.net))
    fig.colorbar(filled, ax=ax, shrink=0.6, label="depth (m)")
    failed = [r for r in rows if r["status"] not in ("done", "error")]
    colours = STATUS_COLOURS
    # the tracks of a status in one line (NaN between the runs), their ends in one marker set
    tracks: dict = {}
    for r in failed[:MAX_TRACKS]:
        _, report = fly(setup, {k: r[k] for k in r if k not in _OUTCOME},
                        keep_trajectory=True)
        traj = report.trajectory.as_arrays()
        tracks.setdefault(r["status"], []).append((traj["east"], traj["north"]))
    for status, runs in tracks.items():
        colour = colours.get(status, OTHER_COLOUR)
        xs = np.concatenate([np.append(e, np.nan) for e, _ in runs])[:-1]
        ys = np.concatenate([np.append(n, np.nan) for _, n in runs])[:-1]
        ax.plot(xs, ys, lw=0.8, color=colour, alpha=0.7,
                label=f"{status} ({len(runs)} track{'s' if len(runs) != 1 else ''})")
        ax.plot([e[-1] for e, _ in runs if len(e)], [n[-1] for _, n in runs if len(n)],
                ls="none", marker="x", color=colour, ms=7, mew=1.5)
    zones = list(mission.zones.items())
    ax.plot([z.east for _, z in zones], [z.north for _, z in zones], ls="none", marker="s",
            ms=5, mfc="white", mec="black", zorder=5)
    if tracks:
        ax.legend(loc="upper right", fontsize=8)
    shown = min(len(failed), MAX_TRACKS)
    ax.set_title(f"{mission.name}: tracks of {shown} of the {len(failed)} failed runs "
                 f"(x: where each ended)", fontsize=10)
    place_labels(ax, [(zid, (z.east, z.north)) for zid, z in zones], fontsize=7, zorder=6)

    bars = fig.add_subplot(grid[0, 1])
    labels, counts, cols = [], [], []
    for status, n in sorted(summary["statuses"].items(), key=lambda kv: kv[0] != "done"):
        if status == "done":
            labels.append("done")
            counts.append(n)
            cols.append(DONE_COLOUR)
            continue
        for cause, k in sorted(summary["causes"].get(status, {}).items(), key=lambda kv: -kv[1]):
            labels.append(f"{status}: {cause}")
            counts.append(k)
            cols.append(colours.get(status, OTHER_COLOUR))
    y = np.arange(len(labels))
    bars.barh(y, counts, color=cols)
    bars.set_yticks(y, labels, fontsize=8)
    bars.invert_yaxis()
    s = summary["success"]
    lo, hi = s["interval"]
    bars.set_title(f"{summary['runs']} runs: success {100 * s['probability']:.1f} % "
                   f"(95% Wilson {100 * lo:.1f} to {100 * hi:.1f} %)", fontsize=10)
    bars.set_xlabel("runs", fontsize=8)

    hist = fig.add_subplot(grid[1, 1])
    times = {}
    for r in rows:
        times.setdefault(r["status"], []).append(r["sim_time"])
    every = [t for ts in times.values() for t in ts]
    edges = np.histogram_bin_edges(every, bins=30) if every else 10
    for status, ts in sorted(times.items(), key=lambda kv: kv[0] != "done"):
        hist.hist(ts, bins=edges, alpha=0.6, label=f"{status} ({len(ts)})",
                  color=DONE_COLOUR if status == "done" else colours.get(status, OTHER_COLOUR))
    hist.set_xlabel("mission time at the end of the run (s)", fontsize=8)
    hist.set_ylabel("runs", fontsize=8)
    hist.legend(fontsize=8, frameon=False)
    hist.set_title("durations", fontsize=10)
    return fig


def plot_campaign(path, mission, setup, rows: Sequence[dict], summary: dict) -> str:
    """Draw :func:`campaign_figure` to ``path``; returns the path."""
    fig = campaign_figure(mission, setup, rows, summary)
    fig.savefig(path, bbox_inches="tight")
    return str(path)


_OUTCOME = ("status", "cause", "sim_time", "firings", "laps", "arrivals")
