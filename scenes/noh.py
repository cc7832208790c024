"""Noh implosion: cold gas streaming radially inward at unit speed (2D or 3D).

A lattice of n particles per side in [-1, 1]^dim moves with v = -x/|x|, density rho0 and a tiny
pressure p0. A shock of speed (gamma - 1)/2 stands up from the centre; behind it the gas is at
rest with rho = rho0 ((gamma+1)/(gamma-1))^dim (16 in 2D, 64 in 3D for gamma = 5/3). The box's
outer boundary is free; cold gas carries no signal inward, so the region r < 1 - t is exact.
Exact solution: warpsph.exact.noh.
"""
import numpy as np

from warpsph.errors import WarpsphError
from warpsph.exact.noh import noh
from warpsph.scene import Scene, SolverOptions


def scene(dim=2, n=100, gamma=5.0 / 3.0, rho0=1.0, p0=1.0e-6, t_end=0.6, output_dt=0.0, kernel="cubic", eta=0.0,
          reconstruction=2, precision="float64"):
    dim, n = int(dim), int(n)
    if dim not in (2, 3):
        raise WarpsphError(f"noh scene: dim must be 2 or 3, got {dim}")
    if n < 16:
        raise WarpsphError(f"noh scene: n = {n} particles per side is too few (use at least 16)")
    dx = 2.0 / n
    axes = [-1.0 + (np.arange(n) + 0.5) * dx for _ in range(dim)]
    x = np.column_stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")])
    N = len(x)
    r = np.linalg.norm(x, axis=1)
    v = -x / r[:, None]
    e = np.full(N, p0 / ((gamma - 1.0) * rho0))

    def exact(xs, t):
        rr = np.linalg.norm(np.atleast_2d(xs), axis=1)
        rho, u, p = noh(rr, t, dim, gamma, rho0)
        return {"rho": rho, "u": u, "p": p, "r": rr}

    opts = SolverOptions(kernel=kernel, eta=float(eta), reconstruction=int(reconstruction), precision=precision)
    return Scene(name="noh", dim=dim, domain=tuple((-1.0, 1.0) for _ in range(dim)), periodic=(False,) * dim,
                 gamma=float(gamma), t_end=float(t_end), output_dt=float(output_dt) or None,
                 particles={"x": x, "v": v, "m": np.full(N, rho0 * dx ** dim), "e": e, "rho": np.full(N, rho0)},
                 options=opts, exact=exact, params={"eta": opts.eta})
