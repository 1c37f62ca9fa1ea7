"""`gozone run --vehicle riptide` end to end, against the FAKE uXMS and uPokeDB of
tests/fixtures (MOOS cannot be installed here: the fakes reproduce the real tools' formats)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "fixtures"

MISSION = """gozone: 1
name: pond
speed: 0.5
zones: {a: [0, 0], b: [1, 0], c: [1, 1]}
cycles:
  tri:
    - {from: a, to: b, heading: 90, until: {elapsed: 1.5}}
    - {from: b, to: c, heading: 0, until: {elapsed: 1.5}}
    - {from: c, to: a, heading: 225, until: {elapsed: 1.5}}
"""


def tools_env(tmp_path, **extra) -> dict:
    """PATH with the FAKE uXMS and uPokeDB under their real names, and their settings."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "uXMS").symlink_to(FIXTURES / "fake_uXMS")
    (bin_dir / "uPokeDB").symlink_to(FIXTURES / "fake_uPokeDB")
    env = dict(os.environ)
    env["PATH"] = f"{bin_dir}{os.pathsep}{os.path.dirname(sys.executable)}{os.pathsep}" \
                  f"{env.get('PATH', '')}"
    env.update(FAKE_UPOKEDB_LOG=str(tmp_path / "pokes.jsonl"), **extra)
    return env


def gozone_run(tmp_path, mission_text, query, env):
    mission = tmp_path / "pond.yaml"
    mission.write_text(mission_text)
    p = subprocess.run([sys.executable, "-m", "cli", "run", str(mission), query,
                        "--vehicle", "riptide", "--journal", str(tmp_path / "j"), "--json"],
                       capture_output=True, text=True, timeout=120, env=env)
    journal = [json.loads(line) for line in (tmp_path / "j").read_text().splitlines()]
    return p, json.loads(p.stdout), journal


def poke_log(tmp_path) -> list:
    return [json.loads(line) for line in (tmp_path / "pokes.jsonl").read_text().splitlines()]


def final_invocation(pokes) -> dict:
    """The variables of the last uPokeDB that poked, as it poked them."""
    last = max((q for q in pokes if q["applied"]), key=lambda q: q["t"])["invocation"]
    return {q["var"]: q["value"] for q in pokes if q["invocation"] == last}


def load() -> float:
    """Runnable processes per core over the last minute (1.0: every core busy)."""
    return os.getloadavg()[0] / (os.cpu_count() or 1)


def margin_for_load(quiet: float) -> float:
    """A latency bound for work that starts a process: ``quiet`` seconds on a machine with
    a process per core or fewer, half a second more per extra runnable process per core
    (a Python start-up took about that much longer each), at most ``quiet + 3`` s."""
    return quiet + min(3.0, 0.5 * max(0.0, load() - 1.0))


def live(seconds, every=0.2, deeper=0.0):
    """Scenario steps of a live vehicle for ``seconds``: NAV values that change a little at
    each report, as real sensors' do (the supervisor takes a value repeated exactly for
    ``safety.sensor_timeout`` for a frozen sensor); the bottom goes ``deeper`` m a second."""
    steps = []
    for k in range(round(seconds / every)):
        steps.append({"publish": {"NAV_HEADING": 90.0 + 0.1 * (k % 3), "NAV_DEPTH": 1.0,
                                  "NAV_ALTITUDE": 2.0 + 0.01 * (k % 4)
                                  + deeper * k * every}})
        steps.append({"stream": every})
    return steps


# the first leg ends on an isobath: the readings must reach the supervisor, each once
CROSSING = MISSION.replace("until: {elapsed: 1.5}}", "until: {crosses: 3.5, going: deeper}}",
                           1)


def test_run_on_the_riptide_through_the_moos_tools(tmp_path):
    assert "crosses: 3.5" in CROSSING
    # water depth 3.0 m, going deeper by 0.25 m/s: armed (3 readings short of 3.4 m), then
    # 3.5 m after 2 s, confirmed by 3 more
    scenario = {"interval": 0.1, "then": "stream", "steps": live(30.0, deeper=0.25)}
    env = tools_env(tmp_path, FAKE_UXMS_SCENARIO_JSON=json.dumps(scenario))
    p, doc, journal = gozone_run(tmp_path, CROSSING, "reach c", env)
    assert p.returncode == 0, p.stderr
    assert doc["status"] == "done" and doc["vehicle"] == "riptide"
    assert [f["transition"] for f in doc["fired"]] == ["arm_1", "arrive_1", "arrive_2"]
    pokes = poke_log(tmp_path)
    headings = [q["value"] for q in pokes if q["var"] == "DESIRED_HEADING"]
    assert 90.0 in headings and 0.0 in headings  # the two legs' headings were commanded
    speeds = [q for q in pokes if q["var"] == "DESIRED_SPEED"]
    assert speeds[-1]["value"] == 0.0  # done: the Riptide is stopped
    assert any(q["value"] == 0.5 for q in speeds)
    # the final stop, in full, in one uPokeDB: the heading held, speed 0, the depth held
    assert final_invocation(pokes) == {"DESIRED_HEADING": 0.0, "DESIRED_SPEED": 0.0,
                                       "DESIRED_DEPTH": 0.0}
    events = [r["event"] for r in journal if r.get("kind") == "event"]
    assert "riptide_final_stop" in events and "riptide_uxms_started" in events
    # the MCAP log beside the journal: the run's firings, no track (a vehicle has none)
    from gozone_runtime.mcaplog import read_log
    assert doc["mcap"] == str(tmp_path / "j.mcap")
    log = read_log(doc["mcap"])
    assert log.cut is None and not log.topic("/gozone/track")
    assert [m["transition"] for m in log.topic("/gozone/events") if m["kind"] == "fire"] == \
        ["arm_1", "arrive_1", "arrive_2"]
    assert len(log.topic("/gozone/observation")) == doc["observations"]


LONG_MISSION = MISSION.replace("elapsed: 1.5", "elapsed: 20") + \
    "safety: {sensor_timeout: 2.0}\n"


def test_riptide_manual_override_then_stale_nav_aborts(tmp_path):
    """On the fakes: MOOS_MANUAL_OVERIDE true for 2 s pauses the mission and silences the
    bridge; then the NAV data freezes: the Riptide is stopped (DESIRED_SPEED 0,
    DESIRED_DEPTH 0) within safety.sensor_timeout + a stated margin, the mission aborts on the lost
    sensor, the final stop goes out in full, and every event is in the journal (the failed
    pokes one by one)."""
    scenario = {"interval": 0.1, "then": "stream", "steps": [
        *live(1.5),
        {"publish": {"MOOS_MANUAL_OVERIDE": "true"}},
        *live(2.0),
        {"publish": {"MOOS_MANUAL_OVERIDE": "false"}},
        *live(2.0),
        {"freeze": ["NAV_HEADING", "NAV_DEPTH", "NAV_ALTITUDE"]},
        {"mark": "frozen"},
    ]}
    env = tools_env(tmp_path, FAKE_UXMS_SCENARIO_JSON=json.dumps(scenario),
                    FAKE_UPOKEDB_FAIL_FIRST="3", FAKE_UPOKEDB_TICK="0.2",
                    FAKE_UXMS_MARK_LOG=str(tmp_path / "marks.jsonl"))
    p, doc, journal = gozone_run(tmp_path, LONG_MISSION, "reach c", env)
    assert p.returncode == 1, p.stderr
    assert doc["status"] == "aborted" and doc["fired"][-1]["to"] == "abort", doc["fired"]
    reasons = [r.get("abort_reason") for r in journal if r.get("kind") == "fire"]
    assert reasons[-1] in ("echosounder_lost", "compass_lost"), reasons
    lost_at = doc["fired"][-1]["t"]
    assert 1.5 <= doc["paused"] <= 2.5, doc["paused"]
    events = [r for r in journal if r.get("kind") == "event"]

    def when(kind):
        return [e["t"] for e in events if e["event"] == kind]

    (on,), (off,) = when("riptide_manual"), when("riptide_automatic")
    pokes = poke_log(tmp_path)
    applied = [q["t"] for q in pokes if q["applied"]]
    assert not [t for t in applied if on + 0.05 < t < off], (on, off)
    # when the fake really froze the data (its own mark: under load its script runs late,
    # so the 5.5 s it was written for is only a lower bound)
    marks = [json.loads(line) for line in (tmp_path / "marks.jsonl").read_text().splitlines()]
    frozen = next(m["t"] for m in marks if m["mark"] == "frozen")
    assert frozen >= when("riptide_uxms_started")[0] + 1.5 + 2.0 + 2.0 - 0.1
    speeds = sorted((q for q in pokes if q["applied"] and q["var"] == "DESIRED_SPEED"),
                    key=lambda q: q["t"])
    # The bridge's own decision, on its clock: NAV stale for safety.sensor_timeout (2 s),
    # seen within its 0.1 s poll; 0.5 s of margin for a thread woken late on a busy machine.
    # (or the supervisor's abort on the lost sensor, whichever came first: its final stop)
    lost_event = min(when("riptide_sensor_lost") + [lost_at])
    assert 2.0 - 0.5 <= lost_event - frozen <= 2.0 + 0.5, lost_event - frozen
    assert frozen + 2.0 - 0.5 < lost_at < frozen + 2.0 + margin_for_load(1.0), (frozen, lost_at)
    # End to end, the stop must also go through one uPokeDB, here a Python fake whose start-up
    # grows with the machine's load: 1.0 s on a quiet machine, more under load (stated by
    # margin_for_load; 3.04-3.39 s were measured at a load of 7 on 2 cores against 3.0 s).
    stop = next(q for q in speeds if q["t"] > frozen and q["value"] == 0.0)
    assert stop["t"] - lost_event <= margin_for_load(1.0), (stop["t"] - lost_event, load())
    assert all(q["value"] == 0.0 for q in speeds if q["t"] >= stop["t"])
    assert final_invocation(pokes) == {"DESIRED_HEADING": 90.0, "DESIRED_SPEED": 0.0,
                                       "DESIRED_DEPTH": 0.0}
    failed = {q["invocation"] for q in pokes if q["outcome"] == "failed"}
    # the 3 scripted failures, each in the journal; a loaded machine may add a poke timeout
    assert len(failed) == 3 and len(when("riptide_poke_failed")) >= 3
    assert when("riptide_final_stop")
