"""Sedov-Taylor blast: energy E deposited at the centre of a uniform cold gas (2D or 3D).

Two layouts at spacing dx = L / n:
- `layout = "box"` (the default in 3D): a lattice of n particles per side fills the periodic box [-L/2, L/2]^dim (the shock
  stays well inside it until t_end);
- `layout = "disc"` (the default in 2D): the ball of diameter L (a disc in 2D), filled shell by shell: shell k of radius
  (k + 1/2) dx carries round(2 pi r / dx) particles on a circle in 2D, round(4 pi r^2 / dx^2) on a
  Fibonacci sphere in 3D, each shell turned by its own angle. Every particle has the mass of its
  shell's volume share, so the density is rho0 to round-off. No direction is preferred, and the same
  particle count as the box buys a finer spacing (pi/4 of the box's particles in 2D, pi/6 in 3D).
  The outer edge is free: the background pressure is so low that it does not move before t_end, and
  the blast stays inside (the scene refuses a ball that the shock would reach). The energy goes into the particles near the centre with a
kernel-shaped weight (`inject`, in spacings, sets that radius); the rest of the gas has pressure p0 = E / (V_box * pressure_ratio) so that
the pressure ratio between the blast and the background is huge. Exact solution: warpsph.exact.sedov
(cylindrical in 2D, spherical in 3D).
"""
import numpy as np

from warpsph.errors import WarpsphError
from warpsph.exact.sedov import sedov
from warpsph.sph import SUPPORT, kernel_function
from warpsph.scene import Scene, SolverOptions


def scene(dim=2, n=100, gamma=5.0 / 3.0, E=1.0, rho0=1.0, L=1.0, t_end=0.1, pressure_ratio=1.0e6, output_dt=0.0,
          kernel="cubic", eta=0.0, reconstruction=2, precision="float64", inject=1.0, layout=None):
    dim, n = int(dim), int(n)
    if dim not in (2, 3):
        raise WarpsphError(f"sedov scene: dim must be 2 or 3, got {dim}")
    if n < 16:
        raise WarpsphError(f"sedov scene: n = {n} particles per side is too few (use at least 16)")
    if not (E > 0 and rho0 > 0 and L > 0):
        raise WarpsphError(f"sedov scene: E, rho0 and L must be positive (E = {E}, rho0 = {rho0}, L = {L})")
    if layout is None:
        # 3D: the ball of diameter 1 would end within 4 spacings of the shock at t = 0.1 (R = 0.459)
        layout = "disc" if dim == 2 else "box"
    if layout not in ("box", "disc"):
        raise WarpsphError(f"sedov scene: layout must be 'box' or 'disc', got {layout!r}")
    dx = L / n
    sol = sedov(dim, gamma)
    if layout == "box":
        axes = [-0.5 * L + (np.arange(n) + 0.5) * dx for _ in range(dim)]
        x = np.column_stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])
        m = np.full(len(x), rho0 * dx ** dim)
    else:
        R_shock = sol.shock_radius(t_end, E, rho0)
        if 0.5 * L < R_shock + 4.0 * dx:
            raise WarpsphError(f"sedov scene: the disc of diameter L = {L} ends within 4 spacings of the shock "
                               f"radius {R_shock:.4f} at t_end = {t_end}; use a larger L or a smaller t_end")
        x, m = shells(dim, n, dx, rho0)
    N = len(x)
    opts = SolverOptions(kernel=kernel, eta=float(eta), reconstruction=int(reconstruction), precision=precision)
    r = np.linalg.norm(x, axis=1)
    # the energy goes to the particles within `inject` spacings of the centre, kernel weighted
    h0 = 0.5 * float(inject) * dx
    W, _ = kernel_function(kernel, dim)
    w = np.zeros(N)
    inside = np.nonzero(r < SUPPORT * h0)[0]  # W vanishes beyond the support: only a few particles
    w[inside] = [W(r[i], h0) for i in inside]
    if not np.any(w > 0):
        raise WarpsphError("sedov scene: no particle near the centre to take the energy")
    p0 = E / (L ** dim * pressure_ratio)
    e_bg = p0 / ((gamma - 1.0) * rho0)
    # the blast energy E on top of the background's internal energy
    e = np.full(N, e_bg) + E * w / np.sum(m * w)

    def exact(xs, t):
        rr = np.linalg.norm(np.atleast_2d(xs), axis=1)
        rho, u, p = sol.sample(rr, t, E, rho0)
        return {"rho": rho, "u": u, "p": p, "r": rr}

    return Scene(name="sedov", dim=dim, domain=tuple((-0.5 * L, 0.5 * L) for _ in range(dim)),
                 periodic=(layout == "box",) * dim,
                 gamma=float(gamma), t_end=float(t_end), output_dt=float(output_dt) or None,
                 particles={"x": x, "v": np.zeros((N, dim)), "m": m, "e": e, "rho": np.full(N, rho0)},
                 options=opts, exact=exact, params={"eta": opts.eta, "layout": layout, "dx": dx},
                 notes=f"shock radius at t_end: {sol.shock_radius(t_end, E, rho0):.4f} (xi0 = {sol.xi0:.5f})")


def shells(dim, n, dx, rho0):
    """Particles of the ball of diameter n dx, shell by shell (see the module note), and their masses."""
    golden = np.pi * (3.0 - np.sqrt(5.0))
    xs, ms = [], []
    for k in range(n // 2):
        r = (k + 0.5) * dx
        if dim == 2:
            cnt = max(1, int(round(2.0 * np.pi * r / dx)))
            a = (np.arange(cnt) + 0.5) * 2.0 * np.pi / cnt + k * golden
            pts = r * np.column_stack([np.cos(a), np.sin(a)])
            vol = np.pi * ((k + 1) ** 2 - k ** 2) * dx ** 2
        else:
            cnt = max(1, int(round(4.0 * np.pi * r * r / (dx * dx))))
            j = np.arange(cnt) + 0.5
            z = 1.0 - 2.0 * j / cnt
            s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
            a = golden * j
            u = np.column_stack([s * np.cos(a), s * np.sin(a), z])
            # each shell turned about a tilted axis by its own angle (Rodrigues), so the poles do not line up
            ax = np.array([np.sin(0.7 * k + 0.3), np.cos(1.3 * k), 0.5])
            ax /= np.linalg.norm(ax)
            th = k * golden
            K = np.array([[0, -ax[2], ax[1]], [ax[2], 0, -ax[0]], [-ax[1], ax[0], 0]])
            Rm = np.eye(3) + np.sin(th) * K + (1.0 - np.cos(th)) * (K @ K)
            pts = r * (u @ Rm.T)
            vol = 4.0 / 3.0 * np.pi * ((k + 1) ** 3 - k ** 3) * dx ** 3
        xs.append(pts)
        ms.append(np.full(cnt, rho0 * vol / cnt))
    return np.concatenate(xs), np.concatenate(ms)
