"""Throughput: the full MI1 step on large particle sets (meant for CUDA).

  python -m benchmarks.throughput [--device cuda] [--dims 2,3] [--sizes 1e5,1e6,4e6] [--precisions float32,float64]
                                  [--steps 20] [--repeats 3] [--graph] [--fast-math 0,1] [--integrators auto,rk2] [--adapt 0,1]
                                  [--list-reuse 0,1] [--force-passes auto,packed] [--kernels K]
                                  [--record]

A periodic box of gas at rest plus a weak random velocity field (every stage does its full work;
nothing is skipped for a quiet state). For each case: particle-steps per second (one particle
advanced by one whole step, every stage included, output excluded; rk2 evaluates twice a step, the
kdk leapfrog once; the median of `--repeats` timed blocks of `--steps` steps, with the slowest and fastest
block beside it), time per stage (from a
separately synchronised pass), device bytes per particle, and the achieved fraction of a floor:
the bytes each pass must read and write once (particle data of the particle itself plus
one read of each neighbour's fields, assuming perfect caching of neighbour rows) over the
measured device-to-device copy bandwidth. `--kernels K` times one more block of steps with Warp's activity
timing (CUDA) and prints the K kernels with the most device time (benchmarks/run_costs.py's table).
"""
import argparse
import sys
import time

import numpy as np
import warp as wp

from benchmarks.common import header, results_file, replace_section
from warpsph import stages
from warpsph.driver import checkpoint
from warpsph.estimate import device_bytes
from warpsph.scene import Scene, SolverOptions
from warpsph.solver import Solver


def box_scene(dim, N, precision, prune=False, fast_math=False, integrator="auto", adapt=False, reuse=False,
              force_pass="auto"):
    n = int(round(N ** (1.0 / dim)))
    dx = 1.0 / n
    axes = [(np.arange(n, dtype=np.float64) + 0.5) * dx for _ in range(dim)]
    x = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, dim)
    rng = np.random.default_rng(0)
    x += 0.1 * dx * rng.uniform(-1, 1, x.shape)
    x %= 1.0
    M = len(x)
    v = 0.05 * rng.standard_normal((M, dim))
    # adapt: the arrays and headroom of an adaptive run (volume adaptivity at the box's spacing: nothing
    # splits or merges, and the timed steps are the plain steps between adaptivity passes)
    opts = SolverOptions(precision=precision, prune=prune, fast_math=fast_math, integrator=integrator, adapt=adapt,
                         adapt_shock=False, list_reuse=reuse, force_pass=force_pass)
    return Scene(name="box", dim=dim, domain=tuple((0.0, 1.0) for _ in range(dim)), periodic=(True,) * dim,
                 gamma=1.4, t_end=1e9, particles={"x": x, "v": v, "m": np.full(M, dx ** dim), "e": np.full(M, 2.5),
                                                  "rho": np.ones(M)}, options=opts)


def copy_bandwidth(device, nbytes=1 << 30):
    a = wp.empty(nbytes // 4, dtype=wp.float32, device=device)
    b = wp.empty_like(a)
    wp.copy(b, a)
    wp.synchronize_device(device)
    t0 = time.perf_counter()
    reps = 10
    for _ in range(reps):
        wp.copy(b, a)
    wp.synchronize_device(device)
    return 2.0 * nbytes * reps / (time.perf_counter() - t0)


def floor_bytes(s):
    """Bytes one step must move at least: per evaluation, each neighbour pass reads its own row
    and the neighbour-list entries (4 B each), and each particle's fields once."""
    dim = s.dim
    f = 4 if s.opts.precision == "float32" else 8
    K = float(np.mean(s.nb.count.numpy()[: s.particles.n]))
    nh = dim * (dim + 1) // 2  # C and the Hessians are stored packed (symmetric)
    row = {"density": (dim + 3) * f, "gradients": (3 * dim + 5) * f + (dim * dim + nh + dim) * f,
           "forces": (2 * dim + 8) * f + (dim * dim + nh * (dim + 2) + dim) * f}
    per_eval = sum(row.values()) + 3 * K * 4  # three list traversals
    grid = 6 * 4 + K * 4  # keys, sort, ranges, list writes
    if s.kdk:
        return per_eval + grid + 5 * (2 * dim + 1) * f  # one evaluation plus the drift and kick
    return 2 * (per_eval + grid) + 6 * (2 * dim + 1) * f  # two evaluations plus RK bookkeeping


def stage_times(s, reps=3):
    """Per-stage wall time with a synchronisation after each stage (a separate, slower pass)."""
    dev = s.device
    p = s.particles
    t = {}

    def timed(name, fn):
        wp.synchronize_device(dev)
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        wp.synchronize_device(dev)
        t[name] = (time.perf_counter() - t0) / reps

    timed("neighbours (sort + lists)", lambda: s.nb.update(p.x, p.h, p.n))
    timed("sort only", lambda: s.nb.sort(p.x, p.h, p.n))
    timed("density (all Newton passes)", lambda: s._density())
    if s.opts.prune:
        timed("prune", lambda: s.nb.prune(p.x, p.h, p.n))
    ev = stages.Eval(want_dt=True, switch=False, rebuild=False, init_switch=False)
    timed("gradients (+hessian fit)", lambda: stages.gradients(s, ev))
    timed("forces", lambda: stages.forces(s, ev))
    return t


def run(dim, N, precision, device, steps, graph, prune=False, fast_math=False, integrator="auto", adapt=False,
        repeats=1, kernels=0, reuse=False, force_pass="auto"):
    sc = box_scene(dim, N, precision, prune, fast_math, integrator, adapt, reuse, force_pass)
    s = Solver(sc, device=device)
    s.initialise()
    c = s.clock.numpy()
    c[2] = 1e9
    s.clock.assign(c)
    for _ in range(3):
        s.step()
    checkpoint(s)  # what advance_to holds on the device while a chunk runs (counted in the memory)
    wp.synchronize_device(s.device)
    b0 = s.nb.builds.numpy().copy()
    captured = None
    if graph and s.device.is_cuda:
        try:
            with wp.ScopedCapture(device=s.device) as cap:
                for _ in range(steps):
                    s.step()
            captured = cap.graph
            wp.capture_launch(captured)
            wp.synchronize_device(s.device)
        except Exception as exc:  # capture is an optimisation; report and carry on without it
            print(f"  graph capture failed ({type(exc).__name__}: {exc}); timing plain launches")
            captured = None
    walls = []
    for _ in range(max(1, repeats)):  # the median of `repeats` blocks of `steps` steps: one slow block is noise
        t0 = time.perf_counter()
        if captured is not None:
            wp.capture_launch(captured)
        else:
            for _ in range(steps):
                s.step()
        wp.synchronize_device(s.device)
        walls.append(time.perf_counter() - t0)
    wall = float(np.median(walls))
    if kernels and s.device.is_cuda:
        from benchmarks.run_costs import activity_table
        wp.timing_begin(cuda_filter=wp.TIMING_ALL)
        t0 = time.perf_counter()
        for _ in range(steps):
            s.step()
        wp.synchronize_device(s.device)
        print(f"dim {dim} {precision} N {s.particles.n}: device activity over {steps} steps\n"
              + activity_table(wp.timing_end(), time.perf_counter() - t0, kernels), flush=True)
    s.sync(None)
    built = (s.nb.builds.numpy() - b0).tolist()
    n = s.particles.n
    rate = n * steps / wall
    st = stage_times(s)
    return {"N": n, "rate": rate, "wall": wall, "spread": (n * steps / max(walls), n * steps / min(walls)), "stages": st, "bytes_pp": device_bytes(s) / n,
            "floor_pp": floor_bytes(s), "force_pass": s.force_pass, "graph": captured is not None, "built": built, "K": float(np.mean(s.nb.count.numpy()[:n]))}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--dims", default="2,3")
    ap.add_argument("--sizes", default="1e5,1e6,4e6")
    ap.add_argument("--precisions", default="float32,float64")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3,
                    help="time this many blocks of --steps steps and report the median block (and the spread)")
    ap.add_argument("--graph", action="store_true")
    ap.add_argument("--record", action="store_true")
    ap.add_argument("--prune", default="0", help="0, 1 or 0,1: lists cut to the kernel support after density")
    ap.add_argument("--fast-math", default="0", help="0, 1 or 0,1: approximate float32 math in the pair passes")
    ap.add_argument("--integrators", default="auto",
                    help="auto (the default: the leapfrog, TVD-RK2 after a failed chunk), kdk, rk2 or a list "
                         "(evaluations per step: kdk and auto 1, rk2 2)")
    ap.add_argument("--adapt", default="0", help="0, 1 or 0,1: with an adaptive run's arrays and headroom")
    ap.add_argument("--list-reuse", default="0", help="0, 1 or 0,1: the solver option list_reuse (lists kept while "
                                                      "they hold every pair)")
    ap.add_argument("--force-passes", default="auto",
                    help="the solver option force_pass, or a list: auto (the backend's default: half on the CPU, "
                         "gather on CUDA), half, gather, packed (the gather from packed neighbour records)")
    ap.add_argument("--kernels", type=int, default=0, metavar="K",
                    help="CUDA: print the K kernels with the most device time over one more block of steps")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.quiet_warp()
    wp.init()
    bw = copy_bandwidth(a.device) if wp.get_device(a.device).is_cuda else float("nan")
    print(f"{header(a.device)}; measured copy bandwidth {bw / 1e9:.0f} GB/s")
    lines = [f"### Throughput ({a.device})", "", f"{header(a.device)}; measured device copy bandwidth "
             f"{bw / 1e9:.0f} GB/s", "",
             "| dim | precision | N | integrator | force pass | adaptive arrays | prune | fast math | kept lists "
             "(built / evaluations) | mean neighbours | particle-steps/s | "
             "slowest-fastest block | step [ms] | graph | "
             "device bytes/particle | floor bytes/particle-step | achieved fraction of floor | "
             "neighbours (sort + lists) / sort alone / density / [prune] / gradients / forces [ms] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for dim in [int(d) for d in a.dims.split(",")]:
        for prec in a.precisions.split(","):
            variants = [(int(float(x)), int(q), int(fm), ig, int(ad), int(ru), fp) for x in a.sizes.split(",")
                        for q in a.prune.split(",") for fm in a.fast_math.split(",") for ig in a.integrators.split(",")
                        for ad in a.adapt.split(",") for ru in a.list_reuse.split(",")
                        for fp in a.force_passes.split(",")]
            for N, pr, fm, ig, ad, ru, fp in variants:
                if ru and pr:
                    continue
                if fm and prec != "float32":
                    continue
                try:
                    r = run(dim, N, prec, a.device, a.steps, a.graph, bool(pr), bool(fm), ig, bool(ad), a.repeats,
                            a.kernels, bool(ru), fp)
                except Exception as exc:
                    print(f"dim {dim} {prec} N {N}: failed: {type(exc).__name__}: {exc}")
                    continue
                step_ms = r["N"] / r["rate"] * 1e3
                floor_t = r["floor_pp"] * r["N"] / bw
                frac = floor_t / (step_ms / 1e3)
                st = " / ".join(f"{v * 1e3:.2f}" for v in r["stages"].values())
                print(f"dim {dim} {prec} N {r['N']} {ig} {fp} adapt {ad} prune {pr} fast_math {fm}: {r['rate']:.3e} particle-steps/s, {step_ms:.2f} ms/step, "
                      f"graph {r['graph']}, {r['bytes_pp']:.0f} B/particle, K {r['K']:.1f}, floor fraction "
                      f"{frac:.3f}, stages [ms] {st}")
                kept = f"{r['built'][0]} / {r['built'][1]}" if ru else "no"
                lines.append(f"| {dim} | {prec} | {r['N']} | {ig} | {r['force_pass']} | {'yes' if ad else 'no'} | {'yes' if pr else 'no'} | {'yes' if fm else 'no'} | {kept} | {r['K']:.1f} | {r['rate']:.3e} | "
                             f"{r['spread'][0]:.2e}-{r['spread'][1]:.2e} | {step_ms:.2f} | "
                             f"{'yes' if r['graph'] else 'no'} | {r['bytes_pp']:.0f} | {r['floor_pp']:.0f} | "
                             f"{frac:.3f} | {st} |")
    if a.record:
        replace_section(results_file("throughput"), f"throughput:{a.device.split(':')[0]}", "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
