"""Compression corner (Mach 2.5, 15 degrees) with and without adaptivity, as in the paper's figure 3: shock
angle and ramp plateau pressure against theta-beta-Mach, the shock's 10-90 % thickness, particle counts and
wall time, and the velocity divergence of each run one above the other.

  python -m benchmarks.corner run --device cuda --cases u0.02,a0.02,u0.01 --out DIR
  python -m benchmarks.corner report DIR [DIR2 ...] [--picture-dx DX] [--record]

A case is `u<dx>` (uniform), `a<dx>` (local adaptivity within 0.1 of the floor and the ramp and solution
adaptivity at the shock, ds_min = dx / 2) or `s<dx>` (solution adaptivity only). `-o name=value` sets a solver
option for every case (its file is named by the case alone, so a variant needs a --out of its own). `run`
writes DIR/<case>.npz (the final particles and the figures) and DIR/header.txt, with no matplotlib needed;
`report` prints the table of every case in the folders given and draws the divergence into the first, or with
--record into benchmarks/out/figures and the table into benchmarks/results/corner.md.
"""
import argparse
import os
import re
import sys

import numpy as np

from benchmarks.common import SCENES, figure_line, figure_path, header, replace_section, results_file, run_case

CASE = re.compile(r"^([uas])([0-9.]+)$")
KINDS = {"u": "uniform", "a": "adaptive (wall and shock)", "s": "adaptive (shock only)"}


def run(a):
    import warpsph
    from warpsph.kernels.adapt import merge_factor
    from warpsph.run import load_scene_module, parse_params
    warpsph.quiet_warp()
    mod = load_scene_module(os.path.join(SCENES, "compression_corner.py"))
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "header.txt"), "w") as f:
        f.write(header(a.device) + "\n")
    options = parse_params(a.option)
    for text in [c for c in a.cases.split(",") if c]:
        m = CASE.match(text.strip())
        if not m:
            raise SystemExit(f"corner: case {text!r} is not u<dx>, a<dx> or s<dx>")
        kind, dx = m.group(1), float(m.group(2))
        params = {"dx": dx, "t_end": a.t_end, "adapt": kind != "u"}
        if kind == "s":
            params["body_distance"] = 0.0
        r = run_case("compression_corner.py", params, device=a.device, precision="float64", options=options)
        sc, s, d, ok, msg, wall = r["scene"], r["solver"], r["data"], r["completed"], r["message"], r["wall"]
        res = mod.measure(d, dx=dx) if ok else {}
        st = s.stats
        out = {"case": text, "kind": kind, "dx": dx, "options": " ".join(a.option), "completed": int(ok),
               "message": msg[:300], "wall": wall, "steps": int(s.step_count), "t": s.time,
               "fluid": int(np.count_nonzero(d["tag"] == 0)), "N": int(s.particles.n),
               "splits": int(st.get("splits", 0)), "merges": int(st.get("merges", 0)),
               "penetrations": int(st.get("penetrations", 0)),
               "merge": merge_factor(sc.options.merge_factor) if kind != "u" else 0.0,
               "rev": 2,  # 2: the ghosts' h starts at eta ds_min with adaptivity (docs/decisions/ghost-spacing.md)
               **{k: float(v) for k, v in res.items()}}
        f = d["tag"] == 0
        np.savez_compressed(os.path.join(a.out, f"{text}.npz"), **out,
                            **{f"p_{k}": d[k][f] for k in ("x", "div_v", "m", "rho", "p")})
        print(f"{text}: completed={ok} fluid={out['fluid']} steps={out['steps']} wall={wall:.1f} s "
              f"beta={res.get('beta', float('nan')):.2f} plateau={res.get('plateau', float('nan')):.4f} "
              f"width={res.get('shock_width', float('nan')):.4f} {msg[:120]}", flush=True)
    return 0


def report(a):
    from warpsph.kernels.adapt import merge_factor
    head = open(os.path.join(a.dir[0], "header.txt")).read().strip()
    rows = []
    for folder in a.dir:
        for name in sorted(os.listdir(folder)):
            if name.endswith(".npz"):
                z = dict(np.load(os.path.join(folder, name), allow_pickle=False))
                rows.append({k: (v.item() if np.ndim(v) == 0 else v) for k, v in z.items()})
    for r in rows:
        if r["kind"] != "u" and "merge" not in r:
            # runs saved before the scene's merge_factor (0.5) took the solver's default, 2/3, unless told
            m = re.search(r"merge_factor=([0-9.]+)", r.get("options", ""))
            r["merge"] = merge_factor(float(m.group(1)) if m else 0.0)
    rows.sort(key=lambda r: ("uas".index(r["kind"]), -r.get("rev", 1), -r.get("merge", 0.0), r.get("options", ""),
                             -r["dx"]))
    # the measurements again from the saved particles, so that a report follows the scene's current `measure`
    from warpsph.run import load_scene_module
    mod = load_scene_module(os.path.join(SCENES, "compression_corner.py"))
    for r in rows:
        if r["completed"]:
            r.update(mod.measure({"x": r["p_x"], "p": r["p_p"], "tag": np.zeros(len(r["p_p"]), dtype=np.int32)},
                                 dx=r["dx"]))
    dev = "cuda" if "cuda" in head else "cpu"
    lines = [f"### Compression corner with adaptivity (Mach 2.5, 15 degrees, t = {rows[0]['t']:.2f}, {dev}, float64)",
             "", head, "",
             "Theta-beta-Mach: shock angle 36.94 deg, plateau p2/p1 = 2.4675. The plateau is the mean pressure within "
             "3 dx of the ramp over 20-80 % of its length; the shock thickness is the pressure jump over its largest "
             "slope across the shock (bins of dx / 4), near the corner (0.1-0.4 ramp lengths along the shock) and "
             "farther out (0.4-0.8). Adaptive: ds_min = dx / 2.", "",
             "| run | dx | fluid N (end) | steps | wall [s] | splits / merges | shock angle (error) | plateau (error) | "
             "thickness near | thickness far | penetrations |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        rest = re.sub(r"\s*merge_factor=[0-9.]+", "", r.get("options", "")).strip()
        lab = KINDS[r["kind"]] + (f", merge below {r['merge']:.2g} V_ref" if r["kind"] != "u" else "") + \
            (f", {rest}" if rest else "") + \
            (", ghosts' h from dx (before the fix)" if r["kind"] != "u" and r.get("rev", 1) < 2 else "")
        r["label"] = lab
        if not r["completed"]:
            lines.append(f"| {lab} | {r['dx']:g} | {r['fluid']} | {r['steps']} | {r['wall']:.1f} | | FAILED at t = "
                         f"{r['t']:.3f}: {r['message'][:100]} | | | | |")
            continue
        sm = f"{r['splits']} / {r['merges']}" if r["kind"] != "u" else "-"
        lines.append(f"| {lab} | {r['dx']:g} | {r['fluid']} | {r['steps']} | {r['wall']:.1f} | {sm} | "
                     f"{r['beta']:.2f} ({r['beta'] - r['beta_exact']:+.2f}) | {r['plateau']:.4f} "
                     f"({100 * (r['plateau'] / r['plateau_exact'] - 1):+.2f} %) | {r['shock_width']:.4f} "
                     f"({r['shock_width'] / r['dx']:.2f} dx) | {r['shock_width_far']:.4f} "
                     f"({r['shock_width_far'] / r['dx']:.2f} dx) | {r['penetrations']} |")
    print("\n".join(lines))
    png = figure_path(f"corner_div_v_{dev}.png") if a.record else os.path.join(a.dir[0], f"corner_div_v_{dev}.png")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        plt = None
    done = [r for r in rows if r["completed"] and (not a.picture_dx or abs(r["dx"] - a.picture_dx) < 1e-9)]
    if plt is not None and done:
        fig, axs = plt.subplots(len(done), 1, figsize=(7, 3.0 * len(done)), squeeze=False)
        for ax, r in zip(axs[:, 0], done):
            x, dv = r["p_x"], r["p_div_v"]
            size = 1.2e4 * (r["p_m"] / r["p_rho"])
            lo = np.percentile(dv, 1)
            sc = ax.scatter(x[:, 0], x[:, 1], c=dv, s=size, cmap="viridis_r", vmin=lo, vmax=0.0, linewidths=0)
            ax.set_xlim(0.0, 1.5)
            ax.set_ylim(0.0, 1.0)
            ax.set_aspect("equal")
            short = "uniform" if r["kind"] == "u" else (f"{'adaptive' if r['kind'] == 'a' else 'shock-adaptive'}, merge < "
                                                        f"{r['merge']:.2g} V_ref" +
                                                        (", old ghost h" if r.get("rev", 1) < 2 else ""))
            ax.set_title(f"{short}, dx = {r['dx']:g}: {r['fluid']} fluid, div v", fontsize=8)
            fig.colorbar(sc, ax=ax, shrink=0.8)
        fig.tight_layout()
        fig.savefig(png, dpi=72)
        plt.close(fig)
        lines += ["", figure_line(png)]
        print("plot:", png)
    if a.record:
        replace_section(results_file("corner"), f"corner:{dev}", "\n".join(lines))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--device", default="cpu")
    r.add_argument("--cases", default="u0.04,a0.04")
    r.add_argument("--t-end", type=float, default=1.5)
    r.add_argument("--out", required=True)
    r.add_argument("-o", "--option", action="append", default=[],
                   help="solver option name=value for every case (e.g. merge_factor=0.5)")
    p = sub.add_parser("report")
    p.add_argument("dir", nargs="+", help="one or more run folders (variants with -o each have their own)")
    p.add_argument("--record", action="store_true")
    p.add_argument("--picture-dx", type=float, default=0.0, help="draw only the runs of this dx (0: all)")
    a = ap.parse_args(argv)
    return run(a) if a.cmd == "run" else report(a)


if __name__ == "__main__":
    sys.exit(main())
