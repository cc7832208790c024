"""The default integrator on every scene: does the leapfrog (integrator "auto") need its TVD-RK2 fallback, and
what does it cost and give against TVD-RK2 alone?

  python -m benchmarks.integrator run [--cases NAME,...] [--device cpu|cuda] [--out DIR]
  python -m benchmarks.integrator report DIR [--record]

A case is a scene at its defaults (`shock_tube`, `wall_shock`, `blast`, `sedov`, `noh`, `compression_corner`,
`biconvex_airfoil`, `cylinder`, `sphere3d`, `double_mach`) or one of the adaptive variants the benchmarks run
(`corner_adapt`, `airfoil_adapt`, `cylinder_adapt`, `dmr_shock_adapt`). Each runs twice, with the default
integrator and with `integrator=rk2`; a row gives the fallbacks, steps, wall time and the scene's answer (its
error against the exact solution or its measure against theory) for both. `run` appends to DIR/cases.jsonl.
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from benchmarks.common import RESULTS, SCENES, card, header, replace_section, tube_errors

CASES = {
    "shock_tube": ("shock_tube.py", {}),
    "wall_shock": ("wall_shock.py", {}),
    "blast": ("blast.py", {}),
    "sedov": ("sedov.py", {}),
    "noh": ("noh.py", {}),
    "compression_corner": ("compression_corner.py", {}),
    "corner_adapt": ("compression_corner.py", {"adapt": True}),
    "biconvex_airfoil": ("biconvex_airfoil.py", {}),
    "airfoil_adapt": ("biconvex_airfoil.py", {"adapt": True}),
    "cylinder": ("cylinder.py", {}),
    "cylinder_adapt": ("cylinder.py", {"adapt": True}),
    "sphere3d": ("sphere3d.py", {}),
    "double_mach": ("double_mach.py", {}),
    "dmr_shock_adapt": ("double_mach.py", {"adapt_shock": True}),
}


def answer(name, mod, sc, d, t):
    """The scene's answer as a short text: its error against the exact solution or its measure."""
    f = d["tag"] == 0
    if name == "shock_tube":
        return f"L1 rho {tube_errors(sc, d, t)['rho']:.3e}"
    if name.startswith("compression_corner") or name.startswith("corner"):
        m = mod.measure(d)
        return f"angle {m['beta'] - m['beta_exact']:+.2f} deg, plateau {100 * (m['plateau'] / m['plateau_exact'] - 1):+.2f} %"
    if name.startswith("biconvex") or name.startswith("airfoil"):
        m = mod.measure(d, sc.walls)
        return f"Cp mean {100 * m['mean_error']:.2f} %, max {100 * m['max_error']:.2f} %"
    if name.startswith("cylinder") or name.startswith("sphere"):
        m = mod.measure(d, mach=sc.params["mach"], radius=sc.params["radius"])
        return f"stand-off {100 * m['standoff_error']:+.1f} %, nose {100 * m['nose_error']:+.2f} %"
    if name.startswith("double_mach") or name.startswith("dmr"):
        m = mod.measure(d, t=t, ny=sc.params["ny"])
        return f"stem x {m['mach_stem_x']:.3f}, triple ({m['triple_point'][0]:.3f}, {m['triple_point'][1]:.3f})"
    if sc.exact is not None:
        ex = sc.exact(d["x"][f], t)
        return f"L1 rho {float(np.mean(np.abs(d['rho'][f] - ex['rho']))):.3e}"
    return f"max rho {float(d['rho'][f].max()):.4g}"


def run_one(name, integrator, device):
    import warp as wp

    from warpsph.errors import SimulationFailure
    from warpsph.run import build_scene, load_scene_module
    from warpsph.solver import Solver

    path, params = CASES[name]
    sc = build_scene(os.path.join(SCENES, path), dict(params))
    sc.options.update(integrator=integrator)
    s = Solver(sc, device=device)
    t0 = time.perf_counter()
    ok, msg = True, ""
    try:
        s.advance_to(sc.t_end)
    except SimulationFailure as exc:
        ok, msg = False, str(exc)
    wp.synchronize_device(s.device)
    wall = time.perf_counter() - t0
    d = s.particles.to_numpy()
    ans = answer(name, load_scene_module(os.path.join(SCENES, path)), sc, d, s.time) if ok else "failed"
    return {"case": name, "integrator": integrator, "completed": ok, "message": msg[:300], "steps": s.step_count,
            "wall": wall, "fallbacks": len(s.fallback_log), "fallback_at": [f for f, _, _ in s.fallback_log],
            "answer": ans, "N": int(s.particles.n), "card": card(s.device)}


def table(cases):
    by = {}
    for c in cases:
        by.setdefault(c["case"], {})[c["integrator"]] = c
    lines = ["| case | N | auto: fallbacks | auto: steps | auto: wall s | auto: answer | rk2: steps | rk2: wall s | "
             "rk2: answer |", "|---|---|---|---|---|---|---|---|---|"]
    for name in [n for n in CASES if n in by]:
        a, r = by[name].get("auto"), by[name].get("rk2")
        cell = (lambda c, k, fmt: fmt.format(c[k]) if c else "")
        lines.append(f"| {name} | {(a or r)['N']} | {cell(a, 'fallbacks', '{}')} | {cell(a, 'steps', '{}')} | "
                     f"{cell(a, 'wall', '{:.1f}')} | {cell(a, 'answer', '{}')} | {cell(r, 'steps', '{}')} | "
                     f"{cell(r, 'wall', '{:.1f}')} | {cell(r, 'answer', '{}')} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--cases", default=",".join(CASES))
    r.add_argument("--integrators", default="auto,rk2")
    r.add_argument("--device", default="cpu")
    r.add_argument("--out", default=os.path.join("benchmarks", "out", "integrator"))
    p = sub.add_parser("report")
    p.add_argument("dir")
    p.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    if a.cmd == "run":
        os.makedirs(a.out, exist_ok=True)
        for name in a.cases.split(","):
            if name not in CASES:
                raise SystemExit(f"unknown case {name!r}; cases: {', '.join(CASES)}")
            for integ in a.integrators.split(","):
                c = run_one(name, integ, a.device)
                with open(os.path.join(a.out, "cases.jsonl"), "a") as f:
                    f.write(json.dumps(c) + "\n")
                print(json.dumps({k: c[k] for k in ("case", "integrator", "completed", "fallbacks", "steps", "wall",
                                                    "answer")}), flush=True)
        return 0
    cases = [json.loads(line) for line in open(os.path.join(a.dir, "cases.jsonl")) if line.strip()]
    text = table(cases)
    print(text)
    if a.record:
        cards = sorted({c["card"] for c in cases})
        replace_section(RESULTS, "integrator", "## The default integrator on every scene (benchmarks/integrator.py)\n\n"
                        f"`python -m benchmarks.integrator run --device DEVICE`; cards: {', '.join(cards)}; "
                        f"{header('cpu').split('; ', 1)[1]}\n\n{text}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
