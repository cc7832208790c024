"""MI1 correction matrix and derivatives (Rosswog 2020, MAGMA2), plus EOS and dissipation switch.

With V_b = m_b / rho_b, W_a = W(|x_ab|, h_a):
  tau_a = sum_b V_b x_ab (x) x_ab W_a,   C_a = tau_a^-1
  (dv)_a = [sum_b V_b v_ab (x) x_ab W_a] C_a      (dv)^{kl} = d v^k / d x^l
  (de)_a = [sum_b V_b e_ab x_ab W_a]^T C_a
The correction matrix stands on the right: for v = A x the bracket is A tau_a, so the product
returns A exactly on any particle distribution.
Second derivatives apply the same operator to the first derivatives:
  (ddv)_a[k]^{lm} = [sum_b V_b (dv_a - dv_b)^{k l} x_ab^m W_a] C_a^{m .}
which is exact for quadratic fields on lattices where the first derivative of a quadratic is exact.

A near-singular tau (fewer than d independent directions among the neighbours, as in a line of
particles or near vacuum) is regularised, tau + lambda I with lambda = 1e-3 tr(tau)/d, and
counted; a particle with no neighbour gets C = 0 (no gradient, no force) and is counted too.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, mat_t, sph_kernel, vec_t
from .integrate import DT_SWITCH

SINGULAR_DET = 1.0e-6  # det(tau) / (tr(tau)/d)^d below this counts as near-singular


@functools.lru_cache(maxsize=None)
def gradient_kernels(dim, dtype, kernel):
    K = sph_kernel(kernel, dim, dtype)
    sep = geometry(dim, dtype).separation
    vec = vec_t(dim, dtype)
    mat = mat_t(dim, dtype)
    big = wp.types.matrix((dim, dim * dim), dtype)
    mod = f"warpsph_gradients_{dim}d_{dtype.__name__}_{kernel}"

    @wp.func
    def identity_d():
        I = mat()
        for k in range(wp.static(dim)):
            I[k, k] = dtype(1.0)
        return I

    @wp.func
    def inverse_d(t: mat):
        if wp.static(dim == 1):
            return mat(dtype(1.0) / t[0, 0])
        else:
            return wp.inverse(t)

    @wp.func
    def safe_inverse(t: mat, nsing: wp.array(dtype=wp.int32)):
        tr = wp.trace(t)
        if not (tr > dtype(0.0)):
            wp.atomic_add(nsing, 0, 1)
            return mat()
        if wp.static(dim == 1):
            return inverse_d(t)
        else:
            s = tr / dtype(dim)
            sd = s
            for _k in range(wp.static(dim - 1)):
                sd = sd * s
            if wp.determinant(t) < dtype(SINGULAR_DET) * sd:
                wp.atomic_add(nsing, 0, 1)
                return inverse_d(t + dtype(1.0e-3) * s * identity_d())
            return inverse_d(t)

    @wp.kernel(module=mod)
    def first(x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype),
              m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype),
              nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32), period: vec,
              gamma: dtype,
              C: wp.array(dtype=mat), dv: wp.array(dtype=mat), de: wp.array(dtype=vec),
              div_v: wp.array(dtype=dtype), p: wp.array(dtype=dtype), cs: wp.array(dtype=dtype),
              nsing: wp.array(dtype=wp.int32),
              # entropy-based dissipation switch (Rosswog 2020a), applied once per step
              do_switch: int, clock: wp.array(dtype=wp.float64), s_prev: wp.array(dtype=dtype),
              alpha: wp.array(dtype=dtype), alpha_min: dtype, alpha_max: dtype, l0: dtype, l1: dtype,
              decay: dtype):
        a = wp.tid()
        xa = x[a]
        va = v[a]
        ea = e[a]
        ha = h[a]
        R = dtype(SUPPORT) * ha
        tau = mat()
        Mv = mat()
        me = vec()
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, x[b], period)
            r2 = wp.dot(dx, dx)
            if r2 < R * R:
                w = K.W(wp.sqrt(r2), ha) * m[b] / rho[b]
                tau += w * wp.outer(dx, dx)
                Mv += w * wp.outer(va - v[b], dx)
                me += (w * (ea - e[b])) * dx
        Ca = safe_inverse(tau, nsing)
        C[a] = Ca
        g = Mv * Ca
        dv[a] = g
        de[a] = me * Ca
        div_v[a] = wp.trace(g)
        # equation of state
        ra = rho[a]
        pa = (gamma - dtype(1.0)) * ra * ea
        ca = wp.sqrt(gamma * wp.max(pa, dtype(0.0)) / ra)
        p[a] = pa
        cs[a] = ca
        if do_switch != 0:
            snew = pa / wp.pow(ra, gamma)
            dtp = dtype(clock[DT_SWITCH])
            sp = s_prev[a]
            if dtp > dtype(0.0) and sp > dtype(0.0) and ca > dtype(0.0):
                tau_a = ha / ca
                rate = wp.abs(sp - snew) * tau_a / (sp * dtp)
                xs = wp.clamp((wp.log(rate) - l0) / (l1 - l0), dtype(0.0), dtype(1.0))
                S = ((dtype(6.0) * xs - dtype(15.0)) * xs + dtype(10.0)) * xs * xs * xs
                ades = alpha_max * S
                al = alpha[a]
                if al > ades:
                    al = alpha_min + (al - alpha_min) * wp.exp(-dtp / (decay * tau_a))
                    al = wp.max(al, ades)
                else:
                    al = ades
                alpha[a] = wp.max(al, alpha_min)
            s_prev[a] = snew

    @wp.kernel(module=mod)
    def second(x: wp.array(dtype=vec), m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype),
               h: wp.array(dtype=dtype), nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32),
               period: vec, C: wp.array(dtype=mat), dv: wp.array(dtype=mat), de: wp.array(dtype=vec),
               ddv: wp.array2d(dtype=mat), dde: wp.array(dtype=mat)):
        a = wp.tid()
        xa = x[a]
        ha = h[a]
        ga = dv[a]
        gea = de[a]
        R = dtype(SUPPORT) * ha
        S = big()
        Se = mat()
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, x[b], period)
            r2 = wp.dot(dx, dx)
            if r2 < R * R:
                w = K.W(wp.sqrt(r2), ha) * m[b] / rho[b]
                dg = ga - dv[b]
                Se += w * wp.outer(gea - de[b], dx)
                for i in range(wp.static(dim)):
                    for l in range(wp.static(dim)):
                        for mm in range(wp.static(dim)):
                            S[i, l * dim + mm] = S[i, l * dim + mm] + w * dg[i, l] * dx[mm]
        Ca = C[a]
        dde[a] = Se * Ca
        for i in range(wp.static(dim)):
            H = mat()
            for l in range(wp.static(dim)):
                for mm in range(wp.static(dim)):
                    acc = dtype(0.0)
                    for q in range(wp.static(dim)):
                        acc += S[i, l * dim + q] * Ca[q, mm]
                    H[l, mm] = acc
            ddv[a, i] = H

    return SimpleNamespace(first=first, second=second)
