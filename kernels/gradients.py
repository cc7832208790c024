"""MI1 correction matrix and derivatives (Rosswog 2020, MAGMA2), plus EOS and dissipation switch (the funcs
ideal_gas, from kernels/common.py, and entropy_switch).

With V_b = m_b / rho_b, W_a = W(|x_ab|, h_a):
  tau_a = sum_b V_b x_ab (x) x_ab W_a,   C_a = tau_a^-1
  (dv)_a = [sum_b V_b v_ab (x) x_ab W_a] C_a      (dv)^{kl} = d v^k / d x^l
  (de)_a = [sum_b V_b e_ab x_ab W_a]^T C_a
The correction matrix stands on the right: for v = A x the bracket is A tau_a, so the product
returns A exactly on any particle distribution.
Second derivatives (for the quadratic reconstruction) come from a weighted least-squares fit of a
full quadratic, f_b - f_a = g . d + d^T H d / 2 with d = (x_b - x_a) / h_a and weights V_b W_a, to
v and e in the same neighbour pass. Applying MI1 once more to the MI1 first derivatives is exact on
regular lattices but does not converge on irregular ones (the O(h) particle-scale error of the
first derivative becomes O(1) when differentiated again); the fit is exact for quadratic fields on
any distribution. Its normal equations (size d + d(d+1)/2) are solved by Cholesky; a singular
system (too few neighbours in general position) gives H = 0 and is counted in nsing[1].

A near-singular tau (fewer than d independent directions among the neighbours, as in a line of
particles or near vacuum) is regularised, tau + lambda I with lambda = 1e-3 tr(tau)/d, and
counted; a particle with no neighbour gets C = 0 (no gradient, no force) and is counted too.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import (SUPPORT, gas, geometry, mat_t, module_name, register_cap, sph_kernel, sym_funcs, sym_pairs,
                     sym_size, vec_t)
from .layout import DT_SWITCH
from .records import record_kernels

SINGULAR_DET = 1.0e-6  # det(tau) / (tr(tau)/d)^d below this counts as near-singular


def fit_moments(dim):
    """The quadratic fit's normal matrix as moments. The basis P(d) = (d_k, d_k^2 / 2, d_i d_j for i < j) makes
    every entry of P P^T a coefficient times a monomial of degree 2 to 4; the pair loop sums each distinct monomial
    once (31 in 3D against the 45 entries of the packed matrix). Returned: mono (exponent tuples), left/right (the
    monomial as a product of two earlier entries of V = (d, monomials)), coef/index (the packed normal matrix's
    entries), second[k][l] (d_k d_l's monomial: tau), quad/qcoef (the basis' quadratic entries: V index and 1/2)."""
    def unit(k):
        return tuple(1 if i == k else 0 for i in range(dim))

    def add(e1, e2):
        return tuple(a + b for a, b in zip(e1, e2))

    terms = [(1.0, unit(k)) for k in range(dim)] + [(0.5, add(unit(k), unit(k))) for k in range(dim)]
    terms += [(1.0, add(unit(i), unit(j))) for i, j in sym_pairs(dim)]
    mono, left, right = [], [], []
    where = {unit(k): k for k in range(dim)}

    def need(ex):
        if ex in where:
            return where[ex]
        # split off one power of the first variable present: ex = (ex - e_k) + e_k, the rest found first
        k = next(i for i in range(dim) if ex[i])
        rest = need(tuple(ex[i] - (1 if i == k else 0) for i in range(dim)))
        where[ex] = dim + len(mono)
        mono.append(ex)
        left.append(rest)
        right.append(k)
        return where[ex]

    NP = len(terms)
    coef, index = [], []
    for i in range(NP):
        for j in range(i + 1):
            c = terms[i][0] * terms[j][0]
            coef.append(c)
            index.append(need(add(terms[i][1], terms[j][1])) - dim)
    second = [[need(add(unit(k), unit(l))) - dim for l in range(dim)] for k in range(dim)]
    quad = [need(t[1]) for t in terms[dim:]]
    qcoef = [t[0] for t in terms[dim:]]
    return SimpleNamespace(mono=mono, left=left, right=right, coef=coef, index=index, second=second, quad=quad,
                           qcoef=qcoef)


@functools.lru_cache(maxsize=None)
def gradient_kernels(dim, dtype, kernel, order=2, fast_math=False, packed=False):
    """The gradient pass `first`; with `packed` it reads every neighbour's x, v, e, m and rho from the head of its
    packed record (kernels/records.py): the same numbers in the same order, the same results bit for bit."""
    K = sph_kernel(kernel, dim, dtype)
    sep = geometry(dim, dtype).separation
    ideal_gas = gas(dtype).ideal_gas
    vec = vec_t(dim, dtype)
    mat = mat_t(dim, dtype)
    SY = sym_funcs(dim, dtype)
    sym = SY.sym
    NH = sym_size(dim)
    NP = dim + NH      # unknowns of the quadratic fit: gradient + Hessian
    NF = dim + 1                           # fitted fields: v components and e
    matP = wp.types.matrix((NP, NP), dtype)
    NT = NP * (NP + 1) // 2                # the normal matrix is symmetric: its lower triangle, packed
    vecT = wp.types.vector(NT, dtype)
    matPF = wp.types.matrix((NP, NF), dtype)
    vecP = wp.types.vector(NP, dtype)
    vecF = wp.types.vector(NF, dtype)
    chol_eps = 1.0e-10 if dtype == wp.float64 else 1.0e-5
    MON = fit_moments(dim)
    NM = len(MON.mono)
    vecV = wp.types.vector(dim + NM, dtype)
    mod = module_name(f"warpsph_gradients_{dim}d_{dtype.__name__}_{kernel}_o{order}{'_packed' if packed else ''}",
                      fast_math)
    RK = record_kernels(dim, dtype, order)
    NB = RK.packed if packed else RK.plain  # b's fields: NB.x(x, rec, b) is x[b], or its record's slots
    v4 = RK.v4

    @wp.func
    def cholesky(T: vecT):
        """Lower factor L of M = L L^T (M given by its packed lower triangle T, row by row), with 1 / L[j, j] in
        place of L[j, j] (the solves multiply); L[0, 0] = 0 flags a singular system. Unrolled: NP is 3 to 9."""
        L = matP()
        for j in range(wp.static(NP)):
            sj = T[wp.static(j * (j + 1) // 2 + j)]
            for k in range(wp.static(j)):
                sj -= L[j, k] * L[j, k]
            if not (sj > dtype(chol_eps) * T[wp.static(j * (j + 1) // 2 + j)]):
                return matP()
            inv = dtype(1.0) / wp.sqrt(sj)
            L[j, j] = inv
            for i in range(wp.static(j + 1), wp.static(NP)):
                t = T[wp.static(i * (i + 1) // 2 + j)]
                for k in range(wp.static(j)):
                    t -= L[i, k] * L[j, k]
                L[i, j] = t * inv
        return L

    @wp.func
    def chol_solve(L: matP, R: matPF, col: int):
        """(L L^T)^-1 R[:, col] for cholesky's factor (its diagonal holds the reciprocals)."""
        y = vecP()
        for i in range(wp.static(NP)):
            t = R[i, col]
            for k in range(wp.static(i)):
                t -= L[i, k] * y[k]
            y[i] = t * L[i, i]
        c = vecP()
        for ii in range(wp.static(NP)):
            i = wp.static(NP - 1 - ii)
            t = y[i]
            for k in range(wp.static(NP - ii), wp.static(NP)):
                t -= L[k, i] * c[k]
            c[i] = t * L[i, i]
        return c

    @wp.func
    def hessian_of(c: vecP, inv_h2: dtype):
        """The fitted Hessian, packed (common.sym_funcs order: the basis lists d_k^2 / 2, then d_i d_j)."""
        H = sym()
        for q in range(wp.static(NH)):
            H[q] = c[dim + q] * inv_h2
        return H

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

    @wp.func
    def entropy_switch(al: dtype, sp: dtype, snew: dtype, dtp: dtype, tau_a: dtype, alpha_min: dtype,
                       alpha_max: dtype, l0: dtype, l1: dtype, decay: dtype):
        """The entropy-based dissipation switch (Rosswog 2020a): the entropy's relative change over the step,
        per sound-crossing time tau_a = h / c, sets a target alpha by a smooth step between 10^l0 and 10^l1
        (in log); alpha rises to it at once and decays towards it, and never below alpha_min, on the time
        decay tau_a."""
        rate = wp.abs(sp - snew) * tau_a / (sp * dtp)
        xs = wp.clamp((wp.log(rate) - l0) / (l1 - l0), dtype(0.0), dtype(1.0))
        S = ((dtype(6.0) * xs - dtype(15.0)) * xs + dtype(10.0)) * xs * xs * xs
        ades = alpha_max * S
        if al > ades:
            al = alpha_min + (al - alpha_min) * wp.exp(-dtp / (decay * tau_a))
            al = wp.max(al, ades)
        else:
            al = ades
        return wp.max(al, alpha_min)

    @wp.kernel(module=mod, cuda_max_registers=register_cap(dim, dtype))
    def first(x: wp.array(dtype=vec), v: wp.array(dtype=vec), e: wp.array(dtype=dtype),
              m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype),
              nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32), period: vec,
              gamma: dtype,
              C: wp.array(dtype=sym), dv: wp.array(dtype=mat), de: wp.array(dtype=vec),
              div_v: wp.array(dtype=dtype), p: wp.array(dtype=dtype), cs: wp.array(dtype=dtype),
              ddv: wp.array2d(dtype=sym), dde: wp.array(dtype=sym), nsing: wp.array(dtype=wp.int32),
              # entropy-based dissipation switch (Rosswog 2020a), applied once per step
              do_switch: int, clock: wp.array(dtype=wp.float64), s_prev: wp.array(dtype=dtype),
              alpha: wp.array(dtype=dtype), alpha_min: dtype, alpha_max: dtype, l0: dtype, l1: dtype,
              decay: dtype, rec: wp.array2d(dtype=v4)):
        a = wp.tid()
        xa = x[a]
        va = v[a]
        ea = e[a]
        ha = h[a]
        R = dtype(SUPPORT) * ha
        tau = mat()
        Mv = mat()
        me = vec()
        mom = vecV()
        RQ = matPF()
        inv_h = dtype(1.0) / ha
        for k in range(count[a]):
            b = nbr[k, a]
            dx = sep(xa, NB.x(x, rec, b), period)
            r2 = wp.dot(dx, dx)
            if r2 < R * R:
                w = K.Wi(wp.sqrt(r2), inv_h) * NB.m(m, rec, b) / NB.rho(rho, rec, b)
                vb = NB.v(v, rec, b)
                eb = NB.e(e, rec, b)
                if wp.static(order > 1):
                    # the fit's moments sum_b w d^n (n = 2, 3, 4; d = (x_b - x_a) / h_a) and right-hand sides
                    # sum_b w P(d) (f_b - f_a); tau, the velocity and the energy brackets are among them
                    V = vecV()
                    d = -inv_h * dx
                    for i in range(wp.static(dim)):
                        V[i] = d[i]
                    for q in range(wp.static(NM)):
                        V[dim + q] = V[wp.static(MON.left[q])] * V[wp.static(MON.right[q])]
                    if wp.static(dim < 3):
                        # whole-vector sums (mom's first d entries, sum w d, go unused): faster in 1D and 2D, where
                        # the vectors are short; in 3D (34 and 9 x 4 entries) the entry-by-entry sums below are
                        mom += w * V
                        P = vecP()
                        for i in range(wp.static(dim)):
                            P[i] = d[i]
                        for q in range(wp.static(NH)):
                            P[dim + q] = V[wp.static(MON.quad[q])]
                        df = vecF()
                        for i in range(wp.static(dim)):
                            df[i] = vb[i] - va[i]
                        df[dim] = eb - ea
                        RQ += wp.outer(P, w * df)
                    else:
                        for q in range(wp.static(NM)):
                            mom[dim + q] = mom[dim + q] + w * V[dim + q]
                        for j in range(wp.static(NF)):
                            fj = eb - ea
                            if wp.static(j < dim):
                                fj = vb[wp.static(j % dim)] - va[wp.static(j % dim)]
                            wf = w * fj
                            for i in range(wp.static(dim)):
                                RQ[i, j] = RQ[i, j] + wf * d[i]
                            for q in range(wp.static(NH)):
                                RQ[dim + q, j] = RQ[dim + q, j] + wf * V[wp.static(MON.quad[q])]
                else:
                    tau += w * wp.outer(dx, dx)
                    Mv += w * wp.outer(va - vb, dx)
                    me += (w * (ea - eb)) * dx
        if wp.static(order > 1):
            # the normal matrix from the moments (MP = sum w P P^T, its entries coefficient x moment), the
            # quadratic basis' 1/2 on the right-hand sides, and tau = h^2 sum w d d^T, Mv = h [sum w d dv^T]^T
            MP = vecT()
            for q in range(wp.static(NT)):
                MP[q] = dtype(wp.static(MON.coef[q])) * mom[wp.static(dim + MON.index[q])]
            h2 = ha * ha
            for k in range(wp.static(dim)):
                for l in range(wp.static(dim)):
                    tau[k, l] = h2 * mom[wp.static(dim + MON.second[k][l])]
            for i in range(wp.static(dim)):
                me[i] = ha * RQ[i, dim]
                for l in range(wp.static(dim)):
                    Mv[i, l] = ha * RQ[l, i]
            for j in range(wp.static(NF)):
                for q in range(wp.static(NH)):
                    RQ[dim + q, j] = dtype(wp.static(MON.qcoef[q])) * RQ[dim + q, j]
            L = cholesky(MP)
            inv_h2 = inv_h * inv_h
            if L[0, 0] > dtype(0.0):
                for i in range(wp.static(dim)):
                    ddv[a, i] = hessian_of(chol_solve(L, RQ, i), inv_h2)
                dde[a] = hessian_of(chol_solve(L, RQ, dim), inv_h2)
            else:
                wp.atomic_add(nsing, 1, 1)
                for i in range(wp.static(dim)):
                    ddv[a, i] = sym()
                dde[a] = sym()
        Ca = safe_inverse(tau, nsing)
        C[a] = SY.pack(Ca)  # tau is symmetric, so is C: kept packed for the force pass
        g = Mv * Ca
        dv[a] = g
        de[a] = me * Ca
        div_v[a] = wp.trace(g)
        # equation of state
        ra = rho[a]
        pa, ca = ideal_gas(ra, ea, gamma)
        p[a] = pa
        cs[a] = ca
        if do_switch != 0:
            # do_switch 1: one update over the last real step (dt in clock[DT_SWITCH], 0 for none);
            # 2: only record the entropy (initialisation)
            snew = pa / wp.pow(ra, gamma)
            dtp = dtype(clock[DT_SWITCH])
            sp = s_prev[a]
            if do_switch == 2:
                s_prev[a] = snew
            elif dtp > dtype(0.0):
                if sp > dtype(0.0) and ca > dtype(0.0):
                    alpha[a] = entropy_switch(alpha[a], sp, snew, dtp, ha / ca, alpha_min, alpha_max, l0, l1, decay)
                s_prev[a] = snew

    return SimpleNamespace(first=first)
