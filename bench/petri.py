"""Benchmark: reachability states per second, petri.explore beside SNAKES and a plain BFS.

Three explorers on the same nets, in one run, each building the full reachability graph's
counts (states, firings, deadlocks):

- **ours**: :func:`petri.explore.explore` (numpy batches, linear hashes, exact check).
- **plain BFS**: :func:`plain_bfs` below, the tightest straightforward explorer in Python:
  tuple markings in a set, a deque, arcs precompiled to index lists, every transition tested
  at every marking by a ``for`` loop that stops at the first short input place (no generator),
  successors built from a list copy, bound methods hoisted out of the loop. It is the fair
  baseline: what a careful Python programmer writes without numpy.
- **SNAKES**: ``snakes.nets.StateGraph`` on :meth:`PtNet.to_snakes`. It is far slower, so it
  runs under a time budget: when the budget ends first, its rate is measured on the prefix it
  explored (states whose successors it computed, per second) and the row says ``prefix``. Its
  queue is a list popped at the front, so its rate only drops as the graph grows: a prefix
  rate flatters it.

Nets: the mission nets of ``examples/*.yaml`` (queries ``visit all`` and ``survey all``, built
by :mod:`petri.mission_net` and explored as P/T nets), the Model Checking Contest sample in
``../shared/mcc`` when present, generated nets of 10**5 states and more (the contest's dining
philosophers for 11 and 12 philosophers, a scaled swimming pool, a ring of bounded buffers
between a producer and a consumer), and any PNML file given with ``--pnml`` (for instance a
mission net written by ``gozone net --pnml``). Ours and the plain BFS must agree on states,
firings and deadlocks, and SNAKES too when it finishes, or the run fails (exit 1).

The markdown table is printed and written to its section of ``docs/benchmarks.md``.

Usage: ``.venv/bin/python bench/petri.py [--quick] [--snakes-budget S] [--pnml FILE ...]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from collections import deque
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
# This file is named petri.py: with its own folder first on sys.path, ``import petri`` would
# import this script instead of the package.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402
import snakes  # noqa: E402
from snakes.nets import StateGraph  # noqa: E402

from petri.explore import PLAIN_FIRST, explore  # noqa: E402
from petri.generators import buffer_ring, philosophers, swimming_pool  # noqa: E402
from petri.pnml import read_pnml  # noqa: E402
from petri.ptnet import PtNet  # noqa: E402

MCC = REPO.parent / "shared" / "mcc"
TARGET_STATES = 100_000  # the targets hold on nets of this many states or more
TARGET_VS_SNAKES, TARGET_VS_PLAIN = 100.0, 5.0


# -- the straightforward explorer ---------------------------------------------------------


def plain_bfs(net: PtNet) -> tuple[int, int, int]:
    """Breadth-first reachability the straightforward way; returns (states, edges, deadlocks).

    >>> net = PtNet("n"); _ = net.add_place("p", 2); _ = net.add_transition("t")
    >>> net.add_arc("p", "t")
    >>> plain_bfs(net)
    (3, 2, 1)
    """
    index = {p: i for i, p in enumerate(net.places)}
    transitions = []
    for t in net.transitions:
        delta = {}
        for p, w in net.inputs(t).items():
            delta[index[p]] = delta.get(index[p], 0) - w
        for p, w in net.outputs(t).items():
            delta[index[p]] = delta.get(index[p], 0) + w
        transitions.append(([(index[p], w) for p, w in net.inputs(t).items()],
                            [(i, d) for i, d in delta.items() if d]))
    initial = tuple(net.initial_marking().values())
    seen = {initial}
    queue = deque([initial])
    pop, push, remember = queue.popleft, queue.append, seen.add
    edges = deadlocks = 0
    while queue:
        marking = pop()
        fired = 0
        for inputs, delta in transitions:
            for i, w in inputs:
                if marking[i] < w:
                    break
            else:
                fired += 1
                successor = list(marking)
                for i, d in delta:
                    successor[i] += d
                successor = tuple(successor)
                if successor not in seen:
                    remember(successor)
                    push(successor)
        edges += fired
        if not fired:
            deadlocks += 1
    return len(seen), edges, deadlocks


def snakes_rate(net: PtNet, budget: float) -> tuple[float, bool, int, tuple]:
    """SNAKES StateGraph for at most ``budget`` seconds (checked after each state).

    Returns (expanded states per second, whether it finished, states expanded, counts), counts
    being (states, edges, deadlocks) when it finished.
    """
    start = time.perf_counter()
    graph = StateGraph(net.to_snakes())
    expanded = 0
    for _state in graph:  # each state's successors are computed as it is yielded
        expanded += 1
        if time.perf_counter() - start > budget:
            break
    elapsed = time.perf_counter() - start
    finished = graph.completed()
    counts = ()
    if finished:
        edges = deadlocks = 0
        for s in range(len(graph)):
            n = sum(1 for _ in graph.successors(s))
            edges += n
            deadlocks += n == 0
        counts = (len(graph), edges, deadlocks)
    return expanded / elapsed, finished, expanded, counts


def timed(function, *args, repeat: int = 3):
    """Wall times of ``repeat`` calls: (median, fastest, slowest), and the last result."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = function(*args)
        times.append(time.perf_counter() - start)
    times.sort()
    return (times[len(times) // 2], times[0], times[-1]), result


def rate_text(states: int, times) -> str:
    """States per second at the median time, with the spread over the runs."""
    median, fastest, slowest = times
    return (f"{states / median:,.0f} ({states / slowest / 1000:,.0f}k-"
            f"{states / fastest / 1000:,.0f}k)")


def cold_command(net: PtNet, folder: str) -> tuple:
    """The whole ``gozone validate --pnml`` on ``net`` as a new user runs it the first time:
    a fresh process, an empty numba cache (its own NUMBA_CACHE_DIR), start-up, PNML reading
    and the report included. (wall seconds, CPU seconds of the child, exit code)."""
    import resource
    import subprocess
    import tempfile

    from petri.pnml import write_pnml

    path = os.path.join(folder, "net.pnml")
    write_pnml(net, path)
    env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(dir=folder),
               PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "cli", "validate", "--pnml", path],
                       capture_output=True, text=True, env=env, cwd=folder, timeout=3600)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if p.returncode not in (0, 1):
        raise SystemExit(f"gozone validate --pnml failed ({p.returncode}): {p.stderr}")
    return wall, cpu, p.returncode


# -- generated nets -----------------------------------------------------------------------


MISSION_QUERIES = ("visit all", "survey all")


def mission_nets() -> list[tuple[str, PtNet]]:
    """The mission nets of the examples (one per query that has a route), as P/T nets."""
    try:
        from petri.mission_net import build_mission_net
        from reasoning import NoRoute, QueryError, Reasoner, load_mission
        from reasoning.errors import GozoneError
    except ImportError as e:  # a checkout without the mission layer: P/T nets only
        print(f"(no mission nets: {e})", file=sys.stderr)
        return []
    found = []
    for path in sorted((REPO / "examples").glob("*.yaml")):
        try:
            mission = load_mission(path)
        except GozoneError as e:  # examples/bad.yaml is wrong on purpose (README's check)
            print(f"(skipping {path.relative_to(REPO)}: not a valid mission: {e})",
                  file=sys.stderr)
            continue
        with Reasoner(mission) as reasoner:
            for query in MISSION_QUERIES:
                try:
                    plan = reasoner.query(query)
                except (NoRoute, QueryError):
                    continue
                found.append((f"{path.stem}: {query}",
                              build_mission_net(plan, mission).to_ptnet()))
    return found


def nets(quick: bool, pnml_files: list) -> list[tuple[str, str, PtNet]]:
    """(name, source, net) for every net to measure."""
    chosen = [(name, "mission", net) for name, net in mission_nets()]
    if MCC.is_dir():
        for model in sorted(MCC.iterdir()):
            if (model / "model.pnml").is_file():
                net = read_pnml(model / "model.pnml")
                chosen.append((net.id, "MCC", net))
    if quick:
        generated = [swimming_pool(22, 11, 16), buffer_ring(12, 2, 10)]
    else:
        generated = [philosophers(11), philosophers(12), swimming_pool(28, 14, 21),
                     buffer_ring(10, 3, 12)]
    chosen += [(net.id, "generated", net) for net in generated]
    chosen += [(Path(path).name, "file", read_pnml(path)) for path in pnml_files]
    return chosen


# -- the run ------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller generated nets, shorter budget")
    ap.add_argument("--snakes-budget", type=float, default=None,
                    help="seconds SNAKES may run per net (default 10, 3 with --quick)")
    ap.add_argument("--pnml", nargs="*", default=[], help="more nets to measure (PNML files)")
    ap.add_argument("--out", default=str(REPO / "docs" / "benchmarks.md"),
                    help="benchmarks page whose petri section to write (default "
                         "docs/benchmarks.md; '' to write nothing)")
    args = ap.parse_args(argv)
    budget = args.snakes_budget or (3.0 if args.quick else 10.0)

    header = ("| net | source | states | edges | ours (states/s: median (slowest-fastest)) "
              "| plain BFS (states/s: median (slowest-fastest)) "
              "| SNAKES (states/s) | ours / plain | ours / SNAKES "
              "| cold `gozone validate --pnml`: wall s (CPU s) |")
    rows = [header, "|" + "---|" * 10]
    print(header)
    print(rows[1])
    failures = []
    ratios = []  # (states, ours / plain, ours / SNAKES) per net
    import tempfile
    scratch = tempfile.mkdtemp(prefix="gozone-bench-petri-")
    load_before = os.getloadavg()[0]
    explore(philosophers(3), None)  # warm-up (the compiled loop too, beyond PLAIN_FIRST)
    for name, source, net in nets(args.quick, args.pnml):
        # Medians of 3 runs, of 7 for short ones (within timer and scheduling noise).
        ours_times, ours = timed(explore, net, None)
        if ours_times[0] < 0.5:
            ours_times, ours = timed(explore, net, None, repeat=7)
        plain_times, plain = timed(plain_bfs, net)
        if plain_times[0] < 0.5:
            plain_times, plain = timed(plain_bfs, net, repeat=7)
        snakes_speed, finished, expanded, snakes_counts = snakes_rate(net, budget)
        ours_counts = (ours.states, ours.edges, ours.deadlocks)
        if plain != ours_counts or (finished and snakes_counts != ours_counts):
            failures.append(f"{name}: ours {ours_counts}, plain {plain}, "
                            f"SNAKES {snakes_counts or 'unfinished'}")
        ours_rate, plain_rate = ours.states / ours_times[0], plain[0] / plain_times[0]
        snakes_note = "" if finished else f" (prefix: {expanded} states in {budget:g} s)"
        cold_wall, cold_cpu, _ = cold_command(net, scratch)
        row = (f"| {name} | {source} | {ours.states:,} | {ours.edges:,} "
               f"| {rate_text(ours.states, ours_times)} "
               f"| {rate_text(plain[0], plain_times)} | {snakes_speed:,.0f}{snakes_note} "
               f"| {ours_rate / plain_rate:.1f}x | {ours_rate / snakes_speed:,.0f}x "
               f"| {cold_wall:.2f} ({cold_cpu:.2f}) |")
        rows.append(row)
        ratios.append((ours.states, ours_rate / plain_rate, ours_rate / snakes_speed))
        print(row, flush=True)

    import shutil
    shutil.rmtree(scratch, ignore_errors=True)
    big = [r for r in ratios if r[0] >= TARGET_STATES]
    plain_ratios, snakes_ratios = [r[1] for r in big], [r[2] for r in big]
    if big:
        summary = (f"On the {len(big)} nets of {TARGET_STATES:,} states or more: ours / plain "
                   f"BFS {min(plain_ratios):.1f}x to {max(plain_ratios):.1f}x (target "
                   f"{TARGET_VS_PLAIN:g}x), ours / SNAKES {min(snakes_ratios):,.0f}x to "
                   f"{max(snakes_ratios):,.0f}x (target {TARGET_VS_SNAKES:g}x).")
    else:
        summary = f"No net of {TARGET_STATES:,} states or more in this run."
    print()
    print(summary)
    cpu = _cpu_name()
    text = "\n".join([
        "# Reachability benchmark (P/T nets)",
        "",
        f"`bench/petri.py{' --quick' if args.quick else ''}`, {datetime.date.today()}, "
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy "
        f"{np.__version__}, SNAKES {snakes.version}. States per second over the whole "
        "exploration (states, firings and deadlocks counted), the median of 3 runs (7 for "
        "runs under half a second) with the slowest and fastest run's rates beside it. "
        "Ours is `petri.explore.explore`: its numpy breadth-first loop up to "
        f"{PLAIN_FIRST:,} markings, the loop compiled with numba beyond (loaded from numba's "
        "cache: one warm-up exploration before the table, so compilation is not timed). The "
        "last column is the whole command a new user runs the first time, `gozone validate "
        "--pnml` in a fresh process with an empty numba cache: start-up, reading the PNML, "
        "exploring and the report, wall and CPU seconds. The plain BFS is the tightest "
        "straightforward Python: tuple markings in a "
        "set, a deque, arcs as index lists, a `for` loop that stops at the first short input "
        "place. Ours and the plain BFS agree "
        "on the counts of every net, and SNAKES too where it finished. SNAKES ran at most "
        f"{budget:g} s per net; a *prefix* rate is measured on the part it explored in that "
        "time, which flatters it (its queue slows down as it grows). Nets of a few hundred "
        "states or less measure mostly fixed costs (compiling the net to arrays, some numpy "
        "calls: about a millisecond), where the plain BFS can be faster; the targets (100x "
        f"SNAKES, {TARGET_VS_PLAIN:g}x the plain BFS) are for nets of {TARGET_STATES:,} states or more. "
        "Timings come from a shared machine and vary by some tens of per cent between runs; "
        f"the load average was {load_before:.1f} when the run began and {os.getloadavg()[0]:.1f} "
        f"at its end ({os.cpu_count()} cores).",
        "",
        *rows,
        "",
        summary,
        "",
    ])
    if args.out:
        sys.path.append(str(HERE))  # after the package: `petri` is imported already
        from report import write_section
        print(f"written to {write_section('petri', text, Path(args.out))}")
    if failures:
        print("explorers disagree:\n  " + "\n  ".join(failures), file=sys.stderr)
        return 1
    return 0


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


if __name__ == "__main__":
    sys.exit(main())
