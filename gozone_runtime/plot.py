"""The picture of a simulated mission: where the vehicle went, lap by lap, over the bathymetry.

One figure (:func:`simulation_figure`, written by :func:`plot_simulation`): the bathymetry's
shading and isobaths with the mission's isobaths highlighted; the trajectory coloured by lap
(dark grey dashed on the way between cycles), one colour per lap; the zones, labelled without
overlap at their nominal positions; each arrival as a dot in its lap's colour; where the run
ended when it did not end done, marked and named (an abort and its cause, a grounding, the
time limit). Below it, a strip of the echosounder's depth against time with the firings marked
(arrivals solid, armings dotted, the abort crimson), the injected faults shaded from their
start (a clock jump as a dashed line) and the isobaths. Both legends list only what was drawn.
Times are the simulation's true time, so a clock fault does not shift the picture. Colours are
:mod:`bathymetry.chart`'s.
"""

from __future__ import annotations

import math
from typing import Optional

from bathymetry import Bathymetry
from bathymetry.chart import (ABORT_COLOUR, FAULT_COLOUR, GROUNDED_COLOUR, ISOBATH_COLOUR,
                              START_COLOUR, TRANSIT_COLOUR, agg_figure, distinct_colours,
                              place_labels)
from petri.mission_net import MissionNet
from reasoning.mission import Mission

__all__ = ["plot_simulation", "simulation_figure", "isobaths_of", "end_text"]


def isobaths_of(net: MissionNet) -> list[float]:
    """The isobaths the net's arrivals cross, shallow to deep."""
    levels = set()
    for t in net.transitions.values():
        d = getattr(t.guard, "depth", None)
        if d is not None and t.role == "arrive":
            levels.add(float(d))
    return sorted(levels)


def end_text(status: str, cause: Optional[str]) -> str:
    """How a run that did not end done ended, in words: ``aborted: echosounder lost``."""
    why = (cause or "").replace("_", " ")
    return f"{status}: {why}" if why else status


def _firing_times(report) -> list:
    times = list(getattr(report, "true_times", None) or [])
    if len(times) != len(report.fired):
        times = [f["time"] for f in report.fired]
    return times


def simulation_figure(mission: Mission, net: MissionNet, bathymetry: Bathymetry, report,
                      title: Optional[str] = None):
    """The figure of ``report`` (a :class:`~gozone_runtime.simulate.SimulationReport`): the
    map (``fig.axes[0]``) and the depth strip (``fig.axes[-1]``)."""
    import numpy as np

    traj = report.trajectory.as_arrays()
    t, x, y = traj["t"], traj["east"], traj["north"]
    fig = agg_figure(figsize=(10, 9.5), dpi=110)
    grid = fig.add_gridspec(2, 1, height_ratios=(4.2, 1.0), hspace=0.32)
    ax = fig.add_subplot(grid[0])
    filled = bathymetry.draw(ax, highlight=isobaths_of(net))
    fig.colorbar(filled, ax=ax, shrink=0.7, label="depth (m)")

    # lap of every trajectory sample: the lap of the step being run at that time
    steps = {p.step: p for p in net.places.values() if p.role == "step"}
    true_times = _firing_times(report)
    changes = [(tt, f["step"] + 1) for f, tt in zip(report.fired, true_times)
               if net.transitions[f["transition"]].role == "arrive"]
    step_at = np.ones(len(t), dtype=int)
    for time, nxt in changes:
        step_at[t >= time] = nxt
    keys = []
    for s in step_at:
        p = steps.get(int(s))
        keys.append(None if p is None or p.lap is None else (p.cycle, p.lap))
    # every lap flown, in order, with its colour; one line per lap (NaN between its pieces)
    laps = list(dict.fromkeys(k for k in keys if k is not None))
    colour_of = dict(zip(laps, distinct_colours(len(laps))))
    pieces: dict = {}
    start = 0
    for i in range(1, len(t) + 1):
        if i == len(t) or keys[i] != keys[start]:
            pieces.setdefault(keys[start], []).append((start, i + 1))
            start = i

    def joined(spans):
        xs, ys = [], []
        for a, b in spans:
            xs += [*x[a:b], math.nan]
            ys += [*y[a:b], math.nan]
        return xs[:-1], ys[:-1]

    if None in pieces:
        ax.plot(*joined(pieces[None]), color=TRANSIT_COLOUR, lw=1.2, ls="--",
                label="between cycles")
    for k in laps:
        ax.plot(*joined(pieces[k]), color=colour_of[k], lw=1.4, label=f"{k[0]} lap {k[1]}")
    zones = list(mission.zones.items())
    ax.plot([z.east for _, z in zones], [z.north for _, z in zones], ls="none", marker="s",
            ms=6, mfc="white", mec="black", zorder=5)
    by_lap: dict = {}
    for arrivals in report.arrivals.values():
        for a in arrivals:
            p = steps.get(a["step"])
            k = None if p is None or p.lap is None else (p.cycle, p.lap)
            by_lap.setdefault(k, []).append((a["east"], a["north"]))
    for k, pts in by_lap.items():
        ax.plot([e for e, _ in pts], [n for _, n in pts], ls="none", marker="o", ms=5,
                color=colour_of.get(k, TRANSIT_COLOUR), mec="black", mew=0.5, zorder=7)
    if len(t):
        ax.plot(x[:1], y[:1], ls="none", marker="*", ms=12, color=START_COLOUR, mec="black",
                zorder=8, label="start")
    ends, named = _end_marks(report, t, x, y), []
    for mark in ends:
        ax.plot([mark["east"]], [mark["north"]], ls="none", marker=mark["marker"], ms=12,
                color=mark["colour"], mec="black", zorder=9, label=mark["label"])
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.09),
                  ncol=min(5, len(handles)), fontsize=8, frameon=False)
    lap_text = ", ".join(f"{c} x{n}" for c, n in report.laps.items()) or "no lap"
    ax.set_title(title or f"{mission.name}: {net.query}\n{report.status} after "
                 f"{report.sim_time:.0f} s; laps {lap_text}", fontsize=10)

    inset = fig.add_subplot(grid[1])
    _depth_strip(inset, net, report, traj, true_times)
    # the labels last, on the axes as drawn: the run's end named first, the zones around it
    for mark in ends:
        named += place_labels(ax, [(mark["text"], (mark["east"], mark["north"]))],
                              offset=(9, -14), avoid=named, fontsize=8, color=mark["colour"],
                              fontweight="bold", zorder=10, gid="end",
                              bbox=dict(boxstyle="round,pad=0.2", fc="white",
                                        ec=mark["colour"], alpha=0.9))
    place_labels(ax, [(zid, (z.east, z.north)) for zid, z in zones], fontsize=8, zorder=6,
                 avoid=named)
    return fig


def _end_marks(report, t, x, y) -> list:
    """Where the run ended when it did not end done: the supervisor's abort (at the true
    time it reached abort), the grounding, the time limit; each with its words."""
    import numpy as np

    marks = []
    cause = getattr(report, "cause", None)
    grounded = getattr(report, "grounded", None)
    ended = getattr(report, "ended_at", None)
    if report.status == "aborted" or (grounded and ended is not None and cause != "land"):
        if ended is not None and len(t):
            e, n = float(np.interp(ended, t, x)), float(np.interp(ended, t, y))
            why = cause if report.status == "aborted" else None
            marks.append({"east": e, "north": n, "marker": "D", "colour": ABORT_COLOUR,
                          "label": end_text("aborted", why),
                          "text": f"{end_text('aborted', why)} at {ended:.0f} s"})
    if grounded:
        marks.append({"east": grounded["east"], "north": grounded["north"], "marker": "X",
                      "colour": GROUNDED_COLOUR, "label": "grounded",
                      "text": f"grounded at {grounded['t']:.0f} s" + (
                          f" (depth {grounded['depth']:.2f} m)" if grounded["depth"] > 0.005
                          else " on land")})
    if report.status == "timeout" and len(t):
        marks.append({"east": float(x[-1]), "north": float(y[-1]), "marker": "P",
                      "colour": ABORT_COLOUR, "label": end_text("timeout", cause),
                      "text": f"{end_text('timeout', cause)} at {float(t[-1]):.0f} s"})
    return marks


def _depth_strip(inset, net, report, traj, true_times) -> None:
    t = traj["t"]
    if len(t):  # the trajectory's sounder column: the latest reading, on the true time
        inset.plot(t, traj["depth"], lw=0.6, color="navy", label="echosounder")
    end = float(t[-1]) if len(t) else report.sim_time
    kinds = {"arrive": ("arrivals", "0.2", "-"), "arm": ("armings", "0.5", ":")}
    by_kind: dict = {}
    for f, tt in zip(report.fired, true_times):
        tr = net.transitions[f["transition"]]
        if net.abort in tr.outputs:
            kind = ("abort", end_text("abort", tr.fault or "timeout"))
        elif tr.role in kinds:
            kind = (tr.role, kinds[tr.role][0])
        else:
            kind = ("clock", "clocks run out")
        by_kind.setdefault(kind, []).append(tt)
    style = {"arrive": ("0.2", "-"), "arm": ("0.5", ":"), "clock": ("0.5", "-."),
             "abort": (ABORT_COLOUR, "-")}
    for (role, label), times in by_kind.items():
        colour, ls = style[role]
        inset.vlines(times, 0, 1, transform=inset.get_xaxis_transform(), colors=colour,
                     linestyles=ls, lw=1.4 if role == "abort" else 0.6, label=label,
                     zorder=4 if role == "abort" else 2)
    for fault in getattr(report, "faults", None) or ():
        label = f"fault {fault.text()}"
        if fault.kind == "clock" and not fault.stop:
            inset.axvline(fault.at, color=FAULT_COLOUR, ls="--", lw=1.0, label=label)
        elif fault.at <= end:
            inset.axvspan(fault.at, min(fault.end, end), color=FAULT_COLOUR, alpha=0.3, lw=0,
                          label=label, gid="fault")
            inset.axvline(fault.at, color=FAULT_COLOUR, lw=1.2)
    levels = isobaths_of(net)
    if levels:
        inset.hlines(levels, 0, 1, transform=inset.get_yaxis_transform(), colors=ISOBATH_COLOUR,
                     lw=0.6, linestyles="--", label="isobaths")
    inset.invert_yaxis()
    inset.set_xlabel("mission time (s)", fontsize=8)
    inset.set_ylabel("echosounder (m)", fontsize=8)
    inset.tick_params(labelsize=7)
    inset.set_title("depth under the vehicle, the firings, the faults", fontsize=8)
    handles, labels = inset.get_legend_handles_labels()
    if handles:
        inset.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                     fontsize=7, frameon=False)


def plot_simulation(path, mission: Mission, net: MissionNet, bathymetry: Bathymetry, report,
                    title: Optional[str] = None) -> str:
    """Draw ``report`` (a :class:`~gozone_runtime.simulate.SimulationReport`) to ``path``
    (PNG, or any format matplotlib knows by the suffix); returns the path."""
    fig = simulation_figure(mission, net, bathymetry, report, title)
    fig.savefig(path, bbox_inches="tight")
    return str(path)
