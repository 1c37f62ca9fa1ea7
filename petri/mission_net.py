"""The mission net: a plan as a timed, interpreted Petri net (a Merlin time Petri net with
guards and actions), the net that validation proves and the supervisor runs.

Structure (Go-Zone's own places and transitions; :meth:`MissionNet.snakes` builds the same
structure as a SNAKES net on demand, for cross-checks):

- one place per plan step being executed, ``s03_c1_d1`` for the third step (c1 -> d1); the
  initial marking holds the first step; a ``done`` place and an ``abort`` place;
- a ``crosses`` step has a second place before it, ``s02_b1_c1_arming``: the report's
  secondary state (section 3.4.1). After a turn the vehicle is still beyond the isobath it
  bounced on; the transition ``arm_02`` (guard :class:`~petri.guards.NearSide`) moves the token
  to the armed place once the depth is confirmed on the near side, and only then may
  ``arrive_02`` (guard :class:`~petri.guards.IsobathCrossing`) fire;
- a ``crosses`` step's clock survives its arming: the step's entry also marks
  ``s02_b1_c1_clock``, which only ``clock_02`` (``[T, T]``) and the arrival read, so the
  timeout counts from the step's start; ``clock_02`` marks ``s02_b1_c1_late`` and
  ``timeout_02_arming`` / ``timeout_02`` (``[0, 0]``) take the token to ``abort``;
- each step's arrival transition ``arrive_NN`` carries its guard, its static interval
  ``[earliest, latest]`` in seconds and its action: the heading to command next
  (:class:`~petri.guards.Steer`), or :class:`~petri.guards.Finish` after the last step; a
  timed step's ``timeout_NN`` (``[T, T]``) goes to ``abort`` with the safe action
  (:class:`~petri.guards.SafeAbort`: stop, surface) — the lost-robot case of 3.3.1.1;
- faults, from every step place (arming included), to ``abort``: a lost sensor
  (:class:`~petri.guards.SensorLost`, ``fault_NN[_arming]_echosounder_lost``,
  ``..._compass_lost``), shallow water (:class:`~petri.guards.Shallow`), both ``[0, w[``; with
  ``safety.max_duration`` an ``endurance`` place marked all mission long, ``max_duration``
  (``[D, D]``) marking ``overdue``, and ``..._max_duration`` (``[0, 0]``) from every step.
  Every exit to ``abort`` takes all the step's tokens (and ``endurance``), so nothing is left
  to fire after it; the final arrival takes ``endurance`` too.

Laps are **unrolled**: the plan already lists every lap's steps, so the net is a chain and the
lap of each step is in its place's annotations. ``elapsed_as`` durations are net variables
(``duration_b1_c1``) written by the action of the arrival that ends their step (the first time
only) and read by :class:`~petri.guards.AfterMeasured` guards.

Intervals, per step (TINA's semantics: from the moment the transition became enabled):

==================  ==========================  =============================================
until               arrival (and arming)        timeout (from the step's start)
==================  ==========================  =============================================
``elapsed: S``      ``[S, S]``                  ``T = timeout or timeout_factor x S``
``crosses: Z``      ``[0, w[`` (both)           ``T = timeout or timeout_factor x cost``
``elapsed_as``      the measured step's bounds  ``T = timeout or timeout_factor x its cost``
                    (``[d, d]`` with a default
                    when not yet measured)
==================  ==========================  =============================================

A plan whose steps do not follow each other (step i ends where step i + 1 does not start) is
built faithfully: the arrival leads into a ``stranded_NN`` place with no way out, which
validation reports as a deadlock before ``done``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Optional

from reasoning.mission import (DEFAULT_CONTROL_PERIOD, Crosses, Elapsed, ElapsedAs, Mission,
                               Safety)
from reasoning.plan import Plan, PlanStep

from .durations import latest_done
from .guards import (Action, AfterElapsed, AfterMeasured, Finish, Guard, IsobathCrossing,
                     MissionTime, NearSide, SafeAbort, SensorLost, Shallow, Steer, Timeout,
                     action_from_dict, guard_from_dict, measure_name)
from .ptnet import PtNet

__all__ = ["NetPlace", "NetTransition", "MissionNet", "build_mission_net", "MIN_EXPECTED",
           "AUX_ROLES", "MissionNetError", "ENDURANCE_FACTOR"]

MIN_EXPECTED = 1.0  # seconds: the least expected duration a step is given (zero-length steps)
#: The default endurance budget: this many times the validated latest done time.
ENDURANCE_FACTOR = 1.2


class MissionNetError(ValueError):
    """A net that claims to be a Go-Zone mission net (its PNML carries gozone tool data) but
    is not one this program builds or runs: bad input, not a bug."""


#: Roles of the places that hold clocks rather than the vehicle's step (``pending``: a
#: time-driven firing waiting for the next observation, in :meth:`MissionNet.observed`).
AUX_ROLES = frozenset({"clock", "late", "endurance", "overdue", "pending"})

#: Guards whose transition fires at a due time, so at the first observation after it.
_TIMED_GUARDS = (AfterElapsed, AfterMeasured, Timeout, MissionTime)


@dataclass(frozen=True)
class NetPlace:
    id: str
    tokens: int = 0
    role: str = "step"  # step | arming | done | abort | stranded
    step: Optional[int] = None  # 1-based plan step
    source: Optional[str] = None
    target: Optional[str] = None
    lap: Optional[int] = None
    cycle: Optional[str] = None  # the leg's cycle (None for a transition)

    def to_dict(self) -> dict:
        d = {"id": self.id, "tokens": self.tokens, "role": self.role}
        if self.step is not None:
            d.update(step=self.step, source=self.source, target=self.target, lap=self.lap,
                     cycle=self.cycle)
        return d


@dataclass(frozen=True)
class NetTransition:
    id: str
    inputs: dict
    outputs: dict
    interval: tuple[float, float]
    guard: Optional[Guard]
    action: Optional[Action]
    role: str  # arm | arrive | timeout | fault | clock
    step: int
    fault: Optional[str] = None  # the abort reason of a fault transition (guards.FAULTS)

    def to_dict(self) -> dict:
        d = {"id": self.id, "inputs": dict(self.inputs), "outputs": dict(self.outputs),
             "interval": [self.interval[0],
                          None if math.isinf(self.interval[1]) else self.interval[1]],
             "guard": None if self.guard is None else self.guard.to_dict(),
             "action": None if self.action is None else self.action.to_dict(),
             "role": self.role, "step": self.step}
        if self.fault is not None:
            d["fault"] = self.fault
        return d


@dataclass
class MissionNet:
    """A mission's timed interpreted Petri net.

    Attributes
    ----------
    places, transitions : dict
        :class:`NetPlace` and :class:`NetTransition` by id, in chain order.
    forbidden : set[str]
        Places that stand for being in, or heading into, an avoided zone.
    initial_action : Action
        What to command when the mission starts (the first step's heading).
    variables : set[str]
        Measured durations (``elapsed_as``) the net writes and reads.
    """

    name: str
    places: dict[str, NetPlace] = field(default_factory=dict)
    transitions: dict[str, NetTransition] = field(default_factory=dict)
    forbidden: set = field(default_factory=set)
    initial_action: Optional[Action] = None
    variables: set = field(default_factory=set)
    query: str = ""
    goal: str = "done"
    abort: str = "abort"
    safety: dict = field(default_factory=dict)  # sensor_timeout, min_depth, max_duration
    #: s, the longest time between two observations (0: the supervisor sees every instant)
    control_period: float = 0.0

    # --- structure ----------------------------------------------------------------------
    def add_place(self, place: NetPlace) -> None:
        if place.id in self.places or place.id in self.transitions:
            raise ValueError(f"node id {place.id!r} is already used")
        self.places[place.id] = place

    def add_transition(self, t: NetTransition) -> None:
        if t.id in self.places or t.id in self.transitions:
            raise ValueError(f"node id {t.id!r} is already used")
        self.transitions[t.id] = t

    def snakes(self):
        """The structure as a SNAKES :class:`snakes.nets.PetriNet` (black tokens, no guards)."""
        from snakes.nets import PetriNet, Place, Transition, Value, dot
        net = PetriNet(self.name)
        for p in self.places.values():
            net.add_place(Place(p.id, [dot] * p.tokens))
        for t in self.transitions.values():
            net.add_transition(Transition(t.id))
            for p in t.inputs:
                net.add_input(p, t.id, Value(dot))
            for p in t.outputs:
                net.add_output(p, t.id, Value(dot))
        return net

    def to_dict(self) -> dict:
        """The net JSON of ``gozone net --json``."""
        return {"name": self.name, "query": self.query,
                "places": [p.to_dict() for p in self.places.values()],
                "transitions": [t.to_dict() for t in self.transitions.values()],
                "initial_action": None if self.initial_action is None
                else self.initial_action.to_dict(),
                "goal": self.goal, "abort": self.abort,
                "forbidden": sorted(self.forbidden), "variables": sorted(self.variables),
                "safety": dict(self.safety), "control_period": self.control_period}

    @classmethod
    def from_dict(cls, d: dict) -> "MissionNet":
        """The net back from :meth:`to_dict` (journals keep the net they ran)."""
        m = cls(d["name"], query=d.get("query", ""), goal=d.get("goal", "done"),
                abort=d.get("abort", "abort"), forbidden=set(d.get("forbidden", ())),
                variables=set(d.get("variables", ())), safety=dict(d.get("safety") or {}),
                control_period=float(d.get("control_period") or 0.0))
        if d.get("initial_action"):
            m.initial_action = action_from_dict(d["initial_action"])
        for p in d["places"]:
            m.add_place(NetPlace(p["id"], int(p["tokens"]), p.get("role", "step"),
                                 p.get("step"), p.get("source"), p.get("target"), p.get("lap"),
                                 p.get("cycle")))
        for t in d["transitions"]:
            lo, hi = t["interval"]
            hi = math.inf if hi is None else hi
            m.add_transition(NetTransition(
                t["id"], dict(t["inputs"]), dict(t["outputs"]), (float(lo), float(hi)),
                None if t.get("guard") is None else guard_from_dict(t["guard"]),
                None if t.get("action") is None else action_from_dict(t["action"]),
                t.get("role", "arrive"), int(t.get("step", 0)), t.get("fault")))
        return m

    def to_ptnet(self) -> PtNet:
        """The net as a P/T net whose annotations carry timing, guards and actions (PNML)."""
        net = PtNet(self.name, self.name, annotations={
            "gozone_net": 1, "query": self.query, "goal": self.goal, "abort": self.abort,
            "forbidden": sorted(self.forbidden), "variables": sorted(self.variables),
            "safety": dict(self.safety), "control_period": self.control_period,
            "initial_action": None if self.initial_action is None
            else self.initial_action.to_dict()})
        for p in self.places.values():
            d = p.to_dict()
            net.add_place(p.id, p.tokens, annotations={k: v for k, v in d.items()
                                                       if k not in ("id", "tokens")})
        for t in self.transitions.values():
            d = t.to_dict()
            net.add_transition(t.id, annotations={k: d[k] for k in
                                                  ("interval", "guard", "action", "role", "step",
                                                   "fault") if k in d})
            for p, w in t.inputs.items():
                net.add_arc(p, t.id, w)
            for p, w in t.outputs.items():
                net.add_arc(t.id, p, w)
        return net

    @classmethod
    def from_ptnet(cls, net: PtNet) -> "MissionNet":
        """Read back a net written by :meth:`to_ptnet` (e.g. from PNML).

        Raises
        ------
        ValueError
            If the P/T net carries no Go-Zone annotations.
        """
        a = net.annotations
        if not a.get("gozone_net"):
            raise ValueError("not a Go-Zone mission net (no gozone annotations)")
        try:
            m = cls._read_ptnet(net, a)
        except MissionNetError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise MissionNetError(f"net {net.id}: Go-Zone annotations that this program "
                                  f"cannot read ({type(exc).__name__}: {exc})") from None
        for t in net.transitions:
            for p, w in list(net.inputs(t).items()) + list(net.outputs(t).items()):
                if w != 1:
                    raise MissionNetError(f"net {net.id}: arc {p} - {t} has weight {w}; a "
                                          "mission net's arcs all have weight 1")
        m.check_marking()
        return m

    @classmethod
    def _read_ptnet(cls, net: PtNet, a: dict) -> "MissionNet":
        m = cls(net.id, query=a.get("query", ""), goal=a.get("goal", "done"),
                abort=a.get("abort", "abort"), forbidden=set(a.get("forbidden", ())),
                variables=set(a.get("variables", ())), safety=dict(a.get("safety") or {}),
                control_period=float(a.get("control_period") or 0.0))
        if not (math.isfinite(m.control_period) and m.control_period >= 0.0):
            raise MissionNetError(f"net {net.id}: control period {m.control_period!r} is not "
                                  "a number of seconds >= 0")
        if a.get("initial_action"):
            m.initial_action = action_from_dict(a["initial_action"])
        for p in net.places.values():
            pa = p.annotations
            m.add_place(NetPlace(p.id, p.tokens, pa.get("role", "step"), pa.get("step"),
                                 pa.get("source"), pa.get("target"), pa.get("lap"),
                                 pa.get("cycle")))
        for t in net.transitions.values():
            ta = t.annotations
            guard = None if ta.get("guard") is None else guard_from_dict(ta["guard"])
            action = None if ta.get("action") is None else action_from_dict(ta["action"])
            lo, hi = ta.get("interval", [0.0, None])
            hi = math.inf if hi is None else hi
            m.add_transition(NetTransition(t.id, net.inputs(t.id), net.outputs(t.id),
                                           (float(lo), float(hi)), guard, action,
                                           ta.get("role", "arrive"), int(ta.get("step", 0)),
                                           ta.get("fault")))
        return m

    def check_marking(self) -> None:
        """Check the initial marking is a mission's: one vehicle at one step.

        At most one token a place; exactly one step (or arming) place marked, or the goal
        alone (a plan with no step); never ``abort``. Clock places may hold their token.

        Raises
        ------
        MissionNetError
            Naming the first place that breaks the rule.
        """
        for p in self.places.values():
            if p.tokens > 1:
                raise MissionNetError(f"net {self.name}: place {p.id} holds {p.tokens} tokens; "
                                      "a mission net holds at most one token a place (one "
                                      "vehicle, one step at a time)")
        running = [p.id for p in self.places.values()
                   if p.tokens and p.role not in AUX_ROLES and p.role != "abort"]
        if self.abort in self.places and self.places[self.abort].tokens:
            raise MissionNetError(f"net {self.name}: the abort place {self.abort} is marked "
                                  "at the start")
        if len(running) != 1:
            raise MissionNetError(f"net {self.name}: a mission starts in exactly one step; "
                                  f"this net marks {len(running)}: "
                                  f"{', '.join(running) or 'none'}")

    def observed(self) -> "MissionNet":
        """The net as the supervisor runs it when observations come at most
        :attr:`control_period` apart: the one that validation proves and TINA is given.

        The supervisor decides a time-driven firing at its due time (in due order, before any
        later sensor event) but can act on it only at the next observation, within one period.
        So each transition with a time-driven guard (elapsed, measured duration, timeout,
        mission time; or no guard and a positive earliest time) outputs instead into a place
        ``<id>_pending`` (role ``pending``), which ``settle_<id>`` (``[0, P]``, role
        ``settle``) empties into its real outputs. Sensor-guarded transitions fire at an
        observation, and immediate ones (``[0, 0]``, no guard) at the one they were enabled
        at: neither waits. With a period of 0 the net is its own observed net; observing an
        observed net changes nothing.
        """
        period = self.control_period
        if not period > 0.0:
            return self
        out = MissionNet(self.name, forbidden=set(self.forbidden),
                         initial_action=self.initial_action, variables=set(self.variables),
                         query=self.query, goal=self.goal, abort=self.abort,
                         safety=dict(self.safety), control_period=period)
        for p in self.places.values():
            out.add_place(p)
        for t in self.transitions.values():
            waits = any(self.places[p].role == "pending" for p in t.outputs)  # observed already
            if waits or not (isinstance(t.guard, _TIMED_GUARDS)
                             or (t.guard is None and t.interval[0] > 0.0)):
                out.add_transition(t)
                continue
            pending = f"{t.id}_pending"
            out.add_place(NetPlace(pending, 0, "pending", t.step))
            out.add_transition(NetTransition(t.id, t.inputs, {pending: 1}, t.interval, t.guard,
                                             t.action, t.role, t.step, t.fault))
            out.add_transition(NetTransition(f"settle_{t.id}", {pending: 1}, dict(t.outputs),
                                             (0.0, period), None, None, "settle", t.step,
                                             None))
        return out

    def __repr__(self) -> str:
        return (f"MissionNet({self.name!r}, {len(self.places)} places, "
                f"{len(self.transitions)} transitions)")


def _expected(step: PlanStep, plan: Plan) -> float:
    """How long a step should take, for its timeout."""
    u = step.until
    if isinstance(u, Elapsed):
        return u.seconds
    if isinstance(u, ElapsedAs):
        for other in plan.steps:
            if (other.source, other.target) == u.source and not isinstance(other.until, ElapsedAs):
                return max(_expected(other, plan), MIN_EXPECTED)
        return max(u.default or step.cost, MIN_EXPECTED)
    return max(step.cost, MIN_EXPECTED)


def build_mission_net(plan: Plan, mission: Optional[Mission] = None, *,
                      speed: Optional[float] = None, hysteresis: Optional[float] = None,
                      confirm: Optional[int] = None,
                      timeout_factor: Optional[float] = None,
                      safety: Optional[Safety] = None,
                      sensors: tuple = ("echosounder", "compass"),
                      control_period: Optional[float] = None,
                      endurance: bool = True) -> MissionNet:
    """Build the mission net of ``plan``.

    Parameters
    ----------
    plan : Plan
        A plan from :meth:`reasoning.Reasoner.query`, or a hand-made one.
    mission : Mission, optional
        Gives the speed, the isobath detection settings, the timeout factor and the
        ``safety:`` block; the keyword arguments override it (and stand in for it when there
        is none; ``safety`` then defaults to :class:`~reasoning.mission.Safety`'s defaults).
    sensors : tuple of str
        The sensors whose loss is a fault in the net (``echosounder``, ``compass``): a
        supervisor may watch fewer of them, never more.
    control_period : float, optional
        The longest time between two observations (default: the mission's
        ``control_period``, else :data:`~reasoning.mission.DEFAULT_CONTROL_PERIOD`): a timed
        arrival fires within that long after it is due, and a measured duration (the
        interval of the ``elapsed_as`` steps that repeat it) may be that much longer.
    endurance : bool
        When ``safety.max_duration`` is None, give the net the default endurance budget:
        :data:`ENDURANCE_FACTOR` x the validated latest done time
        (:func:`petri.durations.latest_done`) rounded up to the second, noted ``"max_duration_default": true`` in
        :attr:`MissionNet.safety`; none when that time is unbounded (validation then reports
        the hang that makes it so). False: no endurance clock unless the mission sets one.

    Returns
    -------
    MissionNet

    Examples
    --------
    >>> from reasoning import load_mission, Reasoner
    >>> m = load_mission("examples/ty_colo.yaml")
    >>> with Reasoner(m) as r:
    ...     net = build_mission_net(r.query("reach c1"), m)
    >>> sorted(net.places)
    ['abort', 'done', 'endurance', 'overdue', 's1_a1_b1', 's2_b1_c1', 's2_b1_c1_arming', 's2_b1_c1_clock', 's2_b1_c1_late']
    >>> net.transitions["arrive_1"].interval, net.transitions["arrive_1"].action.heading
    ((60.0, 60.0), 0.0)
    >>> net.control_period, net.safety["max_duration"]   # 1.2 x (60.2 + 150) s, rounded up
    (0.2, 253.0)
    """
    period = control_period if control_period is not None else (
        mission.control_period if mission is not None else DEFAULT_CONTROL_PERIOD)
    if not (math.isfinite(period) and period >= 0.0):
        raise ValueError(f"control period must be a number of seconds >= 0, not {period!r}")
    if safety is None:
        safety = mission.safety if mission is not None else Safety()
    args = (plan, mission, speed, hysteresis, confirm, timeout_factor, sensors, period)
    net = _build(*args, safety)
    if safety.max_duration is not None or not endurance or not plan.steps:
        return net
    latest = latest_done(net)
    if latest is None:
        return net
    # whole seconds, never less: a budget finer than the net's own bounds would only make the
    # TINA export's time unit finer
    budget = float(math.ceil(ENDURANCE_FACTOR * latest - 1e-9))
    net = _build(*args, replace(safety, max_duration=budget))
    net.safety["max_duration_default"] = True
    return net


def _build(plan: Plan, mission: Optional[Mission], speed, hysteresis, confirm, timeout_factor,
           sensors: tuple, period: float, safety: Safety) -> MissionNet:
    """The net of ``plan`` for these settings (:func:`build_mission_net`'s work)."""
    speed = speed if speed is not None else (mission.speed if mission else 1.0)
    hysteresis = hysteresis if hysteresis is not None else (
        mission.detection.hysteresis if mission else 0.10)
    confirm = confirm if confirm is not None else (mission.detection.confirm if mission else 3)
    factor = timeout_factor if timeout_factor is not None else (
        mission.timeout_factor if mission else 3.0)
    for sensor in sensors:
        if sensor not in ("echosounder", "compass"):
            raise ValueError(f"unknown sensor {sensor!r} (echosounder, compass)")
    name = (mission.name if mission else "mission") + "_net"
    net = MissionNet(name, query=plan.query, safety=safety.to_dict(), control_period=period)
    steps = plan.steps
    width = len(str(len(steps)))
    avoid = set(plan.avoid)
    referenced = {s.until.source for s in steps if isinstance(s.until, ElapsedAs)}
    net.variables = {measure_name(k) for k in referenced}

    def num(i: int) -> str:
        return f"{i:0{width}d}"

    def entry(i: int, s: PlanStep) -> str:  # the place a step starts in
        base = f"s{num(i)}_{s.source}_{s.target}"
        return base + "_arming" if isinstance(s.until, Crosses) else base

    # Bounds of each step's measured duration (first run), for elapsed_as intervals.
    measured_bounds: dict[tuple[str, str], tuple[float, float]] = {}

    if not steps:
        net.add_place(NetPlace("done", 1, "done"))
        net.add_place(NetPlace("abort", 0, "abort"))
        net.initial_action = Finish()
        return net

    clocked = safety.max_duration is not None  # an endurance clock runs all mission long
    env = {"endurance": 1} if clocked else {}

    def entry_tokens(k: int, st: PlanStep) -> dict:
        base = f"s{num(k)}_{st.source}_{st.target}"
        if isinstance(st.until, Crosses):
            return {base + "_arming": 1, base + "_clock": 1}
        return {base: 1}

    starts = steps[0].source == plan.start
    if not starts:
        net.add_place(NetPlace("stranded_0", 1, "stranded", 0, plan.start, steps[0].source))
    first_tokens = entry_tokens(1, steps[0]) if starts else {}
    for i, s in enumerate(steps, 1):
        base = f"s{num(i)}_{s.source}_{s.target}"
        forbidden = s.target in avoid or (i > 1 and s.source in avoid)
        info = (i, s.source, s.target, s.lap, s.cycle)
        if isinstance(s.until, Crosses):
            net.add_place(NetPlace(base + "_arming", first_tokens.get(base + "_arming", 0),
                                   "arming", *info))
            net.add_place(NetPlace(base, 0, "step", *info))
            net.add_place(NetPlace(base + "_clock", first_tokens.get(base + "_clock", 0),
                                   "clock", *info))
            net.add_place(NetPlace(base + "_late", 0, "late", *info))
            if forbidden:
                net.forbidden.update({base + "_arming", base})
        else:
            net.add_place(NetPlace(base, first_tokens.get(base, 0), "step", *info))
            if forbidden:
                net.forbidden.add(base)
        if i < len(steps) and steps[i].source != s.target:
            net.add_place(NetPlace(f"stranded_{num(i)}", 0, "stranded", i, s.target,
                                   steps[i].source))
    net.add_place(NetPlace("done", 0, "done"))
    net.add_place(NetPlace("abort", 0, "abort"))
    if clocked:
        d = safety.max_duration
        net.add_place(NetPlace("endurance", 1, "endurance"))
        net.add_place(NetPlace("overdue", 0, "overdue"))
        net.add_transition(NetTransition("max_duration", {"endurance": 1}, {"overdue": 1},
                                         (d, d), MissionTime(d), None, "clock", 0))

    def add(tid, inputs, outputs, interval, guard, action, role, i, fault=None):
        net.add_transition(NetTransition(tid, inputs, outputs, interval, guard, action, role,
                                         i, fault))

    for i, s in enumerate(steps, 1):
        n = num(i)
        base = f"s{n}_{s.source}_{s.target}"
        expected = _expected(s, plan)
        t_out = s.timeout if s.timeout is not None else factor * expected
        key = (s.source, s.target)
        measure = measure_name(key) if key in referenced else None
        if i < len(steps):
            nxt = steps[i]
            after = (entry_tokens(i + 1, nxt) if nxt.source == s.target
                     else {f"stranded_{n}": 1})
            action: Action = Steer(nxt.heading, speed, measure)
        else:
            after, action = {"done": 1}, Finish(measure)
        final = env if i == len(steps) else {}
        u = s.until
        if isinstance(u, Crosses):
            # The step's clock (``_clock``) is untouched by the arming, so the timeout counts
            # from the step's start, arming included; ``_late`` holds the expired clock until
            # the token, wherever it is, goes to abort.
            arming, clock, late = base + "_arming", base + "_clock", base + "_late"
            near = NearSide(u.depth, u.going, hysteresis, confirm)
            add(f"arm_{n}", {arming: 1}, {base: 1}, (0.0, math.inf), near, None, "arm", i)
            add(f"arrive_{n}", {base: 1, clock: 1, **final}, after, (0.0, math.inf),
                IsobathCrossing(u.depth, u.going, hysteresis, confirm), action, "arrive", i)
            add(f"clock_{n}", {clock: 1}, {late: 1}, (t_out, t_out), Timeout(t_out), None,
                "timeout", i)
            add(f"timeout_{n}_arming", {arming: 1, late: 1, **env}, {"abort": 1}, (0.0, 0.0),
                None, SafeAbort(), "timeout", i)
            add(f"timeout_{n}", {base: 1, late: 1, **env}, {"abort": 1}, (0.0, 0.0), None,
                SafeAbort(), "timeout", i)
            for place, tag in ((arming, "_arming"), (base, "")):
                _add_faults(add, f"fault_{n}{tag}", {place: 1, clock: 1}, env, i, safety,
                            sensors, confirm, late={place: 1, late: 1})
            bounds = (0.0, t_out)
        else:
            if isinstance(u, Elapsed):
                guard: Guard = AfterElapsed(u.seconds)
                interval = (u.seconds, u.seconds)
            else:
                guard = AfterMeasured(u.source, u.default)
                if u.source in measured_bounds:
                    interval = measured_bounds[u.source]
                elif u.default is not None:
                    interval = (u.default, u.default)
                else:  # read before it is set: validation reports it; any time may do
                    interval = (0.0, t_out)
            add(f"arrive_{n}", {base: 1, **final}, after, interval, guard, action, "arrive", i)
            add(f"timeout_{n}", {base: 1, **env}, {"abort": 1}, (t_out, t_out), Timeout(t_out),
                SafeAbort(), "timeout", i)
            _add_faults(add, f"fault_{n}", {base: 1}, env, i, safety, sensors, confirm)
            # the arrival takes effect at the next observation: up to a period later
            bounds = (interval[0], min(interval[1], t_out) + period)
        if key not in measured_bounds:
            measured_bounds[key] = bounds

    first = steps[0]
    net.initial_action = Steer(first.heading, speed)
    return net


def _add_faults(add, head: str, inputs: dict, env: dict, step: int, safety: Safety,
                sensors: tuple, confirm: int, late: Optional[dict] = None) -> None:
    """The fault exits of one step place (``inputs``: it and the step's clock): each leads to
    ``abort`` with the safe action and takes every token of the step along (the endurance
    clock ``env`` too), so that nothing is left to fire after it."""
    for s in sensors:
        add(f"{head}_{s}_lost", {**inputs, **env}, {"abort": 1}, (0.0, math.inf),
            SensorLost(s, safety.sensor_timeout), SafeAbort(), "fault", step, f"{s}_lost")
    add(f"{head}_shallow", {**inputs, **env}, {"abort": 1}, (0.0, math.inf),
        Shallow(safety.min_depth, confirm), SafeAbort(), "fault", step, "shallow")
    if safety.max_duration is not None:  # the endurance clock ran out: leave at once
        add(f"{head}_max_duration", {**inputs, "overdue": 1}, {"abort": 1}, (0.0, 0.0), None,
            SafeAbort(), "fault", step, "max_duration")
        if late is not None:  # the step's own clock ran out at the same instant
            add(f"{head}_max_duration_late", {**late, "overdue": 1}, {"abort": 1}, (0.0, 0.0),
                None, SafeAbort(), "fault", step, "max_duration")
