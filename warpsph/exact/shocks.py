"""Shock relations with walls: the shock reflected from a closed wall and the oblique shock of a
wedge or ramp (theta-beta-Mach relation), for an ideal gas."""
import math
from dataclasses import dataclass

import numpy as np

from .riemann import exact_riemann


@dataclass
class ReflectedShock:
    rho: float          # density behind the reflected shock (gas at rest)
    p: float            # pressure behind it
    speed: float        # shock speed in the lab frame, away from the wall (> 0)

    def position(self, wall, t, direction=-1.0):
        """Shock position at time t for a wall at `wall` hit at t = 0 by gas moving towards it;
        direction -1: the gas comes from x < wall."""
        return wall + direction * self.speed * t


def reflected_shock(rho, u, p, gamma=1.4):
    """Gas (rho, p) moving at speed u > 0 into a closed wall: the state behind the reflected shock.
    It is the symmetric Riemann problem (rho, u, p) | (rho, -u, p)."""
    if not (rho > 0 and p > 0 and u > 0 and gamma > 1):
        raise ValueError(f"reflected_shock needs rho, p, u > 0 and gamma > 1 (rho={rho}, u={u}, p={p}, "
                         f"gamma={gamma})")
    sol = exact_riemann((rho, u, p), (rho, -u, p), gamma)
    r2 = sol.rho_star_left
    # mass balance across the shock (gas at rest behind it): rho (u + W) = r2 W
    W = rho * u / (r2 - rho)
    return ReflectedShock(rho=r2, p=sol.p_star, speed=W)


@dataclass
class ObliqueShock:
    beta: float         # shock angle to the upstream flow, degrees
    p_ratio: float      # p2 / p1
    rho_ratio: float    # rho2 / rho1
    mach2: float        # Mach number behind the shock


def theta_beta_mach(mach, theta_deg, gamma=1.4, strong=False):
    """Attached oblique shock of a flow at Mach `mach` turned by theta_deg (weak branch unless
    strong). Raises ValueError when theta exceeds the detachment angle."""
    M, g = float(mach), float(gamma)
    th = math.radians(theta_deg)
    if M <= 1:
        raise ValueError(f"an oblique shock needs supersonic flow, got Mach {M}")

    def f(b):
        return 2.0 / math.tan(b) * (M * M * math.sin(b) ** 2 - 1.0) / (M * M * (g + math.cos(2 * b)) + 2.0) \
            - math.tan(th)

    mu = math.asin(1.0 / M)
    # the deflection is largest at beta_max: find it by golden-section search
    lo, hi = mu, 0.5 * math.pi
    for _ in range(200):
        m1 = lo + 0.382 * (hi - lo)
        m2 = lo + 0.618 * (hi - lo)
        if f(m1) < f(m2):
            lo = m1
        else:
            hi = m2
    bmax = 0.5 * (lo + hi)
    if f(bmax) < 0:
        raise ValueError(f"theta = {theta_deg} deg exceeds the detachment angle at Mach {M}")
    a, b = (bmax, 0.5 * math.pi) if strong else (mu, bmax)
    for _ in range(200):
        c = 0.5 * (a + b)
        if (f(c) > 0) == (f(a) > 0):
            a = c
        else:
            b = c
    beta = 0.5 * (a + b)
    mn1 = M * math.sin(beta)
    pr = 1.0 + 2.0 * g / (g + 1.0) * (mn1 * mn1 - 1.0)
    rr = (g + 1.0) * mn1 * mn1 / ((g - 1.0) * mn1 * mn1 + 2.0)
    mn2 = math.sqrt((1.0 + 0.5 * (g - 1.0) * mn1 * mn1) / (g * mn1 * mn1 - 0.5 * (g - 1.0)))
    return ObliqueShock(beta=math.degrees(beta), p_ratio=pr, rho_ratio=rr, mach2=mn2 / math.sin(beta - th))


def prandtl_meyer(mach, gamma=1.4):
    """Prandtl-Meyer function nu(M) in radians."""
    M, g = float(mach), float(gamma)
    if M < 1:
        raise ValueError(f"Prandtl-Meyer needs M >= 1, got {M}")
    a = math.sqrt((g + 1) / (g - 1))
    b = math.sqrt(M * M - 1)
    return a * math.atan(b / a) - math.atan(b)


def _mach_from_nu(nu, gamma):
    lo, hi = 1.0, 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if prandtl_meyer(mid, gamma) < nu:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def isentropic_p_ratio(mach, gamma=1.4):
    """p / p_total of gas at Mach number `mach` (isentropic; numbers or NumPy arrays)."""
    return (1 + 0.5 * (gamma - 1) * mach * mach) ** (-gamma / (gamma - 1))


def shock_expansion_cp(surface_angle_deg, mach, gamma=1.4):
    """Shock-expansion theory along a sharp-nosed surface: surface_angle_deg is the local slope of the
    surface (degrees, relative to the free stream, positive facing the flow: a compression) from the
    leading edge onwards, monotonically decreasing. At the leading edge an attached oblique shock
    (or a Prandtl-Meyer expansion if the first angle is negative), then isentropic Prandtl-Meyer
    expansion. Returns Cp = (p - p_inf) / (gamma p_inf M^2 / 2) at each station."""
    th = np.asarray(surface_angle_deg, dtype=np.float64)
    g, M = float(gamma), float(mach)
    d0 = float(th[0])
    if d0 > 0:
        ob = theta_beta_mach(M, d0, g)
        M2, p2 = ob.mach2, ob.p_ratio
    else:
        M2 = _mach_from_nu(prandtl_meyer(M, g) + math.radians(-d0), g)
        p2 = isentropic_p_ratio(M2, g) / isentropic_p_ratio(M, g)
    nu2 = prandtl_meyer(M2, g)
    cp = np.empty_like(th)
    for k, t in enumerate(th):
        Mk = _mach_from_nu(nu2 + math.radians(d0 - t), g)
        pk = p2 * isentropic_p_ratio(Mk, g) / isentropic_p_ratio(M2, g)
        cp[k] = (pk - 1.0) / (0.5 * g * M * M)
    return cp


def biconvex_cp(x_over_c, mach=2.0, thickness=0.1, alpha_deg=0.0, gamma=1.4):
    """Surface Cp of a symmetric circular-arc (biconvex) airfoil by shock-expansion theory, at
    chord stations x/c for the upper and lower surfaces: returns (cp_upper, cp_lower)."""
    xc = np.asarray(x_over_c, dtype=np.float64)
    tc = float(thickness)
    hm = 0.5 * tc
    R = (0.25 + hm * hm) / (2 * hm)
    # surface slope of the upper arc y = sqrt(R^2 - (x - 1/2)^2) - (R - hm): dy/dx
    slope = -(xc - 0.5) / np.sqrt(R * R - (xc - 0.5) ** 2)
    ang = np.degrees(np.arctan(slope))
    sl0 = 0.5 / math.sqrt(R * R - 0.25)
    a0 = math.degrees(math.atan(sl0))
    up = shock_expansion_cp(np.concatenate([[a0 - alpha_deg], ang - alpha_deg]), mach, gamma)[1:]
    lo = shock_expansion_cp(np.concatenate([[a0 + alpha_deg], ang + alpha_deg]), mach, gamma)[1:]
    return up, lo


def rayleigh_pitot(mach, gamma=1.4):
    """Stagnation pressure behind a normal shock over the free-stream static pressure (Rayleigh
    pitot formula): the pressure at the nose of a blunt body in supersonic flow."""
    M, g = float(mach), float(gamma)
    if M <= 1:
        return 1.0 / isentropic_p_ratio(M, g)
    a = ((g + 1) ** 2 * M * M / (4 * g * M * M - 2 * (g - 1))) ** (g / (g - 1))
    return a * (1 - g + 2 * g * M * M) / (g + 1)


# Billig's (1967) stand-off correlations, Delta / R = a exp(b / M^2), for a cylinder and a sphere
BILLIG = {"cylinder": (0.386, 4.67), "sphere": (0.143, 3.24)}


def billig_standoff(mach, body="cylinder"):
    """The bow shock's stand-off distance on the stagnation line of a blunt body in supersonic flow,
    as a fraction of the nose radius (Billig's correlation; fitted for gamma = 1.4)."""
    M = float(mach)
    if body not in BILLIG:
        raise ValueError(f"billig_standoff: body {body!r} is not one of {sorted(BILLIG)}")
    if not M > 1:
        raise ValueError(f"billig_standoff needs supersonic flow, got Mach {M}")
    a, b = BILLIG[body]
    return a * math.exp(b / (M * M))


def normal_shock_p_ratio(mach, gamma=1.4):
    """p2 / p1 across a normal shock of upstream Mach number `mach`."""
    M, g = float(mach), float(gamma)
    return 1.0 + 2.0 * g / (g + 1.0) * (M * M - 1.0)


def area_ratio(mach, gamma=1.4):
    """A / A*: the isentropic area ratio at Mach `mach`."""
    M, g = float(mach), float(gamma)
    return (1.0 / M) * ((2.0 / (g + 1.0)) * (1.0 + 0.5 * (g - 1.0) * M * M)) ** ((g + 1.0) / (2.0 * (g - 1.0)))


def normal_shock_p0_ratio(mach, gamma=1.4):
    """p0_2 / p0_1, the total-pressure ratio across a normal shock of upstream Mach number `mach`."""
    M, g = float(mach), float(gamma)
    a = ((g + 1.0) * M * M / ((g - 1.0) * M * M + 2.0)) ** (g / (g - 1.0))
    b = ((g + 1.0) / (2.0 * g * M * M - (g - 1.0))) ** (1.0 / (g - 1.0))
    return a * b


def unstart_open_fraction(mach, gamma=1.4):
    """The smallest open fraction A_gap / A of a channel (or of a periodic array of bodies, a cascade) that a
    stream of Mach `mach` passes with a normal shock standing in front of the gap (Kantrowitz's starting
    limit): A_gap / A = (A* / A)(M) / (p0_2 / p0_1)(M). A narrower gap chokes the flow behind the bow shock,
    and the shock travels upstream without end. 1 at Mach 1; 0.822 at Mach 2, 0.719 at Mach 3, 0.600 as Mach
    grows without bound (gamma = 1.4)."""
    M = float(mach)
    if not M > 1:
        raise ValueError(f"unstart_open_fraction needs supersonic flow, got Mach {M}")
    return 1.0 / (area_ratio(M, gamma) * normal_shock_p0_ratio(M, gamma))
