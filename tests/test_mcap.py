"""MCAP logs: what `simulate --mcap` writes, read back with the `mcap` library itself, and
replayed; a log cut short by a crash; the operator's abort, recorded and replayed."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

mcap = pytest.importorskip("mcap")
from mcap.reader import make_reader  # noqa: E402

from gozone_runtime.mcaplog import McapLog, read_log  # noqa: E402
from gozone_runtime.replay import replay  # noqa: E402
from gozone_runtime.simulate import SimOptions, simulate  # noqa: E402
from gozone_runtime.supervisor import Supervisor  # noqa: E402
from gozone_runtime.telemetry import CHANNELS, Telemetry  # noqa: E402
from gozone_runtime.view import open_view  # noqa: E402
from vehicles.protocol import Observation  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"
TY_BATHY = ROOT / "examples" / "ty_colo_bathy.xyz"
QUERY = "loop small_l 1 time then reach b2"


def gozone(*args, cwd=None):
    env = dict(os.environ)
    env.pop("GOZONE_DEBUG", None)
    p = subprocess.run([sys.executable, "-m", "cli", *map(str, args)], capture_output=True,
                       text=True, cwd=cwd, env=env, timeout=180)
    return p.returncode, p.stdout, p.stderr


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """One simulate with --mcap, --log and --json (seed 7, noisier sounder)."""
    d = tmp_path_factory.mktemp("mcap")
    log, csv_path = d / "run.mcap", d / "run.csv"
    code, out, err = gozone("simulate", TY_COLO, QUERY, "--seed", 7, "--noise", 0.05,
                            "--mcap", log, "--log", csv_path, "--json")
    assert code == 0, err
    report = json.loads(out)
    assert report["status"] == "done" and report["mcap"] == str(log)
    return d, log, csv_path, report


def raw(path):
    """Every message by topic, with the mcap library's own reader (not ours)."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        msgs = {}
        for schema, channel, message in reader.iter_messages():
            msgs.setdefault(channel.topic, []).append((message.log_time,
                                                       json.loads(message.data)))
        attachments = {a.name: a.data for a in reader.iter_attachments()}
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, msgs, attachments, metadata


def test_channels_are_json_with_json_schemas(flown):
    _, log, _, _ = flown
    summary, msgs, _, _ = raw(log)
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == set(CHANNELS)
    for topic, channel in topics.items():
        assert channel.message_encoding == "json"
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "jsonschema"
        doc = json.loads(schema.data)
        assert doc["type"] == "object"
        assert msgs.get(topic), f"no message on {topic}"
        for _, m in msgs[topic]:  # every message has what its schema requires
            missing = [k for k in doc["required"] if k not in m]
            assert not missing, (topic, missing, m)
            for k, v in m.items():
                want = doc["properties"][k].get("type")
                if want is None:
                    continue
                kinds = want if isinstance(want, list) else [want]
                py = {"number": (int, float), "integer": int, "string": str, "boolean": bool,
                      "object": dict, "array": list, "null": type(None)}
                assert any(isinstance(v, py[t]) for t in kinds), (topic, k, v, want)
    times = [t for _, ms in msgs.items() for t, _ in ms]
    assert summary.statistics.message_count == len(times)


def test_attachments_and_metadata(flown):
    _, log, _, _ = flown
    _, _, attachments, metadata = raw(log)
    assert attachments["ty_colo.yaml"] == TY_COLO.read_bytes()
    assert attachments["ty_colo_bathy.xyz"] == TY_BATHY.read_bytes()
    plan = json.loads(attachments["plan.json"])
    assert plan["status"] == "ok" and plan["query"] == QUERY and plan["steps"]
    from petri.pnml import parse_pnml
    pt = parse_pnml(attachments["net.pnml"])
    assert len(pt.places) > len(plan["steps"])
    meta = metadata["gozone"]
    assert meta["seed"] == "7" and meta["version"]
    options = json.loads(meta["options"])
    assert options["noise"] == 0.05 and options["simulation"]["seed"] == 7


def test_firings_and_steps_are_the_reports(flown):
    _, log, _, report = flown
    _, msgs, _, _ = raw(log)
    fired = [(m["transition"], m["t"]) for _, m in msgs["/gozone/events"] if m["kind"] == "fire"]
    assert fired == [(f["transition"], f["time"]) for f in report["fired"]]
    steps = [m["step"] for _, m in msgs["/gozone/state"]]
    assert steps[0] == 1 and len(set(steps)) > 3  # the step changes with the run
    assert msgs["/gozone/state"][-1][1]["status"] == "done"
    end = [m for _, m in msgs["/gozone/events"] if m["kind"] == "end"]
    assert len(end) == 1 and end[0]["status"] == "done"
    stamps = [t for t, _ in msgs["/gozone/observation"]]
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]


def test_track_is_the_log_csv(flown):
    _, log, csv_path, _ = flown
    _, msgs, _, _ = raw(log)
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    track = [m for _, m in msgs["/gozone/track"]]
    assert len(track) == len(rows) > 100
    for m, r in zip(track, rows):
        for key in ("t", "east", "north"):
            assert float(f"{m[key]:.6g}") == pytest.approx(float(r[key]), abs=1e-9), (key, m, r)


def test_replay_of_the_log_gives_the_same_firings(flown):
    d, log, _, report = flown
    code, out, err = gozone("replay", TY_COLO, QUERY, log, "--json", "--mcap", d / "re.mcap")
    assert code == 0, err
    r = json.loads(out)
    assert r["status"] == "done" and r["cut"] is None and r["differences"] == []
    assert [(f["transition"], f["time"]) for f in r["fired"]] == \
        [(f["transition"], f["time"]) for f in report["fired"]]
    again = read_log(d / "re.mcap")  # the replay's own log: the same firings again
    assert again.cut is None and "/gozone/track" not in {t for t, _, _ in again.messages}
    assert [m["transition"] for m in again.topic("/gozone/events") if m["kind"] == "fire"] == \
        [f["transition"] for f in report["fired"]]


def test_a_log_cut_short_replays_to_its_last_message(flown):
    d, log, _, report = flown
    data = log.read_bytes()
    full = read_log(log)
    obs_total = len(full.topic("/gozone/observation"))
    cut = d / "cut.mcap"
    cut.write_bytes(data[:int(len(data) * 0.8) + 3])  # inside a record, no footer
    part = read_log(cut)
    assert part.cut and "cut short" in part.cut
    n = len(part.topic("/gozone/observation"))
    assert 0 < n < obs_total
    assert part.messages == full.messages[:len(part.messages)]  # every complete message
    code, out, err = gozone("replay", TY_COLO, QUERY, cut)
    assert code == 0, err
    assert "cut short" in out and "unfinished" in out
    code, out, err = gozone("replay", TY_COLO, QUERY, cut, "--json")
    r = json.loads(out)
    assert r["cut"] and r["status"] == "unfinished" and r["observations"] == n
    names = [f["transition"] for f in report["fired"]]
    assert [f["transition"] for f in r["fired"]] == names[:len(r["fired"])]
    assert len(r["fired"]) < len(names)


def test_not_an_mcap_file_is_one_error_line(tmp_path):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 3)
    code, _, err = gozone("replay", TY_COLO, QUERY, bad)
    assert code == 2 and err.startswith("gozone: error: ") and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


# --- the operator's abort ------------------------------------------------------------------
@pytest.fixture(scope="module")
def mission_net():
    from petri.mission_net import build_mission_net
    from reasoning import Reasoner, load_mission
    from bathymetry import Bathymetry
    mission = load_mission(TY_COLO)
    with Reasoner(mission) as r:
        plan = r.query(QUERY)
    return mission, plan, build_mission_net(plan, mission), Bathymetry.load(TY_BATHY)


class AbortAt:
    """A sink that asks the operator's abort once the run's clock passes ``t``."""

    def __init__(self, telemetry, t):
        self.telemetry, self.t, self.asked = telemetry, t, None

    def publish(self, topic, log_time, message):
        if (self.asked is None and topic == "/gozone/observation"
                and (message["t"] or 0) >= self.t):
            self.asked = message["t"]
            assert self.telemetry.request_abort("a test")

    def close(self):
        pass


def test_operator_abort_is_the_nets_abort_and_replays(mission_net, tmp_path):
    mission, plan, net, bathy = mission_net
    z = mission.zones[plan.start]
    log = tmp_path / "abort.mcap"
    tele = open_view(net, plan, mission, mcap_path=log, seed=0)
    asker = AbortAt(tele, 90.0)
    tele.sinks.append(asker)
    journal = tmp_path / "abort.journal"
    rep = simulate(net, (z.east, z.north), bathy, SimOptions(seed=0), journal=journal,
                   telemetry=tele)
    tele.end(rep.status, rep.cause)
    assert rep.status == "aborted" and rep.cause == "operator"
    last = rep.fired[-1]
    assert net.transitions[last["transition"]].outputs == {"abort": 1}
    # within one control period (0.2 s) of the request
    assert 0 < last["time"] - asker.asked <= 0.2 + 1e-9
    assert any(e["kind"] == "operator_abort" for e in rep.events)
    r = replay(net, log)
    assert r.status == "aborted" and r.cause == "operator" and r.differences == []
    assert [f["transition"] for f in r.fired] == [f["transition"] for f in rep.fired]
    sup = Supervisor.resume(journal, expect=net)  # the journal keeps why it aborted
    assert sup.aborted and sup.abort_reason == "operator"


def test_request_abort_ends_a_paused_mission_too(mission_net):
    _, _, net, _ = mission_net
    sup = Supervisor(net, sensors=("echosounder",))
    sup.step(Observation(0.0, 2.0))
    sup.step(Observation(0.2, 2.1, manual=True))
    assert sup.paused and not sup.finished
    sup.request_abort()
    cmd = sup.step(Observation(0.4, 2.2, manual=True))
    assert sup.aborted and cmd.abort and cmd.surface and sup.abort_reason == "operator"
    n = len(sup.fired)
    sup.request_abort()  # over: nothing more fires
    sup.step(Observation(0.6, 2.2))
    assert len(sup.fired) == n


def test_mcap_log_closes_as_a_complete_file(tmp_path, mission_net):
    _, plan, net, _ = mission_net
    path = tmp_path / "tiny.mcap"
    sink = McapLog(path, {"gozone": {"seed": "1"}})
    t = Telemetry(net, plan, [sink])
    sup = Supervisor(net)
    for k in range(5):
        obs = Observation(k * 0.2, 3.0 + 0.01 * k)
        t.observe(obs, sup.step(obs), sup)
    t.end("interrupted", "test")
    rec = read_log(path)
    assert rec.cut is None and len(rec.topic("/gozone/observation")) == 5
    assert rec.topic("/gozone/events")[-1]["kind"] == "end"


class Recorder:
    """A sink that keeps every message with the supervisor's step when it was sent."""

    def __init__(self, telemetry):
        self.telemetry, self.messages = telemetry, []

    def publish(self, topic, log_time, message):
        self.messages.append((topic, self.telemetry.supervisor.step_number, message))

    def close(self):
        pass


def test_where_is_the_world_proofs_set_and_holds_the_track(mission_net):
    """The published cells of each proved step hold every true position of that step (the
    simulator flies within the mission's error bounds: compass noise 0.5 deg, no current)."""
    import math
    mission, plan, net, bathy = mission_net
    tele = open_view(net, plan, mission, bathymetry=bathy)
    rec = Recorder(tele)
    tele.sinks.append(rec)
    z = mission.zones[plan.start]
    rep = simulate(net, (z.east, z.north), bathy, SimOptions(seed=3), telemetry=tele)
    tele.end(rep.status, rep.cause)
    wheres = {m["step"]: m for t, _, m in rec.messages if t == "/gozone/where"}
    proved = {k: w for k, w in wheres.items() if w["source"] == "world"}
    assert proved and all(w["proved"] and w["cells"] for w in proved.values())
    assert all(not w["proved"] for k, w in wheres.items() if k not in proved)
    size = next(iter(proved.values()))["cell_size"]
    sets = {k: {(round(e / size), round(n / size)) for e, n in w["cells"]}
            for k, w in proved.items()}
    checked = 0
    previous = None
    for topic, step, m in rec.messages:
        if topic != "/gozone/track":
            continue
        key = (math.floor(m["east"] / size + 1e-9), math.floor(m["north"] / size + 1e-9))
        # the observation that fires belongs to the step it ends as well as the next one
        inside = [k for k in (step, previous) if k in sets and key in sets[k]]
        if step in sets or previous in sets:
            assert inside, (step, m)
            checked += 1
        previous = step
    assert checked > 100


def test_a_run_killed_mid_way_leaves_a_log_that_replays_to_the_kill(tmp_path):
    """SIGKILL (no chance to close anything): the log has no footer, is read to its last
    complete message, and replay says it was cut; its firings are the journal's."""
    import signal
    import time
    from gozone_runtime.journal import read_journal
    journal = tmp_path / "killed.journal"
    env = dict(os.environ)
    env.pop("GOZONE_DEBUG", None)
    proc = subprocess.Popen([sys.executable, "-m", "cli", "run", str(TY_COLO), QUERY,
                             "--vehicle", "sim", "--journal", str(journal), "--pace", "40"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end:  # wait for the third firing, then kill
            fires = []
            if journal.exists():
                try:
                    fires = [r for r in read_journal(journal)[0] if r.get("kind") == "fire"]
                except Exception:  # a journal being written
                    pass
            if len(fires) >= 3:  # the log is written after the journal: wait for it too
                try:
                    logged = [m for m in read_log(tmp_path / "killed.mcap").topic("/gozone/events")
                              if m["kind"] == "fire"]
                except Exception:  # not yet a log
                    logged = []
                if len(logged) >= 3:
                    break
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    log = tmp_path / "killed.mcap"
    part = read_log(log)
    assert part.cut and "no footer" in part.cut
    recorded = [m["transition"] for m in part.topic("/gozone/events") if m["kind"] == "fire"]
    fires = [r["transition"] for r in read_journal(journal)[0] if r.get("kind") == "fire"]
    assert len(recorded) >= 3 and fires[:len(recorded)] == recorded
    r = replay(mission_net_of(QUERY), log)
    assert r.cut and r.status == "unfinished" and r.differences == []
    assert [f["transition"] for f in r.fired] == recorded


def mission_net_of(query):
    from petri.mission_net import build_mission_net
    from reasoning import Reasoner, load_mission
    mission = load_mission(TY_COLO)
    with Reasoner(mission) as r:
        return build_mission_net(r.query(query), mission)


def test_replay_is_exact_with_dropouts_spikes_and_a_frozen_sounder(mission_net, tmp_path):
    """Dropouts, spikes, a frozen or a silent sounder: the replay of the log fires as the run
    did (the log keeps each reading's own stamp, which the supervisor judges freshness by)."""
    mission, plan, net, bathy = mission_net
    z = mission.zones[plan.start]
    for k, faults in enumerate((("freeze@50+8",), ("echosounder@70+3",), ())):
        log = tmp_path / f"noisy{k}.mcap"
        tele = open_view(net, plan, mission, mcap_path=log)
        rep = simulate(net, (z.east, z.north), bathy,
                       SimOptions(seed=11 + k, dropout=0.2, spikes=0.05, noise=0.05,
                                  faults=faults), telemetry=tele)
        tele.end(rep.status, rep.cause)
        rec = read_log(log)
        assert any(o["depth_stamp"] is not None for o in rec.topic("/gozone/observation"))
        r = replay(net, log)
        assert r.cut is None and r.differences == [], r.differences
        assert [(f["transition"], f["time"]) for f in r.fired] == \
            [(f["transition"], f["time"]) for f in rep.fired]
        assert r.status == rep.status if rep.status in ("done", "aborted") else True
