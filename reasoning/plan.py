"""A plan: the ordered steps that answer a query, each a heading held until an arrival condition.

:meth:`Plan.to_dict` gives the plan JSON of DESIGN section 5; :meth:`Plan.table` the table a
person reads.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional

from .mission import Crosses, Elapsed, ElapsedAs, Until, until_to_dict

__all__ = ["PlanStep", "Plan", "format_until", "until_from_dict"]


@dataclass(frozen=True)
class PlanStep:
    """One step of a plan: a mission step (leg or transition) in the context of the query.

    ``lap`` is the lap number inside a ``loop``/``survey`` goal (1-based), None on the way to
    it; ``goal`` the 1-based index of the query goal the step serves.
    """

    source: str
    target: str
    kind: str
    cycle: Optional[str]
    heading: float
    until: Until
    cost: float
    lap: Optional[int] = None
    goal: int = 1
    timeout: Optional[float] = None
    step: int = -1  # index of the mission step
    capped: bool = False  # the timeout was shortened by the bathymetry (petri.world)

    def to_dict(self) -> dict:
        d = {"from": self.source, "to": self.target, "kind": self.kind, "cycle": self.cycle,
             "lap": self.lap, "heading": self.heading, "until": until_to_dict(self.until),
             "cost": self.cost, "goal": self.goal}
        if self.timeout is not None:
            d["timeout"] = self.timeout
        if self.capped:
            d["capped"] = True
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "PlanStep":
        """The step back from its JSON form (hand-made plans, tests)."""
        return cls(d["from"], d["to"], d["kind"], d.get("cycle"), float(d["heading"]),
                   until_from_dict(d["until"]), float(d["cost"]), d.get("lap"),
                   int(d.get("goal", 1)), d.get("timeout"), int(d.get("step", -1)),
                   bool(d.get("capped", False)))


@dataclass(frozen=True)
class Plan:
    """The answer to a query.

    ``route`` is ``start`` followed by each step's ``target``; ``optimal`` is false when a
    heuristic ordered more items than the exact search handles. ``notes`` say what was
    skipped or approximated (cycles a ``survey all`` left out, a heuristic order).
    """

    query: str
    start: str
    steps: tuple[PlanStep, ...]
    optimal: bool = True
    avoid: tuple[str, ...] = ()  # zones the route must never enter (sorted)
    notes: tuple[str, ...] = field(default=())

    @property
    def cost(self) -> float:
        return sum(s.cost for s in self.steps)

    @property
    def route(self) -> list[str]:
        return [self.start] + [s.target for s in self.steps]

    def to_dict(self) -> dict:
        """The plan JSON (DESIGN section 5)."""
        return {"status": "ok", "query": self.query, "start": self.start,
                "optimal": self.optimal, "cost": round(self.cost, 9), "route": self.route,
                "avoid": list(self.avoid), "notes": list(self.notes),
                "steps": [s.to_dict() for s in self.steps]}

    @classmethod
    def from_dict(cls, d: dict) -> "Plan":
        """A plan back from its JSON form; ``cost`` and ``route`` are recomputed."""
        return cls(d["query"], d["start"], tuple(PlanStep.from_dict(s) for s in d["steps"]),
                   bool(d.get("optimal", True)), tuple(d.get("avoid", ())),
                   tuple(d.get("notes", ())))

    def with_timeouts(self, timeouts) -> "Plan":
        """The same plan with each step's ``timeout`` (and ``capped``) set: ``timeouts`` holds
        one ``(seconds, capped)`` pair a step, in order (:func:`petri.world.plan_timeouts`)."""
        timeouts = list(timeouts)
        if len(timeouts) != len(self.steps):
            raise ValueError(f"{len(timeouts)} timeouts for {len(self.steps)} steps")
        steps = tuple(replace(s, timeout=float(t), capped=bool(c))
                      for s, (t, c) in zip(self.steps, timeouts))
        return replace(self, steps=steps)

    def table(self) -> str:
        """A readable table of the steps (the timeout column when the steps carry one)."""
        head = ["#", "from", "to", "kind", "cycle", "lap", "heading", "until", "est. s"]
        timed = any(s.timeout is not None for s in self.steps)
        if timed:
            head.append("timeout s")
        rows = []
        for i, s in enumerate(self.steps, 1):
            rows.append([str(i), s.source, s.target, s.kind, s.cycle or "-",
                         "-" if s.lap is None else str(s.lap), f"{s.heading:.1f}",
                         format_until(s.until), f"{s.cost:.1f}"])
            if timed:
                rows[-1].append("-" if s.timeout is None
                                else f"{s.timeout:.1f}" + (" capped" if s.capped else ""))
        widths = [max(len(r[k]) for r in [head] + rows) for k in range(len(head))]
        right = {0, 5, 6, 8, 9}

        def line(r):
            return "  ".join(c.rjust(w) if k in right else c.ljust(w)
                             for k, (c, w) in enumerate(zip(r, widths))).rstrip()

        out = [f"plan for: {self.query}",
               f"start {self.start}, {len(self.steps)} steps, estimated {self.cost:.1f} s"
               + ("" if self.optimal else " (heuristic order: not proven optimal)"), ""]
        if rows:
            out += [line(head), line(["-" * w for w in widths])] + [line(r) for r in rows]
            # the cost the planner minimises, not what the vehicle will take: a leg ends on
            # its isobath or its time, whatever the straight distance
            out.append("")
            out.append("est. s: the planner's cost (zone-to-zone distance / speed, or the step's "
                       "cost:), not the leg's duration")
        else:
            out.append("(already there: no step to take)")
        out.append("")
        out.append("route: " + " ".join(self.route))
        out += [f"note: {n}" for n in self.notes]
        return "\n".join(out)


def until_from_dict(d: dict) -> Until:
    """The inverse of :func:`reasoning.mission.until_to_dict`."""
    if "elapsed" in d:
        return Elapsed(float(d["elapsed"]))
    if "elapsed_as" in d:
        a, b = d["elapsed_as"]
        default = d.get("default")
        return ElapsedAs((a, b), None if default is None else float(default))
    return Crosses(float(d["crosses"]), d.get("going"))


def format_until(until: Until) -> str:
    """A short human form of an arrival condition.

    >>> from reasoning.mission import Crosses, ElapsedAs
    >>> format_until(Crosses(1.5, "deeper")), format_until(ElapsedAs(("b1", "c1")))
    ('to the 1.5 m isobath, going deeper', 'as long as b1->c1')
    """
    d = until_to_dict(until)
    if "elapsed" in d:
        return f"{d['elapsed']:g} s"
    if "elapsed_as" in d:
        a, b = d["elapsed_as"]
        extra = f" (else {d['default']:g} s)" if "default" in d else ""
        return f"as long as {a}->{b}{extra}"
    # "isobath 1.5 m deeper" read as "1.5 m deeper than now": name the isobath, then the way
    return f"to the {d['crosses']:g} m isobath" + (f", going {d['going']}" if "going" in d
                                                    else "")
