"""Adaptive resolution benchmark: Sod (1D) with shock-based adaptivity against uniform runs.

  python -m benchmarks.adaptivity [--device cpu|cuda] [--nx 200] [--dim 1] [--record]

Uniform runs at ds_max = 1/nx and at ds_min = 1/(2 nx) (equal-mass lattices, the shock_tube
scene), and the adaptive run started from the ds_max lattice with ds_min = ds_max / 2. Volume
based adaptivity drives every particle towards V_ref = ds^d, so the low-density right state (8x
the left spacing in 1D) is split down to ds_max as well: the adaptive run ends with more
particles on the right than either equal-mass uniform run. The `volume` runs start every particle
on one lattice (masses rho dx), the start volume-based adaptivity keeps. Particle counts are of
fluid particles in [0, 1] at t_end. With --dim 2 the tube is `layers` (8) left spacings wide and periodic
across, only the `volume` start is run (one lattice, masses rho dx^2; nx = 100 by default), and the
default 2D split threshold (2.93 V_ref) leaves the rarefaction (V grows 2.35x) unsplit. L1 rho is the
particle mean of |rho - exact| over [0.1, 0.9]; `vol L1` weights each particle by its volume m / rho,
the fair norm between runs whose particles have different sizes.

  python -m benchmarks.adaptivity --convergence 100,200,400,800 [-o name=value] [--record]

runs the 1D volume-mass tube at each nx: uniform at ds_max, adaptive (ds_min = ds_max / 2) and
adaptive with splits only, and splits the volume-weighted L1(rho) into the part from the
rarefaction fan (between the exact head and tail at t_end) and the rest: the convergence study
behind issue 5 (does the adaptive error shrink with resolution, and where does it not).
"""
import argparse
import sys

import numpy as np

from benchmarks.common import results_file, header, replace_section, run_case, tube_errors, tube_sample


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--nx", type=int, default=0)
    ap.add_argument("--dim", type=int, default=1, choices=(1, 2))
    ap.add_argument("--record", action="store_true")
    ap.add_argument("--convergence", default="", help="comma-separated nx list: the 1D convergence study")
    ap.add_argument("-o", "--option", action="append", default=[],
                    help="with --convergence: solver option name=value for every run (its own record)")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    if a.convergence:
        return convergence([int(v) for v in a.convergence.split(",")], a.device, a.record, a.option)
    nx = a.nx or (200 if a.dim == 1 else 100)
    base = {"dim": a.dim} if a.dim == 1 else {"dim": a.dim, "layers": 8}
    rows = []
    cases = []
    for masses in (("equal", "volume") if a.dim == 1 else ("volume",)):
        P = dict(base, nx=nx, masses=masses)
        P2 = dict(P, nx=2 * nx, layers=16) if a.dim > 1 else dict(P, nx=2 * nx)
        cases += [(f"{masses} masses, uniform ds_max (nx={nx})", P, None),
                  (f"{masses} masses, uniform ds_min (nx={2 * nx})", P2, None),
                  (f"{masses} masses, adaptive ds_min = ds_max/2", P, {"adapt": True}),
                  (f"{masses} masses, adaptive + shifting", P, {"adapt": True, "shift": True}),
                  # ablations: where the error comes from
                  (f"{masses} masses, volume adaptivity only (no shock refinement)", P,
                   {"adapt": True, "adapt_shock": False}),
                  (f"{masses} masses, adaptive, splits only", P, {"adapt": True, "adapt_merge": False})]
    lines = [f"### Adaptivity: Sod {a.dim}D ({a.device}, float64)", "", header(a.device), "",
             "| run | fluid N in [0,1] | steps | wall [s] | splits | merges | L1 rho | vol L1 rho | L1 u | L1 p |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, params, opts in cases:
        r, cols, tail = _tube_run(params, a.device, opts)
        err = (tube_errors(r["scene"], r["data"], r["t"]) if r["completed"]
               else {"rho": np.nan, "u": np.nan, "p": np.nan, "rho_vol": np.nan})
        row = (f"| {name} | {cols} | {err['rho']:.3e} | {err['rho_vol']:.3e} | {err['u']:.3e} | {err['p']:.3e} |"
               + tail)
        print(row, flush=True)
        lines.append(row)
        rows.append(row)
    if a.record:
        key = f"adaptivity:{a.device.split(':')[0]}" + ("" if a.dim == 1 else f":{a.dim}d")
        replace_section(results_file("adaptivity"), key, "\n".join(lines))
    return 0


def _tube_run(params, device, opts):
    """One shock-tube run; the table's common columns (fluid N in [0, 1], steps, wall, splits, merges)."""
    r = run_case("shock_tube.py", params, device, "float64", options=opts)
    d = r["data"]
    f = (d["tag"] == 0) & (d["x"][:, 0] >= 0) & (d["x"][:, 0] <= 1)
    st = r["solver"].stats
    cols = f"{int(f.sum())} | {r['steps']} | {r['wall']:.1f} | {st.get('splits', 0)} | {st.get('merges', 0)}"
    return r, cols, ("" if r["completed"] else " FAILED")


def fan_split(sc, d, t):
    """Volume-weighted L1(rho) over [0.1, 0.9], and the part of it from the rarefaction fan."""
    _, ex, _, drho, w = tube_sample(sc, d, t)
    err = w * drho / np.sum(w)
    # the fan: where the exact velocity lies strictly between the resting state ahead of it and the
    # plateau's u* (the plateau, the contact and the shocked gas all move at u*)
    u = np.asarray(ex["u"], dtype=np.float64)
    ustar = float(np.max(np.abs(u)))
    fan = (np.abs(u) > 1.0e-9 * ustar) & (np.abs(u) < ustar * (1.0 - 1.0e-9))
    return float(err.sum()), float(err[fan].sum())


def convergence(nxs, device, record, option=()):
    from warpsph.run import parse_params
    extra = parse_params(option)
    lines = ["### Adaptivity: convergence of the 1D Sod (" + device + ", float64, volume masses"
             + "".join(f", {kv}" for kv in option) + ")", "",
             header(device), "",
             "vol L1 rho over [0.1, 0.9] at t = 0.2, and its part from the rarefaction fan.", "",
             "| nx (ds_max = 1/nx) | run | fluid N in [0,1] | steps | wall [s] | splits | merges | vol L1 rho | "
             "of it in the fan | rest |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for nx in nxs:
        P = {"dim": 1, "nx": nx, "masses": "volume"}
        for name, opts in (("uniform", {}), ("adaptive", {"adapt": True}),
                           ("adaptive, splits only", {"adapt": True, "adapt_merge": False})):
            r, cols, tail = _tube_run(P, device, dict(opts, **extra) or None)
            tot, fan = fan_split(r["scene"], r["data"], r["t"]) if r["completed"] else (np.nan, np.nan)
            row = f"| {nx} | {name} | {cols} | {tot:.3e} | {fan:.3e} | {tot - fan:.3e} |" + tail
            print(row, flush=True)
            lines.append(row)
    if record:
        replace_section(results_file("adaptivity"), f"adaptivity:{device.split(':')[0]}:convergence" + "".join(f":{kv}" for kv in option),
                        "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
