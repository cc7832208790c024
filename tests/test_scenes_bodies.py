"""Scenes with bodies and open boundaries run, keep every particle out of the bodies, and their
measurements work (small, fast versions; accuracy sweeps live in benchmarks/walls.py)."""
import os

import numpy as np
import pytest

from tests.conftest import SCENES
from warpsph.run import build_scene, load_scene_module
from warpsph.solver import Solver


def _run(name, **params):
    sc = build_scene(os.path.join(SCENES, name), params)
    s = Solver(sc, device="cpu")
    s.advance_to(sc.t_end)
    d = s.particles.to_numpy()
    f = d["tag"] == 0
    assert np.all(d["rho"][f] > 0) and np.all(d["p"][f] > 0)
    assert s.stats["penetrations"] == 0
    return sc, s, d


def test_compression_corner_short_run():
    sc, s, d = _run("compression_corner.py", dx=0.05, t_end=0.3)
    assert s.stats["inflow"] > 0 and s.stats["outflow"] > 0
    floor = sc.walls.bodies[0]
    assert not np.any(floor.contains(d["x"][d["tag"] == 0]))
    m = load_scene_module(os.path.join(SCENES, "compression_corner.py")).measure(d, dx=0.05)
    assert np.isfinite(m["beta"]) and np.isfinite(m["plateau"])
    # the ramp has started compressing the stream
    assert m["plateau"] > 1.5
    # upstream of the corner the floor carries the free stream: the first fluid layer (rows at dx / 2, ghost
    # layers at dg / 2 below) keeps the free-stream density and pressure. With both lattices started at
    # y = -depth - dx (first fluid row at 0.88 dx, first ghost row 0.37 dx down) this layer was 5 % light
    f = d["tag"] == 0
    x, y = d["x"][f, 0], d["x"][f, 1]
    first = (x > 0.1) & (x < 0.4) & (y < 0.75 * 0.05)
    assert first.sum() >= 5
    assert abs(np.mean(d["rho"][f][first]) - 1.0) < 0.02, np.mean(d["rho"][f][first])
    assert abs(np.mean(d["p"][f][first]) * sc.gamma - 1.0) < 0.02, np.mean(d["p"][f][first]) * sc.gamma


def test_compression_corner_rows_and_ghost_layers_follow_the_floor():
    """The fluid's rows sit at (k + 1/2) dx above the floor and the fitted ghost layers at (k + 1/2) dg
    below the floor and the ramp, one ghost per dg^2, with the arcs below the corner."""
    from warpsph.bodies import ghost_depth
    dx = 0.04
    sc = build_scene(os.path.join(SCENES, "compression_corner.py"), {"dx": dx})
    x, tag = sc.particles["x"], sc.particles["tag"]
    up = (x[:, 0] > 0.1) & (x[:, 0] < 0.4)
    rows = np.unique(np.round(x[up & (tag == 0) & (x[:, 1] < 0.2), 1] / dx, 6))
    assert np.allclose(rows[:3], [0.5, 1.5, 2.5])
    g = tag == 1
    d, n = sc.walls.query(x[g])
    dg = dx / 2
    k = -d / dg - 0.5
    # under the floor and the ramp (away from the bodies' far ends, where layers meet and merge) the points
    # sit on the layers, and the layers fill the ghost depth
    depth = ghost_depth(dx, sc.options.eta)
    mid = (x[g, 0] > 0.1) & (x[g, 0] < 1.3) & (x[g, 1] < 0.5)
    assert np.all(d < 0) and np.max(np.abs(k[mid] - np.round(k[mid]))) < 0.02
    area = 1.2 * int(np.ceil(depth / dg)) * dg
    assert abs(mid.sum() * dg * dg / area - 1) < 0.05, (mid.sum() * dg * dg, area)


def test_biconvex_airfoil_short_run():
    sc, s, d = _run("biconvex_airfoil.py", dx=0.04, t_end=0.3)
    body = sc.walls.bodies[0]
    assert not np.any(body.contains(d["x"][d["tag"] == 0]))
    m = load_scene_module(os.path.join(SCENES, "biconvex_airfoil.py")).measure(d, sc.walls)
    # the leading-edge compression is there: positive Cp on the front of both surfaces
    assert np.nanmean(m["upper"][:3]) > 0.05 and np.nanmean(m["lower"][:3]) > 0.05


def test_sphere3d_with_adaptivity_small():
    sc, s, d = _run("sphere3d.py", dx=0.05, t_end=0.02, adapt=True)
    f = d["tag"] == 0
    assert s.stats["splits"] > 0
    r = np.linalg.norm(d["x"][f], axis=1)
    assert r.min() > 0.1 - 1e-3  # outside the sphere (the mesh's facets sit inside the true sphere)
    assert len(np.unique(d["id"])) == len(d["id"])


def test_double_mach_driven_boundary_short_run():
    sc, s, d = _run("double_mach.py", ny=20, t_end=0.02)
    mod = load_scene_module(os.path.join(SCENES, "double_mach.py"))
    drv = d["tag"] == 5
    x, y = d["x"][drv, 0], d["x"][drv, 1]
    front = mod.shock_x(y, s.time)
    post = x < front
    # the driven layers carry the exact incident shock (outside the wall zone), as the last evaluation set it: the
    # front has moved on by one step's travel since (20 / sqrt(3) along x), and the layers are laid down afresh
    # only once they have moved half their travel, not at the end of every chunk
    free = ~((y < 0) & (x > mod.X0))
    far = np.abs(x - front) > 1.01 * 20.0 / np.sqrt(3.0) * s.dt_last
    assert np.count_nonzero(~far) < 0.02 * len(x)
    assert np.allclose(d["rho"][drv][post & far], 8.0) and np.allclose(d["rho"][drv][~post & far], 1.4)
    assert np.allclose(d["v"][drv][post & far, 1], -4.125)
    assert np.allclose(d["m"][drv][free], d["rho"][drv][free] / 20 ** 2)
    # they were laid down afresh at least once, and post-shock gas streamed in through the left
    assert s.stats["refills"] >= 1
    f = d["tag"] == 0
    assert np.all((d["x"][f, 0] >= 0) & (d["x"][f, 0] <= 3.2) & (d["x"][f, 1] >= 0) & (d["x"][f, 1] <= 1))
    ids0 = set(np.asarray(sc.particles.get("id", np.arange(len(sc.particles["m"])))).tolist())
    new_fluid = [i for i in d["id"][f].tolist() if i not in ids0]
    assert len(new_fluid) > 0
    assert len(np.unique(d["id"])) == len(d["id"])
    # no gap opens at the inflow: the left-most fluid column stays within a spacing of x = 0
    left = d["x"][f & (d["x"][:, 1] > 0.6), 0]
    assert left.min() < 0.05


def test_double_mach_layers_are_refilled_once_they_moved_half_their_travel(monkeypatch):
    """With adaptivity the chunks are 5 steps long; the driven layers are laid down afresh only once they may have
    moved half their travel (warpsph/features/driven.py), never after moving more than their travel."""
    from warpsph.features.driven import DrivenFeature
    passes, refills = [], []
    due, refill = DrivenFeature.refill_due, DrivenFeature.refill

    def counted_due(self, s):
        passes.append(s.time)
        due(self, s)

    def counted_refill(self, s):
        refills.append(s.time)
        refill(self, s)
    monkeypatch.setattr(DrivenFeature, "refill_due", counted_due)
    monkeypatch.setattr(DrivenFeature, "refill", counted_refill)
    sc, s, d = _run("double_mach.py", ny=20, t_end=0.03, adapt=True)
    drv = sc.driven
    assert len(refills) >= 2 and len(passes) >= 3 * len(refills), (len(passes), len(refills))
    times = [0.0] + refills + [s.time]
    assert max(b - a for a, b in zip(times, times[1:])) * drv.speed <= drv.travel
    assert min(b - a for a, b in zip(times[:-1], times[1:-1])) * drv.speed >= 0.5 * drv.travel


def test_double_mach_volume_adaptivity_merges_shocked_gas():
    sc, s, d = _run("double_mach.py", ny=20, t_end=0.03, adapt=True)
    assert sc.options.adapt_shock is False and s.adaptivity.ds_min == s.adaptivity.ds_max
    assert s.stats["merges"] > 0  # gas compressed 5.7x by the incident shock merges back towards dx
    f = d["tag"] == 0
    assert len(np.unique(d["id"])) == len(d["id"])
    # a merge of two shocked pre-shock particles (1.4 dx^2 each) makes a mass no lattice particle has
    assert np.any(np.abs(d["m"][f] - 2 * 1.4 / 20 ** 2) < 1e-12)
    # merges happen next to the wall too (the merged particle stays clear of it): without them the
    # particles split next to a wall could never coarsen again (1 such particle here before, 9 now)
    dx = 1.0 / 20
    wall_zone = f & (d["x"][:, 0] > 1.0 / 6.0 + dx)
    near = wall_zone & (d["x"][:, 1] < 1.5 * dx)
    lattice_m = np.array([1.4, 8.0]) / 20 ** 2
    merged = np.min(np.abs(d["m"][:, None] - lattice_m[None, :]), axis=1) > 1e-12
    assert (near & merged).sum() >= 4
    assert d["x"][wall_zone, 1].min() > 0.1 * dx


@pytest.mark.parametrize("scene,dx,tol", [("biconvex_airfoil.py", 0.04, 0.15), ("sphere3d.py", 0.05, 1e-9)])
def test_ghosts_are_half_the_wall_fluid_spacing(scene, dx, tol):
    """The ghosts are ghost_refine times finer than the fluid at the wall: dx / 2 uniform, and ds_min / 2 = dx / 4
    with adaptivity (the airfoil's fitted layers, the sphere's lattice). At dx / 2 the adaptive airfoil's Cp ran
    20-37 % low behind the leading edge (docs/decisions/fitted-ghosts.md) and the adaptive sphere blew up on its
    shoulder from dx = 0.012 down (docs/decisions/sphere-ghosts.md)."""
    for adapt, want in ((False, dx / 2), (True, dx / 4)):
        sc = build_scene(os.path.join(SCENES, scene), {"dx": dx, "adapt": adapt})
        tag = np.asarray(sc.particles["tag"])
        g = np.asarray(sc.particles["x"])[tag == 1]
        # spacing between neighbouring ghosts: nearest-neighbour distance, brute force
        d2 = np.sum((g[:, None, :] - g[None, :, :]) ** 2, axis=-1)
        np.fill_diagonal(d2, np.inf)
        nn = np.sqrt(d2.min(axis=1))
        assert abs(np.median(nn) / want - 1.0) < tol, (adapt, np.median(nn), want)
        assert sc.options.ghost_volume_count


def test_biconvex_airfoil_particles_mirror_about_the_chord_line():
    """At zero incidence the start is symmetric about y = 0 at every dx: fluid, ghosts and the inlet's
    rows. With rows cut from [-Y, Y] by round(2 Y / dx) the chord line fell anywhere between two rows
    (dx = 0.016: 0.15 of a spacing above one), and the surface Cp of the symmetric airfoil differed
    between its two sides by up to 22 % of the largest |Cp| (docs/decisions/fitted-ghosts.md)."""
    for dx in (0.016, 0.025, 0.03):
        sc = build_scene(os.path.join(SCENES, "biconvex_airfoil.py"), {"dx": dx})
        x = np.asarray(sc.particles["x"])
        tag = np.asarray(sc.particles["tag"])
        near = (x[:, 0] > -0.3) & (x[:, 0] < 1.3) & (np.abs(x[:, 1]) < 0.4)  # brute force kept small
        for t in np.unique(tag[near]):
            p = x[near & (tag == t)]
            q = p * np.array([1.0, -1.0])
            # every particle's mirror image is a particle of the same kind (brute force, in chunks)
            gap = np.concatenate([np.sqrt(np.sum((p[i:i + 400, None, :] - q[None, :, :]) ** 2, axis=-1)).min(axis=1)
                                  for i in range(0, len(p), 400)])
            assert gap.max() < 1e-9 * dx, (dx, t, gap.max())
        ys = np.sort(np.asarray(sc.open.inlet.template)[:, 1])
        assert np.allclose(ys, -ys[::-1], atol=1e-12) and len(ys) % 2 == 0, dx
        assert abs(ys[len(ys) // 2] - 0.5 * dx) < 1e-12  # the chord line midway between two rows


def test_biconvex_airfoil_adaptive_strip_enters_refined_and_stays_so_to_the_leading_edge():
    """With adaptivity a strip about the chord line enters at ds_min (the inlet's layer holds its fine rows) and a
    refine box keeps it fine up to the leading edge, where the airfoil's band takes over; the fluid's start is
    still mirror-symmetric about the chord line. Without the box the strip's particles merge back to dx on their way."""
    dx = 0.04
    sc, s, d = _run("biconvex_airfoil.py", dx=dx, t_end=0.25, adapt=True)
    assert sc.options.h_envelope == 0.1 and sc.options.refine_boxes
    (lo, hi), = sc.options.boxes(2)
    yb = hi[1]
    assert abs(lo[1] + yb) < 1e-12 and yb > 0.1
    tmpl = np.asarray(sc.open.inlet.template)
    fine_rows = np.unique(np.round(tmpl[np.asarray(sc.open.inlet.template_vol) < dx * dx * 0.5, 1], 9))
    assert np.allclose(fine_rows, -fine_rows[::-1]) and len(fine_rows) == int(round(2 * yb / (dx / 2)))
    f = d["tag"] == 0
    x, m = d["x"][f], d["m"][f]
    ahead = (x[:, 0] > -0.45) & (x[:, 0] < -0.15)
    strip = ahead & (np.abs(x[:, 1]) < yb - dx)
    outside = ahead & (np.abs(x[:, 1]) > yb + dx)
    assert strip.sum() > 20 and outside.sum() > 20
    assert np.allclose(m[strip], dx * dx / 4)   # fine all the way
    assert np.allclose(m[outside], dx * dx)     # and only in the strip
    s2 = build_scene(os.path.join(SCENES, "biconvex_airfoil.py"), {"dx": dx, "adapt": True})
    x0 = np.asarray(s2.particles["x"])
    # the fluid (the fitted ghost layers at dx / 4 have two unpaired ghosts at the crest, x = 0.5)
    near = (np.abs(x0[:, 0] - 0.2) < 0.3) & (np.abs(x0[:, 1]) < 0.3) & (np.asarray(s2.particles["tag"]) != 1)
    p = x0[near]
    gap = np.sqrt(np.sum((p[:, None, :] - (p * np.array([1.0, -1.0]))[None, :, :]) ** 2, axis=-1)).min(axis=1)
    assert gap.max() < 1e-9 * dx


def test_inlet_scene_repeats_bit_for_bit():
    """Two runs of a scene with an inlet and an outlet give identical particles. Compaction used to
    leave the slots past the live particles uninitialised, and inlet particles emitted into them
    read that leftover memory (their entropy record and wall distance), so repeated runs differed."""
    runs = []
    for _ in range(2):
        sc = build_scene(os.path.join(SCENES, "biconvex_airfoil.py"), {"dx": 0.04, "t_end": 0.3})
        s = Solver(sc, device="cpu")
        s.advance_to(sc.t_end)
        d = s.particles.to_numpy()
        o = np.argsort(d["id"])
        runs.append({k: d[k][o] for k in ("x", "v", "e", "m", "id")})
        assert s.stats["inflow"] > 0 and s.stats["outflow"] > 0
    for k in runs[0]:
        assert np.array_equal(runs[0][k], runs[1][k]), k


def test_permute_zeroes_the_slots_past_the_live_particles():
    from warpsph.particles import Particles
    import warp as wp
    n = 50
    P = {"x": np.random.default_rng(1).uniform(size=(n, 2)), "v": np.ones((n, 2)), "m": np.ones(n),
         "rho": np.ones(n), "h": np.full(n, 0.1), "e": np.ones(n), "tag": np.zeros(n, dtype=np.int32)}
    p = Particles.from_numpy(2, device="cpu", capacity=80, walls=True, **P)
    for name in p.state_fields:
        getattr(p, name).fill_(7)  # stand-in for leftover memory
    p.n = 30
    p.permute(wp.array(np.arange(30, dtype=np.int32)[::-1].copy(), device="cpu"))
    for name in p.state_fields:
        a = getattr(p, name).numpy()
        assert np.all(a[30:] == 0), name
        assert np.all(a[:30] == 7), name


def test_compression_corner_adaptive_refines_the_floor_not_the_top_wall():
    """With `adapt`, local adaptivity refines within body_distance of the floor and the ramp only
    (refine_bodies): there the reference spacing is ds_min and the particles have split, while next to
    the top wall, which only closes the channel, ds stays above ds_min."""
    dx = 0.05
    sc, s, d = _run("compression_corner.py", dx=dx, t_end=0.05, adapt=True, adapt_shock=False)
    assert sc.options.refine_bodies == "floor and ramp"
    assert s.stats["splits"] > 0
    f = d["tag"] == 0
    x, ds = d["x"][f], d["ds"][f]
    dist_floor = sc.walls.subset("floor and ramp").query(x)[0]
    dist_top = sc.walls.subset("top wall").query(x)[0]
    inside = (x[:, 0] > 0.1) & (x[:, 0] < 1.4)
    near_floor = inside & (dist_floor < 0.08)  # (a margin: ds is from the last adaptivity pass)
    near_top = inside & (dist_top < 0.1)
    assert near_floor.sum() > 20 and near_top.sum() > 20
    assert np.allclose(ds[near_floor], dx / 2)
    assert np.all(ds[near_top] > dx / 2 * 1.5)
    # the split particles next to the floor carry a quarter of the inflow's mass
    m0 = 1.0 * dx * dx
    assert np.median(d["m"][f][near_floor & (x[:, 0] > 0.3)]) < 0.3 * m0


@pytest.mark.parametrize("refined_inlet", [True, False])
def test_compression_corner_refined_inlet_carries_the_free_stream_along_the_floor(refined_inlet):
    """With adaptivity the band along the floor enters refined (the inlet emits rows of spacing ds_min there,
    the default): no particle splits on its way in, and the first two fine layers keep the free stream within
    2.5 %. Split at the inlet instead (refined_inlet=False), the split front kicks the wall layers apart and
    their pressure is 4 % low by x = 0.1-0.4 (dx = 0.05, t = 0.4; 11-13 % without the ghosts' volume count):
    that case is the check that the test can fail."""
    dx = 0.05
    sc, s, d = _run("compression_corner.py", dx=dx, t_end=0.4, adapt=True, adapt_shock=False,
                    refined_inlet=refined_inlet)
    tmpl = sc.open.inlet.template
    assert (np.sum(tmpl[:, 1] < 0.1) >= 8) == refined_inlet  # fine rows at the wall in the inlet's layer
    f = d["tag"] == 0
    x, y = d["x"][f, 0], d["x"][f, 1]
    worst = 0.0
    for lo, hi in ((0.0, 0.5 * dx), (0.5 * dx, dx)):
        sel = (x > 0.1) & (x < 0.4) & (y >= lo) & (y < hi)
        assert sel.sum() >= 8
        worst = max(worst, abs(np.mean(d["rho"][f][sel]) - 1.0), abs(np.mean(d["p"][f][sel]) * sc.gamma - 1.0))
    assert (worst < 0.025) == refined_inlet, worst


def test_refine_bodies_is_checked():
    from warpsph.errors import WarpsphError
    from warpsph.scene import SolverOptions
    with pytest.raises(WarpsphError, match="needs body_distance"):
        SolverOptions(adapt=True, refine_bodies="floor").validate()
    sc = build_scene(os.path.join(SCENES, "compression_corner.py"), {"dx": 0.05, "adapt": True})
    sc.options.update(refine_bodies="floor, wing")
    with pytest.raises(WarpsphError, match="no body named 'floor', 'wing'; the bodies are"):
        Solver(sc, device="cpu")


@pytest.mark.parametrize("name, params, deep", [
    ("compression_corner.py", {"dx": 0.05, "t_end": 0.1, "adapt": True}, 100),
    ("compression_corner.py", {"dx": 0.05, "t_end": 0.1, "adapt": True, "ghost_layout": "lattice"}, 100),
    # the sphere's fluid, its h no longer shrunk by the ghosts (counted by volume), reaches every ghost: none is stale
    ("sphere3d.py", {"dx": 0.05, "t_end": 0.02, "adapt": True}, 0),
])
def test_adaptive_ghosts_out_of_the_fluids_reach_stay_out_of_it(name, params, deep):
    """With local adaptivity the ghosts' h starts at eta ds_min, the fluid's at the wall. A ghost that never
    sees fluid within the fluid's support keeps its initial state (at rest); with the coarse h (eta dx) it
    started from before, its own kernel still reached 21 % of the corner's fluid (the b-term of the MI1
    force, and the signal speed that sets dt). Now few fluid particles are within reach of such a ghost."""
    sc, s, d = _run(name, **params)
    stale = (d["tag"] == 1) & (np.linalg.norm(d["v"], axis=1) == 0.0)
    assert stale.sum() >= deep  # the deep layers under the refined wall
    xs, hs = d["x"][stale], d["h"][stale]
    fx = d["x"][d["tag"] == 0]
    reached = 0
    for k in range(0, len(fx), 512):  # blocks of fluid particles against every stale ghost
        r = np.linalg.norm(fx[k:k + 512, None, :] - xs[None, :, :], axis=2)
        reached += int(np.count_nonzero(np.any(r < 2.0 * hs[None, :], axis=1)))
    assert reached < 0.06 * len(fx), (reached, len(fx))
