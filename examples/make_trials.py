"""Write a trials log for ``gozone identify`` (docs/campaigns.md): the report's protocol flown
by the Folaga model of eq. 3.6, read by noisy sensors.

    .venv/bin/python examples/make_trials.py [OUT.csv] [--seed N]    # default out/trials.csv

Three straight runs at thrust 0.4, 0.7 and 1 and five turns on the spot at pump commands 0.3,
0.6, 1, -0.5 and -1, each held until the speed settles and followed by coasting; parameters
p1 = 0.25, p2 = 0.3, p5 = 0.08, p6 = 2.5 (not the defaults, so a fit that returns the defaults
is seen). The model is integrated here with scipy's DOP853 at tight tolerances (not with the
project's simulator), and read by a 10 Hz compass with 1.5 deg of noise and a 1 Hz GPS with
0.5 m. The columns are those ``gozone simulate --log`` writes: t, east, north, heading, thrust,
turn (east and north empty between GPS fixes).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

TRUE = (0.25, 0.3, 0.08, 2.5)  # p1, p2, p5, p6


def fly_trials(p=TRUE, seed=1, rate=10.0, gps_rate=1.0, gps_sigma=0.5, compass_sigma=1.5):
    """Rows (t, east, north, heading, thrust, turn), None where the GPS has no fix."""
    p1, p2, p5, p6 = p
    plan = []
    for u0 in (0.4, 0.7, 1.0):
        plan += [(40.0, u0, 0.0), (40.0, 0.0, 0.0)]
    for u1 in (0.3, 0.6, 1.0, -0.5, -1.0):
        plan += [(25.0, 0.0, u1), (25.0, 0.0, 0.0)]

    def f(t, s, u0, u1):  # eq. 3.6, planar: position, heading, speed, turn rate
        _, _, psi, v, r = s
        return [v * math.sin(psi), v * math.cos(psi), r,
                p1 * u0 * abs(u0) - p2 * v * abs(v), p5 * u1 * abs(u1) - p6 * r * abs(r)]

    rng = np.random.default_rng(seed)
    state = [0.0, 0.0, math.radians(30.0), 0.0, 0.0]
    t0, rows = 0.0, []
    every = int(round(rate / gps_rate))
    for duration, u0, u1 in plan:
        n = int(round(duration * rate))
        sol = solve_ivp(f, (t0, t0 + duration), state, args=(u0, u1), method="DOP853",
                        rtol=1e-10, atol=1e-12, dense_output=True)
        for t in t0 + np.arange(n) / rate:
            e, nn, psi, _, _ = sol.sol(t)
            fix = len(rows) % every == 0
            rows.append((float(t), e + rng.normal(0, gps_sigma) if fix else None,
                         nn + rng.normal(0, gps_sigma) if fix else None,
                         (math.degrees(psi) + rng.normal(0, compass_sigma)) % 360.0, u0, u1))
        state = list(sol.sol(t0 + duration))
        t0 += duration
    return rows


def main(argv) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", nargs="?", default=os.path.join("out", "trials.csv"))
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    folder = os.path.dirname(args.output)
    if folder:
        os.makedirs(folder, exist_ok=True)
    rows = fly_trials(seed=args.seed)
    with open(args.output, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "east", "north", "heading", "thrust", "turn"])
        for r in rows:
            w.writerow(["" if v is None else f"{float(v):.6f}" for v in r])
    print(f"wrote {args.output}: {len(rows)} rows, {rows[-1][0] + 0.1:.0f} s of trials")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
