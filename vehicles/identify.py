"""Identify the Folaga model's parameters from trials: the report's protocol (section 3.2.2).

Eq. 3.6 has two independent axes of the same form (eq. 3.7)::

    a = p_prop u |u| - p_frot V |V|

surge (``V`` the speed, ``u`` the propeller command ``u0``: p1, p2) and yaw (``V`` the turn
rate, ``u`` the pump command ``u1``: p5, p6; p3 and p4 enter only through them, scaled by the
inertia). The report's protocol, per axis: hold a constant command until the speed is steady
(``V_cst``), cut it and let the vehicle coast to rest. While coasting only the drag acts, so
(eq. 3.8, 3.9)::

    V(t) = V_cst / (V_cst p_frot t + 1)        M(t) = M(0) + log(V_cst p_frot t + 1) / p_frot

with ``M`` the distance run along the track (surge) or the heading (yaw); and at the steady
state (eq. 3.11) ``p_prop u|u| = p_frot V_cst|V_cst|``. :func:`identify` follows it in three
stages:

1. every coast-down after a constant command gives ``p_frot`` by least squares on eq. 3.9;
2. every steady state at a constant command gives ``p_prop`` from eq. 3.11 with that
   ``p_frot``;
3. both are refined together by least squares on the whole record: eq. 3.7 (3.10) integrated
   (RK4) under the logged commands, compared with the measured ``M`` (output error: no
   differentiation of noisy data). Each parameter gets a 95% confidence interval from the
   Jacobian at the solution (Student's t on the residual variance), and the fit its residual.

Stages 1 and 2 only start stage 3 where the record holds such trials; without them (a mission
log) stage 3 starts from the default parameters and needs the commands to vary. An axis whose
command never changes cannot be identified (only the ratio p_prop / p_frot is seen): it is
reported as not identified.

The record (:class:`Record`) comes from a CSV log (:func:`read_csv_log`, the columns of
``gozone simulate --log``) or a ROS1 bag of the Folaga's topics (:func:`read_bag_log`).
Position is what the surge axis measures (``M`` is the displacement projected on the heading,
so the current is taken as nil), the compass what the yaw axis measures.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

import numpy as np

from vehicles.folaga_model import FOLAGA_PARAMS, FolagaParams, axis_step

__all__ = ["Record", "AxisFit", "Identification", "IdentificationError", "read_log",
           "read_csv_log", "read_bag_log", "identify", "fit_axis"]

_RAD = math.pi / 180.0


class IdentificationError(ValueError):
    """A log that cannot be read, or from which nothing can be identified (exit 2)."""


@dataclass
class Record:
    """What a trial recorded, each stream at its own times (seconds).

    Attributes
    ----------
    command_t, thrust, turn : arrays
        The commands, each held until the next (zero-order hold): ``u0`` in [0, 1],
        ``u1`` in [-1, 1].
    heading_t, heading : arrays
        Compass readings, degrees.
    position_t, east, north : arrays
        Positions, metres.
    segments : list of (start, end)
        Spans of usable data (an operator's manual control splits a record).
    source : str
    names : dict
        What the log calls each stream (``"position"``, ``"heading"``, ``"thrust"``,
        ``"turn"``): columns of a CSV log, topics of a bag; for the reasons given.
    """

    command_t: np.ndarray
    thrust: np.ndarray
    turn: np.ndarray
    heading_t: np.ndarray
    heading: np.ndarray
    position_t: np.ndarray
    east: np.ndarray
    north: np.ndarray
    segments: List[Tuple[float, float]] = field(default_factory=list)
    source: str = "<log>"
    names: dict = field(default_factory=lambda: dict(_CSV_NAMES))

    def __post_init__(self):
        if not self.segments:
            ts = [a for a in (self.command_t, self.heading_t, self.position_t) if len(a)]
            if ts:
                self.segments = [(float(min(a[0] for a in ts)), float(max(a[-1] for a in ts)))]


#: The streams as a CSV log names them (a bag names its topics, :data:`BAG_TOPICS`).
_CSV_NAMES = {"position": "east and north columns", "heading": "heading column",
              "thrust": "thrust column", "turn": "turn column"}

_ALIASES = {"t": ("t", "time"), "thrust": ("thrust", "u0", "aww_forward"),
            "turn": ("turn", "u1", "aww_turn"), "heading": ("heading", "sensor_heading"),
            "east": ("east", "x"), "north": ("north", "y")}


def read_csv_log(path) -> Record:
    """A CSV log with a header: ``t``, ``thrust``, ``turn`` (the commands in force from the
    row's time on), ``heading`` (compass, degrees), ``east``, ``north`` (metres); other
    columns are ignored, an empty cell is a missing reading. Raises IdentificationError."""
    try:
        f = open(path, newline="", encoding="utf-8")
    except OSError as exc:
        raise IdentificationError(f"{path}: cannot read: {exc.strerror or exc}") from None
    with f:
        reader = csv.reader(f)
        try:
            header = [h.strip().lower() for h in next(reader)]
        except StopIteration:
            raise IdentificationError(f"{path}: empty log") from None
        except (csv.Error, UnicodeDecodeError) as exc:
            raise IdentificationError(f"{path}:1: not a CSV log: {exc}") from None
        col = {}
        for name, names in _ALIASES.items():
            for n in names:
                if n in header:
                    col[name] = header.index(n)
                    break
        missing = [n for n in ("t", "thrust", "turn") if n not in col]
        if missing:
            raise IdentificationError(
                f"{path}:1: the log has no {', '.join(missing)} column (it needs t, thrust, "
                f"turn, heading and/or east, north; gozone simulate --model folaga --log "
                f"writes them)")
        streams = {k: [] for k in ("cmd", "hdg", "pos")}
        last_t = -math.inf
        try:
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue

                def value(name):
                    i = col.get(name)
                    if i is None or i >= len(row) or not row[i].strip():
                        return None
                    v = float(row[i])
                    if not math.isfinite(v):
                        raise ValueError(f"{header[i]} is not finite")
                    return v
                try:
                    t = value("t")
                    u0, u1, h = value("thrust"), value("turn"), value("heading")
                    e, n = value("east"), value("north")
                except ValueError as exc:
                    raise IdentificationError(f"{path}:{lineno}: {exc}") from None
                if t is None:
                    raise IdentificationError(f"{path}:{lineno}: no time")
                if t < last_t:
                    raise IdentificationError(f"{path}:{lineno}: time runs backwards "
                                              f"({t:g} after {last_t:g})")
                last_t = t
                if u0 is not None and u1 is not None:
                    streams["cmd"].append((t, u0, u1))
                if h is not None:
                    streams["hdg"].append((t, h))
                if e is not None and n is not None:
                    streams["pos"].append((t, e, n))
        except csv.Error as exc:
            raise IdentificationError(f"{path}: not a CSV log: {exc}") from None
    return _record(streams, [], str(path))


def _record(streams, manual, source, names=None) -> Record:
    def arr(rows, k):
        return np.array(rows, dtype=float).reshape(-1, k)
    cmd, hdg, pos = arr(streams["cmd"], 3), arr(streams["hdg"], 2), arr(streams["pos"], 3)
    if not len(cmd):
        raise IdentificationError(f"{source}: no thrust and turn commands in the log (a "
                                  f"kinematic simulation has none: simulate --model folaga)")
    rec = Record(cmd[:, 0], np.clip(cmd[:, 1], 0.0, 1.0), np.clip(cmd[:, 2], -1.0, 1.0),
                 hdg[:, 0], hdg[:, 1], pos[:, 0], pos[:, 1], pos[:, 2], source=source,
                 names=dict(names or _CSV_NAMES))
    if manual:
        rec.segments = _split(rec.segments[0], manual)
    return rec


def _split(span, manual) -> list:
    """The parts of ``span`` outside the manual-control intervals."""
    out, start = [], span[0]
    for a, b in sorted(manual):
        if a > start:
            out.append((start, min(a, span[1])))
        start = max(start, b)
    if start < span[1]:
        out.append((start, span[1]))
    return [s for s in out if s[1] - s[0] > 1.0]


#: The Folaga's topics (DESIGN section 7).
BAG_TOPICS = {"thrust": "/aww_forward", "turn": "/aww_turn", "heading": "/sensor_heading",
              "gps": "/sensor_gps", "manual": "/manual_control"}


def read_bag_log(path, topics: Optional[dict] = None) -> Record:
    """A ROS1 bag of the Folaga's topics (:data:`BAG_TOPICS`): the commands ``/aww_forward``
    and ``/aww_turn``, the compass ``/sensor_heading``, the GPS ``/sensor_gps`` (latitude and
    longitude become metres east and north of the first fix) and ``/manual_control`` (data
    while an operator holds the vehicle are left out). Raises IdentificationError."""
    from pathlib import Path

    from rosbags.rosbag1 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    names = dict(BAG_TOPICS, **(topics or {}))
    u = {"thrust": [], "turn": []}
    hdg, fixes, manual_flags = [], [], []
    try:
        with Reader(Path(path)) as reader:
            wanted = [c for c in reader.connections if c.topic in names.values()]
            for conn, stamp, raw in reader.messages(connections=wanted):
                msg = store.deserialize_ros1(raw, conn.msgtype)
                t = stamp * 1e-9
                if conn.topic == names["thrust"]:
                    u["thrust"].append((t, float(msg.data)))
                elif conn.topic == names["turn"]:
                    u["turn"].append((t, float(msg.data)))
                elif conn.topic == names["heading"]:
                    hdg.append((t, float(msg.data)))
                elif conn.topic == names["gps"]:
                    if math.isfinite(msg.latitude) and math.isfinite(msg.longitude):
                        fixes.append((t, float(msg.latitude), float(msg.longitude)))
                elif conn.topic == names["manual"]:
                    manual_flags.append((t, bool(msg.data)))
    except FileNotFoundError:
        raise IdentificationError(f"{path}: no such bag") from None
    except Exception as exc:  # rosbags' own errors: not a bag, truncated, unknown type
        raise IdentificationError(f"{path}: cannot read the bag: {type(exc).__name__}: "
                                  f"{exc}") from None
    if not u["thrust"] and not u["turn"]:
        raise IdentificationError(f"{path}: no {names['thrust']} or {names['turn']} messages")
    # Both commands as one zero-order-hold stream: at each change, the latest of each.
    events = sorted([(t, "thrust", v) for t, v in u["thrust"]]
                    + [(t, "turn", v) for t, v in u["turn"]])
    now = {"thrust": 0.0, "turn": 0.0}
    cmd = []
    for t, k, v in events:
        now[k] = v
        cmd.append((t, now["thrust"], now["turn"]))
    pos = []
    if fixes:
        lat0, lon0 = fixes[0][1], fixes[0][2]
        r = 6371008.8
        for t, lat, lon in fixes:
            pos.append((t, r * math.radians(lon - lon0) * math.cos(math.radians(lat0)),
                        r * math.radians(lat - lat0)))
    manual, since = [], None
    for t, on in manual_flags:
        if on and since is None:
            since = t
        elif not on and since is not None:
            manual.append((since, t))
            since = None
    if since is not None:
        manual.append((since, math.inf))
    t0 = cmd[0][0]
    shift = (lambda rows: [(r[0] - t0,) + tuple(r[1:]) for r in rows])
    manual = [(a - t0, b - t0) for a, b in manual]
    return _record({"cmd": shift(cmd), "hdg": shift(hdg), "pos": shift(pos)}, manual,
                   str(path), {"position": f"{names['gps']} fixes",
                               "heading": f"{names['heading']} readings",
                               "thrust": names["thrust"], "turn": names["turn"]})


def read_log(path) -> Record:
    """:func:`read_bag_log` for a ``.bag``, else :func:`read_csv_log`."""
    if str(path).lower().endswith(".bag"):
        return read_bag_log(path)
    return read_csv_log(path)


# --- one axis -------------------------------------------------------------------------------
@dataclass
class AxisFit:
    """The fit of one axis of eq. 3.7.

    Attributes
    ----------
    names : (str, str)
        ``("p1", "p2")`` or ``("p5", "p6")``.
    values : (float, float)
        ``p_prop``, ``p_frot``; None when not identified.
    intervals : ((lo, hi), (lo, hi))
        95% confidence intervals.
    protocol : dict
        Stage 1 and 2 estimates (eq. 3.9 per coast-down, eq. 3.11 per steady state).
    residual : float
        RMS of the output error (metres for surge, degrees for yaw).
    samples : int
    reason : str
        Why the axis is not identified, if it is not.
    failed : bool
        Not identified although the log holds what the axis needs (a fit that cannot be
        made: the record does not determine the parameters, or does not fit eq. 3.7), as
        opposed to a log that lacks it (no measurements, a command that never changes).
    """

    names: Tuple[str, str]
    values: Optional[Tuple[float, float]]
    intervals: Optional[Tuple[Tuple[float, float], Tuple[float, float]]]
    protocol: dict
    residual: Optional[float]
    samples: int
    unit: str
    reason: str = ""
    failed: bool = False

    def to_dict(self) -> dict:
        d = {"identified": self.values is not None, "samples": self.samples,
             "residual_rms": self.residual, "residual_unit": self.unit,
             "protocol": self.protocol}
        if self.values is not None:
            for name, v, ci in zip(self.names, self.values, self.intervals):
                d[name] = {"value": v, "interval": list(ci), "confidence": 0.95}
        else:
            d["reason"] = self.reason
            d["failed"] = self.failed
        return d


def _phases(t_cmd, u, start, end, tol=1e-6):
    """Maximal spans of constant command inside [start, end]: (t0, t1, u)."""
    out = []
    i0 = None
    for i in range(len(t_cmd)):
        if t_cmd[i] > end:
            break
        if i0 is None or abs(u[i] - u[i0]) > tol:
            if i0 is not None:
                out.append((max(start, t_cmd[i0]), t_cmd[i], u[i0]))
            i0 = i
    if i0 is not None:
        out.append((max(start, t_cmd[i0]), end, u[i0]))
    return [p for p in out if p[1] > p[0]]


#: How far from the defaults a parameter is searched for (a factor either way): a drag or a
#: thrust a thousand times the Folaga's is not a fit of this vehicle but of the noise.
_SEARCH = 1e3

#: The largest relative standard deviation of a stage-1 ``p_frot`` kept as a start.
_COAST_SD = 0.5

#: The widest 95% half-interval, relative to the value, of a parameter called identified.
_FIT_SPREAD = 0.5


def _coast_fit(t, y, sign, p_frot_default: float = 1.0):
    """Stage 1: eq. 3.9 on one coast-down; (p_frot, v_cst), or (None, why) when the
    coast-down does not determine ``p_frot`` (too few samples, a fit at the edge of the
    search, or one whose standard deviation exceeds half its value)."""
    from scipy.optimize import least_squares

    if len(t) < 6:
        return None, "too few samples"
    tau = t - t[0]
    y = sign * (y - y[0])
    k = min(3, len(y) - 1)
    v_guess = (y[k] - y[0]) / max(tau[k], 1e-6)
    if not (math.isfinite(v_guess) and v_guess > 1e-3):
        return None, "no motion at the cut"
    lp_lo, lp_hi = math.log(p_frot_default / _SEARCH), math.log(p_frot_default * _SEARCH)
    lv_lo, lv_hi = math.log(1e-4), math.log(1e2)
    x0 = [0.0, min(max(math.log(v_guess), lv_lo + 1e-3), lv_hi - 1e-3),
          min(max(math.log(p_frot_default), lp_lo + 1e-3), lp_hi - 1e-3)]

    def res(x):
        m0, lv, lp = x
        v, p = math.exp(lv), math.exp(lp)
        return m0 + np.log1p(v * p * tau) / p - y
    try:
        sol = least_squares(res, x0, method="trf",
                            bounds=([-np.inf, lv_lo, lp_lo], [np.inf, lv_hi, lp_hi]))
    except (ValueError, np.linalg.LinAlgError, FloatingPointError):
        return None, "the fit failed"
    if not (sol.success and np.all(np.isfinite(sol.x)) and np.all(np.isfinite(sol.fun))):
        return None, "the fit did not converge"
    lp = float(sol.x[2])
    if min(lp - lp_lo, lp_hi - lp) < 1e-3:
        return None, "p_frot ran to the edge of the search"
    dof = len(tau) - 3
    if dof < 1:
        return None, "too few samples"
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * float(np.dot(sol.fun, sol.fun)) / dof
        sd = math.sqrt(float(cov[2, 2]))
    except (np.linalg.LinAlgError, ValueError):
        sd = math.inf
    if not (math.isfinite(sd) and sd <= _COAST_SD):      # sd of log p: relative sd of p
        return None, "p_frot not determined"
    return math.exp(lp), math.exp(float(sol.x[1]))


def _steady_speed(t, y):
    """Stage 2: the slope of ``y`` over the last third of a constant-command span."""
    k = len(t)
    if k < 6:
        return None
    a = t[2 * k // 3:]
    b = y[2 * k // 3:]
    if len(a) < 3 or a[-1] - a[0] <= 0:
        return None
    return float(np.polyfit(a, b, 1)[0])


def _grid(t_cmd, c_cmd, t_meas, start, end, h_max):
    """Integration grid over [start, end]: command changes and measurement times, gaps
    filled to ``h_max``; the step sizes, the input ``c = u|u|`` of each step, and the grid
    index of each measurement."""
    pts = np.concatenate([[start, end], t_cmd[(t_cmd > start) & (t_cmd < end)], t_meas])
    pts = np.unique(pts)
    fill = []
    for a, b in zip(pts[:-1], pts[1:]):
        n = int(math.ceil((b - a) / h_max - 1e-9))
        if n > 1:
            fill.append(a + (b - a) * np.arange(1, n) / n)
    grid = np.unique(np.concatenate([pts] + fill)) if fill else pts
    h = np.diff(grid)
    idx = np.searchsorted(t_cmd, grid[:-1], side="right") - 1
    c = np.where(idx >= 0, c_cmd[np.clip(idx, 0, None)], 0.0)
    where = np.searchsorted(grid, t_meas)
    return h.tolist(), c.tolist(), where, grid


#: One RK4 step of an axis: the simulator's own (so that what is identified from it is it).
_rk4 = axis_step


def _integrate(pp, pf, m0, v0, h, c, where):
    """RK4 of ``M' = V, V' = pp c - pf V|V|`` on the grid; M at the grid indices ``where``."""
    m, v = m0, v0
    out = [m]
    for hk, ck in zip(h, c):
        d, v = _rk4(pp * ck, pf, v, hk)
        m += d
        out.append(m)
    return np.asarray(out)[where]


def _integrate_plane(pp, pf, e0, n0, v0, h, c, dirs, where):
    """As :func:`_integrate`, the distance run laid along the headings ``dirs`` (sin, cos of
    each step's heading): east and north at the grid indices ``where``."""
    e, n, v = e0, n0, v0
    oe, on = [e], [n]
    for hk, ck, sk, ck2 in zip(h, c, dirs[0], dirs[1]):
        d, v = _rk4(pp * ck, pf, v, hk)
        e += d * sk
        n += d * ck2
        oe.append(e)
        on.append(n)
    return np.asarray(oe)[where], np.asarray(on)[where]


def fit_axis(t_cmd, u, t_meas, y, segments, names, default: Tuple[float, float], *,
             wrap: Optional[float] = None, unit: str = "", h_max: float = 0.1,
             scale: float = 1.0, window: float = 60.0, track=None,
             measured: str = "measurements", command: str = "command") -> AxisFit:
    """Fit ``p_prop, p_frot`` of eq. 3.7 for one axis (see the module notes).

    Parameters
    ----------
    t_cmd, u : arrays
        Command times and values (zero-order hold).
    t_meas, y : arrays
        Measurement times and the measured ``M`` (metres along the track, or radians of
        heading, unwrapped).
    segments : list of (start, end)
    names : (str, str)
    default : (float, float)
        Where stage 3 starts when stages 1 and 2 found no trial.
    wrap : float, optional
        Residuals taken modulo ``wrap`` (``2 pi`` for a heading).
    unit : str
        Of the residual as reported; ``scale`` converts ``y``'s unit to it.
    window : float
        Longest span integrated from one initial state, s.
    track : (t_fix, east, north, t_heading, heading_deg), optional
        For the surge: compare the modelled track with the fixes in the plane (``y`` then
        serves stages 1 and 2 only, and ``t_meas`` must be ``t_fix``).
    measured, command : str
        What the log calls the measurements and the command, for the reasons given.
    """
    from scipy.optimize import least_squares
    from scipy.stats import t as student

    t_cmd = np.asarray(t_cmd, float)
    u = np.asarray(u, float)
    c_cmd = u * np.abs(u)
    segs = []
    for a, b in segments:
        sel = (t_meas >= a) & (t_meas <= b)
        if sel.sum() >= 5:
            segs.append((a, b, t_meas[sel], y[sel]))
    samples = int(sum(len(s[2]) for s in segs))
    protocol: dict = {"coast_downs": [], "steady_states": []}
    if not segs:
        return AxisFit(names, None, None, protocol, None, samples, unit,
                       f"no {measured} while commanded")
    # stages 1 and 2: the protocol's trials
    pfrots, steady = [], []
    for a, b, ts, ys in segs:
        phases = _phases(t_cmd, u, a, b)
        for prev, ph in zip(phases, phases[1:]):
            t0, t1, uu = ph
            sel = (ts >= t0) & (ts <= t1)
            if abs(uu) < 1e-9 and abs(prev[2]) > 1e-9 and sel.sum() >= 6:
                pf, v_or_why = _coast_fit(ts[sel], ys[sel], 1.0 if prev[2] > 0 else -1.0,
                                          default[1])
                if pf is not None:
                    pfrots.append(pf)
                    protocol["coast_downs"].append({"t": float(t0), "p_frot": pf,
                                                    "v_cst": v_or_why})
                else:
                    protocol.setdefault("coast_downs_left_out", []).append(
                        {"t": float(t0), "why": v_or_why})
        for ph in phases:
            t0, t1, uu = ph
            sel = (ts >= t0) & (ts <= t1)
            if abs(uu) > 1e-9 and sel.sum() >= 6:
                v = _steady_speed(ts[sel], ys[sel])
                if v is not None:
                    steady.append((uu, v, t1 - t0))
    pf0 = float(np.median(pfrots)) if pfrots else default[1]
    # eq. 3.11 on the spans long enough to have settled (a few time constants at least)
    settled = [(uu, v) for uu, v, span in steady
               if span * math.sqrt(max(pf0 * default[0], 1e-12)) * abs(uu) > 3.0]
    if settled:
        uu = np.array([s[0] * abs(s[0]) for s in settled])
        vv = np.array([s[1] * abs(s[1]) for s in settled])
        pp0 = float(pf0 * np.dot(uu, vv) / np.dot(uu, uu))
        protocol["steady_states"] = [{"u": float(a), "v_cst": float(b)} for a, b in settled]
    else:
        pp0 = default[0] if not pfrots else pf0 * (default[0] / default[1])
    # stage 3 starts inside its search, whatever stages 1 and 2 made of the noise
    if not (math.isfinite(pp0) and default[0] / _SEARCH < pp0 < default[0] * _SEARCH):
        pp0 = default[0]
    if not (math.isfinite(pf0) and default[1] / _SEARCH < pf0 < default[1] * _SEARCH):
        pf0 = default[1]
    protocol["p_frot"] = pf0 if pfrots else None
    protocol["p_prop"] = pp0 if settled else None
    # the commands must change for p_prop and p_frot to be told apart
    excited = False
    for a, b, ts, ys in segs:
        ph = _phases(t_cmd, u, a, b)
        if len({round(p[2], 6) for p in ph}) > 1:
            excited = True
    if not excited:
        return AxisFit(names, None, None, protocol, None, samples, unit,
                       f"the {command} never changes: only p_prop/p_frot shows")
    # stage 3: eq. 3.10 integrated over the record, in windows of at most ``window`` seconds
    # each from its own initial state (multiple shooting: a small error of the logged
    # commands, e.g. a command that changed between two rows, cannot drift the whole record)
    pieces = []
    for a, b, ts, ys in segs:
        n = max(1, int(math.ceil((b - a) / window)))
        edges = np.linspace(a, b, n + 1)
        for w0, w1 in zip(edges[:-1], edges[1:]):
            sel = (ts >= w0) & (ts < w1) if w1 < b else (ts >= w0) & (ts <= w1)
            if sel.sum() >= 4:
                pieces.append((w0, w1, ts[sel], ys[sel]))
    segs = pieces
    grids = [_grid(t_cmd, c_cmd, ts, a, b, h_max) for a, b, ts, ys in segs]
    x0 = [math.log(pp0), math.log(pf0)]
    per = 2 if track is None else 3          # initial state per window: (M, V) or (E, N, V)
    if track is not None:
        # Surge compared in the plane: the fixes themselves against the start fix plus the
        # modelled speed along the compass heading (the fixes' noise stays white; a distance
        # summed from noisy fixes would wander while the vehicle turns)
        t_fix, east, north, t_h, h_deg = track
        unwrapped = np.unwrap(np.asarray(h_deg, float) * _RAD)
        dirs, fixes = [], []
        for (h, c, where, grid), (a, b, ts, ys) in zip(grids, segs):
            mid = 0.5 * (grid[1:] + grid[:-1])
            psi = np.interp(mid, t_h, unwrapped)
            dirs.append((np.sin(psi).tolist(), np.cos(psi).tolist()))
            k = np.searchsorted(t_fix, ts)
            fixes.append(np.concatenate([east[k], north[k]]))
    for j, (a, b, ts, ys) in enumerate(segs):
        k = min(len(ts) - 1, 5)
        v0 = (ys[k] - ys[0]) / (ts[k] - ts[0]) if ts[k] > ts[0] else 0.0
        if track is None:
            x0 += [ys[0], v0]
        else:
            n = len(ts)
            x0 += [fixes[j][0], fixes[j][n], max(0.0, v0)]

    #: a residual standing for a model that cannot be integrated there (it diverged): large,
    #: finite, so that the search backs away instead of stopping
    blown = 1e6

    def residuals(x):
        pp, pf = math.exp(x[0]), math.exp(x[1])
        out = []
        for j, ((h, c, where, _), (a, b, ts, ys)) in enumerate(zip(grids, segs)):
            s0 = x[2 + per * j: 2 + per * (j + 1)]
            if track is None:
                r = _integrate(pp, pf, s0[0], s0[1], h, c, where) - ys
            else:
                e, n = _integrate_plane(pp, pf, s0[0], s0[1], s0[2], h, c, dirs[j], where)
                r = np.concatenate([e, n]) - fixes[j]
            if wrap:
                r = (r + 0.5 * wrap) % wrap - 0.5 * wrap
            out.append(r)
        r = np.concatenate(out)
        return np.where(np.isfinite(r), r, blown)

    def failed(why: str, rms=None) -> AxisFit:
        return AxisFit(names, None, None, protocol, rms, samples, unit, why, failed=True)

    from scipy.sparse import lil_matrix
    sizes = [len(ts) * (1 if track is None else 2) for _, _, ts, _ in segs]
    sparsity = lil_matrix((sum(sizes), len(x0)), dtype=int)
    sparsity[:, :2] = 1
    row = 0
    for j, k in enumerate(sizes):
        sparsity[row:row + k, 2 + per * j:2 + per * (j + 1)] = 1
        row += k
    # p_prop and p_frot searched within a factor _SEARCH of the defaults, the window states free
    lo = np.full(len(x0), -np.inf)
    hi = np.full(len(x0), np.inf)
    for k in range(2):
        lo[k], hi[k] = math.log(default[k] / _SEARCH), math.log(default[k] * _SEARCH)
    x0 = np.asarray(x0, dtype=float)
    if not np.all(np.isfinite(x0)):
        return failed("the protocol's estimates are not finite numbers")
    if np.any(residuals(x0) == blown):       # the start diverges: start from the defaults
        x0[0], x0[1] = math.log(default[0]), math.log(default[1])
        if np.any(residuals(x0) == blown):
            return failed("eq. 3.7 diverges under the logged commands from the defaults")
    try:
        sol = least_squares(residuals, x0, method="trf", x_scale="jac", jac_sparsity=sparsity,
                            bounds=(lo, hi))
    except (ValueError, np.linalg.LinAlgError) as exc:
        return failed(f"the least-squares fit failed ({exc})")
    r = sol.fun
    if not (np.all(np.isfinite(sol.x)) and np.all(np.isfinite(r))) or np.any(r == blown):
        return failed("the fit ended where eq. 3.7 diverges")
    rms = math.sqrt(float(np.mean(r * r))) * scale
    for k in range(2):
        if min(sol.x[k] - lo[k], hi[k] - sol.x[k]) < 1e-3:
            edge = math.exp(sol.x[k])
            return failed(f"{names[k]} ran to the edge of the search ({edge:.3g}, {_SEARCH:g} "
                          f"times its default either way): the record does not fit eq. 3.7",
                          rms)
    dof = max(1, len(r) - len(sol.x))
    s2 = float(np.dot(r, r)) / dof
    # covariance of (p_prop, p_frot): the Jacobian in log parameters, back by the chain rule
    J = sol.jac.toarray() if hasattr(sol.jac, "toarray") else sol.jac
    try:
        cov = np.linalg.inv(J.T @ J) * s2
    except np.linalg.LinAlgError:
        cov = np.full((len(sol.x), len(sol.x)), np.inf)
    pp, pf = math.exp(sol.x[0]), math.exp(sol.x[1])
    q = float(student.ppf(0.975, dof))
    intervals, spread = [], []
    for k, p in enumerate((pp, pf)):
        sd = p * math.sqrt(max(0.0, float(cov[k, k]))) if np.isfinite(cov[k, k]) else math.inf
        intervals.append((max(0.0, p - q * sd), p + q * sd))
        spread.append(q * sd / p)
    if not all(math.isfinite(h) for h in spread):
        return failed("the record does not determine the parameters (singular fit)", rms)
    worst = max(range(2), key=lambda k: spread[k])
    if spread[worst] > _FIT_SPREAD:
        p = (pp, pf)[worst]
        return failed(f"the record does not determine {names[worst]}: {p:.3g} "
                      f"+/- {100 * spread[worst]:.0f} % (95%)", rms)
    return AxisFit(names, (pp, pf), tuple(intervals), protocol, rms, samples, unit)


# --- both axes ------------------------------------------------------------------------------
@dataclass
class Identification:
    """The result of :func:`identify`: both axes and the parameters to use."""

    surge: AxisFit
    yaw: AxisFit
    params: FolagaParams
    source: str

    @property
    def failed(self) -> bool:
        """Whether an axis whose data the log holds could not be identified."""
        return self.surge.failed or self.yaw.failed

    @property
    def identified(self) -> list:
        """The names of the parameters identified."""
        return [n for a in (self.surge, self.yaw) if a.values is not None for n in a.names]

    def to_dict(self) -> dict:
        return {"params": {"p1": self.params.p1, "p2": self.params.p2, "p5": self.params.p5,
                           "p6": self.params.p6},
                "identified": self.identified,
                "surge": self.surge.to_dict(), "yaw": self.yaw.to_dict()}

    def text(self) -> list:
        if not self.identified:      # one line: why neither axis is
            return [f"{self.source}: not identified: surge: {self.surge.reason}; yaw: "
                    f"{self.yaw.reason}"]
        lines = [f"{self.source}: Folaga model (eq. 3.6) identified by least squares "
                 f"(95% intervals)"]
        for axis, label in ((self.surge, "surge"), (self.yaw, "yaw")):
            if axis.values is None:
                lines.append(f"  {label}: not identified ({axis.reason}); "
                             f"{axis.names[0]}, {axis.names[1]} keep their defaults")
                continue
            for name, v, (lo, hi) in zip(axis.names, axis.values, axis.intervals):
                lines.append(f"  {name} = {v:.5g}   [{lo:.5g}, {hi:.5g}]")
            lines.append(f"  {label}: residual {axis.residual:.3g} {axis.unit} rms over "
                         f"{axis.samples} samples; {len(axis.protocol['coast_downs'])} "
                         f"coast-down(s), {len(axis.protocol['steady_states'])} steady "
                         f"state(s)")
        p = self.params
        lines.append(f"  top speed {p.max_speed:.3g} m/s, top turn rate {p.max_turn_rate:.3g} "
                     f"deg/s")
        return lines


def _circular_interp(t, t_h, h_deg):
    """Headings (rad) at times ``t`` from compass readings, interpolated on the unwrapped
    angle."""
    un = np.unwrap(np.asarray(h_deg) * _RAD)
    return np.interp(t, t_h, un)


def identify(record: Record, default: FolagaParams = FOLAGA_PARAMS) -> Identification:
    """Fit p1, p2 (surge) and p5, p6 (yaw) of eq. 3.6 to ``record``.

    An axis the fit cannot be made for is returned not identified, with why
    (:attr:`AxisFit.failed`); numpy and scipy stay silent (no warning reaches the user: the
    checks above say what went wrong).

    Raises
    ------
    IdentificationError
        The log lacks what both axes need (what it lacks is said).
    """
    import warnings

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _identify(record, default)


def _identify(rec: Record, default: FolagaParams) -> Identification:
    names = rec.names
    # yaw: the heading, unwrapped within each segment
    if len(rec.heading_t) >= 5:
        yaw_y = np.unwrap(rec.heading * _RAD)
    else:
        yaw_y = np.zeros(0)
    yaw = fit_axis(rec.command_t, rec.turn, rec.heading_t, yaw_y, rec.segments,
                   ("p5", "p6"), (default.p5, default.p6), wrap=2 * math.pi,
                   unit="deg", scale=1.0 / _RAD, measured=names["heading"],
                   command=names["turn"])
    # surge: the displacement projected on the heading, run by run of fixes
    if len(rec.position_t) >= 5 and len(rec.heading_t) >= 2:
        tp = rec.position_t
        mid = 0.5 * (tp[1:] + tp[:-1])
        psi = _circular_interp(mid, rec.heading_t, rec.heading)
        step = np.diff(rec.east) * np.sin(psi) + np.diff(rec.north) * np.cos(psi)
        surge_y = np.concatenate([[0.0], np.cumsum(step)])
        measured = names["position"]
    else:
        tp, surge_y = np.zeros(0), np.zeros(0)
        measured = (names["position"] if len(rec.position_t) < 5 else
                    f"{names['heading']} to lay the fixes along (the surge is measured along "
                    f"the heading)")
    surge = fit_axis(rec.command_t, rec.thrust, tp, surge_y, rec.segments, ("p1", "p2"),
                     (default.p1, default.p2), unit="m", window=1e9,
                     track=(rec.position_t, rec.east, rec.north, rec.heading_t, rec.heading)
                     if len(tp) else None, measured=measured, command=names["thrust"])
    if surge.values is None and yaw.values is None and not (surge.failed or yaw.failed):
        raise IdentificationError(f"{rec.source}: nothing to identify: surge: {surge.reason}; "
                                  f"yaw: {yaw.reason}")
    p1, p2 = surge.values if surge.values is not None else (default.p1, default.p2)
    p5, p6 = yaw.values if yaw.values is not None else (default.p5, default.p6)
    return Identification(surge, yaw, FolagaParams(p1, p2, p5, p6), rec.source)
