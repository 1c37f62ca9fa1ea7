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

A second table does the same on a lake of many basins (:func:`discover.synthetic.multi_basin`,
a 5 km lake of 12 basins) and on a real survey (the Salish Sea) and counts the *reference cycles
found*: the brute force's cycles that an independent point vehicle (``tests/point_vehicle.py``)
confirms, found by gozone discover with its default filters; discover's whole search is timed
against the brute force's in the same run.

Usage: ``.venv/bin/python bench/discover.py [--quick] [--basins N ...] [--basins-only]
[--out docs/benchmarks.md]``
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


# -- many basins and a real survey ----------------------------------------------------------
# A 5 km lake of 12 basins joined by 1.2 m shallows (discover.synthetic.multi_basin), its 2 m
# isobath, and the Salish Sea (tests/fixtures/salish_topobathy.nc) at 200 m. The brute
# force's cycles are the candidates; the reference is those the independent point vehicle of
# tests/point_vehicle.py (its own bilinear depths and ray march, no Go-Zone code) flies into
# from the cycle's bounce and from two cells either side along the isobath. "Found" is what
# gozone discover finds (its default filters, the model smoothed by two cells and the survey
# as it is), matched by heading list and every zone within 3 cells of a reference bounce.

MB_SIZE = 5000.0
MB_ISOBATH = 2.0
MB_SLOPE = 4.0 / (0.15 * MB_SIZE)
MB_STARTS = 720  # brute-force starts spread along the isobath (60 a basin)
SALISH = os.path.join(ROOT, "tests", "fixtures", "salish_topobathy.nc")
SALISH_ISOBATH, SALISH_MIN_DEPTH = 200.0, 20.0


def discover_candidates(bathy, lists, depth, min_depth=0.5):
    """What gozone discover finds before its coverage choice (cli/survey.py's discover)."""
    from discover.lapmap import Grid
    from discover.search import SearchOptions, search

    grid = Grid(bathy)
    model = grid.smoothed(2.0 * grid.cell)
    return search(model, SearchOptions(isobaths=[depth], heading_lists=lists,
                                       min_depth=min_depth), bottom=grid)


def _same(headings, bounces, cycle, tol) -> bool:
    if sorted(cycle.headings) != sorted(headings) or len(cycle.bounces) != len(bounces):
        return False
    a, b = np.asarray(bounces, dtype=float), np.asarray(cycle.bounces, dtype=float)
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    return bool(d.min(axis=1).max() <= tol and d.min(axis=0).max() <= tol)


def reference_case(name, bathy, lists, depth, *, min_depth, margin, starts_count, repeats,
                   ref_repeats):
    """Brute force (timed), the point vehicle's confirmation, discover (timed), matched."""
    sys.path.insert(0, os.path.join(ROOT, "tests"))
    from point_vehicle import confirmed_cycles

    res = float(min(bathy.resolution))
    bf = BruteForce(bathy, depth, margin=margin, min_depth=min_depth)
    px = bf.band_pixels()
    iso = Isobath(bathy, depth, min_depth=min_depth)  # only to spread the starts along it
    s = np.linspace(0.0, iso.total_length, starts_count, endpoint=False)
    e, nn, _ = iso.point(s)
    rows, cols = (nn - bathy.y[0]) / res, (e - bathy.x[0]) / res
    starts = sorted({tuple(int(v) for v in px[np.argmin(np.hypot(px[:, 0] - r, px[:, 1] - c))])
                     for r, c in zip(rows, cols)})
    spacing_px = iso.total_length / starts_count / res
    ref_times = []
    for _ in range(ref_repeats):
        t0 = time.perf_counter()
        brute = [c for hl in lists for c in bf.stable_cycles(
            starts, hl, laps=LAPS, neighbourhood=max(6.0, 1.6 * spacing_px))]
        ref_times.append(time.perf_counter() - t0)
    ref = confirmed_cycles(bathy, brute, depth, min_depth)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        found = discover_candidates(bathy, lists, depth, min_depth)
        times.append(time.perf_counter() - t0)
    lap_times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        lap_found = [c for hl in lists for c in fixed_points(Isobath(bathy, depth,
                                                                     min_depth=min_depth), hl)]
        lap_times.append(time.perf_counter() - t0)
    hits = sum(1 for h, b in ref if any(_same(h, b, c, 3 * res) for c in found))
    ny, nx = bathy.depths.shape
    return {"name": name, "shape": f"{nx} x {ny}", "res": res, "ref_starts": len(starts),
            "lines": bf.lines_drawn, "brute": len(brute), "ref": len(ref), "found": hits,
            "candidates": len(found), "lap_cycles": len(lap_found),
            "ref_s": statistics.median(ref_times), "ref_spread": (min(ref_times),
                                                                  max(ref_times)),
            "ref_runs": ref_repeats, "our_s": statistics.median(times),
            "our_spread": (min(times), max(times)), "our_runs": repeats,
            "lap_s": statistics.median(lap_times)}


def multi_case(n: int, lists, repeats: int, ref_repeats: int = 1):
    from discover.synthetic import multi_basin

    res = MB_SIZE / (n - 1) * (1 + 0.08)  # the lake plus its margin on n nodes
    bathy, _ = multi_basin(MB_SIZE, res)
    res = bathy.resolution[0]
    return reference_case(f"many basins (12), {MB_ISOBATH:g} m", bathy, lists, MB_ISOBATH,
                          min_depth=0.5, margin=0.75 * MB_SLOPE * res,
                          starts_count=MB_STARTS, repeats=repeats, ref_repeats=ref_repeats)


def salish_case(lists, repeats: int, ref_repeats: int):
    from bathymetry import Bathymetry

    bathy = Bathymetry.load(SALISH)
    res = float(min(bathy.resolution))
    z = np.asarray(bathy.depths, dtype=float)
    gy, gx = np.gradient(z, res)
    with np.errstate(invalid="ignore"):
        near = np.isfinite(z) & (np.abs(z - SALISH_ISOBATH) < 50.0)
    slope = float(np.nanmedian(np.hypot(gx, gy)[near]))  # the bottom's slope at the isobath
    return reference_case(f"Salish Sea (real), {SALISH_ISOBATH:g} m", bathy, lists,
                          SALISH_ISOBATH, min_depth=SALISH_MIN_DEPTH,
                          margin=0.75 * slope * res, starts_count=240, repeats=repeats,
                          ref_repeats=ref_repeats)


def multi_table(rows) -> str:
    lines = ["| bottom | grid | heading lists | brute force starts | brute force cycles / "
             "confirmed by the point vehicle (reference) | reference cycles found by discover "
             "| brute force s | discover s (median, min-max) | ratio |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ref = f"{r['ref_s']:.1f}" if r["ref_runs"] == 1 else \
            f"{r['ref_s']:.1f} ({r['ref_spread'][0]:.1f}-{r['ref_spread'][1]:.1f})"
        lines.append(
            f"| {r['name']} | {r['shape']} ({r['res']:,.2f} m) | {r['lists']} | "
            f"{r['ref_starts']} | {r['brute']} / {r['ref']} | **{r['found']} of {r['ref']}** "
            f"| {ref} | {r['our_s']:.2f} ({r['our_spread'][0]:.2f}-{r['our_spread'][1]:.2f}) "
            f"| {r['ref_s'] / r['our_s']:,.0f}x |")
    return "\n".join(lines)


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
    ap.add_argument("--basins", type=int, nargs="*", default=None, metavar="N",
                    help="grid sizes of the many-basin lake (default 250 1000; --quick 150)")
    ap.add_argument("--basins-only", action="store_true",
                    help="only the many-basin and real-survey table (its own section)")
    args = ap.parse_args(argv)
    basins = args.basins if args.basins is not None else \
        ([150] if args.quick else [250, 1000])
    if basins:
        mrows = []
        for n in basins:
            r = multi_case(n, LISTS, 1 if args.quick else 3,
                           3 if n <= 250 and not args.quick else 1)
            r["lists"] = len(LISTS)
            mrows.append(r)
            print(f"  many basins {n} x {n}: brute force {r['ref_s']:.1f} s, discover "
                  f"{r['our_s']:.2f} s, {r['found']} of {r['ref']} reference cycles found",
                  file=sys.stderr)
        from discover.search import heading_lists
        lattice = heading_lists(45.0, (3, 4))  # discover's own lists on the real survey
        r = salish_case(lattice, 1 if args.quick else 3, 1 if args.quick else 3)
        r["lists"] = len(lattice)
        mrows.append(r)
        print(f"  Salish Sea: brute force {r['ref_s']:.1f} s, discover {r['our_s']:.2f} s, "
              f"{r['found']} of {r['ref']} reference cycles found", file=sys.stderr)
        mout = multi_table(mrows)
        try:
            load = " / ".join(f"{v:.1f}" for v in os.getloadavg())
        except OSError:
            load = "unknown"
        all_found = all(r["found"] == r["ref"] for r in mrows)
        big = max(mrows[:-1], key=lambda r: r["res"] ** -1) if len(mrows) > 1 else mrows[0]
        mnote = (f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores"
                 f"{' (--quick)' if args.quick else ''}, load average {load} (1, 5, 15 min) "
                 "at the end, while other work shared the machine: the brute force's median "
                 "(min-max) where it ran more than once, discover's median (min-max) of "
                 f"{mrows[0]['our_runs']} runs, both in the same run of the benchmark. The "
                 "bottoms: discover.synthetic.multi_basin, a 5 km lake of 12 irregular basins "
                 "joined by 1.2 m shallows, its 2 m isobath (1000 x 1000 nodes: cells of "
                 "5.4 m); the Salish Sea (tests/fixtures/salish_topobathy.nc, 2.4 km cells), "
                 "its 200 m isobath with a 20 m safety depth and discover's 148 lattice lists (45 deg). "
                 "The brute force "
                 "(discover/bruteforce.py, the report's) has "
                 f"{MB_STARTS} starts spread along the lake's isobath (60 a basin; 240 on "
                 "the Salish Sea), m = 10 laps, a neighbourhood of 1.6 start spacings. A "
                 "reference cycle is a brute-force cycle that the point vehicle of "
                 "tests/point_vehicle.py (its own bilinear depths and ray march, no Go-Zone "
                 "code) flies into from the cycle's bounce and from two cells either side "
                 "along the isobath, settling within 3 cells of what the brute force saw. "
                 "Found: what gozone discover finds before its coverage choice (its default, "
                 "scale-free filters; the bottom smoothed by two cells and the survey as it "
                 "is both searched, capture measured), with the same heading list and every "
                 "zone within 3 cells of a reference bounce; discover's time includes all of "
                 "that (the lap map alone on the largest lake: "
                 f"{big['lap_s']:.2f} s). Every reference cycle was "
                 f"{'' if all_found else 'NOT '}found; on the largest lake discover is "
                 f"{big['ref_s'] / big['our_s']:,.0f}x faster than the brute force (target "
                 "100x).")
        print(mout)
        print(mnote)
        if args.out:
            sys.path.insert(0, HERE)
            from report import write_section
            write_section("discover_basins", "## Discovery on many basins and a real survey: "
                          "reference cycles found (bench/discover.py)\n\n" + mout + "\n\n"
                          + mnote, args.out)
        if args.basins_only:
            return 0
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
