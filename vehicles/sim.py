"""The kinematic simulator: a unicycle with a turn-rate limit over a seabed, with current drift
and an imperfect echosounder.

:class:`KinematicSim` implements the vehicle protocol (:class:`~vehicles.protocol.Vehicle`):
``observe()`` returns what the vehicle knows now, ``command(cmd)`` sets what it steers for, and
``step()`` / ``advance(seconds)`` move simulated time on by a fixed step ``dt``. The supervisor's
run loop drives it exactly as it drives a real vehicle.

==============  =========================================================================
Quantity        Convention
==============  =========================================================================
position        ``east``, ``north`` in metres from the mission origin (x = east, y = north)
heading         nautical degrees in [0, 360): 0 = North, 90 = East, increasing to starboard
motion          ``d east/dt = v sin(psi) + current_east``, ``d north/dt = v cos(psi) +
                current_north``
speed           m/s through the water; first-order response to the commanded speed
                (time constant ``profile.speed_time_constant``)
steering        toward the commanded heading the shortest way round, at most
                ``profile.max_turn_rate`` deg/s (an error of exactly 180 deg turns to port)
depth           water depth under the vehicle (the seabed's ``depth(east, north)``, metres,
                positive down) as the echosounder reads it
==============  =========================================================================

The seabed is any object with a ``depth(east, north) -> float`` method (duck typing: the
bathymetry grid of :mod:`bathymetry`, or a plane in the tests). A depth that is None or
NaN (off the grid, not surveyed) reads as "no bottom found" (None), and so does a negative one.
A depth <= 0 is land: a vehicle whose true position is on land at a ping is *grounded*
(:attr:`SimVehicle.grounded`, :attr:`SimVehicle.grounded_at`): it stops there and moves no
more (checked at every ping, so within one ping period of travel; every step when the sounder
never pings). Off the grid is unknown water, never grounding.

Faults (:mod:`vehicles.faults`, ``faults=`` of :class:`SimVehicle`) are scheduled on the true
simulated time: ``echosounder`` (pings give None), ``freeze`` (pings repeat the last reading
before the fault), ``compass`` (``observe().heading`` is None), ``clock`` (``observe().t``
jumps by S s and stays jumped, or stops; the simulation itself, :attr:`SimVehicle.t`, runs
on), ``echosounder-bias`` (readings B m deeper than the truth, clamped at 0) and
``compass-bias`` (the compass reads D degrees more; the vehicle steers on it, so it heads D
degrees less than commanded). A faulted
ping still draws its random numbers, so that the run after a fault ends is the fault-free one.

The echosounder (:class:`Echosounder`) pings at ``sounder_rate`` Hz, at ``t = k / rate``
(quantised to the step grid; at most one ping a step, so the effective rate is
``min(rate, 1/dt)``). Each ping has a sequence number, ``Observation.depth_stamp``, so that
the latest ping seen again is no new sample while a new one is, whatever its value. Each ping returns the true depth plus Gaussian noise (``depth_sigma``), or
None with probability ``dropout``, or with probability ``spike`` a spike: an offset of random
sign and magnitude uniform in [``spike_size``/2, ``spike_size``] (clamped at 0 m: a spike
cannot read above the surface). ``observe()`` always returns the *latest* ping, so between pings
the same value is seen again; :attr:`SimVehicle.ping_t` says when it was taken and
:attr:`SimVehicle.pings` how many there have been, for whoever needs to tell a fresh sample.

Every random number comes from one seeded :class:`numpy.random.Generator`, split into
independent streams (echosounder, compass), and is drawn in blocks: the same seed and the same
sequence of calls give the same run, bit for bit, and a simulation step makes no numpy call.

Examples
--------
>>> class Plane:                        # a seabed sloping down to the east: 2 m + 1 cm/m
...     def depth(self, east, north):
...         return 2.0 + 0.01 * east
>>> sim = KinematicSim(Plane(), heading=90.0)
>>> sim.command(Command(heading=90.0, speed=1.0))
>>> obs = sim.advance(60.0)
>>> round(obs.t, 6), round(obs.east, 1), round(obs.north, 6), round(obs.depth, 2)
(60.0, 55.0, 0.0, 2.55)
>>> sim.command(Command(heading=None, speed=0.0, done=True))
>>> round(sim.advance(60.0).east)       # the thrust stops; the vehicle coasts to a halt
60
>>> len(sim.trajectory)                 # one record a step, plus the initial state
1201
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass
from typing import Any, Optional, Protocol, Sequence, Tuple, Union

import numpy as np

from vehicles.faults import Fault, parse_fault
from vehicles.protocol import Command, Observation

__all__ = [
    "Seabed",
    "VehicleProfile",
    "FOLAGA",
    "RIPTIDE",
    "Echosounder",
    "Trajectory",
    "SimVehicle",
    "KinematicSim",
    "make_rng",
]

_RAD = math.pi / 180.0
_EPS_T = 1e-9  # seconds: tolerance when comparing a step's time with a ping's time

Seed = Union[None, int, np.random.Generator, np.random.SeedSequence]


class Seabed(Protocol):
    """Anything with a water depth at a point (metres, positive down)."""

    def depth(self, east: float, north: float) -> float:
        """Water depth at (east, north), metres."""


@dataclass(frozen=True)
class VehicleProfile:
    """What the kinematic simulator needs to know of a vehicle type.

    Attributes
    ----------
    name : str
    max_turn_rate : float
        Largest yaw rate, deg/s.
    speed_time_constant : float
        Time constant of the first-order response of the speed to a new command, s (0 for an
        instant change).
    echosounder_rate : float
        Pings per second, Hz.
    """

    name: str
    max_turn_rate: float
    speed_time_constant: float
    echosounder_rate: float

    def __post_init__(self):
        if not (math.isfinite(self.max_turn_rate) and self.max_turn_rate > 0):
            raise ValueError(f"max_turn_rate must be > 0 deg/s, not {self.max_turn_rate!r}")
        if not (math.isfinite(self.speed_time_constant) and self.speed_time_constant >= 0):
            raise ValueError(
                f"speed_time_constant must be >= 0 s, not {self.speed_time_constant!r}")
        if not (math.isfinite(self.echosounder_rate) and self.echosounder_rate >= 0):
            raise ValueError(f"echosounder_rate must be >= 0 Hz, not {self.echosounder_rate!r}")


# The report gives no figures for these (its identified coefficients are only shown as plots),
# so they are plausible values, not measurements; see each comment.
#
# Folaga (Kopadia/Graal Tech, about 2 m, 30 kg, steered by four side pumps, able to turn on the
# spot): cruise 0.8 m/s in the Ty Colo mission, top speed about 1 m/s (2 knots, the maker's
# figure). max_turn_rate and speed_time_constant are those of the default coefficients of the
# dynamic model in vehicles.folaga_model (sqrt(p5/p6) = 10 deg/s; 1/sqrt(p1*p2) = 5 s), so that
# the kinematic sim with this profile is the simplified Folaga. The echosounder is a USB sounder
# read by the Raspberry Pi, "frequent enough to estimate the position" (report 3.2.2.3): 5 Hz.
FOLAGA = VehicleProfile(name="folaga", max_turn_rate=10.0, speed_time_constant=5.0,
                        echosounder_rate=5.0)
# Riptide micro-UUV (about 1 m, 10 kg, a propeller and three fins at 120 deg, 0.5-2.5 m/s per
# the maker): a light torpedo turns faster and settles its speed sooner than the Folaga (a turn
# radius of about 5 m at 1.3 m/s is 15 deg/s); it reads water depth as NAV_DEPTH + NAV_ALTITUDE
# from its altimeter, assumed at 2 Hz. Its fins need way on: the constant rate limit here is an
# approximation of eq. 3.4, where the yaw rate is proportional to the speed.
RIPTIDE = VehicleProfile(name="riptide", max_turn_rate=15.0, speed_time_constant=2.0,
                         echosounder_rate=2.0)


def make_rng(seed: Seed = 0) -> np.random.Generator:
    """A :class:`numpy.random.Generator` from a seed, a SeedSequence or a Generator (as is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def _child(rng: np.random.Generator) -> np.random.Generator:
    # An independent stream, fixed by the parent's state: streams do not interleave, so adding
    # draws to one (a compass read more often) leaves the others unchanged.
    return np.random.default_rng(int(rng.integers(0, 2**63 - 1)))


class _Normals:
    """Standard normal numbers drawn from ``rng`` in blocks, handed out one at a time."""

    __slots__ = ("_rng", "_block", "_buf", "_i")

    def __init__(self, rng: np.random.Generator, block: int = 1024):
        self._rng = rng
        self._block = block
        self._buf: list = []
        self._i = 0

    def next(self) -> float:
        i = self._i
        if i >= len(self._buf):
            self._buf = self._rng.standard_normal(self._block).tolist()
            i = 0
        self._i = i + 1
        return self._buf[i]


class Echosounder:
    """A single-beam echosounder over a seabed: true depth, noise, dropouts and spikes.

    Parameters
    ----------
    seabed : object with ``depth(east, north) -> float``
    rate : float
        Pings per second (Hz); 0 for a sounder that never answers.
    sigma : float
        Standard deviation of the Gaussian noise on each reading, m.
    dropout : float
        Probability that a ping returns nothing (None).
    spike : float
        Probability that a ping is a spike (a wrong echo: fish, bubbles, a second echo).
    spike_size : float
        Largest spike offset, m; a spike is off by a magnitude uniform in
        [spike_size / 2, spike_size], of random sign.
    rng : numpy.random.Generator, int or None
    block : int
        How many pings' worth of random numbers to draw at once.

    Every ping draws the same four numbers whatever its outcome, so the noise of ping ``k``
    does not depend on the outcomes before it.

    >>> class Flat:
    ...     def depth(self, east, north): return 10.0
    >>> sounder = Echosounder(Flat(), rate=5.0, sigma=0.0)
    >>> sounder.ping(0.0, 0.0), sounder.period, sounder.pings
    (10.0, 0.2, 1)
    """

    __slots__ = ("seabed", "rate", "period", "sigma", "dropout", "spike", "spike_size",
                 "pings", "dropouts", "spikes", "no_bottom", "seabed_depth",
                 "_rng", "_block", "_drop", "_spk", "_noise", "_mag", "_i")

    def __init__(self, seabed: Seabed, *, rate: float = 5.0, sigma: float = 0.0,
                 dropout: float = 0.0, spike: float = 0.0, spike_size: float = 5.0,
                 rng: Seed = 0, block: int = 1024):
        if not callable(getattr(seabed, "depth", None)):
            raise TypeError(f"seabed must have a depth(east, north) method, "
                            f"not {type(seabed).__name__}")
        _check_nonneg("rate", rate)
        _check_nonneg("sigma", sigma)
        _check_probability("dropout", dropout)
        _check_probability("spike", spike)
        _check_nonneg("spike_size", spike_size)
        if not (isinstance(block, int) and block > 0):
            raise ValueError(f"block must be a positive integer, not {block!r}")
        self.seabed = seabed
        self.rate = float(rate)
        self.period = 1.0 / self.rate if self.rate > 0 else math.inf
        self.sigma = float(sigma)
        self.dropout = float(dropout)
        self.spike = float(spike)
        self.spike_size = float(spike_size)
        self.pings = 0       # readings asked for
        self.dropouts = 0    # of which returned None by a dropout
        self.spikes = 0      # of which were spikes
        self.no_bottom = 0   # of which found no seabed (None, NaN or negative depth)
        self.seabed_depth = math.nan  # the true depth at the last ping (NaN: unknown)
        self._rng = make_rng(rng)
        self._block = block
        self._drop: list = []
        self._spk: list = []
        self._noise: list = []
        self._mag: list = []
        self._i = 0

    def _refill(self) -> None:
        n, rng = self._block, self._rng
        self._drop = rng.random(n).tolist()
        self._spk = rng.random(n).tolist()
        self._noise = rng.standard_normal(n).tolist()
        self._mag = (2.0 * rng.random(n) - 1.0).tolist()
        self._i = 0

    def ping(self, east: float, north: float) -> Optional[float]:
        """One reading at (east, north): metres, or None (dropout, or no bottom found)."""
        i = self._i
        if i >= len(self._drop):
            self._refill()
            i = 0
        self._i = i + 1
        self.pings += 1
        depth = self.seabed.depth(east, north)
        if depth is None or not (depth >= 0.0) or depth == math.inf:   # None, NaN, < 0, inf
            self.seabed_depth = math.nan if depth is None else depth
            self.no_bottom += 1
            return None
        self.seabed_depth = depth
        if self._drop[i] < self.dropout:
            self.dropouts += 1
            return None
        value = depth + self.sigma * self._noise[i]
        if self._spk[i] < self.spike:
            self.spikes += 1
            m = self._mag[i]
            offset = self.spike_size * (0.5 + 0.5 * abs(m))
            value += offset if m >= 0.0 else -offset
        return value if value > 0.0 else 0.0


class Trajectory:
    """The simulator's record: one row per recorded step, in columns of ``array('d')``.

    Columns ``t`` (s), ``east``, ``north`` (m, true position), ``heading`` (deg, true) and
    ``depth`` (m, the latest echosounder reading, NaN when it was None).
    """

    __slots__ = ("t", "east", "north", "heading", "depth")

    def __init__(self):
        self.t = array("d")
        self.east = array("d")
        self.north = array("d")
        self.heading = array("d")
        self.depth = array("d")

    def append(self, t: float, east: float, north: float, heading: float,
               depth: Optional[float]) -> None:
        self.t.append(t)
        self.east.append(east)
        self.north.append(north)
        self.heading.append(heading)
        self.depth.append(math.nan if depth is None else depth)

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        if not self.t:
            return "Trajectory(empty)"
        return f"Trajectory({len(self.t)} rows, t {self.t[0]:g}..{self.t[-1]:g} s)"

    def as_arrays(self) -> dict:
        """The columns as numpy arrays (copies), keyed by column name."""
        return {name: np.array(getattr(self, name)) for name in self.__slots__}


def _check_nonneg(name: str, value: Any) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, not {value!r}")


def _check_probability(name: str, value: Any) -> None:
    if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
        raise ValueError(f"{name} must be a probability in [0, 1], not {value!r}")


class SimVehicle:
    """What every simulated vehicle shares: the clock, the true position and heading, the
    current, the echosounder, the compass noise, the commands and the trajectory.

    Subclasses provide ``step()`` (move the state on by ``dt``, then call :meth:`_tick`) and
    :meth:`_apply` (take a new command). Not meant to be used on its own.

    Parameters
    ----------
    seabed : object with ``depth(east, north) -> float``
    dt : float
        Simulation step, s.
    east, north : float
        Initial position, m.
    heading : float
        Initial heading, nautical degrees.
    current : (float, float)
        Constant current (east, north), m/s, added to the motion.
    sounder_rate : float
        Echosounder pings per second, Hz.
    depth_sigma, dropout, spike, spike_size :
        The echosounder's imperfections (see :class:`Echosounder`).
    compass_sigma : float
        Standard deviation of the Gaussian noise on the reported heading, deg.
    seed : int, numpy.random.SeedSequence, numpy.random.Generator or None
        Source of every random number; the same seed gives the same run.
    record_every : int
        Append to :attr:`trajectory` every this many steps (and at t = 0); 0 records nothing.
    faults : sequence of Fault or str
        Faults to inject (:mod:`vehicles.faults`; text is parsed with
        :func:`~vehicles.faults.parse_fault`).

    Attributes
    ----------
    grounded : bool
        The vehicle reached land (the seabed's depth <= 0 at its true position) and is stuck.
    grounded_at : dict or None
        ``t`` (true simulated time), ``east``, ``north``, ``depth`` where it grounded.

    Raises
    ------
    ValueError
        A bad option (``FaultError``, a ValueError, for a bad fault).
    """

    def __init__(self, seabed: Seabed, *, dt: float = 0.1, east: float = 0.0,
                 north: float = 0.0, heading: float = 0.0,
                 current: Tuple[float, float] = (0.0, 0.0), sounder_rate: float = 5.0,
                 depth_sigma: float = 0.0, dropout: float = 0.0, spike: float = 0.0,
                 spike_size: float = 5.0, compass_sigma: float = 0.0, seed: Seed = 0,
                 record_every: int = 1, faults: Sequence[Union[Fault, str]] = ()):
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0 s, not {dt!r}")
        for name, value in (("east", east), ("north", north), ("heading", heading)):
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number, not {value!r}")
        try:
            ce, cn = (float(c) for c in current)
        except (TypeError, ValueError):
            raise ValueError(f"current must be a pair (east, north) in m/s, not {current!r}")
        if not (math.isfinite(ce) and math.isfinite(cn)):
            raise ValueError(f"current must be finite, not {current!r}")
        _check_nonneg("compass_sigma", compass_sigma)
        if not (isinstance(record_every, int) and record_every >= 0):
            raise ValueError(f"record_every must be an integer >= 0, not {record_every!r}")
        if isinstance(faults, (str, Fault)):
            faults = (faults,)
        self.faults: Tuple[Fault, ...] = tuple(
            parse_fault(f) if isinstance(f, str) else f for f in faults)
        for f in self.faults:
            if not isinstance(f, Fault):
                raise TypeError(f"faults must be Fault or text, not {type(f).__name__}")
        # (start, end) per kind; clock jumps in time order
        self._sounder_faults = tuple((f.at - _EPS_T, f.end - _EPS_T, f.kind == "freeze")
                                     for f in self.faults if f.kind in ("echosounder", "freeze"))
        self._compass_faults = tuple((f.at - _EPS_T, f.end - _EPS_T)
                                     for f in self.faults if f.kind == "compass")
        self._clock_jumps = tuple(sorted(((f.at - _EPS_T, f.jump)  # jump None: it stops
                                          for f in self.faults if f.kind == "clock"),
                                         key=lambda j: j[0]))
        self._sounder_biases = tuple((f.at - _EPS_T, f.bias) for f in self.faults
                                     if f.kind == "echosounder-bias")
        self._compass_biases = tuple((f.at - _EPS_T, f.bias) for f in self.faults
                                     if f.kind == "compass-bias")
        self._last_reading: Optional[float] = None   # the last true (unfaulted) reading
        self.grounded = False
        self.grounded_at: Optional[dict] = None

        rng = make_rng(seed)
        self.sounder = Echosounder(seabed, rate=sounder_rate, sigma=depth_sigma,
                                   dropout=dropout, spike=spike, spike_size=spike_size,
                                   rng=_child(rng))
        self._compass_noise = _Normals(_child(rng))
        self.compass_sigma = float(compass_sigma)

        self._dt = float(dt)
        self._k = 0                      # steps taken; t = k * dt, with no accumulated drift
        self._t = 0.0
        self._x = float(east)
        self._y = float(north)
        self._psi = float(heading) % 360.0
        self._ce, self._cn = ce, cn

        self.manual = False              # set True to play an operator taking control
        self.stopped = False             # the last command was done or abort
        self.stopped_at: Optional[float] = None  # when it was told to stop
        self.aborted = False
        self.surfaced = False
        self.surfaced_at: Optional[float] = None
        self.last_command: Optional[Command] = None

        self.trajectory = Trajectory()
        self._record_every = record_every
        self._record_count = 0
        tr = self.trajectory
        self._rec = (tr.t.append, tr.east.append, tr.north.append, tr.heading.append,
                     tr.depth.append)

        self._depth: Optional[float] = None   # latest echosounder reading
        self.ping_t: Optional[float] = None   # when it was taken
        self._ping_seq = 0                    # its sequence number (Observation.depth_stamp)
        self._ping_k = 0                      # pings taken; ping k is due at k * period
        self._next_ping = math.inf
        self._mute = self.sounder.rate == 0
        self._ping(0.0)
        if record_every:
            self._record()

    # -- the protocol ---------------------------------------------------------------------

    def compass_silent(self) -> bool:
        """Whether a compass fault silences the compass now (true simulated time)."""
        t = self._t
        for a, b in self._compass_faults:
            if a <= t < b:
                return True
        return False

    def observe(self) -> Observation:
        """What the vehicle knows now: time on its clock, the latest echosounder reading, the
        compass heading (true heading plus ``compass_sigma`` noise; None under a compass
        fault), the manual flag and the true position (for logs)."""
        heading = None if self.compass_silent() else self._heading_reading()
        t = self._t
        return Observation(t=self.clock if self._clock_jumps else t, depth=self._depth,
                           heading=heading, manual=self.manual, east=self._x, north=self._y,
                           depth_stamp=self._ping_seq, heading_stamp=self._heading_stamp())

    def command(self, command: Command) -> None:
        """Steer for ``command`` until the next one.

        ``done`` or ``abort`` stops the thrust (the speed decays to 0; the vehicle still drifts
        with the current); ``abort`` with ``surface`` also records that the vehicle surfaced
        (:attr:`surfaced`, :attr:`surfaced_at`). A later ordinary command starts it again.
        ``heading=None`` holds no heading: the vehicle goes on as it heads.

        Raises
        ------
        ValueError
            A heading or speed that is not a finite number, or a negative speed.
        """
        heading = command.heading
        if heading is not None and not (isinstance(heading, (int, float))
                                        and math.isfinite(heading)):
            raise ValueError(f"heading must be a finite number of degrees or None, "
                             f"not {heading!r}")
        stop = bool(command.done or command.abort)
        if not stop and not (isinstance(command.speed, (int, float))
                             and math.isfinite(command.speed) and command.speed >= 0):
            raise ValueError(f"speed must be a finite number >= 0 m/s, not {command.speed!r}")
        self.last_command = command
        if stop and not self.stopped:
            self.stopped_at = self._t
        elif not stop:
            self.stopped_at = None
        self.stopped = stop
        if command.abort:
            self.aborted = True
            if command.surface and not self.surfaced:
                self.surfaced = True
                self.surfaced_at = self._t
        if stop:
            self._apply(None, 0.0)
        else:
            self._apply(None if heading is None else float(heading) % 360.0,
                        float(command.speed))

    #: Seconds from the stop to the surface (positive buoyancy, no thrust): neither model has
    #: a vertical axis, so the ascent is this delay.
    ascent_time = 10.0
    #: Speed through the water, m/s, below which a stopped vehicle is at rest (it drifts with
    #: the current, at the surface, waiting to be picked up).
    rest_speed = 0.05

    def at_rest(self) -> bool:
        """Whether a stopped vehicle has surfaced and lost its way (or is aground)."""
        if self.grounded:
            return True
        if not self.stopped or self.stopped_at is None:
            return False
        return (self._t - self.stopped_at >= self.ascent_time - _EPS_T
                and abs(getattr(self, "_v", 0.0)) < self.rest_speed)

    # -- time -----------------------------------------------------------------------------

    def step(self) -> None:  # pragma: no cover - every subclass has its own
        raise NotImplementedError

    def advance(self, seconds: float) -> Observation:
        """Take as many steps as cover ``seconds`` (rounded up to whole steps); return the
        observation at the end."""
        if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"seconds must be a finite number >= 0, not {seconds!r}")
        step = self.step
        for _ in range(max(0, math.ceil(seconds / self._dt - 1e-9))):
            step()
        return self.observe()

    # -- state, read only -----------------------------------------------------------------

    @property
    def dt(self) -> float:
        """Simulation step, s."""
        return self._dt

    @property
    def t(self) -> float:
        """Simulated time, s (the truth: a clock fault does not move it)."""
        return self._t

    @property
    def clock(self) -> float:
        """The vehicle's clock, s: :attr:`t` plus the clock faults' jumps so far."""
        t = self._t
        offset = 0.0
        for at, s in self._clock_jumps:
            if t < at:
                break
            if s is None:          # stopped: it reads what it read then, for ever
                return at + _EPS_T + offset
            offset += s
        return t + offset

    def compass_bias(self) -> float:
        """What a ``compass-bias`` fault adds to the compass now, degrees (0: none)."""
        t = self._t
        return sum(b for at, b in self._compass_biases if t >= at)

    @property
    def east(self) -> float:
        """True position east of the origin, m."""
        return self._x

    @property
    def north(self) -> float:
        """True position north of the origin, m."""
        return self._y

    @property
    def heading(self) -> float:
        """True heading, nautical degrees in [0, 360)."""
        return self._psi

    @property
    def depth(self) -> Optional[float]:
        """The latest echosounder reading, m (None: dropout or no bottom)."""
        return self._depth

    @property
    def pings(self) -> int:
        """Echosounder readings taken so far."""
        return self.sounder.pings

    @property
    def current(self) -> Tuple[float, float]:
        """The current (east, north), m/s."""
        return (self._ce, self._cn)

    # -- for subclasses -------------------------------------------------------------------

    def _apply(self, heading: Optional[float], speed: float) -> None:  # pragma: no cover
        raise NotImplementedError

    def _heading_reading(self) -> float:
        """The heading ``observe()`` reports."""
        return self._compass_heading()

    def _heading_stamp(self) -> Optional[int]:
        """The compass reading's sequence number (None: each ``observe()`` reads anew)."""
        return None

    def _compass_heading(self) -> float:
        """A compass reading now: the true heading plus noise (plus a ``compass-bias``)."""
        psi = self._psi
        if self._compass_biases:
            psi = (psi + self.compass_bias()) % 360.0
        if self.compass_sigma == 0.0:
            return psi
        return (psi + self.compass_sigma * self._compass_noise.next()) % 360.0

    def _ping(self, t: float) -> None:
        if self._mute:  # a sounder that never answers: look for land at every step instead
            d = self.sounder.seabed.depth(self._x, self._y)
            self.sounder.seabed_depth = d = math.nan if d is None else d
            if d <= 0.0:
                self._ground(t)
            self._next_ping = t + 0.5 * self._dt
            return
        reading = self.sounder.ping(self._x, self._y)
        if self.sounder.seabed_depth <= 0.0:        # land (NaN, off the grid, is not)
            self._ground(t)
        if self._sounder_biases and reading is not None:
            bias = sum(b for at, b in self._sounder_biases if t >= at)
            reading = max(0.0, reading + bias) if bias else reading
        self._ping_seq += 1
        if self._sounder_faults:
            self._faulty_ping(t, reading)
        else:
            self._depth = reading
            self.ping_t = t
        k = self._ping_k + 1
        period = self.sounder.period
        # At most one ping a step: skip the ones a too-long step has missed.
        while k * period <= t + _EPS_T:
            k += 1
        self._ping_k = k
        self._next_ping = k * period - _EPS_T

    def _faulty_ping(self, t: float, reading: Optional[float]) -> None:
        dead = frozen = False
        for a, b, freeze in self._sounder_faults:
            if a <= t < b:
                if freeze:
                    frozen = True
                else:
                    dead = True
        if dead:                     # no reading at all: the depth is missing, no new sample
            self._depth = None
        elif frozen:                 # a new sample, with the last true value again
            self._depth = self._last_reading
            self.ping_t = t
        else:
            self._depth = reading
            self.ping_t = t
            if reading is not None:
                self._last_reading = reading

    def _ground(self, t: float) -> None:
        """The vehicle is on land: it stays there (see :meth:`_pin`)."""
        if not self.grounded:
            self.grounded = True
            self.grounded_at = {"t": t, "east": self._x, "north": self._y,
                                "depth": self.sounder.seabed_depth}
        self._pin()

    def _pin(self) -> None:
        """Hold a grounded vehicle where it grounded, at rest."""
        at = self.grounded_at
        self._x, self._y = at["east"], at["north"]
        if hasattr(self, "_v"):
            self._v = 0.0
        if hasattr(self, "_r"):
            self._r = 0.0

    def _record(self) -> None:
        rt, re, rn, rh, rd = self._rec
        rt(self._t)
        re(self._x)
        rn(self._y)
        rh(self._psi)
        d = self._depth
        rd(math.nan if d is None else d)

    def _tick(self) -> None:
        """End of a step: advance the clock, ping when due, record when due."""
        k = self._k + 1
        self._k = k
        t = self._t = k * self._dt
        if self.grounded:
            self._pin()
        if t >= self._next_ping:
            self._ping(t)
        if self._record_every:
            c = self._record_count + 1
            if c >= self._record_every:
                c = 0
                self._record()
            self._record_count = c


class KinematicSim(SimVehicle):
    """A unicycle vehicle: heading rate-limited toward the commanded heading, speed with a
    first-order response, plus a constant current.

    Parameters
    ----------
    seabed : object with ``depth(east, north) -> float``
    profile : VehicleProfile
        Turn-rate limit, speed time constant and echosounder rate (default :data:`FOLAGA`).
    speed : float
        Initial speed through the water, m/s (default at rest).
    sounder_rate : float or None
        Overrides ``profile.echosounder_rate``.
    **options :
        Everything else of :class:`SimVehicle`: ``dt``, ``east``, ``north``, ``heading``,
        ``current``, ``depth_sigma``, ``dropout``, ``spike``, ``spike_size``,
        ``compass_sigma``, ``seed``, ``record_every``, ``faults``.

    A step costs a few microseconds of pure-Python arithmetic (no numpy), plus the seabed
    lookup when the echosounder pings.
    """

    def __init__(self, seabed: Seabed, *, profile: VehicleProfile = FOLAGA, speed: float = 0.0,
                 sounder_rate: Optional[float] = None, **options):
        if not isinstance(profile, VehicleProfile):
            raise TypeError(f"profile must be a VehicleProfile, not {type(profile).__name__}")
        _check_nonneg("speed", speed)
        super().__init__(seabed, sounder_rate=(profile.echosounder_rate if sounder_rate is None
                                               else sounder_rate), **options)
        self.profile = profile
        self._v = float(speed)
        self._v_target = float(speed)
        self._target: Optional[float] = None
        self._steer = False
        self._max_turn = profile.max_turn_rate * self._dt          # deg per step
        tau = profile.speed_time_constant
        # Exact discretisation of dv/dt = (v_target - v) / tau over one step.
        self._alpha = 1.0 if tau == 0 else -math.expm1(-self._dt / tau)

    def __repr__(self) -> str:
        return (f"KinematicSim({self.profile.name}, t={self._t:g} s, east={self._x:.1f} m, "
                f"north={self._y:.1f} m, heading={self._psi:.1f} deg, speed={self._v:.2f} m/s)")

    @property
    def speed(self) -> float:
        """Speed through the water, m/s."""
        return self._v

    @property
    def target_heading(self) -> Optional[float]:
        """The heading steered for, or None."""
        return self._target

    def _apply(self, heading: Optional[float], speed: float) -> None:
        self._target = heading
        self._steer = heading is not None
        self._v_target = speed

    def step(self) -> None:
        """Move on by one step ``dt``."""
        if self.grounded:    # stuck on land: time goes on, the vehicle stays
            self._tick()
            return
        dt = self._dt
        psi = self._psi
        if self._steer:
            target = self._target
            if self._compass_biases:  # it steers on its compass: off by the compass's bias
                target -= self.compass_bias()
            err = (target - psi + 180.0) % 360.0 - 180.0     # shortest way, [-180, 180)
            lim = self._max_turn
            if err > lim:
                err = lim
            elif err < -lim:
                err = -lim
            psi = self._psi = (psi + err) % 360.0
        v = self._v
        v = self._v = v + (self._v_target - v) * self._alpha
        r = psi * _RAD
        self._x += (v * math.sin(r) + self._ce) * dt
        self._y += (v * math.cos(r) + self._cn) * dt
        # SimVehicle._tick, inlined: a method call is a tenth of this step's cost.
        k = self._k = self._k + 1
        t = self._t = k * dt
        if t >= self._next_ping:
            self._ping(t)
        if self._record_every:
            c = self._record_count + 1
            if c >= self._record_every:
                c = 0
                self._record()
            self._record_count = c
