"""Smoothing length from number density (Hopkins 2013) and summation density.

Each pass evaluates, for every particle not yet converged, the number density
n_a = sum_b W(x_ab, h_a) (self included), its derivative dn/dh and rho_a = sum_b m_b W(x_ab, h_a)
at the current h_a, then takes one Newton step on F(h) = n(h) (h / eta)^d - 1 = 0, limited to a
factor [0.8, 1.25] per step and to the range covered by the neighbour list. A particle whose step
is below tol * h keeps its h and is flagged converged after taking that last step, with rho and n carried to the new h by their h-derivatives
(error O(dh^2)), so h never lags the flow by the tolerance (that lag made the time integration
first order).
On the final pass h is left alone and particles still not converged are counted.
With `gvol`, ghost particles (walls) count in n by their volume relative to the particle's own,
V_g / V_a with V_a = (h_a / eta)^d at the start of the evaluation, instead of one each: the ghost
lattice is finer than the fluid's (ghost_refine), and counted one each its ghosts shrank the first
fluid layer's h to about 0.76 of the interior's.

`envelope` (solver option h_envelope = s > 0) then raises h to an upper Lipschitz envelope over the fluid
neighbours, h_a = max(h_a, max_b (h_b - s |x_ab|)), one neighbour ring per pass, never past the list's reach
(skin times h at the start of the evaluation), and `rho_at_h` sums the density again at that h. Across a jump in
particle mass (a split front, a refined band's edge) h from the number density halves within a kernel width; the
fine side's kernels then sample the coarse particles too sparsely, and the interface pulls on the fine side with
a net force of 5 % of p (1D 2:1 jump at rest). With s = 0.1 the coarse h reaches some ten fine spacings into the
fine side, and that force falls below 0.1 % of p (docs/decisions/h-envelope.md).
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, module_name, sph_kernel, vec_t
from .layout import FLUID, GHOST, T, T_TARGET


@functools.lru_cache(maxsize=None)
def density_kernels(dim, dtype, kernel, fast_math=False):
    K = sph_kernel(kernel, dim, dtype)
    sep = geometry(dim, dtype).separation
    vec = vec_t(dim, dtype)
    mod = module_name(f"warpsph_density_{dim}d_{dtype.__name__}_{kernel}", fast_math)

    @wp.kernel(module=mod)
    def newton(x: wp.array(dtype=vec), m: wp.array(dtype=dtype), nbr: wp.array2d(dtype=wp.int32),
               count: wp.array(dtype=wp.int32), period: vec, eta: dtype, hlim: wp.array(dtype=dtype),
               skin: dtype, tol: dtype, final: int, clock: wp.array(dtype=wp.float64), hcap: dtype,
               ncap: wp.array(dtype=wp.int32), gvol: int, tag: wp.array(dtype=wp.int32), vol: wp.array(dtype=dtype),
               h: wp.array(dtype=dtype), rho: wp.array(dtype=dtype), numden: wp.array(dtype=dtype),
               conv: wp.array(dtype=wp.int32), nfail: wp.array(dtype=wp.int32)):
        a = wp.tid()
        if conv[a] != 0:
            return
        if clock[T] >= clock[T_TARGET]:
            # the run sits on its output time (a no-op step of a chunk): touch nothing
            conv[a] = 1
            return
        xa = x[a]
        ha = h[a]
        R = dtype(SUPPORT) * ha
        w0 = K.W(dtype(0.0), ha)
        n = w0
        dn = K.dWdh(dtype(0.0), ha)
        r = m[a] * w0
        dr = m[a] * dn
        # gvol: a ghost counts in the number density by its volume relative to a's (a ghost lattice
        # finer than the fluid's then does not shrink the first fluid layer's h)
        inv_va = dtype(0.0)
        if gvol != 0:
            # a's volume from its h at the start of the evaluation (fixed over the Newton passes)
            inv_va = dtype(1.0) / K.hpow(hlim[a] / eta)
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, x[b], period)
            r2 = wp.dot(dx, dx)
            if r2 < R * R:
                rr = wp.sqrt(r2)
                w = K.W(rr, ha)
                dw = K.dWdh(rr, ha)
                cw = dtype(1.0)
                if gvol != 0:
                    if tag[b] == GHOST:
                        cw = vol[b] * inv_va
                n += cw * w
                dn += cw * dw
                r += m[b] * w
                dr += m[b] * dw
        rho[a] = r
        numden[a] = n
        hd = K.hpow(ha / eta)
        F = n * hd - dtype(1.0)
        Fp = dn * hd + dtype(dim) * n * hd / ha
        hn = ha
        if Fp > dtype(0.0):
            hn = ha - F / Fp
        elif F < dtype(0.0):
            hn = ha * dtype(1.25)
        else:
            hn = ha * dtype(0.8)
        # converged only on an unclamped Newton step below tolerance
        done = wp.abs(hn - ha) <= tol * ha
        if hn >= hcap:
            # the largest h the domain allows (periodic minimum image): stop there, counted
            if ha >= hcap * (dtype(1.0) - tol):
                done = True
                if final != 0:
                    wp.atomic_add(ncap, 0, 1)
            hn = hcap
        hn = wp.clamp(hn, dtype(0.8) * ha, dtype(1.25) * ha)
        hn = wp.min(hn, hlim[a] * skin)
        if done:
            # take the last (small) Newton step too, so h never lags the flow by up to tol * h,
            # and carry rho and n to the new h to first order (the residual is O(dh^2))
            conv[a] = 1
            h[a] = hn
            rho[a] = r + (hn - ha) * dr
            numden[a] = n + (hn - ha) * dn
        elif final != 0:
            wp.atomic_add(nfail, 0, 1)
        else:
            h[a] = hn

    @wp.kernel(module=mod)
    def copy_h(h: wp.array(dtype=dtype), tag: wp.array(dtype=wp.int32), hlim: wp.array(dtype=dtype),
               conv: wp.array(dtype=wp.int32)):
        # only fluid particles solve for h and rho; others (buffers, ghosts) keep what they have
        i = wp.tid()
        hlim[i] = h[i]
        conv[i] = wp.where(tag[i] == FLUID, 0, 1)

    @wp.kernel(module=mod)
    def envelope(x: wp.array(dtype=vec), h_in: wp.array(dtype=dtype), nbr: wp.array2d(dtype=wp.int32),
                 count: wp.array(dtype=wp.int32), period: vec, slope: dtype, hlim: wp.array(dtype=dtype),
                 skin: dtype, hcap: dtype, tag: wp.array(dtype=wp.int32), h_out: wp.array(dtype=dtype)):
        a = wp.tid()
        ha = h_in[a]
        if tag[a] == FLUID:
            xa = x[a]
            for k in range(count[a]):
                b = nbr[k, a]
                if tag[b] == FLUID:
                    dx = sep(xa, x[b], period)
                    ha = wp.max(ha, h_in[b] - slope * wp.sqrt(wp.dot(dx, dx)))
            # within the neighbour list's reach, and the periodic box's cap
            ha = wp.min(wp.min(ha, hlim[a] * skin), wp.max(hcap, h_in[a]))
        h_out[a] = ha

    @wp.kernel(module=mod)
    def rho_at_h(x: wp.array(dtype=vec), m: wp.array(dtype=dtype), h: wp.array(dtype=dtype),
                 nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32), period: vec,
                 tag: wp.array(dtype=wp.int32), rho: wp.array(dtype=dtype), numden: wp.array(dtype=dtype)):
        a = wp.tid()
        if tag[a] != FLUID:
            return
        xa = x[a]
        ha = h[a]
        R = dtype(SUPPORT) * ha
        n = K.W(dtype(0.0), ha)
        r = m[a] * n
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, x[b], period)
            r2 = wp.dot(dx, dx)
            if r2 < R * R:
                w = K.W(wp.sqrt(r2), ha)
                n += w
                r += m[b] * w
        rho[a] = r
        numden[a] = n

    return SimpleNamespace(newton=newton, copy_h=copy_h, envelope=envelope, rho_at_h=rho_at_h)
