"""The CPU's MI1 force pass: each pair once, its terms added to both sides.

Warp's CPU backend runs a kernel on one thread, particle after particle, so a pass may add a pair's terms to the
other particle's sums as well without a race. The pair's momentum and energy terms are antisymmetric in (a, b)
(kernels/forces.py), so each listed pair is evaluated once, from its lower index: half the pair work of the gather
pass `mi1`, which CUDA runs (one thread per particle, writing only its own sums). The two passes are the same
equations with the same limiter and reconstruction functions (`force_kernels`'s); tests/test_forces.py checks them
against each other.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, gas, geometry, mat_t, module_name, sph_kernel, sym_funcs, vec_t
from .forces import force_kernels
from .layout import DT, FLUID, T, T_TARGET


@functools.lru_cache(maxsize=None)
def half_force_kernels(dim, dtype, kernel, order):
    K = sph_kernel(kernel, dim, dtype)
    sep = geometry(dim, dtype).separation
    G = gas(dtype)
    vec = vec_t(dim, dtype)
    mat = mat_t(dim, dtype)
    SY = sym_funcs(dim, dtype)
    sym = SY.sym
    fk = force_kernels(dim, dtype, kernel, order)
    noise_factor, limiter_v, limiter_e = fk.noise_factor, fk.limiter_v, fk.limiter_e
    jump_v, jump_e = fk.jump_v, fk.jump_e
    mod = module_name(f"warpsph_forces_half_{dim}d_{dtype.__name__}_{kernel}_o{order}")

    @wp.func
    def pair(a: int, b: int, dx: vec, r2: dtype, va: vec, ea: dtype, ia: dtype, ra: dtype, pa: dtype, ca: dtype,
             ala: dtype, ira2: dtype, Ca: sym, ga: mat, gea: vec, v: wp.array(dtype=vec), e: wp.array(dtype=dtype),
             rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype), p: wp.array(dtype=dtype),
             cs: wp.array(dtype=dtype), alpha: wp.array(dtype=dtype), C: wp.array(dtype=sym),
             dv: wp.array(dtype=mat), de: wp.array(dtype=vec), ddv: wp.array2d(dtype=sym),
             dde: wp.array(dtype=sym), beta: dtype, alpha_u: dtype, eps2: dtype, eta_crit: dtype,
             eta_fold: dtype):
        """One pair's MI1 terms, once for both sides (the half-pair pass): F = P_a G_a + P_b G_b (dv_a -= m_b F,
        dv_b += m_a F), P_a v_ab . G_a and P_b v_ab . G_b (a's and b's work), the conductivity term k
        (de_a -= m_b k, de_b += m_a k) and the signal speed."""
        r = wp.sqrt(r2)
        ib = dtype(1.0) / h[b]
        Ga = -SY.mul(Ca, dx) * K.Wi(r, ia)
        Gb = -SY.mul(C[b], dx) * K.Wi(r, ib)
        vab = va - v[b]
        vdx = wp.dot(vab, dx)
        rb = rho[b]
        pb = p[b]
        cb = cs[b]
        vh = vab
        eh = ea - e[b]
        if wp.static(order > 0):
            geb = de[b]
            fd = noise_factor(r, ia, ib, eta_crit, eta_fold)
            half = dtype(0.5) * dx
            qh = SY.monomials(half)
            dq = dtype(0.0)
            if wp.static(order > 1):
                dq = wp.dot(dde[a] - dde[b], qh)
            eh = jump_e(eh, gea, geb, half, dq, limiter_e(gea, geb, dx, fd))
        mua = dtype(0.0)
        mub = dtype(0.0)
        vs = ca + cb
        if vdx < dtype(0.0):
            # only approaching pairs are viscous, so only they need v reconstructed (mi1's rule)
            if wp.static(order > 0):
                gb = dv[b]
                phi = limiter_v(ga, gb, dx, fd)
                corr = vec()
                if wp.static(order > 1):
                    for i in range(wp.static(dim)):
                        corr[i] = wp.dot(ddv[a, i] - ddv[b, i], qh)
                vh = jump_v(vab, ga, gb, half, corr, phi)
            vhdx = wp.dot(vh, dx)
            mua = wp.min(dtype(0.0), vhdx * ia / (r2 * ia * ia + eps2))
            mub = wp.min(dtype(0.0), vhdx * ib / (r2 * ib * ib + eps2))
            vs = vs - dtype(3.0) * vdx / r
        irb = dtype(1.0) / rb
        Pa = (pa + ra * mua * (-ala * ca + beta * mua)) * ira2
        Pb = (pb + rb * mub * (-alpha[b] * cb + beta * mub)) * (irb * irb)
        irab = dtype(2.0) / (ra + rb)
        Gm = dtype(0.5) * (Ga + Gb)
        k = alpha_u * wp.sqrt(wp.abs(pa - pb) * irab * wp.dot(Gm, Gm)) * eh * irab
        return Pa * Ga + Pb * Gb, Pa * wp.dot(vab, Ga), Pb * wp.dot(vab, Gb), k, vs

    @wp.kernel(module=mod)
    def mi1_half(x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype),
                 m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype),
                 p: wp.array(dtype=dtype), cs: wp.array(dtype=dtype), alpha: wp.array(dtype=dtype),
                 C: wp.array(dtype=sym), dv: wp.array(dtype=mat), de: wp.array(dtype=vec),
                 ddv: wp.array2d(dtype=sym), dde: wp.array(dtype=sym),
                 nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32), period: vec, n_own: int,
                 beta: dtype, alpha_u: dtype, eps: dtype, eta_crit: dtype, eta_fold: dtype,
                 want_dt: int, clock: wp.array(dtype=wp.float64), tag: wp.array(dtype=wp.int32),
                 acc: wp.array(dtype=vec), dedt: wp.array(dtype=dtype), vsig: wp.array(dtype=dtype)):
        """The CPU's pass (one thread, particles in order): each listed pair once, from its lower index, its terms
        added to both sides (acc, dedt, vsig zeroed first by mi1_zero; mi1_finish completes them). Needs lists
        that hold b in a's wherever they hold a in b's, as the builder's symmetric test gives."""
        a = wp.tid()
        if want_dt == 2 and clock[DT] == wp.float64(0.0):
            return
        fa = tag[a] == FLUID
        xa = x[a]
        va = v[a]
        ea = e[a]
        ha = h[a]
        ra = rho[a]
        pa = p[a]
        ca = cs[a]
        ala = alpha[a]
        Ca = C[a]
        ga = dv[a]
        gea = de[a]
        ma = m[a]
        Ra = dtype(SUPPORT) * ha
        ia = dtype(1.0) / ha
        ira2 = dtype(1.0) / (ra * ra)
        eps2 = eps * eps
        av = vec()
        ae = dtype(0.0)
        vsmax = ca
        for kk in range(count[a]):
            b = nbr[kk, a]
            if b <= a:
                continue  # done from b's side (halo particles, b >= n_own, have no lists and come last)
            fb = tag[b] == FLUID and b < n_own
            if not (fa or fb):
                continue
            R = wp.max(Ra, dtype(SUPPORT) * h[b])
            dx = sep(xa, x[b], period)
            r2 = wp.dot(dx, dx)
            if r2 >= R * R or r2 == dtype(0.0):
                continue
            Fab, wa, wb, k, vs = pair(a, b, dx, r2, va, ea, ia, ra, pa, ca, ala, ira2, Ca, ga, gea, v, e, rho, h, p,
                                    cs, alpha, C, dv, de, ddv, dde, beta, alpha_u, eps2, eta_crit, eta_fold)
            if fa:
                mb = m[b]
                av -= mb * Fab
                ae += mb * (wa - k)
                vsmax = wp.max(vsmax, vs)
            if fb:
                acc[b] = acc[b] + ma * Fab
                dedt[b] = dedt[b] + ma * (wb + k)
                vsig[b] = wp.max(vsig[b], vs)
        if fa:
            acc[a] = acc[a] + av
            dedt[a] = dedt[a] + ae
            vsig[a] = wp.max(vsig[a], vsmax)

    @wp.kernel(module=mod)
    def mi1_zero(want_dt: int, clock: wp.array(dtype=wp.float64), acc: wp.array(dtype=vec),
                 dedt: wp.array(dtype=dtype), vsig: wp.array(dtype=dtype)):
        a = wp.tid()
        if want_dt == 2 and clock[DT] == wp.float64(0.0):
            return
        acc[a] = vec()
        dedt[a] = dtype(0.0)
        vsig[a] = dtype(0.0)

    @wp.kernel(module=mod)
    def mi1_finish(v: wp.array(dtype=vec), h: wp.array(dtype=dtype), cs: wp.array(dtype=dtype),
                   cfl: dtype, dv_cfl: dtype, want_dt: int, total: int, clock: wp.array(dtype=wp.float64),
                   tag: wp.array(dtype=wp.int32), acc: wp.array(dtype=vec), dedt: wp.array(dtype=dtype),
                   vsig: wp.array(dtype=dtype), dt_min: wp.array(dtype=dtype)):
        """The half-pair pass's per-particle end: dE/dt for the total energy and the time-step limit, as mi1."""
        a = wp.tid()
        if want_dt == 2 and clock[DT] == wp.float64(0.0):
            return
        if tag[a] != FLUID:
            return
        av = acc[a]
        if total != 0:
            dedt[a] = dedt[a] + wp.dot(v[a], av)
        if want_dt != 0 and clock[T] < clock[T_TARGET]:
            wp.atomic_min(dt_min, 0, G.dt_limit(h[a], cs[a], vsig[a], wp.length(av), cfl, dv_cfl))

    return SimpleNamespace(mi1_half=mi1_half, mi1_zero=mi1_zero, mi1_finish=mi1_finish)
