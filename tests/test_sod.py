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
    # measured 3.62e-3, 7.20e-3, 4.07e-3 (the sharp start: 7.39e-3, 1.33e-2, 8.91e-3; PySPH's MAGMA2 on the
    # same set-up 4.99e-3, 1.22e-2, 5.83e-3: benchmarks/riemann_startup.py)
    err, s, d = sod_errors()
    print("Sod 1D nx=400 L1:", err)
    assert err["rho"] <= 4.0e-3 and err["u"] <= 9.5e-3 and err["p"] <= 4.5e-3, err
    assert s.stats["h_unconverged"] == 0
    # the default start is the exact solution a little after t = 0; the undisturbed lattices: 400 particles
    # per unit length on the left at cell centres dx/2, 3dx/2, ..., equal masses, the right lattice at its
    # own cell centres x0 + dx_R/2, ... (the gas at rest has not moved)
    assert s.scene.t_start > 0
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
    rk2_steps = 522  # the default run above (test_sod_1d_beats_bounds)
    print("Sod 1D nx=400 leapfrog L1:", err, "steps", s.step_count)
    assert err["rho"] <= 4.0e-3 and err["u"] <= 9.5e-3 and err["p"] <= 4.5e-3, err
    assert abs(s.step_count - rk2_steps) <= 0.05 * rk2_steps


def test_sod_sharp_lattice_runs_and_is_close():
    # the sharp jump at t = 0 (t_start = 0): measured 1.52e-2 at this nx
    err, s, _ = sod_errors(t_start=0, nx=200)
    assert s.scene.t_start == 0.0 and s.scene.params["t_start"] == 0.0
    assert err["rho"] < 2.0e-2


# name: left, right, t_end; the start the rule must pick at nx = 400 (True: the exact solution at t_start > 0)
STARTS = {
    "sod": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.2, True),
    "one rarefaction": ((1.0, 0.0, 1.0), (0.31677, 1.2149, 0.2), 0.2, True),
    "two rarefactions": ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.15, False),
    "colliding streams": ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 0.035, False),
    "strong shock, equal densities": ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 0.012, False),
    "contact": ((1.0, 0.0, 1.0), (0.25, 0.0, 1.0), 0.2, False),
    # two coarse spacings (1/4 each) would take longer than a tenth of t_end: the start-up stops there
    "ratio 100, coarse": ((1.0, 0.0, 1.0), (0.01, 0.0, 0.01), 0.15, True),
}


@pytest.mark.parametrize("name", list(STARTS))
def test_startup_rule_starts_late_only_where_the_waves_shrink_the_jump(name):
    """The default start-up: the exact solution after the fastest signal has crossed two spacings of the
    coarser lattice (at most a tenth of t_end) where the waves have split the initial density jump into
    smaller ones, else the sharp jump."""
    from scenes.shock_tube import max_signal_speed
    left, right, t_end, late = STARTS[name]
    nx = 400
    sc = build_scene(TUBE, {"nx": nx, "left": left, "right": right, "t_end": t_end})
    if not late:
        assert sc.t_start == 0.0
        return
    coarse = max(1.0, left[0] / right[0]) / nx
    want = min(2.0 * coarse / max_signal_speed(left, right, 1.4, t_end), 0.1 * t_end)
    assert sc.t_start == pytest.approx(want, rel=1e-12)
    assert sc.output_times() == [t_end]
    P = sc.particles
    assert np.ptp(P["m"]) == 0.0
    # the state is the exact solution at t_start, the gases' lattices meeting at the contact
    r_, u_, p_ = sc.exact(P["x"], sc.t_start).values()
    assert np.allclose(P["rho"], r_) and np.allclose(P["v"][:, 0], u_) and np.allclose(P["p"], p_)
    # a quarter of the resolution: the start-up would take more than a tenth of the run, and stops there
    coarse_sc = build_scene(TUBE, {"nx": nx // 4, "left": left, "right": right, "t_end": t_end})
    assert coarse_sc.t_start == pytest.approx(0.1 * t_end, rel=1e-12)


@pytest.mark.parametrize("name", ["sod", "one rarefaction", "ratio 100, coarse"])
def test_late_start_is_no_worse_than_the_sharp_one(name):
    # nx = 400; on 15 Riemann problems with PySPH beside: benchmarks/riemann_startup.py
    left, right, t_end, _ = STARTS[name]
    prm = {"nx": 400, "left": left, "right": right, "t_end": t_end}
    late, s, _ = sod_errors(**prm)
    sharp, _, _ = sod_errors(t_start=0, **prm)
    print(name, "late", late, "sharp", sharp)
    assert s.scene.t_start > 0 and s.time == pytest.approx(t_end)
    for q in ("rho", "u", "p"):
        assert late[q] <= sharp[q], (q, late[q], sharp[q])


def test_late_start_places_the_far_lattices_where_the_gas_has_carried_them():
    # Sod in a stream moving at 0.5: the undisturbed lattices have moved by 0.5 t_start
    nx = 400
    sc = build_scene(TUBE, {"nx": nx, "left": (1.0, 0.5, 1.0), "right": (0.125, 0.5, 0.1)})
    ts = sc.t_start
    assert ts > 0
    x = np.sort(sc.particles["x"][:, 0])
    left = x[(x > 0.0) & (x < 0.4)] - 0.5 * ts
    assert np.max(np.abs((left * nx - 0.5) - np.round(left * nx - 0.5))) < 1e-6
    dxr = 8.0 / nx
    right = x[(x > 0.6) & (x < 1.0)] - 0.5 * ts
    assert np.max(np.abs((right - 0.5) / dxr - 0.5 - np.round((right - 0.5) / dxr - 0.5))) < 1e-6


def test_start_options_are_checked():
    from warpsph.errors import WarpsphError
    with pytest.raises(WarpsphError, match="t_start = 0.3 must be >= 0 and below t_end = 0.2"):
        build_scene(TUBE, {"t_start": 0.3})
    with pytest.raises(WarpsphError, match="smooth = 2.0 and t_start = 0.01"):
        build_scene(TUBE, {"t_start": 0.01, "smooth": 2})
    sc = build_scene(TUBE, {"smooth": 2})  # an explicit smoothing starts at t = 0
    assert sc.t_start == 0.0 and sc.params["smooth"] == 2.0


@pytest.mark.slow
def test_sod_2d_matches_1d_profile():
    # measured 7.63e-3 (the sharp start 8.46e-3; the tanh smoothing of 1.5 spacings this scene once chose in 2D
    # gave 6.2e-3 here, but it is worse than sharp on rarefactions and colliding streams)
    err, s, d = sod_errors(dim=2)
    print("Sod 2D nx=400 L1:", err)
    assert s.scene.t_start > 0
    assert err["rho"] <= 8.0e-3, err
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
