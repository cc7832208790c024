"""Exact solution of the Riemann problem for the ideal-gas Euler equations (Toro 2009, ch. 4).

The star-region pressure is found by Newton iteration on f(p) = f_L(p) + f_R(p) + u_R - u_L, with
the two-rarefaction approximation as starting guess; the solution is then sampled in x/t.
Vacuum generation (the pressure-positivity condition fails) is handled as in Toro section 4.6.
"""
import math
from dataclasses import dataclass

import numpy as np


@dataclass
class RiemannSolution:
    p_star: float
    u_star: float
    rho_star_left: float
    rho_star_right: float
    left: tuple
    right: tuple
    gamma: float
    vacuum: bool = False

    def largest_density_jump(self):
        """Largest density ratio (>= 1) across a discontinuity of the solution: a shock (a wave whose star
        pressure exceeds the state ahead of it) or the contact. 1 for waves that are all rarefactions
        and a contact without a density jump; infinite when the solution holds a vacuum."""
        if self.vacuum:
            return math.inf
        jumps = [max(self.rho_star_left, self.rho_star_right) / min(self.rho_star_left, self.rho_star_right)]
        if self.p_star > self.left[2]:
            jumps.append(self.rho_star_left / self.left[0])
        if self.p_star > self.right[2]:
            jumps.append(self.rho_star_right / self.right[0])
        return max(jumps)

    def jump_speeds(self):
        """Speeds of the solution's discontinuities: the shocks and the contact (empty with a vacuum)."""
        if self.vacuum:
            return []
        g = self.gamma
        (rl, ul, pl), (rr, ur, pr) = self.left, self.right
        speeds = [self.u_star]
        if self.p_star > pl:
            speeds.append(_shock_speed(rl, ul, pl, self.p_star, g, -1.0))
        if self.p_star > pr:
            speeds.append(_shock_speed(rr, ur, pr, self.p_star, g, +1.0))
        return sorted(speeds)

    def sample(self, x, t, x0=0.5):
        """rho, u, p at positions x (array) and time t > 0 for a discontinuity at x0."""
        x = np.asarray(x, dtype=np.float64)
        s = (x - x0) / t if t > 0 else np.where(x < x0, -np.inf, np.inf)
        out = np.array([_sample(self, si) for si in np.ravel(s)]).reshape(x.shape + (3,))
        return out[..., 0], out[..., 1], out[..., 2]


def _shock_speed(rho, u, pk, ps, g, side):
    """Speed of the shock into the state (rho, u, pk) that raises it to ps; side -1 left wave, +1 right."""
    return u + side * math.sqrt(g * pk / rho) * math.sqrt((g + 1.0) / (2.0 * g) * ps / pk + (g - 1.0) / (2.0 * g))


def _prefun(p, rho, pk, ck, g):
    if p <= pk:  # rarefaction
        pr = p / pk
        f = 2.0 * ck / (g - 1.0) * (pr ** ((g - 1.0) / (2.0 * g)) - 1.0)
        fd = 1.0 / (rho * ck) * pr ** (-(g + 1.0) / (2.0 * g))
    else:  # shock
        A = 2.0 / ((g + 1.0) * rho)
        B = (g - 1.0) / (g + 1.0) * pk
        q = math.sqrt(A / (B + p))
        f = (p - pk) * q
        fd = (1.0 - 0.5 * (p - pk) / (B + p)) * q
    return f, fd


def exact_riemann(left, right, gamma=1.4, tol=1e-12, max_iter=200):
    """left, right: (rho, u, p). Returns a RiemannSolution."""
    rl, ul, pl = map(float, left)
    rr, ur, pr = map(float, right)
    g = float(gamma)
    if min(rl, rr, pl, pr) <= 0 or g <= 1:
        raise ValueError("exact_riemann needs positive densities and pressures and gamma > 1")
    cl, cr = math.sqrt(g * pl / rl), math.sqrt(g * pr / rr)
    if 2.0 * (cl + cr) / (g - 1.0) <= ur - ul:
        return RiemannSolution(0.0, 0.0, 0.0, 0.0, (rl, ul, pl), (rr, ur, pr), g, vacuum=True)
    # two-rarefaction guess (Toro 4.46), good for every case and exact for two rarefactions
    z = (g - 1.0) / (2.0 * g)
    p = ((cl + cr - 0.5 * (g - 1.0) * (ur - ul)) / (cl / pl ** z + cr / pr ** z)) ** (1.0 / z)
    p = max(p, 1e-14 * min(pl, pr))
    for _ in range(max_iter):
        fl, fdl = _prefun(p, rl, pl, cl, g)
        fr, fdr = _prefun(p, rr, pr, cr, g)
        pn = p - (fl + fr + ur - ul) / (fdl + fdr)
        if pn <= 0:
            pn = 0.5 * p
        if abs(pn - p) <= tol * 0.5 * (pn + p):
            p = pn
            break
        p = pn
    fl, _ = _prefun(p, rl, pl, cl, g)
    fr, _ = _prefun(p, rr, pr, cr, g)
    u = 0.5 * (ul + ur) + 0.5 * (fr - fl)
    gm = (g - 1.0) / (g + 1.0)
    if p > pl:
        rsl = rl * (p / pl + gm) / (gm * p / pl + 1.0)
    else:
        rsl = rl * (p / pl) ** (1.0 / g)
    if p > pr:
        rsr = rr * (p / pr + gm) / (gm * p / pr + 1.0)
    else:
        rsr = rr * (p / pr) ** (1.0 / g)
    return RiemannSolution(p, u, rsl, rsr, (rl, ul, pl), (rr, ur, pr), g)


def _sample(sol, s):
    g = sol.gamma
    rl, ul, pl = sol.left
    rr, ur, pr = sol.right
    cl, cr = math.sqrt(g * pl / rl), math.sqrt(g * pr / rr)
    g1 = (g - 1.0) / (2.0 * g)
    if sol.vacuum:
        shl, stl = ul - cl, ul + 2.0 * cl / (g - 1.0)
        shr, str_ = ur + cr, ur - 2.0 * cr / (g - 1.0)
        if s <= shl:
            return rl, ul, pl
        if s < stl:
            c = 2.0 / (g + 1.0) * (cl + 0.5 * (g - 1.0) * (ul - s))
            u = 2.0 / (g + 1.0) * (cl + 0.5 * (g - 1.0) * ul + s)
            r = rl * (c / cl) ** (2.0 / (g - 1.0))
            return r, u, pl * (c / cl) ** (2.0 * g / (g - 1.0))
        if s <= str_:
            return 0.0, 0.5 * (stl + str_), 0.0
        if s < shr:
            c = 2.0 / (g + 1.0) * (cr - 0.5 * (g - 1.0) * (ur - s))
            u = 2.0 / (g + 1.0) * (-cr + 0.5 * (g - 1.0) * ur + s)
            r = rr * (c / cr) ** (2.0 / (g - 1.0))
            return r, u, pr * (c / cr) ** (2.0 * g / (g - 1.0))
        return rr, ur, pr
    ps, us = sol.p_star, sol.u_star
    if s <= us:  # left of the contact
        if ps > pl:
            sl = _shock_speed(rl, ul, pl, ps, g, -1.0)
            return (rl, ul, pl) if s <= sl else (sol.rho_star_left, us, ps)
        shl = ul - cl
        csl = cl * (ps / pl) ** g1
        stl = us - csl
        if s <= shl:
            return rl, ul, pl
        if s > stl:
            return sol.rho_star_left, us, ps
        u = 2.0 / (g + 1.0) * (cl + 0.5 * (g - 1.0) * ul + s)
        c = 2.0 / (g + 1.0) * (cl + 0.5 * (g - 1.0) * (ul - s))
        return rl * (c / cl) ** (2.0 / (g - 1.0)), u, pl * (c / cl) ** (2.0 * g / (g - 1.0))
    if ps > pr:
        sr = _shock_speed(rr, ur, pr, ps, g, +1.0)
        return (rr, ur, pr) if s >= sr else (sol.rho_star_right, us, ps)
    shr = ur + cr
    csr = cr * (ps / pr) ** g1
    str_ = us + csr
    if s >= shr:
        return rr, ur, pr
    if s < str_:
        return sol.rho_star_right, us, ps
    u = 2.0 / (g + 1.0) * (-cr + 0.5 * (g - 1.0) * ur + s)
    c = 2.0 / (g + 1.0) * (cr - 0.5 * (g - 1.0) * (ur - s))
    return rr * (c / cr) ** (2.0 / (g - 1.0)), u, pr * (c / cr) ** (2.0 * g / (g - 1.0))


# Toro (2009), table 4.1: (left, right, x0, t_end); star states in Toro's table 4.3
TORO_TESTS = {
    1: ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.5, 0.25),
    2: ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.5, 0.15),
    3: ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 0.5, 0.012),
    4: ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), 0.5, 0.035),
    5: ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 0.5, 0.035),
}
