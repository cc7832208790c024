"""Open boundaries: a supersonic inlet that emits particles and outlets that remove them.

Inlet (on the low side of axis 0, at x = x_in): inlet particles (tag 4) hold the inflow state
frozen and move with its velocity; one that crosses x_in becomes fluid. When the buffer's upstream
end has moved in by at least one spacing, new layers of the inlet lattice are appended behind it.
Outlets (per axis, low and/or high side): a fluid particle that crosses an outlet plane freezes
(tag 3: keeps its state and velocity, so the fluid next to the outlet still sees a full kernel);
frozen particles farther than a removal distance beyond the plane are removed, and the arrays are
compacted with a prefix sum over keep flags.
All of it runs on the device; the host reads two numbers per pass (the buffer end and the count).
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import module_name, vec_t
from .layout import BUFFER as TAG_BUFFER, DRIVEN as TAG_DRIVEN, FLUID as TAG_FLUID, INLET as TAG_INLET, T



@functools.lru_cache(maxsize=None)
def open_kernels(dim, dtype):
    vec = vec_t(dim, dtype)
    mod = module_name(f"warpsph_open_{dim}d_{dtype.__name__}")

    @wp.kernel(module=mod)
    def convert(x: wp.array(dtype=vec), x_in: dtype, out_lo: vec, out_hi: vec, tag: wp.array(dtype=wp.int32)):
        i = wp.tid()
        t = tag[i]
        xi = x[i]
        if t == TAG_INLET:
            if xi[0] >= x_in:
                tag[i] = TAG_FLUID
        elif t == TAG_FLUID:
            for k in range(wp.static(dim)):
                if xi[k] < out_lo[k] or xi[k] > out_hi[k]:
                    tag[i] = TAG_BUFFER

    @wp.kernel(module=mod)
    def driven_convert(x: wp.array(dtype=vec), lo: vec, hi: vec, m: wp.array(dtype=dtype),
                       rho: wp.array(dtype=dtype), tag: wp.array(dtype=wp.int32), vol: wp.array(dtype=dtype)):
        # driven boundary layers around the fluid's box: crossing the box's surface swaps the role
        i = wp.tid()
        t = tag[i]
        if t != TAG_FLUID and t != TAG_DRIVEN:
            return
        xi = x[i]
        inside = True
        for k in range(wp.static(dim)):
            if xi[k] < lo[k] or xi[k] > hi[k]:
                inside = False
        if t == TAG_DRIVEN and inside:
            tag[i] = TAG_FLUID
        elif t == TAG_FLUID and not inside:
            tag[i] = TAG_DRIVEN
            vol[i] = m[i] / rho[i]  # the driven state then sets m = rho vol

    @wp.kernel(module=mod)
    def drive_moving_shock(x: wp.array(dtype=vec), tag: wp.array(dtype=wp.int32), vol: wp.array(dtype=dtype),
                           clock: wp.array(dtype=wp.float64), normal: wp.vec3d, offset: wp.float64,
                           speed: wp.float64, rho_b: dtype, v_b: vec, e_b: dtype, rho_a: dtype, v_a: vec,
                           e_a: dtype, void_lo: vec, void_hi: vec, has_void: int,
                           v: wp.array(dtype=vec), e: wp.array(dtype=dtype), rho: wp.array(dtype=dtype),
                           m: wp.array(dtype=dtype)):
        # the driven particles' state about a planar shock moving at constant speed: behind it (n . x < offset +
        # speed t) the state b, ahead of it the state a (warpsph.boundaries.MovingShock); m = rho vol
        i = wp.tid()
        if tag[i] != TAG_DRIVEN:
            return
        xi = x[i]
        if has_void != 0:
            inside = True
            for k in range(wp.static(dim)):
                if xi[k] < void_lo[k] or xi[k] > void_hi[k]:
                    inside = False
            if inside:
                # a layer particle that drifted into a body until the next refill: the state behind the shock,
                # no mass, so it adds nothing to the sums of the fluid beside the body
                rho[i] = rho_b
                v[i] = v_b
                e[i] = e_b
                m[i] = dtype(0.0)
                return
        nx = wp.float64(0.0)
        for k in range(wp.static(dim)):
            nx += normal[k] * wp.float64(xi[k])
        if nx < offset + speed * clock[T]:
            rho[i] = rho_b
            v[i] = v_b
            e[i] = e_b
        else:
            rho[i] = rho_a
            v[i] = v_a
            e[i] = e_a
        m[i] = rho[i] * vol[i]

    @wp.kernel(module=mod)
    def keep_untagged(tag: wp.array(dtype=wp.int32), drop: int, keep: wp.array(dtype=wp.int32)):
        i = wp.tid()
        k_ = int(1)
        if tag[i] == drop:
            k_ = 0
        keep[i] = k_

    @wp.kernel(module=mod)
    def keep_flags(x: wp.array(dtype=vec), tag: wp.array(dtype=wp.int32), rm_lo: vec, rm_hi: vec,
                   keep: wp.array(dtype=wp.int32)):
        i = wp.tid()
        k_ = int(1)
        if tag[i] == TAG_BUFFER:
            xi = x[i]
            for k in range(wp.static(dim)):
                if xi[k] < rm_lo[k] or xi[k] > rm_hi[k]:
                    k_ = 0
        keep[i] = k_

    @wp.kernel(module=mod)
    def compact_index(keep: wp.array(dtype=wp.int32), scan: wp.array(dtype=wp.int32), idx: wp.array(dtype=wp.int32)):
        i = wp.tid()
        if keep[i] != 0:
            idx[scan[i]] = i

    @wp.kernel(module=mod)
    def count_kept(keep: wp.array(dtype=wp.int32), scan: wp.array(dtype=wp.int32), n: int,
                   out: wp.array(dtype=wp.int32)):
        out[0] = scan[n - 1] + keep[n - 1]

    @wp.kernel(module=mod)
    def inlet_tail(x: wp.array(dtype=vec), tag: wp.array(dtype=wp.int32), tail: wp.array(dtype=dtype)):
        i = wp.tid()
        if tag[i] == TAG_INLET:
            wp.atomic_min(tail, 0, x[i][0])

    @wp.kernel(module=mod)
    def emit(start: int, per_layer: int, x_first: dtype, dx: dtype, layer_pos: wp.array(dtype=vec), v_in: vec,
             e_in: dtype, rho_in: dtype, layer_vol: wp.array(dtype=dtype), layer_h: wp.array(dtype=dtype),
             alpha_in: dtype, id0: wp.int64,
             x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype),
             rho: wp.array(dtype=dtype), m: wp.array(dtype=dtype), h: wp.array(dtype=dtype),
             alpha: wp.array(dtype=dtype), tag: wp.array(dtype=wp.int32), ids: wp.array(dtype=wp.int64),
             div_v: wp.array(dtype=dtype)):
        j = wp.tid()
        layer = j // per_layer
        q = j - layer * per_layer
        i = start + j
        pos = layer_pos[q]
        pos[0] = x_first - dtype(layer) * dx + pos[0]  # the template's x is an offset within its layer
        x[i] = pos
        v[i] = v_in
        e[i] = e_in
        rho[i] = rho_in
        m[i] = rho_in * layer_vol[q]
        h[i] = layer_h[q]
        alpha[i] = alpha_in
        tag[i] = TAG_INLET
        ids[i] = id0 + wp.int64(j)
        div_v[i] = dtype(0.0)

    return SimpleNamespace(convert=convert, driven_convert=driven_convert, drive_moving_shock=drive_moving_shock,
                           keep_untagged=keep_untagged,
                           keep_flags=keep_flags, compact_index=compact_index,
                           count_kept=count_kept, inlet_tail=inlet_tail, emit=emit)
