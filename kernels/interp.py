"""Kernel interpolation of particle fields onto sample points (pixels of a picture, points of a slice).

A(X) = sum_b V_b A_b W(|X - x_b|, h_b), V_b = m_b / rho_b, each particle with its own h, so fine and
coarse particles both fill their area. The sum runs over the particles whose support covers X,
found through the solver's cell grid (warpsph.neighbors.NeighborSearch built with one cell per search
radius, `sub = 1`): the 3^d cells around X's cell.

`mode`:
- 0, plain: the sum as written (an integral estimate; it falls off at free surfaces and bodies);
- 1, Shepard: divided by sum_b V_b W_b, exact for a constant field;
- 2, linear: the value at X of the weighted least-squares linear fit to the A_b (weights V_b W_b),
  exact for a linear field; where the fit is ill-conditioned (fewer than d + 1 particles spread
  about X) it falls back to Shepard.
Points that no particle's support covers get NaN (drawn as background, never as a value).
`cover` receives sum_b V_b W_b (about 1 inside the fluid).

The column projection (`projection_kernel`) is the same gather in the plane, over the particles' in-plane
positions, with the kernel integrated along the line of sight for W: F(R_b / h_b) / h_b^2, F(q) =
h^3 int W(sqrt(q^2 + s^2) h, h) ds tabulated on [0, SUPPORT] by warpsph.interp (linear between the nodes);
mode 0 gives the column integral, 1 the column's mean.
"""
import functools

import warp as wp

from warpsph.kernels.common import SUPPORT, geometry, module_name, sph_kernel, vec_t


@functools.lru_cache(maxsize=None)
def interp_kernels(dim, dtype, kernel="cubic"):
    """The gather with the kernel W itself (its `table` input is not read)."""
    return _gather(dim, dtype, kernel, False)


@functools.lru_cache(maxsize=None)
def projection_kernel(dtype):
    """The gather in the plane with the line-of-sight kernel F(R / h) / h^2 read from `table`."""
    return _gather(2, dtype, "cubic", True)


def _gather(dim, dtype, kernel, column):
    vec = vec_t(dim, dtype)
    K = sph_kernel(kernel, dim, dtype)
    sep = geometry(dim, dtype).separation
    what = "project" if column else f"interp_{dim}d_{kernel}"
    mod = module_name(f"warpsph_{what}_{wp.types.type_repr(dtype)}")
    W = K.W
    n1 = dim + 1
    mat = wp.types.matrix(shape=(n1, n1), dtype=dtype)
    vecn = wp.types.vector(n1, dtype)

    @wp.func
    def wrap(c: int, d: int):
        m = c % d
        if m < 0:
            m = m + d
        return m

    if column:
        @wp.func
        def weight(r: dtype, hb: dtype, table: wp.array(dtype=dtype)):
            n = table.shape[0] - 1
            u = r / hb / dtype(SUPPORT) * dtype(n)
            j = int(wp.floor(u))
            w = dtype(0.0)
            if j < n:
                t = u - dtype(j)
                w = (table[j] * (dtype(1.0) - t) + table[j + 1] * t) / (hb * hb)
            return w
    else:
        @wp.func
        def weight(r: dtype, hb: dtype, table: wp.array(dtype=dtype)):
            return W(r, hb)

    @wp.kernel(module=mod)
    def gather(X: wp.array(dtype=vec), x: wp.array(dtype=vec), h: wp.array(dtype=dtype),
               vol: wp.array(dtype=dtype), f: wp.array(dtype=dtype), table: wp.array(dtype=dtype), period: vec,
               origin: vec,
               width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i), start: wp.array(dtype=wp.int32),
               end: wp.array(dtype=wp.int32), idx: wp.array(dtype=wp.int32), mode: int,
               out: wp.array(dtype=dtype), cover: wp.array(dtype=dtype)):
        i = wp.tid()
        xi = X[i]
        d = dims[0]
        w = width[0]
        c = wp.vec3i(0, 0, 0)
        for k in range(wp.static(dim)):
            c[k] = int(wp.floor((xi[k] - origin[k]) / w[k]))
        n0 = wp.min(3, d[0])
        n1_ = wp.min(3, d[1])
        n2 = wp.min(3, d[2])
        s0 = dtype(0.0)
        s1 = dtype(0.0)
        M = mat()
        r = vecn()
        for o2 in range(n2):
            c2 = o2
            if d[2] >= 3:
                c2 = wrap(c[2] + o2 - 1, d[2])
            for o1 in range(n1_):
                cc1 = o1
                if d[1] >= 3:
                    cc1 = wrap(c[1] + o1 - 1, d[1])
                for o0 in range(n0):
                    cc0 = o0
                    if d[0] >= 3:
                        cc0 = wrap(c[0] + o0 - 1, d[0])
                    cell = (c2 * d[1] + cc1) * d[0] + cc0
                    for s in range(start[cell], end[cell]):
                        b = idx[s]
                        dx = sep(x[b], xi, period)
                        q = wp.length(dx)
                        if q < dtype(SUPPORT) * h[b]:
                            wb = vol[b] * weight(q, h[b], table)
                            s0 += wb
                            s1 += wb * f[b]
                            if mode == 2:
                                u = vecn()
                                u[0] = dtype(1.0)
                                for k in range(wp.static(dim)):
                                    u[k + 1] = dx[k]
                                M += wb * wp.outer(u, u)
                                r += (wb * f[b]) * u
        cover[i] = s0
        if s0 <= dtype(0.0):
            out[i] = dtype(wp.nan)
            return
        val = s1
        if mode >= 1:
            val = s1 / s0
        if mode == 2:
            # the fit's scale: M[1..d, 1..d] / s0 is the spread of the particles about X (h^2-sized)
            tr = dtype(0.0)
            for k in range(wp.static(dim)):
                tr += M[k + 1, k + 1]
            det = wp.determinant(M)
            scale = s0
            for k in range(wp.static(dim)):
                scale = scale * tr / dtype(dim)
            if wp.abs(det) > dtype(1.0e-6) * wp.abs(scale):
                sol = wp.inverse(M) * r
                val = sol[0]
        out[i] = val

    return gather
