"""Where a whole run's wall time goes: the steps' evaluations, and what a run does besides them.

  python -m benchmarks.run_costs [--cases dmr_adapt,sphere3d,cylinder_adapt,corner] [--device cpu] [--size gpu]
                                 [--kernels 20] [--record]

Each case runs as a user runs it (`warpsph.run.run_scene`: snapshots written, the default integrator `auto` with
its kept states), with wall-clock timers around the parts of a run: the evaluations inside the steps, the
re-evaluations a chunk pass makes necessary (particles made, moved or removed: the leapfrog evaluates afresh before
its next step), each feature's pass between chunks (adaptivity: split and merge with its lists; open: inflow and
outflow; driven: the refilled layers), the snapshots, the device checkpoint before every chunk and the host copies
the `auto` integrator keeps. The steps are launched from Python one by one (`capture` off: a captured step's
replays would run past the timers; docs/decisions/step-capture.md measures what capture saves). "rest" is the step's other kernels (drift, kick, health check, wall projection, the
after-step stages such as shifting), reorders and the driver's host reads. The time set-up and the first
evaluation (`initialise`) take is not counted. On the CPU backend every launch is synchronous, so a timer holds
the kernels it launched; on CUDA the timers synchronise the device, which the run itself does not. Every kernel module the case may use is compiled and loaded
before the run (a first use inside a pass would count its compilation there).

`--size gpu` runs the same cases at sizes a GPU is made for (about 1e5 to 1e6 particles). `--kernels K` also
records every device activity (Warp's `wp.timing_begin`: kernels, copies, fills) and prints the K kernels with the
most device time, and the device's busy time (CUDA only) against the wall: on CUDA the difference is the host's launch and
synchronisation overhead.

Issue 26 asks for the passes (inlet, outlet, adaptivity) under 10 % of the step in the DMR and the sphere, and for
the output and the fallback's host copies under 5 % of a run's wall time.
"""
import argparse
import os
import sys
import tempfile
import time

import warp as wp

from benchmarks.common import SCENES, build_scene, header, replace_section, results_file

# case: (scene file, parameters, t_end)
CASES = {
    "dmr_adapt": ("double_mach.py", {"ny": 40, "adapt": True, "adapt_shock": True}, 0.05),
    "sphere3d": ("sphere3d.py", {"dx": 0.04}, 0.08),
    "cylinder_adapt": ("cylinder.py", {"dx": 0.04, "adapt": True}, 0.3),
    "corner": ("compression_corner.py", {"dx": 0.025}, 0.3),
}

# the same cases at a GPU's size: (parameters, t_end)
GPU_CASES = {
    "dmr_adapt": ({"ny": 280, "adapt": True, "adapt_shock": True}, 0.02),
    "sphere3d": ({"dx": 0.012}, 0.03),
    "cylinder_adapt": ({"dx": 0.008, "adapt": True}, 0.1),
    "corner": ({"dx": 0.004}, 0.1),
}

PARTS = ("step evaluations", "re-evaluations after passes", "adaptivity pass", "open pass", "driven pass",
         "snapshots", "checkpoints", "kept states", "rest")


def load_modules(sc, dev):
    """Build and load every kernel module the case may launch, before the timers: a module is compiled where it
    is first used, and the split and merge kernels are first used inside the first adaptivity pass (on a fresh
    CUDA machine their compilation took 2.5 s of that pass's timer)."""
    from warpsph.build import all_modules
    o = sc.options
    dtype = wp.float32 if o.precision == "float32" else wp.float64
    for mod in all_modules(dims=(sc.dim,), dtypes=(dtype,), kernels=(o.kernel,), orders=(o.reconstruction,),
                           fast_math=bool(getattr(o, "fast_math", False)), packed=o.force_pass == "packed").values():
        mod.load(dev)


def timed_run(case, device, size="small", kernels=False):
    """Run one case through run_scene with timers; returns the wall time of each part (seconds), the run's
    counts, and with `kernels` the device activities Warp recorded (a list of wp.TimingResult; else None)."""
    import warpsph.driver as driver
    import warpsph.integrators as integrators
    import warpsph.run as run
    from warpsph.features.adaptivity import AdaptFeature
    from warpsph.features.driven import DrivenFeature
    from warpsph.features.open import OpenFeature

    f, prm, t_end = CASES[case]
    if size == "gpu":
        prm, t_end = GPU_CASES[case]
    sc = build_scene(os.path.join(SCENES, f), dict(prm))
    sc.t_end = t_end
    sc.options.capture = False  # the timers need every step's evaluation launched from Python
    dev = wp.get_device(device)
    load_modules(sc, dev)
    t = dict.fromkeys(PARTS, 0.0)
    counts = {"evaluations": 0, "re-evaluations": 0}

    def sync():
        if dev.is_cuda:
            wp.synchronize_device(dev)

    def wrap(obj, name, part, classify=None):
        orig = getattr(obj, name)

        def timer(*a, **k):
            sync()
            t0 = time.perf_counter()
            try:
                return orig(*a, **k)
            finally:
                sync()
                key = classify(a, k) if classify else part
                t[key] += time.perf_counter() - t0

        setattr(obj, name, timer)
        return orig

    def kind(a, k):
        # the leapfrog's fresh evaluation of a stale state is evaluate(s, want_dt=True, switch=False); a step's
        # own is want_dt=2 (the leapfrog) or the TVD-RK2 stages'
        stale = k.get("want_dt") is True and k.get("switch") is False
        counts["re-evaluations" if stale else "evaluations"] += 1
        return "re-evaluations after passes" if stale else "step evaluations"

    saved = [(integrators, "evaluate", wrap(integrators, "evaluate", None, kind)),
             (driver, "checkpoint", wrap(driver, "checkpoint", "checkpoints")),
             (driver, "safe_point", wrap(driver, "safe_point", "kept states")),
             (run, "_write", wrap(run, "_write", "snapshots")),
             (AdaptFeature, "run", wrap(AdaptFeature, "run", "adaptivity pass")),
             (OpenFeature, "chunk_pass", wrap(OpenFeature, "chunk_pass", "open pass")),
             (DrivenFeature, "refill", wrap(DrivenFeature, "refill", "driven pass"))]
    from warpsph.solver import Solver
    init = Solver.initialise
    t_init = [0.0]
    held = []

    record = kernels and dev.is_cuda

    def initialise(self, *a, **k):
        held.append(self)
        t0 = time.perf_counter()
        try:
            done = init(self, *a, **k)
        finally:
            t_init[0] += time.perf_counter() - t0
            for key in t:  # the first evaluation belongs to the set-up
                t[key] = 0.0
            counts.update(evaluations=0)
        if record:
            wp.timing_begin(cuda_filter=wp.TIMING_ALL)  # the set-up is not counted
        return done

    Solver.initialise = initialise
    activity = None
    try:
        with tempfile.TemporaryDirectory() as out, open(os.devnull, "w") as quiet:
            t0 = time.perf_counter()
            run.run_scene(sc, out, device=device, progress=False, overwrite=True, stream=quiet)
            wall = time.perf_counter() - t0 - t_init[0]
            if record:
                activity = wp.timing_end()
        solver = held[-1]
    finally:
        Solver.initialise = init
        for obj, name, orig in saved:
            setattr(obj, name, orig)
    t["rest"] = max(0.0, wall - sum(t[k] for k in PARTS if k != "rest"))
    return t, wall, solver, counts, activity


def activity_table(activity, wall, top):
    """The device activities of a run, summed by name: the `top` kernels by device time, then the copies and
    fills, and the device's busy time against the wall (Warp reports milliseconds)."""
    by = {}
    for r in activity:
        kind = ("kernel" if r.filter & (wp.TIMING_KERNEL | wp.TIMING_KERNEL_BUILTIN) else
                "copy" if r.filter & wp.TIMING_MEMCPY else "fill" if r.filter & wp.TIMING_MEMSET else "graph")
        key = (kind, r.name if kind == "kernel" else kind)
        n, ms = by.get(key, (0, 0.0))
        by[key] = (n + 1, ms + r.elapsed)
    busy = sum(ms for _, ms in by.values()) / 1e3
    rows = sorted(by.items(), key=lambda kv: -kv[1][1])
    kern = [kv for kv in rows if kv[0][0] == "kernel"][:top]
    other = [kv for kv in rows if kv[0][0] != "kernel"]
    lines = [f"device busy {busy:.2f} s of {wall:.2f} s wall ({100 * busy / max(wall, 1e-30):.0f} %), "
             f"{sum(n for n, _ in by.values())} activities", "", "| activity | calls | device s | share of busy |",
             "|---|---|---|---|"]
    for (kind, name), (n, ms) in kern + other:
        lines.append(f"| {name if kind == 'kernel' else kind + ' (all)'} | {n} | {ms / 1e3:.3f} | "
                     f"{100 * ms / 1e3 / max(busy, 1e-30):.1f} % |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--size", choices=("small", "gpu"), default="small",
                    help="small: the CPU's sizes; gpu: 1e5 to 1e6 particles")
    ap.add_argument("--kernels", type=int, default=0, metavar="K",
                    help="also record the device activities and print the K kernels with the most device time")
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.init_warp()
    cases = [c for c in a.cases.split(",") if c]
    bad = [c for c in cases if c not in CASES]
    if bad:
        print(f"run_costs: error: unknown case(s) {', '.join(bad)}; choose from {', '.join(CASES)}", file=sys.stderr)
        return 2
    label = a.device + (", GPU sizes" if a.size == "gpu" else "")
    lines = [f"### Where a run's wall time goes ({label}, the scenes' defaults, snapshots written)", "",
             header(a.device), "",
             "| case | particles at the end | steps | wall s | " + " | ".join(PARTS) + " | passes / step evaluations |",
             "|---|---|---|---|" + "---|" * (len(PARTS) + 1)]
    kernel_tables = []
    for case in cases:
        t, wall, s, counts, activity = timed_run(case, a.device, a.size, a.kernels > 0)
        if activity is not None:
            kernel_tables.append(f"#### {case}: device activity\n\n" + activity_table(activity, wall, a.kernels))
            print(kernel_tables[-1], flush=True)
        passes = t["adaptivity pass"] + t["open pass"] + t["driven pass"] + t["re-evaluations after passes"]
        share = [f"{100 * t[k] / wall:.1f} %" for k in PARTS]
        row = (f"| {case} | {s.particle_count} | {s.step_count} ({counts['re-evaluations']} re-evaluations) | "
               f"{wall:.1f} | " + " | ".join(share) + f" | {100 * passes / max(t['step evaluations'], 1e-30):.0f} % |")
        print(row, flush=True)
        lines.append(row)
    text = "\n\n".join(["\n".join(lines)] + kernel_tables)
    print(text)
    if a.record:
        key = wp.get_device(a.device).alias.split(':')[0] + ("-gpu-sizes" if a.size == "gpu" else "")
        replace_section(results_file("run_costs"), f"run_costs:{key}", text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
