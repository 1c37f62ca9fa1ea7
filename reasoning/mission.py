"""The mission model: zones, cycles of legs, transitions and their arrival conditions.

A *mission* describes an area covered by stable cycles. Each *zone* is a point (metres east and
north of the mission origin). A *cycle* is a closed loop of *legs*; each leg holds a heading from
one zone until an *arrival condition* (``until``) says the vehicle reached the next zone. A
*transition* is an allowed move from a zone into another cycle (or to a zone outside every cycle,
such as a dock). Legs and transitions together are the mission's *steps*: the directed edges that
plans are made of.

The classes here are plain, immutable data; :func:`reasoning.loader.load_mission` builds them from
a YAML file and checks every rule of the format.

Examples
--------
>>> a, b = Zone("a", 0.0, 0.0), Zone("b", 30.0, 40.0)
>>> a.distance_to(b)
50.0
>>> round(a.bearing_to(b), 2)
36.87
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Union

__all__ = [
    "Zone", "Elapsed", "ElapsedAs", "Crosses", "Until", "Step", "Cycle", "Detection",
    "Mission", "until_to_dict", "Safety", "Errors", "DEFAULT_CONTROL_PERIOD",
]


@dataclass(frozen=True)
class Zone:
    """A named point of the area, in metres east and north of the mission origin."""

    id: str
    east: float
    north: float
    cycle: Optional[str] = None  # the cycle this zone belongs to, if any
    line: int = 0  # line of the mission file that defines it

    def distance_to(self, other: "Zone") -> float:
        """Euclidean distance in metres."""
        return math.hypot(other.east - self.east, other.north - self.north)

    def bearing_to(self, other: "Zone") -> float:
        """Nautical bearing in degrees, 0 = North, 90 = East, in [0, 360)."""
        b = math.degrees(math.atan2(other.east - self.east, other.north - self.north)) % 360.0
        return 0.0 if b >= 360.0 else b


@dataclass(frozen=True)
class Elapsed:
    """Arrive once ``seconds`` have elapsed since the step began."""

    seconds: float


@dataclass(frozen=True)
class ElapsedAs:
    """Arrive after as long as the step ``source`` (from, to) took the first time it ran.

    ``default`` is used when that step has not run yet in the mission; without it, reading the
    duration before it is measured is a mission defect.
    """

    source: tuple[str, str]
    default: Optional[float] = None


@dataclass(frozen=True)
class Crosses:
    """Arrive when the echosounder crosses the isobath ``depth`` (metres, positive down).

    ``going`` is ``"deeper"``, ``"shallower"`` or ``None`` for either way.
    """

    depth: float
    going: Optional[str] = None


Until = Union[Elapsed, ElapsedAs, Crosses]


def until_to_dict(until: Until) -> dict:
    """The JSON form of an arrival condition, as in the mission file.

    >>> until_to_dict(Crosses(1.5, "deeper"))
    {'crosses': 1.5, 'going': 'deeper'}
    """
    if isinstance(until, Elapsed):
        return {"elapsed": until.seconds}
    if isinstance(until, ElapsedAs):
        d: dict = {"elapsed_as": list(until.source)}
        if until.default is not None:
            d["default"] = until.default
        return d
    d = {"crosses": until.depth}
    if until.going is not None:
        d["going"] = until.going
    return d


@dataclass(frozen=True)
class Step:
    """One direct move: a leg of a cycle or a transition.

    ``heading`` is already resolved (``auto`` becomes the bearing from ``source`` to ``target``;
    ``heading_auto`` remembers it). ``cost`` is in seconds: the file's ``cost`` or the distance
    divided by the mission speed.
    """

    index: int  # position among the mission's steps (legs first, in file order, then transitions)
    kind: str  # "leg" or "transition"
    source: str
    target: str
    heading: float
    until: Until
    cost: float
    cycle: Optional[str] = None  # for a leg, its cycle
    timeout: Optional[float] = None
    heading_auto: bool = False
    line: int = 0

    @property
    def key(self) -> tuple[str, str]:
        return (self.source, self.target)

    def describe(self) -> str:
        return f"{self.kind} {self.source} -> {self.target}"


@dataclass(frozen=True)
class Cycle:
    """A closed loop of legs; ``legs[i].target == legs[i + 1].source``, cyclically."""

    id: str
    legs: tuple[Step, ...]
    line: int = 0

    @property
    def zones(self) -> tuple[str, ...]:
        """The cycle's zones in order, starting at the first leg's origin."""
        return tuple(leg.source for leg in self.legs)

    @property
    def lap_cost(self) -> float:
        return sum(leg.cost for leg in self.legs)

    def lap_from(self, zone: str) -> tuple[Step, ...]:
        """The legs of one complete lap that starts and ends at ``zone``."""
        i = self.zones.index(zone)
        return self.legs[i:] + self.legs[:i]


#: The simulator's and the Folaga's observation period (their echosounders ping at 5 Hz).
DEFAULT_CONTROL_PERIOD = 0.2


@dataclass(frozen=True)
class Detection:
    """Isobath crossing detection: hysteresis band (metres) and samples to confirm."""

    hysteresis: float = 0.10
    confirm: int = 3


@dataclass(frozen=True)
class Errors:
    """The ``safety: errors:`` block (DESIGN sections 2 and 6): what the proof in the world
    assumes of the vehicle and its sensors.

    ``heading`` degrees either way at any time (compass and steering), ``speed`` a fraction of
    the cruise speed either way, ``current`` metres per second in any direction (it may change),
    ``depth`` metres of echosounder and survey error, ``start`` metres: the radius of the
    start position around the start zone.
    """

    heading: float = 3.0
    speed: float = 0.1
    current: float = 0.05
    depth: float = 0.1
    start: float = 5.0

    def to_dict(self) -> dict:
        return {"heading": self.heading, "speed": self.speed, "current": self.current,
                "depth": self.depth, "start": self.start}


@dataclass(frozen=True)
class Safety:
    """The mission's ``safety:`` block (DESIGN section 2): what ends a mission in ``abort``.

    ``sensor_timeout`` seconds without a fresh echosounder (or compass) reading, water
    shallower than ``min_depth`` metres under the vehicle, or more than ``max_duration``
    seconds of mission time (``None``: no endurance budget); ``errors`` the bounds the proof
    in the world assumes (:class:`Errors`).
    """

    sensor_timeout: float = 5.0
    min_depth: float = 0.5
    max_duration: Optional[float] = None
    errors: Errors = field(default_factory=Errors)  # what the proof in the world assumes

    def to_dict(self) -> dict:
        """What the mission net carries (the supervisor's limits; ``errors`` stay with the
        mission, for the proof in the world)."""
        return {"sensor_timeout": self.sensor_timeout, "min_depth": self.min_depth,
                "max_duration": self.max_duration}


@dataclass(frozen=True)
class CycleStability:
    """What discovery or certification found of a cycle (the ``stability:`` map, DESIGN 10).

    Informative only: nothing that proves reads it.
    """

    lap_factor: Optional[float] = None
    capture_radius: Optional[float] = None
    certified: bool = False
    #: what ``gozone certify`` certified under (None: not said): the vehicle model's name and
    #: the compass bias (degrees) and depth offset (metres), each constant per leg
    vehicle: Optional[str] = None
    heading_error: Optional[float] = None
    depth_error: Optional[float] = None

    def to_dict(self) -> dict:
        out = {"lap_factor": self.lap_factor, "capture_radius": self.capture_radius,
               "certified": self.certified}
        if self.vehicle is not None:
            out["vehicle"] = self.vehicle
        if self.heading_error is not None or self.depth_error is not None:
            out["errors"] = {"heading": self.heading_error, "depth": self.depth_error}
        return out


@dataclass(frozen=True)
class Mission:
    """A whole mission file, validated."""

    name: str
    zones: dict[str, Zone]
    cycles: dict[str, Cycle]
    transitions: tuple[Step, ...]
    start: str
    speed: float = 1.0
    origin: Optional[tuple[float, float]] = None  # (lat, lon)
    detection: Detection = field(default_factory=Detection)
    timeout_factor: float = 3.0
    bathymetry: Optional[str] = None  # path, already resolved against the mission file's folder
    safety: Safety = field(default_factory=Safety)
    stability: dict = field(default_factory=dict)  # cycle id -> CycleStability
    path: str = "<mission>"
    warnings: tuple[str, ...] = ()
    #: s, the longest time between two observations the supervisor acts on: a timed arrival
    #: due at T fires at the first observation at or after T, so by T + control_period.
    control_period: float = DEFAULT_CONTROL_PERIOD

    @property
    def steps(self) -> tuple[Step, ...]:
        """Every direct move, legs first (cycle by cycle, in order) then transitions."""
        legs = tuple(leg for c in self.cycles.values() for leg in c.legs)
        return legs + self.transitions

    def leg(self, source: str, target: str) -> Optional[Step]:
        """The leg from ``source`` to ``target``, if there is one (discover/certify.py)."""
        cycle = self.zones[source].cycle if source in self.zones else None
        if cycle is None:
            return None
        for leg in self.cycles[cycle].legs:
            if leg.source == source and leg.target == target:
                return leg
        return None

    def summary(self) -> str:
        n_legs = sum(len(c.legs) for c in self.cycles.values())
        return (f"mission {self.name}: {len(self.zones)} zones, {len(self.cycles)} cycles, "
                f"{n_legs} legs, {len(self.transitions)} transitions, start {self.start}")
