"""The CPU's list build: each pair found once, listed on both sides.

The lists hold every pair with |x_ab| < skin max(R_a, R_b), as kernels/grid.py's `build_plain` does, on cells of
R / sub (skipping the cells no pair can reach across), but a query scans only the forward half of its stencil:
the cells whose offset (q_2, q_1, q_0) from its own is lexicographically positive, and in its own cell only the
particles of higher index. The offset of b's cell seen from a is minus the offset of a's cell seen from b (on an
axis of at least 2 sub + 1 cells the stencil offsets wrap to distinct cells; on a shorter axis, scanned whole,
the offset is the difference of the wrapped cell coordinates), so every pair is met by exactly one of its two
particles, which appends each to the other's list. That halves the distance tests. Warp's CPU backend runs a
kernel on one thread, so the appends to another particle's list do not race; CUDA keeps the gather build.
Entries land in the order the pairs are met, not stencil cell by stencil cell as a gather would list them: the
sums over a list change at round-off only. A rank's halo particles (index n and above) scan as well but have no list of their own.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, module_name, vec_t
from .grid import grid_kernels


@functools.lru_cache(maxsize=None)
def grid_half_kernels(dim, dtype):
    vec = vec_t(dim, dtype)
    sep = geometry(dim, dtype).separation
    gk = grid_kernels(dim, dtype)
    cell_coords, flat = gk.cell_coords, gk.flat
    v3 = wp.types.vector(3, dtype)
    mod = module_name(f"warpsph_grid_half_{dim}d_{dtype.__name__}")

    @wp.func
    def pad3(v: vec, fill: dtype):
        """A dim-vector's entries in a 3-vector (the rest `fill`), so that a stencil loop may index every axis."""
        out = v3(fill, fill, fill)
        for k in range(wp.static(dim)):
            out[k] = v[k]
        return out

    @wp.func
    def unwrapped_cell(xs: v3, os_: v3, ws: v3):
        """The integer cell coordinates of a point before the table wraps them (0 on the axes past dim)."""
        cu = wp.vec3i(0, 0, 0)
        for k in range(wp.static(dim)):
            cu[k] = int(wp.floor((xs[k] - os_[k]) / ws[k]))
        return cu

    @wp.func
    def stencil_cell(ck: int, o: int, S: int, dk: int):
        """Wrapped cell coordinate of stencil offset o - S on an axis of dk cells (every cell, o itself,
        when the axis has fewer than the 2 S + 1 the stencil spans)."""
        c = o
        if dk >= 2 * S + 1:
            c = (ck + o - S + dk) % dk
        return c

    @wp.func
    def stencil_gap(xk: dtype, ok: dtype, wk: dtype, cuk: int, o: int, S: int, dk: int):
        """Distance along one axis from xk to the stencil cell of offset o - S (0 for the own cell,
        and 0 where the axis is scanned whole)."""
        g = dtype(0.0)
        if dk >= 2 * S + 1:
            q = o - S
            if q > 0:
                g = ok + dtype(cuk + q) * wk - xk
            elif q < 0:
                g = xk - (ok + dtype(cuk + q + 1) * wk)
        return g

    @wp.func
    def append(a: int, b: int, n: int, kmax: int, nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32)):
        if a < n:
            c = count[a]
            if c < kmax:
                nbr[c, a] = b
            count[a] = c + 1

    @wp.func
    def scan_half(cell: int, a: int, own: int, xa: vec, Ra: dtype, x: wp.array(dtype=vec), h: wp.array(dtype=dtype),
                  skin: dtype, period: vec, start: wp.array(dtype=wp.int32), end: wp.array(dtype=wp.int32),
                  idx: wp.array(dtype=wp.int32), n: int, kmax: int, nbr: wp.array2d(dtype=wp.int32),
                  count: wp.array(dtype=wp.int32)):
        """Pairs of a with the particles of one bucket (own: only those of higher index), listed both ways."""
        for s in range(start[cell], end[cell]):
            b = idx[s]
            if (own == 0 or b > a) and (a < n or b < n):
                dx = sep(xa, x[b], period)
                R = wp.max(Ra, dtype(SUPPORT) * h[b] * skin)
                if wp.dot(dx, dx) < R * R:
                    append(a, b, n, kmax, nbr, count)
                    append(b, a, n, kmax, nbr, count)
        return 0

    @wp.func
    def offset(ck: int, o: int, S: int, dk: int):
        """The stencil offset of cell o along one axis (the wrapped coordinate difference on an axis scanned whole)."""
        q = o - S
        if dk < 2 * S + 1:
            q = o - ck
        return q

    @wp.kernel(module=mod)
    def build_half(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), skin: dtype, period: vec, origin: vec,
                   width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i), start: wp.array(dtype=wp.int32),
                   end: wp.array(dtype=wp.int32), idx: wp.array(dtype=wp.int32), n: int, kmax: int,
                   rmax: wp.array(dtype=dtype), subs: wp.array(dtype=wp.int32), hcell: wp.array(dtype=wp.float32),
                   nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32), stale: wp.array(dtype=wp.int32)):
        # launched over the n listed particles and the halo after them, one thread, in index order; count starts at 0
        # (zero_count); lists still valid (stale 0: list reuse, kernels/grid_reuse.py) are kept
        if stale[0] == 0:
            return
        a = wp.tid()
        xa = x[a]
        d = dims[0]
        w = width[0]
        xs = pad3(xa, dtype(0.0))
        ws = pad3(w, dtype(1.0))
        os_ = pad3(origin, dtype(0.0))
        cu = unwrapped_cell(xs, os_, ws)
        ca = cell_coords(xa, origin, w, d)
        Ra = dtype(SUPPORT) * h[a] * skin
        Rm = rmax[0] * dtype(1.0001)
        Rm2 = Rm * Rm
        S = subs[0]
        sk = dtype(SUPPORT) * skin
        NS = 2 * S + 1
        n0 = wp.min(NS, d[0])
        n1 = wp.min(NS, d[1])
        n2 = wp.min(NS, d[2])
        for o2 in range(n2):
            q2 = offset(ca[2], o2, S, d[2])
            if q2 < 0:
                continue
            c2 = stencil_cell(ca[2], o2, S, d[2])
            g2 = stencil_gap(xs[2], os_[2], ws[2], cu[2], o2, S, d[2])
            for o1 in range(n1):
                q1 = offset(ca[1], o1, S, d[1])
                if q2 == 0 and q1 < 0:
                    continue
                c1 = stencil_cell(ca[1], o1, S, d[1])
                g1 = stencil_gap(xs[1], os_[1], ws[1], cu[1], o1, S, d[1])
                if g2 * g2 + g1 * g1 > Rm2:
                    continue
                for o0 in range(n0):
                    q0 = offset(ca[0], o0, S, d[0])
                    own = 0
                    if q2 == 0 and q1 == 0:
                        if q0 < 0:
                            continue
                        if q0 == 0:
                            own = 1
                    c0 = stencil_cell(ca[0], o0, S, d[0])
                    g0 = stencil_gap(xs[0], os_[0], ws[0], cu[0], o0, S, d[0])
                    gap2 = g2 * g2 + g1 * g1 + g0 * g0
                    if gap2 > Rm2:
                        continue
                    cell = flat(wp.vec3i(c0, c1, c2), d)
                    Rc = wp.max(Ra, sk * dtype(hcell[cell])) * dtype(1.0001)
                    if gap2 > Rc * Rc:
                        continue
                    scan_half(cell, a, own, xa, Ra, x, h, skin, period, start, end, idx, n, kmax, nbr, count)

    @wp.kernel(module=mod)
    def finish(kmax: int, count: wp.array(dtype=wp.int32), maxcount: wp.array(dtype=wp.int32),
               stale: wp.array(dtype=wp.int32)):
        if stale[0] == 0:
            return
        a = wp.tid()
        c = count[a]
        wp.atomic_max(maxcount, 0, c)
        count[a] = wp.min(c, kmax)

    @wp.kernel(module=mod)
    def zero_count(stale: wp.array(dtype=wp.int32), count: wp.array(dtype=wp.int32)):
        if stale[0] != 0:
            count[wp.tid()] = 0

    return SimpleNamespace(build_half=build_half, finish=finish, zero_count=zero_count, stencil_cell=stencil_cell,
                           stencil_gap=stencil_gap, pad3=pad3, unwrapped_cell=unwrapped_cell)
