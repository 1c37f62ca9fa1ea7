"""The MOOSDB as the Riptide bridge sees it: the variables, and two transports to reach them.

:class:`PymoosTransport` speaks pymoos (``pymoos.comms()``) when it imports, as on a vehicle
with MOOS installed; :class:`ToolsTransport` drives the MOOS-IvP command-line tools instead, one
long-running streaming ``uXMS`` to read (through a pseudo-terminal, so each line arrives as it
is printed) and ``uPokeDB`` to write, each poke in a worker thread with a timeout and retries.
:func:`select_transport` chooses. :class:`EventLog` keeps what happened, bounded, for the
bridge (:mod:`vehicles.riptide`) and the journal.

The tools' command lines and console formats are those of the MOOS-IvP sources
(``ivp/src/uXMS/main_uXMS.cpp``, ``XMS_Info.cpp``, ``XMS.cpp`` ``printReport()``;
``ivp/src/uPokeDB/main.cpp``, ``PokeDB.cpp``, ``PokeDB_Info.cpp``).

Examples
--------
A row of a streaming ``uXMS`` report shown with ``--show=time``:

>>> parse_uxms_row("  NAV_DEPTH                   123.45      1.25", ("NAV_DEPTH",),
...                Layout(time=True))
UxmsRow(name='NAV_DEPTH', value=1.25, msg_time='123.45')
>>> parse_uxms_row("  VarName                (S) (T)ime       (C) VarValue", ("NAV_DEPTH",),
...                Layout(time=True)) is None
True
>>> format_moos_double(90.0), format_moos_double(1.2500), format_moos_double(-0.0)
('90', '1.25', '0')
"""

from __future__ import annotations

import importlib
import math
import os
import re
import select
import subprocess
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import (Any, Callable, Deque, Dict, Iterable, List, Mapping, Optional, Protocol,
                    Sequence, Tuple, runtime_checkable)


__all__ = [
    "NAV_HEADING", "NAV_DEPTH", "NAV_ALTITUDE", "NAV_VARIABLES",
    "MOOS_MANUAL_OVERIDE", "MOOS_MANUAL_OVERRIDE", "MANUAL_VARIABLES", "SUBSCRIBED",
    "DESIRED_HEADING", "DESIRED_SPEED", "DESIRED_DEPTH", "DESIRED_VARIABLES",
    "MIN_KEEPALIVE_HZ", "MOTOR_RESET_S", "EventLog",
    "MoosTransport", "ToolsTransport", "PymoosTransport",
    "select_transport", "import_pymoos", "read_moos_server",
    "Layout", "UxmsRow", "UxmsParseError", "parse_uxms_row", "parse_uxms_header",
    "parse_upokedb_after", "format_moos_double",
]

NAV_HEADING = "NAV_HEADING"
NAV_DEPTH = "NAV_DEPTH"
NAV_ALTITUDE = "NAV_ALTITUDE"
NAV_VARIABLES: Tuple[str, ...] = (NAV_HEADING, NAV_DEPTH, NAV_ALTITUDE)
# The operator's hand: pHelmIvP's own spelling (one R), and the corrected one it also reads.
MOOS_MANUAL_OVERIDE = "MOOS_MANUAL_OVERIDE"
MOOS_MANUAL_OVERRIDE = "MOOS_MANUAL_OVERRIDE"
MANUAL_VARIABLES: Tuple[str, ...] = (MOOS_MANUAL_OVERIDE, MOOS_MANUAL_OVERRIDE)
SUBSCRIBED: Tuple[str, ...] = NAV_VARIABLES + MANUAL_VARIABLES
DESIRED_HEADING = "DESIRED_HEADING"
DESIRED_SPEED = "DESIRED_SPEED"
DESIRED_DEPTH = "DESIRED_DEPTH"
DESIRED_VARIABLES: Tuple[str, ...] = (DESIRED_HEADING, DESIRED_SPEED, DESIRED_DEPTH)

MOTOR_RESET_S = 3.0    # the Riptide zeroes its motors after this long without a command
MIN_KEEPALIVE_HZ = 2.0  # re-posting slower than this leaves too few chances inside 3 s

_EVENTS_KEPT = 1000     # events are kept in bounded logs; the counters keep the totals


class EventLog:
    """Events (dicts) in a bounded deque, each numbered in order (``seq``, from 1).

    A reader keeps the last number it saw and asks for what came after (:meth:`since`): it
    gets every event still kept, and the count of those dropped meanwhile, however many
    were appended. Iterating, ``len`` and indexing read a snapshot of the kept events. A
    ``listener`` (settable later) gets every event as it is appended, so that none is lost
    (the bridge forwards its transport's this way, ``gozone run`` all of them to the journal).

    >>> log = EventLog(maxlen=2)
    >>> for k in "abc":
    ...     _ = log.append({"kind": k})
    >>> [e["kind"] for e in log], log.last_seq
    (['b', 'c'], 3)
    >>> events, lost = log.since(0)
    >>> [e["seq"] for e in events], lost
    ([2, 3], 1)
    >>> log.since(3)
    ([], 0)
    """

    def __init__(self, maxlen: Optional[int] = None,
                 listener: Optional[Callable[[dict], None]] = None):
        self._items: Deque[dict] = deque(maxlen=_EVENTS_KEPT if maxlen is None else maxlen)
        self._seq = 0
        self._lock = threading.Lock()
        self.listener = listener

    def append(self, event: dict) -> dict:
        """Number ``event`` (its ``seq`` key), keep it, hand it to the listener; returns it."""
        with self._lock:
            self._seq += 1
            event["seq"] = self._seq
            self._items.append(event)
        listener = self.listener
        if listener is not None:
            listener(event)
        return event

    @property
    def last_seq(self) -> int:
        """The number of the last event appended (0: none yet)."""
        return self._seq

    def since(self, seq: int) -> Tuple[List[dict], int]:
        """``(events numbered after seq, how many of those are no longer kept)``."""
        with self._lock:
            items = [e for e in self._items if e["seq"] > seq]
            first = items[0]["seq"] if items else self._seq + 1
        return items, max(0, first - seq - 1)

    def _snapshot(self) -> List[dict]:
        with self._lock:
            return list(self._items)

    def __iter__(self):
        return iter(self._snapshot())

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, index):
        return self._snapshot()[index]


# --------------------------------------------------------------------------------------------
# The transport: how the bridge reaches the MOOSDB
# --------------------------------------------------------------------------------------------

def _truthy(value) -> bool:
    """A MOOS flag: the string ``true`` (any case; pHelmIvP's MOOSStrCmp), or a non-zero
    number."""
    if isinstance(value, str):
        return value.strip().lower() == "true"
    try:
        return float(value) != 0.0
    except (TypeError, ValueError):
        return False


def _drain(updates: Deque) -> list:
    """Everything queued so far, oldest first (the reader threads append to ``updates``)."""
    out = []
    while True:
        try:
            out.append(updates.popleft())
        except IndexError:
            return out


@runtime_checkable
class MoosTransport(Protocol):
    """A way to post to and read from a MOOSDB.

    ``post(name, value)`` must not block for long (the keepalive calls it); ``poll()`` returns
    the updates received since the previous call, oldest first, as ``(name, value, t)`` or
    ``(name, value, t, moos_time)`` with ``t`` the ``time.monotonic()`` of arrival and
    ``moos_time`` the message's own time (None when unknown; a message is new only when its
    time is); ``close()`` releases everything, and is idempotent. A transport may also offer
    ``post_many(pairs)`` (one round trip for several variables), ``now()`` (its clock for
    ``Observation.t``), and ``events`` / ``poke_events`` (:class:`EventLog`), which the bridge
    takes into its own.
    """

    def post(self, name: str, value: float) -> None:
        """Post ``name = value`` (a double) to the MOOSDB."""

    def poll(self) -> List[Tuple[str, float, float]]:
        """The ``(name, value, t)`` updates received since the last call."""

    def close(self) -> None:
        """Stop and release everything."""


def format_moos_double(value: float) -> str:
    """A double as text for ``uPokeDB VAR=value``: fixed point (its ``isNumber`` wants no
    exponent), at most 6 decimals, no trailing zeros, no ``-0``."""
    text = f"{float(value):.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def read_moos_server(path: str) -> Tuple[str, int]:
    """``(ServerHost, ServerPort)`` of a .moos file (defaults localhost, 9000)."""
    host, port = "localhost", 9000
    with open(path, encoding="utf-8", errors="replace") as f:
        for raw in f:
            line = raw.split("//", 1)[0].strip()
            m = re.match(r"(?i)^server(host|port)\s*=\s*(\S+)", line)
            if m and m.group(1).lower() == "host":
                host = m.group(2)
            elif m:
                port = int(m.group(2))
    return host, port


# --------------------------------------------------------------------------------------------
# uXMS console output
# --------------------------------------------------------------------------------------------

_ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


class UxmsParseError(ValueError):
    """A line that starts like a row of a scoped variable but does not parse (garbage)."""


@dataclass(frozen=True)
class Layout:
    """Which optional columns a uXMS scope report shows, between VarName and VarValue."""

    source: bool = False
    time: bool = False
    community: bool = False


@dataclass(frozen=True)
class UxmsRow:
    """One row of a uXMS scope report.

    ``value`` is None for a variable never written yet (uXMS prints ``n/a``), text for a
    string variable; ``msg_time`` is the (T)ime column (seconds from the MOOSDB's start to the
    message), None when not shown.
    """

    name: str
    value: Optional[Any]
    msg_time: Optional[str]


def _clean(line: str) -> str:
    return _ANSI.sub("", line).replace("\r", "")


def parse_uxms_header(line: str) -> Optional[Layout]:
    """The column layout announced by a report's header line, or None if it is not one.

    ``printReport()`` writes ``(S)ource`` / ``(T)ime`` / ``(C)ommunity`` for the columns it
    shows and ``(S)`` / ``(T)`` / ``(C)`` for those it hides.
    """
    tokens = _clean(line).split()
    if not tokens or not tokens[0].startswith("VarName") or "VarValue" not in tokens:
        return None
    return Layout(source="(S)ource" in tokens, time="(T)ime" in tokens,
                  community="(C)ommunity" in tokens)


def parse_uxms_row(line: str, names: Iterable[str], layout: Layout,
                   strings: Iterable[str] = ()) -> Optional[UxmsRow]:
    """A scope row of one of ``names``, None for any other line (headers, banners, blanks).
    The value of a variable of ``strings`` is kept as text (quotes removed).

    >>> parse_uxms_row('  MOOS_MANUAL_OVERIDE   12.5   "true"', ["MOOS_MANUAL_OVERIDE"],
    ...                Layout(time=True), strings=["MOOS_MANUAL_OVERIDE"]).value
    'true'

    Raises
    ------
    UxmsParseError
        The line names one of ``names`` but the rest is not a row (garbage, a cut line).
    """
    tokens = _clean(line).split()
    if not tokens or tokens[0] not in names:
        return None
    name, rest = tokens[0], tokens[1:]
    skip = int(layout.source) + int(layout.time) + int(layout.community)
    if len(rest) < skip + 1:
        raise UxmsParseError(f"short row: {line!r}")
    msg_time = None
    if layout.time:
        msg_time = rest[int(layout.source)]
        if msg_time != "n/a":
            try:
                float(msg_time)
            except ValueError:
                raise UxmsParseError(f"bad time column: {line!r}") from None
    text = " ".join(rest[skip:])
    if text == "n/a":
        return UxmsRow(name, None, msg_time)
    if len(text) >= 2 and text[0] == '"' and text[-1] == '"':  # a string posting
        text = text[1:-1]
    if name in strings:
        return UxmsRow(name, text, msg_time)  # type: ignore[arg-type]
    try:
        value = float(text)
    except ValueError:
        raise UxmsParseError(f"bad value: {line!r}") from None
    if not math.isfinite(value):
        raise UxmsParseError(f"non-finite value: {line!r}")
    return UxmsRow(name, value, msg_time)


def parse_upokedb_after(output: str) -> Dict[str, Optional[float]]:
    """The values ``uPokeDB`` read back after poking (its ``AFTER Poking the MOOSDB`` table).

    Rows are ``  VarName  (S)ource  (T)ime  VarValue`` with the last three blank when the
    variable was not read back; a value that is not a number maps to None.
    """
    values: Dict[str, Optional[float]] = {}
    lines = output.replace("\r", "").split("\n")
    try:
        start = next(i for i, s in enumerate(lines) if "AFTER Poking the MOOSDB" in s)
    except StopIteration:
        return values
    for line in lines[start + 1:]:
        tokens = line.split()
        if not tokens or tokens[0] == "VarName" or tokens[0].startswith("---"):
            continue
        value: Optional[float] = None
        if len(tokens) >= 2:
            try:
                value = float(tokens[-1].strip('"'))
            except ValueError:
                value = None
        values[tokens[0]] = value
    return values


# --------------------------------------------------------------------------------------------
# Transport 1: the MOOS-IvP tools
# --------------------------------------------------------------------------------------------

class ToolsTransport:
    """The MOOSDB through ``uXMS`` (one process, streaming) and ``uPokeDB`` (one per post).

    The constructor starts ``uXMS`` and the threads; :meth:`close` stops them all.

    Parameters
    ----------
    host, port : str, int
        The MOOS community's MOOSDB (``--serverhost=``/``--serverport=`` for uXMS,
        ``host=``/``port=`` for uPokeDB); ignored when ``moos_file`` is given.
    moos_file : str, optional
        A .moos file naming ServerHost and ServerPort, passed to both tools instead (uXMS
        also gets ``--clean``, so the file's own uXMS block adds no variables).
    uxms, upokedb : str
        The executables (names looked up on PATH, or paths).
    subscribe : sequence of str
        Variables to scope (default :data:`SUBSCRIBED`: NAV_HEADING, NAV_DEPTH, NAV_ALTITUDE
        and the two spellings of the manual override, which are read as text).
    report_interval : float
        ``--termint``: seconds between uXMS reports (uXMS accepts [0, 10]; default 0.2).
    uxms_args : sequence of str, optional
        Replace every uXMS argument (for an older uXMS); keep ``--show=time`` in them, or
        staleness can only see uXMS itself fall silent.
    poke_timeout : float
        Seconds before a ``uPokeDB`` is killed and counted as failed.
    poke_retries : int
        Retries of a failed poke (while its values are still the latest posted).
    poke_workers : int
        ``uPokeDB`` processes that may run at once (default 6). A uPokeDB lives about a second
        (connect, four app ticks, exit) and longer on a busy machine, so that the keepalive's
        2 Hz re-posts need two or three at once; with only three, one slow poke left the
        next re-post waiting for a free worker (re-send gaps of 1.1 s, 1.5 s under load, for
        a 0.5 s period). A poke still running when another value
        of one of its variables is posted is killed (its other variables are posted again
        unless superseded too): an old heading never lands after a new one.
    confirm_pokes : bool
        Also count as failed a poke whose ``AFTER Poking`` table does not show the value. Off
        by default: that table is printed one app tick after the poke, and may not show it yet.
    use_pty : bool
        Give uXMS a pseudo-terminal for its output (line-buffered), else a pipe.
    restart_delay : float
        Seconds before relaunching a uXMS that exited on its own.
    env : mapping, optional
        Environment of the tools (default: this process's).
    """

    def __init__(self, *, host: str = "localhost", port: int = 9000,
                 moos_file: Optional[str] = None, uxms: str = "uXMS", upokedb: str = "uPokeDB",
                 subscribe: Sequence[str] = SUBSCRIBED, report_interval: float = 0.2,
                 uxms_args: Optional[Sequence[str]] = None, poke_timeout: float = 3.0,
                 poke_retries: int = 2, poke_workers: int = 6, confirm_pokes: bool = False,
                 use_pty: bool = True, restart_delay: float = 1.0,
                 env: Optional[Mapping[str, str]] = None, max_backlog: int = 1000):
        if not (0.0 <= report_interval <= 10.0):
            raise ValueError(f"report_interval must be in [0, 10] s, not {report_interval!r}")
        if not (poke_timeout > 0):
            raise ValueError(f"poke_timeout must be > 0 s, not {poke_timeout!r}")
        if poke_retries < 0 or poke_workers < 1:
            raise ValueError("poke_retries must be >= 0 and poke_workers >= 1")
        self.host, self.port, self.moos_file = host, int(port), moos_file
        self.uxms, self.upokedb = uxms, upokedb
        self.subscribe: Tuple[str, ...] = tuple(subscribe)
        self.strings: Tuple[str, ...] = tuple(n for n in self.subscribe if n in MANUAL_VARIABLES)
        self.poke_timeout, self.poke_retries = float(poke_timeout), int(poke_retries)
        self.confirm_pokes, self.use_pty = bool(confirm_pokes), bool(use_pty)
        self.restart_delay = float(restart_delay)
        self._env = dict(env) if env is not None else None
        if uxms_args is None:
            where = ([moos_file, "--clean"] if moos_file else
                     [f"--serverhost={host}", f"--serverport={int(port)}"])
            uxms_args = where + ["--mode=streaming", "--show=time",
                                 f"--termint={report_interval:g}"] + list(self.subscribe)
        self.uxms_argv: List[str] = [uxms] + list(uxms_args)
        # until a report header says otherwise, the columns are those asked for
        self._layout = Layout(time=any((a.startswith("--show=") and "time" in a) or a == "-st"
                                       for a in uxms_args))

        # what uXMS reads
        self._updates: Deque[tuple] = deque(maxlen=max_backlog)
        self._last_row: Dict[str, Tuple[Optional[str], Any]] = {}
        self.lines_read = 0
        self.rows_parsed = 0
        self.garbage_lines = 0
        self.uxms_starts = 0
        self.events = EventLog()
        self._proc: Optional[subprocess.Popen] = None
        self._fd: Optional[int] = None
        self._proc_lock = threading.Lock()
        self._stop = threading.Event()

        # what uPokeDB writes
        self._poke_cv = threading.Condition()
        self._pending: Dict[str, Tuple[float, int]] = {}  # name -> (value, post number)
        self._latest_post: Dict[str, int] = {}
        self._post_count = 0
        self._pokes_closing = False
        self._busy = 0              # workers holding a batch (between retries too)
        self._running_pokes: Dict[subprocess.Popen, Dict[str, float]] = {}
        self._cancelled: set = set()  # running pokes killed because superseded
        self.pokes_ok = 0
        self.poke_failures = 0      # failed attempts (each retry counts)
        self.pokes_given_up = 0     # posts abandoned after all retries
        self.pokes_superseded = 0   # failed posts not retried: newer values were posted
        self.pokes_cancelled = 0    # pokes killed in flight: newer values were posted
        self.poke_events = EventLog()

        self._closed = False
        self._launch_uxms()  # fails here (FileNotFoundError ...) on a wrong executable
        self._reader = threading.Thread(target=self._read_loop, name="riptide-uxms-reader",
                                        daemon=True)
        self._reader.start()
        self._workers = [threading.Thread(target=self._poke_loop, name=f"riptide-poke-{i}",
                                          daemon=True) for i in range(int(poke_workers))]
        for w in self._workers:
            w.start()

    # --- reading ------------------------------------------------------------------------
    @property
    def uxms_pid(self) -> Optional[int]:
        """The running uXMS's process id (None before the first start or after close)."""
        proc = self._proc
        return proc.pid if proc is not None else None

    def _launch_uxms(self) -> None:
        with self._proc_lock:
            if self._stop.is_set():
                return
            if self.use_pty:
                import pty
                import termios
                master, slave = pty.openpty()
                try:
                    attrs = termios.tcgetattr(slave)
                    attrs[1] &= ~termios.OPOST  # no "\n" -> "\r\n" on the way out
                    termios.tcsetattr(slave, termios.TCSANOW, attrs)
                    proc = subprocess.Popen(self.uxms_argv, stdin=subprocess.PIPE,
                                            stdout=slave, stderr=slave, env=self._env)
                except BaseException:
                    os.close(master)
                    raise
                finally:
                    os.close(slave)
                fd = master
            else:
                proc = subprocess.Popen(self.uxms_argv, stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                        env=self._env)
                fd = proc.stdout.fileno()
            # uXMS reads keystrokes from stdin ('q' quits): keep the pipe open and empty
            self._proc, self._fd = proc, fd
            self.uxms_starts += 1
            self._event("uxms_started", pid=proc.pid)

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            proc, fd = self._proc, self._fd
            if proc is None or fd is None:
                if self._stop.wait(self.restart_delay):
                    break
                try:
                    self._launch_uxms()
                except OSError as e:
                    self._event("uxms_launch_failed", error=str(e))
                continue
            buf = b""
            while not self._stop.is_set():
                try:
                    ready, _, _ = select.select([fd], [], [], 0.2)
                except (OSError, ValueError):
                    break
                if not ready:
                    continue
                try:
                    chunk = os.read(fd, 65536)
                except OSError:  # EIO: the pty's other side is closed
                    chunk = b""
                if not chunk:
                    break
                buf = self._feed(buf + chunk)
            if self._stop.is_set():
                break
            # uXMS went away on its own: reap it, then start another one
            try:
                code = proc.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = proc.wait()
            self._release_uxms(proc, fd)
            self._event("uxms_exited", returncode=code)

    def _release_uxms(self, proc: subprocess.Popen, fd: int) -> None:
        with self._proc_lock:
            if self._proc is proc:
                self._proc, self._fd = None, None
        if self.use_pty:
            try:
                os.close(fd)
            except OSError:
                pass
        for stream in (proc.stdin, proc.stdout):
            if stream is not None:
                try:
                    stream.close()
                except OSError:
                    pass

    def _feed(self, buf: bytes) -> bytes:
        """Handle every complete line of ``buf``; return the incomplete tail."""
        *lines, tail = buf.split(b"\n")
        now = time.monotonic()
        for raw in lines:
            self._line(raw.decode("utf-8", errors="replace"), now)
        if len(tail) > 65536:  # no newline in 64 KB: not uXMS output
            self.garbage_lines += 1
            tail = b""
        return tail

    def _line(self, line: str, now: float) -> None:
        self.lines_read += 1
        layout = parse_uxms_header(line)
        if layout is not None:
            self._layout = layout
            return
        try:
            row = parse_uxms_row(line, self.subscribe, self._layout, self.strings)
        except UxmsParseError:
            self.garbage_lines += 1
            return
        if row is None or row.value is None:
            return
        self.rows_parsed += 1
        key = (row.msg_time, row.value)
        if row.msg_time is not None and self._last_row.get(row.name) == key:
            return  # the same message reprinted: nothing new arrived
        self._last_row[row.name] = key
        moos_time = None
        if row.msg_time not in (None, "n/a"):
            moos_time = float(row.msg_time)
        self._updates.append((row.name, row.value, now, moos_time))

    def poll(self) -> List[Tuple[str, float, float]]:
        return _drain(self._updates)

    def now(self) -> float:
        """Unix time (MOOS time is Unix time, skewed to the MOOSDB's clock)."""
        return time.time()

    # --- writing ------------------------------------------------------------------------
    def post(self, name: str, value: float) -> None:
        self.post_many([(name, value)])

    def post_many(self, pairs: Iterable[Tuple[str, float]]) -> None:
        """Queue ``name = value`` pairs for one ``uPokeDB``; a pair still waiting for a free
        worker is replaced by a newer value of the same variable, and a ``uPokeDB`` still
        running with another value of one of these variables is killed first (it has either
        poked already, before this post, or never will): values land in the order posted."""
        pairs = [(name, float(value)) for name, value in pairs]
        with self._poke_cv:
            if self._pokes_closing:
                return
            new = dict(pairs)
            for proc, values in self._running_pokes.items():
                if proc not in self._cancelled and any(
                        n in values and values[n] != v for n, v in new.items()):
                    self._cancelled.add(proc)
                    try:
                        proc.kill()
                    except OSError:
                        pass
            for name, value in pairs:
                self._post_count += 1
                self._pending[name] = (value, self._post_count)
                self._latest_post[name] = self._post_count
            self._poke_cv.notify_all()  # (drain() waits on this condition too)

    def cancel(self) -> int:
        """Drop the queued pokes and kill the running ones, none of them to be retried or
        posted again (the operator has taken the vehicle); returns how many were killed."""
        with self._poke_cv:
            names = set(self._pending)
            for values in self._running_pokes.values():
                names.update(values)
            self._pending.clear()
            self._post_count += 1  # as if newer values had been posted: nothing re-queued
            for n in names:
                self._latest_post[n] = self._post_count
            killed = 0
            for proc in self._running_pokes:
                if proc not in self._cancelled:
                    self._cancelled.add(proc)
                    killed += 1
                    try:
                        proc.kill()
                    except OSError:
                        pass
            self._poke_cv.notify_all()
        return killed

    def _poke_loop(self) -> None:
        while True:
            with self._poke_cv:
                while not self._pending and not self._pokes_closing:
                    self._poke_cv.wait()
                if not self._pending:
                    return
                batch, self._pending = self._pending, {}
                self._busy += 1
            try:
                self._poke_with_retries(batch)
            finally:
                with self._poke_cv:
                    self._busy -= 1
                    self._poke_cv.notify_all()

    def drain(self, timeout: Optional[float] = None) -> bool:
        """Wait until no poke is queued or running (at most ``timeout``, default
        ``poke_timeout``); True if so. Pokes run concurrently, so this is how a last value
        (the stop on close) is made to land after every earlier one."""
        end = time.monotonic() + (self.poke_timeout if timeout is None else timeout)
        with self._poke_cv:
            while self._pending or self._busy:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._poke_cv.wait(left)
        return True

    def _poke_with_retries(self, batch: Dict[str, Tuple[float, int]]) -> None:
        attempt = 0
        while batch:
            attempt += 1
            with self._poke_cv:
                if attempt > 1 and self._pokes_closing and self._stop.is_set():
                    return
                # a newer post of a variable carries it: never launch an old value
                newer = {n for n, (_, k) in batch.items() if self._latest_post.get(n) != k}
                dropped = {n: v for n, (v, _) in batch.items() if n in newer}
                batch = {n: vk for n, vk in batch.items() if n not in newer}
                values = {name: value for name, (value, _) in batch.items()}
                if not batch:
                    if attempt > 1:
                        self.pokes_superseded += 1
                    proc = None
                else:
                    # launched under the lock, so that post_many sees every running poke
                    proc, launch_error = self._launch_poke(values)
            if not batch:
                if attempt > 1:
                    self._poke_event("poke_superseded", dropped, attempt)
                return
            if proc is None:
                ok, reason, output = False, f"launch failed: {launch_error}", ""
            else:
                ok, reason, output = self._wait_poke(proc, values)
            if reason == "cancelled":
                with self._poke_cv:
                    self.pokes_cancelled += 1
                    # what was not superseded goes out again (unless something newer waits)
                    for n, (v, k) in batch.items():
                        if self._latest_post.get(n) == k and n not in self._pending:
                            self._pending[n] = (v, k)
                    self._poke_cv.notify_all()
                self._poke_event("poke_cancelled", values, attempt)
                return
            if ok:
                with self._poke_cv:
                    self.pokes_ok += 1
                if attempt > 1:
                    self._poke_event("poke_recovered", values, attempt)
                return
            with self._poke_cv:
                self.poke_failures += 1
            self._poke_event("poke_failed", values, attempt, reason=reason, output=output[-300:])
            if attempt > self.poke_retries:
                with self._poke_cv:
                    self.pokes_given_up += 1
                self._poke_event("poke_gave_up", values, attempt)
                return

    def upokedb_argv(self, values: Mapping[str, float]) -> List[str]:
        """The ``uPokeDB`` command line that pokes ``values``."""
        pokes = [f"{name}={format_moos_double(v)}" for name, v in values.items()]
        if self.moos_file:
            return [self.upokedb, self.moos_file] + pokes
        return [self.upokedb] + pokes + [f"host={self.host}", f"port={self.port}"]

    def _launch_poke(self, values: Mapping[str, float]):
        """``(process, None)`` or ``(None, error)``; the poke lock is held."""
        try:
            proc = subprocess.Popen(self.upokedb_argv(values), stdin=subprocess.DEVNULL,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    env=self._env)
        except OSError as e:
            return None, e
        self._running_pokes[proc] = dict(values)
        return proc, None

    def _wait_poke(self, proc: subprocess.Popen,
                   values: Mapping[str, float]) -> Tuple[bool, str, str]:
        try:
            try:
                out, _ = proc.communicate(timeout=self.poke_timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                out, _ = proc.communicate()
                return False, f"timeout after {self.poke_timeout:g} s", _text(out)
        finally:
            with self._poke_cv:
                self._running_pokes.pop(proc, None)
                cancelled = proc in self._cancelled
                self._cancelled.discard(proc)
        if cancelled:
            return False, "cancelled", _text(out)
        text = _text(out)
        if proc.returncode != 0:
            return False, f"exit status {proc.returncode}", text
        if self.confirm_pokes:
            seen = parse_upokedb_after(text)
            missing = [n for n, v in values.items()
                       if seen.get(n) is None or abs(seen[n] - float(format_moos_double(v)))
                       > 1e-6 * max(1.0, abs(v))]
            if missing:
                return False, "unconfirmed: " + ", ".join(missing), text
        return True, "", text

    def _event(self, kind: str, **info: Any) -> None:
        self.events.append({"t": time.time(), "kind": kind, **info})

    def _poke_event(self, kind: str, values: Mapping[str, float], attempt: int,
                    **info: Any) -> None:
        self.poke_events.append({"t": time.time(), "kind": kind, "attempt": attempt,
                                 "values": dict(values), **info})

    # --- life cycle ---------------------------------------------------------------------
    def close(self, timeout: float = 2.0) -> None:
        """Let queued pokes go out (``timeout`` at most), then stop uXMS ('q', as a user
        would, then SIGTERM, then SIGKILL) and every thread; reap every process."""
        if self._closed:
            return
        self._closed = True
        with self._poke_cv:
            self._pokes_closing = True
            self._poke_cv.notify_all()
        deadline = time.monotonic() + timeout
        for w in self._workers:
            w.join(max(0.0, deadline - time.monotonic()))
        self._stop.set()
        with self._poke_cv:
            stuck = list(self._running_pokes)  # (its keys: the processes)
        for proc in stuck:  # their workers reap them
            try:
                proc.kill()
            except OSError:
                pass
        for w in self._workers:
            w.join(self.poke_timeout + 1.0)
        with self._proc_lock:
            proc, fd = self._proc, self._fd
        if proc is not None:
            _stop_uxms(proc)
        self._reader.join(5.0)
        if proc is not None and fd is not None:
            self._release_uxms(proc, fd)
        self._event("closed")

    def __enter__(self) -> "ToolsTransport":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def status(self) -> dict:
        """Counters, for logs."""
        return {"transport": "tools", "uxms_pid": self.uxms_pid, "uxms_starts": self.uxms_starts,
                "lines_read": self.lines_read, "rows_parsed": self.rows_parsed,
                "garbage_lines": self.garbage_lines, "pokes_ok": self.pokes_ok,
                "poke_failures": self.poke_failures, "pokes_given_up": self.pokes_given_up,
                "pokes_superseded": self.pokes_superseded, "pokes_cancelled": self.pokes_cancelled}


def _text(data: Optional[bytes]) -> str:
    return (data or b"").decode("utf-8", errors="replace")


def _stop_uxms(proc: subprocess.Popen) -> None:
    """Quit uXMS the way its main loop expects ('q' on stdin), else terminate, else kill."""
    if proc.poll() is None and proc.stdin is not None:
        try:
            proc.stdin.write(b"q")
            proc.stdin.flush()
        except (OSError, ValueError):
            pass
    for signal_it in (None, proc.terminate, proc.kill):
        if signal_it is not None:
            try:
                signal_it()
            except OSError:
                pass
        try:
            proc.wait(timeout=1.0)
            return
        except subprocess.TimeoutExpired:
            continue
    proc.wait()


# --------------------------------------------------------------------------------------------
# Transport 2: pymoos
# --------------------------------------------------------------------------------------------

def import_pymoos():
    """The pymoos module (python-moos), or raise ImportError. Handles the older builds that
    install it as ``pymoos.pymoos``."""
    module = importlib.import_module("pymoos")
    if not hasattr(module, "comms") and hasattr(module, "pymoos"):
        module = module.pymoos
    if not hasattr(module, "comms"):
        raise ImportError("this pymoos has no comms class")
    return module


class PymoosTransport:
    """The MOOSDB through pymoos's asynchronous client (``pymoos.comms``).

    ``run`` returns at once: the client connects (and reconnects) in its own threads, and
    registers for ``subscribe`` on each connection. Mail arrives on pymoos's thread and is
    queued for :meth:`poll`.
    """

    def __init__(self, *, host: str = "localhost", port: int = 9000,
                 name: str = "gozone_riptide", subscribe: Sequence[str] = SUBSCRIBED,
                 module=None, max_backlog: int = 1000):
        self._pymoos = module if module is not None else import_pymoos()
        self.subscribe: Tuple[str, ...] = tuple(subscribe)
        self.host, self.port, self.name = host, int(port), name
        self._updates: Deque[tuple] = deque(maxlen=max_backlog)
        self.events = EventLog()
        self.connections = 0
        self.mail_errors = 0
        self._closed = False
        self._comms = self._pymoos.comms()
        self._comms.set_on_connect_callback(self._on_connect)
        self._comms.set_on_mail_callback(self._on_mail)
        if not self._comms.run(host, int(port), name):
            self.events.append({"t": time.time(), "kind": "run_failed", "host": host,
                                "port": int(port)})

    def _on_connect(self) -> bool:
        self.connections += 1
        ok = True
        for var in self.subscribe:
            ok = bool(self._comms.register(var, 0)) and ok
        self.events.append({"t": time.time(), "kind": "connected", "registered": ok})
        return ok

    def _on_mail(self) -> bool:
        try:  # an exception escaping into pymoos's C++ thread would end the client
            now = time.monotonic()
            for msg in self._comms.fetch():
                name = msg.key()
                if name not in self.subscribe:
                    continue
                if msg.is_double():
                    value = float(msg.double())
                elif name in MANUAL_VARIABLES and getattr(msg, "is_string", bool)():
                    value = msg.string()
                else:
                    continue
                moos_time = float(msg.time()) if hasattr(msg, "time") else None
                self._updates.append((name, value, now, moos_time))
        except Exception as e:  # noqa: BLE001 - reported, never raised into pymoos
            self.mail_errors += 1
            self.events.append({"t": time.time(), "kind": "mail_error", "error": repr(e)})
        return True

    def post(self, name: str, value: float) -> None:
        self._comms.notify(name, float(value), self._pymoos.time())

    def poll(self) -> List[Tuple[str, float, float]]:
        return _drain(self._updates)

    def now(self) -> float:
        """MOOS time (Unix seconds skewed to the MOOSDB, time warp applied)."""
        return float(self._pymoos.time())

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._comms.close(True)

    def __enter__(self) -> "PymoosTransport":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def status(self) -> dict:
        return {"transport": "pymoos", "connections": self.connections,
                "mail_errors": self.mail_errors}


def select_transport(*, prefer: str = "auto", host: str = "localhost", port: int = 9000,
                     moos_file: Optional[str] = None, name: str = "gozone_riptide",
                     uxms: str = "uXMS", upokedb: str = "uPokeDB",
                     **tools_options: Any) -> MoosTransport:
    """pymoos when it imports (``prefer="auto"``), else the tools.

    ``prefer="pymoos"`` raises ImportError without pymoos; ``prefer="tools"`` never tries it.
    With ``moos_file``, pymoos connects to the file's ServerHost and ServerPort.
    """
    if prefer not in ("auto", "pymoos", "tools"):
        raise ValueError(f"prefer must be auto, pymoos or tools, not {prefer!r}")
    if prefer != "tools":
        try:
            module = import_pymoos()
        except (ImportError, OSError):
            if prefer == "pymoos":
                raise
        else:
            if moos_file:
                host, port = read_moos_server(moos_file)
            return PymoosTransport(host=host, port=port, name=name, module=module)
    return ToolsTransport(host=host, port=port, moos_file=moos_file, uxms=uxms,
                          upokedb=upokedb, **tools_options)
