"""The error of a bathymetry that cannot be used, naming the file and the line."""

from __future__ import annotations

import os
from typing import Optional

__all__ = ["BathymetryError"]


class BathymetryError(ValueError):
    """A bathymetry that cannot be used, with the file and line where the problem is.

    ``path`` is None for points that did not come from a file, ``line`` is None for a
    problem of the whole file (unreadable, too few points, all on one line).

    >>> str(BathymetryError("depth is not a number: '3m'", "lake.xyz", 12))
    "lake.xyz:12: depth is not a number: '3m'"
    >>> str(BathymetryError("only 2 points", "lake.xyz"))
    'lake.xyz: only 2 points'
    """

    def __init__(self, message: str, path: Optional[str] = None, line: Optional[int] = None):
        super().__init__(message)
        self.message = message
        self.path = None if path is None else os.fspath(path)
        self.line = line

    def __str__(self) -> str:
        if self.path is None:
            return self.message if self.line is None else f"line {self.line}: {self.message}"
        where = self.path if self.line is None else f"{self.path}:{self.line}"
        return f"{where}: {self.message}"
