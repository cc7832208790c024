"""Scenes with bodies and open boundaries run, keep every particle out of the bodies, and their
measurements work (small, fast versions; accuracy sweeps live in benchmarks/walls.py)."""
import os

import numpy as np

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
    sc, s, d = _run("double_mach.py", ny=20, t_end=0.01)
    mod = load_scene_module(os.path.join(SCENES, "double_mach.py"))
    drv = d["tag"] == 5
    x, y = d["x"][drv, 0], d["x"][drv, 1]
    post = x < mod.shock_x(y, s.time)
    # the driven boundary carries the exact incident shock at the current time
    assert np.allclose(d["rho"][drv][post], 8.0) and np.allclose(d["rho"][drv][~post], 1.4)
    assert np.allclose(d["v"][drv][post, 1], -4.125)
    # fixed in place
    x0 = sc.particles["x"][sc.particles["tag"] == 5]
    assert np.allclose(np.sort(x0[:, 0]), np.sort(x))
