"""What several command families load the same way: the mission and its plan, the validated
net, the bathymetry and the Folaga's parameters."""

from __future__ import annotations

import os

from .common import Progress, UsageError

__all__ = ["plan_and_mission", "validated_net", "load_bathymetry", "folaga_params",
           "world_and_plan"]


def plan_and_mission(args, out):
    """Load the mission and plan the query; (mission, plan), or None after a no-route answer.

    A plan longer than ``args.max_steps`` raises LimitExceeded (exit 3)."""
    from reasoning import NoRoute
    from reasoning.cache import open_reasoner
    from reasoning.limits import DEFAULT_MAX_STEPS

    with open_reasoner(args.mission) as reasoner:  # large missions: the compiled cache
        mission = reasoner.mission
        try:
            return mission, reasoner.query(args.query,
                                           max_steps=getattr(args, "max_steps",
                                                             DEFAULT_MAX_STEPS))
        except NoRoute as exc:
            if args.json:
                out.json(exc.to_dict())
            else:
                out.text(exc.reason)
            return None


def validated_net(args, out, observe_period=None):
    """Mission, plan, validated net; None (after printing why) for no route or defects.

    ``observe_period``: the vehicle's own time between observations, when it is known here;
    the net is then built and proved for the longer of it and the mission's
    ``control_period`` (the duration bounds and the default endurance budget hold for the
    vehicle that runs it)."""
    from petri.mission_net import build_mission_net
    from petri.validate import validate_mission

    found = plan_and_mission(args, out)
    if found is None:
        return None
    mission, plan = found
    plan, _ = world_and_plan(args, mission, plan)  # the timeouts the bathymetry caps
    period = mission.control_period
    if observe_period is not None and observe_period > period:
        period = observe_period
    net = build_mission_net(plan, mission, control_period=period)
    with Progress("validate", quiet=args.json) as progress:  # a large net takes a while: say so
        progress.say(f"proving the mission net ({len(net.places)} places)")
        report = validate_mission(net)
    if report.status != "ok":
        if args.json:
            out.json({"status": "refused", "reason": "the mission net has defects",
                      "validation": report.to_dict()})
        else:
            out.text("refusing to run a mission net with defects:")
            out.text(report.text())
        return None
    return mission, plan, net


_LOADED: dict = {}  # (path, origin, kriging) -> Bathymetry: the proof and the flight share it


def load_bathymetry(args, mission):
    from bathymetry import Bathymetry

    path = getattr(args, "bathymetry", None) or mission.bathymetry
    if path is None:
        raise UsageError("no bathymetry: give --bathymetry F, or `bathymetry: FILE` in the "
                         "mission")
    key = (os.path.abspath(path), mission.origin, getattr(args, "kriging", None))
    if key not in _LOADED:
        _LOADED.clear()
        _LOADED[key] = Bathymetry.load(path, origin=mission.origin,
                                       kriging=getattr(args, "kriging", None))
    return _LOADED[key]


def world_and_plan(args, mission, plan):
    """The plan with every step's timeout (capped where the bathymetry shortens it) and the
    proof in the world (DESIGN section 6), on ``--bathymetry`` or the mission's own; the proof
    is None without a bathymetry (or when the mission's file is missing: ``check`` warns)."""
    from petri.world import mission_world, plan_timeouts

    given = getattr(args, "bathymetry", None)
    path = given or mission.bathymetry
    if path is None or (given is None and not os.path.exists(path)):
        return plan_timeouts(plan, mission), None
    world = mission_world(mission, plan, load_bathymetry(args, mission),
                          name=os.path.basename(path))
    return plan_timeouts(plan, mission, world), world


def folaga_params(args):
    """``--params F``: the Folaga parameters it holds (None without it)."""
    path = getattr(args, "params", None)
    if path is None:
        return None
    if args.model != "folaga":
        raise UsageError("--params is for --model folaga")
    from vehicles.folaga_model import load_params
    return load_params(path)
