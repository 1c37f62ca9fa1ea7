"""The simulators (DESIGN section 7): the kinematic unicycle, the echosounder's imperfections,
the Folaga's dynamic model (eq. 3.6), its heading EKF (3.1) and PD law (3.2).

The seabed is a stand-in plane here (``depth = a + b east + c north``): the simulators take any
object with a ``depth(east, north)`` method.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicles.folaga_model import (FOLAGA_PARAMS, FolagaModel, FolagaParams, FolagaSim,
                                   HeadingEKF, HeadingPD, sawtooth)
from vehicles.protocol import Command, Observation, Vehicle
from vehicles.sim import FOLAGA, RIPTIDE, Echosounder, KinematicSim, VehicleProfile


class Plane:
    """A planar seabed, metres positive down."""

    def __init__(self, a: float = 10.0, b: float = 0.0, c: float = 0.0):
        self.a, self.b, self.c = a, b, c

    def depth(self, east: float, north: float) -> float:
        return self.a + self.b * east + self.c * north


class Holey(Plane):
    """No bottom found east of x = 0 (off the grid)."""

    def depth(self, east, north):
        return math.nan if east > 0 else self.a


# Turns instantly at most 10 deg a step; speed follows commands at once.
SNAPPY = VehicleProfile("snappy", max_turn_rate=10.0, speed_time_constant=0.0,
                        echosounder_rate=5.0)

NOISY = dict(depth_sigma=0.1, dropout=0.05, spike=0.02, compass_sigma=1.5, current=(0.05, -0.02))


def headings(sim) -> np.ndarray:
    return np.array(sim.trajectory.heading)


# -- kinematics ---------------------------------------------------------------------------


@pytest.mark.parametrize("cls", [KinematicSim, FolagaSim])
def test_is_a_vehicle(cls):
    sim = cls(Plane())
    assert isinstance(sim, Vehicle)
    obs = sim.observe()
    assert isinstance(obs, Observation)
    assert (obs.t, obs.depth, obs.manual, obs.east, obs.north) == (0.0, 10.0, False, 0.0, 0.0)


def test_straight_line_east_at_commanded_speed():
    sim = KinematicSim(Plane(), profile=SNAPPY, heading=90.0)
    sim.command(Command(heading=90.0, speed=0.8))
    obs = sim.advance(100.0)
    assert obs.t == pytest.approx(100.0, abs=1e-9)
    assert obs.east == pytest.approx(80.0, abs=1e-9)
    assert obs.north == pytest.approx(0.0, abs=1e-9)
    assert obs.heading == 90.0


def test_speed_first_order_response():
    sim = KinematicSim(Plane(), profile=FOLAGA, heading=0.0)
    sim.command(Command(heading=0.0, speed=1.0))
    sim.advance(FOLAGA.speed_time_constant)
    assert sim.speed == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)
    sim.advance(10 * FOLAGA.speed_time_constant)
    assert sim.speed == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize("profile", [FOLAGA, RIPTIDE])
def test_turn_rate_never_exceeds_the_limit(profile):
    rng = np.random.default_rng(7)
    sim = KinematicSim(Plane(), profile=profile, heading=0.0)
    targets = rng.uniform(0.0, 360.0, 40)
    for target in targets:
        sim.command(Command(heading=float(target), speed=1.0))
        sim.advance(30.0)                    # 30 s: enough for any turn at >= 6 deg/s
        assert abs(sawtooth(sim.heading - target)) < 1e-9
    steps = np.array([sawtooth(d) for d in np.diff(headings(sim))])
    limit = profile.max_turn_rate * sim.dt
    assert np.abs(steps).max() <= limit + 1e-9
    assert np.abs(steps).max() >= limit - 1e-9   # it does turn at the limit


@pytest.mark.parametrize("start, target, sign", [(350.0, 10.0, +1), (10.0, 350.0, -1),
                                                 (270.0, 89.0, +1), (270.0, 91.0, -1)])
def test_turns_the_shortest_way_round(start, target, sign):
    sim = KinematicSim(Plane(), profile=FOLAGA, heading=start)
    sim.command(Command(heading=target, speed=0.5))
    sim.advance(40.0)
    h = headings(sim)
    assert abs(sawtooth(sim.heading - target)) < 1e-9
    turned = np.array([sawtooth(d) for d in np.diff(h)])
    assert (sign * turned >= -1e-12).all()          # never a step the other way
    span = abs(sawtooth(target - start))
    assert sign * turned.sum() == pytest.approx(span, abs=1e-6)
    # 20 deg at 10 deg/s is 2 s of turning, not 34 s the long way round
    first = np.argmax(np.abs([sawtooth(x - target) for x in h]) < 1e-9)
    assert sim.trajectory.t[first] == pytest.approx(span / FOLAGA.max_turn_rate, abs=0.11)


def test_current_adds_drift():
    still = KinematicSim(Plane(), current=(0.2, -0.1))
    obs = still.advance(50.0)
    assert (obs.east, obs.north) == (pytest.approx(10.0), pytest.approx(-5.0))

    moving = KinematicSim(Plane(), profile=SNAPPY, heading=0.0, speed=1.0, current=(0.3, 0.0))
    moving.command(Command(heading=0.0, speed=1.0))
    obs = moving.advance(20.0)
    assert obs.north == pytest.approx(20.0)
    assert obs.east == pytest.approx(6.0)


def test_heading_none_holds_course():
    sim = KinematicSim(Plane(), profile=SNAPPY, heading=45.0, speed=1.0)
    sim.command(Command(heading=None, speed=1.0))
    obs = sim.advance(10.0)
    assert obs.heading == 45.0
    assert obs.east == pytest.approx(10.0 / math.sqrt(2.0))


def test_bad_commands_and_options_are_refused():
    sim = KinematicSim(Plane())
    for bad in (Command(heading=90.0, speed=-1.0), Command(heading=math.nan, speed=1.0),
                Command(heading=90.0, speed=math.inf)):
        with pytest.raises(ValueError):
            sim.command(bad)
    with pytest.raises(TypeError):
        KinematicSim(object())
    with pytest.raises(ValueError):
        KinematicSim(Plane(), dt=0.0)
    with pytest.raises(ValueError):
        KinematicSim(Plane(), dropout=1.5)
    with pytest.raises(ValueError):
        VehicleProfile("x", max_turn_rate=0.0, speed_time_constant=1.0, echosounder_rate=1.0)


# -- done, abort ---------------------------------------------------------------------------


@pytest.mark.parametrize("cls", [KinematicSim, FolagaSim])
def test_done_stops_the_vehicle(cls):
    sim = cls(Plane(), heading=90.0, speed=0.8)
    sim.command(Command(heading=90.0, speed=0.8))
    sim.advance(20.0)
    sim.command(Command(heading=None, speed=0.8, done=True))
    assert sim.stopped and not sim.aborted and not sim.surfaced
    sim.advance(300.0)
    assert sim.speed < 0.03
    here = sim.east
    sim.advance(10.0)
    assert sim.east - here < 0.3                       # all but stopped
    assert sim.speed < 0.03
    # an ordinary command starts it again
    sim.command(Command(heading=90.0, speed=0.8))
    sim.advance(60.0)
    assert sim.speed == pytest.approx(0.8, abs=0.01) and not sim.stopped


@pytest.mark.parametrize("cls", [KinematicSim, FolagaSim])
def test_abort_and_surface(cls):
    sim = cls(Plane(), heading=0.0, speed=0.8)
    sim.advance(5.0)
    sim.command(Command(heading=None, speed=0.0, abort=True))
    assert sim.aborted and not sim.surfaced and sim.surfaced_at is None
    sim.advance(5.0)
    sim.command(Command(heading=None, speed=0.0, abort=True, surface=True))
    assert sim.surfaced and sim.surfaced_at == pytest.approx(10.0)
    sim.advance(300.0)
    assert sim.speed < 0.03


# -- echosounder ---------------------------------------------------------------------------


def test_echosounder_noise_sigma():
    sounder = Echosounder(Plane(), sigma=0.1, rng=3)
    readings = np.array([sounder.ping(0.0, 0.0) for _ in range(20000)])
    assert readings.mean() == pytest.approx(10.0, abs=0.005)
    assert readings.std() == pytest.approx(0.1, rel=0.03)


def test_echosounder_dropout_rate():
    sounder = Echosounder(Plane(), dropout=0.1, rng=4)
    readings = [sounder.ping(0.0, 0.0) for _ in range(20000)]
    missing = sum(r is None for r in readings)
    assert missing == sounder.dropouts
    assert missing / 20000 == pytest.approx(0.1, abs=0.01)
    assert all(r == 10.0 for r in readings if r is not None)


def test_echosounder_spike_rate_and_size():
    sounder = Echosounder(Plane(a=20.0), spike=0.05, spike_size=8.0, rng=5)
    offsets = np.array([sounder.ping(0.0, 0.0) for _ in range(20000)]) - 20.0
    spikes = offsets[offsets != 0.0]
    assert len(spikes) == sounder.spikes
    assert len(spikes) / 20000 == pytest.approx(0.05, abs=0.007)
    assert (np.abs(spikes) >= 4.0 - 1e-9).all() and (np.abs(spikes) <= 8.0 + 1e-9).all()
    assert 0.4 < (spikes > 0).mean() < 0.6                 # both signs


def test_echosounder_no_bottom_and_never_negative():
    sounder = Echosounder(Holey(a=1.0), sigma=0.5, spike=0.5, spike_size=10.0, rng=6)
    assert sounder.ping(1.0, 0.0) is None and sounder.no_bottom == 1
    assert min(sounder.ping(-1.0, 0.0) for _ in range(2000)) == 0.0


@pytest.mark.parametrize("rate, dt, expected", [(5.0, 0.1, 501), (2.0, 0.1, 201),
                                                (3.0, 0.1, 301), (20.0, 0.1, 1001)])
def test_sounder_samples_at_the_configured_rate(rate, dt, expected):
    # 20 Hz with 0.1 s steps: at most one ping a step, so 10 Hz.
    sim = KinematicSim(Plane(b=0.01), dt=dt, sounder_rate=rate, depth_sigma=0.05, seed=1)
    sim.command(Command(heading=90.0, speed=1.0))
    sim.advance(100.0)
    assert sim.pings == sim.sounder.pings == expected
    # Between pings observe() returns the latest sample again; a fresh one at each ping.
    depth = np.array(sim.trajectory.depth)
    changes = np.count_nonzero(np.diff(depth))
    assert changes == expected - 1


def test_observe_returns_the_latest_sample():
    sim = KinematicSim(Plane(b=0.1), profile=SNAPPY, heading=90.0, speed=1.0, sounder_rate=1.0)
    sim.command(Command(heading=90.0, speed=1.0))
    sim.advance(1.5)
    obs = sim.observe()
    assert sim.ping_t == pytest.approx(1.0)
    assert obs.depth == pytest.approx(10.0 + 0.1 * 1.0)     # taken at east = 1 m, not 1.5 m
    assert obs.east == pytest.approx(1.5)


# -- reproducibility -----------------------------------------------------------------------


def fly(cls, seed, **options):
    sim = cls(Plane(b=0.02, c=-0.01), seed=seed, **NOISY, **options)
    observations = []
    for heading in [90.0, 0.0, 270.0, 180.0]:
        sim.command(Command(heading=heading, speed=0.8))
        for _ in range(100):
            sim.advance(0.3)
            observations.append(sim.observe())
    return sim, observations


@pytest.mark.parametrize("cls", [KinematicSim, FolagaSim])
def test_same_seed_same_run_other_seed_other_run(cls):
    a, obs_a = fly(cls, seed=11)
    b, obs_b = fly(cls, seed=11)
    c, obs_c = fly(cls, seed=12)
    assert obs_a == obs_b
    for column in ("t", "east", "north", "heading", "depth"):
        assert np.array_equal(getattr(a.trajectory, column), getattr(b.trajectory, column),
                              equal_nan=True)
    assert obs_a != obs_c
    depth_a = np.array([o.depth if o.depth is not None else np.nan for o in obs_a])
    depth_c = np.array([o.depth if o.depth is not None else np.nan for o in obs_c])
    assert not np.array_equal(depth_a, depth_c, equal_nan=True)


def test_trajectory_every_k_steps():
    sim = KinematicSim(Plane(), record_every=10)
    sim.advance(10.0)
    assert len(sim.trajectory) == 11
    assert list(sim.trajectory.t)[:3] == pytest.approx([0.0, 1.0, 2.0])
    assert set(sim.trajectory.as_arrays()) == {"t", "east", "north", "heading", "depth"}
    assert len(KinematicSim(Plane(), record_every=0).trajectory) == 0


# -- Folaga: model, EKF, PD ----------------------------------------------------------------


def test_model_steady_states_and_coasting():
    p = FOLAGA_PARAMS
    model = FolagaModel(p)
    state = (0.0, 0.0, 0.0, 0.0, 0.0)
    for _ in range(1200):                                 # 60 s: six time constants
        state = model.step(state, 0.5, -0.5, 0.05)
    assert state[3] == pytest.approx(0.5 * p.max_speed, rel=1e-3)
    assert math.degrees(state[4]) == pytest.approx(-0.5 * p.max_turn_rate, rel=1e-3)
    # thrust cut: quadratic drag only, eq. 3.8 V(t) = V / (V p2 t + 1)
    v0 = state[3]
    for _ in range(2000):
        state = model.step(state, 0.0, 0.0, 0.01)
    assert state[3] == pytest.approx(v0 / (v0 * p.p2 * 20.0 + 1.0), rel=2e-3)


def test_positive_turn_command_increases_heading():
    model = FolagaModel()
    state = (0.0, 0.0, 350.0, 0.0, 0.0)
    for _ in range(30):
        state = model.step(state, 0.0, 0.6, 0.1)
    assert 0.0 < sawtooth(state[2] - 350.0) < 30.0


def test_pd_saturates_and_signs():
    pd = HeadingPD()
    rng = np.random.default_rng(8)
    for target, heading, rate in rng.uniform([-720, -720, -50], [720, 720, 50], (2000, 3)):
        u = pd(target, heading, rate)
        assert -1.0 <= u <= 1.0
    assert pd(10.0, 0.0, 0.0) > 0             # target to starboard: turn to starboard
    assert pd(350.0, 10.0, 0.0) < 0           # the short way is to port
    assert pd(180.0, 0.0, 0.0) == -1.0        # a full half turn saturates
    assert pd(90.0, 90.0, 0.0) == 0.0
    assert pd(90.0, 90.0, 2.0) < 0            # damping opposes the rate
    assert pd(91.0, 90.0, 0.0) == pytest.approx(pd.kp)
    with pytest.raises(ValueError):
        HeadingPD(kp=-1.0)


def simulate_compass(rate_deg_s, sigma, seconds=60.0, dt=0.1, start=300.0, seed=9):
    rng = np.random.default_rng(seed)
    ekf = HeadingEKF(compass_sigma=sigma)
    rows = []
    for k in range(int(round(seconds / dt))):
        truth = (start + rate_deg_s * k * dt) % 360.0
        reading = (truth + sigma * rng.standard_normal()) % 360.0
        heading, rate = ekf.update(reading, dt)
        rows.append((k * dt, truth, reading, heading, rate))
    return ekf, np.array(rows)


def test_ekf_converges_on_a_constant_rate_turn():
    ekf, rows = simulate_compass(4.0, sigma=2.0)
    late = rows[rows[:, 0] > 20.0]
    heading_err = np.array([sawtooth(h - t) for t, h in zip(late[:, 1], late[:, 3])])
    reading_err = np.array([sawtooth(r - t) for t, r in zip(late[:, 1], late[:, 2])])
    rate_err = late[:, 4] - 4.0
    assert abs(rate_err.mean()) < 0.2
    assert abs(heading_err.mean()) < 0.3
    # noise rejection: the estimate is much closer to the truth than the readings, and the
    # rate far better than the readings' finite differences (rms sqrt(2) sigma / dt = 28 deg/s)
    assert np.sqrt((heading_err ** 2).mean()) < 0.5 * np.sqrt((reading_err ** 2).mean())
    raw_rate = np.array([sawtooth(d) for d in np.diff(late[:, 2])]) / 0.1
    assert np.sqrt((rate_err ** 2).mean()) < 1.5 < 0.1 * np.sqrt(((raw_rate - 4.0) ** 2).mean())


def test_ekf_still_vehicle_and_missing_readings():
    ekf, rows = simulate_compass(0.0, sigma=3.0, start=359.0)
    late = rows[rows[:, 0] > 20.0]
    assert abs(late[:, 4].mean()) < 0.3 and np.sqrt((late[:, 4] ** 2).mean()) < 1.5
    err = np.array([sawtooth(h - 359.0) for h in late[:, 3]])
    assert np.sqrt((err ** 2).mean()) < 0.5 * 3.0 and np.abs(err).max() < 2 * 3.0
    # the compass goes quiet: predict only, at the estimated rate
    ekf = HeadingEKF(compass_sigma=0.5)
    for k in range(100):
        ekf.update((10.0 + 2.0 * k * 0.1) % 360.0, 0.1)
    before = ekf.heading
    for _ in range(10):
        ekf.update(None, 0.1)
    assert sawtooth(ekf.heading - before) == pytest.approx(2.0, abs=0.2)


def step_response(start, target, seed=0, compass_sigma=1.0, seconds=60.0):
    sim = FolagaSim(Plane(), heading=start, speed=0.8, compass_sigma=compass_sigma, seed=seed)
    sim.command(Command(heading=target, speed=0.8))
    sim.advance(seconds)
    t = np.array(sim.trajectory.t)
    err = np.array([sawtooth(h - target) for h in sim.trajectory.heading])
    return sim, t, err


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("start, target", [(0.0, 90.0), (100.0, 10.0), (340.0, 30.0)])
def test_folaga_converges_to_commanded_heading(start, target, seed):
    sim, t, err = step_response(start, target, seed=seed)
    sign = 1.0 if sawtooth(target - start) > 0 else -1.0
    span = abs(sawtooth(target - start))
    overshoot = (sign * err).max()
    assert 0.0 < overshoot < 6.0                   # overshoots a little, not much
    outside = t[np.abs(err) > 5.0]
    settled = outside.max() if len(outside) else 0.0
    # no faster than the top turn rate allows, settled within 5 deg 10 s later
    assert span / FOLAGA_PARAMS.max_turn_rate < settled < span / FOLAGA_PARAMS.max_turn_rate + 10
    assert np.abs(err[t > settled + 10.0]).max() < 3.0
    # the short way round: the error never grew past the initial span
    assert np.abs(err).max() <= span + 0.5


def test_folaga_turn_is_rate_limited_by_its_dynamics():
    sim, t, err = step_response(0.0, 179.0, compass_sigma=0.0)
    rates = np.array([sawtooth(d) for d in np.diff(sim.trajectory.heading)]) / sim.dt
    assert rates.max() <= FOLAGA_PARAMS.max_turn_rate + 1e-6
    assert rates.max() > 0.95 * FOLAGA_PARAMS.max_turn_rate
    assert abs(err[-1]) < 1.0


def test_folaga_exposes_commands_and_estimate():
    sim = FolagaSim(Plane(), heading=0.0, compass_sigma=0.5, seed=2)
    sim.command(Command(heading=45.0, speed=0.5))
    assert sim.turn_command == 1.0
    assert sim.thrust == pytest.approx(0.5 / FOLAGA_PARAMS.max_speed)
    sim.advance(40.0)
    assert abs(sawtooth(sim.ekf.heading - sim.heading)) < 1.5
    assert abs(sim.ekf.rate - sim.turn_rate) < 1.0
    assert abs(sim.turn_command) < 0.5
    assert sim.speed == pytest.approx(0.5, abs=0.01)
    # a speed beyond the top speed is not reached
    sim.command(Command(heading=45.0, speed=3.0))
    assert sim.thrust == 1.0


def test_params_are_checked():
    with pytest.raises(ValueError):
        FolagaParams(p5=0.0)
    assert FolagaParams().max_speed == pytest.approx(1.0)
    assert FolagaParams().max_turn_rate == pytest.approx(10.0, abs=0.01)


# -- faults and land (DESIGN 7 and 8) --------------------------------------------------------


def fly_east(cls, faults=(), seconds=20.0, **options):
    """Observations every 0.2 s of a vehicle heading east over a seabed sloping down."""
    sim = cls(Plane(b=0.05), heading=90.0, depth_sigma=0.02, compass_sigma=0.5, seed=3,
              faults=faults, **options)
    sim.command(Command(heading=90.0, speed=1.0))
    out = []
    for _ in range(round(seconds / 0.2)):
        sim.advance(0.2)
        out.append((sim.t, sim.observe()))
    return sim, out


@pytest.mark.parametrize("cls", [KinematicSim, FolagaSim])
def test_echosounder_fault_gives_no_reading_for_its_window_only(cls):
    _, clean = fly_east(cls)
    _, faulty = fly_east(cls, faults=["echosounder@5+3"])
    for (t, a), (_, b) in zip(clean, faulty):
        if 5.0 <= t < 8.0 - 1e-9:
            assert b.depth is None, t
        else:  # outside the window the very readings of the clean run: same random stream
            assert b.depth == a.depth, t
        assert (a.t, a.heading, a.east) == (b.t, b.heading, b.east)


@pytest.mark.parametrize("cls", [KinematicSim, FolagaSim])
def test_freeze_repeats_the_last_reading_before_the_fault(cls):
    _, clean = fly_east(cls)
    _, faulty = fly_east(cls, faults=["freeze@5"])
    before = [o.depth for t, o in clean if t < 5.0 - 1e-9][-1]
    frozen = [o.depth for t, o in faulty if t >= 5.0 - 1e-9]
    assert frozen and set(frozen) == {before}
    assert len({o.depth for t, o in clean if t >= 5.0 - 1e-9}) > 10  # the clean one moves on


@pytest.mark.parametrize("cls", [KinematicSim, FolagaSim])
def test_compass_fault_silences_the_heading(cls):
    _, faulty = fly_east(cls, faults=["compass@4+2", "compass@12"])
    for t, o in faulty:
        lost = 4.0 <= t + 1e-9 < 6.0 or t >= 12.0 - 1e-9
        assert (o.heading is None) == lost, t
        assert o.depth is not None


def test_clock_fault_jumps_the_observed_time_only():
    sim, faulty = fly_east(KinematicSim, faults=["clock@5:-30", "clock@10:+3600"])
    _, clean = fly_east(KinematicSim)
    for (t, o), (_, c) in zip(faulty, clean):
        jump = (-30.0 if t >= 5.0 - 1e-9 else 0.0) + (3600.0 if t >= 10.0 - 1e-9 else 0.0)
        assert o.t == pytest.approx(t + jump)
        assert (o.depth, o.east) == (c.depth, c.east)      # the world does not jump
    assert sim.t == pytest.approx(20.0) and sim.clock == pytest.approx(3590.0)


def test_bad_faults_are_refused():
    from vehicles.faults import Fault, FaultError
    with pytest.raises(FaultError, match="unknown fault 'sonar'"):
        KinematicSim(Plane(), faults=["sonar@3"])
    with pytest.raises(TypeError):
        KinematicSim(Plane(), faults=[3.0])
    with pytest.raises(FaultError):
        Fault("clock", 3.0, jump=0.0)


class Shore(Plane):
    """Water deepening to the west, land (depth <= 0) east of x = 20 m."""

    def depth(self, east, north):
        return 2.0 - 0.1 * east


@pytest.mark.parametrize("cls", [KinematicSim, FolagaSim])
def test_a_vehicle_that_reaches_land_is_grounded_and_stays(cls):
    sim = cls(Shore(), heading=90.0, speed=1.0)
    sim.command(Command(heading=90.0, speed=1.0))
    sim.advance(40.0)
    assert sim.grounded
    g = sim.grounded_at
    assert g["depth"] <= 0.0 and 20.0 <= g["east"] < 20.0 + 1.0 * 0.2 + 1e-9  # within a ping
    assert Shore().depth(g["east"], g["north"]) <= 0.0
    assert (sim.east, sim.north) == (g["east"], g["north"])                  # stuck there
    assert max(sim.trajectory.east) == pytest.approx(g["east"])
    sim.advance(10.0)
    assert (sim.east, sim.north) == (g["east"], g["north"]) and sim.t == pytest.approx(50.0)


def test_off_the_grid_is_unknown_water_not_land():
    sim = KinematicSim(Holey(a=3.0), heading=90.0, speed=1.0)
    sim.command(Command(heading=90.0, speed=1.0))
    obs = sim.advance(30.0)
    assert obs.depth is None and not sim.grounded and sim.east > 25.0


def test_a_silent_sounder_still_finds_land():
    sim = KinematicSim(Shore(), heading=90.0, speed=1.0, sounder_rate=0.0)
    sim.command(Command(heading=90.0, speed=1.0))
    obs = sim.advance(40.0)
    assert obs.depth is None and sim.pings == 0
    assert sim.grounded and 20.0 <= sim.grounded_at["east"] < 20.0 + 0.1 + 1e-9
