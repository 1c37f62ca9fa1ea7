"""State classes of a time Petri net (Berthomieu and Menasche, 1983; the method of TINA).

A *time Petri net* (Merlin) gives each transition ``t`` a static interval ``[lo(t), hi(t)]``
(``hi`` may be infinite). A transition enabled at a marking gets a clock when it becomes
*newly enabled*; it may fire once its clock is in its interval and must fire (or be disabled)
before the clock passes ``hi``. After ``t`` fires from ``M``, a transition enabled in the new
marking is newly enabled when it is ``t`` itself or when it was not enabled in ``M - Pre(t)``;
the others keep their clocks (the strong, "intermediate marking" semantics TINA uses).

A *state class* is a marking and a *firing domain*: the set of possible remaining times to
firing of the enabled transitions, a convex set written as a difference-bound matrix (DBM)
``D[i][j] >= theta_i - theta_j`` with the index 0 for the constant 0. From class ``(M, D)``, ``t``
is firable when ``D`` and ``theta_t <= theta_j`` for every enabled ``j`` is not empty; the
successor class shifts the persistent transitions' variables by ``theta_t``, drops the others and
adds the newly enabled ones with their static intervals. Classes are compared in canonical
form (all-pairs shortest paths), so the class graph is finite for a bounded net whose intervals
are rational, and it preserves the net's markings, firing sequences and deadlocks exactly.

With ``age=True`` an extra variable counts the time since the start (it never fires, and it is
shifted like a persistent transition), so each class also carries the exact range of dates at
which its firing sequence can end: that is how the mission's duration bounds are computed.

Bounds are kept exact: every bound (a float is converted exactly) becomes an integer of one
time unit, ``1 / TimeNet.scale`` s, so the domains are integer matrices.

>>> net = TimeNet(["p", "q", "r"], (1, 0, 0), [
...     ("arrive", {0: 1}, {1: 1}, 5, 10), ("timeout", {0: 1}, {2: 1}, 20, 20)])
>>> g = explore_classes(net)
>>> sorted(net.transitions[t].id for t in g.fired)   # the timeout can never fire
['arrive']
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from itertools import compress
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Callable, Optional

__all__ = ["TimeNet", "TimeTransition", "ClassGraph", "explore_classes", "earliest_latest",
           "goal_dates", "coreachable"]

INF = math.inf


@dataclass(frozen=True)
class TimeTransition:
    id: str
    pre: tuple  # ((place index, weight), ...)
    post: tuple
    lo: int  # in the net's time unit (1 / TimeNet.scale s)
    hi: object  # int or INF


class TimeNet:
    """A time Petri net by indices: places, an initial marking, transitions with their static
    intervals. ``transitions`` are ``(id, pre, post, lo, hi)`` with ``pre``/``post`` dicts from
    place index to weight."""

    def __init__(self, places, initial, transitions):
        self.places = list(places)
        self.initial = tuple(int(x) for x in initial)
        raw = []
        for tid, pre, post, lo, hi in transitions:
            lo = Fraction(lo)
            hi = INF if hi is None or (isinstance(hi, float) and math.isinf(hi)) else Fraction(hi)
            if lo < 0 or (hi is not INF and hi < lo):
                raise ValueError(f"transition {tid}: interval [{lo}, {hi}] is empty or negative")
            raw.append((tid, pre, post, lo, hi))
        # One time unit that makes every bound an integer: the domains are then exact ints.
        self.scale = 1
        for _, _, _, lo, hi in raw:
            for b in (lo, hi):
                if b is not INF:
                    self.scale = math.lcm(self.scale, b.denominator)
        self.transitions = [TimeTransition(tid, tuple(sorted(pre.items())),
                                           tuple(sorted(post.items())),
                                           int(lo * self.scale),
                                           INF if hi is INF else int(hi * self.scale))
                            for tid, pre, post, lo, hi in raw]

    def enabled_set(self, marking, allowed, data) -> tuple:
        """The enabled transitions (that ``allowed`` lets fire), in index order: only those
        consuming from a marked place are looked at, each under the one of its input places
        that feeds the fewest transitions (a place marked all along, such as an endurance
        clock feeding every step's exit, then costs nothing)."""
        if not hasattr(self, "_consumers"):
            feeds = [0] * len(self.places)
            for tr in self.transitions:
                for p, _ in tr.pre:
                    feeds[p] += 1
            self._consumers = [[] for _ in self.places]
            for k, tr in enumerate(self.transitions):
                if tr.pre:
                    key = min((p for p, _ in tr.pre), key=lambda p: (feeds[p], p))
                    self._consumers[key].append(k)
            self._free = [k for k, tr in enumerate(self.transitions) if not tr.pre]
        cand = set(self._free)
        consumers = self._consumers
        for p in compress(range(len(marking)), marking):  # the marked places, at C speed
            cand.update(consumers[p])
        return tuple(t for t in sorted(cand) if self.enabled(marking, t) and allowed(t, data))

    def enabled(self, marking, t: int) -> bool:
        return all(marking[p] >= w for p, w in self.transitions[t].pre)

    def fire(self, marking, t: int) -> tuple:
        m = list(marking)
        tr = self.transitions[t]
        for p, w in tr.pre:
            m[p] -= w
        for p, w in tr.post:
            m[p] += w
        return tuple(m)


@dataclass
class ClassGraph:
    """The explored state classes.

    ``classes[k]`` is ``(marking, data, enabled, dbm)``; ``succ[k]`` the ``(transition,
    class)`` edges; ``parent[k]`` the ``(class, transition)`` that first reached it; ``complete``
    is False when ``max_states`` stopped the search (then ``expanded[k]`` says which classes
    had all their successors computed).
    """

    net: TimeNet
    classes: list = field(default_factory=list)
    succ: list = field(default_factory=list)
    parent: list = field(default_factory=list)
    expanded: list = field(default_factory=list)
    fired: set = field(default_factory=set)
    complete: bool = True
    age: bool = False

    def trace(self, k: int) -> list:
        out = []
        while self.parent[k] is not None:
            k, t = self.parent[k]
            out.append(self.net.transitions[t].id)
        return out[::-1]

    def time_can_diverge(self, k: int) -> bool:
        """Time can pass for ever in class ``k``: no enabled transition has a finite bound."""
        _, _, en, dbm = self.classes[k]
        return all(dbm[i + 1][0] == INF for i in range(len(en)))

    def dates(self, k: int) -> tuple:
        """Earliest and latest date of class ``k`` (``age=True`` only)."""
        dbm = self.classes[k][3]
        return _back(self.net, -dbm[-1][0]), _back(self.net, dbm[0][-1])


def _close(d: list) -> bool:
    """Floyd–Warshall in place; False when the domain is empty."""
    n = len(d)
    for k in range(n):
        dk = d[k]
        for i in range(n):
            dik = d[i][k]
            if dik == INF:
                continue
            di = d[i]
            for j in range(n):
                v = dik + dk[j]
                if v < di[j]:
                    di[j] = v
        if d[k][k] < 0:
            return False
    return all(d[i][i] >= 0 for i in range(n))


def _initial(net: TimeNet, en: tuple, age: bool) -> tuple:
    n = len(en) + (1 if age else 0)
    d = [[INF] * (n + 1) for _ in range(n + 1)]
    for i in range(n + 1):
        d[i][i] = 0
    for k, t in enumerate(en, 1):
        tr = net.transitions[t]
        d[k][0], d[0][k] = tr.hi, -tr.lo
    if age:
        d[n][0], d[0][n] = 0, 0
    _close(d)
    return tuple(tuple(r) for r in d)


def _successor(net: TimeNet, marking, en: tuple, dbm, f: int, new_marking, new_en: tuple,
               age: bool):
    """The firing domain after ``f`` fires, or None when ``f`` is not firable."""
    n = len(en)
    k = en.index(f) + 1
    d = [list(r) for r in dbm]
    row = d[k]
    for j in range(1, n + 1):  # theta_f <= theta_j for every enabled j
        if row[j] > 0:
            row[j] = 0
    if not _close(d):
        return None
    between = list(marking)
    for p, w in net.transitions[f].pre:
        between[p] -= w
    old = {t: i for i, t in enumerate(en, 1)}
    keep = [(x, old[t]) for x, t in enumerate(new_en, 1)
            if t != f and t in old and net.enabled(between, t)]
    size = len(new_en) + (1 if age else 0)
    if age:
        keep.append((size, n + 1))
    nd = [[INF] * (size + 1) for _ in range(size + 1)]
    for i in range(size + 1):
        nd[i][i] = 0
    for x, i in keep:
        nd[x][0] = d[i][k]
        nd[0][x] = d[k][i]
        for y, j in keep:
            if x != y:
                nd[x][y] = d[i][j]
    kept = {x for x, _ in keep}
    for x, t in enumerate(new_en, 1):
        if x not in kept:
            tr = net.transitions[t]
            nd[x][0], nd[0][x] = tr.hi, -tr.lo
    _close(nd)
    return tuple(tuple(r) for r in nd)


def explore_classes(net: TimeNet, *, max_states: Optional[int] = None, age: bool = False,
                    allowed: Optional[Callable[[int, object], bool]] = None,
                    update: Optional[Callable[[int, object], object]] = None,
                    data=None, terminal: Optional[Callable[[tuple], bool]] = None,
                    keep: Optional[Callable[[tuple, tuple], bool]] = None) -> ClassGraph:
    """Breadth-first state class graph of ``net``.

    Parameters
    ----------
    max_states : int, optional
        Stop after this many classes (``complete`` is then False).
    age : bool
        Carry the time since the start in every class (see :meth:`ClassGraph.dates`).
    allowed, update, data
        Data beside the marking (measured durations): ``allowed(t, data)`` False keeps ``t``
        out of the domain (it cannot fire), ``update(t, data)`` is the data after ``t``.
    terminal : callable, optional
        ``terminal(marking)`` True: the class is an end (``done``/``abort``), not expanded.
    keep : callable, optional
        ``keep(marking, dbm_without_age)`` False: do not expand (pruning for durations).
    """
    allowed = allowed or (lambda t, d: True)
    update = update or (lambda t, d: d)
    terminal = terminal or (lambda m: False)
    g = ClassGraph(net, age=age)

    def enabled_of(m, dat):
        return net.enabled_set(m, allowed, dat)

    m0 = net.initial
    en0 = enabled_of(m0, data)
    c0 = (m0, data, en0, _initial(net, en0, age))
    index = {c0: 0}
    g.classes.append(c0)
    g.parent.append(None)
    queue = deque([0])
    while queue:
        k = queue.popleft()
        m, dat, en, dbm = g.classes[k]
        while len(g.succ) <= k:
            g.succ.append([])
            g.expanded.append(False)
        if terminal(m) or (keep is not None and not keep(m, _strip(dbm, age))):
            g.expanded[k] = True
            continue
        edges = []
        full = True
        for f in en:
            m2 = net.fire(m, f)
            d2 = update(f, dat)
            en2 = enabled_of(m2, d2)
            dom = _successor(net, m, en, dbm, f, m2, en2, age)
            if dom is None:
                continue
            c = (m2, d2, en2, dom)
            j = index.get(c)
            if j is None:
                if max_states is not None and len(g.classes) >= max_states:
                    g.complete = False
                    full = False
                    continue
                j = index[c] = len(g.classes)
                g.classes.append(c)
                g.parent.append((k, f))
                queue.append(j)
            edges.append((f, j))
            g.fired.add(f)
        g.succ[k] = edges
        g.expanded[k] = full
    while len(g.succ) < len(g.classes):
        g.succ.append([])
        g.expanded.append(False)
    return g


def _strip(dbm, age: bool):
    if not age:
        return dbm
    return tuple(r[:-1] for r in dbm[:-1])


def earliest_latest(net: TimeNet, goal: Callable[[tuple], bool], coreach: set, cyclic: bool, *,
                    max_states: Optional[int] = None, **kw) -> Optional[tuple]:
    """Earliest and latest date at which a run reaches a marking where ``goal`` holds.

    ``coreach`` holds ``(marking, data, enabled, dbm)`` keys of the untimed classes from which
    the goal is reachable (the search is pruned to them); with ``cyclic`` (a cycle of the class
    graph on a path to the goal) the latest is infinite and the earliest is found by a
    best-first search. Returns None when the search was cut short by ``max_states``.
    """
    terminal = kw.pop("terminal", None)
    allowed = kw.get("allowed") or (lambda t, d: True)
    update = kw.get("update") or (lambda t, d: d)

    def enabled_of(m, dat):
        return net.enabled_set(m, allowed, dat)

    m0, dat0 = net.initial, kw.get("data")
    en0 = enabled_of(m0, dat0)
    c0 = (m0, dat0, en0, _initial(net, en0, True))
    heap = [(-c0[3][-1][0], 0, c0)]
    seen = {c0}
    counter = 1
    lo, hi = INF, -INF
    while heap:
        early, _, c = heapq.heappop(heap)
        m, dat, en, dbm = c
        if (m, dat, en, _strip(dbm, True)) not in coreach:
            continue
        if goal(m):
            lo = min(lo, early)
            hi = max(hi, dbm[0][-1])
            if cyclic:
                return _back(net, lo), INF
            continue
        if terminal is not None and terminal(m):
            continue
        for f in en:
            m2 = net.fire(m, f)
            d2 = update(f, dat)
            en2 = enabled_of(m2, d2)
            dom = _successor(net, m, en, dbm, f, m2, en2, True)
            if dom is None:
                continue
            c2 = (m2, d2, en2, dom)
            if c2 in seen:
                continue
            if max_states is not None and len(seen) >= max_states:
                return None
            seen.add(c2)
            heapq.heappush(heap, (-dom[-1][0], counter, c2))
            counter += 1
    if lo == INF:
        return None
    return _back(net, lo), _back(net, hi)


def _back(net: TimeNet, x):
    """A date in seconds (a Fraction; inf stays inf)."""
    return x if x == INF or x == -INF else Fraction(x, net.scale)


def coreachable(graph: ClassGraph, goals) -> set:
    """The classes of ``graph`` (indices) from which a path of its edges reaches one of
    ``goals``, the goals included.

    >>> g = ClassGraph(None, classes=[None] * 4, succ=[[(0, 1)], [(1, 2)], [], [(2, 0)]])
    >>> sorted(coreachable(g, [1]))
    [0, 1, 3]
    """
    preds: list[list[int]] = [[] for _ in graph.classes]
    for k, edges in enumerate(graph.succ):
        for _, j in edges:
            preds[j].append(k)
    co = set(goals)
    stack = list(goals)
    while stack:
        k = stack.pop()
        for j in preds[k]:
            if j not in co:
                co.add(j)
                stack.append(j)
    return co


def goal_dates(net: TimeNet, goal: Callable[[tuple], bool], graph: Optional[ClassGraph] = None,
               *, max_states: Optional[int] = None, **kw) -> Optional[tuple]:
    """Earliest and latest date (``Fraction``, latest ``inf`` when unbounded) at which a run
    first marks a goal marking; None when no run does or a limit was hit.

    ``graph`` is the untimed class graph (explored with the same ``kw``) when at hand. The
    latest date is unbounded when time can pass for ever, or a cycle of classes lies, on a
    path to the goal.

    >>> net = TimeNet(["p", "q", "done"], (1, 0, 0), [("a", {0: 1}, {1: 1}, 2, 4),
    ...                                                ("b", {1: 1}, {2: 1}, 1, 1)])
    >>> goal_dates(net, lambda m: m[2] > 0)
    (Fraction(3, 1), Fraction(5, 1))
    """
    user_terminal = kw.get("terminal") or (lambda m: False)
    kw = dict(kw, terminal=lambda m: goal(m) or user_terminal(m))
    if graph is None:
        graph = explore_classes(net, max_states=max_states, **kw)
        if not graph.complete:
            return None
    goals = [k for k, c in enumerate(graph.classes) if goal(c[0])]
    if not goals:
        return None
    co = coreachable(graph, goals)
    colour: dict[int, int] = {}
    cyclic = False
    for root in co:
        if root in colour or cyclic:
            continue
        colour[root] = 1
        path = [(root, iter(graph.succ[root]))]
        while path and not cyclic:
            k, it = path[-1]
            nxt = next(it, None)
            if nxt is None:
                colour[k] = 2
                path.pop()
                continue
            j = nxt[1]
            if j not in co:
                continue
            if colour.get(j) == 1:
                cyclic = True
            elif j not in colour:
                colour[j] = 1
                path.append((j, iter(graph.succ[j])))
    keys = {graph.classes[k] for k in co}
    return earliest_latest(net, goal, keys, cyclic, max_states=max_states, **kw)
