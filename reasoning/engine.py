"""The mission's Prolog knowledge base, loaded into SWI-Prolog through janus-swi.

Each :class:`PrologMission` consults the rules of ``prolog/gozone.pl`` into a fresh module of
its own and adds the mission's facts there (:func:`reasoning.compiler.mission_facts`, passed
through janus as data: the same facts ``gozone compile`` writes as text), so several missions live side by side in one process without
sharing a single fact; :meth:`PrologMission.close` unloads it. Queries reach Prolog as data
only: the goal texts below are constants, and their arguments are integers (zone indices)
bound through janus, never text typed by a user.

Examples
--------
>>> from reasoning.loader import load_mission
>>> kb = PrologMission(load_mission("examples/ty_colo.yaml"))  # doctest: +SKIP
>>> kb.route("a1", ["c2"])                                      # doctest: +SKIP
(['a1', 'b1', 'c1', 'b2', 'c2'], [0, 1, 8, 5], 216.6114548034008)
"""

from __future__ import annotations

import itertools
import threading
from typing import Iterable, Optional, Sequence

from .compiler import mission_facts, rules_text
from .mission import Mission

__all__ = ["PrologMission", "janus"]

try:
    import janus_swi as janus
except ImportError as exc:  # pragma: no cover - set-up problem, reported clearly
    raise ImportError(
        "Go-Zone needs janus-swi and SWI-Prolog >= 9.1.12: run `make setup`, or "
        "`pip install janus-swi` with a recent swipl on PATH") from exc

_counter = itertools.count(1)
_lock = threading.Lock()  # SWI-Prolog is embedded once per process; keep loading serial

# imports([]): the mission's exports stay in its module, so missions never clash in `user`.
# optimise(true): arithmetic compiled inline, which the searches' inner loops live on.
_LOAD = ("atom_string(_Id, IdText), "
         "setup_call_cleanup(open_string(Text, _S), "
         "load_files(_Id, [stream(_S), silent(true), imports([]), optimise(true)]), "
         "close(_S))")
_UNLOAD = "atom_string(_Id, IdText), unload_file(_Id)"
# A cache entry: the mission's compiled Prolog text, quick-compiled into a .qlf file.
_QCOMPILE = "atom_string(_F, File), qcompile(_F, [imports([])])"


_qlf_users: dict[str, int] = {}  # source file of a loaded cache entry -> PrologMissions on it


def _load_qlf(path: str, module: str) -> tuple[str, str]:
    """Load a cache entry's quick-load file (once per process); (module, its source id)."""
    with _lock:
        loaded = janus.query_once(
            "current_module(M), catch(M:zone_count(_), _, fail), "
            "source_file(M:zone_count(_), F)", {"M": module})
        if not loaded["truth"]:
            janus.query_once("load_files(File, [silent(true), imports([])])", {"File": path})
            loaded = janus.query_once("source_file(M:zone_count(_), F)", {"M": module})
            if not loaded["truth"]:
                raise RuntimeError(f"{path}: not a compiled mission of module {module}")
        source = loaded["F"]
        _qlf_users[source] = _qlf_users.get(source, 0) + 1
    return module, source


class PrologMission:
    """A mission consulted into its own Prolog module.

    Parameters
    ----------
    mission : Mission
    qlf : (str, str), optional
        (file, module): load the rules and facts from this quick-load file of the
        compiled-mission cache (:mod:`reasoning.cache`), whose module is ``module``, instead
        of consulting them.

    Attributes
    ----------
    module : str
        The module that holds this mission's facts and rules (``gz_mission_<n>``).
    index : dict[str, int]
        Zone id to the dense integer index used by the Prolog side.
    """

    def __init__(self, mission: Mission, qlf: Optional[tuple[str, str]] = None):
        self.mission = mission
        n = next(_counter)
        self.index = {zid: i + 1 for i, zid in enumerate(mission.zones)}
        self.names = [None] + list(mission.zones)
        self._closed = False
        if qlf is not None:  # the compiled-mission cache (reasoning.cache)
            self.module, self._source_id = _load_qlf(*qlf)
        else:
            self.module = f"gz_mission_{n}"
            self._source_id = f"gozone://mission/{n}/{mission.name}"
            with _lock:
                janus.query_once(_LOAD, {"IdText": self._source_id,
                                         "Text": rules_text(self.module)})
                janus.query_once(f"{self.module}:assert_facts(Facts)",
                                 {"Facts": mission_facts(mission)})
        # The goal texts name our generated module only: nothing a user typed.
        self._route_goal = f"{self.module}:route_ix(S, Ts, Av, P, E, C)"
        self._costs_goal = f"{self.module}:costs_ix(S, Ts, Av, Cs)"

    # --- life cycle ---------------------------------------------------------------------
    def close(self) -> None:
        """Unload the mission's module; the object cannot be queried afterwards."""
        if not self._closed:
            self._closed = True
            with _lock:
                if self._source_id in _qlf_users:  # shared by the users of one cache entry
                    _qlf_users[self._source_id] -= 1
                    if _qlf_users[self._source_id] > 0:
                        return
                    del _qlf_users[self._source_id]
                janus.query_once(_UNLOAD, {"IdText": self._source_id})

    def __enter__(self) -> "PrologMission":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _check(self) -> None:
        if self._closed:
            raise RuntimeError("this mission's Prolog module was closed")

    # --- queries ------------------------------------------------------------------------
    def route(self, source: str, targets: Sequence[str], avoid: Iterable[str] = ()
              ) -> Optional[tuple[list[str], list[int], float]]:
        """A minimal-cost route from ``source`` to the nearest of ``targets``.

        Returns ``(zones, step indices, cost)``, or None when no target can be reached
        without entering a zone of ``avoid``.
        """
        self._check()
        ix = self.index
        answer = janus.query_once(self._route_goal, {
            "S": ix[source], "Ts": [ix[t] for t in targets], "Av": [ix[a] for a in avoid]})
        if not answer["truth"]:
            return None
        return [self.names[i] for i in answer["P"]], list(answer["E"]), float(answer["C"])

    def costs(self, source: str, targets: Sequence[str], avoid: Iterable[str] = ()
              ) -> list[Optional[float]]:
        """Minimal route costs from ``source`` to each of ``targets`` (None: unreachable)."""
        self._check()
        ix = self.index
        answer = janus.query_once(self._costs_goal, {
            "S": ix[source], "Ts": [ix[t] for t in targets], "Av": [ix[a] for a in avoid]})
        return [None if c == -1 else float(c) for c in answer["Cs"]]

    def call(self, goal: str, inputs: Optional[dict] = None) -> dict:
        """Run a constant goal text inside this mission's module (for tests and tools).

        ``goal`` must come from the program, never from a user; pass user data in ``inputs``.
        """
        self._check()
        return janus.query_once(f"{self.module}:({goal})", inputs or {})

    def solutions(self, goal: str, inputs: Optional[dict] = None, limit: int = 1000) -> list[dict]:
        """Up to ``limit`` solutions of a constant goal text inside this mission's module."""
        self._check()
        out = []
        q = janus.query(f"{self.module}:({goal})", inputs or {})
        try:
            for answer in q:
                out.append(answer)
                if len(out) >= limit:
                    break
        finally:
            q.close()
        return out
