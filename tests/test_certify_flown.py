"""Certificates of the cycle the vehicle flies (``gozone certify``, discover/certify.py).

The certified model turns at the simulator's rate on arcs and arrives past each crossing by
the detector's confirmation; these tests fly the project's simulated vehicle (the supervisor
in the loop, or the kinematic vehicle stepped here with a detector of its own) over analytic
bottoms and check the certificate against what it does: where a noise-free flight settles,
the signed lap factor of flights from perturbed starts, neutral cycles refused.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bathymetry import Bathymetry
from cli.main import main
from discover.certify import (KINEMATIC, NOT_CONTRACTION, POINT, VehicleModel, certify_cycle,
                              cycle_model)
from reasoning import Reasoner, parse_mission

BOUNDS = (-80, -40, 40, 80)


def parabola(e, n):
    """Isobaths are parabolas opening south: they curve, so bounces forget errors."""
    return 1.0 + 0.02 * n + 0.0005 * e * e


def bowl(e, n):
    return 6.0 - (e * e + n * n) / 400.0


TRIANGLE = """\
gozone: 1
name: tri
start: a
detection: {hysteresis: 0.05, confirm: 3}
zones: {a: [-17, 33], b: [8, 58], c: [8, 18]}
cycles:
  tri:
    - {from: a, to: b, heading: 45, until: {crosses: 2.2, going: deeper}}
    - {from: b, to: c, heading: 180, until: {crosses: 1.4, going: shallower}}
    - {from: c, to: a, heading: 300, until: {crosses: 1.8, going: deeper}}
"""
TRI_LEGS = [(45.0, 2.2, 1), (180.0, 1.4, -1), (300.0, 1.8, 1)]

OPPOSITE = """\
gozone: 1
name: chord
start: s
detection: {hysteresis: 0.05, confirm: 3}
zones: {n: [5, 34], s: [5, -34]}
cycles:
  chord:
    - {from: s, to: n, heading: 0, until: {crosses: 3.0, going: shallower}}
    - {from: n, to: s, heading: 180, until: {crosses: 3.0, going: shallower}}
"""


@pytest.fixture(scope="module")
def parabola_bottom():
    return Bathymetry.from_function(parabola, BOUNDS, 1.0)


@pytest.fixture(scope="module")
def triangle():
    return parse_mission(TRIANGLE, "tri.yaml")


@pytest.fixture(scope="module")
def flown(triangle, parabola_bottom):
    return certify_cycle(triangle, "tri", parabola_bottom, heading_error=0.2, depth_error=0.005)


def fly_mission(mission, cycle, bottom, laps):
    """``gozone simulate`` of ``loop CYCLE LAPS times`` from the mission's start, no noise."""
    from gozone_runtime.simulate import SimOptions, simulate
    from petri.mission_net import build_mission_net

    with Reasoner(mission) as reasoner:
        plan = reasoner.query(f"loop {cycle} {laps} times")
    net = build_mission_net(plan, mission)
    z = mission.zones[mission.start]
    report = simulate(net, (z.east, z.north), bottom,
                      SimOptions(noise=0.0, compass_noise=0.0))
    assert report.status == "done", report.cause
    return report


def settled_distances(report, cert, first_lap=3):
    """Distance of each arrival of laps ``first_lap``.. from the certified bounce."""
    out = []
    for zone, arrivals in report.arrivals.items():
        bx, by = cert.bounces[zone]
        for k, a in enumerate(arrivals):
            if k + 1 >= first_lap:
                out.append(math.hypot(a["east"] - bx, a["north"] - by))
    return out


def test_a_noise_free_flight_settles_within_the_certified_radius(triangle, parabola_bottom,
                                                                 flown):
    assert flown.certified, flown.reason
    report = fly_mission(triangle, "tri", parabola_bottom, 6)
    assert report.laps == {"tri": 6}
    far = settled_distances(report, flown)
    assert len(far) == 3 * 4
    assert max(far) < flown.capture_radius, (far, flown.capture_radius)
    assert max(far) <= flown.settle_radius, (far, flown.settle_radius)
    # the point vehicle's bounces are not where this vehicle settles: 9 m away at b and c,
    # outside the point certificate's radius
    point = certify_cycle(triangle, "tri", parabola_bottom, 0.2, 0.005, vehicle=POINT)
    assert point.certified
    assert max(settled_distances(report, point)) > point.capture_radius


def test_the_settle_radius_is_tight_without_errors(triangle, parabola_bottom):
    """With no compass or depth error the spread of the settled arrivals is the ping phase
    and the turn's step: the settle radius is a fraction of a metre."""
    cert = certify_cycle(triangle, "tri", parabola_bottom)
    assert cert.certified, cert.reason
    assert cert.settle_radius < 1.0
    report = fly_mission(triangle, "tri", parabola_bottom, 5)
    assert max(settled_distances(report, cert)) <= cert.settle_radius


def test_elapsed_as_lasts_the_first_laps_measurement():
    """The bundled bay's sw cycle: north to a deeper isobath, east 50 s, south for as long as
    the north leg took, west to a shallower one. The supervisor freezes what the first run of
    sw1 -> sw2 measured (the run and the confirmation: the simulated vehicle starts at sw1
    heading north); the model's duration is that one, within a ping period, and the noise-free
    flight's settled arrivals lie within the certified radius of the certified bounces."""
    import os

    from bathymetry import Bathymetry as B

    here = os.path.join(os.path.dirname(__file__), "..", "examples")
    text = open(os.path.join(here, "bay.yaml")).read().replace("start: dock", "start: sw1")
    mission = parse_mission(text, "bay.yaml")
    bottom = B.load(os.path.join(here, "bay_bathy.xyz"), origin=mission.origin)
    model = cycle_model(mission, "sw", KINEMATIC, bottom_grid(bottom))
    (copy,) = [leg for leg in model.legs if leg.source == "sw3"]
    report = fly_mission(mission, "sw", bottom, 6)
    measured = report.arrivals["sw2"][0]["time"]  # the plan's first step: sw1 -> sw2
    assert 30.0 < measured < 50.0
    assert abs(copy.duration - measured) <= 0.2 + 1e-6, (copy.duration, measured)
    # the point vehicle's reading of it: the mission's default, 40 s, whatever was measured
    assert cycle_model(mission, "sw", POINT).legs[model.legs.index(copy)].duration == 40.0
    cert = certify_cycle(mission, "sw", bottom, 0.2, 0.005)
    assert cert.certified, cert.reason
    far = settled_distances(report, cert, first_lap=4)
    assert max(far) < cert.capture_radius and max(far) <= cert.settle_radius, far


def bottom_grid(bottom):
    from discover.intervals import BottomGrid
    return BottomGrid.of(bottom)


# --- the signed lap factor against flights from perturbed starts ---------------------------

def fly_reference(bottom, legs, start, heading, crossings, dt, confirm, hysteresis=0.05,
                  bias=0.0):
    """Step the project's kinematic vehicle (10 deg/s, its echosounder read every step) from
    ``start`` heading ``heading``, through ``legs`` (heading, isobath, +1 deeper / -1
    shallower) for ``crossings`` legs: each leg's detector arms on the near side beyond the
    hysteresis, fires on ``confirm`` readings beyond, then the next heading is commanded.
    The vehicle's heading is off by ``bias`` (a compass bias). Returns the crossings (the
    first position read beyond each isobath)."""
    from vehicles.protocol import Command
    from vehicles.sim import FOLAGA, KinematicSim

    sim = KinematicSim(bottom, profile=FOLAGA, speed=1.0, dt=dt, east=start[0],
                       north=start[1], heading=heading, depth_sigma=0.0, compass_sigma=0.0,
                       sounder_rate=1.0 / dt)
    out = []
    k = 0
    while len(out) < crossings:
        h, depth, going = legs[k % len(legs)]
        sim.command(Command(heading=(h + bias) % 360.0, speed=1.0))
        armed, count, first = False, 0, None
        for _ in range(int(400.0 / dt)):
            sim.step()
            e, n = sim.observe().east, sim.observe().north
            f = going * (bottom.depth(e, n) - depth)
            if not armed:
                armed = f < -hysteresis
                continue
            if f > 0:
                count += 1
                if first is None:
                    first = np.array([e, n])
                if count >= confirm:
                    break
            else:
                count, first = 0, None
        else:
            raise AssertionError("no crossing")
        out.append(first)
        k += 1
    return out


def reference_lap_factor(bottom, legs, zone, eps, dt, bias=0.0, confirm=3):
    """g'(0) by a central difference: settle from the zone, then start the last leg from
    +/- eps across it, fly a lap, compare the offsets across the last heading."""
    n_legs = len(legs)
    last_h = legs[-1][0] + bias
    settled = fly_reference(bottom, legs, zone, legs[0][0] + bias, 5 * n_legs, dt, confirm,
                            bias=bias)
    p = settled[-1]  # a crossing of the last leg: the section's fixed point
    u = np.array([math.sin(math.radians(last_h)), math.cos(math.radians(last_h))])
    nrm = np.array([u[1], -u[0]])
    ends = []
    for w in (-eps, eps):
        start = p + w * nrm - 8.0 * u  # on the last leg's ray, 8 m before the isobath
        rolled = [legs[-1]] + legs[:-1]
        crossings = fly_reference(bottom, rolled, start, last_h, n_legs + 1, dt, confirm,
                                  bias=bias)
        q0, q1 = crossings[0], crossings[-1]
        ends.append((float(nrm @ (q0 - p)), float(nrm @ (q1 - p))))
    (a0, a1), (b0, b1) = ends
    return (b1 - a1) / (b0 - a0)


FINE = VehicleModel("fine", 10.0, 500.0, 0.01)  # the reference's vehicle: pings every 2 ms


def test_signed_lap_factor_brackets_flights_from_perturbed_starts(triangle, parabola_bottom):
    """Flights of the kinematic vehicle from starts 1 m either side of the fixed point, with
    a compass bias within the stated error: their secant lap factor (a step of a cell) lies
    in the certified signed interval (the certificate of that vehicle: its echosounder read
    every 2 ms, so the ping phase does not blur the reference)."""
    cert = certify_cycle(triangle, "tri", parabola_bottom, 0.2, 0.005, vehicle=FINE)
    assert cert.certified, cert.reason
    lo, hi = cert.derivative  # the signed lap factor (--json's "lap_factor")
    assert lo < hi
    for bias in (0.0, 0.2, -0.15):
        fd = reference_lap_factor(parabola_bottom, TRI_LEGS, (-17.0, 33.0), 0.5, 0.002,
                                  bias=bias)
        assert lo - 1e-6 <= fd <= hi + 1e-6, (bias, fd, (lo, hi))
    exact = certify_cycle(triangle, "tri", parabola_bottom, vehicle=FINE)
    elo, ehi = exact.derivative
    fd = reference_lap_factor(parabola_bottom, TRI_LEGS, (-17.0, 33.0), 0.5, 0.002)
    assert elo - 0.01 <= fd <= ehi + 0.01 and ehi - elo < 0.05, (fd, (elo, ehi))


@pytest.mark.parametrize("vehicle", [KINEMATIC, POINT])
def test_a_neutral_cycle_is_refused(vehicle):
    """Opposite headings in a circular bowl: the turns are translations, the lap keeps the
    offset across the chord: never certified, with the lap factor said."""
    bottom = Bathymetry.from_function(bowl, (-60, -60, 60, 60), 1.0)
    cert = certify_cycle(parse_mission(OPPOSITE, "n.yaml"), "chord", bottom, 0.0, 0.0,
                         vehicle=vehicle)
    assert not cert.certified and cert.failed == NOT_CONTRACTION
    assert "neutral" in cert.reason


def test_the_command_states_the_model_and_the_scope(tmp_path, parabola_bottom, capsys):
    from test_certify import write_geotiff
    path = tmp_path / "tri.yaml"
    write_geotiff(tmp_path / "bottom.tif", parabola_bottom)
    path.write_text(TRIANGLE.replace("name: tri\n", "name: tri\nbathymetry: bottom.tif\n"))
    assert main(["certify", str(path), "--heading-error", "0.2", "--depth-error", "0.005",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["vehicle"] == "kinematic" and "10 deg/s" in doc["model"]
    assert "constant along a leg" in doc["error_scope"]
    c = doc["cycles"][0]
    assert c["settle_radius"] > 0 and c["capture_radius"] > 0
    lo, hi = c["lap_factor"]
    assert lo <= hi
    # -o: the certificate says what it was certified under
    target = tmp_path / "tri_certified.yaml"
    assert main(["certify", str(path), "--heading-error", "0.2", "--depth-error", "0.005",
                 "-o", str(target)]) == 0
    capsys.readouterr()
    from reasoning import load_mission
    entry = load_mission(target).stability["tri"]
    assert entry.certified and entry.vehicle == "kinematic"
    assert (entry.heading_error, entry.depth_error) == (0.2, 0.005)
    assert "errors: {heading: 0.2, depth: 0.005}" in target.read_text()
    assert main(["certify", str(path), "--heading-error", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "constant per leg" in out and "10 deg/s" in out and "past each crossing" in out
    assert "arrives within" in out
    assert main(["certify", "--help"]) == 0
    help_text = capsys.readouterr().out
    assert "--vehicle" in help_text and "constant" in help_text and "turn" in help_text
    assert main(["certify", str(path), "--vehicle", "point", "--turn-rate", "5"]) == 2
    assert "gozone: error:" in capsys.readouterr().err


def test_the_stability_map_says_what_a_cycle_was_certified_under():
    from reasoning.errors import MissionError

    text = TRIANGLE + ("stability:\n  tri: {lap_factor: 0.1, capture_radius: 3.0, certified: "
                       "true, vehicle: kinematic, errors: {heading: 0.2, depth: 0.005}}\n")
    entry = parse_mission(text, "tri.yaml").stability["tri"]
    assert (entry.vehicle, entry.heading_error, entry.depth_error) == ("kinematic", 0.2, 0.005)
    assert entry.to_dict()["errors"] == {"heading": 0.2, "depth": 0.005}
    plain = parse_mission(TRIANGLE + "stability:\n  tri: {lap_factor: 0.1, certified: false}\n",
                          "tri.yaml").stability["tri"]
    assert plain.vehicle is None and "errors" not in plain.to_dict()
    for bad in ("errors: {heading: -1}", "errors: {speed: 1}", "vehicle: [a]"):
        with pytest.raises(MissionError):
            parse_mission(TRIANGLE + f"stability:\n  tri: {{certified: true, {bad}}}\n",
                          "tri.yaml")
