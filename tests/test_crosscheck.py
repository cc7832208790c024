"""Every neighbour-loop pass against the brute-force NumPy reference on random particle sets."""
import numpy as np
import pytest

from tests.reference import density, forces, gradients, hessians, separations
from warpsph.scene import Scene, SolverOptions
from warpsph.solver import Solver


def random_scene(dim, n, kernel, seed, order=2):
    rng = np.random.default_rng(seed)
    L = 1.0
    # a jittered lattice plus a density bump: irregular but not degenerate
    k = int(round(n ** (1.0 / dim)))
    axes = [(np.arange(k) + 0.5) / k for _ in range(dim)]
    x = np.column_stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])
    x = (x + 0.35 / k * rng.uniform(-1, 1, x.shape)) % L
    N = len(x)
    m = (1.0 / N) * rng.uniform(0.7, 1.3, N)
    v = 0.3 * rng.standard_normal((N, dim))
    e = rng.uniform(1.0, 3.0, N)
    opts = SolverOptions(kernel=kernel, reconstruction=order, energy="internal", h_tol=1e-12, h_iterations=8)
    return Scene(name="random", dim=dim, domain=tuple((0.0, L) for _ in range(dim)), periodic=(True,) * dim,
                 gamma=1.4, t_end=1.0, particles={"x": x, "v": v, "m": m, "e": e, "rho": np.full(N, 1.0)},
                 options=opts)


@pytest.mark.parametrize("dim,n,kernel,order,force_pass", [
    (1, 40, "cubic", 2, "half"), (2, 100, "cubic", 2, "half"), (2, 100, "wendland4", 1, "half"),
    (2, 144, "wendland2", 2, "half"), (3, 512, "cubic", 2, "half"),
    # the packed gather (CUDA's force pass with force_pass "packed", launched here on the CPU)
    (1, 40, "cubic", 2, "packed"), (2, 100, "wendland4", 1, "packed"), (3, 512, "cubic", 2, "packed"),
])
def test_passes_match_reference(dim, n, kernel, order, force_pass):
    sc = random_scene(dim, n, kernel, seed=dim + n, order=order)
    sc.options.update(force_pass=force_pass)
    s = Solver(sc, device="cpu")
    assert s.force_pass == force_pass
    s.initialise()
    P = s.particles.to_numpy()
    x, v, e, m, h = P["x"], P["v"], P["e"], P["m"], P["h"]
    per = sc.period
    # density and the smoothing-length constraint n (h/eta)^d = 1
    nd, rho = density(kernel, dim, x, m, h, per)
    assert np.allclose(P["rho"], rho, rtol=1e-12)
    assert np.allclose(nd * (h / sc.options.eta) ** dim, 1.0, atol=1e-9)
    C, dv, de = gradients(kernel, dim, x, v, e, m, P["rho"], h, per)
    N = len(m)
    assert np.allclose(s.derivatives_numpy()["C"][:N], C, rtol=1e-9, atol=1e-9 * np.abs(C).max())
    assert np.allclose(s.dv.numpy()[:N], dv, rtol=1e-9, atol=1e-9 * np.abs(dv).max())
    assert np.allclose(s.de.numpy()[:N], de, rtol=1e-9, atol=1e-9 * np.abs(de).max())
    assert np.allclose(P["div_v"], np.trace(dv, axis1=1, axis2=2), rtol=1e-9, atol=1e-9)
    gam = sc.gamma
    assert np.allclose(P["p"], (gam - 1) * P["rho"] * e, rtol=1e-13)
    ddv = dde = np.zeros((N, dim, dim, dim)), np.zeros((N, dim, dim))
    if order > 1:
        ddv, dde = hessians(kernel, dim, x, m, P["rho"], h, v, e, per)
        assert np.allclose(s.derivatives_numpy()["ddv"][:N], ddv, rtol=1e-8, atol=1e-8 * np.abs(ddv).max())
        assert np.allclose(s.derivatives_numpy()["dde"][:N], dde, rtol=1e-8, atol=1e-8 * np.abs(dde).max())
    else:
        ddv, dde = ddv[0], dde
    acc, dedt = forces(kernel, dim, x, v, e, m, P["rho"], h, P["p"], P["cs"], P["alpha"], C, dv, de,
                       ddv if order > 1 else np.zeros((N, dim, dim, dim)),
                       dde if order > 1 else np.zeros((N, dim, dim)), per, order=order)
    got_acc = s.acc.numpy()[:N]
    got_e = s.dedt.numpy()[:N]
    assert np.allclose(got_acc, acc, rtol=1e-8, atol=1e-9 * np.abs(acc).max())
    assert np.allclose(got_e, dedt, rtol=1e-8, atol=1e-9 * np.abs(dedt).max())
    # pairwise antisymmetry: the momentum and energy sums vanish
    assert np.abs((m[:, None] * got_acc).sum(0)).max() < 1e-12 * np.abs(m[:, None] * got_acc).sum()
    power = (m * (got_e + (v * got_acc).sum(1))).sum()
    assert abs(power) < 1e-12 * (np.abs(m * got_e).sum() + np.abs(m[:, None] * v * got_acc).sum())


@pytest.mark.parametrize("dim,n", [(1, 40), (2, 100), (3, 216)])
def test_h_envelope_matches_reference(dim, n):
    """The h envelope (h_envelope > 0) against a NumPy Jacobi sweep of h_a = max(h_a, max_b h_b - s r_ab) over
    the fluid neighbours, capped at skin times the evaluation's starting h, and the density summed at that h
    (masses spread over 8:1). The jittered lattice's h varies enough for the envelope to lift some particles."""
    sc = random_scene(dim, n, "cubic", seed=7 * dim + n)
    rng = np.random.default_rng(dim)
    sc.particles["m"] = sc.particles["m"] * np.exp(rng.uniform(np.log(1 / 8), 0, len(sc.particles["m"])))
    s_ = 0.1
    sc.options.update(h_envelope=s_, h_envelope_passes=3)
    s = Solver(sc, device="cpu")
    s.initialise()  # converges h without the envelope
    P0 = s.particles.to_numpy()
    x, m, h0 = P0["x"], P0["m"], P0["h"]
    s._density()  # Newton from the converged h (no change) and then the envelope
    P = s.particles.to_numpy()
    d = separations(x, sc.period)
    r = np.sqrt((d ** 2).sum(-1))
    near = r < 2.0 * np.maximum(h0[:, None], h0[None, :]) * sc.options.skin  # within the lists' reach
    h = h0.copy()
    for _ in range(3):
        cand = np.where(near, h[None, :] - s_ * r, -np.inf).max(1)
        h = np.minimum(np.maximum(h, cand), h0 * sc.options.skin)
    lifted = h > h0 * (1 + 1e-9)
    assert lifted.sum() >= 5 and not lifted.all()  # the test exercises the envelope
    assert np.allclose(P["h"], h, rtol=1e-12)
    _, rho = density("cubic", dim, x, m, h, sc.period)
    assert np.allclose(P["rho"], rho, rtol=1e-12)


@pytest.mark.parametrize("dim,n,order", [(1, 40, 2), (2, 100, 2), (2, 100, 0), (3, 512, 2)])
def test_half_pair_force_pass_is_the_gather_pass(dim, n, order):
    """The CPU's force pass (each pair once, kernels/forces_half.py) against CUDA's gather pass (kernels/forces.py
    mi1, run here on the CPU) on one state, with a fifth of the particles frozen buffers or ghosts (no rates of
    their own, but their pairs reach the fluid): the same rates, dE/dt and time-step limit to round-off."""
    import warp as wp
    from warpsph import stages
    from warpsph.kernels.layout import BUFFER, GHOST

    sc = random_scene(dim, n, "cubic", seed=3 * dim + n, order=order)
    s = Solver(sc, device="cpu")
    assert s.force_pass == "half"  # force_pass "auto": the CPU's pass
    s.initialise()
    p = s.particles
    tag = p.tag.numpy()
    rng = np.random.default_rng(dim)
    pick = rng.choice(p.n, p.n // 5, replace=False)
    tag[pick[::2]], tag[pick[1::2]] = BUFFER, GHOST
    p.tag.assign(tag)
    for total in (0, 1):
        s._total = total
        stages.forces(s, stages.Eval(want_dt=True, switch=False, rebuild=False, init_switch=False))
        half = s.acc.numpy()[: p.n].copy(), s.dedt.numpy()[: p.n].copy(), float(s.dt_min.numpy()[0])
        acc, dedt = wp.zeros_like(s.acc), wp.zeros_like(s.dedt)
        wp.launch(s.ki.reset_dt, dim=1, inputs=[s.dt_min, s.clock], device=s.device)
        stages.gather_forces(s, True, acc, dedt)  # CUDA's pass, launched on the CPU
        a_g, e_g = acc.numpy()[: p.n], dedt.numpy()[: p.n]
        frozen = tag[: p.n] != 0
        assert np.all(a_g[frozen] == 0) and np.all(half[0][frozen] == 0) and np.all(half[1][frozen] == 0)
        assert np.abs(a_g).max() > 0
        assert np.allclose(half[0], a_g, rtol=1e-11, atol=1e-12 * np.abs(a_g).max())
        assert np.allclose(half[1], e_g, rtol=1e-11, atol=1e-12 * np.abs(e_g).max())
        assert half[2] == pytest.approx(float(s.dt_min.numpy()[0]), rel=1e-12)


@pytest.mark.parametrize("dim,n,order", [(1, 40, 0), (2, 100, 2), (2, 100, 1), (3, 512, 0), (3, 512, 2)])
def test_packed_records_give_the_gather_pass_bit_for_bit(dim, n, order):
    """The gather pass reading every neighbour from its packed record (force_pass "packed", kernels/records.py)
    against the same pass reading the fields' own arrays, on one state with a fifth of the particles frozen
    buffers or ghosts: the same numbers summed in the same order, so the same rates, dE/dt and time-step limit bit
    for bit. A record slot read from the wrong place (two fields swapped, a row off by one) changes them."""
    import warp as wp
    from warpsph import stages
    from warpsph.estimate import device_bytes
    from warpsph.kernels.layout import BUFFER, GHOST

    out, held = {}, {}
    for fp in ("gather", "packed"):
        sc = random_scene(dim, n, "cubic", seed=5 * dim + n, order=order)
        sc.options.update(force_pass=fp)
        s = Solver(sc, device="cpu")
        s.initialise()
        held[fp] = s
        p = s.particles
        tag = p.tag.numpy()
        pick = np.random.default_rng(dim).choice(p.n, p.n // 5, replace=False)
        tag[pick[::2]], tag[pick[1::2]] = BUFFER, GHOST
        p.tag.assign(tag)
        for total in (0, 1):
            s._total = total
            acc, dedt = wp.zeros_like(s.acc), wp.zeros_like(s.dedt)
            wp.launch(s.ki.reset_dt, dim=1, inputs=[s.dt_min, s.clock], device=s.device)
            stages.gather_forces(s, True, acc, dedt)
            out[fp, total] = (acc.numpy()[: p.n], dedt.numpy()[: p.n], float(s.dt_min.numpy()[0]))
    for total in (0, 1):
        g, k = out["gather", total], out["packed", total]
        assert np.abs(g[0]).max() > 0 and np.abs(g[1]).max() > 0
        assert np.array_equal(g[0], k[0]) and np.array_equal(g[1], k[1]) and g[2] == k[2]
    # C, de and the Hessian of e live in the records' slots: the records cost their own bytes less those arrays'
    g, k = held["gather"], held["packed"]
    own = g.C.capacity + g.de.capacity + (g.dde.capacity if order > 1 else 0)
    assert device_bytes(k) - device_bytes(g) == k.rec.capacity - g.rec.capacity - own
    assert k.rec.capacity > own


def test_packed_force_pass_runs_a_scene_as_the_gather_does():
    """A whole run with walls (ghosts), an inlet and outlet, and merges (the adaptive cylinder at Mach 3, 200 steps):
    force_pass "packed" steps as "gather" does, bit for bit, through the passes that make, move and remove
    particles (the records are packed afresh every evaluation, over every particle a list may name)."""
    from warpsph.run import build_scene

    runs = {}
    for fp in ("gather", "packed"):
        sc = build_scene("cylinder", {"dx": 0.05, "adapt": True})
        sc.options.update(force_pass=fp)
        s = Solver(sc, device="cpu")
        s.initialise()
        s.advance_to(0.08)
        d = s.particles.to_numpy()
        o = np.argsort(d["id"])
        runs[fp] = ({k: d[k][o] for k in ("id", "x", "v", "rho", "e", "h")}, s.step_count, dict(s.stats))
    (a, na, sa), (b, nb, sb) = runs["gather"], runs["packed"]
    assert na == nb > 20 and sa["merges"] > 0 and sa["inflow"] > 0 and sa == sb
    for k in a:
        assert np.array_equal(a[k], b[k]), k
