"""Grid axes: the resolution, the nodes covering an extent, and the largest grid allowed."""

from __future__ import annotations

import math
import numbers
from typing import Optional

import numpy as np

from .errors import BathymetryError

_MAX_GRID_NODES = 25_000_000


def _nice_step(value: float) -> float:
    """The largest of 1, 2, 5 times a power of ten that is at most ``value``."""
    power = 10.0 ** math.floor(math.log10(value))
    for m in (5.0, 2.0, 1.0):
        if m * power <= value * (1 + 1e-9):
            return m * power
    return power  # pragma: no cover - m = 1 always fits


def _resolution(value, source: Optional[str]) -> float:
    real = isinstance(value, numbers.Real) and not isinstance(value, bool)
    step = float(value) if real else math.nan
    if not (math.isfinite(step) and step > 0):
        raise BathymetryError(f"resolution must be a positive number of metres, not {value!r}",
                              source)
    return step


def _check_grid_size(x: np.ndarray, y: np.ndarray, source: Optional[str]) -> None:
    if len(x) * len(y) > _MAX_GRID_NODES:
        raise BathymetryError(f"a grid of {len(x)} x {len(y)} nodes is too large (at most "
                              f"{_MAX_GRID_NODES:.0e}): choose a coarser resolution", source)


def _axis(lo: float, hi: float, step: float, snap: bool) -> np.ndarray:
    """Grid nodes every ``step`` covering [lo, hi]; snapped to multiples of ``step``."""
    start = math.floor(lo / step + 1e-9) * step if snap else lo
    count = max(2, math.ceil((hi - start) / step - 1e-9) + 1)
    return start + step * np.arange(count, dtype=float)
