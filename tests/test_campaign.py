"""Campaigns: seeded conditions, the Wilson interval, and runs on real Dask processes.

The Dask tests start a real ``dask scheduler`` and two real ``dask worker`` processes on free
127.0.0.1 ports, run a campaign through ``--scheduler``, compare it run for run with a local
cluster and with a plain loop in this process, kill a worker mid-campaign, and show that a
worker without the project gives a clear error.
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from campaign.flights import (CampaignSpec, SequentialExecutor, Setup, fly,
                                     parse_fault_range, parse_range, run_campaign, summarize,
                                     wilson_interval, write_rows)
from cli.main import main

ROOT = Path(__file__).resolve().parents[1]
MISSION = str(ROOT / "examples" / "ty_colo.yaml")
QUERY = "loop small_l 2 times"
DASK = Path(sys.executable).parent / "dask"


# --- without Dask ---------------------------------------------------------------------------
def test_ranges_and_faults():
    assert parse_range("0:0.5", "x") == (0.0, 0.5)
    assert parse_range("2", "x") == (2.0, 2.0)
    for bad in ("a:b", "1:2:3", "0.5:0.1", "-1:0", "nan"):
        with pytest.raises(ValueError):
            parse_range(bad, "x")
    with pytest.raises(ValueError):
        parse_range("0:2", "p", hi=1.0)
    f = parse_fault_range("freeze@10:20")
    assert (f.kind, f.t, f.d) == ("freeze", (10.0, 20.0), None)
    assert f.text(0.25, 0.9) == "freeze@12.5"
    c = parse_fault_range("clock@100:200:-5:5")
    assert (c.t, c.s) == ((100.0, 200.0), (-5.0, 5.0))
    assert c.text(0.5, 0.5) == "clock@150:0"
    for bad in ("sonar@1", "echosounder@", "clock@1+2", "clock@1", "compass@5:1"):
        with pytest.raises(ValueError):
            parse_fault_range(bad)


def test_each_run_has_its_own_stream():
    spec = CampaignSpec(noise=(0.0, 0.2), dropout=(0.0, 0.5), current_speed=(0.0, 0.1),
                        offset=(0.0, 10.0), models=("kinematic", "folaga"),
                        faults=(parse_fault_range("echosounder@100:300+10:20"),))
    # run i draws from the i-th child of SeedSequence(seed), whatever else is drawn
    child = np.random.SeedSequence(11).spawn(6)[5]
    assert np.array_equal(np.random.default_rng(child).random(8),
                          np.random.default_rng(np.random.SeedSequence(
                              11, spawn_key=(5,))).random(8))
    runs = [spec.draw(11, i) for i in range(50)]
    assert runs == [spec.draw(11, i) for i in range(50)]
    assert spec.draw(12, 3) != runs[3]
    for r in runs:
        assert 0.0 <= r["noise"] <= 0.2 and 0.0 <= r["dropout"] <= 0.5
        assert math.hypot(r["current_east"], r["current_north"]) == pytest.approx(
            r["current_speed"])
        assert math.hypot(r["offset_east"], r["offset_north"]) <= 10.0 + 1e-9
        t, d = r["faults"].split("@")[1].split("+")
        assert 100 <= float(t) <= 300 and 10 <= float(d) <= 20
    assert {r["model"] for r in runs} == {"kinematic", "folaga"}
    # a fixed value does not shift the others' draws
    fixed = CampaignSpec(noise=(0.1, 0.1), dropout=(0.0, 0.5), current_speed=(0.0, 0.1),
                         offset=(0.0, 10.0), models=("kinematic", "folaga"),
                         faults=spec.faults)
    assert [fixed.draw(11, i)["dropout"] for i in range(5)] == [r["dropout"] for r in runs[:5]]


def test_wilson_interval_against_scipy():
    from scipy.stats import binomtest
    for k, n in ((0, 10), (3, 10), (10, 10), (57, 200), (999, 1000)):
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        lo, hi = wilson_interval(k, n)
        assert lo == pytest.approx(ci.low, abs=1e-9) and hi == pytest.approx(ci.high, abs=1e-9)


def test_summary_counts_and_quantiles(tmp_path):
    rows = []
    for i, (status, cause, t) in enumerate([("done", "", 100.0), ("done", "", 300.0),
                                            ("aborted", "echosounder_lost", 50.0),
                                            ("grounded", "land", 70.0),
                                            ("aborted", "echosounder_lost", 60.0)]):
        rows.append({"run": i, "seed": i, "model": "kinematic", "noise": 0.0, "dropout": 0.0,
                     "spikes": 0.0, "current_speed": 0.0, "current_dir": 0.0,
                     "current_east": 0.0, "current_north": 0.0, "offset_east": 0.0,
                     "offset_north": 0.0, "faults": "", "status": status, "cause": cause,
                     "sim_time": t, "firings": 1, "laps": 0,
                     "arrivals": {"b1": (float(i), 0.0, 1, None)}})
    s = summarize(rows)
    assert s["success"]["count"] == 2 and s["success"]["probability"] == 0.4
    assert s["statuses"] == {"done": 2, "aborted": 2, "grounded": 1}
    assert s["causes"] == {"aborted": {"echosounder_lost": 2}, "grounded": {"land": 1}}
    assert s["duration"]["done"]["median"] == 200.0 and s["duration"]["all"]["min"] == 50.0
    assert s["spread"]["b1"]["mean"] == [2.0, 0.0]
    assert s["spread"]["b1"]["rms"] == pytest.approx(math.sqrt(2.0))
    write_rows(tmp_path / "r.csv", rows)
    with open(tmp_path / "r.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["status"] for r in table] == [r["status"] for r in rows]
    assert table[3]["b1_east"] == "3.0"


def _setup(query=QUERY):
    from petri.mission_net import build_mission_net
    from reasoning import Reasoner, load_mission
    from bathymetry import Bathymetry

    m = load_mission(MISSION)
    with Reasoner(m) as r:
        plan = r.query(query)
    z = m.zones[plan.start]
    return Setup(build_mission_net(plan, m), (z.east, z.north), Bathymetry.load(m.bathymetry))


def test_success_probability_inside_its_interval_against_an_independent_count():
    from gozone_runtime.simulate import SimOptions, simulate

    # Fixed conditions (noise, dropouts, a start 25 m off in a random bearing) under which the
    # plan fails about as often as it succeeds.
    setup = _setup("reach c1")
    spec = CampaignSpec(noise=(0.1, 0.1), dropout=(0.3, 0.3), offset=(25.0, 25.0))
    rows = run_campaign(setup, spec, 40, 5, SequentialExecutor())
    s = summarize(rows)
    lo, hi = s["success"]["interval"]
    assert 5 < s["success"]["count"] < 35, "conditions too easy or too hard to test anything"
    assert s["success"]["count"] == sum(r["status"] == "done" for r in rows)
    # an independent count: many more runs of the same conditions, flown by simulate()
    # directly with their own random numbers
    rng = np.random.default_rng(2024)
    n = 300
    done = 0
    for _ in range(n):
        b = rng.uniform(0, 2 * math.pi)
        rep = simulate(setup.net, setup.start, setup.bathymetry,
                       SimOptions(seed=int(rng.integers(2 ** 31)), noise=0.1, dropout=0.3,
                                  offset=(25.0 * math.sin(b), 25.0 * math.cos(b)),
                                  record_every=100000))
        done += rep.status == "done"
    assert lo <= done / n <= hi, (done, n, lo, hi)


def test_a_failed_run_flies_again_the_same():
    setup = _setup("reach c1")
    spec = CampaignSpec(noise=(0.1, 0.1), dropout=(0.3, 0.3), offset=(25.0, 25.0))
    rows = run_campaign(setup, spec, 8, 5, SequentialExecutor())
    row = next(r for r in rows if r["status"] != "done")
    conditions = {k: row[k] for k in ("run", "seed", "model", "noise", "dropout", "spikes",
                                      "current_speed", "current_dir", "current_east",
                                      "current_north", "offset_east", "offset_north",
                                      "faults")}
    again, report = fly(setup, conditions, keep_trajectory=True)
    assert again == row and len(report.trajectory) > 10


def test_a_run_that_raises_is_a_row_not_the_end_of_the_campaign():
    setup = _setup("reach c1")
    broken = Setup(None, setup.start, setup.bathymetry)       # no net: simulate() raises
    rows = run_campaign(broken, CampaignSpec(), 3, 0, SequentialExecutor())
    assert [r["status"] for r in rows] == ["error"] * 3
    assert rows[0]["cause"].startswith("AttributeError")
    s = summarize(rows)
    assert s["success"]["count"] == 0 and s["statuses"] == {"error": 3}


def test_the_plot_draws_the_failed_runs(tmp_path):
    from campaign.plot import plot_campaign
    from reasoning import load_mission

    setup = _setup("reach c1")
    spec = CampaignSpec(noise=(0.1, 0.1), dropout=(0.3, 0.3), offset=(25.0, 25.0))
    rows = run_campaign(setup, spec, 6, 5, SequentialExecutor())
    assert any(r["status"] != "done" for r in rows)
    out = plot_campaign(tmp_path / "c.png", load_mission(MISSION), setup, rows, summarize(rows))
    assert Path(out).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_campaign_usage_errors(capsys, tmp_path):
    for args in (["--noise", "0.3:0.1"], ["--dropout", "0:2"], ["--model", "riptide"],
                 ["--fault", "sonar@1"], ["--workers", "0"],
                 ["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
                 ["--params", "p.yaml"], ["--plot", "/nonexistent/dir/c.png"]):
        code = main(["campaign", MISSION, QUERY, "--runs", "3", *args])
        err = capsys.readouterr().err
        assert code == 2, args
        assert err.startswith("gozone: error: ") and err.count("\n") == 1, err
    code = main(["campaign", MISSION, QUERY, "--runs", "2", "-o", str(tmp_path / "x.parquet"),
                 "--workers", "1"])
    err = capsys.readouterr().err
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        assert code == 2 and "pyarrow" in err


# --- on real Dask processes -----------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args, **kwargs):
    return subprocess.Popen([str(DASK), *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, **kwargs)


def _stop(procs):
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _wait_workers(address, n, timeout=60.0):
    from distributed import Client
    with Client(address, timeout="30s", set_as_default=False) as c:
        c.wait_for_workers(n, timeout=timeout)
        return {w: info.get("name") for w, info in c.scheduler_info(n_workers=-1)["workers"]
                .items()}


@pytest.fixture(scope="module")
def cluster():
    if not DASK.exists():
        pytest.skip("no dask command line next to this Python")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start(["scheduler", "--host", "127.0.0.1", "--port", str(port),
                        "--no-dashboard"])
    workers = [_start(["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                       "--host", "127.0.0.1", "--name", f"w{k}"]) for k in range(2)]
    try:
        _wait_workers(address, 2)
        yield address, workers
    finally:
        _stop(workers + [scheduler])


def _read(path):
    with open(path) as f:
        return f.read()


def test_campaign_through_a_scheduler_is_the_local_campaign_run_for_run(cluster, tmp_path,
                                                                        capsys):
    address, _ = cluster
    common = [MISSION, QUERY, "--runs", "16", "--seed", "9", "--noise", "0.05:0.3",
              "--dropout", "0.2:0.6", "--offset", "0:25", "--current-speed", "0:0.02"]
    assert main(["campaign", *common, "--scheduler", address, "--json",
                 "-o", str(tmp_path / "remote.csv")]) == 0
    captured = capsys.readouterr()
    remote = json.loads(captured.out)
    assert captured.err == ""            # no progress bar under --json, no dask chatter
    assert remote["workers"] == 2 and remote["scheduler"] == address
    assert main(["campaign", *common, "--workers", "2", "-o", str(tmp_path / "local.csv")]) == 0
    text = capsys.readouterr().out
    assert _read(tmp_path / "remote.csv") == _read(tmp_path / "local.csv")
    # and a plain loop in this process gives the same rows again
    spec = CampaignSpec(noise=(0.05, 0.3), dropout=(0.2, 0.6), offset=(0.0, 25.0),
                        current_speed=(0.0, 0.02))
    rows = run_campaign(_setup(), spec, 16, 9, SequentialExecutor())
    write_rows(tmp_path / "plain.csv", rows)
    assert _read(tmp_path / "plain.csv") == _read(tmp_path / "remote.csv")
    s = summarize(rows)
    assert remote["success"] == s["success"] and remote["statuses"] == s["statuses"]
    lo, hi = s["success"]["interval"]
    assert f"success: {s['success']['count']}/16" in text
    assert f"{100 * lo:.1f} % to {100 * hi:.1f} %" in text


def test_a_worker_that_cannot_import_the_project_is_a_clear_error(tmp_path):
    from campaign.executor import ExecutorError, open_executor

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start(["scheduler", "--host", "127.0.0.1", "--port", str(port),
                        "--no-dashboard"])
    # dask importable, the project not: no site (.pth) processing, cwd outside the checkout
    import distributed
    site = str(Path(distributed.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=site)
    worker = subprocess.Popen([sys.executable, "-S", "-m", "distributed.cli.dask_worker",
                               address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                               "--host", "127.0.0.1"], cwd=str(tmp_path), env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    try:
        _wait_workers(address, 1)
        started = time.monotonic()
        with pytest.raises(ExecutorError, match="cannot import the gozone project"):
            with open_executor(address, timeout=20):
                pass
        assert time.monotonic() - started < 15
        _stop([worker])
        # a cluster that loses every worker mid-map: an error once none has come back
        good = _start(["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                       "--host", "127.0.0.1"])
        _wait_workers(address, 1)
        with open_executor(address, timeout=3) as ex:
            def kill(done, total):
                if done == 0:
                    os.killpg(good.pid, signal.SIGKILL)
            with pytest.raises(ExecutorError, match="every dask worker .* is gone"):
                ex.map(time.sleep, [0.5] * 8, batch_size=1, progress=kill)
    finally:
        _stop([worker, scheduler] + ([good] if "good" in locals() else []))
    # and no scheduler at all: a clear error too, not a hang
    with pytest.raises(ExecutorError, match="cannot reach the dask scheduler"):
        with open_executor(address, timeout=2):
            pass


def test_a_worker_lost_mid_campaign_costs_a_retry_not_the_campaign(cluster):
    from campaign.executor import open_executor

    address, workers = cluster
    setup = _setup()
    spec = CampaignSpec(noise=(0.05, 0.3), dropout=(0.2, 0.6), offset=(0.0, 25.0))
    expected = run_campaign(setup, spec, 16, 4, SequentialExecutor())
    killed = []

    def kill_one(done, total):
        if done > 0 and not killed:          # a batch is back: the other worker is busy
            os.killpg(workers[1].pid, signal.SIGKILL)
            killed.append(done)

    with open_executor(address) as ex:
        from functools import partial
        rows = ex.map(partial(fly, setup), [spec.draw(4, i) for i in range(16)],
                      batch_size=2, progress=kill_one)
    assert killed and killed[0] < 16
    assert workers[1].wait(timeout=10) is not None
    assert rows == expected


# --- addresses that are not a Dask scheduler (loopback only) --------------------------------
class _Listener:
    """A TCP listener on 127.0.0.1 that accepts and then stays silent, sends ``reply``, or
    (``full``) never accepts, with its one-connection queue already taken: a connection to
    it then waits like one to an unroutable address."""

    def __init__(self, mode="silent", reply=b""):
        import threading
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(0 if mode == "full" else 8)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.held = []
        if mode == "full":
            self.held.append(socket.create_connection(self.sock.getsockname()))
            return

        def serve():
            while True:
                try:
                    conn, _ = self.sock.accept()
                except OSError:
                    return
                self.held.append(conn)
                if reply:
                    conn.sendall(reply)
        threading.Thread(target=serve, daemon=True).start()

    def close(self):
        try:
            self.sock.shutdown(socket.SHUT_RDWR)      # wakes the accept() waiting on it
        except OSError:
            pass
        for s in self.held + [self.sock]:
            s.close()


def test_an_address_that_is_not_a_scheduler_is_one_line_within_the_connect_timeout(
        monkeypatch, capsys):
    import struct

    import campaign.executor as executor
    import cli.campaign

    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", 2.0)
    # the address is checked before the mission is planned and its bathymetry loaded
    monkeypatch.setattr(cli.campaign, "_setup", lambda *a: pytest.fail("planned first"))
    cases = [(_Listener("silent"), "sent no Dask handshake within 2 s"),
             (_Listener(reply=b"HTTP/1.1 400 Bad Request\r\n\r\n" * 4), "not the Dask protocol"),
             (_Listener(reply=struct.pack("Q", 24) + b"\x93" * 24), "not the Dask handshake"),
             (_Listener("full"), "no connection within 2 s")]
    try:
        for listener, message in cases:
            started = time.monotonic()
            code = main(["campaign", MISSION, QUERY, "--runs", "2", "--scheduler",
                         listener.address])
            took = time.monotonic() - started
            err = capsys.readouterr().err
            assert code == 2 and err.count("\n") == 1 and message in err, err
            assert err.startswith(f"gozone: error: ") and listener.address in err
            assert took < 2.0 + 1.5, (message, took)    # the timeout, and a busy machine
        port = int(cases[0][0].address.rsplit(":", 1)[1])
    finally:
        for listener, _ in cases:
            listener.close()
    # nothing there any more: refused at once
    assert main(["campaign", MISSION, QUERY, "--runs", "2", "--scheduler",
                 f"127.0.0.1:{port}"]) == 2
    assert "Connection refused" in capsys.readouterr().err
    # discover checks it before it loads the bathymetry as well
    import bathymetry
    monkeypatch.setattr(bathymetry.Bathymetry, "load",
                        classmethod(lambda *a, **k: pytest.fail("loaded first")))
    garbage = _Listener(reply=b"\xff" * 64)
    try:
        assert main(["discover", str(ROOT / "examples" / "ty_colo_bathy.xyz"), "--scheduler",
                     garbage.address]) == 2
    finally:
        garbage.close()
    err = capsys.readouterr().err
    assert "is not a dask scheduler" in err and err.count("\n") == 1


def test_a_silent_listener_is_said_within_the_stated_connect_timeout(tmp_path):
    from campaign.executor import CONNECT_TIMEOUT

    listener = _Listener("silent")
    try:
        started = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "cli", "campaign", MISSION, QUERY, "--runs",
                            "2", "--scheduler", listener.address], capture_output=True,
                           text=True, cwd=str(tmp_path), timeout=120,
                           env=dict(os.environ, PYTHONPATH=str(ROOT)))
        took = time.monotonic() - started
    finally:
        listener.close()
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == (f"gozone: error: {listener.address} is not a dask scheduler: it "
                        f"accepted the connection but sent no Dask handshake within "
                        f"{CONNECT_TIMEOUT:g} s\n")
    # the timeout plus the interpreter's start-up (up to 10 s on a machine loaded 3x over)
    assert CONNECT_TIMEOUT <= took < CONNECT_TIMEOUT + 10.0, took


# --- a campaign stopped midway keeps its finished rows ---------------------------------------
def _campaign_stopped(args, stop, at_least, cwd):
    """Run ``gozone campaign ARGS`` in a subprocess with its stderr on a terminal (so that it
    draws its progress bar), call ``stop(process)`` once the bar shows ``at_least`` runs
    done, and return (exit code, stdout, stderr, runs done when stopped)."""
    import pty
    import re
    import select

    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "cli", "campaign", *args], cwd=str(cwd),
                            stdout=subprocess.PIPE, stderr=slave, start_new_session=True,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)))
    os.close(slave)
    err, seen, stopped_at = b"", 0, None
    deadline = time.monotonic() + 180
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 1.0)
            if ready:
                try:
                    chunk = os.read(master, 65536)
                except OSError:              # the terminal's other end closed: it exited
                    break
                if not chunk:
                    break
                err += chunk
                counts = re.findall(rb"\] (\d+)/\d+ runs", err)
                seen = int(counts[-1]) if counts else 0
            if stopped_at is None and seen >= at_least:
                stopped_at = seen
                stop(proc)
            if proc.poll() is not None and not ready:
                break
        out = proc.communicate(timeout=60)[0]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        os.close(master)
    assert stopped_at is not None, err.decode(errors="replace")[-2000:]
    return proc.returncode, out.decode(), err.decode(errors="replace"), stopped_at


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("sig, code, name, group, workers", [
    (signal.SIGINT, 130, "SIGINT", True, 2),    # Ctrl-C: the whole process group, workers too
    (signal.SIGTERM, 143, "SIGTERM", False, 1)])
def test_an_interrupted_campaign_writes_its_finished_rows_and_says_they_are_partial(
        tmp_path, sig, code, name, group, workers):
    runs = 80            # batches of 4 or 8 runs: some back within seconds, most not
    csv_path = tmp_path / "rows.csv"
    rc, out, err, at = _campaign_stopped(
        [MISSION, QUERY, "--runs", str(runs), "--seed", "3", "--noise", "0.05:0.3",
         "--workers", str(workers), "-o", str(csv_path)],
        lambda p: (os.killpg if group else os.kill)(p.pid, sig), 4, tmp_path)
    assert rc == code, err[-2000:]
    table = _rows(csv_path)
    k = len(table)
    assert at <= k < runs               # the rows seen done, and any that finished meanwhile
    assert f"PARTIAL, {'interrupted' if group else 'terminated'} ({name}): {k} of {runs} runs" \
        in out
    assert f"success: " in out and f"/{k} = " in out
    last = err.strip().splitlines()[-1]
    assert last == (f"gozone: error: campaign {'interrupted' if group else 'terminated'} "
                    f"({name}) after {k} of {runs} runs: the summary is partial; partial rows "
                    f"in {csv_path}")
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    # the rows kept are the runs' own: flown again here, the same outcome
    setup = _setup()
    spec = CampaignSpec(noise=(0.05, 0.3))
    for row in (table[0], table[-1]):
        again = fly(setup, spec.draw(3, int(row["run"])))
        assert (row["status"], float(row["sim_time"])) == (again["status"], again["sim_time"])


def test_a_scheduler_killed_mid_campaign_is_said_and_the_finished_rows_kept(tmp_path):
    if not DASK.exists():
        pytest.skip("no dask command line next to this Python")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start(["scheduler", "--host", "127.0.0.1", "--port", str(port),
                        "--no-dashboard"])
    worker = _start(["worker", address, "--nthreads", "1", "--no-dashboard",
                     "--host", "127.0.0.1"])
    csv_path = tmp_path / "rows.csv"
    try:
        _wait_workers(address, 1)
        rc, out, err, at = _campaign_stopped(
            [MISSION, QUERY, "--runs", "80", "--scheduler", address, "-o", str(csv_path)],
            lambda p: os.killpg(scheduler.pid, signal.SIGKILL), 2, tmp_path)
    finally:
        _stop([worker, scheduler])
    assert rc == 2, err[-2000:]
    k = len(_rows(csv_path))
    assert at <= k < 80
    last = err.strip().splitlines()[-1]
    assert last == (f"gozone: error: campaign stopped: the dask scheduler at {address} is gone "
                    f"after {k} of 80 runs: the summary is partial; partial rows in "
                    f"{csv_path}")
    assert "worker" not in last and f"PARTIAL, stopped: the dask scheduler" in out


def test_a_departed_worker_is_not_probed(cluster):
    from distributed import Client

    from campaign.executor import _check_workers

    address, _ = cluster
    with Client(address, timeout="10s", set_as_default=False) as client:
        here = list(client.scheduler_info(n_workers=-1)["workers"])
        gone = "tcp://127.0.0.1:9"          # listed when the probe began, gone since
        started = time.monotonic()
        assert _check_workers(client, 20.0, names=here + [gone]) == len(here)
        assert time.monotonic() - started < 10.0     # not the probe's 20 s timeout
