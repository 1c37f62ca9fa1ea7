"""The flight commands: ``simulate``, ``run``, ``replay`` and ``watchdog``.

A validated mission net flown on the simulator, the Folaga (ROS1) or the Riptide (MOOS), or
replayed on a record; and the Folaga's watchdog node, with how ``run`` starts it in a process
of its own (:func:`start_watchdog`). DESIGN sections 7 and 8. Each ``cmd_NAME(args, out)``
returns the exit code and may raise :class:`cli.common.UsageError`.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
import xmlrpc.client
from typing import Optional

from .common import (EXIT_NEGATIVE, EXIT_OK, Progress, Terminated, UsageError, fault_spec, fraction,
                     interrupted_code, max_steps_option, non_negative, pair, positive,
                     print_error, write_plot)
from .loading import folaga_params, load_bathymetry, validated_net

#: s between two observations of the Riptide's run loop (2 Hz): its nets are proved for it.
RIPTIDE_PERIOD = 0.5

__all__ = ["register", "cmd_simulate", "cmd_run", "cmd_replay", "cmd_watchdog",
           "default_journal", "numbered_journal", "choose_journal", "online_set",
           "start_watchdog", "WatchdogProcess"]


def register(sub) -> None:
    """Add simulate, run, replay and watchdog to the parser's subparsers ``sub``."""
    c = sub.add_parser("simulate", help="fly the query's validated net on a simulated vehicle")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    _sim_options(c)
    c.add_argument("--json", action="store_true", help="print the simulation report JSON")
    c.add_argument("--plot", metavar="F.png", help="draw the trajectory over the bathymetry")
    c.add_argument("--log", metavar="F.csv", help="write one CSV row per observation")
    _timeline_option(c)
    _view_options(c, "simulate")
    max_steps_option(c)
    c.set_defaults(run=cmd_simulate)

    c = sub.add_parser("run", help="validate, then run the mission on a vehicle, with a journal")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    c.add_argument("--vehicle", required=True, choices=["sim", "folaga", "riptide"],
                   help="sim: the simulator, as fast as it goes; folaga: the Folaga over ROS1 "
                        "(a rospy node named gozone, ROS parameters in docs/vehicles.md); "
                        "riptide: the Riptide over MOOS (pymoos, else uXMS and uPokeDB)")
    c.add_argument("--journal", metavar="F",
                   help="the journal (default MISSION-NAME.VEHICLE.journal in the current "
                        "folder); never overwritten")
    c.add_argument("--resume", action="store_true", help="continue the run in the journal")
    c.add_argument("--new-journal", action="store_true",
                   help="when the journal holds a run already, start the next free numbered "
                        "one beside it (MISSION-NAME.VEHICLE.2.journal, ...)")
    c.add_argument("--pace", type=non_negative, metavar="X",
                   help="sim: X simulated seconds per wall-clock second (default: flat out)")
    c.add_argument("--moos", metavar="F.moos", help="riptide: the MOOS community's .moos file")
    c.add_argument("--moos-host", default="localhost", metavar="HOST",
                   help="riptide: MOOSDB host (default localhost)")
    c.add_argument("--moos-port", type=int, default=9000, metavar="PORT",
                   help="riptide: MOOSDB port (default 9000)")
    c.add_argument("--no-watchdog", action="store_true",
                   help="folaga: do not start the watchdog node (gozone watchdog) that zeroes "
                        "the thrust when this run dies")
    _sim_options(c)
    _timeline_option(c)
    _view_options(c, "run")
    c.add_argument("--json", action="store_true", help="print the run report JSON")
    max_steps_option(c)
    c.set_defaults(run=cmd_run)

    c = sub.add_parser("replay", help="what the supervisor decides on a recorded ROS1 bag")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    c.add_argument("bag", metavar="BAG")
    c.add_argument("--tolerance", type=non_negative, default=1.0, metavar="S",
                   help="seconds a firing may differ from the recorded one (default 1)")
    for name, default in (("echosounder", "/sensor_echosounder"), ("heading", "/sensor_heading"),
                          ("manual", "/manual_control"), ("state", "/gozone/state"),
                          ("observation", "/gozone/observation")):
        c.add_argument(f"--{name}-topic", default=default, metavar="TOPIC",
                       help=f"default {default}")
    c.add_argument("--mcap", metavar="F.mcap", help="write the replay's MCAP log")
    _timeline_option(c)
    c.add_argument("--json", action="store_true", help="print the replay report JSON")
    c.set_defaults(run=cmd_replay)

    c = sub.add_parser(
        "watchdog", help="Folaga watchdog node: zero the thrust when /gozone/state falls silent",
        description="A rospy node (gozone_watchdog) that publishes 0 on /aww_forward and "
                    "/aww_turn (and the dive pumps' surface command) when /gozone/state falls "
                    "silent, and keeps them at 0 until it comes back. `gozone run --vehicle "
                    "folaga` starts one unless --no-watchdog. ROS parameters in "
                    "docs/vehicles.md.")
    c.add_argument("--timeout", type=positive, metavar="S",
                   help="seconds of silence before zeroing (default ~timeout, else 2)")
    c.add_argument("--rate", type=positive, metavar="HZ",
                   help="re-publication rate while tripped (default ~rate, else 10)")
    c.set_defaults(run=cmd_watchdog)


def _timeline_option(c) -> None:
    c.add_argument("--timeline", metavar="F.png",
                   help="draw the firings as a timeline: the steps as bars against mission "
                        "time, arrivals, armings and the abort marked, faults shaded (PNG, "
                        "SVG, PDF by the extension)")


def write_timeline(args, net, firings, **kwargs) -> Optional[str]:
    """With ``--timeline F``: draw ``firings`` ((mission time, transition id)) there; the
    path, or None without the option."""
    path = getattr(args, "timeline", None)
    if not path:
        return None
    from gozone_runtime.timeline import plot_timeline
    try:
        return plot_timeline(path, net, firings, **kwargs)
    except OSError as exc:
        raise UsageError(f"{path}: cannot write the timeline: {exc.strerror or exc}") from None


def _simulation_timeline(args, net, report) -> Optional[str]:
    from gozone_runtime.timeline import simulation_firings
    return write_timeline(args, net, simulation_firings(report), end=report.sim_time,
                          faults=report.faults, status=report.status, cause=report.cause,
                          ended_at=(report.grounded or {}).get("t"))


def _sim_options(c) -> None:
    c.add_argument("--bathymetry", metavar="F",
                   help="point file, NetCDF or GeoTIFF grid (default: the mission's)")
    c.add_argument("--kriging", choices=["ordinary"],
                   help="grid a point file by ordinary kriging (pykrige) instead of the "
                        "linear interpolation")
    c.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    c.add_argument("--noise", type=non_negative, default=0.02, metavar="S",
                   help="echosounder noise, metres (default 0.02)")
    c.add_argument("--dropout", type=fraction, default=0.0, metavar="P",
                   help="probability of a missing reading")
    c.add_argument("--spikes", type=fraction, default=0.0, metavar="P",
                   help="probability of a spike reading")
    c.add_argument("--current", type=pair, metavar="E,N",
                   help="constant current, m/s east and north (default 0,0)")
    c.add_argument("--current-speed", type=non_negative, metavar="S",
                   help="the current as campaign names it: S m/s, flowing to --current-dir "
                        "(instead of --current)")
    c.add_argument("--current-dir", type=float, metavar="DEG",
                   help="direction the current flows to, nautical degrees (with "
                        "--current-speed; default 0)")
    c.add_argument("--offset", type=pair, default=(0.0, 0.0), metavar="E,N",
                   help="start this many metres east, north of the start zone")
    c.add_argument("--model", choices=["kinematic", "folaga"], default="kinematic",
                   help="vehicle model (default kinematic)")
    c.add_argument("--params", metavar="F.yaml",
                   help="the Folaga's parameters for --model folaga (from gozone identify)")
    c.add_argument("--fault", action="append", type=fault_spec, default=[],
                   metavar="KIND@T[+D]",
                   help="inject a fault (repeatable): echosounder@T[+D], compass@T[+D], "
                        "freeze@T[+D] (no readings, or the last one again, from T s for D s "
                        "or for ever), clock@T:S (the vehicle's clock jumps by S s), "
                        "clock@T:stop (it stops), echosounder-bias@T:B (readings B m deeper "
                        "than the truth, negative shallower), compass-bias@T:D (degrees)")


def current_vector(args) -> tuple:
    """The current (east, north) m/s, from ``--current E,N`` or ``--current-speed S
    --current-dir D`` (campaign's names)."""
    polar = args.current_speed is not None or args.current_dir is not None
    if polar and args.current is not None:
        raise UsageError("give the current as --current E,N or as --current-speed and "
                         "--current-dir, not both")
    if not polar:
        return args.current or (0.0, 0.0)
    if not math.isfinite(args.current_dir or 0.0):
        raise UsageError(f"--current-dir: expected a finite number, got {args.current_dir}")
    speed, a = args.current_speed or 0.0, math.radians(args.current_dir or 0.0)
    return (speed * math.sin(a), speed * math.cos(a))


def _simulation(args, out, journal=None, resume=False, pace=None):
    from gozone_runtime.simulate import SimOptions, simulate

    from gozone_runtime.simulate import SIM_PERIOD

    current = current_vector(args)  # a bad pair of options said before the planning
    found = validated_net(args, out, observe_period=SIM_PERIOD)
    if found is None:
        return None
    mission, plan, net = found
    bathy = load_bathymetry(args, mission)
    options = SimOptions(model=args.model, seed=args.seed, noise=args.noise,
                         dropout=args.dropout, spikes=args.spikes, current=current,
                         offset=args.offset, faults=tuple(args.fault),
                         params=folaga_params(args))
    z = mission.zones[plan.start]
    mcap = getattr(args, "mcap", None)
    if mcap is None and journal is not None:  # run: always a log beside the journal
        from gozone_runtime.view import mcap_beside
        mcap = mcap_beside(journal, resume)
    view = _open_view(args, out, mission, plan, net, bathy, mcap, options.seed,
                      sim_options=options)
    if view is not None and view.live is not None and pace is None:
        pace = 1.0  # watched live: real time unless --realtime says otherwise
    report = None
    try:
        where = None if resume else online_set(args, mission, plan)
        report = simulate(net, (z.east, z.north), bathy, options, journal=journal,
                          resume=resume, log_path=getattr(args, "log", None), pace=pace,
                          telemetry=view, where=where)
    except BaseException:
        if view is not None:
            _close_view(args, view, None)
            _linger(args, view, ended=False)
        raise
    if view is not None:
        _close_view(args, view, report)
    report.mcap, report.view = mcap, view
    return mission, net, bathy, report


def online_set(args, mission, plan):
    """The set of possible positions the supervisor keeps on line
    (:class:`gozone_runtime.where.PossiblePositions`) on ``--bathymetry`` or the mission's
    own; None without one (the supervisor then runs without the plausibility check)."""
    if getattr(args, "bathymetry", None) is None and (
            mission.bathymetry is None or not os.path.exists(mission.bathymetry)):
        return None
    from gozone_runtime.where import PossiblePositions
    return PossiblePositions.of_mission(mission, plan, load_bathymetry(args, mission))


def _print_simulation(out, report, extra=()):
    d = report.to_dict()
    pace = f", {d['speedup']:.0f}x real time" if d["speedup"] else ""
    ended = report.ended_at if report.ended_at is not None else report.sim_time
    out.text(f"{report.status} after {ended:.1f} s of mission time "
             f"({report.wall_time:.2f} s wall{pace}), {len(report.fired)} firings"
             + (f"; cause: {report.cause}" if report.cause else ""))
    if report.rest:
        r = report.rest
        out.text(f"at rest at the surface at ({r['east']:.1f}, {r['north']:.1f}) m, "
                 f"{r['t'] - ended:.1f} s after the stop")
    if report.grounded:
        g = report.grounded
        out.text(f"grounded at ({g['east']:.1f}, {g['north']:.1f}) m, {g['t']:.1f} s into the "
                 f"run: land (depth {g['depth']:.2f} m)")
    if report.faults:
        out.text("faults injected: " + " ".join(f.text() for f in report.faults))
    out.text("laps: " + (", ".join(f"{c} {n}" for c, n in report.laps.items()) or "none"))
    out.text("arrivals (east, north) and spread lap over lap:")
    for zone, arr in report.arrivals.items():
        pos = " ".join(f"({a['east']:.1f}, {a['north']:.1f})" for a in arr)
        spread = " ".join(f"{s:.1f}" for s in report.spread.get(zone, [])) or "-"
        out.text(f"  {zone:<10} {pos}   spread m: {spread}")
    for e in report.events:
        at = "?" if e["t"] is None else f"{e['t']:.1f}"
        out.text(f"event at {at} s: {e['kind']}: {e['message']}")
    for line in extra:
        out.text(line)


def cmd_simulate(args, out) -> int:
    from gozone_runtime.plot import plot_simulation

    found = _simulation(args, out, pace=args.realtime)
    if found is None:
        return EXIT_NEGATIVE
    mission, net, bathy, report = found
    extra = []
    if args.plot:
        write_plot(args.plot, plot_simulation, mission, net, bathy, report)
        extra.append(f"plot: {args.plot}")
    timeline = _simulation_timeline(args, net, report)
    if timeline:
        extra.append(f"timeline: {timeline}")
    if args.log:
        extra.append(f"log: {args.log}")
    if args.mcap:
        extra.append(f"mcap: {args.mcap}")
    if args.json:
        d = report.to_dict()
        if args.mcap:
            d["mcap"] = args.mcap
        if timeline:
            d["timeline"] = timeline
        out.json(d)
    else:
        _print_simulation(out, report, extra)
    _linger(args, report.view)
    return EXIT_OK if report.status == "done" else EXIT_NEGATIVE


def default_journal(mission_path: str, vehicle: str) -> str:
    """``MISSION-NAME.VEHICLE.journal`` in the current folder: a sim run and a Folaga run of
    the same mission keep separate journals."""
    return f"{os.path.splitext(os.path.basename(mission_path))[0]}.{vehicle}.journal"


def numbered_journal(path: str) -> str:
    """The first free ``STEM.N.EXT`` beside ``path`` (N from 2): ``ty_colo.sim.journal`` gives
    ``ty_colo.sim.2.journal``, ``run.jsonl`` gives ``run.2.jsonl``."""
    folder, name = os.path.split(path)
    stem, ext = os.path.splitext(name)
    if not ext and stem.startswith("."):  # ".journal": the name is its extension
        stem, ext = "", stem
    n = 2
    while True:
        candidate = os.path.join(folder, f"{stem}.{n}{ext}" if stem else f"{n}{ext}")
        if not os.path.exists(candidate):
            return candidate
        n += 1


def choose_journal(args) -> str:
    """The journal this run writes, never one that holds a run already.

    Raises
    ------
    UsageError
        ``--resume`` without a journal, or a journal already there without ``--resume`` or
        ``--new-journal`` (a forgotten ``--resume`` must not wipe the run it would continue).
    """
    journal = args.journal or default_journal(args.mission, args.vehicle)
    if args.resume:
        if args.new_journal:
            raise UsageError("--resume continues a journal, --new-journal starts one: not both")
        if not os.path.exists(journal):
            raise UsageError(f"{journal}: no journal to resume")
        return journal
    if os.path.exists(journal) and os.path.getsize(journal) > 0:
        fresh = numbered_journal(journal)
        if args.new_journal:
            return fresh
        raise UsageError(f"{journal}: a journal is already there: --resume continues its run, "
                         f"--new-journal starts {fresh} beside it")
    return journal


def resume_command(args, journal: str) -> str:
    """The command line that continues this run from ``journal``."""
    import shlex

    words, argv, i = [], list(getattr(args, "argv", None) or []), 0
    while i < len(argv):
        a = argv[i]
        if a in ("--new-journal", "--resume") or a.startswith("--journal="):
            pass
        elif a == "--journal":
            i += 1
        else:
            words.append(a)
        i += 1
    if not words:  # called without the typed words (a test's own args)
        words = ["run", args.mission, args.query, "--vehicle", args.vehicle]
    return shlex.join(["gozone", *words, "--journal", journal, "--resume"])


def cmd_run(args, out) -> int:
    journal = choose_journal(args)
    try:
        if args.vehicle == "folaga":
            return _run_folaga(args, out, journal)
        if args.vehicle == "riptide":
            return _run_riptide(args, out, journal)
        return _run_sim(args, out, journal)
    except KeyboardInterrupt as exc:
        if os.path.exists(journal) and os.path.getsize(journal) > 0:
            sys.stderr.write(f"gozone: interrupted; the journal is {journal}; to continue the "
                             f"run: {resume_command(args, journal)}\n")
        else:
            sys.stderr.write("gozone: interrupted before the run started (no journal written)\n")
        return interrupted_code(exc)


def _run_sim(args, out, journal) -> int:
    previous_term = _sigterm_interrupts()
    try:
        found = _simulation(args, out, journal=journal, resume=args.resume,
                            pace=args.realtime or args.pace or None)
    finally:
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
    if found is None:
        return EXIT_NEGATIVE
    report = found[3]
    timeline = _simulation_timeline(args, found[1], report)
    if args.json:
        d = report.to_dict()
        d["journal"] = journal
        d["mcap"] = report.mcap
        if timeline:
            d["timeline"] = timeline
        out.json(d)
    else:
        _print_simulation(out, report, [f"journal: {journal}", f"mcap: {report.mcap}"]
                          + ([f"timeline: {timeline}"] if timeline else []))
    _linger(args, report.view)
    return EXIT_OK if report.status == "done" else EXIT_NEGATIVE


def _sigterm_interrupts():
    """Make SIGTERM raise :class:`cli.common.Terminated` (a KeyboardInterrupt); returns the
    previous handler (None when this is not the main thread, where handlers cannot be set)."""
    def interrupt(signum, frame):
        raise Terminated
    try:
        return signal.signal(signal.SIGTERM, interrupt)
    except ValueError:
        return None


def _run_folaga(args, out, journal) -> int:
    """``gozone run --vehicle folaga``: the validated net flies the Folaga over ROS1.

    A rospy node named ``gozone`` runs the adapter (:class:`vehicles.folaga.FolagaROS`) with the
    mission's origin and ``safety.sensor_timeout``; the run loop paces itself on ROS time
    (``advance=adapter.wait``), so a simulated ``/clock`` under ``/use_sim_time`` works too. The
    adapter's echosounder and compass events go into the journal with the supervisor's. Unless
    ``--no-watchdog``, ``gozone watchdog`` is started first (once the master answers), in a
    session of its own (it outlives this process); the Folaga is not commanded before it is
    up, and it is stopped after the adapter has stopped the Folaga.
    """
    from vehicles.folaga import FolagaConfigError, FolagaError, FolagaROS, import_ros

    from gozone_runtime.loop import run as run_loop
    from gozone_runtime.supervisor import Supervisor

    try:
        rospy = import_ros().rospy
        import rosgraph
    except (FolagaError, ImportError) as exc:
        raise UsageError(str(exc)) from None
    if not rosgraph.is_master_online():
        raise UsageError(f"no ROS master at {rosgraph.get_master_uri()}: start roscore (or the "
                         "Folaga's launch file) first, or set ROS_MASTER_URI")
    # The watchdog comes up while the mission is planned and validated (both take a moment).
    watchdog = None if args.no_watchdog else start_watchdog(journal + ".watchdog.log")
    try:
        found = validated_net(args, out)
    except BaseException:
        if watchdog is not None:
            watchdog.stop()
        raise
    if found is None:
        if watchdog is not None:
            watchdog.stop()
        return EXIT_NEGATIVE
    mission, plan, net = found
    vehicle = sup = view = result = None
    # SIGTERM (systemd, roslaunch's escalation, kill) stops like Ctrl-C: through the `finally`
    # below, which stops the thrust, and `gozone: interrupted`.
    previous_term = _sigterm_interrupts()
    try:
        # the log and the live view first: the bathymetry and the proof's sets take a moment
        view = _vehicle_view(args, out, mission, plan, net, journal)
        rospy.init_node("gozone", disable_signals=True)
        try:
            settings = None
            if getattr(args, "params", None):
                from vehicles.folaga_model import read_parameter_file
                settings = read_parameter_file(args.params).adapter_settings()
            vehicle = FolagaROS(origin=mission.origin,
                                sensor_timeout=mission.safety.sensor_timeout,
                                settings=settings)
            with Progress("run", quiet=args.json) as progress:  # a start-up wait can take a while
                if watchdog is not None:  # up before the first command, or no run
                    progress.say("waiting for the watchdog node")
                    watchdog.wait_up()
                progress.say("waiting for the Folaga: ROS time, its compass, its echosounder")
                vehicle.wait_ready()
        except (FolagaConfigError, FolagaError, RuntimeError) as exc:
            raise UsageError(str(exc)) from None
        # the compass is watched too: a silent one aborts (compass_lost)
        sup = (Supervisor.resume(journal, expect=net) if args.resume
               else Supervisor(net, journal=journal, sensors=("echosounder", "compass"),
                               where=online_set(args, mission, plan)))
        vehicle.set_state_source(lambda: {**sup.state(), "marking": {sup.place: 1}})
        view.attach(sup)
        first: list = []
        forwarded = [0]

        def watch(obs, cmd):
            if not first:
                first.append(obs.t)
            if view is not None:
                view.observe(obs, cmd, sup)
            new = vehicle.events[forwarded[0]:]  # a plain list, only ever appended to
            forwarded[0] += len(new)
            for e in new:
                if e["kind"].startswith(("echosounder", "compass")):
                    sup.report_event(e["t"], e["kind"], e["message"])  # into the journal too

        resumed_from = len(sup.fired) if args.resume else None
        try:
            result = run_loop(sup, vehicle, period=1.0 / vehicle.config.observe_rate,
                              t_max=math.inf, advance=vehicle.wait, on_observation=watch)
        except FolagaError as exc:
            return print_error(out, args.json, f"mission interrupted: {exc} (journal: {journal}; "
                          "--resume continues it)", EXIT_NEGATIVE)
    finally:
        if vehicle is not None:
            vehicle.close()
        if sup is not None:
            sup.close()
        if view is not None:
            _end_vehicle_view(view, result)
        rospy.signal_shutdown("gozone run is over")
        if watchdog is not None:  # the Folaga is stopped: the watchdog has nothing to guard
            watchdog.stop()
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
    code = _report_run(out, args, "folaga", result, sup, first, vehicle.events, resumed_from,
                       journal, own_events=("echosounder", "compass"), mcap=view_log(view),
                       net=net)
    _linger(args, view)
    return code


def _report_run(out, args, name, result, sup, first, vehicle_events, resumed_from, journal,
                own_events=(), mcap=None, net=None) -> int:
    """Print what a run on a real vehicle did (and draw its ``--timeline``); the exit code.

    The vehicle's stamps are its own clock (ROS time, often seconds since 1970): the text
    and the timeline show them as seconds since the run's first observation, and that start
    once."""
    mission_time = result.sim_time - first[0] - sup.paused_total if first else 0.0
    cause = getattr(result, "cause", None)
    t0 = first[0] if first else 0.0
    timeline = None
    if net is not None:
        timeline = write_timeline(args, net, [(f["t"] - t0, f["transition"])
                                              for f in result.fired if f["t"] is not None],
                                  end=result.sim_time - t0 if first else None,
                                  status=result.status, cause=cause)
    if args.json:
        out.json({"status": result.status, "vehicle": name, "mission_time": mission_time,
                  "paused": sup.paused_total, "wall_time": result.wall_time,
                  "cause": cause, "started": first[0] if first else None,
                  "fired": result.fired, "events": result.events,
                  "vehicle_events": list(vehicle_events), "observations": result.observations,
                  "resumed_from": resumed_from, "journal": journal, "mcap": mcap,
                  **({"timeline": timeline} if timeline else {})})
    else:
        clock = "ROS time" if name == "folaga" else "host clock"
        out.text(f"{result.status} after {mission_time:.1f} s of mission time "
                 f"({sup.paused_total:.1f} s paused, {result.wall_time:.1f} s wall), "
                 f"{len(result.fired)} firings" + (f"; cause: {cause}" if cause else ""))
        out.text(f"times below: seconds since the first observation, at {clock} {t0:.1f}")
        for f in result.fired:
            out.text(f"  {f['t'] - t0:8.1f}  {f['transition']}  (step {f['step']}) -> {f['to']}")
        for e in vehicle_events:
            out.text(f"vehicle at {e['t'] - t0:.1f} s: {e['kind']}: {e['message']}")
        for e in result.events:
            if not e["kind"].startswith(own_events or ("\0",)):
                at = "?" if e["t"] is None else f"{e['t'] - t0:.1f}"
                out.text(f"event at {at} s: {e['kind']}: {e['message']}")
        out.text(f"journal: {journal}")
        if mcap:
            out.text(f"mcap: {mcap}")
        if timeline:
            out.text(f"timeline: {timeline}")
    return EXIT_OK if result.status == "done" else EXIT_NEGATIVE


def _run_riptide(args, out, journal) -> int:
    """``gozone run --vehicle riptide``: the validated net flies the Riptide over MOOS.

    :class:`vehicles.riptide.RiptideBridge` posts DESIRED_HEADING, DESIRED_SPEED and
    DESIRED_DEPTH (re-posted at 2 Hz, inside the Riptide's 3 s motor reset) and reads
    NAV_HEADING, NAV_DEPTH, NAV_ALTITUDE and MOOS_MANUAL_OVERIDE, through pymoos when it
    imports, else one streaming ``uXMS`` and ``uPokeDB``. The loop observes twice a second on
    the host's clock; the supervisor watches the echosounder and the compass (NAV_HEADING),
    the bridge stops the Riptide itself when NAV data goes stale for the mission's
    ``safety.sensor_timeout``. Every bridge event goes into the journal (``riptide_KIND``),
    those of the final stop too.
    """
    import queue

    from vehicles.riptide import RiptideBridge

    from gozone_runtime.loop import run as run_loop
    from gozone_runtime.supervisor import Supervisor

    _check_moos_tools()  # before planning: nothing can fly without them
    found = validated_net(args, out, observe_period=RIPTIDE_PERIOD)
    if found is None:
        return EXIT_NEGATIVE
    mission, plan, net = found
    previous_term = _sigterm_interrupts()
    bridge = sup = view = result = None
    pending: queue.SimpleQueue = queue.SimpleQueue()  # every event, from any thread

    def forward():
        while True:
            try:
                e = pending.get_nowait()
            except queue.Empty:
                return
            detail = ", ".join(f"{k}={v}" for k, v in e.items() if k not in ("t", "kind", "seq"))
            sup.report_event(e["t"], f"riptide_{e['kind']}", detail)

    try:
        view = _vehicle_view(args, out, mission, plan, net, journal)  # before the bridge runs
        try:
            bridge = RiptideBridge.connect(prefer="auto", host=args.moos_host,
                                           port=args.moos_port, moos_file=args.moos,
                                           sensor_timeout=mission.safety.sensor_timeout,
                                           on_event=pending.put)
        except (OSError, ValueError) as exc:
            raise UsageError(f"cannot reach the Riptide's MOOSDB: {exc}") from None
        sup = (Supervisor.resume(journal, expect=net) if args.resume
               else Supervisor(net, journal=journal, sensors=("echosounder", "compass"),
                               where=online_set(args, mission, plan)))
        view.attach(sup)
        first: list = []

        def watch(obs, cmd):
            if not first:
                first.append(obs.t)
            forward()
            if view is not None:
                view.observe(obs, cmd, sup)

        resumed_from = len(sup.fired) if args.resume else None
        result = run_loop(sup, bridge, period=RIPTIDE_PERIOD, t_max=math.inf,
                          advance=bridge.advance,
                          on_observation=watch)
    finally:
        if bridge is not None:
            bridge.close()  # the final stop, posted in full
        if sup is not None:
            forward()
            sup.close()
        if view is not None:
            _end_vehicle_view(view, result)
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
    code = _report_run(out, args, "riptide", result, sup, first,
                       [{"t": e["t"], "kind": e["kind"], "message": ", ".join(
                           f"{k}={v}" for k, v in e.items() if k not in ("t", "kind", "seq"))}
                        for e in bridge.events], resumed_from, journal,
                       own_events=("riptide_",), mcap=view_log(view), net=net)
    _linger(args, view)
    return code


def _check_moos_tools() -> None:
    """Without pymoos the bridge runs ``uXMS`` and ``uPokeDB``: say which is missing, rather
    than let the first launch fail as if the MOOSDB were unreachable."""
    import shutil

    from vehicles.moos import import_pymoos

    try:
        import_pymoos()
        return
    except (ImportError, OSError):
        pass
    missing = [tool for tool in ("uXMS", "uPokeDB") if shutil.which(tool) is None]
    if missing:
        raise UsageError(f"--vehicle riptide needs pymoos (pip install pymoos) or the MOOS tools "
                         f"uXMS and uPokeDB on PATH: {' and '.join(missing)} "
                         f"{'is' if len(missing) == 1 else 'are'} not found (MOOS-IvP's bin "
                         f"folder)")


def cmd_replay(args, out) -> int:
    from gozone_runtime.replay import replay

    found = validated_net(args, out)
    if found is None:
        return EXIT_NEGATIVE
    mission, plan, net = found
    topics = {k: getattr(args, f"{k}_topic") for k in ("echosounder", "heading", "manual",
                                                        "state", "observation")}
    view = _open_view(args, out, mission, plan, net, None, args.mcap, None)
    report = None
    try:
        report = replay(net, args.bag, topics=topics, tolerance=args.tolerance, telemetry=view,
                        where=online_set(args, mission, plan))
    finally:
        if view is not None:
            _close_view(args, view, report)
    t0 = report.start if report.start is not None else 0.0
    timeline = write_timeline(args, net, [(f["time"] - t0, f["transition"])
                                          for f in report.fired if f["time"] is not None],
                              end=None if report.end is None else report.end - t0,
                              status=report.status, cause=report.cause)
    if args.json:
        d = report.to_dict()
        if timeline:
            d["timeline"] = timeline
        out.json(d)
    else:
        span = "" if report.start is None else f" over {report.end - report.start:.1f} s"
        out.text(f"replayed {report.observations} echosounder readings{span}: {report.status}"
                 + (f" ({report.cause})" if report.cause else ""))
        for f in report.fired:
            out.text(f"  {f['time']:10.2f}  {f['transition']}")
        if report.cut:
            out.text(f"the log was {report.cut}: replayed up to its last complete message")
        if report.recorded is None:
            out.text("the bag records no supervisor state to compare with")
        elif not report.differences:
            out.text(f"same firings as recorded ({len(report.recorded)})")
        for d in report.differences:
            out.text(f"difference: {d['message']}")
        if timeline:
            out.text(f"timeline: {timeline}")
    bad = report.differences or report.status == "aborted"
    return EXIT_NEGATIVE if bad else EXIT_OK


# --- the Folaga's watchdog ------------------------------------------------------------------
def cmd_watchdog(args, out) -> int:
    """Run the watchdog until SIGINT/SIGTERM or ROS shuts it down; one line per change on
    stdout (flushed: the run sends it to a log file)."""
    from vehicles.folaga import FolagaError, import_ros
    from vehicles.folaga_watchdog import run_watchdog

    try:
        ros = import_ros()
        import rosgraph
    except (FolagaError, ImportError) as exc:
        raise UsageError(str(exc)) from None
    if not rosgraph.is_master_online():
        raise UsageError(f"no ROS master at {rosgraph.get_master_uri()}: start roscore first, "
                         "or set ROS_MASTER_URI")
    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}

    def log(line: str) -> None:
        out.text(f"gozone watchdog: {line}")
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass

    try:
        run_watchdog(ros, timeout=args.timeout, rate=args.rate, log=log, stop=stop)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        ros.rospy.signal_shutdown("gozone watchdog is over")
    return EXIT_OK


class WatchdogProcess:
    """A ``gozone watchdog`` started by :func:`start_watchdog`: its process and log."""

    def __init__(self, proc: subprocess.Popen, log_path: str):
        self.proc, self.log_path = proc, log_path

    @property
    def pid(self) -> int:
        return self.proc.pid

    def last_line(self) -> str:
        try:
            with open(self.log_path, encoding="utf-8", errors="replace") as f:
                lines = [s.strip() for s in f if s.strip()]
        except OSError:
            return ""
        return lines[-1] if lines else ""

    def wait_up(self, timeout: float = 30.0) -> None:
        """Wait until this very process is registered as the watchdog node and subscribes to
        the state topic (a watchdog left over from a killed run is another pid).

        Raises
        ------
        RuntimeError
            It exited, or did not come up within ``timeout`` wall seconds.
        """
        import rosgraph
        from vehicles.folaga_watchdog import NODE_NAME

        master = rosgraph.Master("/gozone_run")
        node = "/" + NODE_NAME
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the watchdog exited ({self.proc.returncode}): "
                                   f"{self.last_line() or 'no output'} (log {self.log_path})")
            try:
                uri = master.lookupNode(node)
                code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/gozone_run")
                if code == 1 and pid == self.proc.pid:
                    _, subscribers, _ = master.getSystemState()
                    if any(node in nodes for _, nodes in subscribers):
                        return
            except Exception:  # not registered yet (rosgraph.MasterError, socket errors)
                pass
            time.sleep(0.05)
        raise RuntimeError(f"the watchdog did not come up in {timeout:g} s (log "
                           f"{self.log_path}); --no-watchdog runs without it")

    def stop(self, timeout: float = 5.0) -> None:
        """SIGTERM, then SIGKILL: for a run that ended by itself (it has stopped the Folaga)."""
        if self.proc.poll() is not None:
            return
        for sig, wait in ((signal.SIGTERM, timeout), (signal.SIGKILL, 5.0)):
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                return
            try:
                self.proc.wait(wait)
                return
            except subprocess.TimeoutExpired:
                continue


def start_watchdog(log_path: str, env: Optional[dict] = None) -> WatchdogProcess:
    """Start ``gozone watchdog`` in a session of its own (so that it outlives a SIGKILL of the
    run, even one sent to the run's whole process group), its output appended to
    ``log_path``."""
    try:
        log = open(log_path, "ab")
    except OSError as exc:
        raise UsageError(f"{log_path}: cannot write the watchdog's log: "
                         f"{exc.strerror or exc}") from None
    try:
        proc = subprocess.Popen([sys.executable, "-m", "cli", "watchdog"],
                                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                env=dict(os.environ if env is None else env),
                                start_new_session=True, close_fds=True)
    finally:
        log.close()
    return WatchdogProcess(proc, log_path)


# --- the view: MCAP log and live stream (DESIGN section 12) ---------------------------------
def _view_options(c, command: str) -> None:
    if command == "run":
        c.add_argument("--mcap", metavar="F.mcap",
                       help="the MCAP log (default: beside the journal, JOURNAL.mcap)")
    else:
        c.add_argument("--mcap", metavar="F.mcap", help="write the run's MCAP log")
    c.add_argument("--live", type=live_address, metavar="[HOST:]PORT",
                   help="serve the run live: Foxglove WebSocket on PORT, the ground station "
                        "on PORT+1 (host 127.0.0.1 unless named)")
    c.add_argument("--realtime", type=positive, metavar="X",
                   help="sim: fly at X times real time (default: flat out; 1 with --live)")
    c.add_argument("--linger", type=non_negative, default=30.0, metavar="S",
                   help="--live: keep the station up S s after the end (default 30; Ctrl-C "
                        "leaves earlier)")


def _open_view(args, out, mission, plan, net, bathy, mcap, seed, sim_options=None):
    """The run's telemetry with its MCAP log and live server; None when neither is asked."""
    live = getattr(args, "live", None)
    if mcap is None and live is None:
        return None
    from gozone_runtime.live import LiveError
    from gozone_runtime.view import open_view

    options = {k: v for k, v in sorted(vars(args).items()) if k not in ("run", "json")}
    if sim_options is not None:
        from gozone_runtime.simulate import sim_meta
        options["simulation"] = sim_meta(sim_options, bathy)
    try:
        view = open_view(net, plan, mission, mission_path=args.mission, bathymetry=bathy,
                         bathymetry_path=getattr(args, "bathymetry", None) or mission.bathymetry,
                         mcap_path=mcap, live=live, seed=seed, options=options)
    except LiveError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"{mcap}: cannot write the MCAP log: {exc.strerror or exc}") from None
    if view.live is not None:
        print(view.live.banner(), file=sys.stderr if args.json else sys.stdout, flush=True)
    return view


def _close_view(args, view, report) -> None:
    """End the view: the final report to the page, the log closed (the live servers stay up
    until :func:`_linger`)."""
    if report is None:
        view.end("interrupted", "the run stopped before its end")
    else:
        view.end(report.status, report.cause, report.to_dict())


def _linger(args, view, ended: bool = True) -> None:
    """With --live: keep the station up ``--linger`` seconds after the end, for the operator
    to read the final report and fetch the log; then stop the servers."""
    if view is None or view.live is None:
        return
    previous = _sigterm_interrupts() if ended and args.linger > 0 else None
    try:
        sys.stdout.flush()  # the report is out before the wait, whatever ends it
        if ended and args.linger > 0:
            print(f"live: the mission is over; the station stays up {args.linger:g} s "
                  "(Ctrl-C leaves now)", file=sys.stderr if args.json else sys.stdout,
                  flush=True)
            time.sleep(args.linger)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM ends the wait: the exit code is the run's
        pass
    finally:
        view.live.stop()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _vehicle_view(args, out, mission, plan, net, journal):
    """The view of a run on a real vehicle: its MCAP log beside the journal (always), the
    live server with --live; no track (a vehicle does not know where it is). The mission's
    bathymetry, when it has one that loads, is the station's map and the proof's sets."""
    from gozone_runtime.view import mcap_beside

    mcap = getattr(args, "mcap", None) or mcap_beside(journal, args.resume)
    bathy = None
    if getattr(args, "bathymetry", None) or mission.bathymetry:
        try:
            bathy = load_bathymetry(args, mission)
        except (OSError, ValueError, UsageError):  # the run needs no bathymetry: no map
            bathy = None
    view = _open_view(args, out, mission, plan, net, bathy, mcap, None)
    view.log_path = mcap
    return view


def _end_vehicle_view(view, result) -> None:
    if result is None:
        view.end("interrupted", "the run stopped before its end")
    else:
        view.end(result.status, getattr(result, "cause", None),
                 {"status": result.status, "cause": getattr(result, "cause", None),
                  "fired": result.fired, "events": result.events,
                  "observations": result.observations})


def view_log(view):
    """The MCAP log a view writes (None without one)."""
    return getattr(view, "log_path", None)


def live_address(text: str):
    """``--live [HOST:]PORT``."""
    import argparse

    from gozone_runtime.view import parse_live
    try:
        return parse_live(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
