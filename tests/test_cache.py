"""The compiled-mission cache (reasoning/cache.py): the same mission and answers as a fresh
read, keyed by content, safe against corrupt entries and concurrent writers."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from reasoning import Reasoner, load_mission
from reasoning.cache import cache_dir, load_cached

ROOT = Path(__file__).resolve().parent.parent
BAY = ROOT / "examples" / "bay.yaml"
QUERIES = ["reach c3", "visit all", "survey all 2 times avoiding nw1", "loop c 3 times"]


def same_mission(a, b) -> None:
    assert a.name == b.name and a.start == b.start and a.speed == b.speed
    assert list(a.zones) == list(b.zones)
    assert all(a.zones[z] == b.zones[z] for z in a.zones)
    assert list(a.cycles) == list(b.cycles)
    assert all(a.cycles[c] == b.cycles[c] for c in a.cycles)
    assert tuple(a.steps) == tuple(b.steps) and tuple(a.transitions) == tuple(b.transitions)
    assert (a.safety, a.detection, a.timeout_factor, a.stability, a.bathymetry, a.warnings) == \
        (b.safety, b.detection, b.timeout_factor, b.stability, b.bathymetry, b.warnings)


def answers(mission, kb):
    out = []
    with Reasoner(mission, kb=kb) as r:
        for q in QUERIES:
            try:
                out.append(r.query(q).to_dict())
            except Exception as exc:  # the same errors too
                out.append(str(exc))
    return out


@pytest.fixture
def bay(tmp_path):
    path = tmp_path / "bay.yaml"
    path.write_bytes(BAY.read_bytes())
    return path


def test_second_load_is_cached_and_identical(tmp_path, bay):
    folder = str(tmp_path / "cache")
    fresh = load_mission(bay)
    m1, kb1, how1 = load_cached(bay, folder, min_bytes=0)
    first = answers(m1, kb1)
    m2, kb2, how2 = load_cached(bay, folder, min_bytes=0)
    assert (how1, how2) == ("stored", "cached")
    same_mission(fresh, m2)
    assert answers(m2, kb2) == first == answers(fresh, None)
    # a cached mission pickles (to a worker) as a plain one
    same_mission(fresh, pickle.loads(pickle.dumps(m2)))


def test_small_files_and_turned_off_cache_read_directly(tmp_path, bay):
    _, kb, how = load_cached(bay, str(tmp_path / "c"))  # bay is far below MIN_BYTES
    kb.close()
    assert how == "direct" and not (tmp_path / "c").exists()
    assert cache_dir({"GOZONE_CACHE": ""}) is None


def test_changed_content_is_a_new_entry(tmp_path, bay):
    folder = str(tmp_path / "cache")
    load_cached(bay, folder, min_bytes=0)[1].close()
    bay.write_text(bay.read_text().replace("speed: ", "speed: 0.5 #", 1) if "speed: " in
                   bay.read_text() else bay.read_text() + "\n# changed\n")
    m, kb, how = load_cached(bay, folder, min_bytes=0)
    kb.close()
    assert how == "stored"
    assert len([f for f in os.listdir(folder) if f.endswith(".mission")]) == 2
    same_mission(load_mission(bay), m)


@pytest.mark.parametrize("victim,damage", [(".mission", "flip"), (".mission", "truncate"),
                                           (".qlf", "flip"), (".qlf", "truncate"),
                                           (".qlf", "remove")])
def test_corrupt_entries_are_ignored_and_rebuilt(tmp_path, bay, victim, damage):
    folder = tmp_path / "cache"
    m0, kb0, _ = load_cached(bay, str(folder), min_bytes=0)
    expected = answers(m0, kb0)
    target = next(folder.glob("*" + victim))
    data = bytearray(target.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0xFF
        target.write_bytes(bytes(data))
    elif damage == "truncate":
        target.write_bytes(bytes(data[: len(data) // 3]))
    else:
        target.unlink()
    m, kb, how = load_cached(bay, str(folder), min_bytes=0)
    assert how == "stored"  # detected, ignored, rebuilt
    assert answers(m, kb) == expected
    m, kb, how = load_cached(bay, str(folder), min_bytes=0)
    assert how == "cached"
    kb.close()


WRITER = """
import sys
from reasoning.cache import load_cached
m, kb, how = load_cached(sys.argv[1], sys.argv[2], min_bytes=0)
from reasoning import Reasoner
print(how, Reasoner(m, kb=kb).query("visit all").cost)
"""


def test_concurrent_writers_leave_one_sound_entry(tmp_path, bay):
    folder = tmp_path / "cache"
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(bay), str(folder)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              cwd=ROOT) for _ in range(3)]
    results = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), results
    costs = {out.split()[1] for out, _ in results}
    assert len(costs) == 1
    assert not [f for f in os.listdir(folder) if f.endswith(".tmp") or f.startswith(".")]
    m, kb, how = load_cached(bay, str(folder), min_bytes=0)
    assert how == "cached"
    with Reasoner(m, kb=kb) as r:
        assert repr(r.query("visit all").cost) == costs.pop()


def test_cli_query_uses_the_cache(tmp_path, monkeypatch):
    """A mission above the size threshold: the second `gozone query` reads the entry."""
    # Only for this test: bench/ holds a petri.py that would shadow the package in any
    # process started later from this one (dask workers inherit sys.path).
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    from missions import grid_mission
    path = tmp_path / "grid.yaml"
    path.write_text(grid_mission(2400, name="grid"))
    assert path.stat().st_size > 256 * 1024
    env = dict(os.environ, GOZONE_CACHE=str(tmp_path / "gz"))
    runs = []
    for _ in range(2):
        p = subprocess.run([sys.executable, "-m", "cli", "query", str(path),
                            "from z0_0_1 reach z5_5_3", "--json"], capture_output=True,
                           text=True, env=env, timeout=300)
        assert p.returncode == 0 and p.stderr == "", p.stderr
        runs.append(json.loads(p.stdout))
    assert runs[0] == runs[1]
    assert len(list((tmp_path / "gz" / "missions").glob("*.qlf"))) == 1


def test_least_recently_used_entries_are_pruned(tmp_path, bay, monkeypatch):
    import reasoning.cache as cache
    monkeypatch.setattr(cache, "MAX_ENTRIES", 2)
    folder = tmp_path / "cache"
    text = bay.read_text()
    for k in range(4):
        bay.write_text(text + f"\n# version {k}\n")
        load_cached(bay, str(folder), min_bytes=0)[1].close()
    missions = sorted(p.name.split(".")[0] for p in folder.glob("*.mission"))
    qlfs = sorted(p.name.split(".")[0] for p in folder.glob("*.qlf"))
    assert len(missions) == 2 and qlfs == missions
    assert load_cached(bay, str(folder), min_bytes=0)[2] == "cached"  # the newest stays


def test_a_cache_entry_leaks_no_predicate_into_user(tmp_path, bay):
    """Writing an entry quick-compiles the mission; its exports must stay in its module, or
    every other mission module would see this mission's zones through `user`."""
    import janus_swi as janus
    m, kb, how = load_cached(bay, str(tmp_path / "cache"), min_bytes=0)
    assert how == "stored"
    leaked = janus.query_once("predicate_property(user:zone(_, _, _), imported_from(M)), "
                              "term_string(M, S)")
    kb.close()
    assert not leaked["truth"], leaked


def test_orphans_and_hidden_temporaries_are_pruned_once_old(tmp_path, bay, monkeypatch):
    """Racing writers and rebuilds leave quick-load files no entry names, and a killed writer
    or a full disk hidden temporary files: the next write removes those older than GRACE, so
    MAX_ENTRIES bounds the folder."""
    import time

    import reasoning.cache as cache
    monkeypatch.setattr(cache, "MAX_ENTRIES", 2)
    folder = tmp_path / "cache"
    load_cached(bay, str(folder), min_bytes=0)[1].close()
    (entry,) = folder.glob("*.mission")
    key = entry.name[:-len(".mission")]
    (named,) = folder.glob("*.qlf")
    old = time.time() - cache.GRACE - 60
    planted = {
        f"{key}.{'0' * 16}.qlf": b"an earlier build's facts",      # a live key's orphan
        f"{'f' * 64}.{'1' * 16}.qlf": b"a writer killed before its .mission",
        f".{key[:16]}.abc123.pl": b"a killed writer's source",
        f".{key[:16]}.abc123.qlf": b"half a quick-load file",
        ".qcompile-swi-tmp": b"SWI-Prolog's own temporary",
    }
    for name, data in planted.items():
        (folder / name).write_bytes(data)
        os.utime(folder / name, (old, old))
    young = folder / f".{key[:16]}.young.pl"  # another writer at work right now: kept
    young.write_bytes(b"in progress")
    text = bay.read_text()
    bay.write_text(text + "\n# another version\n")  # a new entry: the write prunes
    load_cached(bay, str(folder), min_bytes=0)[1].close()
    left = sorted(p.name for p in folder.iterdir())
    assert not set(planted) & set(left), left
    assert young.name in left and named.name in left
    missions = [n for n in left if n.endswith(".mission")]
    qlfs = [n for n in left if n.endswith(".qlf")]
    assert len(missions) == 2 and len(qlfs) == 2  # each entry and the file it names
    assert load_cached(bay, str(folder), min_bytes=0)[2] == "cached"
    bay.write_text(text)
    assert load_cached(bay, str(folder), min_bytes=0)[2] == "cached"  # the first one too


def test_a_cached_missions_bathymetry_warning_follows_the_file(tmp_path, bay):
    folder = str(tmp_path / "cache")
    bathy = tmp_path / "bay_bathy.xyz"
    assert "bay_bathy.xyz" in bay.read_text() and not bathy.exists()
    fresh = load_mission(bay)
    assert any("not found" in w for w in fresh.warnings)
    m, kb, how = load_cached(bay, folder, min_bytes=0)
    kb.close()
    assert how == "stored" and m.warnings == fresh.warnings
    bathy.write_bytes((ROOT / "examples" / "bay_bathy.xyz").read_bytes())  # it appears
    m, kb, how = load_cached(bay, folder, min_bytes=0)
    kb.close()
    assert how == "cached"
    assert not any("not found" in w for w in m.warnings)
    assert m.warnings == load_mission(bay).warnings  # as a fresh read says now
    bathy.unlink()  # and goes again
    m, kb, how = load_cached(bay, folder, min_bytes=0)
    kb.close()
    assert how == "cached" and any("bay_bathy.xyz' not found" in w for w in m.warnings)
