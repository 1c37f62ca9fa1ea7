"""The survey commands: ``discover`` and ``certify``.

From a bathymetry to stable cycles and a mission (:mod:`discover`), and the interval proof that
a mission's cycles are stable (:mod:`discover.certify`); DESIGN sections 8 and 10.
``cmd_discover`` exits 0 with a mission (or its JSON), 1 when no stable cycle is chosen;
``cmd_certify`` exits 0 when every cycle asked for is certified, 1 when one is not (the first
failing check is named). ``certify -o MISSION_OUT.yaml`` writes a copy of the mission with its
``stability:`` map added or updated.
"""

from __future__ import annotations

import argparse
import math
import os
import re

from .common import (EXIT_INTERNAL, EXIT_NEGATIVE, EXIT_OK, Progress, UsageError,
                     add_executor_options, non_negative, positive, positive_int, write_plot)
from .loading import load_bathymetry

__all__ = ["register", "cmd_discover", "discover", "flies", "cmd_certify", "write_stability"]


def register(sub) -> None:
    """Add discover and certify to the parser's subparsers ``sub``."""
    register_discover(sub)
    register_certify(sub)


_HEADER = "# Written by gozone discover"
# metres between --min-depth and the shallowest isobath: the vehicle detects a crossing a
# little beyond it and turns beyond that (the detector's hysteresis band is 0.1 m)
_SAFETY_MARGIN = 0.2


def _headings(text: str) -> tuple:
    parts = [p.strip() for p in text.split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated headings in degrees, got "
                                         f"{text!r}") from None
    if len(values) < 2 or not all(math.isfinite(v) and 0 <= v < 360 for v in values):
        raise argparse.ArgumentTypeError(f"expected at least 2 headings in [0, 360), got "
                                         f"{text!r}")
    return values


def register_discover(sub) -> None:
    c = sub.add_parser("discover", help="find stable cycles on a bathymetry and write a mission",
                       description="Find the stable cycles of a bathymetry for isobaths and "
                                   "heading lists (or search them), choose cycles that cover "
                                   "an area, join them with transitions, write the mission.")
    c.add_argument("bathymetry", metavar="BATHYMETRY",
                   help="a survey: point file (east north depth), NetCDF or GeoTIFF grid")
    c.add_argument("--isobath", type=positive, nargs="+", action="extend", metavar="D",
                   help="isobath depths, metres (repeatable; default: three round depths "
                        "spread over the water)")
    c.add_argument("--headings", type=_headings, nargs="+", action="extend",
                   metavar="H1,H2,H3[,...]",
                   help="heading lists, nautical degrees (repeatable; default: the lists of "
                        "3 and 4 headings on the --lattice)")
    c.add_argument("--lattice", type=positive, default=45.0, metavar="DEG",
                   help="degrees between the headings of the searched lists, rounded to a "
                        "divisor of 360 (default 45)")
    c.add_argument("--area", metavar="F", help="polygon to cover, GeoJSON or WKT, mission "
                   "metres (default: the whole navigable area)")
    c.add_argument("--swath", type=positive, default=None, metavar="W",
                   help="sensor swath, full width, metres (default: the survey's extent / 65, "
                        "at least 2 grid cells: 20 m on a 1.3 km lake)")
    c.add_argument("--mission", metavar="MISSION.yaml",
                   help="a mission for this vehicle: its speed, safety.min_depth and "
                        "safety.max_duration give the defaults of --speed, --min-depth and "
                        "--max-lap (and the written mission's safety)")
    c.add_argument("--speed", type=positive, default=None, metavar="V",
                   help="cruise speed, m/s (default: the --mission's speed, else 1.0)")
    c.add_argument("--max-lap", type=positive, default=None, metavar="S",
                   help="drop cycles whose lap lasts longer, seconds at --speed (default: the "
                        "--mission's safety.max_duration, else 4 times the survey box's "
                        "perimeter at --speed: a lap of hours on an ocean survey)")
    c.add_argument("--max-cycles", type=positive_int, default=6, metavar="N",
                   help="cycles in the mission at most (default 6)")
    c.add_argument("--min-side", type=non_negative, default=None, metavar="M",
                   help="drop cycles with a side shorter than this, metres (default: 1%% of "
                        "the survey's extent, at least 2 grid cells: 13 m on a 1.3 km lake)")
    c.add_argument("--min-distance", type=non_negative, default=None, metavar="M",
                   help="drop cycles closer than this to a better one (Hausdorff distance "
                        "of the tracks), metres (default: 2%% of the extent, at least 2 "
                        "cells)")
    c.add_argument("--min-capture", type=non_negative, default=None, metavar="M",
                   help="drop cycles whose capture radius is below this, metres (default: "
                        "5%% of the cycle's own shortest side, at least 1 cell)")
    c.add_argument("--min-angle", type=non_negative, default=5.0, metavar="DEG",
                   help="drop cycles with a leg meeting or leaving the isobath at a smaller "
                        "angle, degrees (default 5, above the +/-3 deg heading error a mission's "
                        "safety assumes; every chosen cycle is flown anyway)")
    c.add_argument("--max-lap-factor", type=positive, default=0.9, metavar="K",
                   help="keep cycles whose lap factor is below this (default 0.9)")
    c.add_argument("--min-depth", type=non_negative, default=None, metavar="M",
                   help="shallowest water a leg may cross, the mission's safety.min_depth "
                        "(default: the --mission's, else 0.5)")
    c.add_argument("--smooth", type=non_negative, default=None, metavar="M",
                   help="model the bottom smoothed by a Gaussian of M metres to find the "
                        "cycles, which are then flown over the bottom as it is (default: two "
                        "grid cells; 0: no smoothing)")
    c.add_argument("--kriging", choices=["ordinary"], default=None,
                   help="grid a point file by ordinary kriging (pykrige) instead of linear "
                        "interpolation")
    add_executor_options(c, workers_default="none: the search runs in this process")
    c.add_argument("-o", "--output", metavar="MISSION.yaml", help="write the mission here")
    c.add_argument("--name", metavar="NAME", help="the mission's name (default: from -o or "
                   "the bathymetry's file name)")
    c.add_argument("--plot", metavar="F.png", help="draw the bathymetry, isobaths, cycles, "
                   "capture regions and coverage")
    c.add_argument("--json", action="store_true", help="print the discovery JSON")
    c.set_defaults(run=cmd_discover)


def discover(bathy, *, isobaths, heading_lists=None, lattice=45.0, area=None, swath=None,
             speed=1.0, max_lap=None, max_cycles=6, min_side=None, min_distance=None,
             max_lap_factor=0.9, min_depth=0.5, min_capture=None, min_angle=5.0, smooth=None,
             map=map) -> dict:
    """The whole discovery on a loaded bathymetry; returns the pieces the command reports.

    Lengths left None (``swath``, ``min_side``, ``min_distance``, ``min_capture``) and
    ``max_lap`` (seconds) come from the survey's scale (:class:`discover.scale.SurveyScale`).

    Returns
    -------
    dict
        ``{"candidates": [Cycle], "cycles": [Cycle] (chosen, flown and joined),
        "transitions": [dict], "coverage": dict, "area": geometry, "dropped": [Cycle] (no
        transition joins them), "rejected": [dict] (a record per cycle found and not kept,
        see :func:`discover.search.rejection`), "failed": [(Cycle, why)] (they did not fly),
        "grid": Grid, "scale": SurveyScale, "swath", "max_lap"}``.
    """
    import numpy as np
    import shapely

    from discover.coverage import choose, covered_fraction, footprint, navigable_area
    from discover.lapmap import Grid
    from discover.scale import SurveyScale
    from discover.search import SearchOptions, capture_arcs, rejection, search
    from discover.transitions import connect

    grid = Grid(bathy)
    scale = SurveyScale.of(grid)
    swath = scale.swath if swath is None else float(swath)
    max_lap = scale.max_lap(speed) if max_lap is None else float(max_lap)
    model = grid.smoothed(2.0 * grid.cell if smooth is None else smooth)
    options = SearchOptions(isobaths=list(isobaths), heading_lists=heading_lists,
                            lattice=lattice, min_depth=min_depth, max_lap_factor=max_lap_factor,
                            min_side=min_side, min_distance=min_distance,
                            min_capture=min_capture, min_angle=min_angle, speed=speed,
                            max_lap=max_lap)
    rejected: list = []
    # the model's cycles with their zones where the legs settle on the bottom as it is, and
    # the bottom as it is searched too (see discover.search.search)
    candidates = search(model, options, map=map, rejected=rejected,
                        bottom=grid if model is not grid else None)
    region = area if area is not None else navigable_area(grid, min_depth)
    # choose, then fly each chosen cycle in the project's simulator (supervisor, detector,
    # the Folaga's turns): a cycle the vehicle cannot keep (it drifts onto a shoal, its spread
    # does not shrink) is rejected and the choice made again without it
    failed: list = []
    flown: dict = {}
    while True:
        pool = [c for c in candidates if not any(c is r for r, _ in failed)]
        chosen, coverage = choose(pool, region, swath, max_cycles=max_cycles)
        bad = []
        for c in chosen:
            key = id(c)
            if key not in flown:
                flown[key] = flies(bathy, c, speed=speed, min_depth=min_depth, scale=scale)
            if flown[key] is not None:
                bad.append(c)
        if not bad:
            break
        failed += [(c, flown[id(c)]) for c in bad]
    for c, why in failed:
        rejected.append(rejection(c, "flight", detail=why))
    # the candidates not chosen: why not (the area they would add, or the count reached)
    if chosen:
        union = shapely.union_all([footprint(c, swath) for c in chosen])
    else:
        union = shapely.Polygon()
    total = float(region.area) or 1.0
    for c in pool:
        if any(c is k for k in chosen):
            continue
        gain = footprint(c, swath).intersection(region).difference(union).area / total
        if len(chosen) >= max_cycles:
            rejected.append(rejection(c, "max_cycles", None, max_cycles,
                                      f"--max-cycles {max_cycles} were chosen before it "
                                      f"(it would add {100 * gain:.2g} % of the area)"))
        else:
            rejected.append(rejection(c, "coverage", gain, 0.002,
                                      f"it adds {100 * gain:.2g} % of the area, at most 0.2 % "
                                      f"and under a quarter of its own footprint "
                                      f"({swath:g} m swath)"))
    for k, c in enumerate(chosen, start=1):
        c.id = f"c{k}"
    transitions = connect(grid, chosen, speed=speed, min_depth=min_depth,
                          max_length=scale.transition_length, dt=scale.flight_step(speed))
    # keep the cycles joined to the first one: a mission whose cycles cannot all be reached
    # would not plan `survey all`
    joined = {chosen[0].id} if chosen else set()
    changed = True
    while changed:
        changed = False
        for t in transitions:
            if t["from_cycle"] in joined and t["to_cycle"] not in joined:
                joined.add(t["to_cycle"])
                changed = True
    dropped = [c for c in chosen if c.id not in joined]
    kept = [c for c in chosen if c.id in joined]
    transitions = [t for t in transitions if t["from_cycle"] in joined]
    for c in dropped:
        near = min((float(np.hypot(*(np.asarray(c.bounces)[:, None, :]
                                     - np.asarray(k.bounces)[None, :, :]).T).min())
                    for k in kept), default=None)
        rejected.append(rejection(c, "no_transition", near, scale.transition_length,
                                  "no transition joins it to the other cycles"))
    if dropped:
        coverage = dict(coverage)
        coverage["fraction"] = covered_fraction(kept, region, swath)
        coverage["covered"] = coverage["fraction"] * coverage["area"]
    capture_arcs(model, [c for c in kept if c.found_on != "survey"], min_depth)
    capture_arcs(grid, [c for c in kept if c.found_on == "survey"], min_depth)
    return {"candidates": candidates, "cycles": kept, "transitions": transitions,
            "coverage": coverage, "area": region, "dropped": dropped, "grid": grid,
            "rejected": rejected, "failed": failed, "scale": scale, "swath": swath,
            "max_lap": max_lap}


def flies(bathy, cycle, *, speed: float = 1.0, min_depth: float = 0.5, laps: int = 4,
          seed: int = 0, scale=None) -> "str | None":
    """Fly ``cycle`` for ``laps`` laps in the project's simulator, from its first zone; None
    when it flies and settles, else why not.

    The run is what ``gozone simulate`` does (mission net, supervisor, isobath detector, the
    kinematic Folaga with 2 cm of echosounder noise), with a time step of a twentieth of a
    grid cell (0.1 s at least, :meth:`discover.scale.SurveyScale.flight_step`) so that a lap
    of hours flies in seconds. It settles when the last lap's spread, averaged over the
    zones, is at most the settled spread (5 m, or 2.5 cells on a coarser grid: what the
    echosounder's noise keeps stirring on gentle slopes) or 60 % of the first lap's.
    """
    from discover.lapmap import Grid
    from discover.mission_writer import mission_text
    from discover.scale import SurveyScale
    from petri.mission_net import build_mission_net
    from reasoning import Reasoner, parse_mission

    from gozone_runtime.simulate import SimOptions, simulate

    scale = scale or SurveyScale.of(Grid(bathy))
    dt = scale.flight_step(speed)
    settled_spread = scale.settled_spread
    original = cycle.id
    cycle.id = "c1"
    try:
        mission = parse_mission(mission_text([cycle], [], name="flight", speed=speed,
                                             min_depth=min_depth,
                                             sensor_timeout=scale.sensor_timeout(speed)),
                                "<discover>")
    finally:
        cycle.id = original
    with Reasoner(mission) as reasoner:
        plan = reasoner.query(f"loop c1 {laps} times")
    net = build_mission_net(plan, mission)
    z = mission.zones["c1_1"]
    report = simulate(net, (z.east, z.north), bathy, SimOptions(seed=seed, dt=dt))
    if report.status != "done":
        cause = getattr(report, "cause", None)
        where = f" after {report.sim_time:.0f} s, {report.laps.get('c1', 0)} of {laps} laps"
        tr = report.trajectory.as_arrays() if report.trajectory is not None else None
        if tr is not None and len(tr["east"]):
            where += f", at ({float(tr['east'][-1]):.0f}, {float(tr['north'][-1]):.0f})"
        return f"the simulated vehicle did not finish: {report.status}" + \
            (f" ({cause})" if cause else "") + where
    spreads = [report.spread.get(f"c1_{k + 1}", []) for k in range(len(cycle.bounces))]
    spreads = [s for s in spreads if len(s) >= 2]
    if spreads:
        first = sum(s[0] for s in spreads) / len(spreads)
        last = sum(s[-1] for s in spreads) / len(spreads)
        if not (last <= settled_spread or last <= 0.6 * first):
            return f"its spread does not shrink ({first:.1f} m to {last:.1f} m, mean over " \
                   "the zones)"
    # the capture radius, checked in the same simulator: starts 0.8 r away on two sides
    # must end where the run from the zone ends (within twice its own last spread, and at
    # least 1.2 settled spreads); if not, the radius is halved once, and the cycle rejected
    # if that fails too
    settled = {k: a[-1] for k, a in report.arrivals.items() if a}
    for attempt in range(2):
        r = 0.8 * cycle.capture_radius
        ok = True
        for angle in (45.0, 225.0):
            off = (r * math.sin(math.radians(angle)), r * math.cos(math.radians(angle)))
            other = simulate(net, (z.east, z.north), bathy,
                             SimOptions(seed=seed, offset=off, dt=dt))
            if other.status != "done":
                ok = False
                break
            for k, a in other.arrivals.items():
                if k in settled and a:
                    tol = max(1.2 * settled_spread,
                              2.0 * max(report.spread.get(k, [0.0])[-1:] or [0.0]))
                    if math.hypot(a[-1]["east"] - settled[k]["east"],
                                  a[-1]["north"] - settled[k]["north"]) > tol:
                        ok = False
            if not ok:
                break
        if ok:
            return None
        if attempt == 0:
            cycle.capture_radius *= 0.5
            cycle.capture_radii = tuple(min(v, cycle.capture_radius)
                                        for v in cycle.capture_radii)
    return f"starts within its capture radius ({cycle.capture_radius:.1f} m) do not settle " \
        "on it in the simulator"


def cmd_discover(args, out) -> int:
    from discover.coverage import read_area
    from discover.mission_writer import mission_text, relative_bathymetry, write_mission
    from discover.search import default_isobaths
    from reasoning import load_mission
    from bathymetry import Bathymetry


    if not os.path.exists(args.bathymetry):
        raise UsageError(f"{args.bathymetry}: no such file")
    max_duration = None
    if args.mission is not None:  # the vehicle's settings, where the options leave them
        vehicle = load_mission(args.mission)
        max_duration = vehicle.safety.max_duration
        if args.speed is None:
            args.speed = float(vehicle.speed)
        if args.min_depth is None:
            args.min_depth = float(vehicle.safety.min_depth)
        if args.max_lap is None and max_duration is not None:
            args.max_lap = float(max_duration)
    args.speed = 1.0 if args.speed is None else args.speed
    args.min_depth = 0.5 if args.min_depth is None else args.min_depth
    for d in args.isobath or ():
        if d < args.min_depth + _SAFETY_MARGIN:
            raise UsageError(f"isobath {d:g} m is not at least {_SAFETY_MARGIN:g} m deeper than "
                             f"--min-depth {args.min_depth:g} m: a vehicle overshooting it "
                             "would abort")
    if args.headings:
        from discover.search import why_excluded
        for hl in args.headings:
            why = why_excluded(hl)
            if why:
                raise UsageError(f"--headings {','.join(f'{h:g}' for h in hl)}: {why}")
    if args.lattice > 180:
        raise UsageError(f"--lattice {args.lattice:g}: at most 180 degrees")
    if args.output and os.path.exists(args.output):
        try:
            with open(args.output, encoding="utf-8", errors="replace") as f:
                first = f.readline()
        except OSError as exc:
            raise UsageError(f"{args.output}: cannot read: {exc.strerror or exc}") from None
        if not first.startswith(_HEADER):
            raise UsageError(f"{args.output}: exists and was not written by gozone discover: "
                             "not overwriting it (remove it or choose another -o)")
    area = read_area(args.area) if args.area else None
    if args.scheduler:      # before the bathymetry: a wrong address said within seconds
        from campaign.executor import check_scheduler
        args.scheduler = check_scheduler(args.scheduler)
    bathy = Bathymetry.load(args.bathymetry, kriging=args.kriging)
    isobaths = args.isobath or default_isobaths(bathy, args.min_depth)
    if not isobaths:
        raise UsageError(f"{args.bathymetry}: no water deeper than {args.min_depth:g} m")
    name = args.name or os.path.splitext(os.path.basename(args.output or args.bathymetry))[0]

    def run(mapper):
        return discover(bathy, isobaths=isobaths, heading_lists=args.headings,
                        lattice=args.lattice, area=area, swath=args.swath, speed=args.speed,
                        max_lap=args.max_lap, max_cycles=args.max_cycles, min_side=args.min_side,
                        min_distance=args.min_distance, max_lap_factor=args.max_lap_factor,
                        min_depth=args.min_depth, min_capture=args.min_capture,
                        min_angle=args.min_angle, smooth=args.smooth, map=mapper)

    with Progress("discover", quiet=args.json) as progress:
        progress.say(f"searching stable cycles at {len(isobaths)} isobath(s)")
        if args.scheduler or args.workers:
            from campaign.executor import open_executor_from_args
            progress.say("starting the workers")
            with open_executor_from_args(args) as ex:
                progress.say(f"searching stable cycles at {len(isobaths)} isobath(s)")
                found = run(_counted(ex.map, progress))
        else:
            found = run(_counted(map, progress))
    cycles, transitions, coverage = found["cycles"], found["transitions"], found["coverage"]
    swath = found["swath"]

    written = None
    if args.output and cycles:
        text = mission_text(
            cycles, transitions, name=name, speed=args.speed, min_depth=args.min_depth,
            max_duration=max_duration,
            bathymetry=relative_bathymetry(args.bathymetry, args.output),
            origin=getattr(bathy, "origin", None),
            comment=[f"{_HEADER[2:]} from {os.path.basename(args.bathymetry)}: "
                     f"isobaths {', '.join(f'{d:g}' for d in isobaths)} m, swath "
                     f"{swath:g} m, {len(found['candidates'])} stable cycles found, "
                     f"{len(cycles)} chosen.",
                     "Zones are bounce points; stability: is what discovery measured, not a "
                     "proof (see gozone certify)."])
        try:
            write_mission(args.output, text)
        except OSError as exc:
            raise UsageError(f"{args.output}: cannot write the mission: "
                             f"{exc.strerror or exc}") from None
        try:  # what we write must load: anything else is our bug
            load_mission(args.output)
        except Exception as exc:  # pragma: no cover - a writer bug
            out.text(f"gozone: internal error: the written mission does not load: {exc}")
            return EXIT_INTERNAL
        written = args.output
    if args.plot:
        from discover.plot import plot_discovery
        write_plot(args.plot, plot_discovery, bathy, found, isobaths, swath)

    status = "ok" if cycles else "no_cycles"
    if args.json:
        doc = {"status": status, "cycles": [c.to_dict(args.speed) for c in cycles],
               "transitions": [_transition_dict(t) for t in transitions],
               "coverage": {k: (round(v, 6) if isinstance(v, float) else v)
                            for k, v in coverage.items()},
               "isobaths": list(isobaths), "candidates": len(found["candidates"]),
               "rejected": found["rejected"],
               "limits": _limits(found, args),
               "mission": written}
        if args.plot:
            doc["plot"] = args.plot
        out.json(doc)
    else:
        _print(out, args, found, isobaths, written)
    return EXIT_OK if cycles else EXIT_NEGATIVE


def _transition_dict(t: dict) -> dict:
    return {"from": t["from"], "to": t["to"], "heading": round(t["heading"], 3),
            "elapsed": round(t["elapsed"], 1), "landing": [round(v, 2) for v in t["landing"]],
            "miss": round(t["miss"], 2)}


def _limits(found, args) -> dict:
    """The filters' values this run used (metres, seconds), scaled or given."""
    scale = found["scale"]

    def pick(given, default):
        return round(float(default if given is None else given), 3)

    return {"cell": round(scale.cell, 3), "extent": round(scale.extent, 3),
            "swath": pick(args.swath, found["swath"]),
            "min_side": pick(args.min_side, scale.min_side),
            "min_distance": pick(args.min_distance, scale.min_distance),
            "min_capture": None if args.min_capture is None else float(args.min_capture),
            "max_lap": pick(args.max_lap, found["max_lap"]), "speed": args.speed}


def _reason_counts(rejected) -> str:
    from discover.search import REASONS

    counts: dict = {}
    for r in rejected:
        counts[r["reason"]] = counts.get(r["reason"], 0) + 1
    return ", ".join(f"{n} {reason.replace('_', ' ')}" for reason, n in
                     sorted(counts.items(), key=lambda kv: list(REASONS).index(kv[0])
                            if kv[0] in REASONS else 99))


def _rejected_line(r) -> str:
    heads = ",".join(f"{h:g}" for h in r["headings"])
    value = ""
    if r["value"] is not None and r["limit"] is not None:
        value = f" ({r['value']:.4g} against {r['limit']:.4g})"
    return f"rejected a cycle on {r['isobath']:g} m, headings {heads}: {r['reason']}: " \
        f"{r['detail']}{value}"


def _print(out, args, found, isobaths, written) -> None:
    cycles = found["cycles"]
    cov = found["coverage"]
    lim = _limits(found, args)
    out.text(f"{args.bathymetry}: isobaths {', '.join(f'{d:g}' for d in isobaths)} m: "
             f"{len(found['candidates'])} stable cycles found, {len(cycles)} chosen")
    capture = "5% of its shortest side (along the isobath a cell)" \
        if lim["min_capture"] is None else f"{lim['min_capture']:g} m"
    out.text(f"scale: cell {lim['cell']:g} m, extent {lim['extent']:g} m; min side "
             f"{lim['min_side']:g} m, min distance {lim['min_distance']:g} m, min capture "
             f"{capture}, max lap {lim['max_lap']:g} s at {lim['speed']:g} m/s, "
             f"swath {lim['swath']:g} m")
    rejected = found["rejected"]
    if rejected:
        out.text(f"rejected: {_reason_counts(rejected)}")
    # after the filters, the candidates' fates are worth a line each
    late = [r for r in rejected if r["reason"] in ("flight", "coverage", "no_transition")]
    if not cycles:
        if found["candidates"]:
            out.text(f"none of the {len(found['candidates'])} stable cycles found could be "
                     "used:")
            for r in late + [r for r in rejected if r["reason"] == "max_cycles"]:
                out.text(_rejected_line(r))
        elif rejected:
            out.text("no stable cycle passed the filters: relax the one that rejected most "
                     "(--json lists each cycle, its value and the limit)")
        else:
            out.text("no stable cycle found: try other isobaths (--isobath), heading lists "
                     "(--headings, --lattice)")
        return
    out.text("")
    # a lap's seconds are the perimeter at --speed: a column of their own only when they
    # differ from the perimeter's metres (at 1 m/s they are the same numbers)
    timed = args.speed != 1.0
    out.text("cycle  isobath  headings            lap factor  capture m  perimeter m"
             + (f"  lap s at {args.speed:g} m/s" if timed else ""))
    out.text("-----  -------  ------------------  ----------  ---------  -----------"
             + ("  " + "-" * len(f"lap s at {args.speed:g} m/s") if timed else ""))
    for c in cycles:
        heads = ",".join(f"{h:g}" for h in c.headings)
        lap = f"  {c.period(args.speed):>{len(f'lap s at {args.speed:g} m/s')}.0f}" \
            if timed else ""
        out.text(f"{c.id:<5}  {c.isobath:>7g}  {heads:<18}  {c.lap_factor:>10.3f}  "
                 f"{c.capture_radius:>9.1f}  {c.perimeter:>11.0f}{lap}")
    if not timed:
        out.text("(at --speed 1 m/s a lap takes as many seconds as its perimeter has metres)")
    out.text("(capture m: estimated in the ideal model, instant turns and exact headings; "
             "gozone certify proves a guaranteed radius for stated errors, usually smaller)")
    for c in found["dropped"]:
        out.text(f"dropped {c.id}: no transition joins it to the others")
    for r in late:
        if r["reason"] == "flight":
            out.text(_rejected_line(r))
    out.text("")
    out.text(f"transitions: {len(found['transitions'])}")
    out.text(f"coverage: {100 * cov['fraction']:.1f}% of {cov['area'] / 1e4:.2f} ha "
             f"with a {cov['swath']:g} m swath")
    if written:
        out.text(f"wrote {written}")
    if args.plot:
        out.text(f"plot: {args.plot}")


# --- certify ----------------------------------------------------------------------------------
def _heading_error(text: str) -> float:
    v = non_negative(text)
    if v >= 45.0:
        raise argparse.ArgumentTypeError(f"expected degrees below 45, got {text}")
    return v


# what a certificate is about, said with every one (discover/certify.py's module says more)
_SCOPE = ("the compass bias within --heading-error and the depth offset within --depth-error "
          "each constant along a leg (not varying within it), the ping phase and the turn's "
          "end anywhere within their bounds")
_MODEL = ("model: the vehicle gozone simulate flies (--vehicle kinematic, the default): legs "
          "at the mission speed, each begun by the turn onto it at --turn-rate (10 deg/s) on "
          "its arc, each crossing confirmed by detection.confirm pings at --ping-rate (5 Hz), "
          "so the vehicle arrives and turns past the crossing; elapsed_as legs last what the "
          "copied leg took on the first lap flown from the mission's zones; over the gridded "
          "bottom")


def register_certify(sub) -> None:
    c = sub.add_parser(
        "certify", help="prove that cycles are contractions (interval arithmetic, codac)",
        description="Prove, for every compass bias within --heading-error and every depth "
                    "offset within --depth-error of the bathymetry, each constant along a leg "
                    "(not varying within it), that each cycle's lap map is a contraction on a "
                    "region around its fixed point. The " + _MODEL + ". The lap factor "
                    "reported is signed (negative: an error changes side each lap); the "
                    "certified bounces are the vehicle's arrivals (where it turns), the "
                    "capture radius is around them, and a settled flight's arrivals lie "
                    "within the settle radius of them. Exit 0: all certified; "
                    "1: one is not (the first failing check is named).")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("cycles", metavar="CYCLE", nargs="*", help="cycles to certify (default all)")
    c.add_argument("--bathymetry", metavar="F", help="the bottom (default: the mission's)")
    c.add_argument("--heading-error", metavar="DEG", type=_heading_error, default=0.0,
                   help="compass bias, constant along each leg, degrees (default 0)")
    c.add_argument("--depth-error", metavar="M", type=non_negative, default=0.0,
                   help="offset of the bottom, constant on each crossing, metres (default 0)")
    c.add_argument("--vehicle", choices=("kinematic", "folaga", "point"), default="kinematic",
                   help="the vehicle certified: kinematic (gozone simulate's, the default: "
                        "turns end within 0.1 s of travel of the arc's end), folaga (simulate "
                        "--model folaga: within 5 s of travel, measured), point (instant turns "
                        "at an ideal crossing, the first certificates' model)")
    c.add_argument("--turn-rate", metavar="DEG/S", type=positive, default=None,
                   help="the vehicle's turn rate (default 10, the simulator's Folaga)")
    c.add_argument("--ping-rate", metavar="HZ", type=positive, default=None,
                   help="the echosounder's pings per second (default 5)")
    c.add_argument("-o", "--output", metavar="MISSION_OUT.yaml",
                   help="write the mission with its stability: map added or updated")
    c.add_argument("--json", action="store_true", help="print one JSON document")
    c.set_defaults(run=cmd_certify)


def cmd_certify(args, out) -> int:
    from reasoning import load_mission


    mission = load_mission(args.mission)
    seen = set()
    for cid in args.cycles:
        if cid not in mission.cycles:
            known = ", ".join(mission.cycles)
            raise UsageError(f"{args.mission}: unknown cycle '{cid}' (cycles: {known})")
        if cid in seen:
            raise UsageError(f"cycle '{cid}' given twice")
        seen.add(cid)
    if args.output is not None and os.path.abspath(args.output) == os.path.abspath(args.mission):
        raise UsageError(f"{args.output}: -o must not overwrite the mission it reads")
    bathy = load_bathymetry(args, mission)  # before codac: a NetCDF reader must load first

    from dataclasses import replace

    from discover.certify import VEHICLES, NotCertifiable, certify_cycle, certify_transitions

    vehicle = VEHICLES[args.vehicle]
    if vehicle.name != "point":
        if args.turn_rate is not None:
            vehicle = replace(vehicle, turn_rate=args.turn_rate)
        if args.ping_rate is not None:
            vehicle = replace(vehicle, ping_rate=args.ping_rate)
    elif args.turn_rate is not None or args.ping_rate is not None:
        raise UsageError("--turn-rate and --ping-rate are for a vehicle that turns: the point "
                         "vehicle turns instantly at an ideal crossing")
    model = vehicle.describe(float(mission.speed), int(mission.detection.confirm))
    results = []
    todo = args.cycles or list(mission.cycles)
    with Progress("certify", quiet=args.json) as progress:
        for k, cid in enumerate(todo):
            progress.say(f"proving cycle {cid}")
            progress.count(k, len(todo), "cycles")
            try:
                results.append(certify_cycle(mission, cid, bathy, args.heading_error,
                                             args.depth_error, vehicle))
            except NotCertifiable as exc:
                raise UsageError(f"{args.mission}: {exc}") from None
    transitions = certify_transitions(mission, results, args.heading_error)
    if args.output is not None:
        write_stability(args.mission, args.output, mission, results, vehicle.name)
    certified = all(r.certified for r in results) and \
        not any(t.landed is False for t in transitions)
    if args.json:
        out.json({"status": "certified" if certified else "not_certified",
                  "heading_error": args.heading_error, "depth_error": args.depth_error,
                  "vehicle": vehicle.name, "model": model, "error_scope": _SCOPE,
                  "cycles": [r.to_dict() for r in results],
                  "transitions": [t.to_dict() for t in transitions]})
    else:
        out.text(f"{mission.name}: heading error {args.heading_error:g} deg, depth error "
                 f"{args.depth_error:g} m, each constant per leg; model: {model}")
        for r in results:
            d = r.to_dict()
            if r.certified:
                lo, hi = d["lap_factor"]
                flips = " (negative: an error changes side each lap)" if hi < 0 else ""
                out.text(f"  {r.id}: certified: lap factor in [{lo:.4g}, {hi:.4g}]{flips}, "
                         f"capture radius {d['capture_radius']:.3g} m (proved) around the "
                         f"certified bounces, contraction <= {d['contraction']:.3g} over "
                         f"+/-{d['section_radius']:.3g} m of the isobath at {r.zone}; once "
                         f"settled the vehicle arrives within {d['settle_radius']:.3g} m of "
                         "them")
                if d["zone_offset"] is not None and d["zone_offset"] > 1e-3:
                    out.text(f"    the certified bounces are up to {d['zone_offset']:.3g} m "
                             "from the mission's zones")
            else:
                out.text(f"  {r.id}: NOT certified: {r.failed}: {r.reason}")
        for t in transitions:
            head = f"  transition {t.source} -> {t.target}"
            if t.landed:
                out.text(f"{head}: {t.reason}")
            elif t.landed is False:
                out.text(f"{head}: NOT certified: {t.reason}")
        unchecked = [t for t in transitions if t.landed is None]
        if unchecked:
            out.text(f"  {len(unchecked)} transition(s) into these cycles not checked (from a "
                     "zone of no cycle certified here, into a cycle not certified, or ending "
                     "on an isobath; --json says which)")
        if args.output is not None:
            out.text(f"wrote {args.output}")
    return EXIT_OK if certified else EXIT_NEGATIVE


# --- writing the stability: map back ---------------------------------------------------------

_TOP_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*:")


def _number(v) -> str:
    return "null" if v is None else repr(float(v))


def write_stability(source: str, target: str, mission, results,
                    vehicle: "str | None" = None) -> None:
    """Copy the mission file ``source`` to ``target`` with its ``stability:`` map updated.

    The rest of the file is kept as written, but for a relative ``bathymetry:`` path, which
    becomes absolute when ``target`` is in another folder (so that the copy still finds it).
    Entries of cycles not certified this time are kept: ``target``'s own, when it exists and
    holds the same cycle (same zones, same legs), else ``source``'s; a cycle that failed gets
    ``certified: false`` (its numbers, from discovery, are kept). A certified cycle's
    ``lap_factor`` is the largest magnitude of its certified (signed) lap factor; its entry
    says what it was certified under, ``vehicle`` (the model's name) and ``errors: {heading,
    depth}`` (degrees, metres, each constant per leg). The result is read back with
    the mission loader.

    Raises
    ------
    UsageError
        ``target`` cannot be written, or the result does not load (a bug).
    """
    from reasoning import load_mission
    from reasoning.mission import CycleStability


    with open(source, encoding="utf-8") as f:
        lines = f.read().splitlines()
    entries = dict(mission.stability)
    # certify run on some cycles only, into a file that holds the others' certificates:
    # those stay, for every cycle whose zones and legs are still the ones certified
    previous = _previous_certificates(target, mission)
    asked = {r.id for r in results}
    for cid, entry in previous.items():
        if cid not in asked:
            entries[cid] = entry
    for r in results:
        if r.certified:  # with what it was certified under: the vehicle, the errors
            entries[r.id] = CycleStability(float(r.to_dict()["lap_factor_magnitude"][1]),
                                           float(r.to_dict()["capture_radius"]), True,
                                           vehicle, float(r.heading_error),
                                           float(r.depth_error))
        else:
            old = entries.get(r.id, CycleStability())
            entries[r.id] = CycleStability(old.lap_factor, old.capture_radius, False)

    def said(s) -> str:
        more = f", vehicle: {s.vehicle}" if s.vehicle is not None else ""
        if s.heading_error is not None or s.depth_error is not None:
            more += (f", errors: {{heading: {_number(s.heading_error)}, depth: "
                     f"{_number(s.depth_error)}}}")
        return more

    block = ["stability:"] + [
        f"  {cid}: {{lap_factor: {_number(s.lap_factor)}, capture_radius: "
        f"{_number(s.capture_radius)}, certified: {'true' if s.certified else 'false'}"
        f"{said(s)}}}"
        for cid, s in entries.items()]
    # the old top-level stability: entry, its indented (or flow) continuation lines
    start = next((i for i, line in enumerate(lines) if _TOP_KEY.match(line)
                  and _TOP_KEY.match(line).group(1) == "stability"), None)
    if start is None:
        while lines and not lines[-1].strip():
            lines.pop()
        lines = lines + block
    else:
        end = start + 1
        last = start
        while end < len(lines):
            text = lines[end]
            if text.strip() and not text.startswith((" ", "\t", "#")):
                break
            if text.startswith((" ", "\t")) and text.strip() and not text.strip().startswith("#"):
                last = end
            end += 1
        lines = lines[:start] + block + lines[last + 1:]
    src_dir = os.path.dirname(os.path.abspath(source))
    dst_dir = os.path.dirname(os.path.abspath(target))
    if mission.bathymetry is not None and src_dir != dst_dir:
        for i, line in enumerate(lines):
            m = re.match(r"^bathymetry\s*:\s*(\S.*?)\s*(#.*)?$", line)
            if m:
                value = m.group(1).strip("'\"")
                if not os.path.isabs(value):  # the copy lives elsewhere: say where it is
                    moved = os.path.normpath(os.path.join(src_dir, value))
                    comment = f"   {m.group(2)}" if m.group(2) else ""
                    lines[i] = f"bathymetry: {_quoted(moved)}{comment}"
                break
    text = "\n".join(lines) + "\n"
    try:
        with open(target, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as exc:
        raise UsageError(f"{target}: cannot write: {exc.strerror or exc}") from None
    try:
        load_mission(target)
    except Exception as exc:  # pragma: no cover - a bug in the edit above
        raise UsageError(f"{target}: the mission written does not load: {exc}") from None


def _cycle_signature(mission, cid: str) -> tuple:
    """What a certificate is about: the cycle's zones where they are and its legs."""
    out = []
    for leg in mission.cycles[cid].legs:
        a, b = mission.zones[leg.source], mission.zones[leg.target]
        out.append((leg.source, round(a.east, 6), round(a.north, 6), leg.target,
                    round(b.east, 6), round(b.north, 6), round(leg.heading, 6),
                    repr(leg.until)))
    return tuple(out)


def _previous_certificates(target: str, mission) -> dict:
    """The stability entries of an existing ``target`` mission for the cycles it shares,
    unchanged, with ``mission`` (empty when there is no such file or it does not load)."""
    from reasoning import load_mission

    if not os.path.exists(target):
        return {}
    try:
        old = load_mission(target)
    except Exception:  # not a mission we can read: nothing of it is kept
        return {}
    return {cid: entry for cid, entry in old.stability.items()
            if cid in mission.cycles and cid in old.cycles
            and _cycle_signature(old, cid) == _cycle_signature(mission, cid)}


def _quoted(path: str) -> str:
    if re.fullmatch(r"[A-Za-z0-9_./+-]+", path):
        return path
    return "'" + path.replace("'", "''") + "'"


def _counted(mapper, progress):
    """``mapper`` (the builtin map or an executor's) that tells ``progress`` how many of the
    search's tasks are done."""
    def counted(fn, items):
        items = list(items)
        total = len(items)
        # the search's first pass finds the cycles, its second measures their capture
        what = "capture tasks" if items and isinstance(items[0], tuple) and len(items[0]) == 3 \
            and getattr(items[0][0], "__name__", "") == "capture_task" else "search tasks"
        progress.count(0, total, what)
        if mapper is map:
            out = []
            for k, item in enumerate(items, 1):
                out.append(fn(item))
                progress.count(k, total, what)
            return out
        import inspect
        try:
            reports = "progress" in inspect.signature(mapper).parameters
        except (TypeError, ValueError):
            reports = False
        if not reports:  # an executor without progress reports: the elapsed time only
            return mapper(fn, items)
        return mapper(fn, items, progress=lambda done, n: progress.count(done, n, what))
    return counted
