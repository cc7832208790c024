"""Kernel interpolation onto points (warpsph.interp, kernels/interp.py), the renderer's core."""
import numpy as np
import pytest

from warpsph.interp import interpolate
from warpsph.kernels.common import SUPPORT, py_kernel


def two_level(dim=2, jitter=0.2, seed=1):
    """A coarse lattice (spacing 0.05) on x < 0.5 and its split, spacing 0.025, on x > 0.5, jittered."""
    rng = np.random.default_rng(seed)
    parts = []
    for lo, hi, s in ((0.0, 0.5, 0.05), (0.5, 1.0, 0.025)):
        ax = [np.arange(lo + s / 2, hi, s)] + [np.arange(s / 2, 1.0, s)] * (dim - 1)
        g = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, dim)
        parts.append((g, np.full(len(g), s)))
    x = np.vstack([p[0] for p in parts])
    s = np.concatenate([p[1] for p in parts])
    x = x + jitter * s[:, None] * rng.uniform(-1.0, 1.0, x.shape)
    return x, 1.2 * s, s ** dim


def points(dim, n=30, lo=0.15, hi=0.85):
    ax = [np.linspace(lo, hi, n)] * dim
    return np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, dim)


@pytest.mark.parametrize("dim", [2, 3])
def test_linear_fit_reproduces_a_linear_field_on_a_split_jittered_set(dim):
    x, h, vol = two_level(dim)
    c = np.array([1.0, 2.0, -3.0, 0.5][: dim + 1])
    f = c[0] + x @ c[1:]
    P = points(dim, 16 if dim == 3 else 30)
    v, cover = interpolate(x, h, vol, f, P, mode="linear")
    assert np.max(np.abs(v - (c[0] + P @ c[1:]))) < 1e-10
    assert np.all(cover > 0.5)
    # Shepard normalisation is exact for a constant, and never leaves a hole inside the particles
    v, _ = interpolate(x, h, vol, np.full(len(x), 2.5), P, mode="shepard")
    assert np.all(np.isfinite(v)) and np.max(np.abs(v - 2.5)) < 1e-12


def test_gather_matches_brute_force_sum():
    x, h, vol = two_level(2)
    rng = np.random.default_rng(3)
    f = rng.uniform(0.5, 2.0, len(x))
    P = np.vstack([points(2, 25, -0.05, 1.05), rng.uniform(-0.1, 1.1, (200, 2))])
    v, cover = interpolate(x, h, vol, f, P, mode="plain")
    W = np.vectorize(py_kernel("cubic", 2)[0])
    r = np.linalg.norm(P[:, None, :] - x[None, :, :], axis=2)
    H = np.broadcast_to(h[None, :], r.shape)
    near = r < SUPPORT * H
    w = np.zeros_like(r)
    w[near] = vol[np.nonzero(near)[1]] * W(r[near], H[near])
    want_cover = w.sum(axis=1)
    inside = want_cover > 0
    assert np.allclose(cover, want_cover, rtol=1e-12, atol=1e-14)
    assert np.allclose(v[inside], (w @ f)[inside], rtol=1e-12, atol=1e-14)
    assert np.all(np.isnan(v[~inside]))  # no particle reaches these points: NaN, drawn as background
    s, _ = interpolate(x, h, vol, f, P, mode="shepard")
    assert np.allclose(s[inside], (w @ f)[inside] / want_cover[inside], rtol=1e-12)


def test_bad_mode_is_refused():
    from warpsph.errors import WarpsphError
    x, h, vol = two_level(2)
    with pytest.raises(WarpsphError, match="unknown interpolation 'cubic'"):
        interpolate(x, h, vol, np.ones(len(x)), points(2, 4), mode="cubic")


def test_projection_matches_brute_force_sum_and_the_exact_column():
    """project(): the gather over the 2D cell grid equals the brute-force sum over every particle of
    V_b A_b F(R_b / h_b) / h_b^2 with the tabulated line-of-sight kernel; F is normalised (its plane integral is
    1); through a slab of thickness 1 the column of a constant is the slab's thickness, and the column of
    rho = 1 below z = 0.5 and 3 above is 2, both to the lattice's quadrature error; the mean along the
    line of a constant is the constant to round-off."""
    from warpsph.interp import column_table, project
    x, h, vol = two_level(3, jitter=0.1)
    rng = np.random.default_rng(5)
    f = rng.uniform(0.5, 2.0, len(x))
    P = np.vstack([points(2, 20, -0.05, 1.05), rng.uniform(-0.1, 1.1, (100, 2))])
    for axis in (0, 2):
        v, cover = project(x, h, vol, f, P, axis)
        keep = [a for a in range(3) if a != axis]
        F = column_table("cubic")
        q = np.linalg.norm(P[:, None, :] - x[None, :, keep], axis=2) / h[None, :]
        u = q / SUPPORT * (len(F) - 1)
        j = np.floor(u).astype(int)
        inside = j < len(F) - 1
        jc = np.minimum(j, len(F) - 2)
        Fq = np.where(inside, F[jc] * (1 - (u - jc)) + F[jc + 1] * (u - jc), 0.0)
        w = vol[None, :] * Fq / (h[None, :] ** 2)
        assert np.allclose(cover, w.sum(axis=1), rtol=1e-12, atol=1e-14)
        some = w.sum(axis=1) > 0
        assert np.allclose(v[some], (w @ f)[some], rtol=1e-12, atol=1e-14)
        assert np.all(np.isnan(v[~some]))
    qn = SUPPORT * np.arange(len(F)) / (len(F) - 1)
    assert abs(np.trapezoid(2 * np.pi * qn * F, qn) - 1.0) < 1e-5
    # physics: a lattice slab [0, 1]^3 (spacing 0.04, jittered) seen along z, away from its side edges
    ax = np.arange(0.02, 1.0, 0.04)
    x = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    x = x + 0.004 * rng.uniform(-1.0, 1.0, x.shape)
    h, vol = np.full(len(x), 1.2 * 0.04), np.full(len(x), 0.04 ** 3)
    Pin = points(2, 12, 0.25, 0.75)
    one, _ = project(x, h, vol, np.ones(len(x)), Pin, 2)
    assert np.max(np.abs(one - 1.0)) < 0.02
    two, _ = project(x, h, vol, np.where(x[:, 2] < 0.5, 1.0, 3.0), Pin, 2)
    assert np.mean(np.abs(two - 2.0)) < 0.02 and np.max(np.abs(two - 2.0)) < 0.1  # jitter carries mass across
    mean, _ = project(x, h, vol, np.full(len(x), 2.5), Pin, 2, mode="mean")
    assert np.max(np.abs(mean - 2.5)) < 1e-12
    with pytest.raises(Exception, match="unknown projection"):
        project(x, h, vol, f, Pin, 2, mode="sum")
