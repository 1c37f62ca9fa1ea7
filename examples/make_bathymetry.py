"""Make the bundled bathymetry point files of the examples (synthetic, seeded, reproducible).

    .venv/bin/python examples/make_bathymetry.py            # writes examples/*_bathy.xyz
    .venv/bin/python examples/make_bathymetry.py --check    # also grids them, checks the cycles

Each area is a depth function of (east, north) built around its mission, sampled like a
single-beam echosounder survey: straight survey lines, a sounding every 1.5 m (Ty Colo) or
5 m (the bay) along them, a small position wobble, and depth noise within +/-2 cm. The files
are what a survey would give; the functions are kept here so that the files can be made
again, byte for byte.

Why the bottoms are terraced rather than planar: a crossing is located where the interpolated
depth meets the isobath, so a depth error of ``dz`` moves it by ``dz / slope``. On the plane
that fits the Ty Colo cycles (``1 + 0.00625 east + 0.005 north``) the +/-2 cm of echosounder
noise alone would move a crossing by up to 4 m. Both areas therefore keep the exact isobath
depths at the zones but put the crossings on marked slopes (drop-offs, 2 to 2.5 cm per
metre), flatter in between, as one would choose isobaths to navigate by. The slopes are
exactly linear around each crossing, as far as the survey's triangles reach, so that the
linear interpolation of the survey is exact there but for the noise.

Ty Colo (examples/ty_colo.yaml): ``depth = 1 + G(east) + H(north)``. ``G`` drops off at the
western shore, where both L cycles' West legs end (1.0 m at a1, 1.3 m at a2); ``H`` is flat
where the cycles run East and West and drops off where their North legs end (1.5 m at c1,
2.0 m at c2). So the isobaths the West legs bounce on run north-south and those the North legs
bounce on run east-west: an L started off its isobaths, or pushed off them by the turns or a
current, comes back to the same corners lap after lap (each bounce forgets most of the error
of the previous one, the contraction that makes a cycle stable; on a plane with parallel
isobaths the error would be kept for ever and the L would walk away). Western and southern
shores, a rock and a hollow away from the legs, deepening to about 2.5 m in the north-east.

Bay (examples/bay.yaml): ``depth = A(east) + B(north)``: the cycles' isobaths are themselves
separable (shallow isobath ``2 + east / 300 + 2 (north - 100) / 150`` at each SW corner, 1.5 m
deeper at the NW corner), so ``A`` steps up 0.5 m at each column of cycles and ``B`` climbs
1.5 m along each row's north legs and 0.5 m between rows. Shores to the south (the dock at
(220, 0) in 1 m of water, the quay at (420, 40)), west and east; open and deep to the north.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SEED = 20240611
NOISE = 0.02  # metres, half-width of the uniform echosounder noise
LAND = 0.6  # metres: how far above the water the shores rise at the survey's edges


# ---------------------------------------------------------------------------------------------
# Building blocks

def hermite(knots):
    """A C1 piecewise-cubic function through ``(t, value, slope)`` knots, linear beyond them.

    Between two knots whose values and slopes agree (``v1 - v0 == m (t1 - t0)``) the cubic is
    that straight line: that is how the slopes are made exactly linear around the crossings.
    """
    t = np.array([k[0] for k in knots], dtype=float)
    v = np.array([k[1] for k in knots], dtype=float)
    m = np.array([k[2] for k in knots], dtype=float)
    assert (np.diff(t) > 0).all()

    def f(s):
        s = np.asarray(s, dtype=float)
        k = np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 2)
        h = t[k + 1] - t[k]
        u = (s - t[k]) / h
        h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
        h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
        inner = h00 * v[k] + h10 * h * m[k] + h01 * v[k + 1] + h11 * h * m[k + 1]
        below = v[0] + m[0] * (s - t[0])
        above = v[-1] + m[-1] * (s - t[-1])
        return np.where(s < t[0], below, np.where(s > t[-1], above, inner))

    return f


def steep(at, value, slope, half, bend, flat):
    """Knots of a drop-off: exactly linear within ``half`` of ``at``, then bending over
    ``bend`` to the ``flat`` slope of the terraces on either side."""
    out = value + slope * half + 0.5 * (slope + flat) * bend
    return [(at - half - bend, 2 * value - out, flat), (at - half, value - slope * half, slope),
            (at + half, value + slope * half, slope), (at + half + bend, out, flat)]


def smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3 - 2 * t)


def bump(e, n, ce, cn, radius, height):
    """A smooth round feature, exactly zero beyond ``radius``: a rock (height < 0) or a hollow."""
    r2 = ((e - ce) ** 2 + (n - cn) ** 2) / radius**2
    return height * np.where(r2 < 1.0, (1.0 - r2) ** 2, 0.0)


def survey_lines(rng, origin, heading, across, length, spacing, step, wobble=0.3):
    """Soundings along parallel lines: ``heading`` (degrees, nautical) of the lines, lines
    ``spacing`` apart covering ``across`` metres to the right of ``origin``, each ``length``
    long, a sounding every ``step`` metres, with the boat's wobble."""
    ue, un = math.sin(math.radians(heading)), math.cos(math.radians(heading))
    re_, rn = un, -ue  # to the right of the heading
    points = []
    for k in range(int(across // spacing) + 1):
        along = np.arange(0.0, length + 1e-9, step)
        along = along + rng.uniform(-0.25, 0.25, along.size) * step
        off = k * spacing + rng.uniform(-wobble, wobble, along.size)
        points.append(np.column_stack([origin[0] + along * ue + off * re_,
                                       origin[1] + along * un + off * rn]))
    return np.concatenate(points)


# ---------------------------------------------------------------------------------------------
# Ty Colo

TY_BOX = (-40.0, -40.0, 136.0, 120.0)  # the cycles span east 0..96, north 0..80


def _ty_east():
    # G(east): a drop-off at the western shore (the west legs' isobaths, at east = 0), then a
    # gentle slope offshore
    knots = [(-30.0, -0.42, 0.01)]
    knots += steep(0.0, 0.0, 0.02, 6.0, 3.0, 0.004)
    knots += [(48.0, 0.3, 0.004), (96.0, 0.5, 0.004), (150.0, 0.72, 0.004)]
    return hermite(knots)


def _ty_north():
    # H(north): flat where the small L runs east and west (north = 0), a drop-off at its north
    # end (north = 40), a terrace where the big L runs east and west (north = 55), a drop-off
    # at its north end (north = 90)
    knots = [(-30.0, -0.1, 0.003), (0.0, 0.0, 0.003)]
    knots += steep(40.0, 0.2, 0.02, 3.0, 2.0, 0.002)
    knots += [(60.0, 0.3, 0.002)]
    knots += steep(90.0, 0.5, 0.02, 3.0, 2.0, 0.003)
    knots += [(130.0, 0.62, 0.003)]
    return hermite(knots)


_TY_G = _ty_east()
_TY_H = _ty_north()


def ty_colo_depth(e, n, land=None):
    """Depth (m) of the synthetic Ty Colo lake at (east, north), before survey noise; land is
    negative (``land``: how high the shores rise, default :data:`LAND`)."""
    land = LAND if land is None else land
    e, n = np.asarray(e, dtype=float), np.asarray(n, dtype=float)
    d = 1.0 + _TY_G(e) + _TY_H(n)
    d = d + bump(e, n, 40.0, 82.0, 14.0, -0.55)    # a rock north of the big L's west leg
    d = d + bump(e, n, 118.0, -8.0, 14.0, 0.35)    # a hollow south-east of the cycles
    d = d + bump(e, n, -22.0, 95.0, 16.0, -0.25)   # a spit off the western shore
    # western and southern shores: the bottom comes up to the shoreline, about 10 m inside
    # the survey's western and southern edges, and land rises beyond it (depth < 0)
    shore = smoothstep((e + 42.0) / 38.0) * smoothstep((n + 42.0) / 36.0)
    return 0.12 + (d - 0.12) * shore - land * (1.0 - shore) ** 4


def ty_colo_points(rng):
    # survey lines across the isobaths (north-east, the slope's direction), 8 m apart
    heading = 45.0
    ue, un = math.sin(math.radians(heading)), math.cos(math.radians(heading))
    x0, y0, x1, y1 = TY_BOX
    # lines start on the north-west/south-east diagonal through the box's south-west corner
    corners = np.array([(x0, y0), (x1, y0), (x0, y1), (x1, y1)])
    along = corners @ (ue, un)
    right = corners @ (un, -ue)
    start_a, start_r = along.min(), right.min()
    origin = (start_a * ue + start_r * un, start_a * un - start_r * ue)
    xy = survey_lines(rng, origin, heading, right.max() - start_r, along.max() - start_a,
                      spacing=8.0, step=1.5)
    inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    xy = xy[inside]
    z = ty_colo_depth(xy[:, 0], xy[:, 1])
    boat = _boat(z, xy, ty_colo_depth)
    return xy[boat], z[boat], xy[~boat], z[~boat]


# ---------------------------------------------------------------------------------------------
# Bay

BAY_BOX = (-110.0, -25.0, 465.0, 570.0)
_COLUMNS = (0.0, 150.0, 300.0)
_ROWS = (100.0, 250.0, 400.0)


def _bay_a():
    # A steps up 0.5 m per column, steep (2.5 cm/m) and linear within 7 m of each west side
    knots = [(-80.0, -0.43, 0.004)]
    for k, x0 in enumerate(_COLUMNS):
        knots += steep(x0, 0.5 * k, 0.025, 7.0, 4.0, 0.0004)
    knots += [(420.0, 1.33, 0.0015)]
    return hermite(knots)


def _bay_b(b0):
    # B climbs 1.5 m along each row's north legs and 0.5 m between rows. Nearly flat within
    # 20 m of the west legs (north = y0, 0.2 cm/m), so that a West leg well off its
    # latitude still meets its isobath; linear within 8.5 m of the north legs' ends (y0 + 40,
    # 2.5 cm/m); the climb itself lies between.
    half, bend = 8.5, 3.0
    knots = [(0.0, b0, 0.012)]  # b0: 1 m of water at the dock
    for k, y0 in enumerate(_ROWS):
        z1 = 2.0 + 2.0 * k
        knots += steep(y0, z1, 0.002, 20.0, bend, 0.0015)
        knots += steep(y0 + 40.0, z1 + 1.5, 0.025, half, bend, 0.0015)
    knots += [(520.0, 8.9, 0.02)]
    return hermite(knots)


_BAY_A = _bay_a()
_BAY_B = _bay_b(1.0 - float(_BAY_A(220.0)))


def bay_depth(e, n, land=None):
    """Depth (m) of the synthetic bay at (east, north), before survey noise; land is negative
    (``land``: how high the shores rise, default :data:`LAND`)."""
    land = LAND if land is None else land
    e, n = np.asarray(e, dtype=float), np.asarray(n, dtype=float)
    d = _BAY_A(e) + _BAY_B(n)
    d = d + bump(e, n, 92.0, 195.0, 20.0, -1.1)    # a shoal between the sw/s and w/c cycles
    d = d + bump(e, n, 245.0, 345.0, 16.0, 1.3)    # a hole between the c/e and n/ne cycles
    d = d + bump(e, n, 400.0, 520.0, 40.0, -1.5)   # a bank in the north-east
    d = d + bump(e, n, 80.0, 505.0, 35.0, 1.0)     # a trough in the north-west
    d = d + bump(e, n, -55.0, 160.0, 25.0, -1.0)   # a shoal off the western shore
    d = d + bump(e, n, 395.0, 200.0, 30.0, 1.0)    # a hollow in the east
    d = d + bump(e, n, 245.0, 60.0, 18.0, -0.6)    # a shoal east of the dock
    # southern shore (rising towards the quay in the south-east), western and eastern shores
    south = -22.0 + 50.0 * smoothstep((e - 330.0) / 90.0)
    shore = (smoothstep((n - south) / 18.0) * smoothstep((e + 115.0) / 40.0)
             * smoothstep((470.0 - e) / 40.0))
    return np.maximum(0.12 + (d - 0.12) * shore - land * (1.0 - shore) ** 4, -land)


def bay_points(rng):
    # survey lines along the southern shore (east-west), 18 m apart over the whole bay, with
    # infill lines between them over the working area of the cycles, and one inshore line
    # along the southern shore
    x0, y0, x1, y1 = BAY_BOX
    main = survey_lines(rng, (x0, y1), 90.0, y1 - y0, x1 - x0, spacing=18.0, step=5.0)
    infill = survey_lines(rng, (-30.0, 469.0), 90.0, 400.0, 400.0, spacing=18.0, step=5.0)
    inshore = survey_lines(rng, (-70.0, -14.0), 90.0, 0.0, 400.0, spacing=18.0, step=5.0)
    xy = np.concatenate([main, infill, inshore])
    inside = (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
    xy = xy[inside]
    z = bay_depth(xy[:, 0], xy[:, 1])
    boat = _boat(z, xy, bay_depth)
    return xy[boat], z[boat], xy[~boat], z[~boat]


# ---------------------------------------------------------------------------------------------
# Files

HEADERS = {
    "ty_colo": """\
# Ty Colo lake (Saint-Renan): synthetic echosounder survey for examples/ty_colo.yaml.
# NOT a real survey: made by examples/make_bathymetry.py (seed {seed}); run it to make it again.
# Columns: east north depth -- metres east and north of the mission origin (lat 48.4310,
# lon -4.6233), water depth in metres, positive down. {count} soundings on survey lines
# running north-east, 8 m apart, one every 1.5 m; depth noise within +/-2 cm.
# The survey covers the south-western part of the lake: shores to the west and south (the
# boat's last soundings at about 0.2 m, then the shore walked with a GPS: land as negative
# depths, up to 0.6 m above the water at the survey's edges), the bottom deepening to
# about 3 m towards the north-east,
# with drop-offs at the isobaths the cycles use (1.0 m at a1, 1.2 m at a2, 1.5 m at c1,
# 2.0 m at c2), a rock north of the big L, a hollow south-east of it, a spit in the west.
""",
    "bay": """\
# A synthetic bay for examples/bay.yaml: echosounder survey, NOT a real one.
# Made by examples/make_bathymetry.py (seed {seed}); run it to make it again.
# Columns: east north depth -- metres east and north of the mission origin (lat 48.3580,
# lon -4.5640), water depth in metres, positive down. {count} soundings on east-west survey
# lines 18 m apart, with infill lines between them over the cycles and an inshore line
# along the southern shore, one every 5 m; depth noise within +/-2 cm. The shores were
# walked with a GPS: land as negative depths, up to 0.6 m above the water.
# Shores to the south (the dock at (220, 0) in 1 m of water, the quay at (420, 40)), west
# and east; the bay deepens northwards in terraces, with drop-offs on the west and north
# sides of the nine cycles where their isobaths are, shoals, hollows and a north-eastern bank.
""",
}


def _boat(z, xy, depth):
    """The soundings the survey boat took: where the water is 0.2 m deep or more once the
    shore's land is left out (the boat's track of the first files, kept so that their
    soundings and their noise stay as they were); the others were surveyed on foot."""
    return depth(xy[:, 0], xy[:, 1], land=0.0) >= 0.2


def make(name, rng, out_dir=HERE):
    """Write ``{name}_bathy.xyz`` into ``out_dir``; returns its path."""
    xy, z, xy_shore, z_shore = (ty_colo_points if name == "ty_colo" else bay_points)(rng)
    z = z + rng.uniform(-NOISE, NOISE, z.size)
    z = np.maximum(z, 0.0)
    # the shores, walked with a GPS: heights of the land as negative depths, drying ground
    # at 0; their own generator, so the boat's soundings are those of the first files
    walk = np.random.default_rng([SEED, len(name)])
    z_shore = np.round(z_shore + walk.uniform(-NOISE, NOISE, z_shore.size), 3)
    xy, z = np.concatenate([xy, xy_shore]), np.concatenate([z, z_shore])
    path = os.path.join(out_dir, f"{name}_bathy.xyz")
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write(HEADERS[name].format(seed=SEED, count=len(z)))
        f.write("# east north depth\n")
        for (e, n), d in zip(xy, z):
            f.write(f"{e:.2f} {n:.2f} {d:.3f}\n")
    return path


# ---------------------------------------------------------------------------------------------
# Checks

def leg_crossings(bathy, mission_path):
    """For each leg of each cycle ending on an isobath: the first crossing from the leg's
    nominal start along its heading, and its distance to the nominal end zone."""
    import yaml

    with open(mission_path, encoding="utf-8") as f:
        mission = yaml.safe_load(f)
    zones = mission["zones"]
    out = []
    for cycle, legs in mission["cycles"].items():
        for leg in legs:
            until = leg["until"]
            if "crosses" not in until:
                continue
            (e0, n0), (e1, n1) = zones[leg["from"]], zones[leg["to"]]
            hit = bathy.first_crossing(e0, n0, leg["heading"], until["crosses"],
                                       until.get("going"), max_distance=200.0, step=0.05)
            miss = math.inf if hit is None else math.hypot(hit[0] - e1, hit[1] - n1)
            out.append((cycle, leg["from"], leg["to"], until["crosses"], hit, miss))
    return out


def check(out_dir=HERE, verbose=True):
    sys.path.insert(0, os.path.dirname(HERE))
    from bathymetry import Bathymetry

    worst = 0.0
    for name, fn, box in (("ty_colo", ty_colo_depth, TY_BOX), ("bay", bay_depth, BAY_BOX)):
        mission = os.path.join(HERE, f"{name}.yaml")
        exact = Bathymetry.from_function(fn, box, 0.25 if name == "ty_colo" else 0.5)
        survey = Bathymetry.load(os.path.join(out_dir, f"{name}_bathy.xyz"))
        if verbose:
            print(survey)
        for label, bathy in (("function", exact), ("survey", survey)):
            rows = leg_crossings(bathy, mission)
            m = max(r[-1] for r in rows)
            if label == "survey":
                worst = max(worst, m)
            if verbose:
                print(f"  {label:8s} worst miss {m:.2f} m over {len(rows)} legs: " + ", ".join(
                    f"{r[1]}->{r[2]} {r[-1]:.2f}" for r in rows))
    return worst


def make_all(out_dir=HERE):
    """Write both files, in this order, from one generator seeded with SEED."""
    rng = np.random.default_rng(SEED)
    return [make(name, rng, out_dir) for name in ("ty_colo", "bay")]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="grid the files, check cycles")
    parser.add_argument("--out", default=HERE, help="folder to write to (default: examples/)")
    args = parser.parse_args(argv)
    for path in make_all(args.out):
        print("wrote", os.path.relpath(path))
    if args.check:
        worst = check(args.out)
        print(f"worst crossing {worst:.2f} m from its zone")
        return 0 if worst <= 2.0 else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
