"""3D: supersonic flow past a sphere, with adaptive resolution near the body and at the bow shock.

A sphere of radius `radius` at the origin (an icosphere triangle mesh, queried through Warp's
BVH) in a stream of Mach `mach` (rho = 1, p = 1/gamma, sound speed 1) entering through a
supersonic inlet at x = -`upstream` and leaving through an outlet at x = `downstream`. The
cross-section [-`half_width`, `half_width`]^2 is periodic (a lattice of spheres far apart). A
detached bow shock stands in front of the sphere; the pressure at the nose tends to the Rayleigh
pitot value (warpsph.exact.rayleigh_pitot). With `adapt` (default), ds = dx / 2 within
`body_distance` of the sphere and at shocks.
"""
import numpy as np

from warpsph.analysis import bow_shock
from warpsph.bodies import Walls, fluid_fields, ghost_depth, ghost_fields, join_particles, lattice, sphere
from warpsph.boundaries import Inlet, OpenBoundaries, open_lengths
from warpsph.errors import WarpsphError
from warpsph.exact.shocks import rayleigh_pitot
from warpsph.scene import Scene, SolverOptions
from warpsph.setup import warn_if_choked


def scene(mach=2.0, radius=0.1, dx=0.025, t_end=0.4, upstream=0.3, downstream=0.4, half_width=0.25,
          adapt=True, body_distance=0.04, gamma=1.4, ghost_refine=2, subdivisions=3, output_dt=0.0,
          kernel="cubic", eta=0.0, precision="float64"):
    mach, radius, dx, gamma = float(mach), float(radius), float(dx), float(gamma)
    if not mach > 1:
        raise WarpsphError(f"sphere3d: mach = {mach} must exceed 1")
    if not 0 < dx <= radius / 2:
        raise WarpsphError(f"sphere3d: dx = {dx} must lie in (0, radius / 2 = {radius / 2}]")
    opts = SolverOptions(kernel=kernel, eta=float(eta), precision=precision)
    if adapt:
        opts.update(adapt=True, ds_max=dx, ds_min=0.5 * dx, body_distance=float(body_distance))
    eta = opts.eta
    rho0, p0 = 1.0, 1.0 / gamma
    e0 = p0 / ((gamma - 1.0) * rho0)
    walls = Walls([sphere((0.0, 0.0, 0.0), radius, int(subdivisions))], 3)
    W = float(half_width)
    warn_if_choked("sphere3d", walls.bodies, 3, mach, gamma, W)
    n_w = int(round(2 * W / dx))
    W = 0.5 * n_w * dx
    _, travel, buffer, remove_after = open_lengths(dx, eta, opts.skin)
    x_in, x_out = -float(upstream), float(downstream)
    nx = int(round((x_out - x_in + buffer) / dx))
    pts = lattice((x_in - buffer, -W, -W), (x_in - buffer + nx * dx, W, W), dx)
    depth = ghost_depth(dx, eta)
    fluid, _, _, _ = walls.split(pts, dx, depth)
    F = pts[fluid]
    dg = dx / int(ghost_refine)
    r_box = radius + dg
    gpts = lattice((-r_box, -r_box, -r_box), (r_box, r_box, r_box), dg)
    _, ghost, gd, gn = walls.split(gpts, dg, depth)
    G, gd, gn = gpts[ghost], gd[ghost], gn[ghost]
    tag = np.where(F[:, 0] < x_in, 4, 0).astype(np.int32)
    # the ghosts' h starts at the wall's fluid spacing (ds_min with local adaptivity): the deep ghosts that never
    # see fluid keep it, and with the coarse h their own kernels reached the refined fluid in their initial state
    wall_spacing = opts.ds_min if (adapt and float(body_distance) > 0) else dx
    gh = ghost_fields(G, gd, gn, dg, 3, rho0, e0, eta, fluid_spacing=wall_spacing)
    parts = join_particles(fluid_fields(F, rho0, e0, dx, eta, (mach, 0.0, 0.0), tag), gh)
    ys = -W + (np.arange(n_w) + 0.5) * dx
    Yt, Zt = np.meshgrid(ys, ys, indexing="ij")
    template = np.column_stack([np.zeros(Yt.size), Yt.ravel(), Zt.ravel()])
    inlet = Inlet(x=x_in, spacing=dx, template=template, rho=rho0, v=(mach, 0.0, 0.0), e=e0, h=eta * dx,
                  buffer=buffer)
    openb = OpenBoundaries(inlet=inlet, outlet_hi=(x_out, None, None), remove_after=remove_after)
    domain = ((x_in - buffer - 2 * dx, x_out + remove_after + travel + 2 * dx), (-W, W), (-W, W))
    return Scene(name="sphere3d", dim=3, domain=domain, periodic=(False, True, True), gamma=gamma,
                 t_end=float(t_end), output_dt=float(output_dt) or None, particles=parts, options=opts,
                 walls=walls, open=openb, params={"eta": eta},
                 notes=f"{len(F)} fluid/inlet and {len(G)} ghost particles; nose pressure (Rayleigh pitot) "
                       f"{rayleigh_pitot(mach, gamma) * p0:.4g}")


def measure(data, mach=2.0, radius=0.1, gamma=1.4, **_):
    """The bow shock of a snapshot: stand-off distance on the stagnation line against Billig's sphere
    correlation and nose pressure against Rayleigh's pitot value (warpsph.analysis.bow_shock)."""
    return bow_shock(data, mach, radius, gamma=gamma, body="sphere")
