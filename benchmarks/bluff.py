"""Impulsive starts of bodies built from the public API, across Mach numbers, uniform and adaptive, with the
library's defaults: does every run reach t_end, and does the default integrator need its fallback?

  python -m benchmarks.bluff run [--bodies circle,square,diamond] [--mach 1.5,2,3,4,6] [--adapt 0,1]
                                 [--size 0.4] [--dx 0.04] [--t-end 1.0] [--device cpu] [--out DIR]
  python -m benchmarks.bluff report DIR [--record]

Each body spans `size` across the stream (circle: the diameter; square: the side, faces normal to the
stream; diamond: a double wedge of chord 2 size and thickness size / 2, its points on the axis; sphere: a
3D icosphere of diameter size, lattice ghosts), set in the stream by warpsph.setup.body_in_stream with its
default domain. A case records whether it completed, the fallbacks of the default integrator, the steps,
the wall time and the smallest e and rho over the fluid at the end.
"""
import sys
import time

import numpy as np

from benchmarks.common import append_case, card, load_cases, record_study, study_args


def make_body(kind, size):
    from warpsph.bodies import Polygon, circle, sphere

    s = float(size)
    if kind == "circle":
        return circle((0.0, 0.0), 0.5 * s, n=256, name="circle")
    if kind == "square":
        return Polygon([(-0.5 * s, -0.5 * s), (0.5 * s, -0.5 * s), (0.5 * s, 0.5 * s), (-0.5 * s, 0.5 * s)], "square")
    if kind == "diamond":
        return Polygon([(-s, 0.0), (0.0, -0.25 * s), (s, 0.0), (0.0, 0.25 * s)], "diamond")
    if kind == "sphere":
        return sphere((0.0, 0.0, 0.0), 0.5 * s, 3, name="sphere")
    raise SystemExit(f"unknown body {kind!r}: circle, square, diamond or sphere")


def run_one(kind, mach, adapt, size, dx, t_end, device):
    import warp as wp

    from warpsph.errors import SimulationFailure
    from warpsph.setup import body_in_stream
    from warpsph.solver import Solver

    sc = body_in_stream(kind, [make_body(kind, size)], mach, dx, t_end=t_end, adapt=bool(adapt))
    s = Solver(sc, device=device)
    t0 = time.perf_counter()
    ok, msg = True, ""
    try:
        s.advance_to(sc.t_end)
    except SimulationFailure as exc:
        ok, msg = False, str(exc)
    wp.synchronize_device(s.device)
    d = s.particles.to_numpy()
    f = d["tag"] == 0
    return {"body": kind, "mach": mach, "adapt": bool(adapt), "dx": dx, "size": size, "t_end": t_end,
            "completed": ok, "message": msg[:400], "t": s.time, "steps": s.step_count,
            "wall": time.perf_counter() - t0, "fallbacks": len(s.fallback_log),
            "fallback_at": [f for f, _, _ in s.fallback_log], "N": int(np.count_nonzero(f)),
            "min_e": float(d["e"][f].min()), "min_rho": float(d["rho"][f].min()),
            "penetrations": int(s.stats.get("penetrations", 0)), "card": card(s.device)}


def table(cases):
    lines = ["| body | Mach | mode | fluid N | reached | fallbacks | steps | wall s | min e | min rho |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in sorted(cases, key=lambda c: (c["body"], c["adapt"], c["mach"])):
        reach = "t_end" if c["completed"] else f"failed at t = {c['t']:.3g}"
        lines.append(f"| {c['body']} | {c['mach']:g} | {'adaptive' if c['adapt'] else 'uniform'} | {c['N']} | {reach} | "
                     f"{c['fallbacks']} | {c['steps']} | {c['wall']:.0f} | {c['min_e']:.3g} | {c['min_rho']:.3g} |")
    return "\n".join(lines)


def main(argv=None):
    def args(r):
        r.add_argument("--bodies", default="circle,square,diamond")
        r.add_argument("--mach", default="1.5,2,3,4,6")
        r.add_argument("--adapt", default="0,1")
        r.add_argument("--size", type=float, default=0.4)
        r.add_argument("--dx", type=float, default=0.04)
        r.add_argument("--t-end", type=float, default=1.0)

    a = study_args(__doc__, "bluff", args, argv)
    if a.cmd == "run":
        for kind in a.bodies.split(","):
            for adapt in [int(v) for v in a.adapt.split(",")]:
                for mach in [float(v) for v in a.mach.split(",")]:
                    c = run_one(kind, mach, adapt, a.size, a.dx, a.t_end, a.device)
                    append_case(a.out, c)
                    print(table([c]).splitlines()[-1], flush=True)
        return 0
    cases = load_cases(a.dir)
    text = table(cases)
    print(text)
    if a.record:
        sizes = sorted({(c["size"], c["dx"], c["t_end"]) for c in cases})
        record_study("bluff", "Impulsive starts of bodies from the public API (benchmarks/bluff.py)",
                     "python -m benchmarks.bluff run --bodies B --mach 1.5,2,3,4,6 --adapt 0,1 --dx DX", cases, text,
                     f" (size, dx, t_end: {sizes})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
