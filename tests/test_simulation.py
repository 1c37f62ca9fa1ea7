"""The mission flies: the validated net on the simulated vehicle over a bathymetry."""

from __future__ import annotations

import json
import re
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gozone_runtime import Observation, Supervisor
from gozone_runtime.loop import run
from gozone_runtime.simulate import SimOptions, make_vehicle, simulate
from petri.mission_net import build_mission_net
from petri.validate import validate_mission
from reasoning import Reasoner, load_mission, parse_mission
from bathymetry import Bathymetry

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"
TY_BATHY = ROOT / "examples" / "ty_colo_bathy.xyz"
EXPERIMENT = "loop small_l 2 times then loop big_l 2 times"


@pytest.fixture(scope="module")
def ty_colo():
    mission = load_mission(TY_COLO)
    with Reasoner(mission) as r:
        yield mission, r, Bathymetry.load(TY_BATHY)


def fly(ty_colo, query, options=None, **kw):
    mission, r, bathy = ty_colo
    plan = r.query(query)
    net = build_mission_net(plan, mission)
    assert validate_mission(net).status == "ok"
    z = mission.zones[plan.start]
    return plan, net, simulate(net, (z.east, z.north), bathy, options or SimOptions(), **kw)


def arrivals_in_plan_order(plan, net, report):
    """The arrival firings, as plan step numbers: exactly 1..n for a mission done as planned."""
    return [f["step"] for f in report.fired if net.transitions[f["transition"]].role == "arrive"]


def test_ty_colo_runs_its_laps_and_its_transition_as_planned(ty_colo):
    plan, net, report = fly(ty_colo, EXPERIMENT)
    assert report.status == "done"
    assert report.laps == {"small_l": 2, "big_l": 2}
    assert arrivals_in_plan_order(plan, net, report) == list(range(1, len(plan.steps) + 1))
    transition = next(i for i, s in enumerate(plan.steps, 1) if s.kind == "transition")
    assert (plan.steps[transition - 1].source, plan.steps[transition - 1].target) == ("c1", "b2")
    assert "b2" in report.arrivals
    # every crossing happened on its isobath, in its direction (the bathymetry's own depth)
    _, _, bathy = ty_colo
    for step in plan.steps:
        u = step.to_dict()["until"]
        if "crosses" not in u:
            continue
        for a in report.arrivals[step.target]:
            d = bathy.depth(a["east"], a["north"])
            assert abs(d - u["crosses"]) < 0.15, (step.target, d, u)


def test_arrivals_converge_from_a_start_off_the_isobath(ty_colo):
    """Started 12 m east and 8 m north of a1, the small L settles on its stable cycle."""
    plan, net, report = fly(ty_colo, "loop small_l 6 times",
                            SimOptions(offset=(12.0, 8.0), noise=0.01, seed=4))
    assert report.status == "done"
    for zone in ("a1", "b1", "c1"):
        spread = report.spread[zone]
        assert len(spread) >= 4
        assert spread[-1] < 0.5 * spread[0] and max(spread[-3:]) < 3.0, (zone, spread)


def test_faulty_echosounder_causes_no_false_firing(ty_colo):
    clean_plan, clean_net, clean = fly(ty_colo, EXPERIMENT, SimOptions(noise=0.0, seed=1))
    for seed in (1, 2, 3):
        options = SimOptions(noise=0.04, dropout=0.2, spikes=0.05, seed=seed)
        plan, net, report = fly(ty_colo, EXPERIMENT, options)
        assert report.status == "done", seed
        assert arrivals_in_plan_order(plan, net, report) == list(range(1, len(plan.steps) + 1))
        assert report.laps == clean.laps
        # crossings land where the clean run's do, give or take what noise can move them
        for zone, arr in clean.arrivals.items():
            for a, b in zip(arr, report.arrivals[zone]):
                assert math.hypot(a["east"] - b["east"], a["north"] - b["north"]) < 8.0, zone


def test_missing_isobath_times_out_and_aborts_with_the_safe_command(ty_colo, tmp_path):
    text = TY_COLO.read_text().replace("until: {crosses: 1.5, going: deeper}",
                                       "until: {crosses: 9.5, going: deeper}")
    bad = tmp_path / "no_isobath.yaml"
    bad.write_text(text.replace("bathymetry: ty_colo_bathy.xyz", f"bathymetry: {TY_BATHY}"))
    p = subprocess.run([sys.executable, "-m", "cli", "simulate", str(bad),
                        "loop small_l 1 time", "--json"], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 1, p.stderr
    doc = json.loads(p.stdout)
    assert doc["status"] == "aborted"
    assert doc["fired"][-1]["transition"] in ("timeout_2", "timeout_2_arming")
    # and the vehicle was told to stop and surface
    mission = parse_mission(bad.read_text(), str(bad), str(tmp_path))
    with Reasoner(mission) as r:
        net = build_mission_net(r.query("loop small_l 1 time"), mission)
    sup = Supervisor(net)
    vehicle = make_vehicle((0.0, 0.0), 90.0, mission.speed, Bathymetry.load(TY_BATHY),
                           SimOptions())
    result = run(sup, vehicle, period=0.2, t_max=5000)
    assert result.status == "aborted" and sup.command.abort and sup.command.surface
    assert vehicle.surfaced and vehicle.stopped


class ManualWindow:
    """The simulator with an operator taking control from t0 to t1 (and holding it still)."""

    def __init__(self, vehicle, t0, t1):
        self.vehicle, self.t0, self.t1 = vehicle, t0, t1

    def observe(self):
        o = self.vehicle.observe()
        manual = self.t0 <= o.t < self.t1
        return Observation(o.t, o.depth, o.heading, manual, o.east, o.north)

    def command(self, cmd):
        o = self.vehicle.observe()
        if self.t0 <= o.t < self.t1:
            from vehicles.protocol import Command
            cmd = Command(cmd.heading, 0.0)  # the operator holds the vehicle
        self.vehicle.command(cmd)

    def advance(self, seconds):
        return self.vehicle.advance(seconds)


def test_manual_control_pauses_and_resumes_the_mission(ty_colo):
    mission, r, bathy = ty_colo
    plan = r.query("loop small_l 2 times")
    net = build_mission_net(plan, mission)
    z = mission.zones[plan.start]

    def flown(window):
        v = make_vehicle((z.east, z.north), plan.steps[0].heading, mission.speed, bathy,
                         SimOptions(noise=0.0))
        sup = Supervisor(net)
        vehicle = ManualWindow(v, *window) if window else v
        return sup, run(sup, vehicle, period=0.2, t_max=5000)

    _, plain = flown(None)
    sup, paused = flown((30.0, 90.0))  # 60 s of manual control during the first leg
    assert plain.status == paused.status == "done"
    assert [f["transition"] for f in paused.fired] == [f["transition"] for f in plain.fired]
    first = paused.fired[0]["t"] - plain.fired[0]["t"]
    assert first == pytest.approx(60.0, abs=0.3)  # the 60 s elapsed leg waited out the pause
    assert all(f["t"] >= 90.0 for f in paused.fired)


def test_a_killed_run_resumes_to_the_same_end(tmp_path):
    query = "loop small_l 6 times then loop big_l 3 times"
    base = [sys.executable, "-m", "cli", "run", str(TY_COLO), query, "--vehicle",
            "sim", "--seed", "3", "--json"]
    full = subprocess.run(base + ["--journal", str(tmp_path / "full.jsonl")],
                          capture_output=True, text=True, timeout=300)
    assert full.returncode == 0, full.stderr
    journal = tmp_path / "killed.jsonl"
    child = subprocess.Popen(base + ["--journal", str(journal), "--pace", "600"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    deadline = time.time() + 120
    try:
        while time.time() < deadline:
            if journal.exists() and journal.read_text().count('"kind":"fire"') >= 12:
                break
            time.sleep(0.02)
        else:
            pytest.fail("the run did not get going")
    finally:
        os.killpg(child.pid, signal.SIGKILL)
        child.wait(timeout=30)
    fires_at_kill = journal.read_text().count('"kind":"fire"')
    total = len(json.loads(full.stdout)["fired"])
    assert 12 <= fires_at_kill < total  # killed mid-mission
    resumed = subprocess.run(base + ["--journal", str(journal), "--resume"],
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    a, b = json.loads(full.stdout), json.loads(resumed.stdout)
    assert b["resumed_from"] == fires_at_kill
    for key in ("status", "sim_time", "fired", "laps", "arrivals", "spread"):
        assert a[key] == b[key], key


def test_simulate_cli_plot_and_log(tmp_path):
    png, csv = tmp_path / "run.png", tmp_path / "run.csv"
    p = subprocess.run([sys.executable, "-m", "cli", "simulate", str(TY_COLO),
                        EXPERIMENT, "--plot", str(png), "--log", str(csv), "--seed", "2",
                        "--json"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["status"] == "done" and doc["sim_time"] > 0 and doc["wall_time"] > 0
    for f in doc["fired"]:
        assert set(f) == {"time", "transition", "step"}
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    rows = csv.read_text().splitlines()
    assert rows[0] == "t,east,north,heading,depth,command_heading,step,thrust,turn"
    assert len(rows) > 1000


@pytest.mark.parametrize("args, fragment", [
    (["--current", "1"], "E,N"),
    (["--dropout", "2"], "probability"),
    (["--model", "submarine"], "invalid choice"),
    (["--bathymetry", "/nonexistent.xyz"], "nonexistent.xyz"),
])
def test_simulate_bad_options_exit_2(args, fragment):
    p = subprocess.run([sys.executable, "-m", "cli", "simulate", str(TY_COLO),
                        "reach b1", *args], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gozone: error: ") and fragment in lines[0]


def test_folaga_model_and_current_still_fly_the_experiment(ty_colo):
    for options in (SimOptions(model="folaga", seed=6), SimOptions(current=(0.05, 0.03), seed=7)):
        plan, net, report = fly(ty_colo, EXPERIMENT, options)
        assert report.status == "done", options
        assert report.laps == {"small_l": 2, "big_l": 2}
        assert arrivals_in_plan_order(plan, net, report) == list(range(1, len(plan.steps) + 1))


# -- land, faults, resume in the same world (issue 8) -------------------------------------

SHORE = """\
gozone: 1
name: shore
speed: 1.0
start: a
{safety}
zones:
  a: [0, 0]
  b: [30, 0]
cycles:
  t:
    - {{from: a, to: b, heading: 90, until: {{elapsed: 80}}}}
    - {{from: b, to: a, heading: 270, until: {{elapsed: 80}}}}
"""


def shore(tmp_path, safety=""):
    """A mission heading east for 80 s at 1 m/s onto a beach: land (depth <= 0) from 60 m."""
    bathy = tmp_path / "shore.xyz"
    if not bathy.exists():
        lines = ["# depth 3 m at a, 5 cm shallower a metre east; land from east 60 m"]
        for e in range(-20, 101, 5):
            for n in range(-20, 21, 5):
                lines.append(f"{e} {n} {3.0 - 0.05 * e:.3f}")
        bathy.write_text("\n".join(lines) + "\n")
    path = tmp_path / f"shore{abs(hash(safety))}.yaml"
    path.write_text(SHORE.format(safety=safety) + f"bathymetry: {bathy}\n")
    mission = load_mission(path)
    with Reasoner(mission) as r:
        net = build_mission_net(r.query("loop t 1 time"), mission)
    return path, mission, net, Bathymetry.load(bathy)


def true_depths(bathy, report):
    traj = report.trajectory.as_arrays()
    return bathy.depth_many(traj["east"], traj["north"])


def test_a_vehicle_that_reaches_land_ends_grounded(tmp_path):
    path, mission, net, bathy = shore(tmp_path, "safety: {min_depth: 0}")
    report = simulate(net, (0.0, 0.0), bathy, SimOptions(seed=2))
    assert report.status == "grounded" and report.cause == "land"
    g = report.grounded
    assert bathy.depth(g["east"], g["north"]) <= 0.0 < bathy.depth(g["east"] - 0.5, g["north"])
    assert 55.0 < g["t"] < 65.0 and g["depth"] <= 0.0
    assert any(e["kind"] == "grounded" for e in report.events)
    d = report.to_dict()
    assert d["status"] == "grounded" and d["grounded"] == g and d["cause"] == "land"
    p = subprocess.run([sys.executable, "-m", "cli", "simulate", str(path),
                        "loop t 1 time"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, p.stderr
    assert p.stdout.startswith("grounded after") and "cause: land" in p.stdout
    assert "grounded at (60." in p.stdout and p.stderr == ""


def test_the_safety_block_stops_the_vehicle_before_land(tmp_path):
    _, mission, net, bathy = shore(tmp_path)          # default safety: min_depth 0.5 m
    report = simulate(net, (0.0, 0.0), bathy, SimOptions(seed=2))
    assert report.status == "aborted" and report.cause == "shallow"
    assert report.grounded is None and min(true_depths(bathy, report)) > 0.0
    # blind from 30 s (1.5 m of water): the lost sounder stops it before min_depth
    report = simulate(net, (0.0, 0.0), bathy, SimOptions(seed=2, faults=("echosounder@30",)))
    assert report.status == "aborted" and report.cause == "echosounder_lost"
    assert report.fired[-1]["time"] - 30.0 <= mission.safety.sensor_timeout + 1.0
    assert report.grounded is None
    assert min(true_depths(bathy, report)) >= mission.safety.min_depth
    assert [f.text() for f in report.faults] == ["echosounder@30"]
    assert report.to_dict()["faults"][0]["text"] == "echosounder@30"


def test_after_an_abort_the_vehicle_flies_on_until_at_rest(tmp_path):
    """The stop holds (thrust 0), the vehicle ascends and loses its way: the run goes on until
    it is at rest at the surface, and that drift is in the trajectory and the log."""
    _, mission, net, bathy = shore(tmp_path)
    log = tmp_path / "run.csv"
    report = simulate(net, (0.0, 0.0), bathy, SimOptions(seed=2), log_path=log)
    assert report.status == "aborted" and report.cause == "shallow"
    rest, ended = report.rest, report.ended_at
    assert rest is not None and ended is not None
    assert rest["t"] >= ended + 10.0 - 1e-9  # the ascent
    traj = report.trajectory.as_arrays()
    assert traj["t"][-1] == pytest.approx(rest["t"], abs=0.11)
    after = traj["t"] > ended
    coast = traj["east"][after].max() - traj["east"][traj["t"] <= ended][-1]
    assert 1.0 < coast < 8.0  # it coasts on a few metres (speed 1 m/s, time constant 5 s)
    assert report.grounded is None and min(true_depths(bathy, report)) > 0.0
    times = [float(r.split(",")[0]) for r in log.read_text().splitlines()[1:]]
    assert max(times) >= rest["t"] - 0.2 > ended
    assert report.to_dict()["rest"] == rest


def test_grounding_while_coming_to_rest_is_grounded(tmp_path):
    _, mission, net, bathy = shore(tmp_path)
    # a current setting onto the beach: the stop comes in time, the drift after it does not
    report = simulate(net, (0.0, 0.0), bathy, SimOptions(seed=2, current=(0.6, 0.0)))
    assert report.status == "grounded" and report.cause == "land"
    assert report.ended_at is not None and report.grounded["t"] > report.ended_at
    event = [e for e in report.events if e["kind"] == "grounded"]
    assert event and "after the abort" in event[0]["message"]


FLAT = """\
gozone: 1
name: flat
speed: 1.0
start: a
zones:
  a: [0, 0]
  b: [40, 0]
  c: [40, 40]
cycles:
  t:
    - {from: a, to: b, heading: 90, until: {elapsed: 40}}
    - {from: b, to: c, heading: 0, until: {elapsed: 40}}
    - {from: c, to: a, heading: 225, until: {elapsed: 56}}
"""


@pytest.mark.parametrize("model", ["kinematic", "folaga"])
def test_a_noise_free_sounder_over_a_flat_bottom_and_a_steady_compass_finish(tmp_path, model):
    """Every ping reads 3.000 m and the compass holds its heading exactly: each sample is new
    by its sequence number, so nothing is lost (freshness is never judged by value)."""
    bathy = tmp_path / "flat.xyz"
    bathy.write_text("\n".join(f"{e} {n} 3.0" for e in range(-40, 121, 10)
                               for n in range(-40, 121, 10)) + "\n")
    path = tmp_path / "flat.yaml"
    path.write_text(FLAT + f"bathymetry: {bathy}\n")
    mission = load_mission(path)
    with Reasoner(mission) as r:
        net = build_mission_net(r.query("loop t 2 times"), mission)
    report = simulate(net, (0.0, 0.0), Bathymetry.load(bathy),
                      SimOptions(seed=1, noise=0.0, compass_noise=0.0, model=model))
    assert report.status == "done", (report.cause, report.events[-3:])
    assert report.laps == {"t": 2}
    readings = {d for _, d, _ in report.depth_log if d is not None}
    assert max(readings) - min(readings) < 1e-9  # the same value, all mission long


def test_simulate_cli_fault_options(tmp_path):
    base = [sys.executable, "-m", "cli", "simulate", str(TY_COLO), "loop small_l 1 time"]
    p = subprocess.run(base + ["--fault", "compass@20+100", "--fault", "clock@5:-30", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, p.stderr
    doc = json.loads(p.stdout)
    assert doc["status"] == "aborted" and doc["cause"] == "compass_lost"
    assert [f["text"] for f in doc["faults"]] == ["compass@20+100", "clock@5:-30"]
    assert any(e["kind"].startswith("clock") for e in doc["events"])
    p = subprocess.run(base + ["--fault", "freeze@20"], capture_output=True, text=True,
                       timeout=120)
    # a frozen sounder still sends samples: no lost sensor (freshness is never judged by
    # value); its isobath never shows and the step's timeout (capped by the bathymetry, or
    # plausibility on line) ends the mission
    assert p.returncode == 1 and "aborted after" in p.stdout, p.stdout
    assert re.search(r"cause: (timeout|sensor_inconsistent)", p.stdout), p.stdout
    assert "faults injected: freeze@20" in p.stdout
    for bad, fragment in (("sonar@3", "unknown fault 'sonar'"), ("clock@3", "clock@T:S"),
                          ("compass@-2", ">= 0")):
        p = subprocess.run(base + ["--fault", bad], capture_output=True, text=True, timeout=120)
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1, p.stderr
        assert lines[0].startswith("gozone: error: ") and fragment in lines[0]


def test_a_clock_fault_run_resumes_to_the_same_end(ty_colo, tmp_path):
    """The clock stepped back makes the vehicle read the same times twice: the resume finds
    the firings by true time all the same."""
    options = SimOptions(seed=5, faults=("clock@100:-60", "clock@400:+3600"))
    _, net, full = fly(ty_colo, "loop small_l 3 times", options,
                       journal=tmp_path / "full.jsonl")
    assert full.status == "done" and full.fired[-1]["time"] > 3600
    journal = tmp_path / "cut.jsonl"
    _, _, cut = fly(ty_colo, "loop small_l 3 times", options, journal=journal, t_max=300.0)
    assert cut.status == "timeout" and 3 <= len(cut.fired) < len(full.fired)
    _, _, resumed = fly(ty_colo, "loop small_l 3 times", options, journal=journal,
                        resume=True)
    assert resumed.resumed_from == len(cut.fired)
    for key in ("status", "fired", "laps", "arrivals"):
        assert getattr(resumed, key) == getattr(full, key), key


def test_resume_refuses_other_simulation_options(tmp_path):
    journal = tmp_path / "run.jsonl"
    base = [sys.executable, "-m", "cli", "run", str(TY_COLO), "loop small_l 1 time",
            "--vehicle", "sim", "--journal", str(journal)]
    p = subprocess.run(base + ["--seed", "3", "--current", "0.02,0"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    before = journal.read_text()
    for other, fragment in ((["--seed", "4", "--current", "0.02,0"], "--seed 3, this resume has 4"),
                            (["--seed", "3"], "--current 0.02,0, this resume has 0,0"),
                            (["--seed", "3", "--current", "0.02,0", "--fault", "compass@9"],
                             "--fault none, this resume has compass@9")):
        p = subprocess.run(base + other + ["--resume"], capture_output=True, text=True,
                           timeout=120)
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1, p.stderr
        assert lines[0].startswith("gozone: error: ") and fragment in lines[0], lines[0]
        assert journal.read_text() == before  # a refused resume writes nothing
    p = subprocess.run(base + ["--seed", "3", "--current", "0.02,0", "--resume"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr


def test_resume_refuses_another_bathymetry(ty_colo, tmp_path):
    from gozone_runtime.journal import JournalError
    mission, r, bathy = ty_colo
    plan = r.query("loop small_l 1 time")
    net = build_mission_net(plan, mission)
    journal = tmp_path / "run.jsonl"
    simulate(net, (0.0, 0.0), bathy, SimOptions(), journal=journal, t_max=100.0)
    deeper = Bathymetry(bathy.x, bathy.y, bathy.depths + 0.1)
    with pytest.raises(JournalError, match="bathymetry"):
        simulate(net, (0.0, 0.0), deeper, SimOptions(), journal=journal, resume=True)


@pytest.mark.parametrize("name, query", [
    ("ty_colo", "loop small_l 2 times then loop big_l 1 time"),
    ("bay", "loop s 1 time then reach dock")])
def test_half_the_readings_spikes_fire_no_arrival_off_its_isobath(name, query):
    """At --spikes 0.5 (half the pings off by 2.5 to 5 m, either way, clamped at the surface)
    the mission still flies, and every isobath arrival is where the true bottom crosses that
    isobath: the true depth at the arrival is on the far side, at most 0.25 m beyond."""
    mission = load_mission(ROOT / "examples" / f"{name}.yaml")
    with Reasoner(mission) as r:
        plan = r.query(query)
    net = build_mission_net(plan, mission)
    bathy = Bathymetry.load(mission.bathymetry)
    z = mission.zones[plan.start]
    steps = {i + 1: s.to_dict()["until"] for i, s in enumerate(plan.steps)}
    checked = 0
    for seed in range(4):
        report = simulate(net, (z.east, z.north), bathy, SimOptions(seed=seed, spikes=0.5))
        assert report.status == "done", (seed, report.cause, report.fired[-2:])
        for arrivals in report.arrivals.values():
            for a in arrivals:
                until = steps[a["step"]]
                if "crosses" not in until:
                    continue
                truth = float(bathy.depth(a["east"], a["north"]))
                beyond = (truth - until["crosses"] if until.get("going") == "deeper"
                          else until["crosses"] - truth)
                assert -0.05 <= beyond <= 0.25, (seed, a, until, truth)
                checked += 1
    assert checked >= 4 * 4


@pytest.mark.parametrize("name, edge", [("ty_colo", "west"), ("ty_colo", "south"),
                                        ("bay", "south")])
def test_the_bundled_bathymetries_hold_their_shores_as_land(name, edge):
    """Land (depth <= 0) along the survey's edge on the shore's side, water where the cycles
    are, and a blind vehicle driven ashore grounds there: "never grounded" means something."""
    bathy = Bathymetry.load(ROOT / "examples" / f"{name}_bathy.xyz")
    depths = np.asarray(bathy.depths, dtype=float)
    assert np.nanmean(depths <= 0.0) > 0.02
    x0, y0 = float(np.min(bathy.x)), float(np.min(bathy.y))
    if name == "ty_colo" and edge == "west":
        ashore = [bathy.depth(x0 + 1.0, n) for n in range(0, 81, 10)]
        afloat = [bathy.depth(1.0, n) for n in range(0, 81, 10)]
    elif name == "ty_colo":
        ashore = [bathy.depth(e, y0 + 1.0) for e in range(0, 97, 12)]
        afloat = [bathy.depth(e, 1.0) for e in range(0, 97, 12)]
    else:
        ashore = [bathy.depth(e, -22.0) for e in range(-60, 201, 20)]  # the beach, 22 m south
        afloat = [bathy.depth(e, 20.0) for e in range(-60, 201, 20)]
    assert max(ashore) <= 0.0 and min(afloat) > 0.2, (ashore, afloat)
