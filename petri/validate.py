"""Validation: prove a mission net sound before launch, or analyse any P/T net.

:func:`validate_mission` explores a :class:`~petri.mission_net.MissionNet` with its timing:
its states are (marked place, measured durations known), and from each state a transition may
fire first when its interval's start comes no later than the deadline of every *urgent*
transition enabled beside it (time-driven guards: elapsed, measured duration, timeout). Guards
on the echosounder are the environment's choice: they may become true anywhere inside their
interval, or never. Each firing's possible dates give the mission's duration bounds.

Defects of a mission net (the report's ``defects``):

- ``deadlock`` — a state other than ``done``/``abort`` where nothing can fire;
- ``goal_unreachable`` — no run reaches ``done``;
- ``forbidden_reachable`` — a place standing for an avoided zone can be marked;
- ``unset_duration`` — an ``elapsed_as`` guard is enabled before the step it names has run, and
  it has no default;
- ``empty_interval`` — a transition whose earliest time is after its latest.

:func:`validate_ptnet` analyses a plain P/T net (PNML from any editor, the Model Checking
Contest) with :func:`petri.explore.explore`; there the only defect is a deadlock.

Both return a :class:`Report` whose :meth:`~Report.to_dict` is the validation JSON.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from .explore import explore
from .guards import AfterMeasured
from .mission_net import AUX_ROLES, MissionNet
from .ptnet import PtNet
from .durations import done_bounds, time_net
from .stateclass import explore_classes

__all__ = ["Report", "Defect", "validate_mission", "validate_ptnet", "validate_net"]


@dataclass(frozen=True)
class Defect:
    kind: str
    message: str
    trace: Optional[list] = None

    def to_dict(self) -> dict:
        return {"kind": self.kind, "message": self.message, "trace": self.trace}


@dataclass
class Report:
    """The outcome of a validation.

    ``status`` is ``ok`` (sound), ``defects`` or ``incomplete`` (``max_states`` reached);
    ``deadlocks`` counts the dead states, ``deadlock_trace`` fires from the initial marking to
    the first one (breadth-first, so a shortest one).
    """

    kind: str  # "mission" or "pt"
    states: int
    edges: int
    deadlocks: int
    deadlock_trace: Optional[list]
    deadlock_marking: Optional[dict]
    safe: bool
    bound: int
    dead_transitions: list
    complete: bool = True
    goal_reachable: Optional[bool] = None
    forbidden_reachable: list = field(default_factory=list)
    duration: Optional[dict] = None
    defects: list = field(default_factory=list)
    max_states: Optional[int] = None
    net: str = ""
    hangs: list = field(default_factory=list)
    limit: Optional[str] = None
    budget_transitions: list = field(default_factory=list)  # the default endurance budget
    budget_cuts: Optional[float] = None  # the mission's own max_duration, when it can fire
    # The proof in the world (petri.world): its JSON and its line; None: no bathymetry.
    world: Optional[dict] = None
    world_text: Optional[str] = None

    @property
    def status(self) -> str:
        if not self.complete:
            return "incomplete"
        return "defects" if self.defects else "ok"

    def to_dict(self) -> dict:
        return {"status": self.status, "kind": self.kind, "net": self.net,
                "states": self.states, "edges": self.edges, "deadlocks": self.deadlocks,
                "deadlock_trace": self.deadlock_trace, "deadlock_marking": self.deadlock_marking,
                "safe": self.safe, "bound": self.bound, "goal_reachable": self.goal_reachable,
                "forbidden_reachable": list(self.forbidden_reachable),
                "dead_transitions": (None if self.dead_transitions is None
                                     else list(self.dead_transitions)),
                "duration": self.duration,
                "defects": [d.to_dict() for d in self.defects], "complete": self.complete,
                "max_states": self.max_states, "limit": getattr(self, "limit", None),
                "hangs": list(self.hangs), **self._world_dict()}

    def _world_dict(self) -> dict:
        if self.kind != "mission":
            return {}
        return {"world": self.world if self.world is not None else
                {"status": "unknown", "assumptions": None, "steps": [],
                 "reason": "no bathymetry: the proof covers the net alone"}}

    def text(self) -> str:
        """The short report a person reads at a glance."""
        verdict = {"ok": "SOUND", "defects": f"{len(self.defects)} DEFECT(S)",
                   "incomplete": f"INCOMPLETE ({getattr(self, 'limit', None) or f'stopped at {self.max_states} states'}"
                                 "; what follows is only what was seen)"}[self.status]
        if self.kind == "mission" and self.status == "ok" and self.world is None:
            verdict += " (the net alone: no bathymetry, the world is unknown)"
        lines = [f"{self.net}: {verdict}",
                 f"  states {self.states}, edges {self.edges}, deadlocks {self.deadlocks}, "
                 f"safe {_yes_no(self.safe)}, bound {self.bound}"]
        if self.kind == "mission":
            reach = {True: "yes", False: "NO", None: "not seen"}[self.goal_reachable]
            lines.append(f"  done reachable: {reach}; "
                         f"avoided zones reachable: "
                         f"{', '.join(self.forbidden_reachable) or 'none'}")
            if self.duration is not None:
                hi = self.duration["max"]
                outer = "" if self.duration.get("exact", True) else (
                    " (outer bounds: see petri/durations.py)")
                lines.append(f"  mission duration: {self.duration['min']:.1f} s to "
                             + ("unbounded" if hi is None else f"{hi:.1f} s") + outer)
            if self.budget_cuts is not None:
                lines.append(f"  note: max_duration {self.budget_cuts:g} s can end a run in "
                             "abort (it fires in the proof): the bounds are those of the runs "
                             "it lets finish")
        if self.world_text is not None:
            lines.append("  world: " + self.world_text)
        if self.dead_transitions is None:
            lines.append("  can never fire: unknown (the search was cut short)")
        elif self.dead_transitions:
            # The default endurance budget is beyond every run by construction: counted, not
            # listed, so that the text shows what the mission's own design leaves unused.
            budget = set(getattr(self, "budget_transitions", ()))
            listed = [t for t in self.dead_transitions if t not in budget]
            shown = listed[:8]
            more = len(listed) - len(shown)
            spare = len(self.dead_transitions) - len(listed)
            text = " ".join(shown) + (f" (+{more} more)" if more else "")
            if spare:
                text += ("; " if text else "") + (f"the default max_duration's {spare} "
                                                  "transitions (it is 1.2 x the latest done)")
            lines.append(f"  can never fire: {text}")
        for d in self.defects:
            lines.append(f"  defect: {d.message}")
            if d.trace is not None:
                lines.append(f"    trace: {' '.join(d.trace) if d.trace else '(initial state)'}")
        if self.kind == "pt" and self.deadlock_trace is not None and not self.defects:
            lines.append(f"  first deadlock after: {' '.join(self.deadlock_trace)}")
        return "\n".join(lines)


def validate_net(net, max_states: Optional[int] = None, **limits) -> Report:
    """Validate a :class:`MissionNet`, or a :class:`PtNet` (a mission net when it carries
    Go-Zone annotations, e.g. read back from our own PNML). ``limits`` (``max_memory``) go
    to the exploration."""
    if isinstance(net, MissionNet):
        return validate_mission(net, max_states, **limits)
    if net.annotations.get("gozone_net"):
        return validate_mission(MissionNet.from_ptnet(net), max_states, **limits)
    return validate_ptnet(net, max_states, **limits)


def validate_ptnet(net: PtNet, max_states: Optional[int] = None, *,
                   max_memory: Optional[int] = None) -> Report:
    """Reachability analysis of a plain P/T net; a deadlock is its only defect.

    A truncated exploration (``max_states`` or ``max_memory`` reached) claims only what it
    saw: the dead markings it stored are real deadlocks, but ``safe`` and
    ``dead_transitions`` are unknown (None), and no deadlock does not mean none exists.
    """
    r = explore(net, max_states, max_memory=max_memory)
    defects = []
    if r.deadlocks:
        defects.append(Defect("deadlock", f"{r.deadlocks} dead marking(s); the first: "
                                          f"{_marking_text(r.deadlock_marking)}",
                              r.deadlock_trace))
    complete = r.complete
    report = Report("pt", r.states, r.edges, r.deadlocks, r.deadlock_trace, r.deadlock_marking,
                    r.safe if complete else None, r.bound,
                    list(r.dead_transitions) if complete else None, complete,
                    defects=defects, max_states=max_states, net=net.id)
    report.limit = None if complete else r.limit_text()
    return report


def _yes_no(flag: Optional[bool]) -> str:
    return "unknown" if flag is None else "yes" if flag else "no"


def _marking_text(marking: Optional[dict]) -> str:
    if not marking:
        return "(empty)"
    return ", ".join(p if n == 1 else f"{p}*{n}" for p, n in marking.items())


def _fault_gaps(net: MissionNet) -> list:
    """(place, fault) pairs: a step place with no exit to abort for that fault."""
    kinds = {t.fault for t in net.transitions.values() if t.fault}
    kinds |= {"echosounder_lost", "shallow"}
    if (net.safety or {}).get("max_duration") is not None:
        kinds.add("max_duration")
    gaps = []
    for p in net.places.values():
        if p.role not in ("step", "arming"):
            continue
        have = {t.fault for t in net.transitions.values()
                if p.id in t.inputs and t.fault and net.abort in t.outputs}
        gaps += [(p.id, k) for k in sorted(kinds - have)]
    return gaps


def validate_mission(net: MissionNet, max_states: Optional[int] = None, *,
                     max_memory: Optional[int] = None, **_explorer_limits) -> Report:
    """Prove a mission net: the state class graph of its time Petri net
    (:mod:`petri.stateclass`), the semantics the supervisor runs.

    Sensor guards (isobath, near side, sensor lost, shallow) are the environment's choice:
    anywhere inside their interval, or never; time-driven ones fire inside theirs. An
    ``elapsed_as`` guard whose duration is not measured yet and has no default cannot fire
    (nor can it in the supervisor). The duration bounds are the exact earliest and latest
    dates of a firing that marks ``done`` (``max`` None: unbounded, when time can pass for
    ever, or a cycle lies, on a path to ``done``).

    Parameters
    ----------
    net : MissionNet
    max_states : int, optional
        Stop after this many state classes (the report is then ``incomplete``: it claims no
        deadlock, safety, hang or never-fired verdict it did not see).
    max_memory : int, optional (keyword)
        A memory budget in bytes: the search stops (``incomplete``) before the classes it
        keeps would take more, at an estimated size per class (its marking and its firing
        domain's matrix). Other keywords (the P/T explorer's limits) are accepted and
        have no meaning here.
    """
    defects: list[Defect] = []
    for t in net.transitions.values():
        lo, hi = t.interval
        if lo > hi:
            defects.append(Defect("empty_interval", f"transition {t.id}: earliest {lo:g} s is "
                                                    f"after latest {hi:g} s; it can never fire"))
    if defects:  # the net is not a time Petri net: nothing else can be said
        return Report("mission", 0, 0, 0, None, None, None, 0, None, True, None, [], None,
                      defects, max_states, net.name)
    given = net
    net = net.observed()  # as the supervisor runs it, one observation every control period
    tnet, trs, at, hooks = time_net(net)
    limit_text = None
    if max_memory is not None:
        per_class = _class_bytes(net)
        budget = max(1, int(max_memory // per_class))
        if max_states is None or budget < max_states:
            max_states = budget
            limit_text = (f"memory budget {max_memory / 2**20:.3g} MiB reached "
                          f"(about {per_class} bytes a state class)")
    g = explore_classes(tnet, max_states=max_states, **hooks)
    complete = g.complete
    places = tnet.places
    goal_i, abort_i = at[net.goal], at[net.abort]
    edges = sum(len(e) for e in g.succ)

    # unset durations: a guard waiting on a duration no firing has measured
    reported: set[str] = set()
    waiting = [(x, t) for x, t in enumerate(trs)
               if isinstance(t.guard, AfterMeasured) and t.guard.default is None]
    for k, (m, data, en, _) in enumerate(g.classes):
        for x, t in waiting:
            g_ = t.guard
            if (x not in en
                    and g_.variable not in data and x not in reported and tnet.enabled(m, x)):
                reported.add(x)
                defects.append(Defect(
                    "unset_duration", f"{t.id} waits as long as {g_.source[0]} -> "
                                      f"{g_.source[1]} took, but that step has not run yet "
                                      "(and there is no default)", g.trace(k)))

    ends = hooks["terminal"]
    dead = [k for k, (m, _, en, _) in enumerate(g.classes)
            if g.expanded[k] and not en and not ends(m)]
    deadlock_trace = g.trace(dead[0]) if dead else None
    deadlock_marking = None
    if dead:
        m = g.classes[dead[0]][0]
        deadlock_marking = {places[i]: n for i, n in enumerate(m) if n}
        main = [p for p in deadlock_marking if net.places[p].role not in AUX_ROLES]
        defects.append(Defect("deadlock", f"{len(dead)} state class(es) where nothing can "
                                          f"fire before done; the first at "
                                          f"{', '.join(main or deadlock_marking)}",
                              deadlock_trace))
    hang_places: list[str] = []
    for k, (m, _, en, _) in enumerate(g.classes):
        if g.expanded[k] and en and not ends(m) and g.time_can_diverge(k):
            for i, n in enumerate(m):
                p = places[i]
                if n and net.places[p].role not in AUX_ROLES and p not in hang_places:
                    hang_places.append(p)
                    defects.append(Defect(
                        "hang", f"place {p} can only be left on a sensor event (no timeout "
                                "fires there): the vehicle could wait there for ever",
                        g.trace(k)))
    for p, kind in _fault_gaps(net):
        defects.append(Defect("fault_not_handled", f"place {p}: a {kind.replace('_', ' ')} "
                                                   "fault does not lead to abort"))
    goal_classes = [k for k, c in enumerate(g.classes) if c[0][goal_i]]
    goal = True if goal_classes else (False if complete else None)
    bounds = None
    if goal and complete:
        bounds = done_bounds(net, tnet, trs, hooks, g,
                             max_states=None if max_states is None else 20 * max_states)
        if bounds is not None and not bounds.reachable:
            goal = False
            defects.append(Defect("goal_unreachable", "no run of the net reaches done once "
                                                      "each elapsed_as step lasts what its "
                                                      "measured step took"))
    if goal is False and not any(d.kind == "goal_unreachable" for d in defects):
        defects.append(Defect("goal_unreachable", "no run of the net reaches done"))
    banned = [at[p] for p in net.forbidden if p in at]
    forbidden = sorted({places[i] for m, *_ in g.classes for i in banned if m[i]})
    for p in forbidden[:1]:
        first = next(k for k, c in enumerate(g.classes) if c[0][at[p]])
        defects.append(Defect("forbidden_reachable",
                              f"place {p} (an avoided zone) can be marked", g.trace(first)))
    bound = max((max(m) for m, *_ in g.classes), default=0)
    duration = None
    if goal and bounds is not None:
        duration = {"min": bounds.earliest,
                    "max": None if bounds.latest == math.inf else bounds.latest}
        if not bounds.exact:  # outer bounds (petri.durations.DoneBounds)
            duration["exact"] = False
    fired = {trs[t].id for t in g.fired}
    report = Report("mission", len(g.classes), edges, len(dead), deadlock_trace,
                    deadlock_marking, (bound <= 1) if complete else None, bound,
                    [t for t in given.transitions if t not in fired] if complete else None,
                    complete, goal, forbidden, duration, defects, max_states, net.name)
    report.hangs = hang_places
    if (net.safety or {}).get("max_duration_default"):
        report.budget_transitions = [t.id for t in given.transitions.values()
                                     if t.fault == "max_duration" or t.id == "max_duration"]
    elif complete and "max_duration" in given.transitions and "max_duration" in fired:
        report.budget_cuts = given.transitions["max_duration"].interval[0]
    if not complete:
        report.limit = limit_text or f"stopped at {max_states} state classes"
    return report


def _class_bytes(net: MissionNet) -> int:
    """An estimate of one state class's memory: the marking, the enabled tuple and the square
    firing domain of the most transitions a step place enables at once (ints, tuples, the
    index entry). The endurance clock's places feed every step's exits but only those of the
    marked step are enabled: they count for the one ``max_duration`` transition."""
    out: dict[str, int] = {}
    for t in net.transitions.values():
        for p in t.inputs:
            if net.places[p].role not in ("endurance", "overdue"):
                out[p] = out.get(p, 0) + 1
    n = 2 * max(out.values(), default=1) + 3
    return 200 + 8 * len(net.places) + (n + 1) * (n + 1) * 36 + 64 * n
