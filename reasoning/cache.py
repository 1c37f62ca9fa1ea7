"""The compiled-mission cache: a large mission file read once, then reloaded in a fraction of
the time while its content and the program stay the same.

An entry is two files in the cache folder, named by a key: the SHA-256 of the program version
(the package version, the sources of :mod:`reasoning` and ``prolog/gozone.pl``, the Python and
SWI-Prolog versions), the mission file's folder (relative bathymetry paths resolve against it)
and the file's bytes:

- ``KEY.mission``: the validated :class:`~reasoning.mission.Mission` in ``marshal`` form (plain
  tuples, numbers and strings: nothing there is code), behind a magic line, the SHA-256 of
  the rest and the SHA-256 of the facts file (a line of its own, so that pruning reads which
  quick-load file an entry names without reading the entry). The zones, cycles and steps are
  marshalled row by row, with each row's offset: a row is unmarshalled, and its object made,
  when it is first asked for (a query touches a few hundred of a large mission's rows);
- ``KEY.HASH.qlf``: the mission's Prolog file (:func:`~reasoning.compiler.compile_mission`, in a
  module named after the key) quick-compiled by SWI-Prolog, which loads it about twenty times
  faster than it consults the same facts. A quick-load file is code: the cache folder is
  trusted as the program itself is (it is the user's own), and the file is only loaded when
  its SHA-256 matches the one the ``.mission`` file recorded.

Each file is written to a temporary name in the same folder and renamed into place, the facts
quick-load file first, so concurrent writers never expose half a file and a reader never
pairs a mission with another one's facts. An entry whose checksum, format or content does not match is ignored,
removed and rebuilt. The folder is ``$GOZONE_CACHE/missions`` when ``GOZONE_CACHE`` is set
(``off`` or an empty value turn the cache off), else ``$XDG_CACHE_HOME/gozone/missions`` or
``~/.cache/gozone/missions``. Files smaller than :data:`MIN_BYTES` are not cached: they load
faster than an entry would. The :data:`MAX_ENTRIES` most recently used entries are kept (each
program version makes entries of its own); older ones are removed when a new one is written,
with every file no entry names: quick-load files orphaned by racing writers or rebuilds, and
the hidden temporary files (``.*``, ours and SWI-Prolog's) a killed writer or a full disk left,
once older than :data:`GRACE` seconds (younger ones may be another writer's work in
progress). So the folder holds at most :data:`MAX_ENTRIES` entries of two files, and what is
being written. A cached mission's "bathymetry file not found" warning is checked again at
each load: the file may have appeared (or gone) since the entry was written.

Examples
--------
>>> import os
>>> cache_dir({"GOZONE_CACHE": "/tmp/gz"})
'/tmp/gz/missions'
>>> cache_dir({"GOZONE_CACHE": "off"}) is None
True
>>> cache_dir({"XDG_CACHE_HOME": "/c", "HOME": "/h"})
'/c/gozone/missions'
"""

from __future__ import annotations

import hashlib
import marshal
import os
import sys
import tempfile
from array import array
from functools import lru_cache
from itertools import accumulate
from pathlib import Path
from collections.abc import Mapping, Sequence
from typing import Optional

from .compiler import rules_path, until_value
from .errors import MissionError
from .loader import _MAX_FILE_BYTES, load_mission, mission_from_bytes, read_bytes
from .mission import (Crosses, Cycle, CycleStability, Detection, Elapsed, ElapsedAs, Mission,
                      Errors, Safety, Step, Zone)

__all__ = ["cache_dir", "open_reasoner", "load_cached", "MIN_BYTES", "FORMAT"]

MIN_BYTES = 256 * 1024  # smaller mission files are read directly
MAX_ENTRIES = 16  # the least recently used entries beyond these are removed
FORMAT = 3  # of the entries; part of the key
#: Seconds a file no entry names may be a writer's work in progress (a quick-load file renamed
#: into place before its .mission, a temporary file): older ones are orphans, pruned.
GRACE = 600.0
_MAGIC = b"gozone-mission-cache\n"
_HEADER = len(_MAGIC) + 65 + 65  # the magic line, the body's SHA-256, the facts file's


def cache_dir(environ: Optional[Mapping[str, str]] = None) -> Optional[str]:
    """The cache folder for compiled missions, or None when the cache is turned off."""
    env = os.environ if environ is None else environ
    if "GOZONE_CACHE" in env:
        root = env["GOZONE_CACHE"]
        if root.strip() in ("", "off", "0", "none"):
            return None
        return os.path.join(root, "missions")
    base = env.get("XDG_CACHE_HOME") or os.path.join(env.get("HOME") or str(Path.home()),
                                                     ".cache")
    return os.path.join(base, "gozone", "missions")


@lru_cache(maxsize=1)
def program_version() -> str:
    """What a cache entry depends on besides the mission file: this program, exactly."""
    h = hashlib.sha256(f"format {FORMAT}\n{sys.version}\n".encode())
    try:
        from importlib.metadata import version
        h.update(version("gozone").encode())
    except Exception:  # pragma: no cover - a bare checkout
        h.update(b"unknown")
    here = Path(__file__).resolve().parent
    for source in sorted(here.glob("*.py")) + [rules_path()]:
        h.update(source.name.encode() + b"\0" + source.read_bytes())
    from .engine import janus
    h.update(str(janus.query_once("current_prolog_flag(version, V)")["V"]).encode())
    return h.hexdigest()


def _key(data: bytes, base_dir: str) -> str:
    h = hashlib.sha256(program_version().encode() + b"\0" + base_dir.encode() + b"\0")
    h.update(data)
    return h.hexdigest()


# --- the mission as plain data ---------------------------------------------------------------
# An entry's body holds the mission's few scalars as they are, and each of its big tables (the
# zones, the cycles, the steps) as one byte string of marshalled rows with their offsets: a
# row is unmarshalled when its object is first asked for. A query on a 10^5-zone mission
# touches a few hundred of them; unmarshalling every row took longer than the query.
def _step_row(s: Step) -> tuple:
    return (s.index, s.kind, s.source, s.target, s.heading, until_value(s.until), s.cost,
            s.cycle, s.timeout, s.heading_auto, s.line)


def _pack(rows) -> tuple:
    """(offsets, rows): the rows marshalled one after the other, and where each starts (an
    array of ``len(rows) + 1`` native 64-bit integers, as bytes)."""
    parts = [marshal.dumps(row) for row in rows]
    offsets = array("q", [0])
    offsets.extend(accumulate(len(part) for part in parts))
    return offsets.tobytes(), b"".join(parts)


class _Packed:
    """The rows of a :func:`_pack`, each unmarshalled when asked for."""

    __slots__ = ("_offsets", "_blob")

    def __init__(self, packed: tuple):
        offsets, blob = packed
        self._offsets = memoryview(offsets).cast("q")
        self._blob = memoryview(blob)
        if len(self._offsets) < 1 or self._offsets[-1] != len(blob):
            raise ValueError("packed rows: the offsets do not match the rows")

    def __len__(self) -> int:
        return len(self._offsets) - 1

    def row(self, i: int):
        return marshal.loads(self._blob[self._offsets[i]:self._offsets[i + 1]])


def _mission_rows(m: Mission) -> tuple:
    legs = [s for c in m.cycles.values() for s in c.legs]
    cycles, first = [], 0
    for c in m.cycles.values():
        cycles.append((c.line, first, len(c.legs)))
        first += len(c.legs)
    return (sys.byteorder,
            (m.name, m.start, m.speed, m.origin, (m.detection.hysteresis, m.detection.confirm),
             m.timeout_factor, m.bathymetry,
             (m.safety.sensor_timeout, m.safety.min_depth, m.safety.max_duration,
              tuple(m.safety.errors.to_dict().values())),
             [(c, s.lap_factor, s.capture_radius, s.certified, s.vehicle, s.heading_error,
              s.depth_error) for c, s in m.stability.items()],
             list(m.warnings), m.control_period),
            tuple(m.zones), _pack((z.east, z.north, z.cycle, z.line) for z in m.zones.values()),
            tuple(m.cycles), _pack(cycles),
            len(legs), _pack(_step_row(s) for s in legs + list(m.transitions)))


def _make(cls, values: dict):
    # The frozen dataclasses of reasoning.mission, filled without running their __init__ once
    # per object: the rows were validated when the entry was written.
    obj = object.__new__(cls)
    obj.__dict__.update(values)
    return obj


def _until(row: tuple):
    kind = row[0]
    if kind == "elapsed":
        return Elapsed(row[1])
    if kind == "elapsed_as":
        return ElapsedAs((row[1], row[2]), row[3] if len(row) > 3 else None)
    if kind == "crosses":
        return Crosses(row[1], None if row[2] == "either" else row[2])
    raise ValueError(f"unknown arrival condition {kind!r}")


def _step(row: tuple, untils: dict) -> Step:
    index, kind, source, target, heading, until, cost, cycle, timeout, auto, line = row
    u = untils.get(until)
    if u is None:
        u = untils[until] = _until(until)
    return _make(Step, {"index": index, "kind": kind, "source": source, "target": target,
                        "heading": heading, "until": u, "cost": cost, "cycle": cycle,
                        "timeout": timeout, "heading_auto": auto, "line": line})


class _Rows(Mapping):
    """A read-only mapping id -> object over stored rows, each object made on first use: a
    query on a 10^5-zone mission touches a few hundred of them."""

    def __init__(self, ids: tuple, make):
        self._ids = ids
        self._make = make  # (position, id) -> object
        self._pos: Optional[dict] = None  # id -> position, built on the first look-up
        self._made: dict = {}

    def _positions(self) -> dict:
        if self._pos is None:
            self._pos = dict(zip(self._ids, range(len(self._ids))))
        return self._pos

    def __getitem__(self, key):
        obj = self._made.get(key)
        if obj is None:
            obj = self._made[key] = self._make(self._positions()[key], key)
        return obj

    def __contains__(self, key) -> bool:
        return key in self._positions()

    def __iter__(self):
        return iter(self._ids)

    def __len__(self) -> int:
        return len(self._ids)

    def __reduce__(self):  # pickled (e.g. to a worker) as the plain dict it stands for
        return (dict, (dict(self.items()),))


class _Steps(Sequence):
    """A read-only sequence of the steps ``start`` to ``stop`` of stored rows, each step made
    on first use (``made``, by row: shared by the sequences over the same rows)."""

    def __init__(self, rows: _Packed, untils: dict, made: dict, start: int, stop: int):
        self._rows = rows
        self._untils = untils
        self._made = made
        self._start = start
        self._len = stop - start

    def __getitem__(self, i):
        if isinstance(i, slice):
            return tuple(self[j] for j in range(*i.indices(self._len)))
        if i < 0:
            i += self._len
        if not 0 <= i < self._len:
            raise IndexError("step index out of range")
        k = self._start + i
        obj = self._made.get(k)
        if obj is None:
            obj = self._made[k] = _step(self._rows.row(k), self._untils)
        return obj

    def __len__(self) -> int:
        return self._len

    def __add__(self, other):
        return tuple(self) + tuple(other)

    def __radd__(self, other):
        return tuple(other) + tuple(self)

    def __reduce__(self):
        return (tuple, (tuple(self),))


class _CachedMission(Mission):
    """A mission read back from the cache: the same data, its objects made on demand."""

    @property
    def steps(self):
        """Every direct move, legs first then transitions (see :attr:`Mission.steps`)."""
        steps = self.__dict__.get("_all_steps")  # absent after dataclasses.replace()
        return Mission.steps.fget(self) if steps is None else steps

    def __reduce__(self):
        fields = {f: getattr(self, f) for f in self.__dataclass_fields__}
        fields["zones"] = dict(self.zones)
        fields["cycles"] = dict(self.cycles)
        fields["transitions"] = tuple(self.transitions)
        return (_plain_mission, (fields,))


def _plain_mission(fields: dict) -> Mission:
    return Mission(**fields)


def _mission_from_rows(rows: tuple, path: str) -> Mission:
    byteorder, head, zone_ids, zone_rows, cycle_ids, cycle_rows, n_legs, step_rows = rows
    if byteorder != sys.byteorder:
        raise ValueError("an entry of another byte order")
    (name, start, speed, origin, detection, timeout_factor, bathymetry, safety, stability,
     warnings, control_period) = head
    zones, cycles, steps = _Packed(zone_rows), _Packed(cycle_rows), _Packed(step_rows)
    if (len(zones), len(cycles)) != (len(zone_ids), len(cycle_ids)) or len(steps) < n_legs:
        raise ValueError("the tables do not match their ids")
    untils: dict = {}
    made: dict = {}
    all_steps = _Steps(steps, untils, made, 0, len(steps))

    def make_zone(i, zid):
        east, north, cycle, line = zones.row(i)
        return _make(Zone, {"id": zid, "east": east, "north": north, "cycle": cycle,
                            "line": line})

    def make_cycle(i, cid):
        line, first, count = cycles.row(i)
        return Cycle(cid, tuple(all_steps[first + k] for k in range(count)), line)

    mission = _CachedMission(
        name=name, zones=_Rows(zone_ids, make_zone), cycles=_Rows(cycle_ids, make_cycle),
        transitions=_Steps(steps, untils, made, n_legs, len(steps)), start=start, speed=speed,
        origin=None if origin is None else tuple(origin), detection=Detection(*detection),
        timeout_factor=timeout_factor, bathymetry=bathymetry,
        safety=Safety(*safety[:3], Errors(*safety[3])),
        stability={row[0]: CycleStability(*row[1:]) for row in stability},
        path=path, warnings=_bathymetry_warnings(tuple(warnings), bathymetry),
        control_period=control_period)
    object.__setattr__(mission, "_all_steps", all_steps)
    return mission


def _bathymetry_warnings(warnings: tuple, bathymetry: Optional[str]) -> tuple:
    """``warnings`` with the bathymetry's "not found" said as it is now, not as it was when
    the entry was written."""
    def about_it(w: str) -> bool:
        return "bathymetry file '" in w and w.endswith("' not found")

    if bathymetry is None:
        return warnings
    if os.path.exists(bathymetry):
        return tuple(w for w in warnings if not about_it(w))
    if any(about_it(w) for w in warnings):
        return warnings
    # gone since: first, where a fresh read says it (the line is not kept in the entry)
    return (f"bathymetry file '{bathymetry}' not found",) + warnings


# --- entries ---------------------------------------------------------------------------------
def _sha(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 22), b""):
            h.update(chunk)
    return h.hexdigest()


def _module(key: str) -> str:
    return f"gz_cache_{key[:24]}"


def _read_entry(folder: str, key: str, path: str) -> Optional[tuple[Mission, str]]:
    """(mission, quick-load file) of a sound entry, or None (missing; corrupt: removed)."""
    mission_file = os.path.join(folder, key + ".mission")
    qlf_file = None
    try:
        with open(mission_file, "rb") as f:
            blob = f.read()
    except OSError:
        return None
    try:
        head = blob[:len(_MAGIC)]
        digest = blob[len(_MAGIC):len(_MAGIC) + 64]
        named = blob[len(_MAGIC) + 65:_HEADER].rstrip(b"\n").decode("ascii")
        body = blob[_HEADER:]
        if head != _MAGIC or hashlib.sha256(body).hexdigest().encode() != digest:
            raise ValueError("checksum")
        entry_key, qlf_sha, rows = marshal.loads(body)
        if named != qlf_sha:
            raise ValueError("the header names another quick-load file")
        qlf_file = os.path.join(folder, _qlf_name(key, qlf_sha))
        if entry_key != key or _sha(qlf_file) != qlf_sha:
            raise ValueError("the quick-load file does not match")
        mission = _mission_from_rows(rows, path)
        try:
            os.utime(mission_file)  # recently used: pruned last
        except OSError:
            pass
        return mission, qlf_file
    except Exception:  # corrupt or foreign: ignore it, and make room for a sound one
        _remove(mission_file, *([qlf_file] if qlf_file else []))
        return None


def _qlf_name(key: str, qlf_sha: str) -> str:
    # Named by its own hash too: racing writers each rename a complete file of their own, and
    # a .mission file always names the very quick-load file whose hash it checked.
    return f"{key}.{qlf_sha[:16]}.qlf"


def _remove(*paths: str) -> None:
    for p in paths:
        try:
            os.unlink(p)
        except OSError:
            pass


def _write_entry(folder: str, key: str, mission: Mission) -> str:
    """Write the entry of ``mission``; returns its quick-load file, already loaded here."""
    from .compiler import compile_mission
    from .engine import _QCOMPILE, _lock, janus

    os.makedirs(folder, exist_ok=True)
    fd, source = tempfile.mkstemp(dir=folder, prefix=f".{key[:16]}.", suffix=".pl")
    compiled = source[:-3] + ".qlf"
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(compile_mission(mission, module=_module(key)))
        with _lock:
            janus.query_once(_QCOMPILE, {"File": source})  # writes `compiled`, loads the module
        qlf_sha = _sha(compiled)
        qlf_file = os.path.join(folder, _qlf_name(key, qlf_sha))
        os.replace(compiled, qlf_file)
    finally:
        _remove(source, compiled)
    body = marshal.dumps((key, qlf_sha, _mission_rows(mission)))
    blob = (_MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + qlf_sha.encode()
            + b"\n" + body)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{key[:16]}.", suffix=".mission")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
        os.replace(tmp, os.path.join(folder, key + ".mission"))
    except BaseException:
        _remove(tmp)
        raise
    _prune(folder, keep=key)
    return qlf_file


def _named_qlf(folder: str, key: str) -> Optional[str]:
    """The quick-load file the entry ``key`` names (from its header), or None."""
    try:
        with open(os.path.join(folder, key + ".mission"), "rb") as f:
            head = f.read(_HEADER)
    except OSError:
        return None
    if len(head) < _HEADER or not head.startswith(_MAGIC):
        return None
    try:
        return _qlf_name(key, head[len(_MAGIC) + 65:_HEADER - 1].decode("ascii"))
    except UnicodeDecodeError:
        return None


def _prune(folder: str, keep: str, now: Optional[float] = None) -> None:
    """Remove the least recently used entries beyond :data:`MAX_ENTRIES` (each program
    version makes entries of its own), the quick-load files no kept entry names, and the
    hidden temporary files; files no entry names yet are left :data:`GRACE` seconds."""
    import time

    now = time.time() if now is None else now
    try:
        names = os.listdir(folder)
    except OSError:
        return
    entries = []
    for n in names:
        if n.endswith(".mission") and not n.startswith("."):
            try:
                entries.append((os.path.getmtime(os.path.join(folder, n)), n[:-8]))
            except OSError:
                pass
    entries.sort(reverse=True)
    live = {k for _, k in entries[:MAX_ENTRIES]} | {keep}
    dropped = set()
    for _, k in entries[MAX_ENTRIES:]:
        if k != keep:
            _remove(os.path.join(folder, k + ".mission"))
            dropped.add(k)
    named = {k: _named_qlf(folder, k) for k in live}

    def old(name: str) -> bool:
        try:
            return now - os.path.getmtime(os.path.join(folder, name)) > GRACE
        except OSError:
            return False

    for n in names:
        path = os.path.join(folder, n)
        if n.startswith("."):  # a temporary file: ours (.KEY.*), or SWI-Prolog's
            if old(n):
                _remove(path)
            continue
        if not n.endswith(".qlf"):
            continue
        k = n.split(".", 1)[0]
        if k in dropped:  # its entry is gone this very call
            _remove(path)
        elif k in live and named.get(k) is not None:
            if n != named[k] and old(n):  # another writer's, or an earlier build's
                _remove(path)
        elif k not in live and old(n):  # an entry gone earlier, or never written
            _remove(path)


def load_cached(path, folder: Optional[str] = None, min_bytes: int = MIN_BYTES):
    """The mission at ``path`` and its Prolog knowledge base, from the cache when it can.

    Parameters
    ----------
    path : str or path-like
        A mission file.
    folder : str, optional
        The cache folder (default :func:`cache_dir`; None there: no cache).
    min_bytes : int
        Files smaller than this are read directly, not cached.

    Returns
    -------
    (Mission, PrologMission, str)
        The mission, its knowledge base and how they were obtained: ``"cached"``,
        ``"stored"`` (read, then written to the cache) or ``"direct"``.

    Raises
    ------
    MissionError
        As :func:`reasoning.loader.load_mission`.
    """
    from .engine import PrologMission

    shown = os.fspath(path)
    folder = cache_dir() if folder is None else folder
    try:
        size = os.path.getsize(shown)
    except OSError:
        size = -1  # load_mission reports it
    if folder is None or size < min_bytes or size > _MAX_FILE_BYTES:
        mission = load_mission(shown)
        return mission, PrologMission(mission), "direct"
    data = read_bytes(shown)
    key = _key(data, os.path.dirname(os.path.abspath(shown)))
    found = _read_entry(folder, key, shown)
    if found is not None:
        mission, qlf_file = found
        try:
            return mission, PrologMission(mission, qlf=(qlf_file, _module(key))), "cached"
        except Exception:  # the quick-load file did not load: a corrupt entry after all
            _remove(os.path.join(folder, key + ".mission"), qlf_file)
    mission = mission_from_bytes(data, shown)
    try:
        qlf_file = _write_entry(folder, key, mission)
    except Exception:  # a read-only or full disk, a failed compilation: answer uncached
        return mission, PrologMission(mission), "direct"
    return mission, PrologMission(mission, qlf=(qlf_file, _module(key))), "stored"


def open_reasoner(path, folder: Optional[str] = None, min_bytes: int = MIN_BYTES):
    """A :class:`~reasoning.planner.Reasoner` for the mission file at ``path``, through the
    cache (see :func:`load_cached`)."""
    from .planner import Reasoner

    mission, kb, _ = load_cached(path, folder, min_bytes)
    return Reasoner(mission, kb=kb)
