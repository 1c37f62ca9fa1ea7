"""The lap map in intervals: codac's outward-rounded enclosures of one cycle's bounces.

:class:`_Intervals` encloses every bounce, crossing distance and derivative of a cycle's lap
map over a region of starts, for all heading and depth errors within bounds, and raises
:class:`_Fail` naming the check that does not hold (``NO_BOUNCE``, ``TANGENT``,
``NOT_CONTRACTION``, ``NOT_INSIDE``). codac computes in the processor's upward rounding mode;
:class:`_UpwardRounding` keeps that mode inside the proof and restores the caller's after.
"""

from __future__ import annotations

import math

import numpy as np

from .intervals import BottomGrid
from .lap_model import CycleModel, _unit

__all__ = ["NO_BOUNCE", "TANGENT", "NOT_CONTRACTION", "NOT_INSIDE", "NEUTRAL_MARGIN"]

NO_BOUNCE, TANGENT = "no bounce", "tangent crossing"
NOT_CONTRACTION, NOT_INSIDE = "not a contraction", "image not inside the region"
# A certificate needs |dG| < 1 - NEUTRAL_MARGIN. A neutral cycle has |dG| = 1 exactly on the
# true bottom, but the grid's bilinear interpolant bends its isobaths a little (a circle
# becomes a chain of hyperbola arcs), which can put a neutral cycle's lap factor a few
# thousandths on either side of 1: such a cycle is neutral in practice, never certified.
NEUTRAL_MARGIN = 0.02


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
# The lap map in intervals

def _add(symbols: dict, key, column, rng) -> dict:
    """``symbols`` with ``column`` added to ``key``'s (a new symbol of range ``rng`` when
    absent: the same error seen again, a heading at a turn and on its leg)."""
    if key in symbols:
        v, r = symbols[key]
        symbols[key] = ((v[0] + column[0], v[1] + column[1]), r)
    else:
        symbols[key] = (tuple(column), rng)
    return symbols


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
        # the vehicle: turns on arcs of radius R, arrives Delta past each crossing
        v = model.vehicle
        self.R = I(model.turn_radius())
        self.omega = I(0.0) if v.instant else I(v.turn_rate) * deg  # rad/s
        dlo, dmid, dhi = model.delay
        self.delay_mid = dmid
        self.Delta = I(dlo, dhi)
        te = v.turn_error(model.speed)
        self.T_err = I(-te, te)
        n = len(model.legs)
        self.turns = {}  # leg -> (sign, a_deg, b_deg): the turn onto the leg, unwrapped
        from .lap_model import turn_angle
        for i, leg in enumerate(model.legs):
            prev = model.legs[(i - 1) % n]
            delta = turn_angle(prev.heading, leg.heading)
            if v.instant or (delta == 0.0 and heading_error == 0.0):
                continue
            self.turns[i] = (1.0 if delta > 0 else -1.0, prev.heading, prev.heading + delta,
                             abs(delta) > 2.0 * heading_error)
        self.durations = {i: (I(model.timed(leg.duration)), model.timed(leg.duration))
                          for i, leg in enumerate(model.legs) if not leg.crosses}
        last = model.legs[-1]
        # the section's basis: plain floats, any fixed pair of transversal vectors will do
        self.u0 = _unit(last.heading)
        self.n0 = np.array([self.u0[1], -self.u0[0]])
        self.max_leg = {}
        self.split = 3  # halvings of a region (up to 8 pieces)
        self.bound = 1.0 - NEUTRAL_MARGIN
        self.laps = 0
        self.arrivals = None  # a dict: the hull of each leg's arrival boxes is kept there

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

    def crossing(self, i: int, X, max_distance: float, exact: bool = False, arc=(), form=None):
        """Bounce box of leg ``i`` from the box ``X``; returns (bounce box, grad at it).

        The ray is swept in pieces, coarse first and halved where a piece cannot be classified
        (down to half a cell): arming, strictly near side, then a transversal crossing. The
        pieces ``arc`` (boxes and the heading over each, the turn onto the leg) are swept
        first: the detector is fed along the turn too, and a crossing there fails. Past the
        crossing, the depth stays beyond the isobath (and deeper than the safety depth) for
        the confirmation's distance. ``form``, the start box's centred form ``(centre,
        symbols)``, tightens the depth while the detector arms (a mean-value form: the starts
        spread along an isobath have about the same depth, which a box forgets); the arc's
        pieces may carry theirs.
        """
        I, leg = self.I, self.model.legs[i]
        u, C = (self.u_exact[i], I(0.0)) if exact else (self.u[i], self.C)
        arc = list(arc)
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
            on_arc = None
            if arc:
                on_arc = arc.pop(0)
                s0 = s1 = 0.0
            elif stack:
                s0, s1 = stack.pop()
            else:
                if pos >= max_distance:
                    raise _Fail(NO_BOUNCE, f"{name}: no crossing of the isobath {D:g} m within "
                                f"{max_distance:.0f} m")
                s0, s1 = pos, min(pos + length[0], max_distance)
                pos = s1
                if state == "near":  # armed, far from the isobath: longer pieces
                    length[0] = min(2.0 * length[0], 16.0 * coarse)
            splittable = on_arc is None and s1 - s0 > fine * 1.000001

            def split():
                mid = 0.5 * (s0 + s1)
                stack.append((mid, s1))
                stack.append((s0, mid))
                length[0] = coarse  # something is near: back to short pieces

            S = I(s0, s1)
            mv = None
            if on_arc is None:
                bx, by = X[0] + S * u[0], X[1] + S * u[1]
                ud = u
                if form is not None and state == "arming":
                    sm = I(S.mid())
                    ue = self.u_exact[i]
                    qc = (form[0][0] + sm * ue[0], form[0][1] + sm * ue[1])
                    mv = (qc, form[1], (S * u[0] - sm * ue[0], S * u[1] - sm * ue[1]))
            else:
                (bx, by), ud, mv = on_arc
            try:
                d, gx, gy = self.encl(bx, by, name)
            except _Fail:
                if splittable:  # a long piece may reach past the crossing, off the grid
                    split()
                    continue
                raise
            if mv is not None:
                d = self.mean_value_depth(d, gx, gy, mv, name)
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
            slope = I(side) * self.along(gx, gy, ud)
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
                if on_arc is not None:
                    raise _Fail(NO_BOUNCE, f"{name}: the isobath {D:g} m may be crossed (or "
                                f"the detector may fire) within the turn near {where}")
                state, start_cross = "crossing", s0
            if state == "crossing":
                if f.lb() >= 0.0:
                    B, S = self.newton(i, X, I(start_cross, s0), side, name, u, C)
                    self.confirmed(X, S, side, name, u, C)
                    return B, S
                if slope.lb() > 0.0:
                    continue
                if splittable:
                    split()
                    continue
                raise _Fail(TANGENT, f"{name}: the depth along the ray may be flat where it "
                            f"crosses the isobath {D:g} m near {where}")

    def mean_value_depth(self, d, gx, gy, mv, name: str):
        """``d`` (the depth over a box) intersected with its mean-value form over the points
        ``qc + sum_j J_j theta_j + extra`` (``mv``), ``grad`` the slopes over the box."""
        qc, symbols, extra = mv
        I = self.I
        dq, _, _ = self.encl(I(qc[0].lb(), qc[0].ub()), I(qc[1].lb(), qc[1].ub()), name)
        m = dq + gx * extra[0] + gy * extra[1]
        for (v, r) in symbols.values():
            m = m + (gx * v[0] + gy * v[1]) * r
        t = d & m
        return d if t.is_empty() else t

    def confirmed(self, X, S, side: int, name: str, u, C):
        """Past the crossings ``X + S u``, the confirmation's distance: the depth moves on
        beyond the isobath (so every ping there reads beyond it), over no land or water
        shallower than the safety depth."""
        hi = self.Delta.ub()
        if hi <= 0.0:
            return
        I = self.I
        fine = self.grid.cell / 2.0
        todo = [(S.lb(), S.ub() + hi)]
        while todo:
            s0, s1 = todo.pop()
            P = I(s0, s1)
            bx, by = X[0] + P * u[0], X[1] + P * u[1]
            d, gx, gy = self.encl(bx, by, name)
            dc = d + C
            slope = I(side) * self.along(gx, gy, u)
            bad = dc.lb() <= 0.0 or dc.lb() < self.model.min_depth
            if (bad or not slope.lb() > 0.0) and s1 - s0 > fine * 1.000001:
                mid = 0.5 * (s0 + s1)
                todo += [(mid, s1), (s0, mid)]
                continue
            if not slope.lb() > 0.0:
                raise _Fail(TANGENT, f"{name}: past the crossing near ({bx.mid():.1f}, "
                            f"{by.mid():.1f}) the depth may turn back before the crossing is "
                            "confirmed")
            if dc.lb() <= 0.0 or dc.lb() < self.model.min_depth:
                raise _Fail(NO_BOUNCE, f"{name}: while the crossing is confirmed the vehicle "
                            f"may meet land or water shallower than the safety depth "
                            f"{self.model.min_depth:g} m near ({bx.mid():.1f}, {by.mid():.1f})")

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

    def flight(self, centre, X, symbols, first: int = 0, start=None):
        """Fly legs ``first``.. from a set of arrivals given in centred (affine) form.

        The starts are ``centre + sum_j J_j theta_j`` (``symbols``: name -> (column ``J_j``,
        range of ``theta_j - theta_j_centre``)), all inside the box ``X``: where the vehicle
        arrived along leg ``first - 1``. Each leg begins with the turn onto it (a
        displacement that depends on the two headings only), then runs straight; a crossing
        leg arrives the confirmation's distance past its crossing (but the lap's last, which
        ends on the section at its crossing). Each leg's image is enclosed twice: by the
        natural interval crossing from the box (which also proves the bounce), and by the
        mean-value form ``centre' + sum_j J'_j theta_j`` where the centre flies with no error
        and the columns are the derivatives (over the natural box) of the bounce with respect
        to the start's symbols and the leg's heading, depth, delay and duration errors. The
        two are intersected. Returns the end's centre, box and symbols. ``start``, when given,
        is the heading the vehicle arrives with, ``(nominal degrees, interval in radians)``,
        instead of leg ``first - 1``'s (a transition's).
        """
        I = self.I
        symbols = dict(symbols)
        if start is not None and not self.model.legs[first].crosses:
            raise _Fail(NO_BOUNCE, "a timed leg after a transition is not modelled")
        angles = []  # (leg, tangent angle of its isobath at the bounces)
        self.angles = angles
        n = len(self.model.legs)
        for i in range(first, n):
            leg, u, up = self.model.legs[i], self.u[i], self.u_perp[i]
            name = f"leg {leg.source} -> {leg.target}"
            centre, X, symbols, arc, arc_c = self.turn(
                i, centre, X, symbols, start=start if i == first else None)
            if leg.crosses:
                before = centre
                centre, _ = self.crossing(i, centre, self.max_leg[i], exact=True, arc=arc_c)
                B, S = self.crossing(i, X, self.max_leg[i], arc=arc, form=(before, symbols))
                sv = (S * up[0], S * up[1])  # d(start + s u)/d(heading) at fixed s
                start = _add(dict(symbols), ("heading", i), sv, self.D)
                for _ in range(2):  # the derivatives over the box, then over the tighter box
                    _, gx, gy = self.encl(B[0], B[1], name)
                    gu = gx * u[0] + gy * u[1]
                    new = {}
                    for key, (v, r) in start.items():
                        k = (gx * v[0] + gy * v[1]) / gu
                        new[key] = ((v[0] - u[0] * k, v[1] - u[1] * k), r)
                    new = _add(new, ("depth", i), (-u[0] / gu, -u[1] / gu), self.C)
                    B = self.tighten(centre, new, B)
                symbols = new
                _, gx, gy = self.encl(B[0], B[1], name)
                angles.append((i, self.tangent_angle(gx, gy)))
                X = B
                if i < n - 1:
                    centre, X, symbols = self.arrive(i, centre, X, symbols)
            else:
                T, mid = self.durations[i]
                ue = self.u_exact[i]
                turn = self.turns.get(i)
                tt = I(0.0) if turn is None else self.turn_time(i)
                if not T.lb() >= tt.ub():
                    raise _Fail(NO_BOUNCE, f"{name}: the turn onto the leg may outlast it "
                                f"({tt.ub():.3g} s of turn, {T.lb():.3g} s of leg)")
                tt0 = 0.0 if turn is None else abs(turn[2] - turn[1]) / \
                    self.model.vehicle.turn_rate
                step_c = I(self.model.speed) * (I(mid) - I(tt0))
                centre = (centre[0] + step_c * ue[0], centre[1] + step_c * ue[1])
                run = I(self.model.speed) * (T - tt)
                symbols = _add(symbols, ("heading", i), (run * up[0], run * up[1]), self.D)
                if turn is not None:  # a longer turn leaves less of the leg to run straight
                    sR = I(turn[0]) * self.R
                    symbols = _add(symbols, ("heading", i), (-sR * u[0], -sR * u[1]), self.D)
                    symbols = _add(symbols, ("heading", (i - 1) % n), (sR * u[0], sR * u[1]),
                                   self.D)
                if T.diam() > 0.0:
                    symbols = _add(symbols, ("duration", i),
                                   (I(self.model.speed) * u[0], I(self.model.speed) * u[1]),
                                   T - I(mid))
                B = (X[0] + run * u[0], X[1] + run * u[1])
                X = self.tighten(centre, symbols, B)
                self.keep(i, X)
        return centre, X, symbols

    def measure_first_lap(self):
        """Enclose the durations the ``elapsed_as`` legs copy: the copied leg's time on the
        first lap flown from the mission's zones (boxes from a point, every error), and set
        those legs' durations to them (each rounded to the observations it can end on)."""
        model = self.model
        if not model.copies:
            return
        I, c = self.I, self.c
        n = len(model.legs)
        first, heading0 = model.first_lap
        p = model.zones[model.legs[first].source]
        X = (I(p[0]), I(p[1]))
        want = {j for _, j in model.copies}
        got = {}
        v = I(model.speed)
        for step in range(n):
            i = (first + step) % n
            leg = model.legs[i]
            turn = self.turns.get(i)
            tt = I(0.0)
            arc = ()
            if step == 0 and heading0 is not None:
                turn = None  # put there heading along its first leg
            if turn is not None:
                _, X2, _, arc, _ = self.turn(i, (I(p[0]), I(p[1])), X, {}, tight=False)
                tt = self.turn_time(i)
                X = X2
            if leg.crosses:
                B, S = self.crossing(i, X, self.max_leg[i], arc=arc)
                if i in want:
                    got[i] = tt + (S + self.Delta) / v
                X = (B[0] + self.Delta * self.u[i][0], B[1] + self.Delta * self.u[i][1])
            else:
                T, _ = self.durations[i]
                run = v * (T - tt)
                X = (X[0] + run * self.u[i][0], X[1] + run * self.u[i][1])
            if want <= set(got):
                break
        per = model.period
        for k, j in model.copies:
            M = got[j]
            lo, hi = M.lb(), M.ub()
            if per > 0:
                lo, hi = model.timed(lo), model.timed(hi)
            self.durations[k] = (I(lo, hi), model.timed(model.legs[k].duration))

    def turn_time(self, i: int):
        sgn, a, b, _ = self.turns[i]
        deg = self.I.pi() / self.I(180.0)
        A = (self.I(a) * deg + self.D)
        B = (self.I(b) * deg + self.D)
        return self.I(sgn) * (B - A) / self.omega

    def turn(self, i: int, centre, X, symbols, tight: bool = True, start=None):
        """The turn onto leg ``i`` from the heading of the leg before: the arc's displacement
        ``s R (cos a - cos b, sin b - sin a)`` added to the centre (no error), the box and
        the symbols of the two headings; the arc's pieces for the detector (boxes and the
        heading over each), for the box and for the centre."""
        c, I = self.c, self.I
        leg = self.model.legs[i]
        deg = I.pi() / I(180.0)
        if start is not None:  # arriving from a transition, heading start[0] within start[1]
            from .lap_model import turn_angle
            a0, A_in = start
            delta = turn_angle(a0, leg.heading)
            spread = max(abs(A_in.lb() / deg.lb() - a0), abs(A_in.ub() / deg.lb() - a0))
            turn = None if self.model.vehicle.instant else (
                1.0 if delta > 0 else -1.0, a0, a0 + delta,
                abs(delta) > spread + self.D.ub() / deg.lb() + 1e-9)
        else:
            turn = self.turns.get(i)
        if turn is None:
            return centre, X, symbols, (), ()
        sgn, a, b, sure = turn
        if not sure:
            raise _Fail(NO_BOUNCE, f"leg {leg.source} -> {leg.target}: the turn's direction "
                        "depends on the heading errors")
        n = len(self.model.legs)
        A0, B0 = I(a) * deg, I(b) * deg
        A, B = A0 + self.D, B0 + self.D
        if start is not None:
            A = start[1]  # the arrival's heading, about A0
        sR = I(sgn) * self.R

        def disp(Aa, Bb):
            return (sR * (c.cos(Aa) - c.cos(Bb)), sR * (c.sin(Bb) - c.sin(Aa)))

        def arc_pieces(P, Aa, Bb, form=None):
            length = abs(b - a) * math.pi / 180.0 * self.R.ub()
            m = max(2, int(math.ceil(length / self.grid.cell)))
            out = []
            for k in range(m):
                L = I(k / m, (k + 1) / m)
                Phi = Aa + L * (Bb - Aa)
                dx, dy = disp(Aa, Phi)
                mv = None
                if form is not None:  # the piece's points: centre' + J theta + extra
                    Pm = A0 + I(L.mid()) * (B0 - A0)
                    cx, cy = disp(A0, Pm)
                    qc = (form[0][0] + cx, form[0][1] + cy)
                    mv = (qc, form[1], (dx - cx + self.T_err, dy - cy + self.T_err))
                out.append(((P[0] + dx + self.T_err, P[1] + dy + self.T_err),
                            (c.sin(Phi), c.cos(Phi)), mv))
            return out

        arc = arc_pieces(X, A, B, (centre, dict(symbols)) if tight else None)
        arc_c = arc_pieces(centre, A0, B0)
        dc = disp(A0, B0)
        centre = (centre[0] + dc[0], centre[1] + dc[1])
        d = disp(A, B)
        box = (X[0] + d[0] + self.T_err, X[1] + d[1] + self.T_err)
        ua = (c.sin(A), c.cos(A))
        ub = (c.sin(B), c.cos(B))
        if start is None:
            symbols = _add(dict(symbols), ("heading", (i - 1) % n),
                           (-sR * ua[0], -sR * ua[1]), self.D)
        else:
            symbols = _add(dict(symbols), "arrival heading", (-sR * ua[0], -sR * ua[1]),
                           A - A0)
        symbols = _add(symbols, ("heading", i), (sR * ub[0], sR * ub[1]), self.D)
        if self.T_err.ub() > 0.0:
            symbols[("turn east", i)] = ((I(1.0), I(0.0)), self.T_err)
            symbols[("turn north", i)] = ((I(0.0), I(1.0)), self.T_err)
        X = self.tighten(centre, symbols, box) if tight else box
        return centre, X, symbols, arc, arc_c

    def keep(self, i: int, X):
        if self.arrivals is not None:
            old = self.arrivals.get(i)
            self.arrivals[i] = X if old is None else (old[0] | X[0], old[1] | X[1])

    def arrive(self, i: int, centre, X, symbols):
        """From crossing leg ``i``'s crossings to its arrivals: on by the confirmation's
        distance along the heading (the middle one for the centre)."""
        if self.Delta.ub() <= 0.0:
            self.keep(i, X)
            return centre, X, symbols
        I = self.I
        u, up, ue = self.u[i], self.u_perp[i], self.u_exact[i]
        m = I(self.delay_mid)
        centre = (centre[0] + m * ue[0], centre[1] + m * ue[1])
        symbols = _add(dict(symbols), ("heading", i), (self.Delta * up[0], self.Delta * up[1]),
                       self.D)
        symbols = _add(symbols, ("delay", i), u, self.Delta - m)
        box = (X[0] + self.Delta * u[0], X[1] + self.Delta * u[1])
        X = self.tighten(centre, symbols, box)
        self.keep(i, X)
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
        Qm, Q, symbols = self.arrive(k, Qm, Q, symbols)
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
