"""The Folaga over ROS1: a rospy adapter implementing the vehicle protocol (report 3.1.2).

On the Folaga the Raspberry Pi runs ROS; the vehicle's own nodes read the Graaltech computer's
sensors, the USB echosounder and the operator's joystick, and drive the propeller and the side
pumps. This adapter is one more rospy node beside them (no catkin workspace: a plain Python
module, run by ``gozone run ... --vehicle folaga``).

======================  ==========================  ===  ==========================  =============
topic                   type                        dir  units                       rate
======================  ==========================  ===  ==========================  =============
``/sensor_heading``     std_msgs/Float64            in   deg, nautical (90 = East)   compass 10 Hz
``/sensor_echosounder`` std_msgs/Float64            in   m, water depth, down        sounder 5 Hz
``/sensor_gps``         sensor_msgs/NavSatFix       in   deg, WGS84 (surface)        GPS 0.2 Hz
``/manual_control``     std_msgs/Bool               in   true: the operator drives   on change
``/aww_turn``           std_msgs/Float64            out  pumps in [-1, 1], + turns   control 10 Hz
                                                         to starboard (heading up)
``/aww_forward``        std_msgs/Float64            out  propeller thrust in [0, 1]  control 10 Hz
``/aww_dive``           std_msgs/Float64            out  dive pumps in [-1, 1],      on abort,
                                                         - rises (``~surface_dive``)  10 Hz
``/loc_heading``        std_msgs/Float64MultiArray  out  [deg, deg/s] from the EKF   each compass
``/gozone/state``       std_msgs/String (JSON)      out  step, marking, last         5 Hz and at
                                                         firing, command: also the   each firing
                                                         watchdog's heartbeat
``/gozone/observation`` std_msgs/Float64MultiArray  out  [t s, depth m or NaN,       each run-loop
                                                         heading deg or NaN,         observation
                                                         manual 0/1]: what the
                                                         supervisor saw (replays)
======================  ==========================  ===  ==========================  =============

Each name is a ROS parameter: ``~topic_heading``, ``~topic_echosounder``, ``~topic_gps``,
``~topic_manual``, ``~topic_turn``, ``~topic_forward``, ``~topic_dive`` (``""``: none),
``~topic_loc_heading``, ``~topic_state``, ``~topic_observation``.

Other parameters: ``~heading_offset`` (deg, added to every compass reading: the compass
calibration), ``~max_speed`` (m/s at full thrust, default 1.0) or ``~thrust_table`` (a list of
``[speed, thrust]`` pairs, interpolated), ``~echosounder_timeout`` (s, default 2: a sounder
silent longer gives no depth, the heading is held and an event is raised),
``~sensor_timeout`` (s, default the mission's ``safety.sensor_timeout``: a compass silent longer
stops the Folaga, thrust 0 and turn 0, and observations carry no heading), ``~compass_gap``
(s, default 1: a compass silent longer stops the turn, the estimate being stale),
``~surface_dive`` (the dive pump command of an abort, default -1: all rise),
``~control_rate`` (Hz, default 10), ``~state_rate`` (Hz, default 5), ``~observe_rate`` (Hz,
default 5: the run loop's), ``~kp``, ``~kd`` (the PD law's gains), ``~compass_sigma`` (deg, what
the EKF assumes), ``~ready_timeout`` (s of wall time to wait for the first compass and
echosounder readings), ``~clock_timeout`` (s of wall time ROS time may stand still under
``/use_sim_time`` before giving up).

How it flies. Each compass reading (plus ``~heading_offset``) goes through the
:class:`~vehicles.folaga_model.HeadingEKF` of eq. 3.1 (the Folaga has no gyroscope: the EKF
estimates the turn rate too) and out on ``/loc_heading``. At ``~control_rate`` the PD law of
eq. 3.2 (:class:`~vehicles.folaga_model.HeadingPD`) turns the commanded heading and the estimate
(propagated at its turn rate from the last compass reading to now) into the pump command on
``/aww_turn``, saturated to [-1, 1]; the commanded speed becomes the propeller thrust on
``/aww_forward`` through the thrust map (:func:`thrust_of`). ``done`` and ``abort`` publish
thrust 0 and turn 0; ``abort`` (which asks to surface) also drives the four dive pumps of
report section 3.2.1.2 to rise (``~surface_dive`` on ``~topic_dive``). The ballast and the
battery pack are left alone: they move only in the Folaga's calibration mode, which disables
the propulsion commands (report section 3.1.2.2). A compass silent for ``~sensor_timeout``
stops the Folaga the same way (no steering on a frozen estimate) until it reads again. While
``/manual_control`` is true the adapter publishes no command at all: the operator drives, and
:meth:`FolagaROS.observe` reports ``manual=True`` so that the supervisor pauses.

Time is ROS time (``rospy.get_time()``), so the adapter runs as well under ``/use_sim_time``
with a simulated ``/clock`` (the tests' ``tests/rosfolaga_sim.py``) as on the vehicle.

The node itself belongs to the caller: initialise it (``rospy.init_node("gozone")``) before
building the adapter, shut it down after :meth:`FolagaROS.close`. This module imports rospy
only when an adapter is built, so it imports (and its pure helpers work) without ROS.

Examples
--------
>>> thrust_of(0.8, max_speed=1.0), thrust_of(2.0, max_speed=1.0), thrust_of(0.0, 1.0)
(0.8, 1.0, 0.0)
>>> round(thrust_of(0.5, table=[(0.0, 0.0), (0.4, 0.3), (1.0, 1.0)]), 4)
0.4167
>>> east, north = local_position(48.4310 + 0.0009, -4.6233, origin=(48.4310, -4.6233))
>>> round(east, 6), round(north, 1)
(0.0, 100.1)
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass, fields
from typing import Callable, Optional, Sequence, Tuple

from vehicles.folaga_model import HeadingEKF, HeadingPD
from vehicles.protocol import Command, Observation, depth_or_none

__all__ = ["FolagaConfig", "FolagaROS", "RosClock", "FolagaError", "FolagaConfigError",
           "thrust_of", "local_position", "import_ros", "ROS_INSTALL_HINT"]

ROS_INSTALL_HINT = ("install ROS1 with `bash scripts/setup-ros.sh` (Debian 12: apt-get install "
                    "ros-core python3-rospy python3-std-msgs python3-sensor-msgs python3-rosbag)")

_STARVED_WALL = 0.25  # s of wall time: see FolagaROS._check_echosounder
_EARTH_RADIUS = 6371008.8  # m, the mean radius: ample for a lake a few hundred metres across


class FolagaError(RuntimeError):
    """The Folaga cannot be flown: no ROS, no master, no compass, ROS time stopped."""


class FolagaConfigError(ValueError):
    """A ROS parameter of the adapter that cannot be used."""


def import_ros():
    """rospy and the message types the adapter uses, as a namespace.

    Raises
    ------
    FolagaError
        rospy (or a message package) does not import; the message says how to install it.
    """
    try:
        import rospy
        from rosgraph_msgs.msg import Clock  # noqa: F401 - /use_sim_time needs it
        from sensor_msgs.msg import NavSatFix
        from std_msgs.msg import Bool, Float64, Float64MultiArray, String
    except ImportError as exc:
        raise FolagaError(f"rospy does not import ({exc}): {ROS_INSTALL_HINT}") from None

    class ros:  # a plain namespace
        pass

    ros.rospy, ros.Bool, ros.Float64, ros.Float64MultiArray, ros.String, ros.NavSatFix = (
        rospy, Bool, Float64, Float64MultiArray, String, NavSatFix)
    return ros


# ---------------------------------------------------------------------------------------------
# Pure helpers

def thrust_of(speed: float, max_speed: float = 1.0,
              table: Optional[Sequence[Tuple[float, float]]] = None) -> float:
    """The propeller thrust in [0, 1] for a commanded speed (m/s).

    Parameters
    ----------
    speed : float
        The plan's speed, m/s.
    max_speed : float
        Speed at full thrust, m/s: ``thrust = speed / max_speed``, clipped to [0, 1].
    table : sequence of (speed, thrust), optional
        A measured calibration instead: pairs with increasing speeds, interpolated linearly,
        held at the ends, then clipped to [0, 1].

    >>> thrust_of(0.25, max_speed=0.5)
    0.5
    >>> thrust_of(-1.0), thrust_of(math.nan)
    (0.0, 0.0)
    """
    if not (isinstance(speed, (int, float)) and math.isfinite(speed)) or speed <= 0:
        return 0.0
    if table:
        pts = [(float(s), float(u)) for s, u in table]
        if speed <= pts[0][0]:
            u = pts[0][1]
        elif speed >= pts[-1][0]:
            u = pts[-1][1]
        else:
            u = pts[-1][1]
            for (s0, u0), (s1, u1) in zip(pts, pts[1:]):
                if s0 <= speed <= s1:
                    u = u0 + (u1 - u0) * (speed - s0) / (s1 - s0)
                    break
    else:
        u = speed / max_speed
    return min(1.0, max(0.0, u))


def local_position(lat: float, lon: float, origin: Tuple[float, float]) -> Tuple[float, float]:
    """``(east, north)`` in metres of a fix from the mission origin ``(lat, lon)``.

    A local tangent-plane (equirectangular) projection: within a few kilometres of the origin
    its error is far below a GPS's.
    """
    lat0, lon0 = origin
    north = math.radians(lat - lat0) * _EARTH_RADIUS
    east = math.radians((lon - lon0 + 180.0) % 360.0 - 180.0) * _EARTH_RADIUS * \
        math.cos(math.radians(lat0))
    return east, north


def _check_table(table) -> Optional[Tuple[Tuple[float, float], ...]]:
    if table in (None, "", []):
        return None
    try:
        pts = tuple((float(s), float(u)) for s, u in table)
    except (TypeError, ValueError):
        raise FolagaConfigError(f"~thrust_table must be a list of [speed, thrust] pairs, not "
                                f"{table!r}") from None
    if len(pts) < 2 or any(not (math.isfinite(s) and math.isfinite(u)) for s, u in pts) or \
            any(s1 <= s0 for (s0, _), (s1, _) in zip(pts, pts[1:])):
        raise FolagaConfigError(f"~thrust_table needs at least 2 finite [speed, thrust] pairs "
                                f"with increasing speeds, not {table!r}")
    return pts


# ---------------------------------------------------------------------------------------------
# Configuration

@dataclass
class FolagaConfig:
    """The adapter's ROS parameters, with their defaults (each is read as ``~NAME``).

    >>> params = {"~heading_offset": 3.5, "~thrust_table": [[0, 0], [0.5, 0.4], [1.0, 1.0]]}
    >>> cfg = FolagaConfig.from_params(lambda name, default: params.get(name, default))
    >>> cfg.heading_offset, cfg.topic_heading, cfg.thrust(0.5), cfg.thrust(0.0)
    (3.5, '/sensor_heading', 0.4, 0.0)
    >>> FolagaConfig(max_speed=-1).check()
    Traceback (most recent call last):
    ...
    vehicles.folaga.FolagaConfigError: ~max_speed must be > 0, not -1.0
    """

    topic_heading: str = "/sensor_heading"
    topic_echosounder: str = "/sensor_echosounder"
    topic_gps: str = "/sensor_gps"
    topic_manual: str = "/manual_control"
    topic_turn: str = "/aww_turn"
    topic_forward: str = "/aww_forward"
    topic_loc_heading: str = "/loc_heading"
    topic_state: str = "/gozone/state"
    topic_observation: str = "/gozone/observation"
    topic_dive: str = "/aww_dive"     # the dive pumps; "" publishes nothing there
    heading_offset: float = 0.0       # deg, added to each compass reading
    max_speed: float = 1.0            # m/s at full thrust
    thrust_table: Optional[tuple] = None  # ((speed, thrust), ...) instead of max_speed
    echosounder_timeout: float = 2.0  # s
    sensor_timeout: float = 5.0       # s without a compass reading: stop (the mission's)
    compass_gap: float = 1.0          # s without a compass reading: stop turning
    surface_dive: float = -1.0        # dive pump command on abort (-1: all pumps rise)
    control_rate: float = 10.0        # Hz, PD law and commands
    state_rate: float = 5.0           # Hz, /gozone/state (the watchdog's heartbeat)
    observe_rate: float = 5.0         # Hz, the run loop (the echosounder's rate)
    kp: float = 0.08                  # HeadingPD
    kd: float = 0.25
    compass_sigma: float = 2.0        # deg, HeadingEKF
    ready_timeout: float = 30.0       # s wall: first compass and echosounder readings
    clock_timeout: float = 10.0       # s wall: ROS time standing still under /use_sim_time

    def check(self) -> "FolagaConfig":
        """Validate every field; returns self.

        Raises
        ------
        FolagaConfigError
        """
        for f in fields(self):
            if f.name.startswith("topic_"):
                v = getattr(self, f.name)
                if f.name == "topic_dive" and v == "":
                    continue  # no dive pump topic: abort only stops
                if not (isinstance(v, str) and v.strip()):
                    raise FolagaConfigError(f"~{f.name} must be a topic name, not {v!r}")
        positive = ("max_speed", "echosounder_timeout", "sensor_timeout", "compass_gap",
                    "control_rate", "state_rate", "observe_rate", "compass_sigma",
                    "ready_timeout", "clock_timeout")
        for name in positive + ("heading_offset", "kp", "kd", "surface_dive"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FolagaConfigError(f"~{name} must be a finite number, not {v!r}")
            setattr(self, name, float(v))
        for name in positive:
            if getattr(self, name) <= 0:
                raise FolagaConfigError(f"~{name} must be > 0, not {getattr(self, name)!r}")
        for name in ("kp", "kd"):
            if getattr(self, name) < 0:
                raise FolagaConfigError(f"~{name} must be >= 0, not {getattr(self, name)!r}")
        if not -1.0 <= self.surface_dive <= 1.0:
            raise FolagaConfigError(f"~surface_dive must be in [-1, 1], not "
                                    f"{self.surface_dive!r}")
        if self.compass_gap > self.sensor_timeout:
            self.compass_gap = self.sensor_timeout
        self.thrust_table = _check_table(self.thrust_table)
        return self

    @classmethod
    def from_params(cls, get_param: Callable, defaults: Optional[dict] = None
                    ) -> "FolagaConfig":
        """Read every field as the private parameter ``~NAME`` (``rospy.get_param``);
        ``defaults`` replaces some of the built-in defaults (the mission's
        ``safety.sensor_timeout``, say), a ROS parameter still wins over them."""
        defaults = dict(defaults or {})
        unknown = set(defaults) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"not FolagaConfig fields: {sorted(unknown)}")
        values = {}
        for f in fields(cls):
            values[f.name] = get_param(f"~{f.name}", defaults.get(f.name, f.default))
        return cls(**values).check()

    def thrust(self, speed: float) -> float:
        """The thrust map: :func:`thrust_of` with this configuration."""
        return thrust_of(speed, self.max_speed, self.thrust_table)


# ---------------------------------------------------------------------------------------------
# ROS time

class RosClock:
    """Waiting on ROS time: the run loop's pace on a ROS vehicle.

    Under ``/use_sim_time`` it polls the simulated clock (and raises :class:`FolagaError` when
    it stands still for ``clock_timeout`` wall seconds: the simulator is gone); otherwise it is
    ``rospy.sleep``.
    """

    def __init__(self, rospy, clock_timeout: float = 10.0):
        self._rospy = rospy
        self.clock_timeout = float(clock_timeout)
        self.sim_time = bool(rospy.get_param("/use_sim_time", False))

    def now(self) -> float:
        """ROS time, s."""
        return self._rospy.get_time()

    def wait(self, period: float) -> None:
        """Let ``period`` seconds of ROS time pass."""
        rospy = self._rospy
        if not self.sim_time:
            rospy.sleep(period)
            return
        target = rospy.get_time() + period
        last, since = rospy.get_time(), time.monotonic()
        poll = min(0.002, period / 10.0) if period > 0 else 0.002
        while not rospy.is_shutdown():
            now = rospy.get_time()
            if now >= target:
                return
            if now != last:
                last, since = now, time.monotonic()
            elif time.monotonic() - since > self.clock_timeout:
                raise FolagaError(f"ROS time has stood still at {now:.3f} s for "
                                  f"{self.clock_timeout:g} s under /use_sim_time: is /clock "
                                  "still published?")
            time.sleep(poll)
        raise FolagaError("the ROS node was shut down")


# ---------------------------------------------------------------------------------------------
# The adapter

class FolagaROS:
    """The Folaga as a :class:`~vehicles.protocol.Vehicle`, over rospy.

    Parameters
    ----------
    config : FolagaConfig, optional
        Default: read from the node's private ROS parameters (:meth:`FolagaConfig.from_params`).
    origin : (lat, lon), optional
        The mission origin: with it, GPS fixes become ``east``/``north`` in observations.
    pd : HeadingPD, optional
        Default ``HeadingPD(config.kp, config.kd)``.
    ekf : HeadingEKF, optional
        Default ``HeadingEKF(compass_sigma=config.compass_sigma)``.

    The node must be initialised (``rospy.init_node``) first. Life cycle: build,
    :meth:`set_state_source`, :meth:`wait_ready`, then the run loop calls :meth:`observe`,
    :meth:`command` and :meth:`wait`; :meth:`close` at the end (it stops the thrust).

    Attributes
    ----------
    events : list of dict
        ``t``, ``kind``, ``message`` of what the operator should know (``echosounder_silent``,
        ``echosounder_back``, ``compass_silent``, ``compass_back``, ``manual``,
        ``automatic``).
    """

    def __init__(self, config: Optional[FolagaConfig] = None, *,
                 origin: Optional[Tuple[float, float]] = None, pd: Optional[HeadingPD] = None,
                 ekf: Optional[HeadingEKF] = None, sensor_timeout: Optional[float] = None,
                 settings: Optional[dict] = None):
        ros = self._ros = import_ros()
        rospy = self._rospy = ros.rospy
        # Defaults from the mission and a parameter file (gozone identify's ``max_speed``,
        # ``kp``, ``kd``); a ROS parameter set on the node still wins over them.
        defaults = dict(settings or {})
        if sensor_timeout is not None:
            defaults["sensor_timeout"] = sensor_timeout
        self.config = cfg = (config.check() if config is not None
                             else FolagaConfig.from_params(rospy.get_param, defaults))
        self.origin = None if origin is None else (float(origin[0]), float(origin[1]))
        self.pd = pd if pd is not None else HeadingPD(cfg.kp, cfg.kd)
        self.ekf = ekf if ekf is not None else HeadingEKF(compass_sigma=cfg.compass_sigma)
        self.clock = RosClock(rospy, cfg.clock_timeout)
        self.events: list = []

        self._lock = threading.Lock()
        self._heading_t: Optional[float] = None   # ROS time of the last compass reading
        self._heading_wall = time.monotonic()     # and wall time (see _check_compass)
        self._heading_new = False                 # a compass reading since the last observe()
        self._compass_lost = False                # silent for sensor_timeout: stopped
        self._depth: Optional[float] = None       # the last echosounder reading
        self._depth_t: Optional[float] = None     # its ROS time
        self._depth_wall = time.monotonic()       # and wall time (see _check_echosounder)
        self._depth_new = False                   # a reading since the last observe()
        self._silent = False                      # the echosounder timeout is running
        self._fix: Optional[Tuple[float, float]] = None
        self._manual = False
        self._command: Optional[Command] = None
        self._turn = 0.0
        self._thrust = 0.0
        self._stopped = False
        self._surfacing = False                   # aborted with surface: dive pumps rise
        self._closed = False
        self._started_t: Optional[float] = None
        self._state_source: Optional[Callable[[], dict]] = None
        self._state_json: Optional[str] = None
        self._last_firing = None

        self.pub_turn = rospy.Publisher(cfg.topic_turn, ros.Float64, queue_size=10)
        self.pub_forward = rospy.Publisher(cfg.topic_forward, ros.Float64, queue_size=10)
        self.pub_loc = rospy.Publisher(cfg.topic_loc_heading, ros.Float64MultiArray,
                                       queue_size=10)
        self.pub_dive = (rospy.Publisher(cfg.topic_dive, ros.Float64, queue_size=10)
                         if cfg.topic_dive else None)
        self.pub_state = rospy.Publisher(cfg.topic_state, ros.String, queue_size=10, latch=True)
        # every observation handed to the supervisor, so that a bag replays it exactly
        self.pub_observation = rospy.Publisher(cfg.topic_observation, ros.Float64MultiArray,
                                               queue_size=1000)
        self._subs = [
            rospy.Subscriber(cfg.topic_heading, ros.Float64, self._on_heading, queue_size=20),
            rospy.Subscriber(cfg.topic_echosounder, ros.Float64, self._on_echosounder,
                             queue_size=20),
            rospy.Subscriber(cfg.topic_gps, ros.NavSatFix, self._on_gps, queue_size=5),
            rospy.Subscriber(cfg.topic_manual, ros.Bool, self._on_manual, queue_size=5),
        ]
        self._timers = [
            rospy.Timer(rospy.Duration(1.0 / cfg.control_rate), self._on_control, reset=True),
            rospy.Timer(rospy.Duration(1.0 / cfg.state_rate), self._on_state_timer, reset=True),
        ]

    def __repr__(self) -> str:
        with self._lock:
            h = f"{self.ekf.heading:.1f} deg" if self.ekf.started else "no heading yet"
            return (f"FolagaROS({h}, depth={self._depth}, manual={self._manual}, "
                    f"turn={self._turn:+.2f}, thrust={self._thrust:.2f})")

    # -- subscriptions (rospy's threads) --------------------------------------------------

    def _on_heading(self, msg) -> None:
        now = self._rospy.get_time()
        reading = (float(msg.data) + self.config.heading_offset) % 360.0
        if not math.isfinite(reading):
            return
        with self._lock:
            gap = None if self._heading_t is None else now - self._heading_t
            if gap is not None and gap > self.config.sensor_timeout:
                self.ekf.reset()  # a rate from before a long silence means nothing now
                gap = None
            heading, rate = self.ekf.update(reading, 0.0 if gap is None else max(0.0, gap))
            self._heading_t = now
            self._heading_wall = time.monotonic()
            self._heading_new = True
            back, self._compass_lost = self._compass_lost, False
        self.pub_loc.publish(self._ros.Float64MultiArray(data=[heading, rate]))
        if back:
            self._event(now, "compass_back", "the compass reads again: steering resumes")

    def _on_echosounder(self, msg) -> None:
        now = self._rospy.get_time()
        with self._lock:
            self._depth = depth_or_none(msg.data)
            self._depth_t = now
            self._depth_wall = time.monotonic()
            self._depth_new = True
            back = self._silent
            self._silent = False
        if back:
            self._event(now, "echosounder_back", "the echosounder reads again")

    def _on_gps(self, msg) -> None:
        if msg.status.status < 0 or not (math.isfinite(msg.latitude)
                                         and math.isfinite(msg.longitude)):
            return
        with self._lock:
            self._fix = (float(msg.latitude), float(msg.longitude))

    def _on_manual(self, msg) -> None:
        manual = bool(msg.data)
        now = self._rospy.get_time()
        with self._lock:
            changed = manual != self._manual
            self._manual = manual
        if changed:
            self._event(now, "manual" if manual else "automatic",
                        "the operator has taken manual control: the mission pauses" if manual
                        else "manual control released: the mission goes on")

    # -- timers ---------------------------------------------------------------------------

    def _on_control(self, _event=None) -> None:
        """The PD law at the control rate: publish turn and thrust (nothing in manual)."""
        now = self._rospy.get_time()
        self._check_echosounder(now)
        self._check_compass(now)
        with self._lock:
            if self._manual or self._closed or self._command is None:
                return
            turn, thrust = self._law(now)
        self._publish(turn, thrust)

    def _on_state_timer(self, _event=None) -> None:
        with self._lock:
            text = self._state_json
        if text is not None and not self._closed:
            self.pub_state.publish(self._ros.String(data=text))

    # -- the protocol ---------------------------------------------------------------------

    def observe(self) -> Observation:
        """ROS time; the echosounder's reading when one came since the last call and it is
        fresh (else None); the EKF heading when a compass reading came since the last call
        (else None: a reading counts once, so a silent compass shows as missing headings);
        the manual flag; east/north from the latest GPS fix when the origin is known."""
        now = self._rospy.get_time()
        self._check_echosounder(now)
        self._check_compass(now)
        with self._lock:
            depth = None
            if self._depth_new and not self._silent:
                depth = self._depth
            self._depth_new = False
            heading = None
            if self._heading_new and not self._compass_lost and self.ekf.started:
                heading = self.ekf.heading
            self._heading_new = False
            manual = self._manual
            fix = self._fix
        east = north = None
        if fix is not None and self.origin is not None:
            east, north = local_position(fix[0], fix[1], self.origin)
        nan = float("nan")
        self.pub_observation.publish(self._ros.Float64MultiArray(data=[
            now, nan if depth is None else depth, nan if heading is None else heading,
            1.0 if manual else 0.0]))
        return Observation(t=now, depth=depth, heading=heading, manual=manual, east=east,
                           north=north)

    def command(self, command: Command) -> None:
        """Steer for ``command`` until the next one; ``done``/``abort`` stop (thrust 0, turn 0),
        published at once, and ``abort`` with ``surface`` also sets the dive pumps to
        ``~surface_dive`` on ``~topic_dive``. Nothing is published while manual is on. The
        state source, if any, is read here (in the caller's thread) and published when a
        firing happened, and before the first command (the watchdog's first heartbeat comes
        before any thrust)."""
        now = self._rospy.get_time()
        with self._lock:
            first = self._command is None
        if first:
            self._capture_state(force=True)
        with self._lock:
            self._command = command
            self._stopped = bool(command.done or command.abort)
            self._surfacing = bool(command.abort and command.surface)
            turn, thrust = self._law(now)
            publish = self._stopped and not self._manual and not self._closed
        if publish:
            self._publish(turn, thrust)
        self._capture_state()

    def wait(self, period: float) -> None:
        """Let ``period`` seconds of ROS time pass (the run loop's ``advance``)."""
        self.clock.wait(period)

    # -- life cycle -----------------------------------------------------------------------

    def set_state_source(self, source: Optional[Callable[[], dict]]) -> None:
        """Where /gozone/state comes from: a callable returning a JSON-able dict (the
        supervisor's ``state()``); called from :meth:`command`, in the run loop's thread."""
        self._state_source = source

    def wait_ready(self, timeout: Optional[float] = None) -> None:
        """Wait (wall clock) until ROS time runs and both the compass and the echosounder
        have been read.

        Raises
        ------
        FolagaError
            Not all of them within ``timeout`` (default ``~ready_timeout``) seconds; the
            message names what is missing.
        """
        rospy = self._rospy
        timeout = self.config.ready_timeout if timeout is None else timeout
        end = time.monotonic() + timeout
        while time.monotonic() < end and not rospy.is_shutdown():
            with self._lock:
                ready = (self.ekf.started and self._depth_t is not None
                         and rospy.get_time() > 0)
            if ready:
                self._await_recorders(min(3.0, max(0.0, end - time.monotonic())))
                self._started_t = rospy.get_time()
                self._depth_wall = self._heading_wall = time.monotonic()
                return
            time.sleep(0.01)
        with self._lock:
            missing = [] if rospy.get_time() > 0 else ["no ROS time (/clock)"]
            if not self.ekf.started:
                missing.append(f"no compass reading on {self.config.topic_heading}")
            if self._depth_t is None:
                missing.append(f"no echosounder reading on {self.config.topic_echosounder}")
        raise FolagaError(f"the Folaga is not ready after {timeout:g} s: {', '.join(missing)} "
                          "(are its driver nodes running?)")

    def _await_recorders(self, timeout: float) -> None:
        """Give whoever already subscribes to /gozone/observation (a ``rosbag record``) time
        to connect, so that a recording holds every observation from the first one."""
        try:
            import rosgraph
            master = rosgraph.Master(self._rospy.get_name())
            _, subscribers, _ = master.getSystemState()
        except Exception:  # no master API: nothing to wait for
            return
        topic = self._rospy.resolve_name(self.config.topic_observation)
        wanted = sum(len(nodes) for name, nodes in subscribers if name == topic)
        end = time.monotonic() + timeout
        while self.pub_observation.get_num_connections() < wanted and time.monotonic() < end:
            time.sleep(0.01)

    def close(self) -> None:
        """Stop: thrust 0 and turn 0 (unless the operator drives), timers and topics off."""
        with self._lock:
            if self._closed:
                return
            self._stopped = True  # from now on the control timer, too, publishes zeros
            manual = self._manual
        if not manual:
            self._publish(0.0, 0.0)
            time.sleep(0.2)  # let the last command leave before the publishers go
        with self._lock:
            self._closed = True
        for t in self._timers:
            t.shutdown()
        for s in self._subs:
            s.unregister()
        for p in (self.pub_turn, self.pub_forward, self.pub_dive, self.pub_loc,
                  self.pub_state, self.pub_observation):
            if p is not None:
                p.unregister()

    # -- internals ------------------------------------------------------------------------

    @property
    def manual(self) -> bool:
        return self._manual

    @property
    def turn(self) -> float:
        """The last turn command published, [-1, 1]."""
        return self._turn

    @property
    def thrust(self) -> float:
        """The last thrust published, [0, 1]."""
        return self._thrust

    @property
    def compass_lost(self) -> bool:
        """The compass has been silent for ``~sensor_timeout``: thrust and turn are 0."""
        return self._compass_lost

    def _law(self, now: float) -> Tuple[float, float]:
        """(turn, thrust) for the current command at ROS time ``now``; the lock is held.

        The estimate is the EKF's propagated from the last compass reading to ``now``; a
        compass silent for ``~compass_gap`` stops the turn (no steering on a frozen
        estimate), for ``~sensor_timeout`` the thrust too.
        """
        cmd = self._command
        if cmd is None or self._stopped or self._compass_lost:
            return 0.0, 0.0
        thrust = self.config.thrust(cmd.speed)
        if cmd.heading is None or not self.ekf.started or self._heading_t is None:
            return 0.0, thrust
        age = max(0.0, now - self._heading_t)
        if age > self.config.compass_gap:
            return 0.0, thrust
        estimate = (self.ekf.heading + self.ekf.rate * age) % 360.0
        return self.pd(float(cmd.heading) % 360.0, estimate, self.ekf.rate), thrust

    def _publish(self, turn: float, thrust: float) -> None:
        self._turn, self._thrust = turn, thrust
        self.pub_turn.publish(self._ros.Float64(data=turn))
        self.pub_forward.publish(self._ros.Float64(data=thrust))
        if self._surfacing and self.pub_dive is not None:
            self.pub_dive.publish(self._ros.Float64(data=self.config.surface_dive))

    def _check_compass(self, now: float) -> None:
        """Stop (thrust 0, turn 0) and raise the event once when the compass has said
        nothing for ``~sensor_timeout``."""
        with self._lock:
            since = self._heading_t if self._heading_t is not None else self._started_t
            if since is None or self._compass_lost or \
                    now - since <= self.config.sensor_timeout:
                return
            if self.clock.sim_time and time.monotonic() - self._heading_wall < _STARVED_WALL:
                return  # as for the echosounder: a starved process, not a silent compass
            self._compass_lost = True
            stop = not (self._manual or self._closed or self._command is None)
        if stop:
            self._publish(0.0, 0.0)
        self._event(now, "compass_silent",
                    f"no reading on {self.config.topic_heading} for more than "
                    f"{self.config.sensor_timeout:g} s: thrust and turn stopped, no heading "
                    "reported")

    def _check_echosounder(self, now: float) -> None:
        """Raise the silence event once when the sounder has said nothing for the timeout."""
        with self._lock:
            since = self._depth_t if self._depth_t is not None else self._started_t
            if since is None or self._silent or now - since <= self.config.echosounder_timeout:
                return
            # Under a fast simulated clock, a process starved of CPU for a moment sees the
            # clock run ahead of the sounder's queued readings: silence needs wall time too.
            if self.clock.sim_time and time.monotonic() - self._depth_wall < _STARVED_WALL:
                return
            self._silent = True
        self._event(now, "echosounder_silent",
                    f"no reading on {self.config.topic_echosounder} for more than "
                    f"{self.config.echosounder_timeout:g} s: holding the heading")

    def _event(self, t: float, kind: str, message: str) -> None:
        with self._lock:
            self.events.append({"t": t, "kind": kind, "message": message})
        if kind in ("echosounder_silent", "compass_silent"):
            self._rospy.logwarn(f"gozone: {message}")

    def _capture_state(self, force: bool = False) -> None:
        source = self._state_source
        state = dict(source()) if source is not None else {}
        with self._lock:
            state.update({
                "t": self._rospy.get_time(), "manual": self._manual,
                "vehicle": {"heading": self.ekf.heading if self.ekf.started else None,
                            "rate": self.ekf.rate if self.ekf.started else None,
                            "depth": self._depth, "turn": self._turn, "thrust": self._thrust},
                "events": len(self.events)})
        text = json.dumps(_nan_to_none(state), default=str, allow_nan=False)
        firing = state.get("last_firing")
        with self._lock:
            self._state_json = text
            fired = firing is not None and firing != self._last_firing
            self._last_firing = firing
        if (fired or force) and not self._closed:
            self.pub_state.publish(self._ros.String(data=text))


def _nan_to_none(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_nan_to_none(v) for v in obj]
    return obj
