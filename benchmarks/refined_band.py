"""A refined band along a wall in uniform supersonic flow: what local adaptivity does to a flow it should not touch.

  python -m benchmarks.refined_band [--device cpu|cuda] [--dx 0.04,0.02] [--t-end 1.0] [-o name=value] [--record]

The compression corner scene (scenes/compression_corner.py, Mach 2.5) upstream of its corner is a uniform stream
along a flat floor. With `adapt` (local adaptivity only: ds_min = dx / 2 within `body_distance` = 0.1 of the floor,
no shock refinement) the band enters refined: the inlet emits rows of spacing ds_min up to the band's top
(the scene's `refined_inlet`, on by default; 0.16 above the floor at dx = 0.04, 0.12 at dx = 0.02). The third run
(`refined_inlet = false`) splits the particles as they enter the band at the inlet instead; they flow on along
the floor as daughters of a quarter of the inflow's mass. The exact solution there is the free stream, so every deviation is the
method's. The table gives the mean of p / p_inf - 1 and of the entropy error s / s_inf - 1 (s = p / rho^gamma) over
fluid particles with 0.1 < x < 0.35 (clear of the inlet and of the corner's reach), by height above the floor:
the first two fine layers (y < dx), the band's interior (dx to 0.08), the band's top (0.08 to 0.12, where the
quarter masses meet the inflow's), just above it (0.12 to 0.2) and the free stream farther up (0.3 to 0.5).
`-o name=value` sets a solver option in every run (e.g. h_envelope=0.1); --record then writes a section of its own.
"""
import argparse
import sys

import numpy as np

from benchmarks.common import results_file, header, replace_section, run_case
from warpsph.run import parse_params

LAYERS = (("wall layers", 0.0, None), ("band", None, 0.08), ("band top", 0.08, 0.12), ("above", 0.12, 0.2),
          ("far", 0.3, 0.5))
X_LO, X_HI = 0.1, 0.35


def layer_stats(d, dx, gamma=1.4):
    """Per layer: (count, mean p / p_inf - 1, mean s / s_inf - 1) of the fluid in the window."""
    p_inf = 1.0 / gamma
    x, y = d["x"][:, 0], d["x"][:, 1]
    win = (d["tag"] == 0) & (x > X_LO) & (x < X_HI)
    dp = d["p"] / p_inf - 1.0
    ds = d["p"] / d["rho"] ** gamma / p_inf - 1.0
    out = []
    for name, lo, hi in LAYERS:
        lo = dx if lo is None else lo
        hi = dx if hi is None else hi
        f = win & (y >= lo) & (y < hi)
        out.append((name, int(f.sum()), float(dp[f].mean()) if f.any() else np.nan,
                    float(ds[f].mean()) if f.any() else np.nan))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--dx", default="0.04,0.02")
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("-o", "--option", action="append", default=[], help="solver option name=value for every run")
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    opts = parse_params(a.option)
    tag = ", ".join(a.option)
    import warpsph
    warpsph.quiet_warp()
    cols = " | ".join(f"{n}: p, s" for n, _, _ in LAYERS)
    lines = [f"### Refined band along a wall in uniform Mach 2.5 flow ({a.device.split(':')[0]}, float64"
             + (f", {tag}" if tag else "") + ")", "",
             header(a.device), "",
             f"t = {a.t_end:g}; mean p / p_inf - 1 and s / s_inf - 1 in per cent over {X_LO} < x < {X_HI}, by height "
             "above the floor (module docstring of benchmarks/refined_band.py).", "",
             f"| dx | run | fluid N | steps | wall [s] | splits | merges | {cols} |",
             "|---|---|---|---|---|---|---|" + "---|" * len(LAYERS)]
    for dx in [float(v) for v in a.dx.split(",") if v]:
        for name, extra in (("uniform", {}),
                            ("adaptive (ds_min = dx/2 within 0.1), refined inlet", {"adapt": True, "adapt_shock": False}),
                            ("adaptive, split at the inlet", {"adapt": True, "adapt_shock": False,
                                                              "refined_inlet": False})):
            r = run_case("compression_corner.py", dict(dx=dx, t_end=a.t_end, **extra), a.device, "float64",
                         options=opts or None)
            d = r["data"]
            st = r["solver"].stats
            head = (f"| {dx:g} | {name} | {int((d['tag'] == 0).sum())} | {r['steps']} | {r['wall']:.0f} | "
                    f"{st.get('splits', 0)} | {st.get('merges', 0)} |")
            if not r["completed"]:
                row = head + f" FAILED: {r['message'][:120]} |"
            else:
                row = head + "".join(f" {100 * p:+.1f}, {100 * s:+.1f} |" for _, _, p, s in layer_stats(d, dx))
            print(row, flush=True)
            lines.append(row)
    if a.record:
        key = f"refined_band:{a.device.split(':')[0]}" + "".join(f":{kv}" for kv in a.option)
        replace_section(results_file("refined_band"), key, "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
