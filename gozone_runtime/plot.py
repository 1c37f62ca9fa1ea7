"""The picture of a simulated mission: where the vehicle went, lap by lap, over the bathymetry.

One figure: the bathymetry's shading and isobaths with the mission's isobaths highlighted; the
trajectory coloured by lap (grey on the way between cycles); the zones, labelled, at their
nominal positions; each arrival as a dot in its lap's colour; below it, a strip of the
echosounder's depth against time with the firings marked (arrivals solid, armings dotted, a
timeout or a fault abort red), the injected faults shaded (a clock jump as a dashed line) and a
grounding marked with a red cross. Times are the simulation's true time, so a clock fault does
not shift the picture.
"""

from __future__ import annotations

from typing import Optional

from petri.mission_net import MissionNet
from reasoning.mission import Mission
from bathymetry import Bathymetry

__all__ = ["plot_simulation"]


def _isobaths(net: MissionNet) -> list[float]:
    levels = set()
    for t in net.transitions.values():
        d = getattr(t.guard, "depth", None)
        if d is not None and t.role == "arrive":
            levels.add(float(d))
    return sorted(levels)


def plot_simulation(path, mission: Mission, net: MissionNet, bathymetry: Bathymetry, report,
                    title: Optional[str] = None) -> str:
    """Draw ``report`` (a :class:`~gozone_runtime.simulate.SimulationReport`) to ``path``
    (PNG, or any format matplotlib knows by the suffix); returns the path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    traj = report.trajectory.as_arrays()
    t, x, y = traj["t"], traj["east"], traj["north"]
    fig = plt.figure(figsize=(10, 9.5), dpi=110)
    grid = fig.add_gridspec(2, 1, height_ratios=(4.2, 1.0), hspace=0.28)
    ax = fig.add_subplot(grid[0])
    filled = bathymetry.draw(ax, highlight=_isobaths(net))
    fig.colorbar(filled, ax=ax, shrink=0.7, label="depth (m)")

    # lap of every trajectory sample: the lap of the step being run at that time
    steps = {p.step: p for p in net.places.values() if p.role == "step"}
    true_times = list(getattr(report, "true_times", None) or [])
    if len(true_times) != len(report.fired):
        true_times = [f["time"] for f in report.fired]
    changes = [(tt, f["step"] + 1) for f, tt in zip(report.fired, true_times)
               if net.transitions[f["transition"]].role == "arrive"]
    step_at = np.ones(len(t), dtype=int)
    for time, nxt in changes:
        step_at[t >= time] = nxt
    keys = []
    for s in step_at:
        p = steps.get(int(s))
        keys.append(None if p is None or p.lap is None else (p.cycle, p.lap))
    # lap colours; red is left to the highlighted isobaths
    palette = ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink",
               "tab:olive", "tab:cyan", "gold", "navy"]
    colour_of: dict = {}
    start = 0
    for i in range(1, len(t) + 1):
        if i == len(t) or keys[i] != keys[start]:
            k = keys[start]
            if k is None:
                colour, label = "0.45", None
            else:
                if k not in colour_of:
                    colour_of[k] = palette[len(colour_of) % len(palette)]
                colour, label = colour_of[k], f"{k[0]} lap {k[1]}"
            ax.plot(x[start:i + 1], y[start:i + 1], color=colour, lw=1.4, label=label)
            start = i
    for zid, z in mission.zones.items():
        ax.plot(z.east, z.north, marker="s", ms=6, mfc="white", mec="black", zorder=5)
        ax.annotate(zid, (z.east, z.north), xytext=(4, 4), textcoords="offset points",
                    fontsize=8, zorder=6)
    for zone, arrivals in report.arrivals.items():
        for a in arrivals:
            p = steps.get(a["step"])
            k = None if p is None or p.lap is None else (p.cycle, p.lap)
            ax.plot(a["east"], a["north"], "o", ms=5, color=colour_of.get(k, "0.3"),
                    mec="black", mew=0.5, zorder=7)
    ax.plot(x[:1], y[:1], marker="*", ms=12, color="gold", mec="black", zorder=8)
    grounded = getattr(report, "grounded", None)
    if grounded:
        ax.plot(grounded["east"], grounded["north"], marker="X", ms=12, color="red",
                mec="black", zorder=9, label="grounded")
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, lab in zip(handles, labels):
        seen.setdefault(lab, h)
    if seen:
        ax.legend(seen.values(), seen.keys(), loc="upper center", bbox_to_anchor=(0.5, -0.09),
                  ncol=min(5, len(seen)), fontsize=8, frameon=False)
    lap_text = ", ".join(f"{c} x{n}" for c, n in report.laps.items()) or "no lap"
    ax.set_title(title or f"{mission.name}: {net.query}\n{report.status} after "
                 f"{report.sim_time:.0f} s; laps {lap_text}", fontsize=10)

    inset = fig.add_subplot(grid[1])
    if len(t):  # the trajectory's sounder column: the latest reading, on the true time
        inset.plot(t, traj["depth"], lw=0.6, color="navy")
    for f, tt in zip(report.fired, true_times):
        role = net.transitions[f["transition"]].role
        style = {"arrive": ("0.2", "-"), "arm": ("0.5", ":")}.get(role, ("red", "-"))
        inset.axvline(tt, color=style[0], ls=style[1], lw=0.6)
    end = float(t[-1]) if len(t) else report.sim_time
    for fault in getattr(report, "faults", None) or ():
        if fault.kind == "clock":
            inset.axvline(fault.at, color="darkorange", ls="--", lw=0.8)
        else:
            inset.axvspan(fault.at, min(fault.end, end), color="darkorange", alpha=0.18, lw=0)
    for level in _isobaths(net):
        inset.axhline(level, color="#b2182b", lw=0.6, ls="--")
    inset.invert_yaxis()
    inset.set_xlabel("mission time (s)", fontsize=8)
    inset.set_ylabel("echosounder (m)", fontsize=8)
    inset.tick_params(labelsize=7)
    inset.set_title("depth under the vehicle; firings: arrivals solid, armings dotted, "
                    "timeouts and aborts red; isobaths dashed; faults orange", fontsize=8)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return str(path)
