"""3D: supersonic flow past a sphere (scenes/sphere3d.py), with and without adaptivity.

  python -m benchmarks.sphere3d [--device cuda] [--dx 0.025] [--adapt 1,0] [--t-end 0.4] [--save DIR] [--record]
  python -m benchmarks.sphere3d --replot DIR [--record]     (table from saved cases, e.g. a GPU run; the
                                                            picture goes into DIR, or into benchmarks/out/figures with --record)
  python -m benchmarks.sphere3d --series RUN_DIR [--record] (the bow shock of every snapshot of a `warpsph run
                                                            scenes/sphere3d.py` folder: is it settled?)

For each case: particle count at the start and the end, steps, wall time, split and merge counts,
the nose pressure against the Rayleigh pitot value and the bow shock's stand-off distance on the
stagnation line against Billig's correlation (Delta / R = 0.143 exp(3.24 / M^2)), both from the scene's
measure (warpsph.analysis.bow_shock). Progress is printed every 10 s of wall time.

`--series` reads the snapshots of a run made by the command line (long runs go in restartable pieces:
`warpsph run scenes/sphere3d.py -p dx=0.008 --output-dt 0.05 --out RUN_DIR`, then `--restart` from its last
snapshot) and tables the stand-off and nose pressure at each output time, with the spacings across the stand-off
(in the stream's spacing ahead of the shock and in the finest fluid spacing) and the shock layer's entropy on the
stagnation line against the normal shock's jump (an excess lowers the nose pressure below pitot): the bow shock
has settled when the last rows agree.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from benchmarks.common import SCENES, figure_line, figure_path, results_file, header, replace_section
from warpsph.run import build_scene, load_scene_module


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--dx", default="0.025")
    ap.add_argument("--adapt", default="1,0")
    ap.add_argument("--t-end", type=float, default=0.0, help="0: the scene's")
    ap.add_argument("--precision", default="float64")
    ap.add_argument("--save", default="")
    ap.add_argument("--replot", default="")
    ap.add_argument("--series", default="", metavar="RUN_DIR")
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    mod = load_scene_module(os.path.join(SCENES, "sphere3d.py"))
    if a.series:
        return series(mod, a.series, a.record)
    from warpsph.exact.shocks import rayleigh_pitot
    rows = []
    if a.replot:
        head = open(os.path.join(a.replot, "header.txt")).read().strip()
        for name in sorted(os.listdir(a.replot)):
            if name.startswith("sphere_") and name.endswith(".json"):
                rows.append(json.load(open(os.path.join(a.replot, name))))
        dev = "cuda" if "cuda" in head else "cpu"
    else:
        import warp as wp

        from warpsph.errors import SimulationFailure
        from warpsph.solver import Solver
        head = header(a.device)
        dev = a.device.split(":")[0]
        if a.save:
            os.makedirs(a.save, exist_ok=True)
            open(os.path.join(a.save, "header.txt"), "w").write(head + "\n")
        for dx in [float(v) for v in a.dx.split(",") if v]:
            for ad in [bool(int(v)) for v in a.adapt.split(",") if v]:
                params = {"dx": dx, "adapt": ad, "precision": a.precision}
                if a.t_end:
                    params["t_end"] = a.t_end
                sc = build_scene(os.path.join(SCENES, "sphere3d.py"), params)
                s = Solver(sc, device=a.device)
                s.initialise()
                n0 = int((s.particles.tag.numpy()[:s.particles.n] == 0).sum())
                last = [time.perf_counter()]
                t0 = time.perf_counter()

                def progress(solver, last=last, t0=t0):
                    now = time.perf_counter()
                    if now - last[0] > 10.0:
                        last[0] = now
                        st = solver.stats
                        print(f"  t = {solver.time:.4f} / {sc.t_end}  step {solver.step_count}  N {solver.particles.n}  "
                              f"splits {st.get('splits', 0)} merges {st.get('merges', 0)}  {now - t0:.0f} s", flush=True)

                ok, msg = True, ""
                try:
                    s.advance_to(sc.t_end, progress=progress)
                except SimulationFailure as exc:
                    ok, msg = False, str(exc)
                wp.synchronize_device(s.device)
                wall = time.perf_counter() - t0
                d = s.particles.to_numpy()
                p_inf = 1.0 / sc.gamma
                p_pitot = rayleigh_pitot(2.0, sc.gamma) * p_inf
                bow = mod.measure(d, mach=2.0, radius=0.1, gamma=sc.gamma)
                row = {"dx": dx, "adapt": ad, "precision": a.precision, "N0": n0,
                       "N1": int((d["tag"] == 0).sum()), "steps": int(s.step_count), "t": float(s.time),
                       "wall": wall, "splits": int(s.stats.get("splits", 0)), "merges": int(s.stats.get("merges", 0)),
                       "completed": ok, "message": msg[:200], "p_nose": bow["nose"] * p_inf,
                       "p_pitot": p_pitot, "standoff": bow["standoff"] * 0.1,
                       "standoff_billig": bow["standoff_exact"] * 0.1}
                print(json.dumps(row), flush=True)
                rows.append(row)
                if a.save:
                    tag = f"sphere_dx{dx:g}_adapt{int(ad)}"
                    json.dump(row, open(os.path.join(a.save, tag + ".json"), "w"))
                    mid = np.abs(d["x"][:, 2]) < 0.75 * dx
                    np.savez_compressed(os.path.join(a.save, tag + "_midplane.npz"),
                                        **{k: d[k][mid] for k in ("x", "p", "rho", "m", "tag")})
    lines = [f"### 3D sphere, Mach 2 ({dev}, {rows[0]['precision'] if rows else a.precision})", "", head, "",
             "| dx | adapt | fluid N start | fluid N end | steps | t | wall [s] | splits | merges | nose p / pitot | "
             "stand-off / Billig |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tail = "" if r["completed"] else f" FAILED: {r['message'][:100]}"
        lines.append(f"| {r['dx']:g} | {r['adapt']} | {r['N0']} | {r['N1']} | {r['steps']} | {r['t']:.3f} | "
                     f"{r['wall']:.1f} | {r['splits']} | {r['merges']} | {r['p_nose'] / r['p_pitot']:.3f} | "
                     f"{r['standoff'] / r['standoff_billig']:.3f} |{tail}")
    if a.replot:
        png = _picture(a.replot, rows, dev, a.record)
        if png:
            lines += ["", figure_line(png)]
    print("\n".join(lines))
    if a.record:
        replace_section(results_file("sphere3d"), f"sphere3d:{dev}", "\n".join(lines))
    return 0


def series(mod, folder, record=False):
    """The bow shock at every snapshot of a command-line run of the sphere (see the module's docstring)."""
    from warpsph import io
    from warpsph.errors import WarpsphError
    snaps = sorted(f for f in os.listdir(folder) if f.endswith(".h5")) if os.path.isdir(folder) else []
    if not snaps:
        print(f"sphere3d: error: no snapshots in {folder!r}", file=sys.stderr)
        return 2
    rows, head = [], ""
    for name in snaps:
        try:
            d = io.load(os.path.join(folder, name))
        except WarpsphError as exc:  # a piece stopped while it wrote: the snapshots before it are whole
            print(f"  skipped {name}: {exc}", file=sys.stderr)
            continue
        at = d["attrs"]
        prm = dict(at.get("params") or {})
        mach, radius = float(prm.get("mach", 2.0)), float(prm.get("radius", 0.1))
        bow = mod.measure(d, mach=mach, radius=radius, gamma=float(at["gamma"]))
        fluid = d["tag"] == 0
        ds_min = float(np.min((d["m"][fluid] / d["rho"][fluid]) ** (1.0 / 3.0)))
        head = head or (f"scene parameters {json.dumps(prm, sort_keys=True)}; integrator {at.get('integrator')}; "
                        f"warpsph {at.get('version')}")
        rows.append((float(at["time"]), int(at["step"]), int(fluid.sum()), bow, ds_min, radius,
                     int(at.get("fallbacks", 0))))
        print(f"  {name}: t = {rows[-1][0]:.3f}  nose {bow['nose'] / bow['nose_exact']:.4f}  stand-off "
              f"{bow['standoff'] / bow['standoff_exact']:.4f}", flush=True)
    lines = [f"### 3D sphere, the bow shock through the run ({os.path.basename(os.path.normpath(folder))})", "",
             head, "", "| t | step | fluid N | nose p / pitot | static p / pitot | stand-off / Billig | "
             "spacings across (stream) | spacings across (finest) | shock-layer entropy / Rankine-Hugoniot | fallbacks |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for t, step, n, bow, ds_min, radius, fb in rows:
        lines.append(f"| {t:.3f} | {step} | {n} | {bow['nose'] / bow['nose_exact']:.4f} | "
                     f"{bow['nose_static'] / bow['nose_exact']:.4f} | "
                     f"{bow['standoff'] / bow['standoff_exact']:.4f} | {bow['spacings']:.1f} | "
                     f"{bow['standoff'] * radius / ds_min:.1f} | {bow['entropy'] / bow['entropy_exact']:.4f} | "
                     f"{fb} |")
    text = "\n".join(lines)
    print(text)
    if record:
        replace_section(results_file("sphere3d"), "sphere3d:series", text)
    return 0


def _picture(folder, rows, dev, record=False):
    """Pressure in the mid-plane z = 0 of each saved case, side by side (matplotlib)."""
    try:
        import matplotlib
    except ImportError:
        return ""
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = [r for r in rows if os.path.exists(os.path.join(folder, f"sphere_dx{r['dx']:g}_adapt{int(r['adapt'])}_midplane.npz"))]
    if not cases:
        return ""
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 4.2), squeeze=False)
    for ax, r in zip(axes[0], cases):
        z = np.load(os.path.join(folder, f"sphere_dx{r['dx']:g}_adapt{int(r['adapt'])}_midplane.npz"))
        f = z["tag"] == 0
        size = 4.0e4 * (z["m"][f] / z["rho"][f]) ** (2.0 / 3.0)
        lo, hi = np.percentile(z["p"][f], [1, 99])
        sc = ax.scatter(z["x"][f, 0], z["x"][f, 1], c=z["p"][f], s=size, cmap="viridis", linewidths=0, vmin=lo, vmax=hi)
        ax.add_patch(plt.Circle((0, 0), 0.1, color="k"))
        ax.set_aspect("equal")
        ax.set_xlim(-0.3, 0.4)
        ax.set_ylim(-0.25, 0.25)
        ax.set_title(f"dx = {r['dx']:g}, {'adaptive' if r['adapt'] else 'uniform'}: {r['N1']} fluid, t = {r['t']:.2f}",
                     fontsize=9)
        fig.colorbar(sc, ax=ax, label="p", shrink=0.8)
    fig.tight_layout()
    # into benchmarks/out/figures only when recording; a trial replot draws into its own folder
    png = figure_path(f"sphere3d_midplane_{dev}.png") if record else os.path.join(folder, f"sphere3d_midplane_{dev}.png")
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


if __name__ == "__main__":
    sys.exit(main())
