"""Would neighbour lists kept for several steps (a Verlet skin) pay? How long a list stays valid in real runs.

  python -m benchmarks.list_reuse [--cases sedov,sod,cylinder,dmr] [--skins 1.15,1.3,1.5,2.0] [--record]

A list built with search radius skin x 2 max(h_a, h_b) holds every pair a later evaluation needs for as long as
each particle has moved less than (skin - g) x 2 h_build / 2 since the build, g being the largest growth of any h
since then (h <= g h_build; then r_now < 2 max(h) implies r_build < skin 2 max(h_build)). This records, in real
runs of the default integrator, every evaluation's positions and h (by particle id: reorders and the chunk passes'
changes are followed; a split or merge pass, an inflow or an outflow changes the set of ids and counts as a
rebuild; a reorder, every few dozen steps, is not counted, which flatters reuse a little) and finds for each
skin how many evaluations a list would serve. With the cost of the list build and of the pair passes over
longer lists (measured at each skin, lists rebuilt every evaluation), it predicts the step time with reuse;
`docs/decisions/list-reuse.md` keeps the verdict.
"""
import argparse
import json
import sys
import time

import numpy as np
import warp as wp

from benchmarks.common import build_scene, header, replace_section, results_file, SCENES
from warpsph.kernels.common import SUPPORT
from warpsph.solver import Solver

CASES = {
    "sedov": ("sedov.py", {"n": 80}, 0.05),
    "sod": ("shock_tube.py", {"nx": 400}, 0.2),
    "cylinder": ("cylinder.py", {"dx": 0.04}, 0.6),
    "dmr": ("double_mach.py", {"ny": 40}, 0.05),
}


def record_run(case):
    """The fluid's (id, x, h) at every evaluation's list build, and the marks where lists end anyway."""
    f, prm, t_end = CASES[case]
    import os
    sc = build_scene(os.path.join(SCENES, f), dict(prm))
    s = Solver(sc, device="cpu")
    s.initialise()
    frames = []
    build = s.update_lists

    def spy():
        p = s.particles
        n = p.n
        frames.append((p.id.numpy()[:n].copy(), p.x.numpy()[:n].reshape(n, -1).astype(np.float64),
                       p.h.numpy()[:n].astype(np.float64)))
        build()

    s.update_lists = spy
    t0 = time.perf_counter()
    s.advance_to(t_end)
    return frames, time.perf_counter() - t0, int(s.step_count), [float(q) for q in sc.period]


def reuse(frames, skin, period):
    """Evaluations served per list at this skin: a list lasts while the particle set (by id) is the same and
    every particle moved less than (skin - g) h_build since the build (g: the largest h / h_build)."""
    L = np.asarray(period, dtype=np.float64)
    lists, ref = 0, None
    for ids, x, h in frames:
        o = np.argsort(ids)
        ids, x, h = ids[o], x[o], h[o]
        ok = ref is not None and np.array_equal(ids, ref[0])
        if ok:
            d = x - ref[1]
            d = np.where(L > 0, d - L * np.round(d / np.where(L > 0, L, 1.0)), d)
            g = float(np.max(h / ref[2]))
            ok = g < skin and bool(np.all(np.sqrt((d ** 2).sum(1)) <= 0.5 * (skin - g) * SUPPORT * ref[2]))
        if not ok:
            ref = (ids, x, h)
            lists += 1
    return len(frames) / lists


def pass_costs(case, skin, steps=20):
    """Milliseconds per evaluation of the list build and of the three pair passes at this skin (lists rebuilt
    every evaluation), on the case's initial state."""
    import os
    from warpsph import stages
    f, prm, _ = CASES[case]
    sc = build_scene(os.path.join(SCENES, f), dict(prm))
    sc.options.update(skin=skin)
    s = Solver(sc, device="cpu")
    s.initialise()
    ev = stages.Eval(want_dt=True, switch=False, rebuild=True, init_switch=False)
    t = {}
    for st in s.evaluation:
        t0 = time.perf_counter()
        for _ in range(steps):
            st.run(s, ev)
        wp.synchronize_device(s.device)
        t[st.name] = 1e3 * (time.perf_counter() - t0) / steps
    return t


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--skins", default="1.15,1.3,1.5,2.0")
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.init_warp()
    skins = [float(s) for s in a.skins.split(",")]
    lines = ["### How long a neighbour list would stay valid (cpu, float64, default integrator)", "", header("cpu"), "",
             "Evaluations one list would serve at each skin (the present lists: skin 1.15, rebuilt every evaluation), "
             "and the evaluation's time: as now (rebuilt every time) and predicted with reuse (build / served + the "
             "other stages at that skin).", "",
             "| case | evaluations | " + " | ".join(f"served at {k:g}" for k in skins) + " | " +
             " | ".join(f"ms now / with reuse at {k:g}" for k in skins) + " |",
             "|---|---|" + "---|" * (2 * len(skins))]
    for case in a.cases.split(","):
        frames, wall, steps, period = record_run(case)
        served = [reuse(frames, k, period) for k in skins]
        cells = []
        for k, sv in zip(skins, served):
            t = pass_costs(case, k)
            total = sum(t.values())
            lists = t.get("neighbours", 0.0)
            cells.append(f"{total:.1f} / {total - lists + lists / sv:.1f}")
        row = (f"| {case} | {len(frames)} | " + " | ".join(f"{sv:.2f}" for sv in served) + " | " +
               " | ".join(cells) + " |")
        print(row, flush=True)
        print(json.dumps({"case": case, "served": served, "wall": wall, "steps": steps}), flush=True)
        lines.append(row)
    text = "\n".join(lines)
    print(text)
    if a.record:
        replace_section(results_file("list_reuse"), "list_reuse:cpu", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
