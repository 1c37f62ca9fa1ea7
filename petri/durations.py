"""Done times: the exact earliest and latest mission times at which the supervisor reaches
``done``, measured durations included.

The state classes (:mod:`petri.stateclass`) give the dates of a time Petri net exactly, but an
``elapsed_as`` step is not a time Petri net transition: it lasts what its measured step took,
and no difference-bound matrix can copy a duration forward in time. So the dates of ``done``
are computed per firing sequence that reaches it, by a linear programme over the firing dates
``x_1 .. x_n`` of the sequence (``x_0 = 0``, the start), the constraints that make the
sequence a run of the net (Berthomieu and Menasche's firing conditions):

- ``x_(k-1) <= x_k``;
- the transition fired at ``k`` is inside its static interval, counted from the firing that
  newly enabled it: ``lo <= x_k - x_e <= hi``;
- every other transition enabled beside it has not passed its latest time:
  ``x_k - x_e' <= hi'``;

plus one equality per measured duration read on the way (the supervisor's rule): an
``elapsed_as`` arrival fires exactly as long after its enabling as its measured step lasted,
from the step's start (the firing that marked its place) to the firing of its arrival as the
supervisor sees it (when the arrival waits for an observation, the firing that settles it,
:meth:`~petri.mission_net.MissionNet.observed`). The least and greatest ``x_n`` over every
sequence are the bounds. Without measured durations read, :func:`~petri.stateclass.goal_dates`
answers (exactly, in rationals, cycles included).

The sequences come from the untimed class graph: each of its paths from the initial class to
a class marking ``done`` is one firing sequence. A mission net is a chain, so there are few
(one, for a plan whose steps all end in one way). Beyond :data:`MAX_PATHS` sequences, or on a
cycle of classes (the latest date is then unbounded anyway), the earliest date is the one of
the classes without the equalities: a lower bound, and :attr:`DoneBounds.exact` says so.

This module reads a mission net by its attributes only (places, transitions, guards,
actions), so :mod:`petri.mission_net` can use it to set the default endurance budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from .guards import AfterMeasured
from .stateclass import TimeNet, coreachable, explore_classes, goal_dates

__all__ = ["DoneBounds", "time_net", "done_bounds", "latest_done", "path_dates", "MAX_PATHS"]

#: The most firing sequences to ``done`` solved one by one.
MAX_PATHS = 2000

@dataclass(frozen=True)
class DoneBounds:
    """Earliest and latest done times in seconds (``latest`` inf: unbounded).

    ``reachable`` is False when the class graph reaches ``done`` but no run does once the
    measured durations are honoured; ``exact`` False when the bounds are outer ones: beyond
    :data:`MAX_PATHS` sequences or on a cycle (then the earliest ignores the measured
    durations), or where a measured duration can leave its reader's interval.
    """

    earliest: Optional[float]
    latest: Optional[float]
    reachable: bool = True
    exact: bool = True


def time_net(net):
    """A mission net as a :class:`~petri.stateclass.TimeNet` and its data hooks.

    Returns
    -------
    tnet, transitions, index, hooks
        The time net, the net's transitions in the time net's order, the place index by id,
        and the keywords (``allowed``, ``update``, ``data``, ``terminal``) that make measured
        durations part of the classes: an ``elapsed_as`` arrival without a default cannot fire
        before its duration is measured.
    """
    places = list(net.places)
    at = {p: k for k, p in enumerate(places)}
    trs = list(net.transitions.values())
    tnet = TimeNet(places, [net.places[p].tokens for p in places],
                   [(t.id, {at[p]: w for p, w in t.inputs.items()},
                     {at[p]: w for p, w in t.outputs.items()}, t.interval[0], t.interval[1])
                    for t in trs])
    needs = [t.guard.variable if isinstance(t.guard, AfterMeasured) and t.guard.default is None
             else None for t in trs]
    writes = [getattr(t.action, "measure", None) for t in trs]
    ends = [at[net.goal], at[net.abort]]

    def allowed(k, data):
        return needs[k] is None or needs[k] in data

    def update(k, data):
        return data | {writes[k]} if writes[k] and writes[k] not in data else data

    def terminal(m):
        return any(m[e] for e in ends)

    return tnet, trs, at, dict(allowed=allowed, update=update, data=frozenset(),
                               terminal=terminal)


def _reads_measured(net) -> bool:
    """Some ``elapsed_as`` arrival reads a duration that some firing measures."""
    written = {getattr(t.action, "measure", None) for t in net.transitions.values()}
    return any(isinstance(t.guard, AfterMeasured) and t.guard.variable in written
               for t in net.transitions.values())


def done_bounds(net, tnet, trs, hooks, graph, *, max_states: Optional[int] = None
                ) -> Optional[DoneBounds]:
    """The done times of ``net`` (its :func:`time_net` and its complete class ``graph``);
    None when ``done`` is not in the graph or a limit cut the search short."""
    goal_i = tnet.places.index(net.goal)
    goals = [k for k, c in enumerate(graph.classes) if c[0][goal_i]]
    if not goals:
        return None
    untied = goal_dates(tnet, lambda m: m[goal_i] > 0, graph, max_states=max_states, **hooks)
    if untied is None:
        return None
    lo, hi = float(untied[0]), float(untied[1])
    if not _reads_measured(net):
        return DoneBounds(lo, hi)
    paths = _paths(graph, goals, MAX_PATHS)
    if paths is None:  # a cycle (latest unbounded) or too many sequences
        return DoneBounds(lo, hi, exact=False)
    found = [d for d in (path_dates(net, tnet, trs, hooks, p) for p in paths) if d is not None]
    if not found:
        return DoneBounds(None, None, reachable=False)
    return DoneBounds(min(d[0] for d in found), max(d[1] for d in found),
                      exact=all(d[2] for d in found))


def _paths(graph, goals, cap: int) -> Optional[list]:
    """Every firing sequence (transition indices) from the initial class to a goal class, or
    None beyond ``cap`` sequences or on a cycle of classes that leads to a goal."""
    co = coreachable(graph, goals)
    if 0 not in co:
        return []
    goal_set = set(goals)
    out: list[list[int]] = []
    on_path = {0}
    seq: list[int] = []
    frames = [(0, iter(graph.succ[0]))]
    while frames:
        k, it = frames[-1]
        nxt = next(it, None)
        if nxt is None:
            frames.pop()
            on_path.discard(k)
            if seq:
                seq.pop()
            continue
        f, j = nxt
        if j not in co:
            continue
        if j in on_path:
            return None
        if j in goal_set:
            out.append(seq + [f])
            if len(out) > cap:
                return None
            continue
        seq.append(f)
        on_path.add(j)
        frames.append((j, iter(graph.succ[j])))
    return out


def path_dates(net, tnet: TimeNet, trs, hooks, path) -> Optional[tuple]:
    """Least and greatest date of the last firing of ``path`` (transition indices of
    ``tnet``) over its runs with measured durations honoured, and whether they are exact;
    None when it has none.

    The greatest date is inf when the linear programme is unbounded. They are outer bounds
    (not exact) when a measured duration can leave the interval of the transition that
    repeats it (the supervisor then clamps it, which a linear programme does not say).
    """
    scale = tnet.scale
    allowed, update = hooks["allowed"], hooks["update"]
    n = len(path)
    ub_rows, ub = [], []
    ties = []  # (equality row, measured-duration row, reader's interval)

    def row(*terms):  # sparse: {variable: coefficient}, index 0 (the start) left out
        r: dict = {}
        for idx, coef in terms:
            if idx:
                r[idx - 1] = r.get(idx - 1, 0.0) + coef
        return r

    def at_most(a, b, c):  # x_a - x_b <= c (index 0: the start, date 0)
        ub_rows.append(row((a, 1.0), (b, -1.0)))
        ub.append(float(c) / scale)

    place_step = [net.places[p].step for p in tnet.places]  # the supervisor's step starts
    settles = {}  # settle transition id -> the id of the firing it settles
    for t in trs:
        if t.role == "settle":
            settles[t.id] = next(iter(t.inputs))
    marking = tnet.initial
    data = hooks["data"]
    enabled = tnet.enabled_set(marking, allowed, data)
    since = {t: 0 for t in enabled}
    start = {s: 0 for s in {place_step[p] for p, v in enumerate(marking) if v} if s is not None}
    measured: dict[str, list] = {}  # variable -> [index it took effect, index its step began]
    waiting: dict[str, str] = {}  # pending place -> the variable its settle measures
    for k, f in enumerate(path, 1):
        if f not in enabled:
            return None
        tr, t = tnet.transitions[f], trs[f]
        at_most(k - 1, k, 0)
        at_most(since[f], k, -tr.lo)
        if tr.hi != math.inf:
            at_most(k, since[f], tr.hi)
        for u in enabled:
            hi = tnet.transitions[u].hi
            if u != f and hi != math.inf:
                at_most(k, since[u], hi)
        g = t.guard
        if isinstance(g, AfterMeasured) and g.variable in measured:
            done_at, began = measured[g.variable]
            ties.append((row((k, 1.0), (since[f], -1.0), (done_at, -1.0), (began, 1.0)),
                         row((done_at, 1.0), (began, -1.0)),
                         tr.lo / scale, tr.hi / scale))
        measure = getattr(t.action, "measure", None)
        if measure and measure not in measured:
            measured[measure] = [k, start.get(t.step, 0)]
            for p in t.outputs:
                if net.places[p].role == "pending":
                    waiting[p] = measure
        if t.role == "settle":
            p = settles[t.id]
            if p in waiting:  # the supervisor measures when the arrival takes effect
                measured[waiting.pop(p)][0] = k
        between = list(marking)
        for p, w in tr.pre:
            between[p] -= w
        new = list(between)
        for p, w in tr.post:
            new[p] += w
        marking = tuple(new)
        data = update(f, data)
        for p, _ in tr.post:
            s = place_step[p]
            if s is not None and s != t.step:
                start[s] = k
        new_enabled = tnet.enabled_set(marking, allowed, data)
        since = {u: (since[u] if u != f and u in since and tnet.enabled(between, u) else k)
                 for u in new_enabled}
        enabled = new_enabled
    solve = _solver(n, ub_rows, ub)
    # The supervisor clamps a measured duration into its reader's interval: a tie holds as an
    # equality only where the duration cannot leave it (always, in the nets this program
    # builds); elsewhere the reader stays free in its interval and the bounds are outer ones.
    eq_rows, exact = [], True
    for tie, measure, lo, hi in ties:
        least, most = solve(measure, [])
        if least is None:
            return None
        if least >= lo - 1e-9 and most <= hi + 1e-9:
            eq_rows.append(tie)
        else:
            exact = False
    least, most = solve({n - 1: 1.0}, eq_rows)
    if least is None:
        return None
    return least, most, exact


def _solver(n: int, ub_rows: list, ub: list):
    """``solve(c, eq_rows)``: the least and greatest ``c . x`` under the path's inequalities
    and these equalities (None, None when infeasible; the greatest inf when unbounded). Rows
    are sparse ``{variable: coefficient}``; the inequalities become one sparse matrix once."""
    import numpy as np
    from scipy.optimize import linprog  # only nets that read measured durations need it
    from scipy.sparse import csr_matrix

    def matrix(rows):
        data, cols, ptr = [], [], [0]
        for r in rows:
            cols.extend(r)
            data.extend(r.values())
            ptr.append(len(cols))
        return csr_matrix((np.array(data, dtype=float), np.array(cols, dtype=np.int64),
                           np.array(ptr, dtype=np.int64)), shape=(len(rows), n))

    a_ub = matrix(ub_rows) if ub_rows else None
    b_ub = np.array(ub, dtype=float) if ub_rows else None

    def vector(r):
        v = np.zeros(n)
        for k, c in r.items():
            v[k] += c
        return v

    def solve(c, eq_rows):
        c = vector(c) if isinstance(c, dict) else np.asarray(c, dtype=float)
        kw = dict(A_ub=a_ub, b_ub=b_ub, A_eq=matrix(eq_rows) if eq_rows else None,
                  b_eq=np.zeros(len(eq_rows)) if eq_rows else None, bounds=(0, None),
                  method="highs")
        low = linprog(c, **kw)
        if low.status == 2:
            return None, None
        if low.status != 0:
            raise RuntimeError(f"done-time programme: {low.message}")
        high = linprog(-c, **kw)
        if high.status == 3:
            return _tidy(low.fun), math.inf
        if high.status != 0:
            raise RuntimeError(f"done-time programme: {high.message}")
        return _tidy(low.fun), _tidy(-high.fun)

    return solve


def _tidy(x: float) -> float:
    """A solver's date, rid of its last-digit noise (dates are sums of bounds: micro-seconds
    at the finest)."""
    r = round(x, 6)
    return r if abs(r - x) < 1e-7 else x


def latest_done(net, max_states: int = 200_000) -> Optional[float]:
    """The latest done time of ``net`` as the supervisor runs it (at its control period),
    or None when it is unbounded, ``done`` is unreachable or the search is too large."""
    observed = net.observed()
    tnet, trs, _, hooks = time_net(observed)
    graph = explore_classes(tnet, max_states=max_states, **hooks)
    if not graph.complete:
        return None
    bounds = done_bounds(observed, tnet, trs, hooks, graph, max_states=20 * max_states)
    if bounds is None or not bounds.reachable or not math.isfinite(bounds.latest):
        return None
    return bounds.latest
