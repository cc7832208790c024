"""Adaptive resolution benchmark: Sod (1D) with shock-based adaptivity against uniform runs.

  python -m benchmarks.adaptivity [--device cpu|cuda] [--nx 200] [--record]

Uniform runs at ds_max = 1/nx and at ds_min = 1/(2 nx) (equal-mass lattices, the shock_tube
scene), and the adaptive run started from the ds_max lattice with ds_min = ds_max / 2. Volume
based adaptivity drives every particle towards V_ref = ds^d, so the low-density right state (8x
the left spacing in 1D) is split down to ds_max as well: the adaptive run ends with more
particles on the right than either equal-mass uniform run. The `volume` runs start every particle
on one lattice (masses rho dx), the start volume-based adaptivity keeps. Particle counts are of
fluid particles in [0, 1] at t_end.
"""
import argparse
import sys

import numpy as np

from benchmarks.common import RESULTS, header, replace_section, run_case, tube_errors


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--nx", type=int, default=200)
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    nx = a.nx
    rows = []
    cases = []
    for masses in ("equal", "volume"):
        cases += [(f"{masses} masses, uniform ds_max (nx={nx})", {"nx": nx, "masses": masses}, None),
                  (f"{masses} masses, uniform ds_min (nx={2 * nx})", {"nx": 2 * nx, "masses": masses}, None),
                  (f"{masses} masses, adaptive ds_min = ds_max/2", {"nx": nx, "masses": masses}, {"adapt": True}),
                  (f"{masses} masses, adaptive + shifting", {"nx": nx, "masses": masses},
                   {"adapt": True, "shift": True}),
                  # ablations: where the error comes from
                  (f"{masses} masses, volume adaptivity only (no shock refinement)", {"nx": nx, "masses": masses},
                   {"adapt": True, "adapt_shock": False}),
                  (f"{masses} masses, adaptive, splits only", {"nx": nx, "masses": masses},
                   {"adapt": True, "adapt_merge": False})]
    lines = [f"### Adaptivity: Sod 1D ({a.device}, float64)", "", header(a.device), "",
             "| run | fluid N in [0,1] | steps | wall [s] | splits | merges | L1 rho | L1 u | L1 p |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, params, opts in cases:
        r = run_case("shock_tube.py", params, a.device, "float64", options=opts)
        d = r["data"]
        f = (d["tag"] == 0) & (d["x"][:, 0] >= 0) & (d["x"][:, 0] <= 1)
        err = tube_errors(r["scene"], d, r["t"]) if r["completed"] else {"rho": np.nan, "u": np.nan, "p": np.nan}
        st = r["solver"].stats
        row = (f"| {name} | {int(f.sum())} | {r['steps']} | {r['wall']:.1f} | {st.get('splits', 0)} | "
               f"{st.get('merges', 0)} | {err['rho']:.3e} | {err['u']:.3e} | {err['p']:.3e} |"
               + ("" if r["completed"] else " FAILED"))
        print(row, flush=True)
        lines.append(row)
        rows.append(row)
    if a.record:
        replace_section(RESULTS, f"adaptivity:{a.device.split(':')[0]}", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
