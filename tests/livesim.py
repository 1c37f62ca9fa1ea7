"""Helpers of the live tests: a `gozone simulate --live` in a child process, and a Foxglove
WebSocket client written from the protocol's specification (not the SDK's)."""

from __future__ import annotations

import json
import os
import re
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"
# The SDK speaks the protocol under its new name (the same messages as foxglove.websocket.v1).
SUBPROTOCOL = "foxglove.sdk.v1"


def free_port_pair() -> int:
    """A port P with P and P + 1 free on loopback (the stream and the station)."""
    for _ in range(50):
        with socket.socket() as a:
            a.bind(("127.0.0.1", 0))
            p = a.getsockname()[1]
            if p >= 65534:
                continue
            with socket.socket() as b:
                try:
                    b.bind(("127.0.0.1", p + 1))
                except OSError:
                    continue
            return p
    raise RuntimeError("no two consecutive free ports")


class LiveRun:
    """``gozone simulate MISSION QUERY --live PORT ...`` in a child process."""

    def __init__(self, query: str, *args, mission=TY_COLO, realtime: float = 20.0,
                 linger: float = 1.0, cwd=None):
        self.port = free_port_pair()
        env = dict(os.environ)
        env.pop("GOZONE_DEBUG", None)
        cmd = [sys.executable, "-m", "cli", "simulate", str(mission), query,
               "--live", str(self.port), "--realtime", str(realtime), "--linger", str(linger),
               *map(str, args)]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, cwd=cwd, env=env)
        self.lines: list = []
        self.banner = None
        # with --json the banner goes to stderr: stdout holds one JSON document
        self._json = "--json" in args
        stream = self.proc.stderr if self._json else self.proc.stdout
        end = time.monotonic() + 120
        while time.monotonic() < end:
            line = stream.readline()
            if not line:
                break
            self.lines.append(line)
            if line.startswith("live: ws://"):
                self.banner = line.strip()
                break
        if self.banner is None:
            err = self.proc.communicate()[1] if self.proc.poll() is not None else ""
            self.kill()
            raise RuntimeError(f"no live banner: {''.join(self.lines)} {err}")
        m = re.fullmatch(r"live: (ws://[^ ]+)  station: (http://[^ ]+/\?token=(\S+))",
                         self.banner)
        assert m, self.banner
        self.ws_url, self.station_url, self.token = m.group(1), m.group(2), m.group(3)
        self.http = self.station_url.split("/?")[0]

    def wait(self, timeout: float = 120.0):
        out, err = self.proc.communicate(timeout=timeout)
        if self._json:
            return self.proc.returncode, out, "".join(self.lines) + err
        return self.proc.returncode, "".join(self.lines) + out, err

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


class FoxgloveClient:
    """A Foxglove WebSocket protocol (v1) client on ``websockets``' synchronous API."""

    def __init__(self, url: str, timeout: float = 20.0, subprotocols=None):
        from websockets.sync.client import connect
        subprotocols = subprotocols or [SUBPROTOCOL, "foxglove.websocket.v1"]
        end = time.monotonic() + timeout
        while True:
            try:
                self.ws = connect(url, subprotocols=subprotocols,
                                  open_timeout=5,
                                  max_size=None).__enter__()  # closed by close()
                break
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.1)
        self.channels: dict = {}  # id -> advertised channel
        self.services: dict = {}  # name -> advertised service
        self.server_info = None
        self.messages: list = []  # (topic, timestamp, message)
        self.failures: list = []
        self.responses: dict = {}  # call id -> payload
        self._subs: dict = {}
        self._call = 0

    def _handle(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg.get("op")
            if op == "serverInfo":
                self.server_info = msg
            elif op == "advertise":
                for c in msg["channels"]:
                    self.channels[c["id"]] = c
            elif op == "advertiseServices":
                for s in msg["services"]:
                    self.services[s["name"]] = s
            elif op == "serviceCallFailure":
                self.failures.append(msg)
            return
        opcode = frame[0]
        if opcode == 0x01:  # message data: subscription id, timestamp, payload
            sub, stamp = struct.unpack_from("<IQ", frame, 1)
            topic = self.channels[self._subs[sub]]["topic"]
            self.messages.append((topic, stamp, json.loads(frame[13:])))
        elif opcode == 0x03:  # service call response
            service, call, n = struct.unpack_from("<III", frame, 1)
            self.responses[call] = bytes(frame[13 + n:])

    def pump(self, seconds: float, until=None) -> None:
        """Read frames for ``seconds`` or until ``until()`` holds."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if until is not None and until():
                return
            try:
                frame = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            self._handle(frame)

    def subscribe_all(self) -> None:
        subs = []
        for k, cid in enumerate(sorted(self.channels), 1):
            self._subs[k] = cid
            subs.append({"id": k, "channelId": cid})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def call(self, name: str, request: dict) -> int:
        self._call += 1
        service = self.services[name]
        enc = b"json"
        self.ws.send(struct.pack("<BIII", 0x02, service["id"], self._call, len(enc)) + enc
                     + json.dumps(request).encode())
        return self._call

    def close(self) -> None:
        self.ws.close()


class StalledViewer:
    """A client that subscribes to every channel and then never reads a byte: a viewer on a
    dead link. Raw sockets, a small receive buffer, so the server's sends back up at once."""

    def __init__(self, port: int, timeout: float = 20.0):
        import base64
        end = time.monotonic() + timeout
        while True:
            try:
                self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
                break
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.1)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                           f"Sec-WebSocket-Version: 13\r\n"
                           f"Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            head += self.sock.recv(1)
        assert b" 101 " in head.split(b"\r\n")[0], head
        # Read the text frames up to the advertisement (to learn the channel ids), then stop.
        ids, deadline = [], time.monotonic() + timeout
        while not ids and time.monotonic() < deadline:
            opcode, payload = self._frame()
            if opcode == 1:
                msg = json.loads(payload)
                if msg.get("op") == "advertise":
                    ids = [c["id"] for c in msg["channels"]]
        self.channels = ids
        self._send_text(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": k, "channelId": c} for k, c in enumerate(ids, 1)]}))

    def _frame(self):
        def exact(n):
            b = b""
            while len(b) < n:
                chunk = self.sock.recv(n - len(b))
                if not chunk:
                    raise ConnectionError("closed")
                b += chunk
            return b
        b0, b1 = exact(2)
        n = b1 & 0x7F
        if n == 126:
            n = struct.unpack(">H", exact(2))[0]
        elif n == 127:
            n = struct.unpack(">Q", exact(8))[0]
        return b0 & 0x0F, exact(n)

    def _send_text(self, text: str) -> None:
        data = text.encode()
        mask = os.urandom(4)
        head = bytes([0x81])
        if len(data) < 126:
            head += bytes([0x80 | len(data)])
        else:
            head += bytes([0x80 | 126]) + struct.pack(">H", len(data))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def close(self) -> None:
        self.sock.close()


def post(url: str, body: bytes = b"", headers=None):
    """POST with urllib; (status, parsed JSON body)."""
    import urllib.error
    import urllib.request
    req = urllib.request.Request(url, data=body, method="POST", headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read() or b"{}")
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"{}")


def get_json(url: str):
    import urllib.request
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.loads(r.read())


