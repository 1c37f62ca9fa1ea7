"""The proof in the world (petri/world.py) on bottoms built here, independently of the code
under test: analytic lakes through Bathymetry.from_function.

The over-approximation is checked by flying random vehicles within the error bounds, on a
point vehicle written here (vectorised with numpy, with its own isobath detector) and on the
project's simulator, and asking that every position at every step lies in the step's set.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bathymetry import Bathymetry
from petri.world import (CONTROL_PERIOD, PING_PERIOD, TURN_RATE, Assumptions, default_timeouts,
                         plan_timeouts, prove_world)
from reasoning.loader import parse_mission
from reasoning.plan import Plan

# A lake with a western shore: land west of east = 25, 1 m at 75, 2 m at 125, 3 m at 175,
# flat north-south; surveyed from east 0 to 300, north -250 to 250.
SLOPE = 0.02


def lake(e, n):
    return -0.5 + SLOPE * e + 0 * n


LAKE = Bathymetry.from_function(lake, (0, -250, 300, 250), 2.0)
EAST_OF = {d: (d + 0.5) / SLOPE for d in (0.6, 1.5, 2.0, 2.5, 3.0, 3.5)}  # where the depth is d


def plan_of(start, steps):
    return Plan.from_dict({"query": "q", "start": start, "steps": [
        {"from": a, "to": b, "kind": "leg", "cycle": "c", "lap": None, "heading": h,
         "cost": cost, "until": until} for a, b, h, until, cost in steps]})


# A small square cycle far from the shore: East to the 3.5 m isobath, North 30 s, West to the
# 3 m isobath, South 30 s.
ZONES = {"a": (EAST_OF[3.0], 0.0), "b": (EAST_OF[3.5], 0.0), "c": (EAST_OF[3.5], 30.0),
         "d": (EAST_OF[3.0], 30.0)}
LAP = [("a", "b", 90.0, {"crosses": 3.5, "going": "deeper"}, 40.0),
       ("b", "c", 0.0, {"elapsed": 30.0}, 30.0),
       ("c", "d", 270.0, {"crosses": 3.0, "going": "shallower"}, 40.0),
       ("d", "a", 180.0, {"elapsed": 30.0}, 30.0)]
ERRORS = dict(speed=1.0, heading_error=3.0, speed_error=0.1, current=0.05, depth_error=0.1,
              start_radius=5.0, min_depth=0.5, hysteresis=0.1, confirm=3)


@pytest.fixture(scope="module")
def two_laps():
    plan = plan_of("a", LAP * 2)
    return plan, prove_world(plan, LAKE, zones=ZONES, assumptions=Assumptions(**ERRORS))


def test_a_small_cycle_far_from_the_shore_is_safe_for_two_laps(two_laps):
    plan, world = two_laps
    assert world.status == "safe", world.text()
    assert len(world.steps) == len(plan.steps)
    # the caps (the survey ends at east 300) leave every step time to meet its isobath
    assert all(s.duration is not None and s.duration[1] <= s.timeout + CONTROL_PERIOD
               for s in world.steps)
    doc = world.to_dict()
    assert doc["status"] == "safe" and doc["assumptions"]["heading"] == 3.0
    for s, p in zip(doc["steps"], plan.steps):
        (e0, n0), (e1, n1) = s["extent"]
        assert s["problems"] == [] and (s["from"], s["to"]) == (p.source, p.target)
        # tight: the isobath legs keep the set within the band between the isobaths (plus
        # the overshoot); north-south the elapsed legs let it grow lap after lap
        assert e1 - e0 < 110 and n1 - n0 < 260
    assert "SAFE" in world.text() and "heading +/-3 deg, speed +/-10%" in world.text()


def test_a_band_along_a_diagonal_isobath_stays_a_band():
    """The lake turned by 45 degrees: the end set of a leg to the isobath is a thin diagonal
    band, far smaller than its bounding box."""
    c, s_ = math.cos(math.radians(45)), math.sin(math.radians(45))
    diag = Bathymetry.from_function(lambda e, n: 1.0 + SLOPE * (c * e + s_ * n),
                                    (-150, -150, 150, 150), 2.0)
    plan = plan_of("a", [("a", "b", 45.0, {"crosses": 1.5, "going": "deeper"}, 50.0)])
    w = prove_world(plan, diag, zones={"a": (0.0, 0.0), "b": (17.7, 17.7)},
                    assumptions=Assumptions(**ERRORS))
    assert w.status == "safe", w.text()
    cells = w.steps[0].cells
    rows, cols = np.nonzero(cells)
    box = (rows.max() - rows.min() + 1) * (cols.max() - cols.min() + 1)
    assert cells.sum() < 0.6 * box


def test_an_unreachable_isobath_is_not_reached():
    plan = plan_of("a", [("a", "b", 90.0, {"crosses": 50.0, "going": "deeper"}, 50.0)])
    w = prove_world(plan, LAKE, zones=ZONES, assumptions=Assumptions(**ERRORS))
    kinds = {p["kind"] for p in w.problems}
    assert "isobath_not_reached" in kinds and w.status == "unsafe"
    p = next(p for p in w.problems if p["kind"] == "isobath_not_reached")
    assert p["step"] == 1 and (p["from"], p["to"]) == ("a", "b") and len(p["at"]) == 2


def test_an_isobath_only_off_the_survey_is_a_defect():
    # 6.5 m lies at east 350, past the survey's eastern edge (300)
    plan = plan_of("a", [("a", "b", 90.0, {"crosses": 6.5, "going": "deeper"}, 100.0)])
    w = prove_world(plan, LAKE, zones=ZONES, assumptions=Assumptions(**ERRORS))
    kinds = {p["kind"] for p in w.problems}
    assert "isobath_not_reached" in kinds and "off_survey" in kinds
    off = next(p for p in w.problems if p["kind"] == "off_survey")
    assert off["at"][0] > 250  # found near the eastern edge


def test_a_shoreward_leg_is_capped_before_the_shallows():
    """West from the 2.5 m isobath to the 2 m one, with a long timeout: the timeout is capped
    where the fastest possible vehicle, plus its stopping distance, would reach 0.6 m."""
    zones = {"b": (EAST_OF[2.5], 0.0), "x": (0.0, 0.0)}
    a = Assumptions(**ERRORS)
    plan = plan_of("b", [("b", "x", 270.0, {"crosses": 2.0, "going": "shallower"}, 60.0)])
    plan = Plan.from_dict({**plan.to_dict(), "steps": [{**plan.steps[0].to_dict(),
                                                        "timeout": 1000.0}]})
    w = prove_world(plan, LAKE, zones=zones, assumptions=a)
    st = w.steps[0]
    assert w.status == "safe", w.text()
    assert st.capped and st.timeout < 1000.0
    # independent bound: from the start disc's western edge at the fastest ground speed, the
    # timeout (plus a control period) and the coasting must end east of the 0.6 m line
    room = (EAST_OF[2.5] - a.start_radius) - EAST_OF[0.6] - a.stop_distance
    latest = room / a.ground_speed - CONTROL_PERIOD
    assert st.timeout <= latest + 1e-6
    assert st.timeout >= latest - 12.0  # and not far below: the set is tight
    capped = plan_timeouts(plan, None, w)
    d = capped.to_dict()["steps"][0]
    assert d["capped"] is True and d["timeout"] == pytest.approx(st.timeout)
    assert "capped" in capped.table()


def test_an_isobath_below_min_depth_is_never_safe():
    zones = {"b": (EAST_OF[2.5], 0.0), "x": (0.0, 0.0)}
    plan = plan_of("b", [("b", "x", 270.0, {"crosses": 0.3, "going": "shallower"}, 60.0)])
    w = prove_world(plan, LAKE, zones=zones, assumptions=Assumptions(**ERRORS))
    kinds = {p["kind"] for p in w.problems}
    assert {"isobath_not_reached", "shallow_reachable"} <= kinds
    # where the proof fails the step keeps its own timeout (validate says it is unsafe)
    assert not w.steps[0].capped and w.steps[0].timeout == 180.0


def test_timeouts_without_a_bathymetry_are_the_nets():
    plan = plan_of("a", LAP)
    assert default_timeouts(plan, 3.0) == [120.0, 90.0, 120.0, 90.0]
    d = plan_timeouts(plan).to_dict()
    assert [s["timeout"] for s in d["steps"]] == [120.0, 90.0, 120.0, 90.0]
    assert not any(s.get("capped") for s in d["steps"])


def test_safety_errors_in_the_mission_file():
    text = """gozone: 1
name: sq
zones: {a: [0, 0], b: [10, 0]}
cycles:
  c:
    - {from: a, to: b, heading: 90, until: {elapsed: 10}}
    - {from: b, to: a, heading: 270, until: {elapsed: 10}}
safety: {errors: {heading: 5, current: 0.0}}
"""
    m = parse_mission(text, "m.yaml")
    a = Assumptions.of(m)
    assert (a.heading_error, a.speed_error, a.current, a.depth_error, a.start_radius) == \
        (5.0, 0.1, 0.0, 0.1, 5.0)
    from reasoning.errors import MissionError
    with pytest.raises(MissionError, match=r"m.yaml:8: safety: errors: speed: must be at most"):
        parse_mission(text.replace("heading: 5", "speed: 3"), "m.yaml")


# --- the over-approximation, flown ----------------------------------------------------------
class PointFleet:
    """N point vehicles flown within the error bounds, each with its own errors varying in time,
    its own echosounder error and an isobath detector written here (arm on the near side past
    the hysteresis, fire after ``confirm`` readings beyond), acting up to a control period late."""

    def __init__(self, n, a: Assumptions, start, heading, rng, dt=0.1):
        self.a, self.rng, self.dt, self.n = a, rng, dt, n
        r = a.start_radius * np.sqrt(rng.random(n))
        th = rng.random(n) * 2 * np.pi
        self.e = start[0] + r * np.cos(th)
        self.n_ = start[1] + r * np.sin(th)
        self.psi = np.full(n, heading, dtype=float)
        # slowly varying errors: an Ornstein-Uhlenbeck-like walk clipped to the bounds
        self.herr = rng.uniform(-1, 1, n)
        self.serr = rng.uniform(-1, 1, n)
        self.cur = rng.uniform(-1, 1, (n, 2))
        self.derr = rng.uniform(-1, 1, n)
        self.phase = rng.random(n) * a.ping_period
        self.rate = a.turn_rate * rng.uniform(1.0, 2.0, n)

    def wander(self, x):
        return np.clip(x + self.rng.normal(0, 0.15, x.shape), -1, 1)

    def fly_step(self, until, heading, depth, t_limit, record, measured=None):
        """Fly one step for every vehicle; record(e, n) at each tick; the step's durations.
        An ``elapsed_as`` step lasts ``measured``: each vehicle's own first run of the step it
        copies."""
        a, n = self.a, self.n
        ended = np.zeros(n, dtype=bool)
        fire_at = np.full(n, np.inf)
        armed = np.zeros(n, dtype=bool)
        count = np.zeros(n, dtype=int)
        delay = self.rng.uniform(0, a.control_period, n)
        next_ping = self.phase.copy()
        t = 0.0
        durations = np.full(n, np.nan)
        crosses = "crosses" in until
        while not ended.all():
            assert t <= t_limit + 1.0, "a vehicle outlived its step's timeout"
            run = ~ended
            # steer toward the heading, rate-limited, then the heading error on top
            err = (heading - self.psi + 180.0) % 360.0 - 180.0
            turn = np.clip(err, -self.rate * self.dt, self.rate * self.dt)
            self.psi = np.where(run, self.psi + turn, self.psi)
            self.herr, self.serr, self.derr = (self.wander(self.herr), self.wander(self.serr),
                                               self.wander(self.derr))
            self.cur = np.clip(self.cur + self.rng.normal(0, 0.1, self.cur.shape), -1, 1)
            cur = self.cur / np.sqrt(2) * a.current  # |current| <= the bound
            h = np.radians(self.psi + a.heading_error * self.herr)
            v = a.speed * (1 + a.speed_error * self.serr)
            de = (v * np.sin(h) + cur[:, 0]) * self.dt
            dn = (v * np.cos(h) + cur[:, 1]) * self.dt
            self.e = np.where(run, self.e + de, self.e)
            self.n_ = np.where(run, self.n_ + dn, self.n_)
            t += self.dt
            record(self.e[run], self.n_[run])
            if crosses:
                d, going = until["crosses"], until.get("going")
                ping = run & (t >= next_ping)
                next_ping = np.where(ping, next_ping + a.ping_period, next_ping)
                reading = depth(self.e, self.n_) + a.depth_error * self.derr
                sign = 1 if going == "deeper" else -1
                near = sign * (d - reading) > a.hysteresis
                beyond = sign * (reading - d) > 0
                arm_now = ping & ~armed
                count = np.where(arm_now, np.where(near, count + 1, 0), count)
                newly = arm_now & (count >= a.confirm)
                armed |= newly
                count = np.where(newly, 0, count)
                cross = ping & armed & ~newly & np.isinf(fire_at)
                count = np.where(cross, np.where(beyond, count + 1, 0), count)
                fire_at = np.where(cross & (count >= a.confirm), t + delay, fire_at)
            else:
                due = measured if "elapsed_as" in until else until["elapsed"]
                fire_at = np.where(np.isinf(fire_at), due + delay, fire_at)
            done = run & (t >= fire_at)
            durations = np.where(done, t, durations)
            ended |= done
        return durations


def test_point_vehicles_stay_inside_the_set(two_laps):
    plan, world = two_laps
    a = world.assumptions
    rng = np.random.default_rng(20261221)
    fleet = PointFleet(1000, a, ZONES["a"], plan.steps[0].heading, rng)
    timeouts = [s.timeout for s in world.steps]
    for k, s in enumerate(plan.steps):
        outside = []

        def record(e, n):
            inside = world.contains(k, e, n)
            if not inside.all():
                outside.append((e[~inside][0], n[~inside][0]))
        until = s.to_dict()["until"]
        fleet.fly_step(until, s.heading, LAKE.depth_many, timeouts[k], record)
        assert not outside, f"step {k + 1}: a vehicle at {outside[0]} is outside the set"


# An L-like lap with a copied duration: East to the 3.5 m isobath (measured), North 30 s, West
# for as long as the East leg took, South 30 s.
COPY_LAP = [("a", "b", 90.0, {"crosses": 3.5, "going": "deeper"}, 40.0),
            ("b", "c", 0.0, {"elapsed": 30.0}, 30.0),
            ("c", "d", 270.0, {"elapsed_as": ["a", "b"]}, 40.0),
            ("d", "a", 180.0, {"elapsed": 30.0}, 30.0)]


@pytest.fixture(scope="module")
def copied():
    plan = plan_of("a", COPY_LAP)
    a = Assumptions(**ERRORS)
    return (plan, prove_world(plan, LAKE, zones=ZONES, assumptions=a),
            prove_world(plan, LAKE, zones=ZONES, assumptions=a, coupled=False))


def test_an_elapsed_as_step_is_tied_to_its_measured_step(copied):
    """Each vehicle flies the copy for its own measured time: the coupled set is within the
    loose one (any measured time from anywhere) at every step, and smaller from the copy on."""
    plan, tied, loose = copied
    assert tied.status == loose.status == "safe", (tied.text(), loose.text())
    for k, (s, t) in enumerate(zip(tied.steps, loose.steps)):
        assert not (s.cells & ~t.cells).any(), f"step {k + 1} grew"
    assert tied.steps[2].cells.sum() < 0.95 * loose.steps[2].cells.sum()
    (lo, hi), (lo_l, hi_l) = tied.steps[2].duration, loose.steps[2].duration
    assert lo_l <= lo < hi <= hi_l


def test_point_vehicles_stay_inside_the_coupled_set(copied):
    """A thousand vehicles, each flying the copy for as long as its own East leg took."""
    plan, world, _ = copied
    rng = np.random.default_rng(15)
    fleet = PointFleet(1000, world.assumptions, ZONES["a"], plan.steps[0].heading, rng)
    first: dict = {}
    for k, s in enumerate(plan.steps):
        outside = []

        def record(e, n):
            inside = world.contains(k, e, n)
            if not inside.all():
                outside.append((e[~inside][0], n[~inside][0]))
        until = s.to_dict()["until"]
        measured = first.get(tuple(until["elapsed_as"])) if "elapsed_as" in until else None
        took = fleet.fly_step(until, s.heading, LAKE.depth_many, world.steps[k].timeout, record,
                              measured)
        first.setdefault((s.source, s.target), took)
        assert not outside, f"step {k + 1}: a vehicle at {outside[0]} is outside the set"
    # the fleet spans the measured window: the coupling was exercised, not dodged
    east = first[("a", "b")]
    assert east.max() - east.min() > 5.0


def test_the_slowest_turns_stay_inside_the_set():
    """The turn's time budget (at most a control period on the old heading, then TURN_RATE):
    vehicles at its very edge (the command a full control period late, turning at exactly
    TURN_RATE, constant extreme heading, speed and current errors) fly a North leg then a
    U-turn South, every tick inside the set; and the budget tightens the set."""
    import petri.world as W

    a = Assumptions(**ERRORS)
    zones = {"a": (EAST_OF[2.5], 0.0), "b": (EAST_OF[2.5], 20.0), "c": (EAST_OF[2.5], -10.0)}
    plan = plan_of("a", [("a", "b", 0.0, {"elapsed": 20.0}, 20.0),
                         ("b", "c", 180.0, {"elapsed": 30.0}, 30.0)])
    world = prove_world(plan, LAKE, zones=zones, assumptions=a)
    assert world.status == "safe", world.text()
    # every combination of the extremes, flown together (vectorised), 0.02 s a tick
    combos = np.array([(he, se, ca, late, sa) for he in (-1, 0, 1) for se in (-1, 1)
                       for ca in range(0, 360, 45)
                       for late, sa in [(CONTROL_PERIOD, q) for q in range(0, 360, 90)]
                       + [(0.0, 0)]], dtype=float)
    he, se, ca, late, sa = combos.T
    e = zones["a"][0] + a.start_radius * np.sin(np.radians(sa))
    n = zones["a"][1] + a.start_radius * np.cos(np.radians(sa))
    cur_e, cur_n = a.current * np.sin(np.radians(ca)), a.current * np.cos(np.radians(ca))
    v = a.speed * (1 + se * a.speed_error)
    psi = np.zeros(len(combos))
    dt, outside = 0.02, []
    for k, length in ((0, 20.0), (1, 30.0 + CONTROL_PERIOD)):
        for tick in range(1, int(round(length / dt)) + 1):
            t = tick * dt
            if k == 1:  # the command arrives after ``late``: turn to port at the rate
                psi = np.where(t > late, np.maximum(psi - TURN_RATE * dt, -180.0), psi)
            h = np.radians(psi + he * a.heading_error)
            e = e + (v * np.sin(h) + cur_e) * dt
            n = n + (v * np.cos(h) + cur_n) * dt
            inside = world.contains(k, e, n)
            if not inside.all():
                outside.append((k + 1, round(t, 2), combos[~inside][0].tolist()))
    assert not outside, outside[:3]
    loose = W._Motion(a, 0.0, 180.0)
    loose.slack = []
    start = world.raster.disc(*zones["b"], 3.0)
    tight = W._Motion(a, 0.0, 180.0).sweep(world.raster, start, 0.0, 25.0)
    assert tight.sum() < 0.95 * loose.sweep(world.raster, start, 0.0, 25.0).sum()


def test_simulated_vehicles_stay_inside_the_set(two_laps):
    """The project's kinematic simulator (and supervisor), flown with currents and start
    offsets within the bounds: every recorded position inside its step's set. Ten runs (each
    a few thousand simulated steps), the point fleet above being the thousand."""
    from gozone_runtime.simulate import SimOptions, simulate
    from petri.mission_net import build_mission_net

    plan, world = two_laps
    net = build_mission_net(plan_timeouts(plan, None, world), speed=1.0, hysteresis=0.1,
                            confirm=3)
    rng = np.random.default_rng(7)
    for run in range(10):
        r = 5.0 * math.sqrt(rng.random())
        th = rng.random() * 2 * math.pi
        c = 0.05 * math.sqrt(rng.random())
        ct = rng.random() * 2 * math.pi
        opts = SimOptions(seed=run, noise=0.01, current=(c * math.cos(ct), c * math.sin(ct)),
                          offset=(r * math.cos(th), r * math.sin(th)))
        rep = simulate(net, ZONES["a"], LAKE, opts)
        assert rep.status == "done", (rep.status, rep.cause)
        tr = rep.trajectory.as_arrays()
        t, e, n = (np.asarray(tr[k]) for k in ("t", "east", "north"))
        ends = [tt for f, tt in zip(rep.fired, rep.true_times)
                if f["transition"].startswith("arrive")]
        assert len(ends) == len(plan.steps)
        k = np.searchsorted(np.asarray(ends), t, side="left")  # step k (0-based) until its end
        for step in range(len(plan.steps)):
            sel = k == step
            inside = world.contains(step, e[sel], n[sel])
            assert inside.all(), (run, step + 1, e[sel][~inside][:1], n[sel][~inside][:1])


# --- the command line ---------------------------------------------------------------------------
MISSION = """gozone: 1
name: lake
speed: 1.0
bathymetry: lake.xyz
zones:
  a: [175, 0]
  b: [200, 0]
  c: [200, 30]
  d: [175, 30]
cycles:
  sq:
    - {from: a, to: b, heading: 90, until: {crosses: 3.5, going: deeper}, cost: 40}
    - {from: b, to: c, heading: 0, until: {elapsed: 30}}
    - {from: c, to: d, heading: 270, until: {crosses: 3.0, going: shallower}, cost: 40}
    - {from: d, to: a, heading: 180, until: {elapsed: 30}}
"""


@pytest.fixture(scope="module")
def lake_mission(tmp_path_factory):
    d = tmp_path_factory.mktemp("lake")
    # a smaller survey than LAKE's (the point file is gridded at 1 m): one lap fits in it
    xs, ys = np.meshgrid(np.arange(0, 261, 5.0), np.arange(-80, 81, 5.0))
    np.savetxt(d / "lake.xyz", np.column_stack([xs.ravel(), ys.ravel(),
                                                lake(xs, ys).ravel()]), fmt="%.4f")
    (d / "lake.yaml").write_text(MISSION)
    (d / "shore.yaml").write_text(MISSION.replace("{crosses: 3.0, going: shallower}, cost: 40",
                                                  "{crosses: 0.3, going: shallower}, cost: 40"))
    return d


def _gozone(*args):
    import io
    import json
    from contextlib import redirect_stdout

    from cli.main import main
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main([str(a) for a in args])
    text = buf.getvalue()
    return code, (json.loads(text) if "--json" in args else text)


def test_validate_proves_the_world_and_plots_it(lake_mission, tmp_path):
    code, doc = _gozone("validate", lake_mission / "lake.yaml", "loop sq 1 time", "--json",
                        "--plot", tmp_path / "world.png")
    assert code == 0, doc["defects"]
    w = doc["world"]
    assert w["status"] == "safe" and w["bathymetry"] == "lake.xyz"
    assert len(w["steps"]) == 4 and all(s["problems"] == [] for s in w["steps"])
    assert {"heading", "speed", "current", "depth", "start"} <= set(w["assumptions"])
    assert (tmp_path / "world.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, text = _gozone("validate", lake_mission / "lake.yaml", "loop sq 1 time")
    assert code == 0 and "SOUND" in text
    assert "world: on lake.xyz, heading +/-3 deg, speed +/-10%, current <= 0.05 m/s, " \
           "depth +/-0.1 m: SAFE" in text
    # the plan and the net carry every timeout, the capped ones marked
    code, plan = _gozone("query", lake_mission / "lake.yaml", "loop sq 1 time", "--json")
    caps = [(s["timeout"], s.get("capped", False)) for s in plan["steps"]]
    assert [round(t, 6) for t, _ in caps] == [round(s["timeout"], 6) for s in w["steps"]]
    code, net = _gozone("net", lake_mission / "lake.yaml", "loop sq 1 time", "--json")
    timeouts = sorted(t["interval"][0] for t in net["transitions"]
                      if t["role"] == "timeout" and t["interval"][0] > 0)
    assert timeouts == sorted(t for t, _ in caps)


def test_validate_an_unsafe_world_exits_1(lake_mission):
    code, doc = _gozone("validate", lake_mission / "shore.yaml", "loop sq 1 time", "--json")
    assert code == 1 and doc["status"] == "defects" and doc["world"]["status"] == "unsafe"
    kinds = {d["kind"] for d in doc["defects"]}
    assert "isobath_not_reached" in kinds
    code, text = _gozone("validate", lake_mission / "shore.yaml", "loop sq 1 time")
    assert code == 1 and "SOUND" not in text and "UNSAFE" in text


def test_validate_without_a_bathymetry_covers_the_net_alone(lake_mission, tmp_path):
    bare = tmp_path / "bare.yaml"
    bare.write_text(MISSION.replace("bathymetry: lake.xyz\n", ""))
    code, text = _gozone("validate", bare, "loop sq 1 time")
    assert code == 0 and "SOUND (the net alone: no bathymetry, the world is unknown)" in text
    code, doc = _gozone("validate", bare, "loop sq 1 time", "--json")
    assert doc["world"]["status"] == "unknown"
    # --bathymetry brings the world in
    code, doc = _gozone("validate", bare, "loop sq 1 time", "--json", "--bathymetry",
                        lake_mission / "lake.xyz")
    assert code == 0 and doc["world"]["status"] == "safe"
    assert _gozone("validate", bare, "loop sq 1 time", "--plot", tmp_path / "x.png")[0] == 2
