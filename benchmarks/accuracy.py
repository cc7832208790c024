"""Accuracy: resolution sweeps against exact solutions, with run time.

  python -m benchmarks.accuracy [--device cpu|cuda] [--precision float32|float64] [--quick] [--record]
  python -m benchmarks.accuracy --compare      (plot every recorded device and precision together)

Sod (nx 100..800), Toro's tests 1-5 (nx 200, 400) and Sedov 2D (50^2, 100^2 particles): prints N,
steps, wall time and L1 errors; writes benchmarks/out/accuracy_<device>_<precision>.png (error
against wall time) and, with --record, the table into benchmarks/results/accuracy.md. --compare reads the recorded tables back and
draws Sod and Sedov error against wall time for every device and precision in one picture,
benchmarks/out/figures/accuracy_compare.png.
"""
import argparse
import math
import os
import sys

import numpy as np

from benchmarks.common import OUT, figure_path, results_file, blast_metrics, header, replace_section, run_case, tube_errors
from warpsph.exact.riemann import TORO_TESTS
from warpsph.exact.sedov import sedov


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--precision", default="float64")
    ap.add_argument("--quick", action="store_true", help="smaller sweeps")
    ap.add_argument("--record", action="store_true", help="write the table into benchmarks/results/accuracy.md")
    ap.add_argument("--compare", action="store_true", help="plot the recorded tables of every device and precision")
    ap.add_argument("--integrator", default="rk2", choices=("rk2", "kdk"), help="time integrator (solver option)")
    a = ap.parse_args(argv)
    if a.compare:
        return _compare()
    import warpsph
    warpsph.quiet_warp()
    rows, plot = [], {}
    opts = {"integrator": a.integrator}
    suffix = "" if a.integrator == "rk2" else f"_{a.integrator}"
    sod_nx = (100, 200, 400) if a.quick else (100, 200, 400, 800)
    for nx in sod_nx:
        r = run_case("shock_tube.py", {"nx": nx}, a.device, a.precision, options=opts)
        e = tube_errors(r["scene"], r["data"], r["t"])
        rows.append(("Sod 1D", f"nx={nx}", r, e))
        plot.setdefault("Sod 1D", []).append((r["wall"], e["rho"]))
        _print(rows[-1])
    rates = [rows[k][3]["rho"] / rows[k + 1][3]["rho"] for k in range(len(sod_nx) - 1)]
    print("Sod L1(rho) reduction per doubling of nx:", ", ".join(f"{q:.2f}" for q in rates))
    for test, (left, right, x0, t_end) in TORO_TESTS.items():
        for nx in ((200,) if a.quick else (200, 400)):
            r = run_case("shock_tube.py", {"nx": nx, "left": left, "right": right, "x0": x0, "t_end": t_end},
                         a.device, a.precision, options=opts)
            e = tube_errors(r["scene"], r["data"], r["t"]) if r["completed"] else {"rho": math.nan, "u": math.nan,
                                                                                      "p": math.nan}
            rows.append((f"Toro {test}", f"nx={nx}", r, e))
            plot.setdefault(f"Toro {test}", []).append((r["wall"], e["rho"]))
            _print(rows[-1])
    sedov_rows = []
    # the disc layout (scene default in 2D): n per unit length, 1945 and 9852 particles
    for n in ((50,) if a.quick else (50, 113)):
        r = run_case("sedov.py", {"n": n, "dim": 2}, a.device, a.precision, options=opts)
        b = blast_metrics(r["scene"], r["data"], r["t"], 1.0 / n)
        R = sedov(2, r["scene"].gamma).shock_radius(r["t"])
        sedov_rows.append((n, r, b, R))
        plot.setdefault("Sedov 2D", []).append((r["wall"], b["rho_L1"]))
        print(f"Sedov 2D disc n={n} N={r['N']} steps={r['steps']} wall={r['wall']:.1f}s peak rho {b['peak_rho']:.3f} "
              f"at r={b['r_peak']:.4f} (exact shock radius {R:.4f}, {100 * (b['r_peak'] / R - 1):+.2f} %) "
              f"L1(rho) {b['rho_L1']:.3e} energy change {abs(r['e1'] - r['e0']) / r['e0']:.1e}")
    os.makedirs(OUT, exist_ok=True)
    png = os.path.join(OUT, f"accuracy_{a.device.replace(':', '')}_{a.precision}{suffix}.png")
    _plot(plot, png, a)
    print("plot:", png)
    if a.record:
        replace_section(results_file("accuracy"), f"accuracy:{a.device.split(':')[0]}:{a.precision}{suffix}",
                        _table(rows, sedov_rows, rates, a))
        print("recorded in", results_file("accuracy"))
    return 0


def _print(row):
    name, res, r, e = row
    status = "" if r["completed"] else "  FAILED: " + r["message"][:120]
    print(f"{name:8s} {res:7s} N={r['N']:6d} steps={r['steps']:5d} wall={r['wall']:7.2f}s  "
          f"L1 rho {e['rho']:.3e} u {e['u']:.3e} p {e['p']:.3e}{status}")


def _table(rows, sedov_rows, rates, a):
    out = [f"### Accuracy ({a.device}, {a.precision}" + (", kick-drift-kick leapfrog)" if a.integrator == "kdk" else ")"),
           "", header(a.device), "",
           "| case | resolution | N | steps | wall [s] | L1 rho | L1 u | L1 p |", "|---|---|---|---|---|---|---|---|"]
    for name, res, r, e in rows:
        out.append(f"| {name} | {res} | {r['N']} | {r['steps']} | {r['wall']:.2f} | {e['rho']:.3e} | {e['u']:.3e} | "
                   f"{e['p']:.3e} |" + ("" if r["completed"] else " FAILED"))
    out += ["", "Sod L1(rho) reduction per doubling of nx: " + ", ".join(f"{q:.2f}" for q in rates), "",
            "| Sedov 2D (gamma 5/3, t 0.1, disc layout) | N | steps | wall [s] | binned peak rho (bin = dx) | r of peak | "
            "exact shock radius | error | L1 rho |", "|---|---|---|---|---|---|---|---|---|"]
    for n, r, b, R in sedov_rows:
        out.append(f"| n = {n} | {r['N']} | {r['steps']} | {r['wall']:.1f} | {b['peak_rho']:.3f} | {b['r_peak']:.4f} | "
                   f"{R:.4f} | {100 * (b['r_peak'] / R - 1):+.2f} % | {b['rho_L1']:.3e} |")
    return "\n".join(out)


def _plot(plot, png, a):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot (pip install -e '.[dev]')", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(7, 5))
    for name, pts in plot.items():
        pts = [(t, e) for t, e in pts if np.isfinite(e)]
        if pts:
            t, e = zip(*pts)
            ax.loglog(t, e, "o-", label=name)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("L1 error of density")
    ax.set_title(f"warpsph MI1: error against run time ({a.device}, {a.precision})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def _recorded():
    """{(device, precision): {"card", "Sod": [(wall, L1 rho)], "Sedov": [...]}} from benchmarks/results/accuracy.md."""
    import re
    body = open(results_file("accuracy")).read()
    out = {}
    for dev, prec, text in re.findall(r"<!-- accuracy:(\w+):(\w+(?:_kdk)?) -->\n(.*?)<!-- /accuracy", body, re.S):
        card = re.search(r"card: ([^;]+);", text)
        rec = {"card": card.group(1) if card else dev, "Sod": [], "Sedov": []}
        for line in text.splitlines():
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if cells[0] == "Sod 1D" and len(cells) >= 8:
                rec["Sod"].append((float(cells[4]), float(cells[5])))
            elif re.fullmatch(r"\d+\^2", cells[0]) and len(cells) >= 9:
                rec["Sedov"].append((float(cells[3]), float(cells[8])))
        out[(dev, prec)] = rec
    return out


def _compare():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rec = _recorded()
    if not rec:
        print("no recorded accuracy tables in", results_file("accuracy"))
        return 1
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for (dev, prec), r in sorted(rec.items()):
        for ax, name in zip(axes, ("Sod", "Sedov")):
            if r[name]:
                t, e = zip(*r[name])
                style = ("o" if prec.startswith("float64") else "s") + (":" if prec.endswith("kdk") else "-")
                ax.loglog(t, e, style, label=f"{r['card']}, {prec.replace('_kdk', ', leapfrog')}")
    axes[0].set_title("Sod 1D, nx = 100..800: L1(rho) against wall time")
    axes[1].set_title("Sedov 2D, 50^2 and 100^2: L1(rho) against wall time")
    for ax in axes:
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("L1 error of density")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    png = figure_path("accuracy_compare.png")
    fig.savefig(png, dpi=110)
    print("plot:", png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
