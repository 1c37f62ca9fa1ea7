"""Reachability of place/transition nets: breadth-first exploration of every reachable marking.

:func:`explore` fires every enabled transition of every reachable marking, in breadth-first
order, and reports what a validation needs: how many markings and firings the reachability graph
has, its deadlocks with a shortest firing trace to the first one, whether the net is safe, the
most tokens in a place, the transitions that are never enabled and the places that can be
marked. Markings are integer vectors with no bound on token counts; ``max_states`` stops the
exploration of an unbounded (or just huge) net, and the result then says it is incomplete.

How it is fast. A straightforward explorer keeps markings as tuples in a set and tests every
transition at every marking, one Python operation at a time. Here the markings are rows of a
numpy array and the queue of markings to expand is a slice of it, taken a batch at a time:

- enabling: one gather ``batch[:, input_place] >= weight`` over all input arcs and a
  ``logical_and.reduceat`` per transition;
- firing: ``successor = batch[row] + delta[transition]`` for every enabled (row, transition);
- seen set: each marking's 64-bit hash is linear in its tokens, so a successor's hash is its
  parent's plus a per-transition constant (no pass over the places); the hashes go through an
  open-addressing table held in numpy arrays and probed for the whole batch at once;
- exactness: every firing's successor is then compared with the stored marking its hash found,
  so a hash collision cannot merge two markings. A collision restarts the run with other hash
  coefficients; for 10**6 markings it happens about once in 10**7 runs.

Token counts are stored in the narrowest unsigned type that holds them (a byte per place for
most nets) and widened when a firing could overflow it. Memory is about ``places x (1 to 8)``
bytes plus some 60 bytes per marking (hash, breadth-first parent, table slots), e.g. 130 MB for
10**6 markings of 60 places. When few markings wait in the queue, as in long sequential nets,
numpy's per-call cost would dominate, so those are expanded by plain Python over the same
arrays. Both paths number markings in the same breadth-first order (queue order, then
transition order), so results never depend on batching.

Examples
--------
>>> from petri.ptnet import PtNet
>>> net = PtNet("two-phase")
>>> for p, tokens in [("ready", 2), ("busy", 0), ("done", 0)]:
...     _ = net.add_place(p, tokens)
>>> _ = net.add_transition("start"); _ = net.add_transition("finish")
>>> net.add_arc("ready", "start"); net.add_arc("start", "busy")
>>> net.add_arc("busy", "finish"); net.add_arc("finish", "done")
>>> r = explore(net)
>>> r.states, r.edges, r.deadlocks, r.deadlock_trace, r.safe, r.bound
(6, 6, 1, ['start', 'start', 'finish', 'finish'], False, 2)
>>> r.deadlock_marking
{'done': 2}
"""

from __future__ import annotations

import os
from array import array
from dataclasses import dataclass, field, replace
from typing import Mapping, Optional

import numpy as np

from . import _bfs_jit
from .ptnet import PtNet

#: Markings the numpy loop (:class:`_Exploration`) stores before the compiled one
#: (:mod:`petri._bfs_jit`) takes over, starting again. Measured on 2 busy cores: the numpy
#: loop does 350,000 to 1,000,000 markings a second, the compiled loop 1.2 to 2 times that
#: once compiled, but compiling it costs about 7 s of CPU for each token width on a machine's
#: first run (cached after, and warmed by ``python -m petri._bfs_jit`` at set-up). Below this
#: size a net is done in a few seconds without numba even being imported; above it the
#: compiled loop's speed is worth its start-up. 0: always the compiled loop (the tests that
#: check it against the numpy one).
PLAIN_FIRST = 1_000_000

__all__ = ["explore", "Reachability", "ReachabilityGraph", "DEFAULT_MAX_STATES",
           "default_max_memory", "state_bytes", "memory_text", "parse_memory"]

DEFAULT_MAX_STATES = 10_000_000


def default_max_memory() -> int:
    """The default memory budget of an exploration: a quarter of the machine's memory.

    >>> default_max_memory() > 0
    True
    """
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        total = 8 << 30
    return max(64 << 20, total // 4)


def parse_memory(text: str) -> int:
    """Read a memory size: bytes, or a number with K, M, G or T (powers of 1024; ``B``,
    ``iB`` suffixes allowed).

    >>> parse_memory("2G"), parse_memory("512MiB"), parse_memory("1000")
    (2147483648, 536870912, 1000)

    Raises
    ------
    ValueError
        If the text is not such a size or is below 1 byte.
    """
    s = text.strip().upper().removesuffix("B").removesuffix("I")
    shift = {"K": 10, "M": 20, "G": 30, "T": 40}.get(s[-1:], 0)
    number = s[:-1] if shift else s
    try:
        value = float(number)
    except ValueError:
        raise ValueError(f"expected a size such as 2G or 512M, got {text!r}") from None
    if not (value == value and value >= 1 and value * (1 << shift) < 1 << 62):
        raise ValueError(f"expected a size of at least 1 byte, got {text!r}")
    return int(value * (1 << shift))


def memory_text(n: int) -> str:
    """A byte count for people.

    >>> memory_text(3 << 30), memory_text(1536), memory_text(200)
    ('3.0 GiB', '1.5 KiB', '200 B')
    """
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << shift:
            return f"{n / (1 << shift):.1f} {unit}"
    return f"{n} B"


def state_bytes(n_places: int, itemsize: int = 1, graph: bool = False) -> int:
    """Bytes one stored marking may cost at the peak, for the memory budget.

    The marking row, its hash, parent and firing (each array doubles when it grows, so up to
    twice that), four hash-table slots of 16 bytes (load under 1/2, rebuilt at twice the
    size), and the graph's edges when kept.

    >>> state_bytes(10)
    124
    """
    row = max(1, n_places) * itemsize + 8 + 8 + 4
    return 2 * row + 64 + (64 if graph else 0)

# Below this estimated amount of work (queue length x (transitions + 20 x successors)) a batch
# is expanded in plain Python: a numpy batch costs some 50 us whatever its size.
SMALL_BATCH_WORK = 400
# Successor rows (bytes) materialised per numpy batch: big enough to amortise the calls, small
# enough to stay in cache-friendly sizes and sane memory.
BATCH_BYTES = 1 << 23
MAX_BATCH_STATES = 1 << 16

_UNSIGNED = (np.uint8, np.uint16, np.uint32, np.uint64)
_MASK64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15  # odd multiplier spreading hashes over the table's top bits
# The table value of a marking left out beyond max_states (and of a slot being claimed).
_DISCARDED = -2


@dataclass(frozen=True, eq=False)
class ReachabilityGraph:
    """The reachability graph itself, kept when :func:`explore` is called with ``graph=True``.

    State ``i`` is the ``i``-th marking in breadth-first order (0 is the initial marking).

    Attributes
    ----------
    places, transitions : tuple of str
        Column order of ``markings``; meaning of the numbers in ``edge_transitions``.
    markings : numpy.ndarray
        ``(states, places)`` token counts.
    edge_sources, edge_transitions, edge_targets : numpy.ndarray
        One entry per firing: state, transition index, successor state.
    """

    places: tuple
    transitions: tuple
    markings: np.ndarray
    edge_sources: np.ndarray
    edge_transitions: np.ndarray
    edge_targets: np.ndarray

    def marking(self, state: int) -> dict[str, int]:
        """The marked places of state ``state`` with their tokens."""
        row = self.markings[state]
        return {p: int(row[i]) for i, p in enumerate(self.places) if row[i]}

    def edges(self):
        """Iterate over firings as ``(state, transition id, successor)``."""
        for s, t, d in zip(self.edge_sources.tolist(), self.edge_transitions.tolist(),
                           self.edge_targets.tolist()):
            yield s, self.transitions[t], d

    def to_networkx(self):
        """A :class:`networkx.MultiDiGraph`: nodes are states with a ``marking`` attribute,
        edges are keyed by transition id."""
        import networkx as nx

        g = nx.MultiDiGraph()
        g.add_nodes_from((s, {"marking": self.marking(s)}) for s in range(len(self.markings)))
        g.add_edges_from((s, d, t) for s, t, d in self.edges())
        return g


@dataclass(frozen=True)
class Reachability:
    """What :func:`explore` found.

    When ``complete`` is False the exploration stopped at ``max_states`` markings (or at the
    memory budget, ``stopped_by`` says which): every
    stored marking was expanded, but firings that lead out of the stored ones are not counted,
    so ``edges``, ``bound`` and ``reachable_places`` are lower bounds and ``dead_transitions``
    an upper bound. ``deadlocks`` is exact for the stored markings.

    Attributes
    ----------
    states : int
        Reachable markings (stored ones when incomplete).
    edges : int
        Firings ``(marking, transition)`` in the reachability graph: each enabled transition of
        each marking counts once, self-loops and parallel firings included.
    deadlocks : int
        Markings where no transition is enabled.
    deadlock_trace : list of str or None
        Transition ids fired from the initial marking to the first deadlock in breadth-first
        order (so a shortest such trace); None when there is no deadlock.
    deadlock_marking : dict or None
        The marked places of that deadlock with their tokens.
    safe : bool
        No reachable marking puts more than one token in a place.
    bound : int
        Most tokens in one place over all reachable markings.
    max_marking_tokens : int
        Most tokens in one marking, all places together.
    place_bounds : dict[str, int]
        Most tokens each place ever holds; a place can be marked iff its bound is > 0.
    dead_transitions : list of str
        Transitions enabled in no reachable marking, in net order.
    complete : bool
        False when ``max_states`` stopped the exploration.
    max_states : int or None
        The limit the exploration ran with.
    stopped_by : str or None
        ``"states"`` or ``"memory"`` when incomplete (which limit was reached), else None.
    max_memory : int or None
        The memory budget the exploration ran with, bytes.
    graph : ReachabilityGraph or None
        The graph itself, when asked for.
    """

    states: int
    edges: int
    deadlocks: int
    deadlock_trace: Optional[list]
    deadlock_marking: Optional[dict]
    safe: bool
    bound: int
    max_marking_tokens: int
    place_bounds: dict
    dead_transitions: list
    complete: bool
    max_states: Optional[int]
    stopped_by: Optional[str] = None
    max_memory: Optional[int] = None
    graph: Optional[ReachabilityGraph] = field(default=None, compare=False)
    # Breadth-first tree (parent state, transition fired) and each place's first marking, to
    # rebuild shortest traces on demand.
    _parents: np.ndarray = field(default=None, repr=False, compare=False)
    _via: np.ndarray = field(default=None, repr=False, compare=False)
    _first_marked: dict = field(default=None, repr=False, compare=False)
    _transition_ids: tuple = field(default=(), repr=False, compare=False)

    @property
    def reachable_places(self) -> frozenset:
        """Places marked in at least one reachable marking."""
        return frozenset(p for p, b in self.place_bounds.items() if b > 0)

    def can_mark(self, places) -> bool:
        """Whether some reachable marking marks at least one of ``places`` (ids)."""
        unknown = [p for p in places if p not in self.place_bounds]
        if unknown:
            raise KeyError(f"unknown place(s): {', '.join(map(str, unknown))}")
        return any(self.place_bounds[p] > 0 for p in places)

    def trace_to(self, place: str) -> Optional[list]:
        """A shortest firing trace to a marking where ``place`` holds a token, or None.

        Raises
        ------
        KeyError
            If ``place`` is not a place of the net.
        """
        if place not in self.place_bounds:
            raise KeyError(f"unknown place: {place}")
        state = self._first_marked.get(place)
        return None if state is None else _trace(self._parents, self._via,
                                                 self._transition_ids, state)

    def to_dict(self) -> dict:
        """The JSON-able report: counts, deadlocks with their trace, bounds, dead transitions."""
        return {
            "status": "ok" if self.complete else "incomplete",
            "states": self.states, "edges": self.edges,
            "deadlocks": {"count": self.deadlocks, "trace": self.deadlock_trace,
                          "marking": self.deadlock_marking},
            "safe": self.safe, "bound": self.bound,
            "max_marking_tokens": self.max_marking_tokens,
            "dead_transitions": list(self.dead_transitions),
            "complete": self.complete, "max_states": self.max_states,
            "max_memory": self.max_memory, "stopped_by": self.stopped_by,
        }

    def limit_text(self) -> str:
        """What stopped an incomplete exploration, in words."""
        if self.stopped_by == "memory":
            return (f"stopped at {self.states} states by the memory budget of "
                    f"{memory_text(self.max_memory)}")
        return f"stopped at {self.max_states} states"

    def __str__(self) -> str:
        lines = [f"{self.states} states, {self.edges} edges"
                 + ("" if self.complete else f" (incomplete: {self.limit_text()})"),
                 f"deadlocks: {self.deadlocks}"
                 + (f", first after {' '.join(self.deadlock_trace) or '(nothing)'}"
                    if self.deadlock_trace is not None else ""),
                 f"safe: {'yes' if self.safe else 'no'}, bound {self.bound}",
                 f"dead transitions: {' '.join(self.dead_transitions) or 'none'}"]
        return "\n".join(lines)


def explore(net: PtNet, max_states: Optional[int] = DEFAULT_MAX_STATES, *,
            initial: Optional[Mapping[str, int]] = None, graph: bool = False,
            max_memory: Optional[int] = None) -> Reachability:
    """Explore every marking reachable from the initial one, breadth first.

    Parameters
    ----------
    net : PtNet
        The net; its transitions are fired by the P/T rule, annotations are ignored.
    max_states : int or None
        Stop storing markings beyond this many (the result is then incomplete); None for no
        limit, which never ends on an unbounded net.
    initial : dict, optional
        Tokens per place to start from instead of the net's initial marking (missing places
        hold 0).
    graph : bool
        Also keep the reachability graph (markings and firings) in the result.
    max_memory : int or None
        A memory budget in bytes: stop storing markings once they would cost more (see
        :func:`state_bytes`; the cost per marking grows with the places and the token type).
        None for no budget.

    Returns
    -------
    Reachability

    Raises
    ------
    ValueError
        If ``max_states`` or ``max_memory`` < 1, or ``initial`` names an unknown place or a
        negative count.
    OverflowError
        If a token count would pass 2**63.

    Examples
    --------
    An unbounded net: each firing of ``t`` adds a token to ``q``.

    >>> from petri.ptnet import PtNet
    >>> net = PtNet("counter"); _ = net.add_place("p", 1); _ = net.add_place("q")
    >>> _ = net.add_transition("t"); net.add_arc("p", "t"); net.add_arc("t", "p")
    >>> net.add_arc("t", "q", 2)
    >>> r = explore(net, max_states=100)
    >>> r.complete, r.states, r.edges, r.bound
    (False, 100, 99, 198)
    """
    if max_states is not None and (isinstance(max_states, bool) or not isinstance(max_states, int)
                                   or max_states < 1):
        raise ValueError(f"max_states must be an integer >= 1 or None, not {max_states!r}")
    if max_memory is not None and (isinstance(max_memory, bool) or
                                   not isinstance(max_memory, int) or max_memory < 1):
        raise ValueError(f"max_memory must be a number of bytes >= 1 or None, not "
                         f"{max_memory!r}")
    marking = net.initial_marking()
    if initial is not None:
        for p, tokens in initial.items():
            if p not in marking:
                raise ValueError(f"initial marking: unknown place {p!r}")
            if isinstance(tokens, bool) or not isinstance(tokens, int) or tokens < 0:
                raise ValueError(f"initial marking: {p} must hold an integer >= 0, "
                                 f"not {tokens!r}")
        marking = {p: initial.get(p, 0) for p in marking}
    compiled = _CompiledNet(net)
    start = list(marking.values())
    if graph or not _bfs_jit.available():
        return _explore_plain(compiled, start, max_states, graph, max_memory)
    if PLAIN_FIRST > 0 and (max_states is None or max_states > PLAIN_FIRST):
        # the numpy loop first: most nets end before numba would have loaded its loop
        first = _explore_plain(compiled, start, PLAIN_FIRST, False, max_memory)
        if first.complete or first.stopped_by == "memory":
            return replace(first, max_states=max_states)
        return _explore_compiled(compiled, start, max_states, max_memory)  # from the start
    if PLAIN_FIRST > 0:  # a limit the numpy loop reaches first
        return _explore_plain(compiled, start, max_states, False, max_memory)
    return _explore_compiled(compiled, start, max_states, max_memory)


def _explore_plain(compiled: "_CompiledNet", start: list, max_states: Optional[int],
                   graph: bool, max_memory: Optional[int]) -> Reachability:
    for seed in range(1, 5):
        try:
            return _Exploration(compiled, start, max_states, graph, seed, max_memory).run()
        except _HashCollision:
            continue  # a 64-bit collision: try with other hash coefficients
    raise RuntimeError("four independent 64-bit hash collisions: this should not happen")


# -- implementation -----------------------------------------------------------------------


def _explore_compiled(net: "_CompiledNet", initial: list, max_states: Optional[int],
                      max_memory: Optional[int]) -> Reachability:
    """The whole exploration in the compiled loop (:mod:`petri._bfs_jit`): no graph kept.

    The markings start in the narrowest unsigned type that holds the initial marking and
    the arc weights; a firing that would overflow it restarts the run one type wider.
    """
    n_p = net.n_places
    in_ptr = np.zeros(net.n_transitions + 1, dtype=np.int64)
    in_place, in_weight, d_ptr, d_place, d_value = [], [], [0], [], []
    for k in range(net.n_transitions):
        for i, w in net.py_inputs[k]:
            in_place.append(i), in_weight.append(w)
        in_ptr[k + 1] = len(in_place)
        for i, v in net.py_delta[k]:
            d_place.append(i), d_value.append(v)
        d_ptr.append(len(d_place))
    coefs = _hash_coefficients(n_p, 1)
    hash_delta = np.array([sum(v * coefs[i] for i, v in d) & _MASK64 for d in net.py_delta],
                          dtype=np.uint64)
    h0 = sum(m * c for m, c in zip(initial, coefs)) & _MASK64
    arrays = (np.asarray(in_ptr, np.int64), np.asarray(in_place, np.int64),
              np.asarray(in_weight, np.int64), np.asarray(d_ptr, np.int64),
              np.asarray(d_place, np.int64), np.asarray(d_value, np.int64), hash_delta)
    top0 = max(max(initial, default=0), net.max_weight)
    for dtype in _UNSIGNED:
        info = np.iinfo(dtype)
        if top0 > info.max:
            continue
        limit = max_states
        if max_memory is not None:
            cap = max(1, max_memory // state_bytes(n_p, info.bits // 8))
            limit = cap if limit is None else min(limit, cap)
        top = min(info.max, (1 << 62))
        out = _bfs_jit.bfs(np.array(initial, dtype=dtype), h0, *arrays,
                           -1 if limit is None else limit, top)
        if out[0] == _bfs_jit.OVERFLOW:
            if dtype == _UNSIGNED[-1]:
                raise OverflowError("a token count would pass 2**62")
            continue
        break
    (_, count, _expanded, edges, deadlocks, first_deadlock, complete, markings, parents,
     via) = out[:10]
    ever = out[10]
    rows = markings[:count]
    parents, via = parents[:count].copy(), via[:count].copy()
    if n_p:
        bounds_arr = rows.max(axis=0).astype(np.int64)
        marked = rows > 0
        first = np.where(marked.any(axis=0), np.argmax(marked, axis=0), -1)
        max_tokens = int(rows.sum(axis=1, dtype=np.uint64).max())
    else:
        bounds_arr, first, max_tokens = np.zeros(0, np.int64), np.zeros(0, np.int64), 0
    trace = marking = None
    if first_deadlock >= 0:
        trace = _trace(parents, via, net.transition_ids, int(first_deadlock))
        row = rows[first_deadlock]
        marking = {p: int(row[i]) for i, p in enumerate(net.place_ids) if row[i]}
    bounds = {p: int(b) for p, b in zip(net.place_ids, bounds_arr)}
    bound = max(bounds.values(), default=0)
    stopped_by = None
    if not complete:
        stopped_by = "states" if max_states is not None and limit >= max_states else "memory"
    return Reachability(
        states=int(count), edges=int(edges), deadlocks=int(deadlocks), deadlock_trace=trace,
        deadlock_marking=marking, safe=bound <= 1, bound=bound, max_marking_tokens=max_tokens,
        place_bounds=bounds,
        dead_transitions=[t for t, e in zip(net.transition_ids, ever) if not e],
        complete=bool(complete), max_states=max_states, stopped_by=stopped_by,
        max_memory=max_memory, graph=None, _parents=parents, _via=via,
        _first_marked={p: int(s) for p, s in zip(net.place_ids, first) if s >= 0},
        _transition_ids=net.transition_ids)


class _HashCollision(Exception):
    """Two different markings got the same 64-bit hash."""


def _hash_coefficients(n_places: int, seed: int) -> list:
    """Odd random 64-bit coefficients: the hash sum(tokens[p] * coef[p]) mod 2**64 is then
    universal (two given markings collide with probability about 2**-64)."""
    rng = np.random.default_rng(seed)
    return [int(c) << 1 | 1 for c in rng.integers(0, 1 << 63, n_places, dtype=np.int64)]


def _trace(parents: np.ndarray, via: np.ndarray, transition_ids: tuple, state: int) -> list:
    trace = []
    while state > 0:
        trace.append(transition_ids[via[state]])
        state = int(parents[state])
    trace.reverse()
    return trace


class _CompiledNet:
    """The net as arrays: input arcs sorted by transition, and each transition's delta."""

    def __init__(self, net: PtNet):
        self.place_ids = tuple(net.places)
        self.transition_ids = tuple(net.transitions)
        index = {p: i for i, p in enumerate(self.place_ids)}
        n_p, n_t = len(self.place_ids), len(self.transition_ids)
        arc_t, arc_p, arc_w = [], [], []
        delta = [dict() for _ in range(n_t)]
        for k, t in enumerate(self.transition_ids):
            for p, w in net.inputs(t).items():
                arc_t.append(k), arc_p.append(index[p]), arc_w.append(w)
                delta[k][index[p]] = delta[k].get(index[p], 0) - w
            for p, w in net.outputs(t).items():
                delta[k][index[p]] = delta[k].get(index[p], 0) + w
        self.n_places, self.n_transitions = n_p, n_t
        self.arc_places = np.array(arc_p, dtype=np.intp)
        self.arc_weights = arc_w
        has_input = np.zeros(n_t, dtype=bool)
        has_input[arc_t] = True
        # reduceat needs non-empty segments: transitions without inputs are always enabled.
        self.guarded = np.flatnonzero(has_input)
        self.all_guarded = bool(has_input.all())
        self.segment_starts = np.searchsorted(np.array(arc_t, dtype=np.intp), self.guarded)
        self.delta = np.zeros((n_t, n_p), dtype=np.int64)
        for k, d in enumerate(delta):
            for i, v in d.items():
                self.delta[k, i] = v
        # Plain-Python views for the small-batch path.
        self.py_inputs = [[] for _ in range(n_t)]
        for k, i, w in zip(arc_t, arc_p, arc_w):
            self.py_inputs[k].append((i, w))
        self.py_delta = [[(i, v) for i, v in d.items() if v] for d in delta]
        self.max_weight = max(arc_w, default=1)
        self.max_gain = int(self.delta.max(initial=0))
        self.n_arcs = len(arc_w)


class _StateTable:
    """Open-addressing hash table (linear probing) from a marking's 64-bit hash to its state.

    Held in two numpy arrays so that a whole batch is looked up and inserted with a few
    vectorised passes; load factor kept under 1/2. A key is the hash with its lowest bit set
    (:func:`_key`), so 0 can mark a free slot and a probe reads one array, not two.
    """

    def __init__(self, capacity: int):
        bits = 10
        while (1 << bits) < 2 * capacity:
            bits += 1
        self.bits = bits
        self.mask = (1 << bits) - 1
        self.shift = np.uint64(64 - bits)
        self.keys = np.zeros(1 << bits, dtype=np.uint64)
        self.values = np.full(1 << bits, _DISCARDED, dtype=np.int64)
        self.used = 0

    def home(self, keys: np.ndarray) -> np.ndarray:
        return ((keys * np.uint64(_GOLDEN)) >> self.shift).astype(np.intp)

    def probe(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Slot of each key, claiming a free slot for each key not in the table yet.

        Returns
        -------
        slots : numpy.ndarray
            The slot of each key; claimed slots hold ``_DISCARDED`` until the caller numbers
            them.
        new : numpy.ndarray
            Sorted indices of the first occurrence of each key claimed now.
        """
        table, values, mask = self.keys, self.values, self.mask
        final = np.empty(len(keys), dtype=np.intp)
        claimed = np.zeros(len(keys), dtype=bool)
        pending = np.arange(len(keys))
        slot, key = self.home(keys), keys
        while pending.size:
            held = table[slot]
            found = held == key
            free = np.flatnonzero(held == 0)
            if free.size:
                free_slots, free_keys = slot[free], key[free]
                # Several keys may race for one free slot: one wins, the others probe on.
                # Equal keys walk the same probe sequence in step, so they win together.
                table[free_slots] = free_keys
                won = free[table[free_slots] == free_keys]
                found[won] = True
                claimed[pending[won]] = True
            final[pending[found]] = slot[found]
            rest = ~found
            pending, slot, key = pending[rest], (slot[rest] + 1) & mask, key[rest]
        claimed = np.flatnonzero(claimed)
        if not len(claimed):
            return final, claimed
        # Keep the first firing that reached each claimed slot (ufunc.at is defined when an
        # index repeats, unlike plain fancy assignment).
        slots = final[claimed]
        values[slots] = len(keys)
        np.minimum.at(values, slots, claimed)
        new = claimed[values[slots] == claimed]
        values[slots] = _DISCARDED
        self.used += len(new)
        return final, new

    def rebuilt(self, keys: np.ndarray, capacity: int) -> "_StateTable":
        """A bigger table holding ``keys[i] -> i`` (distinct keys: the stored states)."""
        new = _StateTable(capacity)
        table, mask = new.keys, new.mask
        pending = np.arange(len(keys))
        slot, key = new.home(keys), keys
        while pending.size:
            free = table[slot] == 0
            table[slot[free]] = key[free]
            won = free & (table[slot] == key)
            new.values[slot[won]] = pending[won]
            rest = ~won
            pending, slot, key = pending[rest], (slot[rest] + 1) & mask, key[rest]
        new.used = len(keys)
        return new


def _key(hashes):
    """The table key of a hash: never 0, which marks a free slot. Two markings whose hashes
    differ only in the lowest bit share a key; the exactness check catches that like any
    other collision."""
    return hashes | np.uint64(1)


class _Exploration:
    """One breadth-first run. State ``i`` is row ``i`` of ``markings``; the queue is
    ``markings[expanded:count]``."""

    def __init__(self, net: _CompiledNet, initial: list, max_states: Optional[int],
                 keep_graph: bool, seed: int, max_memory: Optional[int] = None):
        self.net = net
        self.max_states = max_states
        self.max_memory = max_memory
        self.limit = max_states  # the state limit in force: max_states or the memory budget's
        self.stopped_by: Optional[str] = None
        self.keep_graph = keep_graph
        coefs = _hash_coefficients(net.n_places, seed)
        self.hash_delta_py = [sum(v * coefs[i] for i, v in d) & _MASK64 for d in net.py_delta]
        self.hash_delta = np.array(self.hash_delta_py, dtype=np.uint64)
        h0 = sum(m * c for m, c in zip(initial, coefs)) & _MASK64
        top = max(max(initial, default=0), net.max_weight)
        self.dtype = self._dtype_for(top + net.max_gain)
        self._set_dtype(self.dtype)
        capacity = 1024
        self.markings = np.zeros((capacity, net.n_places), dtype=self.dtype)
        self.hashes = np.zeros(capacity, dtype=np.uint64)
        self.parents = np.full(capacity, -1, dtype=np.int64)
        self.via = np.full(capacity, -1, dtype=np.int32)
        self.markings[0] = initial
        self.hashes[0] = h0
        self.count, self.expanded = 1, 0
        self.table = _StateTable(capacity).rebuilt(_key(self.hashes[:1]), capacity)
        self.edges = 0
        self.deadlocks = 0
        self.first_deadlock: Optional[int] = None
        self.ever_enabled = np.zeros(net.n_transitions, dtype=bool)
        self.place_bounds = np.array(initial, dtype=np.int64) if net.n_places else \
            np.zeros(0, dtype=np.int64)
        self.first_marked = np.where(self.place_bounds > 0, 0, -1)
        self.max_marking_tokens = sum(initial)
        self.complete = True
        self.graph_parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.mean_degree = 1.0

    # token storage

    @staticmethod
    def _dtype_for(value: int):
        for dtype in _UNSIGNED:
            if value <= np.iinfo(dtype).max:
                return dtype
        raise OverflowError(f"token count {value} does not fit in 64 bits")

    def _set_dtype(self, dtype) -> None:
        bits = np.iinfo(dtype).bits
        # Deltas in modular arithmetic: adding 2**bits - w takes w tokens away.
        self.delta = (self.net.delta % (1 << bits)).astype(dtype) if bits < 64 else \
            self.net.delta.astype(np.uint64)
        self.arc_weights = np.array(self.net.arc_weights, dtype=dtype)
        self.dtype = dtype
        self.limit = self.max_states
        if self.max_memory is not None:
            per_state = state_bytes(self.net.n_places, np.dtype(dtype).itemsize, self.keep_graph)
            cap = max(1, self.max_memory // per_state)
            if self.limit is None or cap < self.limit:
                self.limit = cap

    def _ensure_headroom(self) -> None:
        """Widen the token type before a firing could overflow it."""
        top = int(self.place_bounds.max(initial=0)) + self.net.max_gain
        if top > np.iinfo(self.dtype).max:
            if top >= 1 << 63:
                raise OverflowError("a token count would pass 2**63")
            dtype = self._dtype_for(top * 2)
            self._set_dtype(dtype)
            self.markings = self.markings.astype(dtype)

    def _reserve(self, extra: int) -> None:
        need = self.count + extra
        capacity = len(self.hashes)
        if need > capacity:
            while capacity < need:
                capacity *= 2
            # Rows past ``count`` are never read before being written: no need to fill them.
            for name in ("markings", "hashes", "parents", "via"):
                old = getattr(self, name)
                new = np.empty((capacity,) + old.shape[1:], dtype=old.dtype)
                new[:self.count] = old[:self.count]
                setattr(self, name, new)
        if 2 * (self.table.used + extra) > len(self.table.keys):
            self.table = self.table.rebuilt(_key(self.hashes[:self.count]),
                                            2 * (self.count + extra))

    # the loop

    def run(self) -> Reachability:
        net = self.net
        while self.expanded < self.count:
            self._ensure_headroom()
            waiting = self.count - self.expanded
            work_per_state = net.n_transitions + 20 * self.mean_degree
            if waiting * work_per_state <= SMALL_BATCH_WORK:
                self._expand_python()
            else:
                row_bytes = max(1, net.n_places) * np.dtype(self.dtype).itemsize
                n = BATCH_BYTES // int(row_bytes * max(1.0, self.mean_degree))
                self._expand_numpy(max(1, min(waiting, n, MAX_BATCH_STATES)))
        return self._result()

    def _append(self, rows: np.ndarray, hashes: np.ndarray, parents: np.ndarray,
                via: np.ndarray) -> None:
        """Store new states, numbered ``count``, ``count + 1``, ... in row order."""
        start, k = self.count, len(rows)
        self.markings[start:start + k] = rows
        self.hashes[start:start + k] = hashes
        self.parents[start:start + k] = parents
        self.via[start:start + k] = via
        self.count += k
        self._update_bounds(start)

    def _update_bounds(self, start: int) -> None:
        """Fold the states stored from ``start`` on into the place bounds."""
        if not self.net.n_places or start >= self.count:
            return
        rows = self.markings[start:self.count]
        row_max = rows.max(axis=0).astype(np.int64)
        newly = (row_max > 0) & (self.first_marked < 0)
        if newly.any():
            cols = np.flatnonzero(newly)
            self.first_marked[cols] = start + np.argmax(rows[:, cols] > 0, axis=0)
        np.maximum(self.place_bounds, row_max, out=self.place_bounds)
        self.max_marking_tokens = max(self.max_marking_tokens,
                                      int(rows.sum(axis=1, dtype=np.uint64).max()))

    def _expand_numpy(self, n: int) -> None:
        net = self.net
        first = self.expanded
        batch = self.markings[first:first + n]
        enabled = np.ones((n, net.n_transitions), dtype=bool)
        if net.n_arcs:
            tests = batch[:, net.arc_places] >= self.arc_weights
            segments = np.logical_and.reduceat(tests, net.segment_starts, axis=1)
            if net.all_guarded:
                enabled = segments
            else:
                enabled[:, net.guarded] = segments
        rows, transitions = np.nonzero(enabled)
        n_edges = len(rows)
        self.mean_degree = 0.8 * self.mean_degree + 0.2 * (n_edges / n)
        blocked = ~enabled.any(axis=1) if net.n_transitions else np.ones(n, dtype=bool)
        n_blocked = int(np.count_nonzero(blocked))
        if n_blocked:
            if self.first_deadlock is None:
                self.first_deadlock = first + int(np.argmax(blocked))
            self.deadlocks += n_blocked
        self.expanded += n
        if not n_edges:
            return
        self.ever_enabled[transitions] = True
        self._reserve(n_edges)
        batch = self.markings[first:first + n]
        hashes = self.hashes[first:first + n][rows] + self.hash_delta[transitions]
        successors = batch[rows] + self.delta[transitions]
        slots, new = self.table.probe(_key(hashes))
        if len(new):
            # New markings are numbered in the order of their first firing: breadth-first.
            room = len(new) if self.limit is None else max(0, self.limit - self.count)
            if room < len(new):
                self._stop()
            kept = new[:room]
            if len(kept):
                self.table.values[slots[kept]] = np.arange(self.count, self.count + len(kept))
                self._append(successors[kept], hashes[kept], first + rows[kept],
                             transitions[kept])
        targets = self.table.values[slots]
        counted = targets >= 0
        if not counted.all():
            rows, transitions, targets = rows[counted], transitions[counted], targets[counted]
            successors = successors[counted]
        # Exactness: the stored marking must be the successor itself, not a hash look-alike.
        if not np.array_equal(self.markings[targets], successors):
            raise _HashCollision()
        self.edges += len(targets)
        if self.keep_graph:
            self.graph_parts.append((first + rows, transitions.astype(np.int32), targets))

    def _expand_python(self) -> None:
        """Expand queued states one at a time while the queue stays short.

        Same numbering as the numpy path: states in queue order, transitions in net order.
        The place bounds are folded in from the stored rows at the end, in one numpy pass.
        """
        net = self.net
        inputs, deltas, hash_delta = net.py_inputs, net.py_delta, self.hash_delta_py
        n_t, n_p = net.n_transitions, net.n_places
        limit = self.limit
        # Only the highest count matters here (to widen the token type in time); the bounds
        # proper are folded in from the stored rows at the end.
        top = int(self.place_bounds.max(initial=0))
        start = self.count
        ever_enabled = [False] * n_t
        sources, fired, targets = [], [], []
        refresh = True
        most = int(np.iinfo(self.dtype).max)
        while self.expanded < self.count and \
                (self.count - self.expanded) * (n_t + 20 * self.mean_degree) <= SMALL_BATCH_WORK:
            if top + net.max_gain > most:
                self._update_bounds(start)
                start = self.count
                self._ensure_headroom()
                most = int(np.iinfo(self.dtype).max)
                refresh = True
            if self.count + n_t > len(self.hashes) or \
                    2 * (self.table.used + n_t) > len(self.table.keys):
                self._reserve(max(n_t, 64))
                refresh = True
            if refresh:
                # Memoryviews read and write single numbers several times faster than numpy
                # indexing; they are taken again whenever an array is replaced.
                table = self.table
                keys, values = memoryview(table.keys), memoryview(table.values)
                mask, shift = table.mask, 64 - table.bits
                markings = memoryview(self.markings.reshape(-1))
                code = markings.format
                stored_hashes = memoryview(self.hashes)
                parents, via = memoryview(self.parents), memoryview(self.via)
                refresh = False
            state = self.expanded
            marking = markings[state * n_p:(state + 1) * n_p].tolist()
            base_hash = stored_hashes[state]
            degree = 0
            for t, arcs in enumerate(inputs):
                for i, w in arcs:
                    if marking[i] < w:
                        break
                else:
                    degree += 1
                    ever_enabled[t] = True
                    successor = marking.copy()
                    for i, v in deltas[t]:
                        successor[i] += v
                    h = (base_hash + hash_delta[t]) & _MASK64
                    key = h | 1
                    slot = ((key * _GOLDEN) & _MASK64) >> shift
                    while True:
                        held = keys[slot]
                        if held == key or held == 0:
                            break
                        slot = (slot + 1) & mask
                    if held == 0:
                        keys[slot] = key
                        table.used += 1
                        if limit is not None and self.count >= limit:
                            values[slot] = _DISCARDED
                            self._stop()
                            continue
                        value = self.count
                        values[slot] = value
                        markings[value * n_p:(value + 1) * n_p] = array(code, successor)
                        stored_hashes[value] = h
                        parents[value] = state
                        via[value] = t
                        self.count += 1
                        for i, v in deltas[t]:
                            if v > 0 and successor[i] > top:
                                top = successor[i]
                    elif (value := values[slot]) == _DISCARDED:
                        continue
                    elif markings[value * n_p:(value + 1) * n_p].tolist() != successor:
                        raise _HashCollision()
                    self.edges += 1
                    if self.keep_graph:
                        sources.append(state), fired.append(t), targets.append(value)
            if degree == 0:
                self.deadlocks += 1
                if self.first_deadlock is None:
                    self.first_deadlock = state
            self.mean_degree = 0.9 * self.mean_degree + 0.1 * degree
            self.expanded += 1
        self._update_bounds(start)
        self.ever_enabled |= np.array(ever_enabled, dtype=bool)
        if self.keep_graph and sources:
            self.graph_parts.append((np.array(sources, dtype=np.int64),
                                     np.array(fired, dtype=np.int32),
                                     np.array(targets, dtype=np.int64)))

    def _stop(self) -> None:
        """A marking was left out: the exploration is incomplete; say which limit did it."""
        if self.complete:
            self.complete = False
            self.stopped_by = ("states" if self.max_states is not None and
                               self.limit >= self.max_states else "memory")

    def _result(self) -> Reachability:
        net = self.net
        n = self.count
        parents, via = self.parents[:n].copy(), self.via[:n].copy()
        trace = marking = None
        if self.first_deadlock is not None:
            trace = _trace(parents, via, net.transition_ids, self.first_deadlock)
            row = self.markings[self.first_deadlock]
            marking = {p: int(row[i]) for i, p in enumerate(net.place_ids) if row[i]}
        graph = None
        if self.keep_graph:
            parts = self.graph_parts or [(np.zeros(0, np.int64), np.zeros(0, np.int32),
                                          np.zeros(0, np.int64))]
            graph = ReachabilityGraph(
                net.place_ids, net.transition_ids, self.markings[:n].copy(),
                np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                np.concatenate([p[2] for p in parts]))
        bounds = {p: int(b) for p, b in zip(net.place_ids, self.place_bounds)}
        bound = max(bounds.values(), default=0)
        return Reachability(
            states=n, edges=self.edges, deadlocks=self.deadlocks, deadlock_trace=trace,
            deadlock_marking=marking, safe=bound <= 1, bound=bound,
            max_marking_tokens=self.max_marking_tokens, place_bounds=bounds,
            dead_transitions=[t for t, e in zip(net.transition_ids, self.ever_enabled) if not e],
            complete=self.complete, max_states=self.max_states, stopped_by=self.stopped_by,
            max_memory=self.max_memory, graph=graph,
            _parents=parents, _via=via,
            _first_marked={p: int(s) for p, s in zip(net.place_ids, self.first_marked)
                           if s >= 0},
            _transition_ids=net.transition_ids)
