"""Summation density and the number-density smoothing length (Hopkins 2013)."""
import numpy as np
import pytest

from tests.mi_helpers import lattice
from warpsph.kernels.common import KERNEL_NAMES
from warpsph.scene import Scene, SolverOptions
from warpsph.solver import Solver
from warpsph.stages import evaluate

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


def _mass_interface(envelope):
    """1D periodic lattice at rest: spacing 2 dx (masses 2 dx) on [0, 0.5), dx on [0.5, 1), the same e. Returns
    the net force on the fine side of the interface at x = 0.5, over the mean pressure, after ten evaluations
    (the envelope grows h by at most the list skin per evaluation), and the density range."""
    dx = 0.01
    x = np.concatenate([np.arange(0.0, 0.5, 2 * dx) + dx, np.arange(0.5, 1.0, dx) + 0.5 * dx])[:, None]
    sp = np.where(x[:, 0] < 0.5, 2 * dx, dx)
    n = len(x)
    sc = Scene(name="interface", dim=1, domain=((0.0, 1.0),), periodic=(True,), gamma=1.4, t_end=1.0,
               particles={"x": x, "v": np.zeros((n, 1)), "m": sp.copy(), "e": np.full(n, 2.5), "h": 1.2 * sp},
               options=SolverOptions(h_envelope=envelope))
    s = Solver(sc, device="cpu")
    s.initialise()
    for _ in range(10):
        evaluate(s, want_dt=False, switch=False)
    d = s.particles.to_numpy()
    fine = (d["x"][:, 0] > 0.5) & (d["x"][:, 0] < 0.75)
    force = np.sum(d["m"][fine] * s.acc.numpy()[:n, 0][fine]) / d["p"].mean()
    return force, d["rho"].min(), d["rho"].max()


def test_h_envelope_removes_the_pull_of_a_mass_interface():
    """Across a 2:1 jump in particle mass at uniform density, h from the number density halves within a kernel
    width, and the fine side's kernels sample the coarse particles too sparsely: the summation density dips 6 %
    and the interface pulls the fine side with a net force of 5 % of p. At a refined band's edge along a wall that
    pattern leaves the band's top 4.5 % low and the gas above 4 % high at dx = 0.02 (docs/decisions/h-envelope.md). The envelope of slope 0.1 takes the force below 0.5 % of p and the density's dip below 3 %."""
    f0, lo0, hi0 = _mass_interface(0.0)
    f1, lo1, hi1 = _mass_interface(0.1)
    assert abs(f0) > 0.03, f0
    assert abs(f1) < 0.005, f1
    assert lo0 < 0.95 and lo1 > 0.97, (lo0, lo1)
    assert hi1 < 1.03


def test_h_envelope_is_checked():
    from warpsph.errors import WarpsphError
    with pytest.raises(WarpsphError, match="h_envelope=1.5 must lie in"):
        SolverOptions(h_envelope=1.5).validate()
    with pytest.raises(WarpsphError, match="h_envelope_passes=0"):
        SolverOptions(h_envelope=0.1, h_envelope_passes=0).validate()
