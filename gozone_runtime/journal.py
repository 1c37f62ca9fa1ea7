"""The supervisor's journal: append-only JSON lines, flushed and fsynced at every record.

The first record (``start``) holds the whole mission net, the sensors the supervisor watched
and its ``meta`` (a simulation's options), so that a journal alone is enough to resume. Then
come ``fire`` records (one per firing: the observation's clock ``t``, the mission time
``time``, the measured durations, the detectors, the abort reason once aborted and, for a
simulated vehicle, its checkpoint), ``pause``/``unpause`` around manual control, ``event``
records (clock faults, lost sensors, an unset duration, a vehicle's events) and ``restart``
when a supervisor resumed the mission. Version 2: a version-1 journal (from before the net's
clocks and faults) cannot be resumed.

A crash can leave the last line cut short: :func:`read_journal` drops an unparsable *last*
line (with a note), and refuses one anywhere else.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Optional, Union

__all__ = ["Journal", "read_journal", "JournalError"]

VERSION = 2


class JournalError(ValueError):
    """A journal that cannot be resumed from."""


class Journal:
    """An open journal file; every :meth:`write` is durable when it returns."""

    def __init__(self, path: Union[str, os.PathLike], fresh: bool = True):
        self.path = Path(path)
        mode = "w" if fresh else "a"
        if not fresh:
            _drop_cut_line(self.path)
        try:
            self._f = open(self.path, mode, encoding="utf-8")
        except OSError as exc:
            raise JournalError(f"{self.path}: cannot open the journal: "
                               f"{exc.strerror or exc}") from None

    def write(self, record: dict) -> None:
        self._f.write(json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        if not self._f.closed:
            self._f.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


def _drop_cut_line(path: Path) -> None:
    """Cut a last line left unfinished by a crash, so that appending starts on a fresh line."""
    try:
        with open(path, "rb+") as f:
            data = f.read()
            if data and not data.endswith(b"\n"):
                f.truncate(data.rfind(b"\n") + 1)
    except FileNotFoundError:
        pass


def read_journal(path: Union[str, os.PathLike]) -> tuple[list[dict], Optional[str]]:
    """The records of a journal, and a note when a cut-short last line was dropped.

    Raises
    ------
    JournalError
        Unreadable file, no ``start`` record, a damaged line before the last, or another
        version.
    """
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise JournalError(f"{p}: cannot read the journal: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise JournalError(f"{p}: not a journal (not UTF-8 text)") from None
    records, note = [], None
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            if i == len(lines):
                note = f"{p}:{i}: last record cut short (crash while writing); ignored"
                break
            raise JournalError(f"{p}:{i}: damaged journal record") from None
    if not records or records[0].get("kind") != "start":
        raise JournalError(f"{p}: not a Go-Zone journal (no start record)")
    if records[0].get("version") != VERSION:
        raise JournalError(f"{p}: journal version {records[0].get('version')!r}; "
                           f"this Go-Zone reads {VERSION}")
    return records, note
