"""Bow shocks of blunt bodies started impulsively: stand-off distance and nose pressure against theory, uniform
against adaptive, as the resolution grows.

  python -m benchmarks.bow_shock run [--scene cylinder|sphere3d] [--mach 2,3,4] [--dx 0.04,0.02] [--adapt 0,1]
                                     [--t-end T] [--samples 24] [--window 0.375] [-p name=value ...]
                                     [--device cpu|cuda] [--out DIR]
  python -m benchmarks.bow_shock report DIR [--record]

`run` writes one JSON line per case into DIR/cases.jsonl (appending, so a study can be run in parts, on
several machines). Each case runs the scene with its defaults from the impulsive start to t_end (the scene's
unless --t-end) and measures the bow shock (warpsph.analysis.bow_shock) over the last `window` of the run, at
`samples` evenly spaced times (24 over the last 3/8 by default); the stand-off and the nose pressure are the
means over those times, with the standard error of each mean (the samples' spread / sqrt(samples): single
snapshots of the adaptive Mach 2 cylinder spread by 2.4 % in stand-off and 1.5-2 % in nose pressure, so 8
samples left means uncertain by about 1 %). A case records its fluid
particle count (mean over the samples), steps, wall time, whether the default integrator fell back, and each
sample's errors: the table's `drift` is the stand-off error over the window's second half minus that over its
first half, which tells a settled bow shock (near 0) from one still moving upstream.
`report` prints the table (one row per case) and, with --record, writes it into benchmarks/results/bow_shock.md.
The question it answers: with how many particles does each mode reach a given error (the paper's claim of
more fidelity per particle, on the flow class it was made for)?
"""
import json
import os
import sys
import time

import numpy as np

from benchmarks.common import SCENES, append_case, card, load_cases, record_study, study_args
from warpsph.errors import SimulationFailure
from warpsph.run import build_scene, load_scene_module, parse_params


def run_one(scene, mach, dx, adapt, device, t_end, samples=24, extra=None, window=0.375):
    import warp as wp

    from warpsph.solver import Solver

    params = dict(extra or {}, mach=mach, dx=dx, adapt=bool(adapt))
    sc = build_scene(os.path.join(SCENES, f"{scene}.py"), params)
    if t_end:
        sc.t_end = float(t_end)
    mod = load_scene_module(os.path.join(SCENES, f"{scene}.py"))
    s = Solver(sc, device=device)
    t0 = time.perf_counter()
    s.initialise()
    rows, ok, msg = [], True, ""
    if not (int(samples) >= 2 and 0.0 < float(window) <= 1.0):
        raise SystemExit(f"bow_shock: samples = {samples} must be at least 2 and window = {window} in (0, 1]")
    samples, window = int(samples), float(window)
    times = sc.t_end * (1.0 - window + window * np.arange(1, samples + 1) / samples)
    try:
        for t in times:
            s.advance_to(float(t))
            d = s.particles.to_numpy()
            r = mod.measure(d, mach=mach, radius=sc.params.get("radius", 0.2 if scene == "cylinder" else 0.1))
            r["N"] = int(np.count_nonzero(d["tag"] == 0))
            rows.append(r)
    except SimulationFailure as exc:
        ok, msg = False, str(exc)
    wp.synchronize_device(s.device)
    wall = time.perf_counter() - t0

    def mean(k):
        v = [r[k] for r in rows if np.isfinite(r[k])]
        return float(np.mean(v)) if v else float("nan")

    def stderr(k):
        v = [r[k] for r in rows if np.isfinite(r[k])]
        return float(np.std(v, ddof=1) / np.sqrt(len(v))) if len(v) > 1 else float("nan")

    out = {"scene": scene, "mach": mach, "dx": dx, "adapt": bool(adapt), "completed": ok, "message": msg[:300],
           "params": dict(extra or {}),
           "t_end": sc.t_end, "steps": s.step_count, "wall": wall, "fallback": s.fallback is not None,
           "card": card(s.device), "precision": sc.options.precision, "samples": samples, "window": window}
    for k in ("standoff", "standoff_exact", "nose", "nose_exact", "nose_static", "spacings", "N"):
        out[k] = mean(k)
    out["standoff_error"] = out["standoff"] / out["standoff_exact"] - 1.0
    out["nose_error"] = out["nose"] / out["nose_exact"] - 1.0
    out["standoff_se"] = stderr("standoff") / out["standoff_exact"]
    out["nose_se"] = stderr("nose") / out["nose_exact"]
    # each sample's time and errors: whether the shock has settled over the window (see drift())
    out["series"] = [[float(t), r["standoff"] / r["standoff_exact"] - 1.0, r["nose"] / r["nose_exact"] - 1.0]
                     for t, r in zip(times, rows)]
    return out


def drift(c):
    """The stand-off error's mean over the window's second half minus its mean over the first half: near 0 where
    the bow shock has settled, positive while it still moves upstream ("" for cases without the series)."""
    v = [e for _, e, _ in c.get("series", []) if np.isfinite(e)]
    if len(v) < 4:
        return ""
    k = len(v) // 2
    return f"{100 * (np.mean(v[k:]) - np.mean(v[:k])):+.1f} %"


def across(c):
    """Spacings across the stand-off, in the free stream's spacing dx (the lattice the scene is built on)."""
    radius = c["params"].get("radius", 0.2 if c["scene"] == "cylinder" else 0.1)
    return c["standoff"] * radius / c["dx"]


def table(cases):
    lines = ["| scene | Mach | dx | mode | fluid N | spacings across | stand-off / R (Billig) | error | "
             "nose p / p_inf (pitot) | error | static p's error | samples | drift | steps | wall s | fallback |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in sorted(cases, key=lambda c: (c["scene"], c["mach"], c["adapt"], -c["dx"])):
        if not c["completed"]:
            lines.append(f"| {c['scene']} | {c['mach']:g} | {c['dx']:g} | {'adaptive' if c['adapt'] else 'uniform'} "
                         f"| | | failed: {c['message'][:80]} | | | | | | | {c['steps']} | {c['wall']:.0f} | |")
            continue
        se_s = f" ± {100 * c['standoff_se']:.1f}" if "standoff_se" in c else ""
        se_n = f" ± {100 * c['nose_se']:.2f}" if "nose_se" in c else ""
        ns = f"{c['samples']} over the last {c['window']:g}" if "samples" in c else "8 over the last 0.25"
        ns += f" of t_end = {c['t_end']:g}" if "t_end" in c else ""
        st = f"{100 * (c['nose_static'] / c['nose_exact'] - 1.0):+.2f} %" if "nose_static" in c else ""
        lines.append(
            f"| {c['scene']} | {c['mach']:g} | {c['dx']:g} | {'adaptive' if c['adapt'] else 'uniform'} | {c['N']:.0f} | "
            f"{across(c):.1f} | {c['standoff']:.3f} ({c['standoff_exact']:.3f}) | {100 * c['standoff_error']:+.1f}{se_s} % | "
            f"{c['nose']:.3f} ({c['nose_exact']:.3f}) | {100 * c['nose_error']:+.2f}{se_n} % | {st} | {ns} | {drift(c)} | "
            f"{c['steps']} | "
            f"{c['wall']:.0f} | {'yes' if c['fallback'] else 'no'} |")
    return "\n".join(lines)


def uniform_particles(cases, c, key):
    """The fluid particle count at which the uniform runs of c's scene and Mach number reach c's |error| in `key`
    (stand-off or nose), interpolated log-linearly in N between the two uniform runs that bracket it; (N, note):
    note is "" when bracketed, ">" when c is nearer than every uniform run (N is then the finest run's, a lower
    bound), "<" when farther than every one (the coarsest run's, an upper bound)."""
    u = sorted((x["N"], abs(x[key])) for x in cases if x["completed"] and not x["adapt"]
               and x["scene"] == c["scene"] and x["mach"] == c["mach"] and np.isfinite(x[key]))
    e = abs(c[key])
    if not u or not np.isfinite(e):
        return float("nan"), ""
    if e < min(err for _, err in u):
        return max(n for n, _ in u), ">"
    if e > max(err for _, err in u):
        return min(n for n, _ in u), "<"
    for (n0, e0), (n1, e1) in zip(u, u[1:]):
        if min(e0, e1) <= e <= max(e0, e1):
            f = 0.0 if e0 == e1 else (e - e0) / (e1 - e0)
            return float(np.exp(np.log(n0) + f * (np.log(n1) - np.log(n0)))), ""
    # uniform errors that do not fall with N (noise): the nearest uniform run's count
    n, _ = min(u, key=lambda t: abs(t[1] - e))
    return n, "~"


def per_particle(cases):
    """For each adaptive case: the uniform particle count that reaches the same stand-off and nose errors, and the
    adaptive run's share of it (issue 22's claim: at most 60 %)."""
    lines = ["| scene | Mach | adaptive dx | fluid N | stand-off error | uniform N at that error | share | "
             "nose error | uniform N at that error | share |", "|---|---|---|---|---|---|---|---|---|---|"]
    for c in sorted(cases, key=lambda c: (c["scene"], c["mach"], -c["dx"])):
        if not (c["adapt"] and c["completed"]):
            continue
        cells = []
        for key in ("standoff_error", "nose_error"):
            n, note = uniform_particles(cases, c, key)
            share = c["N"] / n
            sign = {">": "<", "<": ">"}.get(note, note)
            cells += [f"{100 * c[key]:+.2f} %", f"{note}{n:.0f}", f"{sign}{100 * share:.0f} %"]
        lines.append(f"| {c['scene']} | {c['mach']:g} | {c['dx']:g} | {c['N']:.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    def args(r):
        r.add_argument("--scene", default="cylinder", choices=("cylinder", "sphere3d"))
        r.add_argument("--mach", default="2,3,4")
        r.add_argument("--dx", default="0.04,0.02")
        r.add_argument("--adapt", default="0,1")
        r.add_argument("--t-end", type=float, default=0.0)
        r.add_argument("--samples", type=int, default=24, help="snapshots measured per case (default 24)")
        r.add_argument("--window", type=float, default=0.375,
                       help="the last fraction of the run they are spread over (default 0.375)")
        r.add_argument("-p", dest="params", action="append", default=[],
                       help="scene parameter name=value (e.g. a smaller domain: upstream, downstream, half_width)")

    a = study_args(__doc__, "bow_shock", args, argv)
    if a.cmd == "run":
        for mach in [float(v) for v in a.mach.split(",")]:
            for dx in [float(v) for v in a.dx.split(",")]:
                for adapt in [int(v) for v in a.adapt.split(",")]:
                    c = run_one(a.scene, mach, dx, adapt, a.device, a.t_end, samples=a.samples,
                                extra=parse_params(a.params), window=a.window)
                    append_case(a.out, c)
                    print(table([c]).splitlines()[-1], flush=True)
        return 0
    cases = load_cases(a.dir)
    text = table(cases)
    if any(c["adapt"] for c in cases) and any(not c["adapt"] for c in cases):
        text += ("\n\nFidelity per particle: the uniform particle count that reaches each adaptive run's error "
                 "(log-linear in N between the two uniform runs that bracket it; > and < mark a bound beyond the "
                 "uniform runs)\n\n" + per_particle(cases))
    print(text)
    if a.record:
        params = sorted({json.dumps(c.get("params", {}), sort_keys=True) for c in cases})
        record_study("bow_shock", "Bow shocks from an impulsive start (benchmarks/bow_shock.py)",
                     "python -m benchmarks.bow_shock run --scene SCENE --mach M --dx DX --adapt 0,1 --t-end T -p ...",
                     cases, text, f" (scene parameters {', '.join(params)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
