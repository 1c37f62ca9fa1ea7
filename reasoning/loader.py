"""Read and validate a mission file (format 1, YAML) into a :class:`~reasoning.mission.Mission`.

Every rule of the format is checked here, and every error names the file, the line and what is
wrong, e.g. ``ty_colo.yaml:14: leg b1 -> c9: unknown zone 'c9'``. The YAML is read by
:mod:`reasoning.yamlnodes`, which never constructs anything but text and numbers.

Examples
--------
>>> m = parse_mission('''
... gozone: 1
... name: square
... zones: {a: [0, 0], b: [10, 0], c: [10, 10], d: [0, 10]}
... cycles:
...   sq:
...     - {from: a, to: b, heading: auto, until: {elapsed: 10}}
...     - {from: b, to: c, heading: 0, until: {crosses: 2.0, going: deeper}}
...     - {from: c, to: d, heading: 270, until: {elapsed_as: [a, b]}}
...     - {from: d, to: a, heading: 180, until: {crosses: 1.0}}
... ''', "square.yaml")
>>> m.start, m.cycles["sq"].zones, m.cycles["sq"].legs[0].heading
('a', ('a', 'b', 'c', 'd'), 90.0)
"""

from __future__ import annotations

import math
import os
import re
from typing import Optional

from . import limits as L
from .errors import MissionError, did_you_mean, short_text
from .query import KEYWORDS
from .mission import (DEFAULT_CONTROL_PERIOD, Crosses, Cycle, CycleStability, Detection,
                      Elapsed, ElapsedAs, Errors, Mission, Safety, Step, Until, Zone)
from .yamlnodes import Node, YamlError, compose

__all__ = ["load_mission", "parse_mission", "IDENT", "QUERY_KEYWORDS"]

IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}\Z")
QUERY_KEYWORDS = KEYWORDS  # a zone named like one cannot be named in a query

_TOP_KEYS = ("gozone", "name", "speed", "start", "origin", "detection", "timeout_factor",
             "control_period", "bathymetry", "safety", "zones", "cycles", "transitions", "stability")
_STEP_KEYS = ("from", "to", "heading", "until", "cost", "timeout")
_UNTIL_KINDS = ("elapsed", "elapsed_as", "crosses")
_UNTIL_KEYS = _UNTIL_KINDS + ("going", "default")
_MAX_FILE_BYTES = 256 * 1024 * 1024


def load_mission(path: str | os.PathLike) -> Mission:
    """Read and validate the mission file at ``path``.

    Parameters
    ----------
    path : str or path-like
        A format-1 mission file. Relative ``bathymetry`` paths inside it are resolved against
        the file's folder.

    Returns
    -------
    Mission

    Raises
    ------
    MissionError
        When the file cannot be read or breaks a rule of the format; ``.path`` and ``.line``
        say where.
    """
    shown = os.fspath(path)
    return mission_from_bytes(read_bytes(shown), shown)


def read_bytes(shown: str) -> bytes:
    """The bytes of the mission file ``shown`` (a MissionError when it cannot be read)."""
    try:
        if os.path.getsize(shown) > _MAX_FILE_BYTES:
            raise MissionError(f"file larger than {_MAX_FILE_BYTES >> 20} MiB", shown)
        with open(shown, "rb") as f:
            data = f.read()
    except IsADirectoryError:
        raise MissionError("is a directory, not a mission file", shown) from None
    except OSError as exc:
        raise MissionError(f"cannot read: {exc.strerror or exc}", shown) from None
    return data


def mission_from_bytes(data: bytes, shown: str) -> Mission:
    """Validate the bytes of the mission file ``shown`` (see :func:`load_mission`)."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise MissionError("not UTF-8 text", shown, line) from None
    return parse_mission(text, shown, os.path.dirname(os.path.abspath(shown)))


def parse_mission(text: str, path: str = "<mission>", base_dir: Optional[str] = None) -> Mission:
    """Validate mission ``text``; ``path`` is only used in messages (and ``base_dir`` to resolve
    the bathymetry file). See :func:`load_mission`."""
    try:
        root = compose(text, path)
    except YamlError as exc:
        raise MissionError(exc.message, path, exc.line) from None
    return _MissionReader(path, base_dir).read(root)


class _MissionReader:
    """One validation pass over a composed mission document."""

    def __init__(self, path: str, base_dir: Optional[str]):
        self.path = path
        self.base_dir = base_dir
        self.warnings: list[str] = []
        # elapsed_as references, checked once every step is known: (step label, step key,
        # referenced key, has default, line)
        self.references: list[tuple[str, tuple[str, str], tuple[str, str], bool, int]] = []

    # --- helpers ------------------------------------------------------------------------
    def fail(self, where, message: str):
        line = where.line if isinstance(where, Node) else where
        raise MissionError(message, self.path, line)

    def mapping(self, node: Node, what: str, allowed, required=()) -> dict[str, tuple[Node, Node]]:
        if node.kind != "map":
            self.fail(node, f"{what}: expected a mapping, got {node.describe()}")
        out: dict[str, tuple[Node, Node]] = {}
        for key, value in node.value:
            name = key.value
            if allowed is not None and name not in allowed:
                self.fail(key, f"{what}: unknown key '{name}'{did_you_mean(name, allowed)}")
            out[name] = (key, value)
        for name in required:
            if name not in out:
                self.fail(node, f"{what}: missing '{name}'")
        return out

    def number(self, node: Node, what: str, *, above: Optional[float] = None,
               at_least: Optional[float] = None, below: Optional[float] = None,
               at_most: Optional[float] = None) -> float:
        # Every number is bounded here (reasoning.limits), where it enters: no later sum
        # can overflow.
        value = node.number()
        if value is None:
            self.fail(node, f"{what}: expected a number, got {node.describe()}")
        if not math.isfinite(value):
            self.fail(node, f"{what}: must be a finite number, got {node.value}")
        if above is not None and not value > above:
            self.fail(node, f"{what}: must be greater than {_fmt(above)}, got {_fmt(value)}")
        if at_least is not None and value < at_least:
            self.fail(node, f"{what}: must be at least {_fmt(at_least)}, got {_fmt(value)}")
        if below is not None and not value < below:
            self.fail(node, f"{what}: must be less than {_fmt(below)}, got {_fmt(value)}")
        if at_most is not None and value > at_most:
            self.fail(node, f"{what}: must be at most {_fmt(at_most)}, got {_fmt(value)}")
        return value

    def seconds(self, node: Node, what: str, *, zero: bool = False) -> float:
        """A duration in seconds: from ``MIN_SECONDS`` (0 with ``zero``) to ``MAX_SECONDS``."""
        if zero:
            return self.number(node, what, at_least=0.0, at_most=L.MAX_SECONDS)
        return self.number(node, what, above=0.0, at_least=L.MIN_SECONDS, at_most=L.MAX_SECONDS)

    def ident(self, node: Node, what: str) -> str:
        # Names are read as written: a zone called `on` or `no` is a name, not a boolean.
        if node.kind != "scalar":
            self.fail(node, f"{what}: expected a name, got {node.describe()}")
        name = node.value
        if not IDENT.match(name):
            self.fail(node, f"{what}: '{short_text(name)}' is not a valid name (a letter, then "
                            "letters, digits or '_', at most 64 characters)")
        return name

    def text(self, node: Node, what: str) -> str:
        if node.kind != "scalar" or node.is_null():
            self.fail(node, f"{what}: expected text, got {node.describe()}")
        return node.value

    # --- the document -------------------------------------------------------------------
    def read(self, root: Node) -> Mission:
        top = self.mapping(root, "mission", _TOP_KEYS, required=("gozone",))
        version = top["gozone"][1].integer()
        if version != 1:
            self.fail(top["gozone"][1], f"gozone: unsupported format version "
                                        f"{top['gozone'][1].value!r} (this Go-Zone reads 1)")
        for name in ("name", "zones", "cycles"):
            if name not in top:
                self.fail(root, f"mission: missing '{name}'")
        name = self.ident(top["name"][1], "name")
        speed = 1.0
        if "speed" in top:
            speed = self.number(top["speed"][1], "speed", at_least=L.MIN_SPEED,
                                at_most=L.MAX_SPEED)
        timeout_factor = 3.0
        if "timeout_factor" in top:
            timeout_factor = self.number(top["timeout_factor"][1], "timeout_factor", at_least=1.0,
                                         at_most=L.MAX_TIMEOUT_FACTOR)
        control_period = DEFAULT_CONTROL_PERIOD
        if "control_period" in top:
            control_period = self.seconds(top["control_period"][1], "control_period",
                                          zero=True)
        origin = self.read_origin(top["origin"][1]) if "origin" in top else None
        detection = self.read_detection(top["detection"][1]) if "detection" in top else Detection()
        bathymetry = None
        if "bathymetry" in top:
            raw = self.text(top["bathymetry"][1], "bathymetry")
            bathymetry = raw if self.base_dir is None else os.path.join(self.base_dir, raw)
            if self.base_dir is not None and not os.path.exists(bathymetry):
                self.warnings.append(f"line {top['bathymetry'][1].line}: bathymetry file "
                                     f"'{raw}' not found")

        zones = self.read_zones(top["zones"][1])
        cycles, legs = self.read_cycles(top["cycles"][1], zones, speed)
        transitions = ()
        if "transitions" in top and not top["transitions"][1].is_null():
            transitions = self.read_transitions(top["transitions"][1], zones, speed, len(legs))
        self.check_elapsed_as(legs + list(transitions))

        if "start" in top:
            start = self.ident(top["start"][1], "start")
            if start not in zones:
                self.fail(top["start"][1], f"start: unknown zone '{start}'{did_you_mean(start, zones)}")
        else:
            start = next(iter(cycles.values())).legs[0].source
        safety = self.read_safety(top["safety"][1]) if "safety" in top else Safety()
        stability = {}
        if "stability" in top and not top["stability"][1].is_null():
            stability = self.read_stability(top["stability"][1], cycles)
            self.note_uncertified(top["stability"][1], cycles, stability)
        self.note_unused(zones, legs, transitions, start)
        return Mission(name=name, zones=zones, cycles=cycles, transitions=tuple(transitions),
                       start=start, speed=speed, origin=origin, detection=detection,
                       timeout_factor=timeout_factor, bathymetry=bathymetry, path=self.path,
                       warnings=tuple(self.warnings), safety=safety, stability=stability,
                       control_period=control_period)

    def read_safety(self, node: Node) -> Safety:
        fields = self.mapping(node, "safety", ("sensor_timeout", "min_depth", "max_duration",
                                               "errors"))
        d = Safety()
        sensor_timeout, min_depth, max_duration = d.sensor_timeout, d.min_depth, d.max_duration
        if "sensor_timeout" in fields:
            sensor_timeout = self.seconds(fields["sensor_timeout"][1], "safety: sensor_timeout")
        if "min_depth" in fields:
            min_depth = self.number(fields["min_depth"][1], "safety: min_depth", at_least=0.0,
                                    at_most=L.MAX_ISOBATH)
        if "max_duration" in fields and not fields["max_duration"][1].is_null():
            max_duration = self.seconds(fields["max_duration"][1], "safety: max_duration")
        errors = d.errors
        if "errors" in fields and not fields["errors"][1].is_null():
            errors = self.read_errors(fields["errors"][1])
        return Safety(sensor_timeout, min_depth, max_duration, errors)

    def read_errors(self, node: Node) -> Errors:
        fields = self.mapping(node, "safety: errors",
                              ("heading", "speed", "current", "depth", "start"))
        d = Errors()
        bounds = {"heading": L.MAX_HEADING_ERROR, "speed": L.MAX_SPEED_ERROR,
                  "current": L.MAX_CURRENT, "depth": L.MAX_DEPTH_ERROR,
                  "start": L.MAX_COORDINATE}
        values = d.to_dict()
        for name, top in bounds.items():
            if name in fields:
                values[name] = self.number(fields[name][1], f"safety: errors: {name}",
                                           at_least=0.0, at_most=top)
        return Errors(**values)

    def read_stability(self, node: Node, cycles) -> dict:
        if node.kind != "map":
            self.fail(node, f"stability: expected a mapping of cycle -> {{lap_factor, "
                            f"capture_radius, certified}}, got {node.describe()}")
        out = {}
        for key, value in node.value:
            cid = self.ident(key, "stability")
            if cid not in cycles:
                self.fail(key, f"stability: unknown cycle '{cid}'{did_you_mean(cid, cycles)}")
            fields = self.mapping(value, f"stability: {cid}",
                                  ("lap_factor", "capture_radius", "certified", "vehicle",
                                   "errors"))
            lap = radius = None
            certified = False
            if "lap_factor" in fields and not fields["lap_factor"][1].is_null():
                lap = self.number(fields["lap_factor"][1], f"stability: {cid}: lap_factor",
                                  at_least=0.0, at_most=L.MAX_LAP_FACTOR)
            if "capture_radius" in fields and not fields["capture_radius"][1].is_null():
                radius = self.number(fields["capture_radius"][1],
                                     f"stability: {cid}: capture_radius", at_least=0.0,
                                     at_most=L.MAX_COORDINATE)
            if "certified" in fields:
                v = fields["certified"][1]
                if v.kind != "scalar" or v.value not in ("true", "false"):
                    self.fail(v, f"stability: {cid}: certified must be true or false, got "
                                 f"{v.describe()}")
                certified = v.value == "true"
            vehicle = heading = depth = None
            if "vehicle" in fields and not fields["vehicle"][1].is_null():
                vehicle = self.ident(fields["vehicle"][1], f"stability: {cid}: vehicle")
            if "errors" in fields and not fields["errors"][1].is_null():
                errs = self.mapping(fields["errors"][1], f"stability: {cid}: errors",
                                    ("heading", "depth"))
                if "heading" in errs and not errs["heading"][1].is_null():
                    heading = self.number(errs["heading"][1],
                                          f"stability: {cid}: errors: heading", at_least=0.0,
                                          at_most=45.0)
                if "depth" in errs and not errs["depth"][1].is_null():
                    depth = self.number(errs["depth"][1], f"stability: {cid}: errors: depth",
                                        at_least=0.0, at_most=L.MAX_COORDINATE)
            out[cid] = CycleStability(lap, radius, certified, vehicle, heading, depth)
        return out

    def read_origin(self, node: Node) -> tuple[float, float]:
        fields = self.mapping(node, "origin", ("lat", "lon"), required=("lat", "lon"))
        lat = self.number(fields["lat"][1], "origin: lat", at_least=-90.0)
        lon = self.number(fields["lon"][1], "origin: lon", at_least=-180.0)
        if lat > 90.0:
            self.fail(fields["lat"][1], f"origin: lat must be at most 90, got {_fmt(lat)}")
        if lon > 180.0:
            self.fail(fields["lon"][1], f"origin: lon must be at most 180, got {_fmt(lon)}")
        return (lat, lon)

    def read_detection(self, node: Node) -> Detection:
        fields = self.mapping(node, "detection", ("hysteresis", "confirm"))
        hysteresis, confirm = 0.10, 3
        if "hysteresis" in fields:
            hysteresis = self.number(fields["hysteresis"][1], "detection: hysteresis",
                                     at_least=0.0, at_most=L.MAX_HYSTERESIS)
        if "confirm" in fields:
            v = fields["confirm"][1]
            confirm = v.integer()
            if confirm is None or not 1 <= confirm <= L.MAX_CONFIRM:
                self.fail(v, f"detection: confirm must be a whole number of samples from 1 "
                             f"to {L.MAX_CONFIRM}, got {v.describe()}")
        return Detection(hysteresis, confirm)

    def read_zones(self, node: Node) -> dict[str, Zone]:
        if node.kind != "map" or not node.value:
            self.fail(node, f"zones: expected a mapping of zone -> [east, north], "
                            f"got {node.describe() if node.kind != 'map' else 'an empty mapping'}")
        zones: dict[str, Zone] = {}
        for key, value in node.value:
            zid = self.ident(key, "zones")
            if zid.lower() in QUERY_KEYWORDS:
                self.warnings.append(f"line {key.line}: zone '{zid}' has the name of a query "
                                     "keyword; queries may not be able to name it")
            if value.kind != "seq" or len(value.value) != 2:
                self.fail(value, f"zone {zid}: expected [east, north] in metres, "
                                 f"got {value.describe() if value.kind != 'seq' else f'a list of {len(value.value)}'}")
            east = self.number(value.value[0], f"zone {zid}: east", at_least=-L.MAX_COORDINATE,
                               at_most=L.MAX_COORDINATE)
            north = self.number(value.value[1], f"zone {zid}: north",
                                at_least=-L.MAX_COORDINATE, at_most=L.MAX_COORDINATE)
            zones[zid] = Zone(zid, east, north, None, key.line)
        return zones

    def read_cycles(self, node: Node, zones: dict[str, Zone], speed: float):
        if node.kind != "map" or not node.value:
            self.fail(node, "cycles: expected a mapping of cycle -> list of legs, got "
                            f"{node.describe() if node.kind != 'map' else 'an empty mapping'}")
        cycles: dict[str, Cycle] = {}
        owner: dict[str, tuple[str, int]] = {}
        all_legs: list[Step] = []
        for key, value in node.value:
            cid = self.ident(key, "cycles")
            if value.kind != "seq" or not value.value:
                self.fail(value, f"cycle {cid}: expected a list of legs, got "
                                 f"{value.describe() if value.kind != 'seq' else 'an empty list'}")
            legs = []
            for leg_node in value.value:
                leg = self.read_step(leg_node, "leg", zones, speed, len(all_legs), cid)
                if legs and leg.source != legs[-1].target:
                    self.fail(leg_node, f"cycle {cid}: leg {leg.source} -> {leg.target} starts "
                                        f"at {leg.source}, but the previous leg ends at "
                                        f"{legs[-1].target}")
                if leg.source in owner:
                    other, line = owner[leg.source]
                    if other == cid:
                        self.fail(leg_node, f"cycle {cid}: zone {leg.source} is left twice; a "
                                            "cycle is one loop through distinct zones")
                    self.fail(leg_node, f"cycle {cid}: zone {leg.source} already belongs to "
                                        f"cycle {other} (line {line}); a zone is in one cycle "
                                        "at most")
                owner[leg.source] = (cid, leg_node.line)
                legs.append(leg)
                all_legs.append(leg)
            if legs[-1].target != legs[0].source:
                self.fail(value.value[-1], f"cycle {cid}: the last leg ends at "
                                           f"{legs[-1].target}, not at {legs[0].source} where the "
                                           "cycle starts; the legs must close into one loop")
            cycles[cid] = Cycle(cid, tuple(legs), key.line)
        for zid, (cid, _) in owner.items():
            z = zones[zid]
            zones[zid] = Zone(z.id, z.east, z.north, cid, z.line)
        return cycles, all_legs

    def read_transitions(self, node: Node, zones, speed: float, first_index: int):
        if node.kind != "seq":
            self.fail(node, f"transitions: expected a list, got {node.describe()}")
        out = []
        for item in node.value:
            out.append(self.read_step(item, "transition", zones, speed, first_index + len(out)))
        return tuple(out)

    def read_step(self, node: Node, kind: str, zones, speed: float, index: int,
                  cycle: Optional[str] = None) -> Step:
        what = kind if cycle is None else f"cycle {cycle}: leg"
        fields = self.mapping(node, what, _STEP_KEYS, required=("from", "to"))
        source = self.ident(fields["from"][1], f"{what}: from")
        target = self.ident(fields["to"][1], f"{what}: to")
        label = f"{kind} {source} -> {target}"
        for zid, (_, vnode) in ((source, fields["from"]), (target, fields["to"])):
            if zid not in zones:
                self.fail(vnode, f"{label}: unknown zone '{zid}'{did_you_mean(zid, zones)}")
        if source == target:
            self.fail(node, f"{label}: a {kind} must lead to another zone")
        for name in ("heading", "until"):
            if name not in fields:
                self.fail(node, f"{label}: missing '{name}'")
        a, b = zones[source], zones[target]
        hnode = fields["heading"][1]
        auto = hnode.kind == "scalar" and hnode.value == "auto"
        if auto:
            if a.distance_to(b) == 0.0:
                self.fail(hnode, f"{label}: heading auto needs two distinct positions, but "
                                 f"both zones are at [{_fmt(a.east)}, {_fmt(a.north)}]")
            heading = a.bearing_to(b)
        else:
            if hnode.number() is None:
                self.fail(hnode, f"{label}: heading: expected degrees in [0, 360) or 'auto', "
                                 f"got {hnode.describe()}")
            # + 0.0: a written -0 becomes 0
            heading = self.number(hnode, f"{label}: heading", at_least=0.0, below=360.0) + 0.0
        until = self.read_until(fields["until"][1], label, (source, target))
        if "cost" in fields:
            cost = self.seconds(fields["cost"][1], f"{label}: cost", zero=True)
        else:
            cost = a.distance_to(b) / speed
            if cost > L.MAX_SECONDS:
                self.fail(node, f"{label}: {_fmt(a.distance_to(b))} m at {_fmt(speed)} m/s "
                                f"takes {_fmt(cost)} s, more than the {_fmt(L.MAX_SECONDS)} s a "
                                "step may last (give it a cost, or a higher speed)")
        timeout = None
        if "timeout" in fields:
            timeout = self.seconds(fields["timeout"][1], f"{label}: timeout")
            if isinstance(until, Elapsed) and timeout < until.seconds:
                self.fail(fields["timeout"][1], f"{label}: timeout {_fmt(timeout)} s is shorter "
                                                f"than its elapsed {_fmt(until.seconds)} s")
        return Step(index, kind, source, target, float(heading), until, float(cost), cycle,
                    timeout, auto, node.line)

    def read_until(self, node: Node, label: str, key: tuple[str, str]) -> Until:
        what = f"{label}: until"
        fields = self.mapping(node, what, _UNTIL_KEYS)
        kinds = [k for k in _UNTIL_KINDS if k in fields]
        if len(kinds) != 1:
            found = ", ".join(kinds) if kinds else "none"
            self.fail(node, f"{what}: needs exactly one of elapsed, elapsed_as, crosses "
                            f"(found {found})")
        kind = kinds[0]
        if "going" in fields and kind != "crosses":
            self.fail(fields["going"][0], f"{what}: 'going' goes with 'crosses' only")
        if "default" in fields and kind != "elapsed_as":
            self.fail(fields["default"][0], f"{what}: 'default' goes with 'elapsed_as' only")
        value = fields[kind][1]
        if kind == "elapsed":
            return Elapsed(self.seconds(value, f"{what}: elapsed"))
        if kind == "crosses":
            depth = self.number(value, f"{what}: crosses", above=0.0, at_most=L.MAX_ISOBATH)
            going = None
            if "going" in fields:
                gnode = fields["going"][1]
                going = gnode.value if gnode.kind == "scalar" else None
                if going not in ("deeper", "shallower"):
                    self.fail(gnode, f"{what}: going must be 'deeper' or 'shallower', "
                                     f"got {gnode.describe()}")
            return Crosses(depth, going)
        if value.kind != "seq" or len(value.value) != 2:
            self.fail(value, f"{what}: elapsed_as: expected [from, to] naming a leg, got "
                             f"{value.describe()}")
        ref = (self.ident(value.value[0], f"{what}: elapsed_as"),
               self.ident(value.value[1], f"{what}: elapsed_as"))
        default = None
        if "default" in fields:
            default = self.seconds(fields["default"][1], f"{what}: default")
        self.references.append((label, key, ref, default is not None, value.line))
        return ElapsedAs(ref, default)

    def check_elapsed_as(self, steps: list[Step]) -> None:
        pairs = {s.key for s in steps}
        for label, key, ref, has_default, line in self.references:
            if ref not in pairs:
                self.fail(line, f"{label}: until: elapsed_as names {ref[0]} -> {ref[1]}, which "
                                "is no leg or transition of this mission")
            if ref == key and not has_default:
                self.fail(line, f"{label}: until: elapsed_as names this very step; it cannot "
                                "be measured before it runs (give a default)")

    def note_uncertified(self, node: Node, cycles, stability) -> None:
        """Warn of each cycle a ``stability:`` map does not say is certified: once one cycle
        is, ``survey all`` leaves the others out (:mod:`reasoning.planner`)."""
        certified = any(s.certified for s in stability.values())
        for cid, cycle in cycles.items():
            entry = stability.get(cid)
            if entry is None or not entry.certified:
                why = "not in the stability: map" if entry is None else "certified: false"
                effect = "survey all leaves it out" if certified else \
                    "no cycle is, so survey all plans them all"
                self.warnings.append(f"line {cycle.line}: cycle {cid} is not certified ({why}; "
                                     f"{effect}; see gozone certify)")

    def note_unused(self, zones, legs, transitions, start) -> None:
        used = {start}
        for s in list(legs) + list(transitions):
            used.add(s.source)
            used.add(s.target)
        for zid, z in zones.items():
            if zid not in used:
                self.warnings.append(f"line {z.line}: zone {zid} is in no leg or transition")


def _fmt(x: float) -> str:
    return f"{x:.15g}"  # enough digits that "at most 1e9, got 1000000001" reads right


