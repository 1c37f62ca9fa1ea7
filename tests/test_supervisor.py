"""The supervisor on synthetic observation streams: firing rules, echosounder faults, pauses,
journal and resume."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gozone_runtime import Command, Observation, Supervisor
from gozone_runtime.detector import IsobathDetector, SpikeFilter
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
    # (contract: a reading equal to the one before is no new sample, so no repeats here)
    series = [2.5, 2.4, 2.2, 2.0, 1.85, 1.8, 1.75, 1.9, 2.05, 2.1, 2.2, 2.3]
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
    readings = [1.5, 1.45, 1.4, 1.35, 1.3] + [9.9, 1.5, 1.5, None, 9.9, 9.9, float("nan"),
                                               1.5, 1.5] * 5
    for i, d in enumerate(readings):
        sup.step(Observation(t=float(i), depth=d))
    assert [f["transition"] for f in sup.fired] == ["arm_1"]
    # 3 s on, 0.6 m deeper: as fast as the bottom may change (0.25 m/s), so it counts
    sup.step(Observation(t=52.0, depth=2.1, depth_stamp=1))
    sup.step(Observation(t=53.0, depth=None, depth_stamp=2))  # a dropout in the confirmation
    sup.step(Observation(t=54.0, depth=2.12, depth_stamp=3))
    sup.step(Observation(t=54.5, depth=2.12, depth_stamp=3))  # the same sample confirms nothing
    assert not sup.done
    sup.step(Observation(t=55.0, depth=2.12, depth_stamp=4))  # a new one, of the same value
    assert sup.done and sup.fired[-1]["t"] == 55.0


def test_the_readings_that_start_the_bottom_track_count_then_in_their_order():
    # The spike filter knows no track at the start: it holds readings until 3 agree with one
    # (the 4th here). Those 3 were true; they count once the track starts, so a vehicle that
    # starts 3 readings short of the arming band still arms (at 1.5 s, the 4th observation),
    # then 3 readings beyond 2.0 m (2.5, 3.0, 3.5 s) confirm the crossing. Dropping them, it
    # never armed and the step timed out (the Riptide run of tests/test_riptide_run.py).
    net = hand_net([{"from": "a", "to": "b", "heading": 0.0, "timeout": 60.0,
                     "until": {"crosses": 2.0, "going": "deeper"}}], confirm=3)
    series = [1.6, 1.7, 1.8, 1.9, 2.0, 2.1, 2.2, 2.3, 2.4]
    sup = Supervisor(net)
    for k, d in enumerate(series):
        sup.step(Observation(t=0.5 * k, depth=d))
    assert [(f["transition"], f["time"]) for f in sup.fired] == [("arm_1", 1.5),
                                                                 ("arrive_1", 3.5)]


def test_held_readings_from_before_a_firing_do_not_reach_the_next_step():
    # step 1 ends on its clock at 1.0 s, while the readings of 0, 0.5 and 1.0 s are still held;
    # they start the track at 1.5 s but were taken before step 2 began: its detector arms on
    # readings of its own (1.5, 2.0, 2.5 s), not at 1.5 s on the held ones
    net = hand_net([{"from": "a", "to": "b", "heading": 0.0, "until": {"elapsed": 1.0}},
                    {"from": "b", "to": "c", "heading": 90.0, "timeout": 60.0,
                     "until": {"crosses": 2.0, "going": "deeper"}}], confirm=3)
    series = [1.6, 1.7, 1.8, 1.85, 1.86, 1.87, 1.88]
    sup = Supervisor(net)
    for k, d in enumerate(series):
        sup.step(Observation(t=0.5 * k, depth=d))
    assert [(f["transition"], f["time"]) for f in sup.fired] == [("arrive_1", 1.0),
                                                                 ("arm_2", 2.5)]


def test_only_the_first_bottom_track_releases_held_readings():
    f = SpikeFilter(base=0.15, rate=0.25, need=3, window=9)
    start = [f.take(float(k), d) for k, d in enumerate((2.0, 2.05, 2.1, 2.1))]
    assert start == [[], [], [], [(0.0, 2.0), (1.0, 2.05), (2.0, 2.1), (3.0, 2.1)]]
    # a wall: 5 m shallower, off the track; 2 s on, 3 readings that agree restart it, and
    # only the reading that restarts it counts (a relock may be onto repeated spikes)
    wall = [f.take(float(k), d) for k, d in enumerate((7.0, 7.0, 7.02, 7.01), start=4)]
    assert wall == [[], [], [], [(7.0, 7.01)]]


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


def test_a_repeated_value_is_healthy_the_same_sample_again_is_a_lost_sensor():
    # contract (DESIGN 7): freshness by stamp, sequence or transport, never by value. A
    # noise-free sounder over a flat bottom repeats its value: healthy. The same sample handed
    # again (its stamp unchanged) is no fresh reading: lost after safety.sensor_timeout.
    net = hand_net([{"from": "a", "to": "b", "heading": 0.0, "until": {"elapsed": 30.0}}])
    for stamps in (lambda k: None, lambda k: k):  # new by the transport, new by sequence
        sup = Supervisor(net)
        k = 0
        while not sup.finished:
            sup.step(Observation(t=0.5 * k, depth=1.234, depth_stamp=stamps(k)))
            k += 1
        assert sup.done and sup.fired[-1]["t"] == pytest.approx(30.0)
    sup = Supervisor(net)
    k = 0
    while not sup.finished:
        stamp = min(k, 20)  # from t = 10 s, the vehicle hands its last sample again
        sup.step(Observation(t=0.5 * k, depth=1.0 + stamp / 100, depth_stamp=stamp))
        k += 1
    assert sup.aborted and sup.abort_reason == "echosounder_lost"
    assert sup.fired[-1]["t"] == pytest.approx(15.0)
    assert sup.fired[-1]["transition"] == "fault_1_echosounder_lost"
    lost = [e for e in sup.events if e["kind"] == "echosounder_lost"]
    assert len(lost) == 1 and "same sample" in lost[0]["message"]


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


# --- faults, clocks, meta -------------------------------------------------------------------
from reasoning.mission import Safety  # noqa: E402


def fault_net(**safety):
    plan = Plan.from_dict({"query": "hand-made", "start": "a", "steps": [
        {"from": "a", "to": "b", "kind": "leg", "cycle": None, "lap": None, "cost": 100.0,
         "heading": 90.0, "until": {"elapsed": 100.0}},
        {"from": "b", "to": "c", "kind": "leg", "cycle": None, "lap": None, "cost": 100.0,
         "heading": 0.0, "until": {"crosses": 2.0, "going": "deeper"}}]})
    return build_mission_net(plan, speed=1.0, hysteresis=0.1, confirm=3, timeout_factor=3.0,
                             safety=Safety(**{"sensor_timeout": 5.0, "min_depth": 0.5,
                                              "max_duration": None, **safety}))


def run_stream(sup, stream, dt=0.5, t_end=1000.0):
    """stream(t, k) -> (t_obs, depth, heading); returns the mission time of the last fresh
    echosounder reading seen before the end."""
    t, k = 0.0, 0
    while not sup.finished and t <= t_end:
        t_obs, depth, heading = stream(t, k)
        sup.step(Observation(t=t_obs, depth=depth, heading=heading))
        t += dt
        k += 1


@pytest.mark.parametrize("fault_at", [30.0, 100.5, 101.5, 130.0])  # in step 1, 2 (arming, armed)
def test_a_dead_echosounder_aborts_within_sensor_timeout_from_every_step(fault_at):
    net = fault_net()
    sup = Supervisor(net)

    def stream(t, k):
        if t >= fault_at:
            return t, None, 90.0
        if sup.step_number == 2 and t >= 101.0:
            return t, 1.5 + 0.001 * (k % 3), 90.0  # armed (near side), not crossing
        return t, 2.5 + 0.001 * (k % 3), 90.0
    run_stream(sup, stream)
    assert sup.aborted and sup.abort_reason == "echosounder_lost"
    assert fault_at + 4.5 <= sup.fired[-1]["time"] <= fault_at + 5.0 + 1.0
    assert sup.command.abort and sup.command.surface and sup.command.speed == 0.0
    assert sup.state()["abort_reason"] == "echosounder_lost"


def test_a_dead_echosounder_and_a_silent_compass_are_lost_sensors():
    net = fault_net()
    sup = Supervisor(net, sensors=("echosounder", "compass"))
    run_stream(sup, lambda t, k: (t, 2.5 + 0.001 * (k % 3),
                                  None if t >= 20 else 90.0 + 0.1 * (k % 2)))
    assert sup.abort_reason == "compass_lost" and 24.5 <= sup.fired[-1]["time"] <= 26.0
    # a steady compass is a healthy one
    sup = Supervisor(net, sensors=("echosounder", "compass"))
    run_stream(sup, lambda t, k: (t, 2.5 if t < 40 else None, 90.0))
    assert sup.abort_reason == "echosounder_lost"  # dead from t = 40
    assert 44.5 <= sup.fired[-1]["time"] <= 46.0
    # without the compass among the sensors, a missing heading is no fault
    sup = Supervisor(net)
    run_stream(sup, lambda t, k: (t, 2.5 if t < 40 else None, None))
    assert sup.abort_reason == "echosounder_lost"
    assert 44.5 <= sup.fired[-1]["time"] <= 46.0


def test_the_supervisor_refuses_the_compass_when_the_net_has_no_compass_fault():
    plan = Plan.from_dict({"query": "q", "start": "a", "steps": [
        {"from": "a", "to": "b", "kind": "leg", "cycle": None, "lap": None, "cost": 10.0,
         "heading": 90.0, "until": {"elapsed": 10.0}}]})
    net = build_mission_net(plan, sensors=("echosounder",))
    Supervisor(net)
    with pytest.raises(ValueError, match="compass_lost"):
        Supervisor(net, sensors=("echosounder", "compass"))
    with pytest.raises(ValueError, match="unknown sensor"):
        Supervisor(net, sensors=("echosounder", "sonar"))


def test_shallow_water_confirmed_aborts_a_spike_does_not():
    net = fault_net()
    sup = Supervisor(net)
    run_stream(sup, lambda t, k: (t, 0.3 if k in (10, 11) else 2.5 + 0.001 * (k % 3), 90.0),
               t_end=50.0)
    assert not sup.finished  # two readings under 0.5 m: confirm is 3
    sup = Supervisor(net)
    run_stream(sup, lambda t, k: (t, 0.3 + 0.001 * (k % 3) if t >= 20 else 2.5 + 0.001 * (k % 3),
                                  90.0))
    # a 2.2 m step in 0.5 s is off the bottom's track (a spike?); after 2 s without a reading
    # on the track, 3 readings that agree with each other start it again (at 22 s), and 3
    # confirm the shallows
    assert sup.abort_reason == "shallow" and sup.fired[-1]["time"] == pytest.approx(23.0)
    sup = Supervisor(net)  # a bottom shoaling at a plausible rate: confirmed by 3 readings
    run_stream(sup, lambda t, k: (t, max(0.3, 2.5 - 0.2 * max(0.0, t - 9.0)), 90.0))
    # under 0.5 m from 19.5 s: 19.5, 20, 20.5
    assert sup.abort_reason == "shallow" and sup.fired[-1]["time"] == pytest.approx(20.5)


def test_max_duration_aborts_at_the_endurance_budget():
    net = fault_net(max_duration=150.0)
    sup = Supervisor(net)
    run_stream(sup, lambda t, k: (t, 2.5 + 0.001 * (k % 3), 90.0))
    assert sup.abort_reason == "max_duration" and sup.fired[-1]["time"] == pytest.approx(150.0)


@pytest.mark.parametrize("kind, jump", [("clock_backwards", -30.0), ("clock_backwards", -3600.0),
                                        ("clock_jump", 3600.0), ("clock_invalid", math.nan),
                                        ("clock_invalid", math.inf)])
def test_clock_faults_neither_fire_nor_postpone_a_step(kind, jump):
    net = fault_net()
    reference = Supervisor(net)
    run_stream(reference, lambda t, k: (t, 2.5 + 0.001 * (k % 3), 90.0), t_end=200.0)
    sup = Supervisor(net)

    def stream(t, k):
        depth = 2.5 + 0.001 * (k % 3)
        if t < 50.0:
            return t, depth, 90.0
        if math.isnan(jump) or math.isinf(jump):
            return (jump if 50.0 <= t < 52.0 else t), depth, 90.0
        return t + jump, depth, 90.0  # the clock stepped at t = 50 and goes on from there
    run_stream(sup, stream, t_end=200.0)
    assert kind in [e["kind"] for e in sup.events]
    # the leg ends at 100 s of mission time, give or take one observation period
    arrive = next(f for f in sup.fired if f["transition"] == "arrive_1")
    ref = next(f for f in reference.fired if f["transition"] == "arrive_1")
    assert abs(arrive["time"] - ref["time"]) <= 0.5 + 1e-9
    assert not sup.aborted or sup.abort_reason == "timeout"


def test_nan_time_does_not_disable_the_timeouts():
    net = fault_net()
    sup = Supervisor(net)
    run_stream(sup, lambda t, k: (t if t < 10 else math.nan, 2.5 + 0.001 * (k % 3), 90.0))
    # the readings are lost with the clock: the abort names the clock, on time
    assert sup.aborted and sup.abort_reason == "clock_invalid"
    assert sup.fired[-1]["t"] is None and sup.fired[-1]["to"] == "abort"
    assert 14.5 <= sup.time <= 16.0 and sup.command.abort and sup.command.surface


def test_meta_sensors_and_abort_reason_come_back_on_resume(tmp_path):
    journal = tmp_path / "run.jsonl"
    net = fault_net()
    meta = {"seed": 3, "current": [0.1, 0.0]}
    sup = Supervisor(net, journal=journal, sensors=("echosounder", "compass"), meta=meta)
    run_stream(sup, lambda t, k: (t, 2.5 + 0.001 * (k % 3), 90.0 + 0.1 * (k % 2)), t_end=105.0)
    sup.close()
    back = Supervisor.resume(journal, expect=net)
    assert back.meta == meta and back.sensors == ("echosounder", "compass")
    assert back.marking == sup.marking and back.time == sup.fired[-1]["time"]
    assert back._enabled == {k: v for k, v in sup._enabled.items()}
    # it goes on; a dead sounder after the resume still aborts on time
    t = 106.0
    while not back.finished:
        back.step(Observation(t=t, depth=None, heading=90.0 + 0.1 * (t % 1)))
        t += 0.5
    assert back.abort_reason == "echosounder_lost" and back.fired[-1]["time"] <= 106.0 + 6.0
    back.close()
    again = Supervisor.resume(journal)
    assert again.aborted and again.abort_reason == "echosounder_lost"
    records, _ = read_journal(journal)
    assert records[0]["meta"] == meta and records[0]["sensors"] == ["echosounder", "compass"]


def test_an_observation_without_a_valid_time_fires_no_arrival():
    net = fault_net()
    sup = Supervisor(net)
    for k in range(200):  # t = 0 .. 99.5 s, the leg ends at 100 s
        sup.step(Observation(t=k * 0.5, depth=2.5 + 0.001 * (k % 3)))
    assert sup.fired == []
    sup.step(Observation(t=math.nan, depth=2.5))  # due now, but the time is not known
    sup.step(Observation(t=math.inf, depth=2.501))
    assert sup.fired == [] and not sup.finished
    sup.step(Observation(t=100.5, depth=2.502))
    assert [f["transition"] for f in sup.fired] == ["arrive_1"]


class HostClock:
    """The host's monotonic clock, driven by the test."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def fly_clock(vehicle_clock, t_end=300.0, dt=0.5, **kw):
    """Observations every ``dt`` s of host time, stamped ``vehicle_clock(host)``, from a live
    sounder and compass; the supervisor and the host time it stopped at."""
    host = HostClock()
    sup = Supervisor(fault_net(), sensors=("echosounder", "compass"), monotonic=host, **kw)
    k = 0
    while not sup.finished and host.now <= t_end:
        sup.step(Observation(t=vehicle_clock(host.now), depth=2.5, heading=90.0))
        host.now += dt
        k += 1
    return sup, host.now - dt


@pytest.mark.parametrize("name, clock", [
    ("stops", lambda h: min(h, 40.0)),
    ("crawls", lambda h: h if h < 40.0 else 40.0 + 0.2 * (h - 40.0)),
    ("jumps too far to advance", lambda h: h if h < 40.0 else 1e308 + h),
    ("jumps back and stops", lambda h: h if h < 40.0 else 10.0)])
def test_a_vehicle_clock_that_stops_or_crawls_is_clock_stopped(name, clock):
    """Held against the host's monotonic clock: no lost sensor, no step, but clock_stopped,
    within sensor_timeout (5 s) of host time."""
    sup, stopped = fly_clock(clock)
    assert sup.aborted and sup.abort_reason == "clock_stopped", (name, sup.events[-3:])
    assert 40.0 < stopped <= 40.0 + 5.0 + 0.5, name
    assert sup.command.abort and sup.command.surface and sup.command.speed == 0.0
    assert [e["kind"] for e in sup.events][-1] == "clock_stopped"
    assert not any(e["kind"].endswith("_lost") for e in sup.events)
    assert sup.fired[-1]["to"] == "abort"  # the net's own way into abort


@pytest.mark.parametrize("name, clock", [
    ("true", lambda h: 1000.0 + h),
    ("a little slow", lambda h: 0.8 * h),
    ("fast (a simulated /clock)", lambda h: 20.0 * h),
    ("stepped back once", lambda h: h if h < 40.0 else h - 30.0),
    ("stepped forward once", lambda h: h if h < 40.0 else h + 3600.0)])
def test_a_sane_clock_is_no_fault(name, clock):
    sup, _ = fly_clock(clock, t_end=1500.0)
    assert sup.abort_reason != "clock_stopped", (name, sup.events)
    assert sup.abort_reason == "timeout", name  # the isobath never shows: step 2 times out


def test_a_clock_abort_comes_back_on_resume(tmp_path):
    journal = tmp_path / "run.jsonl"
    host = HostClock()
    sup = Supervisor(fault_net(), journal=journal, monotonic=host)
    while not sup.finished:
        sup.step(Observation(t=min(host.now, 20.0), depth=2.5))
        host.now += 0.5
    sup.close()
    assert sup.abort_reason == "clock_stopped"
    back = Supervisor.resume(journal)
    assert back.aborted and back.abort_reason == "clock_stopped"
    assert back.command.abort and [e["kind"] for e in back.events] == ["clock_stopped"]
    assert back.step(Observation(t=30.0, depth=2.5)).abort
