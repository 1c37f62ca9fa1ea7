"""Replay a recorded mission: what the supervisor decides on a ROS1 bag's or an MCAP log's
sensor readings.

An MCAP log that Go-Zone wrote (:mod:`gozone_runtime.mcaplog`) is replayed exactly: its
``/gozone/observation`` messages are what the supervisor saw, an operator's abort is marked on
the observation it fired at, and its firings (``/gozone/events``) are the record to compare
with. A log cut short by a crash (no footer) is replayed up to its last complete message and
the report says it was cut (:attr:`ReplayReport.cut`).

The report recorded its Ty Colo experiment as rosbags "to replay the mission". :func:`replay`
reads a ROS1 bag with the ``rosbags`` library (pure Python: no ROS needed) and runs the mission
net's supervisor on its observations:

- when the bag holds ``/gozone/observation`` (the Folaga adapter publishes there every
  observation it hands to the on-board supervisor: ``[t, depth or NaN, heading or NaN,
  manual]``), those, exactly: the replay then decides what the vehicle's supervisor decided;
- otherwise one observation per echosounder message, with the latest heading and manual-control
  state, at the message's bag time (a bag from another recorder, or the report's own).

Its firings are compared with those the bag recorded on ``/gozone/state`` (the on-board
supervisor publishes its state at every firing), when there are any.

A reading counts once, as on board: an observation carries a heading only when a new
``/sensor_heading`` message came since the previous observation. The supervisor watches the
compass as well as the echosounder when the bag holds heading messages, so a compass that falls
silent in the recording aborts the replay as it would have aborted the mission. A bag with no
readings to replay (no message on the echosounder topic, nor on the observation topic) is bad
input: :class:`BagError`, naming the topics the bag does hold.

Topics (names are parameters):

=====================  =======================  =============================================
topic                  type                     use
=====================  =======================  =============================================
/sensor_echosounder    std_msgs/Float64         metres; one observation per message
/sensor_heading        std_msgs/Float64         degrees, the latest one goes with it
/manual_control        std_msgs/Bool            true pauses the supervisor
/gozone/state          std_msgs/String (JSON)   the recorded firings, to compare with
/gozone/observation    std_msgs/Float64Multi…   what the on-board supervisor saw, when there
=====================  =======================  =============================================
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from petri.mission_net import MissionNet
from vehicles.protocol import Observation

from .supervisor import Supervisor

__all__ = ["replay", "replay_mcap", "is_mcap", "ReplayReport", "BagError", "DEFAULT_TOPICS"]

DEFAULT_TOPICS = {"echosounder": "/sensor_echosounder", "heading": "/sensor_heading",
                  "manual": "/manual_control", "state": "/gozone/state",
                  "observation": "/gozone/observation"}


class BagError(ValueError):
    """A bag that cannot be read (``str`` names the file)."""


@dataclass
class ReplayReport:
    status: str  # done | aborted | unfinished (the bag ended first)
    observations: int
    fired: list
    commands: list
    recorded: Optional[list]  # firings the bag recorded, None when it has no state topic
    differences: list = field(default_factory=list)
    start: Optional[float] = None
    end: Optional[float] = None
    cause: Optional[str] = None  # the supervisor's abort reason, when it aborted
    cut: Optional[str] = None  # an MCAP log cut short: why reading stopped

    def to_dict(self) -> dict:
        return {"status": self.status, "cause": self.cause, "cut": self.cut,
                "observations": self.observations, "start": self.start,
                "end": self.end, "fired": self.fired, "commands": self.commands,
                "recorded": self.recorded, "differences": self.differences}


def _messages(path, topics: dict):
    try:
        from rosbags.rosbag1 import Reader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:  # pragma: no cover - rosbags is a dependency
        raise BagError(f"replay needs the rosbags library: pip install rosbags ({exc})") from None
    store = get_typestore(Stores.ROS1_NOETIC)
    wanted = set(topics.values())
    try:
        with Reader(Path(path)) as reader:
            connections = [c for c in reader.connections if c.topic in wanted]
            for conn, stamp, raw in reader.messages(connections=connections):
                yield conn.topic, stamp / 1e9, store.deserialize_ros1(raw, conn.msgtype)
    except FileNotFoundError:
        raise BagError(f"{path}: no such bag") from None
    except Exception as exc:  # rosbags raises its own ReaderError on damaged bags
        if isinstance(exc, BagError):
            raise
        raise BagError(f"{path}: not a readable ROS1 bag: {exc}") from None


def _bag_topics(path) -> dict:
    """``{topic: (message type, message count)}`` of a bag; {} when it cannot be read (the
    reason is reported when the messages are read)."""
    try:
        from rosbags.rosbag1 import Reader
        with Reader(Path(path)) as reader:
            return {name: (info.msgtype, info.msgcount) for name, info in reader.topics.items()}
    except Exception:
        return {}


def _no_readings(path, topics: dict, held: dict) -> BagError:
    if held:
        listing = ", ".join(f"{name} ({kind}, {count} messages)"
                            for name, (kind, count) in sorted(held.items()))
    else:
        listing = "no topic at all"
    return BagError(f"{path}: no readings on the echosounder topic {topics['echosounder']} "
                    f"(nor on {topics['observation']}); the bag holds {listing}; name the "
                    f"echosounder's topic with --echosounder-topic")


def is_mcap(path) -> bool:
    """Whether ``path`` starts with the MCAP magic."""
    try:
        with open(path, "rb") as f:
            return f.read(8) == b"\x89MCAP0\r\n"
    except OSError:
        return False


def replay_mcap(net: MissionNet, path, *, tolerance: float = 1.0,
                telemetry=None, where=None) -> ReplayReport:
    """Run ``net``'s supervisor on the observations of a Go-Zone MCAP log (with ``where``, a
    fresh :class:`~gozone_runtime.where.PossiblePositions`, the set kept on line as the run
    kept it: its readings refused and its ``sensor_inconsistent`` come again).

    Raises
    ------
    BagError
        When the file cannot be read, or holds no ``/gozone/observation`` message.
    """
    from .mcaplog import LogError, read_log

    try:
        log = read_log(path)
    except LogError as exc:
        raise BagError(str(exc)) from None
    observations = log.topic("/gozone/observation")
    if not observations:
        held = ", ".join(f"{t} ({len(log.topic(t))} messages)" for t in log.schemas) or "none"
        raise BagError(f"{path}: no /gozone/observation message to replay (channels: {held})"
                       + (f"; the log was {log.cut}" if log.cut else ""))
    meta = log.metadata.get("gozone", {})
    try:
        sensors = tuple(json.loads(meta["sensors"]))
    except (KeyError, ValueError, TypeError):
        sensors = ("echosounder", "compass") if any(o.get("heading") is not None
                                                    for o in observations) else ("echosounder",)
    sup = Supervisor(net, sensors=sensors, where=where)
    if telemetry is not None:
        telemetry.attach(sup)
    recorded = [{"t": e.get("t"), "transition": e.get("transition"), "step": e.get("step")}
                for e in log.topic("/gozone/events") if e.get("kind") == "fire"]
    commands, last_cmd, n = [], None, 0
    for o in observations:
        if sup.finished:
            break
        t = o.get("t")
        obs = Observation(math.nan if t is None else float(t), o.get("depth"),
                          o.get("heading"), bool(o.get("manual")),
                          depth_stamp=o.get("depth_stamp"), heading_stamp=o.get("heading_stamp"))
        if o.get("abort_request"):
            sup.request_abort(o["abort_request"], "the operator's abort, as recorded")
        last_cmd = _step(sup, obs, t, telemetry, commands, last_cmd)
        n += 1
    status, fired = _outcome(sup)
    times = [o.get("t") for o in observations if o.get("t") is not None]
    report = ReplayReport(status, n, fired, commands, recorded,
                          start=times[0] if times else None, end=times[-1] if times else None,
                          cause=sup.abort_reason if sup.aborted else None, cut=log.cut)
    report.differences = _compare(fired, recorded, tolerance)
    return report


def replay(net: MissionNet, bag, *, topics: Optional[dict] = None,
           tolerance: float = 1.0, telemetry=None, where=None) -> ReplayReport:
    """Run ``net``'s supervisor on the sensor readings of ``bag``.

    Parameters
    ----------
    net : MissionNet
    bag : path
        A ROS1 bag.
    topics : dict, optional
        Topic names for ``echosounder``, ``heading``, ``manual``, ``state`` and
        ``observation`` (:data:`DEFAULT_TOPICS`).
    tolerance : float
        Seconds by which a firing may differ from the recorded one before it is reported.
    telemetry : Telemetry, optional
        Sees each replayed observation (``replay --mcap``).
    where : gozone_runtime.where.PossiblePositions, optional
        A fresh set of possible positions for the supervisor to keep on line, as the run did.

    Raises
    ------
    BagError
        When the bag cannot be read, or holds no readings to replay (the message names the
        topics it holds).
    """
    if is_mcap(bag):
        return replay_mcap(net, bag, tolerance=tolerance, telemetry=telemetry, where=where)
    topics = {**DEFAULT_TOPICS, **(topics or {})}
    held = _bag_topics(bag)
    exact = held.get(topics["observation"], (None, 0))[1] > 0
    count = held.get(topics["echosounder"], (None, 0))[1]
    if held and not exact and count == 0:
        raise _no_readings(bag, topics, held)
    compass = held.get(topics["heading"], (None, 0))[1] > 0
    recorded_at = [0.0]  # the recorder's clock is the host's: the vehicle's is held to it
    sup = Supervisor(net, sensors=("echosounder", "compass") if compass else ("echosounder",),
                     monotonic=lambda: recorded_at[0], where=where)
    if telemetry is not None:
        telemetry.attach(sup)
    heading: Optional[float] = None  # the latest heading not yet handed to the supervisor
    manual = False
    recorded: list = []
    seen_state = False
    commands: list = []
    n = 0
    start = end = None
    last_cmd = None
    for topic, t, msg in _messages(bag, topics):
        recorded_at[0] = t
        start = t if start is None else start
        end = t
        if topic == topics["heading"]:
            heading = float(msg.data)
            if math.isnan(heading):
                heading = None
        elif topic == topics["manual"]:
            manual = bool(msg.data)
        elif topic == topics["state"]:
            seen_state = True
            try:
                state = json.loads(msg.data)
            except (TypeError, ValueError):
                continue
            last = state.get("last_firing")
            if last and (not recorded or recorded[-1] != last):
                recorded.append(last)
        elif not sup.finished and (topic == topics["observation"] if exact
                                   else topic == topics["echosounder"]):
            if exact:
                t, depth, head, man = (float(v) for v in msg.data[:4])
                obs = Observation(t, None if math.isnan(depth) else depth,
                                  None if math.isnan(head) else head, man > 0.5)
            else:
                depth = float(msg.data)
                obs = Observation(t, None if math.isnan(depth) else depth, heading, manual)
                heading = None  # a reading counts once
            last_cmd = _step(sup, obs, t, telemetry, commands, last_cmd)
            n += 1
    if start is None and not held:  # unreadable: _messages said why; an empty bag here
        raise _no_readings(bag, topics, held)
    status, fired = _outcome(sup)
    report = ReplayReport(status, n, fired, commands, recorded if seen_state else None,
                          start=start, end=end,
                          cause=getattr(sup, "abort_reason", None) if sup.aborted else None)
    if seen_state:
        report.differences = _compare(fired, recorded, tolerance)
    return report


def _step(sup: Supervisor, obs: Observation, t, telemetry, commands: list, last_cmd):
    """Feed ``obs`` to ``sup`` (and ``telemetry``); note the command in ``commands`` when it
    differs from ``last_cmd``. Returns the command's (heading, speed, done, abort)."""
    cmd = sup.step(obs)
    if telemetry is not None:
        telemetry.observe(obs, cmd, sup, None)
    now = (cmd.heading, cmd.speed, cmd.done, cmd.abort)
    if now != last_cmd:
        commands.append({"time": t, "heading": cmd.heading, "speed": cmd.speed,
                         "done": cmd.done, "abort": cmd.abort})
    return now


def _outcome(sup: Supervisor) -> tuple:
    """(status, firings) of a replayed supervisor, as a :class:`ReplayReport` holds them."""
    status = "done" if sup.done else ("aborted" if sup.aborted else "unfinished")
    return status, [{"time": f["t"], "transition": f["transition"], "step": f["step"]}
                    for f in sup.fired]


def _compare(fired: list, recorded: list, tolerance: float) -> list:
    out = []
    for i in range(max(len(fired), len(recorded))):
        ours = fired[i] if i < len(fired) else None
        theirs = recorded[i] if i < len(recorded) else None
        if ours is None:
            out.append({"index": i, "kind": "missing", "recorded": theirs,
                        "message": f"the bag fired {theirs.get('transition')} at "
                                   f"{theirs.get('t')}; the replay did not"})
        elif theirs is None:
            out.append({"index": i, "kind": "extra", "replayed": ours,
                        "message": f"the replay fired {ours['transition']} at "
                                   f"{ours['time']:.2f}; the bag did not"})
        elif ours["transition"] != theirs.get("transition"):
            out.append({"index": i, "kind": "different", "replayed": ours, "recorded": theirs,
                        "message": f"firing {i + 1}: replay {ours['transition']}, "
                                   f"bag {theirs.get('transition')}"})
        elif abs(ours["time"] - float(theirs.get("t", ours["time"]))) > tolerance:
            out.append({"index": i, "kind": "late" if ours["time"] > theirs["t"] else "early",
                        "replayed": ours, "recorded": theirs,
                        "message": f"{ours['transition']} at {ours['time']:.2f} s, "
                                   f"recorded at {theirs['t']:.2f} s"})
    return out
