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
import json
import os
import sys

import numpy as np

from benchmarks.common import SCENES, append_case, card, load_cases, record_study, run_case, study_args, tube_errors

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
    "dmr_shock_adapt": ("double_mach.py", {"adapt": True, "adapt_shock": True}),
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
    from warpsph.run import load_scene_module

    path, params = CASES[name]
    r = run_case(path, params, device=device, options={"integrator": integrator})
    s = r["solver"]
    ans = answer(name, load_scene_module(os.path.join(SCENES, path)), r["scene"], r["data"], r["t"]) \
        if r["completed"] else "failed"
    return {"case": name, "integrator": integrator, "completed": r["completed"], "message": r["message"][:300],
            "steps": r["steps"], "wall": r["wall"], "fallbacks": len(s.fallback_log),
            "fallback_at": [f for f, _, _ in s.fallback_log], "answer": ans, "N": r["N"], "card": card(s.device)}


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
    def args(r):
        r.add_argument("--cases", default=",".join(CASES))
        r.add_argument("--integrators", default="auto,rk2")

    a = study_args(__doc__, "integrator", args, argv)
    if a.cmd == "run":
        for name in a.cases.split(","):
            if name not in CASES:
                raise SystemExit(f"unknown case {name!r}; cases: {', '.join(CASES)}")
            for integ in a.integrators.split(","):
                c = run_one(name, integ, a.device)
                append_case(a.out, c)
                print(json.dumps({k: c[k] for k in ("case", "integrator", "completed", "fallbacks", "steps", "wall",
                                                    "answer")}), flush=True)
        return 0
    cases = load_cases(a.dir)
    text = table(cases)
    print(text)
    if a.record:
        record_study("integrator", "The default integrator on every scene (benchmarks/integrator.py)",
                     "python -m benchmarks.integrator run --device DEVICE", cases, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
