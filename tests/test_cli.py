"""The `gozone` command line: exit codes, one JSON document, one-line errors, standalone Prolog."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"
BAY = ROOT / "examples" / "bay.yaml"


def gozone(*args, cwd=None):
    """Run the CLI in a child process; returns (exit code, stdout, stderr)."""
    env = dict(os.environ)
    env.pop("GOZONE_DEBUG", None)
    p = subprocess.run([sys.executable, "-m", "cli", *map(str, args)],
                       capture_output=True, text=True, cwd=cwd, env=env, timeout=120)
    return p.returncode, p.stdout, p.stderr


def assert_one_error_line(stderr: str, *fragments: str):
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("gozone: error: "), stderr
    assert "Traceback" not in stderr
    for f in fragments:
        assert f in lines[0], (f, stderr)


def swipl_binary() -> str:
    from reasoning.engine import janus
    home = janus.query_once("current_prolog_flag(home, H)")["H"]
    arch = janus.query_once("current_prolog_flag(arch, A)")["A"]
    path = Path(home) / "bin" / arch / "swipl"
    assert path.exists(), path
    return str(path)


def test_console_script_is_installed():
    script = Path(sys.executable).parent / "gozone"
    assert script.exists()
    p = subprocess.run([str(script), "--version"], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.startswith("gozone ")


def test_check_ok_and_json():
    code, out, err = gozone("check", TY_COLO)
    assert code == 0, err
    assert "ok" in out and "8 zones" in out
    code, out, err = gozone("check", TY_COLO, "--json")
    doc = json.loads(out)
    assert code == 0 and doc["status"] == "ok" and doc["zones"] == 8 and doc["cycles"] == 2


def test_query_json_is_one_document_matching_the_plan_contract():
    code, out, err = gozone("query", TY_COLO, "loop small_l 2 times then reach b2", "--json")
    assert code == 0, err
    doc = json.loads(out)  # exactly one document: json.loads refuses trailing data
    assert doc["status"] == "ok" and doc["start"] == "a1" and doc["optimal"] is True
    assert doc["route"] == [doc["start"]] + [s["to"] for s in doc["steps"]]
    assert abs(doc["cost"] - sum(s["cost"] for s in doc["steps"])) < 1e-6
    for s in doc["steps"]:
        assert set(s) >= {"from", "to", "kind", "cycle", "lap", "heading", "until", "cost"}
        assert s["kind"] in ("leg", "transition")
    laps = [s["lap"] for s in doc["steps"] if s["lap"] is not None]
    assert laps == [1] * 4 + [2] * 4


def test_query_human_table():
    code, out, err = gozone("query", TY_COLO, "reach c2")
    assert code == 0, err
    assert "heading" in out and "until" in out and "route: a1 b1 c1 b2 c2" in out


def test_no_route_exits_1_with_json():
    code, out, err = gozone("query", TY_COLO, "from a2 reach a1", "--json")
    assert code == 1
    doc = json.loads(out)
    assert doc["status"] == "no_route" and doc["query"] == "from a2 reach a1" and doc["reason"]


@pytest.mark.parametrize("query, fragment", [
    ("reach c9", "unknown zone 'c9'"),
    ("reach", "expected a zone name"),
    ("reach c2 avoiding c2", "avoided"),
    ("loop small_l 0 times", "between 1 and"),
    ("reach a1); shell('touch /tmp/x')", "unexpected character"),
])
def test_bad_queries_exit_2_with_one_line(query, fragment):
    code, out, err = gozone("query", TY_COLO, query)
    assert code == 2
    assert_one_error_line(err, fragment)


def test_bad_query_with_json_still_prints_one_document():
    code, out, err = gozone("query", TY_COLO, "reach nowhere", "--json")
    assert code == 2
    assert json.loads(out)["status"] == "error"
    assert_one_error_line(err, "unknown zone")


def test_bad_mission_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(TY_COLO.read_text().replace("{from: b1, to: c1,", "{from: b1, to: c9,"))
    code, out, err = gozone("check", bad)
    assert code == 2
    line = next(i for i, l in enumerate(bad.read_text().splitlines(), 1) if "to: c9" in l)
    assert_one_error_line(err, f"bad.yaml:{line}:", "unknown zone 'c9'")


def test_missing_file_and_usage_errors(tmp_path):
    code, _, err = gozone("check", tmp_path / "absent.yaml")
    assert code == 2
    assert_one_error_line(err, "absent.yaml", "cannot read")
    code, _, err = gozone()  # bare: the usage and the commands, then the one error line
    assert code == 2
    assert err.startswith("usage: gozone") and "Traceback" not in err
    assert err.strip().splitlines()[-1] == "gozone: error: a command is needed"
    code, _, err = gozone("query", TY_COLO)
    assert code == 2
    assert_one_error_line(err, "QUERY")
    code, _, err = gozone("frobnicate")
    assert code == 2
    assert_one_error_line(err)


def test_compile_runs_under_plain_swipl(tmp_path):
    pl = tmp_path / "ty_colo.pl"
    code, _, err = gozone("compile", TY_COLO, "-o", pl)
    assert code == 0, err
    goal = ("shortest(a1, c2, P, C), format('~w ~w~n', [P, C]), "
            "shortest(a1, d2, [b2], P2, C2) -> format('~w~n', [P2-C2]) ; format('none~n')")
    p = subprocess.run([swipl_binary(), "-q", "-g", goal, "-t", "halt", str(pl)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    first, second = p.stdout.splitlines()
    from reasoning import Reasoner, load_mission
    with Reasoner(load_mission(TY_COLO)) as r:
        plan = r.query("reach c2")
    path, cost = first.split()
    assert path == "[" + ",".join(plan.route) + "]"
    assert abs(float(cost) - plan.cost) < 1e-9
    assert second == "none"  # every route to d2 goes through b2
    assert p.stderr == ""  # no warnings while loading


def test_compile_is_deterministic(tmp_path):
    outs = [gozone("compile", BAY)[1] for _ in range(2)]
    assert outs[0] == outs[1] and "step(" in outs[0]


def test_compile_to_unwritable_place(tmp_path):
    code, _, err = gozone("compile", TY_COLO, "-o", tmp_path / "no" / "such" / "dir.pl")
    assert code == 2
    assert_one_error_line(err, "cannot write")
