"""Benchmark: campaign throughput on Dask, beside a plain sequential loop over ``simulate``.

Measured side by side in one run, on the Ty Colo experiment ("loop small_l 2 times then loop
big_l 2 times" on examples/ty_colo.yaml) under drawn conditions (echosounder noise 0.02-0.1 m,
dropouts 0-10 %, a current up to 2 cm/s, a start up to 5 m off):

- **plain loop**: ``simulate(net, start, bathymetry, SimOptions(...))`` called N times in this
  process, the best straightforward way to fly N runs on one core;
- **Go-Zone campaign, local**: :func:`gozone_runtime.campaign.run_campaign` on a local Dask
  cluster of 1, 2 and all cores' worker processes (the cluster's start-up timed apart);
- **Go-Zone campaign, scheduler**: the same through a real ``dask scheduler`` and two
  ``dask worker`` processes started for the benchmark.

For each: runs per second (median of the repeats, with their min-max), the speed-up over the
plain loop, and the overhead per run (core-seconds spent beyond the plain loop's time per run:
batching, pickling, scheduling). Then one timed ``gozone campaign --runs 1000 --workers 2``,
start-up included. Targets: a speed-up of at least 0.8 x the workers, and 1,000 runs in
under 60 s on 2 cores.

Usage: ``.venv/bin/python bench/campaign.py [--quick] [--runs N] [--repeats R] [--no-write]``
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import time
from functools import partial

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from campaign.flights import CampaignSpec, Setup, fly, run_campaign  # noqa: E402
from campaign.executor import open_executor  # noqa: E402
from gozone_runtime.simulate import SimOptions, simulate  # noqa: E402
from petri.mission_net import build_mission_net  # noqa: E402
from reasoning import Reasoner, load_mission  # noqa: E402
from bathymetry import Bathymetry  # noqa: E402

MISSION = os.path.join(ROOT, "examples", "ty_colo.yaml")
QUERY = "loop small_l 2 times then loop big_l 2 times"
SPEC = CampaignSpec(noise=(0.02, 0.1), dropout=(0.0, 0.1), current_speed=(0.0, 0.02),
                    offset=(0.0, 5.0))


def setup() -> Setup:
    m = load_mission(MISSION)
    with Reasoner(m) as r:
        plan = r.query(QUERY)
    z = m.zones[plan.start]
    return Setup(build_mission_net(plan, m), (z.east, z.north), Bathymetry.load(m.bathymetry))


def plain_loop(s: Setup, runs: int, seed: int) -> float:
    """Wall seconds of ``runs`` simulate() calls, conditions drawn as the campaign does (the
    CPU seconds go to :data:`CPU`)."""
    conditions = [SPEC.draw(seed, i) for i in range(runs)]
    cpu = time.process_time()
    t = time.perf_counter()
    for c in conditions:
        simulate(s.net, s.start, s.bathymetry,
                 SimOptions(model=c["model"], seed=c["seed"], noise=c["noise"],
                            dropout=c["dropout"], spikes=c["spikes"],
                            current=(c["current_east"], c["current_north"]),
                            offset=(c["offset_east"], c["offset_north"]), record_every=100000))
    wall = time.perf_counter() - t
    CPU.append((time.process_time() - cpu) / runs)
    return wall


#: CPU seconds per run of each plain loop: what a run costs whatever else the machine does.
CPU: list = []


def on_executor(s: Setup, runs: int, seed: int, repeats: int, **where):
    """(start-up s, [wall s of each repeat], workers) of campaigns on one executor."""
    t = time.perf_counter()
    with open_executor(**where) as ex:
        startup = time.perf_counter() - t
        ex.map(partial(fly, s), [SPEC.draw(seed, i) for i in range(ex.workers)])  # warm
        walls = []
        for k in range(repeats):
            t = time.perf_counter()
            run_campaign(s, SPEC, runs, seed + k, ex)
            walls.append(time.perf_counter() - t)
        return startup, walls, ex.workers


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def external_cluster(n: int):
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], **quiet)]
    procs += [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-dashboard",
                                "--host", "127.0.0.1"], **quiet) for _ in range(n)]
    from distributed import Client
    deadline = time.monotonic() + 60
    while True:
        try:
            with Client(address, timeout="5s", set_as_default=False) as c:
                c.wait_for_workers(n, timeout=60)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)
    return address, procs


def _fmt(v, digits=1):
    return f"{v:,.{digits}f}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a small size, for checking")
    ap.add_argument("--runs", type=int, help="runs per measurement (default 200; quick 16)")
    ap.add_argument("--repeats", type=int, help="repeats per measurement (default 3; quick 1)")
    ap.add_argument("--target-runs", type=int,
                    help="runs of the timed gozone campaign (default 1000; quick 40)")
    ap.add_argument("--no-write", action="store_true", help="leave docs/benchmarks.md alone")
    a = ap.parse_args(argv)
    runs = a.runs or (16 if a.quick else 200)
    repeats = a.repeats or (1 if a.quick else 3)
    target = a.target_runs or (40 if a.quick else 1000)
    cores = os.cpu_count() or 1
    load = os.getloadavg()[0]
    s = setup()
    rows = []
    plain_loop(s, 2, 99)  # warm
    seq = [plain_loop(s, runs, k) for k in range(repeats)]
    per_run = statistics.median(seq) / runs
    rows.append(("plain loop over simulate()", 1, None, seq))
    sizes = sorted({1, 2, cores})
    for k in sizes:
        startup, walls, workers = on_executor(s, runs, 0, repeats, workers=k)
        rows.append((f"campaign, local cluster of {k}", workers, startup, walls))
    address, procs = external_cluster(2)
    try:
        startup, walls, workers = on_executor(s, runs, 0, repeats, scheduler=address)
        rows.append(("campaign, dask scheduler + 2 dask workers", workers, startup, walls))
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=20)
    # the target, end to end through the command line
    cmd = [os.path.join(os.path.dirname(sys.executable), "gozone"), "campaign", MISSION, QUERY,
           "--runs", str(target), "--workers", "2", "--noise", "0.02:0.1", "--dropout",
           "0:0.1", "--current-speed", "0:0.02", "--offset", "0:5", "--json"]
    t = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    target_wall = time.perf_counter() - t
    ok = done.returncode == 0

    lines = ["| executor | workers | start-up s | runs/s (min-max) | speed-up | target "
             "(0.8 x workers) | overhead per run ms |", "|---|---|---|---|---|---|---|"]
    base = statistics.median([runs / w for w in seq])
    for name, workers, startup, walls in rows:
        rates = [runs / w for w in walls]
        rate = statistics.median(rates)
        speedup = rate / base
        overhead = (statistics.median(walls) * workers / runs - per_run) * 1000.0
        lines.append(
            f"| {name} | {workers} | {'-' if startup is None else _fmt(startup, 2)} | "
            f"{_fmt(rate)} ({_fmt(min(rates))}-{_fmt(max(rates))}) | {speedup:.2f} | "
            f"{'-' if startup is None else ('met' if speedup >= 0.8 * workers else 'missed')}"
            f" | {'-' if startup is None else _fmt(overhead, 1)} |")
    lines.append("")
    verdict = (f"{'under' if target_wall < 60 else 'OVER'} the 60 s target" if target >= 1000
               else "the target is for 1,000 runs")
    lines.append(f"`gozone campaign --runs {target} --workers 2` on the experiment, start-up "
                 f"included: {target_wall:.1f} s ({verdict}"
                 f"{'' if ok else '; the command FAILED'}).")
    lines.append("")
    cpu = statistics.median(CPU[1:] or CPU)
    lines.append(f"A run costs {cpu * 1000:.0f} ms of CPU in the plain loop: 1,000 runs on 2 "
                 f"idle cores need about {1000 * cpu / 2:.0f} s of runs, plus the start-up.")
    lines.append("")
    lines.append(f"Measured {time.strftime('%Y-%m-%d')} on {cores} cores, {runs} runs per "
                 f"measurement, {repeats} repeat(s); plain loop {per_run * 1000:.1f} ms per run. "
                 f"Overhead per run: core-seconds per run beyond the plain loop's. Load "
                 f"average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end "
                 f"(other work on the machine slows every row and blurs the speed-ups).")
    out = "\n".join(lines)
    print(out)
    if not a.no_write and not a.quick:
        from report import write_section
        write_section("campaign", "## Campaigns: runs per second on Dask (bench/campaign.py)\n\n"
                      + out)


if __name__ == "__main__":
    main()
