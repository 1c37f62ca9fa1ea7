"""The P/T layer of petri/: the net model, PNML reading and writing, and the reachability explorer.

The explorer is checked three ways: against SNAKES' StateGraph (the same reachability graph,
marking for marking and firing for firing) on random and hand-made nets, against the known
answers of the Model Checking Contest sample in ``../shared/mcc`` (skipped when absent), and
its numpy and plain-Python expansion paths against each other.
"""

from __future__ import annotations

import json
import math
import random
import re
from collections import Counter
from pathlib import Path

import networkx as nx
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import petri.explore as explore_module
from petri import _bfs_jit
from petri.explore import explore
from petri.generators import philosophers
from petri.pnml import PnmlError, parse_pnml, pnml_string, read_pnml, write_pnml
from petri.ptnet import PtNet

REPO = Path(__file__).resolve().parent.parent
MCC = REPO.parent / "shared" / "mcc"
# None of the sample is slow: the largest, SwimmingPool-PT-01 and Philosophers-PT-000010,
# explore in well under a second.
MCC_MODELS = sorted(p.name for p in MCC.iterdir() if (p / "model.pnml").is_file()) \
    if MCC.is_dir() else []


# -- helpers ------------------------------------------------------------------------------


def build(name: str, places: dict, transitions: dict) -> PtNet:
    """A net from ``{place: tokens}`` and ``{transition: (inputs, outputs)}`` weight dicts."""
    net = PtNet(name)
    for p, tokens in places.items():
        net.add_place(p, tokens)
    for t, (inputs, outputs) in transitions.items():
        net.add_transition(t)
        for p, w in inputs.items():
            net.add_arc(p, t, w)
        for p, w in outputs.items():
            net.add_arc(t, p, w)
    return net


def enabled(net: PtNet, marking: dict, t: str) -> bool:
    return all(marking[p] >= w for p, w in net.inputs(t).items())


def fire(net: PtNet, marking: dict, t: str) -> dict:
    assert enabled(net, marking, t), f"{t} is not enabled in {marking}"
    after = dict(marking)
    for p, w in net.inputs(t).items():
        after[p] -= w
    for p, w in net.outputs(t).items():
        after[p] += w
    return after


def snakes_graph(net: PtNet):
    """SNAKES' reachability graph as (markings, Counter of (source, transition, target))."""
    from snakes.nets import StateGraph

    graph = StateGraph(net.to_snakes())
    graph.build()
    places = list(net.places)

    def vector(state):
        marking = graph[state]
        return tuple(len(marking[p]) if p in marking else 0 for p in places)

    markings = {s: vector(s) for s in range(len(graph))}
    firings = Counter()
    for s in range(len(graph)):
        for succ, transition, _mode in graph.successors(s):
            firings[markings[s], transition.name, markings[succ]] += 1
    return markings, firings


def our_graph(result):
    g = result.graph
    vectors = [tuple(int(x) for x in row) for row in g.markings]
    firings = Counter((vectors[s], t, vectors[d]) for s, t, d in g.edges())
    return vectors, firings


def check_against_snakes(net: PtNet) -> None:
    result = explore(net, graph=True)
    markings, firings = snakes_graph(net)
    vectors, ours = our_graph(result)
    assert result.complete
    assert result.states == len(markings) == len(set(vectors))
    assert set(vectors) == set(markings.values())
    assert ours == firings
    assert result.edges == sum(firings.values())
    blocked = set(markings.values()) - {src for src, _t, _d in firings}
    assert result.deadlocks == len(blocked)
    assert result.safe == all(max(m, default=0) <= 1 for m in vectors)
    assert result.bound == max((max(m, default=0) for m in vectors), default=0)
    fired = {t for _s, t, _d in firings}
    assert result.dead_transitions == [t for t in net.transitions if t not in fired]
    if result.deadlocks:
        check_deadlock_trace(net, result)


def check_deadlock_trace(net: PtNet, result) -> None:
    """Replay the trace: it must end in a dead marking, and be as short as any."""
    marking = net.initial_marking()
    for t in result.deadlock_trace:
        marking = fire(net, marking, t)
    assert not any(enabled(net, marking, t) for t in net.transitions)
    assert {p: n for p, n in marking.items() if n} == result.deadlock_marking
    if result.graph is not None:
        g = result.graph
        dead = set(range(result.states)) - set(g.edge_sources.tolist())
        distances = nx.single_source_shortest_path_length(
            nx.DiGraph(list(zip(g.edge_sources.tolist(), g.edge_targets.tolist()))), 0) \
            if len(g.edge_sources) else {0: 0}
        assert len(result.deadlock_trace) == min(distances.get(s, math.inf) for s in dead)


@st.composite
def pt_nets(draw, max_places=6, max_extra_transitions=3):
    """Small P/T nets whose state spaces are finite but not tiny: mostly token-conserving
    transitions (each passes on about as many tokens as it takes, to 1-3 places), and one
    transition taking from each place so that tokens do not just pile up in sinks."""
    n_places = draw(st.integers(1, max_places))
    places = {f"p{i}": draw(st.sampled_from([0, 0, 1, 1, 2, 3])) for i in range(n_places)}
    names = list(places)
    firsts = names + [None] * draw(st.integers(0, max_extra_transitions))
    transitions = {}
    for j, first in enumerate(firsts):
        # SNAKES never fires a transition without inputs (see PtNet.to_snakes): give each one.
        inputs = draw(st.dictionaries(st.sampled_from(names), st.integers(1, 2),
                                      min_size=0 if first else 1, max_size=2))
        if first is not None:
            inputs[first] = draw(st.integers(1, 2))
        budget = sum(inputs.values()) + draw(st.sampled_from([-1, 0, 0, 0, 1]))
        targets = draw(st.lists(st.sampled_from(names), min_size=1, max_size=3, unique=True))
        outputs = {}
        for k, p in enumerate(targets):
            if budget <= 0:
                break
            w = budget if k == len(targets) - 1 else draw(st.integers(1, budget))
            outputs[p] = w
            budget -= w
        transitions[f"t{j}"] = (inputs, outputs)
    return build("random", places, transitions)


# -- the net model ------------------------------------------------------------------------


def test_net_model_checks_its_input():
    net = build("n", {"p": 1}, {"t": ({"p": 1}, {})})
    with pytest.raises(ValueError, match="already used"):
        net.add_place("t")
    with pytest.raises(ValueError, match="already exists"):
        net.add_arc("p", "t")
    with pytest.raises(ValueError, match="joins two places"):
        net.add_place("q"); net.add_arc("p", "q")
    with pytest.raises(ValueError, match="unknown node 'x'"):
        net.add_arc("x", "t")
    with pytest.raises(ValueError, match="integer >= 1"):
        net.add_arc("t", "q", 0)
    with pytest.raises(ValueError, match="integer >= 0"):
        net.add_place("r", -1)
    with pytest.raises(ValueError, match="integer >= 0"):
        net.add_place("r", True)


def test_dict_form_round_trip_keeps_annotations():
    net = build("n", {"a": 2, "b": 0}, {"t": ({"a": 2}, {"b": 1})})
    net.transitions["t"].annotations.update(interval=[0, 10.5], guard={"crosses": 20.0},
                                            action={"heading": 90})
    net.places["b"].annotations["role"] = "goal"
    d = net.to_dict()
    assert d["transitions"][0] == {"id": "t", "inputs": {"a": 2}, "outputs": {"b": 1},
                                   "interval": [0, 10.5], "guard": {"crosses": 20.0},
                                   "action": {"heading": 90}}
    assert PtNet.from_dict(json.loads(json.dumps(d))) == net
    twin = net.copy()
    assert twin == net and twin is not net
    twin.transitions["t"].annotations["interval"][1] = 99
    twin.add_arc("b", "t")
    assert net.transitions["t"].annotations["interval"] == [0, 10.5]
    assert net.inputs("t") == {"a": 2} and "b -> " not in str(net.transitions["t"])
    assert str(twin.transitions["t"]).startswith("t: a*2 + b -> b")


def test_snakes_conversion_round_trip():
    net = build("n", {"a": 3, "b": 0, "c": 1}, {"t": ({"a": 2, "c": 1}, {"b": 3}),
                                                 "u": ({"b": 1}, {"a": 1, "c": 1})})
    back = PtNet.from_snakes(net.to_snakes())
    assert back.initial_marking() == net.initial_marking()
    for t in net.transitions:
        assert back.inputs(t) == net.inputs(t) and back.outputs(t) == net.outputs(t)


def test_from_snakes_refuses_coloured_nets():
    from snakes.nets import PetriNet, Place, Transition, Variable

    coloured = PetriNet("c")
    coloured.add_place(Place("p", [1, 2]))
    with pytest.raises(ValueError, match="tokens other than dot"):
        PtNet.from_snakes(coloured)
    coloured = PetriNet("c")
    coloured.add_place(Place("p", []))
    coloured.add_transition(Transition("t"))
    coloured.add_input("p", "t", Variable("x"))
    with pytest.raises(ValueError, match="not a P/T arc"):
        PtNet.from_snakes(coloured)


# -- explorer against SNAKES --------------------------------------------------------------


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.filter_too_much,
                                                                  HealthCheck.too_slow])
@given(pt_nets())
def test_random_nets_agree_with_snakes(net):
    # SNAKES has no state limit: only nets known to be small are given to it.
    assume(explore(net, max_states=400).complete)
    check_against_snakes(net)


def medium_random_nets(count: int, seed: int = 2026) -> list:
    """Seeded random nets of 50 to 400 states, which hypothesis seldom reaches on its own."""
    rng = random.Random(seed)
    nets = []
    while len(nets) < count:
        n_places = rng.randint(4, 7)
        places = {f"p{i}": rng.choice([0, 1, 1, 2, 3]) for i in range(n_places)}
        names = list(places)
        transitions = {}
        for j in range(n_places + rng.randint(0, 3)):
            inputs = {names[j]: rng.randint(1, 2)} if j < n_places else {}
            for p in rng.sample(names, rng.randint(0 if inputs else 1, 2)):
                inputs[p] = inputs.get(p, 0) + 1
            budget = sum(inputs.values()) + rng.choice([-1, 0, 0, 0, 1])
            outputs = {}
            for p in rng.sample(names, rng.randint(1, 3)):
                if budget > 0:
                    w = rng.randint(1, budget)
                    outputs[p] = w
                    budget -= w
            transitions[f"t{j}"] = (inputs, outputs)
        net = build(f"medium-{len(nets)}", places, transitions)
        result = explore(net, max_states=400)
        if result.complete and result.states >= 50:
            nets.append(net)
    return nets


@pytest.mark.parametrize("net", medium_random_nets(12), ids=lambda net: net.id)
def test_medium_random_nets_agree_with_snakes(net):
    check_against_snakes(net)


HAND_MADE = {
    "weights": build("weights", {"a": 4, "b": 0, "c": 1},
                     {"split": ({"a": 2}, {"b": 3}), "join": ({"b": 2, "c": 1}, {"a": 1, "c": 1}),
                      "drain": ({"b": 3}, {})}),
    "self-loops": build("self-loops", {"p": 1, "q": 0},
                        {"read": ({"p": 1}, {"p": 1}), "move": ({"p": 1}, {"q": 1}),
                         "back": ({"q": 1}, {"p": 1}), "noop": ({"q": 1}, {"q": 1})}),
    "parallel firings": build("parallel", {"p": 2, "q": 0},
                              {"t1": ({"p": 1}, {"q": 1}), "t2": ({"p": 1}, {"q": 1})}),
    "mutex with deadlock": build("mutex", {"a": 1, "b": 1, "l1": 1, "l2": 1, "ha": 0, "hb": 0,
                                           "ca": 0, "cb": 0},
                                 {"a1": ({"a": 1, "l1": 1}, {"ha": 1}),
                                  "a2": ({"ha": 1, "l2": 1}, {"ca": 1}),
                                  "a3": ({"ca": 1}, {"a": 1, "l1": 1, "l2": 1}),
                                  "b1": ({"b": 1, "l2": 1}, {"hb": 1}),
                                  "b2": ({"hb": 1, "l1": 1}, {"cb": 1}),
                                  "b3": ({"cb": 1}, {"b": 1, "l1": 1, "l2": 1})}),
    "no transition": build("empty", {"p": 2}, {}),
    "source transition, bounded by a sink": build("source", {"cap": 3, "p": 0},
                                                  {"make": ({"cap": 1}, {"p": 1}),
                                                   "use": ({"p": 2}, {"cap": 2})}),
}


@pytest.mark.parametrize("name", HAND_MADE)
def test_hand_made_nets_agree_with_snakes(name):
    check_against_snakes(HAND_MADE[name])


def test_deadlock_trace_is_the_shortest_and_replays():
    # Two philosophers: the deadlock (each holds one lock) is two firings away.
    net = HAND_MADE["mutex with deadlock"]
    result = explore(net, graph=True)
    assert result.deadlocks == 1
    assert sorted(result.deadlock_trace) == ["a1", "b1"]
    assert result.deadlock_marking == {"ha": 1, "hb": 1}
    check_deadlock_trace(net, result)


def test_unbounded_net_stops_at_max_states():
    net = build("counter", {"p": 1, "q": 0}, {"t": ({"p": 1}, {"p": 1, "q": 3})})
    result = explore(net, max_states=1000)
    assert not result.complete and result.states == 1000
    assert result.edges == 999  # the last stored marking's firing leads out of the limit
    assert result.bound == 3 * 999 and not result.safe
    assert result.deadlocks == 0 and result.dead_transitions == []
    assert result.to_dict()["status"] == "incomplete"
    # The same net with room enough is still incomplete (it is infinite), never wrong.
    assert explore(net, max_states=1).states == 1


def test_bounded_net_exactly_at_the_limit_is_complete():
    net = build("chain", {"p": 5, "q": 0}, {"t": ({"p": 1}, {"q": 1})})
    assert explore(net, max_states=6).complete
    assert not explore(net, max_states=5).complete


def test_token_counts_beyond_a_byte_and_two_bytes():
    net = build("big", {"p": 70000, "q": 0}, {"t": ({"p": 300}, {"q": 1000})})
    result = explore(net)
    assert result.states == 70000 // 300 + 1
    assert result.place_bounds == {"p": 70000, "q": 1000 * (70000 // 300)}
    assert result.deadlock_marking == {"p": 70000 % 300, "q": 1000 * (70000 // 300)}
    counter = build("counter", {"p": 1, "q": 0}, {"t": ({"p": 1}, {"p": 1, "q": 200})})
    assert explore(counter, max_states=500).bound == 200 * 499


def test_transitions_without_inputs_are_always_enabled():
    # The P/T rule (and PNML, and the MCC) enable a transition with an empty preset in every
    # marking; SNAKES does not, so this is checked by hand.
    net = build("source", {"p": 0, "stop": 1}, {"make": ({}, {"p": 1}),
                                                "halt": ({"stop": 1}, {})})
    result = explore(net, max_states=50, graph=True)
    assert not result.complete and result.deadlocks == 0
    assert result.dead_transitions == []
    assert result.bound == int(result.graph.markings.max()) == 25  # 2 markings per level
    for s, t, d in result.graph.edges():
        assert result.graph.marking(d) == {
            p: n for p, n in fire(net, {"p": 0, "stop": 0, **result.graph.marking(s)},
                                  t).items() if n}


def test_nets_without_places_or_transitions():
    no_places = PtNet("n")
    no_places.add_transition("tick")
    no_places.add_transition("tock")
    result = explore(no_places)
    assert (result.states, result.edges, result.deadlocks, result.bound) == (1, 2, 0, 0)
    nothing = explore(PtNet("void"))
    assert (nothing.states, nothing.edges, nothing.deadlocks, nothing.deadlock_trace) == \
        (1, 0, 1, [])


def test_reachable_places_and_traces_to_them():
    net = build("line", {"a": 1, "b": 0, "c": 0, "never": 0},
                {"ab": ({"a": 1}, {"b": 1}), "bc": ({"b": 1}, {"c": 1}),
                 "stuck": ({"never": 1}, {"a": 1})})
    result = explore(net)
    assert result.reachable_places == {"a", "b", "c"}
    assert result.can_mark(["never", "c"]) and not result.can_mark(["never"])
    assert result.trace_to("c") == ["ab", "bc"] and result.trace_to("a") == []
    assert result.trace_to("never") is None
    assert result.dead_transitions == ["stuck"]
    with pytest.raises(KeyError):
        result.trace_to("nowhere")
    started = explore(net, initial={"b": 2})
    assert started.states == 3 and started.bound == 2
    with pytest.raises(ValueError, match="unknown place"):
        explore(net, initial={"x": 1})
    with pytest.raises(ValueError, match="max_states"):
        explore(net, max_states=0)


def _fingerprint(result):
    g = result.graph
    return (result.states, result.edges, result.deadlocks, result.deadlock_trace,
            result.place_bounds, result.dead_transitions, result.complete,
            result.max_marking_tokens, g.markings.tobytes(), g.edge_sources.tolist(),
            g.edge_transitions.tolist(), g.edge_targets.tolist(),
            {p: result.trace_to(p) for p in result.place_bounds})


def _path_variants(monkeypatch, net, max_states):
    """Explore with only numpy batches, only Python, and the default mix, small batches too."""
    results = []
    for small in (-1, explore_module.SMALL_BATCH_WORK, 10 ** 12):
        for batch in (explore_module.BATCH_BYTES, 256):
            monkeypatch.setattr(explore_module, "SMALL_BATCH_WORK", small)
            monkeypatch.setattr(explore_module, "BATCH_BYTES", batch)
            results.append(_fingerprint(explore(net, max_states=max_states, graph=True)))
    monkeypatch.undo()
    return results


@pytest.mark.parametrize("name,max_states", [("weights", None), ("mutex with deadlock", None),
                                             ("self-loops", None), ("no transition", None),
                                             ("counter", 300), ("philosophers", 200)])
def test_numpy_and_python_paths_number_states_alike(monkeypatch, name, max_states):
    nets = dict(HAND_MADE)
    nets["counter"] = build("counter", {"p": 1, "q": 0, "r": 2},
                            {"t": ({"p": 1}, {"p": 1, "q": 100}), "u": ({"q": 7, "r": 1},
                                                                        {"r": 2})})
    nets["philosophers"] = philosophers(6)
    results = _path_variants(monkeypatch, nets[name], max_states)
    assert all(r == results[0] for r in results[1:])


@pytest.mark.parametrize("small", [-1, 10 ** 12])
def test_hash_collisions_are_caught_and_the_run_restarted(monkeypatch, small):
    # Seed 1 gets coefficients all 1: the hash is then the token count, so most markings
    # collide; the exact check must notice and the run restart with the next seed.
    net = philosophers(4)
    monkeypatch.setattr(explore_module, "SMALL_BATCH_WORK", small)
    expected = _fingerprint(explore(net, graph=True))
    reference = _summary(explore_module._Exploration(
        explore_module._CompiledNet(net), list(net.initial_marking().values()), None, False,
        1).run())
    real = explore_module._hash_coefficients
    monkeypatch.setattr(explore_module, "_hash_coefficients",
                        lambda n, seed: [1] * n if seed == 1 else real(n, seed))
    assert _fingerprint(explore(net, graph=True)) == expected
    monkeypatch.setattr(explore_module, "_hash_coefficients", lambda n, seed: [1] * n)
    with pytest.raises(RuntimeError, match="collisions"):
        explore(net, graph=True)
    # The compiled loop compares every hash hit with the stored marking: colliding hashes
    # only make its probes longer, never its answer wrong.
    if _bfs_jit.available():
        explore_module.PLAIN_FIRST, saved = 0, explore_module.PLAIN_FIRST
        try:
            assert _summary(explore(net)) == reference
        finally:
            explore_module.PLAIN_FIRST = saved


def _summary(r):
    """Everything a Reachability says, traces to every place included."""
    return (r.states, r.edges, r.deadlocks, r.deadlock_trace, r.deadlock_marking, r.safe,
            r.bound, r.max_marking_tokens, r.place_bounds, r.dead_transitions, r.complete,
            {p: r.trace_to(p) for p in r.place_bounds})


@pytest.mark.skipif(not _bfs_jit.available(), reason="numba is not installed")
@pytest.mark.parametrize("max_states", [None, 1, 7, 300])
@pytest.mark.parametrize("name", ["weights", "mutex with deadlock", "self-loops",
                                  "no transition", "counter", "philosophers", "big tokens"])
def test_compiled_loop_agrees_with_the_numpy_explorer(name, max_states, monkeypatch):
    monkeypatch.setattr(explore_module, "PLAIN_FIRST", 0)  # the compiled loop, whatever size
    nets = dict(HAND_MADE)
    nets["counter"] = build("counter", {"p": 1, "q": 0, "r": 2},
                            {"t": ({"p": 1}, {"p": 1, "q": 100}), "u": ({"q": 7, "r": 1},
                                                                        {"r": 2})})
    nets["philosophers"] = philosophers(6)
    # Token counts that outgrow one byte, then two: the compiled loop restarts wider.
    nets["big tokens"] = build("big", {"p": 1, "q": 0},
                               {"t": ({"p": 1}, {"p": 1, "q": 251}), "u": ({"q": 9000}, {})})
    net = nets[name]
    if max_states is None and name in ("counter", "big tokens"):
        max_states = 5000  # unbounded nets
    compiled = explore(net, max_states=max_states)
    reference = explore_module._Exploration(
        explore_module._CompiledNet(net), list(net.initial_marking().values()), max_states,
        False, 1).run()
    assert _summary(compiled) == _summary(reference)


def test_generated_philosophers_have_three_to_the_n_states():
    result = explore(philosophers(8))
    assert (result.states, result.deadlocks, result.safe) == (3 ** 8, 2, True)
    check_deadlock_trace(philosophers(8), result)


# -- Model Checking Contest sample --------------------------------------------------------


def _mcc_params():
    if not MCC_MODELS:
        return [pytest.param(None, marks=pytest.mark.skip(reason=f"{MCC} is absent"))]
    return MCC_MODELS


@pytest.mark.parametrize("model", _mcc_params())
def test_mcc_model_matches_its_oracle(model):
    oracle = json.loads((MCC / model / "oracle.json").read_text())
    net = read_pnml(MCC / model / "model.pnml")
    result = explore(net)
    assert result.complete
    assert result.states == oracle["states"]
    assert result.edges == oracle["edges"]
    assert (result.deadlocks > 0) == oracle["deadlock"]
    assert result.deadlocks == oracle["deadlock_markings"]
    assert result.safe == oracle["safe"]
    assert result.bound == oracle["bound"]
    if "max_tokens_per_marking" in oracle:
        assert result.max_marking_tokens == oracle["max_tokens_per_marking"]
    if result.deadlocks:
        check_deadlock_trace(net, result)


def _small_mcc_params():
    small = [m for m in MCC_MODELS
             if json.loads((MCC / m / "oracle.json").read_text())["states"] <= 400]
    return small or [pytest.param(None, marks=pytest.mark.skip(reason=f"{MCC} is absent"))]


@pytest.mark.parametrize("model", _small_mcc_params())
def test_small_mcc_models_agree_with_snakes(model):
    check_against_snakes(read_pnml(MCC / model / "model.pnml"))


@pytest.mark.parametrize("model", _mcc_params())
def test_mcc_model_reads_as_a_plain_pt_net(model):
    path = MCC / model / "model.pnml"
    text = path.read_text(encoding="utf-8")
    net = read_pnml(path)
    # NUPN tool data, where present, states the sizes; otherwise count the elements.
    size = re.search(r'<size places="(\d+)" transitions="(\d+)" arcs="(\d+)"', text)
    if size:
        expected = tuple(int(x) for x in size.groups())
    else:
        expected = (len(re.findall(r"<place\b", text)), len(re.findall(r"<transition\b", text)),
                    len(re.findall(r"<arc\b", text)))
    assert (len(net.places), len(net.transitions), sum(1 for _ in net.arcs())) == expected
    assert net.id == model
    assert not net.annotations
    assert not any(p.annotations for p in net.places.values())
    assert not any(t.annotations for t in net.transitions.values())


# -- PNML ---------------------------------------------------------------------------------

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10 ** 12, 10 ** 12)
    | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner,
                                                                max_size=3),
    max_leaves=8)
annotations = st.dictionaries(st.text(max_size=8), json_values, max_size=3)
xml_text = st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=10)


@st.composite
def annotated_nets(draw):
    net = draw(pt_nets())
    net.name = draw(st.none() | xml_text)
    net.annotations = draw(annotations)
    for node in list(net.places.values()) + list(net.transitions.values()):
        node.name = draw(st.none() | xml_text)
        node.annotations = draw(annotations)
    return net


@settings(max_examples=80, deadline=None)
@given(annotated_nets())
def test_pnml_round_trip(net):
    back = parse_pnml(pnml_string(net))
    assert back == net
    assert list(back.places) == list(net.places)
    assert list(back.transitions) == list(net.transitions)
    assert sorted(back.arcs(), key=str) == sorted(net.arcs(), key=str)


def test_pnml_round_trip_through_a_file(tmp_path):
    net = HAND_MADE["weights"].copy()
    net.transitions["split"].annotations = {"interval": [0.0, math.inf],
                                            "guard": {"crosses": 20.0, "going": "deeper"},
                                            "action": {"heading": 90.0, "speed": 0.8}}
    net.places["a"].annotations = {"step": 1}
    net.places["a"].name = "leg a1 -> b1 <&>"
    path = tmp_path / "net.pnml"
    write_pnml(net, path)
    text = path.read_text(encoding="utf-8")
    assert 'type="http://www.pnml.org/version-2009/grammar/ptnet"' in text
    assert '<toolspecific tool="gozone" version="1">' in text
    back = read_pnml(path)
    assert back == net
    assert back.transitions["split"].annotations["interval"] == [0.0, math.inf]
    with open(path, "rb") as f:
        assert read_pnml(f) == net


def test_pnml_refuses_annotations_json_would_change():
    net = build("n", {"p": 0}, {})
    net.places["p"].annotations = {"set": {1, 2}}
    with pytest.raises(ValueError, match="not JSON data"):
        pnml_string(net)
    net.places["p"].annotations = {"keys": {1: "a"}}
    with pytest.raises(ValueError, match="not a string"):
        pnml_string(net)


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
]>
<pnml xmlns="http://www.pnml.org/version-2009/grammar/pnml">
 <net id="n" type="http://www.pnml.org/version-2009/grammar/ptnet"><page id="g">
  <place id="p"><name><text>&lol3;</text></name></place>
 </page></net>
</pnml>
"""


@pytest.mark.parametrize("doctype", [
    BILLION_LAUGHS,
    '<?xml version="1.0"?>\n<!DOCTYPE pnml SYSTEM "file:///etc/passwd">\n<pnml/>',
    '<!DOCTYPE pnml>\n<pnml/>',
])
def test_pnml_with_a_doctype_is_refused(doctype, tmp_path):
    path = tmp_path / "evil.pnml"
    path.write_text(doctype)
    with pytest.raises(PnmlError) as caught:
        read_pnml(path)
    error = caught.value
    assert "DOCTYPE" in error.message
    assert error.path == str(path) and error.line == doctype.count("\n", 0,
                                                                   doctype.index("<!DOCTYPE")) + 1
    assert str(error) == f"{path}:{error.line}: {error.message}"


def _pnml(body: str, net_type="http://www.pnml.org/version-2009/grammar/ptnet") -> str:
    return ('<?xml version="1.0"?>\n<pnml xmlns="http://www.pnml.org/version-2009/grammar/pnml">'
            f'\n<net id="n" type="{net_type}">\n{body}\n</net>\n</pnml>\n')


@pytest.mark.parametrize("body,message,line", [
    ('<page id="g">\n<place id="p"/>\n<arc id="a" source="p" target="t9"/>\n</page>',
     "arc a: unknown node 't9'", 6),
    ('<page id="g">\n<place id="p"/>\n<place id="q"/>\n<arc id="a" source="p" target="q"/>'
     '\n</page>', "arc a joins two places", 7),
    ('<page id="g">\n<place id="p"/>\n<place id="p"/>\n</page>', "id 'p' already used", 6),
    ('<page id="g">\n<place id="p"><initialMarking><text>two</text></initialMarking></place>'
     '\n</page>', "initial marking of place p must be an integer >= 0", 5),
    ('<page id="g">\n<place id="p"/><transition id="t"/>\n'
     '<arc id="a" source="p" target="t"><inscription><text>0</text></inscription></arc>\n</page>',
     "inscription of arc a must be an integer >= 1", 6),
    ('<page id="g">\n<place id="p">\n<toolspecific tool="gozone" version="1">'
     '<annotations>{bad json</annotations></toolspecific>\n</place>\n</page>',
     "gozone annotations are not JSON", 5),
    ('<page id="g">\n<place id="p">\n<toolspecific tool="gozone" version="2"/></place>\n</page>',
     "version '2' is not supported", 5),
    ('<page id="g">\n<place id="p">\n</page>', "not well-formed XML", 6),
])
def test_pnml_errors_say_where(body, message, line):
    with pytest.raises(PnmlError) as caught:
        parse_pnml(_pnml(body), "bad.pnml")
    assert message in caught.value.message
    assert caught.value.line == line
    assert str(caught.value).startswith(f"bad.pnml:{line}: ")


def test_pnml_other_net_types_and_missing_files_are_refused(tmp_path):
    with pytest.raises(PnmlError, match="is not a P/T net"):
        parse_pnml(_pnml("", "http://www.pnml.org/version-2009/grammar/symmetricnet"))
    with pytest.raises(PnmlError, match="no <net> element"):
        parse_pnml('<pnml xmlns="http://www.pnml.org/version-2009/grammar/pnml"/>')
    with pytest.raises(PnmlError, match="root element is <net>"):
        parse_pnml("<net/>")
    with pytest.raises(PnmlError) as caught:
        read_pnml(tmp_path / "missing.pnml")
    assert caught.value.line is None and "cannot read" in str(caught.value)


def test_pnml_pages_references_and_foreign_tool_data():
    text = _pnml("""
<name><text>two pages</text></name>
<toolspecific tool="gozone" version="1"><annotations>{"goal": "done"}</annotations></toolspecific>
<page id="top">
  <place id="start"><initialMarking><text> 2 </text></initialMarking>
    <graphics><position x="1" y="2"/></graphics>
    <toolspecific tool="editor" version="9"><place id="bogus"/></toolspecific></place>
  <transition id="go"><name><text>go</text></name></transition>
  <arc id="a1" source="start" target="go"><inscription><text>2</text></inscription></arc>
  <arc id="a2" source="go" target="ref-done"/>
  <page id="inner">
    <place id="done"/>
    <referencePlace id="ref-done" ref="done"/>
    <arc id="a3" source="go" target="done"/>
  </page>
</page>
<page id="second">
  <referenceTransition id="ref-go" ref="go"/>
  <referencePlace id="ref-ref-start" ref="ref-start"/>
  <referencePlace id="ref-start" ref="start"/>
  <arc id="a4" source="ref-ref-start" target="ref-go"/>
</page>""")
    net = parse_pnml(text)
    assert net.name == "two pages" and net.annotations == {"goal": "done"}
    assert list(net.places) == ["start", "done"] and list(net.transitions) == ["go"]
    assert net.initial_marking() == {"start": 2, "done": 0}
    # Parallel arcs (a1 and a4, a2 and a3) add up.
    assert net.inputs("go") == {"start": 3} and net.outputs("go") == {"done": 2}
    assert not net.places["start"].annotations


def test_pnml_without_namespace_and_several_nets():
    text = """<pnml>
  <net id="first" type="http://www.pnml.org/version-2009/grammar/ptnet"><page id="g">
    <place id="p"><initialMarking><text>1</text></initialMarking></place></page></net>
  <net id="second" type="http://www.pnml.org/version-2009/grammar/ptnet"><page id="g">
    <place id="q"/></page></net>
</pnml>"""
    assert list(parse_pnml(text).places) == ["p"]
    assert list(parse_pnml(text, net_id="second").places) == ["q"]
    with pytest.raises(PnmlError, match="no <net id='third'>"):
        parse_pnml(text, net_id="third")


def test_pnml_reads_a_big_net_quickly():
    net = philosophers(3000)  # 15000 places, 15000 transitions, 48000 arcs
    text = pnml_string(net)
    assert len(text) > 5_000_000
    back = parse_pnml(text)
    assert back == net


@pytest.mark.skipif(not _bfs_jit.available(), reason="numba is not installed")
@pytest.mark.parametrize("max_states", [None, 50, 100, 500])
def test_the_compiled_loop_takes_over_only_beyond_plain_first(monkeypatch, max_states):
    """Small nets never wait for numba's compiler; past PLAIN_FIRST markings the compiled
    loop starts again and gives the plain loop's answer."""
    calls = []
    real = _bfs_jit.bfs

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(_bfs_jit, "bfs", counted)
    net = philosophers(6)  # 729 markings
    reference = _summary(explore_module._Exploration(
        explore_module._CompiledNet(net), list(net.initial_marking().values()), max_states,
        False, 1).run())
    monkeypatch.setattr(explore_module, "PLAIN_FIRST", 1000)
    assert _summary(explore(net, max_states=max_states)) == reference and not calls
    monkeypatch.setattr(explore_module, "PLAIN_FIRST", 100)
    result = explore(net, max_states=max_states)
    assert _summary(result) == reference and result.max_states == max_states
    assert bool(calls) == (max_states is None or max_states > 100)
