"""Benchmark: supervisor step latency and simulation speed, beside a dict-based FSM.

Measured side by side in one run, on long missions over the bundled bathymetries:

- **Go-Zone**: the validated mission net run by :class:`gozone_runtime.Supervisor` (guards with
  hysteresis and confirmation, secondary states, timeouts, measured durations) in the loop
  with the kinematic simulator;
- **Go-Zone supervisor + on-line set**: the same, with the set of possible positions kept on
  line on the mission's bathymetry (:mod:`gozone_runtime.where`: carried by the commands,
  contracted by each reading, the plausibility of the readings, ``sensor_inconsistent``);
- **dict FSM**: the report's kind of automaton (section 3.4.1: a transition is a start state,
  an end state, a boolean function and a function called), as a plain Python dict from state
  to its transitions, built from the same plan: conditions are bare threshold tests on the
  latest depth or the time in the state, no confirmation, no timeout.

For each: step latency (one observation in, one command out) p50 and p99 over every step of
the run, and the simulation speed with the controller in the loop as a multiple of real time.
Targets: p99 under 100 microseconds, and at least 2000x real time.

Usage: ``.venv/bin/python bench/runtime.py [--laps 30] [--out docs/benchmarks-runtime.md]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from gozone_runtime import Command, Supervisor  # noqa: E402
from gozone_runtime.where import PossiblePositions  # noqa: E402
from petri.mission_net import build_mission_net  # noqa: E402
from petri.validate import validate_mission  # noqa: E402
from reasoning import Reasoner, load_mission  # noqa: E402
from reasoning.mission import Crosses, Elapsed, ElapsedAs  # noqa: E402
from bathymetry import Bathymetry  # noqa: E402
from vehicles.sim import FOLAGA, KinematicSim  # noqa: E402

ROOT = os.path.dirname(HERE)


class DictFSM:
    """The report's automaton: {state: [(condition, next state, call)]} over plan steps."""

    def __init__(self, plan, speed):
        self.table = {}
        self.measured = {}
        steps = plan.steps
        for i, s in enumerate(steps):
            nxt = i + 1
            heading = steps[nxt].heading if nxt < len(steps) else None
            key = (s.source, s.target)
            self.table[i] = [(self._condition(s.until), nxt, self._call(key, heading, speed))]
        self.state, self.t0, self.depth = 0, None, None
        self.command = Command(steps[0].heading, speed)
        self.end = len(steps)

    def _condition(self, u):
        if isinstance(u, Elapsed):
            return lambda fsm, t: t - fsm.t0 >= u.seconds
        if isinstance(u, ElapsedAs):
            return lambda fsm, t: t - fsm.t0 >= fsm.measured.get(u.source, u.default or 1e18)
        if u.going == "shallower":
            return lambda fsm, t: fsm.depth is not None and fsm.depth < u.depth
        return lambda fsm, t: fsm.depth is not None and fsm.depth > u.depth

    def _call(self, key, heading, speed):
        def call(fsm, t):
            fsm.measured.setdefault(key, t - fsm.t0)
            fsm.command = Command(heading, speed) if heading is not None else Command(
                None, 0.0, done=True)
        return call

    @property
    def finished(self):
        return self.state >= self.end

    def step(self, obs):
        if self.t0 is None:
            self.t0 = obs.t
        if obs.depth is not None:
            self.depth = obs.depth
        if self.state < self.end:
            for condition, nxt, call in self.table[self.state]:
                if condition(self, obs.t):
                    call(self, obs.t)
                    self.state, self.t0 = nxt, obs.t
                    break
        return self.command


def fly(controller, vehicle, period, t_max):
    """The run loop, timing each controller step; returns (latencies ns, sim s, wall s)."""
    lat = []
    clock = time.perf_counter_ns
    w0 = time.perf_counter()
    obs = vehicle.observe()
    while True:
        a = clock()
        cmd = controller.step(obs)
        lat.append(clock() - a)
        vehicle.command(cmd)
        if controller.finished or obs.t >= t_max:
            break
        vehicle.advance(period)
        obs = vehicle.observe()
    return lat, obs.t, time.perf_counter() - w0


def case(mission_file, query, bathy_file, seed=0):
    mission = load_mission(os.path.join(ROOT, "examples", mission_file))
    with Reasoner(mission) as r:
        plan = r.query(query)
    net = build_mission_net(plan, mission)
    assert validate_mission(net).status == "ok"
    bathy = Bathymetry.load(os.path.join(ROOT, "examples", bathy_file))
    z = mission.zones[plan.start]
    period = 1.0 / FOLAGA.echosounder_rate

    def vehicle():
        return KinematicSim(bathy, profile=FOLAGA, speed=mission.speed, east=z.east,
                            north=z.north, heading=plan.steps[0].heading, depth_sigma=0.02,
                            seed=seed, record_every=0)
    t_max = 10.0 + sum(t.interval[1] for t in net.transitions.values() if t.role == "timeout")
    rows = []
    online = PossiblePositions.of_mission(mission, plan, bathy)
    for name, controller in (("Go-Zone supervisor", Supervisor(net)),
                             ("Go-Zone supervisor + on-line set", Supervisor(net, where=online)),
                             ("dict FSM (report)", DictFSM(plan, mission.speed))):
        lat, sim_t, wall = fly(controller, vehicle(), period, t_max)
        lat.sort()
        done = controller.done if isinstance(controller, Supervisor) else controller.finished
        if isinstance(controller, Supervisor) and controller.where is not None:
            w = controller.where
            name += f" ({w.count} cells at the end, {w.rejected} of {w.readings} readings refused)"
        rows.append(dict(case=f"{mission_file}: {query}", controller=name, steps=len(lat),
                         p50=lat[len(lat) // 2] / 1e3, p99=lat[int(len(lat) * 0.99)] / 1e3,
                         mean=statistics.fmean(lat) / 1e3, sim=sim_t, wall=wall,
                         speedup=sim_t / wall, done=done))
    return rows


def table(rows) -> str:
    lines = ["| mission and query | controller | steps | p50 us | p99 us | sim time s | "
             "wall s | x real time | finished |", "|" + "---|" * 9]
    for r in rows:
        lines.append(f"| {r['case']} | {r['controller']} | {r['steps']:,} | {r['p50']:.1f} | "
                     f"{r['p99']:.1f} | {r['sim']:.0f} | {r['wall']:.2f} | {r['speedup']:,.0f} | "
                     f"{'yes' if r['done'] else 'no'} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--laps", type=int, default=30)
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks.md"),
                    help="benchmarks page whose section to write ('' to write nothing)")
    args = ap.parse_args(argv)
    rows = []
    load0 = os.getloadavg()[0]
    rows += case("ty_colo.yaml", f"loop small_l {args.laps} times", "ty_colo_bathy.xyz")
    rows += case("bay.yaml", f"survey all {max(1, args.laps // 10)} times", "bay_bathy.xyz")
    out = table(rows)
    print(out)
    note = (f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores, kinematic "
            "simulator at dt = 0.1 s, one observation per echosounder ping (5 Hz), no journal. "
            "The dict FSM has no confirmation, hysteresis or timeout: it is the floor of what a "
            "controller costs, not a peer in robustness. The on-line set (gozone_runtime/where.py, "
            "as gozone simulate and run fly) is carried by every command, contracted by five "
            "readings an anchor (24 cells of travel, at most 30 s) and checks every reading; "
            "its cost follows the set's size, which grows with the errors (the cells at the end "
            f"in its row). Load average {load0:.1f} when the run began and "
            f"{os.getloadavg()[0]:.1f} at its end, on {os.cpu_count()} cores shared with other "
            "work: the supervisor's rows run slower than on a quiet machine, the ratio between "
            "them is the figure to read.")
    if args.out:
        sys.path.insert(0, HERE)
        from report import write_section
        write_section("runtime", "## Runtime: supervisor step latency and simulation speed "
                      "(bench/runtime.py)\n\n" + out + "\n\n" + note, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
