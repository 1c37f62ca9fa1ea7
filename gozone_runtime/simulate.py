"""Simulate a mission: the validated net flies a simulated vehicle over a bathymetry.

:func:`simulate` builds the vehicle (:class:`vehicles.sim.KinematicSim` or, with
``model="folaga"``, :class:`vehicles.folaga_model.FolagaSim`) at the plan's start zone, runs
the supervisor in the loop (:mod:`gozone_runtime.loop`) and sums up what happened: the firings,
the laps completed per cycle, the arrivals at each zone (time, position, lap) and their spread
(the distance between successive arrivals at a zone, lap over lap: a stable cycle's spread
shrinks). :class:`SimulationReport` is what ``gozone simulate --json`` prints.

Faults (``SimOptions.faults``, :mod:`vehicles.faults`) are injected into the vehicle; the
supervisor watches both the echosounder and the compass (both simulated models report a
heading), so a lost or frozen sensor aborts. A vehicle that reaches land ends the run
``grounded`` (:mod:`gozone_runtime.loop`). The report says why a run ended (``cause``).

Resuming. The journal's first record keeps the simulation's options (:func:`sim_meta`: the
seed, the sounder's imperfections, the current, the offset, the model, the faults and a digest
of the bathymetry grid): a resume with other options would replay another world, so
:func:`simulate` refuses it (:class:`~gozone_runtime.journal.JournalError`, naming the option
and both values).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from petri.mission_net import MissionNet
from bathymetry import Bathymetry
from vehicles.faults import Fault, parse_fault
from vehicles.folaga_model import FolagaSim
from vehicles.sim import FOLAGA, KinematicSim

from .journal import JournalError, read_journal
from .loop import replay_to_last_firing, run
from .supervisor import Supervisor

__all__ = ["SimOptions", "SimulationReport", "simulate", "make_vehicle", "sim_meta",
           "bathymetry_digest", "SIM_SENSORS", "SIM_PERIOD"]

#: The sensors the supervisor watches on a simulated vehicle (both models have a compass).
SIM_SENSORS = ("echosounder", "compass")
#: s between two observations of a simulated run: the echosounder's period (5 Hz), the
#: missions' default ``control_period``.
SIM_PERIOD = 1.0 / FOLAGA.echosounder_rate


@dataclass
class SimOptions:
    """How to simulate: the vehicle model, the sensor's faults, the water, the randomness."""

    model: str = "kinematic"  # kinematic | folaga
    seed: int = 0
    noise: float = 0.02  # echosounder Gaussian noise, metres
    dropout: float = 0.0  # probability that a reading is missing
    spikes: float = 0.0  # probability that a reading is a spike
    current: tuple = (0.0, 0.0)  # east, north, m/s
    offset: tuple = (0.0, 0.0)  # start this far (east, north) from the start zone
    dt: float = 0.1
    record_every: int = 1
    # Compass noise, degrees: a real compass is never perfectly still, and the supervisor
    # takes the very same heading again for a frozen (lost) compass.
    compass_noise: float = 0.5
    faults: tuple = ()  # vehicles.faults.Fault (or their text), injected into the vehicle
    params: object = None  # vehicles.folaga_model.FolagaParams for model folaga (None: defaults)

    def check(self) -> None:
        """Raise ValueError for an option out of range; parse faults given as text."""
        if self.model not in ("kinematic", "folaga"):
            raise ValueError(f"model must be kinematic or folaga, not {self.model!r}")
        for name in ("noise", "dropout", "spikes", "compass_noise"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a number >= 0, got {v}")
        if self.dropout > 1 or self.spikes > 1:
            raise ValueError("dropout and spikes are probabilities, at most 1")
        if isinstance(self.faults, (str, Fault)):
            self.faults = (self.faults,)
        self.faults = tuple(parse_fault(f) if isinstance(f, str) else f for f in self.faults)
        for f in self.faults:
            if not isinstance(f, Fault):
                raise ValueError(f"faults must be vehicles.faults.Fault, not {f!r}")


def make_vehicle(start: tuple, heading: float, speed: float, bathymetry: Bathymetry,
                 options: SimOptions):
    """A fresh simulated vehicle at ``start`` (east, north), underway at ``speed``."""
    common = dict(dt=options.dt, east=start[0] + options.offset[0],
                  north=start[1] + options.offset[1], heading=heading,
                  current=tuple(options.current), depth_sigma=options.noise,
                  dropout=options.dropout, spike=options.spikes, seed=options.seed,
                  record_every=options.record_every, compass_sigma=options.compass_noise,
                  faults=tuple(options.faults))
    if options.model == "folaga":
        if options.params is not None:
            common["params"] = options.params
        return FolagaSim(bathymetry, speed=speed, **common)
    return KinematicSim(bathymetry, profile=FOLAGA, speed=speed, **common)


def bathymetry_digest(bathymetry) -> str:
    """A short digest of a bathymetry grid (its axes and depths): the same water, the same
    digest, whatever file or format it came from."""
    h = hashlib.sha256()
    for name in ("x", "y", "depths"):
        a = np.ascontiguousarray(np.asarray(getattr(bathymetry, name), dtype=float))
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def _jsonable(value):
    if isinstance(value, Fault):
        return value.text()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: _jsonable(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    return value


#: Options that change nothing in the simulated world (left out of the journal's record).
_NOT_WORLD = ("record_every",)


def sim_meta(options: SimOptions, bathymetry) -> dict:
    """What makes a simulated world: every option but the recording ones, and the
    bathymetry's digest (the journal's ``meta["simulation"]``)."""
    d = {f.name: _jsonable(getattr(options, f.name)) for f in dataclasses.fields(options)
         if f.name not in _NOT_WORLD}
    d["bathymetry"] = bathymetry_digest(bathymetry)
    return d


_FLAG = {"seed": "--seed", "noise": "--noise", "dropout": "--dropout", "spikes": "--spikes",
         "current": "--current", "offset": "--offset", "model": "--model", "faults": "--fault",
         "bathymetry": "the bathymetry (grid digest)"}


def _check_same_world(journal, options: SimOptions, bathymetry) -> None:
    """Refuse to resume ``journal`` in another world than the one it ran in."""
    records, _ = read_journal(journal)
    meta = records[0].get("meta") or {}
    ran = meta.get("simulation")
    if not isinstance(ran, dict):
        raise JournalError(f"{journal}: this journal records no simulation options (not a "
                           f"simulated run, or an older Go-Zone's): it cannot be resumed in "
                           f"the simulator; start afresh")
    now = sim_meta(options, bathymetry)
    for key in sorted(set(ran) | set(now), key=lambda k: (k not in _FLAG, k)):
        a, b = ran.get(key), now.get(key)
        if a != b:
            what = _FLAG.get(key, key)
            raise JournalError(f"{journal}: the journal ran with {what} {_show(a)}, this "
                               f"resume has {_show(b)}: resume with the same options, or "
                               f"start afresh")


def _show(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, list):
        if not value:
            return "none"
        if all(isinstance(v, str) for v in value):
            return " ".join(value)
        return ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


@dataclass
class SimulationReport:
    """What a simulated run did (``gozone simulate --json`` prints :meth:`to_dict`).

    ``status`` is ``done``, ``aborted``, ``grounded`` or ``timeout``; ``cause`` why it ended
    (the supervisor's abort reason, ``land``, ``t_max``; None when done); ``faults`` the faults
    injected; ``grounded`` where and when the vehicle ran aground (``t`` of true simulated
    time, ``east``, ``north``, ``depth``). Firing and event times are on the vehicle's clock
    (what the supervisor saw); ``sim_time`` is the true simulated time at the end,
    ``ended_at`` the true time the supervisor reached done or abort (None: it did not). After
    an abort the vehicle is flown on until at rest at the surface (``rest``: where and when;
    the trajectory, the log and ``grounded`` include that drift).
    """

    status: str
    sim_time: float
    wall_time: float
    fired: list
    laps: dict
    arrivals: dict
    spread: dict
    events: list
    observations: int
    resumed_from: Optional[int] = None
    trajectory: object = field(default=None, repr=False)  # vehicles.sim.Trajectory
    depth_log: list = field(default_factory=list, repr=False)
    cause: Optional[str] = None
    faults: list = field(default_factory=list)  # vehicles.faults.Fault
    grounded: Optional[dict] = None
    true_times: list = field(default_factory=list, repr=False)  # true time of each firing
    ended_at: Optional[float] = None  # true time the supervisor reached done or abort
    rest: Optional[dict] = None  # after an abort: t (true), east, north where it came to rest

    def to_dict(self) -> dict:
        return {"status": self.status, "cause": self.cause, "sim_time": self.sim_time,
                "wall_time": self.wall_time,
                "speedup": (self.sim_time / self.wall_time) if self.wall_time > 0 else None,
                "fired": self.fired, "laps": self.laps, "arrivals": self.arrivals,
                "spread": self.spread, "events": self.events,
                "observations": self.observations, "resumed_from": self.resumed_from,
                "faults": [f.to_dict() for f in self.faults], "grounded": self.grounded,
                "ended_at": self.ended_at, "rest": self.rest}


def simulate(net: MissionNet, start: tuple, bathymetry: Bathymetry,
             options: Optional[SimOptions] = None, *, journal=None, resume: bool = False,
             t_max: Optional[float] = None, log_path=None,
             pace: Optional[float] = None, telemetry=None, where=None) -> SimulationReport:
    """Run ``net`` on a simulated vehicle starting at ``start`` (east, north).

    Parameters
    ----------
    net : MissionNet
        A validated mission net.
    start : (float, float)
        The start zone's position.
    bathymetry : Bathymetry
    options : SimOptions
    journal : path, optional
        Keep the supervisor's journal there.
    resume : bool
        Continue the run recorded in ``journal`` (the simulation replays to its last firing);
        the options and the bathymetry must be those the journal ran with.
    t_max : float, optional
        Give up after this much simulated time; default: every step at its timeout.
    log_path : path, optional
        Write a CSV row per observation: t, east, north, heading, depth, commanded heading,
        step, and for the Folaga model the thrust and turn commands (empty for kinematic);
        for the Folaga model the commands go in rows of their own, one per step of the
        vehicle (``t``, ``step``, ``thrust``, ``turn`` only), so that ``gozone identify``
        sees every change (without a clock fault or a resume).
    pace : float, optional
        Simulated seconds per wall-clock second (default: as fast as it goes).
    telemetry : gozone_runtime.telemetry.Telemetry, optional
        Sees every observation with the vehicle's true position (the MCAP log, the live
        view); it is not closed here (the caller ends it with the report).
    where : gozone_runtime.where.PossiblePositions, optional
        The set of possible positions the supervisor keeps on line (plausibility of the
        readings: ``sensor_inconsistent``); not on a resume, whose set is not journaled.

    Raises
    ------
    JournalError
        A resume with other options or another bathymetry than the journal's (or a journal
        that cannot be resumed).
    ValueError
        Bad options.
    """
    options = options or SimOptions()
    options.check()
    first = net.initial_action
    heading = getattr(first, "heading", 0.0) or 0.0
    speed = getattr(first, "speed", 1.0)
    vehicle = make_vehicle(start, heading, speed, bathymetry, options)
    period = SIM_PERIOD
    if t_max is None:
        t_max = 10.0 + sum(t.interval[1] for t in net.transitions.values() if t.role == "timeout")
    arrivals: dict[str, list] = {}
    rows = []

    def arrived(f, obs):
        tr = net.transitions[f["transition"]]
        if tr.role == "arrive":
            place = net.places[next(iter(tr.inputs))]
            arrivals.setdefault(place.target, []).append(
                {"time": f["t"], "east": obs.east, "north": obs.north, "lap": place.lap,
                 "step": place.step})

    true_times: list = []

    def checkpoint():  # into each firing's journal record: the replay finds it by true time
        return {"t": vehicle.t}

    resumed_from = None
    if resume:
        if journal is None:
            raise ValueError("resume needs the journal to resume from")
        _check_same_world(journal, options, bathymetry)
        sup = Supervisor.resume(journal, expect=net, checkpoint=checkpoint,
                                monotonic=lambda: vehicle.t)
        net = sup.net

        def replayed(f, obs):
            true_times.append(vehicle.t)
            arrived(f, obs)
        resumed_from = replay_to_last_firing(journal, vehicle, period=period, on_firing=replayed)
    else:
        # The simulator's true time is the host's clock: a clock fault moves only the vehicle's.
        sup = Supervisor(net, journal=journal, sensors=SIM_SENSORS, checkpoint=checkpoint,
                         meta={"simulation": sim_meta(options, bathymetry)},
                         monotonic=lambda: vehicle.t, where=where)
    seen = [len(sup.fired)]
    trace = None
    if (log_path is not None and hasattr(vehicle, "command_trace") and not resume
            and not any(f.kind == "clock" for f in options.faults)):
        trace = vehicle.command_trace = []      # a clock fault would stamp them apart
    if telemetry is not None:
        telemetry.clock = lambda: vehicle.t  # the log's timeline: true simulated time
        telemetry.attach(sup)
    ended: list = [None]

    def watch(obs, cmd):
        if ended[0] is None and sup.finished:
            ended[0] = vehicle.t
        if len(sup.fired) != seen[0]:
            for f in sup.fired[seen[0]:]:
                true_times.append(vehicle.t)
                arrived(f, obs)
            seen[0] = len(sup.fired)
        if telemetry is not None:
            telemetry.observe(obs, cmd, sup, (obs.east, obs.north))
        if log_path is not None:
            if trace is not None:
                # the commands of every step (the PD law changes them each 0.1 s, between
                # two observations), in rows of their own, stamped like the compass reading
                # of the observation (taken at the step's start: both one step late, alike)
                for t, u0, u1 in trace:
                    rows.append((t, None, None, None, None, None, sup.step_number, u0, u1))
                trace.clear()
                rows.append((obs.t, obs.east, obs.north, obs.heading, obs.depth, cmd.heading,
                             sup.step_number, None, None))
            else:
                rows.append((obs.t, obs.east, obs.north, obs.heading, obs.depth, cmd.heading,
                             sup.step_number, getattr(vehicle, "thrust", None),
                             getattr(vehicle, "turn_command", None)))

    # After an abort the vehicle flies on (thrust 0, the current, the ascent) until at rest:
    # that drift is checked for grounding and shown in the log and the plot.
    result = run(sup, vehicle, period=period, t_max=t_max, on_observation=watch, keep_log=True,
                 pace=pace, resumed=resume, clock=lambda: vehicle.t, coast=True)
    sup.close()
    if log_path is not None:
        with open(log_path, "w", newline="") as f:
            w = csv.writer(f)
            # thrust and turn (Folaga model: u0, u1 of eq. 3.6) feed gozone identify
            w.writerow(["t", "east", "north", "heading", "depth", "command_heading", "step",
                        "thrust", "turn"])
            for r in rows:
                w.writerow(["" if v is None else (f"{v:.6g}" if isinstance(v, float) else v)
                            for v in r])
    fired = [{"time": f["t"], "transition": f["transition"], "step": f["step"]}
             for f in result.fired]
    return SimulationReport(result.status, result.sim_time, result.wall_time, fired,
                            _laps(net, result.fired), arrivals, _spread(arrivals),
                            result.events, result.observations, resumed_from,
                            getattr(vehicle, "trajectory", None), result.log,
                            cause=result.cause, faults=list(options.faults),
                            grounded=result.grounded, true_times=true_times,
                            ended_at=ended[0], rest=result.rest)


def _laps(net: MissionNet, fired: list) -> dict:
    """Laps completed per cycle: arrivals that close a lap (the next step is another lap)."""
    steps = {p.step: p for p in net.places.values() if p.role == "step"}
    laps: dict[str, int] = {}
    for f in fired:
        tr = net.transitions[f["transition"]]
        if tr.role != "arrive":
            continue
        here = steps.get(tr.step)
        nxt = steps.get(tr.step + 1)
        if here is None or here.lap is None:
            continue
        if nxt is None or nxt.lap != here.lap or nxt.cycle != here.cycle:
            laps[here.cycle] = laps.get(here.cycle, 0) + 1
    return laps


def _spread(arrivals: dict) -> dict:
    out = {}
    for zone, arr in arrivals.items():
        d = []
        for a, b in zip(arr, arr[1:]):
            if None in (a["east"], a["north"], b["east"], b["north"]):
                continue
            d.append(math.hypot(b["east"] - a["east"], b["north"] - a["north"]))
        out[zone] = d
    return out
