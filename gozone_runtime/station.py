"""The ground-station page: what the operator sees of a running mission, in a browser.

:class:`StationServer` serves, with the standard library's HTTP server in a thread of its own,
the page (``station_assets/``: one HTML file, one script, one style sheet, shipped with the
package: no CDN, no network at sea) and its data:

========================  ======================================================================
``GET /``                 the page (``?token=T`` lets its Abort button work)
``GET /api/static``       the mission: zones, the plan's legs, the bathymetry (a coarse grid and
                          its isobaths), the net (places, transitions)
``GET /api/live?since=N``  what changed: the state, track and depth points after the Nth, the
                          possible-positions set, events and alarms, the end and its report
``POST /abort``           the operator's abort; needs the token (header ``X-Gozone-Token``, or
                          ``{"token": T}``): 403 without it, and the mission goes on
``GET /log.mcap``         the run's MCAP log, once the run is over
========================  ======================================================================

The page polls ``/api/live`` every 200 ms, so a firing shows within half a second. Everything
but ``POST /abort`` is read-only.
"""

from __future__ import annotations

import json
import math
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Optional
from urllib.parse import parse_qs, urlparse

__all__ = ["Station", "StationServer", "ASSETS"]

#: The page's files, by URL path, with their media types.
ASSETS = {"/": ("index.html", "text/html; charset=utf-8"),
          "/index.html": ("index.html", "text/html; charset=utf-8"),
          "/station.js": ("station.js", "text/javascript; charset=utf-8"),
          "/station.css": ("station.css", "text/css; charset=utf-8")}

_GRID_MAX = 160  # cells a side of the bathymetry the page draws


def _finite(v):
    return v if isinstance(v, (int, float)) and math.isfinite(v) else None


class Station:
    """What the page shows, kept up to date by the live server (thread-safe)."""

    def __init__(self, net, mission=None, plan=None, bathymetry=None, mcap_path=None):
        self.net = net
        self.mcap_path = mcap_path
        self._lock = threading.Lock()
        self.track: list = []  # [t, east, north]
        self.depths: list = []  # [t, depth]
        self.events: list = []
        self.state: Optional[dict] = None
        self.where: Optional[dict] = None
        self.report: Optional[dict] = None
        self.ended = False
        self.version = 0
        self.static = self._static(net, mission, plan, bathymetry)

    @staticmethod
    def _static(net, mission, plan, bathymetry) -> dict:
        d: dict = {"name": getattr(mission, "name", net.name), "query": net.query,
                   "net": net.to_dict(), "zones": {}, "steps": [], "bathymetry": None,
                   "isobaths": {}}
        if mission is not None:
            d["zones"] = {z: [zone.east, zone.north] for z, zone in mission.zones.items()}
        if plan is not None:
            d["steps"] = [s.to_dict() for s in plan.steps]
        if bathymetry is not None:
            import numpy as np
            x, y, z = (np.asarray(a, dtype=float) for a in
                       (bathymetry.x, bathymetry.y, bathymetry.depths))
            sx, sy = max(1, len(x) // _GRID_MAX), max(1, len(y) // _GRID_MAX)
            zz = z[::sy, ::sx]
            d["bathymetry"] = {
                "x": [float(v) for v in x[::sx]], "y": [float(v) for v in y[::sy]],
                "depths": [[_finite(round(float(v), 3)) for v in row] for row in zz]}
            levels = sorted({float(s["until"]["crosses"]) for s in d["steps"]
                             if isinstance(s.get("until"), dict) and "crosses" in s["until"]})
            try:
                found = bathymetry.contours(levels) if levels else {}
            except Exception:  # a grid with nothing to contour: the page draws no isobath
                found = {}
            d["isobaths"] = {f"{lv:g}": [[[round(float(e), 2), round(float(n), 2)]
                                          for e, n in line] for line in lines]
                             for lv, lines in found.items()}
        return d

    # --- updates from the run -----------------------------------------------------------
    def add(self, topic: str, m: dict) -> None:
        with self._lock:
            self.version += 1
            if topic == "/gozone/track":
                self.track.append([m.get("t"), m["east"], m["north"]])
            elif topic == "/gozone/observation":
                if m.get("depth") is not None:
                    self.depths.append([m.get("t"), m["depth"]])
            elif topic == "/gozone/state":
                self.state = m
            elif topic == "/gozone/where":
                self.where = m
            elif topic == "/gozone/events":
                self.events.append(m)

    def set_report(self, report: dict) -> None:
        with self._lock:
            self.report = report
            self.version += 1

    def finish(self) -> None:
        with self._lock:
            self.ended = True
            self.version += 1

    def live(self, since_track: int = 0, since_depth: int = 0, since_event: int = 0) -> dict:
        with self._lock:
            return {"version": self.version, "state": self.state, "where": self.where,
                    "track": self.track[since_track:], "track_total": len(self.track),
                    "depths": self.depths[since_depth:], "depth_total": len(self.depths),
                    "events": self.events[since_event:], "event_total": len(self.events),
                    "ended": self.ended, "report": self.report if self.ended else None,
                    "log": "/log.mcap" if self.ended and self.mcap_path else None}


class StationServer:
    """The page's HTTP server, in a daemon thread."""

    def __init__(self, host: str, port: int, station: Station, live):
        handler = _handler(station, live)
        self._httpd = ThreadingHTTPServer((host, port), handler)
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever,
                                        kwargs={"poll_interval": 0.1},
                                        name="gozone-station", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()


def _asset(name: str) -> bytes:
    return resources.files("gozone_runtime").joinpath("station_assets", name).read_bytes()


def _handler(station: Station, live):
    class Handler(BaseHTTPRequestHandler):
        server_version = "gozone-station"

        def log_message(self, fmt, *args):  # quiet: the run's output is the mission's
            pass

        def _send(self, code: int, body: bytes, kind: str = "application/json") -> None:
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            # The page loads nothing from elsewhere, and says so to the browser.
            self.send_header("Content-Security-Policy",
                             "default-src 'self'; img-src 'self' data:; connect-src 'self'")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, code: int, value) -> None:
            self._send(code, json.dumps(value, allow_nan=False, default=str).encode())

        def do_GET(self):
            url = urlparse(self.path)
            if url.path in ASSETS:
                name, kind = ASSETS[url.path]
                return self._send(200, _asset(name), kind)
            if url.path == "/api/static":
                return self._json(200, station.static)
            if url.path == "/api/live":
                q = parse_qs(url.query)

                def n(key):
                    try:
                        return max(0, int(q.get(key, ["0"])[0]))
                    except ValueError:
                        return 0
                return self._json(200, station.live(n("track"), n("depth"), n("event")))
            if url.path == "/log.mcap" and station.ended and station.mcap_path:
                try:
                    data = Path(station.mcap_path).read_bytes()
                except OSError:
                    return self._json(404, {"error": "the log is gone"})
                return self._send(200, data, "application/octet-stream")
            return self._json(404, {"error": "not found"})

        def do_POST(self):
            url = urlparse(self.path)
            if url.path != "/abort":
                return self._json(404, {"error": "not found"})
            try:
                length = min(int(self.headers.get("Content-Length") or 0), 4096)
            except ValueError:
                length = 0
            raw = self.rfile.read(length) if length else b""
            token = self.headers.get("X-Gozone-Token")
            if token is None and raw:
                try:
                    body = json.loads(raw)
                    token = body.get("token") if isinstance(body, dict) else None
                except ValueError:
                    token = None
            ok = live.abort("the station", token)
            if ok is None:
                return self._json(int(HTTPStatus.FORBIDDEN),
                                  {"error": "abort refused: wrong or missing token"})
            if not ok:
                return self._json(int(HTTPStatus.CONFLICT),
                                  {"accepted": False, "error": "the mission is over"})
            return self._json(200, {"accepted": True})

    return Handler
