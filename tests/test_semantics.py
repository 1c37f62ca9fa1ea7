"""One semantics: the duration bounds that validation proves are the times at which the
supervisor, driven by observation streams timed from the plan alone (every sensor event at the
start or at the end of its window), reaches ``done``; nets the supervisor cannot run are
refused; hangs, unhandled faults and truncated searches are reported as they are."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from gozone_runtime import Observation, Supervisor
from gozone_runtime.supervisor import UnrunnableNet
from petri.guards import IsobathCrossing, SafeAbort, Finish, Timeout
from petri.mission_net import MissionNet, NetPlace, NetTransition, build_mission_net
from petri.validate import validate_mission
from reasoning import Reasoner, load_mission
from reasoning.mission import Crosses, Elapsed, ElapsedAs, Safety
from reasoning.plan import Plan

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"


@pytest.fixture(scope="module")
def ty_colo():
    mission = load_mission(TY_COLO)
    with Reasoner(mission) as reasoner:
        yield mission, reasoner


def plan_windows(plan: Plan, mission, late: bool) -> list[float]:
    """Each step's duration when every sensor event comes first (``late`` False) or last
    (True) in its window, from the plan and the mission alone."""
    factor = mission.timeout_factor
    taken: dict = {}
    out = []
    for s in plan.steps:
        u = s.until
        if isinstance(u, Elapsed):
            d = u.seconds
        elif isinstance(u, Crosses):
            expected = max(s.cost, 1.0)
            d = (s.timeout if s.timeout is not None else factor * expected) if late else 0.0
        else:
            d = taken.get(u.source, u.default)
        taken.setdefault((s.source, s.target), d)
        out.append(d)
    return out


def readings(guard, near: bool) -> float:
    z, h = guard.depth, guard.hysteresis
    deeper = guard.going in ("deeper", None)
    if near:
        return z - 3 * h if deeper else z + 3 * h
    return z + 3 * h if deeper else z - 3 * h


def fly(net, durations, confirm) -> Supervisor:
    """Drive a supervisor: step k ends ``durations[k]`` after it began. Observations come at
    most 1 s apart, several at one instant (a repeated time stamp) to confirm a reading; an
    isobath step shows its near side at once and its far side so that the crossing is
    confirmed exactly at its end (all but one confirming reading half a second before)."""
    sup = Supervisor(net)
    t, k = 0.0, 0

    def obs(depth) -> None:
        nonlocal k
        k += 1
        sup.step(Observation(t=t, depth=depth + 1e-4 * (k % 7)))

    while not sup.finished:
        step = sup.step_number
        end = t + durations[step - 1]
        guard = next((tr.guard for tr in net.transitions.values()
                      if tr.step == step and isinstance(tr.guard, IsobathCrossing)), None)

        def moved() -> bool:
            return sup.finished or sup.step_number != step

        while not moved():
            if guard is None:
                obs(5.0)
            elif t < end - 0.5 - 1e-9:
                obs(readings(guard, near=True))
            else:
                for _ in range(2 * confirm + 2):
                    if sup.place.endswith("_arming"):
                        obs(readings(guard, near=True))
                    else:
                        obs(readings(guard, near=False))
                    if moved():
                        break
                    if t < end - 1e-9 and sup._detectors[step].count >= confirm - 1:
                        break  # all but the last confirming reading before the end
            if moved():
                break
            if t < end - 0.5 - 1e-9:
                t = min(t + 1.0, end - 0.5)
            elif t < end - 1e-9:
                t = end
            else:
                t += 1.0
            assert t < 1e5
    return sup


@pytest.mark.parametrize("query", ["reach c1", "loop small_l 1 time", "visit all",
                                   "loop small_l 2 times then loop big_l 1 time"])
def test_duration_bounds_are_the_supervisors_earliest_and_latest_done(ty_colo, query):
    mission, reasoner = ty_colo
    plan = reasoner.query(query)
    net = build_mission_net(plan, mission)
    report = validate_mission(net)
    assert report.status == "ok", report.text()
    confirm = mission.detection.confirm
    for late, bound in ((False, "min"), (True, "max")):
        want = sum(plan_windows(plan, mission, late))
        sup = fly(net, plan_windows(plan, mission, late), confirm)
        assert sup.done, (late, sup.fired[-3:], sup.events[-3:])
        assert sup.fired[-1]["time"] == pytest.approx(want, abs=1e-6)
        assert report.duration[bound] == pytest.approx(want, abs=1e-6)


def test_max_duration_caps_the_latest_done(ty_colo):
    mission, reasoner = ty_colo
    plan = reasoner.query("reach c1")  # 60 s, then a crossing within 150 s
    net = build_mission_net(plan, mission, safety=Safety(5.0, 0.5, 100.0))
    report = validate_mission(net)
    assert report.status == "ok", report.text()
    assert report.duration == {"min": 60.0, "max": 100.0}
    sup = fly(net, [60.0, 40.0], mission.detection.confirm)  # the crossing at exactly 100 s
    assert sup.done and sup.fired[-1]["time"] == pytest.approx(100.0)
    sup = fly(net, [60.0, 41.0], mission.detection.confirm)  # one second too late
    assert sup.aborted and sup.abort_reason == "max_duration"
    assert sup.fired[-1]["time"] == pytest.approx(100.0)


def hand_net(arrive_interval, timeout_interval) -> MissionNet:
    net = MissionNet("hand")
    for p, n, role in (("p", 1, "step"), ("done", 0, "done"), ("abort", 0, "abort")):
        net.add_place(NetPlace(p, n, role, 1 if role == "step" else None))
    net.add_transition(NetTransition("arrive", {"p": 1}, {"done": 1}, arrive_interval,
                                     IsobathCrossing(2.0, "deeper", 0.1, 1), Finish(),
                                     "arrive", 1))
    net.add_transition(NetTransition("timeout", {"p": 1}, {"abort": 1}, timeout_interval,
                                     Timeout(timeout_interval[0]), SafeAbort(), "timeout", 1))
    return net


def test_an_arrival_window_before_the_timeout_agrees_with_tina():
    net = hand_net((5.0, 10.0), (20.0, 20.0))
    report = validate_mission(net)
    # TINA's semantics: the arrival must fire by 10 s, so the timeout never can
    assert "timeout" in report.dead_transitions and report.duration == {"min": 5.0,
                                                                         "max": 10.0}
    # the supervisor cannot make the sea show the isobath by 10 s: it refuses the net
    with pytest.raises(UnrunnableNet, match="arrive.*ends at 10"):
        Supervisor(net)


def test_hangs_and_unhandled_faults_are_defects():
    plan = Plan.from_dict({"query": "q", "start": "a", "steps": [
        {"from": "a", "to": "b", "kind": "leg", "cycle": None, "lap": None, "heading": 0,
         "cost": 10, "until": {"crosses": 2.0}}]})
    net = build_mission_net(plan)
    assert validate_mission(net).status == "ok"
    no_timeout = build_mission_net(plan)
    del no_timeout.transitions["clock_1"]
    report = validate_mission(no_timeout)
    assert report.status == "defects"
    assert report.hangs == ["s1_a_b_arming", "s1_a_b"]
    assert report.to_dict()["hangs"] == report.hangs
    assert report.duration["max"] is None  # the vehicle may wait for ever
    # (the command line refuses to run a net with defects, before any supervisor starts)
    no_fault = build_mission_net(plan)
    del no_fault.transitions["fault_1_arming_shallow"]
    report = validate_mission(no_fault)
    gaps = [d for d in report.defects if d.kind == "fault_not_handled"]
    assert len(gaps) == 1 and "s1_a_b_arming" in gaps[0].message and "shallow" in gaps[0].message
    with pytest.raises(UnrunnableNet, match="no shallow exit"):
        Supervisor(no_fault)


def test_every_step_place_has_every_fault_exit(ty_colo):
    mission, reasoner = ty_colo
    net = build_mission_net(reasoner.query("visit all"), mission,
                            safety=Safety(5.0, 0.5, 3000.0))
    report = validate_mission(net)
    assert report.status == "ok", report.text()
    for p in net.places.values():
        if p.role in ("step", "arming"):
            kinds = {t.fault for t in net.transitions.values()
                     if p.id in t.inputs and t.fault and t.outputs == {"abort": 1}}
            assert kinds == {"echosounder_lost", "compass_lost", "shallow", "max_duration"}


def test_incomplete_validation_claims_nothing_unseen():
    p = subprocess.run([sys.executable, "-m", "cli", "validate", str(TY_COLO),
                        "visit all", "--max-states", "3", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 3, p.stderr
    doc = json.loads(p.stdout)
    assert doc["status"] == "incomplete"
    assert doc["safe"] is None and doc["dead_transitions"] is None
    assert not [d for d in doc["defects"] if d["kind"] in ("deadlock", "goal_unreachable")]
    p = subprocess.run([sys.executable, "-m", "cli", "validate", str(TY_COLO),
                        "visit all", "--max-states", "3"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 3 and "deadlock" not in p.stdout.replace("deadlocks 0", "")
    assert "only what was seen" in p.stdout and "safe unknown" in p.stdout


def parse_tina(text):
    """An independent reader of the TINA export: places, tokens, integer intervals."""
    import re
    unit = float(re.match(r"# .* time unit ([0-9.e-]+) s ", text).group(1))
    places, initial, trs = [], [], []
    for line in text.splitlines():
        if line.startswith("pl "):
            m = re.fullmatch(r"pl (\S+)(?: \((\d+)\))?", line)
            places.append(m.group(1))
            initial.append(int(m.group(2) or 0))
    at = {p: k for k, p in enumerate(places)}
    for line in text.splitlines():
        m = re.fullmatch(r"tr (\S+) \[(\d+),(\d+|w)[\]\[] (.*) -> (.*)", line)
        if m:
            hi = math.inf if m.group(3) == "w" else int(m.group(3))
            trs.append((m.group(1), {at[p]: 1 for p in m.group(4).split()},
                        {at[p]: 1 for p in m.group(5).split()}, int(m.group(2)), hi))
    return unit, places, initial, trs


@pytest.mark.parametrize("query", ["reach c1", "loop small_l 1 time"])
def test_tina_export_read_back_has_validations_semantics(ty_colo, query):
    """The TINA text, read by an independent parser, explored by state classes and (for the
    small one) by the integer-time brute force of test_stateclass: the same fired transitions
    and the same duration bounds as validation."""
    from petri.export import tina_text
    from petri.stateclass import TimeNet, explore_classes, goal_dates
    mission, reasoner = ty_colo
    net = build_mission_net(reasoner.query(query), mission)
    report = validate_mission(net)
    unit, places, initial, trs = parse_tina(tina_text(net))
    tnet = TimeNet(places, initial, trs)
    done, abort = places.index("done"), places.index("abort")
    g = explore_classes(tnet, terminal=lambda m: m[done] or m[abort])
    assert sorted(tnet.transitions[t].id for t in g.fired) == sorted(
        t for t in net.transitions if t not in report.dead_transitions)
    lo, hi = goal_dates(tnet, lambda m: m[done] > 0, terminal=lambda m: m[abort] > 0)
    assert (float(lo) * unit, float(hi) * unit) == pytest.approx(
        (report.duration["min"], report.duration["max"]))
    if query == "reach c1":
        from test_stateclass import Brute, brute_dates
        brute = Brute(len(places), initial, trs, goal=done, cap=1)
        seen, edges = brute.explore(limit=200000)
        assert tuple(x * unit for x in brute_dates(brute, seen, edges)) == pytest.approx(
            (report.duration["min"], report.duration["max"]))


def test_an_unrunnable_net_is_bad_input_for_the_command_line(monkeypatch, capsys):
    from cli import main as cli_main
    from cli import mission as cli_mission

    def refuse(args, out):
        Supervisor(hand_net((5.0, 10.0), (20.0, 20.0)))
    monkeypatch.setattr(cli_mission, "cmd_validate", refuse)
    assert cli_main.main(["validate", str(TY_COLO), "reach c1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gozone: error: ") and "ends at 10" in err and "Traceback" not in err


@pytest.mark.parametrize("seed", range(15))
def test_random_plans_bounds_match_the_supervisor(seed):
    """Seeded random plans of timed, isobath and measured steps: validation's bounds, the
    plan's own arithmetic and the supervisor driven at the windows' ends agree."""
    import random
    from types import SimpleNamespace
    rng = random.Random(seed)
    zones = [f"z{k}" for k in range(7)]
    steps = []
    for k in range(rng.randint(1, 5)):
        kind = rng.choice(["elapsed", "crosses", "elapsed_as"] if k else ["elapsed", "crosses"])
        if kind == "elapsed":
            until = {"elapsed": float(rng.randint(1, 40))}
        elif kind == "crosses":
            until = {"crosses": rng.choice([1.0, 1.5, 2.0]),
                     "going": rng.choice(["deeper", "shallower", None])}
            if until["going"] is None:
                del until["going"]
        else:
            j = rng.randrange(k)
            until = {"elapsed_as": [zones[j], zones[j + 1]]}
        steps.append({"from": zones[k], "to": zones[k + 1], "kind": "leg", "cycle": None,
                      "lap": None, "heading": float(rng.randrange(0, 360, 10)),
                      "cost": float(rng.randint(2, 30)), "until": until})
    plan = Plan.from_dict({"query": "random", "start": "z0", "steps": steps})
    factor = rng.choice([1.5, 2.0, 3.0])
    net = build_mission_net(plan, speed=1.0, hysteresis=0.1, confirm=2, timeout_factor=factor)
    report = validate_mission(net)
    assert report.status == "ok", report.text()
    mission = SimpleNamespace(timeout_factor=factor)
    for late, bound in ((False, "min"), (True, "max")):
        durations = plan_windows(plan, mission, late)
        sup = fly(net, durations, 2)
        assert sup.done, (seed, late, sup.fired[-3:])
        assert sup.fired[-1]["time"] == pytest.approx(sum(durations), abs=1e-6)
        assert report.duration[bound] == pytest.approx(sum(durations), abs=1e-6)
