"""``gozone watchdog``: the Folaga's watchdog node (:mod:`vehicles.folaga_watchdog`), and how
``gozone run --vehicle folaga`` starts it in a process of its own (:func:`start_watchdog`).

Each command is a function ``cmd_NAME(args, out) -> int`` (exit code) and may raise
:class:`gozone_runtime.cli.UsageError` for bad input (exit 2).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import xmlrpc.client
from typing import Optional

from .cli import _positive

__all__ = ["register", "cmd_watchdog", "start_watchdog", "WatchdogProcess"]


def register(sub) -> None:
    """Add this module's subcommands to the ``gozone`` parser's subparsers ``sub``."""
    c = sub.add_parser(
        "watchdog", help="Folaga watchdog node: zero the thrust when /gozone/state falls silent",
        description="A rospy node (gozone_watchdog) that publishes 0 on /aww_forward and "
                    "/aww_turn (and the dive pumps' surface command) when /gozone/state falls "
                    "silent, and keeps them at 0 until it comes back. `gozone run --vehicle "
                    "folaga` starts one unless --no-watchdog. ROS parameters in "
                    "docs/vehicles.md.")
    c.add_argument("--timeout", type=_positive, metavar="S",
                   help="seconds of silence before zeroing (default ~timeout, else 2)")
    c.add_argument("--rate", type=_positive, metavar="HZ",
                   help="re-publication rate while tripped (default ~rate, else 10)")
    c.set_defaults(run=cmd_watchdog)




def cmd_watchdog(args, out) -> int:
    """Run the watchdog until SIGINT/SIGTERM or ROS shuts it down; one line per change on
    stdout (flushed: the run sends it to a log file)."""
    from vehicles.folaga import FolagaError, import_ros
    from vehicles.folaga_watchdog import run_watchdog

    from .cli import EXIT_OK, UsageError

    try:
        ros = import_ros()
        import rosgraph
    except (FolagaError, ImportError) as exc:
        raise UsageError(str(exc)) from None
    if not rosgraph.is_master_online():
        raise UsageError(f"no ROS master at {rosgraph.get_master_uri()}: start roscore first, "
                         "or set ROS_MASTER_URI")
    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}

    def log(line: str) -> None:
        out.text(f"gozone watchdog: {line}")
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass

    try:
        run_watchdog(ros, timeout=args.timeout, rate=args.rate, log=log, stop=stop)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        ros.rospy.signal_shutdown("gozone watchdog is over")
    return EXIT_OK


class WatchdogProcess:
    """A ``gozone watchdog`` started by :func:`start_watchdog`: its process and log."""

    def __init__(self, proc: subprocess.Popen, log_path: str):
        self.proc, self.log_path = proc, log_path

    @property
    def pid(self) -> int:
        return self.proc.pid

    def last_line(self) -> str:
        try:
            with open(self.log_path, encoding="utf-8", errors="replace") as f:
                lines = [s.strip() for s in f if s.strip()]
        except OSError:
            return ""
        return lines[-1] if lines else ""

    def wait_up(self, timeout: float = 30.0) -> None:
        """Wait until this very process is registered as the watchdog node and subscribes to
        the state topic (a watchdog left over from a killed run is another pid).

        Raises
        ------
        RuntimeError
            It exited, or did not come up within ``timeout`` wall seconds.
        """
        import rosgraph
        from vehicles.folaga_watchdog import NODE_NAME

        master = rosgraph.Master("/gozone_run")
        node = "/" + NODE_NAME
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the watchdog exited ({self.proc.returncode}): "
                                   f"{self.last_line() or 'no output'} (log {self.log_path})")
            try:
                uri = master.lookupNode(node)
                code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/gozone_run")
                if code == 1 and pid == self.proc.pid:
                    _, subscribers, _ = master.getSystemState()
                    if any(node in nodes for _, nodes in subscribers):
                        return
            except Exception:  # not registered yet (rosgraph.MasterError, socket errors)
                pass
            time.sleep(0.05)
        raise RuntimeError(f"the watchdog did not come up in {timeout:g} s (log "
                           f"{self.log_path}); --no-watchdog runs without it")

    def stop(self, timeout: float = 5.0) -> None:
        """SIGTERM, then SIGKILL: for a run that ended by itself (it has stopped the Folaga)."""
        if self.proc.poll() is not None:
            return
        for sig, wait in ((signal.SIGTERM, timeout), (signal.SIGKILL, 5.0)):
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                return
            try:
                self.proc.wait(wait)
                return
            except subprocess.TimeoutExpired:
                continue


def start_watchdog(log_path: str, env: Optional[dict] = None) -> WatchdogProcess:
    """Start ``gozone watchdog`` in a session of its own (so that it outlives a SIGKILL of the
    run, even one sent to the run's whole process group), its output appended to
    ``log_path``."""
    try:
        log = open(log_path, "ab")
    except OSError as exc:
        from .cli import UsageError
        raise UsageError(f"{log_path}: cannot write the watchdog's log: "
                         f"{exc.strerror or exc}") from None
    try:
        proc = subprocess.Popen([sys.executable, "-m", "gozone_runtime", "watchdog"],
                                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                env=dict(os.environ if env is None else env),
                                start_new_session=True, close_fds=True)
    finally:
        log.close()
    return WatchdogProcess(proc, log_path)
