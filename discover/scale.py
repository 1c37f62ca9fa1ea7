"""The survey's scale: every tolerance and filter of discovery in cells and in survey extents.

A discovery must find the same cycles on a 500 m lake and on a 100 km ocean basin of the same
shape: nothing may be a fixed number of metres or seconds. :class:`SurveyScale` holds the two
lengths everything is measured by,

- the *cell*: the grid's node spacing (what the survey can tell apart), and
- the *extent*: the longer side of the box holding the survey's known nodes,

and derives from them every default the user did not give in metres. The extent decides
on any real survey (its cell only sets a floor, a couple of cells, below which nothing the
grid shows is trustworthy), so that one survey read from formats of different resolutions (a
grid, its points triangulated finer) is filtered alike:

===================  ============================================  ==========================
what                 default                                       bundled lake (2 m, 1.3 km)
===================  ============================================  ==========================
shortest side        ``max(2 cells, 1 % of the extent)``           13 m
distance of cycles   ``max(2 cells, 2 % of the extent)``           26 m
capture radius       ``max(1 cell, 5 % of its shortest side)``     per cycle
capture searched to  ``min(half the shortest side, 20 % extent)``  260 m at most
sensor swath         ``max(2 cells, extent / 65)``                 20 m
transition length    the extent                                    1.3 km
settled spread       ``max(5 m, 2.5 cells)``                       5 m
longest lap          ``4 x the box's perimeter / speed``           17,600 s at 1 m/s
flight's time step   ``max(0.1 s, cell / 20 / speed)``             0.1 s
===================  ============================================  ==========================

The fixed-point tolerance (``|G(s) - s|`` at most 5 % of a start spacing, itself at least a
cell) and the bisection are in cells already (:func:`discover.cycles.fixed_points`); the lap
factor has no unit. The few metres that stay metres are the vehicle's, not the survey's: its
turn (about 6 m at 1 m/s and 10 deg/s) and its echosounder's noise, which the settled spread
never goes below.

Examples
--------
>>> s = SurveyScale(cell=2.0, extent=1300.0, perimeter=4400.0)
>>> round(s.min_side, 1), round(s.min_distance, 1), round(s.min_capture, 2), round(s.swath, 1)
(13.0, 26.0, 13.0, 20.0)
>>> s10 = SurveyScale(cell=20.0, extent=13000.0, perimeter=44000.0)
>>> round(s10.min_side / s.min_side, 6), round(s10.max_lap(1.0) / s.max_lap(1.0), 6)
(10.0, 10.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SurveyScale"]


@dataclass(frozen=True)
class SurveyScale:
    """The cell and extent of a survey, and the defaults they give (metres, seconds).

    Attributes
    ----------
    cell : float
        The grid's node spacing (the smaller of its two).
    extent : float
        The longer side of the box of the survey's known nodes.
    perimeter : float
        That box's perimeter.
    """

    cell: float
    extent: float
    perimeter: float

    @classmethod
    def of(cls, grid) -> "SurveyScale":
        """The scale of a :class:`discover.lapmap.Grid` (or a Bathymetry): its known nodes."""
        x = np.asarray(grid.x, dtype=float)
        y = np.asarray(grid.y, dtype=float)
        z = np.asarray(grid.z if hasattr(grid, "z") else grid.depths, dtype=float)
        known = np.isfinite(z)
        cell = float(min(x[1] - x[0], y[1] - y[0]))
        if known.any():
            cols = np.nonzero(known.any(axis=0))[0]
            rows = np.nonzero(known.any(axis=1))[0]
            width = float(x[cols[-1]] - x[cols[0]])
            height = float(y[rows[-1]] - y[rows[0]])
        else:
            width = height = 0.0
        width, height = max(width, cell), max(height, cell)
        return cls(cell, max(width, height), 2.0 * (width + height))

    @property
    def min_side(self) -> float:
        """Shortest leg a kept cycle may have."""
        return max(2.0 * self.cell, 0.01 * self.extent)

    @property
    def min_distance(self) -> float:
        """Hausdorff distance under which a cycle is dropped for a better one."""
        return max(2.0 * self.cell, 0.02 * self.extent)

    @property
    def min_capture(self) -> float:
        """A survey-wide capture radius (reported; the search's default floor is per cycle,
        :func:`discover.search.capture_floor`)."""
        return max(self.cell, 0.01 * self.extent)

    @property
    def max_capture(self) -> float:
        """Largest capture radius measured (a radius equal to it means "at least")."""
        return 0.2 * self.extent

    @property
    def swath(self) -> float:
        """A sensor's swath when none is given: its footprint is a visible band."""
        return max(2.0 * self.cell, self.extent / 65.0)

    @property
    def transition_length(self) -> float:
        """Longest open-loop transition tried between two cycles."""
        return self.extent

    @property
    def settled_spread(self) -> float:
        """A flown cycle whose last lap spreads less than this has settled."""
        return max(5.0, 2.5 * self.cell)

    def max_lap(self, speed: float) -> float:
        """Seconds of the longest acceptable lap at ``speed`` m/s when no mission says."""
        return 4.0 * self.perimeter / float(speed)

    def flight_step(self, speed: float) -> float:
        """The simulator's time step for flying a cycle: a twentieth of a cell per step
        (0.1 s on the lake, 0.1 s at least). On an ocean grid of 500 m cells that is 25 s,
        next to which the vehicle's turns (seconds, metres) are instant; the flight's mission
        then allows a few steps without a sounding (:meth:`sensor_timeout`)."""
        return max(0.1, self.cell / (20.0 * float(speed)))

    def sensor_timeout(self, speed: float) -> float:
        """The flight mission's ``safety.sensor_timeout``: 5 s, or 3 flight steps if longer."""
        return max(5.0, 3.0 * self.flight_step(speed))
