"""The live view: an independent Foxglove WebSocket client sees the channels and the run, the
abort service needs the token, a viewer that never reads does not slow the supervisor, and the
station's server refuses a tokenless abort."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytest.importorskip("foxglove")
pytest.importorskip("websockets")

from livesim import FoxgloveClient, LiveRun, StalledViewer, TY_COLO, get_json, post  # noqa: E402

from gozone_runtime.telemetry import CHANNELS  # noqa: E402
from gozone_runtime.view import parse_live  # noqa: E402

QUERY = "loop small_l 1 time"


def test_live_address():
    assert parse_live("8765") == ("127.0.0.1", 8765)
    assert parse_live("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_live("[::1]:9000") == ("::1", 9000)
    for bad in ("", ":8765", "x", "65535", "0"):
        with pytest.raises(ValueError):
            parse_live(bad)


def test_foxglove_client_sees_the_run_and_aborts_it_with_the_token():
    run = LiveRun(QUERY, "--json", realtime=15)
    try:
        assert run.ws_url.startswith("ws://127.0.0.1:")  # loopback unless named
        c = FoxgloveClient(run.ws_url)
        c.pump(10, until=lambda: set(ch["topic"] for ch in c.channels.values()) >= set(CHANNELS)
               and "/gozone/abort" in c.services)
        advertised = {ch["topic"]: ch for ch in c.channels.values()}
        assert set(advertised) == set(CHANNELS)
        for ch in advertised.values():
            assert ch["encoding"] == "json" and ch["schemaEncoding"] == "jsonschema"
            assert json.loads(ch["schema"])["type"] == "object"
        c.subscribe_all()

        def steps():
            return {m["step"] for t, _, m in c.messages if t == "/gozone/state"}
        c.pump(30, until=lambda: len(steps()) >= 3)
        assert len(steps()) >= 3, steps()  # the step changes as the run goes
        assert any(t == "/gozone/track" for t, _, _ in c.messages)
        # A tokenless POST on the station and a wrong token on the service: refused, the
        # mission goes on.
        code, body = post(run.http + "/abort")
        assert code == 403 and "token" in body["error"]
        code, _ = post(run.http + "/abort", b'{"token": "nope"}',
                       {"Content-Type": "application/json"})
        assert code == 403
        wrong = c.call("/gozone/abort", {"token": "not-" + run.token})
        c.pump(5, until=lambda: any(f["callId"] == wrong for f in c.failures))
        assert any(f["callId"] == wrong for f in c.failures)
        n = len(steps())
        c.pump(30, until=lambda: len(steps()) > n)
        assert len(steps()) > n  # still flying
        state = get_json(run.http + "/api/live")["state"]
        assert state["status"] == "running"
        ok = c.call("/gozone/abort", {"token": run.token})
        c.pump(5, until=lambda: ok in c.responses)
        assert json.loads(c.responses[ok]) == {"accepted": True}

        def ended():
            return [m for t, _, m in c.messages if t == "/gozone/events" and m["kind"] == "end"]
        c.pump(10, until=ended)
        assert ended() and ended()[0]["status"] == "aborted" and ended()[0]["cause"] == "operator"
        c.close()
        code, out, err = run.wait()
        assert code == 1, err
        report = json.loads(out[out.index("{"):])
        assert report["status"] == "aborted" and report["cause"] == "operator"
        assert any(e["kind"] == "operator_abort" and "Foxglove" in e["message"]
                   for e in report["events"])
    finally:
        run.kill()


def test_both_names_of_the_protocol_are_served():
    """Lichtblick and clients written from the specification ask for foxglove.websocket.v1;
    the SDK knows foxglove.sdk.v1: either gets the server's advertisement."""
    run = LiveRun(QUERY, realtime=5)  # 45 s of flight: time for both clients, even loaded
    try:
        for name in ("foxglove.websocket.v1", "foxglove.sdk.v1"):
            c = FoxgloveClient(run.ws_url, subprotocols=[name])
            assert c.ws.subprotocol == name
            c.pump(10, until=lambda: c.server_info is not None and len(c.channels) == 5)
            assert c.server_info["name"] == "gozone"
            assert {ch["topic"] for ch in c.channels.values()} == set(CHANNELS)
            c.subscribe_all()
            c.pump(10, until=lambda: any(t == "/gozone/state" for t, _, _ in c.messages))
            assert any(t == "/gozone/state" for t, _, _ in c.messages)
            c.close()
    finally:
        run.kill()


def test_a_viewer_that_never_reads_does_not_slow_the_supervisor():
    """Margin: the run may end up to 2 s (of 11 s) late on a busy machine; a blocked
    publisher would hold it for the whole backlog instead (the viewer reads nothing)."""
    realtime = 20.0
    run = LiveRun(QUERY, "--json", realtime=realtime)
    try:
        viewers = [StalledViewer(run.port) for _ in range(3)]
        assert all(v.channels for v in viewers)
        code, out, err = run.wait()
        assert code == 0, err
        report = json.loads(out[out.index("{"):])
        assert report["status"] == "done"
        due = report["sim_time"] / realtime
        assert due - 0.5 <= report["wall_time"] <= due + 2.0, (report["wall_time"], due)
        # the very firings of a run nobody watched (the same seed, the simulator is exact)
        p = subprocess.run([sys.executable, "-m", "cli", "simulate", str(TY_COLO), QUERY,
                            "--json"], capture_output=True, text=True, timeout=120)
        alone = json.loads(p.stdout)
        assert report["fired"] == alone["fired"]
        for v in viewers:
            v.close()
    finally:
        run.kill()
