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

The vehicle is the one ``gozone simulate`` flies (:data:`KINEMATIC`; ``vehicle=``
:data:`FOLAGA` for the dynamic Folaga model, :data:`POINT` for the first certificates'
instant turns at an ideal crossing): each leg begins with the turn onto it, at the vehicle's
rate on an arc of radius ``speed / rate`` (the turn's end within ``speed * turn_lag`` of the
arc's), and a crossing is confirmed by ``detection.confirm`` pings, so the vehicle arrives
and turns ``speed (confirm - 1) / ping_rate`` to ``speed confirm / ping_rate`` past it (where
in that range: the ping phase). The turns and the confirmation are translations that depend
on the headings only, so they move the fixed point (the certified bounces are the
vehicle's arrivals) but not the lap map's derivative. ``elapsed_as`` legs last what the
copied leg took the first time it ran (what the supervisor freezes), on a first lap flown
from the mission's zones; timed legs end at the first observation after their time.

What a certificate does not say: it holds for the stated errors only (a constant compass bias
per leg, a constant depth offset per crossing: tide, datum, echosounder bias; not errors in
the bottom's *shape*, which change its slopes), over the gridded bottom, with no current and
no echosounder noise. The region's invariance holds lap by lap for any errors, ping phases
and turn ends within the bounds (so a settled flight's arrivals stay within
``settle_radius`` of the certified bounces); the contraction's unique fixed point is per
choice of them.

A neutral cycle (opposite headings, any heading list in a circular bowl) has ``|g'| = 1``
exactly on the true bottom, and within a few thousandths of it on the gridded one: the margin
of 0.02 keeps it from ever being certified.

Examples
--------
>>> from bathymetry import Bathymetry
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
>>> cert = certify_cycle(mission, "tri", bottom, vehicle=POINT)   # instant turns
>>> lo, hi = cert.lap_factor_at_fixed_point
>>> cert.certified, 0.013 < lo <= hi < 0.014, cert.capture_radius > 1
(True, True, True)
>>> flown = certify_cycle(mission, "tri", bottom)   # the simulator's vehicle
>>> flown.certified, round(flown.zone_offset), flown.settle_radius < 1
(True, 9, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from .intervals import BottomGrid
from .lap_intervals import (NEUTRAL_MARGIN, NO_BOUNCE, NOT_CONTRACTION, NOT_INSIDE,  # noqa: F401 (re-exported)
                            TANGENT, _codac, _Fail, _Intervals, _UpwardRounding)
from .lap_model import (FOLAGA, KINEMATIC, POINT, VEHICLES, CycleModel,  # noqa: F401
                        LegModel, NotCertifiable, VehicleModel, _fixed_point, cycle_model,
                        float_arrivals, float_crossing, float_lap, lap_factor_fd)

__all__ = ["Certificate", "TransitionCheck", "certify_transitions", "CycleModel", "LegModel",
           "NotCertifiable", "VehicleModel",
           "KINEMATIC", "FOLAGA", "POINT", "VEHICLES", "certify_cycle", "certify_mission", "cycle_model",
           "float_crossing", "float_lap", "lap_factor_fd"]

# how far along the checks a failure got, to report the most telling one of many regions
_DEPTH = {NO_BOUNCE: 0, TANGENT: 1, NOT_CONTRACTION: 2, NOT_INSIDE: 3}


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
        Enclosure of ``|dG|`` (the magnitude; ``to_dict`` prints it as
        ``lap_factor_magnitude`` and the signed ``derivative`` as ``lap_factor``) within one
        grid cell of the fixed point (for every error within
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
    settle_radius: Optional[float] = None
    model: str = ""
    proof: object = field(default=None, repr=False, compare=False)  # (intervals, rho, a)

    def to_dict(self) -> dict:
        r = lambda v, k=6: None if v is None else round(float(v), k)  # noqa: E731
        # "lap_factor" is signed (DESIGN 10: a lap that flips the side is negative), the
        # enclosure of dG near the fixed point; its magnitude is "lap_factor_magnitude"
        return {"id": self.id, "certified": self.certified,
                "lap_factor": None if self.derivative is None else
                [_down(self.derivative[0]), _up(self.derivative[1])],
                "lap_factor_magnitude": None if self.lap_factor is None else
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
                "settle_radius": None if self.settle_radius is None else
                _up(self.settle_radius, 3),
                "heading_error": self.heading_error, "depth_error": self.depth_error,
                "model": self.model}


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
                  depth_error: float = 0.0, vehicle: Optional[VehicleModel] = None
                  ) -> Certificate:
    """Prove (or fail to prove) that a cycle's lap map is a contraction around its fixed point.

    Parameters
    ----------
    mission : reasoning.Mission
    cycle_id : str
    bathymetry : bathymetry.Bathymetry or BottomGrid
        The gridded bottom (its bilinear interpolant is the model).
    heading_error : float
        Degrees, >= 0: every leg's heading may be off by up to this, constantly.
    depth_error : float
        Metres, >= 0: the bottom may be off by up to this, as a constant offset on each
        crossing.
    vehicle : VehicleModel, optional
        How the vehicle turns and confirms a crossing; default :data:`KINEMATIC`, what
        ``gozone simulate`` flies (:data:`POINT`: instant turns at an ideal crossing).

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
    vehicle = KINEMATIC if vehicle is None else vehicle
    words = vehicle.describe(float(mission.speed), int(mission.detection.confirm))
    try:
        model = cycle_model(mission, cycle_id, vehicle, grid)
    except NotCertifiable as exc:  # a dead-reckoning loop: neutral, never a contraction
        return Certificate(cycle_id, False, failed=NOT_CONTRACTION, reason=str(exc),
                           heading_error=heading_error, depth_error=depth_error, model=words)
    base = Certificate(cycle_id, False, zone=model.section_zone, heading_error=heading_error,
                       depth_error=depth_error, model=words)
    points, why = _fixed_point(grid, model)
    if points is None:
        base.failed, base.reason = NO_BOUNCE, f"the float lap from the zones fails: {why}"
        return base
    fixed = points[-1]
    arrivals = float_arrivals(grid, model, points)
    base.bounces = {leg.target: (float(p[0]), float(p[1]))
                    for leg, p in zip(model.legs, arrivals)}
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
        try:
            iv.measure_first_lap()
        except _Fail as fail:
            base.failed = fail.check
            base.reason = f"the first lap, which sets the elapsed_as legs: {fail.reason}"
            return base
        return _search(iv, base, grid, model, arrivals, fd)


def _search(iv: _Intervals, cert: Certificate, grid: BottomGrid, model: CycleModel, points,
            fd: float):
    I = iv.I
    longest = max(iv.max_leg.values())
    rho_max = min(0.25 * longest, 100.0 * grid.cell)
    rho_min = 1e-2 * grid.cell
    if not abs(fd) < iv.bound:
        # neutral or unstable: no region can contract; report the checks on the smallest one
        # no certificate can hold whatever the checks on a region say: that is the reason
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
    cert.settle_radius = _settle(iv, model, points, W, a, rho)
    cert.proof = (iv, rho, a)
    return cert


def _settle(iv: _Intervals, model: CycleModel, points, W, a: float, rho: float):
    """How far from the certified bounce each arrival of a lap from ``W`` can be (every
    error within the bounds): the largest over the zones, metres. ``W`` is the certified
    region shrunk by laps (``g(g(...))``): a flight's section crossings, once in the region,
    stay there and end in ``W``, so a settled flight's arrivals lie this close to the
    certified bounces."""
    boxes = None
    for region in (W, iv.I(-rho, rho)):  # the shrunk region, else the certified one
        iv.arrivals = {}
        try:
            iv.region(region, a)  # every piece flown: the hulls hold every arrival
        except _Fail:
            continue
        boxes = iv.arrivals
        break
    iv.arrivals = None
    if boxes is None or len(boxes) < len(model.legs):  # pragma: no cover - it was certified
        return None
    worst = 0.0
    for k, (bx, by) in boxes.items():
        px, py = float(points[k][0]), float(points[k][1])
        dx = max(abs(bx.lb() - px), abs(bx.ub() - px))
        dy = max(abs(by.lb() - py), abs(by.ub() - py))
        worst = max(worst, math.hypot(dx, dy))
    return worst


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


@dataclass
class TransitionCheck:
    """Does a transition from a certified cycle land in the certified region of the one it
    enters? ``landed`` is True (proved), False (not shown: the certificate does not cover the
    crossing into that cycle) or None (not checked, ``reason`` says why)."""

    source: str
    target: str
    cycle_from: Optional[str]
    cycle_to: str
    landed: Optional[bool]
    reason: str

    def to_dict(self) -> dict:
        return {"from": self.source, "to": self.target, "cycle_from": self.cycle_from,
                "cycle_to": self.cycle_to, "landed": self.landed, "reason": self.reason}


def certify_transitions(mission, certificates: Sequence[Certificate],
                        heading_error: float = 0.0) -> list:
    """Check each transition into a cycle certified in ``certificates``.

    From the settled arrivals of the cycle it leaves (a box of half-side that cycle's
    ``settle_radius`` around its certified bounce at the transition's zone, arriving along
    the leg into it), the vehicle turns onto the transition's heading (a timed transition may
    end part way round), arrives at the entered cycle's zone and flies that cycle's legs to
    the section: the transition lands when every such flight ends in the entered cycle's
    certified region (intervals, every error within the bounds). Transitions from a zone of
    no certified cycle, and transitions that end on an isobath, are not checked.
    """
    from reasoning.mission import Crosses, Elapsed, ElapsedAs

    from .lap_model import _unit, turn_angle

    by_id = {c.id: c for c in certificates}
    out = []
    for step in mission.transitions:
        zx, zy = mission.zones[step.source], mission.zones[step.target]
        a_id, b_id = zx.cycle, zy.cycle
        if b_id is None or b_id not in by_id:
            continue
        check = TransitionCheck(step.source, step.target, a_id, b_id, None, "")
        out.append(check)
        ca, cb = by_id.get(a_id), by_id[b_id]
        u = step.until
        seconds = (u.seconds if isinstance(u, Elapsed) else
                   u.default if isinstance(u, ElapsedAs) else None)
        if not cb.certified:
            check.reason = f"not checked: cycle {b_id} is not certified"
        elif ca is None or not ca.certified:
            check.reason = (f"not checked: {step.source} is not a zone of a cycle certified "
                            "here (where and how the vehicle arrives there is not known)")
        elif isinstance(u, Crosses) or seconds is None:
            check.reason = "not checked: only timed transitions are"
        else:
            with _UpwardRounding():
                check.landed, check.reason = _transition_lands(
                    ca, cb, step, float(seconds), heading_error, turn_angle, _unit)
    return out


def _transition_lands(ca: Certificate, cb: Certificate, step, seconds: float,
                      heading_error: float, turn_angle, unit):
    iv, rho, reach = cb.proof
    iva = ca.proof[0]
    I, c = iv.I, iv.c
    deg = I.pi() / I(180.0)
    model = iv.model
    into = next(leg for leg in iva.model.legs if leg.target == step.source)
    j = next((k for k, leg in enumerate(model.legs) if leg.source == step.target), None)
    if j is None:  # pragma: no cover - every zone of a cycle starts one of its legs
        return None, "not checked: the zone starts no leg of the cycle"
    E = I(-heading_error, heading_error) * deg
    a0 = into.heading
    delta = turn_angle(a0, step.heading)
    A = I(a0) * deg + E
    Bh = I(a0 + delta) * deg + E
    v = I(model.speed)
    T = I(model.timed(seconds))
    bx, by = ca.bounces[step.source]
    r = ca.settle_radius or 0.0
    vehicle = model.vehicle
    name = f"transition {step.source} -> {step.target}"
    if vehicle.instant or delta == 0.0 and heading_error == 0.0:
        dx, dy = v * T * c.sin(Bh), v * T * c.cos(Bh)
        end_heading = (a0 + delta, Bh)
    else:
        if not abs(delta) > 2.0 * heading_error:
            return False, f"{name}: the turn's direction depends on the heading errors"
        sgn = I(1.0 if delta > 0 else -1.0)
        sR = sgn * iv.R
        tt = sgn * (Bh - A) / iv.omega
        if T.lb() >= tt.ub():
            run = v * (T - tt)
            dx = sR * (c.cos(A) - c.cos(Bh)) + run * c.sin(Bh)
            dy = sR * (c.sin(Bh) - c.sin(A)) + run * c.cos(Bh)
            end_heading = (a0 + delta, Bh)
        elif T.ub() <= tt.lb():  # the transition ends part way round the turn
            Phi = A + sgn * iv.omega * T
            dx = sR * (c.cos(A) - c.cos(Phi))
            dy = sR * (c.sin(Phi) - c.sin(A))
            end_heading = (a0 + math.copysign(vehicle.turn_rate * T.mid(), delta), Phi)
        else:
            return False, f"{name}: the turn may or may not end within the transition"
        dx, dy = dx + iv.T_err, dy + iv.T_err
    W = I(-rho, rho)
    Aw = I(-reach, reach)

    def lands(cx, cy, h):
        X = (I(cx - h, cx + h) + dx, I(cy - h, cy + h) + dy)
        centre = (I(X[0].mid()), I(X[1].mid()))
        symbols = {"east": ((I(1.0), I(0.0)), X[0] - centre[0]),
                   "north": ((I(0.0), I(1.0)), X[1] - centre[1])}
        try:
            _, Xe, _ = iv.flight(centre, X, symbols, j, start=end_heading)
            w, s = iv.offset(Xe)
        except _Fail as fail:
            return fail.reason
        return True if (w.is_interior_subset(W) and s.is_interior_subset(Aw)) else (
            f"the flight ends {max(abs(w.lb()), abs(w.ub())):.3g} m off the section's fixed "
            f"point, outside the certified +/-{rho:.3g} m")

    last = None
    for k in (1, 3):
        step_k = 2.0 * r / k
        offsets = [(-r + step_k * (i + 0.5)) for i in range(k)]
        results = [lands(bx + ox, by + oy, r / k) for ox in offsets for oy in offsets]
        if all(x is True for x in results):
            return True, (f"lands in {cb.id}'s certified region (from {ca.id}'s settled "
                          f"arrivals within {r:.3g} m of its bounce at {step.source})")
        last = next(x for x in results if x is not True)
    return False, f"{name}: not shown to land in {cb.id}'s certified region: {last}"


def certify_mission(mission, bathymetry, cycles: Sequence[str] = (), heading_error: float = 0.0,
                    depth_error: float = 0.0, vehicle: Optional[VehicleModel] = None) -> list:
    """Certificates of the named cycles (all of the mission's by default), in order."""
    names = list(cycles) or list(mission.cycles)
    return [certify_cycle(mission, c, bathymetry, heading_error, depth_error, vehicle)
            for c in names]
