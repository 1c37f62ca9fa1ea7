"""Replay of recorded missions from ROS1 bags (written here with rosbags, no ROS needed)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from gozone_runtime import Supervisor
from gozone_runtime.replay import replay
from gozone_runtime.simulate import SimOptions, make_vehicle
from petri.mission_net import build_mission_net
from reasoning import Reasoner, load_mission
from bathymetry import Bathymetry

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"
QUERY = "loop small_l 2 times then reach b2"


def record_simulated_run(path: Path, *, with_state=True, seed=5, tamper=None,
                         compass_until=None, compass_noise=0.5):
    """Fly the mission in the simulator and write what a Folaga would have recorded (no compass
    messages from ``compass_until`` s on, when given)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    Float64, String = store.types["std_msgs/msg/Float64"], store.types["std_msgs/msg/String"]
    mission = load_mission(TY_COLO)
    with Reasoner(mission) as r:
        plan = r.query(QUERY)
    net = build_mission_net(plan, mission)
    z = mission.zones[plan.start]
    vehicle = make_vehicle((z.east, z.north), plan.steps[0].heading, mission.speed,
                           Bathymetry.load(ROOT / "examples" / "ty_colo_bathy.xyz"),
                           SimOptions(seed=seed, dropout=0.05, compass_noise=compass_noise))
    sup = Supervisor(net)
    with Writer(path) as w:
        sounder = w.add_connection("/sensor_echosounder", Float64.__msgtype__, typestore=store)
        compass = w.add_connection("/sensor_heading", Float64.__msgtype__, typestore=store)
        state = w.add_connection("/gozone/state", String.__msgtype__, typestore=store)
        obs = vehicle.observe()
        while not sup.finished and obs.t < 5000:
            ns = int(round((obs.t + 1000.0) * 1e9))  # bag time: 1000 s after the epoch
            if compass_until is None or obs.t < compass_until:
                w.write(compass, ns - 1000, store.serialize_ros1(Float64(data=obs.heading),
                                                                 Float64.__msgtype__))
            depth = float("nan") if obs.depth is None else obs.depth
            w.write(sounder, ns, store.serialize_ros1(Float64(data=depth), Float64.__msgtype__))
            before = len(sup.fired)
            # the on-board supervisor ran on bag time too
            from vehicles.protocol import Observation
            cmd = sup.step(Observation(obs.t + 1000.0, obs.depth, obs.heading))
            if with_state and len(sup.fired) != before:
                last = dict(sup.fired[-1])
                if tamper:
                    last = tamper(last)
                w.write(state, ns + 1000, store.serialize_ros1(
                    String(data=json.dumps({"last_firing": last})), String.__msgtype__))
            vehicle.command(cmd)
            vehicle.advance(0.2)
            obs = vehicle.observe()
    return net, sup


def test_replay_gives_the_recorded_firings(tmp_path):
    bag = tmp_path / "run.bag"
    net, live = record_simulated_run(bag)
    report = replay(net, bag)
    assert report.status == "done" and live.done
    assert [f["transition"] for f in report.fired] == [f["transition"] for f in live.fired]
    for a, b in zip(report.fired, live.fired):  # bag times are whole nanoseconds
        assert a["time"] == pytest.approx(b["t"], abs=1e-6)
    assert report.recorded is not None and len(report.recorded) == len(live.fired)
    assert report.differences == []
    assert report.commands[-1]["done"] is True


def test_replay_reports_where_the_recording_differs(tmp_path):
    bag = tmp_path / "late.bag"

    def later(f):
        late = f["transition"].startswith("arrive_") and f["step"] == 3
        return {**f, "t": f["t"] + 5.0} if late else f
    net, _ = record_simulated_run(bag, tamper=later)
    report = replay(net, bag)
    kinds = [d["kind"] for d in report.differences]
    assert kinds == ["early"] and "arrive_03" in report.differences[0]["message"]


def test_replay_cli(tmp_path):
    bag = tmp_path / "run.bag"
    record_simulated_run(bag, with_state=False)
    p = subprocess.run([sys.executable, "-m", "cli", "replay", str(TY_COLO), QUERY,
                        str(bag), "--json"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["status"] == "done" and doc["recorded"] is None and doc["observations"] > 100
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all")
    p = subprocess.run([sys.executable, "-m", "cli", "replay", str(TY_COLO), QUERY,
                        str(tmp_path / "junk.bag")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.startswith("gozone: error: ") and "junk.bag" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


def test_a_bag_without_echosounder_readings_exits_2_naming_its_topics(tmp_path):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    Float64 = store.types["std_msgs/msg/Float64"]
    bag = tmp_path / "no_sounder.bag"
    with Writer(bag) as w:
        compass = w.add_connection("/sensor_heading", Float64.__msgtype__, typestore=store)
        sonar = w.add_connection("/sonar/range", Float64.__msgtype__, typestore=store)
        w.add_connection("/sensor_echosounder", Float64.__msgtype__, typestore=store)  # silent
        for k in range(20):
            raw = store.serialize_ros1(Float64(data=90.0 + k), Float64.__msgtype__)
            w.write(compass, 1_000_000_000 * (k + 1), raw)
            w.write(sonar, 1_000_000_000 * (k + 1) + 10, raw)
    p = subprocess.run([sys.executable, "-m", "cli", "replay", str(TY_COLO), QUERY,
                        str(bag)], capture_output=True, text=True, timeout=120)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert lines[0].startswith("gozone: error: ") and "no readings" in lines[0]
    for topic in ("/sensor_heading", "/sonar/range", "/sensor_echosounder"):
        assert topic in lines[0]
    # the same bag, told where its sounder is, replays (and its readings never cross 1.5 m)
    p = subprocess.run([sys.executable, "-m", "cli", "replay", str(TY_COLO), QUERY,
                        str(bag), "--echosounder-topic", "/sonar/range", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode in (0, 1), p.stderr
    assert json.loads(p.stdout)["observations"] == 20


def test_a_compass_that_falls_silent_in_the_bag_aborts_the_replay(tmp_path):
    bag = tmp_path / "compass.bag"
    silent_from = 1000.0 + 100.0  # bag time of the recording's 100th second
    net, _ = record_simulated_run(bag, with_state=False, compass_until=100.0)
    report = replay(net, bag)
    assert report.status == "aborted" and report.cause == "compass_lost"
    assert 0 <= report.fired[-1]["time"] - silent_from <= 5.0 + 1.0  # sensor_timeout + 1 s


def test_a_steady_compass_in_the_bag_replays_its_firings(tmp_path):
    """A compass without noise holds one value on each leg: every message is a new reading
    (freshness by transport, never by value), so nothing is lost and the replay fires as the
    recording did."""
    bag = tmp_path / "steady.bag"
    net, live = record_simulated_run(bag, compass_noise=0.0)
    report = replay(net, bag)
    assert live.done and len(live.fired) >= 10
    assert report.status == "done", (report.cause, report.fired[-2:])
    assert [f["transition"] for f in report.fired] == [f["transition"] for f in live.fired]
    assert report.differences == []
