"""Kernel interpolation of a snapshot's particle fields onto sample points, on the device (kernels/interp.py).

    interpolate(x, h, vol, values, points, mode="shepard", kernel="cubic", device="cpu")

x (N, d), h, vol = m / rho and values (N,) are the particles; points (M, d) where the field is wanted.
mode: "plain" (the SPH sum), "shepard" (normalised by sum V W: exact for constants), "linear" (the
weighted least-squares linear fit at each point: exact for linear fields). Returns (values at the
points, coverage sum_b V_b W_b); points no particle's support reaches get NaN.
"""
import numpy as np
import warp as wp

from warpsph.errors import WarpsphError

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
    wp.launch(k, dim=len(points),
              inputs=[wp.array(points, dtype=vec, device=dev), xa, ha,
                      wp.array(np.asarray(vol, dtype=np.float64), dtype=dtype, device=dev),
                      wp.array(np.asarray(values, dtype=np.float64), dtype=dtype, device=dev),
                      nb.period, nb.origin, nb.width, nb.dims, nb.start, nb.end, nb.idx, MODES[mode], out, cover],
              device=dev)
    return out.numpy(), cover.numpy()
