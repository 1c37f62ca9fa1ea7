"""Benchmark: the proof in the world (petri/world.py), time per step against the grid's size.

Two kinds of rows, in one run:

- the demo's missions on their own bathymetries (``examples/ty_colo.yaml`` with
  ``loop small_l 2 times then loop big_l 2 times``, ``examples/bay.yaml`` with ``survey all``,
  ``examples/shoal.yaml``, the SAFE one, with ``loop shore 2 times``), the proof alone (the
  bathymetry loaded before the clock starts) and its verdict;
- a synthetic lake (a slope to a western shore, the bottom of ``tests/test_world.py``) gridded
  at 4, 2, 1 and 0.5 m, proving two laps of a small square cycle: the same plan on ever more
  cells. The proof's cost is that of its Minkowski sums (FFT over the window the set and its
  motion span), so it follows the set's size in cells more than the grid's.

The markdown table is printed and written to its section of ``docs/benchmarks.md``.

Usage: ``.venv/bin/python bench/world.py [--quick] [--out docs/benchmarks.md]``
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from bathymetry import Bathymetry  # noqa: E402
from petri.world import Assumptions, prove_world  # noqa: E402
from reasoning import Reasoner, load_mission  # noqa: E402
from reasoning.plan import Plan  # noqa: E402

sys.path.insert(0, os.path.join(ROOT, "bench"))
from report import write_section  # noqa: E402

DEMOS = [("examples/ty_colo.yaml", "loop small_l 2 times then loop big_l 2 times"),
         ("examples/bay.yaml", "survey all"),
         ("examples/shoal.yaml", "loop shore 2 times")]


def lake(e, n):
    return -0.5 + 0.02 * e + 0 * n


def lake_plan() -> tuple:
    zones = {"a": (175.0, 0.0), "b": (200.0, 0.0), "c": (200.0, 30.0), "d": (175.0, 30.0)}
    lap = [("a", "b", 90.0, {"crosses": 3.5, "going": "deeper"}, 40.0),
           ("b", "c", 0.0, {"elapsed": 30.0}, 30.0),
           ("c", "d", 270.0, {"crosses": 3.0, "going": "shallower"}, 40.0),
           ("d", "a", 180.0, {"elapsed": 30.0}, 30.0)] * 2
    plan = Plan.from_dict({"query": "loop sq 2 times", "start": "a", "steps": [
        {"from": a, "to": b, "kind": "leg", "cycle": "sq", "lap": None, "heading": h,
         "cost": c, "until": u} for a, b, h, u, c in lap]})
    return plan, zones


def timed(fn, repeat):
    """(best wall s, best CPU s of this process, the result) over ``repeat`` runs."""
    best, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        best = min(best, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    return best, cpu, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one repeat, no 0.5 m grid")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks.md"),
                    help="write the table to this page's bench:world section ('' : nowhere)")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else 3
    load0 = os.getloadavg()[0]
    rows = []
    total = total_cpu = shoal = shoal_cpu = 0.0
    for path, query in DEMOS:
        m = load_mission(os.path.join(ROOT, path))
        with Reasoner(m) as r:
            plan = r.query(query)
        bathy = Bathymetry.load(m.bathymetry, origin=m.origin)
        zones = {z: (v.east, v.north) for z, v in m.zones.items()}
        secs, cpu, w = timed(lambda: prove_world(plan, bathy, zones=zones, mission=m), repeat)
        if path.endswith("shoal.yaml"):
            shoal, shoal_cpu = secs, cpu
        else:
            total += secs
            total_cpu += cpu
        cells = w.raster.shape[0] * w.raster.shape[1]
        rows.append((f"{os.path.basename(path)}: {query}", f"{len(bathy.x)} x {len(bathy.y)}",
                     cells, len(plan.steps), len(w.steps), secs, cpu, w.status))
    plan, zones = lake_plan()
    for res in ((4.0, 2.0, 1.0) if args.quick else (4.0, 2.0, 1.0, 0.5)):
        bathy = Bathymetry.from_function(lake, (0, -150, 300, 150), res)
        secs, cpu, w = timed(lambda: prove_world(plan, bathy, zones=zones,
                                                 assumptions=Assumptions(speed=1.0)), repeat)
        cells = w.raster.shape[0] * w.raster.shape[1]
        rows.append((f"synthetic lake at {res:g} m: loop sq 2 times",
                     f"{len(bathy.x)} x {len(bathy.y)}", cells, len(plan.steps), len(w.steps),
                     secs, cpu, w.status))
    lines = ["## The proof in the world: time per step against the grid (bench/world.py)", "",
             "| mission and query | grid nodes | raster cells | plan steps | steps proved | "
             "proof s | CPU s | ms per step | verdict |", "|---|---|---|---|---|---|---|---|---|"]
    for name, grid, cells, n, proved, secs, cpu, status in rows:
        lines.append(f"| {name} | {grid} | {cells:,} | {n} | {proved} | {secs:.2f} | {cpu:.2f} | "
                     f"{1000 * secs / max(proved, 1):.0f} | {status} |")
    lines += ["", f"The demo's two report-sized missions (ty_colo, bay): {total:.2f} s of proof "
              f"together (target 10 s), {total_cpu:.2f} s of this process's CPU time (what the "
              "proof costs whatever the load: under load the wall time is that and the wait for "
              f"a core); the SAFE shoal mission: {shoal:.2f} s (target 5 s), {shoal_cpu:.2f} s "
              "of CPU. "
              f"Measured {datetime.date.today().isoformat()} on {os.cpu_count()} cores "
              f"({platform.python_implementation()} {platform.python_version()}), best of "
              f"{repeat}, the bathymetry loaded before the clock starts; default "
              "`safety.errors` (heading +/-3 deg, speed +/-10%, current 0.05 m/s, depth "
              "+/-0.1 m, start 5 m). A proof stops at the first step no vehicle can end "
              "(steps proved < plan steps). On the 4 m grid the one-cell rounding is too "
              "coarse for the lake's 16 m band between isobaths. Load average "
              f"{load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end on "
              f"{os.cpu_count()} cores (other work slows every row)."]
    text = "\n".join(lines)
    print(text)
    if args.out:
        write_section("world", text, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
