"""State classes of time Petri nets against an independent brute force: the integer-time
discretisation of the same nets (for closed intervals with integer bounds, the integer-time
runs reach the same markings, fire the same transitions and attain the same extreme dates as
dense time), on seeded random small nets."""

from __future__ import annotations

import heapq
import math
import random
from fractions import Fraction

import pytest

from petri.stateclass import TimeNet, explore_classes, goal_dates

INF = math.inf


def random_net(rng: random.Random):
    n_places = rng.randint(2, 4)
    trs = []
    for k in range(rng.randint(2, 5)):
        pre = {p: 1 for p in rng.sample(range(n_places), rng.randint(1, min(2, n_places)))}
        post = {p: 1 for p in rng.sample(range(n_places), rng.randint(0, min(2, n_places)))}
        lo = rng.randint(0, 3)
        hi = INF if rng.random() < 0.3 else lo + rng.randint(0, 3)
        trs.append((f"t{k}", pre, post, lo, hi))
    initial = [0] * n_places
    for p in rng.sample(range(n_places), rng.randint(1, 2)):
        initial[p] = 1
    return n_places, initial, trs


class Brute:
    """Integer-time semantics: a state is a marking and the integer clock of each enabled
    transition (capped at its earliest time when it has no latest: beyond that it makes no
    difference). Moves: fire a transition whose clock is in its interval, or let one time unit
    pass when no enabled transition would overshoot its latest time."""

    def __init__(self, n_places, initial, trs, goal=None, cap=4):
        self.trs, self.goal, self.cap = trs, goal, cap
        self.start = (tuple(initial), self._clocks(tuple(initial), None, None, {}))

    def enabled(self, m, k):
        return all(m[p] >= w for p, w in self.trs[k][1].items())

    def _clocks(self, m, fired, between, old):
        out = []
        for k in range(len(self.trs)):
            if not self.enabled(m, k):
                continue
            keep = (fired is not None and k != fired and k in old
                    and all(between[p] >= w for p, w in self.trs[k][1].items()))
            out.append((k, old[k] if keep else 0))
        return tuple(out)

    def moves(self, state):
        m, clocks = state
        if self.goal is not None and m[self.goal]:
            return
        old = dict(clocks)
        for k, c in clocks:
            _, pre, post, lo, hi = self.trs[k]
            if lo <= c <= hi:
                between = list(m)
                for p, w in pre.items():
                    between[p] -= w
                m2 = list(between)
                for p, w in post.items():
                    m2[p] += w
                if max(m2) > self.cap:
                    raise OverflowError
                m2 = tuple(m2)
                yield ("fire", k), (m2, self._clocks(m2, k, between, old)), 0
        if all(c + 1 <= self.trs[k][4] for k, c in clocks):
            ticked = tuple((k, min(c + 1, self.trs[k][3]) if self.trs[k][4] == INF else c + 1)
                           for k, c in clocks)
            yield ("tick", None), (m, ticked), 1

    def explore(self, limit=20000):
        seen = {self.start}
        edges = {}
        queue = [self.start]
        while queue:
            s = queue.pop()
            edges[s] = list(self.moves(s))
            for _, s2, _ in edges[s]:
                if s2 not in seen:
                    seen.add(s2)
                    queue.append(s2)
                    if len(seen) > limit:
                        raise OverflowError
        return seen, edges


def brute_dates(brute: Brute, seen, edges):
    """Earliest and latest first date of a goal marking (inf: unbounded), or None."""
    goal = brute.goal
    best = {brute.start: 0}
    heap = [(0, 0, brute.start)]
    n = 1
    while heap:
        d, _, s = heapq.heappop(heap)
        if d > best[s]:
            continue
        for _, s2, w in edges[s]:
            if d + w < best.get(s2, INF):
                best[s2] = d + w
                heapq.heappush(heap, (d + w, n, s2))
                n += 1
    goals = [s for s in seen if s[0][goal]]
    if not goals:
        return None
    lo = min(best[s] for s in goals if s in best)
    # latest: longest path to a goal over the states that reach one; a cycle there: unbounded
    preds = {s: [] for s in seen}
    for s, out in edges.items():
        for _, s2, _ in out:
            preds[s2].append(s)
    co, stack = set(goals), list(goals)
    while stack:
        s = stack.pop()
        for p in preds[s]:
            if p not in co:
                co.add(p)
                stack.append(p)
    memo, on = {}, set()

    def longest(s):
        if s[0][goal]:
            return 0
        if s in memo:
            return memo[s]
        if s in on:
            return INF
        on.add(s)
        v = -INF
        for _, s2, w in edges[s]:
            if s2 in co:
                v = max(v, w + longest(s2))
        on.discard(s)
        memo[s] = v
        return v

    import sys
    sys.setrecursionlimit(100000)
    return lo, longest(brute.start)


def test_the_example_of_the_issue_timeout_cannot_fire():
    # an arrival [5,10] beside a timeout [20,20]: the arrival must fire by 10 (TINA's semantics)
    net = TimeNet(["p", "done", "abort"], (1, 0, 0), [("arrive", {0: 1}, {1: 1}, 5, 10),
                                                      ("timeout", {0: 1}, {2: 1}, 20, 20)])
    g = explore_classes(net)
    assert {net.transitions[t].id for t in g.fired} == {"arrive"}
    assert goal_dates(net, lambda m: m[1] > 0) == (5, 10)


def test_a_clock_survives_a_firing_that_leaves_it_enabled():
    # p -> arm -> q; the timeout reads only the clock place, so the arming does not restart it
    net = TimeNet(["p", "q", "clock", "late", "done", "abort"], (1, 0, 1, 0, 0, 0), [
        ("arm", {0: 1}, {1: 1}, 3, 3), ("tick", {2: 1}, {3: 1}, 10, 10),
        ("arrive", {1: 1, 2: 1}, {4: 1}, 8, INF), ("late", {1: 1, 3: 1}, {5: 1}, 0, 0)])
    # arrive is enabled at 3 and may fire from 11 on: the tick at 10 always comes first
    g = explore_classes(net)
    assert "arrive" not in {net.transitions[t].id for t in g.fired}
    assert goal_dates(net, lambda m: m[5] > 0) == (10, 10)


@pytest.mark.parametrize("chunk", range(12))
def test_state_classes_agree_with_integer_time_brute_force(chunk):
    """Seeds 10 * chunk to 10 * chunk + 9; the nets the brute force can settle (bounded,
    with a place unmarked at the start to be the goal) are compared, most of them."""
    compared = [seed for seed in range(10 * chunk, 10 * chunk + 10) if _compare(seed)]
    assert len(compared) >= 4, compared


def _compare(seed) -> bool:
    """Compare state classes and the brute force on the net of ``seed``; False when the
    brute force cannot settle that net (nothing compared)."""
    rng = random.Random(seed)
    n, initial, trs = random_net(rng)
    goal = max(p for p in range(n) if not initial[p]) if 0 in initial else None
    if goal is None:
        return False  # every place marked at the start: no goal place
    brute = Brute(n, initial, trs)
    try:
        seen, edges = brute.explore()
    except OverflowError:
        return False  # unbounded or too large for the brute force
    net = TimeNet([f"p{i}" for i in range(n)], initial, trs)
    g = explore_classes(net, max_states=5000)
    assert g.complete
    markings = {c[0] for c in g.classes}
    assert markings == {s[0] for s in seen}
    fired = {k for s in edges for (kind, k), _, _ in edges[s] if kind == "fire"}
    assert g.fired == fired
    # deadlocks: no transition enabled and no way for time to pass... or time passes for ever
    dead_classes = {c[0] for c in g.classes if not c[2]}
    dead_brute = {s[0] for s in seen if not s[1]}
    assert dead_classes == dead_brute
    # dates of first reaching the goal place
    gbrute = Brute(n, initial, trs, goal=goal)
    gseen, gedges = gbrute.explore()  # no larger than the run above
    want = brute_dates(gbrute, gseen, gedges)
    got = goal_dates(net, lambda m: m[goal] > 0, max_states=20000)
    if want is None:
        assert got is None
    else:
        assert got is not None
        assert (Fraction(got[0]), got[1]) == (Fraction(want[0]), want[1]) or \
            (got[0] == want[0] and got[1] == want[1])
    return True


def test_random_nets_are_not_all_trivial():
    """The seeds above cover timeouts that cannot fire, unbounded and cyclic nets."""
    kinds = set()
    for seed in range(120):
        rng = random.Random(seed)
        n, initial, trs = random_net(rng)
        try:
            Brute(n, initial, trs).explore()
        except OverflowError:
            continue
        net = TimeNet([f"p{i}" for i in range(n)], initial, trs)
        g = explore_classes(net, max_states=5000)
        if len(g.fired) < len(trs):
            kinds.add("dead transition")
        if any(j <= k for k, e in enumerate(g.succ) for _, j in e):
            kinds.add("cycle")
        if any(g.time_can_diverge(k) for k in range(len(g.classes)) if g.classes[k][2]):
            kinds.add("time diverges")
    assert kinds == {"dead transition", "cycle", "time diverges"}


def test_a_cycle_off_the_way_to_the_goal_does_not_make_it_unbounded():
    # p -a-> q -b-> done; q -c-> r -d-> s -e-> r (a loop that never reaches done)
    trs = [("a", {0: 1}, {1: 1}, 1, 1), ("b", {1: 1}, {2: 1}, 1, 2),
           ("c", {1: 1}, {3: 1}, 0, 3), ("d", {3: 1}, {4: 1}, 1, 1), ("e", {4: 1}, {3: 1}, 1, 1)]
    net = TimeNet(["p", "q", "done", "r", "s"], (1, 0, 0, 0, 0), trs)
    assert goal_dates(net, lambda m: m[2] > 0) == (2, 3)
    # a loop on the way: q -f-> q, so done can come as late as one likes
    looped = TimeNet(["p", "q", "done", "r", "s"], (1, 0, 0, 0, 0),
                     trs + [("f", {1: 1}, {1: 1}, 1, 1)])
    assert goal_dates(looped, lambda m: m[2] > 0) == (2, INF)


def test_firing_path_programmes_agree_with_the_brute_force():
    """The duration analysis of petri.durations solves a linear programme per firing
    sequence to the goal (what measured durations need); without measured durations the
    least and greatest over the sequences are the brute force's earliest and latest dates,
    on the random nets whose goal is reached along finitely many sequences."""
    from petri.durations import _paths, path_dates, time_net
    from petri.mission_net import MissionNet, NetPlace, NetTransition
    compared = 0
    for seed in range(120):
        rng = random.Random(seed)
        n, initial, trs = random_net(rng)
        if 0 not in initial:
            continue
        goal = max(p for p in range(n) if not initial[p])
        gbrute = Brute(n, initial, trs, goal=goal)
        try:
            want = brute_dates(gbrute, *gbrute.explore())
        except OverflowError:
            continue
        net = MissionNet(f"random{seed}", goal=f"p{goal}")
        for i in range(n):
            net.add_place(NetPlace(f"p{i}", initial[i], "step"))
        net.add_place(NetPlace("abort", 0, "abort"))
        for tid, pre, post, lo, hi in trs:
            net.add_transition(NetTransition(tid, {f"p{p}": w for p, w in pre.items()},
                                             {f"p{p}": w for p, w in post.items()},
                                             (float(lo), float(hi)), None, None, "arrive", 0))
        tnet, order, _, hooks = time_net(net)
        g = explore_classes(tnet, max_states=5000, **hooks)
        goals = [k for k, c in enumerate(g.classes) if c[0][goal]]
        paths = _paths(g, goals, 500)
        if paths is None:
            continue  # a cycle on the way to the goal
        found = [path_dates(net, tnet, order, hooks, p) for p in paths]
        if want is None:
            assert not found
            continue
        assert all(d is not None for d in found)
        assert (min(d[0] for d in found), max(d[1] for d in found)) == pytest.approx(
            (float(want[0]), float(want[1])))
        compared += 1
    assert compared >= 20, compared
