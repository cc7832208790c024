"""Neighbour search: a cell-sorted, modular hash grid and fixed-stride neighbour lists.

Cells of width w (on CUDA the largest search radius R, a query scanning the 3 cells per axis around its own:
`build_plain`, or R / sub where h spreads over more than a factor 2: kernels/grid_fine.py; on the CPU R / sub
with sub = 2 or more, scanned by kernels/grid_half.py) are hashed into a table of
D_x * D_y * D_z buckets by wrapping the integer cell coordinates modulo D on each axis. On a
periodic axis D divides the period exactly, so wrapping *is* the periodic image; on an open axis
it folds far-away cells onto the same bucket, which only adds candidates that the distance test
rejects. Particles are sorted by bucket with a radix sort, so every bucket is one contiguous range
and the particle data can be reordered into that order for coherent memory access.

The cell width and the periodic D are computed on the device from the largest smoothing length,
so the grid follows a changing h without a round trip to the host.

A pair (a, b) is listed when |x_ab| < skin * max(R_a, R_b), R = SUPPORT * h: the relation is
symmetric, so a gather over the list from either side sees the same pairs (needed for exact
conservation), and the skin leaves room for h to grow inside the Newton iteration.
Lists are indexed nbr[k, a]: stored column-major on CUDA, so that neighbouring threads read neighbouring words,
and row-major on the CPU (warpsph/neighbors.py).
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, module_name, vec_t

# status flags written by the grid kernels (bit field in status[0])
STATUS_PERIOD_TOO_SMALL = 1
SUB_CPU = 2  # cells per search radius along each axis on the CPU (fewer candidates)
SUB_CUDA = 1  # on CUDA (measured: half-radius cells were slower there, 3.2 against 2.3 ms at 4M in 2D)
# where h spreads over more than a factor 2, the cells shrink with hmax / hmin down to R / SUB_CAP[dim] (a wake's
# few large kernels no longer widen every cell, nor a body's fine ghosts fill 27 wide cells); see NeighborSearch
SUB_CAP = {1: 16, 2: 6, 3: 4}
# CUDA's gather (kernels/grid_fine.py) narrows its cells to R / 2 at most in 3D, R / 6 in 2D (measured on an H100,
# docs/decisions/gather-cells.md): the sphere's list build took 36.4 ms on cells of R, 24.9 at R / 2, 25.3 at R / 3
# and R / 4, 29.2 at R / 6; the adaptive cylinder's 1.04 ms on cells of R, 0.35 with up to R / 6; the adaptive
# double Mach reflection's 0.19 on cells of R, 0.28 on R / 2 (its mild spread: 1 % of its step). 1D: not measured
SUB_CAP_GATHER = {1: 1, 2: 6, 3: 2}


@functools.lru_cache(maxsize=None)
def grid_kernels(dim, dtype):
    vec = vec_t(dim, dtype)
    sep = geometry(dim, dtype).separation
    mod = module_name(f"warpsph_grid_{dim}d_{dtype.__name__}")

    @wp.kernel(module=mod)
    def h_range(h: wp.array(dtype=dtype), n: int, stride: int, out: wp.array(dtype=dtype)):
        # out = (largest h, smallest h); out[1] starts above every h. Each thread reduces the h of every
        # stride-th particle (the launch's size; neighbouring threads read neighbouring words) before
        # its one atomic: one atomic per particle on two addresses serialised the pass where h varies (0.34 ms
        # at 3e5 particles on an H100). A max and a min do not depend on the order: the same result
        i = wp.tid()
        hi = h[i]
        lo = h[i]
        j = i + stride
        while j < n:
            hi = wp.max(hi, h[j])
            lo = wp.min(lo, h[j])
            j += stride
        wp.atomic_max(out, 0, hi)
        wp.atomic_min(out, 1, lo)

    @wp.kernel(module=mod)
    def bucket_h(keys: wp.array(dtype=wp.int32), h: wp.array(dtype=dtype), hcell: wp.array(dtype=wp.float32)):
        # the largest h in each bucket (before the sort: keys[i] is particle i's bucket), in float32 whatever the
        # precision: the query's test widens it by 1e-4, far more than the rounding
        i = wp.tid()
        wp.atomic_max(hcell, keys[i], wp.float32(h[i]))

    @wp.kernel(module=mod)
    def setup(hrange: wp.array(dtype=dtype), skin: dtype, period: vec, dalloc: wp.vec3i,
              width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i), status: wp.array(dtype=wp.int32),
              rmax: wp.array(dtype=dtype), sub_base: int, sub_cap: int, subs: wp.array(dtype=wp.int32)):
        # cells of width R / sub (at least): a query scans 2 sub + 1 cells per axis. sub is sub_base while
        # the smallest h is within a factor 2 of the largest (hrange = (largest, smallest)); with a wider spread
        # (a near-vacuum wake beside a compressed shock layer) it grows with hmax / hmin up to sub_cap, so that
        # the cells follow the small kernels and the buckets' own reach (bucket_h) skips the far cells
        R = dtype(SUPPORT) * hrange[0] * skin
        rmax[0] = R
        sub = sub_base
        if sub_cap > sub_base and hrange[1] > dtype(0.0):
            ratio = hrange[0] / hrange[1]
            sub = wp.clamp(int(wp.ceil(dtype(sub_base) * dtype(0.5) * ratio)), sub_base, sub_cap)
        subs[0] = sub
        w = vec()
        d = wp.vec3i(1, 1, 1)
        for k in range(wp.static(dim)):
            L = period[k]
            if L > dtype(0.0):
                if dtype(2.0) * R > L:
                    wp.atomic_or(status, 0, STATUS_PERIOD_TOO_SMALL)
                nd = wp.clamp(int(wp.floor(dtype(sub) * L / R)), 1, dalloc[k])
                d[k] = nd
                w[k] = L / dtype(nd)
            else:
                d[k] = dalloc[k]
                w[k] = R / dtype(sub)
        width[0] = w
        dims[0] = d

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
    def assign(x: wp.array(dtype=vec), origin: vec, width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i),
               keys: wp.array(dtype=wp.int32), idx: wp.array(dtype=wp.int32)):
        i = wp.tid()
        d = dims[0]
        keys[i] = flat(cell_coords(x[i], origin, width[0], d), d)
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
    def identity_index(idx: wp.array(dtype=wp.int32)):
        s = wp.tid()
        idx[s] = s

    @wp.kernel(module=mod)
    def build_plain(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), skin: dtype, period: vec, origin: vec,
              width: wp.array(dtype=vec), dims: wp.array(dtype=wp.vec3i),
              start: wp.array(dtype=wp.int32), end: wp.array(dtype=wp.int32), idx: wp.array(dtype=wp.int32),
              kmax: int, nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32),
              maxcount: wp.array(dtype=wp.int32), subs: wp.array(dtype=wp.int32), stale: wp.array(dtype=wp.int32)):
        # cells of the full search radius, 3 per axis (the CUDA path: fewer, fuller cells ran faster); where
        # the cells were narrowed for a spread of h (subs > 1), kernels/grid_fine.py lists instead; lists still
        # valid (stale 0: list reuse, kernels/grid_reuse.py) are kept
        if subs[0] > 1 or stale[0] == 0:
            return
        a = wp.tid()
        xa = x[a]
        d = dims[0]
        ca = cell_coords(xa, origin, width[0], d)
        Ra = dtype(SUPPORT) * h[a] * skin
        # per axis: 3 neighbouring cells, or every cell when the axis has fewer than 3
        n0 = wp.min(3, d[0])
        n1 = wp.min(3, d[1])
        n2 = wp.min(3, d[2])
        cnt = int(0)
        # written out, not through helper functions: the helper-function form measured slower
        # on an H100 (3D list build 15.9 -> 18.0 ms at 4M particles, alternating runs)
        for o2 in range(n2):
            c2 = o2
            if d[2] >= 3:
                c2 = (ca[2] + o2 - 1 + d[2]) % d[2]
            for o1 in range(n1):
                c1 = o1
                if d[1] >= 3:
                    c1 = (ca[1] + o1 - 1 + d[1]) % d[1]
                for o0 in range(n0):
                    c0 = o0
                    if d[0] >= 3:
                        c0 = (ca[0] + o0 - 1 + d[0]) % d[0]
                    cell = flat(wp.vec3i(c0, c1, c2), d)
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

    return SimpleNamespace(h_range=h_range, bucket_h=bucket_h, setup=setup, assign=assign, ranges=ranges,
                           build_plain=build_plain, prune=prune, identity_index=identity_index,
                           brute_force_count=brute_force_count, cell_coords=cell_coords, flat=flat)


@functools.lru_cache(maxsize=None)
def _reorder_kernels(dtype):
    """The reorder's kernels of one array dtype, defined together: one module, built once (a kernel added to a
    module after it was loaded would have it built again)."""
    mod = module_name(f"warpsph_permute_{wp.types.type_repr(dtype).replace(' ', '')}")

    @wp.kernel(module=mod)
    def permute(src: wp.array(dtype=dtype), idx: wp.array(dtype=wp.int32), dst: wp.array(dtype=dtype)):
        s = wp.tid()
        dst[s] = src[idx[s]]

    @wp.kernel(module=mod)
    def put_back(src: wp.array(dtype=dtype), n: int, zero: dtype, dst: wp.array(dtype=dtype)):
        s = wp.tid()
        if s < n:
            dst[s] = src[s]
        else:
            dst[s] = zero

    @wp.kernel(module=mod)
    def copy(src: wp.array(dtype=dtype), dst: wp.array(dtype=dtype)):
        s = wp.tid()
        dst[s] = src[s]

    return permute, put_back, copy


def permute_kernel(dtype):
    """Gather dst[s] = src[idx[s]] for one array dtype (reordering particle data by cell)."""
    return _reorder_kernels(dtype)[0]


def put_back_kernel(dtype):
    """dst[s] = src[s] for the first n slots and `zero` past them (launched over dst's length): a permute's gather
    put back into the field's own array, the slots past the live ones cleared, in one launch."""
    return _reorder_kernels(dtype)[1]


def copy_kernel(dtype):
    """dst[s] = src[s]: a whole-array copy as a kernel, whose recorded launch costs the host less than `wp.copy`
    (the device checkpoint's some twenty copies before every chunk)."""
    return _reorder_kernels(dtype)[2]
