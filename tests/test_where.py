"""The set of possible positions kept on line (gozone_runtime/where.py; DESIGN section 7).

- (a) flown within the mission's errors, the vehicle is in the set at every observation and no
  reading is found inconsistent: 120 random point vehicles of this file's own (their own
  integration of heading bias, speed factor, turning, current and sounder noise) and 20 of the
  project's simulator, over a bottom built here (a slope up to a shore);
- (b) a sounder lying 1.5 m deep, a stuck sounder and spikes at 0.5 over that slope: a lie is
  caught (``sensor_inconsistent``, or the capped timeout), never a false arrival, and the true
  water under the vehicle never shallower than ``min_depth`` - 0.1 m, the stop included;
- (c) a noise-free sounder over a flat bottom and a steady compass are not inconsistent: the
  missions finish done;
- (d) the bundled missions under default noise finish done with the set (as ``gozone
  simulate`` flies them), seeds 0 to 9;
- the set's cost follows its size: a small set on a huge grid works on a small window;
- the journal holds compact ``where`` records and still resumes; ``/gozone/state`` says where.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bathymetry import Bathymetry
from gozone_runtime.simulate import SimOptions, simulate
from gozone_runtime.supervisor import Supervisor
from gozone_runtime.where import PossiblePositions
from petri.mission_net import build_mission_net
from petri.world import TURN_RATE, Assumptions, mission_world, plan_timeouts
from reasoning import Reasoner, load_mission
from vehicles.protocol import Command
from vehicles.sim import FOLAGA, KinematicSim

ROOT = Path(__file__).resolve().parent.parent
ERR = dict(heading=3.0, speed=0.1, current=0.05, depth=0.1, start=5.0)


def shore(e, n):
    """A slope up to a shore in the west: 3 cm a metre, dry west of e = -20 m, and a slight
    bowl along the north (so the isobaths curve)."""
    return 0.03 * (np.asarray(e, dtype=float) + 20.0) + 2e-5 * np.asarray(n, dtype=float) ** 2


@pytest.fixture(scope="module")
def slope():
    return Bathymetry.from_function(shore, (-60.0, -80.0, 220.0, 80.0), 1.0)


def _unwrap(target, heading):
    return heading + (target - heading + 180.0) % 360.0 - 180.0


class PointVehicle:
    """A vehicle of this test's own, within the errors: it steers to the commanded heading
    (after a delay up to the control period, at a turn rate of TURN_RATE or more), holds a
    heading bias within the heading error that wanders, a speed factor within the speed
    error, and drifts with a current of at most the bound, changing direction."""

    def __init__(self, rng, start, heading, speed, a: Assumptions):
        r = a.start_radius * math.sqrt(rng.random()) * 0.999
        phi = rng.random() * 2 * math.pi
        self.e, self.n = start[0] + r * math.cos(phi), start[1] + r * math.sin(phi)
        self.rng, self.a = rng, a
        self.steer = heading  # where the autopilot is pointing, before the bias
        self.target = heading
        self.speed = speed
        self.delay = 0.0
        self.rate = TURN_RATE * (1.0 + rng.random())
        self.bias = (2 * rng.random() - 1) * a.heading_error
        self.factor = 1.0 + (2 * rng.random() - 1) * a.speed_error
        self.cur = rng.random() * a.current
        self.cur_dir = rng.random() * 360.0

    def command(self, heading):
        if heading != self.target:
            self.target = heading
            self.delay = self.rng.random() * self.a.control_period

    def fly(self, dt, sub=10):
        h = dt / sub
        for _ in range(sub):
            if self.delay > 0:
                self.delay -= h
            else:
                err = (self.target - self.steer + 180.0) % 360.0 - 180.0
                step = min(abs(err), self.rate * h)
                self.steer += math.copysign(step, err) if err else 0.0
            self.bias = float(np.clip(self.bias + self.rng.normal(0, 0.3), -self.a.heading_error,
                                      self.a.heading_error))
            self.factor = float(np.clip(self.factor + self.rng.normal(0, 0.005),
                                        1 - self.a.speed_error, 1 + self.a.speed_error))
            self.cur_dir += self.rng.normal(0, 5.0)
            psi = math.radians(self.steer + self.bias)
            v = self.speed * self.factor
            c = math.radians(self.cur_dir)
            self.e += h * (v * math.sin(psi) + self.cur * math.sin(c))
            self.n += h * (v * math.cos(psi) + self.cur * math.cos(c))


def _legs(rng, n=4):
    """Random legs: (heading, seconds)."""
    return [(float(rng.integers(0, 360)), float(rng.uniform(5.0, 12.0))) for _ in range(n)]


def test_a_point_vehicles_within_the_errors_stay_in_the_set(slope):
    a = Assumptions(speed=1.0, **{k: v for k, v in (("heading_error", 3.0),
                                                    ("speed_error", 0.1), ("current", 0.05),
                                                    ("depth_error", 0.1), ("start_radius", 5.0))})
    rng = np.random.default_rng(20261221)
    period = 0.5
    checked = 0
    for k in range(120):
        start = (float(rng.uniform(60, 140)), float(rng.uniform(-30, 30)))
        legs = _legs(rng, 3)
        v = PointVehicle(rng, start, legs[0][0], 1.0, a)
        where = PossiblePositions(slope, a, start, heading=legs[0][0], speed=1.0)
        noise = rng.uniform(0.0, 0.09)
        for heading, seconds in legs:
            v.command(heading)
            where.command(heading, 1.0)
            for _ in range(int(seconds / period)):
                v.fly(period)
                where.move(period)
                depth = float(shore(v.e, v.n)) + rng.uniform(-noise, noise)
                assert where.reading(where.time, depth), (k, where.time)
                assert where.contains(v.e, v.n), (k, where.time, (v.e, v.n), where.extent)
                checked += 1
        assert where.inconsistent is None and where.rejected == 0, (k, where.inconsistent)
    assert checked > 4_000


def test_a_the_project_simulator_within_the_errors_stays_in_the_set(slope):
    a = Assumptions(speed=0.8)
    rng = np.random.default_rng(7)
    period = 0.2
    for k in range(20):
        start = (float(rng.uniform(60, 140)), float(rng.uniform(-30, 30)))
        legs = _legs(rng, 3)
        c, d = rng.random() * a.current, rng.random() * 2 * math.pi
        bias = (2 * rng.random() - 1) * 2.5  # the compass off: the vehicle steers off too
        sim = KinematicSim(slope, profile=FOLAGA, speed=0.8, east=start[0], north=start[1],
                           heading=legs[0][0], current=(c * math.sin(d), c * math.cos(d)),
                           depth_sigma=0.02, seed=k)
        where = PossiblePositions(slope, a, start, heading=legs[0][0], speed=0.8)
        for heading, seconds in legs:
            sim.command(Command((heading + bias) % 360.0, 0.8))
            where.command(heading, 0.8)
            for _ in range(int(seconds / period)):
                obs = sim.advance(period)
                where.move(period)
                where.reading(where.time, obs.depth)
                assert where.contains(sim.east, sim.north), (k, where.time)
        assert where.inconsistent is None and where.rejected == 0, (k, where.inconsistent)


def test_a_the_set_is_no_bigger_than_the_errors_make_it(slope):
    """Honest but not vacuous: after 30 s east over the slope the set is a few metres across
    the isobaths (the readings) and a few tens along them (speed, heading, current, start)."""
    a = Assumptions(speed=1.0)
    where = PossiblePositions(slope, a, (100.0, 0.0), heading=90.0, speed=1.0)
    for k in range(1, 151):
        where.move(0.2)
        where.reading(where.time, float(shore(100.0 + 0.2 * k, 0.0)))
    where.anchor()
    (e0, n0), (e1, n1) = where.extent
    assert where.contains(130.0, 0.0)
    assert e1 - e0 < 25.0 and n1 - n0 < 25.0, where.extent
    assert not where.contains(130.0, 20.0) and not where.contains(110.0, 0.0)


def test_the_cost_follows_the_set_not_the_grid():
    huge = Bathymetry.from_function(lambda e, n: 5.0 + 0.01 * e + 0 * n,
                                    (0.0, 0.0, 2000.0, 2000.0), 1.0)  # 4 million cells
    where = PossiblePositions(huge, Assumptions(speed=1.0), (1000.0, 1000.0), heading=0.0)
    for _ in range(200):
        where.move(0.2)
        where.reading(where.time, 5.0 + 0.01 * 1000.0)
    h, w = where._cells.shape  # the window the set is kept on
    assert h * w < 3000, (h, w)
    assert where.inconsistent is None


# --- missions flown by the supervisor ------------------------------------------------------

SHORE_MISSION = """gozone: 1
name: shore
speed: 1.0
start: a
detection: {{hysteresis: 0.1, confirm: 3}}
bathymetry: {bathy}
zones:
  a: [120, 0]
  b: [70, 0]
  c: [70, 30]
  d: [100, 30]
  p1: [150, -40]
  p2: [150, -30]
  p3: [160, -30]
  p4: [160, -40]
cycles:
  box:
    - {{from: p1, to: p2, heading: 0, until: {{elapsed: 10}}}}
    - {{from: p2, to: p3, heading: 90, until: {{elapsed: 10}}}}
    - {{from: p3, to: p4, heading: 180, until: {{elapsed: 10}}}}
    - {{from: p4, to: p1, heading: 270, until: {{elapsed: 10}}}}
transitions:
  - {{from: a, to: b, heading: 270, until: {until_ab}}}
  - {{from: b, to: c, heading: 0, until: {{elapsed: 25}}}}
  - {{from: c, to: d, heading: 90, until: {{elapsed: 25}}}}
"""


def _mission(tmp_path, depth_of, until_ab="{crosses: 2.7, going: shallower}"):
    """A mission over a bottom of this test's (a point file), flown as gozone simulate flies
    it: the plan's timeouts capped by the world proof, the set kept on line."""
    e, n = np.meshgrid(np.arange(-60.0, 221.0, 2.0), np.arange(-80.0, 81.0, 2.0))
    d = depth_of(e, n)
    np.savetxt(tmp_path / "bottom.xyz", np.column_stack([e.ravel(), n.ravel(), d.ravel()]),
               fmt="%.4f")
    path = tmp_path / "shore.yaml"
    path.write_text(SHORE_MISSION.format(bathy="bottom.xyz", until_ab=until_ab))
    mission = load_mission(path)
    with Reasoner(mission) as r:
        plan = r.query("reach d")
    bathy = Bathymetry.load(mission.bathymetry)
    world = mission_world(mission, plan, bathy)
    assert world.status == "safe", world.text()
    plan = plan_timeouts(plan, mission, world)
    net = build_mission_net(plan, mission)
    return mission, plan, net, bathy


def _fly(mission, plan, net, bathy, **options):
    z = mission.zones[plan.start]
    where = PossiblePositions.of_mission(mission, plan, bathy)
    report = simulate(net, (z.east, z.north), bathy, SimOptions(**options), where=where)
    return report, where


def _min_true_depth(bathy, report):
    traj = report.trajectory.as_arrays()
    return float(np.nanmin(bathy.depth_many(traj["east"], traj["north"])))


@pytest.fixture(scope="module")
def shore_mission(tmp_path_factory):
    return _mission(tmp_path_factory.mktemp("shore"), shore)


def test_c_a_clean_run_over_the_slope_is_done(shore_mission):
    report, where = _fly(*shore_mission, seed=3)
    assert report.status == "done", (report.cause, report.events)
    assert where.inconsistent is None and where.rejected == 0
    assert where.readings > 300


@pytest.mark.parametrize("case", ["sounder +1.5 m", "stuck sounder", "spikes 0.5"])
def test_b_a_lying_sounder_is_caught_never_a_false_arrival(shore_mission, case):
    mission, plan, net, bathy = shore_mission
    options = {"sounder +1.5 m": dict(faults=("echosounder-bias@20:1.5",)),
               "stuck sounder": dict(faults=("freeze@20",)),
               "spikes 0.5": dict(spikes=0.5)}[case]
    for seed in range(3):
        report, where = _fly(mission, plan, net, bathy, seed=seed, **options)
        # the isobath step's arrival only where the water truly is past the isobath
        for arr in report.arrivals.get("b", []):
            assert float(bathy.depth(arr["east"], arr["north"])) < 2.7 + 0.1, (case, seed, arr)
        assert _min_true_depth(bathy, report) > mission.safety.min_depth - 0.1, (case, seed)
        if case == "spikes 0.5":
            assert report.status in ("done", "aborted"), (case, seed, report.status)
            if report.status == "aborted":
                assert report.cause in ("sensor_inconsistent", "timeout"), report.cause
        else:
            assert report.status == "aborted", (case, seed, report.status)
            assert report.cause in ("sensor_inconsistent", "timeout"), (case, seed, report.cause)
            assert not report.arrivals.get("b"), (case, seed, report.arrivals)
    if case == "sounder +1.5 m":  # over this slope the lie is plain within seconds
        assert report.cause == "sensor_inconsistent"
        assert report.ended_at < 20.0 + 5.0, report.ended_at
        assert any(e["kind"] == "sensor_inconsistent" and "echosounder reading" in e["message"]
                   for e in report.events)


def test_c_a_noise_free_sounder_over_a_flat_bottom_and_a_steady_compass(tmp_path):
    mission, plan, net, bathy = _mission(tmp_path, lambda e, n: 3.0 + 0 * e,
                                         until_ab="{elapsed: 40}")
    for seed in range(3):
        report, where = _fly(mission, plan, net, bathy, seed=seed, noise=0.0, compass_noise=0.0)
        assert report.status == "done", (seed, report.cause, report.events)
        assert where.inconsistent is None and where.rejected == 0


@pytest.mark.parametrize("name, query", [
    ("ty_colo", "loop small_l 2 times then loop big_l 2 times"),
    ("bay", "loop s 1 time then reach dock")])
def test_d_no_false_abort_on_the_bundled_missions(name, query):
    mission = load_mission(ROOT / "examples" / f"{name}.yaml")
    with Reasoner(mission) as r:
        plan = r.query(query)
    bathy = Bathymetry.load(mission.bathymetry)
    plan = plan_timeouts(plan, mission, mission_world(mission, plan, bathy))
    net = build_mission_net(plan, mission)
    for seed in range(10):
        report, where = _fly(mission, plan, net, bathy, seed=seed)
        assert report.status == "done", (name, seed, report.cause, report.events[-3:])
        assert where.inconsistent is None, (name, seed, where.inconsistent)


def test_the_journal_keeps_where_it_can_be_and_still_resumes(shore_mission, tmp_path):
    import json
    mission, plan, net, bathy = shore_mission
    journal = tmp_path / "run.journal"
    z = mission.zones[plan.start]
    where = PossiblePositions.of_mission(mission, plan, bathy)
    report = simulate(net, (z.east, z.north), bathy, SimOptions(seed=1), journal=journal,
                      where=where)
    assert report.status == "done"
    records = [json.loads(line) for line in journal.read_text().splitlines()]
    wheres = [r for r in records if r["kind"] == "where"]
    fires = [r for r in records if r["kind"] == "fire"]
    assert len(wheres) >= len(fires) and len(wheres) < len(records) / 1  # compact
    assert all(set(w) >= {"extent", "cells", "mission_time"} and w["cells"] > 0 for w in wheres)
    assert sum(len(line) for line in journal.read_text().splitlines()) < 200_000
    sup = Supervisor.resume(journal, expect=net)  # the where records change nothing there
    assert [f["transition"] for f in sup.fired] == [f["transition"] for f in report.fired]
    assert sup.state()["where"] is None  # a resumed supervisor has no set (not journaled)
    live = Supervisor(net, where=PossiblePositions.of_mission(mission, plan, bathy))
    state = live.state()["where"]
    assert state["cells"] > 0 and len(state["extent"]) == 2


def test_a_logged_run_replays_its_sensor_inconsistent(shore_mission, tmp_path):
    """The MCAP log of a run with a lying sounder replays to the same firings and the same
    abort when the replay keeps the set too (as gozone replay does)."""
    from gozone_runtime.replay import replay
    from gozone_runtime.view import open_view
    mission, plan, net, bathy = shore_mission
    z = mission.zones[plan.start]
    log = tmp_path / "liar.mcap"
    tele = open_view(net, plan, mission, mcap_path=log)
    rep = simulate(net, (z.east, z.north), bathy,
                   SimOptions(seed=2, faults=("echosounder-bias@20:1.5",)), telemetry=tele,
                   where=PossiblePositions.of_mission(mission, plan, bathy))
    tele.end(rep.status, rep.cause)
    assert rep.cause == "sensor_inconsistent"
    r = replay(net, log, where=PossiblePositions.of_mission(mission, plan, bathy))
    assert r.status == "aborted" and r.cause == "sensor_inconsistent", (r.status, r.cause)
    assert [(f["transition"], f["time"]) for f in r.fired] == \
        [(f["transition"], f["time"]) for f in rep.fired]
