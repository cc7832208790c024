"""Fingerprints of every shipped scene at a small size: a before/after check for changes that must not change
the arithmetic (a refactor, a new layout of the code).

  python -m benchmarks.fingerprint run [--out FILE] [--cases a,b,...] [--device cpu|cuda]
  python -m benchmarks.fingerprint compare BEFORE AFTER

`run` runs each case of CASES (the scenes of `scenes/` at small sizes and their default integrator, about
60-300 steps each on the CPU) to its t_end through warpsph.run.run_scene, loads the last snapshot and writes,
per case, the step count, the particle count and a SHA-256 digest of every stored field (in the stored order,
and again sorted by particle id), into one JSON file (default benchmarks/out/fingerprint.json).
`compare` lists the cases and fields whose digests differ, and exits 1 if any do: two trees whose arithmetic
is the same give identical files, bit for bit.
"""
import argparse
import hashlib
import json
import os
import sys
import tempfile
import time

import numpy as np

from benchmarks.common import OUT, SCENES

# case name: (scene file, small parameters, t_end); the restart tests run the same list
CASES = {
    "shock_tube": ("shock_tube.py", {"nx": 200}, 0.2),
    "wall_shock": ("wall_shock.py", {"nx": 100}, 0.2),
    "blast": ("blast.py", {"nx": 200}, 0.01),
    "sedov": ("sedov.py", {"n": 24}, 0.02),
    "noh": ("noh.py", {"n": 24}, 0.1),
    "compression_corner": ("compression_corner.py", {"dx": 0.05}, 0.2),
    "corner_adapt": ("compression_corner.py", {"dx": 0.05, "adapt": True}, 0.2),
    "biconvex_airfoil": ("biconvex_airfoil.py", {"dx": 0.05}, 0.15),
    "cylinder": ("cylinder.py", {"dx": 0.05}, 0.2),
    "cylinder_adapt": ("cylinder.py", {"dx": 0.05, "adapt": True}, 0.2),
    "sphere3d": ("sphere3d.py", {"dx": 0.05}, 0.04),
    "double_mach": ("double_mach.py", {"ny": 20}, 0.03),
    "dmr_shock_adapt": ("double_mach.py", {"ny": 20, "adapt": True, "adapt_shock": True}, 0.03),
}


def digest(a):
    a = np.ascontiguousarray(a)
    return hashlib.sha256(a.dtype.str.encode() + repr(a.shape).encode() + a.tobytes()).hexdigest()[:16]


def fingerprint(name, device="cpu"):
    from warpsph import io
    from warpsph.run import build_scene, run_scene

    path, params, t_end = CASES[name]
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s = run_scene(build_scene(os.path.join(SCENES, path), dict(params, t_end=t_end)), tmp, device=device,
                      progress=False)
        wall = time.perf_counter() - t0
        last = sorted(f for f in os.listdir(tmp) if f.endswith(".h5"))[-1]
        d = io.load(os.path.join(tmp, last))
    order = np.argsort(d["id"], kind="stable")
    fields = {k: v for k, v in d.items() if isinstance(v, np.ndarray) and v.ndim >= 1 and len(v) == len(d["id"])}
    return {"steps": int(s.step_count), "n": int(len(d["id"])), "wall": round(wall, 2),
            "stored": {k: digest(v) for k, v in sorted(fields.items())},
            "by_id": {k: digest(v[order]) for k, v in sorted(fields.items())},
            "attrs": {k: (v if isinstance(v, (int, float, str, bool)) else str(v))
                      for k, v in sorted(d["attrs"].items()) if k in ("t", "step", "fallback", "next_id")}}


def compare(a, b):
    diff = []
    for name in sorted(set(a) | set(b)):
        if name not in a or name not in b:
            diff.append(f"{name}: only in {'after' if name not in a else 'before'}")
            continue
        x, y = a[name], b[name]
        for k in ("steps", "n"):
            if x[k] != y[k]:
                diff.append(f"{name}: {k} {x[k]} -> {y[k]}")
        for k in sorted(set(x["stored"]) | set(y["stored"])):
            if x["stored"].get(k) != y["stored"].get(k):
                same_by_id = x["by_id"].get(k) == y["by_id"].get(k)
                diff.append(f"{name}: field {k} differs" + (" (order only)" if same_by_id else ""))
        if x["attrs"] != y["attrs"]:
            diff.append(f"{name}: attrs {x['attrs']} -> {y['attrs']}")
    return diff


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.fingerprint", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--out", default=os.path.join(OUT, "fingerprint.json"))
    r.add_argument("--cases", default=",".join(CASES))
    r.add_argument("--device", default="cpu")
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        names = [n for n in a.cases.split(",") if n]
        bad = [n for n in names if n not in CASES]
        if bad:
            ap.error(f"unknown case(s) {', '.join(bad)}; the cases are {', '.join(CASES)}")
        out = {}
        for i, n in enumerate(names):
            out[n] = fingerprint(n, a.device)
            print(f"[{i + 1}/{len(names)}] {n}: {out[n]['steps']} steps, {out[n]['n']} particles, "
                  f"{out[n]['wall']:.1f} s", flush=True)
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        with open(a.out, "w") as f:
            json.dump(out, f, indent=1, sort_keys=True)
        print(f"wrote {a.out}")
        return 0
    with open(a.before) as f:
        before = json.load(f)
    with open(a.after) as f:
        after = json.load(f)
    diff = compare(before, after)
    print("\n".join(diff) if diff else f"identical: {len(before)} cases")
    return 1 if diff else 0


if __name__ == "__main__":
    sys.exit(main())
