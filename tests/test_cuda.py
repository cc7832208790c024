"""CUDA runs (skipped where no GPU): the CUDA result of Sod equals the CPU result to float tolerance."""
import os

import numpy as np
import pytest
import warp as wp

from tests.conftest import SCENES
from warpsph.run import build_scene
from warpsph.solver import Solver

needs_cuda = pytest.mark.skipif(not wp.is_cuda_available(), reason="no CUDA device")


def _sod(device, precision, nx=200, fast_math=False, integrator="rk2", **options):
    sc = build_scene(os.path.join(SCENES, "shock_tube.py"), {"nx": nx})
    sc.options.fast_math = fast_math
    sc.options.integrator = integrator
    sc.options.update(**options)
    s = Solver(sc, device=device, precision=precision)
    s.advance_to(sc.t_end)
    d = s.particles.to_numpy()
    o = np.argsort(d["id"])
    return {k: d[k][o] for k in ("x", "v", "rho", "p", "e", "h")}, s.step_count


@needs_cuda
@pytest.mark.parametrize("precision,tol,integrator", [("float64", 1e-8, "rk2"), ("float32", 2e-3, "rk2"),
                                                      ("float64", 1e-8, "kdk"), ("float32", 2e-3, "kdk")])
def test_cuda_sod_matches_cpu(precision, tol, integrator):
    cpu, n_cpu = _sod("cpu", precision, integrator=integrator)
    gpu, n_gpu = _sod("cuda", precision, integrator=integrator)
    assert n_cpu == n_gpu
    for k in cpu:
        scale = np.abs(cpu[k]).max()
        assert np.max(np.abs(cpu[k] - gpu[k])) <= tol * scale, k


@needs_cuda
def test_cuda_sod_h_envelope_matches_cpu():
    # the h envelope's passes (kernels/density.py) run inside the captured chunk: same result as the CPU's
    cpu, n_cpu = _sod("cpu", "float64", integrator="kdk", h_envelope=0.1)
    gpu, n_gpu = _sod("cuda", "float64", integrator="kdk", h_envelope=0.1)
    assert n_cpu == n_gpu
    for k in cpu:
        assert np.max(np.abs(cpu[k] - gpu[k])) <= 1e-8 * np.abs(cpu[k]).max(), k


@needs_cuda
def test_cuda_sod_fast_math_matches_cpu():
    # approximate float32 division/sqrt/exp on the GPU stays within float32 noise of the CPU run
    cpu, n_cpu = _sod("cpu", "float32")
    gpu, n_gpu = _sod("cuda", "float32", fast_math=True)
    assert abs(n_cpu - n_gpu) <= 2
    for k in cpu:
        scale = np.abs(cpu[k]).max()
        assert np.max(np.abs(cpu[k] - gpu[k])) <= 5e-3 * scale, k


@needs_cuda
@pytest.mark.parametrize("dim,n,precision", [(2, 400, "float64"), (3, 512, "float64"), (3, 512, "float32")])
def test_cuda_packed_force_pass_is_the_gather(dim, n, precision):
    """CUDA's gather pass reading packed neighbour records (force_pass "packed", kernels/records.py) against the
    plain gather on one state: the same numbers summed in the same order (the compiler may still contract other
    products into fused multiply-adds, so to a few units of round-off), and the same time-step limit."""
    from tests.test_crosscheck import random_scene
    out = {}
    for fp in ("gather", "packed"):
        sc = random_scene(dim, n, "cubic", seed=dim + n)
        sc.options.update(force_pass=fp, precision=precision)
        s = Solver(sc, device="cuda")
        s.initialise()
        if fp == "gather":
            assert Solver(random_scene(dim, n, "cubic", seed=dim + n), device="cuda").force_pass == "gather"  # auto
        out[fp] = (s.acc.numpy()[: s.particles.n], s.dedt.numpy()[: s.particles.n], float(s.dt_min.numpy()[0]))
    tol = 1e-12 if precision == "float64" else 1e-5
    for g, k in zip(out["gather"][:2], out["packed"][:2]):
        assert np.abs(g).max() > 0
        assert np.max(np.abs(g - k)) <= tol * np.abs(g).max()
    assert out["gather"][2] == pytest.approx(out["packed"][2], rel=tol)


@needs_cuda
def test_cuda_sedov_small_runs_and_conserves():
    sc = build_scene(os.path.join(SCENES, "sedov.py"), {"n": 50, "t_end": 0.05})
    s = Solver(sc, device="cuda")
    s.initialise()
    e0 = s.totals()["energy"]
    s.advance_to(sc.t_end)
    assert abs(s.totals()["energy"] - e0) < 1e-12 * e0


@needs_cuda
def test_cuda_wall_shock_matches_cpu():
    out = []
    for dev in ("cpu", "cuda"):
        sc = build_scene(os.path.join(SCENES, "wall_shock.py"), {"nx": 100, "t_end": 0.2})
        s = Solver(sc, device=dev)
        s.advance_to(sc.t_end)
        d = s.particles.to_numpy()
        o = np.argsort(d["id"])
        out.append({k: d[k][o] for k in ("x", "v", "rho", "p")})
        assert s.stats["penetrations"] == 0
    for k in out[0]:
        assert np.max(np.abs(out[0][k] - out[1][k])) <= 1e-8 * np.abs(out[0][k]).max(), k


@needs_cuda
def test_cuda_open_channel_and_adaptivity():
    from tests.test_adapt import totals, two_resolution_box
    from tests.test_open import channel
    s = Solver(channel(), device="cuda")
    s.advance_to(1.0)
    d = s.particles.to_numpy()
    f = d["tag"] == 0
    assert s.stats["inflow"] > 0 and s.stats["outflow"] > 0
    assert np.max(np.abs(d["rho"][f] - 1.0)) < 2e-3 and len(np.unique(d["id"])) == len(d["id"])
    s = Solver(two_resolution_box(), device="cuda")
    s.initialise()
    M0, P0, E0 = totals(s.particles.to_numpy())
    s.adapt_pass()
    M1, P1, E1 = totals(s.particles.to_numpy())
    assert s.stats["splits"] > 50 and s.stats["merges"] > 50
    assert abs(M1 - M0) / M0 < 1e-13 and abs(E1 - E0) / E0 < 1e-13


@needs_cuda
def test_cuda_interpolation_and_projection_match_cpu():
    """The renderer's gather (warpsph.interp) on CUDA equals the CPU's to round-off: 2D Shepard and linear fits
    on a split, jittered set, and a 3D column projection."""
    from tests.test_interp import points, two_level
    from warpsph.interp import interpolate, project
    x, h, vol = two_level(2)
    f = np.random.default_rng(7).uniform(0.5, 2.0, len(x))
    P = points(2, 40, -0.05, 1.05)
    for mode in ("shepard", "linear", "plain"):
        a, ca = interpolate(x, h, vol, f, P, mode=mode, device="cpu")
        b, cb = interpolate(x, h, vol, f, P, mode=mode, device="cuda")
        assert np.array_equal(np.isnan(a), np.isnan(b)), mode
        assert np.allclose(ca, cb, rtol=1e-12, atol=1e-14), mode
        # a linear fit solves a moment system whose condition grows as a point leaves the particles (pixels
        # past the edge, covered to a few per cent): the GPU's fused multiply-adds then move the answer by up to
        # 5e-11 relative there (measured on an H100); inside the set it is round-off
        inside = ca > 0.9
        assert np.allclose(a[inside], b[inside], rtol=1e-12, atol=1e-14), mode
        assert np.allclose(a, b, rtol=1e-9, atol=1e-14, equal_nan=True), mode
    x, h, vol = two_level(3, jitter=0.1)
    f = np.random.default_rng(8).uniform(0.5, 2.0, len(x))
    P = points(2, 20, -0.05, 1.05)
    a, _ = project(x, h, vol, f, P, 2, device="cpu")
    b, _ = project(x, h, vol, f, P, 2, device="cuda")
    assert np.allclose(a, b, rtol=1e-12, atol=1e-14, equal_nan=True)


@needs_cuda
@pytest.mark.parametrize("name", ["shock_tube", "cylinder_adapt"])
def test_cuda_restart_is_bit_for_bit(tmp_path, name):
    """A CUDA run restarted from its middle snapshot ends in the state of the straight CUDA run, bit for bit
    (the CPU's test, tests/test_restart.py, on the GPU): a tube and an adaptive body in a stream."""
    import shutil

    from benchmarks.fingerprint import CASES
    from warpsph import io
    from warpsph.run import run_scene
    path, params, t_end = CASES[name]
    prm = dict(params, t_end=t_end, output_dt=0.5 * t_end)
    full, part = tmp_path / "full", tmp_path / "part"
    s = run_scene(build_scene(os.path.join(SCENES, path), prm), str(full), device="cuda", progress=False)
    shutil.copytree(full, part)
    os.remove(part / f"{s.scene.name}_00002.h5")
    run_scene(build_scene(os.path.join(SCENES, path), prm), str(part), device="cuda", progress=False,
              restart=str(part / f"{s.scene.name}_00001.h5"))
    a, b = io.load(str(full / f"{s.scene.name}_00002.h5")), io.load(str(part / f"{s.scene.name}_00002.h5"))
    for k in ("x", "v", "m", "e", "rho", "h", "alpha", "id", "tag"):
        assert np.array_equal(a[k], b[k]), k


@needs_cuda
@pytest.mark.parametrize("dim", [2, 3])
def test_cuda_gather_lists_with_a_spread_of_h_equal_the_cpus(dim):
    """CUDA's list build where h spreads over a factor 10 (kernels/grid_fine.py: cells narrowed on the device, here
    to R / 4 in 2D and 3D) lists exactly the brute-force pairs, in the order the same gather lists them on the CPU."""
    from tests.test_neighbors import brute_pairs
    from warpsph.neighbors import NeighborSearch
    rng = np.random.default_rng(60 + dim)
    n = 1500
    L = np.array([2.0, 1.6, 1.2][:dim])
    x = rng.uniform(0.0, 1.0, size=(n, dim)) * L
    h0 = 0.6 * (L.prod() / n) ** (1.0 / dim)
    h = h0 * rng.uniform(1.0, 1.2, size=n)
    h[rng.random(n) < 0.03] *= 10.0
    ref = brute_pairs(x, h, (0.0,) * dim, 1.1)
    kmax = max(len(r) for r in ref) + 8
    lists = {}
    for dev in ("cpu", "cuda"):
        ns = NeighborSearch(dim, wp.float64, n, (0.0,) * dim, (0.0,) * dim, L, h0, skin=1.1, kmax=kmax, device=dev,
                            gather=True, cap=4)
        ns.update(wp.array(x, dtype=wp.types.vector(dim, wp.float64), device=dev),
                  wp.array(h, dtype=wp.float64, device=dev), n)
        assert ns.check() == (0, max(len(r) for r in ref)) and int(ns.subs.numpy()[0]) > 1
        assert [a for a in range(n) if ns.pairs_numpy(n)[a] != ref[a]] == []
        lists[dev] = (ns.nbr.numpy(), ns.count.numpy()[:n])
    assert np.array_equal(lists["cpu"][1], lists["cuda"][1])
    for a in range(n):
        c = lists["cpu"][1][a]
        assert np.array_equal(lists["cpu"][0][:c, a], lists["cuda"][0][:c, a])


@needs_cuda
def test_cuda_size_check_reads_the_gpus_free_memory(tmp_path, monkeypatch, capsys):
    """--dry-run on CUDA names the GPU's free memory; the estimate (built on the CPU) is within 10 % of the arrays a
    CUDA solver allocates; a run whose estimate exceeds the GPU's free memory is refused before anything is
    allocated, with both figures named."""
    import re

    import warpsph.estimate
    import warpsph.solver
    from tests.test_cli import TUBE, _Stub
    from warpsph.cli import main
    from warpsph.estimate import device_bytes, estimate
    from warpsph.run import resolve_scene
    dev = warpsph.solver.resolve_device("cuda")
    assert main(["run", "sedov", "--dry-run", "--device", "cuda"]) == 0
    out = capsys.readouterr().out
    free = re.search(r"free on cuda:0: ([0-9.]+) GB", out)
    assert free and 1.0 < float(free.group(1)) <= wp.get_device("cuda").total_memory / 1e9, out
    for name, params in (("sedov", {}), ("cylinder", {"adapt": True, "dx": 0.04}), ("sphere3d", {"dx": 0.025})):
        est = estimate(build_scene(resolve_scene(name), params), dev)["device_bytes"]
        actual = device_bytes(Solver(build_scene(resolve_scene(name), params), device="cuda"))
        assert 0.9 * actual <= est <= 1.1 * actual, (name, est, actual)
    monkeypatch.setattr(warpsph.estimate, "plainly_fits", lambda scene, device: False)
    monkeypatch.setattr(warpsph.estimate, "_build", lambda scene, prec: (10 ** 13, 1100, _Stub()))

    def no_solver(*a, **k):
        raise AssertionError("the solver was built")
    monkeypatch.setattr(warpsph.solver.Solver, "__init__", no_solver)
    target = tmp_path / "big"
    assert main(["run", TUBE, "-p", "nx=50", "--device", "cuda", "--quiet", "--out", str(target)]) == 2
    err = capsys.readouterr().err
    assert "warpsph: error: the run needs about" in err and "on cuda:0" in err and "GB is free" in err, err
    assert not target.exists()
