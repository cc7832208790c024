"""Sedov 2D: what sets the radially binned peak density (issue: at least 3.0 at ~1e4 particles).

  python -m benchmarks.sedov_study [--device cuda] [--n 113] [--layout disc|box] [--variants JSON] [--section NAME]
                                   [--record]

Runs the Sedov scene (gamma 5/3, t 0.1, pressure ratio 1e6) with one option changed at a time
(kernel, eta, dissipation parameters, time step, energy deposit), then the default at 2n. For each:
completed or not, steps, wall time, binned peak density with bin = dx and dx/2, the radius of the
peak against the exact shock radius, the spread of the peak over eight 45-degree sectors (lattice
anisotropy), the largest particle density and L1(rho).
"""
import argparse
import json
import sys

import numpy as np

from benchmarks.common import results_file, blast_metrics, header, radial_profile, replace_section, run_case
from warpsph.exact.sedov import sedov

VARIANTS = [{}, {"kernel": "wendland2"}, {"kernel": "wendland4"}, {"eta": 1.1}, {"eta": 1.3},
            {"kernel": "wendland4", "eta": 1.35}, {"alpha_max": 0.5}, {"alpha_max": 0.7},
            {"kernel": "wendland4", "alpha_max": 0.7}, {"alpha_u": 0.02}, {"alpha_min": 0.0}, {"beta": 1.0},
            {"decay": 10.0}, {"eta_crit": 0.5}, {"reconstruction": 1}, {"cfl": 0.15}, {"energy": "internal"},
            {"params": {"inject": 2.0}}]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--n", type=int, default=113, help="particles per unit length (113: 9852 in the disc)")
    ap.add_argument("--layout", default="disc", choices=("disc", "box"))
    ap.add_argument("--record", action="store_true")
    ap.add_argument("--variants", default=None, metavar="JSON",
                    help='a JSON list of option changes instead of the built-in list, e.g. \'[{}, {"integrator": "kdk"}]\'')
    ap.add_argument("--section", default="sedov_study", help="section name in benchmarks/results/sedov_study.md for --record")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    lines = [f"### Sedov 2D study ({a.device.split(':')[0]}, float64, layout {a.layout}, n = {a.n} per unit length unless "
             "stated)", "",
             header(a.device), "",
             "| change | N | completed | steps | wall [s] | peak rho (bin dx) | peak rho (bin dx/2) | r peak / R | "
             "sector peaks | max particle rho | L1 rho |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    if a.variants:
        cases = [(dict(v), a.n) for v in json.loads(a.variants)]
    else:
        cases = [(v, a.n) for v in VARIANTS] + [({}, 2 * a.n)]
    for spec, n in cases:
        cfg = dict(spec)
        params = {"n": n, "dim": 2, "layout": a.layout}
        params.update(cfg.pop("params", {}))
        r = run_case("sedov.py", params, a.device, None, options=cfg)
        n = int(params["n"])  # bins follow the run's own spacing
        d = r["data"]
        b = blast_metrics(r["scene"], d, r["t"], 1.0 / n)
        b2 = blast_metrics(r["scene"], d, r["t"], 0.5 / n)
        R = sedov(2, r["scene"].gamma).shock_radius(r["t"])
        rr = np.linalg.norm(d["x"], axis=1)
        th = np.arctan2(d["x"][:, 1], d["x"][:, 0])
        sec = []
        for k in range(8):
            s = (th >= -np.pi + k * np.pi / 4) & (th < -np.pi + (k + 1) * np.pi / 4)
            _, prof = radial_profile(rr[s], d["rho"][s], 1.0 / n, rr.max())
            sec.append(np.nanmax(prof))
        name = "default" if not spec else json.dumps(spec).replace('"', "").replace("{", "").replace("}", "")
        if n != a.n:
            name += f" (n = {n})"
        t_note = "" if r["completed"] else f" (failed at t = {r['t']:.3f})"
        row = (f"| {name} | {r['N']} | {'yes' if r['completed'] else 'no' + t_note} | {r['steps']} | {r['wall']:.1f} | "
               f"{b['peak_rho']:.3f} | {b2['peak_rho']:.3f} | {b['r_peak'] / R:.3f} | {min(sec):.2f}-{max(sec):.2f} | "
               f"{d['rho'].max():.2f} | {b['rho_L1']:.3e} |")
        print(row, flush=True)
        lines.append(row)
    if a.record:
        replace_section(results_file("sedov_study"), f"{a.section}:{a.device.split(':')[0]}", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
