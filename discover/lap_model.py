"""The cycle as the certificate sees it, and its lap map in floats.

:func:`cycle_model` reads a mission's cycle into :class:`CycleModel` (its legs' headings,
isobaths, directions and durations); :func:`float_crossing` and :func:`float_lap` fly it over a
:class:`~discover.intervals.BottomGrid` in ordinary floats, for the fixed point the certificate
is centred on and as the reference the interval enclosures (:mod:`discover.lap_intervals`) are
checked against; :func:`lap_factor_fd` is the lap factor by finite differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from vehicles.sim import FOLAGA as _SIMULATED

from .intervals import BottomGrid

__all__ = ["NotCertifiable", "VehicleModel", "KINEMATIC", "FOLAGA", "POINT", "VEHICLES",
           "LegModel", "CycleModel",
           "cycle_model", "float_crossing", "float_lap", "float_arrivals", "lap_factor_fd",
           "turn_angle", "turn_displacement"]


class NotCertifiable(ValueError):
    """A cycle the certificate cannot even be stated for (no crossing leg), bad parameters."""



# ---------------------------------------------------------------------------------------------
# The vehicle the certificate flies

@dataclass(frozen=True)
class VehicleModel:
    """How the certified vehicle turns and detects: what ``gozone simulate`` flies.

    Attributes
    ----------
    name : str
    turn_rate : float
        deg/s: a new heading is reached the shortest way round at this rate (``inf``: an
        instant turn), on an arc of radius ``speed / turn_rate`` (the simulator's
        :data:`vehicles.sim.FOLAGA` profile: 10 deg/s).
    ping_rate : float
        Hz: the echosounder's pings (``inf``: an ideal detector that fires at the crossing).
        A crossing is confirmed by the mission's ``detection.confirm`` pings beyond the
        isobath, so the vehicle fires between ``(confirm - 1) / ping_rate`` and
        ``confirm / ping_rate`` seconds after the crossing (the first ping beyond comes within
        a ping period of it): that far on along its heading it arrives and turns.
    turn_lag : float
        s: the turn's displacement may be off the rate-limited arc's by up to ``speed *
        turn_lag`` metres, east and north, constant per turn (the simulator's time step, or
        a heading law that is not a pure rate limit).
    """

    name: str = "kinematic"
    turn_rate: float = 10.0
    ping_rate: float = 5.0
    turn_lag: float = 0.0

    def turn_error(self, speed: float) -> float:
        """m: how far the turn may end from the rate-limited arc's end."""
        return self.turn_lag * speed

    @property
    def instant(self) -> bool:
        return not math.isfinite(self.turn_rate)

    def delay(self, confirm: int, speed: float) -> tuple:
        """(lo, mid, hi): metres from the crossing to where the crossing is confirmed."""
        if not math.isfinite(self.ping_rate):
            return 0.0, 0.0, 0.0
        c = max(1, int(confirm))
        lo, hi = speed * (c - 1) / self.ping_rate, speed * c / self.ping_rate
        return lo, 0.5 * (lo + hi), hi

    def describe(self, speed: float, confirm: int) -> str:
        """The model in words, for the certificate's first line."""
        if self.instant and not math.isfinite(self.ping_rate):
            return ("a point vehicle on straight legs at the mission speed, turning instantly "
                    "at an ideal crossing (no confirmation delay), over the gridded bottom")
        lo, _, hi = self.delay(confirm, speed)
        turn = ("turning instantly" if self.instant else
                f"turning at {self.turn_rate:g} deg/s on arcs of radius "
                f"{math.degrees(speed / self.turn_rate):.3g} m")
        te = self.turn_error(speed)
        more = (f" and ending within {te:.3g} m of the arc's end" if te > 0 else "")
        return (f"the {self.name} vehicle at {speed:g} m/s, {turn}{more}, arriving "
                f"{lo:.3g} to {hi:.3g} m past each crossing ({confirm} pings at "
                f"{self.ping_rate:g} Hz confirm it), elapsed_as legs as long as the copied leg "
                "took on the first lap flown from the mission's zones, over the gridded bottom")


#: The simulator's kinematic vehicle (``gozone simulate``, vehicles.sim.FOLAGA): 10 deg/s,
#: 5 Hz pings; its turns, stepped every 0.1 s, end within a step's travel of the arc's end
#: (measured: 0.1 m at 1 m/s over turns of 30 to 170 degrees either way).
KINEMATIC = VehicleModel("kinematic", _SIMULATED.max_turn_rate, _SIMULATED.echosounder_rate,
                         0.1)
#: The Folaga's dynamic model (``simulate --model folaga``, vehicles.folaga_model): the PD
#: heading law on eq. 3.6 saturates at about 10 deg/s, but it eases into and out of each turn;
#: its turns end up to 4.2 m from the 10 deg/s arc's end at 1 m/s (3.4 m at 0.8 m/s,
#: measured over turns of 30 to 170 degrees either way, no noise), so 5 s of travel.
FOLAGA = VehicleModel("folaga", _SIMULATED.max_turn_rate, _SIMULATED.echosounder_rate, 5.0)
#: The model of the first certificates: instant turns at an ideal crossing.
POINT = VehicleModel("point", math.inf, math.inf, 0.0)
#: The vehicle models by name (``gozone certify --vehicle``).
VEHICLES = {v.name: v for v in (KINEMATIC, FOLAGA, POINT)}


def turn_angle(a: float, b: float) -> float:
    """Degrees turned from heading ``a`` to ``b`` the shortest way, in [-180, 180) (exactly
    180 turns to port, as the simulator does)."""
    return (b - a + 180.0) % 360.0 - 180.0


def turn_displacement(a: float, b: float, speed: float, rate: float, fraction: float = 1.0):
    """Where the rate-limited turn from heading ``a`` to ``b`` ends (``fraction`` of it),
    relative to where it began, and how long the whole turn takes.

    The heading moves at ``rate`` deg/s the shortest way; on the arc of radius
    ``R = speed / rate`` the displacement from heading ``a`` to ``phi`` is
    ``s R (cos a - cos phi, sin phi - sin a)``, ``s`` the sign of the turn.

    >>> d, t = turn_displacement(0.0, 90.0, 1.0, math.degrees(1.0))
    >>> [round(float(x), 6) for x in d], round(t, 6)
    ([1.0, 1.0], 1.570796)
    """
    delta = turn_angle(a, b)
    if not math.isfinite(rate) or delta == 0.0:
        return np.zeros(2), 0.0
    s = 1.0 if delta > 0 else -1.0
    r = speed / math.radians(rate)
    ar = math.radians(a)
    pr = math.radians(a + fraction * delta)
    return (s * r * np.array([math.cos(ar) - math.cos(pr), math.sin(pr) - math.sin(ar)]),
            abs(delta) / rate)


# ---------------------------------------------------------------------------------------------
# The cycle as the certificate sees it

@dataclass(frozen=True)
class LegModel:
    """One leg: hold ``heading`` until the isobath ``depth`` is crossed ``going`` (+1 deeper,
    -1 shallower, 0 either way), or for ``duration`` seconds (``depth`` None)."""

    source: str
    target: str
    heading: float
    depth: Optional[float] = None
    going: int = 0
    duration: Optional[float] = None

    @property
    def crosses(self) -> bool:
        return self.depth is not None


@dataclass(frozen=True)
class CycleModel:
    """A cycle's legs, rotated so that the last one ends on an isobath (the section's)."""

    id: str
    legs: tuple
    speed: float
    hysteresis: float
    zones: dict  # zone id -> (east, north) from the mission
    min_depth: float = 0.0  # the mission's safety depth: shallower water ends the mission
    vehicle: VehicleModel = POINT
    confirm: int = 1
    period: float = 0.0  # s between observations: a timed leg ends at the first one after it
    measured: tuple = ()  # indices of the legs whose duration is a first lap's measurement
    copies: tuple = ()  # (measured leg, the leg it copies), indices of ``legs``
    first_lap: tuple = ()  # (first leg flown, start heading or None: the leg before it's)

    @property
    def section_zone(self) -> str:
        return self.legs[-1].target

    @property
    def delay(self) -> tuple:
        """(lo, mid, hi) metres from a crossing to the arrival."""
        return self.vehicle.delay(self.confirm, self.speed)

    def turn_radius(self) -> float:
        return 0.0 if self.vehicle.instant else self.speed / math.radians(
            self.vehicle.turn_rate)

    def timed(self, seconds: float) -> float:
        """How long a leg due after ``seconds`` lasts: to the first observation at or after."""
        if self.period <= 0.0 or not math.isfinite(self.period):
            return seconds
        return self.period * math.ceil(seconds / self.period - 1e-9)


def cycle_model(mission, cycle_id: str, vehicle: Optional[VehicleModel] = None,
                grid: Optional[BottomGrid] = None) -> CycleModel:
    """The :class:`CycleModel` of a mission's cycle, flown by ``vehicle`` (default
    :data:`POINT`).

    ``elapsed`` legs are translations at the mission speed. ``elapsed_as`` legs last as long
    as the leg they copy: with the point vehicle, its ``cost`` (or their ``default``); with a
    vehicle that turns and confirms, what the supervisor freezes, the duration the copied leg
    of this cycle took the first time it ran, on a lap flown from the mission's zones (``grid``
    needed: :func:`first_lap_durations`); a copied leg outside the cycle keeps the ``default``
    (or its cost).

    Raises
    ------
    NotCertifiable
        The cycle has no leg that ends on an isobath (a dead-reckoning loop: its lap map is a
        translation, lap factor 1, never a contraction).
    """
    from reasoning.mission import Crosses, Elapsed, ElapsedAs

    cycle = mission.cycles[cycle_id]
    legs = []
    copies = []  # (leg index, the copied leg's (from, to))
    vehicle = vehicle or POINT
    for leg in cycle.legs:
        u = leg.until
        if isinstance(u, Crosses):
            going = {"deeper": 1, "shallower": -1, None: 0}[u.going]
            legs.append(LegModel(leg.source, leg.target, leg.heading, depth=u.depth,
                                 going=going))
        elif isinstance(u, Elapsed):
            legs.append(LegModel(leg.source, leg.target, leg.heading, duration=u.seconds))
        elif isinstance(u, ElapsedAs):
            if u.default is not None:
                duration = u.default
            else:
                copied = mission.leg(*u.source) or next(
                    (s for s in mission.steps if s.key == tuple(u.source)), None)
                duration = copied.cost if copied is not None else leg.cost
            legs.append(LegModel(leg.source, leg.target, leg.heading, duration=duration,
                                 depth=None, going=0))
            copies.append((len(legs) - 1, tuple(u.source)))
        else:  # pragma: no cover - the loader knows no other condition
            raise NotCertifiable(f"cycle {cycle_id}: leg {leg.source} -> {leg.target}: unknown "
                                 "arrival condition")
    last = max((i for i, leg in enumerate(legs) if leg.crosses), default=None)
    if last is None:
        raise NotCertifiable(f"not certifiable: cycle {cycle_id} has no leg that ends on an "
                             "isobath (a dead-reckoning loop is a translation, lap factor 1)")
    zones = {z: (mission.zones[z].east, mission.zones[z].north) for z in cycle.zones}
    period = float(getattr(mission, "control_period", 0.0) or 0.0)
    model = CycleModel(cycle_id, tuple(legs), float(mission.speed),
                       float(mission.detection.hysteresis), zones,
                       float(mission.safety.min_depth), vehicle,
                       int(mission.detection.confirm), period if vehicle != POINT else 0.0)
    measured = []
    if vehicle != POINT and copies:
        if grid is None:
            raise NotCertifiable("a vehicle model with elapsed_as legs needs the bottom")
        own = {(leg.source, leg.target): k for k, leg in enumerate(legs)}
        durations = first_lap_durations(grid, model, mission.start)
        for k, key in copies:
            j = own.get(key)
            if j is None or not legs[j].crosses:
                continue  # a leg of another cycle, or timed: its default (or cost), as said
            if durations.get(j) is None:
                raise NotCertifiable(f"cycle {cycle_id}: the first lap from the mission's "
                                     f"zones does not fly {key[0]} -> {key[1]}, whose duration "
                                     f"{legs[k].source} -> {legs[k].target} copies")
            legs[k] = LegModel(legs[k].source, legs[k].target, legs[k].heading,
                               duration=durations[j])
            measured.append((k, j))
    rotated = legs[last + 1:] + legs[:last + 1]
    shift = {k: (k - last - 1) % len(legs) for k in range(len(legs))}
    k0 = next((k for k, leg in enumerate(legs) if leg.source == mission.start), 0)
    first_lap = (shift[k0], legs[k0].heading if legs[k0].source == mission.start else None)
    return CycleModel(cycle_id, tuple(rotated), model.speed, model.hysteresis, zones,
                      model.min_depth, vehicle, model.confirm, model.period,
                      tuple(sorted(shift[k] for k, _ in measured)),
                      tuple((shift[k], shift[j]) for k, j in measured), first_lap)


def first_lap_durations(grid: BottomGrid, model: CycleModel, start: Optional[str] = None,
                        errors: Sequence[float] = (), offsets: Sequence[float] = (),
                        delays: Optional[Sequence[float]] = None) -> dict:
    """How long each crossing leg of the cycle (in the mission's order, ``model.legs`` not
    rotated yet) takes the first time it runs, on a lap flown from the mission's zones.

    The lap begins at the mission's ``start`` zone when the cycle leaves it (the simulated
    vehicle is put there heading along the leg it leaves by), else at the zone the cycle's
    first leg leaves, heading as the leg before it (the vehicle arrived along it). A crossing
    leg's time runs from the arrival before it (the supervisor's step start) to its own
    arrival: the turn, the straight run to the crossing, the confirmation. Legs that do not fly (an elapsed_as
    leg before its measurement: its default) are flown at their ``duration``.
    Returns ``{leg index: seconds}`` (None for a leg that failed).
    """
    legs = model.legs
    n = len(legs)
    k0 = next((k for k, leg in enumerate(legs) if leg.source == start), 0)
    first = legs[k0]
    p = np.array(model.zones[first.source], dtype=float)
    heading = first.heading if first.source == start else legs[k0 - 1].heading
    out = {}
    for i in [(k0 + j) % n for j in range(n)]:
        leg = legs[i]
        e = errors[i] if i < len(errors) else 0.0
        flown = _fly_leg(grid, model, p, heading, leg, e,
                         offsets[i] if i < len(offsets) else 0.0,
                         None if delays is None else delays[i])
        if flown is None:
            out[i] = None
            break
        p, heading, seconds = flown[0], flown[1], flown[2]
        if leg.crosses:
            out[i] = seconds
    return out


# ---------------------------------------------------------------------------------------------
# The lap map in floats (the fixed point, and the reference the intervals are checked against)

def _unit(heading: float) -> np.ndarray:
    r = math.radians(heading)
    return np.array([math.sin(r), math.cos(r)])


def float_crossing(grid: BottomGrid, start, heading: float, depth: float, going: int,
                   hysteresis: float = 0.0, max_distance: Optional[float] = None,
                   offset: float = 0.0, min_depth: float = 0.0):
    """Where a vehicle holding ``heading`` from ``start`` bounces on the isobath ``depth``.

    The detector arms once the depth is on the near side by more than ``hysteresis`` (shallower
    for ``going=+1``, deeper for -1; with 0 the first side reached), then fires on the first
    depth at or beyond the isobath; the crossing is refined by bisection.

    Parameters
    ----------
    grid : BottomGrid
    start : (east, north)
    heading : float
        Nautical degrees.
    depth : float
        The isobath, metres.
    going : {+1, -1, 0}
    hysteresis : float
    max_distance : float, optional
        How far to look; the grid's diagonal by default.
    offset : float
        Added to the grid's depths (a depth error).
    min_depth : float
        Water shallower than this before the crossing stops the vehicle (the mission's safety
        depth), as land (depth <= 0) does.

    Returns
    -------
    (numpy.ndarray or None, str)
        The bounce ``[east, north]`` and ``""``, or None and why not (``"land"``: land or
        water shallower than ``min_depth``, ``"unknown"``: unknown cells or off the grid,
        ``"none"``: no crossing).
    """
    p = np.asarray(start, dtype=float)
    u = _unit(heading)
    if max_distance is None:
        max_distance = math.hypot(grid.x1 - grid.x0, grid.y1 - grid.y0)
    step = grid.cell / 8.0
    total = int(math.ceil(max_distance / step)) + 1
    chunk = 256
    while True:  # sample in growing chunks: most crossings are near
        count = min(chunk, total)
        s = np.arange(count) * step
        d = grid.depth_many(p[0] + s * u[0], p[1] + s * u[1]) + offset
        if count == total:
            break
        f = (d - depth) * (going or 1.0)
        if going and (np.flatnonzero(f < -hysteresis).size and
                      (f[np.argmax(f < -hysteresis):] >= 0).any()) or not np.isfinite(d).all():
            break
        chunk *= 4
    side = going
    if side == 0:
        first = np.flatnonzero(np.abs(d - depth) > hysteresis)
        if not first.size or not np.isfinite(d[first[0]]):
            return None, "none" if not first.size else "unknown"
        side = 1 if d[first[0]] < depth else -1
    f = side * (d - depth)  # < 0 near side, >= 0 fired
    bad = ~np.isfinite(d) | (d <= 0.0) | (d < min_depth)
    armed = np.flatnonzero(f < -hysteresis)
    if not armed.size:
        return None, _why(d, bad, len(d))
    a = armed[0]
    fired = np.flatnonzero(f[a:] >= 0.0)
    end = a + fired[0] if fired.size else len(d)
    if bad[:end].any():
        return None, _why(d, bad, end)
    if not fired.size:
        return None, "none"
    lo, hi = float(s[end - 1]), float(s[end])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        q = p + mid * u
        if side * (grid.depth(q[0], q[1]) + offset - depth) >= 0.0:
            hi = mid
        else:
            lo = mid
    return p + hi * u, ""


def _why(d, bad, end) -> str:
    k = np.flatnonzero(bad[:end])
    if not k.size:
        return "none"
    return "unknown" if not np.isfinite(d[k[0]]) else "land"


def _fly_leg(grid: BottomGrid, model: CycleModel, p, heading: float, leg: LegModel,
             error: float = 0.0, offset: float = 0.0, delay: Optional[float] = None,
             why: Optional[list] = None):
    """Fly one leg from the arrival ``p`` heading ``heading``: (crossing or end, heading at
    the end, seconds from the leg's start to its arrival, arrival), or None (``why`` gets the
    reason)."""
    v = model.vehicle
    target = leg.heading + error
    if leg.crosses:
        bend, turning = turn_displacement(heading, target, model.speed, v.turn_rate)
        start = p + bend
        armed = None
        if turning > 0.0:  # the detector is fed along the arc too
            armed = _arc_detector(grid, model, p, heading, target, leg, offset)
            if isinstance(armed, str):
                if why is not None:
                    why.append(armed)
                return None
        going = leg.going if armed is None else armed
        q, reason = float_crossing(grid, start, target, leg.depth, going,
                                   model.hysteresis if armed is None else -math.inf,
                                   offset=offset, min_depth=model.min_depth)
        if q is None:
            if why is not None:
                why.append(reason)
            return None
        d = model.delay[1] if delay is None else delay
        arrival = q + d * _unit(target)
        seconds = turning + (float(np.hypot(*(q - start))) + d) / model.speed
        return q, target, seconds, arrival
    seconds = model.timed(leg.duration)
    turning = 0.0 if v.instant else abs(turn_angle(heading, target)) / v.turn_rate
    if turning > seconds:  # the turn outlasts the leg: it ends part way round
        bend, _ = turn_displacement(heading, target, model.speed, v.turn_rate,
                                    seconds / turning)
        end_heading = heading + turn_angle(heading, target) * seconds / turning
        q = p + bend
    else:
        bend, _ = turn_displacement(heading, target, model.speed, v.turn_rate)
        q = p + bend + model.speed * (seconds - turning) * _unit(target)
        end_heading = target
    return q, end_heading, seconds, q


def _arc_detector(grid: BottomGrid, model: CycleModel, p, a: float, b: float, leg: LegModel,
                  offset: float):
    """The detector along the turn from ``a`` to ``b``: None (not armed by its end), the side
    it armed for (+1/-1), or why the leg fails (land, or a crossing within the turn)."""
    rate, speed = model.vehicle.turn_rate, model.speed
    delta = turn_angle(a, b)
    length = abs(math.radians(delta)) * speed / math.radians(rate)
    k = max(2, int(math.ceil(length / (grid.cell / 8.0))) + 1)
    pts = np.array([p + turn_displacement(a, b, speed, rate, f)[0]
                    for f in np.linspace(0.0, 1.0, k)])
    d = grid.depth_many(pts[:, 0], pts[:, 1]) + offset
    if not np.isfinite(d).all():
        return "unknown"
    if ((d <= 0.0) | (d < model.min_depth)).any():
        return "land"
    side, h, D = leg.going, model.hysteresis, leg.depth
    if side == 0:
        out = np.flatnonzero(np.abs(d - D) > h)
        if not out.size:
            return None
        side = 1 if d[out[0]] < D else -1
    f = side * (d - D)
    armed = np.flatnonzero(f < -h)
    if not armed.size:
        return None
    if (f[armed[0]:] >= 0.0).any():
        return "the isobath is crossed within the turn"
    return side


def float_lap(grid: BottomGrid, model: CycleModel, start, errors: Sequence[float] = (),
              offsets: Sequence[float] = (), delays: Optional[Sequence[float]] = None,
              arrivals: Optional[list] = None):
    """One lap of the cycle from ``start`` (a crossing of the last leg's isobath, the section
    zone's bounce): the bounces.

    ``errors[i]`` (degrees) is added to leg ``i``'s heading, ``offsets[i]`` (metres) to the
    depth on leg ``i``'s crossing, ``delays[i]`` (metres, default the model's middle one) is
    how far past its crossing leg ``i`` arrives. The vehicle arrives at ``start`` past its
    crossing by the last leg's delay, heading as the last leg, then turns onto each leg (the
    model's vehicle). Returns ``(points, why)``: each leg's crossing (its end for a timed
    leg), or None and the reason of :func:`float_crossing` with the leg. ``arrivals`` (a
    list) gets where each leg arrives (past the crossing by the delay): what a flight's
    arrivals are.
    """
    legs = model.legs
    n = len(legs)
    last = legs[-1]
    dl = model.delay[1] if delays is None else delays[n - 1]
    e_last = errors[n - 1] if n - 1 < len(errors) else 0.0
    p = np.asarray(start, dtype=float) + dl * _unit(last.heading + e_last)
    heading = last.heading + e_last
    points = []
    for i, leg in enumerate(legs):
        why: list = []
        flown = _fly_leg(grid, model, p, heading, leg, errors[i] if i < len(errors) else 0.0,
                         offsets[i] if i < len(offsets) else 0.0,
                         None if delays is None else delays[i], why)
        if flown is None:
            return None, f"leg {leg.source} -> {leg.target}: {why[0] if why else 'none'}"
        q, heading, _, p = flown
        points.append(q)
        if arrivals is not None:
            arrivals.append(p)
    return points, ""


def float_arrivals(grid: BottomGrid, model: CycleModel, points) -> list:
    """Where each leg arrives given its crossings ``points`` (the middle delay past them)."""
    d = model.delay[1]
    return [np.asarray(q, dtype=float) + (d * _unit(leg.heading) if leg.crosses else 0.0)
            for leg, q in zip(model.legs, points)]


def _fixed_point(grid: BottomGrid, model: CycleModel):
    """The float fixed point of the lap map near the mission's zones, and its bounces."""
    p = np.array(model.zones[model.section_zone], dtype=float)
    tol = 1e-9 * (grid.cell + 1.0)
    moves = []
    for _ in range(200):
        points, why = float_lap(grid, model, p)
        if points is None:
            return None, why
        q = points[-1]
        moves.append(float(np.hypot(*(q - p))))
        p = q
        if moves[-1] < tol:
            break
        if len(moves) > 20 and moves[-1] > 0.5 * moves[-11]:
            break  # not converging fast (neutral, slow or periodic): the secant steps decide
    # a few secant steps on the section coordinate for slowly contracting cycles
    u = _unit(model.legs[-1].heading)
    n = np.array([u[1], -u[0]])
    for _ in range(20):
        g0 = _section_map(grid, model, p, n, 0.0)
        if g0 is None:
            break
        h = 1e-3 * grid.cell
        g1 = _section_map(grid, model, p, n, h)
        if g1 is None or abs(g0) < tol:
            break
        slope = (g1 - g0) / h - 1.0
        if abs(slope) < 1e-6:
            break
        q = _section_point(grid, model, p, n, -g0 / slope)
        if q is None:
            break
        p = q
    points, why = float_lap(grid, model, p)
    if points is None:
        return None, why
    return points, ""


def _section_point(grid, model, p, n, w):
    """The point of the section at offset ``w``: the last leg's ray through ``p + w n``."""
    leg = model.legs[-1]
    u = _unit(leg.heading)
    back = 4.0 * grid.cell + 2.0 * model.hysteresis / max(_slope_along(grid, p, u), 1e-6)
    start = p + w * n - back * u
    q, _ = float_crossing(grid, start, leg.heading, leg.depth, leg.going, 0.0,
                          max_distance=3.0 * back)
    return q


def _slope_along(grid, p, u) -> float:
    h = 0.25 * grid.cell
    a = grid.depth(*(p - h * u))
    b = grid.depth(*(p + h * u))
    v = abs(b - a) / (2 * h)
    return v if math.isfinite(v) else 0.0


def _section_map(grid, model, p, n, w):
    """``g(w) - w`` in floats on the section through the fixed point guess ``p``."""
    q = _section_point(grid, model, p, n, w)
    if q is None:
        return None
    points, _ = float_lap(grid, model, q)
    if points is None:
        return None
    return float(n @ (points[-1] - p)) - w


def lap_factor_fd(grid: BottomGrid, model: CycleModel, fixed, h: float = 0.05) -> float:
    """The derivative ``g'`` of the section map at ``fixed``, by a central difference (floats)."""
    u = _unit(model.legs[-1].heading)
    n = np.array([u[1], -u[0]])
    a = _section_map(grid, model, fixed, n, -h)
    b = _section_map(grid, model, fixed, n, h)
    return ((b + h) - (a - h)) / (2 * h)
