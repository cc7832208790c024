"""Sedov-Taylor point blast in a uniform cold gas (planar j = 1, cylindrical j = 2, spherical j = 3).

With R(t) = xi0 (E t^2 / rho0)^(1/(j+2)), lambda = r / R, delta = 2 / (j + 2) and
    u = (r/t) U(lambda),  rho = rho0 G(lambda),  c^2 = gamma p / rho = (r/t)^2 C(lambda),
the Euler equations become three ODEs, linear in a = lambda U', b = lambda G'/G, c = lambda C'/C:
    (U - delta) b + a                            = -j U
    (U - delta) a + (C/gamma) b + (C/gamma) c     = -U (U - 1) - 2 C / gamma
    (1 - gamma)(U - delta) b + (U - delta) c      = 2 (1 - U)
They are integrated (RK4 in ln lambda) inward from the strong-shock state
    U(1) = 2 delta / (gamma + 1), G(1) = (gamma + 1)/(gamma - 1), C(1) = 2 gamma (gamma - 1) delta^2 / (gamma + 1)^2,
and xi0 follows from energy conservation,
    1 = sigma_j xi0^(j+2) int_0^1 G lambda^(j+1) [U^2/2 + C / (gamma (gamma - 1))] d lambda,
sigma_1 = 2, sigma_2 = 2 pi, sigma_3 = 4 pi.
"""
import math
from dataclasses import dataclass

import numpy as np


@dataclass
class SedovSolution:
    j: int
    gamma: float
    xi0: float
    lam: np.ndarray   # increasing, ending at 1
    U: np.ndarray
    G: np.ndarray
    C: np.ndarray

    def shock_radius(self, t, E=1.0, rho0=1.0):
        return self.xi0 * (E * t * t / rho0) ** (1.0 / (self.j + 2))

    def sample(self, r, t, E=1.0, rho0=1.0):
        """rho, u (radial), p at radii r and time t > 0."""
        r = np.asarray(r, dtype=np.float64)
        R = self.shock_radius(t, E, rho0)
        lam = r / R
        inside = lam < 1.0
        U = np.interp(lam, self.lam, self.U)
        G = np.interp(lam, self.lam, self.G)
        C = np.interp(lam, self.lam, self.C)
        rho = np.where(inside, rho0 * G, rho0)
        u = np.where(inside, (r / t) * U, 0.0)
        p = np.where(inside, rho0 * G * (r / t) ** 2 * C / self.gamma, 0.0)
        return rho, u, p


def _rhs(U, G, C, j, g, delta):
    A = np.array([[1.0, U - delta, 0.0],
                  [U - delta, C / g, C / g],
                  [0.0, (1.0 - g) * (U - delta), U - delta]])
    b = np.array([-j * U, -U * (U - 1.0) - 2.0 * C / g, 2.0 * (1.0 - U)])
    a, bb, c = np.linalg.solve(A, b)
    return a, bb * G, c * C  # lambda U', lambda G', lambda C'


def sedov(j, gamma, n=4000, lam_min=1e-4):
    j, g = int(j), float(gamma)
    if j not in (1, 2, 3) or g <= 1:
        raise ValueError("sedov needs j in (1, 2, 3) and gamma > 1")
    delta = 2.0 / (j + 2)
    y = np.array([2 * delta / (g + 1), (g + 1) / (g - 1), 2 * g * (g - 1) * delta ** 2 / (g + 1) ** 2])
    s = np.linspace(0.0, math.log(lam_min), n)  # s = ln lambda, going inward
    out = [y.copy()]
    for k in range(n - 1):
        h = s[k + 1] - s[k]

        def f(yy):
            return np.array(_rhs(yy[0], yy[1], yy[2], j, g, delta))

        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(y.copy())
    Y = np.array(out)[::-1]
    lam = np.exp(s)[::-1]
    U, G, C = Y[:, 0], Y[:, 1], Y[:, 2]
    integrand = G * lam ** (j + 1) * (0.5 * U ** 2 + C / (g * (g - 1)))
    I = np.trapezoid(integrand, lam) if hasattr(np, "trapezoid") else np.trapz(integrand, lam)
    sigma = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[j]
    xi0 = (sigma * I) ** (-1.0 / (j + 2))
    return SedovSolution(j, g, xi0, lam, U, G, C)
