"""PNML limits: only P/T nets and P/T arcs are read; the explorer's memory budget.

An inhibitor arc read as an ordinary arc turns a test into a consumption and the verdict is
wrong; so any other net type and any typed arc is bad input (exit 2 with the line).
"""

from __future__ import annotations

import json

import pytest

from cli.main import main
from petri.explore import explore, parse_memory, state_bytes
from petri.generators import philosophers
from petri.pnml import PnmlError, parse_pnml

_NET = """<?xml version="1.0"?>
<pnml xmlns="http://www.pnml.org/version-2009/grammar/pnml">
  <net id="n" type="{type}">
    <page id="pg">
      <place id="p"><initialMarking><text>1</text></initialMarking></place>
      <place id="q"><initialMarking><text>1</text></initialMarking></place>
      <place id="r"/>
      <transition id="t"/>
      <arc id="a1" source="p" target="t"/>
      <arc id="a2" source="q" target="t"{arc_attr}>{arc_child}</arc>
      <arc id="a3" source="t" target="r"/>
    </page>
  </net>
</pnml>
"""
PT = "http://www.pnml.org/version-2009/grammar/ptnet"


def _net(type=PT, arc_attr="", arc_child=""):
    return _NET.format(type=type, arc_attr=arc_attr, arc_child=arc_child)


def test_plain_pt_net_reads_and_fires():
    net = parse_pnml(_net())
    r = explore(net)
    assert (r.states, r.deadlocks) == (2, 1)
    assert r.deadlock_marking == {"r": 1}


@pytest.mark.parametrize("net_type", [
    "http://www.pnml.org/version-2009/grammar/inhibitorptnet",
    "http://www.pnml.org/version-2009/grammar/resetinhibitorptnet",
    "http://www.pnml.org/version-2009/grammar/resetptnet",
    "http://www.pnml.org/version-2009/grammar/symmetricnet",
    "http://www.pnml.org/version-2009/grammar/highlevelnet",
    "http://example.org/notaptnet",
])
def test_other_net_types_are_refused_with_the_line(net_type):
    with pytest.raises(PnmlError) as err:
        parse_pnml(_net(type=net_type), "m.pnml")
    assert str(err.value).startswith("m.pnml:3: net type")
    assert "not a P/T net" in str(err.value)


def test_a_net_without_a_type_is_refused():
    text = _net().replace(f' type="{PT}"', "")
    with pytest.raises(PnmlError, match="without a type"):
        parse_pnml(text, "m.pnml")


@pytest.mark.parametrize("arc_attr, arc_child", [
    ("", '<type value="inhibitor"/>'),
    ("", '<type value="reset"/>'),
    ("", '<type value="read"/>'),
    (' type="inhibitor"', ""),
    (' type="tapnInhibitor"', ""),
    ("", "<arctype><text>inhibitor</text></arctype>"),
])
def test_typed_arcs_are_refused(arc_attr, arc_child):
    with pytest.raises(PnmlError) as err:
        parse_pnml(_net(arc_attr=arc_attr, arc_child=arc_child), "m.pnml")
    assert str(err.value).startswith("m.pnml:10: arc a2 has type")


def test_normal_arc_type_is_a_pt_arc():
    net = parse_pnml(_net(arc_child='<type value="normal"/>'))
    assert explore(net).states == 2


def test_cli_refuses_an_inhibitor_net_with_exit_2(tmp_path, capsys):
    f = tmp_path / "inhib.pnml"
    f.write_text(_net(arc_child='<type value="inhibitor"/>'))
    assert main(["validate", "--pnml", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"gozone: error: {f}:10: arc a2 has type")


def test_memory_budget_stops_the_exploration_and_says_so():
    net = philosophers(10)  # 59,049 states
    per_state = state_bytes(len(net.places), 1)
    budget = 5000 * per_state
    r = explore(net, max_memory=budget)
    assert not r.complete and r.stopped_by == "memory"
    assert r.states <= 5000
    full = explore(net)
    assert full.complete and full.stopped_by is None and full.states == 59049
    by_count = explore(net, max_states=100, max_memory=1 << 40)
    assert by_count.stopped_by == "states" and by_count.states == 100


def test_memory_budget_scales_with_the_places():
    assert state_bytes(1000) > 10 * state_bytes(10)


def test_cli_max_memory_gives_an_incomplete_report_exit_3(tmp_path, capsys):
    from petri.pnml import write_pnml
    f = tmp_path / "phil.pnml"
    write_pnml(philosophers(10), str(f))
    code = main(["validate", "--pnml", str(f), "--max-memory", "200K", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 3 and doc["status"] == "incomplete"
    assert doc["safe"] is None and doc["dead_transitions"] is None
    assert "memory" in json.dumps(doc)


@pytest.mark.parametrize("text", ["", "x", "-1", "0", "1.5Q", "nan"])
def test_bad_memory_sizes_are_refused(text):
    with pytest.raises(ValueError):
        parse_memory(text)


def _mission_pnml(tmp_path, edit):
    import re
    from petri.mission_net import build_mission_net
    from petri.pnml import pnml_string
    from reasoning import Reasoner, load_mission
    mission = load_mission("examples/ty_colo.yaml")
    with Reasoner(mission) as reasoner:
        plan = reasoner.query("reach c1")
    text = pnml_string(build_mission_net(plan, mission).to_ptnet())
    changed = edit(text, re)
    assert changed != text
    f = tmp_path / "m.pnml"
    f.write_text(changed)
    return f


@pytest.mark.parametrize("edit, message", [
    # two tokens in the first step: two vehicles, or one vehicle twice
    (lambda t, re: re.sub(r"(<initialMarking>\s*<text>)1(</text>)", r"\g<1>2\2", t, count=1),
     "holds 2 tokens"),
    # the abort place marked at the start
    (lambda t, re: re.sub(r'(<place id="abort">)', r"\1<initialMarking><text>1</text>"
                                                    r"</initialMarking>", t, count=1),
     "abort place"),
    # an arc of weight 2
    (lambda t, re: re.sub(r"(<arc [^>]*>)", r"\1<inscription><text>2</text></inscription>",
                          t, count=1), "weight 2"),
])
def test_a_go_zone_pnml_that_is_no_mission_net_is_bad_input(tmp_path, capsys, edit, message):
    f = _mission_pnml(tmp_path, edit)
    assert main(["validate", "--pnml", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "internal" not in err[0]


def test_the_supervisor_refuses_a_multi_token_mission_net():
    from gozone_runtime.supervisor import Supervisor, UnrunnableNet
    from petri.mission_net import MissionNet, build_mission_net
    from reasoning import Reasoner, load_mission
    mission = load_mission("examples/ty_colo.yaml")
    with Reasoner(mission) as reasoner:
        net = build_mission_net(reasoner.query("reach c1"), mission)
    doc = net.to_dict()
    first = next(p for p in doc["places"] if p["tokens"] and p.get("role") == "step")
    first["tokens"] = 2
    with pytest.raises(UnrunnableNet, match="holds 2 tokens"):
        Supervisor(MissionNet.from_dict(doc))
