"""The files README and docs/ use ship under examples/, and do what the docs show (issue 14,
item 14): a mission with a mistake, a standard PNML net, the script that makes a trials log;
the benchmark skips the invalid mission with a line instead of a traceback."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def _docs_text() -> str:
    return "\n".join(p.read_text() for p in [ROOT / "README.md", *sorted((ROOT / "docs")
                                                                        .glob("*.md"))])


def test_bad_mission_fails_at_the_line_the_readme_shows(capsys):
    from cli.main import main
    assert main(["check", str(EXAMPLES / "bad.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("bad.yaml:9: leg b -> x: unknown zone 'x'"), err
    assert "gozone: error: examples/bad.yaml:9: leg b -> x: unknown zone 'x'" in _docs_text()


def test_the_shipped_philosophers_net_is_what_its_script_writes(tmp_path):
    from petri.explore import explore
    from petri.generators import philosophers
    from petri.pnml import read_pnml

    shipped = EXAMPLES / "philosophers-5.pnml"
    p = subprocess.run([sys.executable, str(EXAMPLES / "make_philosophers.py"), "5",
                        str(tmp_path / "p.pnml")], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "p.pnml").read_bytes() == shipped.read_bytes()
    net = read_pnml(shipped)
    # the contest's answer for five philosophers: 3**5 markings
    assert explore(net).states == 3 ** 5 == explore(philosophers(5)).states
    assert "gozone validate --pnml examples/philosophers-5.pnml" in _docs_text()


def test_make_trials_writes_a_log_identify_reads(tmp_path):
    from vehicles.identify import read_log

    out = tmp_path / "trials.csv"
    p = subprocess.run([sys.executable, str(EXAMPLES / "make_trials.py"), str(out)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == f"wrote {out}: 4900 rows, 490 s of trials"
    data = read_log(str(out))
    assert data is not None
    header = out.read_text().splitlines()[0]
    assert header == "t,east,north,heading,thrust,turn"


def test_bench_skips_an_invalid_example_mission_with_a_line(capsys):
    spec = importlib.util.spec_from_file_location("bench_petri_examples",
                                                  ROOT / "bench" / "petri.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    names = [name for name, _ in bench.mission_nets()]
    err = capsys.readouterr().err
    assert "skipping examples/bad.yaml: not a valid mission" in err
    assert names and not any(n.startswith("bad:") for n in names)
    assert any(n.startswith("ty_colo:") for n in names)


def test_the_safe_mission_example_in_nets_md_prints_what_it_shows():
    """docs/nets.md's shoreward leg (What a safe mission needs) runs and prints the lines shown.
    The 40 m shelf must be UNSAFE for any sound proof, by the assumptions' arithmetic alone:
    the slowest vehicle (0.85 m/s over the ground) from the start disc's far edge needs at
    least 105 / 0.85 s to reach the isobath, in which time the fastest (1.15 m/s) from the near
    edge runs past the point where the shelf reaches 0.6 m (min_depth + depth error)."""
    text = (ROOT / "docs" / "nets.md").read_text()
    part = text.split("### What a safe mission needs", 1)[1].split("\n## ", 1)[0]
    code = part.split("```python\n", 1)[1].split("```", 1)[0]
    shown = part.split("```python\n", 1)[1].split("```", 1)[1].split("```\n", 1)[1]
    shown = shown.split("```", 1)[0]
    code = "\n".join(line[2:] for line in code.splitlines())
    shown = [line.strip() for line in shown.splitlines() if line.strip()]
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:-1] == shown
    assert shown[0].startswith("shelf 40 m: UNSAFE") and shown[1] == "shelf 80 m: SAFE"
    # the first principles: where the 40 m shelf's depth is 0.6 m, and how far the fastest gets
    import numpy as np
    shallow_at = float(np.interp(0.6, [-0.5, 0.9], [-60.0, -40.0]))  # about -44.3 m
    slowest_fires = 105.0 / (1.0 * (1 - 0.1) - 0.05)
    fastest_at = 95.0 - (1.0 * (1 + 0.1) + 0.05) * slowest_fires
    assert fastest_at < shallow_at
