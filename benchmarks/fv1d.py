"""A 1D finite-volume reference solver (NumPy, vectorised over cells): MUSCL-Hancock with minmod
slopes on primitive variables and the HLLC Riemann solver (Toro 2009, ch. 10 and 14), reflecting
walls at both ends. Used for a high-resolution reference of the Woodward-Colella blast waves."""
import numpy as np


def _prim(U, g):
    rho = U[0]
    u = U[1] / rho
    p = (g - 1.0) * (U[2] - 0.5 * rho * u * u)
    return rho, u, p


def _cons(rho, u, p, g):
    return np.array([rho, rho * u, p / (g - 1.0) + 0.5 * rho * u * u])


def _flux(rho, u, p, g):
    E = p / (g - 1.0) + 0.5 * rho * u * u
    return np.array([rho * u, rho * u * u + p, (E + p) * u])


def _hllc(rl, ul, pl, rr, ur, pr, g):
    cl, cr = np.sqrt(g * pl / rl), np.sqrt(g * pr / rr)
    sl = np.minimum(ul - cl, ur - cr)
    sr = np.maximum(ul + cl, ur + cr)
    sm = (pr - pl + rl * ul * (sl - ul) - rr * ur * (sr - ur)) / (rl * (sl - ul) - rr * (sr - ur))
    Fl, Fr = _flux(rl, ul, pl, g), _flux(rr, ur, pr, g)
    Ul, Ur = _cons(rl, ul, pl, g), _cons(rr, ur, pr, g)

    def star(r, u, p, s, U):
        f = r * (s - u) / (s - sm)
        E = U[2] / r
        return np.array([f, f * sm, f * (E + (sm - u) * (sm + p / (r * (s - u))))])

    Usl, Usr = star(rl, ul, pl, sl, Ul), star(rr, ur, pr, sr, Ur)
    F = np.where(sl >= 0, Fl, np.where(sm >= 0, Fl + sl * (Usl - Ul), np.where(sr > 0, Fr + sr * (Usr - Ur), Fr)))
    return F, np.max(np.abs(np.concatenate([sl, sr])))


def _minmod(a, b):
    return np.where(a * b > 0, np.sign(a) * np.minimum(np.abs(a), np.abs(b)), 0.0)


def solve(rho, u, p, dx, t_end, gamma=1.4, cfl=0.4):
    """Advance cell averages (arrays) to t_end with reflecting walls; returns rho, u, p."""
    g = gamma
    U = _cons(np.asarray(rho, float), np.asarray(u, float), np.asarray(p, float), g)
    t = 0.0
    while t < t_end:
        r, v, q = _prim(U, g)
        c = np.sqrt(g * q / r)
        dt = min(cfl * dx / np.max(np.abs(v) + c), t_end - t)
        # two ghost cells per side, mirrored (reflecting walls)
        def pad(a, sign):
            return np.concatenate([sign * a[1::-1], a, sign * a[:-3:-1]])
        W = np.array([pad(r, 1), pad(v, -1), pad(q, 1)])
        s = _minmod(W[:, 1:-1] - W[:, :-2], W[:, 2:] - W[:, 1:-1])
        Wc = W[:, 1:-1]
        # Hancock half-step predictor in primitive variables
        rr_, uu, pp = Wc
        A = np.array([uu * s[0] + rr_ * s[1], uu * s[1] + s[2] / rr_, g * pp * s[1] + uu * s[2]])
        Wh = Wc - 0.5 * dt / dx * A
        WL = Wh + 0.5 * s   # right face value of each cell
        WR = Wh - 0.5 * s   # left face value of each cell
        F, _ = _hllc(WL[0, :-1], WL[1, :-1], WL[2, :-1], WR[0, 1:], WR[1, 1:], WR[2, 1:], g)
        U = U - dt / dx * (F[:, 1:] - F[:, :-1])
        t += dt
    return _prim(U, g)


def woodward_colella(n=4000, t_end=0.038):
    dx = 1.0 / n
    x = (np.arange(n) + 0.5) * dx
    p = np.where(x < 0.1, 1000.0, np.where(x > 0.9, 100.0, 0.01))
    rho, u, pr = solve(np.ones(n), np.zeros(n), p, dx, t_end)
    return x, rho, u, pr


if __name__ == "__main__":
    import time
    t0 = time.time()
    x, rho, u, p = woodward_colella()
    k = np.argmax(rho)
    print(f"WC blast reference (MUSCL-HLLC, 4000 cells): peak rho {rho[k]:.4f} at x = {x[k]:.4f} "
          f"({time.time() - t0:.1f} s)")
