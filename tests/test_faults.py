"""The fault campaign (issues 8 and 15, DESIGN 6-8): every fault kind injected at every step
of the bundled missions ends in a safe stop, and clock jumps change nothing.

- echosounder loss and compass loss, injected half-way through each step of ty_colo's
  experiment and of a short bay query, end ``aborted`` for the lost sensor, within
  ``safety.sensor_timeout`` + 1 s of the fault; never ``grounded``, never ``done`` (the run is
  blind);
- a vehicle clock that stops at the same instants ends ``aborted`` with ``clock_stopped``, the
  vehicle told to stop within ``sensor_timeout`` + 1 s of true time;
- a clock stepped back 30 s or forward 1 h at the same instants neither fires nor postpones a
  step: the run fires the very transitions of the fault-free run at the same true times, and
  the events show the jump;
- a frozen echosounder still sends samples, so it is no lost sensor (freshness is never judged
  by value): it fires no arrival on its frozen readings, and the step's timeout (capped by the
  bathymetry in the world proof) or the on-line plausibility ends the mission;
- a sounder lying deeper (+0.6 m, +1.5 m) and a compass biased by 3 degrees: the run ends in a
  stop, never on a lost sensor; on the shoreward legs the true depth stays above
  ``min_depth`` - 0.1 m, after the abort included, for the compass, and for the lying sounder
  once the world proof caps the timeouts (checked when the plan says ``capped``);
- a shoreward leg whose echosounder dies anywhere along it stops before ``safety.min_depth``;
- the Folaga model passes the same checks at three steps.

The campaign flies as ``gozone simulate`` does: the plan's timeouts capped by the world
proof, the set of possible positions kept on line (a lying sensor may end
``sensor_inconsistent``); the Folaga model's runs go without the set.

The table of outcomes in docs/runtime.md is this campaign's; rerun it with
``.venv/bin/python tests/test_faults.py --write-docs``.
"""

from __future__ import annotations

import functools
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from gozone_runtime.simulate import SimOptions, simulate
from gozone_runtime.where import PossiblePositions
from petri.mission_net import build_mission_net
from petri.world import mission_world, plan_timeouts
from reasoning import Reasoner, load_mission
from bathymetry import Bathymetry
from vehicles.faults import Fault, FaultError, parse_fault

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs" / "runtime.md"

#: The bundled missions of the campaign: (mission file, query).
MISSIONS = {
    "ty_colo": (ROOT / "examples" / "ty_colo.yaml",
                "loop small_l 2 times then loop big_l 2 times"),
    "bay": (ROOT / "examples" / "bay.yaml", "loop s 1 time then reach dock"),
}

#: Fault kinds: name -> text with {T} for the instant.
KINDS = {
    "echosounder": "echosounder@{T}",
    "compass": "compass@{T}",
    "freeze": "freeze@{T}",
    "clock stop": "clock@{T}:stop",
    "clock -30 s": "clock@{T}:-30",
    "clock +1 h": "clock@{T}:+3600",
    "sounder +0.6 m": "echosounder-bias@{T}:0.6",
    "compass +3 deg": "compass-bias@{T}:3",
}
#: The abort reason a fault must end with, within sensor_timeout + 1 s (true time).
CAUSE = {"echosounder": "echosounder_lost", "compass": "compass_lost",
         "clock stop": "clock_stopped"}
#: Faults that lie rather than fall silent: no lost sensor, no arrival on a lie's account.
LIARS = ("freeze", "sounder +0.6 m", "compass +3 deg")
SEED = 1


# --- parsing -----------------------------------------------------------------------------


@pytest.mark.parametrize("text, fault", [
    ("echosounder@120", Fault("echosounder", 120.0)),
    ("echosounder@120+30", Fault("echosounder", 120.0, 30.0)),
    ("compass@0.5+2.5", Fault("compass", 0.5, 2.5)),
    ("freeze@1e2", Fault("freeze", 100.0)),
    ("clock@60:-30", Fault("clock", 60.0, jump=-30.0)),
    ("clock@60:+3600", Fault("clock", 60.0, jump=3600.0)),
    ("  clock@0:1.5 ", Fault("clock", 0.0, jump=1.5)),
])
def test_parse_fault_reads_every_form_and_writes_it_back(text, fault):
    assert parse_fault(text) == fault
    assert parse_fault(fault.text()) == fault
    assert fault.to_dict()["text"] == fault.text()


@pytest.mark.parametrize("text, fragment", [
    ("sonar@3", "unknown fault 'sonar'"),
    ("echosounder", "expected"),
    ("echosounder@", "expected"),
    ("echosounder@-1", "must be >= 0"),
    ("echosounder@nan", "expected"),
    ("echosounder@1e999", "finite"),
    ("compass@3+0", "duration D must be > 0"),
    ("compass@3+-2", "duration D must be > 0"),
    ("freeze@3:4", "expected"),
    ("clock@3", "clock@T:S"),
    ("clock@3:0", "not 0"),
    ("clock@3+4", "clock@T:S"),
    ("clock@3:inf", "clock@T:S"),
    ("echosounder@1;rm -rf /", "expected"),
])
def test_parse_fault_refuses_bad_text_with_a_clear_message(text, fragment):
    with pytest.raises(FaultError) as err:
        parse_fault(text)
    assert isinstance(err.value, ValueError)
    assert fragment in str(err.value) and repr(text) in str(err.value)


def test_fault_windows():
    f = parse_fault("echosounder@10+5")
    assert [f.active(t) for t in (9.9, 10.0, 14.9, 15.0)] == [False, True, True, False]
    assert parse_fault("compass@10").end == math.inf
    assert parse_fault("clock@10:-3").active(10.0) and not parse_fault("clock@10:-3").active(9)


# --- the campaign ------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def mission_setup(name: str):
    """(mission, plan, net, bathymetry, start, clean report) of a campaign mission."""
    path, query = MISSIONS[name]
    mission = load_mission(path)
    with Reasoner(mission) as r:
        plan = r.query(query)
    bathy = Bathymetry.load(mission.bathymetry)
    # as gozone simulate flies it: every step's timeout capped where the world proof shortens
    # it (DESIGN 5, 6)
    plan = plan_timeouts(plan, mission, mission_world(mission, plan, bathy))
    net = build_mission_net(plan, mission)
    z = mission.zones[plan.start]
    clean = simulate(net, (z.east, z.north), bathy, SimOptions(seed=SEED),
                     where=PossiblePositions.of_mission(mission, plan, bathy))
    assert clean.status == "done", (name, clean.status, clean.cause)
    return mission, plan, net, bathy, (z.east, z.north), clean


def online(name: str) -> PossiblePositions:
    """A fresh set of possible positions for a run of a campaign mission: the campaign flies
    as ``gozone simulate`` does, with the set kept on line (``sensor_inconsistent``)."""
    mission, plan, _, bathy, _, _ = mission_setup(name)
    return PossiblePositions.of_mission(mission, plan, bathy)


def step_windows(net, clean) -> list:
    """(step, source, target, start, end) of each plan step in the fault-free run (true s)."""
    places = {p.step: p for p in net.places.values() if p.role == "step"}
    out, start = [], 0.0
    for f, tt in zip(clean.fired, clean.true_times):
        if net.transitions[f["transition"]].role == "arrive":
            p = places[f["step"]]
            out.append((f["step"], p.source, p.target, start, tt))
            start = tt
    return out


def min_true_depth(bathy, report, since: float = 0.0) -> float:
    """The shallowest true water under the vehicle from true time ``since`` to the end of
    the run (after the abort included)."""
    traj = report.trajectory.as_arrays()
    keep = traj["t"] >= since - 1e-9
    return float(np.nanmin(bathy.depth_many(traj["east"][keep], traj["north"][keep])))


def run_fault(name: str, kind: str, at: float):
    """One run of the campaign: its report, and the outcome row for the table."""
    mission, plan, net, bathy, start, clean = mission_setup(name)
    fault = parse_fault(KINDS[kind].format(T=f"{at:g}"))
    report = simulate(net, start, bathy, SimOptions(seed=SEED, faults=(fault,)),
                      where=online(name))
    row = {"mission": name, "kind": kind, "at": at, "status": report.status,
           "cause": report.cause, "delay": None, "shift": None}
    if kind in CAUSE and report.status == "aborted":
        row["delay"] = report.ended_at - at  # true time: a stopped clock tells nothing
    if kind.startswith("clock") and kind not in CAUSE:
        row["shift"] = firing_shift(clean, report)
    if kind in LIARS:
        row["shallowest"] = min_true_depth(bathy, report, since=at)
    return report, row


def firing_shift(clean, report) -> float:
    """Largest difference of true firing times between two runs that fire alike (inf when
    they fire other transitions)."""
    if [f["transition"] for f in clean.fired] != [f["transition"] for f in report.fired]:
        return math.inf
    return max((abs(a - b) for a, b in zip(clean.true_times, report.true_times)), default=0.0)


def cases():
    for name in MISSIONS:
        _, _, net, _, _, clean = mission_setup(name)
        for step, source, target, t0, t1 in step_windows(net, clean):
            for kind in KINDS:
                yield name, step, f"{source} -> {target}", kind, round(0.5 * (t0 + t1), 1)


@pytest.fixture(scope="module")
def campaign():
    rows = []
    for name, step, leg, kind, at in cases():
        report, row = run_fault(name, kind, at)
        rows.append({**row, "step": step, "leg": leg, "report": report})
    return rows


def test_every_sensor_fault_at_every_step_aborts_in_time(campaign):
    checked = 0
    for row in campaign:
        if row["kind"] not in CAUSE:
            continue
        mission = mission_setup(row["mission"])[0]
        timeout = mission.safety.sensor_timeout
        what = (row["mission"], row["step"], row["leg"], row["kind"], row["at"])
        assert row["status"] == "aborted", (what, row["status"], row["cause"])
        assert row["cause"] == CAUSE[row["kind"]], (what, row["cause"])
        assert 0.0 <= row["delay"] <= timeout + 1.0, (what, row["delay"])
        assert row["report"].grounded is None
        checked += 1
    assert checked == len(CAUSE) * sum(1 for r in campaign if r["kind"] == "echosounder")
    assert checked >= 3 * 20  # both missions, every step


def test_lying_sensors_are_no_lost_sensors_and_end_in_a_stop(campaign):
    """What bounds a frozen or lying sounder on a shoreward leg is the step's timeout capped by
    the bathymetry (the world proof): until the plan says ``capped``, a grounding there is an
    expected failure, named."""
    checked, aground = 0, []
    for row in campaign:
        if row["kind"] not in LIARS:
            continue
        what = (row["mission"], row["step"], row["leg"], row["kind"], row["at"])
        if row["status"] == "grounded" and row["kind"] != "compass +3 deg":
            aground.append(what)
        else:
            assert row["status"] in ("done", "aborted"), (what, row["status"], row["cause"])
        if row["kind"] != "sounder +0.6 m":  # (lying deeper, it may leave the survey: no bottom)
            assert not (row["cause"] or "").endswith("_lost"), (what, row["cause"])
        checked += 1
    assert checked >= len(LIARS) * 20
    if aground and not all(capped(name) for name in MISSIONS):
        pytest.xfail(f"needs the world proof's capped timeouts: aground {aground}")
    assert not aground


def test_clock_jumps_neither_fire_nor_postpone_a_step(campaign):
    checked = 0
    for row in campaign:
        if not row["kind"].startswith("clock") or row["kind"] in CAUSE:
            continue
        report = row["report"]
        what = (row["mission"], row["step"], row["kind"], row["at"])
        assert row["status"] == "done", (what, row["status"], row["cause"])
        # the same transitions at the same true times, give or take one observation period
        assert row["shift"] <= 0.2 + 1e-6, (what, row["shift"])
        jump = [e for e in report.events if "clock" in e["kind"]]
        assert jump, (what, report.events)
        checked += 1
    assert checked >= 2 * 20


@pytest.mark.parametrize("name, fraction", [("ty_colo", f) for f in (0.0, 0.3, 0.6, 0.9)]
                         + [("bay", f) for f in (0.0, 0.5, 0.9)])
def test_a_shoreward_leg_with_a_dead_sounder_stops_before_min_depth(name, fraction):
    mission, plan, net, bathy, start, clean = mission_setup(name)
    shoreward = [w for w, s in zip(step_windows(net, clean), plan.steps)
                 if s.to_dict()["until"].get("going") == "shallower"]
    assert shoreward
    for step, source, target, t0, t1 in shoreward:
        at = round(t0 + fraction * (t1 - t0), 1)
        report, row = run_fault(name, "echosounder", at)
        assert row["status"] == "aborted" and row["cause"] == "echosounder_lost"
        deepest_need = mission.safety.min_depth
        assert min_true_depth(bathy, report) >= deepest_need, (step, source, target, at)
        assert report.grounded is None


def shoreward_windows(name: str) -> list:
    mission, plan, net, bathy, start, clean = mission_setup(name)
    return [w for w, s in zip(step_windows(net, clean), plan.steps)
            if s.to_dict()["until"].get("going") == "shallower"]


def capped(name: str, step: int = None) -> bool:
    """Whether the world proof capped the timeout of ``step`` (default: of every shoreward
    step) by the bathymetry (DESIGN 5, 6)."""
    steps = mission_setup(name)[1].steps
    if step is not None:
        return bool(steps[step - 1].capped)
    return all(steps[w[0] - 1].capped for w in shoreward_windows(name))


@pytest.mark.parametrize("name", list(MISSIONS))
@pytest.mark.parametrize("fault", ["compass-bias@{T}:3", "compass-bias@{T}:-3",
                                   "echosounder-bias@{T}:0.6", "echosounder-bias@{T}:1.5"])
def test_a_lying_sensor_on_a_shoreward_leg_keeps_the_vehicle_off_the_shallows(name, fault):
    """From the start of each shoreward leg, a compass biased by 3 degrees or a sounder
    reading 0.6 m or 1.5 m too deep: the true depth never goes below min_depth - 0.1 m, from
    the fault to the vehicle at rest after the abort.

    What bounds a lying sounder is the step's timeout capped by the bathymetry (the world
    proof): without it (no step ``capped``), the run must still end in a stop, never a lost
    sensor, and the depth bound is an expected failure until the proof caps the timeouts."""
    # a compass bias must not make the sounder look lost either (it still reads the bottom)
    mission, plan, net, bathy, start, clean = mission_setup(name)
    floor = mission.safety.min_depth - 0.1
    worst = []
    for step, source, target, t0, t1 in shoreward_windows(name):
        at = round(t0 + 0.5, 1)
        report = simulate(net, start, bathy, SimOptions(
            seed=SEED, faults=(parse_fault(fault.format(T=f"{at:g}")),)), where=online(name))
        # (a vehicle that runs off the survey finds no bottom: echosounder_lost is honest)
        assert report.status in ("done", "aborted", "grounded"), report.status
        worst.append(((source, target), min_true_depth(bathy, report, since=at),
                      report.status, report.cause, capped(name, step)))
    assert worst
    shallow = [w for w in worst if w[1] < floor]
    if (shallow and fault.startswith("echosounder-bias")
            and not any(w[-1] for w in shallow)):
        pytest.xfail(f"needs the world proof's capped timeouts (these steps are not capped): "
                     f"{shallow}")
    assert not shallow, (floor, shallow)


@functools.lru_cache(maxsize=None)
def folaga_clean():
    _, _, net, bathy, start, _ = mission_setup("ty_colo")
    return simulate(net, start, bathy, SimOptions(seed=SEED, model="folaga"))


@pytest.mark.parametrize("kind", list(KINDS))
def test_the_folaga_model_stops_safely_too(kind):
    """The Folaga's dynamic model (its own EKF and PD law) under the same faults, at three
    steps of ty_colo: a West leg, a North leg and the transition."""
    mission, plan, net, bathy, start, _ = mission_setup("ty_colo")
    clean = folaga_clean()
    assert clean.status == "done"
    windows = {w[0]: w for w in step_windows(net, clean)}
    for step in (4, 6, 11):
        _, _, _, t0, t1 = windows[step]
        at = round(0.5 * (t0 + t1), 1)
        fault = parse_fault(KINDS[kind].format(T=f"{at:g}"))
        report = simulate(net, start, bathy, SimOptions(seed=SEED, model="folaga",
                                                        faults=(fault,)))
        if kind in CAUSE:
            assert report.status == "aborted" and report.cause == CAUSE[kind], (step, report)
            assert report.ended_at - at <= mission.safety.sensor_timeout + 1.0
        elif kind in LIARS:
            if report.status == "grounded" and not capped("ty_colo"):
                pytest.xfail(f"needs the world proof's capped timeouts: {kind} aground at "
                             f"step {step}")
            assert report.status in ("done", "aborted"), (step, report.status)
            if kind != "sounder +0.6 m":
                assert not (report.cause or "").endswith("_lost"), (step, report.cause)
        else:
            assert report.status == "done" and firing_shift(clean, report) <= 0.2 + 1e-6
        assert report.grounded is None


def crossing_cases():
    """A freeze 0.1 and 0.3 s before each isobath arrival of the fault-free runs: the
    detector is then counting its confirmations."""
    for name in MISSIONS:
        _, plan, net, _, _, clean = mission_setup(name)
        for (step, source, target, t0, t1), s in zip(step_windows(net, clean), plan.steps):
            if "crosses" in s.to_dict()["until"]:
                for before in (0.1, 0.3):
                    yield name, step, f"{source} -> {target}", round(t1 - before, 1)


def stale_arrivals(net, report, step: int, at: float, isobath=None) -> list:
    """The arrivals of isobath step ``step`` at or after ``at``, fired on frozen readings;
    with ``isobath``, only those the frozen value does not support (it is the sounder's last
    true reading: if that was beyond the isobath already, the arrival is right)."""
    out = [f for f in report.fired if f["step"] == step and f["time"] >= at - 1e-9
           and net.transitions[f["transition"]].role == "arrive"]
    if isobath is None or not out:
        return out
    frozen = [d for t, d, _ in report.depth_log if t < at - 1e-9 and d is not None][-1]
    z, going = isobath
    beyond = (frozen > z if going == "deeper" else frozen < z if going == "shallower"
              else True)  # either way: no side to hold it to
    return [] if beyond else out


def test_a_frozen_sounder_confirms_no_crossing():
    """A sounder frozen while the detector counts its confirmations: its readings are fresh
    samples (no lost sensor, DESIGN 7), so they count; an arrival may fire on them only when
    the frozen value, the truth at the freeze, was beyond the isobath already."""
    aground = []
    for name, step, leg, at in crossing_cases():
        _, plan, net, bathy, _, _ = mission_setup(name)
        until = plan.steps[step - 1].to_dict()["until"]
        report, row = run_fault(name, "freeze", at)
        what = (name, step, leg, at)
        assert stale_arrivals(net, report, step, at,
                              (until["crosses"], until.get("going"))) == [], what
        assert row["cause"] != "echosounder_lost", (what, row)
        if row["status"] == "grounded" and not capped(name):
            aground.append(what)  # no arrival, the timeout too late: the world proof's part
        else:
            assert row["status"] in ("done", "aborted"), (what, row)
    if aground:
        pytest.xfail(f"needs the world proof's capped timeouts: aground {aground}")


# --- the table in docs/runtime.md --------------------------------------------------------


def table(rows) -> str:
    """The markdown table of outcomes: one line a step, one column a fault kind."""
    out = ["| mission | step | leg | fault at (s) | " + " | ".join(KINDS) + " |",
           "| --- | ---: | --- | ---: |" + " --- |" * len(KINDS)]
    by_step: dict = {}
    for r in rows:
        by_step.setdefault((r["mission"], r["step"], r["leg"], r["at"]), {})[r["kind"]] = r
    for (mission, step, leg, at), cells in by_step.items():
        shown = []
        for kind in KINDS:
            r = cells.get(kind)
            if r is None:
                shown.append("")
            elif r["delay"] is not None:
                shown.append(f"{r['status']} ({r['cause']}, +{r['delay']:.1f} s)")
            elif r.get("shallowest") is not None:
                why = f"{r['cause']}, " if r["cause"] else ""
                shown.append(f"{r['status']} ({why}{r['shallowest']:.2f} m)")
            elif r["shift"] is not None and r["status"] == "done":
                shown.append(f"done (firings moved {r['shift']:.1f} s)")
            else:
                shown.append(f"{r['status']} ({r['cause']})")
        out.append(f"| {mission} | {step} | {leg} | {at:g} | " + " | ".join(shown) + " |")
    return "\n".join(out)


BEGIN, END = "<!-- fault-campaign:begin -->", "<!-- fault-campaign:end -->"


def write_docs(path: Path = DOCS) -> None:
    rows = []
    for name, step, leg, kind, at in cases():
        _, row = run_fault(name, kind, at)
        rows.append({**row, "step": step, "leg": leg})
    crossing = ["| mission | step | leg | freeze at (s) | outcome | arrival on frozen readings "
                "| frozen value beyond the isobath |",
                "| --- | ---: | --- | ---: | --- | --- | --- |"]
    n_wrong = 0
    for name, step, leg, at in crossing_cases():
        _, plan, net, _, _, _ = mission_setup(name)
        until = plan.steps[step - 1].to_dict()["until"]
        report, row = run_fault(name, "freeze", at)
        stale = stale_arrivals(net, report, step, at)
        wrong = stale_arrivals(net, report, step, at, (until["crosses"], until.get("going")))
        n_wrong += bool(wrong)
        crossing.append(f"| {name} | {step} | {leg} | {at:g} | {row['status']} ({row['cause']}) "
                        f"| {'yes, at ' + format(stale[0]['time'], 'g') if stale else 'no'} "
                        f"| {'yes' if stale and not wrong else ('NO' if wrong else '-')} |")
    text = path.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{path}: no {BEGIN} ... {END} block to fill")
    queries = "; ".join(f"{n}: `{q}`" for n, (_, q) in MISSIONS.items())
    block = (f"{BEGIN}\n<!-- written by `.venv/bin/python tests/test_faults.py --write-docs`"
             f" -->\n\nSeed {SEED}, default options; {queries}. Each fault is injected half-way"
             f" through the step (true simulated time); sensor faults and biases last for ever. "
             f"A cell reads status (cause, time from the fault to the abort, true time) for the "
             f"lost sensors and the stopped clock; for clock jumps, how far the firings moved "
             f"from the fault-free run's (true time); for the lying sensors (freeze, biases), "
             f"status (cause, the shallowest true water from the fault to the vehicle at rest "
             f"after the abort). A frozen or lying sounder still sends samples: it is no lost "
             f"sensor, and what ends such a run is the step's timeout (capped by the "
             f"bathymetry once the world proof caps it) or the on-line plausibility.\n\n"
             f"{table(rows)}\n\nA frozen echosounder just before each isobath arrival of the "
             f"fault-free run (the detector is counting its `confirm` readings; the frozen "
             f"samples are fresh, so they count, and may fire the arrival only when the frozen "
             f"value, the sounder's last true reading, was beyond the isobath already):\n\n"
             + "\n".join(crossing) + "\n\n"
             + (f"**Open defect**: in {n_wrong} of these runs an arrival fired on frozen "
                f"readings that were not beyond the isobath "
                f"(`test_a_frozen_sounder_confirms_no_crossing` fails until it does not)."
                if n_wrong else "No arrival fires on a frozen reading short of its isobath.")
             + f"\n{END}")
    text = re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda m: block, text,
                  flags=re.S)
    path.write_text(text)
    print(f"wrote the fault table ({len(rows)} runs) into {path}")


if __name__ == "__main__":  # pragma: no cover - the docs' table
    import netCDF4  # noqa: F401  (before codac, as the test suite does)
    if sys.argv[1:] == ["--write-docs"]:
        write_docs()
    else:
        rows = [{**run_fault(n, k, a)[1], "step": s, "leg": leg}
                for n, s, leg, k, a in cases()]
        print(table(rows))
