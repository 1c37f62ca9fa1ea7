"""The compiled Prolog text and the facts the engine passes through janus are the same facts."""

from __future__ import annotations

from pathlib import Path

import pytest

from reasoning import load_mission
from reasoning.compiler import compile_mission, prolog_float, quote_atom
from reasoning.engine import PrologMission, janus

ROOT = Path(__file__).resolve().parent.parent
PREDICATES = ["mission_name/1", "zone_count/1", "zone_ix/4", "zone_cycle/2", "cycle/2",
              "step/8", "adj/2", "zone/3", "travel/5"]


def all_facts(module: str, indicator: str) -> list:
    name, arity = indicator.split("/")
    goal = (f"functor(_H, {name}, {arity}), findall(_S, (clause_or_call({module}, _H), "
            "term_string(_H, _S)), L)")
    # clause_or_call: both sides compared through calls, so rules and facts are alike
    goal = goal.replace("clause_or_call(" + module + ", _H)", f"{module}:_H")
    return sorted(janus.query_once(goal)["L"])


@pytest.mark.parametrize("example", ["ty_colo.yaml", "bay.yaml"])
def test_text_and_janus_facts_agree(example):
    mission = load_mission(ROOT / "examples" / example)
    text_module = f"gz_text_{example.split('.')[0]}"
    janus.query_once("atom_string(_Id, IdS), setup_call_cleanup(open_string(T, _S), "
                     "load_files(_Id, [stream(_S), silent(true), imports([])]), close(_S))",
                     {"IdS": f"test://{text_module}", "T": compile_mission(mission, text_module)})
    try:
        with PrologMission(mission) as kb:
            for pred in PREDICATES:
                assert all_facts(text_module, pred) == all_facts(kb.module, pred), pred
            assert len(all_facts(kb.module, "step/8")) == len(mission.steps)
    finally:
        janus.query_once("atom_string(_Id, IdS), unload_file(_Id)",
                         {"IdS": f"test://{text_module}"})


def test_quoting_and_floats_read_back():
    for name in ["a1", "Zone_A", "it's", "back\\slash", "new\nline", "é"]:
        r = janus.query_once("term_string(T, S), atom(T), atom_string(T, A)",
                             {"S": quote_atom(name)})
        assert r["A"] == name
    for x in [0.0, 60.0, 1e-7, 1.5e300, -2.25, 123456789.125]:
        r = janus.query_once("term_string(T, S), float(T), X is T", {"S": prolog_float(x)})
        assert r["X"] == x


PARALLEL = """\
gozone: 1
name: parallel
zones: {a: [0, 0], b: [30, 0], c: [30, 30]}
cycles:
  t:
    - {from: a, to: b, heading: auto, until: {elapsed: 30}}
    - {from: b, to: c, heading: auto, until: {elapsed: 30}}
    - {from: c, to: a, heading: auto, until: {elapsed: 40}}
transitions:
  - {from: a, to: b, heading: auto, until: {elapsed: 50}, cost: 50}
"""


def test_path_answers_once_per_move_sequence_as_documented():
    """A leg and a transition both join a to b: path/4 gives [a, b] twice, once per move and
    each with its own cost (documented in gozone.pl); distinct/2 gives the zone list once."""
    from reasoning import parse_mission
    with PrologMission(parse_mission(PARALLEL, "parallel.yaml")) as kb:
        answers = kb.solutions("path(a, b, P, C)")
        assert sorted((tuple(a["P"]), a["C"]) for a in answers) == [(("a", "b"), 30.0),
                                                                     (("a", "b"), 50.0)]
        assert len(kb.solutions("distinct(P, path(a, b, P, _))")) == 1
        assert kb.call("shortest(a, b, P, C)")["C"] == 30.0
