"""Adaptive resolution: split and merge conserve mass, momentum and total energy to round-off, pair
particles at most once, keep ids unique, do not churn a uniform flow and do not depend on thread
scheduling."""
import numpy as np
import pytest

from warpsph.scene import Scene, SolverOptions
from warpsph.solver import Solver


def two_resolution_box(seed=0, dim=2):
    """Periodic box: left half on a lattice of spacing dx, right half of spacing 2 dx, same density,
    random velocities and energies; with ds = 1.4 dx the coarse half splits and the fine half merges."""
    rng = np.random.default_rng(seed)
    L = 1.0
    dx = L / 32
    parts = []
    for x0, s in ((0.0, dx), (0.5, 2 * dx)):
        nx = int(round(0.5 / s))
        ny = int(round(L / s))
        axes = [x0 + (np.arange(nx) + 0.5) * s] + [(np.arange(ny) + 0.5) * s] * (dim - 1)
        g = np.meshgrid(*axes, indexing="ij")
        X = np.column_stack([a.ravel() for a in g])
        parts.append((X, np.full(len(X), s ** dim)))
    x = np.vstack([p[0] for p in parts])
    m = np.concatenate([p[1] for p in parts])
    x += 0.05 * dx * rng.uniform(-1, 1, size=x.shape)
    n = len(x)
    P = {"x": x, "v": 0.3 * rng.normal(size=(n, dim)), "m": m, "rho": np.ones(n),
         "e": 1.0 + 0.5 * rng.uniform(size=n)}
    # the paper's split threshold 8/5 (V / V_ref = 2.04 here; the default would wait for 2.93)
    opts = SolverOptions(adapt=True, ds_max=1.4 * dx, ds_min=1.4 * dx, adapt_shock=False, split_factor=1.6)
    return Scene(name="box", dim=dim, particles=P, domain=((0.0, L),) * dim, periodic=(True,) * dim,
                 gamma=1.4, t_end=1.0, options=opts)


def totals(d):
    f = d["tag"] == 0
    m, v, e = d["m"][f], d["v"][f], d["e"][f]
    return m.sum(), (m[:, None] * v).sum(axis=0), np.sum(m * (e + 0.5 * np.sum(v * v, axis=1)))


def test_split_and_merge_conserve_to_round_off():
    s = Solver(two_resolution_box(), device="cpu")
    s.initialise()
    d0 = s.particles.to_numpy()
    s.adapt_pass()
    d1 = s.particles.to_numpy()
    assert s.stats["splits"] > 50 and s.stats["merges"] > 50, s.stats
    M0, P0, E0 = totals(d0)
    M1, P1, E1 = totals(d1)
    assert abs(M1 - M0) / M0 < 1e-13
    assert np.max(np.abs(P1 - P0)) / (M0 * 0.3) < 1e-13
    assert abs(E1 - E0) / E0 < 1e-13
    # count bookkeeping: each split adds 3 particles, each merge removes one
    assert s.particles.n == len(d0["m"]) + 3 * s.stats["splits"] - s.stats["merges"]
    # ids unique; every merged particle holds exactly two fine masses (nobody merged twice)
    assert len(np.unique(d1["id"])) == len(d1["id"])
    fine = (1.0 / 32) ** 2
    heavy = d1["m"][np.abs(d1["m"] - 2 * fine) < 1e-12 * fine]
    assert len(heavy) == s.stats["merges"]
    assert not np.any(d1["m"] > 2.5 * fine) or np.all(np.isclose(d1["m"][d1["m"] > 2.5 * fine], 4 * fine))


@pytest.mark.parametrize("integrator", ["rk2", "kdk"])
def test_adaptive_run_conserves_to_round_off(integrator):
    # steps and adaptivity passes together; the leapfrog carries its rates through each pass
    sc = two_resolution_box(seed=2)
    sc.options.update(integrator=integrator)
    s = Solver(sc, device="cpu")
    s.initialise()
    M0, P0, E0 = totals(s.particles.to_numpy())
    s.advance_to(0.03)
    M1, P1, E1 = totals(s.particles.to_numpy())
    assert s.stats["splits"] > 50 and s.stats["merges"] > 50, s.stats
    assert abs(M1 - M0) / M0 < 1e-13
    assert np.max(np.abs(P1 - P0)) / (M0 * 0.3) < 1e-12
    assert abs(E1 - E0) / E0 < 1e-12


def carried_rates(s):
    """The fluid's summed momentum rate, its summed total-energy rate and the scales of both."""
    n = s.particles.n
    d = s.particles.to_numpy(("m", "tag", "v"))
    f = d["tag"] == 0
    a, de, m = s.acc.numpy()[:n][f], s.dedt.numpy()[:n][f], d["m"][f]
    dE = de + (0.0 if s._total else np.sum(d["v"][f] * a, axis=1))  # dE/dt of E = e + v^2 / 2
    return (m[:, None] * a).sum(axis=0), (m * dE).sum(), np.abs(m[:, None] * a).sum(), np.abs(m * dE).sum()


def box_mid_run(seed, t, **options):
    """The two-resolution box advanced to t, its clock's target opened as inside a run (so that an evaluation
    sets the next step's bound)."""
    from warpsph.kernels.layout import T_TARGET
    sc = two_resolution_box(seed=seed)
    sc.options.update(**options)
    s = Solver(sc, device="cpu")
    s.initialise()
    s.advance_to(t)
    c = s.clock.numpy()
    c[T_TARGET] = 1.0
    s.clock.assign(c)
    return s


@pytest.mark.parametrize("energy", ["total", "internal"])
def test_a_pass_carries_the_leapfrogs_rates(energy, monkeypatch):
    """A pass hands the leapfrog's pending rates on instead of forcing a fresh evaluation: daughters take
    their parent's, a merged particle the pair's, so the summed momentum and energy rates are those of
    before to round-off; the daughters' own h bounds the next step (no longer than a fresh evaluation would
    allow, give or take 5 %); a merged particle's pressure and sound speed are those of its new state."""
    from warpsph import integrators, stages
    s = box_mid_run(3, 0.005, energy=energy)
    stages.evaluate(s, want_dt=True, switch=False)
    dt_before = float(s.dt_min.numpy()[0])
    P0, E0, sP, sE = carried_rates(s)
    s.adapt_pass()
    assert s.stats["splits"] > 50 and s.stats["merges"] > 50, s.stats
    assert not s._stale
    P1, E1, _, _ = carried_rates(s)
    assert np.max(np.abs(P1 - P0)) < 1e-14 * sP
    assert abs(E1 - E0) < 1e-14 * sE
    d = s.particles.to_numpy(("rho", "e", "p", "cs", "tag"))
    f = d["tag"] == 0
    assert np.allclose(d["p"][f], 0.4 * d["rho"][f] * d["e"][f], rtol=1e-13, atol=0)
    assert np.allclose(d["cs"][f], np.sqrt(1.4 * d["p"][f] / d["rho"][f]), rtol=1e-13, atol=0)
    dt_carried = float(s.dt_min.numpy()[0])
    assert dt_carried < dt_before  # the daughters' h is half their parents'
    stages.evaluate(s, want_dt=True, switch=False)
    dt_fresh = float(s.dt_min.numpy()[0])
    assert 0.5 * dt_fresh < dt_carried < 1.05 * dt_fresh, (dt_carried, dt_fresh)
    # and the run goes on with one evaluation per step, none after the passes (counted as Python calls: each step
    # launched from Python, not replayed from a capture)
    s.opts.capture = False
    calls = []
    real = integrators.evaluate
    monkeypatch.setattr(integrators, "evaluate", lambda *a, **k: (calls.append(1), real(*a, **k)))
    steps0 = s.step_count
    s.advance_to(0.04)
    assert s.features["adaptivity"].last >= steps0 + 2 * s.opts.adapt_every  # passes ran between the steps
    assert len(calls) == s.step_count - steps0


def test_the_pass_answers_alike_on_the_evaluations_lists_and_on_fresh_ones():
    """Between chunks the pass reuses the lists of the last evaluation (built before its Newton pass moved h,
    so they hold other pairs at their edge than lists built afresh): every kernel of the pass counts pairs within
    their kernel support, so the answer is the same, bit for bit."""
    from warpsph.integrators import step
    runs = []
    for current in (True, False):
        s = box_mid_run(5, 0.01, adapt_shock=True)
        step(s)  # a leapfrog step: its evaluation lists the particles where they are now
        if not current:
            listed = s.nb.count.numpy()[: s.particles.n].copy()
            s.update_lists()
            assert not np.array_equal(listed, s.nb.count.numpy()[: s.particles.n])  # other lists
        s._lists_current = current
        s.adapt_pass()
        runs.append((s.particles.to_numpy(), dict(s.stats), s.acc.numpy()[: s.particles.n]))
    (a, sa, acc_a), (b, sb, acc_b) = runs
    assert sa["splits"] > 20 and sa["merges"] > 20 and (sa["splits"], sa["merges"]) == (sb["splits"], sb["merges"])
    for k in a:
        assert np.array_equal(a[k], b[k]), k
    assert np.array_equal(acc_a, acc_b)


def test_adaptivity_is_deterministic():
    runs = []
    for _ in range(2):
        s = Solver(two_resolution_box(seed=1), device="cpu")
        s.initialise()
        s.advance_to(0.02)
        runs.append(s.particles.to_numpy())
    a, b = runs
    assert len(a["m"]) == len(b["m"])
    for k in ("x", "v", "e", "m", "id", "h"):
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("dim", [1, 2])
def test_uniform_flow_does_not_churn(dim):
    n = 64 if dim == 1 else 24
    dx = 1.0 / n
    axes = [(np.arange(n) + 0.5) * dx] * dim
    x = np.column_stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")])
    N = len(x)
    v = np.zeros((N, dim))
    v[:, 0] = 0.7
    P = {"x": x, "v": v, "m": np.full(N, dx ** dim), "rho": np.ones(N), "e": np.full(N, 2.5)}
    sc = Scene(name="uniform", dim=dim, particles=P, domain=((0.0, 1.0),) * dim, periodic=(True,) * dim,
               t_end=1.0, options=SolverOptions(adapt=True, adapt_every=1))
    s = Solver(sc, device="cpu")
    s.initialise()
    s.advance_to(0.2)
    passes = s.step_count
    assert passes >= 20
    for _ in range(100 - passes):
        s.adapt_pass()
    assert s.particles.n == N
    assert s.stats["splits"] == 0 and s.stats["merges"] == 0


def test_reference_spacing_grows_by_c_r_per_layer():
    """Grading: away from a refined strip, ds = ds_min + (c_r - 1) d (c_r per particle layer, paper
    II), capped at ds_max, where d is the distance to the strip (along lattice rows the chain of
    neighbours is straight, so the relaxation is exact)."""
    import warp as wp

    from warpsph.kernels.adapt import adapt_kernels
    from warpsph.neighbors import NeighborSearch
    dx, c_r, ds_min, ds_max = 1.0 / 64, 1.15, 0.5 / 64, 1.0 / 64
    nx, ny = 64, 8
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dx, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()])
    n = len(x)
    ds0 = np.where(x[:, 0] < 0.25, ds_min, ds_max)
    xd = wp.array(x, dtype=wp.vec2d, device="cpu")
    hd = wp.array(np.full(n, 1.2 * dx), dtype=wp.float64, device="cpu")
    ns = NeighborSearch(2, wp.float64, n, (0.0, ny * dx), (0.0, 0.0), (1.0, ny * dx), 1.2 * dx, device="cpu")
    ns.update(xd, hd, n)
    ka = adapt_kernels(2, wp.float64)
    src = wp.array(ds0, dtype=wp.float64, device="cpu")
    dst = wp.empty_like(src)
    tag = wp.zeros(n, dtype=wp.int32, device="cpu")
    period = wp.vec2d(0.0, ny * dx)
    for _ in range(8):
        wp.launch(ka.grade, dim=n, inputs=[xd, hd, tag, ns.nbr, ns.count, period, c_r, src, dst], device="cpu")
        src, dst = dst, src
    got = src.numpy()
    edge = x[ds0 == ds_min, 0].max()
    want = np.minimum(ds_max, np.where(x[:, 0] <= edge, ds_min, ds_min + (c_r - 1) * (x[:, 0] - edge)))
    assert np.allclose(got, want, rtol=0, atol=1e-14)
    # and the band is (ds_max - ds_min) / (c_r - 1) wide: 3.3 spacings here, not more
    graded = (got > ds_min) & (got < ds_max)
    assert np.ptp(x[graded, 0]) < (ds_max - ds_min) / (c_r - 1)


def _lattice_box(sx, sy, n=16, ds_scale=1.0):
    """Periodic 2D lattice of spacings (sx, sy), density 1, at rest; ds_max = ds_min = ds."""
    X, Y = np.meshgrid((np.arange(n) + 0.5) * sx, (np.arange(n) + 0.5) * sy, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()])
    N = len(x)
    P = {"x": x, "v": np.zeros((N, 2)), "m": np.full(N, sx * sy), "rho": np.ones(N), "e": np.full(N, 2.5)}
    ds = ds_scale * np.sqrt(sx * sy)
    return Scene(name="lattice", dim=2, particles=P, domain=((0.0, n * sx), (0.0, n * sy)), periodic=(True, True),
                 t_end=1.0, options=SolverOptions(adapt=True, adapt_shock=False, adapt_merge=False, ds_max=ds,
                                                  ds_min=ds))


def test_squeezed_lattice_defers_splits_that_would_stack_daughters():
    """Daughters go to +-side/4 on each axis. On a lattice squeezed 2.5:1 (as inside a shock) the
    daughters of neighbours along the short axis would sit 0.13 side apart, a quarter of the
    daughters' own spacing (side / 2); such splits wait. The same volume on a square lattice splits."""
    V = 0.05 ** 2
    ds_scale = 0.5  # V / V_ref = 4: above the split threshold
    s = Solver(_lattice_box(np.sqrt(V), np.sqrt(V), ds_scale=ds_scale), device="cpu")
    s.initialise()
    s.adapt_pass()
    assert s.stats["splits"] == 256 and s.stats["splits_deferred"] == 0
    sx, sy = np.sqrt(V / 2.5), np.sqrt(V * 2.5)
    s = Solver(_lattice_box(sx, sy, ds_scale=ds_scale), device="cpu")
    s.initialise()
    s.adapt_pass()
    assert s.stats["splits"] == 0 and s.stats["splits_deferred"] == 256
    # with the check off the squeezed lattice splits, and its closest pair is then 0.13 side apart
    sc = _lattice_box(sx, sy, ds_scale=ds_scale)
    sc.options.split_crowd = 0.0
    s = Solver(sc, device="cpu")
    s.initialise()
    s.adapt_pass()
    assert s.stats["splits"] == 256
    x = s.particles.to_numpy()["x"]
    d = x[:, None, :] - x[None, :, :]
    L = np.array([16 * sx, 16 * sy])
    d -= L * np.round(d / L)
    r = np.sqrt((d ** 2).sum(-1)) + np.eye(len(x))
    assert r.min() < 0.15 * np.sqrt(V)


@pytest.mark.parametrize("dim", [2, 3])
def test_daughters_are_not_born_mergeable(dim):
    """A particle just over the split threshold must not leave daughters under the merge threshold
    (with the paper's 8/5 and 2^d daughters they would be at 0.4 V_ref in 2D, 0.2 in 3D, and merge on
    the next pass): split a lattice at V / V_ref just over the default threshold, then a second pass
    merges nothing."""
    from warpsph.kernels.adapt import MERGE_FACTOR, split_factor
    f = split_factor(dim)
    assert f / 2 ** dim > MERGE_FACTOR and split_factor(1) == 1.6 and split_factor(dim, 1.6) == 1.6
    n = 12 if dim == 2 else 6
    dx = 1.0 / n
    axes = [(np.arange(n) + 0.5) * dx] * dim
    x = np.column_stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")])
    N = len(x)
    P = {"x": x, "v": np.zeros((N, dim)), "m": np.full(N, dx ** dim), "rho": np.ones(N), "e": np.full(N, 2.5)}
    ds = dx / (1.02 * f) ** (1.0 / dim)
    sc = Scene(name="box", dim=dim, particles=P, domain=((0.0, 1.0),) * dim, periodic=(True,) * dim, t_end=1.0,
               options=SolverOptions(adapt=True, adapt_shock=False, ds_max=ds, ds_min=ds))
    s = Solver(sc, device="cpu")
    s.initialise()
    s.adapt_pass()
    assert s.stats["splits"] == N
    s.initialise()
    s.adapt_pass()
    assert s.stats["merges"] == 0 and s.stats["splits"] == N


def test_merge_factor_sets_the_merge_threshold():
    """A lattice at V / V_ref = 0.6 merges under the default 2/3 (its nearest neighbours tie exactly: the pair key
    pairs 42 of 144, where choosing the smallest id among the ties chains them and pairs one) and not with
    merge_factor = 0.5;
    a split threshold under twice the merge threshold (a merged pair would split again) is refused."""
    from warpsph.errors import WarpsphError
    n, dim = 12, 2
    dx = 1.0 / n
    axes = [(np.arange(n) + 0.5) * dx] * dim
    x = np.column_stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")])
    N = len(x)
    P = {"x": x, "v": np.zeros((N, dim)), "m": np.full(N, dx ** dim), "rho": np.ones(N), "e": np.full(N, 2.5)}
    ds = dx / np.sqrt(0.6)
    merges = {}
    for mf in (0.0, 0.5):
        sc = Scene(name="box", dim=dim, particles=P, domain=((0.0, 1.0),) * dim, periodic=(True,) * dim, t_end=1.0,
                   options=SolverOptions(adapt=True, adapt_shock=False, ds_max=ds, ds_min=ds, merge_factor=mf))
        s = Solver(sc, device="cpu")
        s.initialise()
        s.adapt_pass()
        merges[mf] = s.stats["merges"]
    assert merges[0.0] > N // 4 and merges[0.5] == 0, merges
    with pytest.raises(WarpsphError, match="split_factor=1.2"):
        SolverOptions(adapt=True, merge_factor=0.7, split_factor=1.2).validate()
    with pytest.raises(WarpsphError, match="merge_factor=1.5"):
        SolverOptions(adapt=True, merge_factor=1.5).validate()


def test_refine_boxes_split_what_lies_inside_and_nothing_else():
    """refine_boxes sets ds = ds_min inside each box: with ds_min = dx / 2 every particle inside splits in
    the first pass, and the graded target of its neighbours outside (ds_min + (c_r - 1) dx = 0.65 dx) is
    above the split threshold's 0.58 dx, so nothing outside does."""
    n = 24
    dx = 1.0 / n
    X, Y = np.meshgrid((np.arange(n) + 0.5) * dx, (np.arange(n) + 0.5) * dx, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()])
    N = len(x)
    P = {"x": x, "v": np.zeros((N, 2)), "m": np.full(N, dx * dx), "rho": np.ones(N), "e": np.full(N, 2.5)}
    boxes = ((0.2, 0.3, 0.45, 0.5), (0.7, 0.1, 0.9, 0.2))
    opts = SolverOptions(adapt=True, adapt_shock=False, adapt_merge=False, ds_max=dx, ds_min=0.5 * dx,
                         refine_boxes=tuple((b[:2], b[2:]) for b in boxes))
    sc = Scene(name="boxes", dim=2, particles=P, domain=((0.0, 1.0), (0.0, 1.0)), periodic=(True, True),
               t_end=1.0, options=opts)
    s = Solver(sc, device="cpu")
    s.initialise()
    s.adapt_pass()
    inside = np.zeros(N, dtype=bool)
    for x0, y0, x1, y1 in boxes:
        inside |= (x[:, 0] >= x0) & (x[:, 0] <= x1) & (x[:, 1] >= y0) & (x[:, 1] <= y1)
    assert inside.sum() > 20
    assert s.stats["splits"] == inside.sum()
    d = s.particles.to_numpy()
    fine = d["m"] < 0.5 * dx * dx
    assert fine.sum() == 4 * inside.sum()
    # every daughter lies within a quarter spacing (per axis) of a box
    near = np.zeros(len(d["m"]), dtype=bool)
    q = 0.25 * dx + 1e-12
    for x0, y0, x1, y1 in boxes:
        near |= (d["x"][:, 0] >= x0 - q) & (d["x"][:, 0] <= x1 + q) & (d["x"][:, 1] >= y0 - q) & (d["x"][:, 1] <= y1 + q)
    assert np.all(near[fine])


@pytest.mark.parametrize("text, match", [("0 0 1", "needs lo and hi corners"), ("0 0 1 x", "not a list of numbers"),
                                         ("0.5 0 0.4 1", "lo >= hi")])
def test_refine_boxes_are_validated(text, match):
    """Boxes are (lo, hi) pairs in the API; the command line's text is read by warpsph.params.parse_boxes. Bad
    boxes, either way, end in an error that names them."""
    from warpsph.errors import WarpsphError
    from warpsph.params import parse_boxes
    with pytest.raises(WarpsphError, match=match):
        SolverOptions(adapt=True, refine_boxes=parse_boxes(text)).validate()
    with pytest.raises(WarpsphError, match="needs lo and hi"):
        SolverOptions(adapt=True, refine_boxes=parse_boxes("0 0 0 1 1 1")).boxes(2)
    with pytest.raises(WarpsphError, match="pairs of corners"):
        SolverOptions(adapt=True, refine_boxes="0 0 1 1").validate()
    with pytest.raises(WarpsphError, match="pairs of corners"):
        SolverOptions().update(adapt=True, refine_boxes="0 0 1 1")
    with pytest.raises(WarpsphError, match="not a .lo, hi. pair"):
        SolverOptions(adapt=True, refine_boxes=((0, 0, 1),)).validate()
    assert parse_boxes("0 0 1 1; 2,2 3,3") == (((0.0, 0.0), (1.0, 1.0)), ((2.0, 2.0), (3.0, 3.0)))
    assert parse_boxes((0, 0, 1, 1)) == (((0.0, 0.0), (1.0, 1.0)),)


def test_splits_stop_at_the_mass_floor_in_a_rarefaction():
    """A particle whose volume grows because its gas expands (a near-vacuum wake) does not split again and
    again: no daughter is lighter than a particle at the merge threshold of ds_min in the thinnest gas at the
    start (2/3 rho_min ds_min^d here). The lattice (V = 4 V_ref) splits once into daughters of rho ds_min^d;
    then the gas rarefies 16-fold (V / V_ref = 16, above the split threshold) and nothing splits. Without the
    floor the daughters split again, and behind a Mach 6 cylinder eight generations deep."""
    s = Solver(_lattice_box(0.05, 0.05, ds_scale=0.5), device="cpu")
    s.initialise()
    s.adapt_pass()
    assert s.stats["splits"] == 256
    p = s.particles
    rho = p.rho.numpy()[: p.n].copy()
    p.set_numpy(p.n, rho=rho / 16.0)
    s.adapt_pass()
    assert s.stats["splits"] == 256 and p.n == 4 * 256
    # the same rarefied daughters split when the floor is lowered (the rule, not the threshold, holds them)
    s.adaptivity.m_floor = 0.0
    s.adapt_pass()
    assert s.stats["splits"] > 256


def test_mass_measure_refines_compressed_gas_and_leaves_rarefied_gas():
    """adapt_measure "mass": split and merge compare m / rho_ref (rho_ref the initial fluid's median density)
    with ds^d instead of the particle's volume m / rho. Gas compressed 4-fold at ds = ds_max / 2 holds V = V_ref
    by volume and does not split; by mass V = 4 V_ref and it splits. Rarefied 4-fold at ds = ds_max (by volume
    4 V_ref: a split, without the mass floor) it stays whole by mass; and by mass a compressed daughter (V = V_ref / 4 by volume, below
    the merge bound) does not merge."""
    for measure, splits_compressed, splits_rarefied in (("volume", 0, 256), ("mass", 256, 0)):
        sc = _lattice_box(0.05, 0.05, ds_scale=0.5)
        sc.options.update(adapt_measure=measure)
        s = Solver(sc, device="cpu")
        s.initialise()
        p = s.particles
        rho = p.rho.numpy()[: p.n].copy()
        p.set_numpy(p.n, rho=4.0 * rho)
        s.adapt_pass()
        assert s.stats["splits"] == splits_compressed, measure
        sc = _lattice_box(0.05, 0.05, ds_scale=1.0)
        sc.options.update(adapt_measure=measure)
        s = Solver(sc, device="cpu")
        s.initialise()
        p = s.particles
        p.set_numpy(p.n, rho=0.25 * p.rho.numpy()[: p.n].copy())
        s.adaptivity.m_floor = 0.0  # the measure itself, not the rarefaction's mass floor
        s.adapt_pass()
        assert s.stats["splits"] == splits_rarefied, measure
    # by mass, compressed daughters stay: no merge where the volume measure would merge them
    sc = _lattice_box(0.05, 0.05, ds_scale=0.5)
    sc.options.update(adapt_measure="mass", adapt_merge=True)
    s = Solver(sc, device="cpu")
    s.initialise()
    s.adapt_pass()
    assert s.stats["splits"] == 256
    p = s.particles
    p.set_numpy(p.n, rho=4.0 * p.rho.numpy()[: p.n].copy())
    s.adapt_pass()
    assert s.stats["merges"] == 0 and p.n == 1024
    with pytest.raises(Exception, match="adapt_measure='area' must be"):
        SolverOptions(adapt=True, adapt_measure="area").validate()


def test_adaptive_answer_does_not_depend_on_the_particles_order():
    """Splits and merges pick the same particles and give the same ids whatever order the particles are given
    in: the double Mach reflection with shock adaptivity (ny = 20, about 150 steps, hundreds of splits and merges)
    run twice, the second time with its particles shuffled (ids kept), holds the same particles by id and the
    same state to 1e-10. Ties between equally near neighbours (a lattice's) go by a key of the pair's ids, not by
    memory order, and daughters are numbered in their parents' id order (on several ranks as on one process)."""
    from tests.mi_helpers import shuffle_particles
    from warpsph.run import build_scene
    out, stats = [], []
    for seed in (None, 3):
        sc = build_scene("double_mach", {"ny": 20, "adapt": True, "adapt_shock": True})
        sc.t_end = 0.03
        shuffle_particles(sc.particles, seed)
        s = Solver(sc, device="cpu")
        s.advance_to(sc.t_end)
        d = s.particles.to_numpy()
        o = np.argsort(d["id"])
        out.append({k: d[k][o] for k in ("id", "x", "v", "rho", "e", "h")})
        stats.append((s.stats["splits"], s.stats["merges"], s.step_count))
    assert stats[0] == stats[1] and stats[0][0] > 100 and stats[0][1] > 300 and stats[0][2] >= 100, stats
    assert np.array_equal(out[0]["id"], out[1]["id"])
    for k in ("x", "v", "rho", "e", "h"):
        assert np.max(np.abs(out[0][k] - out[1][k])) <= 1e-10 * np.max(np.abs(out[0][k])), k
