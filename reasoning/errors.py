"""The reasoning layer's exceptions, one per kind of answer a user gets.

- :class:`MissionError`: the mission file is wrong (exit code 2); carries ``path`` and ``line``.
- :class:`QueryError`: the query is malformed, names something unknown or contradicts itself
  (exit code 2).
- :class:`NoRoute`: the query is well formed but no route satisfies it (exit code 1).
"""

from __future__ import annotations

import difflib
from typing import Optional

__all__ = ["GozoneError", "LocatedError", "MissionError", "QueryError", "NoRoute",
           "LimitExceeded", "short_text", "did_you_mean"]


def short_text(text: str, limit: int = 40) -> str:
    """``text`` on one line, cut to ``limit`` characters for a message.

    >>> short_text("a\\nb"), short_text("x" * 50, 10)
    ('a b', 'xxxxxxx...')
    """
    text = text.replace("\n", " ")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def did_you_mean(name: str, known) -> str:
    """A `` (did you mean 'x'?)`` hint naming the closest of ``known``, or ``""``.

    >>> did_you_mean("smal_l", ["small_l", "big_l"])
    " (did you mean 'small_l'?)"
    """
    known = list(known)
    if len(known) > 5000:  # difflib is quadratic: look only at names of about that length
        known = [k for k in known if abs(len(k) - len(name)) <= 2 and k[:1] == name[:1]][:5000]
    close = difflib.get_close_matches(name, known, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


class GozoneError(Exception):
    """Base class of every error Go-Zone reports to a user."""


class LocatedError(GozoneError):
    """An input file that cannot be used, with the file and line where the problem is: its
    ``str`` is ``FILE:LINE: message`` (``FILE: message`` when no line applies)."""

    default_path = "<input>"

    def __init__(self, message: str, path: Optional[str] = None, line: Optional[int] = None):
        super().__init__(message)
        self.message = message
        self.path = self.default_path if path is None else path
        self.line = line

    def __str__(self) -> str:
        where = self.path if self.line is None else f"{self.path}:{self.line}"
        return f"{where}: {self.message}"


class MissionError(LocatedError):
    """A mission file that cannot be used, with the file and line where the problem is.

    >>> str(MissionError("leg b1 -> c9: unknown zone 'c9'", "ty_colo.yaml", 14))
    "ty_colo.yaml:14: leg b1 -> c9: unknown zone 'c9'"
    """

    default_path = "<mission>"


class QueryError(GozoneError):
    """A query that cannot be answered as written: syntax, unknown names, contradictions.

    ``column`` is the 1-based position in the query text where the problem is, when known.
    """

    def __init__(self, message: str, column: Optional[int] = None):
        super().__init__(message)
        self.message = message
        self.column = column

    def __str__(self) -> str:
        if self.column is None:
            return f"query: {self.message}"
        return f"query, column {self.column}: {self.message}"


class LimitExceeded(GozoneError):
    """A resource limit was reached before the answer was complete (exit code 3), e.g. a plan
    longer than ``max_steps`` steps."""


class NoRoute(GozoneError):
    """A well-formed query with no route that satisfies it."""

    def __init__(self, reason: str, query: str = ""):
        super().__init__(reason)
        self.reason = reason
        self.query = query

    def to_dict(self) -> dict:
        return {"status": "no_route", "query": self.query, "reason": self.reason}
