"""Double Mach reflection (Woodward & Colella 1984): a Mach 10 shock at 60 degrees to a reflecting wall.

Domain [0, `length`] x [0, 1], gamma = 1.4. Ahead of the shock rho = 1.4, p = 1 at rest; behind it
rho = 8, p = 116.5, velocity 8.25 (cos 30, -sin 30). The shock meets the wall y = 0 at x = 1/6 at
t = 0 and runs along it; the wall (slip, ghost particles) starts at x = 1/6. The boundaries follow
the standard set-up: the exact post-shock state on the left and on the bottom for x < 1/6, the
exact moving incident shock along the top (x_s(y, t) = 1/6 + (y + 20 t) / sqrt(3)), and the
pre-shock state on the right. Those boundary layers are "driven" particles (tag 5,
warpsph.boundaries.DrivenBoundary): before every force evaluation the library sets their state
from the exact incident shock (warpsph.boundaries.MovingShock), and they move with it. Post-shock gas streams in through the left
and the top: a driven particle that enters the box [0, length] x [0, 1] becomes fluid, and fluid
that leaves it (down through the bottom-left) becomes driven. After every chunk of steps the layers
are laid down afresh: the post-shock part on a lattice that moves with the post-shock velocity (so
the particles that streamed in continue its rows), the pre-shock part on the fixed lattice.
Fluid particles sit on one lattice of spacing 1 / `ny` (masses rho dx^2). With `adapt`, volume
adaptivity as in the paper's figure 2: the reference spacing is dx everywhere, so gas that the
shocks compress merges back towards it (and expanded gas splits); `adapt_shock` adds ds_min = dx/2
at shocks (solution adaptivity). The entropy switch is off by default (`switch`; see scene()). `measure(data)` locates the Mach stem's foot on the wall and the triple point.
"""
import math

import numpy as np

from warpsph.analysis.double_mach import INV_SQRT3, POST, PRE, X0, dmr_fronts, shock_x
from warpsph.bodies import Walls, ghost_depth, ghost_fields, lattice, rectangle
from warpsph.boundaries import DrivenBoundary, MovingShock
from warpsph.errors import WarpsphError
from warpsph.sph import SUPPORT
from warpsph.scene import Scene, SolverOptions



def scene(ny=60, length=3.2, t_end=0.2, adapt=False, adapt_shock=False, switch=False, output_dt=0.0, kernel="cubic",
          eta=0.0, ghost_refine=2, precision="float64"):
    ny, length = int(ny), float(length)
    if ny < 20:
        raise WarpsphError(f"double_mach: ny = {ny} is too small (use at least 20)")
    if length not in (3.2, 4.0):
        raise WarpsphError(f"double_mach: length must be 3.2 or 4 (Woodward & Colella), got {length}")
    # the impulsive Mach 10 start blows up with the entropy switch's alpha_min = 0.1 (measured at
    # ny = 30); by default the dissipation stays at alpha_max
    if adapt_shock and not adapt:
        raise WarpsphError("double_mach: adapt_shock = true refines at shocks within volume adaptivity; it needs "
                           "adapt = true")
    opts = SolverOptions(kernel=kernel, eta=float(eta), precision=precision, switch=bool(switch))
    dx = 1.0 / ny
    if adapt:
        # volume adaptivity (the paper's figure 2): ds = dx everywhere, so gas compressed by the
        # shocks merges back towards the spacing dx and expanded gas splits; adapt_shock adds
        # ds_min = dx / 2 at shocks
        opts.update(adapt=True, ds_max=dx, ds_min=0.5 * dx if adapt_shock else dx, adapt_shock=bool(adapt_shock))
    eta = opts.eta
    g = 1.4
    reach = SUPPORT * eta * dx * opts.skin * 1.3          # the neighbour search radius, with room for h
    nL = int(math.ceil(reach / dx)) + 3                   # layers: the reach plus 3 spacings of travel
    L = nL * dx
    travel = L - reach - 0.5 * dx                         # the layers may move this far between refills

    def in_box(X):
        return (X[:, 0] > 0) & (X[:, 0] < length) & (X[:, 1] > 0) & (X[:, 1] < 1.0)

    def in_layers(X):
        outer = (X[:, 0] > -L) & (X[:, 0] < length + L) & (X[:, 1] > -L) & (X[:, 1] < 1.0 + L)
        wall_zone = (X[:, 1] < 0) & (X[:, 0] > X0)
        return outer & ~in_box(X) & ~wall_zone

    pts = lattice((-L, -L), (length + L, 1.0 + L), dx)
    F = pts[in_box(pts)]
    fixed = pts[in_layers(pts)]
    # the moving lattice: one spacing wider all round, shifted by (V t mod dx)
    moving = lattice((-L - dx, -L - dx), (length + L + dx, 1.0 + L + dx), dx)
    wall = rectangle((X0, -L - 1.0), (length + L + 1.0, 0.0), "wall")
    walls = Walls([wall], 2)
    depth = ghost_depth(dx, eta)
    dg = dx / int(ghost_refine)
    gpts = lattice((X0, -int(math.ceil(depth / dg)) * dg), (X0 + int(round((length + L - X0) / dg)) * dg, 0.0), dg)
    _, ghost, gd, gn = walls.split(gpts, dg, depth)
    G, gd, gn = gpts[ghost], gd[ghost], gn[ghost]

    def state(X, t=0.0):
        post = X[:, 0] < shock_x(X[:, 1], t)
        rho = np.where(post, POST[0], PRE[0])
        vel = np.column_stack([np.where(post, POST[1], 0.0), np.where(post, POST[2], 0.0)])
        p = np.where(post, POST[3], PRE[3])
        return rho, vel, p / ((g - 1) * rho)

    vol = dx * dx

    def layers(t):
        shift = np.mod(np.array([POST[1], POST[2]]) * t, dx)
        M = moving + shift
        M = M[in_layers(M) & (M[:, 0] < shock_x(M[:, 1], t))]
        S = fixed[fixed[:, 0] >= shock_x(fixed[:, 1], t)]
        X = np.vstack([M, S])
        rho, vel, e = state(X, t)
        k = len(X)
        return {"x": X, "v": vel, "e": e, "rho": rho, "m": rho * vol, "h": np.full(k, eta * dx),
                "vol": np.full(k, vol)}

    D0 = layers(0.0)
    D = D0["x"]
    rf, vf, ef = state(F)
    rd, vd, ed = D0["rho"], D0["v"], D0["e"]
    gh = ghost_fields(G, gd, gn, dg, 2, PRE[0], PRE[3] / ((g - 1) * PRE[0]), eta, fluid_spacing=dx)
    nf, nd = len(F), len(D)
    parts = {"x": np.vstack([F, D, G]), "v": np.vstack([vf, vd, gh["v"]]),
             "m": np.concatenate([rf * vol, rd * vol, gh["m"]]), "rho": np.concatenate([rf, rd, gh["rho"]]),
             "e": np.concatenate([ef, ed, gh["e"]]), "h": np.concatenate([np.full(nf + nd, eta * dx), gh["h"]]),
             "tag": np.concatenate([np.zeros(nf, np.int32), np.full(nd, 5, np.int32), gh["tag"]]),
             "wn": np.vstack([np.zeros((nf + nd, 2)), gh["wn"]]), "wd": np.concatenate([np.zeros(nf + nd), gh["wd"]]),
             "vol": np.concatenate([np.full(nf + nd, vol), gh["vol"]])}
    # the layers carry the exact incident shock; those that drift over the wall until the next refill carry no mass
    incident = MovingShock(normal=(1.0, -INV_SQRT3), offset=X0, speed=20.0 * INV_SQRT3,
                           behind=(POST[0], POST[1:3], POST[3]), ahead=(PRE[0], PRE[1:3], PRE[3]), gamma=g,
                           void=((X0, 1e30), (-1e30, 0.0)))
    driven = DrivenBoundary(state=incident, box=((0.0, length), (0.0, 1.0)), refill=layers, travel=travel,
                            speed=8.25)
    domain = ((-L - dx, length + L + dx), (-max(L, depth) - dx, 1.0 + L + dx))
    return Scene(name="double_mach", dim=2, domain=domain, gamma=g, t_end=float(t_end),
                 output_dt=float(output_dt) or None, particles=parts, options=opts, walls=walls,
                 driven=driven, params={"eta": eta},
                 notes=f"{nf} fluid, {nd} driven boundary and {len(G)} ghost particles")


def measure(data, t=0.2, ny=60):
    """The Mach stem's foot on the wall and the triple point of a snapshot (warpsph.analysis.dmr_fronts)."""
    return dmr_fronts(data, t, ny)
