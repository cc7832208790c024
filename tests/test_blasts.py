"""Small Sedov and Noh runs on the CPU: stable, conservative, and close to the exact solutions.

The full-resolution comparisons (1e4 particles) are in benchmarks/accuracy.py and stress.py.
"""
import numpy as np

from benchmarks.common import blast_metrics, run_case
from warpsph.exact.noh import noh_shock_radius
from warpsph.exact.sedov import sedov


def test_sedov_small():
    r = run_case("sedov.py", {"n": 50, "dim": 2, "t_end": 0.05})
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
