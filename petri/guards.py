"""Guards and actions of the mission net: structured conditions, never code.

A *guard* says when a transition of the mission net may fire, in terms of what the vehicle
observes (time in the step, the echosounder's depth). An *action* says what to command once it
fired. Both are small frozen objects with a JSON form (``to_dict``/``guard_from_dict``) that
the PNML and JSON exports carry; nothing in a mission file ever becomes a string to evaluate.

Guards
------
- :class:`AfterElapsed` — ``seconds`` have passed since the step began (time-driven, urgent).
- :class:`AfterMeasured` — as long as step ``source`` took the first time it ran (a net
  variable written when that step's arrival fired); ``default`` when it may not have run.
- :class:`NearSide` — the *secondary state* of the report (section 3.4.1): after a turn the
  vehicle is still beyond the isobath it bounced on, so the detector arms only once the
  depth is confirmed on the near side of ``depth`` (outside the hysteresis band).
- :class:`IsobathCrossing` — the depth is confirmed (``confirm`` samples in a row) beyond the
  hysteresis band on the far side of ``depth``, going ``deeper``/``shallower`` (None: either).
- :class:`Timeout` — the step has lasted ``seconds``: the vehicle is lost (report 3.3.1.1).
- :class:`SensorLost` — no fresh reading of ``sensor`` (``echosounder``, ``compass``) for
  ``seconds`` of mission time: a missing reading (None, NaN) or a frozen one (the very same
  value again) is not fresh.
- :class:`Shallow` — the water under the vehicle is confirmed (``confirm`` readings in a row)
  shallower than ``depth`` (``safety.min_depth``).
- :class:`MissionTime` — the mission has lasted ``seconds`` (``safety.max_duration``).

Urgent guards depend on time alone: the transition fires at its due time, inside its interval
(a transition with no guard is urgent and fires as soon as its interval opens). The others
(isobath, near side, sensor lost, shallow) are the environment's choice: they may become true
anywhere inside the interval, or never; the supervisor runs them only with an unbounded upper
end (``[a, w[``), since it cannot force the sea to show an isobath.

>>> IsobathCrossing(1.5, "deeper", 0.1, 3).to_dict()
{'kind': 'isobath', 'depth': 1.5, 'going': 'deeper', 'hysteresis': 0.1, 'confirm': 3}
>>> guard_from_dict(_) == IsobathCrossing(1.5, "deeper", 0.1, 3)
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Union

__all__ = ["AfterElapsed", "AfterMeasured", "NearSide", "IsobathCrossing", "Timeout",
           "SensorLost", "Shallow", "MissionTime", "Guard", "FAULTS",
           "Steer", "Finish", "SafeAbort", "Action", "guard_from_dict", "action_from_dict",
           "measure_name"]


def measure_name(source: tuple[str, str]) -> str:
    """The net variable that holds the first measured duration of step ``source``."""
    return f"duration_{source[0]}_{source[1]}"


@dataclass(frozen=True)
class AfterElapsed:
    seconds: float
    kind = "elapsed"
    urgent = True

    def to_dict(self) -> dict:
        return {"kind": self.kind, "seconds": self.seconds}


@dataclass(frozen=True)
class AfterMeasured:
    source: tuple[str, str]
    default: Optional[float] = None
    kind = "elapsed_as"
    urgent = True

    @property
    def variable(self) -> str:
        return measure_name(self.source)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "variable": self.variable, "source": list(self.source),
                "default": self.default}


@dataclass(frozen=True)
class NearSide:
    depth: float
    going: Optional[str]
    hysteresis: float
    confirm: int
    kind = "near_side"
    urgent = False

    def to_dict(self) -> dict:
        return {"kind": self.kind, "depth": self.depth, "going": self.going,
                "hysteresis": self.hysteresis, "confirm": self.confirm}


@dataclass(frozen=True)
class IsobathCrossing:
    depth: float
    going: Optional[str]
    hysteresis: float
    confirm: int
    kind = "isobath"
    urgent = False

    def to_dict(self) -> dict:
        return {"kind": self.kind, "depth": self.depth, "going": self.going,
                "hysteresis": self.hysteresis, "confirm": self.confirm}


@dataclass(frozen=True)
class Timeout:
    seconds: float
    kind = "timeout"
    urgent = True

    def to_dict(self) -> dict:
        return {"kind": self.kind, "seconds": self.seconds}


@dataclass(frozen=True)
class SensorLost:
    sensor: str  # echosounder | compass
    seconds: float
    kind = "sensor_lost"
    urgent = False

    def to_dict(self) -> dict:
        return {"kind": self.kind, "sensor": self.sensor, "seconds": self.seconds}


@dataclass(frozen=True)
class Shallow:
    depth: float
    confirm: int
    kind = "shallow"
    urgent = False

    def to_dict(self) -> dict:
        return {"kind": self.kind, "depth": self.depth, "confirm": self.confirm}


@dataclass(frozen=True)
class MissionTime:
    seconds: float
    kind = "mission_time"
    urgent = True

    def to_dict(self) -> dict:
        return {"kind": self.kind, "seconds": self.seconds}


Guard = Union[AfterElapsed, AfterMeasured, NearSide, IsobathCrossing, Timeout, SensorLost,
              Shallow, MissionTime]

#: The abort reasons a fault transition stands for (``NetTransition.fault``), besides
#: ``timeout``.
FAULTS = ("echosounder_lost", "compass_lost", "shallow", "max_duration")


def guard_from_dict(d: dict) -> Guard:
    """The guard back from its JSON form; raises ValueError on anything else."""
    kind = d.get("kind")
    try:
        if kind == "elapsed":
            return AfterElapsed(float(d["seconds"]))
        if kind == "elapsed_as":
            default = d.get("default")
            return AfterMeasured(tuple(d["source"]), None if default is None else float(default))
        if kind in ("near_side", "isobath"):
            cls = NearSide if kind == "near_side" else IsobathCrossing
            return cls(float(d["depth"]), d.get("going"), float(d["hysteresis"]),
                       int(d["confirm"]))
        if kind == "timeout":
            return Timeout(float(d["seconds"]))
        if kind == "sensor_lost":
            if d["sensor"] not in ("echosounder", "compass"):
                raise ValueError(f"unknown sensor {d['sensor']!r}")
            return SensorLost(str(d["sensor"]), float(d["seconds"]))
        if kind == "shallow":
            return Shallow(float(d["depth"]), int(d["confirm"]))
        if kind == "mission_time":
            return MissionTime(float(d["seconds"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"malformed {kind} guard: {exc}") from None
    raise ValueError(f"unknown guard kind {kind!r}")


@dataclass(frozen=True)
class Steer:
    """Hold ``heading`` (nautical degrees) at ``speed`` (m/s); ``measure`` names the net
    variable to write with the duration of the step that just ended (first time only)."""

    heading: float
    speed: float
    measure: Optional[str] = None
    kind = "steer"

    def to_dict(self) -> dict:
        d = {"kind": self.kind, "heading": self.heading, "speed": self.speed}
        if self.measure:
            d["measure"] = self.measure
        return d


@dataclass(frozen=True)
class Finish:
    """The mission is done: stop."""

    measure: Optional[str] = None
    kind = "done"

    def to_dict(self) -> dict:
        d = {"kind": self.kind, "heading": None, "speed": 0.0}
        if self.measure:
            d["measure"] = self.measure
        return d


@dataclass(frozen=True)
class SafeAbort:
    """The safe action: stop the thrusters and surface."""

    kind = "abort"

    def to_dict(self) -> dict:
        return {"kind": self.kind, "heading": None, "speed": 0.0, "surface": True}


Action = Union[Steer, Finish, SafeAbort]


def action_from_dict(d: dict) -> Action:
    kind = d.get("kind")
    if kind == "steer":
        return Steer(float(d["heading"]), float(d["speed"]), d.get("measure"))
    if kind == "done":
        return Finish(d.get("measure"))
    if kind == "abort":
        return SafeAbort()
    raise ValueError(f"unknown action kind {kind!r}")
