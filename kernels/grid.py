"""Neighbour search: a cell-sorted, modular hash grid and fixed-stride neighbour lists.

Cells of width w (at least the largest search radius) are hashed into a table of
D_x * D_y * D_z buckets by wrapping the integer cell coordinates modulo D on each axis. On a
periodic axis D divides the period exactly, so wrapping *is* the periodic image; on an open axis
it folds far-away cells onto the same bucket, which only adds candidates that the distance test
rejects. Particles are sorted by bucket with a radix sort, so every bucket is one contiguous range
and the particle data can be reordered into that order for coherent memory access.

Particles are grouped by smoothing length into LEVELS levels, h in [h_min 2^l, h_min 2^(l+1))
(the last level takes the rest), and each level has its own grid whose cells are as wide as the
largest search radius R_l of that level. A particle searches every level with the reach
max(R_a, R_l): within a level all R_b <= R_l, so each pair is found, and a fine particle never
scans the wide cells a single coarse particle would force on a one-level grid (in 3D with a
refinement ratio of 2 that is 8x the candidates). The cell widths and the periodic D of every level
are computed on the device from the per-level largest h, so the grids follow a changing h without
a round trip to the host. Keys are (level, bucket), sorted together.

A pair (a, b) is listed when |x_ab| < skin * max(R_a, R_b), R = SUPPORT * h: the relation is
symmetric, so a gather over the list from either side sees the same pairs (needed for exact
conservation), and the skin leaves room for h to grow inside the Newton iteration.
Lists are stored column-major, nbr[k, a], so that neighbouring threads read neighbouring words.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, vec_t

# status flags written by the grid kernels (bit field in status[0])
STATUS_PERIOD_TOO_SMALL = 1
# smoothing-length levels: with the scene's typical h (h_hint), level 0 holds h >= LEVEL_TOP h_hint
# and level l holds h in [LEVEL_TOP h_hint / r^l, LEVEL_TOP h_hint / r^(l-1)), r = LEVEL_RATIO; the
# last level takes everything finer. Every level has a grid of its own, with cells 1 / SUBCELLS of
# the level's largest search radius.
LEVELS = 4
LEVEL_RATIO = 2.0
LEVEL_TOP = 1.5
SUBCELLS = 1


@functools.lru_cache(maxsize=None)
def grid_kernels(dim, dtype, nlev=LEVELS, ratio=LEVEL_RATIO, sub=SUBCELLS):
    vec = vec_t(dim, dtype)
    sep = geometry(dim, dtype).separation
    mod = f"warpsph_grid_{dim}d_{dtype.__name__}_{nlev}_{ratio:.4f}_{sub}".replace(".", "p")
    fsub = float(sub)

    @wp.func
    def level_of(h: dtype, top: dtype):
        # level 0: h >= top; level l: top / ratio^l <= h < top / ratio^(l-1); the last level takes
        # everything below
        lv = int(0)
        t = top
        for _ in range(wp.static(nlev - 1)):
            if h < t:
                lv += 1
                t = t / dtype(ratio)
        return lv

    @wp.kernel(module=mod)
    def levels(h: wp.array(dtype=dtype), top: dtype, lev: wp.array(dtype=wp.int32), hlev: wp.array(dtype=dtype)):
        i = wp.tid()
        lv = level_of(h[i], top)
        lev[i] = lv
        wp.atomic_max(hlev, lv, h[i])

    @wp.kernel(module=mod)
    def setup(hlev: wp.array(dtype=dtype), skin: dtype, period: vec, dalloc: wp.vec3i,
              width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i), status: wp.array(dtype=wp.int32)):
        # one thread per level: cells at least as wide as the level's largest search radius
        lv = wp.tid()
        w = vec()
        d = wp.vec3i(1, 1, 1)
        hl = hlev[lv]
        if hl > dtype(0.0):
            R = dtype(SUPPORT) * hl * skin
            for k in range(wp.static(dim)):
                L = period[k]
                if L > dtype(0.0):
                    if dtype(2.0) * R > L:
                        wp.atomic_or(status, 0, STATUS_PERIOD_TOO_SMALL)
                    nd = wp.clamp(int(wp.floor(dtype(fsub) * L / R)), 1, dalloc[k])
                    d[k] = nd
                    w[k] = L / dtype(nd)
                else:
                    d[k] = dalloc[k]
                    w[k] = R / dtype(fsub)
        else:
            for k in range(wp.static(dim)):
                w[k] = dtype(1.0)
        width[lv] = w
        dims[lv] = d

    @wp.func
    def cell_coords(x: vec, origin: vec, w: vec, d: wp.vec3i):
        c = wp.vec3i(0, 0, 0)
        for k in range(wp.static(dim)):
            ck = int(wp.floor((x[k] - origin[k]) / w[k]))
            m = ck % d[k]
            if m < 0:
                m = m + d[k]
            c[k] = m
        return c

    @wp.func
    def flat(c: wp.vec3i, d: wp.vec3i):
        return c[0] + d[0] * (c[1] + d[1] * c[2])

    @wp.kernel(module=mod)
    def assign(x: wp.array(dtype=vec), origin: vec, lev: wp.array(dtype=wp.int32), width: wp.array(dtype=vec),
               dims: wp.array(dtype=wp.vec3i), table: int, keys: wp.array(dtype=wp.int32),
               idx: wp.array(dtype=wp.int32)):
        i = wp.tid()
        lv = lev[i]
        d = dims[lv]
        keys[i] = lv * table + flat(cell_coords(x[i], origin, width[lv], d), d)
        idx[i] = i

    @wp.kernel(module=mod)
    def ranges(keys: wp.array(dtype=wp.int32), n: int, start: wp.array(dtype=wp.int32),
               end: wp.array(dtype=wp.int32)):
        s = wp.tid()
        k = keys[s]
        if s == 0:
            start[k] = s
        elif keys[s - 1] != k:
            start[k] = s
        if s == n - 1:
            end[k] = s + 1
        elif keys[s + 1] != k:
            end[k] = s + 1

    @wp.kernel(module=mod)
    def clear(keys: wp.array(dtype=wp.int32), start: wp.array(dtype=wp.int32), end: wp.array(dtype=wp.int32)):
        s = wp.tid()
        k = keys[s]
        start[k] = 0
        end[k] = 0

    @wp.kernel(module=mod)
    def identity_index(idx: wp.array(dtype=wp.int32)):
        s = wp.tid()
        idx[s] = s

    @wp.func
    def span(c: int, reach: dtype, w: dtype, d: int):
        # first cell and number of cells within `reach` of a point in cell c on one axis; the
        # whole axis (once) when the stencil would wrap onto itself
        K = int(wp.ceil(reach / w))
        first = int(0)
        num = d
        if 2 * K + 1 < d:
            first = c - K
            num = 2 * K + 1
        return wp.vec2i(first, num)

    @wp.kernel(module=mod)
    def build(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), skin: dtype, period: vec, origin: vec,
              hlev: wp.array(dtype=dtype), width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i), table: int,
              start: wp.array(dtype=wp.int32), end: wp.array(dtype=wp.int32), idx: wp.array(dtype=wp.int32),
              kmax: int, nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32),
              maxcount: wp.array(dtype=wp.int32)):
        a = wp.tid()
        xa = x[a]
        Ra = dtype(SUPPORT) * h[a] * skin
        cnt = int(0)
        for lv in range(wp.static(nlev)):
            hl = hlev[lv]
            if hl > dtype(0.0):
                # every b of this level has R_b <= R_l: searching max(R_a, R_l) finds each pair
                # with |x_ab| < max(R_a, R_b)
                reach = wp.max(Ra, dtype(SUPPORT) * hl * skin)
                d = dims[lv]
                w = width[lv]
                ca = cell_coords(xa, origin, w, d)
                s0 = wp.vec2i(0, 1)
                s1 = wp.vec2i(0, 1)
                s2 = wp.vec2i(0, 1)
                s0 = span(ca[0], reach, w[0], d[0])
                if wp.static(dim > 1):
                    s1 = span(ca[1], reach, w[1], d[1])
                if wp.static(dim > 2):
                    s2 = span(ca[2], reach, w[2], d[2])
                for o2 in range(s2[1]):
                    c2 = (s2[0] + o2 + d[2]) % d[2]
                    for o1 in range(s1[1]):
                        c1 = (s1[0] + o1 + d[1]) % d[1]
                        for o0 in range(s0[1]):
                            c0 = (s0[0] + o0 + d[0]) % d[0]
                            cell = lv * table + flat(wp.vec3i(c0, c1, c2), d)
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

    @wp.kernel(module=mod)
    def prune(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), period: vec, nbr: wp.array2d(dtype=wp.int32),
              count: wp.array(dtype=wp.int32)):
        # keep only the pairs inside the kernel support, |x_ab| < SUPPORT max(h_a, h_b), in list
        # order (in place: each thread compacts its own column); valid until h or x change
        a = wp.tid()
        xa = x[a]
        Ra = dtype(SUPPORT) * h[a]
        cnt = int(0)
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, x[b], period)
            R = wp.max(Ra, dtype(SUPPORT) * h[b])
            if wp.dot(dx, dx) < R * R:
                nbr[cnt, a] = b
                cnt += 1
        count[a] = cnt

    @wp.kernel(module=mod)
    def brute_force_count(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), skin: dtype, period: vec, n: int,
                          count: wp.array(dtype=wp.int32)):
        # O(N^2) reference, used only by the tests
        a = wp.tid()
        xa = x[a]
        Ra = dtype(SUPPORT) * h[a] * skin
        cnt = int(0)
        for b in range(n):
            if b != a:
                dx = sep(xa, x[b], period)
                R = wp.max(Ra, dtype(SUPPORT) * h[b] * skin)
                if wp.dot(dx, dx) < R * R:
                    cnt += 1
        count[a] = cnt

    return SimpleNamespace(levels=levels, setup=setup, assign=assign, ranges=ranges, clear=clear, build=build, prune=prune,
                           identity_index=identity_index, brute_force_count=brute_force_count)


@functools.lru_cache(maxsize=None)
def permute_kernel(dtype):
    """Gather dst[s] = src[idx[s]] for one array dtype (reordering particle data by cell)."""

    @wp.kernel(module=f"warpsph_permute_{wp.types.type_repr(dtype).replace(' ', '')}")
    def permute(src: wp.array(dtype=dtype), idx: wp.array(dtype=wp.int32), dst: wp.array(dtype=dtype)):
        s = wp.tid()
        dst[s] = src[idx[s]]

    return permute
