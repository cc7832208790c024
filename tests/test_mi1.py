"""MI1 derivatives, reconstruction, limiter and dissipation switch (issue: MAGMA2 MI1 scheme)."""
import numpy as np
import pytest
import warp as wp

from tests.mi_helpers import interior, solver_with_fields


def _linear(dim, seed=3):
    rng = np.random.default_rng(seed)
    A = rng.uniform(-2, 2, (dim, dim))
    b = rng.uniform(-1, 1, dim)
    g = rng.uniform(-1, 1, dim)
    return A, b, g


@pytest.mark.parametrize("dim,n", [(2, 24), (3, 12)])
def test_linear_fields_exact_on_jittered_lattice(dim, n):
    A, b, g = _linear(dim)
    vf = lambda x: x @ A.T + b  # noqa: E731
    ef = lambda x: 3.0 + x @ g  # noqa: E731
    s, x, dx = solver_with_fields(dim, n, vf, ef, jitter=0.3, seed=dim)
    X = s.particles.to_numpy(("x",))["x"]
    h = s.particles.to_numpy(("h",))["h"]
    sel = interior(X, 2.2 * h.max())  # away from the periodic seam, where the field jumps
    assert sel.sum() > 20
    N = len(X)
    dv = s.dv.numpy()[:N][sel]
    de = s.de.numpy()[:N][sel]
    # every component of the velocity gradient, dv^{kl} = d v^k / d x^l = A[k, l]
    assert np.max(np.abs(dv - A[None]) / np.abs(A).max()) < 1e-10
    assert np.max(np.abs(de - g[None]) / np.abs(g).max()) < 1e-10
    divv = s.particles.to_numpy(("div_v",))["div_v"][sel]
    assert np.max(np.abs(divv - np.trace(A))) < 1e-10 * np.abs(A).max()


def test_transposed_gradient_would_be_caught():
    # C dv instead of dv C differs on a jittered lattice; make sure our check distinguishes them
    A, b, g = _linear(2)
    s, x, dx = solver_with_fields(2, 24, lambda x: x @ A.T + b, lambda x: 3.0 + x @ g, jitter=0.3, seed=2)
    N = s.particles.n
    C = s.derivatives_numpy()["C"][:N]
    dv = s.dv.numpy()[:N]
    tau = np.linalg.inv(C)
    bracket = dv @ tau  # the raw sum, A tau
    wrong = np.einsum("nij,njk->nik", C, bracket)
    assert np.max(np.abs(wrong - A[None])) > 1e-3


QUAD = {
    # name: (v(x), e(x), exact Hessians H[k][l][m] of v, exact Hessian of e)
    "rotational_xy": (lambda x: np.column_stack([x[:, 0] * x[:, 1], 0 * x[:, 0]]),
                      lambda x: 1.0 + x[:, 0] ** 2,
                      np.array([[[0, 1], [1, 0]], [[0, 0], [0, 0]]], float), np.array([[2, 0], [0, 0]], float)),
    "general": (lambda x: np.column_stack([x[:, 0] ** 2 + 3 * x[:, 0] * x[:, 1], x[:, 1] ** 2 - x[:, 0] ** 2]),
                lambda x: 2.0 + x[:, 0] * x[:, 1] + x[:, 1] ** 2,
                np.array([[[2, 3], [3, 0]], [[-2, 0], [0, 2]]], float), np.array([[0, 1], [1, 2]], float)),
}


@pytest.mark.parametrize("name", sorted(QUAD))
@pytest.mark.parametrize("jitter", [0.0, 0.25])
def test_second_derivatives_of_quadratic_fields(name, jitter):
    vf, ef, Hv, He = QUAD[name]
    s, x, dx = solver_with_fields(2, 24, vf, ef, jitter=jitter, seed=5)
    X = s.particles.to_numpy(("x",))["x"]
    sel = interior(X, 0.25)
    N = len(X)
    ddv = s.derivatives_numpy()["ddv"][:N][sel]
    dde = s.derivatives_numpy()["dde"][:N][sel]
    assert np.max(np.abs(ddv - Hv[None])) < 1e-10
    assert np.max(np.abs(dde - He[None])) < 1e-10
    if jitter == 0.0:
        # on the regular lattice the MI1 first derivative of a quadratic is exact too
        dv = s.dv.numpy()[:N][sel]
        ex = np.einsum("klm,nm->nkl", Hv, X[sel])
        if name == "general":
            pass  # the linear parts vanish at x = 0, so the gradient is H x
        assert np.max(np.abs(dv - ex)) < 1e-10


def test_second_derivatives_converge_on_jittered_lattice():
    # a cubic field: the Hessian error must fall with resolution
    vf = lambda x: np.column_stack([x[:, 0] ** 3 + x[:, 0] * x[:, 1] ** 2, np.sin(3 * x[:, 1])])  # noqa: E731
    ef = lambda x: 2.0 + x[:, 0] ** 3  # noqa: E731
    errs = []
    for n in (16, 32, 64):
        s, x, dx = solver_with_fields(2, n, vf, ef, jitter=0.25, seed=7)
        X = s.particles.to_numpy(("x",))["x"]
        sel = interior(X, 0.3)
        H = s.derivatives_numpy()["ddv"][: len(X)][sel]
        xx, yy = X[sel, 0], X[sel, 1]
        ex0 = np.stack([np.stack([6 * xx, 2 * yy], -1), np.stack([2 * yy, 2 * xx], -1)], -2)
        ex1 = np.zeros_like(ex0)
        ex1[:, 1, 1] = -9 * np.sin(3 * yy)
        errs.append(np.sqrt(np.mean((H[:, 0] - ex0) ** 2) + np.mean((H[:, 1] - ex1) ** 2)))
    print("rms Hessian error at n = 16, 32, 64:", errs)
    # first order in h: the error at least halves (up to noise) per doubling of resolution
    assert errs[1] < 0.6 * errs[0] and errs[2] < 0.6 * errs[1], errs


def _probe(s, pairs, phi_force):
    k = s.kf.probe
    p = s.particles
    pa = wp.array([a for a, _ in pairs], dtype=wp.int32, device="cpu")
    pb = wp.array([b for _, b in pairs], dtype=wp.int32, device="cpu")
    n = len(pairs)
    phi = wp.zeros(n, dtype=s.dtype, device="cpu")
    vh = wp.zeros(n, dtype=s.vec, device="cpu")
    eh = wp.zeros(n, dtype=s.dtype, device="cpu")
    o = s.opts
    wp.launch(k, dim=n, inputs=[pa, pb, p.x, p.v, p.e, p.h, s.dv, s.de, s.ddv, s.dde, s.period,
                                s.dtype(o.eta_crit), s.dtype(o.eta_fold), s.dtype(phi_force), phi, vh, eh],
              device="cpu")
    return phi.numpy(), vh.numpy(), eh.numpy()


def _interior_pairs(s, margin):
    X = s.particles.to_numpy(("x",))["x"]
    sel = np.nonzero(interior(X, margin))[0]
    nbr, cnt = s.nb.nbr.numpy(), s.nb.count.numpy()
    return [(int(a), int(nbr[k, a])) for a in sel[:40] for k in range(cnt[a])]


def test_midpoint_reconstruction_of_linear_field_is_exact():
    A, b, g = _linear(2, seed=11)
    s, x, dx = solver_with_fields(2, 24, lambda x: x @ A.T + b, lambda x: 3 + x @ g, jitter=0.3, seed=3, order=1)
    pairs = _interior_pairs(s, 0.3)
    _, vh, eh = _probe(s, pairs, 1.0)
    assert np.abs(vh).max() < 1e-10 and np.abs(eh).max() < 1e-10


def test_midpoint_reconstruction_of_quadratic_field_is_exact():
    vf, ef, _, _ = QUAD["rotational_xy"]
    s, x, dx = solver_with_fields(2, 24, vf, ef, jitter=0.0, order=2)
    pairs = _interior_pairs(s, 0.3)
    _, vh, eh = _probe(s, pairs, 1.0)
    assert np.abs(vh).max() < 1e-12 and np.abs(eh).max() < 1e-12


def test_limiter_is_zero_for_undefined_ratio_and_one_for_linear_field():
    # uniform flow: both projected gradients vanish, A = 0/0 -> phi = 0 (not 1)
    s, x, dx = solver_with_fields(2, 16, lambda x: np.tile([0.3, -0.1], (len(x), 1)), lambda x: 1 + 0 * x[:, 0])
    pairs = _interior_pairs(s, 0.3)
    phi, _, _ = _probe(s, pairs, -1.0)
    assert np.all(phi == 0.0)
    # a linear field has equal gradients on both sides: A = 1 -> phi = 1 for well-separated pairs
    A, b, g = _linear(2, seed=4)
    s, x, dx = solver_with_fields(2, 16, lambda x: x @ A.T + b, lambda x: 3 + x @ g)
    pairs = _interior_pairs(s, 0.3)
    phi, _, _ = _probe(s, pairs, -1.0)
    h = s.particles.to_numpy(("h", "x"))
    far = [k for k, (a, bb) in enumerate(pairs)
           if np.linalg.norm(h["x"][a] - h["x"][bb]) / max(h["h"][a], h["h"][bb]) > 0.6]
    assert np.allclose(phi[far], 1.0, atol=1e-12)
