"""The mission net: built from plans, proved sound, defects found, exported and read back."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from petri.explore import explore
from petri.export import ExportError, dot_available, dot_text, render_svg, tina_text
from petri.guards import (AfterElapsed, AfterMeasured, Finish, IsobathCrossing, NearSide,
                          SafeAbort, Steer, Timeout)
from petri.mission_net import MissionNet, build_mission_net
from petri.pnml import parse_pnml, pnml_string
from petri.validate import validate_mission, validate_net
from reasoning import Reasoner, load_mission
from reasoning.plan import Plan

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"
PNML_NS = "{http://www.pnml.org/version-2009/grammar/pnml}"


@pytest.fixture(scope="module")
def ty_colo():
    mission = load_mission(TY_COLO)
    with Reasoner(mission) as reasoner:
        yield mission, reasoner


def plan_of(ty_colo, query):
    mission, reasoner = ty_colo
    return mission, reasoner.query(query)


def step(source, target, until, heading=0.0, cost=10.0, **extra):
    d = {"from": source, "to": target, "kind": "leg", "cycle": None, "lap": None,
         "heading": heading, "until": until, "cost": cost}
    d.update(extra)
    return d


def hand_plan(steps, start=None, avoid=()):
    return Plan.from_dict({"query": "hand-made", "start": start or steps[0]["from"],
                           "steps": steps, "avoid": list(avoid)})


# --- structure ------------------------------------------------------------------------------
def test_one_place_per_step_with_secondary_states(ty_colo):
    mission, plan = plan_of(ty_colo, "loop small_l 2 times then loop big_l 2 times")
    net = build_mission_net(plan, mission)
    steps = [p for p in net.places.values() if p.role == "step"]
    arming = [p for p in net.places.values() if p.role == "arming"]
    assert len(steps) == len(plan.steps)
    crosses = [s for s in plan.steps if "crosses" in s.to_dict()["until"]]
    assert len(arming) == len(crosses) > 0
    assert {"done", "abort"} <= set(net.places)
    marked = [p.id for p in net.places.values() if p.tokens]
    # only the first step's entry place, and the default endurance clock
    assert marked == [next(iter(net.places)), "endurance"]
    assert net.safety["max_duration_default"] is True
    laps = {p.lap for p in steps}
    assert laps == {None, 1, 2}  # laps unrolled, numbered in the places


def test_guards_intervals_and_actions_follow_the_plan(ty_colo):
    mission, plan = plan_of(ty_colo, "loop small_l 1 time then reach b2")
    net = build_mission_net(plan, mission)
    arrivals = [t for t in net.transitions.values() if t.role == "arrive"]
    assert len(arrivals) == len(plan.steps)
    f = mission.timeout_factor
    for i, (t, s) in enumerate(zip(arrivals, plan.steps)):
        u = s.to_dict()["until"]
        assert not isinstance(t.guard, str) and t.guard is not None
        timeout = net.transitions[t.id.replace("arrive", "timeout")]
        assert isinstance(timeout.action, SafeAbort) and timeout.outputs == {"abort": 1}
        if "crosses" in u:
            # the step's clock runs from the step's start, through the arming, to `late`
            clock = net.transitions[t.id.replace("arrive", "clock")]
            assert isinstance(clock.guard, Timeout) and clock.interval == (f * s.cost,) * 2
            late = next(iter(clock.outputs))
            assert late in timeout.inputs and timeout.interval == (0.0, 0.0)
            assert set(clock.inputs) < set(t.inputs)  # the arrival takes the clock along
        else:
            assert isinstance(timeout.guard, Timeout)
        if "elapsed" in u:
            assert isinstance(t.guard, AfterElapsed)
            assert t.interval == (u["elapsed"], u["elapsed"])
            assert timeout.interval == (f * u["elapsed"],) * 2
        elif "crosses" in u:
            assert isinstance(t.guard, IsobathCrossing)
            assert t.guard.depth == u["crosses"] and t.guard.going == u.get("going")
            assert t.guard.hysteresis == mission.detection.hysteresis
            assert t.guard.confirm == mission.detection.confirm
            arm = net.transitions[t.id.replace("arrive", "arm")]
            assert isinstance(arm.guard, NearSide) and arm.guard.depth == u["crosses"]
            # a sensor event: any time from the arming on; the step's timeout bounds it
            assert t.interval == (0.0, math.inf) and arm.interval == (0.0, math.inf)
        else:
            assert isinstance(t.guard, AfterMeasured)
            assert t.guard.source == tuple(u["elapsed_as"])
        if i + 1 < len(plan.steps):
            assert isinstance(t.action, Steer)
            assert t.action.heading == plan.steps[i + 1].heading
            assert t.action.speed == mission.speed
        else:
            assert isinstance(t.action, Finish) and t.outputs == {"done": 1}
    assert isinstance(net.initial_action, Steer)
    assert net.initial_action.heading == plan.steps[0].heading
    # b1 -> c1 is measured once for the elapsed_as leg c1 -> d1
    writers = [t.id for t in arrivals if getattr(t.action, "measure", None) == "duration_b1_c1"]
    assert writers and net.variables == {"duration_b1_c1"}


def test_snakes_structure_agrees_with_our_explorer(ty_colo):
    from snakes.nets import StateGraph
    mission, plan = plan_of(ty_colo, "loop small_l 1 time then reach b2")
    net = build_mission_net(plan, mission)
    g = StateGraph(net.snakes())
    g.build()
    ours = explore(net.to_ptnet())
    assert len(g) == ours.states
    assert sum(len(list(g.successors(s))) for s in g) == ours.edges


# --- validation -----------------------------------------------------------------------------
def test_sound_mission_validates_with_duration_bounds(ty_colo):
    mission, plan = plan_of(ty_colo, "reach c1")
    report = validate_mission(build_mission_net(plan, mission))
    assert report.status == "ok" and report.goal_reachable and not report.defects
    assert report.deadlocks == 0 and report.safe and report.bound == 1
    t = mission.timeout_factor * plan.steps[1].cost
    # a1 -> b1 is due at 60 s and seen within one control period; b1 -> c1 arms then
    # crosses within [0, T] of its start
    assert report.duration == {"min": 60.0, "max": pytest.approx(60.0 + 0.2 + t)}
    assert "timeout_1" in report.dead_transitions  # an elapsed step never times out


def test_defect_deadlock_before_done():
    plan = hand_plan([step("a", "b", {"elapsed": 5.0}), step("c", "d", {"elapsed": 5.0})])
    report = validate_mission(build_mission_net(plan))
    assert report.status == "defects"
    kinds = {d.kind for d in report.defects}
    assert "deadlock" in kinds and "goal_unreachable" in kinds
    # (arrive_1 is due at 5 s and takes effect at the next observation: settle_arrive_1)
    assert report.deadlock_trace == ["arrive_1", "settle_arrive_1"]
    assert report.deadlock_marking == {"stranded_1": 1}


def test_defect_done_unreachable():
    # the vehicle must wait 100 s but the step times out at 50 s: every run aborts
    plan = hand_plan([step("a", "b", {"elapsed": 100.0}, timeout=50.0)])
    report = validate_mission(build_mission_net(plan))
    assert not report.goal_reachable
    assert [d.kind for d in report.defects] == ["goal_unreachable"]
    assert report.deadlocks == 0  # abort is a proper end


def test_defect_forbidden_zone_reachable():
    plan = hand_plan([step("a", "b", {"elapsed": 5.0}), step("b", "c", {"elapsed": 5.0})],
                     avoid=["b"])
    report = validate_mission(build_mission_net(plan))
    assert "forbidden_reachable" in {d.kind for d in report.defects}
    assert report.forbidden_reachable == ["s1_a_b", "s2_b_c"]
    bad = next(d for d in report.defects if d.kind == "forbidden_reachable")
    assert bad.trace == []  # the very first step already heads into b


def test_defect_elapsed_as_read_before_set():
    plan = hand_plan([step("a", "b", {"elapsed_as": ["b", "c"]}),
                      step("b", "c", {"crosses": 2.0})])
    report = validate_mission(build_mission_net(plan))
    bad = [d for d in report.defects if d.kind == "unset_duration"]
    assert len(bad) == 1 and "b -> c" in bad[0].message and bad[0].trace == []
    # with a default it is sound
    plan = hand_plan([step("a", "b", {"elapsed_as": ["b", "c"], "default": 30.0}),
                      step("b", "c", {"crosses": 2.0})])
    report = validate_mission(build_mission_net(plan))
    assert report.status == "ok", report.text()


def test_defect_empty_interval():
    net = build_mission_net(hand_plan([step("a", "b", {"elapsed": 5.0})]))
    net.transitions["arrive_1"] = dataclasses.replace(net.transitions["arrive_1"],
                                                      interval=(5.0, 2.0))
    report = validate_mission(net)
    empty = [d for d in report.defects if d.kind == "empty_interval"]
    assert empty and "earliest 5 s is after latest 2 s" in empty[0].message


def test_max_states_makes_it_incomplete(ty_colo):
    mission, plan = plan_of(ty_colo, "loop small_l 3 times")
    report = validate_mission(build_mission_net(plan, mission), max_states=5)
    assert report.status == "incomplete" and report.states == 5 and not report.complete


# --- exports --------------------------------------------------------------------------------
def test_pnml_round_trip_keeps_every_annotation(ty_colo):
    mission, plan = plan_of(ty_colo, "loop small_l 2 times then reach b2")
    net = build_mission_net(plan, mission)
    back = MissionNet.from_ptnet(parse_pnml(pnml_string(net.to_ptnet())))
    assert back.to_dict() == net.to_dict()
    assert validate_net(parse_pnml(pnml_string(net.to_ptnet()))).to_dict() == \
        validate_mission(net).to_dict()


def test_pnml_read_by_a_plain_reader_matches_the_json(ty_colo, tmp_path):
    """The standard structure, read with ElementTree alone, is what `gozone net --json` says."""
    pnml = tmp_path / "n.pnml"
    p = subprocess.run([sys.executable, "-m", "cli", "net", str(TY_COLO),
                        "loop small_l 1 time then reach b2", "--pnml", str(pnml), "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    root = ET.parse(pnml).getroot()
    assert root.tag == PNML_NS + "pnml"
    nets = root.findall(PNML_NS + "net")
    assert len(nets) == 1
    assert nets[0].get("type") == "http://www.pnml.org/version-2009/grammar/ptnet"
    pages = nets[0].findall(PNML_NS + "page")
    assert len(pages) == 1
    places = {}
    for pl in pages[0].iter(PNML_NS + "place"):
        text = pl.find(f"{PNML_NS}initialMarking/{PNML_NS}text")
        places[pl.get("id")] = int(text.text) if text is not None else 0
    transitions = {t.get("id") for t in pages[0].iter(PNML_NS + "transition")}
    ids = {}
    arcs = set()
    for a in pages[0].iter(PNML_NS + "arc"):
        w = a.find(f"{PNML_NS}inscription/{PNML_NS}text")
        arcs.add((a.get("source"), a.get("target"), int(w.text) if w is not None else 1))
    assert places == {p["id"]: p["tokens"] for p in doc["places"]}
    assert transitions == {t["id"] for t in doc["transitions"]}
    want = set()
    for t in doc["transitions"]:
        want |= {(pl, t["id"], w) for pl, w in t["inputs"].items()}
        want |= {(t["id"], pl, w) for pl, w in t["outputs"].items()}
    assert arcs == want
    for t in pages[0].iter(PNML_NS + "transition"):
        tool = t.find(PNML_NS + "toolspecific")
        assert tool is not None and tool.get("tool") == "gozone" and tool.get("version") == "1"


def test_tina_text_has_every_transition_with_its_interval(ty_colo):
    mission, plan = plan_of(ty_colo, "visit all")
    net = build_mission_net(plan, mission).observed()  # what validation proves
    assert any(t.role == "settle" for t in net.transitions.values())
    text = tina_text(net)
    lines = text.splitlines()
    unit = re.match(r"# .* time unit ([0-9.e-]+) s ", lines[0])
    assert unit, lines[0]
    unit = float(unit.group(1))
    assert lines[1].startswith("# control period 0.2 s")
    assert lines[2] == f"net {net.name}"
    trs = {}
    for line in lines:
        m = re.fullmatch(r"tr (\S+) \[([0-9]+),([0-9]+|w)[\]\[] (.*) -> (.*)", line)
        if m:  # TINA's grammar: unsigned integer bounds
            hi = math.inf if m.group(3) == "w" else int(m.group(3)) * unit
            trs[m.group(1)] = (int(m.group(2)) * unit, hi, m.group(4).split(), m.group(5).split())
    assert set(trs) == set(net.transitions)
    for tid, (lo, hi, ins, outs) in trs.items():
        t = net.transitions[tid]
        assert lo == pytest.approx(t.interval[0]) and hi == pytest.approx(t.interval[1])
        assert ins == list(t.inputs) and outs == list(t.outputs)
    marked = [l for l in lines if l.startswith("pl ") and l.endswith("(1)")]
    assert len(marked) == 2  # the first step and the endurance clock


def test_tina_rounds_outward_and_refuses_empty_intervals():
    net = build_mission_net(hand_plan([step("a", "b", {"elapsed": 1 / 3})]))
    text = tina_text(net)
    assert "time unit 0.001 s" in text and "rounded outward" in text
    assert "tr arrive_1 [333,334] " in text
    net.transitions["arrive_1"] = dataclasses.replace(net.transitions["arrive_1"],
                                                      interval=(5.0, 2.0))
    with pytest.raises(ExportError, match="arrive_1.*empty"):
        tina_text(net)


def test_dot_and_svg(ty_colo, tmp_path):
    mission, plan = plan_of(ty_colo, "reach c1")
    net = build_mission_net(plan, mission)
    dot = dot_text(net)
    assert dot.startswith('digraph "ty_colo_net"') and "arm_2" in dot and "crosses 1.5 m" in dot
    assert dot_available(), "the set-up installs graphviz"
    svg = render_svg(dot)
    assert svg.lstrip().startswith(b"<?xml") and b"<svg" in svg and b"arrive_2" in svg


def test_validate_cli_exit_codes(ty_colo, tmp_path):
    def run(*args):
        p = subprocess.run([sys.executable, "-m", "cli", "validate", *map(str, args)],
                           capture_output=True, text=True, timeout=120)
        return p.returncode, p.stdout, p.stderr

    code, out, err = run(TY_COLO, "loop small_l 2 times then loop big_l 2 times", "--json")
    doc = json.loads(out)
    # the net is sound; the proof in the world (tests/test_world.py) decides the rest: exit 1
    # on its defects alone
    world_kinds = {"isobath_not_reached", "shallow_reachable", "off_survey"}
    assert [d for d in doc["defects"] if d["kind"] not in world_kinds] == [], err
    assert code == (0 if doc["world"]["status"] == "safe" else 1), err
    broken = build_mission_net(hand_plan([step("a", "b", {"elapsed": 5.0}),
                                          step("c", "d", {"elapsed": 5.0})]))
    f = tmp_path / "broken.pnml"
    f.write_text(pnml_string(broken.to_ptnet()))
    code, out, err = run("--pnml", f)
    assert code == 1 and "deadlock" in out and "trace: arrive_1" in out
    code, out, err = run(TY_COLO, "loop small_l 3 times", "--max-states", "4", "--json")
    assert code == 3 and json.loads(out)["status"] == "incomplete"
    code, out, err = run("--pnml", tmp_path / "absent.pnml")
    assert code == 2 and err.startswith("gozone: error: ") and "Traceback" not in err
    code, out, err = run(TY_COLO)
    assert code == 2 and "MISSION and QUERY" in err
