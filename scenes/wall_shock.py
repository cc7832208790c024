"""Wall shock: uniform gas (rho, p) moving at speed u into a closed slip wall at x = `wall`.

A shock reflects from the wall and runs back into the gas; behind it the gas is at rest with the
state of the symmetric Riemann problem (rho, u, p) | (rho, -u, p) (warpsph.exact.reflected_shock).
Fluid particles sit at cell centres x = wall - dx/2, wall - 3dx/2, ..., ghost particles mirror the
lattice inside the wall. The gas reaches back far enough that its upstream end (a frozen buffer
moving at u, standing for the rest of an infinite column) never influences x in [0, wall].
In 2D the column is `layers` particles wide and periodic across.
"""
import numpy as np

from warpsph.analysis import reflected_shock_state
from warpsph.bodies import Interval, Walls, ghost_depth, ghost_fields, rectangle
from warpsph.errors import WarpsphError
from warpsph.exact.shocks import reflected_shock
from warpsph.scene import Scene, SolverOptions


def scene(rho=1.0, p=1.0, u=1.0, wall=1.0, gamma=1.4, nx=200, t_end=0.5, dim=1, layers=8, output_dt=0.0,
          kernel="cubic", eta=0.0, slip=True, ghost_refine=0, precision="float64"):
    rho, p, u, wall, gamma = float(rho), float(p), float(u), float(wall), float(gamma)
    nx, dim, layers = int(nx), int(dim), int(layers)
    if dim not in (1, 2):
        raise WarpsphError(f"wall_shock: dim must be 1 or 2, got {dim}")
    if not (rho > 0 and p > 0):
        raise WarpsphError(f"wall_shock needs positive rho and p; got rho = {rho}, p = {p}")
    if not u > 0:
        raise WarpsphError(f"wall_shock: u = {u} must be positive (gas moving towards the wall)")
    if nx < 8:
        raise WarpsphError(f"wall_shock: nx = {nx} is too small (use at least 8)")
    opts = SolverOptions(kernel=kernel, eta=float(eta), precision=precision)
    eta = opts.eta
    dx = 1.0 / nx
    e = p / ((gamma - 1.0) * rho)
    c = np.sqrt(gamma * p / rho)
    # upstream: the column's end moves at u; keep it (and its buffer) out of [0, wall] until t_end
    ext = u * t_end + 6.0 * eta * dx + 0.05 * (c + u) * t_end
    buf = 5.0 * eta * dx
    n_f = int(np.ceil((wall + ext) / dx))
    n_b = int(np.ceil(buf / dx))
    xs = wall - (np.arange(n_f + n_b) + 0.5) * dx
    # ghost lattice refinement (0: automatic, 1 in 1D, 2 in 2D where the compressed gas' kernel
    # would otherwise be narrower than the ghost spacing)
    refine = int(ghost_refine) or (1 if dim == 1 else 2)
    dg = dx / refine
    depth = ghost_depth(dx, eta)
    n_g = int(np.ceil(depth / dg))
    xg = wall + (np.arange(n_g) + 0.5) * dg
    if dim == 1:
        X = xs[:, None]
        G = xg[:, None]
        walls = Walls([Interval(wall, wall + 100.0 * depth + 1.0, "wall")], 1)
    else:
        ys = (np.arange(layers) + 0.5) * dx
        yg = (np.arange(layers * refine) + 0.5) * dg
        X = np.column_stack([a.ravel() for a in np.meshgrid(xs, ys, indexing="ij")])
        G = np.column_stack([a.ravel() for a in np.meshgrid(xg, yg, indexing="ij")])
        Ly = layers * dx
        walls = Walls([rectangle((wall, -Ly - 1.0), (wall + 100.0 * depth + 1.0, 2.0 * Ly + 1.0), "wall")], 2)
    n = len(X)
    tag = np.where(X[:, 0] < wall - (n_f * dx), 3, 0).astype(np.int32)
    v = np.zeros((n, dim))
    v[:, 0] = u
    vol = dx ** dim
    d, nrm = walls.query(G)
    gh = ghost_fields(G, d, nrm, dg, dim, rho, e, eta, fluid_spacing=dx)
    parts = {"x": np.vstack([X, G]), "v": np.vstack([v, gh["v"]]), "m": np.concatenate([np.full(n, rho * vol), gh["m"]]),
             "rho": np.concatenate([np.full(n, rho), gh["rho"]]), "e": np.concatenate([np.full(n, e), gh["e"]]),
             "tag": np.concatenate([tag, gh["tag"]]),
             "wn": np.vstack([np.zeros((n, dim)), gh["wn"]]), "wd": np.concatenate([np.zeros(n), gh["wd"]]),
             "vol": np.concatenate([np.full(n, vol), gh["vol"]])}
    lo = float(parts["x"][:, 0].min() - 2 * dx)
    hi = float(parts["x"][:, 0].max() + 2 * dx)
    domain = [(lo, hi)] + ([(0.0, layers * dx)] if dim == 2 else [])
    periodic = [False] + ([True] if dim == 2 else [])
    ref = reflected_shock(rho, u, p, gamma)

    def exact(xs_, t):
        x_ = np.asarray(xs_)[..., 0] if np.ndim(xs_) > 1 else np.asarray(xs_)
        behind = x_ > ref.position(wall, t)
        return {"rho": np.where(behind, ref.rho, rho), "u": np.where(behind, 0.0, u),
                "p": np.where(behind, ref.p, p)}

    walls.slip = bool(slip)
    return Scene(name="wall_shock", dim=dim, domain=tuple(domain), periodic=tuple(periodic), gamma=gamma,
                 t_end=float(t_end), output_dt=float(output_dt) or None, particles=parts, options=opts,
                 exact=exact, walls=walls, params={"eta": eta},
                 notes=f"reflected shock: rho {ref.rho:.6g}, p {ref.p:.6g}, speed {ref.speed:.6g}")


def measure(data, t, rho=1.0, u=1.0, p=1.0, gamma=1.4, wall=1.0):
    """The reflected shock's speed and state (warpsph.analysis.reflected_shock_state): (exact, speed, rho, p)."""
    return reflected_shock_state(data, t, rho, u, p, gamma, wall)
