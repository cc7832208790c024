"""Packed neighbour records: what the gather force pass reads of every neighbour, side by side in one row.

The gather pass (kernels/forces.py `mi1`, CUDA's force pass) reads 28 values of each listed neighbour in 3D
(x, h, C, v, rho, p, cs, e, de, the Hessian of e, alpha, m) from twelve arrays. On CUDA a gathered read fetches a
32-byte sector from L2 for the 4 or 12 bytes it uses, so a neighbour costs a dozen sectors or more; the pass is bound
by those fetches (Nsight Compute on the 3D pass: L2 at 77 % of its peak, DRAM at 4 %). A record holds the same
values of one particle in `rows` consecutive vec4s (112 bytes in 3D float32: four sectors), written once an
evaluation after the gradient pass (`pack`, over the particles and the halo), in the particles' (cell) order.

The values are copies: the pass computes with the same numbers in the same order, so it gives the same rates bit
for bit (tests/test_crosscheck.py). Layout (`record_layout`): x and h first (the one row read before the support
test), then C, v, rho, p, cs, e, de, the Hessian of e (quadratic reconstruction only), alpha and m, each in
consecutive slots; the last row is padded with zeros.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import module_name, sym_size, sym_t, vec_t


def record_layout(dim, order):
    """{field: (first slot, width)} and the rows of 4 slots a record takes."""
    ns = sym_size(dim)
    widths = [("x", dim), ("h", 1), ("C", ns), ("v", dim), ("rho", 1), ("p", 1), ("cs", 1), ("e", 1), ("de", dim)]
    widths += [("dde", ns)] if order > 1 else []
    widths += [("alpha", 1), ("m", 1)]
    out, at = {}, 0
    for name, w in widths:
        out[name] = (at, w)
        at += w
    return out, (at + 3) // 4


@functools.lru_cache(maxsize=None)
def record_kernels(dim, dtype, order):
    """The pack kernel, the record's vec4 type and rows, and one reader per field: `get_X(arr, rec, b)` gives b's X
    from the record (packed) or from its own array (`get_X_plain`): the force pass is written once for both."""
    L, rows = record_layout(dim, order)
    vec = vec_t(dim, dtype)
    sym = sym_t(dim, dtype)
    v4 = wp.types.vector(4, dtype)
    flat_t = wp.types.vector(4 * rows, dtype)
    ns = sym_size(dim)
    mod = module_name(f"warpsph_records_{dim}d_{dtype.__name__}_o{order}")
    oX, oH, oC, oV, oR, oP, oS, oE, oD = (L[k][0] for k in ("x", "h", "C", "v", "rho", "p", "cs", "e", "de"))
    oA, oM = L["alpha"][0], L["m"][0]
    oQ = L["dde"][0] if order > 1 else 0

    @wp.kernel(module=mod)
    def pack(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), C: wp.array(dtype=sym), v: wp.array(dtype=vec),
             rho: wp.array(dtype=dtype), p: wp.array(dtype=dtype), cs: wp.array(dtype=dtype),
             e: wp.array(dtype=dtype), de: wp.array(dtype=vec), dde: wp.array(dtype=sym),
             alpha: wp.array(dtype=dtype), m: wp.array(dtype=dtype), rec: wp.array2d(dtype=v4)):
        i = wp.tid()
        f = flat_t()
        xi = x[i]
        vi = v[i]
        gi = de[i]
        for j in range(wp.static(dim)):
            f[oX + j] = xi[j]
            f[oV + j] = vi[j]
            f[oD + j] = gi[j]
        Ci = C[i]
        for j in range(wp.static(ns)):
            f[oC + j] = Ci[j]
        if wp.static(order > 1):
            Qi = dde[i]
            for j in range(wp.static(ns)):
                f[oQ + j] = Qi[j]
        f[oH] = h[i]
        f[oR] = rho[i]
        f[oP] = p[i]
        f[oS] = cs[i]
        f[oE] = e[i]
        f[oA] = alpha[i]
        f[oM] = m[i]
        for r in range(wp.static(rows)):
            rec[i, r] = v4(f[4 * r], f[4 * r + 1], f[4 * r + 2], f[4 * r + 3])

    def readers(packed):
        def scalar(o, name):
            def get(a: wp.array(dtype=dtype), rec: wp.array2d(dtype=v4), b: int):
                if wp.static(packed):
                    return rec[b, wp.static(o // 4)][wp.static(o % 4)]
                else:
                    return a[b]
            return wp.func(name=f"rec_{name}_{int(packed)}", module=mod)(get)

        def vector(o, name, T, w):
            def get(a: wp.array(dtype=T), rec: wp.array2d(dtype=v4), b: int):
                if wp.static(packed):
                    out = T()
                    for j in range(wp.static(w)):
                        out[j] = rec[b, (o + j) // 4][(o + j) % 4]
                    return out
                else:
                    return a[b]
            return wp.func(name=f"rec_{name}_{int(packed)}", module=mod)(get)

        return SimpleNamespace(x=vector(oX, "x", vec, dim), h=scalar(oH, "h"), C=vector(oC, "C", sym, ns),
                               v=vector(oV, "v", vec, dim), rho=scalar(oR, "rho"), p=scalar(oP, "p"),
                               cs=scalar(oS, "cs"), e=scalar(oE, "e"), de=vector(oD, "de", vec, dim),
                               dde=vector(oQ, "dde", sym, ns), alpha=scalar(oA, "alpha"), m=scalar(oM, "m"))

    return SimpleNamespace(pack=pack, v4=v4, rows=rows, layout=L, packed=readers(True), plain=readers(False))
