"""The Riptide MOOS bridge (DESIGN section 7; report section 3.1.1.4).

MOOS cannot be installed here: the MOOS-IvP tools are replaced by the fakes of
``tests/fixtures`` (``fake_uXMS``, ``fake_uPokeDB``: scripts that reproduce the real tools'
command lines and console formats, over a scripted MOOSDB and a poke log), pymoos by a fake
module object, and for the bridge's own logic the transport by an in-process fake.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
import types
from collections import deque
from pathlib import Path

import pytest

from vehicles.protocol import Command, Vehicle
from vehicles.riptide import (DESIRED_DEPTH, DESIRED_HEADING, DESIRED_SPEED,
                              MOOS_MANUAL_OVERIDE, NAV_ALTITUDE, NAV_DEPTH, NAV_HEADING,
                              NAV_VARIABLES, SUBSCRIBED, EventLog, Layout, PymoosTransport,
                              RiptideBridge, ToolsTransport, UxmsParseError, UxmsRow,
                              format_moos_double, import_pymoos, parse_upokedb_after,
                              parse_uxms_header, parse_uxms_row, select_transport)

FIXTURES = Path(__file__).parent / "fixtures"
FAKE_UXMS = str(FIXTURES / "fake_uXMS")
FAKE_UPOKEDB = str(FIXTURES / "fake_uPokeDB")


# --- helpers ------------------------------------------------------------------------------

def tool_env(tmp_path, **extra):
    """The fakes' environment: their log in tmp_path, and this Python first on PATH (their
    ``#!/usr/bin/env python3`` then starts fast)."""
    env = dict(os.environ)
    env["PATH"] = os.path.dirname(sys.executable) + os.pathsep + env.get("PATH", "")
    env["FAKE_UPOKEDB_LOG"] = str(tmp_path / "pokes.jsonl")
    env.setdefault("FAKE_UXMS_VALUES", "NAV_HEADING=90,NAV_DEPTH=1.5,NAV_ALTITUDE=3.25")
    for k, v in extra.items():
        env[k] = v if isinstance(v, str) else json.dumps(v)
    return env


def tools(tmp_path, scenario=None, env=None, **options):
    """A ToolsTransport over the fakes."""
    env = dict(env or tool_env(tmp_path))
    if scenario is not None:
        path = tmp_path / "scenario.json"
        path.write_text(json.dumps(scenario))
        env["FAKE_UXMS_SCENARIO"] = str(path)
    return ToolsTransport(uxms=FAKE_UXMS, upokedb=FAKE_UPOKEDB, env=env, **options)


def pokes(tmp_path, var=None, applied=True):
    path = tmp_path / "pokes.jsonl"
    if not path.exists():
        return []
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return [r for r in rows if (var is None or r["var"] == var)
            and (applied is None or r["applied"] == applied)]


def wait_until(predicate, timeout=5.0, step=0.02):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(step)
    return predicate()


def zombie_children():
    """Our children that are dead but not reaped."""
    me, zombies = os.getpid(), []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if fields[0] == "Z" and int(fields[1]) == me:
                zombies.append(int(entry))
    return zombies


class Recording:
    """Wraps a transport and keeps every update it hands to the bridge."""

    def __init__(self, inner):
        self.inner, self.seen = inner, []

    def post(self, name, value):
        self.inner.post(name, value)

    def post_many(self, pairs):
        self.inner.post_many(pairs)

    def poll(self):
        got = self.inner.poll()
        self.seen.extend(got)
        return got

    def close(self):
        self.inner.close()

    def values(self, name):
        """The distinct successive values received for ``name``."""
        out = []
        for update in self.seen:
            n, v = update[0], update[1]
            if n == name and (not out or out[-1] != v):
                out.append(v)
        return out


class FakeTransport:
    """A fake MoosTransport, in-process (no MOOS, no tools): records posts, serves updates."""

    def __init__(self, fail_posts=False):
        self.posted, self.updates, self.closed = [], deque(), 0
        self.fail_posts = fail_posts
        self.lock = threading.Lock()

    def post(self, name, value):
        if self.fail_posts:
            raise OSError("the MOOSDB is gone")
        with self.lock:
            self.posted.append((time.monotonic(), name, value))

    def poll(self):
        out = []
        while self.updates:
            out.append(self.updates.popleft())
        return out

    def close(self):
        self.closed += 1

    def now(self):
        return 1000.0

    def feed(self, **values):
        for name, value in values.items():
            self.updates.append((name, value, time.monotonic()))

    def last(self, name):
        with self.lock:
            vals = [v for _, n, v in self.posted if n == name]
        return vals[-1] if vals else None


# --- the fakes ----------------------------------------------------------------------------

def test_fixtures_are_executable_fakes():
    for path in (FAKE_UXMS, FAKE_UPOKEDB):
        text = Path(path).read_text()
        assert text.startswith("#!/usr/bin/env python3\n")
        assert "FAKE" in text.splitlines()[1] and "NOT the real tool" in text
        assert os.access(path, os.X_OK)


# --- the consoles: uXMS rows and uPokeDB reports ------------------------------------------

def test_parse_uxms_rows_as_printreport_writes_them():
    names = NAV_VARIABLES
    time_only = Layout(time=True)
    # XMS::printReport(): "  %-22s " name, 5 blanks per hidden column, "%-12s" time
    row = "  %-22s " % "NAV_HEADING" + "     " + "%-12s" % "104.53" + "     " + "123.45\n"
    assert parse_uxms_row(row, names, time_only) == UxmsRow("NAV_HEADING", 123.45, "104.53")
    assert parse_uxms_row("  NAV_DEPTH               n/a         n/a", names,
                          time_only) == UxmsRow("NAV_DEPTH", None, "n/a")       # virgin
    assert parse_uxms_row('  NAV_DEPTH   12.5   "1.75"\r', names,
                          time_only) == UxmsRow("NAV_DEPTH", 1.75, "12.5")      # a string post
    assert parse_uxms_row("\x1b[34m  NAV_ALTITUDE   3.1   2\x1b[0m", names,
                          time_only).value == 2.0                               # --colormap
    assert parse_uxms_row("  NAV_DEPTH   2.5", names, Layout()).value == 2.5    # no time column
    src = Layout(source=True, time=True)
    assert parse_uxms_row("  NAV_DEPTH  pNav  7.25  4", names, src) == UxmsRow("NAV_DEPTH", 4.0,
                                                                              "7.25")
    for line in ("  VarName                (S) (T)ime       (C) VarValue", "", "Contact Made",
                 "  ----------------       --- ----------   ---  ----------- (3)",
                 "  DB_UPTIME   19.99  20.0471", "random NAV_DEPTH 3"):
        assert parse_uxms_row(line, names, time_only) is None
    for junk in ("  NAV_DEPTH", "  NAV_DEPTH  ###  1", "  NAV_DEPTH  1.0  deep",
                 "NAV_DEPTH 1 nan"):
        with pytest.raises(UxmsParseError):
            parse_uxms_row(junk, names, time_only)


def test_parse_uxms_header_gives_the_columns():
    hdr = ("  VarName                (S) (T)ime       (C) VarValue (MODE = SCOPE:"
           "\x1b[7;32mSTREAMING\x1b[0m)")
    assert parse_uxms_header(hdr) == Layout(time=True)
    assert parse_uxms_header("  VarName\x1b[7;34m(riptide)\x1b[0m (S)ource (T)  (C) VarValue") \
        == Layout(source=True)
    assert parse_uxms_header("  NAV_DEPTH   1.0   2") is None


def test_parse_upokedb_after_table():
    out = ("Mission File not provided. \n\n\nPRIOR to Poking the MOOSDB \n"
           "  VarName               (S)ource    (T)ime      VarValue\n"
           "  ----------------      ----------  ----------   -------------\n"
           "  DESIRED_HEADING                                \n"
           "\n\nAFTER Poking the MOOSDB \n"
           "  VarName               (S)ource    (T)ime      VarValue\n"
           "  ----------------      ----------  ----------   -------------\n"
           "  DESIRED_HEADING        uPokeDB     100.2       90.00000\n"
           "  DESIRED_SPEED                                  \n")
    assert parse_upokedb_after(out) == {"DESIRED_HEADING": 90.0, "DESIRED_SPEED": None}
    assert parse_upokedb_after("no report") == {}
    assert [format_moos_double(v) for v in (359.9999999, 0.5, 1e-9, 12)] == \
        ["360", "0.5", "0", "12"]


def test_command_lines_of_the_tools(tmp_path):
    argv_log = tmp_path / "argv.jsonl"
    env = tool_env(tmp_path, FAKE_UXMS_ARGV_LOG=str(argv_log))
    tr = tools(tmp_path, env=env, host="10.0.0.7", port=9001, report_interval=0.25)
    try:
        assert wait_until(argv_log.exists)
        argv = json.loads(argv_log.read_text().splitlines()[0])[1:]
        assert argv == ["--serverhost=10.0.0.7", "--serverport=9001", "--mode=streaming",
                        "--show=time", "--termint=0.25", *NAV_VARIABLES,
                        "MOOS_MANUAL_OVERIDE", "MOOS_MANUAL_OVERRIDE"]
        assert tr.upokedb_argv({DESIRED_HEADING: 90.0, DESIRED_SPEED: 1.25}) == [
            FAKE_UPOKEDB, "DESIRED_HEADING=90", "DESIRED_SPEED=1.25", "host=10.0.0.7",
            "port=9001"]
    finally:
        tr.close()
    moos = tmp_path / "riptide.moos"
    moos.write_text("ServerHost = 10.0.0.8\nServerPort = 9002\n")
    tr = tools(tmp_path, env=env, moos_file=str(moos))
    try:
        assert wait_until(lambda: len(argv_log.read_text().splitlines()) == 2)
        argv = json.loads(argv_log.read_text().splitlines()[1])[1:]
        assert argv[:3] == [str(moos), "--clean", "--mode=streaming"]  # --clean: no file vars
        assert tr.upokedb_argv({DESIRED_SPEED: 0.0}) == [FAKE_UPOKEDB, str(moos),
                                                        "DESIRED_SPEED=0"]
    finally:
        tr.close()


# --- the bridge's logic (in-process fake transport) ---------------------------------------

def test_observation_is_water_depth_and_heading():
    tr = FakeTransport()
    with RiptideBridge(tr) as bridge:
        assert isinstance(bridge, Vehicle)
        obs = bridge.observe()
        assert (obs.t, obs.depth, obs.heading) == (1000.0, None, None)  # nothing yet
        tr.feed(NAV_DEPTH=1.25, NAV_ALTITUDE=3.5, NAV_HEADING=-90.0)
        obs = bridge.observe()
        assert obs.depth == pytest.approx(4.75) and obs.heading == pytest.approx(270.0)
        tr.feed(NAV_ALTITUDE=-1.0)  # no bottom lock
        assert bridge.observe().depth is None
        tr.feed(NAV_ALTITUDE=2.0, NAV_HEADING=725.0)
        obs = bridge.observe()
        assert obs.depth == pytest.approx(3.25) and obs.heading == pytest.approx(5.0)
    assert tr.closed == 1


def test_desired_values_of_commands():
    tr = FakeTransport()
    with RiptideBridge(tr, depth=1.5) as bridge:
        dv = bridge.desired_values
        assert dv(Command(heading=450.0, speed=1.2)) == {DESIRED_HEADING: 90.0,
                                                        DESIRED_SPEED: 1.2, DESIRED_DEPTH: 1.5}
        # no heading to steer for: the last one is held
        assert dv(Command(heading=None, speed=0.0))[DESIRED_HEADING] == 90.0
        assert dv(Command(heading=10.0, speed=1.0, done=True))[DESIRED_SPEED] == 0.0
        assert dv(Command(heading=10.0, speed=1.0, abort=True)) == {
            DESIRED_HEADING: 10.0, DESIRED_SPEED: 0.0, DESIRED_DEPTH: 1.5}
        assert dv(Command(heading=10.0, speed=1.0, abort=True, surface=True)) == {
            DESIRED_HEADING: 10.0, DESIRED_SPEED: 0.0, DESIRED_DEPTH: 0.0}
        for bad in (Command(heading=math.nan, speed=1.0), Command(heading=0.0, speed=-1.0),
                    Command(heading=0.0, speed=math.inf)):
            with pytest.raises(ValueError):
                dv(bad)
    with RiptideBridge(FakeTransport()) as bridge:  # never steered: hold where it points
        bridge.transport.feed(NAV_HEADING=123.0)
        assert bridge.desired_values(Command(heading=None, speed=0.0))[DESIRED_HEADING] == 123.0
    with RiptideBridge(FakeTransport()) as bridge:  # nothing known: no DESIRED_HEADING
        assert DESIRED_HEADING not in bridge.desired_values(Command(heading=None, speed=0.0))


def test_parameters_are_checked():
    for bad in ({"keepalive_hz": 1.0}, {"keepalive_hz": math.nan}, {"depth": -1.0},
                {"stale_after": 0.0}):
        with pytest.raises(ValueError):
            RiptideBridge(FakeTransport(), **bad)
    with pytest.raises(ValueError):
        ToolsTransport(uxms=FAKE_UXMS, upokedb=FAKE_UPOKEDB, report_interval=11.0)
    with pytest.raises(FileNotFoundError):
        ToolsTransport(uxms="/nonexistent/uXMS", upokedb=FAKE_UPOKEDB)


def test_stale_before_any_data_and_post_errors_are_reported():
    tr = FakeTransport(fail_posts=True)
    bridge = RiptideBridge(tr, stale_after=0.2)
    try:
        bridge.command(Command(heading=0.0, speed=1.0))
        assert wait_until(lambda: bridge.stale == frozenset(NAV_VARIABLES), 2.0)
        assert {e["variable"] for e in bridge.events if e["kind"] == "stale"} == \
            set(NAV_VARIABLES)
        assert all(not e["received"] for e in bridge.events if e["kind"] == "stale")
        assert wait_until(lambda: bridge.post_errors >= 2, 2.0)  # the keepalive goes on
    finally:
        bridge.close()
    assert bridge.stale_events == 3
    with pytest.raises(RuntimeError):
        bridge.command(Command(heading=0.0, speed=0.0))


def test_close_posts_a_stop_once():
    tr = FakeTransport()
    bridge = RiptideBridge(tr)
    bridge.command(Command(heading=30.0, speed=1.0))
    assert wait_until(lambda: tr.last(DESIRED_SPEED) == 1.0)
    bridge.close()
    bridge.close()
    assert tr.last(DESIRED_SPEED) == 0.0 and tr.closed == 1
    assert not bridge._thread.is_alive()


# --- the bridge over the tools (the fakes) ------------------------------------------------

def test_keepalive_cadence(tmp_path):
    """Re-posted at 2 Hz even though each uPokeDB takes ~0.7 s (the fake runs the real
    tool's four app ticks at 5 Hz): never more than 0.5 s apart (+ process start-up jitter),
    never near the 3 s motor reset."""
    env = tool_env(tmp_path, FAKE_UPOKEDB_TICK="0.2")
    bridge = RiptideBridge(tools(tmp_path, env=env))
    try:
        bridge.command(Command(heading=90.0, speed=1.0))
        time.sleep(4.0)
    finally:
        bridge.close()
    ts = [r["t"] for r in pokes(tmp_path, DESIRED_HEADING)][:-1]  # (the last: the final stop)
    gaps = [b - a for a, b in zip(ts, ts[1:])]
    load = os.getloadavg()[0] / (os.cpu_count() or 1)
    # 0.1 s of start-up jitter on a quiet machine; each extra runnable process per core delays
    # a Python fake's start by up to about 0.25 s more (at most 1 s more in all), as below
    margin = 0.1 + min(1.0, 0.25 * max(0.0, load - 1.0))
    assert len(ts) >= 7, ts
    assert max(gaps) <= 0.5 + margin, (gaps, load)
    assert sum(gaps) / len(gaps) == pytest.approx(0.5, abs=0.03)
    assert max(gaps) < 3.0
    assert bridge.transport.poke_failures == 0
    # pokes overlap, yet the stop posted on close lands after all of them, in full
    speeds = sorted(pokes(tmp_path, DESIRED_SPEED), key=lambda r: r["t"])
    assert speeds[-1]["value"] == 0.0 and {r["value"] for r in speeds[:-1]} == {1.0}
    final = [r for r in pokes(tmp_path) if r["invocation"] == speeds[-1]["invocation"]]
    assert {r["var"]: r["value"] for r in final} == {DESIRED_HEADING: 90.0, DESIRED_SPEED: 0.0,
                                                    DESIRED_DEPTH: 0.0}


def test_keepalive_gap_with_slow_pokes_stays_within_one_and_a_half_periods(tmp_path):
    """Each uPokeDB here lives about 1.4 s (the fake's four app ticks at 0.35 s): the 2 Hz
    re-posts need three in flight at once. The re-send gap must stay within 1.5 periods
    (0.75 s) plus the fakes' start-up jitter, stated by the margin below for the load."""
    env = tool_env(tmp_path, FAKE_UPOKEDB_TICK="0.35")
    bridge = RiptideBridge(tools(tmp_path, env=env))
    try:
        bridge.command(Command(heading=90.0, speed=1.0))
        time.sleep(5.0)
    finally:
        bridge.close()
    ts = sorted(r["t"] for r in pokes(tmp_path, DESIRED_HEADING))[:-1]  # (not the final stop)
    gaps = [b - a for a, b in zip(ts[1:], ts[2:])]  # from the second: the first waits for one
    load = os.getloadavg()[0] / (os.cpu_count() or 1)
    # 0.1 s of jitter on a quiet machine; each extra runnable process per core delays a Python
    # fake's start by up to about 0.25 s more (at most 1 s more in all)
    margin = 0.1 + min(1.0, 0.25 * max(0.0, load - 1.0))
    assert len(ts) >= 6, ts
    assert max(gaps) <= 0.75 + margin, (gaps, load)
    assert bridge.transport.poke_failures == 0


def test_command_changes_propagate(tmp_path):
    bridge = RiptideBridge(tools(tmp_path), depth=1.5)
    try:
        bridge.command(Command(heading=90.0, speed=1.0))
        assert wait_until(lambda: pokes(tmp_path, DESIRED_HEADING))
        t_change = time.time()
        bridge.command(Command(heading=200.0, speed=0.8))
        assert wait_until(lambda: (pokes(tmp_path, DESIRED_HEADING) or [{}])[-1].get("value")
                          == 200.0, 2.0)
        first_new = next(r["t"] for r in pokes(tmp_path, DESIRED_HEADING) if r["value"] == 200)
        assert first_new - t_change < 0.5  # posted at once, not at the next keepalive tick
        time.sleep(1.2)
    finally:
        bridge.close()
    after = [r for r in pokes(tmp_path) if r["t"] > first_new]
    final = after[-1]["invocation"]  # the stop posted on close
    assert {r["value"] for r in after if r["var"] == DESIRED_HEADING} == {200.0}
    assert {r["value"] for r in after if r["var"] == DESIRED_DEPTH
            and r["invocation"] != final} == {1.5}
    assert len([r for r in after if r["var"] == DESIRED_HEADING]) >= 2  # kept alive
    # closed without done or abort (an interrupted run): stop and surface, in full
    assert {r["var"]: r["value"] for r in after if r["invocation"] == final} == {
        DESIRED_HEADING: 200.0, DESIRED_SPEED: 0.0, DESIRED_DEPTH: 0.0}


def test_abort_posts_speed_zero_and_surface(tmp_path):
    bridge = RiptideBridge(tools(tmp_path), depth=2.0)
    try:
        bridge.command(Command(heading=90.0, speed=1.2))
        assert wait_until(lambda: pokes(tmp_path, DESIRED_DEPTH))
        assert pokes(tmp_path, DESIRED_DEPTH)[-1]["value"] == 2.0
        bridge.command(Command(heading=90.0, speed=1.2, abort=True, surface=True))

        def aborted():
            return ((pokes(tmp_path, DESIRED_SPEED) or [{}])[-1].get("value") == 0.0 and
                    (pokes(tmp_path, DESIRED_DEPTH) or [{}])[-1].get("value") == 0.0)
        assert wait_until(aborted, 2.0)
        time.sleep(0.7)  # and the keepalive holds it
        assert aborted()
    finally:
        bridge.close()


def test_bursts_and_partial_lines(tmp_path):
    scenario = {"interval": 0.1, "then": "silent", "steps": [
        {"publish": {NAV_HEADING: 10.0, NAV_DEPTH: 1.0, NAV_ALTITUDE: 4.0}},
        {"stream": 0.3},
        {"split": 7, "pause": 0.002},        # every report in 7-byte writes
        {"publish": {NAV_DEPTH: 1.5}},
        {"stream": 0.3},
        {"burst": [{NAV_DEPTH: 2.1}, {NAV_DEPTH: 2.2}, {NAV_DEPTH: 2.3}, {NAV_DEPTH: 2.4},
                   {NAV_DEPTH: 2.5, NAV_HEADING: 20.0}]},
        {"split": 0},
        {"burst": [{NAV_DEPTH: 3.1}, {NAV_DEPTH: 3.2}, {NAV_DEPTH: 3.3}]},  # one write
        {"raw": "  NAV_DEPTH                   300.5       2"},            # a line cut ...
        {"silent": 0.4},
        {"raw": ".75\n"},                                                  # ... then ended
    ]}
    rec = Recording(tools(tmp_path, scenario))
    bridge = RiptideBridge(rec, stale_after=5.0)
    try:  # (the keepalive thread polls the transport meanwhile)
        assert wait_until(lambda: rec.values(NAV_DEPTH)[-1:] == [2.75], 8.0)
        obs = bridge.observe()
        assert obs.depth == pytest.approx(6.75) and obs.heading == 20.0
        obs = bridge.observe()  # nothing new since: a reading counts once
        assert obs.depth is None and obs.heading is None
    finally:
        bridge.close()
    assert rec.values(NAV_DEPTH) == [1.0, 1.5, 2.1, 2.2, 2.3, 2.4, 2.5, 3.1, 3.2, 3.3, 2.75]
    assert rec.values(NAV_HEADING) == [10.0, 20.0]
    assert rec.inner.garbage_lines == 0


def test_garbage_lines_are_ignored(tmp_path):
    scenario = {"interval": 0.1, "then": "silent", "steps": [
        {"publish": {NAV_HEADING: 30.0, NAV_DEPTH: 2.0, NAV_ALTITUDE: 1.0}},
        {"stream": 0.3},
        {"garbage": ["  NAV_DEPTH  ###  ###", "  NAV_DEPTH", "NAV_HEADING 12.5 not-a-number",
                     "  NAV_ALTITUDE   n/a   nan", "random text NAV_DEPTH 99",
                     "\u0000\u00ff\u00fe\u0007 binary junk", "\x1b[2J\x1b[H", "x" * 5000]},
        {"raw": "\xff\xfe NAV_DEPTH 99 \n"},
        {"stream": 0.3},
    ]}
    rec = Recording(tools(tmp_path, scenario))
    bridge = RiptideBridge(rec, stale_after=5.0)
    try:
        assert wait_until(lambda: rec.inner.garbage_lines >= 4 and len(rec.seen) >= 6, 5.0)
        time.sleep(0.4)
        obs = bridge.observe()
        assert obs.depth == pytest.approx(3.0) and obs.heading == pytest.approx(30.0)
    finally:
        bridge.close()
    assert {u[1] for u in rec.seen} == {30.0, 2.0, 1.0}
    assert rec.inner.garbage_lines == 4


def test_stale_data_detected_and_recovered(tmp_path):
    scenario = {"interval": 0.1, "steps": [
        {"publish": {NAV_HEADING: 45.0, NAV_DEPTH: 1.0, NAV_ALTITUDE: 2.0}},
        {"stream": 1.0},
        {"freeze": [NAV_DEPTH]},   # the depth sensor dies; uXMS goes on reprinting its value
        {"stream": 1.6},
        {"thaw": [NAV_DEPTH]},
        {"stream": 1.0},
        {"silent": 1.4},           # uXMS itself falls silent
    ], "then": "stream"}
    bridge = RiptideBridge(tools(tmp_path, scenario), stale_after=0.6)

    def depth_events():
        return [e["kind"] for e in bridge.events if e.get("variable") == NAV_DEPTH]
    try:
        assert wait_until(lambda: bridge.observe().depth == pytest.approx(3.0), 3.0)
        # the frozen depth: depth None, heading still there (new ones, 10 a second)
        assert wait_until(lambda: bridge.stale == {NAV_DEPTH}, 3.0)
        assert wait_until(lambda: bridge.observe().heading == 45.0, 1.0)
        assert bridge.observe().depth is None
        for _ in range(20):  # many observations, one event for the episode
            bridge.observe()
            time.sleep(0.02)
        assert depth_events() == ["stale"]
        assert wait_until(lambda: bridge.observe().depth == pytest.approx(3.0), 3.0)
        assert depth_events() == ["stale", "fresh"]
        # the silence: everything stale
        assert wait_until(lambda: bridge.stale == set(NAV_VARIABLES), 3.0)
        obs = bridge.observe()
        assert obs.depth is None and obs.heading is None
        assert wait_until(lambda: bridge.observe().heading == 45.0, 3.0)
        assert wait_until(lambda: bridge.observe().depth is not None, 1.0)
    finally:
        bridge.close()
    assert depth_events() == ["stale", "fresh", "stale", "fresh"]
    for var in (NAV_HEADING, NAV_ALTITUDE):
        assert [e["kind"] for e in bridge.events if e.get("variable") == var] == \
            ["stale", "fresh"]
    assert bridge.stale_events == 4


def test_failed_pokes_are_retried_and_reported(tmp_path):
    tr = tools(tmp_path, env=tool_env(tmp_path, FAKE_UPOKEDB_FAIL_FIRST="2"))
    try:
        tr.post_many([(DESIRED_HEADING, 90.0), (DESIRED_SPEED, 1.0)])
        assert wait_until(lambda: tr.pokes_ok == 1)
        assert tr.poke_failures == 2 and tr.pokes_given_up == 0
        assert [e["kind"] for e in tr.poke_events] == ["poke_failed", "poke_failed",
                                                       "poke_recovered"]
        assert tr.poke_events[0]["reason"] == "exit status 1"
        assert "failed to connect" in tr.poke_events[0]["output"]
        assert tr.poke_events[0]["values"] == {DESIRED_HEADING: 90.0, DESIRED_SPEED: 1.0}
        assert [r["value"] for r in pokes(tmp_path, DESIRED_HEADING)] == [90.0]
        assert len(pokes(tmp_path, DESIRED_HEADING, applied=False)) == 2
    finally:
        tr.close()


def test_pokes_given_up_after_the_retries(tmp_path):
    tr = tools(tmp_path, env=tool_env(tmp_path, FAKE_UPOKEDB_FAIL_FIRST="3"), poke_retries=1)
    try:
        tr.post(DESIRED_SPEED, 1.0)
        assert wait_until(lambda: tr.pokes_given_up == 1)
        assert tr.poke_failures == 2
        tr.post(DESIRED_SPEED, 1.0)  # the next post fails once more, then goes through
        assert wait_until(lambda: tr.pokes_ok == 1)
        assert [e["kind"] for e in tr.poke_events] == [
            "poke_failed", "poke_failed", "poke_gave_up", "poke_failed", "poke_recovered"]
        assert tr.status()["poke_failures"] == 3
    finally:
        tr.close()


def test_poke_timeout_kills_and_retries(tmp_path):
    tr = tools(tmp_path, env=tool_env(tmp_path, FAKE_UPOKEDB_HANG_FIRST="1"), poke_timeout=0.5)
    try:
        tr.post(DESIRED_HEADING, 12.0)
        assert wait_until(lambda: tr.pokes_ok == 1, 4.0)
        assert tr.poke_events[0]["reason"] == "timeout after 0.5 s"
        assert [r["value"] for r in pokes(tmp_path, DESIRED_HEADING)] == [12.0]
        assert zombie_children() == []
    finally:
        tr.close()


def test_lost_pokes_caught_when_confirming(tmp_path):
    env = tool_env(tmp_path, FAKE_UPOKEDB_LOSE_FIRST="1")
    tr = tools(tmp_path, env=env, confirm_pokes=True)
    try:
        tr.post(DESIRED_HEADING, 33.0)
        assert wait_until(lambda: tr.pokes_ok == 1)
        assert tr.poke_events[0]["reason"] == "unconfirmed: DESIRED_HEADING"
        assert [r["value"] for r in pokes(tmp_path, DESIRED_HEADING)] == [33.0]
    finally:
        tr.close()


def test_a_failed_poke_is_not_retried_once_superseded(tmp_path):
    env = tool_env(tmp_path, FAKE_UPOKEDB_FAIL_FIRST="1", FAKE_UPOKEDB_TICK="0.15")
    tr = tools(tmp_path, env=env, poke_workers=2)
    try:
        tr.post(DESIRED_HEADING, 1.0)   # invocation 1: will fail
        time.sleep(0.05)
        tr.post(DESIRED_HEADING, 2.0)   # invocation 2, meanwhile: newer (1 is cancelled)
        assert wait_until(lambda: tr.pokes_superseded + tr.pokes_cancelled == 1
                          and tr.pokes_ok == 1, 4.0)
        assert [r["value"] for r in pokes(tmp_path, DESIRED_HEADING)] == [2.0]
    finally:
        tr.close()


def test_close_stops_threads_and_uxms(tmp_path):
    bridge = RiptideBridge(tools(tmp_path))
    bridge.command(Command(heading=90.0, speed=1.0))
    assert wait_until(lambda: bridge.observe().depth is not None, 3.0)
    time.sleep(0.6)
    tr = bridge.transport
    proc, pid = tr._proc, tr.uxms_pid
    threads = [t for t in threading.enumerate() if t.name.startswith("riptide-")]
    assert len(threads) == 1 + 1 + len(tr._workers)  # keepalive, uXMS reader, poke workers
    assert len(tr._workers) == 6
    t0 = time.monotonic()
    bridge.close()
    assert time.monotonic() - t0 < 3.0
    assert not any(t.is_alive() for t in threads)
    assert proc.returncode == 0          # it quit on 'q', as asked
    assert not os.path.exists(f"/proc/{pid}")  # reaped: no zombie
    assert zombie_children() == []
    assert tr.uxms_pid is None
    bridge.close()  # idempotent


def test_close_terminates_a_uxms_that_will_not_quit(tmp_path):
    tr = tools(tmp_path, env=tool_env(tmp_path, FAKE_UXMS_IGNORE_Q="1"))
    proc = tr._proc
    assert wait_until(lambda: tr.rows_parsed > 0, 3.0)
    tr.close()
    assert proc.returncode == -15  # SIGTERM after 'q' was ignored for 1 s
    assert zombie_children() == []


def test_uxms_relaunched_when_it_exits(tmp_path):
    scenario = {"interval": 0.1, "steps": [
        {"publish": {NAV_HEADING: 1.0, NAV_DEPTH: 1.0, NAV_ALTITUDE: 1.0}}, {"stream": 0.2}],
        "then": "exit"}
    tr = tools(tmp_path, scenario, restart_delay=0.1)
    try:
        assert wait_until(lambda: tr.uxms_starts >= 3, 5.0)
        assert "uxms_exited" in [e["kind"] for e in tr.events]
    finally:
        tr.close()
    assert zombie_children() == []


# --- pymoos -------------------------------------------------------------------------------

class FakeMsg:
    """A fake pymoos.moos_msg."""

    def __init__(self, key, value):
        self._key, self._value = key, value

    def key(self):
        return self._key

    def is_double(self):
        return isinstance(self._value, float)

    def double(self):
        return self._value

    def is_string(self):
        return isinstance(self._value, str)

    def string(self):
        return self._value


def fake_pymoos():
    """A FAKE pymoos module object: comms() records every call made to it."""
    module = types.ModuleType("pymoos")
    module.instances = []

    class comms:  # noqa: N801 - the name pymoos gives it
        def __init__(self):
            self.calls, self.inbox = [], []
            module.instances.append(self)

        def set_on_connect_callback(self, f):
            self.calls.append(("set_on_connect_callback",))
            self.on_connect = f

        def set_on_mail_callback(self, f):
            self.calls.append(("set_on_mail_callback",))
            self.on_mail = f

        def run(self, host, port, name):
            self.calls.append(("run", host, port, name))
            return True

        def register(self, name, interval):
            self.calls.append(("register", name, interval))
            return True

        def fetch(self):
            mail, self.inbox = self.inbox, []
            return mail

        def notify(self, name, value, t):
            self.calls.append(("notify", name, value, t))
            return True

        def close(self, nice):
            self.calls.append(("close", nice))
            return True

    module.comms = comms
    module.time = lambda: 5000.25
    return module


def test_pymoos_selected_when_it_imports(monkeypatch):
    pymoos = fake_pymoos()
    monkeypatch.setitem(sys.modules, "pymoos", pymoos)
    tr = select_transport(host="riptide.local", port=9001, name="gozone_test")
    assert isinstance(tr, PymoosTransport)
    comms = pymoos.instances[0]
    assert comms.calls == [("set_on_connect_callback",), ("set_on_mail_callback",),
                           ("run", "riptide.local", 9001, "gozone_test")]
    assert comms.on_connect() is True
    assert comms.calls[3:] == [("register", v, 0) for v in SUBSCRIBED]
    bridge = RiptideBridge(tr)
    try:
        comms.inbox = [FakeMsg(NAV_DEPTH, 2.0), FakeMsg(NAV_ALTITUDE, 3.5),
                       FakeMsg(NAV_HEADING, 370.0), FakeMsg("DB_UPTIME", 9.0),
                       FakeMsg(NAV_DEPTH, "not a double")]
        assert comms.on_mail() is True
        obs = bridge.observe()
        assert (obs.t, obs.depth, obs.heading) == (5000.25, 5.5, pytest.approx(10.0))
        assert not obs.manual
        comms.inbox = [FakeMsg(MOOS_MANUAL_OVERIDE, "TRUE")]  # a string, as pHelmIvP reads it
        comms.on_mail()
        assert bridge.observe().manual
        comms.inbox = [FakeMsg(MOOS_MANUAL_OVERIDE, "false")]
        comms.on_mail()
        assert not bridge.observe().manual
        bridge.command(Command(heading=45.0, speed=1.0))
        expected = [("notify", DESIRED_HEADING, 45.0, 5000.25),
                    ("notify", DESIRED_SPEED, 1.0, 5000.25),
                    ("notify", DESIRED_DEPTH, 0.0, 5000.25)]
        assert wait_until(lambda: [c for c in comms.calls if c[0] == "notify"][:3] == expected)
    finally:
        bridge.close()
    assert comms.calls[-4:] == [("notify", DESIRED_HEADING, 45.0, 5000.25),  # the final stop
                                ("notify", DESIRED_SPEED, 0.0, 5000.25),
                                ("notify", DESIRED_DEPTH, 0.0, 5000.25), ("close", True)]


def test_pymoos_reads_the_moos_file_and_older_layout(monkeypatch, tmp_path):
    outer = types.ModuleType("pymoos")
    outer.pymoos = fake_pymoos()  # older builds: ``from pymoos import pymoos``
    monkeypatch.setitem(sys.modules, "pymoos", outer)
    assert import_pymoos() is outer.pymoos
    moos = tmp_path / "riptide.moos"
    moos.write_text("// Riptide\nServerHost = 192.168.1.20\nServerPort = 9000\nCommunity = r\n")
    bridge = RiptideBridge.connect(moos_file=str(moos), prefer="pymoos")
    try:
        assert isinstance(bridge.transport, PymoosTransport)
        assert ("run", "192.168.1.20", 9000, "gozone_riptide") in outer.pymoos.instances[0].calls
    finally:
        bridge.close()


def test_tools_selected_when_pymoos_does_not_import(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pymoos", None)  # import pymoos -> ImportError
    with pytest.raises(ImportError):
        select_transport(prefer="pymoos")
    tr = select_transport(uxms=FAKE_UXMS, upokedb=FAKE_UPOKEDB, env=tool_env(tmp_path))
    try:
        assert isinstance(tr, ToolsTransport)
    finally:
        tr.close()
    monkeypatch.setitem(sys.modules, "pymoos", fake_pymoos())
    tr = select_transport(prefer="tools", uxms=FAKE_UXMS, upokedb=FAKE_UPOKEDB,
                          env=tool_env(tmp_path))
    try:
        assert isinstance(tr, ToolsTransport)  # pymoos is there, but not wanted
    finally:
        tr.close()
    with pytest.raises(ValueError):
        select_transport(prefer="ros")


# --- safety: fresh readings, lost sensors, the operator, ordered pokes, the final stop ----

class WallRecording(Recording):
    """A Recording that also notes the wall time (``time.time()``) of each update."""

    def __init__(self, inner):
        super().__init__(inner)
        self.wall = []

    def poll(self):
        got = super().poll()
        now = time.time()
        self.wall.extend((now, u) for u in got)
        return got


def test_a_reading_counts_once():
    """observe() hands each NAV message once: the same reading is not handed again on the next
    poll, and a message whose MOOS time is not newer is not a reading."""
    tr = FakeTransport()
    with RiptideBridge(tr) as bridge:
        tr.feed(NAV_DEPTH=1.0, NAV_ALTITUDE=2.0, NAV_HEADING=10.0)
        first, again = bridge.observe(), bridge.observe()
        assert (first.depth, first.heading) == (3.0, 10.0)
        assert (again.depth, again.heading) == (None, None)
        tr.feed(NAV_DEPTH=1.5)  # the vehicle's depth alone is not a new sounding
        assert bridge.observe().depth is None
        tr.feed(NAV_HEADING=20.0)
        assert bridge.observe().heading == 20.0 and bridge.observe().heading is None
        # (name, value, arrival, MOOS time): only a later MOOS time is a new message
        now = time.monotonic()
        tr.updates.extend([(NAV_ALTITUDE, 4.0, now, 50.0)])
        assert bridge.observe().depth == 5.5
        tr.updates.extend([(NAV_ALTITUDE, 4.0, now, 50.0), (NAV_ALTITUDE, 9.0, now, 49.0)])
        assert bridge.observe().depth is None  # a repeat, and an older one
        assert [e["kind"] for e in bridge.events] == ["moos_time_backwards"]
        tr.updates.append((NAV_ALTITUDE, 4.0, now, 50.5))
        assert bridge.observe().depth == 5.5


def test_a_spike_seen_once_fires_no_crossing():
    """One spike of the sounder, then nothing new for four polls: observe() hands it once
    (it used to hand it at every poll), and the supervisor (confirm: 3), armed, does not fire
    the crossing. (The supervisor also takes an exact repeat for no fresh reading: two
    defences.)"""
    from petri.mission_net import build_mission_net
    from reasoning import Reasoner, load_mission
    from gozone_runtime.supervisor import Supervisor

    mission_text = """gozone: 1
name: pond
speed: 0.5
detection: {hysteresis: 0.1, confirm: 3}
zones: {a: [0, 0], b: [10, 0], c: [10, 10]}
cycles:
  tri:
    - {from: a, to: b, heading: 90, until: {crosses: 5.0, going: deeper}}
    - {from: b, to: c, heading: 0, until: {elapsed: 20}}
    - {from: c, to: a, heading: 225, until: {elapsed: 20}}
"""
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "pond.yaml"
        path.write_text(mission_text)
        mission = load_mission(str(path))
        with Reasoner(mission) as r:
            net = build_mission_net(r.query("reach b"), mission)

    def fly(observations):
        sup = Supervisor(net, sensors=("echosounder", "compass"))
        for obs in observations:
            sup.step(obs)
        return [f["transition"] for f in sup.fired]

    clock = iter(range(1000))
    tr = FakeTransport()
    bridge = RiptideBridge(tr, clock=lambda: float(next(clock)) * 0.5)
    seen = []
    try:
        # (values vary a little, as real ones do: the supervisor takes a value repeated
        # exactly for safety.sensor_timeout for a frozen sensor)
        for k in range(8):   # shallow water, a reading each poll
            tr.feed(NAV_DEPTH=0.0, NAV_ALTITUDE=2.0 + 0.01 * (k % 2), NAV_HEADING=90.0 + k)
            seen.append(bridge.observe())
        tr.feed(NAV_DEPTH=0.0, NAV_ALTITUDE=9.0, NAV_HEADING=98.0)  # one spike
        seen.append(bridge.observe())
        for k in range(4):   # four polls, nothing new from the sounder
            tr.feed(NAV_HEADING=99.0 + k)
            seen.append(bridge.observe())
    finally:
        bridge.close()
    assert [o.depth for o in seen].count(9.0) == 1  # (observe() used to hand it 5 times)
    fired = fly(seen)
    assert "arm_1" in fired and not any(t.startswith("arrive") for t in fired), fired


def test_stale_nav_stops_the_riptide(tmp_path):
    """NAV data frozen (uXMS goes on reprinting the last rows, times unchanged): within
    sensor_timeout (+ 1 s) of the last fresh message the bridge itself posts DESIRED_SPEED 0
    and DESIRED_DEPTH 0, holds them while the data stays stale, and posts the command again
    when the data comes back."""
    scenario = {"interval": 0.1, "then": "stream", "steps": [
        {"publish": {NAV_HEADING: 90.0, NAV_DEPTH: 1.0, NAV_ALTITUDE: 2.0}},
        {"stream": 1.0},
        {"freeze": [NAV_HEADING, NAV_DEPTH, NAV_ALTITUDE]},
        {"stream": 3.5},
        {"thaw": [NAV_HEADING, NAV_DEPTH, NAV_ALTITUDE]},
    ]}
    env = tool_env(tmp_path, FAKE_UPOKEDB_TICK="0.2")  # uPokeDB's real 5 Hz ticks
    rec = WallRecording(tools(tmp_path, scenario, env=env))
    bridge = RiptideBridge(rec, sensor_timeout=1.5)
    try:
        bridge.command(Command(heading=90.0, speed=1.0))
        assert wait_until(lambda: bridge.lost, 5.0)
        assert wait_until(lambda: not bridge.lost, 5.0)
        back = time.time()
        time.sleep(1.2)
    finally:
        bridge.close()
    last_fresh = max(w for w, u in rec.wall if w < back - 1.0)
    speeds = sorted(pokes(tmp_path, DESIRED_SPEED), key=lambda r: r["t"])
    assert any(r["value"] == 1.0 for r in speeds if r["t"] < last_fresh)
    stop = next(r for r in speeds if r["t"] > last_fresh and r["value"] == 0.0)
    assert stop["t"] - last_fresh <= 1.5 + 1.0, (stop["t"] - last_fresh)
    together = {r["var"]: r["value"] for r in pokes(tmp_path)
                if r["invocation"] == stop["invocation"]}
    assert together == {DESIRED_HEADING: 90.0, DESIRED_SPEED: 0.0, DESIRED_DEPTH: 0.0}
    held = [r["value"] for r in speeds if stop["t"] <= r["t"] < back]
    assert len(held) >= 3 and set(held) == {0.0}  # the keepalive holds the stop
    assert any(r["value"] == 1.0 for r in speeds if r["t"] > back)  # the command again
    kinds = [e["kind"] for e in bridge.events if e["kind"].startswith("sensor")]
    assert kinds == ["sensor_lost", "sensor_back"]


def test_manual_override_pauses_and_silences_the_bridge(tmp_path):
    """MOOS_MANUAL_OVERIDE "true" (a string, as pHelmIvP reads it): observations say manual,
    nothing is posted (a poke on its way is killed), and "false" gives the Riptide back."""
    scenario = {"interval": 0.1, "then": "stream", "steps": [
        {"publish": {NAV_HEADING: 90.0, NAV_DEPTH: 1.0, NAV_ALTITUDE: 2.0}},
        {"stream": 1.0},
        {"publish": {MOOS_MANUAL_OVERIDE: "true"}},
        {"stream": 2.0},
        {"publish": {MOOS_MANUAL_OVERIDE: "FALSE"}},
    ]}
    env = tool_env(tmp_path, FAKE_UPOKEDB_TICK="0.2")
    bridge = RiptideBridge(tools(tmp_path, scenario, env=env))
    manual = []
    try:
        bridge.command(Command(heading=90.0, speed=1.0))
        end = time.monotonic() + 6.0
        while time.monotonic() < end and not (True in manual and manual[-1] is False):
            manual.append(bridge.observe().manual)
            time.sleep(0.05)
        time.sleep(1.0)
    finally:
        bridge.close()
    assert manual[0] is False and True in manual and manual[-1] is False
    on = next(e["t"] for e in bridge.events if e["kind"] == "manual")
    off = next(e["t"] for e in bridge.events if e["kind"] == "automatic")
    assert 1.5 < off - on < 2.5
    applied = [r["t"] for r in pokes(tmp_path)]
    assert any(t < on for t in applied) and any(t > off for t in applied)
    assert not [t for t in applied if on + 0.05 < t < off], (on, off)


def test_a_superseded_poke_in_flight_is_cancelled(tmp_path):
    """Heading 90 goes out on a slow uPokeDB (1 s), heading 200 right after on a fast one:
    the first is killed, so 90 never lands after 200. The same value posted again (the
    keepalive) does not kill the poke in flight."""
    env = tool_env(tmp_path, FAKE_UPOKEDB_DELAY_FIRST="1", FAKE_UPOKEDB_DELAY="1.0")
    tr = tools(tmp_path, env=env)
    try:
        tr.post_many([(DESIRED_HEADING, 90.0), (DESIRED_SPEED, 1.0)])
        time.sleep(0.15)
        tr.post_many([(DESIRED_HEADING, 200.0), (DESIRED_SPEED, 1.0)])
        assert wait_until(lambda: tr.pokes_ok == 1 and tr.pokes_cancelled == 1, 4.0)
        time.sleep(1.2)  # when the slow one would have landed
        assert [r["value"] for r in pokes(tmp_path, DESIRED_HEADING)] == [200.0]
        assert [e["kind"] for e in tr.poke_events] == ["poke_cancelled"]
    finally:
        tr.close()
    assert zombie_children() == []
    env = tool_env(tmp_path / "same", FAKE_UPOKEDB_DELAY_FIRST="1", FAKE_UPOKEDB_DELAY="0.5")
    (tmp_path / "same").mkdir()
    tr = tools(tmp_path / "same", env=env)
    try:
        tr.post_many([(DESIRED_HEADING, 90.0)])
        time.sleep(0.15)
        tr.post_many([(DESIRED_HEADING, 90.0)])  # the keepalive's re-post
        assert wait_until(lambda: tr.pokes_ok == 2, 4.0)
        assert tr.pokes_cancelled == 0
    finally:
        tr.close()


def test_every_event_reaches_the_listener():
    """Events are numbered; a reader asking for those after the last it saw gets all that
    are kept and the count of the dropped; the listener gets every one, however many."""
    got = []
    log = EventLog(maxlen=3, listener=got.append)
    for k in range(10):
        log.append({"kind": "x", "k": k})
    assert len(log) == 3 and [e["seq"] for e in log] == [8, 9, 10]
    assert [e["k"] for e in got] == list(range(10))
    items, lost = log.since(4)
    assert [e["seq"] for e in items] == [8, 9, 10] and lost == 3
    # the bridge takes its transport's events as they come, and hands them on
    tr = FakeTransport()
    tr.events = EventLog(maxlen=2)
    tr.events.append({"t": 1.0, "kind": "connected"})
    seen = []
    bridge = RiptideBridge(tr, on_event=seen.append)
    try:
        for k in range(5):
            tr.events.append({"t": 2.0 + k, "kind": "mail_error", "k": k})
    finally:
        bridge.close()
    kinds = [(e["kind"], e.get("source")) for e in seen]
    assert kinds[:6] == [("connected", "transport")] + [("mail_error", "transport")] * 5
    assert [e["seq"] for e in seen] == list(range(1, len(seen) + 1))
