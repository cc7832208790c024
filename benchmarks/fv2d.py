"""A 2D finite-volume reference for the double Mach reflection (NumPy, vectorised over cells).

Unsplit MUSCL-Hancock on primitive variables with minmod slopes, the HLLC Riemann solver at each
face (Toro 2009, ch. 10, 14 and 16), on Woodward & Colella's (1984) set-up and boundaries: the
exact post-shock state on the left and on the bottom for x < 1/6, a reflecting wall on the bottom
for x >= 1/6, the exact moving incident shock along the top and outflow on the right. It gives the
positions of the Mach stem and the triple point that the SPH run is compared with (the same
`measure` function of scenes/double_mach.py is applied to the cell centres).

  python -m benchmarks.fv2d [--ny 120] [--length 3.2] [--t-end 0.2]
"""
import argparse
import math
import os
import time

import numpy as np

from benchmarks.fv1d import _minmod

G = 1.4
PRE = (1.4, 0.0, 0.0, 1.0)
POST = (8.0, 8.25 * math.cos(math.pi / 6), -8.25 * math.sin(math.pi / 6), 116.5)
X0 = 1.0 / 6.0


def shock_x(y, t):
    return X0 + (y + 20.0 * t) / math.sqrt(3.0)


def _cons(W):
    r, u, v, p = W
    return np.array([r, r * u, r * v, p / (G - 1.0) + 0.5 * r * (u * u + v * v)])


def _prim(U):
    r = U[0]
    u, v = U[1] / r, U[2] / r
    return np.array([r, u, v, (G - 1.0) * (U[3] - 0.5 * r * (u * u + v * v))])


def euler_flux(r, u, v, p):
    """The Euler flux along the normal (u) and the conserved state, of primitive arrays."""
    E = p / (G - 1.0) + 0.5 * r * (u * u + v * v)
    return np.array([r * u, r * u * u + p, r * u * v, (E + p) * u]), np.array([r, r * u, r * v, E])


def _wave_speeds(WL, WR):
    """Davis's estimates of the fastest left- and right-going waves."""
    rl, ul, _, pl = WL
    rr, ur, _, pr = WR
    cl, cr = np.sqrt(G * pl / rl), np.sqrt(G * pr / rr)
    return np.minimum(ul - cl, ur - cr), np.maximum(ul + cl, ur + cr)


def hll(WL, WR):
    """HLL flux along the normal: no contact wave, and so no carbuncle at a grid-aligned shock."""
    sl, sr = _wave_speeds(WL, WR)
    sl, sr = np.minimum(sl, 0.0), np.maximum(sr, 0.0)
    Fl, Ul = euler_flux(*WL)
    Fr, Ur = euler_flux(*WR)
    return (sr * Fl - sl * Fr + sl * sr * (Ur - Ul)) / (sr - sl)


def hllc(WL, WR):
    """HLLC flux along the normal (component 1 of the primitive vectors); 2 is the transverse one."""
    rl, ul, vl, pl = WL
    rr, ur, vr, pr = WR
    sl, sr = _wave_speeds(WL, WR)
    sm = (pr - pl + rl * ul * (sl - ul) - rr * ur * (sr - ur)) / (rl * (sl - ul) - rr * (sr - ur))
    Fl, Ul = euler_flux(rl, ul, vl, pl)
    Fr, Ur = euler_flux(rr, ur, vr, pr)

    def star(r, u, v, p, s, U):
        f = r * (s - u) / (s - sm)
        return np.array([f, f * sm, f * v, f * (U[3] / r + (sm - u) * (sm + p / (r * (s - u))))])

    Usl, Usr = star(rl, ul, vl, pl, sl, Ul), star(rr, ur, vr, pr, sr, Ur)
    return np.where(sl >= 0, Fl, np.where(sm >= 0, Fl + sl * (Usl - Ul), np.where(sr > 0, Fr + sr * (Usr - Ur), Fr)))


def solve(ny=120, length=3.2, t_end=0.2, cfl=0.4, progress=True):
    nx = int(round(length * ny))
    d = 1.0 / ny
    xc = (np.arange(nx) + 0.5) * d
    yc = (np.arange(ny) + 0.5) * d
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    post = X < shock_x(Y, 0.0)
    W = np.array([np.where(post, POST[k], PRE[k]) for k in range(4)])
    U = _cons(W)
    ytop = (ny + np.array([0.5, 1.5])) * d
    post_w = np.array(POST)[:, None, None]
    t, steps, t0 = 0.0, 0, time.time()
    while t < t_end:
        W = _prim(U)
        c = np.sqrt(G * W[3] / W[0])
        dt = min(cfl / np.max((np.abs(W[1]) + c) / d + (np.abs(W[2]) + c) / d), t_end - t)
        # ghost cells, two a side
        P = np.empty((4, nx + 4, ny + 4))
        P[:, 2:-2, 2:-2] = W
        for j, src in ((1, 2), (0, 3)):                       # bottom: wall from x = 1/6, post-shock before
            row = P[:, 2:-2, src].copy()
            row[2] = -row[2]
            P[:, 2:-2, j] = np.where(xc[None, :] >= X0, row, post_w[:, :, 0])
        for j in range(2):                                    # top: the exact incident shock
            ps = xc < shock_x(ytop[j], t)
            P[:, 2:-2, ny + 2 + j] = np.where(ps[None, :], post_w[:, :, 0], np.array(PRE)[:, None])
        P[:, :2, :] = post_w                                  # left: post-shock inflow
        P[:, -2:, :] = P[:, -3:-2, :]                         # right: outflow
        # slopes and the Hancock half step
        sx = _minmod(P[:, 1:-1, 1:-1] - P[:, :-2, 1:-1], P[:, 2:, 1:-1] - P[:, 1:-1, 1:-1])
        sy = _minmod(P[:, 1:-1, 1:-1] - P[:, 1:-1, :-2], P[:, 1:-1, 2:] - P[:, 1:-1, 1:-1])
        r, u, v, p = P[:, 1:-1, 1:-1]
        Ax = np.array([u * sx[0] + r * sx[1], u * sx[1] + sx[3] / r, u * sx[2], G * p * sx[1] + u * sx[3]])
        Ay = np.array([v * sy[0] + r * sy[2], v * sy[1], v * sy[2] + sy[3] / r, G * p * sy[2] + v * sy[3]])
        Wh = P[:, 1:-1, 1:-1] - 0.5 * dt / d * (Ax + Ay)
        # x faces: between cells i and i+1 of the (nx+2, ny+2) block, interior rows
        E = Wh + 0.5 * sx
        Wl = Wh - 0.5 * sx
        FL = E[:, :-1, 1:-1]
        FR = Wl[:, 1:, 1:-1]
        Fx = hllc(FL, FR)
        N = Wh + 0.5 * sy
        S = Wh - 0.5 * sy
        GL = N[:, 1:-1, :-1][[0, 2, 1, 3]]
        GR = S[:, 1:-1, 1:][[0, 2, 1, 3]]
        Gy = hllc(GL, GR)[[0, 2, 1, 3]]
        U = U - dt / d * (Fx[:, 1:, :] - Fx[:, :-1, :]) - dt / d * (Gy[:, :, 1:] - Gy[:, :, :-1])
        t += dt
        steps += 1
        if progress and steps % 500 == 0:
            print(f"  fv2d ny={ny}: t = {t:.4f}  step {steps}  {time.time() - t0:.0f} s", flush=True)
    W = _prim(U)
    return X, Y, W, steps, time.time() - t0


def measure(ny=120, length=3.2, t_end=0.2):
    from warpsph.run import load_scene_module
    mod = load_scene_module(os.path.join(os.path.dirname(__file__), "..", "scenes", "double_mach.py"))
    X, Y, W, steps, wall = solve(ny, length, t_end)
    data = {"x": np.column_stack([X.ravel(), Y.ravel()]), "p": W[3].ravel(), "rho": W[0].ravel(),
            "tag": np.zeros(X.size, dtype=np.int32)}
    return mod.measure(data, t=t_end, ny=ny), steps, wall, (X, Y, W)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--ny", type=int, default=120)
    ap.add_argument("--length", type=float, default=3.2)
    ap.add_argument("--t-end", type=float, default=0.2)
    a = ap.parse_args()
    m, steps, wall, _ = measure(a.ny, a.length, a.t_end)
    print(f"FV reference (MUSCL-Hancock/HLLC, {int(round(a.length * a.ny))} x {a.ny} cells, {steps} steps, "
          f"{wall:.0f} s): Mach stem foot x = {m['mach_stem_x']:.3f}, triple point "
          f"({m['triple_point'][0]:.3f}, {m['triple_point'][1]:.3f})")
