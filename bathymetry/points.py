"""Survey point files: one point per line, ``east north depth``, read and checked.

Fields are separated by spaces, tabs, commas or semicolons; ``#`` starts a comment; a first
line of column names is skipped. Every problem is a :class:`~bathymetry.errors.BathymetryError`
naming the file and the line.
"""

from __future__ import annotations

import math
import os
import re
from typing import Optional, Union

import numpy as np

from .errors import BathymetryError

__all__ = ["read_points"]

_FIELD_NAMES = ("east", "north", "depth")
# a comma or semicolon with any blanks around it, or a run of blanks: one separator
_SEPARATOR = re.compile(r"[ \t]*[,;][ \t]*|[ \t]+")
# what float() accepts that a survey file must not hold: digit grouping with underscores
_NOT_A_NUMBER = re.compile(r"_")


def read_points(path: Union[str, os.PathLike]) -> np.ndarray:
    """Read a bathymetry point file.

    Parameters
    ----------
    path : str or path-like
        A text file (UTF-8) of ``east north depth`` lines, see the module's documentation.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, 3)``, float: east, north, depth of each point in file order.

    Raises
    ------
    BathymetryError
        The file cannot be read or is not UTF-8; a line does not hold exactly three numbers;
        a number is NaN or infinite; fewer than three points; all points on one straight
        line (nothing to interpolate across). A depth <= 0 is land, not an error.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.NamedTemporaryFile("w", suffix=".xyz", delete=False) as f:
    ...     _ = f.write("# east north depth\\n0 0 1.0\\n10,0,1.5  # comma\\n0;10;2.0\\n")
    >>> read_points(f.name)
    array([[ 0. ,  0. ,  1. ],
           [10. ,  0. ,  1.5],
           [ 0. , 10. ,  2. ]])
    >>> os.unlink(f.name)
    """
    shown = os.fspath(path)
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise BathymetryError(f"cannot read the file: {e.strerror or e}", shown) from None
    if data.startswith(b"\xef\xbb\xbf"):  # a UTF-8 byte-order mark, as some editors write
        data = data[3:]
    fast = _plain_points(data)
    if fast is not None:
        return _check_points(fast, shown)
    rows: list[tuple[float, float, float]] = []
    seen_header = False
    for number, raw in enumerate(data.split(b"\n"), start=1):
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise BathymetryError(f"not UTF-8 text (byte 0x{raw[e.start]:02x} at column "
                                  f"{e.start + 1})", shown, number) from None
        if line.split("#", 1)[0].strip():
            if not rows and not seen_header and _is_header(line):
                seen_header = True  # a first line of column names, as exports write them
                continue
            rows.append(_parse_line(line, shown, number))
    return _check_points(np.array(rows, dtype=float).reshape(-1, 3), shown)


def _plain_points(data: bytes) -> Optional[np.ndarray]:
    """The points of a plain file (blank-separated numbers, three a line, no comment, an
    optional header line) in one numpy pass, or None: then the line-by-line reader, which
    names the line of any problem, reads it (a survey of 10^5 points in a tenth of the
    time)."""
    if b"#" in data or b"_" in data or b"," in data or b";" in data:
        return None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return None
    lines = text.split("\n")
    first = next((k for k, line in enumerate(lines) if line.strip()), None)
    if first is not None and _is_header(lines[first]):
        lines = lines[first + 1:]
    fields = [len(line.split()) for line in lines]
    if any(n not in (0, 3) for n in fields):
        return None
    try:
        values = np.array(" ".join(lines).split(), dtype=float)
    except ValueError:
        return None
    if not np.isfinite(values).all():
        return None
    return values.reshape(-1, 3)


def _is_header(line: str) -> bool:
    """A line of column names (``x y z``, ``east,north,depth``): no field is a number."""
    fields = [f for f in _SEPARATOR.split(line.split("#", 1)[0].strip()) if f]
    for field in fields:
        try:
            float(field)
            return False
        except ValueError:
            pass
    return all(re.fullmatch(r"[A-Za-z_][\w()\[\]./-]*", f) for f in fields)


def _parse_line(line: str, path: str, number: int) -> tuple[float, float, float]:
    text = line.split("#", 1)[0].strip()
    fields = _SEPARATOR.split(text)
    if "" in fields:
        raise BathymetryError("empty field (two separators in a row, or one at an end of the "
                              "line)", path, number)
    if len(fields) != 3:
        hint = " (decimal commas? write 1.5, not 1,5)" if len(fields) == 6 and "," in text \
            else ""
        raise BathymetryError(f"expected 3 fields 'east north depth', found {len(fields)}: "
                              f"{text!r}{hint}", path, number)
    values = []
    for name, field in zip(_FIELD_NAMES, fields):
        try:
            if _NOT_A_NUMBER.search(field):
                raise ValueError
            value = float(field)
        except ValueError:
            raise BathymetryError(f"{name} is not a number: {field!r}", path, number) from None
        if not math.isfinite(value):
            raise BathymetryError(f"{name} is not a finite number: {field!r}", path, number)
        values.append(value)
    return values[0], values[1], values[2]


def _check_points(points: np.ndarray, path: Optional[str]) -> np.ndarray:
    """The checks of a whole point set: enough points, not all on one line."""
    if len(points) < 3:
        raise BathymetryError(f"only {len(points)} point{'s' if len(points) != 1 else ''}: a "
                              "bathymetry needs at least 3, not all on one line", path)
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    singular = np.linalg.svd(xy, compute_uv=False)
    if singular[0] == 0.0 or singular[1] <= 1e-9 * singular[0]:
        raise BathymetryError(f"all {len(points)} points lie on one straight line: nothing to "
                              "interpolate across", path)
    return points


def _validated_points(points, path: Optional[str] = None) -> np.ndarray:
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as e:
        raise BathymetryError(f"points must be an (N, 3) array of numbers: {e}", path) from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise BathymetryError(f"points must have shape (N, 3), not {pts.shape}", path)
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        raise BathymetryError(f"point {int(np.argmax(bad))} is not finite: "
                              f"{pts[np.argmax(bad)].tolist()}", path)
    return _check_points(pts, path)
