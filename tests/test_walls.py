"""Solid walls: geometry queries, the ghost update, the shield, and reflected shocks against exact."""
import math
import os

import numpy as np
import pytest

from tests.conftest import SCENES
from warpsph.bodies import (Interval, Polygon, TriMesh, Walls, biconvex, circle, particles_with_walls, ramp,
                            rectangle)
from warpsph.exact.shocks import reflected_shock, theta_beta_mach
from warpsph.kernels.common import py_kernel
from warpsph.run import build_scene, load_scene_module
from warpsph.scene import Scene, SolverOptions
from warpsph.solver import Solver


def _segment_sdf(pts, polys):
    """NumPy brute force: signed distance (negative inside) and outward normal to polygons."""
    best = np.full(len(pts), np.inf)
    cp = np.zeros_like(pts)
    inside = np.zeros(len(pts), dtype=bool)
    for poly in polys:
        for ax, ay, bx, by in poly.segments():
            a, b = np.array([ax, ay]), np.array([bx, by])
            t = np.clip(((pts - a) @ (b - a)) / np.dot(b - a, b - a), 0, 1)
            q = a + t[:, None] * (b - a)
            d = np.linalg.norm(pts - q, axis=1)
            better = d < best
            best[better] = d[better]
            cp[better] = q[better]
        inside ^= poly.contains(pts)
    sgn = np.where(inside, -1.0, 1.0)
    nrm = (pts - cp) * sgn[:, None] / np.maximum(best, 1e-300)[:, None]
    return sgn * best, nrm


@pytest.mark.parametrize("shape", ["ramp", "biconvex", "circle", "two"])
def test_polygon_query_matches_brute_force(shape):
    polys = {"ramp": [ramp(0.5, 15.0, -1.0, 2.0, 1.0)],
             "biconvex": [biconvex(1.0, 0.1, 5.0, (0.2, 0.1), n=120)],
             "circle": [circle((0.3, -0.2), 0.4, 90)],
             "two": [rectangle((-1, -1), (-0.2, 0.0)), circle((0.6, 0.5), 0.3, 60)]}[shape]
    walls = Walls(polys, 2)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1.2, 1.5, size=(3000, 2))
    d, n = walls.query(pts)
    dr, nr = _segment_sdf(pts, polys)
    assert np.max(np.abs(d - dr)) < 1e-12
    far = np.abs(dr) > 1e-6
    assert np.max(np.abs(n[far] - nr[far])) < 1e-9
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)


def test_polygon_orientation_and_bad_input():
    cw = Polygon([(0, 0), (0, 1), (1, 1), (1, 0)])
    assert cw.area == pytest.approx(1.0)
    d, n = Walls([cw], 2).query(np.array([[0.5, 1.2], [0.5, 0.9]]))
    assert d[0] == pytest.approx(0.2) and n[0] == pytest.approx([0, 1])
    assert d[1] == pytest.approx(-0.1) and n[1] == pytest.approx([0, 1])
    with pytest.raises(Exception, match="at least 3 vertices"):
        Polygon([(0, 0), (1, 1)])
    with pytest.raises(Exception, match="zero area"):
        Polygon([(0, 0), (1, 1), (2, 2)])
    with pytest.raises(Exception, match="is 2D but the scene is 1D"):
        Walls([cw], 1)


def test_interval_query():
    walls = Walls([Interval(-5.0, 0.0), Interval(1.0, 3.0)], 1)
    x = np.array([[-0.3], [0.2], [0.9], [1.4], [2.9], [3.5]])
    d, n = walls.query(x)
    assert np.allclose(d, [-0.3, 0.2, 0.1, -0.4, -0.1, 0.5])
    assert np.allclose(n[:, 0], [1, 1, -1, -1, 1, 1])


def test_mesh_query_box():
    # unit cube [0, 1]^3 as 12 triangles, with a consistent winding (orientation fixed by the class)
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    f = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5],
                  [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    walls = Walls([TriMesh(v, f)], 3)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.5, 1.5, size=(2000, 3))
    d, n = walls.query(pts, max_dist=10.0)
    q = np.abs(pts - 0.5) - 0.5
    out = np.linalg.norm(np.maximum(q, 0), axis=1)
    ins = np.minimum(np.max(q, axis=1), 0)
    ref = out + ins
    assert np.max(np.abs(d - ref)) < 1e-5
    # normals point out of the body along the gradient of the distance
    eps = 1e-4
    ok = np.abs(ref) > 1e-3
    step = pts[ok] + eps * n[ok]
    q2 = np.abs(step - 0.5) - 0.5
    d2 = np.linalg.norm(np.maximum(q2, 0), axis=1) + np.minimum(np.max(q2, axis=1), 0)
    assert np.all(d2 > ref[ok])


def _ghost_scene(dim, slip=True, seed=0):
    """A jittered fluid block next to a wall, with random states (for the ghost update check)."""
    dx, eta = 0.05, 1.2
    if dim == 1:
        walls = Walls([Interval(1.0, 5.0)], 1, slip=slip)
        P = particles_with_walls(walls, (0.0,), (1.0,), dx, eta, 1.0, 2.0)
    else:
        walls = Walls([ramp(0.5, 20.0, -1.0, 2.0, 1.0)], 2, slip=slip)
        P = particles_with_walls(walls, (0.0, 0.0), (1.0, 0.6), dx, eta, 1.0, 2.0)
    rng = np.random.default_rng(seed)
    f = P["tag"] == 0
    nf = int(f.sum())
    P["v"][f] = rng.normal(size=(nf, dim))
    P["e"][f] = 1.0 + rng.uniform(size=nf)
    P["m"][f] *= 1.0 + 0.2 * rng.uniform(size=nf)
    domain = tuple((float(P["x"][:, k].min() - dx), float(P["x"][:, k].max() + dx)) for k in range(dim))
    return Scene(name="ghosts", dim=dim, particles=P, domain=domain, walls=walls, gamma=1.4, t_end=1.0,
                 options=SolverOptions(eta=eta))


def _velocity_fit(y, v, w, y_mirror):
    """NumPy reference of the ghost velocity rule: a weighted least-squares plane v = c + G y through the fluid
    neighbours at offsets y, read at the ghost's mirror image, its departure from the Shepard mean faded out as the
    offsets' covariance turns singular and kept within 3 weighted standard deviations."""
    k = w > 0
    y, v, w = y[k], v[k], w[k]
    dim = y.shape[1]
    mean = (w @ v) / w.sum()
    ym = (w @ y) / w.sum()
    cov = np.cov(y.T, aweights=w, bias=True).reshape(dim, dim)
    if np.trace(cov) <= 0:  # one neighbour, or several at one place
        q = 0.0
    elif dim == 1:
        q = cov[0, 0] / (cov[0, 0] + ym[0] ** 2)
    else:
        q = np.linalg.det(cov) / (np.trace(cov) / dim) ** dim
    fade = np.clip((q - 1e-3) / 9e-3, 0.0, 1.0)
    if fade == 0:
        return mean
    X = np.hstack([np.ones((len(y), 1)), y]) * np.sqrt(w)[:, None]
    coef = np.linalg.lstsq(X, v * np.sqrt(w)[:, None], rcond=None)[0]
    lim = 3 * np.sqrt(np.maximum((w @ (v * v)) / w.sum() - mean ** 2, 0))
    # the plane's value at the centroid is the mean: its departure from it, faded
    return mean + np.clip(fade * ((y_mirror - ym) @ coef[1:]), -lim, lim)


@pytest.mark.parametrize("dim,slip", [(1, True), (2, True), (2, False)])
def test_ghost_update_matches_numpy(dim, slip):
    sc = _ghost_scene(dim, slip)
    s = Solver(sc, device="cpu")
    s.initialise()
    d = s.particles.to_numpy()
    x, tag = d["x"], d["tag"]
    f, g = tag == 0, tag == 1
    W = py_kernel("cubic", dim)[0]
    p_f = 0.4 * d["rho"] * d["e"]
    worst = 0.0
    checked = fitted = 0
    gi = np.nonzero(g)[0]
    for i in gi[:: max(1, len(gi) // 40)]:
        r = np.linalg.norm(x[f] - x[i], axis=1)
        hb = d["h"][f]
        w = np.array([W(rr, hh) for rr, hh in zip(r, hb)])
        if w.sum() == 0:
            continue
        checked += 1
        pg = np.dot(w, p_f[f]) / w.sum()
        eg = np.dot(w, d["e"][f]) / w.sum()
        nrm = d["wn"][i]
        mean = (w @ d["v"][f]) / w.sum()
        at_mirror = _velocity_fit(x[f] - x[i], d["v"][f], w, 2 * abs(d["wd"][i]) * nrm)
        fitted += bool(np.linalg.norm(at_mirror - mean) > 1e-6)
        vg = -at_mirror if not slip else mean - (np.dot(mean, nrm) + np.dot(at_mirror, nrm)) * nrm
        rg = pg / (0.4 * eg)
        worst = max(worst, abs(d["e"][i] - eg) / eg, abs(d["rho"][i] - rg) / rg,
                    np.max(np.abs(d["v"][i] - vg)), abs(d["m"][i] - rg * d["vol"][i]) / (rg * d["vol"][i]))
    assert checked >= min(5, len(gi) // 2)
    assert fitted >= checked // 3  # the fit, not only its Shepard fallback, is what is checked
    assert worst < 1e-9, worst
    # every fluid particle's wall distance and normal are those of the geometry
    near = f & (d["wd"] < 1e29)
    dref, nref = sc.walls.query(x[near])
    assert near.sum() >= 2
    assert np.allclose(d["wd"][near], dref, atol=1e-12) and np.allclose(d["wn"][near], nref, atol=1e-9)


def _potential_flow_divergence(ghost_velocity, dx=0.02, R=0.2):
    """div v (MI1's gradient pass) of the fluid next to a circle in the incompressible potential flow past it
    (divergence-free and tangent to the wall), in units of U / dx, by distance band and angle from the nose."""
    walls = Walls([circle((0.0, 0.0), R, 200)], 2, slip=True)
    P = particles_with_walls(walls, (-0.5, -0.5), (0.5, 0.5), dx, 1.2, 1.0, 2.0)
    x = P["x"]
    r2 = np.sum(x * x, axis=1)[:, None]
    ex = np.array([1.0, 0.0])
    f = P["tag"] == 0
    P["v"][f] = (ex + R * R * (ex / r2 - 2 * x[:, :1] * x / r2 ** 2))[f]
    domain = tuple((float(x[:, k].min() - dx), float(x[:, k].max() + dx)) for k in range(2))
    sc = Scene(name="potential", dim=2, particles=P, domain=domain, walls=walls, gamma=1.4, t_end=1.0,
               options=SolverOptions(eta=1.2, ghost_velocity=ghost_velocity))
    s = Solver(sc, device="cpu")
    s.initialise()
    d = s.particles.to_numpy()
    fl = d["tag"] == 0
    r = np.linalg.norm(d["x"], axis=1)
    nose = -d["x"][:, 0] / r
    div = d["div_v"] * dx
    first = fl & (r - R < 0.5 * dx)
    return div[first & (nose > 0.8)], div[first], div[fl & (r - R > 2.5 * dx)]


def test_ghost_velocity_fit_keeps_a_curved_walls_flow_divergence_free():
    """The flow past a cylinder is divergence-free and tangent to the wall. With ghosts that take the fluid's
    Shepard mean velocity the first fluid layer reads a divergence of 0.037 U / dx at the nose (the stagnation
    flow as an expansion, which cooled the gas there in the bow-shock runs) and of the opposite sign at the
    rear; the fitted ghost velocity cuts it to 0.001 (docs/decisions/ghost-velocity-fit.md)."""
    nose, first, bulk = _potential_flow_divergence("fit")
    nose_s, first_s, _ = _potential_flow_divergence("shepard")
    assert nose.size >= 4 and first.size >= 12
    assert np.max(np.abs(bulk)) < 1e-3  # away from the wall the lattice's own error
    assert abs(np.mean(nose)) < 0.005 and np.max(np.abs(first)) < 0.03
    assert abs(np.mean(nose_s)) > 0.03 and np.max(np.abs(first_s)) > 0.03


def test_lattice_split_is_uniform_next_to_a_slanted_wall():
    """Fluid and ghosts from one lattice: the summation density at the wall is the bulk's."""
    sc = _ghost_scene(2)
    P = sc.particles
    P["v"][:] = 0
    P["e"][:] = 1.0
    P["m"][:] = 1.0 * 0.05 ** 2
    s = Solver(sc, device="cpu")
    s.initialise()
    d = s.particles.to_numpy()
    f = d["tag"] == 0
    inner = f & (d["x"][:, 0] > 0.15) & (d["x"][:, 0] < 0.85) & (d["x"][:, 1] < 0.45)
    assert np.max(np.abs(d["rho"][inner] - 1.0)) < 5e-3
    assert np.max(np.abs(d["p"][inner] - d["p"][inner].mean())) < 5e-3


WALL_SHOCK = os.path.join(SCENES, "wall_shock.py")


def _wall_shock(integrator="rk2", **kw):
    sc = build_scene(WALL_SHOCK, kw)
    sc.options.update(integrator=integrator)
    s = Solver(sc, device="cpu")
    s.advance_to(sc.t_end)
    d = s.particles.to_numpy()
    ref, speed, rho2, p2 = load_scene_module(WALL_SHOCK).measure(d, sc.t_end, kw.get("rho", 1.0), kw.get("u", 1.0),
                                                                 kw.get("p", 1.0))
    return s, d, ref, speed, rho2, p2


@pytest.mark.parametrize("dim,nx,integrator", [(1, 200, "rk2"), (2, 80, "rk2"), (1, 200, "kdk"), (2, 80, "kdk")])
def test_wall_shock_matches_exact(dim, nx, integrator):
    s, d, ref, speed, rho2, p2 = _wall_shock(integrator, dim=dim, nx=nx, t_end=0.4)
    print(f"wall shock {dim}D: speed {speed:.4f} ({ref.speed:.4f}) rho {rho2:.4f} ({ref.rho:.4f}) "
          f"p {p2:.4f} ({ref.p:.4f})")
    assert abs(speed / ref.speed - 1) < 0.02
    assert abs(rho2 / ref.rho - 1) < 0.02
    assert abs(p2 / ref.p - 1) < 0.02
    assert s.stats["penetrations"] == 0
    assert np.all(d["x"][d["tag"] == 0, 0] < 1.0)


def test_strong_impact_on_a_slanted_wall_never_penetrates():
    """Mach ~9 gas thrown into a channel closed by a wall tilted by 30 degrees: no fluid particle
    may enter the walls (one U-shaped body: floor, tilted end wall, ceiling)."""
    dx, eta = 0.025, 1.2
    t = math.tan(math.radians(30.0))
    H = 0.5

    def xw(y):
        return 0.8 + y * t

    wall = Polygon([(-0.5, -0.3), (2.0, -0.3), (2.0, H + 0.3), (-0.5, H + 0.3), (-0.5, H), (xw(H), H),
                    (xw(0.0), 0.0), (-0.5, 0.0)], "channel")
    walls = Walls([wall], 2)
    P = particles_with_walls(walls, (0.0, 0.0), (1.2, H), dx, eta, 1.0, 2.5, v=(10.0, 0.0), ghost_refine=2)  # Mach 8.5
    domain = tuple((float(P["x"][:, k].min() - dx), float(P["x"][:, k].max() + dx)) for k in range(2))
    sc = Scene(name="impact", dim=2, particles=P, domain=domain, walls=walls, gamma=1.4, t_end=0.03,
               options=SolverOptions(eta=eta))
    s = Solver(sc, device="cpu")
    s.advance_to(sc.t_end)
    d = s.particles.to_numpy()
    f = d["tag"] == 0
    assert s.stats["penetrations"] == 0
    assert not np.any(wall.contains(d["x"][f]))
    assert np.all(d["rho"][f] > 0) and np.all(d["p"][f] > 0)
    # the gas did pile up against the wall (the test is not vacuous)
    assert d["rho"][f].max() > 3.0


def test_exact_shock_relations():
    ob = theta_beta_mach(2.0, 10.0, 1.4)       # NACA 1135 charts: beta 39.31 deg, p2/p1 1.7066
    assert ob.beta == pytest.approx(39.314, abs=0.01)
    assert ob.p_ratio == pytest.approx(1.7066, rel=1e-3)
    assert ob.mach2 == pytest.approx(1.6405, rel=2e-3)
    with pytest.raises(ValueError, match="detachment"):
        theta_beta_mach(2.0, 30.0)
    r = reflected_shock(1.0, 2.0, 1.0, 1.4)
    # mass and momentum balance in the lab frame across the reflected shock
    assert 1.0 * (2.0 + r.speed) == pytest.approx(r.rho * r.speed, rel=1e-10)
    assert r.p - 1.0 == pytest.approx(1.0 * (2.0 + r.speed) * 2.0, rel=1e-10)


def test_dry_run_lists_the_wall_stage_only_with_walls(capsys):
    from warpsph.run import run_scene
    run_scene(build_scene(WALL_SHOCK, {"nx": 20}), "unused", device="cpu", dry_run=True)
    assert "walls" in capsys.readouterr().out
    run_scene(build_scene(os.path.join(SCENES, "shock_tube.py"), {"nx": 20}), "unused", device="cpu",
              dry_run=True)
    out = capsys.readouterr().out
    assert "walls" not in out and "open boundaries" not in out


def test_ghosts_need_walls():
    sc = _ghost_scene(1)
    sc.walls = None
    with pytest.raises(Exception, match="ghost particles .* but no walls"):
        sc.validate()


@pytest.mark.parametrize("gvol", [True, False])
def test_refined_ghost_lattice_does_not_shrink_the_first_layer_h(gvol):
    """Gas at rest over a flat wall whose ghost lattice is twice as fine as the fluid's. Counted one
    each in the number density, four ghosts take the place of one fluid particle and the first fluid
    layer's h shrinks to 0.76 of the interior's; counted by their volume (ghost_volume_count), it stays
    within 10 %. (Its summation density is 10 % high either way, fed back through the ghosts' EOS
    density: a known bias, docs/decisions/fitted-ghosts.md.)"""
    dx, eta = 0.05, 1.2
    floor = Polygon([(-1.0, -0.5), (2.0, -0.5), (2.0, 0.0), (-1.0, 0.0)], "floor")
    walls = Walls([floor], 2)
    P = particles_with_walls(walls, (0.0, 0.0), (1.0, 0.6), dx, eta, 1.0, 2.5, ghost_refine=2)
    sc = Scene(name="rest", dim=2, particles=P, domain=((0.0, 1.0), (-0.5, 2.0)), periodic=(True, False),
               walls=walls, gamma=1.4, t_end=0.01, options=SolverOptions(eta=eta, ghost_volume_count=gvol))
    s = Solver(sc, device="cpu")
    s.initialise()
    d = s.particles.to_numpy()
    f = d["tag"] == 0
    y = d["x"][f, 1]
    first = y < dx
    inner = (y > 0.25) & (y < 0.35)
    ratio = d["h"][f][first].mean() / d["h"][f][inner].mean()
    if gvol:
        assert ratio > 0.9, ratio
    else:
        assert ratio < 0.8, ratio


@pytest.mark.parametrize("shape", ["biconvex", "circle"])
def test_fitted_ghost_layers_follow_the_surface(shape):
    """Ghost layers parallel to the surface: inside the body, at depths (k + 1/2) spacing, spaced one
    spacing apart (no pair closer than 3/4), and as many as the band's area holds."""
    from warpsph.bodies import fitted_ghosts, ghost_depth
    body = biconvex(1.0, 0.1, 0.0, (0.0, 0.0), n=800) if shape == "biconvex" else circle((0.3, -0.2), 0.15, n=512)
    w = Walls([body], 2)
    h = 0.005
    depth = ghost_depth(0.01, 1.2)
    G, d, n = fitted_ghosts(w, h, depth)
    assert np.all(body.contains(G)) and np.all(d < 0)
    assert np.all(-d < depth + h)
    # spacing: nearest neighbours one spacing apart, none closer than 3/4
    dd = np.sqrt(((G[:, None, :] - G[None, :, :]) ** 2).sum(-1))
    np.fill_diagonal(dd, np.inf)
    nn = dd.min(axis=1)
    assert nn.min() >= 0.74 * h
    assert abs(np.median(nn) / h - 1) < 0.01
    # away from sharp edges each point sits on a layer: depth / h - 1/2 is an integer
    k = -d / h - 0.5
    mid = np.abs(G[:, 0] - (0.5 if shape == "biconvex" else 0.3)) < 0.1
    assert np.max(np.abs(k[mid] - np.round(k[mid]))) < 0.02
    # count: the band of the layers' depth, one point per h^2 (within 5 %; a thin body's middle is full)
    layers = int(np.ceil(depth / h))
    probe = np.stack(np.meshgrid(np.arange(-0.1, 1.1, h / 4), np.arange(-0.4, 0.3, h / 4)), -1).reshape(-1, 2)
    pd, _ = w.query(probe)
    area = np.sum((pd < 0) & (pd > -layers * h)) * (h / 4) ** 2
    assert abs(len(G) * h * h / area - 1) < 0.05, (len(G) * h * h, area)


@pytest.mark.parametrize("shape", ["ramp", "ell"])
def test_fitted_ghost_layers_close_round_reflex_vertices(shape):
    """Below a reflex vertex (the foot of a 30 degree ramp, the inner corner of an L) the
    layers follow arcs about the vertex: the band they fill has no hole there (every point of it lies
    within 0.75 spacing of a ghost), no two ghosts are closer than 3/4 spacing, and the count matches
    the band's area. Without the arcs the L's band has a hole below its vertex (the check fails)."""
    from warpsph.bodies import fitted_ghosts, ramp
    if shape == "ramp":
        body = ramp(0.5, 30.0, -0.3, 1.2, 0.4, "floor and ramp")
        vertex = np.array([0.5, 0.0])
    else:
        body = Polygon([(0, 0), (1, 0), (1, 1), (0.5, 1), (0.5, 0.5), (0, 0.5)], name="ell")
        vertex = np.array([0.5, 0.5])
    w = Walls([body], 2)
    h, layers = 0.01, 6
    G, d, n = fitted_ghosts(w, h, layers * h - 1e-9)
    assert np.all(body.contains(G)) and np.all(d < 0) and np.all(-d < layers * h)
    dd = np.sqrt(((G[:, None, :] - G[None, :, :]) ** 2).sum(-1))
    np.fill_diagonal(dd, np.inf)
    assert dd.min() >= 0.74 * h
    # the band within 0.2 of the reflex vertex, sampled finely: covered everywhere
    g = np.arange(-0.2, 0.2, h / 4)
    probe = vertex + np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    pd, _ = w.query(probe)
    band = probe[(pd < -0.5 * h) & (pd > -(layers - 0.5) * h)]
    gap = np.sqrt(((band[:, None, :] - G[None, :, :]) ** 2).sum(-1)).min(axis=1)
    assert gap.max() < 0.75 * h, gap.max()
    # away from the body's other corners, one ghost per h^2 of the band
    near = np.linalg.norm(G - vertex, axis=1) < 0.2
    area = np.sum((pd < 0) & (pd > -layers * h)) * (h / 4) ** 2
    assert abs(near.sum() * h * h / area - 1) < 0.05, (near.sum() * h * h, area)

