"""Double Mach reflection to t = 0.2: uniform against adaptive resolution, Mach stem and triple point
against a finite-volume reference (benchmarks/fv2d.py), density pictures.

Run (meant for CUDA; writes one .npz of the final particles per case into OUT):
  python -m benchmarks.double_mach run --device cuda --out DIR [--ny 100,140] [--uniform-ny 100,140]
                                      [--shock-ny 100]   (adaptive runs with ds_min = dx/2 at shocks)
Report (here; reads DIR and renders dmr_*.png into DIR; with --record into benchmarks/out/figures):
  python -m benchmarks.double_mach report DIR [--fv-ny 240] [--record]
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from benchmarks.common import ROOT, figure_path, header, replace_section, results_file, run_case
from warpsph.run import load_scene_module

MOD = os.path.join(ROOT, "scenes", "double_mach.py")


def run(a):
    os.makedirs(a.out, exist_ok=True)
    cases = [("volume-adaptive", int(n), True, False) for n in a.ny.split(",") if n] + \
        [("shock-adaptive", int(n), True, True) for n in a.shock_ny.split(",") if n] + \
        [("uniform", int(n), False, False) for n in a.uniform_ny.split(",") if n]
    meta = {"header": header(a.device), "cases": []}
    for name, ny, adapt, shock in cases:
        print(f"double Mach reflection: {name} ny = {ny} ...", flush=True)
        r = run_case("double_mach.py", {"ny": ny, "adapt": adapt, "adapt_shock": shock}, device=a.device,
                     precision=a.precision)
        d = r["data"]
        s = r["solver"]
        fluid = d["tag"] == 0
        tag = f"{name}_ny{ny}"
        np.savez_compressed(os.path.join(a.out, f"{tag}.npz"), **{k: d[k] for k in ("x", "rho", "p", "tag", "m")})
        st = {k: int(v) for k, v in s.stats.items() if isinstance(v, (int, np.integer))}
        row = {"case": tag, "ny": ny, "adapt": adapt, "completed": r["completed"], "message": r["message"][:300],
               "t": r["t"], "steps": r["steps"], "wall": r["wall"], "N_fluid": int(fluid.sum()), "N": r["N"],
               "stats": st}
        print(json.dumps(row), flush=True)
        meta["cases"].append(row)
        with open(os.path.join(a.out, "meta.json"), "w") as f:
            json.dump(meta, f, indent=1)
    return 0


def picture(path, d, title, xlim=(0.0, 3.2), bins=(640, 200)):
    """Density binned onto an image (mean per pixel; empty pixels blank), so the file stays small."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    f = (d["tag"] == 0) | (d["tag"] == 5)
    x, y, rho = d["x"][f, 0], d["x"][f, 1], d["rho"][f]
    rng = [list(xlim), [0.0, 1.0]]
    num, _, _ = np.histogram2d(x, y, bins=bins, range=rng, weights=rho)
    cnt, _, _ = np.histogram2d(x, y, bins=bins, range=rng)
    img = np.where(cnt > 0, num / np.maximum(cnt, 1), np.nan)
    fig, ax = plt.subplots(figsize=(10, 3.4))
    im = ax.imshow(img.T, origin="lower", extent=(*xlim, 0, 1), cmap="viridis", vmin=1.4, vmax=22,
                   interpolation="nearest")
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, ax=ax, label="density", fraction=0.02)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def report(a):
    mod = load_scene_module(MOD)
    meta = json.load(open(os.path.join(a.dir, "meta.json")))
    from benchmarks import fv2d
    from benchmarks.common import OUT
    t0 = time.time()
    cache = os.path.join(OUT, f"fv2d_dmr_ny{a.fv_ny}.json")  # the reference takes minutes: keep it
    if os.path.exists(cache):
        ref, fv_steps, fv_wall = json.load(open(cache))
    else:
        ref, fv_steps, fv_wall, _ = fv2d.measure(a.fv_ny)
        os.makedirs(OUT, exist_ok=True)
        json.dump([ref, fv_steps, fv_wall], open(cache, "w"))
    print(f"FV reference {int(3.2 * a.fv_ny)} x {a.fv_ny}: {ref} ({time.time() - t0:.0f} s)")
    dev = "cuda" if "cuda" in meta["header"] else "cpu"
    lines = [f"### Double Mach reflection (t = 0.2, {dev}, float64)", "", meta["header"], "",
             f"Reference: benchmarks/fv2d.py (MUSCL-Hancock + HLLC, {int(3.2 * a.fv_ny)} x {a.fv_ny} cells, "
             f"{fv_steps} steps, {fv_wall:.0f} s on this CPU): Mach stem foot x = {ref['mach_stem_x']:.3f}, "
             f"triple point ({ref['triple_point'][0]:.3f}, {ref['triple_point'][1]:.3f}). Both are found by "
             f"`measure` in scenes/double_mach.py (the front where p crosses 58.75).", "",
             "| case | completed | fluid N (end) | steps | wall [s] | splits / merges | Mach stem x (error) | "
             "triple point (error) | picture |", "|---|---|---|---|---|---|---|---|---|"]
    for row in meta["cases"]:
        d = dict(np.load(os.path.join(a.dir, row["case"] + ".npz")))
        m = mod.measure(d, t=0.2, ny=row["ny"]) if row["completed"] else None
        png = f"dmr_{row['case']}.png"
        picture(figure_path(png) if a.record else os.path.join(a.dir, png), d, f"{row['case']}: density at t = {row['t']:.3f}",
                bins=(int(3.2 * row["ny"]), row["ny"]))
        st = row["stats"]
        sm = f"{st.get('splits', 0)} / {st.get('merges', 0)}" if row["adapt"] else "-"
        if m:
            es = m["mach_stem_x"] - ref["mach_stem_x"]
            tp, rt = m["triple_point"], ref["triple_point"]
            stem = f"{m['mach_stem_x']:.3f} ({es:+.3f})"
            trip = f"({tp[0]:.3f}, {tp[1]:.3f}) ({tp[0] - rt[0]:+.3f}, {tp[1] - rt[1]:+.3f})"
        else:
            stem = trip = f"failed at t = {row['t']:.4f}"
        lines.append(f"| {row['case']} | {'yes' if row['completed'] else 'NO'} | {row['N_fluid']} | {row['steps']} | "
                     f"{row['wall']:.0f} | {sm} | {stem} | {trip} | `benchmarks/out/figures/{png}` (drawn by `--record`, "
                     f"not committed) |")
    text = "\n".join(lines)
    print(text)
    if a.record:
        dev = "cuda" if "cuda" in meta["header"] else "cpu"
        replace_section(results_file("double_mach"), f"double_mach:{dev}", text)
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--device", default="cuda")
    r.add_argument("--precision", default="float64")
    r.add_argument("--out", required=True)
    r.add_argument("--ny", default="100,140")
    r.add_argument("--shock-ny", default="")
    r.add_argument("--uniform-ny", default="100,140")
    p = sub.add_parser("report")
    p.add_argument("dir")
    p.add_argument("--fv-ny", type=int, default=240)
    p.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    return run(a) if a.cmd == "run" else report(a)


if __name__ == "__main__":
    sys.exit(main())
