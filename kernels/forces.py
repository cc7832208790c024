"""MI1 momentum and energy equations with MAGMA2's reconstructed artificial dissipation.

Per pair, with G_a = -C_a x_ab W_a and G_b = -C_b x_ab W_b:
  dv_a/dt = -sum_b m_b [ (P_a+Q_a)/rho_a^2 G_a + (P_b+Q_b)/rho_b^2 G_b ]
  de_a/dt =  sum_b m_b (P_a+Q_a)/rho_a^2 v_ab . G_a
           - alpha_u sum_b m_b v_sig,u e^_ab |G_ab| / rho_ab     (conductivity)
The viscous pressure Q uses velocities reconstructed from both sides to the pair midpoint
(first and second order terms, reconstruction 0/1/2; the second-order term is capped at the length of the
first-order one: the limiter sees only the first derivatives, and an ill-conditioned quadratic fit once put
a term 100 times the jump into a wake), scaled by the van Leer-type limiter
phi = max(0, min(1, 4A/(1+A)^2)), A = (x_ab . dv_a x_ab)/(x_ab . dv_b x_ab), set to zero when A
is undefined (0/0) and damped for close pairs by exp(-((eta_ab - eta_crit)/eta_fold)^2)
(e has a limiter of its own slope ratio, and its reconstructed jump is kept between 0 and the raw
jump, so the conductivity never runs against the gradient):
  mu_a = min(0, v^_ab . eta_a / (eta_a^2 + eps^2)), eta_a = x_ab / h_a, on approaching pairs
  (v_ab . x_ab < 0) only, so that the viscous heating is never negative,
  Q_a = rho_a mu_a (-alpha_a c_a + beta mu_a).
The same limiter and reconstruction give e^_ab for the conductivity; v_sig,u = sqrt(|P_a-P_b|/rho_ab),
G_ab = (G_a + G_b)/2. Both sums are antisymmetric in (a, b): momentum and total energy are
conserved to round-off on symmetric neighbour lists.
With total != 0 the pass returns dE/dt = de/dt + v . dv/dt for the total specific energy.
The same pass finds each particle's time-step limit from the signal speed
c_a + c_b - 3 min(0, v_ab . x_ab / r) and from the acceleration, reduced with an atomic min.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, gas, geometry, mat_t, module_name, register_cap, sph_kernel, sym_funcs, vec_t
from .layout import DT, FLUID, T, T_TARGET
from .records import record_kernels


@functools.lru_cache(maxsize=None)
def force_kernels(dim, dtype, kernel, order, fast_math=False, packed=False):
    """The gather pass `mi1` (and `probe`, its limiter and reconstruction on chosen pairs). With `packed`, mi1 reads
    every neighbour's fields from its packed record (kernels/records.py) instead of their own arrays: the same
    numbers in the same order, the same rates bit for bit."""
    K = sph_kernel(kernel, dim, dtype)
    sep = geometry(dim, dtype).separation
    G = gas(dtype)
    vec = vec_t(dim, dtype)
    mat = mat_t(dim, dtype)
    SY = sym_funcs(dim, dtype)
    sym = SY.sym
    mod = module_name(f"warpsph_forces_{dim}d_{dtype.__name__}_{kernel}_o{order}{'_packed' if packed else ''}",
                      fast_math)
    RK = record_kernels(dim, dtype, order)
    NB = RK.packed if packed else RK.plain  # b's fields: NB.h(h, rec, b) is h[b], or its record's slot
    v4 = RK.v4

    @wp.func
    def quad(M: mat, d: vec):
        return wp.dot(d, M * d)

    @wp.func
    def slope_ratio_phi(num: dtype, den: dtype):
        """phi = max(0, min(1, 4A/(1+A)^2)) for the slope ratio A = num/den; 0 when A is 0/0."""
        # 4A/(1+A)^2 = 4 t (1 - t) with t = num / (num + den) = A / (1 + A): one division, no
        # product of two small numbers (which could underflow in float32); A = -1 gives 0
        phi = dtype(0.0)
        sn = num + den
        if den != dtype(0.0) and sn != dtype(0.0):
            t = num / sn
            phi = wp.clamp(dtype(4.0) * t * (dtype(1.0) - t), dtype(0.0), dtype(1.0))
        return phi

    @wp.func
    def noise_factor(r: dtype, ia: dtype, ib: dtype, eta_crit: dtype, eta_fold: dtype):
        """MAGMA2's noise trigger, from eta_ab = min(r / h_a, r / h_b) (ia, ib = 1 / h): pairs closer than
        eta_crit reconstruct less. The same factor multiplies both limiters."""
        fd = dtype(1.0)
        etab = r * wp.min(ia, ib)
        if etab < eta_crit:
            z = (etab - eta_crit) / eta_fold
            fd = wp.exp(-z * z)
        return fd

    @wp.func
    def limiter_v(ga: mat, gb: mat, dx: vec, fd: dtype):
        """The velocity limiter, from the ratio of projected gradients (x_ab . dv_a x_ab)/(x_ab . dv_b x_ab)."""
        return slope_ratio_phi(quad(ga, dx), quad(gb, dx)) * fd

    @wp.func
    def limiter_e(gea: vec, geb: vec, dx: vec, fd: dtype):
        """The same limiter on e's own slope ratio (de_a . x_ab) / (de_b . x_ab)."""
        return slope_ratio_phi(wp.dot(gea, dx), wp.dot(geb, dx)) * fd

    @wp.func
    def jump_v(vab: vec, ga: mat, gb: mat, half: vec, corr: vec, phi: dtype):
        """v_a^rec - v_b^rec at the pair midpoint: the linear terms, plus for order 2 the quadratic ones (corr_i =
        (H_a,i - H_b,i) : half half), which may not outgrow the linear ones
        (docs/decisions/quadratic-term-bound.md)."""
        lin = (ga + gb) * half
        vh = vab - phi * lin
        if wp.static(order > 1):
            # |cq| <= phi |lin|, compared squared: one square root, and only where the bound cuts
            cq = (dtype(0.5) * phi) * corr
            ll2 = phi * phi * wp.dot(lin, lin)
            lq2 = wp.dot(cq, cq)
            if lq2 > ll2:
                cq = cq * wp.sqrt(ll2 / lq2)
            vh = vh + cq
        return vh

    @wp.func
    def jump_e(eab: dtype, gea: vec, geb: vec, half: vec, dquad: dtype, phie: dtype):
        """e_a^rec - e_b^rec at the midpoint (dquad = (He_a - He_b) : half half for order 2), kept between 0 and
        the raw jump e_ab: the conductivity it drives can smooth less than the raw difference would, but never
        against the gradient."""
        eh2 = eab - phie * wp.dot(gea + geb, half)
        if wp.static(order > 1):
            eh2 = eh2 + dtype(0.5) * phie * dquad
        eh = eab
        if eab >= dtype(0.0):
            eh = wp.clamp(eh2, dtype(0.0), eab)
        else:
            eh = wp.clamp(eh2, eab, dtype(0.0))
        return eh

    @wp.kernel(module=mod)
    def probe(pa: wp.array(dtype=wp.int32), pb: wp.array(dtype=wp.int32), x: wp.array(dtype=vec),
              v: wp.array(dtype=vec), e: wp.array(dtype=dtype), h: wp.array(dtype=dtype),
              dv: wp.array(dtype=mat), de: wp.array(dtype=vec), ddv: wp.array2d(dtype=sym),
              dde: wp.array(dtype=sym), period: vec, eta_crit: dtype, eta_fold: dtype, phi_force: dtype,
              phi_out: wp.array(dtype=dtype), vh_out: wp.array(dtype=vec), eh_out: wp.array(dtype=dtype)):
        # the limiter and the midpoint reconstruction of mi1 (the same funcs) on chosen pairs
        k = wp.tid()
        a = pa[k]
        b = pb[k]
        dx = sep(x[a], x[b], period)
        r = wp.sqrt(wp.dot(dx, dx))
        fd = noise_factor(r, dtype(1.0) / h[a], dtype(1.0) / h[b], eta_crit, eta_fold)
        phi = limiter_v(dv[a], dv[b], dx, fd)
        phi_out[k] = phi
        if phi_force >= dtype(0.0):
            phi = phi_force
        half = dtype(0.5) * dx
        qh = SY.monomials(half)
        corr = vec()
        dq = dtype(0.0)
        if wp.static(order > 1):
            for i in range(wp.static(dim)):
                corr[i] = wp.dot(ddv[a, i] - ddv[b, i], qh)
            dq = wp.dot(dde[a] - dde[b], qh)
        vh_out[k] = jump_v(v[a] - v[b], dv[a], dv[b], half, corr, phi)
        phie = limiter_e(de[a], de[b], dx, fd)
        if phi_force >= dtype(0.0):
            phie = phi_force
        eh_out[k] = jump_e(e[a] - e[b], de[a], de[b], half, dq, phie)

    @wp.kernel(module=mod, cuda_max_registers=register_cap(dim, dtype))
    def mi1(x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype),
            m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype),
            p: wp.array(dtype=dtype), cs: wp.array(dtype=dtype), alpha: wp.array(dtype=dtype),
            C: wp.array(dtype=sym), dv: wp.array(dtype=mat), de: wp.array(dtype=vec),
            ddv: wp.array2d(dtype=sym), dde: wp.array(dtype=sym),
            nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32), period: vec,
            beta: dtype, alpha_u: dtype, eps: dtype, eta_crit: dtype, eta_fold: dtype,
            cfl: dtype, dv_cfl: dtype, want_dt: int, total: int, clock: wp.array(dtype=wp.float64),
            tag: wp.array(dtype=wp.int32),
            acc: wp.array(dtype=vec), dedt: wp.array(dtype=dtype), dt_min: wp.array(dtype=dtype),
            rec: wp.array2d(dtype=v4)):
        a = wp.tid()
        if want_dt == 2 and clock[DT] == wp.float64(0.0):
            return  # leapfrog, a no-op step past the output time: keep the rates of the last real step
        if tag[a] != FLUID:
            # ghosts, frozen buffers and inlet particles are not integrated: no force, no dt limit
            acc[a] = vec()
            dedt[a] = dtype(0.0)
            return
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
        Ra = dtype(SUPPORT) * ha
        eps2 = eps * eps
        # per-particle factors hoisted out of the pair loop (one division per pair for h_b and
        # rho_b instead of a dozen)
        ia = dtype(1.0) / ha
        ia2 = ia * ia
        ira2 = dtype(1.0) / (ra * ra)
        # a's Hessians in registers in 1D/2D; in 3D (18 values) they are read in the loop, which
        # measured faster (register pressure)
        Ha0 = ddv[a, 0]
        Ha1 = Ha0
        if wp.static(order > 1 and dim == 2):
            Ha1 = ddv[a, 1]
        Hea = dde[a]
        av = vec()
        ae = dtype(0.0)
        vsmax = ca
        for k in range(count[a]):
            b = nbr[k, a]
            hb = NB.h(h, rec, b)
            Rb = dtype(SUPPORT) * hb
            R = wp.max(Ra, Rb)
            dx = sep(xa, NB.x(x, rec, b), period)
            r2 = wp.dot(dx, dx)
            if r2 >= R * R or r2 == dtype(0.0):
                continue
            r = wp.sqrt(r2)
            ib = dtype(1.0) / hb
            wa = K.Wi(r, ia)
            wb = K.Wi(r, ib)
            Ga = -SY.mul(Ca, dx) * wa
            Gb = -SY.mul(NB.C(C, rec, b), dx) * wb
            vab = va - NB.v(v, rec, b)
            vdx = wp.dot(vab, dx)
            rb = NB.rho(rho, rec, b)
            pb = NB.p(p, rec, b)
            cb = NB.cs(cs, rec, b)
            # limiter and reconstruction of e to the midpoint (the conductivity acts on every pair)
            vh = vab
            eh = ea - NB.e(e, rec, b)
            if wp.static(order > 0):
                geb = NB.de(de, rec, b)
                fd = noise_factor(r, ia, ib, eta_crit, eta_fold)
                half = dtype(0.5) * dx
                qh = SY.monomials(half)  # d^T H d = dot(packed H, q(d)); unused (and dropped) below order 2
                dq = dtype(0.0)
                if wp.static(order > 1):
                    dq = wp.dot(Hea - NB.dde(dde, rec, b), qh)
                eh = jump_e(eh, gea, geb, half, dq, limiter_e(gea, geb, dx, fd))
            # artificial viscosity (MAGMA2), on approaching pairs only: the heating it does,
            # (Q_a / rho_a^2) v_ab . G_a, is then never negative. Only these pairs need v reconstructed, so
            # only they read b's velocity gradient and Hessians (the largest part of a pair's reads in 3D)
            mua = dtype(0.0)
            mub = dtype(0.0)
            if vdx < dtype(0.0):
                if wp.static(order > 0):
                    gb = dv[b]
                    phi = limiter_v(ga, gb, dx, fd)
                    corr = vec()
                    if wp.static(order > 1):
                        if wp.static(dim < 3):
                            corr[0] = wp.dot(Ha0 - ddv[b, 0], qh)
                            if wp.static(dim == 2):
                                corr[1] = wp.dot(Ha1 - ddv[b, 1], qh)
                        else:
                            for i in range(3):
                                corr[i] = wp.dot(ddv[a, i] - ddv[b, i], qh)
                    vh = jump_v(vab, ga, gb, half, corr, phi)
                vhdx = wp.dot(vh, dx)
                mua = wp.min(dtype(0.0), vhdx * ia / (r2 * ia2 + eps2))
                mub = wp.min(dtype(0.0), vhdx * ib / (r2 * ib * ib + eps2))
            Qa = ra * mua * (-ala * ca + beta * mua)
            Qb = rb * mub * (-NB.alpha(alpha, rec, b) * cb + beta * mub)
            mb = NB.m(m, rec, b)
            Pa = (pa + Qa) * ira2
            Pb = (pb + Qb) / (rb * rb)
            av -= mb * (Pa * Ga + Pb * Gb)
            ae += mb * Pa * wp.dot(vab, Ga)
            # artificial conductivity
            irab = dtype(2.0) / (ra + rb)
            Gm = dtype(0.5) * (Ga + Gb)
            # v_u |G_ab| under one square root
            ae -= alpha_u * mb * wp.sqrt(wp.abs(pa - pb) * irab * wp.dot(Gm, Gm)) * eh * irab
            # signal speed
            vs = G.signal_speed(ca, cb, vdx, r)
            vsmax = wp.max(vsmax, vs)
        acc[a] = av
        if total != 0:
            dedt[a] = ae + wp.dot(va, av)  # dE/dt for E = e + v^2/2
        else:
            dedt[a] = ae
        if want_dt != 0 and clock[T] < clock[T_TARGET]:
            wp.atomic_min(dt_min, 0, G.dt_limit(ha, ca, vsmax, wp.length(av), cfl, dv_cfl))

    return SimpleNamespace(mi1=mi1, probe=probe, noise_factor=noise_factor, limiter_v=limiter_v,
                           limiter_e=limiter_e, jump_v=jump_v, jump_e=jump_e)
