"""Supersonic flow over a symmetric biconvex (circular-arc) airfoil.

Chord 1 with the leading edge at the origin, thickness ratio `thickness`, angle of attack `alpha`
(degrees, nose up). Free stream rho = 1, p = 1/gamma (sound speed 1), speed `mach`, entering
through a supersonic inlet at x = -0.5; outlets at x = 2 and y = +-`half_height` (the particles
beyond them freeze and keep feeding the fluid a free-stream neighbourhood until removed). The
attached leading-edge shocks and the expansion fans over the arcs are described by shock-expansion
theory (warpsph.exact.biconvex_cp). With `adapt`, the resolution is ds_min = dx / refine within
`body_distance` of the airfoil and at shocks, growing by c_r per neighbour ring to dx elsewhere.
`refine` (2 by default) is ds_max / ds_min. With `adapt`, `refined_inlet` (default on; integer `refine`) lets a
strip about the chord line enter refined (the inlet emits rows of spacing ds_min there, half-width
warpsph.bodies.refined_band_top) and keeps it refined up to the leading edge (a refine box), so the flow that
meets the leading edge has not just crossed a split front; and the solver's `h_envelope` is set to `h_envelope`
(0.1), which takes the refined band's edge force away. With both, the adaptive Cp error is below the uniform
run's at the same particle count; with either alone it was above (docs/decisions/h-envelope.md). `measure(data, ...)` gives the surface Cp against the theory. The ghosts lie in layers parallel to
the surface (`ghost_layout = "fitted"`, spacing ds / ghost_refine, ds the fluid spacing at the wall:
dx, or dx / refine with `adapt`); `"lattice"` cuts them from a
lattice instead, whose partial rows along the nearly flat crest put a wiggle of about 15 % of the
largest |Cp| into the surface pressure (docs/decisions/fitted-ghosts.md). Per-face ghost layers through the thin
edges were tried and not adopted (docs/decisions/sided-ghosts.md).
"""
import math

import numpy as np

from warpsph.analysis import biconvex_surface_cp
from warpsph.bodies import Walls, banded_lattice, biconvex, fluid_fields, ghost_depth, join_particles
from warpsph.boundaries import OpenBoundaries, open_lengths
from warpsph.errors import WarpsphError
from warpsph.scene import Scene, SolverOptions
from warpsph.setup import inlet_band, lattice_inlet, wall_ghosts


def scene(mach=2.0, thickness=0.1, alpha=0.0, gamma=1.4, dx=0.02, t_end=2.0, half_height=1.0, adapt=False,
          body_distance=0.1, ghost_refine=2, ghost_layout="fitted", output_dt=0.0, kernel="cubic", eta=0.0,
          precision="float64", refine=2.0, refined_inlet=True, h_envelope=0.1):
    mach, thickness, alpha, gamma, dx = float(mach), float(thickness), float(alpha), float(gamma), float(dx)
    if not mach > 1.3:
        raise WarpsphError(f"biconvex_airfoil: mach = {mach} must exceed 1.3 (attached leading-edge shocks)")
    if not 0 < thickness <= 0.2:
        raise WarpsphError(f"biconvex_airfoil: thickness = {thickness} must lie in (0, 0.2]")
    if not 0 < dx <= 0.05:
        raise WarpsphError(f"biconvex_airfoil: dx = {dx} must lie in (0, 0.05]")
    refine = float(refine)
    if not 1.0 < refine <= 4.0:
        raise WarpsphError(f"biconvex_airfoil: refine = {refine} (ds_max / ds_min) must lie in (1, 4]")
    if ghost_layout not in ("fitted", "lattice"):
        raise WarpsphError(f"biconvex_airfoil: ghost_layout = {ghost_layout!r} must be 'fitted' or 'lattice'")
    opts = SolverOptions(kernel=kernel, eta=float(eta), precision=precision)
    if adapt:
        # with the h envelope the refined band's edge no longer pulls on its fine side (kernels/density.py); with
        # the refined inlet strip (below) no split front lies just ahead of the leading edge. Together they bring
        # the adaptive Cp below the uniform run's at the same particle count (docs/decisions/h-envelope.md); either
        # alone made it worse
        opts.update(adapt=True, ds_max=dx, ds_min=dx / refine, body_distance=float(body_distance),
                    h_envelope=float(h_envelope))
    eta = opts.eta
    rho0, p0 = 1.0, 1.0 / gamma
    e0 = p0 / ((gamma - 1.0) * rho0)
    u0 = mach
    body = biconvex(1.0, thickness, alpha, (0.0, 0.0), n=max(200, int(8.0 / dx)), name="airfoil")
    walls = Walls([body], 2)
    x_in, x_out, H = -0.5, 2.0, float(half_height)
    _, travel, buffer, remove_after = open_lengths(dx, eta, opts.skin)
    # an even number of rows, centred on the chord line: the free stream's rows straddle the leading edge
    # symmetrically at every dx. Rows cut from [-Y, Y] with round(2 Y / dx) put y = 0 anywhere between two
    # rows, and the surface Cp then depended on where: at dx = 0.016 (rows at -0.85 dx and +0.15 dx of the
    # leading edge) the lower surface's first bins were 22 % low and the upper surface 7 % high all along.
    ny = 2 * int(math.ceil((H + remove_after + travel) / dx))
    Y = 0.5 * ny * dx
    lo, hi = (x_in - buffer, -Y), (x_out, -Y + ny * dx)
    band = None
    if adapt and refined_inlet:
        # a strip about the chord line enters refined (the inlet emits rows of spacing ds_min there,
        # warpsph.setup.inlet_band) and stays refined up to the leading edge (a refine box), where the airfoil's band
        # takes over: the flow that meets the leading edge never crossed a split front
        yb = inlet_band("biconvex_airfoil", dx, refine, body_distance, opts)
        band = (-yb, yb)
        opts.update(refine_boxes=(((lo[0] - dx, -yb), (0.0, yb)),))
    pts, spc = banded_lattice(lo, hi, dx, refine, 1, band)
    depth = ghost_depth(dx, eta)
    fluid, _, _, _ = walls.split(pts, dx, depth)
    F, spf = pts[fluid], spc[fluid]
    # the ghosts (warpsph.setup.wall_ghosts), ghost_refine times finer than the fluid at the wall: ds_min = dx / refine
    # with adaptivity. Ghosts at dx / 2 there (as fine as the wall's fluid, not finer) left the adaptive Cp 20-37 %
    # low behind the leading edge; at ds_min / 2 the largest error went 26 % -> 14 %
    # (benchmarks/results/airfoil_study.md). Fitted layers follow the arcs with no lattice staircase
    wall_dx = dx / refine if adapt else dx
    gh = wall_ghosts(walls, wall_dx / int(ghost_refine), depth, rho0, e0, eta, wall_dx, ghost_layout)
    tag = np.where(F[:, 0] < x_in, 4, 0).astype(np.int32)
    tag[(tag == 0) & (np.abs(F[:, 1]) > H)] = 3
    parts = join_particles(fluid_fields(F, rho0, e0, spf, eta, (u0, 0.0), tag), gh)
    # the inlet's layer: one column of the (banded) lattice, the buffer's first
    inlet = lattice_inlet(pts, spc, lo[0], dx, x_in, rho0, (u0, 0.0), e0, eta, buffer)
    openb = OpenBoundaries(inlet=inlet, outlet_lo=(None, -H), outlet_hi=(x_out, H), remove_after=remove_after)
    domain = ((x_in - buffer - 2 * dx, x_out + remove_after + travel + 2 * dx), (-Y - 2 * dx, Y + 2 * dx))
    return Scene(name="biconvex_airfoil", dim=2, domain=domain, gamma=gamma, t_end=float(t_end),
                 output_dt=float(output_dt) or None, particles=parts, options=opts, walls=walls, open=openb,
                 params={"eta": eta},
                 notes=f"{len(F)} fluid/inlet/buffer and {len(gh['x'])} ghost particles")


def measure(data, walls, mach=2.0, thickness=0.1, alpha=0.0, gamma=1.4, bins=16):
    """Surface Cp per chord bin against shock-expansion theory (warpsph.analysis.biconvex_surface_cp)."""
    return biconvex_surface_cp(data, walls, mach, thickness, alpha, gamma, bins)
