"""What every ``gozone`` command shares: exit codes, usage errors, argument types, output.

DESIGN section 8. Exit codes: 0 success; 1 a negative answer (no route, defects, aborted); 2 bad
input or usage, one line ``gozone: error: ...`` on stderr and never a traceback; 3 a resource
limit reached; 4 an internal error (a bug: ``GOZONE_DEBUG=1`` shows its traceback). With
``--json`` exactly one JSON document is printed on stdout, errors included.

Nothing here imports a command module or the parser (:mod:`cli.main`): the command families
import this module, never each other.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from typing import Optional

__all__ = ["EXIT_OK", "EXIT_NEGATIVE", "EXIT_USAGE", "EXIT_LIMIT", "EXIT_INTERNAL", "UsageError",
           "Terminated", "EXIT_INTERRUPTED", "EXIT_TERMINATED", "interrupted_code",
           "Parser", "Output", "print_error", "program_version", "pair", "fraction",
           "non_negative", "positive", "positive_int", "memory_size", "fault_spec",
           "max_steps_option", "add_executor_options", "write_file", "silence_stdout", "DOT_DRAWN",
           "check_outputs", "check_writable", "plot_formats"]

EXIT_OK, EXIT_NEGATIVE, EXIT_USAGE, EXIT_LIMIT, EXIT_INTERNAL = 0, 1, 2, 3, 4


class UsageError(Exception):
    """Bad command-line usage (exit 2)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, stopping a command the way Ctrl-C does (exit 143 instead of 130)."""


EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143


def interrupted_code(exc: KeyboardInterrupt) -> int:
    """The exit code of a command stopped by ``exc``: 143 for SIGTERM, 130 for Ctrl-C."""
    return EXIT_TERMINATED if isinstance(exc, Terminated) else EXIT_INTERRUPTED


class Parser(argparse.ArgumentParser):
    """argparse, with one-line errors and values that start with a minus sign.

    argparse takes ``-0.05,0`` or ``-3:2`` for an option because only plain numbers (``-3``,
    ``-0.5``) pass its negative-number test; here anything that starts with ``-`` and a digit
    (or ``-.`` and a digit) is a value. No gozone option is spelt that way.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str):  # one line, no usage dump
        m = re.search(r"argument (\S+): invalid choice: '([^']*)' \(choose from (.*)\)$",
                      message)
        if m:  # a typo: name the closest choice
            from reasoning.errors import did_you_mean
            what, given = m.group(1), m.group(2)
            choices = re.findall(r"'([^']*)'", m.group(3))
            hint = did_you_mean(given, choices)
            if what == "COMMAND":
                raise UsageError(f"unknown command '{given}'{hint} (see '{self.prog} --help' "
                                 f"for the commands)")
            message = f"argument {what}: invalid choice: '{given}'{hint} (choose from " \
                      f"{', '.join(choices)})"
        raise UsageError(f"{message} (see '{self.prog} --help')")


def program_version() -> str:
    try:
        from importlib.metadata import version
        return version("gozone")
    except Exception:  # pragma: no cover - running from a bare checkout
        return "unknown"


# --- argument types -------------------------------------------------------------------------
def pair(text: str) -> tuple:
    try:
        e, n = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected E,N (two numbers), got {text!r}") from None
    if not (math.isfinite(e) and math.isfinite(n)):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return (e, n)


def _number(text: str, ok, wanted: str) -> float:
    """``text`` as a float that ``ok`` accepts; else argparse's error, saying ``wanted``."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not ok(v):
        raise argparse.ArgumentTypeError(f"expected {wanted}, got {text}")
    return v


def fraction(text: str) -> float:
    return _number(text, lambda v: 0.0 <= v <= 1.0, "a probability in [0, 1]")


def non_negative(text: str) -> float:
    return _number(text, lambda v: math.isfinite(v) and v >= 0, "a number >= 0")


def positive(text: str) -> float:
    return _number(text, lambda v: math.isfinite(v) and v > 0, "a number > 0")


def positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


def memory_size(text: str) -> int:
    from petri.explore import parse_memory
    try:
        return parse_memory(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def fault_spec(text: str):
    from vehicles.faults import FaultError, parse_fault
    try:
        return parse_fault(text)
    except FaultError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def max_steps_option(c) -> None:
    from reasoning.limits import DEFAULT_MAX_STEPS
    c.add_argument("--max-steps", metavar="N", type=positive_int, default=DEFAULT_MAX_STEPS,
                   help=f"refuse plans longer than N steps (exit 3); default {DEFAULT_MAX_STEPS}")


def add_executor_options(parser: argparse.ArgumentParser,
                         workers_default: str = "the machine's cores") -> None:
    """Add ``--scheduler ADDRESS | --workers K`` (mutually exclusive) to ``parser``;
    ``workers_default`` says in the help what happens without either."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on this dask cluster (tcp://HOST:PORT, started with "
                            "`dask scheduler` and `dask worker`)")
    group.add_argument("--workers", metavar="K", type=positive_int,
                       help=f"local worker processes (default: {workers_default})")


# --- output ---------------------------------------------------------------------------------
# Every option that names a file the command writes, and what it holds. They are checked
# before the work starts (cli.main calls check_outputs): a simulation or a campaign must not
# run for minutes and then fail on a folder that does not exist or a format nobody can write.
OUTPUT_OPTIONS = {"output": ("-o", "the output"), "plot": ("--plot", "the plot"),
                  "log": ("--log", "the log"), "pnml": ("--pnml", "the PNML"),
                  "tina": ("--tina", "the TINA net"), "dot": ("--dot", "the drawing"),
                  "journal": ("--journal", "the journal"), "mcap": ("--mcap", "the record"),
                  "timeline": ("--timeline", "the timeline")}
DOT_TEXT = (".dot", ".gv")
DOT_DRAWN = (".svg", ".pdf", ".png")


def plot_formats() -> dict:
    """The extensions matplotlib writes (``png``: "Portable Network Graphics", ...)."""
    from matplotlib.backend_bases import FigureCanvasBase
    return dict(FigureCanvasBase.get_supported_filetypes())


def check_writable(path: str, what: str) -> None:
    """Raise UsageError unless ``path`` can be written: its folder exists and takes a new file,
    and it is not itself a folder. Nothing is left behind."""
    import tempfile

    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise UsageError(f"{path}: cannot write {what}: it is a folder")
    if not os.path.isdir(folder):
        raise UsageError(f"{path}: cannot write {what}: no such folder {folder}")
    try:  # a real attempt: os.access says yes to root on a read-only file system
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise UsageError(f"{path}: cannot write {what} in {folder}: "
                         f"{exc.strerror or exc}") from None
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise UsageError(f"{path}: cannot write {what}: the file is read-only")


def check_plot_format(path: str, option: str = "--plot") -> None:
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    formats = plot_formats()
    if ext not in formats:
        said = f"'.{ext}'" if ext else "no extension"
        others = ", ".join("." + e for e in sorted(formats) if e not in ("png", "pdf", "svg"))
        raise UsageError(f"{path}: {option} draws the format its extension names, and {said} "
                         f"is none: name it .png, .pdf or .svg (or {others})")


def check_dot_format(path: str) -> None:
    ext = os.path.splitext(path)[1].lower()
    if ext not in DOT_TEXT + DOT_DRAWN:
        raise UsageError(f"{path}: --dot writes DOT text (.dot, .gv) or a drawing by Graphviz "
                         f"(.svg, .pdf, .png), chosen by the extension; "
                         f"{repr(ext) if ext else 'no extension'} is none of them")
    if ext in DOT_DRAWN:
        from petri.export import dot_available
        if dot_available() is None:
            raise UsageError(f"{path}: drawing {ext} needs Graphviz's dot program (apt-get "
                             f"install graphviz), or name a .dot file")


# Options of OUTPUT_OPTIONS' names that a command reads instead.
INPUT_OPTIONS = {("validate", "pnml")}


def check_outputs(args, parser) -> None:
    """Refuse, before any work, every output option of ``args`` (parsed by ``parser``, the
    command's own) that could not be written: a missing or read-only folder, a folder for a
    file, a plot or drawing format the extension does not name (exit 2)."""
    command = getattr(args, "command", None)
    options = {a.dest for a in parser._actions if a.option_strings}
    for attr, (_, what) in OUTPUT_OPTIONS.items():
        path = getattr(args, attr, None)
        if attr not in options or (command, attr) in INPUT_OPTIONS:
            continue
        if not isinstance(path, str) or not path or path == "-":
            continue
        check_writable(path, what)
        if attr in ("plot", "timeline"):
            check_plot_format(path, OUTPUT_OPTIONS[attr][0])
        elif attr == "dot":
            check_dot_format(path)


def write_plot(path: str, draw, *args) -> None:
    """``draw(path, *args)``, a plot written to ``path``; a path it cannot write is the
    user's error (exit 2)."""
    try:
        draw(path, *args)
    except OSError as exc:
        raise UsageError(f"{path}: cannot write the plot: {exc.strerror or exc}") from None


def write_file(path: str, data, what: str) -> None:
    try:
        mode = "wb" if isinstance(data, bytes) else "w"
        with open(path, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as f:
            f.write(data)
    except OSError as exc:
        raise UsageError(f"{path}: cannot write {what}: {exc.strerror or exc}") from None


class Output:
    """Where a command writes: text for people, or one JSON document.

    A reader that goes away (``gozone simulate ... | head -1``) is not the command's failure:
    the rest of the output is dropped and the command still returns its own exit code.
    """

    def __init__(self, stream):
        self.stream = stream
        self.json_done = False
        self.reader_gone = False

    def _write(self, text: str) -> None:
        if self.reader_gone:
            return
        try:
            self.stream.write(text)
        except BrokenPipeError:
            self.reader_gone = True
            silence_stdout(self.stream)

    def text(self, line: str) -> None:
        self._write(line + "\n")

    def raw(self, text: str) -> None:
        self._write(text)

    def json(self, doc) -> None:
        if self.json_done:  # pragma: no cover - a command bug
            raise RuntimeError("a second JSON document")
        self.json_done = True
        self._write(json.dumps(doc, indent=2, allow_nan=False) + "\n")


def silence_stdout(stream=None) -> None:
    """After a broken pipe: point standard output at /dev/null, so that neither later writes
    nor the interpreter's last flush fail (Python would print "Exception ignored" and exit
    120)."""
    stream = sys.stdout if stream is None else stream
    try:
        fd = stream.fileno()
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, fd)
        os.close(null)
    except (OSError, ValueError, AttributeError):  # not a real file: nothing will flush it
        pass


def print_error(out: Output, wants_json: bool, message: str, code: int) -> int:
    message = " ".join(message.split("\n"))
    sys.stderr.write(f"gozone: error: {message}\n")
    if wants_json and not out.json_done:
        out.json({"status": "error", "error": message, "exit": code})
    return code


# --- progress on long work ------------------------------------------------------------------
class Progress:
    """Feedback on long work, on stderr (stdout keeps the answer, or the one JSON document).

    On a terminal a status line is redrawn every second (``discover: searching... 12 s``); piped
    or logged, one whole line every ``every`` seconds (10 s: a log shows the command is alive
    and how far it got). Short work prints nothing: the first line comes after one period.
    :meth:`say` sets what is being done, :meth:`count` how far (``done``/``total`` ``unit``,
    with the rate and the time left). A daemon thread draws; :meth:`tick` is that drawing,
    callable with a test's own clock. ``quiet`` (under ``--json``) draws nothing.

    >>> import io
    >>> log = io.StringIO()
    >>> p = Progress("certify", stream=log, tty=False, clock=lambda: 0.0, thread=False)
    >>> p.say("cycle nw")
    >>> p.tick(5.0), p.tick(10.0), p.tick(15.0)
    (False, True, False)
    >>> log.getvalue()
    'certify: cycle nw (10 s)\\n'
    """

    def __init__(self, what: str, stream=None, *, tty: Optional[bool] = None,
                 every: float = 10.0, clock=None, thread: bool = True, quiet: bool = False):
        import time as _time
        self.what = what
        self.stream = stream if stream is not None else sys.stderr
        if tty is None:
            try:
                tty = self.stream.isatty()
            except (AttributeError, ValueError):
                tty = False
        self.tty = tty
        self.every = 1.0 if tty else every
        self.clock = clock or _time.monotonic
        self.started = self.clock()
        self.detail = ""
        self.done = self.total = None
        self.unit = ""
        self._last = self.started
        self._drawn = False
        self._stop = None
        self._thread = thread
        self.quiet = quiet  # --json: stderr holds errors only

    def say(self, detail: str) -> None:
        self.detail = detail

    def count(self, done: int, total: int, unit: str = "") -> None:
        self.done, self.total, self.unit = done, total, unit

    def line(self, now: float) -> str:
        elapsed = now - self.started
        parts = [self.detail] if self.detail else []
        if self.total:
            frac = self.done / self.total
            text = f"{self.done}/{self.total} {self.unit}".rstrip() + f" ({100 * frac:.0f}%"
            if self.done and elapsed > 0:
                left = elapsed * (self.total - self.done) / self.done
                text += f", {left:.0f} s left"
            parts.append(text + ")")
        body = ", ".join(parts) if parts else "working"
        return f"{self.what}: {body} ({elapsed:.0f} s)"

    def tick(self, now: Optional[float] = None) -> bool:
        """Draw if a period has passed; whether it drew."""
        now = self.clock() if now is None else now
        if self.quiet or now - self._last < self.every - 1e-9:
            return False
        self._last = now
        try:
            if self.tty:
                self.stream.write("\r\033[K" + self.line(now))
            else:
                self.stream.write(self.line(now) + "\n")
            self.stream.flush()
        except (OSError, ValueError):  # a closed or vanished stderr: no feedback, no failure
            return False
        self._drawn = True
        return True

    def __enter__(self) -> "Progress":
        if self._thread:
            import threading
            self._stop = threading.Event()

            def draw():
                while not self._stop.wait(0.25):
                    self.tick()
            threading.Thread(target=draw, name=f"gozone-progress-{self.what}",
                             daemon=True).start()
        return self

    def __exit__(self, *exc) -> None:
        if self._stop is not None:
            self._stop.set()
        if self.tty and self._drawn:
            try:
                self.stream.write("\r\033[K")
                self.stream.flush()
            except (OSError, ValueError):
                pass


__all__ += ["Progress"]
