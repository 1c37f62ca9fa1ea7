"""The vehicle protocol: what a vehicle reports (:class:`Observation`) and what it is told
(:class:`Command`).

Every vehicle — the kinematic simulator, the Folaga over ROS1, the Riptide over MOOS —
implements :class:`Vehicle`: ``observe()`` returns the latest observation, ``command(cmd)``
applies a command. The supervisor's run loop calls the vehicle, never the other way round, so
no vehicle imports the runtime.

>>> Command(heading=90.0, speed=0.8)
Command(heading=90.0, speed=0.8, done=False, abort=False, surface=False)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Protocol, runtime_checkable

__all__ = ["Observation", "Command", "Vehicle", "depth_or_none"]


@dataclass(frozen=True)
class Observation:
    """What the vehicle knows at time ``t``.

    Attributes
    ----------
    t : float
        Seconds on the vehicle's clock (simulated time, ROS time, MOOS time).
    depth : float or None
        Water depth under the vehicle from the echosounder, metres, positive down; None (or
        NaN) when the sounder gave no reading.
    heading : float or None
        Nautical degrees (0 = North, 90 = East), when known.
    manual : bool
        The operator has taken manual control: the mission pauses.
    east, north : float or None
        Position in metres from the mission origin when something knows it (the simulator's
        truth, a GPS fix at the surface); for logs and plots only, never for decisions.
    depth_stamp, heading_stamp : float or None
        The reading's own timestamp or sequence number, when the vehicle hands the same sample
        more than once (the simulator's latest ping): a reading whose stamp is the one before
        is no new sample. None: the reading is new by the transport (the adapter hands each
        message once, a ROS message, a MOOS post). Freshness is never judged by value: a
        steady compass or a sounder over a flat bottom repeats its value and is healthy.
    """

    t: float
    depth: Optional[float] = None
    heading: Optional[float] = None
    manual: bool = False
    east: Optional[float] = None
    north: Optional[float] = None
    depth_stamp: Optional[float] = None
    heading_stamp: Optional[float] = None


@dataclass(frozen=True)
class Command:
    """What to do now: hold ``heading`` (nautical degrees) at ``speed`` (m/s).

    ``done``: the mission is over (stop); ``abort``: the safe action (stop, and ``surface``).
    ``heading`` is None when there is nothing to steer for.
    """

    heading: Optional[float]
    speed: float
    done: bool = False
    abort: bool = False
    surface: bool = False


@runtime_checkable
class Vehicle(Protocol):
    """A vehicle the supervisor can fly."""

    def observe(self) -> Observation:
        """The latest observation."""

    def command(self, command: Command) -> None:
        """Apply a command (until the next one)."""


def depth_or_none(value) -> Optional[float]:
    """A usable depth reading, or None for a missing one (None, NaN, inf, negative)."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(v) or v < 0:
        return None
    return v
