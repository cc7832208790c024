"""Wall benchmarks: reflected shocks, the compression corner resolution sweep and the Woodward-Colella
blast waves, against exact or reference values.

  python -m benchmarks.walls [--device cpu|cuda] [--corner-dx 0.04,0.02] [--blast-nx 400,800] [--record]
"""
import argparse
import os
import sys
import time

import numpy as np

from benchmarks.common import SCENES, results_file, header, replace_section, run_case
from warpsph.run import load_scene_module


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--precision", default="float64")
    ap.add_argument("--corner-dx", default="0.04,0.02")
    ap.add_argument("--corner-t", type=float, default=1.5)
    ap.add_argument("--ghost-refine", type=int, default=2)
    ap.add_argument("--blast-nx", default="400,800")
    ap.add_argument("--reference-cells", type=int, default=8000)
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    shock_mod = load_scene_module(os.path.join(SCENES, "wall_shock.py"))
    lines = [f"### Walls ({a.device}, {a.precision})", "", header(a.device), "",
             "Wall shock (gas at speed u into a closed slip wall, t = 0.4; plateau = middle half of the "
             "shocked gas):", "",
             "| case | N | steps | wall [s] | shock speed (exact) | rho (exact) | p (exact) | worst error | penetrations |",
             "|---|---|---|---|---|---|---|---|---|"]
    for dim, nx, u in ((1, 200, 1.0), (1, 200, 5.0), (2, 80, 1.0), (2, 80, 5.0)):
        r = run_case("wall_shock.py", {"dim": dim, "nx": nx, "u": u, "t_end": 0.4}, a.device, a.precision)
        if not r["completed"]:
            row = f"| {dim}D nx={nx} u={u:g} | {r['N']} | {r['steps']} | {r['wall']:.1f} | FAILED: {r['message'][:150]} |"
            print(row, flush=True)
            lines.append(row)
            continue
        ref, S, rho2, p2 = shock_mod.measure(r["data"], r["t"], u=u)
        worst = max(abs(S / ref.speed - 1), abs(rho2 / ref.rho - 1), abs(p2 / ref.p - 1))
        row = (f"| {dim}D nx={nx} u={u:g} | {r['N']} | {r['steps']} | {r['wall']:.1f} | {S:.4f} ({ref.speed:.4f}) | "
               f"{rho2:.4f} ({ref.rho:.4f}) | {p2:.4f} ({ref.p:.4f}) | {100 * worst:.2f} % | "
               f"{r['solver'].stats['penetrations']} |")
        print(row, flush=True)
        lines.append(row)
    mod = load_scene_module(os.path.join(SCENES, "compression_corner.py"))
    lines += ["", f"Compression corner (Mach 2.5, 15 degrees, t = {a.corner_t:g}, ghost layers fitted to the floor and "
              f"the ramp, {a.ghost_refine}x finer than the fluid; N counts the ghosts); theta-beta-Mach: shock angle 36.94 deg, p2/p1 = 2.4675:", "",
              "| dx | N (end) | steps | wall [s] | shock angle [deg] | error | plateau p/p_inf | error | penetrations |",
              "|---|---|---|---|---|---|---|---|---|"]
    for dx in [float(v) for v in a.corner_dx.split(",") if v]:
        r = run_case("compression_corner.py", {"dx": dx, "t_end": a.corner_t, "ghost_refine": a.ghost_refine},
                     a.device, a.precision)
        m = mod.measure(r["data"], dx=dx)
        row = (f"| {dx:g} | {r['N']} | {r['steps']} | {r['wall']:.1f} | {m['beta']:.2f} | "
               f"{m['beta'] - m['beta_exact']:+.2f} | {m['plateau']:.4f} | "
               f"{100 * (m['plateau'] / m['plateau_exact'] - 1):+.2f} % | {r['solver'].stats['penetrations']} |"
               + ("" if r["completed"] else " FAILED: " + r["message"][:200]))
        print(row, flush=True)
        lines.append(row)
    from benchmarks.fv1d import woodward_colella
    t0 = time.time()
    xr, rr, _, _ = woodward_colella(a.reference_cells)
    kr = int(np.argmax(rr))
    lines += ["", f"Woodward-Colella blast waves, t = 0.038. Reference: MUSCL-Hancock/HLLC finite volumes "
              f"with {a.reference_cells} cells (benchmarks/fv1d.py, {time.time() - t0:.0f} s): peak rho "
              f"{rr[kr]:.3f} at x = {xr[kr]:.4f}; Woodward & Colella (1984) report a peak of about 6 near x = 0.78.",
              "", "| nx | steps | wall [s] | completed | min rho | min p | peak rho | at x | L1 rho vs reference |",
              "|---|---|---|---|---|---|---|---|---|"]
    for nx in [int(v) for v in a.blast_nx.split(",") if v]:
        r = run_case("blast.py", {"nx": nx}, a.device, a.precision)
        d = r["data"]
        f = d["tag"] == 0
        k = int(np.argmax(d["rho"][f]))
        l1 = float(np.mean(np.abs(d["rho"][f] - np.interp(d["x"][f, 0], xr, rr))))
        row = (f"| {nx} | {r['steps']} | {r['wall']:.1f} | {'yes' if r['completed'] else 'NO'} | {r['min_rho']:.3e} | "
               f"{r['min_p']:.3e} | {d['rho'][f][k]:.3f} | {d['x'][f][k, 0]:.4f} | {l1:.3f} |")
        print(row, flush=True)
        lines.append(row)
    text = "\n".join(lines)
    if a.record:
        replace_section(results_file("walls"), f"walls:{a.device.split(':')[0]}:{a.precision}", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
