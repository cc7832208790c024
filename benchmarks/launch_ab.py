"""How the host launches a run's steps, A/B on one machine: the run_costs cases with every launch a plain
`wp.launch` (`plain`), through the library's recorded commands (`recorded`, docs/decisions/recorded-launches.md),
or, the default, with each chunk's step captured once and replayed (`captured`, docs/decisions/step-capture.md).

  python -m benchmarks.launch_ab plain|recorded|captured CASES [costs] [--device cuda|cpu] [--cuda-graphs]

CASES: comma-separated run_costs cases (dmr_adapt, cylinder_adapt, corner, sphere3d), at GPU sizes on CUDA and at
the CPU's on the CPU. Without `costs` each case prints the run's wall time after `initialise`, with no timers, and
a digest of the final state (the modes must agree bit for bit); with `costs`, benchmarks.run_costs' table and
device activity (without capture: its timers need every step launched from Python). Alternate the modes, and
repeat, on one machine."""
import argparse
import os
import sys
import tempfile
import time

import warp as wp

import warpsph.launches as L


def wall_times(cases, device, capture):
    """Each case's run (run_scene, snapshots written) timed after `initialise`, with no timers inside."""
    import warpsph
    import warpsph.run as run
    from warpsph.solver import Solver

    import benchmarks.run_costs as rc
    from benchmarks.common import SCENES, build_scene

    import hashlib

    import numpy as np

    warpsph.init_warp()
    dev = wp.get_device(device)
    for case in cases:
        f, prm, t_end = rc.CASES[case]
        if dev.is_cuda:
            prm, t_end = rc.GPU_CASES[case]
        sc = build_scene(os.path.join(SCENES, f), dict(prm))
        sc.t_end = t_end
        sc.options.capture = capture
        rc.load_modules(sc, dev)
        held, t_init = [], [0.0]
        init = Solver.initialise

        def initialise(self, *a, init=init, **k):
            held.append(self)
            t0 = time.perf_counter()
            r = init(self, *a, **k)
            wp.synchronize_device(dev)
            t_init[0] = time.perf_counter() - t0
            return r

        Solver.initialise = initialise
        try:
            with tempfile.TemporaryDirectory() as out, open(os.devnull, "w") as q:
                t0 = time.perf_counter()
                run.run_scene(sc, out, device=device, progress=False, overwrite=True, stream=q)
                wp.synchronize_device(dev)
                wall = time.perf_counter() - t0 - t_init[0]
        finally:
            Solver.initialise = init
        s = held[-1]
        d = s.particles.to_numpy(("x", "v", "rho", "e"))
        digest = hashlib.sha1(b"".join(np.ascontiguousarray(d[k]).tobytes() for k in sorted(d))).hexdigest()[:12]
        print(f"AB {case}: {s.step_count} steps, {s.particle_count} particles, wall {wall:.3f} s "
              f"({1e3 * wall / s.step_count:.3f} ms a step), state {digest}", flush=True)


def main(argv=None):
    import benchmarks.run_costs as rc
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("plain", "recorded", "captured"))
    ap.add_argument("cases")
    ap.add_argument("costs", nargs="?", choices=("costs",))
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--cuda-graphs", action="store_true",
                    help="with `captured`: capture the step on CUDA too (warpsph.driver.CAPTURE_DEVICES), to measure it")
    a = ap.parse_args(argv)
    cases = [c for c in a.cases.split(",") if c]
    bad = [c for c in cases if c not in rc.CASES]
    if bad or not cases:
        print(f"launch_ab: error: unknown case(s) {', '.join(bad) or '(none)'}; choose from {', '.join(rc.CASES)}",
              file=sys.stderr)
        return 2
    if a.device.startswith("cuda") and not wp.is_cuda_available():
        print("launch_ab: error: no CUDA device (--device cpu runs the CPU's sizes)", file=sys.stderr)
        return 2
    if a.mode == "plain":
        L._keys = lambda inputs: None  # nothing recorded: every launch a plain wp.launch
    if a.cuda_graphs:
        import warpsph.driver as driver
        driver.CAPTURE_DEVICES = tuple(driver.CAPTURE_DEVICES) + ("cuda",)
    print(f"AB mode {a.mode}", flush=True)
    if a.costs:
        size = ["--size", "gpu", "--kernels", "6"] if a.device.startswith("cuda") else []
        return rc.main(["--device", a.device] + size + ["--cases", ",".join(cases)])
    wall_times(cases, a.device, a.mode == "captured")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
