"""Shock-limited particle shifting (Villodi & Ramachandran, eq. 4-6): a shifting velocity from the gradient of
the kernel sum, none where the widened shock indicator exceeds its threshold, applied to the positions after a
step (warpsph.features.adaptivity runs it with `shift`)."""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, inflection_q, module_name, sph_kernel, vec_t
from .layout import DT, FLUID


@functools.lru_cache(maxsize=None)
def shift_kernels(dim, dtype, kernel="cubic"):
    sep = geometry(dim, dtype).separation
    K = sph_kernel(kernel, dim, dtype)
    q_inf = inflection_q(kernel, dim)      # delta x = q_inf h (paper eq. 6)
    r_over_dx = SUPPORT / q_inf            # R / delta x
    vec = vec_t(dim, dtype)
    mod = module_name(f"warpsph_shift_{dim}d_{dtype.__name__}_{kernel}")

    @wp.kernel(module=mod)
    def shift_velocity(x: wp.array(dtype=vec), v: wp.array(dtype=vec), m: wp.array(dtype=dtype),
                       rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype), tag: wp.array(dtype=wp.int32),
                       shock: wp.array(dtype=dtype), threshold: dtype, nbr: wp.array2d(dtype=wp.int32),
                       count: wp.array(dtype=wp.int32), period: vec, du: wp.array(dtype=vec)):
        """Shock-limited shifting velocity (paper eq. 4-6): none where the widened shock indicator
        exceeds the threshold, else c_f (R/dx)^3 R gradC, capped at |c_f| (R/dx) / 2, times 1/2."""
        a = wp.tid()
        du[a] = vec()
        if tag[a] != FLUID or shock[a] > threshold:
            return
        ha = h[a]
        R = dtype(SUPPORT) * ha
        w_dx = K.W(dtype(q_inf) * ha, ha)
        g = vec()
        cf = dtype(0.0)
        xa = x[a]
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, x[b], period)
            r = wp.length(dx)
            if r < R and r > dtype(0.0):
                w = K.W(r, ha)
                q4 = w / w_dx
                q4 = q4 * q4 * q4 * q4
                g += (dtype(1.0) + dtype(0.2) * q4) * (m[b] / rho[b]) * K.dWdr(r, ha) * dx / r
                if tag[b] == FLUID:
                    cf = wp.max(cf, wp.abs(wp.dot(v[b] - v[a], dx)) / r)
        cf = -cf
        s_ = dtype(r_over_dx * r_over_dx * r_over_dx) * R * g
        cap = dtype(0.5 * r_over_dx)
        ls = wp.length(s_)
        if ls < cap:
            du[a] = dtype(0.5) * cf * s_
        elif ls > dtype(0.0):
            du[a] = dtype(0.5) * cf * cap * s_ / ls

    @wp.kernel(module=mod)
    def shift_apply(clock: wp.array(dtype=wp.float64), du: wp.array(dtype=vec), lo: vec, period: vec,
                    x: wp.array(dtype=vec)):
        i = wp.tid()
        dt = dtype(clock[DT])
        if dt == dtype(0.0):
            return
        xi = x[i] + dt * du[i]
        for k in range(wp.static(dim)):
            L = period[k]
            if L > dtype(0.0):
                xi[k] = xi[k] - L * wp.floor((xi[k] - lo[k]) / L)
        x[i] = xi

    return SimpleNamespace(shift_velocity=shift_velocity, shift_apply=shift_apply)
