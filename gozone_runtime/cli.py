"""The ``gozone`` command line (DESIGN section 8).

Exit codes: 0 success; 1 a negative answer (no route); 2 bad input or usage, with one line
``gozone: error: ...`` on stderr and never a traceback; 3 a resource limit reached; 4 an
internal error (a bug: ``GOZONE_DEBUG=1`` shows its traceback). With ``--json`` exactly one JSON
document is printed on stdout, errors included (``{"status": "error", "error": ...}``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
from typing import Callable, Optional, Sequence

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_NEGATIVE, EXIT_USAGE, EXIT_LIMIT, EXIT_INTERNAL = 0, 1, 2, 3, 4


class UsageError(Exception):
    """Bad command-line usage (exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, no usage dump
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("gozone")
    except Exception:  # pragma: no cover - running from a bare checkout
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="gozone", description="Go-Zone: mission reasoning and supervision for "
                "AUVs that navigate by stable cycles.")
    p.add_argument("--version", action="version", version=f"gozone {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    c = sub.add_parser("check", help="validate a mission file")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("--strict", action="store_true",
                   help="warnings (unreachable zones and cycles, dead ends, a start never "
                        "reached again) make the exit code 1")
    c.add_argument("--json", action="store_true", help="print one JSON document")
    c.set_defaults(run=cmd_check)

    c = sub.add_parser("compile", help="write the mission as standalone Prolog")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("-o", "--output", metavar="FILE.pl", help="write here instead of stdout")
    c.set_defaults(run=cmd_compile)

    c = sub.add_parser("query", help="plan a query")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY", help="e.g. 'loop small_l 2 times then reach b2'")
    c.add_argument("--json", action="store_true", help="print the plan JSON")
    _max_steps_option(c)
    c.set_defaults(run=cmd_query)

    c = sub.add_parser("net", help="build the mission net of a query and export it")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    c.add_argument("--pnml", metavar="F", help="write standard PNML (P/T net + gozone tool data)")
    c.add_argument("--tina", metavar="F", help="write TINA .net text with intervals")
    c.add_argument("--dot", metavar="F", help="write Graphviz DOT (SVG when F ends in .svg)")
    c.add_argument("--json", action="store_true", help="print the net JSON")
    _max_steps_option(c)
    c.set_defaults(run=cmd_net)

    c = sub.add_parser("validate", help="prove a mission net sound, or analyse a PNML P/T net",
                       description="gozone validate MISSION QUERY [--max-states N] "
                                   "[--max-memory SIZE] [--json]  |  gozone validate --pnml F "
                                   "[--max-states N] [--max-memory SIZE] [--json]")
    c.add_argument("mission", metavar="MISSION", nargs="?")
    c.add_argument("query", metavar="QUERY", nargs="?")
    c.add_argument("--pnml", metavar="F", help="analyse this PNML file instead")
    c.add_argument("--max-states", metavar="N", type=_positive_int,
                   help="stop after N states (status incomplete, exit 3); default 10^7 for "
                        "--pnml")
    c.add_argument("--max-memory", metavar="SIZE", type=_memory_size,
                   help="memory budget of the search, e.g. 2G or 500M (status incomplete, "
                        "exit 3, when reached); default a quarter of the machine's memory")
    c.add_argument("--json", action="store_true", help="print the report JSON")
    _max_steps_option(c)
    c.set_defaults(run=cmd_validate)

    c = sub.add_parser("simulate", help="fly the query's validated net on a simulated vehicle")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    _sim_options(c)
    c.add_argument("--json", action="store_true", help="print the simulation report JSON")
    c.add_argument("--plot", metavar="F.png", help="draw the trajectory over the bathymetry")
    c.add_argument("--log", metavar="F.csv", help="write one CSV row per observation")
    _max_steps_option(c)
    c.set_defaults(run=cmd_simulate)

    c = sub.add_parser("run", help="validate, then run the mission on a vehicle, with a journal")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    c.add_argument("--vehicle", required=True, choices=["sim", "folaga", "riptide"],
                   help="sim: the simulator, as fast as it goes; folaga: the Folaga over ROS1 "
                        "(a rospy node named gozone, ROS parameters in docs/vehicles.md); "
                        "riptide: the Riptide over MOOS (pymoos, else uXMS and uPokeDB)")
    c.add_argument("--journal", metavar="F", help="the journal (default MISSION-NAME.journal)")
    c.add_argument("--resume", action="store_true", help="continue the run in the journal")
    c.add_argument("--pace", type=_non_negative, metavar="X",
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
    c.add_argument("--json", action="store_true", help="print the run report JSON")
    _max_steps_option(c)
    c.set_defaults(run=cmd_run)

    c = sub.add_parser("replay", help="what the supervisor decides on a recorded ROS1 bag")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    c.add_argument("bag", metavar="BAG")
    c.add_argument("--tolerance", type=_non_negative, default=1.0, metavar="S",
                   help="seconds a firing may differ from the recorded one (default 1)")
    for name, default in (("echosounder", "/sensor_echosounder"), ("heading", "/sensor_heading"),
                          ("manual", "/manual_control"), ("state", "/gozone/state"),
                          ("observation", "/gozone/observation")):
        c.add_argument(f"--{name}-topic", default=default, metavar="TOPIC",
                       help=f"default {default}")
    c.add_argument("--json", action="store_true", help="print the replay report JSON")
    c.set_defaults(run=cmd_replay)
    # Commands of their own modules (each has ``register(sub)``): discovery and certificates,
    # campaigns and identification, the Folaga watchdog.
    from . import cli_campaign, cli_certify, cli_discover, cli_watchdog
    for module in (cli_discover, cli_certify, cli_campaign, cli_watchdog):
        module.register(sub)
    return p


def _pair(text: str) -> tuple:
    try:
        e, n = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected E,N (two numbers), got {text!r}") from None
    if not (math.isfinite(e) and math.isfinite(n)):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return (e, n)


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1], got {text}")
    return v


def _non_negative(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text}")
    return v


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return v


def _sim_options(c) -> None:
    c.add_argument("--bathymetry", metavar="F",
                   help="point file, NetCDF or GeoTIFF grid (default: the mission's)")
    c.add_argument("--kriging", choices=["ordinary"],
                   help="grid a point file by ordinary kriging (pykrige) instead of the "
                        "linear interpolation")
    c.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    c.add_argument("--noise", type=_non_negative, default=0.02, metavar="S",
                   help="echosounder noise, metres (default 0.02)")
    c.add_argument("--dropout", type=_fraction, default=0.0, metavar="P",
                   help="probability of a missing reading")
    c.add_argument("--spikes", type=_fraction, default=0.0, metavar="P",
                   help="probability of a spike reading")
    c.add_argument("--current", type=_pair, default=(0.0, 0.0), metavar="E,N",
                   help="constant current, m/s east and north")
    c.add_argument("--offset", type=_pair, default=(0.0, 0.0), metavar="E,N",
                   help="start this many metres east, north of the start zone")
    c.add_argument("--model", choices=["kinematic", "folaga"], default="kinematic",
                   help="vehicle model (default kinematic)")
    c.add_argument("--params", metavar="F.yaml",
                   help="the Folaga's parameters for --model folaga (from gozone identify)")
    c.add_argument("--fault", action="append", type=_fault, default=[],
                   metavar="KIND@T[+D]",
                   help="inject a fault (repeatable): echosounder@T[+D], compass@T[+D], "
                        "freeze@T[+D] (no readings, or the last one again, from T s for D s "
                        "or for ever), clock@T:S (the vehicle's clock jumps by S s)")


def _fault(text: str):
    from vehicles.faults import FaultError, parse_fault
    try:
        return parse_fault(text)
    except FaultError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _memory_size(text: str) -> int:
    from petri.explore import parse_memory
    try:
        return parse_memory(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _max_steps_option(c) -> None:
    from reasoning.limits import DEFAULT_MAX_STEPS
    c.add_argument("--max-steps", metavar="N", type=_positive_int, default=DEFAULT_MAX_STEPS,
                   help=f"refuse plans longer than N steps (exit 3); default {DEFAULT_MAX_STEPS}")


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


# --- commands -------------------------------------------------------------------------------
def cmd_check(args, out) -> int:
    from reasoning import load_mission
    from reasoning.analysis import analyse
    from reasoning.engine import PrologMission

    mission = load_mission(args.mission)
    with PrologMission(mission):  # the compiled facts must consult cleanly too
        pass
    graph = analyse(mission)
    warnings = list(mission.warnings) + graph.warnings(mission)
    n_legs = sum(len(c.legs) for c in mission.cycles.values())
    if args.json:
        out.json({"status": "ok", "mission": mission.name, "zones": len(mission.zones),
                  "cycles": len(mission.cycles), "legs": n_legs,
                  "transitions": len(mission.transitions), "start": mission.start,
                  "start_reachable_again": graph.start_returns,
                  "unreachable_zones": graph.unreachable_zones,
                  "unreachable_cycles": graph.unreachable_cycles,
                  "dead_ends": graph.dead_ends, "warnings": warnings})
    else:
        out.text(f"{args.mission}: ok: {mission.summary()}")
        for w in warnings:
            out.text(f"{args.mission}: warning: {w}")
    return EXIT_NEGATIVE if (warnings and args.strict) else EXIT_OK


def cmd_compile(args, out) -> int:
    from reasoning import load_mission
    from reasoning.compiler import compile_mission

    text = compile_mission(load_mission(args.mission))
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as f:
                f.write(text)
        except OSError as exc:
            raise UsageError(f"{args.output}: cannot write: {exc.strerror or exc}") from None
    else:
        out.raw(text)
    return EXIT_OK


def cmd_query(args, out) -> int:
    from reasoning import NoRoute
    from reasoning.cache import open_reasoner

    with open_reasoner(args.mission) as reasoner:  # large missions: the compiled cache
        try:
            plan = reasoner.query(args.query, max_steps=args.max_steps)
        except NoRoute as exc:
            if args.json:
                out.json(exc.to_dict())
            else:
                out.text(exc.reason)
            return EXIT_NEGATIVE
    if args.json:
        out.json(plan.to_dict())
    else:
        out.text(plan.table())
    return EXIT_OK


def _plan_and_mission(args, out):
    """Load the mission and plan the query; (mission, plan), or None after a no-route answer.

    A plan longer than ``args.max_steps`` raises LimitExceeded (exit 3)."""
    from reasoning import NoRoute
    from reasoning.cache import open_reasoner
    from reasoning.limits import DEFAULT_MAX_STEPS

    with open_reasoner(args.mission) as reasoner:  # large missions: the compiled cache
        mission = reasoner.mission
        try:
            return mission, reasoner.query(args.query,
                                           max_steps=getattr(args, "max_steps",
                                                             DEFAULT_MAX_STEPS))
        except NoRoute as exc:
            if args.json:
                out.json(exc.to_dict())
            else:
                out.text(exc.reason)
            return None


def _write(path: str, data, what: str) -> None:
    try:
        mode = "wb" if isinstance(data, bytes) else "w"
        with open(path, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as f:
            f.write(data)
    except OSError as exc:
        raise UsageError(f"{path}: cannot write {what}: {exc.strerror or exc}") from None


def cmd_net(args, out) -> int:
    from petri.export import dot_text, render_svg, tina_text
    from petri.mission_net import build_mission_net
    from petri.pnml import pnml_string

    found = _plan_and_mission(args, out)
    if found is None:
        return EXIT_NEGATIVE
    mission, plan = found
    net = build_mission_net(plan, mission)
    written = []
    if args.pnml:
        _write(args.pnml, pnml_string(net.to_ptnet()), "PNML")
        written.append(args.pnml)
    if args.tina:
        _write(args.tina, tina_text(net), "TINA")
        written.append(args.tina)
    if args.dot:
        dot = dot_text(net)
        if args.dot.lower().endswith(".svg"):
            try:
                _write(args.dot, render_svg(dot), "SVG")
            except RuntimeError as exc:
                raise UsageError(str(exc)) from None
        else:
            _write(args.dot, dot, "DOT")
        written.append(args.dot)
    if args.json:
        out.json(net.to_dict())
    else:
        roles = {}
        for t in net.transitions.values():
            roles[t.role] = roles.get(t.role, 0) + 1
        out.text(f"{net.name}: {len(net.places)} places, {len(net.transitions)} transitions "
                 f"({', '.join(f'{n} {r}' for r, n in roles.items())}) for {len(plan.steps)} "
                 f"plan steps")
        for path in written:
            out.text(f"wrote {path}")
    return EXIT_OK


def cmd_validate(args, out) -> int:
    from petri.mission_net import build_mission_net
    from petri.pnml import read_pnml
    from petri.validate import validate_mission, validate_net

    if args.pnml:
        if args.mission or args.query:
            raise UsageError("give either MISSION QUERY or --pnml F, not both")
        from petri.explore import DEFAULT_MAX_STATES, default_max_memory
        report = validate_net(read_pnml(args.pnml), args.max_states or DEFAULT_MAX_STATES,
                              max_memory=args.max_memory or default_max_memory())
    else:
        if not (args.mission and args.query):
            raise UsageError("validate needs MISSION and QUERY, or --pnml F")
        found = _plan_and_mission(args, out)
        if found is None:
            return EXIT_NEGATIVE
        mission, plan = found
        from petri.explore import default_max_memory
        report = validate_mission(build_mission_net(plan, mission), args.max_states,
                                  max_memory=args.max_memory or default_max_memory())
    if args.json:
        out.json(report.to_dict())
    else:
        out.text(report.text())
    return {"ok": EXIT_OK, "defects": EXIT_NEGATIVE, "incomplete": EXIT_LIMIT}[report.status]


def _validated_net(args, out):
    """Mission, plan, validated net; None (after printing why) for no route or defects."""
    from petri.mission_net import build_mission_net
    from petri.validate import validate_mission

    found = _plan_and_mission(args, out)
    if found is None:
        return None
    mission, plan = found
    net = build_mission_net(plan, mission)
    report = validate_mission(net)
    if report.status != "ok":
        if args.json:
            out.json({"status": "refused", "reason": "the mission net has defects",
                      "validation": report.to_dict()})
        else:
            out.text("refusing to run a mission net with defects:")
            out.text(report.text())
        return None
    return mission, plan, net


def _bathymetry(args, mission):
    from vehicles.bathymetry import Bathymetry

    path = args.bathymetry or mission.bathymetry
    if path is None:
        raise UsageError("no bathymetry: give --bathymetry F, or `bathymetry: FILE` in the "
                         "mission")
    return Bathymetry.load(path, origin=mission.origin, kriging=getattr(args, "kriging", None))


def _folaga_params(args):
    """``--params F``: the Folaga parameters it holds (None without it)."""
    path = getattr(args, "params", None)
    if path is None:
        return None
    if args.model != "folaga":
        raise UsageError("--params is for --model folaga")
    from vehicles.folaga_model import load_params
    return load_params(path)


def _simulation(args, out, journal=None, resume=False, pace=None):
    from .simulate import SimOptions, simulate

    found = _validated_net(args, out)
    if found is None:
        return None
    mission, plan, net = found
    bathy = _bathymetry(args, mission)
    options = SimOptions(model=args.model, seed=args.seed, noise=args.noise,
                         dropout=args.dropout, spikes=args.spikes, current=args.current,
                         offset=args.offset, faults=tuple(args.fault),
                         params=_folaga_params(args))
    z = mission.zones[plan.start]
    report = simulate(net, (z.east, z.north), bathy, options, journal=journal, resume=resume,
                      log_path=getattr(args, "log", None), pace=pace)
    return mission, net, bathy, report


def _print_simulation(out, report, extra=()):
    d = report.to_dict()
    pace = f", {d['speedup']:.0f}x real time" if d["speedup"] else ""
    out.text(f"{report.status} after {report.sim_time:.1f} s of mission time "
             f"({report.wall_time:.2f} s wall{pace}), {len(report.fired)} firings"
             + (f"; cause: {report.cause}" if report.cause else ""))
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
        out.text(f"event at {e['t']:.1f} s: {e['kind']}: {e['message']}")
    for line in extra:
        out.text(line)


def cmd_simulate(args, out) -> int:
    from .plot import plot_simulation

    found = _simulation(args, out)
    if found is None:
        return EXIT_NEGATIVE
    mission, net, bathy, report = found
    extra = []
    if args.plot:
        try:
            plot_simulation(args.plot, mission, net, bathy, report)
        except OSError as exc:
            raise UsageError(f"{args.plot}: cannot write the plot: {exc.strerror or exc}") from None
        extra.append(f"plot: {args.plot}")
    if args.log:
        extra.append(f"log: {args.log}")
    if args.json:
        out.json(report.to_dict())
    else:
        _print_simulation(out, report, extra)
    return EXIT_OK if report.status == "done" else EXIT_NEGATIVE


def cmd_run(args, out) -> int:
    import os as _os
    journal = args.journal or f"{_os.path.splitext(_os.path.basename(args.mission))[0]}.journal"
    if args.resume and not _os.path.exists(journal):
        raise UsageError(f"{journal}: no journal to resume")
    if args.vehicle == "folaga":
        return _run_folaga(args, out, journal)
    if args.vehicle == "riptide":
        return _run_riptide(args, out, journal)
    found = _simulation(args, out, journal=journal, resume=args.resume, pace=args.pace or None)
    if found is None:
        return EXIT_NEGATIVE
    report = found[3]
    if args.json:
        d = report.to_dict()
        d["journal"] = journal
        out.json(d)
    else:
        _print_simulation(out, report, [f"journal: {journal}"])
    return EXIT_OK if report.status == "done" else EXIT_NEGATIVE


def _sigterm_interrupts():
    """Make SIGTERM raise KeyboardInterrupt; returns the previous handler (None when this is
    not the main thread, where handlers cannot be set)."""
    def interrupt(signum, frame):
        raise KeyboardInterrupt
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

    from .cli_watchdog import start_watchdog
    from .loop import run as run_loop
    from .supervisor import Supervisor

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
        found = _validated_net(args, out)
    except BaseException:
        if watchdog is not None:
            watchdog.stop()
        raise
    if found is None:
        if watchdog is not None:
            watchdog.stop()
        return EXIT_NEGATIVE
    mission, plan, net = found
    vehicle = sup = None
    # SIGTERM (systemd, roslaunch's escalation, kill) stops like Ctrl-C: through the `finally`
    # below, which stops the thrust, and `gozone: interrupted`.
    previous_term = _sigterm_interrupts()
    try:
        rospy.init_node("gozone", disable_signals=True)
        try:
            settings = None
            if getattr(args, "params", None):
                from vehicles.folaga_model import read_parameter_file
                settings = read_parameter_file(args.params).adapter_settings()
            vehicle = FolagaROS(origin=mission.origin,
                                sensor_timeout=mission.safety.sensor_timeout,
                                settings=settings)
            if watchdog is not None:  # up before the first command, or no run
                watchdog.wait_up()
            vehicle.wait_ready()
        except (FolagaConfigError, FolagaError, RuntimeError) as exc:
            raise UsageError(str(exc)) from None
        # the compass is watched too: a silent one aborts (compass_lost)
        sup = (Supervisor.resume(journal, expect=net) if args.resume
               else Supervisor(net, journal=journal, sensors=("echosounder", "compass")))
        vehicle.set_state_source(lambda: {**sup.state(), "marking": {sup.place: 1}})
        first: list = []
        forwarded = [0]

        def watch(obs, cmd):
            if not first:
                first.append(obs.t)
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
            return _error(out, args.json, f"mission interrupted: {exc} (journal: {journal}; "
                          "--resume continues it)", EXIT_NEGATIVE)
    finally:
        if vehicle is not None:
            vehicle.close()
        if sup is not None:
            sup.close()
        rospy.signal_shutdown("gozone run is over")
        if watchdog is not None:  # the Folaga is stopped: the watchdog has nothing to guard
            watchdog.stop()
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
    return _report_run(out, args, "folaga", result, sup, first, vehicle.events, resumed_from,
                       journal, own_events=("echosounder", "compass"))


def _report_run(out, args, name, result, sup, first, vehicle_events, resumed_from, journal,
                own_events=()) -> int:
    """Print what a run on a real vehicle did; the exit code."""
    mission_time = result.sim_time - first[0] - sup.paused_total if first else 0.0
    if args.json:
        out.json({"status": result.status, "vehicle": name, "mission_time": mission_time,
                  "paused": sup.paused_total, "wall_time": result.wall_time,
                  "fired": result.fired, "events": result.events,
                  "vehicle_events": list(vehicle_events), "observations": result.observations,
                  "resumed_from": resumed_from, "journal": journal})
    else:
        out.text(f"{result.status} after {mission_time:.1f} s of mission time "
                 f"({sup.paused_total:.1f} s paused, {result.wall_time:.1f} s wall), "
                 f"{len(result.fired)} firings")
        for f in result.fired:
            out.text(f"  {f['t']:.1f}  {f['transition']}  (step {f['step']}) -> {f['to']}")
        for e in vehicle_events:
            out.text(f"vehicle at {e['t']:.1f} s: {e['kind']}: {e['message']}")
        for e in result.events:
            if not e["kind"].startswith(own_events or ("\0",)):
                out.text(f"event at {e['t']:.1f} s: {e['kind']}: {e['message']}")
        out.text(f"journal: {journal}")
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

    from .loop import run as run_loop
    from .supervisor import Supervisor

    found = _validated_net(args, out)
    if found is None:
        return EXIT_NEGATIVE
    mission, _, net = found
    previous_term = _sigterm_interrupts()
    bridge = sup = None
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
        try:
            bridge = RiptideBridge.connect(prefer="auto", host=args.moos_host,
                                           port=args.moos_port, moos_file=args.moos,
                                           sensor_timeout=mission.safety.sensor_timeout,
                                           on_event=pending.put)
        except (OSError, ValueError) as exc:
            raise UsageError(f"cannot reach the Riptide's MOOSDB: {exc}") from None
        sup = (Supervisor.resume(journal, expect=net) if args.resume
               else Supervisor(net, journal=journal, sensors=("echosounder", "compass")))
        first: list = []

        def watch(obs, cmd):
            if not first:
                first.append(obs.t)
            forward()

        resumed_from = len(sup.fired) if args.resume else None
        result = run_loop(sup, bridge, period=0.5, t_max=math.inf, advance=bridge.advance,
                          on_observation=watch)
    finally:
        if bridge is not None:
            bridge.close()  # the final stop, posted in full
        if sup is not None:
            forward()
            sup.close()
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)
    return _report_run(out, args, "riptide", result, sup, first,
                       [{"t": e["t"], "kind": e["kind"], "message": ", ".join(
                           f"{k}={v}" for k, v in e.items() if k not in ("t", "kind", "seq"))}
                        for e in bridge.events], resumed_from, journal,
                       own_events=("riptide_",))


def cmd_replay(args, out) -> int:
    from .replay import replay

    found = _validated_net(args, out)
    if found is None:
        return EXIT_NEGATIVE
    _, _, net = found
    topics = {k: getattr(args, f"{k}_topic") for k in ("echosounder", "heading", "manual",
                                                        "state", "observation")}
    report = replay(net, args.bag, topics=topics, tolerance=args.tolerance)
    if args.json:
        out.json(report.to_dict())
    else:
        span = "" if report.start is None else f" over {report.end - report.start:.1f} s"
        out.text(f"replayed {report.observations} echosounder readings{span}: {report.status}"
                 + (f" ({report.cause})" if report.cause else ""))
        for f in report.fired:
            out.text(f"  {f['time']:10.2f}  {f['transition']}")
        if report.recorded is None:
            out.text("the bag records no supervisor state to compare with")
        elif not report.differences:
            out.text(f"same firings as recorded ({len(report.recorded)})")
        for d in report.differences:
            out.text(f"difference: {d['message']}")
    bad = report.differences or report.status == "aborted"
    return EXIT_NEGATIVE if bad else EXIT_OK


# --- plumbing -------------------------------------------------------------------------------
class _Output:
    """Where a command writes: text for people, or one JSON document."""

    def __init__(self, stream):
        self.stream = stream
        self.json_done = False

    def text(self, line: str) -> None:
        self.stream.write(line + "\n")

    def raw(self, text: str) -> None:
        self.stream.write(text)

    def json(self, doc) -> None:
        if self.json_done:  # pragma: no cover - a command bug
            raise RuntimeError("a second JSON document")
        self.json_done = True
        self.stream.write(json.dumps(doc, indent=2, allow_nan=False) + "\n")


def _error(out: _Output, wants_json: bool, message: str, code: int) -> int:
    message = " ".join(message.split("\n"))
    sys.stderr.write(f"gozone: error: {message}\n")
    if wants_json and not out.json_done:
        out.json({"status": "error", "error": message, "exit": code})
    return code


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it)."""
    from reasoning.errors import GozoneError, LimitExceeded

    argv = list(sys.argv[1:] if argv is None else argv)
    out = _Output(sys.stdout)
    wants_json = "--json" in argv
    try:
        args = build_parser().parse_args(argv)
        run: Optional[Callable] = getattr(args, "run", None)
        if run is None:
            raise UsageError("a command is needed: check, compile, query, net, validate, "
                             "simulate, run, replay, discover, certify, campaign, identify "
                             "or watchdog (see 'gozone --help')")
        code = run(args, out)
    except UsageError as exc:
        code = _error(out, wants_json, str(exc), EXIT_USAGE)
    except LimitExceeded as exc:  # a plan longer than --max-steps
        code = _error(out, wants_json, str(exc), EXIT_LIMIT)
    except GozoneError as exc:
        code = _error(out, wants_json, str(exc), EXIT_USAGE)
    except ValueError as exc:  # the lower layers' input errors: bathymetry, journal
        if type(exc).__name__ not in ("BathymetryError", "JournalError", "BagError",
                                      "FaultError", "ParamsError", "IdentificationError",
                                      "UnrunnableNet", "MissionNetError"):
            if os.environ.get("GOZONE_DEBUG"):
                raise
            code = _error(out, wants_json, f"internal error: ValueError: {exc} "
                          "(GOZONE_DEBUG=1 shows the traceback)", EXIT_INTERNAL)
        else:
            code = _error(out, wants_json, str(exc), EXIT_USAGE)
    except KeyboardInterrupt:
        sys.stderr.write("gozone: interrupted\n")
        code = 130
    except BrokenPipeError:  # `gozone compile m.yaml | head`
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:  # pragma: no cover
            pass
        code = EXIT_OK
    except SystemExit as exc:  # --help and --version
        code = exc.code if isinstance(exc.code, int) else EXIT_OK
    except Exception as exc:  # a bug: still one line, unless debugging
        if os.environ.get("GOZONE_DEBUG"):
            raise
        code = _error(out, wants_json, f"internal error: {type(exc).__name__}: {exc} "
                      "(GOZONE_DEBUG=1 shows the traceback)", EXIT_INTERNAL)
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        pass
    return code


def console() -> None:  # pragma: no cover - entry point wrapper
    sys.exit(main())


if __name__ == "__main__":  # pragma: no cover
    console()
