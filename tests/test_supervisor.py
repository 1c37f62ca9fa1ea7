"""The supervisor on synthetic observation streams: firing rules, echosounder faults, pauses,
journal and resume."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gozone_runtime import Command, Observation, Supervisor
from gozone_runtime.detector import IsobathDetector
from gozone_runtime.journal import JournalError, read_journal
from petri.mission_net import build_mission_net
from reasoning import Reasoner, load_mission
from reasoning.plan import Plan

ROOT = Path(__file__).resolve().parent.parent


def hand_net(steps, **kw):
    plan = Plan.from_dict({"query": "hand-made", "start": steps[0]["from"], "steps": [
        {"kind": "leg", "cycle": None, "lap": None, "cost": 10.0, **s} for s in steps]})
    return build_mission_net(plan, speed=1.0, hysteresis=kw.get("hysteresis", 0.1),
                             confirm=kw.get("confirm", 3), timeout_factor=3.0)


def live(depth, k):
    """A live echosounder: the reading wiggles by a millimetre (a frozen one repeats itself,
    and that is a lost sensor)."""
    return None if depth is None else depth + 0.001 * (k % 3)


def drive(sup, depth_at, t_end=1000.0, dt=0.5, manual=lambda t: False, heading=None):
    """Feed observations every dt seconds; depth_at(t) gives the reading (made live)."""
    t, cmds, k = 0.0, [], 0
    while not sup.finished and t <= t_end:
        cmds.append(sup.step(Observation(t=t, depth=live(depth_at(t), k), manual=manual(t),
                                         heading=heading)))
        t += dt
        k += 1
    return cmds


def test_elapsed_steps_fire_on_time_and_command_the_next_heading():
    net = hand_net([{"from": "a", "to": "b", "heading": 90.0, "until": {"elapsed": 10.0}},
                    {"from": "b", "to": "c", "heading": 180.0, "until": {"elapsed": 5.0}}])
    sup = Supervisor(net)
    assert sup.command == Command(90.0, 1.0)
    cmds = drive(sup, lambda t: 2.0)
    assert [f["transition"] for f in sup.fired] == ["arrive_1", "arrive_2"]
    assert [f["t"] for f in sup.fired] == [10.0, 15.0]
    assert cmds[19] == Command(90.0, 1.0) and cmds[20] == Command(180.0, 1.0)
    assert sup.done and sup.command.done and sup.command.speed == 0.0


def test_crossing_needs_arming_then_confirmed_readings():
    net = hand_net([{"from": "a", "to": "b", "heading": 0.0,
                     "until": {"crosses": 2.0, "going": "deeper"}}], confirm=3)
    # starts beyond the isobath (just bounced on it), comes back, then crosses for real
    series = [2.5, 2.4, 2.2, 2.0, 1.85, 1.8, 1.8, 1.9, 2.05, 2.1, 2.2, 2.3]
    sup = Supervisor(net)
    for i, d in enumerate(series):
        sup.step(Observation(t=float(i), depth=d))
    fired = [(f["transition"], f["t"]) for f in sup.fired]
    # armed after 3 readings below 1.9 (t=4,5,6), crossed after 3 above 2.0 (t=8,9,10)
    assert fired == [("arm_1", 6.0), ("arrive_1", 10.0)]


def test_spikes_dropouts_and_nan_never_fire():
    net = hand_net([{"from": "a", "to": "b", "heading": 0.0, "timeout": 1000.0,
                     "until": {"crosses": 2.0, "going": "deeper"}}], confirm=3)
    sup = Supervisor(net)
    readings = [1.5] * 5 + [9.9, 1.5, 1.5, None, 9.9, 9.9, float("nan"), 1.5, 1.5] * 5
    for i, d in enumerate(readings):
        sup.step(Observation(t=float(i), depth=d))
    assert [f["transition"] for f in sup.fired] == ["arm_1"]
    sup.step(Observation(t=100.0, depth=2.1))
    sup.step(Observation(t=101.0, depth=None))  # a dropout inside the confirmation
    sup.step(Observation(t=102.0, depth=2.1))
    assert not sup.done
    sup.step(Observation(t=103.0, depth=2.1))
    assert sup.done and sup.fired[-1]["t"] == 103.0


def test_shallower_and_either_way():
    d = IsobathDetector(1.0, "shallower", 0.1, 2)
    assert [d.feed(x) for x in (1.05, 1.2, 1.15, 0.95, 0.9)] == [False] * 4 + [True]
    d = IsobathDetector(1.0, None, 0.1, 2)
    assert [d.feed(x) for x in (0.8, 0.85, 0.95, 1.05, 1.1)] == [False] * 4 + [True]
    assert d.side == 1  # armed on the shallow side, fired going deeper


def test_missing_isobath_times_out_to_the_safe_command():
    net = hand_net([{"from": "a", "to": "b", "heading": 0.0, "until": {"crosses": 5.0}}])
    sup = Supervisor(net)
    drive(sup, lambda t: 1.0)
    assert sup.aborted and sup.command == Command(None, 0.0, abort=True, surface=True)
    assert sup.fired[-1]["transition"] == "timeout_1"
    assert sup.abort_reason == "timeout"
    # 3 x cost 10 s from the step start, the arming included (the step's clock survives it)
    assert sup.fired[-1]["t"] == pytest.approx(30.0)


def test_frozen_echosounder_is_a_lost_sensor():
    # contract change: a frozen sounder (the same value repeated) was an event; it is now a
    # lost sensor, aborting after safety.sensor_timeout (5 s by default)
    net = hand_net([{"from": "a", "to": "b", "heading": 0.0, "until": {"elapsed": 30.0}}])
    sup = Supervisor(net)
    t = 0.0
    while not sup.finished:
        sup.step(Observation(t=t, depth=1.234 if t >= 10 else 1.0 + t / 100))
        t += 0.5
    assert sup.aborted and sup.abort_reason == "echosounder_lost"
    assert sup.fired[-1]["t"] == pytest.approx(15.0)
    assert sup.fired[-1]["transition"] == "fault_1_echosounder_lost"
    lost = [e for e in sup.events if e["kind"] == "echosounder_lost"]
    assert len(lost) == 1 and "frozen" in lost[0]["message"]


def test_manual_control_pauses_and_stops_the_clocks():
    net = hand_net([{"from": "a", "to": "b", "heading": 90.0, "until": {"elapsed": 10.0}},
                    {"from": "b", "to": "c", "heading": 0.0, "until": {"elapsed_as": ["a", "b"]}}])
    sup = Supervisor(net)
    drive(sup, lambda t: 2.0, manual=lambda t: 4.0 <= t < 24.0)
    # 10 s of mission time, but 20 s under manual control in between
    assert [f["t"] for f in sup.fired] == [30.0, 40.0]
    assert sup.measured == {"duration_a_b": 10.0}


def test_elapsed_as_uses_the_measured_duration(tmp_path):
    mission = load_mission(ROOT / "examples" / "ty_colo.yaml")
    with Reasoner(mission) as r:
        net = build_mission_net(r.query("loop small_l 1 time"), mission)
    sup = Supervisor(net)
    north = {"t0": None}

    def depth(t):
        # the North leg b1 -> c1 (step 2) crosses 1.5 m 37 s after it starts
        if sup.step_number == 2 and sup.place.endswith("c1"):
            north["t0"] = north["t0"] if north["t0"] is not None else t
            return 1.3 + (0.3 if t - north["t0"] >= 37 else 0.0)
        if sup.step_number == 4:
            return 1.3 if t < 200 else 0.8
        return 1.3
    drive(sup, depth, dt=1.0)
    assert sup.done
    arrive2 = next(f for f in sup.fired if f["transition"] == "arrive_2")
    arrive3 = next(f for f in sup.fired if f["transition"] == "arrive_3")
    d = sup.measured["duration_b1_c1"]
    assert arrive3["t"] - arrive2["t"] == pytest.approx(d)


def test_journal_resume_continues_at_the_same_step(tmp_path):
    journal = tmp_path / "run.jsonl"
    net = hand_net([{"from": "a", "to": "b", "heading": 90.0, "until": {"elapsed": 10.0}},
                    {"from": "b", "to": "c", "heading": 0.0, "until": {"elapsed_as": ["a", "b"]}},
                    {"from": "c", "to": "d", "heading": 270.0, "until": {"elapsed": 7.0}}])
    sup = Supervisor(net, journal=journal)
    reference = Supervisor(net)  # the same run, never interrupted
    for i in range(15):
        sup.step(Observation(t=float(i), depth=live(1.0, i)))
        reference.step(Observation(t=float(i), depth=live(1.0, i)))
    assert sup.place == "s2_b_c"
    sup.close()  # the process dies here; a new supervisor resumes from the journal alone
    back = Supervisor.resume(journal)
    assert back.place == sup.place and back.measured == sup.measured
    assert back.step_start == sup.step_start and back.fired == sup.fired
    for i in range(15, 40):
        back.step(Observation(t=float(i), depth=live(1.0, i)))
        reference.step(Observation(t=float(i), depth=live(1.0, i)))
    assert back.fired == reference.fired and back.done
    kinds = [r["kind"] for r in read_journal(journal)[0]]
    assert kinds[0] == "start" and "restart" in kinds


def test_journal_survives_a_cut_last_line_but_not_garbage(tmp_path):
    journal = tmp_path / "run.jsonl"
    net = hand_net([{"from": "a", "to": "b", "heading": 90.0, "until": {"elapsed": 1.0}},
                    {"from": "b", "to": "c", "heading": 0.0, "until": {"elapsed": 50.0}}])
    sup = Supervisor(net, journal=journal)
    for i in range(3):
        sup.step(Observation(t=float(i), depth=live(1.0, i)))
    sup.close()
    with open(journal, "a") as f:
        f.write('{"kind": "fire", "t": 2.5, "transi')  # killed while writing
    back = Supervisor.resume(journal)
    assert back.place == "s2_b_c"
    records, _ = read_journal(journal)
    assert records[-1]["kind"] == "restart" and records[-1]["note"]
    (tmp_path / "bad.jsonl").write_text("not json\n{}\n")
    with pytest.raises(JournalError):
        Supervisor.resume(tmp_path / "bad.jsonl")


def test_journal_records_are_json_lines_with_the_net(tmp_path):
    journal = tmp_path / "run.jsonl"
    net = hand_net([{"from": "a", "to": "b", "heading": 90.0, "until": {"elapsed": 1.0}}])
    sup = Supervisor(net, journal=journal)
    sup.step(Observation(t=0.0, depth=1.0))
    sup.step(Observation(t=1.0, depth=1.0))
    lines = journal.read_text().splitlines()
    first = json.loads(lines[0])
    assert first["net"] == net.to_dict()
    assert json.loads(lines[-1])["transition"] == "arrive_1"


def test_resume_refuses_a_journal_of_another_query(tmp_path):
    journal = tmp_path / "run.jsonl"
    one = hand_net([{"from": "a", "to": "b", "heading": 90.0, "until": {"elapsed": 1.0}}])
    other = hand_net([{"from": "a", "to": "b", "heading": 90.0, "until": {"elapsed": 2.0}}])
    Supervisor(one, journal=journal).close()
    with pytest.raises(JournalError, match="another mission or query"):
        Supervisor.resume(journal, expect=other)
    assert Supervisor.resume(journal, expect=one).place == "s1_a_b"
