"""Honest limits: every number bounded where it enters (exit 2 with file and line at check,
compile and query, never 4 and never a wrong "no route"), plans bounded by --max-steps (exit
3, before the memory is spent), `gozone check` warnings and --strict, and a "no route" that
names the avoided items cutting the route."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from reasoning import NoRoute, Reasoner, parse_mission
from reasoning.errors import LimitExceeded, MissionError
from reasoning.limits import MAX_COORDINATE, MAX_SECONDS

ROOT = Path(__file__).resolve().parent.parent
BAY = ROOT / "examples" / "bay.yaml"

TRIANGLE = """\
gozone: 1
name: tri
speed: SPEED
zones: {a: [0, 0], b: [10, 0], c: [CX, 10], dock: [0, -20]}
cycles:
  t:
    - {from: a, to: b, heading: auto, until: {elapsed: ELAPSED}, cost: COST}
    - {from: b, to: c, heading: auto, until: {elapsed: 10}, timeout: TIMEOUT}
    - {from: c, to: a, heading: auto, until: {crosses: DEPTH}}
transitions:
  - {from: a, to: dock, heading: auto, until: {elapsed: 20}}
  - {from: dock, to: a, heading: auto, until: {elapsed: 20}}
"""
DEFAULTS = {"SPEED": "1.0", "CX": "10", "ELAPSED": "10", "COST": "10", "TIMEOUT": "60",
            "DEPTH": "2.0"}


def triangle(**values) -> str:
    text = TRIANGLE
    for k, v in {**DEFAULTS, **values}.items():
        text = text.replace(k, str(v))
    return text


@pytest.fixture
def gozone(capsys, monkeypatch):
    """Run the CLI in this process (janus is already up); returns (code, stdout, stderr)."""
    from cli.main import main
    monkeypatch.delenv("GOZONE_DEBUG", raising=False)

    def run(*args):
        capsys.readouterr()
        code = main([str(a) for a in args])
        captured = capsys.readouterr()
        return code, captured.out, captured.err
    return run


def one_error_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gozone: error: "), stderr
    assert "Warning" not in stderr and "Traceback" not in stderr
    return lines[0]


EXTREMES = [  # (field, value, line of the error, words)
    ("COST", "1e308", 7, "cost"), ("COST", "5e307", 7, "cost"),
    ("COST", "1000000001", 7, "at most 1000000000"), ("COST", "-1", 7, "cost"),
    ("ELAPSED", "1e308", 7, "elapsed"), ("TIMEOUT", "1e300", 8, "timeout"),
    ("DEPTH", "1e308", 9, "crosses"), ("SPEED", "1e-300", 3, "speed"),
    ("SPEED", "1e308", 3, "speed"), ("CX", "1e300", 4, "east"), ("CX", "-5e307", 4, "east"),
    ("CX", "10000001", 4, "east"), ("ELAPSED", "1e-300", 7, "at least 0.001"),
    ("TIMEOUT", "5e-324", 8, "timeout"),
]


@pytest.mark.parametrize("field,value,line,word", EXTREMES)
def test_extreme_numbers_are_refused_where_they_enter(field, value, line, word):
    """Each out-of-range number is a MissionError at its own line, naming the field."""
    with pytest.raises(MissionError) as info:
        parse_mission(triangle(**{field: value}), "tri.yaml")
    assert info.value.line == line, str(info.value)
    assert word in info.value.message


def test_numbers_at_the_bounds_are_accepted_and_plan():
    """The largest cost and coordinate allowed still plan, with exact sums."""
    m = parse_mission(triangle(COST=repr(MAX_SECONDS), CX=repr(MAX_COORDINATE),
                               SPEED="100", ELAPSED="1e9", TIMEOUT="1e9"), "tri.yaml")
    with Reasoner(m) as r:
        plan = r.query("loop t 1000 times")
    lap = m.cycles["t"].lap_cost
    assert plan.cost == pytest.approx(1000 * lap, rel=1e-12)
    assert len(plan.steps) == 3000


def test_derived_cost_beyond_the_bound_is_refused():
    """Far zones at the slowest speed take longer than a step may last: refused at the leg."""
    text = triangle(CX="9999999", SPEED="0.001", COST="10")
    with pytest.raises(MissionError) as info:
        parse_mission(text, "tri.yaml")
    assert info.value.line == 8 and "more than the 1000000000 s" in info.value.message


@pytest.mark.parametrize("command", ["check", "compile", "query"])
@pytest.mark.parametrize("field,value", [("COST", "1e308"), ("COST", "5e307"),
                                         ("SPEED", "1e-300"), ("CX", "1e300")])
def test_cli_extremes_exit_2_with_file_and_line(tmp_path, command, field, value, gozone):
    path = tmp_path / "tri.yaml"
    path.write_text(triangle(**{field: value}))
    args = [command, path] + (["loop t 4 times"] if command == "query" else [])
    code, out, err = gozone(*args)
    assert code == 2, (code, out, err)
    line = one_error_line(err)
    assert f"{path}:" in line


def test_laps_of_largest_costs_never_answer_no_route(tmp_path):
    """The issue's case: with the largest leg cost, 3 and 4 laps both plan (no overflow),
    and a real process prints nothing on stderr (no numpy RuntimeWarning)."""
    import subprocess
    import sys
    path = tmp_path / "tri.yaml"
    path.write_text(triangle(COST="1e9"))
    for laps in (4, 1000):
        p = subprocess.run([sys.executable, "-W", "default", "-m", "cli", "query",
                            str(path), f"loop t {laps} times", "--json"],
                           capture_output=True, text=True, timeout=120)
        code, out, err = p.returncode, p.stdout, p.stderr
        assert code == 0 and err == "", (laps, err)
        assert json.loads(out)["cost"] == pytest.approx(laps * (1e9 + 10 + 10 * 2 ** 0.5 + 10))


# --- --max-steps ----------------------------------------------------------------------------
def test_max_steps_refuses_long_chains_before_building_them():
    """200 chained pairs of 1000-lap loops: refused at once, in little time and memory."""
    m = parse_mission(triangle(), "tri.yaml")
    query = " then ".join(["loop t 1000 times"] * 200)
    with Reasoner(m) as r:
        t0 = time.perf_counter()
        with pytest.raises(LimitExceeded) as info:
            r.query(query)
        assert time.perf_counter() - t0 < 5.0
        assert "100000" in str(info.value) and "600000" in str(info.value)
        # exactly at the limit it plans; one step below, it refuses
        plan = r.query("loop t 10 times", max_steps=30)
        assert len(plan.steps) == 30
        with pytest.raises(LimitExceeded):
            r.query("loop t 10 times", max_steps=29)
        # the transit counts too: from dock, one step to reach the loop
        assert len(r.query("from dock loop t 10 times", max_steps=31).steps) == 31
        with pytest.raises(LimitExceeded):
            r.query("from dock loop t 10 times", max_steps=30)
        with pytest.raises(LimitExceeded):
            r.query("from dock reach c", max_steps=1)


@pytest.mark.parametrize("command", ["query", "net", "validate"])
def test_cli_max_steps_exits_3(tmp_path, command, gozone):
    path = tmp_path / "tri.yaml"
    path.write_text(triangle())
    code, out, err = gozone(command, path, "loop t 5 times", "--max-steps", "14", "--json")
    assert code == 3, (code, out, err)
    assert "longer than 14 steps" in one_error_line(err)
    assert json.loads(out)["exit"] == 3


def test_cli_default_max_steps_exits_3_quickly(tmp_path, gozone):
    path = tmp_path / "tri.yaml"
    path.write_text(triangle())
    query = " then ".join(["loop t 1000 times"] * 40)
    t0 = time.perf_counter()
    code, out, err = gozone("query", path, query)
    assert code == 3 and out == "" and time.perf_counter() - t0 < 30
    assert "100000" in one_error_line(err)


# --- notes, and why there is no route ------------------------------------------------------
def test_survey_avoiding_notes_the_skipped_cycles():
    from reasoning import load_mission
    with Reasoner(load_mission(BAY)) as r:
        plan = r.query("survey all avoiding c3, nw1, se2")
        cycles = {s.cycle for s in plan.steps if s.lap is not None}
    skipped = [n for n in plan.notes if "skips" in n]
    assert len(skipped) == 1, plan.notes
    for zone in ("c3", "nw1", "se2"):
        owner = r.mission.zones[zone].cycle
        assert owner in skipped[0] and owner not in cycles
    assert plan.to_dict()["notes"] == list(plan.notes)
    assert "note: " + skipped[0] in plan.table()


def test_no_route_names_the_avoided_item_that_cuts_it():
    """Avoiding the only way in (a1 leads to dock and back) cuts dock: the reason says so."""
    m = parse_mission(triangle(), "tri.yaml")
    with Reasoner(m) as r:
        with pytest.raises(NoRoute) as info:
            r.query("from c reach dock avoiding a, b")
        reason = info.value.reason
        assert "avoiding a cuts every route" in reason and "b cuts" not in reason
        # from b both a and c stand in the way: only dropping both gives a route
        with pytest.raises(NoRoute) as info:
            r.query("from b reach dock avoiding a, c")
        assert "the avoided items together cut every route" in info.value.reason
        with pytest.raises(NoRoute) as info:
            r.query("from dock reach c avoiding a")
        assert "avoiding a cuts every route" in info.value.reason
    # no route whatever is avoided: nothing is blamed
    with Reasoner(parse_mission(UNREACHABLE, "parts.yaml")) as r:
        with pytest.raises(NoRoute) as info:
            r.query("reach far avoiding b")
        assert info.value.reason == "no route from a to far avoiding b"


# --- gozone check: reachability ------------------------------------------------------------
UNREACHABLE = """\
gozone: 1
name: parts
start: a
zones: {a: [0, 0], b: [10, 0], c: [10, 10], x: [50, 0], y: [60, 0], dock: [0, 30], far: [99, 99]}
cycles:
  t:
    - {from: a, to: b, heading: auto, until: {elapsed: 10}}
    - {from: b, to: c, heading: auto, until: {elapsed: 10}}
    - {from: c, to: a, heading: auto, until: {elapsed: 10}}
  island:
    - {from: x, to: y, heading: auto, until: {elapsed: 10}}
    - {from: y, to: x, heading: auto, until: {elapsed: 10}}
transitions:
  - {from: c, to: dock, heading: auto, until: {elapsed: 30}}
  - {from: far, to: x, heading: auto, until: {elapsed: 30}}
"""


def test_check_warns_about_unreachable_parts_and_dead_ends(tmp_path, gozone):
    path = tmp_path / "parts.yaml"
    path.write_text(UNREACHABLE)
    code, out, err = gozone("check", path, "--json")
    doc = json.loads(out)
    assert code == 0 and err == ""
    assert doc["unreachable_cycles"] == ["island"] and doc["unreachable_zones"] == ["far"]
    assert doc["dead_ends"] == ["dock"] and doc["start_reachable_again"] is True
    assert any("line 10: cycle island cannot be reached" in w for w in doc["warnings"])
    code, out, err = gozone("check", path, "--strict")
    assert code == 1 and "warning: line 4: zone dock is a dead end" in out
    # the start is left for good once the only way back is gone
    one_way = UNREACHABLE.replace("start: a", "start: far")
    path.write_text(one_way)
    code, out, _ = gozone("check", path, "--json")
    assert json.loads(out)["start_reachable_again"] is False
    assert any("start far cannot be reached again" in w for w in json.loads(out)["warnings"])


def test_check_strict_passes_a_clean_mission(gozone):
    code, out, err = gozone("check", ROOT / "examples" / "ty_colo.yaml", "--strict")
    assert code == 0 and "warning" not in out, out
