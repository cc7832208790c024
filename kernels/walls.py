"""Solid walls: wall geometry queries, the ghost-particle update and the fluid's wall distance.

Geometry. Bodies are closed sets: in 1D intervals, in 2D closed polygons (counter-clockwise edges,
so the outward normal of edge a -> b is (b - a) rotated by -90 degrees), in 3D a closed triangle
mesh (a `wp.Mesh`, sign from the angle-weighted pseudo normal). A query returns the signed
distance to the nearest surface point (negative inside a body) and the outward unit normal there.
In 2D the query loops over the edges (brute force: bodies have at most a few thousand edges and
only particles with a ghost neighbour ask), in 3D Warp's BVH answers.

Ghosts (Adami et al. 2012, with the compressible extensions of Villodi & Ramachandran 2024).
Ghost particles sit at fixed places inside the bodies, filling a layer at least one kernel support
deep. Before every force evaluation each ghost takes Shepard averages over its fluid neighbours
(weights W(r, h_fluid); frozen buffer and inlet particles count as fluid) of p, e and h. Its velocity comes
from their Shepard mean and a weighted linear fit to their velocities read at the ghost's mirror image (the
default, WallOptions.ghost_velocity = "fit"): at a slip wall the mean's tangential part and the fit's normal
part, negated; at a no-slip wall the fit, negated; where the neighbours do not span every direction the fit
fades to the mean (ghost_velocity = "shepard": the mean everywhere). Its density
follows from the EOS with the averaged e and p, and its mass from its fixed volume, m = rho V. A ghost
without fluid neighbours keeps its last state.

Fluid particles with a ghost neighbour store the distance and outward normal of the nearest wall
point (`wd`, `wn`); the time integrator's shield uses them, and a negative distance (a fluid
particle inside a body) is counted in `npen`.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, geometry, mat_t, module_name, sph_kernel, vec_t
from .layout import DT, FLUID, GHOST, T, T_TARGET

FAR = 1.0e30  # "no wall nearby"
INV_DIM = {1: 1.0, 2: 0.5, 3: 1.0 / 3.0}
HALF_FAR = 0.5 * FAR
QUERY_RANGE = 4.0 * SUPPORT  # wall queries look this many h far (hoisted: in-kernel literal arithmetic is float32)


@functools.lru_cache(maxsize=None)
def geometry_query(dim, dtype):
    """wp.func query(x, seg, nseg, mesh, max_dist) -> vector(d, n_0, .., n_{dim-1})."""
    vec = vec_t(dim, dtype)
    out_t = wp.types.vector(dim + 1, dtype)

    @wp.func
    def query(x: vec, seg: wp.array(dtype=wp.vec4d), nseg: int, mesh: wp.uint64, max_dist: dtype):
        res = out_t()
        res[0] = dtype(FAR)
        if wp.static(dim == 1):
            p = wp.float64(x[0])
            best = wp.float64(FAR)
            sgn = wp.float64(1.0)
            nrm = wp.float64(1.0)
            for k in range(nseg):
                a = seg[k][0]
                b = seg[k][1]
                if p > a and p < b:
                    if p - a < b - p:
                        if p - a < best:
                            best = p - a
                            sgn = wp.float64(-1.0)
                            nrm = wp.float64(-1.0)
                    elif b - p < best:
                        best = b - p
                        sgn = wp.float64(-1.0)
                        nrm = wp.float64(1.0)
                elif p <= a:
                    if a - p < best:
                        best = a - p
                        sgn = wp.float64(1.0)
                        nrm = wp.float64(-1.0)
                elif p - b < best:
                    best = p - b
                    sgn = wp.float64(1.0)
                    nrm = wp.float64(1.0)
            if nseg > 0:
                res[0] = dtype(sgn * best)
                res[1] = dtype(nrm)
        elif wp.static(dim == 2):
            px = wp.float64(x[0])
            py = wp.float64(x[1])
            best = wp.float64(1.0e300)
            cx = wp.float64(0.0)
            cy = wp.float64(0.0)
            ex = wp.float64(0.0)
            ey = wp.float64(0.0)
            inside = int(0)
            for k in range(nseg):
                s = seg[k]
                ax = s[0]
                ay = s[1]
                bx = s[2]
                by = s[3]
                dx = bx - ax
                dy = by - ay
                L2 = dx * dx + dy * dy
                t = wp.float64(0.0)
                if L2 > wp.float64(0.0):
                    t = wp.clamp(((px - ax) * dx + (py - ay) * dy) / L2, wp.float64(0.0), wp.float64(1.0))
                qx = ax + t * dx
                qy = ay + t * dy
                d2 = (px - qx) * (px - qx) + (py - qy) * (py - qy)
                if d2 < best:
                    best = d2
                    cx = qx
                    cy = qy
                    ex = dx
                    ey = dy
                # even-odd rule with a ray towards +x
                if (ay > py) != (by > py):
                    xc = ax + (py - ay) * dx / dy
                    if px < xc:
                        inside = 1 - inside
            if nseg > 0:
                d = wp.sqrt(best)
                sgn = wp.float64(1.0)
                if inside == 1:
                    sgn = wp.float64(-1.0)
                nx = ey
                ny = -ex
                if d > wp.float64(1.0e-12) * wp.sqrt(ex * ex + ey * ey):
                    nx = sgn * (px - cx)
                    ny = sgn * (py - cy)
                ln = wp.sqrt(nx * nx + ny * ny)
                res[0] = dtype(sgn * d)
                res[1] = dtype(nx / ln)
                res[2] = dtype(ny / ln)
        else:
            if mesh != wp.uint64(0):
                p3 = wp.vec3(float(x[0]), float(x[1]), float(x[2]))
                q = wp.mesh_query_point_sign_normal(mesh, p3, float(max_dist))
                if q.result:
                    cp = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
                    r = p3 - cp
                    d = wp.length(r)
                    nv = wp.mesh_eval_face_normal(mesh, q.face)
                    if d > 1.0e-9:
                        nv = r * (q.sign / d)
                    res[0] = dtype(q.sign * d)
                    res[1] = dtype(nv[0])
                    res[2] = dtype(nv[1])
                    res[3] = dtype(nv[2])
        return res

    return query


@functools.lru_cache(maxsize=None)
def wall_kernels(dim, dtype, kernel):
    K = sph_kernel(kernel, dim, dtype)
    sep = geometry(dim, dtype).separation
    vec = vec_t(dim, dtype)
    mat = mat_t(dim, dtype)
    query = geometry_query(dim, dtype)
    inv_dim = INV_DIM[dim]
    mod = module_name(f"warpsph_walls_{dim}d_{dtype.__name__}_{kernel}")

    @wp.kernel(module=mod)
    def classify(x: wp.array(dtype=vec), seg: wp.array(dtype=wp.vec4d), nseg: int, mesh: wp.uint64,
                 max_dist: dtype, dist: wp.array(dtype=dtype), normal: wp.array(dtype=vec)):
        i = wp.tid()
        r = query(x[i], seg, nseg, mesh, max_dist)
        dist[i] = r[0]
        nv = vec()
        for k in range(wp.static(dim)):
            nv[k] = r[k + 1]
        normal[i] = nv

    @wp.func
    def has_ghost(a: int, tag: wp.array(dtype=wp.int32), nbr: wp.array2d(dtype=wp.int32),
                  count: wp.array(dtype=wp.int32)):
        near = int(0)
        for k in range(count[a]):
            if tag[nbr[k, a]] == 1:
                near = 1
                break
        return near

    @wp.func
    def store_wall(a: int, xa: vec, ha: dtype, seg: wp.array(dtype=wp.vec4d), nseg: int, mesh: wp.uint64,
                   wn: wp.array(dtype=vec), wd: wp.array(dtype=dtype)):
        """Nearest wall distance and normal of particle a into wd, wn; returns the distance."""
        r = query(xa, seg, nseg, mesh, dtype(QUERY_RANGE) * ha)
        nv = vec()
        for k in range(wp.static(dim)):
            nv[k] = r[k + 1]
        wd[a] = r[0]
        wn[a] = nv
        return r[0]

    @wp.func
    def fit_inverse(S: mat, ym: vec):
        """S^-1 for the ghost velocity fit's covariance of offsets, faded to 0 (the Shepard mean) where the fluid
        neighbours do not span every direction: by the conditioning q = det S / (tr S / d)^d (in 1D the spread
        against the centroid's offset, S / (S + y_mean^2)), the full fit from q = 1e-2, none below 1e-3 (too few
        neighbours, or all in a thin slab, as under a ghost deep in the layer), linear between: continuous in
        the neighbours' places, so that round-off is not amplified by a switch."""
        tr = wp.trace(S)
        out = mat()
        if tr > dtype(0.0):
            q = dtype(0.0)
            if wp.static(dim == 1):
                q = S[0, 0] / (S[0, 0] + ym[0] * ym[0])
            else:
                sc = tr / dtype(dim)
                sd = sc
                for _k in range(wp.static(dim - 1)):
                    sd = sd * sc
                q = wp.determinant(S) / sd
            fade = wp.clamp((q - dtype(1.0e-3)) / dtype(9.0e-3), dtype(0.0), dtype(1.0))
            if fade > dtype(0.0):
                if wp.static(dim == 1):
                    out = mat(fade / S[0, 0])
                else:
                    out = fade * wp.inverse(S)
        return out

    @wp.kernel(module=mod)
    def update(x: wp.array(dtype=vec), tag: wp.array(dtype=wp.int32), nbr: wp.array2d(dtype=wp.int32),
               count: wp.array(dtype=wp.int32), period: vec, gm1: dtype, noslip: int, fit: int,
               hlim: wp.array(dtype=dtype), skin: dtype, hmax: dtype,
               seg: wp.array(dtype=wp.vec4d), nseg: int, mesh: wp.uint64, clock: wp.array(dtype=wp.float64),
               v: wp.array(dtype=vec), e: wp.array(dtype=dtype), m: wp.array(dtype=dtype),
               rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype), vol: wp.array(dtype=dtype),
               wn: wp.array(dtype=vec), wd: wp.array(dtype=dtype), npen: wp.array(dtype=wp.int32)):
        a = wp.tid()
        if clock[T] >= clock[T_TARGET]:
            return  # a no-op step past the output time: touch nothing
        t = tag[a]
        xa = x[a]
        if t == GHOST:
            sw = dtype(0.0)
            sp = dtype(0.0)
            se = dtype(0.0)
            sh = dtype(0.0)
            sv = vec()
            # for the velocity's linear fit: the fluid neighbours' offsets y = x_b - x_a, their first and
            # second moments, the velocity's first moments, and its components' second moments
            sy = vec()
            syy = mat()
            syv = mat()
            svv = vec()
            v0 = vec()  # the first fluid neighbour's velocity: the velocity moments are taken about it
            nf = int(0)
            for k in range(count[a]):
                b = nbr[k, a]
                tb = tag[b]
                if tb != 1 and tb != 2:  # fluid, and frozen buffer or inlet particles
                    dx = sep(xa, x[b], period)
                    rr = wp.length(dx)
                    hb = h[b]
                    if rr < dtype(SUPPORT) * hb:
                        w = K.W(rr, hb)
                        vb = v[b]
                        sw += w
                        sp += w * gm1 * rho[b] * e[b]
                        se += w * e[b]
                        sh += w * hb
                        sv += w * vb
                        if fit != 0:
                            y = -dx
                            sy += w * y
                            syy += w * wp.outer(y, y)
                            if nf == 0:
                                v0 = vb
                            nf += 1
                            # about v0, so that the spread of a near-uniform stream is not the round-off
                            # of two nearly equal sums
                            dv = vb - v0
                            syv += w * wp.outer(dv, y)
                            svv += w * wp.cw_mul(dv, dv)
            if sw > dtype(0.0):
                inv = dtype(1.0) / sw
                pg = sp * inv
                eg = se * inv
                vg = sv * inv
                nrm = wn[a]
                vmir = vg  # the fluid velocity at the ghost's mirror image x_a + 2 wd_a n_a (wd: the depth)
                if fit != 0:
                    # the weighted linear fit v(y) = v_mean + B S^-1 (y - y_mean) to the fluid neighbours, read at
                    # the mirror image: the Shepard mean is its value at the neighbours' centroid, half a support
                    # out in the fluid, which hands every ghost about the same normal velocity where the fluid's
                    # grows linearly from the wall (a stagnation flow), and the gas next to the wall then reads
                    # the flow as an expansion (docs/decisions/ghost-velocity-fit.md). The fit's departure from the
                    # mean is kept within 3 of the neighbours' weighted standard deviations in each component.
                    ym = sy * inv
                    Sinv = fit_inverse(syy * inv - wp.outer(ym, ym), ym)
                    dvm = vg - v0
                    B = syv * inv - wp.outer(dvm, ym)
                    lim = vec()
                    for c in range(wp.static(dim)):
                        lim[c] = dtype(3.0) * wp.sqrt(wp.max(svv[c] * inv - dvm[c] * dvm[c], dtype(0.0)))
                    vmir = vg + wp.min(wp.max(B * (Sinv * (dtype(2.0) * wp.abs(wd[a]) * nrm - ym)), -lim), lim)
                # slip: the mean's tangential part (the fit carried there as well made a sharp leading edge fail)
                # and the mirror image's normal part, flipped; no-slip: the mirror image's velocity, flipped
                if noslip != 0:
                    vg = -vmir
                else:
                    vg = vg - (wp.dot(vg, nrm) + wp.dot(vmir, nrm)) * nrm
                rg = pg / (gm1 * eg)
                v[a] = vg
                e[a] = eg
                rho[a] = rg
                m[a] = rg * vol[a]
                # stay inside the radius the neighbour lists were built for, and within the ghost layer's
                # reach (hmax: a support no wider than the layer is deep), so that a ghost under a near-vacuum
                # wake, whose fluid h grows without bound, does not reach through the body to its other side
                h[a] = wp.min(wp.min(sh * inv, hlim[a] * skin), hmax)
        elif t == FLUID:
            if has_ghost(a, tag, nbr, count) == 0:
                wd[a] = dtype(FAR)
                return
            if store_wall(a, xa, h[a], seg, nseg, mesh, wn, wd) < dtype(0.0):
                wp.atomic_add(npen, 0, 1)

    @wp.kernel(module=mod)
    def project(tag: wp.array(dtype=wp.int32), wd: wp.array(dtype=dtype), m: wp.array(dtype=dtype),
                rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype), seg: wp.array(dtype=wp.vec4d), nseg: int,
                mesh: wp.uint64, gap: dtype, clock: wp.array(dtype=wp.float64), x: wp.array(dtype=vec),
                nproj: wp.array(dtype=wp.int32)):
        """After a stage: a fluid particle next to a wall that ended closer than `gap` local spacings
        to it (at a sharp convex corner the one-normal shield cannot see the other face) is put back
        at that distance along the surface normal. Positions only; counted in nproj."""
        a = wp.tid()
        if tag[a] != FLUID or wd[a] >= dtype(HALF_FAR) or clock[DT] == wp.float64(0.0):
            return
        xa = x[a]
        r = query(xa, seg, nseg, mesh, dtype(QUERY_RANGE) * h[a])
        target = gap * wp.pow(m[a] / rho[a], dtype(inv_dim))
        if r[0] < target:
            nv = vec()
            for k in range(wp.static(dim)):
                nv[k] = r[k + 1]
            x[a] = xa + (target - r[0]) * nv
            wp.atomic_add(nproj, 0, 1)

    return SimpleNamespace(classify=classify, update=update, query=query, project=project)
