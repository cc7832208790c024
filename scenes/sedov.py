"""Sedov-Taylor blast: energy E deposited at the centre of a uniform cold gas (2D or 3D).

A lattice of n particles per side fills the periodic box [-L/2, L/2]^dim (the shock stays well
inside it until t_end). The energy goes into the particles near the centre with a
kernel-shaped weight (`inject`, in spacings, sets that radius); the rest of the gas has pressure p0 = E / (V_box * pressure_ratio) so that
the pressure ratio between the blast and the background is huge. Exact solution: warpsph.exact.sedov
(cylindrical in 2D, spherical in 3D).
"""
import numpy as np

from warpsph.errors import WarpsphError
from warpsph.exact.sedov import sedov
from warpsph.kernels.common import py_kernel
from warpsph.scene import Scene, SolverOptions


def scene(dim=2, n=100, gamma=5.0 / 3.0, E=1.0, rho0=1.0, L=1.0, t_end=0.1, pressure_ratio=1.0e6, output_dt=0.0,
          kernel="cubic", eta=0.0, reconstruction=2, precision="float64", inject=1.0):
    dim, n = int(dim), int(n)
    if dim not in (2, 3):
        raise WarpsphError(f"sedov scene: dim must be 2 or 3, got {dim}")
    if n < 16:
        raise WarpsphError(f"sedov scene: n = {n} particles per side is too few (use at least 16)")
    if not (E > 0 and rho0 > 0 and L > 0):
        raise WarpsphError(f"sedov scene: E, rho0 and L must be positive (E = {E}, rho0 = {rho0}, L = {L})")
    dx = L / n
    axes = [-0.5 * L + (np.arange(n) + 0.5) * dx for _ in range(dim)]
    x = np.column_stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])
    N = len(x)
    opts = SolverOptions(kernel=kernel, eta=float(eta), reconstruction=int(reconstruction), precision=precision)
    m = np.full(N, rho0 * dx ** dim)
    r = np.linalg.norm(x, axis=1)
    # the energy goes to the particles within `inject` spacings of the centre, kernel weighted
    h0 = 0.5 * float(inject) * dx
    W, _ = py_kernel(kernel, dim)
    w = np.array([W(ri, h0) for ri in r])
    if not np.any(w > 0):
        raise WarpsphError("sedov scene: no particle near the centre to take the energy")
    p0 = E / (L ** dim * pressure_ratio)
    e_bg = p0 / ((gamma - 1.0) * rho0)
    # the blast energy E on top of the background's internal energy
    e = np.full(N, e_bg) + E * w / np.sum(m * w)
    sol = sedov(dim, gamma)

    def exact(xs, t):
        rr = np.linalg.norm(np.atleast_2d(xs), axis=1)
        rho, u, p = sol.sample(rr, t, E, rho0)
        return {"rho": rho, "u": u, "p": p, "r": rr}

    return Scene(name="sedov", dim=dim, domain=tuple((-0.5 * L, 0.5 * L) for _ in range(dim)), periodic=(True,) * dim,
                 gamma=float(gamma), t_end=float(t_end), output_dt=float(output_dt) or None,
                 particles={"x": x, "v": np.zeros((N, dim)), "m": m, "e": e, "rho": np.full(N, rho0)},
                 options=opts, exact=exact, params={"eta": opts.eta},
                 notes=f"shock radius at t_end: {sol.shock_radius(t_end, E, rho0):.4f} (xi0 = {sol.xi0:.5f})")
