"""The Folaga adapter with real ROS1: a real ``roscore`` on a port of its own, the simulated
Folaga node (``tests/rosfolaga_sim.py``, on a 20x simulated ``/clock``), ``rosbag record``, and
``gozone run ... --vehicle folaga`` in a child process (with its watchdog node, ``gozone
watchdog``, in a process of its own). The watchdog's and the adapter's decisions are also tested
without ROS at the end.

Skipped only when ``roscore`` is not installed at all (``scripts/setup-ros.sh`` installs it).
Every child runs in its own process group, killed in the fixtures' teardown; every wait has a
timeout.

Helpers for other tests (the replay tests, say): :func:`ros_master` / :func:`ros` (fixtures),
:func:`start_folaga_sim`, :class:`BagRecorder` (``rosbag record``), :func:`read_bag` (through
``rosbags``, no ROS needed) and :func:`gozone_run`.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import xmlrpc.client
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"
BATHY = ROOT / "examples" / "ty_colo_bathy.xyz"
SIM_NODE = ROOT / "tests" / "rosfolaga_sim.py"
QUERY = "loop small_l 2 times then reach b2"
SPEEDUP = 20.0
SENSOR_AND_COMMAND_TOPICS = ("/sensor_heading", "/sensor_echosounder", "/sensor_gps",
                             "/manual_control", "/aww_turn", "/aww_forward", "/loc_heading",
                             "/gozone/state", "/gozone/observation")
WATCHDOG = "/gozone_watchdog"


# ---------------------------------------------------------------------------------------------
# Processes

def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spawn(cmd, env, log: Path, cwd=ROOT) -> subprocess.Popen:
    """A child in a process group of its own, output to ``log``."""
    f = open(log, "wb")
    try:
        return subprocess.Popen([str(c) for c in cmd], env=env, cwd=cwd, stdout=f,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
    finally:
        f.close()


def stop_group(proc: subprocess.Popen, first=signal.SIGINT, timeout: float = 10.0) -> None:
    """Stop a child and its whole process group: ``first``, then SIGKILL after ``timeout``."""
    for sig, wait in ((first, timeout), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
        # The leader is gone; its group may still hold children (rosmaster, rosbag's record).
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.2)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        return


def wait_until(predicate, timeout: float, what: str, every: float = 0.05):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


# ---------------------------------------------------------------------------------------------
# The master

@dataclass
class RosMaster:
    uri: str
    env: dict
    home: Path

    def _call(self, method, *args):
        proxy = xmlrpc.client.ServerProxy(self.uri)
        code, msg, value = getattr(proxy, method)("/pytest", *args)
        return code, value

    def online(self) -> bool:
        try:
            return self._call("getPid")[0] == 1
        except OSError:
            return False

    def param(self, name, default=None):
        code, value = self._call("getParam", name)
        return value if code == 1 else default

    def set_param(self, name, value) -> None:
        self._call("setParam", name, value)

    def delete_param(self, name) -> None:
        self._call("deleteParam", name)

    def subscribers(self, topic) -> list:
        _, (_, subs, _) = self._call("getSystemState")
        return next((nodes for t, nodes in subs if t == topic), [])

    def publishers(self, topic) -> list:
        _, (pubs, _, _) = self._call("getSystemState")
        return next((nodes for t, nodes in pubs if t == topic), [])

    def node_pid(self, node):
        """The process id of a registered node, or None."""
        try:
            code, uri = self._call("lookupNode", node)
            if code != 1:
                return None
            code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/pytest")
            return pid if code == 1 else None
        except OSError:
            return None

    def kill_node(self, node) -> None:
        """SIGKILL a registered node's process (a watchdog left behind by a killed run)."""
        pid = self.node_pid(node)
        if pid is not None:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


@pytest.fixture(scope="module")
def ros_master(tmp_path_factory):
    """A real roscore on a free port, for the module; killed (process group) at the end."""
    if shutil.which("roscore") is None:
        pytest.skip("roscore is not installed (bash scripts/setup-ros.sh installs ROS1)")
    home = tmp_path_factory.mktemp("ros_home")
    port = free_port()
    env = dict(os.environ)
    env.pop("ROS_HOSTNAME", None)
    env.pop("GOZONE_DEBUG", None)
    env.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               ROS_HOME=str(home), ROS_LOG_DIR=str(home / "log"),
               PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p),
               PYTHONUNBUFFERED="1")
    proc = spawn(["roscore", "-p", port], env, home / "roscore.log")
    master = RosMaster(env["ROS_MASTER_URI"], env, home)
    try:
        wait_until(lambda: master.online() or proc.poll() is not None, 30, "roscore")
        if proc.poll() is not None:
            raise AssertionError("roscore exited: " + (home / "roscore.log").read_text())
        yield master
    finally:
        master.kill_node(WATCHDOG)
        stop_group(proc)


@dataclass
class RosSession:
    """One test's share of the master: the children it started, stopped at teardown."""

    master: RosMaster
    tmp: Path
    children: list = field(default_factory=list)

    @property
    def env(self) -> dict:
        return self.master.env

    def spawn(self, cmd, name: str) -> subprocess.Popen:
        proc = spawn(cmd, self.env, self.tmp / f"{name}.log")
        self.children.append(proc)
        return proc

    def log(self, name: str) -> str:
        path = self.tmp / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""


@pytest.fixture
def ros(ros_master, tmp_path):
    """A clean slate on the module's master; every child started through it is killed after."""
    for name in ("/use_sim_time", "/gozone"):
        ros_master.delete_param(name)
    session = RosSession(ros_master, tmp_path)
    try:
        yield session
    finally:
        for proc in reversed(session.children):
            stop_group(proc)
        ros_master.kill_node(WATCHDOG)  # it outlives a killed run, by design
        for name in ("/use_sim_time", "/gozone"):
            ros_master.delete_param(name)


# ---------------------------------------------------------------------------------------------
# The simulated Folaga, bags, gozone

def start_folaga_sim(session: RosSession, *options, start=(0.0, 0.0), heading=90.0,
                     speedup=SPEEDUP, name="folaga_sim") -> subprocess.Popen:
    """The test double of the Folaga's nodes, running once ``/use_sim_time`` is set and
    ``/clock`` published."""
    proc = session.spawn([sys.executable, SIM_NODE, "--bathymetry", BATHY, "--east", start[0],
                          "--north", start[1], "--heading", heading, "--speedup", speedup,
                          *options], name)
    master = session.master

    def up():
        if proc.poll() is not None:
            raise AssertionError(f"the simulated Folaga exited: {session.log(name)}")
        return master.param("/use_sim_time") is True and master.publishers("/clock")

    wait_until(up, 20, "the simulated Folaga")
    return proc


class BagRecorder:
    """``rosbag record`` (the real tool) of some topics into ``path``, in its own process
    group. Use as a context manager, or :meth:`start` / :meth:`stop`; :meth:`stop` sends
    SIGINT, so that rosbag closes the bag (``path``, no longer ``path.active``)."""

    def __init__(self, session: RosSession, path: Path, topics=SENSOR_AND_COMMAND_TOPICS):
        self.session, self.path, self.topics = session, Path(path), tuple(topics)
        self.proc = None

    def start(self) -> "BagRecorder":
        name = f"rosbag_{self.path.stem}"
        self.proc = self.session.spawn(["rosbag", "record", "--quiet", "-O", self.path,
                                        "__name:=" + name, *self.topics], name)
        master = self.session.master

        def subscribed():
            if self.proc.poll() is not None:
                raise AssertionError(f"rosbag record exited: {self.session.log(name)}")
            return all(f"/{name}" in master.subscribers(t) for t in self.topics)

        wait_until(subscribed, 20, "rosbag record to subscribe")
        return self

    def stop(self) -> Path:
        if self.proc is not None:
            stop_group(self.proc, signal.SIGINT, timeout=15)
            self.proc = None
        wait_until(self.path.exists, 10, f"{self.path} to be closed")
        return self.path

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()


def read_bag(path) -> list:
    """Every message of a ROS1 bag, through ``rosbags`` (pure Python, no ROS needed):
    ``(topic, record time s, message)`` in record order."""
    from rosbags.rosbag1 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    out = []
    with Reader(Path(path)) as reader:
        for conn, t, raw in reader.messages():
            out.append((conn.topic, t * 1e-9, store.deserialize_ros1(raw, conn.msgtype)))
    out.sort(key=lambda m: m[1])
    return out


def gozone_run(session: RosSession, mission, query, journal, *extra, timeout=150.0):
    """``gozone run MISSION QUERY --vehicle folaga --journal F --json`` in a child process
    group; returns (exit code, the JSON document or None, stderr)."""
    cmd = [sys.executable, "-m", "cli", "run", str(mission), query, "--vehicle",
           "folaga", "--journal", str(journal), "--json", *extra]
    proc = subprocess.Popen(cmd, env=session.env, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
                            start_new_session=True)
    session.children.append(proc)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_group(proc)
        out, err = proc.communicate()
        raise AssertionError(f"gozone run did not finish in {timeout:g} s: {err[-3000:]}")
    doc = json.loads(out) if out.strip() else None
    return proc.returncode, doc, err


def plan_steps(mission, query) -> int:
    from reasoning import Reasoner, load_mission

    with Reasoner(load_mission(mission)) as reasoner:
        return len(reasoner.query(query).steps)


def journal_records(path) -> list:
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def arrival_steps(fired) -> list:
    """The plan steps whose arrival transitions fired, in firing order."""
    return [f["step"] for f in fired if f["transition"].startswith("arrive")]


def data(messages, topic) -> list:
    """``(t, value)`` of a topic's Float64 / Bool messages."""
    return [(t, m.data) for tp, t, m in messages if tp == topic]


def read_bag_from(path) -> list:
    """Like :func:`read_bag`, with the publishing node: ``(topic, t, message, callerid)``."""
    from rosbags.rosbag1 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    out = []
    with Reader(Path(path)) as reader:
        for conn, t, raw in reader.messages():
            out.append((conn.topic, t * 1e-9, store.deserialize_ros1(raw, conn.msgtype),
                        conn.ext.callerid))
    out.sort(key=lambda m: m[1])
    return out


def read_trace(path) -> list:
    """The simulated Folaga's ``--trace``: what it received, at each change."""
    path = Path(path)
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:  # a line being written
            pass
    return out


def unreachable_mission(tmp_path, safety=None) -> Path:
    """Ty Colo with an isobath the vehicle never meets on the second leg (it times out)."""
    text = TY_COLO.read_text()
    assert "until: {crosses: 1.5, going: deeper}" in text
    text = text.replace("until: {crosses: 1.5, going: deeper}",
                        "until: {crosses: 40.0, going: deeper}")
    text = text.replace("bathymetry: ty_colo_bathy.xyz", f"bathymetry: {BATHY}")
    if safety:
        text += "safety: {" + ", ".join(f"{k}: {v}" for k, v in safety.items()) + "}\n"
    mission = tmp_path / "ty_colo_unreachable.yaml"
    mission.write_text(text)
    return mission


# ---------------------------------------------------------------------------------------------
# The tests

def test_mission_completes_over_ros(ros, tmp_path):
    """The whole Ty Colo mission on the simulated Folaga: done, every step's arrival in plan
    order; the sensor and command topics are recorded in a bag for replays."""
    start_folaga_sim(ros)
    journal = tmp_path / "run.journal"
    bag = BagRecorder(ros, tmp_path / "ty_colo_run.bag").start()
    t0 = time.monotonic()
    code, doc, err = gozone_run(ros, TY_COLO, QUERY, journal)
    wall = time.monotonic() - t0
    bag.stop()
    assert code == 0, err
    assert doc["status"] == "done" and doc["vehicle"] == "folaga", doc
    n = plan_steps(TY_COLO, QUERY)
    assert arrival_steps(doc["fired"]) == list(range(1, n + 1)), doc["fired"]
    assert not any(f["transition"].startswith("timeout") for f in doc["fired"])
    assert doc["fired"][-1]["to"] == "done"
    times = [f["t"] for f in doc["fired"]]
    assert times == sorted(times)
    keys = ("t", "transition", "step", "to")
    fired = [{k: r[k] for k in keys} for r in journal_records(journal) if r.get("kind") == "fire"]
    assert fired == [{k: f[k] for k in keys} for f in doc["fired"]]
    # Simulated time ran about SPEEDUP times faster than the wall clock.
    assert doc["mission_time"] > 5 * wall, (doc["mission_time"], wall)

    messages = read_bag(bag.path)
    topics = {tp for tp, _, _ in messages}
    assert set(SENSOR_AND_COMMAND_TOPICS) <= topics, topics
    turns = [v for _, v in data(messages, "/aww_turn")]
    assert turns and all(-1.0 <= v <= 1.0 for v in turns)
    assert any(v > 0.5 for v in turns) and any(v < -0.5 for v in turns)  # both ways round
    forward = data(messages, "/aww_forward")
    assert any(abs(v - 0.8) < 1e-9 for _, v in forward)  # speed 0.8 m/s, max_speed 1 m/s
    assert forward[-1][1] == 0.0                          # done: stopped
    loc = [m.data for tp, _, m in messages if tp == "/loc_heading"]
    assert loc and all(len(d) == 2 and 0.0 <= d[0] < 360.0 for d in loc)
    states = [json.loads(m.data) for tp, _, m in messages if tp == "/gozone/state"]
    assert states[-1]["finished"] and states[-1]["marking"] == {"done": 1}
    assert {s["step"] for s in states if s["step"] is not None} == set(range(1, n + 1))
    assert {"step", "marking", "last_firing", "command"} <= set(states[0])

    # The recorded bag replays (no ROS needed) to the live run's firings.
    p = subprocess.run([sys.executable, "-m", "cli", "replay", str(TY_COLO), QUERY,
                        str(bag.path), "--json"], capture_output=True, text=True, timeout=120)
    replayed = json.loads(p.stdout)
    assert replayed["observations"] == doc["observations"], (replayed["observations"],
                                                             doc["observations"])
    assert p.returncode == 0, (p.stdout, p.stderr)
    assert replayed["status"] == "done"
    assert [f["transition"] for f in replayed["fired"]] == [f["transition"] for f in fired]
    assert replayed["differences"] == []
    for ours, live in zip(replayed["fired"], fired):  # the very same observations
        assert ours["time"] == pytest.approx(live["t"], abs=1e-6), (ours, live)


def test_manual_control_pauses_and_silences_the_adapter(ros, tmp_path):
    """/manual_control true for 20 s mid-mission: the supervisor pauses, the adapter publishes
    no command until it is false again, and the mission still completes."""
    start_folaga_sim(ros, "--manual-after", 30, "--manual-for", 20)
    journal = tmp_path / "manual.journal"
    with BagRecorder(ros, tmp_path / "manual.bag", ("/manual_control", "/aww_turn",
                                                    "/aww_forward")) as bag:
        code, doc, err = gozone_run(ros, TY_COLO, QUERY, journal)
    assert code == 0, err
    assert doc["status"] == "done"
    kinds = [e["kind"] for e in doc["vehicle_events"]]
    assert "manual" in kinds and "automatic" in kinds, doc["vehicle_events"]
    on = next(e["t"] for e in doc["vehicle_events"] if e["kind"] == "manual")
    off = next(e["t"] for e in doc["vehicle_events"] if e["kind"] == "automatic")
    assert 18.5 <= off - on <= 21.5
    assert 18.5 <= doc["paused"] <= 21.5, doc["paused"]
    records = journal_records(journal)
    assert [r["kind"] for r in records if r["kind"] in ("pause", "unpause")] == \
        ["pause", "unpause"]

    messages = read_bag(bag.path)
    manual = data(messages, "/manual_control")
    assert [v for _, v in manual if v] and manual[-1][1] is False
    turns = data(messages, "/aww_turn")
    # What the adapter published before it heard "manual" may still be on its way: 2 s of
    # simulated time (100 ms of wall time, for a loaded machine) of slack at the start of the
    # window, none at its end.
    during = [(t, v) for t, v in turns if on + 2.0 < t < off]
    assert during == [], during[:5]
    assert any(t < on for t, _ in turns) and any(t > off for t, _ in turns)
    assert not [t for t, _ in data(messages, "/aww_forward") if on + 2.0 < t < off]


def test_abort_publishes_zero_thrust(ros, tmp_path):
    """An isobath the vehicle never meets: the step times out, the mission aborts, and the
    adapter stops the propeller (thrust 0, turn 0) and sets the dive pumps to rise. On the
    way, a silent echosounder raises an event (in the journal too) and, shorter than the
    mission's ``safety.sensor_timeout`` (30 s here), lets the timed leg go on."""
    mission = unreachable_mission(tmp_path, {"sensor_timeout": 30.0})
    # The echosounder also falls silent for 15 s during the first (timed) leg.
    start_folaga_sim(ros, "--sounder-off-after", 20, "--sounder-off-for", 15)
    journal = tmp_path / "abort.journal"
    with BagRecorder(ros, tmp_path / "abort.bag",
                     ("/aww_turn", "/aww_forward", "/aww_dive")) as bag:
        code, doc, err = gozone_run(ros, mission, QUERY, journal)
    assert code == 1, err
    assert doc["status"] == "aborted"
    kinds = [e["kind"] for e in doc["vehicle_events"]]
    assert kinds == ["echosounder_silent", "echosounder_back"], doc["vehicle_events"]
    silent, back = (e["t"] for e in doc["vehicle_events"])
    # 15 s of silence, less the time to notice it: the 2 s timeout, but at least 0.25 s of
    # wall time (5 s at 20x) so that a moment's CPU starvation is not taken for silence.
    assert 5.0 < back - silent < 13.5, (silent, back)
    events = [r["event"] for r in journal_records(journal) if r.get("kind") == "event"]
    assert events == ["echosounder_silent", "echosounder_back"]
    assert arrival_steps(doc["fired"]) == [1]  # the timed leg went on regardless
    last = doc["fired"][-1]
    assert last["transition"].startswith("timeout") and last["step"] == 2, doc["fired"]
    assert last["to"] == "abort"
    messages = read_bag(bag.path)
    forward = data(messages, "/aww_forward")
    # (what the watchdog may say after the run has closed is 0 too, and not the adapter's)
    mine = [(t, m.data) for tp, t, m, node in read_bag_from(bag.path)
            if tp == "/aww_forward" and node == "/gozone"]
    before = [v for t, v in mine if t < last["t"]]
    after = [v for t, v in forward if t > last["t"] + 0.5]
    assert before and all(v > 0.5 for v in before[-10:])
    assert after and all(v == 0.0 for v in after), after[:10]
    assert all(v == 0.0 for t, v in data(messages, "/aww_turn") if t > last["t"] + 0.5)
    dive = data(messages, "/aww_dive")  # only an abort commands the dive pumps: all rise
    assert dive and all(v == -1.0 for _, v in dive) and dive[0][0] >= last["t"] - 0.5, dive


def test_sigterm_stops_the_thrust_and_resume_completes(ros, tmp_path):
    """SIGTERM mid-step (as systemd or roslaunch stop a node): thrust 0 goes out, exit 143
    with the journal and the command that resumes; ``--resume`` then continues at the same
    step, on ROS time, and completes."""
    query = "reach b2"
    # 10x: the world goes on while the run is down (the test's own steps included), and the
    # resumed step's timeout counts that time. The resumed run plans, validates and proves the
    # plan in the world again before it commands (seconds of CPU, ten times as many seconds of
    # ROS time, more on a loaded machine): the mission's timeouts get room for that downtime.
    text = TY_COLO.read_text()
    assert "timeout_factor: 3.0" in text
    mission = tmp_path / "ty_colo_patient.yaml"
    mission.write_text(text.replace("timeout_factor: 3.0", "timeout_factor: 10.0")
                       .replace("bathymetry: ty_colo_bathy.xyz", f"bathymetry: {BATHY}"))
    start_folaga_sim(ros, speedup=10.0)
    journal = tmp_path / "resume.journal"
    cmd = [sys.executable, "-m", "cli", "run", str(mission), query, "--vehicle",
           "folaga", "--journal", str(journal)]
    with BagRecorder(ros, tmp_path / "interrupted.bag", ("/aww_forward",)) as bag:
        proc = ros.spawn(cmd, "interrupted")

        def armed():
            if proc.poll() is not None:
                return True
            try:
                records = journal_records(journal) if journal.exists() else []
            except ValueError:  # a line being written
                return False
            return any(r.get("kind") == "fire" and r["transition"].startswith("arm")
                       for r in records)

        wait_until(armed, 60, "the second step to arm")
        assert proc.poll() is None, ros.log("interrupted")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 143, ros.log("interrupted")
    last = ros.log("interrupted").strip().splitlines()[-1]
    assert last.startswith(f"gozone: interrupted; the journal is {journal}; to continue "), last
    assert last.endswith(f"--journal {journal} --resume"), last
    forward = data(read_bag(bag.path), "/aww_forward")
    assert any(v > 0.5 for _, v in forward) and forward[-1][1] == 0.0
    before = [(r["transition"].split("_")[0], r["step"]) for r in journal_records(journal)
              if r.get("kind") == "fire"]
    assert before == [("arrive", 1), ("arm", 2)]

    code, doc, err = gozone_run(ros, mission, query, journal, "--resume")
    assert code == 0, err
    assert doc["status"] == "done" and doc["resumed_from"] == 2
    records = journal_records(journal)
    assert [r["kind"] for r in records].count("restart") == 1
    fired = [r for r in records if r.get("kind") == "fire"]
    assert arrival_steps(fired) == list(range(1, plan_steps(TY_COLO, query) + 1)), fired


def test_no_master_is_one_error_line(ros_master, tmp_path):
    """No ROS master at ROS_MASTER_URI: exit 2 and one line saying so."""
    env = dict(ros_master.env, ROS_MASTER_URI=f"http://127.0.0.1:{free_port()}")
    p = subprocess.run([sys.executable, "-m", "cli", "run", str(TY_COLO), QUERY,
                        "--vehicle", "folaga", "--journal", str(tmp_path / "j")], env=env,
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gozone: error: no ROS master"), p.stderr


def test_waits_for_the_echosounder_as_well_as_the_compass(ros, tmp_path):
    """A Folaga whose echosounder never speaks: the run does not start; after
    ``~ready_timeout`` one error line names what is missing (the compass is fine), exit 2, and
    the watchdog it started is gone."""
    start_folaga_sim(ros, "--no-sounder")
    ros.master.set_param("/gozone/ready_timeout", 3.0)
    code, doc, err = gozone_run(ros, TY_COLO, QUERY, tmp_path / "j", timeout=60)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0] == ("gozone: error: the Folaga is not ready after 3 s: no echosounder "
                        "reading on /sensor_echosounder (are its driver nodes running?)"), err
    assert doc["status"] == "error"
    assert wait_until(lambda: ros.master.node_pid(WATCHDOG) is None, 10, "the watchdog to go")
    assert "armed" not in (tmp_path / "j.watchdog.log").read_text()  # nothing was commanded


def test_compass_silence_stops_the_folaga_and_aborts(ros, tmp_path):
    """The compass falls silent for good 20 s into the first (timed) leg. The adapter, on its
    own, stops the Folaga after its ``~sensor_timeout`` (a ROS parameter: 3 s here) -- thrust
    0 and turn 0, no steering on a frozen estimate -- and hands the supervisor no heading; the
    supervisor aborts after the mission's ``safety.sensor_timeout`` (5 s) of missing headings,
    and the abort sets the dive pumps to rise."""
    trace = tmp_path / "trace.jsonl"
    # 10x, not 20x: the adapter takes a sensor for silent only after 0.25 s of wall time too
    # (a starved process is not a silent sensor), 2.5 s of simulated time here.
    start_folaga_sim(ros, "--compass-off-after", 20, "--trace", trace, speedup=10.0)
    ros.master.set_param("/gozone/sensor_timeout", 3.0)
    journal = tmp_path / "compass.journal"
    code, doc, err = gozone_run(ros, TY_COLO, QUERY, journal)
    assert code == 1, err
    assert doc["status"] == "aborted", doc
    entries = read_trace(trace)
    first = next(e["t"] for e in entries if e["topic"] == "/aww_forward")
    off = first + 20.0 + 1.0  # ROS time = simulated time + 1 s (see rosfolaga_sim.py)
    silent = [e["t"] for e in doc["vehicle_events"] if e["kind"] == "compass_silent"]
    assert len(silent) == 1 and 2.8 < silent[0] - off < 4.5, (off, doc["vehicle_events"])
    events = [r["event"] for r in journal_records(journal) if r.get("kind") == "event"]
    assert "compass_silent" in events, events

    def at_vehicle(topic, node="/gozone"):  # (ROS time, value) as the Folaga received them
        return [(e["t"] + 1.0, e["value"]) for e in entries
                if e["topic"] == topic and e["from"] == node]

    forward, turn = at_vehicle("/aww_forward"), at_vehicle("/aww_turn")
    assert any(v > 0.5 for t, v in forward if t < off)  # it was driving
    # No steering on a stale estimate: turn 0 after ~compass_gap (1 s), the thrust still on...
    straight = next(t for t, v in turn if t > off and v == 0.0)
    assert straight - off < 2.0, (off, straight)
    # ... then the adapter's own stop: thrust and turn 0 from its timeout on, before the
    # supervisor's.
    stopped = next(t for t, v in forward if t > off and v == 0.0)
    assert straight < stopped and 2.8 < stopped - off < 4.5, (off, straight, stopped)
    assert all(v == 0.0 for t, v in turn if straight <= t)
    assert all(v == 0.0 for t, v in forward + turn if t >= stopped), (forward[-5:], turn[-5:])
    last = doc["fired"][-1]
    assert last["to"] == "abort" and last["step"] == 1, doc["fired"]
    assert 4.5 < last["t"] - off <= 5.0 + 1.0, (off, last)  # safety.sensor_timeout + 1 s
    assert stopped < last["t"]
    assert [v for _, v in at_vehicle("/aww_dive")] == [-1.0]  # traced at each change


def test_sigkill_of_the_run_the_watchdog_stops_the_thrust(ros, tmp_path):
    """SIGKILL of ``gozone run`` (its whole process group) mid-leg: its watchdog node, in a
    process of its own, zeroes /aww_forward and /aww_turn within 3 s (wall and ROS time:
    2 s of silent /gozone/state) and keeps re-publishing them; the Folaga (which holds the
    last command it got) stays stopped. A resumed run (here without a watchdog of its own)
    brings the state back: the old watchdog lets go and the mission completes."""
    trace = tmp_path / "trace.jsonl"
    start_folaga_sim(ros, "--trace", trace)
    journal = tmp_path / "killed.journal"
    cmd = [sys.executable, "-m", "cli", "run", str(TY_COLO), "reach b1",
           "--vehicle", "folaga", "--journal", str(journal)]
    with BagRecorder(ros, tmp_path / "killed.bag",
                     ("/aww_forward", "/aww_turn", "/gozone/state")) as bag:
        proc = ros.spawn(cmd, "killed")

        def driving():
            if proc.poll() is not None:
                raise AssertionError(ros.log("killed"))
            return any(e["topic"] == "/aww_forward" and e["value"] > 0.5
                       for e in read_trace(trace))

        wait_until(driving, 60, "the run to drive the Folaga")
        dog = ros.master.node_pid(WATCHDOG)
        assert dog is not None and dog != proc.pid
        time.sleep(0.5)
        killed = time.time()
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)

        def zeroed():
            return next((e for e in read_trace(trace) if e["topic"] == "/aww_forward"
                         and e["wall"] > killed and e["value"] == 0.0), None)

        stop = wait_until(zeroed, 10, "the thrust to stop")
        assert stop["from"] == WATCHDOG and stop["wall"] - killed <= 3.0, (stop, killed)
        time.sleep(1.0)  # a moment of simulated time (20 s): it stays stopped
        assert ros.master.node_pid(WATCHDOG) == dog
    last = {}
    for e in read_trace(trace):
        last[e["topic"]] = e
    assert last["/aww_forward"]["value"] == 0.0 and last["/aww_turn"]["value"] == 0.0, last
    messages = read_bag_from(bag.path)
    beat = max(t for tp, t, m, node in messages if tp == "/gozone/state")
    zeros = [(t, tp, m.data) for tp, t, m, node in messages if node == WATCHDOG]
    assert zeros and all(v == 0.0 for _, _, v in zeros)
    assert 2.0 <= zeros[0][0] - beat <= 3.0, (beat, zeros[:3])  # ROS time, too
    times = [t for t, tp, _ in zeros if tp == "/aww_forward"]
    gaps = sorted(b - a for a, b in zip(times, times[1:]))
    assert len(times) >= 5 and gaps[len(gaps) // 2] <= 1.0, times  # re-published

    code, doc, err = gozone_run(ros, TY_COLO, "reach b1", journal, "--resume",
                                "--no-watchdog")
    assert code == 0, err
    assert doc["status"] == "done" and doc["resumed_from"] >= 0
    log = (tmp_path / "killed.journal.watchdog.log").read_text()
    assert [w for w in ("armed", "tripped", "released") if w in log] == \
        ["armed", "tripped", "released"], log


# ---------------------------------------------------------------------------------------------
# Without ROS: the watchdog's decisions and the adapter's parameters

def test_watchdog_logic():
    from vehicles.folaga_watchdog import WatchdogLogic

    dog = WatchdogLogic(timeout=2.0, period=0.125)  # (times exact in binary)
    assert [dog.tick(t) for t in (0.0, 5.0, 50.0)] == [(False, None)] * 3  # not armed
    assert dog.beat(100.0) == "armed"
    assert dog.tick(102.0) == (False, None)  # exactly the timeout: still alive
    assert dog.tick(102.125) == (True, "tripped") and dog.tripped
    published = [102.125 + k / 64 for k in range(1, 128) if dog.tick(102.125 + k / 64)[0]]
    assert published == [102.125 + k / 8 for k in range(1, 16)]  # every period
    dog.manual = True  # the operator drives: silent, though still tripped
    assert not any(dog.tick(104.0 + k / 10)[0] for k in range(20)) and dog.tripped
    dog.manual = False
    assert dog.tick(106.05) == (True, None)  # at once
    assert dog.beat(106.1) == "released" and not dog.tripped
    assert dog.tick(106.2) == (False, None)
    assert dog.beat(106.3) is None
    assert dog.tick(50.0) == (False, None)  # time went back: silence counts from there
    assert dog.tick(52.5) == (True, "tripped")
    for bad in (0.0, -1.0, math.nan, True):
        with pytest.raises(ValueError):
            WatchdogLogic(timeout=bad)


def test_adapter_parameters():
    from vehicles.folaga import FolagaConfig, FolagaConfigError

    def params(**given):
        return lambda name, default: given.get(name[1:], default)

    cfg = FolagaConfig.from_params(params(), {"sensor_timeout": 8.0})
    assert (cfg.sensor_timeout, cfg.topic_dive, cfg.surface_dive) == (8.0, "/aww_dive", -1.0)
    cfg = FolagaConfig.from_params(params(sensor_timeout=3.0), {"sensor_timeout": 8.0})
    assert cfg.sensor_timeout == 3.0  # the ROS parameter wins over the mission
    assert FolagaConfig.from_params(params(topic_dive="")).topic_dive == ""
    assert FolagaConfig(sensor_timeout=0.5).check().compass_gap == 0.5
    for bad in ({"surface_dive": -1.5}, {"sensor_timeout": 0.0}, {"sensor_timeout": math.nan},
                {"topic_forward": ""}, {"compass_gap": -1.0}):
        with pytest.raises(FolagaConfigError):
            FolagaConfig(**bad).check()
    with pytest.raises(ValueError):
        FolagaConfig.from_params(params(), {"no_such_field": 1})
