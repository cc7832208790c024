"""Neighbour lists kept over several evaluations (the solver option `list_reuse`): what they save in whole runs.

  python -m benchmarks.list_reuse [--cases sedov,dmr_adapt,sphere3d,cylinder_adapt,corner] [--device cpu]
                                  [--size small|gpu] [--skins 1.15,1.3] [--rounds 2] [--record]

Each case (`benchmarks.run_costs`' cases at its sizes, and a Sedov blast in a periodic box) runs to its t_end from
the Python API (`Solver.advance_to`: the scene's options, the default integrator, no snapshots), first with the
lists built every evaluation (skin 1.15, the default), then with `list_reuse` at each skin of `--skins`, in
`--rounds` alternated rounds after one untimed run (the table gives each variant's shortest wall time). A kept
list is rebuilt once any particle's h comes within 5 % of the largest h it still holds (kernels/grid_reuse.py),
and at every chunk's start (warpsph.driver). The table gives the wall time after `initialise`, the steps, the
lists built per evaluation (the search's own counters) and how far the answer moved: the largest difference in
rho over the particles both runs hold at the end (by id), relative to the largest rho. Every kernel module is
loaded before the timed runs.
"""
import argparse
import os
import sys
import time

import numpy as np
import warp as wp

from benchmarks.common import SCENES, build_scene, header, replace_section, results_file
from benchmarks.run_costs import CASES as RUN_CASES, GPU_CASES, load_modules

CASES = dict(RUN_CASES, sedov=("sedov.py", {"n": 60}, 0.05))
GPU_SIZES = dict(GPU_CASES, sedov=({"n": 700}, 0.02))


def run_case(case, device, size, reuse, skin):
    """One run; returns (wall s after initialise, steps, builds, evaluations, {id: rho} at the end)."""
    from warpsph.solver import Solver
    f, prm, t_end = CASES[case]
    if size == "gpu":
        prm, t_end = GPU_SIZES[case]
    sc = build_scene(os.path.join(SCENES, f), dict(prm))
    sc.options.update(list_reuse=reuse, skin=skin)
    dev = wp.get_device(device)
    load_modules(sc, dev)
    s = Solver(sc, device=device)
    s.initialise()
    wp.synchronize_device(dev)
    b0 = s.nb.builds.numpy().copy()
    t0 = time.perf_counter()
    s.advance_to(t_end)
    wp.synchronize_device(dev)
    wall = time.perf_counter() - t0
    builds, evals = (s.nb.builds.numpy() - b0).tolist()
    n = s.particles.n
    ids = s.particles.id.numpy()[:n]
    rho = s.particles.rho.numpy()[:n].astype(np.float64)
    return wall, int(s.step_count), builds, evals, dict(zip(ids.tolist(), rho.tolist()))


def distance(ref, got):
    common = sorted(set(ref) & set(got))
    a = np.array([ref[i] for i in common])
    b = np.array([got[i] for i in common])
    d = float(np.max(np.abs(a - b)) / np.max(np.abs(a))) if common else float("nan")
    return d, len(ref) - len(common), len(got) - len(common)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="sedov,dmr_adapt,sphere3d,cylinder_adapt,corner")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--size", choices=("small", "gpu"), default="small")
    ap.add_argument("--skins", default="1.15,1.3")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.init_warp()
    skins = [float(k) for k in a.skins.split(",")]
    variants = [(False, 1.15)] + [(True, k) for k in skins]
    dev = wp.get_device(a.device)
    kind = "cuda" if dev.is_cuda else "cpu"
    cmd = (f"python -m benchmarks.list_reuse --cases {a.cases} --device {a.device} --size {a.size} "
           f"--skins {a.skins} --rounds {a.rounds} --record")
    lines = [f"### Kept neighbour lists in whole runs ({kind}, {a.size} sizes, the scenes' defaults)", "",
             header(a.device), "", f"Command: `{cmd}`", "",
             "| case | particles | lists | skin | steps | lists built / evaluations | wall s | against rebuilt "
             "lists | rho's largest difference (particles only in one run) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for case in a.cases.split(","):
        run_case(case, a.device, a.size, *variants[0])  # untimed: the device's warm-up (allocations, first loads)
        best = {}
        for _ in range(a.rounds):
            for v in variants:
                r = run_case(case, a.device, a.size, *v)
                if v not in best or r[0] < best[v][0]:
                    best[v] = r
        ref = best[variants[0]]
        for v in variants:
            wall, steps, builds, evals, rho = best[v]
            d, only_ref, only_got = distance(ref[4], rho)
            moved = "" if v == variants[0] else (f"{d:.1e}" + (f" ({only_ref} / {only_got})" if only_ref or only_got
                                                               else ""))
            built = f"{builds} / {evals}" if v[0] else "every one"
            row = (f"| {case} | {len(rho)} | {'kept' if v[0] else 'rebuilt'} | {v[1]:g} | {steps} | {built}"
                   f" | {wall:.2f} | {100 * (wall / ref[0] - 1):+.1f} % | {moved} |")
            print(row, flush=True)
            lines.append(row)
    text = "\n".join(lines)
    print(text)
    if a.record:
        replace_section(results_file("list_reuse"), f"list_reuse:{kind}-{a.size}", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
