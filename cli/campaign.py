"""The campaign commands: ``campaign`` and ``identify``.

A mission flown many times under drawn conditions (:mod:`campaign`), and the Folaga model's
parameters fitted to a log (:mod:`vehicles.identify`); DESIGN sections 8 and 11. Each
``cmd_NAME(args, out)`` returns the exit code and may raise :class:`cli.common.UsageError`.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

from .common import (EXIT_INTERNAL, EXIT_NEGATIVE, EXIT_OK, EXIT_TERMINATED, EXIT_USAGE,
                     Progress, Terminated, UsageError, add_executor_options, interrupted_code,
                     pair, positive_int, write_plot)
from .loading import load_bathymetry, validated_net


def _range_type(name: str, lo: float = 0.0, hi=None):
    def parse(text: str):
        from campaign.flights import parse_range
        try:
            return parse_range(text, name, lo, hi)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse


def _models(text: str) -> tuple:
    names = tuple(n for n in text.replace(":", ",").split(",") if n)
    bad = [n for n in names if n not in ("kinematic", "folaga")]
    if not names or bad:
        raise argparse.ArgumentTypeError(f"expected kinematic, folaga or kinematic,folaga, "
                                         f"got {text!r}")
    return names


def _offset(text: str):
    """``--offset``: a vector ``E,N`` as simulate's, or (the old spelling of
    ``--offset-distance``) a distance range ``A:B``; tagged ``("vector", (e, n))`` or
    ``("distance", (a, b))``."""
    if "," in text:
        return ("vector", pair(text))
    return ("distance", _range_type("--offset")(text))


def conditions(args) -> dict:
    """The CampaignSpec fields of the current and the start offset, from either spelling.

    Raises
    ------
    UsageError
        A vector and a polar form of the same condition given together.
    """
    polar_current = args.current_speed is not None or args.current_dir is not None
    if args.current is not None and polar_current:
        raise UsageError("give the current as --current E,N or as --current-speed and "
                         "--current-dir, not both")
    if args.current is not None:
        e, n = args.current
        speed = math.hypot(e, n)
        direction = math.degrees(math.atan2(e, n)) % 360.0 if speed > 0 else 0.0
        current = {"current_speed": (speed, speed), "current_dir": (direction, direction)}
    else:
        current = {"current_speed": args.current_speed or (0.0, 0.0),
                   "current_dir": args.current_dir or (0.0, 360.0)}
    kind, value = args.offset if args.offset is not None else (None, None)
    polar_offset = args.offset_distance is not None or args.offset_bearing is not None
    if kind == "vector":
        if polar_offset:
            raise UsageError("give the start offset as --offset E,N or as --offset-distance "
                             "and --offset-bearing, not both")
        e, n = value
        r = math.hypot(e, n)
        b = math.degrees(math.atan2(e, n)) % 360.0 if r > 0 else 0.0
        offset = {"offset": (r, r), "offset_bearing": (b, b)}
    else:
        if kind == "distance" and args.offset_distance is not None:
            raise UsageError("--offset A:B is the old spelling of --offset-distance A:B: give "
                             "one of them")
        offset = {"offset": value if kind == "distance" else
                  (args.offset_distance or (0.0, 0.0)),
                  "offset_bearing": args.offset_bearing or (0.0, 360.0)}
    return {**current, **offset}


def _fault(text: str):
    from campaign.flights import parse_fault_range
    try:
        return parse_fault_range(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(sub) -> None:
    """Add ``campaign`` and ``identify`` to the ``gozone`` parser's subparsers ``sub``."""

    c = sub.add_parser("campaign", help="fly a mission many times under drawn conditions",
                       description="Fly MISSION's plan for QUERY --runs times, each run under "
                       "conditions drawn from the ranges given (A:B, or one value), and report "
                       "the success probability with its 95% Wilson interval, the statuses "
                       "and their causes, the duration quantiles and the arrival spread.")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("query", metavar="QUERY")
    c.add_argument("--runs", type=positive_int, required=True, metavar="N",
                   help="how many runs to fly")
    c.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    c.add_argument("--bathymetry", metavar="F", help="bathymetry (default: the mission's)")
    c.add_argument("--noise", type=_range_type("--noise"), default=(0.02, 0.02),
                   metavar="A:B", help="echosounder noise, metres (default 0.02)")
    c.add_argument("--dropout", type=_range_type("--dropout", hi=1.0), default=(0.0, 0.0),
                   metavar="A:B", help="probability of a missing reading")
    c.add_argument("--spikes", type=_range_type("--spikes", hi=1.0), default=(0.0, 0.0),
                   metavar="A:B", help="probability of a spike reading")
    # the names simulate uses (--current E,N, --offset E,N) mean what they mean there; the
    # polar forms draw ranges (--offset A:B, a distance, is the old spelling of
    # --offset-distance)
    c.add_argument("--current", type=pair, metavar="E,N",
                   help="a constant current, m/s east and north, as in simulate (instead of "
                        "--current-speed and --current-dir)")
    c.add_argument("--current-speed", type=_range_type("--current-speed"), metavar="A:B",
                   help="current speed, m/s (default 0)")
    c.add_argument("--current-dir", type=_range_type("--current-dir", lo=-360.0, hi=360.0),
                   metavar="A:B",
                   help="direction the current flows to, degrees (default 0:360)")
    c.add_argument("--offset", type=_offset, metavar="E,N",
                   help="start this many metres east, north of the start zone, as in simulate "
                        "(the old form A:B is --offset-distance A:B)")
    c.add_argument("--offset-distance", type=_range_type("--offset-distance"), metavar="A:B",
                   help="start this many metres from the start zone (default 0), at "
                        "--offset-bearing")
    c.add_argument("--offset-bearing", type=_range_type("--offset-bearing", lo=-360.0,
                                                        hi=360.0),
                   metavar="A:B", help="bearing of the start from the start zone, degrees "
                                       "(default 0:360)")
    c.add_argument("--model", type=_models, default=("kinematic",),
                   metavar="kinematic|folaga|kinematic,folaga",
                   help="vehicle model, drawn among those listed (default kinematic)")
    c.add_argument("--params", metavar="F.yaml",
                   help="the Folaga's parameters (from gozone identify) for --model folaga")
    c.add_argument("--fault", type=_fault, action="append", default=[],
                   metavar="KIND@T[+D]", help="inject a fault with T (and D) drawn from "
                   "ranges A:B, e.g. echosounder@100:300+20; repeatable")
    add_executor_options(c)
    c.add_argument("-o", "--output", metavar="RESULTS.csv",
                   help="one row per run (Parquet when the name ends .parquet)")
    c.add_argument("--plot", metavar="F.png",
                   help="draw the outcomes and the tracks of the failed runs")
    c.add_argument("--json", action="store_true", help="print the campaign JSON")
    c.set_defaults(run=cmd_campaign)

    c = sub.add_parser("identify", help="fit the Folaga model's parameters to a log",
                       description="Fit p1, p2, p5 and p6 of the Folaga model (the report's "
                       "equation 3.6) to a CSV log (gozone simulate --log) or a ROS1 bag of "
                       "the Folaga's topics, following the report's protocol (3.7 to 3.11).")
    c.add_argument("log", metavar="LOG", help="a CSV log or a ROS1 .bag")
    c.add_argument("--model", choices=["folaga"], default="folaga")
    c.add_argument("-o", "--output", metavar="PARAMS.yaml", help="write the parameter file")
    c.add_argument("--json", action="store_true", help="print the fit JSON")
    c.set_defaults(run=cmd_identify)


def load_params(path):
    """The Folaga parameters of ``path`` (for ``--params``), as a UsageError when bad."""
    from vehicles.folaga_model import load_params as _load
    return _load(path)


def _setup(args, out):
    """(mission, plan, Setup) or None after printing why the mission cannot fly."""
    from campaign.flights import Setup

    params = None
    if args.params:
        if "folaga" not in args.model:
            raise UsageError("--params is for --model folaga")
        params = load_params(args.params)
    found = validated_net(args, out)
    if found is None:
        return None
    mission, plan, net = found
    bathy = load_bathymetry(args, mission)
    z = mission.zones[plan.start]
    return mission, plan, Setup(net=net, start=(z.east, z.north), bathymetry=bathy,
                                params=params)


def _check_faults(spec) -> None:
    from gozone_runtime.simulate import SimOptions

    if not spec.faults:
        return
    try:
        from vehicles.faults import parse_fault
    except ImportError:
        raise UsageError("--fault: this version of gozone has no fault injection") from None
    if "faults" not in {f.name for f in __import__("dataclasses").fields(SimOptions)}:
        raise UsageError("--fault: this version of gozone's simulator takes no faults")
    for f in spec.faults:  # the extremes parse, so every draw does
        for u in (0.0, 0.999999):
            try:
                parse_fault(f.text(u, u))
            except ValueError as exc:
                raise UsageError(f"--fault {f}: {exc}") from None


def _raise_terminated(signum, frame):
    raise Terminated()


def cmd_campaign(args, out) -> int:
    import signal
    import threading
    import time

    from campaign.executor import SchedulerLost, check_scheduler, open_executor_from_args
    from campaign.flights import CampaignSpec, progress_bar, run_campaign, summarize, write_rows

    spec = CampaignSpec(noise=args.noise, dropout=args.dropout, spikes=args.spikes,
                        models=args.model, faults=tuple(args.fault), **conditions(args))
    _check_faults(spec)
    if args.scheduler:      # before the planning and the bathymetry: said within seconds
        args.scheduler = check_scheduler(args.scheduler)
    found = _setup(args, out)
    if found is None:
        return EXIT_NEGATIVE
    mission, plan, setup = found
    for path in (args.output, args.plot):   # before the runs, not after them
        if path:
            existed = os.path.exists(path)
            try:
                open(path, "a").close()
            except OSError as exc:
                raise UsageError(f"{path}: cannot write: {exc.strerror or exc}") from None
            if not existed:
                os.remove(path)
    if args.output and args.output.lower().endswith(".parquet"):
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise UsageError(f"{args.output}: writing Parquet needs pyarrow (pip install "
                             f"pyarrow), or name a .csv file") from None
    show = None
    ticker = None  # piped or logged: a line every 10 s (the bar is for a terminal)
    if not args.json and sys.stderr.isatty():
        show = progress_bar(sys.stderr)
    elif not args.json and not sys.stderr.isatty():
        ticker = Progress("campaign")
        ticker.say("starting the workers")

        def show(done: int, total: int) -> None:
            ticker.say(f"flying {args.runs} runs")
            ticker.count(done, total, "runs")
        ticker.__enter__()
    started = time.monotonic()
    slots: list = [None] * args.runs      # filled as runs finish: kept if the campaign stops
    workers, where, startup = 0, args.scheduler or "local", None
    stopped = None                        # (why, exit code) of a campaign stopped midway
    in_main = threading.current_thread() is threading.main_thread()
    old_term = signal.signal(signal.SIGTERM, _raise_terminated) if in_main else None
    try:
        with open_executor_from_args(args) as ex:
            startup = time.monotonic() - started
            workers = ex.workers
            where = ex.address if not ex.local else "local"
            run_campaign(setup, spec, args.runs, args.seed, ex, progress=show, rows=slots)
            flying = time.monotonic() - started - startup
    except KeyboardInterrupt as exc:      # Ctrl-C, or SIGTERM as Terminated
        code = interrupted_code(exc)
        stopped = ("terminated (SIGTERM)" if code == EXIT_TERMINATED
                   else "interrupted (SIGINT)", code)
    except SchedulerLost as exc:
        stopped = (f"stopped: the dask scheduler at {exc.address} is gone", EXIT_USAGE)
    finally:
        if ticker is not None:
            ticker.__exit__(None, None, None)
        if in_main:
            signal.signal(signal.SIGTERM, old_term)
    if stopped is not None:
        if show is not None and ticker is None:
            sys.stderr.write("\n")
        # what is written now is all the campaign keeps: not to be cut short by a second signal
        ignored = {k: signal.signal(k, signal.SIG_IGN) for k in (signal.SIGINT, signal.SIGTERM)} \
            if in_main else {}
        try:
            return _partial(args, out, mission, spec, slots, stopped, workers, where,
                            time.monotonic() - started, startup)
        finally:
            for k, h in ignored.items():
                signal.signal(k, h)
    rows = slots
    wall = time.monotonic() - started
    summary = summarize(rows)
    doc = {"status": "ok", "mission": mission.name, "query": args.query, "seed": args.seed,
           "conditions": spec.to_dict(), "workers": workers, "scheduler": where,
           "wall_time": wall, "startup_time": startup,
           "runs_per_second": (args.runs / flying) if flying > 0 else None, **summary}
    extra = []
    if args.output:
        try:
            write_rows(args.output, rows)
        except OSError as exc:
            raise UsageError(f"{args.output}: cannot write: {exc.strerror or exc}") from None
        doc["output"] = args.output
        extra.append(f"rows: {args.output}")
    if args.plot:
        from campaign.plot import plot_campaign
        write_plot(args.plot, plot_campaign, mission, setup, rows, summary)
        doc["plot"] = args.plot
        extra.append(f"plot: {args.plot}")
    errors = summary["statuses"].get("error", 0)
    if args.json:
        out.json(doc)
    else:
        for line in campaign_text(doc):
            out.text(line)
        for line in extra:
            out.text(line)
    if errors:
        sys.stderr.write(f"gozone: error: internal error in {errors} of {args.runs} runs "
                         f"(status error in the rows; GOZONE_DEBUG=1 gozone simulate with a "
                         f"row's conditions shows the traceback)\n")
        return EXIT_INTERNAL
    return EXIT_OK


def _partial(args, out, mission, spec, slots, stopped, workers, where, wall, startup) -> int:
    """A campaign stopped midway: the rows it finished, their summary, both said partial, and
    the exit code of why it stopped."""
    from campaign.flights import summarize, write_rows

    why, code = stopped
    rows = [r for r in slots if r is not None]
    summary = summarize(rows)
    doc = {"status": "partial", "stopped": why, "mission": mission.name, "query": args.query,
           "seed": args.seed, "conditions": spec.to_dict(), "workers": workers,
           "scheduler": where, "wall_time": wall, "startup_time": startup,
           "runs_per_second": None, "runs_planned": args.runs, **summary}
    written = None
    if args.output:       # even with no row: an older file there must not pass for it
        try:
            write_rows(args.output, rows)
            written = args.output
            doc["output"] = args.output
        except OSError as exc:
            sys.stderr.write(f"gozone: error: {args.output}: cannot write the partial rows: "
                             f"{exc.strerror or exc}\n")
    if args.json:
        out.json(doc)
    else:
        for line in campaign_text(doc):
            out.text(line)
        if written:
            out.text(f"rows (partial, {len(rows)} of {args.runs} runs): {written}")
    where_rows = f"; partial rows in {written}" if written else ""
    sys.stderr.write(f"gozone: error: campaign {why} after {len(rows)} of {args.runs} runs: "
                     f"the summary is partial{where_rows}\n")
    return code


def _pct(p) -> str:
    return f"{100 * p:.1f} %"


def campaign_text(doc: dict) -> list:
    """The campaign's answer for people, from its JSON document."""
    lines = []
    n = doc["runs"]
    rate = doc["runs_per_second"]
    if doc["status"] == "partial":
        lines.append(f"campaign {doc['mission']}: PARTIAL, {doc['stopped']}: {n} of "
                     f"{doc['runs_planned']} runs of {doc['query']!r} finished, seed "
                     f"{doc['seed']}, {doc['workers']} worker"
                     f"{'s' if doc['workers'] != 1 else ''} ({doc['scheduler']}), "
                     f"{doc['wall_time']:.1f} s wall")
        if not n:
            return lines
    else:
        lines.append(f"campaign {doc['mission']}: {n} runs of {doc['query']!r}, seed "
                     f"{doc['seed']}, {doc['workers']} worker"
                     f"{'s' if doc['workers'] != 1 else ''} ({doc['scheduler']}), "
                     f"{doc['wall_time']:.1f} s wall, start-up {doc['startup_time']:.1f} s "
                     f"({rate or math.inf:.1f} runs/s)")
    s = doc["success"]
    lo, hi = s["interval"]
    lines.append(f"success: {s['count']}/{n} = {_pct(s['probability'])} "
                 f"(95% Wilson interval {_pct(lo)} to {_pct(hi)})")
    parts = []
    for status, count in sorted(doc["statuses"].items(), key=lambda kv: (kv[0] != "done",
                                                                         -kv[1])):
        causes = doc["causes"].get(status)
        why = ""
        if causes:
            why = " (" + ", ".join(f"{c}: {k}" for c, k in sorted(causes.items(),
                                                                   key=lambda kv: -kv[1])) + ")"
        parts.append(f"{status} {count}{why}")
    lines.append("status: " + "; ".join(parts))
    for key, label in (("done", "duration of the missions done, s"),):
        q = doc["duration"][key]
        if q:
            lines.append(f"{label}: min {q['min']:.1f}, 5% {q['p05']:.1f}, median "
                         f"{q['median']:.1f}, 95% {q['p95']:.1f}, max {q['max']:.1f}")
    if doc["spread"]:
        lines.append("arrival spread per zone (last arrival of each run around their mean; "
                     "last lap over lap):")
        lines.append(f"  {'zone':<10} {'runs':>5} {'rms m':>7} {'95% m':>7} {'lap m':>7}")
        for zone, d in doc["spread"].items():
            lap = "-" if d["lap_spread_median"] is None else f"{d['lap_spread_median']:.1f}"
            lines.append(f"  {zone:<10} {d['runs']:>5} {d['rms']:>7.1f} {d['p95']:>7.1f} "
                         f"{lap:>7}")
    return lines


def cmd_identify(args, out) -> int:
    from vehicles.identify import identify, read_log
    from vehicles.folaga_model import save_params

    data = read_log(args.log)
    fit = identify(data)
    # an axis whose trials the log holds but that cannot be fitted: a negative answer (exit 1)
    doc = {"status": "not_identified" if fit.failed else "ok", "log": args.log,
           "model": args.model, **fit.to_dict()}
    if args.output and fit.identified:
        try:
            save_params(args.output, fit.params, source=args.log, fit=fit.to_dict())
        except OSError as exc:
            raise UsageError(f"{args.output}: cannot write: {exc.strerror or exc}") from None
        doc["output"] = args.output
    if args.json:
        out.json(doc)
    else:
        for line in fit.text():
            out.text(line)
        if args.output and fit.identified:
            out.text(f"parameters: {args.output}")
        elif args.output:
            out.text(f"no parameter file written ({args.output}): nothing identified")
    return EXIT_NEGATIVE if fit.failed else EXIT_OK
