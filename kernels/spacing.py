"""The reference spacing of adaptive resolution (Villodi & Ramachandran, eq. 1-3), which kernels/adapt.py splits
and merges to.

The shock indicator of a fluid particle is s_i = div_v_i / min_j div_v_j where the divergence is negative (0
elsewhere), widened to the largest value among its neighbours; a compression slower than 1e-3 c / h counts as
none. ds = ds_min where the widened indicator exceeds the threshold, inside a refine box or within
`body_distance` of a wall, ds_max elsewhere; then a few grading passes take
ds_a = min(ds_a, C_r min_b ds_b), so ds grows by C_r per neighbour ring away from refined zones.
V_ref = ds^d.

Neighbours count within the pair's kernel support, SUPPORT max(h_a, h_b), not the list's radius, so the
pass gives one answer on any lists that cover the support (the last evaluation's, or lists built afresh).
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, module_name, vec_t
from .layout import FLUID
from .walls import geometry_query


@functools.lru_cache(maxsize=None)
def spacing_kernels(dim, dtype):
    sep = geometry(dim, dtype).separation
    vec = vec_t(dim, dtype)
    query = geometry_query(dim, dtype)
    mod = module_name(f"warpsph_spacing_{dim}d_{dtype.__name__}")

    @wp.func
    def within(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), period: vec, a: int, b: int):
        """b lies inside the pair's kernel support, SUPPORT max(h_a, h_b), of a."""
        dx = sep(x[a], x[b], period)
        R = dtype(SUPPORT) * wp.max(h[a], h[b])
        return wp.dot(dx, dx) < R * R

    @wp.kernel(module=mod)
    def min_div(div_v: wp.array(dtype=dtype), tag: wp.array(dtype=wp.int32), out: wp.array(dtype=dtype)):
        i = wp.tid()
        if tag[i] == FLUID:
            wp.atomic_min(out, 0, div_v[i])

    @wp.kernel(module=mod)
    def indicator(div_v: wp.array(dtype=dtype), tag: wp.array(dtype=wp.int32), dmin: wp.array(dtype=dtype),
                  h: wp.array(dtype=dtype), cs: wp.array(dtype=dtype), floor: dtype, x: wp.array(dtype=vec),
                  period: vec, nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32),
                  shock: wp.array(dtype=dtype)):
        # compression slower than `floor` times the sound-crossing rate c / h is not a shock (so
        # round-off in a uniform flow never refines); widened over the neighbours within the pair's kernel
        # support (not the list's radius: the pass gives the same answer on any lists that cover the support)
        a = wp.tid()
        dm = dmin[0]
        s = dtype(0.0)
        if dm < dtype(0.0):
            if tag[a] == FLUID and div_v[a] * h[a] < -floor * cs[a]:
                s = div_v[a] / dm
            for k in range(count[a]):
                b = nbr[k, a]
                # the cheap tests first: only a compressed neighbour of a larger indicator (div_v[b] / dm > s,
                # dm < 0) can raise s
                db = div_v[b]
                if db < s * dm and tag[b] == FLUID and db * h[b] < -floor * cs[b]:
                    if within(x, h, period, a, b):
                        s = db / dm
        shock[a] = s

    @wp.kernel(module=mod)
    def target(x: wp.array(dtype=vec), tag: wp.array(dtype=wp.int32), shock: wp.array(dtype=dtype),
               ds_min: dtype, ds_max: dtype, threshold: dtype, use_shock: int, body_distance: dtype,
               near_lo: vec, near_hi: vec, seg: wp.array(dtype=wp.vec4d), nseg: int, mesh: wp.uint64,
               boxes: wp.array(dtype=vec), nbox: int,
               ds: wp.array(dtype=dtype)):
        a = wp.tid()
        if tag[a] != FLUID:
            return
        d = ds_max
        if use_shock != 0 and shock[a] > threshold:
            d = ds_min
        xa = x[a]
        for j in range(nbox):
            lo = boxes[2 * j]
            hi = boxes[2 * j + 1]
            inside = True
            for k in range(wp.static(dim)):
                if xa[k] < lo[k] or xa[k] > hi[k]:
                    inside = False
            if inside:
                d = ds_min
        if body_distance > dtype(0.0) and d > ds_min:
            # only inside the walls' bounding box widened by body_distance (near_lo, near_hi) can a wall be nearer
            near = True
            for k in range(wp.static(dim)):
                if xa[k] < near_lo[k] or xa[k] > near_hi[k]:
                    near = False
            if near:
                r = query(xa, seg, nseg, mesh, body_distance)
                if r[0] < body_distance:
                    d = ds_min
        ds[a] = d

    @wp.kernel(module=mod)
    def grade(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), tag: wp.array(dtype=wp.int32),
              nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32), period: vec, c_r: dtype,
              ds_in: wp.array(dtype=dtype), ds_out: wp.array(dtype=dtype)):
        # ds grows by c_r per particle layer away from a refined zone: after layers of widths
        # ds_0, c_r ds_0, ... the distance covered is d = ds_0 (c_r^k - 1) / (c_r - 1), so
        # ds(d) = ds_0 + (c_r - 1) d. One pass relaxes this along every listed pair; repeated
        # passes give the distance transform over chains of neighbours (pairs within their kernel support).
        a = wp.tid()
        d = ds_in[a]
        if tag[a] == FLUID:
            xa = x[a]
            ha = h[a]
            g = c_r - dtype(1.0)
            for k in range(count[a]):
                b = nbr[k, a]
                # only a neighbour of smaller spacing can lower d (g r >= 0): most pairs stop at that test
                if ds_in[b] < d and tag[b] == FLUID:
                    dxab = sep(xa, x[b], period)
                    r2 = wp.dot(dxab, dxab)
                    R = dtype(SUPPORT) * wp.max(ha, h[b])
                    if r2 < R * R:
                        d = wp.min(d, ds_in[b] + g * wp.sqrt(r2))
        ds_out[a] = d

    return SimpleNamespace(within=within, min_div=min_div, indicator=indicator, target=target, grade=grade)
