"""Flows around bodies: biconvex airfoil surface Cp against shock-expansion theory (with and without
adaptivity), written as a table and a plot.

  python -m benchmarks.bodies [--device cpu|cuda] [--dx 0.02] [--t-end 1.6] [--adapt 0,1] [--record]
"""
import argparse
import os
import sys

import numpy as np

from benchmarks.common import RESULTS, ROOT, SCENES, header, replace_section, run_case
from warpsph.run import load_scene_module


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--dx", default="0.02")
    ap.add_argument("--t-end", type=float, default=1.6)
    ap.add_argument("--adapt", default="0")
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    mod = load_scene_module(os.path.join(SCENES, "biconvex_airfoil.py"))
    lines = [f"### Biconvex airfoil, Mach 2, t/c = 0.1 ({a.device}, float64)", "", header(a.device), "",
             "Surface Cp over x/c in [0.1, 0.9] (16 bins per surface) against shock-expansion theory; errors as a "
             "fraction of the largest |Cp| of the theory (0.21).", "",
             "| dx | adapt | N (end) | steps | wall [s] | mean error | max error | penetrations |",
             "|---|---|---|---|---|---|---|---|"]
    curves = []
    for dx in [float(v) for v in a.dx.split(",") if v]:
        for ad in [bool(int(v)) for v in a.adapt.split(",") if v]:
            r = run_case("biconvex_airfoil.py", {"dx": dx, "t_end": a.t_end, "adapt": ad}, a.device, "float64")
            if not r["completed"]:
                row = f"| {dx:g} | {ad} | {r['N']} | {r['steps']} | {r['wall']:.1f} | FAILED: {r['message'][:120]} |"
            else:
                m = mod.measure(r["data"], r["scene"].walls)
                curves.append((dx, ad, m))
                row = (f"| {dx:g} | {ad} | {r['N']} | {r['steps']} | {r['wall']:.1f} | {100 * m['mean_error']:.1f} % | "
                       f"{100 * m['max_error']:.1f} % | {r['solver'].stats['penetrations']} |")
            print(row, flush=True)
            lines.append(row)
    png = os.path.join(ROOT, "benchmarks", f"airfoil_cp_{a.device.split(':')[0]}.png")
    if curves:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 4.5))
        xs = np.linspace(0.0, 1.0, 200)
        from warpsph.exact.shocks import biconvex_cp
        tu, tl = biconvex_cp(np.clip(xs, 1e-3, 1 - 1e-3))
        ax.plot(xs, tu, "k-", lw=1.2, label="shock-expansion theory")
        for dx, ad, m in curves:
            lab = f"dx={dx:g}{' adaptive' if ad else ''}"
            ax.plot(m["x"], m["upper"], "o-", ms=3, label=lab + " upper")
            ax.plot(m["x"], m["lower"], "s--", ms=3, label=lab + " lower")
        ax.invert_yaxis()
        ax.set_xlabel("x / c")
        ax.set_ylabel("Cp")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(png, dpi=110)
        plt.close(fig)
        lines += ["", f"![airfoil Cp]({os.path.basename(png)})"]
    if a.record:
        replace_section(RESULTS, f"bodies:{a.device.split(':')[0]}", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
