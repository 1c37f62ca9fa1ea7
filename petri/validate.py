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

import heapq
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Optional

from .explore import explore
from .guards import AfterMeasured
from .mission_net import MissionNet
from .ptnet import PtNet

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
                "max_states": self.max_states, "limit": getattr(self, "limit", None)}

    def text(self) -> str:
        """The short report a person reads at a glance."""
        verdict = {"ok": "SOUND", "defects": f"{len(self.defects)} DEFECT(S)",
                   "incomplete": f"INCOMPLETE ({getattr(self, 'limit', None) or f'stopped at {self.max_states} states'}"
                                 "; what follows is only what was seen)"}[self.status]
        lines = [f"{self.net}: {verdict}",
                 f"  states {self.states}, edges {self.edges}, deadlocks {self.deadlocks}, "
                 f"safe {_yes_no(self.safe)}, bound {self.bound}"]
        if self.kind == "mission":
            lines.append(f"  done reachable: {'yes' if self.goal_reachable else 'NO'}; "
                         f"avoided zones reachable: "
                         f"{', '.join(self.forbidden_reachable) or 'none'}")
            if self.duration is not None:
                hi = self.duration["max"]
                lines.append(f"  mission duration: {self.duration['min']:.1f} s to "
                             + ("unbounded" if hi is None else f"{hi:.1f} s"))
        if self.dead_transitions:
            shown = self.dead_transitions[:8]
            more = len(self.dead_transitions) - len(shown)
            lines.append(f"  never fired: {' '.join(shown)}" + (f" (+{more} more)" if more else ""))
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
        return validate_mission(net, max_states)
    if net.annotations.get("gozone_net"):
        return validate_mission(MissionNet.from_ptnet(net), max_states)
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


def validate_mission(net: MissionNet, max_states: Optional[int] = None) -> Report:
    """Explore a mission net with its intervals, guards and measured durations.

    Parameters
    ----------
    net : MissionNet
    max_states : int, optional
        Stop after this many states (the report is then ``incomplete``).

    Raises
    ------
    ValueError
        If the initial marking does not hold exactly one token (every mission net built from
        a plan does).
    """
    marked = [p.id for p in net.places.values() for _ in range(p.tokens)]
    if len(marked) != 1:
        raise ValueError(f"a mission net starts with one token; this one has {len(marked)}")
    out: dict[str, list] = {p: [] for p in net.places}
    for t in net.transitions.values():
        if len(t.inputs) != 1 or any(w != 1 for w in t.inputs.values()) or \
                sum(t.outputs.values()) != 1:
            raise ValueError(f"transition {t.id}: a mission net moves one token at a time")
        out[next(iter(t.inputs))].append(t)

    defects: list[Defect] = []
    for t in net.transitions.values():
        lo, hi = t.interval
        if lo > hi:
            defects.append(Defect("empty_interval", f"transition {t.id}: earliest {lo:g} s is "
                                                    f"after latest {hi:g} s; it can never fire"))

    start = (marked[0], frozenset())
    index = {start: 0}
    states = [start]
    parent: list[Optional[tuple[int, str]]] = [None]
    succ: list[list[tuple[int, float, float]]] = []
    fired: set[str] = set()
    edges = 0
    deadlock_states: list[int] = []
    unset_reported: set[str] = set()
    complete = True
    queue = deque([0])
    while queue:
        s = queue.popleft()
        place, measured = states[s]
        moves = []
        candidates = []
        for t in out[place]:
            lo, hi = t.interval
            if lo > hi:
                continue
            g = t.guard
            if isinstance(g, AfterMeasured) and g.variable not in measured and g.default is None:
                if t.id not in unset_reported:
                    unset_reported.add(t.id)
                    defects.append(Defect(
                        "unset_duration", f"{t.id} waits as long as {g.source[0]} -> "
                                          f"{g.source[1]} took, but that step has not run yet "
                                          "(and there is no default)", _trace_of(parent, s)))
                continue
            candidates.append(t)
        deadline = min((t.interval[1] for t in candidates if getattr(t.guard, "urgent", False)),
                       default=math.inf)
        for t in candidates:
            lo, hi = t.interval
            if lo > deadline:
                continue
            target = next(iter(t.outputs))
            m = measured
            measure = getattr(t.action, "measure", None)
            if measure:
                m = measured | {measure}
            key = (target, m)
            if key not in index:
                if max_states is not None and len(states) >= max_states:
                    complete = False
                    continue
                index[key] = len(states)
                states.append(key)
                parent.append((s, t.id))
                queue.append(index[key])
            moves.append((index[key], lo, min(hi, deadline)))
            fired.add(t.id)
            edges += 1
        succ.append(moves)
        if not moves and net.places[place].role not in ("done", "abort"):
            deadlock_states.append(s)
    while len(succ) < len(states):  # states left unexpanded when max_states was hit
        succ.append([])

    deadlock_trace = _trace_of(parent, deadlock_states[0]) if deadlock_states else None
    deadlock_marking = {states[deadlock_states[0]][0]: 1} if deadlock_states else None
    for s in deadlock_states[:1]:
        defects.append(Defect("deadlock", f"{len(deadlock_states)} state(s) where nothing can "
                                          f"fire before done; the first at "
                                          f"{states[s][0]}", deadlock_trace))
    goal_states = [i for i, (p, _) in enumerate(states) if p == net.goal]
    goal = bool(goal_states)
    if not goal and complete:
        defects.append(Defect("goal_unreachable", "no run of the net reaches done"))
    forbidden = sorted({p for p, _ in states if p in net.forbidden})
    for p in forbidden[:1]:
        first = next(i for i, (q, _) in enumerate(states) if q == p)
        defects.append(Defect("forbidden_reachable",
                              f"place {p} (an avoided zone) can be marked", _trace_of(parent, first)))
    duration = _duration(succ, set(goal_states)) if goal else None
    dead = [t for t in net.transitions if t not in fired]
    return Report("mission", len(states), edges, len(deadlock_states), deadlock_trace,
                  deadlock_marking, True, 1, dead, complete, goal, forbidden, duration,
                  defects, max_states, net.name)


def _trace_of(parent, s: int) -> list:
    trace = []
    while parent[s] is not None:
        s, t = parent[s]
        trace.append(t)
    return trace[::-1]


def _duration(succ, goals: set) -> dict:
    """Least and greatest total time from state 0 to a goal state (max None: unbounded, when
    a cycle lies on the way)."""
    n = len(succ)
    best = [math.inf] * n  # least time from the start, Dijkstra over the earliest dates
    best[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, s = heapq.heappop(heap)
        if d > best[s]:
            continue
        for v, a, _ in succ[s]:
            if d + a < best[v]:
                best[v] = d + a
                heapq.heappush(heap, (d + a, v))
    least = min((best[g] for g in goals), default=math.inf)
    # Greatest: longest path to a goal over the states that reach one; a cycle among them
    # makes it unbounded. Iterative DFS gives children before parents.
    order, mark, cyclic = [], [0] * n, False
    stack = [(0, 0)]
    mark[0] = 1
    while stack:
        s, k = stack.pop()
        if k < len(succ[s]):
            stack.append((s, k + 1))
            v = succ[s][k][0]
            if mark[v] == 0:
                mark[v] = 1
                stack.append((v, 0))
            elif mark[v] == 1:
                cyclic = True
        else:
            mark[s] = 2
            order.append(s)
    longest = [-math.inf] * n
    for s in order:
        if s in goals:
            longest[s] = 0.0
        for v, _, b in succ[s]:
            if longest[v] > -math.inf:
                longest[s] = max(longest[s], b + longest[v])
    greatest = None if cyclic or longest[0] in (math.inf, -math.inf) else longest[0]
    return {"min": None if math.isinf(least) else least, "max": greatest}
