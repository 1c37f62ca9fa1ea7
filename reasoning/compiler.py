"""Compile a :class:`~reasoning.mission.Mission` into Prolog: its facts plus the rules of
``prolog/gozone.pl``, as one self-contained file.

The output is deterministic (the same mission gives the same bytes) and loads under plain
``swipl FILE``: the module header exports travel/5, path/4, shortest/4 and shortest/5, so at
the top level ``?- shortest(a1, c2, Path, Cost).`` just works. Atoms are always written quoted;
numbers always as Prolog floats.

Examples
--------
>>> quote_atom("a1"), quote_atom("It's")
("'a1'", "'It\\\\'s'")
>>> prolog_float(60), prolog_float(1e-7)
('60.0', '1.0e-07')
"""

from __future__ import annotations

import math
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Optional

from .mission import Crosses, Elapsed, ElapsedAs, Mission, Until

__all__ = ["compile_mission", "mission_facts", "rules_text", "rules_path", "quote_atom",
           "prolog_float", "until_term", "until_value"]

_MARKER = re.compile(r"^%% gozone: (\w+)\s*$", re.M)


def rules_path() -> Path:
    """Where ``gozone.pl`` is: the checkout's ``prolog/`` folder, or the installed package data."""
    here = Path(__file__).resolve().parent.parent / "prolog" / "gozone.pl"
    if here.is_file():
        return here
    return Path(str(resources.files("gozone_prolog").joinpath("gozone.pl")))


@lru_cache(maxsize=1)
def _rule_sections() -> dict[str, str]:
    text = rules_path().read_text(encoding="utf-8")
    marks = list(_MARKER.finditer(text))
    sections = {}
    for i, m in enumerate(marks):
        end = marks[i + 1].start() if i + 1 < len(marks) else len(text)
        sections[m.group(1)] = text[m.end():end].strip("\n") + "\n"
    missing = {"header", "declarations", "rules"} - sections.keys()
    if missing:  # pragma: no cover - guards against editing gozone.pl carelessly
        raise RuntimeError(f"{rules_path()}: missing sections {sorted(missing)}")
    return sections


def quote_atom(name: str) -> str:
    """A Prolog quoted atom for ``name`` (any text is safe: quotes and backslashes escaped)."""
    return "'" + name.replace("\\", "\\\\").replace("'", "\\'").replace("\n", "\\n") + "'"


def prolog_float(x: float) -> str:
    """``x`` as a Prolog float literal (always with a dot, never ``inf`` or ``nan``)."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"not a finite number: {x}")
    text = repr(x)
    if "e" in text:
        mantissa, exponent = text.split("e")
        if "." not in mantissa:
            mantissa += ".0"
        text = f"{mantissa}e{exponent}"
    elif "." not in text:
        text += ".0"
    return text


def until_value(until: Until) -> tuple:
    """The arrival condition as a fact value: (functor, arg, ...)."""
    if isinstance(until, Elapsed):
        return ("elapsed", float(until.seconds))
    if isinstance(until, ElapsedAs):
        a, b = until.source
        if until.default is None:
            return ("elapsed_as", a, b)
        return ("elapsed_as", a, b, float(until.default))
    assert isinstance(until, Crosses)
    return ("crosses", float(until.depth), until.going or "either")


def until_term(until: Until) -> str:
    """The Prolog term for an arrival condition.

    >>> until_term(Crosses(1.5, None))
    "crosses(1.5, 'either')"
    """
    return _term(until_value(until))


def mission_facts(mission: Mission) -> list[tuple[str, list[tuple]]]:
    """The mission's facts, predicate by predicate, as plain values.

    Each entry is ``(name, rows)``; a row is a tuple of arguments where ``str`` stands for an
    atom, ``int``/``float`` for numbers, a list for a list and a tuple ``(functor, arg, ...)``
    for a compound term (``((j, c), e)`` is ``j-c-e``). :func:`compile_mission` writes them as
    text; the engine passes them to Prolog through janus. One source for both keeps the two
    identical.
    """
    ix = {zid: i + 1 for i, zid in enumerate(mission.zones)}
    moves: dict[str, list] = {zid: [] for zid in mission.zones}
    steps = []
    for s in mission.steps:
        steps.append((s.index, s.kind, s.source, s.target, s.cycle if s.cycle else "none",
                      float(s.heading), until_value(s.until), float(s.cost)))
        moves[s.source].append(((ix[s.target], float(s.cost)), s.index))
    return [
        ("mission_name", [(mission.name,)]),
        ("zone_count", [(len(mission.zones),)]),
        ("zone_ix", [(ix[zid], zid, float(z.east), float(z.north))
                     for zid, z in mission.zones.items()]),
        ("zone_cycle", [(zid, z.cycle) for zid, z in mission.zones.items() if z.cycle]),
        ("cycle", [(cid, list(c.zones)) for cid, c in mission.cycles.items()]),
        ("step", steps),
        ("adj", [(ix[zid], m) for zid, m in moves.items()]),
    ]


def rules_text(module: str) -> str:
    """The module header (named ``module``), declarations and rules, without facts."""
    sections = _rule_sections()
    return "\n".join([_header(module), sections["declarations"], sections["rules"]])


def _header(module: str) -> str:
    """gozone.pl's module header, naming ``module`` instead of ``gozone``."""
    return _rule_sections()["header"].replace(":- module(gozone,",
                                              f":- module({quote_atom(module)},", 1)


def _comment_safe(text: str) -> str:
    """Text that stays inside a `%` comment line: control characters escaped."""
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)


def _term(value) -> str:
    if isinstance(value, str):
        return quote_atom(value)
    if isinstance(value, bool):  # pragma: no cover - never produced
        raise TypeError("no booleans in facts")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return prolog_float(value)
    if isinstance(value, list):
        return "[" + ", ".join(_term(v) for v in value) + "]"
    if isinstance(value, tuple):
        if value and isinstance(value[0], str):
            return f"{value[0]}({', '.join(_term(v) for v in value[1:])})"
        return "-".join(_term(v) for v in value)  # ((j, c), e) -> j-c-e
    raise TypeError(f"cannot write {value!r} as Prolog")


def compile_mission(mission: Mission, module: Optional[str] = None) -> str:
    """The mission as one Prolog source text (facts and rules).

    Parameters
    ----------
    mission : Mission
    module : str, optional
        The module name in the header; default ``gozone_<mission name>``.

    Returns
    -------
    str
    """
    sections = _rule_sections()
    module = module or f"gozone_{mission.name}"
    header = _header(module)
    out: list[str] = [
        f"%   Mission {mission.name}, compiled by `gozone compile` from "
        f"{_comment_safe(Path(mission.path).name)}.",
        "%   Generated file: edit the mission YAML instead.",
        "",
        header,
        sections["declarations"],
        "%% gozone: facts",
    ]
    for name, rows in mission_facts(mission):
        for row in rows:
            out.append(f"{name}({', '.join(_term(v) for v in row)}).")
        out.append("")
    out.append(sections["rules"])
    return "\n".join(out)
