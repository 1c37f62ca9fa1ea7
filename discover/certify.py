"""Certificates of stability: a cycle's lap map proved a contraction with interval arithmetic.

A cycle's legs hold a heading until an isobath is crossed (a *bounce*) or a time elapses. One
*lap* takes the last bounce of a lap to the last bounce of the next one, so the lap map is a map
of the isobath into itself near that bounce. Here it is written in one coordinate: the *section*
is the isobath ``D_k`` of the cycle's last crossing leg near its fixed point ``p*``, and a point
``q`` of it is named by ``w = n . (q - p*)``, its offset across the heading ``psi_k`` of that leg
(``n`` is the unit vector 90 degrees to the right of ``u_k``). The lap map is ``w -> g(w)``.

For a region ``W = [w_lo, w_hi]`` around ``w = 0`` the certificate proves, with codac's
outward-rounded interval arithmetic, for every heading error ``delta_i`` in
``[-heading_error, +heading_error]`` on each leg and every depth offset ``c_i`` in
``[-depth_error, +depth_error]`` on each crossing (the bottom is the grid's bilinear
interpolant plus ``c_i``):

1. **bounce** -- from every start, each crossing leg meets its isobath: the ray first arms the
   detector (the depth is on the near side by more than the mission's hysteresis, or moves
   strictly towards it), then stays strictly on the near side, then crosses; nowhere before the
   crossing does it leave the grid, meet an unknown cell, land (depth <= 0) or water
   shallower than the mission's ``safety: min_depth`` (where the vehicle would stop).
   Otherwise ``"no bounce"``.
2. **transversality** -- where the crossing can be, the depth's derivative along the ray is
   bounded away from 0 (so the crossing is unique and depends smoothly on the start); the same
   for the section, across which the last leg arrives. Otherwise ``"tangent crossing"``.
   The crossing distance is then enclosed by interval Newton steps.
3. **contraction** -- ``|g'(w)| < 1 - NEUTRAL_MARGIN`` (0.98) on ``W``: ``g' = n . P_k ... P_1 t`` with ``t`` the
   section's tangent and ``P_i = I - u_i grad(d)^T / (grad(d) . u_i)`` the derivative of
   crossing leg ``i`` (a projection along the heading onto the isobath; an elapsed leg is a
   translation, ``P = I``), each evaluated over the enclosure of its bounces. Otherwise
   ``"not a contraction"``.
4. **image** -- ``g(W)`` lies strictly inside ``W``: the hull of the natural enclosure and of the
   mean-value form ``g(w_m) + g'(W) (W - w_m)``. Otherwise ``"image not inside the region"``.

3 and 4 give a unique fixed point in ``W`` for each choice of the errors, attracting every
start of ``W`` at least by the factor ``max |g'(W)|`` per lap (Banach). The certified
*lap factor* is the enclosure of ``|g'|`` within a grid cell of that fixed point (so that it
also holds finite-difference estimates with steps up to a cell); the *capture radius* is the
largest ``r`` such that, from anywhere within ``r`` of any zone of the cycle (a box of half-side
``r``, which holds the disc), flying the cycle's legs from that zone lands in ``W``.

What a certificate does not say: it holds for the stated errors only (a constant compass bias
per leg, a constant depth offset per crossing: tide, datum, echosounder bias; not errors in
the bottom's *shape*, which change its slopes), for the model of straight legs at the mission
speed with instantaneous turns and an ideal detector (no noise, no confirm delay), over the
gridded bottom. ``elapsed_as`` legs last as long as the mission expects the leg they copy to
take (its ``cost``), whereas the runtime freezes the first lap's measurement.

A neutral cycle (opposite headings, any heading list in a circular bowl) has ``|g'| = 1``
exactly on the true bottom, and within a few thousandths of it on the gridded one: the margin
of 0.02 keeps it from ever being certified.

Examples
--------
>>> from vehicles.bathymetry import Bathymetry
>>> from reasoning import parse_mission
>>> bottom = Bathymetry.from_function(lambda e, n: 1 + 0.02 * n + 0.0005 * e * e,
...                                   (-80, -40, 40, 80), 1.0)
>>> mission = parse_mission('''
... gozone: 1
... name: tri
... detection: {hysteresis: 0.05, confirm: 1}
... zones: {a: [-17, 33], b: [8, 58], c: [8, 18]}
... cycles:
...   tri:
...     - {from: a, to: b, heading: 45, until: {crosses: 2.2, going: deeper}}
...     - {from: b, to: c, heading: 180, until: {crosses: 1.4, going: shallower}}
...     - {from: c, to: a, heading: 300, until: {crosses: 1.8, going: deeper}}
... ''', "tri.yaml")
>>> cert = certify_cycle(mission, "tri", bottom)
>>> lo, hi = cert.lap_factor_at_fixed_point
>>> cert.certified, 0.013 < lo <= hi < 0.014, cert.capture_radius > 1
(True, True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from .intervals import BottomGrid

__all__ = ["Certificate", "CycleModel", "LegModel", "NotCertifiable", "certify_cycle",
           "certify_mission", "cycle_model", "float_crossing", "float_lap", "lap_factor_fd"]

NO_BOUNCE, TANGENT = "no bounce", "tangent crossing"
NOT_CONTRACTION, NOT_INSIDE = "not a contraction", "image not inside the region"
# A certificate needs |dG| < 1 - NEUTRAL_MARGIN. A neutral cycle has |dG| = 1 exactly on the
# true bottom, but the grid's bilinear interpolant bends its isobaths a little (a circle
# becomes a chain of hyperbola arcs), which can put a neutral cycle's lap factor a few
# thousandths on either side of 1: such a cycle is neutral in practice, never certified.
NEUTRAL_MARGIN = 0.02
# how far along the checks a failure got, to report the most telling one of many regions
_DEPTH = {NO_BOUNCE: 0, TANGENT: 1, NOT_CONTRACTION: 2, NOT_INSIDE: 3}


class NotCertifiable(ValueError):
    """A cycle the certificate cannot even be stated for (no crossing leg), bad parameters."""


def _codac():
    """codac, imported lazily: netCDF4 first (codac loaded before it crashes the process),
    and the processor's rounding mode put back after the import (loading codac switches the
    whole process to rounding upward)."""
    try:  # pragma: no cover - depends on what is installed
        import netCDF4  # noqa: F401
    except ImportError:  # pragma: no cover
        pass
    import sys
    if "codac" in sys.modules:
        return sys.modules["codac"]
    libm = _libm()
    mode = libm.fegetround() if libm else None
    import codac
    if mode is not None:
        libm.fesetround(mode)
    return codac


def _libm():
    """The C maths library (fegetround / fesetround), or None where it cannot be had."""
    global _LIBM
    if _LIBM is None:
        import ctypes
        import ctypes.util
        try:
            _LIBM = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
            _LIBM.fegetround()
        except (OSError, AttributeError):  # pragma: no cover - no C library to ask
            _LIBM = False
    return _LIBM or None


_LIBM = None


class _UpwardRounding:
    """The FPU rounding mode codac's interval arithmetic relies on, for the time of a proof.

    codac (through its interval library) computes bounds with the processor rounding upward,
    and leaves it so: after it, every float operation of the process would round upward. The
    certificate sets the mode codac uses while it runs (so no codac operation ever runs in
    round-to-nearest, where its bounds are not outward) and puts the caller's mode back after.
    """

    _libm = None
    _upward = None

    def __enter__(self):
        cls = type(self)
        if cls._libm is None:
            cls._libm = _libm() or False
            if cls._libm:
                before = cls._libm.fegetround()
                c = _codac()
                _ = c.Interval(1.0) / c.Interval(3.0)  # codac switches to its mode here
                cls._upward = cls._libm.fegetround()
                cls._libm.fesetround(before)
        self.saved = cls._libm.fegetround() if cls._libm else None
        if cls._libm and cls._upward is not None:
            cls._libm.fesetround(cls._upward)
        return self

    def __exit__(self, *exc):
        if self.saved is not None:
            type(self)._libm.fesetround(self.saved)
        return False


# ---------------------------------------------------------------------------------------------
# The cycle as the certificate sees it

@dataclass(frozen=True)
class LegModel:
    """One leg: hold ``heading`` until the isobath ``depth`` is crossed ``going`` (+1 deeper,
    -1 shallower, 0 either way), or for ``duration`` seconds (``depth`` None)."""

    source: str
    target: str
    heading: float
    depth: Optional[float] = None
    going: int = 0
    duration: Optional[float] = None

    @property
    def crosses(self) -> bool:
        return self.depth is not None


@dataclass(frozen=True)
class CycleModel:
    """A cycle's legs, rotated so that the last one ends on an isobath (the section's)."""

    id: str
    legs: tuple
    speed: float
    hysteresis: float
    zones: dict  # zone id -> (east, north) from the mission
    min_depth: float = 0.0  # the mission's safety depth: shallower water ends the mission

    @property
    def section_zone(self) -> str:
        return self.legs[-1].target


def cycle_model(mission, cycle_id: str) -> CycleModel:
    """The :class:`CycleModel` of a mission's cycle.

    ``elapsed`` legs are translations at the mission speed; ``elapsed_as`` legs last as long as
    the mission expects the leg they copy to take (its ``cost``, or their ``default``).

    Raises
    ------
    NotCertifiable
        The cycle has no leg that ends on an isobath (a dead-reckoning loop: its lap map is a
        translation, lap factor 1, never a contraction).
    """
    from reasoning.mission import Crosses, Elapsed, ElapsedAs

    cycle = mission.cycles[cycle_id]
    legs = []
    for leg in cycle.legs:
        u = leg.until
        if isinstance(u, Crosses):
            going = {"deeper": 1, "shallower": -1, None: 0}[u.going]
            legs.append(LegModel(leg.source, leg.target, leg.heading, depth=u.depth,
                                 going=going))
        elif isinstance(u, Elapsed):
            legs.append(LegModel(leg.source, leg.target, leg.heading, duration=u.seconds))
        elif isinstance(u, ElapsedAs):
            if u.default is not None:
                duration = u.default
            else:
                copied = mission.leg(*u.source) or next(
                    (s for s in mission.steps if s.key == tuple(u.source)), None)
                duration = copied.cost if copied is not None else leg.cost
            legs.append(LegModel(leg.source, leg.target, leg.heading, duration=duration))
        else:  # pragma: no cover - the loader knows no other condition
            raise NotCertifiable(f"cycle {cycle_id}: leg {leg.source} -> {leg.target}: unknown "
                                 "arrival condition")
    last = max((i for i, leg in enumerate(legs) if leg.crosses), default=None)
    if last is None:
        raise NotCertifiable(f"not certifiable: cycle {cycle_id} has no leg that ends on an "
                             "isobath (a dead-reckoning loop is a translation, lap factor 1)")
    legs = legs[last + 1:] + legs[:last + 1]
    zones = {z: (mission.zones[z].east, mission.zones[z].north) for z in cycle.zones}
    return CycleModel(cycle_id, tuple(legs), float(mission.speed),
                      float(mission.detection.hysteresis), zones,
                      float(mission.safety.min_depth))


# ---------------------------------------------------------------------------------------------
# The lap map in floats (the fixed point, and the reference the intervals are checked against)

def _unit(heading: float) -> np.ndarray:
    r = math.radians(heading)
    return np.array([math.sin(r), math.cos(r)])


def float_crossing(grid: BottomGrid, start, heading: float, depth: float, going: int,
                   hysteresis: float = 0.0, max_distance: Optional[float] = None,
                   offset: float = 0.0, min_depth: float = 0.0):
    """Where a vehicle holding ``heading`` from ``start`` bounces on the isobath ``depth``.

    The detector arms once the depth is on the near side by more than ``hysteresis`` (shallower
    for ``going=+1``, deeper for -1; with 0 the first side reached), then fires on the first
    depth at or beyond the isobath; the crossing is refined by bisection.

    Parameters
    ----------
    grid : BottomGrid
    start : (east, north)
    heading : float
        Nautical degrees.
    depth : float
        The isobath, metres.
    going : {+1, -1, 0}
    hysteresis : float
    max_distance : float, optional
        How far to look; the grid's diagonal by default.
    offset : float
        Added to the grid's depths (a depth error).
    min_depth : float
        Water shallower than this before the crossing stops the vehicle (the mission's safety
        depth), as land (depth <= 0) does.

    Returns
    -------
    (numpy.ndarray or None, str)
        The bounce ``[east, north]`` and ``""``, or None and why not (``"land"``: land or
        water shallower than ``min_depth``, ``"unknown"``: unknown cells or off the grid,
        ``"none"``: no crossing).
    """
    p = np.asarray(start, dtype=float)
    u = _unit(heading)
    if max_distance is None:
        max_distance = math.hypot(grid.x1 - grid.x0, grid.y1 - grid.y0)
    step = grid.cell / 8.0
    total = int(math.ceil(max_distance / step)) + 1
    chunk = 256
    while True:  # sample in growing chunks: most crossings are near
        count = min(chunk, total)
        s = np.arange(count) * step
        d = grid.depth_many(p[0] + s * u[0], p[1] + s * u[1]) + offset
        if count == total:
            break
        f = (d - depth) * (going or 1.0)
        if going and (np.flatnonzero(f < -hysteresis).size and
                      (f[np.argmax(f < -hysteresis):] >= 0).any()) or not np.isfinite(d).all():
            break
        chunk *= 4
    side = going
    if side == 0:
        first = np.flatnonzero(np.abs(d - depth) > hysteresis)
        if not first.size or not np.isfinite(d[first[0]]):
            return None, "none" if not first.size else "unknown"
        side = 1 if d[first[0]] < depth else -1
    f = side * (d - depth)  # < 0 near side, >= 0 fired
    bad = ~np.isfinite(d) | (d <= 0.0) | (d < min_depth)
    armed = np.flatnonzero(f < -hysteresis)
    if not armed.size:
        return None, _why(d, bad, len(d))
    a = armed[0]
    fired = np.flatnonzero(f[a:] >= 0.0)
    end = a + fired[0] if fired.size else len(d)
    if bad[:end].any():
        return None, _why(d, bad, end)
    if not fired.size:
        return None, "none"
    lo, hi = float(s[end - 1]), float(s[end])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        q = p + mid * u
        if side * (grid.depth(q[0], q[1]) + offset - depth) >= 0.0:
            hi = mid
        else:
            lo = mid
    return p + hi * u, ""


def _why(d, bad, end) -> str:
    k = np.flatnonzero(bad[:end])
    if not k.size:
        return "none"
    return "unknown" if not np.isfinite(d[k[0]]) else "land"


def float_lap(grid: BottomGrid, model: CycleModel, start, errors: Sequence[float] = (),
              offsets: Sequence[float] = ()):
    """One lap of the cycle from ``start`` (the section zone's position): the bounces.

    ``errors[i]`` (degrees) is added to leg ``i``'s heading, ``offsets[i]`` (metres) to the
    depth on leg ``i``'s crossing. Returns ``(points, why)``: the end of each leg, or None
    and the reason of :func:`float_crossing` with the leg.
    """
    p = np.asarray(start, dtype=float)
    points = []
    for i, leg in enumerate(model.legs):
        heading = leg.heading + (errors[i] if i < len(errors) else 0.0)
        if leg.crosses:
            p, why = float_crossing(grid, p, heading, leg.depth, leg.going, model.hysteresis,
                                    offset=offsets[i] if i < len(offsets) else 0.0,
                                    min_depth=model.min_depth)
            if p is None:
                return None, f"leg {leg.source} -> {leg.target}: {why}"
        else:
            p = p + model.speed * leg.duration * _unit(heading)
        points.append(p)
    return points, ""


def _fixed_point(grid: BottomGrid, model: CycleModel):
    """The float fixed point of the lap map near the mission's zones, and its bounces."""
    p = np.array(model.zones[model.section_zone], dtype=float)
    tol = 1e-9 * (grid.cell + 1.0)
    moves = []
    for _ in range(200):
        points, why = float_lap(grid, model, p)
        if points is None:
            return None, why
        q = points[-1]
        moves.append(float(np.hypot(*(q - p))))
        p = q
        if moves[-1] < tol:
            break
        if len(moves) > 20 and moves[-1] > 0.5 * moves[-11]:
            break  # not converging fast (neutral, slow or periodic): the secant steps decide
    # a few secant steps on the section coordinate for slowly contracting cycles
    u = _unit(model.legs[-1].heading)
    n = np.array([u[1], -u[0]])
    for _ in range(20):
        g0 = _section_map(grid, model, p, n, 0.0)
        if g0 is None:
            break
        h = 1e-3 * grid.cell
        g1 = _section_map(grid, model, p, n, h)
        if g1 is None or abs(g0) < tol:
            break
        slope = (g1 - g0) / h - 1.0
        if abs(slope) < 1e-6:
            break
        q = _section_point(grid, model, p, n, -g0 / slope)
        if q is None:
            break
        p = q
    points, why = float_lap(grid, model, p)
    if points is None:
        return None, why
    return points, ""


def _section_point(grid, model, p, n, w):
    """The point of the section at offset ``w``: the last leg's ray through ``p + w n``."""
    leg = model.legs[-1]
    u = _unit(leg.heading)
    back = 4.0 * grid.cell + 2.0 * model.hysteresis / max(_slope_along(grid, p, u), 1e-6)
    start = p + w * n - back * u
    q, _ = float_crossing(grid, start, leg.heading, leg.depth, leg.going, 0.0,
                          max_distance=3.0 * back)
    return q


def _slope_along(grid, p, u) -> float:
    h = 0.25 * grid.cell
    a = grid.depth(*(p - h * u))
    b = grid.depth(*(p + h * u))
    v = abs(b - a) / (2 * h)
    return v if math.isfinite(v) else 0.0


def _section_map(grid, model, p, n, w):
    """``g(w) - w`` in floats on the section through the fixed point guess ``p``."""
    q = _section_point(grid, model, p, n, w)
    if q is None:
        return None
    points, _ = float_lap(grid, model, q)
    if points is None:
        return None
    return float(n @ (points[-1] - p)) - w


def lap_factor_fd(grid: BottomGrid, model: CycleModel, fixed, h: float = 0.05) -> float:
    """The derivative ``g'`` of the section map at ``fixed``, by a central difference (floats)."""
    u = _unit(model.legs[-1].heading)
    n = np.array([u[1], -u[0]])
    a = _section_map(grid, model, fixed, n, -h)
    b = _section_map(grid, model, fixed, n, h)
    return ((b + h) - (a - h)) / (2 * h)


# ---------------------------------------------------------------------------------------------
# The lap map in intervals

class _Fail(Exception):
    def __init__(self, check: str, reason: str):
        super().__init__(reason)
        self.check, self.reason = check, reason


class _Intervals:
    """The interval lap map of one cycle on one grid, for given errors."""

    def __init__(self, grid: BottomGrid, model: CycleModel, heading_error: float,
                 depth_error: float, fixed: np.ndarray):
        self.c = _codac()
        I = self.c.Interval
        self.I = I
        self.grid, self.model = grid, model
        self.p = fixed
        self.C = I(-depth_error, depth_error)
        deg = I.pi() / I(180.0)
        self.u, self.u_exact, self.u_perp = [], [], []
        self.D = I(-heading_error, heading_error) * deg  # heading errors, radians
        for leg in model.legs:
            psi = I(leg.heading - heading_error, leg.heading + heading_error) * deg
            self.u.append((self.c.sin(psi), self.c.cos(psi)))
            # du/dpsi, over the heading interval
            self.u_perp.append((self.c.cos(psi), -self.c.sin(psi)))
            psi0 = I(leg.heading) * deg
            self.u_exact.append((self.c.sin(psi0), self.c.cos(psi0)))
        last = model.legs[-1]
        # the section's basis: plain floats, any fixed pair of transversal vectors will do
        self.u0 = _unit(last.heading)
        self.n0 = np.array([self.u0[1], -self.u0[0]])
        self.max_leg = {}
        self.split = 3  # halvings of a region (up to 8 pieces)
        self.bound = 1.0 - NEUTRAL_MARGIN
        self.laps = 0

    # -- helpers on boxes --------------------------------------------------------------

    def encl(self, bx, by, leg_name: str):
        e = self.grid.box(bx.lb(), bx.ub(), by.lb(), by.ub())
        if isinstance(e, str):
            where = f"({bx.mid():.1f}, {by.mid():.1f})"
            what = "unknown ground" if e == "unknown" else "the edge of the grid"
            raise _Fail(NO_BOUNCE, f"{leg_name}: the ray meets {what} near {where} before the "
                        "isobath")
        I = self.I
        return I(*e.depth), I(*e.slope_east), I(*e.slope_north)

    def along(self, gx, gy, u):
        return gx * u[0] + gy * u[1]

    # -- one crossing leg ----------------------------------------------------------------

    def crossing(self, i: int, X, max_distance: float, exact: bool = False):
        """Bounce box of leg ``i`` from the box ``X``; returns (bounce box, grad at it).

        The ray is swept in pieces, coarse first and halved where a piece cannot be classified
        (down to half a cell): arming, strictly near side, then a transversal crossing.
        """
        I, leg = self.I, self.model.legs[i]
        u, C = (self.u_exact[i], I(0.0)) if exact else (self.u[i], self.C)
        name = f"leg {leg.source} -> {leg.target}"
        D, h = leg.depth, self.model.hysteresis
        fine = self.grid.cell / 2.0
        coarse = 8.0 * fine
        side = leg.going
        state = "arming"
        armed_maybe, chain = False, True  # the detector may have armed; monotone since then
        start_cross = None
        pos, stack = 0.0, []
        length = [coarse]
        while True:
            if stack:
                s0, s1 = stack.pop()
            else:
                if pos >= max_distance:
                    raise _Fail(NO_BOUNCE, f"{name}: no crossing of the isobath {D:g} m within "
                                f"{max_distance:.0f} m")
                s0, s1 = pos, min(pos + length[0], max_distance)
                pos = s1
                if state == "near":  # armed, far from the isobath: longer pieces
                    length[0] = min(2.0 * length[0], 16.0 * coarse)
            splittable = s1 - s0 > fine * 1.000001

            def split():
                mid = 0.5 * (s0 + s1)
                stack.append((mid, s1))
                stack.append((s0, mid))
                length[0] = coarse  # something is near: back to short pieces

            S = I(s0, s1)
            bx, by = X[0] + S * u[0], X[1] + S * u[1]
            try:
                d, gx, gy = self.encl(bx, by, name)
            except _Fail:
                if splittable:  # a long piece may reach past the crossing, off the grid
                    split()
                    continue
                raise
            dc = d + C
            where = f"({bx.mid():.1f}, {by.mid():.1f})"
            if side == 0:  # either way: the side the start is surely on arms the detector
                if splittable:
                    split()
                    continue
                if dc.ub() < D - h:
                    side = 1
                elif dc.lb() > D + h:
                    side = -1
                else:
                    raise _Fail(NO_BOUNCE, f"{name}: the start is on the isobath {D:g} m and "
                                "the leg does not say which way it crosses")
            f = I(side) * (dc - I(D))
            slope = I(side) * self.along(gx, gy, u)
            if state != "crossing" and (dc.lb() <= 0.0 or dc.lb() < self.model.min_depth):
                if splittable:
                    split()
                    continue
                raise _Fail(NO_BOUNCE, f"{name}: the ray may meet land, or water shallower "
                            f"than the safety depth {self.model.min_depth:g} m, near {where} "
                            f"before the isobath {D:g} m")
            if state == "arming":
                if f.ub() < -h:
                    state = "near"  # armed for every start by here
                else:
                    # Before the detector may have armed nothing can fire. After it may have,
                    # a piece where the depth may be beyond the isobath is safe only if the
                    # depth has moved strictly towards the near side ever since.
                    may_arm = f.lb() < -h
                    monotone = slope.ub() < 0.0
                    before = chain if armed_maybe else True
                    if (armed_maybe or may_arm) and f.ub() >= 0.0 and not (monotone and before):
                        if splittable:
                            split()
                            continue
                        raise _Fail(NO_BOUNCE, f"{name}: cannot show that the detector arms "
                                    f"near {where} (the depth does not clearly leave the "
                                    f"isobath {D:g} m)")
                    if armed_maybe or may_arm:
                        chain = before and monotone
                        armed_maybe = True
                    continue
            if state == "near":
                if f.ub() < 0.0:
                    continue
                if splittable:
                    split()
                    continue
                state, start_cross = "crossing", s0
            if state == "crossing":
                if f.lb() >= 0.0:
                    return self.newton(i, X, I(start_cross, s0), side, name, u, C)
                if slope.lb() > 0.0:
                    continue
                if splittable:
                    split()
                    continue
                raise _Fail(TANGENT, f"{name}: the depth along the ray may be flat where it "
                            f"crosses the isobath {D:g} m near {where}")

    def newton(self, i: int, X, S, side: int, name: str, u, C):
        """Interval Newton on the crossing distance ``s``: ``f(X + s u) = 0``."""
        I, D = self.I, self.model.legs[i].depth
        sgn = I(side)
        for _ in range(8):
            m = I(S.mid())
            d, _, _ = self.encl(X[0] + m * u[0], X[1] + m * u[1], name)
            fm = sgn * (d + C - I(D))
            _, gx, gy = self.encl(X[0] + S * u[0], X[1] + S * u[1], name)
            slope = sgn * self.along(gx, gy, u)
            if not slope.lb() > 0.0:  # pragma: no cover - checked by the sweep
                raise _Fail(TANGENT, f"{name}: the crossing is tangent")
            N = m - fm / slope
            T = S & N
            if T.is_empty():  # pragma: no cover - the sweep proved a root
                break
            shrunk = T.diam() < 0.95 * S.diam()
            S = T
            if not shrunk:
                break
        B = (X[0] + S * u[0], X[1] + S * u[1])
        return B, S

    # -- the section -------------------------------------------------------------------

    def section_reach(self, rho: float) -> float:
        """A first half-length of the section's neighbourhood for the region ``+/-rho``."""
        g, h = self.grid, 0.25 * self.grid.cell
        p, u0, n0 = self.p, self.u0, self.n0
        du = (g.depth(*(p + h * u0)) - g.depth(*(p - h * u0))) / (2 * h)
        dn = (g.depth(*(p + h * n0)) - g.depth(*(p - h * n0))) / (2 * h)
        if not (math.isfinite(du) and math.isfinite(dn)) or abs(du) < 1e-12:
            return 4.0 * rho + 2.0 * g.cell
        slant = abs(dn / du)  # metres along the heading per metre across, on the isobath
        return 1.5 * (rho * slant + self.C.ub() / abs(du)) + 0.5 * g.cell

    def section(self, W, a: float, exact: bool = False):
        """The section points with ``w`` in ``W``: box, gradient there, the neighbourhood."""
        I, leg = self.I, self.model.legs[-1]
        name = f"the section at {leg.target}"
        p, u0, n0, D = self.p, self.u0, self.n0, leg.depth
        C = I(0.0) if exact else self.C
        A = I(-a, a)

        def at(Sig):
            return (I(p[0]) + W * I(n0[0]) + Sig * I(u0[0]),
                    I(p[1]) + W * I(n0[1]) + Sig * I(u0[1]))

        N = at(A)
        _, gx, gy = self.encl(N[0], N[1], name)
        ds = gx * I(u0[0]) + gy * I(u0[1])
        if ds.contains(0.0):
            raise _Fail(TANGENT, f"{name}: the isobath {D:g} m may be tangent to the heading "
                        f"{leg.heading:g} near {leg.target}")
        sgn = I(1.0 if ds.lb() > 0 else -1.0)
        lo = at(I(-a))
        hi = at(I(a))
        flo = sgn * (self.encl(lo[0], lo[1], name)[0] + C - I(D))
        fhi = sgn * (self.encl(hi[0], hi[1], name)[0] + C - I(D))
        if not (flo.ub() < 0.0 < fhi.lb()):
            raise _Fail(NO_BOUNCE, f"{name}: the isobath {D:g} m leaves the neighbourhood of "
                        f"{leg.target}")
        Sig = A
        for _ in range(8):
            m = I(Sig.mid())
            pm = at(m)
            fm = sgn * (self.encl(pm[0], pm[1], name)[0] + C - I(D))
            T = Sig & (m - fm / (sgn * ds))
            if T.is_empty():  # pragma: no cover
                break
            shrunk = T.diam() < 0.95 * Sig.diam()
            Sig = T
            if not shrunk:
                break
        Q = at(Sig)
        _, qx, qy = self.encl(Q[0], Q[1], name)
        return Q, (qx, qy), A

    # -- a lap -------------------------------------------------------------------------

    def flight(self, centre, X, symbols, first: int = 0):
        """Fly legs ``first``.. from a set of starts given in centred (affine) form.

        The starts are ``centre + sum_j J_j theta_j`` (``symbols``: name -> (column ``J_j``,
        range of ``theta_j - theta_j_centre``)), all inside the box ``X``. Each leg's image is
        enclosed twice: by the natural interval crossing from the box (which also proves the
        bounce), and by the mean-value form ``centre' + sum_j J'_j theta_j`` where the centre
        flies with no error and the columns are the derivatives (over the natural box) of the
        bounce with respect to the start's symbols and the leg's heading and depth errors.
        The two are intersected. Returns the end's centre, box and symbols.
        """
        I = self.I
        symbols = dict(symbols)
        angles = []  # (leg, tangent angle of its isobath at the bounces)
        self.angles = angles
        for i in range(first, len(self.model.legs)):
            leg, u, up = self.model.legs[i], self.u[i], self.u_perp[i]
            name = f"leg {leg.source} -> {leg.target}"
            if leg.crosses:
                centre, _ = self.crossing(i, centre, self.max_leg[i], exact=True)
                B, S = self.crossing(i, X, self.max_leg[i])
                for _ in range(2):  # the derivatives over the box, then over the tighter box
                    _, gx, gy = self.encl(B[0], B[1], name)
                    gu = gx * u[0] + gy * u[1]
                    new = {}
                    for key, (v, r) in symbols.items():
                        k = (gx * v[0] + gy * v[1]) / gu
                        new[key] = ((v[0] - u[0] * k, v[1] - u[1] * k), r)
                    sv = (S * up[0], S * up[1])  # d(start + s u)/d(heading) at fixed s
                    k = (gx * sv[0] + gy * sv[1]) / gu
                    new[("heading", i)] = ((sv[0] - u[0] * k, sv[1] - u[1] * k), self.D)
                    own = (-u[0] / gu, -u[1] / gu)
                    if ("depth", i) in new:  # the section's offset is this crossing's too
                        v, _ = new[("depth", i)]
                        own = (v[0] + own[0], v[1] + own[1])
                    new[("depth", i)] = (own, self.C)
                    B = self.tighten(centre, new, B)
                symbols = new
                _, gx, gy = self.encl(B[0], B[1], name)
                angles.append((i, self.tangent_angle(gx, gy)))
            else:
                step = I(self.model.speed * leg.duration)
                ue = self.u_exact[i]
                centre = (centre[0] + step * ue[0], centre[1] + step * ue[1])
                symbols[("heading", i)] = ((step * up[0], step * up[1]), self.D)
                B = (X[0] + step * u[0], X[1] + step * u[1])
                B = self.tighten(centre, symbols, B)
            X = B
        return centre, X, symbols

    def tangent_angle(self, gx, gy):
        """The nautical angle (radians) of the isobath's tangent ``(-gy, gx)`` over a box.

        Computed relative to the tangent at the box's middle, so that no branch cut of atan2
        is ever crossed (the slope does not turn by 90 degrees across a box that passed the
        transversality checks).
        """
        c, I = self.c, self.I
        ref = math.atan2(-gy.mid(), gx.mid())
        cr, sr = c.cos(I(ref)), c.sin(I(ref))
        te, tn = -gy, gx  # east, north components of the tangent
        # rotate by -ref (nautical): the along-reference and across-reference parts
        along = te * sr + tn * cr
        across = te * cr - tn * sr
        if not along.lb() > 0.0:
            return I(-math.inf, math.inf)
        return I(ref) + c.atan(across / along)

    def factor_derivative(self, phi0, angles):
        """``g'`` as a product of ratios of sines: each crossing leg ``j`` multiplies a tangent
        step along the isobath it starts on by ``sin(psi_j - phi_prev) / sin(psi_j - phi_j)``;
        the section's coordinate adds ``sin(phi_k - psi0) / sin(phi_0 - psi0)``."""
        c, I = self.c, self.I
        deg = I.pi() / I(180.0)
        psi0 = I(self.model.legs[-1].heading) * deg
        prev = phi0
        value = I(1.0) / c.sin(phi0 - psi0)
        for i, phi in angles:
            leg = self.model.legs[i]
            psi = I(leg.heading) * deg + self.D
            value = value * c.sin(psi - prev) / c.sin(psi - phi)
            prev = phi
        return value * c.sin(prev - psi0)

    def tighten(self, centre, symbols, box):
        """The box ``box`` intersected with the hull of the centred form."""
        ax, ay = centre
        for (v, r) in symbols.values():
            ax, ay = ax + v[0] * r, ay + v[1] * r
        bx, by = box[0] & ax, box[1] & ay
        if bx.is_empty() or by.is_empty():  # pragma: no cover - both enclose the same set
            return box
        return bx, by

    def offset(self, X):
        """``w`` and ``sigma`` of a box, relative to the fixed point guess."""
        I = self.I
        dx, dy = X[0] - I(self.p[0]), X[1] - I(self.p[1])
        return dx * I(self.n0[0]) + dy * I(self.n0[1]), dx * I(self.u0[0]) + dy * I(self.u0[1])

    def piece(self, W, a: float):
        """One sub-region: (g'(W), image of W, sigma of the lap's end)."""
        I = self.I
        self.laps += 1
        m = I(W.mid())
        Qm, _, _ = self.section(m, a, exact=True)
        Q, (gx, gy), A = self.section(W, a)
        u0 = (I(self.u0[0]), I(self.u0[1]))
        n0 = (I(self.n0[0]), I(self.n0[1]))
        gu = gx * u0[0] + gy * u0[1]
        sigma1 = -(gx * n0[0] + gy * n0[1]) / gu
        k = len(self.model.legs) - 1
        symbols = {"w": ((n0[0] + sigma1 * u0[0], n0[1] + sigma1 * u0[1]), W - m),
                   ("depth", k): ((-u0[0] / gu, -u0[1] / gu), self.C)}
        Q = self.tighten(Qm, symbols, Q)
        phi0 = self.tangent_angle(gx, gy)
        centre, X, symbols = self.flight(Qm, Q, symbols)
        dg = self.project(symbols["w"][0]) & self.factor_derivative(phi0, self.angles)
        if dg.is_empty():  # pragma: no cover - both enclose g'
            dg = self.project(symbols["w"][0])
        w_nat, sig = self.offset(X)
        wc, _ = self.offset(centre)
        image = wc + dg * (W - m)
        for key, (v, r) in symbols.items():
            if key != "w":
                image = image + self.project(v) * r
        image = image & w_nat
        if image.is_empty():  # pragma: no cover - both enclose the same set
            image = w_nat
        return dg, image, sig

    def project(self, v):
        I = self.I
        return v[0] * I(self.n0[0]) + v[1] * I(self.n0[1])

    def region(self, W, a: float, depth: int = 0, force: int = 0):
        """:meth:`piece` over ``W``, halving ``W`` where a piece cannot be shown to bounce
        transversally and contract (up to ``split`` levels; always ``force`` levels): the
        hulls over the pieces."""
        ok = False
        if depth >= force:
            try:
                dg, image, sig = self.piece(W, a)
                ok = dg.lb() > -self.bound and dg.ub() < self.bound
            except _Fail:
                if depth >= self.split:
                    raise
            if ok or depth >= self.split:
                return dg, image, sig
        m = W.mid()
        lo = self.region(self.I(W.lb(), m), a, depth + 1, force)
        hi = self.region(self.I(m, W.ub()), a, depth + 1, force)
        return tuple(x | y for x, y in zip(lo, hi))

    def check(self, W, a: float):
        """The four checks on the region ``W``; returns (g'(W), image of W, sigma range).

        When the image is not shown inside ``W``, the region is cut into 2 then 4 pieces
        (the mean-value form is tighter on smaller pieces) before giving up.
        """
        last = None
        for force in range(0, min(self.split, 2) + 1):
            try:
                return self._check(W, a, force)
            except _Fail as fail:
                if fail.check != NOT_INSIDE:
                    raise
                last = fail
        raise last

    def _check(self, W, a: float, force: int):
        A = self.I(-a, a)
        dg, image, sig = self.region(W, a, 0, force)
        if not sig.is_interior_subset(A):
            raise _Fail(NOT_INSIDE, "the lap ends off the part of the isobath around "
                        f"{self.model.section_zone} where the region is defined")
        if not (dg.lb() > -self.bound and dg.ub() < self.bound):
            raise _Fail(NOT_CONTRACTION, "the lap factor may reach "
                        f"{max(abs(dg.lb()), abs(dg.ub())):.3g} (a certificate needs |dG| < "
                        f"{self.bound:g})")
        if not image.is_interior_subset(W):
            raise _Fail(NOT_INSIDE, f"the lap takes [{W.lb():.3g}, {W.ub():.3g}] m to "
                        f"[{image.lb():.3g}, {image.ub():.3g}] m")
        return dg, image, sig


# ---------------------------------------------------------------------------------------------
# The certificate

@dataclass
class Certificate:
    """The outcome of :func:`certify_cycle` (the ``cycles`` items of ``gozone certify --json``).

    Attributes
    ----------
    id : str
    certified : bool
    lap_factor : (float, float) or None
        Enclosure of ``|dG|`` within one grid cell of the fixed point (for every error within
        the bounds): it holds the lap factor and every finite-difference estimate of it with a
        step up to a cell.
    lap_factor_at_fixed_point : (float, float) or None
        The tighter enclosure of ``|dG|`` at the fixed point itself.
    derivative : (float, float) or None
        Enclosure of the signed ``dG`` within a cell of the fixed point (negative: the error
        changes side each lap).
    contraction : float or None
        ``max |dG|`` over the whole certified region: the worst rate of convergence.
    capture_radius : float or None
        Metres: from anywhere within it of any zone, flying the cycle converges.
    section_radius : float or None
        Metres: the certified region's half-width on the section (across the last heading).
    failed : str or None
        The first failing check: ``"no bounce"``, ``"tangent crossing"``,
        ``"not a contraction"``, ``"image not inside the region"``.
    reason : str or None
        What failed, in words.
    zone : str
        The section's zone.
    bounces : dict
        The float fixed point's bounce points ``{zone: [east, north]}``.
    zone_offset : float or None
        Metres: the largest distance between those and the mission's zones (the cycle that was
        certified is the one the zones describe when it is small).
    """

    id: str
    certified: bool
    lap_factor: Optional[tuple] = None
    lap_factor_at_fixed_point: Optional[tuple] = None
    derivative: Optional[tuple] = None
    contraction: Optional[float] = None
    capture_radius: Optional[float] = None
    section_radius: Optional[float] = None
    failed: Optional[str] = None
    reason: Optional[str] = None
    zone: str = ""
    bounces: dict = field(default_factory=dict)
    zone_offset: Optional[float] = None
    heading_error: float = 0.0
    depth_error: float = 0.0

    def to_dict(self) -> dict:
        r = lambda v, k=6: None if v is None else round(float(v), k)  # noqa: E731
        return {"id": self.id, "certified": self.certified,
                "lap_factor": None if self.lap_factor is None else
                [_down(self.lap_factor[0]), _up(self.lap_factor[1])],
                "lap_factor_at_fixed_point": None if self.lap_factor_at_fixed_point is None
                else [_down(self.lap_factor_at_fixed_point[0]),
                      _up(self.lap_factor_at_fixed_point[1])],
                "derivative": None if self.derivative is None else
                [_down(self.derivative[0]), _up(self.derivative[1])],
                "contraction": None if self.contraction is None else _up(self.contraction),
                "capture_radius": None if self.capture_radius is None else
                _down(self.capture_radius, 3),
                "section_radius": None if self.section_radius is None else
                _down(self.section_radius, 3),
                "failed": self.failed, "reason": self.reason, "zone": self.zone,
                "bounces": {z: [r(p[0], 3), r(p[1], 3)] for z, p in self.bounces.items()},
                "zone_offset": r(self.zone_offset, 3),
                "heading_error": self.heading_error, "depth_error": self.depth_error}


def _down(v: float, digits: int = 6) -> float:
    """Round towards -inf (a printed lower bound stays a lower bound).

    >>> _down(0.1234567), _up(0.1234561), _up(0.299231)
    (0.123456, 0.123457, 0.299231)
    """
    k = 10.0 ** digits
    r = float(f"{math.floor(v * k) / k:.{digits}f}")
    return r if r <= v else r - 1.0 / k


def _up(v: float, digits: int = 6) -> float:
    k = 10.0 ** digits
    r = float(f"{math.ceil(v * k) / k:.{digits}f}")
    return r if r >= v else r + 1.0 / k


def certify_cycle(mission, cycle_id: str, bathymetry, heading_error: float = 0.0,
                  depth_error: float = 0.0) -> Certificate:
    """Prove (or fail to prove) that a cycle's lap map is a contraction around its fixed point.

    Parameters
    ----------
    mission : reasoning.Mission
    cycle_id : str
    bathymetry : vehicles.bathymetry.Bathymetry or BottomGrid
        The gridded bottom (its bilinear interpolant is the model).
    heading_error : float
        Degrees, >= 0: every leg's heading may be off by up to this, constantly.
    depth_error : float
        Metres, >= 0: the bottom may be off by up to this, as a constant offset on each
        crossing.

    Returns
    -------
    Certificate

    Raises
    ------
    NotCertifiable
        A cycle with no crossing leg; negative or non-finite errors.
    """
    for name, v in (("heading error", heading_error), ("depth error", depth_error)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise NotCertifiable(f"the {name} must be a number >= 0, not {v!r}")
    if heading_error >= 45.0:
        raise NotCertifiable("the heading error must be below 45 degrees")
    grid = bathymetry if isinstance(bathymetry, BottomGrid) else BottomGrid.of(bathymetry)
    try:
        model = cycle_model(mission, cycle_id)
    except NotCertifiable as exc:  # a dead-reckoning loop: neutral, never a contraction
        return Certificate(cycle_id, False, failed=NOT_CONTRACTION, reason=str(exc),
                           heading_error=heading_error, depth_error=depth_error)
    base = Certificate(cycle_id, False, zone=model.section_zone, heading_error=heading_error,
                       depth_error=depth_error)
    points, why = _fixed_point(grid, model)
    if points is None:
        base.failed, base.reason = NO_BOUNCE, f"the float lap from the zones fails: {why}"
        return base
    fixed = points[-1]
    base.bounces = {leg.target: (float(p[0]), float(p[1])) for leg, p in zip(model.legs, points)}
    base.zone_offset = max(math.hypot(p[0] - model.zones[z][0], p[1] - model.zones[z][1])
                           for z, p in base.bounces.items())
    try:
        fd = lap_factor_fd(grid, model, fixed, h=1e-3 * grid.cell)
    except TypeError:  # the float section map fails near the cycle: let the intervals say
        fd = 0.0
    with _UpwardRounding():
        iv = _Intervals(grid, model, heading_error, depth_error, fixed)
        prev = fixed
        for i, leg in enumerate(model.legs):
            length = float(np.hypot(*(points[i] - prev)))
            prev = points[i]
            iv.max_leg[i] = 2.0 * length + 10.0 * grid.cell
        return _search(iv, base, grid, model, points, fd)


def _search(iv: _Intervals, cert: Certificate, grid: BottomGrid, model: CycleModel, points,
            fd: float):
    I = iv.I
    longest = max(iv.max_leg.values())
    rho_max = min(0.25 * longest, 100.0 * grid.cell)
    rho_min = 1e-2 * grid.cell
    if not abs(fd) < iv.bound:
        # neutral or unstable: no region can contract; report the checks on the smallest one
        iv.split = 0
        ok, result = _try(iv, rho_min)
        if ok:  # pragma: no cover - the interval derivative encloses the float one
            result = _Fail(NOT_CONTRACTION, "the lap factor is not below 1")
        cert.failed, cert.reason = result.check, result.reason
        if result.check == NOT_INSIDE:  # |dG| = 1 shows as an image as large as the region
            cert.failed = NOT_CONTRACTION
            cert.reason = (f"the lap factor at the cycle is {abs(fd):.4f}, not below "
                           f"{iv.bound:g} (neutral or unstable)")
        return cert
    radii = []
    r = rho_min
    while r <= rho_max:
        radii.append(r)
        r *= 2.0
    # the certified radii form (about) an interval: start near a cell, walk up while it
    # holds, else walk down to the first that holds
    first = min(range(len(radii)), key=lambda k: abs(math.log(radii[k] / grid.cell)))
    best, best_fail, fail_after = None, None, None
    tried = {}

    def attempt(k):
        if k not in tried:
            tried[k] = _try(iv, radii[k])
        return tried[k]

    ok, result = attempt(first)
    if ok:
        best = (radii[first], result)
        for k in range(first + 1, len(radii)):
            ok, result = attempt(k)
            if not ok:
                fail_after = radii[k]
                break
            best = (radii[k], result)
    else:
        best_fail = result
        for k in range(first - 1, -1, -1):
            ok, result = attempt(k)
            if ok:
                best, fail_after = (radii[k], result), radii[k + 1]
                break
            if _DEPTH[result.check] > _DEPTH[best_fail.check]:
                best_fail = result
        if best is None:  # nothing small holds: larger regions may (large errors)
            for k in range(first + 1, len(radii)):
                ok, result = attempt(k)
                if ok:
                    best = (radii[k], result)
                    for k2 in range(k + 1, len(radii)):
                        ok, result = attempt(k2)
                        if not ok:
                            fail_after = radii[k2]
                            break
                        best = (radii[k2], result)
                    break
                if _DEPTH[result.check] > _DEPTH[best_fail.check]:
                    best_fail = result
    if best is None:
        cert.failed, cert.reason = best_fail.check, best_fail.reason
        return cert
    if fail_after is not None:  # a few bisections between the last success and the failure
        lo, hi = best[0], fail_after
        for _ in range(2):
            mid = math.sqrt(lo * hi)
            ok, result = _try(iv, mid)
            if ok:
                best, lo = (mid, result), mid
            else:
                hi = mid
    rho, (dg_region, a, _) = best
    # shrink onto the fixed points: W <- g(W), the lap factor there
    W = I(-rho, rho)
    smallest = dg_region
    for k in range(10):
        ok, result = _try(iv, W, a)
        if not ok:
            break
        dg, image = result[0], result[2]
        smallest = dg
        if image.diam() > 0.97 * W.diam():
            break
        W = image
    # g' within a cell of the fixed points: the secant slopes of finite differences with steps
    # up to a cell lie in it too (mean value), even across the interpolant's cell edges
    near = I(W.lb() - grid.cell, W.ub() + grid.cell) & I(-rho, rho)
    try:
        dg_near, _, _ = iv.region(near, a)
    except _Fail:
        dg_near = dg_region
    dg_near = dg_near & dg_region  # both enclose g' there (near lies in the region)
    if dg_near.is_empty():  # pragma: no cover - they enclose the same values
        dg_near = dg_region
    dg_near = dg_near | smallest
    cert.certified = True
    cert.derivative = (dg_near.lb(), dg_near.ub())
    cert.lap_factor = _magnitude(dg_near)
    cert.lap_factor_at_fixed_point = _magnitude(smallest)
    cert.contraction = max(abs(dg_region.lb()), abs(dg_region.ub()))
    cert.section_radius = rho
    cert.capture_radius = _capture(iv, model, points, rho, a)
    return cert


def _magnitude(dg) -> tuple:
    """The enclosure of ``|x|`` for ``x`` in the interval ``dg``."""
    lo, hi = dg.lb(), dg.ub()
    return (0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi)), max(abs(lo), abs(hi)))


def _try(iv: _Intervals, rho, a: Optional[float] = None):
    """Certify the region ``[-rho, rho]`` (or the interval ``rho``): (True, (g'(W), a,
    image)) or (False, _Fail).

    ``a`` is the half-length of the section's neighbourhood along the last heading: as short
    as the isobath's slant, the depth error and half a cell need, longer when the isobath or
    the lap's end is not inside it.
    """
    I = iv.I
    W = I(-rho, rho) if isinstance(rho, float) else rho
    if a is None:
        a = iv.section_reach(max(abs(W.lb()), abs(W.ub())))
    last = None
    for _ in range(4):
        try:
            dg, image, sig = iv.check(W, a)
            return True, (dg, a, image)
        except _Fail as fail:
            last = fail
            if (fail.check == NOT_INSIDE and "off the part" in fail.reason) or \
                    (fail.check == NO_BOUNCE and "leaves the neighbourhood" in fail.reason):
                a *= 2.0
                continue
            return False, fail
    return False, last


def _capture(iv: _Intervals, model: CycleModel, points, rho: float, a: float) -> float:
    """The largest half-side ``r`` such that from a box of it around each zone the cycle lands
    in the certified region (the box whole, or paved by 3 x 3 boxes); bisection per zone, the
    smallest over the zones."""
    I = iv.I
    W = I(-rho, rho)
    A = I(-a, a)
    worst = rho
    n = len(model.legs)
    for k in range(n):  # zone k is the end of leg k; fly legs k+1 .. n-1 (all for the last)
        centre = points[k]
        first = (k + 1) % n

        def lands_box(cx, cy, r):
            c = (I(cx), I(cy))
            X = (I(cx - r, cx + r), I(cy - r, cy + r))
            R = I(-r, r)
            symbols = {"east": ((I(1.0), I(0.0)), R), "north": ((I(0.0), I(1.0)), R)}
            try:
                _, X, _ = iv.flight(c, X, symbols, first)
                w, s = iv.offset(X)
            except _Fail:
                return False
            return w.is_interior_subset(W) and s.is_interior_subset(A)

        def lands(r):
            # the box whole, else paved by 3 x 3 smaller boxes (tighter enclosures)
            for k in (1, 3):
                step = 2.0 * r / k
                offsets = [(-r + step * (i + 0.5)) for i in range(k)]
                if all(lands_box(float(centre[0]) + dx, float(centre[1]) + dy, r / k)
                       for dx in offsets for dy in offsets):
                    return True
            return False

        lo, hi = 0.0, worst
        if lands(hi):
            continue
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            if lands(mid):
                lo = mid
            else:
                hi = mid
        worst = lo
    return worst


def certify_mission(mission, bathymetry, cycles: Sequence[str] = (), heading_error: float = 0.0,
                    depth_error: float = 0.0) -> list:
    """Certificates of the named cycles (all of the mission's by default), in order."""
    names = list(cycles) or list(mission.cycles)
    return [certify_cycle(mission, c, bathymetry, heading_error, depth_error) for c in names]
