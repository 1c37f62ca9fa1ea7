"""What a running mission shows: the channels of its MCAP log and of its live stream.

DESIGN section 12. One :class:`Telemetry` watches a run (the supervisor after each observation,
the simulator's true position when there is one) and hands JSON messages to its *sinks*: the
MCAP log (:mod:`gozone_runtime.mcaplog`) and the live server (:mod:`gozone_runtime.live`).
Every sink gets the same messages on the same channels:

=====================  ==========================================================================
channel                message
=====================  ==========================================================================
/gozone/state          t, time, step, from, to, place, marking, commanded heading and speed,
                       status (running, paused, done, aborted), abort_reason, the step's until,
                       where (the set of possible positions the supervisor keeps on line:
                       extent, cells; null without a bathymetry)
/gozone/observation    t, depth, heading, manual, the readings' own stamps (the vehicle's sample
                       numbers, when it has them), which readings were fresh (present, and a
                       new sample: a new stamp, or new by the transport when there is none),
                       abort_request when the operator's abort fired on it
/gozone/where          the possible-positions set of the step: extent [[e0, n0], [e1, n1]],
                       cells, a GeoJSON polygon, and ``source`` saying what computed it
/gozone/track          the simulator's true position (absent on a vehicle)
/gozone/events         firings (kind ``fire``), the supervisor's events (faults, clock alarms,
                       the operator's abort), and ``end`` with the final status
=====================  ==========================================================================

The state goes out at every firing and at most once a second of run time in between; the
observation and the track at every observation. Message times are the run's own clock (the
simulator's true time, a real vehicle's host time) from the wall-clock time of the start, so a
log's timeline reads as a date in Foxglove; the messages carry the vehicle's clock ``t``.

The possible-positions set comes from a ``where`` callable (``where(step, supervisor) -> dict``):
:func:`world_where` gives the proof in the world's cells, :func:`step_extent` what a plan alone
can say (a box, not a proof).
"""

from __future__ import annotations

import math
import threading
import time as _time
from typing import Callable, Iterable, Optional, Protocol

__all__ = ["Telemetry", "Sink", "CHANNELS", "SCHEMAS", "step_extent", "world_where"]

_NUM = {"type": ["number", "null"]}
_STR = {"type": ["string", "null"]}
_INT = {"type": ["integer", "null"]}
_BOOL = {"type": "boolean"}


def _schema(title: str, properties: dict, required: Iterable[str]) -> dict:
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title,
            "type": "object", "properties": properties, "required": list(required)}


#: The JSON Schema of each channel (MCAP schema encoding ``jsonschema``).
SCHEMAS = {
    "/gozone/state": _schema("gozone.State", {
        "t": _NUM, "time": {"type": "number"}, "step": _INT, "from": _STR, "to": _STR,
        "place": {"type": "string"}, "marking": {"type": "object",
                                                 "additionalProperties": {"type": "integer"}},
        "heading": _NUM, "speed": {"type": "number"},
        "status": {"enum": ["running", "paused", "done", "aborted"]},
        "abort_reason": _STR, "until": {"type": ["object", "null"]},
        "last_firing": {"type": ["object", "null"]},
        "where": {"type": ["object", "null"], "properties": {
            "extent": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
            "cells": {"type": "integer"}}}},
        ["t", "time", "step", "place", "marking", "heading", "speed", "status"]),
    "/gozone/observation": _schema("gozone.Observation", {
        "t": _NUM, "depth": _NUM, "heading": _NUM, "manual": _BOOL,
        "fresh": {"type": "object", "properties": {"echosounder": _BOOL, "compass": _BOOL}},
        "depth_stamp": _NUM, "heading_stamp": _NUM,
        "abort_request": _STR}, ["t", "depth", "heading", "manual", "fresh"]),
    "/gozone/where": _schema("gozone.Where", {
        "t": _NUM, "step": _INT, "source": {"type": "string"}, "proved": _BOOL,
        "extent": {"type": ["array", "null"], "items": {"type": "array",
                                                        "items": {"type": "number"}}},
        "cells": {"type": "array"}, "cell_size": _NUM,
        "polygon": {"type": ["object", "null"]}}, ["t", "step", "source", "extent"]),
    "/gozone/track": _schema("gozone.Track", {
        "t": _NUM, "east": {"type": "number"}, "north": {"type": "number"},
        "heading": _NUM, "depth": _NUM}, ["t", "east", "north"]),
    "/gozone/events": _schema("gozone.Event", {
        "t": _NUM, "time": _NUM, "kind": {"type": "string"}, "message": {"type": "string"},
        "transition": _STR, "step": _INT, "to": _STR, "status": _STR, "cause": _STR},
        ["t", "kind", "message"]),
}

#: The channels, in the order they are advertised.
CHANNELS = tuple(SCHEMAS)


class Sink(Protocol):
    """Where messages go: an MCAP log, a live server."""

    def publish(self, topic: str, log_time: int, message: dict) -> None:
        """One message on a channel, ``log_time`` in nanoseconds."""

    def close(self) -> None:
        """The run is over."""


def _num(v) -> Optional[float]:
    if v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def step_extent(plan, mission) -> Callable:
    """A ``where`` callable from a plan alone: the box around the step's two zones, padded by
    the start error (``safety.errors.start``). Not a proof: ``source`` is ``plan`` and
    ``proved`` false, until the proof in the world computes the set."""
    zones = mission.zones
    errors = getattr(getattr(mission, "safety", None), "errors", None)
    pad = float(getattr(errors, "start", 5.0) or 5.0)
    steps = {i: s for i, s in enumerate(plan.steps, 1)}

    def where(step: Optional[int], supervisor) -> Optional[dict]:
        s = steps.get(step)
        if s is None:
            return None
        a, b = zones[s.source], zones[s.target]
        e0, e1 = min(a.east, b.east) - pad, max(a.east, b.east) + pad
        n0, n1 = min(a.north, b.north) - pad, max(a.north, b.north) + pad
        ring = [[e0, n0], [e1, n0], [e1, n1], [e0, n1], [e0, n0]]
        return {"source": "plan", "proved": False, "extent": [[e0, n0], [e1, n1]],
                "cells": [], "cell_size": None,
                "polygon": {"type": "Polygon", "coordinates": [ring]}}
    return where


#: The most cells a ``/gozone/where`` message lists (beyond: the extent and the polygon only).
MAX_CELLS = 20000


def world_where(proof, fallback: Optional[Callable] = None) -> Callable:
    """A ``where`` callable from the proof in the world (:func:`petri.world.prove_world`):
    the step's raster of possible cells, its extent and the extent's polygon, ``source``
    ``world`` and ``proved`` true (a guaranteed over-approximation under the mission's
    ``safety.errors``). Steps the proof did not reach (it stops at an unsafe step) go to
    ``fallback`` (e.g. :func:`step_extent`)."""
    import numpy as np

    raster = proof.raster
    by_step = {sw.step: sw for sw in proof.steps}

    def where(step: Optional[int], supervisor) -> Optional[dict]:
        sw = by_step.get(step)
        if sw is None or sw.cells is None or sw.extent is None:
            return fallback(step, supervisor) if fallback is not None else None
        (e0, n0), (e1, n1) = ((float(a), float(b)) for a, b in sw.extent)
        rows, cols = np.nonzero(sw.cells)
        dx, dy = raster.cell
        cells = []
        if len(rows) <= MAX_CELLS:
            cells = [[round(raster.x0 + i * dx, 3), round(raster.y0 + j * dy, 3)]
                     for j, i in zip(rows.tolist(), cols.tolist())]
        ring = [[e0, n0], [e1, n0], [e1, n1], [e0, n1], [e0, n0]]
        return {"source": "world", "proved": True, "extent": [[e0, n0], [e1, n1]],
                "cells": cells, "cell_size": float(dx),
                "polygon": {"type": "Polygon", "coordinates": [ring]}}
    return where


class Telemetry:
    """Turn a run into channel messages for ``sinks``.

    Parameters
    ----------
    net : MissionNet
    plan : Plan, optional
        For each step's ``from``, ``to`` and ``until`` in the state.
    sinks : list of Sink
    where : callable, optional
        ``where(step, supervisor) -> dict | None``: the possible-positions set.
    clock : callable, optional
        The run's time in seconds (default: the host's monotonic clock).
    state_every : float
        Seconds of run time between two state messages without a firing.
    """

    def __init__(self, net, plan=None, sinks=(), *, where: Optional[Callable] = None,
                 clock: Optional[Callable[[], float]] = None, state_every: float = 1.0):
        self.net = net
        self.sinks = list(sinks)
        self.where = where
        self.clock = clock or _time.monotonic
        self.state_every = state_every
        self._steps = {}
        if plan is not None:
            for i, s in enumerate(plan.steps, 1):
                d = s.to_dict() if hasattr(s, "to_dict") else dict(s)
                self._steps[i] = {"from": d.get("from"), "to": d.get("to"),
                                  "until": d.get("until")}
        self._epoch = int(_time.time() * 1e9)
        self._t0: Optional[float] = None
        self._fired = self._events = 0
        self._last_state: Optional[float] = None
        self._where_step: object = object()
        self._last = {"echosounder": None, "compass": None}
        self._lock = threading.Lock()
        self.supervisor = None
        self.closed = False

    # --- the run --------------------------------------------------------------------
    def attach(self, supervisor) -> None:
        """The run's supervisor (the live server's abort goes to it)."""
        self.supervisor = supervisor
        self._fired = len(supervisor.fired)  # a resumed run's old firings are not news
        self._events = len(supervisor.events)

    def request_abort(self, source: str) -> bool:
        """The operator's abort (from ``source``: the station, a Foxglove client); False when
        there is no running mission to abort."""
        sup = self.supervisor
        if sup is None or sup.finished or self.closed:
            return False
        sup.request_abort("operator", f"abort requested from {source}")
        return True

    def _now(self) -> int:
        t = self.clock()
        if self._t0 is None:
            self._t0 = t
        return self._epoch + int(round((t - self._t0) * 1e9))

    def _publish(self, topic: str, stamp: int, message: dict) -> None:
        for s in self.sinks:
            s.publish(topic, stamp, message)

    def observe(self, obs, cmd, supervisor, position: Optional[tuple] = None) -> None:
        """After the supervisor answered ``obs`` with ``cmd``: what changed, to the sinks.
        ``position`` (east, north) is the simulator's true position, None on a vehicle."""
        if self.supervisor is None:
            self.attach(supervisor)
        with self._lock:
            stamp = self._now()
            new_fired = supervisor.fired[self._fired:]
            new_events = supervisor.events[self._events:]
            self._fired += len(new_fired)
            self._events += len(new_events)
            depth, heading = _num(obs.depth), _num(obs.heading)
            stamps = {"echosounder": _num(getattr(obs, "depth_stamp", None)),
                      "compass": _num(getattr(obs, "heading_stamp", None))}
            # fresh as the supervisor judges it: a reading, and a new sample by its stamp (by
            # the transport when it has none), never by its value
            fresh = {}
            for sensor, value in (("echosounder", depth), ("compass", heading)):
                sample = stamps[sensor]
                fresh[sensor] = (value is not None and (sensor != "echosounder" or value >= 0)
                                 and (sample is None or sample != self._last[sensor]))
                if value is not None:
                    self._last[sensor] = sample
            o = {"t": _num(obs.t), "depth": depth, "heading": heading,
                 "manual": bool(obs.manual), "fresh": fresh,
                 "depth_stamp": stamps["echosounder"], "heading_stamp": stamps["compass"]}
            if any(e["kind"] == "operator_abort" for e in new_events):
                o["abort_request"] = supervisor.abort_reason or "operator"
            self._publish("/gozone/observation", stamp, o)
            if position is not None and None not in position:
                self._publish("/gozone/track", stamp, {
                    "t": _num(obs.t), "east": float(position[0]), "north": float(position[1]),
                    "heading": heading, "depth": depth})
            for e in new_events:
                self._publish("/gozone/events", stamp, {
                    "t": _num(e.get("t")), "time": supervisor.time, "kind": e["kind"],
                    "message": e["message"]})
            for f in new_fired:
                self._publish("/gozone/events", stamp, {
                    "t": _num(f.get("t")), "time": f.get("time"), "kind": "fire",
                    "message": f"{f['transition']} (step {f['step']}) -> {f['to']}",
                    "transition": f["transition"], "step": f["step"], "to": f["to"]})
            run_t = self.clock()
            if (new_fired or self._last_state is None
                    or run_t - self._last_state >= self.state_every):
                self._last_state = run_t
                self._publish("/gozone/state", stamp, self.state(supervisor, obs.t))
            step = supervisor.step_number
            if self.where is not None and step != self._where_step:
                self._where_step = step
                w = self.where(step, supervisor)
                if w is not None:
                    self._publish("/gozone/where", stamp, {"t": _num(obs.t), "step": step, **w})

    def state(self, supervisor, t=None) -> dict:
        """The ``/gozone/state`` message of ``supervisor`` now."""
        c = supervisor.command
        step = supervisor.step_number
        info = self._steps.get(step, {})
        where = getattr(supervisor, "where", None)  # the set kept on line: where it can be
        place = self.net.places.get(supervisor.place)
        if supervisor.done:
            status = "done"
        elif supervisor.aborted:
            status = "aborted"
        else:
            status = "paused" if supervisor.paused else "running"
        return {"t": _num(t), "time": supervisor.time, "step": step,
                "from": info.get("from", getattr(place, "source", None)),
                "to": info.get("to", getattr(place, "target", None)),
                "place": supervisor.place,
                "marking": {p: n for p, n in supervisor.marking.items() if n},
                "heading": _num(c.heading), "speed": float(c.speed), "status": status,
                "abort_reason": supervisor.abort_reason, "until": info.get("until"),
                "last_firing": supervisor.fired[-1] if supervisor.fired else None,
                "where": where.summary() if where is not None else None}

    def end(self, status: str, cause: Optional[str] = None, report: Optional[dict] = None,
            supervisor=None) -> None:
        """The run is over: the last state, an ``end`` event, and every sink closed."""
        with self._lock:
            if self.closed:
                return
            stamp = self._now()
            sup = supervisor or self.supervisor
            if sup is not None:
                for e in sup.events[self._events:]:
                    self._publish("/gozone/events", stamp, {
                        "t": _num(e.get("t")), "time": sup.time, "kind": e["kind"],
                        "message": e["message"]})
                self._events = len(sup.events)
                self._publish("/gozone/state", stamp, self.state(sup, sup.last_t))
            msg = f"mission {status}" + (f" ({cause})" if cause else "")
            self._publish("/gozone/events", stamp, {
                "t": _num(sup.last_t) if sup is not None else None,
                "time": sup.time if sup is not None else None, "kind": "end",
                "message": msg, "status": status, "cause": cause})
            self.closed = True
            for s in self.sinks:
                if report is not None and hasattr(s, "report"):
                    s.report(report)
                s.close()
