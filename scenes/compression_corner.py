"""Compression corner: a supersonic stream along a flat wall meets a ramp of `angle` degrees.

The wall runs along y = 0 from the inlet to the corner at x = `corner`, then rises at `angle` for
`ramp_length` (in x). A slip wall closes the channel at y = `height`. Free stream: rho = 1,
p = 1/gamma (sound speed 1), u = mach. The flow enters through a supersonic inlet at x = 0 and
leaves through an outlet at x = corner + ramp_length. The fluid starts as free stream everywhere
(an impulsive start); the attached oblique shock from the corner settles after a few flow-through
times. Exact steady solution: the theta-beta-Mach relation (warpsph.exact.theta_beta_mach).
The ghost particles lie in layers parallel to the floor and the ramp, closed by arcs below the corner
(`ghost_layout = "fitted"`, warpsph.bodies.fitted_ghosts), `ghost_refine` times finer than the fluid
(default 2): the gas compressed against the ramp has a kernel narrower than the fluid spacing, and
coarser ghosts then under-sample the wall (at dx = 0.02 the ramp pressure is 3 % high with refine 1).
`"lattice"` cuts them from a lattice instead, which leaves a staircase under the ramp: at dx = 0.02
shock angle +0.53 deg and ramp pressure -1.1 %, against +0.27 deg and +0.1 % with the layers
(benchmarks/results/corner.md).
With `adapt`, the resolution is ds_min = dx / `refine` within `body_distance` of the floor and the
ramp (local adaptivity) and at the shock (solution adaptivity, `adapt_shock`), growing by c_r per
particle layer to dx elsewhere (the paper's figure 3); particles merge below `merge_factor` V_ref
(0.5, below the shock's compression of the gas; the solver's default is 2/3), and the split
threshold follows (2.2 V_ref). With local adaptivity the band along the floor enters refined
(`refined_inlet`, default on, integer `refine`): the inlet emits rows of spacing ds_min up to the band's top
(warpsph.bodies.refined_band_top: 0.16 at dx = 0.04, 0.12 at dx = 0.02), so no particle splits on its way in.
Split at the inlet instead, the split front kicked the wall layers apart and the floor's pressure fell 5-12 %
downstream of it (docs/decisions/refined-inlet.md).
`measure(data, ...)` returns the shock angle, the ramp plateau pressure and the shock's thickness
near the corner and farther out of a snapshot.
"""
import math

import numpy as np

from warpsph.analysis import ramp_shock
from warpsph.bodies import Walls, banded_lattice, fluid_fields, ghost_depth, join_particles, ramp, rectangle
from warpsph.boundaries import OpenBoundaries, open_lengths
from warpsph.errors import WarpsphError
from warpsph.exact.shocks import theta_beta_mach
from warpsph.scene import Scene, SolverOptions
from warpsph.setup import inlet_band, lattice_inlet, wall_ghosts


def scene(mach=2.5, angle=15.0, gamma=1.4, dx=0.02, t_end=1.5, corner=0.5, ramp_length=1.0, height=1.0,
          output_dt=0.0, kernel="cubic", eta=0.0, ghost_refine=2, precision="float64", ghost_layout="fitted",
          adapt=False, refine=2.0, body_distance=0.1, adapt_shock=True, merge_factor=0.5, refined_inlet=True):
    mach, angle, gamma, dx = float(mach), float(angle), float(gamma), float(dx)
    if not mach > 1:
        raise WarpsphError(f"compression_corner: mach = {mach} must exceed 1 (supersonic inflow)")
    if not 0 < angle < 45:
        raise WarpsphError(f"compression_corner: angle = {angle} must lie in (0, 45) degrees")
    if not 0 < dx <= 0.1 * height:
        raise WarpsphError(f"compression_corner: dx = {dx} must be positive and at most height / 10")
    try:
        theta_beta_mach(mach, angle, gamma)
    except ValueError as exc:
        raise WarpsphError(f"compression_corner: {exc} (the shock would detach)") from None
    if ghost_layout not in ("fitted", "lattice"):
        raise WarpsphError(f"compression_corner: ghost_layout = {ghost_layout!r} must be 'fitted' or 'lattice'")
    refine = float(refine)
    if not 1.0 < refine <= 4.0:
        raise WarpsphError(f"compression_corner: refine = {refine} (ds_max / ds_min) must lie in (1, 4]")
    if not float(body_distance) >= 0:
        raise WarpsphError(f"compression_corner: body_distance = {body_distance} must be >= 0")
    opts = SolverOptions(kernel=kernel, eta=float(eta), precision=precision)
    if adapt:
        # local adaptivity along the floor and the ramp (not the top wall, which only closes the channel),
        # solution adaptivity at the shock
        # merges below V / V_ref = 0.5, not 2/3: the shock compresses the gas 1.87 times, to 0.54 V_ref, and with
        # 2/3 the whole shocked layer merged again just behind the shock (dx = 0.02, runs with the ghosts' old h:
        # ramp pressure -0.73 % and shock angle +0.38 deg against -0.02 % and -0.02 deg; benchmarks/results/corner.md)
        opts.update(adapt=True, ds_max=dx, ds_min=dx / refine, adapt_shock=bool(adapt_shock),
                    merge_factor=float(merge_factor))
        if float(body_distance) > 0:
            opts.update(body_distance=float(body_distance), refine_bodies="floor and ramp")
    eta = opts.eta
    rho0, p0 = 1.0, 1.0 / gamma
    e0 = p0 / ((gamma - 1.0) * rho0)
    u0 = mach * math.sqrt(gamma * p0 / rho0)
    x_out = corner + ramp_length
    reach, travel, buffer, remove_after = open_lengths(dx, eta, opts.skin, 0.25 * ramp_length)
    depth = ghost_depth(dx, eta)
    x0, x1 = -buffer - 2.0 * depth, x_out + remove_after + travel + reach
    t = math.tan(math.radians(angle))
    if (x1 - corner) * t >= height - 2 * depth:
        raise WarpsphError(f"compression_corner: the ramp would reach the top wall; raise height above "
                           f"{(x1 - corner) * t + 2 * depth:.3g}")
    floor = ramp(corner, angle, x0 - depth, x1 + depth, depth + 1.0, "floor and ramp")
    top = rectangle((x0 - depth, height), (x1 + depth, height + depth + 1.0), "top wall")
    walls = Walls([floor, top], 2)
    # one lattice, cell-centred, from the inlet buffer's upstream end to the removal zone. Its rows sit at
    # (k + 1/2) dx above the floor, as the inlet's do, and the ghost rows at (k + 1/2) dg below it. Both used
    # to start from y = -depth - dx, which put the first fluid row at 0.88 dx and the first ghost row at
    # 0.37 dx below the floor (dx = 0.02 and 0.04): the flat wall's first fluid layer then started at
    # 0.85 of the free-stream density, and the initial fill's defect reached the ramp
    nb = int(math.ceil(depth / dx)) + 1
    ny = int(round((height + 2 * depth) / dx)) + 2
    lo, hi = (-buffer, -nb * dx), (x_out + remove_after, (ny - nb) * dx)
    band = None
    if adapt and float(body_distance) > 0 and refined_inlet:
        # the band along the floor enters already refined (warpsph.setup.inlet_band): no particle splits at the inlet
        band = (lo[1], inlet_band("compression_corner", dx, refine, body_distance, opts))
    pts, spc = banded_lattice(lo, hi, dx, refine, 1, band)
    inside = pts[:, 0] < x_out  # fluid starts inside the domain; the outlet zone fills as it flows
    pts, spc = pts[inside], spc[inside]
    fluid, _, _, _ = walls.split(pts, dx, depth)
    F, spf = pts[fluid], spc[fluid]
    # the ghosts (warpsph.setup.wall_ghosts) run on along both walls under the inlet buffer and the outlet zone,
    # ghost_refine times finer than the fluid at the wall: ds_min next to the floor and the ramp with adaptivity;
    # the top wall, which adaptivity leaves coarse, keeps dx / ghost_refine
    gr = int(ghost_refine)
    wall_dx = dx / refine if adapt and float(body_distance) > 0 else dx
    if ghost_layout == "fitted":
        # only the layers under the faces the fluid touches: not those of the bodies' far sides and ends
        faces = ((x0 - 0.5 * depth, -0.5 * depth), (x1 + 0.5 * depth, height + 0.5 * depth))
        ghosts = [wall_ghosts(Walls([body], 2), spacing / gr, depth, rho0, e0, eta, spacing, "fitted", faces)
                  for body, spacing in ((floor, wall_dx), (top, dx))]
    else:
        # one lattice whose rows sit at (k + 1/2) dg below the floor
        dg = wall_dx / gr
        ng = int(round((height + 2 * depth + 2 * dx) / dg))
        gb = int(math.ceil((depth + dx) / dg))
        box = ((x0, -gb * dg), (x0 + int(round((x1 - x0) / dg)) * dg, (ng - gb) * dg))
        ghosts = [wall_ghosts(walls, dg, depth, rho0, e0, eta, dg * gr, "lattice", box)]
    tag = np.where(F[:, 0] < 0.0, 4, 0).astype(np.int32)
    parts = join_particles(fluid_fields(F, rho0, e0, spf, eta, (u0, 0.0), tag), *ghosts)
    # one column of the lattice (its cells centred on the buffer's first column) is the inlet's layer
    inlet = lattice_inlet(pts, spc, -buffer, dx, 0.0, rho0, (u0, 0.0), e0, eta, buffer, keep=(0.0, height))
    # the inlet lattice continues the initial buffer: its upstream end sits at -buffer + dx/2
    openb = OpenBoundaries(inlet=inlet, outlet_hi=(x_out, None), remove_after=remove_after)
    domain = ((x0 - depth - dx, x1 + depth + dx), (-depth - 2 * dx, height + depth + 2 * dx))
    ref = theta_beta_mach(mach, angle, gamma)
    return Scene(name="compression_corner", dim=2, domain=domain, gamma=gamma, t_end=float(t_end),
                 output_dt=float(output_dt) or None, particles=parts, options=opts, walls=walls, open=openb,
                 params={"eta": eta},
                 notes=f"theta-beta-Mach: shock angle {ref.beta:.3f} deg, p2/p1 = {ref.p_ratio:.4f}")


def measure(data, mach=2.5, angle=15.0, gamma=1.4, corner=0.5, ramp_length=1.0, dx=0.02):
    """Shock angle, ramp plateau pressure and shock thickness of a snapshot (warpsph.analysis.ramp_shock)."""
    return ramp_shock(data, mach, angle, gamma, corner, ramp_length, dx)
