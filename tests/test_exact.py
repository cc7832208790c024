"""Reference solutions against published values."""
import math

import numpy as np
import pytest

from warpsph.exact.noh import noh, noh_shock_radius
from warpsph.exact.riemann import TORO_TESTS, exact_riemann
from warpsph.exact.sedov import sedov

# Toro (2009) table 4.3: p*, u*, rho*_L, rho*_R
TORO_STAR = {1: (0.30313, 0.92745, 0.42632, 0.26557), 2: (0.00189, 0.00000, 0.02185, 0.02185),
             3: (460.894, 19.5975, 0.57506, 5.99924), 4: (46.0950, -6.19633, 5.99242, 0.57511),
             5: (1691.64, 8.68975, 14.2823, 31.0426)}


@pytest.mark.parametrize("k", sorted(TORO_TESTS))
def test_riemann_star_states_match_toro(k):
    left, right, _, _ = TORO_TESTS[k]
    s = exact_riemann(left, right, 1.4)
    ref = TORO_STAR[k]
    got = (s.p_star, s.u_star, s.rho_star_left, s.rho_star_right)
    for g, r in zip(got, ref):
        assert abs(g - r) <= 5e-5 * max(1.0, abs(r)) + 5e-6


def test_riemann_sample_is_piecewise_consistent():
    s = exact_riemann((1, 0, 1), (0.125, 0, 0.1))
    x = np.linspace(0, 1, 2001)
    rho, u, p = s.sample(x, 0.2)
    assert rho[0] == 1.0 and rho[-1] == 0.125
    # the plateau between the rarefaction tail and the shock carries p* and u*
    mid = (x > 0.6) & (x < 0.8)
    assert np.allclose(p[mid], s.p_star) and np.allclose(u[mid], s.u_star)
    # the rarefaction is isentropic
    fan = (x > 0.27) & (x < 0.48)
    assert np.allclose(p[fan] / rho[fan] ** 1.4, 1.0, rtol=1e-10)


def test_vacuum_generation():
    s = exact_riemann((1, -10, 0.4), (1, 10, 0.4))
    assert s.vacuum
    rho, u, p = s.sample(np.array([0.5]), 0.1)
    assert rho[0] == 0.0 and p[0] == 0.0


@pytest.mark.parametrize("j,gamma,xi0", [(3, 1.4, 1.0328), (2, 1.4, 1.0040), (3, 5.0 / 3.0, 1.1517)])
def test_sedov_constant(j, gamma, xi0):
    s = sedov(j, gamma)
    assert abs(s.xi0 - xi0) < 6e-4
    rho, u, p = s.sample(np.array([0.999999, 0.5, 1.2]) * s.shock_radius(1.0), 1.0)
    assert abs(rho[0] - (gamma + 1) / (gamma - 1)) < 1e-3
    assert rho[2] == 1.0 and u[2] == 0.0


def test_sedov_energy_integral_is_one():
    for j, g in ((2, 5.0 / 3.0), (3, 1.4)):
        s = sedov(j, g)
        t = 0.37
        R = s.shock_radius(t)
        r = np.linspace(1e-6, R * (1 - 1e-9), 200001)
        rho, u, p = s.sample(r, t)
        sigma = {2: 2 * math.pi, 3: 4 * math.pi}[j]
        E = np.trapezoid((0.5 * rho * u ** 2 + p / (g - 1)) * sigma * r ** (j - 1), r)
        assert abs(E - 1.0) < 2e-3


def test_noh_jump_and_mass():
    t = 0.6
    rs = noh_shock_radius(t)
    rho, u, p = noh(np.array([0.5 * rs, 1.5 * rs]), t, j=2)
    assert abs(rho[0] - 16.0) < 1e-12 and u[0] == 0.0
    assert abs(rho[1] - (1 + t / (1.5 * rs))) < 1e-12 and u[1] == -1.0
    # mass inside R = rs + t (the gas that started within rs + t... + t) equals pi (rs + t)^2 initially
    R0 = 1.0
    r = np.linspace(1e-9, R0 - t, 400001)
    rho, _, _ = noh(r, t, j=2)
    assert abs(np.trapezoid(rho * 2 * math.pi * r, r) - math.pi * R0 ** 2) < 1e-3 * math.pi
