"""Biconvex airfoil: surface Cp error against particle count, uniform and adaptive, averaged over time.

One snapshot's Cp carries run-to-run noise of the order of the differences between the variants (two
uniform dx = 0.01 runs that differed only in leftover memory gave 3.0 % / 11.8 % and 1.8 % / 5.5 %). So each
case here samples the surface Cp every `--every` over the last `--window` of the run, averages the binned
curves, and reports the errors of the average beside the per-snapshot mean and spread.

  python -m benchmarks.airfoil_study run --device cuda --cases u0.012,u0.01,u0.009,a0.012,a0.01 --out DIR
  python -m benchmarks.airfoil_study report DIR [--record [--tag NAME]]

A case is `u<dx>` (uniform) or `a<dx>` (adaptive, ds_min = dx / 2), optionally `a<dx>r<refine>` (ds_min = dx /
refine) and `...d<distance>` (the refined band's depth around the airfoil, 0.1 by default); `-p name=value` sets a scene
parameter and `-o name=value` a solver option for every case (a case's file is named by the case alone, so each
variant needs a --out of its own). `run` writes DIR/<case>.npz and DIR/header.txt (no matplotlib needed); `report` prints the table,
draws error against particle count into DIR, and with --record puts both into benchmarks/results/airfoil_study.md (the plot into
it).
"""
import argparse
import os
import re
import sys
import time

import numpy as np

from benchmarks.common import SCENES, figure_line, figure_path, header, replace_section, results_file

CASE = re.compile(r"^([ua])([0-9.]+)(?:r([0-9.]+))?(?:d([0-9.]+))?$")


def parse_case(text):
    m = CASE.match(text.strip())
    if not m:
        raise SystemExit(f"airfoil_study: case {text!r} is not u<dx> or a<dx>[r<refine>][d<body_distance>]")
    adapt, dx = m.group(1) == "a", float(m.group(2))
    refine, dist = float(m.group(3) or 2.0), float(m.group(4) or 0.1)
    if not adapt and (m.group(3) or m.group(4)):
        raise SystemExit(f"airfoil_study: case {text!r}: refine and body distance only apply to adaptive runs")
    return adapt, dx, refine, dist


def run(a):
    import warp as wp

    import warpsph
    from warpsph.errors import SimulationFailure
    from warpsph.run import build_scene, load_scene_module, parse_params, parse_value
    from warpsph.solver import Solver
    warpsph.quiet_warp()
    mod = load_scene_module(os.path.join(SCENES, "biconvex_airfoil.py"))
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "header.txt"), "w") as f:
        f.write(header(a.device) + "\n")
    if not 0 < a.window < a.t_end:
        raise SystemExit(f"airfoil_study: --window {a.window} must lie in (0, t_end = {a.t_end})")
    if not 0 < a.every <= a.window:
        raise SystemExit(f"airfoil_study: --every {a.every} must lie in (0, window = {a.window}]")
    for text in [c for c in a.cases.split(",") if c]:
        adapt, dx, refine, dist = parse_case(text)
        params = {"dx": dx, "t_end": a.t_end, "adapt": adapt}
        if adapt:
            params.update(refine=refine, body_distance=dist)
        for kv in a.param:
            k, v = kv.split("=", 1)
            if k in params:
                raise SystemExit(f"airfoil_study: -p {kv}: {k} is set by the case")
            params[k] = parse_value(v)
        sc = build_scene(os.path.join(SCENES, "biconvex_airfoil.py"), params)
        if a.option:
            sc.options.update(**parse_params(a.option))
        s = Solver(sc, device=a.device, precision="float64")
        s.initialise()
        n_samples = int(round(a.window / a.every)) + 1
        times = a.t_end - a.window + a.every * np.arange(n_samples)
        times[-1] = a.t_end
        ups, los, means, maxes, counts = [], [], [], [], []
        msg, ok = "", True
        t0 = time.perf_counter()
        try:
            for t in times:
                s.advance_to(float(t))
                d = s.particles.to_numpy()
                m = mod.measure(d, sc.walls)
                ups.append(m["upper"])
                los.append(m["lower"])
                means.append(m["mean_error"])
                maxes.append(m["max_error"])
                counts.append(int(np.count_nonzero(d["tag"] == 0)))
        except SimulationFailure as exc:
            ok, msg = False, str(exc)
        wp.synchronize_device(s.device)
        wall = time.perf_counter() - t0
        out = {"case": text, "options": " ".join(a.param + a.option), "adapt": int(adapt), "dx": dx, "refine": refine, "distance": dist, "completed": int(ok),
               "message": msg[:300], "wall": wall, "steps": int(s.step_count), "N": int(s.particles.n), "t": s.time,
               "times": times[:len(ups)], "upper": np.array(ups), "lower": np.array(los),
               "snap_mean": np.array(means), "snap_max": np.array(maxes), "fluid": np.array(counts),
               "bins_x": m["x"] if ups else np.zeros(0),
               "theory_upper": m["theory_upper"] if ups else np.zeros(0),
               "theory_lower": m["theory_lower"] if ups else np.zeros(0)}
        np.savez_compressed(os.path.join(a.out, f"{text}.npz"), **out)
        print(f"{text}: completed={ok} N={out['N']} steps={out['steps']} wall={wall:.1f} s "
              f"snap mean {100 * np.mean(means) if means else float('nan'):.2f} % {msg[:120]}", flush=True)
    return 0


def averaged_errors(z):
    """Errors of the time-averaged binned Cp, as a fraction of the theory's largest |Cp|."""
    tu, tl = z["theory_upper"], z["theory_lower"]
    scale = max(np.max(np.abs(tu)), np.max(np.abs(tl)))
    dev = np.concatenate([np.nanmean(z["upper"], axis=0) - tu, np.nanmean(z["lower"], axis=0) - tl])
    return float(np.nanmean(np.abs(dev)) / scale), float(np.nanmax(np.abs(dev)) / scale)


def report(a):
    head = open(os.path.join(a.dir, "header.txt")).read().strip()
    rows = []
    for name in sorted(os.listdir(a.dir)):
        if name.endswith(".npz"):
            z = dict(np.load(os.path.join(a.dir, name), allow_pickle=False))
            rows.append({k: (v.item() if np.ndim(v) == 0 else v) for k, v in z.items()})
    rows.sort(key=lambda r: (bool(r.get("options")), r["adapt"], r["refine"], r["distance"], r.get("options", ""), -r["dx"]))
    dev = "cuda" if "cuda" in head else "cpu"
    lines = [f"### Biconvex airfoil: Cp error against particle count, time-averaged ({dev}, float64)", "", head, "",
             "Surface Cp over x/c in [0.1, 0.9] (16 bins per surface) against shock-expansion theory, as a fraction "
             "of the theory's largest |Cp| (0.21). `avg`: the error of the binned Cp averaged over the snapshots; "
             "`snap`: the mean over the snapshots of each one's error, and its standard deviation.", "",
             "| run | fluid N (mean) | steps | wall [s] | snapshots | avg mean | avg max | snap mean | snap max |",
             "|---|---|---|---|---|---|---|---|---|"]
    pts = []
    for r in rows:
        # the plotted series: the variant without its dx; the table's label adds the dx
        series = f"adaptive, ds_min = dx/{r['refine']:g}" if r["adapt"] else "uniform"
        if r["adapt"] and r["distance"] != 0.1:
            series += f", body distance {r['distance']:g}"
        if r.get("options"):
            series += f", {r['options']}"
        lab = f"{series}, dx = {r['dx']:g}"
        if not r["completed"] or len(r["snap_mean"]) == 0:
            lines.append(f"| {lab} | | {r['steps']} | {r['wall']:.1f} | {len(r['snap_mean'])} | "
                         f"FAILED at t = {r['t']:.3f}: {r['message'][:100]} | | | |")
            continue
        am, ax = averaged_errors(r)
        sm, sx = r["snap_mean"], r["snap_max"]
        nf = float(np.mean(r["fluid"]))
        pts.append((series, nf, am, ax))
        lines.append(f"| {lab} | {nf:.0f} | {r['steps']} | {r['wall']:.1f} | {len(sm)} | {100 * am:.2f} % | "
                     f"{100 * ax:.2f} % | {100 * sm.mean():.2f} +- {100 * sm.std():.2f} % | "
                     f"{100 * sx.mean():.2f} +- {100 * sx.std():.2f} % |")
    print("\n".join(lines))
    # the recorded figure goes to benchmarks/out/figures; a report without --record draws into DIR, so that trying out a
    # study never overwrites the recorded one
    suffix = f"_{a.tag}" if a.tag else ""
    png = figure_path(f"airfoil_study_{dev}{suffix}.png") if a.record else os.path.join(a.dir, f"airfoil_study_{dev}{suffix}.png")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        plt = None
    if plt is not None and pts:
        fig, axs = plt.subplots(1, 2, figsize=(9, 5.2))
        names = sorted({p[0] for p in pts}, key=lambda n: (n != "uniform", n != "adaptive, ds_min = dx/2", n))
        for name in names:
            sel = sorted([p for p in pts if p[0] == name], key=lambda p: p[1])
            style = {"uniform": "o-", "adaptive, ds_min = dx/2": "s-"}.get(name, "^--")
            for k, title in ((2, "mean"), (3, "max")):
                axs[k - 2].plot([p[1] for p in sel], [100 * p[k] for p in sel], style, label=name, ms=5)
                axs[k - 2].set_title(f"{title} Cp error of the time average")
        for ax in axs:
            ax.set_xscale("log")
            ax.set_xlabel("fluid particles")
            ax.set_ylabel("% of max |Cp|")
        handles, labels = axs[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=7)
        fig.tight_layout(rect=(0, 0.22, 1, 1))
        fig.savefig(png, dpi=110)
        plt.close(fig)
        lines += ["", figure_line(png)]
    if a.record:
        replace_section(results_file("airfoil_study"), f"airfoil_study:{dev}" + (f":{a.tag}" if a.tag else ""), "\n".join(lines))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--device", default="cpu")
    r.add_argument("--cases", default="u0.02,a0.02")
    r.add_argument("--t-end", type=float, default=2.0)
    r.add_argument("--window", type=float, default=0.5)
    r.add_argument("--every", type=float, default=0.05)
    r.add_argument("--out", required=True)
    r.add_argument("-p", "--param", action="append", default=[],
                   help="scene parameter name=value for every case (e.g. ghost_layout=sides)")
    r.add_argument("-o", "--option", action="append", default=[],
                   help="solver option name=value for every case (e.g. merge_factor=0.5)")
    p = sub.add_parser("report")
    p.add_argument("dir")
    p.add_argument("--record", action="store_true")
    p.add_argument("--tag", default="", help="record as a section (and plot) of its own, named by this tag")
    a = ap.parse_args(argv)
    return run(a) if a.cmd == "run" else report(a)


if __name__ == "__main__":
    sys.exit(main())
