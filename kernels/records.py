"""Packed neighbour records: what the gradient and gather force passes read of every neighbour, side by side.

The gather pass (kernels/forces.py `mi1`, CUDA's force pass) reads 28 values of each listed neighbour in 3D
(x, h, v, rho, m, e, p, cs, C, de, the Hessian of e, alpha) from twelve arrays, and the gradient pass
(kernels/gradients.py `first`) 9 from five. On CUDA a gathered read fetches a 32-byte sector from L2 for the 4 or 12
bytes it uses, so a neighbour costs a dozen sectors or more; the force pass is bound by those fetches (Nsight
Compute on the 3D pass: L2 at 77 % of its peak, DRAM at 4 %). A record holds the same values of one particle in
`rows` consecutive vec4s (112 bytes in 3D float32: four sectors), in the particles' (cell) order, over the particles
and the halo: its head (x, h, v, rho, m, e: what the gradient pass reads) is written just before the gradient pass
(`pack_head`), and the whole record, with the pass's p, cs and alpha, just after it (`pack`). C, de and the Hessian
of e have no arrays of their own there: the gradient pass writes them into the records' slots through strided views
(`field_view`).

The values are copies: the passes compute with the same numbers in the same order, so they give the same results
bit for bit (tests/test_crosscheck.py). Layout (`record_layout`): x and h first (the one row the force pass reads
before its support test), then v, rho, m, e, p, cs, C, de, the Hessian of e (quadratic reconstruction only) and
alpha, each in consecutive slots; the last row is padded with zeros.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import module_name, sym_size, sym_t, vec_t


def record_layout(dim, order):
    """{field: (first slot, width)} and the rows of 4 slots a record takes."""
    ns = sym_size(dim)
    widths = [("x", dim), ("h", 1), ("v", dim), ("rho", 1), ("m", 1), ("e", 1), ("p", 1), ("cs", 1), ("C", ns),
              ("de", dim)]
    widths += [("dde", ns)] if order > 1 else []
    widths += [("alpha", 1)]
    out, at = {}, 0
    for name, w in widths:
        out[name] = (at, w)
        at += w
    return out, (at + 3) // 4


def field_view(rec, layout, name, dtype):
    """One field of every record as an array of its own (strided over the records, no memory of its own): a
    kernel writes the field into the records' slots through it. It keeps the records alive (`view.record`), and
    warpsph.estimate.device_bytes counts the records' bytes once."""
    off = layout[name][0] * (wp.types.type_size_in_bytes(rec.dtype) // 4)  # slots of one scalar each
    view = wp.array(ptr=rec.ptr + off, dtype=dtype, shape=(rec.shape[0],), strides=(rec.strides[0],),
                    device=rec.device, copy=False)
    view.record = rec
    return view


@functools.lru_cache(maxsize=None)
def record_kernels(dim, dtype, order):
    """The pack kernels, the record's vec4 type and rows, and one reader per field: `packed.X(arr, rec, b)` gives
    b's X from the record, `plain.X(arr, rec, b)` from its own array: each pass is written once for both."""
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
    head_rows = (oE + 4) // 4  # the rows that hold x, h, v, rho, m and e

    @wp.func
    def head(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), v: wp.array(dtype=vec), rho: wp.array(dtype=dtype),
             m: wp.array(dtype=dtype), e: wp.array(dtype=dtype), i: int):
        f = flat_t()
        xi = x[i]
        vi = v[i]
        for j in range(wp.static(dim)):
            f[oX + j] = xi[j]
            f[oV + j] = vi[j]
        f[oH] = h[i]
        f[oR] = rho[i]
        f[oM] = m[i]
        f[oE] = e[i]
        return f

    @wp.kernel(module=mod)
    def pack_head(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), v: wp.array(dtype=vec),
                  rho: wp.array(dtype=dtype), m: wp.array(dtype=dtype), e: wp.array(dtype=dtype),
                  rec: wp.array2d(dtype=v4)):
        """The head's rows (the other slots they hold zeroed until `pack`): what the gradient pass reads."""
        i = wp.tid()
        f = head(x, h, v, rho, m, e, i)
        for r in range(wp.static(head_rows)):
            rec[i, r] = v4(f[4 * r], f[4 * r + 1], f[4 * r + 2], f[4 * r + 3])

    @wp.kernel(module=mod)
    def pack(x: wp.array(dtype=vec), h: wp.array(dtype=dtype), v: wp.array(dtype=vec), rho: wp.array(dtype=dtype),
             m: wp.array(dtype=dtype), e: wp.array(dtype=dtype), p: wp.array(dtype=dtype),
             cs: wp.array(dtype=dtype), C: wp.array(dtype=sym), de: wp.array(dtype=vec), dde: wp.array(dtype=sym),
             alpha: wp.array(dtype=dtype), rec: wp.array2d(dtype=v4)):
        """The whole record: what the force pass reads."""
        i = wp.tid()
        f = head(x, h, v, rho, m, e, i)
        gi = de[i]
        for j in range(wp.static(dim)):
            f[oD + j] = gi[j]
        Ci = C[i]
        for j in range(wp.static(ns)):
            f[oC + j] = Ci[j]
        if wp.static(order > 1):
            Qi = dde[i]
            for j in range(wp.static(ns)):
                f[oQ + j] = Qi[j]
        f[oP] = p[i]
        f[oS] = cs[i]
        f[oA] = alpha[i]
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

    return SimpleNamespace(pack=pack, pack_head=pack_head, v4=v4, rows=rows, layout=L, packed=readers(True),
                           plain=readers(False))
