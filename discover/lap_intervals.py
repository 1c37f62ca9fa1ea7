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
