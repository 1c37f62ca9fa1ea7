"""Benchmark: mission parse, knowledge-base build, `reach X avoiding Y` warm and cold, Go-Zone
beside networkx (and a scipy floor), side by side in one run.

For missions of 10^3, 10^4 and 10^5 zones (``bench/missions.py``: a grid of four-zone cycles
joined both ways by transitions), each stage is timed ``--repeat`` times (at least 7 for the
full run) and shown as the median with its spread (min-max):

- **parse**: Go-Zone's ``load_mission`` (libyaml events composed with line numbers, then every
  rule of the format checked) beside ``yaml.load`` with PyYAML's ``CSafeLoader`` (the plain
  dictionary networkx is built from: no line numbers, no validation).
- **build**: Go-Zone's ``PrologMission`` (rules consulted, facts passed to SWI-Prolog through
  janus) beside networkx's ``DiGraph`` built from that dictionary (costs as weights).
- **warm query**: ``Reasoner.query("from S reach T avoiding Y")`` (parse, resolve, Dijkstra in
  Prolog, plan) beside networkx's ``dijkstra_path`` on the graph without the avoided zone (the
  faster of a ``restricted_view`` and a weight function returning None), and scipy's
  ``csgraph.dijkstra`` (C, full single-source search) as a floor.
- **cold query**: a new process each time, as a user runs it: ``gozone query MISSION QUERY
  --json`` with the compiled-mission cache already written (``reasoning/cache.py``) beside a
  networkx script that loads its own cache, the ``DiGraph`` pickled once, and answers.

Costs are cross-checked: Go-Zone, networkx and scipy must agree. ``--quick`` runs 10^3 and
10^4 zones three times each, for checking the script.

Usage: ``.venv/bin/python bench/reasoning.py [--quick] [--sizes 1000,10000,100000]
[--repeat 7] [--out docs/benchmarks.md]``
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import resource
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.append(HERE)  # after the root: this file is named like the reasoning package

import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402
from scipy.sparse import csr_matrix  # noqa: E402
from scipy.sparse.csgraph import dijkstra as sp_dijkstra  # noqa: E402

from missions import far_corners, grid_mission  # noqa: E402
from reasoning import Reasoner, load_mission  # noqa: E402
from reasoning.engine import PrologMission  # noqa: E402

PYTHON = sys.executable
NX_COLD = r"""
import pickle, sys, networkx as nx
with open(sys.argv[1], "rb") as f:
    g = pickle.load(f)
s, t, avoid = sys.argv[2:5]
path = nx.dijkstra_path(nx.restricted_view(g, [avoid], []), s, t, weight="weight")
print(nx.path_weight(g, path, "weight"))
"""


def networkx_graph(doc: dict) -> nx.DiGraph:
    speed = float(doc.get("speed", 1.0))
    zones = {z: (float(p[0]), float(p[1])) for z, p in doc["zones"].items()}
    g = nx.DiGraph()
    g.add_nodes_from(zones)

    def add(step):
        a, b = step["from"], step["to"]
        (xa, ya), (xb, yb) = zones[a], zones[b]
        cost = float(step["cost"]) if "cost" in step else math.hypot(xb - xa, yb - ya) / speed
        if not g.has_edge(a, b) or g[a][b]["weight"] > cost:
            g.add_edge(a, b, weight=cost)

    for legs in doc["cycles"].values():
        for leg in legs:
            add(leg)
    for t in doc.get("transitions") or ():
        add(t)
    return g


def networkx_query(g, s, t, avoid):
    t0 = time.perf_counter()
    path = nx.dijkstra_path(nx.restricted_view(g, [avoid], []), s, t, weight="weight")
    t_view = time.perf_counter() - t0

    def weight(u, v, d):
        return None if v == avoid else d["weight"]

    t0 = time.perf_counter()
    path2 = nx.dijkstra_path(g, s, t, weight=weight)
    t_fn = time.perf_counter() - t0
    cost = nx.path_weight(g, path, "weight")
    assert abs(cost - nx.path_weight(g, path2, "weight")) < 1e-6
    return cost, min(t_view, t_fn)


def scipy_query(g, s, t, avoid):
    nodes = list(g)
    index = {z: i for i, z in enumerate(nodes)}
    edges = [(index[a], index[b], d) for a, b, d in g.edges(data="weight") if b != avoid]
    rows, cols, vals = (np.array(x) for x in zip(*edges))
    m = csr_matrix((vals, (rows, cols)), shape=(len(nodes), len(nodes)))
    t0 = time.perf_counter()
    dist = sp_dijkstra(m, directed=True, indices=index[s])
    return float(dist[index[t]]), time.perf_counter() - t0


SLOW = 8.0  # seconds: a stage this slow runs SLOW_RUNS times only, to keep the run short
SLOW_RUNS = 3


def timed(fn, repeat: int):
    """(median, min, max, runs) seconds of ``repeat`` calls (SLOW_RUNS when one call takes
    more than SLOW seconds), and the last result."""
    times, result = [], None
    while len(times) < (SLOW_RUNS if times and times[0] > SLOW else repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return (statistics.median(times), min(times), max(times), len(times)), result


def children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_size(n: int, repeat: int, tmp: str) -> dict:
    path = os.path.join(tmp, f"grid{n}.yaml")
    with open(path, "w") as f:
        f.write(grid_mission(n, name=f"grid{n}"))
    s, t, avoid = far_corners(n)
    query = f"from {s} reach {t} avoiding {avoid}"

    parse_ours, mission = timed(lambda: load_mission(path), repeat)
    parse_nx, doc = timed(lambda: yaml.load(open(path, "rb"), Loader=yaml.CSafeLoader), repeat)

    def build_kb():
        kb = PrologMission(mission)
        kb.close()
    build_ours, _ = timed(build_kb, repeat)
    build_nx, g = timed(lambda: networkx_graph(doc), repeat)

    with Reasoner(mission) as r:
        plan = r.query(query)
        warm_ours, plan = timed(lambda: r.query(query), repeat)
    nx_times = []
    for _ in range(repeat):
        nx_cost, dt = networkx_query(g, s, t, avoid)
        nx_times.append(dt)
    warm_nx = (statistics.median(nx_times), min(nx_times), max(nx_times), repeat)
    sp_times = []
    for _ in range(repeat):
        sp_cost, dt = scipy_query(g, s, t, avoid)
        sp_times.append(dt)
    floor = statistics.median(sp_times)
    if not (abs(plan.cost - nx_cost) < 1e-6 and abs(sp_cost - nx_cost) < 1e-6):
        raise SystemExit(f"cost mismatch at {n} zones: ours {plan.cost}, networkx {nx_cost}, "
                         f"scipy {sp_cost}")

    # Cold: new processes, each side with its own cache written once beforehand.
    env = dict(os.environ, GOZONE_CACHE=os.path.join(tmp, "cache"))
    env.pop("GOZONE_DEBUG", None)
    gozone = [PYTHON, "-m", "cli", "query", path, query, "--json"]
    t0 = time.perf_counter()
    subprocess.run(gozone, env=env, check=True, capture_output=True, cwd=ROOT)
    first_ours = time.perf_counter() - t0
    cpu0 = children_cpu()
    cold_ours, _ = timed(lambda: subprocess.run(gozone, env=env, check=True,
                                                capture_output=True, cwd=ROOT), repeat)
    cold_cpu = (children_cpu() - cpu0) / cold_ours[3]
    graph_file = os.path.join(tmp, f"grid{n}.pickle")
    with open(graph_file, "wb") as f:
        pickle.dump(g, f, protocol=pickle.HIGHEST_PROTOCOL)
    nx_cmd = [PYTHON, "-c", NX_COLD, graph_file, s, t, avoid]
    cpu0 = children_cpu()
    cold_nx, out = timed(lambda: subprocess.run(nx_cmd, check=True, capture_output=True,
                                                text=True), repeat)
    cold_nx_cpu = (children_cpu() - cpu0) / cold_nx[3]
    assert abs(float(out.stdout) - nx_cost) < 1e-6
    return dict(zones=len(mission.zones), steps=len(mission.steps), route=len(plan.steps),
                parse_ours=parse_ours, parse_nx=parse_nx, build_ours=build_ours,
                build_nx=build_nx, warm_ours=warm_ours, warm_nx=warm_nx, floor=floor,
                cold_ours=cold_ours, cold_nx=cold_nx, first_ours=first_ours,
                cold_cpu=cold_cpu, cold_nx_cpu=cold_nx_cpu)


def _cell(stat, scale=1.0, digits=2, repeat=7) -> str:
    med, lo, hi = (x * scale for x in stat[:3])
    runs = "" if stat[3] == repeat else f", {stat[3]} runs"
    return f"{med:.{digits}f} ({lo:.{digits}f}-{hi:.{digits}f}{runs})"


def table(rows, repeat: int = 7) -> str:
    def cell(stat, scale=1.0, digits=2):
        return _cell(stat, scale, digits, repeat)

    head = ("| zones | steps | route steps | parse s: Go-Zone / PyYAML | build s: Prolog KB / "
            "DiGraph | warm query ms: Go-Zone / networkx (scipy floor) | cold query s, cached "
            "(CPU s a run): `gozone query` / networkx + pickle | first `gozone query` s (writes the cache) |")
    lines = [head, "|" + "---|" * 8]
    for r in rows:
        lines.append(
            f"| {r['zones']:,} | {r['steps']:,} | {r['route']} | "
            f"{cell(r['parse_ours'])} / {cell(r['parse_nx'])} "
            f"(x{r['parse_ours'][0] / r['parse_nx'][0]:.2f}) | "
            f"{cell(r['build_ours'], digits=3)} / {cell(r['build_nx'], digits=3)} "
            f"(x{r['build_ours'][0] / r['build_nx'][0]:.2f}) | "
            f"{cell(r['warm_ours'], 1e3, 1)} / {cell(r['warm_nx'], 1e3, 1)} "
            f"(x{r['warm_ours'][0] / r['warm_nx'][0]:.2f}; {r['floor'] * 1e3:.1f}) | "
            f"{cell(r['cold_ours'])} ({r['cold_cpu']:.2f} CPU) / {cell(r['cold_nx'])} "
            f"({r['cold_nx_cpu']:.2f} CPU) | {r['first_ours']:.1f} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="10^3 and 10^4 zones, 3 runs each")
    ap.add_argument("--sizes", default=None, help="default 1000,10000,100000")
    ap.add_argument("--repeat", type=int, default=None, help="runs per stage (default 7)")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks.md"),
                    help="benchmarks page whose section to write ('' to write nothing)")
    args = ap.parse_args(argv)
    sizes = [int(x) for x in (args.sizes or ("1000,10000" if args.quick else
                                             "1000,10000,100000")).split(",")]
    repeat = args.repeat or (3 if args.quick else 7)
    rows = []
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            rows.append(run_size(n, repeat, tmp))
            print(f"  {n} zones done", file=sys.stderr)
    out = table(rows, repeat)
    print(out)
    note = (f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores (load average "
            f"{load_before:.1f} at the start, {os.getloadavg()[0]:.1f} at the end: on a "
            "loaded machine a cold query's wall time is mostly waiting for a core, and its "
            "CPU seconds are the figure to read), each cell the "
            f"median of {repeat} runs (min-max in brackets; a stage slower than {SLOW:g} s a run "
            f"runs {SLOW_RUNS} times, as its cell says); xN is Go-Zone / peer (below 1: "
            "Go-Zone is faster). Query: `from S reach T avoiding Y` across the grid; all three "
            "agree on its cost. Parse: Go-Zone keeps every line number and checks every rule "
            "of the format, PyYAML's loader does neither. The cold query is a new process "
            "each time, both sides reading a cache written once: Go-Zone's compiled-mission "
            "cache, networkx's pickled DiGraph (files under 256 KiB, here 10^3 zones, are read "
            "directly: Go-Zone caches nothing there). rapidyaml 0.15.2 was measured as a faster "
            "parser (10^4 zones: 0.17 s to parse, 0.9 s to walk its tree from Python, against "
            "0.43 s for libyaml's events and 2.1 s for our composition, on a loaded machine) "
            "but its Python binding gives no line numbers and the cache removes the parse "
            "from every query after the first, so it is not used.")
    if args.out:
        from report import write_section
        write_section("reasoning", "## Reasoning: parse, build, warm and cold `reach X "
                      "avoiding Y` (bench/reasoning.py)\n\n" + out + "\n\n" + note, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
