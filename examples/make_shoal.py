"""Make the bathymetry of examples/shoal.yaml, a mission that proves SAFE (synthetic, seeded).

    .venv/bin/python examples/make_shoal.py            # writes examples/shoal_bathy.xyz
    .venv/bin/python examples/make_shoal.py --check    # also grids it and proves the mission

The bundled report-sized missions (ty_colo.yaml, bay.yaml) are UNSAFE under the default
``safety.errors`` (docs/nets.md, "What a safe mission needs"). This area and its mission are
laid out as an operator would for those errors:

- a straight western shore with a shallow shelf, the shoal, 1.1 to 1.4 m deep for some 80 m
  (the safe ground beyond the shoreward leg's isobath: deeper than ``min_depth`` + the depth
  error + the stopping distance for as far as the fastest vehicle may overrun before the
  slowest has met the isobath);
- a drop-off at east = 0 from the shoal to a terrace 2.6 to 2.7 m deep (the 2 m isobath of the
  West leg, on an exactly linear 10 cm/m slope), a second drop-off at east = 50 to a basin
  about 4 m deep (the 3.3 m isobath of the East leg, 10 cm/m too);
- the cycle bounces between the two: East until deeper than 3.3 m, North 40 s, West until
  shallower than 2 m, South 40 s. Each isobath leg forgets the east-west error of the legs
  before it, so the cycle comes back across the shore to the same two isobaths lap after lap;
  along the shore (north-south) nothing is measured and the set of possible positions widens
  with each lap, which the straight shore and the survey's length allow for a few laps;
- a rock in the north-east of the basin, a hollow in the south-east, both off the cycle's sets.

``depth = A(east) + B(north) + features``; ``A`` is a C1 piecewise cubic (the building blocks
of make_bathymetry.py), ``B`` a gentle along-shore slope (0.08 cm/m). Sampled like a
single-beam survey: east-west lines 15 m apart, a sounding every 4 m along them, depth noise
within +/-2 cm; the shore walked with a GPS (land as negative depths). The point density makes
the default grid 2 m: the proof's cells, two laps proved in about a second.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from make_bathymetry import LAND, NOISE, bump, hermite, steep, survey_lines  # noqa: E402

SEED = 20261221
BOX = (-130.0, -200.0, 250.0, 230.0)  # east 0..50 and north 0..30 for the cycle's zones


def _across():
    # A(east): land west of -100, the shoal, the 2 m drop-off at 0, the terrace, the 3.3 m
    # drop-off at 50, the basin
    knots = [(-140.0, -1.0, 0.03), (-100.0, 0.0, 0.04), (-88.0, 0.8, 0.03),
             (-75.0, 1.1, 0.004)]
    knots += steep(0.0, 2.0, 0.1, 4.0, 4.0, 0.003)
    knots += steep(50.0, 3.3, 0.1, 4.0, 4.0, 0.004)
    knots += [(120.0, 4.2, 0.003), (270.0, 4.5, 0.002)]
    return hermite(knots)


_A = _across()


def shoal_depth(e, n, land=None):
    """Depth (m) of the synthetic shore at (east, north), before survey noise; land is
    negative, at most ``land`` (default :data:`make_bathymetry.LAND`) above the water."""
    land = LAND if land is None else land
    e, n = np.asarray(e, dtype=float), np.asarray(n, dtype=float)
    d = _A(e) + 0.0008 * n
    d = d + bump(e, n, 205.0, 175.0, 35.0, -2.6)   # a rock in the north-east of the basin
    d = d + bump(e, n, 170.0, -140.0, 30.0, 0.8)   # a hollow in the south-east
    return np.maximum(d, -land)


def shoal_points(rng):
    """The survey's soundings ``(east, north, depth)``, noise included."""
    x0, y0, x1, y1 = BOX
    xy = survey_lines(rng, (x0, y1), 90.0, y1 - y0, x1 - x0, spacing=15.0, step=4.0)
    inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    xy = xy[inside]
    z = shoal_depth(xy[:, 0], xy[:, 1])
    z = z + rng.uniform(-NOISE, NOISE, z.size)
    # the boat's soundings (positive depths) and the shore walked with a GPS (drying ground
    # at 0, land as negative depths)
    z = np.where(z > 0.2, z, np.minimum(z, 0.0))
    return xy, z


HEADER = """\
# A synthetic western shore for examples/shoal.yaml: echosounder survey, NOT a real one.
# Made by examples/make_shoal.py (seed {seed}); run it to make it again.
# Columns: east north depth -- metres east and north of the mission origin (lat 48.3520,
# lon -4.5500), water depth in metres, positive down. {count} soundings on east-west survey
# lines 15 m apart, one every 4 m; depth noise within +/-2 cm. The shore was walked with a
# GPS: land as negative depths, up to 0.6 m above the water.
# Land west of east = -100, a shallow shelf (the shoal, 1.1 to 1.4 m) to a drop-off at
# east = 0 (the 2 m isobath), a terrace 2.6 to 2.7 m deep, a drop-off at east = 50 (the 3.3 m
# isobath) to a basin about 4 m deep, with a rock in its north-east and a hollow in its
# south-east.
"""


def make(out_dir=HERE):
    """Write ``shoal_bathy.xyz`` into ``out_dir``; returns its path."""
    xy, z = shoal_points(np.random.default_rng(SEED))
    path = os.path.join(out_dir, "shoal_bathy.xyz")
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write(HEADER.format(seed=SEED, count=len(z)))
        f.write("# east north depth\n")
        for (e, n), d in zip(xy, z):
            f.write(f"{e:.2f} {n:.2f} {d:.3f}\n")
    return path


def check(path, query="loop shore 2 times"):
    """Grid the file, prove the mission's plan for ``query`` on it; the proof's status."""
    import time

    sys.path.insert(0, os.path.dirname(HERE))
    from bathymetry import Bathymetry
    from petri.world import mission_world
    from reasoning import Reasoner, load_mission

    mission = load_mission(os.path.join(HERE, "shoal.yaml"))
    bathy = Bathymetry.load(path, origin=mission.origin)
    print(bathy)
    with Reasoner(mission) as r:
        plan = r.query(query)
    t = time.perf_counter()
    world = mission_world(mission, plan, bathy, name=os.path.basename(path))
    print(f"{query}: {world.text().splitlines()[0]} ({time.perf_counter() - t:.1f} s)")
    return world.status


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="grid the file, prove the mission")
    parser.add_argument("--out", default=HERE, help="folder to write to (default: examples/)")
    args = parser.parse_args(argv)
    path = make(args.out)
    print("wrote", os.path.relpath(path))
    if args.check:
        return 0 if check(path) == "safe" else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
