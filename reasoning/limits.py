"""The bounds of every number a mission or a query brings in, and of the plans made from them.

Each number is checked where it enters (:mod:`reasoning.loader` for mission files,
:mod:`reasoning.query` for lap counts, :mod:`reasoning.planner` for plan sizes), so that no
sum the reasoning makes can overflow a float: a step lasts at most :data:`MAX_SECONDS`
(about 31.7 years), so a route of a million steps stays below 1e15 s, and a plan is at
most ``max_steps`` steps long (:data:`DEFAULT_MAX_STEPS` unless the caller says otherwise).
A number out of its range is a mission error (exit code 2) with the file and the line, never
an overflow found later.

Examples
--------
>>> MAX_SECONDS, MAX_COORDINATE, MIN_SPEED
(1000000000.0, 10000000.0, 0.001)
>>> max_route_seconds(10**6) < 1e16
True
"""

from __future__ import annotations

__all__ = ["MAX_SECONDS", "MIN_SECONDS", "MAX_COORDINATE", "MIN_SPEED", "MAX_SPEED", "MAX_ISOBATH",
           "MAX_TIMEOUT_FACTOR", "MAX_HYSTERESIS", "MAX_CONFIRM", "MAX_LAP_FACTOR", "MAX_LAPS",
           "MAX_HEADING_ERROR", "MAX_SPEED_ERROR", "MAX_CURRENT", "MAX_DEPTH_ERROR",
           "DEFAULT_MAX_STEPS", "max_route_seconds"]

MAX_SECONDS = 1e9  # any duration: cost, elapsed, default, timeout, sensor_timeout, max_duration
MIN_SECONDS = 1e-3  # a duration that must be positive (all but cost) is at least this
MAX_COORDINATE = 1e7  # |east| and |north| in metres: 10,000 km from the origin
MIN_SPEED = 1e-3  # m/s; slower, a 100 m leg would last more than a day
MAX_SPEED = 100.0  # m/s
MAX_ISOBATH = 11_000.0  # metres: the deepest ocean trench
MAX_TIMEOUT_FACTOR = 1000.0
MAX_HYSTERESIS = 100.0  # metres
MAX_CONFIRM = 10_000  # samples
MAX_LAP_FACTOR = 1000.0
MAX_LAPS = 1000  # laps of one loop or survey goal
# safety: errors (the proof in the world): beyond these a proof would say nothing useful
MAX_HEADING_ERROR = 90.0  # degrees either way: wider, the vehicle may go backwards
MAX_SPEED_ERROR = 0.9  # fraction of the cruise speed either way: the vehicle keeps way on
MAX_CURRENT = MAX_SPEED  # m/s
MAX_DEPTH_ERROR = MAX_ISOBATH  # metres
DEFAULT_MAX_STEPS = 100_000  # steps of one plan, unless the caller sets its own limit


def max_route_seconds(steps: int) -> float:
    """An upper bound of the cost of any route of ``steps`` steps."""
    return steps * MAX_SECONDS
