"""Shared building blocks of every kernel module: types and SPH smoothing kernels.

Every kernel in warpsph is specialised at compile time for the spatial dimension (1, 2, 3), the
floating point type (float32, float64) and the smoothing kernel. The factories below are cached,
so each combination is built (and compiled by Warp) once per process; Warp's own kernel cache keeps
the compiled binaries between processes.

Smoothing kernels are written as W(r, h) = sigma_d / h^d f(q), q = r / h, with support q < 2 for
all of them, so that h has the same meaning (about 1.2 particle spacings) whichever kernel is used.
"""
import functools
import math
from types import SimpleNamespace

import warp as wp

SUPPORT = 2.0  # kernel support radius in units of h, for every kernel below
KERNEL_NAMES = ("cubic", "wendland2", "wendland4")
DTYPES = {"float32": wp.float32, "float64": wp.float64}


def module_name(name, fast_math=False):
    """Name (and configure) one Warp module of warpsph kernels.

    No kernel here is ever differentiated, so the adjoint code Warp generates by default is
    switched off (it doubled the compile time). fast_math asks NVRTC for approximate
    single-precision division, square root and exponential (--use_fast_math); it changes nothing in
    float64 and nothing on the CPU backend. It is part of the module's name, so both variants can live in
    one process.
    """
    if fast_math:
        name = name + "_fm"
    wp.set_module_options({"enable_backward": False, "fast_math": bool(fast_math)}, module=name)
    return name


def register_cap(dim, dtype):
    """Registers per CUDA thread allowed to the gradient pass `first` and the force pass `mi1`, or None for the
    compiler's choice. Left alone, nvcc gives them about 160 in 3D float32: twelve warps fit on a multiprocessor
    (blocks of 128, warpsph.launches); held to 128, sixteen fit, a few values spilled (the 4M box's gradient pass
    9.2 -> 7.3 ms on an H200). In float64 (about 255) caps of 128-192 measured 10-40 % slower; in 2D (80-110) a cap
    made the compiler use more (docs/decisions/register-cap.md). Ignored on the CPU."""
    return 128 if dim == 3 and dtype == wp.float32 else None


def vec_t(dim, dtype):
    return wp.types.vector(dim, dtype)


def mat_t(dim, dtype):
    return wp.types.matrix((dim, dim), dtype)


def dtype_of(precision):
    try:
        return DTYPES[precision]
    except KeyError:
        raise ValueError(f"precision must be one of {sorted(DTYPES)}, got {precision!r}") from None


def sigma(name, dim):
    """Normalisation constant of kernel `name` in `dim` dimensions (support 2h)."""
    table = {
        "cubic": {1: 2.0 / 3.0, 2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi},
        # Wendland functions in the q in [0, 2) convention; the 1D forms differ (Wendland 1995).
        "wendland2": {1: 5.0 / 8.0, 2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)},
        "wendland4": {1: 3.0 / 4.0, 2: 9.0 / (4.0 * math.pi), 3: 495.0 / (256.0 * math.pi)},
    }
    if name not in table:
        raise ValueError(f"unknown smoothing kernel {name!r}; choose one of {KERNEL_NAMES}")
    return table[name][dim]


def inflection_q(name, dim):
    """q at which the kernel's second derivative vanishes (used by particle shifting)."""
    if name == "cubic":
        return 2.0 / 3.0
    # numerical search on the shape function
    f, df = _py_shape(name, dim)
    lo, hi, n = 1e-4, 2.0 - 1e-4, 4000
    prev = None
    for k in range(n + 1):
        q = lo + (hi - lo) * k / n
        d2 = (df(q + 1e-5) - df(q - 1e-5)) / 2e-5
        if prev is not None and prev < 0.0 <= d2:
            return q
        prev = d2
    return 1.0


def _py_shape(name, dim):
    """Pure Python versions of the shape function and its derivative (tests, set-up)."""
    if name == "cubic":
        def f(q):
            if q < 1.0:
                return 1.0 - 1.5 * q * q + 0.75 * q ** 3
            if q < 2.0:
                return 0.25 * (2.0 - q) ** 3
            return 0.0

        def df(q):
            if q < 1.0:
                return -3.0 * q + 2.25 * q * q
            if q < 2.0:
                return -0.75 * (2.0 - q) ** 2
            return 0.0
    elif name == "wendland2":
        if dim == 1:
            def f(q):
                return (1 - q / 2) ** 3 * (1.5 * q + 1) if q < 2 else 0.0

            def df(q):
                return -3.0 * q * (1 - q / 2) ** 2 if q < 2 else 0.0
        else:
            def f(q):
                return (1 - q / 2) ** 4 * (2 * q + 1) if q < 2 else 0.0

            def df(q):
                return -5.0 * q * (1 - q / 2) ** 3 if q < 2 else 0.0
    elif name == "wendland4":
        if dim == 1:
            def f(q):
                return (1 - q / 2) ** 5 * (2 * q * q + 2.5 * q + 1) if q < 2 else 0.0

            def df(q):
                return -3.5 * q * (1 - q / 2) ** 4 * (2.0 * q + 1.0) if q < 2 else 0.0
        else:
            def f(q):
                return (1 - q / 2) ** 6 * (35.0 / 12.0 * q * q + 3 * q + 1) if q < 2 else 0.0

            def df(q):
                return -(56.0 / 12.0) * q * (1 - q / 2) ** 5 * (2.5 * q + 1.0) if q < 2 else 0.0
    else:
        raise ValueError(f"unknown smoothing kernel {name!r}; choose one of {KERNEL_NAMES}")
    return f, df


def py_kernel(name, dim):
    """W(r, h) in plain Python: the reference the tests compare the Warp functions against."""
    f, df = _py_shape(name, dim)
    s = sigma(name, dim)

    def W(r, h):
        return s / h ** dim * f(r / h)

    def dWdr(r, h):
        return s / h ** (dim + 1) * df(r / h)

    return W, dWdr


@functools.lru_cache(maxsize=None)
def sph_kernel(name, dim, dtype):
    """Warp functions W(r, h), dW/dr(r, h) and dW/dh(r, h) for one kernel, dimension and dtype."""
    s = sigma(name, dim)
    D = dim
    # constants computed here in double precision (literal arithmetic inside a Warp function
    # would be evaluated in float32)
    c35_12 = 35.0 / 12.0
    c56_12 = 56.0 / 12.0
    # written without branches (max(., 0) for the pieces): the pair loops' q is random from pair to pair, and a
    # mispredicted branch per piece cost more than the arithmetic
    if name == "cubic":
        @wp.func
        def f(q: dtype):
            # (2 - q)_+^3 / 4 - (1 - q)_+^3: 1 - 3q^2/2 + 3q^3/4 below 1, (2 - q)^3 / 4 up to 2
            t2 = wp.max(dtype(2.0) - q, dtype(0.0))
            t1 = wp.max(dtype(1.0) - q, dtype(0.0))
            return dtype(0.25) * t2 * t2 * t2 - t1 * t1 * t1

        @wp.func
        def df(q: dtype):
            t2 = wp.max(dtype(2.0) - q, dtype(0.0))
            t1 = wp.max(dtype(1.0) - q, dtype(0.0))
            return dtype(3.0) * t1 * t1 - dtype(0.75) * t2 * t2

        @wp.func
        def ddf(q: dtype):
            t2 = wp.max(dtype(2.0) - q, dtype(0.0))
            t1 = wp.max(dtype(1.0) - q, dtype(0.0))
            return dtype(1.5) * t2 - dtype(6.0) * t1
    elif name == "wendland2":
        @wp.func
        def f(q: dtype):
            t = wp.max(dtype(1.0) - dtype(0.5) * q, dtype(0.0))
            if wp.static(D == 1):
                return t * t * t * (dtype(1.5) * q + dtype(1.0))
            else:
                return t * t * t * t * (dtype(2.0) * q + dtype(1.0))

        @wp.func
        def df(q: dtype):
            t = wp.max(dtype(1.0) - dtype(0.5) * q, dtype(0.0))
            if wp.static(D == 1):
                return dtype(-3.0) * q * t * t
            else:
                return dtype(-5.0) * q * t * t * t

        @wp.func
        def ddf(q: dtype):
            t = wp.max(dtype(1.0) - dtype(0.5) * q, dtype(0.0))
            if wp.static(D == 1):
                return dtype(3.0) * t * (q - t)
            else:
                return t * t * (dtype(7.5) * q - dtype(5.0) * t)
    elif name == "wendland4":
        @wp.func
        def f(q: dtype):
            t = wp.max(dtype(1.0) - dtype(0.5) * q, dtype(0.0))
            t2 = t * t
            if wp.static(D == 1):
                return t2 * t2 * t * (dtype(2.0) * q * q + dtype(2.5) * q + dtype(1.0))
            else:
                return t2 * t2 * t2 * (dtype(c35_12) * q * q + dtype(3.0) * q + dtype(1.0))

        @wp.func
        def df(q: dtype):
            t = wp.max(dtype(1.0) - dtype(0.5) * q, dtype(0.0))
            t2 = t * t
            if wp.static(D == 1):
                return dtype(-3.5) * q * t2 * t2 * (dtype(2.0) * q + dtype(1.0))
            else:
                return -dtype(c56_12) * q * t2 * t2 * t * (dtype(2.5) * q + dtype(1.0))

        @wp.func
        def ddf(q: dtype):
            # d/dq of q t^k (c q + 1) = t^(k-1) [t (c q + 1) - (k / 2) q (c q + 1) + c q t]
            t = wp.max(dtype(1.0) - dtype(0.5) * q, dtype(0.0))
            t2 = t * t
            if wp.static(D == 1):
                u = dtype(2.0) * q + dtype(1.0)
                return dtype(-3.5) * t2 * t * (t * u - dtype(2.0) * q * u + dtype(2.0) * q * t)
            else:
                u = dtype(2.5) * q + dtype(1.0)
                return -dtype(c56_12) * t2 * t2 * (t * u - dtype(2.5) * q * u + dtype(2.5) * q * t)
    else:
        raise ValueError(f"unknown smoothing kernel {name!r}; choose one of {KERNEL_NAMES}")

    @wp.func
    def hpow(h: dtype):
        r = h
        for _k in range(wp.static(D - 1)):
            r = r * h
        return r

    @wp.func
    def W(r: dtype, h: dtype):
        return dtype(s) * f(r / h) / hpow(h)

    @wp.func
    def Wi(r: dtype, ih: dtype):
        """W(r, 1/ih), from the inverse smoothing length (no division: for pair loops)."""
        return dtype(s) * f(r * ih) * hpow(ih)

    @wp.func
    def dWdr(r: dtype, h: dtype):
        return dtype(s) * df(r / h) / (hpow(h) * h)

    @wp.func
    def dWdh(r: dtype, h: dtype):
        q = r / h
        return -dtype(s) * (dtype(D) * f(q) + q * df(q)) / (hpow(h) * h)

    # f, df, ddf: the kernel's shape f(q) and its derivatives, W = sigma f(r / h) / h^d (pair loops that factor
    # sigma / h^d out)
    return SimpleNamespace(W=W, Wi=Wi, dWdr=dWdr, dWdh=dWdh, hpow=hpow, support=SUPPORT, name=name, f=f, df=df,
                           ddf=ddf, sigma=s)


@functools.lru_cache(maxsize=None)
def geometry(dim, dtype):
    """Minimum-image separation for boxes periodic on some axes (period 0 = not periodic)."""
    vec = vec_t(dim, dtype)

    @wp.func
    def separation(xa: vec, xb: vec, period: vec):
        d = xa - xb
        for k in range(wp.static(dim)):
            L = period[k]
            # the division only for a pair at least half a period apart along k: nearer, round(d / L) is 0
            if L > dtype(0.0) and wp.abs(d[k]) >= dtype(0.5) * L:
                d[k] = d[k] - L * wp.round(d[k] / L)
        return d

    return SimpleNamespace(separation=separation)


@functools.lru_cache(maxsize=None)
def gas(dtype):
    """One particle's equation of state, signal speed against a neighbour and time-step limit: shared by the
    gradient and force passes and by the adaptivity pass, which sets them for the particles it makes."""

    @wp.func
    def ideal_gas(ra: dtype, ea: dtype, gamma: dtype):
        """p = (gamma - 1) rho e and c = sqrt(gamma max(p, 0) / rho)."""
        pa = (gamma - dtype(1.0)) * ra * ea
        return pa, wp.sqrt(gamma * wp.max(pa, dtype(0.0)) / ra)

    @wp.func
    def signal_speed(ca: dtype, cb: dtype, vdx: dtype, r: dtype):
        """c_a + c_b - 3 min(0, v_ab . x_ab / r), the pair's signal speed."""
        return ca + cb - dtype(3.0) * wp.min(dtype(0.0), vdx / r)

    @wp.func
    def dt_limit(ha: dtype, ca: dtype, vsig: dtype, amag: dtype, cfl: dtype, dv_cfl: dtype):
        """The step one particle allows: cfl h / max(vsig, c), 0.25 sqrt(h / |a|) and (dv_cfl > 0) dv_cfl c / |a|."""
        dta = cfl * ha / wp.max(vsig, ca)
        if amag > dtype(0.0):
            dta = wp.min(dta, dtype(0.25) * wp.sqrt(ha / amag))
            if dv_cfl > dtype(0.0):
                dta = wp.min(dta, dv_cfl * ca / amag)
        return dta

    return SimpleNamespace(ideal_gas=ideal_gas, signal_speed=signal_speed, dt_limit=dt_limit)


def sym_pairs(dim):
    """The off-diagonal entries (i, j), i < j, of a packed symmetric matrix, in storage order."""
    return [(i, j) for i in range(dim) for j in range(i + 1, dim)]


def sym_size(dim):
    """Entries of a symmetric dim x dim matrix stored packed: the diagonal, then (i, j), i < j."""
    return dim * (dim + 1) // 2


def sym_t(dim, dtype):
    return wp.types.vector(sym_size(dim), dtype)


@functools.lru_cache(maxsize=None)
def sym_funcs(dim, dtype):
    """Packed symmetric matrices (Hessians, the MI1 correction matrix): 6 numbers instead of 9 in 3D,
    3 instead of 4 in 2D. Order: S[k] = M[k, k] for k < dim, then M[i, j] for the pairs i < j in
    the order (0, 1), (0, 2), (1, 2)."""
    vec = vec_t(dim, dtype)
    mat = mat_t(dim, dtype)
    sym = sym_t(dim, dtype)
    pairs = sym_pairs(dim)
    PI = [p[0] for p in pairs] + [0]
    PJ = [p[1] for p in pairs] + [0]
    npair = len(pairs)

    @wp.func
    def pack(M: mat):
        """The symmetric part of M, packed."""
        S = sym()
        for k in range(wp.static(dim)):
            S[k] = M[k, k]
        for q in range(wp.static(npair)):
            S[dim + q] = dtype(0.5) * (M[wp.static(PI[q]), wp.static(PJ[q])] + M[wp.static(PJ[q]), wp.static(PI[q])])
        return S

    @wp.func
    def unpack(S: sym):
        M = mat()
        for k in range(wp.static(dim)):
            M[k, k] = S[k]
        for q in range(wp.static(npair)):
            M[wp.static(PI[q]), wp.static(PJ[q])] = S[dim + q]
            M[wp.static(PJ[q]), wp.static(PI[q])] = S[dim + q]
        return M

    @wp.func
    def monomials(d: vec):
        """q(d) with dot(S, q(d)) = d^T M d: d_k^2, then 2 d_i d_j."""
        q = sym()
        for k in range(wp.static(dim)):
            q[k] = d[k] * d[k]
        for p in range(wp.static(npair)):
            q[dim + p] = dtype(2.0) * d[wp.static(PI[p])] * d[wp.static(PJ[p])]
        return q

    @wp.func
    def mul(S: sym, d: vec):
        """M d for the packed symmetric M."""
        r = vec()
        for k in range(wp.static(dim)):
            r[k] = S[k] * d[k]
        for q in range(wp.static(npair)):
            i = wp.static(PI[q])
            j = wp.static(PJ[q])
            r[i] = r[i] + S[dim + q] * d[j]
            r[j] = r[j] + S[dim + q] * d[i]
        return r

    return SimpleNamespace(pack=pack, unpack=unpack, monomials=monomials, mul=mul, sym=sym)


def unpack_sym_numpy(S, dim):
    """Host-side unpacking of packed symmetric matrices (..., sym_size(dim)) -> (..., dim, dim)."""
    import numpy as np
    S = np.asarray(S)
    M = np.zeros(S.shape[:-1] + (dim, dim), dtype=S.dtype)
    for k in range(dim):
        M[..., k, k] = S[..., k]
    for q, (i, j) in enumerate(sym_pairs(dim)):
        M[..., i, j] = S[..., dim + q]
        M[..., j, i] = S[..., dim + q]
    return M
