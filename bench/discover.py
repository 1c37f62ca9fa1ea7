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

A second table does the same on a lake of many basins (:func:`discover.synthetic.multi_basin`)
and counts the *reference cycles found*: the brute force's cycles that an independent vehicle
confirms, found by the lap map and kept by discover's default filters.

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


# -- many basins ---------------------------------------------------------------------------
# A 5 km lake of 12 basins joined by 1.2 m shallows (discover.synthetic.multi_basin), its 2 m
# isobath: cycles within one basin and across two. The brute force's cycles are the
# candidates; the reference is those that an independent vehicle (Bathymetry.first_crossing,
# the leg's crossing direction read from the water ahead, no Go-Zone code) flown from the
# brute force's bounce and from perturbed starts sees converge to one cycle.

MB_SIZE = 5000.0
MB_ISOBATH = 2.0
MB_SLOPE = 4.0 / (0.15 * MB_SIZE)
MB_STARTS = 720  # brute-force starts spread along the isobath (60 a basin)


def independent_cycle(bathy, headings, start, depth, min_depth=0.5, laps=30):
    """Fly ``headings`` from ``start`` with the bathymetry's own ray march: the last lap's
    bounces when the last two laps agree within a cell, else None."""
    cell = min(bathy.resolution)
    reach = float(np.hypot(bathy.bounds[2] - bathy.bounds[0], bathy.bounds[3] - bathy.bounds[1]))
    p = np.asarray(start, dtype=float)
    out = []
    for _ in range(laps):
        lap = []
        for h in headings:
            u = np.array([np.sin(np.radians(h)), np.cos(np.radians(h))])
            ahead = bathy.depth(*(p + 0.5 * cell * u))
            if not np.isfinite(ahead):
                return None
            going = "shallower" if ahead > depth else "deeper"
            hit = bathy.first_crossing(p[0], p[1], h, depth, going, max_distance=reach,
                                       step=0.25 * cell)
            if hit is None:
                return None
            q = np.asarray(hit)
            t = np.linspace(0.0, 1.0, max(2, int(np.hypot(*(q - p)) / (0.5 * cell))))
            on_way = bathy.depth_many(p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
            if not (np.isfinite(on_way).all() and (on_way >= min_depth).all()):
                return None  # the vehicle would stop in shallow water or on land
            p = q
            lap.append(q)
        out.append(np.array(lap))
    if np.hypot(*(out[-1] - out[-2]).T).max() > cell:
        return None
    return out[-1]


def reference_cycles(bathy, candidates, depth):
    """The brute force's cycles an independent vehicle confirms (distinct, converged)."""
    cell = min(bathy.resolution)
    confirmed = []
    for c in candidates:
        b0 = np.asarray(c.bounces[0], dtype=float)
        ends = [independent_cycle(bathy, c.headings, b0 + off, depth)
                for off in ((0.0, 0.0), (1.5 * cell, 0.0), (0.0, -1.5 * cell))]
        if any(e is None for e in ends):
            continue
        tracks = [shapely.LineString(np.vstack([e, e[:1]])) for e in ends]
        if max(tracks[0].hausdorff_distance(t) for t in tracks[1:]) > 2 * cell:
            continue  # perturbed starts end elsewhere: not one stable cycle
        if tracks[0].hausdorff_distance(shapely.LineString(c.track)) > 4 * cell:
            continue  # converges, but not to what the brute force saw
        if all(tracks[0].hausdorff_distance(t) > 2 * cell for _, t in confirmed):
            confirmed.append((tuple(c.headings), tracks[0]))
    return confirmed


def multi_case(n: int, lists, repeats: int):
    from discover.search import SearchOptions, search
    from discover.synthetic import multi_basin

    res = MB_SIZE / (n - 1) * (1 + 0.08)  # the lake plus its margin on n nodes
    bathy, _ = multi_basin(MB_SIZE, res)
    res = bathy.resolution[0]
    bf = BruteForce(bathy, MB_ISOBATH, margin=0.75 * MB_SLOPE * res)
    px = bf.band_pixels()
    iso = Isobath(bathy, MB_ISOBATH)
    s = np.linspace(0.0, iso.total_length, MB_STARTS, endpoint=False)
    e, nn, _ = iso.point(s)
    rows, cols = (nn - bathy.y[0]) / res, (e - bathy.x[0]) / res
    starts = [tuple(int(v) for v in px[np.argmin(np.hypot(px[:, 0] - r, px[:, 1] - c))])
              for r, c in zip(rows, cols)]
    spacing_px = iso.total_length / MB_STARTS / res
    t0 = time.perf_counter()
    brute = [c for hl in lists for c in bf.stable_cycles(
        starts, hl, laps=LAPS, neighbourhood=max(6.0, 1.6 * spacing_px))]
    ref_s = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        found, our_starts = ours_at(bathy, lists, MB_ISOBATH)
        times.append(time.perf_counter() - t0)
    ref = reference_cycles(bathy, brute, MB_ISOBATH)
    kept = search(bathy, SearchOptions(isobaths=[MB_ISOBATH], heading_lists=lists))

    def hits(cycles):
        tracks = [(tuple(c.headings), shapely.LineString(c.track)) for c in cycles]
        return sum(1 for h, r in ref if any(
            sorted(h) == sorted(hh) and r.hausdorff_distance(t) <= 3 * res
            for hh, t in tracks))

    return {"n": bathy.depths.shape[0], "res": res, "ref_starts": len(starts),
            "our_starts": our_starts, "lines": bf.lines_drawn, "brute": len(brute),
            "ref": len(ref), "lap_map": hits(found), "kept": hits(kept),
            "kept_total": len(kept), "our_cycles": len(found), "ref_s": ref_s,
            "our_s": statistics.median(times), "our_spread": (min(times), max(times)),
            "our_runs": repeats}


def ours_at(bathy, lists, depth):
    iso = Isobath(bathy, depth)
    found = [c for hl in lists for c in fixed_points(iso, hl)]
    starts = int(sum(iso.length[iso.length >= 4 * iso.grid.cell] // iso.grid.cell))
    return found, starts


def multi_table(rows) -> str:
    lines = ["| grid | heading lists | starts (brute / ours) | brute force cycles / confirmed "
             "by an independent vehicle | reference cycles found (lap map / after discover's "
             "filters) | brute force s | Go-Zone s (median, min-max) | ratio |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['n']} x {r['n']} ({r['res']:.2f} m) | {r['lists']} | {r['ref_starts']} / "
            f"{r['our_starts']:,} | {r['brute']} / {r['ref']} | {r['lap_map']} of {r['ref']} / "
            f"{r['kept']} of {r['ref']} | {r['ref_s']:.1f} | {r['our_s']:.3f} "
            f"({r['our_spread'][0]:.3f}-{r['our_spread'][1]:.3f}) | "
            f"{r['ref_s'] / r['our_s']:,.0f}x |")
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
                    help="grid sizes of the many-basin lake (default 250 500 1000; --quick "
                         "250)")
    ap.add_argument("--basins-only", action="store_true",
                    help="only the many-basin table (its own section of the page)")
    args = ap.parse_args(argv)
    basins = args.basins if args.basins is not None else \
        ([250] if args.quick else [250, 500, 1000])
    if basins:
        mrows = []
        for n in basins:
            r = multi_case(n, LISTS, 1 if args.quick else 3)
            r["lists"] = len(LISTS)
            mrows.append(r)
            print(f"  many basins {n} x {n}: brute force {r['ref_s']:.1f} s, Go-Zone "
                  f"{r['our_s']:.3f} s, {r['lap_map']} / {r['kept']} of {r['ref']} reference "
                  "cycles", file=sys.stderr)
        mout = multi_table(mrows)
        mnote = (f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores"
                 f"{' (--quick)' if args.quick else ''}, one brute-force run, Go-Zone's "
                 "median, while other work shared the machine. The bottom: "
                 "discover.synthetic.multi_basin, a 5 km lake of 12 irregular basins joined by "
                 "1.2 m shallows, its 2 m isobath; the brute force's starts are "
                 f"{MB_STARTS} points along the isobath (60 a basin) and its neighbourhood "
                 "1.6 start spacings. A reference cycle is a brute-force cycle that an "
                 "independent vehicle (Bathymetry.first_crossing, each leg's crossing "
                 "direction read from the water ahead) flown from its bounce and from two "
                 "starts 1.5 cells off converges to, within 4 cells of what the brute force "
                 "saw. Found: within 3 cells (Hausdorff), same heading list; 'after discover's "
                 "filters' is discover.search with its default, scale-free filters.")
        print(mout)
        print(mnote)
        if args.out:
            sys.path.insert(0, HERE)
            from report import write_section
            write_section("discover_basins", "## Discovery on many basins: reference cycles "
                          "found (bench/discover.py --basins)\n\n" + mout + "\n\n" + mnote,
                          args.out)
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
