"""Where many independent runs go: a Dask cluster, local or remote (DESIGN section 11).

::

    from campaign.executor import open_executor

    with open_executor(scheduler=None, workers=2) as ex:     # a local cluster of 2 processes
        results = ex.map(fn, items)                          # [fn(x) for x in items], in order

``open_executor(scheduler=None, workers=None)`` starts a local ``dask.distributed`` cluster of
``workers`` processes (default: the machine's cores; one thread each, the dashboard off, bound
to 127.0.0.1) and closes it on leaving the ``with`` block; ``scheduler="tcp://HOST:PORT"``
connects to an existing cluster (started with ``dask scheduler`` and ``dask worker``) and leaves
it running, once :func:`check_scheduler` has seen a Dask handshake there within
:data:`CONNECT_TIMEOUT` (a refused port, a silent listener, another protocol or an unroutable
address is an :class:`ExecutorError` within that time). Either way it first checks, with a
small probe task and a timeout, that every worker imports this project at this project's
version: a worker that cannot gives an :class:`ExecutorError` naming it, not a hang; a worker
that leaves before it answers is dropped from the probe.

:meth:`Executor.map` ships ``fn`` once to every worker (``fn`` may be a
:func:`functools.partial` carrying large arguments: a mission net, a bathymetry), splits the
items into batches (about ten per worker, so that the scheduling overhead stays small next to
the work) and returns the results in input order. A worker lost mid-map costs its batch a retry on
another worker, not the map: Dask reschedules the batches a dead worker held (up to
``distributed.scheduler.allowed-failures`` times for one batch). A scheduler lost mid-map is a
:class:`SchedulerLost`; ``map(..., results=lst)`` fills ``lst`` as batches finish, so that the
caller keeps what was done. An exception raised by ``fn`` is re-raised by ``map``, as it is.

``fn`` must be importable on the workers by name (a module-level function of the project, or a
partial of one): the workers unpickle it.

:func:`add_executor_options` adds ``--scheduler ADDRESS | --workers K`` to a command's parser;
:func:`open_executor_from_args` opens what they say.
"""

from __future__ import annotations

import logging
import math
import os
import time
import warnings
from contextlib import contextmanager
from typing import Callable, Iterator, List, Optional, Sequence, Tuple

from reasoning.errors import GozoneError

__all__ = ["Executor", "ExecutorError", "SchedulerLost", "open_executor",
           "open_executor_from_args", "check_scheduler", "scheduler_address", "batches",
           "project_version", "CONNECT_TIMEOUT", "PROBE_TIMEOUT"]

#: Seconds to wait for workers and for the probe's answer.
PROBE_TIMEOUT = 30.0

#: Seconds :func:`check_scheduler` gives an address to accept a connection and send the Dask
#: handshake: an address that is not a Dask scheduler is said within this, never a hang.
CONNECT_TIMEOUT = 10.0

#: The longest Dask handshake believed (a scheduler's is about 60 bytes): longer is not Dask.
_HANDSHAKE_MAX = 1 << 16


class ExecutorError(GozoneError):
    """The cluster cannot run the work: no scheduler there, no worker, or workers that lack
    the project (exit 2 from the command line: the set-up is to be fixed, not the code)."""


class SchedulerLost(ExecutorError):
    """The scheduler went away during :meth:`Executor.map`: the items done before are in the
    ``results`` list the caller gave (the others are None). ``address`` is the scheduler's."""

    def __init__(self, message: str, address: str = ""):
        super().__init__(message)
        self.address = address


def project_version() -> str:
    """This project's version, as a worker reports it to the probe.

    >>> isinstance(project_version(), str)
    True
    """
    try:
        from importlib.metadata import version
        return version("gozone")
    except Exception:  # a bare checkout on PYTHONPATH: no distribution metadata
        return "unknown"


def _run_batch(fn: Callable, batch: Sequence) -> list:
    """Run on a worker: ``fn`` over one batch."""
    return [fn(item) for item in batch]


def batches(n: int, workers: int, per_worker: int = 10, largest: int = 100) -> List[range]:
    """Split ``range(n)`` into contiguous batches, about ``per_worker`` per worker (so that
    a slow or lost batch leaves the others busy, and the last batches end together) and at
    most ``largest`` items each.

    >>> [len(b) for b in batches(10, 2)]
    [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
    >>> [len(b) for b in batches(1000, 2)][:3], len(batches(1000, 2))
    ([50, 50, 50], 20)
    >>> batches(0, 4)
    []
    """
    if n <= 0:
        return []
    count = max(1, min(n, max(1, workers) * per_worker))
    size = min(largest, math.ceil(n / count))
    return [range(i, min(n, i + size)) for i in range(0, n, size)]


class Executor:
    """A connected Dask client, with :meth:`map`. Made by :func:`open_executor`.

    Attributes
    ----------
    address : str
        The scheduler's address.
    workers : int
        How many worker processes answered the probe.
    local : bool
        Whether the cluster was started by :func:`open_executor` (and is closed with it).
    timeout : float
        Seconds :meth:`map` waits with no worker left before it gives up.
    """

    def __init__(self, client, *, local: bool, workers: int, timeout: float = PROBE_TIMEOUT):
        self.client = client
        self.local = local
        self.workers = workers
        self.timeout = timeout
        self.address = client.scheduler.address

    def __repr__(self) -> str:
        kind = "local" if self.local else "remote"
        return f"Executor({kind} {self.address}, {self.workers} workers)"

    def map(self, fn: Callable, items: Sequence, *, batch_size: Optional[int] = None,
            progress: Optional[Callable[[int, int], None]] = None,
            results: Optional[list] = None) -> list:
        """``[fn(x) for x in items]``, computed on the workers, in input order.

        Parameters
        ----------
        fn : callable
            Importable on the workers by name (or a partial of such a function).
        items : sequence
        batch_size : int, optional
            Items per task (default: see :func:`batches`).
        progress : callable, optional
            Called as ``progress(done, total)`` (items) as batches complete.
        results : list, optional
            Filled in place as batches complete: ``results[i] = fn(items[i])``, None where
            not done yet (it is made ``len(items)`` long). A caller stopped mid-map (the
            scheduler lost, Ctrl-C) keeps what was done there.

        Raises
        ------
        SchedulerLost
            The scheduler went away: the items done are in ``results``.
        ExecutorError
            A batch was lost more often than the scheduler allows (its workers kept dying),
            or every worker left.
        Exception
            Whatever ``fn`` raised, re-raised.
        """
        from concurrent.futures import CancelledError

        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        items = list(items)
        n = len(items)
        if results is None:
            results = []
        results[:] = [None] * n
        if not n:
            return results
        if batch_size is None:
            parts = batches(n, self.workers)
        else:
            parts = [range(i, min(n, i + batch_size)) for i in range(0, n, batch_size)]
        # fn once per worker, not once per batch: it may carry a net and a bathymetry.
        [shipped] = self.client.scatter([fn], broadcast=True, hash=False)
        futures = {}
        for part in parts:
            f = self.client.submit(_run_batch, shipped, [items[i] for i in part], pure=False)
            futures[f.key] = (part, f)
        done = 0
        if progress is not None:
            progress(0, n)
        queue = as_completed([f for _, f in futures.values()], loop=self.client.loop)
        alone_since = None          # since when the cluster has had no worker at all
        checked = time.monotonic()

        def lost() -> SchedulerLost:
            return SchedulerLost(f"the dask scheduler at {self.address} is gone: "
                                 f"{done} of {n} items done, {n - done} undone",
                                 address=self.address)
        try:
            while not queue.is_empty():
                finished = queue.next_batch(block=False)
                if not finished:
                    time.sleep(0.02)
                    if self.client.status != "running":   # "connecting": the link is down
                        raise lost()
                    if time.monotonic() - checked < 1.0:
                        continue
                    # nothing back for a second: fine while workers remain; none for a probe
                    # timeout is a cluster that lost them all, not a long batch
                    checked = time.monotonic()
                    try:
                        present = self.client.scheduler_info(n_workers=-1)["workers"]
                    except Exception:
                        if self.client.status != "running":
                            raise lost() from None
                        raise
                    if present:
                        alone_since = None
                    elif alone_since is None:
                        alone_since = checked
                    elif checked - alone_since > self.timeout:
                        raise ExecutorError(f"every dask worker of {self.address} is gone, "
                                            f"{queue.count()} batches of runs undone")
                    continue
                checked = time.monotonic()
                for future in finished:
                    part, _ = futures[future.key]
                    try:
                        values = future.result()
                    except CancelledError:
                        # the scheduler lost (its futures are cancelled with it), or the
                        # function shipped to the workers went with the last of them
                        if self.client.status != "running":
                            raise lost() from None
                        raise ExecutorError(f"every dask worker of {self.address} is gone, "
                                            f"and the work shipped to them: "
                                            f"{queue.count() + 1} batches of runs undone") \
                            from None
                    except KilledWorker as exc:
                        raise ExecutorError(f"a batch of runs was lost with its workers too "
                                            f"many times ({exc}): the workers keep dying") \
                            from None
                    for i, value in zip(part, values):
                        results[i] = value
                    done += len(part)
                    if progress is not None:
                        progress(done, n)
        finally:
            if self.client.status == "running":
                for _, f in futures.values():
                    f.release()
                shipped.release()
        return results


#: What a worker must import (finding a submodule imports its package: the runtime imports
#: the supervisor, the nets, the reasoning and the vehicles).
_MODULES = ("gozone_runtime.simulate", "campaign.flights")
_INSTALL = "install it on every worker node (pip install of this repository, same version)"


def _check_workers(client, timeout: float, names: Optional[Sequence[str]] = None) -> int:
    """Probe every worker (``names``, default those the scheduler lists); the number that
    answered. Raises ExecutorError.

    The probes are functions every Python has (``importlib.util.find_spec`` of the project's
    modules, ``importlib.metadata.version``): a task naming this project's own code would kill
    a worker that lacks it while unpickling (the worker's connection dies and the probe only
    times out); finding a submodule imports its packages, so an import error shows as the
    probe's answer. A worker that leaves the cluster before it answers (killed, or a nanny's
    restart) is dropped, not waited for: a probe tied to a departed worker would never run.
    """
    from importlib.metadata import version
    from importlib.util import find_spec

    address = client.scheduler.address
    try:
        client.wait_for_workers(1, timeout=timeout)
    except Exception:
        if client.status != "running":
            raise ExecutorError(f"the dask scheduler at {address} is gone") from None
        raise ExecutorError(f"no dask worker joined the scheduler at {address} "
                            f"within {timeout:g} s: start some with `dask worker "
                            f"{address}`") from None
    names = list(client.scheduler_info(n_workers=-1)["workers"] if names is None else names)
    mine = project_version()

    def present() -> set:
        try:
            return set(client.scheduler_info(n_workers=-1)["workers"])
        except Exception:
            raise ExecutorError(f"the dask scheduler at {address} is gone") from None

    def ask(fn, *args):
        """{worker: answer or the exception it raised}, for the workers still there."""
        futures = {w: client.submit(fn, *args, workers=[w], allow_other_workers=False,
                                    pure=False) for w in names}
        out = {}
        pending = dict(futures)
        deadline = time.monotonic() + timeout
        try:
            while pending:
                for w, f in list(pending.items()):
                    if f.done():
                        del pending[w]
                        try:
                            out[w] = f.result()
                        except Exception as exc:  # raised on the worker: the answer
                            out[w] = exc
                if not pending:
                    break
                here = present()
                for w in [w for w in pending if w not in here]:
                    del pending[w]                 # departed: not probed
                if pending and time.monotonic() > deadline:
                    w = next(iter(pending))
                    raise ExecutorError(f"dask worker {w} did not answer the probe within "
                                        f"{timeout:g} s")
                time.sleep(0.05)
        finally:
            if client.status == "running":
                for f in futures.values():
                    f.release()
        return out

    answered = None
    for module in _MODULES:
        got = ask(find_spec, module)
        for w, spec in got.items():
            if spec is None or isinstance(spec, ImportError):
                why = f"no module {module!r}" if spec is None else \
                    f"{type(spec).__name__}: {spec}"
                raise ExecutorError(f"dask worker {w} cannot import the gozone project "
                                    f"({why}): {_INSTALL} (version {mine})")
            if isinstance(spec, Exception):
                raise ExecutorError(f"dask worker {w} failed to import the gozone project: "
                                    f"{type(spec).__name__}: {spec}")
        answered = set(got) if answered is None else answered & set(got)
        names = [w for w in names if w in answered]
    if mine != "unknown":
        got = ask(version, "gozone")
        for w, theirs in got.items():
            if isinstance(theirs, Exception):
                raise ExecutorError(f"dask worker {w} imports gozone but has no installed "
                                    f"distribution of it: {_INSTALL} (version {mine})")
            if theirs != mine:
                raise ExecutorError(f"dask worker {w} runs gozone {theirs}, this is gozone "
                                    f"{mine}: install the same version on every worker")
        answered &= set(got)
    if not answered:
        raise ExecutorError(f"every dask worker of {address} left before it answered the "
                            f"probe: start some with `dask worker {address}`")
    return len(answered)


@contextmanager
def _sigint_ignored_by_children() -> Iterator[None]:
    """Start the local workers with SIGINT ignored, which they inherit: a Ctrl-C on the
    terminal reaches the whole process group, and it is this process that stops the campaign
    and closes the workers, not each worker with a traceback of its own. (A disposition is
    what an exec'd child inherits; a Ctrl-C during the workers' start-up is lost.)"""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


@contextmanager
def open_executor(scheduler: Optional[str] = None, workers: Optional[int] = None, *,
                  timeout: float = PROBE_TIMEOUT,
                  connect_timeout: Optional[float] = None) -> Iterator[Executor]:
    """An :class:`Executor` on a Dask cluster, for a ``with`` block.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running scheduler; default: start a local cluster.
    workers : int, optional
        Local worker processes (default: ``os.cpu_count()``); not with ``scheduler``.
    timeout : float
        Seconds to wait for the workers and the probe.
    connect_timeout : float, optional
        Seconds to wait for the scheduler to accept and answer (default
        :data:`CONNECT_TIMEOUT`; see :func:`check_scheduler`).

    Raises
    ------
    ExecutorError
        No scheduler at ``scheduler``, no worker, or a worker that cannot import the project.
    ValueError
        Both ``scheduler`` and ``workers``, or ``workers < 1``.
    """
    if scheduler is not None and workers is not None:
        raise ValueError("give a scheduler or a number of local workers, not both")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be at least 1, not {workers}")
    connect_timeout = CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
    import dask
    from distributed import Client, LocalCluster

    # Dask logs its start and stop at INFO and warns about closing comms: not for users.
    for name in ("distributed", "distributed.worker", "distributed.scheduler",
                 "distributed.nanny", "distributed.core", "distributed.comm",
                 "distributed.client", "distributed.batched", "tornado"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    cluster = None
    with dask.config.set({"distributed.worker.daemon": False,
                          "distributed.admin.tick.limit": "1h",
                          "distributed.scheduler.work-stealing": True}):
        if scheduler is None:
            k = workers or os.cpu_count() or 1
            # With the dashboard off the scheduler still serves /health over HTTP, on 8787
            # if free, else on a free port with a warning: the port is not for users.
            warnings.filterwarnings("ignore", message=r"Port \d+ is already in use",
                                    category=UserWarning)
            try:
                with _sigint_ignored_by_children():
                    cluster = LocalCluster(n_workers=k, threads_per_worker=1,
                                           processes=True, host="127.0.0.1",
                                           dashboard_address=None,
                                           silence_logs=logging.CRITICAL)
            except Exception as exc:
                raise ExecutorError(f"could not start {k} local dask workers: "
                                    f"{type(exc).__name__}: {exc}") from None
            client = Client(cluster, set_as_default=False)
        else:
            scheduler = check_scheduler(scheduler, connect_timeout)
            try:
                client = Client(scheduler, timeout=f"{connect_timeout}s",
                                set_as_default=False)
            except Exception as exc:  # a Dask server, but not one a client can use
                raise ExecutorError(f"cannot use the dask scheduler at {scheduler}: "
                                    f"{type(exc).__name__}: {exc}") from None
        try:
            n = _check_workers(client, timeout)
            yield Executor(client, local=cluster is not None, workers=n, timeout=timeout)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def scheduler_address(address: str) -> Tuple[str, str, int]:
    """``(tcp://HOST:PORT, HOST, PORT)`` of a ``--scheduler`` address (``HOST:PORT`` is taken
    for ``tcp://HOST:PORT``). Raises ExecutorError when it is not of that form.

    >>> scheduler_address("127.0.0.1:8786")
    ('tcp://127.0.0.1:8786', '127.0.0.1', 8786)
    """
    from urllib.parse import urlsplit

    given = address
    if "://" not in address:
        address = "tcp://" + address
    parts = urlsplit(address)
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if parts.scheme != "tcp" or not host or not port:
        raise ExecutorError(f"scheduler address must look like tcp://HOST:PORT, not "
                            f"{given!r}")
    return address, host, port


def check_scheduler(address: str, timeout: Optional[float] = None) -> str:
    """``address`` as ``tcp://HOST:PORT`` once a Dask server answers there, within ``timeout``
    seconds in all (default :data:`CONNECT_TIMEOUT`).

    A Dask server sends its handshake (a small msgpack message, in Dask's frames) as soon as
    it accepts a connection, so this reads it with a deadline of its own rather than leave
    Dask's client to wait, retry, or take another server's bytes for a frame length. Nothing
    is sent.

    Raises
    ------
    ExecutorError
        A malformed address, a refused connection, no connection within ``timeout`` (an
        unroutable or filtered address), a server that sends nothing within ``timeout``, or
        one that sends something other than a Dask handshake.
    """
    import socket
    import struct

    timeout = CONNECT_TIMEOUT if timeout is None else float(timeout)
    address, host, port = scheduler_address(address)
    deadline = time.monotonic() + timeout
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except socket.timeout:
        raise ExecutorError(f"cannot reach the dask scheduler at {address}: no connection "
                            f"within {timeout:g} s (a wrong address, a host that is down "
                            f"or a firewall)") from None
    except OSError as exc:
        raise ExecutorError(f"cannot reach the dask scheduler at {address}: "
                            f"{exc.strerror or exc}") from None
    not_dask = f"{address} is not a dask scheduler"

    def receive(n: int) -> bytes:
        data = b""
        while len(data) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                raise socket.timeout
            sock.settimeout(left)
            chunk = sock.recv(n - len(data))
            if not chunk:
                raise ExecutorError(f"{not_dask}: it closed the connection "
                                    f"{'at once' if not data else 'mid-message'}, without "
                                    f"the Dask handshake")
            data += chunk
        return data

    with sock:
        try:
            (size,) = struct.unpack("Q", receive(8))
            if not 0 < size <= _HANDSHAKE_MAX:
                raise ExecutorError(f"{not_dask}: it sent bytes that are not the Dask "
                                    f"protocol")
            body = receive(size)
        except socket.timeout:
            raise ExecutorError(f"{not_dask}: it accepted the connection but sent no Dask "
                                f"handshake within {timeout:g} s") from None
        except OSError as exc:
            raise ExecutorError(f"{not_dask}: the connection failed: "
                                f"{exc.strerror or exc}") from None
    try:
        from distributed.protocol.core import loads
        from distributed.protocol.utils import unpack_frames
        frames, rest = unpack_frames(body, partial=True)
        info = loads(frames, deserialize=False) if not rest else None
    except Exception:
        info = None
    if not (isinstance(info, dict) and "python" in info and "pickle-protocol" in info):
        raise ExecutorError(f"{not_dask}: it sent bytes that are not the Dask handshake")
    return address


def open_executor_from_args(args, **kwargs):
    """:func:`open_executor` with the command line's ``--scheduler`` and ``--workers``."""
    return open_executor(getattr(args, "scheduler", None), getattr(args, "workers", None),
                         **kwargs)
