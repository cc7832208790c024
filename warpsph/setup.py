"""Scene builders on the public API: a body in a supersonic stream, started impulsively, and the recipes every
wall scene shares: `wall_ghosts` (ghost layers, their spacing and their starting h), `inlet_band` and
`lattice_inlet` (a band that enters refined through the inlet). The compression corner and the biconvex airfoil
build their domains from these; the cylinder, the sphere and a user's own body use `body_in_stream`.

`body_in_stream(name, bodies, mach, dx, ...)` returns a complete Scene for bodies (2D polygons or 3D
triangle meshes, warpsph.bodies) in a uniform stream along +x: the fluid lattice around them, their ghost
layers, a supersonic inlet upstream, an outlet downstream and a periodic cross-stream (a row or lattice of
bodies far apart), with local adaptivity next to the bodies and at shocks when `adapt` is set (split and merge by
mass, a strip as wide as the bodies across the stream entering refined in 2D, ghost layers as deep as the refined wall
fluid reaches: the rules the bow-shock study chose, benchmarks/results/bow_shock.md). The stream is
rho = 1, p = 1/gamma (sound speed 1), so its speed is `mach`. The region is sized from the bodies' extent,
unless given: `upstream` (inlet to the bodies' front, default twice the extent across the stream, at
least 8 spacings: room for a blunt body's bow shock down to Mach 1.5), `downstream` (bodies' back to the
outlet, default the larger of twice the extent across the stream and the extent along it) and `half_width`
(centre line to the periodic edge, default 2.5 times the extent across the stream, or wider where the stream
needs it: the periodic cross-stream makes a cascade of bodies, and a gap narrower than Kantrowitz's starting
limit chokes the flow behind the bow shock, which then travels upstream without end; the default leaves the
bodies at most three quarters of the blockage that limit allows, `cascade_half_width`). A half_width given
narrower than the limit is used, with a warning.
Every part of it is checked: a body that leaves less than a kernel support to the inlet, the outlet or its
periodic image, a Mach number at or below 1, or a spacing that puts fewer than 4 spacings across a body, is
refused with the value named (WarpsphError).
"""
import math

import numpy as np

from warpsph.bodies import (Polygon, Walls, banded_lattice, fitted_ghosts, fluid_fields, ghost_depth, ghost_fields,
                            inlet_layer, join_particles, lattice, refined_band_top)
from warpsph.boundaries import Inlet, OpenBoundaries, open_lengths
from warpsph.errors import WarpsphError
from warpsph.exact.shocks import billig_standoff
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


def warn_coarse_ghosts(name, spacing, wall_spacing):
    """Warn (stderr) where the ghosts are coarser than half the spacing of the fluid next to the wall."""
    import sys
    print(f"warpsph: warning: {name}: ghosts {spacing:g} apart, coarser than half the wall fluid's spacing "
          f"{wall_spacing:g}: gas compressed against the body has a kernel narrower than that and can crowd into "
          f"the gaps between ghosts (a sphere at Mach 2 with ghosts as coarse as its refined fluid blew up there, "
          f"docs/decisions/sphere-ghosts.md); ghost_spacing = 0 takes {wall_spacing / 2:g} (ghost_refine 2)",
          file=sys.stderr)


def wall_ghosts(walls, spacing, depth, rho, e, eta, fluid_spacing, layout="fitted", box=None):
    """The ghost particles of the bodies of `walls`, the recipe every wall scene shares: layers parallel to the
    surface (`layout` "fitted", 2D polygons: no lattice staircase along curved or slanted faces) or a lattice cut
    to the layer ("lattice", any body), `spacing` apart and `depth` deep, at rest in the state rho, e. Their h
    starts at eta * fluid_spacing, the fluid's next to the wall: a ghost that never sees fluid (a deep layer under
    refined fluid) keeps it; with the coarse h such ghosts listed some 220 neighbours instead of 70 and reached the
    fluid with their own kernel (the b-term of MI1's force) in their initial state. The shipped scenes put the
    ghosts twice as fine as the wall's fluid: gas compressed against a wall has a kernel narrower than the fluid
    spacing, and ghosts as coarse as the fluid under-sample the wall (the corner's ramp pressure 3 % high at
    dx = 0.02; the adaptive airfoil's Cp 20-37 % low behind its leading edge).
    box (lo, hi): "fitted", keep only the ghosts whose foot on the surface lies inside it (the faces the fluid
    touches, not a wall's far side); "lattice", the box the lattice fills (default the bodies' bounding box grown
    by one spacing). Returns the ghosts' particle dict (warpsph.ghosts.ghost_fields)."""
    dim = walls.dim
    if layout == "fitted":
        G, gd, gn = fitted_ghosts(walls, spacing, depth)
        if box is not None:
            foot = G - gd[:, None] * gn
            keep = np.all((foot > np.asarray(box[0])) & (foot < np.asarray(box[1])), axis=1)
            G, gd, gn = G[keep], gd[keep], gn[keep]
    elif layout == "lattice":
        if box is None:
            lo_b, hi_b = _extent(walls.bodies, dim)
            box = (lo_b - spacing, hi_b + spacing)
        gpts = lattice(box[0], box[1], spacing)
        _, ghost, gd, gn = walls.split(gpts, spacing, depth)
        G, gd, gn = gpts[ghost], gd[ghost], gn[ghost]
    else:
        raise WarpsphError(f"ghost layout {layout!r} must be 'fitted' or 'lattice'")
    return ghost_fields(G, gd, gn, spacing, dim, rho, e, eta, fluid_spacing=fluid_spacing)


def inlet_band(name, dx, refine, body_distance, opts):
    """How far from a wall (or from a strip's axis) the band that enters refined reaches: the smallest multiple of
    dx beyond which the graded target spacing splits no particle (warpsph.lattices.refined_band_top). A band
    refined from the inlet spares the flow a split front there: split at the inlet instead, the front kicked the
    corner's wall layers apart and its floor pressure fell 5-12 % downstream (docs/decisions/refined-inlet.md).
    The inlet emits the band's rows at dx / refine, so refine must be an integer (WarpsphError otherwise)."""
    if abs(refine - round(refine)) > 1e-9:
        raise WarpsphError(f"{name}: refined_inlet needs an integer refine, got {refine:g} (or pass "
                           f"refined_inlet=false)")
    return refined_band_top(dx, dx / refine, float(body_distance), opts)


def lattice_inlet(pts, spacing, lo_x, dx, x_in, rho, v, e, eta, buffer, keep=None):
    """The supersonic inlet at x = x_in of a (banded) fluid lattice whose cells start at x = lo_x: the lattice's
    first column of cells is the inlet's layer (warpsph.lattices.inlet_layer), so a band refined at the inlet is
    emitted refined. keep (lo, hi): only the layer's rows whose position along axis 1 lies strictly inside."""
    template, tvol, tspc = inlet_layer(pts, spacing, lo_x + 0.5 * dx, dx)
    if keep is not None:
        k = (template[:, 1] > keep[0]) & (template[:, 1] < keep[1])
        template, tvol, tspc = template[k], tvol[k], tspc[k]
    return Inlet(x=x_in, spacing=dx, template=template, rho=rho, v=v, e=e, h=eta * dx, buffer=buffer,
                 template_vol=tvol, template_h=eta * tspc)


def shock_layer_reach(across, dim, mach):
    """How far from a blunt body its bow shock's shock layer reaches: twice the stand-off on the stagnation line
    that Billig's correlation gives (the cylinder's in 2D, the sphere's in 3D) for a nose radius of half
    `across`, the bodies' largest extent across the stream. The subsonic gas between the shock and the body sets
    the stand-off, and it reaches farther from the body than the stand-off itself away from the stagnation line:
    a refined zone of 5 dx that ended inside it at Mach 2 left the adaptive cylinder's stand-off 2 % farther out
    than a zone of twice the stand-off (docs/decisions/shock-layer-zone.md)."""
    return 2.0 * billig_standoff(mach, "cylinder" if dim == 2 else "sphere") * 0.5 * across


def body_in_stream(name, bodies, mach, dx, t_end=2.0, upstream=0.0, downstream=0.0, half_width=0.0, adapt=False,
                   body_distance=0.0, gamma=1.4, ghost_refine=2, ghost_layout="fitted", output_dt=0.0,
                   options=None, notes="", refine=2.0, adapt_measure="mass", refined_inlet=None,
                   ghost_spacing=0.0):
    """A Scene of `bodies` in a stream of Mach `mach` along +x at lattice spacing `dx` (see the module's
    text). ghost_layout: "fitted" (layers parallel to the surface; 2D polygons) or "lattice" (cut from a
    lattice; any body), ghost_refine times finer than the fluid at the wall (dx, or ds_min with adaptivity;
    ghost_spacing > 0 sets the spacing instead; ghosts coarser than half the wall fluid's spacing are warned of). body_distance: with adapt, the refined zone's width next to the
    bodies (0: the larger of 5 dx and `shock_layer_reach`, the bow shock's expected shock layer); refine: with adapt, ds_max / ds_min (ds_max = dx); adapt_measure: with adapt, split and merge
    by "mass" (m / rho_ref, the default here: gas compressed behind a bow shock stays refined) or "volume" (m / rho,
    the paper's and SolverOptions' default, under which the shock layer merges what was split ahead of it;
    docs/decisions/adapt-measure.md). refined_inlet: with adapt, a strip as wide as
    the bodies across the stream, and the refined band (body_distance and the grading) beyond each side, enters
    refined (rows at ds_min from the inlet, kept refined up to the bodies' front,
    the rule of the airfoil and the corner), so the flow that meets the front never crossed a split front (split
    inside a bow shock instead, the cylinder's nose pressure read 3-4 % low, docs/decisions/refined-inlet.md);
    needs an integer refine. None, the default: on with adapt in 2D where refine is an integer (3D streams have no
    refined inlet yet, and asking for one there is refused). With adapt, the ghost layer is
    as deep as the support of the fluid at the wall (ds_min) where body_distance keeps coarser fluid out of its
    reach, else as deep as the coarse fluid's. options: a SolverOptions to start from."""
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
    try:
        ghost_spacing = float(ghost_spacing)
    except (TypeError, ValueError):
        ghost_spacing = float("nan")
    if not (math.isfinite(ghost_spacing) and ghost_spacing >= 0):
        raise WarpsphError(f"{name}: ghost_spacing = {ghost_spacing!r} must be a spacing >= 0 (0: the wall's fluid "
                           f"spacing / ghost_refine)")
    lo_b, hi_b = _extent(bodies, dim)
    size = hi_b - lo_b
    thin = float(size.min())
    across = float(size[1:].max())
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
        bd = float(body_distance) or max(5.0 * dx, shock_layer_reach(across, dim, mach))
        opts.update(adapt=True, ds_max=dx, ds_min=dx / refine, body_distance=bd, adapt_measure=adapt_measure)
    eta = opts.eta
    rho0, p0 = 1.0, 1.0 / gamma
    e0 = p0 / ((gamma - 1.0) * rho0)
    walls = Walls(bodies, dim)
    reach, travel, buffer, remove_after = open_lengths(dx, eta, opts.skin)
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
    # across the periodic edges the body meets its image: the fluid between them needs a kernel support too
    far = float(np.max(np.abs(np.concatenate([lo_b[1:], hi_b[1:]]))))
    if 2.0 * (W - far) < gap:
        raise WarpsphError(f"{name}: half_width = {W:g} leaves the body {2.0 * (W - far):g} from its periodic image; "
                           f"it needs at least {gap:g}")
    nx = int(round((x_out - x_in + buffer) / dx))
    lo = (x_in - buffer,) + (-W,) * (dim - 1)
    band = None
    if refined_inlet is None:
        refined_inlet = bool(adapt) and dim == 2 and abs(refine - round(refine)) < 1e-9
    elif refined_inlet and adapt and dim != 2:
        raise WarpsphError(f"{name}: refined_inlet is built for 2D streams (a strip across the stream); "
                           f"pass refined_inlet=false in {dim}D")
    if adapt and refined_inlet:
        # a strip as wide as the bodies across the stream and a band beyond, on the lattice's cell faces, kept
        # refined up to their front: all the gas that meets a front face crossed the bow shock fine
        yb = inlet_band(name, dx, refine, opts.body_distance, opts)
        f_lo = lo[1] + math.floor((float(lo_b[1]) - lo[1]) / dx + 1e-9) * dx
        f_hi = lo[1] + math.ceil((float(hi_b[1]) - lo[1]) / dx - 1e-9) * dx
        band = (f_lo - yb, f_hi + yb)
        boxes = tuple(opts.refine_boxes or ()) + (((lo[0] - dx, band[0]), (float(lo_b[0]), band[1])),)
        opts.update(refine_boxes=boxes)
    pts, spc = banded_lattice(lo, (x_in - buffer + nx * dx,) + (W,) * (dim - 1), dx, refine if band else 1, 1, band)
    # the ghosts are ghost_refine times finer than the fluid next to the wall (ds_min with adaptivity), and their
    # h starts at that fluid's (wall_ghosts); the layer is as deep as that fluid's support, unless the refined
    # zone is too narrow to keep the coarse fluid's support off the wall
    wall_spacing = opts.ds_min if adapt else dx
    depth = ghost_depth(dx, eta)
    if adapt and opts.body_distance >= depth:
        depth = ghost_depth(wall_spacing, eta)
    fluid, _, _, _ = walls.split(pts, dx, depth)
    F, spf = pts[fluid], spc[fluid]
    dg = ghost_spacing or wall_spacing / int(ghost_refine)
    if dg > 0.5 * wall_spacing * (1.0 + 1e-9):
        warn_coarse_ghosts(name, dg, wall_spacing)
    gh = wall_ghosts(walls, dg, depth, rho0, e0, eta, wall_spacing, ghost_layout)
    tag = np.where(F[:, 0] < x_in, 4, 0).astype(np.int32)
    v0 = (mach,) + (0.0,) * (dim - 1)
    parts = join_particles(fluid_fields(F, rho0, e0, spf, eta, v0, tag), gh)
    inlet = lattice_inlet(pts, spc, lo[0], dx, x_in, rho0, v0, e0, eta, buffer)
    openb = OpenBoundaries(inlet=inlet, outlet_hi=(x_out,) + (None,) * (dim - 1), remove_after=remove_after)
    domain = ((x_in - buffer - 2 * dx, x_out + remove_after + travel + 2 * dx),) + ((-W, W),) * (dim - 1)
    return Scene(name=name, dim=dim, domain=domain, periodic=(False,) + (True,) * (dim - 1), gamma=gamma,
                 t_end=float(t_end), output_dt=float(output_dt) or None, particles=parts, options=opts, walls=walls,
                 open=openb, params={"eta": eta},
                 notes=(notes + "; " if notes else "") + f"{len(F)} fluid/inlet and {len(gh['x'])} ghost particles")
