"""A finite-volume reference for the bow shock of a cylinder, or of a sphere, on a body-fitted polar grid (NumPy,
vectorised over cells): the stand-off and nose pressure of the inviscid flow, which SPH's are held against beside
Billig's correlation and Rayleigh's pitot formula (benchmarks/bow_shock.py, benchmarks/sphere3d.py).

The half plane y >= 0 around a body of radius R = 0.2 in a stream along +x (rho = 1, p = 1 / gamma, speed Mach),
cells in (r, theta) with theta measured from the upstream stagnation line, R <= r <= `outer` R. For the sphere
(`--body sphere`) the plane is the meridian of an axisymmetric flow, y the distance from the axis: every cell is
the ring it sweeps about the axis (its volume and its faces weighted by y, integrated exactly, so that a uniform
state stays uniform to round-off) and the ring's hoop pressure is the source of the y momentum, p times the
cell's plane area.
MUSCL reconstruction of the primitive variables (minmod), HLLC fluxes (or HLL's, which carry no contact wave and
so no carbuncle at a shock aligned with the grid) in each face's normal frame, SSP-RK2 in time.
Boundaries: a reflecting wall at r = R, mirror symmetry on the axis (theta = 0 and pi), and a far field at
r = outer R whose exterior state is the free stream (the Riemann solver takes what flows in or out). The run
starts impulsively (free stream everywhere, as scenes/cylinder.py and scenes/sphere3d.py do) and the bow shock is
measured on the stagnation line (the cells next to theta = 0): where the pressure first rises through the middle
of the normal shock's jump, and the wall pressure extrapolated from the first two cells.

  python -m benchmarks.fv_cylinder [--body cylinder|sphere] [--cases MACH:NR:NTHETA:OUTER:T_END[:FLUX],...]
                                   [--samples 12] [--window 0.375] [--record]

Each case runs from the impulsive start to T_END and gives the means over `samples` times in the last `window`
of the run, and the drift (the stand-off over the window's second half minus its first half, in Billig's units).
`--record` writes the cylinder's table into benchmarks/results/bow_shock.md, the sphere's into sphere3d.md.
"""
import argparse
import math
import time

import numpy as np

from benchmarks.fv1d import _minmod
from benchmarks.fv2d import G, _cons, _prim, hll, hllc
from warpsph.exact.shocks import billig_standoff, normal_shock_p_ratio, rayleigh_pitot

R = 0.2


FLUXES = {"hllc": hllc, "hll": hll}


def _flux(WL, WR, nx, ny, riemann=hllc):
    """The Riemann solver's flux through faces of unit normal (nx, ny), in Cartesian components."""
    def rot(W):
        return np.array([W[0], W[1] * nx + W[2] * ny, -W[1] * ny + W[2] * nx, W[3]])
    F = riemann(rot(WL), rot(WR))
    return np.array([F[0], F[1] * nx - F[2] * ny, F[1] * ny + F[2] * nx, F[3]])


class Grid:
    """Cell volumes and face vectors (the outward normal integrated over the face, times y for the sphere's rings:
    their sum over a cell's faces is (0, the cell's plane area) there, (0, 0) in the plane)."""

    def __init__(self, nr, ntheta, outer, axisym=False):
        self.axisym = bool(axisym)
        self.rf = R + (outer - 1.0) * R * np.linspace(0.0, 1.0, nr + 1)
        self.tf = np.linspace(0.0, math.pi, ntheta + 1)
        self.rc = 0.5 * (self.rf[1:] + self.rf[:-1])
        self.tc = 0.5 * (self.tf[1:] + self.tf[:-1])
        self.dr = np.diff(self.rf)[:, None]
        self.dt = float(self.tf[1] - self.tf[0])
        self.area = 0.5 * (self.rf[1:] ** 2 - self.rf[:-1] ** 2)[:, None] * self.dt
        # outward radial unit vector at theta (position x = -r cos(theta), y = r sin(theta)), and the +theta one
        self.er = np.array([-np.cos(self.tc), np.sin(self.tc)])
        self.et = np.array([np.sin(self.tf), np.cos(self.tf)])
        t1, t2 = self.tf[:-1], self.tf[1:]
        if self.axisym:
            # the ring's volume / 2 pi: integral of y r dr dtheta
            self.vol = ((self.rf[1:] ** 3 - self.rf[:-1] ** 3) / 3.0)[:, None] * (np.cos(t1) - np.cos(t2))[None, :]
            # r faces: r_f^2 times the integral of e_r(theta) sin(theta) over the cell's arc
            ir = np.array([-(np.sin(t2) ** 2 - np.sin(t1) ** 2) / 2.0,
                           (t2 - t1) / 2.0 - (np.sin(2 * t2) - np.sin(2 * t1)) / 4.0])
            self.Sr = ir[:, None, :] * (self.rf ** 2)[None, :, None]
            # theta faces: e_theta(theta_f) times the integral of y = r sin(theta_f) along the face
            w = (0.5 * (self.rf[1:] ** 2 - self.rf[:-1] ** 2))[:, None] * np.sin(self.tf)[None, :]
        else:
            self.vol = self.area
            # r faces: r_f times the integral of e_r(theta) over the cell's arc (the arc, not its chord)
            ir = np.array([-(np.sin(t2) - np.sin(t1)), np.cos(t1) - np.cos(t2)])
            self.Sr = ir[:, None, :] * self.rf[None, :, None]
            w = np.broadcast_to(self.dr, (nr, ntheta + 1))
        self.St = self.et[:, None, :] * w[None, :, :]


def _unit(S):
    size = np.hypot(S[0], S[1])
    safe = np.where(size > 0.0, size, 1.0)
    return S[0] / safe, S[1] / safe, size


def _ghosts(W, g, free):
    """Two ghost layers a side: the wall (i < 0), the far field (i >= nr), the axis mirrors (j < 0, j >= ntheta)."""
    nr, nt = W.shape[1:]
    P = np.empty((4, nr + 4, nt + 4))
    P[:, 2:-2, 2:-2] = W
    ex, ey = g.er
    for k, src in ((1, 2), (0, 3)):  # the wall: the radial velocity mirrored
        w = P[:, src, 2:-2].copy()
        un = w[1] * ex + w[2] * ey
        w[1] -= 2.0 * un * ex
        w[2] -= 2.0 * un * ey
        P[:, k, 2:-2] = w
    P[:, -2:, 2:-2] = free[:, None, None]
    for k, src in ((1, 2), (0, 3), (-2, -3), (-1, -4)):  # the axis: v mirrored
        P[:, :, k] = P[:, :, src]
        P[2, :, k] = -P[2, :, src]
    return P


def _rate(U, g, free, riemann=hllc):
    W = _prim(U)
    P = _ghosts(W, g, free)
    si = _minmod(P[:, 1:-1, 2:-2] - P[:, :-2, 2:-2], P[:, 2:, 2:-2] - P[:, 1:-1, 2:-2])  # (4, nr+2, nt)
    sj = _minmod(P[:, 2:-2, 1:-1] - P[:, 2:-2, :-2], P[:, 2:-2, 2:] - P[:, 2:-2, 1:-1])  # (4, nr, nt+2)
    # r faces i = 0..nr (between cells i-1 and i)
    Pi = P[:, 1:-1, 2:-2]
    WL = (Pi + 0.5 * si)[:, :-1]
    WR = (Pi - 0.5 * si)[:, 1:]
    nx, ny, size = _unit(g.Sr)
    Fr = _flux(WL, WR, nx, ny, riemann) * size
    Pj = P[:, 2:-2, 1:-1]
    WL = (Pj + 0.5 * sj)[:, :, :-1]
    WR = (Pj - 0.5 * sj)[:, :, 1:]
    nx, ny, size = _unit(g.St)
    Ft = _flux(WL, WR, nx, ny, riemann) * size
    rate = -((Fr[:, 1:] - Fr[:, :-1]) + (Ft[:, :, 1:] - Ft[:, :, :-1]))
    if g.axisym:
        rate[2] += W[3] * g.area  # the ring's hoop pressure
    return rate / g.vol


def measure(U, g, mach):
    W = _prim(U)
    p_inf = 1.0 / G
    p2 = normal_shock_p_ratio(mach, G) * p_inf
    prof = W[3][:, 0]
    up = np.nonzero(prof[::-1] >= 0.5 * (p_inf + p2))[0]  # from the far field inwards
    standoff = math.nan
    if up.size and up[0] > 0:
        k = len(prof) - 1 - up[0]
        pm, pk = prof[k + 1], prof[k]
        a = (0.5 * (p_inf + p2) - pm) / (pk - pm)
        r_s = g.rc[k + 1] + a * (g.rc[k] - g.rc[k + 1])
        standoff = (r_s - R) / R
    pw = prof[0] + (prof[0] - prof[1]) * (g.rc[0] - R) / (g.rc[1] - g.rc[0])
    return standoff, pw / p_inf


BODIES = ("cylinder", "sphere")


def solve(mach, nr, ntheta, outer, times, cfl=0.4, progress=True, flux="hllc", body="cylinder"):
    g = Grid(nr, ntheta, outer, axisym=body == "sphere")
    riemann = FLUXES[flux]
    free = np.array([1.0, mach, 0.0, 1.0 / G])
    U = _cons(np.broadcast_to(free[:, None, None], (4, nr, ntheta)).copy())
    h = np.minimum(g.dr, g.rc[:, None] * g.dt)
    t, steps, t0, out = 0.0, 0, time.time(), []
    for t_next in times:
        while t < t_next - 1e-12:
            W = _prim(U)
            c = np.sqrt(G * np.maximum(W[3], 1e-12) / W[0])
            dt = min(cfl * float(np.min(h / (np.hypot(W[1], W[2]) + c))), t_next - t)
            U1 = U + dt * _rate(U, g, free, riemann)
            U = 0.5 * (U + U1 + dt * _rate(U1, g, free, riemann))
            t += dt
            steps += 1
            if progress and steps % 2000 == 0:
                print(f"  fv_cylinder {body} M{mach:g} {nr}x{ntheta}: t = {t:.3f}  step {steps}  {time.time() - t0:.0f} s",
                      flush=True)
        out.append((t,) + measure(U, g, mach))
    return out, steps, time.time() - t0


def run_case(mach, nr, ntheta, outer, t_end, flux="hllc", samples=12, window=0.375, progress=True, body="cylinder"):
    """One reference: the means over `samples` times in the last `window` of the run, and the drift."""
    times = t_end * (1.0 - window + window * np.arange(1, samples + 1) / samples)
    out, steps, wall = solve(mach, nr, ntheta, outer, times, progress=progress, flux=flux, body=body)
    ex_s, ex_p = billig_standoff(mach, body), rayleigh_pitot(mach, G)
    s = np.array([o[1] for o in out])
    pw = np.array([o[2] for o in out])
    k = len(s) // 2
    return {"body": body, "mach": mach, "nr": nr, "ntheta": ntheta, "outer": outer, "flux": flux, "dr": (outer - 1.0) * R / nr, "t_end": t_end,
            "window": (float(times[0]), float(times[-1])), "standoff": float(s.mean()), "billig": ex_s,
            "standoff_error": float(s.mean() / ex_s - 1.0), "drift": float((s[k:].mean() - s[:k].mean()) / ex_s),
            "nose": float(pw.mean()), "nose_error": float(pw.mean() / ex_p - 1.0), "steps": steps, "wall": wall,
            "series": [list(map(float, o)) for o in out]}


def table(rows):
    lines = ["| Mach | cells (r x theta) | flux | outer radius / R | dr | window t | stand-off / R (Billig) | against Billig "
             "| drift | nose p / p_inf | against pitot | steps | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in rows:
        lines.append(f"| {c['mach']:g} | {c['nr']} x {c['ntheta']} | {c['flux'].upper()} | {c['outer']:g} | {c['dr']:.4f} | "
                     f"{c['window'][0]:.2f}-{c['window'][1]:.2f} | {c['standoff']:.4f} ({c['billig']:.4f}) | "
                     f"{100 * c['standoff_error']:+.2f} % | {100 * c['drift']:+.2f} % | {c['nose']:.3f} | "
                     f"{100 * c['nose_error']:+.2f} % | {c['steps']} | {c['wall']:.0f} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="3:40:80:4:5",
                    help="comma-separated mach:nr:ntheta:outer:t_end[:flux] (outer in body radii; flux hllc, the "
                         "default, or hll)")
    ap.add_argument("--body", choices=BODIES, default="cylinder",
                    help="cylinder (plane flow) or sphere (axisymmetric: the meridian plane)")
    ap.add_argument("--samples", type=int, default=12)
    ap.add_argument("--window", type=float, default=0.375)
    ap.add_argument("--record", action="store_true",
                    help="write the table into benchmarks/results/bow_shock.md (section fv_cylinder) or, for the "
                         "sphere, sphere3d.md (section fv_sphere)")
    a = ap.parse_args(argv)
    rows = []
    for spec in a.cases.split(","):
        try:
            f = spec.split(":")
            m, nr, nt, outer, t_end = f[:5]
            flux = f[5] if len(f) == 6 else "hllc"
            if len(f) not in (5, 6) or flux not in FLUXES:
                raise ValueError
            case = (float(m), int(nr), int(nt), float(outer), float(t_end), flux)
        except ValueError:
            raise SystemExit(f"fv_cylinder: case {spec!r} is not mach:nr:ntheta:outer:t_end[:flux], flux one of "
                             f"{sorted(FLUXES)}") from None
        rows.append(run_case(*case, samples=a.samples, window=a.window, body=a.body))
        print(table(rows[-1:]).splitlines()[-1], flush=True)
    text = table(rows)
    print(text)
    if a.record:
        import platform

        from benchmarks.common import replace_section, results_file
        card = f"NumPy {np.__version__} on the CPU ({platform.processor() or platform.machine()})"
        what = ("the inviscid bow shock on a body-fitted grid" if a.body == "cylinder" else
                "the sphere's inviscid bow shock, axisymmetric, on a body-fitted grid")
        body = "" if a.body == "cylinder" else " --body sphere"
        replace_section(results_file("bow_shock" if a.body == "cylinder" else "sphere3d"), f"fv_{a.body}",
                        f"## Finite-volume reference: {what} (benchmarks/fv_cylinder.py)\n\n"
                        f"`python -m benchmarks.fv_cylinder{body} --cases {a.cases} --record`; "
                        f"card: {card}; recorded {time.strftime('%Y-%m-%d')}\n\n{text}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
