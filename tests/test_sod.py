"""Sod's shock tube against the exact Riemann solution (issue acceptance bounds)."""
import os

import numpy as np
import pytest

from benchmarks.common import tube_errors
from tests.conftest import SCENES
from warpsph.run import build_scene
from warpsph.solver import Solver

TUBE = os.path.join(SCENES, "shock_tube.py")


def sod_errors(options=None, precision=None, **params):
    """Run the shock tube to its end; L1 errors over [0.1, 0.9] (benchmarks.common.tube_errors)."""
    sc = build_scene(TUBE, params)
    sc.options.update(**(options or {}))
    s = Solver(sc, device="cpu", precision=precision)
    s.advance_to(sc.t_end)
    d = s.particles.to_numpy()
    return tube_errors(sc, d, sc.t_end), s, d


def test_sod_1d_beats_bounds():
    err, s, d = sod_errors()
    print("Sod 1D nx=400 L1:", err)
    assert err["rho"] <= 5.0e-3 and err["u"] <= 1.1e-2 and err["p"] <= 6.0e-3, err
    assert s.stats["h_unconverged"] == 0
    # the initial lattices: 400 particles per unit length on the left at cell centres dx/2, 3dx/2, ...,
    # equal masses, the right lattice at its own cell centres x0 + dx_R/2, ...
    x0 = np.sort(s.scene.particles["x"][:, 0])
    left = x0[(x0 > 0.0) & (x0 < 0.45)]
    assert np.allclose(np.diff(left), 1.0 / 400, rtol=1e-6)
    assert np.max(np.abs((left * 400 - 0.5) - np.round(left * 400 - 0.5))) < 1e-6
    right = x0[(x0 > 0.56) & (x0 < 1.0)]
    dxr = 1.0 / 400 * 8.0
    assert np.max(np.abs((right - 0.5) / dxr - 0.5 - np.round((right - 0.5) / dxr - 0.5))) < 1e-6
    assert np.ptp(s.scene.particles["m"]) == 0.0


def test_sod_leapfrog_beats_the_same_bounds_in_half_the_evaluations():
    # the kick-drift-kick leapfrog: one evaluation per step instead of two, same time step rule
    err, s, d = sod_errors(options={"integrator": "kdk"})
    rk2_steps = 585  # the default run above (test_sod_1d_beats_bounds)
    print("Sod 1D nx=400 leapfrog L1:", err, "steps", s.step_count)
    assert err["rho"] <= 5.0e-3 and err["u"] <= 1.1e-2 and err["p"] <= 6.0e-3, err
    assert abs(s.step_count - rk2_steps) <= 0.05 * rk2_steps


def test_sod_sharp_lattice_runs_and_is_close():
    # measured 1.52e-2 (the smoothed default gives 6.4e-3 at this nx)
    err, _, _ = sod_errors(smooth=0, nx=200)
    assert err["rho"] < 2.0e-2


@pytest.mark.slow
def test_sod_2d_matches_1d_profile():
    err, s, d = sod_errors(dim=2)
    print("Sod 2D nx=400 L1:", err)
    assert err["rho"] <= 6.5e-3, err
    # the tube stays one-dimensional: transverse velocity is noise-level next to u* = 0.93
    vy = np.abs(d["v"][d["tag"] == 0, 1])
    print("transverse velocity: mean", vy.mean(), "max", vy.max())
    assert vy.mean() < 1e-2 and vy.max() < 0.1  # measured 5.6e-3 and 5.8e-2


def test_moving_states_behave_as_infinite_tube():
    # Toro test 5-like: both states move; the solution in [0, 1] must still be the exact one
    err, s, d = sod_errors(left=(5.99924, 19.5975, 460.894), right=(5.99242, -6.19633, 46.0950), t_end=0.035,
                           nx=200)
    print("moving states L1:", err)
    assert err["rho"] < 0.25 and err["u"] < 0.35
    assert np.all(d["rho"] > 0) and np.all(d["p"] > 0)


def test_sod_float32_matches_float64():
    e32, _, _ = sod_errors(precision="float32", nx=200)
    e64, _, _ = sod_errors(precision="float64", nx=200)
    for k in ("rho", "u", "p"):
        assert abs(e32[k] - e64[k]) < 0.02 * e64[k], (k, e32[k], e64[k])


@pytest.mark.parametrize("dim", [1, 2])
def test_volume_masses_sit_on_one_lattice(dim):
    """masses = 'volume': both states on the left state's lattice (1/nx, `layers` rows across in 2D),
    each particle's mass rho(x) dx^d, so the masses add up to the tube's integral of rho and the
    summation density away from the jump is each state's density."""
    nx, layers = 50, 8
    sc = build_scene(TUBE, {"nx": nx, "dim": dim, "layers": layers, "masses": "volume"})
    P = sc.particles
    x, m = np.asarray(P["x"]), np.asarray(P["m"])
    dx = 1.0 / nx
    for k in range(dim):
        u = np.unique(np.round(x[:, k] / dx - 0.5, 6))
        assert np.allclose(u, np.round(u)), k  # every coordinate on the cell centres of one lattice
    if dim == 2:
        assert np.allclose(np.unique(x[:, 1]), (np.arange(layers) + 0.5) * dx)
    assert np.allclose(m, np.asarray(P["rho"]) * dx ** dim, rtol=1e-12)
    s = Solver(sc, device="cpu")
    s.initialise()
    d = s.particles.to_numpy()
    xs = d["x"][:, 0]
    f = d["tag"] == 0
    for lo, hi, want in ((0.1, 0.3, 1.0), (0.7, 0.9, 0.125)):
        sel = f & (xs > lo) & (xs < hi)
        assert np.allclose(d["rho"][sel], want, rtol=5e-3), (lo, d["rho"][sel].min(), d["rho"][sel].max())
