"""Kernel interpolation of a snapshot's particle fields onto sample points, on the device (kernels/interp.py).

    interpolate(x, h, vol, values, points, mode="shepard", kernel="cubic", device="cpu")

x (N, d), h, vol = m / rho and values (N,) are the particles; points (M, d) where the field is wanted.
mode: "plain" (the SPH sum), "shepard" (normalised by sum V W: exact for constants), "linear" (the
weighted least-squares linear fit at each point: exact for linear fields). Returns (values at the
points, coverage sum_b V_b W_b); points no particle's support reaches get NaN.

    project(x, h, vol, values, points, axis, mode="integral", kernel="cubic", device="cpu")

3D particles integrated along `axis` onto points (M, 2) of the plane of the other two axes (in their order):
mode "integral" gives the column integral of the field (of rho: the column density), "mean" divides it by
the column of ones (the field's mean along the line of sight).
"""
import functools

import numpy as np
import warp as wp

from warpsph.errors import WarpsphError
from warpsph.launches import launch

MODES = {"plain": 0, "shepard": 1, "linear": 2}


def interpolate(x, h, vol, values, points, mode="shepard", kernel="cubic", device="cpu", period=None):
    from warpsph.kernels.common import SUPPORT, vec_t
    from warpsph.kernels.interp import interp_kernels
    from warpsph.neighbors import NeighborSearch

    if mode not in MODES:
        raise WarpsphError(f"unknown interpolation {mode!r}; choose one of {', '.join(MODES)}")
    x = np.ascontiguousarray(x, dtype=np.float64)
    points = np.ascontiguousarray(points, dtype=np.float64)
    n, dim = x.shape
    if n == 0:
        raise WarpsphError("no particles to interpolate from")
    dev = wp.get_device(device)
    dtype = wp.float64
    vec = vec_t(dim, dtype)
    h = np.asarray(h, dtype=np.float64)
    lo = np.minimum(x.min(axis=0), points.min(axis=0)) - SUPPORT * h.max()
    hi = np.maximum(x.max(axis=0), points.max(axis=0)) + SUPPORT * h.max()
    per = [0.0] * dim if period is None else [float(p) for p in period]
    # one cell per search radius (sub = 1): a point's covering particles lie in its 3^d cells
    nb = NeighborSearch(dim, dtype, n, per, lo, hi - lo, float(h.max()), skin=1.0, kmax=1, device=dev, sub=1)
    xa = wp.array(x, dtype=vec, device=dev)
    ha = wp.array(h, dtype=dtype, device=dev)
    nb.sort(xa, ha, n)
    k = interp_kernels(dim, dtype, kernel)
    out = wp.zeros(len(points), dtype=dtype, device=dev)
    cover = wp.zeros(len(points), dtype=dtype, device=dev)
    launch(k, dim=len(points),
           inputs=[wp.array(points, dtype=vec, device=dev), xa, ha,
                   wp.array(np.asarray(vol, dtype=np.float64), dtype=dtype, device=dev),
                   wp.array(np.asarray(values, dtype=np.float64), dtype=dtype, device=dev),
                   wp.zeros(1, dtype=dtype, device=dev),  # the table of a projection (not read here)
                   nb.period, nb.origin, nb.width, nb.dims, nb.start, nb.end, nb.idx, MODES[mode], out, cover],
           device=dev, record=False)
    return out.numpy(), cover.numpy()


TABLE_NODES = 1024


@functools.lru_cache(maxsize=None)
def column_table(kernel="cubic", nodes=TABLE_NODES):
    """F(q) = h^3 int W(sqrt(q^2 + s^2) h, h) ds at q = SUPPORT k / nodes, k = 0..nodes: the 3D kernel integrated
    along a line at distance q h from the particle (dimensionless), by Gauss-Legendre quadrature over the chord
    inside the support; F(SUPPORT) = 0 and int F(|q|) d^2q = 1."""
    from warpsph.kernels.common import SUPPORT, py_kernel
    W0, _ = py_kernel(kernel, 3)
    W = np.vectorize(W0)  # the reference kernel is scalar
    q = SUPPORT * np.arange(nodes + 1) / nodes
    g, wg = np.polynomial.legendre.leggauss(64)
    half = np.sqrt(np.maximum(SUPPORT ** 2 - q ** 2, 0.0))
    # s = half (1 + g) / 2 on [0, half], doubled for the symmetric half; r < SUPPORT inside
    F = np.zeros(nodes + 1)
    for k in range(nodes + 1):
        if half[k] <= 0:
            continue
        # the cubic spline's second derivative jumps at r = h: the chord is split there (harmless for the others)
        knots = np.array([0.0] + [np.sqrt(max(r * r - q[k] ** 2, 0.0)) for r in (1.0,) if r > q[k]] + [half[k]])
        for a, b in zip(knots[:-1], knots[1:]):
            s = a + (b - a) * 0.5 * (g + 1.0)
            F[k] += 2.0 * 0.5 * (b - a) * np.sum(wg * W(np.sqrt(q[k] ** 2 + s * s), 1.0))
    return F


def project(x, h, vol, values, points, axis, mode="integral", kernel="cubic", device="cpu", period=None):
    from warpsph.kernels.common import SUPPORT, vec_t
    from warpsph.kernels.interp import projection_kernel
    from warpsph.neighbors import NeighborSearch

    modes = {"integral": 0, "mean": 1}
    if mode not in modes:
        raise WarpsphError(f"unknown projection {mode!r}; choose one of {', '.join(modes)}")
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise WarpsphError("a projection integrates 3D particles along one axis")
    keep = [a for a in range(3) if a != int(axis)]
    x2 = np.ascontiguousarray(x[:, keep])
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    n = len(x2)
    if n == 0:
        raise WarpsphError("no particles to project")
    dev = wp.get_device(device)
    dtype = wp.float64
    vec = vec_t(2, dtype)
    h = np.asarray(h, dtype=np.float64)
    lo = np.minimum(x2.min(axis=0), points.min(axis=0)) - SUPPORT * h.max()
    hi = np.maximum(x2.max(axis=0), points.max(axis=0)) + SUPPORT * h.max()
    per = [0.0, 0.0] if period is None else [float(period[a]) for a in keep]
    nb = NeighborSearch(2, dtype, n, per, lo, hi - lo, float(h.max()), skin=1.0, kmax=1, device=dev, sub=1)
    xa = wp.array(x2, dtype=vec, device=dev)
    ha = wp.array(h, dtype=dtype, device=dev)
    nb.sort(xa, ha, n)
    out = wp.zeros(len(points), dtype=dtype, device=dev)
    cover = wp.zeros(len(points), dtype=dtype, device=dev)
    launch(projection_kernel(dtype), dim=len(points),
           inputs=[wp.array(points, dtype=vec, device=dev), xa, ha,
                   wp.array(np.asarray(vol, dtype=np.float64), dtype=dtype, device=dev),
                   wp.array(np.asarray(values, dtype=np.float64), dtype=dtype, device=dev),
                   wp.array(column_table(kernel), dtype=dtype, device=dev),
                   nb.period, nb.origin, nb.width, nb.dims, nb.start, nb.end, nb.idx, modes[mode], out, cover],
           device=dev, record=False)
    return out.numpy(), cover.numpy()
