"""Brute-force NumPy versions of the neighbour-loop kernels, written from the equations alone.

Used only by the tests: every Warp pass is compared with these on random particle sets.
"""
import numpy as np

from warpsph.kernels.common import SUPPORT, py_kernel


def separations(x, period):
    d = x[:, None, :] - x[None, :, :]
    for k, L in enumerate(period):
        if L > 0:
            d[..., k] -= L * np.round(d[..., k] / L)
    return d


def kernel_matrix(name, dim, r, h_row):
    W, _ = py_kernel(name, dim)
    Wv = np.vectorize(W)
    return Wv(r, h_row[:, None] * np.ones_like(r))


def density(name, dim, x, m, h, period):
    d = separations(x, period)
    r = np.sqrt((d ** 2).sum(-1))
    Wa = kernel_matrix(name, dim, r, h)  # W(r_ab, h_a), self included
    n = Wa.sum(1)
    rho = (Wa * m[None, :]).sum(1)
    return n, rho


def _gather_weights(name, dim, x, m, rho, h, period):
    """Separations and the weights V_b W(r_ab, h_a) of the MI1 sums (self excluded)."""
    d = separations(x, period)
    r = np.sqrt((d ** 2).sum(-1))
    Wa = kernel_matrix(name, dim, r, h)
    np.fill_diagonal(Wa, 0.0)
    return d, Wa, m / rho


def gradients(name, dim, x, v, e, m, rho, h, period):
    d, Wa, V = _gather_weights(name, dim, x, m, rho, h, period)
    N = len(x)
    C = np.zeros((N, dim, dim))
    dv = np.zeros((N, dim, dim))
    de = np.zeros((N, dim))
    for a in range(N):
        w = Wa[a] * V
        tau = np.einsum("b,bk,bl->kl", w, d[a], d[a])
        M = np.einsum("b,bk,bl->kl", w, v[a] - v, d[a])
        me = np.einsum("b,b,bk->k", w, e[a] - e, d[a])
        C[a] = np.linalg.inv(tau)
        dv[a] = M @ C[a]
        de[a] = me @ C[a]
    return C, dv, de


def hessians(name, dim, x, m, rho, h, v, e, period):
    """Weighted least-squares quadratic fit of v and e around each particle (weights V_b W_a)."""
    d, Wa, V = _gather_weights(name, dim, x, m, rho, h, period)
    N = len(x)
    pairs = [(i, j) for i in range(dim) for j in range(i + 1, dim)]
    ddv = np.zeros((N, dim, dim, dim))
    dde = np.zeros((N, dim, dim))
    for a in range(N):
        sel = Wa[a] > 0
        xi = -d[a][sel] / h[a]
        cols = [xi[:, i] for i in range(dim)] + [0.5 * xi[:, i] ** 2 for i in range(dim)] + \
               [xi[:, i] * xi[:, j] for i, j in pairs]
        P = np.column_stack(cols)
        w = Wa[a][sel] * V[sel]
        M = P.T @ (w[:, None] * P)
        F = np.column_stack([v[sel] - v[a], e[sel] - e[a]])
        c = np.linalg.solve(M, P.T @ (w[:, None] * F))
        for f in range(dim + 1):
            H = np.zeros((dim, dim))
            for i in range(dim):
                H[i, i] = c[dim + i, f]
            for q, (i, j) in enumerate(pairs):
                H[i, j] = H[j, i] = c[2 * dim + q, f]
            H /= h[a] ** 2
            if f < dim:
                ddv[a, f] = H
            else:
                dde[a] = H
    return ddv, dde


def forces(name, dim, x, v, e, m, rho, h, p, cs, alpha, C, dv, de, ddv, dde, period, order=2, beta=2.0,
           alpha_u=0.05, eps=0.01, eta_crit=0.3, eta_fold=0.2):
    d = separations(x, period)
    r = np.sqrt((d ** 2).sum(-1))
    W, _ = py_kernel(name, dim)
    N = len(x)
    acc = np.zeros((N, dim))
    dedt = np.zeros(N)
    for a in range(N):
        for b in range(N):
            if a == b:
                continue
            R = SUPPORT * max(h[a], h[b])
            if r[a, b] >= R:
                continue
            dx = d[a, b]
            wa, wb = W(r[a, b], h[a]), W(r[a, b], h[b])
            Ga = -(C[a] @ dx) * wa
            Gb = -(C[b] @ dx) * wb
            vab = v[a] - v[b]
            vh, eh = vab.copy(), e[a] - e[b]
            if order > 0:
                num, den = dx @ dv[a] @ dx, dx @ dv[b] @ dx
                phi = 0.0
                if den != 0:
                    A = num / den
                    phi = min(1.0, max(0.0, 4 * A / (1 + A) ** 2))
                eta = np.sqrt(min(r[a, b] ** 2 / h[a] ** 2, r[a, b] ** 2 / h[b] ** 2))
                if eta < eta_crit:
                    phi *= np.exp(-((eta - eta_crit) / eta_fold) ** 2)
                half = 0.5 * dx
                # v_a + dv_a (-half) + 1/2 half.H_a.half  minus  v_b + dv_b half + 1/2 half.H_b.half
                vh = vab - phi * (dv[a] + dv[b]) @ half
                if order > 1:
                    # the quadratic term is capped at the length of the linear one
                    cq = 0.5 * phi * np.array([half @ (ddv[a, k] - ddv[b, k]) @ half for k in range(dim)])
                    ll, lq = np.linalg.norm(phi * (dv[a] + dv[b]) @ half), np.linalg.norm(cq)
                    vh = vh + (cq * (ll / lq) if lq > ll else cq)
                # e: its own slope ratio, and the jump kept between 0 and the raw jump
                de_den = de[b] @ dx
                phie = 0.0
                if de_den != 0:
                    Ae = (de[a] @ dx) / de_den
                    phie = min(1.0, max(0.0, 4 * Ae / (1 + Ae) ** 2))
                if eta < eta_crit:
                    phie *= np.exp(-((eta - eta_crit) / eta_fold) ** 2)
                eab = eh
                eh = eab - phie * (de[a] + de[b]) @ half
                if order > 1:
                    eh = eh + 0.5 * phie * half @ (dde[a] - dde[b]) @ half
                eh = min(max(eh, 0.0), eab) if eab >= 0 else min(max(eh, eab), 0.0)
            eta2a, eta2b = r[a, b] ** 2 / h[a] ** 2, r[a, b] ** 2 / h[b] ** 2
            mua = mub = 0.0
            if vab @ dx < 0:  # viscosity on approaching pairs only
                mua = min(0.0, (vh @ (dx / h[a])) / (eta2a + eps ** 2))
                mub = min(0.0, (vh @ (dx / h[b])) / (eta2b + eps ** 2))
            Qa = rho[a] * mua * (-alpha[a] * cs[a] + beta * mua)
            Qb = rho[b] * mub * (-alpha[b] * cs[b] + beta * mub)
            Pa = (p[a] + Qa) / rho[a] ** 2
            Pb = (p[b] + Qb) / rho[b] ** 2
            acc[a] -= m[b] * (Pa * Ga + Pb * Gb)
            dedt[a] += m[b] * Pa * (vab @ Ga)
            rab = 0.5 * (rho[a] + rho[b])
            vsu = np.sqrt(abs(p[a] - p[b]) / rab)
            dedt[a] -= alpha_u * m[b] * vsu * eh * np.linalg.norm(0.5 * (Ga + Gb)) / rab
    return acc, dedt
