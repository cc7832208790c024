"""Shock relations with walls: the shock reflected from a closed wall and the oblique shock of a
wedge or ramp (theta-beta-Mach relation), for an ideal gas."""
import math
from dataclasses import dataclass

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
