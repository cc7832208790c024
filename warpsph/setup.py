"""Scene builders on the public API: a body in a supersonic stream, started impulsively.

`body_in_stream(name, bodies, mach, dx, ...)` returns a complete Scene for bodies (2D polygons or 3D
triangle meshes, warpsph.bodies) in a uniform stream along +x: the fluid lattice around them, their ghost
layers, a supersonic inlet upstream, an outlet downstream and a periodic cross-stream (a row or lattice of
bodies far apart), with local adaptivity next to the bodies and at shocks when `adapt` is set. The stream is
rho = 1, p = 1/gamma (sound speed 1), so its speed is `mach`. The region is sized from the bodies' extent,
unless given: `upstream` (inlet to the bodies' front, default twice the extent across the stream, at
least 8 spacings: room for a blunt body's bow shock down to Mach 1.5), `downstream` (bodies' back to the
outlet, default the larger of twice the extent across the stream and the extent along it) and `half_width`
(centre line to the periodic edge, default 2.5 times the extent across the stream, or wider where the stream
needs it: the periodic cross-stream makes a cascade of bodies, and a gap narrower than Kantrowitz's starting
limit chokes the flow behind the bow shock, which then travels upstream without end; the default leaves the
bodies at most three quarters of the blockage that limit allows, `cascade_half_width`). A half_width given
narrower than the limit is used, with a warning.
Every part of it is checked: a body that leaves less than a kernel support to the inlet, the outlet or the
periodic edge, a Mach number at or below 1, or a spacing that puts fewer than 4 spacings across a body, is
refused with the value named (WarpsphError).
"""
import math

import numpy as np

from warpsph.bodies import (Polygon, Walls, fitted_ghosts, fluid_fields, ghost_depth, ghost_fields, join_particles,
                            lattice)
from warpsph.boundaries import Inlet, OpenBoundaries, open_lengths
from warpsph.errors import WarpsphError
from warpsph.scene import Scene, SolverOptions


def _extent(bodies, dim):
    pts = np.vstack([b.vertices for b in bodies])
    return pts.min(axis=0), pts.max(axis=0)


def frontal_extent(bodies, dim):
    """What the bodies block of the stream (along x): the sum of their extents across it in 2D, of their
    projected areas in 3D (half the sum of |n_x| times the triangles' areas for a mesh: exact for a convex body,
    more for others)."""
    total = 0.0
    for b in bodies:
        V = np.asarray(b.vertices, dtype=np.float64)
        if dim == 2 or not hasattr(b, "faces"):
            ext = V.max(axis=0) - V.min(axis=0)
            total += float(ext[1]) if dim == 2 else float(np.prod(ext[1:]))
        else:
            T = V[np.asarray(b.faces)]
            n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])  # twice the area times the normal
            total += 0.25 * float(np.abs(n[:, 0]).sum())
    return total


def cascade_half_width(bodies, dim, mach, gamma=1.4, margin=0.75):
    """The half-width of a periodic cross-stream at which the bodies block `margin` of the blockage that
    Kantrowitz's starting limit allows at Mach `mach` (warpsph.exact.shocks.unstart_open_fraction)."""
    from warpsph.exact.shocks import unstart_open_fraction
    allowed = margin * (1.0 - unstart_open_fraction(mach, gamma))
    F = frontal_extent(bodies, dim)
    return 0.5 * F / allowed if dim == 2 else 0.5 * math.sqrt(F / allowed)


def warn_if_choked(name, bodies, dim, mach, gamma, half_width):
    """Warn (stderr) where a periodic cross-stream of this half-width is narrower than Kantrowitz's limit."""
    W = float(half_width)
    if W >= cascade_half_width(bodies, dim, mach, gamma, margin=1.0):
        return
    import sys
    from warpsph.exact.shocks import unstart_open_fraction
    blocked = frontal_extent(bodies, dim) / ((2.0 * W) ** (dim - 1))
    limit = 1.0 - unstart_open_fraction(mach, gamma)
    print(f"warpsph: warning: {name}: half_width = {W:g} makes the periodic row of bodies block {blocked:.0%} of "
          f"the stream; at Mach {mach:g} the flow behind a bow shock passes a blockage of {limit:.0%} at most "
          f"(Kantrowitz's limit): the gap may choke and the bow shock travel upstream; half_width >= "
          f"{cascade_half_width(bodies, dim, mach, gamma):.3g} keeps within three quarters of it", file=sys.stderr)


def body_in_stream(name, bodies, mach, dx, t_end=2.0, upstream=0.0, downstream=0.0, half_width=0.0, adapt=False,
                   body_distance=0.0, gamma=1.4, ghost_refine=2, ghost_layout="fitted", output_dt=0.0,
                   options=None, notes="", refine=2.0, adapt_measure="volume"):
    """A Scene of `bodies` in a stream of Mach `mach` along +x at lattice spacing `dx` (see the module's
    text). ghost_layout: "fitted" (layers parallel to the surface; 2D polygons) or "lattice" (cut from a
    lattice ghost_refine times finer than the fluid at the wall; any body). body_distance: with adapt, the
    refined zone's width next to the bodies (0: 5 dx); refine: with adapt, ds_max / ds_min (ds_max = dx);
    adapt_measure: with adapt, split and merge by "volume" (m / rho, the paper's) or "mass" (SolverOptions).
    options: a SolverOptions to start from."""
    bodies = list(bodies)
    if not bodies:
        raise WarpsphError(f"{name}: body_in_stream needs at least one body")
    dim = bodies[0].dim
    if dim not in (2, 3):
        raise WarpsphError(f"{name}: body_in_stream builds 2D and 3D scenes; the bodies are {dim}D")
    mach, dx, gamma = float(mach), float(dx), float(gamma)
    if not mach > 1:
        raise WarpsphError(f"{name}: mach = {mach:g} must exceed 1 (a supersonic stream; the inlet emits it as it is)")
    if not (math.isfinite(dx) and dx > 0):
        raise WarpsphError(f"{name}: dx = {dx!r} must be positive")
    if not gamma > 1:
        raise WarpsphError(f"{name}: gamma = {gamma!r} must exceed 1")
    if ghost_layout not in ("fitted", "lattice"):
        raise WarpsphError(f"{name}: ghost_layout = {ghost_layout!r} must be 'fitted' or 'lattice'")
    if ghost_layout == "fitted" and not all(isinstance(b, Polygon) for b in bodies):
        ghost_layout = "lattice"  # meshes: lattice ghosts (fitted layers are built for polygons)
    if not (isinstance(ghost_refine, (int, np.integer)) or float(ghost_refine).is_integer()) or int(ghost_refine) < 1:
        raise WarpsphError(f"{name}: ghost_refine = {ghost_refine!r} must be a positive integer")
    lo_b, hi_b = _extent(bodies, dim)
    size = hi_b - lo_b
    thin = float(size.min())
    if thin < 4 * dx:
        raise WarpsphError(f"{name}: dx = {dx:g} puts {thin / dx:.2g} spacings across the body (its smallest extent "
                           f"is {thin:g}); at least 4 are needed: dx <= {thin / 4:g}")
    opts = SolverOptions() if options is None else options
    if adapt:
        try:
            refine = float(refine)
        except (TypeError, ValueError):
            raise WarpsphError(f"{name}: refine = {refine!r} must be a number above 1") from None
        if not (math.isfinite(refine) and refine > 1):
            raise WarpsphError(f"{name}: refine = {refine!r} must exceed 1 (ds_min = dx / refine)")
        bd = float(body_distance) or 5.0 * dx
        opts.update(adapt=True, ds_max=dx, ds_min=dx / refine, body_distance=bd, adapt_measure=adapt_measure)
    eta = opts.eta
    rho0, p0 = 1.0, 1.0 / gamma
    e0 = p0 / ((gamma - 1.0) * rho0)
    walls = Walls(bodies, dim)
    reach, travel, buffer, remove_after = open_lengths(dx, eta, opts.skin)
    across = float(size[1:].max())
    up = float(upstream) or max(2.0 * across, 8.0 * dx)
    down = float(downstream) or max(2.0 * across, float(size[0]))
    W = float(half_width) or max(2.5 * across, cascade_half_width(bodies, dim, mach, gamma))
    if half_width:
        warn_if_choked(name, bodies, dim, mach, gamma, W)
    x_in, x_out = float(lo_b[0]) - up, float(hi_b[0]) + down
    n_w = int(round(2 * W / dx))
    W = 0.5 * n_w * dx
    # the bodies must sit inside: a kernel support clear of the inlet, the outlet and the periodic edges
    gap = reach + dx
    if lo_b[0] - x_in < gap:
        raise WarpsphError(f"{name}: upstream = {up:g} leaves the body {lo_b[0] - x_in:g} from the inlet; it needs "
                           f"at least {gap:g} (a kernel support)")
    if x_out - hi_b[0] < gap:
        raise WarpsphError(f"{name}: downstream = {down:g} leaves the body {x_out - hi_b[0]:g} from the outlet; it "
                           f"needs at least {gap:g}")
    far = float(np.max(np.abs(np.concatenate([lo_b[1:], hi_b[1:]]))))
    if W - far < gap:
        raise WarpsphError(f"{name}: half_width = {W:g} leaves the body {W - far:g} from the periodic edge; it "
                           f"needs at least {gap:g}")
    nx = int(round((x_out - x_in + buffer) / dx))
    pts = lattice((x_in - buffer,) + (-W,) * (dim - 1), (x_in - buffer + nx * dx,) + (W,) * (dim - 1), dx)
    depth = ghost_depth(dx, eta)
    fluid, _, _, _ = walls.split(pts, dx, depth)
    F = pts[fluid]
    # the ghosts are ghost_refine times finer than the fluid next to the wall (ds_min with adaptivity), and their
    # h starts at that fluid's: ghosts that never see fluid keep it
    wall_spacing = opts.ds_min if adapt else dx
    dg = wall_spacing / int(ghost_refine)
    if ghost_layout == "fitted":
        G, gd, gn = fitted_ghosts(walls, dg, depth)
    else:
        glo, ghi = lo_b - depth - dg, hi_b + depth + dg
        n = np.ceil((ghi - glo) / dg)
        gpts = lattice(glo, glo + n * dg, dg)
        _, ghost, gd, gn = walls.split(gpts, dg, depth)
        G, gd, gn = gpts[ghost], gd[ghost], gn[ghost]
    tag = np.where(F[:, 0] < x_in, 4, 0).astype(np.int32)
    v0 = (mach,) + (0.0,) * (dim - 1)
    gh = ghost_fields(G, gd, gn, dg, dim, rho0, e0, eta, fluid_spacing=wall_spacing)
    parts = join_particles(fluid_fields(F, rho0, e0, dx, eta, v0, tag), gh)
    ys = -W + (np.arange(n_w) + 0.5) * dx
    cross = np.meshgrid(*([ys] * (dim - 1)), indexing="ij")
    template = np.column_stack([np.zeros(cross[0].size)] + [c.ravel() for c in cross])
    inlet = Inlet(x=x_in, spacing=dx, template=template, rho=rho0, v=v0, e=e0, h=eta * dx, buffer=buffer)
    openb = OpenBoundaries(inlet=inlet, outlet_hi=(x_out,) + (None,) * (dim - 1), remove_after=remove_after)
    domain = ((x_in - buffer - 2 * dx, x_out + remove_after + travel + 2 * dx),) + ((-W, W),) * (dim - 1)
    return Scene(name=name, dim=dim, domain=domain, periodic=(False,) + (True,) * (dim - 1), gamma=gamma,
                 t_end=float(t_end), output_dt=float(output_dt) or None, particles=parts, options=opts, walls=walls,
                 open=openb, params={"eta": eta},
                 notes=(notes + "; " if notes else "") + f"{len(F)} fluid/inlet and {len(G)} ghost particles")
