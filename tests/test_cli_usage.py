"""What a new user meets first: negative values, help pages, typos, pipes, output paths checked
before the work, journals that are never overwritten (issue 14, items 7, 9, 10, 11, 16)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cli.common import UsageError
from cli.main import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"


def gozone(*args, cwd=None, timeout=120):
    """Run the CLI in a child process; returns (exit code, stdout, stderr)."""
    env = dict(os.environ)
    env.pop("GOZONE_DEBUG", None)
    p = subprocess.run([sys.executable, "-m", "cli", *map(str, args)],
                       capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout)
    return p.returncode, p.stdout, p.stderr


def one_error_line(stderr: str, *fragments: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("gozone: error: "), stderr
    for f in fragments:
        assert f in lines[0], (f, stderr)
    return lines[0]


def parse(*argv):
    return build_parser().parse_args([str(a) for a in argv])


# --- item 7: values that start with a minus sign ---------------------------------------------
@pytest.mark.parametrize("command", ["simulate", "run"])
def test_negative_vectors_are_values(command):
    extra = ["--vehicle", "sim"] if command == "run" else []
    args = parse(command, TY_COLO, "reach c2", *extra, "--current", "-0.05,0",
                 "--offset", "-3,2")
    assert args.current == (-0.05, 0.0) and args.offset == (-3.0, 2.0)
    args = parse(command, TY_COLO, "reach c2", *extra, "--current=-.5,-1", "--offset", "-3,-2")
    assert args.current == (-0.5, -1.0) and args.offset == (-3.0, -2.0)


def test_negative_campaign_ranges_are_values():
    args = parse("campaign", TY_COLO, "reach c2", "--runs", "3", "--current-dir", "-90:90")
    assert args.current_dir == (-90.0, 90.0)
    # a distance cannot be negative: said about the value, not "expected one argument"
    with pytest.raises(UsageError) as info:
        parse("campaign", TY_COLO, "reach c2", "--runs", "3", "--offset", "-3:2")
    assert "expected one argument" not in str(info.value)
    assert "-3:2" in str(info.value)


def test_negative_seed_and_fault_still_parse():
    args = parse("simulate", TY_COLO, "reach c2", "--seed", "-4", "--fault", "clock@10:-5")
    assert args.seed == -4 and len(args.fault) == 1


def test_an_unknown_option_is_still_an_option():
    with pytest.raises(UsageError) as info:
        parse("simulate", TY_COLO, "reach c2", "--curent", "1,0")
    assert "--curent" in str(info.value)


def test_negative_current_flies_as_written():
    """The whole command: the current pushes the vehicle west, so arrivals move west."""
    code, out, err = gozone("simulate", TY_COLO, "reach c2", "--json", "--noise", "0")
    assert code == 0, err
    calm = json.loads(out)
    code, out, err = gozone("simulate", TY_COLO, "reach c2", "--json", "--noise", "0",
                            "--current", "-0.05,0")
    assert code in (0, 1), err
    west = json.loads(out)
    assert west["status"] in ("done", "aborted")
    first = next(iter(calm["arrivals"]))
    assert west["arrivals"][first][0]["east"] < calm["arrivals"][first][0]["east"]


# --- item 11: a reader that goes away does not change the exit code ---------------------------
def _closed_pipe_run(*args):
    """Run the CLI with its stdout a real pipe whose reader is already gone."""
    env = dict(os.environ)
    env.pop("GOZONE_DEBUG", None)
    p = subprocess.Popen([sys.executable, "-m", "cli", *map(str, args)], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # before the command writes anything: its first write breaks the pipe
    err = p.stderr.read().decode()
    return p.wait(timeout=120), err


def test_broken_pipe_keeps_an_aborted_missions_exit_code():
    code, err = _closed_pipe_run("simulate", TY_COLO, "reach c2", "--fault", "echosounder@20")
    assert code == 1, err
    assert "Traceback" not in err and "Exception ignored" not in err


def test_broken_pipe_keeps_a_successful_exit_code_and_head_sees_the_first_line():
    code, err = _closed_pipe_run("compile", TY_COLO)
    assert code == 0, err
    assert err == ""
    p = subprocess.run(["bash", "-c", f"{sys.executable} -m cli simulate {TY_COLO} 'reach c2' "
                        "--fault echosounder@20 | head -1; echo \"${PIPESTATUS[0]}\""],
                       capture_output=True, text=True, timeout=120)
    first, status = p.stdout.strip().splitlines()
    assert first.startswith("aborted after") and status == "1", p.stdout + p.stderr


# --- item 10: every output is checked before the work ----------------------------------------
# Each command's output options, pointed at an impossible place. The inputs are deliberately
# absent where the parser allows: the error must be the output's, so it came before the work.
ABSENT = "/nonexistent-gozone-folder"


def _output_cases(tmp):
    m, q = str(TY_COLO), "reach c2"
    return [
        (["compile", m, "-o", f"{ABSENT}/m.pl"], "no such folder"),
        (["compile", m, "-o", str(tmp)], "it is a folder"),
        (["net", m, q, "--pnml", f"{ABSENT}/n.pnml"], "no such folder"),
        (["net", m, q, "--tina", f"{ABSENT}/n.net"], "no such folder"),
        (["net", m, q, "--dot", f"{ABSENT}/n.dot"], "no such folder"),
        (["net", m, q, "--dot", str(tmp / "n.txt")], "--dot"),
        (["simulate", m, q, "--plot", str(tmp / "x.txt")], "'.txt'"),
        (["simulate", m, q, "--plot", str(tmp / "noextension")], "no extension"),
        (["simulate", m, q, "--plot", f"{ABSENT}/x.png"], "no such folder"),
        (["simulate", m, q, "--log", f"{ABSENT}/x.csv"], "no such folder"),
        (["run", m, q, "--vehicle", "sim", "--journal", f"{ABSENT}/j"], "no such folder"),
        (["campaign", m, q, "--runs", "2", "--plot", str(tmp / "c.txt")], "'.txt'"),
        (["campaign", m, q, "--runs", "2", "-o", f"{ABSENT}/r.csv"], "no such folder"),
        (["discover", f"{ABSENT}/bathy.xyz", "-o", f"{ABSENT}/m.yaml"], "no such folder"),
        (["discover", f"{ABSENT}/bathy.xyz", "--plot", str(tmp / "d.doc")], "'.doc'"),
        (["certify", f"{ABSENT}/m.yaml", "-o", f"{ABSENT}/c.yaml"], "no such folder"),
        (["identify", f"{ABSENT}/log.csv", "-o", f"{ABSENT}/p.yaml"], "no such folder"),
    ]


def test_every_output_option_is_checked_before_the_work(tmp_path, capsys):
    for argv, fragment in _output_cases(tmp_path):
        started = time.monotonic()
        code = main(argv)
        captured = capsys.readouterr()
        assert code == 2, (argv, captured)
        assert captured.out == "", (argv, captured.out)  # no report: the work never ran
        line = one_error_line(captured.err, fragment)
        assert "internal error" not in line, argv
        # generous for a busy machine: the work (a simulation, a campaign) would take longer
        assert time.monotonic() - started < 30, argv
    assert sorted(os.listdir(tmp_path)) == []  # nothing left behind


def test_net_dot_writes_what_the_extension_says(tmp_path):
    from petri.export import dot_available
    code, out, err = gozone("net", TY_COLO, "reach c2", "--dot", tmp_path / "n.gv")
    assert code == 0, err
    assert (tmp_path / "n.gv").read_text().lstrip().startswith("digraph")
    if dot_available() is None:
        pytest.skip("Graphviz's dot is not installed: drawings are refused, tested above")
    for ext, magic in ((".pdf", b"%PDF"), (".png", b"\x89PNG"), (".svg", b"<")):
        code, out, err = gozone("net", TY_COLO, "reach c2", "--dot", tmp_path / f"n{ext}")
        assert code == 0, err
        assert (tmp_path / f"n{ext}").read_bytes().lstrip()[:4].startswith(magic), ext


# --- item 9: a journal is never overwritten ---------------------------------------------------
def test_default_journal_names_the_vehicle_and_numbered_names_are_free(tmp_path):
    from cli.flight import default_journal, numbered_journal
    assert default_journal("/x/ty_colo.yaml", "sim") == "ty_colo.sim.journal"
    assert default_journal("ty_colo.yaml", "folaga") != default_journal("ty_colo.yaml", "sim")
    first = tmp_path / "run.jsonl"
    first.write_text("{}\n")
    assert numbered_journal(str(first)) == str(tmp_path / "run.2.jsonl")
    (tmp_path / "run.2.jsonl").write_text("{}\n")
    assert numbered_journal(str(first)) == str(tmp_path / "run.3.jsonl")


def test_a_forgotten_resume_refuses_instead_of_wiping_the_journal(tmp_path, monkeypatch,
                                                                   capsys):
    monkeypatch.chdir(tmp_path)

    def run(*argv):
        code = main(["run", str(TY_COLO), *argv, "--vehicle", "sim"])
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    code, out, err = run("reach c2")
    assert code == 0, err
    journal = tmp_path / "ty_colo.sim.journal"
    before = journal.read_text()
    assert before.count("\n") >= 2 and f"journal: {journal.name}" in out.splitlines()
    code, out, err = run("loop small_l 1 time")
    assert code == 2 and out == ""
    one_error_line(err, journal.name, "--resume", "--new-journal")
    assert journal.read_text() == before
    code, out, err = run("reach c2", "--new-journal")
    assert code == 0, err
    assert "journal: ty_colo.sim.2.journal" in out.splitlines()
    assert journal.read_text() == before and (tmp_path / "ty_colo.sim.2.journal").exists()
    code, _, err = run("reach c2", "--resume", "--new-journal")
    assert code == 2
    one_error_line(err, "not both")


@pytest.mark.parametrize("sig, expected", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_run_says_where_its_journal_is_and_how_to_resume(tmp_path, sig,
                                                                        expected):
    query = "loop small_l 6 times"
    journal = tmp_path / "j.journal"
    env = dict(os.environ)
    env.pop("GOZONE_DEBUG", None)
    argv = [sys.executable, "-m", "cli", "run", str(TY_COLO), query, "--vehicle", "sim",
            "--seed", "3", "--pace", "200", "--journal", str(journal)]
    child = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=env)
    deadline = time.monotonic() + 120  # the run flies ~6 s at this pace: stop it mid-way
    while time.monotonic() < deadline and journal.read_text().count('"kind":"fire"') < 3 \
            if journal.exists() else time.monotonic() < deadline:
        time.sleep(0.05)
    child.send_signal(sig)
    _, err = child.communicate(timeout=60)
    assert child.returncode == expected, err
    line = err.strip().splitlines()[-1]
    assert "Traceback" not in err
    assert f"the journal is {journal}" in line and "--resume" in line, line
    resume = line.split("to continue the run: ", 1)[1]
    assert resume.startswith("gozone run ") and f"--journal {journal} --resume" in resume
    import shlex
    words = shlex.split(resume)[1:]
    i = words.index("--pace")
    assert words[i + 1] == "200"
    del words[i:i + 2]  # the rest of the run flat out: the test need not wait for it
    code, out, err = gozone(*words)  # the command it shows continues the run
    assert code == 0, err
    assert "done after" in out


# --- item 16: help, typos, verdicts that say what they mean ----------------------------------
def test_every_command_help_describes_it_its_arguments_and_exit_codes(capsys):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert len(sub.choices) >= 13
    for name, command in sub.choices.items():
        page = command.format_help()
        positionals = {a.metavar for a in command._actions if not a.option_strings}
        assert command.description and len(command.description) > 20, name
        assert "exit codes:" in page and "  2    bad input" in page, name
        if "MISSION" in positionals:
            assert "MISSION is a mission file" in page, name
        if "QUERY" in positionals:
            assert "QUERY says where to go" in page and "loop CYCLE N times" in page, name
            assert "[from ZONE] GOAL [then GOAL ...]" in page, name
    assert main(["simulate", "--help"]) == 0
    assert "aborted or grounded" in capsys.readouterr().out


def test_bare_gozone_prints_the_usage_and_the_commands(capsys):
    assert main([]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: gozone")
    for name in ("check", "query", "simulate", "run", "campaign", "identify", "watchdog"):
        assert f"\n    {name} " in err, name
    assert err.strip().splitlines()[-1] == "gozone: error: a command is needed"


def test_typos_get_a_suggestion(capsys):
    assert main(["chek", str(TY_COLO)]) == 2
    one_error_line(capsys.readouterr().err, "unknown command 'chek'", "did you mean 'check'?")
    assert main(["run", str(TY_COLO), "reach c2", "--vehicle", "folga"]) == 2
    one_error_line(capsys.readouterr().err, "did you mean 'folaga'?")
    for query, meant in (("reech c2", "reach"), ("loop small_l 2 tims", "times"),
                         ("reach c2 avoidng b1", "avoiding"), ("surve all", "survey")):
        assert main(["query", str(TY_COLO), query]) == 2
        one_error_line(capsys.readouterr().err, f"did you mean '{meant}'?")
    assert main(["query", str(TY_COLO), "reach c2 xyzzy"]) == 2
    assert "did you mean" not in capsys.readouterr().err  # nothing close: no guess


def test_check_strict_with_warnings_does_not_say_ok(tmp_path, capsys):
    text = TY_COLO.read_text()
    assert "\nzones:\n" in text
    # a zone nothing leads to: a warning (unreachable), which --strict makes a failure
    mission = tmp_path / "warned.yaml"
    mission.write_text(text.replace("\nzones:\n", "\nzones:\n  lonely: [500, 500]\n"))
    assert main(["check", str(mission)]) == 0
    out = capsys.readouterr().out
    assert f"{mission}: ok: " in out and "lonely" in out
    assert main(["check", str(mission), "--strict"]) == 1
    first = capsys.readouterr().out.splitlines()[0]
    assert ": ok" not in first and "(--strict)" in first and "warning" in first, first
    assert main(["check", str(mission), "--strict", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["status"] == "warnings"


def test_a_mission_given_for_params_is_named_for_what_it_is(capsys):
    code = main(["simulate", str(TY_COLO), "reach c2", "--model", "folaga",
                 "--params", str(TY_COLO)])
    assert code == 2
    line = one_error_line(capsys.readouterr().err, "not a parameter file", "mission")
    assert "unknown key" not in line


def test_riptide_without_the_moos_tools_names_the_missing_tool(tmp_path, monkeypatch, capsys):
    import vehicles.moos as moos

    def no_pymoos():
        raise ImportError("no pymoos")

    monkeypatch.setattr(moos, "import_pymoos", no_pymoos)
    monkeypatch.setenv("PATH", str(tmp_path))  # no uXMS, no uPokeDB
    code = main(["run", str(TY_COLO), "reach c2", "--vehicle", "riptide", "--journal",
                 str(tmp_path / "j")])
    assert code == 2
    line = one_error_line(capsys.readouterr().err, "uXMS")
    assert "MOOSDB" not in line
    assert not (tmp_path / "j").exists()


# --- item 15: a real vehicle's report speaks in mission seconds and says why it stopped -------
def test_a_vehicle_runs_report_times_from_its_start_and_its_cause(capsys):
    from types import SimpleNamespace

    from cli.common import Output
    from cli.flight import _report_run

    t0 = 1797862037.25  # a ROS time: seconds since 1970
    result = SimpleNamespace(status="aborted", cause="compass_lost", sim_time=t0 + 130.0,
                             wall_time=131.0, observations=260, events=[
                                 {"t": t0 + 125.0, "kind": "compass_lost", "message": "quiet"}],
                             fired=[{"t": t0 + 60.5, "transition": "arrive_01", "step": 1,
                                     "to": "b1"},
                                    {"t": t0 + 125.0, "transition": "abort_02", "step": 2,
                                     "to": "abort"}])
    sup = SimpleNamespace(paused_total=10.0)
    args = SimpleNamespace(json=False)
    vehicle_events = [{"t": t0 + 124.0, "kind": "compass_silent", "message": "2 s"}]
    out = Output(sys.stdout)
    code = _report_run(out, args, "folaga", result, sup, [t0], vehicle_events, None, "j")
    text = capsys.readouterr().out
    assert code == 1
    first = text.splitlines()[0]
    assert first.startswith("aborted after 120.0 s of mission time") and \
        first.endswith("; cause: compass_lost"), first
    assert f"ROS time {t0:.1f}" in text
    assert "    60.5  arrive_01  (step 1) -> b1" in text
    assert "vehicle at 124.0 s: compass_silent" in text
    assert "event at 125.0 s: compass_lost" in text
    assert "17978620" not in text.replace(f"{t0:.1f}", "")  # no raw stamp anywhere else
    code = _report_run(out, SimpleNamespace(json=True), "folaga", result, sup, [t0],
                       vehicle_events, None, "j")
    doc = json.loads(capsys.readouterr().out)
    assert doc["cause"] == "compass_lost" and doc["fired"][0]["t"] == t0 + 60.5


def test_campaign_and_simulate_name_the_current_and_the_offset_alike():
    from campaign.flights import CampaignSpec
    from cli.campaign import conditions
    from cli.flight import current_vector

    def spec(*argv):
        args = parse("campaign", TY_COLO, "reach c2", "--runs", "2", *argv)
        return CampaignSpec(**conditions(args))

    # simulate's vector spellings, fixed for every run
    drawn = spec("--current", "-0.05,0", "--offset", "-3,4").draw(1, 0)
    assert drawn["current_east"] == pytest.approx(-0.05) and \
        drawn["current_north"] == pytest.approx(0.0, abs=1e-12)
    assert drawn["offset_east"] == pytest.approx(-3.0) and \
        drawn["offset_north"] == pytest.approx(4.0)
    # the old spelling --offset A:B is --offset-distance A:B, draw for draw
    for run in range(5):
        assert spec("--offset", "2:5").draw(3, run) == \
            spec("--offset-distance", "2:5").draw(3, run)
    r = spec("--offset-distance", "5", "--offset-bearing", "90").draw(3, 0)
    assert r["offset_east"] == pytest.approx(5.0) and abs(r["offset_north"]) < 1e-9
    # the defaults draw what they drew before the new names (bearing uniform, no current)
    plain = spec().draw(4, 2)
    assert plain == CampaignSpec().draw(4, 2)
    for both in (["--current", "0.1,0", "--current-speed", "0.1"],
                 ["--offset", "1,1", "--offset-distance", "2"],
                 ["--offset", "1:2", "--offset-distance", "2"]):
        with pytest.raises(UsageError):
            conditions(parse("campaign", TY_COLO, "reach c2", "--runs", "2", *both))
    # simulate knows campaign's polar names too
    args = parse("simulate", TY_COLO, "reach c2", "--current-speed", "0.05",
                 "--current-dir", "270")
    e, n = current_vector(args)
    assert e == pytest.approx(-0.05) and n == pytest.approx(0.0, abs=1e-12)
    assert current_vector(parse("simulate", TY_COLO, "reach c2")) == (0.0, 0.0)
    with pytest.raises(UsageError):
        current_vector(parse("simulate", TY_COLO, "reach c2", "--current", "1,0",
                             "--current-dir", "90"))
