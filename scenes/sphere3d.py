"""3D: supersonic flow past a sphere, with adaptive resolution near the body and at the bow shock.

A sphere of radius `radius` at the origin (an icosphere triangle mesh, queried through Warp's BVH) in a stream of
Mach `mach` (rho = 1, p = 1/gamma, sound speed 1), built by warpsph.setup.body_in_stream: a supersonic inlet at
x = -`upstream` and an outlet at x = `downstream` (both from the sphere's centre), a periodic cross-section
[-`half_width`, `half_width`]^2 (a lattice of spheres far apart; a warning where it would choke the stream). A
detached bow shock stands in front of the sphere; the pressure at the nose tends to the Rayleigh pitot value
(warpsph.exact.rayleigh_pitot). The inviscid flow's stand-off at Mach 2 (axisymmetric finite volumes,
benchmarks/fv_cylinder.py --body sphere) stands 9 % above Billig's correlation, which `measure` reports against.
With `adapt` (default), ds = dx / 2 within `body_distance` of the sphere and at shocks. The ghosts are cut from a
lattice `ghost_refine` (2) times finer than the fluid at the wall (dx / 4 with `adapt`, dx / 2 without): the
library's rule. Ghosts as coarse as the refined wall fluid (dx / 2 with `adapt`, the scene's former choice, for 8
times fewer ghosts) let the gas compressed on the sphere's shoulder crowd between them: from dx = 0.012 down the
impulsive start blew up there (docs/decisions/sphere-ghosts.md).
"""
from warpsph.analysis import bow_shock
from warpsph.bodies import sphere
from warpsph.errors import WarpsphError
from warpsph.exact.shocks import rayleigh_pitot
from warpsph.scene import SolverOptions
from warpsph.setup import body_in_stream


def scene(mach=2.0, radius=0.1, dx=0.025, t_end=0.4, upstream=0.3, downstream=0.4, half_width=0.25,
          adapt=True, body_distance=0.04, gamma=1.4, ghost_refine=2, subdivisions=3, output_dt=0.0,
          kernel="cubic", eta=0.0, precision="float64"):
    mach, radius, dx, gamma = float(mach), float(radius), float(dx), float(gamma)
    if not mach > 1:
        raise WarpsphError(f"sphere3d: mach = {mach} must exceed 1")
    if not 0 < dx <= radius / 2:
        raise WarpsphError(f"sphere3d: dx = {dx} must lie in (0, radius / 2 = {radius / 2}]")
    if not (isinstance(ghost_refine, int) and ghost_refine >= 1):
        raise WarpsphError(f"sphere3d: ghost_refine = {ghost_refine!r} must be a positive integer")
    opts = SolverOptions(kernel=kernel, eta=float(eta), precision=precision)
    body = sphere((0.0, 0.0, 0.0), radius, int(subdivisions))
    sc = body_in_stream("sphere3d", [body], mach, dx, t_end=t_end, upstream=float(upstream) - radius,
                        downstream=float(downstream) - radius, half_width=half_width, adapt=adapt,
                        body_distance=body_distance, gamma=gamma, ghost_layout="lattice", output_dt=output_dt,
                        options=opts, refine=2.0, ghost_refine=ghost_refine,
                        notes=f"nose pressure (Rayleigh pitot) {rayleigh_pitot(mach, gamma) / gamma:.4g}")
    return sc


def measure(data, mach=2.0, radius=0.1, gamma=1.4, **_):
    """The bow shock of a snapshot: stand-off distance on the stagnation line against Billig's sphere
    correlation and nose pressure against Rayleigh's pitot value (warpsph.analysis.bow_shock)."""
    return bow_shock(data, mach, radius, gamma=gamma, body="sphere")
