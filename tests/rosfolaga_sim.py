"""A simulated Folaga ROS node: a test double of the vehicle's own nodes, for the ROS tests.

It stands where the Folaga's driver nodes stand on the vehicle, so that the real adapter
(:mod:`vehicles.folaga`) can be flown against it through a real ROS master:

==================  ======================  ===  ==========================================
topic               type                    dir  what
==================  ======================  ===  ==========================================
/aww_turn           std_msgs/Float64        in   pump command in [-1, 1] (+ = starboard)
/aww_forward        std_msgs/Float64        in   propeller thrust in [0, 1]
/aww_dive           std_msgs/Float64        in   dive pumps in [-1, 1] (traced only: 2D)
/clock              rosgraph_msgs/Clock     out  simulated time, every step (10 Hz sim)
/sensor_heading     std_msgs/Float64        out  true heading + noise, deg, 10 Hz sim
/sensor_echosounder std_msgs/Float64        out  bathymetry under the vehicle + noise, 5 Hz
/sensor_gps         sensor_msgs/NavSatFix   out  position from the origin, 1 Hz sim
/manual_control     std_msgs/Bool           out  latched; ``--manual-after``: the operator
==================  ======================  ===  ==========================================

It sets ``/use_sim_time`` to true, then runs the clock ``--speedup`` times faster than real time
(it paces itself on the wall clock, so it is the only node here on wall time). The dynamic is
deliberately simple and unlike :class:`vehicles.folaga_model.FolagaModel`: the turn rate is
proportional to ``/aww_turn`` (``--max-turn-rate`` deg/s at full command), the speed goes to
``--max-speed`` times ``/aww_forward`` with a first-order lag.

``--sounder-off-after T --sounder-off-for D`` silences the echosounder for D simulated
seconds, T seconds after the first command; ``--no-sounder``: it never speaks.
``--compass-off-after T --compass-off-for D`` does the same to the compass (D default: for
ever).

Like the Folaga's drivers, it holds the last command received for ever (which is why Go-Zone
has a watchdog). ``--trace F`` appends a JSON line to F at each change of a command topic's
value or publisher: ``{"wall": Unix time, "t": simulated s, "topic", "value", "from": the
publishing node}``, so that a test can tell how soon the thrust stopped, in wall time.

``--manual-after T --manual-for D`` plays the operator: T simulated seconds after the first
command received, it publishes ``/manual_control`` true, holds the course with the last thrust
for D seconds (ignoring the adapter's commands), then publishes false.

Run as ``python tests/rosfolaga_sim.py --bathymetry examples/ty_colo_bathy.xyz`` with
``ROS_MASTER_URI`` set. Importing this module needs neither ROS nor a master.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

_EARTH_RADIUS = 6371008.8  # m, the same as vehicles.folaga.local_position


def geodetic(east: float, north: float, origin) -> tuple:
    """``(lat, lon)`` of a point ``east``, ``north`` metres from ``origin`` (lat, lon): the
    inverse of :func:`vehicles.folaga.local_position`.

    >>> lat, lon = geodetic(0.0, 100.0, (48.4310, -4.6233))
    >>> round(lat, 5), lon
    (48.4319, -4.6233)
    """
    lat0, lon0 = origin
    lat = lat0 + math.degrees(north / _EARTH_RADIUS)
    lon = lon0 + math.degrees(east / (_EARTH_RADIUS * math.cos(math.radians(lat0))))
    return lat, lon


class SimFolaga:
    """The state and its integration, free of ROS (one step per call of :meth:`step`)."""

    def __init__(self, seabed, east=0.0, north=0.0, heading=0.0, max_turn_rate=10.0,
                 max_speed=1.0, speed_time_constant=3.0, seed=0):
        import random
        self.seabed = seabed
        self.east, self.north, self.heading = float(east), float(north), float(heading) % 360
        self.speed = 0.0
        self.max_turn_rate = max_turn_rate
        self.max_speed = max_speed
        self.tau = speed_time_constant
        self.turn = 0.0
        self.forward = 0.0
        self.rng = random.Random(seed)

    def step(self, dt: float) -> None:
        self.heading = (self.heading + self.max_turn_rate * self.turn * dt) % 360.0
        target = self.max_speed * self.forward
        self.speed += (target - self.speed) * (1.0 - math.exp(-dt / self.tau))
        a = math.radians(self.heading)
        self.east += self.speed * math.sin(a) * dt
        self.north += self.speed * math.cos(a) * dt

    def compass(self, sigma: float) -> float:
        return (self.heading + self.rng.gauss(0.0, sigma)) % 360.0 if sigma else self.heading

    def sounder(self, sigma: float) -> float:
        d = self.seabed.depth(self.east, self.north)
        return max(0.0, d + self.rng.gauss(0.0, sigma)) if sigma else d


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--bathymetry", required=True)
    p.add_argument("--origin", default="48.4310,-4.6233", help="lat,lon of east = north = 0")
    p.add_argument("--east", type=float, default=0.0)
    p.add_argument("--north", type=float, default=0.0)
    p.add_argument("--heading", type=float, default=90.0)
    p.add_argument("--speedup", type=float, default=20.0, help="simulated s per wall s")
    p.add_argument("--dt", type=float, default=0.1, help="simulation step, s")
    p.add_argument("--max-turn-rate", type=float, default=10.0, help="deg/s at /aww_turn 1")
    p.add_argument("--max-speed", type=float, default=1.0, help="m/s at /aww_forward 1")
    p.add_argument("--compass-sigma", type=float, default=0.5, help="deg")
    p.add_argument("--depth-sigma", type=float, default=0.01, help="m")
    p.add_argument("--manual-after", type=float, default=None, metavar="T")
    p.add_argument("--manual-for", type=float, default=10.0, metavar="D")
    p.add_argument("--sounder-off-after", type=float, default=None, metavar="T",
                   help="the echosounder falls silent T s after the first command...")
    p.add_argument("--sounder-off-for", type=float, default=10.0, metavar="D",
                   help="...for D s")
    p.add_argument("--no-sounder", action="store_true", help="never publish the echosounder")
    p.add_argument("--compass-off-after", type=float, default=None, metavar="T",
                   help="the compass falls silent T s after the first command...")
    p.add_argument("--compass-off-for", type=float, default=math.inf, metavar="D",
                   help="...for D s (default: for ever)")
    p.add_argument("--trace", default=None, metavar="F",
                   help="append each change of a received command to F (JSON lines)")
    p.add_argument("--max-time", type=float, default=3000.0, help="stop after this sim time")
    p.add_argument("--seed", type=int, default=0)
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if root not in sys.path:
        sys.path.insert(0, root)
    import rospy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import NavSatFix, NavSatStatus
    from std_msgs.msg import Bool, Float64

    from bathymetry import Bathymetry

    origin = tuple(float(v) for v in args.origin.split(","))
    sim = SimFolaga(Bathymetry.load(args.bathymetry), args.east, args.north, args.heading,
                    args.max_turn_rate, args.max_speed, seed=args.seed)

    # This node makes the clock: it runs on wall time, and then tells everyone else to use its.
    rospy.init_node("folaga_sim", disable_signals=True)
    pub_clock = rospy.Publisher("/clock", Clock, queue_size=10)
    pub_heading = rospy.Publisher("/sensor_heading", Float64, queue_size=10)
    pub_depth = rospy.Publisher("/sensor_echosounder", Float64, queue_size=10)
    pub_gps = rospy.Publisher("/sensor_gps", NavSatFix, queue_size=10)
    pub_manual = rospy.Publisher("/manual_control", Bool, queue_size=10, latch=True)
    state = {"manual": False, "first": None, "received": 0}
    trace = open(args.trace, "a", buffering=1) if args.trace else None
    traced = {}

    def note(topic, msg):
        """One trace line when the topic's value or publisher changes."""
        if trace is None:
            return
        sender = getattr(msg, "_connection_header", {}).get("callerid", "?")
        key = (float(msg.data), sender)
        if traced.get(topic) != key:
            traced[topic] = key
            trace.write(json.dumps({"wall": time.time(), "t": state["now"], "topic": topic,
                                    "value": key[0], "from": sender}) + "\n")

    def on_turn(msg):
        state["received"] += 1
        note("/aww_turn", msg)
        if not state["manual"]:
            sim.turn = min(1.0, max(-1.0, float(msg.data)))

    def on_forward(msg):
        note("/aww_forward", msg)
        if state["first"] is None:
            state["first"] = state["now"]
        if not state["manual"]:
            sim.forward = min(1.0, max(0.0, float(msg.data)))

    def on_dive(msg):
        note("/aww_dive", msg)

    state["now"] = 0.0
    rospy.Subscriber("/aww_turn", Float64, on_turn, queue_size=20)
    rospy.Subscriber("/aww_forward", Float64, on_forward, queue_size=20)
    rospy.Subscriber("/aww_dive", Float64, on_dive, queue_size=20)
    rospy.set_param("/use_sim_time", True)
    pub_manual.publish(Bool(data=False))

    k = 0
    wall0 = time.monotonic()
    manual_on = manual_off = None
    steps_per_ping = max(1, round(0.2 / args.dt))
    steps_per_fix = max(1, round(1.0 / args.dt))
    try:
        while not rospy.is_shutdown():
            t = k * args.dt
            state["now"] = t
            if t > args.max_time:
                break
            clock = Clock()
            clock.clock = rospy.Time.from_sec(t + 1.0)  # from 1 s: ROS time 0 means "no clock"
            pub_clock.publish(clock)
            first = state["first"]
            compass_off = (args.compass_off_after is not None and first is not None and
                           first + args.compass_off_after <= t <
                           first + args.compass_off_after + args.compass_off_for)
            if not compass_off:
                pub_heading.publish(Float64(data=sim.compass(args.compass_sigma)))
            silent = args.no_sounder or (
                args.sounder_off_after is not None and first is not None and
                first + args.sounder_off_after <= t <
                first + args.sounder_off_after + args.sounder_off_for)
            if k % steps_per_ping == 0 and not silent:
                pub_depth.publish(Float64(data=sim.sounder(args.depth_sigma)))
            if k % steps_per_fix == 0:
                lat, lon = geodetic(sim.east, sim.north, origin)
                fix = NavSatFix(latitude=lat, longitude=lon, altitude=0.0)
                fix.status.status = NavSatStatus.STATUS_FIX
                fix.header.stamp = clock.clock
                pub_gps.publish(fix)
            if args.manual_after is not None and state["first"] is not None:
                if manual_on is None and t >= state["first"] + args.manual_after:
                    manual_on = t
                    state["manual"] = True
                    sim.turn = 0.0            # the operator holds the course
                    pub_manual.publish(Bool(data=True))
                elif manual_on is not None and manual_off is None and \
                        t >= manual_on + args.manual_for:
                    manual_off = t
                    state["manual"] = False
                    pub_manual.publish(Bool(data=False))
            sim.step(args.dt)
            k += 1
            ahead = wall0 + k * args.dt / args.speedup - time.monotonic()
            if ahead > 0:
                time.sleep(ahead)
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
