"""Shared pieces of the benchmarks: running a case and measuring it, writing tables."""
import os
import platform
import re
import time

import numpy as np
import warp as wp

import warpsph
from warpsph.errors import SimulationFailure
from warpsph.run import build_scene
from warpsph.solver import Solver

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = os.path.join(ROOT, "scenes")
OUT = os.path.join(ROOT, "benchmarks", "out")
RESULTS_DIR = os.path.join(ROOT, "benchmarks", "results")
FIGURES = os.path.join(OUT, "figures")  # pictures a --record draws (ignored by git; the README's are in docs/gallery)


def results_file(name):
    """benchmarks/results/NAME.md: the record of one benchmark, its current tables only (rewritten by --record)."""
    return os.path.join(RESULTS_DIR, f"{name}.md")


def figure_path(name):
    """Where a recorded picture goes (benchmarks/out/figures, not committed), and the line a record gives it."""
    os.makedirs(FIGURES, exist_ok=True)
    return os.path.join(FIGURES, name)


def figure_line(png):
    return f"Picture: `benchmarks/out/figures/{os.path.basename(png)}` (drawn by `--record`, not committed)."


def card(device):
    d = wp.get_device(device)
    if d.is_cuda:
        return f"{d.name} ({d.alias})"
    return f"CPU, one Warp thread ({cpu_model()})"


def cpu_model():
    """The host's CPU model as /proc/cpuinfo names it (else the platform's processor or machine): CPU rows are
    compared only between runs on the same model."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return f"{line.split(':', 1)[1].strip()}, {platform.machine()}"
    except OSError:
        pass
    return platform.processor() or platform.machine()


def tube_sample(sc, d, t):
    """The fluid in [0.1, 0.9] of a tube snapshot: (selection, exact solution there, rho, |rho - exact|, particle
    volumes m / rho), in float64 (float32 runs: the exact solution at float64 positions)."""
    x = np.asarray(d["x"][:, 0], dtype=np.float64)
    sel = (x > 0.1) & (x < 0.9) & (d["tag"] == 0)
    ex = sc.exact(x[sel], t)
    rho = np.asarray(d["rho"][sel], dtype=np.float64)
    return sel, ex, rho, np.abs(rho - ex["rho"]), np.asarray(d["m"][sel], dtype=np.float64) / rho


def tube_errors(sc, d, t):
    """L1 errors over the fluid in [0.1, 0.9]: particle means of |rho|, |u|, |p| - exact, and `rho_vol`, |rho -
    exact| weighted by particle volume m / rho (the L1 integral's quadrature, which does not count refined
    regions more: the fair norm between runs whose particles have different sizes)."""
    sel, ex, _, drho, w = tube_sample(sc, d, t)
    return {"rho": float(np.mean(drho)),
            "u": float(np.mean(np.abs(np.asarray(d["v"][sel, 0], dtype=np.float64) - ex["u"]))),
            "p": float(np.mean(np.abs(np.asarray(d["p"][sel], dtype=np.float64) - ex["p"]))),
            "rho_vol": float(np.sum(w * drho) / np.sum(w))}


def radial_profile(r, q, dr, rmax):
    edges = np.arange(0.0, rmax + dr, dr)
    idx = np.digitize(r, edges) - 1
    prof = np.full(len(edges) - 1, np.nan)
    for k in range(len(prof)):
        sel = idx == k
        if np.any(sel):
            prof[k] = q[sel].mean()
    return 0.5 * (edges[1:] + edges[:-1]), prof


def blast_metrics(sc, d, t, dx):
    """Sedov/Noh: binned (width dx) radial density profile, its peak and where it is, L1 of rho."""
    ex = sc.exact(d["x"], t)
    r = ex["r"]
    rc, prof = radial_profile(r, d["rho"], dx, r.max())
    k = int(np.nanargmax(prof))
    return {"peak_rho": float(prof[k]), "r_peak": float(rc[k]), "rc": rc, "profile": prof,
            "rho_L1": float(np.mean(np.abs(d["rho"] - ex["rho"])))}


def run_case(scene_file, params, device="cpu", precision=None, options=None, t_end=None):
    """Run one scene to its end; return measurements (and never raise on a failed run)."""
    sc = build_scene(os.path.join(SCENES, scene_file), dict(params))
    if options:
        sc.options.update(**options)
    if t_end is not None:
        sc.t_end = t_end
    s = Solver(sc, device=device, precision=precision)
    t0 = time.perf_counter()
    s.initialise()
    wp.synchronize_device(s.device)
    t_init = time.perf_counter() - t0
    e0 = s.totals()["energy"]
    ok, msg = True, ""
    t1 = time.perf_counter()
    try:
        s.advance_to(sc.t_end)
    except SimulationFailure as exc:
        ok, msg = False, str(exc)
    wp.synchronize_device(s.device)
    wall = time.perf_counter() - t1
    d = s.particles.to_numpy()
    fluid = d["tag"] == 0
    return {"scene": sc, "solver": s, "data": d, "completed": ok, "message": msg, "N": int(s.particles.n),
            "steps": int(s.step_count), "wall": wall, "init": t_init, "t": s.time, "e0": e0,
            "e1": s.totals()["energy"], "min_rho": float(d["rho"][fluid].min()), "min_p": float(d["p"][fluid].min()),
            "finite": bool(np.all(np.isfinite(d["rho"])) and np.all(np.isfinite(d["e"])))}


def replace_section(path, key, text):
    """Put `text` between <!-- key --> and <!-- /key --> in path (appending the markers if absent)."""
    name = os.path.splitext(os.path.basename(path))[0]
    body = open(path).read() if os.path.exists(path) else f"# {name}: recorded results\n"
    start, end = f"<!-- {key} -->", f"<!-- /{key} -->"
    block = f"{start}\n{text.rstrip()}\n{end}"
    if start in body and end in body:
        body = re.sub(re.escape(start) + r".*?" + re.escape(end), lambda _: block, body, flags=re.S)
    else:
        body = body.rstrip() + "\n\n" + block + "\n"
    with open(path, "w") as f:
        f.write(body)


def header(device):
    return (f"card: {card(device)}; warp {wp.__version__}; warpsph {warpsph.__version__}; "
            f"recorded {time.strftime('%Y-%m-%d')}")


# ---------------------------------------------------------------- studies: `run` appends cases, `report` tables them
def study_args(doc, default_out, add_run_args, argv=None):
    """The command line of a study: `run [its options] [--device D] [--out DIR]` and `report DIR [--record]`."""
    import argparse

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    add_run_args(r)
    r.add_argument("--device", default="cpu")
    r.add_argument("--out", default=os.path.join(OUT, default_out))
    p = sub.add_parser("report")
    p.add_argument("dir")
    p.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    warpsph.init_warp()
    return a


def append_case(folder, case):
    """One case (a dict) as a JSON line of folder/cases.jsonl: a study runs in parts, on several machines."""
    import json

    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "cases.jsonl"), "a") as f:
        f.write(json.dumps(case) + "\n")


def load_cases(folder):
    import json

    return [json.loads(line) for line in open(os.path.join(folder, "cases.jsonl")) if line.strip()]


def record_study(key, title, command, cases, text, note=""):
    """The study's table into benchmarks/results/KEY.md (section `key`), with its command and the cards that ran
    it."""
    cards = sorted({c["card"] for c in cases})
    replace_section(results_file(key), key, f"## {title}\n\n`{command}`{note}; cards: {', '.join(cards)}; "
                    f"{header('cpu').split('; ', 1)[1]}\n\n{text}\n")
