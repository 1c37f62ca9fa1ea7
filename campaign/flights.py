"""Monte Carlo campaigns: one mission flown many times under conditions drawn from ranges.

A campaign answers "how often does this mission finish, and how long does it take, under this
much echosounder noise, these dropouts, this current, this start error, these faults?" with
numbers that carry their uncertainty:

- :class:`CampaignSpec` holds the ranges (``A:B`` on the command line, see
  :func:`parse_range`) and :meth:`CampaignSpec.draw` draws the conditions of run ``i`` from
  its own random stream, ``SeedSequence(seed, spawn_key=(i,))`` (the ``i``-th child of
  ``SeedSequence(seed).spawn``): run ``i`` is the same whatever the number of workers, the
  scheduler, or the other runs;
- :func:`fly` flies one run (:func:`gozone_runtime.simulate.simulate`) and returns its row:
  the conditions and the outcome (status, cause, duration, arrivals);
- :func:`summarize` turns the rows into the campaign's answer: the success probability with
  its 95% Wilson interval (:func:`wilson_interval`), the counts per status and cause, the
  duration quantiles and the arrival spread per zone;
- :func:`run_campaign` puts them together on an :mod:`campaign.executor`.

The mission net and the bathymetry go to each worker once (in the partial that
:meth:`campaign.executor.Executor.map` ships), the conditions with each batch.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, fields
from functools import partial
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np

__all__ = ["CampaignSpec", "FaultRange", "Setup", "parse_range", "parse_fault_range",
           "wilson_interval", "fly", "summarize", "run_campaign", "write_rows", "ROW_FIELDS"]

_FAULT_KINDS = ("echosounder", "compass", "freeze", "clock", "echosounder-bias", "compass-bias")
_VALUED = ("clock", "echosounder-bias", "compass-bias")  # KIND@T:S, a value after the time


def parse_range(text: str, name: str = "value", lo: float = 0.0,
                hi: Optional[float] = None) -> Tuple[float, float]:
    """``"A:B"`` (or one number ``"A"``) as ``(A, B)``, checked against ``[lo, hi]``.

    >>> parse_range("0.01:0.1", "noise")
    (0.01, 0.1)
    >>> parse_range("0.3", "dropout", hi=1.0)
    (0.3, 0.3)
    >>> parse_range("0.5:0.2", "noise")
    Traceback (most recent call last):
    ...
    ValueError: noise: range 0.5:0.2 runs backwards (A:B with A <= B)
    """
    parts = text.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{name}: expected a number or a range A:B, got {text!r}") from None
    if len(values) not in (1, 2) or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name}: expected a number or a range A:B, got {text!r}")
    a, b = values[0], values[-1]
    if a > b:
        raise ValueError(f"{name}: range {text} runs backwards (A:B with A <= B)")
    if a < lo or (hi is not None and b > hi):
        bound = f"[{lo:g}, {hi:g}]" if hi is not None else f">= {lo:g}"
        raise ValueError(f"{name}: {text} is outside {bound}")
    return (a, b)


@dataclass(frozen=True)
class FaultRange:
    """A fault whose times are drawn: ``kind@T[+D]`` or ``clock@T:S`` with ranges for T, D
    and S. On the command line a range is ``A:B``; ``clock@A:B:S`` and ``clock@A:B:S1:S2``
    draw the clock jump's time (and size).

    >>> f = parse_fault_range("echosounder@100:300+20")
    >>> f.kind, f.t, f.d
    ('echosounder', (100.0, 300.0), (20.0, 20.0))
    >>> f.text(0.5, 0.0)
    'echosounder@200+20'
    >>> parse_fault_range("clock@50:60:-5").text(0.0, 0.0)
    'clock@50:-5'
    >>> parse_fault_range("echosounder-bias@10:20:0.6:1.5").text(0.5, 0.5)
    'echosounder-bias@15:1.05'
    >>> str(parse_fault_range("clock@10:20:stop"))
    'clock@10:20:stop'
    """

    kind: str
    t: Tuple[float, float]
    d: Optional[Tuple[float, float]] = None   # duration, for ever when None
    s: Optional[Tuple[float, float]] = None   # clock jump (s) or bias (m, deg); None: stop

    def text(self, ut: float, ux: float) -> str:
        """The fault as ``vehicles.faults.parse_fault`` reads it, for the uniform draws
        ``ut`` (time) and ``ux`` (duration or jump) in [0, 1)."""
        t = _between(self.t, ut)
        if self.kind in _VALUED:
            if self.s is None:
                return f"clock@{t:.6g}:stop"
            return f"{self.kind}@{t:.6g}:{_between(self.s, ux):.6g}"
        if self.d is None:
            return f"{self.kind}@{t:.6g}"
        return f"{self.kind}@{t:.6g}+{_between(self.d, ux):.6g}"

    def __str__(self) -> str:
        def r(pair):
            return f"{pair[0]:g}" if pair[0] == pair[1] else f"{pair[0]:g}:{pair[1]:g}"
        if self.kind in _VALUED:
            return f"{self.kind}@{r(self.t)}:{'stop' if self.s is None else r(self.s)}"
        return f"{self.kind}@{r(self.t)}" + ("" if self.d is None else f"+{r(self.d)}")


def _between(pair, u: float) -> float:
    a, b = pair
    return a if a == b else a + (b - a) * u


def parse_fault_range(text: str) -> FaultRange:
    """``KIND@T[+D]`` (KIND echosounder, compass or freeze), ``clock@T:S``,
    ``clock@T:stop``, ``echosounder-bias@T:B`` or ``compass-bias@T:D``, with T, D, S and B
    numbers or ranges ``A:B``. Raises ValueError."""
    m = re.fullmatch(r"\s*([a-z]+(?:-bias)?)@([^+]+?)(?:\+(.+))?\s*", text)
    if not m or m.group(1) not in _FAULT_KINDS:
        raise ValueError(f"--fault {text!r}: expected KIND@T[+D] (KIND one of echosounder, "
                         f"compass, freeze), clock@T:S, clock@T:stop, echosounder-bias@T:B "
                         f"or compass-bias@T:D, with ranges A:B")
    kind, when, dur = m.groups()
    if kind in _VALUED:
        form = "clock@T:S" if kind == "clock" else f"{kind}@T:B"
        if dur is not None:
            raise ValueError(f"--fault {text!r}: {kind} has no duration ({form})")
        parts = when.split(":")
        if kind == "clock" and len(parts) in (2, 3) and parts[-1] == "stop":
            tpart = ":".join(parts[:-1])
            return FaultRange(kind, parse_range(tpart, f"--fault {text} time"), None, None)
        if len(parts) not in (2, 3, 4):
            raise ValueError(f"--fault {text!r}: expected {form} (numbers, or "
                             f"{kind}@A:B:S, {kind}@A:B:S1:S2)")
        tpart = parts[0] if len(parts) == 2 else ":".join(parts[:2])
        spart = parts[-1] if len(parts) in (2, 3) else ":".join(parts[2:])
        t = parse_range(tpart, f"--fault {text} time")
        s = parse_range(spart, f"--fault {text} {'jump' if kind == 'clock' else 'bias'}",
                        lo=-math.inf)
        return FaultRange(kind, t, None, s)
    t = parse_range(when, f"--fault {text} time")
    d = None if dur is None else parse_range(dur, f"--fault {text} duration")
    return FaultRange(kind, t, d)


@dataclass(frozen=True)
class CampaignSpec:
    """The ranges a campaign draws its conditions from (each a pair ``(A, B)``, A == B for
    a fixed value); ``models`` is drawn uniformly among its names.

    Attributes
    ----------
    noise : echosounder noise, m
    dropout, spikes : probabilities of a missing and of a spike reading
    current_speed : m/s; current_dir : direction the current flows to, nautical degrees
    offset : distance of the start from the start zone, m
    offset_bearing : the start's bearing from the start zone, nautical degrees (default
        uniform)
    models : vehicle models (kinematic, folaga)
    faults : :class:`FaultRange` each run gets, times drawn
    """

    noise: Tuple[float, float] = (0.02, 0.02)
    dropout: Tuple[float, float] = (0.0, 0.0)
    spikes: Tuple[float, float] = (0.0, 0.0)
    current_speed: Tuple[float, float] = (0.0, 0.0)
    current_dir: Tuple[float, float] = (0.0, 360.0)
    offset: Tuple[float, float] = (0.0, 0.0)
    offset_bearing: Tuple[float, float] = (0.0, 360.0)
    models: Tuple[str, ...] = ("kinematic",)
    faults: Tuple[FaultRange, ...] = ()

    def draw(self, seed: int, index: int) -> dict:
        """The conditions of run ``index``: a dict of plain numbers and strings (a row's
        first columns). The stream draws the same numbers in the same order for every
        spec, so a fixed value never shifts the others.

        >>> spec = CampaignSpec(noise=(0.0, 0.1))
        >>> spec.draw(7, 3) == spec.draw(7, 3), spec.draw(7, 3) == spec.draw(7, 4)
        (True, False)
        """
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
        u = [float(v) for v in rng.random(8)]
        fault_u = [float(v) for v in rng.random(2 * len(self.faults))]
        sim_seed = int(rng.integers(0, 2 ** 63 - 1))
        speed = _between(self.current_speed, u[3])
        direction = _between(self.current_dir, u[4]) % 360.0
        radius = _between(self.offset, u[5])
        bearing = _between(self.offset_bearing, u[6]) % 360.0  # (0, 360): 360 u, as before
        model = self.models[min(len(self.models) - 1, int(u[7] * len(self.models)))]
        a, b = math.radians(direction), math.radians(bearing)
        return {
            "run": index, "seed": sim_seed, "model": model,
            "noise": _between(self.noise, u[0]), "dropout": _between(self.dropout, u[1]),
            "spikes": _between(self.spikes, u[2]),
            "current_speed": speed, "current_dir": direction,
            "current_east": speed * math.sin(a), "current_north": speed * math.cos(a),
            "offset_east": radius * math.sin(b), "offset_north": radius * math.cos(b),
            "faults": " ".join(f.text(fault_u[2 * k], fault_u[2 * k + 1])
                               for k, f in enumerate(self.faults)),
        }

    def to_dict(self) -> dict:
        d = {f.name: list(getattr(self, f.name)) for f in fields(self)}
        d["faults"] = [str(f) for f in self.faults]
        return d


@dataclass
class Setup:
    """What every run shares (shipped once to each worker): the net, where it starts, the
    bathymetry, the Folaga's parameters, the step."""

    net: object                        # petri.mission_net.MissionNet
    start: Tuple[float, float]
    bathymetry: object                 # bathymetry.Bathymetry
    params: object = None              # vehicles.folaga_model.FolagaParams or None
    dt: float = 0.1
    t_max: Optional[float] = None


def _faults_of(text: str) -> tuple:
    if not text:
        return ()
    from vehicles.faults import parse_fault
    return tuple(parse_fault(t) for t in text.split())


def sim_options(setup: Setup, conditions: dict, record_every: int = 1000):
    """The :class:`~gozone_runtime.simulate.SimOptions` of one run."""
    from gozone_runtime.simulate import SimOptions

    extra = {}
    names = {f.name for f in fields(SimOptions)}
    if conditions.get("faults"):
        extra["faults"] = _faults_of(conditions["faults"])
    if setup.params is not None and "params" in names:
        extra["params"] = setup.params
    return SimOptions(model=conditions["model"], seed=conditions["seed"],
                      noise=conditions["noise"], dropout=conditions["dropout"],
                      spikes=conditions["spikes"],
                      current=(conditions["current_east"], conditions["current_north"]),
                      offset=(conditions["offset_east"], conditions["offset_north"]),
                      dt=setup.dt, record_every=record_every, **extra)


def _cause(report, net) -> str:
    """Why a run ended, in a few words that count well across runs."""
    cause = getattr(report, "cause", None)
    if isinstance(cause, dict):
        cause = cause.get("kind") or cause.get("reason") or cause.get("message")
    if cause:
        return str(cause)
    if report.status == "done":
        return ""
    if report.status == "timeout":
        return "mission time limit reached"
    for e in reversed(report.events or []):
        if e.get("kind"):
            return str(e["kind"])
    if report.fired:
        last = report.fired[-1]
        tr = net.transitions.get(last["transition"])
        if tr is not None and tr.role == "timeout":
            return f"timeout of step {last['step']}"
    return report.status


def fly(setup: Setup, conditions: dict, *, keep_trajectory: bool = False):
    """Fly one run; its row: ``conditions`` and the outcome (status, cause, sim_time,
    firings, laps, and per zone the last arrival and the last lap-over-lap spread).

    With ``keep_trajectory`` returns ``(row, report)`` (for drawing a failed run's track).
    A run that raises (a bug) is the row of status ``error``, its cause the exception.
    """
    from gozone_runtime.simulate import simulate

    options = sim_options(setup, conditions, record_every=5 if keep_trajectory else 100000)
    try:
        report = simulate(setup.net, setup.start, setup.bathymetry, options, t_max=setup.t_max)
    except Exception as exc:
        if keep_trajectory:
            raise
        # a bug met by one run must not cost the campaign its other runs: the row says it,
        # and the command's exit code too
        row = dict(conditions)
        row.update(status="error", cause=f"{type(exc).__name__}: {exc}", sim_time=0.0,
                   firings=0, laps=0, arrivals={})
        return row
    row = dict(conditions)
    row.update(status=report.status, cause=_cause(report, setup.net),
               sim_time=round(float(report.sim_time), 6), firings=len(report.fired),
               laps=int(sum(report.laps.values())))
    arrivals = {}
    for zone, arr in report.arrivals.items():
        last = arr[-1]
        spread = report.spread.get(zone) or []
        arrivals[zone] = (last["east"], last["north"], len(arr), spread[-1] if spread else None)
    row["arrivals"] = arrivals
    return (row, report) if keep_trajectory else row


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> Tuple[float,
                                                                                   float]:
    """The Wilson score interval of a binomial proportion (95% for the default ``z``).

    >>> [round(v, 4) for v in wilson_interval(8, 10)]
    [0.4902, 0.9433]
    >>> wilson_interval(0, 0), wilson_interval(0, 5)[0], wilson_interval(5, 5)[1]
    ((0.0, 1.0), 0.0, 1.0)
    """
    if n <= 0:
        return (0.0, 1.0)
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # at k = 0 and k = n the bounds are 0 and 1 exactly (not by rounding)
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


_QUANTILES = (("min", 0.0), ("p05", 0.05), ("p25", 0.25), ("median", 0.5), ("p75", 0.75),
              ("p95", 0.95), ("max", 1.0))


def _quantiles(values: Sequence[float]) -> Optional[dict]:
    if not len(values):
        return None
    a = np.asarray(values, dtype=float)
    return {name: float(np.quantile(a, q)) for name, q in _QUANTILES}


def summarize(rows: Sequence[dict]) -> dict:
    """The campaign's answer from its rows (see the module notes)."""
    n = len(rows)
    done = [r for r in rows if r["status"] == "done"]
    k = len(done)
    statuses: dict = {}
    causes: dict = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        if r["status"] != "done":
            c = causes.setdefault(r["status"], {})
            c[r["cause"]] = c.get(r["cause"], 0) + 1
    lo, hi = wilson_interval(k, n)
    spread = {}
    zones: dict = {}
    for r in rows:
        for zone, (e, nn, count, lap) in r["arrivals"].items():
            zones.setdefault(zone, []).append((e, nn, lap))
    for zone, arr in zones.items():
        pts = np.array([(e, nn) for e, nn, _ in arr if e is not None and nn is not None],
                       dtype=float).reshape(-1, 2)
        laps = [lap for _, _, lap in arr if lap is not None]
        if len(pts):
            centre = pts.mean(axis=0)
            d = np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1])
            spread[zone] = {"runs": int(len(pts)), "mean": [float(centre[0]), float(centre[1])],
                            "rms": float(math.sqrt(float(np.mean(d * d)))),
                            "p95": float(np.quantile(d, 0.95)),
                            "lap_spread_median": (float(np.median(laps)) if laps else None)}
    return {"runs": n,
            "success": {"count": k, "probability": (k / n) if n else None,
                        "interval": [lo, hi], "confidence": 0.95, "method": "wilson"},
            "statuses": statuses, "causes": causes,
            "duration": {"done": _quantiles([r["sim_time"] for r in done]),
                         "all": _quantiles([r["sim_time"] for r in rows])},
            "spread": spread}


def run_campaign(setup: Setup, spec: CampaignSpec, runs: int, seed: int, executor,
                 progress: Optional[Callable[[int, int], None]] = None,
                 rows: Optional[list] = None) -> List[dict]:
    """Draw ``runs`` conditions and fly them on ``executor`` (anything with
    ``map(fn, items, progress=..., results=...)``: :class:`campaign.executor.Executor`); the
    rows, in run order. ``rows``, when given, is filled in place as runs finish (None for a
    run not flown yet): a campaign stopped midway keeps the rows it had."""
    conditions = [spec.draw(seed, i) for i in range(runs)]
    return executor.map(partial(fly, setup), conditions, progress=progress, results=rows)


class SequentialExecutor:
    """:meth:`map` in this process, one item after the other (a reference for tests and the
    benchmark: no Dask)."""

    workers = 1

    def map(self, fn, items, *, progress=None, batch_size=None, results=None):
        items = list(items)
        out = [] if results is None else results
        out[:] = [None] * len(items)
        for i, x in enumerate(items):
            out[i] = fn(x)
            if progress is not None:
                progress(i + 1, len(items))
        return out


#: The columns of a campaign's rows file, before the per-zone ones.
ROW_FIELDS = ("run", "seed", "model", "noise", "dropout", "spikes", "current_speed",
              "current_dir", "current_east", "current_north", "offset_east", "offset_north",
              "faults", "status", "cause", "sim_time", "firings", "laps")


def flat_rows(rows: Sequence[dict]) -> Tuple[List[str], List[list]]:
    """Columns and values of the rows file: :data:`ROW_FIELDS`, then per zone (in first
    arrival order) ``ZONE_east``, ``ZONE_north``, ``ZONE_arrivals``, ``ZONE_spread``."""
    zones: list = []
    for r in rows:
        for z in r["arrivals"]:
            if z not in zones:
                zones.append(z)
    columns = list(ROW_FIELDS)
    for z in zones:
        columns += [f"{z}_east", f"{z}_north", f"{z}_arrivals", f"{z}_spread"]
    table = []
    for r in rows:
        line = [r[c] for c in ROW_FIELDS]
        for z in zones:
            a = r["arrivals"].get(z)
            line += list(a) if a is not None else [None, None, 0, None]
        table.append(line)
    return columns, table


def write_rows(path: str, rows: Sequence[dict]) -> str:
    """Write one row per run: Parquet when ``path`` ends in ``.parquet`` (needs pyarrow),
    else CSV. Returns the format written. Raises OSError, ImportError."""
    columns, table = flat_rows(rows)
    if str(path).lower().endswith(".parquet"):
        import pyarrow as pa
        import pyarrow.parquet as pq
        pq.write_table(pa.table({c: [line[i] for line in table]
                                 for i, c in enumerate(columns)}), path)
        return "parquet"
    import csv
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for line in table:
            w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v)
                        for v in line])
    return "csv"


def progress_bar(stream, width: int = 40) -> Callable[[int, int], None]:
    """A progress callback drawing ``[#####.....] done/total runs, rate`` on ``stream``
    (a terminal), finished with a new line at 100%."""
    started = [time.monotonic()]

    def show(done: int, total: int) -> None:
        if done == 0:                    # the runs start now (after the cluster's start-up)
            started[0] = time.monotonic()
        frac = done / total if total else 1.0
        filled = int(round(width * frac))
        elapsed = time.monotonic() - started[0]
        rate = f", {done / elapsed:.0f} runs/s" if elapsed > 0 and done else ""
        stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs{rate}")
        if done >= total:
            stream.write("\n")
        stream.flush()

    return show
