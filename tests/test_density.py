"""Summation density and the number-density smoothing length (Hopkins 2013)."""
import numpy as np
import pytest

from tests.mi_helpers import lattice
from warpsph.kernels.common import KERNEL_NAMES
from warpsph.scene import Scene, SolverOptions
from warpsph.solver import Solver

# documented in README: Newton passes needed from a start within 10 % of the answer
H_ITERATIONS = 6


def _solver(dim, n, kernel="cubic", jitter=0.0, h_scale=1.0, iters=H_ITERATIONS, rho0=2.5):
    x, dx = lattice(dim, n, jitter, seed=dim)
    N = len(x)
    opts = SolverOptions(kernel=kernel, h_iterations=iters, h_tol=1e-10)
    m = np.full(N, rho0 * dx ** dim)
    h = np.full(N, opts.eta * dx * h_scale)
    sc = Scene(name="lat", dim=dim, domain=tuple((0.0, 1.0) for _ in range(dim)), periodic=(True,) * dim,
               gamma=1.4, t_end=1.0, particles={"x": x, "v": np.zeros_like(x), "m": m, "e": np.ones(N), "h": h},
               options=opts)
    return Solver(sc, device="cpu"), dx


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
@pytest.mark.parametrize("dim,n", [(1, 64), (2, 24), (3, 12)])
def test_uniform_lattice_density_and_h(dim, n, kernel):
    s, dx = _solver(dim, n, kernel, h_scale=1.07)
    s.initialise()
    d = s.particles.to_numpy(("rho", "h"))
    assert np.max(np.abs(d["rho"] / 2.5 - 1.0)) < 5e-3
    assert np.max(np.abs(d["h"] / (s.opts.eta * dx) - 1.0)) < 5e-3
    assert np.ptp(d["rho"]) < 1e-9 * 2.5  # every lattice site is equivalent


@pytest.mark.parametrize("dim,n", [(1, 64), (2, 24), (3, 12)])
def test_newton_converges_on_perturbed_lattice(dim, n):
    # start 8 % off the answer on a randomly perturbed lattice: one evaluation of
    # H_ITERATIONS Newton passes flags every particle converged
    s, dx = _solver(dim, n, jitter=0.25, h_scale=1.08)
    p = s.particles
    s.nb.update(p.x, p.h, p.n)
    s.nfail.zero_()
    s._density()
    assert int(s.nfail.numpy()[0]) == 0
    assert np.all(s.conv.numpy()[: p.n] == 1)
    # and the constraint n_a (h_a / eta)^d = 1 holds to the tolerance
    h = p.h.numpy()[: p.n]
    nd = s.numden.numpy()[: p.n]
    assert np.max(np.abs(nd * (h / s.opts.eta) ** dim - 1.0)) < 1e-8


def test_unconverged_particles_are_reported():
    s, dx = _solver(2, 16, jitter=0.25, h_scale=1.6, iters=1)
    p = s.particles
    s.nb.update(p.x, p.h, p.n)
    s.nfail.zero_()
    s._density()
    assert int(s.nfail.numpy()[0]) > 0
