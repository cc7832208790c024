"""Smoothing kernels: the Warp functions against the Python reference, normalisation, derivatives."""
import math

import numpy as np
import pytest
import warp as wp

from warpsph.kernels.common import KERNEL_NAMES, _py_shape, py_kernel, sph_kernel


def _eval(name, dim, r, h):
    K = sph_kernel(name, dim, wp.float64)

    @wp.kernel(module=f"test_kernel_eval_{name}_{dim}")
    def k(r: wp.array(dtype=wp.float64), h: wp.array(dtype=wp.float64), out: wp.array2d(dtype=wp.float64)):
        i = wp.tid()
        out[i, 0] = K.W(r[i], h[i])
        out[i, 1] = K.dWdr(r[i], h[i])
        out[i, 2] = K.dWdh(r[i], h[i])

    n = len(r)
    out = wp.zeros((n, 3), dtype=wp.float64, device="cpu")
    wp.launch(k, dim=n, inputs=[wp.array(r, dtype=wp.float64, device="cpu"),
                                wp.array(h, dtype=wp.float64, device="cpu"), out], device="cpu")
    return out.numpy()


@pytest.mark.parametrize("name", KERNEL_NAMES)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_kernel_matches_reference_and_is_normalised(name, dim):
    rng = np.random.default_rng(3)
    h = rng.uniform(0.5, 2.0, 200)
    r = rng.uniform(0.0, 2.2, 200) * h
    got = _eval(name, dim, r, h)
    W, dW = py_kernel(name, dim)
    ref_w = np.array([W(a, b) for a, b in zip(r, h)])
    ref_dw = np.array([dW(a, b) for a, b in zip(r, h)])
    assert np.allclose(got[:, 0], ref_w, rtol=1e-12, atol=1e-14)
    assert np.allclose(got[:, 1], ref_dw, rtol=1e-12, atol=1e-14)
    # dW/dh by central differences of W
    eps = 1e-6
    fd = np.array([(W(a, b * (1 + eps)) - W(a, b * (1 - eps))) / (2 * eps * b) for a, b in zip(r, h)])
    assert np.allclose(got[:, 2], fd, rtol=1e-5, atol=1e-8)
    # dW/dr by central differences too (the shape derivative is hand written)
    f, df = _py_shape(name, dim)
    for q in (0.1, 0.7, 1.3, 1.9):
        assert abs((f(q + 1e-6) - f(q - 1e-6)) / 2e-6 - df(q)) < 1e-7
    # normalisation: the integral over the support is one
    n = 20000
    rr = (np.arange(n) + 0.5) * 2.0 / n
    area = {1: 2.0 * np.ones(n), 2: 2 * math.pi * rr, 3: 4 * math.pi * rr ** 2}[dim]
    total = np.sum([W(a, 1.0) for a in rr] * area) * 2.0 / n
    assert abs(total - 1.0) < 1e-6
    assert W(2.0, 1.0) == 0.0 and W(2.5, 1.0) == 0.0


@pytest.mark.parametrize("name", KERNEL_NAMES)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_shape_functions_and_their_derivatives(name, dim):
    """The pair loops' shape functions f, f', f'' (kernels/common.py, written without branches): f against the
    Python reference, f' and f'' against central differences of the Warp f and f', all zero beyond the support."""
    K = sph_kernel(name, dim, wp.float64)

    @wp.kernel(module=f"test_kernel_shape_{name}_{dim}")
    def k(q: wp.array(dtype=wp.float64), out: wp.array2d(dtype=wp.float64)):
        i = wp.tid()
        out[i, 0] = K.f(q[i])
        out[i, 1] = K.df(q[i])
        out[i, 2] = K.ddf(q[i])

    eps = 1e-5
    q0 = np.concatenate([np.linspace(0.01, 2.5, 251), [0.0]])
    q0 = q0[np.abs(q0 - 1.0) > 2 * eps]  # the cubic's f'' jumps at q = 1
    qs = np.concatenate([q0, q0 + eps, q0 - eps])
    out = wp.zeros((len(qs), 3), dtype=wp.float64, device="cpu")
    wp.launch(k, dim=len(qs), inputs=[wp.array(qs, dtype=wp.float64, device="cpu"), out], device="cpu")
    v = out.numpy()
    n = len(q0)
    f, _ = _py_shape(name, dim)
    assert np.allclose(v[:n, 0], [f(q) for q in q0], rtol=1e-13, atol=1e-15)
    inner = (q0 > eps) & (np.abs(q0 - 2.0) > 2 * eps)
    fd1 = (v[n:2 * n, 0] - v[2 * n:, 0]) / (2 * eps)
    fd2 = (v[n:2 * n, 1] - v[2 * n:, 1]) / (2 * eps)
    assert np.allclose(v[:n, 1][inner], fd1[inner], rtol=1e-6, atol=1e-8)
    assert np.allclose(v[:n, 2][inner], fd2[inner], rtol=1e-6, atol=1e-8)
    far = q0 >= 2.0
    assert far.any() and not v[:n][far].any()
