"""The files README and docs/ use ship under examples/, and do what the docs show (issue 14,
item 14): a mission with a mistake, a standard PNML net, the script that makes a trials log;
the benchmark skips the invalid mission with a line instead of a traceback; and the mission
that proves SAFE under the default errors (examples/shoal.yaml, issue 15) does so, flies, and
stops a vehicle whose sounder lies before the shore."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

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


# --- examples/shoal.yaml: what a SAFE mission looks like under the default errors -------------
SHOAL_QUERY = "loop shore 2 times"


def test_make_shoal_writes_the_shipped_survey(tmp_path):
    p = subprocess.run([sys.executable, str(EXAMPLES / "make_shoal.py"), "--out",
                        str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    shipped = EXAMPLES / "shoal_bathy.xyz"
    assert (tmp_path / "shoal_bathy.xyz").read_bytes() == shipped.read_bytes()
    assert shipped.stat().st_size < 1_000_000


@pytest.fixture(scope="module")
def shoal():
    from bathymetry import Bathymetry
    from petri.world import mission_world
    from reasoning import Reasoner, load_mission

    mission = load_mission(str(EXAMPLES / "shoal.yaml"))
    with Reasoner(mission) as r:
        plan = r.query(SHOAL_QUERY)
    bathy = Bathymetry.load(mission.bathymetry, origin=mission.origin)
    return mission, plan, bathy, mission_world(mission, plan, bathy)


def test_the_shoal_mission_states_the_default_errors_and_has_a_shore(shoal):
    from reasoning.mission import Errors

    mission, _, bathy, _ = shoal
    text = (EXAMPLES / "shoal.yaml").read_text()
    assert "errors:" in text and "heading: 3.0" in text and "current: 0.05" in text
    assert mission.safety.errors == Errors()  # the defaults, stated explicitly
    assert (mission.safety.errors.heading, mission.safety.errors.speed,
            mission.safety.errors.current, mission.safety.errors.depth) == (3.0, 0.1, 0.05, 0.1)
    # real land in the survey: a shoreline west of the cycle, surveyed on foot
    land = np.asarray(bathy.depths) <= 0.0
    assert land.sum() > 1000 and np.asarray(bathy.x)[land.any(axis=0)].max() < -80
    # the proof's grid: 2 m cells (the survey's default resolution)
    assert bathy.resolution == (2.0, 2.0)
    # first principles, not the proof: beyond the West leg's 2 m isobath the shoal stays
    # deeper than min_depth + depth error for more than 0.4 x the leg's run (50 m) plus the
    # stopping distance (docs/nets.md, "What a safe mission needs")
    for north in (-60.0, 0.0, 32.0, 90.0):
        iso = bathy.first_crossing(50.0, north, heading=270, depth=2.0, going="shallower")
        shallow = bathy.first_crossing(50.0, north, heading=270, depth=0.6, going="shallower")
        assert iso is not None and shallow is not None and abs(iso[0]) < 2.0
        assert iso[0] - shallow[0] > 0.4 * 50.0 + 0.8 * 5.0 + 0.05 * 25.0


def test_the_shoal_mission_validates_sound_and_safe(tmp_path):
    import contextlib
    import io
    import json

    from cli.main import main

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["validate", str(EXAMPLES / "shoal.yaml"), SHOAL_QUERY, "--json",
                     "--plot", str(tmp_path / "w.png")])
    doc = json.loads(buf.getvalue())
    assert code == 0 and doc["status"] == "ok", doc["defects"]
    w = doc["world"]
    assert w["status"] == "safe" and w["bathymetry"] == "shoal_bathy.xyz"
    assert len(w["steps"]) == 8 and all(s["problems"] == [] for s in w["steps"])
    a = w["assumptions"]
    assert (a["heading"], a["speed"], a["current"], a["depth"], a["start"]) == \
        (3.0, 0.1, 0.05, 0.1, 5.0)
    # the West legs run towards the shore: their timeouts are capped by it
    assert [s["capped"] for s in w["steps"]][2::4] == [True, True]
    assert (tmp_path / "w.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["validate", str(EXAMPLES / "shoal.yaml"), SHOAL_QUERY]) == 0
    assert "shoal_net: SOUND" in buf.getvalue()
    assert "depth +/-0.1 m: SAFE" in buf.getvalue()
    # README and docs/nets.md show that output as it is
    got = buf.getvalue().splitlines()
    for page in ("README.md", "docs/nets.md"):
        parts = (ROOT / page).read_text().split(
            f'$ .venv/bin/gozone validate examples/shoal.yaml "{SHOAL_QUERY}"')[1:]
        # each command's output: the lines after its own, to the block's end or the next $
        shown = [p.split("\n", 1)[1].split("```", 1)[0].split("$ ", 1)[0].strip().splitlines()
                 for p in parts]
        shown = [lines for lines in shown if lines]
        assert shown and all(lines == got for lines in shown), (page, shown)


def test_the_shoal_mission_is_safe_for_three_laps_too(shoal):
    from petri.world import mission_world
    from reasoning import Reasoner

    mission, _, bathy, _ = shoal
    with Reasoner(mission) as r:
        plan = r.query("loop shore 3 times")
    w = mission_world(mission, plan, bathy)
    assert w.status == "safe" and len(w.steps) == 12, w.text()


def test_the_shoal_is_what_makes_it_safe(shoal):
    """The same mission with the shore 50 m closer (land from east -45 m): the proof must
    find it UNSAFE, the fastest vehicle reaching the shallows before the slowest meets the
    isobath."""
    from bathymetry import Bathymetry
    from petri.world import mission_world

    mission, plan, bathy, _ = shoal
    x = np.asarray(bathy.x)
    depths = np.array(bathy.depths, dtype=float)
    depths[:, x < -45.0] = -0.3
    near = Bathymetry(bathy.x, bathy.y, depths)
    w = mission_world(mission, plan, near)
    assert w.status == "unsafe"
    assert {p["kind"] for p in w.problems} & {"isobath_not_reached", "shallow_reachable"}
    assert min(p["step"] for p in w.problems) == 3  # the first West leg


def _shoal_net(shoal, speed=None):
    from gozone_runtime.simulate import SIM_PERIOD
    from petri.mission_net import build_mission_net
    from petri.world import plan_timeouts

    mission, plan, _, world = shoal
    return build_mission_net(plan_timeouts(plan, mission, world), mission, speed=speed,
                             control_period=max(SIM_PERIOD, mission.control_period))


def test_the_shoal_mission_flies_and_a_lying_sounder_stops_before_the_shore(shoal):
    """Flown clean it is done; with the sounder reading 1.5 m too deep, or frozen, from the
    start of the first West leg, the vehicle never sees the 2 m isobath and is stopped by
    the capped timeout: aborted, never aground, the true depth under it never below
    min_depth - 0.1 m, the drift to rest included. With the on-line set of possible positions
    (as gozone simulate flies) the lie may be seen sooner: aborted no later, as safe."""
    from gozone_runtime.simulate import SimOptions, simulate
    from gozone_runtime.where import PossiblePositions
    from petri.world import plan_timeouts

    mission, plan, bathy, world = shoal
    start = (mission.zones["a"].east, mission.zones["a"].north)
    net = _shoal_net(shoal)
    clean = simulate(net, start, bathy, SimOptions(seed=1))
    assert clean.status == "done" and clean.grounded is None
    west = next(f["time"] for f in clean.fired if f["transition"] == "arrive_2")
    cap = world.steps[2].timeout
    assert world.steps[2].capped
    for fault in (f"echosounder-bias@{west + 2:g}:1.5", f"freeze@{west + 2:g}"):
        rep = simulate(net, start, bathy, SimOptions(seed=1, faults=(fault,)))
        assert rep.status == "aborted" and rep.cause == "timeout", (fault, rep.status)
        assert rep.grounded is None and rep.rest is not None
        last = rep.fired[-1]
        assert last["transition"] == "timeout_3" and last["step"] == 3
        # the step's timeout fired at its cap (within an observation)
        began = next(f["time"] for f in rep.fired if f["transition"] == "arrive_2")
        assert cap <= last["time"] - began <= cap + 1.0
        tr = rep.trajectory.as_arrays()
        e, n = np.asarray(tr["east"]), np.asarray(tr["north"])
        depth = bathy.depth_many(e, n)
        assert np.isfinite(depth).all()
        assert depth.min() >= mission.safety.min_depth - 0.1, (fault, depth.min())
        assert e[-1] < -20.0  # it did run onto the shoal, past the isobath it could not see
        # as gozone simulate flies it, with the supervisor's on-line set of possible
        # positions: the lie is seen earlier (sensor_inconsistent), the vehicle still stops
        # short of the shallows
        where = PossiblePositions.of_mission(mission, plan_timeouts(plan, mission, world),
                                             bathy)
        rep = simulate(net, start, bathy, SimOptions(seed=1, faults=(fault,)), where=where)
        assert rep.status == "aborted" and rep.cause in ("sensor_inconsistent", "timeout")
        assert rep.grounded is None and rep.ended_at <= began + cap + 1.0
        tr = rep.trajectory.as_arrays()
        depth = bathy.depth_many(np.asarray(tr["east"]), np.asarray(tr["north"]))
        assert depth.min() >= mission.safety.min_depth - 0.1, (fault, depth.min())


def test_a_hundred_flights_within_the_errors_end_done_inside_the_sets(shoal):
    """100 simulated flights, each with its own start offset (within the 5 m start disc), a
    current (any direction, up to 0.05 m/s), a compass bias (the heading error, up to 3 deg)
    and a speed factor (0.9 to 1.1 x the cruise speed): every one done, every recorded
    position inside its step's set (hence its extent)."""
    from gozone_runtime.simulate import SimOptions, simulate

    mission, plan, bathy, world = shoal
    start = (mission.zones["a"].east, mission.zones["a"].north)
    rng = np.random.default_rng(20261221)
    extents = [s.extent for s in world.steps]
    for run in range(100):
        r, th = 5.0 * np.sqrt(rng.random()), rng.random() * 2 * np.pi
        c, ct = 0.05 * np.sqrt(rng.random()), rng.random() * 2 * np.pi
        bias = rng.uniform(-3.0, 3.0)
        factor = rng.uniform(0.9, 1.1)
        net = _shoal_net(shoal, speed=mission.speed * factor)
        opts = SimOptions(seed=run, current=(c * np.sin(ct), c * np.cos(ct)),
                          offset=(0.99 * r * np.cos(th), 0.99 * r * np.sin(th)),
                          faults=(f"compass-bias@0:{bias:.4f}",))
        rep = simulate(net, start, bathy, opts)
        assert rep.status == "done", (run, rep.status, rep.cause)
        tr = rep.trajectory.as_arrays()
        t, e, n = (np.asarray(tr[k]) for k in ("t", "east", "north"))
        ends = [tt for f, tt in zip(rep.fired, rep.true_times)
                if f["transition"].startswith("arrive")]
        assert len(ends) == len(plan.steps)
        k = np.searchsorted(np.asarray(ends), t, side="left")
        for step in range(len(plan.steps)):
            sel = k == step
            inside = world.contains(step, e[sel], n[sel])
            assert inside.all(), (run, step + 1, e[sel][~inside][:1], n[sel][~inside][:1])
            (e0, n0), (e1, n1) = extents[step]
            assert (e[sel] >= e0).all() and (e[sel] <= e1).all()
            assert (n[sel] >= n0).all() and (n[sel] <= n1).all()
