"""The supervisor: fires the mission net on observations and says what to command.

::

    sup = Supervisor(net, journal="run.jsonl", sensors=("echosounder", "compass"))
    cmd = sup.step(Observation(t=12.3, depth=1.42, heading=88.0))   # Command(90.0, 0.8, ...)

The supervisor is an interpreter of the net's time Petri net semantics (the semantics
:mod:`petri.stateclass` proves): a marking, and for each enabled transition the mission time at
which it became enabled. A transition keeps its clock across a firing that leaves it enabled
(that is what lets a step's timeout count from the step's start, through its arming); it is
*newly enabled*, and its clock restarts, when it is the one that fired or when the firing took a
token it needs. A transition fires only inside its static interval ``[earliest, latest]``
counted from its enabling:

- time-driven guards (elapsed, measured duration, timeout, mission time, no guard) fire at their
  due time, clamped into the interval;
- sensor guards (near side, isobath, sensor lost, shallow) fire when they hold, never before the
  interval's start; the supervisor runs them only with an unbounded end (it cannot force the sea
  to show an isobath), and :func:`check_runnable` refuses a net that says otherwise.

At each observation the supervisor fires, one after the other, every transition that is due by
then (the earliest due first; at the same instant arrivals and armings before timeouts, timeouts
before faults), and returns the command of the last firing. ``done`` and ``abort`` end it; the
command then stays ``done`` (stop) or ``abort`` (stop, surface) and :attr:`abort_reason` says why
(``timeout``, ``echosounder_lost``, ``compass_lost``, ``shallow``, ``max_duration``,
``clock_stopped``, ``clock_invalid``, ``sensor_inconsistent``): the part that failed; ``operator`` when
:meth:`Supervisor.request_abort` asked for it (the station's Abort button, a Foxglove client).

Clocks. Mission time starts at the first observation and advances by the difference between
successive observation times ``t``, less the time under manual control
(``Observation(manual=True)`` pauses: nothing fires, clocks stop). ``t`` is checked:

- a NaN or infinite ``t`` is refused (event ``clock_invalid``): its readings are discarded and
  no arrival or arming fires on it; mission time advances by one observation period, so a
  broken clock does not stop the timeouts nor the endurance abort;
- time running backwards (event ``clock_backwards``) or jumping forward by more than
  ``max_gap`` (default ``safety.sensor_timeout``; event ``clock_jump``) advances mission time by
  one observation period (the median of the last sane increments), not by the jump: a clock
  stepped back or forward never fires nor postpones a step by itself;
- the vehicle's clock is held against the host's monotonic clock (``monotonic``; a simulation
  passes its true time): when over the last ``sensor_timeout`` s of host time it advanced by
  less than ``min_clock_rate`` of it (stopped, crawling, or jumped so far that its increments
  vanish), the supervisor aborts ``clock_stopped``; no valid ``t`` for ``sensor_timeout`` s is
  ``clock_invalid``. The readings are lost with the clock, so no sensor is blamed.
  :meth:`Supervisor.halt` fires the net's way into ``abort`` with that reason (every interval
  is counted on the clock: the net cannot say when it failed).

Faults. With the echosounder (always) and the compass (when ``"compass"`` is in ``sensors``), no
fresh reading for ``safety.sensor_timeout`` s of mission time fires the step's lost-sensor fault.
A reading is fresh when it is a new sample: a new message of the transport, or a new stamp
(``Observation.depth_stamp``/``heading_stamp``: the sample's own time or sequence number);
never by value, so a steady compass or a noise-free sounder over a flat bottom is healthy. A
missing reading (None, NaN, negative) and the same sample handed again are not fresh. Only
fresh echosounder readings that are plausible (:class:`~gozone_runtime.detector.SpikeFilter`:
on the bottom's track, given how fast the bottom can change under the vehicle; a reading of
0 m is no measurement) reach the isobath detectors and the shallow-water count: a spike
confirms nothing. The readings held back at the start, before the first track, count once
readings agreeing with them start it, in their order, at that observation; one taken before the
last firing counts for the shallow water only. A sensor that is stuck or lies is for the
bathymetry to catch: the capped timeouts, and, given the mission's bathymetry (``where``, a
:class:`~gozone_runtime.where.PossiblePositions`), the set of possible positions kept on line:
a reading no possible position explains reaches no isobath detector (the shallow-water count
still sees it), and ``confirm`` of them in a row abort ``sensor_inconsistent``. The set is
lost (plausibility stops, event ``where_lost``) under manual control. Water shallower than ``safety.min_depth``, confirmed by ``detection.confirm`` readings,
fires the shallow fault; mission time beyond ``safety.max_duration`` the endurance fault. The
faults are transitions of the net, from every step place.

Journal. Every firing is written (flushed and fsynced) before :meth:`step` returns, with its
mission time, so :meth:`Supervisor.resume` rebuilds the marking and every clock by firing the
journal's transitions again at their times; the measured durations and the detectors' states
come back too, and ``meta`` (the first record's JSON-able dict) is :attr:`Supervisor.meta`.
A ``checkpoint`` callable's result (a simulated vehicle's state) is kept with each firing and
comes back as :attr:`Supervisor.vehicle_checkpoint`.
"""

from __future__ import annotations

import hashlib
import json
import math
import time as _time
from collections import deque
from typing import Callable, Optional

from petri.guards import (FAULTS, AfterElapsed, AfterMeasured, Finish, IsobathCrossing,
                          MissionTime, NearSide, SafeAbort, SensorLost, Shallow, Steer, Timeout)
from petri.mission_net import AUX_ROLES, MissionNet
from vehicles.protocol import Command, Observation, depth_or_none

from .detector import IsobathDetector, SensorWatch, ShallowWatch, SpikeFilter
from .journal import Journal, JournalError, read_journal

__all__ = ["Supervisor", "net_digest", "check_runnable", "UnrunnableNet", "SENSORS"]

SENSORS = ("echosounder", "compass")
_DONE = Command(None, 0.0, done=True)
_ABORT = Command(None, 0.0, abort=True, surface=True)
_EPS = 1e-9
_TIME_GUARDS = (AfterElapsed, AfterMeasured, Timeout, MissionTime)
_SENSOR_GUARDS = (NearSide, IsobathCrossing, SensorLost, Shallow)
_PRIORITY = {"arm": 0, "arrive": 0, "timeout": 1, "clock": 1, "fault": 2}


class UnrunnableNet(ValueError):
    """A net the supervisor cannot run as its semantics says (bad input, exit 2)."""


def net_digest(net: MissionNet) -> str:
    return hashlib.sha256(json.dumps(net.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def _command_of(action, fallback: Optional[Command] = None) -> Command:
    if isinstance(action, Steer):
        return Command(action.heading, action.speed)
    if isinstance(action, Finish):
        return _DONE
    if isinstance(action, SafeAbort):
        return _ABORT
    return fallback if fallback is not None else Command(None, 0.0)


def check_runnable(net: MissionNet, sensors=("echosounder",)) -> None:
    """Refuse a net the supervisor cannot run faithfully.

    Raises
    ------
    UnrunnableNet
        Naming the first thing wrong: an unknown sensor; no token; a goal or abort place
        missing; an interval that is empty, negative or open on the left; a time-driven
        transition whose due time is outside its interval; a sensor guard with a finite upper
        bound (the net would then promise the sensor event by that time); a step place without
        an exit to ``abort`` for each fault the vehicle can have; a place with no way out.
    """
    name = net.name
    for s in sensors:
        if s not in SENSORS:
            raise UnrunnableNet(f"unknown sensor {s!r} (the supervisor knows "
                                f"{', '.join(SENSORS)})")
    if "echosounder" not in sensors:
        raise UnrunnableNet("the supervisor needs the echosounder among the sensors")
    for p in (net.goal, net.abort):
        if p not in net.places:
            raise UnrunnableNet(f"net {name}: no place {p!r}")
    if not any(p.tokens for p in net.places.values()):
        raise UnrunnableNet(f"net {name}: the initial marking is empty")
    try:
        net.check_marking()  # one vehicle at one step
    except ValueError as exc:
        raise UnrunnableNet(str(exc)) from None
    out: dict[str, list] = {p: [] for p in net.places}
    for t in net.transitions.values():
        lo, hi = t.interval
        where = f"net {name}: transition {t.id}"
        if not (math.isfinite(lo) and lo >= 0.0) or math.isnan(hi) or hi < lo:
            raise UnrunnableNet(f"{where}: interval [{lo:g}, {hi:g}] cannot be run")
        for p in list(t.inputs) + list(t.outputs):
            if p not in net.places:
                raise UnrunnableNet(f"{where}: unknown place {p!r}")
        for p in t.inputs:
            out[p].append(t)
        g = t.guard
        if isinstance(g, _SENSOR_GUARDS):
            if not math.isinf(hi):
                raise UnrunnableNet(
                    f"{where}: its guard ({g.kind}) waits on a sensor but its interval ends at "
                    f"{hi:g} s; the supervisor cannot make the sensor event happen by then "
                    "(give it [a, w[ and a timeout beside it)")
        elif isinstance(g, (AfterElapsed, Timeout)):
            if not lo - _EPS <= g.seconds <= hi + _EPS:
                raise UnrunnableNet(f"{where}: due at {g.seconds:g} s, outside its interval "
                                    f"[{lo:g}, {hi:g}]")
        elif g is None:
            if hi != lo:
                raise UnrunnableNet(f"{where}: no guard, so it fires at {lo:g} s; its interval "
                                    f"must be [{lo:g}, {lo:g}]")
        elif not isinstance(g, (AfterMeasured, MissionTime)):
            raise UnrunnableNet(f"{where}: unknown guard {g!r}")
        if t.fault is not None and t.fault not in FAULTS:
            raise UnrunnableNet(f"{where}: unknown fault {t.fault!r}")
    needed = [f"{s}_lost" for s in sensors] + ["shallow"]
    if (net.safety or {}).get("max_duration") is not None:
        needed.append("max_duration")
    for p in net.places.values():
        if p.role in ("done", "abort") or p.role in AUX_ROLES:
            continue
        if not out[p.id]:
            raise UnrunnableNet(f"net {name}: place {p.id} has no way out (the vehicle would "
                                "wait there for ever)")
        if p.role in ("step", "arming"):
            have = {t.fault for t in out[p.id] if t.fault is not None}
            missing = [f for f in needed if f not in have]
            if missing:
                raise UnrunnableNet(f"net {name}: place {p.id} has no {', '.join(missing)} "
                                    "exit to abort (build the net for these sensors)")


class Supervisor:
    """Runs a :class:`~petri.mission_net.MissionNet` on a stream of observations.

    Parameters
    ----------
    net : MissionNet
        A validated mission net (checked by :func:`check_runnable`).
    journal : path, optional
        Where to keep the journal (created afresh).
    sensors : tuple of str
        What the vehicle has: ``"echosounder"`` (required) and ``"compass"``. With the compass,
        an observation whose ``heading`` is None is a missing compass reading.
    meta : dict, optional
        JSON-able data kept in the journal's first record (e.g. a simulation's options);
        :meth:`resume` gives it back as :attr:`meta`.
    checkpoint : callable, optional
        Called at each firing; its JSON-able result (a simulated vehicle's state) goes into
        the journal record.
    max_gap : float, optional
        A forward step of the clock larger than this is a jump (default: the net's
        ``sensor_timeout``).
    monotonic : callable, optional
        The host's monotonic clock, s (default :func:`time.monotonic`); the vehicle's clock is
        checked against it. A simulation passes its true time, a replay the recorder's.
    min_clock_rate : float
        Over the last ``sensor_timeout`` s of host time the vehicle's clock must have advanced
        by at least this fraction of it (default 0.5), else ``clock_stopped``.
    depth_rate : float, optional
        How fast the true water depth can change under the vehicle, m/s (the bottom's slope
        bound times the speed; default 0.25 m/s per m/s of the net's fastest speed, at least
        0.25): the plausibility of the echosounder's readings (:class:`SpikeFilter`).
    where : gozone_runtime.where.PossiblePositions, optional
        The set of possible positions on the mission's bathymetry, carried by the commands and
        contracted by the readings: readings it cannot explain are ``sensor_inconsistent``.
        Its summary goes into :meth:`state` and into the journal (``where`` records, at each
        firing and every ``where_every`` s).
    where_every : float
        s of mission time between two ``where`` records of the journal without a firing.

    Attributes
    ----------
    marking : dict[str, int]
        Tokens by place.
    place : str
        The marked step (or ``done``/``abort``) place.
    time : float
        Mission time (s since the first observation, pauses and clock faults excluded).
    fired : list[dict]
        Each firing: ``t`` (the observation's clock, None when it was invalid), ``time``
        (mission time), ``transition``, ``step`` (the plan step), ``to``.
    events : list[dict]
        ``t``, ``kind``, ``message`` of what the operator should know.
    measured : dict[str, float]
        Measured durations by net variable.
    abort_reason : str or None

    Raises
    ------
    UnrunnableNet
        From :func:`check_runnable`.
    """

    def __init__(self, net: MissionNet, journal=None, *, sensors=("echosounder",),
                 meta: Optional[dict] = None, checkpoint: Optional[Callable[[], dict]] = None,
                 max_gap: Optional[float] = None,
                 monotonic: Optional[Callable[[], float]] = None, min_clock_rate: float = 0.5,
                 depth_rate: Optional[float] = None, where=None, where_every: float = 30.0):
        sensors = tuple(sensors)
        check_runnable(net, sensors)
        self.net = net
        self.sensors = sensors
        self.meta = meta
        self.checkpoint = checkpoint
        safety = net.safety or {}
        self.sensor_timeout = float(safety.get("sensor_timeout", 5.0))
        self.min_depth = float(safety.get("min_depth", 0.5))
        self.max_gap = float(max_gap) if max_gap is not None else self.sensor_timeout
        confirm = next((t.guard.confirm for t in net.transitions.values()
                        if isinstance(t.guard, Shallow)), 3)
        self._order = {tid: k for k, tid in enumerate(net.transitions)}
        self._trs = list(net.transitions.values())
        # What drives each transition, looked up once: step() asks at every observation.
        self._kind = {t.id: _guard_kind(t.guard) for t in self._trs}
        self.marking: dict[str, int] = {p.id: p.tokens for p in net.places.values()}
        self._finished = bool(self.marking.get(net.goal) or self.marking.get(net.abort))
        self._enabled: dict[str, float] = {}
        self.fired: list[dict] = []
        self.events: list[dict] = []
        self.measured: dict[str, float] = {}
        self.abort_reason: Optional[str] = None
        self.vehicle_checkpoint: Optional[dict] = None
        self.started = False
        self.paused = False
        self.paused_total = 0.0
        self.time = 0.0
        self.last_t: Optional[float] = None
        self._credited = 0.0  # mission time advanced since the last valid t
        self._increments: deque = deque(maxlen=9)
        self._monotonic = monotonic if monotonic is not None else _time.monotonic
        self.min_clock_rate = float(min_clock_rate)
        self._progress = 0.0  # the vehicle clock's sane advance, pauses included
        self._host_last: Optional[float] = None
        self._host_window: deque = deque()  # (host time, progress), sensor_timeout long
        self._invalid_since: Optional[float] = None  # mission time the clock went invalid
        self._clock_fault: Optional[str] = None
        self._advance = 0.0  # the vehicle clock's advance at this observation
        self._halt_message = ""
        self._resumed = False
        self._command = _command_of(net.initial_action)
        self._step_start: dict[int, float] = {}
        self._detectors: dict[int, IsobathDetector] = {}
        self._watch = {s: SensorWatch(self.sensor_timeout) for s in sensors}
        self._shallow = ShallowWatch(self.min_depth, confirm)
        if depth_rate is None:
            speeds = [getattr(t.action, "speed", 0.0) or 0.0 for t in self._trs]
            speeds.append(getattr(net.initial_action, "speed", 0.0) or 0.0)
            depth_rate = 0.25 * max(1.0, max(speeds))
        self._spikes = SpikeFilter(base=0.15, rate=float(depth_rate), need=3, window=9)
        self.where = where
        self.where_every = float(where_every)
        self._where_logged: Optional[float] = None
        self._unset_reported: set[str] = set()
        # An operator's abort (the station's button, a Foxglove service) asked from another
        # thread: a plain assignment, taken by the next step().
        self._abort_request: Optional[str] = None
        for p in net.places.values():
            if p.tokens and p.step is not None:
                self._step_start[p.step] = 0.0
        self._refresh(None, 0.0)
        self._journal = Journal(journal) if journal is not None else None
        if self._journal is not None:
            self._journal.write({"kind": "start", "version": 2, "digest": net_digest(net),
                                 "sensors": list(sensors), "meta": meta, "net": net.to_dict()})

    # --- state --------------------------------------------------------------------------
    @property
    def place(self) -> str:
        return self._place

    def _main_place(self) -> str:
        main = [p for p, n in self.marking.items()
                if n and self.net.places[p].role not in AUX_ROLES]
        for p in main:
            if self.net.places[p].role in ("done", "abort"):
                return p
        return main[0] if main else next(p for p, n in self.marking.items() if n)

    @property
    def finished(self) -> bool:
        return self._finished

    @property
    def done(self) -> bool:
        return bool(self.marking.get(self.net.goal))

    @property
    def aborted(self) -> bool:
        return bool(self.marking.get(self.net.abort))

    @property
    def command(self) -> Command:
        """What to command now."""
        return self._command

    @property
    def step_number(self) -> Optional[int]:
        return self.net.places[self.place].step

    @property
    def step_start(self) -> Optional[float]:
        """Mission time at which the current step began."""
        return self._step_start.get(self.step_number)

    def state(self) -> dict:
        """A JSON-able picture of the supervisor (for /gozone/state and logs)."""
        c = self._command
        return {"place": self.place, "step": self.step_number, "paused": self.paused,
                "finished": self.finished, "time": self.time,
                "abort_reason": self.abort_reason,
                "marking": {p: n for p, n in self.marking.items() if n},
                "measured": dict(self.measured),
                "last_firing": self.fired[-1] if self.fired else None,
                "command": {"heading": c.heading, "speed": c.speed, "done": c.done,
                            "abort": c.abort},
                "where": self.where.summary() if self.where is not None else None}

    # --- the net's semantics ------------------------------------------------------------
    def _is_enabled(self, t, marking) -> bool:
        return all(marking.get(p, 0) >= w for p, w in t.inputs.items())

    def _refresh(self, fired, at: float) -> None:
        """Recompute the enabled transitions after ``fired`` (None: the initial marking); the
        newly enabled ones get clock ``at``."""
        before = self._enabled
        if fired is not None:
            between = dict(self.marking)
            for p, w in fired.outputs.items():
                between[p] -= w
        now: dict[str, float] = {}
        for t in self._trs:
            if not self._is_enabled(t, self.marking):
                continue
            if (fired is not None and t.id != fired.id and t.id in before
                    and self._is_enabled(t, between)):
                now[t.id] = before[t.id]  # persistent: keeps its clock
            else:
                now[t.id] = at
                g = t.guard
                if isinstance(g, NearSide):
                    self._detectors[t.step] = IsobathDetector(g.depth, g.going, g.hysteresis,
                                                              g.confirm)
                elif isinstance(g, IsobathCrossing):
                    d = self._detectors.get(t.step)
                    if d is None or not d.armed:
                        self._detectors[t.step] = IsobathDetector(g.depth, g.going,
                                                                  g.hysteresis, g.confirm)
        self._enabled = now
        self._place = self._main_place()
        live = {self.net.transitions[t].step for t in now
                if isinstance(self.net.transitions[t].guard, (NearSide, IsobathCrossing))}
        for s in list(self._detectors):
            if s not in live:
                del self._detectors[s]

    def _due(self, t, enabled_at: float) -> Optional[float]:
        """When a time-driven transition fires (None: not time-driven, or not yet known)."""
        lo, hi = t.interval
        g = t.guard
        if g is None:
            value = lo
        elif isinstance(g, (AfterElapsed, Timeout)):
            value = g.seconds
        elif isinstance(g, MissionTime):
            value = g.seconds - enabled_at  # absolute mission time
        elif isinstance(g, AfterMeasured):
            value = self.measured.get(g.variable, g.default)
            if value is None:
                if t.id not in self._unset_reported:
                    self._unset_reported.add(t.id)
                    self._event("unset_duration", f"{t.id}: the duration of {g.source[0]} -> "
                                f"{g.source[1]} is not measured yet")
                return None
        else:
            return None
        return enabled_at + min(max(value, lo), hi)

    def _fire(self, t, obs_t: Optional[float]) -> None:
        for p, w in t.inputs.items():
            self.marking[p] -= w
        for p, w in t.outputs.items():
            self.marking[p] = self.marking.get(p, 0) + w
        self._finished = bool(self.marking.get(self.net.goal) or
                              self.marking.get(self.net.abort))
        measure = getattr(t.action, "measure", None)
        if measure and measure not in self.measured:
            self.measured[measure] = self.time - self._step_start.get(t.step, 0.0)
        for p in t.outputs:
            s = self.net.places[p].step
            if s is not None and s != t.step:
                self._step_start[s] = self.time
        self._refresh(t, self.time)
        if t.action is not None:
            self._command = _command_of(t.action, self._command)
        if self.marking.get(self.net.abort) and self.abort_reason is None:
            self.abort_reason = t.fault or "timeout"
        target = next((p for p in t.outputs if self.net.places[p].role not in AUX_ROLES),
                      next(iter(t.outputs), None))
        record = {"t": obs_t, "time": self.time, "transition": t.id, "step": t.step,
                  "to": target}
        self.fired.append(record)
        if self._journal is not None:
            entry = {"kind": "fire", **record, "measured": self.measured,
                     "detectors": {str(s): d.state() for s, d in self._detectors.items()},
                     "paused_total": self.paused_total}
            if self.abort_reason is not None:
                entry["abort_reason"] = self.abort_reason
            if self.checkpoint is not None:
                entry["vehicle"] = self.checkpoint()
            self._journal.write(entry)

    # --- clocks -------------------------------------------------------------------------
    def _increment(self) -> float:
        """One observation period: the median of the last sane increments."""
        if not self._increments:
            return min(1.0, self.max_gap / 2.0)
        return sorted(self._increments)[len(self._increments) // 2]

    def _clock(self, t) -> tuple[float, bool]:
        """Mission time to add for an observation at ``t``, and whether ``t`` is valid."""
        try:
            valid = math.isfinite(t)
        except TypeError:
            valid = False
        if not valid:
            if self._clock_fault != "invalid":
                self._clock_fault = "invalid"
                self._event("clock_invalid", f"observation time {t!r} refused; mission time "
                            "goes on by one observation period")
            step = self._increment() if self.started else 0.0
            self._credited += step
            return step, False
        if self.last_t is None:
            self.last_t, self._resumed = t, False
            return 0.0, True
        d = t - self.last_t
        self.last_t = t
        self._advance = d if d > 0.0 else 0.0
        credited, self._credited = self._credited, 0.0
        if self._resumed:  # the world went on while the supervisor was down
            self._resumed = False
            if d >= 0.0:
                return d, True
        if d < 0.0:
            if self._clock_fault != "backwards":  # once per episode: no journal flood
                self._clock_fault = "backwards"
                self._event("clock_backwards", f"the clock went back {-d:g} s (to {t:g}); "
                            "mission time goes on by one observation period")
            return self._increment(), True
        if d > self.max_gap + credited:
            self._clock_fault = "jump"
            self._event("clock_jump", f"the clock jumped {d:g} s forward (to {t:g}); mission "
                        "time goes on by one observation period")
            return self._increment(), True
        self._clock_fault = None
        if d > 0.0 and not credited:
            self._increments.append(d)
        return max(0.0, d - credited), True

    def _check_clock(self, valid: bool) -> Optional[str]:
        """Hold the vehicle's clock against the host's: the failed clock's abort reason, or
        None.

        ``clock_stopped``: over the last ``sensor_timeout`` s of host time the vehicle clock
        advanced by less than ``min_clock_rate`` of it (stopped, crawling, jumped so far that
        its increments vanish in rounding). ``clock_invalid``: no valid time for
        ``sensor_timeout`` s of mission time. A jump's own advance counts for at most the
        host's advance plus ``max_gap``."""
        host = self._monotonic()
        advance, self._advance = self._advance, 0.0
        last = self._host_last
        if last is not None:
            slack = host - last + self.max_gap
            self._progress += advance if advance < slack else max(0.0, slack)
        self._host_last = host
        window, span = self._host_window, self.sensor_timeout
        # checkpoints a tenth of the span apart: the check is late by at most that
        if not window or host - window[-1][0] >= 0.1 * span:
            window.append((host, self._progress))
            while len(window) > 1 and window[1][0] <= host - span:
                window.popleft()
        h0, p0 = window[0]
        if h0 <= host - span and self._progress - p0 < self.min_clock_rate * (host - h0):
            why = "invalid" if not valid else "stopped"
            self._halt_message = (f"the vehicle clock advanced {self._progress - p0:g} s while "
                                  f"the host's advanced {host - h0:g} s")
            return f"clock_{why}"
        if valid:
            self._invalid_since = None
        elif self._invalid_since is None:
            self._invalid_since = self.time
        elif self.time - self._invalid_since >= self.sensor_timeout:
            self._halt_message = (f"no valid observation time for "
                                  f"{self.time - self._invalid_since:g} s")
            return "clock_invalid"
        return None

    def halt(self, reason: str, message: str, obs_t=None) -> None:
        """Abort now because the part the net's semantics rests on failed (the vehicle's
        clock, which every interval is counted on), or on a vehicle adapter's own verdict.

        Like an operator's abort, a transition of the net from the marked step into ``abort``
        fires (the step's timeout when enabled, else a fault exit), with :attr:`abort_reason`
        ``reason`` (in the journal's firing record, back after a resume) and an event
        ``reason`` saying ``message``; the command is the safe stop."""
        if self.finished:
            return
        self._event(reason, message)
        into = [self.net.transitions[tid] for tid in self._enabled
                if self.net.abort in self.net.transitions[tid].outputs]
        if into:  # the net's own abort (a fault exit or the timeout), as an operator's abort
            t = min(into, key=lambda t: (t.role != "timeout", self._order[t.id]))
            self.abort_reason = reason
            self._fire(t, obs_t)
            return
        for p in self.marking:  # no exit into abort (not a runnable net): go there anyway
            self.marking[p] = 0
        self.marking[self.net.abort] = 1
        self._finished = True
        self._enabled = {}
        self._place = self.net.abort
        self._command = _ABORT
        self.abort_reason = reason
        self._log({"kind": "abort", "t": obs_t, "time": self.time, "reason": reason,
                   "message": message})

    # --- running ------------------------------------------------------------------------
    def step(self, obs: Observation) -> Command:
        """Feed one observation; fire what is due; return the command."""
        if self.finished:
            return self._command
        dt, valid = self._clock(obs.t)
        obs_t = obs.t if valid else None
        first = not self.started
        if first:
            self.started = True
            for w in self._watch.values():
                w.grace(self.time)
        host_before = self._host_last
        doubt = self._clock_fault is not None or not valid
        failed = self._check_clock(valid)
        if failed is not None:
            self.time += dt
            self.halt(failed, self._halt_message, obs_t)
            return self._command
        # An operator's abort ends a manual pause too: the safe action is wanted now.
        if obs.manual and self._abort_request is None:
            if not self.paused:
                self.time += dt
                self.paused = True
                self._log({"kind": "pause", "t": obs_t, "time": self.time})
                if self.where is not None and not self.where.lost:
                    self.where.forget("manual control")
                    self._event("where_lost", "under manual control the vehicle goes where it "
                                "is driven: the possible positions are no longer known, "
                                "plausibility stops")
            else:
                self.paused_total += dt
            return self._command
        if self.paused:
            self.paused = False
            self.paused_total += dt
            self._log({"kind": "unpause", "t": obs_t, "time": self.time,
                       "paused_total": self.paused_total})
            dt = 0.0
        self.time += dt
        where = self.where
        if where is not None and not first:
            # the vehicle flew the command in force; a clock in doubt: as long as the host's
            longest = dt
            if doubt and host_before is not None:
                longest = max(dt, self._host_last - host_before)
            where.move(dt, longest)
        if self._abort_request is not None and self._operator_abort(obs_t):
            return self._command
        if not valid:  # the readings are lost with the clock: the clock's fault, not theirs
            for w in self._watch.values():
                w.grace(self.time)
        depth = _usable(obs.depth) if valid else None
        heading = _usable_heading(obs.heading) if valid else None
        readings: list = [(self.time, None)]
        if not self._watch["echosounder"].feed(self.time, depth, obs.depth_stamp):
            pass  # the same sample again: it neither counts nor resets
        elif depth > 0.0:
            # no water under the transducer is no measurement (a sounder clamped at the
            # surface); a reading off the bottom's track is a spike: fresh, confirming nothing.
            # The readings held back at the start count once the first track starts, late but
            # in their order (SpikeFilter.take).
            readings = self._spikes.take(self.time, depth) or readings
        if "compass" in self._watch:
            self._watch["compass"].feed(self.time, heading, obs.heading_stamp)
        # A held reading from before the last firing was taken under another marking: the
        # shallow-water count has it, the detectors of the steps marked now do not.
        n = len(self.fired)
        for at, depth in readings:
            shallow = self._shallow.feed(depth)
            if at < self.time and self.fired and at <= self.fired[-1]["time"]:
                depth = None
            if where is not None and valid:
                # a reading no possible position explains confirms no isobath (the shallow
                # count saw it: shallow water is an abort whoever is right); the set is carried
                # to now, so a reading held back from earlier is not its to judge
                if not where.reading(self.time, depth if at >= self.time else None):
                    depth = None
                if where.inconsistent is not None:
                    self.halt("sensor_inconsistent", where.inconsistent, obs_t)
                    self._log_where(obs_t)
                    return self._command
            holds = self._sense(depth, valid)
            self._run(holds, shallow, obs_t, valid)
            if self.finished:
                break
        if where is not None:
            c = self._command
            if not c.done and not c.abort:
                where.command(c.heading, c.speed)
            if (len(self.fired) != n or self._where_logged is None
                    or self.time - self._where_logged >= self.where_every):
                self._log_where(obs_t)
        return self._command

    def _log_where(self, obs_t) -> None:
        """A compact ``where`` record into the journal: the set's extent and cell count (no
        ``t`` nor ``time`` keys: a resume reads its clocks from the firings)."""
        self._where_logged = self.time
        if self._journal is not None:
            self._log({"kind": "where", "at": obs_t, "mission_time": self.time,
                       **self.where.summary()})

    def request_abort(self, reason: str = "operator", message: str = "") -> None:
        """Ask for the net's abort at the next observation (safe to call from any thread).

        The next :meth:`step` fires a transition of the net from the marked step into
        ``abort`` (the step's timeout when it is enabled, else one of its fault exits), so the
        mission ends exactly as the net's abort does (stop, surface), with
        :attr:`abort_reason` ``reason`` and an ``operator_abort`` event saying ``message``.
        Nothing happens once the mission has ended.
        """
        if self._abort_request is None:
            self._abort_message = message or "abort requested by the operator"
            self._abort_request = str(reason)

    def _operator_abort(self, obs_t) -> bool:
        """Fire the requested abort; False when no transition of the marking leads to it."""
        into = [self.net.transitions[tid] for tid in self._enabled
                if self.net.abort in self.net.transitions[tid].outputs]
        if not into:
            return False
        t = min(into, key=lambda t: (t.role != "timeout", self._order[t.id]))
        self._event("operator_abort", f"{self._abort_message}: {t.id} fires into abort")
        self.abort_reason = self._abort_request
        self._fire(t, obs_t)
        return True

    def _sense(self, depth, valid: bool) -> dict:
        """Feed each live isobath detector once; what each sensor-guarded transition says."""
        holds: dict[str, bool] = {}
        if not valid:
            return holds
        transitions, kind = self.net.transitions, self._kind
        arming = {transitions[t].step for t in self._enabled if kind[t] == _ARM}
        fed: dict[int, bool] = {}
        for tid in self._enabled:
            k = kind[tid]
            if k != _ARM and k != _CROSS:
                continue
            t = transitions[tid]
            if k == _ARM:
                if t.step not in fed:
                    fed[t.step] = self._detectors[t.step].feed_arming(depth)
                holds[tid] = fed[t.step]
            elif t.step not in arming:
                if t.step not in fed:
                    fed[t.step] = self._detectors[t.step].feed(depth)
                holds[tid] = fed[t.step]
        return holds

    def _run(self, holds: dict, shallow: bool, obs_t, valid: bool) -> None:
        lost = {s: w.lost(self.time) for s, w in self._watch.items()}
        for _ in range(4 * len(self._trs) + 4):  # every firing consumes; a bound, for safety
            if self.finished:
                return
            best = None
            transitions, kind = self.net.transitions, self._kind
            for tid, since in self._enabled.items():
                t = transitions[tid]
                if not valid and t.role in ("arrive", "arm"):
                    continue  # an observation with no valid time moves the mission on never
                k = kind[tid]
                if k == _ARM or k == _CROSS:
                    ok = valid and holds.get(tid, False)
                    date = self.time
                elif k == _LOST:
                    ok = lost.get(t.guard.sensor, False)
                    date = self.time
                elif k == _SHALLOW:
                    ok = shallow and valid
                    date = self.time
                else:
                    date = self._due(t, since)
                    ok = date is not None and date <= self.time + _EPS
                if not ok or self.time - since < t.interval[0] - _EPS:
                    continue
                key = (date, _PRIORITY.get(t.role, 1), self._order[tid])
                if best is None or key < best[0]:
                    best = (key, t)
            if best is None:
                return
            t = best[1]
            if isinstance(t.guard, SensorLost):
                w = self._watch[t.guard.sensor]
                self._event(f"{t.guard.sensor}_lost",
                            f"no fresh {t.guard.sensor} reading for {self.time - w.fresh_at:g} s "
                            f"({w.why()})")
            self._fire(t, obs_t)
        self._event("zero_time_loop", "too many firings at one instant; stopped")

    # --- events and journal -------------------------------------------------------------
    def report_event(self, t: float, kind: str, message: str) -> None:
        """Record an event the operator should know (a vehicle's too: a silent sensor, a lost
        poke), in :attr:`events` and in the journal."""
        self._event(kind, message, t)

    def _event(self, kind: str, message: str, t=None) -> None:
        if t is None:
            t = self.last_t
        if t is not None and not (isinstance(t, (int, float)) and math.isfinite(t)):
            t = None
        e = {"t": t, "kind": kind, "message": message}
        self.events.append(e)
        self._log({"kind": "event", "t": t, "time": self.time, "event": kind,
                   "message": message})

    def _log(self, record: dict) -> None:
        if self._journal is not None:
            self._journal.write(record)

    def close(self) -> None:
        if self._journal is not None:
            self._journal.close()

    # --- resuming -----------------------------------------------------------------------
    @classmethod
    def resume(cls, journal, *, sensors=None, checkpoint: Optional[Callable[[], dict]] = None,
               expect: Optional[MissionNet] = None, max_gap: Optional[float] = None,
               monotonic: Optional[Callable[[], float]] = None) -> "Supervisor":
        """Continue a mission from its journal after a restart.

        The marking and every transition's clock (by firing the journal's transitions again at
        their mission times), the measured durations, the detectors, the firings and events
        so far, the pause state, :attr:`abort_reason` and :attr:`meta` come back; the journal
        goes on in the same file. The sensors are the journal's unless given. With
        ``expect``, the journal must hold that very net (the same mission and query). The
        first observation after a resume counts the time the supervisor was down (the world
        went on), and the sensors get ``sensor_timeout`` from then to show a fresh reading.

        Raises
        ------
        JournalError
            When the journal cannot be read, or holds another net than ``expect``.
        UnrunnableNet
            When the journal's net cannot be run with these sensors.
        """
        records, note = read_journal(journal)
        start = records[0]
        net = MissionNet.from_dict(start["net"])
        if expect is not None and net_digest(net) != net_digest(expect):
            raise JournalError(f"{journal}: this journal ran another mission or query "
                               f"({net.query!r}); resume it with that one, or start afresh")
        sensors = tuple(sensors) if sensors is not None else tuple(start.get("sensors")
                                                                   or ("echosounder",))
        sup = cls(net, None, sensors=sensors, meta=start.get("meta"), checkpoint=checkpoint,
                  max_gap=max_gap, monotonic=monotonic)
        for r in records[1:]:
            kind = r.get("kind")
            if "time" in r and isinstance(r["time"], (int, float)):
                sup.time = max(sup.time, float(r["time"]))
            if r.get("t") is not None and kind != "event":
                sup.last_t = r["t"]
                sup.started = True
            if kind == "fire":
                t = net.transitions.get(r.get("transition"))
                if t is None or not sup._is_enabled(t, sup.marking):
                    raise JournalError(f"{journal}: firing {r.get('transition')!r} does not "
                                       "follow from the journal's net")
                sup.time = float(r["time"])
                journal_obj, sup._journal = sup._journal, None
                sup._fire(t, r["t"])
                sup._journal = journal_obj
                sup.measured = dict(r["measured"])
                for s, d in (r.get("detectors") or {}).items():
                    det = sup._detectors.get(int(s))
                    if det is not None:
                        det.armed, det.crossed = d["armed"], d.get("crossed", False)
                        det.count, det.side = d.get("count", 0), d["side"]
                if r.get("abort_reason"):  # an operator's abort fired a fault or timeout
                    sup.abort_reason = r["abort_reason"]
                sup.paused_total = r.get("paused_total", sup.paused_total)
                sup.vehicle_checkpoint = r.get("vehicle")
                sup.paused = False
            elif kind == "abort":
                sup.halt(str(r.get("reason")), str(r.get("message", "")), r.get("t"))
                sup.events.pop()  # halt() recorded its event again; the journal holds it
            elif kind == "pause":
                sup.paused = True
            elif kind == "unpause":
                sup.paused, sup.paused_total = False, r["paused_total"]
            elif kind == "event":
                sup.events.append({"t": r["t"], "kind": r["event"], "message": r["message"]})
        if sup.vehicle_checkpoint is not None:
            # The vehicle goes back to its state at the last firing: so does the supervisor.
            sup.paused = False
        sup._resumed = True
        for w in sup._watch.values():
            w.grace(sup.time)
        sup._journal = Journal(journal, fresh=False)
        sup._journal.write({"kind": "restart", "after": len(sup.fired), "note": note,
                            "time": sup.time})
        return sup


_usable = depth_or_none  # a depth reading, or None for a missing one (None, NaN, inf, < 0)


_TIMED, _ARM, _CROSS, _LOST, _SHALLOW = range(5)


def _guard_kind(g) -> int:
    """What drives a transition: time (its due date), or which sensor guard."""
    if isinstance(g, NearSide):
        return _ARM
    if isinstance(g, IsobathCrossing):
        return _CROSS
    if isinstance(g, SensorLost):
        return _LOST
    if isinstance(g, Shallow):
        return _SHALLOW
    return _TIMED


def _usable_heading(value) -> Optional[float]:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None
