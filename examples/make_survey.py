"""Make the bundled survey of `gozone discover` (synthetic, seeded, reproducible).

    .venv/bin/python examples/make_survey.py          # writes examples/survey.xyz

A lake of about 1.2 km by 0.8 km with a rocky island: the depth grows by 2 cm per metre from
the shore (and from the island's) up to 8 m, its corners rounded over 40 m
(:func:`discover.synthetic.polygon_depths`). Its isobaths are the shoreline's rounded inward
offsets, whose sides run in different directions: fixed heading lists bounce on them in closed
cycles that contract (a round or elliptic lake would only give neutral ones). Land around the
lake is sounded as 0 m, so that the survey says where the shore is.

The file holds one sounding every 10 m on a regular lattice (a gridded survey export), east
north depth in metres, with +/-1 cm of depth noise.
"""

from __future__ import annotations

import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from discover.synthetic import polygon_depths  # noqa: E402

SEED = 20261216
SHORE = [(0, 0), (900, -50), (1100, 400), (700, 750), (250, 650), (-100, 350)]
ISLAND = [(600, 250), (700, 230), (720, 330), (640, 360)]
BOUNDS = (-150, -100, 1150, 800)
SPACING = 10.0


def survey() -> np.ndarray:
    e, n = np.meshgrid(np.arange(BOUNDS[0], BOUNDS[2] + 1e-9, SPACING),
                       np.arange(BOUNDS[1], BOUNDS[3] + 1e-9, SPACING))
    z = polygon_depths(e, n, SHORE, islands=[ISLAND], slope=0.02, max_depth=8.0, smooth=40.0)
    rng = np.random.default_rng(SEED)
    z = np.where(z > 0, np.maximum(z + rng.uniform(-0.01, 0.01, z.shape), 0.001), 0.0)
    return np.column_stack([e.ravel(), n.ravel(), z.ravel()])


def main() -> None:
    pts = survey()
    path = os.path.join(HERE, "survey.xyz")
    with open(path, "w", encoding="ascii") as f:
        f.write("# gozone discover example: a synthetic lake with an island "
                "(examples/make_survey.py)\n# east north depth (m), land at 0 m\n")
        for e, n, z in pts:
            f.write(f"{e:.0f} {n:.0f} {z:.3f}\n")
    print(f"wrote {path}: {len(pts)} soundings")


if __name__ == "__main__":
    main()
