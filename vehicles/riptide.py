"""The Riptide micro-UUV over MOOS: the bridge between the supervisor and the vehicle's MOOSDB.

:class:`RiptideBridge` implements the vehicle protocol (:class:`~vehicles.protocol.Vehicle`):
``observe()`` returns the latest navigation data, ``command(cmd)`` sets what the Riptide's own
MOOS controllers steer for. It speaks to the MOOSDB through a :class:`MoosTransport`: pymoos
when it imports (:class:`PymoosTransport`, as on a vehicle with MOOS installed), else the
MOOS-IvP command-line tools (:class:`ToolsTransport`: one long-running ``uXMS`` to read,
``uPokeDB`` to write).

Publications (posted to the MOOSDB)

===============  ======  =====  ===========================================================
Variable         Type    Units  Rate and meaning
===============  ======  =====  ===========================================================
DESIRED_HEADING  double  deg    nautical, [0, 360); at each new command, then re-posted by
                                the keepalive (default 2 Hz, never below 2 Hz); the last
                                heading is held when the command has none
DESIRED_SPEED    double  m/s    same rate; 0 on ``done``, on ``abort`` and while a NAV
                                variable is lost
DESIRED_DEPTH    double  m      same rate; the ``depth`` parameter (default 0 = surface);
                                0 on ``abort`` with ``surface`` and while a NAV variable
                                is lost
===============  ======  =====  ===========================================================

Subscriptions (read from the MOOSDB)

===============  ======  =====  ===========================================================
Variable         Type    Units  Rate and use
===============  ======  =====  ===========================================================
NAV_HEADING      double  deg    as the Riptide publishes it; ``Observation.heading``
NAV_DEPTH        double  m      vehicle depth below the surface, positive down
NAV_ALTITUDE     double  m      height above the bottom (altimeter / echosounder)
MOOS_MANUAL_     string         ``true``: the operator drives (``Observation.manual``, the
OVERIDE                         mission pauses, nothing is posted); pHelmIvP's spelling,
                                ``MOOS_MANUAL_OVERRIDE`` is read too
===============  ======  =====  ===========================================================

``Observation.depth`` is the *water* depth, ``NAV_DEPTH + NAV_ALTITUDE``: what the stable-cycle
missions call the echosounder's reading. A reading counts once: it is there only when a new
NAV_ALTITUDE message (new by its MOOS time) has come since the last observation, and None when
none has, when either term is stale or not finite, or when the altitude is negative (no bottom
lock); ``Observation.heading`` likewise for NAV_HEADING. ``Observation.t`` is MOOS time
(pymoos) or the host's clock in Unix seconds (the tools), which MOOS time follows.

Why it is built this way. The 2020 Go-Zone report (section 3.1.1.4) tried this bridge with one
``uPoke`` per command and ``uXMS`` polled for its output, and it failed three ways, each
answered here:

- *pokes were lost* -- each ``uPokeDB`` runs in a worker thread with a timeout; a failed one
  (launch error, non-zero exit, timeout, and optionally a value its own ``AFTER Poking`` report
  does not show) is retried at once, up to ``poke_retries`` times, unless a newer value of the
  same variable has been posted since; every failure is counted and kept as an event;
- *the motors reset after 3 s without a command* -- a keepalive thread re-posts the current
  command at ``keepalive_hz`` (>= 2 Hz: a poke lost now and then still leaves several inside
  3 s); ``uPokeDB`` takes about 0.8 s (four app ticks at 5 Hz), so several run concurrently;
- *uXMS lag accumulated* -- one ``uXMS`` runs for the whole mission in streaming mode, and a
  thread reads its output as it comes, line by line, keeping only the latest value of each
  variable: nothing queues up behind a slow reader. ``uXMS`` writes through C stdio, which a
  pipe would buffer in 4 KB blocks (seconds of delay); it writes to a pseudo-terminal instead,
  so each line arrives as it is printed.

A variable whose value stops arriving for ``stale_after`` seconds is *stale*: the observation
then leaves out what depends on it (depth for NAV_DEPTH / NAV_ALTITUDE, heading for
NAV_HEADING), and an event records it once per episode, with a second one when data returns.
For ``sensor_timeout`` seconds it is *lost*: the bridge stops the Riptide itself (speed 0,
depth 0) until data returns, whatever it is commanded. Four more rules keep the vehicle safe:
a poke still running with an older value of a variable is killed when a new value is posted
(an old heading never lands after a new one); the manual override silences the bridge; the
final stop is posted in full at :meth:`RiptideBridge.close`; every event, the transport's too,
goes to the bridge's ``on_event`` listener (``gozone run``: the journal).
Streaming ``uXMS`` reprints the last value of every variable at each report, fresh or not, so
freshness is read from its (T)ime column (``--show=time``): a row is a new message only when
its time or its value changed.

The tools' command lines and console formats are those of the MOOS-IvP sources
(``ivp/src/uXMS/main_uXMS.cpp``, ``XMS_Info.cpp``, ``XMS.cpp`` ``printReport()``;
``ivp/src/uPokeDB/main.cpp``, ``PokeDB.cpp``, ``PokeDB_Info.cpp``); pymoos is used through its
documented API (``pymoos.comms()``: ``set_on_connect_callback``, ``set_on_mail_callback``,
``run(host, port, name)``, ``register(name, interval)``, ``fetch()``, ``notify(name, value,
time)``, ``close(nice)``).
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any, Callable, Dict, Mapping, Optional, Tuple

from vehicles.protocol import Command, Observation, depth_or_none
from .moos import (DESIRED_DEPTH, DESIRED_HEADING, DESIRED_SPEED, DESIRED_VARIABLES,  # noqa: F401
                   MANUAL_VARIABLES, MIN_KEEPALIVE_HZ, MOOS_MANUAL_OVERIDE, MOOS_MANUAL_OVERRIDE,
                   MOTOR_RESET_S, NAV_ALTITUDE, NAV_DEPTH, NAV_HEADING, NAV_VARIABLES, SUBSCRIBED,
                   EventLog, Layout, MoosTransport, PymoosTransport, ToolsTransport, UxmsParseError,
                   UxmsRow, _truthy, format_moos_double, import_pymoos, parse_upokedb_after,
                   parse_uxms_header, parse_uxms_row, read_moos_server, select_transport)

__all__ = [
    "NAV_HEADING", "NAV_DEPTH", "NAV_ALTITUDE", "NAV_VARIABLES",
    "MOOS_MANUAL_OVERIDE", "MOOS_MANUAL_OVERRIDE", "MANUAL_VARIABLES", "SUBSCRIBED",
    "DESIRED_HEADING", "DESIRED_SPEED", "DESIRED_DEPTH", "DESIRED_VARIABLES",
    "MIN_KEEPALIVE_HZ", "MOTOR_RESET_S", "EventLog",
    "MoosTransport", "RiptideBridge", "ToolsTransport", "PymoosTransport",
    "select_transport", "import_pymoos", "read_moos_server",
    "Layout", "UxmsRow", "UxmsParseError", "parse_uxms_row", "parse_uxms_header",
    "parse_upokedb_after", "format_moos_double",
]


# --------------------------------------------------------------------------------------------
# The vehicle
# --------------------------------------------------------------------------------------------

class RiptideBridge:
    """The Riptide as a :class:`~vehicles.protocol.Vehicle`, over a :class:`MoosTransport`.

    The constructor starts the keepalive thread; :meth:`close` stops it, posts the final stop
    in full and closes the transport. Nothing is posted before the first :meth:`command`.

    A reading counts once: :meth:`observe` hands a water depth only when a NAV_ALTITUDE newer
    (by its MOOS time) than the last one handed has come, a heading only for a new
    NAV_HEADING; else None. NAV data with no new message for ``sensor_timeout`` seconds is a
    lost sensor: the bridge itself then posts DESIRED_SPEED 0 and DESIRED_DEPTH 0 (stop,
    surface) until data comes back, whatever the command. ``MOOS_MANUAL_OVERIDE`` (or
    ``MOOS_MANUAL_OVERRIDE``) true pauses the mission (``Observation.manual``) and the bridge
    posts nothing while it lasts.

    Parameters
    ----------
    transport : MoosTransport
    depth : float
        DESIRED_DEPTH to hold, metres (default 0: at the surface).
    keepalive_hz : float
        How often the current command is re-posted, Hz (>= 2; default 2).
    stale_after : float
        Seconds without a new value before a NAV variable counts as stale (default 2): an
        event, and its value is no longer used.
    sensor_timeout : float
        Seconds without a new value of a NAV variable before the bridge stops the Riptide on
        its own (default 5; ``gozone run`` gives the mission's ``safety.sensor_timeout``).
    clock : callable, optional
        The clock of ``Observation.t``; default the transport's ``now()``, else ``time.time``.
    stop_on_close : bool
        Post the final stop on :meth:`close` (default True): the last command's heading with
        DESIRED_SPEED 0, and DESIRED_DEPTH 0 unless the mission ended ``done``.
    on_event : callable, optional
        Gets every event (a dict) as it happens, from whichever thread: ``gozone run`` queues
        them for the journal.

    Attributes
    ----------
    events : EventLog
        The bridge's events and its transport's (``source``: ``"transport"``), numbered.

    Raises
    ------
    ValueError
        ``keepalive_hz`` below 2 Hz, or a negative ``depth``, ``stale_after`` or
        ``sensor_timeout``.
    """

    def __init__(self, transport: MoosTransport, *, depth: float = 0.0,
                 keepalive_hz: float = 2.0, stale_after: float = 2.0,
                 sensor_timeout: float = 5.0,
                 clock: Optional[Callable[[], float]] = None, stop_on_close: bool = True,
                 on_event: Optional[Callable[[dict], None]] = None):
        if not (math.isfinite(keepalive_hz) and keepalive_hz >= MIN_KEEPALIVE_HZ):
            raise ValueError(f"keepalive_hz must be >= {MIN_KEEPALIVE_HZ:g} Hz (the Riptide "
                             f"resets its motors after {MOTOR_RESET_S:g} s without a command),"
                             f" not {keepalive_hz!r}")
        if not (math.isfinite(depth) and depth >= 0):
            raise ValueError(f"depth must be >= 0 m, not {depth!r}")
        for name, v in (("stale_after", stale_after), ("sensor_timeout", sensor_timeout)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0 s, not {v!r}")
        self.transport = transport
        self.depth = float(depth)
        self.keepalive_hz = float(keepalive_hz)
        self.stale_after = float(stale_after)
        self.sensor_timeout = float(sensor_timeout)
        self.stop_on_close = bool(stop_on_close)
        self._clock = clock or getattr(transport, "now", None) or time.time
        self._lock = threading.RLock()
        self._cv = threading.Condition(self._lock)
        # name -> (value, monotonic arrival, MOOS time or None, serial)
        self._latest: Dict[str, Tuple[float, float, Optional[float], int]] = {}
        self._serial = 0
        self._used: Dict[str, int] = {}                   # name -> serial last handed out
        self._backwards: set = set()                      # names whose MOOS time went back
        self._stale: Dict[str, float] = {}                 # name -> monotonic t it went stale
        self._lost: frozenset = frozenset()                # NAV variables lost now
        self._manual = False
        self._started = time.monotonic()
        self._desired: Optional[Dict[str, float]] = None
        self._changed = False
        self._held_heading: Optional[float] = None
        self._closing = False
        self.last_command: Optional[Command] = None
        self.posts = 0
        self.post_errors = 0
        self.stale_events = 0
        self.events = EventLog(listener=on_event)
        # the transport's events, as they happen (those from before: at once)
        for attr in ("events", "poke_events"):
            log = getattr(transport, attr, None)
            if isinstance(log, EventLog):
                for e in log.since(0)[0]:
                    self._take_event(e)
                log.listener = self._take_event
        self._thread = threading.Thread(target=self._keepalive, name="riptide-keepalive",
                                        daemon=True)
        self._thread.start()

    @classmethod
    def connect(cls, *, prefer: str = "auto", host: str = "localhost", port: int = 9000,
                moos_file: Optional[str] = None, name: str = "gozone_riptide",
                uxms: str = "uXMS", upokedb: str = "uPokeDB",
                transport_options: Optional[Mapping[str, Any]] = None,
                **bridge_options: Any) -> "RiptideBridge":
        """A bridge over :func:`select_transport` (pymoos if it imports, else the tools)."""
        transport = select_transport(prefer=prefer, host=host, port=port, moos_file=moos_file,
                                     name=name, uxms=uxms, upokedb=upokedb,
                                     **dict(transport_options or {}))
        try:
            return cls(transport, **bridge_options)
        except BaseException:
            transport.close()
            raise

    # --- the vehicle protocol -----------------------------------------------------------
    def observe(self) -> Observation:
        """What is new since the last call: the water depth when a new NAV_ALTITUDE came (and
        NAV_DEPTH is fresh), the heading when a new NAV_HEADING came, else None; the manual
        override."""
        with self._lock:
            self._refresh(time.monotonic())
            altitude = self._take(NAV_ALTITUDE)
            depth = self._fresh(NAV_DEPTH) if altitude is not None else None
            heading = self._take(NAV_HEADING)
            manual = self._manual
        water = None
        if depth is not None and altitude is not None and altitude >= 0:
            water = depth_or_none(depth + altitude)
        if heading is not None:
            heading %= 360.0
        return Observation(t=self._clock(), depth=water, heading=heading, manual=manual)

    def command(self, command: Command) -> None:
        """Post ``command`` now, and keep re-posting it until the next one."""
        desired = self.desired_values(command)
        with self._cv:
            if self._closing:
                raise RuntimeError("the Riptide bridge is closed")
            self.last_command = command
            self._desired = desired
            self._changed = True
            self._cv.notify_all()

    def desired_values(self, command: Command) -> Dict[str, float]:
        """What ``command`` posts: DESIRED_HEADING (when known), DESIRED_SPEED, DESIRED_DEPTH.

        Raises
        ------
        ValueError
            A heading or speed that is not finite, or a negative speed.
        """
        speed = float(command.speed)
        if not math.isfinite(speed) or speed < 0:
            raise ValueError(f"speed must be finite and >= 0 m/s, not {command.speed!r}")
        heading = command.heading
        if heading is not None:
            heading = float(heading)
            if not math.isfinite(heading):
                raise ValueError(f"heading must be finite, not {command.heading!r}")
            heading %= 360.0
        with self._lock:
            if heading is None:  # nothing to steer for: hold what we had, or where we point
                heading = self._held_heading
                if heading is None:
                    self._refresh(time.monotonic())
                    now_heading = self._fresh(NAV_HEADING)
                    heading = None if now_heading is None else now_heading % 360.0
            self._held_heading = heading
        if command.done or command.abort:
            speed = 0.0
        depth = 0.0 if (command.abort and command.surface) else self.depth
        out: Dict[str, float] = {}
        if heading is not None:
            out[DESIRED_HEADING] = heading
        out[DESIRED_SPEED] = speed
        out[DESIRED_DEPTH] = depth
        return out

    def advance(self, seconds: float) -> None:
        """Let ``seconds`` of real time pass (the run loop's wait). It does not observe: a
        reading counts once, and the run loop's next :meth:`observe` must get it."""
        if seconds > 0:
            time.sleep(seconds)

    # --- state --------------------------------------------------------------------------
    @property
    def stale(self) -> frozenset:
        """The NAV variables stale now."""
        with self._lock:
            self._refresh(time.monotonic())
            return frozenset(self._stale)

    @property
    def lost(self) -> frozenset:
        """The NAV variables silent for ``sensor_timeout``: the Riptide is held stopped."""
        with self._lock:
            self._refresh(time.monotonic())
            return self._lost

    @property
    def manual(self) -> bool:
        """The manual override is on."""
        with self._lock:
            self._refresh(time.monotonic())
            return self._manual

    def status(self) -> dict:
        """Counters and state, for logs and displays."""
        with self._lock:
            self._refresh(time.monotonic())
            now = time.monotonic()
            ages = {v: round(now - rec[1], 3) for v, rec in self._latest.items()}
            out = {"posts": self.posts, "post_errors": self.post_errors,
                   "stale": sorted(self._stale), "stale_events": self.stale_events,
                   "lost": sorted(self._lost), "manual": self._manual,
                   "desired": dict(self._desired or {}), "ages": ages}
        status = getattr(self.transport, "status", None)
        if callable(status):
            out.update(status())
        return out

    def _fresh(self, name: str) -> Optional[float]:
        """The latest value of ``name`` unless it is stale (new or not)."""
        if name in self._stale or name not in self._latest:
            return None
        return self._latest[name][0]

    def _take(self, name: str) -> Optional[float]:
        """The latest value of ``name`` if it is new since the last take, else None."""
        value = self._fresh(name)
        if value is None:
            return None
        serial = self._latest[name][3]
        if self._used.get(name) == serial:
            return None
        self._used[name] = serial
        return value

    def _event(self, kind: str, **info: Any) -> None:
        self.events.append({"t": self._clock(), "kind": kind, **info})

    def _refresh(self, now: float) -> None:
        """Take in the transport's updates and events, then mark what went stale, what is
        lost and what came back; the lock is held."""
        for update in self.transport.poll():
            name, value, arrived = update[0], update[1], update[2]
            moos_time = update[3] if len(update) > 3 else None
            if name in MANUAL_VARIABLES:
                self._set_manual(_truthy(value))
                continue
            last = self._latest.get(name)
            if moos_time is not None and last is not None and last[2] is not None:
                if moos_time < last[2]:  # an older message (a restarted MOOSDB?): not new
                    if name not in self._backwards:
                        self._backwards.add(name)
                        self._event("moos_time_backwards", variable=name, time=moos_time,
                                    last=last[2])
                    continue
                if moos_time == last[2] and value == last[0]:
                    continue  # the same message again
            self._backwards.discard(name)
            self._serial += 1
            self._latest[name] = (value, arrived, moos_time, self._serial)
        ages = {}
        for name in NAV_VARIABLES:
            last = self._latest.get(name)
            age = ages[name] = now - (last[1] if last else self._started)
            if age > self.stale_after:
                if name not in self._stale:
                    self._stale[name] = now
                    self.stale_events += 1
                    self._event("stale", variable=name, age=round(age, 3),
                                received=last is not None)
            elif name in self._stale:
                since = self._stale.pop(name)
                self._event("fresh", variable=name, stale_for=round(now - since, 3))
        lost = frozenset(n for n, a in ages.items() if a > self.sensor_timeout)
        if lost != self._lost:
            if lost and not self._lost:
                self._event("sensor_lost", variables=sorted(lost),
                            age=round(max(ages[n] for n in lost), 3),
                            action="DESIRED_SPEED=0 DESIRED_DEPTH=0")
            elif not lost:
                self._event("sensor_back", variables=sorted(self._lost))
            self._lost = lost
            self._changed = True  # post the stop (or the command again) now
            self._cv.notify_all()

    def _take_event(self, event: dict) -> None:
        """A transport's event, into the bridge's log."""
        self.events.append({k: v for k, v in event.items() if k != "seq"}
                           | {"source": "transport"})

    def _set_manual(self, manual: bool) -> None:
        if manual == self._manual:
            return
        self._manual = manual
        cancel = getattr(self.transport, "cancel", None)
        if manual and callable(cancel):
            cancel()  # a poke still on its way would override the operator once
        self._event("manual" if manual else "automatic",
                    variable=MOOS_MANUAL_OVERIDE,
                    message="the operator has the Riptide: the mission pauses, nothing posted"
                    if manual else "manual override off: the mission goes on")
        self._changed = True
        self._cv.notify_all()

    def _effective(self) -> Dict[str, float]:
        """What to post now: the command, or the stop while a sensor is lost."""
        values = dict(self._desired or {})
        if self._lost:
            values[DESIRED_SPEED] = 0.0
            values[DESIRED_DEPTH] = 0.0
        return values

    # --- the keepalive ------------------------------------------------------------------
    def _keepalive(self) -> None:
        period = 1.0 / self.keepalive_hz
        due = 0.0
        while True:
            with self._cv:
                while True:
                    if self._closing:
                        return
                    now = time.monotonic()
                    self._refresh(now)
                    if self._desired is None or self._manual:
                        self._changed = False  # nothing to post, or the operator's turn
                        self._cv.wait(0.1)
                        continue
                    if self._changed:
                        due = now + period
                        break
                    if now >= due:
                        # a steady cadence; start over after a stall rather than catch up
                        due = due + period if now - due < period else now + period
                        break
                    self._cv.wait(min(due - now, 0.1))
                values, self._changed = self._effective(), False
            self._post(values)

    def _post(self, values: Mapping[str, float]) -> None:
        try:
            post_many = getattr(self.transport, "post_many", None)
            if callable(post_many):
                post_many(list(values.items()))
            else:
                for name, value in values.items():
                    self.transport.post(name, value)
        except Exception as e:  # noqa: BLE001 - the keepalive must go on
            self.post_errors += 1
            self.events.append({"t": self._clock(), "kind": "post_error", "error": repr(e)})
        else:
            self.posts += 1

    # --- life cycle ---------------------------------------------------------------------
    def close(self) -> None:
        """Stop the keepalive, post the final stop in full (if ``stop_on_close``, a command
        was given and the operator is not driving), let it land, then close the transport.
        Idempotent. The final stop is the last command's heading, DESIRED_SPEED 0, and
        DESIRED_DEPTH as that command had it for ``done`` and ``abort``, 0 (surface) for a
        run that ended otherwise (interrupted)."""
        with self._cv:
            if self._closing:
                return
            self._closing = True
            final = None
            if self.stop_on_close and self._desired is not None and not self._manual:
                final = dict(self._desired)
                final[DESIRED_SPEED] = 0.0
                last = self.last_command
                if self._lost or not (last is not None and (last.done or last.abort)):
                    final[DESIRED_DEPTH] = 0.0
            self._cv.notify_all()
        self._thread.join(5.0)
        if final is not None:
            drain = getattr(self.transport, "drain", None)
            if callable(drain):  # concurrent pokes: let those in flight land first
                drain()
            ok_before = getattr(self.transport, "pokes_ok", None)
            errors_before = self.post_errors
            self._post(final)
            landed = self.post_errors == errors_before
            if callable(drain):
                drain()
                if ok_before is not None:
                    landed = landed and self.transport.pokes_ok > ok_before
            self._event("final_stop", values=dict(final), landed=landed)
        self.transport.close()

    def __enter__(self) -> "RiptideBridge":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
