"""CUDA runs (skipped where no GPU): the CUDA result of Sod equals the CPU result to float tolerance."""
import os

import numpy as np
import pytest
import warp as wp

from tests.conftest import SCENES
from warpsph.run import build_scene
from warpsph.solver import Solver

needs_cuda = pytest.mark.skipif(not wp.is_cuda_available(), reason="no CUDA device")


def _sod(device, precision, nx=200):
    sc = build_scene(os.path.join(SCENES, "shock_tube.py"), {"nx": nx})
    s = Solver(sc, device=device, precision=precision)
    s.advance_to(sc.t_end)
    d = s.particles.to_numpy()
    o = np.argsort(d["id"])
    return {k: d[k][o] for k in ("x", "v", "rho", "p", "e", "h")}, s.step_count


@needs_cuda
@pytest.mark.parametrize("precision,tol", [("float64", 1e-8), ("float32", 2e-3)])
def test_cuda_sod_matches_cpu(precision, tol):
    cpu, n_cpu = _sod("cpu", precision)
    gpu, n_gpu = _sod("cuda", precision)
    assert n_cpu == n_gpu
    for k in cpu:
        scale = np.abs(cpu[k]).max()
        assert np.max(np.abs(cpu[k] - gpu[k])) <= tol * scale, k


@needs_cuda
def test_cuda_sedov_small_runs_and_conserves():
    sc = build_scene(os.path.join(SCENES, "sedov.py"), {"n": 50, "t_end": 0.05})
    s = Solver(sc, device="cuda")
    s.initialise()
    e0 = s.totals()["energy"]
    s.advance_to(sc.t_end)
    assert abs(s.totals()["energy"] - e0) < 1e-12 * e0
