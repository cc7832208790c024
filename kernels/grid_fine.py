"""CUDA's list build where h spreads: a gather over cells finer than the largest search radius.

`build_plain` (kernels/grid.py) scans the 3 cells per axis of width R = skin * SUPPORT * hmax around a particle.
Where h spreads (a body's fine ghosts and refined wall layer beside coarse gas, a near-vacuum wake), those wide
cells hold many more particles than the small kernels reach: on the sphere (scenes/sphere3d.py, dx = 0.012,
2.7e5 particles at the start, hmax / hmin = 2.2) a ghost tested 11,000 candidates for its 650 neighbours, and
the list build took 45 % of the H100's device time. When hmax / hmin exceeds 2 the grid's setup narrows the cells
to R / sub (sub = ceil(hmax / 2 hmin), at most SUB_CAP_GATHER[dim]: 6 in 2D, 2 in 3D, as measured), and this
gather scans the 2 sub + 1 cells per axis, skipping every cell farther than both its own reach and the largest
reach of the cell's particles (their largest h, kernels/grid.py `bucket_h`): the ghost's candidates fall to 4,200
at R / 2. The pairs are those of `build_plain`, |x_ab| < skin max(R_a, R_b), listed in stencil order, so the lists
stay deterministic. Each thread writes only its own list, as on CUDA it must; on the CPU the same cells are
scanned by kernels/grid_half.py, which halves the distance tests instead.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, module_name, vec_t
from .grid import grid_kernels
from .grid_half import grid_half_kernels


@functools.lru_cache(maxsize=None)
def grid_fine_kernels(dim, dtype):
    vec = vec_t(dim, dtype)
    sep = geometry(dim, dtype).separation
    gk = grid_kernels(dim, dtype)
    gh = grid_half_kernels(dim, dtype)
    cell_coords, flat = gk.cell_coords, gk.flat
    stencil_cell, stencil_gap, pad3, unwrapped_cell = gh.stencil_cell, gh.stencil_gap, gh.pad3, gh.unwrapped_cell
    mod = module_name(f"warpsph_grid_fine_{dim}d_{dtype.__name__}")

    @wp.kernel(module=mod)
    def build_fine(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), skin: dtype, period: vec, origin: vec,
                   width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i), start: wp.array(dtype=wp.int32),
                   end: wp.array(dtype=wp.int32), idx: wp.array(dtype=wp.int32), kmax: int,
                   rmax: wp.array(dtype=dtype), subs: wp.array(dtype=wp.int32), hcell: wp.array(dtype=wp.float32),
                   nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32),
                   maxcount: wp.array(dtype=wp.int32), stale: wp.array(dtype=wp.int32)):
        S = subs[0]
        if S == 1 or stale[0] == 0:
            return  # cells of the full radius: build_plain lists; or the lists are kept (list reuse)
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
        sk = dtype(SUPPORT) * skin
        NS = 2 * S + 1
        n0 = wp.min(NS, d[0])
        n1 = wp.min(NS, d[1])
        n2 = wp.min(NS, d[2])
        cnt = int(0)
        for o2 in range(n2):
            c2 = stencil_cell(ca[2], o2, S, d[2])
            g2 = stencil_gap(xs[2], os_[2], ws[2], cu[2], o2, S, d[2])
            for o1 in range(n1):
                c1 = stencil_cell(ca[1], o1, S, d[1])
                g1 = stencil_gap(xs[1], os_[1], ws[1], cu[1], o1, S, d[1])
                if g2 * g2 + g1 * g1 > Rm2:
                    continue
                for o0 in range(n0):
                    g0 = stencil_gap(xs[0], os_[0], ws[0], cu[0], o0, S, d[0])
                    gap2 = g2 * g2 + g1 * g1 + g0 * g0
                    if gap2 > Rm2:
                        continue
                    cell = flat(wp.vec3i(stencil_cell(ca[0], o0, S, d[0]), c1, c2), d)
                    Rc = wp.max(Ra, sk * dtype(hcell[cell])) * dtype(1.0001)
                    if gap2 > Rc * Rc:
                        continue
                    for s in range(start[cell], end[cell]):
                        b = idx[s]
                        if b != a:
                            dx = sep(xa, x[b], period)
                            R = wp.max(Ra, dtype(SUPPORT) * h[b] * skin)
                            if wp.dot(dx, dx) < R * R:
                                if cnt < kmax:
                                    nbr[cnt, a] = b
                                cnt += 1
        count[a] = wp.min(cnt, kmax)
        wp.atomic_max(maxcount, 0, cnt)

    return SimpleNamespace(build_fine=build_fine)
