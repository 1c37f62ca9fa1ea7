"""The live view of a run: the Foxglove WebSocket stream and the ground-station page.

:class:`LiveServer` is a :class:`~gozone_runtime.telemetry.Sink` (DESIGN section 12). It serves
the telemetry channels over the Foxglove WebSocket protocol with ``foxglove-sdk`` on
``ws://HOST:PORT`` (Foxglove and Lichtblick connect there, under either name of the protocol,
``foxglove.sdk.v1`` or ``foxglove.websocket.v1``: :mod:`gozone_runtime.wsbridge`), and
Go-Zone's own ground-station page over HTTP on PORT+1 (:mod:`gozone_runtime.station`). The
host is 127.0.0.1 unless named.

Abort is the only thing a viewer can do, and it needs the session token: the Foxglove service
``/gozone/abort`` (request ``{"token": T}``) and ``POST /abort`` on the page's server. An abort
becomes the net's abort at the supervisor's next observation (:meth:`Supervisor.request_abort`).

A viewer never slows the supervisor: publishing hands the message to the SDK's own threads,
whose per-client queue drops the oldest data when a client does not read (``backlog``
messages), and the page's server keeps a copy of what it shows under a lock that publishing
holds only to append.
"""

from __future__ import annotations

import json
import secrets
from typing import Optional

from .telemetry import CHANNELS, SCHEMAS

__all__ = ["LiveServer", "LiveError"]

#: Messages queued per Foxglove client before the oldest are dropped.
BACKLOG = 256


class LiveError(OSError):
    """The live view cannot start (a port taken, the SDK missing)."""


class LiveServer:
    """Serve a run live: Foxglove WebSocket on ``port``, the station page on ``port + 1``.

    Parameters
    ----------
    host : str
    port : int
    telemetry : Telemetry
        The run's telemetry (its :meth:`~Telemetry.request_abort` is the abort).
    token : str, optional
        The session token (default: 16 random bytes, URL-safe).
    mission, plan, bathymetry
        What the page draws under the run.
    mcap_path : path, optional
        The run's log, linked from the page once the run is over.
    """

    def __init__(self, host: str, port: int, telemetry, *, token: Optional[str] = None,
                 mission=None, plan=None, bathymetry=None, mcap_path=None):
        from .station import Station, StationServer

        self.host, self.port = host, int(port)
        self.token = token or secrets.token_urlsafe(16)
        self.telemetry = telemetry
        self.aborts: list = []  # (source, accepted) of every abort asked
        self.station = Station(telemetry.net, mission, plan, bathymetry, mcap_path)
        self._ws = None
        self._channels = {}
        try:
            self._start_foxglove()
        except LiveError:
            raise
        except Exception as exc:  # the SDK raises RuntimeError for a port in use
            raise LiveError(f"cannot serve Foxglove on {host}:{port}: {exc}") from None
        try:
            self._http = StationServer(host, self.port + 1, self.station, self)
        except OSError as exc:
            self._bridge.stop()
            self._ws.stop()
            raise LiveError(f"cannot serve the station on {host}:{self.port + 1}: "
                            f"{exc.strerror or exc}") from None
        self.closed = False

    # --- Foxglove ---------------------------------------------------------------------
    def _start_foxglove(self) -> None:
        try:
            import foxglove
            from foxglove import (Channel, Context, MessageSchema, Schema, Service,
                                  ServiceSchema)
            from foxglove.websocket import Capability
        except ImportError as exc:
            raise LiveError(f"--live needs foxglove-sdk: pip install foxglove-sdk ({exc})") \
                from None
        self._ctx = Context()
        for topic in CHANNELS:
            self._channels[topic] = Channel(topic, schema=SCHEMAS[topic], context=self._ctx)

        def schema(name, props):
            data = json.dumps({"type": "object", "title": name, "properties": props}).encode()
            return MessageSchema(encoding="json",
                                 schema=Schema(name=name, encoding="jsonschema", data=data))

        def abort(request) -> bytes:
            try:
                body = json.loads(bytes(request.payload) or b"{}")
            except ValueError:
                body = {}
            ok = self.abort("a Foxglove client", body.get("token") if isinstance(body, dict)
                            else None)
            if ok is None:
                raise PermissionError("wrong or missing token")
            return json.dumps({"accepted": ok}).encode()

        service = Service("/gozone/abort", schema=ServiceSchema(
            name="gozone.Abort", request=schema("gozone.AbortRequest",
                                                {"token": {"type": "string"}}),
            response=schema("gozone.AbortResponse", {"accepted": {"type": "boolean"}})),
            handler=abort)
        # The SDK's server on a loopback port of its own; the public port is the bridge's,
        # which lets clients in under either name of the protocol (gozone_runtime.wsbridge).
        self._ws = foxglove.start_server(name="gozone", host="127.0.0.1", port=0,
                                         capabilities=[Capability.Services],
                                         supported_encodings=["json"], services=[service],
                                         context=self._ctx, message_backlog_size=BACKLOG)
        from .wsbridge import ProtocolBridge
        try:
            self._bridge = ProtocolBridge(self.host, self.port, int(self._ws.port))
        except OSError as exc:
            self._ws.stop()
            raise LiveError(f"cannot serve Foxglove on {self.host}:{self.port}: "
                            f"{exc.strerror or exc}") from None

    # --- the sink ---------------------------------------------------------------------
    def publish(self, topic: str, log_time: int, message: dict) -> None:
        if self.closed:
            return
        self._channels[topic].log(message, log_time=log_time)
        self.station.add(topic, message)

    def report(self, report: dict) -> None:
        """The final report, shown by the page after the end."""
        self.station.set_report(report)

    def close(self) -> None:
        """The run is over: the page shows the end; the servers stay up until :meth:`stop`."""
        self.station.finish()

    def stop(self) -> None:
        """Stop both servers."""
        if self.closed:
            return
        self.closed = True
        self._http.stop()
        self._bridge.stop()
        if self._ws is not None:
            self._ws.stop()

    # --- abort ------------------------------------------------------------------------
    def check_token(self, token) -> bool:
        return isinstance(token, str) and secrets.compare_digest(token, self.token)

    def abort(self, source: str, token) -> Optional[bool]:
        """An operator's abort: None for a wrong token (refused), else whether a running
        mission took it."""
        if not self.check_token(token):
            self.aborts.append((source, None))
            return None
        ok = self.telemetry.request_abort(source)
        self.aborts.append((source, ok))
        return ok

    @property
    def ws_url(self) -> str:
        return f"ws://{_url_host(self.host)}:{self.port}"

    @property
    def station_url(self) -> str:
        return f"http://{_url_host(self.host)}:{self.port + 1}/?token={self.token}"

    def banner(self) -> str:
        """The line printed at start."""
        return f"live: {self.ws_url}  station: {self.station_url}"


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host
