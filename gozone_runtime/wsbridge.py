"""Both names of the Foxglove WebSocket protocol on the live view's public port.

``foxglove-sdk`` accepts only the protocol's current name, ``foxglove.sdk.v1``; Lichtblick and
other clients written from the published specification ask for ``foxglove.websocket.v1``, the
same messages under the older name, and the SDK refuses them (HTTP 400). :class:`ProtocolBridge`
listens on the public port, reads each client's opening handshake, names the protocol the SDK
knows when the client offered the older name, hands the connection to the SDK's server on a
loopback port, answers the client with the name it asked for, and from then on copies bytes
both ways unchanged.

Each connection has its own two threads: a client that stops reading blocks only its own copy,
the SDK's queue for it fills and drops its oldest messages, and the supervisor never waits.
"""

from __future__ import annotations

import re
import socket
import threading
from typing import Optional

__all__ = ["ProtocolBridge", "CURRENT", "OLDER"]

CURRENT = "foxglove.sdk.v1"
OLDER = "foxglove.websocket.v1"
_HEADER = re.compile(rb"^(sec-websocket-protocol)\s*:\s*(.*)$", re.I)
_MAX_HEAD = 64 * 1024


def _read_head(sock) -> tuple[bytes, bytes]:
    """An HTTP head (up to the blank line) and whatever came after it."""
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = sock.recv(4096)
        if not chunk or len(data) > _MAX_HEAD:
            raise ConnectionError("no complete handshake")
        data += chunk
    end = data.index(b"\r\n\r\n") + 4
    return data[:end], data[end:]


def _protocols(head: bytes) -> list:
    out = []
    for line in head.split(b"\r\n")[1:]:
        m = _HEADER.match(line)
        if m:
            out += [p.strip().decode("latin-1") for p in m.group(2).split(b",") if p.strip()]
    return out


def _set_protocol(head: bytes, name: str) -> bytes:
    lines = head.split(b"\r\n")
    return b"\r\n".join(_HEADER.sub(lambda m: m.group(1) + b": " + name.encode(), line)
                        if _HEADER.match(line) else line for line in lines)


class ProtocolBridge:
    """Listen on ``(host, port)``; serve each client through the SDK's server on loopback
    ``upstream`` port.

    Raises
    ------
    OSError
        When ``(host, port)`` cannot be bound.
    """

    def __init__(self, host: str, port: int, upstream: int):
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self._sock = socket.socket(family, socket.SOCK_STREAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._sock.bind((host, port))
            self._sock.listen(16)
        except OSError:
            self._sock.close()
            raise
        self._sock.settimeout(0.2)
        self.upstream = upstream
        self.port = self._sock.getsockname()[1]
        self._stop = threading.Event()
        self._open: set = set()
        self._lock = threading.Lock()
        threading.Thread(target=self._accept, name="gozone-ws-bridge", daemon=True).start()

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                client, _ = self._sock.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            threading.Thread(target=self._serve, args=(client,), daemon=True,
                             name="gozone-ws-client").start()

    def _serve(self, client) -> None:
        upstream: Optional[socket.socket] = None
        try:
            client.settimeout(10.0)
            head, rest = _read_head(client)
            offered = _protocols(head)
            asked = OLDER if (OLDER in offered and CURRENT not in offered) else None
            if asked is not None:
                head = _set_protocol(head, CURRENT)
            upstream = socket.create_connection(("127.0.0.1", self.upstream), timeout=10.0)
            upstream.sendall(head + rest)
            answer, more = _read_head(upstream)
            if asked is not None:
                answer = _set_protocol(answer, asked)
            client.sendall(answer + more)
            client.settimeout(None)
            upstream.settimeout(None)
        except (OSError, ConnectionError):
            for s in (client, upstream):
                if s is not None:
                    s.close()
            return
        with self._lock:
            self._open.update((client, upstream))
        threading.Thread(target=self._copy, args=(upstream, client), daemon=True,
                         name="gozone-ws-down").start()
        self._copy(client, upstream)

    def _copy(self, src, dst) -> None:
        try:
            while True:
                data = src.recv(65536)
                if not data:
                    break
                dst.sendall(data)
        except OSError:
            pass
        finally:
            for s in (src, dst):
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()
                with self._lock:
                    self._open.discard(s)

    def stop(self) -> None:
        self._stop.set()
        self._sock.close()
        with self._lock:
            open_now = list(self._open)
        for s in open_now:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()
