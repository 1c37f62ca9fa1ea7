"""Benchmark: stable-cycle discovery, the vectorised lap map beside the report's brute force.

Measured side by side in one run, on the same grids and heading lists:

- **brute force** (the peer, :mod:`discover.bruteforce`, the report's task 5 as section
  3.3.1.2 describes it): the grid binarised at the isobath with a margin, one line per start
  and heading drawn on a map-sized array and multiplied by the binary map to find the bounce,
  sequences iterated ``m`` = 10 times, stable cycles where neighbouring starts converge. Its
  starts are 60 points spread evenly along the isobath (snapped to the band's pixels);
- **Go-Zone** (:mod:`discover.lapmap`, :mod:`discover.cycles`): the isobath as segments binned
  across each heading, the lap map of one start per grid cell of isobath computed for all of
  them at once, fixed points bracketed and refined, lap factors by central differences. The
  time includes building the isobath (contour, deeper sides, blocking boundary).

The grid is a synthetic lake (:func:`discover.synthetic.polygon_bottom`, a 500 m hexagonal
shore, 5 cm of depth per metre, the 3 m isobath) sampled at N x N nodes. "found" counts the
brute force's cycles that Go-Zone also finds (same track within 3 cells, Hausdorff distance):
the target is all of them, and Go-Zone at least 100x faster on the 1000 x 1000 grid.

Usage: ``.venv/bin/python bench/discover.py [--quick] [--out docs/benchmarks.md]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402
import shapely  # noqa: E402

from discover.bruteforce import BruteForce  # noqa: E402
from discover.cycles import fixed_points  # noqa: E402
from discover.lapmap import Isobath  # noqa: E402
from discover.synthetic import polygon_bottom  # noqa: E402

ROOT = os.path.dirname(HERE)
SHORE = [(0, 0), (360, -20), (440, 160), (280, 300), (100, 260), (-40, 140)]
BOUNDS = (-60, -100, 460, 420)
ISOBATH = 3.0
SLOPE = 0.05
LISTS = [(0.0, 225.0, 90.0, 225.0), (45.0, 180.0, 315.0, 180.0), (90.0, 180.0, 315.0),
         (0.0, 270.0, 180.0, 90.0)]
REF_STARTS = 60
LAPS = 10


def lake(n: int):
    res = (BOUNDS[2] - BOUNDS[0]) / (n - 1)
    return polygon_bottom(SHORE, bounds=BOUNDS, resolution=res, slope=SLOPE, max_depth=8.0,
                          smooth=20.0), res


def ours(bathy, lists):
    iso = Isobath(bathy, ISOBATH)
    found = [c for hl in lists for c in fixed_points(iso, hl)]
    starts = int(sum(iso.length[iso.length >= 4 * iso.grid.cell] // iso.grid.cell))
    return found, starts


def reference(bathy, res, lists):
    bf = BruteForce(bathy, ISOBATH, margin=0.75 * SLOPE * res)
    px = bf.band_pixels()
    iso = Isobath(bathy, ISOBATH)  # only to spread the starts along the isobath
    s = np.linspace(0.0, iso.total_length, REF_STARTS, endpoint=False)
    e, n, _ = iso.point(s)
    rows = (n - bathy.y[0]) / res
    cols = (e - bathy.x[0]) / res
    starts = [tuple(int(v) for v in px[np.argmin(np.hypot(px[:, 0] - r, px[:, 1] - c))])
              for r, c in zip(rows, cols)]
    t0 = time.perf_counter()
    cycles = [c for hl in lists for c in bf.stable_cycles(starts, hl, laps=LAPS,
                                                          neighbourhood=max(6.0, 24.0 / res))]
    return cycles, time.perf_counter() - t0, len(starts), bf.lines_drawn


def case(n: int, lists, repeats: int, ref_repeats: int):
    bathy, res = lake(n)
    ref_times = []
    for _ in range(ref_repeats):
        ref, dt, ref_starts, lines = reference(bathy, res, lists)
        ref_times.append(dt)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        found, our_starts = ours(bathy, lists)
        times.append(time.perf_counter() - t0)
    tracks = [shapely.LineString(c.track) for c in found]
    matched = sum(1 for r in ref if tracks and min(
        shapely.LineString(r.track).hausdorff_distance(t) for t in tracks) <= 3 * max(res, 1.0))
    # the brute force may report one cycle twice (pixel wobble): count distinct ones
    distinct = []
    for r in ref:
        line = shapely.LineString(r.track)
        if all(line.hausdorff_distance(d) > 3 * max(res, 1.0) for d in distinct):
            distinct.append(line)
    return {"n": n, "res": res, "ref_starts": ref_starts, "our_starts": our_starts,
            "lines": lines, "ref_cycles": len(distinct), "ref_raw": len(ref),
            "our_cycles": len(found), "matched": matched,
            "ref_s": statistics.median(ref_times), "ref_spread": (min(ref_times), max(ref_times)),
            "our_s": statistics.median(times), "our_spread": (min(times), max(times)),
            "ref_runs": ref_repeats, "our_runs": repeats}


def table(rows) -> str:
    head = ("| grid | heading lists | starts (brute / ours) | cycles (brute / ours / brute found "
            "by ours) | brute force s | Go-Zone s (median, min-max) | ratio |\n"
            "|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        ref = f"{r['ref_s']:.2f}" if r["ref_runs"] == 1 else \
            f"{r['ref_s']:.2f} ({r['ref_spread'][0]:.2f}-{r['ref_spread'][1]:.2f})"
        lines.append(
            f"| {r['n']} x {r['n']} ({r['res']:.2f} m) | {r['lists']} | {r['ref_starts']} / "
            f"{r['our_starts']:,} | {r['ref_cycles']} / {r['our_cycles']} / "
            f"{r['matched']} of {r['ref_raw']} | {ref} | {r['our_s']:.3f} "
            f"({r['our_spread'][0]:.3f}-{r['our_spread'][1]:.3f}) | "
            f"{r['ref_s'] / r['our_s']:,.0f}x |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small grids only, for checking")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks.md"),
                    help="benchmarks page whose section to write ('' to write nothing)")
    args = ap.parse_args(argv)
    if args.quick:
        sizes, lists, repeats = [(131, 2), (250, 1)], LISTS[:2], 3
    else:
        sizes, lists, repeats = [(250, 3), (500, 3), (1000, 3)], LISTS, 5
    rows = []
    for n, ref_repeats in sizes:
        r = case(n, lists, repeats, ref_repeats)
        r["lists"] = len(lists)
        rows.append(r)
        print(f"  {n} x {n}: brute force {r['ref_s']:.2f} s, Go-Zone {r['our_s']:.3f} s",
              file=sys.stderr)
    out = table(rows)
    print(out)
    big = rows[-1]
    all_found = all(r["matched"] == r["ref_raw"] for r in rows)
    ref_runs = max(r["ref_runs"] for r in rows)
    note = (f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores"
            f"{' (--quick)' if args.quick else ''}. Brute force: {REF_STARTS} starts, "
            f"m = {LAPS} laps, median (min-max) of {ref_runs} runs, one where the table "
            f"shows one number (its lines cost the grid's area each: {big['lines']:,} lines on "
            f"the largest grid); Go-Zone: median of {repeats} runs, one start per cell of "
            "isobath, the isobath's construction included. Every cycle the brute force found "
            f"was {'' if all_found else 'NOT '}found by Go-Zone (tests/test_discover.py checks "
            "the converse for clearly contracting cycles; only the lap map sees the cycles "
            "whose lap factor is near 1, whose pixel wobble never settles, and those perched on "
            "a corner of the isobath). "
            f"On the largest grid Go-Zone is {big['ref_s'] / big['our_s']:,.0f}x faster "
            "(target 100x at 1000 x 1000).")
    print(note)
    if args.out:
        sys.path.insert(0, HERE)
        from report import write_section
        write_section("discover", "## Discovery: stable cycles, lap map vs the report's brute "
                      "force (bench/discover.py)\n\n" + out + "\n\n" + note, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
