"""Speed of the renderer's kernel interpolation (warpsph.interp): a jittered 2D lattice of N particles onto an
NX x NX pixel grid, Shepard-normalised, as `warpsph render` does.

  python -m benchmarks.render_speed [--n 1000] [--pixels 1000] [--device cpu|cuda] [--record]

Prints the wall time of the whole call (cell sort, gather, copy back) after one warm-up call (kernel
compile), best of three, and on CUDA the device's kernel time alone in that call (Warp's activity timing:
the cell sort's and the gather's kernels, not the copies).
"""
import argparse
import sys
import time

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1000, help="particles per side (N = n^2)")
    ap.add_argument("--pixels", type=int, default=1000)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--record", action="store_true")
    a = ap.parse_args(argv)
    import warpsph
    warpsph.init_warp()
    from benchmarks.common import card, results_file, header, replace_section
    from warpsph.interp import interpolate
    rng = np.random.default_rng(0)
    dx = 1.0 / a.n
    g = (np.arange(a.n) + 0.5) * dx
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x += 0.2 * dx * rng.uniform(-1, 1, x.shape)
    h = np.full(len(x), 1.2 * dx)
    vol = np.full(len(x), dx * dx)
    f = np.sin(6.0 * x[:, 0]) * np.cos(4.0 * x[:, 1])
    p = (np.arange(a.pixels) + 0.5) / a.pixels
    P = np.stack(np.meshgrid(p, p, indexing="ij"), -1).reshape(-1, 2)
    interpolate(x, h, vol, f, P[:10], device=a.device)  # compile
    import warp as wp
    cuda = wp.get_device(a.device).is_cuda
    best, kern = np.inf, np.inf
    for _ in range(3):
        if cuda:
            wp.timing_begin(cuda_filter=wp.TIMING_KERNEL | wp.TIMING_KERNEL_BUILTIN)
        t0 = time.perf_counter()
        v, _ = interpolate(x, h, vol, f, P, device=a.device)
        best = min(best, time.perf_counter() - t0)
        if cuda:
            kern = min(kern, sum(r.elapsed for r in wp.timing_end()) / 1e3)
    w = max(1, a.pixels // 20)  # the interior: 5 % of the picture off each edge
    err = float(np.nanmax(np.abs(v - np.sin(6.0 * P[:, 0]) * np.cos(4.0 * P[:, 1])).reshape(a.pixels, a.pixels)[w:-w, w:-w]))
    ks = f"{kern:.4f}" if cuda else "—"
    line = f"| {len(x)} | {a.pixels} x {a.pixels} | {a.device} | {best:.2f} | {ks} | {err:.1e} |"
    print(f"N = {len(x)}, {a.pixels}^2 pixels, {a.device}: {best:.2f} s (best of 3), kernel time {ks} s, "
          f"max error inside {err:.1e}")
    if a.record:
        replace_section(results_file("render_speed"), f"render_speed:{a.device.split(':')[0]}",
                        f"### Renderer interpolation speed ({a.device})\n\n`python -m benchmarks.render_speed --device "
                        f"{a.device}`; {header(a.device)}\n\n| particles | pixels | device | wall [s], whole call | "
                        f"kernel time [s] | max error of a smooth field, interior |\n|---|---|---|---|---|---|\n{line}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
