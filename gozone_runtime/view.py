"""How a run is seen: its MCAP log and its live view, put together for the flight commands.

:func:`open_view` builds the :class:`~gozone_runtime.telemetry.Telemetry` of a run with its
sinks: an MCAP log (:class:`~gozone_runtime.mcaplog.McapLog`) when a path is given, the live
server (:class:`~gozone_runtime.live.LiveServer`: Foxglove WebSocket and the ground-station page)
when an address is given. Both see the same channels (DESIGN section 12).
"""

from __future__ import annotations

import json
import os
from typing import Optional

from .telemetry import Telemetry, step_extent

__all__ = ["open_view", "mcap_beside", "parse_live"]


def mcap_beside(journal: str, resume: bool = False) -> str:
    """The MCAP log that ``run`` writes beside its journal: ``JOURNAL`` without its extension,
    ``.mcap``; a resumed run writes the next free ``.N.mcap`` (the first run's log stays)."""
    base = os.path.splitext(journal)[0]
    path = base + ".mcap"
    n = 2
    while resume and os.path.exists(path):
        path = f"{base}.{n}.mcap"
        n += 1
    return path


def parse_live(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); the host is loopback unless named.

    Raises
    ------
    ValueError
        Not a port in 1..65534 (the station takes PORT+1), or an empty host.
    """
    host, sep, port = str(text).rpartition(":")
    if not sep:
        host = "127.0.0.1"
    elif not host:
        raise ValueError(f"expected [HOST:]PORT, got {text!r}: the host is empty")
    host = host.strip("[]")  # [::1]:8765
    try:
        p = int(port)
    except ValueError:
        raise ValueError(f"expected [HOST:]PORT, got {text!r}") from None
    if not 1 <= p <= 65534:
        raise ValueError(f"the port must be in 1..65534 (the station serves PORT+1), got {p}")
    return host, p


def _jsonable(value):
    try:
        json.dumps(value)
        return value
    except (TypeError, ValueError):
        if isinstance(value, (list, tuple)):
            return [_jsonable(v) for v in value]
        return str(value)


def _world(plan, mission, bathymetry, fallback):
    """The possible-positions sets of the proof in the world on ``bathymetry``; ``fallback``
    when the proof cannot run here (it names what it could not do in no verdict: the view
    only draws)."""
    try:
        from petri.world import prove_world
    except ImportError:  # an older tree without the proof
        return fallback
    try:
        proof = prove_world(plan, bathymetry, mission=mission,
                            zones={z: (v.east, v.north) for z, v in mission.zones.items()})
    except Exception:  # noqa: BLE001 - the view shows the plan's boxes instead; validate
        return fallback  # is where the proof's own errors are reported
    from .telemetry import world_where
    return world_where(proof, fallback)


def open_view(net, plan, mission, *, mission_path=None, bathymetry=None, bathymetry_path=None,
              mcap_path=None, live: Optional[tuple] = None, token: Optional[str] = None,
              seed=None, options: Optional[dict] = None, where=None,
              sensors=("echosounder", "compass")) -> Telemetry:
    """The telemetry of a run with its MCAP log and live server.

    Parameters
    ----------
    net, plan, mission
        The validated mission net, its plan and the mission.
    mission_path, bathymetry_path : path, optional
        Attached to the log as they are on disk.
    bathymetry : Bathymetry, optional
        Drawn by the station (its isobaths).
    mcap_path : path, optional
    live : (host, port), optional
    token : str, optional
        The live view's session token (default: a fresh random one).
    seed, options, sensors
        The log's metadata (``gozone``: version, seed, options as JSON, the sensors the
        supervisor watches: a replay watches the same).
    where : callable, optional
        The possible-positions set (default: the proof in the world's cells when there is a
        bathymetry, :func:`~gozone_runtime.telemetry.world_where`, and for the steps it did
        not reach :func:`~gozone_runtime.telemetry.step_extent`).

    Raises
    ------
    OSError
        The log cannot be written, or the live ports cannot be bound.
    """
    from .mcaplog import McapLog, _version, run_attachments

    sinks = []
    try:
        if mcap_path is not None:
            meta = {"gozone": {"version": _version(), "seed": "" if seed is None else str(seed),
                               "mission": mission.name, "query": net.query,
                               "sensors": list(sensors),
                               "options": _jsonable(options or {})}}
            sinks.append(McapLog(mcap_path, meta, run_attachments(mission_path, plan, net,
                                                                  bathymetry_path)))
        if where is None:
            where = step_extent(plan, mission)
            if bathymetry is not None:
                where = _world(plan, mission, bathymetry, where)
        tele = Telemetry(net, plan, sinks, where=where)
        if live is not None:
            from .live import LiveServer
            server = LiveServer(live[0], live[1], tele, token=token, mission=mission,
                                plan=plan, bathymetry=bathymetry, mcap_path=mcap_path)
            sinks.append(server)
            tele.sinks.append(server)
            tele.live = server
        else:
            tele.live = None
    except BaseException:
        for s in sinks:
            s.close()
        raise
    return tele
