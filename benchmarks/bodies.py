"""Flows around bodies: biconvex airfoil surface Cp against shock-expansion theory (with and without
adaptivity), written as a table and a plot.

  python -m benchmarks.bodies [--device cpu|cuda] [--dx 0.02] [--t-end 1.6] [--adapt 0,1] [--record]
                              [--save DIR]          (final particles of each case, one .npz each)
  python -m benchmarks.bodies --replot DIR [--record] (table and plot from saved cases, e.g. a GPU run)

The plot goes to benchmarks/out/figures only with --record; otherwise into the --replot or --save folder, or
benchmarks/out.
"""
import argparse
import os
import sys

import numpy as np

from benchmarks.common import FIGURES, OUT, SCENES, figure_line, header, replace_section, results_file, run_case
from warpsph.run import load_scene_module


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--dx", default="0.02")
    ap.add_argument("--t-end", type=float, default=1.6)
    ap.add_argument("--adapt", default="0")
    ap.add_argument("--record", action="store_true")
    ap.add_argument("--save", default="")
    ap.add_argument("--replot", default="")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    mod = load_scene_module(os.path.join(SCENES, "biconvex_airfoil.py"))
    if a.replot:
        head = open(os.path.join(a.replot, "header.txt")).read().strip()
        a.device = head.split("(")[-1].split(")")[0] if "cuda" in head else "cpu"
    else:
        head = header(a.device)
        if a.save:
            os.makedirs(a.save, exist_ok=True)
            open(os.path.join(a.save, "header.txt"), "w").write(head + "\n")
    lines = [f"### Biconvex airfoil, Mach 2, t/c = 0.1 ({a.device.split(':')[0]}, float64)", "", head, "",
             "Surface Cp over x/c in [0.1, 0.9] (16 bins per surface) against shock-expansion theory; errors as a "
             "fraction of the largest |Cp| of the theory (0.21).", "",
             "| dx | adapt | N (end) | steps | wall [s] | mean error | max error | penetrations |",
             "|---|---|---|---|---|---|---|---|"]
    curves = []

    def cases():
        if a.replot:
            for name in sorted(os.listdir(a.replot)):
                if name.startswith("airfoil_") and name.endswith(".npz"):
                    z = dict(np.load(os.path.join(a.replot, name), allow_pickle=False))
                    info = {k: z.pop(k).item() for k in list(z) if k.startswith("meta_")}
                    yield info["meta_dx"], bool(info["meta_adapt"]), info, z
            return
        for dx in [float(v) for v in a.dx.split(",") if v]:
            for ad in [bool(int(v)) for v in a.adapt.split(",") if v]:
                r = run_case("biconvex_airfoil.py", {"dx": dx, "t_end": a.t_end, "adapt": ad}, a.device, "float64")
                info = {"meta_dx": dx, "meta_adapt": int(ad), "meta_N": r["N"], "meta_steps": r["steps"],
                        "meta_wall": r["wall"], "meta_completed": int(r["completed"]), "meta_message": r["message"][:200],
                        "meta_penetrations": r["solver"].stats["penetrations"]}
                d = {k: r["data"][k] for k in ("x", "p", "rho", "m", "tag")}
                if a.save:
                    os.makedirs(a.save, exist_ok=True)
                    np.savez_compressed(os.path.join(a.save, f"airfoil_dx{dx:g}_adapt{int(ad)}.npz"), **d, **info)
                yield dx, ad, info, d

    for dx, ad, info, d in cases():
        if not info["meta_completed"]:
            row = (f"| {dx:g} | {ad} | {info['meta_N']} | {info['meta_steps']} | {info['meta_wall']:.1f} | "
                   f"FAILED: {info['meta_message'][:120]} |")
        else:
            m = mod.measure(d, mod.scene(dx=dx).walls)
            curves.append((dx, ad, m))
            row = (f"| {dx:g} | {ad} | {info['meta_N']} | {info['meta_steps']} | {info['meta_wall']:.1f} | "
                   f"{100 * m['mean_error']:.1f} % | {100 * m['max_error']:.1f} % | {info['meta_penetrations']} |")
        print(row, flush=True)
        lines.append(row)
    # the recorded figure goes to benchmarks/out/figures; without --record it goes to the saved or replotted
    # folder (or benchmarks/out), so that a trial run never overwrites the recorded one
    fig_dir = FIGURES if a.record else (a.replot or a.save or OUT)
    os.makedirs(fig_dir, exist_ok=True)
    png = os.path.join(fig_dir, f"airfoil_cp_{a.device.split(':')[0]}.png")
    try:
        import matplotlib  # noqa: F401  (the GPU machine has none: save there, replot here)
    except ImportError:
        curves = []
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
        lines += ["", figure_line(png)]
        print("plot:", png)
    if a.record:
        replace_section(results_file("bodies"), f"bodies:{a.device.split(':')[0]}", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
