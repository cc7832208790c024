"""Compression corner: a supersonic stream along a flat wall meets a ramp of `angle` degrees.

The wall runs along y = 0 from the inlet to the corner at x = `corner`, then rises at `angle` for
`ramp_length` (in x). A slip wall closes the channel at y = `height`. Free stream: rho = 1,
p = 1/gamma (sound speed 1), u = mach. The flow enters through a supersonic inlet at x = 0 and
leaves through an outlet at x = corner + ramp_length. The fluid starts as free stream everywhere
(an impulsive start); the attached oblique shock from the corner settles after a few flow-through
times. Exact steady solution: the theta-beta-Mach relation (warpsph.exact.theta_beta_mach).
The ghost particles sit on a lattice `ghost_refine` times finer than the fluid's (default 2): the
gas compressed against the ramp has a kernel narrower than the fluid spacing, and a coarser ghost
lattice then under-samples the wall (at dx = 0.02 the ramp pressure is 3 % high with refine 1).
`measure(data, ...)` returns the shock angle and the ramp plateau pressure of a snapshot.
"""
import math

import numpy as np

from warpsph.bodies import Walls, fluid_fields, ghost_depth, ghost_fields, join_particles, lattice, ramp, rectangle
from warpsph.boundaries import Inlet, OpenBoundaries, open_lengths
from warpsph.errors import WarpsphError
from warpsph.exact.shocks import theta_beta_mach
from warpsph.scene import Scene, SolverOptions


def scene(mach=2.5, angle=15.0, gamma=1.4, dx=0.02, t_end=1.5, corner=0.5, ramp_length=1.0, height=1.0,
          output_dt=0.0, kernel="cubic", eta=0.0, ghost_refine=2, precision="float64"):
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
    opts = SolverOptions(kernel=kernel, eta=float(eta), precision=precision)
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
    # one lattice, cell-centred, from the inlet buffer's upstream end to the removal zone
    ny = int(round((height + 2 * depth) / dx)) + 2
    pts = lattice((-buffer, -depth - dx), (x_out + remove_after, -depth - dx + ny * dx), dx)
    pts = pts[pts[:, 0] < x_out]  # fluid starts inside the domain; the outlet zone fills as it flows
    # the ghost layer runs on along both walls under the inlet buffer and outlet zone
    dg = dx / int(ghost_refine)
    ng = int(round((height + 2 * depth + 2 * dx) / dg))
    gpts = lattice((x0, -depth - dx), (x0 + int(round((x1 - x0) / dg)) * dg, -depth - dx + ng * dg), dg)
    fluid, _, _, _ = walls.split(pts, dx, depth)
    _, ghost, gd, gn = walls.split(gpts, dg, depth)
    F = pts[fluid]
    G, gd, gn = gpts[ghost], gd[ghost], gn[ghost]
    tag = np.where(F[:, 0] < 0.0, 4, 0).astype(np.int32)
    gh = ghost_fields(G, gd, gn, dg, 2, rho0, e0, eta, fluid_spacing=dx)
    parts = join_particles(fluid_fields(F, rho0, e0, dx, eta, (u0, 0.0), tag), gh)
    ys = (np.arange(int(round(height / dx))) + 0.5) * dx
    template = np.column_stack([np.zeros_like(ys), ys])
    inlet = Inlet(x=0.0, spacing=dx, template=template, rho=rho0, v=(u0, 0.0), e=e0, h=eta * dx, buffer=buffer)
    # the inlet lattice continues the initial buffer: its upstream end sits at -buffer + dx/2
    openb = OpenBoundaries(inlet=inlet, outlet_hi=(x_out, None), remove_after=remove_after)
    domain = ((x0 - depth - dx, x1 + depth + dx), (-depth - 2 * dx, height + depth + 2 * dx))
    ref = theta_beta_mach(mach, angle, gamma)
    return Scene(name="compression_corner", dim=2, domain=domain, gamma=gamma, t_end=float(t_end),
                 output_dt=float(output_dt) or None, particles=parts, options=opts, walls=walls, open=openb,
                 params={"eta": eta},
                 notes=f"theta-beta-Mach: shock angle {ref.beta:.3f} deg, p2/p1 = {ref.p_ratio:.4f}")


def measure(data, mach=2.5, angle=15.0, gamma=1.4, corner=0.5, ramp_length=1.0, dx=0.02):
    """Shock angle (degrees, from the corner) and ramp plateau pressure ratio p/p_inf of a snapshot
    (dict of particle fields). The angle comes from the p = (p1 + p2)/2 crossing along arcs of radius
    0.3 to 0.8 ramp lengths about the corner; the plateau is the mean over fluid particles within 3
    spacings of the ramp, between 20 % and 80 % of its length."""
    ref = theta_beta_mach(mach, angle, gamma)
    p_inf = 1.0 / gamma
    f = data["tag"] == 0
    x, y, p = data["x"][f, 0], data["x"][f, 1], data["p"][f]
    th = math.radians(angle)
    s = (x - corner) * math.cos(th) + y * math.sin(th)          # along the ramp
    nrm = -(x - corner) * math.sin(th) + y * math.cos(th)       # height above the ramp
    sel = (s > 0.2 * ramp_length) & (s < 0.8 * ramp_length) & (nrm > 0) & (nrm < 3.0 * dx) & (x > corner)
    plateau = float(np.mean(p[sel]) / p_inf) if np.any(sel) else float("nan")
    r = np.hypot(x - corner, y)
    phi = np.degrees(np.arctan2(y, x - corner))
    mid = 0.5 * (1.0 + ref.p_ratio) * p_inf
    angles = []
    for r0 in np.linspace(0.3, 0.8, 11) * ramp_length:
        band = (np.abs(r - r0) < 1.5 * dx) & (phi > angle + 2.0) & (phi < 89.0)
        if band.sum() < 10:
            continue
        ph, pp = phi[band], p[band]
        o = np.argsort(ph)
        ph, pp = ph[o], pp[o]
        # running mean over ~3 spacings of arc, then the last crossing from above (upstream at large phi)
        k = max(3, int(3.0 * dx / (r0 * math.radians(1.0)) / 4))
        sm = np.convolve(pp, np.ones(k) / k, mode="same")
        above = sm > mid
        idx = np.nonzero(above[:-1] & ~above[1:])[0]
        if idx.size:
            j = idx[-1]
            w = (sm[j] - mid) / (sm[j] - sm[j + 1])
            angles.append(ph[j] + w * (ph[j + 1] - ph[j]))
    beta = float(np.median(angles)) if angles else float("nan")
    return {"beta": beta, "beta_exact": ref.beta, "plateau": plateau, "plateau_exact": ref.p_ratio,
            "arcs": len(angles)}
