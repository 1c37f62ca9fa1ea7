"""The visit heuristic beyond the exact limit (reasoning/ordering.py): against the exact order
on small instances (mean gap under 3%), on directed graphs where a greedy order could paint
itself into a corner, and its time growth with the number of items (about quadratic)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from reasoning import Reasoner, load_mission
from reasoning.ordering import heuristic_order, path_cost

ROOT = Path(__file__).resolve().parent.parent
BAY = ROOT / "examples" / "bay.yaml"


def exact_cost(entry, between, layer_of) -> float:
    """Held-Karp over (items done, slot where the vehicle stands), written plainly."""
    k = int(layer_of.max()) + 1
    n = len(layer_of)
    best = {(1 << int(layer_of[s]), s): float(entry[s]) for s in range(n)}
    for size in range(1, k):
        nxt = {}
        for (mask, s), c in best.items():
            if bin(mask).count("1") != size:
                continue
            for t in range(n):
                j = int(layer_of[t])
                if mask >> j & 1:
                    continue
                key = (mask | 1 << j, t)
                v = c + float(between[s, t])
                if v < nxt.get(key, np.inf):
                    nxt[key] = v
        best = nxt
    return min(best.values())


def random_instance(rng, k, zones_per_item=1, directed=0.3):
    n = k * zones_per_item
    pts = rng.uniform(0, 1000, (n + 1, 2))
    d = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    d *= 1 + directed * rng.uniform(size=d.shape)  # asymmetric: currents, one-way moves
    np.fill_diagonal(d, 0.0)
    return d[0, 1:].copy(), d[1:, 1:].copy(), np.repeat(np.arange(k), zones_per_item)


@pytest.mark.parametrize("zones_per_item", [1, 3])
def test_heuristic_close_to_exact_on_random_grids(zones_per_item):
    rng = np.random.default_rng(7)
    gaps = []
    for _ in range(20):
        entry, between, layer_of = random_instance(rng, 8, zones_per_item)
        seq = heuristic_order(entry, between, layer_of)
        assert sorted(layer_of[seq]) == list(range(8))  # every item once
        got = path_cost(entry, between, seq)
        best = exact_cost(entry, between, layer_of)
        assert got >= best - 1e-6
        gaps.append(got / best - 1)
    assert np.mean(gaps) < 0.03, gaps
    assert max(gaps) < 0.15, gaps


def test_heuristic_never_paints_itself_into_a_corner():
    """One-way chain 0 -> 1 -> ... -> k-1 plus cheap returns to nowhere: the nearest item
    first (the far end, cheap to enter) would strand the rest; the guard takes the chain."""
    k = 15
    between = np.full((k, k), np.inf)
    for i in range(k - 1):
        between[i, i + 1] = 10.0
    np.fill_diagonal(between, 0.0)
    entry = np.full(k, 1000.0)
    entry[k - 1] = 1.0  # the end of the chain is the cheapest to enter, and a trap
    seq = heuristic_order(entry, between, np.arange(k))
    assert seq == list(range(k))


def test_unorderable_items_give_none():
    between = np.array([[0.0, np.inf], [np.inf, 0.0]])
    assert heuristic_order(np.array([1.0, 1.0]), between, np.arange(2)) is None


def _visit_costs(r, queries, exact_limit):
    r.exact_limit = exact_limit
    return [r.query(q).cost for q in queries]


def test_bay_visits_heuristic_within_3_percent_of_exact():
    """Visits of 10 and 13 bay zones, forced through the heuristic, against Held-Karp."""
    rng = np.random.default_rng(3)
    with Reasoner(load_mission(BAY)) as r:
        zones = [z for z in r.mission.zones if z != r.mission.start]
        queries = [f"visit {', '.join(rng.choice(zones, 10, replace=False))}"
                   for _ in range(12)]
        queries += [f"visit {', '.join(rng.choice(zones, 13, replace=False))}"
                    for _ in range(2)]
        plans = [r.query(q) for q in queries[:1]]
        r.exact_limit = 1
        heuristic = [r.query(q) for q in queries]
        exact = _visit_costs(r, queries, 13)
    assert not plans[0].optimal is False  # 10 items: exact by default
    assert all(not p.optimal and any("heuristic" in n for n in p.notes) for p in heuristic)
    gaps = [h.cost / e - 1 for h, e in zip(heuristic, exact)]
    assert min(gaps) >= -1e-9, gaps  # the exact order is never beaten
    assert np.mean(gaps) < 0.03, gaps


def test_bay_visit_all_plans_every_zone_with_a_note():
    with Reasoner(load_mission(BAY)) as r:
        plan = r.query("visit all")
    assert set(plan.route) == set(r.mission.zones)
    assert plan.optimal is False and plan.to_dict()["notes"] == list(plan.notes)
    assert "heuristic" in plan.table()


def test_time_grows_about_quadratically():
    """Doubling the items multiplies the time by about 4 (O(k^2) per pass), well under the 8
    of a cubic search; the best of two runs each, on a shared machine."""
    rng = np.random.default_rng(11)
    small, large = random_instance(rng, 120), random_instance(rng, 240)

    def best_time(inst):
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            heuristic_order(*inst)
            times.append(time.perf_counter() - t0)
        return min(times)
    ratio = best_time(large) / best_time(small)
    assert ratio < 6.5, ratio
