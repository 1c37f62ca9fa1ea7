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
        assert time.monotonic() - started < 10, argv  # generous: no simulation, no campaign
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
