"""The proof in the world: where the vehicle can be, step by step, on the mission's bathymetry.

A net can be sound and the mission still unsafe (DESIGN section 6): an isobath the bathymetry
never reaches, a timeout long enough to carry the vehicle onto the shore. :func:`prove_world`
propagates a guaranteed over-approximation of the positions the vehicle can occupy along a
plan, under the mission's ``safety.errors``, and proves per step:

- ``isobath_not_reached`` -- every possible position meets the step's isobath (going its way,
  within the depth error, confirmed) before the step's timeout;
- ``shallow_reachable`` -- no possible position, grown by the stopping distance and the drift
  while stopping, is over land or water shallower than ``min_depth`` (plus the depth error);
- ``off_survey`` -- the same grown set stays on surveyed ground (known cells).

It also caps each step's timeout (:attr:`StepWorld.timeout`, ``capped``) at the earliest time
a possible position could come within the stopping distance of such water, *whatever the
echosounder says*: a vehicle whose sounder lies runs its step to that timeout and stops, before
the shallows. :func:`plan_timeouts` gives them for the plan, the net and the TINA export.

Representation
--------------
A boolean raster of the bathymetry's cells (the squares between grid nodes; blocks of them on a
huge grid) that may hold the vehicle. A cell's depth range is the range of its corners (the
grid is bilinear, so that is exact); a cell with an unknown corner is unknown. Motion is a
Minkowski sum: in a step of heading ``psi`` the vehicle's velocity lies in the convex set

    K = conv{ v u(theta) : v in [(1 - es) V, (1 + es) V], |theta - psi| <= eh }  (+)  disc(c)

(``u`` the unit vector of a nautical heading), so the positions at time ``tau`` of the step are
``S0 (+) tau K`` exactly, and those over a time window ``[a, b]`` are
``S0 (+) conv(aK U bK)``, convex too. During the turn that starts a step (``TURN_RATE``) the
heading lies anywhere on the arc from the previous heading. Each such sum is taken from the
step's start set in one go, rounded outward by one cell (a cell is kept when its square meets
the exact set), so the rounding never accumulates within a step and a band along a diagonal
isobath stays a band.

An isobath step (``crosses: D``) arms on the near side and fires after ``confirm`` readings
beyond ``D`` (:mod:`gozone_runtime.detector`); with readings within ``depth`` of the truth:

- the vehicle certainly arms where the cell is on the near side by more than the hysteresis
  and the depth error; the proof requires the first ``confirm_time`` of the step there (else
  the detector may never arm: ``isobath_not_reached``);
- once armed it certainly fires in cells beyond ``D`` by more than the depth error and farther
  than ``confirm_time`` of travel from any other cell (it has been beyond for ``confirm``
  readings): those cells are removed from the step's set. The step's end set, where it may
  fire, is the set's part where a reading beyond ``D`` is possible.

A timed step (``elapsed``) ends in its window ``[T, T + CONTROL_PERIOD]`` (the supervisor acts
at its next observation). ``elapsed_as`` is tied to its measured step's first run (the
supervisor measures it once): that run's end set is split by when a vehicle may fire there
(:func:`_measured_tracks`), each part carried to the first copy with its own durations, and
the copy flies each part for its own; later copies get the whole window, from anywhere.

Assumptions beyond ``safety.errors`` are named constants, reported with the proof: the
echosounder pings at least every :data:`PING_PERIOD`, the supervisor acts within
:data:`CONTROL_PERIOD`, the vehicle turns at :data:`TURN_RATE` or faster, and after an abort it
coasts ``speed x STOP_TIME`` metres along its heading (an exponential slow-down of time
constant ``STOP_TIME``) and drifts with the current meanwhile and for :data:`SURFACE_TIME` more,
until it rests at the surface.

Examples
--------
>>> from bathymetry import Bathymetry
>>> from reasoning.plan import Plan
>>> lake = Bathymetry.from_function(lambda e, n: 3.0 - 0.01 * e + 0 * n, (0, -50, 300, 50), 2.0)
>>> plan = Plan.from_dict({"query": "q", "start": "a", "steps": [{"from": "a", "to": "b",
...     "kind": "leg", "cycle": None, "heading": 90, "cost": 60,
...     "until": {"crosses": 2.0, "going": "shallower"}}]})
>>> w = prove_world(plan, lake, zones={"a": (50.0, 0.0), "b": (100.0, 0.0)})
>>> w.status, w.steps[0].problems
('safe', [])
"""

from __future__ import annotations

import math
import os
import time as _time
from dataclasses import dataclass, field, replace
from typing import Optional

import numpy as np

from reasoning.mission import Crosses, Elapsed, ElapsedAs, Errors, Mission, Safety
from reasoning.plan import Plan, PlanStep

from .mission_net import _expected

__all__ = ["PING_PERIOD", "CONTROL_PERIOD", "TURN_RATE", "STOP_TIME", "SURFACE_TIME",
           "MAX_CELLS", "Assumptions", "StepWorld", "WorldProof", "prove_world",
           "plan_timeouts", "default_timeouts", "mission_world", "plot_world", "attach_world",
           "CellRaster", "dilate_cells", "velocity_polygon", "disc_polygon", "minkowski_sum",
           "convex_hull"]

#: s: the echosounder gives a reading at least this often (the Riptide's 2 Hz; the Folaga 5 Hz).
PING_PERIOD = 0.5
#: s: the supervisor sees an observation and commands at least this often.
CONTROL_PERIOD = 0.5
#: deg/s: the vehicle turns at least this fast toward a new heading (the Folaga's 10 deg/s).
TURN_RATE = 10.0
#: s: after an abort the thrust stops and the vehicle coasts ``speed x STOP_TIME`` metres (the
#: integral of a slow-down of this time constant: the Folaga's 5 s).
STOP_TIME = 5.0
#: s: after the slow-down, until the vehicle rests at the surface; the current drifts it all
#: along (``current x (STOP_TIME + SURFACE_TIME)``).
SURFACE_TIME = 20.0
#: cells: a finer grid is proved on blocks of cells (each block's depth range is its cells').
MAX_CELLS = 400_000
_PAD = 24  # cells of unknown ground around the grid, so that leaving it is seen
_ARC = 8  # chords per arc of a velocity polygon
_DISC = 16  # sides of the polygon circumscribing a disc
_MAX_SAMPLES = 400  # time windows of one step
_TURN_PIECE = 30.0  # deg: the pieces of a turn's arc, each with its time budget
#: pieces a side of a measured step's start set, each marched alone for its copies' tracks
PIECES = 1
#: s: the firing windows of a measured step (its copies' tracks)
MEASURE_DT = 0.5


@dataclass(frozen=True)
class Assumptions:
    """What the proof assumes: the mission's ``safety.errors`` and the named constants."""

    speed: float  # m/s, the cruise speed
    heading_error: float = 3.0
    speed_error: float = 0.1
    current: float = 0.05
    depth_error: float = 0.1
    start_radius: float = 5.0
    min_depth: float = 0.5
    hysteresis: float = 0.10
    confirm: int = 3
    ping_period: float = PING_PERIOD
    control_period: float = CONTROL_PERIOD
    turn_rate: float = TURN_RATE
    stop_time: float = STOP_TIME
    surface_time: float = SURFACE_TIME

    @classmethod
    def of(cls, mission: Optional[Mission] = None, *, speed: Optional[float] = None,
           errors: Optional[Errors] = None, safety: Optional[Safety] = None,
           **constants) -> "Assumptions":
        """The assumptions of a mission (or the defaults), keywords overriding."""
        safety = safety or (mission.safety if mission is not None else Safety())
        errors = errors or safety.errors
        det = mission.detection if mission is not None else None
        return cls(speed=speed if speed is not None else (mission.speed if mission else 1.0),
                   heading_error=errors.heading, speed_error=errors.speed,
                   current=errors.current, depth_error=errors.depth,
                   start_radius=errors.start, min_depth=safety.min_depth,
                   hysteresis=det.hysteresis if det else 0.10,
                   confirm=det.confirm if det else 3, **constants)

    @property
    def vmin(self) -> float:
        return self.speed * (1.0 - self.speed_error)

    @property
    def vmax(self) -> float:
        return self.speed * (1.0 + self.speed_error)

    @property
    def ground_speed(self) -> float:
        """The fastest the vehicle moves over the ground, m/s."""
        return self.vmax + self.current

    @property
    def confirm_time(self) -> float:
        """s: from the first reading beyond a threshold to the supervisor acting on it."""
        return self.confirm * self.ping_period + self.control_period

    @property
    def stop_distance(self) -> float:
        """m: how far the vehicle can go after an abort: coasting along its heading, and the
        current's drift until it rests at the surface."""
        return self.vmax * self.stop_time + self.current * (self.stop_time + self.surface_time)

    def to_dict(self) -> dict:
        return {"heading": self.heading_error, "speed": self.speed_error,
                "current": self.current, "depth": self.depth_error,
                "start": self.start_radius, "cruise_speed": self.speed,
                "min_depth": self.min_depth, "hysteresis": self.hysteresis,
                "confirm": self.confirm, "ping_period": self.ping_period,
                "control_period": self.control_period, "turn_rate": self.turn_rate,
                "stop_time": self.stop_time, "surface_time": self.surface_time,
                "stop_distance": round(self.stop_distance, 6)}

    def text(self) -> str:
        return (f"heading +/-{self.heading_error:g} deg, speed +/-{100 * self.speed_error:g}%, "
                f"current <= {self.current:g} m/s, depth +/-{self.depth_error:g} m")


@dataclass
class StepWorld:
    """The proof of one plan step: where the vehicle can be during it, and what is wrong."""

    step: int  # 1-based
    source: str
    target: str
    timeout: float  # the step's timeout, capped when the bathymetry shortens it
    capped: bool
    duration: Optional[tuple]  # (earliest, latest) s the step may last; None: never ends
    cells: Optional[np.ndarray] = None  # raster of the cells the vehicle may occupy
    extent: Optional[tuple] = None  # ((e0, n0), (e1, n1))
    problems: list = field(default_factory=list)
    uncapped: float = 0.0  # the timeout before the cap
    end: Optional[np.ndarray] = None  # where the step may end: the next step's start

    def to_dict(self) -> dict:
        ext = None if self.extent is None else [[round(v, 3) for v in p] for p in self.extent]
        return {"step": self.step, "from": self.source, "to": self.target, "extent": ext,
                "timeout": round(self.timeout, 6), "capped": self.capped,
                "duration": None if self.duration is None
                else [round(self.duration[0], 6), round(self.duration[1], 6)],
                "problems": list(self.problems)}


@dataclass
class WorldProof:
    """The proof in the world of a plan: ``status`` safe or unsafe, one :class:`StepWorld` a
    step (fewer when the set empties: no vehicle can get further)."""

    bathymetry: str
    assumptions: Assumptions
    steps: list
    raster: "_Raster"
    seconds: float = 0.0

    @property
    def problems(self) -> list:
        return [p for s in self.steps for p in s.problems]

    @property
    def status(self) -> str:
        return "unsafe" if self.problems else "safe"

    def contains(self, k: int, east, north) -> np.ndarray:
        """Whether positions may be held during step ``k`` (0-based) by the proof's set."""
        r = self.raster
        cells = self.steps[k].cells
        i = np.floor((np.asarray(east, dtype=float) - r.x0) / r.cell[0]).astype(int)
        j = np.floor((np.asarray(north, dtype=float) - r.y0) / r.cell[1]).astype(int)
        ok = (i >= 0) & (j >= 0) & (i < r.shape[1]) & (j < r.shape[0])
        out = np.zeros(np.shape(i), dtype=bool)
        out[ok] = cells[j[ok], i[ok]]
        return out

    def timeouts(self) -> list:
        return [(s.timeout, s.capped) for s in self.steps]

    def to_dict(self) -> dict:
        dx, dy = self.raster.cell
        return {"status": self.status, "bathymetry": self.bathymetry,
                "assumptions": self.assumptions.to_dict(),
                "raster": {"cell": [dx, dy], "shape": list(self.raster.shape)},
                "seconds": round(self.seconds, 3),
                "steps": [s.to_dict() for s in self.steps]}

    def text(self) -> str:
        """The one line of ``validate``'s text output (and one a problem, indented)."""
        head = f"on {self.bathymetry}, {self.assumptions.text()}: "
        if not self.problems:
            return head + "SAFE"
        kinds = sorted({p["kind"] for p in self.problems})
        lines = [head + f"UNSAFE ({len(self.problems)} problem(s): {', '.join(kinds)})"]
        lines += [f"    {p['message']}" for p in self.problems[:12]]
        if len(self.problems) > 12:
            lines.append(f"    (+{len(self.problems) - 12} more)")
        return "\n".join(lines)


# --- the raster ------------------------------------------------------------------------------
class _Raster:
    """The cells of a bathymetry (blocks of ``block`` x ``block`` grid cells on a huge grid),
    padded with unknown ground, with each cell's depth range."""

    def __init__(self, bathy, max_cells: int = MAX_CELLS):
        z = np.asarray(bathy.depths, dtype=float)
        corners = np.stack([z[:-1, :-1], z[:-1, 1:], z[1:, :-1], z[1:, 1:]])
        with np.errstate(invalid="ignore"):
            dmin = corners.min(axis=0)  # NaN where a corner is unknown
            dmax = corners.max(axis=0)
        ny, nx = dmin.shape
        block = 1
        while (ny // block + 1) * (nx // block + 1) > max_cells:
            block += 1
        if block > 1:  # a block's range is its cells' range; a partial block at the edge too
            py, px = -ny % block, -nx % block
            dmin = np.pad(dmin, ((0, py), (0, px)), constant_values=np.nan)
            dmax = np.pad(dmax, ((0, py), (0, px)), constant_values=np.nan)
            shape = (dmin.shape[0] // block, block, dmin.shape[1] // block, block)
            dmin = dmin.reshape(shape)
            dmax = dmax.reshape(shape)
            with np.errstate(invalid="ignore"):
                unknown = np.isnan(dmin).any(axis=(1, 3))
                dmin = np.where(unknown, np.nan, np.nanmin(dmin, axis=(1, 3)))
                dmax = np.where(unknown, np.nan, np.nanmax(dmax, axis=(1, 3)))
        rx, ry = bathy.resolution
        self.block = block
        self.cell = (rx * block, ry * block)
        pad = _PAD
        self.dmin = np.pad(dmin, pad, constant_values=np.nan)
        self.dmax = np.pad(dmax, pad, constant_values=np.nan)
        self.known = ~np.isnan(self.dmin)
        self.shape = self.dmin.shape
        # west and south edges of cell (0, 0), padding included
        self.x0 = float(bathy.x[0]) - pad * self.cell[0]
        self.y0 = float(bathy.y[0]) - pad * self.cell[1]
        self._kernels: dict = {}  # polygon -> kernel (kernel())
        self.edge = np.zeros(self.shape, dtype=bool)  # the outermost ring: the set left the grid
        self.edge[[0, -1], :] = True
        self.edge[:, [0, -1]] = True

    def centre(self, j: int, i: int) -> tuple:
        return (self.x0 + (i + 0.5) * self.cell[0], self.y0 + (j + 0.5) * self.cell[1])

    def extent(self, mask: np.ndarray) -> Optional[tuple]:
        rows = np.flatnonzero(mask.any(axis=1))
        cols = np.flatnonzero(mask.any(axis=0))
        if not len(rows):
            return None
        dx, dy = self.cell
        return ((self.x0 + cols[0] * dx, self.y0 + rows[0] * dy),
                (self.x0 + (cols[-1] + 1) * dx, self.y0 + (rows[-1] + 1) * dy))

    def disc(self, east: float, north: float, radius: float) -> np.ndarray:
        """The cells whose square meets the disc."""
        dx, dy = self.cell
        xs = self.x0 + np.arange(self.shape[1]) * dx
        ys = self.y0 + np.arange(self.shape[0]) * dy
        # nearest point of each cell's square to the centre
        nx_ = np.clip(east, xs, xs + dx)
        ny_ = np.clip(north, ys, ys + dy)
        return ((nx_[None, :] - east) ** 2 + (ny_[:, None] - north) ** 2
                <= radius * radius + 1e-9)

    def kernel(self, polygon: np.ndarray) -> tuple:
        """The cell offsets of a dilation by a convex polygon (metres): offsets ``o`` whose
        displacement ``o x cell`` lies in the polygon grown by a cell each way, so that a cell
        is kept when its square meets the exact sum. Returns (array, row0, col0), the array
        shared (never to be changed in place)."""
        key = (polygon.shape, polygon.tobytes())
        found = self._kernels.get(key)
        if found is None:
            if len(self._kernels) >= 512:
                self._kernels.clear()
            k, kr, kc = self._kernel_of(polygon)
            found = self._kernels[key] = (k, kr, kc, _row_spans(k), _row_spans(k.T))
        return found[:3]

    def _spans(self, polygon: np.ndarray) -> tuple:
        self.kernel(polygon)
        return self._kernels[(polygon.shape, polygon.tobytes())]

    def _kernel_of(self, polygon: np.ndarray) -> tuple:
        dx, dy = self.cell
        box = np.array([[-dx, -dy], [dx, -dy], [dx, dy], [-dx, dy]]) * (1 + 1e-9)
        hull = _sum(polygon, box)  # convex, counter-clockwise
        lo = np.floor(hull.min(axis=0) / (dx, dy)).astype(int)
        hi = np.ceil(hull.max(axis=0) / (dx, dy)).astype(int)
        ox = np.arange(lo[0], hi[0] + 1) * dx
        oy = np.arange(lo[1], hi[1] + 1) * dy
        # each row of offsets meets the convex polygon in one interval [xl, xr]: the extreme
        # abscissae of the edges crossing that row (both ends of a horizontal edge)
        a, b = hull, np.roll(hull, -1, axis=0)
        eps = max(dx, dy) * 1e-9
        y0, y1 = a[:, 1:2], b[:, 1:2]
        x0, x1 = a[:, 0:1], b[:, 0:1]
        rows = oy[None, :]
        span = (rows >= np.minimum(y0, y1) - eps) & (rows <= np.maximum(y0, y1) + eps)
        flat = np.abs(y1 - y0) <= eps
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.clip(np.where(flat, 0.0, (rows - y0) / (y1 - y0)), 0.0, 1.0)
        x = x0 + t * (x1 - x0)
        xl = np.min(np.where(span, np.where(flat, np.minimum(x0, x1), x), np.inf), axis=0)
        xr = np.max(np.where(span, np.where(flat, np.maximum(x0, x1), x), -np.inf), axis=0)
        inside = (ox[None, :] >= xl[:, None] - eps) & (ox[None, :] <= xr[:, None] + eps)
        return inside, int(lo[1]), int(lo[0])

    def dilate(self, mask: np.ndarray, polygon: np.ndarray) -> np.ndarray:
        """``mask (+) polygon``, rounded outward to cells (clipped at the raster's edge)."""
        out = np.zeros(self.shape, dtype=bool)
        rows = np.flatnonzero(mask.any(axis=1))
        if not len(rows):
            return out
        cols = np.flatnonzero(mask.any(axis=0))
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        k, kr, kc, spans, column_spans = self._spans(polygon)
        window = mask[r0:r1, c0:c1]
        if spans is not None and window.size * k.size > 40_000:
            # one pass a kernel row, or a kernel column when it has fewer (the transpose)
            if column_spans is not None and k.shape[1] < k.shape[0]:
                full = _dilate_rows(window.T, column_spans, k.shape[0]).T
            else:
                full = _dilate_rows(window, spans, k.shape[1])
        else:
            full = dilate_cells(window, k)
        # full[a, b] is the cell (r0 + kr + a, c0 + kc + b)
        R0, C0 = r0 + kr, c0 + kc
        a0, b0 = max(0, -R0), max(0, -C0)
        a1 = min(full.shape[0], self.shape[0] - R0)
        b1 = min(full.shape[1], self.shape[1] - C0)
        if a1 > a0 and b1 > b0:
            out[R0 + a0:R0 + a1, C0 + b0:C0 + b1] = full[a0:a1, b0:b1]
        return out


def dilate_cells(window: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """The full dilation of a window of cells by a kernel of cell offsets (both boolean):
    ``out[a, b]`` holds when some ``window[a - i, b - j]`` and ``kernel[i, j]`` do, ``out``
    being ``window.shape + kernel.shape - 1``. A few cells are copied one by one; a kernel
    whose rows are runs (a convex polygon's) goes by :func:`_dilate_rows`; else one shifted
    copy of the window per offset. The proof's dilation (:meth:`_Raster.dilate`) and the
    supervisor's on-line set (:mod:`gozone_runtime.where`) share it."""
    k = kernel
    H, W = window.shape
    kh, kw = k.shape
    if np.count_nonzero(window) > 8 and k.any():
        spans = _row_spans(k)
        if spans is not None:
            return _dilate_rows(window, spans, kw)
    full = np.zeros((H + kh - 1, W + kw - 1), dtype=bool)
    cells = np.nonzero(window)
    offsets = np.nonzero(k)
    if len(cells[0]) <= len(offsets[0]):
        for a, b in zip(*cells):
            full[a:a + kh, b:b + kw] |= k
    else:
        for i, j in zip(*offsets):
            full[i:i + H, j:j + W] |= window
    return full


def _row_spans(kernel: np.ndarray) -> Optional[tuple]:
    """(first, last) column of each kernel row, a row with none as (1, 0), when every row of
    the kernel is one run of cells (a convex polygon's kernel is); None otherwise."""
    filled = kernel.any(axis=1)
    first = np.where(filled, kernel.argmax(axis=1), 1)
    last = np.where(filled, kernel.shape[1] - 1 - kernel[:, ::-1].argmax(axis=1), 0)
    if int(kernel.sum()) != int(np.maximum(last - first + 1, 0).sum()):
        return None
    return first.tolist(), last.tolist()


def _dilate_rows(window: np.ndarray, spans: tuple, width: int) -> np.ndarray:
    """:func:`dilate_cells` for a kernel whose rows are runs of cells (``spans``, from
    :func:`_row_spans`; ``width`` its number of columns), exactly: each kernel row ORs the
    window stretched sideways by its run, the stretches built by doubling (a run of ``L`` is
    two overlapping runs of the power of two below it), shared by the rows of equal runs."""
    first, last = spans
    h, w = window.shape
    lengths = [b - a + 1 for a, b in zip(first, last) if b >= a]
    longest = max(lengths)
    doubled = {1: window}  # p -> the window stretched by [0, p - 1] (w + p - 1 columns)
    p = 1
    while 2 * p <= longest:
        prev = doubled[p]
        nxt = np.zeros((h, w + 2 * p - 1), dtype=bool)
        nxt[:, :prev.shape[1]] = prev
        nxt[:, p:p + prev.shape[1]] |= prev
        doubled[2 * p] = nxt
        p *= 2
    stretched: dict = {}
    full = np.zeros((h + len(first) - 1, w + width - 1), dtype=bool)
    for r, (a, b) in enumerate(zip(first, last)):
        if b < a:
            continue
        n = b - a + 1
        row = stretched.get(n)
        if row is None:
            q = 1 << (n.bit_length() - 1)
            row = doubled[q]
            if q != n:
                row = np.zeros((h, w + n - 1), dtype=bool)
                row[:, :w + q - 1] = doubled[q]
                row[:, n - q:n - q + w + q - 1] |= doubled[q]
            stretched[n] = row
        full[r:r + h, a:a + row.shape[1]] |= row
    return full


def _convolve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The full 2-D convolution of two 0/1 arrays by FFT (counts, to within rounding)."""
    shape = (a.shape[0] + b.shape[0] - 1, a.shape[1] + b.shape[1] - 1)
    fshape = [_fast_size(n) for n in shape]
    fa = np.fft.rfft2(a.astype(float), fshape)
    fb = np.fft.rfft2(b.astype(float), fshape)
    return np.fft.irfft2(fa * fb, fshape)[:shape[0], :shape[1]]


def _fast_size(n: int) -> int:
    """The least 2^a 3^b 5^c >= n (a size the FFT handles fast)."""
    best = 1 << (n - 1).bit_length()
    f5 = 1
    while f5 < best:
        f35 = f5
        while f35 < best:
            f = f35
            while f < n:
                f *= 2
            best = min(best, f)
            f35 *= 3
        f5 *= 5
    return best


# --- convex polygons ------------------------------------------------------------------------
def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull, counter-clockwise (Andrew's monotone chain); degenerate input kept as the
    few distinct points (the kernel test then needs the box sum, which is never degenerate)."""
    # the distinct points in lexicographic order (as numpy's unique rows), then the chain on
    # Python floats: the same IEEE arithmetic, without numpy's per-element overhead
    pts = sorted(set(map(tuple, np.round(np.asarray(points, dtype=float), 12).tolist())))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    lower = _chain(pts)
    upper = _chain(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _chain(pts: list) -> list:
    """One half of Andrew's monotone chain: the points turning left, in order."""
    out: list = []
    for p in pts:
        px, py = p
        while len(out) >= 2:
            ox, oy = out[-2]
            ax, ay = out[-1]
            if (ax - ox) * (py - oy) - (ay - oy) * (px - ox) <= 0:
                out.pop()
            else:
                break
        out.append(p)
    return out


def _sum(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Minkowski sum of two convex polygons (counter-clockwise vertex arrays, as :func:`_hull`
    gives them): their edges merged by angle, from the sum of their lowest vertices."""
    a, b = _from_lowest(a), _from_lowest(b)
    edges = np.concatenate((a[1:] - a[:-1], a[:1] - a[-1:], b[1:] - b[:-1], b[:1] - b[-1:]))
    edges = edges[np.abs(edges).sum(axis=1) > 1e-12]
    origin = a[0] + b[0]
    if not len(edges):
        return origin[None, :]
    angle = np.arctan2(edges[:, 1], edges[:, 0]) % (2 * math.pi)
    walk = np.cumsum(edges[np.argsort(angle, kind="stable")], axis=0)
    return np.vstack([origin, origin + walk[:-1]])


def _from_lowest(p: np.ndarray) -> np.ndarray:
    k = int(np.lexsort((p[:, 0], p[:, 1]))[0])
    return np.concatenate((p[k:], p[:k])) if k else p


def _union(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return _hull(np.vstack([a, b]))


def _scale(a: np.ndarray, t: float) -> np.ndarray:
    return a * t


def _disc(radius: float) -> np.ndarray:
    """A polygon holding the disc (circumscribed)."""
    if radius <= 0:
        return np.zeros((1, 2))
    r = radius / math.cos(math.pi / _DISC)
    a = np.arange(_DISC) * 2 * math.pi / _DISC
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def _velocities(a: Assumptions, lo: float, hi: float) -> np.ndarray:
    """A convex polygon holding ``conv{v u(theta): v in [vmin, vmax], lo <= theta <= hi}``
    (nautical degrees) plus the current's disc."""
    span = hi - lo
    if span >= 360.0:
        core = _disc(a.vmax)
    else:
        n = max(1, int(math.ceil(span / (90.0 / _ARC))))
        th = np.radians(np.linspace(lo, hi, n + 1))
        inner = np.array([(a.vmin * math.sin(t), a.vmin * math.cos(t)) for t in (th[0], th[-1])])
        core = _hull(np.vstack([_arc_cover(a.vmax, th), inner]))
    return _sum(core, _disc(a.current))


def _arc_cover(radius: float, th: np.ndarray) -> np.ndarray:
    """Points whose hull holds the arc of ``radius`` over the angles ``th``: its ends and, for
    each piece, the corner where the tangents at the piece's ends meet (outside the arc)."""
    pts = [(radius * math.sin(t), radius * math.cos(t)) for t in (th[0], th[-1])]
    for t0, t1 in zip(th[:-1], th[1:]):
        r = radius / math.cos((t1 - t0) / 2)
        m = (t0 + t1) / 2
        pts.append((r * math.sin(m), r * math.cos(m)))
    return np.array(pts)


def _turn_arc(previous: Optional[float], heading: float) -> tuple:
    """(lo, hi, degrees turned, +1 to starboard or -1 to port): the headings the vehicle may hold while it turns from
    ``previous`` to ``heading`` the shortest way (port when exactly opposite), as in the
    simulator and the Folaga's steering."""
    if previous is None:
        return heading, heading, 0.0, 1.0
    err = (heading - previous + 180.0) % 360.0 - 180.0
    if err >= 0:
        return previous, previous + err, err, 1.0
    return previous + err, previous, -err, -1.0


# --- the proof --------------------------------------------------------------------------------
class _Motion:
    """Where a vehicle starting a step can be after ``tau`` seconds: ``Q(tau)``, a Minkowski
    sum of phases, each a duration times a convex set of velocities: the turn (a control period
    for the command to reach the vehicle, then the turn at :data:`TURN_RATE` at least) on any
    heading between the previous one and the step's, then the step's heading."""

    def __init__(self, a: Assumptions, previous: Optional[float], heading: float):
        lo, hi, turned, sign = _turn_arc(previous, heading)
        eh = a.heading_error
        self._memo: dict = {}  # ("at", tau) / ("tight", t0, t1) -> polygon
        self.straight = _velocities(a, heading - eh, heading + eh)
        bare = Assumptions(speed=1.0, speed_error=0.0, current=0.0)  # unit vectors only
        self.headings = _velocities(bare, lo - eh, hi + eh)
        self.phases: list = []  # (start, end, velocities)
        t = 0.0
        if turned > 0:
            turning = _velocities(a, lo - eh, hi + eh)
            self.phases.append((0.0, a.control_period + turned / a.turn_rate, turning))
            t = a.control_period
            t += turned / a.turn_rate
        self.turn_time = t
        # The turn as a time budget (intersected with the phases above, both holding every
        # path): the vehicle holds the old heading for at most a control period, then turns
        # toward the new one at TURN_RATE or faster, so it spends at most d_j = (arc j) /
        # TURN_RATE on each piece j of the arc, and the rest of the time on the new heading.
        # Writing its displacement as tau k + sum_j s_j (v_j - k), 0 <= s_j <= d_j, the
        # current (common to both) cancels out of v_j - k: Q(tau) lies in
        # tau K (+) sum_j [0, min(d_j, tau)] (V_j (+) -K'), K' and V_j without the current.
        self.slack: list = []  # (d_j, V_j (+) -K')
        if turned > 0:
            still = replace(a, current=0.0)
            back = -_velocities(still, heading - eh, heading + eh)
            n = max(1, int(math.ceil(turned / _TURN_PIECE)))
            edges = np.linspace(0.0, turned, n + 1)
            start = lo if sign > 0 else hi
            for j, (e0, e1) in enumerate(zip(edges[:-1], edges[1:])):
                h0, h1 = sorted((start + sign * e0, start + sign * e1))
                d = (e1 - e0) / a.turn_rate + (a.control_period if j == 0 else 0.0)
                self.slack.append((d, _sum(_velocities(still, h0 - eh, h1 + eh), back)))

    def _tight(self, t0: float, t1: float) -> np.ndarray:
        """The budgeted turn's convex set holding ``{Q(tau): t0 <= tau <= t1}``
        (its slack grows with tau: taken at ``t1``)."""
        key = ("tight", t0, t1)
        if key not in self._memo:
            self._memo[key] = self._tight_of(t0, t1)
        return self._memo[key]

    def _tight_of(self, t0: float, t1: float) -> np.ndarray:
        out = _union(self.straight * t0, self.straight * t1)
        zero = np.zeros((1, 2))
        for d, slack in self.slack:
            out = _sum(out, _union(zero, slack * min(d, t1)))
        return out

    def reach(self, raster: "_Raster", cells: np.ndarray, tau: float) -> np.ndarray:
        """The cells a vehicle starting in ``cells`` may hold ``tau`` seconds in."""
        out = raster.dilate(cells, self.at(tau))
        if self.slack and out.any():
            out &= raster.dilate(cells, self._tight(tau, tau))
        return out

    def sweep(self, raster: "_Raster", cells: np.ndarray, t0: float, t1: float) -> np.ndarray:
        """The cells a vehicle starting in ``cells`` may hold between ``t0`` and ``t1``."""
        out = np.zeros(raster.shape, dtype=bool)
        for piece in self.window(t0, t1):
            out |= raster.dilate(cells, piece)
        if self.slack and out.any():
            out &= raster.dilate(cells, self._tight(t0, t1))
        return out

    def stopping(self, a: Assumptions) -> np.ndarray:
        """Where the vehicle may go after an abort, from where it is: coasting ``speed x
        stop_time`` along any heading of the step (turn included), then the current's drift
        while it slows down and surfaces."""
        coast = _union(np.zeros((1, 2)), self.headings * (a.vmax * a.stop_time))
        return _sum(coast, _disc(a.current * (a.stop_time + a.surface_time)))

    def increment(self, t0: float, t1: float) -> np.ndarray:
        """The displacement from ``tau = t0`` to ``t1``: ``Q(t1) = Q(t0) (+) increment``."""
        out = np.zeros((1, 2))
        for p0, p1, vel in self.phases:
            d = min(t1, p1) - max(t0, p0)
            if d > 0:
                out = _sum(out, vel * d)
        d = t1 - max(t0, self.turn_time)
        if d > 0:
            out = _sum(out, self.straight * d)
        return out

    def at(self, tau: float) -> np.ndarray:
        key = ("at", tau)
        if key not in self._memo:  # the polygons are never changed in place: shared
            self._memo[key] = self.increment(0.0, tau)
        return self._memo[key]

    def window(self, t0: float, t1: float) -> list:
        """Convex pieces of ``{Q(tau): t0 <= tau <= t1}`` (split at the phases' ends: within
        one phase ``Q`` is ``A (+) s V``, whose union over an interval of ``s`` is convex)."""
        cuts = [t0] + [p1 for _, p1, _ in self.phases if t0 < p1 < t1] + [t1]
        if self.turn_time not in cuts and t0 < self.turn_time < t1:
            cuts.insert(-1, self.turn_time)
        cuts = sorted(set(cuts))
        if len(cuts) == 1:
            q = self.at(t0)
            return [q]
        return [_union(self.at(u), self.at(v)) for u, v in zip(cuts[:-1], cuts[1:])]


def default_timeouts(plan: Plan, timeout_factor: float = 3.0) -> list:
    """Each step's timeout as the mission net gives it (the step's own, else the factor times
    its expected duration), uncapped."""
    return [s.timeout if s.timeout is not None else timeout_factor * _expected(s, plan)
            for s in plan.steps]


def prove_world(plan: Plan, bathy, *, zones: dict, assumptions: Optional[Assumptions] = None,
                mission: Optional[Mission] = None, name: Optional[str] = None,
                max_cells: int = MAX_CELLS, coupled: bool = True) -> WorldProof:
    """Prove ``plan`` on the bathymetry ``bathy`` (see the module's docstring).

    Parameters
    ----------
    plan : Plan
    bathy : bathymetry.Bathymetry
    zones : dict
        Zone id -> (east, north), for the start disc (and defect positions).
    assumptions : Assumptions, optional
        Default: :meth:`Assumptions.of` the mission (or the defaults).
    mission : Mission, optional
        Gives the assumptions and the timeout factor.
    name : str, optional
        The bathymetry's name in the report (default: its file's base name).
    max_cells : int
        A finer grid is proved on blocks of cells.
    coupled : bool
        Tie an ``elapsed_as`` step to its measured step (the default): a vehicle flies it for
        as long as its own measured step took, the measured step's end set being split by its
        duration. False gives every vehicle any duration the measured step may take (looser).

    Returns
    -------
    WorldProof
    """
    started = _time.perf_counter()
    a = assumptions or Assumptions.of(mission)
    factor = mission.timeout_factor if mission is not None else 3.0
    raster = _Raster(bathy, max_cells)
    ed = a.depth_error
    unknown = ~raster.known
    with np.errstate(invalid="ignore"):
        shallow = raster.known & (raster.dmin < a.min_depth + ed)
    unknown = unknown | raster.edge
    label = name or (os.path.basename(bathy.source) if getattr(bathy, "source", None)
                     else "the bathymetry")

    sx, sy = zones[plan.start]
    start = raster.disc(sx, sy, a.start_radius)
    timeouts = default_timeouts(plan, factor)
    first_window: dict = {}  # (from, to) -> the first run's duration window
    # (from, to) -> [(cells, (earliest, latest))]: from the first run of a measured isobath
    # step to the first elapsed_as step that copies it, where a vehicle may be, by how long
    # that run took (the supervisor measures once: later copies get the whole window)
    tracks: dict = {}
    out: list = []
    previous: Optional[float] = None
    for i, (s, t_out) in enumerate(zip(plan.steps, timeouts), 1):
        key = (s.source, s.target)
        copied = any(isinstance(q.until, ElapsedAs) and q.until.source == key
                     for q in plan.steps[i:])
        bins = [] if (coupled and copied and key not in first_window
                      and isinstance(s.until, Crosses)) else None
        mine = tracks.pop(s.until.source, None) if isinstance(s.until, ElapsedAs) else None
        sw = _prove_step(i, s, t_out, start, previous, a, raster, shallow, unknown,
                         first_window, bins, mine)
        out.append(sw)
        for k, track in list(tracks.items()):
            carried = [(_carry(i, s, c, previous, a, raster, sw.timeout, t_out, first_window)
                        & sw.end, w) for c, w in track]
            tracks[k] = [(c, w) for c, w in carried if c.any()]
        if bins and sw.duration is not None and not sw.problems:
            tracks[key] = _measured_tracks(i, s, start, previous, a, raster, sw, t_out)
        if key not in first_window and sw.duration is not None:
            first_window[key] = sw.duration
        start = sw.end
        sw.end = None
        previous = s.heading
        if not start.any():
            break
    # A cap holds where the proof holds: a step free of problems whose steps before it are too.
    # From the first step with a problem on, the sets say where a vehicle could be if the
    # assumptions failed, not where it is, and a cap could stop every flight for nothing (a
    # long leg whose speed error alone spans the water between its isobath and the shallows):
    # those steps keep their own timeout, and validate has reported the world unsafe.
    failed = False
    for sw in out:
        failed = failed or bool(sw.problems)
        if failed and sw.capped:
            sw.timeout, sw.capped = sw.uncapped, False
    return WorldProof(label, a, out, raster, _time.perf_counter() - started)


def _where(raster: _Raster, mask: np.ndarray, toward: Optional[tuple] = None,
           fallback: Optional[np.ndarray] = None) -> Optional[list]:
    """A cell of ``mask`` (the nearest to ``toward``, else the first), as [east, north]; of
    ``fallback`` when ``mask`` is empty; None when both are."""
    js, is_ = np.nonzero(mask)
    if not len(js):
        return None if fallback is None else _where(raster, fallback, toward)
    k = 0
    if toward is not None and len(js) > 1:
        dx, dy = raster.cell
        ex = raster.x0 + (is_ + 0.5) * dx
        ny = raster.y0 + (js + 0.5) * dy
        k = int(np.argmin((ex - toward[0]) ** 2 + (ny - toward[1]) ** 2))
    e, n = raster.centre(int(js[k]), int(is_[k]))
    return [round(e, 2), round(n, 2)]


def _problem(kind, step: int, s: PlanStep, at: Optional[list], detail: str) -> dict:
    where = "" if at is None else f" at [{at[0]:g}, {at[1]:g}]"
    return {"kind": kind, "step": step, "from": s.source, "to": s.target, "at": at,
            "message": f"step {step} ({s.source} -> {s.target}): {kind}: {detail}{where}"}


def _dt(raster: _Raster, a: Assumptions, t_out: float) -> float:
    """s: the time step of a step's sums and bisections."""
    return max(2.0 * min(raster.cell) / a.ground_speed, t_out / _MAX_SAMPLES, 0.05)


def _timed_window(u, s: PlanStep, a: Assumptions, first_window: dict) -> tuple:
    """(earliest, latest) s a timed step (``elapsed`` or ``elapsed_as``) may last."""
    if isinstance(u, Elapsed):
        return (u.seconds, u.seconds + a.control_period)
    if u.source in first_window:
        lo, hi = first_window[u.source]
        return (lo, hi + a.control_period)
    d = u.default if u.default is not None else s.cost
    return (d, d + a.control_period)


def _tracks(bins: list, a: Assumptions, groups: int = 32) -> list:
    """A measured step's firing windows in at most ``groups`` runs of consecutive windows:
    ``[(cells, (earliest, latest))]``, a vehicle that ended in ``cells`` having taken between
    ``earliest`` and ``latest`` seconds."""
    n = len(bins)
    out = []
    for g in range(min(groups, n)):
        part = bins[g * n // min(groups, n):(g + 1) * n // min(groups, n)]
        cells = np.zeros_like(part[0][2])
        for _, _, hit in part:
            cells |= hit
        out.append((cells, (part[0][0], part[-1][1] + a.control_period)))
    return out


def _measured_tracks(i, s: PlanStep, start, previous, a: Assumptions, raster: _Raster,
                     sw: StepWorld, t_out, split: int = PIECES) -> list:
    """The tracks of a measured isobath step: its start set cut into ``split`` x ``split``
    pieces, each marched alone and its firing windows grouped (:func:`_tracks`). A vehicle
    starts in one piece and ends in one of its tracks: where it ends and how long it took are
    tied through where it started (the isobath alone leaves the end weakly tied to the time)."""
    rows = np.flatnonzero(start.any(axis=1))
    cols = np.flatnonzero(start.any(axis=0))
    motion = _Motion(a, previous, s.heading)
    dt = MEASURE_DT
    out = []
    rcuts = np.linspace(rows[0], rows[-1] + 1, split + 1).round().astype(int)
    ccuts = np.linspace(cols[0], cols[-1] + 1, split + 1).round().astype(int)
    for r0, r1 in zip(rcuts[:-1], rcuts[1:]):
        for c0, c1 in zip(ccuts[:-1], ccuts[1:]):
            piece = np.zeros_like(start)
            piece[r0:r1, c0:c1] = start[r0:r1, c0:c1]
            if not piece.any():
                continue
            bins: list = []
            _crossing(i, s, s.until, piece, motion, a, raster, sw.timeout, t_out, dt, [], bins)
            out += [(c & sw.end, w) for c, w in _tracks(bins, a) if (c & sw.end).any()]
    return out


def _carry(i, s: PlanStep, cells, previous, a: Assumptions, raster: _Raster, timeout, t_out,
           first_window) -> np.ndarray:
    """Where a vehicle starting step ``s`` in ``cells`` may end it (a track of an
    ``elapsed_as`` coupling carried through the steps between its measured step and its copy)."""
    motion = _Motion(a, previous, s.heading)
    if isinstance(s.until, Crosses):
        _, _, end, _ = _crossing(i, s, s.until, cells, motion, a, raster, timeout, t_out,
                                 2 * _dt(raster, a, t_out), [])
        return end
    return motion.sweep(raster, cells, *_timed_window(s.until, s, a, first_window))


def _prove_step(i, s: PlanStep, t_out, start, previous, a: Assumptions, raster: _Raster,
                shallow, unknown, first_window, bins: Optional[list] = None,
                tracks: Optional[list] = None) -> StepWorld:
    motion = _Motion(a, previous, s.heading)
    # After an abort the vehicle coasts along its heading (any heading the step may hold)
    # and drifts with the current: the cells from which that may reach shallow (or unknown)
    # water are those water cells grown by the reflected stopping set.
    stop = -motion.stopping(a)
    near_shallow = raster.dilate(shallow, stop)
    near_unknown = raster.dilate(unknown, stop)
    danger = near_shallow | near_unknown
    u = s.until
    dt = _dt(raster, a, t_out)
    sw = StepWorld(i, s.source, s.target, t_out, False, None, uncapped=t_out)
    problems: list = []

    def swept(t0, t1, cells=None):
        return motion.sweep(raster, start if cells is None else cells, t0, t1)

    # The cap, whatever the sounder says: the last time t at which no position of the whole
    # course [0, t] is within the stopping distance of shallow or unknown water, less a control
    # period (the supervisor acts on a timeout at its next observation). The course's union
    # grows with t, so a bisection finds it.
    if (swept(0.0, t_out) & danger).any():
        lo, hi = 0.0, t_out
        if (swept(0.0, 0.0) & danger).any():
            hi = 0.0
        while hi - lo > dt:
            mid = (lo + hi) / 2
            if (swept(0.0, mid) & danger).any():
                hi = mid
            else:
                lo = mid
        sw.timeout, sw.capped = max(0.0, lo - a.control_period), True
        touched = swept(0.0, hi)  # the course that reaches the danger first

    if isinstance(u, Crosses):
        # windows of four cells of travel: each sum is exact whatever its length, the
        # window only sets how finely the end of the step is timed
        occupied, _, end, sw.duration = _crossing(i, s, u, start, motion, a, raster,
                                                        sw.timeout, t_out, 2 * dt, problems,
                                                        bins)
        if sw.capped and sw.duration is None:
            # the step may not end before its cap: what the course meets there (the course
            # ignoring the sounder, the vehicles that have not fired being on it)
            nominal = touched & danger
            bad = nominal & near_shallow
            if bad.any():
                problems.append(_problem(
                    "shallow_reachable", i, s, _where(raster, bad),
                    f"before it meets its isobath the vehicle may come within "
                    f"{a.stop_distance:.1f} m (its stopping distance) of water shallower than "
                    f"{a.min_depth + a.depth_error:g} m (min_depth + depth error) after "
                    f"{sw.timeout + a.control_period:.1f} s"))
            off = nominal & near_unknown
            if off.any():
                problems.append(_problem(
                    "off_survey", i, s, _where(raster, off),
                    f"before it meets its isobath the vehicle may come within "
                    f"{a.stop_distance:.1f} m (its stopping distance) of unsurveyed ground after "
                    f"{sw.timeout + a.control_period:.1f} s"))
    else:
        window = _timed_window(u, s, a, first_window)
        if tracks:
            # elapsed_as tied to its measured leg: a vehicle that ended it in a track's cells
            # flies this step for that track's time, not for any time the measured leg may take
            wins = [(lo, hi + a.control_period) for _, (lo, hi) in tracks]
            window = (min(w[0] for w in wins), max(w[1] for w in wins))
            occupied = np.zeros(raster.shape, dtype=bool)
            end = np.zeros(raster.shape, dtype=bool)
            for (cells, _), w in zip(tracks, wins):
                occupied |= swept(0.0, min(w[1], t_out), cells)
                end |= swept(*w, cells)
            if sw.timeout < window[1] <= t_out and not (occupied & danger).any():
                # the cap assumed the longest measured time from anywhere; each vehicle flies
                # its own and stops clear of the danger: a timeout at the latest end holds
                sw.timeout, sw.capped = window[1], window[1] < t_out
        else:
            occupied = swept(0.0, min(window[1], t_out))
            end = swept(*window)
        sw.duration = window
        if sw.timeout < window[1]:
            bad = occupied & near_shallow
            kind = "shallow_reachable" if bad.any() else "off_survey"
            where = bad if bad.any() else occupied & near_unknown
            problems.append(_problem(
                kind, i, s, _where(raster, where if where.any() else occupied),
                f"the step's own course ({window[0]:.1f} s) comes within {a.stop_distance:.1f}"
                f" m (its stopping distance) of "
                + (f"water shallower than {a.min_depth + a.depth_error:g} m"
                   if kind == "shallow_reachable" else "unsurveyed ground")
                + f" after {sw.timeout + a.control_period:.1f} s"))
            occupied = swept(0.0, sw.timeout)
            end = np.zeros(raster.shape, dtype=bool)
            sw.duration = None
    off = occupied & near_unknown
    if off.any() and not any(p["kind"] == "off_survey" for p in problems):
        problems.append(_problem("off_survey", i, s, _where(raster, off),
                                 f"the set of possible positions, with the {a.stop_distance:.1f}"
                                 f" m stopping distance, leaves the surveyed ground"))
    bad = occupied & near_shallow
    if bad.any() and not any(p["kind"] == "shallow_reachable" for p in problems):
        problems.append(_problem("shallow_reachable", i, s, _where(raster, bad),
                                 f"a possible position is within {a.stop_distance:.1f} m (the "
                                 f"stopping distance) of water shallower than "
                                 f"{a.min_depth + a.depth_error:g} m"))
    sw.cells = occupied
    sw.extent = raster.extent(occupied)
    sw.problems = problems
    sw.end = end
    return sw


def _crossing(i, s, u: Crosses, start, motion: _Motion, a: Assumptions, raster: _Raster,
              timeout, t_out, dt, problems, bins: Optional[list] = None):
    """March an isobath step: (occupied until the timeout, the honest course without the cap
    when it differs, the end set, the duration window or None).

    Vehicles are unarmed (``waiting``) or armed. They may arm in cells where a reading on the
    near side past the hysteresis is possible, and certainly have once they have been for
    ``confirm_time`` of travel where it is certain; armed, they may fire where a reading
    beyond the isobath is possible and certainly have once they have been beyond it for as
    long. Each set is two over-approximations intersected: the sum from the start set (tight,
    but blind to history) and the set marched window by window with the fired (or armed) cells
    taken out for good (loose alone, its rounding growing each window).

    ``bins``, when given, receives ``(t0, t1, cells)`` for each window in which a vehicle may
    fire: a vehicle whose step lasts ``[t0, t1 + control_period]`` ends in ``cells``."""
    occupied = np.zeros(raster.shape, dtype=bool)
    end = np.zeros(raster.shape, dtype=bool)
    empty = np.zeros(raster.shape, dtype=bool)
    D, h, ed = u.depth, a.hysteresis, a.depth_error
    reach = _disc(a.ground_speed * a.confirm_time)
    if u.going is None:  # the side the detector arms on is the first it confirms
        deeper, doubtful = _side(u, start, motion, a, raster)
        if deeper is None:
            problems.append(_problem("isobath_not_reached", i, s, _where(raster, doubtful),
                                     f"the detector may never arm: the step may start inside "
                                     f"the {u.depth:g} m isobath's hysteresis band"))
            return occupied, None, end, None
        waiting, armed = empty, start  # armed within the first confirm_time: see _side
        arm_may = near = None
    else:
        deeper = u.going == "deeper"
        with np.errstate(invalid="ignore"):
            if deeper:
                near = raster.known & (raster.dmax < D - h - ed)
                arm_may = raster.known & (raster.dmin < D - h + ed)
            else:
                near = raster.known & (raster.dmin > D + h + ed)
                arm_may = raster.known & (raster.dmax > D + h - ed)
        waiting, armed = start, empty
    with np.errstate(invalid="ignore"):
        if deeper:
            beyond = raster.known & (raster.dmin > D + ed)
            fire_may = raster.known & (raster.dmax > D - ed)
        else:
            beyond = raster.known & (raster.dmax < D - ed)
            fire_may = raster.known & (raster.dmin < D + ed)
    fire_sure = ~raster.dilate(~beyond, reach)
    nominal = np.zeros(raster.shape, dtype=bool)
    t, t_first, t_end = 0.0, None, None
    zero = np.zeros((1, 2))
    # While an unarmed vehicle may be on the near side, short windows: arming is checked at
    # their ends, and a vehicle that passes through the near side between two checks stays
    # unarmed in the proof (sound, but loose).
    fine = min(dt, max(0.25, 0.5 * min(raster.cell) / a.ground_speed))
    outside: list = []  # (window end, the window's unarmed cells off the near side)
    while t < t_out - 1e-9:
        arming_soon = near is not None and waiting.any() and (waiting & near).any()
        t1 = min(t + (fine if arming_soon else dt), t_out)
        for cut in (motion.turn_time, a.confirm_time):  # one phase a window, and a check at
            if t < cut < t1:                            # the first moment arming is sure
                t1 = cut
        step = motion.increment(t, t1)
        grow = _union(zero, step)
        course = motion.sweep(raster, start, t, t1)
        at_t1 = motion.reach(raster, start, t1)
        live_wait = course & raster.dilate(waiting, grow) if waiting.any() else empty
        arming = live_wait & arm_may if arm_may is not None else empty
        sources = armed | arming
        live_armed = (course & raster.dilate(sources, grow) & ~fire_sure) if sources.any() \
            else empty
        live = live_wait | live_armed
        nominal |= live
        if t < timeout:
            occupied |= live
            hit = live_armed & fire_may
            if hit.any():
                t_first = t if t_first is None else t_first
                end |= hit
                if bins is not None:
                    bins.append((t, t1, hit))
        if waiting.any():
            # A vehicle still unarmed at t1 >= confirm_time has been off the near side at some
            # moment of the last confirm_time (else it armed): then it was in one of the
            # recent windows' off-side cells, and has come at most ``reach`` from there.
            outside.append((t1, live_wait & ~near))
            waiting = at_t1 & raster.dilate(waiting, step)
            if t1 >= a.confirm_time:
                recent = np.zeros(raster.shape, dtype=bool)
                for t_end_window, cells in outside:
                    if t_end_window >= t1 - a.confirm_time - 1e-9:
                        recent |= cells
                outside = [(te, c) for te, c in outside if te >= t1 - a.confirm_time - 1e-9]
                waiting &= raster.dilate(recent, reach) if recent.any() else empty
        nxt = empty
        if armed.any():
            nxt = raster.dilate(armed, step)
        if arming.any():
            nxt = nxt | raster.dilate(arming, grow)
        armed = at_t1 & nxt & ~fire_sure
        if not waiting.any() and not armed.any():  # every vehicle has fired by t1
            t_end = t1
            break
        if t1 >= timeout:  # the supervisor stops it there
            break
        t = t1
    if t_end is None or t_end > timeout:
        left = waiting if waiting.any() else armed
        at = _where(raster, left, fallback=occupied if occupied.any() else start)
        if waiting.any():
            why = (f"the detector may never arm: the vehicle may not be on the near side of "
                   f"the {u.depth:g} m isobath (past its hysteresis) within "
                   f"{timeout:.1f} s" + (" (by when it must time out to stop clear of shallow "
                                         "or unsurveyed water)" if timeout < t_out
                                         else " (its timeout)"))
        else:
            why = (f"the {u.depth:g} m isobath ({u.going or 'either way'}) is not met from "
                   f"every possible position within "
                   f"{timeout:.1f} s" + (" (by when it must time out to stop clear of shallow "
                                         "or unsurveyed water)" if timeout < t_out
                                         else " (its timeout)"))
        problems.append(_problem("isobath_not_reached", i, s, at, why))
        duration = None
    else:
        duration = (t_first if t_first is not None else 0.0, t_end + a.control_period)
    return occupied, (nominal if timeout < t_out else None), end, duration


def _side(u: Crosses, start, motion: _Motion, a: Assumptions, raster: _Raster):
    """(side, doubtful cells): side True (fires going deeper) or False (shallower) when the
    detector certainly arms within the step's first ``confirm_time``, None when it may not;
    the cells of that first stretch where it may not."""
    first = motion.sweep(raster, start, 0.0, a.confirm_time)
    D, h, ed = u.depth, a.hysteresis, a.depth_error
    with np.errstate(invalid="ignore"):
        near_shallow = raster.known & (raster.dmax < D - h - ed)  # readings surely below D - h
        near_deep = raster.known & (raster.dmin > D + h + ed)
    sides = []
    if u.going in ("deeper", None):
        sides.append((True, first & ~near_shallow))
    if u.going in ("shallower", None):
        sides.append((False, first & ~near_deep))
    for side, doubtful in sides:
        if not doubtful.any():
            return side, doubtful
    return None, sides[0][1]


# --- the mission's world ------------------------------------------------------------------------
def mission_world(mission: Mission, plan: Plan, bathy=None, *, name: Optional[str] = None,
                  **kwargs) -> Optional[WorldProof]:
    """The proof of ``plan`` on ``bathy`` (default: the mission's own bathymetry, loaded), or
    None when there is none."""
    if bathy is None:
        if mission.bathymetry is None:
            return None
        from bathymetry import Bathymetry
        bathy = Bathymetry.load(mission.bathymetry, origin=mission.origin)
        name = name or os.path.basename(mission.bathymetry)
    zones = {z: (mission.zones[z].east, mission.zones[z].north) for z in mission.zones}
    return prove_world(plan, bathy, zones=zones, mission=mission, name=name, **kwargs)


def attach_world(report, world: Optional[WorldProof]) -> None:
    """Put the proof in the world into a mission's validation report
    (:class:`petri.validate.Report`): its JSON, its line, and each problem as a defect, so
    that SOUND needs the world safe."""
    from .validate import Defect
    if world is None:
        return
    report.world = world.to_dict()
    report.world_text = world.text().splitlines()[0]  # the problems follow as defects
    for p in world.problems:
        report.defects.append(Defect(p["kind"], p["message"]))


def plan_timeouts(plan: Plan, mission: Optional[Mission] = None,
                  world: Optional[WorldProof] = None) -> Plan:
    """The plan with every step's timeout set: capped by ``world`` where it shortened them
    (:func:`prove_world` caps no step past the first with a problem), else the net's default
    (the step's own, or the timeout factor times its expected time)."""
    factor = mission.timeout_factor if mission is not None else 3.0
    pairs = [(t, False) for t in default_timeouts(plan, factor)]
    if world is not None:
        for k, sw in enumerate(world.steps):
            pairs[k] = (sw.timeout, sw.capped)
    return plan.with_timeouts(pairs)


def world_figure(world: WorldProof, bathy, *, plan: Optional[Plan] = None,
                 zones: Optional[dict] = None, title: Optional[str] = None):
    """The figure of :func:`plot_world`: each step's set of positions in a colour of its own
    (:func:`bathymetry.chart.distinct_colours`), the problems crossed out in red, the zones
    labelled without overlap."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from bathymetry.chart import GROUNDED_COLOUR, agg_figure, distinct_colours, place_labels

    fig = agg_figure(figsize=(8, 7), dpi=110)
    ax = fig.add_subplot()
    isobaths = sorted({s.until.depth for s in (plan.steps if plan else ())
                       if isinstance(s.until, Crosses)})
    bathy.draw(ax, highlight=isobaths + [world.assumptions.min_depth])
    r = world.raster
    xs = r.x0 + np.arange(r.shape[1] + 1) * r.cell[0]
    ys = r.y0 + np.arange(r.shape[0] + 1) * r.cell[1]
    drawn = [(k, sw) for k, sw in enumerate(world.steps) if sw.cells is not None
             and sw.cells.any()]
    handles = []
    for (k, sw), c in zip(drawn, distinct_colours(len(drawn))):
        ax.pcolormesh(xs, ys, np.where(sw.cells, 1.0, np.nan), cmap=ListedColormap([c]),
                      alpha=0.35, shading="flat", rasterized=True)
        handles.append(Patch(color=c, alpha=0.5, label=f"step {k + 1}"))
    if world.problems:
        ax.plot([p["at"][0] for p in world.problems], [p["at"][1] for p in world.problems],
                ls="none", marker="x", color=GROUNDED_COLOUR, markersize=9, mew=2)
    if zones:
        ax.plot([e for e, _ in zones.values()], [n for _, n in zones.values()], "k.",
                markersize=4)
    ext = [sw.extent for sw in world.steps if sw.extent is not None]
    if ext:
        e0 = min(e[0][0] for e in ext); n0 = min(e[0][1] for e in ext)
        e1 = max(e[1][0] for e in ext); n1 = max(e[1][1] for e in ext)
        m = 0.15 * max(e1 - e0, n1 - n0, 10.0)
        ax.set_xlim(e0 - m, e1 + m)
        ax.set_ylim(n0 - m, n1 + m)
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                  frameon=False, ncol=1 + len(handles) // 25)
    ax.set_title(title or f"where the vehicle can be, step by step: {world.status.upper()}",
                 fontsize=10)
    fig.tight_layout()
    if zones:
        place_labels(ax, list(zones.items()), fontsize=7, offset=(2, 2))
    return fig


def plot_world(world: WorldProof, bathy, path: str, *, plan: Optional[Plan] = None,
               zones: Optional[dict] = None, title: Optional[str] = None) -> None:
    """Draw the set of possible positions step by step over the bathymetry (PNG, Agg)."""
    world_figure(world, bathy, plan=plan, zones=zones, title=title).savefig(path)


# --- shared with the supervisor's on-line set (gozone_runtime.where) --------------------------
#: The raster of a bathymetry's cells with each cell's depth range (``dmin``, ``dmax``,
#: ``known``; ``kernel``, ``dilate``, ``disc``, ``extent``): the proof's, public for the
#: supervisor's on-line set of possible positions.
CellRaster = _Raster


def velocity_polygon(a: Assumptions, lo: float, hi: float) -> np.ndarray:
    """A convex polygon (counter-clockwise, metres per second east and north) holding every
    velocity over the ground of a vehicle heading between ``lo`` and ``hi`` (nautical degrees,
    the heading error not added) at a speed within ``[a.vmin, a.vmax]``, the current (at most
    ``a.current`` in any direction) added: the proof's motion in one phase."""
    return _velocities(a, lo, hi)


def disc_polygon(radius: float) -> np.ndarray:
    """A polygon holding the disc of ``radius`` metres around the origin (circumscribed)."""
    return _disc(radius)


def minkowski_sum(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Minkowski sum of two convex polygons (counter-clockwise vertex arrays)."""
    return _sum(a, b)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of points, counter-clockwise (a few points when degenerate)."""
    return _hull(points)
