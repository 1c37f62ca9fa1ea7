"""The breadth-first reachability loop compiled with numba (used by :mod:`petri.explore`).

One state at a time, as the plain Python loop would do it, but compiled: markings are rows of
one array, the seen set is an open-addressing table of state numbers keyed by the marking's
64-bit linear hash, and every hit is checked against the stored row, so the table is exact
(a hash collision only costs a longer probe). States are numbered in queue order and, for
each state, in net transition order: the same numbering as :func:`petri.explore.explore`'s
other paths.

What it costs: numba compiles the loop once for each token width (uint8, uint16, uint32,
uint64: the narrowest that holds the net's tokens) on first use, about 7 s of CPU each on the
2-core machine of docs/benchmarks.md, and caches it on disk (``cache=True``, in
``__pycache__`` beside this file, or ``NUMBA_CACHE_DIR``); the four cached widths load in
about a second together, numba's import included. Once running it explores 1.2 to 2 times as
fast as the numpy loop of :mod:`petri.explore`, which needs about a second for 500,000
markings: so :func:`petri.explore.explore` comes here only beyond
:data:`petri.explore.PLAIN_FIRST` markings, where that speed is worth the start-up.
``python -m petri._bfs_jit`` compiles every width ahead of time (``make setup`` runs it).
"""

from __future__ import annotations

import importlib.util

import numpy as np

__all__ = ["available", "bfs", "warm"]

OK, OVERFLOW = 0, 1


_AVAILABLE = importlib.util.find_spec("numba") is not None
_compiled = None  # numba is imported on first use: it costs a few tenths of a second


def available() -> bool:
    """Whether the compiled loop can be used (numba is installed)."""
    return _AVAILABLE


def _bfs(initial, h0, in_ptr, in_place, in_weight, d_ptr, d_place, d_value, hash_delta,
         limit, top):  # pragma: no cover - compiled; tested through explore()
    n_p = initial.shape[0]
    n_t = in_ptr.shape[0] - 1
    cap = 1024
    markings = np.empty((cap, n_p), initial.dtype)
    hashes = np.empty(cap, np.uint64)
    parents = np.full(cap, -1, np.int64)
    via = np.full(cap, -1, np.int32)
    markings[0, :] = initial
    hashes[0] = h0
    bits = 11
    size = 1 << bits
    mask = size - 1
    table = np.zeros(size, np.int64)  # state + 1; 0 = free
    keys = np.zeros(size, np.uint64)
    golden = np.uint64(0x9E3779B97F4A7C15)
    shift = np.uint64(64 - bits)
    slot = np.int64((h0 * golden) >> shift)
    table[slot] = 1
    keys[slot] = h0
    count = 1
    expanded = 0
    edges = 0
    deadlocks = 0
    first_deadlock = -1
    complete = True
    status = OK
    ever = np.zeros(n_t, np.bool_)
    succ = np.empty(n_p, initial.dtype)
    while expanded < count:
        s = expanded
        expanded += 1
        fired = 0
        for t in range(n_t):
            enabled = True
            for k in range(in_ptr[t], in_ptr[t + 1]):
                if markings[s, in_place[k]] < in_weight[k]:
                    enabled = False
                    break
            if not enabled:
                continue
            fired += 1
            ever[t] = True
            for i in range(n_p):
                succ[i] = markings[s, i]
            for k in range(d_ptr[t], d_ptr[t + 1]):
                v = np.int64(succ[d_place[k]]) + d_value[k]
                if v > top:
                    status = OVERFLOW
                    return (status, count, expanded, edges, deadlocks, first_deadlock,
                            complete, markings, parents, via, ever)
                succ[d_place[k]] = v
            h = hashes[s] + hash_delta[t]
            slot = np.int64((h * golden) >> shift)
            found = -1
            while table[slot] != 0:
                if keys[slot] == h:
                    other = table[slot] - 1
                    same = True
                    for i in range(n_p):
                        if markings[other, i] != succ[i]:
                            same = False
                            break
                    if same:
                        found = other
                        break
                slot = (slot + 1) & mask
            if found >= 0:
                edges += 1
                continue
            if limit >= 0 and count >= limit:
                complete = False  # left out: neither stored nor counted
                continue
            if count == cap:
                cap *= 2
                grown = np.empty((cap, n_p), initial.dtype)
                grown[:count] = markings[:count]
                markings = grown
                gh = np.empty(cap, np.uint64)
                gh[:count] = hashes[:count]
                hashes = gh
                gp = np.full(cap, -1, np.int64)
                gp[:count] = parents[:count]
                parents = gp
                gv = np.full(cap, -1, np.int32)
                gv[:count] = via[:count]
                via = gv
            markings[count, :] = succ
            hashes[count] = h
            parents[count] = s
            via[count] = t
            table[slot] = count + 1
            keys[slot] = h
            count += 1
            edges += 1
            if 2 * count > size:  # keep the load under 1/2: rebuild at twice the size
                bits += 1
                size = 1 << bits
                mask = size - 1
                shift = np.uint64(64 - bits)
                table = np.zeros(size, np.int64)
                keys = np.zeros(size, np.uint64)
                for j in range(count):
                    hj = hashes[j]
                    sl = np.int64((hj * golden) >> shift)
                    while table[sl] != 0:
                        sl = (sl + 1) & mask
                    table[sl] = j + 1
                    keys[sl] = hj
        if fired == 0:
            deadlocks += 1
            if first_deadlock < 0:
                first_deadlock = s
    return (status, count, expanded, edges, deadlocks, first_deadlock, complete, markings,
            parents, via, ever)


def bfs(initial: np.ndarray, h0: int, in_ptr, in_place, in_weight, d_ptr, d_place, d_value,
        hash_delta, limit, top):
    """Run the compiled loop; see the module docstring. ``limit`` < 0 for none; ``top`` the
    largest token count the markings' dtype holds (beyond it: status OVERFLOW)."""
    global _compiled
    if _compiled is None:
        import numba
        _compiled = numba.njit(cache=True, nogil=True)(_bfs)
    return _compiled(initial, np.uint64(h0), in_ptr, in_place, in_weight, d_ptr, d_place,
                     d_value, hash_delta, np.int64(limit), np.int64(top))


def warm() -> list:
    """Compile (or load from the cache) the loop for every token width; returns the widths.

    A one-place net with no transition, explored once per width: what set-up runs so that no
    user's first ``gozone validate --pnml`` waits for the compiler."""
    if not _AVAILABLE:
        return []
    empty = np.zeros(1, np.int64)
    done = []
    for dtype in (np.uint8, np.uint16, np.uint32, np.uint64):
        bfs(np.zeros(1, dtype), 0, empty, np.zeros(0, np.int64), np.zeros(0, np.int64),
            empty, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.uint64), -1,
            int(min(np.iinfo(dtype).max, 1 << 62)))
        done.append(np.dtype(dtype).name)
    return done


if __name__ == "__main__":  # pragma: no cover - the set-up's warm-up
    import time

    began = time.process_time()
    widths = warm()
    print(f"petri._bfs_jit: {', '.join(widths) or 'numba not installed, nothing'} compiled "
          f"or loaded in {time.process_time() - began:.1f} s of CPU")
