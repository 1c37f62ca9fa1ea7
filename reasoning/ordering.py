"""The order of many items of one ``visit`` or ``survey`` goal: a heuristic for an open,
asymmetric travelling-salesman path where each item may be entered at one of several zones.

The exact order (Held-Karp, in :mod:`reasoning.planner`) is exponential; beyond its limit the
planner calls :func:`heuristic_order`:

1. *nearest neighbour*: from where the vehicle stands, take next the item whose nearest zone
   is cheapest to reach, among the items from which every item still left can be reached
   (so the order never paints itself into a corner on a directed graph). One step costs
   O(z S) for S candidate zones (slots) and z zones of the current item, O(k S) in all;
   the reachability guard is kept up to date in O(k) per step.
2. *local search* with the zones fixed: 2-opt (reverse a stretch) and Or-opt (move a stretch
   of 1 to 3 items elsewhere, forwards or reversed) while a move helps. Costs are asymmetric,
   so a reversed stretch is priced with prefix sums of the backward costs; each pass is
   O(k^2), evaluated with numpy one row at a time.
   A single item moves with any of its zones, which also re-chooses its zone in place.
3. the zone of each item re-chosen exactly for the new order (a Viterbi pass), then 2 again,
   until nothing changes.

For few items, steps 1-3 run from up to :data:`MAX_STARTS` first items, the cheapest to enter, and the best order is kept; the work
stays O(k^2) per pass since the number of starts shrinks as 1/k.

Examples
--------
Four single-zone items on a line, entered from the left end: the order is left to right.

>>> import numpy as np
>>> x = np.array([3.0, 1.0, 4.0, 2.0])
>>> between = np.abs(x[:, None] - x[None, :])
>>> heuristic_order(x.copy(), between, np.arange(4))
[1, 3, 0, 2]
"""

from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ["heuristic_order", "path_cost", "MAX_ROUNDS", "MAX_PASSES"]

MAX_ROUNDS = 4  # local search, then zones re-chosen: at most this many times
MAX_PASSES = 12  # improving passes of the local search per round
MAX_STARTS = 8  # nearest-neighbour orders begun at different first items, for few items
_MULTI_START_ITEMS = 400  # starts = min(MAX_STARTS, this // items): at least one
_SEGMENT = 3  # longest stretch an Or-opt move carries


def path_cost(entry: np.ndarray, between: np.ndarray, seq) -> float:
    """Cost of visiting the slots ``seq`` in order: ``entry`` of the first, then ``between``."""
    seq = list(seq)
    total = float(entry[seq[0]])
    for a, b in zip(seq, seq[1:]):
        total += float(between[a, b])
    return total


def heuristic_order(entry: np.ndarray, between: np.ndarray, layer_of: np.ndarray
                    ) -> Optional[list[int]]:
    """A good order of the items, as one slot (candidate zone) per item.

    Parameters
    ----------
    entry : ndarray, shape (S,)
        Cost of reaching each slot first, from where the goal starts (inf: unreachable).
    between : ndarray, shape (S, S)
        Route cost from slot to slot (inf: unreachable).
    layer_of : ndarray of int, shape (S,)
        The item of each slot; the slots of an item are contiguous and items numbered
        0..k-1 in slot order.

    Returns
    -------
    list of int or None
        The slots to enter, in visiting order, one per item; None when no order was found.
    """
    k = int(layer_of[-1]) + 1
    starts = np.flatnonzero(np.r_[True, layer_of[1:] != layer_of[:-1]])
    ends = np.r_[starts[1:], len(layer_of)]
    best = None
    with np.errstate(invalid="ignore", over="ignore"):
        # Several starts when they are cheap: the nearest-neighbour order begun at each of the
        # few items cheapest to enter first (one start only beyond _MULTI_START_ITEMS items).
        per_item = np.minimum.reduceat(entry, starts)
        firsts = [int(j) for j in np.argsort(per_item, kind="stable")
                  if np.isfinite(per_item[j])]
        n_starts = max(1, min(MAX_STARTS, _MULTI_START_ITEMS // max(k, 1)))
        for first in firsts[:n_starts]:
            seq = _nearest_neighbour(entry, between, layer_of, first)
            if seq is None:
                continue
            seq = _improve(entry, between, seq, layer_of, starts, ends)
            if best is None or path_cost(entry, between, seq) < path_cost(entry, between, best):
                best = seq
    return best


def _improve(entry, between, seq, layer_of, starts, ends) -> list[int]:
    for _ in range(MAX_ROUNDS):
        seq = _local_search(entry, between, seq, layer_of, starts, ends)
        better = _choose_slots(entry, between, [int(layer_of[x]) for x in seq], starts, ends)
        if better is None or better == seq or \
                path_cost(entry, between, better) >= path_cost(entry, between, seq) - 1e-9:
            break
        seq = better
    return seq


def _nearest_neighbour(entry, between, layer_of, first: Optional[int] = None
                       ) -> Optional[list[int]]:
    k = int(layer_of[-1]) + 1
    starts = np.flatnonzero(np.r_[True, layer_of[1:] != layer_of[:-1]])
    finite = np.isfinite(between)
    # reach[a, b]: some zone of item a leads to some zone of item b
    reach = np.logical_or.reduceat(np.logical_or.reduceat(finite, starts, axis=0), starts, axis=1)
    cut = ~reach
    np.fill_diagonal(cut, False)
    blocked = cut.sum(axis=1)  # items left that item j cannot lead to
    left = np.ones(k, dtype=bool)
    value = entry.astype(float)
    seq: list[int] = []
    for _ in range(k):
        per_item = np.minimum.reduceat(value, starts)
        live = left & np.isfinite(per_item)
        eligible = live & (blocked == 0)
        pool = eligible if eligible.any() else live  # no safe item: take the nearest anyway
        if not pool.any():
            return None
        if first is not None and not seq and pool[first]:
            j = first
        else:
            j = int(np.flatnonzero(pool)[np.argmin(per_item[pool])])
        lo = starts[j]
        hi = starts[j + 1] if j + 1 < k else len(layer_of)
        s = lo + int(np.argmin(value[lo:hi]))
        seq.append(int(s))
        left[j] = False
        blocked -= cut[:, j]
        value = value[s] + between[s]  # the vehicle now stands at slot s
        value[~left[layer_of]] = np.inf
    return seq


def _local_search(entry, between, seq: list[int], layer_of, starts, ends) -> list[int]:
    s = np.asarray(seq, dtype=np.int64)
    for _ in range(MAX_PASSES):
        s, moved = _two_opt_pass(entry, between, s)
        s, moved_or = _or_opt_pass(entry, between, s, layer_of, starts, ends)
        if not (moved or moved_or):
            break
    return [int(x) for x in s]


def _tol(entry, between, s) -> float:
    return 1e-9 * max(1.0, abs(path_cost(entry, between, s)))


def _two_opt_pass(entry, between, s: np.ndarray):
    """Reverse stretches s[i..j] while that helps; (order, whether something moved)."""
    k = len(s)
    if k < 3:
        return s, False
    moved = False
    tol = _tol(entry, between, s)
    i = 0
    fresh = True
    while i < k - 1:
        if fresh:  # prefix sums of the forward and backward costs along the order
            fwd = between[s[:-1], s[1:]]
            bwd = between[s[1:], s[:-1]]
            bad = ~np.isfinite(bwd)
            pf = np.r_[0.0, np.cumsum(fwd)]
            pb = np.r_[0.0, np.cumsum(np.where(bad, 0.0, bwd))]
            pbad = np.r_[0, np.cumsum(bad)]
            fresh = False
        j = np.arange(i + 1, k)
        if i == 0:
            old_in, new_in = entry[s[0]], entry[s[j]]
        else:
            old_in, new_in = between[s[i - 1], s[i]], between[s[i - 1], s[j]]
        nxt = s[np.minimum(j + 1, k - 1)]
        last = j == k - 1
        old_out = np.where(last, 0.0, between[s[j], nxt])
        new_out = np.where(last, 0.0, between[s[i], nxt])
        delta = (new_in + (pb[j] - pb[i]) + new_out) - (old_in + (pf[j] - pf[i]) + old_out)
        delta[(pbad[j] - pbad[i]) > 0] = np.inf
        best = int(np.argmin(delta))
        if delta[best] < -tol:
            jj = int(j[best])
            s = s.copy()
            s[i:jj + 1] = s[i:jj + 1][::-1]
            moved = fresh = True
        else:
            i += 1
    return s, moved


def _or_opt_pass(entry, between, s: np.ndarray, layer_of, starts, ends):
    """Move stretches of 1.._SEGMENT items elsewhere (either way round) while that helps; a
    single item moves with any of its zones (which also re-chooses a zone in place)."""
    k = len(s)
    moved = False
    tol = _tol(entry, between, s)
    for length in range(1, min(_SEGMENT, k - 1) + 1):
        i = 0
        while i + length <= k:
            seg = s[i:i + length]
            rest = np.concatenate((s[:i], s[i + length:]))
            a = int(s[i - 1]) if i > 0 else None
            b = int(s[i + length]) if i + length < k else None
            link_in = entry[seg[0]] if a is None else between[a, seg[0]]
            link_out = 0.0 if b is None else between[seg[-1], b]
            if b is None:
                bridge = 0.0
            else:
                bridge = entry[b] if a is None else between[a, b]
            if not np.isfinite(bridge):
                i += 1
                continue
            gain = link_in + link_out - bridge
            inner_f = float(between[seg[:-1], seg[1:]].sum())
            inner_b = float(between[seg[1:], seg[:-1]].sum())
            # the link each insertion point breaks: start -> rest[0], rest[p-1] -> rest[p], none
            broken = np.zeros(len(rest) + 1)
            broken[0] = entry[rest[0]]
            broken[1:-1] = between[rest[:-1], rest[1:]]
            best_delta, best = -tol, None
            if length == 1:
                j = int(layer_of[seg[0]])
                cand = np.arange(starts[j], ends[j])
                into = np.empty((len(cand), len(rest) + 1))
                into[:, 0] = entry[cand]
                into[:, 1:] = between[np.ix_(rest, cand)].T
                out = np.zeros((len(cand), len(rest) + 1))
                out[:, :-1] = between[np.ix_(cand, rest)]
                delta = into + out - broken[None, :] - gain
                delta[cand == seg[0], i] = np.inf  # the same zone back where it was
                delta[~np.isfinite(delta)] = np.inf
                c, p = np.unravel_index(int(np.argmin(delta)), delta.shape)
                if delta[c, p] < best_delta:
                    s = np.concatenate((rest[:p], [cand[c]], rest[p:]))
                    moved = True
                else:
                    i += 1
                continue
            for rev in (False, True):
                head, tail = (seg[-1], seg[0]) if rev else (seg[0], seg[-1])
                inner = (inner_b - inner_f) if rev else 0.0
                if not np.isfinite(inner):
                    continue
                into = np.empty(len(rest) + 1)  # insertion before rest[p] (p = len: at the end)
                into[0] = entry[head]
                into[1:] = between[rest, head]
                out = np.zeros(len(rest) + 1)
                out[:-1] = between[tail, rest]
                delta = into + out - broken + inner - gain
                if not rev:
                    delta[i] = np.inf  # back where it was: no move
                delta[~np.isfinite(delta)] = np.inf
                p = int(np.argmin(delta))
                if delta[p] < best_delta:
                    best_delta, best = float(delta[p]), (p, rev)
            if best is not None:
                p, rev = best
                s = np.concatenate((rest[:p], seg[::-1] if rev else seg, rest[p:]))
                moved = True
            else:
                i += 1
    return s, moved


def _choose_slots(entry, between, order: list[int], starts, ends) -> Optional[list[int]]:
    """The cheapest slot of each item for the item order ``order`` (exact, a Viterbi pass)."""
    cols = np.arange(starts[order[0]], ends[order[0]])
    cost = entry[cols].astype(float)
    back: list[tuple[np.ndarray, np.ndarray]] = []
    for j in order[1:]:
        nxt = np.arange(starts[j], ends[j])
        total = cost[:, None] + between[np.ix_(cols, nxt)]
        arg = total.argmin(axis=0)
        back.append((cols, arg))
        cost = total[arg, np.arange(len(nxt))]
        cols = nxt
    if not np.isfinite(cost).any():
        return None
    s = int(np.argmin(cost))
    seq = [int(cols[s])]
    for prev_cols, arg in reversed(back):
        s = int(arg[s])
        seq.append(int(prev_cols[s]))
    return seq[::-1]
