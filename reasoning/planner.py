"""Answer queries: resolve a parsed query against a mission and plan it with the Prolog engine.

A query is a chain of goals. Each goal becomes one or more *layers*: a set of zones where the
vehicle may be once that part of the goal is done (one zone for ``reach a1``, the zones of a
cycle for ``reach cycle C`` or ``loop C``), plus the cost spent there (the laps of a loop).
``visit`` and ``survey`` goals make *free blocks*: layers whose order is for the planner to
choose. The planner minimises the total cost of the whole chain with one dynamic programme
over these layers: exact for up to :data:`EXACT_LIMIT` items in a free block (Held-Karp over
subsets), a stated heuristic beyond (:mod:`reasoning.ordering`: nearest neighbour, then 2-opt
and Or-opt moves; the plan then says ``optimal: false`` and its ``notes`` say so).

A plan is at most ``max_steps`` steps long (:data:`~reasoning.limits.DEFAULT_MAX_STEPS` by
default): the legs the laps of a query unroll into are counted before anything is planned, the
steps of the routes as they are built, and :class:`~reasoning.errors.LimitExceeded` is raised
before the memory is spent.

Route costs between candidate zones come from Prolog (``costs_ix/4``, one Dijkstra search per
source), the routes themselves from ``route_ix/6`` (Dijkstra stopping at the target). When the chain holds
no choice at all (only ``reach ZONE`` goals), no cost table is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Optional, Sequence, Union

import numpy as np

from .engine import PrologMission
from .errors import LimitExceeded, NoRoute, QueryError, did_you_mean
from .limits import DEFAULT_MAX_STEPS
from .mission import Mission
from .ordering import heuristic_order
from .plan import Plan, PlanStep
from .query import Item, Loop, Query, Reach, Survey, Visit, parse_query

__all__ = ["Reasoner", "EXACT_LIMIT", "MAX_ITEMS"]

EXACT_LIMIT = 12  # items of one visit/survey ordered exactly
MAX_ITEMS = 2000  # items of one visit/survey at all (each needs one search)
_MAX_DIAGNOSED = 8  # avoided items tried one by one to explain a "no route"

INF = math.inf


@dataclass(frozen=True)
class _Layer:
    zones: tuple[str, ...]  # where the vehicle may stand once this part is done
    goal: int
    label: str  # for messages: "c3", "cycle big_l"
    laps: Optional[tuple[str, int]] = None  # (cycle, times) run from the chosen zone
    extra: float = 0.0  # cost of those laps


@dataclass(frozen=True)
class _Fixed:
    layer: _Layer


@dataclass(frozen=True)
class _Free:
    layers: tuple[_Layer, ...]
    goal: int


_Block = Union[_Fixed, _Free]


class Reasoner:
    """Answers queries about one mission.

    Parameters
    ----------
    mission : Mission
        A validated mission; its facts are consulted into a Prolog module of their own.

    Examples
    --------
    >>> from reasoning import load_mission
    >>> with Reasoner(load_mission("examples/ty_colo.yaml")) as r:   # doctest: +SKIP
    ...     r.query("reach c2").route
    ['a1', 'b1', 'c1', 'b2', 'c2']
    """

    def __init__(self, mission: Mission, kb: Optional[PrologMission] = None,
                 exact_limit: int = EXACT_LIMIT):
        self.mission = mission
        self.kb = PrologMission(mission) if kb is None else kb
        self.exact_limit = exact_limit  # items ordered exactly (tests lower it)

    def close(self) -> None:
        """Unload the mission from Prolog."""
        self.kb.close()

    def __enter__(self) -> "Reasoner":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- public -------------------------------------------------------------------------
    def query(self, text: str, max_steps: Optional[int] = DEFAULT_MAX_STEPS) -> Plan:
        """Plan a query (DESIGN section 4).

        Parameters
        ----------
        text : str
            The query, e.g. ``"loop small_l 2 times then reach d2 avoiding c3"``.
        max_steps : int or None
            The longest plan to build (None: no limit).

        Returns
        -------
        Plan

        Raises
        ------
        QueryError
            Malformed query, unknown zone or cycle, or a contradiction (a target avoided).
        NoRoute
            No route satisfies the query; when dropping some avoided items would give one,
            the reason says which.
        LimitExceeded
            The plan would be longer than ``max_steps`` steps.
        """
        return self.plan(parse_query(text), max_steps)

    def plan(self, query: Query, max_steps: Optional[int] = DEFAULT_MAX_STEPS) -> Plan:
        """Plan an already parsed :class:`~reasoning.query.Query` (see :meth:`query`)."""
        limit = max_steps if max_steps is not None else math.inf
        start, avoid, blocks, notes = self._resolve(query, limit)
        try:
            chosen, optimal, approximated = self._choose(start, avoid, blocks)
            steps = self._realise(start, avoid, chosen, limit)
        except NoRoute as exc:
            reason = exc.reason + _avoiding(query.avoid) + self._cuts(query, limit)
            raise NoRoute(reason, query.text) from None
        for goal, count in approximated:
            notes.append(f"goal {goal}: {count} items ordered by a heuristic (nearest "
                         "neighbour, then 2-opt and Or-opt moves): not proven optimal")
        return Plan(query.text, start, tuple(steps), optimal, tuple(sorted(avoid)),
                    tuple(notes))

    def _choose(self, start, avoid, blocks):
        if all(isinstance(b, _Fixed) and len(b.layer.zones) == 1 for b in blocks):
            return [(b.layer, b.layer.zones[0]) for b in blocks], True, []
        chooser = _Chooser(self.kb, start, avoid, blocks, self.exact_limit)
        with np.errstate(all="ignore"):  # inf marks the unreachable: no warning on stderr
            chosen, optimal = chooser.solve()
        return chosen, optimal, chooser.approximated

    def _cuts(self, query: Query, limit) -> str:
        """Which avoided items cut every route: those whose removal alone gives one back."""
        if not query.avoid:
            return ""

        def solvable(avoid) -> bool:
            try:
                start, av, blocks, _ = self._resolve(replace(query, avoid=tuple(avoid)), limit)
                with np.errstate(all="ignore"):
                    _Chooser(self.kb, start, av, blocks, self.exact_limit).solve()
                return True
            except (NoRoute, QueryError, LimitExceeded):
                return False

        items = query.avoid
        if len(items) <= _MAX_DIAGNOSED:
            alone = [str(it) for k, it in enumerate(items)
                     if solvable(items[:k] + items[k + 1:])]
            if len(alone) == 1:
                return f"; avoiding {alone[0]} cuts every route (without it there is one)"
            if alone:
                return (f"; avoiding any of {', '.join(alone)} cuts every route (without "
                        "any one of them there is one)")
        if len(items) > 1 and solvable(()):
            return "; the avoided items together cut every route (without them there is one)"
        return ""

    # --- resolution ---------------------------------------------------------------------
    def _zone(self, item: Item) -> str:
        m = self.mission
        return _known(item, m.zones, "zone", m.cycles,
                      f" ({item.name} is a cycle: write 'cycle {item.name}')")

    def _cycle(self, item: Item) -> str:
        m = self.mission
        return _known(item, m.cycles, "cycle", m.zones, f" ({item.name} is a zone)")

    def _item_zones(self, item: Item, avoid: set[str], verb: str) -> tuple[str, ...]:
        if item.kind == "zone":
            z = self._zone(item)
            if z in avoid:
                raise QueryError(f"{verb} {z}: {z} is also avoided", item.column)
            return (z,)
        c = self._cycle(item)
        zones = tuple(z for z in self.mission.cycles[c].zones if z not in avoid)
        if not zones:
            raise QueryError(f"{verb} cycle {c}: every zone of {c} is avoided", item.column)
        return zones

    def _loop_layer(self, item: Item, times: int, goal: int, avoid: set[str]) -> _Layer:
        c = self._cycle(item)
        cycle = self.mission.cycles[c]
        blocked = [z for z in cycle.zones if z in avoid]
        if blocked:
            raise QueryError(f"loop {c}: its zone {blocked[0]} is avoided", item.column)
        return _Layer(cycle.zones, goal, f"cycle {c}", (c, times), times * cycle.lap_cost)

    def _resolve(self, query: Query, limit=math.inf):
        """(start, avoided zones, blocks, notes) of a query; counts the laps' legs first."""
        m = self.mission
        notes: list[str] = []
        start = self._zone(query.start) if query.start is not None else m.start
        avoid: set[str] = set()
        for item in query.avoid:
            if item.kind == "zone":
                avoid.add(self._zone(item))
            else:
                avoid.update(m.cycles[self._cycle(item)].zones)
        blocks: list[_Block] = []
        for g, goal in enumerate(query.goals, 1):
            if isinstance(goal, Reach):
                zones = self._item_zones(goal.target, avoid, "reach")
                blocks.append(_Fixed(_Layer(zones, g, str(goal.target))))
            elif isinstance(goal, Loop):
                blocks.append(_Fixed(self._loop_layer(goal.cycle, goal.times, g, avoid)))
            elif isinstance(goal, Visit):
                if goal.items is None:
                    layers = [_Layer((z,), g, z) for z in m.zones if z not in avoid]
                    if not layers:
                        raise QueryError("visit all: every zone is avoided")
                else:
                    layers, seen = [], set()
                    for item in goal.items:
                        if str(item) not in seen:
                            seen.add(str(item))
                            layers.append(_Layer(self._item_zones(item, avoid, "visit"), g,
                                                 str(item)))
                blocks.append(_free_or_fixed(layers, g))
            elif isinstance(goal, Survey):
                layers, skipped = [], []
                # once a stability: map certifies some cycle, survey all keeps to those
                certified = {c for c, s in m.stability.items() if s.certified}
                left_out = [c for c in m.cycles if certified and c not in certified] \
                    if not goal.uncertified else []
                if left_out:
                    shown = ", ".join(left_out[:10]) + (
                        f" and {len(left_out) - 10} more" if len(left_out) > 10 else "")
                    notes.append(f"goal {g}: survey all leaves out {len(left_out)} uncertified "
                                 f"cycle{'s' if len(left_out) > 1 else ''}: {shown} ('survey "
                                 "all including uncertified' plans them)")
                for c, cycle in m.cycles.items():
                    if c in left_out:
                        continue
                    if not any(z in avoid for z in cycle.zones):
                        layers.append(_Layer(cycle.zones, g, f"cycle {c}", (c, goal.times),
                                             goal.times * cycle.lap_cost))
                    else:
                        skipped.append(c)
                if not layers:
                    raise QueryError("survey all: every cycle has an avoided zone")
                if skipped:
                    shown = ", ".join(skipped[:10]) + (
                        f" and {len(skipped) - 10} more" if len(skipped) > 10 else "")
                    notes.append(f"goal {g}: survey all skips {len(skipped)} cycle"
                                 f"{'s' if len(skipped) > 1 else ''} with avoided zones: "
                                 f"{shown}")
                blocks.append(_free_or_fixed(layers, g))
        for b in blocks:
            if isinstance(b, _Free) and len(b.layers) > MAX_ITEMS:
                raise QueryError(f"goal {b.goal}: {len(b.layers)} items to order; at most "
                                 f"{MAX_ITEMS} are planned in one goal")
        # The legs the laps unroll into are known now: refuse before building anything.
        laps = sum(layer.laps[1] * len(m.cycles[layer.laps[0]].legs)
                   for b in blocks for layer in (b.layers if isinstance(b, _Free) else (b.layer,))
                   if layer.laps is not None)
        if laps > limit:
            raise LimitExceeded(f"the plan would be longer than {limit} steps (its laps alone "
                                f"run {laps} legs); ask for fewer laps or raise --max-steps")
        return start, avoid, blocks, notes

    # --- realisation --------------------------------------------------------------------
    def _realise(self, start: str, avoid: set[str], chosen, limit=math.inf) -> list[PlanStep]:
        m = self.mission
        steps_by_index = m.steps
        out: list[PlanStep] = []
        here = start
        for layer, zone in chosen:
            if here != zone:
                found = self.kb.route(here, [zone], avoid)
                if found is None:
                    raise NoRoute(f"no route from {here} to {zone}")
                _, step_ids, _ = found
                if len(out) + len(step_ids) > limit:
                    raise LimitExceeded(f"the plan would be longer than {limit} steps; raise "
                                        "--max-steps or ask for less")
                for sid in step_ids:
                    out.append(_plan_step(steps_by_index[sid], layer.goal, None))
                here = zone
            if layer.laps is not None:
                cycle_id, times = layer.laps
                lap = m.cycles[cycle_id].lap_from(zone)
                if len(out) + times * len(lap) > limit:
                    raise LimitExceeded(f"the plan would be longer than {limit} steps; raise "
                                        "--max-steps or ask for less")
                for k in range(1, times + 1):
                    for leg in lap:
                        out.append(_plan_step(leg, layer.goal, k))
        return out


def _known(item: Item, table, what: str, others, other_hint: str) -> str:
    """``item``'s name when ``table`` holds it; else a QueryError with a hint."""
    if item.name not in table:
        hint = did_you_mean(item.name, table)
        if not hint and item.name in others:
            hint = other_hint
        raise QueryError(f"unknown {what} '{item.name}'{hint}", item.column)
    return item.name


def _plan_step(step, goal: int, lap: Optional[int]) -> PlanStep:
    return PlanStep(step.source, step.target, step.kind, step.cycle, step.heading, step.until,
                    step.cost, lap, goal, step.timeout, step.index)


def _free_or_fixed(layers: list[_Layer], goal: int) -> _Block:
    return _Fixed(layers[0]) if len(layers) == 1 else _Free(tuple(layers), goal)


def _avoiding(items: Sequence[Item]) -> str:
    return (" avoiding " + ", ".join(str(i) for i in items)) if items else ""


class _Chooser:
    """The dynamic programme that picks, for each layer, the zone where that part ends.

    Positions are the start and every candidate zone; ``cost`` vectors hold, per position,
    the least cost of the chain so far ending there (inf: impossible).
    """

    def __init__(self, kb: PrologMission, start: str, avoid: set[str], blocks: list[_Block],
                 exact_limit: int = EXACT_LIMIT):
        self.kb = kb
        self.exact_limit = exact_limit
        self.approximated: list[tuple[int, int]] = []  # (goal, items) ordered by the heuristic
        self.avoid = avoid
        self.blocks = blocks
        zones = [start]
        for b in blocks:
            for layer in (b.layers if isinstance(b, _Free) else (b.layer,)):
                zones.extend(layer.zones)
        self.zones = list(dict.fromkeys(zones))  # start first, then candidates, no repeats
        self.pos = {z: i for i, z in enumerate(self.zones)}
        self.rows: dict[int, np.ndarray] = {}
        self.optimal = True

    def row(self, p: int) -> np.ndarray:
        """Route costs from position p to every position (inf where unreachable)."""
        r = self.rows.get(p)
        if r is None:
            costs = self.kb.costs(self.zones[p], self.zones, self.avoid)
            r = np.array([INF if c is None else c for c in costs], dtype=float)
            self.rows[p] = r
        return r

    def matrix(self, sources: Sequence[int], targets: Sequence[int]) -> np.ndarray:
        return np.array([self.row(p)[list(targets)] for p in sources]).reshape(
            len(sources), len(targets))

    def solve(self) -> tuple[list[tuple[_Layer, str]], bool]:
        n = len(self.zones)
        cost = np.full(n, INF)
        cost[0] = 0.0
        trail = []  # per block: how each end position was reached
        for b in self.blocks:
            before = cost
            if isinstance(b, _Fixed):
                cost, back = self.fixed(cost, b.layer)
            elif len(b.layers) <= self.exact_limit:
                cost, back = self.held_karp(cost, b)
            else:
                cost, back = self.heuristic(cost, b)
            if not np.isfinite(cost).any():
                raise NoRoute(self.why(before, b))
            trail.append(back)
        # Walk back from the cheapest end.
        p = int(np.argmin(cost))
        chosen: list[tuple[_Layer, str]] = []
        for back in reversed(trail):
            part, p = back(p)
            chosen[:0] = part
        return chosen, self.optimal

    def fixed(self, cost: np.ndarray, layer: _Layer):
        src = np.flatnonzero(np.isfinite(cost))
        new = np.full(len(cost), INF)
        if src.size == 0:
            return new, None
        tgt = [self.pos[z] for z in layer.zones]
        total = cost[src][:, None] + self.matrix(src, tgt) + layer.extra
        best = total.argmin(axis=0)
        came = {}
        for k, t in enumerate(tgt):
            v = total[best[k], k]
            if v < new[t]:
                new[t] = v
                came[t] = int(src[best[k]])

        def back(p, came=came, layer=layer):
            return [(layer, self.zones[p])], came[p]
        return new, back

    def held_karp(self, cost: np.ndarray, block: _Free):
        """Exact order of the block's layers: Held-Karp over (subset, last layer, zone)."""
        layers = block.layers
        k = len(layers)
        slots = [(j, self.pos[z]) for j, layer in enumerate(layers) for z in layer.zones]
        slot_of = [[s for s, (j2, _) in enumerate(slots) if j2 == j] for j in range(k)]
        spos = [p for _, p in slots]
        extra = np.array([layers[j].extra for j, _ in slots])
        src = np.flatnonzero(np.isfinite(cost))
        entry = cost[src][:, None] + self.matrix(src, spos) + extra[None, :]
        first = entry.argmin(axis=0)
        between = self.matrix(spos, spos) + extra[None, :]
        full = (1 << k) - 1
        dp = np.full((1 << k, len(slots)), INF)
        parent = np.full((1 << k, len(slots)), -1, dtype=np.int64)
        for j in range(k):
            cols = slot_of[j]
            dp[1 << j, cols] = entry[first[cols], cols]
        for mask in range(1, full):
            row = dp[mask]
            live = np.flatnonzero(np.isfinite(row))
            if live.size == 0:
                continue
            for j in range(k):
                if mask >> j & 1:
                    continue
                cols = slot_of[j]
                cand = row[live][:, None] + between[np.ix_(live, cols)]
                arg = cand.argmin(axis=0)
                val = cand[arg, np.arange(len(cols))]
                nmask = mask | 1 << j
                better = val < dp[nmask, cols]
                if better.any():
                    upd = np.asarray(cols)[better]
                    dp[nmask, upd] = val[better]
                    parent[nmask, upd] = live[arg[better]]
        new = np.full(len(cost), INF)
        end_slot: dict[int, int] = {}
        for s, p in enumerate(spos):
            if dp[full, s] < new[p]:
                new[p] = dp[full, s]
                end_slot[p] = s

        def back(p):
            s, mask, part = end_slot[p], full, []
            while True:
                j, sp = slots[s]
                part.append((layers[j], self.zones[sp]))
                prev = int(parent[mask, s])
                if prev < 0:
                    return part[::-1], int(src[first[s]])
                mask &= ~(1 << j)
                s = prev
        return new, back

    def heuristic(self, cost: np.ndarray, block: _Free):
        """Order many layers with :func:`reasoning.ordering.heuristic_order`, then choose
        their zones exactly for that order (a pass of :meth:`fixed` per layer)."""
        self.optimal = False
        self.approximated.append((block.goal, len(block.layers)))
        layers = block.layers
        slots = [(j, self.pos[z]) for j, layer in enumerate(layers) for z in layer.zones]
        spos = [p for _, p in slots]
        src = np.flatnonzero(np.isfinite(cost))
        entry = (cost[src][:, None] + self.matrix(src, spos)).min(axis=0)
        seq = heuristic_order(entry, self.matrix(spos, spos),
                              np.array([j for j, _ in slots], dtype=np.int64))
        if seq is None:
            raise NoRoute(self.why(cost, block))
        c, backs = cost, []
        for s in seq:
            c, b = self.fixed(c, layers[slots[s][0]])
            backs.append(b)
            if b is None:
                raise NoRoute(self.why(cost, block))

        def back(p):
            part = []
            for b in reversed(backs):
                sub, p = b(p)
                part[:0] = sub
            return part, p
        return c, back

    def why(self, before: np.ndarray, block: _Block) -> str:
        """Why no position can end this block: the first part nothing reaches."""
        starts = [self.zones[i] for i in np.flatnonzero(np.isfinite(before))]
        where = starts[0] if len(starts) == 1 else "any of " + ", ".join(starts[:6])
        if len(starts) > 6:
            where += f" and {len(starts) - 6} more"
        layers = block.layers if isinstance(block, _Free) else (block.layer,)
        for layer in layers:
            c, _ = self.fixed(before, layer)
            if not np.isfinite(c).any():
                return f"no route from {where} to {layer.label}"
        labels = ", ".join(layer.label for layer in layers[:6])
        if len(layers) > 6:
            labels += f" and {len(layers) - 6} more"
        return f"no order of {labels} can be followed from {where}"
