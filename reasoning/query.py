"""The query language, format 1: parse a query into goals (nothing here touches Prolog).

::

    query  := [ "from" ZONE ] goal { "then" goal } [ "avoiding" item { "," item } ]
    goal   := "reach" target | "visit" item { "," item } | "visit" "all"
            | "loop" CYCLE INT ("time" | "times")
            | "survey" "all" [ "including" "uncertified" ] [ INT ("time" | "times") ]
    target := ZONE | "cycle" CYCLE
    item   := ZONE | "cycle" CYCLE

Keywords are case-insensitive; zone and cycle names are not. The parser accepts any text and
either returns a :class:`Query` or raises :class:`~reasoning.errors.QueryError`; it never
raises anything else. Names are only checked against a mission by the planner.

Examples
--------
>>> q = parse_query("from a1 loop small_l 2 times then reach d2 avoiding c3, cycle big_l")
>>> q.start.name, [type(g).__name__ for g in q.goals], [str(i) for i in q.avoid]
('a1', ['Loop', 'Reach'], ['c3', 'cycle big_l'])
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Optional, Union

from .errors import QueryError, did_you_mean
from .limits import MAX_LAPS

__all__ = ["Item", "Reach", "Visit", "Loop", "Survey", "Goal", "Query", "parse_query",
           "KEYWORDS", "MAX_TIMES", "MAX_QUERY_LENGTH"]

KEYWORDS = frozenset("from reach visit all loop time times survey then avoiding cycle including "
                     "uncertified".split())
MAX_TIMES = MAX_LAPS  # laps in one goal (reasoning.limits)
MAX_QUERY_LENGTH = 10_000
_TOKEN = re.compile(r"\s*(?:(?P<word>[A-Za-z][A-Za-z0-9_]*)|(?P<int>[0-9]+)|(?P<comma>,))")
_SPACE = re.compile(r"\s*\Z")


@dataclass(frozen=True)
class Item:
    """A zone, or (``kind == "cycle"``) every zone of a cycle; ``column`` is where it was."""

    kind: str
    name: str
    column: int = 0

    def __str__(self) -> str:
        return self.name if self.kind == "zone" else f"cycle {self.name}"


@dataclass(frozen=True)
class Reach:
    target: Item


@dataclass(frozen=True)
class Visit:
    items: Optional[tuple[Item, ...]]  # None: visit all


@dataclass(frozen=True)
class Loop:
    cycle: Item
    times: int


@dataclass(frozen=True)
class Survey:
    """``survey all``: every cycle ``times`` times; a mission with certified cycles in its
    ``stability:`` map surveys only those unless ``including uncertified``."""

    times: int = 1
    uncertified: bool = False


Goal = Union[Reach, Visit, Loop, Survey]


@dataclass(frozen=True)
class Query:
    text: str
    start: Optional[Item]
    goals: tuple[Goal, ...]
    avoid: tuple[Item, ...] = ()


@dataclass(frozen=True)
class _Tok:
    kind: str  # word, int, comma, end
    text: str
    column: int

    @property
    def keyword(self) -> Optional[str]:
        low = self.text.lower()
        return low if self.kind == "word" and low in KEYWORDS else None

    def shown(self) -> str:
        return "the end of the query" if self.kind == "end" else f"'{self.text}'"


def _hint(tok: _Tok, keywords) -> str:
    """`` (did you mean 'reach'?)`` when a mistyped word is close to one of ``keywords``."""
    if tok.kind != "word":
        return ""
    return did_you_mean(tok.text.lower(), keywords)


def _tokens(text: str) -> list[_Tok]:
    out, pos = [], 0
    while not _SPACE.match(text, pos):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            bad = pos + len(text[pos:]) - len(text[pos:].lstrip())
            ch = text[bad]
            shown = repr(ch) if ch.isprintable() else f"U+{ord(ch):04X}"
            raise QueryError(f"unexpected character {shown}", bad + 1)
        kind = m.lastgroup
        out.append(_Tok(kind, m.group(kind), m.start(kind) + 1))
        pos = m.end()
    out.append(_Tok("end", "", len(text) + 1))
    return out


class _Parser:
    def __init__(self, text: str):
        self.toks = _tokens(text)
        self.i = 0

    def peek(self) -> _Tok:
        return self.toks[self.i]

    def take(self) -> _Tok:
        tok = self.toks[self.i]
        if tok.kind != "end":
            self.i += 1
        return tok

    def accept(self, keyword: str) -> bool:
        if self.peek().keyword == keyword:
            self.i += 1
            return True
        return False

    def expect(self, *keywords: str) -> _Tok:
        tok = self.take()
        if tok.keyword not in keywords:
            want = " or ".join(f"'{k}'" for k in keywords)
            raise QueryError(f"expected {want}, got {tok.shown()}{_hint(tok, keywords)}",
                             tok.column)
        return tok

    def name(self, what: str) -> _Tok:
        tok = self.take()
        if tok.kind != "word" or tok.keyword is not None:
            detail = f"the keyword {tok.shown()}" if tok.keyword else tok.shown()
            raise QueryError(f"expected {what} name, got {detail}", tok.column)
        if len(tok.text) > 64:
            raise QueryError(f"{what} name longer than 64 characters", tok.column)
        return tok

    def item(self) -> Item:
        if self.accept("cycle"):
            tok = self.name("a cycle")
            return Item("cycle", tok.text, tok.column)
        tok = self.name("a zone")
        return Item("zone", tok.text, tok.column)

    def items(self) -> tuple[Item, ...]:
        items = [self.item()]
        while self.peek().kind == "comma":
            self.take()
            items.append(self.item())
        return tuple(items)

    def times(self) -> int:
        tok = self.take()
        if tok.kind != "int":
            raise QueryError(f"expected a number of laps, got {tok.shown()}", tok.column)
        n = int(tok.text) if len(tok.text) <= 9 else MAX_TIMES + 1
        if not 1 <= n <= MAX_TIMES:
            shown = tok.text if len(tok.text) <= 12 else tok.text[:9] + "..."
            raise QueryError(f"number of laps must be between 1 and {MAX_TIMES}, got {shown}",
                             tok.column)
        self.expect("time", "times")
        return n

    def _including(self) -> bool:
        if self.accept("including"):
            self.expect("uncertified")
            return True
        return False

    def goal(self) -> Goal:
        tok = self.take()
        kw = tok.keyword
        if kw == "reach":
            return Reach(self.item())
        if kw == "visit":
            if self.accept("all"):
                return Visit(None)
            return Visit(self.items())
        if kw == "loop":
            c = self.name("a cycle")
            return Loop(Item("cycle", c.text, c.column), self.times())
        if kw == "survey":
            self.expect("all")
            including = self._including()
            times = self.times() if self.peek().kind == "int" else 1
            including = self._including() or including
            return Survey(times, including)
        raise QueryError("expected a goal ('reach', 'visit', 'loop' or 'survey'), got "
                         f"{tok.shown()}{_hint(tok, ('reach', 'visit', 'loop', 'survey', 'from'))}",
                         tok.column)

    def query(self, text: str) -> Query:
        start = None
        if self.accept("from"):
            tok = self.name("a zone")
            start = Item("zone", tok.text, tok.column)
        goals = [self.goal()]
        while self.accept("then"):
            goals.append(self.goal())
        avoid: tuple[Item, ...] = ()
        if self.accept("avoiding"):
            avoid = self.items()
        tok = self.peek()
        if tok.kind != "end":
            if tok.kind == "comma":
                raise QueryError("unexpected ','; a list of items follows 'visit' or "
                                 "'avoiding'", tok.column)
            raise QueryError(f"expected 'then', 'avoiding' or the end of the query, got "
                             f"{tok.shown()}{_hint(tok, ('then', 'avoiding'))}", tok.column)
        return Query(text, start, tuple(goals), avoid)


def parse_query(text: str) -> Query:
    """Parse a query (format 1).

    Parameters
    ----------
    text : str

    Returns
    -------
    Query

    Raises
    ------
    QueryError
        For anything that is not a well-formed query, with the column of the problem.
    """
    if not isinstance(text, str):
        raise QueryError(f"a query is text, not {type(text).__name__}")
    if len(text) > MAX_QUERY_LENGTH:
        raise QueryError(f"query longer than {MAX_QUERY_LENGTH} characters")
    if not text.strip():
        raise QueryError("empty query; try 'reach ZONE' or 'loop CYCLE 2 times'")
    return _Parser(text).query(text)
