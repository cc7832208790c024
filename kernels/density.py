"""Smoothing length from number density (Hopkins 2013) and summation density.

Each pass evaluates, for every particle not yet converged, the number density
n_a = sum_b W(x_ab, h_a) (self included), its first and second h-derivatives and rho_a = sum_b m_b W(x_ab, h_a)
with its two, at the current h_a, then takes one Newton step s = -F / F' on F(h) = n(h) (h / eta)^d - 1 = 0,
limited to a factor [0.8, 1.25] per step and to the range covered by the neighbour list (skin times h at the start
of the evaluation, or a kept list's reach: kernels/grid_reuse.py). A particle is converged
when the step is below tol * h, or when the step is at most STEP2 h and its own error, F'' s^2 / (2 F') (the
distance from h + s to the root, to O(s^3)), is below tol * h: it then takes that step less its error, and rho and
n are carried to the new h by their h-derivatives to second order (error O(dh^3)), so h never lags the flow by the
tolerance (that lag made the time integration first order). The second criterion ends most evaluations after one
pass: a time step moves h by some 1e-4 to 1e-2 of itself, so a step below tol took a second pass
(docs/decisions/cpu-pair-loops.md).
On the final pass h is left alone and particles still not converged are counted.
With `gvol`, ghost particles (walls) count in n by their volume relative to the particle's own,
V_g / V_a with V_a = (h_a / eta)^d at the start of the evaluation, instead of one each: the ghost
lattice is finer than the fluid's (ghost_refine), and counted one each its ghosts shrank the first
fluid layer's h to about 0.76 of the interior's.

`envelope` (solver option h_envelope = s > 0) then raises h to an upper Lipschitz envelope over the fluid
neighbours, h_a = max(h_a, max_b (h_b - s |x_ab|)), one neighbour ring per pass, never past the list's reach
(skin times h at the start of the evaluation; a kept list's own, kernels/grid_reuse.py), and `rho_at_h` sums the
density again at that h. Across a jump in particle mass (a split front, a refined band's edge) h from the number
density halves within a kernel width; the fine side's kernels then sample the coarse particles too sparsely, and
the interface pulls on the fine side with a net force of 5 % of p (1D 2:1 jump at rest). With s = 0.1 the coarse h
reaches some ten fine spacings into the fine side, and that force falls below 0.1 % of p
(docs/decisions/h-envelope.md).
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import geometry, module_name, sph_kernel, vec_t
from .layout import FLUID, GHOST, T, T_TARGET


@functools.lru_cache(maxsize=None)
def density_kernels(dim, dtype, kernel, fast_math=False):
    K = sph_kernel(kernel, dim, dtype)
    SIG = K.sigma  # W = SIG f(q) / h^d
    STEP2 = 0.01   # the largest Newton step (relative to h) whose second-order error may end the iteration
    sep = geometry(dim, dtype).separation
    vec = vec_t(dim, dtype)
    mod = module_name(f"warpsph_density_{dim}d_{dtype.__name__}_{kernel}", fast_math)

    @wp.kernel(module=mod)
    def newton(x: wp.array(dtype=vec), m: wp.array(dtype=dtype), nbr: wp.array2d(dtype=wp.int32),
               count: wp.array(dtype=wp.int32), period: vec, eta: dtype, hlim: wp.array(dtype=dtype),
               skin: dtype, tol: dtype, final: int, clock: wp.array(dtype=wp.float64), hcap: dtype,
               ncap: wp.array(dtype=wp.int32), gvol: int, tag: wp.array(dtype=wp.int32), vol: wp.array(dtype=dtype),
               h: wp.array(dtype=dtype), rho: wp.array(dtype=dtype), numden: wp.array(dtype=dtype),
               conv: wp.array(dtype=wp.int32), nfail: wp.array(dtype=wp.int32), reach: wp.array(dtype=dtype),
               reuse: int):
        a = wp.tid()
        if conv[a] != 0:
            return
        if clock[T] >= clock[T_TARGET]:
            # the run sits on its output time (a no-op step of a chunk): touch nothing
            conv[a] = 1
            return
        xa = x[a]
        ha = h[a]
        # the sums of f(q), of g = d f(q) + q f'(q) and of g2 = (d + 1) (d f + 2 q f') + q^2 f'' over the pairs,
        # q = r / h_a, then times sigma / h^d (W), -sigma / h^(d+1) (dW/dh) and sigma / h^(d+2) (d2W/dh2): no
        # division in the pair loop
        ih = dtype(1.0) / ha
        f0 = K.f(dtype(0.0))
        sn = f0
        sg = dtype(dim) * f0
        sgg = dtype(dim * (dim + 1)) * f0
        sr = m[a] * f0
        sdr = m[a] * sg
        sddr = m[a] * sgg
        # gvol: a ghost counts in the number density by its volume relative to a's (a ghost lattice
        # finer than the fluid's then does not shrink the first fluid layer's h)
        inv_va = dtype(0.0)
        if gvol != 0:
            # a's volume from its h at the start of the evaluation (fixed over the Newton passes)
            inv_va = dtype(1.0) / K.hpow(hlim[a] / eta)
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, x[b], period)
            # no test of the support: f and f' vanish beyond it (a branch here, random from pair to pair, cost
            # more than the pair's arithmetic)
            q = wp.sqrt(wp.dot(dx, dx)) * ih
            fq = K.f(q)
            dfq = K.df(q)
            g = dtype(dim) * fq + q * dfq
            g2 = dtype(dim + 1) * (dtype(dim) * fq + dtype(2.0) * q * dfq) + q * q * K.ddf(q)
            cw = dtype(1.0)
            if gvol != 0:
                if tag[b] == GHOST:
                    cw = vol[b] * inv_va
            sn += cw * fq
            sg += cw * g
            sgg += cw * g2
            mb = m[b]
            sr += mb * fq
            sdr += mb * g
            sddr += mb * g2
        sw = dtype(SIG) * K.hpow(ih)
        sd = -sw * ih
        sdd = sw * ih * ih
        n = sw * sn
        dn = sd * sg
        ddn = sdd * sgg
        r = sw * sr
        dr = sd * sdr
        ddr = sdd * sddr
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
        # converged on an unclamped Newton step below tolerance, or on a small one (at most STEP2 h) whose own
        # error, F'' s^2 / (2 F'), is: the root then lies at h + s - F'' s^2 / (2 F') to O(s^3), and taking that
        # (third-order) step ends the iteration one pass sooner than waiting for a step below tol
        done = wp.abs(hn - ha) <= tol * ha
        if not done and Fp > dtype(0.0):
            st = hn - ha
            if wp.abs(st) <= dtype(STEP2) * ha:
                Fpp = ddn * hd + dtype(2 * dim) * dn * hd * ih + dtype(dim * (dim - 1)) * n * hd * ih * ih
                dl = dtype(0.5) * Fpp * st * st / Fp
                if wp.abs(dl) <= tol * ha:
                    done = True
                    hn = hn - dl
        if hn >= hcap:
            # the largest h the domain allows (periodic minimum image): stop there, counted
            if ha >= hcap * (dtype(1.0) - tol):
                done = True
                if final != 0:
                    wp.atomic_add(ncap, 0, 1)
            hn = hcap
        hn = wp.clamp(hn, dtype(0.8) * ha, dtype(1.25) * ha)
        hn = wp.min(hn, hlim[a] * skin)
        if reuse != 0:
            hn = wp.min(hn, reach[a])  # and the largest h a kept list holds (kernels/grid_reuse.py)
        if done:
            # take the last (small) step too, so h never lags the flow by up to tol * h, and carry rho and n to the
            # new h to second order (the residual is O(dh^3))
            conv[a] = 1
            h[a] = hn
            dh = hn - ha
            rho[a] = r + dh * (dr + dtype(0.5) * dh * ddr)
            numden[a] = n + dh * (dn + dtype(0.5) * dh * ddn)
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
                 skin: dtype, hcap: dtype, tag: wp.array(dtype=wp.int32), h_out: wp.array(dtype=dtype),
                 reach: wp.array(dtype=dtype), reuse: int):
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
            reach_a = hlim[a] * skin
            if reuse != 0:
                reach_a = wp.min(reach_a, reach[a])
            ha = wp.min(wp.min(ha, reach_a), wp.max(hcap, h_in[a]))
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
        ih = dtype(1.0) / ha
        sn = K.f(dtype(0.0))
        sr = m[a] * sn
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, x[b], period)
            fq = K.f(wp.sqrt(wp.dot(dx, dx)) * ih)
            sn += fq
            sr += m[b] * fq
        sw = dtype(SIG) * K.hpow(ih)
        rho[a] = sw * sr
        numden[a] = sw * sn

    return SimpleNamespace(newton=newton, copy_h=copy_h, envelope=envelope, rho_at_h=rho_at_h)
