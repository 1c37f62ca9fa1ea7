"""The mission commands: ``check``, ``compile``, ``query``, ``net`` and ``validate``.

From a mission file to its Prolog, its plans and its proved net (DESIGN sections 2 to 6 and 8).
Each ``cmd_NAME(args, out)`` returns the exit code and may raise :class:`cli.common.UsageError`.
"""

from __future__ import annotations

import os

from .common import (DOT_DRAWN, EXIT_LIMIT, EXIT_NEGATIVE, EXIT_OK, Progress, UsageError,
                     max_steps_option, memory_size, positive_int, write_file)
from .loading import plan_and_mission, world_and_plan

__all__ = ["register", "cmd_check", "cmd_compile", "cmd_query", "cmd_net", "cmd_validate"]


def register(sub) -> None:
    """Add check, compile, query, net and validate to the parser's subparsers ``sub``."""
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
    max_steps_option(c)
    c.set_defaults(run=cmd_query)

    c = sub.add_parser("net", help="build the mission net of a query and export it")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    c.add_argument("--pnml", metavar="F", help="write standard PNML (P/T net + gozone tool data)")
    c.add_argument("--tina", metavar="F", help="write TINA .net text with intervals")
    c.add_argument("--dot", metavar="F", help="write Graphviz DOT (F.dot, F.gv), or draw it "
                   "with Graphviz (F.svg, F.pdf, F.png)")
    c.add_argument("--no-faults", action="store_true",
                   help="--dot: leave the fault transitions out, one dashed abort edge per "
                        "step instead (PNML and TINA stay complete)")
    c.add_argument("--json", action="store_true", help="print the net JSON")
    max_steps_option(c)
    c.set_defaults(run=cmd_net)

    c = sub.add_parser("validate", help="prove a mission net sound, or analyse a PNML P/T net",
                       description="Prove the mission net of MISSION's plan for QUERY "
                                   "sound (every run ends in done or a safe abort, no "
                                   "deadlock, every transition can fire), by exploring its "
                                   "state classes, and, with a bathymetry (the mission's or "
                                   "--bathymetry F), the plan safe in the world (--plot F.png "
                                   "draws it); or, with --pnml F instead of MISSION QUERY, "
                                   "analyse a PNML P/T net (deadlocks, bounds, liveness).")
    c.add_argument("mission", metavar="MISSION", nargs="?")
    c.add_argument("query", metavar="QUERY", nargs="?")
    c.add_argument("--pnml", metavar="F", help="analyse this PNML file instead")
    c.add_argument("--bathymetry", metavar="F",
                   help="prove the plan in the world on this bathymetry instead of the "
                        "mission's own (point file, NetCDF or GeoTIFF)")
    c.add_argument("--plot", metavar="F.png",
                   help="draw where the vehicle can be, step by step, over the bathymetry")
    c.add_argument("--max-states", metavar="N", type=positive_int,
                   help="stop after N states (status incomplete, exit 3); default 10^7 for "
                        "--pnml")
    c.add_argument("--max-memory", metavar="SIZE", type=memory_size,
                   help="memory budget of the search, e.g. 2G or 500M (status incomplete, "
                        "exit 3, when reached); default a quarter of the machine's memory")
    c.add_argument("--json", action="store_true", help="print the report JSON")
    max_steps_option(c)
    c.set_defaults(run=cmd_validate)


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
    failed = bool(warnings and args.strict)  # --strict: a warning is a failure, not an "ok"
    if args.json:
        out.json({"status": "warnings" if failed else "ok", "mission": mission.name,
                  "zones": len(mission.zones), "cycles": len(mission.cycles), "legs": n_legs,
                  "transitions": len(mission.transitions), "start": mission.start,
                  "start_reachable_again": graph.start_returns,
                  "unreachable_zones": graph.unreachable_zones,
                  "unreachable_cycles": graph.unreachable_cycles,
                  "dead_ends": graph.dead_ends, "warnings": warnings})
    else:
        verdict = f"{len(warnings)} warning{'s' if len(warnings) != 1 else ''} (--strict)" \
            if failed else "ok"
        out.text(f"{args.mission}: {verdict}: {mission.summary()}")
        for w in warnings:
            out.text(f"{args.mission}: warning: {w}")
    return EXIT_NEGATIVE if failed else EXIT_OK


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
    found = plan_and_mission(args, out)
    if found is None:
        return EXIT_NEGATIVE
    mission, plan = found
    plan, _ = world_and_plan(args, mission, plan)  # every timeout, capped by the bathymetry
    if args.json:
        out.json(plan.to_dict())
    else:
        out.text(plan.table())
    return EXIT_OK


def cmd_net(args, out) -> int:
    from petri.export import dot_text, render_dot, tina_text
    from petri.mission_net import build_mission_net
    from petri.pnml import pnml_string

    if args.no_faults and not args.dot:
        raise UsageError("--no-faults leaves the fault transitions out of the drawing: give "
                         "--dot F too (PNML and TINA always hold them)")
    found = plan_and_mission(args, out)
    if found is None:
        return EXIT_NEGATIVE
    mission, plan = found
    plan, _ = world_and_plan(args, mission, plan)
    net = build_mission_net(plan, mission)
    written = []
    if args.pnml:
        write_file(args.pnml, pnml_string(net.to_ptnet()), "PNML")
        written.append(args.pnml)
    if args.tina:
        write_file(args.tina, tina_text(net), "TINA")
        written.append(args.tina)
    if args.dot:
        dot = dot_text(net, faults=not args.no_faults)
        ext = os.path.splitext(args.dot)[1].lower()
        if ext in DOT_DRAWN:  # the extension says what to write (checked before the work)
            try:
                write_file(args.dot, render_dot(dot, ext[1:]), ext[1:].upper())
            except RuntimeError as exc:
                raise UsageError(str(exc)) from None
        else:
            write_file(args.dot, dot, "DOT")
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
        if args.bathymetry or args.plot:
            raise UsageError("--bathymetry and --plot prove a mission's plan; a PNML net has "
                             "none")
        from petri.explore import DEFAULT_MAX_STATES, default_max_memory
        report = validate_net(read_pnml(args.pnml), args.max_states or DEFAULT_MAX_STATES,
                              max_memory=args.max_memory or default_max_memory())
    else:
        if not (args.mission and args.query):
            raise UsageError("validate needs MISSION and QUERY, or --pnml F")
        found = plan_and_mission(args, out)
        if found is None:
            return EXIT_NEGATIVE
        mission, plan = found
        from petri.explore import default_max_memory
        from petri.world import attach_world, plot_world
        plan, world = world_and_plan(args, mission, plan)
        if args.plot and world is None:
            raise UsageError("--plot draws the proof in the world: give --bathymetry F, or "
                             "`bathymetry: FILE` in the mission")
        net = build_mission_net(plan, mission)
        with Progress("validate", quiet=args.json) as progress:
            progress.say(f"proving the mission net ({len(net.places)} places)")
            report = validate_mission(net, args.max_states,
                                      max_memory=args.max_memory or default_max_memory())
        attach_world(report, world)
        if args.plot:
            from .loading import load_bathymetry
            plot_world(world, load_bathymetry(args, mission), args.plot, plan=plan,
                       zones={z: (v.east, v.north) for z, v in mission.zones.items()})
    if args.json:
        out.json(report.to_dict())
    else:
        out.text(report.text())
    return {"ok": EXIT_OK, "defects": EXIT_NEGATIVE, "incomplete": EXIT_LIMIT}[report.status]
