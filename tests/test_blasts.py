"""Small Sedov and Noh runs on the CPU: stable, conservative, and close to the exact solutions.

The full-resolution comparisons (1e4 particles) are in benchmarks/accuracy.py and stress.py.
"""
import os

import numpy as np
import pytest

from benchmarks.common import SCENES, blast_metrics, run_case
from warpsph.errors import WarpsphError
from warpsph.run import build_scene
from warpsph.solver import Solver
from warpsph.exact.noh import noh_shock_radius
from warpsph.exact.sedov import sedov


@pytest.mark.parametrize("layout", ["box", "disc"])
def test_sedov_small(layout):
    r = run_case("sedov.py", {"n": 50, "dim": 2, "t_end": 0.05, "layout": layout})
    assert r["completed"] and r["min_rho"] > 0 and r["min_p"] > 0
    assert abs(r["e1"] - r["e0"]) < 1e-12 * r["e0"]  # total energy to round-off
    b = blast_metrics(r["scene"], r["data"], r["t"], 0.02)
    R = sedov(2, 5.0 / 3.0).shock_radius(0.05)
    # measured at this coarse resolution: peak 2.39 at r = 0.270 (exact radius 0.258, bins of 0.02)
    assert abs(b["r_peak"] / R - 1) < 0.08 and b["peak_rho"] > 2.0


def test_noh_small():
    r = run_case("noh.py", {"n": 50, "dim": 2, "t_end": 0.3})
    assert r["completed"] and r["min_rho"] > 0 and r["min_p"] > 0
    d = r["data"]
    rr = np.linalg.norm(d["x"], axis=1)
    rs = noh_shock_radius(0.3)
    pre = (rr > 1.5 * rs) & (rr < 0.5)
    # the converging pre-shock flow: rho = 1 + t / r
    assert abs(np.mean(d["rho"][pre] / (1 + 0.3 / rr[pre])) - 1) < 0.02
    post = (rr > 0.3 * rs) & (rr < 0.8 * rs)
    # measured 12.7 at this resolution (exact 16; 15.6 at 100^2, benchmarks/stress.py)
    assert d["rho"][post].mean() > 11.0
    # the cold inflow uses the dual-energy rule, so energy is conserved to 1e-8 rather than round-off
    assert abs(r["e1"] - r["e0"]) < 1e-6 * r["e0"]


@pytest.mark.parametrize("dim,n", [(2, 60), (3, 24)])
def test_sedov_disc_layout_is_uniform(dim, n):
    """The disc/ball layout (shells of equal-volume particles): the masses add up to rho0 times the
    ball's volume, and the summation density inside is rho0 to within a percent."""
    sc = build_scene(os.path.join(SCENES, "sedov.py"), {"n": n, "dim": dim, "layout": "disc", "t_end": 0.02})
    m = np.asarray(sc.particles["m"])
    ball = np.pi * 0.25 if dim == 2 else np.pi / 6.0
    assert abs(m.sum() / ball - 1.0) < 1e-12
    assert not any(sc.periodic)
    s = Solver(sc, device="cpu")
    s.initialise()
    d = s.particles.to_numpy(("x", "rho"))
    r = np.linalg.norm(d["x"], axis=1)
    inner = d["rho"][(r < 0.5 - 3.0 / n) & (r > 3.0 / n)]
    assert np.median(np.abs(inner - 1.0)) < 5e-3 and np.percentile(np.abs(inner - 1.0), 99) < 0.03


def test_sedov_disc_refuses_a_disc_the_shock_would_reach():
    with pytest.raises(WarpsphError, match="shock"):
        build_scene(os.path.join(SCENES, "sedov.py"), {"n": 60, "dim": 2, "layout": "disc", "t_end": 0.2})


@pytest.mark.slow
def test_woodward_colella_with_the_plain_leapfrog():
    """The interacting blasts at nx = 400 with the plain leapfrog (no fallback to rescue it). Before the
    reconstruction's quadratic term was capped at its linear one (docs/decisions/quadratic-term-bound.md), its
    overshoot drove e negative at step 15103."""
    r = run_case("blast.py", {"nx": 400}, options={"integrator": "kdk"})
    assert r["completed"], r["message"]
    assert r["min_rho"] > 0 and r["min_p"] > 0
    # the ghost walls' pair forces are not antisymmetric within the fluid: the fluid's total energy drifts by
    # 5.2e-4 of it over this run, with the leapfrog and with TVD-RK2 alike (measured)
    assert abs(r["e1"] - r["e0"]) < 1e-3 * r["e0"]
