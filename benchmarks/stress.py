"""Stress: strong shocks and near-vacuum cases run to their end times.

  python -m benchmarks.stress [--device cpu|cuda] [--precision float32|float64] [--record]

For each case: completed or not, min rho and p over the fluid, the energy balance error and the
L1 error where an exact solution exists. Shock tubes are open at both ends (frozen buffers moving
with the end states), so their energy balance subtracts the work of the end states,
(p_L u_L - p_R u_R) * t * cross-section.
"""
import argparse
import sys

import numpy as np

from benchmarks.common import results_file, blast_metrics, header, replace_section, run_case, tube_errors
from warpsph.exact.noh import noh_shock_radius
from warpsph.exact.riemann import TORO_TESTS

G53 = 5.0 / 3.0
# LeBlanc (e_L = 0.1, e_R = 1e-7, density ratio 1000, gamma 5/3) on [0, 9] up to t = 6, scaled by 1/9
LEBLANC = {"left": (1.0, 0.0, (G53 - 1) * 1.0 * 0.1), "right": (1.0e-3, 0.0, (G53 - 1) * 1.0e-3 * 1.0e-7),
           "x0": 1.0 / 3.0, "t_end": 6.0 / 9.0, "gamma": G53}


def cases(nx):
    out = []
    for k, (left, right, x0, t_end) in TORO_TESTS.items():
        out.append((f"Toro {k}", "shock_tube.py", {"nx": nx, "left": left, "right": right, "x0": x0,
                                                   "t_end": t_end}))
    out.append(("LeBlanc", "shock_tube.py", dict(LEBLANC, nx=nx)))
    out.append(("123 problem", "shock_tube.py", {"nx": nx, "left": (1.0, -2.0, 0.4), "right": (1.0, 2.0, 0.4),
                                                 "t_end": 0.15}))
    out.append(("Noh 2D", "noh.py", {"n": 100, "dim": 2}))
    out.append(("Sedov 2D, p ratio 1e6", "sedov.py", {"n": 100, "dim": 2, "pressure_ratio": 1.0e6}))
    return out


def noh_post_shock(r):
    """Mean density between 0.3 and 0.8 shock radii: the post-shock state away from the centre."""
    d = r["data"]
    rr = np.linalg.norm(d["x"], axis=1)
    rs = noh_shock_radius(r["t"], r["scene"].gamma)
    sel = (rr > 0.3 * rs) & (rr < 0.8 * rs) & (d["tag"] == 0)
    return float(d["rho"][sel].mean())


def energy_error(name, r):
    sc = r["scene"]
    e0, e1 = r["e0"], r["e1"]
    if sc.name == "shock_tube":
        (rl, ul, pl), (rr, ur, pr) = sc.params["left"], sc.params["right"]
        area = 1.0
        if sc.dim > 1:
            area = np.prod([hi - lo for lo, hi in sc.domain[1:]])
        work = (pl * ul - pr * ur) * r["t"] * area
        # the buffers' own energy does not change; only the fluid's does
        return abs(e1 - e0 - work) / abs(e0)
    return abs(e1 - e0) / abs(e0)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--precision", default="float64")
    ap.add_argument("--nx", type=int, default=400)
    ap.add_argument("--record", action="store_true")
    ap.add_argument("--integrator", default="rk2", choices=("rk2", "kdk"), help="time integrator (solver option)")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    suffix = "" if a.integrator == "rk2" else f":{a.integrator}"
    lines = [f"### Stress ({a.device}, {a.precision}" + (", kick-drift-kick leapfrog)" if suffix else ")"), "", header(a.device), "",
             "| case | N | steps | wall [s] | completed | min rho | min p | energy balance error | L1 rho |",
             "|---|---|---|---|---|---|---|---|---|"]
    all_ok = True
    for name, scene, params in cases(a.nx):
        r = run_case(scene, params, a.device, a.precision, options={"integrator": a.integrator})
        if scene == "shock_tube.py" and r["completed"]:
            l1 = f"{tube_errors(r['scene'], r['data'], r['t'])['rho']:.3e}"
        elif r["completed"]:
            b = blast_metrics(r["scene"], r["data"], r["t"], 2.0 / params["n"] if scene == "noh.py" else 1.0 / params["n"])
            l1 = f"{b['rho_L1']:.3e} (peak {b['peak_rho']:.2f})"
            if scene == "noh.py":
                post = noh_post_shock(r)
                l1 += f"; post-shock rho {post:.2f} ({100 * (post / 16.0 - 1):+.1f} % of 16)"
        else:
            l1 = "-"
        ee = energy_error(name, r)
        ok = r["completed"] and r["finite"] and r["min_rho"] > 0 and r["min_p"] > 0
        all_ok &= ok
        print(f"{name:22s} N={r['N']:6d} steps={r['steps']:6d} wall={r['wall']:7.1f}s completed={r['completed']} "
              f"min rho {r['min_rho']:.3e} min p {r['min_p']:.3e} energy err {ee:.2e} L1 rho {l1}"
              + ("" if r["completed"] else "\n    " + r["message"][:300]))
        lines.append(f"| {name} | {r['N']} | {r['steps']} | {r['wall']:.1f} | {'yes' if ok else 'NO'} | "
                     f"{r['min_rho']:.3e} | {r['min_p']:.3e} | {ee:.2e} | {l1} |")
    if a.record:
        replace_section(results_file("stress"), f"stress:{a.device.split(':')[0]}:{a.precision}{suffix}", "\n".join(lines))
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
