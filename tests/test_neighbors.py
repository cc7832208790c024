"""Neighbour lists against brute force on random particle sets."""
import numpy as np
import pytest
import warp as wp

from warpsph.kernels.common import SUPPORT
from warpsph.neighbors import NeighborSearch


def brute_pairs(x, h, period, skin):
    n = len(x)
    d = x[:, None, :] - x[None, :, :]
    for k, L in enumerate(period):
        if L > 0:
            d[..., k] -= L * np.round(d[..., k] / L)
    r2 = (d ** 2).sum(-1)
    R = SUPPORT * skin * np.maximum(h[:, None], h[None, :])
    ok = (r2 < R ** 2) & ~np.eye(n, dtype=bool)
    return [set(np.nonzero(ok[a])[0].tolist()) for a in range(n)]


CASES = [
    # dim, periodic axes, lower corner (negative coordinates), h spread
    (1, (False,), (-3.7,), 3.0),
    (1, (True,), (-0.5,), 1.5),
    (2, (False, False), (-2.0, -5.0), 2.0),
    (2, (True, False), (-1.0, 0.5), 1.5),
    (2, (True, True), (-1.3, -0.2), 1.5),
    (3, (False, False, False), (-1.0, -1.0, -1.0), 2.0),
    (3, (True, False, True), (-0.5, -2.0, 3.0), 1.5),
    (3, (True, True, True), (-0.9, -0.9, -0.9), 1.3),
    # h spread over a factor 6-8 (refinement ratios, merged and split particles side by side)
    (2, (False, True), (-0.4, -1.0), 8.0),
    (3, (False, False, False), (0.3, -1.0, -2.0), 6.0),
]


@pytest.mark.parametrize("dim,periodic,lo,spread", CASES)
@pytest.mark.parametrize("dtype", [wp.float32, wp.float64])
# cells of the search radius (build_plain), of half of it (the CPU's half build), or CUDA's gather (None: the cells
# of the radius, narrowed where h spreads over more than a factor 2, kernels/grid_fine.py)
@pytest.mark.parametrize("sub", [1, 2, None])
def test_lists_match_brute_force(dim, periodic, lo, spread, dtype, sub):
    rng = np.random.default_rng(dim * 10 + sum(periodic))
    n = {1: 300, 2: 500, 3: 600}[dim]
    L = np.array([2.0, 1.7, 1.5][:dim])
    x = np.asarray(lo) + rng.uniform(0.0, 1.0, size=(n, dim)) * L
    h0 = 0.5 * (L.prod() / n) ** (1.0 / dim)
    h = h0 * rng.uniform(1.0, spread, size=n)
    # keep the periodic images unique: the search radius must stay below half a period
    period = tuple(float(L[k]) if periodic[k] else 0.0 for k in range(dim))
    skin = 1.1
    assert all(p == 0 or 2 * SUPPORT * skin * h.max() < p for p in period)
    xd = wp.array(x, dtype=wp.types.vector(dim, dtype), device="cpu")
    hd = wp.array(h, dtype=dtype, device="cpu")
    # compare with the float-rounded positions the device saw
    ref = brute_pairs(xd.numpy().astype(np.float64), hd.numpy().astype(np.float64), period, skin)
    kmax = max(256, max(len(r) for r in ref) + 8)
    # the gather with the widest cap it may be given (its default narrows the cells in 3D only)
    ns = NeighborSearch(dim, dtype, n, period, lo, L, h0, skin=skin, kmax=kmax, device="cpu", sub=sub,
                        gather=sub is None, cap=4 if sub is None else None)
    ns.update(xd, hd, n)
    if sub is None:  # the gather narrows its cells only where h spreads over more than a factor 2
        assert (int(ns.subs.numpy()[0]) > 1) == (hd.numpy().max() > 2 * hd.numpy().min())
    st, mc = ns.check()
    assert st == 0 and mc <= kmax
    got = ns.pairs_numpy(n)
    mism = [a for a in range(n) if got[a] != ref[a]]
    if dtype == wp.float64:
        assert not mism
    else:
        # float32 may differ only for pairs exactly at the radius (within rounding)
        assert len(mism) <= 2
    # symmetric lists (needed for conservation)
    for a in range(n):
        for b in got[a]:
            assert a in got[b]


@pytest.mark.parametrize("dim,periodic", [(2, (False, True)), (3, (False, False, False))])
@pytest.mark.parametrize("gather", [False, True])
def test_lists_match_brute_force_with_a_few_wide_kernels(dim, periodic, gather):
    """A near-vacuum wake beside a compressed layer: most kernels small, 3 % of them ten times wider. The CPU
    path's cells then shrink with hmax / hmin (kernels/grid.py setup) and each bucket's largest h lets a query
    skip the cells no pair can reach across: the lists must stay exactly the brute-force ones (a wide kernel
    lists the small ones around it, and they list it), with the cells narrower than the base R / 2. The same for
    CUDA's gather (run here on the CPU), whose cells start at R: in the stencil order a gather lists, with fewer
    distance tests than on cells of R."""
    from warpsph.kernels.grid import SUB_CPU
    rng = np.random.default_rng(40 + dim)
    n = {2: 1500, 3: 1500}[dim]
    L = np.array([2.0, 1.6, 1.2][:dim])
    x = rng.uniform(0.0, 1.0, size=(n, dim)) * L
    h0 = 0.6 * (L.prod() / n) ** (1.0 / dim)
    h = np.full(n, h0) * rng.uniform(1.0, 1.2, size=n)
    wide = rng.random(n) < 0.03
    h[wide] *= 10.0
    skin = 1.1
    period = tuple(float(L[k]) if periodic[k] else 0.0 for k in range(dim))
    assert all(p == 0 or 2 * SUPPORT * skin * h.max() < p for p in period)
    xd = wp.array(x, dtype=wp.types.vector(dim, wp.float64), device="cpu")
    hd = wp.array(h, dtype=wp.float64, device="cpu")
    ref = brute_pairs(x, h, period, skin)
    kmax = max(len(r) for r in ref) + 8
    ns = NeighborSearch(dim, wp.float64, n, period, (0.0,) * dim, L, h0, skin=skin, kmax=kmax, device="cpu",
                        sub=None if gather else 2, gather=gather, cap=4 if gather else None)
    ns.update(xd, hd, n)
    assert ns.check() == (0, max(len(r) for r in ref))
    assert int(ns.subs.numpy()[0]) > SUB_CPU
    got = ns.pairs_numpy(n)
    assert [a for a in range(n) if got[a] != ref[a]] == []
    if gather:  # a gather lists cell by cell of its stencil: the same lists in the same order every time
        first = ns.nbr.numpy().copy()
        ns.update(xd, hd, n)
        assert np.array_equal(ns.nbr.numpy(), first)
    assert any(len(ref[a]) > 100 for a in np.nonzero(wide)[0])  # the wide kernels do reach many


def test_the_gathers_default_cap_narrows_the_cells_by_dimension():
    """CUDA's gather, its default cap (kernels/grid.py SUB_CAP_GATHER, measured on an H100): a spread of h over a
    factor 10 narrows its cells to R / 5 in 2D (the setup's rule, ceil(hmax / 2 hmin)) and to R / 2 in 3D (the cap),
    with the brute-force lists either way."""
    rng = np.random.default_rng(9)
    for dim, want in ((2, 5), (3, 2)):
        n = 800
        L = np.array([1.5, 1.2, 1.0][:dim])
        x = rng.uniform(0.0, 1.0, size=(n, dim)) * L
        h0 = 0.6 * (L.prod() / n) ** (1.0 / dim)
        h = h0 * np.where(rng.random(n) < 0.05, 10.0, 1.0)
        ns = NeighborSearch(dim, wp.float64, n, (0.0,) * dim, (0.0,) * dim, L, h0, skin=1.1, kmax=n, device="cpu",
                            gather=True)
        ns.update(wp.array(x, dtype=wp.types.vector(dim, wp.float64), device="cpu"),
                  wp.array(h, dtype=wp.float64, device="cpu"), n)
        assert int(ns.subs.numpy()[0]) == want
        assert ns.pairs_numpy(n) == brute_pairs(x, h, (0.0,) * dim, 1.1)


def test_reorder_keeps_particles_and_sorts_cells():
    from warpsph.particles import Particles
    rng = np.random.default_rng(5)
    n = 400
    x = rng.uniform(-1, 1, size=(n, 2))
    P = Particles.from_numpy(2, "float64", "cpu", x=x, v=np.zeros((n, 2)), m=np.ones(n), h=np.full(n, 0.05),
                             e=np.ones(n))
    ns = NeighborSearch(2, wp.float64, P.capacity, (0.0, 0.0), (-1, -1), (2, 2), 0.05, device="cpu")
    ns.sort(P.x, P.h, n)
    keys = ns.keys.numpy()[:n]
    assert np.all(np.diff(keys) >= 0)
    P.permute(ns.idx)
    ns.mark_sorted(n)
    d = P.to_numpy(("x", "id"))
    assert sorted(d["id"].tolist()) == list(range(n))
    assert np.allclose(d["x"], x[d["id"]])
    ns.build(P.x, P.h, n)
    got = ns.pairs_numpy(n)
    ref = brute_pairs(d["x"], np.full(n, 0.05), (0, 0), ns.skin)
    assert got == ref


def test_period_too_short_is_reported():
    n = 20
    x = np.linspace(0, 1, n, endpoint=False)[:, None]
    ns = NeighborSearch(1, wp.float64, n, (1.0,), (0.0,), (1.0,), 0.3, device="cpu")
    ns.update(wp.array(x, dtype=wp.types.vector(1, wp.float64), device="cpu"),
              wp.array(np.full(n, 0.3), dtype=wp.float64, device="cpu"), n)
    st, _ = ns.check()
    assert st != 0 and "periodic" in ns.status_message(st)


@pytest.mark.parametrize("dim", [2, 3])
def test_prune_keeps_exactly_the_pairs_inside_the_support(dim):
    rng = np.random.default_rng(7 + dim)
    n = {2: 400, 3: 500}[dim]
    L = np.array([1.0, 1.2, 0.9][:dim])
    x = rng.uniform(0.0, 1.0, size=(n, dim)) * L
    h0 = 0.6 * (L.prod() / n) ** (1.0 / dim)
    h = h0 * rng.uniform(1.0, 1.6, size=n)
    period = (float(L[0]),) + (0.0,) * (dim - 1)
    xd = wp.array(x, dtype=wp.types.vector(dim, wp.float64), device="cpu")
    hd = wp.array(h, dtype=wp.float64, device="cpu")
    ns = NeighborSearch(dim, wp.float64, n, period, (0.0,) * dim, L, h0, skin=1.2, kmax=256, device="cpu")
    ns.update(xd, hd, n)
    before = ns.pairs_numpy(n)
    order_before = [ns.nbr.numpy()[: ns.count.numpy()[a], a].tolist() for a in range(n)]
    ns.prune(xd, hd, n)
    got = ns.pairs_numpy(n)
    ref = brute_pairs(x, h, period, 1.0)
    assert all(got[a] == ref[a] for a in range(n))
    assert sum(len(s) for s in got) < sum(len(s) for s in before)  # the skin's pairs are gone
    # list order is kept (so sums over the pruned list add the same terms in the same order)
    for a in range(0, n, 37):
        kept = [b for b in order_before[a] if b in ref[a]]
        assert ns.nbr.numpy()[: ns.count.numpy()[a], a].tolist() == kept


@pytest.mark.parametrize("dim,periodic", [(2, (True, False)), (3, (False, True, False))])
def test_lists_with_a_halo_match_brute_force(dim, periodic):
    """A rank's lists (warpsph.domains): its n particles list every particle among the first n + halo, the halo
    particles get no lists of their own. On the CPU each pair is met once and listed on both sides
    (kernels/grid_half.py), so a pair of an own particle and a halo one must be listed whichever of the two
    meets it, and halo-halo pairs not at all."""
    rng = np.random.default_rng(7 + dim)
    n, halo = {2: 400, 3: 500}[dim], {2: 150, 3: 200}[dim]
    L = np.array([2.0, 1.6, 1.3][:dim])
    x = rng.uniform(0.0, 1.0, size=(n + halo, dim)) * L
    h0 = 0.5 * (L.prod() / (n + halo)) ** (1.0 / dim)
    h = h0 * rng.uniform(1.0, 1.6, size=n + halo)
    skin = 1.1
    period = tuple(float(L[k]) if periodic[k] else 0.0 for k in range(dim))
    ref = brute_pairs(x, h, period, skin)
    kmax = max(len(r) for r in ref) + 8
    for sub in (1, 2, None):
        ns = NeighborSearch(dim, wp.float64, n + halo, period, (0.0,) * dim, L, h0, skin=skin, kmax=kmax,
                            device="cpu", sub=sub, gather=sub is None, cap=4 if sub is None else None)
        ns.update(wp.array(x, dtype=wp.types.vector(dim, wp.float64), device="cpu"),
                  wp.array(h, dtype=wp.float64, device="cpu"), n, halo=halo)
        assert ns.check() == (0, max(len(ref[a]) for a in range(n)))
        got = ns.pairs_numpy(n)
        assert [a for a in range(n) if got[a] != ref[a]] == []
        assert any(b >= n for a in range(n) for b in got[a])
        assert (ns.count.numpy()[n:n + halo] == 0).all()


def test_a_permute_reorders_in_place_and_clears_the_slots_past_the_live_ones():
    """Particles.permute (reordering by cell, compaction): new[s] = old[idx[s]] for every field and every extra
    array, each array kept (the recorded launches hold them by identity), the slots past the live ones zeroed."""
    from types import SimpleNamespace

    from warpsph.particles import Particles
    rng = np.random.default_rng(4)
    n = 10
    x = rng.uniform(size=(n, 2))
    P = Particles.from_numpy(2, device="cpu", capacity=16, x=x, m=np.arange(1.0, n + 1), id=np.arange(n) + 100)
    extra = SimpleNamespace(w=wp.array(np.arange(16, dtype=np.float64) * 2.0, dtype=wp.float64, device="cpu"))
    before = {name: getattr(P, name) for name in P.state_fields}
    keep = np.array([7, 2, 9, 0, 5, 1])  # a compaction: six kept, in this order
    P.n = len(keep)
    P.permute(wp.array(keep.astype(np.int32), dtype=wp.int32, device="cpu"), extra=[(extra, "w")])
    assert all(getattr(P, name) is before[name] for name in P.state_fields)
    d = P.to_numpy()
    assert np.array_equal(d["x"], x[keep]) and np.array_equal(d["m"], keep + 1.0)
    assert np.array_equal(d["id"], keep + 100)
    w = extra.w.numpy()
    assert np.array_equal(w[:6], keep * 2.0) and not w[6:].any()
    assert not P.x.numpy()[6:].any() and not P.m.numpy()[6:].any()


def test_a_permute_gathers_into_the_arrays_lent_to_it():
    """Particles.permute with `spare` (the solver lends its device checkpoint once the chunk stands): each field
    is gathered into the array lent for it and put back, the same answer as with its own scratch, the fields
    keep their identity, and a field nothing is lent for still gets its own scratch."""
    from warpsph.particles import Particles
    rng = np.random.default_rng(5)
    n, cap = 9, 12
    x = rng.uniform(size=(n, 2))
    keep = np.array([3, 8, 0, 6, 1])

    def build():
        return Particles.from_numpy(2, device="cpu", capacity=cap, x=x, m=np.arange(1.0, n + 1),
                                    id=np.arange(n) + 50)

    ref = build()
    ref.n = len(keep)
    ref.permute(wp.array(keep.astype(np.int32), dtype=wp.int32, device="cpu"))
    P = build()
    before = {name: getattr(P, name) for name in P.state_fields}
    lent = {name: wp.empty_like(getattr(P, name)) for name in P.state_fields if name != "m"}
    asked = []

    def spare(obj, name):
        asked.append(name)
        return lent.get(name)

    P.n = len(keep)
    P.permute(wp.array(keep.astype(np.int32), dtype=wp.int32, device="cpu"), spare=spare)
    assert sorted(asked) == sorted(P.state_fields)
    assert all(getattr(P, name) is before[name] for name in P.state_fields)
    got, want = P.to_numpy(), ref.to_numpy()
    assert all(np.array_equal(got[k], want[k]) for k in want)
    assert np.array_equal(lent["x"].numpy()[:len(keep)], x[keep])  # the gather went through the lent array
    assert not P.x.numpy()[len(keep):].any() and not P.id.numpy()[len(keep):].any()


def test_host_copies_hold_the_live_particles_only_and_are_copies():
    """Particles.to_numpy (snapshots, the auto integrator's kept states): the first n slots of each field, as host
    arrays of their own (on the CPU a view would change with the next step)."""
    from warpsph.particles import Particles
    n = 5
    x = np.arange(2.0 * n).reshape(n, 2)
    P = Particles.from_numpy(2, device="cpu", capacity=16, x=x, m=np.arange(1.0, n + 1))
    d = P.to_numpy()
    assert d["x"].shape == (n, 2) and np.array_equal(d["x"], x) and np.array_equal(d["m"], np.arange(1.0, n + 1))
    d["m"][0] = -1.0
    d["x"][1, 1] = -1.0
    assert P.m.numpy()[0] == 1.0 and P.x.numpy()[1, 1] == 3.0
    P.n = 0
    full = {k: getattr(P, k).numpy() for k in P.fields}
    for k, v in P.to_numpy().items():  # no rows cross, but each field keeps its shape and type
        assert v.shape == (0,) + full[k].shape[1:] and v.dtype == full[k].dtype, k


@pytest.mark.parametrize("dim,periodic", [(2, (True, False)), (3, (False, True, False))])
@pytest.mark.parametrize("gather", [False, True])
def test_kept_lists_hold_every_pair_within_their_reach(dim, periodic, gather):
    """List reuse (NeighborSearch(reuse=True), update(reuse=True)): after small moves the lists are kept, and they
    hold every pair (a, b) closer than SUPPORT max(reach_a, reach_b) at the new positions, reach being the largest h
    the density pass may then give (kernels/grid_reuse.py); after large moves they are built afresh, equal to
    the brute-force lists, with reach = skin h. Both list builds: the CPU's half build and CUDA's gather."""
    from warpsph.neighbors import REUSE_ROOM
    rng = np.random.default_rng(70 + dim)
    n = {2: 600, 3: 700}[dim]
    L = np.array([1.6, 1.3, 1.1][:dim])
    vec = wp.types.vector(dim, wp.float64)
    x = rng.uniform(0.0, 1.0, size=(n, dim)) * L
    h0 = 0.6 * (L.prod() / n) ** (1.0 / dim)
    h = h0 * rng.uniform(1.0, 1.5, size=n)
    skin = 1.15
    period = tuple(float(L[k]) if periodic[k] else 0.0 for k in range(dim))
    ns = NeighborSearch(dim, wp.float64, n, period, (0.0,) * dim, L, h0, skin=skin, kmax=400, device="cpu",
                        sub=None if gather else 2, gather=gather, reuse=True)

    def wrap(y):
        for k in range(dim):
            if period[k] > 0:
                y[:, k] %= period[k]
        return y

    ns.update(wp.array(x, dtype=vec, device="cpu"), wp.array(h, dtype=wp.float64, device="cpu"), n, reuse=True)
    assert ns.builds.numpy().tolist() == [1, 1]  # the first update builds
    first = ns.pairs_numpy(n)
    assert first == brute_pairs(x, h, period, skin)
    # small moves (some across a periodic boundary) and h changes of a part in 100: the lists are kept
    u = rng.standard_normal((n, dim))
    step = 0.02 * h[:, None] * u / np.linalg.norm(u, axis=1, keepdims=True)
    x1 = wrap(x + step)
    h1 = h * rng.uniform(0.99, 1.01, size=n)
    ns.update(wp.array(x1, dtype=vec, device="cpu"), wp.array(h1, dtype=wp.float64, device="cpu"), n, reuse=True)
    assert ns.builds.numpy().tolist() == [1, 2]
    assert ns.pairs_numpy(n) == first
    reach = ns.reach.numpy()[:n]
    assert np.all(reach >= REUSE_ROOM * h1) and np.all(reach < skin * h)
    needed = brute_pairs(x1, reach, period, 1.0)
    assert sum(len(s) for s in needed) > sum(len(s) for s in brute_pairs(x1, h1, period, 1.0))
    assert all(needed[a] <= first[a] for a in range(n))
    # a stream with a shear, from the build's positions: every particle moves 0.6 h along x, and the moves differ by
    # 0.01 per unit of y across the stream: the moves' cell boxes (kernels/grid_reuse.py) keep the lists, where the
    # bound d_a + D would not, and they still hold every pair in reach
    y = x[:, 1] - x[:, 1].mean()
    shear = np.zeros_like(x)
    shear[:, 0] = 0.6 * h0 + 0.01 * y
    xs = wrap(x + shear + 0.01 * h0 * rng.uniform(-1.0, 1.0, size=x.shape))
    ns2 = NeighborSearch(dim, wp.float64, n, period, (0.0,) * dim, L, h0, skin=skin, kmax=400, device="cpu",
                         sub=None if gather else 2, gather=gather, reuse=True)
    ns2.update(wp.array(x, dtype=vec, device="cpu"), wp.array(h, dtype=wp.float64, device="cpu"), n, reuse=True)
    ns2.update(wp.array(xs, dtype=vec, device="cpu"), wp.array(h, dtype=wp.float64, device="cpu"), n, reuse=True)
    assert ns2.builds.numpy().tolist() == [1, 2]
    reach = ns2.reach.numpy()[:n]
    assert np.all(reach >= REUSE_ROOM * h) and np.all(reach < skin * h)
    needed = brute_pairs(xs, reach, period, 1.0)
    assert all(needed[a] <= first[a] for a in range(n))
    # moves of 0.3 h: rebuilt, the brute-force lists at the new positions, reach back to skin h
    x2 = wrap(x1 + 15.0 * step)
    ns.update(wp.array(x2, dtype=vec, device="cpu"), wp.array(h1, dtype=wp.float64, device="cpu"), n, reuse=True)
    assert ns.builds.numpy().tolist() == [2, 3]
    assert ns.pairs_numpy(n) == brute_pairs(x2, h1, period, skin)
    assert np.array_equal(ns.reach.numpy()[:n], h1 * skin)
    # an update that may not reuse builds whatever the moves
    ns.update(wp.array(x2, dtype=vec, device="cpu"), wp.array(h1, dtype=wp.float64, device="cpu"), n)
    assert ns.builds.numpy().tolist() == [3, 4]
