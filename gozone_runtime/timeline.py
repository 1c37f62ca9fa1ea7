"""A run's firings as a timeline picture (``simulate``, ``run`` and ``replay --timeline F``).

One row per plan step the run entered, top to bottom: a horizontal bar from the time the step
began (the previous step's arrival, or the start) to its arrival, its abort, or the end of
the run, coloured by lap (:mod:`bathymetry.chart`'s colours, as on the map; dark grey for the
legs between cycles). On the bars: each arrival (a bar), each arming (a triangle), each clock
that ran out (a cross), and the abort (a crimson diamond, named with its cause). Injected
faults are shaded from their start. The legend lists only what was drawn.

The times are mission seconds from the start of the run: the simulator's true time, a
vehicle's clock less its first observation, a record's stamps less its first reading.
"""

from __future__ import annotations

from typing import Iterable, Optional, Sequence

from bathymetry.chart import (ABORT_COLOUR, FAULT_COLOUR, GROUNDED_COLOUR, TRANSIT_COLOUR,
                              agg_figure, distinct_colours)
from petri.mission_net import MissionNet

__all__ = ["timeline_figure", "plot_timeline", "step_spans", "simulation_firings"]


def step_spans(net: MissionNet, firings: Sequence[tuple[float, str]],
               end: Optional[float] = None) -> list[dict]:
    """The steps a run entered, in order, from its firings ``(time, transition id)``.

    Each span is a dict: ``step`` (1-based), ``start``, ``stop`` (s), ``how`` it ended
    (``arrived``, ``aborted``, or ``open`` when the run ended in it, at ``end``, by default
    the last firing), ``cause`` (the fault, or ``timeout``, of an abort), ``marks`` (the
    other firings in it: ``(time, role)``, role ``arm`` or ``clock``).

    >>> from reasoning.plan import Plan
    >>> from petri.mission_net import build_mission_net
    >>> leg = {"kind": "leg", "cycle": None, "lap": None, "heading": 0, "cost": 1,
    ...        "until": {"elapsed": 60}}
    >>> p = Plan.from_dict({"query": "q", "start": "a", "steps": [
    ...     {"from": "a", "to": "b", **leg}, {"from": "b", "to": "c", **leg}]})
    >>> net = build_mission_net(p)
    >>> [(s["step"], s["start"], s["stop"], s["how"])
    ...  for s in step_spans(net, [(60.0, "arrive_1"), (65.0, "fault_2_shallow")])]
    [(1, 0.0, 60.0, 'arrived'), (2, 60.0, 65.0, 'aborted')]
    """
    steps = sorted({p.step for p in net.places.values() if p.role in ("step", "arming")
                    and p.step})
    if not steps:
        return []
    last_step = steps[-1]
    spans: list[dict] = []
    current = {"step": steps[0], "start": 0.0, "stop": None, "how": "open", "cause": None,
               "marks": []}
    for time, tid in firings:
        tr = net.transitions.get(tid)
        if tr is None or current is None:
            continue
        if net.abort in tr.outputs:
            current.update(stop=float(time), how="aborted", cause=tr.fault or "timeout")
            spans.append(current)
            current = None
        elif tr.role == "arrive":
            current.update(stop=float(time), how="arrived")
            spans.append(current)
            nxt = tr.step + 1
            current = (None if nxt > last_step else
                       {"step": nxt, "start": float(time), "stop": None, "how": "open",
                        "cause": None, "marks": []})
        else:
            current["marks"].append((float(time), "arm" if tr.role == "arm" else "clock"))
    if current is not None:
        last = max([float(t) for t, _ in firings] + [current["start"]])
        current["stop"] = max(current["start"], last if end is None else float(end))
        spans.append(current)
    return spans


def simulation_firings(report) -> list[tuple[float, str]]:
    """A simulation's firings on its true time (a clock fault does not shift them)."""
    times = list(getattr(report, "true_times", None) or [])
    if len(times) != len(report.fired):
        times = [f["time"] for f in report.fired]
    return [(float(t), f["transition"]) for t, f in zip(times, report.fired)]


def timeline_figure(net: MissionNet, firings: Sequence[tuple[float, str]], *,
                    end: Optional[float] = None, faults: Iterable = (),
                    status: Optional[str] = None, cause: Optional[str] = None,
                    ended_at: Optional[float] = None, title: Optional[str] = None):
    """The timeline of a run: ``firings`` are ``(mission time s, transition id)`` in order,
    ``end`` the run's end (default the last firing), ``faults`` the injected
    :class:`~vehicles.faults.Fault` s; a run that ended otherwise than done or aborted
    (``status`` grounded, timeout...) is marked on its last row at ``ended_at`` (default
    ``end``) and named with ``cause``. The steps' bars are ``fig.axes[0].containers[0]``."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    spans = step_spans(net, firings, end)
    places = {p.step: p for p in net.places.values() if p.role == "step" and p.step}
    laps = list(dict.fromkeys((places[s["step"]].cycle, places[s["step"]].lap) for s in spans
                              if places.get(s["step"]) and places[s["step"]].lap is not None))
    colour_of = dict(zip(laps, distinct_colours(len(laps))))

    def key(step):
        p = places.get(step)
        return None if p is None or p.lap is None else (p.cycle, p.lap)

    fig = agg_figure(figsize=(10, 1.6 + 0.3 * max(len(spans), 1)), dpi=110)
    ax = fig.add_subplot()
    rows = list(range(len(spans)))
    colours = [colour_of.get(key(s["step"]), TRANSIT_COLOUR) for s in spans]
    bars = ax.barh(rows, [s["stop"] - s["start"] for s in spans],
                   left=[s["start"] for s in spans], height=0.6, color=colours,
                   edgecolor="black", linewidth=0.5, gid="steps")
    handles = [Patch(facecolor=colour_of[k], edgecolor="black", lw=0.5,
                     label=f"{k[0]} lap {k[1]}") for k in laps]
    if any(key(s["step"]) is None for s in spans):
        handles.append(Patch(facecolor=TRANSIT_COLOUR, edgecolor="black", lw=0.5,
                             label="between cycles"))
    arrived = [(s["stop"], r) for r, s in zip(rows, spans) if s["how"] == "arrived"]
    marks = {"arm": [], "clock": []}
    for r, s in zip(rows, spans):
        for t, role in s["marks"]:
            marks[role].append((t, r))
    styles = [("arrivals", arrived, dict(marker="|", ms=14, mew=2, color="black")),
              ("armings", marks["arm"], dict(marker="^", ms=6, color="white", mec="black")),
              ("clocks run out", marks["clock"], dict(marker="x", ms=7, mew=1.5,
                                                      color="0.3"))]
    for label, pts, style in styles:
        if pts:
            ax.plot([t for t, _ in pts], [r for _, r in pts], ls="none", label=label,
                    zorder=4, **style)
    for r, s in zip(rows, spans):
        if s["how"] != "aborted":
            continue
        why = f"abort: {s['cause'].replace('_', ' ')}"
        ax.plot([s["stop"]], [r], ls="none", marker="D", ms=10, color=ABORT_COLOUR,
                mec="black", zorder=5, label=why)
        ax.annotate(f"{why} at {s['stop']:.0f} s", (s["stop"], r), xytext=(8, -3),
                    textcoords="offset points", fontsize=8, color=ABORT_COLOUR,
                    fontweight="bold", gid="abort")
    if spans and status not in (None, "done", "aborted"):
        at = float(ended_at if ended_at is not None else spans[-1]["stop"])
        why = status + (f": {cause.replace('_', ' ')}" if cause else "")
        ax.plot([at], [rows[-1]], ls="none", marker="X", ms=11, color=GROUNDED_COLOUR,
                mec="black", zorder=5, label=why)
        ax.annotate(f"{why} at {at:.0f} s", (at, rows[-1]), xytext=(8, -3),
                    textcoords="offset points", fontsize=8, color=GROUNDED_COLOUR,
                    fontweight="bold", gid="end")
    stop = max([s["stop"] for s in spans] + [0.0 if end is None else float(end)])
    for fault in faults:
        label = f"fault {fault.text()}"
        if fault.kind == "clock" and not fault.stop:
            ax.axvline(fault.at, color=FAULT_COLOUR, ls="--", lw=1.0, label=label)
        elif fault.at <= stop:
            ax.axvspan(fault.at, min(fault.end, stop), color=FAULT_COLOUR, alpha=0.25, lw=0,
                       label=label, gid="fault", zorder=0)
    ax.set_yticks(rows, [_row_label(s["step"], places.get(s["step"])) for s in spans],
                  fontsize=7)
    ax.set_ylim(len(spans) - 0.4, -0.6)  # the first step on top
    ax.set_xlim(0, stop * 1.02 + (0 if stop > 0 else 1))
    ax.set_xlabel("mission time (s)", fontsize=8)
    ax.tick_params(axis="x", labelsize=7)
    ax.grid(axis="x", color="0.85", lw=0.5)
    ax.set_axisbelow(True)
    h, _ = ax.get_legend_handles_labels()
    handles += h
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                  frameon=False)
    said = f"{status}" + (f" ({cause.replace('_', ' ')})" if cause else "") if status else ""
    ax.set_title(title or f"{net.name}: {len(spans)} steps entered, {len(firings)} firings"
                 + (f"; {said}" if said else ""), fontsize=9)
    bars.set_label("_steps")
    return fig


def _row_label(step: int, place) -> str:
    if place is None:
        return f"{step}"
    lap = f" ({place.cycle} {place.lap})" if place.lap is not None else ""
    return f"{step} {place.source}\u2192{place.target}{lap}"


def plot_timeline(path, net: MissionNet, firings: Sequence[tuple[float, str]], **kwargs) -> str:
    """Write :func:`timeline_figure` to ``path`` (PNG, SVG, or any format matplotlib knows by
    the suffix); returns the path. Raises OSError when it cannot be written."""
    fig = timeline_figure(net, firings, **kwargs)
    fig.savefig(path, bbox_inches="tight")
    return str(path)

