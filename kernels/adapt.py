"""Adaptive resolution: reference spacing, split and merge (Sun et al. 2021, volume based), run in
parallel on the device in the manner of Haftu et al. (2022). Shock-limited shifting: kernels/shift.py.

Reference spacing (the shock indicator, the target spacing and its grading): kernels/spacing.py.

Split: a fluid particle with V = m / rho > 8 V_ref / 5 becomes 2^d daughters of mass m / 2^d at the
centres of the 2^d sub-cells of its cell (side min(V^(1/d), h / eta)), with its velocity, e, rho and switch
state and h / 2 (so that each daughter keeps the parent's h / spacing). No daughter is lighter than the mass
floor m_floor = min(f_merge rho_min ds_min^d, m_min) (rho_min, m_min: the lowest density and mass of the fluid
at the start; the solver sets it), a daughter that would be born under the merge threshold of the finest
spacing in the thinnest gas at the start: in a rarefaction V grows because the gas expands, not because the
resolution falls short, and behind a bluff body at Mach 6 the near-vacuum wake split its particles eight
generations deep (m down to 4^-8 of the free stream's) before a NaN stopped the run. Merge: a fluid particle with
V < 2 V_ref / 3 pairs with its nearest fluid neighbour if that one qualifies too and the two are
each other's nearest (mutual pairs are disjoint, so no particle merges twice in a pass; near-equal distances
are broken by id, and a pair may straddle two ranks: both see it, the smaller id's owner keeps the merged
particle); the pair becomes one particle at the centre of mass with the summed mass, the mass-weighted velocity
and the specific internal energy that keeps the total energy, and volume V_a + V_b. Daughters' ids follow
their parents' id order, so splits and merges pick the same particles and ids on any number of ranks.
Both conserve mass, momentum and total energy to round-off, and hand the leapfrog's pending rates on: the
daughters take their parent's acceleration and energy rate, a merged particle its pair's mass-weighted sums (so
the summed momentum and energy rates are kept), and split_flags bounds the next step by the daughters' h.
Slots come from prefix sums over
flags rather than atomic counters, so where each new particle lands, and so the whole run, does not
depend on thread scheduling.
"""
import functools
from types import SimpleNamespace

import warp as wp

from .common import SUPPORT, gas, geometry, module_name, vec_t
from .layout import FLUID
from .spacing import spacing_kernels
from .walls import FAR, HALF_FAR

SPLIT_FACTOR = 8.0 / 5.0
MERGE_FACTOR = 2.0 / 3.0


def merge_factor(requested=0.0):
    """V / V_ref below which a particle merges: 2/3 (Sun et al. 2021) unless `requested` > 0."""
    return float(requested) if requested > 0 else MERGE_FACTOR


def split_factor(dim, requested=0.0, merge=0.0):
    """V / V_ref above which a particle splits. The paper's 8/5 leaves daughters of a particle just
    over it at 8/5 / 2^d V_ref: 0.4 in 2D, 0.2 in 3D, below the merge threshold 2/3, so along a graded
    band particles split and merge again pass after pass. By default the threshold is raised to
    1.1 * 2^d * 2/3 where that is larger (2.93 in 2D, 5.87 in 3D; 1D keeps 8/5), so daughters are never
    born mergeable. `requested` > 0 sets it (8/5 gives the paper's rule); `merge` is the merge threshold
    (0: 2/3)."""
    if requested > 0:
        return float(requested)
    return max(SPLIT_FACTOR, 1.1 * 2 ** dim * merge_factor(merge))


@functools.lru_cache(maxsize=None)
def adapt_kernels(dim, dtype, kernel="cubic"):
    sep = geometry(dim, dtype).separation
    G = gas(dtype)
    vec = vec_t(dim, dtype)
    nd = 2 ** dim
    nd_minus_1 = nd - 1  # hoisted: in-kernel literal arithmetic is float32
    # merge pairing: squared distances within this relative margin of the nearest tie (far above the round-off
    # in which decompositions differ, far below the gaps between a lattice's neighbour rings)
    TIE = 1.0e-6 if dtype == wp.float64 else 1.0e-3
    inv_nd = 1.0 / nd
    inv_dim = 1.0 / dim
    sp = spacing_kernels(dim, dtype)
    within = sp.within
    mod = module_name(f"warpsph_adapt_{dim}d_{dtype.__name__}_{kernel}")

    @wp.func
    def vol_ratio(m: dtype, rho: dtype, ds: dtype):
        """V / V_ref with V = m / rho: the particle's own volume (rho its density), or with the mass-based measure
        its volume at the reference density (rho = rho_ref, adapt_measure = "mass")."""
        return (m / rho) / wp.pow(ds, dtype(dim))

    @wp.func
    def too_close_to_split(walls: int, wd: wp.array(dtype=dtype), m: wp.array(dtype=dtype),
                           rho: wp.array(dtype=dtype), a: int):
        """A daughter sits up to sqrt(d)/4 of the cell side from the parent: no split closer than half
        a side to a wall (the wall projection catches the rest)."""
        if walls == 0:
            return False
        return wd[a] < dtype(0.5) * wp.pow(m[a] / rho[a], dtype(inv_dim))

    @wp.func
    def clear_of_wall(k: int, xn: vec, spacing: dtype, x: wp.array(dtype=vec), wd: wp.array(dtype=dtype),
                      wn: wp.array(dtype=vec), period: vec):
        """The merged position xn lies at least half a merged spacing outside the tangent plane of
        particle k's nearest wall point, if k has one (outside that plane is outside a convex body;
        a fluid region bounded by a concave corner is convex, so the segment between two fluid
        points stays in it)."""
        if wd[k] >= dtype(HALF_FAR):
            return True
        rel = sep(xn, x[k], period)  # xn - x_k
        return wp.dot(rel, wn[k]) + wd[k] >= dtype(0.5) * spacing

    @wp.func
    def pair_key(i: wp.int64, j: wp.int64):
        """A hash of the unordered pair of ids: the same from both sides, so among tied neighbours a and b choose
        each other where their pair's key is the smallest at both (a lattice then pairs about half its
        particles; a rule by the smallest id would chain them, each choosing the next)."""
        lo = wp.min(i, j)
        hi = wp.max(i, j)
        return wp.randi(wp.rand_init(wp.int32(lo & wp.int64(2147483647)), wp.int32(hi & wp.int64(2147483647))))

    @wp.kernel(module=mod)
    def merge_partner(x: wp.array(dtype=vec), tag: wp.array(dtype=wp.int32), m: wp.array(dtype=dtype),
                      rho: wp.array(dtype=dtype), ds: wp.array(dtype=dtype), ids: wp.array(dtype=wp.int64),
                      h: wp.array(dtype=dtype), nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32),
                      period: vec, walls: int, wd: wp.array(dtype=dtype), wn: wp.array(dtype=vec), merge_v: dtype,
                      rho_ref: dtype,
                      partner: wp.array(dtype=wp.int32), partner_id: wp.array(dtype=wp.int64)):
        a = wp.tid()
        partner[a] = -1
        partner_id[a] = wp.int64(-1)
        if tag[a] != FLUID or vol_ratio(m[a], wp.where(rho_ref > dtype(0.0), rho_ref, rho[a]), ds[a]) >= merge_v:
            return
        # within the pair's kernel support only: the pairing is then the same on any lists that cover it
        best = dtype(FAR)
        for k in range(count[a]):
            b = nbr[k, a]
            if tag[b] == FLUID and within(x, h, period, a, b):
                dx = sep(x[a], x[b], period)
                best = wp.min(best, wp.dot(dx, dx))
        # the nearest fluid neighbour; distances within a relative TIE of the nearest count as equal, and among
        # them the pair key decides, so that the pairing depends neither on the particles' order nor on the
        # round-off in which decompositions differ (on a lattice the nearest neighbours tie exactly)
        lim = best * (dtype(1.0) + dtype(TIE))
        pb = int(-1)
        kb = int(0)
        for k in range(count[a]):
            b = nbr[k, a]
            if tag[b] == FLUID and within(x, h, period, a, b):
                dx = sep(x[a], x[b], period)
                if wp.dot(dx, dx) <= lim:
                    kk = pair_key(ids[a], ids[b])
                    if pb < 0 or kk < kb or (kk == kb and ids[b] < ids[pb]):
                        pb = b
                        kb = kk
        # the nearest fluid neighbour must qualify too: a pair with a third particle between them
        # would put the merged particle on top of it
        if pb >= 0:
            if vol_ratio(m[pb], wp.where(rho_ref > dtype(0.0), rho_ref, rho[pb]), ds[pb]) >= merge_v:
                pb = -1
        # next to a wall the merged particle must stay clear of it (the same test from both sides)
        if pb >= 0 and walls != 0:
            xn = x[a] - sep(x[a], x[pb], period) * (m[pb] / (m[a] + m[pb]))
            spacing = wp.pow(m[a] / rho[a] + m[pb] / rho[pb], dtype(inv_dim))
            if not (clear_of_wall(a, xn, spacing, x, wd, wn, period)
                    and clear_of_wall(pb, xn, spacing, x, wd, wn, period)):
                pb = -1
        partner[a] = pb
        if pb >= 0:
            partner_id[a] = ids[pb]

    @wp.kernel(module=mod)
    def merge_apply(partner: wp.array(dtype=wp.int32), partner_id: wp.array(dtype=wp.int64), period: vec,
                    lo: vec, s_prev: wp.array(dtype=dtype), x: wp.array(dtype=vec), v: wp.array(dtype=vec),
                    m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype),
                    e: wp.array(dtype=dtype), alpha: wp.array(dtype=dtype), ids: wp.array(dtype=wp.int64),
                    gamma: dtype, total: int, p: wp.array(dtype=dtype), cs: wp.array(dtype=dtype),
                    acc: wp.array(dtype=vec), dedt: wp.array(dtype=dtype), keep: wp.array(dtype=wp.int32)):
        # a mutual pair (each the other's choice, by id: on several ranks b may be a halo particle, whose choice
        # its owner made and the halo carries) becomes one particle in the slot of the smaller id; the other
        # slot is dropped, by this rank or by b's owner, which sees the same pair from b's side
        a = wp.tid()
        keep[a] = 1
        b = partner[a]
        if b < 0:
            return
        if partner_id[b] != ids[a]:
            return
        if ids[a] > ids[b]:
            keep[a] = 0  # absorbed by b
            return
        ma = m[a]
        mb = m[b]
        mt = ma + mb
        # centre of mass, with b's position taken next to a across a period
        xb = x[a] - sep(x[a], x[b], period)
        xn = (ma * x[a] + mb * xb) / mt
        for k in range(wp.static(dim)):
            L = period[k]
            if L > dtype(0.0):
                xn[k] = xn[k] - L * wp.floor((xn[k] - lo[k]) / L)
        va = v[a]
        vb = v[b]
        vn = (ma * va + mb * vb) / mt
        Et = ma * (e[a] + dtype(0.5) * wp.dot(va, va)) + mb * (e[b] + dtype(0.5) * wp.dot(vb, vb))
        en = Et / mt - dtype(0.5) * wp.dot(vn, vn)
        Va = ma / rho[a]
        Vb = mb / rho[b]
        x[a] = xn
        v[a] = vn
        e[a] = en
        m[a] = mt
        rho[a] = mt / (Va + Vb)
        h[a] = wp.pow(wp.pow(h[a], dtype(dim)) + wp.pow(h[b], dtype(dim)), dtype(inv_dim))
        alpha[a] = wp.max(alpha[a], alpha[b])
        s_prev[a] = (ma * s_prev[a] + mb * s_prev[b]) / mt
        pn, cn = G.ideal_gas(rho[a], en, gamma)
        p[a] = pn
        cs[a] = cn
        # the pair's summed momentum and energy rates, for the leapfrog's opening kick (dedt: dE/dt of E = e + v^2/2
        # where total != 0, else de/dt)
        an = (ma * acc[a] + mb * acc[b]) / mt
        ka = wp.where(total == 0, wp.dot(va, acc[a]), dtype(0.0))
        kb = wp.where(total == 0, wp.dot(vb, acc[b]), dtype(0.0))
        dedt[a] = (ma * (dedt[a] + ka) + mb * (dedt[b] + kb)) / mt - wp.where(total == 0, wp.dot(vn, an), dtype(0.0))
        acc[a] = an

    @wp.kernel(module=mod)
    def flagged_ids(flag: wp.array(dtype=wp.int32), scan: wp.array(dtype=wp.int32), ids: wp.array(dtype=wp.int64),
                    out: wp.array(dtype=wp.int64)):
        a = wp.tid()
        if flag[a] != 0:
            out[scan[a]] = ids[a]

    @wp.kernel(module=mod)
    def split_flags(tag: wp.array(dtype=wp.int32), m: wp.array(dtype=dtype), rho: wp.array(dtype=dtype),
                    ds: wp.array(dtype=dtype), walls: int, wd: wp.array(dtype=dtype),
                    x: wp.array(dtype=vec), h: wp.array(dtype=dtype), eta: dtype, crowd: dtype, split_f: dtype,
                    nbr: wp.array2d(dtype=wp.int32), count: wp.array(dtype=wp.int32), period: vec,
                    m_floor: dtype, rho_ref: dtype, v: wp.array(dtype=vec), cs: wp.array(dtype=dtype),
                    acc: wp.array(dtype=vec), cfl: dtype, dv_cfl: dtype, keep: wp.array(dtype=wp.int32),
                    flag: wp.array(dtype=wp.int32), ncrowd: wp.array(dtype=wp.int32), dt_min: wp.array(dtype=dtype)):
        # run after the merges and before their compaction, on the pass's lists: a merged particle is in the slot of
        # its smaller id (at the pair's centre of mass), and the slot a merge emptied (keep = 0) is passed over
        a = wp.tid()
        f = int(0)
        ra = wp.where(rho_ref > dtype(0.0), rho_ref, rho[a])
        if tag[a] == FLUID and keep[a] != 0 and vol_ratio(m[a], ra, ds[a]) > split_f and \
                m[a] * dtype(inv_nd) >= m_floor:
            if not too_close_to_split(walls, wd, m, rho, a):
                f = 1
                if crowd > dtype(0.0):
                    # daughters go to +-side/4 on every axis; where a neighbour is much closer than
                    # the cell side (a lattice squeezed along one direction, inside a shock), they
                    # would land on the neighbour's daughters: wait (such particles are being
                    # compressed and would merge again behind the shock)
                    side = wp.min(wp.pow(m[a] / rho[a], dtype(inv_dim)), h[a] / eta)
                    lim2 = crowd * crowd * side * side
                    xa = x[a]
                    crowded = int(0)
                    for k in range(count[a]):
                        b = nbr[k, a]
                        dx = sep(xa, x[b], period)
                        if wp.dot(dx, dx) < lim2 and keep[b] != 0:
                            crowded = 1
                    if crowded != 0:
                        f = 0
                        wp.atomic_add(ncrowd, 0, 1)
        if f != 0:
            # the step the daughters allow (h / 2, the parent's rates and signal speed over its neighbours, as
            # the force pass finds them): the next step starts from the carried rates, not a fresh evaluation
            xa = x[a]
            va = v[a]
            ca = cs[a]
            Ra = dtype(SUPPORT) * h[a]
            vmax = ca
            for k in range(count[a]):
                b = nbr[k, a]
                dx = sep(xa, x[b], period)
                r2 = wp.dot(dx, dx)
                R = wp.max(Ra, dtype(SUPPORT) * h[b])
                if r2 < R * R and r2 > dtype(0.0) and keep[b] != 0:
                    vmax = wp.max(vmax, G.signal_speed(ca, cs[b], wp.dot(va - v[b], dx), wp.sqrt(r2)))
            wp.atomic_min(dt_min, 0, G.dt_limit(dtype(0.5) * h[a], ca, vmax, wp.length(acc[a]), cfl, dv_cfl))
        flag[a] = f

    @wp.kernel(module=mod)
    def split_apply(flag: wp.array(dtype=wp.int32), scan: wp.array(dtype=wp.int32), order: wp.array(dtype=wp.int32),
                    n: int, id0: wp.int64,
                    eta: dtype, period: vec, lo: vec, s_prev: wp.array(dtype=dtype),
                    x: wp.array(dtype=vec), v: wp.array(dtype=vec), m: wp.array(dtype=dtype),
                    rho: wp.array(dtype=dtype), h: wp.array(dtype=dtype), e: wp.array(dtype=dtype),
                    p: wp.array(dtype=dtype), cs: wp.array(dtype=dtype), div_v: wp.array(dtype=dtype),
                    shock: wp.array(dtype=dtype), ds: wp.array(dtype=dtype), alpha: wp.array(dtype=dtype),
                    tag: wp.array(dtype=wp.int32), ids: wp.array(dtype=wp.int64), acc: wp.array(dtype=vec),
                    dedt: wp.array(dtype=dtype)):
        a = wp.tid()
        if flag[a] == 0:
            return
        # the cell side: V^(1/d), but never more than the number-density spacing h / eta (where
        # masses vary, m / rho can overstate the room a particle has)
        side = wp.min(wp.pow(m[a] / rho[a], dtype(inv_dim)), h[a] / eta)
        q = dtype(0.25) * side
        md = m[a] * dtype(inv_nd)
        hd = dtype(0.5) * h[a]
        xa = x[a]
        base = n + scan[a] * int(nd_minus_1)
        for c in range(wp.static(nd)):
            off = vec()
            for k in range(wp.static(dim)):
                bit = (c >> k) & 1
                off[k] = wp.where(bit == 1, q, -q)
            xn = xa + off
            for k in range(wp.static(dim)):
                L = period[k]
                if L > dtype(0.0):
                    xn[k] = xn[k] - L * wp.floor((xn[k] - lo[k]) / L)
            j = a
            if c > 0:
                j = base + c - 1
                v[j] = v[a]
                e[j] = e[a]
                rho[j] = rho[a]
                p[j] = p[a]
                cs[j] = cs[a]
                div_v[j] = div_v[a]
                shock[j] = shock[a]
                ds[j] = ds[a]
                alpha[j] = alpha[a]
                tag[j] = tag[a]
                s_prev[j] = s_prev[a]
                acc[j] = acc[a]  # the parent's rates (per unit mass): the daughters' opening kick
                dedt[j] = dedt[a]
                # by the parent's place among all the parents of the pass in id order, not by its slot: the
                # daughters' ids are then those of one process on any number of ranks
                ids[j] = id0 + wp.int64(order[scan[a]]) * wp.int64(nd_minus_1) + wp.int64(c - 1)
            x[j] = xn
            m[j] = md
            h[j] = hd

    return SimpleNamespace(min_div=sp.min_div, indicator=sp.indicator, target=sp.target, grade=sp.grade,
                           merge_partner=merge_partner, merge_apply=merge_apply, flagged_ids=flagged_ids,
                           split_flags=split_flags, split_apply=split_apply, nd=nd)
