"""Benchmark: survey points gridded, triangle by triangle beside scipy's griddata.

Measured side by side in one run, on the same points and grid:

- **griddata** (the peer, :func:`scipy.interpolate.griddata`, ``method="linear"``: a
  Delaunay triangulation, then every node located in it and interpolated);
- **Go-Zone** (:meth:`bathymetry.Bathymetry.load` on the point file, which reads it, checks
  it and grids it with :func:`bathymetry.triangles.linear_on_grid`: each triangle fills the
  nodes of its bounding box that lie inside it). The time includes reading the file.

The points are ``N`` uniform soundings of an analytic bottom over 20 x 15 km, written as an
``east north depth`` file; the grid is the default one (a third of the mean point spacing,
at most 2000 nodes a side). "max |error|" is against griddata at every node. The target: 10^5
points in under 10 s.

Usage: ``.venv/bin/python bench/gridding.py [--quick] [--out docs/benchmarks.md]``
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

import numpy as np  # noqa: E402

from bathymetry import Bathymetry  # noqa: E402

ROOT = os.path.dirname(HERE)


def bottom(e, n):
    return 50.0 + 30.0 * np.sin(e / 3000.0) * np.cos(n / 2000.0)


def case(n: int, folder: str) -> dict:
    from scipy.interpolate import griddata

    rng = np.random.default_rng(n)
    east, north = rng.uniform(0, 20_000, n), rng.uniform(0, 15_000, n)
    path = os.path.join(folder, f"survey_{n}.xyz")
    np.savetxt(path, np.column_stack([east, north, bottom(east, north)]), fmt="%.4f")
    t0 = time.perf_counter()
    b = Bathymetry.load(path)
    ours = time.perf_counter() - t0
    gx, gy = np.meshgrid(b.x, b.y)
    t0 = time.perf_counter()
    ref = griddata(b.points[:, :2], b.points[:, 2], (gx, gy), method="linear")
    peer = time.perf_counter() - t0
    both = ~np.isnan(ref)
    same_hull = bool((np.isnan(ref) == np.isnan(b.depths)).all())
    err = float(np.abs(ref[both] - b.depths[both]).max())
    return {"n": n, "grid": b.depths.shape, "res": b.resolution[0], "ours": ours,
            "peer": peer, "err": err, "same_hull": same_hull}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small surveys only, for checking")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks.md"),
                    help="benchmarks page whose section to write ('' to write nothing)")
    args = ap.parse_args(argv)
    sizes = [10_000, 30_000] if args.quick else [10_000, 100_000]
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for n in sizes:
            r = case(n, folder)
            rows.append(r)
            print(f"  {n:,} points: Go-Zone {r['ours']:.1f} s, griddata {r['peer']:.1f} s",
                  file=sys.stderr)
    lines = ["| points | grid | Go-Zone s (read + grid) | griddata s (grid only) | ratio | "
             "max abs error m | same hull |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['n']:,} | {r['grid'][1]} x {r['grid'][0]} ({r['res']:g} m) | "
                     f"{r['ours']:.1f} | {r['peer']:.1f} | {r['peer'] / r['ours']:.1f}x | "
                     f"{r['err']:.1e} | {'yes' if r['same_hull'] else 'NO'} |")
    out = "\n".join(lines)
    note = (f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores"
            f"{' (--quick)' if args.quick else ''}, one run each, while other work shared "
            f"the machine. The target is 10^5 points in under 10 s: "
            f"{'met' if rows[-1]['ours'] < 10 else 'NOT met'} "
            f"({rows[-1]['ours']:.1f} s for {rows[-1]['n']:,}).")
    print(out)
    print(note)
    if args.out:
        sys.path.insert(0, HERE)
        from report import write_section
        write_section("gridding", "## Point files: survey points gridded (bench/gridding.py)"
                      "\n\n" + out + "\n\n" + note, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
