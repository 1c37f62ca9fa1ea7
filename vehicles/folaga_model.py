"""The Folaga's heading loop and dynamic model (report sections 3.1.2.4 and 3.2.1.2), and a
simulated Folaga flown through them.

Three pieces, each usable alone (the ROS adapter reuses the first two on the real vehicle):

- :class:`HeadingEKF` — the extended Kalman filter of eq. 3.1, estimating heading and turn rate
  from compass readings alone (the Folaga has no gyroscope);
- :class:`HeadingPD` — the PD law of eq. 3.2 on the EKF estimate, producing the turn command
  sent to the side pumps (``/aww_turn``), saturated to [-1, 1], positive to starboard (the
  heading increases);
- :class:`FolagaModel` — the planar dynamic model of eq. 3.6 with its parameters
  :class:`FolagaParams`.

:class:`FolagaSim` puts them together as a vehicle of the protocol, with the same seabed,
echosounder, current, compass noise and trajectory as :class:`vehicles.sim.KinematicSim`
(both are :class:`vehicles.sim.SimVehicle`): a command's heading goes to the PD law, whose
output drives the pumps through the model, whose heading the compass reads back into the EKF.
Turns therefore take realistic time and overshoot a little.

Eq. 3.6, as read here
---------------------
With no roll or pitch (the report's own assumptions: perfectly balanced, rotation about z
only, diagonal inertia) the model is planar. State: position (east, north), heading ``psi``,
surge speed ``v`` (m/s), yaw rate ``r = w_rz`` (rad/s); inputs: propeller command ``u0`` in
[0, 1] (``/aww_forward``), pump turn command ``u1`` in [-1, 1] (``/aww_turn``)::

    d east/dt  = v sin(psi) + current_east       d north/dt = v cos(psi) + current_north
    dv/dt      = p1 u0 |u0| - p2 v |v|
    dpsi/dt    = r
    dr/dt      = p5 u1 |u1| - p6 r |r|

``R(phi, theta, psi) (v, 0, 0)^T`` with ``phi = theta = 0`` in the report's North-East-Down
frame is ``(v cos psi, v sin psi)`` in (north, east): psi is the nautical heading. The steady
states are ``v = sqrt(p1/p2) u0`` and ``r = sqrt(p5/p6) u1``; from rest, a constant command
reaches them as ``tanh(t / tau)`` with ``tau = 1 / (sqrt(p1 p2) u0)`` (resp. ``p5, p6, u1``).

The report identifies p5 and p6 from turns (least squares and interval methods, 3.2.2.3) but
prints only plots, and never identified p1, p2 (the Folaga's 0.2 Hz GPS was too slow). The
defaults below are therefore chosen, not measured: top speed 1 m/s (2 knots, the maker's
figure) with a 5 s time constant; top turn rate 10 deg/s with a time constant of about 3 s (a heavy
vehicle, "forte inertie", turning on the spot with its pumps).

Examples
--------
>>> class Flat:
...     def depth(self, east, north): return 12.0
>>> sim = FolagaSim(Flat(), heading=0.0)
>>> sim.command(Command(heading=90.0, speed=0.8))
>>> obs = sim.advance(60.0)
>>> abs(obs.heading - 90.0) < 1.0, round(sim.speed, 2), obs.depth
(True, 0.8, 12.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

from vehicles.protocol import Command
from vehicles.sim import FOLAGA, Seabed, SimVehicle, VehicleProfile

__all__ = ["sawtooth", "axis_step", "HeadingEKF", "HeadingPD", "FolagaParams", "FolagaModel",
           "FolagaSim",
           "FOLAGA_PARAMS", "ParamsError", "ParameterFile", "read_parameter_file", "load_params",
           "save_params"]

_RAD = math.pi / 180.0
_DEG = 180.0 / math.pi


def axis_step(a: float, p_frot: float, v: float, h: float) -> Tuple[float, float]:
    """One RK4 step of an axis of eq. 3.7, ``M' = V, V' = a - p_frot V|V|``, the command
    (``a = p_prop u|u|``) held over the step: ``(how far M moves, the new V)``.

    The simulator (:class:`FolagaModel`, :class:`FolagaSim`) and the identifier
    (:mod:`vehicles.identify`) integrate with this one step, so that parameters identified
    from the simulator's own records are the simulator's, not those of another integration
    (semi-implicit Euler at 0.1 s put the yaw drag 3 % off).

    >>> d, v = axis_step(0.2, 0.2, 0.0, 0.1)
    >>> round(d, 6), round(v, 6)
    (0.001, 0.019997)
    """
    k1 = a - p_frot * v * abs(v)
    v2 = v + 0.5 * h * k1
    k2 = a - p_frot * v2 * abs(v2)
    v3 = v + 0.5 * h * k2
    k3 = a - p_frot * v3 * abs(v3)
    v4 = v + h * k3
    k4 = a - p_frot * v4 * abs(v4)
    return (h * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0,
            v + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0)


def sawtooth(angle: float) -> float:
    """An angle in degrees brought into [-180, 180): the shortest signed way round.

    >>> sawtooth(350.0), sawtooth(-190.0), sawtooth(180.0)
    (-10.0, 170.0, -180.0)
    """
    return (angle + 180.0) % 360.0 - 180.0


class HeadingEKF:
    """Heading and turn-rate estimator of eq. 3.1, from compass readings only.

    State ``x = (cos psi, sin psi, dpsi/dt)`` (rate in rad/s), evolving as a rotation at a
    constant rate::

        x1' = x1 - dt x3 x2        x2' = x2 + dt x3 x1        x3' = x3

    Measurements, processed one after the other (sequential scalar updates, each relinearised
    at the state the previous one left)::

        cos psi_m              ~ x1
        sin psi_m              ~ x2
        sawtooth(psi_m - psi_m,prev) / dt   ~ x3     (skipped for the first reading)
        1                      ~ x1^2 + x2^2        (the unit-circle constraint)

    Parameters
    ----------
    compass_sigma : float
        Standard deviation the filter assumes for a compass reading, deg. The (cos, sin)
        measurements get ``sigma`` in radians; the finite-difference rate gets
        ``sqrt(2) sigma / dt``.
    rate_walk : float
        How fast the turn rate may wander, rad/s per sqrt(s) (process noise of x3: the filter
        has no model of the pumps, so a change of rate is "noise" it must follow).
    circle_walk : float
        Process noise on x1, x2, per sqrt(s).
    norm_sigma : float
        Standard deviation of the unit-circle pseudo-measurement.
    initial_rate_sigma : float
        Uncertainty of the turn rate at the first reading, deg/s.

    Examples
    --------
    >>> ekf = HeadingEKF()
    >>> for k in range(200):                  # a steady turn at 3 deg/s, read at 10 Hz
    ...     _ = ekf.update((30.0 + 0.3 * k) % 360.0, 0.1)
    >>> round(ekf.heading, 1), round(ekf.rate, 1)
    (89.7, 3.0)
    """

    __slots__ = ("compass_sigma", "rate_walk", "circle_walk", "norm_sigma",
                 "initial_rate_sigma", "_x1", "_x2", "_x3", "_P", "_prev", "_since", "readings")

    def __init__(self, compass_sigma: float = 2.0, rate_walk: float = 0.03,
                 circle_walk: float = 1e-3, norm_sigma: float = 0.01,
                 initial_rate_sigma: float = 5.0):
        for name, value in (("compass_sigma", compass_sigma), ("rate_walk", rate_walk),
                            ("circle_walk", circle_walk), ("norm_sigma", norm_sigma),
                            ("initial_rate_sigma", initial_rate_sigma)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, not {value!r}")
        self.compass_sigma = float(compass_sigma)
        self.rate_walk = float(rate_walk)
        self.circle_walk = float(circle_walk)
        self.norm_sigma = float(norm_sigma)
        self.initial_rate_sigma = float(initial_rate_sigma)
        self.reset()

    def reset(self) -> None:
        """Forget everything: the next reading starts the filter again."""
        self._x1 = 1.0
        self._x2 = 0.0
        self._x3 = 0.0
        # Covariance, symmetric, stored as its upper triangle (P11, P12, P13, P22, P23, P33).
        self._P = (1.0, 0.0, 0.0, 1.0, 0.0, 1.0)
        self._prev: Optional[float] = None    # previous reading, deg
        self._since = 0.0                     # seconds since it
        self.readings = 0

    def __repr__(self) -> str:
        if not self.readings:
            return "HeadingEKF(no reading yet)"
        return f"HeadingEKF(heading={self.heading:.2f} deg, rate={self.rate:.3f} deg/s)"

    # -- estimate -------------------------------------------------------------------------

    @property
    def started(self) -> bool:
        """Whether the filter has had a reading (before that its estimate means nothing)."""
        return self.readings > 0

    @property
    def heading(self) -> float:
        """Estimated heading, nautical degrees in [0, 360)."""
        return math.atan2(self._x2, self._x1) * _DEG % 360.0

    @property
    def rate(self) -> float:
        """Estimated turn rate, deg/s (positive: turning to starboard)."""
        return self._x3 * _DEG

    @property
    def state(self) -> Tuple[float, float, float]:
        """``(cos psi, sin psi, rate rad/s)``."""
        return (self._x1, self._x2, self._x3)

    @property
    def covariance(self) -> Tuple[Tuple[float, ...], ...]:
        """The 3 x 3 covariance of :attr:`state`."""
        a, b, c, d, e, f = self._P
        return ((a, b, c), (b, d, e), (c, e, f))

    # -- filter ---------------------------------------------------------------------------

    def predict(self, dt: float) -> None:
        """Propagate the estimate ``dt`` seconds on (eq. 3.1's state equation)."""
        if dt <= 0.0 or not self.readings:
            return
        x1, x2, x3 = self._x1, self._x2, self._x3
        self._x1 = x1 - dt * x3 * x2
        self._x2 = x2 + dt * x3 * x1
        # P <- F P F^T + Q with F = [[1, al, be], [ga, 1, de], [0, 0, 1]].
        al, be, ga, de = -dt * x3, -dt * x2, dt * x3, dt * x1
        a, b, c, d, e, f = self._P
        m10, m11, m12 = a + al * b + be * c, b + al * d + be * e, c + al * e + be * f
        m20, m21, m22 = ga * a + b + de * c, ga * b + d + de * e, ga * c + e + de * f
        qc = self.circle_walk * self.circle_walk * dt
        self._P = (m10 + al * m11 + be * m12 + qc,
                   ga * m10 + m11 + de * m12,
                   m12,
                   ga * m20 + m21 + de * m22 + qc,
                   m22,
                   f + self.rate_walk * self.rate_walk * dt)
        self._since += dt

    def correct(self, heading: float) -> None:
        """Fuse one compass reading (deg) taken now."""
        z = heading * _RAD
        sig = self.compass_sigma * _RAD
        var = sig * sig
        if not self.readings:
            r0 = self.initial_rate_sigma * _RAD
            self._x1, self._x2, self._x3 = math.cos(z), math.sin(z), 0.0
            self._P = (var, 0.0, 0.0, var, 0.0, r0 * r0)
            self._prev = heading
            self._since = 0.0
            self.readings = 1
            return
        # Four scalar updates, written out (H is a unit row for the first three): this runs at
        # every compass reading of every simulated Folaga, so no calls and no matrices.
        x1, x2, x3 = self._x1, self._x2, self._x3
        a, b, c, d, e, f = self._P
        # cos psi_m ~ x1, H = (1, 0, 0)
        s = a + var
        inn = (math.cos(z) - x1) / s
        x1 += a * inn
        x2 += b * inn
        x3 += c * inn
        a, b, c, d, e, f = (a - a * a / s, b - a * b / s, c - a * c / s, d - b * b / s,
                            e - b * c / s, f - c * c / s)
        # sin psi_m ~ x2, H = (0, 1, 0)
        s = d + var
        inn = (math.sin(z) - x2) / s
        x1 += b * inn
        x2 += d * inn
        x3 += e * inn
        a, b, c, d, e, f = (a - b * b / s, b - b * d / s, c - b * e / s, d - d * d / s,
                            e - d * e / s, f - e * e / s)
        # sawtooth(psi_m - psi_m,prev) / dt ~ x3, H = (0, 0, 1)
        since = self._since
        if since > 0.0:
            s = f + 2.0 * var / (since * since)
            inn = (sawtooth(heading - self._prev) * _RAD / since - x3) / s
            x1 += c * inn
            x2 += e * inn
            x3 += f * inn
            a, b, c, d, e, f = (a - c * c / s, b - c * e / s, c - c * f / s, d - e * e / s,
                                e - e * f / s, f - f * f / s)
        # 1 ~ x1^2 + x2^2, H = (2 x1, 2 x2, 0)
        h1, h2 = 2.0 * x1, 2.0 * x2
        p1, p2, p3 = a * h1 + b * h2, b * h1 + d * h2, c * h1 + e * h2
        s = h1 * p1 + h2 * p2 + self.norm_sigma * self.norm_sigma
        inn = (1.0 - (x1 * x1 + x2 * x2)) / s
        self._x1 = x1 + p1 * inn
        self._x2 = x2 + p2 * inn
        self._x3 = x3 + p3 * inn
        self._P = (a - p1 * p1 / s, b - p1 * p2 / s, c - p1 * p3 / s, d - p2 * p2 / s,
                   e - p2 * p3 / s, f - p3 * p3 / s)
        self._prev = heading
        self._since = 0.0
        self.readings += 1

    def update(self, heading: Optional[float], dt: float) -> Tuple[float, float]:
        """Predict ``dt`` seconds on, then fuse ``heading`` (deg; None when the compass gave
        nothing: predict only). Returns the estimate ``(heading deg, rate deg/s)``."""
        self.predict(dt)
        if heading is not None:
            self.correct(heading)
        return self.heading, self.rate


class HeadingPD:
    """The PD heading law of eq. 3.2, saturated to the pumps' range [-1, 1].

    ``u = kp * sawtooth(target - heading) - kd * rate`` with heading and target in degrees,
    rate in deg/s (the EKF's). Positive ``u`` turns to starboard: the heading increases.

    The report writes ``+ kd * rate``; with its own sign convention that term would push the
    turn on instead of damping it, so either its ``kd`` is negative or the sign is a typo. Here
    ``kd > 0`` and the term opposes the rate, which is what the report says it is for
    ("anticiper la forte inertie du Folaga afin d'éviter les oscillations").

    Parameters
    ----------
    kp : float
        Per degree of heading error (0.08: full command from 12.5 degrees off).
    kd : float
        Per deg/s of turn rate.

    The defaults were tuned on :class:`FolagaSim` with the default :class:`FolagaParams`: a
    90 degree turn settles within 5 degrees in 13-15 s, overshooting by 1-4 degrees, with
    compass noise from 0 to 3 degrees.

    >>> pd = HeadingPD(kp=0.05, kd=0.2)
    >>> pd(target=10.0, heading=0.0, rate=0.0)            # 10 deg to starboard
    0.5
    >>> pd(target=350.0, heading=10.0, rate=0.0)          # the short way: to port
    -1.0
    >>> round(pd(target=10.0, heading=0.0, rate=2.0), 2)  # already turning: ease off
    0.1
    """

    __slots__ = ("kp", "kd")

    def __init__(self, kp: float = 0.08, kd: float = 0.25):
        for name, value in (("kp", kp), ("kd", kd)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, not {value!r}")
        self.kp = float(kp)
        self.kd = float(kd)

    def __repr__(self) -> str:
        return f"HeadingPD(kp={self.kp:g}, kd={self.kd:g})"

    def __call__(self, target: float, heading: float, rate: float) -> float:
        """The turn command in [-1, 1] for heading ``target`` from ``heading`` turning at
        ``rate`` deg/s."""
        u = self.kp * ((target - heading + 180.0) % 360.0 - 180.0) - self.kd * rate
        return 1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)

    command = __call__


@dataclass(frozen=True)
class FolagaParams:
    """Coefficients of eq. 3.6 (see the module notes: chosen, not identified).

    Attributes
    ----------
    p1 : float
        Surge thrust at full propeller command, m/s^2.
    p2 : float
        Quadratic surge drag, 1/m.
    p5 : float
        Yaw acceleration at full pump command, rad/s^2.
    p6 : float
        Quadratic yaw drag, 1/rad.
    """

    p1: float = 0.2
    p2: float = 0.2
    p5: float = 0.0609
    p6: float = 2.0

    def __post_init__(self):
        for name in ("p1", "p2", "p5", "p6"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, not {value!r}")

    @property
    def max_speed(self) -> float:
        """Steady speed at full propeller command, m/s."""
        return math.sqrt(self.p1 / self.p2)

    @property
    def max_turn_rate(self) -> float:
        """Steady turn rate at full pump command, deg/s."""
        return math.sqrt(self.p5 / self.p6) * _DEG

    @property
    def speed_time_constant(self) -> float:
        """``1 / sqrt(p1 p2)``, s: the tanh rise time at full command."""
        return 1.0 / math.sqrt(self.p1 * self.p2)

    @property
    def turn_time_constant(self) -> float:
        """``1 / sqrt(p5 p6)``, s."""
        return 1.0 / math.sqrt(self.p5 * self.p6)


FOLAGA_PARAMS = FolagaParams()


class FolagaModel:
    """Eq. 3.6 in the plane, integrated by RK4 steps per axis (:func:`axis_step`).

    State ``(east, north, heading deg, v m/s, r rad/s)``; inputs ``u0`` in [0, 1] and ``u1``
    in [-1, 1] (clipped). :class:`FolagaSim` runs the same arithmetic inline.

    >>> model = FolagaModel()
    >>> state = (0.0, 0.0, 0.0, 0.0, 0.0)
    >>> for _ in range(600):                          # 60 s, full thrust, full starboard
    ...     state = model.step(state, 1.0, 1.0, 0.1)
    >>> round(state[3], 3), round(math.degrees(state[4]), 1)
    (1.0, 10.0)
    """

    def __init__(self, params: FolagaParams = FOLAGA_PARAMS,
                 current: Tuple[float, float] = (0.0, 0.0)):
        self.params = params
        self.current = (float(current[0]), float(current[1]))

    def derivatives(self, state, u0: float, u1: float) -> Tuple[float, float, float, float,
                                                                 float]:
        """``(d east, d north, d heading (deg/s), dv, dr)`` per second."""
        _, _, psi, v, r = state
        p = self.params
        u0 = min(1.0, max(0.0, u0))
        u1 = min(1.0, max(-1.0, u1))
        a = psi * _RAD
        return (v * math.sin(a) + self.current[0], v * math.cos(a) + self.current[1], r * _DEG,
                p.p1 * u0 * abs(u0) - p.p2 * v * abs(v), p.p5 * u1 * abs(u1) - p.p6 * r * abs(r))

    def step(self, state, u0: float, u1: float, dt: float):
        """The state ``dt`` seconds on, the commands held: each axis by the RK4 step
        :func:`axis_step` (the identifier's), the distance run laid along the heading at
        mid-step."""
        east, north, psi, v, r = state
        p = self.params
        u0 = min(1.0, max(0.0, u0))
        u1 = min(1.0, max(-1.0, u1))
        run, v = axis_step(p.p1 * u0 * u0, p.p2, v, dt)
        turn, r = axis_step(p.p5 * u1 * abs(u1), p.p6, r, dt)
        a = psi * _RAD + 0.5 * turn
        east += run * math.sin(a) + self.current[0] * dt
        north += run * math.cos(a) + self.current[1] * dt
        return (east, north, (psi + turn * _DEG) % 360.0, v, r)


class FolagaSim(SimVehicle):
    """A simulated Folaga: eq. 3.6 driven by the PD law (3.2) on the EKF's estimate (3.1).

    At ``control_rate`` Hz the compass is read (true heading plus ``compass_sigma`` noise), the
    EKF fuses it, and the PD law sets the pump command ``u1`` for the commanded heading; every
    step the model integrates. A commanded speed sets the propeller command
    ``u0 = speed / max_speed`` (clipped to [0, 1]: a speed above ``params.max_speed`` is not
    reached); ``done``/``abort`` set ``u0 = u1 = 0`` (the vehicle coasts to rest, yawing
    down under its drag); ``heading=None`` leaves the pumps off.

    Parameters
    ----------
    seabed : object with ``depth(east, north) -> float``
    params : FolagaParams
    pd : HeadingPD or None
        The heading law (default ``HeadingPD()``).
    ekf : HeadingEKF or None
        The estimator (default ``HeadingEKF(compass_sigma=max(compass_sigma, 1))``: told the
        compass noise, with a floor so that a noise-free compass does not make it
        overconfident).
    control_rate : float
        Compass, EKF and PD rate, Hz; runs every ``round(1 / (control_rate * dt))`` steps
        (at least every step).
    speed : float
        Initial speed, m/s.
    profile : VehicleProfile
        For its name and echosounder rate (default :data:`vehicles.sim.FOLAGA`).
    sounder_rate : float or None
        Overrides ``profile.echosounder_rate``.
    **options :
        Everything else of :class:`vehicles.sim.SimVehicle`: ``dt``, ``east``, ``north``,
        ``heading``, ``current``, ``depth_sigma``, ``dropout``, ``spike``, ``spike_size``,
        ``compass_sigma``, ``seed``, ``record_every``.

    ``observe().heading`` is the latest compass reading (what ``/sensor_heading`` carries);
    the estimate (``/loc_heading``) is :attr:`ekf`.
    """

    def __init__(self, seabed: Seabed, *, params: FolagaParams = FOLAGA_PARAMS,
                 pd: Optional[HeadingPD] = None, ekf: Optional[HeadingEKF] = None,
                 control_rate: float = 10.0, speed: float = 0.0,
                 profile: VehicleProfile = FOLAGA, sounder_rate: Optional[float] = None,
                 **options):
        if not isinstance(params, FolagaParams):
            raise TypeError(f"params must be FolagaParams, not {type(params).__name__}")
        if not (isinstance(control_rate, (int, float)) and math.isfinite(control_rate)
                and control_rate > 0):
            raise ValueError(f"control_rate must be > 0 Hz, not {control_rate!r}")
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed >= 0):
            raise ValueError(f"speed must be a finite number >= 0, not {speed!r}")
        super().__init__(seabed, sounder_rate=(profile.echosounder_rate if sounder_rate is None
                                               else sounder_rate), **options)
        self.profile = profile
        self.params = params
        self.pd = pd if pd is not None else HeadingPD()
        self.ekf = ekf if ekf is not None else HeadingEKF(
            compass_sigma=max(self.compass_sigma, 1.0))
        self._p1, self._p2, self._p5, self._p6 = params.p1, params.p2, params.p5, params.p6
        self._vmax = params.max_speed
        self._v = float(speed)
        self._r = 0.0                                  # yaw rate, rad/s
        self._u0 = min(1.0, self._v / self._vmax)
        self._u1 = 0.0
        self._target: Optional[float] = None
        self._every = max(1, round(1.0 / (control_rate * self._dt)))
        self._ctrl_dt = self._every * self._dt
        self._ctrl_count = 0
        self._compass = self._compass_heading()
        self._compass_seq = 1
        self.ekf.reset()                # the filter starts from this vehicle's first reading
        self.ekf.correct(self._compass)
        #: When a list: ``(t, u0, u1)`` appended at every step, the commands integrated over
        #: the step that ends at ``t`` (what ``gozone simulate --log`` writes for identify).
        self.command_trace: Optional[list] = None

    def __repr__(self) -> str:
        return (f"FolagaSim(t={self._t:g} s, east={self._x:.1f} m, north={self._y:.1f} m, "
                f"heading={self._psi:.1f} deg, speed={self._v:.2f} m/s, "
                f"turn={self._u1:+.2f})")

    @property
    def speed(self) -> float:
        """Speed through the water, m/s."""
        return self._v

    @property
    def turn_rate(self) -> float:
        """True yaw rate, deg/s."""
        return self._r * _DEG

    @property
    def turn_command(self) -> float:
        """The pump command ``u1`` in [-1, 1] (``/aww_turn``)."""
        return self._u1

    @property
    def thrust(self) -> float:
        """The propeller command ``u0`` in [0, 1] (``/aww_forward``)."""
        return self._u0

    @property
    def target_heading(self) -> Optional[float]:
        """The heading steered for, or None."""
        return self._target

    def _heading_reading(self) -> float:
        return self._compass            # the reading the EKF last had, not a fresh draw

    def _heading_stamp(self) -> int:
        return self._compass_seq        # so that reading, seen again, is no new sample

    def _apply(self, heading: Optional[float], speed: float) -> None:
        self._target = heading
        self._u0 = min(1.0, speed / self._vmax)
        # Steer at once on the current estimate; the next control tick reads the compass.
        if heading is None:
            self._u1 = 0.0
        else:
            ekf = self.ekf
            self._u1 = self.pd(heading, ekf.heading, ekf.rate)

    def _control(self) -> None:
        ekf = self.ekf
        ekf.predict(self._ctrl_dt)
        if not self.compass_silent():  # a compass fault blinds the on-board EKF as well
            z = self._compass = self._compass_heading()
            self._compass_seq += 1
            ekf.correct(z)
        target = self._target
        self._u1 = 0.0 if target is None else self.pd(target, ekf.heading, ekf.rate)

    def step(self) -> None:
        """Move on by one step ``dt``: control when due, then integrate eq. 3.6."""
        c = self._ctrl_count + 1
        if c >= self._every:
            c = 0
            self._control()
        self._ctrl_count = c
        dt = self._dt
        u0, u1 = self._u0, self._u1
        if self.command_trace is not None:
            self.command_trace.append(((self._k + 1) * dt, u0, u1))
        # as FolagaModel.step: the identifier's RK4 step per axis, the run along mid-step
        run, self._v = axis_step(self._p1 * u0 * u0, self._p2, self._v, dt)
        turn, self._r = axis_step(self._p5 * u1 * abs(u1), self._p6, self._r, dt)
        a = self._psi * _RAD + 0.5 * turn
        self._psi = (self._psi + turn * _DEG) % 360.0
        self._x += run * math.sin(a) + self._ce * dt
        self._y += run * math.cos(a) + self._cn * dt
        self._tick()


# --- parameter files ------------------------------------------------------------------------
class ParamsError(ValueError):
    """A parameter file that cannot be used; its ``str`` is ``FILE:LINE: what is wrong``."""


@dataclass(frozen=True)
class ParameterFile:
    """What a Folaga parameter file holds: the model's coefficients and, when given, the
    heading PD gains (``controller: {kp, kd}``) for the adapter's controller."""

    params: FolagaParams
    pd: Optional[HeadingPD] = None
    source: str = ""

    def adapter_settings(self) -> dict:
        """What the Folaga's ROS adapter takes from the file (:class:`vehicles.folaga.
        FolagaConfig` fields): ``max_speed`` (the steady speed at full thrust,
        ``sqrt(p1 / p2)``, which maps a commanded speed to a thrust) and, when the file has
        them, the PD gains ``kp`` and ``kd``.

        >>> ParameterFile(FolagaParams(p1=0.2, p2=0.8)).adapter_settings()
        {'max_speed': 0.5}
        """
        out = {"max_speed": self.params.max_speed}
        if self.pd is not None:
            out.update(kp=self.pd.kp, kd=self.pd.kd)
        return out


def read_parameter_file(path) -> ParameterFile:
    """Read a parameter file (YAML, written by ``gozone identify`` or by hand)::

        model: folaga
        params: {p1: 0.2, p2: 0.2, p5: 0.0609, p6: 2.0}   # any left out keep their defaults
        controller: {kp: 0.08, kd: 0.25}                   # optional

    Raises
    ------
    ParamsError
        Unreadable, not YAML, another model, an unknown key, a value not > 0.
    """
    import yaml

    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as exc:
        raise ParamsError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else str(path)
        raise ParamsError(f"{where}: not YAML: {getattr(exc, 'problem', exc)}") from None

    def line_of(*keys) -> str:
        node = root
        for key in keys:
            if not isinstance(node, yaml.MappingNode):
                break
            for k, v in node.value:
                if k.value == key:
                    node = v if key != keys[-1] else k
                    break
        return f"{path}:{node.start_mark.line + 1}" if node is not None else str(path)

    if not isinstance(doc, dict):
        raise ParamsError(f"{path}:1: expected a mapping with params: {{p1, p2, p5, p6}}")
    unknown = set(doc) - {"model", "format", "params", "controller", "fit", "source"}
    if unknown & {"zones", "cycles", "transitions"}:  # a mission given for its parameters
        raise ParamsError(f"{path}:1: not a parameter file: it holds a mission (zones, "
                          f"cycles); --params takes the file `gozone identify LOG -o F.yaml` "
                          f"writes (keys model, params: p1, p2, p5, p6)")
    if unknown:
        key = sorted(unknown)[0]
        raise ParamsError(f"{line_of(key)}: unknown key {key!r} (expected model, params, "
                          f"controller)")
    if doc.get("model", "folaga") != "folaga":
        raise ParamsError(f"{line_of('model')}: parameters of model {doc['model']!r}, not "
                          f"folaga")

    def numbers(section, allowed):
        sub = doc.get(section) or {}
        if not isinstance(sub, dict):
            raise ParamsError(f"{line_of(section)}: {section} must be a mapping")
        out = {}
        for k, v in sub.items():
            if k not in allowed:
                raise ParamsError(f"{line_of(section, k)}: unknown {section} {k!r} "
                                  f"(expected {', '.join(allowed)})")
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParamsError(f"{line_of(section, k)}: {k} must be a number, not {v!r}")
            out[k] = float(v)
        return out

    p = numbers("params", ("p1", "p2", "p5", "p6"))
    gains = numbers("controller", ("kp", "kd"))
    try:
        params = FolagaParams(**{**{k: getattr(FOLAGA_PARAMS, k) for k in
                                    ("p1", "p2", "p5", "p6")}, **p})
    except ValueError as exc:
        bad = next((k for k in p if str(exc).startswith(k)), None)
        raise ParamsError(f"{line_of('params', bad) if bad else path}: {exc}") from None
    pd = None
    if gains:
        try:
            default = HeadingPD()
            pd = HeadingPD(kp=gains.get("kp", default.kp), kd=gains.get("kd", default.kd))
        except ValueError as exc:
            raise ParamsError(f"{line_of('controller')}: {exc}") from None
    return ParameterFile(params, pd, str(path))


def load_params(path) -> FolagaParams:
    """The :class:`FolagaParams` of a parameter file (see :func:`read_parameter_file`)."""
    return read_parameter_file(path).params


def save_params(path, params: FolagaParams, *, pd: Optional[HeadingPD] = None,
                source: Optional[str] = None, fit: Optional[dict] = None) -> None:
    """Write ``params`` (and the PD gains, the log they came from, the fit's intervals) as a
    parameter file that :func:`read_parameter_file` reads back.

    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "folaga.yaml")
    >>> save_params(path, FolagaParams(p1=0.3, p2=0.25, p5=0.05, p6=1.5))
    >>> load_params(path)
    FolagaParams(p1=0.3, p2=0.25, p5=0.05, p6=1.5)
    """
    import yaml

    doc = {"model": "folaga", "format": 1,
           "params": {k: float(getattr(params, k)) for k in ("p1", "p2", "p5", "p6")}}
    if pd is not None:
        doc["controller"] = {"kp": pd.kp, "kd": pd.kd}
    if source is not None:
        doc["source"] = str(source)
    if fit is not None:
        doc["fit"] = fit
    head = ("# Folaga model parameters (eq. 3.6 of the report): dv/dt = p1 u0|u0| - p2 v|v|,\n"
            "# dr/dt = p5 u1|u1| - p6 r|r|.  Used by gozone simulate --model folaga --params F.\n")
    with open(path, "w", encoding="utf-8") as f:
        f.write(head + yaml.safe_dump(_plain(doc), sort_keys=False, default_flow_style=None))


def _plain(x):
    """``x`` with numpy scalars and tuples made plain for YAML."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        return x.item()
    return x
