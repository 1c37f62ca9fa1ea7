"""A run's MCAP log: the telemetry channels, the mission's files, the options (DESIGN 12).

:class:`McapLog` is a :class:`~gozone_runtime.telemetry.Sink` that writes an MCAP file with the
``mcap`` library: the channels of :mod:`gozone_runtime.telemetry` in JSON encoding, each with
its JSON Schema, so that Foxglove and Lichtblick open the file unchanged; the mission file as it
was, the plan JSON, the net's PNML and the bathymetry as attachments; the program version, the
seed and the options as metadata (``gozone``).

Crash safety. Messages are written unchunked, each one handed to the operating system at once
(the file is fsynced when it is closed; the journal, fsynced at every firing, is the durable
record a resume reads): a run killed mid-way leaves a file with no summary and no footer whose
every complete message is still there. :func:`read_log` reads such
a file up to its last complete record and says it was cut (:attr:`LogRecord.cut`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from .telemetry import CHANNELS, SCHEMAS

__all__ = ["McapLog", "read_log", "run_attachments", "LogRecord", "LogError", "PROFILE"]

#: The MCAP header's profile: none of the well-known ones (the channels are JSON).
PROFILE = ""


class LogError(ValueError):
    """An MCAP file that cannot be read at all (``str`` names the file)."""


class McapLog:
    """An MCAP log being written.

    Parameters
    ----------
    path : path
    metadata : dict, optional
        ``{name: {key: value}}``; values that are not strings are written as JSON.
    attachments : list of (name, media_type, bytes), optional

    Raises
    ------
    OSError
        When the file cannot be opened.
    """

    def __init__(self, path, metadata: Optional[dict] = None, attachments=()):
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        self._f = open(self.path, "wb")
        self._w = Writer(self._f, use_chunking=False, compression=CompressionType.NONE)
        self._w.start(profile=PROFILE, library=f"gozone {_version()}")
        self._channel = {}
        for topic in CHANNELS:
            sid = self._w.register_schema(SCHEMAS[topic]["title"], "jsonschema",
                                          json.dumps(SCHEMAS[topic]).encode())
            self._channel[topic] = self._w.register_channel(topic, "json", sid)
        self._seq = 0
        for name, values in (metadata or {}).items():
            self._w.add_metadata(name, {str(k): v if isinstance(v, str) else json.dumps(v)
                                        for k, v in values.items()})
        for name, media_type, data in attachments:
            self._w.add_attachment(0, 0, name, media_type, bytes(data))
        self._sync()
        self.closed = False

    def publish(self, topic: str, log_time: int, message: dict) -> None:
        """Write one message (it reaches the operating system before this returns)."""
        if self.closed:
            return
        self._seq += 1
        data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode()
        self._w.add_message(self._channel[topic], log_time, data, log_time, self._seq)
        # Handed to the operating system now: a killed run loses nothing written. No fsync in
        # the control loop (the journal is the durable record of the firings).
        self._f.flush()

    def _sync(self) -> None:
        self._f.flush()
        try:
            os.fsync(self._f.fileno())
        except OSError:  # a pipe or a file system without fsync: flushed is what we have
            pass

    def close(self) -> None:
        """Write the summary and the footer."""
        if self.closed:
            return
        self.closed = True
        self._w.finish()
        self._sync()
        self._f.close()


def _version() -> str:
    try:
        from importlib.metadata import version
        return version("gozone")
    except Exception:  # pragma: no cover - a bare checkout
        return "unknown"


def run_attachments(mission_path=None, plan=None, net=None, bathymetry_path=None) -> list:
    """The attachments of a run's log: the mission file as it was, the plan JSON, the net's
    PNML, the bathymetry file (each when given and readable)."""
    out = []
    if mission_path is not None:
        try:
            out.append((os.path.basename(str(mission_path)), "application/yaml",
                        Path(mission_path).read_bytes()))
        except OSError:
            pass
    if plan is not None:
        out.append(("plan.json", "application/json",
                    json.dumps(plan.to_dict(), indent=1).encode()))
    if net is not None:
        from petri.pnml import pnml_string
        out.append(("net.pnml", "application/xml", pnml_string(net.to_ptnet()).encode()))
    if bathymetry_path is not None:
        try:
            out.append((os.path.basename(str(bathymetry_path)), "application/octet-stream",
                        Path(bathymetry_path).read_bytes()))
        except OSError:
            pass
    return out


@dataclass
class LogRecord:
    """What :func:`read_log` found in an MCAP file.

    ``messages`` are ``(topic, log_time, message)`` in file order; ``schemas`` the JSON Schema
    of each topic; ``cut`` None for a complete file, else why reading stopped early (no footer:
    the run that wrote it died).
    """

    path: str
    messages: list = field(default_factory=list)
    schemas: dict = field(default_factory=dict)
    encodings: dict = field(default_factory=dict)
    attachments: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    cut: Optional[str] = None

    def topic(self, name: str) -> list:
        return [m for t, _, m in self.messages if t == name]


def read_log(path) -> LogRecord:
    """Read a Go-Zone MCAP log, or as much of it as a crash left.

    Raises
    ------
    LogError
        No such file, or not an MCAP file at all.
    """
    from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    p = Path(path)
    try:
        f = open(p, "rb")
    except OSError as exc:
        raise LogError(f"{p}: cannot read the log: {exc.strerror or exc}") from None
    out = LogRecord(str(p))
    schemas, channels = {}, {}
    footer = False
    with f:
        if f.read(8) != b"\x89MCAP0\r\n":
            raise LogError(f"{p}: not an MCAP file")
        f.seek(0)
        count = 0
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    s = schemas.get(record.schema_id)
                    if s is not None and s.encoding == "jsonschema":
                        out.schemas[record.topic] = json.loads(s.data)
                    out.encodings[record.topic] = record.message_encoding
                elif isinstance(record, Message):
                    ch = channels.get(record.channel_id)
                    if ch is None:
                        continue
                    out.messages.append((ch.topic, record.log_time, json.loads(record.data)))
                    count += 1
                elif isinstance(record, Attachment):
                    out.attachments[record.name] = record.data
                elif isinstance(record, Metadata):
                    out.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    footer = True
        except Exception as exc:  # noqa: BLE001 - any short read of a damaged tail
            # (mcap's EndOfFile, struct.error, a JSON message cut inside its data)
            out.cut = (f"cut short after {count} messages (no footer: the run that wrote "
                       f"it did not close it; {type(exc).__name__} at the end)")
            return out
    if not footer:
        out.cut = (f"cut short after {count} messages (no footer: the run that wrote it did "
                   f"not close it)")
    return out
