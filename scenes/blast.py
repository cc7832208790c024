"""Woodward & Colella (1984) interacting blast waves in 1D, between reflecting walls at x = 0 and 1.

Gas at rest with rho = 1 and gamma = 1.4; p = 1000 for x < 0.1, 0.01 in between, 100 for x > 0.9.
The two blast waves reflect from the walls and collide; at t = 0.038 the density peaks near
x = 0.78-0.80 at about 6 (Woodward & Colella 1984, high-resolution reference). Particles sit at
cell centres (spacing 1/nx) with ghost particles mirroring the lattice behind both walls.
`smooth` (in spacings) spreads the pressure jumps over a tanh of that width (0: sharp).
"""
import numpy as np

from warpsph.bodies import Interval, Walls, ghost_depth, ghost_fields
from warpsph.errors import WarpsphError
from warpsph.scene import Scene, SolverOptions


def scene(nx=800, gamma=1.4, t_end=0.038, output_dt=0.0, kernel="cubic", eta=0.0, smooth=1.0,
          precision="float64"):
    nx, gamma, smooth = int(nx), float(gamma), float(smooth)
    if nx < 50:
        raise WarpsphError(f"blast: nx = {nx} is too small (use at least 50)")
    if smooth < 0:
        raise WarpsphError(f"blast: smooth = {smooth} must be >= 0")
    opts = SolverOptions(kernel=kernel, eta=float(eta) or 1.1, precision=precision, dt_floor=1e-14)
    eta = opts.eta
    dx = 1.0 / nx
    x = (np.arange(nx) + 0.5) * dx
    w = smooth * dx

    def step(x0, lo, hi):
        if w <= 0:
            return np.where(x < x0, lo, hi)
        return lo + (hi - lo) * 0.5 * (1.0 + np.tanh((x - x0) / w))

    p = np.where(x < 0.5, step(0.1, 1000.0, 0.01), step(0.9, 0.01, 100.0))
    rho = np.ones(nx)
    e = p / ((gamma - 1.0) * rho)
    depth = ghost_depth(dx, eta)
    n_g = int(np.ceil(depth / dx))
    g = (np.arange(n_g) + 0.5) * dx
    G = np.concatenate([-g, 1.0 + g])[:, None]
    walls = Walls([Interval(-10.0, 0.0, "left wall"), Interval(1.0, 11.0, "right wall")], 1)
    d, nrm = walls.query(G)
    # ghosts start with the state of the fluid next to them
    gh = ghost_fields(G, d, nrm, dx, 1, 1.0, 1.0, eta)
    gh["e"] = np.where(G[:, 0] < 0.5, e[0], e[-1])
    parts = {"x": np.vstack([x[:, None], G]), "v": np.zeros((nx + len(G), 1)),
             "m": np.concatenate([rho * dx, gh["m"]]), "rho": np.concatenate([rho, gh["rho"]]),
             "e": np.concatenate([e, gh["e"]]), "tag": np.concatenate([np.zeros(nx, np.int32), gh["tag"]]),
             "wn": np.vstack([np.zeros((nx, 1)), gh["wn"]]), "wd": np.concatenate([np.zeros(nx), gh["wd"]]),
             "vol": np.concatenate([np.full(nx, dx), gh["vol"]])}
    return Scene(name="blast", dim=1, domain=((-depth - 2 * dx, 1.0 + depth + 2 * dx),), gamma=gamma,
                 t_end=float(t_end), output_dt=float(output_dt) or None, particles=parts, options=opts,
                 walls=walls, params={"eta": eta},
                 notes="reference (Woodward & Colella 1984): peak density about 6 near x = 0.78-0.80 at t = 0.038")
