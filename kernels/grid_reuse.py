"""Neighbour lists kept over several evaluations (the solver option list_reuse; warpsph/neighbors.py).

A list built at positions x0 and smoothing lengths h0 lists (a, b) when |x0_ab| < skin SUPPORT max(h0_a, h0_b).
After moves delta = x - x0, a pair it does not list is at least skin SUPPORT max(h0_a, h0_b) - |delta_a - delta_b|
apart, so the list holds every pair the kernels reach while h_a <= reach_a = skin h0_a - M_a / SUPPORT, with M_a
any bound on |delta_a - delta_b| over the particles b that can be in reach of a: those of the cells the list build
would scan around a now (the sort runs every evaluation; cells at least as wide as the search radius over the
number of cells scanned each side, so every particle beyond them is at least skin SUPPORT hmax away: the reach is
held to skin hmax). Two bounds, the smaller taken:
- d_a + D (d = |delta|, D its largest over all particles);
- the farthest corner, from delta_a, of the box that holds the moves of each such cell's particles (`boxes`):
  gas that streams moves its neighbours along with it, so in a supersonic stream this one is the tighter.
b's side is alike (the cells are neighbours both ways), so the lists stay complete for both kernels of a pair and
symmetric. The Newton pass for h stops at the reach as well as at skin h (kernels/density.py). A build is due (the
flag `stale`) once any particle's h comes within the factor `room` of its reach; the list kernels return at once
while it is clear.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, module_name, vec_t
from .grid import grid_kernels
from .grid_half import grid_half_kernels


@functools.lru_cache(maxsize=None)
def reuse_kernels(dim, dtype):
    vec = vec_t(dim, dtype)
    sep = geometry(dim, dtype).separation
    gk = grid_kernels(dim, dtype)
    cell_coords, flat = gk.cell_coords, gk.flat
    stencil_cell = grid_half_kernels(dim, dtype).stencil_cell
    mod = module_name(f"warpsph_grid_reuse_{dim}d_{dtype.__name__}")

    @wp.kernel(module=mod)
    def moves(x: wp.array(dtype=vec), x0: wp.array(dtype=vec), period: vec, origin: vec, width: wp.array(dtype=vec),
              dims: wp.array(dtype=wp.vec3i), delta: wp.array(dtype=vec), d: wp.array(dtype=dtype),
              dmax: wp.array(dtype=dtype), fold: wp.array(dtype=wp.int32)):
        # fold: some particle lies past the table on an open axis (the table then folds far cells onto near buckets)
        a = wp.tid()
        xa = x[a]
        dx = sep(xa, x0[a], period)
        delta[a] = dx
        da = wp.sqrt(wp.dot(dx, dx))
        d[a] = da
        wp.atomic_max(dmax, 0, da)
        w = width[0]
        dd = dims[0]
        for k in range(wp.static(dim)):
            if period[k] == dtype(0.0):
                cu = int(wp.floor((xa[k] - origin[k]) / w[k]))
                if cu < 0 or cu >= dd[k]:
                    wp.atomic_max(fold, 0, 1)

    @wp.kernel(module=mod)
    def boxes(keys: wp.array(dtype=wp.int32), idx: wp.array(dtype=wp.int32), n: int, delta: wp.array(dtype=vec),
              lo: wp.array(dtype=vec), hi: wp.array(dtype=vec)):
        # over the sorted positions (keys[s]: the bucket of particle idx[s]); the first of each bucket's run writes
        # its box (the buckets no particle fills are read as empty by their start and end: kernels/grid.py ranges)
        s = wp.tid()
        c = keys[s]
        if s > 0:
            if keys[s - 1] == c:
                return
        m = delta[idx[s]]
        bl = m
        bh = m
        t = s + 1
        while t < n:
            if keys[t] != c:
                break
            m = delta[idx[t]]
            for k in range(wp.static(dim)):
                bl[k] = wp.min(bl[k], m[k])
                bh[k] = wp.max(bh[k], m[k])
            t += 1
        lo[c] = bl
        hi[c] = bh

    @wp.kernel(module=mod)
    def reach(x: wp.array(dtype=vec), origin: vec, width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i),
              subs: wp.array(dtype=wp.int32), h: wp.array(dtype=dtype), h0: wp.array(dtype=dtype),
              delta: wp.array(dtype=vec), d: wp.array(dtype=dtype), dmax: wp.array(dtype=dtype),
              start: wp.array(dtype=wp.int32), end: wp.array(dtype=wp.int32), lo: wp.array(dtype=vec),
              hi: wp.array(dtype=vec), hrange: wp.array(dtype=dtype), period: vec, fold: wp.array(dtype=wp.int32),
              skin: dtype, room: dtype, out: wp.array(dtype=dtype), stale: wp.array(dtype=wp.int32)):
        a = wp.tid()
        dd = dims[0]
        xa = x[a]
        w = width[0]
        ca = cell_coords(xa, origin, w, dd)
        S = subs[0]
        NS = 2 * S + 1
        ma = delta[a]
        # on an open axis, while nothing lies past the table, the stencil's cells past its ends hold no particle
        # near a (the table wraps them onto the far end's buckets): skipped
        edge = wp.vec3i(-NS, -NS, -NS)
        top = wp.vec3i(NS + dd[0], NS + dd[1], NS + dd[2])
        if fold[0] == 0:
            for k in range(wp.static(dim)):
                if period[k] == dtype(0.0) and dd[k] >= NS:
                    edge[k] = S - ca[k]
                    top[k] = dd[k] - ca[k] + S
        far2 = dtype(0.0)
        for o2 in range(wp.min(NS, dd[2])):
            if o2 < edge[2] or o2 >= top[2]:
                continue
            c2 = stencil_cell(ca[2], o2, S, dd[2])
            for o1 in range(wp.min(NS, dd[1])):
                if o1 < edge[1] or o1 >= top[1]:
                    continue
                c1 = stencil_cell(ca[1], o1, S, dd[1])
                for o0 in range(wp.min(NS, dd[0])):
                    if o0 < edge[0] or o0 >= top[0]:
                        continue
                    cell = flat(wp.vec3i(stencil_cell(ca[0], o0, S, dd[0]), c1, c2), dd)
                    if start[cell] < end[cell]:  # a bucket with particles
                        bl = lo[cell]
                        bh = hi[cell]
                        e2 = dtype(0.0)
                        for k in range(wp.static(dim)):
                            e = wp.max(wp.abs(ma[k] - bl[k]), wp.abs(bh[k] - ma[k]))
                            e2 += e * e
                        far2 = wp.max(far2, e2)
        moved = wp.min(d[a] + dmax[0], wp.sqrt(far2))
        # less a part in 1e4 for the roundings of the distances; and no farther than the scanned cells reach (skin
        # times the largest h now: particles beyond them are that far at least)
        r = wp.min(skin * h0[a] - moved / dtype(SUPPORT), skin * hrange[0]) * dtype(0.9999)
        out[a] = r
        if h[a] * room > r:
            wp.atomic_max(stale, 0, 1)

    @wp.kernel(module=mod)
    def commit(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), skin: dtype, stale: wp.array(dtype=wp.int32),
               x0: wp.array(dtype=vec), h0: wp.array(dtype=dtype), out: wp.array(dtype=dtype)):
        # after a build: its positions and h, and the reach of lists built every evaluation (skin h)
        a = wp.tid()
        if stale[0] == 0:
            return
        x0[a] = x[a]
        h0[a] = h[a]
        out[a] = h[a] * skin

    @wp.kernel(module=mod)
    def close(stale: wp.array(dtype=wp.int32), dmax: wp.array(dtype=dtype), builds: wp.array(dtype=wp.int32)):
        builds[1] = builds[1] + 1  # updates
        if stale[0] != 0:
            builds[0] = builds[0] + 1  # builds
        stale[0] = 0
        dmax[0] = dtype(0.0)

    return SimpleNamespace(moves=moves, boxes=boxes, reach=reach, commit=commit, close=close)
