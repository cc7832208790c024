"""Noh's implosion: cold gas (p = 0) streaming radially inward at speed u0 onto the centre.

In j dimensions (cylindrical j = 2, spherical j = 3) a shock moves out at D = (gamma - 1) u0 / 2;
behind it the gas is at rest with rho = rho0 ((gamma + 1)/(gamma - 1))^j, e = u0^2 / 2; ahead of it
rho = rho0 (1 + u0 t / r)^(j - 1), u = -u0.
"""
import numpy as np


def noh(r, t, j=2, gamma=5.0 / 3.0, rho0=1.0, u0=1.0):
    r = np.asarray(r, dtype=np.float64)
    D = 0.5 * (gamma - 1.0) * u0
    rs = D * t
    post = r < rs
    rho_post = rho0 * ((gamma + 1.0) / (gamma - 1.0)) ** j
    rho = np.where(post, rho_post, rho0 * (1.0 + u0 * t / np.maximum(r, 1e-300)) ** (j - 1))
    u = np.where(post, 0.0, -u0)
    p = np.where(post, (gamma - 1.0) * rho_post * 0.5 * u0 * u0, 0.0)
    return rho, u, p


def noh_shock_radius(t, gamma=5.0 / 3.0, u0=1.0):
    return 0.5 * (gamma - 1.0) * u0 * t
