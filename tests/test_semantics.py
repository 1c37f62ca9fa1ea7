"""One semantics: the duration bounds that validation proves are the times at which the
supervisor, driven by observation streams timed from the plan alone (every sensor event at the
start or at the end of its window), reaches ``done``; nets the supervisor cannot run are
refused; hangs, unhandled faults and truncated searches are reported as they are."""

from __future__ import annotations

import dataclasses
import io
import json
import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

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


#: How far before its due time a late observation comes: the next one, a control period on,
#: is then the latest first observation after the due time (a hair short of due + period).
HAIR = 1e-6


def plan_windows(plan: Plan, mission, late: bool, period: float) -> list[float]:
    """Each step's duration when every sensor event comes first (``late`` False) or last
    (True) in its window, and every timed arrival at its due time or a control period after,
    from the plan and the mission alone. An ``elapsed_as`` step is due as long after its
    start as its measured step lasted."""
    factor = mission.timeout_factor
    slack = period - HAIR if late and period > 0 else 0.0
    taken: dict = {}
    out = []
    for s in plan.steps:
        u = s.until
        if isinstance(u, Elapsed):
            d = u.seconds + slack
        elif isinstance(u, Crosses):
            expected = max(s.cost, 1.0)
            d = (s.timeout if s.timeout is not None else factor * expected) if late else 0.0
        else:
            d = taken.get(u.source, u.default) + slack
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
    most the net's control period apart (1 s when it is 0), evenly spaced, several at one
    instant (a repeated time stamp) to confirm a reading. A timed step's last observation
    before its end comes a hair before its due time when the end is later than that, so the
    arrival fires at the end; an isobath step shows its near side at once and its far side so
    that the crossing is confirmed exactly at its end (all but one confirming reading half a
    period before). These depths jump from side to side of the isobath at once: the readings'
    plausibility (the supervisor's spike filter) is not under test, so every reading counts."""
    sup = Supervisor(net, depth_rate=math.inf)
    gap = net.control_period if net.control_period > 0 else 1.0
    t, k = 0.0, 0

    def obs(depth) -> None:
        nonlocal k
        k += 1
        sup.step(Observation(t=t, depth=depth + 1e-4 * (k % 7)))

    def times(a: float, b: float) -> list:
        """Evenly spaced instants after a, up to b included, at most ``gap`` apart."""
        n = max(1, math.ceil((b - a) / gap - 1e-9))
        return [a + (b - a) * (j + 1) / n for j in range(n)]

    obs(5.0)
    while not sup.finished:
        step = sup.step_number
        begun = t
        end = begun + durations[step - 1]
        guard = next((tr.guard for tr in net.transitions.values()
                      if tr.step == step and isinstance(tr.guard, IsobathCrossing)), None)

        def moved() -> bool:
            return sup.finished or sup.step_number != step

        if guard is None:
            due = min(sup._due(net.transitions[tid], since)
                      for tid, since in sup._enabled.items()
                      if net.transitions[tid].role == "arrive")
            plan = times(t, end) if end <= due + 1e-9 else (
                times(t, due - HAIR / 2) + [end] if due - HAIR / 2 > t else [end])
            for t in plan:
                obs(5.0)
                if moved():
                    break
        else:
            half = gap / 2
            if end - half > t:
                for t in times(t, end - half):
                    obs(readings(guard, near=True))
            for t in [t] + ([end] if end > t + 1e-12 else []):
                for _ in range(2 * confirm + 2):
                    obs(readings(guard, near=sup.place.endswith("_arming")))
                    if moved():
                        break
                    if t < end - 1e-9 and sup._detectors[step].count >= confirm - 1:
                        break  # all but the last confirming reading before the end
                if moved():
                    break
        assert moved(), (step, t, end, sup.fired[-2:])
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
    assert net.control_period == mission.control_period == 0.2
    for late, bound in ((False, "min"), (True, "max")):
        durations = plan_windows(plan, mission, late, net.control_period)
        sup = fly(net, durations, confirm)
        assert sup.done, (late, sup.fired[-3:], sup.events[-3:])
        assert sup.fired[-1]["time"] == pytest.approx(sum(durations), abs=1e-6)
        # the latest is a supremum: each timed arrival a hair short of due + period
        assert report.duration[bound] == pytest.approx(sum(durations), abs=1e-4)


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
    # at the first observation at or after 100 s, within a control period
    assert 100.0 <= sup.fired[-1]["time"] <= 100.0 + net.control_period + 1e-9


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
    # (the default endurance budget would end the wait: a net without one)
    no_timeout = build_mission_net(plan, endurance=False)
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


def small_plan() -> Plan:
    """Three steps with small whole-second bounds: timed, isobath, measured."""
    return Plan.from_dict({"query": "q", "start": "a", "steps": [
        {"from": "a", "to": "b", "kind": "leg", "cycle": None, "lap": None, "heading": 0,
         "cost": 3, "until": {"elapsed": 3.0}},
        {"from": "b", "to": "c", "kind": "leg", "cycle": None, "lap": None, "heading": 90,
         "cost": 2, "until": {"crosses": 2.0}},
        {"from": "c", "to": "d", "kind": "leg", "cycle": None, "lap": None, "heading": 180,
         "cost": 2, "until": {"elapsed": 2.0}}]})


def tina_read_back(net, report):
    """The TINA text of ``net``, read by an independent parser and explored by state classes:
    the same fired transitions and duration bounds as ``report``; the parsed net back."""
    from petri.export import tina_text
    from petri.stateclass import TimeNet, explore_classes, goal_dates
    unit, places, initial, trs = parse_tina(tina_text(net))
    tnet = TimeNet(places, initial, trs)
    done, abort = places.index("done"), places.index("abort")
    g = explore_classes(tnet, terminal=lambda m: m[done] or m[abort])
    fired = {tnet.transitions[t].id for t in g.fired}
    assert sorted(fired & set(net.transitions)) == sorted(
        t for t in net.transitions if t not in report.dead_transitions)
    # the control period's settle transitions: one for each timed transition that fired
    assert {t for t in fired if t.startswith("settle_")} == {
        f"settle_{t}" for t in fired & set(net.transitions)
        if f"settle_{t}" in net.observed().transitions}
    lo, hi = goal_dates(tnet, lambda m: m[done] > 0, terminal=lambda m: m[abort] > 0)
    assert (float(lo) * unit, float(hi) * unit) == pytest.approx(
        (report.duration["min"], report.duration["max"]))
    return unit, places, initial, trs


@pytest.mark.parametrize("query", ["reach c1", "loop small_l 1 time"])
def test_tina_export_read_back_has_validations_semantics(ty_colo, query):
    mission, reasoner = ty_colo
    net = build_mission_net(reasoner.query(query), mission)
    tina_read_back(net, validate_mission(net))


def test_tina_export_agrees_with_the_integer_time_brute_force():
    """A small net with a 1 s control period and an endurance budget, in TINA text: the
    integer-time brute force of test_stateclass finds validation's duration bounds."""
    from test_stateclass import Brute, brute_dates
    net = build_mission_net(small_plan(), timeout_factor=1.5, control_period=1.0)
    assert net.safety["max_duration"] == 1.2 * (3 + 1 + 3 + 2 + 1)
    report = validate_mission(net)
    assert report.status == "ok", report.text()
    assert report.duration == {"min": 5.0, "max": 10.0}
    unit, places, initial, trs = tina_read_back(net, report)
    brute = Brute(len(places), initial, trs, goal=places.index("done"), cap=1)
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
        durations = plan_windows(plan, mission, late, net.control_period)
        sup = fly(net, durations, 2)
        assert sup.done, (seed, late, sup.fired[-3:])
        assert sup.fired[-1]["time"] == pytest.approx(sum(durations), abs=1e-6)
        assert report.duration[bound] == pytest.approx(sum(durations), abs=1e-4)


def chain_plan(steps) -> Plan:
    """A plan of legs z0 -> z1 -> ... with these ``until`` (and optional extra keys)."""
    out = []
    for k, until in enumerate(steps):
        extra = {}
        if "timeout" in until:
            until = dict(until)
            extra["timeout"] = until.pop("timeout")
        out.append({"from": f"z{k}", "to": f"z{k + 1}", "kind": "leg", "cycle": None,
                    "lap": None, "heading": float(30 * k % 360), "cost": 10.0,
                    "until": until, **extra})
    return Plan.from_dict({"query": "chain", "start": "z0", "steps": out})


def periodic(net, period: float, t_max: float = 1e4) -> Supervisor:
    """The supervisor fed one observation every ``period`` s, as the simulator does."""
    sup = Supervisor(net)
    k = 0
    while not sup.finished and k * period < t_max:
        sup.step(Observation(t=k * period, depth=5.0 + 1e-4 * (k % 7)))
        k += 1
    return sup


def test_twelve_legs_of_ten_point_one_seconds_at_a_fifth_of_a_second():
    """The issue's case: a timed arrival fires at the first observation at or after it is
    due, so each leg lasts 10.1 s to (almost) 10.3 s; the simulator's 0.2 s stream takes
    10.2 s a leg."""
    plan = chain_plan([{"elapsed": 10.1}] * 12)
    net = build_mission_net(plan, control_period=0.2, endurance=False)
    report = validate_mission(net)
    assert report.status == "ok", report.text()
    assert report.duration["min"] == pytest.approx(121.2)
    assert report.duration["max"] == pytest.approx(12 * 10.3)
    mission = SimpleNamespace(timeout_factor=3.0)
    for late, bound in ((False, "min"), (True, "max")):
        durations = plan_windows(plan, mission, late, 0.2)
        sup = fly(net, durations, 3)
        assert sup.done and sup.fired[-1]["time"] == pytest.approx(sum(durations), abs=1e-6)
        assert report.duration[bound] == pytest.approx(sum(durations), abs=1e-4)
    sup = periodic(net, 0.2)
    assert sup.done and sup.fired[-1]["time"] == pytest.approx(122.4)
    # an endurance budget between the earliest and the latest: validation sees both ends
    tight = build_mission_net(plan, control_period=0.2, safety=Safety(5.0, 0.5, 121.5))
    report = validate_mission(tight)
    assert report.status == "ok" and "max_duration" not in report.dead_transitions
    assert "note: max_duration 121.5 s can end a run in abort" in report.text()
    # done only while the last arrival is due by 121.5 s, then within one period
    assert report.duration["min"] == pytest.approx(121.2)
    assert report.duration["max"] == pytest.approx(121.7)
    sup = periodic(tight, 0.2)
    assert sup.aborted and sup.abort_reason == "max_duration"
    assert sup.fired[-1]["time"] == pytest.approx(121.6)
    # the default budget is 1.2 x the latest done: it never cuts a run short
    default = build_mission_net(plan, control_period=0.2)
    assert default.safety["max_duration"] == math.ceil(1.2 * 12 * 10.3) == 149
    assert default.safety["max_duration_default"] is True
    report = validate_mission(default)
    assert report.duration == validate_mission(net).duration
    assert "max_duration" in report.dead_transitions and "note:" not in report.text()


def test_a_measured_step_lasts_what_its_leg_took():
    """An isobath leg (timeout 30 s) measured by an elapsed_as leg whose own timeout is 20 s:
    the second leg ends in time only when the first took at most 20 s. Free within its
    bounds, the elapsed_as leg would make done as late as 30 + 20 s."""
    plan = chain_plan([{"crosses": 2.0}, {"elapsed_as": ["z0", "z1"], "timeout": 20.0}])
    net = build_mission_net(plan, timeout_factor=3.0, control_period=0.2, hysteresis=0.1,
                            confirm=2, endurance=False)
    assert net.transitions["arrive_2"].interval == (0.0, 30.0)
    report = validate_mission(net)
    assert report.status == "ok", report.text()
    assert report.duration == {"min": 0.0, "max": pytest.approx(40.2)}
    sup = fly(net, [20.0, 20.2 - HAIR], 2)  # the latest the supervisor can do
    assert sup.done and sup.fired[-1]["time"] == pytest.approx(40.2, abs=1e-4)
    sup = fly(net, [20.5, 20.5], 2)  # the leg repeats 20.5 s: its timeout comes first
    assert sup.aborted and sup.abort_reason == "timeout"
    # with the default endurance budget, 1.2 x that latest
    assert build_mission_net(plan, timeout_factor=3.0, control_period=0.2, hysteresis=0.1,
                             confirm=2).safety["max_duration"] == 49.0  # 48.24 s up


def test_a_measured_duration_the_supervisor_clamps_gives_outer_bounds():
    """A hand-narrowed elapsed_as interval [0, 10] for a leg that may last 30 s: the
    supervisor clamps the duration to 10 s, which no tie says; validation gives bounds that
    hold the supervisor's and says they are outer ones."""
    plan = chain_plan([{"crosses": 2.0}, {"elapsed_as": ["z0", "z1"]}])
    net = build_mission_net(plan, timeout_factor=3.0, control_period=0.2, hysteresis=0.1,
                            confirm=2, endurance=False)
    t = net.transitions["arrive_2"]
    net.transitions["arrive_2"] = dataclasses.replace(t, interval=(0.0, 10.0))
    report = validate_mission(net)
    assert report.status == "ok", report.text()
    assert report.duration == {"min": 0.0, "max": pytest.approx(40.2), "exact": False}
    assert "outer bounds" in report.text()
    sup = fly(net, [30.0, 10.2 - HAIR], 2)
    assert sup.done and sup.fired[-1]["time"] == pytest.approx(40.2, abs=1e-4)


def test_control_period_zero_is_dense_time_and_the_mission_carries_it(tmp_path):
    plan = chain_plan([{"elapsed": 10.1}] * 3)
    net = build_mission_net(plan, control_period=0.0, endurance=False)
    assert net.observed() is net
    assert validate_mission(net).duration == {"min": pytest.approx(30.3),
                                              "max": pytest.approx(30.3)}
    text = TY_COLO.read_text().replace("timeout_factor:", "control_period: 0.5\ntimeout_factor:")
    path = tmp_path / "ty_colo.yaml"
    path.write_text(text)
    (tmp_path / "ty_colo_bathy.xyz").write_text((ROOT / "examples" / "ty_colo_bathy.xyz")
                                                .read_text())
    mission = load_mission(path)
    assert mission.control_period == 0.5
    with Reasoner(mission) as reasoner:
        net = build_mission_net(reasoner.query("reach c1"), mission)
    assert net.control_period == 0.5
    assert MissionNet.from_dict(net.to_dict()).control_period == 0.5
    assert validate_mission(net).duration == {"min": 60.0, "max": 210.5}
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("control_period: 0.5", "control_period: -1"))
    p = subprocess.run([sys.executable, "-m", "cli", "validate", str(bad), "reach c1"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stderr.startswith("gozone: error: ")
    assert "control_period" in p.stderr and "Traceback" not in p.stderr


def test_the_command_line_proves_the_net_for_the_vehicles_period():
    """A vehicle that observes less often than the mission's control period gets its net
    built and proved for its own period (the Riptide's 0.5 s)."""
    from types import SimpleNamespace as Args
    from cli.loading import validated_net
    from cli.common import Output
    args = Args(mission=str(TY_COLO), query="reach c1", json=True, max_steps=1000)
    out = Output(io.StringIO())
    _, _, net = validated_net(args, out, observe_period=0.5)
    assert net.control_period == 0.5
    assert net.safety["max_duration"] == math.ceil(1.2 * (60.5 + 150.0))
    _, _, net = validated_net(args, out, observe_period=0.1)
    assert net.control_period == 0.2  # the mission's, the longer


def test_the_endurance_clock_does_not_inflate_the_memory_estimate():
    """The endurance place feeds every step's exit, but only the marked step's are enabled:
    a long plan's default budget leaves the estimate of a state class's size (and so the
    memory budget's class count) as it was without it."""
    from petri.validate import _class_bytes
    plan = chain_plan([{"elapsed": 5.0}] * 80)
    with_budget = build_mission_net(plan)
    without = build_mission_net(plan, endurance=False)
    assert with_budget.safety["max_duration"] == math.ceil(1.2 * 80 * 5.2)
    assert _class_bytes(with_budget) < 1.5 * _class_bytes(without)
    report = validate_mission(with_budget, max_memory=64 * 2**20)
    assert report.status == "ok", report.text()
    assert report.duration == {"min": pytest.approx(400.0), "max": pytest.approx(416.0)}


def test_simulated_runs_end_inside_the_validated_bounds(ty_colo):
    """The simulator, one observation every 0.2 s (the default control period), over the
    bundled bathymetry: each run's done time lies within validation's duration bounds."""
    from bathymetry import Bathymetry
    from gozone_runtime.simulate import SIM_PERIOD, SimOptions, simulate
    mission, reasoner = ty_colo
    assert SIM_PERIOD == pytest.approx(mission.control_period)
    bathy = Bathymetry.load(mission.bathymetry)
    plan = reasoner.query("loop small_l 1 time")
    net = build_mission_net(plan, mission)
    report = validate_mission(net)
    z = mission.zones[plan.start]
    for seed in (1, 2):
        run = simulate(net, (z.east, z.north), bathy, SimOptions(seed=seed))
        assert run.status == "done", (run.status, run.cause)
        done = run.fired[-1]["time"]
        assert report.duration["min"] <= done <= report.duration["max"], (done, report.duration)
