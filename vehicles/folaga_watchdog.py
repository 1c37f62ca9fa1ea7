"""The Folaga's watchdog: a separate rospy node that stops the Folaga when Go-Zone dies.

The Folaga's drivers hold the last ``/aww_forward`` and ``/aww_turn`` they received for ever: a
supervisor killed outright (SIGKILL, the kernel's OOM killer, a segfault, a Pi that reboots
its Python but not its drivers) would leave the propeller and the pumps running. The adapter
(:mod:`vehicles.folaga`) publishes ``/gozone/state`` at ``~state_rate`` (5 Hz) whatever happens,
and before its first command: this node takes it as a heartbeat. When it falls silent for
``~timeout`` seconds (default 2, ROS time), the watchdog publishes thrust 0 and turn 0 (and the
dive pumps' ``~surface_dive``, as an abort does) and re-publishes them at ``~rate`` (10 Hz)
until the heartbeat comes back. It never publishes while ``/manual_control`` is true (the
operator drives), and never before the first heartbeat (nothing has been commanded yet).

``gozone run --vehicle folaga`` starts it (``gozone watchdog``, in a process of its own that
outlives the run) unless ``--no-watchdog``; it can also run on its own, from a launch file.
Node name ``gozone_watchdog`` (one at a time: a new one makes the master shut the old one down).

ROS parameters (private, under ``/gozone_watchdog/``): ``~timeout`` (s), ``~rate`` (Hz), and the
topics, which default to the adapter's own parameters under ``/gozone/`` so that both agree:
``~topic_state`` (``/gozone/state``), ``~topic_forward`` (``/aww_forward``), ``~topic_turn``
(``/aww_turn``), ``~topic_dive`` (``/aww_dive``; ``""``: none), ``~topic_manual``
(``/manual_control``), ``~surface_dive`` (-1).

The decisions are in :class:`WatchdogLogic`, free of ROS:

>>> dog = WatchdogLogic(timeout=2.0, period=0.1)
>>> dog.tick(10.0)                      # no heartbeat yet: not armed, nothing published
(False, None)
>>> dog.beat(10.0)
'armed'
>>> dog.tick(11.9), dog.tick(12.1)      # silent for more than 2 s: trip, publish zeros
((False, None), (True, 'tripped'))
>>> dog.tick(12.15), dog.tick(12.25)    # ... and again every period
((False, None), (True, None))
>>> dog.beat(13.0), dog.tick(13.05)     # the heartbeat is back: released
('released', (False, None))
"""

from __future__ import annotations

import math
import threading
import time
from typing import Callable, Optional, Tuple

__all__ = ["WatchdogLogic", "WatchdogConfig", "run_watchdog", "NODE_NAME"]

NODE_NAME = "gozone_watchdog"
_LOOP_WALL = 0.02  # s of wall time between checks (50 Hz, whatever ROS time does)


class WatchdogLogic:
    """When the watchdog publishes, from heartbeat times and the manual flag (ROS time, s).

    Parameters
    ----------
    timeout : float
        Seconds without a heartbeat after which the watchdog trips.
    period : float
        Seconds between re-publications while tripped.

    Attributes
    ----------
    tripped : bool
        The heartbeat is silent: zeros are being published.
    manual : bool
        The operator drives: nothing is published.
    """

    def __init__(self, timeout: float = 2.0, period: float = 0.1):
        for name, v in (("timeout", timeout), ("period", period)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a number > 0, not {v!r}")
        self.timeout = float(timeout)
        self.period = float(period)
        self.last_beat: Optional[float] = None
        self.tripped = False
        self.manual = False
        self._last_publish: Optional[float] = None

    def beat(self, t: float) -> Optional[str]:
        """A heartbeat at ``t``; returns ``'armed'`` (the first), ``'released'`` (the first
        after a trip) or None."""
        first = self.last_beat is None
        self.last_beat = t
        if self.tripped:
            self.tripped = False
            return "released"
        return "armed" if first else None

    def tick(self, t: float) -> Tuple[bool, Optional[str]]:
        """``(publish zeros now, 'tripped' or None)`` at time ``t``."""
        if self.last_beat is None:
            return False, None
        if t < self.last_beat:  # ROS time went back (a restarted /clock): count from here
            self.last_beat = t
        if not self.tripped:
            if t - self.last_beat <= self.timeout:
                return False, None
            self.tripped = True
            self._last_publish = None
            change: Optional[str] = "tripped"
        else:
            change = None
        if self.manual:
            return False, change
        last = self._last_publish
        if last is None or t - last >= self.period or t < last:
            self._last_publish = t
            return True, change
        return False, change


class WatchdogConfig:
    """The node's parameters, read from the parameter server (see the module docstring)."""

    def __init__(self, get_param: Callable, timeout: Optional[float] = None,
                 rate: Optional[float] = None):
        def adapter(name, default):  # the adapter's setting, so that both use the same topics
            return get_param(f"/gozone/{name}", default)

        self.timeout = float(timeout if timeout is not None else get_param("~timeout", 2.0))
        self.rate = float(rate if rate is not None else get_param("~rate", 10.0))
        self.topic_state = get_param("~topic_state", adapter("topic_state", "/gozone/state"))
        self.topic_forward = get_param("~topic_forward", adapter("topic_forward", "/aww_forward"))
        self.topic_turn = get_param("~topic_turn", adapter("topic_turn", "/aww_turn"))
        self.topic_dive = get_param("~topic_dive", adapter("topic_dive", "/aww_dive"))
        self.topic_manual = get_param("~topic_manual", adapter("topic_manual", "/manual_control"))
        self.surface_dive = float(get_param("~surface_dive", adapter("surface_dive", -1.0)))
        for name in ("timeout", "rate"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"the watchdog's ~{name} must be > 0, not {v!r}")
        if not -1.0 <= self.surface_dive <= 1.0:
            raise ValueError(f"the watchdog's ~surface_dive must be in [-1, 1], not "
                             f"{self.surface_dive!r}")
        for name in ("topic_state", "topic_forward", "topic_turn", "topic_manual"):
            v = getattr(self, name)
            if not (isinstance(v, str) and v.strip()):
                raise ValueError(f"the watchdog's ~{name} must be a topic name, not {v!r}")
        if not isinstance(self.topic_dive, str):
            raise ValueError(f"the watchdog's ~topic_dive must be a topic name or '', not "
                             f"{self.topic_dive!r}")


def run_watchdog(ros, *, timeout: Optional[float] = None, rate: Optional[float] = None,
                 log: Callable[[str], None] = print,
                 stop: Optional[threading.Event] = None) -> str:
    """Run the watchdog node until ``stop`` is set or ROS shuts the node down.

    Parameters
    ----------
    ros : namespace
        :func:`vehicles.folaga.import_ros`'s (rospy and the message types).
    timeout, rate : float, optional
        Override ``~timeout`` and ``~rate``.
    log : callable
        Gets one line per change (armed, tripped, released, manual, stopped).
    stop : threading.Event, optional
        Set it to end the node (a signal handler does).

    Returns
    -------
    str
        Why it ended (``"stopped"`` or ROS's shutdown reason).

    Raises
    ------
    ValueError
        A parameter that cannot be used.
    """
    rospy = ros.rospy
    stop = stop or threading.Event()
    rospy.init_node(NODE_NAME, disable_signals=True)
    cfg = WatchdogConfig(rospy.get_param, timeout, rate)
    logic = WatchdogLogic(cfg.timeout, 1.0 / cfg.rate)
    lock = threading.Lock()
    reason = ["stopped"]

    def say(text: str) -> None:
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime())
        log(f"{stamp}Z ros_time={rospy.get_time():.3f} {text}")

    def on_state(_msg) -> None:
        with lock:
            change = logic.beat(rospy.get_time())
        if change == "armed":
            say(f"armed: heartbeat on {cfg.topic_state}")
        elif change == "released":
            say(f"released: {cfg.topic_state} is back, the supervisor commands again")

    def on_manual(msg) -> None:
        with lock:
            changed = bool(msg.data) != logic.manual
            logic.manual = bool(msg.data)
        if changed:
            say("manual control: silent while the operator drives" if msg.data
                else "manual control released")

    pub_forward = rospy.Publisher(cfg.topic_forward, ros.Float64, queue_size=10)
    pub_turn = rospy.Publisher(cfg.topic_turn, ros.Float64, queue_size=10)
    pub_dive = (rospy.Publisher(cfg.topic_dive, ros.Float64, queue_size=10)
                if cfg.topic_dive else None)
    subs = [rospy.Subscriber(cfg.topic_state, ros.String, on_state, queue_size=10),
            rospy.Subscriber(cfg.topic_manual, ros.Bool, on_manual, queue_size=5)]
    say(f"watching {cfg.topic_state}: after {cfg.timeout:g} s of silence, 0 on "
        f"{cfg.topic_forward} and {cfg.topic_turn}"
        + (f", {cfg.surface_dive:g} on {cfg.topic_dive}" if pub_dive else "")
        + f", re-published at {cfg.rate:g} Hz")
    rospy.on_shutdown(lambda: reason.__setitem__(0, "ROS shut the node down"))
    try:
        while not stop.is_set() and not rospy.is_shutdown():
            now = rospy.get_time()
            if now > 0:  # under /use_sim_time, 0 until the first /clock
                with lock:
                    publish, change = logic.tick(now)
                    silent_for = now - (logic.last_beat or now)
                if publish:
                    pub_forward.publish(ros.Float64(data=0.0))
                    pub_turn.publish(ros.Float64(data=0.0))
                    if pub_dive is not None:
                        pub_dive.publish(ros.Float64(data=cfg.surface_dive))
                if change == "tripped":
                    say(f"tripped: {cfg.topic_state} silent for {silent_for:.1f} s: "
                        f"{cfg.topic_forward} and {cfg.topic_turn} zeroed")
            stop.wait(_LOOP_WALL)
    finally:
        for s in subs:
            s.unregister()
        say(f"stopped ({reason[0]})")
    return reason[0]
