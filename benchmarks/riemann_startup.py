"""The shock tube's default start-up on many Riemann problems, against the sharp start and PySPH's MAGMA2.

  python -m benchmarks.riemann_startup run [--cases NAME,...] [--nx 400] [--pysph PYTHON] [--out DIR]
  python -m benchmarks.riemann_startup report DIR [--record]

Each case is a Riemann problem run by `scenes/shock_tube.py` at nx = 400 (1D): once at the scene's defaults (the
start-up rule of `shock_tube.startup_time`) and once with `t_start = 0` (the sharp jump at t = 0). The L1 errors
of rho, u and p are particle means over [0.1, 0.9] (`benchmarks.common.tube_errors`). With `--pysph PYTHON` (the
interpreter of a PySPH 1.0b2 venv, built as in benchmarks/peers/README.md) the default's initial particles are also written
to DIR/setup_<case>.npz and run by PySPH's MAGMA2 through `benchmarks/peers/pysph_run.py`: the identical
set-up, the same window and norm. `run` appends to DIR/cases.jsonl.
"""
import json
import os
import subprocess
import sys

import numpy as np

from benchmarks.common import SCENES, append_case, card, load_cases, record_study, run_case, study_args, tube_errors
from warpsph.exact.riemann import TORO_TESTS

# name: (left, right, x0, t_end, gamma, family)
CASES = {
    "sod": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.5, 0.2, 1.4, "Sod"),
    "sod_reversed": ((0.125, 0.0, 0.1), (1.0, 0.0, 1.0), 0.5, 0.2, 1.4, "Sod, mirrored"),
    "sod_gamma53": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.5, 0.2, 5.0 / 3.0, "Sod, gamma 5/3"),
    **{f"toro{k}": (left, right, x0, t, 1.4, f"Toro test {k}") for k, (left, right, x0, t) in TORO_TESTS.items()},
    "rarefaction": ((1.0, 0.0, 1.0), (0.31677, 1.2149, 0.2), 0.5, 0.2, 1.4, "one rarefaction, no contact"),
    "double_rarefaction": ((1.0, -1.0, 1.0), (1.0, 1.0, 1.0), 0.5, 0.15, 1.4, "symmetric double rarefaction"),
    "contact": ((1.0, 0.0, 1.0), (0.25, 0.0, 1.0), 0.5, 0.2, 1.4, "stationary contact"),
    "contact_moving": ((1.0, 1.0, 1.0), (0.25, 1.0, 1.0), 0.3, 0.2, 1.4, "moving contact"),
    "ratio100": ((1.0, 0.0, 1.0), (0.01, 0.0, 0.01), 0.5, 0.15, 1.4, "density and pressure ratio 100"),
    "lax": ((0.445, 0.698, 3.528), (0.5, 0.0, 0.571), 0.5, 0.14, 1.4, "Lax"),
    "collision": ((1.0, 1.0, 1.0), (1.0, -1.0, 1.0), 0.5, 0.2, 1.4, "two shocks from colliding streams"),
}
PEER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "peers", "pysph_run.py")


def params(name, nx):
    left, right, x0, t_end, gamma, _ = CASES[name]
    return {"nx": nx, "left": left, "right": right, "x0": x0, "t_end": t_end, "gamma": gamma}


def run_ours(name, nx, device, start):
    from scenes.shock_tube import max_signal_speed

    prm = params(name, nx)
    if start == "sharp":
        prm["t_start"] = 0.0
    r = run_case("shock_tube.py", prm, device=device)
    e = tube_errors(r["scene"], r["data"], r["t"]) if r["completed"] else {"rho": None, "u": None, "p": None}
    sc = r["scene"]
    P = sc.particles
    setup = {"x": P["x"][:, 0], "m": P["m"], "rho": P["rho"], "u": P["v"][:, 0], "p": P["p"], "gamma": sc.gamma,
             "t_start": sc.t_start, "t_end": sc.t_end, "x0": prm["x0"], "left": np.array(prm["left"], float),
             "right": np.array(prm["right"], float),
             "smax": max_signal_speed(prm["left"], prm["right"], prm["gamma"], prm["t_end"])}
    return {"case": name, "code": "warpsph", "start": start, "t_start": sc.t_start, "nx": nx, "N": r["N"],
            "steps": r["steps"], "wall": r["wall"], "completed": r["completed"], "rho": e["rho"], "u": e["u"],
            "p": e["p"], "card": card(r["solver"].device)}, setup


def run_peer(python, name, start, setup, out):
    npz = os.path.join(out, f"setup_{name}_{start}.npz")
    res = os.path.join(out, f"pysph_{name}_{start}.json")
    np.savez(npz, **setup)
    done = subprocess.run([python, PEER, npz, res], capture_output=True, text=True)
    if done.returncode != 0 or not os.path.exists(res):
        tail = (done.stderr or done.stdout).strip().splitlines()[-3:]
        return {"case": name, "code": "pysph", "start": start, "completed": False, "rho": None, "u": None, "p": None,
                "message": " / ".join(tail), "card": card("cpu")}
    r = json.load(open(res))
    return {"case": name, "code": "pysph", "start": start, "t_start": float(setup["t_start"]), "N": r["N"],
            "completed": True, "rho": r["rho"], "u": r["u"], "p": r["p"], "card": card("cpu")}


def table(cases):
    by = {}
    for c in cases:
        by.setdefault(c["case"], {})[(c["code"], c["start"])] = c
    fmt = (lambda c: "failed" if not c or not c["completed"] else f"{c['rho']:.2e} / {c['u']:.2e} / {c['p']:.2e}")
    lines = ["| case | default start | warpsph default: L1 rho / u / p | warpsph sharp | PySPH MAGMA2, same set-up | "
             "default no worse than sharp | and than PySPH |", "|---|---|---|---|---|---|---|"]
    worse_sharp, worse_peer = [], []
    for name in [n for n in CASES if n in by]:
        d = by[name]
        a, s = d.get(("warpsph", "default")), d.get(("warpsph", "sharp"))
        p = d.get(("pysph", "default"))
        start = "sharp" if a and not a["t_start"] else (f"exact at t = {a['t_start']:.3g}" if a else "")

        def ok(ref):
            if not (a and ref and a["completed"] and ref["completed"]):
                return ""
            return "yes" if all(a[q] <= ref[q] * (1 + 1e-9) for q in ("rho", "u", "p")) else \
                "no: " + ", ".join(q for q in ("rho", "u", "p") if a[q] > ref[q] * (1 + 1e-9))
        lines.append(f"| {name} ({CASES[name][5]}) | {start} | {fmt(a)} | {fmt(s)} | {fmt(p) if p else ''} | "
                     f"{ok(s)} | {ok(p)} |")
        if ok(s).startswith("no"):
            worse_sharp.append(name)
        if ok(p).startswith("no"):
            worse_peer.append(name)
    lines += ["", f"Default worse than the sharp start: {', '.join(worse_sharp) or 'none'}. "
              f"Default worse than PySPH's MAGMA2 on the same set-up: {', '.join(worse_peer) or 'none'}."]
    return "\n".join(lines)


def main(argv=None):
    def args(r):
        r.add_argument("--cases", default=",".join(CASES))
        r.add_argument("--nx", type=int, default=400)
        r.add_argument("--pysph", default=None, help="python of a PySPH 1.0b2 venv: run its MAGMA2 on the same set-up")

    a = study_args(__doc__, "riemann_startup", args, argv)
    if a.cmd == "run":
        os.makedirs(a.out, exist_ok=True)
        for name in a.cases.split(","):
            if name not in CASES:
                raise SystemExit(f"unknown case {name!r}; cases: {', '.join(CASES)}")
            for start in ("default", "sharp"):
                c, setup = run_ours(name, a.nx, a.device, start)
                append_case(a.out, c)
                print(json.dumps({k: c[k] for k in ("case", "code", "start", "t_start", "rho", "u", "p", "wall")}),
                      flush=True)
                if a.pysph and start == "default":
                    c = run_peer(a.pysph, name, start, setup, a.out)
                    append_case(a.out, c)
                    print(json.dumps({k: c.get(k) for k in ("case", "code", "start", "rho", "u", "p", "message")}),
                          flush=True)
        return 0
    cases = load_cases(a.dir)
    text = table(cases)
    print(text)
    if a.record:
        record_study("riemann_startup", "The shock tube's start-up on many Riemann problems "
                     "(benchmarks/riemann_startup.py)",
                     "python -m benchmarks.riemann_startup run --pysph ../pysph-venv/bin/python", cases, text,
                     note=" (nx = 400, 1D, L1 over [0.1, 0.9]; PySPH 1.0b2 MAGMA2 through benchmarks/peers/pysph_run.py)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
